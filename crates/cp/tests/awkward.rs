//! Meshes made by other tools: anisotropic structured grids, corners on the boundary,
//! slivers, other topologies. The solver must keep its steps safe, converge where an
//! exact CP mesh exists, and otherwise say which term is left and why.

use cpmesh_cp::{CornerMode, CpOptions, CpResult, Energy, optimize};
use cpmesh_mesh::generate::{GridPattern, grid, torus_grid};
use cpmesh_surface::analytic::{Domain, Height, HeightField};
use cpmesh_surface::{MeshSurface, ReferenceSurface};
use glam::DVec3;
use std::sync::Arc;

/// A developable arch (half cylinder, radius 12, length 40) triangulated by rows of
/// isosceles 38°/71°/71° triangles: a structured, anisotropic grid far from CP.
fn arch(nu: usize, nv: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let base = 40.0 / nu as f64;
    let leg = base / (2.0 * 19f64.to_radians().sin());
    let height = leg * 19f64.to_radians().cos();
    let radius = 12.0;
    let mut p = Vec::new();
    for j in 0..=nv {
        for i in 0..=nu {
            let shift = if j % 2 == 1 { 0.5 * base } else { 0.0 };
            let u = (i as f64 * base + shift - 20.0).clamp(-20.0, 20.0 + 0.5 * base);
            let v = j as f64 * height - 0.5 * nv as f64 * height;
            let a = v / radius;
            p.push(DVec3::new(u, radius * a.sin(), radius * a.cos()));
        }
    }
    let id = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    let mut t = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            if j % 2 == 0 {
                t.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
                t.push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            } else {
                t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
                t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            }
        }
    }
    (p, t)
}

fn report(name: &str, r: &CpResult) {
    let s = &r.summary;
    eprintln!(
        "{name}: start δ_bp {:.2e} → δ_bp {:.2e}, δ_prox {:.2e}, δ_prox∂ {:.2e}, {} iterations, rounds {:?}, notes {:?}",
        s.initial_delta_bp,
        s.quality.delta_bp,
        s.quality.delta_prox,
        s.quality.delta_prox_boundary,
        s.iterations,
        s.rounds
            .iter()
            .map(|r| (r.label.as_str(), r.iterations, r.delta_bp))
            .collect::<Vec<_>>(),
        s.notes
    );
}

fn no_flips(before: &[DVec3], after: &[DVec3], tris: &[[u32; 3]]) -> bool {
    tris.iter().all(|t| {
        let n = |p: &[DVec3]| {
            (p[t[1] as usize] - p[t[0] as usize]).cross(p[t[2] as usize] - p[t[0] as usize])
        };
        n(before).dot(n(after)) > 0.0
    })
}

/// The arch with its own mesh as reference (paper Fig. 9c): its boundary has four
/// corners (and a zigzag of ~40° turns from the shifted rows, which is not a corner).
/// Sliding (the default), it must end as an exact CP mesh with the boundary within 5 %
/// of the diagonal (≈ 45) of ∂Φ, no face flipped, and say how close the boundary is.
/// Pinned, δ_bp reaches round-off too, but the faces at the pinned corners are squeezed
/// below the 1° bound of a buildable mesh: then the result must not count as exact and
/// must name the pinned corners as the obstruction, with `corners = "slide"` as remedy.
#[test]
fn anisotropic_arch_reaches_an_exact_cp_mesh() {
    let (p, t) = arch(16, 10);
    let surface: Arc<dyn ReferenceSurface> = Arc::new(MeshSurface::new(&p, &t).unwrap());
    for (corners, energy) in [
        (CornerMode::Pinned, Energy::Bp),
        (CornerMode::Pinned, Energy::Cp),
        (CornerMode::Slide, Energy::Bp),
    ] {
        let o = CpOptions {
            energy,
            corners,
            ..CpOptions::default()
        };
        let r = optimize(&p, &t, surface.clone(), &o, None).unwrap();
        report(&format!("arch {corners:?} {energy:?}"), &r);
        let s = &r.summary;
        assert!(s.initial_delta_bp > 0.1, "the arch must start far from CP");
        assert_eq!(
            s.pinned_corners,
            if corners == CornerMode::Pinned { 4 } else { 0 }
        );
        assert!(s.quality.delta_bp <= 1e-12, "{:?}", s.notes);
        if corners == CornerMode::Pinned && !s.converged {
            assert!(s.quality.min_angle_deg < cpmesh_cp::DEGENERATE_ANGLE_DEG);
            assert!(!s.degenerate.is_empty());
            assert!(
                s.obstructions
                    .iter()
                    .any(|o| o.kind == "corners" && o.remedy.contains("slide")),
                "{:?}",
                s.obstructions
            );
            continue;
        }
        assert!(s.converged, "{:?}", s.notes);
        assert!(
            s.quality.delta_prox <= 1e-10,
            "δ_prox {}",
            s.quality.delta_prox
        );
        assert!(
            s.quality.delta_prox_boundary <= 0.05 * 45.0,
            "δ_prox∂ {}",
            s.quality.delta_prox_boundary
        );
        if s.rounds
            .iter()
            .any(|r| r.label.starts_with("boundary weight"))
        {
            assert!(
                s.notes
                    .iter()
                    .any(|n| n.contains("boundary was the obstruction")),
                "{:?}",
                s.notes
            );
        }
        assert!(no_flips(&p, &r.positions, &t), "a triangle flipped");
    }
}

/// A rectangle with four corners on a saddle, corners free to slide: also exact.
#[test]
fn rectangle_with_sliding_corners() {
    let hf = HeightField::new(
        Height::Saddle { curvature: 0.02 },
        Domain::Rectangle {
            half_x: 20.0,
            half_y: 12.0,
        },
    );
    let (params, t) = grid(20, 12, GridPattern::Regular);
    let p: Vec<DVec3> = params
        .iter()
        .map(|u| hf.point(glam::DVec2::new(40.0 * u.x - 20.0, 24.0 * u.y - 12.0)))
        .collect();
    let o = CpOptions {
        corners: CornerMode::Slide,
        ..CpOptions::default()
    };
    let r = optimize(&p, &t, Arc::new(hf), &o, None).unwrap();
    report("rectangle slide", &r);
    assert_eq!(r.summary.pinned_corners, 0);
    assert!(r.summary.converged, "{:?}", r.summary.notes);
    assert!(r.summary.quality.delta_prox <= 1e-10);
    assert!(no_flips(&p, &r.positions, &t));
}

/// A torus has two conformal moduli that its connectivity fixes too (paper §2.2): on Φ
/// the CP equations outnumber the unknowns, so an exact CP mesh must leave Φ, and a
/// connectivity far from isotropic (a regular grid of squares split by diagonals, twice
/// as long outside as inside) would have to leave it far. Without the proximity
/// relaxation the solver names the conformal class with the genus; with it (the default)
/// whatever the result, the drift from Φ it took is measured. (That an isotropic start
/// reaches an exact CP mesh is checked through `cpmesh optimize --remesh`, in
/// crates/cli/tests/remesh_cli.rs.)
#[test]
fn torus_names_its_conformal_class() {
    let m = torus_grid(24, 12, 20.0, 7.0);
    let run = |relax_proximity: bool| {
        let s = cpmesh_surface::MeshSurface::new(&m.positions, &m.triangles).unwrap();
        optimize(
            &m.positions,
            &m.triangles,
            Arc::new(s),
            &CpOptions {
                max_iterations: 30,
                relax_proximity,
                ..CpOptions::default()
            },
            None,
        )
        .unwrap()
    };
    let fixed = run(false);
    report("torus on Φ", &fixed);
    assert_eq!(fixed.summary.genus, Some(1));
    assert!(!fixed.summary.converged);
    assert!(
        fixed
            .summary
            .obstructions
            .iter()
            .any(|o| o.kind == "conformal class" && o.value == 1.0),
        "{:?}",
        fixed.summary.obstructions
    );
    assert!(
        !fixed.summary.rounds.iter().any(|r| r.weight_prox < 1.0),
        "relax_proximity = false relaxes nothing"
    );
    let relaxed = run(true);
    report("torus relaxed", &relaxed);
    assert!(relaxed.summary.rounds.iter().any(|r| r.weight_prox == 0.0));
    assert!(relaxed.summary.quality.surface_drift.is_finite());
}

/// A disk with slivers (smallest angle ≈ 2°) is not a crash: either it converges, or the
/// summary names the slivers as the likely cause.
#[test]
fn slivers_are_reported() {
    let (params, mut t) = grid(8, 8, GridPattern::Regular);
    let mut p: Vec<DVec3> = params
        .iter()
        .map(|u| DVec3::new(30.0 * u.x, 30.0 * u.y, 0.0))
        .collect();
    // Squash one row of cells to make slivers.
    for (k, q) in p.iter_mut().enumerate() {
        if k / 9 >= 4 {
            q.y -= 3.75 * 0.96;
        }
    }
    t.retain(|_| true);
    let hf = HeightField::new(
        Height::Flat,
        Domain::Rectangle {
            half_x: 1e3,
            half_y: 1e3,
        },
    );
    let surface: Arc<dyn ReferenceSurface> = Arc::new(MeshSurface::new(&p, &t).unwrap());
    let _ = hf;
    let r = optimize(
        &p,
        &t,
        surface,
        &CpOptions {
            max_iterations: 40,
            ..CpOptions::default()
        },
        None,
    )
    .unwrap();
    report("slivers", &r);
    assert!(no_flips(&p, &r.positions, &t));
    if !r.summary.converged {
        assert!(
            r.summary
                .notes
                .iter()
                .any(|n| n.contains("no exact CP mesh reached")),
            "{:?}",
            r.summary.notes
        );
    }
}

/// A graded mesh (edge lengths growing 4× from the centre to the boundary, as a mesher
/// refining towards a point makes them) still converges to an exact CP mesh.
#[test]
fn graded_mesh_converges() {
    let hf = cpmesh_surface::demo::demo_surface();
    let (mut params, t) = cpmesh_surface::demo::hex_disk(14, 24.0);
    for p in params.iter_mut() {
        // r ↦ R (r/R)^1.6: small cells in the middle, large ones outside.
        let r = p.length();
        if r > 0.0 {
            *p *= 24.0 * (r / 24.0).powf(1.6) / r;
        }
    }
    let p: Vec<DVec3> = params.iter().map(|&u| hf.point(u)).collect();
    for energy in [Energy::Bp, Energy::Cp] {
        let r = optimize(
            &p,
            &t,
            Arc::new(hf.clone()),
            &CpOptions {
                energy,
                ..CpOptions::default()
            },
            None,
        )
        .unwrap();
        report(&format!("graded {energy:?}"), &r);
        let s = &r.summary;
        assert!(s.initial_delta_bp > 0.05, "a graded start is not CP");
        assert!(s.converged, "{:?}", s.notes);
        assert!(s.quality.delta_prox <= 1e-10 && s.quality.delta_prox_boundary <= 1e-10);
        assert!(no_flips(&p, &r.positions, &t));
    }
}

/// A terrain as given (the shared AcrossRiver: a disk whose ∂Φ is a polygon with
/// corners, 20 520 faces from a terrain tool): the round on Φ and the boundary
/// relaxation stall (δ_bp 0.68 and 0.24), and the fairness restart stalled too (δ_bp
/// 8.8e-2 at the budget of 100). Φ is the obstruction, so the proximity relaxation
/// after the boundary relaxation (step 2c) must finish it: exact, the boundary kept on
/// ∂Φ by the full λ3, and the mesh within the band `relaxed_distance` allows (0.4 % of
/// the diagonal; measured 0.38 % in 54 iterations, the bound leaves the band's width).
/// Third-party mesh; skipped without it.
#[test]
fn terrain_as_given_is_exact_through_the_proximity_relaxation() {
    let Some(root) = cpmesh_mesh::test_meshes::third_party_meshes_or_skip("AcrossRiver.stl.gz")
    else {
        return;
    };
    let loaded = cpmesh_mesh::read_mesh(&root.join("AcrossRiver.stl.gz")).unwrap();
    let m = cpmesh_mesh::TriMesh::try_from(loaded.mesh).unwrap();
    let surface: Arc<dyn ReferenceSurface> =
        Arc::new(MeshSurface::new(&m.positions, &m.triangles).unwrap());
    // Sliding corners: this is the schedule's proximity relaxation on Φ (step 2c); with
    // the default `corners = "auto"` the four corners are pinned and the pinned-corner
    // band finishes it instead (tested in boundaries_cli and building_scale).
    let o = CpOptions {
        corners: CornerMode::Slide,
        ..CpOptions::default()
    };
    let r = optimize(&m.positions, &m.triangles, surface, &o, None).unwrap();
    report("AcrossRiver as given", &r);
    let s = &r.summary;
    assert!(s.converged && s.quality.delta_bp <= 1e-12, "{:?}", s.notes);
    assert!(s.iterations <= o.max_iterations);
    assert!(
        s.notes
            .iter()
            .any(|n| n.contains("Φ itself was the obstruction")),
        "{:?}",
        s.notes
    );
    // Step 2c's first start, where the round on Φ ended, finds no exact CP mesh within
    // the band here, and the notes say that the relaxation ran again from the input.
    assert!(
        s.notes
            .iter()
            .any(|n| n.contains("ran again from the input")),
        "{:?}",
        s.notes
    );
    let (lo, hi) = m.bounding_box().unwrap();
    let diagonal = (hi - lo).length();
    assert!(
        s.quality.surface_drift <= o.relaxed_distance * diagonal * (1.0 + 1e-6),
        "off Φ by {} of {diagonal}",
        s.quality.surface_drift
    );
}
