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
    /// Faces with an angle below [`SLIVER_ANGLE_DEG`].
    pub sliver_faces: usize,
    /// Shortest edge over mean edge length: a collapsing edge drives it to 0.
    pub shortest_edge_ratio: f64,
    /// Edges of length ≤ [`COLLAPSE_RATIO`] × the mean edge length (or not finite).
    pub zero_length_edges: usize,
    /// Faces with twice their area ≤ [`COLLAPSE_RATIO`]² × (longest edge)² (or not finite).
    pub zero_area_faces: usize,
    /// max over vertices of the distance to the closest point of Φ (model units).
    pub surface_drift: f64,
    /// max over the boundary vertices kept on ∂Φ of the distance to the closest point of
    /// ∂Φ (model units); 0 without boundary.
    pub boundary_drift: f64,
}

/// An angle below this (degrees) makes a face a sliver for the reports: at 15° the
/// incircle is a fifth of the face's size, and the remeshing target is none below it.
pub const SLIVER_ANGLE_DEG: f64 = 15.0;

/// Relative size below which an edge counts as collapsed (and a face as flat).
pub const COLLAPSE_RATIO: f64 = 1e-9;

/// A result with its smallest angle below this (degrees) is degenerate whatever δ_bp
/// says.
pub use cpmesh_mesh::DEGENERATE_ANGLE_DEG;

/// A result with its shortest edge below this fraction of the mean edge length is
/// degenerate whatever δ_bp says (edges collapsing: an exact CP mesh needs none).
pub const DEGENERATE_EDGE_RATIO: f64 = 1e-3;

impl CpQuality {
    /// Why the mesh is degenerate as a CP mesh, if it is: collapsed edges, flat faces,
    /// non-finite measures, a smallest angle or shortest edge below the bounds above.
    /// Such a mesh is never counted as exact, even when δ_bp is tiny.
    pub fn degeneracies(&self) -> Vec<String> {
        let mut why = Vec::new();
        if !self.delta_bp.is_finite() {
            why.push(format!("δ_bp is not finite ({})", self.delta_bp));
        }
        if self.zero_length_edges > 0 {
            why.push(format!(
                "{} edges collapsed to zero length",
                self.zero_length_edges
            ));
        }
        if self.zero_area_faces > 0 {
            why.push(format!("{} faces have zero area", self.zero_area_faces));
        }
        if self.min_angle_deg.is_nan() || self.min_angle_deg < DEGENERATE_ANGLE_DEG {
            why.push(format!(
                "smallest angle {:.3}° is below {DEGENERATE_ANGLE_DEG}°",
                self.min_angle_deg
            ));
        }
        if self.shortest_edge_ratio.is_nan() || self.shortest_edge_ratio < DEGENERATE_EDGE_RATIO {
            why.push(format!(
                "shortest edge is {:.2e} of the mean edge length (bound {DEGENERATE_EDGE_RATIO:e})",
                self.shortest_edge_ratio
            ));
        }
        why
    }
}

/// A face is flat when twice its area is at most [`COLLAPSE_RATIO`]² × its longest edge
/// squared, or not a number.
pub(crate) fn is_flat([a, b, c]: [DVec3; 3]) -> bool {
    let longest = (b - a)
        .length_squared()
        .max((c - b).length_squared())
        .max((a - c).length_squared());
    let twice_area = (b - a).cross(c - a).length();
    twice_area.is_nan() || twice_area <= COLLAPSE_RATIO * COLLAPSE_RATIO * longest
}

/// A measure that is not a number counts as infinitely bad (`f64::max` would drop it).
pub(crate) fn nan_is_inf(x: f64) -> f64 {
    if x.is_nan() { f64::INFINITY } else { x }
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
    let lengths: Vec<f64> = topology
        .edges()
        .par_iter()
        .map(|e| (positions[e.v[0] as usize] - positions[e.v[1] as usize]).length())
        .collect();
    let mean_edge = lengths.iter().sum::<f64>() / lengths.len().max(1) as f64;
    let shortest_edge = lengths
        .iter()
        .copied()
        .map(nan_is_inf)
        .fold(f64::INFINITY, f64::min);
    let zero_length_edges = lengths
        .iter()
        .filter(|&&l| l.is_nan() || l <= COLLAPSE_RATIO * mean_edge)
        .count();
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
                nan_is_inf((1.0 - (r[i] + r[j]) / l).abs()),
                nan_is_inf(delta_bp_roundoff(positions[i], positions[j], l)),
                nan_is_inf(mismatch),
            )
        })
        .reduce(|| (0.0, 0.0, 0.0), max3);
    let (sphere_orthogonality, min_angle_deg, sliver_faces, zero_area_faces) = triangles
        .par_iter()
        .enumerate()
        .map(|(f, t)| {
            let c = &geometry.incircles[f];
            let (mut ortho, mut min_angle) = (0.0f64, 180.0f64);
            let flat = is_flat(t.map(|v| positions[v as usize]));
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
            // A flat face has an angle of 0 whatever the rounding of angle_between says
            // (three collapsed points give 180° at every corner).
            if flat {
                min_angle = 0.0;
            }
            let min_angle = if min_angle.is_nan() { 0.0 } else { min_angle };
            (
                nan_is_inf(ortho),
                min_angle,
                usize::from(min_angle < SLIVER_ANGLE_DEG),
                usize::from(flat),
            )
        })
        .reduce(
            || (0.0, 180.0, 0, 0),
            |a, b| (a.0.max(b.0), a.1.min(b.1), a.2 + b.2, a.3 + b.3),
        );
    CpQuality {
        delta_bp,
        delta_bp_floor,
        contact_mismatch,
        sphere_orthogonality,
        min_angle_deg,
        sliver_faces,
        shortest_edge_ratio: if mean_edge > 0.0 {
            shortest_edge / mean_edge
        } else {
            0.0
        },
        zero_length_edges,
        zero_area_faces,
        surface_drift: 0.0,
        boundary_drift: 0.0,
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
