//! Wavefront OBJ: `v` and `f` statements; texture coordinates, normals, groups and
//! materials do not affect the geometry and are skipped.

use super::{ParseError, Parsed, lines, parse_num, push_f64, quote};
use crate::{MeshError, PolyMesh};
use glam::DVec3;
use std::collections::BTreeMap;
use std::io::Write;

pub(crate) fn read(data: &[u8], limits: &super::ReadLimits) -> Result<Parsed, ParseError> {
    let mut positions = Vec::new();
    let mut faces = Vec::new();
    let mut vertex_lines = Vec::new();
    let mut face_lines = Vec::new();
    // Unknown statements: keyword -> (count, first line); reported once each.
    let mut ignored: BTreeMap<String, (usize, usize)> = BTreeMap::new();

    for (ln, line) in lines(data) {
        let line = match line.iter().position(|&b| b == b'#') {
            Some(i) => &line[..i],
            None => line,
        };
        let mut toks = line
            .split(|b| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty());
        let Some(key) = toks.next() else { continue };
        match key {
            b"v" => {
                let mut c = [0.0f64; 3];
                for (k, slot) in c.iter_mut().enumerate() {
                    let what = || {
                        format!(
                            "3 numbers after 'v' (coordinate {} of vertex {})",
                            ["x", "y", "z"][k],
                            positions.len() + 1
                        )
                    };
                    match toks.next() {
                        Some(t) => {
                            *slot = parse_num(t)
                                .ok_or_else(|| (MeshError::parse(what(), quote(t)), Some(ln)))?
                        }
                        None => return Err((MeshError::parse(what(), "end of line"), Some(ln))),
                    }
                }
                limits
                    .vertices(positions.len() + 1)
                    .map_err(|e| (e, Some(ln)))?;
                positions.push(DVec3::from_array(c));
                vertex_lines.push(ln);
            }
            b"f" => {
                limits.faces(faces.len() + 1).map_err(|e| (e, Some(ln)))?;
                let mut face = Vec::new();
                for t in toks {
                    let idx_tok = t.split(|&b| b == b'/').next().unwrap_or(t);
                    let idx: i64 = parse_num(idx_tok).ok_or_else(|| {
                        (
                            MeshError::parse(
                                format!(
                                    "a vertex index (v, v/vt, v//vn or v/vt/vn) in face {}",
                                    faces.len() + 1
                                ),
                                quote(t),
                            ),
                            Some(ln),
                        )
                    })?;
                    let zero_based = if idx > 0 {
                        idx - 1
                    } else if idx < 0 {
                        // Negative indices count back from the latest vertex.
                        let abs = positions.len() as i64 + idx;
                        if abs < 0 {
                            return Err((
                                MeshError::parse(
                                    format!(
                                        "a relative index within the {} vertices defined so far in face {}",
                                        positions.len(),
                                        faces.len() + 1
                                    ),
                                    quote(t),
                                ),
                                Some(ln),
                            ));
                        }
                        abs
                    } else {
                        return Err((
                            MeshError::parse(
                                format!(
                                    "a non-zero vertex index in face {} (OBJ counts from 1)",
                                    faces.len() + 1
                                ),
                                "0",
                            ),
                            Some(ln),
                        ));
                    };
                    let v = u32::try_from(zero_based).map_err(|_| {
                        (
                            MeshError::IndexOutOfRange {
                                face: faces.len(),
                                vertex: zero_based,
                                n_vertices: positions.len(),
                            },
                            Some(ln),
                        )
                    })?;
                    face.push(v);
                }
                faces.push(face);
                face_lines.push(ln);
            }
            b"vt" | b"vn" | b"vp" | b"g" | b"o" | b"s" | b"usemtl" | b"mtllib" => {}
            other => {
                let e = ignored
                    .entry(String::from_utf8_lossy(other).into_owned())
                    .or_insert((0, ln));
                e.0 += 1;
            }
        }
    }
    let warnings = ignored
        .into_iter()
        .map(|(k, (n, first))| {
            format!("ignored {n} '{k}' statement(s) (first at line {first}); only v and f are read")
        })
        .collect();
    Ok(Parsed {
        mesh: PolyMesh { positions, faces },
        vertex_lines,
        face_lines,
        warnings,
    })
}

pub(crate) fn write(w: &mut dyn Write, mesh: &PolyMesh) -> std::io::Result<()> {
    let mut s = String::with_capacity(64);
    writeln!(
        w,
        "# written by cpmesh: {} vertices, {} faces",
        mesh.positions.len(),
        mesh.faces.len()
    )?;
    for p in &mesh.positions {
        s.clear();
        s.push('v');
        for c in p.to_array() {
            s.push(' ');
            push_f64(&mut s, c);
        }
        s.push('\n');
        w.write_all(s.as_bytes())?;
    }
    for f in &mesh.faces {
        s.clear();
        s.push('f');
        for &v in f {
            s.push(' ');
            s.push_str(&(v as u64 + 1).to_string());
        }
        s.push('\n');
        w.write_all(s.as_bytes())?;
    }
    Ok(())
}
