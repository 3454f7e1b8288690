//! The CP-mesh solver: rounds of damped Gauss-Newton on F = λ1 f_cp|bp + λ2 f_prox +
//! λ3 f_prox∂, with a fading fairness term for far-off starts and a continuation on λ3
//! when the boundary is the obstruction.

use crate::CpError;
use crate::chart::{Chart, Freedom, OnChart};
use crate::geometry::{CpGeometry, CpQuality, delta_bp_roundoff, quality};
use crate::options::{CornerMode, CpOptions, Energy};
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

/// What one round of the schedule did.
#[derive(Debug, Clone, Serialize)]
pub struct RoundSummary {
    pub label: String,
    pub weight_boundary: f64,
    pub fairness_weight: f64,
    pub iterations: usize,
    pub stop_reason: StopReason,
    pub delta_bp: f64,
    /// The round-off floor of δ_bp at the round's end point ([`crate::delta_bp_roundoff`]).
    pub delta_bp_floor: f64,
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
    /// δ_bp ≤ cp_tolerance at the end.
    pub converged: bool,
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
    pub pinned_corners: usize,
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
    /// Face normals of the input mesh: a face never turns by 90° or more from its
    /// input orientation, over all steps together (a per-step test lets faces roll over
    /// gradually).
    input_normals: Arc<Vec<DVec3>>,
    layout: Layout,
    max_move_sq: Vec<f64>,
    /// Whether the half-way flip bound is in force (see `flip_fraction`): from the
    /// start in full coordinates, on Φ after the round's first inadmissible step.
    cautious: std::sync::atomic::AtomicBool,
}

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
        let flip = self
            .triangles
            .par_iter()
            .zip(self.input_normals.par_iter())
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

    fn admissible(&self, x_old: &[f64], x_new: &[f64]) -> bool {
        let (p0, p1) = (self.positions(x_old), self.positions(x_new));
        // The engine already shortened the step to the trust region; allow rounding.
        let moves_ok = self
            .max_move_sq
            .par_iter()
            .enumerate()
            .all(|(i, &m)| (p1[i] - p0[i]).length_squared() <= m * (1.0 + 1e-9));
        let ok = moves_ok
            && self
                .triangles
                .par_iter()
                .zip(self.input_normals.par_iter())
                .all(|(t, n0)| {
                    let [a, b, c] = t.map(|v| p1[v as usize]);
                    (b - a).cross(c - a).dot(*n0) > 0.0
                });
        if !ok {
            self.cautious
                .store(true, std::sync::atomic::Ordering::Relaxed);
        }
        ok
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

impl Solver<'_> {
    fn stride(&self) -> usize {
        match self.options.energy {
            Energy::Cp => 3,
            Energy::Bp => 4,
        }
    }

    pub fn run(&self) -> Result<CpResult, CpError> {
        let start = Instant::now();
        let o = self.options;
        let n = self.positions.len();
        let stride = self.stride();
        let topo = self.topology;
        let boundary_vertices: Vec<u32> = (0..n as u32)
            .filter(|&v| topo.is_boundary_vertex(v as usize))
            .collect();
        let has_boundary = !boundary_vertices.is_empty()
            && self.surface.project_boundary(self.positions[0]).is_some();

        // Variables and the fixed mask.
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
        drop(initial_radii);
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
        let mut notes = Vec::new();
        let mut pinned_corners = 0;
        if has_boundary && o.corners == CornerMode::Pinned {
            let corners = self
                .surface
                .boundary_corners(o.corner_angle_deg.to_radians());
            let mut used = std::collections::BTreeSet::new();
            for c in corners {
                let Some(&v) = boundary_vertices.iter().min_by(|&&a, &&b| {
                    (self.positions[a as usize] - c)
                        .length_squared()
                        .total_cmp(&(self.positions[b as usize] - c).length_squared())
                }) else {
                    continue;
                };
                if !used.insert(v) {
                    notes.push(format!("two corners of the boundary share mesh vertex {v}; the mesh is too coarse to resolve them"));
                    continue;
                }
                x[stride * v as usize..stride * v as usize + 3].copy_from_slice(&c.to_array());
                fixed[stride * v as usize..stride * v as usize + 3].fill(true);
                pinned_corners += 1;
            }
        }

        let genus = topo.genus();
        let loops = topo.boundary_loops().len();
        let chi = topo.euler_characteristic();
        let disk_or_sphere =
            topo.components().len() == 1 && ((loops == 1 && chi == 1) || (loops == 0 && chi == 2));
        if !disk_or_sphere {
            notes.push(format!(
                "the mesh is not a topological disk or sphere (χ = {chi}, genus {}, {loops} boundary loops): an exact CP mesh may not exist for this connectivity (paper §2.2); consider lowering weight_boundary for cylinders",
                genus.map_or("?".into(), |g| g.to_string())
            ));
        }

        // Families that do not change between rounds.
        let interior: Vec<[u32; 4]> = topo
            .edges()
            .iter()
            .filter_map(|e| Some([e.v[0], e.v[1], e.opposite[0]?, e.opposite[1]?]))
            .collect();
        let all_edges: Vec<[u32; 2]> = topo.edges().iter().map(|e| e.v).collect();

        let mut summary = CpSummary {
            energy: o.energy,
            n_variables: fixed.iter().filter(|f| !**f).count(),
            n_vertices: n,
            n_faces: self.triangles.len(),
            iterations: 0,
            converged: false,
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
            euler_characteristic: chi,
            genus,
            boundary_loops: loops,
            pinned_corners,
            notes,
        };
        summary.initial_delta_bp = self.delta_bp(&x, &mut summary.measure_seconds).0;

        let input_normals: Arc<Vec<DVec3>> = Arc::new(
            self.triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|v| self.positions[v as usize]);
                    (b - a).cross(c - a)
                })
                .collect(),
        );
        let mut remaining = o.max_iterations;
        let run_round = |label: String,
                         x: &mut Vec<f64>,
                         wb: f64,
                         fairness: f64,
                         max_iter: usize,
                         summary: &mut CpSummary,
                         on_surface: bool|
         -> Result<(), CpError> {
            let positions: Vec<DVec3> = (0..n).map(|i| vertex(x, stride, i)).collect();
            let mut shortest = vec![f64::INFINITY; n];
            for &[a, b] in &all_edges {
                let l = (positions[a as usize] - positions[b as usize]).length();
                shortest[a as usize] = shortest[a as usize].min(l);
                shortest[b as usize] = shortest[b as usize].min(l);
            }
            let max_move_sq: Vec<f64> = shortest
                .iter()
                .map(|l| (o.max_step_fraction * l).powi(2))
                .collect();
            let diameter = bbox_diameter(&positions);
            let solver_options = SolverOptions {
                max_iterations: max_iter,
                // Residuals are lengths: machine precision of coordinates of size ~diameter
                // is ~1e-16·diameter, and a sum of four lengths carries a few ulps of it.
                residual_tolerance: 1e-15 * diameter,
                step_tolerance: 1e-15,
                ordering: o.ordering,
                ..SolverOptions::default()
            };
            let record = |s: SolveSummary, x: &[f64], summary: &mut CpSummary| {
                let (delta_bp, delta_bp_floor) = self.delta_bp(x, &mut summary.measure_seconds);
                summary.rounds.push(RoundSummary {
                    delta_bp_floor,
                    label: label.clone(),
                    weight_boundary: wb,
                    fairness_weight: fairness,
                    iterations: s.iterations,
                    stop_reason: s.stop_reason,
                    delta_bp,
                });
                summary.iterations += s.iterations;
                add_times(&mut summary.times, &s.times);
                summary.factorizations += s.factorizations;
                summary.factor_nnz = summary.factor_nnz.max(s.factor_nnz);
                summary.factor_flops = summary.factor_flops.max(s.factor_flops);
                summary.pcg_iterations += s.pcg_iterations;
                summary.history.extend(s.history);
                summary.family_costs = s.family_costs;
            };
            if on_surface {
                // Vertices on Φ (boundary on ∂Φ), moving in the tangent planes.
                let rs = stride - 1;
                let freedom: Vec<Freedom> = (0..n)
                    .map(|i| {
                        if fixed[stride * i] {
                            Freedom::Fixed
                        } else if has_boundary && topo.is_boundary_vertex(i) {
                            Freedom::Boundary
                        } else {
                            Freedom::Surface
                        }
                    })
                    .collect();
                let chart = Arc::new(Chart::new(
                    &positions,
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
                        fixed_r[rs * i + 2] = fixed[4 * i + 3];
                    }
                }
                let mut families: Vec<(Box<dyn ResidualFamily>, f64)> = Vec::new();
                match o.energy {
                    Energy::Cp => families.push((
                        Box::new(OnChart::new(
                            CpEdgeTerm {
                                quads: interior.clone(),
                            },
                            3,
                            chart.clone(),
                        )),
                        o.weight_cp,
                    )),
                    Energy::Bp => families.push((
                        Box::new(OnChart::new(
                            BpEdgeTerm {
                                edges: all_edges.clone(),
                            },
                            4,
                            chart.clone(),
                        )),
                        o.weight_cp,
                    )),
                }
                let guard = StepGuard::new(
                    self.triangles.clone(),
                    input_normals.clone(),
                    Layout::Chart(chart.clone()),
                    max_move_sq,
                );
                let mut problem = Problem {
                    n_variables: xr.len(),
                    families,
                    fixed: fixed_r,
                    step_check: Some(Box::new(guard)),
                };
                let s: SolveSummary = match self.progress {
                    Some(p) => {
                        cpmesh_lsq::solve_with_progress(&mut problem, &mut xr, &solver_options, p)?
                    }
                    None => cpmesh_lsq::solve(&mut problem, &mut xr, &solver_options)?,
                };
                let end = chart.positions(&chart.snapshot(), &xr);
                for i in 0..n {
                    x[stride * i..stride * i + 3].copy_from_slice(&end[i].to_array());
                    if stride == 4 {
                        x[4 * i + 3] = xr[rs * i + 2];
                    }
                }
                record(s, x, summary);
                return Ok(());
            }
            let mut families: Vec<(Box<dyn ResidualFamily>, f64)> = Vec::new();
            match o.energy {
                Energy::Cp => families.push((
                    Box::new(CpEdgeTerm {
                        quads: interior.clone(),
                    }),
                    o.weight_cp,
                )),
                Energy::Bp => families.push((
                    Box::new(BpEdgeTerm {
                        edges: all_edges.clone(),
                    }),
                    o.weight_cp,
                )),
            }
            families.push((
                Box::new(ProximityTerm::new(
                    (0..n as u32).collect(),
                    stride,
                    self.surface.clone(),
                )),
                o.weight_prox,
            ));
            if has_boundary && wb > 0.0 {
                families.push((
                    Box::new(BoundaryTerm::new(
                        boundary_vertices.clone(),
                        stride,
                        self.surface.clone(),
                    )),
                    wb,
                ));
            }
            if fairness > 0.0 {
                families.push((
                    Box::new(DisplacementSmoothness {
                        edges: all_edges.clone(),
                        stride,
                        anchors: positions.clone(),
                    }),
                    fairness,
                ));
            }
            let guard = StepGuard::new(
                self.triangles.clone(),
                input_normals.clone(),
                Layout::Stride(stride),
                max_move_sq,
            );
            let mut problem = Problem {
                n_variables: x.len(),
                families,
                fixed: fixed.clone(),
                step_check: Some(Box::new(guard)),
            };
            let s: SolveSummary = match self.progress {
                Some(p) => cpmesh_lsq::solve_with_progress(&mut problem, x, &solver_options, p)?,
                None => cpmesh_lsq::solve(&mut problem, x, &solver_options)?,
            };
            record(s, x, summary);
            Ok(())
        };

        // 1. The functional as given, with the step guard as trust region.
        let x_start = x.clone();
        let stalled = |summary: &CpSummary| {
            summary
                .rounds
                .last()
                .is_some_and(|r| r.delta_bp > o.cp_tolerance.max(r.delta_bp_floor))
        };
        // A third of the budget: a stalled direct solve must leave room for the continuations.
        let main_budget = remaining.min((o.max_iterations / 3).max(10));
        run_round(
            "main".into(),
            &mut x,
            o.weight_boundary,
            0.0,
            main_budget,
            &mut summary,
            o.on_surface,
        )?;
        remaining = remaining.saturating_sub(summary.rounds.last().map_or(0, |r| r.iterations));
        // 2. The boundary as the obstruction (a disk with corners has a conformal modulus):
        //    relax λ3 step by step down to 0, each round starting where the last ended,
        //    so the boundary stays as close to ∂Φ as an exact CP mesh allows.
        let mut relaxed_to = o.weight_boundary;
        if o.relax_boundary && has_boundary && o.weight_boundary > 0.0 {
            // The stalled direct round may have drifted far (the Python reference saw
            // boundaries drag the interior off Φ), so the relaxation starts from the input.
            if stalled(&summary) {
                x = x_start.clone();
            }
            for factor in [1e-2, 1e-4, 0.0] {
                if !stalled(&summary) || remaining == 0 {
                    break;
                }
                relaxed_to = o.weight_boundary * factor;
                let budget = remaining.min((o.max_iterations / 6).max(8));
                run_round(
                    format!("boundary weight {relaxed_to:e}"),
                    &mut x,
                    relaxed_to,
                    0.0,
                    budget,
                    &mut summary,
                    false,
                )?;
                remaining =
                    remaining.saturating_sub(summary.rounds.last().map_or(0, |r| r.iterations));
            }
        }
        // 3. Still stalled: a far-off start. Restart from the input with a fading fairness
        //    term (the displacement field kept smooth, weight ×0.1 per round), then the
        //    functional with the boundary weight reached so far; keep the better end point.
        if stalled(&summary) && o.fairness_weight > 0.0 && remaining > 0 {
            let best_so_far = summary.rounds.last().map_or(f64::INFINITY, |r| r.delta_bp);
            let mut y = x_start.clone();
            let mut w = o.fairness_weight;
            for k in 0..6 {
                let it = remaining.min(6);
                if it == 0 {
                    break;
                }
                run_round(
                    format!("fairness {k}"),
                    &mut y,
                    relaxed_to,
                    w,
                    it,
                    &mut summary,
                    false,
                )?;
                remaining =
                    remaining.saturating_sub(summary.rounds.last().map_or(0, |r| r.iterations));
                w *= 0.1;
                if summary.rounds.last().is_some_and(|r| r.delta_bp < 1e-3) {
                    break;
                }
            }
            if remaining > 0 {
                run_round(
                    "main after fairness".into(),
                    &mut y,
                    relaxed_to,
                    0.0,
                    remaining,
                    &mut summary,
                    false,
                )?;
                remaining =
                    remaining.saturating_sub(summary.rounds.last().map_or(0, |r| r.iterations));
            }
            if summary.rounds.last().map_or(f64::INFINITY, |r| r.delta_bp) <= best_so_far {
                x = y;
            } else {
                summary.notes.push("the fairness continuation did not improve on the direct solve; kept the direct result".into());
            }
        }
        let _ = remaining;

        let positions: Vec<DVec3> = (0..n).map(|i| vertex(&x, stride, i)).collect();
        let t = Instant::now();
        let geometry = CpGeometry::new(&positions, &self.triangles);
        // δ_prox and δ_prox∂ as the paper defines them (Fig. 7): distances to the tangent
        // plane τ at π(v) and to the boundary tangent line T at π̃(v).
        let surface_d: Vec<f64> = positions
            .par_iter()
            .map(|&p| {
                let pr = self.surface.project(p);
                pr.normal.dot(p - pr.point).abs()
            })
            .collect();
        let boundary_d: Vec<f64> = boundary_vertices
            .par_iter()
            .map(|&v| {
                let p = positions[v as usize];
                self.surface
                    .project_boundary(p)
                    .map_or(0.0, |b| distance_to_line(p, b.point, b.tangent))
            })
            .collect();
        summary.quality = quality(
            &positions,
            &self.triangles,
            topo,
            &geometry,
            &surface_d,
            &boundary_d,
        );
        summary.measure_seconds += t.elapsed().as_secs_f64();
        let q = summary.quality.clone();
        summary.converged = q.delta_bp <= o.cp_tolerance.max(q.delta_bp_floor);
        if summary.converged && q.delta_bp > o.cp_tolerance {
            summary.notes.push(format!(
                "δ_bp = {:.3e} is above cp_tolerance = {:e} but within the double-precision floor {:.3e} of this mesh (short edges far from the origin: 4ε·|p|/l); counted as exact",
                q.delta_bp, o.cp_tolerance, q.delta_bp_floor
            ));
        }
        let diameter = bbox_diameter(&positions);
        if summary.converged && relaxed_to < o.weight_boundary {
            summary.notes.push(format!(
                "exact CP mesh reached with the boundary term relaxed to λ3 = {relaxed_to:e}: the boundary was the obstruction; it stays within δ_prox∂ = {:.3e} ({:.2} % of the diagonal) of ∂Φ",
                summary.quality.delta_prox_boundary,
                100.0 * summary.quality.delta_prox_boundary / diameter
            ));
        }
        if !summary.converged {
            let q = &summary.quality;
            let mut why = Vec::new();
            if q.min_angle_deg < 15.0 {
                why.push(format!("slivers (smallest angle {:.1}°)", q.min_angle_deg));
            }
            if !disk_or_sphere {
                why.push("the topology".into());
            }
            if why.is_empty() {
                why.push("the reference surface (creases) or the iteration budget".into());
            }
            summary.notes.push(format!(
                "no exact CP mesh reached: δ_bp = {:.3e} is left in the CP term (λ3 relaxed to {relaxed_to:e}); likely cause: {}",
                q.delta_bp,
                why.join(", ")
            ));
        }
        let radii = match o.energy {
            Energy::Bp => (0..n).map(|i| x[4 * i + 3]).collect(),
            Energy::Cp => geometry.vertex_radii.clone(),
        };
        summary.seconds = start.elapsed().as_secs_f64();
        Ok(CpResult {
            positions,
            radii,
            geometry,
            summary,
        })
    }

    /// δ_bp at `x` and its round-off floor.
    fn delta_bp(&self, x: &[f64], seconds: &mut f64) -> (f64, f64) {
        let t = Instant::now();
        let stride = self.stride();
        let positions: Vec<DVec3> = (0..self.positions.len())
            .map(|i| vertex(x, stride, i))
            .collect();
        let radii = CpGeometry::vertex_radii(&positions, &self.triangles);
        let d = self
            .topology
            .edges()
            .par_iter()
            .map(|e| {
                let [i, j] = e.v.map(|v| v as usize);
                let l = (positions[i] - positions[j]).length();
                (
                    (1.0 - (radii[i] + radii[j]) / l).abs(),
                    delta_bp_roundoff(positions[i], positions[j], l),
                )
            })
            .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
        *seconds += t.elapsed().as_secs_f64();
        d
    }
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
