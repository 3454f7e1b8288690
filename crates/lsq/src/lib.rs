//! cpmesh-lsq: a general sparse nonlinear least-squares engine.
//!
//! A problem is a set of residual *families* ([`ResidualFamily`]); each family is a
//! list of small blocks of identical shape (for example one block per mesh edge). A
//! block names the variables it touches and writes its residual values and exact
//! Jacobian rows. The engine ([`solve`]) runs damped Gauss-Newton (Levenberg-Marquardt
//! damping) with JᵀJ assembled in parallel and factorized by faer's sparse Cholesky,
//! the symbolic analysis done once per sparsity pattern.
//!
//! Residual rows and Jacobian rows are scaled by sqrt(weight); fixed variables are
//! dropped from the linear system. Evaluation and JᵀJ assembly run on the rayon pool
//! and are deterministic: the same input gives the same bits for any thread count.
//!
//! The feature `per-thread-c-rand` (off by default) replaces the C library's
//! `rand`/`srand` for the whole process by a generator with one state per thread:
//! METIS draws its random numbers from `rand()`, and nested dissection runs METIS calls
//! on several threads at once, which with one process-wide state would make orderings
//! depend on timing (see `linear::c_rand`, which also says why exporting the symbols is
//! sound). It is off by default because a library must not replace a C function under
//! every program that links it (other C code may rely on the C library's own `rand`
//! sequence); the `cpmesh` binary crate turns it on, since it owns its process. Without
//! it nothing is replaced and METIS calls take turns: every graph is ordered by one
//! METIS call, as a one-thread run with the feature orders it (graphs of 4 096 nodes
//! or more are split and ordered in parallel only with the feature and two or more
//! threads). [`REPLACES_C_RAND`] says which way this build went.
//!
//! Fit a line `y = a t + b` to three points (one block per point, variables `[a, b]`):
//!
//! ```
//! use cpmesh_lsq::{Problem, ResidualFamily, SolverOptions, check_jacobian, solve};
//!
//! struct Line { pts: Vec<(f64, f64)> }
//! impl ResidualFamily for Line {
//!     fn name(&self) -> &str { "line" }
//!     fn len(&self) -> usize { self.pts.len() }
//!     fn rows(&self) -> usize { 1 }
//!     fn arity(&self) -> usize { 2 }
//!     fn variables(&self, _b: usize, vars: &mut [usize]) { vars.copy_from_slice(&[0, 1]); }
//!     fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
//!         let (t, y) = self.pts[b];
//!         r[0] = x[0] * t + x[1] - y;
//!         if let Some(j) = jac { j[0] = t; j[1] = 1.0; }
//!     }
//! }
//!
//! let mut line = Line { pts: vec![(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)] };
//! let mut x = vec![0.0, 0.0];
//! assert!(check_jacobian(&mut line, &x, 1e-6) < 1e-8);
//! let mut problem = Problem {
//!     n_variables: 2,
//!     families: vec![(Box::new(line), 1.0)],
//!     fixed: vec![],
//!     step_check: None,
//! };
//! let summary = solve(&mut problem, &mut x, &SolverOptions::default()).unwrap();
//! assert!(summary.converged);
//! assert!((x[0] - 2.0).abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12);
//! ```

mod continuation;
mod engine;
pub mod family;
mod kernels;
mod linear;
pub mod memory;
pub mod options;
mod structure;
pub mod summary;
mod supernodal;
mod targets;
mod workspace;

pub use continuation::{Continuation, RoundCost, StepLimit};
pub use family::{ResidualFamily, StepCheck};
pub use options::{Ordering, SolverOptions};
pub use summary::{IterationRecord, PhaseTimes, SolveSummary, StopReason};
pub use targets::Targets;
pub use workspace::Workspace;

/// Whether this build replaces the C library's `rand`/`srand` by per-thread generators
/// (the feature `per-thread-c-rand`; see the crate docs), so that nested dissection runs
/// METIS calls in parallel.
pub const REPLACES_C_RAND: bool = cfg!(feature = "per-thread-c-rand");

/// Errors are reserved for bad input (the solver itself reports through the summary).
#[derive(Debug, thiserror::Error)]
pub enum LsqError {
    #[error(
        "variable index {index} out of range (problem has {n} variables) in residual family '{family}', block {block}"
    )]
    VariableOutOfRange {
        family: String,
        block: usize,
        index: usize,
        n: usize,
    },
    #[error("non-finite initial value at variable {index}")]
    NonFiniteStart { index: usize },
    #[error("non-finite weight {weight} for residual family '{family}'")]
    BadWeight { family: String, weight: f64 },
    #[error("fixed-variable mask has length {got}, expected {expected}")]
    BadFixedMask { got: usize, expected: usize },
    #[error("start vector has length {got}, expected {expected} (n_variables)")]
    BadStartLength { got: usize, expected: usize },
    #[error("problem too large: {count} {what}")]
    TooLarge { what: &'static str, count: usize },
    /// The symbolic factorization says the numeric factor needs more memory than the
    /// cap ([`SolverOptions::max_factor_bytes`], or the machine's available memory).
    #[error(
        "the Cholesky factor of {unknowns} unknowns needs about {} ({entries} entries and scratch), above {cap}; nothing was allocated. Solve a coarser mesh (fewer faces), or raise the cap (`max_factor_memory` of cp.optimize and `cpmesh optimize`) if the machine has the memory",
        human_bytes(*.bytes)
    )]
    FactorTooLarge {
        unknowns: usize,
        entries: usize,
        bytes: u64,
        cap: FactorCap,
    },
}

/// Where the cap of a factor's memory came from (for the message).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FactorCap {
    /// [`SolverOptions::max_factor_bytes`].
    Option(u64),
    /// [`memory::available_bytes`] when the factor was made.
    Available(u64),
}

impl std::fmt::Display for FactorCap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            FactorCap::Option(b) => write!(f, "the cap of {} set in the options", human_bytes(b)),
            FactorCap::Available(b) => {
                write!(f, "the {} this machine has available", human_bytes(b))
            }
        }
    }
}

impl FactorCap {
    pub fn bytes(self) -> u64 {
        match self {
            FactorCap::Option(b) | FactorCap::Available(b) => b,
        }
    }
}

/// `1.5 GiB`, `320 MiB`, `12 KiB`, `900 bytes`.
pub fn human_bytes(b: u64) -> String {
    const UNITS: [(&str, u64); 3] = [("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)];
    for (name, size) in UNITS {
        if b >= size {
            return format!("{:.1} {name}", b as f64 / size as f64);
        }
    }
    format!("{b} bytes")
}

/// A nonlinear least-squares problem: minimise Σ_families weight · Σ_blocks |r_block(x)|².
pub struct Problem<'a> {
    pub n_variables: usize,
    /// (family, weight). The weight multiplies the squared residual (so residual rows are
    /// scaled by sqrt(weight)).
    pub families: Vec<(Box<dyn ResidualFamily + 'a>, f64)>,
    /// Variables held at their initial value: empty (none fixed) or one flag per variable.
    pub fixed: Vec<bool>,
    /// Optional guard on trial points (no triangle flips, surface not left behind...).
    pub step_check: Option<Box<dyn StepCheck + 'a>>,
}

/// Solve the problem in place, starting from and overwriting `x`.
///
/// Errors only for bad input (lengths, indices, non-finite start, negative or
/// non-finite weights); whether the solve converged is in the summary.
pub fn solve(
    problem: &mut Problem<'_>,
    x: &mut [f64],
    options: &SolverOptions,
) -> Result<SolveSummary, LsqError> {
    engine::run(problem, x, options, None, None)
}

/// [`solve`] with a progress callback that may borrow its environment (a pipeline
/// stage's context, a progress bar): called once per iteration with its record.
pub fn solve_with_progress(
    problem: &mut Problem<'_>,
    x: &mut [f64],
    options: &SolverOptions,
    progress: &(dyn Fn(&IterationRecord) + Sync),
) -> Result<SolveSummary, LsqError> {
    engine::run(problem, x, options, Some(progress), None)
}

/// [`solve`] keeping the ordering, the symbolic factorization and the last factor in
/// `workspace` for the next call, and reusing those of the previous call when the
/// problem has the same structure (see [`Workspace`]): for continuations, which solve
/// the same families at other weights, round after round.
pub fn solve_in(
    workspace: &mut Workspace,
    problem: &mut Problem<'_>,
    x: &mut [f64],
    options: &SolverOptions,
    progress: Option<&(dyn Fn(&IterationRecord) + Sync)>,
) -> Result<SolveSummary, LsqError> {
    engine::run(problem, x, options, progress, Some(workspace))
}

/// Check every block's analytic Jacobian of `family` against central finite differences at
/// `x`. Returns the largest error max |J_analytic - J_fd| / max(1, |J_fd|) over all entries.
///
/// `family.prepare(x)` is called once; the differences are taken with that reference
/// frozen, which is what the engine's Jacobian means. Each variable gets its own step
/// `step * max(1, |x_v|)`; a non-positive or non-finite `step` means 1e-6. A non-finite
/// value anywhere gives `f64::INFINITY`.
pub fn check_jacobian(family: &mut dyn ResidualFamily, x: &[f64], step: f64) -> f64 {
    use rayon::prelude::*;
    let step = if step > 0.0 && step.is_finite() {
        step
    } else {
        1e-6
    };
    family.prepare(x);
    let family: &dyn ResidualFamily = family;
    let (len, rows, arity) = (family.len(), family.rows(), family.arity());
    if len == 0 || rows == 0 || arity == 0 {
        return 0.0;
    }
    // Each task perturbs its own copy of x, so only a few tasks are made.
    let tasks = (4 * rayon::current_num_threads())
        .min(len.div_ceil(64))
        .max(1);
    let per = len.div_ceil(tasks);
    (0..tasks)
        .into_par_iter()
        .map(|t| {
            let mut xp = x.to_vec();
            let mut vars = vec![0usize; arity];
            let mut r = vec![0.0; rows];
            let mut jac = vec![0.0; rows * arity];
            let (mut rp, mut rm) = (vec![0.0; rows], vec![0.0; rows]);
            let mut worst = 0.0f64;
            for b in t * per..((t + 1) * per).min(len) {
                family.variables(b, &mut vars);
                if vars.iter().any(|&v| v >= x.len()) {
                    return f64::INFINITY;
                }
                family.evaluate(b, x, &mut r, Some(&mut jac));
                for (k, &v) in vars.iter().enumerate() {
                    if vars[..k].contains(&v) {
                        continue;
                    }
                    let h = step * x[v].abs().max(1.0);
                    xp[v] = x[v] + h;
                    family.evaluate(b, &xp, &mut rp, None);
                    xp[v] = x[v] - h;
                    family.evaluate(b, &xp, &mut rm, None);
                    xp[v] = x[v];
                    // The step actually taken (x ± h is rounded).
                    let hh = (x[v] + h) - (x[v] - h);
                    for i in 0..rows {
                        let fd = (rp[i] - rm[i]) / hh;
                        // A variable named twice in one block: its derivative is the
                        // sum of its slots' columns.
                        let an: f64 = (0..arity)
                            .filter(|&l| vars[l] == v)
                            .map(|l| jac[i * arity + l])
                            .sum();
                        let err = (an - fd).abs() / fd.abs().max(1.0);
                        worst = if err.is_nan() {
                            f64::INFINITY
                        } else {
                            worst.max(err)
                        };
                    }
                }
            }
            worst
        })
        .reduce(|| 0.0, f64::max)
}
