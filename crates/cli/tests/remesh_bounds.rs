//! `cpmesh remesh` on tiny inputs with extreme coordinates or targets finishes at once
//! or refuses with a message naming what to change; before the bounds, each of these
//! ran for minutes or grew to gigabytes (issue 29).

use std::path::Path;
use std::process::{Command, Output};
use std::time::Instant;

/// How long one of these may take. They finish in milliseconds in a release build
/// (docs/notes/hardening-bounds.md has the times); the margin is for a loaded CI
/// machine and the test profile, while an unbounded loop took minutes.
const SECONDS: f64 = 5.0;

fn cpmesh(args: &[&str], dir: &Path) -> (Output, f64) {
    let t = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_cpmesh"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("cpmesh runs");
    (out, t.elapsed().as_secs_f64())
}

/// The flat 3 × 3 vertex grid (8 faces) on [0, 2]², as OBJ, with `f` applied to each
/// vertex (row-major, the centre is vertex 4).
fn grid(f: impl Fn(usize, [f64; 3]) -> [f64; 3]) -> String {
    let mut s = String::new();
    for j in 0..3 {
        for i in 0..3 {
            let [x, y, z] = f(3 * j + i, [i as f64, j as f64, 0.0]);
            s += &format!("v {x:e} {y:e} {z:e}\n");
        }
    }
    for j in 0..2 {
        for i in 0..2 {
            let a = 3 * j + i + 1;
            s += &format!("f {a} {} {}\nf {a} {} {}\n", a + 1, a + 4, a + 4, a + 3);
        }
    }
    s
}

/// Runs `cpmesh remesh in.obj -o out.obj EXTRA`; returns (success, stderr, seconds).
fn remesh(obj: &str, extra: &[&str]) -> (bool, String, f64, bool) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("in.obj"), obj).unwrap();
    let mut args = vec!["remesh", "in.obj", "-o", "out.obj"];
    args.extend_from_slice(extra);
    let (out, secs) = cpmesh(&args, dir.path());
    let written = dir.path().join("out.obj").exists();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        secs,
        written,
    )
}

#[test]
fn a_grid_scaled_by_1e78_remeshes_like_the_unit_grid() {
    let (ok, stderr, secs, written) = remesh(&grid(|_, p| p.map(|c| c * 1e78)), &[]);
    assert!(ok && written, "{stderr}");
    assert!(secs < SECONDS, "{secs:.2} s");
    // The remesher works on it scaled by a power of two: the same faces as the unit
    // grid, at 1e78.
    let dir = tempfile::tempdir().unwrap();
    for (name, scale) in [("unit", 1.0), ("big", 1e78)] {
        std::fs::write(
            dir.path().join(format!("{name}.obj")),
            grid(|_, p| p.map(|c| c * scale)),
        )
        .unwrap();
        let (out, _) = cpmesh(
            &[
                "remesh",
                &format!("{name}.obj"),
                "-o",
                &format!("{name}-out.obj"),
            ],
            dir.path(),
        );
        assert!(out.status.success());
    }
    let faces = |name: &str| {
        let m = cpmesh_mesh::read_mesh(&dir.path().join(name)).unwrap().mesh;
        (m.n_faces(), m.positions)
    };
    let (unit_faces, unit_pos) = faces("unit-out.obj");
    let (big_faces, big_pos) = faces("big-out.obj");
    assert_eq!(unit_faces, big_faces);
    for (u, b) in unit_pos.iter().zip(&big_pos) {
        assert!((*u * 1e78 - *b).length() <= 1e-9 * 1e78, "{u} vs {b}");
    }
}

#[test]
fn a_vertex_at_1e308_is_refused_as_too_large() {
    let (ok, stderr, secs, written) = remesh(
        &grid(|v, p| if v == 8 { [1e308, 1e308, 0.0] } else { p }),
        &[],
    );
    assert!(!ok && !written, "{stderr}");
    assert!(secs < SECONDS, "{secs:.2} s");
    assert!(
        stderr.contains("coordinates too large (area overflows f64"),
        "{stderr}"
    );
}

#[test]
fn a_spike_of_1e4_and_1e5_finishes_or_is_refused() {
    for z in [1e4, 1e5] {
        let (ok, stderr, secs, _) =
            remesh(&grid(|v, p| if v == 4 { [p[0], p[1], z] } else { p }), &[]);
        assert!(secs < SECONDS, "z = {z}: {secs:.2} s; {stderr}");
        // A needle 1e4 to 1e5 long on a base 2 wide has no isotropic remesh of 8
        // faces: the remesher says so (exit 3, a degenerate result) rather than spin.
        if !ok {
            assert!(
                stderr.contains("error: the remesh is degenerate"),
                "z = {z}: {stderr}"
            );
        }
    }
}

#[test]
fn an_edge_length_of_1e_9_is_refused_before_any_work() {
    let (ok, stderr, secs, written) = remesh(&grid(|_, p| p), &["--edge-length", "1e-9"]);
    assert!(!ok && !written, "{stderr}");
    assert!(secs < SECONDS, "{secs:.2} s");
    // 4 / (√3/4 · 1e-18) ≈ 9.2e18 faces asked for.
    assert!(stderr.contains("about 9.238e18 faces"), "{stderr}");
    assert!(stderr.contains("--max-faces"), "{stderr}");
    // Raising the cap is how to ask for it anyway: the refusal names the flag that
    // works, and a cap above the estimate lets a modest target through.
    // (Edge 0.1 on the area 4: about 924 faces.)
    let (ok, stderr, _, _) = remesh(
        &grid(|_, p| p),
        &["--edge-length", "0.1", "--max-faces", "2000"],
    );
    assert!(ok, "{stderr}");
    let (ok, stderr, _, _) = remesh(
        &grid(|_, p| p),
        &["--edge-length", "0.1", "--max-faces", "500"],
    );
    assert!(
        !ok && stderr.contains("above the cap of 500 faces"),
        "{stderr}"
    );
}
