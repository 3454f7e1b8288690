//! Nesting benchmark: material use and sheet counts of every sheet set of the
//! embedded default job, and the time to nest 1 000 and 10 000 generated triangles.
//!
//!     cargo build --release --workspace --examples && ./target/release/examples/nest_bench
//!
//! Columns: `sheets` of the nester, `bound` = ⌈part area / usable sheet area⌉ (no
//! nesting needs fewer), `row packer` = sheets of the previous row packer on the same
//! parts, `bought use` = part area / whole sheet area bought, `nest s` = seconds.

use std::time::Instant;

use cpmesh_fab::{FlatPart, SheetSpec, nest};
use cpmesh_pipeline::{Pipeline, RunOptions, run};

fn row(name: &str, parts: u64, m: &serde_json::Value, nest_s: f64) {
    let g = |k: &str| m[k].as_f64().unwrap_or(f64::NAN);
    let rp = m["row_packer_sheets"]
        .as_u64()
        .map_or("-".to_string(), |v| v.to_string());
    println!(
        "| {name} | {parts} | {} | {} | {rp} | {:.1} % | {:.1} % | {nest_s:.3} |",
        m["sheets"],
        m["sheets_lower_bound"],
        100.0 * g("bought_material_use"),
        100.0 * g("material_use"),
    );
}

/// Near-equilateral triangles of about `side` (±15 %), like CP panels.
fn triangles(n: usize, side: f64) -> Vec<FlatPart> {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|i| {
            let l = side * (0.85 + 0.3 * next());
            let apex = [l * (0.4 + 0.2 * next()), l * (0.8 + 0.1 * next())];
            FlatPart {
                id: format!("P{:05}", i + 1),
                kind: "panel".into(),
                outline: vec![[0.0, 0.0], [l, 0.0], apex],
                engrave_circles: vec![],
                engrave_lines: vec![],
                drill_marks: vec![],
                flatness_error: 0.0,
                arcs: Vec::new(),
            }
        })
        .collect()
}

fn main() {
    println!(
        "| sheet set | parts | sheets | bound | row packer | bought use | use inside margins | nest s |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let registry = cpmesh::registry();
    let parsed = Pipeline::parse(
        cpmesh::pipeline_cmd::DEFAULT_CONFIG,
        cpmesh::pipeline_cmd::DEFAULT_CONFIG_NAME,
    )
    .expect("default config parses");
    let resolved = parsed.resolve(&registry).expect("default config resolves");
    let dir = tempfile::tempdir().expect("temp dir");
    let report = run(
        &resolved,
        &RunOptions {
            out_dir: Some(dir.path().to_path_buf()),
            quiet: true,
            ..Default::default()
        },
    )
    .expect("default job runs");
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("manifest.json")).expect("manifest"))
            .expect("manifest is JSON");
    for s in manifest["stages"].as_array().expect("stages") {
        let m = &s["metrics"];
        if m.get("bought_material_use").is_some() {
            let id = s["id"].as_str().unwrap_or("?");
            let secs = m["seconds"]["nest"].as_f64().unwrap_or(f64::NAN);
            row(
                &format!("default job: {id}"),
                m["parts"].as_u64().unwrap_or(0),
                m,
                secs,
            );
        }
    }
    drop(report);

    // Generated triangles of 0.5 m on 3000 x 1500 mm sheets (in metres, 10 mm margin,
    // 3 mm kerf).
    let spec = SheetSpec {
        width: 3.0,
        height: 1.5,
        margin: 0.01,
        spacing: 0.003,
        allow_rotation: true,
    };
    for n in [1_000, 10_000] {
        let parts = triangles(n, 0.5);
        let t = Instant::now();
        let layout = nest(&parts, &spec).expect("nests");
        let secs = t.elapsed().as_secs_f64();
        let st = layout.stats(&parts);
        let m = serde_json::json!({
            "sheets": st.sheets,
            "sheets_lower_bound": st.sheets_lower_bound,
            "row_packer_sheets": layout.row_packer_sheets,
            "bought_material_use": st.bought_material_use,
            "material_use": st.material_use,
        });
        row(&format!("{n} triangles of 0.5 m"), n as u64, &m, secs);
    }
}
