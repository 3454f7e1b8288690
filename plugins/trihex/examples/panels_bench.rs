//! Benchmark of both panel optimizations (honeycomb and tri-hex) on a converged CP mesh
//! of the demo bump with about `--faces` faces (default 100 000), with the time split
//! by phase.
//!
//!     cargo run --release -p cpmesh-plugin-trihex --example panels_bench -- --faces 100000

use std::sync::Arc;
use std::time::Instant;

use cpmesh_cp::{CpMesh, CpOptions, Energy, optimize};
use cpmesh_plugin_honeycomb::{HoneycombOptions, honeycomb};
use cpmesh_plugin_trihex::{TriHexOptions, trihex};
use cpmesh_surface::demo::{Connectivity, demo_surface, disk_patch};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let faces: usize = args
        .iter()
        .position(|a| a == "--faces")
        .and_then(|i| args.get(i + 1))
        .map(|v| v.parse().expect("--faces takes a number"))
        .unwrap_or(100_000);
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

    let t0 = Instant::now();
    let h = honeycomb(&mesh, &HoneycombOptions::default()).expect("honeycomb");
    let total = t0.elapsed().as_secs_f64();
    let ht = &h.times;
    println!(
        "\nhoneycomb: {} panels, {} unknowns",
        h.panels.len(),
        h.faces + 3 * h.dual_faces.len()
    );
    println!(
        "| total | layout | evaluate | assemble | symbolic | numeric | solve | measure | rounds (iterations) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    println!(
        "| {total:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} |",
        ht.layout,
        ht.evaluate,
        ht.assemble,
        ht.symbolic,
        ht.numeric,
        ht.solve,
        ht.measure,
        h.rounds
            .iter()
            .map(|r| r.iterations.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "max quad non-planarity {:.2e}, max node axis distance {:.2e} L, max torsion {:.2e} deg",
        h.max_nonplanarity(),
        h.max_axis_distance(),
        h.max_torsion_deg()
    );

    let t0 = Instant::now();
    let th = trihex(&mesh, &TriHexOptions::default()).expect("tri-hex");
    let total = t0.elapsed().as_secs_f64();
    let tt = &th.times;
    println!(
        "\ntri-hex: {} polygons, {} unknowns",
        th.polygons.len(),
        3 * th.points.len()
    );
    println!(
        "| total | layout | evaluate | assemble | symbolic | numeric | solve | round measures | beams | rounds (iterations) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    println!(
        "| {total:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} |",
        tt.layout,
        tt.evaluate,
        tt.assemble,
        tt.symbolic,
        tt.numeric,
        tt.solve,
        tt.round_measures,
        tt.beams,
        th.rounds
            .iter()
            .map(|r| r.iterations.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "max hexagon non-planarity {:.2e}, largest shift {:.2} % of L",
        th.max_hexagon_nonplanarity(),
        100.0 * th.max_shift()
    );
}
