//! `cpmesh optimize`.

use anyhow::{Context, Result, bail};
use cpmesh_cp::{CpOptions, CpResult};
use cpmesh_lsq::IterationRecord;
use cpmesh_mesh::{MeshFormat, PolyMesh, TriMesh, write_mesh};
use cpmesh_surface::{MeshSurface, ReferenceSurface, demo};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use cpmesh_pipeline::{Stage, StageOptions, defaults_table, toml};
use cpmesh_plugin_cp::{CpOptimize, cp_options};

use crate::option_flags;

#[derive(clap::Args)]
pub struct OptimizeArgs {
    /// Input triangle mesh (.obj .off .ply .stl, optionally .gz). Without it, the built-in
    /// demo: a perturbed hexagonal patch of a bump surface (bounding-box diameter ≈ 70).
    pub input: Option<PathBuf>,
    /// Output OBJ (vertex order and faces of the input are kept). Default: cp-demo.obj for
    /// the demo, required with an input.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Reference surface Φ as a triangle mesh; default: the input mesh itself.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Weights λ1,λ2,λ3 of the CP, proximity and boundary terms, in one flag (the same
    /// as --weight-cp, --weight-prox, --weight-boundary). [default: 1,1,1]
    #[arg(long)]
    pub weights: Option<String>,
    /// The solver options: one flag per `cp.optimize` option.
    #[command(flatten)]
    pub solver: SolverFlags,
    /// Remesh the input isotropically first (see `cpmesh remesh`) and optimize that,
    /// with the input as Φ.
    #[arg(long)]
    pub remesh: bool,
    /// With --remesh: target face count (default: the input's).
    #[arg(long, requires = "remesh")]
    pub remesh_faces: Option<usize>,
    /// With --remesh: how the start is made (see `cpmesh remesh --strategy`): auto (a
    /// lattice fitted to Φ's conformal modulus on an annulus), isotropic, or annulus.
    #[arg(long, requires = "remesh", default_value = "auto", value_parser = clap::builder::PossibleValuesParser::new(cpmesh_remesh::Strategy::NAMES))]
    pub remesh_strategy: String,
    /// Fan-split polygon faces of the input (and of --reference) into triangles first
    /// (from each polygon's first vertex; exact for convex polygons) instead of
    /// refusing them.
    #[arg(long)]
    pub triangulate: bool,
    /// Print one JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// No progress lines.
    #[arg(short, long)]
    pub quiet: bool,
    #[command(flatten)]
    pub limits: option_flags::InputLimits,
}

/// The flags made from [`CpOptions`]' option list (the `cp.optimize` options):
/// `--energy`, `--max-iterations`, `--corners`, `--cp-tolerance`, ... with the
/// config's names, checks and defaults. Holds what the user set.
pub struct SolverFlags {
    pub set: toml::Table,
}

/// Written as a TOML table, it would need quoting on a command line; the config has it.
// `size_rounds` remeshes again, which needs the remesh stage's options: pipelines only.
const NOT_FLAGS: &[&str] = &["prescribed_radii", "size_rounds"];

impl clap::FromArgMatches for SolverFlags {
    fn from_arg_matches(m: &clap::ArgMatches) -> Result<Self, clap::Error> {
        Ok(SolverFlags {
            set: option_flags::collect(m, CpOptions::SPECS, NOT_FLAGS),
        })
    }
    fn update_from_arg_matches(&mut self, m: &clap::ArgMatches) -> Result<(), clap::Error> {
        self.set
            .extend(option_flags::collect(m, CpOptions::SPECS, NOT_FLAGS));
        Ok(())
    }
}

impl clap::Args for SolverFlags {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        option_flags::augment(cmd, CpOptions::SPECS, NOT_FLAGS)
    }
    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        Self::augment_args(cmd)
    }
}

/// The solver options: the `cp.optimize` defaults, then the flags, checked by the
/// stage's own cross-option validation.
fn solver_options(a: &OptimizeArgs) -> Result<CpOptions> {
    let mut table = defaults_table(CpOptions::SPECS).map_err(anyhow::Error::msg)?;
    if let Some(text) = &a.weights {
        let names = ["weight_cp", "weight_prox", "weight_boundary"];
        if let Some(n) = names.iter().find(|n| a.solver.set.contains_key(**n)) {
            bail!(
                "--weights and --{} both set a weight; use one",
                option_flags::flag_name(n)
            );
        }
        for (n, w) in names.iter().zip(parse_weights(text)?) {
            table.insert(n.to_string(), toml::Value::Float(w));
        }
    }
    table.extend(a.solver.set.clone());
    let issues = CpOptimize.validate(&table);
    if !issues.is_empty() {
        let lines: Vec<String> = issues
            .iter()
            .map(|i| match &i.option {
                Some(o) => format!("--{}: {}", option_flags::flag_name(o), i.message),
                None => i.message.clone(),
            })
            .collect();
        bail!("{}", lines.join("\n"));
    }
    cp_options(&table).map_err(anyhow::Error::msg)
}

fn parse_weights(s: &str) -> Result<[f64; 3]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!("--weights expects three numbers λ1,λ2,λ3 (e.g. 1,1,1), got {s:?}");
    }
    let mut w = [0.0; 3];
    for (k, p) in parts.iter().enumerate() {
        let v: f64 = p
            .parse()
            .with_context(|| format!("--weights: {p:?} is not a number"))?;
        if !(v.is_finite() && v >= 0.0) {
            bail!("--weights: λ{} = {p} must be a finite number ≥ 0", k + 1);
        }
        w[k] = v;
    }
    Ok(w)
}

pub(crate) fn print_progress(r: &IterationRecord) {
    eprintln!(
        "  iter {:3}  cost {:10.3e}  max|r| {:10.3e}  |dx| {:9.2e}  μ {:8.1e}  {}{}{}  {:.3}s",
        r.iteration,
        r.cost,
        r.max_residual,
        r.step_norm,
        r.damping,
        if r.accepted { "accepted" } else { "rejected" },
        if r.refactorized { "" } else { " (pcg)" },
        if r.pcg_iterations > 0 {
            format!(" [{} pcg its]", r.pcg_iterations)
        } else {
            String::new()
        },
        r.seconds
    );
}

pub fn run(a: OptimizeArgs) -> Result<ExitCode> {
    let options = solver_options(&a)?;
    let (mesh, surface, output): (TriMesh, Arc<dyn ReferenceSurface>, PathBuf) = match &a.input {
        None => {
            let s = demo::demo_surface();
            let (positions, triangles) =
                demo::disk_patch(&s, 16, demo::Connectivity::Irregular, 0.05, 7);
            let out = a
                .output
                .clone()
                .unwrap_or_else(|| PathBuf::from("cp-demo.obj"));
            (
                TriMesh {
                    positions,
                    triangles,
                },
                Arc::new(s),
                out,
            )
        }
        Some(path) => {
            let Some(out) = a.output.clone() else {
                bail!("-o OUTPUT.obj is required with an input mesh")
            };
            // With --remesh the input's faces are not kept: zero-area ones are flipped
            // away instead of refused.
            let read = if a.remesh {
                cpmesh_mesh::read_mesh_for_remeshing_limited
            } else {
                cpmesh_mesh::read_mesh_limited
            };
            let limits = a.limits.limits();
            let loaded =
                read(path, &limits).with_context(|| format!("reading {}", path.display()))?;
            for w in &loaded.warnings {
                eprintln!("warning: {w}");
            }
            if !a.quiet && !a.json {
                eprintln!(
                    "{}",
                    crate::remesh::extents_line(path, &loaded.mesh.positions)
                );
            }
            let mesh = to_tri(path, loaded.mesh, a.triangulate).with_context(|| {
                format!(
                    "{}: the CP solver needs a triangle mesh (--triangulate fan-splits polygons)",
                    path.display()
                )
            })?;
            let surface: Arc<dyn ReferenceSurface> = match &a.reference {
                None => Arc::new(MeshSurface::new(&mesh.positions, &mesh.triangles)?),
                Some(r) => {
                    let loaded = cpmesh_mesh::read_mesh_limited(r, &limits)
                        .with_context(|| format!("reading reference {}", r.display()))?;
                    let m = to_tri(r, loaded.mesh, a.triangulate).with_context(|| {
                        format!(
                            "{}: the reference must be a triangle mesh (--triangulate \
                             fan-splits polygons)",
                            r.display()
                        )
                    })?;
                    Arc::new(
                        MeshSurface::new(&m.positions, &m.triangles)
                            .with_context(|| format!("reference {}", r.display()))?,
                    )
                }
            };
            (mesh, surface, out)
        }
    };
    let (mesh, remesh_report) = if a.remesh {
        let choices = crate::remesh::RemeshChoices {
            faces: a.remesh_faces,
            strategy: a.remesh_strategy.clone(),
            ..Default::default()
        };
        let (mesh, report) =
            crate::remesh::remesh_for_optimize(&mesh, &choices, !a.quiet && !a.json)?;
        (mesh, Some(report))
    } else {
        (mesh, None)
    };
    if output.extension().and_then(|e| e.to_str()) != Some("obj") {
        bail!("output {} must be an .obj file", output.display());
    }
    let show_progress = !a.quiet && !a.json;
    if show_progress {
        eprintln!(
            "cpmesh optimize: {} vertices, {} faces, energy {:?}",
            mesh.positions.len(),
            mesh.triangles.len(),
            options.energy
        );
    }
    // A bar on a terminal, one plain line per iteration otherwise (logs, CI).
    let bar = (show_progress && std::io::stderr().is_terminal()).then(|| {
        let bar = indicatif::ProgressBar::new(options.max_iterations as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{spinner} iteration {pos}/{len} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
        );
        bar
    });
    let on_bar = |r: &IterationRecord| {
        if let Some(bar) = &bar {
            bar.set_position(r.iteration as u64 + 1);
            bar.set_message(format!(
                "cost {:.3e}  max|r| {:.2e}",
                r.cost, r.max_residual
            ));
        }
    };
    let progress: Option<&(dyn Fn(&IterationRecord) + Sync)> = match (&bar, show_progress) {
        (Some(_), _) => Some(&on_bar),
        (None, true) => Some(&print_progress),
        (None, false) => None,
    };
    let result = cpmesh_cp::optimize(
        &mesh.positions,
        &mesh.triangles,
        surface,
        &options,
        progress,
    );
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let result = result?;
    write_mesh(
        &output,
        &PolyMesh::from(TriMesh {
            positions: result.positions.clone(),
            triangles: mesh.triangles.clone(),
        }),
    )
    .with_context(|| format!("writing {}", output.display()))?;
    if a.json {
        let mut j = summary_json(&result, &output);
        if let Some(r) = &remesh_report {
            // What the remesh measured of Φ's modulus before the start was made (the
            // summary's `modulus` is the start's and the result's).
            j["remesh"] = serde_json::json!({ "faces": r.output.faces, "annulus": r.annulus });
        }
        println!("{}", serde_json::to_string(&j)?);
    } else {
        print_table(&result, &output);
    }
    let s = &result.summary;
    let what = if s.converged {
        let kinds: Vec<&str> = s.obstructions.iter().map(|o| o.kind.as_str()).collect();
        format!("an exact CP mesh, but not a success ({})", kinds.join(", "))
    } else {
        format!("not an exact CP mesh (δ_bp = {:.3e})", s.quality.delta_bp)
    };
    if s.success {
        Ok(ExitCode::SUCCESS)
    } else if options.allow_inexact {
        eprintln!("warning: {what} (--allow-inexact: exit 0)");
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "error: {what}; the best mesh is in {}; exit code {INEXACT_EXIT_CODE} (--allow-inexact to accept it)",
            output.display()
        );
        Ok(ExitCode::from(INEXACT_EXIT_CODE))
    }
}

/// Exit code of `cpmesh optimize` when the result is not an exact CP mesh (δ_bp above
/// the tolerance, or degenerate) or not a success (Φ lost, ∂Φ uncovered, a kept loop off
/// ∂Φ, knife-edge faces): the best mesh and its summary are written all the same.
/// `cpmesh remesh` uses it too, for a degenerate remesh (written to be looked at).
/// `--allow-inexact` turns it into 0.
pub const INEXACT_EXIT_CODE: u8 = 3;

pub fn summary_json(r: &CpResult, output: &std::path::Path) -> serde_json::Value {
    let s = &r.summary;
    let mut j = serde_json::json!({
        "output": output.display().to_string(),
        "energy": s.energy,
        "n_variables": s.n_variables,
        "n_vertices": s.n_vertices,
        "n_faces": s.n_faces,
        "iterations": s.iterations,
        "converged": s.converged,
        "exact": s.converged,
        "degenerate": s.degenerate,
        "obstructions": s.obstructions,
        "result_round": s.result_round,
        "surface_drift": s.quality.surface_drift,
        "boundary_drift": s.quality.boundary_drift,
        "boundary_loop_drift": s.boundary_loop_drift,
        "boundary_loops_kept": s.boundary_loops_kept,
        "shortest_edge_ratio": s.quality.shortest_edge_ratio,
        "sliver_faces": s.quality.sliver_faces,
        "seconds": s.seconds,
        "delta_bp": s.quality.delta_bp,
        "delta_bp_floor": s.quality.delta_bp_floor,
        "delta_prox": s.quality.delta_prox,
        "delta_prox_boundary": s.quality.delta_prox_boundary,
        "initial_delta_bp": s.initial_delta_bp,
        "contact_mismatch": s.quality.contact_mismatch,
        "sphere_orthogonality": s.quality.sphere_orthogonality,
        "min_angle_deg": s.quality.min_angle_deg,
        "time_split": {
            "evaluate": s.times.evaluate,
            "assemble": s.times.assemble,
            "symbolic": s.times.symbolic,
            "numeric": s.times.numeric,
            "solve": s.times.solve,
            "measure": s.measure_seconds,
        },
        "factorizations": s.factorizations,
        "factor_nnz": s.factor_nnz,
        "factor_flops": s.factor_flops,
        "pcg_iterations": s.pcg_iterations,
        "rounds": s.rounds,
        "family_costs": s.family_costs,
        "euler_characteristic": s.euler_characteristic,
        "genus": s.genus,
        "boundary_loops": s.boundary_loops,
        "pinned_corners": s.pinned_corners,
        "sliding_corners": s.sliding_corners,
        "notes": s.notes,
    });
    // The verdict and its measures (beside the macro: its recursion limit).
    j["success"] = serde_json::json!(s.success);
    j["coverage"] = serde_json::json!(s.coverage);
    j["modulus"] = serde_json::json!(s.modulus);
    j["corner_modulus"] = serde_json::json!(s.corner_modulus);
    j["boundary_loop_kept"] = serde_json::json!(s.boundary_loop_kept);
    j
}

fn print_table(r: &CpResult, output: &std::path::Path) {
    let s = &r.summary;
    println!(
        "{:<8} {:>9} {:>6} {:>8} {:>10} {:>10} {:>10}",
        "energy", "n", "iter", "sec", "δ_bp", "δ_prox", "δ_prox∂"
    );
    println!(
        "{:<8} {:>9} {:>6} {:>8.3} {:>10.2e} {:>10.2e} {:>10.2e}",
        format!("{:?}", s.energy).to_lowercase(),
        s.n_variables,
        s.iterations,
        s.seconds,
        s.quality.delta_bp,
        s.quality.delta_prox,
        s.quality.delta_prox_boundary
    );
    let t = &s.times;
    println!(
        "time: evaluate {:.3}s  assemble {:.3}s  symbolic {:.3}s  numeric {:.3}s  solve {:.3}s  measure {:.3}s  ({} factorizations)",
        t.evaluate, t.assemble, t.symbolic, t.numeric, t.solve, s.measure_seconds, s.factorizations
    );
    let q = &s.quality;
    println!(
        "smallest angle {:.2}°  shortest edge {:.2e} of the mean  drift from Φ {:.3e}  boundary drift from ∂Φ {:.3e} (model units)",
        q.min_angle_deg, q.shortest_edge_ratio, q.surface_drift, q.boundary_drift
    );
    print_coverage(s);
    for d in &s.degenerate {
        println!("DEGENERATE: {d}");
    }
    for o in &s.obstructions {
        println!("obstruction {}: {} → {}", o.kind, o.detail, o.remedy);
    }
    println!(
        "{}: {}",
        match (s.converged, s.success) {
            (true, true) => "exact CP mesh",
            (true, false) => "exact CP mesh but NOT a success (best mesh written)",
            (false, _) => "NOT an exact CP mesh (best mesh written)",
        },
        output.display()
    );
    for n in &s.notes {
        println!("note: {n}");
    }
}

/// Coverage of Φ by the result beside the start's, overall and per loop of ∂Φ, and each
/// kept mesh loop's drift from ∂Φ.
fn print_coverage(s: &cpmesh_cp::CpSummary) {
    let c = &s.coverage;
    let pct = |d: f64| 100.0 * d / c.diagonal;
    let (Some(r), start) = (&c.result, &c.start) else {
        println!("coverage of Φ: not measured (the result has no faces to project onto)");
        return;
    };
    let st = |f: &dyn Fn(&cpmesh_cp::Coverage) -> f64| {
        start.as_ref().map_or("–".into(), |s| {
            format!("{:.3e} ({:.2} %)", f(s), pct(f(s)))
        })
    };
    println!(
        "Φ → result {:.3e} ({:.2} % of the diagonal); start {}",
        r.phi_to_mesh,
        pct(r.phi_to_mesh),
        st(&|s| s.phi_to_mesh)
    );
    for (k, &kept) in c.loop_kept.iter().enumerate() {
        let (d, sd, what) = if kept {
            (
                r.loop_to_boundary[k],
                st(&|s| s.loop_to_boundary[k]),
                "to the edge, kept on ∂Φ",
            )
        } else {
            (
                r.loop_to_mesh[k],
                st(&|s| s.loop_to_mesh[k]),
                "to the mesh, free",
            )
        };
        println!(
            "  ∂Φ loop {k} → result {d:.3e} ({:.2} %; {what}); start {sd}",
            pct(d)
        );
    }
    for (k, d) in s.boundary_loop_drift.iter().enumerate() {
        println!(
            "  mesh boundary loop {k}: {}, drift from ∂Φ {d:.3e} ({:.3} %)",
            if s.boundary_loop_kept.get(k) == Some(&true) {
                "kept on ∂Φ"
            } else {
                "free on Φ"
            },
            pct(*d)
        );
    }
    if s.pinned_corners + s.sliding_corners > 0 {
        println!(
            "corners of ∂Φ: {} pinned (the edge runs through them), {} sliding (the edge may cut them)",
            s.pinned_corners, s.sliding_corners
        );
    }
    if let Some(m) = &s.modulus {
        println!(
            "annulus modulus (height / circumference): Φ {:.4}, start's connectivity {:.4} (mismatch {:+.3} %), result {:.4} ({:+.3} %)",
            m.phi,
            m.connectivity,
            100.0 * m.mismatch,
            m.result,
            100.0 * m.result_mismatch
        );
    }
    if let Some(m) = &s.corner_modulus {
        println!(
            "quad modulus of the 4 pinned corners (conformal aspect ratio): Φ {:.4}, connectivity {:.4} (mismatch {:+.2} %), result {:.4}",
            m.phi,
            m.connectivity,
            100.0 * m.mismatch,
            m.result
        );
    }
    println!(
        "faces below {}°: {} (start {})",
        cpmesh_cp::SLIVER_ANGLE_DEG,
        c.knife_edge_faces,
        c.start_knife_edge_faces
    );
}

/// The triangle mesh of a file's polygon mesh, fan-split when `triangulate`; a refusal
/// names the faces as the file numbers them (OBJ from 1), as [`cpmesh_mesh::read_mesh`]'s own errors
/// do.
fn to_tri(
    path: &std::path::Path,
    mesh: PolyMesh,
    triangulate: bool,
) -> Result<TriMesh, cpmesh_mesh::MeshError> {
    if triangulate {
        return Ok(mesh.triangulate_fan());
    }
    let first = MeshFormat::from_path(path).map_or(0, |(f, _)| f.first_index());
    TriMesh::try_from(mesh).map_err(|e| e.numbered_from(first))
}
