//! `cpmesh remesh` and `cpmesh optimize --remesh` through the real binary: a good input
//! is remeshed and written; bad input (polygons, a non-manifold mesh, a target length
//! ≤ 0 or NaN, a face count of 0) gets a clear error, a non-zero exit and no output file.

use std::path::Path;
use std::process::{Command, Output};

fn cpmesh(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cpmesh"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("cpmesh runs")
}

/// `cpmesh optimize INPUT -o cp.obj EXTRA --json --quiet` in `dir`: the process output
/// and the summary JSON (the last line of stdout; `{}` if there is none).
fn optimize_json(input: &str, extra: &[&str], dir: &Path) -> (Output, serde_json::Value) {
    let mut args = vec!["optimize", input, "-o", "cp.obj"];
    args.extend_from_slice(extra);
    args.extend(["--json", "--quiet"]);
    let out = cpmesh(&args, dir);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let j = serde_json::from_str(stdout.lines().last().unwrap_or("{}")).unwrap();
    (out, j)
}

/// [`optimize_json`] with `--remesh` first among the extra options.
fn optimize_remesh(input: &str, extra: &[&str], dir: &Path) -> (Output, serde_json::Value) {
    let mut args = vec!["--remesh"];
    args.extend_from_slice(extra);
    optimize_json(input, &args, dir)
}

/// The solve ended exact, and the exit code is the verdict's: 0 for a success, 3 for an
/// exact mesh that is not one (Φ lost, ∂Φ uncovered, a kept loop off ∂Φ, knife-edge
/// faces: issue 27; boundaries_cli.rs tests those failures).
fn assert_exact_and_judged(out: &Output, j: &serde_json::Value, what: &str) {
    assert_eq!(j["exact"], true, "{what}: {j}");
    let code = if j["success"] == true { 0 } else { 3 };
    assert_eq!(out.status.code(), Some(code), "{what}: {j}");
}

/// The distances between an output mesh and the input it was made from, Φ (relative to
/// Φ's bounding-box diagonal).
fn distances_to_input(output: &Path, input: &Path) -> cpmesh_remesh::Distances {
    let read =
        |p: &Path| cpmesh_remesh::triangles_of(&cpmesh_mesh::read_mesh(p).unwrap().mesh).unwrap();
    cpmesh_remesh::distances(&read(output), &read(input)).unwrap()
}

/// A 4 × 4 grid of the unit square as OBJ (32 triangles).
fn grid_obj() -> String {
    let mut s = String::new();
    for j in 0..5 {
        for i in 0..5 {
            s += &format!(
                "v {} {} {}\n",
                i as f64 / 4.0,
                j as f64 / 4.0,
                0.05 * (i * j) as f64 / 16.0
            );
        }
    }
    for j in 0..4 {
        for i in 0..4 {
            let v = |a: usize, b: usize| 1 + a + 5 * b;
            s += &format!(
                "f {} {} {}\nf {} {} {}\n",
                v(i, j),
                v(i + 1, j),
                v(i + 1, j + 1),
                v(i, j),
                v(i + 1, j + 1),
                v(i, j + 1)
            );
        }
    }
    s
}

fn assert_rejected(name: &str, contents: &str, extra: &[&str], fragments: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join(name), contents).unwrap();
    let mut args = vec!["remesh", name, "-o", "out.obj"];
    args.extend_from_slice(extra);
    let out = cpmesh(&args, dir.path());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "{name} {extra:?}: expected failure, stderr: {stderr}"
    );
    for f in fragments {
        assert!(
            stderr.contains(f),
            "{name} {extra:?}: stderr lacks {f:?}:\n{stderr}"
        );
    }
    assert!(
        !dir.path().join("out.obj").exists(),
        "{name} {extra:?}: output written"
    );
}

#[test]
fn remesh_writes_a_mesh_and_reports() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("grid.obj"), grid_obj()).unwrap();
    let out = cpmesh(
        &[
            "remesh", "grid.obj", "-o", "out.obj", "--faces", "60", "--json",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["report"]["output"]["boundary_loops"], 1);
    assert!(
        j["report"]["quality"]["min_angle_deg"].as_f64().unwrap() >= 15.0,
        "{j}"
    );
    assert!(dir.path().join("out.obj").is_file());
}

#[test]
fn polygons_are_refused_unless_triangulated() {
    let quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
    assert_rejected(
        "quad.obj",
        quad,
        &[],
        &["face 1 has 4 vertices", "--triangulate"],
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("quad.obj"), quad).unwrap();
    let out = cpmesh(
        &[
            "remesh",
            "quad.obj",
            "-o",
            "out.obj",
            "--triangulate",
            "--faces",
            "8",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn non_manifold_is_refused() {
    // Three triangles on the edge 1–2.
    let fin = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 0 -1 0\nf 1 2 3\nf 2 1 4\nf 1 2 5\n";
    assert_rejected("fin.obj", fin, &[], &["edge"]);
}

#[test]
fn bad_targets_are_refused() {
    let g = grid_obj();
    assert_rejected(
        "g.obj",
        &g,
        &["--edge-length=0"],
        &["target edge length must be a finite number > 0"],
    );
    assert_rejected(
        "g.obj",
        &g,
        &["--edge-length=-1"],
        &["must be a finite number > 0"],
    );
    assert_rejected(
        "g.obj",
        &g,
        &["--edge-length=NaN"],
        &["NaN is not a finite number"],
    );
    assert_rejected(
        "g.obj",
        &g,
        &["--faces", "0"],
        &["face count must be at least 1"],
    );
    assert_rejected("g.obj", &g, &["--circle-diameters", "0.1"], &["MIN,MAX"]);
}

#[test]
fn optimize_remesh_reaches_an_exact_cp_mesh() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("grid.obj"), grid_obj()).unwrap();
    let (out, j) = optimize_remesh("grid.obj", &["--remesh-faces", "80"], dir.path());
    assert!(j["delta_bp"].as_f64().unwrap() <= 1e-12, "{j}");
    assert_exact_and_judged(&out, &j, &String::from_utf8_lossy(&out.stderr));
}

/// A torus (R = 20, r = 7) as a 24 × 12 grid of split squares, OBJ.
fn torus_obj() -> String {
    let (nu, nv, big_r, r) = (24usize, 12usize, 20.0f64, 7.0f64);
    let mut s = String::new();
    for i in 0..nu {
        for j in 0..nv {
            let (u, v) = (
                std::f64::consts::TAU * i as f64 / nu as f64,
                std::f64::consts::TAU * j as f64 / nv as f64,
            );
            let w = big_r + r * v.cos();
            s += &format!("v {} {} {}\n", w * u.cos(), w * u.sin(), r * v.sin());
        }
    }
    let id = |i: usize, j: usize| (i % nu) * nv + (j % nv) + 1;
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            s += &format!("f {a} {b} {c}\nf {a} {c} {d}\n");
        }
    }
    s
}

/// Genus 1 from an isotropic (Lloyd) start: on Φ the CP equations outnumber the
/// unknowns, so the solver relaxes the proximity term and the mesh leaves Φ as far as
/// the torus's conformal moduli need; the result is exact and the drift is reported.
#[test]
fn optimize_remesh_makes_a_torus_exact_off_phi() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("torus.obj"), torus_obj()).unwrap();
    let (out, j) = optimize_remesh("torus.obj", &["--remesh-faces", "600"], dir.path());
    assert_exact_and_judged(&out, &j, &String::from_utf8_lossy(&out.stderr));
    assert!(j["delta_bp"].as_f64().unwrap() <= 1e-12, "{j}");
    assert_eq!(j["genus"].as_i64(), Some(1));
    // It left Φ, and says so; the bounding-box diagonal is 2·√(2·27² + 7²) ≈ 77.6.
    let drift = j["surface_drift"].as_f64().unwrap();
    assert!(drift > 0.0 && drift < 0.1 * 77.6, "{j}");
    assert!(
        j["notes"].to_string().contains("proximity term relaxed"),
        "{j}"
    );
}

/// Disks whose ∂Φ is a polygon with four 90° corners (a CAD patch, a graded cylinder
/// patch), remeshed with a vertex on each corner: the round on Φ itself must end exact
/// with the boundary on ∂Φ, in at most 30 iterations. A corner vertex moves along one
/// side or the other; with one side's tangent as its chart (as before), a move along the
/// other side looked like a slide along the first side's extension, which changes the
/// edge along the other side only to second order, so Gauss-Newton proposed huge slides
/// of the boundary through the corners that the projection back onto ∂Φ did not follow:
/// the round on Φ stalled on both (δ_bp 5e-2 and 1.4e-1 after its 20 iterations) and
/// the continuation in full coordinates took 26 and 53 iterations in all.
///
/// The distances hold too: every output vertex within 0.5 % of the diagonal from
/// Φ, every vertex of Φ within 3 % from the output. The corners slide, so a boundary
/// edge cuts each by about 0.6 of an edge length; at the CAD patches' own face counts
/// (232–642) that was 2.9–4.3 % of the diagonal, and the default target now refines
/// such inputs to edges of at most 2.5 % of it. Those cut corners (1.0–1.8 % of the
/// diagonal from ∂Φ to the result's edge, against 0.01–0.05 % for the start) are now a
/// failure of the verdict: exit 3, exact all the same (issue 27). This is the sliding
/// solve on Φ, so it asks for `--corners slide`; the default pins the corners and
/// leaves Φ for their modulus (crates/cli/tests/boundaries_cli.rs). Third-party meshes
/// (read from `CPMESH_MESHES`); skipped without them.
#[test]
fn optimize_remesh_corner_disks_finish_on_phi() {
    let Some(root) =
        cpmesh_mesh::test_meshes::third_party_meshes_or_skip("cylinder_locally_refined.off.gz")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    for name in [
        "patch-13.off",
        "patch-20.off",
        "patch-21.off",
        "patch-30.off",
        "cylinder_locally_refined.off.gz",
    ] {
        let input = root.join(name);
        let (out, j) =
            optimize_remesh(input.to_str().unwrap(), &["--corners", "slide"], dir.path());
        eprintln!(
            "{name}: δ_bp {} in {} iterations, round {}, boundary drift {}",
            j["delta_bp"], j["iterations"], j["result_round"], j["boundary_drift"]
        );
        assert_exact_and_judged(&out, &j, name);
        assert!(j["delta_bp"].as_f64().unwrap() <= 1e-12, "{name}: {j}");
        assert!(j["iterations"].as_u64().unwrap() <= 30, "{name}: {j}");
        assert_eq!(j["result_round"], "main", "{name}: {j}");
        // On ∂Φ up to round-off (the patches' coordinates are below 200).
        assert!(
            j["boundary_drift"].as_f64().unwrap() <= 1e-11,
            "{name}: {j}"
        );
        let d = distances_to_input(&dir.path().join("cp.obj"), &input);
        eprintln!("{name}: {d:?}");
        assert!(d.mesh_to_phi <= 0.005, "{name}: {d:?}");
        assert!(d.phi_to_mesh <= 0.03, "{name}: {d:?}");
    }
}

/// The corner of a cube as a disk: the three unit squares x = 0, y = 0, z = 0 next to
/// the origin, each an n × n grid of split squares, OBJ. Three 90° creases meet at the
/// origin (a cone point of angle 270°) and each meets ∂Φ at a 90° corner of the
/// boundary, as on a box-like CAD patch.
fn cube_corner_obj(n: usize) -> String {
    let mut ids: std::collections::HashMap<[i64; 3], usize> = Default::default();
    let (mut verts, mut faces) = (String::new(), String::new());
    let mut id = |p: [usize; 3], verts: &mut String| -> usize {
        let key = p.map(|c| c as i64);
        let next = ids.len() + 1;
        *ids.entry(key).or_insert_with(|| {
            let [x, y, z] = p.map(|c| c as f64 / n as f64);
            *verts += &format!("v {x} {y} {z}\n");
            next
        })
    };
    for axis in 0..3 {
        let at = |a: usize, b: usize| {
            let mut p = [0; 3];
            p[(axis + 1) % 3] = a;
            p[(axis + 2) % 3] = b;
            p
        };
        for a in 0..n {
            for b in 0..n {
                let q = [at(a, b), at(a + 1, b), at(a + 1, b + 1), at(a, b + 1)]
                    .map(|p| id(p, &mut verts));
                // Normals towards the negative octant (outside the cube), all faces alike.
                faces += &format!(
                    "f {} {} {}\nf {} {} {}\n",
                    q[0], q[2], q[1], q[0], q[3], q[2]
                );
            }
        }
    }
    verts + &faces
}

/// Creases of Φ on Φ: the remesher keeps the three creases as curves, so vertices start
/// on them, and the solver moves them across the creases and round the boundary's
/// corners (walking on Φ) instead of projecting a tangent-plane step, which shrinks a
/// step across a 90° crease to nothing. Measured at 300 faces: 6 iterations on Φ, drift
/// 1e-16; with the projection the on-Φ round stalled at δ_bp 0.88 and the fallback in
/// full coordinates was exact but 0.17 off Φ (10 % of the diagonal √3). Asked: exact
/// (δ_bp ≤ 1e-12) on Φ itself (every vertex within 1e-9 of the diagonal, so not by an
/// off-Φ fallback) in ≤ 30 iterations. The boundary slides past ∂Φ's six corners
/// (`--corners slide`): pinned (the default) they fix 3 conformal moduli and the exact
/// mesh leaves Φ (measured 3.5 % of the diagonal, Φ → result 2.4 %; sliding 3.6 %).
#[test]
fn optimize_remesh_is_exact_on_a_creased_cube_corner() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("corner.obj"), cube_corner_obj(4)).unwrap();
    let (out, j) = optimize_remesh(
        "corner.obj",
        &["--remesh-faces", "300", "--corners", "slide"],
        dir.path(),
    );
    assert_exact_and_judged(&out, &j, &String::from_utf8_lossy(&out.stderr));
    assert!(j["delta_bp"].as_f64().unwrap() <= 1e-12, "{j}");
    assert!(j["iterations"].as_u64().unwrap() <= 30, "{j}");
    let diagonal = 3f64.sqrt();
    assert!(
        j["surface_drift"].as_f64().unwrap() <= 1e-9 * diagonal,
        "{j}"
    );
    assert!(
        j["boundary_drift"].as_f64().unwrap() <= 1e-9 * diagonal,
        "{j}"
    );
}

/// A scanned bust (CGAL's mannequin-devil: a disk with a smooth boundary loop, 13 k
/// vertices, Φ folded at 1026 edges by more than 60°) has no exact CP mesh on Φ near
/// the remesh: the round on Φ and the boundary relaxation stalled at δ_bp 8e-2. The
/// proximity relaxation under a fading fairness term (step 1b of the schedule) ends
/// exact, with the mesh off Φ only where the scan folds. Measured: 29 iterations, 6 s,
/// 99 % of the vertices within 0.11 % of the diagonal from Φ, the farthest 0.29 %
/// (beside an ear, where the scan has spikes narrower than an edge). The bound is the
/// 0.5 % asked for real disks; before f_prox measured the distance at Φ's ridges and
/// before the pull round at λ2/10 the farthest was 0.52 %, and a solve that let single
/// vertices shoot off (λ2 small without fairness) ended at 0.9–2.8 %. Third-party
/// meshes; skipped without them.
#[test]
fn optimize_remesh_scanned_bust_is_exact_near_phi() {
    let Some(root) = cpmesh_mesh::test_meshes::third_party_meshes_or_skip("mannequin-devil.off.gz")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let input = root.join("mannequin-devil.off.gz");
    let (out, j) = optimize_remesh(input.to_str().unwrap(), &[], dir.path());
    eprintln!(
        "δ_bp {} in {} iterations, round {}, surface drift {}",
        j["delta_bp"], j["iterations"], j["result_round"], j["surface_drift"]
    );
    assert_exact_and_judged(&out, &j, "");
    assert!(j["delta_bp"].as_f64().unwrap() <= 1e-12, "{j}");
    assert!(j["iterations"].as_u64().unwrap() <= 30, "{j}");
    assert!(
        j["result_round"]
            .as_str()
            .is_some_and(|r| r.starts_with("proximity weight 0")),
        "{j}"
    );
    let notes = j["notes"].to_string();
    assert!(notes.contains("Φ itself was the obstruction"), "{notes}");
    let d = distances_to_input(&dir.path().join("cp.obj"), &input);
    eprintln!("{d:?}");
    assert!(d.mesh_to_phi <= 0.005, "{d:?}");
    assert!(d.phi_to_mesh <= 0.03, "{d:?}");
    assert!(d.boundary_drift <= 1e-12, "the loop stays on ∂Φ: {d:?}");
}

/// `relaxed_distance` bounds how far the proximity relaxation takes the mesh from Φ,
/// or the summary says it could not. The bust left at default reaches 0.31 % of the
/// diagonal (above); a band of 0.2 % is binding there, and one of 0.001 % cannot hold
/// an exact CP mesh of a scan (its folds alone need more), so the solve must leave it,
/// end exact all the same and say so. The bound on the first is the band itself: the
/// band's round hands on at max|r| ≤ 1e-10 of the diameter, and the Newton steps after
/// it move vertices by about that. Third-party mesh; skipped without it.
#[test]
fn relaxed_distance_bounds_the_drift_or_says_so() {
    let Some(root) = cpmesh_mesh::test_meshes::third_party_meshes_or_skip("mannequin-devil.off.gz")
    else {
        return;
    };
    let input = root.join("mannequin-devil.off.gz");
    for (band, held) in [(0.002, true), (1e-5, false)] {
        let dir = tempfile::tempdir().unwrap();
        let flag = band.to_string();
        let (out, j) = optimize_remesh(
            input.to_str().unwrap(),
            &["--relaxed-distance", &flag],
            dir.path(),
        );
        eprintln!(
            "band {band}: δ_bp {} in {} iterations, round {}",
            j["delta_bp"], j["iterations"], j["result_round"]
        );
        assert_exact_and_judged(&out, &j, "");
        assert!(j["delta_bp"].as_f64().unwrap() <= 1e-12, "{j}");
        let notes = j["notes"].to_string();
        let left = notes.contains("no exact CP mesh found within relaxed_distance");
        assert_eq!(left, !held, "band {band}: {notes}");
        let d = distances_to_input(&dir.path().join("cp.obj"), &input);
        eprintln!("{d:?}");
        if held {
            assert!(d.mesh_to_phi <= band * (1.0 + 1e-6), "{d:?}");
        } else {
            assert!(d.mesh_to_phi > band, "{d:?}");
        }
    }
}

/// Genus 0 with several boundary loops (object: a blob with two tiny holes; head: 3
/// loops; holes: 7 loops; aneurysm_data: a vessel of 3 loops): the issue asks at least
/// half of such meshes exact, and all four of the shared folder's are, through the
/// continuation (free inner loops, the boundary relaxation, the fairness restart; the
/// vessel through the proximity relaxation, which left it at δ_bp 7.5e-3 before it was
/// let in for several loops). Measured: 81, 27, 13 and 27 iterations; the bounds on
/// head, holes and the vessel leave a third more (holes took 25 before stalled rounds
/// handed on); object, whose two loops are tiny triangles, may use the whole budget of
/// 100 as long as it ends exact. Third-party meshes; skipped without them.
#[test]
fn optimize_remesh_several_boundaries_are_exact() {
    let Some(root) = cpmesh_mesh::test_meshes::third_party_meshes_or_skip("holes.off.gz") else {
        return;
    };
    for (name, max_iterations) in [
        // object: exact is what is asked; its count has no bound below the budget.
        ("object.stl.gz", None),
        ("head.off", Some(40)),
        ("holes.off.gz", Some(20)),
        ("aneurysm_data.stl.gz", Some(36)),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let input = root.join(name);
        let (out, j) = optimize_remesh(input.to_str().unwrap(), &[], dir.path());
        eprintln!(
            "{name}: δ_bp {} in {} iterations, round {}",
            j["delta_bp"], j["iterations"], j["result_round"]
        );
        assert_exact_and_judged(&out, &j, name);
        assert!(j["delta_bp"].as_f64().unwrap() <= 1e-12, "{name}: {j}");
        if let Some(max_iterations) = max_iterations {
            assert!(
                j["iterations"].as_u64().unwrap() <= max_iterations,
                "{name}: {j}"
            );
        }
    }
}

/// `remesh-table --faces-factor K` remeshes at K times the default face count (the
/// table's last column shows the faces reached), and refuses a factor ≤ 0.
#[test]
fn remesh_table_at_other_resolutions() {
    let dir = tempfile::tempdir().unwrap();
    let meshes = dir.path().join("meshes");
    std::fs::create_dir(&meshes).unwrap();
    std::fs::write(meshes.join("grid.obj"), grid_obj()).unwrap();
    let faces_at = |k: &str| -> usize {
        let out = cpmesh(&["remesh-table", "meshes", "--faces-factor", k], dir.path());
        assert!(out.status.success(), "{out:?}");
        let table = String::from_utf8_lossy(&out.stdout).into_owned();
        let row = table.lines().find(|l| l.starts_with("| grid.obj")).unwrap();
        let last = row.trim_end_matches('|').rsplit('|').next().unwrap();
        last.split(',').next().unwrap().trim().parse().unwrap()
    };
    let (one, four) = (faces_at("1"), faces_at("4"));
    // The remesher meets a face count to some 10 % (it rescales its length twice).
    let ratio = four as f64 / one as f64;
    assert!((3.2..=4.8).contains(&ratio), "{one} → {four} faces");
    let out = cpmesh(
        &["remesh-table", "meshes", "--faces-factor", "0"],
        dir.path(),
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--faces-factor must be a positive number"),
        "{err}"
    );
}

/// A zero-area face (a scan's or a CAD export's: three collinear vertices) is flipped
/// away when the mesh is read for remeshing, with a warning, and still refused where
/// the input's faces are kept (`optimize` without `--remesh`).
#[test]
fn a_zero_area_face_is_flipped_for_remeshing_and_refused_otherwise() {
    // The unit square split at its diagonal 1–3, whose midpoint (vertex 5) is the middle
    // vertex of the zero-area face 1 5 3.
    let cap = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 0\n\
               f 1 2 5\nf 2 3 5\nf 1 5 3\nf 1 3 4\n";
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("cap.obj"), cap).unwrap();
    let out = cpmesh(
        &["remesh", "cap.obj", "-o", "out.obj", "--faces", "60"],
        dir.path(),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("1 zero-area faces had their longest edge flipped")
            && stderr.contains("3 (line 8)"),
        "{stderr}"
    );
    // The remesh covers the square (area 1, the surface the flip kept) and stays in it.
    let m = cpmesh_mesh::read_mesh(&dir.path().join("out.obj"))
        .unwrap()
        .mesh;
    let area: f64 = m
        .faces
        .iter()
        .map(|f| {
            let [a, b, c] = [0, 1, 2].map(|k| m.positions[f[k] as usize]);
            0.5 * (b - a).cross(c - a).length()
        })
        .sum();
    assert!((area - 1.0).abs() < 1e-12, "{area}");
    assert!(m.positions.iter().all(|p| p.z == 0.0));
    assert!(m.faces.len() > 30, "{}", m.faces.len());
    let refused = cpmesh(&["optimize", "cap.obj", "-o", "cp.obj"], dir.path());
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success());
    assert!(
        stderr.contains("cap.obj:8: face 3 is degenerate"),
        "{stderr}"
    );
    assert!(!dir.path().join("cp.obj").exists());
}

#[test]
fn a_remesh_below_the_solvers_start_quality_says_so() {
    // A strip 4 long and 0.05 wide asked for edges of 0.3: every face spans the strip
    // and is far thinner than 15°. The remesh is written (it is what was asked for),
    // and a warning names the miss in numbers; it is not degenerate (no face below 1°),
    // so the exit code is 0.
    let (uv, triangles) =
        cpmesh_mesh::generate::grid(40, 1, cpmesh_mesh::generate::GridPattern::Regular);
    let positions = uv
        .iter()
        .map(|p| glam::DVec3::new(4.0 * p.x, 0.05 * p.y, 0.0))
        .collect();
    let strip = cpmesh_mesh::TriMesh::new(positions, triangles);
    let dir = tempfile::tempdir().unwrap();
    cpmesh_mesh::write_mesh(&dir.path().join("strip.off"), &strip.into()).unwrap();
    let out = cpmesh(
        &[
            "remesh",
            "strip.off",
            "-o",
            "out.obj",
            "--edge-length",
            "0.3",
        ],
        dir.path(),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("misses the CP solver's start quality")
            && stderr.contains("faces below 15°")
            && stderr.contains("(99 % asked)"),
        "{stderr}"
    );
    assert!(dir.path().join("out.obj").exists());
    // A remesh that meets the bar says nothing of it.
    let fine = cpmesh(
        &[
            "remesh",
            "strip.off",
            "-o",
            "fine.obj",
            "--edge-length",
            "0.02",
        ],
        dir.path(),
    );
    let stderr = String::from_utf8_lossy(&fine.stderr);
    assert!(fine.status.success(), "{stderr}");
    assert!(!stderr.contains("misses"), "{stderr}");
}

/// The proximity relaxation is for isotropic starts; one thin face of a remesh does not
/// make it an input with slivers. The bust's remesh (27 070 faces) with one vertex
/// pushed towards its face's opposite edge until a face there is below 14°: with the
/// gate "no face below 15°" the solve ran 100 iterations to δ_bp 4.3e-2; with at most
/// 0.1 % below, it is exact through the relaxation. Third-party mesh; skipped without it.
#[test]
fn one_thin_face_of_a_remesh_still_gets_the_proximity_relaxation() {
    let Some(root) = cpmesh_mesh::test_meshes::third_party_meshes_or_skip("mannequin-devil.off.gz")
    else {
        return;
    };
    let input = root.join("mannequin-devil.off.gz");
    let dir = tempfile::tempdir().unwrap();
    let out = cpmesh(
        &["remesh", input.to_str().unwrap(), "-o", "start.obj"],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut start = cpmesh_mesh::read_mesh(&dir.path().join("start.obj"))
        .unwrap()
        .mesh;
    let smallest_at = |m: &cpmesh_mesh::PolyMesh, v: u32| {
        m.faces
            .iter()
            .filter(|f| f.contains(&v))
            .map(|f| {
                (0..3)
                    .map(|k| {
                        let [a, b, c] = [0, 1, 2].map(|d| m.positions[f[(k + d) % 3] as usize]);
                        (b - a).angle_between(c - a).to_degrees()
                    })
                    .fold(180.0, f64::min)
            })
            .fold(180.0, f64::min)
    };
    let face = start.faces[start.faces.len() / 2].clone();
    let v = face[0];
    let (from, to) = (
        start.positions[v as usize],
        0.5 * (start.positions[face[1] as usize] + start.positions[face[2] as usize]),
    );
    for step in 1..100 {
        start.positions[v as usize] = from.lerp(to, f64::from(step) / 100.0);
        if smallest_at(&start, v) < 14.0 {
            break;
        }
    }
    let thin = smallest_at(&start, v);
    assert!((10.0..14.0).contains(&thin), "{thin}");
    cpmesh_mesh::write_mesh(&dir.path().join("thin.obj"), &start).unwrap();
    let (out, j) = optimize_json(
        "thin.obj",
        &["--reference", input.to_str().unwrap()],
        dir.path(),
    );
    assert_exact_and_judged(&out, &j, "");
    assert!(j["delta_bp"].as_f64().unwrap() <= 1e-12, "{j}");
    assert!(j["iterations"].as_u64().unwrap() <= 30, "{j}");
    assert!(
        j["notes"]
            .to_string()
            .contains("Φ itself was the obstruction"),
        "{j}"
    );
}

/// `cpmesh remesh` exits 3 exactly when its result is degenerate (a face below 1°), and
/// writes it either way. A can of 384 sliver strips (1 532 faces) refined 2× is sound;
/// refined 16× it is degenerate today (a known limit, see docs/notes/remeshing.md), which is the
/// case this test needs: should the remesher learn to refine it, pick a harder input.
/// (Smaller cans are sound since the split guard: 192 strips at 4×, the case before.)
#[test]
fn a_degenerate_remesh_exits_3_and_a_sound_one_0() {
    let dir = tempfile::tempdir().unwrap();
    let can = cpmesh_mesh::generate::sliver_can(384);
    cpmesh_mesh::write_mesh(&dir.path().join("can.obj"), &can.into()).unwrap();
    let mut degenerate = 0;
    for faces in ["3064", "24512"] {
        let out_name = format!("can_{faces}.obj");
        let out = cpmesh(
            &["remesh", "can.obj", "-o", &out_name, "--faces", faces],
            dir.path(),
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        let smallest: f64 = stdout
            .split("angles: smallest ")
            .nth(1)
            .and_then(|s| s.split('°').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no smallest angle in {stdout}"));
        assert!(dir.path().join(&out_name).exists(), "{faces}: {stderr}");
        if smallest < 1.0 {
            degenerate += 1;
            assert_eq!(out.status.code(), Some(3), "{faces}: {stderr}");
            assert!(stderr.contains("the remesh is degenerate"), "{stderr}");
        } else {
            assert_eq!(out.status.code(), Some(0), "{faces}: {stderr}");
        }
    }
    assert_eq!(degenerate, 1, "the test needs one degenerate remesh");
}
