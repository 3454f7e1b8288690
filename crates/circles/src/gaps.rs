//! Approximate circle packings from a CP mesh (paper Fig. 13a, b): one extra circle per
//! vertex that fills the gap between the incircles around it.
//!
//! * [`GapMethod::Tangent`] (Fig. 13a): per interior vertex, the circle fitted tangent
//!   to the incircles around it. A circle C (centre c, unit normal n, radius R: 6
//!   unknowns) touches incircle (c_f, n_f, ρ_f) at the incircle's point q_f nearest to
//!   c's projection into the incircle's plane exactly when q_f lies on C (|q_f − c| = R,
//!   (q_f − c)·n = 0) and the incircle's tangent there lies in C's plane
//!   ((n_f × (q_f − c_f))·n = 0; it is then orthogonal to q_f − c by the choice of q_f).
//!   These three residuals per incircle are minimized in least squares.
//! * [`GapMethod::Contacts`] (Fig. 13b): per vertex i, the circle through the contact
//!   points t_ij of sphere S_i with its neighbours, fitted in least squares (residuals:
//!   in-plane radial and out-of-plane distance of each t_ij). With the incircles it
//!   makes an approximate Schramm pattern: the circles cross the incircles at nearly 90°.
//! * [`GapMethod::SpherePlane`]: the fast variant, S_i ∩ the least-squares plane of its
//!   contact points (no iteration).
//!
//! Every circle is one independent problem; they run in parallel (rayon). Boundary
//! vertices have no closed gap and get no circle with `Tangent`.

use cpmesh_cp::CpMesh;
use cpmesh_mesh::Topology;
use glam::DVec3;
use rayon::prelude::*;

use crate::circle::{Circle3, plane_frame};
use crate::pattern::edge_contact;
use crate::small_lsq::minimize;

/// Which construction (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GapMethod {
    Tangent,
    Contacts,
    SpherePlane,
}

impl GapMethod {
    pub fn name(self) -> &'static str {
        match self {
            GapMethod::Tangent => "tangent",
            GapMethod::Contacts => "contacts",
            GapMethod::SpherePlane => "sphere_plane",
        }
    }
    pub fn from_name(s: &str) -> Option<Self> {
        [
            GapMethod::Tangent,
            GapMethod::Contacts,
            GapMethod::SpherePlane,
        ]
        .into_iter()
        .find(|m| m.name() == s)
    }
}

/// One gap circle and how well it does its job.
#[derive(Debug, Clone, PartialEq)]
pub struct GapCircle {
    pub vertex: u32,
    pub circle: Circle3,
    /// Tangent: max over the incircles around of the distance of the touching point q_f
    /// from the circle, √(r₁² + r₂²) / R. Contacts, SpherePlane: max over the contact
    /// points of their distance from the circle / R.
    pub error: f64,
    /// Tangent: max over the incircles of the angle between the incircle's tangent at
    /// q_f and the circle's plane (degrees; 0 for coplanar touching circles, about the
    /// dihedral angle of the mesh on a curved surface). 0 for the other methods.
    pub tangent_angle_deg: f64,
    /// Signed gaps / R, one per incircle (Tangent: |q_f − c| − R, > 0 a gap, < 0 an
    /// overlap) or per contact point (others: in-plane distance of t_ij from c minus R,
    /// > 0 the circle falls short of the point where the incircles meet).
    pub gaps: Vec<f64>,
    /// Contacts, SpherePlane: per contact point |90° − angle| between the circle and the
    /// incircles there (the incircles' tangent at t_ij is the edge), degrees; empty for
    /// Tangent.
    pub angle_deviation_deg: Vec<f64>,
}

/// Why a gap circle could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GapError {
    #[error(
        "vertex {vertex}: the plane of its contact points misses its sphere (distance {distance:.3e} ≥ radius {radius:.3e})"
    )]
    PlaneMissesSphere {
        vertex: u32,
        distance: f64,
        radius: f64,
    },
}

/// Unit area-weighted normal at every vertex.
pub fn vertex_normals(cp: &CpMesh) -> Vec<DVec3> {
    let mut n = vec![DVec3::ZERO; cp.positions.len()];
    for t in &cp.triangles {
        let [a, b, c] = t.map(|i| cp.positions[i as usize]);
        let w = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += w;
        }
    }
    n.into_iter().map(|v| v.normalize_or(DVec3::Z)).collect()
}

/// A circle from the 6 unknowns (centre, normal tilt a, b in the frame of `n0`, radius).
fn circle_of(x: &[f64; 6], n0: DVec3, e1: DVec3, e2: DVec3) -> Circle3 {
    Circle3 {
        centre: DVec3::new(x[0], x[1], x[2]),
        normal: (n0 + e1 * x[3] + e2 * x[4]).normalize(),
        radius: x[5],
    }
}

/// The point of incircle f nearest to `c`'s projection into its plane, and the
/// three tangency residuals of circle `k` there.
fn tangency(k: &Circle3, f: &cpmesh_cp::Incircle) -> (DVec3, [f64; 3]) {
    let h = (k.centre - f.centre).dot(f.axis);
    let inplane = k.centre - h * f.axis - f.centre;
    let u = inplane.normalize_or(f.axis.any_orthonormal_vector());
    let q = f.centre + u * f.radius;
    let d = q - k.centre;
    let tangent = f.axis.cross(u);
    (
        q,
        [
            d.length() - k.radius,
            d.dot(k.normal),
            k.radius * tangent.dot(k.normal),
        ],
    )
}

/// Least-squares plane (centroid, unit normal) of points: the normal is the eigenvector
/// of the smallest eigenvalue of their covariance, oriented along `up`.
pub fn regression_plane(points: &[DVec3], up: DVec3) -> (DVec3, DVec3) {
    let m = points.iter().copied().sum::<DVec3>() / points.len() as f64;
    let mut c = [[0.0; 3]; 3];
    for p in points {
        let d = (*p - m).to_array();
        for i in 0..3 {
            for j in 0..3 {
                c[i][j] += d[i] * d[j];
            }
        }
    }
    let n = smallest_eigenvector(c);
    (m, if n.dot(up) < 0.0 { -n } else { n })
}

/// Eigenvector of the smallest eigenvalue of a symmetric 3×3 matrix (cyclic Jacobi).
fn smallest_eigenvector(mut a: [[f64; 3]; 3]) -> DVec3 {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..50 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        let diag = a[0][0].abs() + a[1][1].abs() + a[2][2].abs();
        if off <= 1e-30 * diag.max(f64::MIN_POSITIVE) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for k in 0..3 {
                let (vkp, vkq) = (v[k][p], v[k][q]);
                v[k][p] = c * vkp - s * vkq;
                v[k][q] = s * vkp + c * vkq;
            }
        }
    }
    let i = (0..3)
        .min_by(|&x, &y| a[x][x].total_cmp(&a[y][y]))
        .unwrap_or(0);
    DVec3::new(v[0][i], v[1][i], v[2][i]).normalize()
}

fn contact_measures(vertex: u32, k: Circle3, ts: &[(DVec3, DVec3)]) -> GapCircle {
    let mut error = 0.0f64;
    let mut gaps = Vec::with_capacity(ts.len());
    let mut angles = Vec::with_capacity(ts.len());
    for &(t, edge_dir) in ts {
        error = error.max(k.distance(t) / k.radius);
        let d = t - k.centre;
        let inplane = d - d.dot(k.normal) * k.normal;
        gaps.push((inplane.length() - k.radius) / k.radius);
        let tau = k.normal.cross(inplane.normalize_or_zero());
        let angle = tau.dot(edge_dir).abs().min(1.0).acos().to_degrees();
        angles.push((90.0 - angle).abs());
    }
    GapCircle {
        vertex,
        circle: k,
        error,
        tangent_angle_deg: 0.0,
        gaps,
        angle_deviation_deg: angles,
    }
}

/// Every gap circle of `cp` by `method`, in vertex order.
pub fn gap_circles(
    cp: &CpMesh,
    topo: &Topology,
    method: GapMethod,
) -> Result<Vec<GapCircle>, GapError> {
    let normals = vertex_normals(cp);
    let vertices: Vec<u32> = (0..topo.n_vertices() as u32)
        .filter(|&v| {
            let v = v as usize;
            topo.valence(v) >= 3 && (method != GapMethod::Tangent || !topo.is_boundary_vertex(v))
        })
        .collect();
    vertices
        .par_iter()
        .map(|&v| -> Result<GapCircle, GapError> {
            let vi = v as usize;
            let p = cp.positions[vi];
            let r = cp.radii[vi];
            let n0 = normals[vi];
            let (e1, e2) = plane_frame(n0, DVec3::X);
            match method {
                GapMethod::Tangent => {
                    let faces = topo.vertex_faces(vi);
                    let inc: Vec<cpmesh_cp::Incircle> = faces
                        .iter()
                        .map(|&f| cp.geometry.incircles[f as usize])
                        .collect();
                    let r0 = inc
                        .iter()
                        .map(|f| (f.centre - p).length() - f.radius)
                        .sum::<f64>()
                        / inc.len() as f64;
                    let x0 = [p.x, p.y, p.z, 0.0, 0.0, r0];
                    let fit = minimize(x0, r0, 50, |x, out| {
                        out.clear();
                        let k = circle_of(x, n0, e1, e2);
                        for f in &inc {
                            out.extend_from_slice(&tangency(&k, f).1);
                        }
                    });
                    let k = circle_of(&fit.x, n0, e1, e2);
                    let mut error = 0.0f64;
                    let mut tangent_angle = 0.0f64;
                    let mut gaps = Vec::with_capacity(inc.len());
                    for f in &inc {
                        let (_, res) = tangency(&k, f);
                        error = error.max(res[0].hypot(res[1]) / k.radius);
                        let sin = (res[2] / k.radius).abs().min(1.0);
                        tangent_angle = tangent_angle.max(sin.asin().to_degrees());
                        gaps.push(res[0] / k.radius);
                    }
                    Ok(GapCircle {
                        vertex: v,
                        circle: k,
                        error,
                        tangent_angle_deg: tangent_angle,
                        gaps,
                        angle_deviation_deg: Vec::new(),
                    })
                }
                GapMethod::Contacts | GapMethod::SpherePlane => {
                    let ts: Vec<(DVec3, DVec3)> = topo
                        .ring(vi)
                        .iter()
                        .map(|&w| {
                            let e = topo.find_edge(v, w).expect("ring neighbour");
                            let dir = (cp.positions[w as usize] - p).normalize();
                            (edge_contact(cp, topo, e), dir)
                        })
                        .collect();
                    let pts: Vec<DVec3> = ts.iter().map(|t| t.0).collect();
                    let (m, n) = regression_plane(&pts, n0);
                    let dist = (m - p).dot(n);
                    if dist.abs() >= r {
                        return Err(GapError::PlaneMissesSphere {
                            vertex: v,
                            distance: dist.abs(),
                            radius: r,
                        });
                    }
                    let plane_circle = Circle3 {
                        centre: p + dist * n,
                        normal: n,
                        radius: (r * r - dist * dist).sqrt(),
                    };
                    if method == GapMethod::SpherePlane {
                        return Ok(contact_measures(v, plane_circle, &ts));
                    }
                    let (f1, f2) = plane_frame(n, DVec3::X);
                    let c0 = plane_circle.centre;
                    let x0 = [c0.x, c0.y, c0.z, 0.0, 0.0, plane_circle.radius];
                    let fit = minimize(x0, plane_circle.radius, 50, |x, out| {
                        out.clear();
                        let k = circle_of(x, n, f1, f2);
                        for t in &pts {
                            let d = *t - k.centre;
                            let h = d.dot(k.normal);
                            out.push((d - h * k.normal).length() - k.radius);
                            out.push(h);
                        }
                    });
                    Ok(contact_measures(v, circle_of(&fit.x, n, f1, f2), &ts))
                }
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regression_plane_of_points_on_a_tilted_plane() {
        let n = DVec3::new(0.3, -0.2, 1.0).normalize();
        let (e1, e2) = plane_frame(n, DVec3::X);
        let pts: Vec<DVec3> = (0..7)
            .map(|k| {
                let t = k as f64;
                DVec3::new(1.0, 2.0, 3.0) + e1 * (t * 0.7).cos() * 2.0 + e2 * (t * 1.3).sin()
            })
            .collect();
        let (m, got) = regression_plane(&pts, DVec3::Z);
        assert!(got.cross(n).length() < 1e-12 && got.dot(n) > 0.0);
        for p in &pts {
            assert!((*p - m).dot(got).abs() < 1e-12);
        }
    }
}
