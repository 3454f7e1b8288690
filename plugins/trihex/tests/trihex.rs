//! The tri-hex mesh on converged CP meshes of a bump (K > 0) and a saddle (K < 0): the
//! issue's bars, the layout counts, the beams and the refusals.

use std::sync::Arc;

use cpmesh_cp::{CpMesh, CpOptions, optimize};
use cpmesh_plugin_trihex::{TriHexError, TriHexOptions, flat_panels, trihex};
use cpmesh_surface::analytic::{Domain, Height, HeightField};
use cpmesh_surface::demo::{Connectivity, demo_surface, disk_patch};

fn cp_mesh(surface: HeightField, rings: usize, iterations: usize) -> CpMesh {
    let (p, t) = disk_patch(&surface, rings, Connectivity::Regular, 0.02, 5);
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
    for (name, mesh) in [
        ("bump", cp_mesh(demo_surface(), 6, 50)),
        ("saddle", cp_mesh(saddle(), 6, 50)),
    ] {
        let opts = TriHexOptions::default();
        let t = trihex(&mesh, &opts).unwrap();
        let n_edges = mesh.triangles.len() * 3 / 2 + 18; // 6·6 boundary edges / 2
        assert_eq!(t.points.len(), n_edges, "{name}: one vertex per CP edge");
        assert_eq!(t.triangles.len(), mesh.triangles.len(), "{name}");
        // Interior vertices of the regular patch have valence 6: hexagons.
        let interior = t.polygons.iter().filter(|p| !p.boundary).count();
        assert!(
            t.polygons
                .iter()
                .filter(|p| !p.boundary)
                .all(|p| p.corners.len() == 6)
        );
        assert_eq!(
            interior,
            1 + 3 * 5 * 6,
            "{name}: 1 + 3k(k+1) − 6k interior vertices"
        );
        // The issue's bars: hexagons planar to 1e-10 relative, no vertex moved by more
        // than 10 % of the mean edge length.
        let (np, shift) = (t.max_hexagon_nonplanarity(), t.max_shift());
        assert!(np <= 1e-10, "{name}: hexagon non-planarity {np:.3e}");
        assert!(
            t.max_nonplanarity() <= 1e-10,
            "{name}: boundary polygons too"
        );
        assert!(shift <= 0.1, "{name}: largest shift {shift:.4} L");
        // The continuation: several rounds, planarity improving from each to the next.
        let r = &t.rounds;
        assert!(r.len() >= 2, "{name}");
        assert!(
            r.windows(2)
                .all(|w| w[1].max_nonplanarity < w[0].max_nonplanarity),
            "{name}"
        );
        // Every beam's torsion is reported and finite; the axis is a unit vector.
        assert_eq!(t.beams.len(), 3 * mesh.triangles.len());
        assert!(t.beams.iter().all(|b| b.torsion_deg.is_finite()));
        assert!(t.axes.iter().all(|a| (a.length() - 1.0).abs() < 1e-12));
        // Flattened panels: the bar is 1e-9 relative to their size.
        let parts = flat_panels(&t, &opts).unwrap();
        let flat = parts.max_flatness_error();
        assert!(flat <= 1e-9, "{name}: flattening {flat:.3e}");
        eprintln!(
            "{name}: np {np:.2e}, shift {:.2} %, irregularity {:.2} %, torsion max {:.3} mean {:.3} deg, flat {flat:.1e}, rounds {}",
            100.0 * shift,
            100.0 * t.max_irregularity(),
            t.max_torsion_deg(),
            t.mean_torsion_deg(),
            r.len()
        );
        for x in r {
            eprintln!(
                "  w_c {:.0e} w_r {:.0e}: hex np {:.2e}, shift {:.3} %, irr {:.3} %, it {}",
                x.closeness_weight,
                x.regularity_weight,
                x.max_hexagon_nonplanarity,
                100.0 * x.max_shift,
                100.0 * x.max_irregularity,
                x.cost.iterations
            );
        }
    }
}

#[test]
fn bad_input_is_refused_with_a_named_reason() {
    let raw = cp_mesh(demo_surface(), 3, 1);
    let err = trihex(&raw, &TriHexOptions::default()).unwrap_err();
    assert!(matches!(err, TriHexError::Inexact(_)), "{err}");
    assert!(err.to_string().contains("allow_inexact"), "{err}");

    let mesh = cp_mesh(demo_surface(), 3, 50);
    let opts = TriHexOptions {
        max_valence: 5,
        ..TriHexOptions::default()
    };
    let err = trihex(&mesh, &opts).unwrap_err();
    assert!(err.to_string().contains("valence 6"), "{err}");
    for (name, opts) in [
        (
            "closeness_weight",
            TriHexOptions {
                closeness_weight: 0.0,
                ..TriHexOptions::default()
            },
        ),
        (
            "regularity_weight",
            TriHexOptions {
                regularity_weight: -1.0,
                ..TriHexOptions::default()
            },
        ),
    ] {
        let err = trihex(&mesh, &opts).unwrap_err();
        assert!(err.to_string().contains(name), "{err}");
    }
}
