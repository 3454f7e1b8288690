//! Arc-spline ornaments (paper Fig. 13c, 14): per vertex gap a closed G1 curve of
//! circular arcs, each tangent to the incircles it meets.
//!
//! Take an interior vertex a with sphere S_a (centre a, radius r_a) and an edge a b
//! with faces (a, p, b) before and (a, b, q) after it in the ring order. The contact
//! points t_bp and t_bq lie on the edge lines b p and b q at the same distance r_b from
//! b, so there is one circle arc from t_bp to t_bq tangent to both lines there (the
//! corner arc at b, in the plane of the two lines); it is tangent to both incircles,
//! which touch the same lines at the same points. Inversion in S_a,
//! x ↦ a + r_a² (x − a)/|x − a|², maps each incircle of a face at a to itself (the
//! incircles are orthogonal to S_a) and the corner arc to an arc near a from
//! t'_bp to t'_bq (on the rays from a through t_bp, t_bq), still tangent to both
//! incircles. Consecutive edges of a share the end point: the arc of edge a b ends at
//! t'_bq on the incircle of (a, b, q), where the arc of the next edge a q starts (its
//! corner arc at q is tangent to the same line b q at the same point). So the arcs of
//! all edges at a chain into a closed curve that touches every incircle around the gap
//! once, at the junctions, with a common tangent there: the ornament is that curve
//! chained with the incircles.
//!
//! Arcs are stored as a DXF stores them (centre, normal, radius, start angle, sweep in
//! a frame of the plane), and every measure is taken from that representation.

use cpmesh_cp::CpMesh;
use cpmesh_mesh::Topology;
use glam::DVec3;
use rayon::prelude::*;

use crate::circle::{Circle3, plane_frame};

/// A circular arc in space: from angle `start` over `sweep` (radians, positive =
/// counter-clockwise about `normal`) on the circle, angles measured from `e1` towards
/// `normal × e1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arc3 {
    pub centre: DVec3,
    pub normal: DVec3,
    pub radius: f64,
    pub e1: DVec3,
    pub start: f64,
    pub sweep: f64,
}

impl Arc3 {
    /// The point at parameter s ∈ [0, 1].
    pub fn at(&self, s: f64) -> DVec3 {
        let t = self.start + s * self.sweep;
        let e2 = self.normal.cross(self.e1);
        self.centre + (self.e1 * t.cos() + e2 * t.sin()) * self.radius
    }
    /// Unit tangent in the direction of travel at parameter s.
    pub fn tangent(&self, s: f64) -> DVec3 {
        let t = self.start + s * self.sweep;
        let e2 = self.normal.cross(self.e1);
        (e2 * t.cos() - self.e1 * t.sin()) * self.sweep.signum()
    }
    /// The arc from `a` through `m` to `b`, `None` if the three points are collinear.
    pub fn through(a: DVec3, m: DVec3, b: DVec3) -> Option<Arc3> {
        let c = Circle3::through(a, m, b)?;
        let (e1, e2) = plane_frame(c.normal, a - c.centre);
        let ang = |p: DVec3| {
            let d = p - c.centre;
            d.dot(e2).atan2(d.dot(e1))
        };
        let tau = std::f64::consts::TAU;
        // Counter-clockwise sweeps to m and to b; m must come first going that way.
        let (sm, sb) = (ang(m).rem_euclid(tau), ang(b).rem_euclid(tau));
        let sweep = if sm <= sb { sb } else { sb - tau };
        Some(Arc3 {
            centre: c.centre,
            normal: c.normal,
            radius: c.radius,
            e1,
            start: 0.0,
            sweep,
        })
    }
}

/// The angle between two vectors, accurate near 0 and π too (atan2 of |a × b| and
/// a·b; `acos` of the dot product loses half the digits near 0, a floor of ~1e-6°).
pub fn angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// Inversion in the sphere (centre, radius).
pub fn invert(x: DVec3, centre: DVec3, radius: f64) -> DVec3 {
    let d = x - centre;
    centre + d * (radius * radius / d.length_squared())
}

/// The corner arc at b: from the point at distance r along unit direction u from b to
/// the point at distance r along w, tangent to both lines there. Returns the start,
/// middle and end points.
fn corner_arc(b: DVec3, u: DVec3, w: DVec3, r: f64) -> [DVec3; 3] {
    let bis = (u + w).normalize();
    let half = 0.5 * angle(u, w);
    // Centre on the bisector at r / cos(θ/2) from b; radius r·tan(θ/2); the middle of
    // the arc is the point of the circle nearest b.
    let centre = b + bis * (r / half.cos());
    let mid = centre - bis * (r * half.tan());
    [b + u * r, mid, b + w * r]
}

/// The closed arc spline of one interior vertex: one arc per edge in ring order.
#[derive(Debug, Clone, PartialEq)]
pub struct GapSpline {
    pub vertex: u32,
    pub arcs: Vec<Arc3>,
    /// Face whose incircle the end of arc k (= start of arc k + 1) touches.
    pub junction_faces: Vec<u32>,
}

/// How well the splines do what they promise (all maxima).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct SplineQuality {
    /// Angle between the tangents of consecutive arcs at their junction (degrees).
    pub junction_angle_deg: f64,
    /// |end of arc k − start of arc k + 1| / mean edge length of the mesh.
    pub junction_gap_rel: f64,
    /// Angle between an arc's tangent at a junction and the incircle's tangent there
    /// (degrees).
    pub incircle_tangent_angle_deg: f64,
    /// Distance of a junction from the incircle it should lie on / that incircle's radius.
    pub incircle_distance_rel: f64,
}

/// Contact point of face f on its edge {x, y}.
fn face_contact(cp: &CpMesh, f: usize, x: u32, y: u32) -> DVec3 {
    let t = cp.triangles[f];
    let k = (0..3)
        .find(|&k| {
            let (p, q) = (t[k], t[(k + 1) % 3]);
            (p == x && q == y) || (p == y && q == x)
        })
        .expect("edge of the face");
    cp.geometry.contact_points[f][k]
}

/// The arc splines of every interior vertex, in vertex order (in parallel).
pub fn gap_splines(cp: &CpMesh, topo: &Topology) -> Vec<GapSpline> {
    let interior: Vec<u32> = (0..topo.n_vertices() as u32)
        .filter(|&v| !topo.is_boundary_vertex(v as usize) && topo.valence(v as usize) >= 3)
        .collect();
    interior
        .par_iter()
        .map(|&a| {
            let ai = a as usize;
            let ring = topo.ring(ai);
            let faces = topo.vertex_faces(ai);
            let k = ring.len();
            let pa = cp.positions[ai];
            let ra = cp.radii[ai];
            let mut arcs = Vec::with_capacity(k);
            let mut junction_faces = Vec::with_capacity(k);
            for j in 0..k {
                // Face j lies between ring[j] and ring[j + 1]: edge a–ring[j] has face
                // j − 1 before it and face j after it.
                let (p, b, q) = (ring[(j + k - 1) % k], ring[j], ring[(j + 1) % k]);
                let (fb, fa) = (faces[(j + k - 1) % k] as usize, faces[j] as usize);
                let pb = cp.positions[b as usize];
                let tp = face_contact(cp, fb, b, p);
                let tq = face_contact(cp, fa, b, q);
                let r = 0.5 * ((tp - pb).length() + (tq - pb).length());
                let u = (cp.positions[p as usize] - pb).normalize();
                let w = (cp.positions[q as usize] - pb).normalize();
                let pts = corner_arc(pb, u, w, r).map(|x| invert(x, pa, ra));
                let arc = Arc3::through(pts[0], pts[1], pts[2])
                    .expect("the image of a corner arc is a proper arc");
                arcs.push(arc);
                junction_faces.push(fa as u32);
            }
            GapSpline {
                vertex: a,
                arcs,
                junction_faces,
            }
        })
        .collect()
}

/// Mean edge length of the mesh.
pub fn mean_edge_length(cp: &CpMesh, topo: &Topology) -> f64 {
    topo.edges()
        .iter()
        .map(|e| (cp.positions[e.v[0] as usize] - cp.positions[e.v[1] as usize]).length())
        .sum::<f64>()
        / topo.n_edges().max(1) as f64
}

/// Measures the splines against their defining properties.
pub fn spline_quality(cp: &CpMesh, splines: &[GapSpline], mean_edge: f64) -> SplineQuality {
    let deg = |a: DVec3, b: DVec3| angle(a, b).to_degrees();
    splines
        .par_iter()
        .map(|s| {
            let mut q = SplineQuality::default();
            let k = s.arcs.len();
            for j in 0..k {
                let (a, b) = (&s.arcs[j], &s.arcs[(j + 1) % k]);
                let (end, start) = (a.at(1.0), b.at(0.0));
                q.junction_angle_deg = q
                    .junction_angle_deg
                    .max(deg(a.tangent(1.0), b.tangent(0.0)));
                q.junction_gap_rel = q.junction_gap_rel.max((end - start).length() / mean_edge);
                let inc = cp.geometry.incircles[s.junction_faces[j] as usize];
                let circle = Circle3 {
                    centre: inc.centre,
                    normal: inc.axis,
                    radius: inc.radius,
                };
                for (p, t) in [(end, a.tangent(1.0)), (start, b.tangent(0.0))] {
                    q.incircle_distance_rel =
                        q.incircle_distance_rel.max(circle.distance(p) / inc.radius);
                    let it = inc.axis.cross(p - inc.centre).normalize();
                    // Tangent lines agree when the directions are parallel or opposite.
                    let ang = deg(t, it).min(deg(t, -it));
                    q.incircle_tangent_angle_deg = q.incircle_tangent_angle_deg.max(ang);
                }
            }
            q
        })
        .reduce(SplineQuality::default, |x, y| SplineQuality {
            junction_angle_deg: x.junction_angle_deg.max(y.junction_angle_deg),
            junction_gap_rel: x.junction_gap_rel.max(y.junction_gap_rel),
            incircle_tangent_angle_deg: x
                .incircle_tangent_angle_deg
                .max(y.incircle_tangent_angle_deg),
            incircle_distance_rel: x.incircle_distance_rel.max(y.incircle_distance_rel),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arc_through_three_points_runs_from_the_first_via_the_second_to_the_third() {
        let c = Circle3 {
            centre: DVec3::new(1.0, 2.0, 3.0),
            normal: DVec3::new(0.0, 0.6, 0.8),
            radius: 2.0,
        };
        let e1 = plane_frame(c.normal, DVec3::X).0;
        for (t0, t1, t2) in [(0.1, 0.5, 1.0), (1.0, 0.5, 0.1), (5.0, 0.3, 1.0)] {
            let a = Arc3::through(c.point(e1, t0), c.point(e1, t1), c.point(e1, t2)).unwrap();
            assert!((a.at(0.0) - c.point(e1, t0)).length() < 1e-14);
            assert!((a.at(1.0) - c.point(e1, t2)).length() < 1e-14);
            // The middle point lies on the arc: some s in (0, 1) reaches it.
            let hit =
                (1..1000).any(|i| (a.at(i as f64 / 1000.0) - c.point(e1, t1)).length() < 1e-2);
            assert!(hit, "{t0} {t1} {t2}");
            // The tangent is the derivative direction.
            let d = (a.at(0.501) - a.at(0.499)).normalize();
            assert!(d.angle_between(a.tangent(0.5)) < 1e-5);
        }
    }

    #[test]
    fn inversion_maps_the_sphere_to_itself_and_swaps_in_and_out() {
        let c = DVec3::new(1.0, 0.0, 0.0);
        let p = DVec3::new(1.0, 3.0, 4.0);
        let q = invert(p, c, 2.0);
        assert!(((q - c).length() * (p - c).length() - 4.0).abs() < 1e-14);
        assert!((invert(q, c, 2.0) - p).length() < 1e-14);
    }
}

/// A circular arc in a panel's flat frame: counter-clockwise from `start` to `end`
/// (radians), as DXF and the drawing sinks take it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatArc {
    pub centre: [f64; 2],
    pub radius: f64,
    pub start: f64,
    pub end: f64,
}

/// The flat frame of a triangle panel (the frame of `cpmesh_fab::flatten_triangle`:
/// first corner at the origin, second on +x, third above): 3D point → 2D.
pub struct PanelFrame {
    origin: DVec3,
    e1: DVec3,
    e2: DVec3,
}

impl PanelFrame {
    pub fn new(t: [DVec3; 3]) -> Self {
        let e1 = (t[1] - t[0]).normalize();
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        Self {
            origin: t[0],
            e1,
            e2: n.cross(e1).normalize(),
        }
    }
    pub fn flat(&self, p: DVec3) -> DVec3 {
        let d = p - self.origin;
        DVec3::new(d.dot(self.e1), d.dot(self.e2), 0.0)
    }
    pub fn lift(&self, p: DVec3) -> DVec3 {
        self.origin + self.e1 * p.x + self.e2 * p.y
    }
}

/// The point on the far side of the line (a, b) at distances |o − a|, |o − b| from a and
/// b (unfolding a neighbouring face's corner into this plane), in 2D (z = 0).
fn unfold(a: DVec3, b: DVec3, la: f64, lb: f64, side: f64) -> DVec3 {
    let ab = b - a;
    let l = ab.length();
    let x = (la * la - lb * lb + l * l) / (2.0 * l);
    let y = (la * la - x * x).max(0.0).sqrt();
    let e1 = ab / l;
    let e2 = DVec3::new(-e1.y, e1.x, 0.0);
    a + e1 * x - e2 * (y * side)
}

/// The part of the arc `arc` (in the plane z = 0) on the side of the line (a, b) where
/// `inside` lies, as a counter-clockwise [`FlatArc`], and the point where the arc
/// crosses the line (the arc crosses it once: the intersection of circle and line whose
/// arc parameter lies in [0, 1]).
fn clip_to_side(arc: &Arc3, a: DVec3, b: DVec3, inside: DVec3) -> (FlatArc, DVec3) {
    let side = |p: DVec3| (b - a).perp_dot_xy(p - a);
    let dir = (b - a).normalize();
    let foot = a + dir * (arc.centre - a).dot(dir);
    let half = (arc.radius * arc.radius - (arc.centre - foot).length_squared())
        .max(0.0)
        .sqrt();
    let e2 = arc.normal.cross(arc.e1);
    let tau = std::f64::consts::TAU;
    let param = |x: DVec3| {
        let d = x - arc.centre;
        let t = d.dot(e2).atan2(d.dot(arc.e1));
        ((t - arc.start) * arc.sweep.signum()).rem_euclid(tau) / arc.sweep.abs()
    };
    // Distance of a parameter from [0, 1] (0 inside).
    let outside = |s: f64| {
        if s <= 1.0 {
            0.0
        } else {
            (s - 1.0).min((tau / arc.sweep.abs()) - s)
        }
    };
    let (x1, x2) = (foot + dir * half, foot - dir * half);
    let (s1, s2) = (param(x1), param(x2));
    let (cross_point, cross) = if outside(s1) <= outside(s2) {
        (x1, s1.min(1.0))
    } else {
        (x2, s2.min(1.0))
    };
    let start_in = side(arc.at(0.0)).signum() == side(inside).signum();
    let (s0, s1) = if start_in { (0.0, cross) } else { (cross, 1.0) };
    let ang = |s: f64| arc.start + s * arc.sweep;
    // Angles about +z: the arc's own frame may be upside down.
    let base = arc.e1.y.atan2(arc.e1.x);
    let up = arc.normal.z >= 0.0;
    let to_z = |t: f64| if up { base + t } else { base - t };
    let (t0, t1) = (to_z(ang(s0)), to_z(ang(s1)));
    // Travel is counter-clockwise about +z when the sweep and the normal agree.
    let ccw = (arc.sweep >= 0.0) == up;
    let (start, end) = if ccw { (t0, t1) } else { (t1, t0) };
    (
        FlatArc {
            centre: [arc.centre.x, arc.centre.y],
            radius: arc.radius,
            start: start.rem_euclid(tau),
            end: end.rem_euclid(tau),
        },
        cross_point,
    )
}

trait PerpDot {
    fn perp_dot_xy(self, o: DVec3) -> f64;
}
impl PerpDot for DVec3 {
    fn perp_dot_xy(self, o: DVec3) -> f64 {
        self.x * o.y - self.y * o.x
    }
}

/// The ornament pieces on triangle panel `f` in its [`PanelFrame`]: for every interior
/// corner a of f, the parts of a's two spline arcs that lie on f. Each arc is built in
/// the plane of f with the neighbouring face unfolded across the shared edge (an
/// isometry of the face pair), so the piece is an exact circle arc of the flat panel,
/// tangent to the panel's incircle, and meets its continuation on the neighbouring
/// panel on the shared edge.
///
/// Slot 2k + j holds the piece at corner k on the edge to corner k + 1 + j (mod 3),
/// `None` at boundary corners.
pub fn panel_pieces(cp: &CpMesh, topo: &Topology, f: usize) -> PanelOrnament {
    let t = cp.triangles[f];
    let corners = t.map(|i| cp.positions[i as usize]);
    let frame = PanelFrame::new(corners);
    let flat = corners.map(|p| frame.flat(p));
    let mut out = PanelOrnament::default();
    for k in 0..3 {
        let a = t[k];
        if topo.is_boundary_vertex(a as usize) {
            continue;
        }
        let ra = cp.radii[a as usize];
        // The two edges of f at a: to the corner after a and to the corner before it.
        for (j, (bk, ck)) in [((k + 1) % 3, (k + 2) % 3), ((k + 2) % 3, (k + 1) % 3)]
            .into_iter()
            .enumerate()
        {
            let (b, c) = (t[bk], t[ck]);
            let e = topo.find_edge(a, b).expect("edge of f") as usize;
            let ed = &topo.edges()[e];
            let Some(side) = (0..2).find(|&s| ed.faces[s].is_some_and(|g| g as usize != f)) else {
                continue;
            };
            let (h, o) = (ed.faces[side].unwrap() as usize, ed.opposite[side].unwrap());
            let po = cp.positions[o as usize];
            let (a2, b2, c2) = (flat[k], flat[bk], flat[ck]);
            let o2 = unfold(
                a2,
                b2,
                (po - corners[k]).length(),
                (po - corners[bk]).length(),
                (b2 - a2).perp_dot_xy(c2 - a2).signum(),
            );
            // Corner arc at b between the lines b→o and b→c, at the mean tangent length.
            let pb = corners[bk];
            let r = 0.5
                * ((face_contact(cp, f, b, c) - pb).length()
                    + (face_contact(cp, h, b, o) - pb).length());
            let u = (o2 - b2).normalize();
            let w = (c2 - b2).normalize();
            let pts = corner_arc(b2, u, w, r).map(|x| invert(x, a2, ra));
            let Some(arc) = Arc3::through(pts[0], pts[1], pts[2]) else {
                continue;
            };
            let (piece, x) = clip_to_side(&arc, a2, b2, c2);
            out.slots[2 * k + j] = Some(PanelPiece {
                arc: piece,
                seam: frame.lift(x),
            });
        }
    }
    out
}

/// One ornament piece on a panel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PanelPiece {
    pub arc: FlatArc,
    /// Where the piece meets the panel's edge, in 3D.
    pub seam: DVec3,
}

/// The ornament pieces of one panel, by corner and edge (see [`panel_pieces`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PanelOrnament {
    pub slots: [Option<PanelPiece>; 6],
}

impl PanelOrnament {
    pub fn arcs(&self) -> impl Iterator<Item = &FlatArc> {
        self.slots.iter().flatten().map(|p| &p.arc)
    }
    pub fn len(&self) -> usize {
        self.slots.iter().flatten().count()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Where panel pieces of neighbouring panels meet on their shared edge: the largest
/// distance (in 3D, over the mean edge length) between the seam end of a piece and the
/// seam end of the same spline arc on the panel across that edge. 0 for an exact CP
/// mesh up to round-off.
pub fn panel_seam_gap(
    cp: &CpMesh,
    topo: &Topology,
    pieces: &[PanelOrnament],
    mean_edge: f64,
) -> f64 {
    (0..pieces.len())
        .into_par_iter()
        .map(|f| {
            let t = cp.triangles[f];
            let mut worst = 0.0f64;
            for k in 0..3 {
                for j in 0..2 {
                    let Some(p) = pieces[f].slots[2 * k + j] else {
                        continue;
                    };
                    let (a, b) = (t[k], t[(k + 1 + j) % 3]);
                    let e = &topo.edges()[topo.find_edge(a, b).expect("edge") as usize];
                    let Some(h) = e.faces.iter().flatten().copied().find(|&g| g as usize != f)
                    else {
                        continue;
                    };
                    let th = cp.triangles[h as usize];
                    let ka = th.iter().position(|&v| v == a).expect("corner");
                    let jb = if th[(ka + 1) % 3] == b { 0 } else { 1 };
                    let q = pieces[h as usize].slots[2 * ka + jb].expect("the piece across");
                    worst = worst.max((q.seam - p.seam).length() / mean_edge);
                }
            }
            worst
        })
        .reduce(|| 0.0, f64::max)
}
