//! `fab.panels` and `fab.sheets` in a real pipeline run, on a converged CP mesh.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use cpmesh_export::RecordingSink;
use cpmesh_fab::{FlatPart, PartSet, Report, ReportFigure, ReportTable};
use cpmesh_pipeline::{
    ArtifactKind, OptionSpec, Pipeline, Registry, RunOptions, SlotSpec, Source, Stage,
    StageContext, StageError, run,
};
use cpmesh_surface::demo::Connectivity;

/// Stands in for the beams stage: a few plates and a report with a chart, a key plan
/// and a table.
struct Plates;
impl Stage for Plates {
    fn name(&self) -> &'static str {
        "test.plates"
    }
    fn summary(&self) -> &'static str {
        "plates and a report"
    }
    fn options(&self) -> &'static [OptionSpec] {
        &[]
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[
            SlotSpec::required("plates", ArtifactKind::Parts, "plates"),
            SlotSpec::required("report", ArtifactKind::Tables, "report"),
        ];
        S
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let parts = (0..12)
            .map(|i| FlatPart {
                id: format!("B{:04}", i + 1),
                kind: "plate".into(),
                outline: vec![[0.0, 0.0], [2.0, 0.0], [1.9, 0.3], [0.1, 0.3]],
                engrave_circles: vec![],
                engrave_lines: vec![[[0.2, 0.15], [1.8, 0.15]]],
                drill_marks: vec![[0.3, 0.15], [1.7, 0.15]],
                flatness_error: 0.0,
                arcs: Vec::new(),
            })
            .collect();
        let mut plan = RecordingSink::new();
        {
            use cpmesh_export::{DrawingSink, Layer, Point2};
            plan.begin_sheet("plan", 50.0, 50.0);
            plan.line(
                Layer::Reference,
                Point2::new(0.0, 0.0),
                Point2::new(50.0, 50.0),
            );
            plan.end_sheet();
        }
        let mut fig = RecordingSink::new();
        {
            use cpmesh_export::{DrawingSink, Layer, Point2};
            fig.begin_sheet("hist", 100.0, 50.0);
            fig.line(
                Layer::Reference,
                Point2::new(0.0, 0.0),
                Point2::new(100.0, 0.0),
            );
            fig.polyline(
                Layer::Custom("BARS"),
                &[
                    Point2::new(10.0, 0.0),
                    Point2::new(10.0, 40.0),
                    Point2::new(20.0, 40.0),
                    Point2::new(20.0, 0.0),
                ],
                true,
            );
            fig.end_sheet();
        }
        let report = Report {
            tables: vec![ReportTable {
                title: "Node types".into(),
                header: vec!["type".into(), "count".into()],
                rows: vec![
                    vec!["T1".into(), "300".into()],
                    vec!["T2".into(), "31".into()],
                ],
            }],
            figures: vec![
                ReportFigure {
                    title: "Angle histogram".into(),
                    drawing: fig.finish().map_err(StageError::other)?.remove(0),
                    role: cpmesh_fab::FigureRole::Chart,
                },
                ReportFigure {
                    title: "Key plan: plan view".into(),
                    drawing: plan.finish().map_err(StageError::other)?.remove(0),
                    role: cpmesh_fab::FigureRole::KeyPlan,
                },
            ],
            lines: vec!["max torsion angle: 1e-13 deg".into()],
        };
        ctx.output("plates", PartSet { parts })?;
        ctx.output("report", report)
    }
}

fn registry() -> Registry {
    let mut r = Registry::new();
    // Stands in for `mesh.patch` + `cp.optimize`: the demo CP mesh (10 rings, 600 faces).
    const CP_SLOT: &[SlotSpec] = &[SlotSpec::required("cp", ArtifactKind::CpMesh, "cp")];
    let cp = cpmesh_cp::demo_cp_mesh(10, Connectivity::Regular, 1).expect("demo CP mesh");
    r.add(Box::new(Source::new("test.cp", CP_SLOT, Arc::new(cp))));
    r.add(Box::new(Plates));
    cpmesh_plugin_sheets::register(&mut r);
    r
}

fn require(tool: &str, probe: &mut Command) -> bool {
    let ok = probe.output().map(|o| o.status.success()).unwrap_or(false);
    if !ok {
        if std::env::var_os("CI").is_some() {
            panic!("{tool} is required under CI but not available");
        }
        eprintln!("SKIPPED: {tool} not available (set CI=1 to make this a failure)");
    }
    ok
}

fn check_dxf_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../crates/export/tests/check_dxf.py")
}

const CONFIG: &str = r#"
[project]
name = "sheets-test"
units = "mm"
revision = "C"
date = "2026-12-01"

[[stage]]
run = "test.cp"

[[stage]]
run = "fab.panels"

[[stage]]
run = "test.plates"

[[stage]]
run = "fab.sheets"
inputs = { parts = ["panels", "plates"], reports = ["plates.report"] }
# The demo mesh is about 48 units across: sheets to its scale (bare numbers are model units).
[stage.options]
sheet_width = 25.0
sheet_height = 12.5
margin = 0.1
spacing = 0.03
label_height = 0.25
material = "aluminium 5754"
thickness = "3 mm"

# The plates once more on their own sheets, given the same report: its key plan is
# printed once, in the first PDF; this one names where it is.
[[stage]]
run = "fab.sheets"
id = "plate_sheets"
dir = "plates"
inputs = { parts = ["plates"], reports = ["plates.report"] }
[stage.options]
sheet_width = 25.0
sheet_height = 12.5
margin = 0.1
spacing = 0.03
"#;

#[test]
fn panels_and_sheets_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("p.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let resolved = Pipeline::parse_file(&cfg)
        .unwrap()
        .resolve(&registry())
        .unwrap();
    let opts = RunOptions {
        quiet: true,
        program_version: "0".into(),
        ..Default::default()
    };
    let report = run(&resolved, &opts).unwrap();
    let out = dir.path().join("out/sheets-test");

    assert_eq!(
        report.metric("panels", "parts"),
        Some(&serde_json::json!(600))
    );
    let err = report
        .metric("panels", "max_flattening_error")
        .unwrap()
        .as_f64()
        .unwrap();
    assert!(err <= 1e-12, "flattening error {err}");
    let obj = std::fs::read_to_string(out.join("panels.obj")).unwrap();
    assert_eq!(obj.matches("\ng P").count(), 600);
    check_panels_csv(&out.join("panels.csv"));

    let m = |k: &str| report.metric("sheets", k).cloned().unwrap();
    let sheets = m("sheets").as_u64().unwrap() as usize;
    assert_eq!(m("parts"), serde_json::json!(612));
    let use_ = m("material_use").as_f64().unwrap();
    eprintln!(
        "panels + 12 plates: {sheets} sheets, material use {use_:.4}, used-area {:.4}, {:?}",
        m("used_area_material_use"),
        m("seconds")
    );
    // 600 CP panels alone reach 0.787 (crates/fab tests); 12 plates barely change it.
    assert!(use_ >= 0.75, "material use {use_}");

    let parts_csv = std::fs::read_to_string(out.join("parts.csv")).unwrap();
    let lines: Vec<&str> = parts_csv.lines().collect();
    // Plain CSV: the header on the first line; its documentation in tables.md.
    assert_eq!(lines[0], "id,kind,sheet,x_mm,y_mm,rotation_deg,sheet_use");
    assert_eq!(lines.len(), 613);
    assert!(lines[1].starts_with("P001,panel,")); // 600 panels: three digits
    assert!(lines[612].starts_with("B0012,plate,"));
    let dict = std::fs::read_to_string(out.join("tables.md")).unwrap();
    let documented = cpmesh_fab::documented_headers(&dict);
    let parts_doc = documented.iter().find(|(f, _)| f == "parts.csv").unwrap();
    assert_eq!(parts_doc.1.join(","), lines[0]);
    // sheet_use is the part area of the row's sheet over the sheet's whole area.
    let per_sheet = m("sheet_use");
    let first: f64 = lines[1].rsplit(',').next().unwrap().parse().unwrap();
    let sheet: usize = lines[1].split(',').nth(2).unwrap().parse().unwrap();
    let expect = per_sheet[sheet - 1]["use_fraction"].as_f64().unwrap();
    assert!((first - expect).abs() <= 5e-5, "{first} vs {expect}"); // 4 decimals in the CSV
    assert!(m("sheets").as_u64() >= m("sheets_lower_bound").as_u64());

    let first_sheet = format!(
        "sheets/sheet_{}.dxf",
        cpmesh_fab::IdFormat::number(0, sheets)
    );
    for s in 1..=sheets {
        let n = cpmesh_fab::IdFormat::number(s - 1, sheets);
        assert!(out.join(format!("sheets/sheet_{n}.dxf")).is_file());
    }
    assert!(
        !out.join(format!(
            "sheets/sheet_{}.dxf",
            cpmesh_fab::IdFormat::number(sheets, sheets)
        ))
        .exists()
    );
    if require(
        "python3 with ezdxf",
        Command::new("python3").args(["-c", "import ezdxf"]),
    ) {
        let f = out.join(&first_sheet);
        let o = Command::new("python3")
            .arg(check_dxf_script())
            .arg(&f)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success(),
            "{text}{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            text.contains("insunits 4\n") && text.contains("errors 0\nfixes 0\n"),
            "{text}"
        );
    }
    if require(
        "librecad",
        Command::new("sh").args(["-c", "command -v librecad"]),
    ) {
        // LibreCAD ignores `-o` for one input; `-t` names the PDF after the DXF.
        let pdf_dir = dir.path().join("librecad");
        std::fs::create_dir(&pdf_dir).unwrap();
        let o = Command::new("librecad")
            .env("QT_QPA_PLATFORM", "offscreen")
            .args(["dxf2pdf", "-a", "-t"])
            .arg(&pdf_dir)
            .arg(out.join(&first_sheet))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(
            pdf_dir.join(
                first_sheet
                    .trim_start_matches("sheets/")
                    .replace(".dxf", ".pdf"),
            ),
        )
        .expect("librecad wrote no PDF");
        // An empty page is about 1 kB; 75 drawn panels make it far larger.
        assert!(
            bytes.starts_with(b"%PDF") && bytes.len() > 10_000,
            "{} bytes",
            bytes.len()
        );
    }
    let pdf = out.join("cut_sheets.pdf");
    if require("qpdf", Command::new("qpdf").arg("--version")) {
        let o = Command::new("qpdf")
            .arg("--check")
            .arg(&pdf)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
        let n = Command::new("qpdf")
            .args(["--show-npages"])
            .arg(&pdf)
            .output()
            .unwrap();
        let pages: usize = String::from_utf8_lossy(&n.stdout).trim().parse().unwrap();
        // Cover, summary, sheet list, key plan, a page per sheet, the histogram and
        // the node-type table.
        assert_eq!(pages, sheets + 6);
        let o = Command::new("qpdf")
            .arg("--check")
            .arg(out.join("plates/cut_sheets.pdf"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    }
    if require(
        "pdftotext (poppler-utils)",
        Command::new("pdftotext").arg("-v"),
    ) {
        check_pdf_order(&pdf, sheets, PLAN_HERE);
        let plate_sheets = report
            .metric("plate_sheets", "sheets")
            .and_then(serde_json::Value::as_u64)
            .unwrap() as usize;
        check_pdf_order(
            &out.join("plates/cut_sheets.pdf"),
            plate_sheets,
            "in cut_sheets.pdf (sheet set `sheets`)",
        );
    }
}

/// What the first PDF's cover says about its own key plan.
const PLAN_HERE: &str = "in this PDF, the 1 pages after the sheet list";

/// The page texts of a PDF (pdftotext ends every page with a form feed).
fn pdf_pages(pdf: &Path) -> Vec<String> {
    let o = Command::new("pdftotext")
        .args(["-layout"])
        .arg(pdf)
        .arg("-")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let mut pages: Vec<String> = text.split('\u{c}').map(str::to_owned).collect();
    if pages.last().is_some_and(|p| p.trim().is_empty()) {
        pages.pop();
    }
    pages
}

/// Issue 28 item 7: the PDF in reading order. Cover and summary, sheet list, the key
/// plan once (`key_plan` says where it is: here, or the other PDF that printed it),
/// the `sheets` sheet pages with full title blocks, then the chart and the table.
fn check_pdf_order(pdf: &Path, sheets: usize, key_plan: &str) {
    let pages = pdf_pages(pdf);
    let name = pdf.display();
    let squash = |p: &str| p.split_whitespace().collect::<Vec<_>>().join(" ");
    let has = |i: usize, needle: &str| {
        assert!(
            squash(&pages[i]).contains(needle),
            "{name} page {}: no {needle:?} in\n{}",
            i + 1,
            pages[i]
        )
    };
    // Cover: job, date, revision, units, material, thickness, sheets to buy, key plan.
    for needle in [
        "sheets-test: cut sheets",
        "date 2026-12-01",
        "revision C",
        "model units mm",
        "sheets to buy",
        "key plan",
        key_plan,
    ] {
        has(0, needle);
    }
    has(1, "Summary");
    has(1, &format!("Key plan: {key_plan}"));
    has(2, "Sheets");
    let here = key_plan == PLAN_HERE;
    // The key plan's figure, or a page naming the PDF it is in; never both.
    if here {
        has(3, "Key plan: plan view");
    } else {
        has(3, &format!("is printed once per job: {key_plan}"));
    }
    for (i, p) in pages.iter().enumerate().filter(|(i, _)| *i != 3) {
        assert!(!p.contains("Key plan: plan view"), "{name} page {}", i + 1);
    }
    let first_sheet = 4;
    for k in 0..sheets {
        let i = first_sheet + k;
        for needle in [
            "STOCK",
            "25 x 12.5 mm",
            "MATERIAL",
            "THICKNESS",
            "DATE",
            "2026-12-01",
            "REV",
            &format!("of {sheets})"),
        ] {
            has(i, needle);
        }
        has(i, &format!("({} of {sheets})", k + 1));
    }
    if here {
        has(first_sheet, "aluminium 5754");
        has(first_sheet, "3 mm");
    }
    let after = first_sheet + sheets;
    has(after, "Angle histogram");
    has(after + 1, "Node types");
    assert_eq!(pages.len(), after + 2, "{name}: pages after the table");
}

#[test]
fn optional_slots_stay_empty_unless_named() {
    // Only the required `parts` is wired by kind; `more_parts` and the reports are
    // not filled with the same plates and report behind the config's back.
    let cfg = "[[stage]]\nrun = \"test.plates\"\n\n[[stage]]\nrun = \"fab.sheets\"\n";
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("q.toml");
    std::fs::write(&p, cfg).unwrap();
    let resolved = Pipeline::parse_file(&p)
        .unwrap()
        .resolve(&registry())
        .unwrap();
    let report = run(
        &resolved,
        &RunOptions {
            quiet: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(
        report.metric("sheets", "parts"),
        Some(&serde_json::json!(12))
    );
    assert_eq!(
        report.metric("sheets", "reports"),
        Some(&serde_json::json!(0))
    );
}

/// Configs written before `parts` and `reports` were lists still resolve, with the
/// same wiring.
#[test]
fn older_single_slots_still_resolve() {
    let stages = "[[stage]]\nrun = \"test.cp\"\n\n[[stage]]\nrun = \"fab.panels\"\n\n[[stage]]\nrun = \"test.plates\"\n\n[[stage]]\nrun = \"fab.sheets\"\n";
    let wiring = |inputs: &str| {
        let cfg = format!("{stages}inputs = {inputs}\n");
        let resolved = Pipeline::parse(&cfg, "old.toml")
            .unwrap()
            .resolve(&registry())
            .unwrap();
        let s = &resolved.stages()[3];
        let mut w: Vec<String> = s
            .inputs()
            .iter()
            .filter_map(|(_, w)| w.as_ref().map(|w| w.to_string()))
            .collect();
        w.sort();
        w
    };
    let old =
        wiring("{ parts = \"panels\", more_parts = \"plates\", report_1 = \"plates.report\" }");
    let new = wiring("{ parts = [\"panels\", \"plates\"], reports = [\"plates.report\"] }");
    assert!(old.contains(&"panels.panels".to_string()), "{old:?}");
    assert!(old.contains(&"plates.plates".to_string()), "{old:?}");
    // The old form leaves report_2/3 to the default wiring; both name the same sets.
    for w in &new {
        assert!(old.contains(w), "{w} missing from {old:?}");
    }
}

#[test]
fn margin_too_large_is_reported_at_resolve_time() {
    let cfg = "[[stage]]\nrun = \"test.plates\"\n\n[[stage]]\nrun = \"fab.sheets\"\noptions = { sheet_width = 1.0, margin = 0.6 }\n";
    let err = Pipeline::parse(cfg, "bad.toml")
        .unwrap()
        .resolve(&registry())
        .unwrap_err();
    assert!(
        err.to_string().contains("margin 0.6 leaves no usable area"),
        "{err}"
    );
}

/// A zero or negative kerf or margin is refused when the config is resolved (so
/// `cpmesh check` says it and a run writes nothing), naming the option.
#[test]
fn zero_or_negative_spacing_and_margin_are_refused_at_resolve_time() {
    for (opts, name) in [
        ("spacing = 0.0", "spacing"),
        ("spacing = \"-3 mm\"", "spacing"),
        ("margin = \"0 mm\"", "margin"),
        ("margin = -0.01", "margin"),
    ] {
        let cfg = format!(
            "[[stage]]\nrun = \"test.plates\"\n\n[[stage]]\nrun = \"fab.sheets\"\noptions = {{ {opts} }}\n"
        );
        let err = Pipeline::parse(&cfg, "bad.toml")
            .unwrap()
            .resolve(&registry())
            .unwrap_err()
            .to_string();
        // A negative value already fails the option list's inclusive minimum of 0.
        assert!(
            err.contains(&format!("`{name}`"))
                && (err.contains("must be > 0") || err.contains("below the minimum 0")),
            "{opts}: {err}"
        );
        assert!(
            err.contains("bad.toml:6:"),
            "{opts}: where it is written: {err}"
        );
    }
}

/// panels.csv against the mesh: neighbours are the faces across each edge (edge k
/// from corner k to k+1), and the dihedral angles, recomputed here from the opposite
/// vertices projected onto the plane orthogonal to the edge (a different formula from
/// the writer's normals), agree to round-off.
fn check_panels_csv(path: &Path) {
    let cp = cpmesh_cp::demo_cp_mesh(10, Connectivity::Regular, 1).expect("demo CP mesh");
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.starts_with("id,face,"), "plain CSV: the header first");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header[..5],
        [
            "id",
            "face",
            "area_mm2",
            "incircle_radius_mm",
            "perimeter_mm"
        ]
    );
    // Every column is documented, in order, in the folder's data dictionary.
    let dict = std::fs::read_to_string(path.with_file_name("tables.md")).unwrap();
    let documented = cpmesh_fab::documented_headers(&dict);
    let (_, names) = documented.iter().find(|(f, _)| f == "panels.csv").unwrap();
    assert_eq!(names, &header);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 600);
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let id_of = |f: usize| rows[f][0];
    let p = &cp.positions;
    let mut interior = 0;
    for (f, (row, t)) in rows.iter().zip(&cp.triangles).enumerate() {
        assert_eq!(row.len(), header.len());
        assert_eq!(row[1], (f + 1).to_string(), "1-based face number");
        for k in 0..3 {
            let (i, j) = (t[k], t[(k + 1) % 3]);
            let other = cp
                .triangles
                .iter()
                .position(|u| u != t && u.contains(&i) && u.contains(&j));
            let nb = row[col(&format!("edge_{}_neighbour", k + 1))];
            let dihedral = row[col(&format!("edge_{}_dihedral_deg", k + 1))];
            let bevel = row[col(&format!("edge_{}_bevel_deg", k + 1))];
            let Some(g) = other else {
                assert!(nb.is_empty() && dihedral.is_empty() && bevel.is_empty());
                continue;
            };
            interior += 1;
            assert_eq!(nb, id_of(g));
            let (a, b) = (p[i as usize], p[j as usize]);
            let e = (b - a).normalize();
            let third = |u: &[u32; 3]| *u.iter().find(|&&v| v != i && v != j).unwrap();
            let perp = |v: u32| {
                let d = p[v as usize] - a;
                d - d.dot(e) * e
            };
            let (x, y) = (perp(third(t)), perp(third(&cp.triangles[g])));
            // Angle between the two half-planes: the dihedral on one side or the other.
            let angle = x.cross(y).length().atan2(x.dot(y)).to_degrees();
            let d: f64 = dihedral.parse().unwrap();
            let n = (b - a).cross(p[third(t) as usize] - a);
            // The back side is the side opposite the normal: the dihedral is < 180
            // where the neighbour bends away from the normal side.
            let away = (p[third(&cp.triangles[g]) as usize] - a).dot(n) < 0.0;
            let expected = if away { angle } else { 360.0 - angle };
            // 1e-9 deg: both formulas are accurate to round-off in degrees.
            assert!(
                (d - expected).abs() <= 1e-9,
                "{} edge {}: {d} vs {expected}",
                row[0],
                k + 1
            );
            let bv: f64 = bevel.parse().unwrap();
            assert!((bv - (180.0 - d) / 2.0).abs() <= 1e-12);
        }
    }
    assert!(interior > 1000, "{interior} interior panel edges");
}

/// Sheet sizes with units: "3000 mm" in a metre project is 3 model units, and the
/// drawings are in mm (the export unit) whatever the model unit.
#[test]
fn lengths_with_units_convert_to_model_units() {
    let cfg = "[project]\nunits = \"m\"\n\n[[stage]]\nrun = \"test.plates\"\n\n[[stage]]\nrun = \"fab.sheets\"\noptions = { sheet_width = \"300 cm\", sheet_height = \"1500 mm\", margin = \"1 cm\", spacing = 0.003 }\n";
    let resolved = Pipeline::parse(cfg, "u.toml")
        .unwrap()
        .resolve(&registry())
        .unwrap();
    let opts: std::collections::HashMap<_, _> =
        resolved.stages()[1].options().iter().cloned().collect();
    let f = |k: &str| opts[k].as_float().unwrap();
    // Exact decimal conversions: within 1 ulp of the written value.
    assert!((f("sheet_width") - 3.0).abs() < 1e-15);
    assert!((f("sheet_height") - 1.5).abs() < 1e-15);
    assert!((f("margin") - 0.01).abs() < 1e-17);
    assert_eq!(f("spacing"), 0.003);
}

/// A length with an unknown unit: a resolve error at the value's file:line:col.
#[test]
fn unknown_unit_is_reported_where_it_is_written() {
    let cfg = "[[stage]]\nrun = \"test.plates\"\n\n[[stage]]\nrun = \"fab.sheets\"\noptions = { sheet_width = \"3000 parsecs\" }\n";
    let err = Pipeline::parse(cfg, "bad.toml")
        .unwrap()
        .resolve(&registry())
        .unwrap_err()
        .to_string();
    assert!(err.contains("bad.toml:6:27"), "{err}");
    assert!(err.contains("unknown unit `parsecs`"), "{err}");
    // A malformed stock entry too, at the stock option.
    let cfg = "[[stage]]\nrun = \"test.plates\"\n\n[[stage]]\nrun = \"fab.sheets\"\noptions = { stock = [\"3000 by 1500 mm\"] }\n";
    let err = Pipeline::parse(cfg, "bad.toml")
        .unwrap()
        .resolve(&registry())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("bad.toml:6:21") && err.contains("stock entry"),
        "{err}"
    );
}

/// A stock list that cannot hold the largest part: the run fails naming the stock
/// option's place and the part, and no sheet file is written.
#[test]
fn stock_too_small_for_the_largest_part_fails_cleanly() {
    let cfg = "[[stage]]\nrun = \"test.plates\"\n\n[[stage]]\nrun = \"fab.sheets\"\noptions = { margin = 0.01, stock = [\"1.5 x 1.0 mm * 4\"] }\n";
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("q.toml");
    std::fs::write(&p, cfg).unwrap();
    let resolved = Pipeline::parse_file(&p)
        .unwrap()
        .resolve(&registry())
        .unwrap();
    let err = run(
        &resolved,
        &RunOptions {
            quiet: true,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    // The plates are 2.0 long: no 1.5 x 1.0 sheet holds one.
    assert!(err.contains("q.toml:6:36"), "{err}");
    // Found before the nesting, with the fix.
    assert!(
        err.contains("B0001") && err.contains("fit no stock sheet") && err.contains("Fix:"),
        "{err}"
    );
    let out = dir.path().join("out/q");
    assert!(!out.join("sheets").exists() && !out.join("parts.csv").exists());
}
