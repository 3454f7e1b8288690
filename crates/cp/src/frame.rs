//! Solving near the origin. A coordinate of magnitude M is known to ε·M, so δ_bp cannot
//! be verified below 4ε·M/l on an edge of length l ([`crate::delta_bp_roundoff`]).
//! Survey data in UTM sits at M ≈ 4.8e6 m: with 30 m edges that floor is 1.4e-10, a
//! hundred times the 1e-12 target, and a 0.2 m edge makes it 2e-8. The CP property is
//! invariant under translation, so the solver works in a frame centred on the mesh,
//! with Φ rebuilt there, and moves the result back.

use crate::CpResult;
use crate::geometry::delta_bp_roundoff;
use glam::DVec3;

/// The centre of the bounding box of `positions` when the coordinates are farther from
/// the origin than the mesh is wide (there a centred frame gains at least a bit of
/// round-off); `None` otherwise, and for an empty or non-finite mesh.
pub(crate) fn distant_origin(positions: &[DVec3]) -> Option<DVec3> {
    let (lo, hi) = positions.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let (centre, size) = ((lo + hi) * 0.5, (hi - lo).length());
    (centre.is_finite() && size.is_finite() && centre.abs().max_element() > size).then_some(centre)
}

/// Move a result solved in the frame centred at `origin` back to model coordinates and
/// say in its notes what that costs: writing the coordinates at their model magnitude
/// rounds them again, to the floor given.
pub(crate) fn to_model(result: &mut CpResult, origin: DVec3, edges: &[[u32; 2]]) {
    for p in &mut result.positions {
        *p += origin;
    }
    for c in &mut result.geometry.incircles {
        c.centre += origin;
    }
    for points in &mut result.geometry.contact_points {
        for p in points {
            *p += origin;
        }
    }
    let p = &result.positions;
    let floor = edges
        .iter()
        .map(|&[i, j]| {
            let (a, b) = (p[i as usize], p[j as usize]);
            delta_bp_roundoff(a, b, (a - b).length())
        })
        .fold(0.0, f64::max);
    result.summary.notes.push(format!(
        "solved and measured in a frame centred at ({:.6e}, {:.6e}, {:.6e}), where the coordinates are small: δ_bp = {:.3e} there; the model coordinates (magnitude {:.1e}) round δ_bp to about {floor:.1e} again",
        origin.x,
        origin.y,
        origin.z,
        result.summary.quality.delta_bp,
        origin.abs().max_element(),
    ));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_coordinates_far_from_the_origin_are_moved() {
        let near = [DVec3::new(-1.0, 0.0, 0.0), DVec3::new(2.0, 1.0, 0.5)];
        assert_eq!(distant_origin(&near), None);
        let far: Vec<DVec3> = near
            .iter()
            .map(|p| *p + DVec3::new(6.6e5, 4.75e6, 900.0))
            .collect();
        let o = distant_origin(&far).expect("UTM-like coordinates are far");
        assert!((o - DVec3::new(6.6e5 + 0.5, 4.75e6 + 0.5, 900.25)).length() < 1e-6);
        assert_eq!(distant_origin(&[DVec3::NAN]), None);
    }
}
