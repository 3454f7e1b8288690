//! Whether a CP mesh is exact enough for the generators that rely on its packing.

use crate::CpQuality;

impl CpQuality {
    /// The bound δ_bp is held to: `tolerance`, or the mesh's round-off floor
    /// (`delta_bp_floor`) where that is larger, since δ_bp cannot be verified below it.
    pub fn delta_bp_bound(&self, tolerance: f64) -> f64 {
        tolerance.max(self.delta_bp_floor)
    }

    /// `Err` with a message naming δ_bp and the bound when the mesh is not an exact CP
    /// mesh at `tolerance` (δ_bp above [`CpQuality::delta_bp_bound`], or not a number).
    /// Generators built on the packing (torsion-free nodes, tri-hex contact points)
    /// refuse such meshes unless told to accept them.
    pub fn require_exact(&self, tolerance: f64) -> Result<(), String> {
        let bound = self.delta_bp_bound(tolerance);
        if self.delta_bp <= bound {
            Ok(())
        } else {
            Err(format!(
                "the CP mesh is not converged: delta_bp = {:.3e} exceeds {bound:.3e} \
                 (cp_tolerance {tolerance:.1e}); optimize it further, or set \
                 allow_inexact = true to use it anyway",
                self.delta_bp
            ))
        }
    }
}

/// The δ_bp every stage built on a CP mesh holds its input to (the solver's default
/// `cp_tolerance`).
pub const STAGE_DELTA_BP: f64 = 1e-12;

/// For a stage built on a CP mesh: its manifest metrics say whether the input is an
/// exact CP mesh (`input_exact`, `input_delta_bp`, `input_delta_bp_bound`), and when it
/// is not (a `cp.optimize` with `allow_inexact = true` let it through) a warning says
/// that `property` — the structure's defining property — rests on an inexact packing and
/// holds only as far as the stage's own measures show. Returns whether it is exact.
pub fn report_input_exactness(
    ctx: &mut cpmesh_pipeline::StageContext<'_>,
    cp: &crate::CpMesh,
    property: &str,
) -> bool {
    let q = &cp.quality;
    let bound = q.delta_bp_bound(STAGE_DELTA_BP);
    let exact = q.require_exact(STAGE_DELTA_BP).is_ok();
    ctx.metric("input_exact", exact);
    ctx.metric("input_delta_bp", q.delta_bp);
    ctx.metric("input_delta_bp_bound", bound);
    if !exact {
        ctx.warn(format!(
            "INEXACT input: the CP mesh has δ_bp = {:.3e} (bound {bound:.1e}, let through by allow_inexact); {property} holds only as far as this stage's metrics measure it",
            q.delta_bp
        ));
    }
    exact
}

#[cfg(test)]
mod tests {
    use crate::CpQuality;

    #[test]
    fn exactness_uses_the_larger_of_tolerance_and_floor() {
        let q = CpQuality {
            delta_bp: 2e-12,
            delta_bp_floor: 3e-12,
            ..Default::default()
        };
        assert!(q.require_exact(1e-12).is_ok());
        let bad = CpQuality {
            delta_bp: 1e-6,
            ..q.clone()
        };
        assert!(bad.require_exact(1e-10).unwrap_err().contains("1.000e-6"));
        let nan = CpQuality {
            delta_bp: f64::NAN,
            ..q
        };
        assert!(nan.require_exact(1e-10).is_err());
    }
}
