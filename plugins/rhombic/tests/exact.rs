//! The three exactness numbers of issue 11 on quad patches of a bump and a saddle
//! (the same generator as `mesh.patch connectivity = "quad"`), asserted at 1e-12.

use cpmesh_plugin_init::{PatchOptions, make_patch, patch_quads};
use cpmesh_plugin_rhombic::derived::{contact_circles, contact_points, hybrid_mesh};
use cpmesh_plugin_rhombic::solve::{EXACT_BAR, RhombicOptions, RhombicResult, optimize};
use std::sync::Arc;

fn patch(surface: &str, domain: &str, resolution: u32) -> PatchOptions {
    PatchOptions {
        surface: surface.into(),
        amplitude: 9.0,
        width: 16.0,
        curvature: 0.02,
        wavelength: 8.0,
        domain: domain.into(),
        size: 24.0,
        aspect: 1.0,
        connectivity: "quad".into(),
        resolution,
        perturbation: 0.05,
        seed: 3,
        write_obj: false,
    }
}

fn solve(o: &PatchOptions) -> (RhombicResult, Vec<[u32; 4]>) {
    let (mesh, field) = make_patch(o);
    let quads = patch_quads(o).unwrap();
    let r = optimize(
        &mesh.positions,
        &quads,
        Arc::new(field),
        &RhombicOptions::default(),
        "test patch",
        None,
    )
    .unwrap();
    (r, quads)
}

/// The bar is the 1e-12; a converged Gauss-Newton solve leaves round-off
/// (1e-15 .. 1e-14 relative on these 48-unit patches), a stalled one 1e-6 or more.
fn check(surface: &str, domain: &str) {
    let (r, quads) = solve(&patch(surface, domain, 4));
    let s = &r.summary;
    let q = &s.quality;
    eprintln!("{surface}/{domain}: {:#?}", s);
    assert!(s.exact, "{surface}/{domain}: {:?}", s.failures);
    assert!(
        q.quad_condition <= EXACT_BAR,
        "{surface}: quad {:e}",
        q.quad_condition
    );
    assert!(
        q.sphere_touching <= EXACT_BAR,
        "{surface}: touching {:e}",
        q.sphere_touching
    );
    assert!(
        q.contact_concyclicity <= EXACT_BAR,
        "{surface}: concyclicity {:e}",
        q.contact_concyclicity
    );
    // The start is not almost-rhombic: the solve did something.
    assert!(
        s.initial.quad_condition > 1e-3,
        "{:e}",
        s.initial.quad_condition
    );
    // On Φ: the proximity terms converge with the contact term (model units, mesh size 48).
    assert!(q.distance_to_surface < 1e-10 && q.distance_to_boundary < 1e-10);
    assert!(q.min_radius > 0.0);
    // The contact quads are circles, so planar; the hybrid mesh has one circular quad
    // per quad and two triangles per interior vertex (valence 4).
    let contacts = contact_points(&r.positions, &r.radii, &r.topology);
    let circles = contact_circles(&r.topology, &contacts);
    assert!(
        circles
            .iter()
            .all(|c| c.nonplanarity < 1e-12 && c.circle.is_some())
    );
    let h = hybrid_mesh(&r.topology, &contacts);
    assert_eq!(h.quads.len(), quads.len());
    let interior = r.topology.boundary.iter().filter(|b| !**b).count();
    assert!(h.triangles.len() >= 2 * interior);
}

#[test]
fn bump_rectangle_is_exact() {
    check("bump", "rectangle");
}

#[test]
fn saddle_rectangle_is_exact() {
    check("saddle", "rectangle");
}

#[test]
fn bump_disk_is_exact() {
    check("bump", "disk");
}

#[test]
fn saddle_disk_is_exact() {
    check("saddle", "disk");
}

/// The beauty round evens the radii: the exact mesh reached through it has smaller
/// radius jumps between neighbours than the one the plain solve lands on, and is exact
/// all the same.
#[test]
fn the_beauty_round_evens_the_radii() {
    for surface in ["bump", "saddle"] {
        let o = patch(surface, "disk", 4);
        let (mesh, field) = make_patch(&o);
        let quads = patch_quads(&o).unwrap();
        let field: Arc<dyn cpmesh_surface::ReferenceSurface> = Arc::new(field);
        let run = |beauty_weight: f64| {
            let opts = RhombicOptions {
                beauty_weight,
                ..RhombicOptions::default()
            };
            optimize(&mesh.positions, &quads, field.clone(), &opts, "t", None)
                .unwrap()
                .summary
        };
        let (plain, beautiful) = (run(0.0), run(0.01));
        eprintln!(
            "{surface}: rms jump {:.4} → {:.4}, max {:.4} → {:.4}",
            plain.quality.radius_jump_rms,
            beautiful.quality.radius_jump_rms,
            plain.quality.radius_jump_max,
            beautiful.quality.radius_jump_max
        );
        assert!(
            plain.exact && beautiful.exact,
            "{:?} {:?}",
            plain.failures,
            beautiful.failures
        );
        assert!(
            beautiful.quality.radius_jump_rms < plain.quality.radius_jump_rms
                && beautiful.quality.radius_jump_max < plain.quality.radius_jump_max,
            "{surface}"
        );
    }
}
