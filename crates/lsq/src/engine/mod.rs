//! The damped Gauss-Newton (Levenberg-Marquardt) loop, in named steps: `setup` (input
//! checks, ordering, symbolic analysis), `step` (the damped linear solve behind the
//! `step::LinearSolver` trait: numeric factorization or PCG with the last factor),
//! `trial` (the trial point, its checks and backtracking), `stop` (the stop rules), and
//! here the damping update and the loop that ties them together.

mod setup;
mod step;
mod stop;
mod trial;

use crate::linear::{Factor, FactorError};
use crate::structure::{LowerPattern, Structure, det_max, det_sum};
use crate::workspace::{Kept, Workspace};
use crate::{
    FactorCap, IterationRecord, LsqError, PhaseTimes, Problem, SolveSummary, SolverOptions,
    StopReason,
};
use std::time::Instant;
use step::{DampedStep, NormalSystem, StepInputs, StepSolve};
use trial::{MAX_DAMPED_RESOLVES, Point, TrialInputs, TrialOutcome};

/// Damping above this (relative to diag JᵀJ) means the steps are pure, vanishing
/// gradient steps: the engine gives up with NoProgress.
const MAX_DAMPING: f64 = 1e16;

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

/// What the summary counts besides the iterations.
#[derive(Default)]
pub(super) struct Counters {
    pub factorizations: usize,
    pub linearizations: usize,
    pub pcg_iterations: usize,
}

/// Levenberg-Marquardt parameter λ (trust part, Nielsen's update). The damping in the
/// system is μ = max(λ · |r|/|r0|, min_damping): proportional to the residual norm (Fan
/// & Yuan), so on zero-residual problems the damping vanishes with the residual and
/// Gauss-Newton keeps its quadratic rate even along nearly singular directions.
struct Damping {
    lambda: f64,
    nu: f64,
}

impl Damping {
    fn new(opt: &SolverOptions) -> Self {
        Self {
            lambda: opt.initial_damping.max(opt.min_damping),
            nu: 2.0,
        }
    }

    /// μ at residual scale |r|/|r0| = `scale`.
    fn mu(&self, scale: f64, opt: &SolverOptions) -> f64 {
        (self.lambda * scale).max(opt.min_damping)
    }

    fn after_accept(&mut self, rho: f64, opt: &SolverOptions) {
        let factor_mul = (1.0 - (2.0 * rho - 1.0).powi(3)).max(opt.min_damping_decrease);
        self.lambda = (self.lambda * factor_mul).max(opt.min_damping);
        self.nu = 2.0;
    }

    fn after_reject(&mut self) {
        self.lambda *= self.nu;
        self.nu *= 2.0;
    }

    /// Not positive definite at this damping: more, at least 1e-10 in μ.
    fn after_not_positive_definite(&mut self, scale: f64) {
        self.lambda = (self.lambda * self.nu).max(1e-10 / scale.max(1e-300));
        self.nu *= 2.0;
    }

    /// The step check cut the step to `alpha`: damp in proportion.
    fn before_damped_resolve(&mut self, alpha: f64) {
        self.lambda *= (1.0 / alpha).clamp(4.0, 1e3);
    }

    fn exhausted(&self) -> bool {
        self.lambda > MAX_DAMPING
    }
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
    let block_vars = setup::validate(problem, x_out)?;
    let dims = setup::family_dims(problem);

    // --- structure, ordering, symbolic factorization (once per pattern) ---
    let t = Instant::now();
    let (s, pattern, kept_factor) =
        setup::structure(problem, &dims, block_vars, opt, workspace.as_deref_mut())?;
    let n = s.n_free;
    let symbolic_before_factor = secs(t);
    let factor_cap = setup::factor_cap(opt);

    let step_check = problem.step_check.as_deref();
    let families = &mut problem.families;
    let mut at = Point::new(x_out.to_vec(), &s);
    let mut trial = Point::new(at.x.clone(), &s);
    let mut sys = NormalSystem::new(n, pattern.nnz());
    let mut dx = vec![0.0; n];
    let mut t_rows = vec![0.0; s.n_residuals];

    let (mut stepper, factor_secs, first) = first_linearization(
        families,
        &s,
        &pattern,
        &mut at,
        &mut sys,
        kept_factor,
        opt,
        factor_cap,
    )?;
    times.symbolic = symbolic_before_factor + factor_secs;
    times.evaluate += first.0;
    times.assemble += first.1;

    let mut counters = Counters {
        linearizations: 1,
        ..Counters::default()
    };
    let mut prepared_at_x = true;
    let mut cost = half_sq(&at.r);
    let mut max_res = max_abs(&at.r);
    // max|r| before the last accepted step (for the quadratic-convergence estimate).
    let mut prev_max_res = f64::NAN;
    let initial_cost = cost;
    let mut history: Vec<IterationRecord> = Vec::new();
    let mut damping = Damping::new(opt);
    let res_scale = |cost: f64| {
        if initial_cost > 0.0 {
            (cost / initial_cost).sqrt().min(1.0)
        } else {
            1.0
        }
    };
    // Whether the normal equations describe the linearization at x (the first one was
    // assembled beside the symbolic factorization).
    let mut assembled = n > 0;
    // After a rejected step the system is refactorized with the new damping, never
    // re-solved with the old factor (the spec's retry rule).
    let mut rejected_here = false;
    // Damped re-solves of the current iteration (`damp_truncated_steps`).
    let mut damped_resolves = 0usize;
    let start_admissible = step_check.is_none_or(|sc| sc.start_admissible(&at.x));
    let stop_reason = loop {
        if let Some(stop) = stop::before_step(
            max_res,
            start_admissible,
            n,
            &history,
            cost,
            initial_cost,
            opt,
        ) {
            break stop;
        }
        let t_iter = Instant::now();
        if !rejected_here {
            damped_resolves = 0;
        }
        if !assembled {
            let t = Instant::now();
            sys.assemble(&s, &pattern, &at.jac, &at.r);
            assembled = true;
            stepper.current = false;
            rejected_here = false;
            times.assemble += secs(t);
        }
        let scale = res_scale(cost);

        // --- the damped step: PCG with the old factor, or a fresh factorization ---
        let inputs = StepInputs {
            s: &s,
            pattern: &pattern,
            jac: &at.jac,
            max_res,
            prev_max_res,
            reuse_allowed: !rejected_here,
        };
        let solved = stepper.solve(
            &inputs,
            &mut sys,
            damping.mu(scale, opt),
            opt,
            &mut dx,
            &mut t_rows,
            &mut times,
            &mut counters,
        );
        let (mu, refactorized, iteration_pcg) = match solved {
            StepSolve::Solved {
                mu,
                refactorized,
                pcg_iterations,
            } => (mu, refactorized, pcg_iterations),
            StepSolve::NotPositiveDefinite => {
                // Not positive definite at this damping (singular JᵀJ and round-off):
                // more damping, same linearization, no iteration spent.
                damping.after_not_positive_definite(scale);
                if damping.exhausted() {
                    break StopReason::NoProgress;
                }
                continue;
            }
        };

        // --- trial point ---
        let trial_inputs = TrialInputs {
            s: &s,
            g: &sys.g,
            cost,
            mu,
            step_check,
            may_resolve_damped: damped_resolves < MAX_DAMPED_RESOLVES,
        };
        let mut prepared_at_trial = false;
        let outcome = trial::try_step(
            &trial_inputs,
            families,
            &at,
            &mut trial,
            &mut dx,
            &mut t_rows,
            opt,
            &mut times,
            &mut prepared_at_trial,
        );
        if prepared_at_trial {
            prepared_at_x = false;
        }
        let tr = match outcome {
            TrialOutcome::Judged(tr) => tr,
            TrialOutcome::ResolveDamped { alpha } => {
                damped_resolves += 1;
                damping.before_damped_resolve(alpha);
                rejected_here = true;
                continue;
            }
        };
        let record = IterationRecord {
            iteration: history.len(),
            cost,
            max_residual: max_res,
            step_norm: tr.step_norm,
            damping: mu,
            accepted: tr.accepted,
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

        if tr.accepted {
            let rel_decrease = if cost > 0.0 {
                (cost - tr.new_cost) / cost
            } else {
                0.0
            };
            std::mem::swap(&mut at, &mut trial);
            prepared_at_x = true;
            counters.linearizations += 1;
            cost = tr.new_cost;
            prev_max_res = max_res;
            max_res = max_abs(&at.r);
            assembled = false;
            damping.after_accept(tr.rho, opt);
            if let Some(stop) =
                stop::after_accept(&tr, max_res, rel_decrease, damped_resolves, &history, opt)
            {
                break stop;
            }
        } else {
            if let Some(sc) = step_check.filter(|_| tr.retracted) {
                sc.undo_retract();
            }
            if let Some(stop) = stop::after_reject(&tr, mu, cost, opt) {
                break stop;
            }
            rejected_here = true;
            damping.after_reject();
            if damping.exhausted() {
                break StopReason::NoProgress;
            }
        }
    };

    let t = Instant::now();
    if !prepared_at_x {
        // Leave the families linearised at the returned point.
        for (f, _) in families.iter_mut() {
            f.prepare(&at.x);
        }
    }
    times.evaluate += secs(t);
    x_out.copy_from_slice(&at.x);
    let finished = Finished {
        stop_reason,
        initial_cost,
        cost,
        history,
        counters,
    };
    let summary = summarize(
        problem, &s, &pattern, &stepper, &at.r, finished, times, t_total,
    );
    keep_or_drop(
        workspace,
        problem,
        opt,
        s,
        pattern,
        stepper,
        (sys.h, at, trial, t_rows),
    );
    Ok(summary)
}

/// The step solver and the first linearization: the symbolic factorization (one core:
/// faer's analysis and the task plan are sequential) beside the first evaluation and
/// assembly (the other core); a kept factor needs no analysis. Returns the stepper, the
/// factor's analysis seconds and the first evaluation's and assembly's seconds.
#[allow(clippy::too_many_arguments)]
fn first_linearization(
    families: &mut [(Box<dyn crate::ResidualFamily + '_>, f64)],
    s: &Structure,
    pattern: &LowerPattern,
    at: &mut Point,
    sys: &mut NormalSystem,
    kept_factor: Option<step::KeptFactor>,
    opt: &SolverOptions,
    factor_cap: FactorCap,
) -> Result<(DampedStep<Factor>, f64, (f64, f64)), LsqError> {
    let n = s.n_free;
    let mut linearize = || {
        let t = Instant::now();
        for (f, _) in families.iter_mut() {
            f.prepare(&at.x);
        }
        crate::kernels::evaluate(families, s, &at.x, &mut at.r, Some(&mut at.jac));
        let evaluate_secs = secs(t);
        let t = Instant::now();
        if n > 0 {
            sys.assemble(s, pattern, &at.jac, &at.r);
        }
        (evaluate_secs, secs(t))
    };
    Ok(match kept_factor {
        Some(kept) => {
            let mut stepper = DampedStep::new(kept.factor, n);
            if kept.fac_diag.len() == n {
                stepper.fac_diag = kept.fac_diag;
            }
            (stepper.fac_mu, stepper.pcg_gain) = (kept.fac_mu, kept.pcg_gain);
            (stepper, 0.0, linearize())
        }
        None => {
            let ((factor, factor_secs), first) = rayon::join(
                || {
                    let t = Instant::now();
                    let f = (n > 0).then(|| {
                        Factor::new(pattern, opt.parallel_factorization, factor_cap.bytes())
                    });
                    (f, secs(t))
                },
                linearize,
            );
            let factor = factor
                .transpose()
                .map_err(|e| factor_error(e, n, factor_cap))?;
            (DampedStep::new(factor, n), factor_secs, first)
        }
    })
}

/// The factor could not be made: too large for the cap, or faer's own failure.
fn factor_error(e: FactorError, n: usize, cap: FactorCap) -> LsqError {
    match e {
        FactorError::TooLarge { entries, bytes } => LsqError::FactorTooLarge {
            unknowns: n,
            entries,
            bytes,
            cap,
        },
        FactorError::Faer(e) => LsqError::TooLarge {
            what: match e {
                faer::sparse::FaerError::OutOfMemory => "Cholesky factor (out of memory)",
                _ => "Cholesky factor entries (index overflow)",
            },
            count: n,
        },
    }
}

/// How the loop ended.
struct Finished {
    stop_reason: StopReason,
    initial_cost: f64,
    cost: f64,
    history: Vec<IterationRecord>,
    counters: Counters,
}

#[allow(clippy::too_many_arguments)]
fn summarize(
    problem: &Problem<'_>,
    s: &Structure,
    pattern: &LowerPattern,
    stepper: &DampedStep<Factor>,
    r: &[f64],
    finished: Finished,
    mut times: PhaseTimes,
    t_total: Instant,
) -> SolveSummary {
    let family_costs = problem
        .families
        .iter()
        .zip(&s.families)
        .map(|((f, _), lay)| {
            let rf = &r[lay.res_offset..lay.res_offset + lay.rows * lay.len];
            (f.name().to_string(), half_sq(rf))
        })
        .collect();
    times.total = secs(t_total);
    let converged = matches!(
        finished.stop_reason,
        StopReason::ResidualTolerance | StopReason::StepTolerance | StopReason::CostTolerance
    );
    let factor = stepper.factor.as_ref();
    SolveSummary {
        converged,
        stop_reason: finished.stop_reason,
        iterations: finished.history.len(),
        initial_cost: finished.initial_cost,
        final_cost: finished.cost,
        family_costs,
        history: finished.history,
        times,
        n_variables: problem.n_variables,
        n_residuals: s.n_residuals,
        factorizations: finished.counters.factorizations,
        factor_nnz: factor.map_or(0, |f| f.nnz()),
        factor_flops: factor.map_or(0.0, |f| f.flops()),
        n_free: s.n_free,
        jtj_nnz: pattern.nnz(),
        linearizations: finished.counters.linearizations,
        pcg_iterations: finished.counters.pcg_iterations,
    }
}

/// The structure and factor into the workspace for the next solve, or dropped. Returning
/// the factor's and the Jacobian's pages to the kernel takes a while (0.23 s at a
/// million f_cp unknowns, 4 ms at 16k): a pool thread does it while the caller goes on
/// with its results.
fn keep_or_drop(
    workspace: Option<&mut Workspace>,
    problem: &Problem<'_>,
    opt: &SolverOptions,
    s: Structure,
    pattern: LowerPattern,
    stepper: DampedStep<Factor>,
    scratch: (Vec<f64>, Point, Point, Vec<f64>),
) {
    match workspace {
        Some(w) => {
            w.kept = Some(Kept {
                ordering: opt.ordering,
                parallel_factorization: opt.parallel_factorization,
                fixed: problem.fixed.clone(),
                structure: s,
                pattern,
                factor: stepper.factor,
                fac_diag: stepper.fac_diag,
                fac_mu: stepper.fac_mu,
                pcg_gain: stepper.pcg_gain,
            })
        }
        None => rayon::spawn(move || drop((stepper, s, pattern))),
    }
    rayon::spawn(move || drop(scratch));
}
