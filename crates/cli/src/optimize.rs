//! `cpmesh optimize`.

use anyhow::{Context, Result, bail};
use cpmesh_cp::{CornerMode, CpOptions, CpResult, Energy};
use cpmesh_lsq::IterationRecord;
use cpmesh_mesh::{PolyMesh, TriMesh, read_mesh, write_mesh};
use cpmesh_surface::{MeshSurface, ReferenceSurface, demo};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

#[derive(clap::Args)]
pub struct OptimizeArgs {
    /// Input triangle mesh (.obj .off .ply .stl, optionally .gz). Without it, the built-in
    /// demo: a perturbed hexagonal patch of a bump surface (bounding-box diameter ≈ 70).
    pub input: Option<PathBuf>,
    /// Output OBJ (vertex order and faces of the input are kept). Default: cp-demo.obj for
    /// the demo, required with an input.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Functional: bp (radii as unknowns, default) or cp (eq. 4).
    #[arg(long, value_enum, default_value = "bp")]
    pub energy: EnergyArg,
    /// Reference surface Φ as a triangle mesh; default: the input mesh itself.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Weights λ1,λ2,λ3 of the CP, proximity and boundary terms.
    #[arg(long, default_value = "1,1,1")]
    pub weights: String,
    /// Gauss-Newton iterations over all rounds.
    #[arg(long, default_value_t = 100)]
    pub max_iterations: usize,
    /// Boundary corners of ∂Φ: pinned (default) or slide.
    #[arg(long, value_enum, default_value = "pinned")]
    pub corners: CornersArg,
    /// Remesh the input isotropically first (see `cpmesh remesh`) and optimize that,
    /// with the input as Φ.
    #[arg(long)]
    pub remesh: bool,
    /// With --remesh: target face count (default: the input's).
    #[arg(long, requires = "remesh")]
    pub remesh_faces: Option<usize>,
    /// Print one JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// No progress lines.
    #[arg(short, long)]
    pub quiet: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum EnergyArg {
    Bp,
    Cp,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum CornersArg {
    Pinned,
    Slide,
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
    let weights = parse_weights(&a.weights)?;
    if a.max_iterations == 0 {
        bail!("--max-iterations must be at least 1");
    }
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
            let loaded = read_mesh(path).with_context(|| format!("reading {}", path.display()))?;
            for w in &loaded.warnings {
                eprintln!("warning: {}: {w}", path.display());
            }
            let mesh = TriMesh::try_from(loaded.mesh).with_context(|| {
                format!("{}: the CP solver needs a triangle mesh", path.display())
            })?;
            let surface: Arc<dyn ReferenceSurface> = match &a.reference {
                None => Arc::new(MeshSurface::new(&mesh.positions, &mesh.triangles)?),
                Some(r) => {
                    let loaded = read_mesh(r)
                        .with_context(|| format!("reading reference {}", r.display()))?;
                    let m = TriMesh::try_from(loaded.mesh).with_context(|| {
                        format!("{}: the reference must be a triangle mesh", r.display())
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
    let mesh = if a.remesh {
        let choices = crate::remesh::RemeshChoices {
            faces: a.remesh_faces,
            ..Default::default()
        };
        crate::remesh::remesh_for_optimize(&mesh, &choices, !a.quiet && !a.json)?
    } else {
        mesh
    };
    if output.extension().and_then(|e| e.to_str()) != Some("obj") {
        bail!("output {} must be an .obj file", output.display());
    }
    let options = CpOptions {
        energy: match a.energy {
            EnergyArg::Bp => Energy::Bp,
            EnergyArg::Cp => Energy::Cp,
        },
        weight_cp: weights[0],
        weight_prox: weights[1],
        weight_boundary: weights[2],
        max_iterations: a.max_iterations,
        corners: match a.corners {
            CornersArg::Pinned => CornerMode::Pinned,
            CornersArg::Slide => CornerMode::Slide,
        },
        ..CpOptions::default()
    };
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
        println!(
            "{}",
            serde_json::to_string(&summary_json(&result, &output))?
        );
    } else {
        print_table(&result, &output);
    }
    Ok(ExitCode::SUCCESS)
}

pub fn summary_json(r: &CpResult, output: &std::path::Path) -> serde_json::Value {
    let s = &r.summary;
    serde_json::json!({
        "output": output.display().to_string(),
        "energy": s.energy,
        "n_variables": s.n_variables,
        "n_vertices": s.n_vertices,
        "n_faces": s.n_faces,
        "iterations": s.iterations,
        "converged": s.converged,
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
        "notes": s.notes,
    })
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
    println!(
        "{} CP mesh: {}",
        if s.converged { "exact" } else { "no exact" },
        output.display()
    );
    for n in &s.notes {
        println!("note: {n}");
    }
}
