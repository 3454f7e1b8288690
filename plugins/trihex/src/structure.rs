//! The tri-hex mesh: layout, the continuation solve, the measures and the beams.

use std::time::Instant;

use cpmesh_cp::CpMesh;
use cpmesh_fab::{PartSet, panel_id, polygon_nonplanarity, polygon_part};
use cpmesh_lsq::{Continuation, PhaseTimes, ResidualFamily, RoundCost, SolverOptions, Targets};
use cpmesh_pipeline::StageOptions;
use cpmesh_plugin_beams::torsion_angle_deg;
use glam::DVec3;
use serde::Serialize;

use crate::residuals::{Incidence, PlaneDistance, PolygonFrame, Sphere, SphereDistance};

/// Most vertices a polygon may have (the largest `max_valence`).
pub const MAX_POLYGON: usize = 32;

/// Why a tri-hex mesh could not be made.
#[derive(Debug, thiserror::Error)]
pub enum TriHexError {
    #[error("{0}")]
    Connectivity(#[from] cpmesh_cp::ConnectivityError),
    #[error("solver input: {0}")]
    Lsq(#[from] cpmesh_lsq::LsqError),
    #[error("option {name}: {message}")]
    Option { name: &'static str, message: String },
    #[error("{0}")]
    Inexact(String),
    #[error(
        "vertex {vertex} has valence {valence}; the tri-hex mesh handles valences up to {max} (option max_valence)"
    )]
    Valence {
        vertex: u32,
        valence: usize,
        max: usize,
    },
    #[error(
        "polygons not planar after {rounds} continuation rounds: max non-planarity {reached:.3e} > target {target:.1e} (largest shift {shift:.3} L)"
    )]
    NotPlanar {
        rounds: usize,
        reached: f64,
        target: f64,
        shift: f64,
    },
    #[error("panel {id} is degenerate or folded after optimization")]
    DegeneratePanel { id: String },
}

/// Options of [`trihex`]; they are the `panels.trihex` stage options (the
/// `StageOptions` derive makes the option list from this struct; a test checks that
/// the declared defaults are `Default`'s).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
pub struct TriHexOptions {
    /// First-round weight of the deviation from the contact points (planarity has weight 1), > 0
    ///
    /// Term (iii); weights multiply squared residuals.
    #[option(default = 0.1)]
    pub closeness_weight: f64,
    /// First-round weight of the irregularity (sphere about the centroid), > 0
    ///
    /// Term (ii).
    #[option(default = 0.01)]
    pub regularity_weight: f64,
    /// Factor of both weights per continuation round, in (0, 1)
    #[option(default = 0.01, min = 0.0, max = 1.0)]
    pub fade: f64,
    /// End the continuation at the first round whose polygons all reach this non-planarity, > 0
    #[option(default = 1e-11)]
    pub planarity_target: f64,
    /// Continuation rounds before failing
    #[option(default = 8, min = 1)]
    pub max_rounds: usize,
    /// Largest CP vertex valence accepted (polygon size)
    #[option(default = 12, min = 3, max = 32)]
    pub max_valence: usize,
    /// delta_bp the CP mesh must reach (or its round-off floor), > 0
    #[option(default = 1e-10)]
    pub cp_tolerance: f64,
    /// Accept a CP mesh that misses cp_tolerance (contact points then averaged)
    #[option(default = false)]
    pub allow_inexact: bool,
    /// Part id prefix of the vertex polygons
    ///
    /// `H` gives H001, ...; V and T name vertex nodes and node types.
    #[option(default = "H")]
    pub polygon_prefix: String,
    /// Part id prefix of the face triangles
    #[option(default = "D")]
    pub triangle_prefix: String,
}

impl Default for TriHexOptions {
    fn default() -> Self {
        Self {
            closeness_weight: 1e-1,
            regularity_weight: 1e-2,
            fade: 0.01,
            planarity_target: 1e-11,
            max_rounds: 8,
            max_valence: 12,
            cp_tolerance: 1e-10,
            allow_inexact: false,
            polygon_prefix: "H".into(),
            triangle_prefix: "D".into(),
        }
    }
}

impl TriHexOptions {
    /// Every bad option value, as an error naming the option.
    pub fn check(&self) -> Result<(), TriHexError> {
        let bad = |name: &'static str, message: String| Err(TriHexError::Option { name, message });
        for (name, v) in [
            ("closeness_weight", self.closeness_weight),
            ("regularity_weight", self.regularity_weight),
            ("planarity_target", self.planarity_target),
            ("cp_tolerance", self.cp_tolerance),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, format!("must be a finite number > 0, got {v}"));
            }
        }
        if !(self.fade > 0.0 && self.fade < 1.0) {
            return bad("fade", format!("must lie in (0, 1), got {}", self.fade));
        }
        if self.max_rounds == 0 {
            return bad("max_rounds", "must be at least 1".into());
        }
        if !(3..=MAX_POLYGON).contains(&self.max_valence) {
            return bad(
                "max_valence",
                format!("must lie in 3..={MAX_POLYGON}, got {}", self.max_valence),
            );
        }
        if self.polygon_prefix == self.triangle_prefix {
            return bad(
                "triangle_prefix",
                "must differ from polygon_prefix (part ids must be unique)".into(),
            );
        }
        Ok(())
    }
}

/// A vertex polygon: the contact points of the edges at a CP vertex, in ring order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VertexPolygon {
    pub vertex: u32,
    /// Tri-hex vertex ids (= CP edge ids), counter-clockwise.
    pub corners: Vec<u32>,
    pub boundary: bool,
    pub nonplanarity: f64,
    /// Interior polygons: max |distance to the centroid − mean distance| / L.
    pub irregularity: f64,
}

/// A beam along a tri-hex edge (a side of a face triangle).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TriHexBeam {
    /// Tri-hex vertex ids at its ends.
    pub ends: [u32; 2],
    /// The CP face whose triangle it bounds.
    pub face: u32,
    pub length: f64,
    pub torsion_deg: f64,
}

/// One continuation round: a row of the trade-off table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Round {
    pub closeness_weight: f64,
    pub regularity_weight: f64,
    /// Max non-planarity over the hexagons (valence-6 polygons).
    pub max_hexagon_nonplanarity: f64,
    /// Max non-planarity over all polygons with four or more vertices.
    pub max_nonplanarity: f64,
    /// Largest / mean vertex shift from its contact point, relative to L.
    pub max_shift: f64,
    pub mean_shift: f64,
    /// Max irregularity over the interior polygons (relative to L).
    pub max_irregularity: f64,
    /// The round's solve: iterations, factorizations, time by phase.
    pub cost: RoundCost,
    /// The round's wall time (its solve and its measures).
    pub seconds: f64,
}

/// Solver options of every round: the vertices (the first `points` unknowns) are
/// eliminated first ([`cpmesh_lsq::Ordering::EliminateFirst`]), and a round ends at its
/// first accepted step (a relative cost decrease of any size stops it; rejected steps
/// are retried as usual, up to [`SolverOptions::fading_round`]'s 25). Why one step:
/// the weights fall a hundredfold per round, each round starts near its minimizer, and
/// the continuation itself checks the planarity after every round; a second step
/// (what the 1 % rule of `fading_round` takes to find out that the first one was
/// enough) costs a factorization and changes little. Measured on the benchmark bump
/// (panels_bench, load ≈ 4): 30k faces 13 → 7 factorizations, 2.22 → 0.89 s, final
/// non-planarity 8.7e-13 → 9.0e-13, largest shift 1.71 → 1.62 % of L; 100k faces
/// 14 → 7 factorizations, 6.96 → 4.20 s, 1.5e-12 → 1.7e-12, 1.15 → 1.09 % L.
pub fn round_solver(points: usize) -> SolverOptions {
    SolverOptions {
        ordering: cpmesh_lsq::Ordering::EliminateFirst { variables: points },
        cost_tolerance: f64::INFINITY,
        ..SolverOptions::fading_round()
    }
}

/// Seconds per phase of [`trihex`].
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TriHexTimes {
    pub layout: f64,
    /// Sums over the rounds of the engine's phases.
    pub solver: PhaseTimes,
    /// Per-round measures (the trade-off rows).
    pub round_measures: f64,
    pub optimize_total: f64,
    pub beams: f64,
}

/// A tri-hex mesh made planar, with its beam layout.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TriHex {
    /// One vertex per CP edge (optimized).
    pub points: Vec<DVec3>,
    /// The contact points they started from.
    pub contacts: Vec<DVec3>,
    pub polygons: Vec<VertexPolygon>,
    /// Per CP face: the triangle of its three contact points (planar by construction).
    pub triangles: Vec<[u32; 3]>,
    /// Per vertex: node axis (unit), see [`TriHex::beams`].
    pub axes: Vec<DVec3>,
    pub beams: Vec<TriHexBeam>,
    /// Mean tri-hex edge length L (model units) before optimization.
    pub scale: f64,
    /// Boundary CP vertices of valence 2 (two contact points: no polygon).
    pub skipped_vertices: usize,
    pub rounds: Vec<Round>,
    pub times: TriHexTimes,
}

impl TriHex {
    fn max_over(&self, f: impl Fn(&VertexPolygon) -> Option<f64>) -> f64 {
        self.polygons.iter().filter_map(f).fold(0.0, f64::max)
    }
    pub fn max_hexagon_nonplanarity(&self) -> f64 {
        self.max_over(|p| (p.corners.len() == 6).then_some(p.nonplanarity))
    }
    pub fn max_nonplanarity(&self) -> f64 {
        self.max_over(|p| Some(p.nonplanarity))
    }
    pub fn max_irregularity(&self) -> f64 {
        self.max_over(|p| Some(p.irregularity))
    }
    /// Per vertex: |x − t| / L.
    pub fn shifts(&self) -> Vec<f64> {
        self.points
            .iter()
            .zip(&self.contacts)
            .map(|(p, t)| (*p - *t).length() / self.scale)
            .collect()
    }
    pub fn max_shift(&self) -> f64 {
        self.shifts().into_iter().fold(0.0, f64::max)
    }
    pub fn max_torsion_deg(&self) -> f64 {
        self.beams.iter().map(|b| b.torsion_deg).fold(0.0, f64::max)
    }
    pub fn mean_torsion_deg(&self) -> f64 {
        self.beams.iter().map(|b| b.torsion_deg).sum::<f64>() / self.beams.len().max(1) as f64
    }
    pub fn polygon_id(&self, prefix: &str, i: usize) -> String {
        panel_id(prefix, i, self.polygons.len())
    }
    pub fn triangle_id(&self, prefix: &str, f: usize) -> String {
        panel_id(prefix, f, self.triangles.len())
    }
    fn corners(&self, ids: &[u32]) -> Vec<DVec3> {
        ids.iter().map(|&e| self.points[e as usize]).collect()
    }
}

fn points_of(x: &[f64]) -> Vec<DVec3> {
    x.chunks_exact(3)
        .map(|c| DVec3::new(c[0], c[1], c[2]))
        .collect()
}

/// Max |distance to the centroid − mean distance| / L of a polygon.
fn irregularity(poly: &[DVec3], scale: f64) -> f64 {
    let c = poly.iter().copied().sum::<DVec3>() / poly.len() as f64;
    let d: Vec<f64> = poly.iter().map(|p| (*p - c).length()).collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    d.iter().map(|v| (v - mean).abs()).fold(0.0, f64::max) / scale
}

/// Unit normal of a triangle of points.
fn normal(p: &[DVec3], t: [u32; 3]) -> DVec3 {
    let [a, b, c] = t.map(|e| p[e as usize]);
    (b - a).cross(c - a).normalize_or_zero()
}

/// Build the tri-hex mesh of a CP mesh and optimize it (see the crate doc).
pub fn trihex(mesh: &CpMesh, opts: &TriHexOptions) -> Result<TriHex, TriHexError> {
    opts.check()?;
    if !opts.allow_inexact {
        mesh.quality
            .require_exact(opts.cp_tolerance)
            .map_err(TriHexError::Inexact)?;
    }
    let t_layout = Instant::now();
    let derived = mesh.derived()?;
    let topo = &derived.topology;
    let n_edges = topo.n_edges();
    // Contact point per edge: the mean of its faces' (equal on a CP mesh).
    let contacts = derived.edge_contacts.clone();
    // face_edges[i] is opposite corner i; contact_points[k] lies on edge (k, k+1).
    let triangles: Vec<[u32; 3]> = (0..mesh.triangles.len())
        .map(|f| {
            let fe = topo.face_edges(f);
            [fe[2], fe[0], fe[1]]
        })
        .collect();

    let mut polygons = Vec::new();
    let mut skipped_vertices = 0;
    for v in 0..topo.n_vertices() {
        let ring = topo.ring(v);
        if ring.len() > opts.max_valence {
            return Err(TriHexError::Valence {
                vertex: v as u32,
                valence: ring.len(),
                max: opts.max_valence,
            });
        }
        if ring.len() < 3 {
            if !ring.is_empty() {
                skipped_vertices += 1;
            }
            continue;
        }
        let corners = ring
            .iter()
            .map(|&w| {
                topo.find_edge(v as u32, w)
                    .expect("ring neighbours share an edge")
            })
            .collect();
        polygons.push(VertexPolygon {
            vertex: v as u32,
            corners,
            boundary: topo.is_boundary_vertex(v),
            nonplanarity: 0.0,
            irregularity: 0.0,
        });
    }
    let scale = {
        let (mut s, mut n) = (0.0, 0usize);
        for t in &triangles {
            for k in 0..3 {
                s += (contacts[t[(k + 1) % 3] as usize] - contacts[t[k] as usize]).length();
                n += 1;
            }
        }
        s / n.max(1) as f64
    };

    // (i): a plane per polygon with 4+ corners; (ii): a sphere per interior one (made
    // per round). One residual per (vertex, polygon) pair of each (see `residuals`).
    let mut frames = Vec::new();
    let mut plane_incidences = Vec::new();
    let mut sphere_corners: Vec<Vec<u32>> = Vec::new();
    for p in &polygons {
        if p.corners.len() < 4 {
            continue;
        }
        let start: Vec<DVec3> = p.corners.iter().map(|&e| contacts[e as usize]).collect();
        let frame = PolygonFrame::of(&start);
        let plane = frames.len() as u32;
        plane_incidences.extend(p.corners.iter().map(|&vertex| Incidence {
            vertex,
            polygon: plane,
        }));
        if !p.boundary {
            sphere_corners.push(p.corners.clone());
        }
        frames.push(frame);
    }
    let n_points = 3 * n_edges;
    let sphere_incidences: Vec<Incidence> = sphere_corners
        .iter()
        .enumerate()
        .flat_map(|(s, corners)| {
            corners.iter().map(move |&vertex| Incidence {
                vertex,
                polygon: s as u32,
            })
        })
        .collect();
    let mut times = TriHexTimes {
        layout: t_layout.elapsed().as_secs_f64(),
        ..Default::default()
    };

    // --- continuation ---
    let t_opt = Instant::now();
    let mut x: Vec<f64> = contacts.iter().flat_map(|p| p.to_array()).collect();
    let targets = x.clone();
    // Planes start as the polygons' frames (a = b = δ = 0).
    x.resize(n_points + 3 * frames.len(), 0.0);
    let mut rounds: Vec<Round> = Vec::new();
    let mut continuation = Continuation::new(round_solver(n_points));
    let (mut wc, mut wr) = (opts.closeness_weight, opts.regularity_weight);
    loop {
        let t_round = Instant::now();
        // (ii)'s spheres about the centroids at the round's start (see SphereDistance).
        let spheres: Vec<Sphere> = sphere_corners
            .iter()
            .map(|corners| {
                let start: Vec<DVec3> = corners
                    .iter()
                    .map(|&e| DVec3::from_slice(&x[3 * e as usize..3 * e as usize + 3]))
                    .collect();
                Sphere::about_centroid(&start)
            })
            .collect();
        let families: Vec<(Box<dyn ResidualFamily + '_>, f64)> = vec![
            (
                Box::new(PlaneDistance {
                    frames: &frames,
                    incidences: &plane_incidences,
                    first: n_points,
                    scale,
                }),
                1.0,
            ),
            (
                Box::new(Targets {
                    name: "closeness",
                    first: 0,
                    dim: 3,
                    targets: &targets,
                    scale,
                }),
                wc,
            ),
            (
                Box::new(SphereDistance {
                    spheres: &spheres,
                    incidences: &sphere_incidences,
                    scale,
                }),
                wr,
            ),
        ];
        let summary = continuation.round(x.len(), families, &mut x)?;

        let t_measure = Instant::now();
        let pts = points_of(&x[..n_points]);
        let (mut hex, mut all, mut irr) = (0.0f64, 0.0f64, 0.0f64);
        for p in &polygons {
            if p.corners.len() < 4 {
                continue;
            }
            let poly: Vec<DVec3> = p.corners.iter().map(|&e| pts[e as usize]).collect();
            let np = polygon_nonplanarity(&poly);
            all = all.max(np);
            if p.corners.len() == 6 {
                hex = hex.max(np);
            }
            if !p.boundary {
                irr = irr.max(irregularity(&poly, scale));
            }
        }
        let shifts: Vec<f64> = pts
            .iter()
            .zip(&contacts)
            .map(|(p, t)| (*p - *t).length() / scale)
            .collect();
        let max_shift = shifts.iter().copied().fold(0.0, f64::max);
        times.round_measures += t_measure.elapsed().as_secs_f64();
        rounds.push(Round {
            closeness_weight: wc,
            regularity_weight: wr,
            max_hexagon_nonplanarity: hex,
            max_nonplanarity: all,
            max_shift,
            mean_shift: shifts.iter().sum::<f64>() / shifts.len().max(1) as f64,
            max_irregularity: irr,
            cost: RoundCost::of(&summary),
            seconds: t_round.elapsed().as_secs_f64(),
        });
        if all <= opts.planarity_target {
            break;
        }
        if rounds.len() >= opts.max_rounds {
            return Err(TriHexError::NotPlanar {
                rounds: rounds.len(),
                reached: all,
                target: opts.planarity_target,
                shift: max_shift,
            });
        }
        wc *= opts.fade;
        wr *= opts.fade;
    }
    times.solver = continuation.times;
    times.optimize_total = t_opt.elapsed().as_secs_f64();

    // --- final measures and the beams ---
    let t_beams = Instant::now();
    let points = points_of(&x[..n_points]);
    for p in &mut polygons {
        let poly: Vec<DVec3> = p.corners.iter().map(|&e| points[e as usize]).collect();
        p.nonplanarity = polygon_nonplanarity(&poly);
        if !p.boundary && p.corners.len() >= 4 {
            p.irregularity = irregularity(&poly, scale);
        }
    }
    // Node axis at a vertex: the bisector of the unit normals of the (exactly planar)
    // triangles meeting there, the symmetry axis of the joint between them; at the
    // original contact points it lies in the plane through t_e orthogonal to the CP
    // edge, which holds both incircle axes.
    let mut axis_sum = vec![DVec3::ZERO; n_edges];
    let normals: Vec<DVec3> = triangles.iter().map(|&t| normal(&points, t)).collect();
    for (t, n) in triangles.iter().zip(&normals) {
        for &e in t {
            axis_sum[e as usize] += *n;
        }
    }
    let axes: Vec<DVec3> = axis_sum.iter().map(|a| a.normalize_or_zero()).collect();
    let mut beams = Vec::with_capacity(3 * triangles.len());
    for (f, t) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            beams.push(TriHexBeam {
                ends: [a as u32, b as u32],
                face: f as u32,
                length: (points[b] - points[a]).length(),
                torsion_deg: torsion_angle_deg(points[a], axes[a], points[b], axes[b]),
            });
        }
    }
    times.beams = t_beams.elapsed().as_secs_f64();
    Ok(TriHex {
        points,
        contacts,
        polygons,
        triangles,
        axes,
        beams,
        scale,
        skipped_vertices,
        rounds,
        times,
    })
}

/// The flat panels: vertex polygons (kind "tri-hex polygon", ids `polygon_prefix`...)
/// then face triangles (kind "tri-hex triangle", ids `triangle_prefix`...); each
/// part's flatness error is its flattening error.
pub fn flat_panels(t: &TriHex, opts: &TriHexOptions) -> Result<PartSet, TriHexError> {
    let mut parts = Vec::with_capacity(t.polygons.len() + t.triangles.len());
    for (i, p) in t.polygons.iter().enumerate() {
        let id = t.polygon_id(&opts.polygon_prefix, i);
        let part = polygon_part(id.clone(), "tri-hex polygon", &t.corners(&p.corners))
            .ok_or(TriHexError::DegeneratePanel { id })?;
        parts.push(part);
    }
    for (f, tri) in t.triangles.iter().enumerate() {
        let id = t.triangle_id(&opts.triangle_prefix, f);
        let part = polygon_part(id.clone(), "tri-hex triangle", &t.corners(tri))
            .ok_or(TriHexError::DegeneratePanel { id })?;
        parts.push(part);
    }
    Ok(PartSet { parts })
}
