//! The residual families of the almost-rhombic solve. Variables are laid out per vertex
//! as (x, y, z, r): vertex i's position at `4i..4i+3`, its sphere radius at `4i + 3`.
//!
//! The sphere-contact term f_bp (`r_i + r_j − l_ij` per edge), the proximity term
//! f_prox and the boundary term f_prox∂ are the CP solver's own
//! ([`cpmesh_cp::residuals`], with stride 4); this module adds the beauty term.

use cpmesh_lsq::ResidualFamily;

/// Stride of the variable layout: (x, y, z, r) per vertex.
pub const STRIDE: usize = 4;

/// The beauty term: per edge ij, r = r_i − r_j, so that neighbouring spheres have
/// similar radii. It cannot vanish (it would make every quad a rhombus), so it only
/// chooses among the meshes the other terms allow and is faded out before the end
/// (see [`crate::solve`]).
pub struct RadiusJumpTerm {
    pub edges: Vec<[u32; 2]>,
}

impl ResidualFamily for RadiusJumpTerm {
    fn name(&self) -> &str {
        "beauty"
    }
    fn len(&self) -> usize {
        self.edges.len()
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        2
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        let [i, j] = self.edges[b].map(|v| v as usize);
        vars[0] = STRIDE * i + 3;
        vars[1] = STRIDE * j + 3;
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let [i, j] = self.edges[b].map(|v| v as usize);
        r[0] = x[STRIDE * i + 3] - x[STRIDE * j + 3];
        if let Some(jac) = jac {
            jac[0] = 1.0;
            jac[1] = -1.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpmesh_cp::residuals::{BoundaryTerm, BpEdgeTerm, ProximityTerm};
    use cpmesh_lsq::check_jacobian;
    use cpmesh_surface::ReferenceSurface;
    use cpmesh_surface::analytic::{Domain, Height, HeightField};
    use std::sync::Arc;

    /// (x, y, z, r) of a 2 × 2-quad patch (9 vertices) near a saddle, with radii about
    /// half an edge, deterministically jittered so no derivative is special.
    fn patch_x() -> Vec<f64> {
        let mut x = Vec::new();
        for j in 0..3 {
            for i in 0..3 {
                let k = (3 * j + i) as f64;
                let (u, v) = (i as f64 + 0.13 * (k * 1.7).sin(), j as f64 + 0.11 * k.cos());
                x.extend([
                    u,
                    v,
                    0.1 * (u * u - v * v) + 0.05 * k.sin(),
                    0.5 + 0.07 * k.cos(),
                ]);
            }
        }
        x
    }

    const EDGES: [[u32; 2]; 12] = [
        [0, 1],
        [1, 2],
        [3, 4],
        [4, 5],
        [6, 7],
        [7, 8],
        [0, 3],
        [3, 6],
        [1, 4],
        [4, 7],
        [2, 5],
        [5, 8],
    ];

    // Central differences with h ~ 1e-6 on O(1) data have truncation + rounding error
    // around 1e-9; a wrong Jacobian entry is off by O(1). (As in crates/cp.)
    const FD_BOUND: f64 = 1e-6;

    #[test]
    fn beauty_jacobian() {
        let mut t = RadiusJumpTerm {
            edges: EDGES.to_vec(),
        };
        assert!(check_jacobian(&mut t, &patch_x(), 1e-6) < FD_BOUND);
    }

    /// The CP solver's terms in this stage's layout (stride 4, radii interleaved): the
    /// Jacobians must still only touch positions (f_prox, f_prox∂) and both radii (f_bp).
    #[test]
    fn reused_terms_in_the_stride_4_layout() {
        let x = patch_x();
        let mut bp = BpEdgeTerm {
            edges: EDGES.to_vec(),
        };
        assert!(check_jacobian(&mut bp, &x, 1e-6) < FD_BOUND);
        let s: Arc<dyn ReferenceSurface> = Arc::new(HeightField::new(
            Height::Saddle { curvature: 0.2 },
            Domain::Rectangle {
                half_x: 1.5,
                half_y: 1.5,
            },
        ));
        let mut p = ProximityTerm::new((0..9).collect(), STRIDE, s.clone());
        assert!(check_jacobian(&mut p, &x, 1e-6) < FD_BOUND);
        let mut b = BoundaryTerm::new(vec![0, 1, 2, 3, 5, 6, 7, 8], STRIDE, s);
        assert!(check_jacobian(&mut b, &x, 1e-6) < FD_BOUND);
    }

    /// With radii unknown, the alternating sum of f_bp over a quad's edges is the quad
    /// condition l12 − l23 + l34 − l41 (the radii cancel): f_bp = 0 implies it.
    #[test]
    fn bp_residuals_sum_to_the_quad_condition() {
        let x = patch_x();
        let bp = BpEdgeTerm {
            edges: vec![[0, 1], [1, 4], [4, 3], [3, 0]],
        };
        let mut r = [0.0];
        let mut sum = 0.0;
        for (b, sign) in [1.0, -1.0, 1.0, -1.0].into_iter().enumerate() {
            bp.evaluate(b, &x, &mut r, None);
            sum += sign * r[0];
        }
        let p = |i: usize| glam::DVec3::new(x[4 * i], x[4 * i + 1], x[4 * i + 2]);
        let l = |a: usize, b: usize| (p(a) - p(b)).length();
        let quad = l(0, 1) - l(1, 4) + l(4, 3) - l(3, 0);
        // Four O(1) lengths and radii summed: a few ulps.
        assert!((sum - quad).abs() < 1e-14, "{sum} vs {quad}");
    }
}
