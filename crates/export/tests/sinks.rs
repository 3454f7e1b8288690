//! Writers checked by real readers: ezdxf (strict read + audit), LibreCAD
//! (dxf2pdf), qpdf, poppler, Python's XML parser.
//!
//! A missing tool skips its check with a message, unless `CI` is set: then it
//! is a failure, so CI cannot pass without the real readers.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

use cpmesh_export::{
    DrawingSink, Dxf3dWriter, DxfSheetWriter, ExportError, Layer, Paper, PdfOptions, PdfWriter,
    Point2, RecordedSheet, RecordingSink, Shape, SvgOptions, SvgWriter, TextAnchor, TitleBlock,
    Units, write_file_atomic,
};

fn p(x: f64, y: f64) -> Point2 {
    Point2::new(x, y)
}

/// A cut sheet using every layer and entity kind.
fn draw_sample(sink: &mut dyn DrawingSink, name: &str, parts: usize) {
    let (w, h) = (1000.0, 500.0);
    sink.begin_sheet(name, w, h);
    sink.sheet_note("parts", &parts.to_string());
    sink.polyline(
        Layer::Reference,
        &[p(0.0, 0.0), p(w, 0.0), p(w, h), p(0.0, h)],
        true,
    );
    for i in 0..parts {
        let x = 20.0 + 160.0 * i as f64;
        // Triangle panel given with its first point repeated (must not double an edge).
        let tri = [
            p(x, 20.0),
            p(x + 140.0, 20.0),
            p(x + 70.0, 141.0),
            p(x, 20.0),
        ];
        sink.polyline(Layer::Cut, &tri, true);
        let c = p(x + 70.0, 60.4);
        sink.circle(Layer::Engrave, c, 40.0);
        sink.circle(Layer::Drill, c, 2.5);
        sink.text(
            Layer::Label,
            p(c.x, c.y - 15.0),
            6.0,
            0.0,
            TextAnchor::MiddleCentre,
            &format!("P-{i:03}"),
        );
    }
    // A plate with rounded ends: two arcs and two lines on CUT.
    let (cx0, cx1, cy, r) = (200.0, 500.0, 350.0, 40.0);
    sink.arc(Layer::Cut, p(cx0, cy), r, PI / 2.0, 3.0 * PI / 2.0);
    sink.arc(Layer::Cut, p(cx1, cy), r, -PI / 2.0, PI / 2.0);
    sink.line(Layer::Cut, p(cx0, cy - r), p(cx1, cy - r));
    sink.line(Layer::Cut, p(cx1, cy + r), p(cx0, cy + r));
    sink.polyline(Layer::Engrave, &[p(220.0, 350.0), p(480.0, 350.0)], false);
    sink.text(
        Layer::Label,
        p(700.0, 300.0),
        8.0,
        PI / 6.0,
        TextAnchor::BaselineLeft,
        "B-7 \u{d8}12 \u{b0}",
    );
    sink.text(
        Layer::Custom("NOTES"),
        p(w - 10.0, 10.0),
        5.0,
        0.0,
        TextAnchor::BaselineRight,
        "sheet 1:1 mm",
    );
    sink.end_sheet();
}

/// True if the tool runs; otherwise skip (false) or, under CI, fail.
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

fn have_ezdxf() -> bool {
    require(
        "python3 with ezdxf",
        Command::new("python3").args(["-c", "import ezdxf"]),
    )
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cpmesh-export-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/check_dxf.py")
}

struct DxfReport {
    lines: Vec<String>,
    counts: BTreeMap<(String, String), usize>,
    closed: BTreeMap<String, usize>,
}

/// Runs check_dxf.py; panics with its output unless the file is clean.
fn ezdxf_check(path: &Path, extra: &[&str]) -> DxfReport {
    let out = Command::new("python3")
        .arg(script())
        .arg(path)
        .args(extra)
        .output()
        .expect("run python3");
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "ezdxf check failed for {}:\n{text}\n{}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let mut counts = BTreeMap::new();
    let mut closed = BTreeMap::new();
    for l in &lines {
        let f: Vec<&str> = l.split_whitespace().collect();
        match f.as_slice() {
            ["count", layer, kind, n] => {
                counts.insert((layer.to_string(), kind.to_string()), n.parse().unwrap());
            }
            ["closed", layer, n] => {
                closed.insert(layer.to_string(), n.parse().unwrap());
            }
            _ => {}
        }
    }
    assert!(lines.contains(&"errors 0".to_owned()) && lines.contains(&"fixes 0".to_owned()));
    DxfReport {
        lines,
        counts,
        closed,
    }
}

fn expected_counts(sheets: &[&RecordedSheet]) -> BTreeMap<(String, String), usize> {
    let mut m = BTreeMap::new();
    for s in sheets {
        for ((l, k), n) in s.counts_by_layer() {
            *m.entry((l, k.to_owned())).or_insert(0) += n;
        }
    }
    m
}

fn expected_closed(sheets: &[&RecordedSheet]) -> BTreeMap<String, usize> {
    let mut m = BTreeMap::new();
    for s in sheets {
        for sh in &s.shapes {
            if let Shape::Polyline {
                layer,
                closed: true,
                ..
            } = sh
            {
                *m.entry(layer.name().to_owned()).or_insert(0) += 1;
            }
        }
    }
    m
}

fn recorded(name: &str, parts: usize) -> RecordedSheet {
    let mut rec = RecordingSink::new();
    draw_sample(&mut rec, name, parts);
    rec.finish().unwrap().remove(0)
}

#[test]
fn recording_sink_records_every_call_and_reports_misuse() {
    let s = recorded("S", 3);
    // border + 3 × (triangle, 2 circles, label) + 2 arcs + 2 lines + open polyline + 2 texts
    assert_eq!(s.shapes.len(), 1 + 3 * 4 + 2 + 2 + 1 + 2);
    assert_eq!(s.notes, vec![("parts".to_owned(), "3".to_owned())]);
    // The repeated closing point was dropped: 3 vertices, not 4.
    match &s.shapes[1] {
        Shape::Polyline { points, closed, .. } => {
            assert_eq!(points.len(), 3);
            assert!(*closed);
        }
        other => panic!("expected the first triangle, got {other:?}"),
    }
    // Replay gives the same recording.
    let mut again = RecordingSink::new();
    s.replay(&mut again);
    assert_eq!(again.finish().unwrap(), vec![s.clone()]);

    // Misuse: the first invalid call is reported with its index; later valid calls still record.
    let mut bad = RecordingSink::new();
    bad.circle(Layer::Cut, p(0.0, 0.0), 1.0); // call 0: outside a sheet
    bad.begin_sheet("X", 10.0, 10.0);
    bad.line(Layer::Cut, p(0.0, f64::NAN), p(1.0, 1.0));
    bad.end_sheet();
    match bad.checked_sheets() {
        Err(ExportError::InvalidDrawing { call, message, .. }) => {
            assert_eq!(call, 0);
            assert!(message.contains("outside"), "{message}");
        }
        other => panic!("expected an InvalidDrawing error, got {other:?}"),
    }
    let mut nan = RecordingSink::new();
    nan.begin_sheet("X", 10.0, 10.0);
    nan.circle(Layer::Cut, p(1.0, 1.0), 1.0);
    nan.line(Layer::Cut, p(0.0, f64::NAN), p(1.0, 1.0));
    nan.end_sheet();
    assert!(matches!(
        nan.checked_sheets(),
        Err(ExportError::InvalidDrawing { call: 2, .. })
    ));
    let mut open = RecordingSink::new();
    open.begin_sheet("X", 10.0, 10.0);
    assert!(
        open.checked_sheets().is_err(),
        "an unended sheet must be an error"
    );
    // Writers report the same error instead of writing.
    let mut w = DxfSheetWriter::new(Units::Millimetres);
    w.begin_sheet("X", 10.0, -1.0);
    w.end_sheet();
    assert!(w.sheet_files().is_err());
}

#[test]
fn dxf_sheets_pass_ezdxf_strict_read_and_clean_audit_with_drawn_counts() {
    if !have_ezdxf() {
        return;
    }
    let dir = tmpdir("dxf");
    let mut w = DxfSheetWriter::new(Units::Millimetres);
    draw_sample(&mut w, "sheet 1", 3);
    draw_sample(&mut w, "sheet 2", 5);
    let paths = w.write_sheets(&dir, "panels").unwrap();
    assert_eq!(
        paths
            .iter()
            .map(|p| p.file_name().unwrap().to_str().unwrap())
            .collect::<Vec<_>>(),
        ["panels_sheet_1.dxf", "panels_sheet_2.dxf"]
    );
    for (path, parts) in paths.iter().zip([3, 5]) {
        let want = recorded("s", parts);
        let r = ezdxf_check(path, &[]);
        assert!(r.lines.contains(&"version AC1015".to_owned()));
        assert!(r.lines.contains(&"insunits 4".to_owned()));
        for (name, aci) in [
            ("CUT", 1),
            ("ENGRAVE", 5),
            ("DRILL", 6),
            ("LABEL", 3),
            ("REFERENCE", 8),
        ] {
            assert!(
                r.lines.contains(&format!("layer {name} {aci}")),
                "layer {name}"
            );
        }
        assert_eq!(r.counts, expected_counts(&[&want]), "{}", path.display());
        assert_eq!(r.closed, expected_closed(&[&want]));
    }
    // All sheets side by side in one file.
    let combined = dir.join("all.dxf");
    w.finish_to_file(&combined).unwrap();
    let r = ezdxf_check(&combined, &[]);
    let (a, b) = (recorded("a", 3), recorded("b", 5));
    assert_eq!(r.counts, expected_counts(&[&a, &b]));
}

#[test]
fn dxf_declares_units() {
    for (units, code) in [
        (Units::Millimetres, 4),
        (Units::Centimetres, 5),
        (Units::Metres, 6),
        (Units::Inches, 1),
        (Units::Feet, 2),
        (Units::Unitless, 0),
    ] {
        let mut w = DxfSheetWriter::new(units);
        draw_sample(&mut w, "s", 1);
        let text = String::from_utf8(w.sheet_files().unwrap().remove(0).1).unwrap();
        assert!(
            text.contains(&format!("$INSUNITS\n 70\n{code}\n")),
            "{units:?}"
        );
        let m = units.measurement();
        assert!(text.contains(&format!("$MEASUREMENT\n 70\n{m}\n")));
    }
}

#[test]
fn dxf_renders_in_librecad() {
    if !require(
        "librecad",
        Command::new("sh").args(["-c", "command -v librecad"]),
    ) {
        return;
    }
    let dir = tmpdir("librecad");
    let mut w = DxfSheetWriter::new(Units::Millimetres);
    draw_sample(&mut w, "s1", 4);
    let path = w.write_sheets(&dir, "cut").unwrap().remove(0);
    // LibreCAD 2.2 ignores `-o` for a single input; `-t` (target folder) works
    // and names the PDF after the DXF.
    let outdir = dir.join("pdf");
    std::fs::create_dir(&outdir).unwrap();
    let pdf = outdir.join("cut_s1.pdf");
    let out = Command::new("librecad")
        .env("QT_QPA_PLATFORM", "offscreen")
        .arg("dxf2pdf")
        .arg("-a")
        .arg("-t")
        .arg(&outdir)
        .arg(&path)
        .output()
        .expect("run librecad");
    assert!(
        out.status.success(),
        "librecad dxf2pdf failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&pdf).expect("librecad wrote no PDF");
    // An empty page is about 1 kB; drawn entities make it larger.
    assert!(
        bytes.starts_with(b"%PDF") && bytes.len() > 1500,
        "{} bytes",
        bytes.len()
    );
}

#[test]
fn outputs_are_byte_identical_across_runs() {
    let make = || {
        let mut d = DxfSheetWriter::new(Units::Millimetres);
        let mut s = SvgWriter::new(SvgOptions::default());
        let mut pdf = PdfWriter::new(PdfOptions::default());
        for sink in [&mut d as &mut dyn DrawingSink, &mut s, &mut pdf] {
            draw_sample(sink, "s1", 3);
        }
        pdf.add_text_page("Summary", &["a".to_owned()]);
        (
            d.combined_bytes(50.0).unwrap(),
            s.documents().unwrap(),
            pdf.to_bytes().unwrap(),
        )
    };
    let (a, b) = (make(), make());
    assert!(a.0 == b.0, "DXF differs between runs");
    assert!(a.1 == b.1, "SVG differs between runs");
    assert!(a.2 == b.2, "PDF differs between runs");
    // A different drawing must give a different PDF identifier (it is content-based).
    let mut other = PdfWriter::new(PdfOptions::default());
    draw_sample(&mut other, "s1", 4);
    other.add_text_page("Summary", &["a".to_owned()]);
    let o = other.to_bytes().unwrap();
    let id = |b: &[u8]| {
        let s = String::from_utf8_lossy(b).into_owned();
        s[s.rfind("/ID").unwrap()..]
            .lines()
            .next()
            .unwrap()
            .to_owned()
    };
    assert_ne!(id(&a.2), id(&o));
}

/// A histogram drawn once through the sink (bars as closed polylines, axes on REFERENCE).
fn histogram() -> RecordedSheet {
    let mut rec = RecordingSink::new();
    rec.begin_sheet("angles", 200.0, 120.0);
    rec.line(Layer::Reference, p(10.0, 10.0), p(190.0, 10.0));
    rec.line(Layer::Reference, p(10.0, 10.0), p(10.0, 110.0));
    let bins = [3.0, 8.0, 20.0, 35.0, 60.0, 90.0, 62.0, 33.0, 18.0, 9.0, 2.0];
    for (i, v) in bins.iter().enumerate() {
        let x = 15.0 + 16.0 * i as f64;
        rec.polyline(
            Layer::Custom("BARS"),
            &[
                p(x, 10.0),
                p(x + 14.0, 10.0),
                p(x + 14.0, 10.0 + v),
                p(x, 10.0 + v),
            ],
            true,
        );
        rec.text(
            Layer::Label,
            p(x + 7.0, 5.0),
            2.5,
            0.0,
            TextAnchor::MiddleCentre,
            &format!("{}", 45 + 3 * i),
        );
    }
    rec.text(
        Layer::Label,
        p(100.0, 115.0),
        4.0,
        0.0,
        TextAnchor::BaselineCentre,
        "triangle angles (deg)",
    );
    rec.end_sheet();
    rec.finish().unwrap().remove(0)
}

fn pdftotext(path: &Path) -> Option<String> {
    let out = Command::new("pdftotext").arg(path).arg("-").output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn pdf_passes_qpdf_and_carries_title_block_and_report_pages() {
    let dir = tmpdir("pdf");
    let mut w = PdfWriter::new(PdfOptions {
        project: "Canopy A".into(),
        units: Units::Millimetres,
        paper: Paper::A3Landscape,
        title_block: TitleBlock {
            material: Some("Aluminium 5754".into()),
            thickness: Some("3 mm".into()),
            date: Some("2026-03-01".into()),
            revision: Some("B".into()),
        },
    });
    draw_sample(&mut w, "sheet 1", 3);
    draw_sample(&mut w, "sheet 2", 6);
    // Added after the sheets, printed before them.
    w.add_front_text_page("Cover page", &["job: canopy".to_owned()]);
    w.add_text_page(
        "Summary",
        &[
            "max torsion angle: 1.2e-7 deg".to_owned(),
            "sheets: 2".to_owned(),
        ],
    );
    // 150 rows do not fit one page: the table continues with its header.
    let rows: Vec<Vec<String>> = (0..150)
        .map(|i| {
            vec![
                format!("T{i}"),
                format!("{}", i * 7),
                format!("{:.3}", i as f64 / 7.0),
            ]
        })
        .collect();
    w.add_table_page("Node types", &["type", "count", "max dev (deg)"], &rows);
    w.add_figure_page("Angle histogram", &histogram());
    // A 1000 x 500 mm sheet in the ~390 x 253 mm drawing area of A3: 1:5 (1:2 is too big).
    assert_eq!(w.sheet_scale(0).unwrap().to_string(), "1:5");
    let path = dir.join("sheets.pdf");
    w.finish_to_file(&path).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        w.to_bytes().unwrap(),
        "second save differs"
    );

    if require("qpdf", Command::new("qpdf").arg("--version")) {
        let out = Command::new("qpdf")
            .arg("--check")
            .arg(&path)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "qpdf --check failed:\n{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        let n = Command::new("qpdf")
            .arg("--show-npages")
            .arg(&path)
            .output()
            .unwrap();
        let pages: usize = String::from_utf8_lossy(&n.stdout).trim().parse().unwrap();
        // Cover + 2 sheets + 1 text page + table on >= 2 pages + 1 figure.
        assert!(pages >= 7, "{pages} pages");
    }
    if require(
        "pdftotext (poppler-utils)",
        Command::new("pdftotext").arg("-v"),
    ) {
        let text = pdftotext(&path).expect("pdftotext");
        for needle in [
            "Canopy A",
            "sheet 1",
            "sheet 2",
            "1:5",
            "parts: 3",
            "parts: 6",
            "P-002",
            "Summary",
            "Node types",
            "T149",
            "Angle histogram",
            "(continued)",
            "Aluminium 5754",
            "2026-03-01",
            "1000 x 500 mm",
            "(1 of 2)",
            "(2 of 2)",
        ] {
            assert!(text.contains(needle), "{needle:?} not in the PDF text");
        }
        // Reading order: the front page first, then the sheets, then the report.
        let pages: Vec<&str> = text.split('\u{c}').collect();
        assert!(pages[0].contains("Cover page"), "{}", pages[0]);
        assert!(pages[1].contains("sheet 1") && pages[2].contains("sheet 2"));
        assert!(pages[3].contains("Summary"));
    }
}

#[test]
fn svg_is_well_formed_with_layer_groups_and_y_up() {
    let dir = tmpdir("svg");
    let mut w = SvgWriter::new(SvgOptions::default());
    draw_sample(&mut w, "sheet 1", 2);
    let docs = w.documents().unwrap();
    let svg = &docs[0].1;
    for id in ["CUT", "ENGRAVE", "DRILL", "LABEL", "REFERENCE", "NOTES"] {
        assert!(svg.contains(&format!("<g id=\"{id}\"")), "group {id}");
    }
    assert!(svg.contains(r#"viewBox="0 0 1000 500""#) && svg.contains(r#"width="1000mm""#));
    // The drill circle of part 0 is at model y = 60.4 on a 500 high sheet: SVG y = 439.6.
    assert!(
        svg.contains(r#"<circle cx="90" cy="439.6" r="2.5"/>"#),
        "{svg}"
    );
    let paths = w.write_sheets(&dir, "fig").unwrap();
    let mut fig = SvgWriter::new(SvgOptions::default());
    histogram().replay(&mut fig);
    let figure = dir.join("hist.svg");
    fig.finish_to_file(&figure).unwrap();
    if require("python3", Command::new("python3").arg("--version")) {
        for path in paths.iter().chain([&figure]) {
            let out = Command::new("python3")
                .args([
                    "-c",
                    "import sys, xml.etree.ElementTree as E; E.parse(sys.argv[1])",
                ])
                .arg(path)
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}: {}",
                path.display(),
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
    // A real renderer must accept every document.
    if require(
        "rsvg-convert (librsvg2-bin)",
        Command::new("rsvg-convert").arg("--version"),
    ) {
        for path in paths.iter().chain([&figure]) {
            let png = path.with_extension("png");
            let out = Command::new("rsvg-convert")
                .arg("-o")
                .arg(&png)
                .arg(path)
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}: {}",
                path.display(),
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(std::fs::metadata(&png).unwrap().len() > 1000);
        }
    }
    // Several sheets cannot go to one SVG file.
    draw_sample(&mut w, "sheet 2", 1);
    assert!(matches!(
        w.finish_to_file(&dir.join("x.svg")),
        Err(ExportError::SheetCount(2))
    ));
    assert!(!dir.join("x.svg").exists());
}

#[test]
fn dxf3d_circles_round_trip_through_ezdxf() {
    if !have_ezdxf() {
        return;
    }
    let dir = tmpdir("dxf3d");
    let mut w = Dxf3dWriter::new(Units::Millimetres);
    w.set_layer_colour("incircles", 5);
    // Normals covering both branches of the arbitrary axis algorithm, ±z, and
    // unnormalized input.
    let circles: Vec<([f64; 3], [f64; 3], f64)> = vec![
        ([1.0, 2.0, 3.0], [0.0, 0.0, 1.0], 0.5),
        ([-4.0, 0.5, 2.0], [0.0, 0.0, -2.0], 1.25),
        ([10.0, -3.0, 7.5], [0.3, -0.4, 0.866], 2.0),
        ([123.456, 789.012, -345.678], [0.01, 0.005, 1.0], 12.5),
        ([0.1, 0.2, 0.3], [1.0, 0.0, 0.0], 0.01),
        ([-50.0, 60.0, 70.0], [-0.577, 0.577, -0.577], 33.3),
        ([5.0, 5.0, 5.0], [0.0, 3.0, 0.0], 4.0),
    ];
    for (c, n, r) in &circles {
        w.circle3d("incircles", *c, *n, *r);
    }
    w.line3d("axes", [0.0, 0.0, 0.0], [1.0, 2.0, 3.0]);
    w.point3d("contacts", [1.0, 1.0, 1.0]);
    w.polyline3d(
        "beams",
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 1.0], [1.0, 1.0, 2.0]],
        true,
    );
    w.face3d(
        "panels",
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.5]],
    );
    let path = dir.join("model.dxf");
    w.finish_to_file(&path).unwrap();
    let r = ezdxf_check(&path, &["--circles"]);
    for (kind, layer) in [
        ("LINE", "axes"),
        ("POINT", "contacts"),
        ("POLYLINE", "beams"),
        ("3DFACE", "panels"),
    ] {
        assert_eq!(
            r.counts.get(&(layer.to_owned(), kind.to_owned())),
            Some(&1),
            "{kind}"
        );
    }
    assert!(r.lines.contains(&"layer incircles 5".to_owned()));
    let got: Vec<Vec<f64>> = r
        .lines
        .iter()
        .filter(|l| l.starts_with("circle "))
        .map(|l| {
            l.split_whitespace()
                .skip(2)
                .map(|v| v.parse().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(got.len(), circles.len());
    for ((c, n, rad), g) in circles.iter().zip(&got) {
        let nn = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let scale = 1.0 + c.iter().map(|v| v.abs()).fold(0.0, f64::max);
        // Coordinates are written with 12 decimals (error 5e-13 each); after
        // the OCS round trip 1e-9 relative to the coordinate size is a loose
        // bound that still catches any wrong axis or sign.
        for k in 0..3 {
            assert!((g[k] - c[k]).abs() <= 1e-9 * scale, "centre {c:?} -> {g:?}");
            assert!(
                (g[3 + k] - n[k] / nn).abs() <= 1e-9,
                "normal {n:?} -> {g:?}"
            );
        }
        assert!((g[6] - rad).abs() <= 1e-9 * rad);
        // The point at OCS angle 0 lies on the circle, in its plane.
        let d: Vec<f64> = (0..3).map(|k| g[7 + k] - c[k]).collect();
        let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let along_n = (d[0] * n[0] + d[1] * n[1] + d[2] * n[2]) / nn;
        assert!((dist - rad).abs() <= 1e-9 * scale && along_n.abs() <= 1e-9 * scale);
    }
    // Deterministic.
    assert_eq!(std::fs::read(&path).unwrap(), w.to_bytes().unwrap());
    // A zero normal is an error, not a silent default.
    let mut bad = Dxf3dWriter::new(Units::Millimetres);
    bad.circle3d("x", [0.0; 3], [0.0; 3], 1.0);
    assert!(bad.to_bytes().is_err());
}

#[test]
fn atomic_writes_leave_nothing_behind_on_error() {
    let dir = tmpdir("atomic");
    let target = dir.join("out.dxf");
    write_file_atomic(&target, b"first").unwrap();
    write_file_atomic(&target, b"second").unwrap();
    assert_eq!(std::fs::read(&target).unwrap(), b"second");
    // Renaming onto an existing directory fails: the temporary file must go.
    let sub = dir.join("occupied");
    std::fs::create_dir(&sub).unwrap();
    std::fs::write(sub.join("keep"), b"x").unwrap();
    assert!(write_file_atomic(&sub, b"data").is_err());
    // Missing folder: error, nothing created.
    let missing = dir.join("no/such/dir/out.pdf");
    assert!(matches!(
        write_file_atomic(&missing, b"x"),
        Err(ExportError::Io { .. })
    ));
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["occupied", "out.dxf"], "stray files left behind");
    // A writer with an invalid drawing writes nothing.
    let mut w = PdfWriter::new(PdfOptions::default());
    w.begin_sheet("s", 10.0, 10.0);
    w.circle(Layer::Cut, p(1.0, 1.0), -1.0);
    w.end_sheet();
    let path = dir.join("bad.pdf");
    assert!(w.finish_to_file(&path).is_err());
    assert!(!path.exists());
}

/// A 3D model in metres drawn in millimetres: `$INSUNITS` declares mm (4) and every
/// coordinate and radius is converted (×1000) on the way in.
#[test]
fn dxf3d_converts_model_units_to_the_export_unit() {
    let mut w = Dxf3dWriter::converting(Units::Metres, Units::Millimetres);
    w.point3d("contacts", [0.25, 1.5, -2.0]);
    w.circle3d("incircles", [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.125);
    let text = String::from_utf8(w.to_bytes().unwrap()).unwrap();
    assert!(text.contains("$INSUNITS\n 70\n4\n"), "declares mm");
    let point = &text[text.find("\nPOINT\n").unwrap()..];
    for (code, v) in [(" 10", "250"), (" 20", "1500"), (" 30", "-2000")] {
        assert!(
            point.contains(&format!("\n{code}\n{v}")),
            "POINT group {code} = {v}: {}",
            &point[..200.min(point.len())]
        );
    }
    let circle = &text[text.find("\nCIRCLE\n").unwrap()..];
    assert!(circle.contains("\n 40\n125"), "radius 125 mm");
    // Without a conversion the coordinates stay as given.
    let mut same = Dxf3dWriter::new(Units::Metres);
    same.point3d("contacts", [0.25, 1.5, -2.0]);
    let text = String::from_utf8(same.to_bytes().unwrap()).unwrap();
    assert!(text.contains("$INSUNITS\n 70\n6\n"), "declares m");
    assert!(text[text.find("\nPOINT\n").unwrap()..].contains("\n 10\n0.25"));
}

/// Ids on the 3D model: TEXT entities that ezdxf reads without fixes, with the
/// alignment point where they were put (WCS, through the OCS), the height, the text,
/// and the reading direction in the plane (the OCS x axis turned by the rotation
/// equals the given direction projected into the plane).
#[test]
fn dxf3d_texts_sit_where_they_were_put_in_their_plane() {
    if !have_ezdxf() {
        return;
    }
    let dir = tmpdir("dxf3d-text");
    let mut w = Dxf3dWriter::new(Units::Millimetres);
    // (insertion point, normal, text direction, height, text)
    type PlacedText<'a> = ([f64; 3], [f64; 3], [f64; 3], f64, &'a str);
    let texts: Vec<PlacedText> = vec![
        (
            [1.0, 2.0, 3.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            0.5,
            "P001",
        ),
        (
            [-4.0, 0.5, 2.0],
            [0.0, 0.0, -2.0],
            [0.0, 1.0, 0.0],
            1.25,
            "B0042",
        ),
        (
            [10.0, -3.0, 7.5],
            [0.3, -0.4, 0.866],
            [1.0, 1.0, 0.0],
            2.0,
            "N17",
        ),
        (
            [0.1, 0.2, 0.3],
            [1.0, 0.0, 0.0],
            [0.0, 0.3, -1.0],
            0.01,
            "S9",
        ),
    ];
    for (at, n, d, h, t) in &texts {
        w.text3d("ID", *at, *n, *d, *h, t);
    }
    let path = dir.join("ids.dxf");
    w.finish_to_file(&path).unwrap();
    let r = ezdxf_check(&path, &[]);
    assert_eq!(
        r.counts.get(&("ID".to_owned(), "TEXT".to_owned())),
        Some(&texts.len())
    );
    let script = r#"
import sys, math, ezdxf
doc = ezdxf.readfile(sys.argv[1])
for e in doc.modelspace().query("TEXT"):
    ocs = e.ocs()
    p = ocs.to_wcs(e.dxf.align_point)
    a = math.radians(e.dxf.rotation)
    d = ocs.to_wcs((math.cos(a), math.sin(a), 0.0)) - ocs.to_wcs((0.0, 0.0, 0.0))
    print(e.dxf.text, *(f"{v:.17g}" for v in (*p, *d, e.dxf.height)), e.dxf.halign, e.dxf.valign)
"#;
    let out = Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(&path)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<Vec<&str>> = text
        .lines()
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(rows.len(), texts.len(), "{text}");
    for ((at, n, d, h, t), row) in texts.iter().zip(&rows) {
        assert_eq!(row[0], *t);
        let v: Vec<f64> = row[1..8].iter().map(|x| x.parse().unwrap()).collect();
        // 12 decimals per coordinate; 1e-9 relative is loose and still catches an axis.
        let scale = 1.0 + at.iter().map(|x| x.abs()).fold(0.0, f64::max);
        for k in 0..3 {
            assert!(
                (v[k] - at[k]).abs() <= 1e-9 * scale,
                "{t}: at {at:?} -> {v:?}"
            );
        }
        // The wanted direction projected into the plane, normalized.
        let nn = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let un = [n[0] / nn, n[1] / nn, n[2] / nn];
        let dn = d[0] * un[0] + d[1] * un[1] + d[2] * un[2];
        let q = [d[0] - dn * un[0], d[1] - dn * un[1], d[2] - dn * un[2]];
        let ql = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
        for k in 0..3 {
            assert!(
                (v[3 + k] - q[k] / ql).abs() <= 1e-9,
                "{t}: direction {v:?} vs {q:?}"
            );
        }
        assert!((v[6] - h).abs() <= 1e-9 * h);
        // Middle centre.
        assert_eq!((row[8], row[9]), ("1", "2"), "{t}");
    }
    let mut bad = Dxf3dWriter::new(Units::Millimetres);
    bad.text3d(
        "ID",
        [0.0; 3],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        1.0,
        "two\nlines",
    );
    assert!(bad.to_bytes().is_err());
}
