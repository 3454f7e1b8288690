//! Continuations: the same residual families solved round after round at other
//! weights (a fading regularization, as the planar-panel generators use), each round
//! starting where the last one ended.

use crate::{
    IterationRecord, LsqError, PhaseTimes, Problem, ResidualFamily, SolveSummary, SolverOptions,
    StepCheck, Workspace, solve_in,
};

/// What one round of a continuation cost: a row of its time table.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct RoundCost {
    /// Gauss-Newton iterations (accepted or rejected steps).
    pub iterations: usize,
    /// Numeric Cholesky factorizations (the rest of the steps reused one by PCG).
    pub factorizations: usize,
    /// The round's solve by phase; `phases.total` is its wall time.
    pub phases: PhaseTimes,
    /// Size of the linear system and of its Cholesky factor (entries, and Σ_j |L_j|²
    /// operations per numeric factorization): what one factorization costs.
    pub n_free: usize,
    pub factor_nnz: usize,
    pub factor_flops: f64,
}

impl RoundCost {
    pub fn of(summary: &SolveSummary) -> Self {
        Self {
            iterations: summary.iterations,
            factorizations: summary.factorizations,
            phases: summary.times.clone(),
            n_free: summary.n_free,
            factor_nnz: summary.factor_nnz,
            factor_flops: summary.factor_flops,
        }
    }
}

/// A trust region in the variables' own units: the engine shortens every step so that
/// no variable moves by more than `limit`.
///
/// Why: in a continuation whose regularization fades, some directions are nearly free
/// (a point sliding in its panel's plane); the Gauss-Newton step along them is long,
/// the model is wrong that far out, and Levenberg-Marquardt only finds that out through
/// rejected steps, each costing a factorization. A shortened step along the same
/// direction is usually accepted at once.
pub struct StepLimit {
    pub limit: f64,
}

impl StepCheck for StepLimit {
    fn admissible(&self, _x_old: &[f64], _x_new: &[f64]) -> bool {
        true
    }
    fn max_step_scale(&self, x_old: &[f64], x_new: &[f64]) -> f64 {
        let longest = x_old
            .iter()
            .zip(x_new)
            .map(|(a, b)| (b - a).abs())
            .fold(0.0, f64::max);
        if longest > self.limit {
            self.limit / longest
        } else {
            1.0
        }
    }
}

/// Runs the rounds of a continuation with one [`Workspace`] (so ordering and symbolic
/// factorization are made once for all rounds) and adds up their phase times.
///
/// ```
/// use cpmesh_lsq::{Continuation, ResidualFamily, SolverOptions};
///
/// /// r = x - t: pulls x to t (weight fading), against r = x (weight 1).
/// struct Pull(f64);
/// impl ResidualFamily for Pull {
///     fn name(&self) -> &str { "pull" }
///     fn len(&self) -> usize { 1 }
///     fn rows(&self) -> usize { 1 }
///     fn arity(&self) -> usize { 1 }
///     fn variables(&self, _b: usize, v: &mut [usize]) { v[0] = 0; }
///     fn evaluate(&self, _b: usize, x: &[f64], r: &mut [f64], j: Option<&mut [f64]>) {
///         r[0] = x[0] - self.0;
///         if let Some(j) = j { j[0] = 1.0; }
///     }
/// }
/// let mut c = Continuation::new(SolverOptions::fading_round());
/// let mut x = vec![1.0];
/// for w in [1.0, 1e-2, 1e-4] {
///     let families: Vec<(Box<dyn ResidualFamily>, f64)> =
///         vec![(Box::new(Pull(0.0)), 1.0), (Box::new(Pull(1.0)), w)];
///     let s = c.round(1, families, &mut x).unwrap();
///     assert!(s.converged);
/// }
/// // The minimizer of x² + w (x − 1)² is w / (1 + w); a round stops once a step
/// // gains less than 1 % of the cost, the Levenberg-Marquardt damping (1e-8
/// // relative) leaves ~1e-10 of a 1e-2 step.
/// assert!((x[0] - 1e-4 / (1.0 + 1e-4)).abs() < 1e-9);
/// assert_eq!(c.workspace().reuses(), 2);
/// ```
pub struct Continuation {
    workspace: Workspace,
    options: SolverOptions,
    step_limit: Option<f64>,
    /// Phase times added up over the rounds so far.
    pub times: PhaseTimes,
}

impl Continuation {
    /// Every round is solved with `options` (typically [`SolverOptions::fading_round`]).
    pub fn new(options: SolverOptions) -> Self {
        Self {
            workspace: Workspace::new(),
            options,
            step_limit: None,
            times: PhaseTimes::default(),
        }
    }

    /// Shorten every step so that no variable moves by more than `limit` ([`StepLimit`]).
    pub fn with_step_limit(mut self, limit: f64) -> Self {
        self.step_limit = Some(limit);
        self
    }

    /// One round: the families (with their weights) on `n_variables` unknowns, no
    /// variable fixed, starting from and overwriting `x`.
    pub fn round<'a>(
        &mut self,
        n_variables: usize,
        families: Vec<(Box<dyn ResidualFamily + 'a>, f64)>,
        x: &mut [f64],
    ) -> Result<SolveSummary, LsqError> {
        self.round_with_progress(n_variables, families, x, None)
    }

    /// [`Continuation::round`] with a per-iteration progress callback.
    pub fn round_with_progress<'a>(
        &mut self,
        n_variables: usize,
        families: Vec<(Box<dyn ResidualFamily + 'a>, f64)>,
        x: &mut [f64],
        progress: Option<&(dyn Fn(&IterationRecord) + Sync)>,
    ) -> Result<SolveSummary, LsqError> {
        let mut problem = Problem {
            n_variables,
            families,
            fixed: Vec::new(),
            step_check: self
                .step_limit
                .map(|limit| Box::new(StepLimit { limit }) as Box<dyn StepCheck>),
        };
        let summary = solve_in(
            &mut self.workspace,
            &mut problem,
            x,
            &self.options,
            progress,
        )?;
        self.times.add(&summary.times);
        Ok(summary)
    }

    pub fn workspace(&self) -> &Workspace {
        &self.workspace
    }
}
