//! The anytime improvement after the constructive start: a local search over sheet
//! assignments that re-nests a few sheets at a time.
//!
//! A move pools the parts of one of the emptiest sheets and of one to three other
//! sheets, and lays the pool out again with the constructive packer under another
//! part order (tallest first with noise on the heights) and look-ahead, on the stock
//! the other sheets leave. The move is kept when the pool needs fewer sheets, or as
//! many sheets but less bought area, or the same of both with the slack more
//! concentrated (a larger sum over the pool's sheets of the squared use, the
//! classic bin-packing fitness): that drains the emptiest sheet step by step until a
//! move re-nests it away. Every kept layout is a layout the constructive packer made,
//! so kerf, margins, arcs, no mirroring and the half-turn pairs hold as they do there,
//! and the sheet count and bought area never grow.
//!
//! What was taken from jagua-rs and sparrow (read for this, not depended on): sparrow
//! improves a complete layout under a fixed budget and keeps the best, and steers
//! with a deterministic seeded generator so a run can be repeated; its separator moves
//! items by overlap minimisation in a strip, which does not apply to fixed sheets
//! with an exact kerf, so the moves here are whole re-nests of a few sheets by the
//! exact packer, and the budget is counted in part-place evaluations, not time.

use std::time::{Duration, Instant};

use super::{Layout, NestOptions, NestProgress, SheetSpec, StockSheet, Tweak, construct_tweaked};
use crate::FlatPart;

/// A move failing this many times in a row (and at least this many per sheet) ends
/// the phase early: nothing improves any more.
const PATIENCE: usize = 60;
const PATIENCE_PER_SHEET: usize = 3;

/// Relative noise on the heights of the tallest-first order, one picked per move.
const NOISES: [f64; 4] = [0.03, 0.08, 0.15, 0.3];
/// Row look-ahead, one picked per move (the constructive start uses 6).
const LOOKAHEADS: [usize; 4] = [3, 6, 6, 10];

/// splitmix64: small, fast, and the same numbers on every platform.
pub(super) struct SplitMix(u64);

impl SplitMix {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in 0..n (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// A number in [0, 1) from `seed` and `i`, the same on every platform.
pub(super) fn unit_hash(seed: u64, i: u64) -> f64 {
    let mut r = SplitMix::new(seed ^ i.wrapping_mul(0xD6E8_FEB8_6659_FD93));
    (r.next() >> 11) as f64 / (1u64 << 53) as f64
}

/// What a set of sheets costs: sheets, bought area, and the fitness Σ use².
#[derive(Debug, Clone, Copy)]
struct Cost {
    sheets: usize,
    bought: f64,
    fitness: f64,
}

impl Cost {
    fn of(sizes: &[[f64; 2]], part_area: &[f64]) -> Self {
        Cost {
            sheets: sizes.len(),
            bought: sizes.iter().map(|s| s[0] * s[1]).sum(),
            fitness: sizes
                .iter()
                .zip(part_area)
                .map(|(s, a)| (a / (s[0] * s[1])).powi(2))
                .sum(),
        }
    }

    /// Fewer sheets, else less bought area, else a larger fitness.
    fn better_than(&self, o: &Cost) -> bool {
        let tol = 1e-9;
        if self.sheets != o.sheets {
            return self.sheets < o.sheets;
        }
        if self.bought < o.bought * (1.0 - tol) {
            return true;
        }
        self.bought <= o.bought * (1.0 + tol) && self.fitness > o.fitness * (1.0 + tol)
    }
}

/// Part area on every sheet of `layout`.
fn sheet_part_area(layout: &Layout, areas: &[f64]) -> Vec<f64> {
    let mut a = vec![0.0; layout.sheets];
    for (pl, &ar) in layout.placements.iter().zip(areas) {
        a[pl.sheet] += ar;
    }
    a
}

/// The stock list with the sheets outside `pool` taken out of the limited counts.
fn stock_for_pool(stock: &[StockSheet], layout: &Layout, pool: &[usize]) -> Vec<StockSheet> {
    let mut out = stock.to_vec();
    for (s, size) in layout.sheet_sizes.iter().enumerate() {
        if pool.contains(&s) {
            continue;
        }
        if let Some(e) = out
            .iter_mut()
            .find(|e| [e.width, e.height] == *size && e.count.is_some())
        {
            e.count = e.count.map(|c| c.saturating_sub(1));
        }
    }
    out.retain(|e| e.count != Some(0));
    out
}

/// `layout` with the sheets of `pool` replaced by `relaid` (a layout of `pool_parts`,
/// in their order): the other sheets keep their order, the new ones follow.
fn merge(layout: &Layout, pool: &[usize], pool_parts: &[usize], relaid: &Layout) -> Layout {
    let mut new_index = vec![usize::MAX; layout.sheets];
    let mut sheet_sizes = Vec::new();
    let mut rows = Vec::new();
    for s in 0..layout.sheets {
        if !pool.contains(&s) {
            new_index[s] = sheet_sizes.len();
            sheet_sizes.push(layout.sheet_sizes[s]);
            rows.push(layout.rows[s]);
        }
    }
    let base = sheet_sizes.len();
    sheet_sizes.extend_from_slice(&relaid.sheet_sizes);
    rows.extend_from_slice(&relaid.rows);
    let mut placements = layout.placements.clone();
    for pl in &mut placements {
        if new_index[pl.sheet] != usize::MAX {
            pl.sheet = new_index[pl.sheet];
        }
    }
    for (k, &i) in pool_parts.iter().enumerate() {
        let p = relaid.placements[k];
        placements[i] = super::Placement {
            sheet: base + p.sheet,
            ..p
        };
    }
    Layout {
        spec: layout.spec.clone(),
        sheets: sheet_sizes.len(),
        sheet_sizes,
        rows,
        placements,
        row_packer_sheets: layout.row_packer_sheets,
    }
}

/// Improves `start` within `options`' evaluation budget and time limit (see the
/// module doc); returns a layout never worse than `start`.
pub(super) fn improve(
    start: Layout,
    parts: &[FlatPart],
    spec: &SheetSpec,
    stock: &[StockSheet],
    options: &NestOptions,
    progress: &mut dyn FnMut(NestProgress),
) -> Layout {
    let t0 = Instant::now();
    let limit = Duration::from_secs_f64(options.time_limit.clamp(0.0, 1e7));
    let budget = options.evaluations();
    let evals0 = super::evaluations();
    let default_stock = [StockSheet {
        width: spec.width,
        height: spec.height,
        count: None,
    }];
    let stock = if stock.is_empty() {
        &default_stock[..]
    } else {
        stock
    };
    let areas: Vec<f64> = parts.iter().map(FlatPart::area).collect();
    let mut rng = SplitMix::new(options.seed);
    let mut cur = start;
    let mut fails = 0usize;
    loop {
        let n = cur.sheets;
        if n < 2
            || super::evaluations() - evals0 >= budget
            || fails >= PATIENCE.max(PATIENCE_PER_SHEET * n)
            || t0.elapsed() >= limit
        {
            break;
        }
        let part_area = sheet_part_area(&cur, &areas);
        let fill: Vec<f64> = (0..n)
            .map(|s| part_area[s] / (cur.sheet_sizes[s][0] * cur.sheet_sizes[s][1]))
            .collect();
        let mut by_fill: Vec<usize> = (0..n).collect();
        by_fill.sort_by(|&a, &b| fill[a].total_cmp(&fill[b]).then(a.cmp(&b)));
        let mut pool = vec![by_fill[rng.below(2.min(n))]];
        let partners = 1 + rng.below(3.min(n - 1));
        while pool.len() < 1 + partners {
            let s = rng.below(n);
            if !pool.contains(&s) {
                pool.push(s);
            }
        }
        pool.sort_unstable();
        let pool_parts: Vec<usize> = (0..parts.len())
            .filter(|&i| pool.contains(&cur.placements[i].sheet))
            .collect();
        let sub: Vec<FlatPart> = pool_parts.iter().map(|&i| parts[i].clone()).collect();
        let tweak = Tweak {
            noise: NOISES[rng.below(NOISES.len())],
            seed: rng.next(),
            lookahead: LOOKAHEADS[rng.below(LOOKAHEADS.len())],
            // One packing per move: the budget buys more moves than a second
            // size choice per move would.
            trial_fill: false,
        };
        let sub_stock = stock_for_pool(stock, &cur, &pool);
        let Ok(relaid) = construct_tweaked(&sub, spec, &sub_stock, &tweak, &mut |_| {}) else {
            fails += 1;
            continue;
        };
        let old_sizes: Vec<[f64; 2]> = pool.iter().map(|&s| cur.sheet_sizes[s]).collect();
        let old_area: Vec<f64> = pool.iter().map(|&s| part_area[s]).collect();
        let old = Cost::of(&old_sizes, &old_area);
        let sub_areas: Vec<f64> = sub.iter().map(FlatPart::area).collect();
        let new = Cost::of(&relaid.sheet_sizes, &sheet_part_area(&relaid, &sub_areas));
        if !new.better_than(&old) {
            fails += 1;
            continue;
        }
        fails = 0;
        let strictly = new.sheets < old.sheets || new.bought < old.bought * (1.0 - 1e-9);
        cur = merge(&cur, &pool, &pool_parts, &relaid);
        if strictly {
            let bought = cur.sheet_sizes.iter().map(|s| s[0] * s[1]).sum();
            progress(NestProgress::Improved {
                sheets: cur.sheets,
                bought_area: bought,
            });
        }
    }
    cur
}
