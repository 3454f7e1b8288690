//! The trial point of one step: the step cut to what the step check admits, retracted,
//! evaluated, and halved back (`max_backtracks`) while the cost does not decrease.

use super::{dot, half_sq, max_abs, norm, secs};
use crate::family::{ResidualFamily, StepCheck};
use crate::kernels::{evaluate, jv};
use crate::structure::{NONE, Structure, det_max};
use crate::{PhaseTimes, SolverOptions};
use std::time::Instant;

/// With `damp_truncated_steps`: a step cut below this fraction is solved again with
/// more damping, at most `MAX_DAMPED_RESOLVES` times per iteration.
const DAMPED_RESOLVE_BELOW: f64 = 0.1;
pub(super) const MAX_DAMPED_RESOLVES: usize = 8;
/// A small step only counts as convergence when the damping is not what made it small.
pub(super) const STEP_STOP_MAX_DAMPING: f64 = 1.0;

/// One point of the iteration: the variables, the residuals and the Jacobian there.
pub(super) struct Point {
    pub x: Vec<f64>,
    pub r: Vec<f64>,
    pub jac: Vec<f64>,
}

impl Point {
    pub fn new(x: Vec<f64>, s: &Structure) -> Self {
        Self {
            x,
            r: vec![0.0; s.n_residuals],
            jac: vec![0.0; s.n_jac],
        }
    }
}

/// What the trial reads.
pub(super) struct TrialInputs<'a> {
    pub s: &'a Structure,
    pub g: &'a [f64],
    pub cost: f64,
    /// The damping the step was solved at.
    pub mu: f64,
    pub step_check: Option<&'a dyn StepCheck>,
    /// Whether a step cut by the step check may be solved again with more damping.
    pub may_resolve_damped: bool,
}

/// How the trial went.
pub(super) struct Trial {
    /// Sizes of the step as solved (before cuts and halvings).
    pub step_norm: f64,
    pub step_max: f64,
    /// max |x| (or the step check's hint), the scale of the step tolerance.
    pub x_max: f64,
    /// The step is below the step tolerance and the damping did not make it so.
    pub small: bool,
    pub admissible: bool,
    pub accepted: bool,
    pub new_cost: f64,
    /// Actual over predicted decrease.
    pub rho: f64,
    /// Decrease predicted by the undamped Gauss-Newton model for the last step tried.
    pub pred: f64,
    /// The trial point was retracted by the step check (undo it if not accepted).
    pub retracted: bool,
}

pub(super) enum TrialOutcome {
    Judged(Trial),
    /// The step check cut the step to `alpha` of it: solve again with more damping.
    ResolveDamped {
        alpha: f64,
    },
}

/// The trial from `at` along `dx` into `trial` (families prepared there when it was
/// evaluated: `prepared_at_trial` is then set).
#[allow(clippy::too_many_arguments)]
pub(super) fn try_step(
    inp: &TrialInputs<'_>,
    families: &mut [(Box<dyn ResidualFamily + '_>, f64)],
    at: &Point,
    trial: &mut Point,
    dx: &mut [f64],
    t_rows: &mut [f64],
    opt: &SolverOptions,
    times: &mut PhaseTimes,
    prepared_at_trial: &mut bool,
) -> TrialOutcome {
    let s = inp.s;
    let n = s.n_free;
    let x = &at.x;
    let step_check = inp.step_check;
    let retracts = step_check.is_some_and(|sc| sc.retracts());
    let step_norm = norm(dx);
    // Max norms, not 2-norms: a step concentrated on a few vertices still matters
    // when |dx|₂/|x|₂ is below ε, because |x|₂ grows with √n (at a million variables
    // a 2-norm test stops while single vertices still move by 30 ulps).
    let step_max = max_abs(dx);
    let x_max = step_check
        .and_then(|sc| sc.norm_hint())
        .unwrap_or_else(|| det_max(n, |c| x[s.var_of_col[c] as usize].abs()));
    let small = step_max <= opt.step_tolerance * (x_max + opt.step_tolerance)
        && inp.mu <= STEP_STOP_MAX_DAMPING;
    let mut attempt = 0usize;
    loop {
        move_to(s, x, dx, &mut trial.x);
        if let Some(sc) = step_check.filter(|_| attempt == 0) {
            let alpha = sc.max_step_scale(x, &trial.x);
            if opt.damp_truncated_steps && alpha < DAMPED_RESOLVE_BELOW && inp.may_resolve_damped {
                return TrialOutcome::ResolveDamped { alpha };
            }
            if alpha < 1.0 && alpha > 0.0 {
                for v in dx.iter_mut() {
                    *v *= alpha;
                }
                move_to(s, x, dx, &mut trial.x);
            }
        }
        let mut admissible = step_check.is_none_or(|sc| sc.admissible(x, &trial.x));
        let mut accepted = false;
        let mut new_cost = f64::INFINITY;
        let mut rho = 0.0;
        let pred = {
            let t = Instant::now();
            jv(s, &at.jac, dx, t_rows);
            let pred = -dot(inp.g, dx) - half_sq(t_rows);
            times.solve += secs(t);
            pred
        };
        let mut retracted = false;
        if admissible {
            let t = Instant::now();
            if let Some(sc) = step_check.filter(|_| retracts) {
                // Judged where the solver would go, with the Jacobian there: an accepted
                // step needs no second evaluation (one projection per step in all).
                sc.retract(&mut trial.x);
                retracted = true;
                admissible = sc.retracted_admissible();
            }
            times.evaluate += secs(t);
        }
        if admissible {
            let t = Instant::now();
            for (f, _) in families.iter_mut() {
                f.prepare(&trial.x);
            }
            *prepared_at_trial = true;
            evaluate(families, s, &trial.x, &mut trial.r, Some(&mut trial.jac));
            times.evaluate += secs(t);
            new_cost = half_sq(&trial.r);
            if new_cost.is_finite() {
                rho = if pred > 0.0 {
                    (inp.cost - new_cost) / pred
                } else {
                    0.0
                };
                accepted = new_cost < inp.cost || (small && new_cost <= inp.cost);
            }
        }
        // Backtracking (`max_backtracks`): the same direction, half as far.
        if accepted || !admissible || small || attempt >= opt.max_backtracks {
            return TrialOutcome::Judged(Trial {
                step_norm,
                step_max,
                x_max,
                small,
                admissible,
                accepted,
                new_cost,
                rho,
                pred,
                retracted,
            });
        }
        if let Some(sc) = step_check.filter(|_| retracted) {
            sc.undo_retract();
        }
        attempt += 1;
        for v in dx.iter_mut() {
            *v *= 0.5;
        }
    }
}

/// x + dx on the free variables into `out` (the fixed ones copied).
fn move_to(s: &Structure, x: &[f64], dx: &[f64], out: &mut [f64]) {
    out.copy_from_slice(x);
    for (v, &c) in s.col_of_var.iter().enumerate() {
        if c != NONE {
            out[v] = x[v] + dx[c as usize];
        }
    }
}
