//! The `panels.honeycomb` stage and its files.

use std::sync::Arc;

use cpmesh_cp::CpMesh;
use cpmesh_fab::{CsvTable, Report, ReportTable, polygons_obj};
use cpmesh_pipeline::{
    ArtifactKind, OptionIssue, OptionSpec, SlotSpec, Stage, StageContext, StageError, StageOptions,
    toml,
};

use crate::structure::{Honeycomb, HoneycombOptions, flat_panels, honeycomb};

/// `panels.honeycomb`: planar quad panels filling the hex-dual faces of a CP mesh.
pub struct HoneycombStage;

/// Options whose values must be > 0 (checked at resolve time as well as at run time).
const POSITIVE: &[&str] = &["fairness_weight", "planarity_target", "cp_tolerance"];

fn write_csvs(ctx: &mut StageContext<'_>, h: &Honeycomb, prefix: &str) -> Result<(), StageError> {
    let units = ctx.units().to_string();
    let panels = CsvTable::new(
        "honeycomb_panels.csv",
        "honeycomb panels: one row per planar panel",
    )
    .col(
        "id",
        "part id, as on the cut sheets and the group in honeycomb.obj",
    )
    .col(
        "dual_face_vertex",
        "the interior CP mesh vertex (0-based) whose hex-dual face the panel is part of",
    )
    .col(
        "corners",
        "4 for a quad (apex and three nodes), 3 for the extra triangle of an odd dual face",
    )
    .col(
        "nonplanarity",
        "distance between the diagonals / mean edge length; 0 for triangles",
    );
    ctx.write_documented(&panels.file, panels.markdown(), |w| {
        let mut t = panels.writer(w)?;
        for (i, p) in h.panels.iter().enumerate() {
            t.row([
                h.part_id(prefix, i),
                h.dual_faces[p.dual_face as usize].vertex.to_string(),
                p.corners.len().to_string(),
                format!("{:e}", p.nonplanarity),
            ])?;
        }
        t.finish()
    })?;
    let nodes = CsvTable::new(
        "honeycomb_nodes.csv",
        "honeycomb nodes: one row per CP mesh face (the node on its incircle axis)",
    )
    .note(format!(
        "Lengths in {units}; L is the mean hex-dual edge length."
    ))
    .col("face", "the CP mesh face (0-based) of the node")
    .col(format!("x_{units}"), "node point x")
    .col(format!("y_{units}"), "node point y")
    .col(format!("z_{units}"), "node point z")
    .col(
        "axis_distance_rel",
        "distance of the node from its incircle axis / L",
    )
    .col(
        "slide_rel",
        "signed slide along the axis from the incircle centre / L",
    );
    ctx.write_documented(&nodes.file, nodes.markdown(), |w| {
        let mut t = nodes.writer(w)?;
        for f in 0..h.faces {
            let p = h.points[f];
            t.row([
                f.to_string(),
                p.x.to_string(),
                p.y.to_string(),
                p.z.to_string(),
                format!("{:e}", h.axis_distance[f]),
                format!("{:e}", h.slide[f]),
            ])?;
        }
        t.finish()
    })?;
    let beams = CsvTable::new("honeycomb_beams.csv", "honeycomb beams: one row per interior CP mesh edge (a hex-dual beam between two nodes)")
        .col("id", "beam number (0-based)")
        .col("node_a", "face of the node at end a (as in honeycomb_nodes.csv)")
        .col("node_b", "face of the node at end b")
        .col("torsion_deg", "angle between the planes of the beam and each end's axis; 0 when both nodes are on their axes");
    ctx.write_documented(&beams.file, beams.markdown(), |w| {
        let mut t = beams.writer(w)?;
        for (i, b) in h.beams.iter().enumerate() {
            t.row([
                i.to_string(),
                b.0.to_string(),
                b.1.to_string(),
                format!("{:e}", b.2),
            ])?;
        }
        t.finish()
    })
}

impl Stage for HoneycombStage {
    fn name(&self) -> &'static str {
        "panels.honeycomb"
    }
    fn summary(&self) -> &'static str {
        "Honeycomb (Fig. 11): each hex-dual face split into planar quads around an apex; nodes on their incircle axes"
    }
    fn options(&self) -> &'static [OptionSpec] {
        HoneycombOptions::SPECS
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
                "flat honeycomb panels (cpmesh_fab::PartSet)",
            ),
            SlotSpec::required(
                "report",
                ArtifactKind::Tables,
                "summary and continuation tables (cpmesh_fab::Report)",
            ),
        ];
        S
    }
    fn files(&self, _options: &cpmesh_pipeline::toml::Table) -> Vec<&'static str> {
        vec![
            "honeycomb.obj",
            "honeycomb_beams.csv",
            "honeycomb_nodes.csv",
            "honeycomb_panels.csv",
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
        let opts: HoneycombOptions = ctx.options()?;
        let mesh: Arc<CpMesh> = ctx.input("mesh")?;
        cpmesh_cp::report_input_exactness(
            ctx,
            &mesh,
            "torsion-free honeycomb nodes on the incircle axes",
        );
        let h = honeycomb(&mesh, &opts).map_err(StageError::other)?;
        let parts = flat_panels(&h, &opts.id_prefix).map_err(StageError::other)?;
        let max_flat = parts.max_flatness_error();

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

        let (np, axis, torsion) = (
            h.max_nonplanarity(),
            h.max_axis_distance(),
            h.max_torsion_deg(),
        );
        ctx.metric("panels", h.panels.len());
        ctx.metric("quads", h.quads());
        ctx.metric("triangles", h.triangles());
        ctx.metric("dual_faces", h.dual_faces.len());
        ctx.metric("boundary_vertices_without_panels", h.boundary_vertices);
        ctx.metric("max_quad_nonplanarity", np);
        ctx.metric("max_node_axis_distance_rel", axis);
        ctx.metric("max_node_slide_rel", h.max_slide());
        ctx.metric("max_beam_torsion_deg", torsion);
        ctx.metric("max_flattening_error", max_flat);
        ctx.metric("mean_dual_edge_length", h.scale);
        ctx.metric("continuation_rounds", h.rounds.len());
        ctx.metric("timing", &h.times);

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
        let summary = ReportTable {
            title: "Honeycomb panels".into(),
            header: vec!["quantity".into(), "value".into()],
            rows: [
                (
                    "panels (quads + triangles)",
                    format!("{} ({} + {})", h.panels.len(), h.quads(), h.triangles()),
                ),
                ("max quad non-planarity", format!("{np:.3e}")),
                ("max node distance from its axis / L", format!("{axis:.3e}")),
                (
                    "max node slide along its axis / L",
                    format!("{:.3e}", h.max_slide()),
                ),
                ("max hex-dual beam torsion (deg)", format!("{torsion:.3e}")),
                ("max flattening error", format!("{max_flat:.3e}")),
            ]
            .into_iter()
            .map(|(k, v)| vec![k.to_string(), v])
            .collect(),
        };
        let report = Report {
            tables: vec![summary, rounds],
            figures: Vec::new(),
            lines: vec![format!(
                "honeycomb: {} panels, max quad non-planarity {np:.3e}, max node axis distance {axis:.3e} L, max beam torsion {torsion:.3e} deg, max flattening error {max_flat:.3e}",
                h.panels.len()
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
            HoneycombOptions::from_defaults().unwrap(),
            HoneycombOptions::default()
        );
        assert_eq!(HoneycombStage.options().len(), 9);
    }
}
