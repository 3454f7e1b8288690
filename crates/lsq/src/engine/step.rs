//! The damped step (JᵀJ + μD) dx = −g: the normal equations of one linearization, and
//! their solve by a fresh numeric factorization or by PCG with the last factor as
//! preconditioner, whichever the cost model predicts to be cheaper.

use super::{dot, norm, secs};
use crate::PhaseTimes;
use crate::SolverOptions;
use crate::kernels::{assemble, jtv, jv};
use crate::linear::{Factor, NotPositiveDefinite};
use crate::structure::{LowerPattern, Structure, det_sum};
use std::time::Instant;

/// Prior for the PCG rate per unit change of diag(JᵀJ) (see the reuse decision).
pub(super) const INITIAL_PCG_GAIN: f64 = 2e3;

/// A sparse Cholesky solver in the two steps the engine needs: the symbolic analysis is
/// made once per pattern (when the solver is built), `factorize` is the numeric step at
/// each damping, and `solve_in_place` applies the inverse (also as the PCG
/// preconditioner).
pub(crate) trait LinearSolver {
    /// Numeric factorization of the matrix with pattern `p` and lower-triangle values.
    fn factorize(&mut self, p: &LowerPattern, values: &[f64]) -> Result<(), NotPositiveDefinite>;
    /// Overwrite `rhs` with A⁻¹ rhs for the last factorized A.
    fn solve_in_place(&mut self, rhs: &mut [f64]);
    /// Whether the last numeric factorization succeeded (a preconditioner exists).
    fn is_factorized(&self) -> bool;
    /// What one refactorization costs, in PCG iterations (a flop/byte model).
    fn refactor_cost_in_pcg_iterations(&self) -> f64;
}

impl LinearSolver for Factor {
    fn factorize(&mut self, p: &LowerPattern, values: &[f64]) -> Result<(), NotPositiveDefinite> {
        Factor::factorize(self, p, values)
    }
    fn solve_in_place(&mut self, rhs: &mut [f64]) {
        Factor::solve_in_place(self, rhs)
    }
    fn is_factorized(&self) -> bool {
        self.valid
    }
    fn refactor_cost_in_pcg_iterations(&self) -> f64 {
        Factor::refactor_cost_in_pcg_iterations(self)
    }
}

/// JᵀJ (lower triangle) and Jᵀr at one linearization, with the diagonal and the damping
/// scale D.
pub(super) struct NormalSystem {
    pub h: Vec<f64>,
    pub g: Vec<f64>,
    pub hdiag: Vec<f64>,
    pub dscale: Vec<f64>,
}

impl NormalSystem {
    pub fn new(n: usize, nnz: usize) -> Self {
        Self {
            h: vec![0.0; nnz],
            g: vec![0.0; n],
            hdiag: vec![0.0; n],
            dscale: vec![0.0; n],
        }
    }

    /// JᵀJ into `h` and Jᵀr into `g`, with the diagonal `hdiag` and the damping scale
    /// `dscale` (the diagonal, floored at 1e-12 of its mean so that columns without
    /// entries still get damped).
    pub fn assemble(&mut self, s: &Structure, pattern: &LowerPattern, jac: &[f64], r: &[f64]) {
        let n = s.n_free;
        assemble(s, pattern, jac, r, &mut self.h, &mut self.g);
        for j in 0..n {
            self.hdiag[j] = self.h[pattern.col_ptr[j] as usize];
        }
        let mean = det_sum(n, |j| self.hdiag[j]) / n as f64;
        let floor = if mean > 0.0 && mean.is_finite() {
            1e-12 * mean
        } else {
            1.0
        };
        for j in 0..n {
            self.dscale[j] = self.hdiag[j].max(floor);
        }
    }
}

/// A factor kept by a workspace from the previous solve, with what the reuse rule
/// needs to know about it.
pub(super) struct KeptFactor {
    pub factor: Option<Factor>,
    pub fac_diag: Vec<f64>,
    pub fac_mu: f64,
    pub pcg_gain: f64,
}

struct Pcg {
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
}

/// How one damped step was solved.
pub(super) enum StepSolve {
    /// `dx` holds the step, solved at damping `mu`.
    Solved {
        mu: f64,
        refactorized: bool,
        pcg_iterations: usize,
    },
    /// The damped matrix was not positive definite (singular JᵀJ and round-off).
    NotPositiveDefinite,
}

/// The step solver's state across iterations: the factor, the diagonal and damping it
/// was made at, and the learned PCG rate.
pub(super) struct DampedStep<F: LinearSolver> {
    pub factor: Option<F>,
    pub fac_diag: Vec<f64>,
    pub fac_mu: f64,
    /// The PCG rate per unit of relative change of diag(JᵀJ) since the factor: measured
    /// on perturbed mesh problems at 1e3–2e3 (cp, bp; 16k–1M unknowns), learned per
    /// solve (and kept with the factor).
    pub pcg_gain: f64,
    /// Whether the factor was made for the current linearization.
    pub current: bool,
    pcg: Pcg,
}

/// What the step solve reads: the linearization and the convergence so far.
pub(super) struct StepInputs<'a> {
    pub s: &'a Structure,
    pub pattern: &'a LowerPattern,
    pub jac: &'a [f64],
    pub max_res: f64,
    pub prev_max_res: f64,
    /// PCG with the old factor is allowed (not right after a rejected step: the
    /// system is then refactorized with the new damping, the spec's retry rule).
    pub reuse_allowed: bool,
}

impl<F: LinearSolver> DampedStep<F> {
    pub fn new(factor: Option<F>, n: usize) -> Self {
        Self {
            factor,
            fac_diag: vec![0.0; n],
            fac_mu: 0.0,
            pcg_gain: INITIAL_PCG_GAIN,
            current: false,
            pcg: Pcg {
                r: vec![0.0; n],
                z: vec![0.0; n],
                p: vec![0.0; n],
                q: vec![0.0; n],
            },
        }
    }

    /// The step at damping `mu` into `dx`: PCG with the last factor when its predicted
    /// iterations cost less than a refactorization, otherwise (or when PCG fails) a
    /// fresh factorization at `mu`. Adds to `times` and to the counters.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        inp: &StepInputs<'_>,
        sys: &mut NormalSystem,
        mu: f64,
        opt: &SolverOptions,
        dx: &mut [f64],
        t_rows: &mut [f64],
        times: &mut PhaseTimes,
        counters: &mut super::Counters,
    ) -> StepSolve {
        let mut pcg_iterations = 0;
        if inp.reuse_allowed
            && opt.reuse_factorization
            && self.factor_ref().is_factorized()
            && !self.current
            && let Some(attempt) = self.try_pcg(inp, sys, mu, opt, dx, t_rows, times, counters)
        {
            pcg_iterations = attempt.iterations;
            if let Some(mu) = attempt.solved_at {
                return StepSolve::Solved {
                    mu,
                    refactorized: false,
                    pcg_iterations,
                };
            }
        }
        if !self.refactorize(inp.pattern, sys, mu, dx, times, counters) {
            return StepSolve::NotPositiveDefinite;
        }
        StepSolve::Solved {
            mu,
            refactorized: true,
            pcg_iterations,
        }
    }

    fn factor_ref(&self) -> &F {
        self.factor.as_ref().expect("n > 0 has a factor")
    }

    /// PCG with the old factor when the cost model predicts it cheaper than a
    /// refactorization; `None` when it is not tried.
    #[allow(clippy::too_many_arguments)]
    fn try_pcg(
        &mut self,
        inp: &StepInputs<'_>,
        sys: &NormalSystem,
        mu: f64,
        opt: &SolverOptions,
        dx: &mut [f64],
        t_rows: &mut [f64],
        times: &mut PhaseTimes,
        counters: &mut super::Counters,
    ) -> Option<PcgAttempt> {
        let n = sys.g.len();
        let change = {
            let num = det_sum(n, |j| (sys.hdiag[j] - self.fac_diag[j]).powi(2)).sqrt();
            let den = det_sum(n, |j| self.fac_diag[j].powi(2)).sqrt();
            if den > 0.0 { num / den } else { f64::INFINITY }
        };
        // Predicted PCG rate: the preconditioned operator is I + E with ‖E‖ roughly
        // proportional to how far JᵀJ moved since the factor was made; the constant
        // (ill-conditioning amplifies the change) is learned from the last PCG
        // solve. PCG is used only when the predicted iterations cost less than a
        // refactorization (a deterministic flop/byte model, no clocks).
        let rate = self.pcg_gain * change;
        let budget = self.factor_ref().refactor_cost_in_pcg_iterations();
        let (tol, last_step) = pcg_forcing(inp.max_res, inp.prev_max_res, opt);
        // A fresh factor also serves the steps after this one, so short of the last
        // step PCG must cost at most half a refactorization.
        let budget = if last_step { budget } else { 0.5 * budget };
        let predicted = if rate < 0.5 {
            (tol.ln() / rate.ln()).ceil()
        } else {
            f64::INFINITY
        };
        if !(change <= opt.reuse_threshold && predicted <= budget) {
            return None;
        }
        // Solve with at least the factor's damping: in nearly singular directions the
        // preconditioned spectrum is μ_new/μ_fac, so a smaller μ would cost many CG
        // iterations, while a slightly larger one is just a valid LM step.
        let mu = mu.max(self.fac_mu);
        let t = Instant::now();
        let budget_its = budget.ceil().max(1.0) as usize;
        let factor = self.factor.as_mut().expect("n > 0 has a factor");
        let (ok, its, rel) = pcg_solve(
            inp.s,
            inp.jac,
            &sys.g,
            &sys.dscale,
            mu,
            factor,
            &mut self.pcg,
            t_rows,
            dx,
            tol,
            budget_its,
            opt.max_pcg_iterations,
        );
        counters.pcg_iterations += its;
        times.solve += secs(t);
        if its > 0 && change > 0.0 && rel > 0.0 {
            // Observed rate per iteration, as a multiple of the change.
            self.pcg_gain = rel.powf(1.0 / its as f64) / change;
        }
        Some(PcgAttempt {
            solved_at: ok.then_some(mu),
            iterations: its,
        })
    }

    /// A fresh numeric factorization at damping `mu` and the step from it into `dx`;
    /// false when the damped matrix is not positive definite.
    fn refactorize(
        &mut self,
        pattern: &LowerPattern,
        sys: &mut NormalSystem,
        mu: f64,
        dx: &mut [f64],
        times: &mut PhaseTimes,
        counters: &mut super::Counters,
    ) -> bool {
        let n = sys.g.len();
        let t = Instant::now();
        for j in 0..n {
            sys.h[pattern.col_ptr[j] as usize] = sys.hdiag[j] + mu * sys.dscale[j];
        }
        let factor = self.factor.as_mut().expect("n > 0 has a factor");
        let res = factor.factorize(pattern, &sys.h);
        counters.factorizations += 1;
        times.numeric += secs(t);
        if res.is_err() {
            self.current = false;
            return false;
        }
        self.current = true;
        self.fac_diag.copy_from_slice(&sys.hdiag);
        self.fac_mu = mu;
        let t = Instant::now();
        for j in 0..n {
            dx[j] = -sys.g[j];
        }
        factor.solve_in_place(dx);
        times.solve += secs(t);
        true
    }
}

/// A PCG solve that was tried: the damping it solved at (`None`: it did not converge
/// within its budget) and the iterations it spent.
struct PcgAttempt {
    solved_at: Option<f64>,
    iterations: usize,
}

/// Relative accuracy the PCG solve needs (an inexact Gauss-Newton step, after
/// Eisenstat and Walker), and whether this is expected to be the last step. Near a
/// zero-residual solution the next max|r| is about C·max|r|² with C = max|r| / prev²,
/// measured on the last step, and an error of η in the step adds about η·max|r|. So ask
/// for a tenth of the predicted residual (never below the stopping tolerance), relative
/// to max|r|; between `pcg_tolerance` and 1e-3. At a million unknowns this turns the
/// last two solves from 10 PCG iterations each into 2–4.
pub(super) fn pcg_forcing(max_res: f64, prev_max_res: f64, opt: &SolverOptions) -> (f64, bool) {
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
#[allow(clippy::too_many_arguments)]
fn pcg_solve<F: LinearSolver>(
    s: &Structure,
    jac: &[f64],
    g: &[f64],
    dscale: &[f64],
    mu: f64,
    factor: &mut F,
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
