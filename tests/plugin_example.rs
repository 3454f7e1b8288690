//! The plugin crate outside the workspace (examples/plugin-example, walked through in
//! docs/guide/plugins.md) builds with cargo as a third party would build it, and its
//! `cpmesh-face-areas` runs its pipeline file: the stage's CSV holds the area of every
//! face of the CP mesh the run wrote.
//!
//! The build shares this test's target folder, so third-party dependencies are not
//! compiled again; the workspace's own crates are (cargo hashes a path package by its
//! place relative to the workspace root, which differs for the example's workspace):
//! docs/notes/house.md has the times.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn example() -> PathBuf {
    repo_root().join("examples/plugin-example")
}

/// The target folder this test was built in: `CARGO_TARGET_DIR`, else three levels
/// above this executable (`<target>/release/deps/plugin_example-…`).
fn target_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("CARGO_TARGET_DIR") {
        return PathBuf::from(dir);
    }
    let exe = std::env::current_exe().expect("test executable path");
    exe.ancestors()
        .nth(3)
        .expect("<target>/release/deps/test")
        .to_path_buf()
}

/// Builds the example (`cargo build --release --manifest-path …`) and returns its binary.
fn build_example() -> PathBuf {
    let target = target_dir();
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(cargo)
        .args(["build", "--release", "--manifest-path"])
        .arg(example().join("Cargo.toml"))
        .env("CARGO_TARGET_DIR", &target)
        .output()
        .expect("run cargo");
    assert!(
        out.status.success(),
        "building examples/plugin-example failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    target.join("release/cpmesh-face-areas")
}

/// Half the length of (b − a) × (c − a).
fn triangle_area([a, b, c]: [[f64; 3]; 3]) -> f64 {
    let (u, v) = (
        [0, 1, 2].map(|k| b[k] - a[k]),
        [0, 1, 2].map(|k| c[k] - a[k]),
    );
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
}

#[test]
fn the_example_plugin_builds_and_its_stage_writes_the_face_areas() {
    let bin = build_example();
    let stages = Command::new(&bin)
        .arg("stages")
        .output()
        .expect("run stages");
    let listed = String::from_utf8_lossy(&stages.stdout);
    // Its own stage beside the built-in ones.
    assert!(listed.contains("example.face_areas"), "{listed}");
    assert!(listed.contains("cp.optimize"), "{listed}");

    let dir = tempfile::tempdir().expect("temp dir");
    let config = dir.path().join("face-areas.toml");
    std::fs::copy(example().join("face-areas.toml"), &config).expect("copy config");
    let run = Command::new(&bin)
        .args(["run", "--quiet", "face-areas.toml", "--out", "out"])
        .current_dir(dir.path())
        .output()
        .expect("run the pipeline");
    assert!(
        run.status.success(),
        "cpmesh-face-areas run failed:\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let out = dir.path().join("out");

    let manifest: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("manifest.json")).expect("manifest"),
    )
    .expect("manifest JSON");
    let stage = manifest["stages"]
        .as_array()
        .expect("stages")
        .iter()
        .find(|s| s["run"] == "example.face_areas")
        .expect("the stage is in the manifest");
    assert_eq!(stage["id"], "areas");
    let metrics = &stage["metrics"];

    // The CP mesh the run wrote, read back: its faces are the rows.
    let cp = cpmesh_mesh::read_mesh(&out.join("cp_mesh.obj"))
        .expect("cp_mesh.obj")
        .mesh;
    // mesh.patch, disk domain, resolution 4: 6·4² faces.
    assert_eq!(cp.faces.len(), 96);
    assert_eq!(metrics["faces"], 96);

    let mut rows = csv::Reader::from_path(out.join("face_areas.csv")).expect("face_areas.csv");
    assert_eq!(
        rows.headers().expect("header").iter().collect::<Vec<_>>(),
        ["panel", "area_m2"]
    );
    let rows: Vec<(String, f64)> = rows
        .deserialize()
        .collect::<Result<_, _>>()
        .expect("rows of a panel id and a number");
    assert_eq!(rows.len(), cp.faces.len());
    let mut total = 0.0;
    for (i, ((id, area), face)) in rows.iter().zip(&cp.faces).enumerate() {
        assert_eq!(
            id,
            &format!("P{:02}", i + 1),
            "row {i}: ids as on the cut sheets"
        );
        let corners = [0, 1, 2].map(|k| cp.positions[face[k] as usize].to_array());
        let expected = triangle_area(corners);
        // The OBJ and the CSV both print shortest round-trip decimals, so the only
        // difference is the order of the same few operations: a few ulps.
        assert!(
            (area - expected).abs() <= 1e-12 * expected,
            "{id}: area {area}, the OBJ's triangle has {expected}"
        );
        total += area;
    }
    let close = |name: &str, value: f64| {
        let m = metrics[name]
            .as_f64()
            .unwrap_or_else(|| panic!("metric {name}"));
        assert!(
            (m - value).abs() <= 1e-12 * value,
            "{name}: {m} vs {value} from the CSV"
        );
    };
    close("area_total", total);
    close(
        "area_min",
        rows.iter().map(|r| r.1).fold(f64::INFINITY, f64::min),
    );
    close("area_max", rows.iter().map(|r| r.1).fold(0.0, f64::max));

    // tables.md documents the CSV, with the project's unit.
    let tables = std::fs::read_to_string(out.join("tables.md")).expect("tables.md");
    assert!(
        tables.contains("## face_areas.csv") && tables.contains("`area_m2` its area"),
        "{tables}"
    );
}

/// The guide shows the example's files verbatim: every block whose info string says
/// `source=PATH` equals that file of the repository.
#[test]
fn the_plugin_guide_shows_the_example_as_it_is() {
    let guide = std::fs::read_to_string(repo_root().join("docs/guide/plugins.md")).expect("guide");
    let mut shown = 0;
    let mut lines = guide.lines();
    while let Some(line) = lines.next() {
        let Some(info) = line.trim_start().strip_prefix("```") else {
            continue;
        };
        let source = info
            .split([',', ' '])
            .find_map(|w| w.strip_prefix("source="));
        let body: Vec<&str> = lines
            .by_ref()
            .take_while(|l| !l.trim_start().starts_with("```"))
            .collect();
        if let Some(path) = source {
            let file = std::fs::read_to_string(repo_root().join(path))
                .unwrap_or_else(|e| panic!("{path}: {e}"));
            assert_eq!(
                body.join("\n") + "\n",
                file,
                "docs/guide/plugins.md shows {path} other than it is"
            );
            shown += 1;
        }
    }
    // lib.rs, main.rs, Cargo.toml and the pipeline file.
    assert_eq!(shown, 4, "the guide shows the example's four files");
}
