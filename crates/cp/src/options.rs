//! Options of the CP solver; they double as the `[stage.options]` of `cp.optimize`.

use cpmesh_lsq::Ordering;
use serde::{Deserialize, Serialize};

/// Which circle-packing functional to minimise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Energy {
    /// f_cp (eq. 4): vertex positions only, one residual per interior edge.
    Cp,
    /// f_bp (eq. 5): positions and one radius per vertex, one residual per edge; sparser
    /// normal equations and prescribed radii.
    #[default]
    Bp,
}

/// How boundary corners of ∂Φ are treated. A disk with marked corners has a conformal
/// modulus, so a CP mesh whose boundary follows ∂Φ exactly through fixed corners
/// generally does not exist; without marked points every disk is conformally equivalent
/// to every other, so sliding corners is the default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CornerMode {
    /// The mesh boundary vertex nearest each corner is pinned to the corner; the boundary
    /// term is relaxed by continuation if an exact CP mesh needs it.
    Pinned,
    /// Boundary vertices slide freely along ∂Φ, past corners.
    #[default]
    Slide,
}

/// Which boundary loops of the mesh are kept on ∂Φ. A planar domain with b boundaries
/// has 3b − 6 conformal moduli (b ≥ 3; one for a cylinder): a mesh whose every loop
/// follows ∂Φ exists only if its connectivity happens to match them. Leaving the inner
/// loops free on Φ (the paper's Great Court roof, Fig. 9c) lets the mesh choose them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryLoops {
    /// Only the outer loop (the longest) is kept on ∂Φ; the others move freely on Φ.
    #[default]
    Outer,
    /// Every loop is kept on ∂Φ.
    All,
}

/// Options of [`crate::optimize`]. Defaults follow the paper (λ1 = λ2 = λ3 = 1).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CpOptions {
    /// Functional: "bp" (default) or "cp".
    pub energy: Energy,
    /// λ1, weight of f_cp / f_bp. Default 1.
    pub weight_cp: f64,
    /// λ2, weight of f_prox. Default 1.
    pub weight_prox: f64,
    /// λ3, weight of f_prox∂. Default 1; lower it for cylinders and other meshes whose
    /// boundary cannot follow ∂Φ exactly.
    pub weight_boundary: f64,
    /// Gauss-Newton iterations over all rounds. Default 100.
    pub max_iterations: usize,
    /// Target for δ_bp; below it the mesh counts as an exact CP mesh. Where the mesh's
    /// double-precision floor of δ_bp is higher (very short edges far from the origin,
    /// see `delta_bp_roundoff`), the floor is the target and the summary says so.
    /// Default 1e-12.
    pub cp_tolerance: f64,
    /// Corner treatment. Default "slide".
    pub corners: CornerMode,
    /// Which boundary loops are kept on ∂Φ. Default "outer".
    pub boundary_loops: BoundaryLoops,
    /// The input must lie near Φ: the largest distance of an input vertex to Φ, relative
    /// to the input's bounding-box diagonal, above which the input is refused before
    /// solving (a mesh of another object, or in other units). Default 0.05.
    pub max_reference_distance: f64,
    /// A boundary point of ∂Φ is a corner when its tangent turns by more than this many
    /// degrees. Default 60: the zigzag of a structured grid's boundary (turns of ~40°)
    /// is not a corner, a rectangle's corner (90°) is.
    pub corner_angle_deg: f64,
    /// Relax the boundary term (λ3 → λ3/100 → … → 0) when the first solve stalls, so an
    /// exact CP mesh is reached with the boundary as close to ∂Φ as possible. Default true.
    pub relax_boundary: bool,
    /// Initial weight of the fading fairness term of the continuation that restarts a
    /// stalled solve from the input mesh; 0 disables it. Default 1.
    pub fairness_weight: f64,
    /// Largest vertex move per step, relative to its shortest edge. Default 20. Steps are
    /// also shortened short of the first face reaching zero area, and a face may never
    /// turn 90° from its input orientation; those guards, not this bound, keep steps
    /// safe, since a Gauss-Newton step on a large structured start moves vertices by many
    /// edge lengths (a bound of ½ edge took 14 instead of 5 steps at 44k unknowns; at a
    /// million unknowns the boundary vertices slide ~30 edges, and a bound of 10 took 7
    /// instead of 5 steps).
    pub max_step_fraction: f64,
    /// Vertex indices whose positions stay fixed.
    pub fixed_vertices: Vec<u32>,
    /// (vertex, radius) pairs with prescribed sphere radii (energy "bp" only).
    pub prescribed_radii: Vec<(u32, f64)>,
    /// Solve the first round on Φ: vertices move in their tangent planes and are
    /// projected back onto Φ (boundary vertices onto ∂Φ) after every step, so the
    /// proximity terms hold exactly and the normal equations are a third (f_bp: a
    /// quarter) smaller. Continuation rounds always use full coordinates. Default true.
    pub on_surface: bool,
    /// Fill-reducing ordering for the sparse Cholesky factorization. Default auto
    /// (minimum degree below 30 000 unknowns, nested dissection above).
    pub ordering: Ordering,
}

impl Default for CpOptions {
    fn default() -> Self {
        Self {
            energy: Energy::Bp,
            weight_cp: 1.0,
            weight_prox: 1.0,
            weight_boundary: 1.0,
            max_iterations: 100,
            cp_tolerance: 1e-12,
            corners: CornerMode::Slide,
            boundary_loops: BoundaryLoops::Outer,
            max_reference_distance: 0.05,
            corner_angle_deg: 60.0,
            relax_boundary: true,
            fairness_weight: 1.0,
            max_step_fraction: 20.0,
            fixed_vertices: Vec::new(),
            prescribed_radii: Vec::new(),
            on_surface: true,
            ordering: Ordering::Auto,
        }
    }
}
