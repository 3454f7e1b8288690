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
//! The second move, tried first after every change, drains one of the emptiest
//! sheets ([`drain`]): each of its parts goes bottom-left into a hole of another
//! sheet at any of a set of angles (each long hull edge along each side of the sheet,
//! and a 15° grid: the row nester's gap fill knows only the rows' two orientations),
//! with the exact forbidden shifts of the gap fill, so kerf and margins hold exactly;
//! the move is kept only when the sheet empties. Each orientation tried counts as a
//! place search against the budget; sheets of more than [`DRAIN_MAX_PARTS`] parts
//! are not drained, and one attempt spends at most 1/[`DRAIN_SHARE`] of the budget.
//!
//! What was taken from jagua-rs and sparrow (read for this, not depended on): sparrow
//! improves a complete layout under a fixed budget and keeps the best, and steers
//! with a deterministic seeded generator so a run can be repeated; its separator moves
//! items by overlap minimisation in a strip, which does not apply to fixed sheets
//! with an exact kerf, so the moves here are whole re-nests of a few sheets by the
//! exact packer, and the budget is counted in part-place evaluations, not time.

use std::time::{Duration, Instant};

use super::fill::FreeSheet;
use super::{
    Layout, NestOptions, NestProgress, Placement, Rotation, Shape, SheetSpec, StockSheet, Tweak,
    construct_tweaked, kerf, normalize,
};
use crate::FlatPart;
use crate::geom::P2;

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
    let shapes: Vec<Vec<Shape>> = parts
        .iter()
        .map(|p| free_shapes(p, spec.rotation))
        .collect();
    // The layout changed since the emptiest sheets were last drained.
    let mut drain_due = true;
    loop {
        let n = cur.sheets;
        let spent = super::evaluations() - evals0;
        if n < 2
            || spent >= budget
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
        if drain_due {
            drain_due = false;
            // Each drain may spend a share of the whole budget, so that re-nests
            // keep most of it where sheets are too full to drain.
            let drained = by_fill
                .iter()
                .take(DRAIN_TRIES)
                .filter(|&&e| {
                    cur.placements.iter().filter(|p| p.sheet == e).count() <= DRAIN_MAX_PARTS
                })
                .find_map(|&e| {
                    let spent = super::evaluations() - evals0;
                    let mut left = (budget - spent.min(budget)).min(budget / DRAIN_SHARE);
                    drain(&cur, parts, &areas, spec, &shapes, e, &mut left)
                });
            if let Some(l) = drained {
                cur = l;
                drain_due = true;
                fails = 0;
                let bought = cur.sheet_sizes.iter().map(|s| s[0] * s[1]).sum();
                progress(NestProgress::Improved {
                    sheets: cur.sheets,
                    bought_area: bought,
                });
                continue;
            }
        }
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
            tall_rows: rng.below(2) == 1,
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
        drain_due = true;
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

/// How many of the emptiest sheets a drain tries (each after every change).
const DRAIN_TRIES: usize = 3;

/// A sheet with more parts is not drained: the holes of full sheets take a few parts,
/// not a sheet of them (the default panels' least full sheet holds 28 at 71 %), and
/// each part costs a search over every other sheet.
const DRAIN_MAX_PARTS: usize = 40;

/// Each drain attempt may spend at most 1/DRAIN_SHARE of the improvement's budget.
const DRAIN_SHARE: u64 = 8;

/// Angles of a fixed grid every free placement tries besides the edge-aligned ones.
const ANGLE_GRID: usize = 24;

/// Edges of a part's convex hull that are aligned with the sheet's sides, longest first.
const ALIGNED_EDGES: usize = 6;

/// The orientations a part may take when it is put into the holes of a finished
/// layout: with any angle allowed, each of its longest hull edges along each of the
/// four sides of the sheet (on the bottom, on the left, ...) and a grid of
/// [`ANGLE_GRID`] angles; with half turns 0° and 180°; else as drawn.
pub(super) fn free_shapes(part: &FlatPart, rotation: Rotation) -> Vec<Shape> {
    let o = &part.outline;
    let mut angles: Vec<f64> = match rotation {
        Rotation::Off => vec![0.0],
        Rotation::HalfTurns => vec![0.0, std::f64::consts::PI],
        Rotation::Any => {
            let hull = crate::geom::convex_hull(o);
            let n = hull.len();
            let mut edges: Vec<(f64, f64)> = (0..n)
                .map(|i| {
                    let (a, b) = (hull[i], hull[(i + 1) % n]);
                    (
                        (b[0] - a[0]).hypot(b[1] - a[1]),
                        -(b[1] - a[1]).atan2(b[0] - a[0]),
                    )
                })
                .collect();
            edges.sort_by(|a, b| b.0.total_cmp(&a.0));
            let mut v = Vec::new();
            for &(_, a) in edges.iter().take(ALIGNED_EDGES) {
                for q in 0..4 {
                    v.push(normalize(a + q as f64 * std::f64::consts::FRAC_PI_2));
                }
            }
            let step = std::f64::consts::TAU / ANGLE_GRID as f64;
            v.extend((0..ANGLE_GRID).map(|k| normalize(k as f64 * step)));
            v
        }
    };
    // Orientations closer than a micro-radian are one.
    angles.sort_by(f64::total_cmp);
    angles.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
    if angles.len() > 1
        && (angles[0] + std::f64::consts::TAU - angles[angles.len() - 1]).abs() < 1e-6
    {
        angles.pop();
    }
    angles.into_iter().map(|a| Shape::new(o, a)).collect()
}

/// Sheet `target` of `cur` emptied into the holes of the other sheets: every part of
/// it, largest first, goes to the bottom-left place, at any orientation of
/// `shapes[part]`, on the first other sheet with room (the exact forbidden shifts of
/// the gap fill keep the spacing and the margins). `None` when a part finds no place
/// or the search spends `budget` (place searches, one per orientation tried).
fn drain(
    cur: &Layout,
    parts: &[FlatPart],
    areas: &[f64],
    spec: &SheetSpec,
    shapes: &[Vec<Shape>],
    target: usize,
    budget: &mut u64,
) -> Option<Layout> {
    let n = cur.sheets;
    let mut on: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, pl) in cur.placements.iter().enumerate() {
        on[pl.sheet].push(i);
    }
    let mut frees: Vec<Option<FreeSheet>> = (0..n)
        .map(|j| {
            (j != target).then(|| {
                let [w, h] = cur.sheet_sizes[j];
                let placed: Vec<Vec<P2>> = on[j]
                    .iter()
                    .map(|&i| cur.placed_outline(&parts[i], i))
                    .collect();
                let a: Vec<f64> = on[j].iter().map(|&i| areas[i]).collect();
                FreeSheet::from_placed(placed, &a, w, h, spec.margin, kerf(spec, w, h))
            })
        })
        .collect();
    let mut items = on[target].clone();
    items.sort_by(|&a, &b| areas[b].total_cmp(&areas[a]).then(a.cmp(&b)));
    let mut moved: Vec<(usize, Placement)> = Vec::new();
    let mut iv = Vec::new();
    for &i in &items {
        let mut found = None;
        for (j, f) in frees.iter_mut().enumerate() {
            let Some(f) = f else { continue };
            if f.free_area < areas[i] {
                continue;
            }
            let cost = shapes[i].len() as u64;
            if *budget < cost {
                return None;
            }
            *budget -= cost;
            for _ in 1..cost {
                super::count_evaluation();
            }
            if let Some(spot) = f.find(&shapes[i], &mut iv) {
                let c = &shapes[i][spot.k];
                f.add(c, spot, areas[i]);
                let v = spot.vplace(c);
                found = Some(Placement {
                    sheet: j,
                    x: v.t[0],
                    y: v.t[1],
                    rotation: normalize(v.angle),
                });
                break;
            }
        }
        moved.push((i, found?));
    }
    let mut out = cur.clone();
    for (i, pl) in moved {
        out.placements[i] = pl;
    }
    for pl in &mut out.placements {
        if pl.sheet > target {
            pl.sheet -= 1;
        }
    }
    out.sheet_sizes.remove(target);
    out.rows.remove(target);
    out.sheets -= 1;
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{bounds, polygon_distance};
    use crate::nest::{construct, tests::panels};

    /// Every part inside its sheet's margins and at least the spacing from every other
    /// part of its sheet (exact polygon distance; 1e-9 of the sheet size for rounding).
    fn assert_valid(layout: &Layout, parts: &[FlatPart]) {
        let spec = &layout.spec;
        let placed: Vec<Vec<P2>> = (0..parts.len())
            .map(|i| layout.placed_outline(&parts[i], i))
            .collect();
        for (i, poly) in placed.iter().enumerate() {
            let s = layout.placements[i].sheet;
            assert!(s < layout.sheets);
            let [w, h] = layout.sheet_sizes[s];
            let tol = 1e-9 * w.max(h);
            let (lo, hi) = bounds(poly);
            assert!(
                lo[0] >= spec.margin - tol
                    && lo[1] >= spec.margin - tol
                    && hi[0] <= w - spec.margin + tol
                    && hi[1] <= h - spec.margin + tol,
                "part {i} outside the margins"
            );
            for j in i + 1..parts.len() {
                if layout.placements[j].sheet == s {
                    let d = polygon_distance(poly, &placed[j]);
                    assert!(d >= spec.spacing - tol, "parts {i} and {j} are {d} apart");
                }
            }
        }
    }

    fn spec() -> SheetSpec {
        SheetSpec {
            width: 3.0,
            height: 1.5,
            margin: 0.01,
            spacing: 0.003,
            rotation: Rotation::Any,
        }
    }

    /// A layout of `parts` with `extra` alone on one more sheet, at the margin corner.
    fn with_extra_sheet(parts: &mut Vec<FlatPart>, extra: FlatPart) -> Layout {
        let spec = spec();
        let mut l = construct(parts, &spec, &[], &mut |_| {}).unwrap();
        let (lo, _) = bounds(&extra.outline);
        l.placements.push(Placement {
            sheet: l.sheets,
            x: spec.margin - lo[0],
            y: spec.margin - lo[1],
            rotation: 0.0,
        });
        l.sheet_sizes.push([spec.width, spec.height]);
        l.rows.push(l.rows[0]);
        l.sheets += 1;
        parts.push(extra);
        l
    }

    /// A small part alone on a sheet goes into a hole of the others: the sheet is
    /// dropped, every part keeps its kerf and margins, and the same input drains the
    /// same way twice.
    #[test]
    fn a_drained_sheet_keeps_every_kerf() {
        let mut parts = panels(60, 0.5);
        let small = panels(1, 0.12).pop().unwrap();
        let l = with_extra_sheet(&mut parts, small);
        assert_valid(&l, &parts);
        let areas: Vec<f64> = parts.iter().map(FlatPart::area).collect();
        let shapes: Vec<Vec<Shape>> = parts
            .iter()
            .map(|p| free_shapes(p, Rotation::Any))
            .collect();
        let target = l.sheets - 1;
        let mut budget = u64::MAX;
        let d = drain(&l, &parts, &areas, &spec(), &shapes, target, &mut budget)
            .expect("a 0.12 m triangle fits a hole of the 0.5 m rows");
        assert_eq!(d.sheets, l.sheets - 1);
        assert_valid(&d, &parts);
        let mut budget = u64::MAX;
        let again = drain(&l, &parts, &areas, &spec(), &shapes, target, &mut budget).unwrap();
        assert_eq!(d, again);
    }

    /// A part larger than any hole leaves its sheet where it is.
    #[test]
    fn a_part_without_a_hole_keeps_its_sheet() {
        let mut parts = panels(60, 0.5);
        let large = panels(1, 1.4).pop().unwrap();
        let l = with_extra_sheet(&mut parts, large);
        let areas: Vec<f64> = parts.iter().map(FlatPart::area).collect();
        let shapes: Vec<Vec<Shape>> = parts
            .iter()
            .map(|p| free_shapes(p, Rotation::Any))
            .collect();
        let mut budget = u64::MAX;
        let target = l.sheets - 1;
        assert!(drain(&l, &parts, &areas, &spec(), &shapes, target, &mut budget).is_none());
    }
}
