//! What the remesher promises, measured: angles, valences, sizes, topology, distances.

use crate::halfedge::angles;
use cpmesh_mesh::{Topology, TriMesh};
use cpmesh_surface::{MeshSurface, ReferenceSurface};
use rayon::prelude::*;
use serde::Serialize;

/// Element quality of a triangle mesh.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct MeshQuality {
    /// Smallest interior angle over all faces (degrees).
    pub min_angle_deg: f64,
    /// Share of faces whose smallest angle is ≥ 30°.
    pub share_min_angle_30: f64,
    /// Faces whose smallest angle is below 15°.
    pub faces_below_15: usize,
    /// Largest interior angle over all faces (degrees).
    pub max_angle_deg: f64,
    /// Share of interior vertices of valence 6.
    pub share_valence_6: f64,
    /// Smallest and largest valence of interior vertices.
    pub valence_range: [usize; 2],
    /// Shortest, mean and longest edge.
    pub edge_length: [f64; 3],
    /// Incircle diameters of the faces: smallest, 5th percentile, median, 95th
    /// percentile, largest (a CP mesh's circles are its incircles).
    pub incircle_diameter: [f64; 5],
    /// Faces turned over against Φ (see [`folded_faces`]); 0 where Φ is not known.
    pub folded_faces: usize,
}

impl MeshQuality {
    /// How the mesh misses the start the CP solver needs (smallest angle ≥ 30° on at
    /// least 99 % of the faces, none below 15°), in words; `None` when it meets it.
    pub fn start_bar_miss(&self) -> Option<String> {
        let mut misses = Vec::new();
        if self.faces_below_15 > 0 {
            misses.push(format!(
                "{} faces below 15° (smallest {:.1}°)",
                self.faces_below_15, self.min_angle_deg
            ));
        }
        if self.folded_faces > 0 {
            misses.push(format!("{} faces turned over against Φ", self.folded_faces));
        }
        if self.share_min_angle_30 < 0.99 {
            misses.push(format!(
                "{:.2} % of the faces at 30° or more (99 % asked)",
                100.0 * self.share_min_angle_30
            ));
        }
        (!misses.is_empty()).then(|| misses.join(", "))
    }

    /// Whether a face is degenerate (smallest angle below
    /// [`cpmesh_mesh::DEGENERATE_ANGLE_DEG`]): the CP solver cannot start from it.
    pub fn is_degenerate(&self) -> bool {
        // NaN (an empty or broken mesh) counts as degenerate.
        self.min_angle_deg.is_nan() || self.min_angle_deg < cpmesh_mesh::DEGENERATE_ANGLE_DEG
    }
}

/// Counts of a mesh's topology.
#[derive(Debug, Clone, Default, Serialize, PartialEq, Eq)]
pub struct TopologySummary {
    pub vertices: usize,
    pub faces: usize,
    pub euler_characteristic: i64,
    pub boundary_loops: usize,
    pub components: usize,
    /// `None` with several components.
    pub genus: Option<i64>,
}

impl TopologySummary {
    pub fn of(topo: &Topology) -> TopologySummary {
        TopologySummary {
            vertices: topo.n_vertices(),
            faces: topo.n_faces(),
            euler_characteristic: topo.euler_characteristic(),
            boundary_loops: topo.boundary_loops().len(),
            components: topo.components().len(),
            genus: topo.genus(),
        }
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Angles, valences, edge lengths and incircle diameters of `mesh`.
pub fn mesh_quality(mesh: &TriMesh, topo: &Topology) -> MeshQuality {
    let per_face: Vec<(f64, f64, f64)> = (0..mesh.triangles.len())
        .into_par_iter()
        .map(|f| {
            let [a, b, c] = mesh.triangle(f);
            let ang = angles(a, b, c);
            let mn = ang[0].min(ang[1]).min(ang[2]).to_degrees();
            let mx = ang[0].max(ang[1]).max(ang[2]).to_degrees();
            let per = (b - a).length() + (c - b).length() + (a - c).length();
            let area = 0.5 * (b - a).cross(c - a).length();
            (mn, mx, 4.0 * area / per)
        })
        .collect();
    let nf = per_face.len().max(1) as f64;
    let mut diam: Vec<f64> = per_face.iter().map(|x| x.2).collect();
    diam.sort_by(f64::total_cmp);
    let mut v6 = 0usize;
    let mut interior = 0usize;
    let mut vr = [usize::MAX, 0];
    for v in 0..topo.n_vertices() {
        if topo.is_boundary_vertex(v) || topo.valence(v) == 0 {
            continue;
        }
        interior += 1;
        let k = topo.valence(v);
        v6 += usize::from(k == 6);
        vr = [vr[0].min(k), vr[1].max(k)];
    }
    if interior == 0 {
        vr = [0, 0];
    }
    let lens: Vec<f64> = topo
        .edges()
        .iter()
        .map(|e| (mesh.positions[e.v[0] as usize] - mesh.positions[e.v[1] as usize]).length())
        .collect();
    MeshQuality {
        min_angle_deg: per_face.iter().map(|x| x.0).fold(f64::INFINITY, f64::min),
        share_min_angle_30: per_face.iter().filter(|x| x.0 >= 30.0).count() as f64 / nf,
        faces_below_15: per_face.iter().filter(|x| x.0 < 15.0).count(),
        max_angle_deg: per_face.iter().map(|x| x.1).fold(0.0, f64::max),
        share_valence_6: v6 as f64 / interior.max(1) as f64,
        valence_range: vr,
        edge_length: [
            lens.iter().copied().fold(f64::INFINITY, f64::min),
            lens.iter().sum::<f64>() / lens.len().max(1) as f64,
            lens.iter().copied().fold(0.0, f64::max),
        ],
        incircle_diameter: [
            percentile(&diam, 0.0),
            percentile(&diam, 0.05),
            percentile(&diam, 0.5),
            percentile(&diam, 0.95),
            percentile(&diam, 1.0),
        ],
        folded_faces: 0,
    }
}

/// Cosine below which a face's normal counts as turned over against Φ's (120°). A face
/// bridging a knife edge of Φ (two sheets meeting at 150°: CGAL's part) stands across
/// both sheets' normals at 100–110°; a face folded onto its neighbours is turned by
/// about 180°.
pub(crate) const FOLDED_COS: f64 = -0.5;

/// Faces of `mesh` (its vertices on Φ) turned over against Φ: at three points inside
/// the face, one near each corner, Φ's normal under the point is turned from the face's
/// by more than 120° ([`FOLDED_COS`]). Inside, because a corner on a vertex or crease of
/// Φ finds the normal of any face there; three, because a face across a crease leans
/// to both sides.
pub fn folded_faces(mesh: &TriMesh, phi: &MeshSurface) -> usize {
    (0..mesh.triangles.len())
        .into_par_iter()
        .filter(|&f| {
            let corners = mesh.triangle(f);
            let [a, b, c] = corners;
            let n = (b - a).cross(c - a).normalize_or_zero();
            let centroid = (a + b + c) / 3.0;
            n != glam::DVec3::ZERO
                && corners.iter().all(|&p| {
                    let inside = 0.75 * p + 0.25 * centroid;
                    phi.project(inside).normal.normalize_or_zero().dot(n) < FOLDED_COS
                })
        })
        .count()
}

/// How far a mesh is from Φ and Φ from it, relative to Φ's bounding-box diagonal.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Distances {
    /// Φ's bounding-box diagonal (model units).
    pub diagonal: f64,
    /// Largest distance of a mesh vertex to Φ, / diagonal.
    pub mesh_to_phi: f64,
    /// Largest distance of a vertex of Φ to the mesh, / diagonal.
    pub phi_to_mesh: f64,
    /// Largest distance of a boundary vertex of the mesh to ∂Φ, / diagonal (0 without
    /// boundary).
    pub boundary_drift: f64,
}

/// Distances between `mesh` and Φ given as the triangle mesh `phi`.
pub fn distances(mesh: &TriMesh, phi: &TriMesh) -> Result<Distances, crate::RemeshError> {
    let phi_surface = MeshSurface::new(&phi.positions, &phi.triangles)?;
    let mesh_surface = MeshSurface::new(&mesh.positions, &mesh.triangles)?;
    let diagonal = phi
        .bounding_box()
        .map(|(lo, hi)| (hi - lo).length())
        .unwrap_or(1.0);
    let far = |from: &[glam::DVec3], to: &MeshSurface| -> f64 {
        from.par_iter()
            .map(|&p| (to.project(p).point - p).length())
            .reduce(|| 0.0, f64::max)
    };
    let topo = mesh.topology()?;
    let boundary: Vec<glam::DVec3> = (0..mesh.positions.len())
        .filter(|&v| topo.is_boundary_vertex(v))
        .map(|v| mesh.positions[v])
        .collect();
    let drift = boundary
        .par_iter()
        .map(|&p| {
            phi_surface
                .project_boundary(p)
                .map_or(f64::INFINITY, |b| (b.point - p).length())
        })
        .reduce(|| 0.0, f64::max);
    Ok(Distances {
        diagonal,
        mesh_to_phi: far(&mesh.positions, &phi_surface) / diagonal,
        phi_to_mesh: far(&phi.positions, &mesh_surface) / diagonal,
        boundary_drift: drift / diagonal,
    })
}
