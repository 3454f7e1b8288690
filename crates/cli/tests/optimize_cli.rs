//! `cpmesh optimize` through the real binary: bad input gets a clear error naming the
//! file, line or element (numbered as the file numbers it: OBJ from 1) and what was
//! expected, a non-zero exit, and no output file.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn cpmesh(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cpmesh"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("cpmesh runs")
}

/// Run `cpmesh optimize IN -o out.obj` on `contents`; assert failure, no output file, and
/// that stderr contains every fragment.
fn assert_rejected(name: &str, contents: &str, fragments: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join(name), contents).unwrap();
    let out = cpmesh(&["optimize", name, "-o", "out.obj", "--quiet"], dir.path());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "{name}: expected failure, stderr: {stderr}"
    );
    for f in fragments {
        assert!(stderr.contains(f), "{name}: stderr lacks {f:?}:\n{stderr}");
    }
    let left: Vec<PathBuf> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| !p.ends_with(name))
        .collect();
    assert!(left.is_empty(), "{name}: files left behind: {left:?}");
}

const SQUARE_VERTS: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

#[test]
fn index_out_of_range() {
    assert_rejected(
        "bad.obj",
        &format!("{SQUARE_VERTS}f 1 2 3\nf 1 3 9\n"),
        &["bad.obj:6", "refers to vertex 9", "4 vertices"],
    );
}

#[test]
fn non_finite_coordinate() {
    assert_rejected(
        "nan.obj",
        "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n",
        &["nan.obj:2", "vertex 2", "non-finite", "expected finite"],
    );
}

#[test]
fn degenerate_face() {
    assert_rejected(
        "flat.obj",
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n",
        &["flat.obj:5", "face 1 is degenerate"],
    );
}

#[test]
fn non_manifold_edge() {
    let s = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n";
    assert_rejected(
        "fin.obj",
        s,
        &["fin.obj", "non-manifold edge (1, 2)", "expected at most 2"],
    );
}

#[test]
fn non_manifold_vertex() {
    // Two triangles touching at vertex 0 only: two fans.
    let s = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv -1 0 0\nv -1 -1 0\nf 1 2 3\nf 1 4 5\n";
    assert_rejected(
        "bowtie.obj",
        s,
        &["bowtie.obj", "non-manifold vertex 1", "expected one"],
    );
}

#[test]
fn inconsistent_orientation() {
    assert_rejected(
        "flip.obj",
        &format!("{SQUARE_VERTS}f 1 2 3\nf 1 4 3\n"),
        &["flip.obj", "inconsistent orientation", "faces 1 and 2"],
    );
}

#[test]
fn parse_error() {
    assert_rejected(
        "junk.obj",
        "v 0 0 0\nv 1 zero 0\n",
        &["junk.obj:2", "expected"],
    );
}

#[test]
fn non_triangle_face() {
    assert_rejected(
        "quad.obj",
        &format!("{SQUARE_VERTS}f 1 2 3 4\n"),
        &[
            "quad.obj",
            "face 1 has 4 vertices",
            "triangle",
            "--triangulate",
        ],
    );
    // The number is the file's own (OBJ counts from 1): the quad is the file's face 2.
    assert_rejected(
        "tri_quad.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nf 1 2 3\nf 2 4 5 3\n",
        &["tri_quad.obj", "face 2 has 4 vertices"],
    );
}

#[test]
fn bad_options_are_rejected_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("ok.obj"),
        format!("{SQUARE_VERTS}f 1 2 3\nf 1 3 4\n"),
    )
    .unwrap();
    for (args, fragment) in [
        (
            vec!["optimize", "ok.obj", "-o", "out.obj", "--weights", "1,x,1"],
            "\"x\" is not a number",
        ),
        (
            vec!["optimize", "ok.obj", "-o", "out.obj", "--weights", "1,1"],
            "three numbers",
        ),
        (
            vec!["optimize", "ok.obj", "-o", "out.obj", "--weights", "1,-1,1"],
            "λ2",
        ),
        (
            vec!["optimize", "ok.obj", "-o", "out.obj", "--energy", "xx"],
            "invalid value 'xx'",
        ),
        // Flags made from the `cp.optimize` option list are checked like config values.
        (
            vec![
                "optimize",
                "ok.obj",
                "-o",
                "out.obj",
                "--max-iterations",
                "0",
            ],
            "value 0 is below the minimum 1",
        ),
        (
            vec![
                "optimize",
                "ok.obj",
                "-o",
                "out.obj",
                "--ordering",
                "nested",
            ],
            "expected one of `auto`, `nested_dissection`, `amd`",
        ),
        (
            vec![
                "optimize",
                "ok.obj",
                "-o",
                "out.obj",
                "--weights",
                "1,1,1",
                "--weight-cp",
                "2",
            ],
            "--weights and --weight-cp both set a weight",
        ),
        (vec!["optimize", "ok.obj"], "-o OUTPUT.obj is required"),
        (
            vec!["optimize", "ok.obj", "-o", "out.stl"],
            "must be an .obj file",
        ),
        (
            vec!["optimize", "missing.obj", "-o", "out.obj"],
            "missing.obj",
        ),
    ] {
        let out = cpmesh(&args, dir.path());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(
            stderr.contains(fragment),
            "{args:?}: stderr lacks {fragment:?}: {stderr}"
        );
        assert!(!dir.path().join("out.obj").exists() && !dir.path().join("out.stl").exists());
    }
}

/// Unreferenced vertices are a warning, then dropped; the output keeps the input's vertex
/// order and faces otherwise.
#[test]
fn unreferenced_vertices_are_dropped_with_a_warning_and_order_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    // A small hexagonal fan (a disk) plus one stray vertex (index 7, 1-based 8).
    let mut s = String::from("v 0 0 0\n");
    for k in 0..6 {
        let a = std::f64::consts::PI / 3.0 * k as f64;
        s += &format!("v {} {} 0\n", 3.0 * a.cos(), 3.0 * a.sin() + 0.1 * k as f64);
    }
    s += "v 9 9 9\n";
    for k in 0..6 {
        s += &format!("f 1 {} {}\n", 2 + k, 2 + (k + 1) % 6);
    }
    std::fs::write(dir.path().join("fan.obj"), &s).unwrap();
    // Six faces cannot follow the hexagon's corners as an exact CP mesh (the verdict
    // says so, exit 3); this test is about the vertices, so the result is accepted.
    let out = cpmesh(
        &[
            "optimize",
            "fan.obj",
            "-o",
            "out.obj",
            "--json",
            "--allow-inexact",
        ],
        dir.path(),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning") && stderr.contains("unreferenced"),
        "{stderr}"
    );
    let written = std::fs::read_to_string(dir.path().join("out.obj")).unwrap();
    let faces: Vec<&str> = written.lines().filter(|l| l.starts_with("f ")).collect();
    let expected: Vec<String> = (0..6)
        .map(|k| format!("f 1 {} {}", 2 + k, 2 + (k + 1) % 6))
        .collect();
    assert_eq!(faces, expected);
    assert_eq!(written.lines().filter(|l| l.starts_with("v ")).count(), 7);
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "n_variables",
        "iterations",
        "converged",
        "seconds",
        "delta_bp",
        "delta_prox",
        "delta_prox_boundary",
        "time_split",
    ] {
        assert!(j.get(key).is_some(), "json lacks {key}");
    }
}

/// The README's demo: no input file, a JSON summary, an exact CP mesh.
#[test]
fn demo_converges_and_reports_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = cpmesh(&["optimize", "--json"], dir.path());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["converged"], true, "{j}");
    assert!(j["delta_bp"].as_f64().unwrap() <= 1e-12);
    assert!(j["delta_prox"].as_f64().unwrap() <= 1e-10);
    assert!(j["time_split"]["numeric"].as_f64().is_some());
    assert!(dir.path().join("cp-demo.obj").exists());
}

/// A result that is not an exact CP mesh (the demo stopped after one iteration) exits
/// with the documented code 3, still writing the best mesh and its summary; with
/// `--allow-inexact` it exits 0.
#[test]
fn an_inexact_result_exits_3_and_still_writes_the_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let out = cpmesh(&["optimize", "--json", "--max-iterations", "1"], dir.path());
    assert_eq!(
        out.status.code(),
        Some(i32::from(cpmesh::INEXACT_EXIT_CODE)),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(cpmesh::INEXACT_EXIT_CODE, 3, "the README documents 3");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("not an exact CP mesh"), "{stderr}");
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["converged"], false, "{j}");
    assert_eq!(j["exact"], false, "{j}");
    assert!(
        j["obstructions"].as_array().is_some_and(|o| !o.is_empty()),
        "an inexact result names its obstruction: {j}"
    );
    assert!(j["boundary_drift"].as_f64().is_some());
    assert!(dir.path().join("cp-demo.obj").exists());
    let out = cpmesh(
        &[
            "optimize",
            "--quiet",
            "--max-iterations",
            "1",
            "--allow-inexact",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("NOT an exact CP mesh") && stdout.contains("boundary drift"),
        "{stdout}"
    );
}

/// A mesh optimized against the reference surface of another object: a clear error
/// before solving (it used to report converged after 0 iterations, δ_bp 0, smallest angle
/// 180°), non-zero exit, nothing written.
#[test]
fn a_reference_of_another_object_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("square.obj"),
        format!("{SQUARE_VERTS}f 1 2 3\nf 1 3 4\n"),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("far.obj"),
        "v 100 0 0\nv 101 0 0\nv 101 1 0\nv 100 1 0\nf 1 2 3\nf 1 3 4\n",
    )
    .unwrap();
    let out = cpmesh(
        &[
            "optimize",
            "square.obj",
            "--reference",
            "far.obj",
            "-o",
            "out.obj",
            "--quiet",
        ],
        dir.path(),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("far from its reference surface") && stderr.contains("vertex"),
        "{stderr}"
    );
    assert!(!dir.path().join("out.obj").exists());
}

#[test]
fn triangulate_fan_splits_polygons() {
    // A 3 × 3 grid of unit quads: with --triangulate each becomes two triangles.
    let mut obj = String::new();
    for j in 0..4 {
        for i in 0..4 {
            obj += &format!("v {i} {j} 0\n");
        }
    }
    for j in 0..3 {
        for i in 0..3 {
            let v = 1 + i + 4 * j;
            obj += &format!("f {} {} {} {}\n", v, v + 1, v + 5, v + 4);
        }
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("grid.obj"), &obj).unwrap();
    let out = cpmesh(
        &[
            "optimize",
            "grid.obj",
            "-o",
            "out.obj",
            "--triangulate",
            "--allow-inexact",
            "--json",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["n_faces"], 18, "{j}");
    assert!(dir.path().join("out.obj").is_file());
}

/// The factor's size is known from the symbolic factorization; a cap below it stops the
/// solve before the factor is allocated, with exit 2 (the input is too large for what
/// the user allowed), the bytes needed and the option to raise, and no output. The
/// demo patch (2 355 free unknowns) needs about 1 MB: a cap of 10 kB is far below it,
/// and the same solve without the cap succeeds (so the refusal is the cap's doing).
#[test]
fn a_factor_above_the_memory_cap_is_refused_before_it_is_allocated() {
    let dir = tempfile::tempdir().unwrap();
    let out = cpmesh(
        &[
            "optimize",
            "-o",
            "out.obj",
            "--quiet",
            "--max-factor-memory",
            "10000",
        ],
        dir.path(),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    for f in [
        "Cholesky factor of",
        "needs about",
        "above the cap of 9.8 KiB",
        "nothing was allocated",
        "max_factor_memory",
    ] {
        assert!(stderr.contains(f), "stderr lacks {f:?}:\n{stderr}");
    }
    assert!(!dir.path().join("out.obj").exists());
    let ok = cpmesh(&["optimize", "-o", "out.obj", "--quiet"], dir.path());
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
}
