//! Small exact 2D polygon helpers used by flattening, nesting and the tests.

/// A 2D point `[x, y]`.
pub type P2 = [f64; 2];

fn sub(a: P2, b: P2) -> P2 {
    [a[0] - b[0], a[1] - b[1]]
}

fn dot(a: P2, b: P2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn cross(a: P2, b: P2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Signed area (positive for counter-clockwise).
pub fn signed_area(poly: &[P2]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| cross(poly[i], poly[(i + 1) % n]))
        .sum::<f64>()
        * 0.5
}

/// Axis-aligned bounds `(min, max)`.
pub fn bounds(poly: &[P2]) -> (P2, P2) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in poly {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// `R(angle) · p + t`.
pub fn transform(p: P2, angle: f64, t: P2) -> P2 {
    let (s, c) = angle.sin_cos();
    [c * p[0] - s * p[1] + t[0], s * p[0] + c * p[1] + t[1]]
}

/// Distance from `p` to segment `ab`.
pub fn point_segment_distance(p: P2, a: P2, b: P2) -> f64 {
    let ab = sub(b, a);
    let ap = sub(p, a);
    let l2 = dot(ab, ab);
    let t = if l2 > 0.0 {
        (dot(ap, ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = [a[0] + t * ab[0], a[1] + t * ab[1]];
    dot(sub(p, q), sub(p, q)).sqrt()
}

/// Whether the closed segments `ab` and `cd` share a point (orientation test).
fn segments_intersect(a: P2, b: P2, c: P2, d: P2) -> bool {
    let d1 = cross(sub(b, a), sub(c, a));
    let d2 = cross(sub(b, a), sub(d, a));
    let d3 = cross(sub(d, c), sub(a, c));
    let d4 = cross(sub(d, c), sub(b, c));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    // Collinear touching cases are caught by the point-segment distances being 0.
    false
}

/// Distance between segments `ab` and `cd` (0 if they cross).
pub fn segment_distance(a: P2, b: P2, c: P2, d: P2) -> f64 {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    point_segment_distance(a, c, d)
        .min(point_segment_distance(b, c, d))
        .min(point_segment_distance(c, a, b))
        .min(point_segment_distance(d, a, b))
}

/// Whether `p` lies inside (or on) the simple polygon `poly` (even-odd rule).
pub fn point_in_polygon(p: P2, poly: &[P2]) -> bool {
    let n = poly.len();
    let mut inside = false;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Exact distance between two simple polygons (regions, not just outlines): 0 if
/// they overlap or one contains the other, else the smallest edge-to-edge distance.
pub fn polygon_distance(a: &[P2], b: &[P2]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::INFINITY;
    }
    if point_in_polygon(a[0], b) || point_in_polygon(b[0], a) {
        return 0.0;
    }
    let mut d = f64::INFINITY;
    for i in 0..a.len() {
        let (p, q) = (a[i], a[(i + 1) % a.len()]);
        for j in 0..b.len() {
            let (r, s) = (b[j], b[(j + 1) % b.len()]);
            d = d.min(segment_distance(p, q, r, s));
            if d == 0.0 {
                return 0.0;
            }
        }
    }
    d
}

/// Convex hull, counter-clockwise, without collinear points (monotone chain).
/// Whether the closed outline `poly` is convex (every turn the same way; collinear
/// points allowed). Relative tolerance 1e-12 of the outline's size squared.
pub fn is_convex(poly: &[P2]) -> bool {
    let n = poly.len();
    if n < 3 {
        return false;
    }
    let (lo, hi) = bounds(poly);
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let tol = 1e-12 * size * size;
    let (mut pos, mut neg) = (false, false);
    for i in 0..n {
        let (a, b, c) = (poly[i], poly[(i + 1) % n], poly[(i + 2) % n]);
        let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        pos |= cross > tol;
        neg |= cross < -tol;
    }
    !(pos && neg)
}

pub fn convex_hull(points: &[P2]) -> Vec<P2> {
    let mut pts: Vec<P2> = points.to_vec();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<P2> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &P2>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2 {
                let o = hull[hull.len() - 2];
                let a = hull[hull.len() - 1];
                if cross(sub(a, o), sub(p, o)) <= 0.0 {
                    hull.pop();
                } else {
                    break;
                }
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// The rotation (radians) that turns `poly` into the orientation of its
/// minimum-area enclosing rectangle, with the rectangle's longer side along x.
/// Every hull edge direction is a candidate (the optimum has a side on a hull edge).
pub fn min_area_rotation(poly: &[P2]) -> f64 {
    let hull = convex_hull(poly);
    if hull.len() < 3 {
        return 0.0;
    }
    let mut best = (f64::INFINITY, 0.0);
    for i in 0..hull.len() {
        let e = sub(hull[(i + 1) % hull.len()], hull[i]);
        let angle = -e[1].atan2(e[0]);
        let rotated: Vec<P2> = hull
            .iter()
            .map(|&p| transform(p, angle, [0.0; 2]))
            .collect();
        let (lo, hi) = bounds(&rotated);
        let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
        let area = w * h;
        // Strictly smaller (with a relative tolerance) so ties keep the first edge: deterministic.
        if area < best.0 * (1.0 - 1e-12) {
            best = (
                area,
                if w >= h {
                    angle
                } else {
                    angle + std::f64::consts::FRAC_PI_2
                },
            );
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_of_simple_shapes() {
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let right = [[3.0, 0.0], [4.0, 0.0], [4.0, 1.0]];
        assert_eq!(polygon_distance(&sq, &right), 2.0);
        let inner = [[0.25, 0.25], [0.75, 0.25], [0.5, 0.75]];
        assert_eq!(polygon_distance(&sq, &inner), 0.0);
        let crossing = [[0.5, -1.0], [0.6, -1.0], [0.55, 3.0]];
        assert_eq!(polygon_distance(&sq, &crossing), 0.0);
        // Diagonal gap: corner (1,1) to corner (2,2).
        let diag = [[2.0, 2.0], [3.0, 2.0], [2.0, 3.0]];
        assert!((polygon_distance(&sq, &diag) - 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn min_area_rectangle_of_a_rotated_rectangle() {
        let a = 0.3f64;
        let rect: Vec<P2> = [[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]]
            .iter()
            .map(|&p| transform(p, a, [2.0, 5.0]))
            .collect();
        let r = min_area_rotation(&rect);
        let back: Vec<P2> = rect.iter().map(|&p| transform(p, r, [0.0; 2])).collect();
        let (lo, hi) = bounds(&back);
        assert!((hi[0] - lo[0] - 4.0).abs() < 1e-12 && (hi[1] - lo[1] - 1.0).abs() < 1e-12);
    }
}
