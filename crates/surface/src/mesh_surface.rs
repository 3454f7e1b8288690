//! A triangle mesh as reference surface: closest points through parry's BVH.

use crate::{
    BoundaryProjection, CoverageSamples, ReferenceSurface, SurfaceError, SurfaceProjection,
};
use glam::DVec3;
use parry3d_f64::query::PointQueryWithLocation;
use parry3d_f64::shape::{Polyline, TriMesh};
use std::collections::HashMap;

/// Φ given as a triangle mesh, ∂Φ as its boundary edges (paper Fig. 9c: by default the
/// input mesh is its own reference). Queries are logarithmic (parry's BVH).
pub struct MeshSurface {
    trimesh: TriMesh,
    face_normals: Vec<DVec3>,
    boundary: Option<Polyline>,
    boundary_segments: Vec<[u32; 2]>,
    boundary_points: Vec<DVec3>,
    corners: Vec<(DVec3, f64)>,
    /// The next and previous vertex along ∂Φ (for walking along it).
    boundary_next: HashMap<u32, u32>,
    boundary_prev: HashMap<u32, u32>,
    triangles: Vec<[u32; 3]>,
    /// Per face and edge k (vertices k, k+1), the face across it: `NONE` on ∂Φ and at
    /// edges with more than two faces (a walk stops there).
    neighbors: Vec<[u32; 3]>,
}

const NONE: u32 = u32::MAX;
/// Faces a single walk may cross before it gives up (a walk through a vertex of Φ
/// can turn round it); the chart then projects instead.
const MAX_CROSSINGS: usize = 256;

impl std::fmt::Debug for MeshSurface {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "MeshSurface({} triangles, {} boundary edges)",
            self.face_normals.len(),
            self.boundary_segments.len()
        )
    }
}

impl MeshSurface {
    pub fn new(positions: &[DVec3], triangles: &[[u32; 3]]) -> Result<Self, SurfaceError> {
        if triangles.is_empty() {
            return Err(SurfaceError::Empty);
        }
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(SurfaceError::NonFinite(i));
        }
        let face_normals = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                (b - a).cross(c - a).normalize_or_zero()
            })
            .collect();
        let trimesh = TriMesh::new(positions.to_vec(), triangles.to_vec())
            .map_err(|e| SurfaceError::Build(format!("{e:?}")))?;

        // Boundary edges: directed edges whose reverse does not occur.
        let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(triangles.len() * 3);
        for t in triangles {
            for k in 0..3 {
                *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        let mut boundary_segments: Vec<[u32; 2]> = directed
            .keys()
            .filter(|&&(a, b)| !directed.contains_key(&(b, a)))
            .map(|&(a, b)| [a, b])
            .collect();
        boundary_segments.sort_unstable();
        let boundary_points = positions.to_vec();
        let boundary = (!boundary_segments.is_empty())
            .then(|| Polyline::new(boundary_points.clone(), Some(boundary_segments.clone())));

        // Corners: turning angle between consecutive boundary edges.
        let mut next: HashMap<u32, u32> = HashMap::new();
        let mut prev: HashMap<u32, u32> = HashMap::new();
        for &[a, b] in &boundary_segments {
            next.insert(a, b);
            prev.insert(b, a);
        }
        let mut corners: Vec<(DVec3, f64)> = next
            .keys()
            .filter_map(|&v| {
                let (p, n) = (prev.get(&v)?, next.get(&v)?);
                let pv = positions[v as usize];
                let d0 = (pv - positions[*p as usize]).normalize_or_zero();
                let d1 = (positions[*n as usize] - pv).normalize_or_zero();
                Some((pv, d0.dot(d1).clamp(-1.0, 1.0).acos()))
            })
            .collect();
        corners.sort_by(|a, b| {
            a.0.to_array()
                .partial_cmp(&b.0.to_array())
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        // Face adjacency by undirected edge, so a mesh with inconsistently oriented
        // faces still has it.
        let mut by_edge: HashMap<(u32, u32), Vec<(u32, usize)>> =
            HashMap::with_capacity(triangles.len() * 2);
        for (f, t) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                by_edge
                    .entry((a.min(b), a.max(b)))
                    .or_default()
                    .push((f as u32, k));
            }
        }
        let mut neighbors = vec![[NONE; 3]; triangles.len()];
        for faces in by_edge.values() {
            if let [(f, kf), (g, kg)] = faces[..] {
                neighbors[f as usize][kf] = g;
                neighbors[g as usize][kg] = f;
            }
        }
        Ok(Self {
            trimesh,
            face_normals,
            boundary,
            boundary_segments,
            boundary_points,
            corners,
            boundary_next: next,
            boundary_prev: prev,
            triangles: triangles.to_vec(),
            neighbors,
        })
    }
}

impl MeshSurface {
    /// Closest point on Φ as the triangle it lies in and its barycentric coordinates
    /// there (for interpolating per-vertex data of the mesh at any point).
    pub fn locate(&self, p: DVec3) -> (u32, [f64; 3]) {
        let (_, (tri, loc)) = self.trimesh.project_local_point_and_get_location(p, false);
        (tri, loc.barycentric_coordinates().unwrap_or([1.0 / 3.0; 3]))
    }
}

impl MeshSurface {
    /// Closest point on ∂Φ: the point, the boundary segment's end vertices, and the
    /// polyline vertex the point is at (if it is at one).
    fn boundary_location(&self, p: DVec3) -> Option<(DVec3, [u32; 2], Option<u32>)> {
        use parry3d_f64::shape::SegmentPointLocation;
        let poly = self.boundary.as_ref()?;
        let (proj, (seg, loc)) = poly.project_local_point_and_get_location(p, false);
        let [a, b] = self.boundary_segments[seg as usize];
        let at = match loc {
            SegmentPointLocation::OnVertex(0) => Some(a),
            SegmentPointLocation::OnVertex(_) => Some(b),
            SegmentPointLocation::OnEdge(_) => None,
        };
        Some((proj.point, [a, b], at))
    }

    fn direction(&self, from: u32, to: u32) -> DVec3 {
        (self.boundary_points[to as usize] - self.boundary_points[from as usize]).normalize()
    }

    fn corner(&self, f: u32, k: usize) -> DVec3 {
        self.boundary_points[self.triangles[f as usize][k % 3] as usize]
    }

    /// Unit direction along edge k of face f and the unit direction in f's plane
    /// perpendicular to it, pointing into f.
    fn edge_frame(&self, f: u32, k: usize) -> (DVec3, DVec3) {
        let (p, q, r) = (
            self.corner(f, k),
            self.corner(f, k + 1),
            self.corner(f, k + 2),
        );
        let e = (q - p).normalize_or_zero();
        let inward = (r - p) - e * (r - p).dot(e);
        (e, inward.normalize_or_zero())
    }

    /// Distance of `s` from the plane of face f.
    fn off_plane(&self, f: u32, s: DVec3) -> f64 {
        (s - self.corner(f, 0))
            .dot(self.face_normals[f as usize])
            .abs()
    }

    /// The face to start a walk from `s` along `d`: the located face, or a neighbour
    /// that also contains `s` (it lies on their common edge) and whose plane holds `d`
    /// better. A point on a crease belongs to both sides; the step's plane says which.
    fn start_face(&self, s: DVec3, d: DVec3) -> u32 {
        let (tri, _) = self.locate(s);
        let scale = self.trimesh.local_aabb().extents().length();
        let fit = |f: u32| self.face_normals[f as usize].dot(d).abs();
        let mut best = tri;
        for g in self.neighbors[tri as usize] {
            if g == NONE || self.face_normals[g as usize] == DVec3::ZERO {
                continue;
            }
            if (self.closest_on_face(g, s) - s).length() <= 1e-12 * scale && fit(g) < fit(best) {
                best = g;
            }
        }
        best
    }

    /// Closest point of face f to `s` (a point on or near one of its edges).
    fn closest_on_face(&self, f: u32, s: DVec3) -> DVec3 {
        use parry3d_f64::query::PointQuery;
        let tri = parry3d_f64::shape::Triangle::new(
            self.corner(f, 0),
            self.corner(f, 1),
            self.corner(f, 2),
        );
        tri.project_local_point(s, true).point
    }
}

impl ReferenceSurface for MeshSurface {
    fn is_polyhedral(&self) -> bool {
        true
    }
    fn coverage_samples(&self) -> Option<CoverageSamples> {
        let p = &self.boundary_points;
        let interior = self
            .triangles
            .iter()
            .map(|t| t.map(|v| p[v as usize]))
            .map(|[a, b, c]| (a + b + c) / 3.0)
            .collect();
        // Loops by walking `boundary_next` from the smallest unvisited vertex, so the
        // order of the loops is the same on every run.
        let mut starts: Vec<u32> = self.boundary_next.keys().copied().collect();
        starts.sort_unstable();
        let mut seen = std::collections::HashSet::new();
        let mut boundary_loops = Vec::new();
        for s in starts {
            if seen.contains(&s) {
                continue;
            }
            let mut points = Vec::new();
            let mut v = s;
            while seen.insert(v) {
                let Some(&w) = self.boundary_next.get(&v) else {
                    break;
                };
                points.push(p[v as usize]);
                points.push((p[v as usize] + p[w as usize]) / 2.0);
                v = w;
            }
            boundary_loops.push(points);
        }
        Some(CoverageSamples {
            interior,
            boundary_loops,
        })
    }
    fn translated(&self, by: DVec3) -> Option<std::sync::Arc<dyn ReferenceSurface>> {
        let moved: Vec<DVec3> = self.trimesh.vertices().iter().map(|p| *p + by).collect();
        let s = MeshSurface::new(&moved, &self.triangles).ok()?;
        Some(std::sync::Arc::new(s))
    }
    fn walk(&self, from: DVec3, step: DVec3) -> Option<SurfaceProjection> {
        let mut length = step.length();
        if !(length > 0.0 && length.is_finite()) {
            return None;
        }
        let mut f = self.start_face(from, step / length);
        let normal = |f: u32| self.face_normals[f as usize];
        if normal(f) == DVec3::ZERO {
            return None;
        }
        // The step into the start face's plane at its full length, so the walk is an
        // isometry of the tangent plane whatever face the chart's basis came from.
        let n = normal(f);
        let mut d = (step - n * step.dot(n)).normalize_or_zero();
        if d == DVec3::ZERO {
            return None;
        }
        let mut s = from - n * (from - self.corner(f, 0)).dot(n);
        let mut entered = usize::MAX;
        for _ in 0..MAX_CROSSINGS {
            // The first edge of f the ray s + t·d leaves through.
            let mut exit = (f64::INFINITY, usize::MAX);
            for k in 0..3 {
                if k == entered {
                    continue;
                }
                let (_, inward) = self.edge_frame(f, k);
                let towards = -d.dot(inward);
                if towards > 0.0 {
                    let h = (s - self.corner(f, k)).dot(inward).max(0.0);
                    let t = h / towards;
                    if t < exit.0 {
                        exit = (t, k);
                    }
                }
            }
            let (t, k) = exit;
            if t >= length || k == usize::MAX {
                return Some(SurfaceProjection {
                    point: s + d * length,
                    normal: normal(f),
                });
            }
            s += d * t;
            length -= t;
            let g = self.neighbors[f as usize][k];
            if g == NONE || normal(g) == DVec3::ZERO {
                // ∂Φ (or a degenerate face): the walk ends on the edge.
                return Some(SurfaceProjection {
                    point: s,
                    normal: normal(f),
                });
            }
            // Unfold g into f's plane about the common edge: the component along the
            // edge is kept, the one across it turns into g's plane.
            let (e, inward_f) = self.edge_frame(f, k);
            let kg = (0..3)
                .find(|&j| self.neighbors[g as usize][j] == f)
                .unwrap_or(0);
            let (_, inward_g) = self.edge_frame(g, kg);
            let across = -d.dot(inward_f);
            d = (e * d.dot(e) + inward_g * across).normalize_or_zero();
            s -= normal(g) * (s - self.corner(g, 0)).dot(normal(g));
            debug_assert!(self.off_plane(g, s) < 1e-6);
            f = g;
            entered = kg;
        }
        Some(self.project(s + d * length))
    }

    fn project(&self, p: DVec3) -> SurfaceProjection {
        let (proj, (tri, _loc)) = self.trimesh.project_local_point_and_get_location(p, false);
        SurfaceProjection {
            point: proj.point,
            normal: self.face_normals[tri as usize],
        }
    }

    /// The face normal where the foot point is inside a face (p − foot is along it),
    /// and also where it is on ∂Φ: beyond ∂Φ the boundary term f_prox∂ is what holds a
    /// vertex (and what the boundary relaxation lowers), so f_prox keeps measuring only
    /// across Φ there. Elsewhere the unit vector from the foot point to `p`, turned to
    /// the face normal's side. Offsets at round-off level keep the face normal (their
    /// direction is noise).
    fn project_distance(&self, p: DVec3) -> SurfaceProjection {
        let pr = self.project(p);
        let d = p - pr.point;
        let len = d.length();
        let noise = 1e-10 * p.abs().max_element().max(pr.point.abs().max_element());
        if len <= noise || d.dot(pr.normal).abs() >= len * (1.0 - 1e-9) {
            return pr;
        }
        let on_boundary = self
            .project_boundary(pr.point)
            .is_some_and(|b| (b.point - pr.point).length() <= noise.max(1e-12 * len));
        if on_boundary {
            return pr;
        }
        let u = d / len;
        SurfaceProjection {
            point: pr.point,
            normal: if u.dot(pr.normal) < 0.0 { -u } else { u },
        }
    }

    fn project_boundary(&self, p: DVec3) -> Option<BoundaryProjection> {
        let poly = self.boundary.as_ref()?;
        let (proj, (seg, _loc)) = poly.project_local_point_and_get_location(p, false);
        let [a, b] = self.boundary_segments[seg as usize];
        let tangent =
            (self.boundary_points[b as usize] - self.boundary_points[a as usize]).normalize();
        Some(BoundaryProjection {
            point: proj.point,
            tangent,
        })
    }

    /// At a vertex of the boundary polyline the chart direction is the mean of the unit
    /// directions of the two segments: a vertex sitting on a corner moves along one side
    /// or the other, and a single side's tangent would model the other side's move as a
    /// move along the first side's extension, which changes the length of the edge
    /// along the other side only to second order. That spurious free direction let
    /// Gauss-Newton propose huge slides of the whole boundary through the corner.
    fn boundary_chart(&self, p: DVec3) -> Option<BoundaryProjection> {
        let (point, [a, b], at) = self.boundary_location(p)?;
        let tangent = match at {
            Some(v) => match (self.boundary_prev.get(&v), self.boundary_next.get(&v)) {
                (Some(&pv), Some(&nv)) => 0.5 * (self.direction(pv, v) + self.direction(v, nv)),
                _ => self.direction(a, b),
            },
            None => self.direction(a, b),
        };
        Some(BoundaryProjection { point, tangent })
    }

    /// Walks the arc length |u| along the boundary polyline, forwards when `a` points
    /// along the boundary's orientation at `p`, past its vertices and corners.
    fn slide_boundary(&self, p: DVec3, a: DVec3, u: f64) -> Option<DVec3> {
        let (start, [sa, sb], at) = self.boundary_location(p)?;
        if u == 0.0 {
            return Some(start);
        }
        let forward_dir = match at {
            Some(v) => self
                .boundary_next
                .get(&v)
                .map_or(self.direction(sa, sb), |&nv| self.direction(v, nv)),
            None => self.direction(sa, sb),
        };
        let backward_dir = match at {
            Some(v) => self
                .boundary_prev
                .get(&v)
                .map_or(-self.direction(sa, sb), |&pv| self.direction(v, pv)),
            None => -self.direction(sa, sb),
        };
        // Forwards when the step goes the way of the forward direction rather than the
        // backward one (at a corner `a` is the mean of both sides' directions).
        let forward = (a * u).dot(forward_dir) >= (a * u).dot(backward_dir);
        let (mut q, mut target) = match (at, forward) {
            (Some(v), true) => (start, *self.boundary_next.get(&v)?),
            (Some(v), false) => (start, *self.boundary_prev.get(&v)?),
            (None, true) => (start, sb),
            (None, false) => (start, sa),
        };
        let mut left = u.abs();
        for _ in 0..=self.boundary_segments.len() {
            let t = self.boundary_points[target as usize];
            let d = (t - q).length();
            if left <= d {
                return Some(q + (t - q) * (left / d));
            }
            left -= d;
            q = t;
            target = if forward {
                *self.boundary_next.get(&target)?
            } else {
                *self.boundary_prev.get(&target)?
            };
        }
        Some(q)
    }

    fn boundary_corners(&self, min_turn: f64) -> Vec<DVec3> {
        self.corners
            .iter()
            .filter(|c| c.1 > min_turn)
            .map(|c| c.0)
            .collect()
    }

    fn describe(&self) -> String {
        format!(
            "triangle mesh ({} faces, {} boundary edges)",
            self.face_normals.len(),
            self.boundary_segments.len()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projects_onto_a_square() {
        let pos = vec![
            DVec3::new(0., 0., 0.),
            DVec3::new(1., 0., 0.),
            DVec3::new(1., 1., 0.),
            DVec3::new(0., 1., 0.),
        ];
        let tris = vec![[0, 1, 2], [0, 2, 3]];
        let s = MeshSurface::new(&pos, &tris).unwrap();
        let pr = s.project(DVec3::new(0.3, 0.6, 2.0));
        assert!((pr.point - DVec3::new(0.3, 0.6, 0.0)).length() < 1e-14);
        assert!((pr.normal - DVec3::Z).length() < 1e-14);
        let b = s.project_boundary(DVec3::new(0.4, 0.1, 0.0)).unwrap();
        assert!((b.point - DVec3::new(0.4, 0.0, 0.0)).length() < 1e-14);
        assert!(b.tangent.x.abs() > 0.999);
        assert_eq!(s.boundary_corners(1.0).len(), 4);
    }

    /// Beside the ridge of a tent (two faces meeting at 90° along x) the foot point is
    /// on the ridge, where one face's normal sees a fraction of the distance; the
    /// distance direction sees all of it. Inside a face and beyond ∂Φ it is the normal.
    #[test]
    fn distance_direction_sees_the_distance_at_a_ridge() {
        // Ridge from (0,0,1) to (2,0,1); sides down to y = ±1, z = 0.
        let pos = vec![
            DVec3::new(0., 0., 1.),
            DVec3::new(2., 0., 1.),
            DVec3::new(0., 1., 0.),
            DVec3::new(2., 1., 0.),
            DVec3::new(0., -1., 0.),
            DVec3::new(2., -1., 0.),
        ];
        let tris = vec![[0, 2, 3], [0, 3, 1], [0, 1, 5], [0, 5, 4]];
        let s = MeshSurface::new(&pos, &tris).unwrap();
        // Straight above the ridge, 0.5 up: the foot is the ridge point (1, 0, 1).
        let p = DVec3::new(1.0, 0.0, 1.5);
        let pr = s.project(p);
        assert!((pr.point - DVec3::new(1.0, 0.0, 1.0)).length() < 1e-12);
        let seen_by_face = pr.normal.dot(p - pr.point).abs();
        // A side's normal is at 45° to the offset: it sees 0.5·cos 45° ≈ 0.354.
        assert!((seen_by_face - 0.5 * 0.5f64.sqrt()).abs() < 1e-12);
        let pd = s.project_distance(p);
        assert!((pd.normal.dot(p - pd.point).abs() - 0.5).abs() < 1e-12);
        assert!(
            pd.normal.dot(pr.normal) > 0.0,
            "kept on the face normal's side"
        );
        // Inside a face the two agree.
        let q = DVec3::new(1.0, 0.5, 0.5) + DVec3::new(0.0, 1.0, 1.0).normalize() * 0.1;
        assert!((s.project_distance(q).normal - s.project(q).normal).length() < 1e-12);
        // Beyond ∂Φ (the end x = 2 of the tent) the boundary term holds a vertex: f_prox
        // keeps the face normal there.
        let r = DVec3::new(2.5, 0.5, 0.5);
        assert!((s.project_distance(r).normal - s.project(r).normal).length() < 1e-12);
    }

    /// At the corner (1, 0) of the unit square the chart direction is the mean of the two
    /// sides' directions, and a slide walks the arc length along ∂Φ round the corner: the
    /// closest point to the straight move would stop at the corner (a move along the
    /// extension of a side projects back onto the corner itself).
    #[test]
    fn slides_along_the_boundary_past_a_corner() {
        let pos = vec![
            DVec3::new(0., 0., 0.),
            DVec3::new(1., 0., 0.),
            DVec3::new(1., 1., 0.),
            DVec3::new(0., 1., 0.),
        ];
        let s = MeshSurface::new(&pos, &[[0, 1, 2], [0, 2, 3]]).unwrap();
        let corner = DVec3::new(1., 0., 0.);
        let c = s.boundary_chart(corner).unwrap();
        assert!((c.point - corner).length() < 1e-15);
        assert!((c.tangent - DVec3::new(0.5, 0.5, 0.0)).length() < 1e-15);
        // Forwards (along the orientation 0 → 1 → 2) onto the side x = 1, backwards onto y = 0.
        let f = s.slide_boundary(corner, c.tangent, 0.25).unwrap();
        assert!((f - DVec3::new(1.0, 0.25, 0.0)).length() < 1e-15, "{f}");
        let b = s.slide_boundary(corner, c.tangent, -0.25).unwrap();
        assert!((b - DVec3::new(0.75, 0.0, 0.0)).length() < 1e-15, "{b}");
        // From inside a side, past the next corner: 0.5 to (1, 0), then 0.3 up.
        let t = s.boundary_chart(DVec3::new(0.5, 0.0, 0.0)).unwrap().tangent;
        let p = s.slide_boundary(DVec3::new(0.5, 0.0, 0.0), t, 0.8).unwrap();
        assert!((p - DVec3::new(1.0, 0.3, 0.0)).length() < 1e-15, "{p}");
        assert_eq!(
            s.project_boundary(DVec3::new(1.2, 0.0, 0.0)).unwrap().point,
            corner
        );
    }

    /// A unit square folded by 90° along y = 0 into z: the half y ≥ 0 flat, the other
    /// half going down, as 2 × 2 triangles each.
    fn folded() -> MeshSurface {
        let pos = vec![
            DVec3::new(0., 1., 0.),
            DVec3::new(1., 1., 0.),
            DVec3::new(0., 0., 0.),
            DVec3::new(1., 0., 0.),
            DVec3::new(0., 0., -1.),
            DVec3::new(1., 0., -1.),
        ];
        let tris = vec![[2, 3, 1], [2, 1, 0], [4, 5, 3], [4, 3, 2]];
        MeshSurface::new(&pos, &tris).unwrap()
    }

    /// Across the crease a walk keeps its length (0.25 on each side), where projecting
    /// the tangent-plane point (0.3, −0.25, 0) lands on the crease itself.
    #[test]
    fn walks_across_a_crease() {
        let s = folded();
        let from = DVec3::new(0.3, 0.25, 0.0);
        let step = DVec3::new(0.0, -0.5, 0.0);
        let w = s.walk(from, step).unwrap();
        assert!(
            (w.point - DVec3::new(0.3, 0.0, -0.25)).length() < 1e-14,
            "{w:?}"
        );
        assert!(w.normal.z.abs() < 1e-14 && w.normal.y.abs() > 0.999);
        let p = s.project(from + step);
        assert!((p.point - DVec3::new(0.3, 0.0, 0.0)).length() < 1e-14);
        // Within a face the walk is the plain step.
        let w = s.walk(from, DVec3::new(0.2, 0.1, 0.0)).unwrap();
        assert!((w.point - DVec3::new(0.5, 0.35, 0.0)).length() < 1e-14);
        let pb = s.project_boundary(DVec3::new(0.0, -0.25, 0.0)).unwrap();
        assert!((pb.point - DVec3::ZERO).length() < 1e-14);
        // A walk stops at ∂Φ.
        let w = s.walk(from, DVec3::new(0.0, 2.0, 0.0)).unwrap();
        assert!(
            (w.point - DVec3::new(0.3, 1.0, 0.0)).length() < 1e-14,
            "{w:?}"
        );
    }
}
