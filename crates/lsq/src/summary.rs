use serde::Serialize;

/// Seconds spent in each phase. The first evaluation and assembly run beside the
/// symbolic factorization (on the other core), so the phases can add up to a little
/// more than `total`.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PhaseTimes {
    /// Residual and Jacobian evaluation, including `prepare` (projections).
    pub evaluate: f64,
    /// Building JᵀJ and Jᵀr.
    pub assemble: f64,
    /// Ordering and symbolic factorization (once per pattern).
    pub symbolic: f64,
    /// Numeric Cholesky factorizations.
    pub numeric: f64,
    /// Triangular solves and PCG iterations.
    pub solve: f64,
    /// Everything.
    pub total: f64,
}

impl PhaseTimes {
    /// Add another solve's times (phase by phase).
    pub fn add(&mut self, other: &PhaseTimes) {
        self.evaluate += other.evaluate;
        self.assemble += other.assemble;
        self.symbolic += other.symbolic;
        self.numeric += other.numeric;
        self.solve += other.solve;
        self.total += other.total;
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct IterationRecord {
    pub iteration: usize,
    /// Cost ½Σ w r² at the start of the iteration.
    pub cost: f64,
    /// Largest |weighted residual| at the start of the iteration.
    pub max_residual: f64,
    pub step_norm: f64,
    pub damping: f64,
    pub accepted: bool,
    /// Whether the step came from a fresh factorization (false: PCG with an old factor).
    pub refactorized: bool,
    /// PCG iterations spent in this iteration (including a failed reuse attempt).
    pub pcg_iterations: usize,
    pub seconds: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    ResidualTolerance,
    StepTolerance,
    CostTolerance,
    MaxIterations,
    /// Damping grew without bound: no admissible descent step could be found.
    NoProgress,
    /// The cost fell by less than [`crate::SolverOptions::min_progress`] asks in its
    /// first iterations, or than [`crate::SolverOptions::min_window_progress`] asks
    /// over its last ones.
    SlowProgress,
    /// The starting point itself fails the step check
    /// ([`crate::StepCheck::start_admissible`]), so no step from it can pass: the
    /// solve returns before its first iteration.
    InadmissibleStart,
}

/// What a solve did. Returned instead of an error whether or not it converged.
#[derive(Debug, Clone, Serialize)]
pub struct SolveSummary {
    pub converged: bool,
    pub stop_reason: StopReason,
    pub iterations: usize,
    pub initial_cost: f64,
    pub final_cost: f64,
    /// Final cost per family: (name, ½ w Σ r²).
    pub family_costs: Vec<(String, f64)>,
    pub history: Vec<IterationRecord>,
    pub times: PhaseTimes,
    pub n_variables: usize,
    pub n_residuals: usize,
    pub factorizations: usize,
    /// Nonzeros in the Cholesky factor (0 if none was made).
    pub factor_nnz: usize,
    /// Free (not fixed) variables: the size of the linear system.
    pub n_free: usize,
    /// Stored entries of the lower triangle of JᵀJ.
    pub jtj_nnz: usize,
    /// Points at which the Jacobian was evaluated (start plus accepted steps).
    pub linearizations: usize,
    /// Total PCG iterations spent reusing old factors.
    pub pcg_iterations: usize,
    /// Operation count Σ_j |L_j|² of one numeric factorization (0 if none).
    pub factor_flops: f64,
}
