//! Mesh-shaped benchmark for the engine: a perturbed regular triangular lattice in the
//! plane (see tests/common/mesh.rs), solved to convergence, with the time split, factor
//! size and peak memory printed.
//!
//! ```text
//! cargo run --release -p cpmesh-lsq --example factor_bench -- [bp|cp] [n_variables] [amd|nd] [reuse|noreuse] [seq|par]
//! ```
//! Defaults: bp 100000 nd reuse seq. Run one configuration per process so the peak
//! memory (VmHWM) belongs to it.

#[path = "../tests/common/mesh.rs"]
mod mesh;

use cpmesh_lsq::{Ordering, Problem, ResidualFamily, SolverOptions, solve};
use mesh::{BoundaryLine, EdgeBp, EdgeLength, Lattice, QuadCp, VertexPlane};

fn peak_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kind = args.first().map_or("bp", String::as_str).to_string();
    let n_target: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let ordering = match args.get(2).map(String::as_str) {
        Some("amd") => Ordering::Amd,
        _ => Ordering::NestedDissection,
    };
    let reuse = !matches!(args.get(3).map(String::as_str), Some("noreuse"));
    let par = matches!(args.get(4).map(String::as_str), Some("par"));
    let unknowns = if kind == "cp" { 3 } else { 4 };
    let side = ((n_target / unknowns) as f64).sqrt().round() as usize;
    let t = std::time::Instant::now();
    let l = Lattice::new(side, side);
    let nv = l.n_vertices();
    let families: Vec<(Box<dyn ResidualFamily>, f64)> = if kind == "cp" {
        vec![
            (
                Box::new(QuadCp {
                    quads: l.quads.clone(),
                }),
                1.0,
            ),
            (
                Box::new(EdgeLength {
                    edges: l.edges.clone(),
                    length: l.spacing,
                }),
                1.0,
            ),
            (Box::new(VertexPlane { n: nv, stride: 3 }), 1.0),
            (Box::new(BoundaryLine::new(&l, 3)), 1.0),
        ]
    } else {
        vec![
            (
                Box::new(EdgeBp {
                    edges: l.edges.clone(),
                }),
                1.0,
            ),
            (Box::new(VertexPlane { n: nv, stride: 4 }), 1.0),
            (Box::new(BoundaryLine::new(&l, 4)), 1.0),
        ]
    };
    let n = unknowns * nv;
    // The boundary term pins the rigid motions; nothing is fixed.
    let mut problem = Problem {
        n_variables: n,
        families,
        fixed: vec![],
        step_check: None,
    };
    let mut x = l.start(unknowns, 0.02, 1);
    let build = t.elapsed().as_secs_f64();
    let opt = SolverOptions {
        ordering,
        reuse_factorization: reuse,
        parallel_factorization: par,
        ..Default::default()
    };
    let s = solve(&mut problem, &mut x, &opt).expect("valid problem");
    let tm = &s.times;
    println!(
        "{kind} n={n} {:?} reuse={reuse} par={par}: converged={} ({:?}) iterations={} linearizations={} factorizations={} pcg_its={}",
        ordering,
        s.converged,
        s.stop_reason,
        s.iterations,
        s.linearizations,
        s.factorizations,
        s.pcg_iterations
    );
    println!(
        "  jtj_nnz={} factor_nnz={} flops={:.2e} ({:.1} GFLOP/s) | total {:.2}s: evaluate {:.2} assemble {:.2} symbolic {:.2} numeric {:.2} ({:.2}/factorization) solve {:.2} | build {:.2}s peak {:.0} MiB",
        s.jtj_nnz,
        s.factor_nnz,
        s.factor_flops,
        s.factor_flops * s.factorizations as f64 / tm.numeric / 1e9,
        tm.total,
        tm.evaluate,
        tm.assemble,
        tm.symbolic,
        tm.numeric,
        tm.numeric / s.factorizations.max(1) as f64,
        tm.solve,
        build,
        peak_mib()
    );
    for h in &s.history {
        println!(
            "    it {:2} cost {:.3e} max|r| {:.3e} |dx| {:.3e} mu {:.1e} {} {} {:.2}s",
            h.iteration,
            h.cost,
            h.max_residual,
            h.step_norm,
            h.damping,
            if h.accepted { "acc" } else { "rej" },
            if h.refactorized { "LLT" } else { "PCG" },
            h.seconds
        );
    }
    println!("  final cost {:.3e}", s.final_cost);
}
