//! PDF output through printpdf 0.12 (operation lists, builtin Helvetica).

use std::f64::consts::{FRAC_PI_2, TAU};
use std::fmt;
use std::path::Path;

use printpdf::{
    BuiltinFont, Color, Line, LinePoint, Mm, Op, PdfDocument, PdfFontHandle, PdfPage,
    PdfSaveOptions, Point, Pt, Rgb, TextItem, TextMatrix,
};

use crate::recording::{RecordingSink, arc_sweep, delegate_sink};
use crate::util::{CAP_HEIGHT_EM, anchor_offset, fnv1a, text_width, write_file_atomic};
use crate::{ExportError, Layer, Point2, RecordedSheet, Shape, Units};

const PT_PER_MM: f64 = 72.0 / 25.4;

/// Paper size; sheets are always laid out in landscape.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Paper {
    A4Landscape,
    #[default]
    A3Landscape,
    /// Any size in millimetres (width, height).
    Custom {
        width_mm: f64,
        height_mm: f64,
    },
}

impl Paper {
    /// (width, height) in millimetres.
    pub fn size_mm(self) -> (f64, f64) {
        match self {
            Paper::A4Landscape => (297.0, 210.0),
            Paper::A3Landscape => (420.0, 297.0),
            Paper::Custom {
                width_mm,
                height_mm,
            } => (width_mm, height_mm),
        }
    }
}

/// Options of [`PdfWriter`].
#[derive(Clone, Debug)]
pub struct PdfOptions {
    /// Shown in every title block and footer, and as the document title.
    pub project: String,
    pub units: Units,
    pub paper: Paper,
    /// What a title block says about the sheets (material, thickness, date, revision).
    pub title_block: TitleBlock,
}

impl Default for PdfOptions {
    fn default() -> Self {
        Self {
            project: "cpmesh".into(),
            units: Units::Millimetres,
            paper: Paper::A3Landscape,
            title_block: TitleBlock::default(),
        }
    }
}

/// The fields of a sheet page's title block besides project, sheet, stock size,
/// scale and units; `None` prints `-` (date: `not dated`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TitleBlock {
    pub material: Option<String>,
    /// As printed, with its unit: `3 mm`.
    pub thickness: Option<String>,
    /// `YYYY-MM-DD`.
    pub date: Option<String>,
    pub revision: Option<String>,
}

/// A drawing scale `paper : model`, e.g. 1:5 (`paper = 1, model = 5`) or 2:1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Scale {
    pub paper: u32,
    pub model: u32,
}

impl Scale {
    /// Paper length per model length.
    pub fn factor(self) -> f64 {
        f64::from(self.paper) / f64::from(self.model)
    }
}

impl fmt::Display for Scale {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.paper, self.model)
    }
}

/// The largest standard scale (10:1, 5:1, 2:1, 1:1, 1:2, 1:5, 1:10, 1:20, 1:25,
/// 1:50, then 1, 2, 2.5, 5 × powers of ten) at which a `model_w` × `model_h` mm
/// drawing fits into `avail_w` × `avail_h` mm of paper.
pub fn choose_scale(model_w: f64, model_h: f64, avail_w: f64, avail_h: f64) -> Scale {
    let fits = |s: Scale| model_w * s.factor() <= avail_w && model_h * s.factor() <= avail_h;
    for paper in [10, 5, 2] {
        let s = Scale { paper, model: 1 };
        if fits(s) {
            return s;
        }
    }
    let mut decade: u32 = 1;
    loop {
        for m in [1, 2, 5] {
            let s = Scale {
                paper: 1,
                model: m * decade,
            };
            if fits(s) {
                return s;
            }
            if m == 2 && decade >= 10 {
                let s = Scale {
                    paper: 1,
                    model: 25 * decade / 10,
                };
                if fits(s) {
                    return s;
                }
            }
        }
        match decade.checked_mul(10) {
            Some(d) if d <= 1_000_000_000 => decade = d,
            _ => {
                return Scale {
                    paper: 1,
                    model: decade.saturating_mul(5),
                };
            }
        }
    }
}

#[derive(Clone, Debug)]
enum PageSpec {
    Sheet(usize),
    Text {
        title: String,
        lines: Vec<String>,
    },
    Table {
        title: String,
        header: Vec<String>,
        rows: Vec<Vec<String>>,
    },
    Figure {
        title: String,
        figure: RecordedSheet,
    },
}

/// Cut sheets and report pages as one PDF.
///
/// Each sheet drawn through [`crate::DrawingSink`] becomes a page at the largest
/// standard scale that fits the paper, with a title block (project, sheet,
/// scale, units, the sheet's notes such as the part count, page number).
/// Report pages are added in call order between the sheets, front pages
/// ([`PdfWriter::add_front_text_page`], ...) before every sheet and report page,
/// in their call order. The only date is the title block's, from the options; the
/// file identifier is derived from the content, so equal input gives equal bytes.
#[derive(Debug)]
pub struct PdfWriter {
    opts: PdfOptions,
    rec: RecordingSink,
    front: Vec<PageSpec>,
    pages: Vec<PageSpec>,
    sheets_placed: usize,
}

delegate_sink!(PdfWriter, rec);

/// Frame margin and title strip height on sheet pages (mm).
const MARGIN: f64 = 10.0;
const STRIP: f64 = 14.0;

impl PdfWriter {
    pub fn new(opts: PdfOptions) -> Self {
        Self {
            opts,
            rec: RecordingSink::new(),
            front: Vec::new(),
            pages: Vec::new(),
            sheets_placed: 0,
        }
    }

    fn place_sheets(&mut self) {
        while self.sheets_placed < self.rec.sheets.len() {
            self.pages.push(PageSpec::Sheet(self.sheets_placed));
            self.sheets_placed += 1;
        }
    }

    /// A page of plain text lines (continued on further pages if long).
    pub fn add_text_page(&mut self, title: &str, lines: &[String]) {
        self.place_sheets();
        self.pages.push(PageSpec::Text {
            title: title.to_owned(),
            lines: lines.to_vec(),
        });
    }

    /// A table; numeric cells are right-aligned, the header repeats on
    /// continuation pages.
    pub fn add_table_page(&mut self, title: &str, header: &[&str], rows: &[Vec<String>]) {
        self.place_sheets();
        self.pages.push(PageSpec::Table {
            title: title.to_owned(),
            header: header.iter().map(|s| (*s).to_owned()).collect(),
            rows: rows.to_vec(),
        });
    }

    /// A figure drawn through a [`RecordingSink`] (e.g. a histogram), scaled to
    /// fit the page; the same recording can go to [`crate::SvgWriter`].
    pub fn add_figure_page(&mut self, title: &str, figure: &RecordedSheet) {
        self.place_sheets();
        self.pages.push(PageSpec::Figure {
            title: title.to_owned(),
            figure: figure.clone(),
        });
    }

    /// A text page before the sheets (cover, summary).
    pub fn add_front_text_page(&mut self, title: &str, lines: &[String]) {
        self.front.push(PageSpec::Text {
            title: title.to_owned(),
            lines: lines.to_vec(),
        });
    }

    /// A table before the sheets (bill of materials, sheet list).
    pub fn add_front_table_page(&mut self, title: &str, header: &[&str], rows: &[Vec<String>]) {
        self.front.push(PageSpec::Table {
            title: title.to_owned(),
            header: header.iter().map(|s| (*s).to_owned()).collect(),
            rows: rows.to_vec(),
        });
    }

    /// A figure before the sheets (the key plan).
    pub fn add_front_figure_page(&mut self, title: &str, figure: &RecordedSheet) {
        self.front.push(PageSpec::Figure {
            title: title.to_owned(),
            figure: figure.clone(),
        });
    }

    /// The scale the sheet `index` (in drawing order) is printed at.
    pub fn sheet_scale(&self, index: usize) -> Option<Scale> {
        self.rec.sheets.get(index).map(|s| self.scale_for(s))
    }

    fn scale_for(&self, s: &RecordedSheet) -> Scale {
        let (pw, ph) = self.opts.paper.size_mm();
        let k = self.opts.units.mm_per_unit();
        choose_scale(
            s.width * k,
            s.height * k,
            pw - 2.0 * MARGIN - 10.0,
            ph - 2.0 * MARGIN - STRIP - 10.0,
        )
    }

    /// The whole document.
    pub fn to_bytes(&self) -> Result<Vec<u8>, ExportError> {
        let sheets = self.rec.checked_sheets()?;
        let mut specs = self.front.clone();
        specs.extend(self.pages.iter().cloned());
        for i in self.sheets_placed..sheets.len() {
            specs.push(PageSpec::Sheet(i));
        }
        if specs.is_empty() {
            return Err(ExportError::NoSheets);
        }
        let (pw, ph) = self.opts.paper.size_mm();
        // Lay out first (pagination), then number the pages.
        let mut bodies: Vec<Canvas> = Vec::new();
        for spec in &specs {
            match spec {
                PageSpec::Sheet(i) => bodies.push(self.sheet_page(&sheets[*i], *i, sheets.len())),
                PageSpec::Text { title, lines } => bodies.extend(text_pages(pw, ph, title, lines)),
                PageSpec::Table {
                    title,
                    header,
                    rows,
                } => bodies.extend(table_pages(pw, ph, title, header, rows)),
                PageSpec::Figure { title, figure } => {
                    bodies.push(figure_page(pw, ph, title, figure))
                }
            }
        }
        let n = bodies.len();
        let pages: Vec<PdfPage> = bodies
            .into_iter()
            .enumerate()
            .map(|(i, mut c)| {
                if !c.has_title_block {
                    let footer = format!("{} \u{2014} page {} / {}", self.opts.project, i + 1, n);
                    let w = text_width(&footer, 2.0);
                    c.text(
                        pw - MARGIN - w,
                        MARGIN - 5.0,
                        2.0,
                        0.0,
                        BuiltinFont::Helvetica,
                        [90; 3],
                        &footer,
                    );
                } else {
                    let label = format!("{} / {}", i + 1, n);
                    let (x, y) = c.page_cell;
                    c.text(x, y, 3.0, 0.0, BuiltinFont::Helvetica, [0; 3], &label);
                }
                PdfPage::new(Mm(pw as f32), Mm(ph as f32), c.ops)
            })
            .collect();
        let mut doc = PdfDocument::new(&self.opts.project);
        doc.with_pages(pages);
        let mut warnings = Vec::new();
        let opts = PdfSaveOptions {
            optimize: true,
            subset_fonts: true,
            secure: true,
            image_optimization: None,
        };
        let mut bytes = doc.save(&opts, &mut warnings);
        fix_file_id(&mut bytes)?;
        Ok(bytes)
    }

    pub fn finish_to_file(&self, path: &Path) -> Result<(), ExportError> {
        write_file_atomic(path, &self.to_bytes()?)
    }

    fn sheet_page(&self, s: &RecordedSheet, index: usize, count: usize) -> Canvas {
        let (pw, ph) = self.opts.paper.size_mm();
        let mut c = Canvas {
            has_title_block: true,
            ..Canvas::default()
        };
        // Frame and title strip.
        c.stroke([0; 3], 0.35);
        c.rect(MARGIN, MARGIN, pw - 2.0 * MARGIN, ph - 2.0 * MARGIN);
        c.stroke([0; 3], 0.25);
        c.polyline(
            &[(MARGIN, MARGIN + STRIP), (pw - MARGIN, MARGIN + STRIP)],
            false,
        );
        let scale = self.scale_for(s);
        let notes = s
            .notes
            .iter()
            .map(|(k, v)| format!("{k}: {v}"))
            .collect::<Vec<_>>()
            .join(", ");
        // The sheet is recorded in the drawing unit.
        let u = self.opts.units;
        let stock = format!(
            "{} x {} {}",
            crate::format_number(s.width, 3),
            crate::format_number(s.height, 3),
            u.abbrev()
        );
        let tb = &self.opts.title_block;
        let or_dash = |v: &Option<String>| v.clone().unwrap_or_else(|| "-".into());
        let cells: [(&str, String, f64); 11] = [
            ("PROJECT", self.opts.project.clone(), 0.13),
            (
                "SHEET",
                format!("{} ({} of {count})", s.name, index + 1),
                0.1,
            ),
            ("STOCK", stock, 0.1),
            ("MATERIAL", or_dash(&tb.material), 0.11),
            ("THICKNESS", or_dash(&tb.thickness), 0.06),
            ("SCALE", scale.to_string(), 0.05),
            ("UNITS", u.abbrev().to_owned(), 0.04),
            (
                "DATE",
                tb.date.clone().unwrap_or_else(|| "not dated".into()),
                0.07,
            ),
            ("REV", or_dash(&tb.revision), 0.04),
            ("NOTES", notes, 0.22),
            ("PAGE", String::new(), 0.08),
        ];
        let inner = pw - 2.0 * MARGIN;
        let mut x = MARGIN;
        for (i, (cap, val, frac)) in cells.iter().enumerate() {
            let w = inner * frac;
            if i > 0 {
                c.stroke([0; 3], 0.25);
                c.polyline(&[(x, MARGIN), (x, MARGIN + STRIP)], false);
            }
            c.text(
                x + 2.0,
                MARGIN + STRIP - 4.0,
                1.8,
                0.0,
                BuiltinFont::Helvetica,
                [100; 3],
                cap,
            );
            if i == cells.len() - 1 {
                c.page_cell = (x + 2.0, MARGIN + 3.5);
            } else {
                // Shrink long values to the cell width rather than overflow.
                let h = 3.0f64.min((w - 4.0) / text_width(val, 1.0).max(1e-9));
                c.text(
                    x + 2.0,
                    MARGIN + 3.5,
                    h,
                    0.0,
                    BuiltinFont::Helvetica,
                    [0; 3],
                    val,
                );
            }
            x += w;
        }
        // Drawing, centred in the area above the strip.
        let k = self.opts.units.mm_per_unit() * scale.factor();
        let (ax0, ay0) = (MARGIN + 5.0, MARGIN + STRIP + 5.0);
        let (aw, ah) = (pw - 2.0 * MARGIN - 10.0, ph - 2.0 * MARGIN - STRIP - 10.0);
        let ox = ax0 + (aw - s.width * k) / 2.0;
        let oy = ay0 + (ah - s.height * k) / 2.0;
        c.draw_sheet(s, ox, oy, k);
        c
    }
}

/// Replaces the two random-looking strings of the trailer's `/ID` (printpdf
/// draws them from a process-global counter, so a second save in the same
/// process differs) with a hash of the rest of the file, same length, so the
/// cross-reference offsets stay valid.
fn fix_file_id(bytes: &mut [u8]) -> Result<(), ExportError> {
    let key = b"/ID[";
    let pos = bytes
        .windows(key.len())
        .rposition(|w| w == key)
        .ok_or_else(|| ExportError::Pdf("no /ID in the PDF trailer".into()))?;
    let start = pos + key.len();
    let end = start
        + bytes[start..]
            .iter()
            .position(|&b| b == b']')
            .ok_or_else(|| ExportError::Pdf("unterminated /ID".into()))?;
    let mut body = bytes[..start].to_vec();
    body.extend_from_slice(&bytes[end..]);
    let mut seed = 0u64;
    let mut in_string = false;
    let mut nibbles: Vec<u8> = Vec::new();
    for b in bytes[start..end].iter_mut() {
        match *b {
            b'(' => in_string = true,
            b')' => in_string = false,
            _ if in_string => {
                if nibbles.is_empty() {
                    let h = fnv1a(&body, seed);
                    seed += 1;
                    nibbles = (0..16).map(|i| ((h >> (4 * i)) & 0xF) as u8).collect();
                }
                // 'A'..'P': plain letters need no escaping in a literal string.
                *b = b'A' + nibbles.pop().unwrap_or(0);
            }
            _ => {}
        }
    }
    Ok(())
}

/// Accumulates page operations in millimetres.
#[derive(Default)]
struct Canvas {
    ops: Vec<Op>,
    stroke: Option<([u8; 3], f64)>,
    has_title_block: bool,
    page_cell: (f64, f64),
}

fn pt(x: f64, y: f64) -> Point {
    Point {
        x: Pt((x * PT_PER_MM) as f32),
        y: Pt((y * PT_PER_MM) as f32),
    }
}

fn rgb(c: [u8; 3]) -> Color {
    Color::Rgb(Rgb::new(
        f32::from(c[0]) / 255.0,
        f32::from(c[1]) / 255.0,
        f32::from(c[2]) / 255.0,
        None,
    ))
}

/// Line width on paper per layer (mm): cuts heaviest, reference lightest.
fn layer_width(l: Layer) -> f64 {
    match l {
        Layer::Cut => 0.35,
        Layer::Reference => 0.18,
        _ => 0.25,
    }
}

impl Canvas {
    fn stroke(&mut self, colour: [u8; 3], width_mm: f64) {
        if self.stroke == Some((colour, width_mm)) {
            return;
        }
        self.ops.push(Op::SetOutlineColor { col: rgb(colour) });
        self.ops.push(Op::SetOutlineThickness {
            pt: Pt((width_mm * PT_PER_MM) as f32),
        });
        self.stroke = Some((colour, width_mm));
    }

    fn polyline(&mut self, pts: &[(f64, f64)], closed: bool) {
        let points = pts
            .iter()
            .map(|&(x, y)| LinePoint {
                p: pt(x, y),
                bezier: false,
            })
            .collect();
        self.ops.push(Op::DrawLine {
            line: Line {
                points,
                is_closed: closed,
            },
        });
    }

    fn rect(&mut self, x: f64, y: f64, w: f64, h: f64) {
        self.polyline(&[(x, y), (x + w, y), (x + w, y + h), (x, y + h)], true);
    }

    /// A CCW arc as cubic Béziers of at most 90° each (error < 3e-4 of r).
    fn arc(&mut self, cx: f64, cy: f64, r: f64, start: f64, sweep: f64, closed: bool) {
        let n = (sweep / FRAC_PI_2).ceil().max(1.0) as usize;
        let d = sweep / n as f64;
        let k = 4.0 / 3.0 * (d / 4.0).tan() * r;
        let mut points = vec![LinePoint {
            p: pt(cx + r * start.cos(), cy + r * start.sin()),
            bezier: false,
        }];
        for i in 0..n {
            let a0 = start + d * i as f64;
            let a1 = a0 + d;
            let (s0, c0, s1, c1) = (a0.sin(), a0.cos(), a1.sin(), a1.cos());
            let p0 = (cx + r * c0, cy + r * s0);
            let p1 = (cx + r * c1, cy + r * s1);
            points.push(LinePoint {
                p: pt(p0.0 - k * s0, p0.1 + k * c0),
                bezier: true,
            });
            points.push(LinePoint {
                p: pt(p1.0 + k * s1, p1.1 - k * c1),
                bezier: true,
            });
            points.push(LinePoint {
                p: pt(p1.0, p1.1),
                bezier: false,
            });
        }
        self.ops.push(Op::DrawLine {
            line: Line {
                points,
                is_closed: closed,
            },
        });
    }

    /// Text with capital height `h` mm, baseline start at (x, y).
    fn text(
        &mut self,
        x: f64,
        y: f64,
        h: f64,
        rot: f64,
        font: BuiltinFont,
        colour: [u8; 3],
        s: &str,
    ) {
        if s.is_empty() {
            return;
        }
        let size = h / CAP_HEIGHT_EM * PT_PER_MM;
        let (sn, cs) = (rot.sin() as f32, rot.cos() as f32);
        let p = pt(x, y);
        self.ops.push(Op::StartTextSection);
        self.ops.push(Op::SetFillColor { col: rgb(colour) });
        self.ops.push(Op::SetFont {
            font: PdfFontHandle::Builtin(font),
            size: Pt(size as f32),
        });
        self.ops.push(Op::SetTextMatrix {
            matrix: TextMatrix::Raw([cs, sn, -sn, cs, p.x.0, p.y.0]),
        });
        self.ops.push(Op::ShowText {
            items: vec![TextItem::Text(s.to_owned())],
        });
        self.ops.push(Op::EndTextSection);
    }

    /// Draws a recorded sheet with its origin at (ox, oy) mm, `k` mm per unit.
    fn draw_sheet(&mut self, s: &RecordedSheet, ox: f64, oy: f64, k: f64) {
        let m = |p: Point2| (ox + p.x * k, oy + p.y * k);
        for shape in &s.shapes {
            let layer = shape.layer();
            self.stroke(layer.rgb(), layer_width(layer));
            match shape {
                Shape::Polyline { points, closed, .. } => {
                    let pts: Vec<_> = points.iter().map(|p| m(*p)).collect();
                    self.polyline(&pts, *closed);
                }
                Shape::Line { a, b, .. } => self.polyline(&[m(*a), m(*b)], false),
                Shape::Circle { centre, radius, .. } => {
                    let (x, y) = m(*centre);
                    self.arc(x, y, radius * k, 0.0, TAU, true);
                }
                Shape::Arc {
                    centre,
                    radius,
                    start_angle,
                    end_angle,
                    ..
                } => {
                    let (x, y) = m(*centre);
                    let sweep = arc_sweep(*start_angle, *end_angle);
                    self.arc(x, y, radius * k, *start_angle, sweep, false);
                }
                Shape::Text {
                    at,
                    height,
                    rotation,
                    anchor,
                    text,
                    ..
                } => {
                    let (dx, dy) = anchor_offset(*anchor, text, *height);
                    let (sn, cs) = rotation.sin_cos();
                    let base = Point2::new(at.x + dx * cs - dy * sn, at.y + dx * sn + dy * cs);
                    let (x, y) = m(base);
                    self.text(
                        x,
                        y,
                        height * k,
                        *rotation,
                        BuiltinFont::Helvetica,
                        layer.rgb(),
                        text,
                    );
                }
            }
        }
    }
}

fn title(c: &mut Canvas, pw: f64, ph: f64, t: &str) -> f64 {
    c.text(
        MARGIN,
        ph - MARGIN - 5.0,
        5.0,
        0.0,
        BuiltinFont::HelveticaBold,
        [0; 3],
        t,
    );
    c.stroke([0; 3], 0.3);
    c.polyline(
        &[
            (MARGIN, ph - MARGIN - 8.0),
            (pw - MARGIN, ph - MARGIN - 8.0),
        ],
        false,
    );
    title_bottom(ph)
}

fn text_pages(pw: f64, ph: f64, t: &str, lines: &[String]) -> Vec<Canvas> {
    let lead = 5.5;
    let per_page = (((ph - MARGIN - 15.0) - (MARGIN + 5.0)) / lead)
        .floor()
        .max(1.0) as usize;
    let chunks: Vec<&[String]> = if lines.is_empty() {
        vec![&[]]
    } else {
        lines.chunks(per_page).collect()
    };
    chunks
        .iter()
        .enumerate()
        .map(|(i, chunk)| {
            let mut c = Canvas::default();
            let head = if i == 0 {
                t.to_owned()
            } else {
                format!("{t} (continued)")
            };
            let mut y = title(&mut c, pw, ph, &head);
            for l in *chunk {
                c.text(MARGIN, y, 2.6, 0.0, BuiltinFont::Helvetica, [0; 3], l);
                y -= lead;
            }
            c
        })
        .collect()
}

fn is_numeric(s: &str) -> bool {
    let s = s.trim();
    !s.is_empty() && s.parse::<f64>().is_ok()
}

fn table_pages(pw: f64, ph: f64, t: &str, header: &[String], rows: &[Vec<String>]) -> Vec<Canvas> {
    let ncol = header
        .len()
        .max(rows.iter().map(Vec::len).max().unwrap_or(0));
    let pad = 3.0;
    let mut widths = vec![0.0f64; ncol];
    for (j, h) in header.iter().enumerate() {
        widths[j] = widths[j].max(text_width(h, 1.0));
    }
    for r in rows {
        for (j, cell) in r.iter().enumerate() {
            widths[j] = widths[j].max(text_width(cell, 1.0));
        }
    }
    let avail = pw - 2.0 * MARGIN;
    let need_per_h: f64 = widths.iter().sum();
    // Capital height that makes the table fit the width, at most 2.4 mm.
    let h = 2.4f64
        .min((avail - pad * ncol as f64) / need_per_h.max(1e-9))
        .max(0.8);
    let lead = h * 2.1;
    let col_w: Vec<f64> = widths.iter().map(|w| w * h + pad).collect();
    let per_page = (((ph - MARGIN - 15.0 - lead) - (MARGIN + 5.0)) / lead)
        .floor()
        .max(1.0) as usize;
    let chunks: Vec<&[Vec<String>]> = if rows.is_empty() {
        vec![&[]]
    } else {
        rows.chunks(per_page).collect()
    };
    let row = |c: &mut Canvas, y: f64, cells: &[String], font: BuiltinFont| {
        let mut x = MARGIN;
        for (j, w) in col_w.iter().enumerate() {
            if let Some(cell) = cells.get(j) {
                let tx = if is_numeric(cell) {
                    x + w - pad - text_width(cell, h)
                } else {
                    x
                };
                c.text(tx, y, h, 0.0, font, [0; 3], cell);
            }
            x += w;
        }
    };
    let total_w: f64 = col_w.iter().sum::<f64>() - pad;
    chunks
        .iter()
        .enumerate()
        .map(|(i, chunk)| {
            let mut c = Canvas::default();
            let head = if i == 0 {
                t.to_owned()
            } else {
                format!("{t} (continued)")
            };
            let mut y = title(&mut c, pw, ph, &head);
            row(&mut c, y, header, BuiltinFont::HelveticaBold);
            // Rule below the header's descenders, well above the first row.
            c.stroke([0; 3], 0.2);
            c.polyline(
                &[(MARGIN, y - 0.5 * h), (MARGIN + total_w, y - 0.5 * h)],
                false,
            );
            y -= lead * 1.2;
            for r in *chunk {
                row(&mut c, y, r, BuiltinFont::Helvetica);
                y -= lead;
            }
            c
        })
        .collect()
}

/// The area (width, height in mm) a figure page of `paper` gives its figure: a
/// figure of exactly this size is drawn at 1:1, so a generator that sizes its figure
/// to it controls the printed size of every text and line.
pub fn figure_area_mm(paper: Paper) -> (f64, f64) {
    let (pw, ph) = paper.size_mm();
    (pw - 2.0 * MARGIN, title_bottom(ph) - (MARGIN + 5.0))
}

/// Where the body of a page with a [`title`] starts (mm from the bottom).
fn title_bottom(ph: f64) -> f64 {
    ph - MARGIN - 15.0
}

fn figure_page(pw: f64, ph: f64, t: &str, fig: &RecordedSheet) -> Canvas {
    let mut c = Canvas::default();
    let top = title(&mut c, pw, ph, t);
    let (aw, ah) = (pw - 2.0 * MARGIN, top - (MARGIN + 5.0));
    let k = (aw / fig.width).min(ah / fig.height);
    let ox = MARGIN + (aw - fig.width * k) / 2.0;
    let oy = MARGIN + 5.0 + (ah - fig.height * k) / 2.0;
    c.draw_sheet(fig, ox, oy, k);
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sheet_scale_accounts_for_units() {
        use crate::DrawingSink;
        // 2.5 m x 1.25 m = 2500 x 1250 mm: 1:10 on A3, as in millimetres.
        let mut w = PdfWriter::new(PdfOptions {
            units: Units::Metres,
            ..PdfOptions::default()
        });
        w.begin_sheet("s", 2.5, 1.25);
        w.end_sheet();
        assert_eq!(
            w.sheet_scale(0).map(|s| s.to_string()).as_deref(),
            Some("1:10")
        );
    }

    #[test]
    fn scales_are_standard_and_fit() {
        // A 2500 x 1250 mm sheet on A3 (about 390 x 250 mm available): 1:10.
        assert_eq!(
            choose_scale(2500.0, 1250.0, 390.0, 250.0).to_string(),
            "1:10"
        );
        assert_eq!(choose_scale(1000.0, 500.0, 390.0, 250.0).to_string(), "1:5");
        assert_eq!(choose_scale(300.0, 200.0, 390.0, 250.0).to_string(), "1:1");
        assert_eq!(choose_scale(30.0, 20.0, 390.0, 250.0).to_string(), "10:1");
        assert_eq!(
            choose_scale(6000.0, 3000.0, 390.0, 250.0).to_string(),
            "1:20"
        );
        assert_eq!(
            choose_scale(9000.0, 3000.0, 390.0, 250.0).to_string(),
            "1:25"
        );
        for (w, h) in [(1.0, 1.0), (123.0, 4567.0), (1e7, 1.0)] {
            let s = choose_scale(w, h, 390.0, 250.0);
            assert!(w * s.factor() <= 390.0 && h * s.factor() <= 250.0, "{s}");
        }
    }
}
