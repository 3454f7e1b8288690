//! The `panels.trihex` stage and its files.

use std::sync::Arc;

use cpmesh_cp::CpMesh;
use cpmesh_export::{SvgOptions, Units, sheet_to_svg};
use cpmesh_fab::{CsvTable, Report, ReportFigure, ReportTable, polygons_obj};
use cpmesh_pipeline::{
    ArtifactKind, OptionIssue, OptionSpec, SlotSpec, Stage, StageContext, StageError, StageOptions,
    toml,
};

use crate::plot::tradeoff_figure;
use crate::structure::{TriHex, TriHexOptions, flat_panels, trihex};

/// `panels.trihex`: planar tri-hex panels from the contact points of a CP mesh.
pub struct TriHexStage;

/// Options whose values must be > 0 (checked at resolve time as well as at run time).
const POSITIVE: &[&str] = &[
    "closeness_weight",
    "regularity_weight",
    "planarity_target",
    "cp_tolerance",
];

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
    let polygons = CsvTable::new("trihex_polygons.csv", "tri-hex vertex polygons: one row per CP mesh vertex (the polygon of the contact points around it)")
        .note("L is the mean tri-hex edge length; non-planarity is the distance of the corners from their best-fit plane relative to L (see the tri-hex stage).")
        .col("id", "part id, as on the cut sheets and the group in trihex.obj")
        .col("cp_vertex", "the CP mesh vertex (0-based) of the polygon")
        .col("corners", "number of corners (tri-hex vertices = CP edges)")
        .col("boundary", "true for an open polygon at the mesh boundary")
        .col("nonplanarity", "non-planarity of the polygon")
        .col("irregularity_rel", "interior polygons: max |distance to the centroid - mean distance| / L");
    ctx.write_documented(&polygons.file, polygons.markdown(), |w| {
        let mut out = polygons.writer(w)?;
        for (i, p) in t.polygons.iter().enumerate() {
            out.row([
                t.polygon_id(&opts.polygon_prefix, i),
                p.vertex.to_string(),
                p.corners.len().to_string(),
                p.boundary.to_string(),
                format!("{:e}", p.nonplanarity),
                format!("{:e}", p.irregularity),
            ])?;
        }
        out.finish()
    })?;
    let shifts = t.shifts();
    let nodes = CsvTable::new(
        "trihex_nodes.csv",
        "tri-hex vertices (nodes): one row per CP mesh edge (the vertex near its contact point)",
    )
    .note(format!("Lengths in {units}."))
    .col("id", "node number (0-based)")
    .col(
        "cp_edge",
        "the CP mesh edge (0-based) whose contact point the node replaces",
    )
    .col(format!("x_{units}"), "node point x")
    .col(format!("y_{units}"), "node point y")
    .col(format!("z_{units}"), "node point z")
    .col("axis_x", "unit node axis x")
    .col("axis_y", "unit node axis y")
    .col("axis_z", "unit node axis z")
    .col(
        "shift_rel",
        "distance of the node from its contact point / L",
    );
    ctx.write_documented(&nodes.file, nodes.markdown(), |w| {
        let mut out = nodes.writer(w)?;
        for (e, p) in t.points.iter().enumerate() {
            let a = t.axes[e];
            out.row([
                e.to_string(),
                e.to_string(),
                p.x.to_string(),
                p.y.to_string(),
                p.z.to_string(),
                a.x.to_string(),
                a.y.to_string(),
                a.z.to_string(),
                format!("{:e}", shifts[e]),
            ])?;
        }
        out.finish()
    })?;
    let beams = CsvTable::new(
        "trihex_beams.csv",
        "tri-hex beams: one row per edge of a tri-hex triangle",
    )
    .note(format!("Lengths in {units}."))
    .col("id", "beam number (0-based)")
    .col("node_a", "node at end a (as in trihex_nodes.csv)")
    .col("node_b", "node at end b")
    .col(
        "cp_face",
        "the CP mesh face (0-based) whose triangle the beam bounds",
    )
    .col(format!("length_{units}"), "distance between the two nodes")
    .col(
        "torsion_deg",
        "angle between the planes of the beam and each end's node axis",
    );
    ctx.write_documented(&beams.file, beams.markdown(), |w| {
        let mut out = beams.writer(w)?;
        for (i, b) in t.beams.iter().enumerate() {
            out.row([
                i.to_string(),
                b.ends[0].to_string(),
                b.ends[1].to_string(),
                b.face.to_string(),
                b.length.to_string(),
                format!("{:e}", b.torsion_deg),
            ])?;
        }
        out.finish()
    })?;
    let tradeoff = CsvTable::new("trihex_tradeoff.csv", "tri-hex continuation: one row per round (planarity against closeness to the contact points)")
        .note("Weights multiply squared residuals; shifts and irregularity are relative to L.")
        .col("round", "round number (1-based)")
        .col("closeness_weight", "weight of the closeness term (iii)")
        .col("regularity_weight", "weight of the regularity term (ii)")
        .col("max_hexagon_nonplanarity", "max non-planarity over the hexagons (valence-6 polygons)")
        .col("max_nonplanarity", "max non-planarity over all polygons with four or more vertices")
        .col("max_shift_rel", "largest vertex shift from its contact point / L")
        .col("mean_shift_rel", "mean vertex shift from its contact point / L")
        .col("max_irregularity_rel", "max irregularity over the interior polygons / L")
        .col("iterations", "solver iterations of the round");
    ctx.write_documented(&tradeoff.file, tradeoff.markdown(), |w| {
        let mut out = tradeoff.writer(w)?;
        for (i, r) in t.rounds.iter().enumerate() {
            out.row([
                (i + 1).to_string(),
                format!("{:e}", r.closeness_weight),
                format!("{:e}", r.regularity_weight),
                format!("{:e}", r.max_hexagon_nonplanarity),
                format!("{:e}", r.max_nonplanarity),
                format!("{:e}", r.max_shift),
                format!("{:e}", r.mean_shift),
                format!("{:e}", r.max_irregularity),
                r.cost.iterations.to_string(),
            ])?;
        }
        out.finish()
    })
}

impl Stage for TriHexStage {
    fn name(&self) -> &'static str {
        "panels.trihex"
    }
    fn summary(&self) -> &'static str {
        "Tri-hex mesh (Fig. 12): contact points as vertices, planar vertex polygons and face triangles, beams with node axes"
    }
    fn options(&self) -> &'static [OptionSpec] {
        TriHexOptions::SPECS
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required(
            "mesh",
            ArtifactKind::CpMesh,
            "the CP mesh (cpmesh_cp::CpMesh)",
        )];
        S
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[
            SlotSpec::required(
                "panels",
                ArtifactKind::Parts,
                "flat polygons and triangles (cpmesh_fab::PartSet)",
            ),
            SlotSpec::required(
                "report",
                ArtifactKind::Tables,
                "summary, trade-off table and figure (cpmesh_fab::Report)",
            ),
        ];
        S
    }
    fn files(&self, _options: &cpmesh_pipeline::toml::Table) -> Vec<&'static str> {
        vec![
            "trihex.obj",
            "trihex_beams.csv",
            "trihex_nodes.csv",
            "trihex_polygons.csv",
            "trihex_tradeoff.csv",
            "trihex_tradeoff.svg",
        ]
    }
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

        let max_flat = parts.max_flatness_error();
        let (hex, all, shift) = (
            t.max_hexagon_nonplanarity(),
            t.max_nonplanarity(),
            t.max_shift(),
        );
        let (torsion, mean_torsion) = (t.max_torsion_deg(), t.mean_torsion_deg());
        ctx.metric("polygons", t.polygons.len());
        ctx.metric(
            "hexagons",
            t.polygons.iter().filter(|p| p.corners.len() == 6).count(),
        );
        ctx.metric("triangles", t.triangles.len());
        ctx.metric("vertices", t.points.len());
        ctx.metric("skipped_vertices", t.skipped_vertices);
        ctx.metric("max_hexagon_nonplanarity", hex);
        ctx.metric("max_polygon_nonplanarity", all);
        ctx.metric("max_shift_rel", shift);
        ctx.metric("max_irregularity_rel", t.max_irregularity());
        ctx.metric("max_flattening_error", max_flat);
        ctx.metric("beams", t.beams.len());
        ctx.metric("max_beam_torsion_deg", torsion);
        ctx.metric("mean_beam_torsion_deg", mean_torsion);
        ctx.metric("mean_edge_length", t.scale);
        ctx.metric("continuation_rounds", t.rounds.len());
        ctx.metric("tradeoff", &t.rounds);
        ctx.metric("timing", &t.times);

        let summary = ReportTable {
            title: "Tri-hex panels".into(),
            header: vec!["quantity".into(), "value".into()],
            rows: [
                (
                    "vertex polygons (hexagons)",
                    format!(
                        "{} ({})",
                        t.polygons.len(),
                        t.polygons.iter().filter(|p| p.corners.len() == 6).count()
                    ),
                ),
                ("face triangles", t.triangles.len().to_string()),
                ("max hexagon non-planarity", format!("{hex:.3e}")),
                ("max polygon non-planarity", format!("{all:.3e}")),
                (
                    "largest vertex shift (% of L)",
                    format!("{:.3}", 100.0 * shift),
                ),
                (
                    "max irregularity (% of L)",
                    format!("{:.3}", 100.0 * t.max_irregularity()),
                ),
                ("max flattening error", format!("{max_flat:.3e}")),
                (
                    "beams; max / mean torsion (deg)",
                    format!("{}; {torsion:.3} / {mean_torsion:.3}", t.beams.len()),
                ),
            ]
            .into_iter()
            .map(|(k, v)| vec![k.to_string(), v])
            .collect(),
        };
        let report = Report {
            tables: vec![summary, tradeoff_table(&t)],
            figures: vec![ReportFigure {
                title: "Tri-hex trade-off: planarity against largest shift".into(),
                drawing: figure,
                role: cpmesh_fab::FigureRole::Chart,
            }],
            lines: vec![format!(
                "tri-hex: {} polygons, max hexagon non-planarity {hex:.3e}, largest shift {:.2} % of L, max beam torsion {torsion:.3} deg, max flattening error {max_flat:.3e}",
                t.polygons.len(),
                100.0 * shift
            )],
        };
        ctx.output("panels", parts)?;
        ctx.output("report", report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn declared_defaults_are_the_struct_defaults() {
        assert_eq!(
            TriHexOptions::from_defaults().unwrap(),
            TriHexOptions::default()
        );
        assert_eq!(TriHexStage.options().len(), 10);
    }
}
