//! Reading and writing mesh files.
//!
//! The readers are hand-written rather than taken from tobj / ply-rs / stl_io because every
//! error must name the file, the line and what was expected, and vertices and faces must
//! keep their line numbers until validation (which runs after parsing) so that a
//! "face 7 refers to vertex 120" error can still point at its line. Parsing works on the
//! whole (decompressed) file in memory.

mod obj;
mod off;
mod ply;
mod stl;

use crate::topology::Loc;
use crate::validate::{drop_unreferenced, first_few, unreferenced_warning, validate_located};
use crate::{MeshError, PolyMesh};
use std::io::{Read, Write};
use std::path::Path;

/// A mesh file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MeshFormat {
    Obj,
    Off,
    Ply,
    Stl,
}

impl MeshFormat {
    /// The number a file of this format gives its first vertex and face (OBJ counts
    /// from 1, OFF and PLY from 0; STL has no indices).
    pub fn first_index(self) -> u32 {
        match self {
            MeshFormat::Obj => 1,
            MeshFormat::Off | MeshFormat::Ply | MeshFormat::Stl => 0,
        }
    }
}

/// How the data of a format that has several encodings is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Encoding {
    Ascii,
    BinaryLittleEndian,
    /// Only PLY has a big-endian variant; STL treats this like little endian.
    BinaryBigEndian,
}

impl MeshFormat {
    /// The format named by the extension (`mesh.ply`, `mesh.PLY.gz`), and whether the
    /// file is gzip-compressed.
    pub fn from_path(path: &Path) -> Result<(MeshFormat, bool), MeshError> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_lowercase())
            .unwrap_or_default();
        let (stem, gz) = match name.strip_suffix(".gz") {
            Some(s) => (s, true),
            None => (name.as_str(), false),
        };
        let ext = stem.rsplit_once('.').map(|(_, e)| e).unwrap_or("");
        let format = MeshFormat::from_extension(ext).ok_or_else(|| MeshError::UnknownFormat {
            name: path.display().to_string(),
        })?;
        Ok((format, gz))
    }

    /// `"obj"`, `"off"`, `"ply"` or `"stl"` (any case), without the dot.
    pub fn from_extension(ext: &str) -> Option<MeshFormat> {
        match ext.to_ascii_lowercase().as_str() {
            "obj" => Some(MeshFormat::Obj),
            "off" => Some(MeshFormat::Off),
            "ply" => Some(MeshFormat::Ply),
            "stl" => Some(MeshFormat::Stl),
            _ => None,
        }
    }

    pub fn extension(self) -> &'static str {
        match self {
            MeshFormat::Obj => "obj",
            MeshFormat::Off => "off",
            MeshFormat::Ply => "ply",
            MeshFormat::Stl => "stl",
        }
    }

    /// What [`write_mesh`] uses: text for OBJ and OFF (the only encodings they have),
    /// little-endian binary for PLY (doubles, exact and compact) and STL (the common form;
    /// note binary STL stores `f32`).
    pub fn default_encoding(self) -> Encoding {
        match self {
            MeshFormat::Obj | MeshFormat::Off => Encoding::Ascii,
            MeshFormat::Ply | MeshFormat::Stl => Encoding::BinaryLittleEndian,
        }
    }
}

/// A mesh read from a file, validated, with vertices used by no face removed.
#[derive(Debug, Clone)]
pub struct LoadedMesh {
    pub mesh: PolyMesh,
    /// Non-fatal findings, each starting with the file name.
    pub warnings: Vec<String>,
    /// Original (file) indices of the vertices that were dropped because no face used
    /// them; faces in `mesh` are renumbered.
    pub dropped_vertices: Vec<u32>,
}

/// What a format parser hands back: the raw mesh plus where each element came from.
pub(crate) struct Parsed {
    pub mesh: PolyMesh,
    /// 1-based line of each vertex / face; empty for binary data.
    pub vertex_lines: Vec<usize>,
    pub face_lines: Vec<usize>,
    pub warnings: Vec<String>,
}

/// A parse error and its 1-based line, if any.
pub(crate) type ParseError = (MeshError, Option<usize>);

/// Reads, validates and cleans a mesh; the format comes from the extension, and gzip
/// data (`.gz`) is decompressed. Every error starts with `path:line:` (no line for binary
/// data) and names the element and what was expected.
pub fn read_mesh(path: &Path) -> Result<LoadedMesh, MeshError> {
    read_mesh_repairing(path, false)
}

/// Like [`read_mesh`], but zero-area triangles whose longest edge can be flipped are
/// flipped first ([`crate::flip_degenerate_triangles`]: the surface stays the same, its
/// triangulation changes), with a warning naming them. For input that is remeshed
/// anyway, where the faces themselves are not kept; a degenerate face that cannot be
/// flipped is refused as by [`read_mesh`].
pub fn read_mesh_for_remeshing(path: &Path) -> Result<LoadedMesh, MeshError> {
    read_mesh_repairing(path, true)
}

fn read_mesh_repairing(path: &Path, repair: bool) -> Result<LoadedMesh, MeshError> {
    let (format, gz) = MeshFormat::from_path(path)?;
    let raw = std::fs::read(path).map_err(|e| MeshError::Io(e).in_file(path, None))?;
    let bytes = if raw.starts_with(&[0x1f, 0x8b]) {
        let mut out = Vec::with_capacity(raw.len() * 4);
        flate2::read::MultiGzDecoder::new(raw.as_slice())
            .read_to_end(&mut out)
            .map_err(|e| {
                MeshError::parse("valid gzip data", format!("a corrupt stream ({e})"))
                    .in_file(path, None)
            })?;
        out
    } else if gz {
        return Err(MeshError::parse(
            "gzip data (the name ends in .gz)",
            "a file without the gzip signature",
        )
        .in_file(path, None));
    } else {
        raw
    };
    read_parsed(parse(&bytes, format), format, path, repair)
}

/// Like [`read_mesh`] for data already in memory (not compressed); `name` stands in for
/// the path in messages.
pub fn read_mesh_bytes(
    bytes: &[u8],
    format: MeshFormat,
    name: &str,
) -> Result<LoadedMesh, MeshError> {
    read_parsed(parse(bytes, format), format, Path::new(name), false)
}

fn parse(bytes: &[u8], format: MeshFormat) -> Result<Parsed, ParseError> {
    match format {
        MeshFormat::Obj => obj::read(bytes),
        MeshFormat::Off => off::read(bytes),
        MeshFormat::Ply => ply::read(bytes),
        MeshFormat::Stl => stl::read(bytes),
    }
}

fn read_parsed(
    parsed: Result<Parsed, ParseError>,
    format: MeshFormat,
    path: &Path,
    repair: bool,
) -> Result<LoadedMesh, MeshError> {
    // Messages about the file count its elements as the file does (the parsers'
    // own messages already do).
    let first = format.first_index();
    let mut p = parsed.map_err(|(e, line)| e.numbered_from(first).in_file(path, line))?;
    if p.mesh.faces.is_empty() && !p.mesh.positions.is_empty() {
        // Every use of a mesh here needs faces; say why there are none.
        return Err(MeshError::parse(
            "at least one face",
            "vertices only (a point cloud, or faces in an element this reader skips: PLY \
             faces are read from the elements 'face' and 'tristrips')",
        )
        .in_file(path, None));
    }
    let flipped = if repair {
        crate::flip_degenerate_triangles(&mut p.mesh)
    } else {
        Vec::new()
    };
    match validate_located(&p.mesh) {
        Ok(_) => {}
        Err((e, loc)) => {
            let line = match loc {
                Loc::Vertex(v) => p.vertex_lines.get(v).copied(),
                Loc::Face(f) => p.face_lines.get(f).copied(),
            };
            return Err(e.numbered_from(first).in_file(path, line));
        }
    }
    let dropped = drop_unreferenced(&mut p.mesh);
    let shown: Vec<u32> = dropped.iter().map(|v| v + first).collect();
    let mut warnings: Vec<String> = p
        .warnings
        .into_iter()
        .map(|w| format!("{}: {w}", path.display()))
        .collect();
    if !flipped.is_empty() {
        let faces = flipped.iter().map(|&f| {
            let line = p
                .face_lines
                .get(f)
                .map_or(String::new(), |l| format!(" (line {l})"));
            format!("{}{line}", f + first as usize)
        });
        warnings.push(format!(
            "{}: {} zero-area faces had their longest edge flipped (the surface is unchanged): {}",
            path.display(),
            flipped.len(),
            first_few(faces)
        ));
    }
    if !dropped.is_empty() {
        warnings.push(format!(
            "{}: {}",
            path.display(),
            unreferenced_warning(&shown, true)
        ));
    }
    Ok(LoadedMesh {
        mesh: p.mesh,
        warnings,
        dropped_vertices: dropped,
    })
}

/// Writes a mesh atomically, format from the extension (`.gz` compresses) and the
/// format's [`MeshFormat::default_encoding`]. Positions are written exactly: OBJ, OFF,
/// ascii PLY and ascii STL use the shortest decimal that reads back to the same `f64`,
/// binary PLY stores doubles; binary STL is `f32` by definition.
pub fn write_mesh(path: &Path, mesh: &PolyMesh) -> Result<(), MeshError> {
    let (format, _) = MeshFormat::from_path(path)?;
    write_mesh_with_encoding(path, mesh, format, format.default_encoding())
}

/// [`write_mesh`] with an explicit format; `binary` selects little-endian binary PLY/STL
/// and is ignored for OBJ and OFF (text only).
pub fn write_mesh_with(
    path: &Path,
    mesh: &PolyMesh,
    format: MeshFormat,
    binary: bool,
) -> Result<(), MeshError> {
    let encoding = if binary {
        Encoding::BinaryLittleEndian
    } else {
        Encoding::Ascii
    };
    write_mesh_with_encoding(path, mesh, format, encoding)
}

/// [`write_mesh`] with an explicit format and encoding; gzip if the name ends in `.gz`
/// (fastest compression level: meshes are written often and level 6 is ~5x slower for
/// files only ~25% smaller).
pub fn write_mesh_with_encoding(
    path: &Path,
    mesh: &PolyMesh,
    format: MeshFormat,
    encoding: Encoding,
) -> Result<(), MeshError> {
    check_writable(mesh).map_err(|e| e.in_file(path, None))?;
    let gz = path
        .file_name()
        .is_some_and(|n| n.to_string_lossy().to_lowercase().ends_with(".gz"));
    crate::atomic::write_atomic(path, |w| {
        if gz {
            let mut enc = flate2::write::GzEncoder::new(w, flate2::Compression::fast());
            {
                // The writers emit line-sized pieces; the encoder re-initialises a 32 KiB
                // buffer per call, so feed it in large blocks.
                let mut buf = std::io::BufWriter::with_capacity(1 << 16, &mut enc);
                write_body(&mut buf, mesh, format, encoding)?;
                buf.flush()?;
            }
            enc.finish()?;
            Ok(())
        } else {
            write_body(w, mesh, format, encoding)
        }
    })
    .map_err(|e| MeshError::Io(e).in_file(path, None))
}

/// Writes the (uncompressed) file contents to any writer.
pub fn write_mesh_to(
    w: &mut dyn Write,
    mesh: &PolyMesh,
    format: MeshFormat,
    encoding: Encoding,
) -> Result<(), MeshError> {
    check_writable(mesh)?;
    write_body(w, mesh, format, encoding).map_err(MeshError::Io)
}

fn write_body(
    w: &mut dyn Write,
    mesh: &PolyMesh,
    format: MeshFormat,
    encoding: Encoding,
) -> std::io::Result<()> {
    match format {
        MeshFormat::Obj => obj::write(w, mesh),
        MeshFormat::Off => off::write(w, mesh),
        MeshFormat::Ply => ply::write(w, mesh, encoding),
        MeshFormat::Stl => stl::write(w, mesh, encoding),
    }
}

/// The checks without which the output would be unreadable: indices in range, faces of
/// at least 3 vertices, finite coordinates. Full validation is the caller's choice.
fn check_writable(mesh: &PolyMesh) -> Result<(), MeshError> {
    let n = mesh.positions.len();
    if n > u32::MAX as usize {
        return Err(MeshError::TooManyVertices { n });
    }
    for (v, p) in mesh.positions.iter().enumerate() {
        if !p.is_finite() {
            return Err(MeshError::NonFinite {
                vertex: v,
                x: p.x,
                y: p.y,
                z: p.z,
            });
        }
    }
    for (face, f) in mesh.faces.iter().enumerate() {
        if f.len() < 3 {
            return Err(MeshError::TooFewVertices { face, n: f.len() });
        }
        if let Some(&v) = f.iter().find(|&&v| v as usize >= n) {
            return Err(MeshError::IndexOutOfRange {
                face,
                vertex: v as i64,
                n_vertices: n,
            });
        }
    }
    Ok(())
}

/// Appends the shortest decimal that parses back to exactly `x` (Rust's float formatting
/// guarantees the round trip); exponent form outside a readable range so tiny or huge
/// values do not turn into hundreds of digits.
pub(crate) fn push_f64(out: &mut String, x: f64) {
    use std::fmt::Write as _;
    let a = x.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) {
        let _ = write!(out, "{x}");
    } else {
        let _ = write!(out, "{x:e}");
    }
}

/// Whitespace-separated tokens with 1-based line numbers; `comment` starts a comment
/// running to the end of the line.
#[derive(Clone, Copy)]
pub(crate) struct Tokens<'a> {
    data: &'a [u8],
    pos: usize,
    line: usize,
    comment: Option<u8>,
}

impl<'a> Tokens<'a> {
    pub fn new(data: &'a [u8], first_line: usize, comment: Option<u8>) -> Tokens<'a> {
        Tokens {
            data,
            pos: 0,
            line: first_line,
            comment,
        }
    }

    /// The line the next token would be read from (or the last line at the end).
    pub fn line(&self) -> usize {
        self.line
    }

    fn skip_space(&mut self) {
        while self.pos < self.data.len() {
            let b = self.data[self.pos];
            if b == b'\n' {
                self.line += 1;
                self.pos += 1;
            } else if b.is_ascii_whitespace() {
                self.pos += 1;
            } else if Some(b) == self.comment {
                while self.pos < self.data.len() && self.data[self.pos] != b'\n' {
                    self.pos += 1;
                }
            } else {
                break;
            }
        }
    }

    /// Next token and its line.
    pub fn next_token(&mut self) -> Option<(&'a [u8], usize)> {
        self.skip_space();
        if self.pos >= self.data.len() {
            return None;
        }
        let start = self.pos;
        while self.pos < self.data.len()
            && !self.data[self.pos].is_ascii_whitespace()
            && Some(self.data[self.pos]) != self.comment
        {
            self.pos += 1;
        }
        Some((&self.data[start..self.pos], self.line))
    }

    /// Skips the rest of the current line (used for trailing data the reader ignores).
    pub fn skip_line(&mut self) {
        while self.pos < self.data.len() && self.data[self.pos] != b'\n' {
            self.pos += 1;
        }
    }

    /// Next token that must be a number of type `T`; `what` says what was expected.
    pub fn number<T: std::str::FromStr>(&mut self, what: &str) -> Result<(T, usize), ParseError> {
        match self.next_token() {
            Some((tok, line)) => match parse_num::<T>(tok) {
                Some(v) => Ok((v, line)),
                None => Err((MeshError::parse(what, quote(tok)), Some(line))),
            },
            None => Err((MeshError::parse(what, "end of file"), Some(self.line))),
        }
    }

    /// Next token, which must equal `word` (ASCII case-insensitive).
    pub fn keyword(&mut self, word: &str) -> Result<usize, ParseError> {
        match self.next_token() {
            Some((tok, line)) if tok.eq_ignore_ascii_case(word.as_bytes()) => Ok(line),
            Some((tok, line)) => Err((
                MeshError::parse(format!("'{word}'"), quote(tok)),
                Some(line),
            )),
            None => Err((
                MeshError::parse(format!("'{word}'"), "end of file"),
                Some(self.line),
            )),
        }
    }
}

pub(crate) fn parse_num<T: std::str::FromStr>(tok: &[u8]) -> Option<T> {
    std::str::from_utf8(tok).ok()?.parse().ok()
}

/// A token for an error message, shortened if long.
pub(crate) fn quote(tok: &[u8]) -> String {
    let s = String::from_utf8_lossy(tok);
    if s.chars().count() > 40 {
        format!("'{}...'", s.chars().take(40).collect::<String>())
    } else {
        format!("'{s}'")
    }
}

/// Splits text into lines (1-based numbers), without the `\n` and a trailing `\r`.
pub(crate) fn lines(data: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    data.split(|&b| b == b'\n').enumerate().map(|(i, l)| {
        let l = l.strip_suffix(b"\r").unwrap_or(l);
        (i + 1, l)
    })
}
