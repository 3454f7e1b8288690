//! `cpmesh bench`: the Fig. 7 table on generated inputs, one child process per case so
//! that each case's peak memory is its own.

use anyhow::{Context, Result, bail};
use cpmesh_cp::{CpOptions, Energy};
use cpmesh_surface::demo;
use std::process::{Command, ExitCode};
use std::sync::Arc;

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Numbers of variables to generate inputs for (comma separated).
    #[arg(long, default_value = "5600,16000,100000,1000000")]
    pub sizes: String,
    /// Energies (comma separated: cp, bp, rhombic). `rhombic` is the almost-rhombic
    /// solve of `cp.almost_rhombic` on a perturbed quad grid of the same bump (4
    /// unknowns per vertex: position and sphere radius; `--connectivity` does not apply).
    #[arg(long, default_value = "cp,bp")]
    pub energies: String,
    /// Connectivity of the generated patches: regular or irregular.
    #[arg(long, default_value = "regular")]
    pub connectivity: String,
    /// Runs per case; the row shows the run with the median time and the range of
    /// all of them (single runs vary with whatever else the computer is doing).
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Print the rows as JSON lines as well.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args)]
pub struct BenchOneArgs {
    #[arg(long)]
    pub variables: usize,
    #[arg(long)]
    pub energy: String,
    #[arg(long, default_value = "regular")]
    pub connectivity: String,
    /// Print one line per Gauss-Newton iteration on stderr.
    #[arg(long)]
    pub verbose: bool,
}

fn peak_rss_bytes() -> u64 {
    // VmHWM is the high-water mark of resident memory of this process.
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

/// What a benchmark case solves.
#[derive(Clone, Copy, PartialEq)]
enum BenchEnergy {
    /// The CP solver with f_cp or f_bp.
    Cp(Energy),
    /// The almost-rhombic solve (cp.almost_rhombic).
    Rhombic,
}

fn parse_energy(s: &str) -> Result<BenchEnergy> {
    match s {
        "cp" => Ok(BenchEnergy::Cp(Energy::Cp)),
        "bp" => Ok(BenchEnergy::Cp(Energy::Bp)),
        "rhombic" => Ok(BenchEnergy::Rhombic),
        _ => bail!("unknown energy {s:?}: expected cp, bp or rhombic"),
    }
}

/// The almost-rhombic case: a quad grid of `mesh.patch connectivity = "quad"` on the
/// demo bump (disk of radius 24, the same surface as the CP cases), perturbed by 5 %
/// of the edge length, with about `n_variables / 4` vertices.
fn run_rhombic(n_variables: usize, verbose: bool) -> Result<serde_json::Value> {
    let vertices = n_variables as f64 / 4.0;
    // (2 resolution + 1)² vertices.
    let resolution = ((vertices.sqrt() - 1.0) / 2.0).round().max(1.0) as u32;
    let o = cpmesh_plugin_init::PatchOptions {
        surface: "bump".into(),
        amplitude: 9.0,
        width: 16.0,
        curvature: 0.02,
        wavelength: 8.0,
        domain: "disk".into(),
        size: 24.0,
        aspect: 1.0,
        connectivity: "quad".into(),
        resolution,
        perturbation: 0.05,
        seed: 11,
        write_obj: false,
    };
    let t = std::time::Instant::now();
    let (mesh, field) = cpmesh_plugin_init::make_patch(&o);
    let quads = cpmesh_plugin_init::patch_quads(&o).context("a quad patch has quads")?;
    let generate = t.elapsed().as_secs_f64();
    let progress: Option<&(dyn Fn(&cpmesh_lsq::IterationRecord) + Sync)> = if verbose {
        Some(&crate::optimize::print_progress)
    } else {
        None
    };
    let r = cpmesh_plugin_rhombic::solve::optimize(
        &mesh.positions,
        &quads,
        Arc::new(field),
        &cpmesh_plugin_rhombic::solve::RhombicOptions::default(),
        "bench quad patch",
        progress,
    )?;
    let s = &r.summary;
    let q = &s.quality;
    Ok(serde_json::json!({
        "energy": "rhombic",
        "n_variables": s.n_variables,
        "n_vertices": s.n_vertices,
        "n_quads": s.n_quads,
        "iterations": s.iterations,
        "exact": s.exact,
        "seconds": s.seconds,
        // The Fig. 7 column δ_bp: the spheres' touching error, the same measure.
        "delta_bp": q.sphere_touching,
        "quad_condition": q.quad_condition,
        "contact_concyclicity": q.contact_concyclicity,
        "delta_prox": q.distance_to_surface,
        "delta_prox_boundary": q.distance_to_boundary,
        "time_split": {
            "evaluate": s.times.evaluate,
            "assemble": s.times.assemble,
            "symbolic": s.times.symbolic,
            "numeric": s.times.numeric,
            "solve": s.times.solve,
            "measure": s.measure_seconds,
        },
        "factorizations": s.factorizations,
        "rounds": s.rounds,
        "generate_seconds": generate,
    }))
}

fn parse_connectivity(s: &str) -> Result<demo::Connectivity> {
    match s {
        "regular" => Ok(demo::Connectivity::Regular),
        "irregular" => Ok(demo::Connectivity::Irregular),
        _ => bail!("unknown connectivity {s:?}: expected regular or irregular"),
    }
}

pub fn run_one(a: BenchOneArgs) -> Result<ExitCode> {
    let energy = match parse_energy(&a.energy)? {
        BenchEnergy::Cp(e) => e,
        BenchEnergy::Rhombic => {
            let mut j = run_rhombic(a.variables, a.verbose)?;
            j["peak_rss_bytes"] = peak_rss_bytes().into();
            println!("{}", serde_json::to_string(&j)?);
            return Ok(ExitCode::SUCCESS);
        }
    };
    let connectivity = parse_connectivity(&a.connectivity)?;
    let per_vertex = if energy == Energy::Cp { 3 } else { 4 };
    let surface = demo::demo_surface();
    let rings = demo::rings_for_variables(a.variables, per_vertex);
    let t = std::time::Instant::now();
    let (positions, triangles) = demo::disk_patch(&surface, rings, connectivity, 0.05, 11);
    let generate = t.elapsed().as_secs_f64();
    let options = CpOptions {
        energy,
        ..CpOptions::default()
    };
    let progress: Option<&(dyn Fn(&cpmesh_lsq::IterationRecord) + Sync)> = if a.verbose {
        Some(&crate::optimize::print_progress)
    } else {
        None
    };
    let r = cpmesh_cp::optimize(
        &positions,
        &triangles,
        Arc::new(surface),
        &options,
        progress,
    )?;
    let mut j = crate::optimize::summary_json(&r, std::path::Path::new("-"));
    j["generate_seconds"] = generate.into();
    j["peak_rss_bytes"] = peak_rss_bytes().into();
    println!("{}", serde_json::to_string(&j)?);
    Ok(ExitCode::SUCCESS)
}

pub fn run(a: BenchArgs) -> Result<ExitCode> {
    let sizes: Vec<usize> = a
        .sizes
        .split(',')
        .map(|s| {
            s.trim()
                .parse()
                .with_context(|| format!("--sizes: {s:?} is not a count"))
        })
        .collect::<Result<_>>()?;
    let energies: Vec<String> = a
        .energies
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    for e in &energies {
        parse_energy(e)?;
    }
    parse_connectivity(&a.connectivity)?;
    let exe = std::env::current_exe().context("locating the cpmesh executable")?;
    println!(
        "{:<7} {:>9} {:>5} {:>8} {:>15} {:>9} {:>9} {:>9} | {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} | {:>4} {:>8}",
        "energy",
        "n",
        "iter",
        "sec",
        "range",
        "δ_bp",
        "δ_prox",
        "δ_prox∂",
        "eval",
        "assem",
        "symb",
        "numer",
        "solve",
        "meas",
        "fact",
        "peak"
    );
    if a.repeat == 0 {
        bail!("--repeat must be at least 1");
    }
    for &n in &sizes {
        for e in &energies {
            let mut runs = Vec::with_capacity(a.repeat);
            for _ in 0..a.repeat {
                let out = Command::new(&exe)
                    .args([
                        "bench-one",
                        "--variables",
                        &n.to_string(),
                        "--energy",
                        e,
                        "--connectivity",
                        &a.connectivity,
                    ])
                    .output()
                    .context("running a benchmark case")?;
                if !out.status.success() {
                    bail!(
                        "benchmark case n={n} energy={e} failed: {}",
                        String::from_utf8_lossy(&out.stderr)
                    );
                }
                let j: serde_json::Value = serde_json::from_slice(&out.stdout)
                    .context("parsing a benchmark case's output")?;
                runs.push(j);
            }
            let secs = |j: &serde_json::Value| j["seconds"].as_f64().unwrap_or(f64::NAN);
            runs.sort_by(|a, b| secs(a).total_cmp(&secs(b)));
            let (lo, hi) = (secs(&runs[0]), secs(&runs[runs.len() - 1]));
            let j = &runs[runs.len() / 2];
            let f = |k: &str| j[k].as_f64().unwrap_or(f64::NAN);
            let t = |k: &str| j["time_split"][k].as_f64().unwrap_or(f64::NAN);
            println!(
                "{:<7} {:>9} {:>5} {:>8.3} {:>15} {:>9.1e} {:>9.1e} {:>9.1e} | {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} | {:>4} {:>6.2}GB",
                e,
                j["n_variables"],
                j["iterations"],
                f("seconds"),
                format!("{lo:.3}–{hi:.3}"),
                f("delta_bp"),
                f("delta_prox"),
                f("delta_prox_boundary"),
                t("evaluate"),
                t("assemble"),
                t("symbolic"),
                t("numeric"),
                t("solve"),
                t("measure"),
                j["factorizations"],
                f("peak_rss_bytes") / 1e9
            );
            if a.json {
                println!("{j}");
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
