//! The 3D deliverables of a run (`model.glb`, `report.html`), checked with the tools
//! their readers use: the Khronos glTF validator and headless Chromium.
//!
//! Both tools are required: CI installs them (`.ci/run`: Debian's `chromium` and
//! `nodejs`, `npm ci` in `crates/report/viewer` for `gltf-validator`). A machine without
//! them fails these tests, unless `CPMESH_SKIP_BROWSER_TESTS=1` says to skip them, which
//! then prints SKIPPED.
//!
//! Screenshots of the reports go to `<target>/tmp/report-screenshots/` for a person to
//! look at.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn viewer_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../crates/report/viewer")
}

/// Whether the test may go on: the tool is there, or the skip variable is set (then
/// it says SKIPPED and the test returns); otherwise the test fails.
fn tool_ready(what: &str, ok: bool, install: &str) -> bool {
    if ok {
        return true;
    }
    if std::env::var("CPMESH_SKIP_BROWSER_TESTS").is_ok_and(|v| v == "1") {
        eprintln!("SKIPPED: {what} is not installed (CPMESH_SKIP_BROWSER_TESTS=1)");
        return false;
    }
    panic!("{what} is not installed: {install} (or set CPMESH_SKIP_BROWSER_TESTS=1 to skip)");
}

fn chromium() -> Option<&'static str> {
    ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|c| {
            Command::new(c)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
}

/// The Khronos validator's report of a glTF binary.
fn validate(glb: &Path) -> Value {
    let out = Command::new("node")
        .arg(viewer_dir().join("validate.js"))
        .arg(glb)
        .output()
        .expect("node runs");
    assert!(
        out.status.success(),
        "validator failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("validator prints JSON")
}

/// The JSON chunk of a glTF binary (header: magic, version, length; then the chunk's
/// length and type).
fn glb_json(bytes: &[u8]) -> Value {
    assert_eq!(&bytes[..4], b"glTF");
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    assert_eq!(&bytes[16..20], b"JSON");
    serde_json::from_slice(&bytes[20..20 + len]).expect("JSON chunk")
}

/// Rows of a CSV table by id (comment lines skipped), as column → text.
fn table(path: &Path) -> BTreeMap<String, BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            let row: BTreeMap<String, String> = header
                .iter()
                .zip(l.split(','))
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect();
            (row["id"].clone(), row)
        })
        .collect()
}

fn node_names(gltf: &Value) -> Vec<&str> {
    gltf["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|n| n["name"].as_str())
        .collect()
}

#[test]
fn default_job_model_is_valid_gltf_with_a_named_node_and_properties_per_part() {
    let validator = viewer_dir().join("node_modules/gltf-validator");
    if !tool_ready(
        "the glTF validator (node + gltf-validator)",
        validator.is_dir() && Command::new("node").arg("--version").output().is_ok(),
        "`apt-get install nodejs npm` and `npm ci` in crates/report/viewer",
    ) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    cpmesh_e2e::run_config(None, &out);
    let glb_path = out.join("model.glb");
    let report = validate(&glb_path);
    assert_eq!(report["errors"], 0, "validator: {report:#}");
    assert_eq!(report["warnings"], 0, "validator: {report:#}");

    let manifest: Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    let listed: Vec<&str> = manifest["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["path"].as_str().unwrap())
        .collect();
    assert!(listed.contains(&"model.glb") && listed.contains(&"report.html"));

    let gltf = glb_json(&std::fs::read(&glb_path).unwrap());
    let names = node_names(&gltf);
    // Every panel, beam plate and node of the tables is a node of the model.
    let panels = table(&out.join("fab/panels.csv"));
    let beams = table(&out.join("beams/beams.csv"));
    let nodes = table(&out.join("beams/nodes.csv"));
    for id in panels.keys().chain(beams.keys()).chain(nodes.keys()) {
        assert!(names.contains(&id.as_str()), "no node {id}");
    }
    // One layer node per OBJ file of the run.
    let objs = listed.iter().filter(|f| f.ends_with(".obj")).count();
    let scene = &gltf["scenes"][0]["nodes"];
    assert_eq!(scene.as_array().unwrap().len(), objs);

    let node = |id: &str| {
        gltf["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|n| n["name"] == id && !n["extras"].is_null())
            .unwrap_or_else(|| panic!("{id} with extras"))
    };
    // A panel's sheet is the one the cut sheets put it on, its area the table's.
    let sheets = table(&out.join("fab/panels/parts.csv"));
    let p12 = &node("P012")["extras"];
    assert_eq!(p12["sheet"].to_string(), sheets["P012"]["sheet"]);
    assert_eq!(p12["type"], "panel");
    let area: f64 = panels["P012"]["area_m2"].parse().unwrap();
    // Kept to 6 significant digits in the model.
    let model_area = p12["dimensions"]["area_m2"].as_f64().unwrap();
    assert!(
        (model_area - area).abs() <= 1e-5 * area,
        "{model_area} vs {area}"
    );
    // A beam plate carries its torsion, flatness and the plate sheet it is cut from.
    let plate_sheets = table(&out.join("fab/plates/parts.csv"));
    let b1 = &node("B0001")["extras"];
    let torsion: f64 = beams["B0001"]["torsion_deg"].parse().unwrap();
    assert!((b1["torsion_deg"].as_f64().unwrap() - torsion).abs() <= 1e-5 * torsion.abs() + 1e-300);
    assert_eq!(b1["flatness_measure"], "plate_nonplanarity");
    assert_eq!(b1["sheet"].to_string(), plate_sheets["B0001"]["sheet"]);
    // A hex-dual node axis carries its catalogue type.
    assert_eq!(
        node("N001")["extras"]["node_type"],
        nodes["N001"]["type"].as_str()
    );

    // Metres with +Y up: the CP mesh's highest point (z, in m in this job) is the
    // largest Y of its positions, to float precision (f32: 1e-6 relative).
    let obj = std::fs::read_to_string(out.join("cp_mesh.obj")).unwrap();
    let top = obj
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| l.split_whitespace().nth(2).unwrap().parse::<f64>().unwrap())
        .fold(f64::MIN, f64::max);
    let cp_layer = scene
        .as_array()
        .unwrap()
        .iter()
        .map(|i| &gltf["nodes"][i.as_u64().unwrap() as usize])
        .find(|n| n["extras"]["layer"] == "cp_mesh.obj")
        .expect("a cp_mesh.obj layer");
    let part = &gltf["nodes"][cp_layer["children"][0].as_u64().unwrap() as usize];
    let mesh = &gltf["meshes"][part["mesh"].as_u64().unwrap() as usize];
    let acc = &gltf["accessors"][mesh["primitives"][0]["attributes"]["POSITION"]
        .as_u64()
        .unwrap() as usize];
    let max_y = acc["max"][1].as_f64().unwrap();
    assert!((max_y - top).abs() <= 1e-6 * top.abs(), "{max_y} vs {top}");
}

/// Load `report.html#search=<query>` in headless Chromium; returns the status the
/// page wrote after its first frame and the dumped DOM, and saves a screenshot.
fn load_in_chromium(browser: &str, report: &Path, query: &str, shot: &Path) -> (Value, String) {
    let url = format!("file://{}#search={query}", report.display());
    let common = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu-sandbox",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--window-size=1280,800",
        // Time for the page's scripts (virtual time runs as fast as the page allows).
        "--virtual-time-budget=60000",
    ];
    let profile = tempfile::tempdir().unwrap();
    let user_dir = format!("--user-data-dir={}", profile.path().display());
    let dom = Command::new(browser)
        .args(common)
        .arg(&user_dir)
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .expect("chromium runs");
    let html = String::from_utf8_lossy(&dom.stdout).into_owned();
    let status = html
        .split("<pre id=\"cpmesh-status\">")
        .nth(1)
        .and_then(|s| s.split("</pre>").next())
        .unwrap_or_else(|| {
            panic!(
                "no status in the DOM; chromium said: {}",
                String::from_utf8_lossy(&dom.stderr)
            )
        });
    let status: Value = serde_json::from_str(&status.replace("&quot;", "\"").replace("&amp;", "&"))
        .unwrap_or_else(|e| panic!("status {status}: {e}"));
    let shot_arg = format!("--screenshot={}", shot.display());
    let s = Command::new(browser)
        .args(common)
        .arg(&user_dir)
        .arg(&shot_arg)
        .arg(&url)
        .output()
        .expect("chromium runs");
    assert!(
        shot.is_file(),
        "no screenshot: {}",
        String::from_utf8_lossy(&s.stderr)
    );
    println!("screenshot: {}", shot.display());
    (status, html)
}

/// The frame is not blank: at least 1/50 of it is drawn, in several colours (the
/// default job covers about a third of the view, the honeycomb's two branches an
/// eighth; a blank or failed WebGL frame has 0 drawn pixels and 1 colour).
fn assert_drew(status: &Value, what: &str) {
    assert_eq!(status["ok"], true, "{what}: {status:#}");
    let f = &status["frame"];
    let (w, h) = (f["width"].as_u64().unwrap(), f["height"].as_u64().unwrap());
    let drawn = f["drawn_pixels"].as_u64().unwrap();
    assert!(
        drawn * 50 >= w * h,
        "{what}: only {drawn} of {w}×{h} pixels drawn"
    );
    assert!(f["distinct_colours"].as_u64().unwrap() >= 8, "{what}: {f}");
}

#[test]
fn reports_draw_in_headless_chromium_and_show_a_searched_part() {
    let Some(browser) = chromium() else {
        tool_ready("chromium", false, "`apt-get install chromium`");
        return;
    };
    let shots = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report-screenshots");
    std::fs::create_dir_all(&shots).unwrap();
    let dir = tempfile::tempdir().unwrap();

    // The default job: search `P12` as a person types it; the page finds P012.
    let out = dir.path().join("default");
    cpmesh_e2e::run_config(None, &out);
    let (status, dom) = load_in_chromium(
        browser,
        &out.join("report.html"),
        "P12",
        &shots.join("report-default.png"),
    );
    assert_drew(&status, "default job");
    // The panel and its incircle (the incircles are named by their panel's id).
    assert_eq!(
        status["search"]["found"],
        serde_json::json!(["P012", "P012"]),
        "{status:#}"
    );
    let sheet = &table(&out.join("fab/panels/parts.csv"))["P012"]["sheet"];
    let info = dom.split("id=\"info\"").nth(1).expect("info panel");
    assert!(info.contains("data-id=\"P012\""), "P012 is not shown");
    assert!(
        info.contains(&format!("<th>sheet</th><td>{sheet}</td>")),
        "P012's sheet {sheet} is not shown"
    );
    // The summary beside the view has the job's δ_bp.
    assert!(dom.contains("δ_bp"), "no δ_bp in the summary");

    // A generator: the honeycomb's quads (two branches, both have a Q012).
    let out = dir.path().join("honeycomb");
    cpmesh_e2e::run_config(
        Some(&cpmesh_e2e::configs_dir().join("honeycomb.toml")),
        &out,
    );
    let (status, dom) = load_in_chromium(
        browser,
        &out.join("report.html"),
        "Q012",
        &shots.join("report-honeycomb.png"),
    );
    assert_drew(&status, "honeycomb");
    let found = status["search"]["found"].as_array().unwrap();
    assert!(
        !found.is_empty() && found.iter().all(|f| f == "Q012"),
        "{status:#}"
    );
    let info = dom.split("id=\"info\"").nth(1).expect("info panel");
    assert!(info.contains("data-id=\"Q012\""), "Q012 is not shown");
    // Its planarity from honeycomb_panels.csv is among the numbers shown.
    assert!(
        info.contains("<th>flatness_measure</th><td>nonplanarity</td>"),
        "Q012's flatness is not shown"
    );
}
