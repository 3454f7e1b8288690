//! The almost-rhombic solve: damped Gauss-Newton ([`cpmesh_lsq`]) on
//!
//! F = λ_bp f_bp + λ_prox f_prox + λ_∂ f_prox∂ + μ f_beauty
//!
//! with unknowns (x, y, z, r) per vertex. f_bp (r_i + r_j − l_ij per edge) makes the
//! spheres touch; the quad condition l01 + l23 = l12 + l30 is not a residual of its own,
//! because the alternating sum of a quad's four f_bp residuals *is* its quad condition
//! (the radii cancel), so f_bp = 0 implies it; it is measured instead. The beauty term
//! (r_i − r_j per edge) cannot vanish and would keep f_bp from vanishing too, so it is
//! faded out: a first round with weight μ picks a mesh with even radii, a second with
//! μ = 0 from there makes f_bp, f_prox and f_prox∂ zero (the problem is
//! underdetermined: 4V unknowns against about 2V + V + B equations, so the second round
//! lands on an exact mesh next to the beautified one).
//!
//! Corners of ∂Φ (where its tangent turns by more than [`CORNER_ANGLE_DEG`]) each hold
//! the nearest boundary vertex, moved onto the corner and fixed there: f_prox∂ has no
//! tangent to linearize at a corner, and a vertex sliding round it stalls the solve
//! (measured on a bump over a square: 50 iterations to 1e-7 without, exact with).

use crate::derived::{RhombicQuality, measure};
use crate::quad::{QuadMeshError, QuadTopology};
use crate::residuals::{RadiusJumpTerm, STRIDE};
use cpmesh_cp::residuals::{BoundaryTerm, BpEdgeTerm, ProximityTerm};
use cpmesh_lsq::{
    IterationRecord, PhaseTimes, Problem, ResidualFamily, SolverOptions, StopReason, Workspace,
    solve_in,
};
use cpmesh_surface::ReferenceSurface;
use glam::DVec3;
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;

/// The bar of the three exactness numbers (quad condition, sphere touching, contact
/// concyclicity): 1e-12, as for an exact CP mesh (δ_bp).
pub const EXACT_BAR: f64 = 1e-12;

/// Turn of ∂Φ's tangent from which a boundary point is a corner whose nearest vertex is
/// pinned to it.
pub const CORNER_ANGLE_DEG: f64 = 30.0;

/// Weights and budget of the solve.
#[derive(Debug, Clone, Serialize)]
pub struct RhombicOptions {
    /// λ_bp: spheres touching on every edge.
    pub weight_bp: f64,
    /// λ_prox: vertices on Φ.
    pub weight_prox: f64,
    /// λ_∂: boundary vertices on ∂Φ.
    pub weight_boundary: f64,
    /// μ of the first round (0: no beauty round).
    pub beauty_weight: f64,
    /// Gauss-Newton iterations per round.
    pub max_iterations: usize,
}

impl Default for RhombicOptions {
    fn default() -> Self {
        Self {
            weight_bp: 1.0,
            weight_prox: 1.0,
            weight_boundary: 1.0,
            beauty_weight: 0.01,
            max_iterations: 50,
        }
    }
}

/// What one round did.
#[derive(Debug, Clone, Serialize)]
pub struct RoundReport {
    pub label: &'static str,
    pub beauty_weight: f64,
    pub iterations: usize,
    pub stop_reason: StopReason,
    /// max |r_i + r_j − l_ij| / l_ij at the round's end.
    pub sphere_touching: f64,
    pub radius_jump_max: f64,
}

/// The solver's report, returned whether or not the result is exact.
#[derive(Debug, Clone, Serialize)]
pub struct RhombicSummary {
    pub n_vertices: usize,
    pub n_quads: usize,
    pub n_edges: usize,
    pub n_variables: usize,
    /// Gauss-Newton iterations over all rounds.
    pub iterations: usize,
    pub factorizations: usize,
    /// The three exactness numbers ≤ [`EXACT_BAR`] and positive radii.
    pub exact: bool,
    /// Why not exact (empty when exact).
    pub failures: Vec<String>,
    pub initial: RhombicQuality,
    pub quality: RhombicQuality,
    pub rounds: Vec<RoundReport>,
    /// Vertices pinned to corners of ∂Φ (0-based).
    pub pinned_corners: Vec<u32>,
    /// Solver phases summed over the rounds.
    pub times: PhaseTimes,
    /// Measuring the quality (projections, contact circles) between rounds.
    pub measure_seconds: f64,
    pub seconds: f64,
}

/// The optimized mesh, its sphere radii and the report.
#[derive(Debug, Clone)]
pub struct RhombicResult {
    pub positions: Vec<DVec3>,
    pub radii: Vec<f64>,
    pub topology: QuadTopology,
    pub summary: RhombicSummary,
}

/// Bad input (the solve itself reports through the summary).
#[derive(Debug, thiserror::Error)]
pub enum RhombicError {
    #[error(transparent)]
    Mesh(#[from] QuadMeshError),
    #[error("solver input: {0}")]
    Lsq(#[from] cpmesh_lsq::LsqError),
    #[error("{0}")]
    Option(String),
    #[error("the start mesh has a zero-length edge ({a}, {b}) (0-based vertices)")]
    ZeroEdge { a: u32, b: u32 },
}

/// Start radii: half the mean length of each vertex's edges.
fn start_radii(positions: &[DVec3], topo: &QuadTopology) -> Vec<f64> {
    let mut sum = vec![0.0; positions.len()];
    let mut count = vec![0usize; positions.len()];
    for &[a, b] in &topo.edges {
        let l = (positions[a as usize] - positions[b as usize]).length();
        for v in [a, b] {
            sum[v as usize] += l;
            count[v as usize] += 1;
        }
    }
    sum.iter()
        .zip(&count)
        .map(|(s, &c)| if c > 0 { 0.5 * s / c as f64 } else { 0.0 })
        .collect()
}

/// Moves the boundary vertex nearest to each corner of ∂Φ onto it (when it is within
/// the mean edge length of it) and returns those vertices.
fn pin_corners(
    positions: &mut [DVec3],
    boundary: &[u32],
    topo: &QuadTopology,
    surface: &dyn ReferenceSurface,
) -> Vec<u32> {
    let mean_edge = topo
        .edges
        .iter()
        .map(|&[a, b]| (positions[a as usize] - positions[b as usize]).length())
        .sum::<f64>()
        / topo.edges.len().max(1) as f64;
    let mut pinned: Vec<u32> = Vec::new();
    for c in surface.boundary_corners(CORNER_ANGLE_DEG.to_radians()) {
        let nearest = boundary
            .iter()
            .filter(|v| !pinned.contains(v))
            .map(|&v| (v, (positions[v as usize] - c).length()))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((v, d)) = nearest
            && d <= mean_edge
        {
            positions[v as usize] = c;
            pinned.push(v);
        }
    }
    pinned
}

/// Optimize the quad mesh `positions`/`quads` into an almost-rhombic mesh on `surface`
/// with touching spheres at its vertices. `source` names the mesh in errors.
pub fn optimize(
    positions: &[DVec3],
    quads: &[[u32; 4]],
    surface: Arc<dyn ReferenceSurface>,
    options: &RhombicOptions,
    source: &str,
    progress: Option<&(dyn Fn(&IterationRecord) + Sync)>,
) -> Result<RhombicResult, RhombicError> {
    let start = Instant::now();
    for (name, w) in [
        ("weight_bp", options.weight_bp),
        ("weight_prox", options.weight_prox),
        ("weight_boundary", options.weight_boundary),
        ("beauty_weight", options.beauty_weight),
    ] {
        if !(w.is_finite() && w >= 0.0) {
            return Err(RhombicError::Option(format!(
                "{name} must be a finite number ≥ 0, got {w}"
            )));
        }
    }
    let topo = QuadTopology::new(positions.len(), quads, source)?;
    if let Some(&[a, b]) = topo
        .edges
        .iter()
        .find(|&&[a, b]| positions[a as usize] == positions[b as usize])
    {
        return Err(RhombicError::ZeroEdge { a, b });
    }
    let radii = start_radii(positions, &topo);
    let boundary = topo.boundary_vertices();
    let mut positions = positions.to_vec();
    let pinned_corners = pin_corners(&mut positions, &boundary, &topo, &*surface);
    let mut fixed = vec![false; STRIDE * positions.len()];
    for &v in &pinned_corners {
        fixed[STRIDE * v as usize..STRIDE * v as usize + 3].fill(true);
    }
    let positions = &positions[..];
    let mut x: Vec<f64> = positions
        .iter()
        .zip(&radii)
        .flat_map(|(p, &r)| [p.x, p.y, p.z, r])
        .collect();
    let unpack = |x: &[f64]| -> (Vec<DVec3>, Vec<f64>) {
        x.chunks_exact(STRIDE)
            .map(|c| (DVec3::new(c[0], c[1], c[2]), c[3]))
            .unzip()
    };
    let t = Instant::now();
    let initial = measure(positions, &radii, quads, &topo, &*surface);
    let mut measure_seconds = t.elapsed().as_secs_f64();

    let all: Vec<u32> = (0..positions.len() as u32).collect();
    let mut rounds = Vec::new();
    let mut times = PhaseTimes::default();
    let (mut iterations, mut factorizations) = (0, 0);
    let schedule: Vec<(&'static str, f64, SolverOptions)> = {
        let mut s = Vec::new();
        if options.beauty_weight > 0.0 {
            s.push((
                "beauty",
                options.beauty_weight,
                // A round with a term that cannot vanish converges linearly: settle it
                // to a few digits (the continuation rule), the exact round does the rest.
                SolverOptions {
                    max_iterations: options
                        .max_iterations
                        .min(SolverOptions::continuation_round().max_iterations),
                    ..SolverOptions::continuation_round()
                },
            ));
        }
        s.push((
            "exact",
            0.0,
            SolverOptions {
                max_iterations: options.max_iterations,
                ..SolverOptions::default()
            },
        ));
        s
    };
    let mut quality = initial.clone();
    let mut workspace = Workspace::new();
    for (label, beauty, solver_options) in schedule {
        let mut families: Vec<(Box<dyn ResidualFamily>, f64)> = vec![
            (
                Box::new(BpEdgeTerm {
                    edges: topo.edges.clone(),
                }),
                options.weight_bp,
            ),
            (
                Box::new(ProximityTerm::new(all.clone(), STRIDE, surface.clone())),
                options.weight_prox,
            ),
        ];
        if !boundary.is_empty() {
            families.push((
                Box::new(BoundaryTerm::new(boundary.clone(), STRIDE, surface.clone())),
                options.weight_boundary,
            ));
        }
        // Kept at weight 0 in the exact round: the rounds then have one structure, so
        // the workspace makes ordering and symbolic factorization once for both.
        families.push((
            Box::new(RadiusJumpTerm {
                edges: topo.edges.clone(),
            }),
            beauty,
        ));
        let mut problem = Problem {
            n_variables: x.len(),
            families,
            fixed: fixed.clone(),
            step_check: None,
        };
        let s = solve_in(
            &mut workspace,
            &mut problem,
            &mut x,
            &solver_options,
            progress,
        )?;
        times.add(&s.times);
        iterations += s.iterations;
        factorizations += s.factorizations;
        let t = Instant::now();
        let (p, r) = unpack(&x);
        quality = measure(&p, &r, quads, &topo, &*surface);
        measure_seconds += t.elapsed().as_secs_f64();
        rounds.push(RoundReport {
            label,
            beauty_weight: beauty,
            iterations: s.iterations,
            stop_reason: s.stop_reason,
            sphere_touching: quality.sphere_touching,
            radius_jump_max: quality.radius_jump_max,
        });
    }
    let (positions_out, radii_out) = unpack(&x);
    let failures = quality.failures(EXACT_BAR);
    let summary = RhombicSummary {
        n_vertices: positions.len(),
        n_quads: quads.len(),
        n_edges: topo.edges.len(),
        n_variables: x.len(),
        iterations,
        factorizations,
        exact: failures.is_empty(),
        failures,
        initial,
        quality,
        rounds,
        pinned_corners,
        times,
        measure_seconds,
        seconds: start.elapsed().as_secs_f64(),
    };
    Ok(RhombicResult {
        positions: positions_out,
        radii: radii_out,
        topology: topo,
        summary,
    })
}
