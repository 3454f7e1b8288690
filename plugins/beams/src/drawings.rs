//! Node type drawings: for every hex-dual node type of the catalogue, what a
//! workshop needs to build the node — its members' directions about the node axis
//! (inclination and azimuth, each with its tolerance), the plates' end cuts, and
//! which nodes are of the type.
//!
//! Directions are given in the node's own frame: the axis `n` points away from the
//! mesh's back side (the incircle axis, as in nodes.csv); the *inclination* of a
//! member is its angle to the axis (90 = in the plane orthogonal to it); its
//! *azimuth* is the angle around the axis, counter-clockwise seen from the tip of
//! `n`, from member 1 (azimuth 0), members numbered in that order as in
//! node_catalogue.csv.
//!
//! Tolerances: a node is of a type when, under some cyclic shift of its members,
//! every inclination and every angle to the next member is within the type
//! tolerance `t` of the representative's (see [`crate::type_guarantee`]). So the
//! inclination tolerance is `t`; the azimuth of member k is a sum of k − 1 of
//! those angles (or, going the other way round, of m − k + 1), so its tolerance is
//! `min(k − 1, m − k + 1) · t` (0 for member 1, the reference). The measured largest
//! deviations over the nodes of the type are given beside them.

use std::collections::HashMap;

use cpmesh_export::{
    DrawingSink, DxfSheetWriter, Layer, PdfOptions, PdfWriter, Point2, RecordingSink, TextAnchor,
    format_number,
};
use cpmesh_fab::CsvTable;

use crate::structure::{Beams, Node};

/// One member of a node type, at its place in the representative's order.
#[derive(Debug, Clone, PartialEq)]
pub struct TypeMember {
    pub inclination_deg: f64,
    pub azimuth_deg: f64,
    pub inclination_tolerance_deg: f64,
    pub azimuth_tolerance_deg: f64,
    /// Largest |inclination − the representative's| over the nodes of the type.
    pub inclination_max_deviation_deg: f64,
    /// Largest azimuth difference (wrapped to ±180) over the nodes of the type.
    pub azimuth_max_deviation_deg: f64,
    /// The plate's end cut at the node on the representative (as in beams.csv):
    /// the angle in the plate between the beam direction and the node axis.
    pub end_cut_deg: f64,
    /// The range of that end cut over the nodes of the type.
    pub end_cut_min_deg: f64,
    pub end_cut_max_deg: f64,
    /// The representative's beam at this place (index into `Beams::beams`).
    pub representative_beam: usize,
}

/// A node type with its members and its nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeTypeDrawing {
    /// 0-based type index.
    pub index: usize,
    pub representative: usize,
    /// The nodes of the type (indices into `Beams::nodes`), in node order.
    pub nodes: Vec<usize>,
    pub members: Vec<TypeMember>,
}

fn wrap_deg(a: f64) -> f64 {
    (a + 180.0).rem_euclid(360.0) - 180.0
}

/// Azimuths of a node's members from its member `shift`, in its ccw order.
fn azimuths(node: &Node, shift: usize) -> Vec<f64> {
    let m = node.members.len();
    let mut acc = 0.0;
    (0..m)
        .map(|k| {
            let a = acc;
            acc += node.geometry.gaps_deg[(shift + k) % m];
            a
        })
        .collect()
}

/// Every hex-dual node type of `beams` with its members, tolerances and nodes.
pub fn node_type_drawings(beams: &Beams) -> Vec<NodeTypeDrawing> {
    let types = &beams.node_types;
    let tol = types.tolerance_deg;
    let beam_at: HashMap<u32, usize> = beams
        .beams
        .iter()
        .enumerate()
        .map(|(i, b)| (b.id, i))
        .collect();
    // The end cut of member `k` (in the node's own order) at node `i`.
    let end_cut = |i: usize, member: u32| -> (usize, f64) {
        let b = beam_at[&member];
        let beam = &beams.beams[b];
        let end = usize::from(beam.nodes[0] as usize != i);
        (b, beam.end_cut_deg[end])
    };
    let mut members_of: Vec<Vec<usize>> = vec![Vec::new(); types.len()];
    for (i, &t) in types.type_of.iter().enumerate() {
        members_of[t as usize].push(i);
    }
    types
        .representatives
        .iter()
        .enumerate()
        .map(|(t, &r)| {
            let rep = &beams.nodes[r];
            let m = rep.members.len();
            let rep_az = azimuths(rep, 0);
            let members = (0..m)
                .map(|k| {
                    let (b, cut) = end_cut(r, rep.members[k]);
                    let mut dev_i: f64 = 0.0;
                    let mut dev_a: f64 = 0.0;
                    let (mut lo, mut hi) = (cut, cut);
                    for &i in &members_of[t] {
                        let node = &beams.nodes[i];
                        let sh = types.shift[i] % m;
                        let pos = (sh + k) % m;
                        dev_i = dev_i.max(
                            (node.geometry.inclinations_deg[pos]
                                - rep.geometry.inclinations_deg[k])
                                .abs(),
                        );
                        dev_a = dev_a.max(wrap_deg(azimuths(node, sh)[k] - rep_az[k]).abs());
                        let (_, c) = end_cut(i, node.members[pos]);
                        lo = lo.min(c);
                        hi = hi.max(c);
                    }
                    TypeMember {
                        inclination_deg: rep.geometry.inclinations_deg[k],
                        azimuth_deg: rep_az[k],
                        inclination_tolerance_deg: tol,
                        azimuth_tolerance_deg: k.min(m - k) as f64 * tol,
                        inclination_max_deviation_deg: dev_i,
                        azimuth_max_deviation_deg: dev_a,
                        end_cut_deg: cut,
                        end_cut_min_deg: lo,
                        end_cut_max_deg: hi,
                        representative_beam: b,
                    }
                })
                .collect();
            NodeTypeDrawing {
                index: t,
                representative: r,
                nodes: members_of[t].clone(),
                members,
            }
        })
        .collect()
}

/// The definition of `node_type_members.csv`.
pub fn members_table() -> CsvTable {
    CsvTable::new(
        "node_type_members.csv",
        "node type drawings as a table: one row per member of every hex-dual node type",
    )
    .note("Inclination: the member's angle to the node axis (90 = orthogonal to it). Azimuth: the angle around the axis, counter-clockwise seen from the tip of the axis, from member 1. Members are numbered as in node_catalogue.csv (the representative's counter-clockwise order).")
    .note("Tolerances follow from the type definition (every inclination and every angle to the next member within the type tolerance t): inclination t; azimuth of member k min(k - 1, m - k + 1) t for a node of m members. The measured largest deviations over the nodes of the type are never above them.")
    .col("type", "node type id (node_catalogue.csv)")
    .col("member", "member number (1-based)")
    .col("valence", "number of members of the type")
    .col("nodes", "number of nodes of the type; their ids are the rows of nodes.csv with this type")
    .col("representative", "node id whose geometry defines the type")
    .col("representative_beam", "the representative's beam at this member (beams.csv)")
    .col("inclination_deg", "angle between the member and the node axis")
    .col("inclination_tolerance_deg", "+/- allowed by the type")
    .col("inclination_max_deviation_deg", "largest deviation over the nodes of the type")
    .col("azimuth_deg", "angle around the axis from member 1, counter-clockwise")
    .col("azimuth_tolerance_deg", "+/- allowed by the type")
    .col("azimuth_max_deviation_deg", "largest deviation over the nodes of the type")
    .col("end_cut_deg", "the plate's end cut at the node on the representative: angle in the plate between the beam and the node axis (90 = square), as end_cut_a/b_deg of beams.csv")
    .col("end_cut_min_deg", "smallest end cut at this member over the nodes of the type")
    .col("end_cut_max_deg", "largest end cut at this member over the nodes of the type")
}

/// The rows of `node_type_members.csv`.
pub fn members_rows(beams: &Beams, drawings: &[NodeTypeDrawing]) -> Vec<Vec<String>> {
    let (tid, nid, bid) = (beams.node_type_ids(), beams.node_ids(), beams.beam_ids());
    let mut rows = Vec::new();
    for d in drawings {
        for (k, m) in d.members.iter().enumerate() {
            rows.push(vec![
                tid.id(d.index),
                (k + 1).to_string(),
                d.members.len().to_string(),
                d.nodes.len().to_string(),
                nid.id(d.representative),
                bid.id(beams.beams[m.representative_beam].id as usize),
                m.inclination_deg.to_string(),
                m.inclination_tolerance_deg.to_string(),
                format!("{:e}", m.inclination_max_deviation_deg),
                m.azimuth_deg.to_string(),
                m.azimuth_tolerance_deg.to_string(),
                format!("{:e}", m.azimuth_max_deviation_deg),
                m.end_cut_deg.to_string(),
                m.end_cut_min_deg.to_string(),
                m.end_cut_max_deg.to_string(),
            ]);
        }
    }
    rows
}

/// Draws one node type into `sink` as a sheet named by its type id, in drawing
/// units (`scale` per model unit): on the left the plan view down the axis, true
/// size (each member drawn over a plate height's length, projected), on the right
/// the member table and the node ids.
pub fn draw_node_type(
    sink: &mut dyn DrawingSink,
    beams: &Beams,
    d: &NodeTypeDrawing,
    scale: f64,
    unit: &str,
) {
    let tid = beams.node_type_ids().id(d.index);
    let nid = beams.node_ids();
    // The plan view is a square of side 2 R, R = 1.3 plate heights.
    let h = beams.height * scale;
    let r = (1.3 * h).max(1e-9);
    let text = 0.04 * r;
    let (w, ht) = (6.2 * r, 2.6 * r);
    sink.begin_sheet(&tid, w, ht);
    sink.sheet_note("nodes", &d.nodes.len().to_string());
    let c = Point2::new(1.3 * r, 1.3 * r);
    let p = |x: f64, y: f64| Point2::new(c.x + x, c.y + y);
    // The axis: a circle and a cross; the reference direction of azimuth 0.
    sink.circle(Layer::Drill, c, 0.04 * r);
    sink.line(Layer::Reference, p(-0.08 * r, 0.0), p(0.08 * r, 0.0));
    sink.line(Layer::Reference, p(0.0, -0.08 * r), p(0.0, 0.08 * r));
    sink.circle(Layer::Reference, c, h);
    for (k, m) in d.members.iter().enumerate() {
        let (s, co) = m.azimuth_deg.to_radians().sin_cos();
        let l = h * m.inclination_deg.to_radians().sin();
        sink.line(Layer::Cut, c, p(l * co, l * s));
        // Plate end at the node: a short tick across the member.
        let (nx, ny) = (-s, co);
        let q = 0.15 * h;
        sink.line(
            Layer::Cut,
            p(0.1 * l * co - q * nx, 0.1 * l * s - q * ny),
            p(0.1 * l * co + q * nx, 0.1 * l * s + q * ny),
        );
        sink.text(
            Layer::Label,
            p((h + 2.0 * text) * co, (h + 2.0 * text) * s),
            2.0 * text,
            0.0,
            TextAnchor::MiddleCentre,
            &(k + 1).to_string(),
        );
    }
    sink.text(
        Layer::Label,
        Point2::new(0.1 * r, 0.1 * r),
        text,
        0.0,
        TextAnchor::BaselineLeft,
        &format!(
            "plan view down the axis (seen from its tip); circle: plate height {} {unit}",
            format_number(h, 3)
        ),
    );
    // The table: (text, large) lines from the top right down.
    let x0 = 2.8 * r;
    let tol = beams.node_types.tolerance_deg;
    let mut lines: Vec<(String, bool)> = vec![
        (
            format!(
                "Node type {tid}: {} nodes, {} members, representative {}",
                d.nodes.len(),
                d.members.len(),
                nid.id(d.representative)
            ),
            true,
        ),
        (
            format!(
                "type tolerance {tol} deg; axis = incircle axis (nodes.csv axis_x, axis_y, axis_z)"
            ),
            false,
        ),
        (
            "member: inclination to the axis | azimuth from member 1 (ccw) | plate end cut (range over the type)".into(),
            false,
        ),
    ];
    for (k, m) in d.members.iter().enumerate() {
        lines.push((
            format!(
                "{}: {:.3} +/- {} deg | {:.3} +/- {} deg | {:.3} deg ({:.3} .. {:.3})",
                k + 1,
                m.inclination_deg,
                format_number(m.inclination_tolerance_deg, 4),
                m.azimuth_deg,
                format_number(m.azimuth_tolerance_deg, 4),
                m.end_cut_deg,
                m.end_cut_min_deg,
                m.end_cut_max_deg
            ),
            false,
        ));
    }
    lines.push((
        format!(
            "plates: {} {unit} high{}",
            format_number(h, 3),
            beams.thickness.map_or_else(String::new, |t| format!(
                ", {} {unit} thick",
                format_number(t * scale, 3)
            ))
        ),
        false,
    ));
    lines.push(("nodes of this type:".into(), false));
    let step = |big: bool| 1.8 * if big { 1.6 * text } else { text };
    let used: f64 = lines.iter().map(|(_, big)| step(*big)).sum();
    // Ids, 10 a line, as many lines as fit above the bottom margin.
    let ids: Vec<String> = d.nodes.iter().map(|&i| nid.id(i)).collect();
    let per_line = 10;
    let room = ((ht - 4.0 * text - used) / step(false)).floor().max(0.0) as usize;
    let chunks: Vec<&[String]> = ids.chunks(per_line).collect();
    let shown = if chunks.len() > room {
        room.saturating_sub(1)
    } else {
        chunks.len()
    };
    for ch in &chunks[..shown] {
        lines.push((ch.join(" "), false));
    }
    if shown < chunks.len() {
        lines.push((
            format!(
                "... and {} more (nodes.csv, rows of type {tid})",
                ids.len() - shown * per_line
            ),
            false,
        ));
    }
    let mut y = ht - 2.0 * text;
    for (s, big) in &lines {
        let th = if *big { 1.6 * text } else { text };
        sink.text(
            Layer::Label,
            Point2::new(x0, y),
            th,
            0.0,
            TextAnchor::BaselineLeft,
            s,
        );
        y -= step(*big);
    }
    sink.end_sheet();
}

/// The PDF (one page per type, after a title page) and one DXF per type:
/// (`node_types.pdf` bytes, [(type id, DXF bytes)]).
pub fn node_type_files(
    beams: &Beams,
    drawings: &[NodeTypeDrawing],
    project: &str,
    scale: f64,
    export: cpmesh_export::Units,
) -> Result<(Vec<u8>, Vec<(String, Vec<u8>)>), cpmesh_export::ExportError> {
    let mut rec = RecordingSink::new();
    let mut dxf = DxfSheetWriter::new(export);
    for d in drawings {
        draw_node_type(&mut rec, beams, d, scale, export.abbrev());
        draw_node_type(&mut dxf, beams, d, scale, export.abbrev());
    }
    let mut pdf = PdfWriter::new(PdfOptions {
        project: project.to_owned(),
        units: export,
        ..PdfOptions::default()
    });
    pdf.add_front_text_page(
        "Node types",
        &[
            format!(
                "{} hex-dual node types of {} nodes at tolerance {} deg, one page each.",
                drawings.len(),
                beams.nodes.len(),
                beams.node_types.tolerance_deg
            ),
            "Inclination: a member's angle to the node axis; azimuth: around the axis, counter-clockwise seen from its tip, from member 1.".into(),
            "Tolerances: inclination t; azimuth of member k min(k - 1, m - k + 1) t (t the type tolerance, m the members).".into(),
            "The same data, one row per member: node_type_members.csv; one DXF per type in node_types/.".into(),
        ],
    );
    for s in rec.checked_sheets()? {
        pdf.add_figure_page(&format!("Node type {}", s.name), s);
    }
    let files = dxf.sheet_files()?;
    Ok((pdf.to_bytes()?, files))
}
