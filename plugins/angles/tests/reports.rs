//! The angle and node-type report stages on converged CP meshes, through a pipeline.

use std::collections::BTreeSet;
use std::sync::{Arc, OnceLock};

use cpmesh_cp::CpMesh;
use cpmesh_fab::{Report, ReportFigure};
use cpmesh_pipeline::{
    ArtifactKind, OptionSpec, Pipeline, Registry, RunOptions, SlotSpec, Source, Stage,
    StageContext, StageError, run,
};
use cpmesh_plugin_angles::{angle_histogram, interior_angles_deg, type_counts};
use cpmesh_plugin_beams::{HexDualOptions, hex_dual};
use cpmesh_surface::demo::Connectivity;

fn mesh(connectivity: Connectivity) -> CpMesh {
    let m = cpmesh_cp::demo_cp_mesh(6, connectivity, 5).expect("demo CP mesh");
    assert!(
        m.quality.delta_bp <= 1e-12,
        "test mesh must be CP: {:e}",
        m.quality.delta_bp
    );
    m
}

fn regular() -> &'static CpMesh {
    static M: OnceLock<CpMesh> = OnceLock::new();
    M.get_or_init(|| mesh(Connectivity::Regular))
}

fn irregular() -> &'static CpMesh {
    static M: OnceLock<CpMesh> = OnceLock::new();
    M.get_or_init(|| mesh(Connectivity::Irregular))
}

#[test]
fn histogram_counts_every_angle_and_mean_is_60() {
    for m in [regular(), irregular()] {
        let a = interior_angles_deg(&m.positions, &m.triangles);
        for w in [0.25, 1.0, 7.0] {
            let h = angle_histogram(&a, w).unwrap();
            assert_eq!(h.counts.iter().sum::<usize>(), 3 * m.triangles.len());
            // Each triangle's angles sum to 180° up to round-off (~1e-13°).
            assert!((h.mean_deg - 60.0).abs() < 1e-10, "{}", h.mean_deg);
            assert!(
                h.start_deg <= h.min_deg && h.max_deg <= h.start_deg + w * h.counts.len() as f64
            );
        }
        let h = angle_histogram(&a, 1.0).unwrap();
        eprintln!(
            "{} faces: mean {:.6} deg, sd {:.3} deg, range {:.2}..{:.2}",
            m.triangles.len(),
            h.mean_deg,
            h.std_deg,
            h.min_deg,
            h.max_deg
        );
        assert!(h.std_deg > 0.0 && h.std_deg < 30.0);
    }
    assert!(angle_histogram(&[60.0], 0.0).is_err());
    assert!(angle_histogram(&[], 1.0).is_err());
}

#[test]
fn node_type_count_never_rises_with_tolerance() {
    let tols = [0.0, 0.1, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0];
    for m in [regular(), irregular()] {
        let b = hex_dual(m, &HexDualOptions::default()).unwrap();
        for nodes in [&b.nodes, &b.vertex_nodes] {
            let c = type_counts(nodes, &tols);
            eprintln!(
                "types {:?}, lower bounds {:?}, first-fit {:?}",
                c.iter().map(|x| x.len()).collect::<Vec<_>>(),
                c.iter().map(|x| x.lower_bound).collect::<Vec<_>>(),
                c.iter().map(|x| x.first_fit).collect::<Vec<_>>()
            );
            for w in c.windows(2) {
                assert!(
                    w[1].len() <= w[0].len(),
                    "types rose from {} to {}",
                    w[0].len(),
                    w[1].len()
                );
            }
            for t in &c {
                assert!(t.max_deviation_deg <= t.tolerance_deg);
                assert!(t.lower_bound <= t.len() && t.len() <= t.first_fit);
            }
            // At a wide tolerance, few types; at zero, more than one (the mesh is curved).
            assert!(c.last().unwrap().len() < nodes.len() / 4);
            assert!(c[0].len() > 1);
        }
    }
}

const CP_MESH_SLOT: &[SlotSpec] = &[SlotSpec::required("mesh", ArtifactKind::CpMesh, "mesh")];

/// Checks what the report stages hand on.
struct Sink;
impl Stage for Sink {
    fn name(&self) -> &'static str {
        "test.sink"
    }
    fn summary(&self) -> &'static str {
        "Check report artifacts"
    }
    fn options(&self) -> &'static [OptionSpec] {
        &[]
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[
            SlotSpec::required("report", ArtifactKind::Tables, ""),
            SlotSpec::required("figure", ArtifactKind::Figures, ""),
        ];
        S
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let report = ctx.input::<Report>("report")?;
        let figure = ctx.input::<Vec<ReportFigure>>("figure")?;
        assert_eq!(report.figures.len(), 1);
        assert_eq!(report.figures[0].drawing, figure[0].drawing);
        assert!(!report.figures[0].drawing.shapes.is_empty());
        assert!(!report.tables.is_empty() && !report.lines.is_empty());
        ctx.metric("checked", true);
        Ok(())
    }
}

#[test]
fn stages_write_tables_and_svg() {
    let m = Arc::new(regular().clone());
    let mut reg = Registry::new();
    cpmesh_plugin_beams::register(&mut reg);
    cpmesh_plugin_angles::register(&mut reg);
    reg.add(Box::new(Source::new(
        "test.cpmesh",
        CP_MESH_SLOT,
        Arc::clone(&m),
    )));
    reg.add(Box::new(Sink));
    let dir = tempfile::tempdir().unwrap();
    let src = r#"[project]
name = "r"
units = "mm"

[[stage]]
run = "test.cpmesh"

[[stage]]
run = "report.angles"
options = { bin_width_deg = 0.5 }

[[stage]]
run = "test.sink"
id = "check_angles"
inputs = { report = "angles.report", figure = "angles.figure" }

[[stage]]
run = "beams.hexdual"

[[stage]]
run = "report.node_types"

[[stage]]
run = "test.sink"
id = "check_types"
inputs = { report = "node_types.report", figure = "node_types.figure" }
"#;
    let cfg = dir.path().join("r.toml");
    std::fs::write(&cfg, src).unwrap();
    let resolved = Pipeline::parse_file(&cfg).unwrap().resolve(&reg).unwrap();
    let report = run(
        &resolved,
        &RunOptions {
            quiet: true,
            ..Default::default()
        },
    )
    .unwrap();
    let out = dir.path().join("out/r");
    for s in ["check_angles", "check_types"] {
        assert_eq!(
            report.metric(s, "checked"),
            Some(&serde_json::json!(true)),
            "{s}"
        );
    }
    let mean = report
        .metric("angles", "angle_mean_deg")
        .unwrap()
        .as_f64()
        .unwrap();
    assert!((mean - 60.0).abs() < 1e-10);

    let csv = std::fs::read_to_string(out.join("angles.csv")).unwrap();
    let data: Vec<&str> = csv.lines().collect();
    assert_eq!(data[0], "bin_start_deg,bin_end_deg,count");
    let total: usize = data
        .iter()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().parse::<usize>().unwrap())
        .sum();
    assert_eq!(total, 3 * m.triangles.len());

    let types = std::fs::read_to_string(out.join("node_types.csv")).unwrap();
    let rows: Vec<Vec<&str>> = types.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(
        rows[0][..5],
        [
            "tolerance_deg",
            "node_types",
            "node_types_lower_bound",
            "node_types_first_fit",
            "node_types_set_cover"
        ]
    );
    assert_eq!(rows.len(), 7, "header and the 6 default tolerances");
    let num = |r: &[&str], k: usize| r[k].parse::<usize>().unwrap();
    let counts: Vec<usize> = rows[1..].iter().map(|r| num(r, 1)).collect();
    assert!(counts.windows(2).all(|w| w[1] <= w[0]), "{counts:?}");
    for r in &rows[1..] {
        // lower bound ≤ count ≤ first-fit and ≤ set cover, for both node kinds.
        for base in [1, 6] {
            assert!(num(r, base + 1) <= num(r, base), "{r:?}");
            assert!(num(r, base) <= num(r, base + 2), "{r:?}");
            assert!(num(r, base) <= num(r, base + 3), "{r:?}");
        }
    }

    for f in ["angle_histogram.svg", "node_types.svg"] {
        // Set CPMESH_KEEP_DIR to look at the plots.
        if let Some(keep) = std::env::var_os("CPMESH_KEEP_DIR") {
            std::fs::copy(out.join(f), std::path::Path::new(&keep).join(f)).unwrap();
        }
        let svg = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(
            svg.starts_with("<?xml") && svg.contains("<svg") && svg.trim_end().ends_with("</svg>"),
            "{f}"
        );
        assert!(
            svg.contains("<path")
                || svg.contains("<polyline")
                || svg.contains("<polygon")
                || svg.contains("<line")
        );
    }
}

/// The key plan: every panel, plate and node id appears exactly once per view, every
/// drawn id is at least the minimum label height, and on the plan view the panel ids
/// drawn at full size do not overlap (each sits inside its panel's incircle).
#[test]
fn key_plan_places_every_id_once_per_view() {
    use cpmesh_export::{Paper, Shape, Units, text_width};
    use cpmesh_plugin_angles::key_plan::{KeyPlanInput, LABEL_MM, MIN_LABEL_MM, key_plan};
    let m = regular();
    let b = hex_dual(m, &HexDualOptions::default()).unwrap();
    let (figures, stats) = key_plan(&KeyPlanInput {
        mesh: m,
        panel_ids: None,
        beams: Some(&b),
        units: Units::Millimetres,
        paper: Paper::A3Landscape,
    })
    .unwrap();
    eprintln!("{} pages: {:?}", figures.len(), stats.pages);
    let (fw, fh) = cpmesh_export::figure_area_mm(Paper::A3Landscape);
    for view in ["plan view", "axonometric view"] {
        for (layer, prefixes, expected) in [
            ("panels", vec!['P'], m.triangles.len()),
            (
                "plates and nodes",
                vec!['B', 'N'],
                b.beams.len() + b.nodes.len(),
            ),
        ] {
            let pages: Vec<_> = figures
                .iter()
                .filter(|f| {
                    f.title.starts_with(&format!("Key plan: {layer}, {view}"))
                        && !f.title.contains("tiles on the following pages")
                })
                .collect();
            assert!(!pages.is_empty(), "{layer}, {view}");
            let mut ids = Vec::new();
            let mut boxes = Vec::new();
            for p in &pages {
                // Figures are sized to the A3 figure area, so they print at 1:1.
                assert_eq!((p.drawing.width, p.drawing.height), (fw, fh));
                for s in &p.drawing.shapes {
                    if let Shape::Text {
                        text,
                        height,
                        at,
                        rotation,
                        ..
                    } = s
                        && text.starts_with(&prefixes[..])
                    {
                        assert!(*height >= MIN_LABEL_MM - 1e-12, "{text}: {height} mm");
                        ids.push(text.clone());
                        if *height >= LABEL_MM && *rotation == 0.0 {
                            let w = text_width(text, *height);
                            boxes.push((
                                p.title.clone(),
                                at.x - w / 2.0,
                                at.x + w / 2.0,
                                at.y - height / 2.0,
                                at.y + height / 2.0,
                            ));
                        }
                    }
                }
            }
            let unique: BTreeSet<&String> = ids.iter().collect();
            assert_eq!(ids.len(), expected, "{layer}, {view}: every id once");
            assert_eq!(unique.len(), expected, "{layer}, {view}: no id twice");
            if layer == "panels" && view == "plan view" {
                let mut overlaps = 0;
                for (i, a) in boxes.iter().enumerate() {
                    for c in &boxes[i + 1..] {
                        if a.0 == c.0 && a.1 < c.2 && c.1 < a.2 && a.3 < c.4 && c.3 < a.4 {
                            overlaps += 1;
                        }
                    }
                }
                assert_eq!(overlaps, 0, "panel ids overlap on the plan view");
                assert!(
                    boxes.len() as f64 >= 0.95 * expected as f64,
                    "{} of {expected} at full size",
                    boxes.len()
                );
            }
        }
    }
}
