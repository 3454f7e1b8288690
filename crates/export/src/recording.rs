//! The recording sink: every call stored, validated once, replayable.

use std::collections::BTreeMap;

use crate::{DrawingSink, ExportError, Layer, Point2, TextAnchor};

/// One recorded drawing element.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Polyline {
        layer: Layer,
        points: Vec<Point2>,
        closed: bool,
    },
    Line {
        layer: Layer,
        a: Point2,
        b: Point2,
    },
    Circle {
        layer: Layer,
        centre: Point2,
        radius: f64,
    },
    Arc {
        layer: Layer,
        centre: Point2,
        radius: f64,
        start_angle: f64,
        end_angle: f64,
    },
    Text {
        layer: Layer,
        at: Point2,
        height: f64,
        rotation: f64,
        anchor: TextAnchor,
        text: String,
    },
}

impl Shape {
    pub fn layer(&self) -> Layer {
        match self {
            Shape::Polyline { layer, .. }
            | Shape::Line { layer, .. }
            | Shape::Circle { layer, .. }
            | Shape::Arc { layer, .. }
            | Shape::Text { layer, .. } => *layer,
        }
    }

    /// The DXF entity type [`crate::DxfSheetWriter`] writes for this shape.
    pub fn dxf_type(&self) -> &'static str {
        match self {
            Shape::Polyline { .. } => "LWPOLYLINE",
            Shape::Line { .. } => "LINE",
            Shape::Circle { .. } => "CIRCLE",
            Shape::Arc { .. } => "ARC",
            Shape::Text { .. } => "TEXT",
        }
    }

    fn draw(&self, sink: &mut dyn DrawingSink) {
        match self {
            Shape::Polyline {
                layer,
                points,
                closed,
            } => sink.polyline(*layer, points, *closed),
            Shape::Line { layer, a, b } => sink.line(*layer, *a, *b),
            Shape::Circle {
                layer,
                centre,
                radius,
            } => sink.circle(*layer, *centre, *radius),
            Shape::Arc {
                layer,
                centre,
                radius,
                start_angle,
                end_angle,
            } => sink.arc(*layer, *centre, *radius, *start_angle, *end_angle),
            Shape::Text {
                layer,
                at,
                height,
                rotation,
                anchor,
                text,
            } => sink.text(*layer, *at, *height, *rotation, *anchor, text),
        }
    }
}

/// One sheet as drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedSheet {
    pub name: String,
    pub width: f64,
    pub height: f64,
    pub shapes: Vec<Shape>,
    /// `sheet_note` calls in order.
    pub notes: Vec<(String, String)>,
}

impl RecordedSheet {
    /// Draws this sheet (begin, shapes, notes, end) into another sink.
    pub fn replay(&self, sink: &mut dyn DrawingSink) {
        sink.begin_sheet(&self.name, self.width, self.height);
        for (k, v) in &self.notes {
            sink.sheet_note(k, v);
        }
        for s in &self.shapes {
            s.draw(sink);
        }
        sink.end_sheet();
    }

    /// Number of shapes per (layer name, DXF entity type).
    pub fn counts_by_layer(&self) -> BTreeMap<(String, &'static str), usize> {
        let mut m = BTreeMap::new();
        for s in &self.shapes {
            *m.entry((s.layer().name().to_owned(), s.dxf_type()))
                .or_insert(0) += 1;
        }
        m
    }

    /// Layers used, standard ones first (fixed order), then custom ones in
    /// order of first use.
    pub(crate) fn custom_layers(&self) -> Vec<Layer> {
        let mut out: Vec<Layer> = Vec::new();
        for s in &self.shapes {
            let l = s.layer();
            if matches!(l, Layer::Custom(_)) && !out.contains(&l) {
                out.push(l);
            }
        }
        out
    }

    /// Bounding box of the sheet rectangle and everything drawn
    /// (texts count as their insertion point).
    pub fn bounds(&self) -> (Point2, Point2) {
        let mut lo = Point2::new(0.0f64.min(self.width), 0.0f64.min(self.height));
        let mut hi = Point2::new(0.0f64.max(self.width), 0.0f64.max(self.height));
        let mut add = |p: Point2, r: f64| {
            lo.x = lo.x.min(p.x - r);
            lo.y = lo.y.min(p.y - r);
            hi.x = hi.x.max(p.x + r);
            hi.y = hi.y.max(p.y + r);
        };
        for s in &self.shapes {
            match s {
                Shape::Polyline { points, .. } => points.iter().for_each(|p| add(*p, 0.0)),
                Shape::Line { a, b, .. } => {
                    add(*a, 0.0);
                    add(*b, 0.0)
                }
                Shape::Circle { centre, radius, .. } | Shape::Arc { centre, radius, .. } => {
                    add(*centre, *radius)
                }
                Shape::Text { at, .. } => add(*at, 0.0),
            }
        }
        (lo, hi)
    }
}

/// Records every call. Invalid calls are not recorded; the first one is kept
/// as the error that [`RecordingSink::finish`] (and every writer) reports.
#[derive(Clone, Debug, Default)]
pub struct RecordingSink {
    /// Finished sheets, in order.
    pub sheets: Vec<RecordedSheet>,
    current: Option<RecordedSheet>,
    calls: usize,
    /// First invalid call: (sheet name, call index, message).
    error: Option<(String, usize, String)>,
}

fn finite(p: Point2) -> bool {
    p.x.is_finite() && p.y.is_finite()
}

impl RecordingSink {
    pub fn new() -> Self {
        Self::default()
    }

    /// The first invalid call, if any.
    pub fn error(&self) -> Option<ExportError> {
        self.error
            .as_ref()
            .map(|(sheet, call, message)| ExportError::InvalidDrawing {
                sheet: sheet.clone(),
                call: *call,
                message: message.clone(),
            })
    }

    /// The finished sheets, or the first error (an invalid call, or a sheet
    /// still open).
    pub fn checked_sheets(&self) -> Result<&[RecordedSheet], ExportError> {
        if let Some(e) = self.error() {
            return Err(e);
        }
        if let Some(cur) = &self.current {
            return Err(ExportError::InvalidDrawing {
                sheet: cur.name.clone(),
                call: self.calls,
                message: "sheet was never ended (missing end_sheet)".into(),
            });
        }
        Ok(&self.sheets)
    }

    /// Consumes the sink; see [`RecordingSink::checked_sheets`].
    pub fn finish(self) -> Result<Vec<RecordedSheet>, ExportError> {
        self.checked_sheets()?;
        Ok(self.sheets)
    }

    fn fail(&mut self, message: String) {
        if self.error.is_none() {
            let sheet = self
                .current
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default();
            self.error = Some((sheet, self.calls, message));
        }
    }

    /// Validates and stores a shape; `ok` is the shape-specific check.
    fn push(&mut self, shape: Shape, ok: Result<(), String>) {
        let result = match (&self.current, ok) {
            (None, _) => Err("drawing call outside begin_sheet/end_sheet".to_owned()),
            (Some(_), Err(m)) => Err(m),
            (Some(_), Ok(())) => Ok(()),
        };
        match result {
            Ok(()) => {
                if let Some(cur) = self.current.as_mut() {
                    cur.shapes.push(shape)
                }
            }
            Err(m) => self.fail(m),
        }
        self.calls += 1;
    }
}

fn check_radius(centre: Point2, radius: f64) -> Result<(), String> {
    if !finite(centre) || !radius.is_finite() {
        Err("non-finite coordinate".into())
    } else if radius <= 0.0 {
        Err(format!("radius must be positive, got {radius}"))
    } else {
        Ok(())
    }
}

impl DrawingSink for RecordingSink {
    fn begin_sheet(&mut self, name: &str, width: f64, height: f64) {
        if self.current.is_some() {
            self.fail("begin_sheet while a sheet is open".into());
        } else if !(width.is_finite() && height.is_finite() && width > 0.0 && height > 0.0) {
            self.fail(format!(
                "sheet size must be positive, got {width} x {height}"
            ));
        }
        // Open the sheet regardless so later calls are attributed to it.
        self.current = Some(RecordedSheet {
            name: name.to_owned(),
            width,
            height,
            shapes: Vec::new(),
            notes: Vec::new(),
        });
        self.calls += 1;
    }

    fn polyline(&mut self, layer: Layer, points: &[Point2], closed: bool) {
        let mut pts = points.to_vec();
        // A closed outline given with its first point repeated would otherwise
        // get a zero-length closing edge: shops reject duplicate lines.
        if closed && pts.len() > 1 && pts.first() == pts.last() {
            pts.pop();
        }
        let ok = if !pts.iter().all(|p| finite(*p)) {
            Err("non-finite coordinate".into())
        } else if pts.len() < 2 {
            Err(format!(
                "polyline needs at least 2 points, got {}",
                pts.len()
            ))
        } else {
            Ok(())
        };
        self.push(
            Shape::Polyline {
                layer,
                points: pts,
                closed,
            },
            ok,
        );
    }

    fn line(&mut self, layer: Layer, a: Point2, b: Point2) {
        let ok = if finite(a) && finite(b) {
            Ok(())
        } else {
            Err("non-finite coordinate".into())
        };
        self.push(Shape::Line { layer, a, b }, ok);
    }

    fn circle(&mut self, layer: Layer, centre: Point2, radius: f64) {
        let ok = check_radius(centre, radius);
        self.push(
            Shape::Circle {
                layer,
                centre,
                radius,
            },
            ok,
        );
    }

    fn arc(&mut self, layer: Layer, centre: Point2, radius: f64, start_angle: f64, end_angle: f64) {
        let ok = check_radius(centre, radius).and_then(|()| {
            if start_angle.is_finite() && end_angle.is_finite() {
                Ok(())
            } else {
                Err("non-finite angle".into())
            }
        });
        self.push(
            Shape::Arc {
                layer,
                centre,
                radius,
                start_angle,
                end_angle,
            },
            ok,
        );
    }

    fn text(
        &mut self,
        layer: Layer,
        at: Point2,
        height: f64,
        rotation: f64,
        anchor: TextAnchor,
        text: &str,
    ) {
        let ok = if !finite(at) || !height.is_finite() || !rotation.is_finite() {
            Err("non-finite coordinate".into())
        } else if height <= 0.0 {
            Err(format!("text height must be positive, got {height}"))
        } else {
            Ok(())
        };
        self.push(
            Shape::Text {
                layer,
                at,
                height,
                rotation,
                anchor,
                text: text.to_owned(),
            },
            ok,
        );
    }

    fn sheet_note(&mut self, key: &str, value: &str) {
        match self.current.as_mut() {
            Some(cur) => cur.notes.push((key.to_owned(), value.to_owned())),
            None => self.fail("sheet_note outside begin_sheet/end_sheet".into()),
        }
        self.calls += 1;
    }

    fn end_sheet(&mut self) {
        match self.current.take() {
            Some(s) => self.sheets.push(s),
            None => self.fail("end_sheet without begin_sheet".into()),
        }
        self.calls += 1;
    }
}

/// Implements [`DrawingSink`] for a writer by forwarding to its recorder.
macro_rules! delegate_sink {
    ($t:ty, $field:ident) => {
        impl $crate::DrawingSink for $t {
            fn begin_sheet(&mut self, name: &str, width: f64, height: f64) {
                self.$field.begin_sheet(name, width, height)
            }
            fn polyline(&mut self, layer: $crate::Layer, points: &[$crate::Point2], closed: bool) {
                self.$field.polyline(layer, points, closed)
            }
            fn line(&mut self, layer: $crate::Layer, a: $crate::Point2, b: $crate::Point2) {
                self.$field.line(layer, a, b)
            }
            fn circle(&mut self, layer: $crate::Layer, centre: $crate::Point2, radius: f64) {
                self.$field.circle(layer, centre, radius)
            }
            fn arc(
                &mut self,
                layer: $crate::Layer,
                centre: $crate::Point2,
                radius: f64,
                start_angle: f64,
                end_angle: f64,
            ) {
                self.$field
                    .arc(layer, centre, radius, start_angle, end_angle)
            }
            fn text(
                &mut self,
                layer: $crate::Layer,
                at: $crate::Point2,
                height: f64,
                rotation: f64,
                anchor: $crate::TextAnchor,
                text: &str,
            ) {
                self.$field.text(layer, at, height, rotation, anchor, text)
            }
            fn sheet_note(&mut self, key: &str, value: &str) {
                self.$field.sheet_note(key, value)
            }
            fn end_sheet(&mut self) {
                self.$field.end_sheet()
            }
        }
    };
}
pub(crate) use delegate_sink;

/// Sweep of a CCW arc in (0, 2π]; equal angles mean a full turn.
pub(crate) fn arc_sweep(start: f64, end: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let s = (end - start).rem_euclid(tau);
    if s <= 1e-15 { tau } else { s }
}
