//! The `panels.trihex` stage and its files.

use std::sync::Arc;

use cpmesh_cp::CpMesh;
use cpmesh_export::{SvgOptions, Units, sheet_to_svg};
use cpmesh_fab::{CsvTable, Report, ReportFigure, ReportTable, polygons_obj};
use cpmesh_pipeline::{CsvRow, Metrics, OptionIssue, Stage, StageContext, StageError, stage, toml};
use glam::DVec3;

use crate::plot::tradeoff_figure;
use crate::structure::{Round, TriHex, TriHexOptions, TriHexTimes, flat_panels, trihex};

/// `panels.trihex`: planar tri-hex panels from the contact points of a CP mesh.
pub struct TriHexStage;

/// Options whose values must be > 0 (checked at resolve time as well as at run time).
const POSITIVE: &[&str] = &[
    "closeness_weight",
    "regularity_weight",
    "planarity_target",
    "cp_tolerance",
];

/// The stage's manifest metrics; the labelled ones are the rows of its summary table.
#[derive(Metrics)]
struct TriHexMetrics<'a> {
    #[metric(label = "vertex polygons")]
    polygons: usize,
    #[metric(label = "hexagons")]
    hexagons: usize,
    #[metric(label = "face triangles")]
    triangles: usize,
    vertices: usize,
    skipped_vertices: usize,
    #[metric(label = "max hexagon non-planarity", fmt = "{:.3e}")]
    max_hexagon_nonplanarity: f64,
    #[metric(label = "max polygon non-planarity", fmt = "{:.3e}")]
    max_polygon_nonplanarity: f64,
    #[metric(label = "largest vertex shift (% of L)", fmt = "{:.3}", percent)]
    max_shift_rel: f64,
    #[metric(label = "max irregularity (% of L)", fmt = "{:.3}", percent)]
    max_irregularity_rel: f64,
    #[metric(label = "max flattening error", fmt = "{:.3e}")]
    max_flattening_error: f64,
    #[metric(label = "beams")]
    beams: usize,
    #[metric(label = "max beam torsion (deg)", fmt = "{:.3}")]
    max_beam_torsion_deg: f64,
    #[metric(label = "mean beam torsion (deg)", fmt = "{:.3}")]
    mean_beam_torsion_deg: f64,
    mean_edge_length: f64,
    continuation_rounds: usize,
    tradeoff: &'a [Round],
    timing: &'a TriHexTimes,
}

/// A row of `trihex_polygons.csv`.
#[derive(CsvRow)]
struct PolygonRow {
    /// part id, as on the cut sheets and the group in trihex.obj
    id: String,
    /// the CP mesh vertex (0-based) of the polygon
    cp_vertex: u32,
    /// number of corners (tri-hex vertices = CP edges)
    corners: usize,
    /// true for an open polygon at the mesh boundary
    boundary: bool,
    /// non-planarity of the polygon
    #[column(fmt = "{:e}")]
    nonplanarity: f64,
    /// interior polygons: max |distance to the centroid - mean distance| / L
    #[column(fmt = "{:e}")]
    irregularity_rel: f64,
}

/// A row of `trihex_nodes.csv`.
#[derive(CsvRow)]
struct NodeRow {
    /// node number (0-based)
    id: usize,
    /// the CP mesh edge (0-based) whose contact point the node replaces
    cp_edge: usize,
    /// node point {axis}
    #[column(xyz, name = "{axis}_{units}")]
    point: DVec3,
    /// unit node axis {axis}
    #[column(xyz)]
    axis: DVec3,
    /// distance of the node from its contact point / L
    #[column(fmt = "{:e}")]
    shift_rel: f64,
}

/// A row of `trihex_beams.csv`.
#[derive(CsvRow)]
struct BeamRow {
    /// beam number (0-based)
    id: usize,
    /// node at end a (as in trihex_nodes.csv)
    node_a: u32,
    /// node at end b
    node_b: u32,
    /// the CP mesh face (0-based) whose triangle the beam bounds
    cp_face: u32,
    /// distance between the two nodes
    #[column(name = "length_{units}")]
    length: f64,
    /// angle between the planes of the beam and each end's node axis
    #[column(fmt = "{:e}")]
    torsion_deg: f64,
}

/// A row of `trihex_tradeoff.csv`.
#[derive(CsvRow)]
struct TradeoffRow {
    /// round number (1-based)
    round: usize,
    /// weight of the closeness term (iii)
    #[column(fmt = "{:e}")]
    closeness_weight: f64,
    /// weight of the regularity term (ii)
    #[column(fmt = "{:e}")]
    regularity_weight: f64,
    /// max non-planarity over the hexagons (valence-6 polygons)
    #[column(fmt = "{:e}")]
    max_hexagon_nonplanarity: f64,
    /// max non-planarity over all polygons with four or more vertices
    #[column(fmt = "{:e}")]
    max_nonplanarity: f64,
    /// largest vertex shift from its contact point / L
    #[column(fmt = "{:e}")]
    max_shift_rel: f64,
    /// mean vertex shift from its contact point / L
    #[column(fmt = "{:e}")]
    mean_shift_rel: f64,
    /// max irregularity over the interior polygons / L
    #[column(fmt = "{:e}")]
    max_irregularity_rel: f64,
    /// solver iterations of the round
    iterations: usize,
}

/// The trade-off table: one row per continuation round.
pub fn tradeoff_table(t: &TriHex) -> ReportTable {
    ReportTable {
        title: "Tri-hex trade-off (continuation rounds)".into(),
        header: [
            "closeness weight",
            "regularity weight",
            "max hexagon non-planarity",
            "max polygon non-planarity",
            "largest shift (% L)",
            "mean shift (% L)",
            "max irregularity (% L)",
            "iterations",
        ]
        .map(String::from)
        .to_vec(),
        rows: t
            .rounds
            .iter()
            .map(|r| {
                vec![
                    format!("{:.0e}", r.closeness_weight),
                    format!("{:.0e}", r.regularity_weight),
                    format!("{:.2e}", r.max_hexagon_nonplanarity),
                    format!("{:.2e}", r.max_nonplanarity),
                    format!("{:.3}", 100.0 * r.max_shift),
                    format!("{:.3}", 100.0 * r.mean_shift),
                    format!("{:.3}", 100.0 * r.max_irregularity),
                    r.cost.iterations.to_string(),
                ]
            })
            .collect(),
    }
}

fn write_files(
    ctx: &mut StageContext<'_>,
    t: &TriHex,
    opts: &TriHexOptions,
) -> Result<(), StageError> {
    let units = ctx.units().to_string();
    let mut panels: Vec<(String, Vec<u32>)> = t
        .polygons
        .iter()
        .enumerate()
        .map(|(i, p)| (t.polygon_id(&opts.polygon_prefix, i), p.corners.clone()))
        .collect();
    panels.extend(
        t.triangles
            .iter()
            .enumerate()
            .map(|(f, tri)| (t.triangle_id(&opts.triangle_prefix, f), tri.to_vec())),
    );
    let obj = polygons_obj(
        &format!("cpmesh tri-hex panels; units: {units}"),
        &t.points,
        &panels,
    );
    ctx.write_bytes("trihex.obj", obj.as_bytes())?;
    CsvTable::new("trihex_polygons.csv", "tri-hex vertex polygons: one row per CP mesh vertex (the polygon of the contact points around it)")
        .note("L is the mean tri-hex edge length; non-planarity is the distance of the corners from their best-fit plane relative to L (see the tri-hex stage).")
        .columns_of::<PolygonRow>(&units)
        .write(ctx, t.polygons.iter().enumerate().map(|(i, p)| PolygonRow {
            id: t.polygon_id(&opts.polygon_prefix, i),
            cp_vertex: p.vertex,
            corners: p.corners.len(),
            boundary: p.boundary,
            nonplanarity: p.nonplanarity,
            irregularity_rel: p.irregularity,
        }))?;
    let shifts = t.shifts();
    CsvTable::new(
        "trihex_nodes.csv",
        "tri-hex vertices (nodes): one row per CP mesh edge (the vertex near its contact point)",
    )
    .note(format!("Lengths in {units}."))
    .columns_of::<NodeRow>(&units)
    .write(
        ctx,
        t.points
            .iter()
            .zip(&t.axes)
            .enumerate()
            .map(|(e, (p, a))| NodeRow {
                id: e,
                cp_edge: e,
                point: *p,
                axis: *a,
                shift_rel: shifts[e],
            }),
    )?;
    CsvTable::new(
        "trihex_beams.csv",
        "tri-hex beams: one row per edge of a tri-hex triangle",
    )
    .note(format!("Lengths in {units}."))
    .columns_of::<BeamRow>(&units)
    .write(
        ctx,
        t.beams.iter().enumerate().map(|(i, b)| BeamRow {
            id: i,
            node_a: b.ends[0],
            node_b: b.ends[1],
            cp_face: b.face,
            length: b.length,
            torsion_deg: b.torsion_deg,
        }),
    )?;
    CsvTable::new("trihex_tradeoff.csv", "tri-hex continuation: one row per round (planarity against closeness to the contact points)")
        .note("Weights multiply squared residuals; shifts and irregularity are relative to L.")
        .columns_of::<TradeoffRow>(&units)
        .write(ctx, t.rounds.iter().enumerate().map(|(i, r)| TradeoffRow {
            round: i + 1,
            closeness_weight: r.closeness_weight,
            regularity_weight: r.regularity_weight,
            max_hexagon_nonplanarity: r.max_hexagon_nonplanarity,
            max_nonplanarity: r.max_nonplanarity,
            max_shift_rel: r.max_shift,
            mean_shift_rel: r.mean_shift,
            max_irregularity_rel: r.max_irregularity,
            iterations: r.cost.iterations,
        }))
}

#[stage(
    name = "panels.trihex",
    summary = "Tri-hex mesh (Fig. 12): contact points as vertices, planar vertex polygons and face triangles, beams with node axes",
    options = TriHexOptions,
    input(mesh, CpMesh, "the CP mesh (cpmesh_cp::CpMesh)"),
    output(panels, Parts, "flat polygons and triangles (cpmesh_fab::PartSet)"),
    output(report, Tables, "summary, trade-off table and figure (cpmesh_fab::Report)"),
    files = [
        "trihex.obj",
        "trihex_beams.csv",
        "trihex_nodes.csv",
        "trihex_polygons.csv",
        "trihex_tradeoff.csv",
        "trihex_tradeoff.svg",
    ],
)]
impl Stage for TriHexStage {
    fn validate(&self, options: &toml::Table) -> Vec<OptionIssue> {
        let mut issues = OptionIssue::not_positive(options, POSITIVE);
        issues.extend(OptionIssue::outside_open_interval(
            options, "fade", 0.0, 1.0,
        ));
        issues
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let opts: TriHexOptions = ctx.options()?;
        let mesh: Arc<CpMesh> = ctx.input("mesh")?;
        cpmesh_cp::report_input_exactness(
            ctx,
            &mesh,
            "the tri-hex vertices at the incircles' contact points",
        );
        let t = trihex(&mesh, &opts).map_err(StageError::other)?;
        let parts = flat_panels(&t, &opts).map_err(StageError::other)?;
        let figure = tradeoff_figure("Tri-hex: planarity against largest shift", &t.rounds)
            .map_err(StageError::other)?;
        let svg = sheet_to_svg(
            &figure,
            &SvgOptions {
                units: Units::Millimetres,
                stroke_width: Some(0.25),
            },
        );
        write_files(ctx, &t, &opts)?;
        ctx.write_bytes("trihex_tradeoff.svg", svg.as_bytes())?;

        let m = TriHexMetrics {
            polygons: t.polygons.len(),
            hexagons: t.polygons.iter().filter(|p| p.corners.len() == 6).count(),
            triangles: t.triangles.len(),
            vertices: t.points.len(),
            skipped_vertices: t.skipped_vertices,
            max_hexagon_nonplanarity: t.max_hexagon_nonplanarity(),
            max_polygon_nonplanarity: t.max_nonplanarity(),
            max_shift_rel: t.max_shift(),
            max_irregularity_rel: t.max_irregularity(),
            max_flattening_error: parts.max_flatness_error(),
            beams: t.beams.len(),
            max_beam_torsion_deg: t.max_torsion_deg(),
            mean_beam_torsion_deg: t.mean_torsion_deg(),
            mean_edge_length: t.scale,
            continuation_rounds: t.rounds.len(),
            tradeoff: &t.rounds,
            timing: &t.times,
        };
        m.record(ctx);
        let report = Report {
            tables: vec![
                ReportTable::quantities("Tri-hex panels", &m),
                tradeoff_table(&t),
            ],
            figures: vec![ReportFigure {
                title: "Tri-hex trade-off: planarity against largest shift".into(),
                drawing: figure,
                role: cpmesh_fab::FigureRole::Chart,
            }],
            lines: vec![format!(
                "tri-hex: {} polygons, max hexagon non-planarity {:.3e}, largest shift {:.2} % of L, max beam torsion {:.3} deg, max flattening error {:.3e}",
                m.polygons,
                m.max_hexagon_nonplanarity,
                100.0 * m.max_shift_rel,
                m.max_beam_torsion_deg,
                m.max_flattening_error,
            )],
        };
        ctx.output("panels", parts)?;
        ctx.output("report", report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpmesh_pipeline::StageOptions;

    #[test]
    fn declared_defaults_are_the_struct_defaults() {
        assert_eq!(
            TriHexOptions::from_defaults().unwrap(),
            TriHexOptions::default()
        );
        assert_eq!(TriHexStage.options().len(), 10);
    }
}
