use serde::{Deserialize, Serialize};

/// Fill-reducing ordering for the sparse Cholesky factorization.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Ordering {
    /// Minimum degree below [`Ordering::AUTO_NESTED_DISSECTION_FROM`] unknowns, nested
    /// dissection from there on. Below it METIS's own run costs more than its smaller
    /// fill saves, and minimum degree's larger supernodes factor faster per flop
    /// (measured, 2 cores: f_bp at 16k unknowns 0.087 s with AMD against 0.099 s with
    /// ND, f_cp 0.130 against 0.153 s; at 100k ND wins, 0.68 against 0.75 s and 1.13
    /// against 1.49 s; even around 35k free unknowns).
    #[default]
    Auto,
    /// faer's approximate minimum degree.
    Amd,
    /// METIS nested dissection on the variable-block graph, expanded to the variables.
    NestedDissection,
    /// The first `variables` free unknowns first, then nested dissection of the rest on
    /// the graph their elimination leaves, if no two of their blocks are coupled (else
    /// plain nested dissection). For problems of points that only meet per-panel
    /// unknowns (planes as unknowns: the tri-hex panels), where eliminating the points
    /// is nearly free: measured at 30k faces, 6.2 Gflop per factorization with plain
    /// nested dissection, see the tri-hex crate for this ordering's.
    EliminateFirst { variables: usize },
}

impl Ordering {
    /// Free unknowns from which `Auto` uses nested dissection.
    pub const AUTO_NESTED_DISSECTION_FROM: usize = 30_000;
}

/// Options of the damped Gauss-Newton engine. Every field has a documented default.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverOptions {
    /// Maximum number of Gauss-Newton iterations (accepted or rejected steps). Default 50.
    pub max_iterations: usize,
    /// Stop when the largest step component max|dx_j| <= step_tolerance * (max|x_j| +
    /// step_tolerance): no variable moves by more than a few ulps. Default 1e-14.
    pub step_tolerance: f64,
    /// Stop when max |r_i| (weighted) <= residual_tolerance. Default 1e-15.
    pub residual_tolerance: f64,
    /// Stop when the relative cost decrease of an accepted step is below this. Default 1e-20.
    pub cost_tolerance: f64,
    /// Whether `cost_tolerance` also judges a step accepted right after rejected ones
    /// or after damped re-solves (`damp_truncated_steps`). That step was damped by the
    /// search for the damping, so its small gain may measure
    /// the damping rather than a stall: for a round that must converge, false (the CP
    /// solver's λ2 = 0 polish: a first step after four rejections, at μ 5e2, gained 1e-4
    /// of the cost, and the same round then gained 1e13 in 13 iterations); for a round
    /// that only has to settle, a step that needed such damping is a fair sign that it
    /// has. Default true.
    pub cost_tolerance_after_rejection: bool,
    /// Initial Levenberg-Marquardt damping μ. The damped system is (JᵀJ + μD) dx = -Jᵀr
    /// with D = diag(JᵀJ), each entry floored at 1e-12 × its mean, so μ is relative.
    /// Default 1e-8.
    pub initial_damping: f64,
    /// Fill-reducing ordering. Default auto (minimum degree for small systems, nested
    /// dissection for large ones).
    pub ordering: Ordering,
    /// Reuse the previous numeric factor as a preconditioner (PCG) when the Jacobian has
    /// barely changed, instead of refactorizing: only when the PCG iterations predicted
    /// from the change of diag(JᵀJ) cost less than a factorization (a flop/byte model
    /// of both, so the choice never depends on timings). Default true.
    pub reuse_factorization: bool,
    /// PCG (factor reuse): the tightest relative residual a linear solve is asked for.
    /// Each solve asks only for what the next Gauss-Newton step can use (a tenth of
    /// the predicted next residual relative to the current one, at most 1e-3), and
    /// never less accurate than this. Default 1e-10.
    pub pcg_tolerance: f64,
    /// PCG (factor reuse): iteration cap; PCG gives up earlier when its observed rate
    /// says the cap will not be reached, and the system is refactorized. Default 25.
    pub max_pcg_iterations: usize,
    /// PCG (factor reuse) is only tried when diag(JᵀJ) moved by at most this much
    /// (relative 2-norm) since the factor was made. Default 0.1.
    pub reuse_threshold: f64,
    /// Lower bound on the relative damping μ. Positive so that a singular JᵀJ still
    /// has positive pivots; small enough not to slow quadratic convergence. Default 1e-12.
    pub min_damping: f64,
    /// Numeric factorization over the elimination tree in parallel (cpmesh's own
    /// supernodal kernel on faer's symbolic structure and dense kernels). false: faer's
    /// sequential supernodal factorization. Both are bit-for-bit reproducible whatever
    /// the number of threads. Default true.
    pub parallel_factorization: bool,
    /// A rejected step (its cost did not decrease) is halved and tried again up to this
    /// many times before the damping is raised: each retry costs an evaluation (and a
    /// retraction), not a factorization, and the iteration counts once. For steps that
    /// a kinked constraint bends away from the linear model (points retracted onto a
    /// polyhedral surface, which cross its edges mid-step); the CP solver uses 2 on a
    /// polyhedral Φ (measured on the AcrossRiver terrain remeshed, round on Φ: 85
    /// iterations with 0, 17 with 2). Default 0 (Levenberg-Marquardt as published).
    pub max_backtracks: usize,
    /// When the step check ([`crate::StepCheck::max_step_scale`]) would cut a step below
    /// a tenth of its length, solve again with more damping (λ × 1/scale, at least ×4,
    /// up to 8 times, no iteration spent) instead of taking the cut-down step: a step
    /// cut that far is dominated by nearly singular directions, and the damped step is
    /// the trust-region step a cut one only imitates (measured on the AcrossRiver
    /// terrain remeshed: Gauss-Newton steps of 2.3e4 on a 4.3e3 extent were cut to
    /// 1e-2…1e-7 of their length and the cost stalled at 3.3e5; with the re-solve it
    /// fell to 1e-15). Default false.
    pub damp_truncated_steps: bool,
    /// Checkpoints `(k, factor)`: stop after `k` iterations (accepted or rejected)
    /// unless the cost has fallen below its start / `factor` by then; judged after an
    /// accepted step (a run of rejected ones searches for the damping, and the step
    /// that ends it may gain fast: the check waits for it). For a round that a
    /// continuation hands on from when it stalls: a damped Gauss-Newton solve that is
    /// on its way to a zero residual gains orders of magnitude in its first iterations,
    /// one that creeps gains a few times, and its iterations are better spent on the
    /// next round. Default: none.
    pub min_progress: Vec<(usize, f64)>,
    /// `Some((w, factor))`: from iteration 2w on, stop once the cost fell by less than
    /// `factor` over the last `w` iterations (judged after accepted steps too). For the
    /// same rounds as `min_progress`, later: a solve that gained fast at first and then
    /// creeps towards a nonzero minimum. Default None.
    pub min_window_progress: Option<(usize, f64)>,
    /// `Some(n)`: stop once `n` steps in a row were rejected after at least one was
    /// accepted. For the same rounds as `min_progress`: a solve whose linear model keeps
    /// failing where it had worked (the damping rises ×2, ×4, ×8 … per rejection) has
    /// met a fold of its constraint, and a continuation does better from there. A run
    /// of rejections before the first accepted step (the search for the damping) does
    /// not count. Default None.
    pub max_rejections_after_progress: Option<usize>,
    /// After an accepted step with gain ratio ρ (actual over predicted decrease) the
    /// damping is multiplied by max(1 − (2ρ − 1)³, this): Nielsen's update, whose
    /// published floor is 1/3. A lower floor lets a solve whose first steps needed
    /// heavy damping reach Gauss-Newton's rate sooner when the model keeps predicting
    /// well. Default 1/3.
    pub min_damping_decrease: f64,
    /// Refuse a Cholesky factor that needs more bytes than this (values and scratch,
    /// known from the symbolic factorization before anything large is allocated).
    /// `None`: the memory the machine has available when the factor is made
    /// ([`crate::memory::available_bytes`]), so that a solve too large for the machine
    /// stops with [`crate::LsqError::FactorTooLarge`] instead of being killed by the
    /// kernel's out-of-memory killer or swapping for hours.
    pub max_factor_bytes: Option<u64>,
    /// Print nothing; per-iteration progress goes through the callback only.
    #[serde(skip)]
    pub progress: Option<fn(&IterationRecordRef)>,
}

/// What the progress callback sees.
pub type IterationRecordRef = crate::summary::IterationRecord;

impl SolverOptions {
    /// Stopping rules for one round of a continuation (a fading regularization weight,
    /// as the planar-panel generators use): relative cost decrease below 1e-6, steps
    /// below 1e-9 of the coordinates, or 25 iterations. The fading terms leave a
    /// nonzero residual, where Gauss-Newton converges only linearly (about 30
    /// iterations to a 1e-10 decrease at 20k faces, for digits no one uses). A round
    /// only has to settle the solution at its weights to a few digits; the hard
    /// residual (weight 1, e.g. planarity) converges quadratically within it, and the
    /// continuation checks that residual itself.
    pub fn continuation_round() -> Self {
        Self {
            step_tolerance: 1e-9,
            cost_tolerance: 1e-6,
            max_iterations: 25,
            ..Self::default()
        }
    }

    /// [`SolverOptions::continuation_round`] for continuations of many rounds whose
    /// weight falls by orders of magnitude per round (the planar-panel generators): a
    /// round stops once an accepted step gains less than 1 % of the cost. Each round
    /// only has to bring the solution near its weights' minimum, the next one starts
    /// from there, and the hard residual converges quadratically once the weights are
    /// small. Measured on both panel generators at 10k faces: 58 and 108
    /// factorizations with the 1e-6 rule, 22 and 13 with 1e-2, the same final
    /// planarity, shifts within 0.1 % of L.
    pub fn fading_round() -> Self {
        Self {
            cost_tolerance: 1e-2,
            ..Self::continuation_round()
        }
    }
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            step_tolerance: 1e-14,
            residual_tolerance: 1e-15,
            cost_tolerance: 1e-20,
            initial_damping: 1e-8,
            ordering: Ordering::Auto,
            reuse_factorization: true,
            pcg_tolerance: 1e-10,
            max_pcg_iterations: 25,
            reuse_threshold: 0.1,
            min_damping: 1e-12,
            parallel_factorization: true,
            min_progress: Vec::new(),
            min_window_progress: None,
            max_rejections_after_progress: None,
            min_damping_decrease: 1.0 / 3.0,
            cost_tolerance_after_rejection: true,
            max_backtracks: 0,
            damp_truncated_steps: false,
            progress: None,
            max_factor_bytes: None,
        }
    }
}
