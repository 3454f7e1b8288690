//! Hand-written AutoCAD R2000 (AC1015) DXF: 2D cut sheets and the 3D model.
//!
//! Why not the `dxf` crate: its R12 output carries subclass markers that ezdxf's
//! strict reader refuses, and its R2000/R2013 output lacks table-head handles,
//! so ezdxf's audit applies fixes (7 on R2000, 14 on R2013 output of dxf 0.6). The structure here follows
//! a minimal complete R2000 drawing: every table, block, layout and dictionary
//! has a handle and the right owner, handles are assigned in a fixed order and
//! `$HANDSEED` is the next free one, so equal input gives equal bytes.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::recording::{RecordingSink, arc_sweep, delegate_sink};
use crate::util::{file_stem_safe, format_number, write_file_atomic};
use crate::{ExportError, Layer, Point2, RecordedSheet, Shape, TextAnchor, Units};

/// Decimals for 2D coordinates (1e-10 model units: far below any machine).
const DECIMALS_2D: usize = 10;
/// Decimals for the 3D model; normals need more than positions.
const DECIMALS_3D: usize = 12;

/// A DXF group-code writer.
struct Out {
    s: String,
    decimals: usize,
}

impl Out {
    fn new(decimals: usize) -> Self {
        Self {
            s: String::with_capacity(1 << 16),
            decimals,
        }
    }
    fn g(&mut self, code: i32, v: &str) {
        let _ = writeln!(self.s, "{code:>3}\n{v}");
    }
    fn i(&mut self, code: i32, v: i64) {
        let _ = writeln!(self.s, "{code:>3}\n{v}");
    }
    fn f(&mut self, code: i32, v: f64) {
        let s = format_number(v, self.decimals);
        self.g(code, &s);
    }
    fn h(&mut self, code: i32, handle: u32) {
        let _ = writeln!(self.s, "{code:>3}\n{handle:X}");
    }
    fn xyz(&mut self, base: i32, p: [f64; 3]) {
        self.f(base, p[0]);
        self.f(base + 10, p[1]);
        self.f(base + 20, p[2]);
    }
    fn xy(&mut self, base: i32, p: Point2) {
        self.f(base, p.x);
        self.f(base + 10, p.y);
    }
    /// Common entity head: type, handle, owner, layer.
    fn entity(&mut self, kind: &str, handle: u32, owner: u32, layer: &str) {
        self.g(0, kind);
        self.h(5, handle);
        self.h(330, owner);
        self.g(100, "AcDbEntity");
        self.g(8, layer);
    }
}

/// Sequential handle allocator (handle 0 means "no owner").
struct Handles(u32);

impl Handles {
    fn next(&mut self) -> u32 {
        self.0 += 1;
        self.0
    }
}

/// The fixed objects of the drawing, allocated once in this order.
struct Fixed {
    t_vport: u32,
    t_ltype: u32,
    t_layer: u32,
    t_style: u32,
    t_view: u32,
    t_ucs: u32,
    t_appid: u32,
    t_dimstyle: u32,
    t_block_record: u32,
    d_root: u32,
    d_group: u32,
    d_layout: u32,
    d_mlinestyle: u32,
    d_plotstyle: u32,
    placeholder: u32,
    mlinestyle: u32,
    vport: u32,
    lt_byblock: u32,
    lt_bylayer: u32,
    lt_continuous: u32,
    style: u32,
    appid: u32,
    dimstyle: u32,
    br_model: u32,
    blk_model: u32,
    end_model: u32,
    layout_model: u32,
    br_paper: u32,
    blk_paper: u32,
    end_paper: u32,
    layout_paper: u32,
}

impl Fixed {
    fn alloc(h: &mut Handles) -> Self {
        Self {
            t_vport: h.next(),
            t_ltype: h.next(),
            t_layer: h.next(),
            t_style: h.next(),
            t_view: h.next(),
            t_ucs: h.next(),
            t_appid: h.next(),
            t_dimstyle: h.next(),
            t_block_record: h.next(),
            d_root: h.next(),
            d_group: h.next(),
            d_layout: h.next(),
            d_mlinestyle: h.next(),
            d_plotstyle: h.next(),
            placeholder: h.next(),
            mlinestyle: h.next(),
            vport: h.next(),
            lt_byblock: h.next(),
            lt_bylayer: h.next(),
            lt_continuous: h.next(),
            style: h.next(),
            appid: h.next(),
            dimstyle: h.next(),
            br_model: h.next(),
            blk_model: h.next(),
            end_model: h.next(),
            layout_model: h.next(),
            br_paper: h.next(),
            blk_paper: h.next(),
            end_paper: h.next(),
            layout_paper: h.next(),
        }
    }
}

/// What differs between drawings apart from the entities.
struct DocSpec {
    units: Units,
    /// Layer names and colours, without layer "0" (always written first).
    layers: Vec<(String, u8)>,
    ext_min: [f64; 3],
    ext_max: [f64; 3],
    decimals: usize,
}

/// Checks a layer name against what AutoCAD accepts.
fn check_layer_name(name: &str) -> Result<(), ExportError> {
    let bad = name.is_empty()
        || name.chars().count() > 255
        || name
            .chars()
            .any(|c| c.is_control() || "<>/\\\":;?*|=,`".contains(c));
    if bad {
        Err(ExportError::InvalidLayerName(name.to_owned()))
    } else {
        Ok(())
    }
}

/// Builds a whole drawing; `entities` writes the ENTITIES section content,
/// allocating handles from the allocator it is given, owned by the model space
/// block record (its third argument). The fixed objects get their handles first,
/// then the layers, then the entities; `$HANDSEED` is the next free handle.
fn write_document(spec: &DocSpec, entities: impl FnOnce(&mut Out, &mut Handles, u32)) -> Vec<u8> {
    let mut h = Handles(0);
    let fx = Fixed::alloc(&mut h);
    let layer_handles: Vec<u32> = (0..=spec.layers.len()).map(|_| h.next()).collect();
    let mut ents = Out::new(spec.decimals);
    entities(&mut ents, &mut h, fx.br_model);
    let handseed = h.next();

    let mut o = Out::new(spec.decimals);
    section(&mut o, "HEADER", |o| write_header(o, spec, handseed));
    section(&mut o, "CLASSES", write_classes);
    section(&mut o, "TABLES", |o| {
        write_vport_table(o, spec, &fx);
        write_ltype_table(o, &fx);
        write_layer_table(o, spec, &fx, &layer_handles);
        write_style_table(o, &fx);
        write_view_and_ucs_tables(o, &fx);
        write_appid_table(o, &fx);
        write_dimstyle_table(o, &fx);
        write_block_record_table(o, &fx);
    });
    section(&mut o, "BLOCKS", |o| write_layout_blocks(o, &fx));
    section(&mut o, "ENTITIES", |o| o.s.push_str(&ents.s));
    section(&mut o, "OBJECTS", |o| {
        write_dictionaries(o, &fx);
        write_mlinestyle(o, &fx);
        write_layouts(o, &fx);
    });
    o.g(0, "EOF");
    o.s.into_bytes()
}

/// `SECTION name`, the content, `ENDSEC`.
fn section(o: &mut Out, name: &str, content: impl FnOnce(&mut Out)) {
    o.g(0, "SECTION");
    o.g(2, name);
    content(o);
    o.g(0, "ENDSEC");
}

/// A header variable's name (its value follows).
fn var(o: &mut Out, name: &str) {
    o.g(9, name);
}

/// The start of a symbol table with `count` records.
fn table(o: &mut Out, name: &str, handle: u32, count: i64) {
    o.g(0, "TABLE");
    o.g(2, name);
    o.h(5, handle);
    o.h(330, 0);
    o.g(100, "AcDbSymbolTable");
    o.i(70, count);
}

/// The common start of a symbol table record (DIMSTYLE keeps its handle in code 105).
fn record(o: &mut Out, kind: &str, handle: u32, owner: u32, subclass: &str) {
    o.g(0, kind);
    o.h(if kind == "DIMSTYLE" { 105 } else { 5 }, handle);
    o.h(330, owner);
    o.g(100, "AcDbSymbolTableRecord");
    o.g(100, subclass);
}

fn endtab(o: &mut Out) {
    o.g(0, "ENDTAB");
}

/// A dictionary object with its entries (name, handle).
fn dict(o: &mut Out, kind: &str, handle: u32, owner: u32, entries: &[(&str, u32)]) {
    o.g(0, kind);
    o.h(5, handle);
    o.h(330, owner);
    o.g(100, "AcDbDictionary");
    o.i(281, 1);
    for (k, v) in entries {
        o.g(3, k);
        o.h(350, *v);
    }
}

/// HEADER: version, extents, units (`$INSUNITS`, `$MEASUREMENT`), handle seed.
fn write_header(o: &mut Out, spec: &DocSpec, handseed: u32) {
    var(o, "$ACADVER");
    o.g(1, "AC1015");
    var(o, "$ACADMAINTVER");
    o.i(70, 6);
    var(o, "$DWGCODEPAGE");
    o.g(3, "ANSI_1252");
    var(o, "$INSBASE");
    o.xyz(10, [0.0; 3]);
    var(o, "$EXTMIN");
    o.xyz(10, spec.ext_min);
    var(o, "$EXTMAX");
    o.xyz(10, spec.ext_max);
    var(o, "$LIMMIN");
    o.xy(10, Point2::new(spec.ext_min[0], spec.ext_min[1]));
    var(o, "$LIMMAX");
    o.xy(10, Point2::new(spec.ext_max[0], spec.ext_max[1]));
    var(o, "$LTSCALE");
    o.f(40, 1.0);
    var(o, "$TEXTSIZE");
    o.f(40, 2.5);
    var(o, "$TEXTSTYLE");
    o.g(7, "Standard");
    var(o, "$CLAYER");
    o.g(8, "0");
    var(o, "$CELTYPE");
    o.g(6, "ByLayer");
    var(o, "$CECOLOR");
    o.i(62, 256);
    var(o, "$DIMSTYLE");
    o.g(2, "Standard");
    var(o, "$LUNITS");
    o.i(70, 2);
    var(o, "$LUPREC");
    o.i(70, 4);
    var(o, "$AUNITS");
    o.i(70, 0);
    var(o, "$HANDSEED");
    o.h(5, handseed);
    var(o, "$TILEMODE");
    o.i(70, 1);
    var(o, "$CMLSTYLE");
    o.g(2, "Standard");
    var(o, "$MEASUREMENT");
    o.i(70, i64::from(spec.units.measurement()));
    var(o, "$INSUNITS");
    o.i(70, i64::from(spec.units.insunits()));
    var(o, "$PSTYLEMODE");
    o.i(290, 1);
}

/// CLASSES: the custom object types used in OBJECTS.
fn write_classes(o: &mut Out) {
    for (dxf, cpp) in [
        ("ACDBDICTIONARYWDFLT", "AcDbDictionaryWithDefault"),
        ("ACDBPLACEHOLDER", "AcDbPlaceHolder"),
        ("LAYOUT", "AcDbLayout"),
    ] {
        o.g(0, "CLASS");
        o.g(1, dxf);
        o.g(2, cpp);
        o.g(3, "ObjectDBX Classes");
        o.i(90, 0);
        o.i(280, 0);
        o.i(281, 0);
    }
}

/// The active viewport, framing the drawing extents.
fn write_vport_table(o: &mut Out, spec: &DocSpec, fx: &Fixed) {
    table(o, "VPORT", fx.t_vport, 1);
    record(o, "VPORT", fx.vport, fx.t_vport, "AcDbViewportTableRecord");
    let (w, hgt) = (
        (spec.ext_max[0] - spec.ext_min[0]).max(1e-9),
        (spec.ext_max[1] - spec.ext_min[1]).max(1e-9),
    );
    let aspect = 1.5;
    let view_h = (hgt * 1.05).max(w * 1.05 / aspect);
    o.g(2, "*Active");
    o.i(70, 0);
    o.xy(10, Point2::new(0.0, 0.0));
    o.xy(11, Point2::new(1.0, 1.0));
    o.xy(
        12,
        Point2::new(
            (spec.ext_min[0] + spec.ext_max[0]) / 2.0,
            (spec.ext_min[1] + spec.ext_max[1]) / 2.0,
        ),
    );
    o.xy(13, Point2::new(0.0, 0.0));
    o.xy(14, Point2::new(10.0, 10.0));
    o.xy(15, Point2::new(10.0, 10.0));
    o.xyz(16, [0.0, 0.0, 1.0]);
    o.xyz(17, [0.0; 3]);
    o.f(40, view_h);
    o.f(41, aspect);
    o.f(42, 50.0);
    o.f(43, 0.0);
    o.f(44, 0.0);
    o.f(50, 0.0);
    o.f(51, 0.0);
    for (code, v) in [
        (71, 0),
        (72, 1000),
        (73, 1),
        (74, 3),
        (75, 0),
        (76, 0),
        (77, 0),
        (78, 0),
        (281, 0),
        (65, 0),
    ] {
        o.i(code, v);
    }
    endtab(o);
}

/// Line types ByBlock, ByLayer, Continuous.
fn write_ltype_table(o: &mut Out, fx: &Fixed) {
    table(o, "LTYPE", fx.t_ltype, 3);
    for (handle, name, descr) in [
        (fx.lt_byblock, "ByBlock", ""),
        (fx.lt_bylayer, "ByLayer", ""),
        (fx.lt_continuous, "Continuous", "Solid line"),
    ] {
        record(o, "LTYPE", handle, fx.t_ltype, "AcDbLinetypeTableRecord");
        o.g(2, name);
        o.i(70, 0);
        o.g(3, descr);
        o.i(72, 65);
        o.i(73, 0);
        o.f(40, 0.0);
    }
    endtab(o);
}

/// Layer "0" and the drawing's layers with their colours.
fn write_layer_table(o: &mut Out, spec: &DocSpec, fx: &Fixed, layer_handles: &[u32]) {
    table(o, "LAYER", fx.t_layer, spec.layers.len() as i64 + 1);
    let all_layers =
        std::iter::once(("0", 7u8)).chain(spec.layers.iter().map(|(n, c)| (n.as_str(), *c)));
    for (handle, (name, aci)) in layer_handles.iter().zip(all_layers) {
        record(o, "LAYER", *handle, fx.t_layer, "AcDbLayerTableRecord");
        o.g(2, name);
        o.i(70, 0);
        o.i(62, i64::from(aci));
        o.g(6, "Continuous");
        o.i(370, -3);
        o.h(390, fx.placeholder);
    }
    endtab(o);
}

/// The Standard text style.
fn write_style_table(o: &mut Out, fx: &Fixed) {
    table(o, "STYLE", fx.t_style, 1);
    record(o, "STYLE", fx.style, fx.t_style, "AcDbTextStyleTableRecord");
    o.g(2, "Standard");
    o.i(70, 0);
    o.f(40, 0.0);
    o.f(41, 1.0);
    o.f(50, 0.0);
    o.i(71, 0);
    o.f(42, 2.5);
    o.g(3, "txt");
    o.g(4, "");
    endtab(o);
}

/// Empty VIEW and UCS tables.
fn write_view_and_ucs_tables(o: &mut Out, fx: &Fixed) {
    table(o, "VIEW", fx.t_view, 0);
    endtab(o);
    table(o, "UCS", fx.t_ucs, 0);
    endtab(o);
}

/// The ACAD application id.
fn write_appid_table(o: &mut Out, fx: &Fixed) {
    table(o, "APPID", fx.t_appid, 1);
    record(o, "APPID", fx.appid, fx.t_appid, "AcDbRegAppTableRecord");
    o.g(2, "ACAD");
    o.i(70, 0);
    endtab(o);
}

/// The Standard dimension style.
fn write_dimstyle_table(o: &mut Out, fx: &Fixed) {
    table(o, "DIMSTYLE", fx.t_dimstyle, 1);
    o.g(100, "AcDbDimStyleTable");
    record(
        o,
        "DIMSTYLE",
        fx.dimstyle,
        fx.t_dimstyle,
        "AcDbDimStyleTableRecord",
    );
    o.g(2, "Standard");
    o.i(70, 0);
    // ISO-style defaults (ezdxf's template values).
    for (code, v) in [
        (40, 1.0),
        (41, 2.5),
        (42, 0.625),
        (43, 3.75),
        (44, 1.25),
        (140, 2.5),
        (141, 2.5),
        (147, 0.625),
    ] {
        o.f(code, v);
    }
    for (code, v) in [(77, 1), (78, 8), (271, 2), (272, 2)] {
        o.i(code, v);
    }
    endtab(o);
}

/// Block records of model and paper space.
fn write_block_record_table(o: &mut Out, fx: &Fixed) {
    table(o, "BLOCK_RECORD", fx.t_block_record, 2);
    for (br, name, layout) in [
        (fx.br_model, "*Model_Space", fx.layout_model),
        (fx.br_paper, "*Paper_Space", fx.layout_paper),
    ] {
        record(
            o,
            "BLOCK_RECORD",
            br,
            fx.t_block_record,
            "AcDbBlockTableRecord",
        );
        o.g(2, name);
        o.h(340, layout);
    }
    endtab(o);
}

/// The two layout blocks, empty (model space entities live in ENTITIES).
fn write_layout_blocks(o: &mut Out, fx: &Fixed) {
    for (br, blk, end, name) in [
        (fx.br_model, fx.blk_model, fx.end_model, "*Model_Space"),
        (fx.br_paper, fx.blk_paper, fx.end_paper, "*Paper_Space"),
    ] {
        o.entity("BLOCK", blk, br, "0");
        o.g(100, "AcDbBlockBegin");
        o.g(2, name);
        o.i(70, 0);
        o.xyz(10, [0.0; 3]);
        o.g(3, name);
        o.g(1, "");
        o.entity("ENDBLK", end, br, "0");
        o.g(100, "AcDbBlockEnd");
    }
}

/// The root dictionary and its groups, layouts, multiline and plot styles.
fn write_dictionaries(o: &mut Out, fx: &Fixed) {
    dict(
        o,
        "DICTIONARY",
        fx.d_root,
        0,
        &[
            ("ACAD_GROUP", fx.d_group),
            ("ACAD_LAYOUT", fx.d_layout),
            ("ACAD_MLINESTYLE", fx.d_mlinestyle),
            ("ACAD_PLOTSTYLENAME", fx.d_plotstyle),
        ],
    );
    dict(o, "DICTIONARY", fx.d_group, fx.d_root, &[]);
    dict(
        o,
        "DICTIONARY",
        fx.d_layout,
        fx.d_root,
        &[("Layout1", fx.layout_paper), ("Model", fx.layout_model)],
    );
    dict(
        o,
        "DICTIONARY",
        fx.d_mlinestyle,
        fx.d_root,
        &[("Standard", fx.mlinestyle)],
    );
    dict(
        o,
        "ACDBDICTIONARYWDFLT",
        fx.d_plotstyle,
        fx.d_root,
        &[("Normal", fx.placeholder)],
    );
    o.g(100, "AcDbDictionaryWithDefault");
    o.h(340, fx.placeholder);
    o.g(0, "ACDBPLACEHOLDER");
    o.h(5, fx.placeholder);
    o.h(330, fx.d_plotstyle);
}

/// The Standard multiline style.
fn write_mlinestyle(o: &mut Out, fx: &Fixed) {
    o.g(0, "MLINESTYLE");
    o.h(5, fx.mlinestyle);
    o.g(102, "{ACAD_REACTORS");
    o.h(330, fx.d_mlinestyle);
    o.g(102, "}");
    o.h(330, fx.d_mlinestyle);
    o.g(100, "AcDbMlineStyle");
    o.g(2, "Standard");
    o.i(70, 0);
    o.g(3, "");
    o.i(62, 256);
    o.f(51, 90.0);
    o.f(52, 90.0);
    o.i(71, 2);
    for off in [0.5, -0.5] {
        o.f(49, off);
        o.i(62, 256);
        o.g(6, "BYLAYER");
    }
}

/// The Model and Layout1 layouts (A3 plot settings).
fn write_layouts(o: &mut Out, fx: &Fixed) {
    for (handle, name, flag, tab, br) in [
        (fx.layout_model, "Model", 1024, 0, fx.br_model),
        (fx.layout_paper, "Layout1", 0, 1, fx.br_paper),
    ] {
        o.g(0, "LAYOUT");
        o.h(5, handle);
        o.h(330, fx.d_layout);
        o.g(100, "AcDbPlotSettings");
        o.g(1, "");
        o.g(4, "A3");
        o.g(6, "");
        for (code, v) in [
            (40, 7.5),
            (41, 20.0),
            (42, 7.5),
            (43, 20.0),
            (44, 420.0),
            (45, 297.0),
            (46, 0.0),
            (47, 0.0),
            (48, 0.0),
            (49, 0.0),
            (140, 0.0),
            (141, 0.0),
            (142, 1.0),
            (143, 1.0),
        ] {
            o.f(code, v);
        }
        o.i(70, flag);
        o.i(72, 1);
        o.i(73, 0);
        o.i(74, 5);
        o.g(7, "");
        o.i(75, 16);
        o.i(76, 0);
        o.i(77, 2);
        o.i(78, 300);
        o.f(147, 1.0);
        o.f(148, 0.0);
        o.f(149, 0.0);
        o.g(100, "AcDbLayout");
        o.g(1, name);
        o.i(70, 1);
        o.i(71, tab);
        o.xy(10, Point2::new(0.0, 0.0));
        o.xy(11, Point2::new(420.0, 297.0));
        o.xyz(12, [0.0; 3]);
        o.g(14, "1e+20");
        o.g(24, "1e+20");
        o.g(34, "1e+20");
        o.g(15, "-1e+20");
        o.g(25, "-1e+20");
        o.g(35, "-1e+20");
        o.f(146, 0.0);
        o.xyz(13, [0.0; 3]);
        o.xyz(16, [1.0, 0.0, 0.0]);
        o.xyz(17, [0.0, 1.0, 0.0]);
        o.i(76, 1);
        o.h(330, br);
    }
}

/// DXF text value: one line, ASCII, other characters as `\U+XXXX`.
fn dxf_text(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_control() {
            out.push(' ');
        } else if c.is_ascii() {
            out.push(c);
        } else if (c as u32) <= 0xFFFF {
            let _ = write!(out, "\\U+{:04X}", c as u32);
        } else {
            out.push('?');
        }
    }
    out
}

/// Degrees in [0, 360).
fn norm_deg(rad: f64) -> f64 {
    let d = rad.to_degrees().rem_euclid(360.0);
    if d >= 360.0 - 1e-12 { 0.0 } else { d }
}

fn write_shape(o: &mut Out, h: &mut Handles, owner: u32, s: &Shape, off: Point2) {
    let layer = s.layer().name();
    let t = |p: Point2| Point2::new(p.x + off.x, p.y + off.y);
    match s {
        Shape::Polyline { points, closed, .. } => {
            o.entity("LWPOLYLINE", h.next(), owner, layer);
            o.g(100, "AcDbPolyline");
            o.i(90, points.len() as i64);
            o.i(70, i64::from(*closed));
            o.f(43, 0.0);
            for p in points {
                o.xy(10, t(*p));
            }
        }
        Shape::Line { a, b, .. } => {
            o.entity("LINE", h.next(), owner, layer);
            o.g(100, "AcDbLine");
            let (a, b) = (t(*a), t(*b));
            o.xyz(10, [a.x, a.y, 0.0]);
            o.xyz(11, [b.x, b.y, 0.0]);
        }
        Shape::Circle { centre, radius, .. } => {
            o.entity("CIRCLE", h.next(), owner, layer);
            o.g(100, "AcDbCircle");
            let c = t(*centre);
            o.xyz(10, [c.x, c.y, 0.0]);
            o.f(40, *radius);
        }
        Shape::Arc {
            centre,
            radius,
            start_angle,
            end_angle,
            ..
        } => {
            let c = t(*centre);
            let sweep = arc_sweep(*start_angle, *end_angle);
            let full = sweep >= std::f64::consts::TAU;
            o.entity(if full { "CIRCLE" } else { "ARC" }, h.next(), owner, layer);
            o.g(100, "AcDbCircle");
            o.xyz(10, [c.x, c.y, 0.0]);
            o.f(40, *radius);
            if !full {
                o.g(100, "AcDbArc");
                o.f(50, norm_deg(*start_angle));
                o.f(51, norm_deg(start_angle + sweep));
            }
        }
        Shape::Text {
            at,
            height,
            rotation,
            anchor,
            text,
            ..
        } => {
            let (hj, vj) = match anchor {
                TextAnchor::BaselineLeft => (0, 0),
                TextAnchor::BaselineCentre => (1, 0),
                TextAnchor::BaselineRight => (2, 0),
                TextAnchor::MiddleLeft => (0, 2),
                TextAnchor::MiddleCentre => (1, 2),
                TextAnchor::MiddleRight => (2, 2),
            };
            let p = t(*at);
            o.entity("TEXT", h.next(), owner, layer);
            o.g(100, "AcDbText");
            o.xyz(10, [p.x, p.y, 0.0]);
            o.f(40, *height);
            o.g(1, &dxf_text(text));
            let rot = norm_deg(*rotation);
            if rot != 0.0 {
                o.f(50, rot);
            }
            o.g(7, "Standard");
            if hj != 0 {
                o.i(72, hj);
            }
            if (hj, vj) != (0, 0) {
                o.xyz(11, [p.x, p.y, 0.0]);
            }
            o.g(100, "AcDbText");
            if vj != 0 {
                o.i(73, vj);
            }
        }
    }
}

/// Standard layers always (so every sheet has the same layer list), then the
/// custom layers used, in order of first use.
fn layers_of(sheets: &[&RecordedSheet]) -> Result<Vec<(String, u8)>, ExportError> {
    let mut layers: Vec<Layer> = Layer::STANDARD.to_vec();
    for s in sheets {
        for l in s.custom_layers() {
            if !layers.contains(&l) && !Layer::STANDARD.iter().any(|k| k.name() == l.name()) {
                layers.push(l);
            }
        }
    }
    layers
        .iter()
        .map(|l| {
            check_layer_name(l.name())?;
            Ok((l.name().to_owned(), l.aci()))
        })
        .collect()
}

fn sheets_document(
    units: Units,
    sheets: &[(&RecordedSheet, Point2)],
) -> Result<Vec<u8>, ExportError> {
    let refs: Vec<&RecordedSheet> = sheets.iter().map(|(s, _)| *s).collect();
    let layers = layers_of(&refs)?;
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for (s, off) in sheets {
        let (a, b) = s.bounds();
        lo = [lo[0].min(a.x + off.x), lo[1].min(a.y + off.y), 0.0];
        hi = [hi[0].max(b.x + off.x), hi[1].max(b.y + off.y), 0.0];
    }
    let spec = DocSpec {
        units,
        layers,
        ext_min: lo,
        ext_max: hi,
        decimals: DECIMALS_2D,
    };
    Ok(write_document(&spec, |o, h, owner| {
        for (s, off) in sheets {
            for shape in &s.shapes {
                write_shape(o, h, owner, shape, *off);
            }
        }
    }))
}

/// 2D cut sheets as DXF (AC1015), 1:1 in the model units.
///
/// Layers CUT, ENGRAVE, DRILL, LABEL, REFERENCE are always present (plus any
/// custom ones used); entities: LWPOLYLINE (flag 70 = 1 when closed), LINE,
/// CIRCLE, ARC, TEXT. Sheet notes are not written.
#[derive(Debug, Default)]
pub struct DxfSheetWriter {
    units: Units,
    rec: RecordingSink,
}

delegate_sink!(DxfSheetWriter, rec);

impl DxfSheetWriter {
    pub fn new(units: Units) -> Self {
        Self {
            units,
            rec: RecordingSink::new(),
        }
    }

    /// One complete DXF per sheet: (sheet name, file bytes), in drawing order.
    pub fn sheet_files(&self) -> Result<Vec<(String, Vec<u8>)>, ExportError> {
        let sheets = self.rec.checked_sheets()?;
        if sheets.is_empty() {
            return Err(ExportError::NoSheets);
        }
        sheets
            .iter()
            .map(|s| {
                Ok((
                    s.name.clone(),
                    sheets_document(self.units, &[(s, Point2::default())])?,
                ))
            })
            .collect()
    }

    /// Writes one file per sheet into `dir` as `<stem>_<sheet name>.dxf` (the name
    /// made file-safe; a clash gets `_2`, `_3`, ...). Returns the paths in sheet order.
    pub fn write_sheets(&self, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, ExportError> {
        let files = self.sheet_files()?;
        let names = unique_file_names(files.iter().map(|(n, _)| n.as_str()), stem, "dxf");
        let mut out = Vec::new();
        for ((_, bytes), name) in files.iter().zip(names) {
            let p = dir.join(name);
            write_file_atomic(&p, bytes)?;
            out.push(p);
        }
        Ok(out)
    }

    /// All sheets in one drawing, side by side along +x with `gap` between them.
    pub fn combined_bytes(&self, gap: f64) -> Result<Vec<u8>, ExportError> {
        let sheets = self.rec.checked_sheets()?;
        if sheets.is_empty() {
            return Err(ExportError::NoSheets);
        }
        let mut x = 0.0;
        let placed: Vec<(&RecordedSheet, Point2)> = sheets
            .iter()
            .map(|s| {
                let p = (s, Point2::new(x, 0.0));
                x += s.width + gap;
                p
            })
            .collect();
        sheets_document(self.units, &placed)
    }

    /// Writes [`DxfSheetWriter::combined_bytes`] to `path` (gap: 5 % of the widest
    /// sheet); with a single sheet this is that sheet's file.
    pub fn finish_to_file(&self, path: &Path) -> Result<(), ExportError> {
        let gap = self.rec.sheets.iter().map(|s| s.width).fold(0.0, f64::max) * 0.05;
        write_file_atomic(path, &self.combined_bytes(gap)?)
    }
}

pub(crate) fn unique_file_names<'a>(
    names: impl Iterator<Item = &'a str>,
    stem: &str,
    ext: &str,
) -> Vec<String> {
    let mut used: Vec<String> = Vec::new();
    for n in names {
        let base = format!("{}_{}", stem, file_stem_safe(n));
        let mut cand = format!("{base}.{ext}");
        let mut k = 2;
        while used.contains(&cand) {
            cand = format!("{base}_{k}.{ext}");
            k += 1;
        }
        used.push(cand);
    }
    used
}

#[derive(Clone, Debug)]
enum Entity3d {
    Point([f64; 3]),
    Line([f64; 3], [f64; 3]),
    Circle {
        centre: [f64; 3],
        normal: [f64; 3],
        radius: f64,
    },
    Polyline(Vec<[f64; 3]>, bool),
    Face([[f64; 3]; 4]),
    /// Middle-centred single-line text in the plane with normal `normal`; `rotation_deg`
    /// is the reading direction's angle from the OCS x axis.
    Text {
        at: [f64; 3],
        normal: [f64; 3],
        height: f64,
        rotation_deg: f64,
        text: String,
    },
    /// Angles in degrees, counter-clockwise about `normal` from the OCS x axis.
    Arc {
        centre: [f64; 3],
        normal: [f64; 3],
        radius: f64,
        start_deg: f64,
        end_deg: f64,
    },
}

/// The 3D model as DXF (AC1015): true 3D circles (CIRCLE with extrusion
/// direction, centre in its object coordinate system), LINE, POINT, 3D
/// POLYLINE, 3DFACE, ARC and TEXT (ids at their parts) entities on free-form layers.
#[derive(Debug, Default)]
pub struct Dxf3dWriter {
    units: Units,
    layers: Vec<(String, u8)>,
    entities: Vec<(usize, Entity3d)>,
    error: Option<String>,
    /// Drawing units per unit of the coordinates passed in (`None`: 1).
    scale: Option<f64>,
}

fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = norm3(v);
    [v[0] / n, v[1] / n, v[2] / n]
}

/// The DXF Arbitrary Axis Algorithm: the OCS axes (x, y, z) of extrusion `n`.
pub(crate) fn ocs_axes(n: [f64; 3]) -> [[f64; 3]; 3] {
    let az = unit(n);
    let ax = if az[0].abs() < 1.0 / 64.0 && az[1].abs() < 1.0 / 64.0 {
        unit(cross([0.0, 1.0, 0.0], az))
    } else {
        unit(cross([0.0, 0.0, 1.0], az))
    };
    let ay = unit(cross(az, ax));
    [ax, ay, az]
}

impl Dxf3dWriter {
    pub fn new(units: Units) -> Self {
        Self {
            units,
            ..Self::default()
        }
    }

    /// A drawing in `export` units (`$INSUNITS`) of coordinates given in `model`
    /// units: every coordinate and radius is converted on the way in.
    pub fn converting(model: Units, export: Units) -> Self {
        Self {
            scale: Some(model.factor_to(export)),
            ..Self::new(export)
        }
    }

    fn s(&self) -> f64 {
        self.scale.unwrap_or(1.0)
    }

    fn sp(&self, p: [f64; 3]) -> [f64; 3] {
        let s = self.s();
        [p[0] * s, p[1] * s, p[2] * s]
    }

    /// Sets a layer's AutoCAD colour index (1..=255; default 7).
    pub fn set_layer_colour(&mut self, layer: &str, aci: u8) {
        let i = self.layer_index(layer);
        self.layers[i].1 = aci.max(1);
    }

    fn layer_index(&mut self, layer: &str) -> usize {
        if let Some(i) = self.layers.iter().position(|(n, _)| n == layer) {
            return i;
        }
        self.layers.push((layer.to_owned(), 7));
        self.layers.len() - 1
    }

    fn add(&mut self, layer: &str, e: Entity3d, pts: &[[f64; 3]]) {
        if pts.iter().flatten().any(|v| !v.is_finite()) {
            self.fail(format!("non-finite coordinate in {e:?}"));
            return;
        }
        let i = self.layer_index(layer);
        self.entities.push((i, e));
    }

    fn fail(&mut self, m: String) {
        if self.error.is_none() {
            self.error = Some(format!("entity #{}: {m}", self.entities.len()));
        }
    }

    pub fn point3d(&mut self, layer: &str, p: [f64; 3]) {
        let p = self.sp(p);
        self.add(layer, Entity3d::Point(p), &[p]);
    }

    pub fn line3d(&mut self, layer: &str, a: [f64; 3], b: [f64; 3]) {
        let (a, b) = (self.sp(a), self.sp(b));
        self.add(layer, Entity3d::Line(a, b), &[a, b]);
    }

    /// A circle of `radius` about `centre` in the plane with normal `normal`
    /// (any length but zero), written as one CIRCLE entity.
    pub fn circle3d(&mut self, layer: &str, centre: [f64; 3], normal: [f64; 3], radius: f64) {
        let (centre, radius) = (self.sp(centre), radius * self.s());
        let n = norm3(normal);
        if !(n.is_finite() && n > 1e-300) {
            self.fail(format!("circle normal must be non-zero, got {normal:?}"));
        } else if !(radius.is_finite() && radius > 0.0) {
            self.fail(format!("circle radius must be positive, got {radius}"));
        } else {
            let normal = unit(normal);
            self.add(
                layer,
                Entity3d::Circle {
                    centre,
                    normal,
                    radius,
                },
                &[centre, normal],
            );
        }
    }

    /// A circular arc in its own plane, written as one ARC entity: centre, plane normal
    /// (any length but zero), radius, and the start and end points, which must lie on
    /// the circle. The arc runs counter-clockwise about `normal` from `start` to `end`
    /// (pass the normal negated for a clockwise arc).
    pub fn arc3d(
        &mut self,
        layer: &str,
        centre: [f64; 3],
        normal: [f64; 3],
        radius: f64,
        start: [f64; 3],
        end: [f64; 3],
    ) {
        let (centre, radius) = (self.sp(centre), radius * self.s());
        let (start, end) = (self.sp(start), self.sp(end));
        let n = norm3(normal);
        if !(n.is_finite() && n > 1e-300) {
            self.fail(format!("arc normal must be non-zero, got {normal:?}"));
            return;
        }
        if !(radius.is_finite() && radius > 0.0) {
            self.fail(format!("arc radius must be positive, got {radius}"));
            return;
        }
        let [ax, ay, az] = ocs_axes(normal);
        // The angles of the end points in the OCS, about the centre.
        let angle = |p: [f64; 3]| {
            let d = [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
            dot(d, ay).atan2(dot(d, ax)).to_degrees().rem_euclid(360.0)
        };
        let (start_deg, end_deg) = (angle(start), angle(end));
        self.add(
            layer,
            Entity3d::Arc {
                centre,
                normal: az,
                radius,
                start_deg,
                end_deg,
            },
            &[centre, start, end, [start_deg, end_deg, radius]],
        );
    }

    /// A single-line TEXT entity centred (middle, centre) on `at`, lying in the plane
    /// with normal `normal` (read from the side it points to) and reading along
    /// `direction` projected into that plane; `height` is the capital height in the
    /// units of the coordinates passed in. Ids on 3D models use this, so a part
    /// found on the model carries the same id as its sheet label and CSV row.
    pub fn text3d(
        &mut self,
        layer: &str,
        at: [f64; 3],
        normal: [f64; 3],
        direction: [f64; 3],
        height: f64,
        text: &str,
    ) {
        let (at, height) = (self.sp(at), height * self.s());
        let n = norm3(normal);
        if !(n.is_finite() && n > 1e-300) {
            self.fail(format!("text normal must be non-zero, got {normal:?}"));
            return;
        }
        if !(height.is_finite() && height > 0.0) {
            self.fail(format!("text height must be positive, got {height}"));
            return;
        }
        if text.is_empty() || text.chars().any(char::is_control) {
            self.fail(format!(
                "text must be one non-empty line without control characters, got {text:?}"
            ));
            return;
        }
        let [ax, ay, az] = ocs_axes(normal);
        let (x, y) = (dot(direction, ax), dot(direction, ay));
        // A direction along the normal has no reading angle in the plane: 0.
        let rotation_deg = if x.hypot(y) > 1e-12 * norm3(direction) {
            y.atan2(x).to_degrees().rem_euclid(360.0)
        } else {
            0.0
        };
        self.add(
            layer,
            Entity3d::Text {
                at,
                normal: az,
                height,
                rotation_deg,
                text: text.to_owned(),
            },
            &[at, direction, [height, rotation_deg, 0.0]],
        );
    }

    /// A 3D polyline (POLYLINE with VERTEX entities); at least 2 points.
    pub fn polyline3d(&mut self, layer: &str, points: &[[f64; 3]], closed: bool) {
        let mut pts: Vec<[f64; 3]> = points.iter().map(|&p| self.sp(p)).collect();
        if closed && pts.len() > 1 && pts.first() == pts.last() {
            pts.pop();
        }
        if pts.len() < 2 {
            self.fail(format!(
                "polyline needs at least 2 points, got {}",
                pts.len()
            ));
            return;
        }
        let copy = pts.clone();
        self.add(layer, Entity3d::Polyline(pts, closed), &copy);
    }

    /// A 3DFACE with 3 or 4 corners.
    pub fn face3d(&mut self, layer: &str, corners: &[[f64; 3]]) {
        let corners: Vec<[f64; 3]> = corners.iter().map(|&p| self.sp(p)).collect();
        let corners = &corners[..];
        match corners.len() {
            3 => self.add(
                layer,
                Entity3d::Face([corners[0], corners[1], corners[2], corners[2]]),
                corners,
            ),
            4 => self.add(
                layer,
                Entity3d::Face([corners[0], corners[1], corners[2], corners[3]]),
                corners,
            ),
            n => self.fail(format!("3DFACE needs 3 or 4 corners, got {n}")),
        }
    }

    /// The whole drawing.
    pub fn to_bytes(&self) -> Result<Vec<u8>, ExportError> {
        if let Some(m) = &self.error {
            return Err(ExportError::InvalidDrawing {
                sheet: String::new(),
                call: self.entities.len(),
                message: m.clone(),
            });
        }
        for (n, _) in &self.layers {
            check_layer_name(n)?;
        }
        // Layer 0 is always written; a second record would duplicate it.
        let layers: Vec<(String, u8)> = self
            .layers
            .iter()
            .filter(|(n, _)| n != "0")
            .cloned()
            .collect();
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        let mut grow = |p: [f64; 3], r: f64| {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k] - r);
                hi[k] = hi[k].max(p[k] + r);
            }
        };
        for (_, e) in &self.entities {
            match e {
                Entity3d::Point(p) => grow(*p, 0.0),
                Entity3d::Line(a, b) => {
                    grow(*a, 0.0);
                    grow(*b, 0.0)
                }
                Entity3d::Circle { centre, radius, .. } => grow(*centre, *radius),
                Entity3d::Arc { centre, radius, .. } => grow(*centre, *radius),
                Entity3d::Text { at, .. } => grow(*at, 0.0),
                Entity3d::Polyline(ps, _) => ps.iter().for_each(|p| grow(*p, 0.0)),
                Entity3d::Face(ps) => ps.iter().for_each(|p| grow(*p, 0.0)),
            }
        }
        if self.entities.is_empty() {
            (lo, hi) = ([0.0; 3], [0.0; 3]);
        }
        let spec = DocSpec {
            units: self.units,
            layers,
            ext_min: lo,
            ext_max: hi,
            decimals: DECIMALS_3D,
        };
        let names: Vec<&str> = self.layers.iter().map(|(n, _)| n.as_str()).collect();
        Ok(write_document(&spec, |o, h, owner| {
            for (li, e) in &self.entities {
                let layer = names[*li];
                match e {
                    Entity3d::Point(p) => {
                        o.entity("POINT", h.next(), owner, layer);
                        o.g(100, "AcDbPoint");
                        o.xyz(10, *p);
                    }
                    Entity3d::Line(a, b) => {
                        o.entity("LINE", h.next(), owner, layer);
                        o.g(100, "AcDbLine");
                        o.xyz(10, *a);
                        o.xyz(11, *b);
                    }
                    Entity3d::Circle {
                        centre,
                        normal,
                        radius,
                    } => {
                        let [ax, ay, az] = ocs_axes(*normal);
                        o.entity("CIRCLE", h.next(), owner, layer);
                        o.g(100, "AcDbCircle");
                        o.xyz(10, [dot(*centre, ax), dot(*centre, ay), dot(*centre, az)]);
                        o.f(40, *radius);
                        o.xyz(210, az);
                    }
                    Entity3d::Arc {
                        centre,
                        normal,
                        radius,
                        start_deg,
                        end_deg,
                    } => {
                        let [ax, ay, az] = ocs_axes(*normal);
                        o.entity("ARC", h.next(), owner, layer);
                        o.g(100, "AcDbCircle");
                        o.xyz(10, [dot(*centre, ax), dot(*centre, ay), dot(*centre, az)]);
                        o.f(40, *radius);
                        o.xyz(210, az);
                        o.g(100, "AcDbArc");
                        o.f(50, *start_deg);
                        o.f(51, *end_deg);
                    }
                    Entity3d::Text {
                        at,
                        normal,
                        height,
                        rotation_deg,
                        text,
                    } => {
                        let [ax, ay, az] = ocs_axes(*normal);
                        let p = [dot(*at, ax), dot(*at, ay), dot(*at, az)];
                        o.entity("TEXT", h.next(), owner, layer);
                        o.g(100, "AcDbText");
                        o.xyz(10, p);
                        o.f(40, *height);
                        o.g(1, &dxf_text(text));
                        if *rotation_deg != 0.0 {
                            o.f(50, *rotation_deg);
                        }
                        o.g(7, "Standard");
                        // Middle centre: horizontal 1, vertical 2, at the alignment point.
                        o.i(72, 1);
                        o.xyz(11, p);
                        o.xyz(210, az);
                        o.g(100, "AcDbText");
                        o.i(73, 2);
                    }
                    Entity3d::Polyline(ps, closed) => {
                        let ph = h.next();
                        o.entity("POLYLINE", ph, owner, layer);
                        o.g(100, "AcDb3dPolyline");
                        o.i(66, 1);
                        o.xyz(10, [0.0; 3]);
                        o.i(70, 8 | i64::from(*closed));
                        for p in ps {
                            o.entity("VERTEX", h.next(), ph, layer);
                            o.g(100, "AcDbVertex");
                            o.g(100, "AcDb3dPolylineVertex");
                            o.xyz(10, *p);
                            o.i(70, 32);
                        }
                        o.entity("SEQEND", h.next(), ph, layer);
                    }
                    Entity3d::Face(ps) => {
                        o.entity("3DFACE", h.next(), owner, layer);
                        o.g(100, "AcDbFace");
                        for (k, p) in ps.iter().enumerate() {
                            o.xyz(10 + k as i32, *p);
                        }
                    }
                }
            }
        }))
    }

    pub fn finish_to_file(&self, path: &Path) -> Result<(), ExportError> {
        write_file_atomic(path, &self.to_bytes()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arbitrary_axis_algorithm_gives_right_handed_orthonormal_axes() {
        for n in [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [1.0, 2.0, 3.0],
            [0.001, 0.0, 1.0],
            [1.0, 0.0, 0.0],
        ] {
            let [x, y, z] = ocs_axes(n);
            // Pure round-off bounds: a few ulps of unit vectors.
            for (a, b, want) in [
                (x, x, 1.0),
                (y, y, 1.0),
                (z, z, 1.0),
                (x, y, 0.0),
                (y, z, 0.0),
                (x, z, 0.0),
            ] {
                assert!((dot(a, b) - want).abs() < 1e-14);
            }
            let c = cross(x, y);
            assert!((0..3).all(|k| (c[k] - z[k]).abs() < 1e-14));
        }
        // Extrusion (0,0,1) must give the identity OCS (the DXF definition).
        let [x, y, _] = ocs_axes([0.0, 0.0, 1.0]);
        assert_eq!(x, [1.0, 0.0, 0.0]);
        assert_eq!(y, [0.0, 1.0, 0.0]);
    }

    #[test]
    fn bad_layer_names_are_rejected() {
        assert!(check_layer_name("CUT").is_ok());
        assert!(check_layer_name("a/b").is_err());
        assert!(check_layer_name("").is_err());
        let mut w = Dxf3dWriter::new(Units::Millimetres);
        w.point3d("x:y", [0.0; 3]);
        assert!(matches!(
            w.to_bytes(),
            Err(ExportError::InvalidLayerName(_))
        ));
    }
}
