//! Planar polygon panels (quads, hexagons, ...) in 3D: how far from planar they are,
//! the coplanarity residual optimizers drive to zero, exact flattening, and the 3D OBJ
//! with one group per part id.
//!
//! Definitions used by the panel generators and their metrics:
//!
//! * **non-planarity** of a polygon ([`polygon_nonplanarity`]): the largest distance
//!   between the two crossing diagonals of any four of its vertices (for a quad: its
//!   two diagonals), divided by the polygon's mean edge length. Zero exactly when all
//!   vertices lie in one plane (for polygons whose diagonals are not parallel, i.e.
//!   any convex polygon). Triangles are 0.
//! * **flattening** ([`flatten_polygon`]): the polygon is projected orthogonally onto
//!   the plane through its vertex centroid with Newell's (area-weighted) normal and
//!   written in an orthonormal frame of that plane. The out-of-plane residual of a
//!   nearly planar polygon is thereby shared by all vertices, each moving by its own
//!   signed distance to that plane (the distances sum to zero); lengths change only
//!   to second order in the non-planarity.
//! * **flattening error** ([`flattening_error_polygon`]): the largest change of any
//!   distance between two vertices (edges and diagonals) from 3D to 2D, divided by the
//!   polygon's diameter (its largest vertex distance).

use std::fmt::Write as _;

use glam::DVec3;

use crate::FlatPart;
use crate::geom::signed_area;

/// Six times the signed volume of the tetrahedron (p0, p1, p2, p3):
/// det[p1 − p0, p2 − p0, p3 − p0], and its gradient with respect to each point.
///
/// Zero exactly when the four points are coplanar; divided by (length scale)³ it is the
/// planarity residual of a four-point panel. Near a planar quad it equals the distance
/// between the diagonals (p0 p2) and (p1 p3) times |(p2 − p0) × (p3 − p1)|.
pub fn coplanarity(p: [DVec3; 4]) -> (f64, [DVec3; 4]) {
    let (a, b, c) = (p[1] - p[0], p[2] - p[0], p[3] - p[0]);
    let (ga, gb, gc) = (b.cross(c), c.cross(a), a.cross(b));
    (a.dot(ga), [-(ga + gb + gc), ga, gb, gc])
}

/// Distance between the lines (a, c) and (b, d); 0 for (nearly) parallel lines.
fn diagonal_distance(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    let (u, v) = (c - a, d - b);
    let n = u.cross(v);
    let nl = n.length();
    if nl <= f64::EPSILON * u.length() * v.length() {
        return 0.0;
    }
    ((b - a).dot(n) / nl).abs()
}

/// Mean edge length of a closed polygon.
pub fn mean_edge_length(poly: &[DVec3]) -> f64 {
    let k = poly.len();
    if k == 0 {
        return 0.0;
    }
    (0..k)
        .map(|i| (poly[(i + 1) % k] - poly[i]).length())
        .sum::<f64>()
        / k as f64
}

/// Non-planarity of a closed polygon (see the module doc): the largest distance between
/// the crossing diagonals (i, k) and (j, l) over all vertex quadruples i < j < k < l,
/// divided by the mean edge length. 0 for triangles.
pub fn polygon_nonplanarity(poly: &[DVec3]) -> f64 {
    let n = poly.len();
    let size = mean_edge_length(poly);
    if n < 4 || size == 0.0 {
        return 0.0;
    }
    let mut worst = 0.0f64;
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                for l in k + 1..n {
                    worst = worst.max(diagonal_distance(poly[i], poly[j], poly[k], poly[l]));
                }
            }
        }
    }
    worst / size
}

/// Newell's normal of a closed polygon (twice its vector area): exact for planar
/// polygons, and the area-weighted mean normal of nearly planar ones.
pub fn newell_normal(poly: &[DVec3]) -> DVec3 {
    let n = poly.len();
    (0..n).map(|i| poly[i].cross(poly[(i + 1) % n])).sum()
}

/// Flatten a (nearly) planar polygon: orthogonal projection onto the plane through its
/// vertex centroid with Newell's normal, coordinates in a frame of that plane whose x
/// axis runs along the first edge. The 2D polygon is counter-clockwise when the 3D
/// polygon is counter-clockwise seen from its normal side. `None` for a degenerate
/// polygon (fewer than three vertices, zero area or non-finite).
pub fn flatten_polygon(poly: &[DVec3]) -> Option<Vec<[f64; 2]>> {
    if poly.len() < 3 || !poly.iter().all(|p| p.is_finite()) {
        return None;
    }
    let normal = newell_normal(poly);
    let m = normal.try_normalize()?;
    let centroid = poly.iter().copied().sum::<DVec3>() / poly.len() as f64;
    let first = poly[1] - poly[0];
    let e1 = (first - first.dot(m) * m).try_normalize()?;
    let e2 = m.cross(e1);
    let flat: Vec<[f64; 2]> = poly
        .iter()
        .map(|&p| {
            let r = p - centroid;
            [r.dot(e1), r.dot(e2)]
        })
        .collect();
    (signed_area(&flat) > 0.0).then_some(flat)
}

/// Flattening error (see the module doc): max over vertex pairs |d₂ − d₃| / diameter.
pub fn flattening_error_polygon(poly: &[DVec3], flat: &[[f64; 2]]) -> f64 {
    let n = poly.len().min(flat.len());
    let (mut worst, mut diameter) = (0.0f64, 0.0f64);
    for i in 0..n {
        for j in i + 1..n {
            let l3 = (poly[j] - poly[i]).length();
            let l2 = (flat[j][0] - flat[i][0]).hypot(flat[j][1] - flat[i][1]);
            worst = worst.max((l2 - l3).abs());
            diameter = diameter.max(l3);
        }
    }
    if diameter == 0.0 {
        0.0
    } else {
        worst / diameter
    }
}

/// A flat part from a (nearly) planar 3D polygon: [`flatten_polygon`] as the outline,
/// its [`flattening_error_polygon`] as the part's flatness error. `None` for a
/// degenerate polygon.
pub fn polygon_part(id: String, kind: &str, poly: &[DVec3]) -> Option<FlatPart> {
    let outline = flatten_polygon(poly)?;
    let flatness_error = flattening_error_polygon(poly, &outline);
    Some(FlatPart {
        id,
        kind: kind.into(),
        outline,
        engrave_circles: Vec::new(),
        engrave_lines: Vec::new(),
        drill_marks: Vec::new(),
        flatness_error,
        arcs: Vec::new(),
    })
}

/// A 3D model of polygon panels as OBJ text: `vertices` once, then one group per panel
/// (named by its part id) with its face, so a part is found on the model by its label.
pub fn polygons_obj(comment: &str, vertices: &[DVec3], panels: &[(String, Vec<u32>)]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {comment}");
    let _ = writeln!(s, "# one group per panel, named by its part id");
    for p in vertices {
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    for (id, face) in panels {
        let _ = writeln!(s, "g {id}");
        let idx: Vec<String> = face.iter().map(|&i| (i + 1).to_string()).collect();
        let _ = writeln!(s, "f {}", idx.join(" "));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hexagon(z: [f64; 6]) -> Vec<DVec3> {
        (0..6)
            .map(|i| {
                let a = std::f64::consts::FRAC_PI_3 * i as f64;
                DVec3::new(2.0 * a.cos(), 2.0 * a.sin(), z[i])
            })
            .collect()
    }

    #[test]
    fn coplanarity_gradient_matches_differences() {
        let p = [
            DVec3::new(0.1, 0.2, 0.3),
            DVec3::new(1.3, -0.2, 0.5),
            DVec3::new(0.9, 1.1, -0.4),
            DVec3::new(-0.3, 0.8, 0.7),
        ];
        let (v, g) = coplanarity(p);
        let h = 1e-6;
        for k in 0..4 {
            for c in 0..3 {
                let (mut pp, mut pm) = (p, p);
                pp[k][c] += h;
                pm[k][c] -= h;
                let fd = (coplanarity(pp).0 - coplanarity(pm).0) / (2.0 * h);
                // The determinant is cubic: central differences are exact up to h² terms
                // (~1e-12) and rounding (~1e-10 here); a wrong entry is off by O(1).
                assert!((fd - g[k][c]).abs() < 1e-8, "{k} {c}: {fd} vs {}", g[k][c]);
            }
        }
        assert!(v.abs() > 0.1);
    }

    #[test]
    fn planar_polygons_measure_zero_and_flatten_exactly() {
        // A planar hexagon, tilted: non-planarity and flattening error at round-off.
        let rot = glam::DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 0.7);
        let hex: Vec<DVec3> = hexagon([0.0; 6])
            .iter()
            .map(|&p| rot * p + DVec3::ONE)
            .collect();
        assert!(polygon_nonplanarity(&hex) < 1e-15);
        let flat = flatten_polygon(&hex).unwrap();
        assert!(flattening_error_polygon(&hex, &flat) < 1e-15);
        assert!((signed_area(&flat) - 6.0 * 3f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn a_lifted_vertex_is_measured() {
        // Vertex 0 lifted by 0.01 with mean edge length 2: the diagonals (0,2)–(1,3)
        // pass at 0.01·(1/2)… distance; the measure is positive and of that order.
        let mut z = [0.0; 6];
        z[0] = 0.01;
        let np = polygon_nonplanarity(&hexagon(z));
        assert!(np > 1e-3 && np < 0.01, "{np}");
        // A quad: the diagonals' distance / mean edge length, as for beam plates.
        let q = [DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.1), DVec3::Y];
        // Diagonals (0,0,0)-(1,1,0.1) and (1,0,0)-(0,1,0): distance 0.05/√(1.01)·…
        let expect = {
            let n = (q[2] - q[0]).cross(q[3] - q[1]);
            ((q[1] - q[0]).dot(n) / n.length()).abs() / mean_edge_length(&q)
        };
        assert!((polygon_nonplanarity(&q) - expect).abs() < 1e-15);
        // Flattening a nearly planar polygon changes lengths to second order only.
        let mut z = [0.0; 6];
        z[2] = 1e-5;
        let hex = hexagon(z);
        let flat = flatten_polygon(&hex).unwrap();
        assert!(flattening_error_polygon(&hex, &flat) < 1e-9);
    }

    #[test]
    fn obj_has_a_group_per_panel() {
        let s = polygons_obj(
            "test",
            &hexagon([0.0; 6]),
            &[
                ("A1".into(), vec![0, 1, 2]),
                ("A2".into(), vec![0, 2, 3, 4]),
            ],
        );
        assert!(s.contains("g A1\nf 1 2 3\n") && s.contains("g A2\nf 1 3 4 5\n"));
    }
}
