//! Small plots drawn through a `DrawingSink`, so one drawing serves SVG and PDF.

use cpmesh_export::{
    DrawingSink, Layer, Point2, RecordedSheet, RecordingSink, TextAnchor, format_number,
};

use crate::AnglesError;

/// Figure size in millimetres (fits a portrait A4 report page with margins).
const W: f64 = 160.0;
const H: f64 = 100.0;
const LEFT: f64 = 20.0;
const RIGHT: f64 = 6.0;
const BOTTOM: f64 = 18.0;
const TOP: f64 = 12.0;
const TEXT: f64 = 2.5;

const DATA: Layer = Layer::Engrave;
const MARK: Layer = Layer::Cut;

/// A step of 1, 2 or 5 × 10^k giving at most about `ticks` intervals over `range`.
pub fn nice_step(range: f64, ticks: usize) -> f64 {
    if !(range.is_finite() && range > 0.0) {
        return 1.0;
    }
    let raw = range / ticks.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * mag)
}

struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Frame {
    fn at(&self, x: f64, y: f64) -> Point2 {
        Point2::new(
            LEFT + (x - self.x0) / (self.x1 - self.x0) * (W - LEFT - RIGHT),
            BOTTOM + (y - self.y0) / (self.y1 - self.y0) * (H - BOTTOM - TOP),
        )
    }
}

fn axes(
    sink: &mut dyn DrawingSink,
    f: &Frame,
    title: &str,
    x_label: &str,
    y_label: &str,
    y_step: f64,
) {
    let (lo, hi) = (f.at(f.x0, f.y0), f.at(f.x1, f.y1));
    sink.polyline(
        Layer::Reference,
        &[lo, Point2::new(hi.x, lo.y), hi, Point2::new(lo.x, hi.y)],
        true,
    );
    sink.text(
        Layer::Label,
        Point2::new(W / 2.0, H - TOP / 2.0),
        3.5,
        0.0,
        TextAnchor::MiddleCentre,
        title,
    );
    sink.text(
        Layer::Label,
        Point2::new((lo.x + hi.x) / 2.0, 4.0),
        TEXT,
        0.0,
        TextAnchor::MiddleCentre,
        x_label,
    );
    sink.text(
        Layer::Label,
        Point2::new(5.0, (lo.y + hi.y) / 2.0),
        TEXT,
        std::f64::consts::FRAC_PI_2,
        TextAnchor::MiddleCentre,
        y_label,
    );
    let mut k = 0;
    loop {
        let y = f.y0 + k as f64 * y_step;
        if y > f.y1 + 1e-9 * y_step {
            break;
        }
        let p = f.at(f.x0, y);
        sink.line(Layer::Reference, p, Point2::new(p.x - 1.5, p.y));
        sink.text(
            Layer::Label,
            Point2::new(p.x - 2.5, p.y),
            TEXT,
            0.0,
            TextAnchor::MiddleRight,
            &format_number(y, 6),
        );
        k += 1;
    }
}

/// Histogram: bars `[start, end) -> count`, with an optional marked value (the mean).
pub fn histogram(
    title: &str,
    x_label: &str,
    bins: &[(f64, f64, usize)],
    mark: Option<(f64, &str)>,
) -> Result<RecordedSheet, AnglesError> {
    let mut sink = RecordingSink::new();
    sink.begin_sheet(title, W, H);
    let (x0, x1) = match (bins.first(), bins.last()) {
        (Some(a), Some(b)) => (a.0, b.1),
        _ => (0.0, 1.0),
    };
    let max = bins.iter().map(|b| b.2).max().unwrap_or(0).max(1) as f64;
    let y_step = nice_step(max, 5).max(1.0);
    let f = Frame {
        x0,
        x1,
        y0: 0.0,
        y1: (max / y_step).ceil() * y_step,
    };
    axes(&mut sink, &f, title, x_label, "count", y_step);
    for &(a, b, c) in bins.iter().filter(|b| b.2 > 0) {
        let (p, q) = (f.at(a, 0.0), f.at(b, c as f64));
        sink.polyline(
            DATA,
            &[p, Point2::new(q.x, p.y), q, Point2::new(p.x, q.y)],
            true,
        );
    }
    let x_step = nice_step(x1 - x0, 8);
    let mut x = (x0 / x_step).ceil() * x_step;
    while x <= x1 + 1e-9 * x_step {
        let p = f.at(x, 0.0);
        sink.line(Layer::Reference, p, Point2::new(p.x, p.y - 1.5));
        sink.text(
            Layer::Label,
            Point2::new(p.x, p.y - 4.5),
            TEXT,
            0.0,
            TextAnchor::MiddleCentre,
            &format_number(x, 6),
        );
        x += x_step;
    }
    if let Some((v, label)) = mark
        && v.is_finite()
        && v >= x0
        && v <= x1
    {
        let (p, q) = (f.at(v, 0.0), f.at(v, f.y1));
        sink.line(MARK, p, q);
        sink.text(
            MARK,
            Point2::new(q.x + 1.0, q.y - 4.0),
            TEXT,
            0.0,
            TextAnchor::BaselineLeft,
            label,
        );
    }
    sink.end_sheet();
    Ok(sink.finish()?.remove(0))
}

/// Line chart over categories (equally spaced x positions labelled `x_labels`), one
/// polyline with point markers per series, legend top right.
pub fn category_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    x_labels: &[String],
    series: &[(&str, Vec<f64>)],
) -> Result<RecordedSheet, AnglesError> {
    let mut sink = RecordingSink::new();
    sink.begin_sheet(title, W, H);
    let n = x_labels.len().max(1);
    let max = series
        .iter()
        .flat_map(|s| s.1.iter().copied())
        .fold(0.0f64, f64::max)
        .max(1.0);
    let y_step = nice_step(max, 5).max(1.0);
    let f = Frame {
        x0: -0.5,
        x1: n as f64 - 0.5,
        y0: 0.0,
        y1: (max / y_step).ceil() * y_step,
    };
    axes(&mut sink, &f, title, x_label, y_label, y_step);
    for (k, l) in x_labels.iter().enumerate() {
        let p = f.at(k as f64, 0.0);
        sink.line(Layer::Reference, p, Point2::new(p.x, p.y - 1.5));
        sink.text(
            Layer::Label,
            Point2::new(p.x, p.y - 4.5),
            TEXT,
            0.0,
            TextAnchor::MiddleCentre,
            l,
        );
    }
    let layers = [DATA, MARK, Layer::Drill];
    for (i, (name, ys)) in series.iter().enumerate() {
        let layer = layers[i % layers.len()];
        let pts: Vec<Point2> = ys
            .iter()
            .enumerate()
            .map(|(k, &y)| f.at(k as f64, y))
            .collect();
        if pts.len() > 1 {
            sink.polyline(layer, &pts, false);
        }
        for p in &pts {
            sink.circle(layer, *p, 0.8);
        }
        let legend = Point2::new(W - RIGHT - 48.0, H - TOP - 5.0 - 5.0 * i as f64);
        sink.line(layer, legend, Point2::new(legend.x + 6.0, legend.y));
        sink.text(
            Layer::Label,
            Point2::new(legend.x + 8.0, legend.y),
            TEXT,
            0.0,
            TextAnchor::MiddleLeft,
            name,
        );
    }
    sink.end_sheet();
    Ok(sink.finish()?.remove(0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(10.0, 5), 2.0);
        assert_eq!(nice_step(37.0, 8), 5.0);
        assert_eq!(nice_step(0.9, 5), 0.2);
    }
}
