//! The trade-off figure: planarity against the largest shift, one point per
//! continuation round, drawn once through a `DrawingSink` (SVG file and PDF page).

use cpmesh_export::{
    DrawingSink, ExportError, Layer, Point2, RecordedSheet, RecordingSink, TextAnchor,
    format_number,
};

use crate::structure::Round;

/// Figure size in millimetres (fits a report page).
const W: f64 = 160.0;
const H: f64 = 100.0;
const LEFT: f64 = 22.0;
const RIGHT: f64 = 8.0;
const BOTTOM: f64 = 18.0;
const TOP: f64 = 12.0;
const TEXT: f64 = 2.5;

/// log10 of the hexagon non-planarity (floored at 1e-16, the double-precision floor)
/// against the largest shift in % of L.
pub fn tradeoff_figure(title: &str, rounds: &[Round]) -> Result<RecordedSheet, ExportError> {
    let pts: Vec<(f64, f64)> = rounds
        .iter()
        .map(|r| {
            (
                100.0 * r.max_shift,
                r.max_hexagon_nonplanarity.max(1e-16).log10(),
            )
        })
        .collect();
    let x1 = pts.iter().map(|p| p.0).fold(0.0, f64::max).max(1e-3) * 1.1;
    let y0 = pts.iter().map(|p| p.1).fold(0.0, f64::min).floor();
    let y1 = pts.iter().map(|p| p.1).fold(y0 + 1.0, f64::max).ceil();
    let at = |x: f64, y: f64| {
        Point2::new(
            LEFT + x / x1 * (W - LEFT - RIGHT),
            BOTTOM + (y - y0) / (y1 - y0) * (H - BOTTOM - TOP),
        )
    };
    let mut s = RecordingSink::new();
    s.begin_sheet(title, W, H);
    let (lo, hi) = (at(0.0, y0), at(x1, y1));
    s.polyline(
        Layer::Reference,
        &[lo, Point2::new(hi.x, lo.y), hi, Point2::new(lo.x, hi.y)],
        true,
    );
    s.text(
        Layer::Label,
        Point2::new(W / 2.0, H - TOP / 2.0),
        3.5,
        0.0,
        TextAnchor::MiddleCentre,
        title,
    );
    s.text(
        Layer::Label,
        Point2::new((lo.x + hi.x) / 2.0, 5.0),
        TEXT,
        0.0,
        TextAnchor::MiddleCentre,
        "largest vertex shift (% of mean edge length)",
    );
    s.text(
        Layer::Label,
        Point2::new(6.0, (lo.y + hi.y) / 2.0),
        TEXT,
        std::f64::consts::FRAC_PI_2,
        TextAnchor::MiddleCentre,
        "log10 max hexagon non-planarity",
    );
    let mut y = y0;
    while y <= y1 + 1e-9 {
        let p = at(0.0, y);
        s.line(Layer::Reference, p, Point2::new(p.x - 1.5, p.y));
        s.text(
            Layer::Label,
            Point2::new(p.x - 2.5, p.y),
            TEXT,
            0.0,
            TextAnchor::MiddleRight,
            &format_number(y, 0),
        );
        y += if y1 - y0 > 10.0 { 2.0 } else { 1.0 };
    }
    let step = nice_step(x1);
    let mut x = 0.0;
    while x <= x1 + 1e-12 {
        let p = at(x, y0);
        s.line(Layer::Reference, p, Point2::new(p.x, p.y - 1.5));
        s.text(
            Layer::Label,
            Point2::new(p.x, p.y - 4.0),
            TEXT,
            0.0,
            TextAnchor::MiddleCentre,
            &format_number(x, 3),
        );
        x += step;
    }
    let line: Vec<Point2> = pts.iter().map(|&(x, y)| at(x, y)).collect();
    if line.len() > 1 {
        s.polyline(Layer::Engrave, &line, false);
    }
    for (p, r) in line.iter().zip(rounds) {
        s.circle(Layer::Cut, *p, 1.0);
        s.text(
            Layer::Label,
            Point2::new(p.x + 2.0, p.y + 1.5),
            2.0,
            0.0,
            TextAnchor::BaselineLeft,
            &format!("w={:.0e}", r.closeness_weight),
        );
    }
    s.end_sheet();
    Ok(s.finish()?.remove(0))
}

/// 1, 2 or 5 × 10^k giving about five intervals over [0, range].
fn nice_step(range: f64) -> f64 {
    let raw = range / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * mag)
}
