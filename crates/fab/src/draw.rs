//! Drawing a layout into any `DrawingSink` (DXF, PDF, SVG, recording).

use cpmesh_export::{DrawingSink, Layer, Point2, TextAnchor, text_width};

use crate::geom::{P2, bounds, min_area_rotation, signed_area, transform};
use crate::{ArcOperation, FlatPart, Layout};

/// Options of [`draw_sheets_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct DrawOptions {
    /// Largest label (capital) height; labels shrink to fit inside their part.
    pub label_height: f64,
    /// Drill mark circle radius; `None`: 5 % of each part's inradius (triangles) or
    /// of its short side (other parts), so marks stay visible and inside.
    pub drill_radius: Option<f64>,
    /// Drawing units per model unit (e.g. 10 to draw a cm model in mm).
    pub scale: f64,
    /// Sheet names are this prefix plus the 1-based two-digit number (`01`, ...).
    pub sheet_prefix: String,
}

impl Default for DrawOptions {
    fn default() -> Self {
        Self {
            label_height: 0.25,
            drill_radius: None,
            scale: 1.0,
            sheet_prefix: String::new(),
        }
    }
}

/// [`draw_sheets_with`] with default options.
pub fn draw_sheets(layout: &Layout, parts: &[FlatPart], sink: &mut dyn DrawingSink) {
    draw_sheets_with(layout, parts, sink, &DrawOptions::default());
}

/// A sheet's name as drawn: prefix + 1-based number padded to the digits of the
/// sheet count (the [`crate::id`] convention, so `sheet_100` sorts after `sheet_099`).
pub fn sheet_name(prefix: &str, sheet: usize, sheets: usize) -> String {
    format!("{prefix}{}", crate::id::IdFormat::number(sheet, sheets))
}

/// Per sheet: the border on REFERENCE, each outline as a closed polyline on CUT,
/// engraved circles and lines on ENGRAVE, the part's arcs as true arcs on ENGRAVE or
/// CUT (each by its [`ArcOperation`]; a whole-turn arc as a circle), drill marks as small circles on DRILL
/// (wholly inside the part, see [`FlatPart::drill_positions`]),
/// the part id on LABEL (inside the part, reading along its longest edge or long
/// side, never upside down), and the note `parts = n`.
pub fn draw_sheets_with(
    layout: &Layout,
    parts: &[FlatPart],
    sink: &mut dyn DrawingSink,
    opts: &DrawOptions,
) {
    let k = opts.scale;
    let pt = |p: P2| Point2::new(p[0] * k, p[1] * k);
    for sheet in 0..layout.sheets {
        let [w, h] = layout.sheet_sizes[sheet];
        let on: Vec<usize> = layout.parts_on_sheet(sheet).collect();
        sink.begin_sheet(
            &sheet_name(&opts.sheet_prefix, sheet, layout.sheets),
            w * k,
            h * k,
        );
        sink.sheet_note("parts", &on.len().to_string());
        sink.polyline(
            Layer::Reference,
            &[pt([0.0, 0.0]), pt([w, 0.0]), pt([w, h]), pt([0.0, h])],
            true,
        );
        for &i in &on {
            let part = &parts[i];
            let pl = &layout.placements[i];
            let outline = layout.placed_outline(part, i);
            let pts: Vec<Point2> = outline.iter().map(|&p| pt(p)).collect();
            sink.polyline(Layer::Cut, &pts, true);
            for &(c, r) in &part.engrave_circles {
                sink.circle(Layer::Engrave, pt(pl.apply(c)), r * k);
            }
            for l in &part.engrave_lines {
                sink.line(Layer::Engrave, pt(pl.apply(l[0])), pt(pl.apply(l[1])));
            }
            for a in &part.arcs {
                let a = pl.apply_arc(a);
                let layer = match a.operation {
                    ArcOperation::Engrave => Layer::Engrave,
                    ArcOperation::Cut => Layer::Cut,
                };
                if a.is_circle() {
                    sink.circle(layer, pt(a.centre), a.radius * k);
                } else {
                    sink.arc(layer, pt(a.centre), a.radius * k, a.start, a.end);
                }
            }
            let label = label_for(&outline, &part.id, opts.label_height);
            let dr = opts.drill_radius.unwrap_or(0.05 * label.size);
            for d in part.drill_positions(dr) {
                sink.circle(Layer::Drill, pt(pl.apply(d)), dr * k);
            }
            if !part.id.is_empty() && label.height > 0.0 {
                sink.text(
                    Layer::Label,
                    pt(label.at),
                    label.height * k,
                    label.angle,
                    TextAnchor::MiddleCentre,
                    &part.id,
                );
            }
        }
        sink.end_sheet();
    }
}

struct Label {
    at: P2,
    height: f64,
    angle: f64,
    /// Inradius (triangles) or short side: the part's "size" for drill marks.
    size: f64,
}

/// Reading direction folded into (−90°, 90°] so no label is upside down.
fn readable(angle: f64) -> f64 {
    let mut a = angle.sin().atan2(angle.cos());
    if a > std::f64::consts::FRAC_PI_2 + 1e-12 {
        a -= std::f64::consts::PI;
    } else if a <= -std::f64::consts::FRAC_PI_2 + 1e-12 {
        a += std::f64::consts::PI;
    }
    a
}

fn label_for(outline: &[P2], id: &str, max_height: f64) -> Label {
    let unit_width = text_width(id, 1.0).max(1e-9);
    if outline.len() == 3 {
        let o = outline;
        let len = |i: usize| {
            let (a, b) = (o[i], o[(i + 1) % 3]);
            (b[0] - a[0]).hypot(b[1] - a[1])
        };
        let l = [len(1), len(2), len(0)]; // side opposite vertex i
        let per = l[0] + l[1] + l[2];
        let inc = [
            (l[0] * o[0][0] + l[1] * o[1][0] + l[2] * o[2][0]) / per,
            (l[0] * o[0][1] + l[1] * o[1][1] + l[2] * o[2][1]) / per,
        ];
        let r = 2.0 * signed_area(o).abs() / per;
        // The label sits halfway from the incentre towards the longest edge, inside
        // the incircle: at 0.5 r (+ half its height) the chord is ≥ 1.52 r wide.
        let e = (0..3).fold(0, |b, i| {
            if len(i) > len(b) * (1.0 + 1e-12) {
                i
            } else {
                b
            }
        });
        let (a, b) = (o[e], o[(e + 1) % 3]);
        let d = [(b[0] - a[0]) / len(e), (b[1] - a[1]) / len(e)];
        let t = (inc[0] - a[0]) * d[0] + (inc[1] - a[1]) * d[1];
        let foot = [a[0] + t * d[0], a[1] + t * d[1]];
        let u = [(foot[0] - inc[0]) / r, (foot[1] - inc[1]) / r];
        let height = max_height.min(0.3 * r).min(1.45 * r / unit_width);
        Label {
            at: [inc[0] + 0.5 * r * u[0], inc[1] + 0.5 * r * u[1]],
            height,
            angle: readable(d[1].atan2(d[0])),
            size: r,
        }
    } else {
        let a = min_area_rotation(outline);
        let turned: Vec<P2> = outline.iter().map(|&p| transform(p, a, [0.0; 2])).collect();
        let (lo, hi) = bounds(&turned);
        let (len, short) = (hi[0] - lo[0], hi[1] - lo[1]);
        let c = transform([(lo[0] + hi[0]) * 0.5, (lo[1] + hi[1]) * 0.5], -a, [0.0; 2]);
        let height = max_height.min(0.4 * short).min(0.7 * len / unit_width);
        Label {
            at: c,
            height,
            angle: readable(-a),
            size: short,
        }
    }
}
