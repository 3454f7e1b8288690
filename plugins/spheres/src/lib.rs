//! The `spheres.export` stage: the sphere packing and incircle packing of a CP mesh as
//! 3D geometry (docs/geometry.md, "Spheres").
//!
//! Sphere S_i has centre v_i and radius r_i (the CP mesh's sphere radii); on a CP mesh
//! neighbouring spheres touch at the contact points t_ij and every sphere is
//! orthogonal to the incircles of its faces. Files:
//!
//! Ids follow `cpmesh_fab::id`: sphere `S…` (per vertex), incircle = its panel `P…`
//! (per face), contact `C…`, 1-based and padded to the largest of the run.
//!
//! * `spheres.obj`: one group `S…` per sphere, either a low-poly UV
//!   sphere (`sphere_style = "uv"`, `segments` around, `segments/2` bands, pole on the
//!   z axis) or a single point (`"point"`, for large meshes; the radius is then only in
//!   `spheres.csv`).
//! * `spheres.csv`: `id, x, y, z, radius` (units in the column names).
//! * `incircles.obj`: one group `P…` per face (the panel's id), the incircle as a closed polyline
//!   (`l`) of `circle_segments` points starting at the contact point on edge v0v1.
//! * `contacts.csv`: one row per edge: spheres (S ids), panels (P ids), the contact
//!   point (the mean of both faces' points, [`cpmesh_cp::CpDerived::edge_contacts`])
//!   and the mismatch |t^f − t^g| / l_ij of the two faces' contact points.
//! * `packing_3d.dxf`: true 3D CIRCLEs (centre, extrusion = plane normal, radius):
//!   incircles on layer INCIRCLES (axis = face normal), each sphere as its great circle
//!   in the tangent plane (normal = area-weighted vertex normal) on layer SPHERES, and
//!   the contact points as POINTs on layer CONTACTS; on layer ID every sphere id (`S…`)
//!   as a TEXT at its centre in its great circle's plane and every panel id (`P…`) at
//!   its incircle centre in the incircle's plane. Drawn in the export unit
//!   (`[project] export_units`, declared by `$INSUNITS`), like the sheet DXFs.
//!
//! Metrics: `sphere_touching` = max over edges |r_i + r_j − l_ij| / l_ij,
//! `sphere_incircle_orthogonality` = max over faces f and their vertices i of
//! | |c_f − v_i|² − r_i² − ρ_f² | / (r_i² + ρ_f²), `contact_mismatch` = max over
//! interior edges |t^f − t^g| / l_ij.
//!
//! ```
//! use cpmesh_plugin_spheres::{measure, SpherePacking};
//! use cpmesh_cp::{CpGeometry, CpMesh, CpQuality};
//! use glam::DVec3;
//! // An equilateral triangle of side 2 is a CP mesh with radii 1 (tangent lengths).
//! let positions = vec![DVec3::ZERO, DVec3::new(2.0, 0.0, 0.0), DVec3::new(1.0, 3f64.sqrt(), 0.0)];
//! let triangles = vec![[0, 1, 2]];
//! let geometry = CpGeometry::new(&positions, &triangles);
//! let cp = CpMesh::new(positions, triangles, vec![1.0; 3], geometry, CpQuality::default());
//! let m = measure(&cp).unwrap();
//! assert!(m.sphere_touching < 1e-15);
//! assert!(m.sphere_incircle_orthogonality < 1e-15);
//! let packing = SpherePacking::new(&cp).unwrap();
//! assert_eq!(packing.radii, vec![1.0; 3]);
//! ```

use std::io::{self, Write};

use cpmesh_cp::{CpDerived, CpMesh};
use cpmesh_export::{Dxf3dWriter, Units};
use cpmesh_fab::CsvTable;
use cpmesh_fab::id::{IdFormat, IdKind};
use cpmesh_pipeline::{CsvRow, Metrics, Registry, Stage, StageContext, StageError, stage};
use glam::DVec3;
use serde::Deserialize;

/// Registers `spheres.export`.
pub fn register(r: &mut Registry) {
    r.add(Box::new(SpheresExport));
}

/// The `spheres` artifact: one sphere per mesh vertex.
#[derive(Debug, Clone, PartialEq)]
pub struct SpherePacking {
    pub centres: Vec<DVec3>,
    pub radii: Vec<f64>,
    /// Unit area-weighted vertex normals: the planes of the spheres' great circles.
    pub normals: Vec<DVec3>,
}

impl SpherePacking {
    pub fn new(cp: &CpMesh) -> Result<Self, SpheresError> {
        Ok(SpherePacking {
            centres: cp.positions.clone(),
            radii: cp.radii.clone(),
            normals: cp.derived()?.sphere_normals.clone(),
        })
    }
}

/// Exactness of the packing (docs/geometry.md, "Spheres"), all relative; the
/// stage's metrics of the same names.
#[derive(Debug, Clone, Copy, PartialEq, Metrics)]
pub struct PackingQuality {
    /// max over edges |r_i + r_j − l_ij| / l_ij.
    pub sphere_touching: f64,
    /// max over faces f, vertices i of f: | |c_f − v_i|² − r_i² − ρ_f² | / (r_i² + ρ_f²).
    pub sphere_incircle_orthogonality: f64,
    /// max over interior edges |t^f − t^g| / l_ij.
    pub contact_mismatch: f64,
}

/// Why the packing cannot be exported.
#[derive(Debug, thiserror::Error)]
pub enum SpheresError {
    #[error(transparent)]
    Topology(#[from] cpmesh_cp::ConnectivityError),
    #[error("CP mesh has {radii} radii for {vertices} vertices")]
    RadiiCount { radii: usize, vertices: usize },
    #[error("3D DXF: {0}")]
    Dxf(#[from] cpmesh_export::ExportError),
}

/// One row of `contacts.csv`.
struct Contact {
    a: u32,
    b: u32,
    faces: [Option<u32>; 2],
    point: DVec3,
    mismatch: Option<f64>,
}

fn contacts(d: &CpDerived) -> Vec<Contact> {
    d.topology
        .edges()
        .iter()
        .zip(d.edge_contacts.iter().zip(&d.edge_contact_mismatch))
        .map(|(e, (&point, &mismatch))| Contact {
            a: e.v[0],
            b: e.v[1],
            faces: e.faces,
            point,
            mismatch: e.faces[1].map(|_| mismatch),
        })
        .collect()
}

/// Measure how exactly the spheres and incircles of `cp` form a packing.
pub fn measure(cp: &CpMesh) -> Result<PackingQuality, SpheresError> {
    measure_with(cp, cp.derived()?)
}

fn measure_with(cp: &CpMesh, d: &CpDerived) -> Result<PackingQuality, SpheresError> {
    if cp.radii.len() != cp.positions.len() {
        return Err(SpheresError::RadiiCount {
            radii: cp.radii.len(),
            vertices: cp.positions.len(),
        });
    }
    let p = |i: u32| cp.positions[i as usize];
    let r = |i: u32| cp.radii[i as usize];
    let mut touching = 0.0f64;
    for e in d.topology.edges() {
        let [a, b] = e.v;
        let l = (p(a) - p(b)).length();
        touching = touching.max((r(a) + r(b) - l).abs() / l);
    }
    let mut ortho = 0.0f64;
    for (t, c) in cp.triangles.iter().zip(&cp.geometry.incircles) {
        for &i in t {
            let lhs = (c.centre - p(i)).length_squared();
            let rhs = r(i) * r(i) + c.radius * c.radius;
            ortho = ortho.max((lhs - rhs).abs() / rhs);
        }
    }
    let mismatch = contacts(d)
        .iter()
        .filter_map(|c| c.mismatch)
        .fold(0.0, f64::max);
    Ok(PackingQuality {
        sphere_touching: touching,
        sphere_incircle_orthogonality: ortho,
        contact_mismatch: mismatch,
    })
}

/// `spheres.export`.
#[derive(Debug)]
pub struct SpheresExport;

#[derive(Deserialize, cpmesh_pipeline::StageOptions)]
#[serde(deny_unknown_fields)]
struct Options {
    /// spheres.obj: a low-poly UV sphere per vertex, or only its centre point
    #[option(values = ["uv", "point"], default = "uv")]
    sphere_style: String,
    /// UV sphere: segments around (bands = segments/2)
    #[option(default = 12, min = 4, max = 256)]
    segments: u32,
    /// Points per incircle polyline in incircles.obj
    #[option(default = 24, min = 3, max = 1024)]
    circle_segments: u32,
}

/// Fixed decimals: 1e-6 model units is far below any fabrication tolerance, and a
/// fixed format keeps files byte-identical between runs.
fn num(x: f64) -> String {
    let s = format!("{x:.6}");
    // "-0.000000" and "0.000000" are the same number; print it one way.
    if s.trim_start_matches('-')
        .bytes()
        .all(|c| c == b'0' || c == b'.')
    {
        "0.000000".to_string()
    } else {
        s
    }
}

fn v3(w: &mut dyn Write, p: DVec3) -> io::Result<()> {
    writeln!(w, "v {} {} {}", num(p.x), num(p.y), num(p.z))
}

fn write_spheres_obj(
    w: &mut dyn Write,
    s: &SpherePacking,
    uv: bool,
    segments: u32,
) -> io::Result<()> {
    writeln!(
        w,
        "# cpmesh spheres.export: one group per sphere, named by its id (S<vertex number>)"
    )?;
    let ids = IdFormat::new(IdKind::Sphere, s.centres.len());
    let seg = segments as usize;
    let bands = (seg / 2).max(2);
    let mut base = 1usize; // OBJ indices are 1-based
    for (i, (&c, &r)) in s.centres.iter().zip(&s.radii).enumerate() {
        writeln!(w, "g {}", ids.id(i))?;
        if !uv {
            v3(w, c)?;
            writeln!(w, "p {base}")?;
            base += 1;
            continue;
        }
        // North pole, (bands − 1) rings of `seg` vertices, south pole.
        v3(w, c + DVec3::Z * r)?;
        for b in 1..bands {
            let phi = std::f64::consts::PI * b as f64 / bands as f64;
            for k in 0..seg {
                let th = std::f64::consts::TAU * k as f64 / seg as f64;
                let d = DVec3::new(phi.sin() * th.cos(), phi.sin() * th.sin(), phi.cos());
                v3(w, c + d * r)?;
            }
        }
        v3(w, c - DVec3::Z * r)?;
        let ring = |b: usize, k: usize| base + 1 + (b - 1) * seg + k % seg;
        let south = base + 1 + (bands - 1) * seg;
        for k in 0..seg {
            writeln!(w, "f {} {} {}", base, ring(1, k), ring(1, k + 1))?;
        }
        for b in 1..bands - 1 {
            for k in 0..seg {
                writeln!(
                    w,
                    "f {} {} {} {}",
                    ring(b, k),
                    ring(b + 1, k),
                    ring(b + 1, k + 1),
                    ring(b, k + 1)
                )?;
            }
        }
        for k in 0..seg {
            writeln!(
                w,
                "f {} {} {}",
                ring(bands - 1, k + 1),
                ring(bands - 1, k),
                south
            )?;
        }
        base = south + 1;
    }
    Ok(())
}

/// Points of the incircle of face f, starting at its contact point on edge v0v1.
fn circle_points(cp: &CpMesh, f: usize, n: usize) -> Vec<DVec3> {
    let c = cp.geometry.incircles[f];
    let e1 = (cp.geometry.contact_points[f][0] - c.centre).normalize_or(DVec3::X);
    let e2 = c.axis.cross(e1);
    (0..n)
        .map(|k| {
            let th = std::f64::consts::TAU * k as f64 / n as f64;
            c.centre + (e1 * th.cos() + e2 * th.sin()) * c.radius
        })
        .collect()
}

fn write_incircles_obj(w: &mut dyn Write, cp: &CpMesh, n: usize) -> io::Result<()> {
    writeln!(
        w,
        "# cpmesh spheres.export: one group per incircle, named by its panel id (P<face number>)"
    )?;
    let ids = IdFormat::new(IdKind::Panel, cp.triangles.len());
    let mut base = 1usize;
    for f in 0..cp.triangles.len() {
        writeln!(w, "g {}", ids.id(f))?;
        for p in circle_points(cp, f, n) {
            v3(w, p)?;
        }
        write!(w, "l")?;
        for k in 0..=n {
            write!(w, " {}", base + k % n)?;
        }
        writeln!(w)?;
        base += n;
    }
    Ok(())
}

/// A row of `contacts.csv`.
#[derive(CsvRow)]
struct ContactRow {
    /// contact id
    id: String,
    /// sphere (S id, one per mesh vertex) at one end of the edge
    vertex_a: String,
    /// sphere at the other end
    vertex_b: String,
    /// panel (P id) whose incircle touches the edge there
    face_a: String,
    /// the panel on the other side; empty on the boundary
    face_b: String,
    /// contact point {axis}
    #[column(xyz, name = "{axis}_{units}", with = num)]
    point: DVec3,
    /// |t^f - t^g| / l_ij: distance between the contact points of the two faces on this edge over the edge length; empty on the boundary
    #[column(fmt = "{:.3e}")]
    mismatch_rel: Option<f64>,
}

/// The definition of `contacts.csv`.
fn contacts_table(units: &str) -> CsvTable {
    CsvTable::new(
        "contacts.csv",
        "contact points: one row per mesh edge, where its two spheres touch",
    )
    .note(format!("Lengths in {units}."))
    .columns_of::<ContactRow>(units)
}

fn contact_rows(
    rows: &[Contact],
    spheres: usize,
    faces: usize,
) -> impl Iterator<Item = ContactRow> {
    let (cid, sid, pid) = (
        IdFormat::new(IdKind::Contact, rows.len()),
        IdFormat::new(IdKind::Sphere, spheres),
        IdFormat::new(IdKind::Panel, faces),
    );
    rows.iter().enumerate().map(move |(i, c)| ContactRow {
        id: cid.id(i),
        vertex_a: sid.id(c.a as usize),
        vertex_b: sid.id(c.b as usize),
        face_a: pid.opt_id(c.faces[0].map(|f| f as usize)),
        face_b: pid.opt_id(c.faces[1].map(|f| f as usize)),
        point: c.point,
        mismatch_rel: c.mismatch,
    })
}

/// A row of `spheres.csv`.
#[derive(CsvRow)]
struct SphereRow {
    /// sphere id (S..., one per mesh vertex), the group in spheres.obj
    id: String,
    /// sphere centre {axis}
    #[column(xyz, name = "{axis}_{units}", with = num)]
    centre: DVec3,
    /// sphere radius
    #[column(name = "radius_{units}", with = num)]
    radius: f64,
}

/// The definition of `spheres.csv`.
fn spheres_table(units: &str) -> CsvTable {
    CsvTable::new("spheres.csv", "the sphere packing: one row per mesh vertex")
        .note(format!("Lengths in {units}."))
        .columns_of::<SphereRow>(units)
}

fn sphere_rows(s: &SpherePacking) -> impl Iterator<Item = SphereRow> {
    let ids = IdFormat::new(IdKind::Sphere, s.centres.len());
    s.centres
        .iter()
        .zip(&s.radii)
        .enumerate()
        .map(move |(i, (c, r))| SphereRow {
            id: ids.id(i),
            centre: *c,
            radius: *r,
        })
}

/// The stage's manifest metrics.
#[derive(Metrics)]
struct SpheresMetrics {
    spheres: usize,
    incircles: usize,
    contacts: usize,
    #[metric(flatten)]
    quality: PackingQuality,
    radius_min: f64,
    radius_max: f64,
    notes: Vec<String>,
}

/// The DXF header declares the project's unit; an unknown name (the pipeline only
/// accepts known units) falls back to mm with a note.
fn dxf_units(units: &str) -> (Units, Option<String>) {
    match Units::from_name(units) {
        Some(u) => (u, None),
        None => (
            Units::Millimetres,
            Some(format!(
                "packing_3d.dxf declares millimetres: unknown unit `{units}`"
            )),
        ),
    }
}

fn dxf_bytes(
    cp: &CpMesh,
    s: &SpherePacking,
    rows: &[Contact],
    units: Units,
    export: Units,
) -> Result<Vec<u8>, SpheresError> {
    let a = |p: DVec3| [p.x, p.y, p.z];
    let mut d = Dxf3dWriter::converting(units, export);
    d.set_layer_colour("INCIRCLES", 1);
    d.set_layer_colour("SPHERES", 5);
    d.set_layer_colour("CONTACTS", 3);
    d.set_layer_colour("ID", 3);
    let panel_ids = IdFormat::new(IdKind::Panel, cp.geometry.incircles.len());
    for (f, c) in cp.geometry.incircles.iter().enumerate() {
        d.circle3d("INCIRCLES", a(c.centre), a(c.axis), c.radius);
        // The panel's id (as in incircles.obj and panels.csv) at the incircle centre.
        d.text3d(
            "ID",
            a(c.centre),
            a(c.axis),
            a(c.axis.any_orthonormal_vector()),
            0.25 * c.radius,
            &panel_ids.id(f),
        );
    }
    let ids = IdFormat::new(IdKind::Sphere, s.centres.len());
    for (i, ((&c, &r), &n)) in s.centres.iter().zip(&s.radii).zip(&s.normals).enumerate() {
        d.circle3d("SPHERES", a(c), a(n), r);
        // The sphere's id (as in spheres.csv and the OBJ group) at its centre, in the
        // great circle's plane, a quarter of the radius high.
        d.text3d(
            "ID",
            a(c),
            a(n),
            a(n.any_orthonormal_vector()),
            0.25 * r,
            &ids.id(i),
        );
    }
    for c in rows.iter().filter(|c| c.faces[0].is_some()) {
        d.point3d("CONTACTS", a(c.point));
    }
    Ok(d.to_bytes()?)
}

#[stage(
    name = "spheres.export",
    summary = "Sphere packing, incircles and contact points as OBJ, CSV and 3D DXF (true circles)",
    options = Options,
    input(cp, CpMesh, "the CP mesh"),
    output(spheres, Spheres, "one sphere per vertex (centre, radius, great-circle normal)"),
    files = [
        "contacts.csv",
        "incircles.obj",
        "packing_3d.dxf",
        "spheres.csv",
        "spheres.obj",
    ],
)]
impl Stage for SpheresExport {
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: Options = ctx.options()?;
        let cp = ctx.input::<CpMesh>("cp")?;
        cpmesh_cp::report_input_exactness(
            ctx,
            &cp,
            "the sphere packing (spheres touching along every edge)",
        );
        let d = cp.derived().map_err(StageError::other)?;
        let q = measure_with(&cp, d).map_err(StageError::other)?;
        let packing = SpherePacking::new(&cp).map_err(StageError::other)?;
        let rows = contacts(d);
        let units = ctx.units().to_string();
        let (dxf_u, note) = dxf_units(&units);

        ctx.write_file("spheres.obj", |w| {
            write_spheres_obj(w, &packing, o.sphere_style == "uv", o.segments)
        })?;
        spheres_table(&units).write(ctx, sphere_rows(&packing))?;
        ctx.write_file("incircles.obj", |w| {
            write_incircles_obj(w, &cp, o.circle_segments as usize)
        })?;
        contacts_table(&units).write(
            ctx,
            contact_rows(&rows, cp.positions.len(), cp.triangles.len()),
        )?;
        let dxf =
            dxf_bytes(&cp, &packing, &rows, dxf_u, ctx.export_unit()).map_err(StageError::other)?;
        ctx.write_bytes("packing_3d.dxf", &dxf)?;

        let (radius_min, radius_max) = packing
            .radii
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &r| {
                (lo.min(r), hi.max(r))
            });
        SpheresMetrics {
            spheres: packing.radii.len(),
            incircles: cp.triangles.len(),
            contacts: rows.len(),
            quality: q,
            radius_min,
            radius_max,
            notes: note.into_iter().collect(),
        }
        .record(ctx);
        ctx.output("spheres", packing)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpmesh_pipeline::{OptionSpec, StageOptions};

    // The option lists as they were written by hand before the `StageOptions` derive.
    const HAND_WRITTEN: &[OptionSpec] = &[
        OptionSpec::one_of(
            "sphere_style",
            &["uv", "point"],
            "spheres.obj: a low-poly UV sphere per vertex, or only its centre point",
        )
        .default("\"uv\""),
        OptionSpec::int(
            "segments",
            "UV sphere: segments around (bands = segments/2)",
        )
        .default("12")
        .min(4.0)
        .max(256.0),
        OptionSpec::int(
            "circle_segments",
            "Points per incircle polyline in incircles.obj",
        )
        .default("24")
        .min(3.0)
        .max(1024.0),
    ];

    /// The derive reproduces the hand-written option lists exactly (names, types,
    /// defaults, bounds, input files; docs may have changed since), so configs are unchanged;
    /// the defaults and every enum value deserialize into the options struct.
    #[test]
    fn derived_options_equal_the_hand_written_ones() {
        assert_eq!(
            cpmesh_pipeline::without_docs(Options::SPECS),
            cpmesh_pipeline::without_docs(HAND_WRITTEN)
        );
        cpmesh_pipeline::check_stage_options::<Options>().unwrap();
    }
    use cpmesh_cp::{CpGeometry, CpQuality};

    fn tri_cp(radii: Vec<f64>) -> CpMesh {
        let positions = vec![
            DVec3::ZERO,
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(1.0, 3f64.sqrt(), 0.0),
            DVec3::new(1.0, -(3f64.sqrt()), 0.0),
        ];
        let triangles = vec![[0, 1, 2], [1, 0, 3]];
        let geometry = CpGeometry::new(&positions, &triangles);
        CpMesh::new(positions, triangles, radii, geometry, CpQuality::default())
    }

    #[test]
    fn wrong_radii_show_in_the_metrics() {
        // Two equilateral triangles: exact with all radii 1 (round-off only).
        let exact = measure(&tri_cp(vec![1.0; 4])).unwrap();
        assert!(exact.sphere_touching < 1e-15);
        assert!(exact.contact_mismatch < 1e-15);
        // Radius 1.1 at vertex 0: edges 0-1 etc. are off by 0.1 / 2 = 0.05 relative.
        let off = measure(&tri_cp(vec![1.1, 1.0, 1.0, 1.0])).unwrap();
        assert!((off.sphere_touching - 0.05).abs() < 1e-12, "{off:?}");
        // |c − v0|² = 4/3, r² + ρ² = 1.21 + 1/3: relative error 0.21 / (1.21 + 1/3).
        let want = 0.21 / (1.21 + 1.0 / 3.0);
        assert!((off.sphere_incircle_orthogonality - want).abs() < 1e-12);
    }

    #[test]
    fn uv_spheres_are_closed_and_on_the_sphere() {
        let cp = tri_cp(vec![1.0; 4]);
        let s = SpherePacking::new(&cp).unwrap();
        let mut buf = Vec::new();
        write_spheres_obj(&mut buf, &s, true, 8).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let verts: Vec<DVec3> = text
            .lines()
            .filter_map(|l| l.strip_prefix("v "))
            .map(|l| {
                let x: Vec<f64> = l.split(' ').map(|t| t.parse().unwrap()).collect();
                DVec3::new(x[0], x[1], x[2])
            })
            .collect();
        // 2 poles + 3 rings of 8 per sphere.
        assert_eq!(verts.len(), 4 * 26);
        for (k, v) in verts.iter().enumerate() {
            let c = s.centres[k / 26];
            // 6 printed decimals: distance to the centre is 1 within 1e-6.
            assert!(((*v - c).length() - 1.0).abs() < 2e-6);
        }
        // A closed surface: every edge is used by exactly two faces.
        let mut count = std::collections::HashMap::new();
        for l in text.lines().filter_map(|l| l.strip_prefix("f ")) {
            let ids: Vec<usize> = l.split(' ').map(|t| t.parse().unwrap()).collect();
            for k in 0..ids.len() {
                let (a, b) = (ids[k], ids[(k + 1) % ids.len()]);
                *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        assert!(count.values().all(|&c| c == 2));
        assert_eq!(
            text.matches("\ng S").count() + text.starts_with("g S") as usize,
            4
        );
    }

    #[test]
    fn incircle_polylines_touch_the_edges() {
        let cp = tri_cp(vec![1.0; 4]);
        let pts = circle_points(&cp, 0, 24);
        // The first point is the contact point, every point is at ρ from the centre.
        assert!((pts[0] - cp.geometry.contact_points[0][0]).length() < 1e-12);
        let c = cp.geometry.incircles[0];
        for p in pts {
            assert!(((p - c.centre).length() - c.radius).abs() < 1e-12);
            assert!((p - c.centre).dot(c.axis).abs() < 1e-12);
        }
    }
}
