//! Annuli with both loops on ∂Φ (issue 27, item 2): `cpmesh optimize --remesh` on a tube
//! lays the annulus lattice (its connectivity fitted to Φ's conformal modulus) and keeps
//! both loops on ∂Φ by default, and the result is a success: both loops within 0.1 % of
//! the diagonal of ∂Φ (`boundary_tolerance`) and every sample of Φ within 0.5 % of the
//! result (the target). An annulus the lattice does not fit stays judged as
//! before (exit 3, named).

use cpmesh_mesh::{PolyMesh, TriMesh, write_mesh};
use cpmesh_surface::building::open_tube;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `cpmesh optimize INPUT -o cp.obj --remesh EXTRA --json --quiet` in `dir`.
fn optimize_remesh(input: &Path, extra: &[&str], dir: &Path) -> (Output, serde_json::Value) {
    let mut args = vec![
        "optimize",
        input.to_str().unwrap(),
        "-o",
        "cp.obj",
        "--remesh",
    ];
    args.extend_from_slice(extra);
    args.extend(["--json", "--quiet"]);
    let out = Command::new(env!("CARGO_BIN_EXE_cpmesh"))
        .args(&args)
        .current_dir(dir)
        .output()
        .expect("cpmesh runs");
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

fn f(j: &serde_json::Value, path: &[&str]) -> f64 {
    let mut v = j;
    for p in path {
        v = match p.parse::<usize>() {
            Ok(k) => &v[k],
            Err(_) => &v[*p],
        };
    }
    v.as_f64().unwrap_or_else(|| panic!("{path:?} in {j}"))
}

/// The targets on a tube, from the summary: a success with exit 0 (no
/// allow_inexact), both loops kept and within 0.1 % of the diagonal of ∂Φ, Φ and each
/// loop of ∂Φ within 0.5 % of the result; the remesh was the lattice, whose mismatch is
/// below `lattice_bound` where the isotropic remesh's was above 2 %.
fn assert_tube_targets(out: &Output, j: &serde_json::Value, lattice_bound: f64) {
    assert_eq!(out.status.code(), Some(0), "{j}");
    assert!(
        j["exact"].as_bool().unwrap() && j["success"].as_bool().unwrap(),
        "{j}"
    );
    let c = &j["coverage"];
    let d = f(c, &["diagonal"]);
    assert_eq!(
        j["boundary_loop_kept"],
        serde_json::json!([true, true]),
        "{j}"
    );
    for k in ["0", "1"] {
        assert!(f(j, &["boundary_loop_drift", k]) < 1e-3 * d, "{j}");
        assert!(f(c, &["result", "loop_to_boundary", k]) < 5e-3 * d, "{c}");
    }
    assert!(f(c, &["result", "phi_to_mesh"]) < 5e-3 * d, "{c}");
    let a = &j["remesh"]["annulus"];
    assert_eq!(a["lattice"], true, "{a}");
    assert!(f(a, &["isotropic_mismatch"]).abs() > 0.02, "{a}");
    assert!(f(a, &["lattice_mismatch"]).abs() < lattice_bound, "{a}");
    // The solver's report measures the same start: its mismatch is the lattice's.
    let m = &j["modulus"];
    assert!(
        (f(m, &["mismatch"]) - f(a, &["lattice_mismatch"])).abs() < 1e-9,
        "{m} {a}"
    );
}

/// The tube of the boundaries tests (radius 1, height 3, 48 × 28). Measured: the lattice
/// of 47 × 26 (+0.14 % against the isotropic remesh's +5.71 %), exact, both loops
/// 0.05 % of the diagonal off ∂Φ: what the remaining mismatch needs (0.14 % of the
/// height 3, shared by the two ends, over the diagonal 4.12). The bound on the lattice's
/// mismatch is what the integers near 2 688 faces allow (0.15 %, see the remesh tests).
#[test]
fn a_tube_keeps_both_loops_on_its_boundary_and_succeeds() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_obj(dir.path(), "tube.obj", open_tube(1.0, 3.0, 48, 28));
    let (out, j) = optimize_remesh(&input, &[], dir.path());
    eprintln!("{j:#}");
    assert_tube_targets(&out, &j, 0.002);
}

/// A CFD-like tube: radius 0.1, height 0.2, 28 800 faces of three to one (120 rings of
/// 120 segments), remeshed at 6 000 faces to keep the test short. The lattice fits far
/// closer at this size (many segment counts in reach): measured within 0.02 %, the
/// loops 0.01 % off ∂Φ.
#[test]
fn a_cfd_tube_keeps_both_loops_on_its_boundary_and_succeeds() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_obj(dir.path(), "cfd.obj", open_tube(0.1, 0.2, 120, 120));
    let (out, j) = optimize_remesh(&input, &["--remesh-faces", "6000"], dir.path());
    eprintln!("{j:#}");
    assert_tube_targets(&out, &j, 1e-3);
}

/// The third-party annulus (a blob with two small holes of 3 and 4 edges): Φ's
/// conformal factor is far from uniform there and the lattice has faces below 15°, so
/// the isotropic remesh stays (the summary says why) and the result, which cannot keep
/// both loops on ∂Φ with its +12 % mismatch, exits 3 with the drifts named.
#[test]
fn an_annulus_the_lattice_does_not_fit_stays_judged() {
    let Some(meshes) = cpmesh_mesh::test_meshes::third_party_meshes_or_skip("object.stl.gz") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (out, j) = optimize_remesh(&meshes.join("object.stl.gz"), &[], dir.path());
    eprintln!("{j:#}");
    let a = &j["remesh"]["annulus"];
    assert_eq!(a["lattice"], false, "{a}");
    assert!(a["reason"].as_str().unwrap().contains("below 15°"), "{a}");
    assert!(f(a, &["isotropic_mismatch"]) > 0.1, "{a}");
    assert_eq!(out.status.code(), Some(3), "{j}");
    assert_eq!(j["success"], false, "{j}");
    let kinds: Vec<&str> = j["obstructions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o["kind"].as_str().unwrap())
        .collect();
    assert!(kinds.contains(&"boundary drift"), "{kinds:?}");
}
