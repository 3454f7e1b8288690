//! `cpmesh remesh` and `cpmesh remesh-table`, and the remesh step of `cpmesh optimize --remesh`.

use crate::INEXACT_EXIT_CODE;
use anyhow::{Context, Result, bail};
use cpmesh_mesh::{PolyMesh, TriMesh, read_mesh, write_mesh};
use cpmesh_remesh::{RemeshOptions, RemeshReport, Target, distances, remesh, triangles_of};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The sizing and curve choices shared by `remesh` and `optimize --remesh`.
#[derive(clap::Args, Clone, Debug)]
pub struct RemeshChoices {
    /// Target face count (default: the input's face count, more when ∂Φ has corners or a closed Φ is coarse: edges at most 2.5 % of the diagonal, on a closed Φ at most four times the input's faces).
    #[arg(long)]
    pub faces: Option<usize>,
    /// Target edge length everywhere (model units).
    #[arg(long, value_parser = crate::option_flags::finite_number)]
    pub edge_length: Option<f64>,
    /// Circle diameters asked for, MIN,MAX: edge lengths √3·d graded by --grading.
    #[arg(long)]
    pub circle_diameters: Option<String>,
    /// How a circle-diameter range is graded: curvature (short edges where Φ bends) or
    /// boundary (short edges at ∂Φ).
    #[arg(long, default_value = "curvature")]
    pub grading: String,
    /// Keep crease edges whose faces meet at more than this dihedral angle (degrees);
    /// the default is the remesher's own (`RemeshOptions::default()`), 0 turns creases off.
    #[arg(long, default_value_t = default_feature_angle(), value_parser = crate::option_flags::finite_number)]
    pub feature_angle: f64,
    /// Boundary (and crease) points turning by more than this (degrees) stay fixed.
    #[arg(long, default_value_t = 60.0, value_parser = crate::option_flags::finite_number)]
    pub corner_angle: f64,
    /// Extra Lloyd relaxation steps (default: 0 for genus 0, 10 for genus ≥ 1).
    #[arg(long)]
    pub lloyd_iterations: Option<usize>,
    /// Refuse a target whose output is estimated above this many faces (checked before
    /// any work; about 1.4 kB of memory per face).
    #[arg(long, default_value_t = cpmesh_remesh::DEFAULT_MAX_FACES)]
    pub max_faces: usize,
    /// How the output is made: auto (a lattice fitted to Φ's conformal modulus where Φ is
    /// an annulus, a tube: both its loops can then stay on ∂Φ; isotropic elsewhere),
    /// isotropic, or annulus (the lattice or an error).
    #[arg(long, default_value = "auto", value_parser = clap::builder::PossibleValuesParser::new(cpmesh_remesh::Strategy::NAMES))]
    pub strategy: String,
}

impl Default for RemeshChoices {
    /// The command line's defaults.
    fn default() -> Self {
        RemeshChoices {
            faces: None,
            edge_length: None,
            circle_diameters: None,
            grading: "curvature".into(),
            feature_angle: default_feature_angle(),
            corner_angle: RemeshOptions::default().corner_angle_deg,
            lloyd_iterations: None,
            max_faces: cpmesh_remesh::DEFAULT_MAX_FACES,
            strategy: cpmesh_remesh::Strategy::NAMES[0].into(),
        }
    }
}

/// The remesher's default feature angle (degrees), 0 if it keeps no creases.
fn default_feature_angle() -> f64 {
    RemeshOptions::default().feature_angle_deg.unwrap_or(0.0)
}

impl RemeshChoices {
    pub fn options(&self) -> Result<RemeshOptions> {
        let diameters = match &self.circle_diameters {
            None => None,
            Some(s) => {
                let v: Vec<f64> = s
                    .split(',')
                    .map(crate::option_flags::finite_number)
                    .collect::<Result<_, _>>()
                    .map_err(anyhow::Error::msg)
                    .with_context(|| format!("--circle-diameters {s:?}: expected MIN,MAX"))?;
                let [lo, hi] = v[..] else {
                    bail!("--circle-diameters {s:?}: expected two numbers MIN,MAX");
                };
                Some([lo, hi])
            }
        };
        let target = Target::from_choices(self.faces, self.edge_length, diameters, &self.grading)?;
        Ok(RemeshOptions {
            target,
            // 0: no creases.
            feature_angle_deg: (self.feature_angle != 0.0).then_some(self.feature_angle),
            corner_angle_deg: self.corner_angle,
            lloyd_iterations: self.lloyd_iterations,
            max_faces: self.max_faces,
            strategy: cpmesh_remesh::Strategy::from_name(&self.strategy)?,
            ..RemeshOptions::default()
        })
    }
}

#[derive(clap::Args)]
pub struct RemeshArgs {
    /// Input mesh (.obj .off .ply .stl, optionally .gz); it is also Φ, the surface the
    /// output stays on.
    pub input: PathBuf,
    /// Output mesh (format from the extension).
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub choices: RemeshChoices,
    #[command(flatten)]
    pub limits: crate::option_flags::InputLimits,
    /// Fan-split polygon faces into triangles first (from each polygon's first vertex;
    /// exact for convex polygons) instead of refusing them.
    #[arg(long)]
    pub triangulate: bool,
    /// Print one JSON object (the report and the distances) instead of the summary.
    #[arg(long)]
    pub json: bool,
}

/// `path: extents 12.5 x 8 x 3.25 (the file's units)`: what a wrong unit or scale shows
/// at a glance before a long solve. The command line does no unit conversion, so the
/// numbers are the file's.
pub(crate) fn extents_line(path: &Path, positions: &[glam::DVec3]) -> String {
    let (lo, hi) = positions.iter().fold(
        (
            glam::DVec3::splat(f64::INFINITY),
            glam::DVec3::splat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let n = |x: f64| cpmesh_pipeline::units::significant(x, 4);
    let d = hi - lo;
    format!(
        "{}: extents {} x {} x {} (the file's units), lowest corner ({}, {}, {})",
        path.display(),
        n(d.x),
        n(d.y),
        n(d.z),
        n(lo.x),
        n(lo.y),
        n(lo.z)
    )
}

/// Reads a mesh for remeshing: triangles, or polygons with `triangulate`.
fn read_triangles(
    path: &Path,
    triangulate: bool,
    limits: &cpmesh_mesh::ReadLimits,
) -> Result<TriMesh> {
    let loaded = cpmesh_mesh::read_mesh_for_remeshing_limited(path, limits)
        .with_context(|| format!("reading {}", path.display()))?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    if triangulate {
        return Ok(loaded.mesh.triangulate_fan());
    }
    // Name the polygon as the file numbers its faces (OBJ from 1).
    let first = cpmesh_mesh::MeshFormat::from_path(path).map_or(0, |(f, _)| f.first_index());
    triangles_of(&loaded.mesh)
        .map_err(|e| match e {
            cpmesh_remesh::RemeshError::NotTriangles { face, n } => {
                cpmesh_remesh::RemeshError::NotTriangles {
                    face: face + first as usize,
                    n,
                }
            }
            e => e,
        })
        .with_context(|| format!("{}", path.display()))
}

pub fn run(a: RemeshArgs) -> Result<ExitCode> {
    let options = a.choices.options()?;
    // Refuse an output format we cannot write before doing the work.
    cpmesh_mesh::MeshFormat::from_path(&a.output)?;
    let input = read_triangles(&a.input, a.triangulate, &a.limits.limits())?;
    if !a.json {
        eprintln!("{}", extents_line(&a.input, &input.positions));
    }
    let out =
        remesh(&input, &options).with_context(|| format!("remeshing {}", a.input.display()))?;
    let d = distances(&out.mesh, &input)?;
    write_mesh(&a.output, &PolyMesh::from(out.mesh.clone()))
        .with_context(|| format!("writing {}", a.output.display()))?;
    if a.json {
        println!(
            "{}",
            serde_json::json!({ "output": a.output.display().to_string(), "report": out.report, "distances": d })
        );
    } else {
        print_report(&out.report, &d);
        println!("written: {}", a.output.display());
    }
    warn_below_the_bar(&out.report);
    if out.report.quality.is_degenerate() {
        eprintln!(
            "error: the remesh is degenerate (a face below {}°): the CP solver cannot start from it; it is in {} to look at; exit code {INEXACT_EXIT_CODE} (another --faces or --edge-length may avoid it)",
            cpmesh_mesh::DEGENERATE_ANGLE_DEG,
            a.output.display()
        );
        return Ok(ExitCode::from(INEXACT_EXIT_CODE));
    }
    Ok(ExitCode::SUCCESS)
}

/// A warning on stderr when the remesh misses the start quality the CP solver needs.
fn warn_below_the_bar(r: &RemeshReport) {
    if let Some(miss) = r.quality.start_bar_miss() {
        eprintln!(
            "warning: the remesh misses the CP solver's start quality: {miss} (a target edge longer than a thin part of Φ is wide, or faces pinned by curves, corners or tiny boundary loops: a shorter --edge-length, more --faces or `--feature-angle 0` may lift it)"
        );
    }
}

/// Says why the default target asked for more faces than the input has.
fn refinement_note(r: &RemeshReport) -> Option<String> {
    let corners = r.faces_for_corners.map(|n| {
        format!(
            "note: ∂Φ has corners: about {n} faces asked for instead of the input's {} (edges at most {} % of the diagonal: with the corners pinned the exact mesh leaves Φ less the finer it is, and sliding past them a boundary edge cuts each by about 0.6 of an edge); a face count asked for is used as it is",
            r.input.faces,
            100.0 * cpmesh_remesh::CORNER_EDGE_FRACTION
        )
    });
    let coarse = r.faces_for_coarse.map(|n| {
        format!(
            "note: Φ is closed and coarse: about {n} faces asked for instead of the input's {} (edges at most {} % of the diagonal, at most {}× the input's faces: an exact CP mesh follows Φ as closely as its edges are short); a face count asked for is used as it is",
            r.input.faces,
            100.0 * cpmesh_remesh::COARSE_CLOSED_EDGE_FRACTION,
            cpmesh_remesh::COARSE_CLOSED_MAX_FACTOR
        )
    });
    corners.or(coarse)
}

/// The annulus step's line: Φ's modulus, the isotropic remesh's mismatch, and the
/// lattice's (or why the isotropic remesh was kept).
pub(crate) fn annulus_line(r: &RemeshReport) -> Option<String> {
    let a = r.annulus.as_ref()?;
    let before = format!(
        "annulus modulus (height / circumference): Φ {:.4}; an isotropic remesh {:.4} (mismatch {:+.2} %)",
        a.modulus_phi,
        a.isotropic_modulus,
        100.0 * a.isotropic_mismatch
    );
    Some(if a.lattice {
        format!(
            "{before}, the lattice of {} segments × {} rings {:.4} (mismatch {:+.3} %, edges spread {:.2}×): the output",
            a.segments,
            a.rings,
            a.lattice_modulus,
            100.0 * a.lattice_mismatch,
            a.edge_spread
        )
    } else {
        format!(
            "{before}: kept, no lattice ({})",
            a.reason.as_deref().unwrap_or("")
        )
    })
}

fn print_report(r: &RemeshReport, d: &cpmesh_remesh::Distances) {
    let q = &r.quality;
    if let Some(note) = refinement_note(r) {
        println!("{note}");
    }
    if let Some(line) = annulus_line(r) {
        println!("{line}");
    }
    println!(
        "remeshed: {} → {} vertices, {} → {} faces; χ {} → {}, boundary loops {} → {}",
        r.input.vertices,
        r.output.vertices,
        r.input.faces,
        r.output.faces,
        r.input.euler_characteristic,
        r.output.euler_characteristic,
        r.input.boundary_loops,
        r.output.boundary_loops
    );
    println!(
        "kept: {} curves (boundary pieces and creases), {} corners, {} tips (horns, spikes)",
        r.curves, r.corners, r.tips
    );
    println!(
        "angles: smallest {:.1}°, {:.2} % of faces ≥ 30°, {} below 15°, {} turned over against Φ; valence 6: {:.0} % of interior vertices ({}–{})",
        q.min_angle_deg,
        100.0 * q.share_min_angle_30,
        q.faces_below_15,
        q.folded_faces,
        100.0 * q.share_valence_6,
        q.valence_range[0],
        q.valence_range[1]
    );
    println!(
        "circle diameters: asked {:.4}–{:.4}, reached {:.4} (5 % {:.4}, median {:.4}, 95 % {:.4}) – {:.4}",
        r.target_circle_diameter[0],
        r.target_circle_diameter[1],
        q.incircle_diameter[0],
        q.incircle_diameter[1],
        q.incircle_diameter[2],
        q.incircle_diameter[3],
        q.incircle_diameter[4]
    );
    println!(
        "distance (/ diagonal {:.4}): output → Φ {:.2e}, Φ → output {:.2e}, boundary → ∂Φ {:.2e}",
        d.diagonal, d.mesh_to_phi, d.phi_to_mesh, d.boundary_drift
    );
    let s = &r.seconds;
    println!(
        "time: setup {:.3}s split {:.3}s collapse {:.3}s flip {:.3}s relax {:.3}s improve {:.3}s finish {:.3}s total {:.3}s",
        s.setup, s.split, s.collapse, s.flip, s.relax, s.improve, s.finish, s.total
    );
}

/// The remesh step of `cpmesh optimize --remesh`: the mesh to optimize (Φ stays the input).
pub fn remesh_for_optimize(
    mesh: &TriMesh,
    choices: &RemeshChoices,
    verbose: bool,
) -> Result<(TriMesh, RemeshReport)> {
    let out = remesh(mesh, &choices.options()?).context("remeshing the input")?;
    if verbose {
        let q = &out.report.quality;
        eprintln!(
            "remeshed: {} → {} faces, smallest angle {:.1}°, {:.2} % ≥ 30°, valence 6 {:.0} %, {:.2}s",
            out.report.input.faces,
            out.report.output.faces,
            q.min_angle_deg,
            100.0 * q.share_min_angle_30,
            100.0 * q.share_valence_6,
            out.report.seconds.total
        );
        if let Some(note) = refinement_note(&out.report) {
            eprintln!("{note}");
        }
        if let Some(line) = annulus_line(&out.report) {
            eprintln!("{line}");
        }
    }
    if verbose {
        warn_below_the_bar(&out.report);
    }
    Ok((out.mesh, out.report))
}

#[derive(clap::Args)]
pub struct TableArgs {
    /// Folder of meshes (every .obj .off .ply .stl, optionally .gz, in name order).
    pub dir: PathBuf,
    /// Extra options passed to both `cpmesh optimize` runs (e.g. "--corners slide").
    #[arg(long, default_value = "", allow_hyphen_values = true)]
    pub optimize_options: String,
    /// Remesh at this multiple of the default face count (`--remesh-faces` of the
    /// remeshed run): the same meshes at other resolutions, to see how robust a result is.
    #[arg(long, value_name = "NUMBER")]
    pub faces_factor: Option<f64>,
    /// The boundaries table instead (remeshed runs only): exact and success, drift of the
    /// kept loops from ∂Φ, coverage of Φ overall and per loop of ∂Φ beside the start's,
    /// smallest angle and knife-edge faces, what failed.
    #[arg(long)]
    pub boundaries: bool,
    /// Add the building shapes made in code to the folder's meshes: an open tube (height 3
    /// × radius), a hyperbolic paraboloid roof over 20 × 12 m and a CFD-like tube (radius
    /// 0.1, height 0.2, 28 800 faces).
    #[arg(long)]
    pub building_shapes: bool,
    /// Only the meshes whose file name contains one of these (comma-separated, e.g.
    /// "patch,hypar"): a few rows of a table without rerunning all of it.
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub only: Vec<String>,
}

struct Run {
    /// The summary `cpmesh optimize --json` printed.
    json: Option<serde_json::Value>,
    delta_bp: Option<f64>,
    iterations: Option<u64>,
    seconds: f64,
    d: Option<cpmesh_remesh::Distances>,
    exact: bool,
    notes: Vec<String>,
}

fn class_of(t: &cpmesh_remesh::TopologySummary) -> String {
    match (t.genus, t.boundary_loops) {
        (Some(0), 0) => "sphere".into(),
        (Some(0), 1) => "disk".into(),
        (Some(0), 2) => "cylinder".into(),
        (Some(0), k) => format!("{k} boundaries"),
        (Some(g), 0) => format!("genus {g}"),
        (Some(g), k) => format!("genus {g}, {k} boundaries"),
        (None, _) => format!("{} components", t.components),
    }
}

/// One `cpmesh optimize` run in its own process, as a user runs it.
fn optimize_once(
    input: &Path,
    phi: &TriMesh,
    remeshed: bool,
    extra: &str,
    dir: &Path,
) -> Result<Run> {
    let out = dir.join(format!(
        "{}{}.obj",
        input
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        if remeshed { "-remeshed" } else { "" }
    ));
    let mut cmd = std::process::Command::new(std::env::current_exe()?);
    cmd.arg("optimize")
        .arg(input)
        .arg("-o")
        .arg(&out)
        .arg("--json")
        .arg("--quiet");
    if remeshed {
        cmd.arg("--remesh");
    }
    cmd.args(extra.split_whitespace());
    let t = std::time::Instant::now();
    let output = cmd.output()?;
    let seconds = t.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&output.stdout);
    let json: Option<serde_json::Value> = stdout
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok());
    let Some(j) = json else {
        let err = String::from_utf8_lossy(&output.stderr);
        return Ok(Run {
            json: None,
            delta_bp: None,
            iterations: None,
            seconds,
            d: None,
            exact: false,
            notes: vec![err.lines().last().unwrap_or("no output").to_string()],
        });
    };
    let d = read_mesh(&out)
        .ok()
        .and_then(|l| TriMesh::try_from(l.mesh).ok())
        .and_then(|m| distances(&m, phi).ok());
    Ok(Run {
        json: Some(j.clone()),
        delta_bp: j["delta_bp"].as_f64(),
        iterations: j["iterations"].as_u64(),
        seconds: j["seconds"].as_f64().unwrap_or(seconds),
        d,
        exact: j["converged"].as_bool().unwrap_or(false),
        notes: j["notes"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|n| n.as_str().map(String::from))
                    .collect()
            })
            .unwrap_or_default(),
    })
}

fn cell(r: &Run) -> String {
    let d = |x: Option<f64>| x.map_or("–".into(), |v| format!("{v:.1e}"));
    let (dout, din, drift) = match &r.d {
        Some(d) => (
            format!("{:.2} %", 100.0 * d.mesh_to_phi),
            format!("{:.2} %", 100.0 * d.phi_to_mesh),
            format!("{:.1e}", d.boundary_drift),
        ),
        None => ("–".into(), "–".into(), "–".into()),
    };
    format!(
        "{}{} | {} | {:.2} | {dout} | {din} | {drift}",
        d(r.delta_bp),
        if r.exact { " ✓" } else { "" },
        r.iterations.map_or("–".into(), |i| i.to_string()),
        r.seconds
    )
}

/// `cpmesh remesh-table DIR`: the table of as-given vs remeshed optimization (docs/notes/remeshing.md).
pub fn table(a: TableArgs) -> Result<ExitCode> {
    if let Some(k) = a.faces_factor
        && !(k.is_finite() && k > 0.0)
    {
        anyhow::bail!("--faces-factor must be a positive number, got {k}");
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(&a.dir)
        .with_context(|| format!("reading {}", a.dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| cpmesh_mesh::MeshFormat::from_path(p).is_ok())
        .collect();
    files.sort();
    let tmp = std::env::temp_dir().join(format!("cpmesh-remesh-table-{}", std::process::id()));
    std::fs::create_dir_all(&tmp)?;
    if a.building_shapes {
        files.extend(write_building_shapes(&tmp)?);
    }
    if !a.only.is_empty() {
        files.retain(|f| {
            let name = f.file_name().map(|n| n.to_string_lossy().into_owned());
            name.is_some_and(|n| a.only.iter().any(|o| n.contains(o.as_str())))
        });
        if files.is_empty() {
            let _ = std::fs::remove_dir_all(&tmp);
            anyhow::bail!(
                "--only {}: no mesh of {} has such a name",
                a.only.join(","),
                a.dir.display()
            );
        }
    }
    if a.boundaries {
        let r = boundaries_table(&a, &files, &tmp);
        let _ = std::fs::remove_dir_all(&tmp);
        return r;
    }
    println!(
        "| mesh | class | V | F | as given: δ_bp | it | s | out→Φ | Φ→out | drift | remeshed: δ_bp | it | s | out→Φ | Φ→out | drift | remeshed F, min angle, ≥30° |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut notes = Vec::new();
    for f in &files {
        let name = f
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let phi = match read_triangles(f, true, &cpmesh_mesh::ReadLimits::default()) {
            Ok(m) => m,
            Err(e) => {
                println!("| {name} | unreadable: {e:#} |");
                continue;
            }
        };
        let (class, mut rm) = match phi.topology() {
            Ok(t) => (
                class_of(&cpmesh_remesh::TopologySummary::of(&t)),
                remesh(&phi, &RemeshOptions::default()).ok(),
            ),
            Err(e) => (format!("invalid: {e}"), None),
        };
        let mut remesh_options = a.optimize_options.clone();
        if let (Some(k), Some(r)) = (a.faces_factor, &rm) {
            let faces = ((k * r.report.output.faces as f64).round() as usize).max(1);
            remesh_options = format!("{remesh_options} --remesh-faces {faces}");
            let at = RemeshOptions {
                target: cpmesh_remesh::Target::Faces(faces),
                ..RemeshOptions::default()
            };
            rm = remesh(&phi, &at).ok();
        }
        // `optimize` takes triangles only: polygon meshes go in fan-split.
        let input = if read_mesh(f).is_ok_and(|l| !l.mesh.is_triangle_mesh()) {
            let p = tmp.join(format!("{name}.triangulated.obj"));
            write_mesh(&p, &PolyMesh::from(phi.clone()))?;
            p
        } else {
            f.clone()
        };
        let given = optimize_once(&input, &phi, false, &a.optimize_options, &tmp)?;
        let remeshed = optimize_once(&input, &phi, true, &remesh_options, &tmp)?;
        let rq = rm.map_or("remesh failed".into(), |r| {
            format!(
                "{}, {:.1}°, {:.1} %",
                r.report.output.faces,
                r.report.quality.min_angle_deg,
                100.0 * r.report.quality.share_min_angle_30
            )
        });
        println!(
            "| {name} | {class} | {} | {} | {} | {} | {rq} |",
            phi.positions.len(),
            phi.triangles.len(),
            cell(&given),
            cell(&remeshed)
        );
        if !remeshed.exact {
            for n in &remeshed.notes {
                notes.push(format!("{name} (remeshed): {n}"));
            }
        }
    }
    for n in notes {
        println!("\n- {n}");
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(ExitCode::SUCCESS)
}

/// The building shapes of `--building-shapes` as OBJ files in `dir`: the tube and the
/// roof of the boundaries tests (crates/cli/tests/boundaries_cli.rs), and the CFD-like
/// tube of the annulus tests (crates/cli/tests/annulus_cli.rs; here at its full 28 800
/// faces).
fn write_building_shapes(dir: &Path) -> Result<Vec<PathBuf>> {
    use cpmesh_surface::building::{hypar_roof, open_tube};
    let shapes = [
        ("tube-r1-h3.obj", open_tube(1.0, 3.0, 48, 28)),
        ("hypar-roof-20x12.obj", hypar_roof(10.0, 6.0, 2.0, 20, 12)),
        ("tube-cfd-r0.1-h0.2.obj", open_tube(0.1, 0.2, 120, 120)),
    ];
    let mut out = Vec::new();
    for (name, (positions, triangles)) in shapes {
        let p = dir.join(name);
        write_mesh(
            &p,
            &PolyMesh::from(TriMesh {
                positions,
                triangles,
            }),
        )?;
        out.push(p);
    }
    Ok(out)
}

/// `remesh-table --boundaries`: one row per mesh, remeshed and optimized with the
/// defaults (and `--optimize-options`).
fn boundaries_table(a: &TableArgs, files: &[PathBuf], tmp: &Path) -> Result<ExitCode> {
    println!(
        "| mesh | class | F | exact | success | it | s | kept-loop drift | Φ→result (start) | ∂Φ loops → result edge (start) | min angle | faces < 15° (start) | modulus mismatch | failed |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for f in files {
        let name = f
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let phi = match read_triangles(f, true, &cpmesh_mesh::ReadLimits::default()) {
            Ok(m) => m,
            Err(e) => {
                println!("| {name} | unreadable: {e:#} |");
                continue;
            }
        };
        let class = phi.topology().map_or_else(
            |e| format!("invalid: {e}"),
            |t| class_of(&cpmesh_remesh::TopologySummary::of(&t)),
        );
        let input = if read_mesh(f).is_ok_and(|l| !l.mesh.is_triangle_mesh()) {
            let p = tmp.join(format!("{name}.triangulated.obj"));
            write_mesh(&p, &PolyMesh::from(phi.clone()))?;
            p
        } else {
            f.clone()
        };
        let run = optimize_once(&input, &phi, true, &a.optimize_options, tmp)?;
        let Some(j) = &run.json else {
            println!("| {name} | {class} | failed: {} |", run.notes.join("; "));
            continue;
        };
        println!(
            "| {name} | {class} | {} |",
            boundaries_cells(j, run.seconds)
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The cells of a `--boundaries` row from one `cpmesh optimize --json` summary.
fn boundaries_cells(j: &serde_json::Value, seconds: f64) -> String {
    let c = &j["coverage"];
    let d = c["diagonal"].as_f64().unwrap_or(f64::NAN);
    let pct = |v: &serde_json::Value| {
        v.as_f64()
            .map_or("–".into(), |x| format!("{:.2} %", 100.0 * x / d))
    };
    let yes = |v: &serde_json::Value| {
        if v.as_bool() == Some(true) {
            "✓"
        } else {
            "✗"
        }
    };
    let kept = j["boundary_loop_kept"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    let drift = j["boundary_loop_drift"]
        .as_array()
        .map(|a| {
            let v: Vec<String> = a
                .iter()
                .zip(&kept)
                .map(|(x, k)| {
                    format!(
                        "{}{}",
                        pct(x),
                        if k.as_bool() == Some(true) {
                            ""
                        } else {
                            " free"
                        }
                    )
                })
                .collect();
            v.join(", ")
        })
        .unwrap_or_default();
    let loops = c["loop_kept"]
        .as_array()
        .map(|a| {
            let v: Vec<String> = (0..a.len())
                .map(|k| {
                    let field = if a[k].as_bool() == Some(true) {
                        "loop_to_boundary"
                    } else {
                        "loop_to_mesh"
                    };
                    format!(
                        "{} ({}){}",
                        pct(&c["result"][field][k]),
                        pct(&c["start"][field][k]),
                        if a[k].as_bool() == Some(true) {
                            ""
                        } else {
                            " free"
                        }
                    )
                })
                .collect();
            v.join(", ")
        })
        .unwrap_or_default();
    let failed: Vec<String> = j["obstructions"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|o| o["kind"].as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    // The annulus' modulus (the isotropic remesh's mismatch, then the lattice's where it
    // was made), or a quad's (four pinned corners), marked "q".
    let modulus = match j["modulus"]["mismatch"].as_f64() {
        Some(m) => match j["remesh"]["annulus"]["isotropic_mismatch"].as_f64() {
            Some(iso) if j["remesh"]["annulus"]["lattice"] == true => {
                format!("{iso:+.4} → {m:+.4} (lattice)")
            }
            _ => format!("{m:+.4}"),
        },
        None => j["corner_modulus"]["mismatch"]
            .as_f64()
            .map(|m| format!("{m:+.3} q"))
            .unwrap_or_else(|| "–".into()),
    };
    format!(
        "{} | {} | {} | {} | {:.2} | {drift} | {} ({}) | {loops} | {:.1}° | {} ({}) | {modulus} | {}",
        j["n_faces"],
        yes(&j["exact"]),
        yes(&j["success"]),
        j["iterations"],
        j["seconds"].as_f64().unwrap_or(seconds),
        pct(&c["result"]["phi_to_mesh"]),
        pct(&c["start"]["phi_to_mesh"]),
        j["min_angle_deg"].as_f64().unwrap_or(f64::NAN),
        c["knife_edge_faces"],
        c["start_knife_edge_faces"],
        failed.join(", ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feature_angle_defaults_to_the_library_and_zero_turns_it_off() {
        let lib = RemeshOptions::default().feature_angle_deg;
        assert!(lib.is_some());
        let o = RemeshChoices::default().options().unwrap();
        assert_eq!(o.feature_angle_deg, lib);
        let off = RemeshChoices {
            feature_angle: 0.0,
            ..RemeshChoices::default()
        };
        assert_eq!(off.options().unwrap().feature_angle_deg, None);
    }
}
