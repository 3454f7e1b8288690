//! The `ornaments.arcs` stage: arc-spline ornaments of a CP mesh (paper Fig. 13c, 14),
//! built by [`cpmesh_circles::arcs`] (its doc has the construction: per interior vertex
//! a closed G1 curve of circular arcs, the images under inversion in the vertex sphere
//! of the corner arcs at its neighbours, touching every incircle around the gap).
//!
//! Files:
//!
//! * `ornaments_3d.dxf`: every spline arc as a true 3D ARC in its own plane (extrusion
//!   = the arc's normal, centre and angles in its object coordinate system) on layer
//!   ORNAMENT_ARCS, the incircles as CIRCLEs on INCIRCLES, each spline's id (`S…`, as
//!   its OBJ group) as a TEXT on layer ID at its vertex;
//! * `ornaments.obj`: each arc as a polyline (`l`) of `obj_segments` segments, one
//!   group per spline named by the sphere id (`S…`, `cpmesh_fab::id`) of its vertex;
//! * `ornament_panels.dxf`: every triangle panel flattened (the frame of `fab.panels`,
//!   same ids `P…`), laid out in a grid: outline on CUT, label on LABEL, and the
//!   ornament (incircle and the spline pieces on the panel, true ARCs) on ENGRAVE or,
//!   with `panel_layer = "cut"`, on CUT.
//!
//! Output `panels` (Parts, [`cpmesh_fab::PartSet`]): the panels of `fab.panels`
//! (same flat frame, ids, drill marks), each with its ornament as true arcs
//! ([`cpmesh_fab::PartArc`]: the incircle as a whole circle and every spline piece on
//! the panel) on ENGRAVE or, with `panel_layer = "cut"`, on CUT, so `fab.sheets`
//! nests the panels with their ornaments (arcs turn with their part).
//!
//! Output `report` (Tables, [`cpmesh_fab::Report`]): the exactness numbers for a PDF
//! page of `fab.sheets`.
//!
//! Metrics: `splines`, `arcs`, `junction_angle_max_deg` (tangent angle at a junction,
//! ≤ 1e-9° on an exact CP mesh), `junction_gap_max_rel` (end-point gap / mean edge
//! length, ≤ 1e-12), `incircle_tangent_angle_max_deg` and `incircle_distance_max_rel`
//! (each arc's end lies on, and is tangent to, the incircle it meets), `panel_pieces`, `panel_arcs` (arcs on the `panels` parts: the pieces plus one incircle per panel),
//! `panel_seam_gap_max_rel` (the pieces of one arc on two panels meet on the shared
//! edge: largest 3D distance / mean edge length).
//!
//! Input: an exact CP mesh (refused otherwise unless `allow_inexact = true`).
//!
//! ```
//! use cpmesh_pipeline::Registry;
//! let mut r = Registry::new();
//! cpmesh_plugin_ornaments::register(&mut r);
//! assert!(r.get("ornaments.arcs").is_some());
//! ```

use std::io::{self, Write};

use cpmesh_circles::arcs::{
    GapSpline, PanelFrame, PanelOrnament, gap_splines, mean_edge_length, panel_pieces,
    panel_seam_gap, spline_quality,
};
use cpmesh_circles::gate::check_exact;
use cpmesh_cp::CpMesh;
use cpmesh_export::{
    DrawingSink, Dxf3dWriter, DxfSheetWriter, Layer, Point2, TextAnchor, Units, format_number,
};
use cpmesh_fab::id::{IdFormat, IdKind};
use cpmesh_fab::{
    ArcOperation, PanelOptions, PartArc, PartSet, Report, ReportTable, panel_id, panels_from_cp,
};
use cpmesh_mesh::Topology;
use cpmesh_pipeline::{Metrics, Registry, Stage, StageContext, StageError, StageOptions, stage};
use glam::DVec3;
use rayon::prelude::*;
use serde::Deserialize;

/// Registers `ornaments.arcs`.
pub fn register(r: &mut Registry) {
    r.add(Box::new(OrnamentsArcs));
}

/// `ornaments.arcs`.
#[derive(Debug)]
pub struct OrnamentsArcs;

#[derive(Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
struct Options {
    /// Layer of the incircle and ornament arcs on each panel: in ornament_panels.dxf and on the `panels` parts nested by fab.sheets
    #[option(values = ["engrave", "cut"], default = "engrave")]
    panel_layer: String,
    /// Polyline segments per arc in ornaments.obj
    #[option(default = 16, min = 1, max = 1024)]
    obj_segments: u32,
    /// Build from a CP mesh with δ_bp > 1e-12 instead of refusing it (the splines then do not close exactly)
    #[option(default = false)]
    allow_inexact: bool,
}

/// The `ornaments` artifact: one closed spline per interior vertex.
#[derive(Debug, Clone, PartialEq)]
pub struct Ornaments {
    pub splines: Vec<GapSpline>,
}

fn a3(p: DVec3) -> [f64; 3] {
    [p.x, p.y, p.z]
}

fn dxf3d(
    cp: &CpMesh,
    splines: &[GapSpline],
    units: Units,
    export: Units,
) -> Result<Vec<u8>, cpmesh_export::ExportError> {
    let mut d = Dxf3dWriter::converting(units, export);
    d.set_layer_colour("INCIRCLES", 1);
    d.set_layer_colour("ORNAMENT_ARCS", 5);
    for c in &cp.geometry.incircles {
        d.circle3d("INCIRCLES", a3(c.centre), a3(c.axis), c.radius);
    }
    // Area-weighted vertex normals: the plane of each spline's id.
    let mut normals = vec![DVec3::ZERO; cp.positions.len()];
    for t in &cp.triangles {
        let c = t.map(|i| cp.positions[i as usize]);
        let n = (c[1] - c[0]).cross(c[2] - c[0]);
        for &i in t {
            normals[i as usize] += n;
        }
    }
    d.set_layer_colour("ID", 3);
    let ids = IdFormat::new(IdKind::Sphere, cp.positions.len());
    for s in splines {
        let v = s.vertex as usize;
        // The spline's id (its vertex sphere's, as the OBJ group) at the vertex, in its
        // tangent plane, a quarter of the sphere radius high.
        d.text3d(
            "ID",
            a3(cp.positions[v]),
            a3(normals[v]),
            a3(normals[v].any_orthonormal_vector()),
            0.25 * cp.radii[v],
            &ids.id(v),
        );
        for arc in &s.arcs {
            // DXF arcs run counter-clockwise about their extrusion: flip the normal of
            // a clockwise arc.
            let n = if arc.sweep >= 0.0 {
                arc.normal
            } else {
                -arc.normal
            };
            d.arc3d(
                "ORNAMENT_ARCS",
                a3(arc.centre),
                a3(n),
                arc.radius,
                a3(arc.at(0.0)),
                a3(arc.at(1.0)),
            );
        }
    }
    d.to_bytes()
}

fn num(x: f64) -> String {
    format_number(x, 6)
}

fn write_obj(
    w: &mut dyn Write,
    splines: &[GapSpline],
    vertices: usize,
    segments: usize,
) -> io::Result<()> {
    writeln!(
        w,
        "# cpmesh ornaments.arcs: one group per arc spline, named by the sphere (vertex) whose gap it fills; each arc a polyline"
    )?;
    let ids = IdFormat::new(IdKind::Sphere, vertices);
    let mut base = 1usize;
    for s in splines {
        writeln!(w, "g {}", ids.id(s.vertex as usize))?;
        for arc in &s.arcs {
            for i in 0..=segments {
                let p = arc.at(i as f64 / segments as f64);
                writeln!(w, "v {} {} {}", num(p.x), num(p.y), num(p.z))?;
            }
            write!(w, "l")?;
            for i in 0..=segments {
                write!(w, " {}", base + i)?;
            }
            writeln!(w)?;
            base += segments + 1;
        }
    }
    Ok(())
}

/// The flat panels in a grid, each with outline, label, incircle and ornament pieces.
fn panel_sheet(
    cp: &CpMesh,
    pieces: &[PanelOrnament],
    ornament: Layer,
    units: Units,
) -> Result<Vec<u8>, cpmesh_export::ExportError> {
    let n = cp.triangles.len();
    let flat: Vec<[DVec3; 3]> = cp
        .triangles
        .iter()
        .map(|t| {
            let c = t.map(|i| cp.positions[i as usize]);
            let fr = PanelFrame::new(c);
            c.map(|p| fr.flat(p))
        })
        .collect();
    let cell = flat
        .iter()
        .map(|q| {
            let (w, h) = (
                q.iter().map(|p| p.x).fold(f64::MIN, f64::max)
                    - q.iter().map(|p| p.x).fold(f64::MAX, f64::min),
                q.iter().map(|p| p.y).fold(f64::MIN, f64::max),
            );
            w.max(h)
        })
        .fold(0.0, f64::max)
        * 1.15;
    let cols = (n as f64).sqrt().ceil().max(1.0) as usize;
    let rows = n.div_ceil(cols);
    let mut d = DxfSheetWriter::new(units);
    d.begin_sheet("ornament_panels", cols as f64 * cell, rows as f64 * cell);
    for (f, q) in flat.iter().enumerate() {
        let xmin = q.iter().map(|p| p.x).fold(f64::MAX, f64::min);
        let off = DVec3::new(
            (f % cols) as f64 * cell - xmin + 0.075 * cell,
            (f / cols) as f64 * cell + 0.075 * cell,
            0.0,
        );
        let p2 = |p: DVec3| Point2::new(p.x + off.x, p.y + off.y);
        d.polyline(Layer::Cut, &q.map(p2), true);
        let fr = PanelFrame::new(cp.triangles[f].map(|i| cp.positions[i as usize]));
        let inc = cp.geometry.incircles[f];
        let c = fr.flat(inc.centre);
        d.circle(ornament, p2(c), inc.radius);
        for a in pieces[f].arcs() {
            d.arc(
                ornament,
                Point2::new(a.centre[0] + off.x, a.centre[1] + off.y),
                a.radius,
                a.start,
                a.end,
            );
        }
        d.text(
            Layer::Label,
            p2(c),
            0.25 * inc.radius,
            0.0,
            TextAnchor::MiddleCentre,
            &panel_id("P", f, n),
        );
    }
    d.end_sheet();
    d.combined_bytes(0.0)
}

/// The panels of `fab.panels` with the ornament (incircle and spline pieces) as arcs
/// on `op`'s layer instead of the engraved incircle.
fn ornament_panels(
    cp: &CpMesh,
    pieces: &[PanelOrnament],
    op: ArcOperation,
) -> Result<PartSet, cpmesh_fab::FabError> {
    let mut set = panels_from_cp(cp, &PanelOptions::default())?;
    for (part, piece) in set.parts.iter_mut().zip(pieces) {
        let circles = std::mem::take(&mut part.engrave_circles);
        part.arcs
            .extend(circles.into_iter().map(|(c, r)| PartArc::circle(c, r, op)));
        part.arcs.extend(piece.arcs().map(|a| PartArc {
            centre: a.centre,
            radius: a.radius,
            start: a.start,
            end: a.end,
            operation: op,
        }));
    }
    Ok(set)
}

/// The stage's manifest metrics; the labelled ones are the rows of its summary table.
#[derive(Metrics)]
struct OrnamentMetrics {
    #[metric(label = "splines (interior vertices)")]
    splines: usize,
    arcs: usize,
    #[metric(label = "tangent angle at junctions, max (deg)", fmt = "{:.2e}")]
    junction_angle_max_deg: f64,
    #[metric(label = "junction end-point gap / mean edge, max", fmt = "{:.2e}")]
    junction_gap_max_rel: f64,
    #[metric(label = "arc vs incircle tangent angle, max (deg)", fmt = "{:.2e}")]
    incircle_tangent_angle_max_deg: f64,
    #[metric(
        label = "junction distance from incircle / radius, max",
        fmt = "{:.2e}"
    )]
    incircle_distance_max_rel: f64,
    panel_pieces: usize,
    #[metric(label = "panel seam gap / mean edge, max", fmt = "{:.2e}")]
    panel_seam_gap_max_rel: f64,
    notes: Vec<String>,
    panel_arcs: usize,
}

#[stage(
    name = "ornaments.arcs",
    summary = "Arc-spline ornaments in the vertex gaps (Fig. 13c, 14): 3D DXF with true ARCs, OBJ, flat panels with the ornament as arcs",
    options = Options,
    input(cp, CpMesh, "the CP mesh (exact)"),
    output(ornaments, Curves, "one closed arc spline per interior vertex (cpmesh_plugin_ornaments::Ornaments)"),
    output(panels, Parts, "the flat panels with their ornaments as arcs, for fab.sheets (cpmesh_fab::PartSet)"),
    output(report, Tables, "exactness numbers for a PDF page (cpmesh_fab::Report)"),
    files = ["ornament_panels.dxf", "ornaments.obj", "ornaments_3d.dxf"],
)]
impl Stage for OrnamentsArcs {
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: Options = ctx.options()?;
        let layer = if o.panel_layer == "cut" {
            Layer::Cut
        } else {
            Layer::Engrave
        };
        let cp = ctx.input::<CpMesh>("cp")?;
        cpmesh_cp::report_input_exactness(ctx, &cp, "the ornaments' tangency to the incircles");
        let note = check_exact(&cp, o.allow_inexact).map_err(StageError::other)?;
        let topo = Topology::new(cp.positions.len(), &cp.triangles).map_err(StageError::other)?;
        let splines = gap_splines(&cp, &topo);
        let h = mean_edge_length(&cp, &topo);
        let q = spline_quality(&cp, &splines, h);
        let pieces: Vec<PanelOrnament> = (0..cp.triangles.len())
            .into_par_iter()
            .map(|f| panel_pieces(&cp, &topo, f))
            .collect();
        let seam = panel_seam_gap(&cp, &topo, &pieces, h);
        let units = Units::from_name(ctx.units()).unwrap_or(Units::Millimetres);
        let d3 = dxf3d(&cp, &splines, units, ctx.export_unit()).map_err(StageError::other)?;
        let d2 = panel_sheet(&cp, &pieces, layer, units).map_err(StageError::other)?;
        let op = if layer == Layer::Cut {
            ArcOperation::Cut
        } else {
            ArcOperation::Engrave
        };
        let panels = ornament_panels(&cp, &pieces, op).map_err(StageError::other)?;
        // Everything is computed before the first file is written.
        ctx.write_bytes("ornaments_3d.dxf", &d3)?;
        ctx.write_file("ornaments.obj", |w| {
            write_obj(w, &splines, cp.positions.len(), o.obj_segments as usize)
        })?;
        ctx.write_bytes("ornament_panels.dxf", &d2)?;
        let m = OrnamentMetrics {
            splines: splines.len(),
            arcs: splines.iter().map(|s| s.arcs.len()).sum(),
            junction_angle_max_deg: q.junction_angle_deg,
            junction_gap_max_rel: q.junction_gap_rel,
            incircle_tangent_angle_max_deg: q.incircle_tangent_angle_deg,
            incircle_distance_max_rel: q.incircle_distance_rel,
            panel_pieces: pieces.iter().map(PanelOrnament::len).sum(),
            panel_seam_gap_max_rel: seam,
            notes: note.into_iter().collect(),
            panel_arcs: panels.parts.iter().map(|p| p.arcs.len()).sum(),
        };
        m.record(ctx);
        let report = Report {
            tables: vec![ReportTable::quantities("Arc-spline ornaments", &m)],
            figures: Vec::new(),
            lines: vec![format!(
                "arc splines: G1 to {:.1e}°",
                m.junction_angle_max_deg
            )],
        };
        ctx.output("panels", panels)?;
        ctx.output("report", report)?;
        ctx.output("ornaments", Ornaments { splines })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_defaults_and_values_deserialize() {
        cpmesh_pipeline::check_stage_options::<Options>().unwrap();
    }
}
