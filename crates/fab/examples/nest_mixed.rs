//! Speed benchmark of the constructive nester at building scale: 4 489 mixed triangular
//! panels of 0.6–1.5 m edges on the three trade stock formats (3000 × 1500,
//! 2500 × 1250, 2000 × 1000 mm, all unlimited), 10 mm margin, 3 mm kerf, in metres.
//!
//!     cargo run --release -p cpmesh-fab --example nest_mixed -- [PARTS] [TIME_LIMIT_S] [SIDE_M]
//!
//! Prints the time of every phase (as the progress callback reports them), the sheets
//! per size and the bought-area use. The parts stand in for the panels of a 20 m roof
//! remeshed at about 1 m: every triangle has its own shape (angles 35°–95°), so rows
//! of congruent pairs are rare, which is what made this job slow.

use std::time::Instant;

use cpmesh_fab::{FlatPart, NestOptions, NestProgress, SheetSpec, StockSheet, nest_stock_with};

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` near-equilateral triangles of about `side` (±15 %), like CP panels.
pub fn cp_triangles(n: usize, side: f64, seed: u64) -> Vec<FlatPart> {
    let mut r = Lcg(seed);
    (0..n)
        .map(|i| {
            let l = side * (0.85 + 0.3 * r.next());
            let apex = [l * (0.4 + 0.2 * r.next()), l * (0.8 + 0.1 * r.next())];
            FlatPart {
                id: format!("P{:04}", i + 1),
                kind: "panel".into(),
                outline: vec![[0.0, 0.0], [l, 0.0], apex],
                engrave_circles: vec![],
                engrave_lines: vec![],
                drill_marks: vec![],
                flatness_error: 0.0,
                arcs: Vec::new(),
            }
        })
        .collect()
}

/// `n` triangles with a longest edge of 0.6–1.5 m and the apex anywhere that keeps
/// every angle between about 35° and 95°.
pub fn mixed_triangles(n: usize, seed: u64) -> Vec<FlatPart> {
    let mut r = Lcg(seed);
    (0..n)
        .map(|i| {
            let l = 0.6 + 0.9 * r.next();
            let apex = [l * (0.3 + 0.4 * r.next()), l * (0.45 + 0.45 * r.next())];
            FlatPart {
                id: format!("P{:04}", i + 1),
                kind: "panel".into(),
                outline: vec![[0.0, 0.0], [l, 0.0], apex],
                engrave_circles: vec![],
                engrave_lines: vec![],
                drill_marks: vec![],
                flatness_error: 0.0,
                arcs: Vec::new(),
            }
        })
        .collect()
}

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(4489, |s| s.parse().expect("PARTS"));
    let time_limit: Option<f64> = args.next().map(|s| s.parse().expect("TIME_LIMIT_S"));
    // A third argument: near-equilateral panels of that side instead of mixed ones.
    let parts = match args.next() {
        Some(side) => cp_triangles(n, side.parse().expect("SIDE_M"), 28),
        None => mixed_triangles(n, 28),
    };
    let spec = SheetSpec {
        width: 3.0,
        height: 1.5,
        margin: 0.01,
        spacing: 0.003,
        rotation: cpmesh_fab::Rotation::Any,
    };
    let stock: Vec<StockSheet> = [[3.0, 1.5], [2.5, 1.25], [2.0, 1.0]]
        .iter()
        .map(|s| StockSheet {
            width: s[0],
            height: s[1],
            count: None,
        })
        .collect();
    let mut options = NestOptions::default();
    if let Some(t) = time_limit {
        options.time_limit = t;
    }
    let t0 = Instant::now();
    let mut last = t0;
    let mut phase = String::from("start");
    let layout = nest_stock_with(&parts, &spec, &stock, &options, &mut |p| {
        if let NestProgress::Phase(name) = p {
            let now = Instant::now();
            println!("{phase:<32} {:8.2} s", (now - last).as_secs_f64());
            phase = name.to_string();
            last = now;
        }
    })
    .expect("nests");
    println!("{phase:<32} {:8.2} s", last.elapsed().as_secs_f64());
    let secs = t0.elapsed().as_secs_f64();
    let st = layout.stats(&parts);
    let mut per_size: Vec<([f64; 2], usize)> = Vec::new();
    for s in &layout.sheet_sizes {
        match per_size.iter_mut().find(|(z, _)| z == s) {
            Some((_, c)) => *c += 1,
            None => per_size.push((*s, 1)),
        }
    }
    println!(
        "{n} mixed panels: {} sheets ({per_size:?}), bound {}, bought use {:.1} %, {secs:.2} s",
        st.sheets,
        st.sheets_lower_bound,
        100.0 * st.bought_material_use
    );
}
