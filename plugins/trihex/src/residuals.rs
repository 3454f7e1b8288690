//! The residual terms of the tri-hex optimization (paper §3 "Tri-hex meshes": (i)
//! non-planarity, (ii) irregularity; (iii), the deviation from the contact points, is
//! [`cpmesh_lsq::Targets`]), each with its exact Jacobian. Variables: three coordinates per tri-hex vertex (one per CP
//! edge), vertex e at 3e. Every residual is divided by the length scale L (the mean
//! tri-hex edge length), so all are dimensionless.

use cpmesh_fab::coplanarity;
use cpmesh_lsq::ResidualFamily;
use glam::DVec3;

#[inline]
fn point(x: &[f64], e: usize) -> DVec3 {
    DVec3::new(x[3 * e], x[3 * e + 1], x[3 * e + 2])
}

#[inline]
fn put(vars: &mut [usize], at: usize, e: usize) {
    for c in 0..3 {
        vars[at + c] = 3 * e + c;
    }
}

/// (i) Non-planarity: per four consecutive polygon vertices (a, b, c, d),
/// r = det[b − a, c − a, d − a] / L³. All consecutive quadruples of a polygon coplanar
/// (with no three consecutive vertices collinear) means the polygon is planar.
pub struct FourPointPlanarity<'a> {
    pub quads: &'a [[u32; 4]],
    pub scale: f64,
}

impl ResidualFamily for FourPointPlanarity<'_> {
    fn name(&self) -> &str {
        "planarity"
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
        for (slot, &e) in self.quads[b].iter().enumerate() {
            put(vars, 3 * slot, e as usize);
        }
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let p = self.quads[b].map(|e| point(x, e as usize));
        let (v, g) = coplanarity(p);
        let k = 1.0 / (self.scale * self.scale * self.scale);
        r[0] = v * k;
        if let Some(j) = jac {
            for slot in 0..4 {
                j[3 * slot..3 * slot + 3].copy_from_slice(&(g[slot] * k).to_array());
            }
        }
    }
}

/// Most vertices a polygon may have (the tri-hex refuses larger valences before).
pub const MAX_POLYGON: usize = 32;

/// (ii) Irregularity of the k-gons of one valence: the circumscribed sphere is taken
/// centred at the vertex centroid c (so the centre-of-mass condition holds by
/// construction) with the mean distance ρ̄ as radius; per vertex
/// r_i = (|x_i − c| − ρ̄) / L. Zero exactly for a polygon inscribed in a sphere centred at
/// its centroid (a planar one then lies on a circle about its centroid).
pub struct Irregularity<'a> {
    /// Vertices per polygon, 3 ..= [`MAX_POLYGON`].
    pub k: usize,
    /// k vertex ids per polygon.
    pub polygons: &'a [u32],
    pub scale: f64,
}

impl ResidualFamily for Irregularity<'_> {
    fn name(&self) -> &str {
        "irregularity"
    }
    fn len(&self) -> usize {
        self.polygons.len() / self.k
    }
    fn rows(&self) -> usize {
        self.k
    }
    fn arity(&self) -> usize {
        3 * self.k
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        for (slot, &e) in self.polygons[b * self.k..(b + 1) * self.k]
            .iter()
            .enumerate()
        {
            put(vars, 3 * slot, e as usize);
        }
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let k = self.k;
        let kf = k as f64;
        let ids = &self.polygons[b * k..(b + 1) * k];
        let mut lengths = [0.0; MAX_POLYGON];
        let mut units = [DVec3::ZERO; MAX_POLYGON];
        let c = ids.iter().map(|&e| point(x, e as usize)).sum::<DVec3>() / kf;
        let (mut mean, mut u_mean) = (0.0, DVec3::ZERO);
        for (i, &e) in ids.iter().enumerate() {
            let di = point(x, e as usize) - c;
            lengths[i] = di.length();
            units[i] = di / lengths[i];
            mean += lengths[i];
            u_mean += units[i];
        }
        mean /= kf;
        u_mean /= kf;
        let s = 1.0 / self.scale;
        for i in 0..k {
            r[i] = (lengths[i] - mean) * s;
        }
        if let Some(j) = jac {
            let cols = 3 * k;
            for i in 0..k {
                for m in 0..k {
                    let delta = if i == m { 1.0 } else { 0.0 };
                    let g = (units[i] * (delta - 1.0 / kf) - (units[m] - u_mean) / kf) * s;
                    j[i * cols + 3 * m..i * cols + 3 * m + 3].copy_from_slice(&g.to_array());
                }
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

    /// Seven points of a perturbed hexagon with centre.
    fn x() -> Vec<f64> {
        (0..7)
            .flat_map(|i| {
                let a = std::f64::consts::FRAC_PI_3 * i as f64;
                let z = 0.1 * ((3 * i) % 5) as f64 - 0.2;
                [a.cos() + 0.05 * i as f64, a.sin(), z]
            })
            .collect()
    }

    #[test]
    fn jacobians_match_differences() {
        let x = x();
        let quads = [[0, 1, 2, 3], [3, 4, 5, 0], [2, 6, 4, 1]];
        let mut p = FourPointPlanarity {
            quads: &quads,
            scale: 0.9,
        };
        assert!(check_jacobian(&mut p, &x, 1e-6) < FD_BOUND);
        let hexagons = [0, 1, 2, 3, 4, 5, 6, 5, 4, 3, 2, 1];
        let mut r = Irregularity {
            k: 6,
            polygons: &hexagons,
            scale: 0.9,
        };
        assert!(check_jacobian(&mut r, &x, 1e-6) < FD_BOUND);
        let squares = [0, 1, 2, 3];
        let mut r4 = Irregularity {
            k: 4,
            polygons: &squares,
            scale: 1.3,
        };
        assert!(check_jacobian(&mut r4, &x, 1e-6) < FD_BOUND);
    }

    #[test]
    fn a_regular_hexagon_is_regular() {
        let x: Vec<f64> = (0..6)
            .flat_map(|i| {
                let a = std::f64::consts::FRAC_PI_3 * i as f64;
                [a.cos(), a.sin(), 0.0]
            })
            .collect();
        let hex = [0, 1, 2, 3, 4, 5];
        let r = Irregularity {
            k: 6,
            polygons: &hex,
            scale: 1.0,
        };
        let mut out = [1.0; 6];
        r.evaluate(0, &x, &mut out, None);
        assert!(out.iter().all(|v| v.abs() < 1e-15), "{out:?}");
    }
}
