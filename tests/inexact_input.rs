//! A CP mesh that `cp.optimize` let through with `allow_inexact = true`: every stage
//! built on it says so in its manifest metrics (`input_exact = false`, its δ_bp) and
//! warns that its defining property rests on an inexact packing; on an exact mesh the
//! same stages say `input_exact = true` and do not warn about it.

use serde_json::Value;

fn config(max_iterations: usize) -> String {
    format!(
        r#"
[[stage]]
run = "mesh.patch"
id = "patch"
options = {{ resolution = 4, perturbation = 0.05 }}

[[stage]]
run = "cp.optimize"
id = "cp"
options = {{ max_iterations = {max_iterations}, allow_inexact = true }}

[[stage]]
run = "spheres.export"
id = "spheres"

[[stage]]
run = "beams.hexdual"
id = "beams"

[[stage]]
run = "report.angles"
id = "angles"
"#
    )
}

const DERIVED: [&str; 3] = ["spheres", "beams", "angles"];

fn run(max_iterations: usize) -> cpmesh_pipeline::RunReport {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("p.toml");
    std::fs::write(&cfg, config(max_iterations)).unwrap();
    cpmesh_e2e::run_config(Some(&cfg), &dir.path().join("out"))
}

#[test]
fn derived_stages_report_an_inexact_input() {
    // One Gauss-Newton iteration cannot reach δ_bp ≤ 1e-12 from a 5 % perturbation.
    let report = run(1);
    assert_eq!(report.metric("cp", "exact"), Some(&Value::Bool(false)));
    let delta = report
        .metric("cp", "delta_bp")
        .and_then(Value::as_f64)
        .unwrap();
    let warnings = report.warnings();
    for id in DERIVED {
        assert_eq!(
            report.metric(id, "input_exact"),
            Some(&Value::Bool(false)),
            "{id}"
        );
        assert_eq!(
            report.metric(id, "input_delta_bp").and_then(Value::as_f64),
            Some(delta),
            "{id}"
        );
        assert!(
            warnings
                .iter()
                .any(|(s, w)| s.0 == id && w.contains("INEXACT input")),
            "{id}: {warnings:?}"
        );
    }
}

#[test]
fn derived_stages_report_an_exact_input() {
    let report = run(100);
    assert_eq!(report.metric("cp", "exact"), Some(&Value::Bool(true)));
    let warnings = report.warnings();
    for id in DERIVED {
        assert_eq!(
            report.metric(id, "input_exact"),
            Some(&Value::Bool(true)),
            "{id}"
        );
        assert!(
            !warnings.iter().any(|(_, w)| w.contains("INEXACT input")),
            "{id}: {warnings:?}"
        );
    }
}
