//! The honeycomb on converged CP meshes of a bump (K > 0) and a saddle (K < 0): the
//! issue's bars, the panel counts the split promises, and the refusals.

use std::sync::Arc;

use cpmesh_cp::{CpMesh, CpOptions, optimize};
use cpmesh_plugin_honeycomb::{HoneycombError, HoneycombOptions, flat_panels, honeycomb};
use cpmesh_surface::analytic::{Domain, Height, HeightField};
use cpmesh_surface::demo::{Connectivity, demo_surface, disk_patch};

fn cp_mesh(
    surface: HeightField,
    rings: usize,
    connectivity: Connectivity,
    iterations: usize,
) -> CpMesh {
    let (p, t) = disk_patch(&surface, rings, connectivity, 0.02, 5);
    let opts = CpOptions {
        max_iterations: iterations,
        ..CpOptions::default()
    };
    let r = optimize(&p, &t, Arc::new(surface), &opts, None).unwrap();
    CpMesh::from_result(&r, &t)
}

fn saddle() -> HeightField {
    HeightField::new(
        Height::Saddle { curvature: 0.02 },
        Domain::Disk { radius: 24.0 },
    )
}

#[test]
fn bump_and_saddle_reach_the_issue_bars() {
    let cases = [
        (
            "bump",
            cp_mesh(demo_surface(), 6, Connectivity::Regular, 50),
        ),
        ("saddle", cp_mesh(saddle(), 6, Connectivity::Regular, 50)),
        (
            "bump irregular",
            cp_mesh(demo_surface(), 6, Connectivity::Irregular, 50),
        ),
    ];
    for (name, mesh) in cases {
        let h = honeycomb(&mesh, &HoneycombOptions::default()).unwrap();
        // The issue's bars: quads planar to 1e-9 relative, nodes within 1 % of L of
        // their axes. Nodes move along their axes only, so their distance is round-off
        // (coordinates ≈ 24, L ≈ 2.5: 1e-15 · 24 / 2.5 ≈ 1e-14); 1e-12 leaves room.
        assert!(
            h.max_nonplanarity() <= 1e-9,
            "{name}: {:.3e}",
            h.max_nonplanarity()
        );
        assert!(
            h.max_axis_distance() <= 1e-12,
            "{name}: {:.3e}",
            h.max_axis_distance()
        );
        // On a converged CP mesh (δ_bp ≤ 1e-12) nodes on their axes give beams whose
        // torsion is δ-sized: the hex-dual bar of 1e-6 degrees.
        assert!(
            h.max_torsion_deg() <= 1e-6,
            "{name}: {:.3e}",
            h.max_torsion_deg()
        );
        // The split: k/2 quads per even dual face, (k−1)/2 and a triangle per odd one.
        let quads: usize = h.dual_faces.iter().map(|d| d.faces.len() / 2).sum();
        let odd = h
            .dual_faces
            .iter()
            .filter(|d| d.faces.len() % 2 == 1)
            .count();
        assert_eq!((h.quads(), h.triangles()), (quads, odd), "{name}");
        // The fair terms keep the solution near the start: no apex runs away.
        assert!(h.max_slide() < 0.5, "{name}: slide {:.3}", h.max_slide());
        // Exactly planar panels flatten to round-off; the bar is 1e-9.
        let parts = flat_panels(&h, "Q").unwrap();
        let flat = parts.max_flatness_error();
        assert!(flat <= 1e-9, "{name}: flattening {flat:.3e}");
        assert_eq!(parts.parts.len(), h.panels.len());
        eprintln!(
            "{name}: {} panels, np {:.2e}, axis {:.2e}, slide {:.3}, torsion {:.2e} deg, flat {:.2e}, rounds {}",
            h.panels.len(),
            h.max_nonplanarity(),
            h.max_axis_distance(),
            h.max_slide(),
            h.max_torsion_deg(),
            flat,
            h.rounds.len()
        );
    }
}

#[test]
fn bad_input_is_refused_with_a_named_reason() {
    // Not converged: one Gauss-Newton iteration of the CP solver.
    let raw = cp_mesh(demo_surface(), 3, Connectivity::Regular, 1);
    let err = honeycomb(&raw, &HoneycombOptions::default()).unwrap_err();
    assert!(matches!(err, HoneycombError::Inexact(_)), "{err}");
    assert!(err.to_string().contains("allow_inexact"), "{err}");
    // ... accepted when asked for.
    let inexact = HoneycombOptions {
        allow_inexact: true,
        ..HoneycombOptions::default()
    };
    assert!(honeycomb(&raw, &inexact).is_ok());

    let mesh = cp_mesh(demo_surface(), 3, Connectivity::Regular, 50);
    // Valence 6 above a limit of 5.
    let opts = HoneycombOptions {
        max_valence: 5,
        ..HoneycombOptions::default()
    };
    let err = honeycomb(&mesh, &opts).unwrap_err();
    assert!(err.to_string().contains("valence 6"), "{err}");
    // Weights ≤ 0.
    for w in [0.0, -1.0, f64::NAN] {
        let opts = HoneycombOptions {
            fairness_weight: w,
            ..HoneycombOptions::default()
        };
        let err = honeycomb(&mesh, &opts).unwrap_err();
        assert!(err.to_string().contains("fairness_weight"), "{err}");
    }
}
