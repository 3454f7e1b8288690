//! Deterministic true-shape sheet nesting, tailored to the near-congruent parts of CP meshes.
//!
//! Parts are placed in rows ("shelves"), rows bottom to top. Every part gets one or two
//! candidate orientations; a triangle with rotation allowed is turned so that its
//! longest edge lies on the row's baseline, apex up or turned by 180° (apex down).
//! Each candidate slides along the row to the first position where its actual outline
//! (not its convex hull) is at least `spacing` from every outline already in the row,
//! and the candidate reaching less far right wins. Consecutive triangles therefore
//! alternate up and down and share a slanted edge, kerf apart: they pair into
//! parallelograms, and a part also drops into a gap left earlier in the row.
//!
//! The free positions along a row are exact: for two segments, the shifts at which
//! they come closer than `spacing` form one interval (their distance is convex in the
//! shift), bounded by where an endpoint of one reaches the `spacing` capsule of the
//! other, which is a closed-form line–capsule intersection. The union over all edge
//! pairs (and the shifts where one outline lies inside the other) is what a part may
//! not take.
//!
//! A row takes, of the next few parts in order, the one that lengthens it least per
//! unit of its area, so complementary triangles follow each other; when none of them
//! fits, a smaller part from further back closes the row's end.
//!
//! Rows interlock: a row's baseline is the spacing above the highest part placed so
//! far, a part slides along it against the row's parts where they lie, then drops
//! straight down to its first contact with the parts below (a part shorter than its
//! row leaves room above it that the next row's parts sink into), and a part that
//! dropped slides left and drops again a few times to rest in the corner it found.
//! A part fits the sheet when it rests below the sheet's top. The previous row packer
//! (below) keeps its parts on the baseline.
//!
//! Sheets are filled one at a time. For each sheet every stock size still available is
//! tried with rows along its width and along its height; parts too tall for what is
//! left of a sheet wait for the next one while shorter ones fill it. A sheet that takes
//! all remaining parts is chosen smallest; otherwise the trial with the highest part
//! area per sheet area wins. With several stock sizes, that layout and the one on the
//! largest unlimited size alone both have every sheet whose parts fit one smaller
//! available size laid out again on the smallest such size, and the one buying less
//! area is kept. Then the sheet-by-sheet choice runs again with every trial's rows
//! given the gap fill below before the trials are compared (the use compared is the
//! sheet's final use), and that layout replaces the first when it needs no more
//! sheets, buys no more area and is better in one of them (on 1 m panels on the trade
//! formats, where every size holds one row, it buys 4 % less area on a quarter fewer
//! sheets). With one unlimited size, the previous row
//! packer (one row direction for all sheets, each part right of the row, no waiting)
//! is run too and kept if it needs fewer sheets, so nesting never needs more sheets
//! than it did; [`Layout::row_packer_sheets`] records its count.
//!
//! After each sheet's rows, a 2D bottom-left pass (module `fill`) puts the shortest
//! waiting parts into the free space the rows left (above parts shorter than their
//! row, above the last row, across row boundaries), with the same exact forbidden
//! shifts; after all sheets, the least full sheets are emptied into the others when
//! every one of their parts finds such a place, which drops a sheet.
//!
//! Triangles of about one height that may turn freely ([`rows_of_one_height`]) are
//! nested twice: as above, and with every sheet
//! also trying rows of triangles turned onto the edge that makes them as tall as r
//! equal rows of the sheet allow (r from the parts' median height, [`tall_set`]):
//! three rows of 0.43 m on their longest edges leave a 0.2 m band of a 1.48 m usable
//! height that no triangle fits, the same triangles on a shorter edge fill it. The
//! layout with fewer sheets (then less bought area) is kept, so the second run never
//! makes a job worse.
//!
//! All of the above is the constructive start ([`nest_stock`]). [`nest_stock_with`]
//! follows it with an improvement phase (module `improve`): a local search that
//! re-nests one of the emptiest sheets with a few others under other part orders and
//! keeps what needs fewer sheets or less bought area, and empties the least full
//! sheets into the holes of the others with the parts at free angles, bounded by a
//! count of place searches derived from its time limit, so its output is repeatable.
//!
//! Why no nesting crate (checked again with `cargo info`, 2026-12-15): jagua-rs 2.0
//! (MPL-2.0, needs Rust 1.90 against this workspace's 1.85) is a collision-detection
//! engine for irregular cutting and packing without a placement strategy of its own;
//! sparrow, the strip-packing optimizer built on it, is not on crates.io (the crate of
//! that name is an unrelated database) and improves one strip over minutes rather
//! than filling bins in seconds; u-nesting 0.28 (MIT) placed 45 of 100
//! near-equilateral triangles on one sheet with bottom-left fill (36 %) and 93
//! (74.5 %) in 6.9 s with its NFP-guided strategy, against the 10 000 parts in
//! ≤ 10 s asked of this packer (3.3 s measured, see the `nest_bench` example).

mod improve;
mod sheet_sizes;

use crate::geom::{P2, bounds, min_area_rotation, transform};
use crate::{FabError, FlatPart};
use std::f64::consts::{FRAC_PI_2, PI};

mod fill;
use fill::FreeSheet;

/// Default sheet size and spacing, in model units.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SheetSpec {
    pub width: f64,
    pub height: f64,
    /// Border left free on every side.
    pub margin: f64,
    /// Minimum distance between parts (kerf plus tolerance).
    pub spacing: f64,
    /// How parts may be turned in the plane (never mirrored).
    pub rotation: Rotation,
}

/// How the nester may turn parts in the plane; parts are never mirrored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub enum Rotation {
    /// Any angle (the nester tries the few that suit each part and its row).
    #[default]
    Any,
    /// 0° and 180° only: a grain or print direction that must stay along the sheet,
    /// or the ESICUP instances, which allow exactly these.
    HalfTurns,
    /// As drawn (0° only).
    Off,
}

impl Rotation {
    /// Parts may take any angle, quarter turns among them (rows along the sheet's
    /// height, parts turned to fit).
    pub fn any_angle(self) -> bool {
        self == Rotation::Any
    }
}

impl Default for SheetSpec {
    /// A 2500 × 1250 sheet with 10 margin and 3 kerf, scaled by 1/100 (the size of
    /// the library's examples and tests; the `fab.sheets` stage has its own defaults).
    fn default() -> Self {
        Self {
            width: 25.0,
            height: 12.5,
            margin: 0.1,
            spacing: 0.03,
            rotation: Rotation::Any,
        }
    }
}

/// One entry of a stock list: a sheet size and how many such sheets there are.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StockSheet {
    pub width: f64,
    pub height: f64,
    /// `None`: as many as needed.
    pub count: Option<usize>,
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
        self.check_size(self.width, self.height)
    }

    fn check_size(&self, w: f64, h: f64) -> Result<(), FabError> {
        if !(w.is_finite() && h.is_finite()) || w <= 2.0 * self.margin || h <= 2.0 * self.margin {
            return Err(FabError::InvalidOption(format!(
                "margin {} leaves no usable area on a {w} x {h} sheet",
                self.margin
            )));
        }
        Ok(())
    }

    /// Area inside the margins of one default-size sheet.
    pub fn usable_area(&self) -> f64 {
        self.usable_area_of([self.width, self.height])
    }

    /// Area inside the margins of a sheet of `size`.
    pub fn usable_area_of(&self, size: [f64; 2]) -> f64 {
        (size[0] - 2.0 * self.margin) * (size[1] - 2.0 * self.margin)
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

    /// `arc` as placed: centre moved like a point, both angles turned by the rotation
    /// (placements never mirror, so the arc stays counter-clockwise).
    pub fn apply_arc(&self, arc: &crate::PartArc) -> crate::PartArc {
        crate::PartArc {
            centre: self.apply(arc.centre),
            start: arc.start + self.rotation,
            end: arc.end + self.rotation,
            ..*arc
        }
    }

    /// Rotation in degrees, in (−180, 180].
    pub fn rotation_deg(&self) -> f64 {
        let d = self.rotation.to_degrees();
        if d <= -180.0 { d + 360.0 } else { d }
    }
}

/// Direction of the rows on a sheet.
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
    /// Width and height of every sheet.
    pub sheet_sizes: Vec<[f64; 2]>,
    /// Row direction of every sheet.
    pub rows: Vec<RowDirection>,
    pub placements: Vec<Placement>,
    /// Sheets the previous row packer (one row direction for all sheets, each part
    /// right of the row, no waiting) needs on the first unlimited stock size, when
    /// the stock has one.
    pub row_packer_sheets: Option<usize>,
}

/// Material use of a layout.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LayoutStats {
    pub sheets: usize,
    pub parts: usize,
    /// Sum of the part outline areas.
    pub part_area: f64,
    /// Sum over the sheets of the area inside their margins.
    pub usable_sheet_area: f64,
    /// Sum over the sheets of their whole area (what is bought).
    pub bought_area: f64,
    /// part_area / usable_sheet_area.
    pub material_use: f64,
    /// part_area / bought_area.
    pub bought_material_use: f64,
    /// ⌈part_area / usable area of the largest sheet⌉: no nesting can need fewer sheets.
    pub sheets_lower_bound: usize,
    /// A sharper bound that counts the spacing ([`kerf_lower_bound`]): no nesting that
    /// keeps every part `spacing` from every other can need fewer sheets.
    pub sheets_kerf_bound: usize,
    /// Per sheet, the rectangle from the usable area's lower-left corner to the
    /// largest x and y any part on it reaches; summed over the sheets. The rest of
    /// the last sheet counts as offcut that can be reused.
    pub used_area: f64,
    /// part_area / used_area.
    pub used_area_material_use: f64,
}

/// Material use of one sheet.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SheetUse {
    pub width: f64,
    pub height: f64,
    pub parts: usize,
    pub part_area: f64,
    /// part_area / the sheet's whole area.
    pub use_fraction: f64,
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

    /// Per sheet: size, part count, part area and use of the sheet's whole area.
    pub fn sheet_use(&self, parts: &[FlatPart]) -> Vec<SheetUse> {
        let mut out: Vec<SheetUse> = self
            .sheet_sizes
            .iter()
            .map(|s| SheetUse {
                width: s[0],
                height: s[1],
                parts: 0,
                part_area: 0.0,
                use_fraction: 0.0,
            })
            .collect();
        for (p, pl) in parts.iter().zip(&self.placements) {
            out[pl.sheet].parts += 1;
            out[pl.sheet].part_area += p.area();
        }
        for u in &mut out {
            u.use_fraction = u.part_area / (u.width * u.height);
        }
        out
    }

    pub fn stats(&self, parts: &[FlatPart]) -> LayoutStats {
        let part_area: f64 = parts.iter().map(FlatPart::area).sum();
        let usable: f64 = self
            .sheet_sizes
            .iter()
            .map(|&s| self.spec.usable_area_of(s))
            .sum();
        let bought: f64 = self.sheet_sizes.iter().map(|s| s[0] * s[1]).sum();
        let m = self.spec.margin;
        let mut reach = vec![[m, m]; self.sheets];
        for (i, part) in parts.iter().enumerate() {
            let s = self.placements[i].sheet;
            let (_, hi) = bounds(&self.placed_outline(part, i));
            reach[s] = [reach[s][0].max(hi[0]), reach[s][1].max(hi[1])];
        }
        let used_area: f64 = reach.iter().map(|r| (r[0] - m) * (r[1] - m)).sum();
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { 0.0 };
        let largest = self
            .sheet_sizes
            .iter()
            .map(|&s| self.spec.usable_area_of(s))
            .fold(0.0, f64::max);
        LayoutStats {
            sheets: self.sheets,
            parts: parts.len(),
            part_area,
            usable_sheet_area: usable,
            bought_area: bought,
            material_use: ratio(part_area, usable),
            bought_material_use: ratio(part_area, bought),
            sheets_lower_bound: if largest > 0.0 {
                (part_area / largest * (1.0 - 1e-12)).ceil() as usize
            } else {
                0
            },
            sheets_kerf_bound: kerf_lower_bound(parts, &self.spec, &self.sheet_sizes),
            used_area,
            used_area_material_use: ratio(part_area, used_area),
        }
    }
}

/// The fewest sheets of the largest of `sizes` that can hold `parts` with `spec`'s
/// spacing s and margins, by area with the kerf counted exactly: parts at least s
/// apart have disjoint neighbourhoods of radius s/2 (each point of the plane is within
/// s/2 of at most one part), and each neighbourhood lies inside the usable rectangle
/// grown by s/2. For a convex part of area A and perimeter L the neighbourhood's area
/// is exactly A + L s/2 + π s²/4 (Steiner's formula); a non-convex part counts with
/// its area alone (its neighbourhood holds at least the part). The grown usable
/// rectangle of u × v has the area u v + s (u + v) + π s²/4. So
/// ⌈Σ parts' neighbourhoods / one grown rectangle⌉ sheets at least (also with mixed
/// sizes, every sheet being at most the largest).
pub fn kerf_lower_bound(parts: &[FlatPart], spec: &SheetSpec, sizes: &[[f64; 2]]) -> usize {
    let r = 0.5 * spec.spacing;
    let disk = std::f64::consts::PI * r * r;
    let grown = sizes
        .iter()
        .map(|s| {
            let (u, v) = (s[0] - 2.0 * spec.margin, s[1] - 2.0 * spec.margin);
            u * v + 2.0 * r * (u + v) + disk
        })
        .fold(0.0, f64::max);
    if grown <= 0.0 {
        return 0;
    }
    let need: f64 = parts
        .iter()
        .map(|p| {
            let a = p.area();
            if crate::geom::is_convex(&p.outline) {
                let n = p.outline.len();
                let perimeter: f64 = (0..n)
                    .map(|i| {
                        let (a, b) = (p.outline[i], p.outline[(i + 1) % n]);
                        (b[0] - a[0]).hypot(b[1] - a[1])
                    })
                    .sum();
                a + r * perimeter + disk
            } else {
                a
            }
        })
        .sum();
    // A hair under the quotient so that rounding never raises the bound.
    (need / grown * (1.0 - 1e-12)).ceil() as usize
}

/// A candidate orientation: `pts = R(angle) · outline + offset` has its bounds' minimum at 0.
#[derive(Debug, Clone)]
struct Shape {
    angle: f64,
    offset: P2,
    pts: Vec<P2>,
    w: f64,
    h: f64,
}

impl Shape {
    fn new(outline: &[P2], angle: f64) -> Self {
        let r: Vec<P2> = outline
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

/// The turn that puts a triangle's longest edge on the baseline, apex up (the first
/// longest on ties), or a part's minimum-area rectangle's long side along x.
fn base_angle(part: &FlatPart) -> f64 {
    let o = &part.outline;
    if o.len() != 3 {
        return min_area_rotation(o);
    }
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
    let a = -dir[1].atan2(dir[0]);
    // Counter-clockwise outlines have the apex above the base after this turn.
    if crate::geom::signed_area(o) < 0.0 {
        a + PI
    } else {
        a
    }
}

/// The candidate orientations of a part on a row `uw` long with `uh` of height
/// available, most preferred first. A part longer than the row but short enough
/// across it is turned by 90°.
fn candidates(part: &FlatPart, rotation: Rotation, uw: f64, uh: f64) -> Vec<Shape> {
    match rotation {
        Rotation::Off => return vec![Shape::new(&part.outline, 0.0)],
        Rotation::HalfTurns => {
            return vec![
                Shape::new(&part.outline, 0.0),
                Shape::new(&part.outline, PI),
            ];
        }
        Rotation::Any => {}
    }
    let base = base_angle(part);
    let first = Shape::new(&part.outline, base);
    if first.w > uw && first.h <= uw && first.w <= uh {
        return vec![
            Shape::new(&part.outline, base + FRAC_PI_2),
            Shape::new(&part.outline, base - FRAC_PI_2),
        ];
    }
    vec![first, Shape::new(&part.outline, base + PI)]
}

/// For the sheet size and row direction of `base`: every triangle turned onto the
/// edge that makes it tallest within the height of r equal rows, r being how many
/// rows of the parts' median height (on their longest edge) the sheet holds
/// ([`tall_candidates`]); `None` when that changes no part.
fn tall_set(
    parts: &[FlatPart],
    spec: &SheetSpec,
    stock: &[StockSheet],
    base: &((usize, RowDirection), Vec<Vec<Shape>>),
) -> Option<Vec<Vec<Shape>>> {
    let ((k, d), cands) = base;
    let (vw, vh) = virtual_size([stock[*k].width, stock[*k].height], *d);
    let (uw, uh) = (vw - 2.0 * spec.margin, vh - 2.0 * spec.margin);
    let mut heights: Vec<f64> = cands.iter().map(|c| c[0].h).collect();
    heights.sort_by(f64::total_cmp);
    let median = heights[heights.len() / 2];
    let rows = ((uh + spec.spacing) / (median + spec.spacing)).floor();
    if rows < 1.0 {
        return None;
    }
    let target = (uh - (rows - 1.0) * spec.spacing) / rows;
    let set: Vec<Vec<Shape>> = parts
        .iter()
        .map(|p| tall_candidates(p, spec.rotation, uw, uh, target))
        .collect();
    let changed = set
        .iter()
        .zip(cands)
        .any(|(a, b)| (a[0].angle - b[0].angle).abs() > 1e-9);
    changed.then_some(set)
}

/// Like [`candidates`], but a triangle lies on the edge that makes it as tall as
/// possible without exceeding `target` (the height of one of r equal rows on the
/// sheet): rows of such parts fill the sheet's height where rows on the longest edge
/// leave a band too low for another row. Other parts, and triangles lower than the
/// target on no edge, keep [`candidates`].
fn tall_candidates(
    part: &FlatPart,
    rotation: Rotation,
    uw: f64,
    uh: f64,
    target: f64,
) -> Vec<Shape> {
    let o = &part.outline;
    if o.len() != 3 || !rotation.any_angle() {
        return candidates(part, rotation, uw, uh);
    }
    let area = crate::geom::signed_area(o).abs();
    let mut best: Option<(f64, usize)> = None;
    for i in 0..3 {
        let (a, b) = (o[i], o[(i + 1) % 3]);
        let h = 2.0 * area / (b[0] - a[0]).hypot(b[1] - a[1]);
        if h <= target && best.is_none_or(|(bh, _)| h > bh) {
            best = Some((h, i));
        }
    }
    let Some((_, i)) = best else {
        return candidates(part, rotation, uw, uh);
    };
    let (a, b) = (o[i], o[(i + 1) % 3]);
    let mut angle = -(b[1] - a[1]).atan2(b[0] - a[0]);
    if crate::geom::signed_area(o) < 0.0 {
        angle += PI;
    }
    let first = Shape::new(o, angle);
    if first.w > uw {
        return candidates(part, rotation, uw, uh);
    }
    vec![first, Shape::new(o, angle + PI)]
}

/// The x-range of the points of the horizontal line at height `y` closer than `s` to
/// segment `ab` (the capsule around it); `None` if the line misses the capsule.
fn capsule_span(a: P2, b: P2, s: f64, y: f64) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for c in [a, b] {
        let dy = y - c[1];
        if dy.abs() < s {
            let dx = (s * s - dy * dy).sqrt();
            lo = lo.min(c[0] - dx);
            hi = hi.max(c[0] + dx);
        }
    }
    // The band: 0 ≤ (q − a)·d ≤ |d|² and |d × (q − a)| < s |d|, both linear in q.x.
    let d = [b[0] - a[0], b[1] - a[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    if l2 > 0.0 {
        let dy = y - a[1];
        // proj(x) = d.x (x − a.x) + d.y dy ∈ [0, l2]
        let proj = linear_range(d[0], d[1] * dy - d[0] * a[0], 0.0, l2);
        // cross(x) = d.x dy − d.y (x − a.x) ∈ (−s|d|, s|d|)
        let sl = s * l2.sqrt();
        let cross = linear_range(-d[1], d[0] * dy + d[1] * a[0], -sl, sl);
        if let (Some(p), Some(c)) = (proj, cross) {
            let (l, h) = (p.0.max(c.0), p.1.min(c.1));
            if l < h {
                lo = lo.min(l);
                hi = hi.max(h);
            }
        }
    }
    (lo < hi).then_some((lo, hi))
}

/// {x : lo ≤ α x + β ≤ hi} as an x-range (infinite when α = 0 and β is inside).
fn linear_range(alpha: f64, beta: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
    if alpha == 0.0 {
        return (lo <= beta && beta <= hi).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let (x0, x1) = ((lo - beta) / alpha, (hi - beta) / alpha);
    Some((x0.min(x1), x0.max(x1)))
}

/// x-ranges where the horizontal line at `y` is inside `poly` (even-odd crossings).
fn scanline_inside(poly: &[P2], y: f64, out: &mut Vec<(f64, f64)>) {
    let mut xs: Vec<f64> = Vec::new();
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > y) != (b[1] > y) {
            xs.push(a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
        }
    }
    xs.sort_by(f64::total_cmp);
    for pair in xs.chunks_exact(2) {
        out.push((pair[0], pair[1]));
    }
}

/// The open intervals of shifts t at which `moving + (t, 0)` comes closer than `s`
/// to `fixed` (or overlaps it), appended to `out`.
fn forbidden_shifts(fixed: &[P2], moving: &[P2], s: f64, out: &mut Vec<(f64, f64)>) {
    let (nf, nm) = (fixed.len(), moving.len());
    for i in 0..nf {
        let (a, b) = (fixed[i], fixed[(i + 1) % nf]);
        let (ylo, yhi) = (a[1].min(b[1]) - s, a[1].max(b[1]) + s);
        for j in 0..nm {
            let (c, d) = (moving[j], moving[(j + 1) % nm]);
            if c[1].max(d[1]) < ylo || c[1].min(d[1]) > yhi {
                continue;
            }
            // One interval per segment pair: the hull of the endpoint-capsule pieces.
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for p in [a, b] {
                if let Some((x0, x1)) = capsule_span(c, d, s, p[1]) {
                    lo = lo.min(p[0] - x1);
                    hi = hi.max(p[0] - x0);
                }
            }
            for p in [c, d] {
                if let Some((x0, x1)) = capsule_span(a, b, s, p[1]) {
                    lo = lo.min(x0 - p[0]);
                    hi = hi.max(x1 - p[0]);
                }
            }
            if lo < hi {
                out.push((lo, hi));
            }
        }
    }
    // One outline wholly inside the other, away from its edges.
    let start = out.len();
    scanline_inside(fixed, moving[0][1], out);
    for k in start..out.len() {
        out[k] = (out[k].0 - moving[0][0], out[k].1 - moving[0][0]);
    }
    let start = out.len();
    scanline_inside(moving, fixed[0][1], out);
    for k in start..out.len() {
        out[k] = (fixed[0][0] - out[k].1, fixed[0][0] - out[k].0);
    }
}

/// The smallest shift ≥ `start` outside every open interval of `iv` (sorted here).
fn first_free_shift(iv: &mut [(f64, f64)], start: f64) -> f64 {
    iv.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut t = start;
    for &(lo, hi) in iv.iter() {
        if lo >= t {
            break;
        }
        t = t.max(hi);
    }
    t
}

/// A part placed in the virtual frame of one sheet (rows along +x, stacked along +y).
#[derive(Debug, Clone, Copy)]
struct VPlace {
    angle: f64,
    t: P2,
}

/// How a sheet is filled.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FillRules {
    /// A part may take the first free position of the row (else: right of every part).
    gaps: bool,
    /// A part too tall for what is left waits for the next sheet (else the sheet ends).
    defer: bool,
    /// With `gaps`: how many of the next parts a row looks at for the one that fits best.
    lookahead: usize,
    /// Each part drops from its row onto the parts below it (rows interlock), else it
    /// stays on its row's baseline.
    interlock: bool,
}

/// One sheet being filled, in its virtual frame `vw` × `vh`.
struct SheetFill<'a> {
    vw: f64,
    vh: f64,
    m: f64,
    /// Spacing plus a hair, so rounding in re-applying placements never eats kerf.
    s: f64,
    rules: FillRules,
    /// The current row (and where the previous one starts).
    row: Row,
    /// Every part of the sheet where it lies (below its baseline when it dropped); the
    /// current row's parts, which a part slides against along the baseline, are
    /// `rested[row.from..]`.
    rested: Vec<RestedItem>,
    /// The highest top of the sheet's parts (the next row's baseline is the spacing
    /// above it, so a part on the baseline is clear of every placed part).
    sheet_top: f64,
    scratch: &'a mut Vec<(f64, f64)>,
    /// Parts placed so far: the state a failed place search depends on.
    version: u64,
}

/// The row being filled on a sheet.
#[derive(Clone, Copy)]
struct Row {
    /// The baseline: parts slide along it before they drop.
    y: f64,
    h: f64,
    /// The lowest top of the row's parts.
    low_top: f64,
    /// Where in `rested` the row starts.
    from: usize,
    /// Where in `rested` the previous row starts, and its baseline: every part before
    /// it ends at least the spacing below that baseline, so a part that stays above
    /// it needs to be checked against the last two rows only.
    near_from: usize,
    near_floor: f64,
}

impl Row {
    /// The first row of a sheet, on the margin.
    fn first(margin: f64) -> Row {
        Row {
            y: margin,
            h: 0.0,
            low_top: f64::INFINITY,
            from: 0,
            near_from: 0,
            near_floor: margin,
        }
    }

    /// The row after this one, on baseline `y`, its parts from `rested[from..]`.
    fn next(&self, y: f64, from: usize) -> Row {
        Row {
            y,
            from,
            near_from: self.from,
            near_floor: self.y,
            ..Row::first(y)
        }
    }
}

struct RestedItem {
    pts: Vec<P2>,
    lo: P2,
    hi: P2,
}

impl SheetFill<'_> {
    /// Smallest x shift ≥ margin of `shape` (at height `y`) with every row item at
    /// least `s` away, or `None` if the row has no such place.
    fn slide(&mut self, shape: &Shape) -> Option<f64> {
        let y = self.row.y;
        let moved: Vec<P2> = shape.pts.iter().map(|p| [p[0], p[1] + y]).collect();
        let end = self.vw - self.m - shape.w + 1e-12 * self.vw;
        let iv = &mut *self.scratch;
        iv.clear();
        // Gaps are looked for only near the row's end (within two part widths of it):
        // a part starts right of the items before that, which bounds the work per
        // slide whatever the row's length.
        let row = &self.rested[self.row.from..];
        let row_right = row.iter().map(|r| r.hi[0]).fold(self.m, f64::max);
        let cutoff = row_right - 2.0 * (shape.w + self.s);
        let mut t = self.m;
        for item in row {
            if item.hi[0] < cutoff {
                t = t.max(item.hi[0] + self.s);
                continue;
            }
            // Items whose x-range is farther than s from every shift in [m, end] cannot matter.
            if item.hi[0] + self.s <= self.m || item.lo[0] - self.s - shape.w >= end {
                continue;
            }
            forbidden_shifts(&item.pts, &moved, self.s, iv);
        }
        if self.rules.gaps {
            t = first_free_shift(iv, t);
        } else {
            t = iv.iter().fold(t, |t, &(_, hi)| t.max(hi));
        }
        (t <= end).then_some(t)
    }

    /// The best candidate in the current row: (shift, height, candidate index), least
    /// far right.
    fn best_in_row(&mut self, cands: &[Shape]) -> Option<(f64, f64, usize)> {
        count_evaluation();
        let eps = 1e-12 * (self.vw + self.vh);
        let top = self.vh - self.m + eps;
        let mut best: Option<(f64, f64, f64, usize)> = None;
        for (k, c) in cands.iter().enumerate() {
            if !self.rules.interlock && self.row.y + c.h > top {
                continue;
            }
            let Some(t) = self.slide(c) else { continue };
            let right = t + c.w;
            // A later candidate must be clearly better to win: ties keep the preference.
            if best.is_some_and(|(r, ..)| right >= r - eps) {
                continue;
            }
            let y = self.rest_height(c, t);
            if y + c.h <= top {
                best = Some((right, t, y, k));
            }
        }
        best.map(|(_, t, y, k)| (t, y, k))
    }

    /// Where `c` at shift `t` comes to rest: with interlocking rows it drops from the
    /// row's baseline straight down onto the parts below (first contact at the
    /// spacing), else it stays on the baseline.
    fn rest_height(&mut self, c: &Shape, t: f64) -> f64 {
        if !self.rules.interlock {
            return self.row.y;
        }
        self.drop_from(c, t, self.row.y)
    }

    /// Lowest y' ≤ `y0` with `c` at shift `t` free all the way down from `y0` (itself free).
    fn drop_from(&mut self, c: &Shape, t: f64, y0: f64) -> f64 {
        // Along y in the frame with x and y swapped (a reflection keeps distances).
        let moved: Vec<P2> = c.pts.iter().map(|p| [p[1], p[0] + t]).collect();
        let (xlo, xhi) = (t - self.s, t + c.w + self.s);
        let ceiling = y0 + c.h + self.s;
        let tol = 1e-12 * (self.vw + self.vh);
        let mut from = self.row.near_from;
        loop {
            let iv = &mut *self.scratch;
            iv.clear();
            let mut fixed: Vec<P2> = Vec::new();
            for it in &self.rested[from..] {
                if it.hi[0] <= xlo || it.lo[0] >= xhi || it.lo[1] >= ceiling {
                    continue;
                }
                fixed.clear();
                fixed.extend(it.pts.iter().map(|p| [p[1], p[0]]));
                forbidden_shifts(&fixed, &moved, self.s, iv);
            }
            // The start is free (the slide or the last settle step left it so): drop
            // to the first contact (a contact at the start itself, within rounding,
            // holds).
            let y = iv
                .iter()
                .filter(|&&(_, hi)| hi <= y0 + tol)
                .fold(self.m, |t, &(_, hi)| t.max(hi))
                .min(y0);
            if from == 0 || y >= self.row.near_floor {
                return y;
            }
            // Below the previous row's baseline: the older rows count too.
            from = 0;
        }
    }

    /// Smallest x ≥ margin, not right of `t`, where `c` at height `y` keeps the spacing
    /// from every part of the sheet (`t` itself being free).
    fn leftmost(&mut self, c: &Shape, t: f64, y: f64) -> f64 {
        let (ylo, yhi) = (y - self.s, y + c.h + self.s);
        let moved: Vec<P2> = c.pts.iter().map(|p| [p[0], p[1] + y]).collect();
        let from = if y >= self.row.near_floor {
            self.row.near_from
        } else {
            0
        };
        let iv = &mut *self.scratch;
        iv.clear();
        for it in &self.rested[from..] {
            if it.hi[1] <= ylo || it.lo[1] >= yhi || it.lo[0] - self.s >= t + c.w {
                continue;
            }
            forbidden_shifts(&it.pts, &moved, self.s, iv);
        }
        first_free_shift(iv, self.m).min(t)
    }

    /// Places `c` where [`Self::best_in_row`] found it; a part that dropped from the
    /// baseline first slides left where it lies and drops again, a few times, so it
    /// rests in the corner the rows below and its neighbours make.
    fn put(&mut self, c: &Shape, mut t: f64, mut y: f64) -> VPlace {
        if self.rules.interlock && y < self.row.y {
            for _ in 0..SETTLE_STEPS {
                let t2 = self.leftmost(c, t, y);
                if t2 >= t {
                    break;
                }
                t = t2;
                y = self.drop_from(c, t, y);
            }
        }
        self.version += 1;
        let pts: Vec<P2> = c.pts.iter().map(|p| [p[0] + t, p[1] + y]).collect();
        self.row.h = self.row.h.max(c.h);
        let (lo, hi) = bounds(&pts);
        self.rested.push(RestedItem { pts, lo, hi });
        self.sheet_top = self.sheet_top.max(y + c.h);
        self.row.low_top = self.row.low_top.min(y + c.h);
        VPlace {
            angle: c.angle,
            t: [c.offset[0] + t, c.offset[1] + y],
        }
    }

    /// Places part `cands` in this row or a new one; `false` if it does not fit the
    /// sheet. `in_row_failed`: the current row is known to have no place for it.
    fn place(&mut self, cands: &[Shape], in_row_failed: bool) -> Option<VPlace> {
        if !in_row_failed && let Some((t, y, k)) = self.best_in_row(cands) {
            return Some(self.put(&cands[k], t, y));
        }
        if self.row.from == self.rested.len() {
            return None;
        }
        // A new row, if the part's shortest candidate fits above the current one (with
        // interlocking rows: if it comes to rest below the sheet's top).
        let next_y = self.sheet_top + self.s;
        let hmin = cands.iter().map(|c| c.h).fold(f64::INFINITY, f64::min);
        if !self.rules.interlock && next_y + hmin > self.vh - self.m + 1e-12 * self.vh {
            return None;
        }
        let saved = self.row;
        self.row = self.row.next(next_y, self.rested.len());
        match self.best_in_row(cands) {
            Some((t, y, k)) => Some(self.put(&cands[k], t, y)),
            None => {
                // Wider than the sheet in every orientation: keep the old row open.
                self.row = saved;
                None
            }
        }
    }
}

thread_local! {
    /// Place searches made on this thread: the improvement phase's budget counts them
    /// (work done, unlike time, is the same on every machine).
    static EVALUATIONS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Counts one place search (a part tried in a row or in a sheet's free space).
fn count_evaluation() {
    EVALUATIONS.with(|c| c.set(c.get() + 1));
}

/// Place searches made on this thread so far.
fn evaluations() -> u64 {
    EVALUATIONS.with(std::cell::Cell::get)
}

/// How many of the next parts a row looks at for the one that fits it best (12 or
/// other part orders gave no fewer sheets on the default job, at 4x the time).
const LOOKAHEAD: usize = 6;

/// Slide-left-and-drop rounds that settle a part dropped from its row.
const SETTLE_STEPS: usize = 3;

/// How far back a row's end looks for a part small enough to close it.
const END_SEARCH: usize = 2000;

/// The parts of `remaining` (indices into `cands`, tallest first) that one sheet
/// `vw` × `vh` takes under `rules`, with their places.
///
/// With `rules.gaps`, each step takes, of the next `rules.lookahead` parts that fit the
/// current row, the one that lengthens the row least per unit of its area (a part
/// that drops into a gap costs nothing): consecutive parts become the complementary
/// pairs that close into parallelograms.
fn fill_sheet(
    cands: &[Vec<Shape>],
    areas: &[f64],
    remaining: &[usize],
    vw: f64,
    vh: f64,
    spec: &SheetSpec,
    rules: FillRules,
    scratch: &mut Vec<(f64, f64)>,
) -> Vec<(usize, VPlace)> {
    let mut fill = SheetFill {
        vw,
        vh,
        m: spec.margin,
        s: kerf(spec, vw, vh),
        rules,
        row: Row::first(spec.margin),
        rested: Vec::new(),
        sheet_top: f64::NEG_INFINITY,
        scratch,
        version: 0,
    };
    let mut placed = Vec::new();
    let mut pending: std::collections::VecDeque<usize> = remaining.iter().copied().collect();
    // A part that found no place in the current row at state `version` finds none
    // again until a part is placed (which bumps it): `no_fit[i] == version + 1`
    // remembers that, so a full sheet does not slide every waiting part again for
    // every part it defers (the same layout, in a fraction of the time).
    let mut no_fit = vec![0u64; cands.len()];
    // The end-of-row search below failed at `version` for every part up to this
    // absolute position in `pending` (positions count from the first part ever
    // popped off its front: `popped + index`).
    let mut scanned: Option<(u64, usize)> = None;
    let mut popped = 0usize;
    while let Some(&front) = pending.front() {
        if rules.gaps && fill.row.from < fill.rested.len() {
            let row_right = fill.rested[fill.row.from..]
                .iter()
                .map(|r| r.hi[0])
                .fold(fill.m, f64::max);
            let mut best: Option<(f64, usize, f64, f64, usize)> = None;
            for (w, &i) in pending.iter().take(rules.lookahead).enumerate() {
                if no_fit[i] == fill.version + 1 {
                    continue;
                }
                if let Some((t, y, k)) = fill.best_in_row(&cands[i]) {
                    let grow = (t + cands[i][k].w - row_right).max(0.0);
                    let score = grow / areas[i].max(f64::MIN_POSITIVE);
                    if best.is_none_or(|(b, ..)| score < b * (1.0 - 1e-9) - 1e-300) {
                        best = Some((score, w, t, y, k));
                    }
                } else {
                    no_fit[i] = fill.version + 1;
                }
            }
            // Nothing near the front fits: the row's end may still take a smaller part
            // from further back (the first that fits, i.e. the tallest, the order being
            // tallest first) before the row is closed.
            if best.is_none() {
                let free = fill.vw - fill.m - row_right;
                let end = pending.len().min(rules.lookahead + END_SEARCH);
                let from = match scanned {
                    Some((v, upto)) if v == fill.version => upto.saturating_sub(popped),
                    _ => 0,
                }
                .max(rules.lookahead)
                .min(end);
                for (w, &i) in pending.range(from..end).enumerate() {
                    let w = from + w;
                    if no_fit[i] == fill.version + 1 {
                        continue;
                    }
                    let wmin = cands[i].iter().map(|c| c.w).fold(f64::INFINITY, f64::min);
                    // Skip, without sliding, parts that would have to reach back over the
                    // row's end by more than half their width (rare for row parts).
                    if 0.5 * wmin > free {
                        continue;
                    }
                    if let Some((t, y, k)) = fill.best_in_row(&cands[i]) {
                        best = Some((0.0, w, t, y, k));
                        break;
                    }
                    no_fit[i] = fill.version + 1;
                }
                if best.is_none() {
                    scanned = Some((fill.version, popped + end));
                }
            }
            if let Some((_, w, t, y, k)) = best {
                let i = pending.remove(w).unwrap_or(front);
                let v = fill.put(&cands[i][k], t, y);
                placed.push((i, v));
                continue;
            }
        }
        let in_row_failed = no_fit[front] == fill.version + 1;
        match fill.place(&cands[front], in_row_failed) {
            Some(v) => {
                pending.pop_front();
                popped += 1;
                placed.push((front, v));
            }
            None if !rules.defer => break,
            None => {
                // Parts too tall for a new row wait for the next sheet (the order is
                // tallest first, so the shorter ones behind them may still fit).
                // (With interlocking rows a part may sink below the row's top, but not
                // below its lowest part's top.)
                let row_top = if rules.interlock {
                    fill.row.low_top
                } else {
                    fill.sheet_top
                };
                let avail = fill.vh - fill.m - (row_top + fill.s);
                pending.pop_front();
                popped += 1;
                if fill.row.from < fill.rested.len() {
                    while pending.front().is_some_and(|&j| cands[j][0].h > avail) {
                        pending.pop_front();
                        popped += 1;
                    }
                }
            }
        }
    }
    placed
}

/// Per stock size and row direction, every part's orientation candidates.
type CandSets = [((usize, RowDirection), Vec<Vec<Shape>>)];

/// Spacing plus a hair, so rounding in re-applying placements never eats kerf.
fn kerf(spec: &SheetSpec, vw: f64, vh: f64) -> f64 {
    spec.spacing * (1.0 + 1e-9) + 1e-12 * vw.max(vh)
}

/// After a sheet's rows: how many waiting parts in a row (shortest first) may find no
/// place in the rows' free space before the sheet is closed.
const FILL_MISSES: usize = 3;

/// How many of the least full sheets are tried, each round, for emptying into the others.
const EMPTY_TRIES: usize = 3;

/// Place searches the emptying of sheets may spend, per part: bounds its time on
/// layouts where many parts fit the free space but a sheet never empties.
const EMPTY_SEARCHES_PER_PART: f64 = 0.25;

/// The candidate set `plan`'s sheet was filled with.
fn cands_of<'a>(cand_sets: &'a CandSets, plan: &SheetPlan) -> &'a [Vec<Shape>] {
    &cand_sets[plan.set].1
}

fn free_sheet(plan: &SheetPlan, parts: &[FlatPart], areas: &[f64], spec: &SheetSpec) -> FreeSheet {
    let (vw, vh) = virtual_size(plan.size, plan.dir);
    let outlines: Vec<&[P2]> = parts.iter().map(|p| &p.outline[..]).collect();
    FreeSheet::new(
        plan,
        &outlines,
        areas,
        vw,
        vh,
        spec.margin,
        kerf(spec, vw, vh),
    )
}

/// Fills the free space `plan`'s rows left with waiting parts of `remaining`,
/// shortest first, until [`FILL_MISSES`] in a row find no place; returns those placed.
fn fill_gaps(
    plan: &mut SheetPlan,
    cands: &[Vec<Shape>],
    parts: &[FlatPart],
    areas: &[f64],
    remaining: &[usize],
    spec: &SheetSpec,
    iv: &mut Vec<(f64, f64)>,
) -> Vec<usize> {
    let mut free = free_sheet(plan, parts, areas, spec);
    let (mut misses, mut taken) = (0, Vec::new());
    for &i in remaining.iter().rev() {
        if misses >= FILL_MISSES {
            break;
        }
        if areas[i] > free.free_area {
            misses += 1;
            continue;
        }
        match free.find(&cands[i], iv) {
            Some(spot) => {
                let c = &cands[i][spot.k];
                plan.places.push((i, spot.vplace(c)));
                free.add(c, spot, areas[i]);
                taken.push(i);
                misses = 0;
            }
            None => misses += 1,
        }
    }
    taken
}

/// Empties the least full sheets into the others while every part of one finds a
/// place there (bottom-left, earliest sheet first): each success drops a sheet.
fn empty_sheets(
    plans: &mut Vec<SheetPlan>,
    cand_sets: &CandSets,
    parts: &[FlatPart],
    spec: &SheetSpec,
) {
    let areas: Vec<f64> = parts.iter().map(FlatPart::area).collect();
    let mut frees: Vec<FreeSheet> = plans
        .iter()
        .map(|p| free_sheet(p, parts, &areas, spec))
        .collect();
    let mut iv = Vec::new();
    let mut budget = (EMPTY_SEARCHES_PER_PART * parts.len() as f64).ceil() as usize;
    'rounds: while plans.len() > 1 {
        let mut order: Vec<usize> = (0..plans.len()).collect();
        order.sort_by(|&a, &b| {
            frees[a]
                .part_area
                .total_cmp(&frees[b].part_area)
                .then(a.cmp(&b))
        });
        for &e in order.iter().take(EMPTY_TRIES) {
            let total_free: f64 = (0..plans.len())
                .filter(|&j| j != e)
                .map(|j| frees[j].free_area)
                .sum();
            if frees[e].part_area > total_free {
                continue;
            }
            let mut trial = frees.clone();
            let mut moves: Vec<(usize, usize, VPlace)> = Vec::new();
            let mut items: Vec<usize> = plans[e].places.iter().map(|p| p.0).collect();
            items.sort_by(|&a, &b| areas[b].total_cmp(&areas[a]).then(a.cmp(&b)));
            let all = items.iter().all(|&i| {
                for j in (0..plans.len()).filter(|&j| j != e) {
                    if trial[j].free_area < areas[i] {
                        continue;
                    }
                    if budget == 0 {
                        return false;
                    }
                    budget -= 1;
                    let cands = &cands_of(cand_sets, &plans[j])[i];
                    if let Some(spot) = trial[j].find(cands, &mut iv) {
                        let c = &cands[spot.k];
                        trial[j].add(c, spot, areas[i]);
                        moves.push((j, i, spot.vplace(c)));
                        return true;
                    }
                }
                false
            });
            if all {
                for (j, i, v) in moves {
                    plans[j].places.push((i, v));
                }
                plans.remove(e);
                trial.remove(e);
                frees = trial;
                continue 'rounds;
            }
        }
        break;
    }
}

/// One sheet of a layout under construction.
struct SheetPlan {
    size: [f64; 2],
    dir: RowDirection,
    /// Index of the candidate set (in the [`CandSets`]) the sheet was filled with.
    set: usize,
    places: Vec<(usize, VPlace)>,
}

/// Orientation candidates for every part on a sheet of `size` with rows in `dir`.
fn all_candidates(
    parts: &[FlatPart],
    spec: &SheetSpec,
    size: [f64; 2],
    dir: RowDirection,
) -> Vec<Vec<Shape>> {
    let (vw, vh) = virtual_size(size, dir);
    let (uw, uh) = (vw - 2.0 * spec.margin, vh - 2.0 * spec.margin);
    parts
        .iter()
        .map(|p| candidates(p, spec.rotation, uw, uh))
        .collect()
}

fn virtual_size(size: [f64; 2], dir: RowDirection) -> (f64, f64) {
    match dir {
        RowDirection::AlongWidth => (size[0], size[1]),
        RowDirection::AlongHeight => (size[1], size[0]),
    }
}

/// Tallest first (by the first candidate on the first stock size), ties in input order.
fn height_order(cands: &[Vec<Shape>]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..cands.len()).collect();
    order.sort_by(|&a, &b| cands[b][0].h.total_cmp(&cands[a][0].h).then(a.cmp(&b)));
    order
}

/// Sheet by sheet, the best stock size and row direction for each sheet. With
/// `trial_fill`, every trial's rows get the bottom-left gap fill before the trials are
/// compared (else only the chosen one gets it): the use compared is then the sheet's
/// final use, which is what tells a small sheet with one full row from a large one
/// with a row and an empty band above it.
fn greedy_by_sheet(
    parts: &[FlatPart],
    spec: &SheetSpec,
    stock: &[StockSheet],
    cand_sets: &CandSets,
    mut remaining: Vec<usize>,
    lookahead: usize,
    trial_fill: bool,
    progress: &mut dyn FnMut(NestProgress),
) -> Result<Vec<SheetPlan>, FabError> {
    let rules = FillRules {
        gaps: true,
        defer: true,
        lookahead,
        interlock: true,
    };
    let mut left: Vec<Option<usize>> = stock.iter().map(|s| s.count).collect();
    let areas: Vec<f64> = parts.iter().map(FlatPart::area).collect();
    let mut plans = Vec::new();
    let mut scratch = Vec::new();
    let area = |places: &[(usize, VPlace)]| places.iter().map(|&(i, _)| parts[i].area()).sum();
    while !remaining.is_empty() {
        // (takes all, sheet area, use, plan)
        let mut best: Option<(bool, f64, f64, SheetPlan)> = None;
        for (set, ((k, dir), cands)) in cand_sets.iter().enumerate() {
            if left[*k] == Some(0)
                || (*dir == RowDirection::AlongHeight && !spec.rotation.any_angle())
            {
                continue;
            }
            let size = [stock[*k].width, stock[*k].height];
            let (vw, vh) = virtual_size(size, *dir);
            let mut places =
                fill_sheet(cands, &areas, &remaining, vw, vh, spec, rules, &mut scratch);
            if places.is_empty() {
                continue;
            }
            if trial_fill && places.len() < remaining.len() {
                let taken: std::collections::HashSet<usize> = places.iter().map(|p| p.0).collect();
                let rest: Vec<usize> = remaining
                    .iter()
                    .copied()
                    .filter(|i| !taken.contains(i))
                    .collect();
                let mut trial = SheetPlan {
                    size,
                    dir: *dir,
                    set,
                    places,
                };
                fill_gaps(&mut trial, cands, parts, &areas, &rest, spec, &mut scratch);
                places = trial.places;
            }
            let all = places.len() == remaining.len();
            let sheet_area = size[0] * size[1];
            let used: f64 = area(&places);
            let u = used / sheet_area;
            let better = match &best {
                None => true,
                Some((b_all, b_area, b_use, _)) => match (all, b_all) {
                    (true, false) => true,
                    (false, true) => false,
                    (true, true) => sheet_area < b_area * (1.0 - 1e-9),
                    (false, false) => u > b_use * (1.0 + 1e-9),
                },
            };
            if better {
                best = Some((
                    all,
                    sheet_area,
                    u,
                    SheetPlan {
                        size,
                        dir: *dir,
                        set,
                        places,
                    },
                ));
            }
        }
        let Some((_, _, _, mut plan)) = best else {
            return Err(stock_error(parts, spec, stock, &remaining, plans.len()));
        };
        let k = stock
            .iter()
            .position(|s| [s.width, s.height] == plan.size)
            .unwrap_or(0);
        if let Some(c) = &mut left[k] {
            *c -= 1;
        }
        let taken: std::collections::HashSet<usize> = plan.places.iter().map(|p| p.0).collect();
        remaining.retain(|i| !taken.contains(i));
        {
            let cands = cands_of(cand_sets, &plan);
            let more = fill_gaps(
                &mut plan,
                cands,
                parts,
                &areas,
                &remaining,
                spec,
                &mut scratch,
            );
            let more: std::collections::HashSet<usize> = more.into_iter().collect();
            remaining.retain(|i| !more.contains(i));
        }
        plans.push(plan);
        progress(NestProgress::Placed {
            placed: parts.len() - remaining.len(),
            total: parts.len(),
            sheets: plans.len(),
        });
    }
    Ok(plans)
}

/// The previous packer: one size, one row direction for every sheet, a sheet ends at
/// the first part that does not fit, each part right of the row's parts.
fn rows_one_direction(
    cands: &[Vec<Shape>],
    set: usize,
    spec: &SheetSpec,
    size: [f64; 2],
    dir: RowDirection,
) -> Option<Vec<SheetPlan>> {
    let rules = FillRules {
        gaps: false,
        defer: false,
        lookahead: 0,
        interlock: false,
    };
    let (vw, vh) = virtual_size(size, dir);
    let mut remaining = height_order(cands);
    let mut plans = Vec::new();
    let mut scratch = Vec::new();
    while !remaining.is_empty() {
        let places = fill_sheet(cands, &[], &remaining, vw, vh, spec, rules, &mut scratch);
        if places.is_empty() {
            return None;
        }
        remaining.drain(..places.len());
        plans.push(SheetPlan {
            size,
            dir,
            set,
            places,
        });
    }
    Some(plans)
}

fn stock_error(
    parts: &[FlatPart],
    spec: &SheetSpec,
    stock: &[StockSheet],
    remaining: &[usize],
    used: usize,
) -> FabError {
    // A part that fits no stock size at all is the clearer message.
    for &i in remaining {
        let fits = stock
            .iter()
            .any(|s| part_fits(&parts[i], spec, [s.width, s.height]));
        if !fits {
            let c = Shape::new(&parts[i].outline, base_angle(&parts[i]));
            return FabError::PartTooLarge {
                id: parts[i].id.clone(),
                width: c.w,
                height: c.h,
            };
        }
    }
    FabError::StockExhausted {
        sheets: used,
        left: remaining.len(),
    }
}

fn to_layout(plans: Vec<SheetPlan>, parts: &[FlatPart], spec: &SheetSpec) -> Layout {
    let mut placements = vec![
        Placement {
            sheet: 0,
            x: 0.0,
            y: 0.0,
            rotation: 0.0
        };
        parts.len()
    ];
    for (sheet, plan) in plans.iter().enumerate() {
        let h = plan.size[1];
        for &(i, v) in &plan.places {
            placements[i] = match plan.dir {
                RowDirection::AlongWidth => Placement {
                    sheet,
                    x: v.t[0],
                    y: v.t[1],
                    rotation: normalize(v.angle),
                },
                // Virtual (u, v) → sheet (v, H − u): a quarter turn clockwise.
                RowDirection::AlongHeight => Placement {
                    sheet,
                    x: v.t[1],
                    y: h - v.t[0],
                    rotation: normalize(v.angle - FRAC_PI_2),
                },
            };
        }
    }
    Layout {
        spec: spec.clone(),
        sheets: plans.len(),
        sheet_sizes: plans.iter().map(|p| p.size).collect(),
        rows: plans.iter().map(|p| p.dir).collect(),
        placements,
        row_packer_sheets: None,
    }
}

/// Lays `parts` out on as many sheets of `spec`'s size as needed. See [`nest_stock`].
pub fn nest(parts: &[FlatPart], spec: &SheetSpec) -> Result<Layout, FabError> {
    nest_stock(parts, spec, &[])
}

/// How long the nester may improve its constructive layout, and its random choices.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct NestOptions {
    /// Upper bound, in seconds, on the improvement phase after the constructive start.
    /// The phase itself is bounded by an evaluation count derived from it
    /// ([`NestOptions::evaluations`]), so the same input, seed and time limit give the
    /// same layout on every machine; the wall clock only stops it early on a machine
    /// much slower than the reference (the result says so). 0: no improvement.
    pub time_limit: f64,
    /// Seed of the improvement's random choices (orders and sheets to re-nest).
    pub seed: u64,
    /// The improvement's budget of place searches; `None`: the time limit times
    /// [`PLACEMENTS_PER_SECOND`].
    pub evaluations: Option<u64>,
}

/// Default improvement time of the `fab.sheets` stage and [`nest_stock`], in seconds.
pub const DEFAULT_TIME_LIMIT: f64 = 5.0;

/// Place searches the improvement phase makes per second of its time limit. One core
/// of the reference machine (the 2-core CI box) makes about 60 000 a second on CP
/// panels, so the budget takes about a tenth of the time limit there: the count, not
/// the clock, ends the phase even on a machine several times slower or loaded, and the
/// output stays the same for the same input, seed and time limit.
pub const PLACEMENTS_PER_SECOND: f64 = 5_000.0;

impl Default for NestOptions {
    fn default() -> Self {
        Self {
            time_limit: DEFAULT_TIME_LIMIT,
            seed: 1,
            evaluations: None,
        }
    }
}

impl NestOptions {
    /// The improvement phase's budget of part placements.
    pub fn evaluations(&self) -> u64 {
        if let Some(n) = self.evaluations {
            return if self.time_limit > 0.0 { n } else { 0 };
        }
        if self.time_limit.is_finite() && self.time_limit > 0.0 {
            (self.time_limit * PLACEMENTS_PER_SECOND) as u64
        } else {
            0
        }
    }
}

/// What the nester reports while it works (see [`nest_stock_with`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NestProgress {
    /// A phase starts: "constructive", "sizes", "improve", …
    Phase(&'static str),
    /// The constructive start closed a sheet: `placed` of `total` parts on `sheets`.
    Placed {
        placed: usize,
        total: usize,
        sheets: usize,
    },
    /// The improvement found a layout with fewer sheets or less bought area.
    Improved { sheets: usize, bought_area: f64 },
}

/// Lays `parts` out on sheets from `stock` (empty: unlimited sheets of `spec`'s size).
/// Every part is placed exactly once, inside the margins, at least `spacing` from
/// every other part (tested with an exact polygon distance). Deterministic: the same
/// parts give the same layout. Errors: a part that fits no stock size, or a stock
/// list with too few sheets.
///
/// This is the constructive start alone (no improvement phase): see
/// [`nest_stock_with`] for the nester that keeps improving within a time limit.
pub fn nest_stock(
    parts: &[FlatPart],
    spec: &SheetSpec,
    stock: &[StockSheet],
) -> Result<Layout, FabError> {
    let options = NestOptions {
        time_limit: 0.0,
        ..NestOptions::default()
    };
    nest_stock_with(parts, spec, stock, &options, &mut |_| {})
}

/// [`nest_stock`], then an improvement phase bounded by `options` (see
/// [`NestOptions`]): never more sheets or more bought area than the constructive
/// start. `progress` hears of every phase, every closed sheet and every improvement.
pub fn nest_stock_with(
    parts: &[FlatPart],
    spec: &SheetSpec,
    stock: &[StockSheet],
    options: &NestOptions,
    progress: &mut dyn FnMut(NestProgress),
) -> Result<Layout, FabError> {
    check_parts(parts, spec, stock)?;
    progress(NestProgress::Phase("constructive"));
    let start = construct(parts, spec, stock, progress)?;
    if options.evaluations() == 0 || start.sheets < 2 {
        return Ok(start);
    }
    progress(NestProgress::Phase("improve"));
    Ok(improve::improve(
        start, parts, spec, stock, options, progress,
    ))
}

/// The stock sizes to nest on (the spec's own sheet, unlimited, when none is given),
/// each checked against the spec's margins, after the spec itself.
fn checked_stock<'a>(
    spec: &SheetSpec,
    stock: &'a [StockSheet],
) -> Result<std::borrow::Cow<'a, [StockSheet]>, FabError> {
    spec.validate()?;
    let stock = if stock.is_empty() {
        std::borrow::Cow::Owned(vec![StockSheet {
            width: spec.width,
            height: spec.height,
            count: None,
        }])
    } else {
        std::borrow::Cow::Borrowed(stock)
    };
    for s in stock.iter() {
        spec.check_size(s.width, s.height)?;
    }
    Ok(stock)
}

/// Every part checked before any nesting: a valid, simple outline of non-zero area
/// that fits some stock size inside the margins in one of its orientations.
fn check_parts(parts: &[FlatPart], spec: &SheetSpec, stock: &[StockSheet]) -> Result<(), FabError> {
    let stock = &checked_stock(spec, stock)?[..];
    for p in parts {
        let o = &p.outline;
        if o.len() < 3 || o.iter().any(|q| !q[0].is_finite() || !q[1].is_finite()) {
            return Err(FabError::InvalidInput(format!(
                "part {} has no valid outline (needs 3+ finite points)",
                p.id
            )));
        }
        // Crossing edges first: a bow tie's zero area is a symptom of them.
        if let Some((a, b)) = self_intersection(o) {
            return Err(FabError::InvalidInput(format!(
                "part {} has a self-intersecting outline: its edges {a} and {b} (each from the point of that 0-based index) cross or touch",
                p.id
            )));
        }
        let (lo, hi) = bounds(o);
        let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        if crate::geom::signed_area(o).abs() <= 1e-12 * size * size {
            return Err(FabError::InvalidInput(format!(
                "part {} has an outline of zero area",
                p.id
            )));
        }
        let fits = stock
            .iter()
            .any(|s| part_fits(p, spec, [s.width, s.height]));
        if !fits {
            let c = Shape::new(o, base_angle(p));
            return Err(FabError::PartTooLarge {
                id: p.id.clone(),
                width: c.w,
                height: c.h,
            });
        }
    }
    Ok(())
}

/// Two non-adjacent edges of `o` (by their first points) that share a point, if any.
fn self_intersection(o: &[P2]) -> Option<(usize, usize)> {
    let n = o.len();
    if n < 4 {
        return None;
    }
    let (lo, hi) = bounds(o);
    let tol = 1e-12 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
    for i in 0..n {
        let (a, b) = (o[i], o[(i + 1) % n]);
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue;
            }
            let (c, d) = (o[j], o[(j + 1) % n]);
            if a[0].max(b[0]) < c[0].min(d[0]) - tol
                || c[0].max(d[0]) < a[0].min(b[0]) - tol
                || a[1].max(b[1]) < c[1].min(d[1]) - tol
                || c[1].max(d[1]) < a[1].min(b[1]) - tol
            {
                continue;
            }
            if crate::geom::segment_distance(a, b, c, d) <= tol {
                return Some((i, j));
            }
        }
    }
    None
}

/// Whether `part` fits a sheet of `size` inside the margins in one of the orientations
/// the nester tries.
fn part_fits(part: &FlatPart, spec: &SheetSpec, size: [f64; 2]) -> bool {
    [RowDirection::AlongWidth, RowDirection::AlongHeight]
        .iter()
        .any(|&d| {
            let (vw, vh) = virtual_size(size, d);
            let (uw, uh) = (vw - 2.0 * spec.margin, vh - 2.0 * spec.margin);
            candidates(part, spec.rotation, uw, uh)
                .iter()
                .any(|c| c.w <= uw * (1.0 + 1e-12) && c.h <= uh * (1.0 + 1e-12))
        })
}

/// The constructive start: sheet by sheet, then sheets emptied, then smaller sizes.
/// With triangles that may turn freely, it runs twice, with rows on the triangles'
/// longest edges only and with the rows of [`tall_set`] tried too, and keeps the
/// layout with fewer sheets, then less bought area (the first on a tie): the second
/// never makes a job worse than the first alone.
fn construct(
    parts: &[FlatPart],
    spec: &SheetSpec,
    stock: &[StockSheet],
    progress: &mut dyn FnMut(NestProgress),
) -> Result<Layout, FabError> {
    let first = construct_tweaked(parts, spec, stock, &Tweak::default(), progress)?;
    if !(spec.rotation.any_angle() && rows_of_one_height(parts)) {
        return Ok(first);
    }
    progress(NestProgress::Phase("rows filling the sheet height"));
    // One sheet-by-sheet pass (no second size choice on the final use, no run on
    // the largest size alone): the second run costs about what the first does.
    let tall = Tweak {
        tall_rows: true,
        trial_fill: false,
        ..Tweak::default()
    };
    let second = construct_tweaked(parts, spec, stock, &tall, &mut |_| {})?;
    Ok(if fewer_sheets_or_less_area(&second, &first, parts) {
        Layout {
            row_packer_sheets: first.row_packer_sheets,
            ..second
        }
    } else {
        first
    })
}

/// Whether the parts are triangles of about one height on their longest edges (the
/// 90th percentile at most [`TALL_SPREAD`] times the 10th), the case where one row
/// height for all parts can fill a sheet: on mixed triangles (nest_mixed, heights
/// 0.3–1.35 m) the second run gained nothing and doubled the start's time.
fn rows_of_one_height(parts: &[FlatPart]) -> bool {
    let mut h: Vec<f64> = parts
        .iter()
        .filter(|p| p.outline.len() == 3)
        .map(|p| Shape::new(&p.outline, base_angle(p)).h)
        .collect();
    if h.len() < parts.len() / 2 || h.is_empty() {
        return false;
    }
    h.sort_by(f64::total_cmp);
    let n = h.len();
    h[(9 * n / 10).min(n - 1)] <= TALL_SPREAD * h[n / 10]
}

/// See [`rows_of_one_height`]: the default job's panels have 1.31, the 0.5 m
/// triangles (±15 %) about 1.3, nest_mixed's about 2.7.
const TALL_SPREAD: f64 = 1.6;

/// Whether `a` needs fewer sheets than `b`, or as many and less bought area
/// (relative tolerance 1e-9: a tie is not better).
fn fewer_sheets_or_less_area(a: &Layout, b: &Layout, parts: &[FlatPart]) -> bool {
    let (x, y) = (a.stats(parts), b.stats(parts));
    x.sheets < y.sheets || (x.sheets == y.sheets && x.bought_area < y.bought_area * (1.0 - 1e-9))
}

/// Variations of the constructive start that the improvement phase tries.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tweak {
    /// Relative noise on the part heights the order sorts by (0: tallest first).
    noise: f64,
    seed: u64,
    lookahead: usize,
    /// With several stock sizes, also choose each sheet's size on its use after the
    /// gap fill (see [`greedy_by_sheet`]) and keep that layout when it is better.
    trial_fill: bool,
    /// Each sheet also tries rows of triangles turned to fill its height
    /// ([`tall_set`]) beside the rows on their longest edges.
    tall_rows: bool,
}

impl Default for Tweak {
    fn default() -> Self {
        Self {
            noise: 0.0,
            seed: 0,
            lookahead: LOOKAHEAD,
            trial_fill: true,
            tall_rows: false,
        }
    }
}

impl Tweak {
    /// Tallest first by the heights times (1 + noise · u), u in [−½, ½) from a hash of
    /// the seed and the part index (the same tweak gives the same order).
    fn order(&self, cands: &[Vec<Shape>]) -> Vec<usize> {
        if self.noise == 0.0 {
            return height_order(cands);
        }
        let key: Vec<f64> = (0..cands.len())
            .map(|i| {
                let u = improve::unit_hash(self.seed, i as u64) - 0.5;
                cands[i][0].h * (1.0 + self.noise * u)
            })
            .collect();
        let mut order: Vec<usize> = (0..cands.len()).collect();
        order.sort_by(|&a, &b| key[b].total_cmp(&key[a]).then(a.cmp(&b)));
        order
    }
}

fn construct_tweaked(
    parts: &[FlatPart],
    spec: &SheetSpec,
    stock: &[StockSheet],
    tweak: &Tweak,
    progress: &mut dyn FnMut(NestProgress),
) -> Result<Layout, FabError> {
    let stock = &checked_stock(spec, stock)?[..];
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
    if parts.is_empty() {
        return Ok(to_layout(Vec::new(), parts, spec));
    }
    let dirs = [RowDirection::AlongWidth, RowDirection::AlongHeight];
    let cand_sets: Vec<_> = (0..stock.len())
        .flat_map(|k| dirs.iter().map(move |&d| (k, d)))
        .filter(|&(_, d)| spec.rotation.any_angle() || d == RowDirection::AlongWidth)
        .map(|(k, d)| {
            let size = [stock[k].width, stock[k].height];
            ((k, d), all_candidates(parts, spec, size, d))
        })
        .collect();
    let base_sets = cand_sets.len();
    let mut cand_sets = cand_sets;
    if tweak.tall_rows {
        for b in 0..base_sets {
            if let Some(set) = tall_set(parts, spec, stock, &cand_sets[b]) {
                cand_sets.push((cand_sets[b].0, set));
            }
        }
    }
    let order = tweak.order(&cand_sets[0].1);
    let mut plans = greedy_by_sheet(
        parts,
        spec,
        stock,
        &cand_sets,
        order.clone(),
        tweak.lookahead,
        false,
        progress,
    )?;
    progress(NestProgress::Phase("empty sheets"));
    empty_sheets(&mut plans, &cand_sets, parts, spec);
    let mut best = to_layout(plans, parts, spec);
    // The previous packer on the first unlimited stock size: its count is recorded,
    // and with one unlimited size its layout is kept when it needs fewer sheets.
    if let Some(k) = stock.iter().position(|s| s.count.is_none()) {
        progress(NestProgress::Phase("row packer"));
        let size = [stock[k].width, stock[k].height];
        let mut row_packer: Option<Layout> = None;
        for (set, ((kk, dir), cands)) in cand_sets.iter().enumerate().take(base_sets) {
            if *kk != k {
                continue;
            }
            if let Some(plans) = rows_one_direction(cands, set, spec, size, *dir) {
                let l = to_layout(plans, parts, spec);
                // The previous packer's choice between its two directions.
                if row_packer.as_ref().is_none_or(|r| {
                    let (a, b) = (l.stats(parts), r.stats(parts));
                    (a.sheets, a.used_area) < (b.sheets, b.used_area * (1.0 - 1e-9))
                }) {
                    row_packer = Some(l);
                }
            }
        }
        if let Some(r) = row_packer {
            let (a, b) = (r.stats(parts), best.stats(parts));
            let sheets = r.sheets;
            if stock.len() == 1 && (a.sheets, a.used_area) < (b.sheets, b.used_area * (1.0 - 1e-9))
            {
                best = r;
            }
            best.row_packer_sheets = Some(sheets);
        }
    }
    let best = smallest_sheets(best, parts, spec, stock, tweak, progress)?;
    if !(tweak.trial_fill && stock.len() >= 2) {
        return Ok(best);
    }
    // The sizes chosen on the sheets' final use: kept only when it needs no more
    // sheets and buys no more area than the layout above, and less of one.
    progress(NestProgress::Phase("sizes by final use"));
    // A limited stock this pass runs out of leaves the first layout, which fits it.
    let Ok(mut plans) = greedy_by_sheet(
        parts,
        spec,
        stock,
        &cand_sets,
        order,
        tweak.lookahead,
        true,
        &mut |_| {},
    ) else {
        return Ok(best);
    };
    empty_sheets(&mut plans, &cand_sets, parts, spec);
    let other = sheet_sizes::shrink_sheets(to_layout(plans, parts, spec), parts, spec, stock);
    let (a, b) = (other.stats(parts), best.stats(parts));
    let no_worse = a.sheets <= b.sheets && a.bought_area <= b.bought_area * (1.0 + 1e-9);
    let better = a.sheets < b.sheets || a.bought_area < b.bought_area * (1.0 - 1e-9);
    Ok(if no_worse && better {
        Layout {
            row_packer_sheets: best.row_packer_sheets,
            ..other
        }
    } else {
        best
    })
}

/// With several stock sizes: the sheet-by-sheet choice of sizes, or every sheet of the
/// largest unlimited size, each with its sheets moved to the smallest size that holds
/// their parts ([`sheet_sizes`]); the one that buys less area wins (fewer sheets on a
/// tie).
fn smallest_sheets(
    best: Layout,
    parts: &[FlatPart],
    spec: &SheetSpec,
    stock: &[StockSheet],
    tweak: &Tweak,
    progress: &mut dyn FnMut(NestProgress),
) -> Result<Layout, FabError> {
    if stock.len() < 2 {
        return Ok(best);
    }
    let row_packer_sheets = best.row_packer_sheets;
    progress(NestProgress::Phase("smaller sizes"));
    let mut best = sheet_sizes::shrink_sheets(best, parts, spec, stock);
    let largest = stock
        .iter()
        .filter(|s| s.count.is_none())
        .max_by(|a, b| (a.width * a.height).total_cmp(&(b.width * b.height)));
    if let Some(&largest) = largest {
        progress(NestProgress::Phase("largest size alone"));
        let single = construct_tweaked(parts, spec, &[largest], tweak, &mut |_| {})?;
        progress(NestProgress::Phase("smaller sizes (largest alone)"));
        let single = sheet_sizes::shrink_sheets(single, parts, spec, stock);
        let key = |l: &Layout| {
            let s = l.stats(parts);
            (s.bought_area, s.sheets)
        };
        let (a, b) = (key(&single), key(&best));
        if a.0 < b.0 * (1.0 - 1e-9) || (a.0 <= b.0 * (1.0 + 1e-9) && a.1 < b.1) {
            best = single;
        }
    }
    best.row_packer_sheets = row_packer_sheets;
    Ok(best)
}

fn normalize(a: f64) -> f64 {
    let (s, c) = a.sin_cos();
    s.atan2(c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::polygon_distance;

    /// Near-equilateral triangles of about `side` (±15 %), in the part's own frame.
    pub(super) fn panels(n: usize, side: f64) -> Vec<FlatPart> {
        let mut state = 28u64;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|i| {
                let l = side * (0.85 + 0.3 * next());
                let apex = [l * (0.4 + 0.2 * next()), l * (0.8 + 0.1 * next())];
                FlatPart {
                    id: format!("P{i}"),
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

    /// 1 m panels on the three trade formats: one row per sheet whatever the size, so
    /// the size decides the use. Choosing each sheet's size on its use after the gap
    /// fill must buy strictly less area than choosing it on the rows alone (measured:
    /// 70 sheets / 157.5 m² before, 52 / 151.9 m² after, 200 panels), never more
    /// sheets, and keep every part inside the margins and the spacing from every other
    /// (exact polygon distance; 1e-9 m for rounding).
    #[test]
    fn sizes_chosen_on_final_use_buy_less_for_one_metre_panels() {
        let parts = panels(200, 1.0);
        let spec = SheetSpec {
            width: 3.0,
            height: 1.5,
            margin: 0.01,
            spacing: 0.003,
            rotation: Rotation::Any,
        };
        let stock: Vec<StockSheet> = [[3.0, 1.5], [2.5, 1.25], [2.0, 1.0]]
            .iter()
            .map(|s| StockSheet {
                width: s[0],
                height: s[1],
                count: None,
            })
            .collect();
        let rows_only = Tweak {
            trial_fill: false,
            ..Tweak::default()
        };
        let old = construct_tweaked(&parts, &spec, &stock, &rows_only, &mut |_| {}).unwrap();
        let new = construct(&parts, &spec, &stock, &mut |_| {}).unwrap();
        let (a, b) = (new.stats(&parts), old.stats(&parts));
        assert!(
            a.sheets <= b.sheets,
            "{} sheets against {}",
            a.sheets,
            b.sheets
        );
        assert!(
            a.bought_area < b.bought_area * (1.0 - 1e-3),
            "bought {} m² against {} m²",
            a.bought_area,
            b.bought_area
        );
        let placed: Vec<Vec<P2>> = (0..parts.len())
            .map(|i| new.placed_outline(&parts[i], i))
            .collect();
        for (i, poly) in placed.iter().enumerate() {
            let [w, h] = new.sheet_sizes[new.placements[i].sheet];
            let (lo, hi) = bounds(poly);
            assert!(
                lo[0] >= spec.margin - 1e-9
                    && lo[1] >= spec.margin - 1e-9
                    && hi[0] <= w - spec.margin + 1e-9
                    && hi[1] <= h - spec.margin + 1e-9,
                "part {i} outside the margins"
            );
            for j in i + 1..parts.len() {
                if new.placements[i].sheet == new.placements[j].sheet {
                    let d = polygon_distance(poly, &placed[j]);
                    assert!(d >= spec.spacing - 1e-9, "parts {i} and {j} are {d} apart");
                }
            }
        }
    }

    /// 0.5 m triangles on 3000 × 1500 sheets: three rows on the longest edges leave a
    /// band of about 0.2 m that no triangle fits; turned onto the edge that makes three
    /// rows fill the height they need fewer sheets (measured: 1 000 panels, 33 → 31
    /// sheets), never more, and every part keeps the margins and the spacing.
    #[test]
    fn rows_that_fill_the_sheet_height_need_fewer_sheets() {
        let parts = panels(1000, 0.5);
        let spec = SheetSpec {
            width: 3.0,
            height: 1.5,
            margin: 0.01,
            spacing: 0.003,
            rotation: Rotation::Any,
        };
        let longest =
            construct_tweaked(&parts, &spec, &[], &Tweak::default(), &mut |_| {}).unwrap();
        let both = construct(&parts, &spec, &[], &mut |_| {}).unwrap();
        println!(
            "longest edges {} sheets, with tall rows {}",
            longest.sheets, both.sheets
        );
        assert!(
            both.sheets < longest.sheets,
            "{} against {}",
            both.sheets,
            longest.sheets
        );
        let placed: Vec<Vec<P2>> = (0..parts.len())
            .map(|i| both.placed_outline(&parts[i], i))
            .collect();
        for (i, poly) in placed.iter().enumerate() {
            let (lo, hi) = bounds(poly);
            assert!(lo[0] >= 0.01 - 1e-9 && lo[1] >= 0.01 - 1e-9);
            assert!(hi[0] <= 2.99 + 1e-9 && hi[1] <= 1.49 + 1e-9);
            for j in i + 1..parts.len() {
                if both.placements[i].sheet == both.placements[j].sheet {
                    let d = polygon_distance(poly, &placed[j]);
                    assert!(d >= spec.spacing - 1e-9, "parts {i} and {j} are {d} apart");
                }
            }
        }
    }

    /// The exact forbidden shifts agree with the polygon distance sampled densely: a
    /// shift inside an interval is closer than s, one outside is not (1e-9 margin for
    /// rounding at the interval ends).
    #[test]
    fn forbidden_shifts_match_the_polygon_distance() {
        let s = 0.3;
        let fixed = [
            [0.0, 0.0],
            [4.0, 0.0],
            [4.0, 3.0],
            [3.0, 3.0],
            [3.0, 1.0],
            [1.0, 1.0],
            [1.0, 3.0],
            [0.0, 3.0],
        ];
        let moving = [[0.0, 1.5], [0.8, 1.5], [0.4, 2.6]];
        let mut iv = Vec::new();
        forbidden_shifts(&fixed, &moving, s, &mut iv);
        let mut hits = 0;
        for k in 0..4000 {
            let t = -3.0 + k as f64 * 0.002;
            let moved: Vec<P2> = moving.iter().map(|p| [p[0] + t, p[1]]).collect();
            let d = polygon_distance(&fixed, &moved);
            let inside = iv.iter().any(|&(lo, hi)| t > lo + 1e-9 && t < hi - 1e-9);
            let outside = iv.iter().all(|&(lo, hi)| t < lo - 1e-9 || t > hi + 1e-9);
            if inside {
                assert!(d < s + 1e-9, "t {t}: d {d} but forbidden");
                hits += 1;
            }
            if outside {
                assert!(d >= s - 1e-9, "t {t}: d {d} but allowed");
            }
        }
        // The triangle fits inside the U's notch (x from 1.3 to 1.9): the sweep sees both.
        assert!(hits > 0);
        let free = (0..4000).any(|k| {
            let t = 1.3 + k as f64 * 0.0001;
            iv.iter().all(|&(lo, hi)| t <= lo || t >= hi)
        });
        assert!(free, "the notch must be a free gap: {iv:?}");
    }
}
