//! Convergence of the CP solver on perturbed disks approximating a smooth surface
//! (bounding-box diameter ≈ 70, as in the paper's Fig. 7).

use cpmesh_cp::{CpOptions, CpResult, Energy, optimize};
use cpmesh_mesh::Topology;
use cpmesh_surface::demo::{Connectivity, demo_surface, disk_patch};
use glam::DVec3;
use std::sync::Arc;

fn solve(energy: Energy, connectivity: Connectivity, rings: usize, perturbation: f64) -> CpResult {
    solve_with(energy, connectivity, rings, perturbation, true)
}

fn solve_with(
    energy: Energy,
    connectivity: Connectivity,
    rings: usize,
    perturbation: f64,
    on_surface: bool,
) -> CpResult {
    let surface = demo_surface();
    let (positions, triangles) = disk_patch(&surface, rings, connectivity, perturbation, 3);
    let options = CpOptions {
        energy,
        on_surface,
        ..CpOptions::default()
    };
    optimize(&positions, &triangles, Arc::new(surface), &options, None).expect("valid input")
}

/// The bar: δ_bp ≤ 1e-12 and δ_prox ≤ 1e-10 within 10 Gauss-Newton iterations,
/// for both functionals and both connectivities.
#[test]
fn perturbed_disks_converge_fast() {
    // Both on Φ (the default: tangent-plane steps projected back, δ_prox = 0 by
    // construction) and in full coordinates with the proximity terms (the paper's
    // formulation, where δ_prox is earned).
    for (energy, on_surface) in [
        (Energy::Bp, true),
        (Energy::Cp, true),
        (Energy::Bp, false),
        (Energy::Cp, false),
    ] {
        for connectivity in [Connectivity::Regular, Connectivity::Irregular] {
            let r = solve_with(energy, connectivity, 12, 0.05, on_surface);
            let s = &r.summary;
            eprintln!(
                "{energy:?} on_surface={on_surface} {connectivity:?}: n={} iter={} δ_bp={:.2e} δ_prox={:.2e} δ_prox∂={:.2e} start δ_bp={:.2e} rounds={:?}",
                s.n_variables,
                s.iterations,
                s.quality.delta_bp,
                s.quality.delta_prox,
                s.quality.delta_prox_boundary,
                s.initial_delta_bp,
                s.rounds
                    .iter()
                    .map(|r| (r.label.clone(), r.iterations, r.delta_bp))
                    .collect::<Vec<_>>()
            );
            assert!(
                s.initial_delta_bp > 1e-3,
                "the start must not already be CP"
            );
            assert!(s.converged, "{:?}", s.notes);
            assert!(s.quality.delta_bp <= 1e-12, "δ_bp {}", s.quality.delta_bp);
            assert!(
                s.quality.delta_prox <= 1e-10,
                "δ_prox {}",
                s.quality.delta_prox
            );
            assert!(
                s.quality.delta_prox_boundary <= 1e-10,
                "δ_prox∂ {}",
                s.quality.delta_prox_boundary
            );
            assert!(s.iterations <= 10, "{} iterations", s.iterations);
        }
    }
}

/// Incircles of a converged mesh touch at one point (contact points of the two faces of
/// an edge agree to 1e-12 relative), and every sphere is orthogonal to the incircles of
/// its faces.
#[test]
fn converged_incircles_touch_and_spheres_are_orthogonal() {
    let r = solve(Energy::Bp, Connectivity::Irregular, 10, 0.05);
    let q = &r.summary.quality;
    assert!(
        q.contact_mismatch <= 1e-12,
        "contact mismatch {}",
        q.contact_mismatch
    );
    assert!(
        q.sphere_orthogonality <= 1e-12,
        "orthogonality {}",
        q.sphere_orthogonality
    );
    // bp radius unknowns agree with the geometric tangent lengths.
    let max_diff = r
        .radii
        .iter()
        .zip(&r.geometry.vertex_radii)
        .map(|(a, b)| (a - b).abs() / b)
        .fold(0.0, f64::max);
    assert!(
        max_diff <= 1e-11,
        "radius unknowns vs tangent lengths {max_diff}"
    );
}

fn delta_bp(positions: &[DVec3], triangles: &[[u32; 3]]) -> f64 {
    let topo = Topology::new(positions.len(), triangles).unwrap();
    let g = cpmesh_cp::CpGeometry::new(positions, triangles);
    topo.edges()
        .iter()
        .map(|e| {
            let [i, j] = e.v.map(|v| v as usize);
            (1.0 - (g.vertex_radii[i] + g.vertex_radii[j]) / (positions[i] - positions[j]).length())
                .abs()
        })
        .fold(0.0, f64::max)
}

/// A Möbius transformation maps CP meshes to CP meshes (paper §2), acting on the
/// circle-sphere collection: the inversion in a sphere that does not meet the mesh maps
/// each sphere S_i (centre v_i, radius r_i) to a sphere whose centre is the new vertex.
/// The new mesh must again be CP to about the same δ_bp; the inversion amplifies rounding
/// by the ratio of scales (here ≲ 10), so we allow 1e-11 against the solver's 1e-12.
#[test]
fn mobius_inversion_keeps_the_packing() {
    let r = solve(Energy::Cp, Connectivity::Irregular, 10, 0.05);
    let triangles = disk_patch(&demo_surface(), 10, Connectivity::Irregular, 0.05, 3).1;
    let before = delta_bp(&r.positions, &triangles);
    assert!(before <= 1e-12);
    let (c, big_r) = (DVec3::new(5.0, -3.0, 60.0), 40.0);
    let mut images = Vec::new();
    for (p, &rho) in r.positions.iter().zip(&r.radii) {
        let d2 = (*p - c).length_squared();
        assert!(
            d2.sqrt() > big_r + rho,
            "the inversion sphere must not meet the spheres"
        );
        // Image of the sphere (centre p, radius ρ) under x ↦ c + R²(x − c)/|x − c|².
        let k = big_r * big_r / (d2 - rho * rho);
        images.push((c + (*p - c) * k, rho * k));
    }
    let inverted: Vec<DVec3> = images.iter().map(|s| s.0).collect();
    let after = delta_bp(&inverted, &triangles);
    eprintln!("δ_bp before {before:.2e}, after inversion {after:.2e}");
    assert!(after <= 1e-11, "δ_bp after inversion {after}");
    // The image radii are the new mesh's sphere radii (tangent lengths).
    let g = cpmesh_cp::CpGeometry::new(&inverted, &triangles);
    let worst = images
        .iter()
        .zip(&g.vertex_radii)
        .map(|(s, r)| (s.1 - r).abs() / r)
        .fold(0.0, f64::max);
    assert!(worst <= 1e-10, "image radii vs tangent lengths {worst}");
    // And it is not trivially so: mapping only the vertices (not the spheres) breaks it.
    let naive: Vec<DVec3> = r
        .positions
        .iter()
        .map(|&p| c + (p - c) * (big_r * big_r / (p - c).length_squared()))
        .collect();
    assert!(delta_bp(&naive, &triangles) > 1e-6);
}

/// A CP mesh of a disk with its boundary on ∂Φ comes in a 3-parameter family (the
/// Möbius automorphisms of the disk), so prescribing one radius and fixing one vertex
/// (two tangential degrees of freedom) still leaves an exact solution.
#[test]
fn prescribed_radii_and_fixed_vertices_are_honoured() {
    let surface = demo_surface();
    let (positions, triangles) = disk_patch(&surface, 8, Connectivity::Regular, 0.02, 5);
    let free = optimize(
        &positions,
        &triangles,
        Arc::new(surface.clone()),
        &CpOptions::default(),
        None,
    )
    .unwrap();
    assert!(free.summary.converged);
    let (centre, fixed) = (0u32, 40u32);
    let target = 0.97 * free.radii[centre as usize];
    let mut start = positions.clone();
    start[fixed as usize] = free.positions[fixed as usize];
    let options = CpOptions {
        prescribed_radii: vec![(centre, target)],
        fixed_vertices: vec![fixed],
        ..CpOptions::default()
    };
    let r = optimize(&start, &triangles, Arc::new(surface), &options, None).unwrap();
    assert_eq!(r.radii[centre as usize], target);
    assert_eq!(r.positions[fixed as usize], free.positions[fixed as usize]);
    let s = &r.summary;
    assert!(
        s.quality.delta_bp <= 1e-12,
        "δ_bp {:.2e} {:?} {:?}",
        s.quality.delta_bp,
        s.rounds,
        s.notes
    );
    assert!(
        s.quality.delta_prox <= 1e-10,
        "δ_prox {:.2e}",
        s.quality.delta_prox
    );
    // The prescription changed the solution: it is a different member of the family.
    assert!(
        (r.geometry.vertex_radii[centre as usize] - free.geometry.vertex_radii[centre as usize])
            .abs()
            > 1e-3 * target
    );
}

/// The round-off floor of δ_bp (`delta_bp_roundoff`) bounds what rounding alone does:
/// translating a converged mesh far from the origin only rounds its coordinates, yet
/// δ_bp grows with the coordinate size; it must stay below the floor the quality report
/// computes for the translated mesh, and the floor must not be so loose it says nothing
/// (within 1000× of the δ_bp rounding produced).
#[test]
fn delta_bp_floor_bounds_coordinate_rounding() {
    let r = solve(Energy::Cp, Connectivity::Regular, 10, 0.05);
    let triangles = disk_patch(&demo_surface(), 10, Connectivity::Regular, 0.05, 3).1;
    let topo = Topology::new(r.positions.len(), &triangles).unwrap();
    for offset in [1e3, 1e4, 1e5] {
        let moved: Vec<DVec3> = r
            .positions
            .iter()
            .map(|&p| p + DVec3::new(offset, -0.7 * offset, 0.3 * offset))
            .collect();
        let after = delta_bp(&moved, &triangles);
        let mut floor: f64 = 0.0;
        for e in topo.edges() {
            let [i, j] = e.v.map(|v| v as usize);
            let l = (moved[i] - moved[j]).length();
            floor = floor.max(cpmesh_cp::delta_bp_roundoff(moved[i], moved[j], l));
        }
        eprintln!("offset {offset:e}: δ_bp {after:.2e}, floor {floor:.2e}");
        assert!(after > r.summary.quality.delta_bp, "rounding must show");
        assert!(after <= floor, "δ_bp {after} above the floor {floor}");
        assert!(floor <= 1000.0 * after, "floor {floor} vs δ_bp {after}");
    }
}
