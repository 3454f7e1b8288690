//! The residual terms of the CP functional (paper eq. 3–5), each with its exact
//! Jacobian. Variables are laid out per vertex: (x, y, z) for f_cp, (x, y, z, r) for f_bp,
//! so vertex i starts at `stride * i`.

use cpmesh_lsq::ResidualFamily;
use cpmesh_surface::ReferenceSurface;
use glam::DVec3;
use rayon::prelude::*;
use std::sync::Arc;

#[inline]
pub(crate) fn vertex(x: &[f64], stride: usize, i: usize) -> DVec3 {
    DVec3::new(x[stride * i], x[stride * i + 1], x[stride * i + 2])
}

#[inline]
fn put_vertex_vars(vars: &mut [usize], at: usize, stride: usize, i: usize) {
    for c in 0..3 {
        vars[at + c] = stride * i + c;
    }
}

/// Unit vector from b to a and |a − b|: the gradient of l_ab with respect to a.
#[inline]
fn length_and_gradient(a: DVec3, b: DVec3) -> (f64, DVec3) {
    let d = a - b;
    let l = d.length();
    (l, d / l)
}

/// f_cp (eq. 4): per interior edge ij with opposite vertices k (face ijk) and m (face jim),
/// r = l_ik + l_jm − l_jk − l_im.
pub struct CpEdgeTerm {
    /// (i, j, k, m) per interior edge.
    pub quads: Vec<[u32; 4]>,
}

impl ResidualFamily for CpEdgeTerm {
    fn name(&self) -> &str {
        "f_cp"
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
        for (slot, &v) in self.quads[b].iter().enumerate() {
            put_vertex_vars(vars, 3 * slot, 3, v as usize);
        }
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let [i, j, k, m] = self.quads[b].map(|v| vertex(x, 3, v as usize));
        let (lik, gik) = length_and_gradient(i, k);
        let (ljm, gjm) = length_and_gradient(j, m);
        let (ljk, gjk) = length_and_gradient(j, k);
        let (lim, gim) = length_and_gradient(i, m);
        r[0] = lik + ljm - ljk - lim;
        if let Some(jac) = jac {
            let blocks = [gik - gim, gjm - gjk, -gik + gjk, -gjm + gim];
            for (slot, g) in blocks.iter().enumerate() {
                jac[3 * slot..3 * slot + 3].copy_from_slice(&g.to_array());
            }
        }
    }
}

/// f_bp (eq. 5): per edge ij, r = |v_i − v_j| − r_i − r_j, radii as unknowns.
pub struct BpEdgeTerm {
    pub edges: Vec<[u32; 2]>,
}

impl ResidualFamily for BpEdgeTerm {
    fn name(&self) -> &str {
        "f_bp"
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
        let [i, j] = self.edges[b].map(|v| v as usize);
        put_vertex_vars(vars, 0, 4, i);
        put_vertex_vars(vars, 3, 4, j);
        vars[6] = 4 * i + 3;
        vars[7] = 4 * j + 3;
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let [i, j] = self.edges[b].map(|v| v as usize);
        let (l, g) = length_and_gradient(vertex(x, 4, i), vertex(x, 4, j));
        r[0] = l - x[4 * i + 3] - x[4 * j + 3];
        if let Some(jac) = jac {
            jac[0..3].copy_from_slice(&g.to_array());
            jac[3..6].copy_from_slice(&(-g).to_array());
            jac[6] = -1.0;
            jac[7] = -1.0;
        }
    }
}

/// f_prox: per vertex, the signed distance to the tangent plane of Φ at the closest
/// point, n·(v − π(v)); with `distance_at_ridges`, n is the direction in which the
/// distance grows (the normal inside a face; see [`ReferenceSurface::project_distance`]).
/// The foot point and normal are re-projected in `prepare` (every new point the engine
/// visits) and held constant in the Jacobian, as in the paper.
///
/// With a `dead_zone` t > 0 the residual is one-sided: zero within distance t of Φ,
/// d − t·sign(d) beyond. Any mesh inside the band satisfies it exactly, so a solve can
/// end at an exact CP mesh with this term in the functional (see [`Self::band`]).
pub struct ProximityTerm {
    pub vertices: Vec<u32>,
    pub stride: usize,
    pub surface: Arc<dyn ReferenceSurface>,
    /// (foot point, normal) per entry of `vertices`.
    pub planes: Vec<(DVec3, DVec3)>,
    /// n from [`ReferenceSurface::project_distance`] (the distance itself at Φ's ridges)
    /// instead of the normal of the face under the foot point (the default).
    pub distance_at_ridges: bool,
    /// Distance from Φ (model units) within which the residual is zero.
    pub dead_zone: f64,
}

impl ProximityTerm {
    pub fn new(vertices: Vec<u32>, stride: usize, surface: Arc<dyn ReferenceSurface>) -> Self {
        let planes = vec![(DVec3::ZERO, DVec3::Z); vertices.len()];
        Self {
            vertices,
            stride,
            surface,
            planes,
            distance_at_ridges: false,
            dead_zone: 0.0,
        }
    }

    /// The band |d| ≤ `half_width` around Φ as a one-sided term: it pulls back only the
    /// vertices beyond it, measuring the distance itself (also at Φ's ridges).
    pub fn band(
        vertices: Vec<u32>,
        stride: usize,
        surface: Arc<dyn ReferenceSurface>,
        half_width: f64,
    ) -> Self {
        Self {
            distance_at_ridges: true,
            dead_zone: half_width,
            ..Self::new(vertices, stride, surface)
        }
    }
}

impl ResidualFamily for ProximityTerm {
    fn name(&self) -> &str {
        if self.dead_zone > 0.0 {
            "f_prox band"
        } else {
            "f_prox"
        }
    }
    fn len(&self) -> usize {
        self.vertices.len()
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        3
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        put_vertex_vars(vars, 0, self.stride, self.vertices[b] as usize);
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let (p, n) = self.planes[b];
        let d = n.dot(vertex(x, self.stride, self.vertices[b] as usize) - p);
        // Without a band every vertex counts, also one exactly on Φ (d = 0).
        let beyond = self.dead_zone == 0.0 || d.abs() > self.dead_zone;
        r[0] = if beyond {
            d - self.dead_zone.copysign(d)
        } else {
            0.0
        };
        if let Some(jac) = jac {
            let g = if beyond { n } else { DVec3::ZERO };
            jac.copy_from_slice(&g.to_array());
        }
    }
    fn prepare(&mut self, x: &[f64]) {
        let (stride, surface) = (self.stride, &self.surface);
        let distance_at_ridges = self.distance_at_ridges;
        self.planes = self
            .vertices
            .par_iter()
            .map(|&v| {
                let at = vertex(x, stride, v as usize);
                let pr = if distance_at_ridges {
                    surface.project_distance(at)
                } else {
                    surface.project(at)
                };
                (pr.point, pr.normal)
            })
            .collect();
    }
}

/// f_prox∂: per boundary vertex, the component of v − p̃(v) orthogonal to the boundary
/// tangent T at the closest boundary point (two rows, in a basis of T⊥).
pub struct BoundaryTerm {
    pub vertices: Vec<u32>,
    pub stride: usize,
    pub surface: Arc<dyn ReferenceSurface>,
    /// (closest boundary point, basis a, basis b of T⊥).
    pub lines: Vec<(DVec3, DVec3, DVec3)>,
}

impl BoundaryTerm {
    pub fn new(vertices: Vec<u32>, stride: usize, surface: Arc<dyn ReferenceSurface>) -> Self {
        let lines = vec![(DVec3::ZERO, DVec3::X, DVec3::Y); vertices.len()];
        Self {
            vertices,
            stride,
            surface,
            lines,
        }
    }
}

impl ResidualFamily for BoundaryTerm {
    fn name(&self) -> &str {
        "f_prox_boundary"
    }
    fn len(&self) -> usize {
        self.vertices.len()
    }
    fn rows(&self) -> usize {
        2
    }
    fn arity(&self) -> usize {
        3
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        put_vertex_vars(vars, 0, self.stride, self.vertices[b] as usize);
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let (p, a, c) = self.lines[b];
        let d = vertex(x, self.stride, self.vertices[b] as usize) - p;
        r[0] = a.dot(d);
        r[1] = c.dot(d);
        if let Some(jac) = jac {
            jac[0..3].copy_from_slice(&a.to_array());
            jac[3..6].copy_from_slice(&c.to_array());
        }
    }
    fn prepare(&mut self, x: &[f64]) {
        let (stride, surface) = (self.stride, &self.surface);
        self.lines = self
            .vertices
            .par_iter()
            .map(|&v| {
                let p = vertex(x, stride, v as usize);
                match surface.project_boundary(p) {
                    Some(bp) => {
                        let (a, c) = bp.tangent.any_orthonormal_pair();
                        (bp.point, a, c)
                    }
                    // A closed reference has no boundary: the term is inert.
                    None => (p, DVec3::ZERO, DVec3::ZERO),
                }
            })
            .collect();
    }
}

/// A fading fairness term for far-off starts: per edge ij,
/// r = (v_i − a_i) − (v_j − a_j) with anchors a (positions at the start of a round), i.e.
/// the displacement field is kept smooth, which forbids the huge tangential steps a plain
/// Gauss-Newton takes on badly shaped meshes. Its weight fades to zero over rounds.
pub struct DisplacementSmoothness {
    pub edges: Vec<[u32; 2]>,
    pub stride: usize,
    pub anchors: Vec<DVec3>,
}

impl ResidualFamily for DisplacementSmoothness {
    fn name(&self) -> &str {
        "fairness"
    }
    fn len(&self) -> usize {
        self.edges.len()
    }
    fn rows(&self) -> usize {
        3
    }
    fn arity(&self) -> usize {
        6
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        let [i, j] = self.edges[b].map(|v| v as usize);
        put_vertex_vars(vars, 0, self.stride, i);
        put_vertex_vars(vars, 3, self.stride, j);
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let [i, j] = self.edges[b].map(|v| v as usize);
        let d = (vertex(x, self.stride, i) - self.anchors[i])
            - (vertex(x, self.stride, j) - self.anchors[j]);
        r.copy_from_slice(&d.to_array());
        if let Some(jac) = jac {
            jac.fill(0.0);
            for c in 0..3 {
                jac[c * 6 + c] = 1.0;
                jac[c * 6 + 3 + c] = -1.0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpmesh_lsq::check_jacobian;
    use cpmesh_surface::analytic::{Domain, Height, HeightField};
    use cpmesh_surface::demo::SplitMix;

    fn random_x(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = SplitMix(seed);
        (0..n).map(|_| 3.0 * rng.symmetric()).collect()
    }

    // Central differences with h ~ 1e-6 on O(1) data have truncation + rounding error
    // around 1e-9; a wrong Jacobian entry is off by O(1).
    const FD_BOUND: f64 = 1e-6;

    #[test]
    fn cp_edge_jacobian() {
        let mut t = CpEdgeTerm {
            quads: vec![[0, 1, 2, 3], [1, 4, 3, 0]],
        };
        assert!(check_jacobian(&mut t, &random_x(15, 1), 1e-6) < FD_BOUND);
    }

    #[test]
    fn bp_edge_jacobian() {
        let mut t = BpEdgeTerm {
            edges: vec![[0, 1], [1, 2], [2, 0]],
        };
        assert!(check_jacobian(&mut t, &random_x(12, 2), 1e-6) < FD_BOUND);
    }

    #[test]
    fn proximity_and_boundary_jacobians() {
        let s: Arc<dyn ReferenceSurface> = Arc::new(HeightField::new(
            Height::Bump {
                amplitude: 2.0,
                width: 3.0,
            },
            Domain::Disk { radius: 2.0 },
        ));
        let x = random_x(12, 3);
        let mut p = ProximityTerm::new(vec![0, 1, 2, 3], 3, s.clone());
        p.prepare(&x);
        assert!(check_jacobian(&mut p, &x, 1e-6) < FD_BOUND);
        // The band's residual has a kink at |d| = t; random points are not on it.
        let mut band = ProximityTerm::band(vec![0, 1, 2, 3], 3, s.clone(), 0.5);
        band.prepare(&x);
        assert!(check_jacobian(&mut band, &x, 1e-6) < FD_BOUND);
        let inside = (0..4)
            .filter(|&b| {
                let mut r = [1.0];
                band.evaluate(b, &x, &mut r, None);
                r[0] == 0.0
            })
            .count();
        assert!(
            (1..4).contains(&inside),
            "the check must see both sides of the band"
        );
        let mut b = BoundaryTerm::new(vec![1, 3], 3, s);
        b.prepare(&x);
        assert!(check_jacobian(&mut b, &x, 1e-6) < FD_BOUND);
        let mut f = DisplacementSmoothness {
            edges: vec![[0, 1], [2, 3]],
            stride: 3,
            anchors: vec![DVec3::ONE; 4],
        };
        assert!(check_jacobian(&mut f, &x, 1e-6) < FD_BOUND);
    }
}
