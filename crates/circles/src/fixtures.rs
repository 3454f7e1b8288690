//! Converged CP meshes of the two test surfaces of the circle stages (positive and
//! negative Gaussian curvature), for tests and benchmarks.

use std::sync::Arc;

use cpmesh_cp::{CpError, CpMesh, CpOptions, optimize};
use cpmesh_surface::analytic::{Domain, Height, HeightField};
use cpmesh_surface::demo::{Connectivity, disk_patch};

/// The test surfaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TestSurface {
    /// z = 9·exp(−(x² + y²)/16²) over a disk of radius 24 (K > 0 in the middle).
    Bump,
    /// z = 0.02·(x² − y²)/2 over a disk of radius 24 (K < 0 everywhere).
    Saddle,
}

/// A converged CP mesh of `surface`: a hexagonal disk patch with `rings` rings
/// (6·rings² faces, valence 6 inside), perturbed by 2 % of the edge length, optimized
/// with the default options (f_bp to δ_bp ≤ 1e-12).
pub fn cp_mesh(surface: TestSurface, rings: usize, seed: u64) -> Result<CpMesh, CpError> {
    let height = match surface {
        TestSurface::Bump => Height::Bump {
            amplitude: 9.0,
            width: 16.0,
        },
        TestSurface::Saddle => Height::Saddle { curvature: 0.02 },
    };
    let field = HeightField::new(height, Domain::Disk { radius: 24.0 });
    let (positions, triangles) = disk_patch(&field, rings, Connectivity::Regular, 0.02, seed);
    let result = optimize(
        &positions,
        &triangles,
        Arc::new(field),
        &CpOptions::default(),
        None,
    )?;
    Ok(CpMesh::from_result(&result, &triangles))
}
