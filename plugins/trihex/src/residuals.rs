//! The residual terms of the tri-hex optimization (paper §3 "Tri-hex meshes": (i)
//! non-planarity, (ii) irregularity; (iii), the deviation from the contact points, is
//! [`cpmesh_lsq::Targets`]), each with its exact Jacobian.
//!
//! Variables: three coordinates per tri-hex vertex (one per CP edge), vertex e at 3e;
//! then three per polygon plane (see [`PlaneDistance`]). Every residual couples one
//! vertex with one polygon's plane at most, so the
//! normal equations are bipartite (vertex–polygon) instead of coupling all vertices of
//! a polygon with each other, as a residual of the polygon's vertices alone (distances
//! between diagonals, four-point determinants, a sphere about the centroid) must: the
//! points can be eliminated first at the cost of a 3×3 block each, leaving a system of
//! three unknowns per polygon on the graph of the CP mesh (the ordering
//! [`cpmesh_lsq::Ordering::EliminateFirst`]). Every residual is divided by the length
//! scale L (the mean tri-hex edge length), the plane unknowns are dimensionless, so
//! all residuals are too.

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

/// A polygon's chart, fixed from its starting vertices: centroid `origin`, unit
/// normal `normal` (Newell's, the best-fit normal of a nearly planar polygon) and two
/// unit tangents completing it to an orthonormal frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolygonFrame {
    pub origin: DVec3,
    pub normal: DVec3,
    pub tangents: [DVec3; 2],
}

impl PolygonFrame {
    /// The frame of a polygon (three or more points, not all collinear).
    pub fn of(points: &[DVec3]) -> Self {
        let origin = points.iter().copied().sum::<DVec3>() / points.len() as f64;
        let mut newell = DVec3::ZERO;
        for (i, p) in points.iter().enumerate() {
            let q = points[(i + 1) % points.len()];
            newell += (*p - origin).cross(q - origin);
        }
        let normal = newell.normalize();
        let (t1, t2) = normal.any_orthonormal_pair();
        Self {
            origin,
            normal,
            tangents: [t1, t2],
        }
    }
}

/// One vertex of one polygon: the residual block of both families below.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Incidence {
    pub vertex: u32,
    /// Index into the frames (and into the planes or spheres after `first`).
    pub polygon: u32,
}

/// (i) Non-planarity: every polygon (four or more vertices) has an unknown plane
/// (a, b, δ), n = n₀ + a·t₁ + b·t₂ (so n·n₀ = 1: a chart that covers every plane not
/// orthogonal to the starting one, with no constraint), through the points x with
/// n·(x − o) = δ·L. Per vertex of the polygon, r = n·(x − o) / L − δ, the vertex's
/// distance to the plane in units of L times |n| ≥ 1. All zero means every polygon is
/// planar; the reported non-planarity (distance between diagonals) is measured from
/// the vertices alone.
pub struct PlaneDistance<'a> {
    pub frames: &'a [PolygonFrame],
    pub incidences: &'a [Incidence],
    /// Variable of the first plane's a (plane p at first + 3p).
    pub first: usize,
    pub scale: f64,
}

impl ResidualFamily for PlaneDistance<'_> {
    fn name(&self) -> &str {
        "planarity"
    }
    fn len(&self) -> usize {
        self.incidences.len()
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        6
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        let Incidence { vertex, polygon } = self.incidences[b];
        put(vars, 0, vertex as usize);
        for k in 0..3 {
            vars[3 + k] = self.first + 3 * polygon as usize + k;
        }
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let Incidence { vertex, polygon } = self.incidences[b];
        let f = &self.frames[polygon as usize];
        let at = self.first + 3 * polygon as usize;
        let (a, bb, delta) = (x[at], x[at + 1], x[at + 2]);
        let n = f.normal + a * f.tangents[0] + bb * f.tangents[1];
        let q = point(x, vertex as usize) - f.origin;
        let s = 1.0 / self.scale;
        r[0] = n.dot(q) * s - delta;
        if let Some(j) = jac {
            j[..3].copy_from_slice(&(n * s).to_array());
            j[3] = f.tangents[0].dot(q) * s;
            j[4] = f.tangents[1].dot(q) * s;
            j[5] = -1.0;
        }
    }
}

/// A sphere (centre, radius) of [`SphereDistance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    pub centre: DVec3,
    pub radius: f64,
}

impl Sphere {
    /// The sphere about a polygon's centroid through its mean distance from it (the
    /// most regular polygon with its centroid and size lies on it).
    pub fn about_centroid(points: &[DVec3]) -> Self {
        let centre = points.iter().copied().sum::<DVec3>() / points.len() as f64;
        let radius =
            points.iter().map(|q| (*q - centre).length()).sum::<f64>() / points.len() as f64;
        Self { centre, radius }
    }
}

/// (ii) Irregularity: per vertex of every interior polygon (four or more vertices),
/// r = (|x − c| − ρ) / L for the polygon's sphere (c, ρ), fixed during a solve: the
/// caller takes it about the centroid ([`Sphere::about_centroid`]) of the vertices at
/// the start of each continuation round. So (ii)'s circumscribed sphere is centred at
/// the centre of mass, as it should, lagging by a round: a sphere moving with the
/// vertices would couple all vertices of a polygon with each other (or need four more
/// unknowns per polygon), and the Cholesky factor would grow several times; the
/// regularity weight fades anyway.
pub struct SphereDistance<'a> {
    pub spheres: &'a [Sphere],
    pub incidences: &'a [Incidence],
    pub scale: f64,
}

impl ResidualFamily for SphereDistance<'_> {
    fn name(&self) -> &str {
        "irregularity"
    }
    fn len(&self) -> usize {
        self.incidences.len()
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        3
    }
    fn variables(&self, b: usize, vars: &mut [usize]) {
        put(vars, 0, self.incidences[b].vertex as usize);
    }
    fn evaluate(&self, b: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let Incidence { vertex, polygon } = self.incidences[b];
        let sphere = &self.spheres[polygon as usize];
        let w = point(x, vertex as usize) - sphere.centre;
        let len = w.length();
        let s = 1.0 / self.scale;
        r[0] = (len - sphere.radius) * s;
        if let Some(j) = jac {
            j[..3].copy_from_slice(&(w * (s / len)).to_array());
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
    fn points() -> Vec<DVec3> {
        (0..7)
            .map(|i| {
                let a = std::f64::consts::FRAC_PI_3 * i as f64;
                let z = 0.1 * ((3 * i) % 5) as f64 - 0.2;
                DVec3::new(a.cos() + 0.05 * i as f64, a.sin(), z)
            })
            .collect()
    }

    #[test]
    fn jacobians_match_differences() {
        let p = points();
        let frames = [PolygonFrame::of(&p[..6]), PolygonFrame::of(&p[2..7])];
        let incidences: Vec<Incidence> = (0..6)
            .map(|v| Incidence {
                vertex: v,
                polygon: 0,
            })
            .chain((2..7).map(|v| Incidence {
                vertex: v,
                polygon: 1,
            }))
            .collect();
        // Vertices, then two polygons' unknowns, away from zero so that every term of
        // the Jacobian is exercised.
        let mut x: Vec<f64> = p.iter().flat_map(|q| q.to_array()).collect();
        x.extend([0.1, -0.2, 0.05, -0.15, 0.12, 0.3]);
        let first = 3 * p.len();
        let mut plane = PlaneDistance {
            frames: &frames,
            incidences: &incidences,
            first,
            scale: 0.9,
        };
        assert!(check_jacobian(&mut plane, &x, 1e-6) < FD_BOUND);
        let spheres = [
            Sphere::about_centroid(&p[..6]),
            Sphere::about_centroid(&p[2..7]),
        ];
        let mut sphere = SphereDistance {
            spheres: &spheres,
            incidences: &incidences,
            scale: 0.9,
        };
        assert!(check_jacobian(&mut sphere, &x, 1e-6) < FD_BOUND);
    }

    #[test]
    fn a_regular_hexagon_is_planar_and_regular() {
        let p: Vec<DVec3> = (0..6)
            .map(|i| {
                let a = std::f64::consts::FRAC_PI_3 * i as f64;
                DVec3::new(a.cos(), a.sin(), 0.5 * a.cos())
            })
            .collect();
        let frames = [PolygonFrame::of(&p)];
        let incidences: Vec<Incidence> = (0..6)
            .map(|v| Incidence {
                vertex: v,
                polygon: 0,
            })
            .collect();
        // A tilted planar hexagon: its starting plane (a = b = δ = 0) fits exactly.
        let mut x: Vec<f64> = p.iter().flat_map(|q| q.to_array()).collect();
        x.extend([0.0, 0.0, 0.0]);
        let plane = PlaneDistance {
            frames: &frames,
            incidences: &incidences,
            first: 18,
            scale: 1.0,
        };
        let mut out = [1.0];
        for b in 0..6 {
            plane.evaluate(b, &x, &mut out, None);
            assert!(out[0].abs() < 1e-15, "{out:?}");
        }
        // A regular hexagon of circumradius 1: its sphere about the centroid has radius 1 and fits.
        let flat: Vec<DVec3> = p.iter().map(|q| DVec3::new(q.x, q.y, 0.0)).collect();
        let spheres = [Sphere::about_centroid(&flat)];
        assert!((spheres[0].radius - 1.0).abs() < 1e-15 && spheres[0].centre.length() < 1e-15);
        let x: Vec<f64> = flat.iter().flat_map(|q| q.to_array()).collect();
        let sphere = SphereDistance {
            spheres: &spheres,
            incidences: &incidences,
            scale: 1.0,
        };
        for b in 0..6 {
            sphere.evaluate(b, &x, &mut out, None);
            assert!(out[0].abs() < 1e-15, "{out:?}");
        }
    }
}
