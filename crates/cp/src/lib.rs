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
pub mod coverage;
pub mod derived;
mod exactness;
mod frame;
pub use exactness::{STAGE_DELTA_BP, report_input_exactness};
pub mod geometry;
pub mod modulus;
pub mod options;
pub mod residuals;
mod solver;

pub use coverage::{Coverage, CoverageReport};
pub use derived::{ConnectivityError, CpDerived, DualEdge};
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
use std::sync::{Arc, OnceLock};

/// The inner errors of [`CpError::Mesh`] and [`CpError::Lsq`] are in their message and
/// not also their `source()`: an error chain printed whole (the CLI's `{:#}`) said
/// "solver input: non-finite initial value at variable 2: non-finite initial value at
/// variable 2".
#[derive(Debug, thiserror::Error)]
pub enum CpError {
    #[error("mesh: {0}")]
    Mesh(cpmesh_mesh::MeshError),
    #[error("solver input: {0}")]
    Lsq(cpmesh_lsq::LsqError),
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

impl From<cpmesh_mesh::MeshError> for CpError {
    fn from(e: cpmesh_mesh::MeshError) -> Self {
        CpError::Mesh(e)
    }
}

impl From<cpmesh_lsq::LsqError> for CpError {
    fn from(e: cpmesh_lsq::LsqError) -> Self {
        CpError::Lsq(e)
    }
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
    let triangles = Arc::new(triangles.to_vec());
    let solve = |positions: &[DVec3], surface| {
        solver::Solver {
            positions,
            triangles: triangles.clone(),
            topology: &topology,
            surface,
            options,
            progress,
        }
        .run()
    };
    let local = frame::distant_origin(positions)
        .and_then(|origin| Some((origin, surface.translated(-origin)?)));
    match local {
        Some((origin, local_surface)) => {
            let moved: Vec<DVec3> = positions.iter().map(|p| *p - origin).collect();
            let mut result = solve(&moved, local_surface)?;
            let edges: Vec<[u32; 2]> = topology.edges().iter().map(|e| e.v).collect();
            frame::to_model(&mut result, origin, &edges);
            Ok(result)
        }
        None => solve(positions, surface),
    }
}

/// A CP mesh as handed between pipeline stages: the mesh, its sphere radii and CP
/// geometry (incircles, contact points), how exactly it is CP, and — computed on first
/// use, once for every stage that reads it — its connectivity, per-edge contact
/// points, sphere planes and hex dual ([`CpMesh::derived`]).
///
/// ```
/// let cp = cpmesh_cp::demo_cp_mesh(3, cpmesh_surface::demo::Connectivity::Regular, 1).unwrap();
/// let d = cp.derived().unwrap();
/// // A beam per interior edge, between the nodes (incircle centres) of its two faces.
/// let interior = d.topology.edges().iter().filter(|e| e.faces[1].is_some()).count();
/// assert_eq!(d.dual_edges.len(), interior);
/// // The second call returns the same structure: it is built once.
/// assert!(std::ptr::eq(d, cp.derived().unwrap()));
/// ```
#[derive(Debug, Clone)]
pub struct CpMesh {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub radii: Vec<f64>,
    pub geometry: CpGeometry,
    pub quality: CpQuality,
    derived: OnceLock<Result<CpDerived, ConnectivityError>>,
}

impl CpMesh {
    /// A CP mesh from its parts (the derived structure is built on first use).
    pub fn new(
        positions: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
        radii: Vec<f64>,
        geometry: CpGeometry,
        quality: CpQuality,
    ) -> Self {
        Self {
            positions,
            triangles,
            radii,
            geometry,
            quality,
            derived: OnceLock::new(),
        }
    }

    /// Wrap an optimization result.
    pub fn from_result(result: &CpResult, triangles: &[[u32; 3]]) -> Self {
        Self::new(
            result.positions.clone(),
            triangles.to_vec(),
            result.radii.clone(),
            result.geometry.clone(),
            result.summary.quality.clone(),
        )
    }

    /// Connectivity and derived geometry, built on the first call and shared after.
    /// Changing `positions` or `triangles` after the first call leaves it stale: make
    /// a new `CpMesh` instead.
    pub fn derived(&self) -> Result<&CpDerived, ConnectivityError> {
        self.derived
            .get_or_init(|| CpDerived::new(&self.positions, &self.triangles, &self.geometry))
            .as_ref()
            .map_err(Clone::clone)
    }

    /// The half-edge/edge connectivity ([`CpMesh::derived`]'s).
    pub fn topology(&self) -> Result<&Topology, ConnectivityError> {
        self.derived().map(|d| &d.topology)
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
