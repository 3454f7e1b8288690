//! Times the circle constructions on a large converged CP mesh (default: a bump patch
//! with 129 rings, 99 846 faces), phase by phase, and prints a table.
//!
//!     cargo run --release -p cpmesh-circles --example bench [-- RINGS]

use std::time::Instant;

use cpmesh_circles::arcs::{
    gap_splines, mean_edge_length, panel_pieces, panel_seam_gap, spline_quality,
};
use cpmesh_circles::fixtures::{TestSurface, cp_mesh};
use cpmesh_circles::gaps::{GapMethod, gap_circles};
use cpmesh_circles::pattern::contact_pattern;
use cpmesh_mesh::Topology;
use rayon::prelude::*;

fn main() {
    let rings: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("RINGS"))
        .unwrap_or(129);
    let t = Instant::now();
    let cp = cp_mesh(TestSurface::Bump, rings, 1).expect("CP mesh");
    println!(
        "CP mesh: {} faces, {} vertices, δ_bp {:.1e}, optimized in {:.2} s (not part of the stages)",
        cp.triangles.len(),
        cp.positions.len(),
        cp.quality.delta_bp,
        t.elapsed().as_secs_f64()
    );
    println!("threads: {}", rayon::current_num_threads());
    println!("| phase | seconds | items | largest error |");
    println!("|---|---|---|---|");
    let t = Instant::now();
    let topo = Topology::new(cp.positions.len(), &cp.triangles).unwrap();
    println!(
        "| topology | {:.3} | {} edges | |",
        t.elapsed().as_secs_f64(),
        topo.n_edges()
    );
    let t = Instant::now();
    let p = contact_pattern(&cp, &topo, 0).unwrap();
    let worst = p.faces.iter().map(|f| f.concyclicity).fold(0.0, f64::max);
    println!(
        "| pattern.contacts (colouring, faces, measures) | {:.3} | {} faces | concyclicity {worst:.1e} |",
        t.elapsed().as_secs_f64(),
        p.faces.len()
    );
    for m in [
        GapMethod::Tangent,
        GapMethod::Contacts,
        GapMethod::SpherePlane,
    ] {
        let t = Instant::now();
        let cs = gap_circles(&cp, &topo, m).unwrap();
        let worst = cs.iter().map(|c| c.error).fold(0.0, f64::max);
        println!(
            "| circles.gaps {} | {:.3} | {} circles | {worst:.2e} |",
            m.name(),
            t.elapsed().as_secs_f64(),
            cs.len()
        );
    }
    let t = Instant::now();
    let splines = gap_splines(&cp, &topo);
    let t_build = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let h = mean_edge_length(&cp, &topo);
    let q = spline_quality(&cp, &splines, h);
    let t_measure = t.elapsed().as_secs_f64();
    let arcs: usize = splines.iter().map(|s| s.arcs.len()).sum();
    println!(
        "| ornaments.arcs 3D splines | {t_build:.3} | {arcs} arcs | junction {:.1e}° |",
        q.junction_angle_deg
    );
    println!(
        "| ornaments.arcs measures | {t_measure:.3} | | gap {:.1e} |",
        q.junction_gap_rel
    );
    let t = Instant::now();
    let pieces: Vec<_> = (0..cp.triangles.len())
        .into_par_iter()
        .map(|f| panel_pieces(&cp, &topo, f))
        .collect();
    let t_pieces = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let seam = panel_seam_gap(&cp, &topo, &pieces, h);
    println!(
        "| ornaments.arcs panel pieces | {t_pieces:.3} | {} pieces | |",
        pieces.iter().map(|p| p.len()).sum::<usize>()
    );
    println!(
        "| ornaments.arcs seam check | {:.3} | | seam {seam:.1e} |",
        t.elapsed().as_secs_f64()
    );
}
