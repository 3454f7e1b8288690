//! When the iteration stops: before a step (tolerance reached, no progress), after an
//! accepted step and after a rejected one.

use super::trial::{STEP_STOP_MAX_DAMPING, Trial};
use crate::{IterationRecord, SolverOptions, StopReason};

/// A rejected step shorter than this many step tolerances means round-off, not a bad model.
const NOISE_STEP_FACTOR: f64 = 100.0;

/// Before the next step.
pub(super) fn before_step(
    max_res: f64,
    start_admissible: bool,
    n_free: usize,
    history: &[IterationRecord],
    cost: f64,
    initial_cost: f64,
    opt: &SolverOptions,
) -> Option<StopReason> {
    if max_res <= opt.residual_tolerance {
        return Some(StopReason::ResidualTolerance);
    }
    if !start_admissible {
        return Some(StopReason::InadmissibleStart);
    }
    if n_free == 0 {
        return Some(StopReason::StepTolerance);
    }
    let k = history.len();
    if k >= opt.max_iterations {
        return Some(StopReason::MaxIterations);
    }
    // Progress is judged after an accepted step only: a run of rejected ones
    // searches for the damping, and the step that ends it may gain fast.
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
        return Some(StopReason::SlowProgress);
    }
    // A run of rejected steps after progress: the linear model failed this often
    // where it had worked (the damping rose ×2^(n(n+1)/2)).
    if let Some(n) = opt.max_rejections_after_progress
        && k > n
        && history[k - n..].iter().all(|r| !r.accepted)
        && history[..k - n].iter().any(|r| r.accepted)
    {
        return Some(StopReason::SlowProgress);
    }
    None
}

/// After an accepted step (`history` includes it) that decreased the cost by
/// `rel_decrease` (relative) to a max residual of `max_res`; `damped_resolves` in this
/// iteration.
pub(super) fn after_accept(
    trial: &Trial,
    max_res: f64,
    rel_decrease: f64,
    damped_resolves: usize,
    history: &[IterationRecord],
    opt: &SolverOptions,
) -> Option<StopReason> {
    if max_res <= opt.residual_tolerance {
        return Some(StopReason::ResidualTolerance);
    }
    if trial.small {
        return Some(StopReason::StepTolerance);
    }
    // Damped by a search: after rejected steps, or re-solved with more damping.
    let search_damped =
        damped_resolves > 0 || (history.len() >= 2 && !history[history.len() - 2].accepted);
    if rel_decrease < opt.cost_tolerance && (opt.cost_tolerance_after_rejection || !search_damped) {
        return Some(StopReason::CostTolerance);
    }
    None
}

/// After a rejected step at damping `mu` from a point of cost `cost`.
pub(super) fn after_reject(
    trial: &Trial,
    mu: f64,
    cost: f64,
    opt: &SolverOptions,
) -> Option<StopReason> {
    // A rejected step this short (default: 1e-12 relative, a few thousand ulps)
    // cannot fail for nonlinearity (that is second order, ~1e-24 relative): the
    // cost is at its round-off floor. Stop instead of refactorizing in vain.
    let tiny = trial.step_max
        <= NOISE_STEP_FACTOR * opt.step_tolerance * (trial.x_max + opt.step_tolerance);
    if trial.small || (tiny && mu <= STEP_STOP_MAX_DAMPING) {
        return Some(StopReason::StepTolerance);
    }
    // Likewise when the model's predicted decrease is below the round-off of the
    // cost itself (a nonzero-residual minimum): no step can be verified any more.
    if trial.admissible && mu <= STEP_STOP_MAX_DAMPING && trial.pred <= 16.0 * f64::EPSILON * cost {
        return Some(StopReason::CostTolerance);
    }
    None
}
