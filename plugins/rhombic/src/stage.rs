//! The pipeline stage: options, files, metrics.

use crate::derived::{
    ContactCircle, HybridMesh, RhombicQuality, contact_circles, contact_points, hybrid_mesh,
};
use crate::solve::{EXACT_BAR, RhombicOptions, RhombicResult, RoundReport, optimize};
use cpmesh_circles::circle::plane_frame;
use cpmesh_export::{DrawingSink, Dxf3dWriter, Layer, Point2, RecordingSink, Units};
use cpmesh_fab::id::{IdFormat, IdKind};
use cpmesh_fab::planar::{polygon_part, polygons_obj};
use cpmesh_fab::{CsvTable, PartSet, Report, ReportFigure, ReportTable};
use cpmesh_lsq::IterationRecord;
use cpmesh_mesh::{Encoding, MeshFormat, PolyMesh, write_mesh_to};
use cpmesh_pipeline::{CsvRow, Metrics, Stage, StageContext, StageError, StageOptions, stage};
use cpmesh_plugin_init::{POLY_MESH_KIND, PolyMeshInput};
use glam::DVec3;
use serde::Deserialize;
use std::io::{self, Write};

/// `cp.almost_rhombic`: almost-rhombic quad mesh with touching spheres (Fig. 17).
///
/// Input `polygons` (kind poly_mesh): a quad mesh with its reference surface Φ, from
/// `mesh.load` (`keep_polygons = true`) or `mesh.patch` (`connectivity = "quad"`).
/// Every face must be a quad: a triangle mesh, or a mesh mixing quads with other
/// polygons, is refused naming the mesh and its first face that is not a quad (as the
/// file numbers it: OBJ from 1, OFF/PLY from 0).
///
/// Unknowns (x, y, z, r) per vertex; residuals f_bp (r_i + r_j − l_ij per edge), f_prox
/// (distance to the tangent plane of Φ at the closest point), f_prox∂ (boundary
/// vertices onto ∂Φ) and a beauty term r_i − r_j per edge, used in a first round with
/// weight `beauty_weight` and set to 0 in the second so the result is exact. The quad
/// condition l01 + l23 = l12 + l30 follows from f_bp = 0 and is measured.
///
/// Files: `rhombic_mesh.obj` (the optimized quad mesh, input vertex order and faces),
/// `spheres.csv` (`id` S…, centre, radius, in model units), `contacts.csv` (one row per
/// edge: its two spheres, the contact point w_ij, the touching error), `circles.csv`
/// (per quad, numbered from 1 as the faces of rhombic_mesh.obj: the circle through its
/// contact points, concyclicity and non-planarity), `circles.obj` (the circles as
/// closed polylines, one group per quad named by its hybrid quad's id), `hybrid.obj` (the hybrid tri-quad mesh: vertices the contact
/// points, one group per face named by its part id, `R…` for the circular quads in quad
/// order, `H…` for the triangles) and `almost_rhombic_3d.dxf`
/// (spheres as great circles in their tangent planes on layer SPHERES, contact circles
/// as true CIRCLEs on CONTACT_CIRCLES, the hybrid faces as closed 3D polylines on
/// HYBRID_QUADS / HYBRID_TRIANGLES, contact points on CONTACTS; in the export unit).
///
/// Outputs: `parts`, every face of the hybrid mesh (all planar) flattened as a part
/// for `fab.sheets` (ids as in hybrid.obj), and `report`, the summary table for the
/// PDF.
///
/// Metrics: `quad_condition`, `sphere_touching`, `contact_concyclicity` (each ≤ 1e-12
/// on an exact result), `contact_nonplanarity`, `distance_to_surface` and
/// `distance_to_boundary` (model units), radii range and jumps, `exact`, the rounds, and
/// the solver's time split under `timing`. A result that is not exact stops the run
/// (nothing is written) unless `allow_inexact = true`; then `exact = false` and the
/// console shows a warning.
#[derive(Debug)]
pub struct AlmostRhombic;

#[derive(Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
struct Options {
    /// λ_bp: weight of the sphere contact term f_bp (r_i + r_j − l_ij per edge)
    #[option(default = 1.0, min = 0.0)]
    weight_bp: f64,
    /// λ_prox: weight of the proximity term f_prox (vertices on Φ)
    #[option(default = 1.0, min = 0.0)]
    weight_prox: f64,
    /// λ_∂: weight of the boundary term f_prox∂ (boundary vertices on ∂Φ)
    #[option(default = 1.0, min = 0.0)]
    weight_boundary: f64,
    /// μ: weight of the beauty term (r_i − r_j per edge) in the first round; the second round drops it so the spheres touch exactly (0: no beauty round)
    #[option(default = 0.01, min = 0.0)]
    beauty_weight: f64,
    /// Gauss-Newton iterations per round
    #[option(default = 50, min = 1, max = 10000)]
    max_iterations: u32,
    /// Points per circle in circles.obj
    #[option(default = 48, min = 8, max = 1000)]
    circle_segments: u32,
    /// Go on with a result whose quad condition, sphere touching or contact concyclicity is above 1e-12 (flagged exact = false) instead of stopping the run
    #[option(default = false)]
    allow_inexact: bool,
}

/// Everything the files are made from, computed before the first file is written.
struct Outputs {
    result: RhombicResult,
    quads: Vec<[u32; 4]>,
    contacts: Vec<DVec3>,
    circles: Vec<ContactCircle>,
    hybrid: HybridMesh,
}

/// Unit vertex normals: the sum of the quads' diagonal cross products at each vertex.
fn vertex_normals(positions: &[DVec3], quads: &[[u32; 4]]) -> Vec<DVec3> {
    let mut n = vec![DVec3::ZERO; positions.len()];
    for q in quads {
        let p = q.map(|v| positions[v as usize]);
        let d = (p[2] - p[0]).cross(p[3] - p[1]);
        for &v in q {
            n[v as usize] += d;
        }
    }
    n.into_iter().map(|x| x.normalize_or(DVec3::Z)).collect()
}

/// A row of `spheres.csv`.
#[derive(CsvRow)]
struct SphereRow {
    /// sphere id (S...)
    id: String,
    /// sphere centre {axis}
    #[column(xyz, name = "{axis}_{units}")]
    centre: DVec3,
    /// sphere radius
    #[column(name = "radius_{units}")]
    radius: f64,
}

fn write_spheres(ctx: &mut StageContext<'_>, o: &Outputs, u: &str) -> Result<(), StageError> {
    let r = &o.result;
    let ids = IdFormat::new(IdKind::Sphere, r.positions.len());
    CsvTable::new(
        "spheres.csv",
        "the almost-rhombic sphere packing: one row per quad mesh vertex",
    )
    .note(format!("Lengths in {u}."))
    .columns_of::<SphereRow>(u)
    .write(
        ctx,
        r.positions
            .iter()
            .zip(&r.radii)
            .enumerate()
            .map(|(i, (c, &radius))| SphereRow {
                id: ids.id(i),
                centre: *c,
                radius,
            }),
    )
}

/// A row of `contacts.csv`.
#[derive(CsvRow)]
struct ContactRow {
    /// sphere (S id) at one end of the edge
    sphere_a: String,
    /// sphere at the other end
    sphere_b: String,
    /// contact point {axis}
    #[column(xyz, name = "{axis}_{units}")]
    point: DVec3,
    /// |r_a + r_b - l| / l with l the distance of the two centres (0: the spheres touch)
    #[column(fmt = "{:.3e}")]
    touching_rel: f64,
}

fn write_contacts(ctx: &mut StageContext<'_>, o: &Outputs, u: &str) -> Result<(), StageError> {
    let r = &o.result;
    let ids = IdFormat::new(IdKind::Sphere, r.positions.len());
    let rows = r
        .topology
        .edges
        .iter()
        .zip(&o.contacts)
        .map(|(&[a, b], c)| {
            let l = (r.positions[a as usize] - r.positions[b as usize]).length();
            ContactRow {
                sphere_a: ids.id(a as usize),
                sphere_b: ids.id(b as usize),
                point: *c,
                touching_rel: (r.radii[a as usize] + r.radii[b as usize] - l).abs() / l,
            }
        });
    CsvTable::new(
        "contacts.csv",
        "contact points: one row per quad mesh edge, where its two spheres touch",
    )
    .note(format!("Lengths in {u}."))
    .columns_of::<ContactRow>(u)
    .write(ctx, rows)
}

/// A row of `circles.csv`: a quad whose contact points fit no circle has empty circle
/// columns and concyclicity inf.
#[derive(CsvRow)]
struct CircleRow {
    /// quad number (1-based), as the R... part and OBJ group ids
    quad: usize,
    /// circle centre {axis}
    #[column(xyz, name = "centre_{axis}_{units}")]
    centre: Option<DVec3>,
    /// unit normal of the circle's plane, x
    normal_x: Option<f64>,
    /// unit normal y
    normal_y: Option<f64>,
    /// unit normal z
    normal_z: Option<f64>,
    /// circle radius
    #[column(name = "radius_{units}")]
    radius: Option<f64>,
    /// how far the four contact points are from the circle, relative
    #[column(fmt = "{:.3e}")]
    concyclicity_rel: f64,
    /// how far the four contact points are from one plane, relative
    #[column(fmt = "{:.3e}")]
    nonplanarity_rel: f64,
}

fn write_circles_csv(ctx: &mut StageContext<'_>, o: &Outputs, u: &str) -> Result<(), StageError> {
    let rows = o.circles.iter().enumerate().map(|(q, c)| {
        let k = c.circle;
        CircleRow {
            quad: q + 1,
            centre: k.map(|k| k.centre),
            normal_x: k.map(|k| k.normal.x),
            normal_y: k.map(|k| k.normal.y),
            normal_z: k.map(|k| k.normal.z),
            radius: k.map(|k| k.radius),
            // No circle: the distance from one is infinite.
            concyclicity_rel: if k.is_some() {
                c.concyclicity
            } else {
                f64::INFINITY
            },
            nonplanarity_rel: c.nonplanarity,
        }
    });
    CsvTable::new("circles.csv", "per quad the circle through its four contact points: one row per quad")
        .note(format!("Lengths in {u}. A quad whose contact points fit no circle has empty circle columns and concyclicity inf."))
        .columns_of::<CircleRow>(u)
        .write(ctx, rows)
}

fn write_circles_obj(w: &mut dyn Write, o: &Outputs, segments: usize) -> io::Result<()> {
    writeln!(
        w,
        "# cpmesh cp.almost_rhombic: per quad the circle through its four contact points"
    )?;
    let ids = IdFormat::new(IdKind::HybridQuad, o.circles.len());
    let mut next = 1;
    for (q, c) in o.circles.iter().enumerate() {
        let Some(k) = c.circle else { continue };
        // Start at the contact point on the quad's first edge.
        let start = o.contacts[o.result.topology.quad_edges[q][0] as usize];
        let (e1, _) = plane_frame(k.normal, start - k.centre);
        writeln!(w, "g {}", ids.id(q))?;
        for s in 0..segments {
            let p = k.point(e1, std::f64::consts::TAU * s as f64 / segments as f64);
            writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
        }
        write!(w, "l")?;
        for s in 0..=segments {
            write!(w, " {}", next + s % segments)?;
        }
        writeln!(w)?;
        next += segments;
    }
    Ok(())
}

/// Every face of the hybrid mesh with its part id: the circular quads `R…` in quad
/// order, then the triangles `H…`.
fn hybrid_faces(h: &HybridMesh) -> Vec<(String, Vec<u32>)> {
    let (rq, ht) = (
        IdFormat::new(IdKind::HybridQuad, h.quads.len()),
        IdFormat::new(IdKind::HybridTriangle, h.triangles.len()),
    );
    let quads = h
        .quads
        .iter()
        .enumerate()
        .map(|(i, q)| (rq.id(i), q.to_vec()));
    let tris = h
        .triangles
        .iter()
        .enumerate()
        .map(|(i, t)| (ht.id(i), t.to_vec()));
    quads.chain(tris).collect()
}

/// The hybrid faces flattened as parts (all planar: circles and triangles); a
/// degenerate face (collinear points) is left out and counted.
fn hybrid_parts(h: &HybridMesh, faces: &[(String, Vec<u32>)]) -> (PartSet, usize) {
    let mut parts = Vec::with_capacity(faces.len());
    let mut degenerate = 0;
    for (id, f) in faces {
        let poly: Vec<DVec3> = f.iter().map(|&v| h.points[v as usize]).collect();
        let kind = if f.len() == 4 {
            "hybrid_quad"
        } else {
            "hybrid_triangle"
        };
        match polygon_part(id.clone(), kind, &poly) {
            Some(p) => parts.push(p),
            None => degenerate += 1,
        }
    }
    (PartSet { parts }, degenerate)
}

fn dxf_bytes(
    o: &Outputs,
    units: Units,
    export: Units,
) -> Result<Vec<u8>, cpmesh_export::ExportError> {
    let a = |x: DVec3| [x.x, x.y, x.z];
    let r = &o.result;
    let mut d = Dxf3dWriter::converting(units, export);
    d.set_layer_colour("SPHERES", 5);
    d.set_layer_colour("CONTACT_CIRCLES", 1);
    d.set_layer_colour("HYBRID_QUADS", 3);
    d.set_layer_colour("HYBRID_TRIANGLES", 4);
    d.set_layer_colour("CONTACTS", 7);
    let normals = vertex_normals(&r.positions, &o.quads);
    for ((c, rad), n) in r.positions.iter().zip(&r.radii).zip(&normals) {
        d.circle3d("SPHERES", a(*c), a(*n), *rad);
    }
    for c in &o.circles {
        if let Some(k) = c.circle {
            d.circle3d("CONTACT_CIRCLES", a(k.centre), a(k.normal), k.radius);
        }
    }
    let h = &o.hybrid;
    for q in &h.quads {
        let pts: Vec<[f64; 3]> = q.iter().map(|&v| a(h.points[v as usize])).collect();
        d.polyline3d("HYBRID_QUADS", &pts, true);
    }
    for t in &h.triangles {
        let pts: Vec<[f64; 3]> = t.iter().map(|&v| a(h.points[v as usize])).collect();
        d.polyline3d("HYBRID_TRIANGLES", &pts, true);
    }
    for p in &h.points {
        d.point3d("CONTACTS", a(*p));
    }
    d.to_bytes()
}

/// One line for a result that is not exact.
fn inexact_message(r: &RhombicResult) -> String {
    let s = &r.summary;
    format!(
        "no exact almost-rhombic mesh after {} iterations: {} (distance to Φ {:.3e}, to ∂Φ {:.3e} model units)",
        s.iterations,
        s.failures.join("; "),
        s.quality.distance_to_surface,
        s.quality.distance_to_boundary
    )
}

/// The top view (x, y) of a circle as a closed polyline of `n` points.
fn circle_top_view(centre: DVec3, normal: DVec3, radius: f64, n: usize) -> Vec<[f64; 2]> {
    let (e1, e2) = plane_frame(normal, DVec3::X);
    (0..n)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            let p = centre + (e1 * t.cos() + e2 * t.sin()) * radius;
            [p.x, p.y]
        })
        .collect()
}

/// Fig. 17 seen from above: the spheres' great circles in their tangent planes
/// (reference layer), the contact circles (cut layer) and the hybrid triangles
/// (engrave layer).
fn figure(o: &Outputs) -> Result<cpmesh_export::RecordedSheet, cpmesh_export::ExportError> {
    let r = &o.result;
    let normals = vertex_normals(&r.positions, &o.quads);
    let mut spheres = Vec::new();
    for ((c, rad), n) in r.positions.iter().zip(&r.radii).zip(&normals) {
        spheres.push(circle_top_view(*c, *n, *rad, 32));
    }
    let circles: Vec<Vec<[f64; 2]>> = o
        .circles
        .iter()
        .filter_map(|c| c.circle)
        .map(|k| circle_top_view(k.centre, k.normal, k.radius, 32))
        .collect();
    let triangles: Vec<Vec<[f64; 2]>> = o
        .hybrid
        .triangles
        .iter()
        .map(|t| {
            t.iter()
                .map(|&v| [o.hybrid.points[v as usize].x, o.hybrid.points[v as usize].y])
                .collect()
        })
        .collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in spheres.iter().flatten() {
        lo = [lo[0].min(p[0]), lo[1].min(p[1])];
        hi = [hi[0].max(p[0]), hi[1].max(p[1])];
    }
    let m = 0.03 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let to = |p: &[f64; 2]| Point2::new(p[0] - lo[0] + m, p[1] - lo[1] + m);
    let mut fig = RecordingSink::new();
    fig.begin_sheet(
        "almost_rhombic",
        hi[0] - lo[0] + 2.0 * m,
        hi[1] - lo[1] + 2.0 * m,
    );
    for (layer, set) in [
        (Layer::Reference, &spheres),
        (Layer::Cut, &circles),
        (Layer::Engrave, &triangles),
    ] {
        for poly in set {
            let pts: Vec<Point2> = poly.iter().map(to).collect();
            fig.polyline(layer, &pts, true);
        }
    }
    fig.end_sheet();
    Ok(fig.finish()?.remove(0))
}

/// The solver's manifest metrics; the labelled ones (and those of the quality) are
/// the rows of the report table.
#[derive(Metrics)]
struct SolveMetrics<'a> {
    #[metric(label = "spheres")]
    n_vertices: usize,
    #[metric(label = "quads")]
    n_quads: usize,
    n_edges: usize,
    n_variables: usize,
    iterations: usize,
    #[metric(label = "exact")]
    exact: bool,
    exact_bar: f64,
    failures: &'a [String],
    #[metric(flatten)]
    quality: &'a RhombicQuality,
    initial_quad_condition: f64,
    initial_sphere_touching: f64,
    rounds: &'a [RoundReport],
    factorizations: usize,
    timing: serde_json::Value,
}

impl<'a> SolveMetrics<'a> {
    fn new(r: &'a RhombicResult) -> Self {
        let s = &r.summary;
        let t = &s.times;
        SolveMetrics {
            n_vertices: s.n_vertices,
            n_quads: s.n_quads,
            n_edges: s.n_edges,
            n_variables: s.n_variables,
            iterations: s.iterations,
            exact: s.exact,
            exact_bar: EXACT_BAR,
            failures: &s.failures,
            quality: &s.quality,
            initial_quad_condition: s.initial.quad_condition,
            initial_sphere_touching: s.initial.sphere_touching,
            rounds: &s.rounds,
            factorizations: s.factorizations,
            timing: serde_json::json!({
                "evaluate_seconds": t.evaluate,
                "assemble_seconds": t.assemble,
                "symbolic_seconds": t.symbolic,
                "numeric_seconds": t.numeric,
                "solve_seconds": t.solve,
                "measure_seconds": s.measure_seconds,
                "solver_total_seconds": s.seconds,
            }),
        }
    }
}

/// The hybrid mesh's manifest metrics.
#[derive(Metrics)]
struct HybridMetrics {
    hybrid_circular_quads: usize,
    hybrid_triangles: usize,
    parts: usize,
    degenerate_faces: usize,
    part_flatness_max: f64,
}

fn report(o: &Outputs, source: &str) -> Result<Report, cpmesh_export::ExportError> {
    let q = &o.result.summary.quality;
    Ok(Report {
        tables: vec![ReportTable::quantities(
            format!("cp.almost_rhombic ({source}): almost-rhombic quad mesh and sphere packing"),
            &SolveMetrics::new(&o.result),
        )],
        figures: vec![ReportFigure {
            title:
                "Fig. 17 from above: spheres (grey), contact circles (red), hybrid triangles (blue)"
                    .into(),
            drawing: figure(o)?,
            role: cpmesh_fab::FigureRole::Chart,
        }],
        lines: vec![format!(
            "almost-rhombic ({source}): quad condition {:.1e}, sphere touching {:.1e}, contact concyclicity {:.1e}",
            q.quad_condition, q.sphere_touching, q.contact_concyclicity
        )],
    })
}

#[stage(
    name = "cp.almost_rhombic",
    summary = "Almost-rhombic quad mesh on Φ with touching spheres at its vertices, the circles through their contact points and the hybrid tri-quad mesh (Fig. 17)",
    options = Options,
    input(polygons, POLY_MESH_KIND, "a quad mesh with its reference surface (mesh.load keep_polygons = true, mesh.patch connectivity = \"quad\")"),
    output(parts, Parts, "the hybrid mesh's faces flattened: circular quads R…, triangles H… (cpmesh_fab::PartSet)"),
    output(report, Tables, "summary table for the PDF report (cpmesh_fab::Report)"),
    files = [
        "almost_rhombic_3d.dxf",
        "circles.csv",
        "circles.obj",
        "contacts.csv",
        "hybrid.obj",
        "rhombic_mesh.obj",
        "spheres.csv",
    ],
)]
impl Stage for AlmostRhombic {
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: Options = ctx.options()?;
        let input = ctx.input::<PolyMeshInput>("polygons")?;
        let mesh = &input.mesh;
        let quads = crate::quad::quads_of(&mesh.faces, mesh.n_vertices(), &input.source, |f| {
            input.face_name(f)
        })
        .map_err(StageError::other)?;
        let options = RhombicOptions {
            weight_bp: o.weight_bp,
            weight_prox: o.weight_prox,
            weight_boundary: o.weight_boundary,
            beauty_weight: o.beauty_weight,
            max_iterations: o.max_iterations as usize,
        };
        let budget = 2 * o.max_iterations as u64;
        let progress = |r: &IterationRecord| {
            let msg = format!(
                "iteration {} cost {:.3e} max|r| {:.2e}",
                r.iteration, r.cost, r.max_residual
            );
            ctx.progress((r.iteration as u64 + 1).min(budget), budget, &msg);
        };
        let result = optimize(
            &mesh.positions,
            &quads,
            input.surface.clone(),
            &options,
            &input.source,
            Some(&progress),
        )
        .map_err(StageError::other)?;
        let s = &result.summary;
        SolveMetrics::new(&result).record(ctx);
        if !s.exact {
            let why = inexact_message(&result);
            if !o.allow_inexact {
                return Err(StageError::msg(format!(
                    "{}: {why}; the run stops here and nothing is written (set allow_inexact = true in this stage's options to go on with the best mesh, flagged exact = false)",
                    input.source
                )));
            }
            ctx.progress(
                budget,
                budget,
                &format!("warning: INEXACT almost-rhombic mesh, going on (allow_inexact): {why}"),
            );
            ctx.warn(format!("allow_inexact: {why}"));
        }
        let contacts = contact_points(&result.positions, &result.radii, &result.topology);
        let circles = contact_circles(&result.topology, &contacts);
        let hybrid = hybrid_mesh(&result.topology, &contacts);
        let faces = hybrid_faces(&hybrid);
        let (parts, degenerate) = hybrid_parts(&hybrid, &faces);
        HybridMetrics {
            hybrid_circular_quads: hybrid.quads.len(),
            hybrid_triangles: hybrid.triangles.len(),
            parts: parts.parts.len(),
            degenerate_faces: degenerate,
            part_flatness_max: parts
                .parts
                .iter()
                .map(|p| p.flatness_error)
                .fold(0.0, f64::max),
        }
        .record(ctx);
        let out = Outputs {
            result,
            quads,
            contacts,
            circles,
            hybrid,
        };
        let units = ctx.units().to_string();
        let model_unit = Units::from_name(&units).unwrap_or(Units::Millimetres);
        let dxf = dxf_bytes(&out, model_unit, ctx.export_unit()).map_err(StageError::other)?;
        let rep = report(&out, &input.source).map_err(StageError::other)?;
        let poly = PolyMesh::new(
            out.result.positions.clone(),
            out.quads.iter().map(|q| q.to_vec()).collect(),
        );
        ctx.write_file("rhombic_mesh.obj", |w| {
            write_mesh_to(w, &poly, MeshFormat::Obj, Encoding::Ascii).map_err(io::Error::other)
        })?;
        write_spheres(ctx, &out, &units)?;
        write_contacts(ctx, &out, &units)?;
        write_circles_csv(ctx, &out, &units)?;
        ctx.write_file("circles.obj", |w| {
            write_circles_obj(w, &out, o.circle_segments as usize)
        })?;
        let obj = polygons_obj(
            "cpmesh cp.almost_rhombic: hybrid tri-quad mesh of the sphere contact points (Fig. 17)",
            &out.hybrid.points,
            &faces,
        );
        ctx.write_bytes("hybrid.obj", obj.as_bytes())?;
        ctx.write_bytes("almost_rhombic_3d.dxf", &dxf)?;
        ctx.output("parts", parts)?;
        ctx.output("report", rep)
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
