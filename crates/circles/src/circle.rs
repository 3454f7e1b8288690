//! Circles in space and the two shape measures of polygons the circle stages report.

use glam::DVec3;

/// A circle in space: centre, unit normal of its plane, radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle3 {
    pub centre: DVec3,
    pub normal: DVec3,
    pub radius: f64,
}

impl Circle3 {
    /// The circle through three points, `None` when they are (nearly) collinear.
    ///
    /// With u = b − a, v = c − a, w = u × v the centre is
    /// a + (|v|² w × u + |u|² v × w) / (2|w|²): equidistant from a, b, c and in their plane.
    pub fn through(a: DVec3, b: DVec3, c: DVec3) -> Option<Circle3> {
        let (u, v) = (b - a, c - a);
        let w = u.cross(v);
        let w2 = w.length_squared();
        if w2 <= 1e-30 * u.length_squared() * v.length_squared() || w2 == 0.0 {
            return None;
        }
        let off = (w.cross(u) * v.length_squared() + v.cross(w) * u.length_squared()) / (2.0 * w2);
        Some(Circle3 {
            centre: a + off,
            normal: w / w2.sqrt(),
            radius: off.length(),
        })
    }

    /// Euclidean distance of `p` from the circle (as a curve): with h the height of p
    /// over the circle's plane and ρ its distance from the axis, √((ρ − R)² + h²).
    pub fn distance(&self, p: DVec3) -> f64 {
        let d = p - self.centre;
        let h = d.dot(self.normal);
        let rho = (d - h * self.normal).length();
        ((rho - self.radius).powi(2) + h * h).sqrt()
    }

    /// The point of the circle at angle `theta` from the in-plane unit direction `e1`.
    pub fn point(&self, e1: DVec3, theta: f64) -> DVec3 {
        let e2 = self.normal.cross(e1);
        self.centre + (e1 * theta.cos() + e2 * theta.sin()) * self.radius
    }
}

/// Non-planarity of a quad: the distance between the lines of its two diagonals over
/// its mean edge length (0 exactly when the four points lie in a plane; parallel
/// diagonals, possible only for a degenerate quad, count as planar).
pub fn quad_nonplanarity(q: [DVec3; 4]) -> f64 {
    let n = (q[2] - q[0]).cross(q[3] - q[1]);
    let mean_edge = (0..4)
        .map(|k| (q[(k + 1) % 4] - q[k]).length())
        .sum::<f64>()
        / 4.0;
    let nl = n.length();
    if nl == 0.0 || mean_edge == 0.0 {
        return 0.0;
    }
    (q[1] - q[0]).dot(n).abs() / nl / mean_edge
}

/// Non-planarity of a polygon: the largest distance of a vertex from the plane through
/// the centroid with the Newell normal, over the mean edge length.
pub fn polygon_nonplanarity(p: &[DVec3]) -> f64 {
    if p.len() < 4 {
        return 0.0;
    }
    let (c, n) = newell_plane(p);
    let mean_edge = mean_edge(p);
    p.iter().map(|&x| (x - c).dot(n).abs()).fold(0.0, f64::max) / mean_edge
}

/// Concyclicity error of points meant to lie on one circle: the largest distance of a
/// point from the circle through three others, over that circle's radius, taken over
/// every choice of the left-out point of a quad (every point for longer lists: the
/// circle through the first, a middle and a late point). 0 for three points.
pub fn concyclicity(p: &[DVec3]) -> f64 {
    let n = p.len();
    if n < 4 {
        return 0.0;
    }
    let (i, j, k) = (0, n / 3, (2 * n) / 3);
    let mut worst = 0.0f64;
    for skip in 0..n.min(4) {
        // For a quad each of the four points is tested against the other three.
        let (a, b, c) = if n == 4 {
            let o: Vec<usize> = (0..4).filter(|&x| x != skip).collect();
            (o[0], o[1], o[2])
        } else {
            (i, j, k)
        };
        let Some(circle) = Circle3::through(p[a], p[b], p[c]) else {
            return f64::INFINITY;
        };
        for (m, &x) in p.iter().enumerate() {
            if m != a && m != b && m != c {
                worst = worst.max(circle.distance(x) / circle.radius);
            }
        }
        if n != 4 {
            break;
        }
    }
    worst
}

/// Centroid and unit Newell normal of a polygon (the normal of the best plane for a
/// nearly planar polygon, oriented by the polygon's winding).
pub fn newell_plane(p: &[DVec3]) -> (DVec3, DVec3) {
    let c = p.iter().copied().sum::<DVec3>() / p.len() as f64;
    let mut n = DVec3::ZERO;
    for k in 0..p.len() {
        let (a, b) = (p[k] - c, p[(k + 1) % p.len()] - c);
        n += a.cross(b);
    }
    (c, n.normalize_or(DVec3::Z))
}

/// Mean edge length of a closed polygon.
pub fn mean_edge(p: &[DVec3]) -> f64 {
    (0..p.len())
        .map(|k| (p[(k + 1) % p.len()] - p[k]).length())
        .sum::<f64>()
        / p.len() as f64
}

/// An orthonormal in-plane frame (e1, e2) for unit normal `n`, e1 towards `toward`
/// projected into the plane (any in-plane direction if that projection vanishes).
pub fn plane_frame(n: DVec3, toward: DVec3) -> (DVec3, DVec3) {
    let t = toward - toward.dot(n) * n;
    let e1 = if t.length_squared() > 1e-300 {
        t.normalize()
    } else {
        n.any_orthonormal_vector()
    };
    (e1, n.cross(e1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_through_three_points_of_a_known_circle() {
        let c = DVec3::new(1.0, -2.0, 0.5);
        let n = DVec3::new(1.0, 1.0, 1.0).normalize();
        let (e1, e2) = plane_frame(n, DVec3::X);
        let at = |t: f64| c + (e1 * t.cos() + e2 * t.sin()) * 3.0;
        let k = Circle3::through(at(0.1), at(2.0), at(4.0)).unwrap();
        assert!((k.centre - c).length() < 1e-14);
        assert!((k.radius - 3.0).abs() < 1e-14);
        assert!(k.normal.cross(n).length() < 1e-14);
        assert!(k.distance(at(5.5)) < 1e-14);
        // A point 0.5 above the circle: distance 0.5.
        assert!((k.distance(at(1.0) + n * 0.5) - 0.5).abs() < 1e-14);
        assert!(Circle3::through(DVec3::ZERO, DVec3::X, 2.0 * DVec3::X).is_none());
    }

    #[test]
    fn concyclic_and_planar_quads_measure_zero_and_others_do_not() {
        let c = Circle3 {
            centre: DVec3::ZERO,
            normal: DVec3::Z,
            radius: 2.0,
        };
        let q = [0.0, 1.0, 2.5, 4.0].map(|t| c.point(DVec3::X, t));
        assert!(concyclicity(&q) < 1e-15);
        assert!(quad_nonplanarity(q) < 1e-15);
        // A planar square with one corner pulled outwards by 0.1: not concyclic.
        let mut s = [DVec3::X, DVec3::Y, -DVec3::X, -DVec3::Y];
        s[0] *= 1.1;
        assert!(concyclicity(&s) > 0.04);
        assert!(quad_nonplanarity(s) < 1e-15);
        // Lift one corner by 0.2: the diagonal through it passes 0.1 above the other
        // at slope 0.1, so the lines are 0.1·cos(atan 0.1) = 0.1/√1.01 apart.
        s[0] = DVec3::new(1.0, 0.0, 0.2);
        let want = 0.1 / 1.01f64.sqrt() / mean_edge(&s);
        assert!((quad_nonplanarity(s) - want).abs() < 1e-15);
        assert!(polygon_nonplanarity(&s) > 0.0);
    }
}
