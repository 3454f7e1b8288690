//! Mesh-shaped test problems: a regular triangular lattice (valence 6) in the plane z = 0.
//! The unperturbed lattice is an exact zero of every residual below, so solves from a
//! perturbed start are zero-residual problems (Gauss-Newton converges quadratically).
//!
//! - "bp" (4 unknowns x, y, z, r per vertex): per edge |p_i - p_j| - r_i - r_j (1 × 8),
//!   per vertex z_i (1 × 3, only x, y, z), like the paper's f_bp + proximity.
//! - "cp" (3 unknowns per vertex): per interior edge with opposite vertices k, l the
//!   Ptolemy-like |p_i p_k| |p_j p_l| - |p_i p_l| |p_j p_k| (1 × 12), plus per vertex z_i
//!   and per edge |p_i - p_j| - L (so the lattice is isolated up to rigid motions):
//!   couples the two vertices opposite each edge, like f_cp.
#![allow(dead_code)]

use cpmesh_lsq::ResidualFamily;

pub struct Lattice {
    pub nx: usize,
    pub ny: usize,
    pub spacing: f64,
    pub pos: Vec<[f64; 3]>,
    pub edges: Vec<[usize; 2]>,
    /// Interior edges with their two opposite vertices: [i, j, k, l].
    pub quads: Vec<[usize; 4]>,
}

impl Lattice {
    pub fn new(nx: usize, ny: usize) -> Self {
        let spacing = 1.0;
        let id = |i: usize, j: usize| j * nx + i;
        let mut pos = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                let x = (i as f64 + 0.5 * (j % 2) as f64) * spacing;
                let y = j as f64 * spacing * 3f64.sqrt() / 2.0;
                pos.push([x, y, 0.0]);
            }
        }
        // Triangles of a row-offset lattice.
        let mut tris = Vec::new();
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                if j % 2 == 0 {
                    tris.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
                    tris.push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
                } else {
                    tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                    tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
                }
            }
        }
        let mut map: std::collections::BTreeMap<[usize; 2], Vec<usize>> = Default::default();
        for t in &tris {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                let key = [a.min(b), a.max(b)];
                map.entry(key).or_default().push(t[(e + 2) % 3]);
            }
        }
        let mut edges = Vec::new();
        let mut quads = Vec::new();
        for (k, opp) in &map {
            edges.push(*k);
            if opp.len() == 2 {
                quads.push([k[0], k[1], opp[0], opp[1]]);
            }
        }
        Lattice {
            nx,
            ny,
            spacing,
            pos,
            edges,
            quads,
        }
    }

    pub fn n_vertices(&self) -> usize {
        self.pos.len()
    }

    /// Start vector: lattice positions (and radii spacing/2 for `unknowns == 4`)
    /// perturbed by `amp` (deterministic pseudo-random).
    pub fn start(&self, unknowns: usize, amp: f64, seed: u64) -> Vec<f64> {
        let mut rng = Rng(seed);
        let mut x = Vec::with_capacity(self.n_vertices() * unknowns);
        for p in &self.pos {
            for c in p {
                x.push(c + amp * rng.symmetric());
            }
            if unknowns == 4 {
                x.push(0.5 * self.spacing + amp * rng.symmetric());
            }
        }
        x
    }
}

pub use cpmesh_rng::SplitMix64 as Rng;

fn sub(a: &[f64], b: &[f64]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn len3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// |p_i - p_j| - r_i - r_j over edges, 4 unknowns per vertex.
pub struct EdgeBp {
    pub edges: Vec<[usize; 2]>,
}
impl ResidualFamily for EdgeBp {
    fn name(&self) -> &str {
        "edge_bp"
    }
    fn len(&self) -> usize {
        self.edges.len()
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        8
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        let [i, j] = self.edges[b];
        for k in 0..4 {
            vars[k] = 4 * i + k;
            vars[4 + k] = 4 * j + k;
        }
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let [i, j] = self.edges[b];
        let d = sub(&x[4 * i..4 * i + 3], &x[4 * j..4 * j + 3]);
        let l = len3(d);
        r[0] = l - x[4 * i + 3] - x[4 * j + 3];
        if let Some(jac) = jac {
            for k in 0..3 {
                jac[k] = d[k] / l;
                jac[4 + k] = -d[k] / l;
            }
            jac[3] = -1.0;
            jac[7] = -1.0;
        }
    }
}

/// z_i (distance to the plane z = 0) per vertex; `stride` unknowns per vertex.
pub struct VertexPlane {
    pub n: usize,
    pub stride: usize,
}
impl ResidualFamily for VertexPlane {
    fn name(&self) -> &str {
        "vertex_plane"
    }
    fn len(&self) -> usize {
        self.n
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        3
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        for k in 0..3 {
            vars[k] = self.stride * b + k;
        }
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        r[0] = x[self.stride * b + 2];
        if let Some(jac) = jac {
            jac.copy_from_slice(&[0.0, 0.0, 1.0]);
        }
    }
}

/// |p_i - p_j| - L per edge, 3 unknowns per vertex.
pub struct EdgeLength {
    pub edges: Vec<[usize; 2]>,
    pub length: f64,
}
impl ResidualFamily for EdgeLength {
    fn name(&self) -> &str {
        "edge_length"
    }
    fn len(&self) -> usize {
        self.edges.len()
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        6
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        let [i, j] = self.edges[b];
        for k in 0..3 {
            vars[k] = 3 * i + k;
            vars[3 + k] = 3 * j + k;
        }
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let [i, j] = self.edges[b];
        let d = sub(&x[3 * i..3 * i + 3], &x[3 * j..3 * j + 3]);
        let l = len3(d);
        r[0] = l - self.length;
        if let Some(jac) = jac {
            for k in 0..3 {
                jac[k] = d[k] / l;
                jac[3 + k] = -d[k] / l;
            }
        }
    }
}

/// |p_i p_k| |p_j p_l| - |p_i p_l| |p_j p_k| per interior edge [i, j, k, l].
pub struct QuadCp {
    pub quads: Vec<[usize; 4]>,
}
impl ResidualFamily for QuadCp {
    fn name(&self) -> &str {
        "quad_cp"
    }
    fn len(&self) -> usize {
        self.quads.len()
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        12
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        for (s, &v) in self.quads[b].iter().enumerate() {
            for k in 0..3 {
                vars[3 * s + k] = 3 * v + k;
            }
        }
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let q = self.quads[b];
        let p = |s: usize| &x[3 * q[s]..3 * q[s] + 3];
        // Slots: 0 = i, 1 = j, 2 = k, 3 = l.
        let pairs = [(0, 2), (1, 3), (0, 3), (1, 2)];
        let mut d = [[0.0; 3]; 4];
        let mut l = [0.0; 4];
        for (m, &(a, c)) in pairs.iter().enumerate() {
            d[m] = sub(p(a), p(c));
            l[m] = len3(d[m]);
        }
        r[0] = l[0] * l[1] - l[2] * l[3];
        if let Some(jac) = jac {
            jac.fill(0.0);
            // d(l_m)/d(p_a) = d_m / l_m, d/d(p_c) = -d_m / l_m; coefficient of l_m.
            let coef = [l[1], l[0], -l[3], -l[2]];
            for (m, &(a, c)) in pairs.iter().enumerate() {
                for k in 0..3 {
                    let g = coef[m] * d[m][k] / l[m];
                    jac[3 * a + k] += g;
                    jac[3 * c + k] -= g;
                }
            }
        }
    }
}

/// Boundary vertices kept on the lattice's rectangular outline: n·(x, y) - c per boundary
/// vertex (n the outward axis of its side), like a boundary-curve proximity term.
pub struct BoundaryLine {
    pub verts: Vec<usize>,
    pub normal: Vec<[f64; 2]>,
    pub target: Vec<f64>,
    pub stride: usize,
}
impl BoundaryLine {
    pub fn new(l: &Lattice, stride: usize) -> Self {
        let (mut verts, mut normal, mut target) = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..l.ny {
            for i in 0..l.nx {
                let n = if j == 0 || j == l.ny - 1 {
                    [0.0, 1.0]
                } else if i == 0 || i == l.nx - 1 {
                    [1.0, 0.0]
                } else {
                    continue;
                };
                let v = j * l.nx + i;
                verts.push(v);
                target.push(n[0] * l.pos[v][0] + n[1] * l.pos[v][1]);
                normal.push(n);
            }
        }
        BoundaryLine {
            verts,
            normal,
            target,
            stride,
        }
    }
}
impl ResidualFamily for BoundaryLine {
    fn name(&self) -> &str {
        "boundary_line"
    }
    fn len(&self) -> usize {
        self.verts.len()
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        2
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        vars[0] = self.stride * self.verts[b];
        vars[1] = self.stride * self.verts[b] + 1;
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let v = self.stride * self.verts[b];
        let n = self.normal[b];
        r[0] = n[0] * x[v] + n[1] * x[v + 1] - self.target[b];
        if let Some(jac) = jac {
            jac.copy_from_slice(&n);
        }
    }
}
