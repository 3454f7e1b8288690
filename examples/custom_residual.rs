//! How to write and solve a custom residual with cpmesh-lsq: fit a circle (centre cx, cy,
//! radius r) to noisy points. One block per point, one residual row
//! |p - c| - r, three variables, exact Jacobian.
//!
//! Run: `cargo run --release -p cpmesh-examples --example custom_residual`

use cpmesh_lsq::{Problem, ResidualFamily, SolverOptions, check_jacobian, solve};

/// Distance of each point to the circle (cx, cy, r) = (x[0], x[1], x[2]).
struct CircleFit {
    points: Vec<[f64; 2]>,
}

impl ResidualFamily for CircleFit {
    fn name(&self) -> &str {
        "circle_distance"
    }
    fn len(&self) -> usize {
        self.points.len()
    }
    fn rows(&self) -> usize {
        1
    }
    fn arity(&self) -> usize {
        3
    }
    fn variables(&self, _block: usize, vars: &mut [usize]) {
        // Every block touches the same three unknowns.
        vars.copy_from_slice(&[0, 1, 2]);
    }
    fn evaluate(&self, block: usize, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let [px, py] = self.points[block];
        let (dx, dy) = (px - x[0], py - x[1]);
        let d = (dx * dx + dy * dy).sqrt();
        r[0] = d - x[2];
        if let Some(j) = jac {
            // d|p - c|/dc = -(p - c)/|p - c|; d/dr = -1.
            j[0] = -dx / d;
            j[1] = -dy / d;
            j[2] = -1.0;
        }
    }
}

fn main() {
    // Points on the circle centred at (2, -1) with radius 3, with deterministic noise.
    let mut seed = 12345u64;
    let mut noise = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.05
    };
    let points: Vec<[f64; 2]> = (0..100)
        .map(|i| {
            let t = i as f64 * 0.0628;
            [
                2.0 + 3.0 * t.cos() + noise(),
                -1.0 + 3.0 * t.sin() + noise(),
            ]
        })
        .collect();
    let mut family = CircleFit { points };

    // Start from the centroid and a unit radius.
    let n = family.points.len() as f64;
    let cx = family.points.iter().map(|p| p[0]).sum::<f64>() / n;
    let cy = family.points.iter().map(|p| p[1]).sum::<f64>() / n;
    let mut x = vec![cx, cy, 1.0];

    let err = check_jacobian(&mut family, &x, 1e-6);
    println!("Jacobian check: max error {err:.2e}");
    assert!(
        err < 1e-6,
        "analytic Jacobian disagrees with finite differences"
    );

    let mut problem = Problem {
        n_variables: 3,
        families: vec![(Box::new(family), 1.0)],
        fixed: vec![],
        step_check: None,
    };
    let summary = match solve(&mut problem, &mut x, &SolverOptions::default()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("bad problem: {e}");
            std::process::exit(1);
        }
    };
    for h in &summary.history {
        println!(
            "iteration {:2}: cost {:.6e}, step {:.3e}, damping {:.1e}, {}",
            h.iteration,
            h.cost,
            h.step_norm,
            h.damping,
            if h.accepted { "accepted" } else { "rejected" }
        );
    }
    println!(
        "converged: {} ({:?}) after {} iterations, {} factorizations",
        summary.converged, summary.stop_reason, summary.iterations, summary.factorizations
    );
    println!(
        "cost {:.6e} -> {:.6e}",
        summary.initial_cost, summary.final_cost
    );
    for (name, cost) in &summary.family_costs {
        println!("  {name}: {cost:.6e}");
    }
    println!("centre ({:.4}, {:.4}), radius {:.4}", x[0], x[1], x[2]);
    println!(
        "time: total {:.4}s (evaluate {:.4}, assemble {:.4}, symbolic {:.4}, numeric {:.4}, solve {:.4})",
        summary.times.total,
        summary.times.evaluate,
        summary.times.assemble,
        summary.times.symbolic,
        summary.times.numeric,
        summary.times.solve
    );
}
