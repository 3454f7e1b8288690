//! The `panels.honeycomb` stage and its files.

use std::sync::Arc;

use cpmesh_cp::CpMesh;
use cpmesh_fab::{CsvTable, Report, ReportTable, polygons_obj};
use cpmesh_pipeline::{CsvRow, Metrics, OptionIssue, Stage, StageContext, StageError, stage, toml};
use glam::DVec3;

use crate::structure::{Honeycomb, HoneycombOptions, HoneycombTimes, flat_panels, honeycomb};

/// `panels.honeycomb`: planar quad panels filling the hex-dual faces of a CP mesh.
pub struct HoneycombStage;

/// Options whose values must be > 0 (checked at resolve time as well as at run time).
const POSITIVE: &[&str] = &["fairness_weight", "planarity_target", "cp_tolerance"];

/// The stage's manifest metrics; the labelled ones are the rows of its summary table.
#[derive(Metrics)]
struct HoneycombMetrics<'a> {
    #[metric(label = "panels")]
    panels: usize,
    #[metric(label = "quads")]
    quads: usize,
    #[metric(label = "triangles")]
    triangles: usize,
    dual_faces: usize,
    boundary_vertices_without_panels: usize,
    #[metric(label = "max quad non-planarity", fmt = "{:.3e}")]
    max_quad_nonplanarity: f64,
    #[metric(label = "max node distance from its axis / L", fmt = "{:.3e}")]
    max_node_axis_distance_rel: f64,
    #[metric(label = "max node slide along its axis / L", fmt = "{:.3e}")]
    max_node_slide_rel: f64,
    #[metric(label = "max hex-dual beam torsion (deg)", fmt = "{:.3e}")]
    max_beam_torsion_deg: f64,
    #[metric(label = "max flattening error", fmt = "{:.3e}")]
    max_flattening_error: f64,
    mean_dual_edge_length: f64,
    continuation_rounds: usize,
    timing: &'a HoneycombTimes,
}

/// A row of `honeycomb_panels.csv`.
#[derive(CsvRow)]
struct PanelRow {
    /// part id, as on the cut sheets and the group in honeycomb.obj
    id: String,
    /// the interior CP mesh vertex (0-based) whose hex-dual face the panel is part of
    dual_face_vertex: u32,
    /// 4 for a quad (apex and three nodes), 3 for the extra triangle of an odd dual face
    corners: usize,
    /// distance between the diagonals / mean edge length; 0 for triangles
    #[column(fmt = "{:e}")]
    nonplanarity: f64,
}

/// A row of `honeycomb_nodes.csv`.
#[derive(CsvRow)]
struct NodeRow {
    /// the CP mesh face (0-based) of the node
    face: usize,
    /// node point {axis}
    #[column(xyz, name = "{axis}_{units}")]
    point: DVec3,
    /// distance of the node from its incircle axis / L
    #[column(fmt = "{:e}")]
    axis_distance_rel: f64,
    /// signed slide along the axis from the incircle centre / L
    #[column(fmt = "{:e}")]
    slide_rel: f64,
}

/// A row of `honeycomb_beams.csv`.
#[derive(CsvRow)]
struct BeamRow {
    /// beam number (0-based)
    id: usize,
    /// face of the node at end a (as in honeycomb_nodes.csv)
    node_a: u32,
    /// face of the node at end b
    node_b: u32,
    /// angle between the planes of the beam and each end's axis; 0 when both nodes are on their axes
    #[column(fmt = "{:e}")]
    torsion_deg: f64,
}

fn write_csvs(ctx: &mut StageContext<'_>, h: &Honeycomb, prefix: &str) -> Result<(), StageError> {
    let units = ctx.units().to_string();
    CsvTable::new(
        "honeycomb_panels.csv",
        "honeycomb panels: one row per planar panel",
    )
    .columns_of::<PanelRow>(&units)
    .write(
        ctx,
        h.panels.iter().enumerate().map(|(i, p)| PanelRow {
            id: h.part_id(prefix, i),
            dual_face_vertex: h.dual_faces[p.dual_face as usize].vertex,
            corners: p.corners.len(),
            nonplanarity: p.nonplanarity,
        }),
    )?;
    CsvTable::new(
        "honeycomb_nodes.csv",
        "honeycomb nodes: one row per CP mesh face (the node on its incircle axis)",
    )
    .note(format!(
        "Lengths in {units}; L is the mean hex-dual edge length."
    ))
    .columns_of::<NodeRow>(&units)
    .write(
        ctx,
        (0..h.faces).map(|f| NodeRow {
            face: f,
            point: h.points[f],
            axis_distance_rel: h.axis_distance[f],
            slide_rel: h.slide[f],
        }),
    )?;
    CsvTable::new(
        "honeycomb_beams.csv",
        "honeycomb beams: one row per interior CP mesh edge (a hex-dual beam between two nodes)",
    )
    .columns_of::<BeamRow>(&units)
    .write(
        ctx,
        h.beams.iter().enumerate().map(|(i, b)| BeamRow {
            id: i,
            node_a: b.0,
            node_b: b.1,
            torsion_deg: b.2,
        }),
    )
}

#[stage(
    name = "panels.honeycomb",
    summary = "Honeycomb (Fig. 11): each hex-dual face split into planar quads around an apex; nodes on their incircle axes",
    options = HoneycombOptions,
    input(mesh, CpMesh, "the CP mesh (cpmesh_cp::CpMesh)"),
    output(panels, Parts, "flat honeycomb panels (cpmesh_fab::PartSet)"),
    output(report, Tables, "summary and continuation tables (cpmesh_fab::Report)"),
    files = [
        "honeycomb.obj",
        "honeycomb_beams.csv",
        "honeycomb_nodes.csv",
        "honeycomb_panels.csv",
    ],
)]
impl Stage for HoneycombStage {
    fn validate(&self, options: &toml::Table) -> Vec<OptionIssue> {
        let mut issues = OptionIssue::not_positive(options, POSITIVE);
        issues.extend(OptionIssue::outside_open_interval(
            options, "fade", 0.0, 1.0,
        ));
        issues
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let opts: HoneycombOptions = ctx.options()?;
        let mesh: Arc<CpMesh> = ctx.input("mesh")?;
        cpmesh_cp::report_input_exactness(
            ctx,
            &mesh,
            "torsion-free honeycomb nodes on the incircle axes",
        );
        let h = honeycomb(&mesh, &opts).map_err(StageError::other)?;
        let parts = flat_panels(&h, &opts.id_prefix).map_err(StageError::other)?;

        let obj_panels: Vec<(String, Vec<u32>)> = (0..h.panels.len())
            .map(|i| (h.part_id(&opts.id_prefix, i), h.panels[i].corners.clone()))
            .collect();
        let obj = polygons_obj(
            &format!("cpmesh honeycomb panels; units: {}", ctx.units()),
            &h.points,
            &obj_panels,
        );
        ctx.write_bytes("honeycomb.obj", obj.as_bytes())?;
        write_csvs(ctx, &h, &opts.id_prefix)?;

        let m = HoneycombMetrics {
            panels: h.panels.len(),
            quads: h.quads(),
            triangles: h.triangles(),
            dual_faces: h.dual_faces.len(),
            boundary_vertices_without_panels: h.boundary_vertices,
            max_quad_nonplanarity: h.max_nonplanarity(),
            max_node_axis_distance_rel: h.max_axis_distance(),
            max_node_slide_rel: h.max_slide(),
            max_beam_torsion_deg: h.max_torsion_deg(),
            max_flattening_error: parts.max_flatness_error(),
            mean_dual_edge_length: h.scale,
            continuation_rounds: h.rounds.len(),
            timing: &h.times,
        };
        m.record(ctx);

        let rounds = ReportTable {
            title: "Honeycomb continuation".into(),
            header: [
                "round",
                "fairness weight",
                "max quad non-planarity",
                "iterations",
            ]
            .map(String::from)
            .to_vec(),
            rows: h
                .rounds
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    vec![
                        (i + 1).to_string(),
                        format!("{:.1e}", r.fairness_weight),
                        format!("{:.3e}", r.max_nonplanarity),
                        r.cost.iterations.to_string(),
                    ]
                })
                .collect(),
        };
        let report = Report {
            tables: vec![ReportTable::quantities("Honeycomb panels", &m), rounds],
            figures: Vec::new(),
            lines: vec![format!(
                "honeycomb: {} panels, max quad non-planarity {:.3e}, max node axis distance {:.3e} L, max beam torsion {:.3e} deg, max flattening error {:.3e}",
                m.panels,
                m.max_quad_nonplanarity,
                m.max_node_axis_distance_rel,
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
            HoneycombOptions::from_defaults().unwrap(),
            HoneycombOptions::default()
        );
        assert_eq!(HoneycombStage.options().len(), 9);
    }
}
