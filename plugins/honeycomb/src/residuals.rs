//! The residual terms of the honeycomb optimization, each with its exact Jacobian.
//!
//! Variables: three coordinates per apex at 3 d, then one slide s_f per CP face (the
//! node is p_f = c_f + s_f n_f, on the face's incircle axis) at `node_base + f`. The
//! apexes come first because no two of them share a residual: the solver eliminates
//! them first ([`cpmesh_lsq::Ordering::EliminateFirst`]).
//! Every residual is divided by the length scale L (the mean hex-dual edge length), so
//! all are dimensionless and weights compare across meshes of any size. The fair terms
//! (apexes to their targets, slides to 0) are [`cpmesh_lsq::Targets`].

use cpmesh_fab::coplanarity;
use cpmesh_lsq::ResidualFamily;
use glam::DVec3;

/// Where the variables live and what the nodes' axes are.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// Incircle centres c_f (node points at slide 0).
    pub centres: &'a [DVec3],
    /// Unit incircle axes n_f.
    pub axes: &'a [DVec3],
    /// Index of the first node slide (= 3 × number of dual faces; apexes come first).
    pub node_base: usize,
    /// Length scale L.
    pub scale: f64,
}

impl Frame<'_> {
    pub fn node(&self, x: &[f64], f: usize) -> DVec3 {
        self.centres[f] + x[self.node_base + f] * self.axes[f]
    }
    pub fn apex(&self, x: &[f64], d: usize) -> DVec3 {
        let i = 3 * d;
        DVec3::new(x[i], x[i + 1], x[i + 2])
    }
}

/// Planarity of a quad (apex a, nodes p1, p2, p3):
/// r = det[p1 − a, p2 − a, p3 − a] / L³ (six times the tetrahedron's volume). Near a
/// planar quad this is the distance between its diagonals times the sine of their angle
/// times their lengths over L³.
pub struct QuadPlanarity<'a> {
    pub frame: Frame<'a>,
    /// (dual face, node faces f1, f2, f3) per quad.
    pub quads: &'a [[u32; 4]],
}

impl ResidualFamily for QuadPlanarity<'_> {
    fn name(&self) -> &str {
        "quad_planarity"
    }
    fn len(&self) -> usize {
        self.quads.len()
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        6
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        let [d, f1, f2, f3] = self.quads[b].map(|v| v as usize);
        let a = 3 * d;
        let n = self.frame.node_base;
        vars.copy_from_slice(&[a, a + 1, a + 2, n + f1, n + f2, n + f3]);
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let [d, f1, f2, f3] = self.quads[b].map(|v| v as usize);
        let fr = &self.frame;
        let p = [
            fr.apex(x, d),
            fr.node(x, f1),
            fr.node(x, f2),
            fr.node(x, f3),
        ];
        let (v, g) = coplanarity(p);
        let k = 1.0 / (fr.scale * fr.scale * fr.scale);
        r[0] = v * k;
        if let Some(j) = jac {
            j[0..3].copy_from_slice(&(g[0] * k).to_array());
            for (slot, f) in [f1, f2, f3].into_iter().enumerate() {
                j[3 + slot] = g[1 + slot].dot(fr.axes[f]) * k;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpmesh_lsq::check_jacobian;

    // Central differences with h ~ 1e-6 on O(1) data: truncation + rounding ~1e-9; a
    // wrong Jacobian entry is off by O(1).
    const FD_BOUND: f64 = 1e-6;

    fn data() -> (Vec<DVec3>, Vec<DVec3>, Vec<f64>) {
        let centres = vec![
            DVec3::new(1.0, 0.1, 0.2),
            DVec3::new(0.4, 0.9, -0.1),
            DVec3::new(-0.6, 0.7, 0.3),
            DVec3::new(-0.9, -0.2, 0.1),
        ];
        let axes = vec![
            DVec3::new(0.1, 0.2, 1.0).normalize(),
            DVec3::new(-0.2, 0.1, 1.0).normalize(),
            DVec3::new(0.3, -0.1, 1.0).normalize(),
            DVec3::Z,
        ];
        // Two apexes, then the slides of the 4 faces.
        let x = vec![0.1, 0.0, 0.4, -0.2, 0.3, 0.2, 0.1, -0.2, 0.05, 0.3];
        (centres, axes, x)
    }

    #[test]
    fn jacobians_match_differences() {
        let (centres, axes, x) = data();
        let frame = Frame {
            centres: &centres,
            axes: &axes,
            node_base: 6,
            scale: 0.8,
        };
        let quads = [[0, 0, 1, 2], [1, 2, 3, 0]];
        let mut q = QuadPlanarity {
            frame,
            quads: &quads,
        };
        assert!(check_jacobian(&mut q, &x, 1e-6) < FD_BOUND);
    }

    #[test]
    fn a_planar_quad_has_zero_residual() {
        // Nodes at slide 0 and an apex all in the plane z = 0.
        let centres = [DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y];
        let axes = [DVec3::Z; 3];
        let x = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let frame = Frame {
            centres: &centres,
            axes: &axes,
            node_base: 3,
            scale: 1.0,
        };
        let quads = [[0, 0, 1, 2]];
        let q = QuadPlanarity {
            frame,
            quads: &quads,
        };
        let mut r = [1.0];
        q.evaluate(0, &x, &mut r, None);
        assert_eq!(r[0], 0.0);
    }
}
