//! `pattern.contacts` in a pipeline: files, metrics and the refusals of bad input.

use std::path::Path;
use std::process::Command;
use std::sync::Arc;

use cpmesh_circles::fixtures::{TestSurface, cp_mesh};
use cpmesh_cp::{CpGeometry, CpMesh};
use cpmesh_pipeline::{ArtifactKind, Pipeline, Registry, RunOptions, SlotSpec, Source, run};
use glam::DVec3;

const CP_SLOT: &[SlotSpec] = &[SlotSpec::required("cp", ArtifactKind::CpMesh, "cp")];

/// `cp` with vertex 0 moved by 1 % of an edge: its geometry recomputed, δ_bp set to what
/// the move makes it (about 1e-2 on that vertex's edges).
fn inexact(cp: &CpMesh) -> CpMesh {
    let mut c = cp.clone();
    let l = (c.positions[c.triangles[0][1] as usize] - c.positions[c.triangles[0][0] as usize])
        .length();
    let v = c.triangles[0][0] as usize;
    c.positions[v] += DVec3::new(0.01 * l, 0.0, 0.0);
    c.geometry = CpGeometry::new(&c.positions, &c.triangles);
    c.quality.delta_bp = 1e-3;
    c
}

fn registry() -> Registry {
    let mut r = Registry::new();
    let exact = cp_mesh(TestSurface::Saddle, 8, 2).unwrap();
    let bad = inexact(&exact);
    let irregular =
        cpmesh_cp::demo_cp_mesh(5, cpmesh_surface::demo::Connectivity::Irregular, 3).unwrap();
    r.add(Box::new(Source::new(
        "test.exact",
        CP_SLOT,
        Arc::new(exact),
    )));
    r.add(Box::new(Source::new(
        "test.inexact",
        CP_SLOT,
        Arc::new(bad),
    )));
    r.add(Box::new(Source::new(
        "test.irregular",
        CP_SLOT,
        Arc::new(irregular),
    )));
    cpmesh_plugin_pattern::register(&mut r);
    r
}

fn config(source: &str, options: &str) -> String {
    format!(
        "[project]\nname = \"p\"\nunits = \"mm\"\n\n[[stage]]\nrun = \"{source}\"\n\n\
         [[stage]]\nrun = \"pattern.contacts\"\nid = \"pattern\"\ndir = \"pattern\"\n{options}\n"
    )
}

fn run_in(dir: &Path, r: &Registry, text: &str) -> Result<cpmesh_pipeline::RunReport, String> {
    let cfg = dir.join("p.toml");
    std::fs::write(&cfg, text).unwrap();
    let resolved = Pipeline::parse_file(&cfg).unwrap().resolve(r).unwrap();
    let opts = RunOptions {
        quiet: true,
        program_version: "0".into(),
        ..Default::default()
    };
    run(&resolved, &opts).map_err(|e| e.to_string())
}

#[test]
fn pattern_files_metrics_and_refusals() {
    let r = registry();
    let dir = tempfile::tempdir().unwrap();
    let report = run_in(dir.path(), &r, &config("test.exact", "")).unwrap();
    let m = |k: &str| {
        report
            .metric("pattern", k)
            .and_then(|v| v.as_f64())
            .unwrap()
    };
    // The bar on an exact CP mesh (δ_bp ≤ 1e-12 on a saddle).
    assert!(
        m("quad_concyclicity_max") <= 1e-12,
        "{}",
        m("quad_concyclicity_max")
    );
    assert!(m("quad_nonplanarity_max") <= 1e-12);
    assert!(m("part_flatness_max") <= 1e-12);
    assert!(
        m("hub_nonplanarity_max") > 1e-4,
        "a saddle's hexagons are not planar"
    );
    let quads = m("edge_quads") as usize;
    let out = dir.path().join("out/p/pattern");
    let obj = std::fs::read_to_string(out.join("pattern.obj")).unwrap();
    let faces = obj.lines().filter(|l| l.starts_with("f ")).count();
    assert_eq!(
        faces as f64,
        m("hub_faces") + m("vertex_faces") + m("edge_quads")
    );
    let csv = std::fs::read_to_string(out.join("pattern_faces.csv")).unwrap();
    assert_eq!(csv.lines().count(), faces + 1);
    assert_eq!(
        csv.lines().filter(|l| l.contains(",edge_quad,")).count(),
        quads
    );
    let dxf = std::fs::read_to_string(out.join("pattern_3d.dxf")).unwrap();
    assert_eq!(dxf.matches("\nCIRCLE\n").count(), quads);
    assert_eq!(dxf.matches("\nPOLYLINE\n").count(), faces);
    // Every flat part's id (pattern_faces.csv's last column) is one TEXT of the model.
    let part_ids: Vec<&str> = csv
        .lines()
        .skip(1)
        .filter_map(|l| l.rsplit(',').next().filter(|id| !id.is_empty()))
        .collect();
    assert!(!part_ids.is_empty());
    assert_eq!(dxf.matches("\nTEXT\n").count(), part_ids.len());
    for id in &part_ids {
        assert!(
            dxf.contains(&format!("\n{id}\n")),
            "{id} is not a text of pattern_3d.dxf"
        );
    }
    let ezdxf = Command::new("python3")
        .args(["-c", "import ezdxf"])
        .status()
        .is_ok_and(|s| s.success());
    if ezdxf {
        let script =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../crates/export/tests/check_dxf.py");
        let o = Command::new("python3")
            .arg(script)
            .arg(out.join("pattern_3d.dxf"))
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success() && text.contains("errors 0") && text.contains("fixes 0"),
            "{text}"
        );
    } else {
        assert!(
            std::env::var_os("CI").is_none(),
            "ezdxf is required under CI"
        );
    }

    // A CP mesh that is not exact: refused, the message says why and what to do, and the
    // stage leaves no file behind.
    let dir = tempfile::tempdir().unwrap();
    let e = run_in(dir.path(), &r, &config("test.inexact", "")).unwrap_err();
    assert!(
        e.contains("not exact") && e.contains("allow_inexact"),
        "{e}"
    );
    assert!(
        !dir.path().join("out/p/pattern").exists()
            || std::fs::read_dir(dir.path().join("out/p/pattern"))
                .unwrap()
                .next()
                .is_none()
    );
    // … unless allowed: then it runs, says so in the notes, and the quads are no longer
    // circular near the moved vertex.
    let report = run_in(
        dir.path(),
        &r,
        &config("test.inexact", "[stage.options]\nallow_inexact = true"),
    )
    .unwrap();
    let notes = report.metric("pattern", "notes").unwrap().to_string();
    assert!(notes.contains("allow_inexact"), "{notes}");
    let c = report
        .metric("pattern", "quad_concyclicity_max")
        .unwrap()
        .as_f64()
        .unwrap();
    assert!(c > 1e-6, "moved vertex, still circular to {c:e}?");

    // Odd valences: no 3-colouring, refused naming the vertex.
    let dir = tempfile::tempdir().unwrap();
    let e = run_in(dir.path(), &r, &config("test.irregular", "")).unwrap_err();
    assert!(
        e.contains("interior vertex") && e.contains("valence"),
        "{e}"
    );
    assert!(!dir.path().join("out/p/pattern/pattern.obj").exists());
}
