//! SVG output: one document per sheet or figure, in model units.

use std::f64::consts::{PI, TAU};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::dxf::unique_file_names;
use crate::recording::{RecordingSink, arc_sweep, delegate_sink};
use crate::util::{CAP_HEIGHT_EM, format_number, write_file_atomic};
use crate::{ExportError, Layer, Point2, RecordedSheet, Shape, TextAnchor, Units};

/// Options of [`SvgWriter`] / [`sheet_to_svg`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SvgOptions {
    /// Declared physical size: `width="…mm"` (inches for [`Units::Inches`]).
    pub units: Units,
    /// Stroke width in model units; `None`: 0.1 % of the larger sheet side.
    pub stroke_width: Option<f64>,
}

/// Sheets as SVG documents; the viewBox is the sheet in model units (y up in
/// the model, flipped for SVG), one `<g id="LAYER">` per layer.
#[derive(Debug, Default)]
pub struct SvgWriter {
    opts: SvgOptions,
    rec: RecordingSink,
}

delegate_sink!(SvgWriter, rec);

impl SvgWriter {
    pub fn new(opts: SvgOptions) -> Self {
        Self {
            opts,
            rec: RecordingSink::new(),
        }
    }

    /// (sheet name, SVG text) per sheet, in drawing order.
    pub fn documents(&self) -> Result<Vec<(String, String)>, ExportError> {
        let sheets = self.rec.checked_sheets()?;
        if sheets.is_empty() {
            return Err(ExportError::NoSheets);
        }
        Ok(sheets
            .iter()
            .map(|s| (s.name.clone(), sheet_to_svg(s, &self.opts)))
            .collect())
    }

    /// One file per sheet in `dir`, named like [`crate::DxfSheetWriter::write_sheets`].
    pub fn write_sheets(&self, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, ExportError> {
        let docs = self.documents()?;
        let names = unique_file_names(docs.iter().map(|(n, _)| n.as_str()), stem, "svg");
        let mut out = Vec::new();
        for ((_, text), name) in docs.iter().zip(names) {
            let p = dir.join(name);
            write_file_atomic(&p, text.as_bytes())?;
            out.push(p);
        }
        Ok(out)
    }

    /// Writes the only sheet (a figure, usually) to `path`.
    pub fn finish_to_file(&self, path: &Path) -> Result<(), ExportError> {
        let docs = self.documents()?;
        if docs.len() != 1 {
            return Err(ExportError::SheetCount(docs.len()));
        }
        write_file_atomic(path, docs[0].1.as_bytes())
    }
}

fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            c if c.is_control() => o.push(' '),
            c => o.push(c),
        }
    }
    o
}

/// XML ids must be names; layer names may hold spaces etc.
fn xml_id(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.starts_with(|c: char| c.is_alphabetic() || c == '_') {
        s
    } else {
        format!("_{s}")
    }
}

fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// One sheet as a standalone SVG document.
pub fn sheet_to_svg(s: &RecordedSheet, opts: &SvgOptions) -> String {
    let n = |v: f64| format_number(v, 6);
    let h = s.height;
    // Model (y up) to SVG user space (y down).
    let p = |q: Point2| format!("{} {}", n(q.x), n(h - q.y));
    let (size_unit, per_unit) = match opts.units {
        Units::Inches => ("in", 1.0),
        Units::Feet => ("in", 12.0),
        u => ("mm", u.mm_per_unit()),
    };
    let stroke = opts.stroke_width.unwrap_or(0.001 * s.width.max(s.height));
    let mut o = String::new();
    let _ = writeln!(o, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{}{u}" height="{}{u}" viewBox="0 0 {} {}">"#,
        n(s.width * per_unit),
        n(s.height * per_unit),
        n(s.width),
        n(s.height),
        u = size_unit
    );
    let _ = writeln!(o, "<title>{}</title>", esc(&s.name));
    if !s.notes.is_empty() {
        let notes: Vec<String> = s.notes.iter().map(|(k, v)| format!("{k}: {v}")).collect();
        let _ = writeln!(o, "<desc>{}</desc>", esc(&notes.join("; ")));
    }
    // Layers in a fixed order: standard ones, then custom ones by first use.
    let mut layers: Vec<Layer> = Layer::STANDARD.to_vec();
    layers.extend(s.custom_layers());
    for layer in layers {
        let shapes: Vec<&Shape> = s.shapes.iter().filter(|x| x.layer() == layer).collect();
        if shapes.is_empty() {
            continue;
        }
        let col = hex(layer.rgb());
        let _ = writeln!(
            o,
            r#"<g id="{}" fill="none" stroke="{col}" stroke-width="{}" stroke-linecap="round" stroke-linejoin="round">"#,
            xml_id(layer.name()),
            n(stroke)
        );
        for shape in shapes {
            match shape {
                Shape::Polyline { points, closed, .. } => {
                    let pts: Vec<String> = points.iter().map(|q| p(*q).replace(' ', ",")).collect();
                    let tag = if *closed { "polygon" } else { "polyline" };
                    let _ = writeln!(o, r#"<{tag} points="{}"/>"#, pts.join(" "));
                }
                Shape::Line { a, b, .. } => {
                    let _ = writeln!(
                        o,
                        r#"<line x1="{}" y1="{}" x2="{}" y2="{}"/>"#,
                        n(a.x),
                        n(h - a.y),
                        n(b.x),
                        n(h - b.y)
                    );
                }
                Shape::Circle { centre, radius, .. } => {
                    let _ = writeln!(
                        o,
                        r#"<circle cx="{}" cy="{}" r="{}"/>"#,
                        n(centre.x),
                        n(h - centre.y),
                        n(*radius)
                    );
                }
                Shape::Arc {
                    centre,
                    radius,
                    start_angle,
                    end_angle,
                    ..
                } => {
                    let sweep = arc_sweep(*start_angle, *end_angle);
                    let at = |a: f64| {
                        Point2::new(centre.x + radius * a.cos(), centre.y + radius * a.sin())
                    };
                    let r = n(*radius);
                    // y is flipped, so counter-clockwise in the model is SVG's
                    // negative-angle direction: sweep-flag 0. A full turn needs
                    // two halves (an arc to its own start point draws nothing).
                    let mut d = format!("M {}", p(at(*start_angle)));
                    if sweep >= TAU {
                        let _ = write!(d, " A {r} {r} 0 0 0 {}", p(at(start_angle + PI)));
                        let _ = write!(d, " A {r} {r} 0 0 0 {}", p(at(*start_angle)));
                    } else {
                        let large = i32::from(sweep > PI);
                        let _ = write!(d, " A {r} {r} 0 {large} 0 {}", p(at(start_angle + sweep)));
                    }
                    let _ = writeln!(o, r#"<path d="{d}"/>"#);
                }
                Shape::Text {
                    at,
                    height,
                    rotation,
                    anchor,
                    text,
                    ..
                } => {
                    let ta = match anchor {
                        TextAnchor::BaselineLeft | TextAnchor::MiddleLeft => "start",
                        TextAnchor::BaselineCentre | TextAnchor::MiddleCentre => "middle",
                        TextAnchor::BaselineRight | TextAnchor::MiddleRight => "end",
                    };
                    let middle = matches!(
                        anchor,
                        TextAnchor::MiddleLeft | TextAnchor::MiddleCentre | TextAnchor::MiddleRight
                    );
                    // Shift by half the capital height rather than rely on
                    // dominant-baseline, which viewers implement unevenly.
                    let dy = if middle { height / 2.0 } else { 0.0 };
                    let _ = writeln!(
                        o,
                        r#"<text transform="translate({}) rotate({})" y="{}" font-family="Helvetica, Arial, sans-serif" font-size="{}" text-anchor="{ta}" fill="{col}" stroke="none">{}</text>"#,
                        p(*at),
                        n(-rotation.to_degrees()),
                        n(dy),
                        n(height / CAP_HEIGHT_EM),
                        esc(text)
                    );
                }
            }
        }
        let _ = writeln!(o, "</g>");
    }
    let _ = writeln!(o, "</svg>");
    o
}
