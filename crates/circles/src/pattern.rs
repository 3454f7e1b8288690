//! The Fig. 5 pattern of a CP mesh: triangles, circular quads and non-planar hexagons
//! whose vertices are incircle contact points.
//!
//! A triangle mesh whose interior vertices all have even valence (a disk) has a proper
//! vertex 3-colouring, and every face then has one vertex of each colour. One colour
//! class is the *hubs*. The pattern's vertices are the contact points t_e of the edges
//! with a hub end; its faces are
//!
//! * per hub A, the polygon of the contact points on A's edges (a non-planar hexagon at
//!   valence 6),
//! * per other vertex B, the polygon of the contact points on its edges to hubs
//!   (a triangle at valence 6, a quad at valence 8; none at valence 4),
//! * per interior edge BC between two non-hubs, with faces (B, C, A₁) and (C, B, A₂),
//!   the quad t(B A₂), t(A₂ C), t(C A₁), t(A₁ B) on the outer edges of the face pair.
//!
//! They tile the surface. On a CP mesh the edge quads are circular: with eq. (2) the
//! four contact points lie in one plane (the lines t₁₂t₁₄, t₂₃t₃₄ and v₂v₄ meet in one
//! point) and on the sphere through both incircles, hence on a circle. Contact points
//! on the mesh boundary are used like the others; faces at the boundary that would need
//! points beyond it are left out (a boundary edge BC has no quad).

use cpmesh_cp::CpMesh;
use cpmesh_mesh::Topology;
use glam::DVec3;

use crate::circle::{concyclicity, polygon_nonplanarity, quad_nonplanarity};

/// What a pattern face is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PatternFaceKind {
    /// Around a hub vertex (non-planar in general).
    Hub,
    /// Around a non-hub vertex (a triangle at valence 6: planar).
    Vertex,
    /// Across an edge between two non-hubs: circular on a CP mesh.
    EdgeQuad,
}

impl PatternFaceKind {
    pub fn name(self) -> &'static str {
        match self {
            PatternFaceKind::Hub => "hub",
            PatternFaceKind::Vertex => "vertex",
            PatternFaceKind::EdgeQuad => "edge_quad",
        }
    }
}

/// One face of the pattern.
#[derive(Debug, Clone, PartialEq)]
pub struct PatternFace {
    pub kind: PatternFaceKind,
    /// The mesh vertex (Hub, Vertex) or mesh edge (EdgeQuad) it belongs to.
    pub around: u32,
    /// Indices into [`ContactPattern::points`], counter-clockwise with the mesh.
    pub points: Vec<u32>,
    /// Distance between the diagonals over the mean edge length for quads, largest
    /// distance from the Newell plane over the mean edge length for longer polygons,
    /// 0 for triangles.
    pub nonplanarity: f64,
    /// Edge quads: [`concyclicity`] of the four points; 0 for other faces.
    pub concyclicity: f64,
}

/// The pattern: points (one per mesh edge with a hub end) and faces.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactPattern {
    pub points: Vec<DVec3>,
    /// The mesh edge of each point.
    pub point_edge: Vec<u32>,
    pub faces: Vec<PatternFace>,
    /// Colour class (0, 1, 2) of every mesh vertex; class 0 holds vertex 0, class 1 the
    /// lowest vertex not in class 0.
    pub colours: Vec<u8>,
    pub hub_class: u8,
}

/// Why a mesh has no Fig. 5 pattern.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PatternError {
    #[error(
        "the Fig. 5 pattern needs a vertex 3-colouring (every interior vertex of even \
         valence); interior vertex {vertex} has valence {valence}"
    )]
    OddValence { vertex: u32, valence: usize },
    #[error(
        "the Fig. 5 pattern needs a vertex 3-colouring; the mesh has none (colours clash at \
         vertex {vertex}, e.g. around a handle or between two boundaries)"
    )]
    NotColourable { vertex: u32 },
    #[error("hub_class must be 0, 1 or 2, got {0}")]
    HubClass(u8),
}

/// A proper 3-colouring of the vertices (every face gets colours 0, 1, 2), grown face by
/// face from the lowest face of each component; classes are then numbered by their
/// lowest vertex. Vertices in no face get colour 0.
pub fn three_colouring(topo: &Topology) -> Result<Vec<u8>, PatternError> {
    for v in 0..topo.n_vertices() {
        let k = topo.valence(v);
        if !topo.is_boundary_vertex(v) && k % 2 == 1 {
            return Err(PatternError::OddValence {
                vertex: v as u32,
                valence: k,
            });
        }
    }
    const NONE: u8 = u8::MAX;
    let tris = topo.triangles();
    let mut colour = vec![NONE; topo.n_vertices()];
    let mut face_done = vec![false; tris.len()];
    let mut queue = std::collections::VecDeque::new();
    for start in 0..tris.len() {
        if face_done[start] {
            continue;
        }
        let t = tris[start];
        if t.iter().all(|&v| colour[v as usize] == NONE) {
            for (k, &v) in t.iter().enumerate() {
                colour[v as usize] = k as u8;
            }
        }
        face_done[start] = true;
        queue.push_back(start);
        while let Some(f) = queue.pop_front() {
            let t = tris[f];
            for e in topo.face_edges(f) {
                let edge = &topo.edges()[e as usize];
                for side in 0..2 {
                    let (Some(g), Some(o)) = (edge.faces[side], edge.opposite[side]) else {
                        continue;
                    };
                    if face_done[g as usize] {
                        continue;
                    }
                    let [a, b] = edge.v;
                    let want = 3 - colour[a as usize] - colour[b as usize];
                    match colour[o as usize] {
                        NONE => colour[o as usize] = want,
                        c if c != want => return Err(PatternError::NotColourable { vertex: o }),
                        _ => {}
                    }
                    face_done[g as usize] = true;
                    queue.push_back(g as usize);
                }
            }
            debug_assert!(t.iter().all(|&v| colour[v as usize] != NONE));
        }
    }
    // Canonical class numbers: in order of the lowest vertex of each class.
    let mut map = [NONE; 3];
    let mut next = 0u8;
    for c in colour.iter_mut() {
        if *c == NONE {
            *c = 0;
            continue;
        }
        if map[*c as usize] == NONE {
            map[*c as usize] = next;
            next += 1;
        }
        *c = map[*c as usize];
    }
    // A colour never seen keeps NONE in map; every coloured vertex is renumbered.
    Ok(colour)
}

/// The contact point of edge `e`: the mean of its faces' contact points (they agree on
/// a CP mesh; the mean is the point both faces are nearest to otherwise).
pub fn edge_contact(cp: &CpMesh, topo: &Topology, e: u32) -> DVec3 {
    let edge = &topo.edges()[e as usize];
    let mut sum = DVec3::ZERO;
    let mut n = 0.0;
    for f in edge.faces.iter().flatten() {
        let fe = topo.face_edges(*f as usize);
        // face_edges[i] is opposite corner i; contact_points[k] lies on corner k → k+1,
        // the edge opposite corner k + 2.
        let i = fe.iter().position(|&x| x == e).expect("edge of its face");
        sum += cp.geometry.contact_points[*f as usize][(i + 1) % 3];
        n += 1.0;
    }
    sum / n
}

/// Builds the pattern with colour class `hub_class` as hubs.
pub fn contact_pattern(
    cp: &CpMesh,
    topo: &Topology,
    hub_class: u8,
) -> Result<ContactPattern, PatternError> {
    if hub_class > 2 {
        return Err(PatternError::HubClass(hub_class));
    }
    let colours = three_colouring(topo)?;
    let is_hub = |v: u32| colours[v as usize] == hub_class;
    let mut point_of_edge = vec![u32::MAX; topo.n_edges()];
    let mut points = Vec::new();
    let mut point_edge = Vec::new();
    let mut point = |e: u32, points: &mut Vec<DVec3>| -> u32 {
        if point_of_edge[e as usize] == u32::MAX {
            point_of_edge[e as usize] = points.len() as u32;
            points.push(edge_contact(cp, topo, e));
            point_edge.push(e);
        }
        point_of_edge[e as usize]
    };
    let edge = |a: u32, b: u32| topo.find_edge(a, b).expect("ring neighbours share an edge");
    let mut faces = Vec::new();
    for v in 0..topo.n_vertices() as u32 {
        let ring = topo.ring(v as usize);
        let (kind, ids): (PatternFaceKind, Vec<u32>) = if is_hub(v) {
            let ids = ring
                .iter()
                .map(|&w| point(edge(v, w), &mut points))
                .collect();
            (PatternFaceKind::Hub, ids)
        } else {
            let ids = ring
                .iter()
                .filter(|&&w| is_hub(w))
                .map(|&w| point(edge(v, w), &mut points))
                .collect();
            (PatternFaceKind::Vertex, ids)
        };
        if ids.len() >= 3 {
            faces.push((kind, v, ids));
        }
    }
    for (e, ed) in topo.edges().iter().enumerate() {
        let [b, c] = ed.v;
        let (Some(a1), Some(a2)) = (ed.opposite[0], ed.opposite[1]) else {
            continue;
        };
        if is_hub(b) || is_hub(c) {
            continue;
        }
        // faces[0] = (b, c, a1), faces[1] = (c, b, a2): the pair's outline is b a2 c a1.
        let ids = vec![
            point(edge(b, a2), &mut points),
            point(edge(a2, c), &mut points),
            point(edge(c, a1), &mut points),
            point(edge(a1, b), &mut points),
        ];
        faces.push((PatternFaceKind::EdgeQuad, e as u32, ids));
    }
    let faces = faces
        .into_iter()
        .map(|(kind, around, ids)| {
            let p: Vec<DVec3> = ids.iter().map(|&i| points[i as usize]).collect();
            let nonplanarity = match p.len() {
                3 => 0.0,
                4 => quad_nonplanarity([p[0], p[1], p[2], p[3]]),
                _ => polygon_nonplanarity(&p),
            };
            let concyc = if kind == PatternFaceKind::EdgeQuad {
                concyclicity(&p)
            } else {
                0.0
            };
            PatternFace {
                kind,
                around,
                points: ids,
                nonplanarity,
                concyclicity: concyc,
            }
        })
        .collect();
    Ok(ContactPattern {
        points,
        point_edge,
        faces,
        colours,
        hub_class,
    })
}

impl ContactPattern {
    /// The 3D corners of face `f`.
    pub fn corners(&self, f: usize) -> Vec<DVec3> {
        self.faces[f]
            .points
            .iter()
            .map(|&i| self.points[i as usize])
            .collect()
    }
}
