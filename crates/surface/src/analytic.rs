//! Analytic reference surfaces for demos and tests: plane, sphere, height fields.

use crate::{BoundaryProjection, ReferenceSurface, SurfaceProjection};
use glam::{DVec2, DVec3};

/// The infinite plane z = 0 restricted to an optional domain (the domain gives ∂Φ).
#[derive(Debug, Clone)]
pub struct Plane {
    pub domain: Option<Domain>,
}

/// The sphere |x - centre| = radius (closed: no boundary).
#[derive(Debug, Clone)]
pub struct Sphere {
    pub centre: DVec3,
    pub radius: f64,
}

/// Parameter domain of a height field: its boundary curve, lifted to the surface, is ∂Φ.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Domain {
    /// x² + y² ≤ radius²: a smooth boundary without corners.
    Disk { radius: f64 },
    /// |x| ≤ half_x, |y| ≤ half_y: four corners.
    Rectangle { half_x: f64, half_y: f64 },
}

/// Height functions with exact first and second derivatives.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Height {
    Flat,
    /// z = a (x² − y²) / s²·... here `z = curvature/2 · (x² − y²)`.
    Saddle {
        curvature: f64,
    },
    /// z = amplitude · exp(−(x² + y²)/width²).
    Bump {
        amplitude: f64,
        width: f64,
    },
    /// z = amplitude · sin(x/wavelength)·cos(y/wavelength).
    Waves {
        amplitude: f64,
        wavelength: f64,
    },
}

impl Height {
    /// (value, gradient, Hessian [fxx, fxy, fyy]).
    pub fn eval(&self, x: f64, y: f64) -> (f64, DVec2, [f64; 3]) {
        match *self {
            Height::Flat => (0.0, DVec2::ZERO, [0.0; 3]),
            Height::Saddle { curvature: c } => (
                0.5 * c * (x * x - y * y),
                DVec2::new(c * x, -c * y),
                [c, 0.0, -c],
            ),
            Height::Bump {
                amplitude: a,
                width: w,
            } => {
                let w2 = w * w;
                let e = a * (-(x * x + y * y) / w2).exp();
                let gx = -2.0 * x / w2 * e;
                let gy = -2.0 * y / w2 * e;
                let fxx = (4.0 * x * x / (w2 * w2) - 2.0 / w2) * e;
                let fyy = (4.0 * y * y / (w2 * w2) - 2.0 / w2) * e;
                let fxy = 4.0 * x * y / (w2 * w2) * e;
                (e, DVec2::new(gx, gy), [fxx, fxy, fyy])
            }
            Height::Waves {
                amplitude: a,
                wavelength: l,
            } => {
                let (sx, cx) = (x / l).sin_cos();
                let (sy, cy) = (y / l).sin_cos();
                let l2 = l * l;
                (
                    a * sx * cy,
                    DVec2::new(a * cx * cy / l, -a * sx * sy / l),
                    [-a * sx * cy / l2, -a * cx * sy / l2, -a * sx * cy / l2],
                )
            }
        }
    }
}

/// The graph z = h(x, y) over a domain.
#[derive(Debug, Clone)]
pub struct HeightField {
    pub height: Height,
    pub domain: Domain,
}

impl HeightField {
    pub fn new(height: Height, domain: Domain) -> Self {
        Self { height, domain }
    }
    pub fn height(&self, x: f64, y: f64) -> f64 {
        self.height.eval(x, y).0
    }
    pub fn point(&self, u: DVec2) -> DVec3 {
        DVec3::new(u.x, u.y, self.height(u.x, u.y))
    }
    pub fn normal(&self, u: DVec2) -> DVec3 {
        let (_, g, _) = self.height.eval(u.x, u.y);
        DVec3::new(-g.x, -g.y, 1.0).normalize()
    }

    /// Closest point on the graph: Newton on ½|S(u) − p|², started at the vertical foot
    /// point. The graph is unbounded (the domain only defines ∂Φ) so the projection of
    /// a vertex slightly outside the domain stays well defined.
    fn project_param(&self, p: DVec3) -> DVec2 {
        let mut u = DVec2::new(p.x, p.y);
        for _ in 0..50 {
            let (h, g, [hxx, hxy, hyy]) = self.height.eval(u.x, u.y);
            let d = DVec3::new(u.x, u.y, h) - p;
            // S_u = (1,0,gx), S_v = (0,1,gy); gradient of ½|d|² and its Hessian.
            let grad = DVec2::new(d.x + d.z * g.x, d.y + d.z * g.y);
            let a11 = 1.0 + g.x * g.x + d.z * hxx;
            let a12 = g.x * g.y + d.z * hxy;
            let a22 = 1.0 + g.y * g.y + d.z * hyy;
            let det = a11 * a22 - a12 * a12;
            let step = if det > 1e-12 * (a11.abs() + a22.abs()).powi(2) && a11 > 0.0 {
                DVec2::new(a22 * grad.x - a12 * grad.y, a11 * grad.y - a12 * grad.x) / det
            } else {
                // Far from the surface on the concave side the Hessian may be indefinite:
                // fall back to a Gauss-Newton step (drop the curvature terms).
                let b11 = 1.0 + g.x * g.x;
                let b12 = g.x * g.y;
                let b22 = 1.0 + g.y * g.y;
                let bdet = b11 * b22 - b12 * b12;
                DVec2::new(b22 * grad.x - b12 * grad.y, b11 * grad.y - b12 * grad.x) / bdet
            };
            u -= step;
            if step.length() <= 1e-15 * (1.0 + u.length()) {
                break;
            }
        }
        u
    }

    fn boundary_curve(&self, t: f64) -> (DVec3, DVec3, DVec3) {
        // Returns (C, C', C'') for the disk boundary at angle t.
        let Domain::Disk { radius: r } = self.domain else {
            unreachable!()
        };
        let (s, c) = t.sin_cos();
        let (x, y) = (r * c, r * s);
        let (dx, dy) = (-r * s, r * c);
        let (ddx, ddy) = (-r * c, -r * s);
        let (h, g, [hxx, hxy, hyy]) = self.height.eval(x, y);
        let dz = g.x * dx + g.y * dy;
        let ddz = hxx * dx * dx + 2.0 * hxy * dx * dy + hyy * dy * dy + g.x * ddx + g.y * ddy;
        (
            DVec3::new(x, y, h),
            DVec3::new(dx, dy, dz),
            DVec3::new(ddx, ddy, ddz),
        )
    }

    /// Closest point on a straight side x = const (axis 0) or y = const (axis 1) lifted to
    /// the graph, parameter clamped to the side.
    fn project_side(
        &self,
        p: DVec3,
        fixed_axis: usize,
        fixed: f64,
        lo: f64,
        hi: f64,
    ) -> (DVec3, DVec3) {
        let at = |s: f64| -> (DVec3, DVec3, DVec3) {
            let (x, y, dx, dy) = if fixed_axis == 0 {
                (fixed, s, 0.0, 1.0)
            } else {
                (s, fixed, 1.0, 0.0)
            };
            let (h, g, [hxx, hxy, hyy]) = self.height.eval(x, y);
            let dz = g.x * dx + g.y * dy;
            let ddz = hxx * dx * dx + 2.0 * hxy * dx * dy + hyy * dy * dy;
            (
                DVec3::new(x, y, h),
                DVec3::new(dx, dy, dz),
                DVec3::new(0.0, 0.0, ddz),
            )
        };
        // max/min rather than clamp: clamp panics on a NaN or inverted bound, and a
        // library caller can build a domain from any numbers.
        let within = |s: f64| s.max(lo).min(hi);
        let mut s = within(if fixed_axis == 0 { p.y } else { p.x });
        for _ in 0..50 {
            let (c, d1, d2) = at(s);
            let f = (c - p).dot(d1);
            let df = d1.dot(d1) + (c - p).dot(d2);
            let step = if df > 0.0 { f / df } else { f / d1.dot(d1) };
            let next = within(s - step);
            let moved = (next - s).abs();
            s = next;
            if moved <= 1e-15 * (1.0 + s.abs()) {
                break;
            }
        }
        let (c, d1, _) = at(s);
        (c, d1.normalize())
    }
}

impl ReferenceSurface for HeightField {
    fn project(&self, p: DVec3) -> SurfaceProjection {
        let u = self.project_param(p);
        SurfaceProjection {
            point: self.point(u),
            normal: self.normal(u),
        }
    }

    fn project_boundary(&self, p: DVec3) -> Option<BoundaryProjection> {
        match self.domain {
            Domain::Disk { .. } => {
                let mut t = p.y.atan2(p.x);
                for _ in 0..50 {
                    let (c, d1, d2) = self.boundary_curve(t);
                    let f = (c - p).dot(d1);
                    let df = d1.dot(d1) + (c - p).dot(d2);
                    let step = if df > 0.0 { f / df } else { f / d1.dot(d1) };
                    t -= step;
                    if step.abs() <= 1e-16 * (1.0 + t.abs()) {
                        break;
                    }
                }
                let (c, d1, _) = self.boundary_curve(t);
                Some(BoundaryProjection {
                    point: c,
                    tangent: d1.normalize(),
                })
            }
            Domain::Rectangle { half_x, half_y } => {
                let sides = [
                    self.project_side(p, 0, -half_x, -half_y, half_y),
                    self.project_side(p, 0, half_x, -half_y, half_y),
                    self.project_side(p, 1, -half_y, -half_x, half_x),
                    self.project_side(p, 1, half_y, -half_x, half_x),
                ];
                let (point, tangent) = sides.into_iter().min_by(|a, b| {
                    (a.0 - p)
                        .length_squared()
                        .total_cmp(&(b.0 - p).length_squared())
                })?;
                Some(BoundaryProjection { point, tangent })
            }
        }
    }

    fn boundary_corners(&self, _min_turn: f64) -> Vec<DVec3> {
        match self.domain {
            Domain::Disk { .. } => Vec::new(),
            Domain::Rectangle { half_x, half_y } => {
                [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .iter()
                    .map(|&(sx, sy)| self.point(DVec2::new(sx * half_x, sy * half_y)))
                    .collect()
            }
        }
    }

    fn describe(&self) -> String {
        format!("height field {:?} over {:?}", self.height, self.domain)
    }
}

impl ReferenceSurface for Plane {
    fn project(&self, p: DVec3) -> SurfaceProjection {
        SurfaceProjection {
            point: DVec3::new(p.x, p.y, 0.0),
            normal: DVec3::Z,
        }
    }
    fn project_boundary(&self, p: DVec3) -> Option<BoundaryProjection> {
        let hf = HeightField::new(Height::Flat, self.domain?);
        hf.project_boundary(p)
    }
    fn boundary_corners(&self, min_turn: f64) -> Vec<DVec3> {
        match self.domain {
            Some(d) => HeightField::new(Height::Flat, d).boundary_corners(min_turn),
            None => Vec::new(),
        }
    }
    fn describe(&self) -> String {
        format!("plane z = 0 over {:?}", self.domain)
    }
}

impl ReferenceSurface for Sphere {
    fn project(&self, p: DVec3) -> SurfaceProjection {
        let d = p - self.centre;
        // The centre itself has no unique foot point; any direction is a closest point.
        let n = if d.length_squared() > 0.0 {
            d.normalize()
        } else {
            DVec3::Z
        };
        SurfaceProjection {
            point: self.centre + n * self.radius,
            normal: n,
        }
    }
    fn project_boundary(&self, _p: DVec3) -> Option<BoundaryProjection> {
        None
    }
    fn describe(&self) -> String {
        format!(
            "sphere centre {:?} radius {}",
            self.centre.to_array(),
            self.radius
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The foot point must satisfy the first-order condition: p − π(p) is parallel to the
    /// normal. Newton converges quadratically, so we ask for ~1e-12 of the model size.
    #[test]
    fn height_field_projection_is_orthogonal() {
        for height in [
            Height::Saddle { curvature: 0.05 },
            Height::Bump {
                amplitude: 8.0,
                width: 15.0,
            },
            Height::Waves {
                amplitude: 3.0,
                wavelength: 7.0,
            },
        ] {
            let hf = HeightField::new(height, Domain::Disk { radius: 25.0 });
            for i in 0..50 {
                let t = i as f64 * 0.37;
                let p = DVec3::new(
                    20.0 * t.sin(),
                    18.0 * (1.3 * t).cos(),
                    2.0 * (0.7 * t).sin(),
                );
                let pr = hf.project(p);
                let d = p - pr.point;
                let tangential = (d - pr.normal * d.dot(pr.normal)).length();
                assert!(
                    tangential < 1e-10,
                    "{height:?}: tangential residual {tangential}"
                );
                assert!((pr.point.z - hf.height(pr.point.x, pr.point.y)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn boundary_projection_is_orthogonal_to_tangent() {
        let hf = HeightField::new(
            Height::Bump {
                amplitude: 8.0,
                width: 15.0,
            },
            Domain::Disk { radius: 25.0 },
        );
        for i in 0..40 {
            let t = i as f64 * 0.5;
            let p = DVec3::new(27.0 * t.cos(), 23.0 * t.sin(), 1.0);
            let b = hf.project_boundary(p).unwrap();
            assert!(((b.point.x.powi(2) + b.point.y.powi(2)).sqrt() - 25.0).abs() < 1e-12);
            assert!((p - b.point).dot(b.tangent).abs() < 1e-10);
        }
        let rect = HeightField::new(
            Height::Saddle { curvature: 0.02 },
            Domain::Rectangle {
                half_x: 20.0,
                half_y: 10.0,
            },
        );
        let b = rect.project_boundary(DVec3::new(5.0, 12.0, 0.0)).unwrap();
        assert!((b.point.y - 10.0).abs() < 1e-12);
        assert!((DVec3::new(5.0, 12.0, 0.0) - b.point).dot(b.tangent).abs() < 1e-10);
        assert_eq!(rect.boundary_corners(0.5).len(), 4);
    }

    #[test]
    fn sphere_projection() {
        let s = Sphere {
            centre: DVec3::new(1.0, 2.0, 3.0),
            radius: 10.0,
        };
        let pr = s.project(DVec3::new(1.0, 2.0, 20.0));
        assert!((pr.point - DVec3::new(1.0, 2.0, 13.0)).length() < 1e-12);
        assert!(s.project_boundary(DVec3::ZERO).is_none());
    }
}
