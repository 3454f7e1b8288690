//! cpmesh-lsq: a general sparse nonlinear least-squares engine.
//!
//! A problem is a set of residual *families* ([`ResidualFamily`]); each family is a
//! list of small blocks of identical shape (for example one block per mesh edge). A
//! block names the variables it touches and writes its residual values and exact
//! Jacobian rows. The engine ([`solve`]) runs damped Gauss-Newton (Levenberg-Marquardt
//! damping) with JᵀJ assembled in parallel and factorized by faer's sparse Cholesky,
//! the symbolic analysis done once per sparsity pattern.
//!
//! (A runnable example is added by the implementation; see `examples/`.)

pub mod family;
pub mod options;
pub mod summary;

pub use family::{ResidualFamily, StepCheck};
pub use options::{Ordering, SolverOptions};
pub use summary::{IterationRecord, PhaseTimes, SolveSummary, StopReason};

/// Errors are reserved for bad input (the solver itself reports through the summary).
#[derive(Debug, thiserror::Error)]
pub enum LsqError {
    #[error("variable index {index} out of range (problem has {n} variables) in residual family '{family}', block {block}")]
    VariableOutOfRange { family: String, block: usize, index: usize, n: usize },
    #[error("non-finite initial value at variable {index}")]
    NonFiniteStart { index: usize },
    #[error("non-finite weight {weight} for residual family '{family}'")]
    BadWeight { family: String, weight: f64 },
    #[error("fixed-variable mask has length {got}, expected {expected}")]
    BadFixedMask { got: usize, expected: usize },
}

/// A nonlinear least-squares problem: minimise Σ_families weight · Σ_blocks |r_block(x)|².
pub struct Problem<'a> {
    pub n_variables: usize,
    /// (family, weight). The weight multiplies the squared residual (so residual rows are
    /// scaled by sqrt(weight)).
    pub families: Vec<(Box<dyn ResidualFamily + 'a>, f64)>,
    /// Variables held at their initial value.
    pub fixed: Vec<bool>,
    /// Optional guard on trial points (no triangle flips, surface not left behind...).
    pub step_check: Option<Box<dyn StepCheck + 'a>>,
}

/// Solve the problem in place, starting from and overwriting `x`.
pub fn solve(problem: &mut Problem<'_>, x: &mut [f64], options: &SolverOptions) -> Result<SolveSummary, LsqError> {
    let _ = (problem, x, options);
    todo!("implemented by the lsq engine")
}

/// Check every block's analytic Jacobian of `family` against central finite differences at
/// `x`. Returns the largest error max |J_analytic - J_fd| / max(1, |J_fd|) over all entries.
pub fn check_jacobian(family: &mut dyn ResidualFamily, x: &[f64], step: f64) -> f64 {
    let _ = (family, x, step);
    todo!("implemented by the lsq engine")
}
