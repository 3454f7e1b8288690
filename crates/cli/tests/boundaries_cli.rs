//! Coverage is part of the verdict (`cpmesh optimize`, issue 27): on a tube and on a roof
//! over a rectangle made in code, and on the shared meshes, a result that loses a strip
//! of Φ, moves a kept loop off ∂Φ or leaves knife-edge faces exits 3 and says so in its
//! summary, with the numbers.

use cpmesh_mesh::{PolyMesh, TriMesh, write_mesh};
use cpmesh_surface::building::{hypar_roof, open_tube};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn cpmesh(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cpmesh"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("cpmesh runs")
}

/// `cpmesh optimize INPUT -o cp.obj --remesh EXTRA --json --quiet` in `dir`.
fn optimize_remesh(input: &Path, extra: &[&str], dir: &Path) -> (Output, serde_json::Value) {
    let mut args = vec![input.to_str().unwrap(), "-o", "cp.obj", "--remesh"];
    args.extend_from_slice(extra);
    args.extend(["--json", "--quiet"]);
    let mut all = vec!["optimize"];
    all.extend(args);
    let out = cpmesh(&all, dir);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let j = serde_json::from_str(stdout.lines().last().unwrap_or("{}")).unwrap_or_default();
    (out, j)
}

fn write_obj(dir: &Path, name: &str, mesh: (Vec<glam::DVec3>, Vec<[u32; 3]>)) -> PathBuf {
    let p = dir.join(name);
    write_mesh(
        &p,
        &PolyMesh::from(TriMesh {
            positions: mesh.0,
            triangles: mesh.1,
        }),
    )
    .unwrap();
    p
}

/// The tube of the proportions in our units: radius 1, height 3 (3 × its radius),
/// 48 segments around and 28 rings (near-equilateral faces, 2 688 of them).
fn tube(dir: &Path) -> PathBuf {
    write_obj(dir, "tube.obj", open_tube(1.0, 3.0, 48, 28))
}

/// A hyperbolic paraboloid over 20 × 12 m rising 2 m at two corners, 1 m squares.
fn roof(dir: &Path) -> PathBuf {
    write_obj(dir, "roof.obj", hypar_roof(10.0, 6.0, 2.0, 20, 12))
}

fn f(j: &serde_json::Value, path: &[&str]) -> f64 {
    let mut v = j;
    for p in path {
        // A number indexes an array.
        v = match p.parse::<usize>() {
            Ok(k) => &v[k],
            Err(_) => &v[*p],
        };
    }
    v.as_f64().unwrap_or_else(|| panic!("{path:?} in {j}"))
}

fn kinds(j: &serde_json::Value) -> Vec<String> {
    j["obstructions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o["kind"].as_str().unwrap().to_string())
        .collect()
}

/// Every summary has the coverage of the result and of the start, overall and per loop
/// of ∂Φ, in model units and as fractions of the diagonal, and the verdict agrees with
/// the exit code and the obstructions.
fn check_consistent(out: &Output, j: &serde_json::Value) {
    let c = &j["coverage"];
    let d = f(c, &["diagonal"]);
    for which in ["result", "start"] {
        let x = &c[which];
        let frac = f(x, &["phi_to_mesh_fraction"]);
        assert!((frac - f(x, &["phi_to_mesh"]) / d).abs() <= 1e-12, "{c}");
        assert_eq!(
            x["loop_to_boundary"].as_array().unwrap().len(),
            c["loop_kept"].as_array().unwrap().len(),
            "{c}"
        );
    }
    let success = j["success"].as_bool().unwrap();
    assert_eq!(out.status.success(), success, "{j}");
    if !success {
        assert_eq!(out.status.code(), Some(3), "{j}");
        assert!(!kinds(j).is_empty(), "{j}");
    }
    if j["exact"].as_bool().unwrap() && !success {
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("not a success"), "{err}");
    }
}

/// A lost strip: with the second loop of the tube left free on Φ (`--boundary-loops
/// outer`), nothing holds it at the tube's end and it slides in along the wall. From the
/// isotropic remesh (`--remesh-strategy isotropic`, as before the annulus lattice; the
/// lattice's own runs are in annulus_cli.rs). Measured:
/// exact, the free loop 3.0 % of the diagonal off ∂Φ, Φ → result 0.43 % against the
/// start's 0.02 %: more than the margin of 0.25 %, so exit 3 with "coverage", and the
/// summary says which loop was kept.
#[test]
fn a_lost_strip_on_a_tube_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let input = tube(dir.path());
    let (out, j) = optimize_remesh(
        &input,
        &[
            "--boundary-loops",
            "outer",
            "--remesh-strategy",
            "isotropic",
        ],
        dir.path(),
    );
    eprintln!("{j:#}");
    check_consistent(&out, &j);
    let c = &j["coverage"];
    let d = f(c, &["diagonal"]);
    let (result, start) = (
        f(c, &["result", "phi_to_mesh"]),
        f(c, &["start", "phi_to_mesh"]),
    );
    assert!(j["exact"].as_bool().unwrap(), "{j}");
    // The start is a remesh of the tube itself: it covers Φ to its chords (< 0.1 %).
    assert!(start < 1e-3 * d, "{c}");
    assert!(result > start + 0.0025 * d, "{c}");
    assert_eq!(out.status.code(), Some(3), "{j}");
    assert!(kinds(&j).contains(&"coverage".to_string()), "{j}");
    let kept: Vec<bool> = c["loop_kept"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_bool().unwrap())
        .collect();
    assert_eq!(kept.iter().filter(|k| **k).count(), 1, "{c}");
    // The free loop of ∂Φ is the one left uncovered, the kept one is reached.
    let free = kept.iter().position(|k| !k).unwrap();
    assert!(
        f(c, &["result", "loop_to_mesh", &free.to_string()]) > 0.0025 * d,
        "{c}"
    );
    assert!(
        f(c, &["result", "loop_to_boundary", &(1 - free).to_string()]) < 1e-3 * d,
        "{c}"
    );
    // --allow-inexact accepts the same result with exit 0.
    let (out, _) = optimize_remesh(
        &input,
        &[
            "--boundary-loops",
            "outer",
            "--remesh-strategy",
            "isotropic",
            "--allow-inexact",
        ],
        dir.path(),
    );
    assert!(out.status.success());
}

/// A drifted loop: with both loops kept on ∂Φ the isotropic remesh's connectivity
/// (`--remesh-strategy isotropic`; the default lattice fits) is longer than the tube
/// (modulus mismatch +5.7 %), and the exact mesh found stands over both ends.
/// Measured: both loops 2.0 % of the diagonal off ∂Φ, Φ itself still covered (0.06 %).
/// Each loop's drift beyond boundary_tolerance (0.1 %) is a failure of its own.
#[test]
fn a_tube_with_both_loops_kept_reports_each_loops_drift() {
    let dir = tempfile::tempdir().unwrap();
    let input = tube(dir.path());
    let (out, j) = optimize_remesh(
        &input,
        &["--boundary-loops", "all", "--remesh-strategy", "isotropic"],
        dir.path(),
    );
    eprintln!("{j:#}");
    check_consistent(&out, &j);
    let d = f(&j["coverage"], &["diagonal"]);
    let drifts: Vec<f64> = j["boundary_loop_drift"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(drifts.len(), 2);
    assert!(drifts.iter().all(|x| *x > 1e-3 * d), "{drifts:?}");
    let n = kinds(&j).iter().filter(|k| *k == "boundary drift").count();
    assert_eq!(n, 2, "{j}");
    assert_eq!(out.status.code(), Some(3), "{j}");
    // The connectivity is longer than Φ: the mismatch is positive and the result's own
    // modulus is the connectivity's rather than Φ's.
    let m = &j["modulus"];
    assert!(f(m, &["mismatch"]) > 0.02, "{m}");
    assert!(
        (f(m, &["result"]) - f(m, &["phi"])).abs()
            > 0.5 * (f(m, &["connectivity"]) - f(m, &["phi"])).abs(),
        "{m}"
    );
}

/// Corners cut: on the roof with `--corners slide` the boundary vertices stay on ∂Φ but
/// slide past its corners, and the edge between them cuts each corner off. Measured:
/// exact, drift 0, ∂Φ → the result's edge 1.63 % of the diagonal (on 20 × 12 m: 38 cm)
/// against the start's 0.00 %: exit 3 with "boundary coverage" and a remedy naming
/// `corners = "auto"`, the default.
#[test]
fn a_roof_whose_corners_are_cut_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let input = roof(dir.path());
    let (out, j) = optimize_remesh(&input, &["--corners", "slide"], dir.path());
    eprintln!("{j:#}");
    check_consistent(&out, &j);
    let c = &j["coverage"];
    let d = f(c, &["diagonal"]);
    assert!(j["exact"].as_bool().unwrap(), "{j}");
    assert!(f(&j, &["boundary_loop_drift", "0"]) < 1e-6 * d, "{j}");
    assert!(f(c, &["start", "loop_to_boundary", "0"]) < 1e-3 * d, "{c}");
    assert!(
        f(c, &["result", "loop_to_boundary", "0"]) > 0.005 * d,
        "{c}"
    );
    assert_eq!(out.status.code(), Some(3), "{j}");
    let ob = j["obstructions"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["kind"] == "boundary coverage")
        .unwrap_or_else(|| panic!("{j}"));
    assert!(
        (f(ob, &["value"]) - f(c, &["result", "loop_to_boundary", "0"]) / d).abs() < 1e-12,
        "{ob}"
    );
    assert!(ob["remedy"].as_str().unwrap().contains("auto"), "{ob}");
}

/// The same roof with the defaults (`corners = "auto"`): the remesh keeps a vertex on
/// each of the four corners, the solve pins them, keeps the boundary on ∂Φ and leaves Φ
/// inside only as far as the disk's one conformal modulus (four marked points) needs.
/// Measured (1 654 faces): exact in 45 iterations, boundary drift 2e-16, edge 0.00 %
/// from ∂Φ, the interior 0.20 % of the diagonal off Φ (Φ → result 0.21 % against the
/// start's 0.01 %), smallest angle 26.5°. Asserted: a success with exit 0 and each of the
/// verdict's bounds on the numbers it judged (boundary_tolerance 0.1 %,
/// boundary_coverage 0.5 %, coverage_margin 0.25 %, no face below 15°).
#[test]
fn a_roof_with_its_corners_pinned_by_default_succeeds() {
    let dir = tempfile::tempdir().unwrap();
    let input = roof(dir.path());
    let (out, j) = optimize_remesh(&input, &[], dir.path());
    eprintln!("{j:#}");
    check_consistent(&out, &j);
    assert!(out.status.success(), "{j}");
    assert_eq!(j["success"], true, "{j}");
    assert_eq!(f(&j, &["pinned_corners"]), 4.0, "{j}");
    assert_corner_disk_success(&j);
}

/// The verdict's bounds on a success of a disk with corners, re-checked on the summary.
fn assert_corner_disk_success(j: &serde_json::Value) {
    let c = &j["coverage"];
    let d = f(c, &["diagonal"]);
    assert!(f(j, &["boundary_loop_drift", "0"]) <= 1e-3 * d, "{j}");
    assert!(
        f(c, &["result", "loop_to_boundary", "0"]) <= 5e-3 * d,
        "{c}"
    );
    assert!(
        f(c, &["result", "phi_to_mesh"]) <= f(c, &["start", "phi_to_mesh"]) + 2.5e-3 * d,
        "{c}"
    );
    assert!(f(j, &["min_angle_deg"]) >= 15.0, "{j}");
    assert_eq!(c["knife_edge_faces"], 0, "{c}");
}

/// Third-party CAD patches (100 × 50, four corners) with the defaults. patch-21: a
/// success like the roof (measured: 0.20 % off Φ, edge 0.02 %). patch-13 at the default
/// remesh (1 577 faces) needs the interior 0.47 % off Φ for its corners' modulus, more
/// than coverage_margin allows: exact, the boundary on ∂Φ, but exit 3 with "coverage"
/// naming the pinned corners; at twice the faces (3 200) the mismatch is smaller and it
/// is a success (0.20 % off Φ).
#[test]
fn cad_patches_with_pinned_corners() {
    let Some(root) = cpmesh_mesh::test_meshes::third_party_meshes_or_skip("patch-21.off") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (out, j) = optimize_remesh(&root.join("patch-21.off"), &[], dir.path());
    eprintln!("patch-21: {j:#}");
    check_consistent(&out, &j);
    assert_eq!(j["success"], true, "{j}");
    assert_corner_disk_success(&j);

    let (out, j) = optimize_remesh(&root.join("patch-13.off"), &[], dir.path());
    eprintln!("patch-13: {j:#}");
    check_consistent(&out, &j);
    let c = &j["coverage"];
    let d = f(c, &["diagonal"]);
    assert!(j["exact"].as_bool().unwrap(), "{j}");
    assert_eq!(out.status.code(), Some(3), "{j}");
    assert!(f(&j, &["boundary_loop_drift", "0"]) <= 1e-3 * d, "{j}");
    let ob = j["obstructions"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["kind"] == "coverage")
        .unwrap_or_else(|| panic!("{j}"));
    assert!(
        (f(ob, &["value"]) - f(c, &["result", "phi_to_mesh"]) / d).abs() < 1e-12,
        "{ob}"
    );
    assert!(
        ob["remedy"].as_str().unwrap().contains("pinned corners"),
        "{ob}"
    );
    let (out, j) = optimize_remesh(
        &root.join("patch-13.off"),
        &["--remesh-faces", "3200"],
        dir.path(),
    );
    eprintln!("patch-13 at 3 200 faces: {j:#}");
    check_consistent(&out, &j);
    assert_eq!(j["success"], true, "{j}");
    assert_corner_disk_success(&j);
}

/// A drifted loop, forced: on the roof with pinned corners and the proximity relaxation
/// off, the solve relaxes the boundary term instead (measured drift 0.14 % of the
/// diagonal); beyond a boundary_tolerance of 0.05 % that fails with "boundary drift" and
/// exit 3, naming the drift; `--allow-inexact` exits 0.
#[test]
fn a_drifted_loop_beyond_its_tolerance_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let input = roof(dir.path());
    let args = [
        "--corners",
        "pinned",
        "--relax-proximity",
        "false",
        "--boundary-tolerance",
        "0.0005",
    ];
    let (out, j) = optimize_remesh(&input, &args, dir.path());
    eprintln!("{j:#}");
    check_consistent(&out, &j);
    let d = f(&j["coverage"], &["diagonal"]);
    let drift = f(&j, &["boundary_loop_drift", "0"]);
    assert!(drift > 5e-4 * d, "{j}");
    assert_eq!(out.status.code(), Some(3));
    let ob = j["obstructions"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["kind"] == "boundary drift")
        .unwrap_or_else(|| panic!("{j}"));
    assert!((f(ob, &["value"]) - drift / d).abs() < 1e-12, "{ob}");
    let mut with = args.to_vec();
    with.push("--allow-inexact");
    let (out, _) = optimize_remesh(&input, &with, dir.path());
    assert!(out.status.success());
}
