//! Node types on the old default job (the 600-face bump patch of cpmesh 0.1's embedded
//! default, converged with f_bp to δ_bp ≤ 1e-12): the issue measured first-fit at 89
//! types at 0.5° and 51 at 1°, greedy set cover at 89 and 44. This test reproduces
//! those numbers on the same instance and checks that the grouping now used is never
//! worse than either, with a lower bound at or below it.

use serde_json::Value;

const OLD_DEFAULT: &str = r#"
[project]
name = "old-default"
units = "mm"

[[stage]]
run = "mesh.patch"
id = "patch"
[stage.options]
surface = "bump"
amplitude = 9.0
width = 16.0
domain = "disk"
size = 24.0
connectivity = "regular"
resolution = 10
perturbation = 0.05
seed = 7

[[stage]]
run = "cp.optimize"
id = "cp"
[stage.options]
energy = "bp"
cp_tolerance = 1e-12

[[stage]]
run = "beams.hexdual"
id = "beams"
[stage.options]
node_type_tolerance_deg = 0.5

[[stage]]
run = "report.node_types"
id = "types"
inputs = { beams = "beams" }
[stage.options]
tolerances_deg = [0.5, 1.0]
"#;

fn list(v: &Value) -> Vec<u64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not a list: {v}"))
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect()
}

#[test]
fn old_default_reproduces_the_issue_and_improves_on_it() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("old-default.toml");
    std::fs::write(&cfg, OLD_DEFAULT).unwrap();
    let report = cpmesh_e2e::run_config(Some(&cfg), &dir.path().join("out"));
    let m = |k: &str| report.metric("types", k).cloned().unwrap_or(Value::Null);
    assert_eq!(report.metric("beams", "nodes"), Some(&Value::from(600)));
    let (types, lower, ff, sc) = (
        list(&m("node_types")),
        list(&m("node_types_lower_bound")),
        list(&m("node_types_first_fit")),
        list(&m("node_types_set_cover")),
    );
    eprintln!(
        "tolerance 0.5 / 1 deg: types {types:?}, lower bound {lower:?}, first-fit {ff:?}, set cover {sc:?}"
    );
    // The issue's measurements on this instance (the same mesh and node geometry).
    assert_eq!(ff, [89, 51], "first-fit as measured in the issue");
    assert_eq!(sc, [89, 44], "greedy set cover as measured in the issue");
    for k in 0..2 {
        assert!(lower[k] <= types[k], "lower bound above the count");
        assert!(types[k] <= sc[k] && sc[k] <= ff[k]);
    }
    // The stage's own count at 0.5° is the same grouping.
    assert_eq!(
        report.metric("beams", "node_types").and_then(Value::as_u64),
        Some(types[0])
    );
}
