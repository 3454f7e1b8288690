//! The geometry of a node that decides whether two nodes can be made alike (paper
//! Fig. 19); grouping into types is in [`crate::grouping`].

use glam::DVec3;
use serde::Serialize;

/// The geometry that decides whether two nodes can be made alike: with the members
/// sorted counter-clockwise around the node axis (right hand on the axis), the angle
/// from member k to member k+1 around the axis (`gaps_deg`, summing to 360° for one
/// or more members) and each member's inclination to the axis (`inclinations_deg`,
/// 0° along the axis, 90° in the plane orthogonal to it).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct NodeGeometry {
    pub gaps_deg: Vec<f64>,
    pub inclinations_deg: Vec<f64>,
}

impl NodeGeometry {
    /// Members of a node at `at` with axis `axis` (unit), each given as (member id, a
    /// point on the member away from the node). Returns the member ids in
    /// counter-clockwise order around the axis and the geometry in that order.
    pub fn measure(at: DVec3, axis: DVec3, members: &[(u32, DVec3)]) -> (Vec<u32>, NodeGeometry) {
        let (u, v) = axis.any_orthonormal_pair();
        let mut polar: Vec<(f64, u32, f64)> = members
            .iter()
            .map(|&(id, q)| {
                let d = q - at;
                let azimuth = d.dot(v).atan2(d.dot(u)).to_degrees();
                // atan2 of (sin, cos) keeps full precision near 0° and 180°, where acos
                // loses half the digits.
                let inclination = d.cross(axis).length().atan2(d.dot(axis)).to_degrees();
                (azimuth, id, inclination)
            })
            .collect();
        polar.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let m = polar.len();
        let gaps_deg = (0..m)
            .map(|k| {
                if k + 1 < m {
                    polar[k + 1].0 - polar[k].0
                } else {
                    polar[0].0 + 360.0 - polar[k].0
                }
            })
            .collect();
        let geometry = NodeGeometry {
            gaps_deg,
            inclinations_deg: polar.iter().map(|p| p.2).collect(),
        };
        (polar.iter().map(|p| p.1).collect(), geometry)
    }

    pub fn valence(&self) -> usize {
        self.gaps_deg.len()
    }

    /// The best cyclic matching of `other` to `self`: the shift s and the largest
    /// angle difference (degrees) when member k of `self` is matched to member
    /// (k + s) mod m of `other`, over every inclination and every angle to the next
    /// member; the smallest such difference over all shifts (lowest s on ties).
    /// `None` if the valences differ. Mirror images are not matched: a mirrored node
    /// is a different part.
    pub fn best_shift(&self, other: &NodeGeometry) -> Option<(usize, f64)> {
        let m = self.valence();
        if other.valence() != m {
            return None;
        }
        if m == 0 {
            return Some((0, 0.0));
        }
        let mut best = (0, f64::INFINITY);
        for s in 0..m {
            let mut worst = 0.0f64;
            for k in 0..m {
                let j = (k + s) % m;
                worst = worst
                    .max((self.gaps_deg[k] - other.gaps_deg[j]).abs())
                    .max((self.inclinations_deg[k] - other.inclinations_deg[j]).abs());
                if worst >= best.1 {
                    break;
                }
            }
            if worst < best.1 {
                best = (s, worst);
            }
        }
        Some(best)
    }

    /// Largest angle difference (degrees) under the best cyclic matching
    /// ([`NodeGeometry::best_shift`]); symmetric in the two nodes.
    pub fn distance(&self, other: &NodeGeometry) -> Option<f64> {
        self.best_shift(other).map(|b| b.1)
    }

    /// Search keys (largest and smallest gap, largest and smallest inclination): all are
    /// invariant under the cyclic matching, and two nodes within `t` of each other have
    /// every key within `t`.
    pub(crate) fn key(&self) -> [f64; 4] {
        let range = |v: &[f64]| {
            v.iter()
                .fold((f64::NEG_INFINITY, f64::INFINITY), |(hi, lo), &x| {
                    (hi.max(x), lo.min(x))
                })
        };
        if self.gaps_deg.is_empty() {
            return [0.0; 4];
        }
        let (g_hi, g_lo) = range(&self.gaps_deg);
        let (i_hi, i_lo) = range(&self.inclinations_deg);
        [g_hi, g_lo, i_hi, i_lo]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geo(gaps: &[f64], inc: &[f64]) -> NodeGeometry {
        NodeGeometry {
            gaps_deg: gaps.to_vec(),
            inclinations_deg: inc.to_vec(),
        }
    }

    #[test]
    fn distance_uses_cyclic_rotation_and_valence() {
        let a = geo(&[100.0, 120.0, 140.0], &[90.0, 91.0, 92.0]);
        let b = geo(&[120.0, 140.0, 100.0], &[91.0, 92.0, 90.0]);
        assert_eq!(a.distance(&b), Some(0.0));
        // The mirror image (reversed order) is not the same node.
        let mirror = geo(&[140.0, 120.0, 100.0], &[92.0, 91.0, 90.0]);
        assert!(a.distance(&mirror).unwrap() > 10.0);
        assert_eq!(a.distance(&geo(&[180.0, 180.0], &[90.0, 90.0])), None);
    }

    #[test]
    fn measure_sorts_counter_clockwise() {
        let at = DVec3::ZERO;
        let axis = DVec3::Z;
        let members = [
            (7, DVec3::new(1.0, 0.0, 0.0)),
            (3, DVec3::new(-1.0, 0.0, 1.0)),
            (5, DVec3::new(0.0, 1.0, 0.0)),
        ];
        let (order, g) = NodeGeometry::measure(at, axis, &members);
        // Counter-clockwise seen from +z: x (7), y (5), -x (3), up to a cyclic shift.
        let start = order.iter().position(|&m| m == 7).unwrap();
        let rotated: Vec<u32> = (0..3).map(|k| order[(start + k) % 3]).collect();
        assert_eq!(rotated, vec![7, 5, 3]);
        assert!((g.gaps_deg.iter().sum::<f64>() - 360.0).abs() < 1e-12);
        let inc3 = g.inclinations_deg[order.iter().position(|&m| m == 3).unwrap()];
        assert!((inc3 - 45.0).abs() < 1e-12);
    }
}
