//! Make `model.glb` and `report.html` again for finished runs and print what they cost:
//! `cargo run --release -p cpmesh-report --example report_bench -- OUT_DIR...`
//!
//! Each OUT_DIR is a run's output folder; its `manifest.json` lists the stages' files
//! and the project's units. The two files are rewritten in place (their content is the
//! same as the run's, so the manifest's hashes stay true).

use std::path::Path;
use std::time::Instant;

fn main() {
    let dirs: Vec<String> = std::env::args().skip(1).collect();
    if dirs.is_empty() {
        eprintln!("usage: report_bench OUT_DIR...");
        std::process::exit(2);
    }
    println!(
        "| folder | OBJ files | triangles | segments | parts | model.glb bytes | report.html bytes | seconds |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for d in &dirs {
        let dir = Path::new(d);
        let manifest: serde_json::Value = serde_json::from_slice(
            &std::fs::read(dir.join("manifest.json")).expect("a run's output folder"),
        )
        .expect("manifest.json");
        let files: Vec<String> = manifest["files"]
            .as_array()
            .expect("files")
            .iter()
            .filter_map(|f| f["path"].as_str())
            .filter(|p| *p != cpmesh_report::MODEL_GLB && *p != cpmesh_report::REPORT_HTML)
            .map(str::to_string)
            .collect();
        let units = manifest["config"]["project"]["units"]
            .as_str()
            .unwrap_or("mm");
        let metres_per_unit = cpmesh_units::Units::from_name(units)
            .unwrap_or_else(|| panic!("{d}: unknown unit {units}"))
            .mm_per_unit()
            / 1000.0;
        let summary = cpmesh_report::JobSummary {
            project: manifest["config"]["project"]["name"]
                .as_str()
                .unwrap_or("")
                .into(),
            units: units.into(),
            ..Default::default()
        };
        let t = Instant::now();
        let made = cpmesh_report::build(dir, &files, metres_per_unit, &summary, "report_bench")
            .unwrap_or_else(|e| panic!("{d}: {e}"));
        let seconds = t.elapsed().as_secs_f64();
        std::fs::write(dir.join(cpmesh_report::MODEL_GLB), &made.model_glb).unwrap();
        std::fs::write(dir.join(cpmesh_report::REPORT_HTML), &made.report_html).unwrap();
        let (mut tri, mut seg, mut parts, mut objs) = (0usize, 0usize, 0usize, 0usize);
        for f in files.iter().filter(|f| f.ends_with(".obj")) {
            let o = cpmesh_report::obj::parse(f, &std::fs::read_to_string(dir.join(f)).unwrap())
                .unwrap();
            objs += 1;
            parts += o.groups.len();
            tri += o
                .groups
                .iter()
                .map(|g| g.triangles.len() / 3)
                .sum::<usize>();
            seg += o.groups.iter().map(|g| g.segments.len() / 2).sum::<usize>();
        }
        println!(
            "| {d} | {objs} | {tri} | {seg} | {parts} | {} | {} | {seconds:.2} |",
            made.model_glb.len(),
            made.report_html.len()
        );
    }
}
