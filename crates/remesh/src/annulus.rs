//! Annulus remeshing: a start whose connectivity has Φ's conformal modulus.
//!
//! An annulus (a tube, a tower, a vault between two edges: genus 0, two boundary loops)
//! has one conformal modulus, height over circumference of the straight tube it is
//! conformally equivalent to, and a triangle connectivity fixes a discrete one of its
//! own (measured with every face equilateral). A CP mesh with both loops on ∂Φ takes
//! the connectivity's modulus, so where the two differ it must leave ∂Φ (a tube of
//! height 3 remeshed isotropically: +5.7 %, both loops 2 % of the diagonal off ∂Φ).
//!
//! The lattice strategy makes a connectivity that fits: Φ is parametrized conformally
//! over the periodic rectangle [0, 1) × [0, M] by the harmonic function between the two
//! loops (height) and its conjugate (angle), measured on an isotropic remesh of Φ; a
//! regular triangle lattice of n segments around and k rings (alternate rings offset by
//! half a segment, near-equilateral in the rectangle) with √3·k / (2n) as close to M as
//! the integers allow is laid there and mapped back onto Φ (each lattice point located
//! in the remesh's triangles, then projected onto Φ or ∂Φ).
//!
//! The harmonic functions are the cotangent form's minimizers ([`dirichlet_weights`]);
//! `cpmesh_cp::modulus` measures moduli with the same functions.

use crate::quality::{folded_faces, mesh_quality};
use crate::{RemeshError, Remeshed};
use cpmesh_mesh::{Topology, TriMesh};
use cpmesh_surface::{MeshSurface, ReferenceSurface, building::open_tube};
use glam::{DVec2, DVec3};
use serde::Serialize;

/// How the remesher makes its output ([`crate::RemeshOptions::strategy`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// The annulus lattice where Φ is an annulus, the target uniform and the lattice
    /// near-uniform on Φ (edges within [`MAX_EDGE_SPREAD`]); the isotropic remesh
    /// otherwise.
    #[default]
    Auto,
    /// The isotropic remesh (Botsch–Kobbelt, Lloyd, angle improvement) on every Φ.
    Isotropic,
    /// The annulus lattice; an error where Φ is not an annulus or the target is graded.
    Annulus,
}

impl Strategy {
    /// The names a command line or a pipeline option takes, in the order of the variants.
    pub const NAMES: [&'static str; 3] = ["auto", "isotropic", "annulus"];

    pub fn from_name(name: &str) -> Result<Strategy, RemeshError> {
        match name {
            "auto" => Ok(Strategy::Auto),
            "isotropic" => Ok(Strategy::Isotropic),
            "annulus" => Ok(Strategy::Annulus),
            other => Err(RemeshError::BadOption(format!(
                "strategy {other:?}: expected one of {}",
                Strategy::NAMES.join(", ")
            ))),
        }
    }
}

/// The lattice's edges on Φ may vary by at most this ratio (95th over 5th percentile of
/// the edge lengths) for `auto` to use it. The isotropic remesh keeps its edges between
/// 4/5 and 4/3 of the target (a ratio of 5/3); a lattice that varies more is graded by
/// Φ's conformal factor (a blob with two small holes: tiny rings at the holes, long
/// edges between them), which nobody asked for.
pub const MAX_EDGE_SPREAD: f64 = 2.0;

/// The lattice's face count stays within this fraction of the isotropic remesh's while
/// its segments and rings are chosen (segments within about half of it), so that the
/// size asked for is kept and the integers still offer several rings-per-segment ratios.
const FACE_COUNT_LATITUDE: f64 = 0.15;

/// Lattices fitted: to the chart's modulus, then to the one measured on the lattice.
const LATTICE_FITS: usize = 3;

/// What the annulus step measured and chose.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct AnnulusReport {
    /// Whether the output is the lattice; `false`: the isotropic remesh (see `reason`).
    pub lattice: bool,
    /// Why the isotropic remesh was kept (`None` when the lattice is the output).
    pub reason: Option<String>,
    /// Φ's modulus (height over circumference), 1/E of the harmonic function between the
    /// loops on the isotropic remesh.
    pub modulus_phi: f64,
    /// The same from the conjugate function (its energy at period 1): the two bound the
    /// continuous modulus from both sides, so their gap is the discretization's error.
    pub modulus_phi_conjugate: f64,
    /// The isotropic remesh's connectivity modulus (every face equilateral), and its
    /// mismatch with Φ's (connectivity / Φ − 1): what a plain remesh would start with.
    pub isotropic_modulus: f64,
    pub isotropic_mismatch: f64,
    /// The lattice chosen: segments around and rings, Φ's modulus measured on it (what
    /// the CP solve's start shows), its connectivity modulus √3·rings / (2·segments) and
    /// their mismatch (0 when no lattice was made).
    pub segments: usize,
    pub rings: usize,
    pub modulus_phi_on_lattice: f64,
    pub lattice_modulus: f64,
    pub lattice_mismatch: f64,
    /// The lattice's 95th over 5th percentile edge length on Φ (see [`MAX_EDGE_SPREAD`]).
    pub edge_spread: f64,
}

/// The edge weights of the Dirichlet form: ½ (cot α + cot β) over the edge's opposite
/// corners with the geometry of `positions`, or with every face equilateral (1/√3 per
/// face) without it.
pub fn dirichlet_weights(positions: Option<&[DVec3]>, topology: &Topology) -> Vec<f64> {
    topology
        .edges()
        .iter()
        .map(|e| {
            e.opposite
                .iter()
                .flatten()
                .map(|&o| match positions {
                    None => 0.5 / 3f64.sqrt(),
                    Some(p) => {
                        let [a, b] = e.v.map(|v| p[v as usize]);
                        let c = p[o as usize];
                        let (u, w) = (a - c, b - c);
                        0.5 * u.dot(w) / u.cross(w).length().max(f64::MIN_POSITIVE)
                    }
                })
                .sum()
        })
        .collect()
}

/// Whether the mesh is an annulus: connected, genus 0, two boundary loops.
pub fn is_annulus(topology: &Topology) -> bool {
    topology.boundary_loops().len() == 2
        && topology.components().len() == 1
        && topology.genus() == Some(0)
}

/// The harmonic function between the two loops of an annulus (0 on the first of
/// `Topology::boundary_loops`, 1 on the second) for the weights of [`dirichlet_weights`],
/// with its energy; `None` for another topology or when the solve does not converge.
pub fn harmonic_between_loops(
    positions: Option<&[DVec3]>,
    topology: &Topology,
) -> Option<(Vec<f64>, f64)> {
    if !is_annulus(topology) {
        return None;
    }
    let mut fixed = vec![f64::NAN; topology.n_vertices()];
    for (k, l) in topology.boundary_loops().iter().enumerate() {
        for &v in l {
            fixed[v as usize] = k as f64;
        }
    }
    let w = dirichlet_weights(positions, topology);
    dirichlet_minimizer(topology, &w, &fixed, None)
}

/// The modulus 1/E of an annulus (E the energy of [`harmonic_between_loops`]): for a
/// straight tube of height h and circumference c, u = z/h and E = c/h, so the modulus
/// is h/c. `None` for another topology.
pub fn annulus_modulus(positions: Option<&[DVec3]>, topology: &Topology) -> Option<f64> {
    let (_, energy) = harmonic_between_loops(positions, topology)?;
    (energy > 0.0 && energy.is_finite()).then(|| 1.0 / energy)
}

/// The minimizer of Σ_e w_e (x[v1] − x[v0] + c_e)² over the vertices whose `fixed` value
/// is NaN (the others keep theirs), c the edges' `jump` (none: 0), with its value: with
/// `jump` none, the harmonic extension of the fixed values and its Dirichlet energy.
pub fn dirichlet_minimizer(
    topology: &Topology,
    w: &[f64],
    fixed: &[f64],
    jump: Option<&[f64]>,
) -> Option<(Vec<f64>, f64)> {
    let n = topology.n_vertices();
    let mut x = fixed.to_vec();
    let unknown: Vec<usize> = (0..n).filter(|&v| x[v].is_nan()).collect();
    let mut index = vec![usize::MAX; n];
    for (i, &v) in unknown.iter().enumerate() {
        index[v] = i;
    }
    let edges = topology.edges();
    let c = |e: usize| jump.map_or(0.0, |j| j[e]);
    // Normal equations on the unknowns: L_pp = Σ w, L_pq = −w; the right side gathers
    // the fixed neighbours' w·x_q and the jumps (+w·c at v0, −w·c at v1).
    let m = unknown.len();
    let mut diag = vec![0.0; m];
    let mut b = vec![0.0; m];
    let mut off: Vec<(usize, usize, f64)> = Vec::new();
    for (k, (e, &we)) in edges.iter().zip(w).enumerate() {
        let [i, j] = e.v.map(|v| v as usize);
        for (p, q, sign) in [(i, j, 1.0), (j, i, -1.0)] {
            if index[p] == usize::MAX {
                continue;
            }
            diag[index[p]] += we;
            b[index[p]] += sign * we * c(k);
            if index[q] == usize::MAX {
                b[index[p]] += we * x[q];
            } else if p < q {
                off.push((index[p], index[q], -we));
            }
        }
    }
    let apply = |x: &[f64], y: &mut [f64]| {
        for k in 0..m {
            y[k] = diag[k] * x[k];
        }
        for &(p, q, a) in &off {
            y[p] += a * x[q];
            y[q] += a * x[p];
        }
    };
    let solution = conjugate_gradient(m, &apply, &diag, &b)?;
    for (i, &v) in unknown.iter().enumerate() {
        x[v] = solution[i];
    }
    let energy: f64 = edges
        .iter()
        .zip(w)
        .enumerate()
        .map(|(k, (e, we))| {
            let [i, j] = e.v.map(|v| v as usize);
            we * (x[j] - x[i] + c(k)).powi(2)
        })
        .sum();
    energy.is_finite().then_some((x, energy))
}

/// Jacobi-preconditioned conjugate gradients to a relative residual of 1e-11 (at most
/// 20 √m + 500 iterations, about what a mesh Laplacian's condition number ~ m needs):
/// the cotangent form is the stiffness matrix of piecewise-linear elements, positive
/// definite once a value is fixed.
fn conjugate_gradient(
    m: usize,
    apply: &dyn Fn(&[f64], &mut [f64]),
    diag: &[f64],
    b: &[f64],
) -> Option<Vec<f64>> {
    let dot = |a: &[f64], c: &[f64]| a.iter().zip(c).map(|(x, y)| x * y).sum::<f64>();
    let mut x = vec![0.0; m];
    let mut r = b.to_vec();
    let precondition = |r: &[f64]| -> Vec<f64> {
        r.iter()
            .zip(diag)
            .map(|(ri, d)| if *d > 0.0 { ri / d } else { *ri })
            .collect()
    };
    let mut z = precondition(&r);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let norm_b = dot(b, b).sqrt();
    if norm_b == 0.0 {
        return Some(x);
    }
    let mut ap = vec![0.0; m];
    for _ in 0..(20.0 * (m as f64).sqrt()) as usize + 500 {
        apply(&p, &mut ap);
        let pap = dot(&p, &ap);
        if !(pap.is_finite() && pap != 0.0) {
            return None;
        }
        let alpha = rz / pap;
        for k in 0..m {
            x[k] += alpha * p[k];
            r[k] -= alpha * ap[k];
        }
        if dot(&r, &r).sqrt() <= 1e-11 * norm_b {
            return Some(x);
        }
        z = precondition(&r);
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        for k in 0..m {
            p[k] = z[k] + beta * p[k];
        }
    }
    None
}

/// A conformal chart of an annulus mesh over the periodic rectangle: per face corner
/// (angle, height) in [0, 1) × [0, M] up to the period.
struct Chart {
    /// Per face, its corners' (angle, height), angles unwrapped across the cut and
    /// shifted so that the first corner's lies in [0, 1).
    corners: Vec<[DVec2; 3]>,
    /// Per loop of the topology, its vertices' unwrapped angles in loop order (one more
    /// than the loop: the first again, one period on).
    loop_angles: [Vec<f64>; 2],
    /// 1/E of the height function, and the conjugate's energy at period 1.
    modulus: f64,
    modulus_conjugate: f64,
}

/// The direction of edge `e` in face `f` (counter-clockwise): +1 if it runs v0 → v1.
fn direction_in(topology: &Topology, f: usize, e: usize) -> f64 {
    let t = topology.triangles()[f];
    let [a, b] = topology.edges()[e].v;
    if (0..3).any(|k| t[k] == a && t[(k + 1) % 3] == b) {
        1.0
    } else {
        -1.0
    }
}

/// The chart of an annulus with the geometry `positions`: height u/E from the harmonic
/// function u between the loops, angle from its conjugate, the harmonic function with a
/// jump of one period across a cut from loop 0 to loop 1 (its normal derivative on both
/// loops is 0, as the conjugate's is).
fn chart(positions: &[DVec3], topology: &Topology) -> Option<Chart> {
    let (u, energy) = harmonic_between_loops(Some(positions), topology)?;
    if !(energy > 0.0 && energy.is_finite()) {
        return None;
    }
    let modulus = 1.0 / energy;
    let loops = topology.boundary_loops();
    let mut loop_of = vec![usize::MAX; topology.n_vertices()];
    for (k, l) in loops.iter().enumerate() {
        for &v in l {
            loop_of[v as usize] = k;
        }
    }
    let edges = topology.edges();
    let on_loop = |e: usize, k: usize| {
        topology.is_boundary_edge(e) && edges[e].v.iter().all(|&v| loop_of[v as usize] == k)
    };
    // The cut: a shortest path of faces (through shared edges) from a face on loop 0
    // to a face on loop 1; the jump is +1 on each edge it leaves a face through, in that
    // face's direction, so that around every face the jumps sum to 0 and around a loop
    // to ±1.
    let nf = topology.n_faces();
    let mut parent = vec![(usize::MAX, usize::MAX); nf];
    let mut seen = vec![false; nf];
    let mut queue = std::collections::VecDeque::new();
    for f in 0..nf {
        if let Some(e) = topology
            .face_edges(f)
            .into_iter()
            .find(|&e| on_loop(e as usize, 0))
        {
            seen[f] = true;
            parent[f] = (usize::MAX, e as usize);
            queue.push_back(f);
        }
    }
    let mut end = None;
    while let Some(f) = queue.pop_front() {
        if let Some(e) = topology
            .face_edges(f)
            .into_iter()
            .find(|&e| on_loop(e as usize, 1))
        {
            end = Some((f, e as usize));
            break;
        }
        for e in topology.face_edges(f) {
            for g in edges[e as usize].faces.into_iter().flatten() {
                let g = g as usize;
                if !seen[g] {
                    seen[g] = true;
                    parent[g] = (f, e as usize);
                    queue.push_back(g);
                }
            }
        }
    }
    let (mut f, exit) = end?;
    let mut jump = vec![0.0; edges.len()];
    jump[exit] = direction_in(topology, f, exit);
    loop {
        let (from, e) = parent[f];
        if from == usize::MAX {
            // Entered from outside through loop 0: −1 in the face's direction.
            jump[e] = -direction_in(topology, f, e);
            break;
        }
        jump[e] = direction_in(topology, from, e);
        f = from;
    }
    let mut fixed = vec![f64::NAN; topology.n_vertices()];
    fixed[loops[0][0] as usize] = 0.0;
    let w = dirichlet_weights(Some(positions), topology);
    let (theta, conjugate_energy) = dirichlet_minimizer(topology, &w, &fixed, Some(&jump))?;
    // The unwrapped angle difference from a to b.
    let step = |a: u32, b: u32| -> f64 {
        let e = topology
            .find_edge(a, b)
            .expect("consecutive vertices share an edge") as usize;
        let s = if edges[e].v == [a, b] { 1.0 } else { -1.0 };
        theta[b as usize] - theta[a as usize] + s * jump[e]
    };
    let corners = topology
        .triangles()
        .iter()
        .map(|t| {
            let t0 = theta[t[0] as usize];
            let shift = t0.floor();
            let angle = [t0, t0 + step(t[0], t[1]), t0 + step(t[0], t[2])];
            std::array::from_fn(|k| DVec2::new(angle[k] - shift, modulus * u[t[k] as usize]))
        })
        .collect();
    let loop_angles = std::array::from_fn(|k| {
        let l = &loops[k];
        let mut a = vec![theta[l[0] as usize]];
        for i in 0..l.len() {
            let next = a[i] + step(l[i], l[(i + 1) % l.len()]);
            a.push(next);
        }
        a
    });
    Some(Chart {
        corners,
        loop_angles,
        modulus,
        modulus_conjugate: conjugate_energy,
    })
}

/// The lattice's segments and rings: within [`FACE_COUNT_LATITUDE`] of `faces`, the
/// pair whose connectivity modulus √3·rings / (2·segments) is nearest `modulus`
/// (relative), and of equally near ones (within 1e-4) the one nearest the face count.
pub fn lattice_size(modulus: f64, faces: usize) -> (usize, usize) {
    let ratio = 2.0 * modulus / 3f64.sqrt(); // rings per segment
    // 2·n·k faces with k = ratio·n.
    let n0 = (faces as f64 / (2.0 * ratio)).sqrt();
    let span = (1.0 + FACE_COUNT_LATITUDE).sqrt();
    // With one ring at least, more segments than faces are never within the latitude.
    let hi = ((n0 * span).ceil() as usize).clamp(3, faces.max(3));
    let lo = ((n0 / span).floor() as usize).clamp(3, hi);
    let score = |n: usize| {
        // Bounded so that no product overflows; the caller refuses what is far off.
        let k = (ratio * n as f64).round().clamp(1.0, 1e9) as usize;
        let mismatch = (k as f64 / (ratio * n as f64) - 1.0).abs();
        let count = (2.0 * n as f64 * k as f64 / faces as f64 - 1.0).abs();
        (n, k, mismatch, count)
    };
    let mut candidates: Vec<_> = (lo..=hi)
        .map(score)
        .filter(|c| c.3 <= FACE_COUNT_LATITUDE)
        .collect();
    if candidates.is_empty() {
        candidates = vec![score(n0.round().max(3.0) as usize)];
    }
    let best = candidates.iter().map(|c| c.2).fold(f64::INFINITY, f64::min);
    let (n, k, _, _) = candidates
        .into_iter()
        .filter(|c| c.2 <= best + 1e-4)
        .min_by(|a, b| a.3.total_cmp(&b.3))
        .expect("at least one candidate");
    (n, k)
}

/// The connectivity modulus of the lattice of `segments` and `rings` (every face
/// equilateral: rings √3/2 of a segment apart).
pub fn lattice_modulus(segments: usize, rings: usize) -> f64 {
    3f64.sqrt() * rings as f64 / (2.0 * segments as f64)
}

/// Faces of the chart in cells of a grid over angle [−0.5, 1.5) × height [0, M], to
/// find the face under a lattice point.
struct FaceGrid {
    cells: Vec<Vec<u32>>,
    n_angle: usize,
    n_height: usize,
    cell: DVec2,
}

impl FaceGrid {
    fn new(chart: &Chart) -> FaceGrid {
        let faces = chart.corners.len().max(1) as f64;
        // About two faces per cell.
        let side = (2.0 * 2.0 * chart.modulus / faces).sqrt();
        let n_angle = ((2.0 / side).ceil() as usize).clamp(1, 1 << 12);
        let n_height = ((chart.modulus / side).ceil() as usize).clamp(1, 1 << 12);
        let cell = DVec2::new(2.0 / n_angle as f64, chart.modulus / n_height as f64);
        let mut grid = FaceGrid {
            cells: vec![Vec::new(); n_angle * n_height],
            n_angle,
            n_height,
            cell,
        };
        for (f, c) in chart.corners.iter().enumerate() {
            let lo = c[0].min(c[1]).min(c[2]);
            let hi = c[0].max(c[1]).max(c[2]);
            let (i0, j0) = grid.index(lo);
            let (i1, j1) = grid.index(hi);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    grid.cells[j * grid.n_angle + i].push(f as u32);
                }
            }
        }
        grid
    }
    fn index(&self, p: DVec2) -> (usize, usize) {
        let i = ((p.x + 0.5) / self.cell.x).floor();
        let j = (p.y / self.cell.y).floor();
        (
            (i.max(0.0) as usize).min(self.n_angle - 1),
            (j.max(0.0) as usize).min(self.n_height - 1),
        )
    }
    /// The face under `p` (angle in [0, 1)) and its barycentric coordinates there: the
    /// face where the smallest coordinate is largest (inside: ≥ 0; at a fold of the chart
    /// the nearest).
    fn locate(&self, chart: &Chart, p: DVec2) -> Option<(usize, [f64; 3])> {
        let mut best: Option<(usize, [f64; 3], f64)> = None;
        for shift in [0.0, 1.0, -1.0] {
            let q = DVec2::new(p.x + shift, p.y);
            let (i, j) = self.index(q);
            for &f in &self.cells[j * self.n_angle + i] {
                let [a, b, c] = chart.corners[f as usize];
                let det = (b - a).perp_dot(c - a);
                if det.abs() < f64::MIN_POSITIVE {
                    continue;
                }
                let l1 = (q - a).perp_dot(c - a) / det;
                let l2 = (b - a).perp_dot(q - a) / det;
                let l = [1.0 - l1 - l2, l1, l2];
                let worst = l[0].min(l[1]).min(l[2]);
                if best.as_ref().is_none_or(|b| worst > b.2) {
                    best = Some((f as usize, l, worst));
                }
            }
        }
        best.map(|(f, l, _)| (f, l))
    }
}

/// The point of loop `k` at angle `angle` (in [0, 1)), interpolated along its edges in
/// the chart's unwrapped angles.
fn point_on_loop(
    chart: &Chart,
    topology: &Topology,
    positions: &[DVec3],
    k: usize,
    angle: f64,
) -> DVec3 {
    let a = &chart.loop_angles[k];
    let l = &topology.boundary_loops()[k];
    let sign = (a[l.len()] - a[0]).signum();
    // Arc parameter from 0 to 1 along the loop's order.
    let q = (sign * (angle - a[0])).rem_euclid(1.0);
    for i in 0..l.len() {
        let (s0, s1) = (sign * (a[i] - a[0]), sign * (a[i + 1] - a[0]));
        if q >= s0 && q <= s1 && s1 > s0 {
            let t = (q - s0) / (s1 - s0);
            let (p, r) = (
                positions[l[i] as usize],
                positions[l[(i + 1) % l.len()] as usize],
            );
            return p.lerp(r, t);
        }
    }
    // A loop whose angles are not monotone (a fold of the chart at ∂Φ): the vertex
    // nearest in angle.
    let i = (0..l.len())
        .min_by(|&i, &j| {
            let d = |i: usize| {
                let x = (sign * (a[i] - a[0]) - q).rem_euclid(1.0);
                x.min(1.0 - x)
            };
            d(i).total_cmp(&d(j))
        })
        .unwrap_or(0);
    positions[l[i] as usize]
}

/// The lattice of `segments` × `rings` over the chart of `start` (an isotropic remesh of
/// Φ), mapped onto Φ: ring 0 on loop 0 of `start`, the last ring on loop 1, oriented as
/// `start`. `None` where a lattice point finds no face of the chart.
fn lattice_on(
    start: &TriMesh,
    topology: &Topology,
    chart: &Chart,
    surface: &MeshSurface,
    segments: usize,
    rings: usize,
) -> Option<TriMesh> {
    // The connectivity of the building shapes' tube: vertex ring·segments + s at angle
    // (s + ½·(ring odd)) / segments, counter-clockwise in (angle, height).
    let (_, mut triangles) = open_tube(1.0, 1.0, segments, rings);
    let grid = FaceGrid::new(chart);
    let mut positions = Vec::with_capacity(segments * (rings + 1));
    for ring in 0..=rings {
        let height = chart.modulus * ring as f64 / rings as f64;
        for s in 0..segments {
            let angle = (s as f64 + if ring % 2 == 1 { 0.5 } else { 0.0 }) / segments as f64;
            let p = if ring == 0 || ring == rings {
                let k = usize::from(ring == rings);
                let p = point_on_loop(chart, topology, &start.positions, k, angle);
                surface.project_boundary(p).map_or(p, |b| b.point)
            } else {
                let (f, l) = grid.locate(chart, DVec2::new(angle, height))?;
                let t = start.triangles[f];
                let p = (0..3).map(|k| start.positions[t[k] as usize] * l[k]).sum();
                surface.project(p).point
            };
            positions.push(p);
        }
    }
    // The chart's orientation: the start's faces counter-clockwise in (angle, height)
    // keep the lattice's as it is, clockwise turn it.
    let area: f64 = chart
        .corners
        .iter()
        .map(|[a, b, c]| (*b - *a).perp_dot(*c - *a))
        .sum();
    if area < 0.0 {
        for t in &mut triangles {
            t.swap(1, 2);
        }
    }
    Some(TriMesh::new(positions, triangles))
}

/// The 95th over the 5th percentile edge length.
fn edge_spread(mesh: &TriMesh) -> f64 {
    let mut lengths: Vec<f64> = mesh
        .triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
        .map(|(a, b)| (mesh.positions[a as usize] - mesh.positions[b as usize]).length())
        .collect();
    lengths.sort_by(f64::total_cmp);
    let at = |q: f64| lengths[((q * (lengths.len() - 1) as f64).round()) as usize];
    at(0.95) / at(0.05)
}

/// The annulus step of [`crate::remesh`]: given the isotropic remesh `isotropic` of Φ
/// (`phi`, the input), the lattice when the strategy asks for it and it fits, with the
/// report of what was measured; the isotropic remesh where Φ is not an annulus (no
/// report) or the lattice does not fit (`reason`).
pub(crate) fn apply(
    phi: &TriMesh,
    strategy: Strategy,
    uniform_target: bool,
    mut isotropic: Remeshed,
) -> Result<Remeshed, RemeshError> {
    let topology = Topology::new(isotropic.mesh.positions.len(), &isotropic.mesh.triangles)?;
    if !is_annulus(&topology) {
        if strategy == Strategy::Annulus {
            return Err(RemeshError::BadOption(format!(
                "strategy \"annulus\" needs Φ with two boundary loops and genus 0 (a tube); this one has {} boundary loops, genus {}",
                topology.boundary_loops().len(),
                topology.genus().map_or("?".into(), |g| g.to_string())
            )));
        }
        return Ok(isotropic);
    }
    if strategy == Strategy::Annulus && !uniform_target {
        return Err(RemeshError::BadOption(
            "strategy \"annulus\" lays a lattice of one size; a graded target (circle-diameter range) cannot be met: ask for a face count or an edge length"
                .into(),
        ));
    }
    let Some(chart) = chart(&isotropic.mesh.positions, &topology) else {
        return keep(
            isotropic,
            strategy,
            None,
            "the harmonic functions between the loops did not converge",
        );
    };
    let connectivity = annulus_modulus(None, &topology).unwrap_or(f64::NAN);
    let faces = isotropic.mesh.triangles.len();
    let mut report = AnnulusReport {
        lattice: false,
        reason: None,
        modulus_phi: chart.modulus,
        modulus_phi_conjugate: chart.modulus_conjugate,
        isotropic_modulus: connectivity,
        isotropic_mismatch: connectivity / chart.modulus - 1.0,
        segments: 0,
        rings: 0,
        modulus_phi_on_lattice: 0.0,
        lattice_modulus: 0.0,
        lattice_mismatch: 0.0,
        edge_spread: 0.0,
    };
    let why_not = match strategy {
        Strategy::Isotropic => Some("strategy = \"isotropic\"".to_string()),
        _ if !uniform_target => Some(
            "a graded target (the lattice has one size; strategy = \"annulus\" refuses it)"
                .to_string(),
        ),
        _ => None,
    };
    if let Some(why) = why_not {
        return keep(isotropic, strategy, Some(report), &why);
    }
    let phi = used_part(phi);
    let surface = MeshSurface::new(&phi.positions, &phi.triangles)?;
    // The modulus the CP solve meets is Φ's as its start's vertices see it (measured on
    // the lattice: on a coarse polyhedral Φ its points between Φ's vertices lie inside
    // the chords, the tube of 48 facets measured 0.4784 on a 49-segment lattice against
    // 0.4779 on the isotropic remesh). Fitted once more to that (the two agree on a
    // fine Φ), and the better fit kept.
    let mut fitted: Option<(TriMesh, usize, usize, f64)> = None;
    let mut failure = "a lattice point found no face of the chart";
    let mut aim = chart.modulus;
    for _ in 0..LATTICE_FITS {
        let (n, k) = lattice_size(aim, faces);
        // A modulus so far from 1 that no lattice near the face count has it (a ring a
        // thousand times wider than high: one ring of more segments than faces asked).
        let out_of_reach = 2.0 * n as f64 * k as f64 > 2.0 * faces as f64;
        if out_of_reach {
            failure =
                "no lattice near the face count asked has Φ's modulus (one ring needs more faces)";
            break;
        }
        if fitted.as_ref().is_some_and(|f| (f.1, f.2) == (n, k)) {
            break;
        }
        let Some(lattice) = lattice_on(&isotropic.mesh, &topology, &chart, &surface, n, k) else {
            break;
        };
        let lattice_topology = Topology::new(lattice.positions.len(), &lattice.triangles)?;
        let Some(seen) = annulus_modulus(Some(&lattice.positions), &lattice_topology) else {
            failure = "the harmonic function on the lattice did not converge";
            break;
        };
        let misfit =
            |f: &(TriMesh, usize, usize, f64)| (lattice_modulus(f.1, f.2) / f.3 - 1.0).abs();
        let candidate = (lattice, n, k, seen);
        if fitted
            .as_ref()
            .is_none_or(|f| misfit(&candidate) < misfit(f))
        {
            fitted = Some(candidate);
        }
        aim = seen;
    }
    let Some((lattice, segments, rings, seen)) = fitted else {
        return keep(isotropic, strategy, Some(report), failure);
    };
    report.segments = segments;
    report.rings = rings;
    report.modulus_phi_on_lattice = seen;
    report.lattice_modulus = lattice_modulus(segments, rings);
    report.lattice_mismatch = report.lattice_modulus / seen - 1.0;
    report.edge_spread = edge_spread(&lattice);
    let lattice_topology = Topology::new(lattice.positions.len(), &lattice.triangles)?;
    let quality = crate::MeshQuality {
        folded_faces: folded_faces(&lattice, &surface),
        ..mesh_quality(&lattice, &lattice_topology)
    };
    let misfit = if quality.folded_faces > 0 {
        Some(format!(
            "{} faces of the lattice turn over against Φ",
            quality.folded_faces
        ))
    } else if quality.is_degenerate()
        || quality.faces_below_15 > isotropic.report.quality.faces_below_15
    {
        Some(format!(
            "{} faces of the lattice below 15° (smallest {:.1}°)",
            quality.faces_below_15, quality.min_angle_deg
        ))
    } else if report.edge_spread > MAX_EDGE_SPREAD {
        Some(format!(
            "Φ's conformal factor grades the lattice's edges by {:.1}× (95th over 5th percentile; at most {MAX_EDGE_SPREAD} for strategy \"auto\")",
            report.edge_spread
        ))
    } else {
        None
    };
    if let Some(why) = misfit
        && strategy == Strategy::Auto
    {
        return keep(isotropic, strategy, Some(report), &why);
    }
    report.lattice = true;
    let r = &mut isotropic.report;
    r.output = crate::TopologySummary::of(&lattice_topology);
    r.quality = quality;
    r.annulus = Some(report);
    isotropic.mesh = lattice;
    Ok(isotropic)
}

/// The mesh without the vertices no face uses (they are not part of Φ).
fn used_part(mesh: &TriMesh) -> TriMesh {
    let mut index = vec![u32::MAX; mesh.positions.len()];
    let mut positions = Vec::new();
    let triangles = mesh
        .triangles
        .iter()
        .map(|t| {
            t.map(|v| {
                if index[v as usize] == u32::MAX {
                    index[v as usize] = positions.len() as u32;
                    positions.push(mesh.positions[v as usize]);
                }
                index[v as usize]
            })
        })
        .collect();
    TriMesh::new(positions, triangles)
}

/// The isotropic remesh kept, with the report saying why.
fn keep(
    mut isotropic: Remeshed,
    strategy: Strategy,
    report: Option<AnnulusReport>,
    why: &str,
) -> Result<Remeshed, RemeshError> {
    if strategy == Strategy::Annulus {
        return Err(RemeshError::BadOption(format!(
            "strategy \"annulus\": {why}"
        )));
    }
    isotropic.report.annulus = report.map(|r| AnnulusReport {
        reason: Some(why.to_string()),
        ..r
    });
    Ok(isotropic)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a straight tube the chart is the cylinder's own coordinates: height z/c and
    /// angle the polar angle over 2π, up to the discretization (measured: the two modulus
    /// estimates within 1e-3 of h/c on 48 segments).
    #[test]
    fn the_chart_of_a_tube_is_its_cylinder_coordinates() {
        let (p, t) = open_tube(1.0, 3.0, 48, 28);
        let topo = Topology::new(p.len(), &t).unwrap();
        let c = chart(&p, &topo).unwrap();
        let circumference = 2.0 * 48.0 * (std::f64::consts::PI / 48.0).sin();
        let m = 3.0 / circumference;
        assert!((c.modulus - m).abs() < 1e-3 * m, "{} vs {m}", c.modulus);
        assert!(
            (c.modulus_conjugate - m).abs() < 1e-3 * m,
            "{} vs {m}",
            c.modulus_conjugate
        );
        // Angles grow with the polar angle (one way or the other) by one period.
        for l in &c.loop_angles {
            assert!(((l[l.len() - 1] - l[0]).abs() - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn the_lattice_size_fits_the_modulus_better_than_one_ring() {
        for (m, faces) in [(0.4775, 2688), (0.318, 28_800), (1.5, 1000), (0.1, 500)] {
            let (n, k) = lattice_size(m, faces);
            let mismatch = (lattice_modulus(n, k) / m - 1.0).abs();
            // One ring more or less changes the modulus by 1/k; the choice among the
            // segment counts does far better than half of that.
            assert!(
                mismatch < 0.25 / k as f64,
                "{m} {faces}: {n} × {k}, {mismatch}"
            );
            let f = 2 * n * k;
            assert!(
                (f as f64 / faces as f64 - 1.0).abs() < 0.2,
                "{m} {faces}: {f} faces"
            );
        }
    }

    /// Moduli no lattice near the face count has (a ring far wider than high, a tube far
    /// longer than round) come back without overflow and far above the face count,
    /// which `apply` refuses (more than twice the faces).
    #[test]
    fn extreme_moduli_give_lattices_the_caller_refuses() {
        for m in [1e-9, 1e-300, 1e12, f64::MAX] {
            let (n, k) = lattice_size(m, 1000);
            assert!(n >= 3 && k >= 1);
            assert!(2.0 * n as f64 * k as f64 > 2000.0, "{m}: {n} × {k}");
        }
    }

    #[test]
    fn strategy_names_parse_to_their_variants() {
        for (name, s) in
            Strategy::NAMES
                .iter()
                .zip([Strategy::Auto, Strategy::Isotropic, Strategy::Annulus])
        {
            assert_eq!(Strategy::from_name(name).unwrap(), s);
        }
        assert!(Strategy::from_name("lattice").is_err());
    }
}
