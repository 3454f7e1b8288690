//! CP geometry of a triangle mesh (definitions: docs/geometry.md): tangent lengths, incircles, contact
//! points, vertex radii, spheres, and the quality measures of Fig. 7.

use cpmesh_mesh::Topology;
use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

/// Incircle of a face: centre c_f, radius ρ_f = 2·area/perimeter, axis = unit normal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Incircle {
    pub centre: DVec3,
    pub radius: f64,
    pub axis: DVec3,
}

/// Tangent lengths r_i^f = (l_ij + l_ik − l_jk)/2 of the three corners of a triangle.
pub fn tangent_lengths(a: DVec3, b: DVec3, c: DVec3) -> [f64; 3] {
    let (lab, lbc, lca) = ((b - a).length(), (c - b).length(), (a - c).length());
    [
        0.5 * (lab + lca - lbc),
        0.5 * (lab + lbc - lca),
        0.5 * (lbc + lca - lab),
    ]
}

/// The incircle of triangle (a, b, c).
pub fn incircle(a: DVec3, b: DVec3, c: DVec3) -> Incircle {
    let (la, lb, lc) = ((c - b).length(), (a - c).length(), (b - a).length());
    let perimeter = la + lb + lc;
    let normal = (b - a).cross(c - a);
    let area = 0.5 * normal.length();
    Incircle {
        centre: (a * la + b * lb + c * lc) / perimeter,
        radius: 2.0 * area / perimeter,
        axis: normal.normalize_or_zero(),
    }
}

/// Contact point of the incircle of a face on its edge from `from` towards `to`, where
/// `r_from` is the face's tangent length at `from`: t = v_from + r (v_to − v_from)/l.
pub fn contact_point(from: DVec3, to: DVec3, r_from: f64) -> DVec3 {
    from + (to - from) * (r_from / (to - from).length())
}

/// Everything a generator needs from a converged CP mesh.
#[derive(Debug, Clone, Serialize)]
pub struct CpGeometry {
    /// r_i: mean over the faces at i of the tangent lengths (sphere radius).
    pub vertex_radii: Vec<f64>,
    pub incircles: Vec<Incircle>,
    /// Per face, contact points on its edges (v0v1, v1v2, v2v0).
    pub contact_points: Vec<[DVec3; 3]>,
}

impl CpGeometry {
    pub fn new(positions: &[DVec3], triangles: &[[u32; 3]]) -> Self {
        let per_face: Vec<([f64; 3], Incircle, [DVec3; 3])> = triangles
            .par_iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                let r = tangent_lengths(a, b, c);
                let contacts = [
                    contact_point(a, b, r[0]),
                    contact_point(b, c, r[1]),
                    contact_point(c, a, r[2]),
                ];
                (r, incircle(a, b, c), contacts)
            })
            .collect();
        let vertex_radii =
            mean_per_vertex(positions.len(), triangles, per_face.iter().map(|f| f.0));
        Self {
            vertex_radii,
            incircles: per_face.iter().map(|f| f.1).collect(),
            contact_points: per_face.iter().map(|f| f.2).collect(),
        }
    }

    /// Only the vertex radii r_i (what δ_bp needs): the same numbers as
    /// `new(..).vertex_radii`, without the incircles and contact points.
    pub fn vertex_radii(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<f64> {
        let lengths: Vec<[f64; 3]> = triangles
            .par_iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                tangent_lengths(a, b, c)
            })
            .collect();
        mean_per_vertex(positions.len(), triangles, lengths.into_iter())
    }
}

/// Mean over the faces at each vertex of the face's tangent length there, summed in face
/// order (so the bits do not depend on the thread count).
fn mean_per_vertex(
    n: usize,
    triangles: &[[u32; 3]],
    lengths: impl Iterator<Item = [f64; 3]>,
) -> Vec<f64> {
    let mut sum = vec![0.0; n];
    let mut count = vec![0u32; n];
    for (t, r) in triangles.iter().zip(lengths) {
        for k in 0..3 {
            sum[t[k] as usize] += r[k];
            count[t[k] as usize] += 1;
        }
    }
    sum.iter()
        .zip(&count)
        .map(|(s, &c)| if c > 0 { s / c as f64 } else { 0.0 })
        .collect()
}

/// Exactness numbers of a CP mesh (docs/geometry.md, "Quality measures"), all relative and dimensionless
/// except where noted.
#[derive(Debug, Clone, Default, Serialize)]
pub struct CpQuality {
    /// max over edges |1 − (r_i + r_j)/l_ij|, r_i the mean tangent lengths.
    pub delta_bp: f64,
    /// The double-precision floor of δ_bp on this mesh: max over edges of
    /// [`delta_bp_roundoff`]. A δ_bp below it cannot be verified, so the solver counts a
    /// mesh as exact when δ_bp ≤ max(cp_tolerance, this).
    pub delta_bp_floor: f64,
    /// max over vertices of the distance to the tangent plane of Φ at the closest point
    /// (model units, paper Fig. 7).
    pub delta_prox: f64,
    /// max over boundary vertices of the distance to the tangent line of ∂Φ at the
    /// closest boundary point (model units); 0 without boundary.
    pub delta_prox_boundary: f64,
    /// max over interior edges |t^f − t^g| / l_ij: the two incircles touch at one point.
    pub contact_mismatch: f64,
    /// max over vertices and faces | |c_f − v_i|² − r_i² − ρ_f² | / (r_i² + ρ_f²):
    /// sphere S_i is orthogonal to the incircles of its faces.
    pub sphere_orthogonality: f64,
    /// Smallest triangle interior angle (degrees): slivers make exact CP meshes unreachable.
    pub min_angle_deg: f64,
}

/// Round-off of |1 − (r_i + r_j)/l_ij| for coordinates stored as f64: r_i + r_j − l_ij
/// sums about four rounded lengths (tangent lengths are half-sums of three), each off by
/// up to ~ε·|p| where |p| is the size of the coordinates, so the floor is 4ε·|p|/l_ij.
/// Short edges far from the origin are where a 1e-12 target meets it: at a million
/// variables on a disk of radius 24 the squeezed boundary edges at the hexagon's corners
/// are 0.0066 long, one ulp of a coordinate is 8e-13 of them and the floor 3e-12.
pub fn delta_bp_roundoff(pi: DVec3, pj: DVec3, l: f64) -> f64 {
    4.0 * f64::EPSILON * pi.abs().max(pj.abs()).max_element() / l
}

/// Measure a mesh. `surface_distance(i)` / `boundary_distance(i)` give the distance of
/// vertex i to Φ and to ∂Φ.
pub fn quality(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    topology: &Topology,
    geometry: &CpGeometry,
    surface_distances: &[f64],
    boundary_distances: &[f64],
) -> CpQuality {
    let r = &geometry.vertex_radii;
    // Maxima and minima only: the parallel reductions give the same numbers in any order.
    let max3 = |a: (f64, f64, f64), b: (f64, f64, f64)| (a.0.max(b.0), a.1.max(b.1), a.2.max(b.2));
    let (delta_bp, delta_bp_floor, contact_mismatch) = topology
        .edges()
        .par_iter()
        .map(|e| {
            let [i, j] = e.v.map(|v| v as usize);
            let l = (positions[i] - positions[j]).length();
            let mismatch = match (e.faces[0], e.faces[1]) {
                (Some(f), Some(g)) => {
                    let tf = edge_contact(triangles, geometry, f as usize, e.v[0], e.v[1]);
                    let tg = edge_contact(triangles, geometry, g as usize, e.v[0], e.v[1]);
                    (tf - tg).length() / l
                }
                _ => 0.0,
            };
            (
                (1.0 - (r[i] + r[j]) / l).abs(),
                delta_bp_roundoff(positions[i], positions[j], l),
                mismatch,
            )
        })
        .reduce(|| (0.0, 0.0, 0.0), max3);
    let (sphere_orthogonality, min_angle_deg) = triangles
        .par_iter()
        .enumerate()
        .map(|(f, t)| {
            let c = &geometry.incircles[f];
            let (mut ortho, mut min_angle) = (0.0f64, 180.0f64);
            for k in 0..3 {
                let v = t[k] as usize;
                let lhs = (c.centre - positions[v]).length_squared();
                let rhs = r[v] * r[v] + c.radius * c.radius;
                ortho = ortho.max((lhs - rhs).abs() / rhs);
                let (a, b, cc) = (
                    positions[v],
                    positions[t[(k + 1) % 3] as usize],
                    positions[t[(k + 2) % 3] as usize],
                );
                min_angle = min_angle.min((b - a).angle_between(cc - a).to_degrees());
            }
            (ortho, min_angle)
        })
        .reduce(|| (0.0, 180.0), |a, b| (a.0.max(b.0), a.1.min(b.1)));
    CpQuality {
        delta_bp,
        delta_bp_floor,
        contact_mismatch,
        sphere_orthogonality,
        min_angle_deg,
        delta_prox: surface_distances.iter().copied().fold(0.0, f64::max),
        delta_prox_boundary: boundary_distances.iter().copied().fold(0.0, f64::max),
    }
}

/// The contact point of face `f` on the edge {a, b}.
fn edge_contact(triangles: &[[u32; 3]], g: &CpGeometry, f: usize, a: u32, b: u32) -> DVec3 {
    let t = triangles[f];
    for k in 0..3 {
        let (p, q) = (t[k], t[(k + 1) % 3]);
        if (p == a && q == b) || (p == b && q == a) {
            return g.contact_points[f][k];
        }
    }
    unreachable!("edge {a}-{b} is not an edge of face {f}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equilateral_incircle() {
        let (a, b, c) = (
            DVec3::ZERO,
            DVec3::X,
            DVec3::new(0.5, 3f64.sqrt() / 2.0, 0.0),
        );
        let ic = incircle(a, b, c);
        // ρ = side/(2√3) for an equilateral triangle.
        assert!((ic.radius - 1.0 / (2.0 * 3f64.sqrt())).abs() < 1e-15);
        assert!((ic.centre - (a + b + c) / 3.0).length() < 1e-15);
        let r = tangent_lengths(a, b, c);
        assert!(r.iter().all(|&x| (x - 0.5).abs() < 1e-15));
        // Contact point at the edge midpoint, at distance ρ from the centre.
        let t = contact_point(a, b, r[0]);
        assert!(((t - ic.centre).length() - ic.radius).abs() < 1e-15);
    }
}
