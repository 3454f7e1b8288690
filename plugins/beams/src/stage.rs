//! The `beams.hexdual` stage and its files.

use std::io::{self, Write};

use cpmesh_cp::CpMesh;
use cpmesh_fab::{Report, ReportTable};
use cpmesh_pipeline::{OptionIssue, Recipient, Stage, StageContext, StageError, stage};

use cpmesh_export::{Dxf3dWriter, Units};
use cpmesh_fab::{CsvColumn, CsvTable, IdFormat, IdKind};

use crate::drawings::{members_rows, members_table, node_type_drawings, node_type_files};
use crate::grouping::NodeTypes;
use crate::structure::{Beams, HexDualOptions, Node, flat_plates, hex_dual};

/// Column-name suffix for lengths: `_mm`, ... (none for unitless projects).
pub fn unit_suffix(units: &str) -> String {
    if units.is_empty() || units == "unitless" {
        String::new()
    } else {
        format!("_{units}")
    }
}

/// Which node list a file is about: hex-dual nodes (ids `N…`, members are beams
/// `B…`) or vertex nodes (ids `V…`, members are the neighbouring vertex nodes, one
/// per mesh edge).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeKind {
    HexDual,
    Vertex,
}

impl NodeKind {
    fn id_kind(self) -> IdKind {
        match self {
            NodeKind::HexDual => IdKind::Node,
            NodeKind::Vertex => IdKind::VertexNode,
        }
    }
    fn member_kind(self) -> IdKind {
        match self {
            NodeKind::HexDual => IdKind::Beam,
            NodeKind::Vertex => IdKind::VertexNode,
        }
    }
    fn noun(self) -> &'static str {
        match self {
            NodeKind::HexDual => "hex-dual node",
            NodeKind::Vertex => "vertex node",
        }
    }
    fn what(self) -> &'static str {
        match self {
            NodeKind::HexDual => "hex-dual node (one per mesh face, at its incircle centre)",
            NodeKind::Vertex => "vertex node (one per mesh vertex)",
        }
    }
}

/// A documented CSV column (short name: the column lists read like tables).
fn c(name: impl Into<String>, doc: impl Into<String>) -> CsvColumn {
    CsvColumn::new(name, doc)
}

/// The guarantee of the node types, as stated in the CSV files and the report;
/// `tolerance` is e.g. "0.5 deg" or "the tolerance".
pub fn type_guarantee(tolerance: &str) -> String {
    format!(
        "A node's geometry is the cyclic sequence, counter-clockwise around its axis, of \
         (inclination of each member to the axis, angle around the axis to the next member). \
         A node is of a type when some cyclic shift brings every one of these angles within \
         {tolerance} of the type's representative node (not pairwise: two nodes of a \
         type may differ by up to twice that). Mirror images are different types."
    )
}

/// "89 types, lower bound 80" for table titles.
fn types_line(t: &NodeTypes) -> String {
    format!("{} types, lower bound {}", t.len(), t.lower_bound)
}

/// The summary line of a grouping: count, lower bound, first-fit and set cover.
pub fn types_summary(t: &NodeTypes) -> String {
    format!(
        "{} types (lower bound {}{}; first-fit {}, greedy set cover {}; method {}), largest deviation from a representative {:.4} deg",
        t.len(),
        t.lower_bound,
        if t.optimal { ", optimal" } else { "" },
        t.first_fit,
        t.set_cover.map_or_else(
            || "not run (graph too large)".to_string(),
            |c| c.to_string()
        ),
        t.method.name(),
        t.max_deviation_deg
    )
}

fn node_columns(kind: NodeKind, units: &str) -> Vec<CsvColumn> {
    let u = unit_suffix(units);
    vec![
        c("id", format!("{} id", kind.what())),
        c(format!("x{u}"), "node point x"),
        c(format!("y{u}"), "node point y"),
        c(format!("z{u}"), "node point z"),
        c("axis_x", "unit node axis x"),
        c("axis_y", "unit node axis y"),
        c("axis_z", "unit node axis z"),
        c(
            "members",
            match kind {
                NodeKind::HexDual => {
                    "beam ids meeting at the node, ';'-separated, counter-clockwise around the axis"
                }
                NodeKind::Vertex => {
                    "neighbouring vertex node ids (a member along each mesh edge), ';'-separated, counter-clockwise around the axis"
                }
            },
        ),
        c("valence", "number of members"),
        c(
            "type",
            "node type id (see node_catalogue.csv / vertex_node_catalogue.csv)",
        ),
        c(
            "type_first_member",
            "the member of this node that takes the place of member 1 of its type's representative (the cyclic shift)",
        ),
        c(
            "type_deviation_deg",
            "largest angle difference to the type's representative under that shift (<= the tolerance)",
        ),
    ]
}

/// The definition of `nodes.csv` / `vertex_nodes.csv`.
pub fn nodes_table(kind: NodeKind, units: &str, tolerance_deg: f64) -> CsvTable {
    let file = match kind {
        NodeKind::HexDual => "nodes.csv",
        NodeKind::Vertex => "vertex_nodes.csv",
    };
    CsvTable::new(
        file,
        format!("cpmesh {}s: one row per {}", kind.noun(), kind.what()),
    )
    .note(format!("Lengths in {units}."))
    .note(type_guarantee(&format!("{tolerance_deg} deg")))
    .cols(node_columns(kind, units))
}

/// Write nodes as CSV ([`nodes_table`]).
pub fn write_nodes_csv(
    w: &mut dyn Write,
    nodes: &[Node],
    types: &NodeTypes,
    kind: NodeKind,
    units: &str,
) -> io::Result<()> {
    let mut t = nodes_table(kind, units, types.tolerance_deg).writer(w)?;
    let n = nodes.len();
    let member_count = match kind {
        NodeKind::HexDual => nodes
            .iter()
            .flat_map(|x| x.members.iter())
            .max()
            .map_or(0, |&m| m as usize + 1),
        NodeKind::Vertex => n,
    };
    let ntypes = types.len();
    for (i, node) in nodes.iter().enumerate() {
        let member =
            |k: usize| IdFormat::new(kind.member_kind(), member_count).id(node.members[k] as usize);
        let members: Vec<String> = (0..node.members.len()).map(member).collect();
        let first = if node.members.is_empty() {
            String::new()
        } else {
            member(types.shift[i] % node.members.len())
        };
        t.row([
            IdFormat::new(kind.id_kind(), n).id(i),
            node.position.x.to_string(),
            node.position.y.to_string(),
            node.position.z.to_string(),
            node.axis.x.to_string(),
            node.axis.y.to_string(),
            node.axis.z.to_string(),
            members.join(";"),
            node.members.len().to_string(),
            IdFormat::new(IdKind::NodeType, ntypes).id(types.type_of[i] as usize),
            first,
            types.deviation_deg[i].to_string(),
        ])?;
    }
    t.finish()
}

/// Columns of a node catalogue for nodes of at most `max_valence` members.
fn catalogue_columns(kind: NodeKind, max_valence: usize) -> Vec<CsvColumn> {
    let mut cols = vec![
        c("type", "node type id, most frequent first"),
        c("count", "number of nodes of this type"),
        c("valence", "number of members"),
        c(
            "representative",
            format!("id of the {} whose geometry defines the type", kind.noun()),
        ),
        c(
            "max_deviation_deg",
            "largest angle difference of a node of the type to the representative (<= the tolerance)",
        ),
    ];
    for k in 1..=max_valence {
        cols.push(c(
            format!("inclination_{k}_deg"),
            format!("member {k}: angle between the member and the node axis (0 along the axis, 90 orthogonal to it); empty beyond the valence"),
        ));
    }
    for k in 1..=max_valence {
        cols.push(c(
            format!("angle_{k}_deg"),
            format!("angle around the axis from member {k} to the next member counter-clockwise (the last to member 1); empty beyond the valence"),
        ));
    }
    cols
}

/// The definition of `node_catalogue.csv` / `vertex_node_catalogue.csv`.
pub fn catalogue_table(kind: NodeKind, nodes: &[Node], types: &NodeTypes) -> CsvTable {
    let max_valence = nodes.iter().map(|n| n.members.len()).max().unwrap_or(0);
    let file = match kind {
        NodeKind::HexDual => "node_catalogue.csv",
        NodeKind::Vertex => "vertex_node_catalogue.csv",
    };
    CsvTable::new(
        file,
        format!(
            "cpmesh node catalogue: one row per type; {} types of {} {}s at tolerance {} deg",
            types.len(),
            nodes.len(),
            kind.noun(),
            types.tolerance_deg
        ),
    )
    .note(types_summary(types))
    .note(type_guarantee(&format!("{} deg", types.tolerance_deg)))
    .cols(catalogue_columns(kind, max_valence))
}

/// Write the node catalogue ([`catalogue_table`]): one row per type with the
/// representative's geometry, members numbered from 1 in the representative's
/// counter-clockwise order.
pub fn write_catalogue_csv(
    w: &mut dyn Write,
    nodes: &[Node],
    types: &NodeTypes,
    kind: NodeKind,
) -> io::Result<()> {
    let max_valence = nodes.iter().map(|n| n.members.len()).max().unwrap_or(0);
    let mut out = catalogue_table(kind, nodes, types).writer(w)?;
    let mut dev = vec![0.0f64; types.len()];
    for (i, &t) in types.type_of.iter().enumerate() {
        dev[t as usize] = dev[t as usize].max(types.deviation_deg[i]);
    }
    for (t, &r) in types.representatives.iter().enumerate() {
        let g = &nodes[r].geometry;
        let m = g.valence();
        let mut cells = vec![
            IdFormat::new(IdKind::NodeType, types.len()).id(t),
            types.counts[t].to_string(),
            m.to_string(),
            IdFormat::new(kind.id_kind(), nodes.len()).id(r),
            format!("{:e}", dev[t]),
        ];
        for list in [&g.inclinations_deg, &g.gaps_deg] {
            for k in 0..max_valence {
                cells.push(list.get(k).map_or_else(String::new, |x| x.to_string()));
            }
        }
        out.row(cells)?;
    }
    out.finish()
}

fn beam_columns(units: &str) -> Vec<CsvColumn> {
    let u = unit_suffix(units);
    let mut cols = vec![
        c(
            "id",
            "beam id, also the part id of its plate on the cut sheets and its group in hexdual.obj",
        ),
        c("node_a", "hex-dual node id at end a"),
        c("node_b", "hex-dual node id at end b"),
        c(
            format!("length{u}"),
            "distance between the two node points |c_b - c_a|",
        ),
        c(
            "end_cut_a_deg",
            "angle in the plate between the beam direction (into the beam) and the node axis at end a: acos(d.n_a); 90 = square cut, the mitre is 90 minus it",
        ),
        c("end_cut_b_deg", "the same at end b: acos(-d.n_b)"),
        c(
            "torsion_deg",
            "angle between the planes (d x n_a) and (d x n_b); 0 on a CP mesh",
        ),
        c(
            "edge",
            "index (0-based) of the interior mesh edge the beam crosses",
        ),
        c(
            "plate_nonplanarity",
            "distance between the plate's diagonals / its mean edge length",
        ),
        c("normal_x", "unit plate normal (d x n_a normalized) x"),
        c("normal_y", "unit plate normal y"),
        c("normal_z", "unit plate normal z"),
    ];
    for end in ["a", "b"] {
        for x in ["x", "y", "z"] {
            cols.push(c(
                format!("end_{end}_{x}{u}"),
                format!("end {end} of the beam centre line after the set-back (midpoint of the plate's end edge), {x}"),
            ));
        }
    }
    cols.push(c(
        format!("height{u}"),
        "plate height, measured along the node axes (the plate spans -height/2..+height/2 about the centre line)",
    ));
    cols.push(c(
        format!("thickness{u}"),
        "plate thickness (option `thickness`; empty when not given); the plate's mid-plane is the plane of its two node axes",
    ));
    cols
}

/// The definition of `beams.csv`.
pub fn beams_table(units: &str) -> CsvTable {
    CsvTable::new(
        "beams.csv",
        "cpmesh hex-dual beams: one row per beam (and its plate)",
    )
    .note(format!(
        "Lengths in {units}; d = c_b - c_a, n_a, n_b the node axes."
    ))
    .cols(beam_columns(units))
}

/// Write beams as CSV ([`beams_table`]).
pub fn write_beams_csv(w: &mut dyn Write, beams: &Beams, units: &str) -> io::Result<()> {
    let mut t = beams_table(units).writer(w)?;
    let nn = beams.nodes.len();
    let thickness = beams.thickness.map_or_else(String::new, |t| t.to_string());
    let bid = beams.beam_ids();
    let s = |x: f64| x.to_string();
    for b in &beams.beams {
        let [ea, eb] = b.ends;
        t.row([
            bid.id(b.id as usize),
            IdFormat::new(IdKind::Node, nn).id(b.nodes[0] as usize),
            IdFormat::new(IdKind::Node, nn).id(b.nodes[1] as usize),
            s(b.length),
            s(b.end_cut_deg[0]),
            s(b.end_cut_deg[1]),
            format!("{:e}", b.torsion_deg),
            b.edge.to_string(),
            format!("{:e}", b.plate_nonplanarity),
            s(b.normal.x),
            s(b.normal.y),
            s(b.normal.z),
            s(ea.x),
            s(ea.y),
            s(ea.z),
            s(eb.x),
            s(eb.y),
            s(eb.z),
            s(beams.height),
            thickness.clone(),
        ])?;
    }
    t.finish()
}

/// Write the plates as an OBJ model, one group per part id (`g B0001`), then the
/// node axes as line elements, one group per node id (`g N0001`): each axis from
/// c − h/2·n to c + h/2·n (h the plate height), the span of the plates' end edges.
pub fn write_obj(w: &mut dyn Write, beams: &Beams, units: &str) -> io::Result<()> {
    writeln!(w, "# cpmesh hex-dual beam plates; units: {units}")?;
    writeln!(
        w,
        "# one group per plate, named by its part id; then one group per node axis (a line), named by its node id"
    )?;
    let bid = beams.beam_ids();
    for (k, b) in beams.beams.iter().enumerate() {
        writeln!(w, "g {}", bid.id(b.id as usize))?;
        for p in &b.plate {
            writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
        }
        let base = 4 * k + 1;
        writeln!(w, "f {} {} {} {}", base, base + 1, base + 2, base + 3)?;
    }
    let base = 4 * beams.beams.len() + 1;
    let nn = beams.nodes.len();
    for (i, n) in beams.nodes.iter().enumerate() {
        let [p, q] = axis_segment(n, beams.height);
        writeln!(w, "g {}", IdFormat::new(IdKind::Node, nn).id(i))?;
        writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
        writeln!(w, "v {} {} {}", q.x, q.y, q.z)?;
        writeln!(w, "l {} {}", base + 2 * i, base + 2 * i + 1)?;
    }
    Ok(())
}

/// The drawn segment of a node axis: c ± h/2·n.
pub fn axis_segment(n: &Node, height: f64) -> [glam::DVec3; 2] {
    [
        n.position - 0.5 * height * n.axis,
        n.position + 0.5 * height * n.axis,
    ]
}

/// The 3D model as DXF: plates as 3DFACEs on layer PLATES, beam centre lines (after
/// set-back) on BEAMS, node axes (c ± h/2·n) on NODE_AXES and vertex node axes
/// (same length) on VERTEX_AXES; on layer ID every beam id (`B…`, as on its plate's
/// sheet label and in beams.csv) as a TEXT at the beam's mid-point in the plate's
/// plane, and every node and vertex node id (`N…`, `V…`) at the upper end of its axis.
pub fn dxf_3d(
    beams: &Beams,
    units: Units,
    export: Units,
) -> Result<Vec<u8>, cpmesh_export::ExportError> {
    let a = |p: glam::DVec3| [p.x, p.y, p.z];
    let mut d = Dxf3dWriter::converting(units, export);
    d.set_layer_colour("PLATES", 1);
    d.set_layer_colour("BEAMS", 3);
    d.set_layer_colour("NODE_AXES", 5);
    d.set_layer_colour("VERTEX_AXES", 6);
    d.set_layer_colour("ID", 3);
    // Ids a quarter of the plate height high: in the plate's plane at the beam's
    // mid-point along the beam; at the upper end of each node axis, across the axis.
    let text_height = 0.25 * beams.height;
    let bid = beams.beam_ids();
    for b in &beams.beams {
        d.face3d("PLATES", &b.plate.map(a));
        d.line3d("BEAMS", a(b.ends[0]), a(b.ends[1]));
        if text_height > 0.0 {
            d.text3d(
                "ID",
                a(0.5 * (b.ends[0] + b.ends[1])),
                a(b.normal),
                a(b.ends[1] - b.ends[0]),
                text_height,
                &bid.id(b.id as usize),
            );
        }
    }
    for (ids, nodes, layer) in [
        (beams.node_ids(), &beams.nodes, "NODE_AXES"),
        (beams.vertex_node_ids(), &beams.vertex_nodes, "VERTEX_AXES"),
    ] {
        for (i, n) in nodes.iter().enumerate() {
            let [p, q] = axis_segment(n, beams.height);
            d.line3d(layer, a(p), a(q));
            if text_height > 0.0 {
                // Across the axis, reading along a fixed direction perpendicular to it.
                let dir = n.axis.any_orthonormal_vector();
                d.text3d("ID", a(q), a(n.axis), a(dir), text_height, &ids.id(i));
            }
        }
    }
    d.to_bytes()
}

/// Node-type table for the report: every type, most frequent first (the PDF
/// continues it on as many pages as it needs).
fn type_table(title: &str, nodes: &[Node], types: &NodeTypes, kind: NodeKind) -> ReportTable {
    let fmt = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.2}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let rows: Vec<Vec<String>> = types
        .representatives
        .iter()
        .enumerate()
        .map(|(t, &r)| {
            let rep = &nodes[r];
            vec![
                IdFormat::new(IdKind::NodeType, types.len()).id(t),
                rep.members.len().to_string(),
                types.counts[t].to_string(),
                IdFormat::new(kind.id_kind(), nodes.len()).id(r),
                fmt(&rep.geometry.inclinations_deg),
                fmt(&rep.geometry.gaps_deg),
            ]
        })
        .collect();
    ReportTable {
        title: title.into(),
        header: [
            "type",
            "valence",
            "nodes",
            "representative",
            "inclinations to the axis (deg)",
            "angles to the next member (deg)",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    }
}

/// `beams.hexdual`: hex-dual beams with node axes from a CP mesh.
pub struct HexDualStage;

#[stage(
    name = "beams.hexdual",
    summary = "Torsion-free hex-dual beams: a node per face on its incircle axis, a planar plate per interior edge",
    options = HexDualOptions,
    input(mesh, CpMesh, "the CP mesh"),
    output(beams, Beams, "nodes, beams, vertex nodes (cpmesh_plugin_beams::Beams)"),
    output(plates, Parts, "flat beam plates (cpmesh_fab::PartSet)"),
    output(report, Tables, "summary and node-type tables (cpmesh_fab::Report)"),
    files = [
        "beams.csv",
        "hexdual.obj",
        "hexdual_3d.dxf",
        "node_catalogue.csv",
        "node_type_members.csv",
        "node_types.pdf",
        "node_types/",
        "nodes.csv",
        "vertex_node_catalogue.csv",
        "vertex_nodes.csv",
    ],
)]
impl Stage for HexDualStage {
    fn validate(&self, options: &cpmesh_pipeline::toml::Table) -> Vec<OptionIssue> {
        let mut issues = Vec::new();
        for name in ["height", "height_fraction", "thickness"] {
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
        cpmesh_cp::report_input_exactness(
            ctx,
            &mesh,
            "torsion-free nodes (the hex-dual beams meet on incircle axes)",
        );
        let beams = hex_dual(&mesh, &opts).map_err(StageError::other)?;
        let plates = flat_plates(&beams);
        let units = ctx.units().to_string();

        let (nt, vt) = (&beams.node_types, &beams.vertex_node_types);
        for (kind, nodes, types) in [
            (NodeKind::HexDual, &beams.nodes, nt),
            (NodeKind::Vertex, &beams.vertex_nodes, vt),
        ] {
            let table = nodes_table(kind, &units, types.tolerance_deg);
            ctx.write_documented(&table.file, table.markdown(), |w| {
                write_nodes_csv(w, nodes, types, kind, &units)
            })?;
        }
        for (kind, nodes, types) in [
            (NodeKind::HexDual, &beams.nodes, nt),
            (NodeKind::Vertex, &beams.vertex_nodes, vt),
        ] {
            let table = catalogue_table(kind, nodes, types);
            ctx.write_documented(&table.file, table.markdown(), |w| {
                write_catalogue_csv(w, nodes, types, kind)
            })?;
        }
        ctx.write_documented("beams.csv", beams_table(&units).markdown(), |w| {
            write_beams_csv(w, &beams, &units)
        })?;
        // Node type drawings: a table, a PDF page and a DXF per hex-dual node type.
        let drawings = node_type_drawings(&beams);
        let members = members_table();
        let rows = members_rows(&beams, &drawings);
        ctx.write_documented(&members.file, members.markdown(), |w| {
            let mut t = members.writer(w)?;
            for r in &rows {
                t.row(r)?;
            }
            t.finish()
        })?;
        if !drawings.is_empty() {
            let export = ctx.export_unit();
            let scale = ctx.unit().factor_to(export);
            let (pdf, dxfs) = node_type_files(&beams, &drawings, ctx.project_name(), scale, export)
                .map_err(StageError::other)?;
            ctx.write_bytes("node_types.pdf", &pdf)?;
            for (name, bytes) in dxfs {
                ctx.write_bytes(&format!("node_types/{name}.dxf"), &bytes)?;
            }
            ctx.deliver(Recipient::Engineer, "node_types.pdf");
            ctx.deliver(Recipient::Engineer, "node_types/");
        }
        for f in [
            "nodes.csv",
            "beams.csv",
            "node_catalogue.csv",
            "node_type_members.csv",
        ] {
            ctx.deliver(Recipient::Engineer, f);
        }
        ctx.write_file("hexdual.obj", |w| write_obj(w, &beams, &units))?;
        let dxf_units = Units::from_name(&units).unwrap_or(Units::Unitless);
        let dxf = dxf_3d(&beams, dxf_units, ctx.export_unit()).map_err(StageError::other)?;
        ctx.write_bytes("hexdual_3d.dxf", &dxf)?;
        ctx.deliver(Recipient::Architect, "hexdual_3d.dxf");

        let max_torsion = beams.max_torsion_deg();
        let max_np = beams.max_plate_nonplanarity();
        ctx.metric("max_torsion_angle_deg", max_torsion);
        ctx.metric("max_plate_nonplanarity", max_np);
        ctx.metric("beams", beams.beams.len());
        ctx.metric("nodes", beams.nodes.len());
        ctx.metric("vertex_nodes", beams.vertex_nodes.len());
        for (key, t) in [("node", nt), ("vertex_node", vt)] {
            ctx.metric(&format!("{key}_types"), t.len());
            ctx.metric(&format!("{key}_types_lower_bound"), t.lower_bound);
            ctx.metric(&format!("{key}_types_optimal"), t.optimal);
            ctx.metric(&format!("{key}_types_first_fit"), t.first_fit);
            ctx.metric(&format!("{key}_types_set_cover"), t.set_cover);
            // The defining property of a type: every node within the tolerance of its
            // representative; this is how well it holds.
            ctx.metric(
                &format!("{key}_type_max_deviation_deg"),
                t.max_deviation_deg,
            );
        }
        ctx.metric("node_type_tolerance_deg", beams.node_type_tolerance_deg);
        ctx.metric("plate_height", beams.height);
        ctx.metric("plate_thickness", beams.thickness);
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
                    &format!("plate thickness ({units})"),
                    beams
                        .thickness
                        .map_or_else(|| "not given".into(), |t| format!("{t:.4}")),
                ),
                (
                    &format!("set-back ({units})"),
                    format!("{:.4}", beams.setback),
                ),
                ("max torsion angle (deg)", format!("{max_torsion:.3e}")),
                ("max plate non-planarity", format!("{max_np:.3e}")),
                (
                    &format!("node types at {tol} deg (lower bound)"),
                    format!("{} ({})", nt.len(), nt.lower_bound),
                ),
                (
                    &format!("vertex node types at {tol} deg (lower bound)"),
                    format!("{} ({})", vt.len(), vt.lower_bound),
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
                    &format!(
                        "Hex-dual node types (tolerance {tol} deg): {}",
                        types_line(nt)
                    ),
                    &beams.nodes,
                    nt,
                    NodeKind::HexDual,
                ),
                type_table(
                    &format!(
                        "Vertex node types (tolerance {tol} deg): {}",
                        types_line(vt)
                    ),
                    &beams.vertex_nodes,
                    vt,
                    NodeKind::Vertex,
                ),
            ],
            figures: Vec::new(),
            lines: vec![
                format!("max beam torsion angle: {max_torsion:.3e} deg"),
                format!("max beam plate non-planarity: {max_np:.3e} (relative to plate size)"),
                format!(
                    "hex-dual nodes at tolerance {tol} deg: {}",
                    types_summary(nt)
                ),
                format!("vertex nodes at tolerance {tol} deg: {}", types_summary(vt)),
                type_guarantee(&format!("{tol} deg")),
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
    use cpmesh_pipeline::{OptionSpec, StageOptions};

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
            "thickness",
            "Plate thickness in model units, reported in beams.csv (default: not given)",
        )
        .optional()
        .min(0.0),
        OptionSpec::float(
            "node_type_tolerance_deg",
            "Node standardization tolerance on member angles and inclinations, degrees",
        )
        .default("0.5")
        .min(0.0),
    ];

    /// The derive reproduces the hand-written option lists exactly (names, types,
    /// defaults, bounds, input files; docs may have changed since), so configs are unchanged;
    /// the defaults and every enum value deserialize into the options struct.
    #[test]
    fn derived_options_equal_the_hand_written_ones() {
        assert_eq!(
            cpmesh_pipeline::without_docs(HexDualOptions::SPECS),
            cpmesh_pipeline::without_docs(HAND_WRITTEN)
        );
        cpmesh_pipeline::check_stage_options::<HexDualOptions>().unwrap();
        assert_eq!(
            HexDualOptions::from_defaults().unwrap(),
            HexDualOptions::default()
        );
    }
}
