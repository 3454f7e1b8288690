//! `cp.almost_rhombic` in a pipeline: the files it writes agree with its numbers, and
//! bad input (a triangle mesh, a quad mesh with a triangle, a result that is not exact)
//! stops the run with a message naming the mesh, the face and what was expected, and
//! leaves no output folder behind.

use cpmesh_pipeline::{Pipeline, Registry, RunOptions, RunReport, run};
use glam::DVec3;
use std::path::Path;

fn registry() -> Registry {
    let mut r = Registry::new();
    cpmesh_plugin_init::register(&mut r);
    cpmesh_plugin_rhombic::register(&mut r);
    r
}

/// Runs `stages` (TOML `[[stage]]` tables) in `dir` with output folder `dir/out`.
fn run_in(dir: &Path, stages: &str) -> Result<RunReport, String> {
    let cfg = dir.join("p.toml");
    std::fs::write(
        &cfg,
        format!("[project]\nunits = \"mm\"\noutput = \"out\"\n{stages}"),
    )
    .unwrap();
    let resolved = Pipeline::parse_file(&cfg)
        .map_err(|d| d.to_string())?
        .resolve(&registry())
        .map_err(|d| d.to_string())?;
    let opts = RunOptions {
        quiet: true,
        ..Default::default()
    };
    run(&resolved, &opts).map_err(|e| {
        format!(
            "{e}: {:?}",
            std::error::Error::source(&e).map(|s| s.to_string())
        )
    })
}

const PATCH: &str = "[[stage]]\nrun = \"mesh.patch\"\nid = \"patch\"\noptions = { surface = \"saddle\", domain = \"rectangle\", connectivity = \"quad\", resolution = 3, perturbation = 0.05 }\n";
const RHOMBIC: &str = "[[stage]]\nrun = \"cp.almost_rhombic\"\nid = \"rhombic\"\n";

/// A 2 × 1 grid of quads (file vertices 1..6) and, optionally, a triangle on top.
fn obj(with_triangle: bool) -> String {
    let mut s = String::from(
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\nv 1 2 0\nf 1 2 5 4\nf 2 3 6 5\n",
    );
    if with_triangle {
        s.push_str("f 4 5 7\n");
    }
    s
}

#[test]
fn files_hold_touching_spheres_and_circles() {
    let dir = tempfile::tempdir().unwrap();
    let rep = run_in(dir.path(), &format!("{PATCH}{RHOMBIC}")).unwrap();
    assert_eq!(
        rep.metric("rhombic", "exact"),
        Some(&serde_json::json!(true))
    );
    let out = dir.path().join("out");
    // Positions and radii from the files (written as shortest round-trip decimals):
    // the spheres touch on every edge of the quads of rhombic_mesh.obj to 1e-12.
    let mesh = cpmesh_mesh::read_mesh(&out.join("rhombic_mesh.obj"))
        .unwrap()
        .mesh;
    let csv = std::fs::read_to_string(out.join("spheres.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("id,x_mm,y_mm,z_mm,radius_mm"));
    let rows: Vec<(String, DVec3, f64)> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let n = |k: usize| f[k].parse::<f64>().unwrap();
            (f[0].to_string(), DVec3::new(n(1), n(2), n(3)), n(4))
        })
        .collect();
    assert_eq!(rows.len(), mesh.positions.len());
    assert_eq!(rows[0].0, "S01");
    let mut worst = 0.0f64;
    for face in &mesh.faces {
        assert_eq!(face.len(), 4);
        for k in 0..4 {
            let (a, b) = (face[k] as usize, face[(k + 1) % 4] as usize);
            assert_eq!(rows[a].1, mesh.positions[a]);
            let l = (rows[a].1 - rows[b].1).length();
            worst = worst.max((rows[a].2 + rows[b].2 - l).abs() / l);
        }
    }
    assert!(worst <= 1e-12, "touching from the files: {worst:e}");
    // One circle per quad, and the hybrid mesh: a circular quad per quad, triangles.
    let circles = std::fs::read_to_string(out.join("circles.csv")).unwrap();
    assert_eq!(circles.lines().count(), 1 + mesh.faces.len());
    let hybrid = std::fs::read_to_string(out.join("hybrid.obj")).unwrap();
    let quads = hybrid
        .lines()
        .filter(|l| l.starts_with("f ") && l.split(' ').count() == 5);
    assert_eq!(quads.count(), mesh.faces.len());
    for f in ["contacts.csv", "circles.obj", "almost_rhombic_3d.dxf"] {
        assert!(out.join(f).is_file(), "{f}");
    }
}

#[test]
fn a_triangle_mesh_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("tri.obj"),
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n",
    )
    .unwrap();
    let err = run_in(
        dir.path(),
        &format!("[[stage]]\nrun = \"mesh.load\"\noptions = {{ path = \"tri.obj\" }}\n{RHOMBIC}"),
    )
    .unwrap_err();
    for want in [
        "cp.almost_rhombic",
        "tri.obj",
        "is a triangle mesh",
        "face 1 has 3 vertices",
        "keep_polygons",
    ] {
        assert!(err.contains(want), "missing `{want}` in: {err}");
    }
    assert!(!dir.path().join("out").exists(), "a failed run left files");
    // A triangulated patch too.
    let err = run_in(
        dir.path(),
        &format!("[[stage]]\nrun = \"mesh.patch\"\noptions = {{ resolution = 2 }}\n{RHOMBIC}"),
    )
    .unwrap_err();
    assert!(
        err.contains("is a triangle mesh") && err.contains("connectivity = \"quad\""),
        "{err}"
    );
}

#[test]
fn a_triangle_among_quads_is_named_as_the_file_numbers_it() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("mixed.obj"), obj(true)).unwrap();
    let load = "[[stage]]\nrun = \"mesh.load\"\noptions = { path = \"mixed.obj\", keep_polygons = true }\n";
    let err = run_in(dir.path(), &format!("{load}{RHOMBIC}")).unwrap_err();
    // OBJ counts faces from 1: the triangle is the file's third face.
    for want in [
        "mixed.obj",
        "face 3 has 3 vertices",
        "1 of 3 faces are not quads",
        "needs every face to be a quad",
    ] {
        assert!(err.contains(want), "missing `{want}` in: {err}");
    }
    assert!(!dir.path().join("out").exists());
    // OFF counts from 0: the same triangle is face 2.
    let off = "OFF\n7 3 0\n0 0 0\n1 0 0\n2 0 0\n0 1 0\n1 1 0\n2 1 0\n1 2 0\n4 0 1 4 3\n4 1 2 5 4\n3 3 4 6\n";
    std::fs::write(dir.path().join("mixed.off"), off).unwrap();
    let load = "[[stage]]\nrun = \"mesh.load\"\noptions = { path = \"mixed.off\", keep_polygons = true }\n";
    let err = run_in(dir.path(), &format!("{load}{RHOMBIC}")).unwrap_err();
    assert!(
        err.contains("mixed.off") && err.contains("face 2 has 3 vertices"),
        "{err}"
    );
    // PLY counts from 0 too.
    let ply = "ply\nformat ascii 1.0\nelement vertex 7\nproperty double x\nproperty double y\nproperty double z\nelement face 3\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n2 0 0\n0 1 0\n1 1 0\n2 1 0\n1 2 0\n4 0 1 4 3\n4 1 2 5 4\n3 3 4 6\n";
    std::fs::write(dir.path().join("mixed.ply"), ply).unwrap();
    let load = "[[stage]]\nrun = \"mesh.load\"\noptions = { path = \"mixed.ply\", keep_polygons = true }\n";
    let err = run_in(dir.path(), &format!("{load}{RHOMBIC}")).unwrap_err();
    assert!(
        err.contains("mixed.ply") && err.contains("face 2 has 3 vertices"),
        "{err}"
    );
    // Without keep_polygons, mesh.load itself refuses the polygons and says how to keep them.
    let load = "[[stage]]\nrun = \"mesh.load\"\noptions = { path = \"mixed.obj\" }\n";
    let err = run_in(dir.path(), &format!("{load}{RHOMBIC}")).unwrap_err();
    assert!(err.contains("keep_polygons = true"), "{err}");
}

#[test]
fn an_inexact_result_stops_the_run_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    // One Gauss-Newton step from a perturbed start cannot reach 1e-12.
    let stage = "[[stage]]\nrun = \"cp.almost_rhombic\"\nid = \"rhombic\"\noptions = { max_iterations = 1, beauty_weight = 0.0 }\n";
    let err = run_in(dir.path(), &format!("{PATCH}{stage}")).unwrap_err();
    for want in [
        "cp.almost_rhombic",
        "no exact almost-rhombic mesh",
        "sphere touching",
        "allow_inexact = true",
        "nothing is written",
    ] {
        assert!(err.contains(want), "missing `{want}` in: {err}");
    }
    assert!(!dir.path().join("out").exists());
    let stage = "[[stage]]\nrun = \"cp.almost_rhombic\"\nid = \"rhombic\"\noptions = { max_iterations = 1, beauty_weight = 0.0, allow_inexact = true }\n";
    let rep = run_in(dir.path(), &format!("{PATCH}{stage}")).unwrap();
    assert_eq!(
        rep.metric("rhombic", "exact"),
        Some(&serde_json::json!(false))
    );
    let touching = rep
        .metric("rhombic", "sphere_touching")
        .and_then(|v| v.as_f64())
        .unwrap();
    assert!(touching > 1e-12, "{touching:e}");
    assert!(dir.path().join("out/spheres.csv").is_file());
}

/// A quad OBJ loaded with keep_polygons (Φ: the file's own fan triangulation, so the
/// projections are onto a mesh surface) reaches the same bars as the analytic patches.
#[test]
fn a_loaded_quad_obj_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let o = cpmesh_plugin_init::PatchOptions {
        surface: "bump".into(),
        amplitude: 9.0,
        width: 16.0,
        curvature: 0.02,
        wavelength: 8.0,
        domain: "rectangle".into(),
        size: 24.0,
        aspect: 1.0,
        connectivity: "quad".into(),
        resolution: 3,
        perturbation: 0.05,
        seed: 5,
        write_obj: false,
    };
    let (mesh, _) = cpmesh_plugin_init::make_patch(&o);
    let quads = cpmesh_plugin_init::patch_quads(&o).unwrap();
    let poly =
        cpmesh_mesh::PolyMesh::new(mesh.positions, quads.iter().map(|q| q.to_vec()).collect());
    cpmesh_mesh::write_mesh(&dir.path().join("quads.obj"), &poly).unwrap();
    let load = "[[stage]]\nrun = \"mesh.load\"\noptions = { path = \"quads.obj\", keep_polygons = true }\n";
    let rep = run_in(dir.path(), &format!("{load}{RHOMBIC}")).unwrap();
    let m = |k: &str| rep.metric("rhombic", k).and_then(|v| v.as_f64()).unwrap();
    assert_eq!(
        rep.metric("rhombic", "exact"),
        Some(&serde_json::json!(true))
    );
    for k in ["quad_condition", "sphere_touching", "contact_concyclicity"] {
        assert!(m(k) <= 1e-12, "{k} = {:e}", m(k));
    }
    assert_eq!(m("n_quads"), quads.len() as f64);
}
