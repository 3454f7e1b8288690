//! Gap filling after the row packer: a 2D bottom-left placement into the free space
//! that rows leave on a sheet (above parts shorter than their row, above the last
//! row), across row boundaries.
//!
//! A part is tried at a ladder of heights y (the bottom margin, every placed part's
//! top plus spacing, and a grid of 1/[`Y_STEPS`] of the part's height); at each y
//! the exact forbidden shifts along x against every placed outline near that height
//! (the same closed-form capsule intervals the rows use) give the leftmost free x.
//! The lowest y with a free x wins, then the smallest x: bottom-left first. Parts
//! keep the orientations the rows allow them (turned in the plane, never mirrored).
//!
//! Two uses: after each sheet's rows, the smallest parts still waiting fill what the
//! rows left; after all sheets, the least full sheet is emptied into the others when
//! every one of its parts finds a place, which drops a sheet.

use super::{Shape, SheetPlan, VPlace, first_free_shift, forbidden_shifts};
use crate::geom::{P2, bounds};

/// Grid heights at which a part is tried besides the placed parts' tops: every
/// 1/[`Y_STEPS`] of the part's height or 1/(4 [`Y_STEPS`]) of the usable sheet height,
/// the larger (found places settle down exactly).
const Y_STEPS: f64 = 24.0;

/// Drop-and-slide rounds that settle a found place.
const SETTLE_STEPS: usize = 4;

/// A sheet's placed outlines in its virtual frame (rows along +x, stacked along +y).
#[derive(Clone)]
pub(super) struct FreeSheet {
    vw: f64,
    vh: f64,
    m: f64,
    s: f64,
    /// Placed outlines sorted by their lowest y, so a height band finds its items by
    /// binary search.
    items: Vec<Item>,
    /// The tallest item's height.
    tallest: f64,
    /// Usable area minus the part area already on the sheet.
    pub free_area: f64,
    pub part_area: f64,
}

#[derive(Clone)]
struct Item {
    pts: Vec<P2>,
    lo: P2,
    hi: P2,
}

/// Where a candidate goes: candidate index and the shift of its `pts`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Spot {
    pub k: usize,
    pub x: f64,
    pub y: f64,
}

impl Spot {
    pub fn vplace(&self, c: &Shape) -> VPlace {
        VPlace {
            angle: c.angle,
            t: [c.offset[0] + self.x, c.offset[1] + self.y],
        }
    }
}

impl FreeSheet {
    /// `s` is the spacing the rows used (spacing plus a hair for rounding).
    pub fn new(
        plan: &SheetPlan,
        outlines: &[&[P2]],
        areas: &[f64],
        vw: f64,
        vh: f64,
        m: f64,
        s: f64,
    ) -> Self {
        let mut f = FreeSheet {
            vw,
            vh,
            m,
            s,
            items: Vec::new(),
            tallest: 0.0,
            free_area: (vw - 2.0 * m) * (vh - 2.0 * m),
            part_area: 0.0,
        };
        for &(i, v) in &plan.places {
            let pts: Vec<P2> = outlines[i]
                .iter()
                .map(|&p| crate::geom::transform(p, v.angle, v.t))
                .collect();
            f.push(pts, areas[i]);
        }
        f
    }

    /// A sheet `w` × `h` in its own frame (not a row frame) holding the placed
    /// outlines `placed` with their `areas`; `s` as in [`FreeSheet::new`].
    pub fn from_placed(
        placed: Vec<Vec<P2>>,
        areas: &[f64],
        w: f64,
        h: f64,
        m: f64,
        s: f64,
    ) -> Self {
        let mut f = FreeSheet {
            vw: w,
            vh: h,
            m,
            s,
            items: Vec::new(),
            tallest: 0.0,
            free_area: (w - 2.0 * m) * (h - 2.0 * m),
            part_area: 0.0,
        };
        for (pts, &a) in placed.into_iter().zip(areas) {
            f.push(pts, a);
        }
        f
    }

    fn push(&mut self, pts: Vec<P2>, area: f64) {
        let (lo, hi) = bounds(&pts);
        self.tallest = self.tallest.max(hi[1] - lo[1]);
        let at = self.items.partition_point(|it| it.lo[1] <= lo[1]);
        self.items.insert(at, Item { pts, lo, hi });
        self.free_area -= area;
        self.part_area += area;
    }

    /// Records candidate `c` at `spot` as placed.
    pub fn add(&mut self, c: &Shape, spot: Spot, area: f64) {
        let pts = c
            .pts
            .iter()
            .map(|p| [p[0] + spot.x, p[1] + spot.y])
            .collect();
        self.push(pts, area);
    }

    /// The items that may reach into the height band (ylo, yhi).
    fn band(&self, ylo: f64, yhi: f64) -> &[Item] {
        let a = self
            .items
            .partition_point(|it| it.lo[1] < ylo - self.tallest);
        let b = self.items.partition_point(|it| it.lo[1] < yhi);
        &self.items[a..b.max(a)]
    }

    /// The bottom-left place of any of `cands`, or `None` if none fits anywhere.
    pub fn find(&self, cands: &[Shape], iv: &mut Vec<(f64, f64)>) -> Option<Spot> {
        super::count_evaluation();
        let eps = 1e-12 * (self.vw + self.vh);
        let mut best: Option<Spot> = None;
        let mut ys: Vec<f64> = Vec::new();
        for (k, c) in cands.iter().enumerate() {
            let (ymin, ymax) = (self.m, self.vh - self.m - c.h + eps);
            let xmax = self.vw - self.m - c.w + eps;
            if ymax < ymin || xmax < self.m {
                continue;
            }
            let ylimit = best.map_or(ymax, |b| b.y.min(ymax));
            ys.clear();
            ys.push(ymin);
            ys.extend(
                self.items
                    .iter()
                    .map(|it| it.hi[1] + self.s)
                    .filter(|&y| y > ymin && y <= ylimit),
            );
            // Found places settle down exactly, so the grid need not be fine.
            let step = (c.h / Y_STEPS)
                .max((self.vh - 2.0 * self.m) / (4.0 * Y_STEPS))
                .max(eps);
            let mut y = ymin + step;
            while y <= ylimit {
                ys.push(y);
                y += step;
            }
            ys.sort_by(f64::total_cmp);
            // Tops closer than a quarter step are one level (interlocked rows leave
            // every part's top at its own height; the found place settles anyway).
            let level = 0.25 * step;
            ys.dedup_by(|a, b| *a - *b <= level);
            for &y in &ys {
                if best.is_some_and(|b| y > b.y + eps) {
                    break;
                }
                if let Some(x) = self.leftmost(c, y, xmax, iv) {
                    let (x, y) = self.settle(c, x, y, xmax, iv);
                    if best.is_none_or(|b| y < b.y - eps || (y <= b.y + eps && x < b.x - eps)) {
                        best = Some(Spot { k, x, y });
                    }
                    break;
                }
            }
        }
        best
    }

    /// From a free place (x, y): alternately drops `c` straight down as far as it
    /// goes and slides it left, a few times, so it rests on what is below it.
    fn settle(
        &self,
        c: &Shape,
        mut x: f64,
        mut y: f64,
        xmax: f64,
        iv: &mut Vec<(f64, f64)>,
    ) -> (f64, f64) {
        for _ in 0..SETTLE_STEPS {
            let y2 = self.lowest(c, x, y, iv);
            let x2 = self.leftmost(c, y2, xmax, iv).unwrap_or(x).min(x);
            if y2 == y && x2 == x {
                break;
            }
            (x, y) = (x2, y2);
        }
        (x, y)
    }

    /// Lowest y' ≤ y with `c` free all the way from (x, y) down to (x, y'); (x, y) free.
    fn lowest(&self, c: &Shape, x: f64, y: f64, iv: &mut Vec<(f64, f64)>) -> f64 {
        // Along y in the frame with x and y swapped (a reflection keeps distances).
        let moved: Vec<P2> = c.pts.iter().map(|p| [p[1], p[0] + x]).collect();
        let (xlo, xhi) = (x - self.s, x + c.w + self.s);
        iv.clear();
        let mut fixed: Vec<P2> = Vec::new();
        for it in self.band(f64::NEG_INFINITY, y + c.h + self.s) {
            if it.hi[0] <= xlo || it.lo[0] >= xhi || it.lo[1] - self.s >= y + c.h {
                continue;
            }
            fixed.clear();
            fixed.extend(it.pts.iter().map(|p| [p[1], p[0]]));
            forbidden_shifts(&fixed, &moved, self.s, iv);
        }
        iv.iter()
            .filter(|&&(lo, _)| lo < y)
            .fold(self.m, |t, &(_, hi)| t.max(hi))
            .min(y)
    }

    /// Smallest x in [m, xmax] with `c` at (x, y) at least `s` from every item.
    fn leftmost(&self, c: &Shape, y: f64, xmax: f64, iv: &mut Vec<(f64, f64)>) -> Option<f64> {
        let (ylo, yhi) = (y - self.s, y + c.h + self.s);
        let moved: Vec<P2> = c.pts.iter().map(|p| [p[0], p[1] + y]).collect();
        iv.clear();
        for it in self.band(ylo, yhi) {
            if it.hi[1] <= ylo || it.lo[1] >= yhi {
                continue;
            }
            if it.hi[0] + self.s <= self.m || it.lo[0] - self.s - c.w >= xmax {
                continue;
            }
            forbidden_shifts(&it.pts, &moved, self.s, iv);
        }
        let t = first_free_shift(iv, self.m);
        (t <= xmax).then_some(t)
    }
}
