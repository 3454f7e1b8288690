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
        v = &v[*p];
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
/// outer`), nothing holds it at the tube's end; whatever the solve makes of it, the
/// verdict must agree with the coverage it measured: if Φ → result grew by more than the
/// margin over the start's, exit 3 with the obstruction "coverage".
#[test]
fn a_tube_with_a_free_loop_is_judged_by_its_coverage() {
    let dir = tempfile::tempdir().unwrap();
    let input = tube(dir.path());
    let (out, j) = optimize_remesh(&input, &["--boundary-loops", "outer"], dir.path());
    eprintln!("{}", String::from_utf8_lossy(&out.stderr));
    eprintln!("{j:#}");
    check_consistent(&out, &j);
    let c = &j["coverage"];
    let d = f(c, &["diagonal"]);
    let lost = f(c, &["result", "phi_to_mesh"]) - f(c, &["start", "phi_to_mesh"]);
    let has = kinds(&j).contains(&"coverage".to_string());
    assert_eq!(has, lost > 0.0025 * d, "{j}");
    // One loop of ∂Φ is kept (the longer; both have the same length, so either), the
    // other is free, and the summary says which.
    let kept: Vec<bool> = c["loop_kept"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_bool().unwrap())
        .collect();
    assert_eq!(kept.iter().filter(|k| **k).count(), 1, "{c}");
}

/// With both loops kept on ∂Φ the tube's connectivity must fit its modulus; where the
/// solve pulls a loop off ∂Φ for exactness, the drift beyond boundary_tolerance is a
/// failure named with the loop's number and drift.
#[test]
fn a_tube_with_both_loops_kept_reports_each_loops_drift() {
    let dir = tempfile::tempdir().unwrap();
    let input = tube(dir.path());
    let (out, j) = optimize_remesh(&input, &["--boundary-loops", "all"], dir.path());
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
    let drifted = drifts.iter().any(|x| *x > 1e-3 * d);
    assert_eq!(
        drifted,
        kinds(&j).contains(&"boundary drift".to_string()),
        "{j}"
    );
}

/// A drifted loop, forced: a tolerance of 0 on the boundary of a roof whose boundary the
/// solve relaxes fails with "boundary drift" and exit 3 unless the drift is 0; with
/// `--allow-inexact` the same result exits 0.
#[test]
fn a_drifted_loop_beyond_its_tolerance_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let input = roof(dir.path());
    let (out, j) = optimize_remesh(&input, &["--boundary-tolerance", "0"], dir.path());
    eprintln!("{j:#}");
    check_consistent(&out, &j);
    let drift = f(&j, &["boundary_loop_drift", "0"]);
    assert_eq!(
        drift > 0.0,
        kinds(&j).contains(&"boundary drift".to_string()),
        "{j}"
    );
    if drift > 0.0 {
        assert_eq!(out.status.code(), Some(3));
        let (out, _) = optimize_remesh(
            &input,
            &["--boundary-tolerance", "0", "--allow-inexact"],
            dir.path(),
        );
        assert!(out.status.success());
    }
}

/// The roof over a rectangle with the defaults: exact and a success, or exit 3 with the
/// failures named; either way its numbers are in the summary.
#[test]
fn the_roof_over_a_rectangle_reports_its_edge() {
    let dir = tempfile::tempdir().unwrap();
    let input = roof(dir.path());
    let (out, j) = optimize_remesh(&input, &[], dir.path());
    eprintln!("{j:#}");
    check_consistent(&out, &j);
    let c = &j["coverage"];
    let d = f(c, &["diagonal"]);
    let edge = f(c, &["result", "loop_to_boundary", "0"]);
    assert_eq!(
        edge > 0.005 * d,
        kinds(&j).contains(&"boundary coverage".to_string()),
        "{j}"
    );
    let knife = f(c, &["knife_edge_faces"]) > 0.0 && f(c, &["start_knife_edge_faces"]) == 0.0;
    assert_eq!(knife, kinds(&j).contains(&"knife edges".to_string()), "{j}");
}
