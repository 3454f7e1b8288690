//! Drawing sinks: DXF, PDF, SVG and a recording sink.
//!
//! Generators and the sheet layout draw through one small trait, [`DrawingSink`]
//! (in the spirit of lyon's geometry builders): sheets, polylines, lines, circles,
//! arcs and texts, each on a [`Layer`]. Every writer implements it:
//!
//! * [`DxfSheetWriter`] — 2D cut sheets as AutoCAD R2000 (AC1015) DXF, written by
//!   hand (the `dxf` crate's output fails ezdxf's strict reader or audit, see
//!   the top of `src/dxf.rs`), one file per sheet or all sheets side by side; 1:1 scale,
//!   `$INSUNITS` set.
//! * [`Dxf3dWriter`] — the 3D model: true 3D circles (with extrusion direction),
//!   arcs, lines, points, 3D polylines, 3D faces and texts (part ids) on free-form layers.
//! * [`PdfWriter`] — one page per sheet at a standard scale with a title block,
//!   plus report pages (text, tables, figures drawn through the sink).
//! * [`SvgWriter`] — one SVG document per sheet or figure, in model units.
//! * [`RecordingSink`] — remembers every call; used by tests and to draw a figure
//!   once and place it in several outputs ([`RecordedSheet::replay`]).
//!
//! Drawing calls never fail; the first invalid call (non-finite coordinate,
//! drawing outside a sheet, ...) is remembered and reported as an [`ExportError`]
//! when the output is produced. Every `finish_to_file` / `write_sheets` writes
//! through [`write_file_atomic`]: a temporary file in the target folder, then a
//! rename, so a failed write leaves nothing behind. All outputs are byte-for-byte
//! deterministic (no dates, handles assigned in order).
//!
//! Coordinates are model units ([`Units`], millimetres by default), y up, angles in
//! radians counter-clockwise. A text `height` is the height of capital letters
//! (the DXF convention).
//!
//! ```
//! use cpmesh_export::{DrawingSink, DxfSheetWriter, Layer, Point2, RecordingSink, TextAnchor, Units};
//!
//! // Anything that draws takes `&mut dyn DrawingSink`, so it can target every writer.
//! fn draw_part(sink: &mut dyn DrawingSink) {
//!     sink.begin_sheet("S1", 200.0, 100.0);
//!     sink.polyline(Layer::Reference, &[Point2::new(0.0, 0.0), Point2::new(200.0, 0.0),
//!         Point2::new(200.0, 100.0), Point2::new(0.0, 100.0)], true);
//!     sink.polyline(Layer::Cut, &[Point2::new(10.0, 10.0), Point2::new(90.0, 10.0),
//!         Point2::new(50.0, 80.0)], true);
//!     sink.circle(Layer::Drill, Point2::new(50.0, 35.0), 2.0);
//!     sink.text(Layer::Label, Point2::new(50.0, 25.0), 5.0, 0.0, TextAnchor::MiddleCentre, "P-1");
//!     sink.end_sheet();
//! }
//!
//! let mut rec = RecordingSink::new();
//! draw_part(&mut rec);
//! assert_eq!(rec.sheets[0].shapes.len(), 4);
//!
//! let mut dxf = DxfSheetWriter::new(Units::Millimetres);
//! draw_part(&mut dxf);
//! let files = dxf.sheet_files()?; // one DXF per sheet: (sheet name, bytes)
//! let text = String::from_utf8(files[0].1.clone()).unwrap();
//! assert!(text.contains("$INSUNITS\n 70\n4\n"));
//! assert!(text.contains("LWPOLYLINE"));
//! # Ok::<(), cpmesh_export::ExportError>(())
//! ```

use std::path::PathBuf;

mod dxf;
mod pdf;
mod recording;
mod svg;
mod util;

/// Length unit of the drawing coordinates, declared in every output (the one unit
/// list of cpmesh, from `cpmesh-units`).
pub use cpmesh_units::Units;
pub use dxf::{Dxf3dWriter, DxfSheetWriter};
pub use pdf::{Paper, PdfOptions, PdfWriter, Scale, TitleBlock, choose_scale, figure_area_mm};
pub use recording::{RecordedSheet, RecordingSink, Shape};
pub use svg::{SvgOptions, SvgWriter, sheet_to_svg};
pub use util::{format_number, text_width, write_file_atomic};

/// A point in model units, y up.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Point2 {
    pub x: f64,
    pub y: f64,
}

impl Point2 {
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }
}

impl From<[f64; 2]> for Point2 {
    fn from(p: [f64; 2]) -> Self {
        Self::new(p[0], p[1])
    }
}

impl From<(f64, f64)> for Point2 {
    fn from(p: (f64, f64)) -> Self {
        Self::new(p.0, p.1)
    }
}

/// The operation a drawing element stands for. Shops map layers to machine
/// operations, so the names are fixed; each has a fixed AutoCAD colour index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Layer {
    /// Outlines to cut through (closed polylines).
    Cut,
    /// Marks engraved on the part (incircles, ...).
    Engrave,
    /// Drill marks (node axes).
    Drill,
    /// Part labels.
    Label,
    /// Not for the machine: sheet border, frames, plot axes.
    Reference,
    /// Any other layer (colour 7, black/white). The name must be a valid DXF
    /// layer name (no `<>/\":;?*|=,` or backtick); otherwise writers report
    /// [`ExportError::InvalidLayerName`].
    Custom(&'static str),
}

impl Layer {
    /// The five standard layers, in the order they appear in outputs.
    pub const STANDARD: [Layer; 5] = [
        Layer::Cut,
        Layer::Engrave,
        Layer::Drill,
        Layer::Label,
        Layer::Reference,
    ];

    /// The layer name as written to DXF and SVG.
    pub fn name(self) -> &'static str {
        match self {
            Layer::Cut => "CUT",
            Layer::Engrave => "ENGRAVE",
            Layer::Drill => "DRILL",
            Layer::Label => "LABEL",
            Layer::Reference => "REFERENCE",
            Layer::Custom(n) => n,
        }
    }

    /// AutoCAD colour index: CUT red 1, ENGRAVE blue 5, DRILL magenta 6,
    /// LABEL green 3, REFERENCE grey 8, custom 7.
    pub fn aci(self) -> u8 {
        match self {
            Layer::Cut => 1,
            Layer::Engrave => 5,
            Layer::Drill => 6,
            Layer::Label => 3,
            Layer::Reference => 8,
            Layer::Custom(_) => 7,
        }
    }

    /// The colour used on paper and screen (PDF, SVG): the ACI hue, darkened
    /// where the pure screen colour is hard to read on white.
    pub fn rgb(self) -> [u8; 3] {
        match self {
            Layer::Cut => [220, 0, 0],
            Layer::Engrave => [0, 0, 230],
            Layer::Drill => [190, 0, 190],
            Layer::Label => [0, 140, 0],
            Layer::Reference => [128, 128, 128],
            Layer::Custom(_) => [0, 0, 0],
        }
    }
}

/// Which point of a text the insertion point `at` is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum TextAnchor {
    #[default]
    BaselineLeft,
    BaselineCentre,
    BaselineRight,
    MiddleLeft,
    MiddleCentre,
    MiddleRight,
}

/// The drawing interface every writer implements.
///
/// Call order: `begin_sheet`, any drawing calls, `end_sheet`, repeated per sheet.
/// Calls never fail; a misuse is reported by the writer when it produces output.
pub trait DrawingSink {
    /// Starts a sheet of `width` × `height` model units with its lower-left
    /// corner at the origin. Becomes a DXF file (or an offset block of one),
    /// a PDF page, an SVG document.
    fn begin_sheet(&mut self, name: &str, width: f64, height: f64);
    /// A polyline through `points`; `closed` joins the last point to the first
    /// (a repeated first point at the end is dropped, so no edge is doubled).
    fn polyline(&mut self, layer: Layer, points: &[Point2], closed: bool);
    fn line(&mut self, layer: Layer, a: Point2, b: Point2);
    fn circle(&mut self, layer: Layer, centre: Point2, radius: f64);
    /// Counter-clockwise from `start_angle` to `end_angle` (radians). Equal
    /// angles (mod 2π) mean a full turn.
    fn arc(&mut self, layer: Layer, centre: Point2, radius: f64, start_angle: f64, end_angle: f64);
    /// Single-line text; `height` is the capital height in model units,
    /// `rotation` in radians counter-clockwise about `at`.
    fn text(
        &mut self,
        layer: Layer,
        at: Point2,
        height: f64,
        rotation: f64,
        anchor: TextAnchor,
        text: &str,
    );
    /// Free-form information about the current sheet (e.g. `("parts", "12")`),
    /// shown in the PDF title block and as SVG metadata; ignored by DXF.
    fn sheet_note(&mut self, _key: &str, _value: &str) {}
    fn end_sheet(&mut self);
}

/// Errors of the writers.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("cannot write {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A drawing call was invalid (the first such call is reported).
    #[error("invalid drawing call #{call} (sheet {sheet:?}): {message}")]
    InvalidDrawing {
        sheet: String,
        /// 0-based index of the call among all calls made to the sink.
        call: usize,
        message: String,
    },
    #[error(
        "invalid layer name {0:?}: must be non-empty, at most 255 characters, without <>/\\\":;?*|=,` or control characters"
    )]
    InvalidLayerName(String),
    #[error("nothing to write: no sheet was drawn")]
    NoSheets,
    #[error("expected exactly one sheet, found {0}")]
    SheetCount(usize),
    #[error("PDF generation failed: {0}")]
    Pdf(String),
}
