//! The default pipeline's stages on a ~100 000-face mesh in under 60 s (release build,
//! this machine; about 35 s measured with 2 busy cores).
//! Ignored by default (tens of seconds); run it with
//! `cargo test --release -p cpmesh-e2e --test large -- --ignored --nocapture`.

use std::process::Command;
use std::time::Instant;

use cpmesh_e2e::{cpmesh_bin, stage_metrics};

#[test]
#[ignore = "about 35 s in release; run explicitly"]
fn hundred_thousand_faces_under_a_minute() {
    let dir = tempfile::tempdir().unwrap();
    // 129 hex-disk rings: 6·129² = 99 846 faces.
    let config = r#"
[project]
name = "large"
units = "mm"
output = "out"

[[stage]]
run = "mesh.patch"
id = "patch"
options = { resolution = 129, connectivity = "regular", perturbation = 0.02, seed = 7 }

[[stage]]
run = "cp.optimize"
id = "cp"

[[stage]]
run = "spheres.export"
id = "spheres"
options = { sphere_style = "point", circle_segments = 12 }

[[stage]]
run = "beams.hexdual"
id = "beams"

[[stage]]
run = "report.angles"
id = "angles"

[[stage]]
run = "report.node_types"
id = "node_types"

[[stage]]
run = "fab.panels"
id = "panels"

[[stage]]
run = "fab.sheets"
id = "sheets"
dir = "sheets"
inputs = { parts = "panels" }
"#;
    std::fs::write(dir.path().join("large.toml"), config).unwrap();
    let t = Instant::now();
    let out = Command::new(cpmesh_bin!())
        .args(["run", "large.toml", "--quiet"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let secs = t.elapsed().as_secs_f64();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("out/manifest.json")).unwrap())
            .unwrap();
    for s in m["stages"].as_array().unwrap() {
        println!(
            "{:8} {:7.2} s  {}",
            s["id"].as_str().unwrap(),
            s["seconds"].as_f64().unwrap(),
            s["metrics"]["timing"]
        );
    }
    println!("total {secs:.2} s");
    let cp = stage_metrics(&m, "cp");
    assert!(cp["n_faces"].as_u64().unwrap() > 99_000);
    assert_eq!(cp["converged"], true, "{}", cp["notes"]);
    assert!(secs < 60.0, "took {secs:.1} s");
}
