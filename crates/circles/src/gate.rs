//! Refusing CP meshes that are not exact: every construction of these stages is exact
//! only on an exact CP mesh (incircles touching at one point per edge), so a mesh whose
//! solve stopped early would give patterns that silently do not close.

use cpmesh_cp::CpMesh;

/// The bar for an exact CP mesh: δ_bp ≤ max(1e-12, the mesh's double-precision floor
/// of δ_bp). 1e-12 is the solver's default `cp_tolerance`; below the floor δ_bp is
/// round-off and cannot be verified.
pub const EXACT_DELTA_BP: f64 = 1e-12;

/// Why a stage refuses a CP mesh.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GateError {
    #[error(
        "the CP mesh is not exact: δ_bp = {delta_bp:.3e} > {bar:.1e} (its incircles do not touch \
         on every edge, so the constructions would not close); optimize it further \
         (cp.optimize cp_tolerance / max_iterations) or set allow_inexact = true to \
         build from it anyway"
    )]
    Inexact { delta_bp: f64, bar: f64 },
    #[error("the CP mesh has {radii} radii for {vertices} vertices")]
    RadiiCount { radii: usize, vertices: usize },
}

/// Checks that `cp` is exact. With `allow_inexact` an inexact mesh passes and the
/// returned note (for the manifest's `notes`) says by how much it misses.
pub fn check_exact(cp: &CpMesh, allow_inexact: bool) -> Result<Option<String>, GateError> {
    if cp.radii.len() != cp.positions.len() {
        return Err(GateError::RadiiCount {
            radii: cp.radii.len(),
            vertices: cp.positions.len(),
        });
    }
    let bar = EXACT_DELTA_BP.max(cp.quality.delta_bp_floor);
    let delta_bp = cp.quality.delta_bp;
    if delta_bp <= bar {
        return Ok(None);
    }
    let e = GateError::Inexact { delta_bp, bar };
    if allow_inexact {
        Ok(Some(format!("allow_inexact: {e}")))
    } else {
        Err(e)
    }
}
