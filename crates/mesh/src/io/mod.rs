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

/// Caps on what reading one mesh file may cost, checked while reading (a gzip stream
/// is cut off at `max_bytes` as it is decompressed, a parser stops at the first vertex
/// or face beyond its cap, and counts announced in an OFF or PLY header are checked
/// before anything is read), so that a small hostile or mistaken input (a 1 MB gzip
/// bomb, a header announcing 10¹² faces, a symlink to /dev/urandom) is refused with a
/// message instead of exhausting memory.
///
/// The defaults fit the largest meshes the rest of the pipeline can work on (the CP
/// solver's factorization runs out of a 24 GiB machine near a few million faces) with
/// room to spare, and keep reading itself below roughly 4 GiB: a PolyMesh face costs
/// about 48 bytes with its line number, a vertex 32, and validation about as much again.
/// `mesh.load` takes each cap as an option of the same name prefixed `max_input_`
/// (`max_input_bytes`, ...), `cpmesh remesh` and `cpmesh optimize` as the flag with dashes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadLimits {
    /// Bytes of file data after decompression.
    pub max_bytes: u64,
    pub max_vertices: u64,
    pub max_faces: u64,
}

impl ReadLimits {
    /// 2³⁰ bytes (1 GiB) of decompressed data.
    pub const DEFAULT_MAX_BYTES: u64 = 1 << 30;
    /// 20 million vertices.
    pub const DEFAULT_MAX_VERTICES: u64 = 20_000_000;
    /// 20 million faces.
    pub const DEFAULT_MAX_FACES: u64 = 20_000_000;
    /// No cap beyond what the machine allows (for tests and trusted callers).
    pub const UNLIMITED: ReadLimits = ReadLimits {
        max_bytes: u64::MAX,
        max_vertices: u64::MAX,
        max_faces: u64::MAX,
    };

    pub(crate) fn vertices(&self, n: usize) -> Result<(), MeshError> {
        cap(
            n as u64,
            self.max_vertices,
            "vertices",
            "max_input_vertices",
        )
    }
    pub(crate) fn faces(&self, n: usize) -> Result<(), MeshError> {
        cap(n as u64, self.max_faces, "faces", "max_input_faces")
    }
    pub(crate) fn bytes(&self, n: u64) -> Result<(), MeshError> {
        cap(n, self.max_bytes, "bytes of mesh data", "max_input_bytes")
    }
}

fn cap(n: u64, limit: u64, what: &'static str, option: &'static str) -> Result<(), MeshError> {
    if n <= limit {
        return Ok(());
    }
    Err(MeshError::TooLarge {
        what,
        found: format!("at least {n}"),
        limit,
        option,
    })
}

impl Default for ReadLimits {
    fn default() -> Self {
        ReadLimits {
            max_bytes: Self::DEFAULT_MAX_BYTES,
            max_vertices: Self::DEFAULT_MAX_VERTICES,
            max_faces: Self::DEFAULT_MAX_FACES,
        }
    }
}

/// Reads, validates and cleans a mesh; the format comes from the extension, and gzip
/// data (`.gz`) is decompressed. Every error starts with `path:line:` (no line for binary
/// data) and names the element and what was expected.
pub fn read_mesh(path: &Path) -> Result<LoadedMesh, MeshError> {
    read_mesh_repairing(path, false, &ReadLimits::default())
}

/// [`read_mesh`] with caps other than the default ones.
pub fn read_mesh_limited(path: &Path, limits: &ReadLimits) -> Result<LoadedMesh, MeshError> {
    read_mesh_repairing(path, false, limits)
}

/// [`read_mesh_for_remeshing`] with caps other than the default ones.
pub fn read_mesh_for_remeshing_limited(
    path: &Path,
    limits: &ReadLimits,
) -> Result<LoadedMesh, MeshError> {
    read_mesh_repairing(path, true, limits)
}

/// Like [`read_mesh`], but zero-area triangles whose longest edge can be flipped are
/// flipped first ([`crate::flip_degenerate_triangles`]: the surface stays the same, its
/// triangulation changes), with a warning naming them. For input that is remeshed
/// anyway, where the faces themselves are not kept; a degenerate face that cannot be
/// flipped is refused as by [`read_mesh`].
pub fn read_mesh_for_remeshing(path: &Path) -> Result<LoadedMesh, MeshError> {
    read_mesh_repairing(path, true, &ReadLimits::default())
}

/// What a file's metadata (after symlinks) says it is, if not a regular file.
fn not_regular(meta: &std::fs::Metadata) -> Option<&'static str> {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_file() {
        None
    } else if t.is_dir() {
        Some("a folder")
    } else if t.is_char_device() || t.is_block_device() {
        Some("a device")
    } else if t.is_fifo() {
        Some("a FIFO")
    } else if t.is_socket() {
        Some("a socket")
    } else {
        Some("not a file")
    }
}

fn read_mesh_repairing(
    path: &Path,
    repair: bool,
    limits: &ReadLimits,
) -> Result<LoadedMesh, MeshError> {
    let (format, gz) = MeshFormat::from_path(path)?;
    let in_file = |e: MeshError| e.in_file(path, None);
    let file = std::fs::File::open(path).map_err(|e| in_file(MeshError::Io(e)))?;
    // The opened file's own metadata: a symlink is followed to its target, and the
    // check and the read are about the same file.
    let meta = file.metadata().map_err(|e| in_file(MeshError::Io(e)))?;
    if let Some(kind) = not_regular(&meta) {
        return Err(in_file(MeshError::NotARegularFile { kind }));
    }
    let raw = read_capped(file, meta.len(), limits).map_err(in_file)?;
    let bytes = if raw.starts_with(&[0x1f, 0x8b]) {
        gunzip(&raw, limits).map_err(in_file)?
    } else if gz {
        return Err(in_file(MeshError::parse(
            "gzip data (the name ends in .gz)",
            "a file without the gzip signature",
        )));
    } else {
        raw
    };
    read_parsed(parse(&bytes, format, limits), format, path, repair)
}

/// The whole of `r`, refused beyond `limits.max_bytes` (one byte more is read to tell).
fn read_capped(r: impl Read, size_hint: u64, limits: &ReadLimits) -> Result<Vec<u8>, MeshError> {
    limits.bytes(size_hint)?;
    let mut out = Vec::with_capacity(size_hint.min(limits.max_bytes) as usize);
    r.take(limits.max_bytes.saturating_add(1))
        .read_to_end(&mut out)?;
    limits.bytes(out.len() as u64)?;
    Ok(out)
}

/// Decompresses gzip data (concatenated members too), stopping at `limits.max_bytes`:
/// a 1 MB bomb costs at most the cap, not the gigabytes it expands to.
fn gunzip(raw: &[u8], limits: &ReadLimits) -> Result<Vec<u8>, MeshError> {
    let mut out = Vec::with_capacity(raw.len().saturating_mul(4).min(limits.max_bytes as usize));
    flate2::read::MultiGzDecoder::new(raw)
        .take(limits.max_bytes.saturating_add(1))
        .read_to_end(&mut out)
        .map_err(|e| MeshError::parse("valid gzip data", format!("a corrupt stream ({e})")))?;
    limits.bytes(out.len() as u64)?;
    Ok(out)
}

/// Like [`read_mesh`] for data already in memory (not compressed); `name` stands in for
/// the path in messages.
pub fn read_mesh_bytes(
    bytes: &[u8],
    format: MeshFormat,
    name: &str,
) -> Result<LoadedMesh, MeshError> {
    read_mesh_bytes_limited(bytes, format, name, &ReadLimits::default())
}

/// [`read_mesh_bytes`] with caps.
pub fn read_mesh_bytes_limited(
    bytes: &[u8],
    format: MeshFormat,
    name: &str,
    limits: &ReadLimits,
) -> Result<LoadedMesh, MeshError> {
    let path = Path::new(name);
    limits
        .bytes(bytes.len() as u64)
        .map_err(|e| e.in_file(path, None))?;
    read_parsed(parse(bytes, format, limits), format, path, false)
}

/// Gzip data in memory, decompressed as a `.gz` file is read: stopped at
/// `limits.max_bytes`.
pub fn gunzip_limited(raw: &[u8], limits: &ReadLimits) -> Result<Vec<u8>, MeshError> {
    gunzip(raw, limits)
}

fn parse(bytes: &[u8], format: MeshFormat, limits: &ReadLimits) -> Result<Parsed, ParseError> {
    let parsed = match format {
        MeshFormat::Obj => obj::read(bytes, limits),
        MeshFormat::Off => off::read(bytes, limits),
        MeshFormat::Ply => ply::read(bytes, limits),
        MeshFormat::Stl => stl::read(bytes, limits),
    }?;
    // Every parser checks as it goes; this is the one place that sees the final
    // counts (STL's welded vertices, PLY's strips).
    limits
        .vertices(parsed.mesh.positions.len())
        .and_then(|_| limits.faces(parsed.mesh.faces.len()))
        .map_err(|e| (e, None))?;
    Ok(parsed)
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
