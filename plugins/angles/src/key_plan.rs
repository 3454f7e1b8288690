//! The key plan: where every part goes. A plan view (from above, +z up) and an
//! axonometric view (isometric: x' = (x − y)·cos 30°, y' = (x + y)·sin 30° + z) of
//! the structure, each in two layers of pages — the panels with their ids, and the
//! beam plates with their ids along the beams and the nodes with theirs — at a
//! standard scale chosen so that the labels fit their places at a legible size, on as
//! many pages (tiles) as that scale needs, with an overview page showing the tiles.
//!
//! Legibility rule: ids are drawn with a capital height of [`LABEL_MM`] on paper
//! (never below [`MIN_LABEL_MM`]); the scale is the smallest standard scale at which
//! at least [`FIT_SHARE`] of the labels fit their place at full size: a panel id
//! inside the panel's projected incircle, a plate id along its beam between the
//! two node ids. Labels that still do not fit shrink down to [`MIN_LABEL_MM`].

use cpmesh_cp::CpMesh;
use cpmesh_export::{
    DrawingSink, ExportError, Layer, Paper, Point2, RecordedSheet, RecordingSink, Scale,
    TextAnchor, Units, figure_area_mm, text_width,
};
use cpmesh_fab::{FigureRole, IdFormat, IdKind, ReportFigure};
use cpmesh_plugin_beams::Beams;
use glam::{DVec2, DVec3};

/// Capital height of the ids on paper (mm).
pub const LABEL_MM: f64 = 1.8;
/// Smallest capital height a label shrinks to (mm).
pub const MIN_LABEL_MM: f64 = 1.2;
/// Share of labels that must fit at full size at the chosen scale.
pub const FIT_SHARE: f64 = 0.95;
/// Free border of every tile (mm of paper) that repeats the neighbouring tile's edge.
const OVERLAP_MM: f64 = 8.0;
/// At most this many tiles per layer and view; beyond, labels shrink instead.
const MAX_TILES: usize = 48;

/// A view direction of the key plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    Plan,
    Axonometric,
}

impl View {
    pub fn name(self) -> &'static str {
        match self {
            View::Plan => "plan view",
            View::Axonometric => "axonometric view",
        }
    }
    /// Model point → view plane (model units).
    pub fn project(self, p: DVec3) -> DVec2 {
        match self {
            View::Plan => DVec2::new(p.x, p.y),
            View::Axonometric => {
                let (s, c) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
                DVec2::new((p.x - p.y) * c, (p.x + p.y) * s + p.z)
            }
        }
    }
}

/// One label in view coordinates: text, anchor point, rotation, and the size of its
/// place (the largest text height in view units at which it fits).
struct Label {
    text: String,
    at: DVec2,
    rotation: f64,
    layer: Layer,
    /// Text height (view units) at which the label just fits its place.
    fit_height: f64,
    anchor: TextAnchor,
    /// Shift on paper (mm) from `at` to the text's anchor point: beam ids sit just
    /// above their beam line and node ids just above the node point, so no line
    /// runs through a text.
    offset_mm: DVec2,
}

/// What a layer of pages shows.
struct Content {
    title: &'static str,
    lines: Vec<(Layer, DVec2, DVec2)>,
    dots: Vec<DVec2>,
    labels: Vec<Label>,
}

/// The key plan's inputs: the mesh and, when known, the panel ids (in face order)
/// and the beam structure.
pub struct KeyPlanInput<'a> {
    pub mesh: &'a CpMesh,
    pub panel_ids: Option<Vec<String>>,
    pub beams: Option<&'a Beams>,
    pub units: Units,
    pub paper: Paper,
}

/// (layer title, view, scale, tiles, labels, labels drawn at full size).
pub type PageStats = (String, View, Scale, usize, usize, usize);

/// Numbers a test or the manifest can check.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyPlanStats {
    pub pages: Vec<PageStats>,
}

fn incentre_2d(a: DVec2, b: DVec2, c: DVec2) -> (DVec2, f64) {
    let (la, lb, lc) = ((b - c).length(), (c - a).length(), (a - b).length());
    let p = la + lb + lc;
    let area = 0.5 * (b - a).perp_dot(c - a).abs();
    if p <= 0.0 {
        return (a, 0.0);
    }
    ((la * a + lb * b + lc * c) / p, 2.0 * area / p)
}

/// Text width per unit capital height.
fn width_per_height(text: &str) -> f64 {
    text_width(text, 1.0)
}

fn panel_content(input: &KeyPlanInput<'_>, view: View) -> Content {
    let m = input.mesh;
    let n = m.triangles.len();
    let p: Vec<DVec2> = m.positions.iter().map(|&x| view.project(x)).collect();
    let mut lines = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let mut labels = Vec::with_capacity(n);
    for (f, t) in m.triangles.iter().enumerate() {
        for k in 0..3 {
            let (i, j) = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
            if seen.insert((i, j)) {
                lines.push((Layer::Reference, p[i as usize], p[j as usize]));
            }
        }
        let [a, b, c] = t.map(|i| p[i as usize]);
        let (centre, r) = incentre_2d(a, b, c);
        let text = input
            .panel_ids
            .as_ref()
            .and_then(|ids| ids.get(f).cloned())
            .unwrap_or_else(|| IdFormat::new(IdKind::Panel, n).id(f));
        // The text box (w × h) fits the incircle when its half-diagonal ≤ r.
        let wph = width_per_height(&text);
        let fit = 2.0 * r / (wph * wph + 1.0).sqrt();
        labels.push(Label {
            text,
            at: centre,
            rotation: 0.0,
            layer: Layer::Label,
            fit_height: fit,
            anchor: TextAnchor::MiddleCentre,
            offset_mm: DVec2::ZERO,
        });
    }
    Content {
        title: "panels",
        lines,
        dots: Vec::new(),
        labels,
    }
}

fn structure_content(input: &KeyPlanInput<'_>, beams: &Beams, view: View) -> Content {
    let nn = beams.nodes.len();
    let node_at: Vec<DVec2> = beams
        .nodes
        .iter()
        .map(|x| view.project(x.position))
        .collect();
    let node_ids: Vec<String> = (0..nn)
        .map(|i| IdFormat::new(IdKind::Node, nn).id(i))
        .collect();
    let mut lines = Vec::new();
    let mut labels = Vec::new();
    // Panel outlines, faint, for orientation.
    let p: Vec<DVec2> = input
        .mesh
        .positions
        .iter()
        .map(|&x| view.project(x))
        .collect();
    let mut seen = std::collections::HashSet::new();
    for t in &input.mesh.triangles {
        for k in 0..3 {
            let (i, j) = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
            if seen.insert((i, j)) {
                lines.push((Layer::Reference, p[i as usize], p[j as usize]));
            }
        }
    }
    // The node label's half-width along any direction is at most half its width.
    let node_half = |i: usize| 0.5 * width_per_height(&node_ids[i]);
    // Shortest projected beam at each node: the node label must fit half of it.
    let mut shortest = vec![f64::INFINITY; nn];
    for b in &beams.beams {
        let (a, c) = (b.nodes[0] as usize, b.nodes[1] as usize);
        let l = (node_at[c] - node_at[a]).length();
        shortest[a] = shortest[a].min(l);
        shortest[c] = shortest[c].min(l);
    }
    let beam_ids = beams.beam_ids();
    for b in &beams.beams {
        let (a, c) = (b.nodes[0] as usize, b.nodes[1] as usize);
        let (pa, pc) = (view.project(b.ends[0]), view.project(b.ends[1]));
        lines.push((Layer::Engrave, pa, pc));
        let d = node_at[c] - node_at[a];
        let mut rotation = d.y.atan2(d.x);
        // Read left to right.
        if rotation > std::f64::consts::FRAC_PI_2 {
            rotation -= std::f64::consts::PI;
        } else if rotation <= -std::f64::consts::FRAC_PI_2 {
            rotation += std::f64::consts::PI;
        }
        let text = beam_ids.id(b.id as usize);
        // Along the beam: half the label + half a node label + a gap of half a
        // height, from the midpoint to each node, must fit half the beam.
        let need = 0.5 * width_per_height(&text) + node_half(a).max(node_half(c)) + 0.5;
        labels.push(Label {
            text,
            at: 0.5 * (node_at[a] + node_at[c]),
            rotation,
            layer: Layer::Label,
            fit_height: 0.5 * d.length() / need,
            anchor: TextAnchor::BaselineCentre,
            offset_mm: 0.4 * DVec2::new(-rotation.sin(), rotation.cos()),
        });
    }
    for (i, id) in node_ids.iter().enumerate() {
        // Above the node point, within half the shortest beam.
        let fit = 0.5 * shortest[i] / (node_half(i) + 0.5);
        labels.push(Label {
            text: id.clone(),
            at: node_at[i],
            rotation: 0.0,
            layer: Layer::Custom("NODES"),
            fit_height: if fit.is_finite() { fit } else { f64::MAX },
            anchor: TextAnchor::BaselineCentre,
            offset_mm: DVec2::new(0.0, 0.6),
        });
    }
    Content {
        title: "plates and nodes",
        lines,
        dots: node_at,
        labels,
    }
}

/// Standard scales from 10:1 down: 10:1, 5:1, 2:1, 1:1, 1:2, 1:5, 1:10, 1:20,
/// 1:25, 1:50, 1:100, ... (the same series as [`cpmesh_export::choose_scale`]).
fn standard_scales() -> impl Iterator<Item = Scale> {
    let enlarged = [10u32, 5, 2].map(|paper| Scale { paper, model: 1 });
    let reduced = (0..9u32).flat_map(|e| {
        let d = 10u32.pow(e);
        let mut v = vec![d, 2 * d];
        if e >= 1 {
            v.push(25 * d / 10);
        }
        v.push(5 * d);
        v.into_iter().map(|model| Scale { paper: 1, model })
    });
    enlarged.into_iter().chain(reduced)
}

/// The smallest standard scale whose factor (paper per model length, both in mm) is
/// at least `f` (10:1 if none is).
fn standard_scale_at_least(f: f64) -> Scale {
    standard_scales()
        .take_while(|s| s.factor() >= f)
        .last()
        .unwrap_or(Scale {
            paper: 10,
            model: 1,
        })
}

/// Draws one layer of one view on tiles; returns the figures and the stats row.
fn tiles(
    content: &Content,
    view: View,
    units: Units,
    paper: Paper,
) -> Result<(Vec<ReportFigure>, PageStats), ExportError> {
    let (fw, fh) = figure_area_mm(paper);
    let mm = units.mm_per_unit();
    // Bounds of the drawing (view units).
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for (_, a, b) in &content.lines {
        lo = lo.min(a.min(*b));
        hi = hi.max(a.max(*b));
    }
    for l in &content.labels {
        lo = lo.min(l.at);
        hi = hi.max(l.at);
    }
    let size = (hi - lo).max(DVec2::splat(1e-12));
    // Paper mm per view unit so that FIT_SHARE of the labels fit at LABEL_MM.
    let mut fits: Vec<f64> = content
        .labels
        .iter()
        .map(|l| l.fit_height)
        .filter(|f| f.is_finite() && *f > 0.0)
        .collect();
    fits.sort_by(f64::total_cmp);
    let q = fits
        .get(((1.0 - FIT_SHARE) * fits.len() as f64).floor() as usize)
        .copied()
        .unwrap_or(1.0);
    let (cw, ch) = (fw - 2.0 * OVERLAP_MM, fh - 2.0 * OVERLAP_MM);
    // Paper mm per view unit: what the labels need, capped so that a layer of a view
    // takes at most about MAX_TILES pages (then labels shrink).
    let needed = LABEL_MM / q;
    let cap = ((MAX_TILES as f64) * cw * ch / (size.x * size.y)).sqrt();
    let target = needed.min(cap) / mm;
    // The largest standard scale that still fits one page, if it is enough;
    // otherwise the smallest standard scale that is enough, on several tiles.
    let fit_one = (cw / size.x).min(ch / size.y) / mm;
    let scale = standard_scales()
        .find(|s| s.factor() <= fit_one)
        .filter(|s| s.factor() >= target)
        .unwrap_or_else(|| standard_scale_at_least(target));
    let k = scale.factor() * mm;
    let nx = ((size.x * k) / cw).ceil().max(1.0) as usize;
    let ny = ((size.y * k) / ch).ceil().max(1.0) as usize;
    // Centre the drawing in the tile grid.
    let origin = DVec2::new(
        lo.x * k - 0.5 * (nx as f64 * cw - size.x * k),
        lo.y * k - 0.5 * (ny as f64 * ch - size.y * k),
    );
    let total = nx * ny;
    let mut figures = Vec::new();
    let mut full_size = 0usize;
    let label_height = |l: &Label| {
        let h = (l.fit_height * k).min(LABEL_MM);
        if h >= LABEL_MM {
            LABEL_MM
        } else {
            h.max(MIN_LABEL_MM)
        }
    };
    for l in &content.labels {
        if label_height(l) >= LABEL_MM {
            full_size += 1;
        }
    }
    let scale_text = format!("scale {scale} on {}", paper_name(paper));
    if total > 1 {
        figures.push(overview(content, view, nx, ny, origin, k, cw, ch, paper)?);
    }
    for ty in (0..ny).rev() {
        for tx in 0..nx {
            // Tile core in paper mm (drawing coordinates × k − origin).
            let core_lo = DVec2::new(tx as f64 * cw, ty as f64 * ch);
            let core_hi = core_lo + DVec2::new(cw, ch);
            let to_sheet = |v: DVec2| v * k - origin - core_lo + DVec2::splat(OVERLAP_MM);
            let mut rec = RecordingSink::new();
            let name = format!(
                "key plan {} {} {}/{}",
                content.title,
                view.name(),
                tile_number(tx, ty, nx, ny),
                total
            );
            rec.begin_sheet(&name, fw, fh);
            let window = (DVec2::ZERO, DVec2::new(fw, fh));
            for (layer, a, b) in &content.lines {
                if let Some((p, q)) = clip(to_sheet(*a), to_sheet(*b), window) {
                    rec.line(*layer, pt(p), pt(q));
                }
            }
            for d in &content.dots {
                let p = to_sheet(*d);
                if inside(p, window, 0.6) {
                    rec.circle(Layer::Drill, pt(p), 0.5);
                }
            }
            for l in &content.labels {
                let a = l.at * k - origin;
                // Each label once per view: in the tile whose core holds its anchor.
                let in_core = a.x >= core_lo.x
                    && a.y >= core_lo.y
                    && (a.x < core_hi.x || tx + 1 == nx)
                    && (a.y < core_hi.y || ty + 1 == ny);
                if !in_core {
                    continue;
                }
                let h = label_height(l);
                let p = to_sheet(l.at);
                let half = 0.5 * text_width(&l.text, h).max(h) + l.offset_mm.length() + 0.1;
                if !inside(p, window, half) {
                    continue; // cannot happen with OVERLAP_MM > a label's half-width
                }
                let at = p + l.offset_mm;
                rec.text(l.layer, pt(at), h, l.rotation, l.anchor, &l.text);
            }
            rec.sheet_note("scale", &scale_text);
            rec.end_sheet();
            let drawing = take_sheet(rec)?;
            figures.push(ReportFigure {
                title: format!(
                    "Key plan: {}, {} ({scale_text}){}",
                    content.title,
                    view.name(),
                    if total > 1 {
                        format!(", tile {} of {total}", tile_number(tx, ty, nx, ny))
                    } else {
                        String::new()
                    }
                ),
                drawing,
                role: FigureRole::KeyPlan,
            });
        }
    }
    Ok((
        figures,
        (
            content.title.to_string(),
            view,
            scale,
            total,
            content.labels.len(),
            full_size,
        ),
    ))
}

fn paper_name(p: Paper) -> String {
    match p {
        Paper::A3Landscape => "A3".into(),
        Paper::A4Landscape => "A4".into(),
        Paper::Custom {
            width_mm,
            height_mm,
        } => format!("{width_mm} x {height_mm} mm"),
    }
}

/// Tiles numbered row by row from the top left, 1-based.
fn tile_number(tx: usize, ty: usize, nx: usize, ny: usize) -> usize {
    (ny - 1 - ty) * nx + tx + 1
}

/// The one sheet drawn into `rec`; an invalid drawing call (a non-finite coordinate
/// from a degenerate mesh) is an error, not a silently empty page.
fn take_sheet(rec: RecordingSink) -> Result<RecordedSheet, ExportError> {
    let mut sheets = rec.finish()?;
    match sheets.len() {
        1 => Ok(sheets.remove(0)),
        n => Err(ExportError::SheetCount(n)),
    }
}

#[allow(clippy::too_many_arguments)]
fn overview(
    content: &Content,
    view: View,
    nx: usize,
    ny: usize,
    origin: DVec2,
    k: f64,
    cw: f64,
    ch: f64,
    paper: Paper,
) -> Result<ReportFigure, ExportError> {
    let (fw, fh) = figure_area_mm(paper);
    let (gw, gh) = (nx as f64 * cw, ny as f64 * ch);
    let s = ((fw - 2.0) / gw).min((fh - 2.0) / gh);
    let off = DVec2::new((fw - gw * s) / 2.0, (fh - gh * s) / 2.0);
    let map = |v: DVec2| (v * k - origin) * s + off;
    let mut rec = RecordingSink::new();
    rec.begin_sheet("key plan overview", fw, fh);
    let window = (DVec2::ZERO, DVec2::new(fw, fh));
    for (layer, a, b) in &content.lines {
        if *layer == Layer::Reference
            && let Some((p, q)) = clip(map(*a), map(*b), window)
        {
            rec.line(Layer::Reference, pt(p), pt(q));
        }
    }
    for ty in 0..ny {
        for tx in 0..nx {
            let a = DVec2::new(tx as f64 * cw, ty as f64 * ch) * s + off;
            let b = a + DVec2::new(cw, ch) * s;
            rec.polyline(
                Layer::Cut,
                &[
                    pt(a),
                    pt(DVec2::new(b.x, a.y)),
                    pt(b),
                    pt(DVec2::new(a.x, b.y)),
                ],
                true,
            );
            let h = (0.25 * (b - a).min_element()).clamp(2.0, 8.0);
            rec.text(
                Layer::Label,
                pt(0.5 * (a + b)),
                h,
                0.0,
                TextAnchor::MiddleCentre,
                &tile_number(tx, ty, nx, ny).to_string(),
            );
        }
    }
    rec.end_sheet();
    Ok(ReportFigure {
        title: format!(
            "Key plan: {}, {}: the {} tiles on the following pages",
            content.title,
            view.name(),
            nx * ny
        ),
        drawing: take_sheet(rec)?,
        role: FigureRole::KeyPlan,
    })
}

fn pt(v: DVec2) -> Point2 {
    Point2::new(v.x, v.y)
}

fn inside(p: DVec2, w: (DVec2, DVec2), margin: f64) -> bool {
    p.x >= w.0.x + margin && p.y >= w.0.y + margin && p.x <= w.1.x - margin && p.y <= w.1.y - margin
}

/// Liang–Barsky clipping of the segment a–b to the window.
fn clip(a: DVec2, b: DVec2, w: (DVec2, DVec2)) -> Option<(DVec2, DVec2)> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-d.x, a.x - w.0.x),
        (d.x, w.1.x - a.x),
        (-d.y, a.y - w.0.y),
        (d.y, w.1.y - a.y),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then(|| (a + t0 * d, a + t1 * d))
}

/// The key plan figures: for each view (plan, axonometric) the panels layer and, with
/// beams, the plates-and-nodes layer, each as an overview (when tiled) and its tiles.
pub fn key_plan(
    input: &KeyPlanInput<'_>,
) -> Result<(Vec<ReportFigure>, KeyPlanStats), ExportError> {
    let mut figures = Vec::new();
    let mut stats = KeyPlanStats { pages: Vec::new() };
    for view in [View::Plan, View::Axonometric] {
        let mut contents = vec![panel_content(input, view)];
        if let Some(b) = input.beams {
            contents.push(structure_content(input, b, view));
        }
        for c in &contents {
            let (f, s) = tiles(c, view, input.units, input.paper)?;
            figures.extend(f);
            stats.pages.push(s);
        }
    }
    Ok((figures, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_scales() {
        assert_eq!(standard_scale_at_least(0.04).to_string(), "1:25");
        assert_eq!(standard_scale_at_least(0.05).to_string(), "1:20");
        assert_eq!(standard_scale_at_least(3.0).to_string(), "5:1");
        assert_eq!(standard_scale_at_least(1.0).to_string(), "1:1");
        assert_eq!(standard_scale_at_least(0.3).to_string(), "1:2");
        for f in [1e-6, 0.0013, 0.02, 0.7, 4.0] {
            assert!(standard_scale_at_least(f).factor() >= f, "{f}");
        }
    }

    #[test]
    fn clipping_keeps_segments_inside() {
        let w = (DVec2::ZERO, DVec2::new(10.0, 5.0));
        let (p, q) = clip(DVec2::new(-5.0, 2.0), DVec2::new(15.0, 2.0), w).unwrap();
        assert_eq!((p, q), (DVec2::new(0.0, 2.0), DVec2::new(10.0, 2.0)));
        assert!(clip(DVec2::new(-5.0, 7.0), DVec2::new(15.0, 7.0), w).is_none());
    }
}
