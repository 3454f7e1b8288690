//! Node standardization (paper Fig. 19): group nodes whose geometry agrees within a
//! tolerance so that one physical node design serves every node of a type.

use std::collections::HashMap;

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

    /// Largest angle difference (degrees) between the two nodes under the best cyclic
    /// matching of their members; `None` if the valences differ. Mirror images are not
    /// matched: a mirrored node is a different part.
    pub fn distance(&self, other: &NodeGeometry) -> Option<f64> {
        let m = self.valence();
        if other.valence() != m {
            return None;
        }
        if m == 0 {
            return Some(0.0);
        }
        let mut best = f64::INFINITY;
        for s in 0..m {
            let mut worst = 0.0f64;
            for k in 0..m {
                let j = (k + s) % m;
                worst = worst
                    .max((self.gaps_deg[k] - other.gaps_deg[j]).abs())
                    .max((self.inclinations_deg[k] - other.inclinations_deg[j]).abs());
                if worst >= best {
                    break;
                }
            }
            best = best.min(worst);
        }
        Some(best)
    }

    /// Search keys (largest and smallest gap, largest and smallest inclination): all are
    /// invariant under the cyclic matching, and two nodes within `t` of each other have
    /// every key within `t`.
    fn key(&self) -> [f64; 4] {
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

/// Result of [`standardize`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NodeTypes {
    /// Type id per node.
    pub type_of: Vec<u32>,
    /// Per type, the index of its representative node (the first node of the type).
    pub representatives: Vec<usize>,
    /// Number of nodes per type.
    pub counts: Vec<usize>,
    /// Largest distance of a node to its type's representative (≤ the tolerance).
    pub max_deviation_deg: f64,
}

impl NodeTypes {
    pub fn len(&self) -> usize {
        self.representatives.len()
    }
    pub fn is_empty(&self) -> bool {
        self.representatives.is_empty()
    }
}

/// Greedy, deterministic grouping: nodes are taken in index order; a node joins the
/// lowest-numbered existing type of its valence whose representative is within
/// `tolerance_deg` ([`NodeGeometry::distance`]), or founds a new type. Every node is
/// therefore within the tolerance of its representative. Greedy first-fit is not
/// guaranteed to give the fewest types, nor counts that never rise with the tolerance,
/// but it is reproducible and near-linear (representatives are indexed by valence
/// and mean inclination).
pub fn standardize(nodes: &[NodeGeometry], tolerance_deg: f64) -> NodeTypes {
    let tol = if tolerance_deg.is_finite() {
        tolerance_deg.max(0.0)
    } else {
        0.0
    };
    // Cell width ≥ tol on every key, so matching representatives are in the node's
    // cell or one of its 3^4 - 1 neighbours.
    // (The small margin keeps rounding in k / width from splitting a pair at a cell border.)
    let width = tol * (1.0 + 1e-9) + 1e-9;
    let mut index: HashMap<(usize, [i64; 4]), Vec<u32>> = HashMap::new();
    let mut out = NodeTypes {
        type_of: Vec::with_capacity(nodes.len()),
        representatives: Vec::new(),
        counts: Vec::new(),
        max_deviation_deg: 0.0,
    };
    let mut candidates: Vec<u32> = Vec::new();
    for (i, g) in nodes.iter().enumerate() {
        let cell = g.key().map(|k| (k / width).floor() as i64);
        candidates.clear();
        for n in 0..81 {
            let mut c = cell;
            let mut r = n;
            for x in &mut c {
                *x += r % 3 - 1;
                r /= 3;
            }
            if let Some(ts) = index.get(&(g.valence(), c)) {
                candidates.extend_from_slice(ts);
            }
        }
        candidates.sort_unstable();
        let found = candidates.iter().find_map(|&t| {
            let d = nodes[out.representatives[t as usize]].distance(g)?;
            (d <= tol).then_some((t, d))
        });
        let t = match found {
            Some((t, d)) => {
                out.max_deviation_deg = out.max_deviation_deg.max(d);
                out.counts[t as usize] += 1;
                t
            }
            None => {
                let t = out.representatives.len() as u32;
                out.representatives.push(i);
                out.counts.push(1);
                index.entry((g.valence(), cell)).or_default().push(t);
                t
            }
        };
        out.type_of.push(t);
    }
    out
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

    #[test]
    fn greedy_types_respect_tolerance() {
        let nodes: Vec<NodeGeometry> = (0..50)
            .map(|i| {
                let x = i as f64 * 0.1;
                geo(&[120.0 + x, 120.0, 120.0 - x], &[90.0, 90.0 + x, 90.0])
            })
            .collect();
        for tol in [0.0, 0.05, 0.3, 1.0, 10.0] {
            let t = standardize(&nodes, tol);
            assert!(t.max_deviation_deg <= tol);
            for (i, &ty) in t.type_of.iter().enumerate() {
                let rep = &nodes[t.representatives[ty as usize]];
                assert!(rep.distance(&nodes[i]).unwrap() <= tol);
            }
            assert_eq!(t.counts.iter().sum::<usize>(), nodes.len());
        }
        // Spacing 0.1°: tolerance 0 keeps all 50 apart, 10° merges them into one.
        assert_eq!(standardize(&nodes, 0.0).len(), 50);
        assert_eq!(standardize(&nodes, 10.0).len(), 1);
    }

    /// The index only prunes: the result equals plain first-fit over all types.
    #[test]
    fn indexed_search_matches_plain_first_fit() {
        let mut seed = 0x1234_5678_u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let nodes: Vec<NodeGeometry> = (0..1500)
            .map(|_| {
                let m = 3 + (rnd() * 2.0) as usize;
                let mut gaps: Vec<f64> = (0..m)
                    .map(|_| 360.0 / m as f64 + 4.0 * (rnd() - 0.5))
                    .collect();
                let sum: f64 = gaps.iter().sum();
                gaps.iter_mut().for_each(|g| *g *= 360.0 / sum);
                let inc: Vec<f64> = (0..m).map(|_| 90.0 + 4.0 * (rnd() - 0.5)).collect();
                geo(&gaps, &inc)
            })
            .collect();
        for tol in [0.5, 1.0, 2.5] {
            let fast = standardize(&nodes, tol);
            let mut reps: Vec<usize> = Vec::new();
            let plain: Vec<u32> = (0..nodes.len())
                .map(|i| {
                    match reps
                        .iter()
                        .position(|&r| nodes[r].distance(&nodes[i]).is_some_and(|d| d <= tol))
                    {
                        Some(t) => t as u32,
                        None => {
                            reps.push(i);
                            (reps.len() - 1) as u32
                        }
                    }
                })
                .collect();
            assert_eq!(fast.type_of, plain, "tolerance {tol}");
            assert!(fast.len() > 1 && fast.len() < nodes.len());
        }
    }
}
