//! `circles.gaps` in a pipeline: each method's files and metrics, the PDF page through
//! `fab.sheets`-style reports, and the refusal of an inexact CP mesh.

use std::path::Path;
use std::process::Command;
use std::sync::Arc;

use cpmesh_circles::fixtures::{TestSurface, cp_mesh};
use cpmesh_pipeline::{ArtifactKind, Pipeline, Registry, RunOptions, SlotSpec, Source, run};

const CP_SLOT: &[SlotSpec] = &[SlotSpec::required("cp", ArtifactKind::CpMesh, "cp")];

fn registry() -> Registry {
    let mut r = Registry::new();
    let exact = cp_mesh(TestSurface::Bump, 8, 2).unwrap();
    let mut bad = exact.clone();
    // As a solve stopped early would leave it (only δ_bp is read by the gate).
    bad.quality.delta_bp = 2e-6;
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
    cpmesh_plugin_gaps::register(&mut r);
    r
}

fn run_in(
    dir: &Path,
    r: &Registry,
    source: &str,
    options: &str,
) -> Result<cpmesh_pipeline::RunReport, String> {
    let text = format!(
        "[project]\nname = \"g\"\nunits = \"mm\"\n\n[[stage]]\nrun = \"{source}\"\n\n\
         [[stage]]\nrun = \"circles.gaps\"\nid = \"gaps\"\ndir = \"gaps\"\n[stage.options]\n{options}\n"
    );
    let cfg = dir.join("g.toml");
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
fn every_method_writes_its_files_and_numbers() {
    let r = registry();
    for method in ["tangent", "contacts", "sphere_plane"] {
        let dir = tempfile::tempdir().unwrap();
        let report = run_in(
            dir.path(),
            &r,
            "test.exact",
            &format!("method = \"{method}\""),
        )
        .unwrap();
        let m = |k: &str| {
            report
                .metric("gaps", k)
                .cloned()
                .unwrap_or_else(|| panic!("{method}: no {k}"))
        };
        let circles = m("circles").as_u64().unwrap() as usize;
        let err = m("error_max").as_f64().unwrap();
        assert!(err > 0.0 && err < 0.1, "{method}: {err}");
        let hist: usize = m("gaps_histogram")
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b["count"].as_u64().unwrap() as usize)
            .sum();
        assert!(
            hist >= 3 * circles,
            "{method}: every circle has at least 3 gaps"
        );
        if method == "tangent" {
            assert!(report.metric("gaps", "angle_deviation_max_deg").is_none());
        } else {
            let a = m("angle_deviation_max_deg").as_f64().unwrap();
            // Approximately orthogonal (Fig. 15), not exactly.
            assert!(a > 0.0 && a < 10.0, "{method}: {a}°");
        }
        let out = dir.path().join("out/g/gaps");
        let csv = std::fs::read_to_string(out.join("gap_circles.csv")).unwrap();
        assert_eq!(csv.lines().count(), circles + 1);
        let dxf = std::fs::read_to_string(out.join("gap_circles_3d.dxf")).unwrap();
        assert_eq!(dxf.matches("\nCIRCLE\n").count(), circles + 384);
        let svg = std::fs::read_to_string(out.join("error_map.svg")).unwrap();
        assert_eq!(svg.matches("<polygon").count(), circles + 384);
        if Command::new("python3")
            .args(["-c", "import ezdxf"])
            .status()
            .is_ok_and(|s| s.success())
        {
            let script = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../crates/export/tests/check_dxf.py");
            let o = Command::new("python3")
                .arg(script)
                .arg(out.join("gap_circles_3d.dxf"))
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
    }
}

#[test]
fn an_inexact_cp_mesh_is_refused_and_nothing_is_written() {
    let r = registry();
    let dir = tempfile::tempdir().unwrap();
    let e = run_in(dir.path(), &r, "test.inexact", "").unwrap_err();
    assert!(
        e.contains("not exact") && e.contains("2.000e-6") && e.contains("allow_inexact"),
        "{e}"
    );
    assert!(!dir.path().join("out/g/gaps/gap_circles.csv").exists());
    let report = run_in(dir.path(), &r, "test.inexact", "allow_inexact = true").unwrap();
    assert!(
        report
            .metric("gaps", "notes")
            .unwrap()
            .to_string()
            .contains("allow_inexact")
    );
}
