//! cpmesh-remesh: isotropic remeshing of a triangle mesh on the surface Φ it describes.
//!
//! The CP solver reaches an exact circle-packing mesh from "a triangle mesh that already
//! approximates Φ reasonably well": all disks and spheres are conformally equivalent,
//! but slivers, graded density and pinned corners stall it. [`remesh`] turns a user's
//! mesh into such a start:
//!
//! * **Botsch–Kobbelt** iterations: split edges longer than 4/3 of the target length,
//!   collapse edges shorter than 4/5 of it, flip edges towards valence 6 (4 on the
//!   boundary), and relax tangentially; every new or moved vertex is projected back
//!   onto Φ (the input mesh, through `cpmesh_surface::MeshSurface`), and boundary and
//!   feature vertices onto their own curve of ∂Φ or crease. Where that ends
//!   degenerate (a face below `cpmesh_mesh::DEGENERATE_ANGLE_DEG`: a uniform target
//!   much finer than an input of long slivers, a CAD export's fanned end caps and
//!   axial strips, whose long edges are cut at once into rows of points that collapses
//!   and flips cannot untangle), the remesh is redone **coarse to fine**, a few
//!   iterations at each length from the input's own down to the target, halving it
//!   each time, and the better result kept.
//! * **Lloyd relaxation**: Botsch–Kobbelt's tangential step moves a vertex to the
//!   area-weighted centroid of its one-ring faces (weighted by the density 1/L² of the
//!   size field); genus ≥ 1 inputs then get extra steps of Lloyd's iteration proper:
//!   each vertex to the centroid of its Voronoi cell restricted to the mesh (per face the
//!   part nearer to it: the quad to the edge midpoints and the circumcentre), with
//!   Delaunay flips between steps, so the mesh moves towards a restricted centroidal
//!   Voronoi tessellation of Φ, the isotropic start the CP solver needs there.
//! * **Angle improvement**: flips that raise the smallest angle of the two faces, a
//!   relaxation step and the collapse of the short edge of needles, repeated until every
//!   face has a smallest angle ≥ 15° or nothing changes.
//! * **Boundary loops** are resampled at the target spacing and stay on ∂Φ; corners of
//!   ∂Φ (turns above `corner_angle_deg`) and crease curves of Φ (`feature_angle_deg`,
//!   default 80°) are kept; the vertex where creases meet is a corner and stays, and
//!   so does a tip of Φ (a horn or spike gathering a cone's curvature within one edge
//!   length, which the output would otherwise cut off).
//! * **Size control**: a uniform target (edge length or face count, default the input's
//!   face count, refined to edges of at most [`CORNER_EDGE_FRACTION`] of the diagonal
//!   when the boundary loop the CP solver keeps on ∂Φ has corners: with the corners
//!   pinned, the exact mesh leaves Φ less for their conformal modulus the finer it is
//!   (and sliding past them a boundary edge cuts each corner by about 0.6 of an edge),
//!   and on a closed Φ to edges of at most [`COARSE_CLOSED_EDGE_FRACTION`] of the
//!   diagonal, up to [`COARSE_CLOSED_MAX_FACTOR`] times the input's faces) or a graded one between a smallest and a largest edge length, by
//!   curvature, by distance to the boundary, or from a per-vertex field. A CP mesh's
//!   incircles have diameter ≈ L/√3 on an equilateral triangle of edge L, so a range of
//!   circle diameters asked for is a range of edge lengths ([`edge_for_diameter`]); the
//!   report gives the incircle diameters reached.
//! * **Topology** (Euler characteristic, boundary loops) is checked after remeshing;
//!   a change is an error, never a silent result.
//!
//! Everything is deterministic: passes run in a fixed order and the parallel relaxation
//! is a Jacobi step (each vertex's new position from the old ones).
//!
//! ```
//! use cpmesh_remesh::{remesh, RemeshOptions, Target};
//! let sphere = cpmesh_mesh::generate::icosphere(2); // 320 faces
//! let options = RemeshOptions { target: Target::Faces(500), ..RemeshOptions::default() };
//! let out = remesh(&sphere, &options).unwrap();
//! let r = &out.report;
//! assert_eq!(r.output.euler_characteristic, 2);
//! assert!(r.quality.min_angle_deg >= 15.0);
//! assert!((r.output.faces as f64 / 500.0 - 1.0).abs() < 0.2);
//! ```

pub mod annulus;
mod curves;
mod halfedge;
mod quality;
mod remesher;
mod sizing;
mod tips;

pub use annulus::{AnnulusReport, Strategy};
pub use quality::{Distances, MeshQuality, TopologySummary, distances, folded_faces, mesh_quality};
pub use remesher::{
    COARSE_CLOSED_EDGE_FRACTION, COARSE_CLOSED_MAX_FACTOR, CORNER_EDGE_FRACTION, PhaseSeconds,
    RemeshReport, Remeshed, UNSCALED_EXTENT, remesh,
};
pub use sizing::edge_for_diameter;

/// The target size of the output's edges.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// About the input's face count (the default), more when ∂Φ has corners (see
    /// [`CORNER_EDGE_FRACTION`]) or when a closed Φ is coarse (see
    /// [`COARSE_CLOSED_EDGE_FRACTION`]).
    InputFaces,
    /// About this many faces.
    Faces(usize),
    /// This edge length everywhere (model units).
    EdgeLength(f64),
    /// Edge lengths between `min` and `max`, graded as `by` says.
    Graded { min: f64, max: f64, by: Grading },
}

/// How a graded target varies over Φ.
#[derive(Debug, Clone, PartialEq)]
pub enum Grading {
    /// Short edges where Φ bends: L = clamp(angle / κ, min, max), κ the largest normal
    /// curvature estimated at the input's vertices, so that an edge turns the normal
    /// by about `angle` radians.
    Curvature { angle: f64 },
    /// Short edges at ∂Φ, growing with the distance d to it: L = clamp(min + rate·d, min, max).
    BoundaryDistance { rate: f64 },
    /// One target edge length per input vertex (interpolated over Φ), clamped to [min, max].
    PerVertex(Vec<f64>),
    /// One target edge length per vertex of another triangle mesh lying on Φ (a
    /// previous remesh, say), interpolated on its face nearest to the point, clamped to
    /// [min, max]: a size field finer than Φ's own vertices where Φ is a coarse CAD
    /// mesh (a CP solve's size errors fed back into the remesh, see `cp.optimize`'s
    /// `size_rounds`).
    Sampled(SizeSamples),
}

/// Target edge lengths at the vertices of a triangle mesh on Φ ([`Grading::Sampled`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SizeSamples {
    pub positions: Vec<glam::DVec3>,
    pub triangles: Vec<[u32; 3]>,
    /// One finite length > 0 per position.
    pub values: Vec<f64>,
}

/// Options of [`remesh`].
#[derive(Debug, Clone, PartialEq)]
pub struct RemeshOptions {
    pub target: Target,
    /// Botsch–Kobbelt iterations (split, collapse, flip, relax). Default 10.
    pub iterations: usize,
    /// Extra Lloyd relaxation steps after them; `None`: 0 for genus 0, 10 otherwise.
    pub lloyd_iterations: Option<usize>,
    /// Interior edges whose faces meet at more than this dihedral angle (degrees) are
    /// creases kept as curves (default 80°, `None`: no creases). Only where both sides
    /// are smooth next to the edge (every other edge of its two faces bends by less than
    /// half the angle or is a crease too), not for folds (above 150°), and only crease
    /// pieces at least four target edges long: a crumpled or scanned mesh has none.
    /// `cpmesh remesh --feature-angle` and the `mesh.remesh` stage take their default
    /// from here; 0 there means `None`.
    pub feature_angle_deg: Option<f64>,
    /// Curve vertices turning by more than this (degrees, at the scale of half an edge)
    /// stay fixed as corners. Default 60: a rectangle's corner (90°) is one.
    pub corner_angle_deg: f64,
    /// Rounds of the final angle improvement. Default 8.
    pub quality_rounds: usize,
    /// Refuse a target whose output is estimated above this many faces (before any
    /// work; see [`RemeshError::TooManyFaces`]). Default [`DEFAULT_MAX_FACES`].
    pub max_faces: usize,
    /// How the output is made: `Auto` (the default) lays a lattice fitted to Φ's
    /// conformal modulus where Φ is an annulus (see [`annulus`]), the isotropic remesh
    /// elsewhere; `Isotropic` always remeshes isotropically; `Annulus` insists on the
    /// lattice. `cpmesh remesh --strategy` and `mesh.remesh`'s `strategy` set it.
    pub strategy: Strategy,
}

/// The default [`RemeshOptions::max_faces`]: 5 million faces, about 7 GB of peak
/// memory in the remesher (measured: 144 MB peak for 100 000 output faces, 1.4 kB a
/// face, see docs/notes/hardening-bounds.md), within a 24 GiB machine and more than the
/// CP solver takes on one. `cpmesh remesh --max-faces` and `mesh.remesh`'s `max_faces` raise it.
pub const DEFAULT_MAX_FACES: usize = 5_000_000;

impl Default for RemeshOptions {
    fn default() -> Self {
        RemeshOptions {
            target: Target::InputFaces,
            iterations: 10,
            lloyd_iterations: None,
            feature_angle_deg: Some(80.0),
            corner_angle_deg: 60.0,
            quality_rounds: 8,
            max_faces: DEFAULT_MAX_FACES,
            strategy: Strategy::Auto,
        }
    }
}

/// Why a mesh cannot be remeshed. Nothing is produced in every case.
#[derive(Debug, thiserror::Error)]
pub enum RemeshError {
    #[error("the mesh has no faces")]
    Empty,
    #[error(
        "face {face} has {n} vertices; remeshing needs a triangle mesh (triangulate polygons \
         first: `cpmesh remesh --triangulate` fan-splits each polygon from its first vertex, \
         exact for convex polygons; `PolyMesh::triangulate_fan` in the library)"
    )]
    NotTriangles { face: usize, n: usize },
    #[error("the mesh is not a manifold triangle mesh: {0}")]
    NonManifold(#[from] cpmesh_mesh::MeshError),
    #[error("{what} must be a finite number > 0, got {value}")]
    BadLength { what: &'static str, value: f64 },
    #[error("target face count must be at least 1, got 0")]
    ZeroFaces,
    /// The output would be too large: refused before any work.
    #[error(
        "the target asks for about {estimate:.3e} faces, above the cap of {cap} faces; ask \
         for fewer (a longer edge length or a smaller face count) or raise the cap \
         (`cpmesh remesh --max-faces`, mesh.remesh option `max_faces`) if the machine has \
         the memory (about 1.4 kB per face)"
    )]
    TooManyFaces { estimate: f64, cap: usize },
    #[error("{0}")]
    BadOption(String),
    #[error("cannot build the reference surface: {0}")]
    Surface(#[from] cpmesh_surface::SurfaceError),
    #[error(
        "remeshing changed the topology: input χ = {input_chi} with {input_loops} boundary \
         loops and {input_components} components, output χ = {output_chi} with {output_loops} \
         loops and {output_components} components (the target edge length {target:.4} is \
         probably too long for a thin part or a small hole; ask for more faces)"
    )]
    TopologyChanged {
        input_chi: i64,
        input_loops: usize,
        input_components: usize,
        output_chi: i64,
        output_loops: usize,
        output_components: usize,
        target: f64,
    },
}

/// The triangles of a polygon mesh, or [`RemeshError::NotTriangles`] naming the first
/// polygon.
pub fn triangles_of(mesh: &cpmesh_mesh::PolyMesh) -> Result<cpmesh_mesh::TriMesh, RemeshError> {
    if let Some((face, f)) = mesh.faces.iter().enumerate().find(|(_, f)| f.len() != 3) {
        return Err(RemeshError::NotTriangles { face, n: f.len() });
    }
    Ok(mesh.triangulate_fan())
}

impl Target {
    /// The target from the choices a command line or a pipeline offers: at most one of a
    /// face count, an edge length, or a range of circle diameters (graded by
    /// `grading`: `"curvature"` or `"boundary"`); none of them: the input's face count.
    pub fn from_choices(
        faces: Option<usize>,
        edge_length: Option<f64>,
        circle_diameters: Option<[f64; 2]>,
        grading: &str,
    ) -> Result<Target, RemeshError> {
        let given = [
            faces.is_some(),
            edge_length.is_some(),
            circle_diameters.is_some(),
        ]
        .iter()
        .filter(|x| **x)
        .count();
        if given > 1 {
            return Err(RemeshError::BadOption(
                "give at most one of a face count, an edge length and a circle-diameter range"
                    .into(),
            ));
        }
        Ok(match (faces, edge_length, circle_diameters) {
            (Some(0), _, _) => return Err(RemeshError::ZeroFaces),
            (Some(f), _, _) => Target::Faces(f),
            (_, Some(l), _) => Target::EdgeLength(l),
            (_, _, Some([lo, hi])) => Target::Graded {
                min: edge_for_diameter(lo),
                max: edge_for_diameter(hi),
                by: match grading {
                    "curvature" => Grading::Curvature { angle: 0.25 },
                    "boundary" => Grading::BoundaryDistance { rate: 0.25 },
                    other => {
                        return Err(RemeshError::BadOption(format!(
                            "grading {other:?}: expected \"curvature\" or \"boundary\""
                        )));
                    }
                },
            },
            _ => Target::InputFaces,
        })
    }
}
