//! Stanford PLY: ascii, binary_little_endian and binary_big_endian. Reads `vertex`
//! (`x`, `y`, `z` of any scalar type), `face` (`vertex_indices` or `vertex_index`
//! list) and `tristrips` (a `vertex_indices` list of triangle strips, -1 between
//! strips, as older range scans store their faces); other elements and properties are
//! skipped with a warning.

use super::{ParseError, Parsed, Tokens, push_f64, quote};
use crate::io::Encoding;
use crate::{MeshError, PolyMesh};
use glam::DVec3;
use std::io::Write;

/// A -1 entry of a `tristrips` list: the next strip starts.
const STRIP_RESTART: u32 = u32::MAX;

/// The triangles of triangle strips separated by [`STRIP_RESTART`]: in a strip
/// v0 v1 v2 v3 …, triangle k is (v_k, v_k+1, v_k+2) for even k and (v_k+1, v_k, v_k+2)
/// for odd k, so that all face the same way; triangles with a repeated vertex (the
/// joins strips use) are dropped.
fn strip_triangles(entries: &[u32]) -> Vec<[u32; 3]> {
    let mut out = Vec::new();
    for strip in entries.split(|&v| v == STRIP_RESTART) {
        for (k, w) in strip.windows(3).enumerate() {
            let t = if k % 2 == 0 {
                [w[0], w[1], w[2]]
            } else {
                [w[1], w[0], w[2]]
            };
            if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                out.push(t);
            }
        }
    }
    out
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &[u8]) -> Option<Scalar> {
        Some(match s {
            b"char" | b"int8" => Scalar::I8,
            b"uchar" | b"uint8" => Scalar::U8,
            b"short" | b"int16" => Scalar::I16,
            b"ushort" | b"uint16" => Scalar::U16,
            b"int" | b"int32" => Scalar::I32,
            b"uint" | b"uint32" => Scalar::U32,
            b"float" | b"float32" => Scalar::F32,
            b"double" | b"float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
    fn is_int(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Debug)]
enum Prop {
    Scalar {
        name: String,
        ty: Scalar,
    },
    List {
        name: String,
        count: Scalar,
        item: Scalar,
    },
}

impl Prop {
    fn name(&self) -> &str {
        match self {
            Prop::Scalar { name, .. } | Prop::List { name, .. } => name,
        }
    }
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
    line: usize,
}

enum Body<'a> {
    Ascii(Tokens<'a>),
    Binary {
        data: &'a [u8],
        pos: usize,
        big: bool,
        start: usize,
    },
}

impl Body<'_> {
    /// 1-based line of the next value (ascii only).
    fn line(&mut self) -> Option<usize> {
        match self {
            Body::Ascii(t) => {
                let mut probe = *t;
                Some(probe.next_token().map(|(_, l)| l).unwrap_or(t.line()))
            }
            Body::Binary { .. } => None,
        }
    }

    /// Reads one value; `what` describes it for the error message.
    fn value(&mut self, ty: Scalar, what: &dyn Fn() -> String) -> Result<f64, ParseError> {
        match self {
            Body::Ascii(t) => {
                let (x, line) = t.number::<f64>(&what())?;
                if ty.is_int() && x.fract() != 0.0 {
                    return Err((
                        MeshError::parse(format!("{} (an integer)", what()), x.to_string()),
                        Some(line),
                    ));
                }
                Ok(x)
            }
            Body::Binary {
                data,
                pos,
                big,
                start,
            } => {
                let n = ty.size();
                let Some(b) = data.get(*pos..*pos + n) else {
                    return Err((
                        MeshError::parse(
                            what(),
                            format!(
                                "the end of the binary data ({} bytes after the header)",
                                data.len() - *start
                            ),
                        ),
                        None,
                    ));
                };
                *pos += n;
                let mut a = [0u8; 8];
                a[..n].copy_from_slice(b);
                if *big {
                    a[..n].reverse();
                }
                Ok(match ty {
                    Scalar::I8 => a[0] as i8 as f64,
                    Scalar::U8 => a[0] as f64,
                    Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
                    Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
                    Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::F64 => f64::from_le_bytes(a),
                })
            }
        }
    }
}

fn header_err(expected: impl Into<String>, found: &[u8], line: usize) -> ParseError {
    (MeshError::parse(expected, quote(found)), Some(line))
}

pub(crate) fn read(data: &[u8], limits: &super::ReadLimits) -> Result<Parsed, ParseError> {
    // Header: text lines up to "end_header".
    let mut pos = 0;
    let mut line_no = 0;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut body_line = 0;
    let mut ended = false;
    while pos < data.len() {
        let end = data[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(data.len(), |i| pos + i);
        let raw = &data[pos..end];
        let line = raw.strip_suffix(b"\r").unwrap_or(raw);
        pos = (end + 1).min(data.len());
        line_no += 1;
        let toks: Vec<&[u8]> = line
            .split(|b| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty())
            .collect();
        if line_no == 1 {
            if toks.first() != Some(&&b"ply"[..]) {
                return Err(header_err("'ply' on the first line", line, 1));
            }
            continue;
        }
        let Some(&key) = toks.first() else { continue };
        match key {
            b"format" => {
                encoding = Some(match toks.get(1).copied() {
                    Some(b"ascii") => Encoding::Ascii,
                    Some(b"binary_little_endian") => Encoding::BinaryLittleEndian,
                    Some(b"binary_big_endian") => Encoding::BinaryBigEndian,
                    _ => {
                        return Err(header_err(
                            "'format ascii|binary_little_endian|binary_big_endian 1.0'",
                            line,
                            line_no,
                        ));
                    }
                });
            }
            b"comment" | b"obj_info" => {}
            b"element" => {
                let (Some(name), Some(count)) = (
                    toks.get(1),
                    toks.get(2).and_then(|c| super::parse_num::<usize>(c)),
                ) else {
                    return Err(header_err("'element <name> <count>'", line, line_no));
                };
                elements.push(Element {
                    name: String::from_utf8_lossy(name).into_owned(),
                    count,
                    props: Vec::new(),
                    line: line_no,
                });
            }
            b"property" => {
                let Some(el) = elements.last_mut() else {
                    return Err(header_err(
                        "an 'element' line before the first 'property'",
                        line,
                        line_no,
                    ));
                };
                let prop = if toks.get(1) == Some(&&b"list"[..]) {
                    match (
                        toks.get(2).and_then(|t| Scalar::parse(t)),
                        toks.get(3).and_then(|t| Scalar::parse(t)),
                        toks.get(4),
                    ) {
                        (Some(count), Some(item), Some(name)) if count.is_int() => Prop::List {
                            name: String::from_utf8_lossy(name).into_owned(),
                            count,
                            item,
                        },
                        _ => {
                            return Err(header_err(
                                "'property list <integer type> <type> <name>'",
                                line,
                                line_no,
                            ));
                        }
                    }
                } else {
                    match (toks.get(1).and_then(|t| Scalar::parse(t)), toks.get(2)) {
                        (Some(ty), Some(name)) => Prop::Scalar {
                            name: String::from_utf8_lossy(name).into_owned(),
                            ty,
                        },
                        _ => {
                            return Err(header_err(
                                "'property <type> <name>' with a type among char uchar short ushort int uint float double",
                                line,
                                line_no,
                            ));
                        }
                    }
                };
                el.props.push(prop);
            }
            b"end_header" => {
                body_line = line_no + 1;
                ended = true;
                break;
            }
            _ => {
                return Err(header_err(
                    "a PLY header line (format, element, property, comment, end_header)",
                    line,
                    line_no,
                ));
            }
        }
    }
    if !ended {
        return Err((
            MeshError::parse("'end_header'", "end of file"),
            Some(line_no.max(1)),
        ));
    }
    let Some(encoding) = encoding else {
        return Err((
            MeshError::parse("a 'format' line in the header", "none"),
            Some(body_line - 1),
        ));
    };
    let body_data = &data[pos..];
    let mut body = match encoding {
        Encoding::Ascii => Body::Ascii(Tokens::new(body_data, body_line, None)),
        e => Body::Binary {
            data,
            pos,
            big: e == Encoding::BinaryBigEndian,
            start: pos,
        },
    };

    let mut warnings = Vec::new();
    let mut positions = Vec::new();
    let mut faces = Vec::new();
    let mut vertex_lines = Vec::new();
    let mut face_lines = Vec::new();
    let mut seen_vertex = false;
    let mut seen_face = false;
    // The counts the header announces, before any item is read: a header promising
    // 10¹² faces is refused here, not after reading what precedes them.
    let mut announced_faces = 0usize;
    for el in &elements {
        let check = match el.name.as_str() {
            "vertex" => limits.vertices(el.count),
            "face" | "tristrips" => {
                announced_faces = announced_faces.saturating_add(el.count);
                limits.faces(announced_faces)
            }
            _ => Ok(()),
        };
        check.map_err(|e| (e, Some(el.line)))?;
    }
    for el in &elements {
        let kind = match el.name.as_str() {
            "vertex" => {
                seen_vertex = true;
                1
            }
            "face" => {
                seen_face = true;
                2
            }
            "tristrips" => {
                seen_face = true;
                3
            }
            _ => 0,
        };
        let mut xyz = [usize::MAX; 3];
        let mut list = usize::MAX;
        if kind == 1 {
            for (k, axis) in ["x", "y", "z"].iter().enumerate() {
                xyz[k] = el
                    .props
                    .iter()
                    .position(|p| matches!(p, Prop::Scalar { name, .. } if name == axis))
                    .ok_or_else(|| {
                        (
                            MeshError::parse(
                                "scalar properties x, y and z in element 'vertex'",
                                format!("no scalar property '{axis}'"),
                            ),
                            Some(el.line),
                        )
                    })?;
            }
            let extra: Vec<&str> = el
                .props
                .iter()
                .map(Prop::name)
                .filter(|n| !["x", "y", "z"].contains(n))
                .collect();
            if !extra.is_empty() {
                warnings.push(format!("ignored vertex properties {}", extra.join(", ")));
            }
            positions.reserve(el.count.min(1 << 24));
        } else if kind >= 2 {
            list = el
                .props
                .iter()
                .position(|p| matches!(p, Prop::List { name, .. } if name == "vertex_indices" || name == "vertex_index"))
                .ok_or_else(|| {
                    (
                        MeshError::parse(
                            format!("a list property 'vertex_indices' (or 'vertex_index') in element '{}'", el.name),
                            "none",
                        ),
                        Some(el.line),
                    )
                })?;
            let extra: Vec<&str> = el
                .props
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != list)
                .map(|(_, p)| p.name())
                .collect();
            if !extra.is_empty() {
                warnings.push(format!("ignored face properties {}", extra.join(", ")));
            }
            faces.reserve(el.count.min(1 << 24));
        } else if el.count > 0 {
            warnings.push(format!(
                "ignored element '{}' ({} items)",
                el.name, el.count
            ));
        }
        if el.props.is_empty() {
            // Nothing to read per item; do not loop over a (possibly huge) count.
            continue;
        }
        for item in 0..el.count {
            let line = body.line();
            let mut p = [0.0; 3];
            let mut face = Vec::new();
            for (pi, prop) in el.props.iter().enumerate() {
                match prop {
                    Prop::Scalar { name, ty } => {
                        let x = body.value(*ty, &|| {
                            format!(
                                "property '{name}' of {} {item} ({} announced)",
                                el.name, el.count
                            )
                        })?;
                        if let Some(k) = xyz.iter().position(|&i| i == pi) {
                            p[k] = x;
                        }
                    }
                    Prop::List {
                        name,
                        count,
                        item: ity,
                    } => {
                        let n = body.value(*count, &|| {
                            format!(
                                "the length of list '{name}' of {} {item} ({} announced)",
                                el.name, el.count
                            )
                        })?;
                        if n < 0.0 {
                            return Err((
                                MeshError::parse(
                                    format!(
                                        "a non-negative length of list '{name}' of {} {item}",
                                        el.name
                                    ),
                                    n.to_string(),
                                ),
                                line,
                            ));
                        }
                        for k in 0..n as usize {
                            let v = body.value(*ity, &|| {
                                format!("entry {k} of list '{name}' of {} {item} ({n} entries announced)", el.name)
                            })?;
                            if pi == list && kind == 3 && v == -1.0 {
                                face.push(STRIP_RESTART);
                            } else if pi == list {
                                if v < 0.0 || v > u32::MAX as f64 || v.fract() != 0.0 {
                                    return Err((
                                        MeshError::IndexOutOfRange {
                                            face: item,
                                            vertex: v as i64,
                                            n_vertices: positions.len(),
                                        },
                                        line,
                                    ));
                                }
                                face.push(v as u32);
                            }
                        }
                    }
                }
            }
            if kind == 1 {
                positions.push(DVec3::from_array(p));
                if let Some(l) = line {
                    vertex_lines.push(l);
                }
            } else if kind == 2 {
                faces.push(face);
                if let Some(l) = line {
                    face_lines.push(l);
                }
            } else if kind == 3 {
                limits
                    .faces(faces.len() + face.len())
                    .map_err(|e| (e, line))?;
                for t in strip_triangles(&face) {
                    faces.push(t.to_vec());
                    if let Some(l) = line {
                        face_lines.push(l);
                    }
                }
            }
        }
    }
    if !seen_vertex {
        return Err((
            MeshError::parse("an 'element vertex' in the header", "none"),
            Some(body_line - 1),
        ));
    }
    if !seen_face {
        warnings.push("no 'element face' in the header: a point cloud, no faces".to_string());
    }
    match &mut body {
        Body::Ascii(t) => {
            if let Some((tok, line)) = t.next_token() {
                warnings.push(format!(
                    "ignored data after the last element (line {line}: {})",
                    quote(tok)
                ));
            }
        }
        Body::Binary { data, pos, .. } => {
            if *pos < data.len() {
                warnings.push(format!(
                    "ignored {} bytes after the last element",
                    data.len() - *pos
                ));
            }
        }
    }
    Ok(Parsed {
        mesh: PolyMesh { positions, faces },
        vertex_lines,
        face_lines,
        warnings,
    })
}

pub(crate) fn write(w: &mut dyn Write, mesh: &PolyMesh, encoding: Encoding) -> std::io::Result<()> {
    let format = match encoding {
        Encoding::Ascii => "ascii",
        Encoding::BinaryLittleEndian => "binary_little_endian",
        Encoding::BinaryBigEndian => "binary_big_endian",
    };
    // uchar counts and int indices are what most tools expect; widen only when needed.
    let wide_count = mesh.faces.iter().any(|f| f.len() > 255);
    let wide_index = mesh.positions.len() > i32::MAX as usize;
    write!(
        w,
        "ply\nformat {format} 1.0\ncomment written by cpmesh\nelement vertex {}\n\
         property double x\nproperty double y\nproperty double z\nelement face {}\n\
         property list {} {} vertex_indices\nend_header\n",
        mesh.positions.len(),
        mesh.faces.len(),
        if wide_count { "uint" } else { "uchar" },
        if wide_index { "uint" } else { "int" },
    )?;
    if encoding == Encoding::Ascii {
        let mut s = String::with_capacity(64);
        for p in &mesh.positions {
            s.clear();
            for (k, c) in p.to_array().into_iter().enumerate() {
                if k > 0 {
                    s.push(' ');
                }
                push_f64(&mut s, c);
            }
            s.push('\n');
            w.write_all(s.as_bytes())?;
        }
        for f in &mesh.faces {
            s.clear();
            s.push_str(&f.len().to_string());
            for &v in f {
                s.push(' ');
                s.push_str(&v.to_string());
            }
            s.push('\n');
            w.write_all(s.as_bytes())?;
        }
        return Ok(());
    }
    let big = encoding == Encoding::BinaryBigEndian;
    let mut buf = Vec::with_capacity(1 << 16);
    let put = |buf: &mut Vec<u8>, le: &[u8]| {
        if big {
            buf.extend(le.iter().rev());
        } else {
            buf.extend_from_slice(le);
        }
    };
    for p in &mesh.positions {
        for c in p.to_array() {
            put(&mut buf, &c.to_le_bytes());
        }
        if buf.len() >= 1 << 16 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    for f in &mesh.faces {
        if wide_count {
            put(&mut buf, &(f.len() as u32).to_le_bytes());
        } else {
            buf.push(f.len() as u8);
        }
        for &v in f {
            // Same bytes for int and uint: indices are below 2^31 when "int" is declared.
            put(&mut buf, &v.to_le_bytes());
        }
        if buf.len() >= 1 << 16 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    w.write_all(&buf)
}
