//! Deterministic sheet nesting, tailored to the near-congruent triangles of CP meshes.
//!
//! Parts are placed in rows ("shelves"), rows bottom to top, sheets in order. Every
//! part gets one or two candidate orientations; a triangle with rotation allowed is
//! turned so that its longest edge lies on the row's baseline, either apex up or
//! turned by 180° (apex down, base on top). Each candidate is slid along the row
//! towards the parts already in it until its convex hull is exactly `spacing` from
//! theirs (the distance between convex sets is convex in the slide, so a golden
//! section plus a bisection finds that point), and the candidate reaching less far
//! right wins. Consecutive triangles therefore alternate up and down and share a
//! slanted edge, kerf apart, pairing into near-parallelograms. Other parts are
//! turned to their minimum-area rectangle (long side along the row) and slid the
//! same way. Rows run along the sheet's width or its height, whichever needs fewer
//! sheets (then less used area).
//!
//! Why not a nesting crate: u-nesting 0.28 (MIT) was tried on 100 near-equilateral
//! triangles on one 25 × 12.5 sheet: bottom-left fill placed 45 of them (36 %
//! utilization) in 0.2 ms, the NFP-guided strategy 93 (74.5 %) in 6.9 s; 1000 parts
//! would take over a minute against the pipeline's 5 s budget. jagua-rs 2.0 is a
//! collision-detection engine without a placement heuristic of its own. This
//! packer places 1000 triangles in well under a second at 80–90 % use.

use crate::geom::{P2, bounds, convex_hull, min_area_rotation, polygon_distance, transform};
use crate::{FabError, FlatPart};
use std::f64::consts::{FRAC_PI_2, PI};

/// Sheet size and spacing, in model units.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SheetSpec {
    pub width: f64,
    pub height: f64,
    /// Border left free on every side.
    pub margin: f64,
    /// Minimum distance between parts (kerf plus tolerance).
    pub spacing: f64,
    /// Parts may be rotated by any angle in the plane (never mirrored).
    pub allow_rotation: bool,
}

impl Default for SheetSpec {
    /// A 2500 × 1250 sheet with 10 margin and 3 kerf, scaled by 1/100: the default
    /// model (a bump ≈ 50 units across, triangles ≈ 2.4 units on a side) then reads
    /// as decimetres of a pavilion cut from standard sheets.
    fn default() -> Self {
        Self {
            width: 25.0,
            height: 12.5,
            margin: 0.1,
            spacing: 0.03,
            allow_rotation: true,
        }
    }
}

impl SheetSpec {
    pub fn validate(&self) -> Result<(), FabError> {
        let bad = |m: String| Err(FabError::InvalidOption(m));
        for (name, v) in [
            ("sheet width", self.width),
            ("sheet height", self.height),
            ("margin", self.margin),
            ("spacing", self.spacing),
        ] {
            if !v.is_finite() || v < 0.0 {
                return bad(format!("{name} must be a finite number >= 0, got {v}"));
            }
        }
        if self.width <= 2.0 * self.margin || self.height <= 2.0 * self.margin {
            return bad(format!(
                "margin {} leaves no usable area on a {} x {} sheet",
                self.margin, self.width, self.height
            ));
        }
        Ok(())
    }

    /// Area inside the margins of one sheet.
    pub fn usable_area(&self) -> f64 {
        (self.width - 2.0 * self.margin) * (self.height - 2.0 * self.margin)
    }
}

/// Where one part goes: sheet point = R(rotation) · part point + (x, y).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Placement {
    /// 0-based sheet index.
    pub sheet: usize,
    pub x: f64,
    pub y: f64,
    /// Radians counter-clockwise about the part's own origin, applied before the shift.
    pub rotation: f64,
}

impl Placement {
    pub fn apply(&self, p: P2) -> P2 {
        transform(p, self.rotation, [self.x, self.y])
    }

    /// Rotation in degrees, in (−180, 180].
    pub fn rotation_deg(&self) -> f64 {
        let d = self.rotation.to_degrees();
        if d <= -180.0 { d + 360.0 } else { d }
    }
}

/// Direction of the rows on the sheets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum RowDirection {
    /// Rows along x (the sheet width), stacked upwards from the bottom margin.
    AlongWidth,
    /// Rows along y, top to bottom, stacked rightwards from the left margin.
    AlongHeight,
}

/// The result of [`nest`]: one placement per part, in the parts' order.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Layout {
    pub spec: SheetSpec,
    pub sheets: usize,
    pub placements: Vec<Placement>,
    pub rows: RowDirection,
}

/// Material use of a layout.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LayoutStats {
    pub sheets: usize,
    pub parts: usize,
    /// Sum of the part outline areas.
    pub part_area: f64,
    /// (width − 2 margin) × (height − 2 margin).
    pub usable_sheet_area: f64,
    /// part_area / (sheets × usable_sheet_area): what is bought against what is used.
    pub material_use: f64,
    /// Per sheet, the rectangle from the usable area's lower-left corner to the
    /// largest x and y any part on it reaches; summed over the sheets. The rest of
    /// the last sheet counts as offcut that can be reused.
    pub used_area: f64,
    /// part_area / used_area.
    pub used_area_material_use: f64,
}

impl Layout {
    /// The outline of `part` (the part with index `i`) as placed on its sheet.
    pub fn placed_outline(&self, part: &FlatPart, i: usize) -> Vec<P2> {
        let pl = &self.placements[i];
        part.outline.iter().map(|&p| pl.apply(p)).collect()
    }

    /// Indices of the parts on sheet `sheet`, in part order.
    pub fn parts_on_sheet(&self, sheet: usize) -> impl Iterator<Item = usize> + '_ {
        self.placements
            .iter()
            .enumerate()
            .filter(move |(_, p)| p.sheet == sheet)
            .map(|(i, _)| i)
    }

    pub fn stats(&self, parts: &[FlatPart]) -> LayoutStats {
        let part_area: f64 = parts.iter().map(FlatPart::area).sum();
        let usable = self.spec.usable_area();
        let m = self.spec.margin;
        let mut reach = vec![[m, m]; self.sheets];
        for (i, part) in parts.iter().enumerate() {
            let s = self.placements[i].sheet;
            let (_, hi) = bounds(&self.placed_outline(part, i));
            reach[s] = [reach[s][0].max(hi[0]), reach[s][1].max(hi[1])];
        }
        let used_area: f64 = reach.iter().map(|r| (r[0] - m) * (r[1] - m)).sum();
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { 0.0 };
        LayoutStats {
            sheets: self.sheets,
            parts: parts.len(),
            part_area,
            usable_sheet_area: usable,
            material_use: ratio(part_area, self.sheets as f64 * usable),
            used_area,
            used_area_material_use: ratio(part_area, used_area),
        }
    }
}

/// A candidate orientation: `pts = R(angle) · hull + offset` has its bounds' minimum at 0.
#[derive(Debug, Clone)]
struct Shape {
    angle: f64,
    offset: P2,
    pts: Vec<P2>,
    w: f64,
    h: f64,
}

impl Shape {
    fn new(hull: &[P2], angle: f64) -> Self {
        let r: Vec<P2> = hull
            .iter()
            .map(|&p| transform(p, angle, [0.0; 2]))
            .collect();
        let (lo, hi) = bounds(&r);
        let pts = r.iter().map(|p| [p[0] - lo[0], p[1] - lo[1]]).collect();
        Shape {
            angle,
            offset: [-lo[0], -lo[1]],
            pts,
            w: hi[0] - lo[0],
            h: hi[1] - lo[1],
        }
    }
}

/// The candidate orientations of a part, most preferred first.
/// A part longer than the usable row (`uw`) but short enough across it is turned by 90°.
fn candidates(part: &FlatPart, allow_rotation: bool, uw: f64, uh: f64) -> Vec<Shape> {
    let hull = convex_hull(&part.outline);
    if !allow_rotation {
        return vec![Shape::new(&hull, 0.0)];
    }
    let base = if part.outline.len() == 3 {
        // Longest edge on the baseline; the first longest on ties (deterministic).
        let o = &part.outline;
        let mut best = (0.0, 0usize);
        for i in 0..3 {
            let (a, b) = (o[i], o[(i + 1) % 3]);
            let l = (b[0] - a[0]).hypot(b[1] - a[1]);
            if l > best.0 * (1.0 + 1e-12) {
                best = (l, i);
            }
        }
        let (a, b) = (o[best.1], o[(best.1 + 1) % 3]);
        let dir = [b[0] - a[0], b[1] - a[1]];
        // Outlines are counter-clockwise, so after this turn the apex is above the base.
        let a = -dir[1].atan2(dir[0]);
        if crate::geom::signed_area(o) < 0.0 {
            a + PI
        } else {
            a
        }
    } else {
        min_area_rotation(&part.outline)
    };
    let first = Shape::new(&hull, base);
    if first.w > uw && first.h <= uw && first.w <= uh {
        return vec![
            Shape::new(&hull, base + FRAC_PI_2),
            Shape::new(&hull, base - FRAC_PI_2),
        ];
    }
    vec![first, Shape::new(&hull, base + PI)]
}

/// A part placed in the virtual frame (rows along +x, stacked along +y).
#[derive(Debug, Clone, Copy)]
struct VPlace {
    sheet: usize,
    angle: f64,
    t: P2,
}

struct RowItem {
    pts: Vec<P2>,
    maxx: f64,
}

struct Packer {
    vw: f64,
    vh: f64,
    m: f64,
    /// Spacing plus a hair, so rounding in re-applying placements never eats kerf.
    s: f64,
    sheet: usize,
    sheet_empty: bool,
    row_y: f64,
    row_h: f64,
    row: Vec<RowItem>,
}

impl Packer {
    /// Smallest x shift of `shape` (at height `y`) so that it is at least `s` right of
    /// every row item it could touch, and never left of the margin.
    fn slide(&self, shape: &Shape, y: f64) -> f64 {
        let mut t = self.m;
        for item in self.row.iter().rev() {
            if item.maxx + self.s <= t {
                continue;
            }
            if let Some(t2) = self.clear_of(item, shape, y) {
                t = t.max(t2);
            }
        }
        t
    }

    /// The right end of the set of shifts at which `shape` comes closer than `s` to
    /// `item` (`None` if it never does). d(t) is convex: golden section for its
    /// minimum, then bisection for where it climbs back to `s`.
    fn clear_of(&self, item: &RowItem, shape: &Shape, y: f64) -> Option<f64> {
        let at = |t: f64| -> f64 {
            let moved: Vec<P2> = shape.pts.iter().map(|p| [p[0] + t, p[1] + y]).collect();
            polygon_distance(&item.pts, &moved)
        };
        let (ilo, _) = bounds(&item.pts);
        let (mut a, mut b) = (ilo[0] - shape.w - self.s, item.maxx + self.s);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
        let (mut fc, mut fd) = (at(c), at(d));
        for _ in 0..80 {
            if fc <= fd {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = at(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = at(d);
            }
            if fc < self.s || fd < self.s || b - a < 1e-12 * (1.0 + b.abs()) {
                break;
            }
        }
        let (mut lo, best) = if fc <= fd { (c, fc) } else { (d, fd) };
        if best >= self.s {
            return None;
        }
        // At hi the x-gap alone is ≥ s, so d(hi) ≥ s: the bracket is valid.
        let mut hi = item.maxx + self.s;
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if at(mid) < self.s {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(hi)
    }

    fn new_row(&mut self) {
        if !self.row.is_empty() {
            self.row_y += self.row_h + self.s;
        }
        self.row.clear();
        self.row_h = 0.0;
    }

    fn new_sheet(&mut self) {
        self.sheet += 1;
        self.sheet_empty = true;
        self.row_y = self.m;
        self.row_h = 0.0;
        self.row.clear();
    }

    fn place(&mut self, id: &str, cands: &[Shape]) -> Result<VPlace, FabError> {
        let eps = 1e-12 * (self.vw + self.vh);
        loop {
            let mut best: Option<(f64, usize, f64)> = None;
            for (k, c) in cands.iter().enumerate() {
                if self.row_y + c.h > self.vh - self.m + eps {
                    continue;
                }
                let t = self.slide(c, self.row_y);
                let right = t + c.w;
                if right > self.vw - self.m + eps {
                    continue;
                }
                // A later candidate must be clearly better to win: ties keep the preference.
                if best.is_none_or(|(r, _, _)| right < r - eps) {
                    best = Some((right, k, t));
                }
            }
            if let Some((_, k, t)) = best {
                let c = &cands[k];
                let pts: Vec<P2> = c
                    .pts
                    .iter()
                    .map(|p| [p[0] + t, p[1] + self.row_y])
                    .collect();
                self.row.push(RowItem { pts, maxx: t + c.w });
                self.row_h = self.row_h.max(c.h);
                self.sheet_empty = false;
                return Ok(VPlace {
                    sheet: self.sheet,
                    angle: c.angle,
                    t: [c.offset[0] + t, c.offset[1] + self.row_y],
                });
            }
            if self.row.is_empty() {
                if self.sheet_empty {
                    let c = &cands[0];
                    return Err(FabError::PartTooLarge {
                        id: id.to_owned(),
                        width: c.w,
                        height: c.h,
                    });
                }
                self.new_sheet();
            } else {
                self.new_row();
            }
        }
    }
}

/// Pack in a virtual sheet `vw` wide (row length) and `vh` high.
fn pack(
    parts: &[FlatPart],
    spec: &SheetSpec,
    vw: f64,
    vh: f64,
) -> Result<(Vec<VPlace>, usize), FabError> {
    let scale = vw.max(vh);
    let mut packer = Packer {
        vw,
        vh,
        m: spec.margin,
        s: spec.spacing * (1.0 + 1e-9) + 1e-12 * scale,
        sheet: 0,
        sheet_empty: true,
        row_y: spec.margin,
        row_h: 0.0,
        row: Vec::new(),
    };
    let (uw, uh) = (vw - 2.0 * spec.margin, vh - 2.0 * spec.margin);
    let cands: Vec<Vec<Shape>> = parts
        .iter()
        .map(|p| candidates(p, spec.allow_rotation, uw, uh))
        .collect();
    // Tallest first, so every row holds parts of similar height (ties: input order).
    let mut order: Vec<usize> = (0..parts.len()).collect();
    order.sort_by(|&a, &b| cands[b][0].h.total_cmp(&cands[a][0].h).then(a.cmp(&b)));
    let mut out = vec![
        VPlace {
            sheet: 0,
            angle: 0.0,
            t: [0.0; 2]
        };
        parts.len()
    ];
    for &i in &order {
        out[i] = packer.place(&parts[i].id, &cands[i])?;
    }
    let sheets = if parts.is_empty() {
        0
    } else {
        packer.sheet + 1
    };
    Ok((out, sheets))
}

/// Lays `parts` out on sheets of `spec`. Every part is placed exactly once, inside
/// the margins, at least `spacing` from every other part (tested with an exact
/// polygon distance). Deterministic: the same parts give the same layout.
pub fn nest(parts: &[FlatPart], spec: &SheetSpec) -> Result<Layout, FabError> {
    spec.validate()?;
    for p in parts {
        if p.outline.len() < 3
            || p.outline
                .iter()
                .any(|q| !q[0].is_finite() || !q[1].is_finite())
        {
            return Err(FabError::InvalidInput(format!(
                "part {} has no valid outline (needs 3+ finite points)",
                p.id
            )));
        }
    }
    let (w, h) = (spec.width, spec.height);
    let along_w = pack(parts, spec, w, h);
    let along_h = if spec.allow_rotation && w != h {
        Some(pack(parts, spec, h, w))
    } else {
        None
    };
    let make = |(vp, sheets): (Vec<VPlace>, usize), dir: RowDirection| -> Layout {
        let placements = vp
            .iter()
            .map(|v| match dir {
                RowDirection::AlongWidth => Placement {
                    sheet: v.sheet,
                    x: v.t[0],
                    y: v.t[1],
                    rotation: normalize(v.angle),
                },
                // Virtual (u, v) → sheet (v, H − u): a quarter turn clockwise.
                RowDirection::AlongHeight => Placement {
                    sheet: v.sheet,
                    x: v.t[1],
                    y: h - v.t[0],
                    rotation: normalize(v.angle - FRAC_PI_2),
                },
            })
            .collect();
        Layout {
            spec: spec.clone(),
            sheets,
            placements,
            rows: dir,
        }
    };
    match (along_w, along_h) {
        (Ok(a), Some(Ok(b))) => {
            let la = make(a, RowDirection::AlongWidth);
            let lb = make(b, RowDirection::AlongHeight);
            let (sa, sb) = (la.stats(parts), lb.stats(parts));
            if (sb.sheets, sb.used_area) < (sa.sheets, sa.used_area * (1.0 - 1e-9)) {
                Ok(lb)
            } else {
                Ok(la)
            }
        }
        (Ok(a), _) => Ok(make(a, RowDirection::AlongWidth)),
        (Err(_), Some(Ok(b))) => Ok(make(b, RowDirection::AlongHeight)),
        (Err(e), _) => Err(e),
    }
}

fn normalize(a: f64) -> f64 {
    let (s, c) = a.sin_cos();
    s.atan2(c)
}
