//! What `#[derive(Metrics)]`, `#[derive(CsvRow)]` and `#[stage(..)]` generate: the
//! metrics a stage records (names, values, order), its report rows, a CSV row's
//! columns and cells, and the stage description resolve and `cpmesh stages` read.

use cpmesh_pipeline::{
    ArtifactKind, CsvRow, Metrics, Pipeline, Registry, RunOptions, SlotSpec, Stage, StageContext,
    StageError, StageOptions, stage,
};
use serde_json::json;

#[derive(Metrics)]
struct Inner {
    #[metric(label = "inner error", fmt = "{:.1e}")]
    error: f64,
    inner_count: u32,
}

#[derive(Metrics)]
struct Counts<'a> {
    #[metric(label = "panels")]
    panels: usize,
    #[metric(
        name = "max_shift_rel",
        label = "largest shift (% of L)",
        fmt = "{:.2}",
        percent
    )]
    shift: f64,
    #[metric(flatten)]
    inner: &'a Inner,
    #[metric(label = "angle (deg)", fmt = "{:.3}")]
    angle: Option<f64>,
    rounds: &'a [u32],
    notes: Vec<String>,
}

fn counts(inner: &Inner, angle: Option<f64>) -> Counts<'_> {
    Counts {
        panels: 12,
        shift: 0.012345,
        inner,
        angle,
        rounds: &[3, 4],
        notes: vec!["a".into()],
    }
}

#[test]
fn metrics_are_the_fields_in_order_with_flattened_ones_in_place_and_none_left_out() {
    let inner = Inner {
        error: 2.5e-13,
        inner_count: 7,
    };
    let m = counts(&inner, None);
    let names: Vec<&str> = m.metrics().iter().map(|(n, _)| *n).collect();
    assert_eq!(
        names,
        [
            "panels",
            "max_shift_rel",
            "error",
            "inner_count",
            "rounds",
            "notes"
        ]
    );
    let values: Vec<serde_json::Value> = m.metrics().into_iter().map(|(_, v)| v).collect();
    // Stored as given, not as the table shows them (the shift unscaled, integers as integers).
    assert_eq!(
        values,
        [
            json!(12),
            json!(0.012345),
            json!(2.5e-13),
            json!(7),
            json!([3, 4]),
            json!(["a"])
        ]
    );
    let with_angle = counts(&inner, Some(1.5));
    assert_eq!(with_angle.metrics()[4], ("angle", json!(1.5)));
}

#[test]
fn quantities_are_the_labelled_fields_formatted_as_declared() {
    let inner = Inner {
        error: 2.5e-13,
        inner_count: 7,
    };
    let rows = counts(&inner, Some(1.5)).quantities();
    let want: Vec<Vec<String>> = [
        ["panels", "12"],
        // percent: 0.012345 shown ×100 with two decimals.
        ["largest shift (% of L)", "1.23"],
        ["inner error", "2.5e-13"],
        ["angle (deg)", "1.500"],
    ]
    .iter()
    .map(|r| r.iter().map(|s| s.to_string()).collect())
    .collect();
    assert_eq!(rows, want);
    // An unset optional value has no row.
    assert_eq!(counts(&inner, None).quantities().len(), 3);
}

/// A row of a table of nodes.
#[derive(CsvRow)]
struct NodeRow {
    /// node id
    id: String,
    /// node point x in {units}
    #[column(name = "x_{units}")]
    x: f64,
    /// distance from the axis / L
    #[column(fmt = "{:e}")]
    axis_rel: f64,
    /// the panel on the other side;
    /// empty on the boundary
    face_b: Option<u32>,
}

#[test]
fn a_csv_row_names_its_columns_with_the_unit_and_formats_its_cells() {
    assert_eq!(
        NodeRow::columns("mm"),
        [
            ("id".to_string(), "node id".to_string()),
            ("x_mm".to_string(), "node point x in mm".to_string()),
            (
                "axis_rel".to_string(),
                "distance from the axis / L".to_string()
            ),
            (
                "face_b".to_string(),
                "the panel on the other side; empty on the boundary".to_string()
            ),
        ]
    );
    let row = NodeRow {
        id: "N1".into(),
        x: 0.1,
        axis_rel: 0.00025,
        face_b: None,
    };
    // Display for plain fields (as `f64::to_string`), the declared format for the others.
    assert_eq!(row.cells(), ["N1", "0.1", "2.5e-4", ""]);
    let row = NodeRow {
        face_b: Some(3),
        ..row
    };
    assert_eq!(row.cells()[3], "3");
}

#[derive(serde::Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
struct Opts {
    /// How many panels
    #[option(default = 4)]
    count: usize,
}

#[derive(Metrics)]
struct Made {
    panels: usize,
    shift: f64,
}

struct Panels;

#[stage(
    name = "demo.panels",
    summary = "Make panels",
    options = Opts,
    input(mesh, Mesh, "the mesh", optional),
    input(extra, ArtifactKind::Custom("extra"), "extra parts", optional, many),
    output(parts, Parts, "the panels"),
    files = ["panels.txt"],
)]
impl Stage for Panels {
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: Opts = ctx.options()?;
        ctx.write_bytes("panels.txt", format!("{}\n", o.count).as_bytes())?;
        Made {
            panels: o.count,
            shift: 0.5,
        }
        .record(ctx);
        ctx.output("parts", o.count)
    }
}

#[test]
fn the_stage_attribute_declares_name_summary_options_slots_and_files() {
    let s = Panels;
    assert_eq!(s.name(), "demo.panels");
    assert_eq!(s.summary(), "Make panels");
    assert_eq!(s.options(), Opts::SPECS);
    assert_eq!(
        s.inputs(),
        [
            SlotSpec::optional("mesh", ArtifactKind::Mesh, "the mesh"),
            SlotSpec::optional("extra", ArtifactKind::Custom("extra"), "extra parts").many(),
        ]
    );
    assert_eq!(
        s.outputs(),
        [SlotSpec::required(
            "parts",
            ArtifactKind::Parts,
            "the panels"
        )]
    );
    assert_eq!(s.files(&Default::default()), ["panels.txt"]);
}

#[test]
fn a_declared_stage_runs_and_records_its_metrics_in_the_manifest_in_field_order() {
    let mut registry = Registry::new();
    registry.add(Box::new(Panels));
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("demo.toml");
    std::fs::write(
        &config,
        "[project]\nname = \"demo\"\nunits = \"mm\"\n\n[[stage]]\nrun = \"demo.panels\"\noptions = { count = 3 }\n",
    )
    .unwrap();
    let resolved = Pipeline::parse_file(&config)
        .unwrap()
        .resolve(&registry)
        .unwrap();
    let opts = RunOptions {
        quiet: true,
        program_version: "0.1.0".into(),
        ..Default::default()
    };
    let report = cpmesh_pipeline::run(&resolved, &opts).unwrap();
    assert_eq!(report.metric("panels", "panels"), Some(&json!(3)));
    assert_eq!(report.metric("panels", "shift"), Some(&json!(0.5)));
    let manifest = std::fs::read_to_string(dir.path().join("out/demo/manifest.json")).unwrap();
    let (p, s) = (
        manifest.find("\"panels\": 3").expect("panels metric"),
        manifest.find("\"shift\": 0.5").expect("shift metric"),
    );
    assert!(p < s, "metrics in field order:\n{manifest}");
}

/// A point as the geometry crates have it (`glam::DVec3` has the same fields).
#[derive(Clone, Copy)]
struct Point {
    x: f64,
    y: f64,
    z: f64,
}

fn two_decimals(v: f64) -> String {
    format!("{v:.2}")
}

/// A row with a point in three columns.
#[derive(CsvRow)]
struct CentreRow {
    /// circle centre {axis}
    #[column(xyz, name = "c{axis}_{units}", with = two_decimals)]
    centre: Point,
    /// unit normal {axis}; empty without a circle
    #[column(xyz)]
    normal: Option<Point>,
}

#[test]
fn an_xyz_column_is_three_columns_and_with_formats_each_cell() {
    let names: Vec<String> = CentreRow::columns("m").into_iter().map(|c| c.0).collect();
    assert_eq!(
        names,
        ["cx_m", "cy_m", "cz_m", "normal_x", "normal_y", "normal_z"]
    );
    assert_eq!(
        CentreRow::columns("m")[4].1,
        "unit normal y; empty without a circle"
    );
    let p = Point {
        x: 1.0,
        y: -0.5,
        z: 0.126,
    };
    let row = CentreRow {
        centre: p,
        normal: None,
    };
    assert_eq!(row.cells(), ["1.00", "-0.50", "0.13", "", "", ""]);
    let row = CentreRow {
        normal: Some(p),
        ..row
    };
    assert_eq!(row.cells()[3..], ["1", "-0.5", "0.126"]);
}
