//! Survey coordinates: a mesh far from the origin (UTM, 4.75e6 m north) reaches the same
//! exact CP mesh as at the origin. In absolute coordinates δ_bp could not get below its
//! round-off floor 4ε·|p|/l (here 4 · 2.2e-16 · 4.75e6 / 4 ≈ 1e-9, a thousand times the
//! 1e-12 target), so the solver works in a frame centred on the mesh.

use cpmesh_cp::{CpOptions, optimize};
use cpmesh_surface::{MeshSurface, ReferenceSurface, demo};
use glam::DVec3;
use std::sync::Arc;

#[test]
fn a_mesh_at_utm_coordinates_is_solved_exactly_in_a_centred_frame() {
    let s = demo::demo_surface();
    let (positions, triangles) = demo::disk_patch(&s, 16, demo::Connectivity::Irregular, 0.05, 7);
    let offset = DVec3::new(6.6e5, 4.75e6, 900.0);
    let far: Vec<DVec3> = positions.iter().map(|p| *p + offset).collect();
    let surface: Arc<dyn ReferenceSurface> = Arc::new(MeshSurface::new(&far, &triangles).unwrap());
    let r = optimize(&far, &triangles, surface, &CpOptions::default(), None).unwrap();
    let s = &r.summary;
    assert!(s.converged, "{:?}", s.notes);
    assert!(s.quality.delta_bp <= 1e-12, "δ_bp {:e}", s.quality.delta_bp);
    assert!(
        s.notes.iter().any(|n| n.contains("frame centred")),
        "the note says where it was measured: {:?}",
        s.notes
    );
    // The result is handed back in the model's coordinates, next to the input.
    let moved = r
        .positions
        .iter()
        .zip(&far)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f64::max);
    assert!(moved < 10.0, "largest move {moved}");
    let c = r.geometry.incircles[0].centre;
    assert!(
        (c - far[triangles[0][0] as usize]).length() < 10.0,
        "incircle centre {c}"
    );
}
