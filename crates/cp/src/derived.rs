//! What every generator reads from a CP mesh besides positions, radii and incircles:
//! its connectivity, one contact point per edge, the spheres' great-circle planes and
//! the hex dual. [`CpMesh::derived`](crate::CpMesh::derived) computes it once per mesh
//! (on first use) and every stage reading the same mesh artifact shares it.

use std::sync::Arc;

use cpmesh_mesh::{MeshError, Topology};
use glam::DVec3;

use crate::geometry::CpGeometry;

/// The CP mesh's triangles do not form a manifold, consistently oriented mesh.
#[derive(Debug, Clone, thiserror::Error)]
#[error("CP mesh connectivity: {0}")]
pub struct ConnectivityError(#[source] pub Arc<MeshError>);

/// A beam of the hex dual: the dual edge across interior edge `edge`, between the
/// nodes of its two faces (`nodes[0]` is the face left of the edge's `v[0] → v[1]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DualEdge {
    pub edge: u32,
    pub nodes: [u32; 2],
}

/// Connectivity and derived geometry of a CP mesh.
///
/// Defining properties (on an exact CP mesh, up to its δ_bp):
/// - the contact point of edge ij is where the incircles of both faces at the edge
///   touch it, at distance r_i from v_i; `edge_contacts` is the mean of the two faces'
///   points and `edge_contact_mismatch` their distance relative to l_ij (0 when exact);
/// - sphere S_i (centre v_i, radius r_i) touches its neighbours at the contact points
///   and is orthogonal to the incircles of its faces; its great circle is drawn in the
///   plane of `sphere_normals[i]`;
/// - the hex dual has a node per face at the incircle centre c_f with axis n_f (the
///   incircle's: `geometry.incircles[f]`), a beam per interior edge, and a face per
///   vertex (its faces in ring order, [`CpDerived::dual_face`]; a hexagon at an
///   interior valence-6 vertex). Neighbouring node axes intersect (the beams are
///   torsion-free), because both lie in the plane through the edge's contact point
///   orthogonal to the edge.
#[derive(Debug, Clone)]
pub struct CpDerived {
    pub topology: Topology,
    /// One point per edge, in `topology.edges()` order.
    pub edge_contacts: Vec<DVec3>,
    /// |t^f − t^g| / l_ij per edge (0 on boundary edges, which have one face).
    pub edge_contact_mismatch: Vec<f64>,
    /// Unit area-weighted vertex normals (`+z` where the faces at a vertex cancel).
    pub sphere_normals: Vec<DVec3>,
    /// The hex dual's beams, one per interior edge in edge order.
    pub dual_edges: Vec<DualEdge>,
}

/// Local index k of the edge {a, b} in triangle t (the edge t[k] → t[k+1]), the index
/// of its contact point in [`CpGeometry::contact_points`].
pub fn local_edge(t: &[u32; 3], a: u32, b: u32) -> Option<usize> {
    (0..3).find(|&k| {
        let (p, q) = (t[k], t[(k + 1) % 3]);
        (p == a && q == b) || (p == b && q == a)
    })
}

impl CpDerived {
    /// Builds everything from the mesh; fails only when the triangles are not a
    /// manifold, consistently oriented mesh (which an optimized mesh always is).
    pub fn new(
        positions: &[DVec3],
        triangles: &[[u32; 3]],
        geometry: &CpGeometry,
    ) -> Result<Self, ConnectivityError> {
        let topology =
            Topology::new(positions.len(), triangles).map_err(|e| ConnectivityError(Arc::new(e)))?;
        let mut edge_contacts = Vec::with_capacity(topology.n_edges());
        let mut edge_contact_mismatch = Vec::with_capacity(topology.n_edges());
        let mut dual_edges = Vec::new();
        for (e, edge) in topology.edges().iter().enumerate() {
            let [a, b] = edge.v;
            let at = |f: u32| {
                let f = f as usize;
                // Missing only when the geometry was built for other triangles.
                local_edge(&triangles[f], a, b)
                    .and_then(|k| geometry.contact_points.get(f).map(|c| c[k]))
            };
            let p0 = edge.faces[0].and_then(at);
            let p1 = edge.faces[1].and_then(at);
            let l = (positions[a as usize] - positions[b as usize]).length();
            let (point, mismatch) = match (p0, p1) {
                (Some(x), Some(y)) => (0.5 * (x + y), (x - y).length() / l),
                (Some(x), None) | (None, Some(x)) => (x, 0.0),
                (None, None) => (DVec3::NAN, f64::NAN),
            };
            edge_contacts.push(point);
            edge_contact_mismatch.push(mismatch);
            if let [Some(f), Some(g)] = edge.faces {
                dual_edges.push(DualEdge {
                    edge: e as u32,
                    nodes: [f, g],
                });
            }
        }
        Ok(CpDerived {
            edge_contacts,
            edge_contact_mismatch,
            sphere_normals: area_weighted_normals(positions, triangles),
            dual_edges,
            topology,
        })
    }

    /// The hex-dual face of vertex `v`: the nodes (faces) around it in ring order,
    /// closed for an interior vertex, open (a fan) for a boundary vertex.
    pub fn dual_face(&self, v: usize) -> Vec<u32> {
        self.topology.vertex_faces(v)
    }
}

/// Unit vertex normals, each the sum of its faces' unnormalized normals (so weighted by
/// area); `+z` where they cancel.
pub fn area_weighted_normals(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<DVec3> {
    let mut normals = vec![DVec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        for &i in t {
            normals[i as usize] += n;
        }
    }
    normals
        .into_iter()
        .map(|n| n.normalize_or(DVec3::Z))
        .collect()
}
