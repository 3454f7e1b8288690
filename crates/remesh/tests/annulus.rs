//! The annulus lattice (`Strategy::Auto` on a tube): the connectivity's modulus fits Φ's
//! where the isotropic remesh's does not, the lattice lies on Φ with its two loops on
//! ∂Φ, and where it does not fit (a graded target, a Φ that grades it) the isotropic
//! remesh stays, with the reason.

use cpmesh_mesh::{Topology, TriMesh};
use cpmesh_remesh::annulus::{annulus_modulus, lattice_modulus};
use cpmesh_remesh::{RemeshOptions, Strategy, Target, distances, remesh};
use cpmesh_surface::building::{hypar_roof, open_tube};

fn mesh((positions, triangles): (Vec<glam::DVec3>, Vec<[u32; 3]>)) -> TriMesh {
    TriMesh::new(positions, triangles)
}

/// The tube of the boundaries table: radius 1, height 3, 48 × 28 (2 688 faces).
/// Measured: the isotropic remesh's connectivity +5.71 % longer than Φ, the lattice of
/// 47 × 26 within 0.2 % of Φ's modulus as the lattice itself measures it (the integers
/// near 2 688 faces allow no closer: one ring is 3.8 %, and over the segment counts in
/// reach the best remainder is 0.15 %).
#[test]
fn a_tube_gets_a_lattice_that_fits_its_modulus() {
    let phi = mesh(open_tube(1.0, 3.0, 48, 28));
    let out = remesh(&phi, &RemeshOptions::default()).unwrap();
    let a = out.report.annulus.as_ref().expect("an annulus report");
    eprintln!("{a:#?}");
    assert!(a.lattice, "{a:?}");
    // h / c of the 48-gon tube.
    let m = 3.0 / (2.0 * 48.0 * (std::f64::consts::PI / 48.0).sin());
    assert!((a.modulus_phi / m - 1.0).abs() < 1e-3, "{a:?}");
    assert!(a.isotropic_mismatch.abs() > 0.02, "{a:?}");
    assert!(a.lattice_mismatch.abs() < 0.002, "{a:?}");
    // The report's numbers are the mesh's: segments × rings faces, and the connectivity
    // modulus the CP solver's report will measure on it.
    let topo = Topology::new(out.mesh.positions.len(), &out.mesh.triangles).unwrap();
    assert_eq!(out.mesh.triangles.len(), 2 * a.segments * a.rings);
    let conn = annulus_modulus(None, &topo).unwrap();
    assert!((conn / lattice_modulus(a.segments, a.rings) - 1.0).abs() < 1e-9);
    let seen = annulus_modulus(Some(&out.mesh.positions), &topo).unwrap();
    assert!((seen - a.modulus_phi_on_lattice).abs() < 1e-12);
    // Within 15 % of the isotropic remesh's face count (FACE_COUNT_LATITUDE).
    let f = out.mesh.triangles.len() as f64;
    assert!((f / 2688.0 - 1.0).abs() < 0.2, "{f}");
    on_phi_with_both_loops_on_its_boundary(&out.mesh, &phi);
    let q = &out.report.quality;
    assert!(q.min_angle_deg > 50.0 && q.faces_below_15 == 0, "{q:?}");
}

/// Every vertex on Φ, every boundary vertex on ∂Φ (to rounding: the lattice's points are
/// projections), and Φ covered to the lattice's chords.
fn on_phi_with_both_loops_on_its_boundary(out: &TriMesh, phi: &TriMesh) {
    let d = distances(out, phi).unwrap();
    assert!(d.mesh_to_phi < 1e-12, "{d:?}");
    assert!(d.boundary_drift < 1e-12, "{d:?}");
    // A chord of the lattice's ring across the tube's facets: about an edge's sagitta.
    assert!(d.phi_to_mesh < 2e-3, "{d:?}");
    let topo = Topology::new(out.positions.len(), &out.triangles).unwrap();
    assert_eq!(topo.boundary_loops().len(), 2);
}

/// A CFD-like tube, radius 0.1 and height 0.2, fine (28 800 faces) and stretched (120
/// rings of 120 segments: faces three times as wide as high). Measured: the isotropic
/// remesh −9.0 %, the lattice of 185 × 68 within 0.02 %.
#[test]
fn a_fine_cfd_tube_gets_a_lattice_that_fits_its_modulus() {
    let phi = mesh(open_tube(0.1, 0.2, 120, 120));
    let out = remesh(&phi, &RemeshOptions::default()).unwrap();
    let a = out.report.annulus.as_ref().unwrap();
    eprintln!("{a:#?}");
    assert!(a.lattice, "{a:?}");
    assert!(a.isotropic_mismatch.abs() > 0.02, "{a:?}");
    // Many segment counts in reach at this size: far closer than on the coarse tube.
    assert!(a.lattice_mismatch.abs() < 5e-4, "{a:?}");
    assert!(a.edge_spread < 1.05, "{a:?}");
    on_phi_with_both_loops_on_its_boundary(&out.mesh, &phi);
}

/// `isotropic` keeps the isotropic remesh and still says what its mismatch is; a graded
/// target does the same under `auto`; `annulus` refuses it, and refuses a disk.
#[test]
fn other_strategies_and_targets_keep_the_isotropic_remesh_or_refuse() {
    let phi = mesh(open_tube(1.0, 3.0, 48, 28));
    let isotropic = RemeshOptions {
        strategy: Strategy::Isotropic,
        ..RemeshOptions::default()
    };
    let out = remesh(&phi, &isotropic).unwrap();
    let a = out.report.annulus.as_ref().unwrap();
    assert!(!a.lattice && a.reason.as_deref().unwrap().contains("isotropic"));
    assert!(a.isotropic_mismatch > 0.02, "{a:?}");
    let graded = Target::Graded {
        min: 0.08,
        max: 0.16,
        by: cpmesh_remesh::Grading::BoundaryDistance { rate: 0.25 },
    };
    let out = remesh(
        &phi,
        &RemeshOptions {
            target: graded.clone(),
            ..RemeshOptions::default()
        },
    )
    .unwrap();
    assert!(!out.report.annulus.unwrap().lattice);
    let forced = RemeshOptions {
        target: graded,
        strategy: Strategy::Annulus,
        ..RemeshOptions::default()
    };
    let err = remesh(&phi, &forced).unwrap_err().to_string();
    assert!(err.contains("graded"), "{err}");
    let disk = mesh(hypar_roof(10.0, 6.0, 2.0, 20, 12));
    assert!(
        remesh(&disk, &RemeshOptions::default())
            .unwrap()
            .report
            .annulus
            .is_none()
    );
    let forced = RemeshOptions {
        strategy: Strategy::Annulus,
        ..RemeshOptions::default()
    };
    let err = remesh(&disk, &forced).unwrap_err().to_string();
    assert!(err.contains("two boundary loops"), "{err}");
}

/// An annulus that is no tube: a flat ring of radii 1 and 4 (modulus ln 4 / 2π ≈ 0.22).
/// Its conformal factor grows with the radius, so a lattice of one size in the chart has
/// edges four times as long outside as inside: `auto` keeps the isotropic remesh and
/// names the grading, `annulus` makes the lattice anyway.
#[test]
fn a_wide_flat_ring_keeps_the_isotropic_remesh() {
    // The tube's connectivity mapped onto the ring: ring k at radius 4^(k/rings).
    let (p, t) = open_tube(1.0, 1.0, 64, 16);
    let p = p
        .iter()
        .map(|q| {
            let r = 4f64.powf(q.z);
            glam::DVec3::new(r * q.x, r * q.y, 0.0)
        })
        .collect();
    let phi = mesh((p, t));
    let out = remesh(&phi, &RemeshOptions::default()).unwrap();
    let a = out.report.annulus.as_ref().unwrap();
    eprintln!("{a:#?}");
    let m = 4f64.ln() / std::f64::consts::TAU;
    assert!((a.modulus_phi / m - 1.0).abs() < 0.02, "{a:?}");
    assert!(!a.lattice, "{a:?}");
    assert!(a.edge_spread > 2.0, "{a:?}");
    assert!(a.reason.as_deref().unwrap().contains("grades"), "{a:?}");
    let forced = RemeshOptions {
        strategy: Strategy::Annulus,
        ..RemeshOptions::default()
    };
    let out = remesh(&phi, &forced).unwrap();
    assert!(out.report.annulus.unwrap().lattice);
}
