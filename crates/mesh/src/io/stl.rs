//! STL, ascii and binary. STL stores each triangle with its own three corners, so reading
//! welds corners with exactly equal coordinates into one vertex (no tolerance: merging
//! nearly equal points is a remeshing decision, not a reading one). Writing splits
//! polygons into fans; facet normals are recomputed from the corners.

use super::{ParseError, Parsed, Tokens, push_f64, quote};
use crate::io::Encoding;
use crate::{MeshError, PolyMesh};
use glam::DVec3;
use std::collections::HashMap;
use std::io::Write;

/// FxHash-style multiplicative hasher with a final mix: welding hashes one key per STL corner, and SipHash
/// (the std default, built against hash flooding, which does not matter here) made it the
/// slowest part of reading.
#[derive(Default)]
struct FastHasher(u64);

impl std::hash::Hasher for FastHasher {
    fn finish(&self) -> u64 {
        // Coordinates of simple values (0.5, 0.125) have all-zero low bits, which the
        // multiply never moves down; fold the high bits in before the table uses the low.
        let z = self.0;
        (z ^ (z >> 29)).wrapping_mul(0xBF58_476D_1CE4_E5B9) ^ (z >> 32)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x517C_C1B7_2722_0A95);
    }
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
}

type FastMap<K, V> = HashMap<K, V, std::hash::BuildHasherDefault<FastHasher>>;

struct Welder {
    map: FastMap<[u64; 3], u32>,
    positions: Vec<DVec3>,
    lines: Vec<usize>,
}

impl Welder {
    fn new() -> Welder {
        Welder {
            map: FastMap::default(),
            positions: Vec::new(),
            lines: Vec::new(),
        }
    }

    fn add(&mut self, p: DVec3, line: Option<usize>) -> u32 {
        // +0.0 turns -0.0 into 0.0, so the two zeros (equal as numbers) weld. NaN never
        // equals itself, but bitwise keys weld identical NaNs; validation rejects them anyway.
        let key = (p + DVec3::ZERO).to_array().map(f64::to_bits);
        let next = self.positions.len() as u32;
        *self.map.entry(key).or_insert_with(|| {
            self.positions.push(p);
            if let Some(l) = line {
                self.lines.push(l);
            }
            next
        })
    }
}

pub(crate) fn read(data: &[u8], limits: &super::ReadLimits) -> Result<Parsed, ParseError> {
    let binary_size = (data.len() >= 84).then(|| {
        let n = u32::from_le_bytes([data[80], data[81], data[82], data[83]]) as u64;
        84 + 50 * n
    });
    // Some binary writers start the 80-byte header with "solid" too, so an exact size
    // match wins over the ascii keyword.
    if binary_size == Some(data.len() as u64) {
        return read_binary(data, limits);
    }
    let trimmed = data
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .map_or(&data[..0], |i| &data[i..]);
    if trimmed.len() >= 5 && trimmed[..5].eq_ignore_ascii_case(b"solid") {
        return read_ascii(data, limits);
    }
    match binary_size {
        Some(size) => Err((
            MeshError::parse(
                format!(
                    "ascii STL starting with 'solid', or binary STL of 84 + 50 * {} = {size} bytes (the triangle count in the header)",
                    (size - 84) / 50
                ),
                format!("{} bytes not starting with 'solid'", data.len()),
            ),
            None,
        )),
        None => Err((
            MeshError::parse(
                "ascii STL starting with 'solid', or binary STL of at least 84 bytes",
                format!("{} bytes", data.len()),
            ),
            None,
        )),
    }
}

fn read_binary(data: &[u8], limits: &super::ReadLimits) -> Result<Parsed, ParseError> {
    let n = (data.len() - 84) / 50;
    limits.faces(n).map_err(|e| (e, None))?;
    let mut w = Welder::new();
    let mut faces = Vec::with_capacity(n);
    let f32_at =
        |o: usize| f32::from_le_bytes([data[o], data[o + 1], data[o + 2], data[o + 3]]) as f64;
    for t in 0..n {
        let base = 84 + 50 * t + 12; // skip the stored normal
        let mut face = Vec::with_capacity(3);
        for k in 0..3 {
            let o = base + 12 * k;
            face.push(w.add(DVec3::new(f32_at(o), f32_at(o + 4), f32_at(o + 8)), None));
        }
        faces.push(face);
    }
    Ok(Parsed {
        mesh: PolyMesh {
            positions: w.positions,
            faces,
        },
        vertex_lines: Vec::new(),
        face_lines: Vec::new(),
        warnings: Vec::new(),
    })
}

fn read_ascii(data: &[u8], limits: &super::ReadLimits) -> Result<Parsed, ParseError> {
    let mut t = Tokens::new(data, 1, None);
    let mut w = Welder::new();
    let mut faces = Vec::new();
    let mut face_lines = Vec::new();
    let mut solids = 0;
    loop {
        // "solid [name]": the name runs to the end of the line.
        match t.next_token() {
            None if solids > 0 => break,
            None => return Err((MeshError::parse("'solid'", "end of file"), Some(t.line()))),
            Some((tok, _)) if tok.eq_ignore_ascii_case(b"solid") => t.skip_line(),
            Some((tok, line)) => {
                return Err((
                    MeshError::parse("'solid' (start of an ascii STL solid)", quote(tok)),
                    Some(line),
                ));
            }
        }
        solids += 1;
        loop {
            let (tok, line) = t.next_token().ok_or_else(|| {
                (
                    MeshError::parse("'facet' or 'endsolid'", "end of file"),
                    Some(t.line()),
                )
            })?;
            if tok.eq_ignore_ascii_case(b"endsolid") {
                t.skip_line();
                break;
            }
            if !tok.eq_ignore_ascii_case(b"facet") {
                return Err((
                    MeshError::parse("'facet' or 'endsolid'", quote(tok)),
                    Some(line),
                ));
            }
            let f = faces.len();
            limits.faces(f + 1).map_err(|e| (e, Some(line)))?;
            t.keyword("normal")?;
            for k in 0..3 {
                t.number::<f64>(&format!("normal component {k} of facet {f}"))?;
            }
            t.keyword("outer")?;
            t.keyword("loop")?;
            let mut face = Vec::with_capacity(3);
            for k in 0..3 {
                let vl = t.keyword("vertex")?;
                let mut c = [0.0; 3];
                for (j, slot) in c.iter_mut().enumerate() {
                    *slot = t
                        .number::<f64>(&format!(
                            "coordinate {} of corner {k} of facet {f}",
                            ["x", "y", "z"][j]
                        ))?
                        .0;
                }
                face.push(w.add(DVec3::from_array(c), Some(vl)));
            }
            t.keyword("endloop").map_err(|(e, l)| {
                (
                    match e {
                        MeshError::Parse { found, .. } => MeshError::parse(
                            format!("'endloop' after 3 vertices of facet {f} (only triangles are valid STL)"),
                            found,
                        ),
                        e => e,
                    },
                    l,
                )
            })?;
            t.keyword("endfacet")?;
            faces.push(face);
            face_lines.push(line);
        }
    }
    Ok(Parsed {
        mesh: PolyMesh {
            positions: w.positions,
            faces,
        },
        vertex_lines: w.lines,
        face_lines,
        warnings: Vec::new(),
    })
}

fn triangles(mesh: &PolyMesh) -> impl Iterator<Item = [DVec3; 3]> + '_ {
    mesh.faces.iter().flat_map(move |f| {
        (1..f.len() - 1).map(move |k| [f[0], f[k], f[k + 1]].map(|v| mesh.positions[v as usize]))
    })
}

fn normal(t: &[DVec3; 3]) -> DVec3 {
    (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero()
}

pub(crate) fn write(w: &mut dyn Write, mesh: &PolyMesh, encoding: Encoding) -> std::io::Result<()> {
    if encoding == Encoding::Ascii {
        let mut s = String::with_capacity(256);
        w.write_all(b"solid cpmesh\n")?;
        for t in triangles(mesh) {
            s.clear();
            s.push_str("facet normal");
            for c in normal(&t).to_array() {
                s.push(' ');
                push_f64(&mut s, c);
            }
            s.push_str("\n  outer loop\n");
            for p in t {
                s.push_str("    vertex");
                for c in p.to_array() {
                    s.push(' ');
                    push_f64(&mut s, c);
                }
                s.push('\n');
            }
            s.push_str("  endloop\nendfacet\n");
            w.write_all(s.as_bytes())?;
        }
        return w.write_all(b"endsolid cpmesh\n");
    }
    let n: usize = mesh.faces.iter().map(|f| f.len() - 2).sum();
    let count = u32::try_from(n).map_err(|_| {
        std::io::Error::other(format!(
            "{n} triangles do not fit in binary STL (at most 2^32 - 1)"
        ))
    })?;
    let mut header = [b' '; 80];
    let label = b"binary STL written by cpmesh";
    header[..label.len()].copy_from_slice(label);
    w.write_all(&header)?;
    w.write_all(&count.to_le_bytes())?;
    let mut buf = Vec::with_capacity(1 << 16);
    for t in triangles(mesh) {
        for v in std::iter::once(normal(&t)).chain(t) {
            for c in v.to_array() {
                buf.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        buf.extend_from_slice(&[0, 0]);
        if buf.len() >= 1 << 16 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    w.write_all(&buf)
}
