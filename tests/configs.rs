//! Every pipeline in `configs/` runs end to end and reports the numbers it promises.

use std::collections::BTreeMap;

use cpmesh_e2e::{config_files, run_config};
use serde_json::Value;

/// The issue's bar for a converged CP mesh: spheres touch and are orthogonal to the
/// incircles to 1e-12 relative; δ_bp reaches the configs' cp_tolerance (1e-12).
const EXACT: f64 = 1e-12;

fn num(m: &Value, key: &str, ctx: &str) -> f64 {
    m[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{ctx}: metric `{key}` missing or not a number in {m}"))
}

/// Reads every CSV given as an argument with Python's `csv` module (strict, the
/// RFC 4180 dialect it defaults to) and prints per file: path, header, record count,
/// and whether every record has the header's width.
const READ_CSVS_PY: &str = r#"
import csv, json, sys
for path in sys.argv[1:]:
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f, strict=True))
    header = rows[0] if rows else []
    widths_ok = all(len(r) == len(header) for r in rows[1:])
    print(json.dumps({"path": path, "header": header, "records": len(rows) - 1, "widths_ok": widths_ok}))
"#;

/// Issue 30 item 3: every CSV of a run is plain RFC 4180 (Python's `csv` module reads
/// it; its first line is the header; every record as wide as the header) and the
/// header is the one documented for it in the `tables.md` of its folder; every
/// documented table exists.
fn check_plain_tables(name: &str, out: &std::path::Path) {
    let tree = cpmesh_e2e::read_tree(out);
    let csvs: Vec<&String> = tree.keys().filter(|p| p.ends_with(".csv")).collect();
    assert!(!csvs.is_empty(), "{name}: no CSV written");
    let have_python = std::process::Command::new("python3")
        .args(["-c", "import csv"])
        .status()
        .is_ok_and(|s| s.success());
    if !have_python {
        assert!(
            std::env::var_os("CI").is_none(),
            "python3 is required under CI"
        );
        eprintln!("{name}: SKIPPED the CSV reading check: python3 not installed");
    }
    let mut read: BTreeMap<String, Value> = BTreeMap::new();
    if have_python {
        let run = std::process::Command::new("python3")
            .arg("-c")
            .arg(READ_CSVS_PY)
            .args(csvs.iter().map(|p| out.join(p)))
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{name}: python csv failed: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        for line in String::from_utf8(run.stdout).unwrap().lines() {
            let v: Value = serde_json::from_str(line).unwrap();
            let path = std::path::Path::new(v["path"].as_str().unwrap())
                .strip_prefix(out)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            read.insert(path, v);
        }
        assert_eq!(read.len(), csvs.len(), "{name}: python read every CSV");
    }
    // Documented tables per folder, from each folder's tables.md.
    let mut documented: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (path, bytes) in tree.iter().filter(|(p, _)| p.ends_with("tables.md")) {
        let folder = path.trim_end_matches("tables.md");
        for (file, header) in cpmesh_fab::documented_headers(std::str::from_utf8(bytes).unwrap()) {
            let full = format!("{folder}{file}");
            assert!(
                tree.contains_key(&full),
                "{name}: {path} documents {file}, which is not there"
            );
            documented.insert(full, header);
        }
    }
    for csv in csvs {
        let text = std::str::from_utf8(&tree[csv]).unwrap();
        let first = text.split("\r\n").next().unwrap();
        let doc = documented
            .get(csv)
            .unwrap_or_else(|| panic!("{name}: {csv} is not documented in its folder's tables.md"));
        assert_eq!(&doc.join(","), first, "{name}: {csv}: header vs tables.md");
        if let Some(v) = read.get(csv) {
            let header: Vec<&str> = v["header"]
                .as_array()
                .unwrap()
                .iter()
                .map(|h| h.as_str().unwrap())
                .collect();
            assert_eq!(header, *doc, "{name}: {csv}: header as Python reads it");
            assert_eq!(
                v["widths_ok"], true,
                "{name}: {csv}: a record not as wide as the header"
            );
        }
    }
}

#[test]
fn every_config_runs_and_reports_its_metrics() {
    let configs = config_files();
    assert!(
        configs.len() >= 3,
        "expected at least default, quad-octagon, from-file: {configs:?}"
    );
    for config in configs {
        let name = config.file_name().unwrap().to_string_lossy().into_owned();
        let dir = tempfile::tempdir().unwrap();
        let report = run_config(Some(&config), dir.path());
        let manifest: Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("manifest.json")).unwrap())
                .unwrap();
        let stages = manifest["stages"].as_array().unwrap();
        assert_eq!(stages.len(), report.stages.len());
        check_plain_tables(&name, dir.path());
        for s in stages {
            let run = s["run"].as_str().unwrap();
            let ctx = format!("{name} stage {} ({run})", s["id"]);
            let m = &s["metrics"];
            match run {
                "mesh.patch" | "mesh.load" => {
                    assert!(num(m, "faces", &ctx) > 0.0, "{ctx}");
                    assert!(num(m, "vertices", &ctx) > 0.0, "{ctx}");
                    assert!(m["warnings"].is_array(), "{ctx}");
                }
                "cp.optimize" => {
                    assert_eq!(m["converged"], true, "{ctx}: not converged: {}", m["notes"]);
                    for k in ["delta_bp", "contact_mismatch", "sphere_orthogonality"] {
                        assert!(num(m, k, &ctx) <= EXACT, "{ctx}: {k} = {}", m[k]);
                    }
                    for k in [
                        "delta_prox",
                        "delta_prox_boundary",
                        "n_variables",
                        "iterations",
                    ] {
                        assert!(num(m, k, &ctx).is_finite(), "{ctx}: {k}");
                    }
                    // The round-off floor of δ_bp: positive, and on these small meshes
                    // well below the tolerance (it only matters at ~1M unknowns).
                    let floor = num(m, "delta_bp_floor", &ctx);
                    assert!(
                        floor > 0.0 && floor < 1e-12,
                        "{ctx}: delta_bp_floor = {floor}"
                    );
                    assert!(m["notes"].is_array(), "{ctx}");
                    assert!(m["timing"]["solver_total_seconds"].is_number(), "{ctx}");
                }
                "spheres.export" => {
                    for k in [
                        "sphere_touching",
                        "sphere_incircle_orthogonality",
                        "contact_mismatch",
                    ] {
                        assert!(num(m, k, &ctx) <= EXACT, "{ctx}: {k} = {}", m[k]);
                    }
                    assert!(num(m, "spheres", &ctx) > 0.0);
                }
                // The issue's bars on a converged CP mesh: torsion ≤ 1e-6 degrees and
                // plate non-planarity ≤ 1e-9 relative to the plate size.
                "beams.hexdual" => {
                    assert!(num(m, "max_torsion_angle_deg", &ctx) <= 1e-6, "{ctx}");
                    assert!(num(m, "max_plate_nonplanarity", &ctx) <= 1e-9, "{ctx}");
                    assert!(num(m, "beams", &ctx) > 0.0, "{ctx}");
                }
                "report.node_types" => {
                    // More tolerance never needs more types.
                    let t: Vec<u64> = m["node_types"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| v.as_u64().unwrap())
                        .collect();
                    assert!(t.windows(2).all(|w| w[0] >= w[1]), "{ctx}: {t:?}");
                }
                // Every layer of every view of the key plan has its ids and most are
                // drawn at full size (the default's panels fit at the chosen scale).
                "report.key_plan" => {
                    assert!(num(m, "pages", &ctx) >= 4.0, "{ctx}");
                    let share = num(m, "panels_plan_view_full_size_share", &ctx);
                    assert!(share >= 0.9, "{ctx}: panel ids at full size {share}");
                }
                // The Fig. 5 quads are circular on an exact CP mesh (issue 11: ≤ 1e-12).
                "pattern.contacts" => {
                    for k in [
                        "quad_concyclicity_max",
                        "quad_nonplanarity_max",
                        "part_flatness_max",
                    ] {
                        assert!(num(m, k, &ctx) <= EXACT, "{ctx}: {k} = {}", m[k]);
                    }
                    assert!(num(m, "edge_quads", &ctx) > 0.0, "{ctx}");
                }
                // The issue's bars for the planar-panel generators: honeycomb quads
                // planar to 1e-9 relative with nodes within 1 % of L of their axes;
                // tri-hex hexagons planar to 1e-10 with no vertex moved by more than
                // 10 % of L; every panel flattened to 1e-9 relative to its size.
                "panels.honeycomb" => {
                    assert!(num(m, "max_quad_nonplanarity", &ctx) <= 1e-9, "{ctx}");
                    assert!(num(m, "max_node_axis_distance_rel", &ctx) <= 0.01, "{ctx}");
                    assert!(num(m, "max_flattening_error", &ctx) <= 1e-9, "{ctx}");
                    // Nodes on their axes keep the hex-dual beams torsion-free.
                    assert!(num(m, "max_beam_torsion_deg", &ctx) <= 1e-6, "{ctx}");
                    assert!(num(m, "quads", &ctx) > 0.0, "{ctx}");
                }
                "panels.trihex" => {
                    assert!(num(m, "max_hexagon_nonplanarity", &ctx) <= 1e-10, "{ctx}");
                    assert!(num(m, "max_shift_rel", &ctx) <= 0.1, "{ctx}");
                    assert!(num(m, "max_flattening_error", &ctx) <= 1e-9, "{ctx}");
                    assert!(num(m, "hexagons", &ctx) > 0.0, "{ctx}");
                    assert!(num(m, "max_beam_torsion_deg", &ctx).is_finite(), "{ctx}");
                    assert!(
                        m["tradeoff"].as_array().is_some_and(|r| r.len() >= 2),
                        "{ctx}"
                    );
                }
                // Approximate by nature: the bar only catches a broken fit.
                "circles.gaps" => {
                    assert!(num(m, "circles", &ctx) > 0.0, "{ctx}");
                    let e = num(m, "error_max", &ctx);
                    assert!(e > 0.0 && e < 0.1, "{ctx}: error_max = {e}");
                }
                // Issue 11: G1 to 1e-9°, closed to 1e-12 of the mean edge, on the incircles.
                "ornaments.arcs" => {
                    for k in ["junction_angle_max_deg", "incircle_tangent_angle_max_deg"] {
                        assert!(num(m, k, &ctx) <= 1e-9, "{ctx}: {k} = {}", m[k]);
                    }
                    for k in [
                        "junction_gap_max_rel",
                        "incircle_distance_max_rel",
                        "panel_seam_gap_max_rel",
                    ] {
                        assert!(num(m, k, &ctx) <= EXACT, "{ctx}: {k} = {}", m[k]);
                    }
                }
                // Issue 11: quad condition, sphere touching and contact concyclicity to
                // 1e-12 relative, on Φ.
                "cp.almost_rhombic" => {
                    assert_eq!(m["exact"], true, "{ctx}: {}", m["failures"]);
                    for k in ["quad_condition", "sphere_touching", "contact_concyclicity"] {
                        assert!(num(m, k, &ctx) <= EXACT, "{ctx}: {k} = {}", m[k]);
                    }
                    let l = num(m, "mean_edge_length", &ctx);
                    for k in ["distance_to_surface", "distance_to_boundary"] {
                        assert!(num(m, k, &ctx) <= EXACT * l, "{ctx}: {k} = {}", m[k]);
                    }
                    assert!(num(m, "min_radius", &ctx) > 0.0, "{ctx}");
                    assert!(num(m, "hybrid_circular_quads", &ctx) > 0.0, "{ctx}");
                }
                "fab.sheets" => {
                    let mu = num(m, "material_use", &ctx);
                    assert!(mu > 0.0 && mu <= 1.0, "{ctx}: material use {mu}");
                    assert!(num(m, "sheets", &ctx) >= 1.0, "{ctx}");
                }
                // Stages of other plugins check their own numbers; here they must at
                // least have run and reported something.
                _ => assert!(m.is_object(), "{ctx}: no metrics"),
            }
            // Every file the stage claims is there, with the recorded size.
            for f in s["files"].as_array().unwrap() {
                let p = dir.path().join(f["path"].as_str().unwrap());
                let len = std::fs::metadata(&p)
                    .unwrap_or_else(|e| panic!("{ctx}: {}: {e}", p.display()))
                    .len();
                assert_eq!(Some(len), f["bytes"].as_u64(), "{ctx}: {}", p.display());
            }
        }
    }
}

/// A CSV file as records of named fields (through the `csv` crate, quoting and all).
fn read_csv(path: &std::path::Path) -> Vec<BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            header
                .iter()
                .cloned()
                .zip(rec.iter().map(String::from))
                .collect()
        })
        .collect()
}

fn f64_of(row: &BTreeMap<String, String>, col: &str) -> f64 {
    row[col]
        .parse()
        .unwrap_or_else(|_| panic!("{col} = {:?} in {row:?}", row[col]))
}

/// Sums agree to round-off: the BOM adds the same numbers in another order.
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

/// Issue 30 item 4: every total of bom.csv and bom_sheets.csv is what the part tables
/// (parts.csv of each sheet set, panels.csv, beams.csv, node_catalogue.csv) give.
fn check_bom_against_part_tables(out: &std::path::Path) {
    let bom = read_csv(&out.join("bom.csv"));
    let sheets = read_csv(&out.join("bom_sheets.csv"));
    let rows = |item: &'static str| bom.iter().filter(move |r| r["item"] == item);
    // Parts: per sheet set and kind, the count of parts.csv rows.
    let sets: Vec<(String, String)> = {
        let mut v: Vec<(String, String)> = sheets
            .iter()
            .map(|r| (r["sheet_set"].clone(), r["folder"].clone()))
            .collect();
        v.dedup();
        v
    };
    assert_eq!(sets.len(), 2, "{sets:?}");
    let mut all_parts = 0;
    for (set, folder) in &sets {
        let parts = read_csv(&out.join(folder).join("parts.csv"));
        all_parts += parts.len();
        let mut by_kind: BTreeMap<&str, usize> = BTreeMap::new();
        for p in &parts {
            *by_kind.entry(p["kind"].as_str()).or_default() += 1;
        }
        let bom_kinds: BTreeMap<&str, usize> = rows("part")
            .filter(|r| &r["sheet_set"] == set)
            .map(|r| (r["family"].as_str(), r["count"].parse().unwrap()))
            .collect();
        assert_eq!(bom_kinds, by_kind, "{set}: part counts");
        // Part types: per family, the type rows partition its parts (every id of
        // parts.csv once) and add up to the family row.
        for family in rows("part").filter(|r| &r["sheet_set"] == set) {
            let kind = family["family"].as_str();
            let types: Vec<_> = rows("part type")
                .filter(|r| &r["sheet_set"] == set && r["family"] == kind)
                .collect();
            assert!(!types.is_empty(), "{set} {kind}: no type rows");
            let mut ids: Vec<&str> = types.iter().flat_map(|r| r["note"].split(';')).collect();
            let mut want: Vec<&str> = parts
                .iter()
                .filter(|p| p["kind"] == kind)
                .map(|p| p["id"].as_str())
                .collect();
            ids.sort_unstable();
            want.sort_unstable();
            assert_eq!(ids, want, "{set} {kind}: the ids of the type rows");
            for r in &types {
                assert_eq!(
                    r["count"].parse::<usize>().unwrap(),
                    r["note"].split(';').count(),
                    "{r:?}"
                );
            }
            let count: usize = types
                .iter()
                .map(|r| r["count"].parse::<usize>().unwrap())
                .sum();
            assert_eq!(count, family["count"].parse::<usize>().unwrap());
            for col in ["length_m", "area_m2", "mass_kg"] {
                let sum: f64 = types.iter().map(|r| f64_of(r, col)).sum();
                assert!(close(sum, f64_of(family, col)), "{set} {kind} types: {col}");
            }
            // Largest types first, and no type is named twice.
            let counts: Vec<usize> = types.iter().map(|r| r["count"].parse().unwrap()).collect();
            assert!(counts.windows(2).all(|w| w[0] >= w[1]), "{counts:?}");
            let mut names: Vec<&str> = types.iter().map(|r| r["type"].as_str()).collect();
            names.dedup();
            assert_eq!(names.len(), types.len());
        }
        // Sheets: as many as parts.csv uses; per sheet the same parts.
        let n_sheets = parts
            .iter()
            .map(|p| p["sheet"].parse::<usize>().unwrap())
            .max()
            .unwrap();
        let bought: usize = rows("sheet")
            .filter(|r| &r["sheet_set"] == set)
            .map(|r| r["count"].parse::<usize>().unwrap())
            .sum();
        assert_eq!(bought, n_sheets, "{set}: sheets to buy");
        let of_set: Vec<_> = sheets.iter().filter(|r| &r["sheet_set"] == set).collect();
        assert_eq!(of_set.len(), n_sheets);
        for r in of_set {
            let mut ids: Vec<&str> = r["part_ids"].split(';').collect();
            let mut want: Vec<&str> = parts
                .iter()
                .filter(|p| p["sheet"] == r["sheet"])
                .map(|p| p["id"].as_str())
                .collect();
            ids.sort_unstable();
            want.sort_unstable();
            assert_eq!(ids, want, "{set} sheet {}", r["sheet"]);
            assert_eq!(r["parts"].parse::<usize>().unwrap(), want.len());
        }
    }
    // Panels: area and cutting length are the sums of panels.csv (triangles: the
    // cutting length is the perimeter); the mass is area x 3 mm x 2660 kg/m3.
    let panels = read_csv(&out.join("fab/panels.csv"));
    let panel_row = rows("part").find(|r| r["family"] == "panel").unwrap();
    let area: f64 = panels.iter().map(|p| f64_of(p, "area_m2")).sum();
    let perimeter: f64 = panels.iter().map(|p| f64_of(p, "perimeter_m")).sum();
    assert!(
        close(f64_of(panel_row, "area_m2"), area),
        "{panel_row:?} vs {area}"
    );
    assert!(
        close(f64_of(panel_row, "length_m"), perimeter),
        "{panel_row:?} vs {perimeter}"
    );
    assert!(
        close(f64_of(panel_row, "mass_kg"), area * 0.003 * 2660.0),
        "{panel_row:?}"
    );
    assert_eq!(panel_row["thickness_mm"], "3");
    // Panels of one type are one shape within fab.bom's type_tolerance (0.5 mm by
    // default): with every corner within 0.5 mm of the type's first panel, perimeters
    // differ by at most 2 x 3 x 0.5 mm and areas by at most perimeter x 0.5 mm (plus
    // the 0.5² term).
    let tol = 0.0005;
    let by_id: BTreeMap<&str, &BTreeMap<String, String>> =
        panels.iter().map(|p| (p["id"].as_str(), p)).collect();
    let mut typed = 0;
    for t in rows("part type").filter(|r| r["family"] == "panel") {
        let ids: Vec<&str> = t["note"].split(';').collect();
        let first = by_id[ids[0]];
        let (p0, a0) = (f64_of(first, "perimeter_m"), f64_of(first, "area_m2"));
        for id in &ids {
            let p = by_id[id];
            assert!(
                (f64_of(p, "perimeter_m") - p0).abs() <= 6.0 * tol,
                "{id} vs {}",
                ids[0]
            );
            assert!(
                (f64_of(p, "area_m2") - a0).abs() <= p0 * tol + tol * tol,
                "{id} vs {}",
                ids[0]
            );
        }
        typed += ids.len();
    }
    assert_eq!(typed, panels.len());
    // Beams and nodes: beams.csv and the node catalogue.
    let beams = read_csv(&out.join("beams/beams.csv"));
    let beam_row = rows("beam").next().unwrap();
    assert_eq!(beam_row["count"].parse::<usize>().unwrap(), beams.len());
    let length: f64 = beams.iter().map(|b| f64_of(b, "length_m")).sum();
    assert!(close(f64_of(beam_row, "length_m"), length));
    let catalogue: BTreeMap<String, String> = read_csv(&out.join("beams/node_catalogue.csv"))
        .into_iter()
        .map(|r| (r["type"].clone(), r["count"].clone()))
        .collect();
    let node_rows: BTreeMap<String, String> = rows("node")
        .map(|r| (r["family"].clone(), r["count"].clone()))
        .collect();
    assert_eq!(node_rows, catalogue);
    // Totals: the sums of the part and sheet rows.
    let total = |family: &str| rows("total").find(|r| r["family"] == family).unwrap();
    let (tp, ts) = (total("parts"), total("sheets"));
    assert_eq!(tp["count"].parse::<usize>().unwrap(), all_parts);
    for col in ["length_m", "area_m2", "mass_kg"] {
        let sum: f64 = rows("part").map(|r| f64_of(r, col)).sum();
        assert!(close(f64_of(tp, col), sum), "total parts {col}");
        let sum: f64 = rows("sheet").map(|r| f64_of(r, col)).sum();
        assert!(close(f64_of(ts, col), sum), "total sheets {col}");
    }
    // Every part is cut from a bought sheet: bought area and mass are at least the parts'.
    assert!(f64_of(ts, "area_m2") >= f64_of(tp, "area_m2"));
    assert!(close(f64_of(ts, "length_m"), f64_of(tp, "length_m")));
}

/// Issue 30 item 6: the console summary and the manifest point to the files each
/// recipient gets, and every listed file exists.
fn check_deliverables(report: &cpmesh_pipeline::RunReport, out: &std::path::Path) {
    let text = report.summary_text();
    for needle in [
        "for the CNC shop (cutting, ordering): ",
        "fab/panels/cut_sheets.pdf",
        "bom.csv",
        "for the structural engineer: ",
        "beams/node_types.pdf",
        "beams/node_type_members.csv",
    ] {
        assert!(
            text.contains(needle),
            "{needle:?} not in the summary:\n{text}"
        );
    }
    // Every PDF (cut sheets, node types, bill of materials) passes qpdf --check.
    let have_qpdf = std::process::Command::new("qpdf")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        have_qpdf || std::env::var_os("CI").is_none(),
        "qpdf is required under CI"
    );
    let pdfs: Vec<String> = cpmesh_e2e::read_tree(out)
        .into_keys()
        .filter(|p| p.ends_with(".pdf"))
        .collect();
    assert!(pdfs.len() >= 4, "{pdfs:?}");
    for pdf in pdfs.iter().filter(|_| have_qpdf) {
        let run = std::process::Command::new("qpdf")
            .arg("--check")
            .arg(out.join(pdf))
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "qpdf --check {pdf}: {}",
            String::from_utf8_lossy(&run.stdout)
        );
    }
    let manifest: Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    let list = manifest["deliverables"].as_array().unwrap();
    let recipients: Vec<&str> = list.iter().map(|d| d["for"].as_str().unwrap()).collect();
    assert_eq!(recipients, ["workshop", "architect", "engineer"]);
    for d in list {
        for f in d["files"].as_array().unwrap() {
            let f = f.as_str().unwrap();
            let path = f.split(" (").next().unwrap();
            assert!(out.join(path).exists(), "{f} listed but not written");
        }
    }
}

/// The spheres stage writes what it documents, and the 3D DXF has true circles.
#[test]
fn default_pipeline_writes_the_packing_files() {
    let dir = tempfile::tempdir().unwrap();
    let report = run_config(None, dir.path());
    // The same run's bill of materials and deliverables (one default run for all).
    check_bom_against_part_tables(dir.path());
    check_deliverables(&report, dir.path());
    let faces = report
        .metric("patch", "faces")
        .and_then(Value::as_u64)
        .unwrap();
    // The default must stay small enough to run in about a second.
    assert!((400..=1000).contains(&faces), "default has {faces} faces");
    let sp = dir.path().join("spheres");
    let dxf = std::fs::read_to_string(sp.join("packing_3d.dxf")).unwrap();
    let vertices = report
        .metric("spheres", "spheres")
        .and_then(Value::as_u64)
        .unwrap();
    // One CIRCLE per incircle and one per sphere; the layers are named.
    assert_eq!(dxf.matches("\nCIRCLE\n").count() as u64, faces + vertices);
    for layer in ["INCIRCLES", "SPHERES", "CONTACTS"] {
        assert!(dxf.contains(&format!("\n{layer}\n")), "no layer {layer}");
    }
    let obj = std::fs::read_to_string(sp.join("spheres.obj")).unwrap();
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("g S")).count() as u64,
        vertices
    );
    let inc = std::fs::read_to_string(sp.join("incircles.obj")).unwrap();
    assert_eq!(
        inc.lines().filter(|l| l.starts_with("g P")).count() as u64,
        faces
    );
    let csv = std::fs::read_to_string(sp.join("contacts.csv")).unwrap();
    // The default job is in metres.
    assert!(csv.starts_with("id,vertex_a,vertex_b,face_a,face_b,x_m,y_m,z_m,mismatch_rel\r\n"));
    // The 3D DXF is drawn in the export unit (mm) like the sheets: $INSUNITS 4, and
    // the first sphere's radius from spheres.csv (m) appears ×1000 as a CIRCLE radius.
    assert!(
        dxf.contains("$INSUNITS\n 70\n4\n"),
        "packing_3d.dxf declares mm"
    );
    let spheres = std::fs::read_to_string(sp.join("spheres.csv")).unwrap();
    let first = spheres.lines().nth(1).unwrap();
    let r_m: f64 = first.split(',').nth(4).unwrap().parse().unwrap();
    let radii: Vec<f64> = dxf
        .split("\n 40\n")
        .skip(1)
        .filter_map(|t| t.lines().next()?.trim().parse().ok())
        .collect();
    assert!(
        radii
            .iter()
            .any(|r| (r - 1000.0 * r_m).abs() <= 1e-6 * 1000.0 * r_m),
        "no CIRCLE of radius {} mm",
        1000.0 * r_m
    );
    assert!(dir.path().join("cp_mesh.obj").is_file());
    // The issue's bar: the default's triangular panels use ≥ 75 % of the sheets.
    let mu = report
        .metric("sheets", "material_use")
        .and_then(Value::as_f64)
        .unwrap();
    assert!(mu >= 0.75, "panel material use {mu}");
    assert!(dir.path().join("fab/panels/cut_sheets.pdf").is_file());
}

/// Every DXF the default pipeline writes (3D packing, cut sheets) opens in ezdxf's strict
/// reader with an audit that reports no error and applies no fix.
#[test]
fn every_dxf_of_the_default_pipeline_passes_ezdxf() {
    let have_ezdxf = std::process::Command::new("python3")
        .args(["-c", "import ezdxf"])
        .status()
        .is_ok_and(|s| s.success());
    if !have_ezdxf {
        assert!(
            std::env::var_os("CI").is_none(),
            "ezdxf is required under CI"
        );
        eprintln!("skipping: python3 with ezdxf not installed");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    run_config(None, dir.path());
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../crates/export/tests/check_dxf.py");
    let mut stack = vec![dir.path().to_path_buf()];
    let mut checked = 0;
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "dxf") {
                let out = std::process::Command::new("python3")
                    .arg(&script)
                    .arg(&p)
                    .output()
                    .unwrap();
                assert!(
                    out.status.success(),
                    "{}: {}",
                    p.display(),
                    String::from_utf8_lossy(&out.stdout)
                );
                let text = String::from_utf8_lossy(&out.stdout);
                assert!(
                    text.contains("errors 0") && text.contains("fixes 0"),
                    "{}: {text}",
                    p.display()
                );
                checked += 1;
            }
        }
    }
    assert!(
        checked >= 2,
        "expected the 3D packing and at least one cut sheet, checked {checked}"
    );
}

/// Every part of every shipped config (and the embedded default) is cut exactly once
/// over the whole run: its id is in exactly one row of all the runs' `parts.csv`
/// files and labelled on exactly one sheet DXF, the sheet that row names. In the
/// default every triangle panel and every beam plate is among them.
#[test]
fn every_part_is_on_exactly_one_sheet_of_the_run() {
    let mut configs: Vec<Option<std::path::PathBuf>> =
        config_files().into_iter().map(Some).collect();
    configs.push(None);
    for config in configs {
        let name = format!("{config:?}");
        let dir = tempfile::tempdir().unwrap();
        let report = run_config(config.as_deref(), dir.path());
        // (id → sheet file) for every part row; the DXF texts of every sheet file.
        let mut rows: Vec<(String, String)> = Vec::new();
        let mut sheet_texts: Vec<(String, String)> = Vec::new();
        for s in report.stages.iter().filter(|s| s.name == "fab.sheets") {
            let csv = s.files.iter().find(|f| f.path.ends_with("parts.csv"));
            let csv = csv.unwrap_or_else(|| panic!("{name}: {} wrote no parts.csv", s.id));
            let folder = csv.path.trim_end_matches("parts.csv").to_string();
            let text = std::fs::read_to_string(dir.path().join(&csv.path)).unwrap();
            let mut lines = text.lines();
            let header: Vec<&str> = lines.next().unwrap().split(',').collect();
            let col = |c: &str| header.iter().position(|h| *h == c).unwrap();
            let (id_col, sheet_col) = (col("id"), col("sheet"));
            let sheet_files: Vec<&str> = s
                .files
                .iter()
                .map(|f| f.path.as_str())
                .filter(|p| p.ends_with(".dxf"))
                .collect();
            for l in lines {
                let cells: Vec<&str> = l.split(',').collect();
                let sheet: usize = cells[sheet_col].parse().unwrap();
                // Sheet files are numbered as parts.csv numbers sheets, padded to the count.
                let file = format!(
                    "{folder}sheets/sheet_{}.dxf",
                    cpmesh_fab::IdFormat::number(sheet - 1, sheet_files.len())
                );
                assert!(sheet_files.contains(&file.as_str()), "{name}: no {file}");
                rows.push((cells[id_col].to_string(), file));
            }
            for f in sheet_files {
                sheet_texts.push((
                    f.to_string(),
                    std::fs::read_to_string(dir.path().join(f)).unwrap(),
                ));
            }
        }
        let mut count: BTreeMap<&str, usize> = BTreeMap::new();
        for (id, _) in &rows {
            *count.entry(id).or_default() += 1;
        }
        let twice: Vec<_> = count.iter().filter(|(_, n)| **n > 1).collect();
        assert!(
            twice.is_empty(),
            "{name}: parts cut more than once: {twice:?}"
        );
        for (id, file) in &rows {
            let on: Vec<&str> = sheet_texts
                .iter()
                .filter(|(_, t)| t.contains(&format!("\n{id}\n")))
                .map(|(f, _)| f.as_str())
                .collect();
            assert_eq!(on, [file.as_str()], "{name}: label {id}");
        }
        if config.is_none() {
            let metric =
                |stage: &str, k: &str| report.metric(stage, k).and_then(Value::as_u64).unwrap();
            let made = metric("panels", "parts") + metric("beams", "beams");
            assert_eq!(
                rows.len() as u64,
                made,
                "{name}: every panel and plate once"
            );
            // The same ids name the parts in the 3D models (one OBJ group per part;
            // hexdual.obj also has a group per node axis, N…, which is not a cut part).
            let mut groups: Vec<String> = ["fab/panels.obj", "beams/hexdual.obj"]
                .iter()
                .flat_map(|f| {
                    std::fs::read_to_string(dir.path().join(f))
                        .unwrap()
                        .lines()
                        .filter_map(|l| l.strip_prefix("g ").map(str::to_string))
                        .filter(|g| !g.starts_with('N'))
                        .collect::<Vec<_>>()
                })
                .collect();
            groups.sort();
            let mut ids: Vec<String> = rows.iter().map(|(id, _)| id.clone()).collect();
            ids.sort();
            assert_eq!(groups, ids, "{name}: OBJ groups and sheet parts");
        }
    }
}

/// Issue 9 item 4: the same id in the CSV and in the 3D DXF model. In the default run
/// every id of panels.csv, beams.csv, nodes.csv, vertex_nodes.csv and spheres.csv is
/// exactly one TEXT on layer ID of its 3D DXF (as ezdxf reads it; the panel ids also
/// at the incircles of packing_3d.dxf), and that layer holds no other ids of that kind.
#[test]
fn every_csv_id_is_a_text_in_its_3d_dxf() {
    let have_ezdxf = std::process::Command::new("python3")
        .args(["-c", "import ezdxf"])
        .status()
        .is_ok_and(|s| s.success());
    if !have_ezdxf {
        assert!(
            std::env::var_os("CI").is_none(),
            "ezdxf is required under CI"
        );
        eprintln!("skipping: python3 with ezdxf not installed");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    run_config(None, dir.path());
    let ids_of = |csv: &str| -> Vec<String> {
        let text = std::fs::read_to_string(dir.path().join(csv)).unwrap();
        text.lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().to_owned())
            .collect()
    };
    let texts_of = |dxf: &str| -> Vec<String> {
        let out = std::process::Command::new("python3")
            .arg("-c")
            .arg(
                "import sys, ezdxf\n\
                 for e in ezdxf.readfile(sys.argv[1]).modelspace().query('TEXT[layer==\"ID\"]'):\n    print(e.dxf.text)",
            )
            .arg(dir.path().join(dxf))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{dxf}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(str::to_owned)
            .collect()
    };
    for (csv, dxf, prefix) in [
        ("fab/panels.csv", "fab/panels_3d.dxf", "P"),
        ("beams/beams.csv", "beams/hexdual_3d.dxf", "B"),
        ("beams/nodes.csv", "beams/hexdual_3d.dxf", "N"),
        ("beams/vertex_nodes.csv", "beams/hexdual_3d.dxf", "V"),
        ("spheres/spheres.csv", "spheres/packing_3d.dxf", "S"),
        ("fab/panels.csv", "spheres/packing_3d.dxf", "P"),
    ] {
        let mut ids = ids_of(csv);
        assert!(!ids.is_empty(), "{csv}: no ids");
        assert!(
            ids.iter().all(|i| i.starts_with(prefix)),
            "{csv}: {:?}",
            &ids[..3]
        );
        let mut texts: Vec<String> = texts_of(dxf)
            .into_iter()
            .filter(|t| t.starts_with(prefix))
            .collect();
        ids.sort();
        texts.sort();
        assert_eq!(texts, ids, "{dxf} vs {csv}");
    }
}

/// The closed LWPOLYLINE outlines of `layer` in a DXF file, as (x, y) points.
fn dxf_polylines(dxf: &str, layer: &str) -> Vec<Vec<[f64; 2]>> {
    let lines: Vec<&str> = dxf.lines().map(str::trim).collect();
    let mut out = Vec::new();
    let mut k = 0;
    while k + 1 < lines.len() {
        if lines[k] == "0" && lines[k + 1] == "LWPOLYLINE" {
            let (mut lay, mut pts, mut x) = ("", Vec::new(), f64::NAN);
            let mut j = k + 2;
            while j + 1 < lines.len() && lines[j] != "0" {
                match lines[j] {
                    "8" => lay = lines[j + 1],
                    "10" => x = lines[j + 1].parse().unwrap(),
                    "20" => pts.push([x, lines[j + 1].parse::<f64>().unwrap()]),
                    _ => {}
                }
                j += 2;
            }
            if lay == layer {
                out.push(pts);
            }
            k = j;
        } else {
            k += 1;
        }
    }
    out
}

/// On every cut sheet DXF of the default job's panels, as written: every CUT outline
/// lies inside the 10 mm margin of the sheet (its REFERENCE rectangle) and no two
/// come closer than the 3 mm spacing. Tolerance 1e-6 mm: the DXF prints coordinates
/// to 1e-10 mm, and the nester keeps spacing·(1 + 1e-9) (3e-9 mm) on top.
#[test]
fn default_job_cut_sheets_keep_spacing_and_margins() {
    let config = include_str!("../configs/default.toml");
    assert!(config.contains("margin = \"10 mm\"") && config.contains("spacing = \"3 mm\""));
    let dir = tempfile::tempdir().unwrap();
    let report = run_config(None, dir.path());
    for (stage, folder) in [
        ("sheets", "fab/panels/sheets"),
        ("plate_sheets", "fab/plates/sheets"),
    ] {
        let parts = check_cut_sheets(&dir.path().join(folder), 10.0, 3.0);
        // Each part the stage nested is one CUT outline.
        let nested = report
            .metric(stage, "parts")
            .and_then(Value::as_u64)
            .unwrap();
        assert_eq!(parts as u64, nested, "{stage}");
        // The issue's material target for the default job (benchmark `nest_bench`
        // prints it too): at least 82 % of the bought sheet area holds parts.
        let used = report
            .metric(stage, "bought_material_use")
            .and_then(Value::as_f64)
            .unwrap();
        assert!(
            used >= 0.82,
            "{stage}: {:.1} % of the bought area used",
            100.0 * used
        );
    }
}

/// Reads every cut sheet DXF in `sheets` and checks each CUT outline inside the
/// sheet's margin and every pair at least `spacing` apart (exact polygon distance, to
/// 1e-6 mm, far below any kerf). Returns the number of outlines.
fn check_cut_sheets(sheets: &std::path::Path, margin: f64, spacing: f64) -> usize {
    use cpmesh_fab::geom::{bounds, polygon_distance};
    let tol = 1e-6;
    let mut files: Vec<_> = std::fs::read_dir(sheets)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "dxf"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    let mut parts = 0;
    for f in &files {
        let dxf = std::fs::read_to_string(f).unwrap();
        let sheet = dxf_polylines(&dxf, "REFERENCE");
        let (lo, hi) = bounds(&sheet[0]);
        let cut = dxf_polylines(&dxf, "CUT");
        parts += cut.len();
        let bb: Vec<_> = cut.iter().map(|p| bounds(p)).collect();
        for (i, (a, b)) in bb.iter().enumerate() {
            assert!(
                a[0] >= lo[0] + margin - tol
                    && a[1] >= lo[1] + margin - tol
                    && b[0] <= hi[0] - margin + tol
                    && b[1] <= hi[1] - margin + tol,
                "{}: outline {i} outside the margin: {a:?} {b:?}",
                f.display()
            );
            for j in i + 1..cut.len() {
                let (c, d) = bb[j];
                // Bounding boxes farther apart than the spacing cannot be closer.
                if c[0] > b[0] + spacing
                    || d[0] < a[0] - spacing
                    || c[1] > b[1] + spacing
                    || d[1] < a[1] - spacing
                {
                    continue;
                }
                let dist = polygon_distance(&cut[i], &cut[j]);
                assert!(
                    dist >= spacing - tol,
                    "{}: outlines {i} and {j} are {dist} mm apart",
                    f.display()
                );
            }
        }
    }
    parts
}
