//! The honeycomb: layout of the quads, the continuation solve, and the measures.

use std::time::Instant;

use cpmesh_cp::CpMesh;
use cpmesh_fab::{PartSet, panel_id, polygon_nonplanarity, polygon_part};
use cpmesh_lsq::{Continuation, PhaseTimes, ResidualFamily, RoundCost, SolverOptions, Targets};
use cpmesh_pipeline::StageOptions;
use cpmesh_plugin_beams::torsion_angle_deg;
use glam::DVec3;
use serde::Serialize;

use crate::residuals::{Frame, QuadPlanarity};

/// Why a honeycomb could not be made.
#[derive(Debug, thiserror::Error)]
pub enum HoneycombError {
    #[error("{0}")]
    Connectivity(#[from] cpmesh_cp::ConnectivityError),
    #[error("solver input: {0}")]
    Lsq(#[from] cpmesh_lsq::LsqError),
    #[error("option {name}: {message}")]
    Option { name: &'static str, message: String },
    #[error("{0}")]
    Inexact(String),
    #[error(
        "vertex {vertex} has valence {valence}; this honeycomb handles interior valences 3 to {max} (option max_valence)"
    )]
    Valence {
        vertex: u32,
        valence: usize,
        max: usize,
    },
    #[error("face {0} is degenerate (no incircle axis)")]
    DegenerateFace(u32),
    #[error("the CP mesh has no interior vertex: there is no dual face to fill")]
    NoDualFace,
    #[error(
        "quads not planar after {rounds} continuation rounds: max non-planarity {reached:.3e} > target {target:.1e}"
    )]
    NotPlanar {
        rounds: usize,
        reached: f64,
        target: f64,
    },
}

/// Options of [`honeycomb`]; they are the `panels.honeycomb` stage options (the
/// `StageOptions` derive makes the option list from this struct; a test checks that
/// the declared defaults are `Default`'s).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
pub struct HoneycombOptions {
    /// Apex target above its dual face's centroid along the vertex normal, relative to the mean dual edge length
    #[option(default = 0.1)]
    pub apex_depth: f64,
    /// First-round weight of apex fairness and node slide (quad planarity has weight 1), > 0
    ///
    /// Weights multiply squared residuals.
    #[option(default = 1e-2)]
    pub fairness_weight: f64,
    /// Fairness weight factor per continuation round, in (0, 1)
    #[option(default = 1e-2, min = 0.0, max = 1.0)]
    pub fade: f64,
    /// Stop the continuation when every quad's non-planarity is at most this, > 0
    #[option(default = 1e-10)]
    pub planarity_target: f64,
    /// Continuation rounds before failing
    #[option(default = 8, min = 1)]
    pub max_rounds: usize,
    /// Largest interior CP vertex valence accepted
    #[option(default = 12, min = 3)]
    pub max_valence: usize,
    /// delta_bp the CP mesh must reach (or its round-off floor), > 0
    #[option(default = 1e-10)]
    pub cp_tolerance: f64,
    /// Accept a CP mesh that misses cp_tolerance (its beams then have torsion)
    #[option(default = false)]
    pub allow_inexact: bool,
    /// Part id prefix: Q gives Q001, Q002, ... (padded to the panel count)
    #[option(default = "Q")]
    pub id_prefix: String,
}

impl Default for HoneycombOptions {
    fn default() -> Self {
        Self {
            apex_depth: 0.1,
            fairness_weight: 1e-2,
            fade: 1e-2,
            planarity_target: 1e-10,
            max_rounds: 8,
            max_valence: 12,
            cp_tolerance: 1e-10,
            allow_inexact: false,
            id_prefix: "Q".into(),
        }
    }
}

impl HoneycombOptions {
    /// Every bad option value, as an error naming the option.
    pub fn check(&self) -> Result<(), HoneycombError> {
        let bad =
            |name: &'static str, message: String| Err(HoneycombError::Option { name, message });
        let positive = [
            ("fairness_weight", self.fairness_weight),
            ("planarity_target", self.planarity_target),
            ("cp_tolerance", self.cp_tolerance),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, format!("must be a finite number > 0, got {v}"));
            }
        }
        if !(self.fade > 0.0 && self.fade < 1.0) {
            return bad("fade", format!("must lie in (0, 1), got {}", self.fade));
        }
        if !self.apex_depth.is_finite() {
            return bad("apex_depth", "must be finite".into());
        }
        if self.max_rounds == 0 {
            return bad("max_rounds", "must be at least 1".into());
        }
        if self.max_valence < 3 {
            return bad(
                "max_valence",
                format!("must be at least 3, got {}", self.max_valence),
            );
        }
        Ok(())
    }
}

/// A dual face: the nodes (CP faces) around an interior CP vertex, counter-clockwise.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DualFace {
    pub vertex: u32,
    pub faces: Vec<u32>,
}

/// A panel: corners as indices into [`Honeycomb::points`] (nodes 0..F, then apexes),
/// counter-clockwise; four corners (apex, three nodes) or three for the extra triangle
/// of an odd dual face.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Panel {
    pub dual_face: u32,
    pub corners: Vec<u32>,
    /// Non-planarity (distance between the diagonals / mean edge length); 0 for triangles.
    pub nonplanarity: f64,
}

/// One continuation round.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Round {
    pub fairness_weight: f64,
    pub max_nonplanarity: f64,
    /// The round's solve: iterations, factorizations, time by phase.
    pub cost: RoundCost,
    /// The round's wall time (its solve and its measures).
    pub seconds: f64,
}

/// Longest move of a node slide or apex coordinate per Gauss-Newton step, relative to
/// L. When the fairness weight drops the slides are nearly free and the full
/// Gauss-Newton step along them is long and rejected, each rejection a factorization
/// (measured, 10k faces: 31 factorizations in all without the limit, 22 with 0.1 L,
/// 30 with 0.05 L).
const STEP_LIMIT: f64 = 0.1;

/// Solver options of every round: the apexes (the first `apex_unknowns` unknowns; no
/// two apexes share a residual) are eliminated first
/// ([`cpmesh_lsq::Ordering::EliminateFirst`]), and a round stops once an accepted step
/// gains less than 10 % of the cost (else [`SolverOptions::fading_round`]). Measured on
/// the benchmark bump (panels_bench, host load 7-8): apexes first make the factor
/// 3.0M -> 2.6M entries, 0.34 -> 0.28 Gflop at 30k faces and 2.3 -> 1.8 Gflop at 100k;
/// the 10 % rule takes 20 -> 16 factorizations at 30k, 17 -> 16 at 100k, with final
/// non-planarity 2.0e-11 (30k) and 8.6e-13 (100k). One step per round (as the tri-hex
/// does) does not work here: the first rounds' steps are cut to the step limit, and
/// one such step per round leaves the quads at 5e-3 after the 8 rounds.
pub fn round_solver(apex_unknowns: usize) -> SolverOptions {
    SolverOptions {
        ordering: cpmesh_lsq::Ordering::EliminateFirst {
            variables: apex_unknowns,
        },
        cost_tolerance: 0.1,
        ..SolverOptions::fading_round()
    }
}

/// Seconds per phase of [`honeycomb`].
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct HoneycombTimes {
    pub layout: f64,
    /// Sums over the rounds of the engine's phases.
    pub solver: PhaseTimes,
    /// The rounds' own measures (max non-planarity).
    pub round_measures: f64,
    pub optimize_total: f64,
    pub measure: f64,
}

/// A honeycomb of planar quads on the hex dual of a CP mesh.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Honeycomb {
    /// Node points (one per CP face, on its incircle axis), then apexes (one per dual face).
    pub points: Vec<DVec3>,
    pub faces: usize,
    pub dual_faces: Vec<DualFace>,
    pub panels: Vec<Panel>,
    /// Per node: distance from its incircle axis / L.
    pub axis_distance: Vec<f64>,
    /// Per node: signed slide along its axis from the incircle centre / L.
    pub slide: Vec<f64>,
    /// Per hex-dual beam (interior CP edge): (face a, face b, torsion in degrees) with
    /// the moved nodes and their incircle axes.
    pub beams: Vec<(u32, u32, f64)>,
    /// Mean hex-dual edge length L (model units).
    pub scale: f64,
    /// Boundary CP vertices (their dual faces are open and get no panels).
    pub boundary_vertices: usize,
    pub rounds: Vec<Round>,
    pub times: HoneycombTimes,
}

impl Honeycomb {
    pub fn max_nonplanarity(&self) -> f64 {
        self.panels
            .iter()
            .map(|p| p.nonplanarity)
            .fold(0.0, f64::max)
    }
    pub fn max_axis_distance(&self) -> f64 {
        self.axis_distance.iter().copied().fold(0.0, f64::max)
    }
    pub fn max_slide(&self) -> f64 {
        self.slide.iter().map(|s| s.abs()).fold(0.0, f64::max)
    }
    pub fn max_torsion_deg(&self) -> f64 {
        self.beams.iter().map(|b| b.2).fold(0.0, f64::max)
    }
    pub fn quads(&self) -> usize {
        self.panels.iter().filter(|p| p.corners.len() == 4).count()
    }
    pub fn triangles(&self) -> usize {
        self.panels.len() - self.quads()
    }
    /// Part id of panel `i`.
    pub fn part_id(&self, prefix: &str, i: usize) -> String {
        panel_id(prefix, i, self.panels.len())
    }
    /// The panels' 3D corners.
    pub fn polygon(&self, i: usize) -> Vec<DVec3> {
        self.panels[i]
            .corners
            .iter()
            .map(|&c| self.points[c as usize])
            .collect()
    }
}

/// Split the dual face of ring `faces` (k nodes) around apex index `apex` into quads
/// (apex, n_2j, n_2j+1, n_2j+2); for odd k the last node pair and the apex make a
/// triangle (apex, n_k−1, n_0). Corners are point indices (nodes are face ids).
fn split(faces: &[u32], apex: u32) -> Vec<Vec<u32>> {
    let k = faces.len();
    let mut out: Vec<Vec<u32>> = (0..k / 2)
        .map(|j| vec![apex, faces[2 * j], faces[2 * j + 1], faces[(2 * j + 2) % k]])
        .collect();
    if k % 2 == 1 {
        out.push(vec![apex, faces[k - 1], faces[0]]);
    }
    out
}

/// Build and optimize the honeycomb of a CP mesh (see the crate doc).
pub fn honeycomb(mesh: &CpMesh, opts: &HoneycombOptions) -> Result<Honeycomb, HoneycombError> {
    opts.check()?;
    if !opts.allow_inexact {
        mesh.quality
            .require_exact(opts.cp_tolerance)
            .map_err(HoneycombError::Inexact)?;
    }
    let t_layout = Instant::now();
    let n_faces = mesh.triangles.len();
    let circles = &mesh.geometry.incircles;
    for (f, c) in circles.iter().enumerate() {
        if !(c.centre.is_finite() && (c.axis.length() - 1.0).abs() < 1e-6) {
            return Err(HoneycombError::DegenerateFace(f as u32));
        }
    }
    let derived = mesh.derived()?;
    let topo = &derived.topology;
    let centres: Vec<DVec3> = circles.iter().map(|c| c.centre).collect();
    let axes: Vec<DVec3> = circles.iter().map(|c| c.axis).collect();

    let mut dual_faces = Vec::new();
    let mut boundary_vertices = 0;
    for v in 0..topo.n_vertices() {
        let valence = topo.valence(v);
        if valence == 0 {
            continue;
        }
        if topo.is_boundary_vertex(v) {
            boundary_vertices += 1;
            continue;
        }
        if valence > opts.max_valence {
            return Err(HoneycombError::Valence {
                vertex: v as u32,
                valence,
                max: opts.max_valence,
            });
        }
        dual_faces.push(DualFace {
            vertex: v as u32,
            faces: derived.dual_face(v),
        });
    }
    if dual_faces.is_empty() {
        return Err(HoneycombError::NoDualFace);
    }
    let beams_faces: Vec<(u32, u32)> = derived
        .dual_edges
        .iter()
        .map(|e| (e.nodes[0], e.nodes[1]))
        .collect();
    let scale = beams_faces
        .iter()
        .map(|&(f, g)| (centres[g as usize] - centres[f as usize]).length())
        .sum::<f64>()
        / beams_faces.len() as f64;

    let mut panels = Vec::new();
    let mut quads = Vec::new();
    let mut targets = Vec::with_capacity(dual_faces.len());
    for (d, df) in dual_faces.iter().enumerate() {
        let apex = (n_faces + d) as u32;
        let k = df.faces.len() as f64;
        let centroid = df.faces.iter().map(|&f| centres[f as usize]).sum::<DVec3>() / k;
        let normal = df
            .faces
            .iter()
            .map(|&f| axes[f as usize])
            .sum::<DVec3>()
            .normalize_or_zero();
        targets.push(centroid + opts.apex_depth * scale * normal);
        for corners in split(&df.faces, apex) {
            if corners.len() == 4 {
                quads.push([d as u32, corners[1], corners[2], corners[3]]);
            }
            panels.push(Panel {
                dual_face: d as u32,
                corners,
                nonplanarity: 0.0,
            });
        }
    }
    let mut times = HoneycombTimes {
        layout: t_layout.elapsed().as_secs_f64(),
        ..Default::default()
    };

    // --- continuation: fairness fades until the quads are planar ---
    let t_opt = Instant::now();
    let apex_unknowns = 3 * dual_faces.len();
    let frame = Frame {
        centres: &centres,
        axes: &axes,
        node_base: apex_unknowns,
        scale,
    };
    let mut x = vec![0.0; apex_unknowns + n_faces];
    for (d, t) in targets.iter().enumerate() {
        x[3 * d..3 * d + 3].copy_from_slice(&t.to_array());
    }
    let max_np = |x: &[f64]| {
        quads
            .iter()
            .map(|q| {
                let poly = [
                    frame.apex(x, q[0] as usize),
                    frame.node(x, q[1] as usize),
                    frame.node(x, q[2] as usize),
                    frame.node(x, q[3] as usize),
                ];
                polygon_nonplanarity(&poly)
            })
            .fold(0.0, f64::max)
    };
    // Fair terms: apexes to their targets, node slides to 0.
    let apex_targets: Vec<f64> = targets.iter().flat_map(|t| t.to_array()).collect();
    let no_slide = vec![0.0; n_faces];
    let mut continuation =
        Continuation::new(round_solver(apex_unknowns)).with_step_limit(STEP_LIMIT * scale);
    let mut rounds = Vec::new();
    let mut weight = opts.fairness_weight;
    loop {
        let t_round = Instant::now();
        let families: Vec<(Box<dyn ResidualFamily + '_>, f64)> = vec![
            (
                Box::new(QuadPlanarity {
                    frame,
                    quads: &quads,
                }),
                1.0,
            ),
            (
                Box::new(Targets {
                    name: "node_slide",
                    first: apex_unknowns,
                    dim: 1,
                    targets: &no_slide,
                    scale,
                }),
                weight,
            ),
            (
                Box::new(Targets {
                    name: "apex_fairness",
                    first: 0,
                    dim: 3,
                    targets: &apex_targets,
                    scale,
                }),
                weight,
            ),
        ];
        let summary = continuation.round(x.len(), families, &mut x)?;
        let t_measure = Instant::now();
        let reached = max_np(&x);
        times.round_measures += t_measure.elapsed().as_secs_f64();
        rounds.push(Round {
            fairness_weight: weight,
            max_nonplanarity: reached,
            cost: RoundCost::of(&summary),
            seconds: t_round.elapsed().as_secs_f64(),
        });
        if reached <= opts.planarity_target {
            break;
        }
        if rounds.len() >= opts.max_rounds {
            return Err(HoneycombError::NotPlanar {
                rounds: rounds.len(),
                reached,
                target: opts.planarity_target,
            });
        }
        weight *= opts.fade;
    }
    times.solver = continuation.times;
    times.optimize_total = t_opt.elapsed().as_secs_f64();

    // --- measures ---
    let t_measure = Instant::now();
    let mut points: Vec<DVec3> = (0..n_faces).map(|f| frame.node(&x, f)).collect();
    points.extend((0..dual_faces.len()).map(|d| frame.apex(&x, d)));
    let axis_distance = (0..n_faces)
        .map(|f| {
            let off = points[f] - centres[f];
            (off - off.dot(axes[f]) * axes[f]).length() / scale
        })
        .collect();
    let slide = (0..n_faces)
        .map(|f| (points[f] - centres[f]).dot(axes[f]) / scale)
        .collect();
    let beams = beams_faces
        .iter()
        .map(|&(f, g)| {
            let (a, b) = (f as usize, g as usize);
            (
                f,
                g,
                torsion_angle_deg(points[a], axes[a], points[b], axes[b]),
            )
        })
        .collect();
    for p in &mut panels {
        let poly: Vec<DVec3> = p.corners.iter().map(|&c| points[c as usize]).collect();
        p.nonplanarity = polygon_nonplanarity(&poly);
    }
    times.measure = t_measure.elapsed().as_secs_f64();
    Ok(Honeycomb {
        points,
        faces: n_faces,
        dual_faces,
        panels,
        axis_distance,
        slide,
        beams,
        scale,
        boundary_vertices,
        rounds,
        times,
    })
}

/// The flat panels, ids `<prefix>0001`, ... in panel order, kind "honeycomb quad" or
/// "honeycomb triangle"; each part's flatness error is its flattening error.
pub fn flat_panels(h: &Honeycomb, prefix: &str) -> Result<PartSet, HoneycombError> {
    let parts = (0..h.panels.len())
        .map(|i| {
            let kind = if h.panels[i].corners.len() == 4 {
                "honeycomb quad"
            } else {
                "honeycomb triangle"
            };
            polygon_part(h.part_id(prefix, i), kind, &h.polygon(i)).ok_or_else(|| {
                HoneycombError::Option {
                    name: "apex_depth",
                    message: format!(
                        "panel {} (dual face of vertex {}) is degenerate or folded",
                        h.part_id(prefix, i),
                        h.dual_faces[h.panels[i].dual_face as usize].vertex
                    ),
                }
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(PartSet { parts })
}

#[cfg(test)]
mod tests {
    use super::split;

    #[test]
    fn even_and_odd_dual_faces_split_into_quads_and_one_triangle() {
        let six = split(&[0, 1, 2, 3, 4, 5], 9);
        assert_eq!(
            six,
            vec![vec![9, 0, 1, 2], vec![9, 2, 3, 4], vec![9, 4, 5, 0]]
        );
        let five = split(&[0, 1, 2, 3, 4], 9);
        assert_eq!(
            five,
            vec![vec![9, 0, 1, 2], vec![9, 2, 3, 4], vec![9, 4, 0]]
        );
        let three = split(&[0, 1, 2], 9);
        assert_eq!(three, vec![vec![9, 0, 1, 2], vec![9, 2, 0]]);
    }
}
