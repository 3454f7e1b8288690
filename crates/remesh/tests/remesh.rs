//! The remesher's promises: quality bounds the CP solver needs, topology kept, boundary
//! on ∂Φ, sizes as asked, bad input refused, deterministic output.

use cpmesh_mesh::{PolyMesh, TriMesh, generate};
use cpmesh_remesh::{Grading, RemeshError, RemeshOptions, Target, distances, remesh, triangles_of};
use glam::DVec3;

/// The solver's quality bar (issue: smallest angle ≥ 30° on ≥ 99 % of faces, none below
/// 15°, valence 6 dominant).
fn assert_quality(name: &str, r: &cpmesh_remesh::RemeshReport) {
    let q = &r.quality;
    assert!(q.min_angle_deg >= 15.0, "{name}: smallest angle {q:?}");
    assert!(q.share_min_angle_30 >= 0.99, "{name}: {q:?}");
    assert!(q.share_valence_6 >= 0.5, "{name}: {q:?}");
    // A valence-3 vertex is fixed by its three neighbours up to a move along the
    // normal, and a solve that may leave Φ shoots it off (a scanned bust: 1.2 % of the
    // diagonal, its edges grown six-fold).
    assert!(q.valence_range[0] >= 4, "{name}: interior valence 3 {q:?}");
    // A face folded over its neighbours stops the CP solver's round on Φ before it
    // starts, whatever its angles.
    assert_eq!(q.folded_faces, 0, "{name}: {q:?}");
    assert_eq!(
        r.input.euler_characteristic, r.output.euler_characteristic,
        "{name}"
    );
    assert_eq!(r.input.boundary_loops, r.output.boundary_loops, "{name}");
}

/// A sphere with a bad start: icosphere vertices pushed around on the sphere, so the
/// input has slivers (39 of its 1 280 faces below 15°, the smallest 2.1°) and uneven
/// sizes; 2 faces turn over. Pushed by no more than this: at 0.08 instead of 0.05, 95
/// faces (7 %) turn over, and so folded a Φ is another input (its remesh at 4 190
/// faces followed one of the folds with a face of its own).
fn lumpy_sphere() -> TriMesh {
    let mut m = generate::icosphere(3);
    for (i, p) in m.positions.iter_mut().enumerate() {
        let t = i as f64 * 0.7;
        *p = (*p + 0.05 * DVec3::new(t.sin(), (1.3 * t).cos(), (0.7 * t).sin())).normalize();
    }
    m
}

/// A 2 × 1 rectangle with graded, stretched triangles (cells 10× longer than wide at one
/// end): four corners, one boundary loop.
fn stretched_rectangle() -> TriMesh {
    let (uv, tri) = generate::grid(30, 6, generate::GridPattern::Regular);
    let positions = uv
        .iter()
        .map(|p| DVec3::new(2.0 * p.x * p.x, p.y, 0.1 * (3.0 * p.x).sin()))
        .collect();
    TriMesh::new(positions, tri)
}

#[test]
fn sphere_meets_the_quality_bar_and_face_count() {
    let m = lumpy_sphere();
    let out = remesh(&m, &RemeshOptions::default()).unwrap();
    assert_quality("sphere", &out.report);
    assert_eq!(out.report.output.euler_characteristic, 2);
    // Default target: about the input's face count, here refined because the closed
    // sphere is coarse (see the next test); the length is rescaled twice, the passes
    // then land within a few percent.
    let asked = out.report.faces_for_coarse.unwrap_or(m.triangles.len());
    let ratio = out.report.output.faces as f64 / asked as f64;
    assert!((0.9..1.1).contains(&ratio), "faces {ratio}");
    // On the sphere (Φ is its inscribed mesh) every output vertex is on Φ.
    let d = distances(&out.mesh, &m).unwrap();
    assert!(d.mesh_to_phi < 1e-9, "{d:?}");
    assert!(d.phi_to_mesh < 0.03, "{d:?}");
}

#[test]
fn rectangle_keeps_its_boundary_and_corners() {
    let m = stretched_rectangle();
    let out = remesh(&m, &RemeshOptions::default()).unwrap();
    assert_quality("rectangle", &out.report);
    assert_eq!(out.report.corners, 4);
    let d = distances(&out.mesh, &m).unwrap();
    // Boundary vertices are projections onto ∂Φ: drift is round-off.
    assert!(d.boundary_drift < 1e-12, "{d:?}");
    for c in [
        m.positions[0],
        m.positions[30],
        m.positions[6 * 31],
        m.positions[7 * 31 - 1],
    ] {
        assert!(
            out.mesh.positions.iter().any(|p| (*p - c).length() < 1e-12),
            "corner {c} kept"
        );
    }
}

/// The default target on a coarse patch whose ∂Φ has corners: edges of at most
/// `CORNER_EDGE_FRACTION` of the diagonal (the CP solve slides boundary vertices past the
/// corners and a boundary edge cuts each by about 0.6 of an edge), and the report says
/// how many faces it asked for instead of the input's. A face count asked for is kept.
#[test]
fn coarse_patch_with_corners_is_refined_by_default() {
    let m = stretched_rectangle(); // 360 faces on a 2 × 1 rectangle, diagonal ≈ 2.24
    let out = remesh(&m, &RemeshOptions::default()).unwrap();
    assert_quality("rectangle", &out.report);
    let asked = out
        .report
        .faces_for_corners
        .expect("refined for the corners");
    // The cap is 2.5 % of the diagonal, ≈ 0.056: some 1300 equilateral faces of that edge
    // on the rectangle's area ≈ 2.0.
    let (lo, hi) = m.bounding_box().unwrap();
    let cap = cpmesh_remesh::CORNER_EDGE_FRACTION * (hi - lo).length();
    // The length is rescaled to meet the face count, so the mean edge is checked
    // (within the 4/5 … 4/3 band the passes keep edges in).
    let mean = out.report.quality.edge_length[1];
    assert!(mean <= 1.1 * cap, "mean edge {mean} vs {cap}");
    let ratio = out.report.output.faces as f64 / asked as f64;
    assert!(
        asked > m.triangles.len() && (0.9..1.1).contains(&ratio),
        "{asked} asked, {ratio}"
    );
    let kept = remesh(
        &m,
        &RemeshOptions {
            target: Target::Faces(360),
            ..RemeshOptions::default()
        },
    )
    .unwrap();
    assert_eq!(kept.report.faces_for_corners, None);
    assert!((kept.report.output.faces as f64 / 360.0 - 1.0).abs() < 0.1);
}

/// The default target on a coarse closed Φ: edges of at most
/// `COARSE_CLOSED_EDGE_FRACTION` of the diagonal, but at most `COARSE_CLOSED_MAX_FACTOR`
/// times the input's faces; the report says how many it asked for. Neither bound is met
/// by accident: the 80-face icosphere's edges are 30 % of its diagonal (the factor
/// binds), those of a 1 280-face one stretched 4× along z 3.2 % (the cap binds, some
/// 2 100 faces). A face count asked for, and a mesh with a boundary, keep the input's
/// count.
#[test]
fn coarse_closed_surface_is_refined_by_default() {
    let factor = cpmesh_remesh::COARSE_CLOSED_MAX_FACTOR as f64;
    let coarse = generate::icosphere(1);
    let out = remesh(&coarse, &RemeshOptions::default()).unwrap();
    let asked = out
        .report
        .faces_for_coarse
        .expect("refined, coarse and closed") as f64;
    assert!(
        (0.95 * factor * 80.0..=1.05 * factor * 80.0).contains(&asked),
        "{asked}"
    );
    let ratio = out.report.output.faces as f64 / asked;
    assert!((0.9..1.1).contains(&ratio), "{ratio}");

    let mut finer = generate::icosphere(3);
    for p in &mut finer.positions {
        p.z *= 4.0;
    }
    let out = remesh(&finer, &RemeshOptions::default()).unwrap();
    assert_quality("spheroid", &out.report);
    let asked = out.report.faces_for_coarse.expect("refined") as f64;
    assert!(asked > 1280.0 && asked < 0.95 * factor * 1280.0, "{asked}");
    let (lo, hi) = finer.bounding_box().unwrap();
    let cap = cpmesh_remesh::COARSE_CLOSED_EDGE_FRACTION * (hi - lo).length();
    let mean = out.report.quality.edge_length[1];
    assert!(mean <= 1.1 * cap, "mean edge {mean} vs {cap}");

    let kept = remesh(
        &coarse,
        &RemeshOptions {
            target: Target::Faces(80),
            ..RemeshOptions::default()
        },
    )
    .unwrap();
    assert_eq!(kept.report.faces_for_coarse, None);
    let open = remesh(&stretched_rectangle(), &RemeshOptions::default()).unwrap();
    assert_eq!(open.report.faces_for_coarse, None);
}

/// No ears: a face whose three vertices are all on the boundary cannot follow when the
/// CP solver slides boundary vertices past a corner of ∂Φ (it ends with its three
/// vertices on one straight side), so the remesher flips them away.
#[test]
fn no_face_has_three_boundary_vertices() {
    // A flat square grid whose diagonals cut two of its corners into ears, remeshed at
    // its own spacing, and the stretched rectangle at several sizes.
    let (uv, tri) = generate::grid(20, 20, generate::GridPattern::Regular);
    let square = TriMesh::new(uv.iter().map(|p| DVec3::new(p.x, p.y, 0.0)).collect(), tri);
    let cases = [
        (square, Target::EdgeLength(0.05)),
        (stretched_rectangle(), Target::Faces(150)),
        (stretched_rectangle(), Target::Faces(400)),
        (stretched_rectangle(), Target::Faces(1000)),
        (stretched_rectangle(), Target::Faces(2500)),
    ];
    for (m, target) in cases {
        let faces = format!("{target:?}");
        let opt = RemeshOptions {
            target,
            ..RemeshOptions::default()
        };
        let out = remesh(&m, &opt).unwrap();
        let ears = ears(&out.mesh);
        assert_eq!(ears, 0, "{faces} asked: {ears} ears");
    }
    // A terrain whose remesh had ears at 2 of its 4 corners before they were flipped (the
    // synthetic cases above come out without ears either way; this one fails without the
    // flip, with 2 ears).
    if let Some(root) = cpmesh_mesh::test_meshes::third_party_meshes_dir("AcrossRiver.stl.gz") {
        let loaded = cpmesh_mesh::read_mesh(&root.join("AcrossRiver.stl.gz")).unwrap();
        let m = loaded.mesh.triangulate_fan();
        let out = remesh(&m, &RemeshOptions::default()).unwrap();
        assert_eq!(ears(&out.mesh), 0, "AcrossRiver");
    }
}

/// Faces whose three vertices are all on the boundary.
fn ears(mesh: &TriMesh) -> usize {
    let topo = cpmesh_mesh::Topology::new(mesh.positions.len(), &mesh.triangles).unwrap();
    let mut on_boundary = vec![false; mesh.positions.len()];
    for l in topo.boundary_loops() {
        for &v in l {
            on_boundary[v as usize] = true;
        }
    }
    mesh.triangles
        .iter()
        .filter(|t| t.iter().all(|&v| on_boundary[v as usize]))
        .count()
}

#[test]
fn torus_gets_the_lloyd_start_and_keeps_its_genus() {
    let m = generate::torus_grid(36, 9, 3.0, 1.0);
    let out = remesh(&m, &RemeshOptions::default()).unwrap();
    assert_quality("torus", &out.report);
    assert_eq!(out.report.output.genus, Some(1));
    assert_eq!(out.report.lloyd_iterations, 10);
}

#[test]
fn graded_sizes_reach_the_range_asked_for() {
    let m = stretched_rectangle();
    let (lo, hi) = (0.03, 0.09);
    let options = RemeshOptions {
        target: Target::Graded {
            min: cpmesh_remesh::edge_for_diameter(lo),
            max: cpmesh_remesh::edge_for_diameter(hi),
            by: Grading::BoundaryDistance { rate: 0.25 },
        },
        ..RemeshOptions::default()
    };
    let out = remesh(&m, &options).unwrap();
    let r = &out.report;
    assert_quality("graded", r);
    assert!((r.target_circle_diameter[0] - lo).abs() < 1e-12);
    // Split at 4/3 and collapse at 4/5 of the target leave edges within about that
    // band; incircles of near-equilateral triangles are L/√3.
    let d = r.quality.incircle_diameter;
    assert!(d[1] >= 0.6 * lo && d[3] <= 1.4 * hi, "{d:?}");
    assert!(d[3] > 1.5 * d[1], "graded: {d:?}");
}

#[test]
fn same_input_same_bits() {
    let m = lumpy_sphere();
    let a = remesh(&m, &RemeshOptions::default()).unwrap();
    let b = remesh(&m, &RemeshOptions::default()).unwrap();
    assert_eq!(a.mesh, b.mesh);
}

#[test]
fn bad_input_is_refused() {
    let m = lumpy_sphere();
    for (target, what) in [
        (Target::EdgeLength(0.0), "target edge length"),
        (Target::EdgeLength(-1.0), "target edge length"),
        (Target::EdgeLength(f64::NAN), "target edge length"),
    ] {
        let o = RemeshOptions {
            target,
            ..RemeshOptions::default()
        };
        match remesh(&m, &o) {
            Err(RemeshError::BadLength { what: w, .. }) => assert_eq!(w, what),
            other => panic!("expected BadLength, got {other:?}"),
        }
    }
    let o = RemeshOptions {
        target: Target::Faces(0),
        ..RemeshOptions::default()
    };
    assert!(matches!(remesh(&m, &o), Err(RemeshError::ZeroFaces)));
    assert!(matches!(
        remesh(&TriMesh::default(), &RemeshOptions::default()),
        Err(RemeshError::Empty)
    ));
    // Three triangles on one edge.
    let p = vec![
        DVec3::ZERO,
        DVec3::X,
        DVec3::Y,
        DVec3::Z,
        DVec3::new(0.0, -1.0, 0.0),
    ];
    let fin = TriMesh::new(p.clone(), vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]]);
    let e = remesh(&fin, &RemeshOptions::default()).unwrap_err();
    assert!(matches!(e, RemeshError::NonManifold(_)), "{e}");
    let quad = PolyMesh::new(p, vec![vec![0, 1, 2, 3]]);
    let e = triangles_of(&quad).unwrap_err();
    assert!(
        matches!(e, RemeshError::NotTriangles { face: 0, n: 4 }),
        "{e}"
    );
    assert!(e.to_string().contains("triangulate"), "says how: {e}");
}

/// Small third-party meshes (scanned, CAD, a thin torus of slivers). Skipped, with a
/// message, where the shared mesh folder is not next to the repository
/// (`CPMESH_MESHES` overrides its place).
#[test]
fn shared_meshes_meet_the_quality_bar() {
    let Some(root) = cpmesh_mesh::test_meshes::third_party_meshes_or_skip("ellipsoid.off") else {
        return;
    };
    for name in [
        "nefertiti.off",
        "patch-13.off",
        "patch-20.off",
        "ellipsoid.off",
        "sphere966.off",
        "pipe.off",
        "double-torus-example.off",
        "mannequin-devil.off.gz",
    ] {
        let loaded = cpmesh_mesh::read_mesh(&root.join(name)).unwrap();
        let m = loaded.mesh.triangulate_fan();
        let out = remesh(&m, &RemeshOptions::default()).unwrap();
        assert_quality(name, &out.report);
        let d = distances(&out.mesh, &m).unwrap();
        // The measured targets: output within 0.5 %, input within 3 % of the diagonal.
        assert!(
            d.mesh_to_phi <= 0.005 && d.phi_to_mesh <= 0.03,
            "{name}: {d:?}"
        );
        eprintln!("{name}: {:?} {d:?}", out.report.quality);
    }
}

/// The pipe (a torus of 320 slivers) refined to 3000 faces: the midpoint of a long edge
/// lies nearest to a neighbouring sliver's tip, a vertex the mesh still has, and
/// splitting there made a zero-length edge (359 faces below 15°, valences up to 43).
/// Third-party mesh; skipped without it.
#[test]
fn refining_a_torus_of_slivers_meets_the_quality_bar() {
    let Some(root) = cpmesh_mesh::test_meshes::third_party_meshes_or_skip("pipe.off") else {
        return;
    };
    let m = cpmesh_mesh::read_mesh(&root.join("pipe.off"))
        .unwrap()
        .mesh
        .triangulate_fan();
    let options = RemeshOptions {
        target: Target::Faces(3000),
        ..RemeshOptions::default()
    };
    let out = remesh(&m, &options).unwrap();
    assert_quality("pipe at 3000 faces", &out.report);
    // At 8000 faces coincident splits broke vertex fans and compaction panicked; split
    // straight to that size the rows of split points along the slivers left thousands
    // of faces below 15°. Refined coarse to fine it meets the bar.
    let options = RemeshOptions {
        target: Target::Faces(8000),
        ..RemeshOptions::default()
    };
    let out = remesh(&m, &options).expect("a torus in, a torus out");
    assert_quality("pipe at 8000 faces", &out.report);
}

#[test]
fn a_can_of_slivers_refined_sixteenfold_meets_the_quality_bar() {
    // Split straight to 16× its 188 faces, 177 faces ended below 15° (the smallest
    // 0.0°): rows of split points along the slivers' long edges.
    let can = generate::sliver_can(48);
    let faces = can.triangles.len();
    let options = RemeshOptions {
        target: Target::Faces(16 * faces),
        ..RemeshOptions::default()
    };
    let out = remesh(&can, &options).unwrap();
    assert_quality("can of slivers at 16× its faces", &out.report);
    assert_eq!(out.report.output.euler_characteristic, 2);
}

#[test]
fn splits_beside_slivers_fold_no_face_over() {
    // Without the split guard: 96 strips at 2× kept 4 folded faces (smallest angle 4.6°),
    // 192 strips at 2× 2 folded faces, at 4× 48 (smallest 0.0°, 110 faces below 15°).
    for (strips, factor) in [(96, 2), (192, 2), (192, 4)] {
        let can = generate::sliver_can(strips);
        let options = RemeshOptions {
            target: Target::Faces(factor * can.triangles.len()),
            ..RemeshOptions::default()
        };
        let out = remesh(&can, &options).unwrap();
        assert_quality(
            &format!("can of {strips} strips at {factor}× its faces"),
            &out.report,
        );
    }
}

/// A gently bent unit square of `n`×`n` cells with a tiny triangular hole in one cell: the
/// cell's triangle shrunk by `scale` about its centroid, joined to the cell's triangle by
/// six faces.
fn square_with_small_hole(n: usize, scale: f64) -> TriMesh {
    let (uv, mut tri) = generate::grid(n, n, generate::GridPattern::Regular);
    let mut positions: Vec<DVec3> = uv
        .iter()
        .map(|p| DVec3::new(p.x, p.y, 0.1 * (2.0 * p.x).sin() * p.y))
        .collect();
    let t = tri.remove(tri.len() / 2 + n);
    let centroid =
        (positions[t[0] as usize] + positions[t[1] as usize] + positions[t[2] as usize]) / 3.0;
    let inner: Vec<u32> = t
        .iter()
        .map(|&v| {
            positions.push(centroid + scale * (positions[v as usize] - centroid));
            (positions.len() - 1) as u32
        })
        .collect();
    for k in 0..3 {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        let (pa, pb) = (inner[k], inner[(k + 1) % 3]);
        tri.push([a, b, pb]);
        tri.push([a, pb, pa]);
    }
    TriMesh::new(positions, tri)
}

/// A hole much smaller than the target edge keeps at least three edges of its own (a
/// loop cannot lose more), so an interior vertex at the target's distance faces them at
/// a few degrees unless the sizes grade down to the hole (without that grading the
/// smallest hole left 3 faces below 15°, the smallest 3.0°). That hole, 1/30 of the
/// input's edge, needs so many graded rings that only the 15° bound is asked there. The
/// square's corners make the default ask for some 1300 faces; there the 0.1 hole kept a
/// tall needle on one hole edge (11.3°) until such needles got their longer side split.
#[test]
fn small_hole_leaves_no_sliver() {
    for scale in [0.05, 0.1, 0.2] {
        let m = square_with_small_hole(16, scale);
        let out = remesh(&m, &RemeshOptions::default()).unwrap();
        let r = &out.report;
        assert_eq!(r.output.boundary_loops, 2, "hole {scale}");
        assert!(
            r.quality.min_angle_deg >= 15.0,
            "hole {scale}: {:?}",
            r.quality
        );
        if scale >= 0.1 {
            assert_quality(&format!("hole {scale}"), r);
        }
    }
}

/// A flat square of fine cells with a crumpled spot, as a scan's fold leaves: vertices
/// within `radius` of the centre lifted up and down like a checkerboard, so that its
/// edges bend by 60-140° and form a tangle of crease candidates with many ends and
/// junctions, all within a couple of target edges.
fn square_with_crumple(n: usize, radius: f64, height: f64) -> TriMesh {
    let (uv, tri) = generate::grid(n, n, generate::GridPattern::Regular);
    let positions = uv
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (ix, iy) = (i % (n + 1), i / (n + 1));
            let r = (*p - glam::DVec2::splat(0.5)).length();
            let z = if r < radius {
                height * if (ix + iy) % 2 == 0 { 1.0 } else { -1.0 } * (1.0 - r / radius)
            } else {
                0.0
            };
            DVec3::new(p.x, p.y, z)
        })
        .collect();
    TriMesh::new(positions, tri)
}

/// Crumples at the target's scale pass the crease filters as curves with many corners;
/// the faces they pin are released until the bar holds. Before the release (same
/// filters) the crumples of radius 0.12 and 0.2 left 98.9 % and 93.4 % of the faces at
/// 30° or more (99.9 % and 99.9 % remeshed without creases).
#[test]
fn crumpled_spot_leaves_no_sliver() {
    for (radius, height) in [(0.08, 0.02), (0.12, 0.03), (0.2, 0.02)] {
        let m = square_with_crumple(60, radius, height);
        let opt = RemeshOptions {
            target: Target::Faces(1500),
            ..RemeshOptions::default()
        };
        let out = remesh(&m, &opt).unwrap();
        assert_quality(&format!("crumple {radius} {height}"), &out.report);
    }
}

/// A unit sphere with a horn: the vertices within 0.3 rad of +z pushed out along their
/// radius into a cone of height 1 (half-angle about 17°, so its tip gathers an angle
/// defect of about 2π(1 − sin 17°) ≈ 4.4 rad).
fn horned_sphere() -> TriMesh {
    let mut m = generate::icosphere(4);
    for p in m.positions.iter_mut() {
        let u = p.normalize();
        let polar = u.z.clamp(-1.0, 1.0).acos();
        *p = u * (1.0 + (1.0 - polar / 0.3).max(0.0));
    }
    m
}

#[test]
fn a_horn_keeps_its_tip() {
    let m = horned_sphere();
    let options = RemeshOptions {
        target: Target::Faces(1280),
        ..RemeshOptions::default()
    };
    let out = remesh(&m, &options).unwrap();
    assert_eq!(out.report.tips, 1, "{:?}", out.report);
    assert_quality("horned sphere", &out.report);
    // The horn's tip is a vertex of the output: what is left of Φ→output is the horn's
    // flanks between chords (0.83 % of the diagonal measured). Without the tip kept the
    // faces cut across the horn 4.2 % of the diagonal below its tip.
    let d = distances(&out.mesh, &m).unwrap();
    assert!(d.phi_to_mesh < 0.015, "{d:?}");
    let top = out
        .mesh
        .positions
        .iter()
        .map(|p| p.z)
        .fold(f64::MIN, f64::max);
    assert!(
        (top - 2.0).abs() < 1e-9,
        "highest output vertex at z = {top}"
    );
    // A smooth closed surface has no tip at any resolution the remesher is asked for.
    for faces in [80, 1280] {
        let smooth = remesh(
            &lumpy_sphere(),
            &RemeshOptions {
                target: Target::Faces(faces),
                ..RemeshOptions::default()
            },
        )
        .unwrap();
        assert_eq!(smooth.report.tips, 0, "{faces} faces");
    }
}

/// A size field sampled on another mesh on Φ (what `cp.optimize` feeds back from a
/// solve) grades the output even where Φ itself is two triangles: short edges where the
/// samples ask for them (0.04 on the left, 0.1 on the right of a unit square). The
/// medians are within the split/collapse band (4/5 to 4/3) of what was asked.
#[test]
fn sampled_size_field_grades_a_coarse_phi() {
    let square = |n: usize| {
        let (uv, tri) = generate::grid(n, n, generate::GridPattern::Regular);
        TriMesh::new(uv.iter().map(|p| DVec3::new(p.x, p.y, 0.0)).collect(), tri)
    };
    let phi = square(1);
    let samples = square(20);
    let asked = |p: DVec3| if p.x < 0.5 { 0.04 } else { 0.1 };
    let values: Vec<f64> = samples.positions.iter().map(|&p| asked(p)).collect();
    let options = RemeshOptions {
        target: Target::Graded {
            min: 0.04,
            max: 0.1,
            by: Grading::Sampled(cpmesh_remesh::SizeSamples {
                positions: samples.positions.clone(),
                triangles: samples.triangles.clone(),
                values,
            }),
        },
        ..RemeshOptions::default()
    };
    let out = remesh(&phi, &options).unwrap();
    let m = &out.mesh;
    let mut left = Vec::new();
    let mut right = Vec::new();
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.positions[i as usize]);
        let centre = (a + b + c) / 3.0;
        let l = (b - a).length();
        if centre.x < 0.35 {
            left.push(l);
        } else if centre.x > 0.65 {
            right.push(l);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (l, r) = (median(&mut left), median(&mut right));
    assert!((0.8 * 0.04..=4.0 / 3.0 * 0.04).contains(&l), "left {l}");
    assert!((0.8 * 0.1..=4.0 / 3.0 * 0.1).contains(&r), "right {r}");
    // A field that does not match its mesh is refused before any work.
    let mut bad = options.clone();
    if let Target::Graded {
        by: Grading::Sampled(f),
        ..
    } = &mut bad.target
    {
        f.values.pop();
    }
    assert!(remesh(&phi, &bad).is_err());
}
