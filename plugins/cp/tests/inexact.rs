//! `cp.optimize` in a pipeline: a result that is not an exact CP mesh stops the run with
//! a clear message, unless `allow_inexact`; then the manifest flags it.

use cpmesh_pipeline::{Pipeline, Registry, RunOptions, run};

fn run_with(options: &str) -> Result<cpmesh_pipeline::RunReport, String> {
    let mut registry = Registry::new();
    cpmesh_plugin_init::register(&mut registry);
    cpmesh_plugin_cp::register(&mut registry);
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("p.toml");
    std::fs::write(
        &config,
        format!(
            "[[stage]]\nrun = \"mesh.patch\"\noptions = {{ resolution = 6, perturbation = 0.05 }}\n\n[[stage]]\nrun = \"cp.optimize\"\noptions = {{ {options} }}\n"
        ),
    )
    .unwrap();
    let resolved = Pipeline::parse_file(&config)
        .unwrap()
        .resolve(&registry)
        .unwrap();
    run(
        &resolved,
        &RunOptions {
            quiet: true,
            ..Default::default()
        },
    )
    .map_err(|e| {
        let mut m = e.to_string();
        let mut src = std::error::Error::source(&e);
        while let Some(s) = src {
            m += &format!(": {s}");
            src = s.source();
        }
        m
    })
}

#[test]
fn an_inexact_cp_mesh_stops_the_run() {
    // One iteration cannot reach δ_bp ≤ 1e-12 from a 5 % perturbation.
    let e = run_with("max_iterations = 1").expect_err("the run must stop");
    assert!(
        e.contains("no exact CP mesh") && e.contains("allow_inexact"),
        "{e}"
    );
}

#[test]
fn allow_inexact_goes_on_and_the_manifest_says_inexact() {
    let report = run_with("max_iterations = 1, allow_inexact = true").unwrap();
    let id = "optimize";
    assert_eq!(report.metric(id, "exact"), Some(&serde_json::json!(false)));
    assert_eq!(
        report.metric(id, "converged"),
        Some(&serde_json::json!(false))
    );
    let ob = report
        .metric(id, "obstructions")
        .expect("obstructions metric");
    assert!(ob.as_array().is_some_and(|a| !a.is_empty()), "{ob}");
}
