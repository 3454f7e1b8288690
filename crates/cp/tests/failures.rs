//! Failures are not successes: a collapsed or degenerate mesh, an infinite or NaN
//! measure, or an input far from its reference surface is never reported as an exact CP
//! mesh.

use cpmesh_cp::geometry::quality;
use cpmesh_cp::{CornerMode, CpError, CpGeometry, CpOptions, optimize};
use cpmesh_mesh::Topology;
use cpmesh_mesh::generate::{GridPattern, grid, icosphere};
use cpmesh_surface::{MeshSurface, ReferenceSurface};
use glam::{DVec2, DVec3};
use std::path::PathBuf;
use std::sync::Arc;

/// A flat n × n grid of a 30 × 30 square.
fn square(n: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let (params, t) = grid(n, n, GridPattern::Regular);
    (
        params
            .iter()
            .map(|u| DVec3::new(30.0 * u.x, 30.0 * u.y, 0.0))
            .collect(),
        t,
    )
}

fn measure(p: &[DVec3], t: &[[u32; 3]]) -> cpmesh_cp::CpQuality {
    let topo = Topology::new(p.len(), t).unwrap();
    let g = CpGeometry::new(p, t);
    quality(p, t, &topo, &g, &vec![0.0; p.len()], &[])
}

/// Two vertices merged (an edge of zero length, its two faces flat): δ_bp is 0/0 there.
/// The measures must say infinite and degenerate, never "within tolerance".
#[test]
fn a_collapsed_edge_is_degenerate_and_its_delta_bp_is_not_finite() {
    let (mut p, t) = square(4);
    // Vertex 6 onto vertex 7 (neighbours in the grid's second row).
    p[6] = p[7];
    let q = measure(&p, &t);
    assert!(
        !q.delta_bp.is_finite(),
        "δ_bp of a zero-length edge is 0/0: {}",
        q.delta_bp
    );
    assert!(q.zero_length_edges >= 1, "{q:?}");
    assert!(q.zero_area_faces >= 2, "{q:?}");
    assert_eq!(q.min_angle_deg, 0.0);
    let why = q.degeneracies();
    assert!(
        why.iter().any(|w| w.contains("collapsed")) && why.iter().any(|w| w.contains("zero area")),
        "{why:?}"
    );
    // The untouched grid is not degenerate (45° angles, equal edges).
    let (p, t) = square(4);
    assert!(measure(&p, &t).degeneracies().is_empty());
}

/// All vertices projected onto one point (what happened with a reference surface of
/// another object): every angle used to read 180° and δ_bp 0.
#[test]
fn a_mesh_collapsed_to_a_point_is_degenerate() {
    let (p, t) = square(3);
    let q = measure(&vec![DVec3::new(5.0, 5.0, 5.0); p.len()], &t);
    assert_eq!(q.min_angle_deg, 0.0, "flat faces have an angle of 0");
    assert_eq!(q.zero_area_faces, t.len());
    assert!(!q.degeneracies().is_empty());
}

/// A mesh optimized against a reference surface of another object is refused before
/// solving, naming the farthest vertex and the limit.
#[test]
fn a_mesh_far_from_its_reference_is_an_error() {
    let (p, t) = square(6);
    // Φ: a unit-ish sphere far away from the square.
    let s = icosphere(2);
    let far: Vec<DVec3> = s
        .positions
        .iter()
        .map(|&q| q * 10.0 + DVec3::new(200.0, 0.0, 0.0))
        .collect();
    let phi: Arc<dyn ReferenceSurface> = Arc::new(MeshSurface::new(&far, &s.triangles).unwrap());
    let e = optimize(&p, &t, phi, &CpOptions::default(), None).unwrap_err();
    assert!(matches!(e, CpError::FarFromReference { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("far from its reference") && msg.contains("max_reference_distance"),
        "{msg}"
    );
    // The same square as its own reference, lifted by 1 % of its diagonal (≈ 42): near
    // enough, so it is solved.
    let lifted: Vec<DVec3> = p.iter().map(|&q| q + DVec3::Z * 0.42).collect();
    let phi: Arc<dyn ReferenceSurface> = Arc::new(MeshSurface::new(&p, &t).unwrap());
    assert!(optimize(&lifted, &t, phi, &CpOptions::default(), None).is_ok());
}

/// The first repro of the issue, made small: a coarse isotropic mesh of a rectangle with
/// corners, optimized against a finer mesh of the same rectangle as Φ, corners sliding and
/// no boundary term. Projection onto ∂Φ used to merge boundary vertices at the corners and
/// report the collapse as converged. Whatever the solver reaches, a mesh it calls exact
/// must have a finite δ_bp within the tolerance and nothing collapsed.
#[test]
fn sliding_corners_never_report_a_collapse_as_converged() {
    // Φ: 20 × 20 grid of a 40 × 24 saddle patch; the input: a 5 × 3 grid of the same,
    // so that each corner of ∂Φ lies between few, long boundary edges.
    let height = |x: f64, y: f64| 0.004 * (x * x - y * y);
    let mesh = |nu: usize, nv: usize, pattern| {
        let (params, t) = grid(nu, nv, pattern);
        let p: Vec<DVec3> = params
            .iter()
            .map(|u: &DVec2| {
                let (x, y) = (40.0 * u.x - 20.0, 24.0 * u.y - 12.0);
                DVec3::new(x, y, height(x, y))
            })
            .collect();
        (p, t)
    };
    let (phi_p, phi_t) = mesh(20, 20, GridPattern::Regular);
    let phi: Arc<dyn ReferenceSurface> = Arc::new(MeshSurface::new(&phi_p, &phi_t).unwrap());
    for (nu, nv) in [(5, 3), (8, 5)] {
        let (p, t) = mesh(nu, nv, GridPattern::Regular);
        let o = CpOptions {
            corners: CornerMode::Slide,
            weight_boundary: 0.0,
            max_iterations: 40,
            ..CpOptions::default()
        };
        let r = optimize(&p, &t, phi.clone(), &o, None).unwrap();
        let s = &r.summary;
        let q = &s.quality;
        eprintln!(
            "{nu}×{nv}: converged {} δ_bp {:.3e} min angle {:.2}° shortest edge {:.2e} degenerate {:?} notes {:?}",
            s.converged, q.delta_bp, q.min_angle_deg, q.shortest_edge_ratio, s.degenerate, s.notes
        );
        if s.converged {
            assert!(q.delta_bp.is_finite() && q.delta_bp <= 1e-12, "{q:?}");
            assert!(s.degenerate.is_empty(), "{:?}", s.degenerate);
            assert_eq!(q.zero_length_edges, 0);
            assert_eq!(q.zero_area_faces, 0);
        } else {
            assert!(
                !s.obstructions.is_empty(),
                "an inexact result names its obstruction"
            );
        }
        // Whatever the verdict, no round's collapse is handed back as the result.
        assert_eq!(q.zero_length_edges, 0, "{q:?}");
    }
}

/// The real repro file (a pymeshlab remesh of the canyon terrain, 2 997 faces) with the
/// original as Φ, `--corners slide --weights 1,1,0`: it collapsed edges in 2 iterations
/// and reported converged with δ_bp = inf. Skipped, with a message, where the shared mesh
/// folder is not next to the repository.
#[test]
fn across_river_repro_is_not_a_false_success() {
    let Some(root) = cpmesh_mesh::test_meshes::third_party_meshes_or_skip(
        "repro/AcrossRiver-isotropic-2pct.obj.gz",
    ) else {
        return;
    };
    let (input, reference) = (
        root.join("repro/AcrossRiver-isotropic-2pct.obj.gz"),
        root.join("AcrossRiver.stl.gz"),
    );
    let load = |p: &PathBuf| {
        cpmesh_mesh::TriMesh::try_from(cpmesh_mesh::read_mesh(p).unwrap().mesh).unwrap()
    };
    let (m, phi) = (load(&input), load(&reference));
    let surface: Arc<dyn ReferenceSurface> =
        Arc::new(MeshSurface::new(&phi.positions, &phi.triangles).unwrap());
    let o = CpOptions {
        corners: CornerMode::Slide,
        weight_boundary: 0.0,
        ..CpOptions::default()
    };
    let r = optimize(&m.positions, &m.triangles, surface, &o, None).unwrap();
    let s = &r.summary;
    let q = &s.quality;
    eprintln!(
        "AcrossRiver repro: converged {} δ_bp {:.3e} iterations {} min angle {:.2}° boundary drift {:.3e} notes {:?}",
        s.converged, q.delta_bp, s.iterations, q.min_angle_deg, q.boundary_drift, s.notes
    );
    assert!(
        q.delta_bp.is_finite(),
        "the returned mesh is the best non-collapsed one"
    );
    assert_eq!(q.zero_length_edges, 0);
    if s.converged {
        assert!(q.delta_bp <= 1e-12 && s.degenerate.is_empty(), "{q:?}");
    }
}
