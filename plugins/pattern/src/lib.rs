//! The `pattern.contacts` stage: the Fig. 5 pattern of a CP mesh, built by
//! [`cpmesh_circles::pattern`] (read its doc for the construction and why the quads are
//! circular).
//!
//! Files (in the stage's folder):
//!
//! * `pattern.obj`: the pattern as a polygon mesh, groups `hub` (hexagons at valence
//!   6), `vertex` (triangles) and `edge_quad` (circular quads);
//! * `pattern_3d.dxf`: every face as a closed 3D POLYLINE on layer PATTERN_HUB,
//!   PATTERN_VERTEX or PATTERN_QUAD, each quad's circle as a true CIRCLE on layer
//!   PATTERN_CIRCLES, and each flat part's id (as on its cut sheet) as TEXT on layer ID;
//! * `pattern_faces.csv`: `id, kind, around, corners, nonplanarity_rel,
//!   concyclicity_rel, part_id`.
//!
//! Output `parts` (Parts, [`cpmesh_fab::PartSet`]): the faces that are planar by
//! construction (the circular quads, ids `Q…`, and the triangles, ids `D…`; 1-based, padded as `cpmesh_fab::id` says),
//! flattened isometrically, for `fab.sheets`. The hexagons are not planar and are not
//! parts.
//!
//! Metrics: face counts by kind; `quad_concyclicity_max` and `quad_nonplanarity_max`
//! (≤ 1e-12 on an exact CP mesh), `hub_nonplanarity_max` / `_mean` (how far the
//! hexagons are from planar), `part_flatness_max`.
//!
//! Input: an exact CP mesh (δ_bp ≤ 1e-12, see [`cpmesh_circles::gate`]); an inexact one
//! is refused unless `allow_inexact = true`. Meshes with an odd-valence interior vertex
//! have no such pattern and are refused naming the vertex.
//!
//! ```
//! use cpmesh_pipeline::Registry;
//! let mut r = Registry::new();
//! cpmesh_plugin_pattern::register(&mut r);
//! assert!(r.get("pattern.contacts").is_some());
//! ```

use std::io::{self, Write};

use cpmesh_circles::Circle3;
use cpmesh_circles::circle::{newell_plane, plane_frame};
use cpmesh_circles::gate::check_exact;
use cpmesh_circles::pattern::{ContactPattern, PatternFaceKind, contact_pattern};
use cpmesh_cp::CpMesh;
use cpmesh_export::{Dxf3dWriter, Units, format_number};
use cpmesh_fab::id::{IdFormat, IdKind};
use cpmesh_fab::{CsvTable, FlatPart, PartSet};
use cpmesh_mesh::Topology;
use cpmesh_pipeline::{
    CsvRow, Metrics, Registry, Stage, StageContext, StageError, StageOptions, stage,
};
use glam::DVec3;
use serde::Deserialize;

/// Registers `pattern.contacts`.
pub fn register(r: &mut Registry) {
    r.add(Box::new(PatternContacts));
}

/// `pattern.contacts`.
#[derive(Debug)]
pub struct PatternContacts;

#[derive(Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
struct Options {
    /// Vertex colour class (0: the class of vertex 0, 1, 2) whose vertices get the hexagons
    #[option(default = 0, min = 0, max = 2)]
    hub_class: u8,
    /// Build from a CP mesh with δ_bp > 1e-12 instead of refusing it (the quads are then only nearly circular)
    #[option(default = false)]
    allow_inexact: bool,
}

/// The planar faces as flat parts, and for every face its part id (if any).
pub fn flat_parts(p: &ContactPattern) -> (PartSet, Vec<Option<String>>) {
    let is_part = |f: &cpmesh_circles::pattern::PatternFace| {
        f.kind == PatternFaceKind::EdgeQuad || f.points.len() == 3
    };
    let n_quads = p
        .faces
        .iter()
        .filter(|f| is_part(f) && f.points.len() == 4)
        .count();
    let n_tris = p
        .faces
        .iter()
        .filter(|f| is_part(f) && f.points.len() == 3)
        .count();
    let (mut q, mut t) = (0, 0);
    let mut ids = Vec::with_capacity(p.faces.len());
    let mut parts = Vec::new();
    for (i, f) in p.faces.iter().enumerate() {
        if !is_part(f) {
            ids.push(None);
            continue;
        }
        let (id, kind) = if f.points.len() == 4 {
            q += 1;
            (
                IdFormat::new(IdKind::PatternQuad, n_quads).id(q - 1),
                "pattern_quad",
            )
        } else {
            t += 1;
            (
                IdFormat::new(IdKind::PatternTriangle, n_tris).id(t - 1),
                "pattern_triangle",
            )
        };
        let c = p.corners(i);
        // The Newell normal follows the face's winding, so (e1, e2 = n × e1) keeps the
        // outline counter-clockwise.
        let (_, n) = newell_plane(&c);
        let (e1, e2) = plane_frame(n, c[1] - c[0]);
        let outline = c
            .iter()
            .map(|&x| {
                let d = x - c[0];
                [d.dot(e1), d.dot(e2)]
            })
            .collect();
        parts.push(FlatPart {
            id: id.clone(),
            kind: kind.into(),
            outline,
            engrave_circles: Vec::new(),
            engrave_lines: Vec::new(),
            drill_marks: Vec::new(),
            flatness_error: f.nonplanarity,
            arcs: Vec::new(),
        });
        ids.push(Some(id));
    }
    (PartSet { parts }, ids)
}

fn num(x: f64) -> String {
    format_number(x, 6)
}

fn write_obj(w: &mut dyn Write, p: &ContactPattern) -> io::Result<()> {
    writeln!(
        w,
        "# cpmesh pattern.contacts: the Fig. 5 contact-point pattern"
    )?;
    for x in &p.points {
        writeln!(w, "v {} {} {}", num(x.x), num(x.y), num(x.z))?;
    }
    for kind in [
        PatternFaceKind::Hub,
        PatternFaceKind::Vertex,
        PatternFaceKind::EdgeQuad,
    ] {
        writeln!(w, "g {}", kind.name())?;
        for f in p.faces.iter().filter(|f| f.kind == kind) {
            write!(w, "f")?;
            for &i in &f.points {
                write!(w, " {}", i + 1)?;
            }
            writeln!(w)?;
        }
    }
    Ok(())
}

/// A row of `pattern_faces.csv`.
#[derive(CsvRow)]
struct FaceRow<'a> {
    /// face number (0-based), the order of the faces in pattern.obj
    id: usize,
    /// hub (hexagon at a valence-6 vertex), vertex (triangle) or edge_quad (circular quad)
    kind: &'static str,
    /// the mesh vertex (hub, vertex) or mesh edge (edge_quad), 0-based, the face belongs to
    around: u32,
    /// number of corners
    corners: usize,
    /// distance from the Newell plane over the mean edge length (0 for triangles)
    #[column(fmt = "{:.3e}")]
    nonplanarity_rel: f64,
    /// edge quads: how far the four corners are from one circle, relative; 0 for other faces
    #[column(fmt = "{:.3e}")]
    concyclicity_rel: f64,
    /// id of the flat part on the cut sheets (Q... quads, D... triangles); empty for hexagons, which are not planar
    part_id: Option<&'a str>,
}

fn write_csv(
    ctx: &mut StageContext<'_>,
    p: &ContactPattern,
    ids: &[Option<String>],
) -> Result<(), StageError> {
    let rows = p
        .faces
        .iter()
        .zip(ids)
        .enumerate()
        .map(|(i, (f, id))| FaceRow {
            id: i,
            kind: f.kind.name(),
            around: f.around,
            corners: f.points.len(),
            nonplanarity_rel: f.nonplanarity,
            concyclicity_rel: f.concyclicity,
            part_id: id.as_deref(),
        });
    CsvTable::new(
        "pattern_faces.csv",
        "the Fig. 5 contact-point pattern: one row per face",
    )
    .columns_of::<FaceRow>(ctx.units())
    .write(ctx, rows)
}

fn layer(kind: PatternFaceKind) -> &'static str {
    match kind {
        PatternFaceKind::Hub => "PATTERN_HUB",
        PatternFaceKind::Vertex => "PATTERN_VERTEX",
        PatternFaceKind::EdgeQuad => "PATTERN_QUAD",
    }
}

/// The 3D model: every face, the circle of every circular quad, and the part id of
/// every flat part (`ids`, per face) as text on layer ID at the face's centroid, in
/// its plane, reading along its first edge, a fifth of its shortest edge high.
fn dxf_bytes(
    p: &ContactPattern,
    ids: &[Option<String>],
    units: Units,
    export: Units,
) -> Result<Vec<u8>, cpmesh_export::ExportError> {
    let a = |x: DVec3| [x.x, x.y, x.z];
    let mut d = Dxf3dWriter::converting(units, export);
    d.set_layer_colour("PATTERN_HUB", 4);
    d.set_layer_colour("PATTERN_VERTEX", 3);
    d.set_layer_colour("PATTERN_QUAD", 1);
    d.set_layer_colour("PATTERN_CIRCLES", 5);
    for (i, f) in p.faces.iter().enumerate() {
        let c = p.corners(i);
        let pts: Vec<[f64; 3]> = c.iter().map(|&x| a(x)).collect();
        d.polyline3d(layer(f.kind), &pts, true);
        if f.kind == PatternFaceKind::EdgeQuad
            && let Some(k) = Circle3::through(c[0], c[1], c[2])
        {
            d.circle3d("PATTERN_CIRCLES", a(k.centre), a(k.normal), k.radius);
        }
        if let Some(id) = &ids[i] {
            let n = c.len();
            let centroid = c.iter().copied().sum::<DVec3>() / n as f64;
            // Newell's normal: the plane of a planar polygon, robust to a short edge.
            let normal = (0..n).fold(DVec3::ZERO, |s, k| s + c[k].cross(c[(k + 1) % n]));
            let shortest = (0..n)
                .map(|k| c[k].distance(c[(k + 1) % n]))
                .fold(f64::INFINITY, f64::min);
            d.text3d(
                "ID",
                a(centroid),
                a(normal),
                a(c[1] - c[0]),
                0.2 * shortest,
                id,
            );
        }
    }
    d.to_bytes()
}

fn max_by(
    p: &ContactPattern,
    keep: impl Fn(&cpmesh_circles::pattern::PatternFace) -> bool,
    v: impl Fn(&cpmesh_circles::pattern::PatternFace) -> f64,
) -> f64 {
    p.faces
        .iter()
        .filter(|f| keep(f))
        .map(v)
        .fold(0.0, f64::max)
}

/// The stage's manifest metrics.
#[derive(Metrics)]
struct PatternMetrics {
    points: usize,
    hub_faces: usize,
    vertex_faces: usize,
    edge_quads: usize,
    quad_concyclicity_max: f64,
    quad_nonplanarity_max: f64,
    hub_nonplanarity_max: f64,
    hub_nonplanarity_mean: f64,
    parts: usize,
    part_flatness_max: f64,
    notes: Vec<String>,
}

#[stage(
    name = "pattern.contacts",
    summary = "Fig. 5 pattern of incircle contact points: triangles, circular quads, non-planar hexagons (OBJ, 3D DXF, CSV, flat parts)",
    options = Options,
    input(cp, CpMesh, "the CP mesh (exact, even interior valences)"),
    output(parts, Parts, "the planar pattern faces (circular quads Q…, triangles D…) flattened (cpmesh_fab::PartSet)"),
    files = ["pattern.obj", "pattern_3d.dxf", "pattern_faces.csv"],
)]
impl Stage for PatternContacts {
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: Options = ctx.options()?;
        let cp = ctx.input::<CpMesh>("cp")?;
        cpmesh_cp::report_input_exactness(
            ctx,
            &cp,
            "the contact pattern (incircles touching at one point per edge)",
        );
        let note = check_exact(&cp, o.allow_inexact).map_err(StageError::other)?;
        let topo = Topology::new(cp.positions.len(), &cp.triangles).map_err(StageError::other)?;
        let p = contact_pattern(&cp, &topo, o.hub_class).map_err(StageError::other)?;
        let (parts, ids) = flat_parts(&p);
        let units = Units::from_name(ctx.units()).unwrap_or(Units::Millimetres);
        let dxf = dxf_bytes(&p, &ids, units, ctx.export_unit()).map_err(StageError::other)?;
        // Everything is computed before the first file is written.
        ctx.write_file("pattern.obj", |w| write_obj(w, &p))?;
        ctx.write_bytes("pattern_3d.dxf", &dxf)?;
        write_csv(ctx, &p, &ids)?;

        let count = |k: PatternFaceKind| p.faces.iter().filter(|f| f.kind == k).count();
        let quad = |f: &cpmesh_circles::pattern::PatternFace| f.kind == PatternFaceKind::EdgeQuad;
        let hub = |f: &cpmesh_circles::pattern::PatternFace| f.kind == PatternFaceKind::Hub;
        let hubs: Vec<f64> = p
            .faces
            .iter()
            .filter(|f| hub(f))
            .map(|f| f.nonplanarity)
            .collect();
        PatternMetrics {
            points: p.points.len(),
            hub_faces: count(PatternFaceKind::Hub),
            vertex_faces: count(PatternFaceKind::Vertex),
            edge_quads: count(PatternFaceKind::EdgeQuad),
            quad_concyclicity_max: max_by(&p, quad, |f| f.concyclicity),
            quad_nonplanarity_max: max_by(&p, quad, |f| f.nonplanarity),
            hub_nonplanarity_max: max_by(&p, hub, |f| f.nonplanarity),
            hub_nonplanarity_mean: hubs.iter().sum::<f64>() / hubs.len().max(1) as f64,
            parts: parts.parts.len(),
            part_flatness_max: parts
                .parts
                .iter()
                .map(|q| q.flatness_error)
                .fold(0.0, f64::max),
            notes: note.into_iter().collect(),
        }
        .record(ctx);
        ctx.output("parts", parts)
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
