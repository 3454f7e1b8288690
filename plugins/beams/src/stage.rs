//! The `beams.hexdual` stage and its files.

use std::io::{self, Write};

use cpmesh_cp::CpMesh;
use cpmesh_fab::id::IdFormat;
use cpmesh_fab::{Report, ReportTable};
use cpmesh_pipeline::{
    ArtifactKind, OptionIssue, OptionSpec, SlotSpec, Stage, StageContext, StageError, StageOptions,
};

use crate::structure::{Beams, HexDualOptions, Node, flat_plates, hex_dual};

/// Column-name suffix for lengths: `_mm`, ... (none for unitless projects).
pub fn unit_suffix(units: &str) -> String {
    if units.is_empty() || units == "unitless" {
        String::new()
    } else {
        format!("_{units}")
    }
}

/// Header of `nodes.csv` / `vertex_nodes.csv`.
pub fn nodes_header(units: &str) -> String {
    let u = unit_suffix(units);
    format!("id,x{u},y{u},z{u},axis_x,axis_y,axis_z,members,node_type,valence")
}

/// Header of `beams.csv`. `end_cut_*_deg`: angle in the plate between the beam
/// direction (into the beam) and the node axis at that end (90 = square cut).
pub fn beams_header(units: &str) -> String {
    let u = unit_suffix(units);
    format!(
        "id,node_a,node_b,length{u},end_cut_a_deg,end_cut_b_deg,torsion_deg,part_id,edge,plate_nonplanarity"
    )
}

/// The ids a node table is written with (see `cpmesh_fab::id`).
#[derive(Clone, Debug)]
pub struct NodeIds {
    /// The nodes' own ids (`N…` or `V…`).
    pub node: IdFormat,
    /// Member ids (`B…` for hex-dual nodes); `None`: members are mesh edge numbers.
    pub member: Option<IdFormat>,
    /// Node type ids (`T…`).
    pub node_type: IdFormat,
}

impl NodeIds {
    /// Hex-dual nodes: `N…`, members are beams `B…`.
    pub fn hex_dual(beams: &Beams) -> Self {
        NodeIds {
            node: beams.node_ids(),
            member: Some(beams.beam_ids()),
            node_type: beams.node_type_ids(),
        }
    }
    /// Vertex nodes: `V…`, members are the mesh edges along which their beams run.
    pub fn vertex(beams: &Beams) -> Self {
        NodeIds {
            node: beams.vertex_node_ids(),
            member: None,
            node_type: beams.vertex_node_type_ids(),
        }
    }
}

/// Write nodes as CSV (members `;`-separated, counter-clockwise around the axis).
pub fn write_nodes_csv(
    w: &mut dyn Write,
    nodes: &[Node],
    ids: &NodeIds,
    units: &str,
) -> io::Result<()> {
    writeln!(w, "{}", nodes_header(units))?;
    for n in nodes {
        let members: Vec<String> = n
            .members
            .iter()
            .map(|&m| match &ids.member {
                Some(f) => f.id(m as usize),
                None => m.to_string(),
            })
            .collect();
        writeln!(
            w,
            "{},{},{},{},{},{},{},{},{},{}",
            ids.node.id(n.id as usize),
            n.position.x,
            n.position.y,
            n.position.z,
            n.axis.x,
            n.axis.y,
            n.axis.z,
            members.join(";"),
            ids.node_type.id(n.node_type as usize),
            n.members.len()
        )?;
    }
    Ok(())
}

/// Write beams as CSV: beam and plate id `B…`, its end nodes `N…`.
pub fn write_beams_csv(w: &mut dyn Write, beams: &Beams, units: &str) -> io::Result<()> {
    let (bid, nid) = (beams.beam_ids(), beams.node_ids());
    writeln!(w, "{}", beams_header(units))?;
    for b in &beams.beams {
        writeln!(
            w,
            "{},{},{},{},{},{},{:e},{},{},{:e}",
            bid.id(b.id as usize),
            nid.id(b.nodes[0] as usize),
            nid.id(b.nodes[1] as usize),
            b.length,
            b.end_cut_deg[0],
            b.end_cut_deg[1],
            b.torsion_deg,
            bid.id(b.id as usize),
            b.edge,
            b.plate_nonplanarity
        )?;
    }
    Ok(())
}

/// Write the plates as an OBJ model, one group per part id (`g B0001`).
pub fn write_obj(w: &mut dyn Write, beams: &Beams, units: &str) -> io::Result<()> {
    let bid = beams.beam_ids();
    writeln!(w, "# cpmesh hex-dual beam plates; units: {units}")?;
    writeln!(w, "# one group per plate, named by its part id")?;
    for (k, b) in beams.beams.iter().enumerate() {
        writeln!(w, "g {}", bid.id(b.id as usize))?;
        for p in &b.plate {
            writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
        }
        let base = 4 * k + 1;
        writeln!(w, "f {} {} {} {}", base, base + 1, base + 2, base + 3)?;
    }
    Ok(())
}

/// Node-type table for the report: the most frequent types first, at most `limit` rows.
fn type_table(title: &str, nodes: &[Node], ids: &NodeIds, limit: usize) -> ReportTable {
    // Type ids are dense (0..types), the first node of a type is its representative.
    let mut by_id: Vec<Option<(u32, usize, &Node)>> = Vec::new();
    for n in nodes {
        let t = n.node_type as usize;
        if by_id.len() <= t {
            by_id.resize(t + 1, None);
        }
        match &mut by_id[t] {
            Some(e) => e.1 += 1,
            slot => *slot = Some((n.node_type, 1, n)),
        }
    }
    let mut types: Vec<(u32, usize, &Node)> = by_id.into_iter().flatten().collect();
    types.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let fmt = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.2}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let mut rows: Vec<Vec<String>> = types
        .iter()
        .take(limit)
        .map(|(t, count, rep)| {
            vec![
                ids.node_type.id(*t as usize),
                rep.members.len().to_string(),
                count.to_string(),
                ids.node.id(rep.id as usize),
                fmt(&rep.geometry.gaps_deg),
                fmt(&rep.geometry.inclinations_deg),
            ]
        })
        .collect();
    if types.len() > limit {
        let rest: usize = types[limit..].iter().map(|t| t.1).sum();
        rows.push(vec![
            format!("+{} more", types.len() - limit),
            String::new(),
            rest.to_string(),
            String::new(),
            String::new(),
            String::new(),
        ]);
    }
    ReportTable {
        title: title.into(),
        header: [
            "type",
            "valence",
            "nodes",
            "representative",
            "gaps (deg)",
            "inclinations (deg)",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    }
}

/// `beams.hexdual`: hex-dual beams with node axes from a CP mesh.
pub struct HexDualStage;

impl Stage for HexDualStage {
    fn name(&self) -> &'static str {
        "beams.hexdual"
    }
    fn summary(&self) -> &'static str {
        "Torsion-free hex-dual beams: a node per face on its incircle axis, a planar plate per interior edge"
    }
    fn options(&self) -> &'static [OptionSpec] {
        HexDualOptions::SPECS
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required(
            "mesh",
            ArtifactKind::CpMesh,
            "the CP mesh",
        )];
        S
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[
            SlotSpec::required(
                "beams",
                ArtifactKind::Beams,
                "nodes, beams, vertex nodes (cpmesh_plugin_beams::Beams)",
            ),
            SlotSpec::required(
                "plates",
                ArtifactKind::Parts,
                "flat beam plates (cpmesh_fab::PartSet)",
            ),
            SlotSpec::required(
                "report",
                ArtifactKind::Tables,
                "summary and node-type tables (cpmesh_fab::Report)",
            ),
        ];
        S
    }
    fn validate(&self, options: &cpmesh_pipeline::toml::Table) -> Vec<OptionIssue> {
        let mut issues = Vec::new();
        for name in ["height", "height_fraction"] {
            if let Some(v) = options
                .get(name)
                .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
                && v <= 0.0
            {
                issues.push(OptionIssue::new(name, format!("`{name}` must be > 0")));
            }
        }
        issues
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let opts: HexDualOptions = ctx.options()?;
        let mesh = ctx.input::<CpMesh>("mesh")?;
        let beams = hex_dual(&mesh, &opts).map_err(StageError::other)?;
        let plates = flat_plates(&beams);
        let units = ctx.units().to_string();

        let (node_ids, vertex_ids) = (NodeIds::hex_dual(&beams), NodeIds::vertex(&beams));
        ctx.write_file("nodes.csv", |w| {
            write_nodes_csv(w, &beams.nodes, &node_ids, &units)
        })?;
        ctx.write_file("vertex_nodes.csv", |w| {
            write_nodes_csv(w, &beams.vertex_nodes, &vertex_ids, &units)
        })?;
        ctx.write_file("beams.csv", |w| write_beams_csv(w, &beams, &units))?;
        ctx.write_file("hexdual.obj", |w| write_obj(w, &beams, &units))?;

        let max_torsion = beams.max_torsion_deg();
        let max_np = beams.max_plate_nonplanarity();
        ctx.metric("max_torsion_angle_deg", max_torsion);
        ctx.metric("max_plate_nonplanarity", max_np);
        ctx.metric("beams", beams.beams.len());
        ctx.metric("nodes", beams.nodes.len());
        ctx.metric("node_types", beams.node_type_count);
        ctx.metric(
            "node_type_max_deviation_deg",
            beams.node_type_max_deviation_deg,
        );
        ctx.metric("vertex_nodes", beams.vertex_nodes.len());
        ctx.metric("vertex_node_types", beams.vertex_node_type_count);
        ctx.metric(
            "vertex_node_type_max_deviation_deg",
            beams.vertex_node_type_max_deviation_deg,
        );
        ctx.metric("node_type_tolerance_deg", beams.node_type_tolerance_deg);
        ctx.metric("plate_height", beams.height);
        ctx.metric("setback", beams.setback);

        let tol = beams.node_type_tolerance_deg;
        let summary = ReportTable {
            title: "Hex-dual beams".into(),
            header: vec!["quantity".into(), "value".into()],
            rows: [
                ("nodes", beams.nodes.len().to_string()),
                ("beams", beams.beams.len().to_string()),
                (
                    &format!("plate height ({units})") as &str,
                    format!("{:.4}", beams.height),
                ),
                (
                    &format!("set-back ({units})"),
                    format!("{:.4}", beams.setback),
                ),
                ("max torsion angle (deg)", format!("{max_torsion:.3e}")),
                ("max plate non-planarity", format!("{max_np:.3e}")),
                (
                    &format!("node types at {tol} deg"),
                    beams.node_type_count.to_string(),
                ),
                (
                    &format!("vertex node types at {tol} deg"),
                    beams.vertex_node_type_count.to_string(),
                ),
            ]
            .into_iter()
            .map(|(k, v)| vec![k.to_string(), v])
            .collect(),
        };
        let report = Report {
            tables: vec![
                summary,
                type_table(
                    &format!("Hex-dual node types (tolerance {tol} deg)"),
                    &beams.nodes,
                    &node_ids,
                    30,
                ),
                type_table(
                    &format!("Vertex node types (tolerance {tol} deg)"),
                    &beams.vertex_nodes,
                    &vertex_ids,
                    30,
                ),
            ],
            figures: Vec::new(),
            lines: vec![
                format!("max beam torsion angle: {max_torsion:.3e} deg"),
                format!("max beam plate non-planarity: {max_np:.3e} (relative to plate size)"),
                format!(
                    "{} node types, {} vertex node types at tolerance {tol} deg",
                    beams.node_type_count, beams.vertex_node_type_count
                ),
            ],
        };
        ctx.output("plates", plates)?;
        ctx.output("report", report)?;
        ctx.output("beams", beams)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The option lists as they were written by hand before the `StageOptions` derive.
    const HAND_WRITTEN: &[OptionSpec] = &[
        OptionSpec::float(
            "height",
            "Plate height in model units (default: height_fraction x mean beam length)",
        )
        .optional()
        .min(0.0),
        OptionSpec::float(
            "height_fraction",
            "Plate height relative to the mean beam length, used when height is not set",
        )
        .default("0.2")
        .min(0.0),
        OptionSpec::float(
            "setback",
            "Distance from the node axis along the beam to the plate end, model units",
        )
        .default("0.0")
        .min(0.0),
        OptionSpec::float(
            "node_type_tolerance_deg",
            "Node standardization tolerance on member angles and inclinations, degrees",
        )
        .default("0.5")
        .min(0.0),
    ];

    /// The derive reproduces the hand-written option lists exactly (names, types,
    /// defaults, bounds, input files, docs), so configs and STAGES.md are unchanged;
    /// the defaults and every enum value deserialize into the options struct.
    #[test]
    fn derived_options_equal_the_hand_written_ones() {
        assert_eq!(HexDualOptions::SPECS, HAND_WRITTEN);
        cpmesh_pipeline::check_stage_options::<HexDualOptions>().unwrap();
        assert_eq!(
            HexDualOptions::from_defaults().unwrap(),
            HexDualOptions::default()
        );
    }
}
