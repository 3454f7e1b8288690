//! cpmesh-cp: the circle-packing mesh solver of the paper's §2.
//!
//! [`optimize`] moves the vertices of a triangle mesh so that its incircles form a
//! packing (paper eq. 3–5), keeps it on a reference surface Φ and its boundary on ∂Φ,
//! and returns the mesh with its CP geometry (radii, incircles, contact points) and a
//! [`CpSummary`] with the quality measures of Fig. 7.
//!
//! ```
//! use cpmesh_cp::{optimize, CpOptions};
//! use cpmesh_surface::demo::{demo_surface, disk_patch, Connectivity};
//! use std::sync::Arc;
//! let surface = demo_surface();
//! let (positions, triangles) = disk_patch(&surface, 6, Connectivity::Regular, 0.02, 1);
//! let result = optimize(&positions, &triangles, Arc::new(surface), &CpOptions::default(), None).unwrap();
//! assert!(result.summary.converged, "{:?}", result.summary.notes);
//! assert!(result.summary.quality.delta_bp < 1e-12);
//! ```

mod chart;
mod exactness;
pub mod geometry;
pub mod options;
pub mod residuals;
mod solver;

pub use geometry::{
    COLLAPSE_RATIO, CpGeometry, CpQuality, DEGENERATE_ANGLE_DEG, DEGENERATE_EDGE_RATIO, Incircle,
    SLIVER_ANGLE_DEG, delta_bp_roundoff,
};
pub use options::{BoundaryLoops, CornerMode, CpOptions, Energy};
pub use solver::{CpResult, CpSummary, Obstruction, RoundSummary};

use cpmesh_lsq::IterationRecord;
use cpmesh_mesh::Topology;
use cpmesh_surface::ReferenceSurface;
use glam::DVec3;
use std::sync::Arc;

#[derive(Debug, thiserror::Error)]
pub enum CpError {
    #[error("mesh: {0}")]
    Mesh(#[from] cpmesh_mesh::MeshError),
    #[error("solver input: {0}")]
    Lsq(#[from] cpmesh_lsq::LsqError),
    #[error("option {what}: vertex {vertex} does not exist (the mesh has {n} vertices)")]
    BadVertex {
        what: &'static str,
        vertex: u32,
        n: usize,
    },
    #[error("{0}")]
    Option(String),
    #[error("the mesh has no faces")]
    Empty,
    #[error(
        "the mesh is far from its reference surface: vertex {vertex} is {distance:.4e} from Φ ({:.1} % of the mesh's bounding-box diagonal, limit {:.1} %; Φ: {surface}); is the reference a surface of this object, in the same units? (option max_reference_distance)",
        100.0 * relative,
        100.0 * limit
    )]
    FarFromReference {
        vertex: usize,
        distance: f64,
        relative: f64,
        limit: f64,
        surface: String,
    },
}

/// Optimize a triangle mesh towards a CP mesh on `surface`. Only bad input is an error;
/// whether an exact CP mesh was reached is reported in the summary.
pub fn optimize(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    surface: Arc<dyn ReferenceSurface>,
    options: &CpOptions,
    progress: Option<&(dyn Fn(&IterationRecord) + Sync)>,
) -> Result<CpResult, CpError> {
    if triangles.is_empty() {
        return Err(CpError::Empty);
    }
    let topology = Topology::new(positions.len(), triangles)?;
    if !(options.max_reference_distance.is_finite() && options.max_reference_distance > 0.0) {
        return Err(CpError::Option(format!(
            "max_reference_distance must be a finite number > 0, got {}",
            options.max_reference_distance
        )));
    }
    for (name, w) in [
        ("weight_cp", options.weight_cp),
        ("weight_prox", options.weight_prox),
        ("weight_boundary", options.weight_boundary),
    ] {
        if !(w.is_finite() && w >= 0.0) {
            return Err(CpError::Option(format!(
                "{name} must be a finite number ≥ 0, got {w}"
            )));
        }
    }
    solver::Solver {
        positions,
        triangles: Arc::new(triangles.to_vec()),
        topology: &topology,
        surface,
        options,
        progress,
    }
    .run()
}

/// A CP mesh as handed between pipeline stages: the mesh, its sphere radii and CP
/// geometry, and how exactly it is CP.
#[derive(Debug, Clone)]
pub struct CpMesh {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub radii: Vec<f64>,
    pub geometry: CpGeometry,
    pub quality: CpQuality,
}

impl CpMesh {
    /// Wrap an optimization result.
    pub fn from_result(result: &CpResult, triangles: &[[u32; 3]]) -> Self {
        Self {
            positions: result.positions.clone(),
            triangles: triangles.to_vec(),
            radii: result.radii.clone(),
            geometry: result.geometry.clone(),
            quality: result.summary.quality.clone(),
        }
    }
}

/// A converged CP mesh of the demo surface (a perturbed hexagonal disk patch with
/// `rings` rings), for tests and examples of the stages that consume CP meshes.
pub fn demo_cp_mesh(
    rings: usize,
    connectivity: cpmesh_surface::demo::Connectivity,
    seed: u64,
) -> Result<CpMesh, CpError> {
    let surface = cpmesh_surface::demo::demo_surface();
    let (positions, triangles) =
        cpmesh_surface::demo::disk_patch(&surface, rings, connectivity, 0.02, seed);
    let result = optimize(
        &positions,
        &triangles,
        Arc::new(surface),
        &CpOptions::default(),
        None,
    )?;
    Ok(CpMesh::from_result(&result, &triangles))
}
