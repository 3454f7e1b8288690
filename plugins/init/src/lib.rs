//! Mesh input and initialization stages.
//!
//! * `mesh.load` reads a triangle mesh file (`.obj .off .ply .stl`, optionally `.gz`)
//!   and, optionally, a separate reference surface Φ; without one, the mesh itself is
//!   the reference (a [`MeshSurface`]). With `keep_polygons = true` it also reads
//!   polygon (quad) meshes, for `cp.almost_rhombic`.
//! * `mesh.patch` triangulates a patch of an analytic height field (bump, saddle,
//!   waves, flat) over a disk or a rectangle, with regular (valence 6), irregular
//!   (valences 4–8) or `quad_split` (quads split by alternating diagonals: valence 4/8,
//!   whose CP meshes have quad-octagon duals, paper Fig. 10) connectivity, or a `quad`
//!   grid (the quad_split grid without its diagonals). The analytic surface travels
//!   with the mesh as its reference.
//!
//! Both produce a [`MeshInput`] (artifact kind `mesh`): the triangle mesh, the reference
//! surface the CP solver keeps it on, and where it came from; and a [`PolyMeshInput`]
//! (kind `poly_mesh`, output `polygons`): the same vertices with the faces as the file
//! or generator has them (quads stay quads, a triangle mesh gives triangles).
//!
//! ```
//! use cpmesh_pipeline::{Pipeline, Registry, RunOptions, run};
//! let mut registry = Registry::new();
//! cpmesh_plugin_init::register(&mut registry);
//! let dir = tempfile::tempdir().unwrap();
//! let config = dir.path().join("p.toml");
//! std::fs::write(&config, "[[stage]]\nrun = \"mesh.patch\"\noptions = { resolution = 3 }\n").unwrap();
//! let resolved = Pipeline::parse_file(&config).unwrap().resolve(&registry).unwrap();
//! let report = run(&resolved, &RunOptions { quiet: true, ..Default::default() }).unwrap();
//! // A hex disk with 3 rings has 6·3² faces.
//! assert_eq!(report.metric("patch", "faces"), Some(&serde_json::json!(54)));
//! ```

use std::path::{Path, PathBuf};
use std::sync::Arc;

use cpmesh_mesh::generate::{GridPattern, grid, irregular_grid, quad_grid};
use cpmesh_mesh::{MeshFormat, PolyMesh, ReadLimits, TriMesh, read_mesh_limited};
use cpmesh_pipeline::units::Units;
use cpmesh_pipeline::{
    ArtifactKind, OptionIssue, OptionSpec, Registry, SlotSpec, Stage, StageContext, StageError,
    StageOptions,
};
use cpmesh_surface::analytic::{Domain, Height, HeightField};
use cpmesh_surface::demo::{hex_disk, perturb, random_flips, smooth_interior};
use cpmesh_surface::{MeshSurface, ReferenceSurface};
use glam::{DVec2, DVec3};
use serde::Deserialize;

/// The `mesh` artifact: a triangle mesh with the reference surface Φ it belongs to.
#[derive(Clone)]
pub struct MeshInput {
    pub mesh: TriMesh,
    /// Φ: the CP solver keeps the mesh close to it and its boundary on ∂Φ.
    pub surface: Arc<dyn ReferenceSurface>,
    /// Human-readable origin (file name or analytic description), for reports.
    pub source: String,
    /// How to make this mesh again with other sizes: set by the stage that remeshed it
    /// (`mesh.remesh`), so that `cp.optimize` can feed a solve's size errors back
    /// (its `size_rounds`); `None` for a mesh as loaded or generated.
    pub regrade: Option<Regrade>,
}

/// Remeshes Φ again, with the target edge length given at the vertices of a triangle
/// mesh on Φ (`positions`, `triangles`, one length per position), and the other
/// options as the first remesh had them. The error is a sentence for the user.
pub type Regrade =
    Arc<dyn Fn(&[DVec3], &[[u32; 3]], &[f64]) -> Result<TriMesh, String> + Send + Sync>;

impl std::fmt::Debug for MeshInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeshInput")
            .field("vertices", &self.mesh.n_vertices())
            .field("faces", &self.mesh.n_faces())
            .field("surface", &self.surface.describe())
            .field("source", &self.source)
            .finish()
    }
}

/// The `poly_mesh` artifact: the input mesh with its faces as the file or generator has
/// them (a quad stays a quad), the same vertices (order and positions) and reference
/// surface as the [`MeshInput`] beside it. For stages that need polygons rather than
/// triangles (`cp.almost_rhombic` needs quads).
#[derive(Clone)]
pub struct PolyMeshInput {
    pub mesh: PolyMesh,
    pub surface: Arc<dyn ReferenceSurface>,
    /// Human-readable origin (file name or analytic description), for messages.
    pub source: String,
    /// The number the source gives its first face: 1 for OBJ files (and `mesh.patch`,
    /// whose `patch.obj` is an OBJ), 0 for OFF and PLY; messages name faces this way.
    pub first_face_number: u32,
}

impl PolyMeshInput {
    /// How the source names face `f` (0-based here): `face 7` for an OBJ's 7th face.
    pub fn face_name(&self, f: usize) -> String {
        format!("face {}", f as u64 + u64::from(self.first_face_number))
    }
}

impl std::fmt::Debug for PolyMeshInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PolyMeshInput")
            .field("vertices", &self.mesh.n_vertices())
            .field("faces", &self.mesh.n_faces())
            .field("surface", &self.surface.describe())
            .field("source", &self.source)
            .finish()
    }
}

/// Artifact kind of [`PolyMeshInput`].
pub const POLY_MESH_KIND: ArtifactKind = ArtifactKind::Custom("poly_mesh");

/// The reference surface alone, as an artifact (kind `surface`), for stages after
/// `cp.optimize` that need Φ (e.g. to project new points onto it).
#[derive(Clone)]
pub struct SurfaceRef(pub Arc<dyn ReferenceSurface>);

impl std::fmt::Debug for SurfaceRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("SurfaceRef")
            .field(&self.0.describe())
            .finish()
    }
}

/// Artifact kind of [`SurfaceRef`].
pub const SURFACE_KIND: ArtifactKind = ArtifactKind::Custom("surface");

/// Why an init stage could not produce its mesh.
#[derive(Debug, thiserror::Error)]
pub enum InitError {
    #[error("{file}: {source}")]
    Read {
        file: String,
        #[source]
        source: cpmesh_mesh::MeshError,
    },
    #[error(
        "{file}: has {polygons} non-triangle faces; the CP solver needs triangles (set `triangulate = true` to fan-split them, or `keep_polygons = true` to keep them for cp.almost_rhombic)"
    )]
    NotTriangles { file: String, polygons: usize },
    #[error("{file}: cannot build a reference surface: {source}")]
    Surface {
        file: String,
        #[source]
        source: cpmesh_surface::SurfaceError,
    },
}

/// Registers `mesh.load` and `mesh.patch`.
pub fn register(r: &mut Registry) {
    r.add(Box::new(MeshLoad));
    r.add(Box::new(MeshPatch));
}

const MESH_OUT: &[SlotSpec] = &[
    SlotSpec::required(
        "mesh",
        ArtifactKind::Mesh,
        "the triangle mesh with its reference surface",
    ),
    SlotSpec::required(
        "polygons",
        POLY_MESH_KIND,
        "the same mesh with its faces as read or generated (quads stay quads), for cp.almost_rhombic",
    ),
];

/// File name only: resolved paths are absolute and differ between machines, and
/// everything in the manifest must be reproducible.
fn file_label(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// `mesh.load`: a triangle mesh from a file.
#[derive(Debug)]
pub struct MeshLoad;

#[derive(Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
struct LoadOptions {
    /// Mesh file (.obj .off .ply .stl, optionally .gz)
    #[option(input_file)]
    path: PathBuf,
    /// Reference surface Φ as a triangle mesh file (default: the mesh itself)
    #[option(input_file)]
    reference: Option<PathBuf>,
    /// Fan-split polygon faces into triangles instead of refusing them
    #[option(default = false)]
    triangulate: bool,
    /// Accept polygon faces and keep them as they are in the `polygons` output (a quad mesh for cp.almost_rhombic); `mesh` is then their fan triangulation
    #[option(default = false)]
    keep_polygons: bool,
    /// The unit the file's coordinates are in, one of the project units; converted to the project's (default: already in project units)
    file_units: Option<String>,
    /// Factor applied to the file's coordinates (after the unit conversion), e.g. for a scale model
    #[option(default = 1.0, min = 0.0)]
    scale: f64,
    /// Scale the mesh uniformly so that its extent along `fit_axis` is this length ("20 m"), instead of `scale`
    #[option(ty = "length", min = 0.0)]
    fit: Option<f64>,
    /// The extent `fit` sets: the largest of the bounding box's three, or the one along x, y or z
    #[option(default = "largest", values = ["largest", "x", "y", "z"])]
    fit_axis: String,
    /// Move the mesh so that its bounding box is centred on the origin (after scaling)
    #[option(default = false)]
    centre: bool,
    /// Move the mesh along z so that its lowest point is at z = 0 (after scaling and `centre`)
    #[option(default = false)]
    base_to_zero: bool,
    /// Refuse a mesh file (or reference) of more bytes than this after decompression (unset: 1073741824, 1 GiB)
    #[option(min = 1.0)]
    max_input_bytes: Option<u64>,
    /// Refuse a mesh file (or reference) with more vertices than this (unset: 20000000)
    #[option(min = 1.0)]
    max_input_vertices: Option<u64>,
    /// Refuse a mesh file (or reference) with more faces than this (unset: 20000000)
    #[option(min = 1.0)]
    max_input_faces: Option<u64>,
}

/// The axis-aligned bounding box of `points`: (lowest, highest) corner.
fn bounding_box(points: &[DVec3]) -> (DVec3, DVec3) {
    points.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    )
}

/// `12.5 x 8 x 3.25`: a box's three extents with four significant digits.
fn extents_text(size: DVec3) -> String {
    let n = |x: f64| cpmesh_pipeline::units::significant(x, 4);
    format!("{} x {} x {}", n(size.x), n(size.y), n(size.z))
}

/// How `mesh.load` places the file's coordinates in the model: `p ↦ factor·p + shift`,
/// one map for the mesh and its reference, so the mesh stays on Φ.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Placement {
    factor: f64,
    shift: DVec3,
}

impl Placement {
    /// The map for a file whose bounding box is `(lo, hi)` in file coordinates;
    /// `to_model` is the unit conversion factor (file unit → project unit).
    fn new(o: &LoadOptions, to_model: f64, (lo, hi): (DVec3, DVec3)) -> Result<Self, String> {
        let size = (hi - lo) * to_model;
        let factor = match o.fit {
            None => o.scale * to_model,
            Some(target) => {
                let along = match o.fit_axis.as_str() {
                    "x" => size.x,
                    "y" => size.y,
                    "z" => size.z,
                    _ => size.max_element(),
                };
                if !(along > 0.0) {
                    return Err(format!(
                        "the mesh has no extent along {} to fit (its extents are {})",
                        o.fit_axis,
                        extents_text(size)
                    ));
                }
                to_model * target / along
            }
        };
        let (lo, hi) = (lo * factor, hi * factor);
        let mut shift = DVec3::ZERO;
        if o.centre {
            shift = -(lo + hi) / 2.0;
        }
        if o.base_to_zero {
            shift.z = -lo.z;
        }
        Ok(Placement { factor, shift })
    }

    fn apply(self, mut m: TriMesh) -> TriMesh {
        if self.factor != 1.0 || self.shift != DVec3::ZERO {
            m.positions
                .iter_mut()
                .for_each(|p| *p = *p * self.factor + self.shift);
        }
        m
    }
}

impl LoadOptions {
    /// The caps of reading: those set, the library's defaults for the others.
    fn read_limits(&self) -> ReadLimits {
        let d = ReadLimits::default();
        ReadLimits {
            max_bytes: self.max_input_bytes.unwrap_or(d.max_bytes),
            max_vertices: self.max_input_vertices.unwrap_or(d.max_vertices),
            max_faces: self.max_input_faces.unwrap_or(d.max_faces),
        }
    }
}

/// A mesh file as polygons (validated), its warnings, and the number the file gives
/// its first face.
fn load_poly(path: &Path, limits: &ReadLimits) -> Result<(PolyMesh, Vec<String>, u32), InitError> {
    let file = file_label(path);
    let loaded = read_mesh_limited(path, limits).map_err(|source| InitError::Read {
        file: file.clone(),
        source,
    })?;
    let full = path.display().to_string();
    let warnings: Vec<String> = loaded
        .warnings
        .iter()
        .map(|w| w.replace(&full, &file))
        .collect();
    let first = MeshFormat::from_path(path).map_or(0, |(f, _)| f.first_index());
    Ok((loaded.mesh, warnings, first))
}

/// Its fan triangulation, refusing polygons unless `triangulate`.
fn triangles_of(poly: &PolyMesh, path: &Path, triangulate: bool) -> Result<TriMesh, InitError> {
    let polygons = poly.faces.iter().filter(|f| f.len() != 3).count();
    if polygons > 0 && !triangulate {
        return Err(InitError::NotTriangles {
            file: file_label(path),
            polygons,
        });
    }
    Ok(poly.triangulate_fan())
}

fn load_tri(
    path: &Path,
    triangulate: bool,
    limits: &ReadLimits,
) -> Result<(TriMesh, Vec<String>), InitError> {
    let (poly, warnings, _) = load_poly(path, limits)?;
    Ok((triangles_of(&poly, path, triangulate)?, warnings))
}

impl Stage for MeshLoad {
    fn name(&self) -> &'static str {
        "mesh.load"
    }
    fn summary(&self) -> &'static str {
        "Load a triangle mesh file (obj/off/ply/stl, .gz); the reference surface defaults to the mesh itself"
    }
    fn options(&self) -> &'static [OptionSpec] {
        LoadOptions::SPECS
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        MESH_OUT
    }
    fn validate(&self, options: &cpmesh_pipeline::toml::Table) -> Vec<OptionIssue> {
        let mut issues = OptionIssue::not_positive(options, &["scale", "fit"]);
        let scaled = options
            .get("scale")
            .and_then(|v| v.as_float())
            .is_some_and(|s| s != 1.0);
        if options.contains_key("fit") && scaled {
            issues.push(OptionIssue::new(
                "scale",
                "`scale` and `fit` both set the size; keep one (`fit` alone gives the size directly)",
            ));
        }
        if let Some(u) = options.get("file_units").and_then(|v| v.as_str())
            && Units::from_name(u).is_none()
        {
            issues.push(OptionIssue::new(
                "file_units",
                format!(
                    "unknown unit `{u}` for `file_units`; expected one of {}",
                    cpmesh_pipeline::UNITS.join(", ")
                ),
            ));
        }
        issues
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: LoadOptions = ctx.options()?;
        let file_unit = match &o.file_units {
            Some(u) => Units::from_name(u).ok_or_else(|| {
                StageError::msg(format!(
                    "{}: unknown unit `{u}` for `file_units`; expected one of {}",
                    ctx.option_location("file_units"),
                    cpmesh_pipeline::UNITS.join(", ")
                ))
            })?,
            None => ctx.unit(),
        };
        let (mut poly, mut warnings, first_face_number) =
            load_poly(&o.path, &o.read_limits()).map_err(StageError::other)?;
        let mesh = triangles_of(&poly, &o.path, o.triangulate || o.keep_polygons)
            .map_err(StageError::other)?;
        let file_box = bounding_box(&mesh.positions);
        let place = Placement::new(&o, file_unit.factor_to(ctx.unit()), file_box)
            .map_err(|e| StageError::msg(format!("{}: {e}", ctx.option_location("fit"))))?;
        let mesh = place.apply(mesh);
        let model_box = bounding_box(&mesh.positions);
        // Both sizes on the console, so a wrong unit or scale shows before the solve.
        let file_size = file_box.1 - file_box.0;
        let model_size = model_box.1 - model_box.0;
        let assumed = if o.file_units.is_none() {
            " (file_units not set: taken as the project's)"
        } else {
            ""
        };
        ctx.note(&format!(
            "{}: extents {} {}{assumed} in the file, {} {} in the model, lowest corner ({}, {}, {})",
            file_label(&o.path),
            extents_text(file_size),
            file_unit.abbrev(),
            extents_text(model_size),
            ctx.unit().abbrev(),
            cpmesh_pipeline::units::significant(model_box.0.x, 4),
            cpmesh_pipeline::units::significant(model_box.0.y, 4),
            cpmesh_pipeline::units::significant(model_box.0.z, 4),
        ));
        poly.positions.clone_from(&mesh.positions);
        let to_model = |m: TriMesh| place.apply(m);
        let surface: Arc<dyn ReferenceSurface> = match &o.reference {
            None => Arc::new(MeshSurface::new(&mesh.positions, &mesh.triangles).map_err(
                |source| {
                    StageError::other(InitError::Surface {
                        file: file_label(&o.path),
                        source,
                    })
                },
            )?),
            Some(r) => {
                let (rm, w) =
                    load_tri(r, o.triangulate, &o.read_limits()).map_err(StageError::other)?;
                let rm = to_model(rm);
                warnings.extend(w);
                Arc::new(
                    MeshSurface::new(&rm.positions, &rm.triangles).map_err(|source| {
                        StageError::other(InitError::Surface {
                            file: file_label(r),
                            source,
                        })
                    })?,
                )
            }
        };
        ctx.metric("vertices", mesh.n_vertices());
        ctx.metric("faces", mesh.n_faces());
        ctx.metric("polygon_faces", poly.n_faces());
        ctx.metric("scale_to_model_units", place.factor);
        ctx.metric("translation", place.shift.to_array());
        // Sizes in file and model units, so a wrong unit shows at a glance.
        ctx.metric("file_extents", file_size.to_array());
        ctx.metric("extents", model_size.to_array());
        ctx.metric("bounding_box_min", model_box.0.to_array());
        ctx.metric("bounding_box_diagonal", model_size.length());
        ctx.metric("warnings", &warnings);
        let source = match &o.reference {
            None => file_label(&o.path),
            Some(r) => format!("{} (reference {})", file_label(&o.path), file_label(r)),
        };
        ctx.output(
            "polygons",
            PolyMeshInput {
                mesh: poly,
                surface: surface.clone(),
                source: source.clone(),
                first_face_number,
            },
        )?;
        ctx.output(
            "mesh",
            MeshInput {
                mesh,
                surface,
                source,
                regrade: None,
            },
        )
    }
}

/// `mesh.patch`: a triangulated patch of an analytic height field.
#[derive(Debug)]
pub struct MeshPatch;

/// Options of `mesh.patch`.
#[derive(Debug, Clone, Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
pub struct PatchOptions {
    /// Height field z = h(x, y)
    #[option(values = ["bump", "saddle", "waves", "flat"], default = "bump")]
    pub surface: String,
    /// Height of the bump / waves (model units)
    #[option(default = 9.0)]
    pub amplitude: f64,
    /// Bump width: z = amplitude·exp(−(x²+y²)/width²)
    #[option(default = 16.0, min = 1e-9)]
    pub width: f64,
    /// Saddle: z = curvature/2·(x² − y²)
    #[option(default = 0.02)]
    pub curvature: f64,
    /// Waves: z = amplitude·sin(x/λ)·cos(y/λ)
    #[option(default = 8.0, min = 1e-9)]
    pub wavelength: f64,
    /// Parameter domain; its boundary lifted is ∂Φ
    #[option(values = ["disk", "rectangle"], default = "disk")]
    pub domain: String,
    /// Disk radius, or rectangle half-width in x (model units)
    #[option(default = 24.0, min = 1e-9)]
    pub size: f64,
    /// Rectangle half-height / half-width
    #[option(default = 1.0, min = 1e-3)]
    pub aspect: f64,
    /// regular: valence 6 (hex disk); irregular: random flips, valence 4–8; quad_split:
    /// quads split by alternating diagonals, valence 4/8 (Fig. 10); quad: the same grid
    /// as quads (output `polygons`, for cp.almost_rhombic; `mesh` is its quad_split)
    #[option(values = ["regular", "irregular", "quad_split", "quad"], default = "regular")]
    pub connectivity: String,
    /// Edges per `size`: hex-disk rings, or grid cells per half-width
    #[option(default = 8, min = 1, max = 2000)]
    pub resolution: u32,
    /// Random vertex displacement, as a fraction of the edge length
    #[option(default = 0.0, min = 0.0, max = 1.0)]
    pub perturbation: f64,
    /// Seed for flips and perturbation (deterministic)
    #[option(default = 1, min = 0)]
    pub seed: u64,
    /// Also write the starting mesh as `patch.obj`
    #[option(default = false)]
    pub write_obj: bool,
}

impl PatchOptions {
    fn height(&self) -> Height {
        match self.surface.as_str() {
            "saddle" => Height::Saddle {
                curvature: self.curvature,
            },
            "waves" => Height::Waves {
                amplitude: self.amplitude,
                wavelength: self.wavelength,
            },
            "flat" => Height::Flat,
            _ => Height::Bump {
                amplitude: self.amplitude,
                width: self.width,
            },
        }
    }
    fn domain(&self) -> Domain {
        match self.domain.as_str() {
            "rectangle" => Domain::Rectangle {
                half_x: self.size,
                half_y: self.size * self.aspect,
            },
            _ => Domain::Disk { radius: self.size },
        }
    }
}

/// The most faces `mesh.patch` makes: 4 million, about 1 GB while the patch is built
/// and well beyond what the CP solver takes on a 24 GiB machine; a disk at the
/// documented maximum `resolution = 2000` would have 24 million (and died in an
/// allocation of 2.9 GB). Checked from [`patch_face_count`] before anything is built.
pub const MAX_PATCH_FACES: f64 = 4e6;

/// The number of triangles [`make_patch`] builds, computed from the options alone (a
/// float: a rectangle's `aspect` has no upper bound).
pub fn patch_face_count(o: &PatchOptions) -> f64 {
    let n = f64::from(o.resolution.max(1));
    match (o.domain(), o.connectivity.as_str()) {
        // A hex disk of n rings has 6·n² triangles.
        (Domain::Disk { .. }, "regular" | "irregular") => 6.0 * n * n,
        // The grids: two triangles per cell, cells as `grid_cells` counts them.
        (Domain::Disk { .. }, _) => 2.0 * (2.0 * n) * (2.0 * n),
        (Domain::Rectangle { half_y, .. }, _) => {
            let h = o.size / n;
            2.0 * (2.0 * n) * (2.0 * half_y / h).round().max(1.0)
        }
    }
}

/// Why the patch is refused for its size, if it is (see [`MAX_PATCH_FACES`]).
fn too_many_patch_faces(o: &PatchOptions) -> Option<String> {
    let faces = patch_face_count(o);
    (faces > MAX_PATCH_FACES).then(|| {
        format!(
            "resolution {} makes {faces:.0} faces on this {} (aspect {}), above the \
             {MAX_PATCH_FACES:.0} a patch may have; lower `resolution` (or `aspect`)",
            o.resolution, o.domain, o.aspect
        )
    })
}

/// Cells of the square grid behind `quad_split` and `quad` patches: 2·resolution each
/// way on a disk; on a rectangle 2·resolution across x and as many across y as keep
/// the cells square.
fn grid_cells(o: &PatchOptions) -> (usize, usize) {
    let n = o.resolution.max(1) as usize;
    match o.domain() {
        Domain::Disk { .. } => (2 * n, 2 * n),
        Domain::Rectangle { half_y, .. } => {
            let h = o.size / n as f64;
            (2 * n, ((2.0 * half_y / h).round() as usize).max(1))
        }
    }
}

/// The quads of a `quad` patch, in the vertex numbering of [`patch_params`] (whose
/// triangles split each of them by one diagonal); `None` for the other connectivities.
pub fn patch_quads(o: &PatchOptions) -> Option<Vec<[u32; 4]>> {
    if o.connectivity != "quad" {
        return None;
    }
    let (nu, nv) = grid_cells(o);
    Some(quad_grid(nu, nv).1)
}

/// The parameter-plane triangulation of a patch: points in model coordinates (x, y)
/// inside the domain, triangles counter-clockwise from +z.
pub fn patch_params(o: &PatchOptions) -> (Vec<DVec2>, Vec<[u32; 3]>) {
    let n = o.resolution.max(1) as usize;
    match (o.domain(), o.connectivity.as_str()) {
        (Domain::Disk { radius }, "regular" | "irregular") => {
            let (mut params, mut tris) = hex_disk(n, radius);
            if o.connectivity == "irregular" {
                // Same recipe as the solver's demo patches: flips keeping 25° angles,
                // then smoothing so the valence change does not leave slivers.
                let attempts = 3 * tris.len();
                random_flips(&mut params, &mut tris, attempts, 25.0, o.seed ^ 0xF11F);
                smooth_interior(&mut params, &tris, 5);
            }
            (params, tris)
        }
        (Domain::Disk { radius }, _) => {
            // quad_split (and quad) on a disk: the square grid mapped onto the disk by the
            // elliptical grid mapping (keeps connectivity, boundary exactly on the circle).
            let (nu, nv) = grid_cells(o);
            let (params, tris) = grid(nu, nv, GridPattern::AlternatingDiagonals);
            let params = params
                .into_iter()
                .map(|p| {
                    let (x, y) = (2.0 * p.x - 1.0, 2.0 * p.y - 1.0);
                    DVec2::new(
                        x * (1.0 - 0.5 * y * y).sqrt(),
                        y * (1.0 - 0.5 * x * x).sqrt(),
                    ) * radius
                })
                .collect();
            (params, tris)
        }
        (Domain::Rectangle { half_x, half_y }, c) => {
            let (nu, nv) = grid_cells(o);
            let (params, tris) = match c {
                "irregular" => irregular_grid(nu, nv, o.seed),
                "quad_split" | "quad" => grid(nu, nv, GridPattern::AlternatingDiagonals),
                _ => grid(nu, nv, GridPattern::Regular),
            };
            let params = params
                .into_iter()
                .map(|p| DVec2::new((2.0 * p.x - 1.0) * half_x, (2.0 * p.y - 1.0) * half_y))
                .collect();
            (params, tris)
        }
    }
}

/// Build the patch: the mesh lifted onto the height field, perturbed, with the field
/// as its reference surface.
pub fn make_patch(o: &PatchOptions) -> (TriMesh, HeightField) {
    let field = HeightField::new(o.height(), o.domain());
    let (params, tris) = patch_params(o);
    let mut points: Vec<DVec3> = params.iter().map(|&u| field.point(u)).collect();
    let h = o.size / o.resolution.max(1) as f64;
    perturb(&mut points, o.perturbation * h, o.seed);
    (TriMesh::new(points, tris), field)
}

impl Stage for MeshPatch {
    fn name(&self) -> &'static str {
        "mesh.patch"
    }
    fn summary(&self) -> &'static str {
        "Triangulated patch of an analytic surface (bump/saddle/waves/flat over a disk or rectangle)"
    }
    fn options(&self) -> &'static [OptionSpec] {
        PatchOptions::SPECS
    }
    /// The patch's size, so that `check` refuses what `run` would.
    fn validate(
        &self,
        options: &cpmesh_pipeline::toml::Table,
    ) -> Vec<cpmesh_pipeline::OptionIssue> {
        let parsed: Result<PatchOptions, _> =
            cpmesh_pipeline::toml::Value::Table(options.clone()).try_into();
        match parsed.ok().as_ref().and_then(too_many_patch_faces) {
            Some(e) => vec![cpmesh_pipeline::OptionIssue::new("resolution", e)],
            None => Vec::new(),
        }
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        MESH_OUT
    }
    fn files(&self, options: &cpmesh_pipeline::toml::Table) -> Vec<&'static str> {
        let writes_obj = options.get("write_obj").and_then(|v| v.as_bool()) == Some(true);
        if writes_obj {
            vec!["patch.obj"]
        } else {
            Vec::new()
        }
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: PatchOptions = ctx.options()?;
        if let Some(e) = too_many_patch_faces(&o) {
            return Err(StageError::msg(format!(
                "{}: {e}",
                ctx.option_location("resolution")
            )));
        }
        let (mesh, field) = make_patch(&o);
        let poly = match patch_quads(&o) {
            Some(quads) => PolyMesh::new(
                mesh.positions.clone(),
                quads.iter().map(|q| q.to_vec()).collect(),
            ),
            None => PolyMesh::from(mesh.clone()),
        };
        ctx.metric("vertices", mesh.n_vertices());
        ctx.metric("faces", mesh.n_faces());
        ctx.metric("polygon_faces", poly.n_faces());
        let topo = mesh.topology().map_err(StageError::other)?;
        let interior: Vec<usize> = (0..mesh.n_vertices())
            .filter(|&v| !topo.is_boundary_vertex(v))
            .map(|v| topo.valence(v))
            .collect();
        ctx.metric(
            "interior_valence_min",
            interior.iter().copied().min().unwrap_or(0),
        );
        ctx.metric(
            "interior_valence_max",
            interior.iter().copied().max().unwrap_or(0),
        );
        ctx.metric("warnings", Vec::<String>::new());
        if o.write_obj {
            ctx.write_file("patch.obj", |w| {
                cpmesh_mesh::write_mesh_to(
                    w,
                    &poly,
                    cpmesh_mesh::MeshFormat::Obj,
                    cpmesh_mesh::Encoding::Ascii,
                )
                .map_err(std::io::Error::other)
            })?;
        }
        let source = format!(
            "{} over a {} of size {}, {} connectivity, resolution {}",
            o.surface, o.domain, o.size, o.connectivity, o.resolution
        );
        let surface: Arc<dyn ReferenceSurface> = Arc::new(field);
        ctx.output(
            "polygons",
            PolyMeshInput {
                mesh: poly,
                surface: surface.clone(),
                source: source.clone(),
                first_face_number: MeshFormat::Obj.first_index(),
            },
        )?;
        ctx.output(
            "mesh",
            MeshInput {
                mesh,
                surface,
                source,
                regrade: None,
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The option lists as they were written by hand before the `StageOptions` derive.
    const HAND_WRITTEN_LOAD: &[OptionSpec] = &[
        OptionSpec::input_file("path", "Mesh file (.obj .off .ply .stl, optionally .gz)"),
        OptionSpec::input_file(
            "reference",
            "Reference surface Φ as a triangle mesh file (default: the mesh itself)",
        )
        .optional(),
        OptionSpec::bool(
            "triangulate",
            "Fan-split polygon faces into triangles instead of refusing them",
        )
        .default("false"),
        // Added with the quad meshes of cp.almost_rhombic.
        OptionSpec::bool(
            "keep_polygons",
            "Accept polygon faces and keep them as they are in the `polygons` output (a quad mesh for cp.almost_rhombic); `mesh` is then their fan triangulation",
        )
        .default("false"),
        // Added with the unit conversion of mesh.load (named `units` until the fit options).
        OptionSpec::string(
            "file_units",
            "The unit the file's coordinates are in, one of the project units; converted to the project's (default: already in project units)",
        )
        .optional(),
        OptionSpec::float(
            "scale",
            "Factor applied to the file's coordinates (after the unit conversion), e.g. for a scale model",
        )
        .default("1.0")
        .min(0.0),
        // Added with the building-scale placement options.
        OptionSpec::length(
            "fit",
            "Scale the mesh uniformly so that its extent along `fit_axis` is this length (\"20 m\"), instead of `scale`",
        )
        .optional()
        .min(0.0),
        OptionSpec::one_of(
            "fit_axis",
            &["largest", "x", "y", "z"],
            "The extent `fit` sets: the largest of the bounding box's three, or the one along x, y or z",
        )
        .default("\"largest\""),
        OptionSpec::bool(
            "centre",
            "Move the mesh so that its bounding box is centred on the origin (after scaling)",
        )
        .default("false"),
        OptionSpec::bool(
            "base_to_zero",
            "Move the mesh along z so that its lowest point is at z = 0 (after scaling and `centre`)",
        )
        .default("false"),
        // Added with the caps on reading.
        OptionSpec::int("max_input_bytes", "").optional().min(1.0),
        OptionSpec::int("max_input_vertices", "").optional().min(1.0),
        OptionSpec::int("max_input_faces", "").optional().min(1.0),
    ];
    const SURFACES: &[&str] = &["bump", "saddle", "waves", "flat"];
    const DOMAINS: &[&str] = &["disk", "rectangle"];
    const CONNECTIVITIES: &[&str] = &["regular", "irregular", "quad_split", "quad"];

    const HAND_WRITTEN_PATCH: &[OptionSpec] = &[
        OptionSpec::one_of("surface", SURFACES, "Height field z = h(x, y)").default("\"bump\""),
        OptionSpec::float("amplitude", "Height of the bump / waves (model units)").default("9.0"),
        OptionSpec::float("width", "Bump width: z = amplitude·exp(−(x²+y²)/width²)")
            .default("16.0")
            .min(1e-9),
        OptionSpec::float("curvature", "Saddle: z = curvature/2·(x² − y²)").default("0.02"),
        OptionSpec::float("wavelength", "Waves: z = amplitude·sin(x/λ)·cos(y/λ)")
            .default("8.0")
            .min(1e-9),
        OptionSpec::one_of("domain", DOMAINS, "Parameter domain; its boundary lifted is ∂Φ")
            .default("\"disk\""),
        OptionSpec::float("size", "Disk radius, or rectangle half-width in x (model units)")
            .default("24.0")
            .min(1e-9),
        OptionSpec::float("aspect", "Rectangle half-height / half-width").default("1.0").min(1e-3),
        OptionSpec::one_of(
            "connectivity",
            CONNECTIVITIES,
            "regular: valence 6 (hex disk); irregular: random flips, valence 4–8; quad_split: quads split by alternating diagonals, valence 4/8 (Fig. 10); quad: the same grid as quads (output `polygons`, for cp.almost_rhombic; `mesh` is its quad_split)",
        )
        .default("\"regular\""),
        OptionSpec::int(
            "resolution",
            "Edges per `size`: hex-disk rings, or grid cells per half-width",
        )
        .default("8")
        .min(1.0)
        .max(2000.0),
        OptionSpec::float(
            "perturbation",
            "Random vertex displacement, as a fraction of the edge length",
        )
        .default("0.0")
        .min(0.0)
        .max(1.0),
        OptionSpec::int("seed", "Seed for flips and perturbation (deterministic)")
            .default("1")
            .min(0.0),
        OptionSpec::bool("write_obj", "Also write the starting mesh as `patch.obj`")
            .default("false"),
    ];

    /// The derive reproduces the hand-written option lists exactly (names, types,
    /// defaults, bounds, input files; docs may have changed since), so configs are unchanged.
    #[test]
    fn derived_options_equal_the_hand_written_ones() {
        assert_eq!(
            cpmesh_pipeline::without_docs(LoadOptions::SPECS),
            cpmesh_pipeline::without_docs(HAND_WRITTEN_LOAD)
        );
        assert_eq!(
            cpmesh_pipeline::without_docs(PatchOptions::SPECS),
            cpmesh_pipeline::without_docs(HAND_WRITTEN_PATCH)
        );
        cpmesh_pipeline::check_stage_options::<LoadOptions>().unwrap();
        // The caps' docs state the library's defaults: one definition, checked here.
        let d = ReadLimits::default();
        for (name, value) in [
            ("max_input_bytes", d.max_bytes),
            ("max_input_vertices", d.max_vertices),
            ("max_input_faces", d.max_faces),
        ] {
            let spec = LoadOptions::SPECS.iter().find(|s| s.name == name).unwrap();
            assert!(
                spec.doc.contains(&format!("unset: {value}")),
                "{name}: {}",
                spec.doc
            );
        }
        cpmesh_pipeline::check_stage_options::<PatchOptions>().unwrap();
    }

    /// The face count is what `make_patch` builds, and above the cap `check` refuses the
    /// patch (the documented maximum resolution on a disk makes 24 million faces).
    #[test]
    fn patch_face_count_is_exact_and_capped() {
        for (domain, connectivity) in [
            ("disk", "regular"),
            ("disk", "quad_split"),
            ("rectangle", "irregular"),
            ("rectangle", "quad"),
        ] {
            let mut o = opts(domain, connectivity);
            o.aspect = 0.6;
            assert_eq!(
                patch_face_count(&o),
                make_patch(&o).0.n_faces() as f64,
                "{domain} {connectivity}"
            );
        }
        let mut t = cpmesh_pipeline::defaults_table(PatchOptions::SPECS).unwrap();
        t.insert("resolution".into(), 2000.into());
        let issues = MeshPatch.validate(&t);
        assert_eq!(issues.len(), 1);
        assert!(
            issues[0].message.contains("makes 24000000 faces"),
            "{}",
            issues[0].message
        );
        t.insert("resolution".into(), 800.into());
        assert!(MeshPatch.validate(&t).is_empty());
    }

    fn opts(domain: &str, connectivity: &str) -> PatchOptions {
        PatchOptions {
            surface: "bump".into(),
            amplitude: 9.0,
            width: 16.0,
            curvature: 0.02,
            wavelength: 8.0,
            domain: domain.into(),
            size: 24.0,
            aspect: 1.0,
            connectivity: connectivity.into(),
            resolution: 4,
            perturbation: 0.0,
            seed: 1,
            write_obj: false,
        }
    }

    fn valences(m: &TriMesh) -> Vec<usize> {
        let t = m.topology().unwrap();
        (0..m.n_vertices())
            .filter(|&v| !t.is_boundary_vertex(v))
            .map(|v| t.valence(v))
            .collect()
    }

    #[test]
    fn regular_disk_is_valence_six_on_the_surface() {
        let (m, f) = make_patch(&opts("disk", "regular"));
        assert_eq!(m.n_faces(), 6 * 16);
        assert!(valences(&m).iter().all(|&v| v == 6));
        // Unperturbed points lie on the graph exactly (z computed from x, y).
        for p in &m.positions {
            assert!((p.z - f.height(p.x, p.y)).abs() < 1e-12);
        }
    }

    #[test]
    fn quad_split_has_valences_four_and_eight() {
        for domain in ["disk", "rectangle"] {
            let (m, _) = make_patch(&opts(domain, "quad_split"));
            let v = valences(&m);
            assert!(v.iter().all(|&x| x == 4 || x == 8), "{domain}: {v:?}");
            assert!(v.contains(&4) && v.contains(&8));
            // Boundary vertices lie on ∂Φ: the disk mapping keeps |p| = radius.
            let t = m.topology().unwrap();
            for l in t.boundary_loops() {
                for &b in l {
                    let p = m.positions[b as usize];
                    let on = if domain == "disk" {
                        ((p.x * p.x + p.y * p.y).sqrt() - 24.0).abs() < 1e-9
                    } else {
                        (p.x.abs() - 24.0).abs() < 1e-9 || (p.y.abs() - 24.0).abs() < 1e-9
                    };
                    assert!(
                        on,
                        "{domain}: boundary vertex {p} is off the domain boundary"
                    );
                }
            }
        }
    }

    /// A `quad` patch: the quad_split triangles, and quads whose two triangles are the
    /// ones quad_split makes of that cell (so both outputs share vertices and Φ).
    #[test]
    fn quad_patch_is_the_quad_split_grid_as_quads() {
        for domain in ["disk", "rectangle"] {
            let (m, _) = make_patch(&opts(domain, "quad"));
            let (split, _) = make_patch(&opts(domain, "quad_split"));
            assert_eq!(m, split, "{domain}");
            let quads = patch_quads(&opts(domain, "quad")).unwrap();
            assert_eq!(quads.len(), 64, "{domain}: 8 × 8 cells");
            assert_eq!(2 * quads.len(), m.n_faces());
            for (c, q) in quads.iter().enumerate() {
                for t in [m.triangles[2 * c], m.triangles[2 * c + 1]] {
                    assert!(t.iter().all(|v| q.contains(v)), "{domain}: {t:?} ⊄ {q:?}");
                }
            }
            assert!(patch_quads(&opts(domain, "quad_split")).is_none());
        }
    }

    #[test]
    fn irregular_varies_valence_and_is_deterministic() {
        let (a, _) = make_patch(&opts("disk", "irregular"));
        let (b, _) = make_patch(&opts("disk", "irregular"));
        assert_eq!(a, b);
        let v = valences(&a);
        assert!(v.iter().any(|&x| x != 6));
    }

    fn run_load(dir: &Path, options: &str) -> Result<cpmesh_pipeline::RunReport, String> {
        let mut r = Registry::new();
        register(&mut r);
        let cfg = dir.join("p.toml");
        std::fs::write(
            &cfg,
            format!("[project]\nunits = \"mm\"\noutput = \"out\"\n[[stage]]\nrun = \"mesh.load\"\nid = \"load\"\noptions = {{ {options} }}\n"),
        )
        .unwrap();
        let resolved = cpmesh_pipeline::Pipeline::parse_file(&cfg)
            .map_err(|d| d.to_string())?
            .resolve(&r)
            .map_err(|d| d.to_string())?;
        let opts = cpmesh_pipeline::RunOptions {
            quiet: true,
            ..Default::default()
        };
        cpmesh_pipeline::run(&resolved, &opts).map_err(|e| e.to_string())
    }

    const QUAD: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

    #[test]
    fn load_counts_and_refuses_polygons_unless_asked() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("tri.obj"),
            format!("{QUAD}f 1 2 3\nf 1 3 4\n"),
        )
        .unwrap();
        std::fs::write(dir.path().join("quad.obj"), format!("{QUAD}f 1 2 3 4\n")).unwrap();
        let rep = run_load(dir.path(), "path = \"tri.obj\"").unwrap();
        assert_eq!(rep.metric("load", "faces"), Some(&serde_json::json!(2)));
        assert_eq!(rep.metric("load", "vertices"), Some(&serde_json::json!(4)));

        let err = run_load(dir.path(), "path = \"quad.obj\"").unwrap_err();
        assert!(err.contains("quad.obj: has 1 non-triangle faces"), "{err}");
        // No absolute path in the message: it ends up in logs compared across machines.
        assert!(!err.contains(&dir.path().display().to_string()), "{err}");
        let rep = run_load(dir.path(), "path = \"quad.obj\", triangulate = true").unwrap();
        assert_eq!(rep.metric("load", "faces"), Some(&serde_json::json!(2)));
        // keep_polygons: the quad is accepted and kept (one polygon face), `mesh` has its
        // two fan triangles.
        let rep = run_load(dir.path(), "path = \"quad.obj\", keep_polygons = true").unwrap();
        assert_eq!(rep.metric("load", "faces"), Some(&serde_json::json!(2)));
        assert_eq!(
            rep.metric("load", "polygon_faces"),
            Some(&serde_json::json!(1))
        );

        let rep = run_load(
            dir.path(),
            "path = \"quad.obj\", triangulate = true, reference = \"tri.obj\"",
        )
        .unwrap();
        assert_eq!(rep.metric("load", "faces"), Some(&serde_json::json!(2)));
    }

    /// A file in metres loaded into a mm project (the default) with scale 2: every
    /// coordinate × 2000, so the unit square's diagonal becomes 2000·√2.
    #[test]
    fn load_converts_the_file_unit_and_scale() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("tri.obj"),
            format!("{QUAD}f 1 2 3\nf 1 3 4\n"),
        )
        .unwrap();
        let rep = run_load(
            dir.path(),
            "path = \"tri.obj\", file_units = \"m\", scale = 2.0",
        )
        .unwrap();
        let f = |k: &str| rep.metric("load", k).and_then(|v| v.as_f64()).unwrap();
        assert_eq!(f("scale_to_model_units"), 2000.0);
        // One rounding in the product and one in the length: 1e-12 relative.
        let d = 2000.0 * 2f64.sqrt();
        assert!((f("bounding_box_diagonal") - d).abs() <= 1e-12 * d);
        let err = run_load(dir.path(), "path = \"tri.obj\", file_units = \"furlong\"").unwrap_err();
        assert!(
            err.contains("p.toml:7:44") && err.contains("furlong") && err.contains("ft"),
            "{err}"
        );
    }

    /// A 4 x 2 x 1 box (in file units: mm) fitted to 20 m along its largest extent,
    /// centred, base at z = 0: every coordinate × 5 in metres (20 m / 4 mm = 5000 mm
    /// per mm, i.e. 5 m per file mm), the box then spans x ∈ [−10, 10], y ∈ [−5, 5],
    /// z ∈ [0, 5]. A named axis fits that extent instead.
    #[test]
    fn load_fits_centres_and_grounds_the_mesh() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("box.obj"),
            "v 10 10 10\nv 14 10 10\nv 14 12 11\nv 10 12 11\nf 1 2 3\nf 1 3 4\n",
        )
        .unwrap();
        let mut r = Registry::new();
        register(&mut r);
        let cfg = dir.path().join("p.toml");
        let run = |options: &str| {
            std::fs::write(
                &cfg,
                format!("[project]\nunits = \"m\"\noutput = \"out\"\n[[stage]]\nrun = \"mesh.load\"\nid = \"load\"\noptions = {{ path = \"box.obj\", file_units = \"mm\", {options} }}\n"),
            )
            .unwrap();
            let resolved = cpmesh_pipeline::Pipeline::parse_file(&cfg)
                .map_err(|d| d.to_string())?
                .resolve(&r)
                .map_err(|d| d.to_string())?;
            let opts = cpmesh_pipeline::RunOptions {
                quiet: true,
                ..Default::default()
            };
            cpmesh_pipeline::run(&resolved, &opts).map_err(|e| e.to_string())
        };
        let v3 = |rep: &cpmesh_pipeline::RunReport, k: &str| -> Vec<f64> {
            let a = rep.metric("load", k).unwrap().as_array().unwrap().clone();
            a.iter().map(|x| x.as_f64().unwrap()).collect()
        };
        // Products of exact binary fractions by 5: exact up to one rounding, 1e-12.
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        let rep = run("fit = \"20 m\", centre = true, base_to_zero = true").unwrap();
        assert!(close(&v3(&rep, "file_extents"), &[4.0, 2.0, 1.0]));
        assert!(close(&v3(&rep, "extents"), &[20.0, 10.0, 5.0]));
        assert!(close(&v3(&rep, "bounding_box_min"), &[-10.0, -5.0, 0.0]));
        // "20000 mm" is the same length; fit along y makes y 20 m (factor 10).
        let rep = run("fit = \"20000 mm\", fit_axis = \"y\"").unwrap();
        assert!(close(&v3(&rep, "extents"), &[40.0, 20.0, 10.0]));
        assert!(close(&v3(&rep, "bounding_box_min"), &[100.0, 100.0, 100.0]));
        // Without a placement the file's mm become metres / 1000 and stay where they are.
        let rep = run("scale = 1.0").unwrap();
        assert!(close(&v3(&rep, "bounding_box_min"), &[0.01, 0.01, 0.01]));
        // The 1 mm of z made 2 m.
        let rep = run("fit = \"2 m\", fit_axis = \"z\"").unwrap();
        assert!(close(&v3(&rep, "extents"), &[8.0, 4.0, 2.0]));
        // Scale and fit together are refused, and so is a negative fit.
        let err = run("fit = \"2 m\", scale = 3.0").unwrap_err();
        assert!(err.contains("keep one"), "{err}");
        let err = run("fit = \"-2 m\"").unwrap_err();
        assert!(err.contains("fit"), "{err}");
    }
}
