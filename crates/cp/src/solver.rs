//! The CP-mesh solver: rounds of damped Gauss-Newton on F = λ1 f_cp|bp + λ2 f_prox +
//! λ3 f_prox∂, with a fading fairness term for far-off starts and a continuation on λ3
//! when the boundary is the obstruction.

use crate::CpError;
use crate::chart::{Chart, Freedom, OnChart};
use crate::coverage::{self, CoverageReport};
use crate::geometry::{
    CpGeometry, CpQuality, DEGENERATE_EDGE_RATIO, SLIVER_ANGLE_DEG, delta_bp_roundoff, is_flat,
    nan_is_inf, quality,
};
use crate::options::{BoundaryLoops, CornerMode, CpOptions, Energy};
use crate::residuals::{
    BoundaryTerm, BpEdgeTerm, CpEdgeTerm, DisplacementSmoothness, ProximityTerm, vertex,
};
use cpmesh_lsq::{
    IterationRecord, PhaseTimes, Problem, ResidualFamily, SolveSummary, SolverOptions, StepCheck,
    StopReason,
};
use cpmesh_mesh::Topology;
use cpmesh_surface::{ReferenceSurface, distance_to_line};
use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;

/// How [`Solver::schedule`] runs one round from `x` (left at its end point): it
/// spends the round's iterations from the budget, offers the end point to the best so
/// far, and says whether the round ended exact.
trait RunRound:
    Fn(Round, &mut Vec<f64>, &mut CpSummary, &mut usize, &mut Best) -> Result<bool, CpError>
{
}

impl<F> RunRound for F where
    F: Fn(Round, &mut Vec<f64>, &mut CpSummary, &mut usize, &mut Best) -> Result<bool, CpError>
{
}

/// What one round of the schedule did.
#[derive(Debug, Clone, Serialize)]
pub struct RoundSummary {
    pub label: String,
    pub weight_boundary: f64,
    /// λ2 of the round (below the option's value in the proximity relaxation).
    pub weight_prox: f64,
    pub fairness_weight: f64,
    pub iterations: usize,
    pub stop_reason: StopReason,
    pub delta_bp: f64,
    /// The round-off floor of δ_bp at the round's end point ([`crate::delta_bp_roundoff`]).
    pub delta_bp_floor: f64,
    /// An edge collapsed or a face went flat at the round's end: never exact, never kept.
    pub collapsed: bool,
}

/// The solver's report: returned whether or not an exact CP mesh was reached.
#[derive(Debug, Clone, Serialize)]
pub struct CpSummary {
    pub energy: Energy,
    pub n_variables: usize,
    pub n_vertices: usize,
    pub n_faces: usize,
    /// Gauss-Newton iterations over all rounds.
    pub iterations: usize,
    /// An exact CP mesh: δ_bp finite and ≤ max(cp_tolerance, its floor), and nothing
    /// degenerate (see `degenerate`). False is a failure, whatever else the summary says.
    pub converged: bool,
    /// The verdict: exact (`converged`), and the result covers Φ as its start did (to
    /// `coverage_margin`), reaches ∂Φ (`boundary_coverage`), keeps its kept loops on ∂Φ
    /// (`boundary_tolerance`) and has no knife-edge face where its start had none
    /// (`coverage.failures` says what failed). False is a failure.
    pub success: bool,
    /// Coverage of Φ by the result and by the start, overall and per loop of ∂Φ.
    pub coverage: CoverageReport,
    /// For a mesh with two boundary loops (an annulus): the conformal moduli of Φ, the
    /// connectivity and the result, and the mismatch of the first two.
    pub modulus: Option<crate::modulus::ModulusReport>,
    /// For a disk with four pinned corners: the quad moduli (the conformal aspect ratio
    /// between two opposite sides) of Φ, the connectivity and the result, and the
    /// mismatch of the first two, which the exact mesh matches by leaving Φ.
    pub corner_modulus: Option<crate::modulus::ModulusReport>,
    pub seconds: f64,
    pub times: PhaseTimes,
    /// Time in measuring quality between rounds (projections, geometry).
    pub measure_seconds: f64,
    pub factorizations: usize,
    pub factor_nnz: usize,
    /// Operation count of one numeric factorization (largest over the rounds).
    pub factor_flops: f64,
    /// Total PCG iterations (factor reuse) over all rounds.
    pub pcg_iterations: usize,
    pub initial_delta_bp: f64,
    pub quality: CpQuality,
    pub rounds: Vec<RoundSummary>,
    pub history: Vec<IterationRecord>,
    /// Final cost per residual family.
    pub family_costs: Vec<(String, f64)>,
    pub euler_characteristic: i64,
    pub genus: Option<i64>,
    pub boundary_loops: usize,
    /// Loops kept on ∂Φ (the others move freely on Φ; see `boundary_loops` option).
    pub boundary_loops_kept: usize,
    /// Per boundary loop of the mesh, the largest distance of its vertices to ∂Φ (model
    /// units; free loops drift by design).
    pub boundary_loop_drift: Vec<f64>,
    /// Per boundary loop of the mesh, whether it is kept on ∂Φ.
    pub boundary_loop_kept: Vec<bool>,
    pub pinned_corners: usize,
    /// Corners of ∂Φ the boundary vertices slide past (`corners = "slide"`, or
    /// `"auto"` where the start has no vertex on them).
    pub sliding_corners: usize,
    /// Why the result is degenerate (collapsed edges, flat faces, non-finite measures,
    /// smallest angle or shortest edge below the bounds of [`CpQuality::degeneracies`]).
    pub degenerate: Vec<String>,
    /// What keeps the result from being exact or a success (coverage, boundary drift,
    /// knife edges), each with a number and a remedy.
    pub obstructions: Vec<Obstruction>,
    /// The round whose end point is the result (the best of all rounds).
    pub result_round: String,
    /// Plain-language findings: topology warnings, which term is left and why.
    pub notes: Vec<String>,
}

/// The optimized mesh and everything derived from it.
#[derive(Debug, Clone)]
pub struct CpResult {
    pub positions: Vec<DVec3>,
    /// Sphere radii: the radius unknowns for f_bp, mean tangent lengths for f_cp.
    pub radii: Vec<f64>,
    pub geometry: CpGeometry,
    pub summary: CpSummary,
}

/// Where the guard finds vertex positions: full coordinates, or chart coordinates.
enum Layout {
    Stride(usize),
    Chart(Arc<Chart>),
}

/// Refuses steps that turn a face over and shortens steps that would move a vertex too
/// far: the trust region that keeps far-off starts from taking the huge tangential
/// steps a plain Gauss-Newton proposes. On a chart it also moves the chart after each
/// accepted step (the retraction onto Φ).
struct StepGuard {
    triangles: Arc<Vec<[u32; 3]>>,
    /// Face normals of the round's start: in full coordinates a face never turns by 90°
    /// or more from them, over all steps together (a per-step test lets faces roll
    /// over gradually); on a chart they only orient Φ's normals (`reference_normals`).
    input_normals: Arc<Vec<DVec3>>,
    layout: Layout,
    max_move_sq: Vec<f64>,
    /// Whether the half-way flip bound is in force (see `flip_fraction`): from the
    /// start in full coordinates, on Φ after the round's first inadmissible step.
    cautious: std::sync::atomic::AtomicBool,
    /// Φ's normals under the faces, with the chart they were computed on.
    surface_normals: std::sync::Mutex<Option<NormalsOnChart>>,
}

/// Φ's normals under the faces and the chart they were computed on.
type NormalsOnChart = (Arc<crate::chart::ChartData>, Arc<Vec<DVec3>>);

impl StepGuard {
    fn new(
        triangles: Arc<Vec<[u32; 3]>>,
        input_normals: Arc<Vec<DVec3>>,
        layout: Layout,
        max_move_sq: Vec<f64>,
    ) -> Self {
        // The full-coordinate rounds are the fallbacks for inputs the on-surface round
        // could not finish: cautious from the start.
        let cautious = matches!(layout, Layout::Stride(_));
        Self {
            triangles,
            input_normals,
            layout,
            max_move_sq,
            cautious: cautious.into(),
            surface_normals: Default::default(),
        }
    }

    /// How far towards a face's first zero-area point a step may go: on Φ, 85 % until
    /// a step of the round turns out inadmissible, then half-way for the rest of the
    /// round; in full coordinates always half-way.
    /// Optimistic first because on smooth inputs the flip bound is what truncates the
    /// early steps (at a million f_bp unknowns, half-way cost one Gauss-Newton
    /// iteration: 0.38, 0.59, 0.70 of the step against 0.38, 0.59, 1); cautious after a
    /// failure because on hard inputs (slivers, anisotropic arches) the guard's
    /// linear model of the faces is what keeps the steps acceptable.
    fn flip_fraction(&self) -> f64 {
        if self.cautious.load(std::sync::atomic::Ordering::Relaxed) {
            0.5
        } else {
            0.85
        }
    }

    /// The orientation a face must keep. On a chart, Φ's normal under the face (at the
    /// point of Φ closest to the face's centroid, on the chart's points): the vertices
    /// move on Φ, and a face that slides onto a part of Φ turned by 90° or more from
    /// where it started (a canyon wall, a fold of a scan) is no flip. Against the
    /// input's normals such faces stood up against the bound and cut every step
    /// (measured: one face on the AcrossRiver terrain held the round on Φ at δ_bp 0.1;
    /// bunny00 took 100 iterations and 300 s to δ_bp 1.7e-3, now 6 iterations to
    /// 1.7e-14). The centroid, not the vertices: a vertex on a crease of Φ has the
    /// normal of either side, at 90° to a face on the other. Computed once per chart.
    /// In full coordinates, the input's: there nothing ties a face to Φ.
    fn reference_normals(&self) -> Arc<Vec<DVec3>> {
        let Layout::Chart(c) = &self.layout else {
            return self.input_normals.clone();
        };
        let d = c.snapshot();
        let mut cache = self.surface_normals.lock().expect("normal cache");
        if let Some((k, n)) = cache.as_ref()
            && Arc::ptr_eq(k, &d)
        {
            return n.clone();
        }
        let normals: Vec<DVec3> = self
            .triangles
            .par_iter()
            .map(|t| {
                let centroid = t.iter().map(|&v| d.base[v as usize]).sum::<DVec3>() / 3.0;
                c.surface.project(centroid).normal
            })
            .collect();
        // Φ's orientation against the mesh's (a reference of the other winding).
        let agree: f64 = normals
            .iter()
            .zip(self.input_normals.iter())
            .map(|(a, b)| a.dot(*b))
            .sum();
        let normals = Arc::new(if agree < 0.0 {
            normals.into_iter().map(|n| -n).collect()
        } else {
            normals
        });
        *cache = Some((d.clone(), normals.clone()));
        normals
    }

    /// Whether every face at `p` is turned less than 90° from its reference normal; a
    /// face that is not makes the guard cautious for the rest of the round.
    fn keeps_orientation(&self, p: &[DVec3]) -> bool {
        let reference = self.reference_normals();
        let ok = self
            .triangles
            .par_iter()
            .zip(reference.par_iter())
            .all(|(t, n0)| {
                let [a, b, c] = t.map(|v| p[v as usize]);
                (b - a).cross(c - a).dot(*n0) > 0.0
            });
        if !ok {
            self.cautious
                .store(true, std::sync::atomic::Ordering::Relaxed);
        }
        ok
    }

    /// Chart coordinates as points: interior vertices in their tangent planes, ∂Φ
    /// vertices slid along ∂Φ (see `Chart::linear_positions`).
    fn positions(&self, x: &[f64]) -> Vec<DVec3> {
        match &self.layout {
            Layout::Stride(s) => (0..self.max_move_sq.len())
                .map(|i| vertex(x, *s, i))
                .collect(),
            Layout::Chart(c) => c.linear_positions(&c.snapshot(), x),
        }
    }
}

impl StepCheck for StepGuard {
    fn max_step_scale(&self, x_old: &[f64], x_new: &[f64]) -> f64 {
        let (p0, p1) = (self.positions(x_old), self.positions(x_new));
        let ratio_sq = self
            .max_move_sq
            .par_iter()
            .enumerate()
            .map(|(i, &m)| m / (p1[i] - p0[i]).length_squared())
            .reduce(|| f64::INFINITY, f64::min);
        // No face may reach zero area along the step: its normal's component along the
        // input normal is a quadratic q(α) in the step length; stop short of its first
        // positive root, so every face keeps part of its area.
        let fraction = self.flip_fraction();
        let reference = self.reference_normals();
        let flip = self
            .triangles
            .par_iter()
            .zip(reference.par_iter())
            .map(|(t, m)| {
                let [a, b, c] = t.map(|v| p0[v as usize]);
                let [da, db, dc] = t.map(|v| p1[v as usize] - p0[v as usize]);
                let (e1, e2, d1, d2) = (b - a, c - a, db - da, dc - da);
                let q0 = e1.cross(e2).dot(*m);
                let q1 = (e1.cross(d2) + d1.cross(e2)).dot(*m);
                let q2 = d1.cross(d2).dot(*m);
                fraction * first_positive_root(q0, q1, q2)
            })
            .reduce(|| f64::INFINITY, f64::min);
        ratio_sq.sqrt().min(flip).min(1.0)
    }

    fn start_admissible(&self, x: &[f64]) -> bool {
        // A face turned 90° or more from its reference already has no positive root
        // to stop short of (`first_positive_root` is 0): every step would be cut to
        // nothing.
        self.keeps_orientation(&self.positions(x))
    }

    fn admissible(&self, x_old: &[f64], x_new: &[f64]) -> bool {
        let (p0, p1) = (self.positions(x_old), self.positions(x_new));
        // The engine already shortened the step to the trust region; allow rounding.
        let moves_ok = self
            .max_move_sq
            .par_iter()
            .enumerate()
            .all(|(i, &m)| (p1[i] - p0[i]).length_squared() <= m * (1.0 + 1e-9));
        moves_ok && self.keeps_orientation(&p1)
    }

    fn retracts(&self) -> bool {
        matches!(self.layout, Layout::Chart(_))
    }

    fn retract(&self, x: &mut [f64]) {
        let Layout::Chart(c) = &self.layout else {
            return;
        };
        c.rebase(x);
        for i in 0..self.max_move_sq.len() {
            x[c.rs * i] = 0.0;
            x[c.rs * i + 1] = 0.0;
        }
    }

    fn retracted_admissible(&self) -> bool {
        let Layout::Chart(c) = &self.layout else {
            return true;
        };
        // Projecting onto ∂Φ can merge boundary vertices at a corner of ∂Φ (and onto Φ
        // fold faces over a crease), which the check of the unprojected step cannot see.
        self.keeps_orientation(&c.snapshot().base)
    }

    fn undo_retract(&self) {
        if let Layout::Chart(c) = &self.layout {
            c.undo_rebase();
        }
    }

    fn norm_hint(&self) -> Option<f64> {
        match &self.layout {
            Layout::Chart(c) => Some(*c.norm.lock().expect("norm lock")),
            Layout::Stride(_) => None,
        }
    }
}

pub(crate) struct Solver<'a> {
    pub positions: &'a [DVec3],
    pub triangles: Arc<Vec<[u32; 3]>>,
    pub topology: &'a Topology,
    pub surface: Arc<dyn ReferenceSurface>,
    pub options: &'a CpOptions,
    pub progress: Option<&'a (dyn Fn(&IterationRecord) + Sync)>,
}

/// A floor of δ_bp above this is not round-off but edges collapsing (a millionth of the
/// coordinates' size): such a floor is never accepted as the target.
const MAX_TRUSTED_FLOOR: f64 = 1e-9;

/// A boundary of ∂Φ turning more than this between adjacent faces of the input (degrees)
/// is reported as a crease.
const CREASE_ANGLE_DEG: f64 = 60.0;

/// With `corners = "auto"`, a start vertex this close to a corner of ∂Φ, relative to its
/// shortest edge, is the corner's vertex and is pinned there. A remesh copies the
/// corner's position (distance 0); a mesh written with 6 significant digits is off by
/// about 1e-6 of its size, far below this.
const ON_CORNER_FRACTION: f64 = 1e-2;

/// Which boundary vertices are kept on ∂Φ, and which loops are left free on Φ.
struct BoundaryPlan {
    /// Vertices kept on ∂Φ: the boundary term's vertices, and `Freedom::Boundary` on Φ.
    on_boundary: Vec<u32>,
    is_on_boundary: Vec<bool>,
    /// Indices into `Topology::boundary_loops` of the loops kept on ∂Φ and of the free ones.
    kept_loops: Vec<usize>,
    free_loops: Vec<usize>,
}

impl BoundaryPlan {
    fn active(&self) -> bool {
        !self.on_boundary.is_empty()
    }
}

/// What every round shares.
struct Shared {
    n: usize,
    stride: usize,
    fixed: Vec<bool>,
    boundary: BoundaryPlan,
    interior: Vec<[u32; 4]>,
    all_edges: Vec<[u32; 2]>,
    input_normals: Arc<Vec<DVec3>>,
    /// Corners of ∂Φ whose vertex is fixed there.
    pinned_corners: usize,
    /// Those vertices, in increasing index.
    pinned_vertices: Vec<u32>,
}

/// One round of the schedule: a damped Gauss-Newton solve with these weights. The
/// default leaves every option of the solver at its own default (no fairness, no band).
#[derive(Clone, Default)]
struct Round {
    label: String,
    weight_boundary: f64,
    weight_prox: f64,
    fairness: f64,
    /// Levenberg-Marquardt's first damping, if not the solver's default.
    initial_damping: Option<f64>,
    max_iterations: usize,
    on_surface: bool,
    /// The step guard's reference normals (no face turns 90° from them) are the face
    /// normals at the round's start instead of the input's: for rounds that go on from
    /// where a round on Φ slid the mesh along the surface (faces carried around a thin
    /// tube legitimately turn).
    normals_from_start: bool,
    /// Stop once an accepted step gains less than this fraction of the cost (default:
    /// only at the residual or step tolerance or the iteration cap).
    cost_tolerance: Option<f64>,
    /// Hand on after so many iterations unless the cost fell by this factor
    /// ([`SolverOptions::min_progress`]).
    min_progress: &'static [(usize, f64)],
    /// Hand on once the cost fell by less than this factor over so many iterations
    /// ([`SolverOptions::min_window_progress`]).
    min_window_progress: Option<(usize, f64)>,
    /// The half-width (model units) of a band around Φ beyond which a one-sided
    /// proximity term of weight λ2 · [`PULL_FACTOR`] pulls vertices back. The round
    /// then hands on at max|r| ≤ [`BAND_HANDOVER_RESIDUAL`] · diameter.
    distance_band: Option<f64>,
    /// [`SolverOptions::min_damping_decrease`], if not the solver's default.
    min_damping_decrease: Option<f64>,
    /// [`SolverOptions::max_rejections_after_progress`].
    max_rejections_after_progress: Option<usize>,
    /// A round that must converge: its cost tolerance does not judge the first step
    /// after rejected ones ([`SolverOptions::cost_tolerance_after_rejection`] false): a
    /// search for the damping can end in a step that gains little and says nothing of the
    /// stall. Measurements: docs/notes/solver-schedule.md, "Round::polish".
    polish: bool,
    /// The step guard's largest move per vertex (relative to its shortest edge), if
    /// not the option's `max_step_fraction`.
    max_step_fraction: Option<f64>,
}

/// δ_bp at a round's end point, its floor, and whether the mesh collapsed there.
struct RoundMeasure {
    delta_bp: f64,
    floor: f64,
    collapsed: bool,
}

/// How far from Φ an exact end point of a round that kept λ2 may be (a fraction of the
/// bounding-box diagonal) and still end the continuation. Farther, the CP term found a
/// solution with a vertex spiked off Φ that λ2 alone cannot pull back, so the fairness
/// restart is tried too and its end wins if it is exact on Φ; meshes whose free loops or
/// moduli make the exact mesh leave Φ smoothly stay well below it.
/// Measurements: docs/notes/solver-schedule.md, "OFF_PHI_FRACTION".
const OFF_PHI_FRACTION: f64 = 5e-2;

/// The best end point of all rounds: an exact one on Φ beats an exact one that left Φ
/// (see [`OFF_PHI_FRACTION`]), which beats an inexact one, then the lower δ_bp; a
/// collapsed one never wins. This is the mesh returned when nothing is exact.
#[derive(Default)]
struct Best {
    x: Option<Vec<f64>>,
    /// (0 inexact, 1 exact off Φ, 2 exact; δ_bp).
    key: (u8, f64),
    label: String,
}

impl Best {
    /// Rank the kept end point at most `rank` (an exact end found wanting).
    fn demote(&mut self, rank: u8) {
        self.key.0 = self.key.0.min(rank);
    }

    fn offer(&mut self, x: &[f64], round: &RoundSummary, rank: u8) {
        if round.collapsed {
            return;
        }
        let key = (rank, round.delta_bp);
        let better = match &self.x {
            None => true,
            Some(_) => key.0 > self.key.0 || (key.0 == self.key.0 && key.1 < self.key.1),
        };
        if better {
            self.x = Some(x.to_vec());
            self.key = key;
            self.label = round.label.clone();
        }
    }
}

/// δ_bp below which step 1b's fading-fairness rounds have unfolded what kept the mesh
/// from an exact CP mesh, and one round at λ2/10 (instead of λ2/100) pulls it back
/// towards Φ before the λ2 = 0 polish.
/// Measurements: docs/notes/solver-schedule.md, "PULL_BELOW_DELTA".
const PULL_BELOW_DELTA: f64 = 5e-2;

/// With pinned corners (step 1c) the band of the λ2 = 0 polish is at most this share of
/// `coverage_margin`, so that an exact mesh found inside it also passes the coverage
/// verdict (the option `relaxed_distance`, 0.4 %, is above the margin's 0.25 %).
/// Measured on the roof over 20 × 12 m (1 654 faces): within a band of 0.4 % the mesh
/// used all of it (Φ → result 0.31 %, not a success), within 0.2 % it ended exact 0.20 %
/// off Φ (0.21 %, a success), within 0.1 % no exact mesh was found and the last round
/// left the band (0.43 %).
const PINNED_CORNERS_BAND_SHARE: f64 = 0.8;

/// Iterations of that pull round. The band of the polish after it (`relaxed_distance`)
/// bounds the distance from Φ now, so the pull need only point the mesh back towards
/// Φ.
/// Measurements: docs/notes/solver-schedule.md, "PULL_MAX_ITERATIONS".
const PULL_MAX_ITERATIONS: usize = 2;

/// λ2 of that pull round, and the weight of the one-sided band term of the polish
/// after it (`relaxed_distance`), relative to the option's λ2.
/// Measurements: docs/notes/solver-schedule.md, "PULL_FACTOR".
const PULL_FACTOR: f64 = 0.1;

/// A round that need not end exact (the round on Φ, which the continuation finishes when
/// it stalls, and the boundary relaxation's rounds before λ3 = 0) stops once an accepted
/// step gains less than this fraction of the cost, leaving its iterations to the rest of
/// the continuation.
/// Measurements: docs/notes/solver-schedule.md, "STALLED_GAIN".
const STALLED_GAIN: f64 = 1e-2;

/// The round on Φ hands on to the continuation after this many iterations unless its
/// cost has fallen by this factor (judged after an accepted step, which spares the solves
/// whose first steps are rejected while the damping is found). The rounds on Φ that ended
/// exact had gained far more by these checkpoints than those that stalled.
/// Measurements: docs/notes/solver-schedule.md, "DIRECT_MIN_PROGRESS".
const DIRECT_MIN_PROGRESS: &[(usize, f64)] = &[(5, 2.0), (8, 10.0)];

/// The round on Φ also hands on once, from iteration 8, its cost fell by less than
/// this factor over the last 4 iterations: a round that gained well at first and then
/// creeps.
/// Measurements: docs/notes/solver-schedule.md, "DIRECT_MIN_WINDOW_PROGRESS".
const DIRECT_MIN_WINDOW_PROGRESS: (usize, f64) = (4, 2.0);

/// A start counts as isotropic (the proximity relaxation may run on it) with at most
/// this share of its faces below [`SLIVER_ANGLE_DEG`]. An isotropic remesh keeps a few
/// faces below that where curves or corners pin them, an input with slivers has many.
/// Measurements: docs/notes/solver-schedule.md, "ISOTROPIC_SLIVER_SHARE".
const ISOTROPIC_SLIVER_SHARE: f64 = 1e-3;

/// The round on Φ also hands on after this many rejected steps in a row that follow an
/// accepted one ([`SolverOptions::max_rejections_after_progress`]): the linear model on
/// Φ, which had worked, failed that often (the damping rose ×1024).
/// Measurements: docs/notes/solver-schedule.md, "DIRECT_MAX_REJECTIONS".
const DIRECT_MAX_REJECTIONS: usize = 4;

/// The λ2 = 0 polish of step 1b runs on while an accepted step gains at least this
/// fraction of the cost, and leaves the rest of the budget to the fairness restart once
/// it gains less. Lower than [`STALLED_GAIN`]: its first steps after the rejected long
/// ones are heavily damped and gain only a few per cent.
/// Measurements: docs/notes/solver-schedule.md, "POLISH_STALLED_GAIN".
const POLISH_STALLED_GAIN: f64 = 1e-3;

/// Floor of the damping's decrease per accepted step in the λ2 = 0 polish
/// ([`SolverOptions::min_damping_decrease`]; Nielsen's own is 1/3). The polish's first
/// accepted step needs heavy damping after the rejected long ones, and the model then
/// predicts well, so the damping may come down faster than Nielsen's rule lets it.
/// Measurements: docs/notes/solver-schedule.md, "POLISH_MIN_DAMPING_DECREASE".
const POLISH_MIN_DAMPING_DECREASE: f64 = 0.1;

/// The step guard's largest move per vertex in the λ2 = 0 polish, relative to its
/// shortest edge (the option `max_step_fraction` elsewhere, default 20). Without λ2
/// the CP term is underdetermined and its long steps are rejected, an iteration each;
/// with moves capped this short, a step the guard would cut below a tenth is solved
/// again with more damping (`damp_truncated_steps`), which spends no iteration.
/// Measurements: docs/notes/solver-schedule.md, "POLISH_MAX_STEP_FRACTION".
const POLISH_MAX_STEP_FRACTION: f64 = 0.5;

/// Iterations step 2c gives its first start, the end of the round on Φ: enough for the
/// starts that end exact from there, and few enough that a start far from an exact CP
/// mesh leaves the rest of the schedule its iterations.
/// Measurements: docs/notes/solver-schedule.md, "NEAR_START_BUDGET".
const NEAR_START_BUDGET: usize = 30;

/// The banded polish (`relaxed_distance`) hands on to the polish without the band after
/// this many iterations unless its cost fell by this factor: where no exact CP mesh lies
/// inside the band it creeps.
/// Measurements: docs/notes/solver-schedule.md, "BAND_MIN_PROGRESS".
const BAND_MIN_PROGRESS: &[(usize, f64)] = &[(15, 20.0)];

/// The banded polish hands on at this max|r| (relative to the diameter) to the plain
/// polish, which ends exact in one or two Newton steps. The band's kink slows the last
/// digits (vertices at its edge step in and out); the plain polish's steps from here are
/// ~1e-10 of the diameter, so the band holds.
/// Measurements: docs/notes/solver-schedule.md, "BAND_HANDOVER_RESIDUAL".
const BAND_HANDOVER_RESIDUAL: f64 = 1e-10;

/// Iterations step 2c leaves for the fairness restart of step 3: what the restarts
/// that ended exact after a failed step 2c took.
/// Measurements: docs/notes/solver-schedule.md, "RESTART_RESERVE".
const RESTART_RESERVE: usize = 30;

/// What stays of the schedule for the summary's verdict.
struct Schedule {
    x: Vec<f64>,
    /// λ3 of the round that produced `x`.
    relaxed_to: f64,
    /// λ2 of the round that produced `x`.
    prox_relaxed_to: f64,
}

impl Solver<'_> {
    fn stride(&self) -> usize {
        match self.options.energy {
            Energy::Cp => 3,
            Energy::Bp => 4,
        }
    }

    /// The solve in named steps: check the input against Φ, set up the unknowns, decide
    /// per boundary loop and corner what stays on ∂Φ, run the schedule of rounds, and
    /// measure the result honestly.
    pub fn run(&self) -> Result<CpResult, CpError> {
        let start = Instant::now();
        self.check_near_reference()?;
        let (mut x, mut fixed) = self.initial_variables()?;
        let mut notes = Vec::new();
        let boundary = self.plan_boundary(&mut notes);
        let (pinned, sliding_corners) = self.pin_corners(&boundary, &mut x, &mut fixed, &mut notes);
        self.note_topology(&mut notes);
        let mut shared = self.shared(fixed, boundary);
        shared.pinned_corners = pinned.len();
        shared.pinned_vertices = pinned;
        let mut summary = self.new_summary(&shared, shared.pinned_corners, notes);
        summary.sliding_corners = sliding_corners;
        summary.initial_delta_bp = self
            .measure_round(&x, &mut summary.measure_seconds)
            .delta_bp;
        let schedule = self.schedule(&shared, x, &mut summary)?;
        let result = self.finish(&shared, schedule, summary, start);
        self.or_sliding(result, start)
    }

    /// With `corners = "auto"`, a result with pinned corners that is not a success is
    /// compared with the same solve sliding past the corners (`"slide"`), and the one
    /// that is more of a success, else covers Φ more closely (Φ → result, which sees
    /// a cut corner and an interior off Φ alike), is returned, with a note. Measured on
    /// the canyon terrain at 1 m panels (tests/building/terrain.toml): pinned, the band
    /// could not hold an exact mesh and it ended 1.81 % of the diagonal off Φ (Φ →
    /// result 1.34 %); sliding, it stays on Φ with its corners cut. On the CAD patch
    /// patch-13 the pinned result stays (Φ → result 0.43 % against 1.67 % sliding).
    fn or_sliding(&self, pinned: CpResult, start: Instant) -> Result<CpResult, CpError> {
        let s = &pinned.summary;
        if self.options.corners != CornerMode::Auto || s.pinned_corners == 0 || s.success {
            return Ok(pinned);
        }
        let options = CpOptions {
            corners: CornerMode::Slide,
            ..self.options.clone()
        };
        let mut sliding = Solver {
            positions: self.positions,
            triangles: self.triangles.clone(),
            topology: self.topology,
            surface: self.surface.clone(),
            options: &options,
            progress: self.progress,
        }
        .run()?;
        let verdict = |s: &CpSummary| (s.converged, s.success);
        let covered = |s: &CpSummary| {
            s.coverage
                .result
                .as_ref()
                .map_or(f64::INFINITY, |c| c.phi_to_mesh_fraction)
        };
        let (p, q) = (&pinned.summary, &sliding.summary);
        let take_sliding = match verdict(q).cmp(&verdict(p)) {
            std::cmp::Ordering::Greater => true,
            std::cmp::Ordering::Less => false,
            std::cmp::Ordering::Equal => covered(q) < covered(p),
        };
        let pct = |x: f64| 100.0 * x;
        let note = format!(
            "corners = \"auto\": with the {} corners pinned the result was not a success (Φ → result {:.2} % of the diagonal), sliding past them {} (Φ → result {:.2} %); the result is the one {}",
            p.pinned_corners,
            pct(covered(p)),
            if q.success {
                "it is one"
            } else {
                "it is not one either"
            },
            pct(covered(q)),
            if take_sliding {
                "with the corners sliding"
            } else {
                "with the corners pinned"
            }
        );
        let mut chosen = if take_sliding {
            sliding.summary.iterations += p.iterations;
            sliding
        } else {
            let mut pinned = pinned;
            pinned.summary.iterations += sliding.summary.iterations;
            pinned
        };
        chosen.summary.notes.push(note);
        chosen.summary.seconds = start.elapsed().as_secs_f64();
        Ok(chosen)
    }

    /// A mesh far from Φ (another object, other units) would be projected onto Φ in
    /// one step and collapse: refuse it before solving, naming the farthest vertex.
    fn check_near_reference(&self) -> Result<(), CpError> {
        let diagonal = bbox_diameter(self.positions);
        let (vertex, distance) = self
            .positions
            .par_iter()
            .enumerate()
            .map(|(i, &p)| (i, nan_is_inf((self.surface.project(p).point - p).length())))
            .reduce(|| (0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        let limit = self.options.max_reference_distance;
        if distance.is_nan() || distance > limit * diagonal {
            return Err(CpError::FarFromReference {
                vertex,
                distance,
                relative: distance / diagonal,
                limit,
                surface: self.surface.describe(),
            });
        }
        Ok(())
    }

    /// The unknowns (positions, and radii for f_bp) at the input and the fixed mask from
    /// `fixed_vertices` and `prescribed_radii`.
    fn initial_variables(&self) -> Result<(Vec<f64>, Vec<bool>), CpError> {
        let o = self.options;
        let n = self.positions.len();
        let stride = self.stride();
        let mut x = vec![0.0; stride * n];
        let mut fixed = vec![false; stride * n];
        let initial_radii = if stride == 4 {
            CpGeometry::vertex_radii(self.positions, &self.triangles)
        } else {
            Vec::new()
        };
        for (i, p) in self.positions.iter().enumerate() {
            x[stride * i..stride * i + 3].copy_from_slice(&p.to_array());
            if stride == 4 {
                x[4 * i + 3] = initial_radii[i].max(1e-9);
            }
        }
        for &v in &o.fixed_vertices {
            if v as usize >= n {
                return Err(CpError::BadVertex {
                    what: "fixed_vertices",
                    vertex: v,
                    n,
                });
            }
            fixed[stride * v as usize..stride * v as usize + 3].fill(true);
        }
        if !o.prescribed_radii.is_empty() && o.energy != Energy::Bp {
            return Err(CpError::Option(
                "prescribed_radii needs energy = \"bp\" (radii are unknowns only in f_bp)".into(),
            ));
        }
        for &(v, r) in &o.prescribed_radii {
            if v as usize >= n {
                return Err(CpError::BadVertex {
                    what: "prescribed_radii",
                    vertex: v,
                    n,
                });
            }
            if !(r.is_finite() && r > 0.0) {
                return Err(CpError::Option(format!(
                    "prescribed radius {r} of vertex {v} must be a positive number"
                )));
            }
            x[4 * v as usize + 3] = r;
            fixed[4 * v as usize + 3] = true;
        }
        Ok((x, fixed))
    }

    /// Per boundary loop: kept on ∂Φ, or free on Φ (`boundary_loops`). The outer loop is
    /// the longest; with one loop (a disk) it is kept whatever the option says.
    fn plan_boundary(&self, notes: &mut Vec<String>) -> BoundaryPlan {
        let n = self.positions.len();
        let loops = self.topology.boundary_loops();
        let phi_has_boundary =
            !loops.is_empty() && self.surface.project_boundary(self.positions[0]).is_some();
        let mut plan = BoundaryPlan {
            on_boundary: Vec::new(),
            is_on_boundary: vec![false; n],
            kept_loops: Vec::new(),
            free_loops: Vec::new(),
        };
        if !phi_has_boundary {
            if !loops.is_empty() {
                notes.push(format!(
                    "the reference surface is closed: the mesh's {} boundary loops move freely on Φ",
                    loops.len()
                ));
            }
            plan.free_loops = (0..loops.len()).collect();
            return plan;
        }
        let outer = self
            .topology
            .outer_boundary_loop(self.positions)
            .unwrap_or(0);
        for (k, l) in loops.iter().enumerate() {
            let kept = k == outer || self.boundary_loops() == BoundaryLoops::All;
            if kept {
                plan.kept_loops.push(k);
                for &v in l {
                    plan.is_on_boundary[v as usize] = true;
                }
            } else {
                plan.free_loops.push(k);
            }
        }
        plan.on_boundary = (0..n as u32)
            .filter(|&v| plan.is_on_boundary[v as usize])
            .collect();
        if !plan.free_loops.is_empty() {
            notes.push(format!(
                "{} inner boundary loops move freely on Φ and only the outer loop ({} vertices) is kept on ∂Φ (boundary_loops = \"outer\"): a planar domain with several boundaries has conformal moduli the connectivity rarely matches",
                plan.free_loops.len(),
                loops[outer].len()
            ));
        }
        plan
    }

    /// Which corners of ∂Φ are pinned: with `corners = "pinned"` the kept boundary
    /// vertex nearest each corner is fixed at the corner; with `"auto"` only a kept
    /// boundary vertex that already lies on a corner (within [`ON_CORNER_FRACTION`] of
    /// its shortest edge: a remesh copies the corner's own position) is fixed there.
    /// Returns the pinned vertices and how many corners were left to slide.
    fn pin_corners(
        &self,
        boundary: &BoundaryPlan,
        x: &mut [f64],
        fixed: &mut [bool],
        notes: &mut Vec<String>,
    ) -> (Vec<u32>, usize) {
        let o = self.options;
        if !boundary.active() {
            return (Vec::new(), 0);
        }
        let corners = self
            .surface
            .boundary_corners(o.corner_angle_deg.to_radians());
        if corners.is_empty() || o.corners == CornerMode::Slide {
            return (Vec::new(), corners.len());
        }
        let mut shortest = vec![f64::INFINITY; self.positions.len()];
        for e in self.topology.edges() {
            let [a, b] = e.v.map(|v| v as usize);
            let l = (self.positions[a] - self.positions[b]).length();
            shortest[a] = shortest[a].min(l);
            shortest[b] = shortest[b].min(l);
        }
        let stride = self.stride();
        let mut used = std::collections::BTreeSet::new();
        let mut sliding = 0;
        for c in corners {
            let Some(&v) = boundary.on_boundary.iter().min_by(|&&a, &&b| {
                (self.positions[a as usize] - c)
                    .length_squared()
                    .total_cmp(&(self.positions[b as usize] - c).length_squared())
            }) else {
                continue;
            };
            if o.corners == CornerMode::Auto
                && (self.positions[v as usize] - c).length()
                    > ON_CORNER_FRACTION * shortest[v as usize]
            {
                sliding += 1;
                continue;
            }
            if !used.insert(v) {
                notes.push(format!("two corners of the boundary share mesh vertex {v}; the mesh is too coarse to resolve them"));
                continue;
            }
            x[stride * v as usize..stride * v as usize + 3].copy_from_slice(&c.to_array());
            fixed[stride * v as usize..stride * v as usize + 3].fill(true);
        }
        if sliding > 0 {
            notes.push(format!(
                "{sliding} corners of ∂Φ have no start vertex on them and slide (corners = \"auto\"); {} are pinned: a start with a vertex on each corner (`--remesh`) keeps them all",
                used.len()
            ));
        }
        (used.into_iter().collect(), sliding)
    }

    fn genus_at_least_one(&self) -> bool {
        self.topology.genus().is_some_and(|g| g >= 1)
    }

    /// Genus 0 and connected, with at most one boundary loop kept on ∂Φ (a disk, a
    /// sphere, or several loops of which only the outer one is kept).
    fn is_genus_zero_with_one_kept_loop(&self) -> bool {
        let topo = self.topology;
        topo.components().len() == 1
            && topo.genus() == Some(0)
            && (topo.boundary_loops().len() <= 1 || self.boundary_loops() == BoundaryLoops::Outer)
    }

    /// The `boundary_loops` option for this mesh (`auto` resolved).
    fn boundary_loops(&self) -> BoundaryLoops {
        self.options.boundary_loops.resolve(self.topology)
    }

    /// The gate of the proximity relaxation on genus 0 (steps 1b and 2c): a surface whose
    /// kept boundary fixes no modulus, a start of isotropic quality (slivers are an
    /// obstruction of their own), and no fixed vertices or prescribed radii (those remove
    /// the disk's Möbius freedom; the boundary relaxation finds the exact mesh on Φ that
    /// the user's constraints leave, tests/convergence.rs).
    /// Corners count as kept free here when they slide (`corners = "slide"`, or
    /// `"auto"` with none pinned).
    fn phi_may_obstruct(&self, sh: &Shared) -> bool {
        let o = self.options;
        let sliding = o.corners == CornerMode::Slide
            || (o.corners == CornerMode::Auto && sh.pinned_corners == 0);
        sliding && self.proximity_may_relax()
    }

    /// The gate of step 1c: pinned corners on a disk (or on the kept loop of a genus-0
    /// surface), from an isotropic start without user constraints. A disk whose boundary
    /// slides on ∂Φ has 3 free parameters (its Möbius maps: E = 3V − V_b − 3 CP
    /// conditions against 3V − V_b unknowns on Φ); each pinned corner takes one, so k
    /// pinned corners leave k − 3 conformal moduli that the connectivity fixes too. An
    /// exact CP mesh through them with the boundary on ∂Φ is then off Φ, by about what
    /// the moduli's mismatch needs.
    fn corners_may_obstruct(&self, sh: &Shared) -> bool {
        sh.pinned_corners > 0 && self.proximity_may_relax()
    }

    /// What both proximity relaxations of genus 0 need: the option on, one loop kept
    /// on ∂Φ, an isotropic start and no user constraints.
    fn proximity_may_relax(&self) -> bool {
        let o = self.options;
        o.relax_proximity
            && o.weight_prox > 0.0
            && self.is_genus_zero_with_one_kept_loop()
            && o.fixed_vertices.is_empty()
            && o.prescribed_radii.is_empty()
            && self.is_isotropic_start()
    }

    /// Whether at most [`ISOTROPIC_SLIVER_SHARE`] of the start's faces have an angle below
    /// [`SLIVER_ANGLE_DEG`].
    fn is_isotropic_start(&self) -> bool {
        let (_, slivers) = angle_stats(self.positions, &self.triangles);
        slivers as f64 <= ISOTROPIC_SLIVER_SHARE * self.triangles.len() as f64
    }

    fn is_disk_or_sphere(&self) -> bool {
        let topo = self.topology;
        let (loops, chi) = (topo.boundary_loops().len(), topo.euler_characteristic());
        topo.components().len() == 1 && ((loops == 1 && chi == 1) || (loops == 0 && chi == 2))
    }

    fn note_topology(&self, notes: &mut Vec<String>) {
        let topo = self.topology;
        if !self.is_disk_or_sphere() {
            notes.push(format!(
                "the mesh is not a topological disk or sphere (χ = {}, genus {}, {} boundary loops): an exact CP mesh may not exist for this connectivity (paper §2.2)",
                topo.euler_characteristic(),
                topo.genus().map_or("?".into(), |g| g.to_string()),
                topo.boundary_loops().len()
            ));
        }
    }

    /// The residual families' index lists and the guard's reference normals.
    fn shared(&self, fixed: Vec<bool>, boundary: BoundaryPlan) -> Shared {
        let topo = self.topology;
        Shared {
            n: self.positions.len(),
            stride: self.stride(),
            fixed,
            boundary,
            interior: topo
                .edges()
                .iter()
                .filter_map(|e| Some([e.v[0], e.v[1], e.opposite[0]?, e.opposite[1]?]))
                .collect(),
            all_edges: topo.edges().iter().map(|e| e.v).collect(),
            input_normals: Arc::new(face_normals(self.positions, &self.triangles)),
            pinned_corners: 0,
            pinned_vertices: Vec::new(),
        }
    }

    fn new_summary(&self, sh: &Shared, pinned_corners: usize, notes: Vec<String>) -> CpSummary {
        let topo = self.topology;
        CpSummary {
            energy: self.options.energy,
            n_variables: sh.fixed.iter().filter(|f| !**f).count(),
            n_vertices: sh.n,
            n_faces: self.triangles.len(),
            iterations: 0,
            converged: false,
            success: false,
            coverage: CoverageReport::default(),
            modulus: None,
            corner_modulus: None,
            seconds: 0.0,
            times: PhaseTimes::default(),
            measure_seconds: 0.0,
            factorizations: 0,
            factor_nnz: 0,
            factor_flops: 0.0,
            pcg_iterations: 0,
            initial_delta_bp: 0.0,
            quality: CpQuality::default(),
            rounds: Vec::new(),
            history: Vec::new(),
            family_costs: Vec::new(),
            euler_characteristic: topo.euler_characteristic(),
            genus: topo.genus(),
            boundary_loops: topo.boundary_loops().len(),
            boundary_loops_kept: sh.boundary.kept_loops.len(),
            boundary_loop_drift: Vec::new(),
            boundary_loop_kept: (0..topo.boundary_loops().len())
                .map(|k| sh.boundary.kept_loops.contains(&k))
                .collect(),
            pinned_corners,
            sliding_corners: 0,
            degenerate: Vec::new(),
            obstructions: Vec::new(),
            result_round: String::new(),
            notes,
        }
    }

    /// The largest distance of a vertex of `x` from Φ; for a vertex whose nearest point
    /// of Φ is on ∂Φ, from the tangent plane there (δ_prox): with λ3 relaxed, boundary
    /// vertices legitimately run past ∂Φ in that plane. (A spike's own nearest point
    /// may be on one of Φ's sharp edges, whose face normal misses it, so the distance to
    /// the tangent plane alone is not used.)
    fn off_phi(&self, sh: &Shared, x: &[f64], tol: f64) -> f64 {
        (0..sh.n)
            .into_par_iter()
            .map(|i| {
                let p = vertex(x, sh.stride, i);
                let pr = self.surface.project(p);
                let on_boundary = self
                    .surface
                    .project_boundary(p)
                    .is_some_and(|b| (b.point - pr.point).length() <= tol);
                nan_is_inf(if on_boundary {
                    pr.normal.dot(p - pr.point).abs()
                } else {
                    (p - pr.point).length()
                })
            })
            .reduce(|| 0.0, f64::max)
    }

    /// The largest distance of a kept boundary vertex of `x` from ∂Φ.
    fn boundary_drift(&self, sh: &Shared, x: &[f64]) -> f64 {
        sh.boundary
            .on_boundary
            .par_iter()
            .map(|&v| {
                let p = vertex(x, sh.stride, v as usize);
                self.surface
                    .project_boundary(p)
                    .map_or(0.0, |b| nan_is_inf((p - b.point).length()))
            })
            .reduce(|| 0.0, f64::max)
    }

    /// The target δ_bp for a mesh with this round-off floor.
    fn target(&self, floor: f64) -> f64 {
        let floor = if floor.is_finite() && floor <= MAX_TRUSTED_FLOOR {
            floor
        } else {
            0.0
        };
        self.options.cp_tolerance.max(floor)
    }

    /// Exact at a round's end: a finite δ_bp within the target, nothing collapsed. An
    /// infinite or NaN δ_bp is never within any tolerance.
    fn round_is_exact(&self, r: &RoundSummary) -> bool {
        !r.collapsed && r.delta_bp.is_finite() && r.delta_bp <= self.target(r.delta_bp_floor)
    }

    /// The continuation, each stage only if the previous one left the mesh inexact:
    /// 1. the functional as given, on Φ (vertices in tangent planes, kept boundary on ∂Φ);
    ///    1b. on genus 0 with a corner-free ∂Φ and one loop kept on it (a disk, a
    ///    sphere, several loops with the inner ones free), Φ as the obstruction: λ2
    ///    relaxed under a fading fairness term, then to 0, from the input;
    ///    1c. with pinned corners, their conformal moduli as the obstruction: the same
    ///    relaxation with the boundary kept on ∂Φ, within a band the verdict accepts;
    /// 2. the boundary as the obstruction: λ3 relaxed step by step to 0 from the input,
    ///    in full coordinates;
    ///    2b. on genus ≥ 1, the conformal class as the obstruction: λ2 relaxed to 0;
    /// 3. a far-off start: a restart from the input with a fading fairness term.
    ///
    /// The returned point is the best end point of all rounds.
    fn schedule(
        &self,
        sh: &Shared,
        x_start: Vec<f64>,
        summary: &mut CpSummary,
    ) -> Result<Schedule, CpError> {
        let o = self.options;
        let mut best = Best::default();
        let mut remaining = o.max_iterations;
        let mut x = x_start.clone();
        let off_phi = OFF_PHI_FRACTION * bbox_diameter(self.positions);
        // An exact end point too far off Φ was found: relaxing λ3 further does not help.
        let spiked = std::cell::Cell::new(false);
        let run = |round: Round,
                   x: &mut Vec<f64>,
                   summary: &mut CpSummary,
                   remaining: &mut usize,
                   best: &mut Best|
         -> Result<bool, CpError> {
            let r = self.round(sh, &round, x, summary)?;
            *remaining = remaining.saturating_sub(r.iterations);
            let mut exact = self.round_is_exact(&r);
            let mut rank = u8::from(exact) * 2;
            if exact
                && round.weight_prox == o.weight_prox
                && self.off_phi(sh, x, 1e-9 * off_phi) > off_phi
            {
                // Not an end: the rounds below may find one on Φ.
                exact = false;
                rank = 1;
                spiked.set(true);
            }
            best.offer(x, &r, rank);
            summary.rounds.push(r);
            Ok(exact)
        };
        // 1. Direct, on Φ. A fifth of the budget: on inputs that stall here (patches
        //    with corners, slivers) the round runs out its budget at δ_bp ≈ 0.1, while
        //    the continuations below finish them (measured on CAD patches: 33 iterations
        //    here left too few for the fairness rounds that end at δ_bp ≈ 1e-11). It
        //    hands on earlier when it stalls or creeps (`STALLED_GAIN`,
        //    `DIRECT_MIN_PROGRESS`, `DIRECT_MIN_WINDOW_PROGRESS`).
        let budget = remaining.min((o.max_iterations / 5).max(10));
        let direct = Round {
            label: "main".into(),
            weight_boundary: o.weight_boundary,
            weight_prox: o.weight_prox,
            fairness: 0.0,
            max_iterations: budget,
            on_surface: o.on_surface,
            normals_from_start: false,
            // Stalled on Φ, the round gives its iterations to the continuation.
            cost_tolerance: Some(STALLED_GAIN),
            min_progress: DIRECT_MIN_PROGRESS,
            min_window_progress: Some(DIRECT_MIN_WINDOW_PROGRESS),
            max_rejections_after_progress: Some(DIRECT_MAX_REJECTIONS),
            ..Round::default()
        };
        let mut exact = run(direct, &mut x, summary, &mut remaining, &mut best)?;
        // Whether `x` is where the round on Φ ended, with the boundary on ∂Φ (step 2
        // starts there).
        let mut x_ends_round_on_phi = !summary.rounds.last().is_some_and(|r| r.collapsed);
        // Step 2c tries it as a start first.
        let round_on_phi_end = x_ends_round_on_phi.then(|| x.clone());
        let mut relaxed_to = o.weight_boundary;
        let mut prox_relaxed_to = o.weight_prox;
        // 1b. Φ itself as the obstruction, on a disk with sliding corners or a sphere
        //     (whose boundary fixes no modulus, so relaxing λ3 is not what helps): on Φ
        //     the CP equations about match the unknowns (E ≈ 3V rows against 2V
        //     positions and V radii), and a scan's folds and crumples can leave no
        //     exact CP mesh on it. From the input: λ2 at 1/100 with a fading fairness
        //     term (which keeps single vertices from shooting off Φ, as they do when λ2
        //     is simply small) and a last round at λ2/10 that pulls the mesh back
        //     towards Φ, then λ2 = 0 from there: the damped Gauss-Newton steps
        //     of the CP term alone are the shortest ones, so the mesh leaves Φ only as
        //     far as the last small residuals need. Measured on a scanned bust (13 590
        //     vertices, 221 edges bent by more than 60°): exact, 99 % of the vertices
        //     within 0.11 % of the diagonal from Φ, the farthest 0.29 %; with λ2 just
        //     small (no fairness) 4–36 vertices ended 0.5–2.8 % off.
        //     Only where [`Self::phi_may_obstruct`] (no slivers, no user constraints)
        //     and on a ∂Φ without corners: boundary vertices that must slide past
        //     corners are an obstruction of their own, which step 2 finishes first
        //     (CAD patches as given: exact in 93 iterations through the fairness
        //     restart, which 1b's iterations would leave short); with corners the same
        //     relaxation is step 2c.
        //     Genus 0 with several boundary loops too, as long as only the outer loop
        //     is kept on ∂Φ: the free inner loops fix no modulus either (a vessel of 3
        //     loops, remeshed: exact in 27 iterations, 0.32 % of the diagonal off Φ;
        //     through the rounds below δ_bp 7.5e-3 at the budget).
        let phi_may_obstruct = self.phi_may_obstruct(sh);
        let corner_free = self
            .surface
            .boundary_corners(o.corner_angle_deg.to_radians())
            .is_empty();
        if !exact && phi_may_obstruct && corner_free {
            exact = self.relax_proximity_with_fairness(
                &x_start,
                false,
                o.relaxed_distance,
                &mut x,
                summary,
                &mut remaining,
                &mut best,
                &run,
            )?;
            if exact {
                prox_relaxed_to = 0.0;
            } else {
                // Later rounds start from the input at the full λ2.
                x = x_start.clone();
                x_ends_round_on_phi = false;
            }
        }
        // 1c. Pinned corners as the obstruction (k of them fix k − 3 conformal moduli,
        //     see [`Self::corners_may_obstruct`]): the boundary stays on ∂Φ through them
        //     (λ3 kept) and λ2 is relaxed as in step 2c, first from the end of the round
        //     on Φ within the band of `relaxed_distance`, then from the input, so the
        //     interior leaves Φ only as far as the moduli's mismatch needs. Before step
        //     2, which gives the boundary up instead (the roof over 20 × 12 m: exact
        //     with the boundary 0.14 % of the diagonal off ∂Φ, beyond
        //     boundary_tolerance). Step 2 runs from the round on Φ's end if this fails,
        //     and also when its exact end left Φ beyond coverage_margin: then the end
        //     nearer the verdict's bound (Φ's margin here, boundary_tolerance there) is
        //     the result (a coarse quad-split rectangle of 216 faces: 1.98 % off Φ with
        //     the boundary kept, against 0.23 % off ∂Φ with it relaxed).
        let diameter = bbox_diameter(self.positions);
        // The exact end of this step left wanting: (point, its round, its distance from
        // Φ over coverage_margin).
        let mut pinned_end: Option<(Vec<f64>, String, f64)> = None;
        if !exact && self.corners_may_obstruct(sh) && remaining > RESTART_RESERVE {
            exact = self.relax_proximity_at_corners(
                &x_start,
                round_on_phi_end.as_deref(),
                o.relaxed_distance
                    .min(PINNED_CORNERS_BAND_SHARE * o.coverage_margin),
                &mut x,
                summary,
                &mut remaining,
                &mut best,
                &run,
            )?;
            if exact {
                prox_relaxed_to = 0.0;
                let off = self.off_phi(sh, &x, 1e-9 * diameter);
                let over = off / (o.coverage_margin * diameter).max(f64::MIN_POSITIVE);
                if over > 1.0
                    && o.relax_boundary
                    && sh.boundary.active()
                    && o.weight_boundary > 0.0
                    && remaining > 0
                {
                    summary.notes.push(format!(
                        "with its corners pinned and the boundary on ∂Φ the exact mesh left Φ by {off:.3e} ({:.2} % of the diagonal), beyond coverage_margin; the boundary relaxation was tried too, and the result is the end nearer its bound",
                        100.0 * off / diameter
                    ));
                    pinned_end = Some((x.clone(), best.label.clone(), over));
                    exact = false;
                    prox_relaxed_to = o.weight_prox;
                }
            }
            if !exact {
                if let Some(end) = &round_on_phi_end {
                    x = end.clone();
                } else {
                    x = x_start.clone();
                    x_ends_round_on_phi = false;
                }
            }
        }
        // 2. The boundary as the obstruction (pinned corners fix a conformal modulus;
        //    several kept loops have moduli of their own): λ3 relaxed step by step to 0.
        if !exact && o.relax_boundary && sh.boundary.active() && o.weight_boundary > 0.0 {
            (exact, relaxed_to) = self.relax_boundary(
                sh,
                &x_start,
                x_ends_round_on_phi,
                &mut x,
                summary,
                &mut remaining,
                &mut best,
                &run,
                &spiked,
            )?;
        }
        if let Some((end, label, over)) = pinned_end {
            let relaxed_over = exact.then(|| {
                self.boundary_drift(sh, &x)
                    / (o.boundary_tolerance * diameter).max(f64::MIN_POSITIVE)
            });
            if relaxed_over.is_none_or(|r| r > over) {
                best.x = Some(end);
                best.label = label;
                relaxed_to = o.weight_boundary;
                prox_relaxed_to = 0.0;
            } else if let Some(last) = summary.rounds.last() {
                best.x = Some(x.clone());
                best.label = last.label.clone();
            }
            best.key = (2, 0.0);
            exact = true;
        }
        // 2b. The conformal class of a surface of genus g ≥ 1 as the obstruction: it has
        //     moduli (2 for a torus, 6g − 6 above) that the connectivity fixes too, and
        //     on Φ the CP equations outnumber the unknowns (E = 3V − 3χ against 3V), so
        //     an exact CP mesh must leave Φ a little. λ2 relaxed to 1/100 (a few
        //     iterations that spread the change of shape), then to 0: with 4V unknowns
        //     and E rows the CP term alone is underdetermined and its damped Gauss-Newton
        //     steps are the shortest ones, so the mesh leaves Φ only as far as the
        //     mismatch of the moduli needs (measured on the third-party tori: 1–5 % of
        //     the diagonal from an isotropic start, 13–18 iterations). Starts from the
        //     last round's end unless it collapsed.
        if !exact && o.relax_proximity && self.genus_at_least_one() && o.weight_prox > 0.0 {
            if summary.rounds.last().is_some_and(|r| r.collapsed) {
                x = best.x.clone().unwrap_or_else(|| x_start.clone());
            }
            for (factor, cap) in [(1e-2, 10), (0.0, usize::MAX)] {
                if exact || remaining == 0 {
                    break;
                }
                prox_relaxed_to = o.weight_prox * factor;
                let round = Round {
                    label: format!("proximity weight {prox_relaxed_to:e}"),
                    weight_boundary: relaxed_to,
                    weight_prox: prox_relaxed_to,
                    fairness: 0.0,
                    max_iterations: remaining.min(cap).min((o.max_iterations / 3).max(10)),
                    on_surface: false,
                    normals_from_start: true,
                    ..Round::default()
                };
                exact = run(round, &mut x, summary, &mut remaining, &mut best)?;
            }
        }
        // 2c. Φ as the obstruction on a disk with corners (step 1b's proximity
        //     relaxation, after the boundary relaxation could not finish it): a terrain
        //     whose peaks gather the curvature of cones (CGAL's three_peaks, 2 tips)
        //     stalled there at δ_bp 8.8e-2 and in the fairness restart at 1.8e-2; from
        //     here exact in 34 iterations in all, 0.40 % of the diagonal off Φ. After
        //     step 2, not before: a patch whose boundary must slide past its corners is
        //     what step 2 finishes, in fewer iterations.
        //     It leaves the fairness restart of step 3 its iterations should it fail
        //     (`RESTART_RESERVE`).
        if !exact
            && !spiked.get()
            && phi_may_obstruct
            && !corner_free
            && remaining > RESTART_RESERVE
        {
            exact = self.relax_proximity_at_corners(
                &x_start,
                round_on_phi_end.as_deref(),
                o.relaxed_distance,
                &mut x,
                summary,
                &mut remaining,
                &mut best,
                &run,
            )?;
            if exact {
                relaxed_to = o.weight_boundary;
                prox_relaxed_to = 0.0;
            }
        }
        // 3. A far-off start: a restart from the input with a fading fairness term (the
        //    displacement field kept smooth, weight ×0.1 per round) and the boundary
        //    weight reached so far, then the plain functional from where it ended.
        if !exact && o.fairness_weight > 0.0 && remaining > 0 {
            self.restart_with_fairness(
                &x_start,
                (relaxed_to, prox_relaxed_to),
                summary,
                &mut remaining,
                &mut best,
                &run,
            )?;
        }
        let last = summary.rounds.last().map(|r| r.label.clone());
        let x = match best.x {
            Some(bx) => {
                if last.as_deref() != Some(best.label.as_str()) {
                    summary.notes.push(format!(
                        "the result is the end point of round \"{}\", the best of all rounds",
                        best.label
                    ));
                }
                summary.result_round = best.label.clone();
                if let Some(r) = summary.rounds.iter().find(|r| r.label == best.label) {
                    relaxed_to = r.weight_boundary;
                    prox_relaxed_to = r.weight_prox;
                }
                bx
            }
            None => {
                summary.notes.push(
                    "every round collapsed the mesh; the result is the end point of the last round"
                        .into(),
                );
                summary.result_round = last.unwrap_or_default();
                x
            }
        };
        Ok(Schedule {
            x,
            relaxed_to,
            prox_relaxed_to,
        })
    }

    /// Step 2 of [`Self::schedule`]: λ3 relaxed step by step (1e-2, 1e-4, 0) in full
    /// coordinates, each round starting where the last ended, so the boundary stays as
    /// close to ∂Φ as an exact CP mesh allows. It starts where the round on Φ ended,
    /// which kept the boundary on ∂Φ and is nearer a CP mesh than the input (measured:
    /// alligator 34 → 25 iterations, object 66 → 31, three_peaks 61 → 47, whose
    /// relaxation then stalls at once and hands on to step 2c). But from there a
    /// stalled round's end can slide the boundary along Φ, far from ∂Φ (an anisotropic
    /// arch with sliding corners: exact 12 % of the diagonal off ∂Φ, 0.6 % from the
    /// input, with the same stop reasons and δ_bp): an exact end more than
    /// [`OFF_PHI_FRACTION`] off ∂Φ does not count, and the relaxation runs again from
    /// the input. `x` is where it starts; `x_ends_round_on_phi` says whether that is the
    /// round on Φ's end (otherwise it is the input, and there is nothing to re-run).
    /// Returns whether it ended exact and the λ3 it reached; `x` is left at the last
    /// round's end.
    #[allow(clippy::too_many_arguments)]
    fn relax_boundary(
        &self,
        sh: &Shared,
        x_start: &[f64],
        x_ends_round_on_phi: bool,
        x: &mut Vec<f64>,
        summary: &mut CpSummary,
        remaining: &mut usize,
        best: &mut Best,
        run: &impl RunRound,
        spiked: &std::cell::Cell<bool>,
    ) -> Result<(bool, f64), CpError> {
        let o = self.options;
        let diameter = bbox_diameter(self.positions);
        let mut exact = false;
        let mut relaxed_to = o.weight_boundary;
        for from_round_on_phi in [x_ends_round_on_phi, false] {
            if !from_round_on_phi {
                x.clear();
                x.extend_from_slice(x_start);
            }
            for factor in [1e-2, 1e-4, 0.0] {
                if exact || spiked.get() || *remaining == 0 {
                    break;
                }
                relaxed_to = o.weight_boundary * factor;
                let round = Round {
                    label: format!("boundary weight {relaxed_to:e}"),
                    weight_boundary: relaxed_to,
                    weight_prox: o.weight_prox,
                    fairness: 0.0,
                    max_iterations: (*remaining).min((o.max_iterations / 6).max(8)),
                    on_surface: false,
                    normals_from_start: false,
                    // Only the last (λ3 = 0) round can end exact; the others need only settle.
                    cost_tolerance: (factor > 0.0).then_some(STALLED_GAIN),
                    // The λ3 = 0 rounds that ended exact did so within 5 iterations
                    // (alligator 3, AcrossRiver at half size 4, object 3); stalled ones
                    // had gained nothing by 8 (three_peaks, CAD patches as given: cost
                    // ratio 1.0) and ran on to the round's cap of 16.
                    min_progress: if factor == 0.0 {
                        DIRECT_MIN_PROGRESS
                    } else {
                        &[]
                    },
                    ..Round::default()
                };
                exact = run(round, x, summary, remaining, best)?;
                // No admissible step from its start (a face already turned 90° from the
                // input's normal: three_peaks from the round on Φ's end, whose tips slid
                // along Φ) or at its first iteration (the step guard refused every
                // damping): the next rounds start from the same point with only λ3
                // changed, and fared the same (three_peaks: three such rounds of one
                // iteration each, before the start was checked).
                if !exact
                    && summary.rounds.last().is_some_and(|r| {
                        r.stop_reason == StopReason::InadmissibleStart
                            || (r.stop_reason == StopReason::NoProgress && r.iterations <= 1)
                    })
                {
                    break;
                }
            }
            if !(exact && from_round_on_phi) {
                break;
            }
            let drift = self.boundary_drift(sh, x);
            if drift <= OFF_PHI_FRACTION * diameter {
                break;
            }
            summary.notes.push(format!(
                "the boundary relaxation from the end of the round on Φ ended exact but \
                 {drift:.3e} ({:.2} % of the diagonal) off ∂Φ; it ran again from the input",
                100.0 * drift / diameter
            ));
            best.demote(1);
            exact = false;
        }
        Ok((exact, relaxed_to))
    }

    /// Step 2c of [`Self::schedule`]: the proximity relaxation of step 1b, first from
    /// where the round on Φ ended (`round_on_phi_end`, when it kept the boundary on ∂Φ
    /// and a band is set), which is nearer an exact CP mesh than the input, then from
    /// the input. The first start counts only when the banded polish finds an exact CP
    /// mesh within the band, and gets at most [`NEAR_START_BUDGET`] iterations: from
    /// it three_peaks ended exact 0.40 % of the diagonal off Φ (1.19 % from the input,
    /// where no exact CP mesh lies within the band and the plain polish leaves it), but
    /// a terrain as given (AcrossRiver) found none within the band from there and one
    /// from the input. Leaves [`RESTART_RESERVE`] iterations of `remaining`; `x` is
    /// left at the last round's end.
    #[allow(clippy::too_many_arguments)]
    fn relax_proximity_at_corners(
        &self,
        x_start: &[f64],
        round_on_phi_end: Option<&[f64]>,
        relaxed_distance: f64,
        x: &mut Vec<f64>,
        summary: &mut CpSummary,
        remaining: &mut usize,
        best: &mut Best,
        run: &impl RunRound,
    ) -> Result<bool, CpError> {
        if let Some(near) = round_on_phi_end.filter(|_| relaxed_distance > 0.0) {
            let granted = (*remaining - RESTART_RESERVE).min(NEAR_START_BUDGET);
            let mut budget = granted;
            let exact = self.relax_proximity_with_fairness(
                near,
                true,
                relaxed_distance,
                x,
                summary,
                &mut budget,
                best,
                run,
            )?;
            *remaining -= granted - budget;
            if exact {
                return Ok(true);
            }
            summary.notes.push(
                "the proximity relaxation from the end of the round on Φ found no exact CP \
                 mesh within relaxed_distance of Φ; it ran again from the input"
                    .into(),
            );
            if *remaining <= RESTART_RESERVE {
                return Ok(false);
            }
        }
        let mut budget = *remaining - RESTART_RESERVE;
        let exact = self.relax_proximity_with_fairness(
            x_start,
            false,
            relaxed_distance,
            x,
            summary,
            &mut budget,
            best,
            run,
        )?;
        *remaining = budget + RESTART_RESERVE;
        Ok(exact)
    }

    /// Step 3 of [`Self::schedule`]: from the input, with the weights
    /// (λ3, λ2) = `weights` reached so far, rounds of 6 iterations under a fairness term
    /// fading ×0.1 (at most 6, until δ_bp < 1e-3), then the plain functional from there
    /// with the rest of the budget.
    fn restart_with_fairness(
        &self,
        x_start: &[f64],
        weights: (f64, f64),
        summary: &mut CpSummary,
        remaining: &mut usize,
        best: &mut Best,
        run: &impl RunRound,
    ) -> Result<(), CpError> {
        let (weight_boundary, weight_prox) = weights;
        let mut y = x_start.to_vec();
        let mut w = self.options.fairness_weight;
        for k in 0..6 {
            if *remaining == 0 {
                break;
            }
            let round = Round {
                label: format!("fairness {k}"),
                weight_boundary,
                weight_prox,
                fairness: w,
                max_iterations: (*remaining).min(6),
                on_surface: false,
                normals_from_start: false,
                ..Round::default()
            };
            run(round, &mut y, summary, remaining, best)?;
            w *= 0.1;
            if summary
                .rounds
                .last()
                .is_some_and(|r| !r.collapsed && r.delta_bp < 1e-3)
            {
                break;
            }
        }
        if *remaining > 0 {
            let round = Round {
                label: "main after fairness".into(),
                weight_boundary,
                weight_prox,
                fairness: 0.0,
                max_iterations: *remaining,
                on_surface: false,
                normals_from_start: false,
                ..Round::default()
            };
            run(round, &mut y, summary, remaining, best)?;
        }
        Ok(())
    }

    /// Step 1b of [`Self::schedule`]: from `x_start`, λ2 at 1/100 of its value under a
    /// fairness term fading ×0.1 per round of 5 iterations, until δ_bp < 1e-2 (at most
    /// 5 rounds); a round that lowers δ_bp by less than a fifth (held near Φ in a local
    /// minimum of the CP and proximity terms) lowers λ2 ×0.1 for the next. Once δ_bp is
    /// below [`PULL_BELOW_DELTA`], one last round at λ2/10 pulls the mesh back towards
    /// Φ: the weak λ2 that let the folds unfold also let single vertices drift (see
    /// the constant for what it bought). Each round's
    /// guard holds the faces' orientation at its own start: the solution may need a
    /// face on a fold of the scan to stand up from where the remesher laid it (a bust
    /// at 20 000 faces stalled at δ_bp 0.52 against the input's normals, for λ2 down to
    /// 1e-4). Then λ2 = 0 from where that ended, within the band of `relaxed_distance`
    /// first; `band_only`: no plain polish when no exact CP mesh lies within the band.
    /// Returns whether the last round ended exact; `x` is left there.
    #[allow(clippy::too_many_arguments)]
    fn relax_proximity_with_fairness(
        &self,
        x_start: &[f64],
        band_only: bool,
        relaxed_distance: f64,
        x: &mut Vec<f64>,
        summary: &mut CpSummary,
        remaining: &mut usize,
        best: &mut Best,
        run: &impl RunRound,
    ) -> Result<bool, CpError> {
        let o = self.options;
        let mut weight_prox = o.weight_prox * 1e-2;
        x.clear();
        x.extend_from_slice(x_start);
        let mut fairness = o.fairness_weight;
        let mut last_delta = f64::INFINITY;
        let mut pulled = false;
        for k in 0..5 {
            if *remaining == 0 {
                return Ok(false);
            }
            let round = Round {
                label: format!("proximity weight {weight_prox:e}, fairness {k}"),
                weight_boundary: o.weight_boundary,
                weight_prox,
                fairness,
                max_iterations: (*remaining).min(if pulled { PULL_MAX_ITERATIONS } else { 5 }),
                on_surface: false,
                normals_from_start: true,
                // Under the fairness term a round settles in one or two steps; the
                // rest gained nothing (see `STALLED_GAIN`).
                cost_tolerance: Some(STALLED_GAIN),
                ..Round::default()
            };
            if run(round, x, summary, remaining, best)? {
                return Ok(true);
            }
            let Some(r) = summary.rounds.last() else {
                break;
            };
            if r.collapsed || r.delta_bp < 1e-2 || pulled {
                break;
            }
            if r.delta_bp > 0.8 * last_delta {
                weight_prox *= 0.1;
            }
            last_delta = r.delta_bp;
            fairness *= 0.1;
            if r.delta_bp < PULL_BELOW_DELTA {
                weight_prox = o.weight_prox * PULL_FACTOR;
                pulled = true;
            }
        }
        if *remaining == 0 || summary.rounds.last().is_some_and(|r| r.collapsed) {
            return Ok(false);
        }
        let band =
            (relaxed_distance > 0.0).then(|| relaxed_distance * bbox_diameter(self.positions));
        let polish = Round {
            label: "proximity weight 0".into(),
            weight_boundary: o.weight_boundary,
            weight_prox: 0.0,
            fairness: 0.0,
            // Without λ2 the CP term is underdetermined, and its first Gauss-Newton steps
            // at the default damping (1e-8) are long and rejected (the bust at 13 530
            // faces: six rejections before μ reached 2e-2, the round's 15 iterations
            // ran out at δ_bp 1e-8; from 1e-4: exact in 12). From 1e-3 rather than 1e-4:
            // one or two rejections fewer on spot, triceratops and fandisk (23 → 22, 25 →
            // 24, 41 → 39 iterations), no row of the remesh tables worse.
            initial_damping: Some(1e-3),
            // The rest of the budget while it gains: a CAD part whose creases the mesh
            // must round off Φ converges here linearly, then quadratically (fandisk:
            // exact after 20 iterations of this round; capped at 15 it ended at δ_bp
            // 1.2e-2 and the fairness restart after it stalled at 0.10).
            max_iterations: *remaining,
            on_surface: false,
            normals_from_start: true,
            cost_tolerance: Some(POLISH_STALLED_GAIN),
            min_damping_decrease: Some(POLISH_MIN_DAMPING_DECREASE),
            polish: true,
            max_step_fraction: Some(POLISH_MAX_STEP_FRACTION),
            ..Round::default()
        };
        let Some(band) = band else {
            return run(polish, x, summary, remaining, best);
        };
        let banded = Round {
            label: "proximity weight 0 within the band".into(),
            min_progress: BAND_MIN_PROGRESS,
            distance_band: Some(band),
            ..polish.clone()
        };
        if run(banded, x, summary, remaining, best)? {
            return Ok(true);
        }
        let Some(r) = summary.rounds.last() else {
            return Ok(false);
        };
        if *remaining == 0 || r.collapsed {
            return Ok(false);
        }
        let handed_over = r.stop_reason == StopReason::ResidualTolerance;
        if !handed_over && band_only {
            return Ok(false);
        }
        if !handed_over {
            // No exact CP mesh within the band near here: let the mesh leave it.
            summary.notes.push(format!(
                "no exact CP mesh found within relaxed_distance = {}{} of the diagonal from Φ ({band:.3e} model units; δ_bp {:.3e} there): the last round lets the mesh leave that band (a finer remesh or a larger relaxed_distance may keep it in)",
                o.relaxed_distance,
                if relaxed_distance < o.relaxed_distance {
                    format!(", capped with pinned corners at {PINNED_CORNERS_BAND_SHARE} × coverage_margin = {relaxed_distance}")
                } else {
                    String::new()
                },
                r.delta_bp
            ));
        }
        let finish = Round {
            max_iterations: *remaining,
            // From the hand-over the steps left are Newton's own, a few ulps long.
            initial_damping: if handed_over {
                None
            } else {
                polish.initial_damping
            },
            ..polish
        };
        run(finish, x, summary, remaining, best)
    }

    /// One damped Gauss-Newton solve, on Φ or in full coordinates; `x` is left at its end
    /// point (full coordinates either way).
    fn round(
        &self,
        sh: &Shared,
        round: &Round,
        x: &mut [f64],
        summary: &mut CpSummary,
    ) -> Result<RoundSummary, CpError> {
        let o = self.options;
        let (n, stride) = (sh.n, sh.stride);
        let positions: Vec<DVec3> = (0..n).map(|i| vertex(x, stride, i)).collect();
        let mut shortest = vec![f64::INFINITY; n];
        for &[a, b] in &sh.all_edges {
            let l = (positions[a as usize] - positions[b as usize]).length();
            shortest[a as usize] = shortest[a as usize].min(l);
            shortest[b as usize] = shortest[b as usize].min(l);
        }
        let max_move_sq: Vec<f64> = shortest
            .iter()
            .map(|l| (round.max_step_fraction.unwrap_or(o.max_step_fraction) * l).powi(2))
            .collect();
        let diameter = bbox_diameter(&positions);
        let normals = if round.normals_from_start {
            Arc::new(face_normals(&positions, &self.triangles))
        } else {
            sh.input_normals.clone()
        };
        let solver_options = SolverOptions {
            max_iterations: round.max_iterations,
            // Residuals are lengths: machine precision of coordinates of size ~diameter
            // is ~1e-16·diameter, and a sum of four lengths carries a few ulps of it.
            residual_tolerance: if round.distance_band.is_some() {
                BAND_HANDOVER_RESIDUAL * diameter
            } else {
                1e-15 * diameter
            },
            step_tolerance: 1e-15,
            ordering: o.ordering,
            // Φ's kinks bend steps away from the linear model (see max_backtracks); on
            // a smooth Φ a rejected step is damped as usual: halving it there led the
            // saddle rectangle with sliding corners to an exact CP mesh whose corner
            // faces were slivers of 0.1° (tests/awkward.rs), damping to a sound one.
            max_backtracks: if self.surface.is_polyhedral() { 2 } else { 0 },
            damp_truncated_steps: true,
            initial_damping: round
                .initial_damping
                .unwrap_or(SolverOptions::default().initial_damping),
            cost_tolerance: round
                .cost_tolerance
                .unwrap_or(SolverOptions::default().cost_tolerance),
            min_progress: round.min_progress.to_vec(),
            min_window_progress: round.min_window_progress,
            max_rejections_after_progress: round.max_rejections_after_progress,
            min_damping_decrease: round
                .min_damping_decrease
                .unwrap_or(SolverOptions::default().min_damping_decrease),
            cost_tolerance_after_rejection: !round.polish,
            max_factor_bytes: o.max_factor_memory,
            ..SolverOptions::default()
        };
        let s = if round.on_surface {
            let wb = round.weight_boundary;
            self.solve_on_surface(sh, wb, &positions, normals, max_move_sq, &solver_options, x)?
        } else {
            self.solve_full(
                sh,
                round,
                &positions,
                normals,
                max_move_sq,
                &solver_options,
                x,
            )?
        };
        let m = self.measure_round(x, &mut summary.measure_seconds);
        summary.iterations += s.iterations;
        add_times(&mut summary.times, &s.times);
        summary.factorizations += s.factorizations;
        summary.factor_nnz = summary.factor_nnz.max(s.factor_nnz);
        summary.factor_flops = summary.factor_flops.max(s.factor_flops);
        summary.pcg_iterations += s.pcg_iterations;
        summary.history.extend(s.history);
        summary.family_costs = s.family_costs;
        Ok(RoundSummary {
            label: round.label.clone(),
            weight_boundary: round.weight_boundary,
            weight_prox: round.weight_prox,
            fairness_weight: round.fairness,
            iterations: s.iterations,
            stop_reason: s.stop_reason,
            delta_bp: m.delta_bp,
            delta_bp_floor: m.floor,
            collapsed: m.collapsed,
        })
    }

    fn solve(
        &self,
        problem: &mut Problem<'_>,
        x: &mut [f64],
        options: &SolverOptions,
    ) -> Result<SolveSummary, CpError> {
        Ok(match self.progress {
            Some(p) => cpmesh_lsq::solve_with_progress(problem, x, options, p)?,
            None => cpmesh_lsq::solve(problem, x, options)?,
        })
    }

    /// The CP term alone on Φ: vertices move in their tangent planes and are projected
    /// back onto Φ (kept boundary vertices onto ∂Φ) after every step, so the proximity
    /// terms hold exactly.
    fn solve_on_surface(
        &self,
        sh: &Shared,
        weight_boundary: f64,
        positions: &[DVec3],
        normals: Arc<Vec<DVec3>>,
        max_move_sq: Vec<f64>,
        solver_options: &SolverOptions,
        x: &mut [f64],
    ) -> Result<SolveSummary, CpError> {
        let (n, stride) = (sh.n, sh.stride);
        let rs = stride - 1;
        let freedom: Vec<Freedom> = (0..n)
            .map(|i| {
                if sh.fixed[stride * i] {
                    Freedom::Fixed
                } else if sh.boundary.is_on_boundary[i] && weight_boundary > 0.0 {
                    // λ3 = 0 asks for no boundary term: the boundary is free on Φ.
                    Freedom::Boundary
                } else {
                    Freedom::Surface
                }
            })
            .collect();
        let chart = Arc::new(Chart::new(
            positions,
            freedom.clone(),
            self.surface.clone(),
            rs,
        ));
        let mut xr = vec![0.0; rs * n];
        let mut fixed_r = vec![false; rs * n];
        for i in 0..n {
            match freedom[i] {
                Freedom::Fixed => fixed_r[rs * i..rs * i + 2].fill(true),
                Freedom::Boundary => fixed_r[rs * i + 1] = true,
                Freedom::Surface => {}
            }
            if stride == 4 {
                xr[rs * i + 2] = x[4 * i + 3];
                fixed_r[rs * i + 2] = sh.fixed[4 * i + 3];
            }
        }
        let family: Box<dyn ResidualFamily> = match self.options.energy {
            Energy::Cp => Box::new(OnChart::new(
                CpEdgeTerm {
                    quads: sh.interior.clone(),
                },
                3,
                chart.clone(),
            )),
            Energy::Bp => Box::new(OnChart::new(
                BpEdgeTerm {
                    edges: sh.all_edges.clone(),
                },
                4,
                chart.clone(),
            )),
        };
        let guard = StepGuard::new(
            self.triangles.clone(),
            normals.clone(),
            Layout::Chart(chart.clone()),
            max_move_sq,
        );
        let mut problem = Problem {
            n_variables: xr.len(),
            families: vec![(family, self.options.weight_cp)],
            fixed: fixed_r,
            step_check: Some(Box::new(guard)),
        };
        let s = self.solve(&mut problem, &mut xr, solver_options)?;
        let end = chart.positions(&chart.snapshot(), &xr);
        for i in 0..n {
            x[stride * i..stride * i + 3].copy_from_slice(&end[i].to_array());
            if stride == 4 {
                x[4 * i + 3] = xr[rs * i + 2];
            }
        }
        Ok(s)
    }

    /// F = λ1 f_cp|bp + λ2 f_prox + λ3 f_prox∂ (+ fairness) in full coordinates.
    fn solve_full(
        &self,
        sh: &Shared,
        round: &Round,
        positions: &[DVec3],
        normals: Arc<Vec<DVec3>>,
        max_move_sq: Vec<f64>,
        solver_options: &SolverOptions,
        x: &mut [f64],
    ) -> Result<SolveSummary, CpError> {
        let o = self.options;
        let (n, stride) = (sh.n, sh.stride);
        let mut families: Vec<(Box<dyn ResidualFamily>, f64)> = Vec::new();
        match o.energy {
            Energy::Cp => families.push((
                Box::new(CpEdgeTerm {
                    quads: sh.interior.clone(),
                }),
                o.weight_cp,
            )),
            Energy::Bp => families.push((
                Box::new(BpEdgeTerm {
                    edges: sh.all_edges.clone(),
                }),
                o.weight_cp,
            )),
        }
        let mut proximity =
            ProximityTerm::new((0..n as u32).collect(), stride, self.surface.clone());
        // At the full λ2 the mesh keeps to Φ, and the tangent plane of the face under the
        // foot point (the paper's residual) lets it round a crease of a CAD part; in the
        // rounds with λ2 relaxed, vertices beside a scan's spikes drift off by more than
        // that plane sees. Measured: a CAD part with 4 boundary loops and sharp creases
        // (CGAL's mech-holes-shark) exact in 84 iterations with this split, inexact at
        // the budget (δ_bp 8e-4) with the distance in every round; the scans' results
        // the same either way.
        proximity.distance_at_ridges = round.weight_prox < o.weight_prox;
        families.push((Box::new(proximity), round.weight_prox));
        if let Some(half_width) = round.distance_band {
            let band = ProximityTerm::band(
                (0..n as u32).collect(),
                stride,
                self.surface.clone(),
                half_width,
            );
            families.push((Box::new(band), o.weight_prox * PULL_FACTOR));
        }
        if sh.boundary.active() && round.weight_boundary > 0.0 {
            families.push((
                Box::new(BoundaryTerm::new(
                    sh.boundary.on_boundary.clone(),
                    stride,
                    self.surface.clone(),
                )),
                round.weight_boundary,
            ));
        }
        if round.fairness > 0.0 {
            families.push((
                Box::new(DisplacementSmoothness {
                    edges: sh.all_edges.clone(),
                    stride,
                    anchors: positions.to_vec(),
                }),
                round.fairness,
            ));
        }
        let guard = StepGuard::new(
            self.triangles.clone(),
            normals.clone(),
            Layout::Stride(stride),
            max_move_sq,
        );
        let mut problem = Problem {
            n_variables: x.len(),
            families,
            fixed: sh.fixed.clone(),
            step_check: Some(Box::new(guard)),
        };
        self.solve(&mut problem, x, solver_options)
    }

    /// Measure the result: CP geometry, exactness and degeneracy, drift from Φ and ∂Φ
    /// in model units, the verdict, and the obstruction left if it is not exact.
    fn finish(
        &self,
        sh: &Shared,
        schedule: Schedule,
        mut summary: CpSummary,
        start: Instant,
    ) -> CpResult {
        let o = self.options;
        let (n, stride) = (sh.n, sh.stride);
        let x = schedule.x;
        let positions: Vec<DVec3> = (0..n).map(|i| vertex(&x, stride, i)).collect();
        let t = Instant::now();
        let geometry = CpGeometry::new(&positions, &self.triangles);
        // δ_prox and δ_prox∂ as the paper defines them (Fig. 7): distances to the tangent
        // plane τ at π(v) and to the boundary tangent line T at π̃(v); the drifts are the
        // distances to π(v) and π̃(v) themselves.
        let (surface_d, surface_drift): (Vec<f64>, Vec<f64>) = positions
            .par_iter()
            .map(|&p| {
                let pr = self.surface.project(p);
                (
                    pr.normal.dot(p - pr.point).abs(),
                    nan_is_inf((p - pr.point).length()),
                )
            })
            .unzip();
        let boundary_proj = |v: u32| {
            let p = positions[v as usize];
            self.surface.project_boundary(p).map(|b| (p, b))
        };
        let (boundary_d, boundary_drift): (Vec<f64>, Vec<f64>) = sh
            .boundary
            .on_boundary
            .par_iter()
            .map(|&v| {
                boundary_proj(v).map_or((0.0, 0.0), |(p, b)| {
                    (
                        distance_to_line(p, b.point, b.tangent),
                        nan_is_inf((p - b.point).length()),
                    )
                })
            })
            .unzip();
        let loops = self.topology.boundary_loops();
        summary.boundary_loop_drift = loops
            .iter()
            .map(|l| {
                l.par_iter()
                    .map(|&v| {
                        boundary_proj(v).map_or(0.0, |(p, b)| nan_is_inf((p - b.point).length()))
                    })
                    .reduce(|| 0.0, f64::max)
            })
            .collect();
        let mut q = quality(
            &positions,
            &self.triangles,
            self.topology,
            &geometry,
            &surface_d,
            &boundary_d,
        );
        q.surface_drift = surface_drift.iter().copied().fold(0.0, f64::max);
        q.boundary_drift = boundary_drift.iter().copied().fold(0.0, f64::max);
        summary.measure_seconds += t.elapsed().as_secs_f64();
        summary.degenerate = q.degeneracies();
        let target = self.target(q.delta_bp_floor);
        summary.converged =
            summary.degenerate.is_empty() && q.delta_bp.is_finite() && q.delta_bp <= target;
        summary.quality = q;
        let q = &summary.quality;
        if summary.converged && q.delta_bp > o.cp_tolerance {
            summary.notes.push(format!(
                "δ_bp = {:.3e} is above cp_tolerance = {:e} but within the double-precision floor {:.3e} of this mesh (short edges far from the origin: 4ε·|p|/l); counted as exact",
                q.delta_bp, o.cp_tolerance, q.delta_bp_floor
            ));
        }
        if !summary.degenerate.is_empty() {
            summary.notes.push(format!(
                "degenerate result, not an exact CP mesh whatever δ_bp (= {:.3e}) says: {}",
                q.delta_bp,
                summary.degenerate.join("; ")
            ));
        }
        let diameter = bbox_diameter(&positions);
        if summary.converged && schedule.relaxed_to < o.weight_boundary {
            summary.notes.push(format!(
                "exact CP mesh reached with the boundary term relaxed to λ3 = {:e}: the boundary was the obstruction; it stays within {:.3e} ({:.2} % of the diagonal) of ∂Φ",
                schedule.relaxed_to,
                q.boundary_drift,
                100.0 * q.boundary_drift / diameter
            ));
        }
        if summary.converged && schedule.prox_relaxed_to < o.weight_prox {
            let genus = summary.genus.unwrap_or(0);
            let why = if genus >= 1 {
                format!("the conformal class of the genus-{genus} surface was the obstruction")
            } else if summary.pinned_corners > 3 {
                format!(
                    "the {} pinned corners fix {} of the disk that the connectivity does not share, and the boundary stays on ∂Φ through them",
                    summary.pinned_corners,
                    moduli(summary.pinned_corners - 3)
                )
            } else {
                "Φ itself was the obstruction (no exact CP mesh on it near the start: a scan's folds and crumples, a terrain's peaks)".into()
            };
            summary.notes.push(format!(
                "exact CP mesh reached with the proximity term relaxed to λ2 = {:e}: {why}, so the mesh left Φ by up to {:.3e} ({:.2} % of the diagonal)",
                schedule.prox_relaxed_to,
                q.surface_drift,
                100.0 * q.surface_drift / diameter
            ));
        }
        let failures = self.judge_coverage(sh, &positions, &mut summary, schedule.relaxed_to);
        if summary.converged && !failures.is_empty() {
            let list: Vec<String> = failures
                .iter()
                .map(|ob| format!("{}: {}", ob.kind, ob.detail))
                .collect();
            summary.notes.push(format!(
                "exact CP mesh, but not a success: {}",
                list.join("; ")
            ));
        }
        if !summary.converged {
            summary.obstructions = self.obstructions(&summary, diameter);
            let list: Vec<String> = summary
                .obstructions
                .iter()
                .map(|ob| format!("{}: {} ({})", ob.kind, ob.detail, ob.remedy))
                .collect();
            summary.notes.push(format!(
                "no exact CP mesh reached: δ_bp = {:.3e} is left in the CP term (λ3 relaxed to {:e}); obstructions: {}",
                summary.quality.delta_bp,
                schedule.relaxed_to,
                list.join("; ")
            ));
        }
        summary.obstructions.extend(failures);
        let radii = match o.energy {
            Energy::Bp => (0..n).map(|i| x[4 * i + 3]).collect(),
            Energy::Cp => geometry.vertex_radii.clone(),
        };
        summary.seconds = start.elapsed().as_secs_f64();
        CpResult {
            positions,
            radii,
            geometry,
            summary,
        }
    }

    /// The verdict beyond δ_bp: how much of Φ the result and the start cover (overall and
    /// per loop of ∂Φ), and what keeps an exact result from being a success: Φ lost
    /// beyond `coverage_margin`, ∂Φ left uncovered beyond `boundary_coverage`, a kept
    /// loop off ∂Φ beyond `boundary_tolerance`, knife-edge faces the start had not. Sets
    /// `summary.coverage` and `summary.success`; returns the failures.
    fn judge_coverage(
        &self,
        sh: &Shared,
        positions: &[DVec3],
        summary: &mut CpSummary,
        relaxed_to: f64,
    ) -> Vec<Obstruction> {
        let o = self.options;
        let t = Instant::now();
        let diagonal = bbox_diameter(self.positions);
        let (samples, sampled) = coverage::samples_of(
            self.surface.as_ref(),
            self.positions,
            &self.triangles,
            self.topology,
        );
        let result = coverage::measure(&samples, positions, &self.triangles, diagonal);
        let start = coverage::measure(&samples, self.positions, &self.triangles, diagonal);
        let loops = self.topology.boundary_loops();
        let kept: Vec<&[u32]> = sh
            .boundary
            .kept_loops
            .iter()
            .map(|&k| loops[k].as_slice())
            .collect();
        let loop_kept = coverage::kept_loops_of_phi(&samples, self.positions, &kept);
        let (_, start_knife_edge_faces) = angle_stats(self.positions, &self.triangles);
        let knife_edge_faces = summary.quality.sliver_faces;
        let pct = |d: f64| 100.0 * d / diagonal;
        let mut failures = Vec::new();
        match (&result, &start) {
            (None, _) => failures.push(Obstruction {
                kind: "coverage".into(),
                value: f64::INFINITY,
                detail: "how much of Φ the result covers could not be measured (its faces \
                         cannot be projected onto)"
                    .into(),
                remedy: "see the degeneracies; remesh (`--remesh`)".into(),
            }),
            (Some(r), s) => {
                let start_phi = s.as_ref().map_or(0.0, |s| s.phi_to_mesh);
                if r.phi_to_mesh > start_phi + o.coverage_margin * diagonal {
                    let free = !sh.boundary.free_loops.is_empty();
                    failures.push(Obstruction {
                        kind: "coverage".into(),
                        value: r.phi_to_mesh_fraction,
                        detail: format!(
                            "a point of Φ is {:.3e} ({:.2} % of the diagonal) from the result; the start left at most {:.3e} ({:.2} %) uncovered, and coverage_margin allows {} % more",
                            r.phi_to_mesh,
                            pct(r.phi_to_mesh),
                            start_phi,
                            pct(start_phi),
                            100.0 * o.coverage_margin
                        ),
                        remedy: if free {
                            "boundary_loops = \"all\" (`--boundary-loops all`): a loop left free on Φ slides along it and gives up the strip it leaves".into()
                        } else if summary.pinned_corners > 3 {
                            format!(
                                "the {} pinned corners fix {} the connectivity does not match, and the exact mesh left Φ by up to {:.3e} ({:.2} %) to keep its edge on ∂Φ through them: a finer start (`--remesh-faces`, twice the faces: a CAD patch 0.43 → 0.18 %), allow_inexact to accept it, or corners = \"slide\" (which cuts the corners off instead)",
                                summary.pinned_corners,
                                moduli(summary.pinned_corners - 3),
                                summary.quality.surface_drift,
                                pct(summary.quality.surface_drift)
                            )
                        } else {
                            "a finer start (`--remesh-faces`), or allow_inexact to accept it".into()
                        },
                    });
                }
                for (k, &on) in loop_kept.iter().enumerate() {
                    let (d, sd, from) = if on {
                        let sd = s.as_ref().map_or(0.0, |s| s.loop_to_boundary[k]);
                        (r.loop_to_boundary[k], sd, "the result's edge")
                    } else {
                        let sd = s.as_ref().map_or(0.0, |s| s.loop_to_mesh[k]);
                        (r.loop_to_mesh[k], sd, "the result (a loop left free)")
                    };
                    if d > o.boundary_coverage * diagonal {
                        failures.push(Obstruction {
                            kind: "boundary coverage".into(),
                            value: d / diagonal,
                            detail: format!(
                                "a point of ∂Φ loop {k} ({} edges) is {d:.3e} ({:.2} % of the diagonal) from {from}, beyond boundary_coverage = {} % (the start: {:.2} %)",
                                samples.boundary_loops[k].len() / 2,
                                pct(d),
                                100.0 * o.boundary_coverage,
                                pct(sd)
                            ),
                            remedy: if sd > o.boundary_coverage * diagonal {
                                "the start itself does not reach ∂Φ this closely: a finer start (`--remesh-faces`)".into()
                            } else if !on {
                                "boundary_loops = \"all\" (`--boundary-loops all`)".into()
                            } else if summary.sliding_corners > 0 && o.corners == CornerMode::Slide {
                                "corners = \"auto\" (the default): vertices sliding along ∂Φ past its corners cut them off; pinned, the edge runs through them".into()
                            } else if summary.sliding_corners > 0 {
                                format!("{} corners of ∂Φ have no start vertex on them and slide, cutting them off: a start with a vertex on each corner (`--remesh`), or corners = \"pinned\"", summary.sliding_corners)
                            } else {
                                "the boundary was given up for exactness (corners cut, loops pulled in): a start whose connectivity fits ∂Φ, or allow_inexact to accept it".into()
                            },
                        });
                    }
                }
            }
        }
        for (k, &d) in summary.boundary_loop_drift.iter().enumerate() {
            if summary.boundary_loop_kept[k] && d > o.boundary_tolerance * diagonal {
                failures.push(Obstruction {
                    kind: "boundary drift".into(),
                    value: d / diagonal,
                    detail: format!(
                        "boundary loop {k} of the mesh ({} vertices), kept on ∂Φ, ends {d:.3e} ({:.3} % of the diagonal) off it, beyond boundary_tolerance = {} % (λ3 relaxed to {:e})",
                        loops[k].len(),
                        pct(d),
                        100.0 * o.boundary_tolerance,
                        relaxed_to
                    ),
                    remedy: "an exact CP mesh with this connectivity needs the boundary off ∂Φ (corners, or the conformal modulus of several kept loops): a start whose connectivity fits Φ's modulus, or allow_inexact to accept it".into(),
                });
            }
        }
        if knife_edge_faces > 0 && start_knife_edge_faces == 0 {
            failures.push(Obstruction {
                kind: "knife edges".into(),
                value: knife_edge_faces as f64,
                detail: format!(
                    "{knife_edge_faces} faces of the result have an angle below {SLIVER_ANGLE_DEG}° (smallest {:.1}°), the start had none",
                    summary.quality.min_angle_deg
                ),
                remedy: "a finer start (`--remesh-faces`), or allow_inexact to accept the panels".into(),
            });
        }
        summary.success = summary.converged && failures.is_empty();
        summary.modulus = crate::modulus::report(self.positions, positions, self.topology);
        summary.corner_modulus = self.corner_modulus(sh, positions);
        summary.coverage = CoverageReport {
            diagonal,
            sampled: sampled.into(),
            result,
            start,
            loop_kept,
            knife_edge_faces,
            start_knife_edge_faces,
        };
        summary.measure_seconds += t.elapsed().as_secs_f64();
        failures
    }

    /// For a disk with four pinned corners: the quad moduli of the start (Φ's), the
    /// connectivity and the result ([`crate::modulus::quad_modulus`], the corners in
    /// the order of their loop).
    fn corner_modulus(
        &self,
        sh: &Shared,
        positions: &[DVec3],
    ) -> Option<crate::modulus::ModulusReport> {
        if sh.pinned_vertices.len() != 4 || self.topology.boundary_loops().len() != 1 {
            return None;
        }
        let ordered: Vec<u32> = self.topology.boundary_loops()[0]
            .iter()
            .copied()
            .filter(|v| sh.pinned_vertices.binary_search(v).is_ok())
            .collect();
        let corners: [u32; 4] = ordered.try_into().ok()?;
        crate::modulus::quad_report(self.positions, positions, self.topology, corners)
    }

    /// What keeps the mesh from being exact, each with its number and the option that
    /// would lift it, most likely first.
    fn obstructions(&self, s: &CpSummary, diameter: f64) -> Vec<Obstruction> {
        let o = self.options;
        let q = &s.quality;
        let mut out = Vec::new();
        let (input_min_angle, input_slivers) = angle_stats(self.positions, &self.triangles);
        if q.sliver_faces > 0 || input_slivers > 0 {
            out.push(Obstruction {
                kind: "slivers".into(),
                value: q.min_angle_deg.min(input_min_angle),
                detail: format!(
                    "{} faces of the input and {} at the end have an angle below {SLIVER_ANGLE_DEG}° (smallest {:.1}° in the input, {:.1}° at the end)",
                    input_slivers, q.sliver_faces, input_min_angle, q.min_angle_deg
                ),
                remedy: "remesh the input isotropically: `cpmesh optimize --remesh`, or the stage mesh.remesh before cp.optimize".into(),
            });
        }
        if s.pinned_corners > 0 {
            out.push(Obstruction {
                kind: "corners".into(),
                value: s.pinned_corners as f64,
                detail: format!(
                    "{} corners of ∂Φ are pinned: marked points fix a conformal modulus the connectivity rarely matches",
                    s.pinned_corners
                ),
                remedy: "corners = \"slide\" (`--corners slide`)".into(),
            });
        }
        let genus = s.genus.unwrap_or(0);
        if genus >= 1 {
            out.push(Obstruction {
                kind: "conformal class".into(),
                value: genus as f64,
                detail: format!(
                    "genus {genus}: the surface has conformal moduli an arbitrary connectivity does not share"
                ),
                remedy: if o.relax_proximity {
                    "start from an isotropic centroidal-Voronoi mesh of Φ: `cpmesh optimize --remesh`".into()
                } else {
                    "relax_proximity = true (the mesh then leaves Φ as far as the moduli need), from an isotropic start (`--remesh`)".into()
                },
            });
        } else if s.boundary_loops >= 2 {
            let kept_all = s.boundary_loops_kept == s.boundary_loops;
            out.push(Obstruction {
                kind: "conformal class".into(),
                value: s.boundary_loops as f64,
                detail: format!(
                    "{} boundary loops ({} kept on ∂Φ, boundary drift {:.3e}, {:.2} % of the diagonal): their conformal moduli must match the connectivity's",
                    s.boundary_loops,
                    s.boundary_loops_kept,
                    q.boundary_drift,
                    100.0 * q.boundary_drift / diameter
                ),
                remedy: if kept_all {
                    "boundary_loops = \"outer\" (only the outer loop on ∂Φ)".into()
                } else {
                    "lower weight_boundary, or remesh (`--remesh`)".into()
                },
            });
        }
        let (creases, sharpest) = creases(self.positions, self.topology);
        if creases > 0 {
            out.push(Obstruction {
                kind: "creases".into(),
                value: creases as f64,
                detail: format!(
                    "{creases} edges of the input bend by more than {CREASE_ANGLE_DEG}° (sharpest {sharpest:.0}°): on Φ the mesh cannot round them"
                ),
                remedy: "on_surface = false with a lower weight_prox (e.g. 0.1) lets the mesh leave Φ at the creases; or split Φ there".into(),
            });
        }
        let stopped_by_budget = s
            .rounds
            .last()
            .is_some_and(|r| r.stop_reason == StopReason::MaxIterations);
        if stopped_by_budget && s.iterations >= o.max_iterations {
            out.push(Obstruction {
                kind: "iterations".into(),
                value: s.iterations as f64,
                detail: format!("the budget of {} iterations ran out", o.max_iterations),
                remedy: "raise max_iterations (`--max-iterations`)".into(),
            });
        }
        if out.is_empty() {
            out.push(Obstruction {
                kind: "unknown".into(),
                value: q.delta_bp,
                detail: "no sliver, corner, topology or crease found".into(),
                remedy: "try energy = \"cp\", or remesh (`--remesh`)".into(),
            });
        }
        out
    }

    /// δ_bp at `x`, its round-off floor, and whether an edge or face collapsed.
    fn measure_round(&self, x: &[f64], seconds: &mut f64) -> RoundMeasure {
        let t = Instant::now();
        let stride = self.stride();
        let positions: Vec<DVec3> = (0..self.positions.len())
            .map(|i| vertex(x, stride, i))
            .collect();
        let radii = CpGeometry::vertex_radii(&positions, &self.triangles);
        let edges = self.topology.edges();
        let mean = edges
            .par_iter()
            .map(|e| (positions[e.v[0] as usize] - positions[e.v[1] as usize]).length())
            .sum::<f64>()
            / edges.len().max(1) as f64;
        let (delta_bp, floor, shortest) = edges
            .par_iter()
            .map(|e| {
                let [i, j] = e.v.map(|v| v as usize);
                let l = (positions[i] - positions[j]).length();
                (
                    nan_is_inf((1.0 - (radii[i] + radii[j]) / l).abs()),
                    nan_is_inf(delta_bp_roundoff(positions[i], positions[j], l)),
                    nan_is_inf(l),
                )
            })
            .reduce(
                || (0.0, 0.0, f64::INFINITY),
                |a, b| (a.0.max(b.0), a.1.max(b.1), a.2.min(b.2)),
            );
        let flat = self
            .triangles
            .par_iter()
            .any(|t| is_flat(t.map(|v| positions[v as usize])));
        *seconds += t.elapsed().as_secs_f64();
        RoundMeasure {
            delta_bp,
            floor,
            collapsed: flat || shortest.is_nan() || shortest < DEGENERATE_EDGE_RATIO * mean,
        }
    }
}

/// A reason left for a mesh not being exact, with its number and the option to try.
#[derive(Debug, Clone, Serialize)]
pub struct Obstruction {
    /// "slivers", "corners", "conformal class", "creases", "iterations" or "unknown" (not
    /// exact); "coverage", "boundary coverage", "boundary drift", "knife edges" (exact,
    /// not a success).
    pub kind: String,
    /// The number behind it: the smallest angle (degrees), the pinned corners, the genus
    /// or boundary loops, the crease edges, the iterations.
    pub value: f64,
    pub detail: String,
    /// The option or command that would lift it.
    pub remedy: String,
}

/// "1 conformal modulus", "3 conformal moduli".
fn moduli(k: usize) -> String {
    if k == 1 {
        "1 conformal modulus".into()
    } else {
        format!("{k} conformal moduli")
    }
}

/// Area-weighted face normals (the cross product of two edges).
fn face_normals(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<DVec3> {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| positions[v as usize]);
            (b - a).cross(c - a)
        })
        .collect()
}

/// Smallest interior angle of a triangle mesh (degrees) and its faces with an angle
/// below [`SLIVER_ANGLE_DEG`], in one pass.
fn angle_stats(positions: &[DVec3], triangles: &[[u32; 3]]) -> (f64, usize) {
    triangles
        .par_iter()
        .map(|t| {
            let smallest = (0..3)
                .map(|k| {
                    let [a, b, c] = [0, 1, 2].map(|d| positions[t[(k + d) % 3] as usize]);
                    (b - a).angle_between(c - a).to_degrees()
                })
                .fold(180.0, f64::min);
            (smallest, usize::from(smallest < SLIVER_ANGLE_DEG))
        })
        .reduce(|| (180.0, 0), |(a, m), (b, n)| (a.min(b), m + n))
}

/// Interior edges of the mesh whose faces meet at more than [`CREASE_ANGLE_DEG`] from
/// flat, and the largest such bend (degrees).
fn creases(positions: &[DVec3], topology: &Topology) -> (usize, f64) {
    let tris = topology.triangles();
    let normal = |f: u32| {
        let [a, b, c] = tris[f as usize].map(|v| positions[v as usize]);
        (b - a).cross(c - a).normalize_or_zero()
    };
    topology
        .edges()
        .par_iter()
        .filter_map(|e| {
            let (f, g) = (e.faces[0]?, e.faces[1]?);
            let bend = normal(f).angle_between(normal(g)).to_degrees();
            (bend > CREASE_ANGLE_DEG).then_some(bend)
        })
        .fold(|| (0, 0.0f64), |a, b| (a.0 + 1, a.1.max(b)))
        .reduce(|| (0, 0.0), |a, b| (a.0 + b.0, a.1.max(b.1)))
}

/// Smallest α > 0 with q0 + q1 α + q2 α² = 0 (q0 > 0), or ∞.
fn first_positive_root(q0: f64, q1: f64, q2: f64) -> f64 {
    if q0 <= 0.0 {
        return 0.0;
    }
    let scale = q0.abs().max(q1.abs()).max(q2.abs());
    if q2.abs() <= 1e-14 * scale {
        return if q1 < 0.0 { -q0 / q1 } else { f64::INFINITY };
    }
    let disc = q1 * q1 - 4.0 * q2 * q0;
    if disc < 0.0 {
        return f64::INFINITY;
    }
    // Numerically stable pair of roots.
    let sq = disc.sqrt();
    let t = -0.5 * (q1 + q1.signum() * sq);
    let (r1, r2) = (t / q2, if t != 0.0 { q0 / t } else { f64::INFINITY });
    [r1, r2]
        .into_iter()
        .filter(|r| *r > 0.0)
        .fold(f64::INFINITY, f64::min)
}

fn add_times(total: &mut PhaseTimes, t: &PhaseTimes) {
    total.evaluate += t.evaluate;
    total.assemble += t.assemble;
    total.symbolic += t.symbolic;
    total.numeric += t.numeric;
    total.solve += t.solve;
    total.total += t.total;
}

pub(crate) fn bbox_diameter(p: &[DVec3]) -> f64 {
    let (lo, hi) = p.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), &q| (lo.min(q), hi.max(q)),
    );
    (hi - lo).length()
}
