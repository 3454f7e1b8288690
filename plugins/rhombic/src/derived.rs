//! What an almost-rhombic mesh with its spheres determines: the contact points w_ij,
//! per quad the circle through its four contact points, the hybrid tri-quad mesh, and
//! the quality measures that say how exactly each defining property holds.

use crate::quad::QuadTopology;
use cpmesh_circles::Circle3;
use cpmesh_circles::circle::{concyclicity, polygon_nonplanarity, quad_nonplanarity};
use cpmesh_cp::geometry::contact_point;
use cpmesh_surface::ReferenceSurface;
use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

/// The contact point of the spheres of edge e = (a, b): on the edge at distance r_a
/// from v_a (where S_a and S_b touch when r_a + r_b = l_ab), one per edge of `topo`.
pub fn contact_points(positions: &[DVec3], radii: &[f64], topo: &QuadTopology) -> Vec<DVec3> {
    topo.edges
        .par_iter()
        .map(|&[a, b]| {
            contact_point(
                positions[a as usize],
                positions[b as usize],
                radii[a as usize],
            )
        })
        .collect()
}

/// The circle through the contact points w01, w12, w23, w30 of one quad.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ContactCircle {
    /// `None` when three of the points are collinear (no circle).
    #[serde(skip)]
    pub circle: Option<Circle3>,
    /// Largest distance of a contact point from the circle through the other three,
    /// over that circle's radius ([`cpmesh_circles::circle::concyclicity`]).
    pub concyclicity: f64,
    /// Distance between the diagonals of the contact quad over its mean edge.
    pub nonplanarity: f64,
}

/// The four contact points of quad `q`, in the quad's order (edge k = q[k]q[k+1]).
pub fn quad_contacts(topo: &QuadTopology, contacts: &[DVec3], q: usize) -> [DVec3; 4] {
    topo.quad_edges[q].map(|e| contacts[e as usize])
}

/// The contact circle of every quad.
pub fn contact_circles(topo: &QuadTopology, contacts: &[DVec3]) -> Vec<ContactCircle> {
    (0..topo.quad_edges.len())
        .into_par_iter()
        .map(|q| {
            let w = quad_contacts(topo, contacts, q);
            ContactCircle {
                circle: Circle3::through(w[0], w[1], w[2]),
                concyclicity: concyclicity(&w),
                nonplanarity: quad_nonplanarity(w),
            }
        })
        .collect()
}

/// The hybrid tri-quad mesh of paper Fig. 17. Its vertices are the contact points (one
/// per edge of the quad mesh, same index). Its faces: per quad of the mesh the quad of
/// its four contact points, circular (concyclic, hence planar) when the spheres touch;
/// per mesh vertex v the polygon of the contact points on v's edges, in order around v
/// (a quad at an interior vertex of valence 4, an open chain closed by one edge at the
/// boundary), split into triangles so that every face is planar: a quad along its
/// shorter diagonal, a longer polygon as a fan from its first point, a boundary vertex
/// with two edges gets none.
#[derive(Debug, Clone, Default)]
pub struct HybridMesh {
    pub points: Vec<DVec3>,
    /// One circular quad per quad of the mesh, same index.
    pub quads: Vec<[u32; 4]>,
    pub triangles: Vec<[u32; 3]>,
    /// The mesh vertex each triangle belongs to.
    pub triangle_vertex: Vec<u32>,
    /// Per mesh vertex, the non-planarity of its polygon before the split (largest
    /// distance from the Newell plane over the mean edge; 0 for fewer than 4 points).
    pub vertex_polygon_nonplanarity: Vec<f64>,
}

/// Builds the hybrid mesh from the quad topology and the contact points.
pub fn hybrid_mesh(topo: &QuadTopology, contacts: &[DVec3]) -> HybridMesh {
    let mut h = HybridMesh {
        points: contacts.to_vec(),
        quads: topo.quad_edges.clone(),
        ..HybridMesh::default()
    };
    for (v, ring) in topo.vertex_edges.iter().enumerate() {
        let p: Vec<DVec3> = ring.iter().map(|&e| contacts[e as usize]).collect();
        h.vertex_polygon_nonplanarity.push(polygon_nonplanarity(&p));
        let mut push = |t: [u32; 3]| {
            h.triangles.push(t);
            h.triangle_vertex.push(v as u32);
        };
        match ring.len() {
            0..=2 => {}
            4 => {
                let [a, b, c, d] = [ring[0], ring[1], ring[2], ring[3]];
                if (p[0] - p[2]).length() <= (p[1] - p[3]).length() {
                    push([a, b, c]);
                    push([a, c, d]);
                } else {
                    push([a, b, d]);
                    push([b, c, d]);
                }
            }
            k => {
                for i in 1..k - 1 {
                    push([ring[0], ring[i], ring[i + 1]]);
                }
            }
        }
    }
    h
}

/// How exactly an almost-rhombic mesh with spheres holds its defining properties.
/// Relative measures are dimensionless; distances are in model units. The stage's
/// metrics of the same names; the labelled ones rows of its report table.
#[derive(Debug, Clone, Default, Serialize, cpmesh_pipeline::Metrics)]
pub struct RhombicQuality {
    /// max over quads |l01 − l12 + l23 − l30| / the quad's mean edge length (paper eq. 2).
    #[metric(label = "quad condition (rel.)", fmt = "{:.2e}")]
    pub quad_condition: f64,
    /// max over edges |r_i + r_j − l_ij| / l_ij: the spheres touch on every edge.
    #[metric(label = "sphere touching (rel.)", fmt = "{:.2e}")]
    pub sphere_touching: f64,
    /// max over quads of the concyclicity of its contact points ([`ContactCircle`]).
    #[metric(label = "contact concyclicity (rel.)", fmt = "{:.2e}")]
    pub contact_concyclicity: f64,
    /// max over quads of the contact quad's non-planarity.
    pub contact_nonplanarity: f64,
    /// Largest distance of a vertex from Φ (δ_prox).
    #[metric(label = "distance to Φ", fmt = "{:.2e}")]
    pub distance_to_surface: f64,
    /// Largest distance of a boundary vertex from ∂Φ (δ_prox∂); 0 without a boundary.
    pub distance_to_boundary: f64,
    pub mean_edge_length: f64,
    #[metric(label = "smallest radius", fmt = "{:.4}")]
    pub min_radius: f64,
    #[metric(label = "largest radius", fmt = "{:.4}")]
    pub max_radius: f64,
    /// max over edges |r_i − r_j| / mean radius: what the beauty term keeps small.
    #[metric(label = "largest radius jump (rel. mean)", fmt = "{:.3}")]
    pub radius_jump_max: f64,
    /// Root mean square of |r_i − r_j| / mean radius over the edges.
    pub radius_jump_rms: f64,
    /// Largest non-planarity of a vertex polygon of the hybrid mesh (before its split).
    pub vertex_polygon_nonplanarity_max: f64,
}

impl RhombicQuality {
    /// The three exactness numbers below `bar`, positive radii, everything finite.
    pub fn is_exact(&self, bar: f64) -> bool {
        self.failures(bar).is_empty()
    }

    /// What keeps the mesh from being exact at `bar`, one phrase per property.
    pub fn failures(&self, bar: f64) -> Vec<String> {
        let mut out = Vec::new();
        for (name, v) in [
            ("quad condition", self.quad_condition),
            ("sphere touching", self.sphere_touching),
            ("contact concyclicity", self.contact_concyclicity),
        ] {
            if v.is_nan() || v > bar {
                out.push(format!("{name} {v:.3e} > {bar:.0e}"));
            }
        }
        if self.min_radius.is_nan() || self.min_radius <= 0.0 {
            out.push(format!(
                "smallest sphere radius {:.3e} is not positive (no packing)",
                self.min_radius
            ));
        }
        if !(self.distance_to_surface.is_finite() && self.distance_to_boundary.is_finite()) {
            out.push("non-finite distance to Φ".into());
        }
        out
    }
}

/// Every measure of [`RhombicQuality`] for the mesh `positions`/`quads` with sphere
/// radii `radii` on the reference surface `surface`.
pub fn measure(
    positions: &[DVec3],
    radii: &[f64],
    quads: &[[u32; 4]],
    topo: &QuadTopology,
    surface: &dyn ReferenceSurface,
) -> RhombicQuality {
    let p = |v: u32| positions[v as usize];
    let len = |[a, b]: [u32; 2]| (p(a) - p(b)).length();
    let quad_condition = quads
        .par_iter()
        .map(|q| {
            let l = [0, 1, 2, 3].map(|k| len([q[k], q[(k + 1) % 4]]));
            (l[0] - l[1] + l[2] - l[3]).abs() / (0.25 * l.iter().sum::<f64>())
        })
        .reduce(|| 0.0, nan_max);
    let sphere_touching = topo
        .edges
        .par_iter()
        .map(|&e| {
            let l = len(e);
            (radii[e[0] as usize] + radii[e[1] as usize] - l).abs() / l
        })
        .reduce(|| 0.0, nan_max);
    let contacts = contact_points(positions, radii, topo);
    let circles = contact_circles(topo, &contacts);
    let hybrid = hybrid_mesh(topo, &contacts);
    let distance_to_surface = positions
        .par_iter()
        .map(|&x| (x - surface.project(x).point).length())
        .reduce(|| 0.0, nan_max);
    let distance_to_boundary = topo
        .boundary_vertices()
        .par_iter()
        .map(|&v| {
            surface
                .project_boundary(p(v))
                .map_or(0.0, |b| (p(v) - b.point).length())
        })
        .reduce(|| 0.0, nan_max);
    let mean_edge_length =
        topo.edges.iter().map(|&e| len(e)).sum::<f64>() / topo.edges.len().max(1) as f64;
    let mean_radius = radii.iter().sum::<f64>() / radii.len().max(1) as f64;
    let jumps: Vec<f64> = topo
        .edges
        .iter()
        .map(|&[a, b]| (radii[a as usize] - radii[b as usize]).abs() / mean_radius)
        .collect();
    RhombicQuality {
        quad_condition,
        sphere_touching,
        contact_concyclicity: circles.iter().map(|c| c.concyclicity).fold(0.0, nan_max),
        contact_nonplanarity: circles.iter().map(|c| c.nonplanarity).fold(0.0, nan_max),
        distance_to_surface,
        distance_to_boundary,
        mean_edge_length,
        min_radius: radii.iter().copied().fold(f64::INFINITY, f64::min),
        max_radius: radii.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        radius_jump_max: jumps.iter().copied().fold(0.0, nan_max),
        radius_jump_rms: (jumps.iter().map(|j| j * j).sum::<f64>() / jumps.len().max(1) as f64)
            .sqrt(),
        vertex_polygon_nonplanarity_max: hybrid
            .vertex_polygon_nonplanarity
            .iter()
            .copied()
            .fold(0.0, nan_max),
    }
}

/// max that keeps a NaN (a NaN measure must not read as 0).
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpmesh_mesh::generate::quad_grid;

    /// A flat unit grid with radii ½: every quad a rhombus (a square), the contact
    /// points the edge midpoints, the contact circles the squares' incircles (radius ½);
    /// every hybrid face faces +z like the grid.
    #[test]
    fn a_square_grid_has_midpoint_circles_and_upward_faces() {
        let (uv, quads) = quad_grid(3, 3);
        let positions: Vec<DVec3> = uv
            .iter()
            .map(|p| DVec3::new(3.0 * p.x, 3.0 * p.y, 0.0))
            .collect();
        let topo = QuadTopology::new(positions.len(), &quads, "grid").unwrap();
        let radii = vec![0.5; positions.len()];
        let w = contact_points(&positions, &radii, &topo);
        for (e, p) in topo.edges.iter().zip(&w) {
            let mid = 0.5 * (positions[e[0] as usize] + positions[e[1] as usize]);
            assert!((*p - mid).length() < 1e-15);
        }
        for c in contact_circles(&topo, &w) {
            let k = c.circle.unwrap();
            // The edge midpoints of a unit square are ½ from its centre.
            assert!((k.radius - 0.5).abs() < 1e-15, "{}", k.radius);
            assert!(c.concyclicity < 1e-15 && c.nonplanarity < 1e-15);
        }
        let h = hybrid_mesh(&topo, &w);
        assert_eq!(h.quads.len(), 9);
        // 4 interior vertices (2 triangles each) and 8 boundary vertices of valence 3
        // (1 each); the 4 corners have none.
        assert_eq!(h.triangles.len(), 4 * 2 + 8);
        let up = |p: &[DVec3]| {
            let n: DVec3 = (0..p.len()).map(|k| p[k].cross(p[(k + 1) % p.len()])).sum();
            n.z > 0.0
        };
        for q in &h.quads {
            assert!(up(&q.map(|v| h.points[v as usize])));
        }
        for t in &h.triangles {
            assert!(up(&t.map(|v| h.points[v as usize])), "{t:?}");
        }
        let q = measure(
            &positions,
            &radii,
            &quads,
            &topo,
            &cpmesh_surface::analytic::Plane { domain: None },
        );
        assert!(q.quad_condition < 1e-15 && q.sphere_touching < 1e-15 && q.radius_jump_max == 0.0);
    }
}
