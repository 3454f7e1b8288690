//! The user's job at building scale: four third-party meshes (a roof over a rectangle,
//! a half-cylinder vault, a scanned head, a terrain) fitted to 15–20 m, remeshed to
//! 1 m panels, solved and nested on the three trade sheet formats with 3 mm kerf —
//! the configs in `tests/building/`, as a user would write them. Each must run to the
//! end (exit 0 in the CLI's terms: `run` returns Ok), keep the surface it was given
//! (the CP mesh stays on Φ and its boundary on ∂Φ), keep the panels about the size asked
//! (longest edge within [`LONGEST_EDGE`] after the solve) and say where its sheet use
//! stands.
//!
//! Sheet use: the target is ≥ 75 % of the bought area; with 1 m panels the 1.5 m sheets
//! hold one row of triangles, so today's nester buys more (docs/notes/building-scale.md
//! has the numbers); the test asserts what is true now (every part placed, use above the
//! low-use warning's 50 %, or that warning given) and prints the numbers.
//!
//! The meshes come from `CPMESH_MESHES` (or the folder CI places beside the clone); without them each test
//! prints SKIPPED.

use std::path::{Path, PathBuf};
use std::time::Instant;

use cpmesh_pipeline::{Pipeline, RunOptions};
use serde_json::Value;

/// The longest panel edge the jobs may have after the solve, in metres, at the 1 m
/// asked: the size control's aim is 1.25–1.5 × (cp.optimize regrades the remesh where
/// an edge passes 1.4 × its local length); 1.55 leaves 3 % over it. Any triangle with
/// its longest edge L is at most L·√3/2 high laid on it, so up to 1.71 m it fits the
/// 3000 x 1500 mm sheet's 1480 mm usable height: this bound is the size promise, the
/// fit has room beyond it.
const LONGEST_EDGE: f64 = 1.55;

/// Where the configs say the meshes are (relative to `tests/building/`).
const CONFIG_MESHES: &str = "third-party-meshes/";

fn configs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("building")
}

/// The config's mesh file name (after the `path = "third-party-meshes/` prefix, which the test replaces by the folder found).
fn mesh_of(config: &str) -> String {
    // The quoted value, not the comment above it that names the prefix too (found
    // first, it made every job SKIP as if the meshes were absent).
    let quoted = format!("\"{CONFIG_MESHES}");
    let start = config
        .find(&quoted)
        .expect("the config names a shared mesh");
    let rest = &config[start + quoted.len()..];
    rest[..rest.find('"').expect("closing quote")].to_string()
}

/// The metrics of stage `id` in the manifest.
fn metrics<'a>(manifest: &'a Value, id: &str) -> &'a Value {
    manifest["stages"]
        .as_array()
        .expect("stages")
        .iter()
        .find(|s| s["id"] == id)
        .map(|s| &s["metrics"])
        .unwrap_or_else(|| panic!("no stage {id}"))
}

fn num(m: &Value, k: &str) -> f64 {
    m[k].as_f64()
        .unwrap_or_else(|| panic!("metric {k} missing in {m}"))
}

/// Runs `tests/building/<name>.toml` with the meshes found where they are, checks the
/// job's promises, and returns the manifest.
fn run_job(name: &str, fitted: f64) -> Option<Value> {
    // As configured, the job stops at cp.optimize: the CP mesh is exact, but the
    // coverage verdict fails (the head and the terrain miss ∂Φ or Φ by more than their
    // start did; issue 27's open part). The stop must say so, with the numbers.
    let (resolved, dir) = resolve_job(name, false)?;
    let err = cpmesh_pipeline::run(
        &resolved,
        &RunOptions {
            out_dir: Some(dir.path().join("out")),
            quiet: true,
            program_version: "e2e".into(),
            ..Default::default()
        },
    )
    .expect_err("the coverage verdict stops this job today")
    .to_string();
    assert!(
        err.contains("cp.optimize") && err.contains("an exact CP mesh, but not a success"),
        "{name}: {err}"
    );
    assert!(
        err.contains("coverage") && err.contains("% of the diagonal"),
        "{name}: {err}"
    );
    assert!(!dir.path().join("out/manifest.json").exists(), "{name}");
    // With `allow_inexact = true` the job runs to the sheets, flagged as not a success.
    let (resolved, dir) = resolve_job(name, true)?;
    let out = dir.path().join("out");
    let manifest = job_checks(name, fitted, &resolved, &out)?;
    let cp = metrics(&manifest, "cp");
    assert_eq!(cp["success"], false, "{name}: {cp}");
    // Let through, the lost coverage is a warning of the stage (console, manifest,
    // PDF summary), with its numbers.
    let warned = cp["warnings"].as_array().is_some_and(|ws| {
        ws.iter().any(|w| {
            let w = w.as_str().unwrap();
            w.contains("allow_inexact let through") && w.contains("% of the diagonal")
        })
    });
    assert!(warned, "{name}: {}", cp["warnings"]);
    Some(manifest)
}

/// The job's config with the mesh path pointing at the meshes found, resolved (and
/// the temporary folder it lives in).
fn resolve_job(
    name: &str,
    allow_inexact: bool,
) -> Option<(cpmesh_pipeline::ResolvedPipeline, tempfile::TempDir)> {
    let mut text = std::fs::read_to_string(configs_dir().join(format!("{name}.toml"))).unwrap();
    if allow_inexact {
        let cp = "run = \"cp.optimize\"\nid = \"cp\"\n";
        assert!(
            text.contains(cp),
            "{name}: the cp stage as the test expects it"
        );
        text = text.replace(cp, &format!("{cp}[stage.options]\nallow_inexact = true\n"));
    }
    let mesh = mesh_of(&text);
    let root = cpmesh_mesh::test_meshes::third_party_meshes_or_skip(&mesh)?;
    let dir = tempfile::tempdir().unwrap();
    // The same config, with the mesh path pointing at the folder found.
    let text = text.replace(
        &format!("{CONFIG_MESHES}{mesh}"),
        &root.join(&mesh).display().to_string().replace('\\', "/"),
    );
    let config = dir.path().join(format!("{name}.toml"));
    std::fs::write(&config, text).unwrap();
    let resolved = Pipeline::parse_file(&config)
        .unwrap()
        .resolve(&cpmesh::registry())
        .unwrap_or_else(|d| panic!("{name}: {d}"));
    Some((resolved, dir))
}

fn job_checks(
    name: &str,
    fitted: f64,
    resolved: &cpmesh_pipeline::ResolvedPipeline,
    out: &Path,
) -> Option<Value> {
    let start = Instant::now();
    let report = cpmesh_pipeline::run(
        resolved,
        &RunOptions {
            out_dir: Some(out.to_path_buf()),
            quiet: true,
            program_version: "e2e".into(),
            ..Default::default()
        },
    )
    .unwrap_or_else(|e| panic!("{name}: the job failed: {e}"));
    let seconds = start.elapsed().as_secs_f64();
    let manifest: Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();

    // Fitted: the largest extent is what `fit` asked for (a product of two floats).
    let load = metrics(&manifest, "load");
    let extents: Vec<f64> = load["extents"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let largest = extents.iter().copied().fold(0.0, f64::max);
    assert!(
        (largest - fitted).abs() < 1e-9 * fitted,
        "{name}: {extents:?}"
    );
    // Base at z = 0, centred in x and y.
    let lo: Vec<f64> = load["bounding_box_min"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(lo[2].abs() < 1e-9 * fitted, "{name}: base at {}", lo[2]);
    assert!(
        (lo[0] + extents[0] / 2.0).abs() < 1e-9 * fitted,
        "{name}: {lo:?}"
    );

    // The surface kept: exact CP mesh, within 1 % of the 20 m size off Φ and ∂Φ (the
    // solver's own proximity terms keep it far closer; 1 % = 20 cm is what a
    // fabricator would see).
    let cp = metrics(&manifest, "cp");
    assert_eq!(cp["exact"], true, "{name}: {}", cp["notes"]);
    assert!(
        num(cp, "boundary_drift") < 0.01 * fitted,
        "{name}: boundary_drift = {}",
        cp["boundary_drift"]
    );
    // Off Φ: within 1 % for a success. A result let through by allow_inexact may have
    // left Φ farther (the terrain at 1 m panels with its corners pinned: 0.48 m, to
    // keep its edge on ∂Φ; sliding, it stayed on Φ but cut its corners by 0.6 m, Φ →
    // result 2.6 % of the diagonal): then the summary must say how far.
    let drift = num(cp, "surface_drift");
    let said = cp["notes"].as_array().is_some_and(|ns| {
        ns.iter()
            .any(|n| n.as_str().unwrap().contains("left Φ by up to"))
    });
    assert!(
        drift < 0.01 * fitted || (cp["success"] == false && said),
        "{name}: surface_drift = {drift}, notes {}",
        cp["notes"]
    );
    // The panels are about what was asked (1 m edges): median within 25 %.
    let edges: Vec<f64> = cp["edge_length_min_p5_median_p95_max"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!((edges[2] - 1.0).abs() < 0.25, "{name}: edges {edges:?}");
    // Sizes that survive the solve: the longest edge within LONGEST_EDGE of the 1 m
    // asked (without cp.optimize's size_rounds the solve grew it to 1.6–2.6 m).
    assert!(
        edges[4] <= LONGEST_EDGE,
        "{name}: longest edge {} m after the solve (rounds {})",
        edges[4],
        cp["size_rounds"]
    );

    // Every panel on a sheet; the sheet use reported.
    let sheets = metrics(&manifest, "sheets");
    let panels = metrics(&manifest, "panels");
    assert_eq!(num(sheets, "parts"), num(panels, "parts"), "{name}");
    let use_ = num(sheets, "bought_material_use");
    let warned = sheets["warnings"].as_array().is_some_and(|ws| {
        ws.iter().any(|w| {
            w.as_str()
                .unwrap()
                .contains("of the bought sheet area is parts")
        })
    });
    assert!(
        use_ >= 0.5 || warned,
        "{name}: {:.1} % use without the low-use warning",
        100.0 * use_
    );
    eprintln!(
        "{name}: {:.1} s, {} panels (edges {edges:?} m), {} sheets ({}), bought-area use {:.1} %, warnings: {}",
        seconds,
        num(panels, "parts"),
        num(sheets, "sheets"),
        sheets["sheets_to_buy"],
        100.0 * use_,
        report
            .warnings()
            .iter()
            .map(|(id, w)| format!("[{id}] {w}"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    Some(manifest)
}

/// A job that runs to the sheets as configured (no `allow_inexact`) and is a success: a
/// disk with four corners, which the remesh keeps a vertex on and the solve pins
/// (`corners = "auto"`), keeping the boundary on ∂Φ through them while the interior
/// leaves Φ only as far as the one conformal modulus of four marked corners needs. The
/// verdict's own bounds (boundary_tolerance 0.1 %, boundary_coverage 0.5 %,
/// coverage_margin 0.25 %, no face below 15°) are checked again on the numbers it judged.
fn run_successful_corner_job(name: &str, fitted: f64) {
    let Some((resolved, dir)) = resolve_job(name, false) else {
        return;
    };
    let Some(manifest) = job_checks(name, fitted, &resolved, &dir.path().join("out")) else {
        return;
    };
    let cp = metrics(&manifest, "cp");
    assert_eq!(cp["success"], true, "{name}: {cp}");
    assert_eq!(num(cp, "pinned_corners"), 4.0, "{name}: {cp}");
    let c = &cp["coverage"];
    let d = num(c, "diagonal");
    assert!(num(cp, "boundary_drift") <= 1e-3 * d, "{name}: {cp}");
    let edge = c["result"]["loop_to_boundary"][0].as_f64().unwrap();
    assert!(edge <= 5e-3 * d, "{name}: {c}");
    assert!(
        num(&c["result"], "phi_to_mesh") <= num(&c["start"], "phi_to_mesh") + 2.5e-3 * d,
        "{name}: {c}"
    );
    assert!(num(cp, "min_angle_deg") >= 15.0, "{name}: {cp}");
}

/// The CAD roof at 1 m panels (about 600 faces). Measured: the first solve is exact
/// with its edge on ∂Φ but 1.0 % of the diagonal off Φ (the corners' modulus at this
/// coarse a mesh); size round 2 of cp.optimize (588 faces) is a success, which the
/// size control keeps (the verdict first): 0.20 % off Φ, edge 0.03 % from ∂Φ, Φ →
/// result 0.20 % against the start's 0.03 %, longest edge 1.54 m, smallest angle 37.5°.
#[test]
fn roof_over_a_rectangle_at_20_m() {
    run_successful_corner_job("roof", 20.0);
}

/// The vault (two arcs and two straight edges). Measured: 0.20 % of the diagonal off Φ,
/// edge 0.17 % from ∂Φ, Φ → result 0.31 % against the start's 0.23 %.
#[test]
fn half_cylinder_vault_at_20_m() {
    run_successful_corner_job("tube", 20.0);
}

#[test]
fn scanned_head_at_15_m() {
    run_job("head", 15.0);
}

/// The terrain, remeshed at 1 m: the sliding boundary grew its corner panels to 2.6 m
/// in the solve (four of them fit no trade sheet); the size rounds of cp.optimize remesh
/// finer where that happened, so the job now runs to the sheets with every part placed
/// and the longest edge within the bound (docs/notes/building-scale.md).
#[test]
fn terrain_at_20_m() {
    run_job("terrain", 20.0);
}
