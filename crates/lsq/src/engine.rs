//! The damped Gauss-Newton (Levenberg-Marquardt) loop.

use crate::kernels::{assemble, evaluate, jtv, jv};
use crate::linear::{Factor, FactorError, amd_order, nested_dissection_order};
use crate::structure::{LowerPattern, NONE, Structure, det_max, det_sum};
use crate::workspace::{Kept, Workspace};
use crate::{
    FactorCap, IterationRecord, LsqError, Ordering, PhaseTimes, Problem, SolveSummary,
    SolverOptions, StopReason,
};
use rayon::prelude::*;
use std::time::Instant;

/// Damping above this (relative to diag JᵀJ) means the steps are pure, vanishing
/// gradient steps: the engine gives up with NoProgress.
const MAX_DAMPING: f64 = 1e16;
/// Prior for the PCG rate per unit change of diag(JᵀJ) (see the reuse decision).
const INITIAL_PCG_GAIN: f64 = 2e3;
/// A small step only counts as convergence when the damping is not what made it small.
const STEP_STOP_MAX_DAMPING: f64 = 1.0;
/// With `damp_truncated_steps`: a step cut below this fraction is solved again with
/// more damping, at most `MAX_DAMPED_RESOLVES` times per iteration.
const DAMPED_RESOLVE_BELOW: f64 = 0.1;
const MAX_DAMPED_RESOLVES: usize = 8;
/// A rejected step shorter than this many step tolerances means round-off, not a bad model.
const NOISE_STEP_FACTOR: f64 = 100.0;

fn secs(t: Instant) -> f64 {
    t.elapsed().as_secs_f64()
}

fn norm(v: &[f64]) -> f64 {
    det_sum(v.len(), |i| v[i] * v[i]).sqrt()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    det_sum(a.len(), |i| a[i] * b[i])
}

fn half_sq(r: &[f64]) -> f64 {
    0.5 * det_sum(r.len(), |i| r[i] * r[i])
}

fn max_abs(r: &[f64]) -> f64 {
    // NaN must not hide: report it as infinite.
    det_max(r.len(), |i| {
        if r[i].is_nan() {
            f64::INFINITY
        } else {
            r[i].abs()
        }
    })
}

/// Validated input: the variables of every block.
fn validate(problem: &Problem<'_>, x: &[f64]) -> Result<Vec<Vec<u32>>, LsqError> {
    let n = problem.n_variables;
    if x.len() != n {
        return Err(LsqError::BadStartLength {
            got: x.len(),
            expected: n,
        });
    }
    if !problem.fixed.is_empty() && problem.fixed.len() != n {
        return Err(LsqError::BadFixedMask {
            got: problem.fixed.len(),
            expected: n,
        });
    }
    if n >= u32::MAX as usize {
        return Err(LsqError::TooLarge {
            what: "variables",
            count: n,
        });
    }
    if let Some(index) = x.iter().position(|v| !v.is_finite()) {
        return Err(LsqError::NonFiniteStart { index });
    }
    let mut out = Vec::with_capacity(problem.families.len());
    for (family, weight) in &problem.families {
        if !weight.is_finite() || *weight < 0.0 {
            return Err(LsqError::BadWeight {
                family: family.name().to_string(),
                weight: *weight,
            });
        }
        let (len, arity) = (family.len(), family.arity());
        if arity > u16::MAX as usize {
            return Err(LsqError::TooLarge {
                what: "variables in one residual block",
                count: arity,
            });
        }
        if len >= u32::MAX as usize {
            return Err(LsqError::TooLarge {
                what: "blocks in one family",
                count: len,
            });
        }
        let mut vars = vec![0u32; len * arity];
        if arity > 0 {
            // In parallel (a million blocks take ~0.1 s); the first bad block in block
            // order is the one reported, whatever the schedule.
            let bad = vars
                .par_chunks_mut(arity)
                .enumerate()
                .with_min_len(4096)
                .map_init(
                    || vec![0usize; arity],
                    |buf, (b, out)| {
                        family.variables(b, buf);
                        for (k, &v) in buf.iter().enumerate() {
                            if v >= n {
                                return Some((b, v));
                            }
                            out[k] = v as u32;
                        }
                        None
                    },
                )
                .find_first(|bad| bad.is_some())
                .flatten();
            if let Some((block, index)) = bad {
                return Err(LsqError::VariableOutOfRange {
                    family: family.name().to_string(),
                    block,
                    index,
                    n,
                });
            }
        }
        out.push(vars);
    }
    Ok(out)
}

struct Pcg {
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
}

/// The problem's structure relabelled to a fill-reducing elimination order, and the
/// pattern of JᵀJ's lower triangle in that order.
fn ordered_structure(
    problem: &Problem<'_>,
    dims: &[(usize, usize, usize, f64)],
    block_vars: Vec<Vec<u32>>,
    opt: &SolverOptions,
) -> Result<(Structure, LowerPattern), LsqError> {
    let mut s = Structure::new(problem.n_variables, &problem.fixed, dims, block_vars);
    if s.n_residuals >= u32::MAX as usize {
        return Err(LsqError::TooLarge {
            what: "residual rows",
            count: s.n_residuals,
        });
    }
    let n = s.n_free;
    let pattern = if n > 0 {
        let p0 = s.lower_pattern();
        let order = match opt.ordering {
            Ordering::Amd => amd_order(&p0),
            Ordering::Auto if n < Ordering::AUTO_NESTED_DISSECTION_FROM => amd_order(&p0),
            Ordering::Auto | Ordering::NestedDissection => nested_dissection_order(&p0, 0),
            Ordering::EliminateFirst { variables } => nested_dissection_order(&p0, variables),
        };
        let mut new_of_old = vec![0u32; n];
        for (new, &old) in order.iter().enumerate() {
            new_of_old[old as usize] = new as u32;
        }
        // The structure and the pattern are renamed independently, at the same time.
        let ((), pattern) = rayon::join(|| s.relabel(&new_of_old), || p0.permuted(&new_of_old));
        pattern
    } else {
        LowerPattern {
            col_ptr: vec![0],
            row_idx: Vec::new(),
        }
    };
    Ok((s, pattern))
}

pub(crate) fn run(
    problem: &mut Problem<'_>,
    x_out: &mut [f64],
    opt: &SolverOptions,
    progress: Option<&(dyn Fn(&IterationRecord) + Sync)>,
    mut workspace: Option<&mut Workspace>,
) -> Result<SolveSummary, LsqError> {
    let t_total = Instant::now();
    let mut times = PhaseTimes::default();
    let block_vars = validate(problem, x_out)?;
    let dims: Vec<(usize, usize, usize, f64)> = problem
        .families
        .iter()
        .map(|(f, w)| (f.rows(), f.arity(), f.len(), *w))
        .collect();

    // --- structure, ordering, symbolic factorization (once per pattern) ---
    let t = Instant::now();
    let kept = workspace.as_deref_mut().and_then(|w| {
        w.take_matching(
            problem.n_variables,
            &problem.fixed,
            &dims,
            &block_vars,
            opt.ordering,
            opt.parallel_factorization,
        )
    });
    let (s, pattern, kept_factor) = match kept {
        Some(k) => (
            k.structure,
            k.pattern,
            Some((k.factor, k.fac_diag, k.fac_mu, k.pcg_gain)),
        ),
        None => {
            let (s, pattern) = ordered_structure(problem, &dims, block_vars, opt)?;
            (s, pattern, None)
        }
    };
    let n = s.n_free;
    let symbolic_before_factor = secs(t);
    let factor_cap = match opt.max_factor_bytes {
        Some(b) => FactorCap::Option(b),
        None => crate::memory::available_bytes()
            .map_or(FactorCap::Option(u64::MAX), FactorCap::Available),
    };

    let families = &mut problem.families;
    let step_check = problem.step_check.as_deref();
    let retracts = step_check.is_some_and(|sc| sc.retracts());
    let mut x = x_out.to_vec();
    let mut x_trial = x.clone();
    let mut r = vec![0.0; s.n_residuals];
    let mut r_trial = vec![0.0; s.n_residuals];
    let mut jac = vec![0.0; s.n_jac];
    let mut jac_trial = vec![0.0; s.n_jac];
    let mut h = vec![0.0; pattern.nnz()];
    let mut g = vec![0.0; n];
    let mut hdiag = vec![0.0; n];
    let mut dscale = vec![0.0; n];
    let mut dx = vec![0.0; n];
    let mut t_rows = vec![0.0; s.n_residuals];
    let mut pcg = Pcg {
        r: vec![0.0; n],
        z: vec![0.0; n],
        p: vec![0.0; n],
        q: vec![0.0; n],
    };

    // --- the symbolic factorization (one core: faer's analysis and the task plan are
    // sequential) beside the first evaluation and assembly (the other core); a kept
    // factor needs neither ---
    let mut first_linearization = || {
        let t = Instant::now();
        for (f, _) in families.iter_mut() {
            f.prepare(&x);
        }
        evaluate(families, &s, &x, &mut r, Some(&mut jac));
        let evaluate_secs = secs(t);
        let t = Instant::now();
        if n > 0 {
            assemble_system(
                &s,
                &pattern,
                &jac,
                &r,
                &mut h,
                &mut g,
                &mut hdiag,
                &mut dscale,
            );
        }
        (evaluate_secs, secs(t))
    };
    // The stored factor's diag(JᵀJ) and damping, and the PCG rate per unit of relative
    // change of diag(JᵀJ) since the factor: measured on perturbed mesh problems at
    // 1e3–2e3 (cp, bp; 16k–1M unknowns), learned per solve (and kept with the factor).
    let mut fac_diag = vec![0.0; n];
    let mut fac_mu = 0.0;
    let mut pcg_gain = INITIAL_PCG_GAIN;
    let ((factor, factor_secs), first) = match kept_factor {
        Some((factor, diag, mu, gain)) => {
            if diag.len() == n {
                fac_diag = diag;
            }
            (fac_mu, pcg_gain) = (mu, gain);
            (
                (factor.map(Ok::<_, FactorError>), 0.0),
                first_linearization(),
            )
        }
        None => rayon::join(
            || {
                let t = Instant::now();
                let f = (n > 0)
                    .then(|| Factor::new(&pattern, opt.parallel_factorization, factor_cap.bytes()));
                (f, secs(t))
            },
            first_linearization,
        ),
    };
    times.symbolic = symbolic_before_factor + factor_secs;
    times.evaluate += first.0;
    times.assemble += first.1;
    let mut factor = match factor {
        Some(Ok(f)) => Some(f),
        Some(Err(FactorError::TooLarge { entries, bytes })) => {
            return Err(LsqError::FactorTooLarge {
                unknowns: n,
                entries,
                bytes,
                cap: factor_cap,
            });
        }
        Some(Err(FactorError::Faer(e))) => {
            return Err(LsqError::TooLarge {
                what: match e {
                    faer::sparse::FaerError::OutOfMemory => "Cholesky factor (out of memory)",
                    _ => "Cholesky factor entries (index overflow)",
                },
                count: n,
            });
        }
        None => None,
    };
    let mut prepared_at_x = true;
    let mut cost = half_sq(&r);
    let mut max_res = max_abs(&r);
    // max|r| before the last accepted step (for the quadratic-convergence estimate).
    let mut prev_max_res = f64::NAN;
    let initial_cost = cost;

    let mut history: Vec<IterationRecord> = Vec::new();
    let mut factorizations = 0usize;
    let mut linearizations = 1usize;
    let mut pcg_iterations = 0usize;
    // Levenberg-Marquardt parameter λ (trust part, Nielsen's update). The damping in the
    // system is μ = max(λ · |r|/|r0|, min_damping): proportional to the residual norm
    // (Fan & Yuan), so on zero-residual problems the damping vanishes with the residual
    // and Gauss-Newton keeps its quadratic rate even along nearly singular directions.
    let mut lambda = opt.initial_damping.max(opt.min_damping);
    let mut nu = 2.0;
    let res_scale = |cost: f64| {
        if initial_cost > 0.0 {
            (cost / initial_cost).sqrt().min(1.0)
        } else {
            1.0
        }
    };
    // Whether h/g/diag describe the linearization at x (the first one was assembled
    // beside the symbolic factorization).
    let mut assembled = n > 0;
    // Whether the current factor was made for the current linearization.
    let mut factor_current = false;
    // After a rejected step the system is refactorized with the new damping, never
    // re-solved with the old factor (the spec's retry rule).
    let mut rejected_here = false;

    // Damped re-solves of the current iteration (`damp_truncated_steps`).
    let mut damped_resolves = 0usize;
    let start_admissible = step_check.is_none_or(|sc| sc.start_admissible(&x));
    let stop_reason;
    'outer: loop {
        if max_res <= opt.residual_tolerance {
            stop_reason = StopReason::ResidualTolerance;
            break;
        }
        if !start_admissible {
            stop_reason = StopReason::InadmissibleStart;
            break;
        }
        if n == 0 {
            stop_reason = StopReason::StepTolerance;
            break;
        }
        if history.len() >= opt.max_iterations {
            stop_reason = StopReason::MaxIterations;
            break;
        }
        // Progress is judged after an accepted step only: a run of rejected ones
        // searches for the damping, and the step that ends it may gain fast.
        let k = history.len();
        let after_accepted = history.last().is_some_and(|r| r.accepted);
        if after_accepted
            && (opt
                .min_progress
                .iter()
                .any(|&(at, factor)| k >= at && cost * factor > initial_cost)
                || opt.min_window_progress.is_some_and(|(w, factor)| {
                    w > 0 && k >= 2 * w && cost * factor > history[k - w].cost
                }))
        {
            stop_reason = StopReason::SlowProgress;
            break;
        }
        // A run of rejected steps after progress: the linear model failed this often
        // where it had worked (the damping rose ×2^(n(n+1)/2)).
        if let Some(n) = opt.max_rejections_after_progress
            && k > n
            && history[k - n..].iter().all(|r| !r.accepted)
            && history[..k - n].iter().any(|r| r.accepted)
        {
            stop_reason = StopReason::SlowProgress;
            break;
        }
        let t_iter = Instant::now();
        if !rejected_here {
            damped_resolves = 0;
        }
        if !assembled {
            let t = Instant::now();
            assemble_system(
                &s,
                &pattern,
                &jac,
                &r,
                &mut h,
                &mut g,
                &mut hdiag,
                &mut dscale,
            );
            assembled = true;
            factor_current = false;
            rejected_here = false;
            times.assemble += secs(t);
        }
        let factor_ref = factor.as_mut().expect("n > 0 has a factor");
        let scale = res_scale(cost);
        let mut mu = (lambda * scale).max(opt.min_damping);
        let mu_lm = mu;

        // --- the damped step: PCG with the old factor, or a fresh factorization ---
        let mut refactorized = true;
        let mut step_ok = false;
        let mut iteration_pcg = 0usize;
        if opt.reuse_factorization && factor_ref.valid && !factor_current && !rejected_here {
            let change = {
                let num = det_sum(n, |j| (hdiag[j] - fac_diag[j]).powi(2)).sqrt();
                let den = det_sum(n, |j| fac_diag[j].powi(2)).sqrt();
                if den > 0.0 { num / den } else { f64::INFINITY }
            };
            // Predicted PCG rate: the preconditioned operator is I + E with ‖E‖ roughly
            // proportional to how far JᵀJ moved since the factor was made; the constant
            // (ill-conditioning amplifies the change) is learned from the last PCG
            // solve. PCG is used only when the predicted iterations cost less than a
            // refactorization (a deterministic flop/byte model, no clocks).
            let rate = pcg_gain * change;
            let budget = factor_ref.refactor_cost_in_pcg_iterations();
            let (tol, last_step) = pcg_forcing(max_res, prev_max_res, opt);
            // A fresh factor also serves the steps after this one, so short of the last
            // step PCG must cost at most half a refactorization.
            let budget = if last_step { budget } else { 0.5 * budget };
            let predicted = if rate < 0.5 {
                (tol.ln() / rate.ln()).ceil()
            } else {
                f64::INFINITY
            };
            if change <= opt.reuse_threshold && predicted <= budget {
                // Solve with at least the factor's damping: in nearly singular directions
                // the preconditioned spectrum is μ_new/μ_fac, so a smaller μ would cost
                // many CG iterations, while a slightly larger one is just a valid LM step.
                mu = mu.max(fac_mu);
                let t = Instant::now();
                let budget_its = budget.ceil().max(1.0) as usize;
                let (ok, its, rel) = pcg_solve(
                    &s,
                    &jac,
                    &g,
                    &dscale,
                    mu,
                    factor_ref,
                    &mut pcg,
                    &mut t_rows,
                    &mut dx,
                    tol,
                    budget_its,
                    opt.max_pcg_iterations,
                );
                pcg_iterations += its;
                iteration_pcg = its;
                times.solve += secs(t);
                if its > 0 && change > 0.0 && rel > 0.0 {
                    // Observed rate per iteration, as a multiple of the change.
                    pcg_gain = rel.powf(1.0 / its as f64) / change;
                }
                if ok {
                    step_ok = true;
                    refactorized = false;
                } else {
                    mu = mu_lm;
                }
            }
        }
        if !step_ok {
            let t = Instant::now();
            for j in 0..n {
                h[pattern.col_ptr[j] as usize] = hdiag[j] + mu * dscale[j];
            }
            let res = factor_ref.factorize(&pattern, &h);
            factorizations += 1;
            times.numeric += secs(t);
            if res.is_err() {
                // Not positive definite at this damping (singular JᵀJ and round-off):
                // more damping, same linearization, no iteration spent.
                lambda = (lambda * nu).max(1e-10 / scale.max(1e-300));
                nu *= 2.0;
                factor_current = false;
                if lambda > MAX_DAMPING {
                    stop_reason = StopReason::NoProgress;
                    break 'outer;
                }
                continue;
            }
            factor_current = true;
            fac_diag.copy_from_slice(&hdiag);
            fac_mu = mu;
            let t = Instant::now();
            for j in 0..n {
                dx[j] = -g[j];
            }
            factor_ref.solve_in_place(&mut dx);
            times.solve += secs(t);
        }

        // --- trial point ---
        let step_norm = norm(&dx);
        // Max norms, not 2-norms: a step concentrated on a few vertices still matters
        // when |dx|₂/|x|₂ is below ε, because |x|₂ grows with √n (at a million variables
        // a 2-norm test stops while single vertices still move by 30 ulps).
        let step_max = max_abs(&dx);
        let x_max = step_check
            .and_then(|sc| sc.norm_hint())
            .unwrap_or_else(|| det_max(n, |c| x[s.var_of_col[c] as usize].abs()));
        let small = step_max <= opt.step_tolerance * (x_max + opt.step_tolerance)
            && mu <= STEP_STOP_MAX_DAMPING;
        let mut admissible;
        let mut accepted;
        let mut new_cost;
        let mut rho;
        let mut retracted;
        let mut pred;
        let mut attempt = 0usize;
        loop {
            x_trial.copy_from_slice(&x);
            for (v, &c) in s.col_of_var.iter().enumerate() {
                if c != NONE {
                    x_trial[v] = x[v] + dx[c as usize];
                }
            }
            if let Some(sc) = step_check.filter(|_| attempt == 0) {
                let alpha = sc.max_step_scale(&x, &x_trial);
                if opt.damp_truncated_steps
                    && alpha < DAMPED_RESOLVE_BELOW
                    && damped_resolves < MAX_DAMPED_RESOLVES
                {
                    damped_resolves += 1;
                    lambda *= (1.0 / alpha).clamp(4.0, 1e3);
                    rejected_here = true;
                    continue 'outer;
                }
                if alpha < 1.0 && alpha > 0.0 {
                    for v in dx.iter_mut() {
                        *v *= alpha;
                    }
                    for (v, &c) in s.col_of_var.iter().enumerate() {
                        if c != NONE {
                            x_trial[v] = x[v] + dx[c as usize];
                        }
                    }
                }
            }
            admissible = step_check.is_none_or(|sc| sc.admissible(&x, &x_trial));
            accepted = false;
            new_cost = f64::INFINITY;
            rho = 0.0;
            // Decrease predicted by the undamped Gauss-Newton model.
            pred = {
                let t = Instant::now();
                jv(&s, &jac, &dx, &mut t_rows);
                let pred = -dot(&g, &dx) - half_sq(&t_rows);
                times.solve += secs(t);
                pred
            };
            retracted = false;
            if admissible {
                let t = Instant::now();
                if let Some(sc) = step_check.filter(|_| retracts) {
                    // Judged where the solver would go, with the Jacobian there: an accepted
                    // step needs no second evaluation (one projection per step in all).
                    sc.retract(&mut x_trial);
                    retracted = true;
                    admissible = sc.retracted_admissible();
                }
                times.evaluate += secs(t);
            }
            if admissible {
                let t = Instant::now();
                for (f, _) in families.iter_mut() {
                    f.prepare(&x_trial);
                }
                prepared_at_x = false;
                evaluate(families, &s, &x_trial, &mut r_trial, Some(&mut jac_trial));
                times.evaluate += secs(t);
                new_cost = half_sq(&r_trial);
                if new_cost.is_finite() {
                    rho = if pred > 0.0 {
                        (cost - new_cost) / pred
                    } else {
                        0.0
                    };
                    accepted = new_cost < cost || (small && new_cost <= cost);
                }
            }
            // Backtracking (`max_backtracks`): the same direction, half as far.
            if accepted || !admissible || small || attempt >= opt.max_backtracks {
                break;
            }
            if let Some(sc) = step_check.filter(|_| retracted) {
                sc.undo_retract();
            }
            attempt += 1;
            for v in dx.iter_mut() {
                *v *= 0.5;
            }
        }
        let record = IterationRecord {
            iteration: history.len(),
            cost,
            max_residual: max_res,
            step_norm,
            damping: mu,
            accepted,
            refactorized,
            pcg_iterations: iteration_pcg,
            seconds: secs(t_iter),
        };
        if let Some(cb) = opt.progress {
            cb(&record);
        }
        if let Some(cb) = progress {
            cb(&record);
        }
        history.push(record);

        if accepted {
            let rel_decrease = if cost > 0.0 {
                (cost - new_cost) / cost
            } else {
                0.0
            };
            std::mem::swap(&mut x, &mut x_trial);
            std::mem::swap(&mut r, &mut r_trial);
            std::mem::swap(&mut jac, &mut jac_trial);
            prepared_at_x = true;
            linearizations += 1;
            cost = new_cost;
            prev_max_res = max_res;
            max_res = max_abs(&r);
            assembled = false;
            let factor_mul = (1.0 - (2.0 * rho - 1.0).powi(3)).max(opt.min_damping_decrease);
            lambda = (lambda * factor_mul).max(opt.min_damping);
            nu = 2.0;
            if max_res <= opt.residual_tolerance {
                stop_reason = StopReason::ResidualTolerance;
                break;
            }
            if small {
                stop_reason = StopReason::StepTolerance;
                break;
            }
            // Damped by a search: after rejected steps, or re-solved with more damping.
            let search_damped =
                damped_resolves > 0 || (history.len() >= 2 && !history[history.len() - 2].accepted);
            if rel_decrease < opt.cost_tolerance
                && (opt.cost_tolerance_after_rejection || !search_damped)
            {
                stop_reason = StopReason::CostTolerance;
                break;
            }
        } else {
            if let Some(sc) = step_check.filter(|_| retracted) {
                sc.undo_retract();
            }
            // A rejected step this short (default: 1e-12 relative, a few thousand ulps)
            // cannot fail for nonlinearity (that is second order, ~1e-24 relative): the
            // cost is at its round-off floor. Stop instead of refactorizing in vain.
            let tiny =
                step_max <= NOISE_STEP_FACTOR * opt.step_tolerance * (x_max + opt.step_tolerance);
            if small || (tiny && mu <= STEP_STOP_MAX_DAMPING) {
                stop_reason = StopReason::StepTolerance;
                break;
            }
            // Likewise when the model's predicted decrease is below the round-off of the
            // cost itself (a nonzero-residual minimum): no step can be verified any more.
            if admissible && mu <= STEP_STOP_MAX_DAMPING && pred <= 16.0 * f64::EPSILON * cost {
                stop_reason = StopReason::CostTolerance;
                break;
            }
            rejected_here = true;
            lambda *= nu;
            nu *= 2.0;
            if lambda > MAX_DAMPING {
                stop_reason = StopReason::NoProgress;
                break;
            }
        }
    }

    let t = Instant::now();
    if !prepared_at_x {
        // Leave the families linearised at the returned point.
        for (f, _) in families.iter_mut() {
            f.prepare(&x);
        }
    }
    times.evaluate += secs(t);
    let family_costs = families
        .iter()
        .zip(&s.families)
        .map(|((f, _), lay)| {
            let rf = &r[lay.res_offset..lay.res_offset + lay.rows * lay.len];
            (f.name().to_string(), half_sq(rf))
        })
        .collect();
    x_out.copy_from_slice(&x);
    times.total = secs(t_total);
    let converged = matches!(
        stop_reason,
        StopReason::ResidualTolerance | StopReason::StepTolerance | StopReason::CostTolerance
    );
    let summary = SolveSummary {
        converged,
        stop_reason,
        iterations: history.len(),
        initial_cost,
        final_cost: cost,
        family_costs,
        history,
        times,
        n_variables: problem.n_variables,
        n_residuals: s.n_residuals,
        factorizations,
        factor_nnz: factor.as_ref().map_or(0, |f| f.nnz()),
        factor_flops: factor.as_ref().map_or(0.0, |f| f.flops()),
        n_free: n,
        jtj_nnz: pattern.nnz(),
        linearizations,
        pcg_iterations,
    };
    // Returning the factor's and the Jacobian's pages to the kernel takes a while (0.23 s
    // at a million f_cp unknowns, 4 ms at 16k): a pool thread does it while the caller
    // goes on with its results.
    let scratch = (h, jac, jac_trial, r, r_trial, t_rows);
    match workspace {
        Some(w) => {
            w.kept = Some(Kept {
                ordering: opt.ordering,
                parallel_factorization: opt.parallel_factorization,
                fixed: problem.fixed.clone(),
                structure: s,
                pattern,
                factor,
                fac_diag,
                fac_mu,
                pcg_gain,
            })
        }
        None => rayon::spawn(move || drop((factor, s, pattern))),
    }
    rayon::spawn(move || drop(scratch));
    Ok(summary)
}

/// JᵀJ (lower triangle) into `h` and Jᵀr into `g` at the current linearization, with
/// the diagonal `hdiag` and the damping scale `dscale` (the diagonal, floored at 1e-12
/// of its mean so that columns without entries still get damped).
fn assemble_system(
    s: &Structure,
    pattern: &LowerPattern,
    jac: &[f64],
    r: &[f64],
    h: &mut [f64],
    g: &mut [f64],
    hdiag: &mut [f64],
    dscale: &mut [f64],
) {
    let n = s.n_free;
    assemble(s, pattern, jac, r, h, g);
    for j in 0..n {
        hdiag[j] = h[pattern.col_ptr[j] as usize];
    }
    let mean = det_sum(n, |j| hdiag[j]) / n as f64;
    let floor = if mean > 0.0 && mean.is_finite() {
        1e-12 * mean
    } else {
        1.0
    };
    for j in 0..n {
        dscale[j] = hdiag[j].max(floor);
    }
}

/// Relative accuracy the PCG solve needs (an inexact Gauss-Newton step, after
/// Eisenstat and Walker), and whether this is expected to be the last step. Near a
/// zero-residual solution the next max|r| is about C·max|r|² with C = max|r| / prev²,
/// measured on the last step, and an error of η in the step adds about η·max|r|. So ask
/// for a tenth of the predicted residual (never below the stopping tolerance), relative
/// to max|r|; between `pcg_tolerance` and 1e-3. At a million unknowns this turns the
/// last two solves from 10 PCG iterations each into 2–4.
fn pcg_forcing(max_res: f64, prev_max_res: f64, opt: &SolverOptions) -> (f64, bool) {
    if !(prev_max_res > 0.0 && max_res > 0.0) {
        return (opt.pcg_tolerance, false);
    }
    let predicted_next = max_res / (prev_max_res * prev_max_res) * max_res * max_res;
    let target = predicted_next.max(opt.residual_tolerance);
    (
        // The lower bound kept at most 1e-3 (f64::min drops a NaN): clamp panics on an
        // inverted or NaN bound and the options are a library caller's numbers.
        (0.1 * target / max_res).clamp(opt.pcg_tolerance.min(1e-3), 1e-3),
        predicted_next <= opt.residual_tolerance,
    )
}

/// Preconditioned CG on (JᵀJ + μD) dx = -g with the stored factor as preconditioner,
/// to relative residual `tol`. Returns (converged, iterations, relative residual). Gives
/// up early when the observed rate says the iterations still needed cost more than the
/// refactorization they would save (`budget` iterations), or at `max_it`.
fn pcg_solve(
    s: &Structure,
    jac: &[f64],
    g: &[f64],
    dscale: &[f64],
    mu: f64,
    factor: &mut Factor,
    w: &mut Pcg,
    t_rows: &mut [f64],
    dx: &mut [f64],
    tol: f64,
    budget: usize,
    max_it: usize,
) -> (bool, usize, f64) {
    let n = g.len();
    let bnorm = norm(g);
    if bnorm == 0.0 {
        dx.fill(0.0);
        return (true, 0, 0.0);
    }
    for j in 0..n {
        dx[j] = 0.0;
        w.r[j] = -g[j];
    }
    w.z.copy_from_slice(&w.r);
    factor.solve_in_place(&mut w.z);
    w.p.copy_from_slice(&w.z);
    let mut rz = dot(&w.r, &w.z);
    for it in 1..=max_it {
        jv(s, jac, &w.p, t_rows);
        jtv(s, jac, t_rows, &mut w.q);
        for j in 0..n {
            w.q[j] += mu * dscale[j] * w.p[j];
        }
        let pq = dot(&w.p, &w.q);
        if pq.is_nan() || pq <= 0.0 || !rz.is_finite() {
            return (false, it, 1.0);
        }
        let alpha = rz / pq;
        for j in 0..n {
            dx[j] += alpha * w.p[j];
            w.r[j] -= alpha * w.q[j];
        }
        let rel = norm(&w.r) / bnorm;
        if rel <= tol {
            return (true, it, rel);
        }
        // JᵀJ of mesh problems is Laplacian-squared-like (condition ~N⁴), so an old
        // factor is a good preconditioner only once steps are tiny; a bad one shows at
        // once (residual barely moves), and is dropped after one iteration.
        if it == 1 && rel > 0.5 {
            return (false, it, rel);
        }
        if it >= 2 {
            // Geometric rate so far; iterations still needed at that rate. The ones done
            // are spent either way, so go on while the rest costs no more than the
            // refactorization it would save (`budget` iterations).
            let rate = rel.powf(1.0 / it as f64);
            if rate >= 1.0 || (tol.ln() - rel.ln()) / rate.ln() > budget as f64 {
                return (false, it, rel);
            }
        }
        w.z.copy_from_slice(&w.r);
        factor.solve_in_place(&mut w.z);
        let rz_new = dot(&w.r, &w.z);
        let beta = rz_new / rz;
        rz = rz_new;
        for j in 0..n {
            w.p[j] = w.z[j] + beta * w.p[j];
        }
    }
    (false, max_it, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pcg_forcing_follows_quadratic_convergence() {
        let opt = SolverOptions {
            residual_tolerance: 1e-14,
            ..SolverOptions::default()
        };
        // No history yet: the tight default.
        assert_eq!(
            pcg_forcing(1e-3, f64::NAN, &opt),
            (opt.pcg_tolerance, false)
        );
        // 1e-2 → 1e-4 (C = 1): next ≈ 1e-8, so η = 0.1·1e-8/1e-4 = 1e-5.
        let (eta, last) = pcg_forcing(1e-4, 1e-2, &opt);
        assert!((eta / 1e-5 - 1.0).abs() < 1e-12 && !last, "{eta}");
        // The last step: predicted 1e-16 is below the stopping tolerance, which rules.
        let (eta, last) = pcg_forcing(1e-8, 1e-4, &opt);
        assert!((eta / 1e-7 - 1.0).abs() < 1e-12 && last, "{eta}");
        // Linear convergence far out: capped at 1e-3; never looser than that.
        assert_eq!(pcg_forcing(0.5, 0.6, &opt).0, 1e-3);
        // Never tighter than pcg_tolerance.
        assert_eq!(pcg_forcing(1e-3, 1e3, &opt).0, opt.pcg_tolerance);
    }
}
