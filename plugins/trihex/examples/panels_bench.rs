//! Benchmark of both panel optimizations (honeycomb and tri-hex) on a converged CP mesh
//! of the demo bump with about `--faces` faces (default 100 000): the time split by
//! phase (the solver's phases added up over the continuation rounds) and by round.
//!
//!     cargo build --release --workspace --examples
//!     ./target/release/examples/panels_bench --faces 100000 [--only honeycomb|trihex] [--trihex-fade F]
//!         [--honeycomb-fade F] [--honeycomb-weight W]
//!
//! `--trihex-fade F`: the tri-hex continuation's `fade`; `--honeycomb-fade F`,
//! `--honeycomb-weight W`: the honeycomb's `fade` and first-round `fairness_weight`
//! (defaults: the options' defaults).

use std::sync::Arc;
use std::time::Instant;

use cpmesh_cp::{CpMesh, CpOptions, Energy, optimize};
use cpmesh_lsq::{PhaseTimes, RoundCost};
use cpmesh_plugin_honeycomb::{HoneycombOptions, honeycomb};
use cpmesh_plugin_trihex::{TriHexOptions, trihex};
use cpmesh_surface::demo::{Connectivity, demo_surface, disk_patch};

/// CPU seconds (user + system) of this process so far, from /proc/self/stat (clock
/// ticks of 1/100 s); NaN where that file is missing. Beside the wall time it shows
/// how much a loaded host stretched a run.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the parenthesized command name; utime and stime are fields 14, 15.
    let rest = stat.rsplit_once(')').map_or("", |r| r.1);
    let f: Vec<f64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|v| v.parse().ok())
        .collect();
    f.iter().sum::<f64>() / 100.0
}

/// The factor of the last round: unknowns, entries, operations per factorization.
fn factor_line(c: &RoundCost) -> String {
    format!(
        "linear system {} unknowns, Cholesky factor {:.1}M entries, {:.2} Gflop per factorization",
        c.n_free,
        c.factor_nnz as f64 / 1e6,
        c.factor_flops / 1e9
    )
}

fn phases_header() -> &'static str {
    "evaluate | assemble | symbolic | numeric | solve"
}

fn phases(t: &PhaseTimes) -> String {
    format!(
        "{:.3} | {:.3} | {:.3} | {:.3} | {:.3}",
        t.evaluate, t.assemble, t.symbolic, t.numeric, t.solve
    )
}

/// One table row per continuation round: (weight, non-planarity, iterations,
/// factorizations, seconds, phases).
fn print_rounds(rows: &[(String, f64, usize, usize, f64, &PhaseTimes)]) {
    println!(
        "| round | weight | max non-planarity | iterations | factorizations | s | {} |",
        phases_header()
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for (i, (w, np, its, facs, secs, t)) in rows.iter().enumerate() {
        println!(
            "| {} | {w} | {np:.2e} | {its} | {facs} | {secs:.3} | {} |",
            i + 1,
            phases(t)
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let faces: usize = args
        .iter()
        .position(|a| a == "--faces")
        .and_then(|i| args.get(i + 1))
        .map(|v| v.parse().expect("--faces takes a number"))
        .unwrap_or(100_000);
    // `--only honeycomb` or `--only trihex`: one generator.
    let only = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1))
        .map(String::as_str);
    // A hex disk with k rings has 6k² faces.
    let rings = ((faces as f64 / 6.0).sqrt().round() as usize).max(2);
    let surface = demo_surface();
    let (p, t) = disk_patch(&surface, rings, Connectivity::Regular, 0.02, 7);
    let t0 = Instant::now();
    let cp_opts = CpOptions {
        energy: Energy::Bp,
        ..CpOptions::default()
    };
    let r = optimize(&p, &t, Arc::new(surface), &cp_opts, None).expect("CP solve");
    let mesh = CpMesh::from_result(&r, &t);
    println!(
        "CP mesh: {} faces, {} vertices, delta_bp {:.2e}, solved in {:.2} s (not part of the benchmark)",
        t.len(),
        p.len(),
        mesh.quality.delta_bp,
        t0.elapsed().as_secs_f64()
    );
    // The connectivity and hex dual are the mesh artifact's, shared by every stage
    // reading it: built once, before (and not part of) either generator.
    let t0 = Instant::now();
    mesh.derived().expect("connectivity");
    println!(
        "CpMesh::derived: {:.3} s (not part of the benchmark)",
        t0.elapsed().as_secs_f64()
    );
    let number = |flag: &str| {
        args.iter().position(|a| a == flag).map(|f| {
            args.get(f + 1)
                .and_then(|v| v.parse::<f64>().ok())
                .unwrap_or_else(|| panic!("{flag} takes a number"))
        })
    };
    if only.is_none_or(|o| o == "honeycomb") {
        let mut opts = HoneycombOptions::default();
        if let Some(f) = number("--honeycomb-fade") {
            opts.fade = f;
        }
        if let Some(w) = number("--honeycomb-weight") {
            opts.fairness_weight = w;
        }
        run_honeycomb(&mesh, &opts);
    }
    if only.is_none_or(|o| o == "trihex") {
        let mut opts = TriHexOptions::default();
        if let Some(f) = number("--trihex-fade") {
            opts.fade = f;
        }
        run_trihex(&mesh, &opts);
    }
}

fn run_honeycomb(mesh: &CpMesh, opts: &HoneycombOptions) {
    let (t0, cpu0) = (Instant::now(), cpu_seconds());
    let h = honeycomb(mesh, opts).expect("honeycomb");
    let total = t0.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - cpu0;
    let ht = &h.times;
    println!(
        "\nhoneycomb: {} panels, {} unknowns",
        h.panels.len(),
        h.faces + 3 * h.dual_faces.len()
    );
    println!(
        "| total s | cpu s | layout | {} | round measures | final measures | rounds | iterations | factorizations |",
        phases_header()
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    println!(
        "| {total:.2} | {cpu:.2} | {:.3} | {} | {:.3} | {:.3} | {} | {} | {} |",
        ht.layout,
        phases(&ht.solver),
        ht.round_measures,
        ht.measure,
        h.rounds.len(),
        h.rounds.iter().map(|r| r.cost.iterations).sum::<usize>(),
        h.rounds
            .iter()
            .map(|r| r.cost.factorizations)
            .sum::<usize>(),
    );
    let rows: Vec<_> = h
        .rounds
        .iter()
        .map(|r| {
            (
                format!("{:.0e}", r.fairness_weight),
                r.max_nonplanarity,
                r.cost.iterations,
                r.cost.factorizations,
                r.seconds,
                &r.cost.phases,
            )
        })
        .collect();
    print_rounds(&rows);
    println!("{}", factor_line(&h.rounds[h.rounds.len() - 1].cost));
    println!(
        "max quad non-planarity {:.2e}, max node axis distance {:.2e} L, max torsion {:.2e} deg",
        h.max_nonplanarity(),
        h.max_axis_distance(),
        h.max_torsion_deg()
    );
}

fn run_trihex(mesh: &CpMesh, opts: &TriHexOptions) {
    let (t0, cpu0) = (Instant::now(), cpu_seconds());
    let th = trihex(mesh, opts).expect("tri-hex");
    let total = t0.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - cpu0;
    let tt = &th.times;
    println!(
        "\ntri-hex: {} polygons, {} unknowns ({} vertex coordinates, the rest polygon planes)",
        th.polygons.len(),
        th.rounds[0].cost.n_free,
        3 * th.points.len()
    );
    println!(
        "| total s | cpu s | layout | {} | round measures | beams | rounds | iterations | factorizations |",
        phases_header()
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    println!(
        "| {total:.2} | {cpu:.2} | {:.3} | {} | {:.3} | {:.3} | {} | {} | {} |",
        tt.layout,
        phases(&tt.solver),
        tt.round_measures,
        tt.beams,
        th.rounds.len(),
        th.rounds.iter().map(|r| r.cost.iterations).sum::<usize>(),
        th.rounds
            .iter()
            .map(|r| r.cost.factorizations)
            .sum::<usize>(),
    );
    let rows: Vec<_> = th
        .rounds
        .iter()
        .map(|r| {
            (
                format!("{:.0e}", r.closeness_weight),
                r.max_nonplanarity,
                r.cost.iterations,
                r.cost.factorizations,
                r.seconds,
                &r.cost.phases,
            )
        })
        .collect();
    print_rounds(&rows);
    println!("{}", factor_line(&th.rounds[th.rounds.len() - 1].cost));
    println!(
        "max hexagon non-planarity {:.2e}, largest shift {:.2} % of L",
        th.max_hexagon_nonplanarity(),
        100.0 * th.max_shift()
    );
}
