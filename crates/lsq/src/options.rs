use serde::{Deserialize, Serialize};

/// Fill-reducing ordering for the sparse Cholesky factorization.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Ordering {
    /// faer's approximate minimum degree.
    Amd,
    /// METIS nested dissection on the variable-block graph, expanded to the variables.
    #[default]
    NestedDissection,
}

/// Options of the damped Gauss-Newton engine. Every field has a documented default.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverOptions {
    /// Maximum number of Gauss-Newton iterations (accepted or rejected steps). Default 50.
    pub max_iterations: usize,
    /// Stop when the step norm |dx| <= step_tolerance * (|x| + step_tolerance). Default 1e-14.
    pub step_tolerance: f64,
    /// Stop when max |r_i| (weighted) <= residual_tolerance. Default 1e-15.
    pub residual_tolerance: f64,
    /// Stop when the relative cost decrease of an accepted step is below this. Default 1e-20.
    pub cost_tolerance: f64,
    /// Initial Levenberg-Marquardt damping, relative to the mean diagonal of JᵀJ. Default 1e-8.
    pub initial_damping: f64,
    /// Fill-reducing ordering. Default nested dissection.
    pub ordering: Ordering,
    /// Reuse the previous numeric factor as a preconditioner (PCG) when the Jacobian has
    /// barely changed, instead of refactorizing. Default true.
    pub reuse_factorization: bool,
    /// Print nothing; per-iteration progress goes through the callback only.
    #[serde(skip)]
    pub progress: Option<fn(&IterationRecordRef)>,
}

/// What the progress callback sees.
pub type IterationRecordRef = crate::summary::IterationRecord;

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            step_tolerance: 1e-14,
            residual_tolerance: 1e-15,
            cost_tolerance: 1e-20,
            initial_damping: 1e-8,
            ordering: Ordering::NestedDissection,
            reuse_factorization: true,
            progress: None,
        }
    }
}
