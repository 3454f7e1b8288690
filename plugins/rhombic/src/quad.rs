//! Connectivity of a quad mesh: its edges with their faces, the boundary vertices, and
//! the edges around every vertex in order (for the hybrid mesh's vertex faces).

use std::collections::HashMap;

/// Why a polygon mesh is not a quad mesh this stage can use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QuadMeshError {
    #[error(
        "{mesh}: is a triangle mesh ({face} has {n} vertices); cp.almost_rhombic needs a quad \
         mesh, every face with 4 vertices (load one with mesh.load and keep_polygons = true, or \
         generate one with mesh.patch and connectivity = \"quad\")"
    )]
    TriangleMesh {
        mesh: String,
        face: String,
        n: usize,
    },
    #[error(
        "{mesh}: {face} has {n} vertices ({others} of {faces} faces are not quads); \
         cp.almost_rhombic needs every face to be a quad: the quad condition, the spheres' \
         contact circles and the hybrid mesh are defined per quad, so meshes mixing quads \
         with other polygons are refused (split or merge that face)"
    )]
    NotQuad {
        mesh: String,
        face: String,
        n: usize,
        others: usize,
        faces: usize,
    },
    #[error("{mesh}: has no faces; expected a quad mesh")]
    Empty { mesh: String },
    #[error("{mesh}: {face} refers to vertex {vertex}, but there are {n} vertices")]
    VertexOutOfRange {
        mesh: String,
        face: String,
        vertex: u32,
        n: usize,
    },
    #[error(
        "{mesh}: edge ({a}, {b}) (0-based vertices) is shared by more than two faces; \
         expected a manifold quad mesh"
    )]
    NonManifoldEdge { mesh: String, a: u32, b: u32 },
}

/// The quads of `faces`, or an error naming the first face that is not a quad.
/// `source` names the mesh and `face_name` a face as the source numbers it.
pub fn quads_of(
    faces: &[Vec<u32>],
    n_vertices: usize,
    source: &str,
    face_name: impl Fn(usize) -> String,
) -> Result<Vec<[u32; 4]>, QuadMeshError> {
    if faces.is_empty() {
        return Err(QuadMeshError::Empty {
            mesh: source.into(),
        });
    }
    let others = faces.iter().filter(|f| f.len() != 4).count();
    if let Some(first) = faces.iter().position(|f| f.len() != 4) {
        let n = faces[first].len();
        return Err(if faces.iter().all(|f| f.len() == 3) {
            QuadMeshError::TriangleMesh {
                mesh: source.into(),
                face: face_name(first),
                n,
            }
        } else {
            QuadMeshError::NotQuad {
                mesh: source.into(),
                face: face_name(first),
                n,
                others,
                faces: faces.len(),
            }
        });
    }
    let mut quads = Vec::with_capacity(faces.len());
    for (f, q) in faces.iter().enumerate() {
        if let Some(&v) = q.iter().find(|&&v| v as usize >= n_vertices) {
            return Err(QuadMeshError::VertexOutOfRange {
                mesh: source.into(),
                face: face_name(f),
                vertex: v,
                n: n_vertices,
            });
        }
        quads.push([q[0], q[1], q[2], q[3]]);
    }
    Ok(quads)
}

/// Edges, their faces, boundary flags and the ordered edges around each vertex.
#[derive(Debug, Clone)]
pub struct QuadTopology {
    /// Every edge once, as (smaller vertex, larger vertex), in order of first appearance.
    pub edges: Vec<[u32; 2]>,
    /// The one or two faces on each edge (`[f, None]` on the boundary).
    pub edge_faces: Vec<[Option<u32>; 2]>,
    /// Per quad, edge k = (q[k], q[k+1]) as an index into `edges`.
    pub quad_edges: Vec<[u32; 4]>,
    /// Per vertex: on a boundary edge.
    pub boundary: Vec<bool>,
    /// Per vertex, its edges counter-clockwise (in the faces' orientation); at a
    /// boundary vertex the chain runs from one boundary edge to the other.
    pub vertex_edges: Vec<Vec<u32>>,
}

impl QuadTopology {
    pub fn new(n_vertices: usize, quads: &[[u32; 4]], source: &str) -> Result<Self, QuadMeshError> {
        let mut index: HashMap<[u32; 2], u32> = HashMap::with_capacity(2 * quads.len() + 8);
        let mut edges = Vec::new();
        let mut edge_faces: Vec<[Option<u32>; 2]> = Vec::new();
        let mut quad_edges = Vec::with_capacity(quads.len());
        for (f, q) in quads.iter().enumerate() {
            let mut qe = [0u32; 4];
            for k in 0..4 {
                let (a, b) = (q[k], q[(k + 1) % 4]);
                let key = [a.min(b), a.max(b)];
                let e = *index.entry(key).or_insert_with(|| {
                    edges.push(key);
                    edge_faces.push([None, None]);
                    (edges.len() - 1) as u32
                });
                let slot = &mut edge_faces[e as usize];
                match slot {
                    [None, _] => slot[0] = Some(f as u32),
                    [Some(_), None] => slot[1] = Some(f as u32),
                    _ => {
                        return Err(QuadMeshError::NonManifoldEdge {
                            mesh: source.into(),
                            a: key[0],
                            b: key[1],
                        });
                    }
                }
                qe[k] = e;
            }
            quad_edges.push(qe);
        }
        let mut boundary = vec![false; n_vertices];
        for (e, faces) in edges.iter().zip(&edge_faces) {
            if faces[1].is_none() {
                boundary[e[0] as usize] = true;
                boundary[e[1] as usize] = true;
            }
        }
        // At corner k of a counter-clockwise face, turning counter-clockwise about the
        // vertex goes from the edge to the next corner to the edge to the previous one,
        // which is the next face's edge to its next corner.
        let mut links: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n_vertices];
        for (q, qe) in quads.iter().zip(&quad_edges) {
            for k in 0..4 {
                links[q[k] as usize].push((qe[k], qe[(k + 3) % 4]));
            }
        }
        let vertex_edges = links
            .iter()
            .map(|l| {
                if l.is_empty() {
                    return Vec::new();
                }
                // An open chain starts at the edge no link leads to.
                let start = l
                    .iter()
                    .find(|(from, _)| !l.iter().any(|(_, to)| to == from))
                    .unwrap_or(&l[0])
                    .0;
                let mut chain = vec![start];
                let mut at = start;
                while let Some(&(_, to)) = l.iter().find(|(from, _)| *from == at) {
                    if to == start || chain.len() > l.len() {
                        break;
                    }
                    chain.push(to);
                    at = to;
                }
                chain
            })
            .collect();
        Ok(Self {
            edges,
            edge_faces,
            quad_edges,
            boundary,
            vertex_edges,
        })
    }

    /// Boundary vertices, ascending.
    pub fn boundary_vertices(&self) -> Vec<u32> {
        (0..self.boundary.len() as u32)
            .filter(|&v| self.boundary[v as usize])
            .collect()
    }

    /// The vertex of edge `e` other than `v`.
    pub fn other(&self, e: u32, v: u32) -> u32 {
        let [a, b] = self.edges[e as usize];
        if a == v { b } else { a }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpmesh_mesh::generate::quad_grid;

    /// A 2 × 2 grid: vertex 4 is the interior one, 0, 2, 6, 8 the corners.
    fn grid() -> (Vec<glam::DVec2>, Vec<[u32; 4]>, QuadTopology) {
        let (uv, quads) = quad_grid(2, 2);
        let t = QuadTopology::new(uv.len(), &quads, "grid").unwrap();
        (uv, quads, t)
    }

    #[test]
    fn edges_faces_and_boundary_of_a_grid() {
        let (_, _, t) = grid();
        assert_eq!(t.edges.len(), 12);
        let interior = t.edge_faces.iter().filter(|f| f[1].is_some()).count();
        assert_eq!(interior, 4);
        assert_eq!(t.boundary_vertices(), vec![0, 1, 2, 3, 5, 6, 7, 8]);
        // Each quad's edge k joins its corners k and k+1.
        let (_, quads, _) = grid();
        for (q, qe) in quads.iter().zip(&t.quad_edges) {
            for k in 0..4 {
                let e = t.edges[qe[k] as usize];
                let (a, b) = (q[k], q[(k + 1) % 4]);
                assert_eq!(e, [a.min(b), a.max(b)]);
            }
        }
    }

    /// The edges around a vertex come counter-clockwise: the direction angles to the
    /// other ends increase (mod 2π) along the chain; a boundary chain starts and ends
    /// on boundary edges.
    #[test]
    fn vertex_edges_run_counter_clockwise() {
        let (uv, _, t) = grid();
        for v in 0..9u32 {
            let ring = &t.vertex_edges[v as usize];
            let want = match v {
                4 => 4,
                0 | 2 | 6 | 8 => 2,
                _ => 3,
            };
            assert_eq!(ring.len(), want, "vertex {v}");
            let angle = |e: u32| {
                let d = uv[t.other(e, v) as usize] - uv[v as usize];
                d.y.atan2(d.x)
            };
            for w in ring.windows(2) {
                let turn = (angle(w[1]) - angle(w[0])).rem_euclid(std::f64::consts::TAU);
                assert!(
                    (turn - std::f64::consts::FRAC_PI_2).abs() < 1e-12,
                    "vertex {v}: {turn}"
                );
            }
            if t.boundary[v as usize] {
                for e in [ring[0], ring[ring.len() - 1]] {
                    assert!(t.edge_faces[e as usize][1].is_none(), "vertex {v}");
                }
            }
        }
    }

    #[test]
    fn a_third_face_on_an_edge_is_refused() {
        let quads = [[0, 1, 2, 3], [1, 0, 4, 5], [0, 1, 6, 7]];
        let e = QuadTopology::new(8, &quads, "m.obj").unwrap_err();
        assert_eq!(
            e,
            QuadMeshError::NonManifoldEdge {
                mesh: "m.obj".into(),
                a: 0,
                b: 1
            }
        );
    }

    #[test]
    fn faces_that_are_not_quads_are_named() {
        let name = |f: usize| format!("face {}", f + 1);
        let tris = vec![vec![0, 1, 2], vec![0, 2, 3]];
        let e = quads_of(&tris, 4, "t.obj", name).unwrap_err();
        assert!(
            matches!(e, QuadMeshError::TriangleMesh { ref face, n: 3, .. } if face == "face 1")
        );
        let mixed = vec![
            vec![0, 1, 2, 3],
            vec![1, 4, 5, 2],
            vec![3, 2, 6],
            vec![2, 5, 7, 8, 6],
        ];
        let e = quads_of(&mixed, 9, "m.obj", name).unwrap_err();
        assert!(
            matches!(e, QuadMeshError::NotQuad { ref face, n: 3, others: 2, faces: 4, .. } if face == "face 3"),
            "{e:?}"
        );
        let e = quads_of(&[vec![0, 1, 2, 9]], 4, "o.obj", name).unwrap_err();
        assert!(matches!(
            e,
            QuadMeshError::VertexOutOfRange { vertex: 9, .. }
        ));
    }
}
