//! Report stages of paper Fig. 19: the histogram of triangle interior angles of a CP
//! mesh, and the number of node types of a beam structure against the tolerance.
//!
//! * `report.angles` — input `mesh` (CpMesh); outputs `report` (Tables:
//!   [`cpmesh_fab::Report`], with the histogram table and figure) and `figure`
//!   (Figures: `Vec<cpmesh_fab::ReportFigure>`, the same figure); files `angles.csv`
//!   and `angle_histogram.svg`; metrics `angle_mean_deg`, `angle_std_deg`,
//!   `angle_min_deg`, `angle_max_deg`, `angles`, `bins`.
//! * `report.node_types` — input `beams` (Beams: [`cpmesh_plugin_beams::Beams`]);
//!   for each tolerance the number of node types of the hex-dual nodes and of the
//!   vertex nodes ([`cpmesh_plugin_beams::standardize_sweep`]) with the lower bound,
//!   first-fit and greedy set cover beside it; outputs `report` and `figure`
//!   as above; files `node_types.csv` and `node_types.svg`.
//!
//! * `report.key_plan` — inputs `mesh` (CpMesh), optional `panels` (Parts, for the
//!   panel ids) and `beams` (Beams); output `report` (Tables: [`cpmesh_fab::Report`]
//!   whose figures are the key plan pages, see [`key_plan`]).
//!
//! Figures are drawn once into a `RecordingSink`; the SVG is written from that
//! [`cpmesh_export::RecordedSheet`] and the same sheet goes into the report so the
//! PDF stage can place it.
//!
//! ```
//! use cpmesh_plugin_angles::{angle_histogram, interior_angles_deg};
//! use glam::DVec3;
//! let positions = [DVec3::ZERO, DVec3::X, DVec3::new(0.0, 1.0, 0.0)];
//! let angles = interior_angles_deg(&positions, &[[0, 1, 2]]);
//! assert!((angles.iter().sum::<f64>() - 180.0).abs() < 1e-12);
//! let h = angle_histogram(&angles, 1.0).unwrap();
//! assert_eq!(h.counts.iter().sum::<usize>(), 3);
//! assert!((h.mean_deg - 60.0).abs() < 1e-12);
//! ```

pub mod key_plan;
mod plot;

use cpmesh_cp::CpMesh;
use cpmesh_export::{RecordedSheet, SvgOptions, Units, format_number, sheet_to_svg};
use cpmesh_fab::{CsvColumn, CsvTable, Report, ReportFigure, ReportTable};
use cpmesh_pipeline::{
    OptionIssue, Registry, Stage, StageContext, StageError, StageOptions, stage,
};
use cpmesh_plugin_beams::{
    Beams, Node, NodeGeometry, NodeTypes, standardize_sweep, type_guarantee,
};
use glam::DVec3;

pub use plot::{category_chart, histogram, nice_step};

#[derive(Debug, thiserror::Error)]
pub enum AnglesError {
    #[error("drawing: {0}")]
    Drawing(#[from] cpmesh_export::ExportError),
    #[error("bin width must be a finite number > 0, got {0}")]
    BinWidth(f64),
    #[error("no angles to bin (the mesh has no faces, or a face is degenerate)")]
    NoAngles,
}

/// The three interior angles of every triangle, in degrees, face by face.
pub fn interior_angles_deg(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<f64> {
    let mut out = Vec::with_capacity(3 * triangles.len());
    for t in triangles {
        let p = t.map(|i| positions[i as usize]);
        for k in 0..3 {
            let (u, v) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
            out.push(u.cross(v).length().atan2(u.dot(v)).to_degrees());
        }
    }
    out
}

/// A histogram of angles with bins of equal width aligned to multiples of the width.
#[derive(Debug, Clone, PartialEq)]
pub struct AngleHistogram {
    /// Start of the first bin (degrees); bin k is [start + k·w, start + (k+1)·w), the
    /// last one closed.
    pub start_deg: f64,
    pub bin_width_deg: f64,
    pub counts: Vec<usize>,
    pub mean_deg: f64,
    /// Population standard deviation.
    pub std_deg: f64,
    pub min_deg: f64,
    pub max_deg: f64,
}

impl AngleHistogram {
    /// (bin start, bin end, count) per bin.
    pub fn bins(&self) -> Vec<(f64, f64, usize)> {
        let w = self.bin_width_deg;
        self.counts
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                (
                    self.start_deg + k as f64 * w,
                    self.start_deg + (k + 1) as f64 * w,
                    c,
                )
            })
            .collect()
    }
}

/// Bin `angles` (degrees) into bins of `bin_width_deg` covering [min, max].
pub fn angle_histogram(angles: &[f64], bin_width_deg: f64) -> Result<AngleHistogram, AnglesError> {
    let w = bin_width_deg;
    if !(w.is_finite() && w > 0.0) {
        return Err(AnglesError::BinWidth(w));
    }
    if angles.is_empty() || angles.iter().any(|a| !a.is_finite()) {
        return Err(AnglesError::NoAngles);
    }
    let (min, max) = angles
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &a| {
            (lo.min(a), hi.max(a))
        });
    let start = (min / w).floor() * w;
    let n = (((max - start) / w).ceil() as usize).max(1);
    let mut counts = vec![0usize; n];
    for &a in angles {
        let k = (((a - start) / w).floor().max(0.0) as usize).min(n - 1);
        counts[k] += 1;
    }
    let m = angles.len() as f64;
    let mean = angles.iter().sum::<f64>() / m;
    let var = angles.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / m;
    Ok(AngleHistogram {
        start_deg: start,
        bin_width_deg: w,
        counts,
        mean_deg: mean,
        std_deg: var.sqrt(),
        min_deg: min,
        max_deg: max,
    })
}

fn svg_of(sheet: &RecordedSheet) -> String {
    // Figures are laid out in millimetres whatever the model units.
    sheet_to_svg(
        sheet,
        &SvgOptions {
            units: Units::Millimetres,
            stroke_width: Some(0.25),
        },
    )
}

fn f64_of(v: &cpmesh_pipeline::toml::Value) -> Option<f64> {
    v.as_float().or(v.as_integer().map(|i| i as f64))
}

/// `report.angles`.
pub struct AnglesStage;

/// Options of `report.angles`.
#[derive(serde::Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
struct AngleOpts {
    /// Histogram bin width, degrees
    #[option(default = 1.0, min = 0.0)]
    bin_width_deg: f64,
}

#[stage(
    name = "report.angles",
    summary = "Histogram of triangle interior angles (mean, standard deviation, SVG plot)",
    options = AngleOpts,
    input(mesh, CpMesh, "the CP mesh"),
    output(report, Tables, "histogram table and figure (cpmesh_fab::Report)"),
    output(figure, Figures, "the histogram (Vec<cpmesh_fab::ReportFigure>)"),
    files = ["angle_histogram.svg", "angles.csv"],
)]
impl Stage for AnglesStage {
    fn validate(&self, options: &cpmesh_pipeline::toml::Table) -> Vec<OptionIssue> {
        match options.get("bin_width_deg").and_then(f64_of) {
            Some(w) if w <= 0.0 => vec![OptionIssue::new(
                "bin_width_deg",
                "`bin_width_deg` must be > 0",
            )],
            _ => Vec::new(),
        }
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: AngleOpts = ctx.options()?;
        let mesh = ctx.input::<CpMesh>("mesh")?;
        cpmesh_cp::report_input_exactness(ctx, &mesh, "the angles of a CP mesh");
        let angles = interior_angles_deg(&mesh.positions, &mesh.triangles);
        let h = angle_histogram(&angles, o.bin_width_deg).map_err(StageError::other)?;
        let bins = h.bins();
        let label = format!("mean {:.2}, sd {:.2} deg", h.mean_deg, h.std_deg);
        let title = "Triangle interior angles";
        let sheet = histogram(
            title,
            "interior angle (deg)",
            &bins,
            Some((h.mean_deg, &label)),
        )
        .map_err(StageError::other)?;

        let table = CsvTable::new(
            "angles.csv",
            format!(
                "cpmesh triangle interior angles: one row per histogram bin; {} angles, mean {} deg, standard deviation {} deg",
                angles.len(),
                h.mean_deg,
                h.std_deg
            ),
        )
        .col("bin_start_deg", "start of the bin (included)")
        .col("bin_end_deg", "end of the bin (excluded; the last bin includes it)")
        .col("count", "number of triangle interior angles in the bin");
        ctx.write_documented("angles.csv", table.markdown(), |w| {
            let mut t = table.writer(w)?;
            for (a, b, c) in &bins {
                t.row([format_number(*a, 9), format_number(*b, 9), c.to_string()])?;
            }
            t.finish()
        })?;
        let svg = svg_of(&sheet);
        ctx.write_bytes("angle_histogram.svg", svg.as_bytes())?;

        ctx.metric("angle_mean_deg", h.mean_deg);
        ctx.metric("angle_std_deg", h.std_deg);
        ctx.metric("angle_min_deg", h.min_deg);
        ctx.metric("angle_max_deg", h.max_deg);
        ctx.metric("angles", angles.len());
        ctx.metric("bins", bins.len());

        let figure = ReportFigure {
            title: title.into(),
            drawing: sheet,
            role: cpmesh_fab::FigureRole::Chart,
        };
        let report = Report {
            tables: vec![ReportTable {
                title: format!("{title}: histogram"),
                header: vec!["from (deg)".into(), "to (deg)".into(), "count".into()],
                rows: bins
                    .iter()
                    .filter(|b| b.2 > 0)
                    .map(|(a, b, c)| {
                        vec![format_number(*a, 6), format_number(*b, 6), c.to_string()]
                    })
                    .collect(),
            }],
            figures: vec![figure.clone()],
            lines: vec![format!(
                "triangle interior angles: {} angles, mean {:.4} deg, standard deviation {:.4} deg, range {:.2}..{:.2} deg",
                angles.len(),
                h.mean_deg,
                h.std_deg,
                h.min_deg,
                h.max_deg
            )],
        };
        ctx.output("figure", vec![figure])?;
        ctx.output("report", report)
    }
}

/// Types above this share of the nodes are no standardisation: nearly every node is
/// its own type, which is what a fabricator gets without grouping.
pub const NO_STANDARDISATION_SHARE: f64 = 0.8;

/// A count of types a fabricator can stock: a tenth of the nodes.
pub const TARGET_TYPE_SHARE: f64 = 0.1;

/// The warning for node types ≈ nodes at the beams' tolerance, with the tolerance from
/// the types-against-tolerance `table` (tolerance, types) that brings the types to a
/// tenth of the nodes (or the best the table has).
pub fn no_standardisation_warning(
    nodes: usize,
    tolerance_deg: f64,
    types: usize,
    table: &[(f64, usize)],
) -> Option<String> {
    if nodes < 10 || (types as f64) < NO_STANDARDISATION_SHARE * nodes as f64 {
        return None;
    }
    let target = (TARGET_TYPE_SHARE * nodes as f64).ceil() as usize;
    let advice = match table.iter().find(|(_, n)| *n <= target) {
        Some((t, n)) => format!(
            "node_type_tolerance_deg = {t} gives {n} types (a tenth of the nodes is {target})"
        ),
        None => match table.iter().min_by_key(|(_, n)| *n) {
            Some((t, n)) => format!(
                "the table's largest tolerance, {t}°, still gives {n} types: add larger tolerances to tolerances_deg to find one that gives about {target}"
            ),
            None => "add tolerances to tolerances_deg to see how the count falls".into(),
        },
    };
    Some(format!(
        "{types} node types for {nodes} nodes at node_type_tolerance_deg = {tolerance_deg}: no standardisation at that tolerance; {advice}"
    ))
}

/// Node types per tolerance ([`standardize_sweep`]: counts never rise with the
/// tolerance), in the order of `tolerances_deg`.
pub fn type_counts(nodes: &[Node], tolerances_deg: &[f64]) -> Vec<NodeTypes> {
    let geoms: Vec<NodeGeometry> = nodes.iter().map(|n| n.geometry.clone()).collect();
    standardize_sweep(&geoms, tolerances_deg)
}

/// `report.node_types`.
pub struct NodeTypesStage;

/// Options of `report.node_types`.
#[derive(serde::Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
struct NodeTypeOpts {
    /// Tolerances to evaluate, degrees
    #[option(default = [0.1, 0.25, 0.5, 1.0, 2.0, 5.0], min = 0.0)]
    tolerances_deg: Vec<f64>,
}

#[stage(
    name = "report.node_types",
    summary = "Number of node types against the standardization tolerance (table and SVG plot)",
    options = NodeTypeOpts,
    input(beams, Beams, "a beam structure with nodes"),
    output(report, Tables, "node-type table and figure (cpmesh_fab::Report)"),
    output(figure, Figures, "the plot (Vec<cpmesh_fab::ReportFigure>)"),
    files = ["node_types.csv", "node_types.svg"],
)]
impl Stage for NodeTypesStage {
    fn validate(&self, options: &cpmesh_pipeline::toml::Table) -> Vec<OptionIssue> {
        match options.get("tolerances_deg").and_then(|v| v.as_array()) {
            Some(a) if a.is_empty() => vec![OptionIssue::new(
                "tolerances_deg",
                "give at least one tolerance",
            )],
            _ => Vec::new(),
        }
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: NodeTypeOpts = ctx.options()?;
        let beams = ctx.input::<Beams>("beams")?;
        let mut tols = o.tolerances_deg.clone();
        tols.sort_by(f64::total_cmp);
        tols.dedup();
        let face = type_counts(&beams.nodes, &tols);
        let vertex = type_counts(&beams.vertex_nodes, &tols);

        let columns: Vec<CsvColumn> = [
            ("tolerance_deg", "standardization tolerance, degrees"),
            (
                "node_types",
                "hex-dual node types (never more than first-fit or set cover)",
            ),
            (
                "node_types_lower_bound",
                "no grouping of the hex-dual nodes has fewer types",
            ),
            (
                "node_types_first_fit",
                "hex-dual node types of first-fit in node order",
            ),
            (
                "node_types_set_cover",
                "hex-dual node types of greedy set cover (empty: not run)",
            ),
            (
                "max_deviation_deg",
                "largest angle difference of a hex-dual node to its representative",
            ),
            ("vertex_node_types", "vertex node types"),
            (
                "vertex_node_types_lower_bound",
                "no grouping of the vertex nodes has fewer types",
            ),
            (
                "vertex_node_types_first_fit",
                "vertex node types of first-fit",
            ),
            (
                "vertex_node_types_set_cover",
                "vertex node types of greedy set cover (empty: not run)",
            ),
            (
                "vertex_max_deviation_deg",
                "largest angle difference of a vertex node to its representative",
            ),
        ]
        .into_iter()
        .map(|(n, d)| CsvColumn::new(n, d))
        .collect();
        let cells = |t: &NodeTypes| {
            vec![
                t.len().to_string(),
                t.lower_bound.to_string(),
                t.first_fit.to_string(),
                t.set_cover.map_or_else(String::new, |c| c.to_string()),
                format!("{:e}", t.max_deviation_deg),
            ]
        };
        let rows: Vec<Vec<String>> = face
            .iter()
            .zip(&vertex)
            .map(|(f, v)| {
                let mut r = vec![format_number(f.tolerance_deg, 9)];
                r.extend(cells(f));
                r.extend(cells(v));
                r
            })
            .collect();
        let table = CsvTable::new(
            "node_types.csv",
            format!(
                "cpmesh node types against tolerance: one row per tolerance; {} hex-dual nodes, {} vertex nodes",
                beams.nodes.len(),
                beams.vertex_nodes.len()
            ),
        )
        .note(type_guarantee("the tolerance"))
        .cols(columns);
        ctx.write_documented("node_types.csv", table.markdown(), |w| {
            let mut t = table.writer(w)?;
            for r in &rows {
                t.row(r)?;
            }
            t.finish()
        })?;
        let title = "Node types against tolerance";
        let labels: Vec<String> = tols.iter().map(|t| format_number(*t, 3)).collect();
        let sheet = category_chart(
            title,
            "tolerance (deg)",
            "node types",
            &labels,
            &[
                (
                    &format!("hex-dual nodes ({})", beams.nodes.len()) as &str,
                    face.iter().map(|f| f.len() as f64).collect(),
                ),
                (
                    &format!("vertex nodes ({})", beams.vertex_nodes.len()),
                    vertex.iter().map(|v| v.len() as f64).collect(),
                ),
            ],
        )
        .map_err(StageError::other)?;
        ctx.write_bytes("node_types.svg", svg_of(&sheet).as_bytes())?;

        ctx.metric("tolerances_deg", &tols);
        for (key, list) in [("node_types", &face), ("vertex_node_types", &vertex)] {
            ctx.metric(key, list.iter().map(NodeTypes::len).collect::<Vec<_>>());
            ctx.metric(
                &format!("{key}_lower_bound"),
                list.iter().map(|t| t.lower_bound).collect::<Vec<_>>(),
            );
            ctx.metric(
                &format!("{key}_first_fit"),
                list.iter().map(|t| t.first_fit).collect::<Vec<_>>(),
            );
            ctx.metric(
                &format!("{key}_set_cover"),
                list.iter().map(|t| t.set_cover).collect::<Vec<_>>(),
            );
        }
        ctx.metric("nodes", beams.nodes.len());
        ctx.metric("vertex_nodes", beams.vertex_nodes.len());
        let at = type_counts(&beams.nodes, &[beams.node_type_tolerance_deg]);
        let table: Vec<(f64, usize)> = face.iter().map(|t| (t.tolerance_deg, t.len())).collect();
        if let Some(w) = no_standardisation_warning(
            beams.nodes.len(),
            beams.node_type_tolerance_deg,
            at.first().map_or(0, NodeTypes::len),
            &table,
        ) {
            ctx.warn(w);
        }

        let figure = ReportFigure {
            title: title.into(),
            drawing: sheet,
            role: cpmesh_fab::FigureRole::Chart,
        };
        let report = Report {
            tables: vec![ReportTable {
                title: format!(
                    "Node types ({} hex-dual nodes, {} vertex nodes)",
                    beams.nodes.len(),
                    beams.vertex_nodes.len()
                ),
                header: [
                    "tolerance (deg)",
                    "hex-dual node types",
                    "lower bound",
                    "first-fit",
                    "set cover",
                    "vertex node types",
                    "lower bound",
                    "first-fit",
                    "set cover",
                ]
                .map(String::from)
                .to_vec(),
                rows: rows
                    .iter()
                    .map(|r| {
                        [0, 1, 2, 3, 4, 6, 7, 8, 9]
                            .iter()
                            .map(|&k| r[k].clone())
                            .collect()
                    })
                    .collect(),
            }],
            figures: vec![figure.clone()],
            lines: face
                .iter()
                .zip(&vertex)
                .map(|(f, v)| {
                    format!(
                        "tolerance {} deg: {} node types (lower bound {}), {} vertex node types (lower bound {})",
                        f.tolerance_deg,
                        f.len(),
                        f.lower_bound,
                        v.len(),
                        v.lower_bound
                    )
                })
                .collect(),
        };
        ctx.output("figure", vec![figure])?;
        ctx.output("report", report)
    }
}

/// `report.key_plan`.
pub struct KeyPlanStage;

/// Options of `report.key_plan`.
#[derive(serde::Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
struct KeyPlanOpts {
    /// Paper the pages are laid out for (landscape; use the cut sheets' paper)
    #[option(values = ["a3", "a4"], default = "a3")]
    paper: String,
}

#[stage(
    name = "report.key_plan",
    summary = "Key plan for the PDF: plan and axonometric views with every panel, plate and node id at its place",
    options = KeyPlanOpts,
    input(mesh, CpMesh, "the CP mesh (the panels' 3D places)"),
    input(panels, Parts, "the panels of fab.panels, for their ids (face order); default ids P0001, ...", optional),
    input(beams, Beams, "the beam structure: plate and node ids at their places", optional),
    output(report, Tables, "the key plan pages as figures (cpmesh_fab::Report)"),
)]
impl Stage for KeyPlanStage {
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: KeyPlanOpts = ctx.options()?;
        let mesh = ctx.input::<CpMesh>("mesh")?;
        cpmesh_cp::report_input_exactness(
            ctx,
            &mesh,
            "the key plan's incircles and node positions",
        );
        let panels = ctx.input_opt::<cpmesh_fab::PartSet>("panels")?;
        let beams = ctx.input_opt::<Beams>("beams")?;
        let panel_ids = match &panels {
            Some(p) if p.parts.len() == mesh.triangles.len() => {
                Some(p.parts.iter().map(|x| x.id.clone()).collect())
            }
            Some(p) => {
                return Err(StageError::msg(format!(
                    "report.key_plan: `panels` has {} parts for {} mesh faces; wire the panels of fab.panels (one per face)",
                    p.parts.len(),
                    mesh.triangles.len()
                )));
            }
            None => None,
        };
        let input = key_plan::KeyPlanInput {
            mesh: &mesh,
            panel_ids,
            beams: beams.as_deref(),
            units: Units::from_name(ctx.units()).unwrap_or(Units::Unitless),
            paper: if o.paper == "a4" {
                cpmesh_export::Paper::A4Landscape
            } else {
                cpmesh_export::Paper::A3Landscape
            },
        };
        let (figures, stats) = key_plan::key_plan(&input).map_err(StageError::other)?;
        ctx.metric("pages", figures.len());
        let mut lines = Vec::new();
        for (title, view, scale, tiles, labels, full) in &stats.pages {
            let key = format!(
                "{}_{}",
                title.replace(' ', "_"),
                view.name().replace(' ', "_")
            );
            ctx.metric(&format!("{key}_scale"), scale.to_string());
            ctx.metric(&format!("{key}_tiles"), *tiles);
            ctx.metric(&format!("{key}_labels"), *labels);
            // The legibility rule: the share of ids drawn at the full label height.
            ctx.metric(
                &format!("{key}_full_size_share"),
                if *labels == 0 {
                    1.0
                } else {
                    *full as f64 / *labels as f64
                },
            );
            lines.push(format!(
                "key plan, {title}, {}: scale {scale}, {tiles} page(s), {labels} ids, {full} at full size ({} mm)",
                view.name(),
                key_plan::LABEL_MM
            ));
        }
        ctx.output(
            "report",
            Report {
                tables: Vec::new(),
                figures,
                lines,
            },
        )
    }
}

/// Register this plugin's stages (`report.angles`, `report.node_types`,
/// `report.key_plan`).
pub fn register(r: &mut Registry) {
    r.add(Box::new(AnglesStage));
    r.add(Box::new(NodeTypesStage));
    r.add(Box::new(KeyPlanStage));
}

#[cfg(test)]
mod standardisation_tests {
    use super::*;

    #[test]
    fn types_close_to_nodes_suggest_a_tolerance_from_the_table() {
        let table = [(0.5, 950), (1.0, 600), (2.0, 90), (4.0, 20)];
        let w = no_standardisation_warning(1000, 0.5, 950, &table).unwrap();
        assert!(w.starts_with("950 node types for 1000 nodes"), "{w}");
        assert!(
            w.contains("node_type_tolerance_deg = 2 gives 90 types"),
            "{w}"
        );
        // Below 80 % of the nodes: grouping works, no warning.
        assert!(no_standardisation_warning(1000, 0.5, 700, &table).is_none());
        // No tolerance of the table reaches a tenth: say so, with the best it has.
        let w = no_standardisation_warning(1000, 0.5, 950, &table[..2]).unwrap();
        assert!(w.contains("1°, still gives 600"), "{w}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpmesh_pipeline::OptionSpec;

    // The option lists as they were written by hand before the `StageOptions` derive.
    const HAND_WRITTEN_ANGLES: &[OptionSpec] =
        &[
            OptionSpec::float("bin_width_deg", "Histogram bin width, degrees")
                .default("1.0")
                .min(0.0),
        ];
    const HAND_WRITTEN_NODE_TYPES: &[OptionSpec] =
        &[
            OptionSpec::float_array("tolerances_deg", "Tolerances to evaluate, degrees")
                .default("[0.1, 0.25, 0.5, 1.0, 2.0, 5.0]")
                .min(0.0),
        ];

    /// The derive reproduces the hand-written option lists exactly (names, types,
    /// defaults, bounds, input files; docs may have changed since), so configs are unchanged;
    /// the defaults and every enum value deserialize into the options struct.
    #[test]
    fn derived_options_equal_the_hand_written_ones() {
        assert_eq!(
            cpmesh_pipeline::without_docs(AngleOpts::SPECS),
            cpmesh_pipeline::without_docs(HAND_WRITTEN_ANGLES)
        );
        cpmesh_pipeline::check_stage_options::<AngleOpts>().unwrap();
        assert_eq!(
            cpmesh_pipeline::without_docs(NodeTypeOpts::SPECS),
            cpmesh_pipeline::without_docs(HAND_WRITTEN_NODE_TYPES)
        );
        cpmesh_pipeline::check_stage_options::<NodeTypeOpts>().unwrap();
        // report.key_plan was written with the derive: its defaults and values parse.
        cpmesh_pipeline::check_stage_options::<KeyPlanOpts>().unwrap();
    }
}
