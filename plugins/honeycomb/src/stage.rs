//! The `panels.honeycomb` stage and its files.

use std::sync::Arc;

use cpmesh_cp::CpMesh;
use cpmesh_fab::{Report, ReportTable, polygons_obj};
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
    ctx.write_file("honeycomb_panels.csv", |w| {
        writeln!(w, "id,dual_face_vertex,corners,nonplanarity")?;
        for (i, p) in h.panels.iter().enumerate() {
            writeln!(
                w,
                "{},{},{},{:e}",
                h.part_id(prefix, i),
                h.dual_faces[p.dual_face as usize].vertex,
                p.corners.len(),
                p.nonplanarity
            )?;
        }
        Ok(())
    })?;
    ctx.write_file("honeycomb_nodes.csv", |w| {
        writeln!(
            w,
            "face,x_{units},y_{units},z_{units},axis_distance_rel,slide_rel"
        )?;
        for f in 0..h.faces {
            let p = h.points[f];
            writeln!(
                w,
                "{f},{},{},{},{:e},{:e}",
                p.x, p.y, p.z, h.axis_distance[f], h.slide[f]
            )?;
        }
        Ok(())
    })?;
    ctx.write_file("honeycomb_beams.csv", |w| {
        writeln!(w, "id,node_a,node_b,torsion_deg")?;
        for (i, b) in h.beams.iter().enumerate() {
            writeln!(w, "{i},{},{},{:e}", b.0, b.1, b.2)?;
        }
        Ok(())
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
