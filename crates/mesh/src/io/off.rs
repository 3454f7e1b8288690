//! Object File Format (OFF), text form: header, counts, one vertex per line, one face per
//! line. Extra columns (colours, normals of COFF/NOFF) are skipped.

use super::{ParseError, Parsed, Tokens, push_f64, quote};
use crate::{MeshError, PolyMesh};
use glam::DVec3;
use std::io::Write;

pub(crate) fn read(data: &[u8], limits: &super::ReadLimits) -> Result<Parsed, ParseError> {
    let mut t = Tokens::new(data, 1, Some(b'#'));
    let Some((first, first_line)) = t.next_token() else {
        return Err((
            MeshError::parse("an 'OFF' header", "an empty file"),
            Some(1),
        ));
    };
    let mut warnings = Vec::new();
    let header = String::from_utf8_lossy(first).to_ascii_uppercase();
    let counts_first: Option<usize>;
    if let Some(prefix) = header.strip_suffix("OFF") {
        // ST, C, N prefixes add per-vertex columns we skip; 4 and n change the dimension.
        if prefix.contains('4') || first.starts_with(b"n") {
            return Err((
                MeshError::parse("a 3D OFF header (OFF, COFF, NOFF, STOFF...)", quote(first)),
                Some(first_line),
            ));
        }
        counts_first = None;
    } else if let Ok(n) = String::from_utf8_lossy(first).parse::<usize>() {
        // The header is optional in the spec; some writers leave it out.
        warnings.push("no 'OFF' header line; reading the counts directly".to_string());
        counts_first = Some(n);
    } else {
        return Err((
            MeshError::parse("an 'OFF' header", quote(first)),
            Some(first_line),
        ));
    }
    let nv = match counts_first {
        Some(n) => n,
        None => {
            if let Some((tok, line)) = peek_binary(&mut t) {
                return Err((
                    MeshError::parse("text OFF (binary OFF is not supported)", quote(tok)),
                    Some(line),
                ));
            }
            t.number::<usize>("the vertex count after the OFF header")?
                .0
        }
    };
    let (nf, count_line) = t.number::<usize>("the face count after the vertex count")?;
    // The announced counts, before anything is allocated or read for them.
    limits
        .vertices(nv)
        .and_then(|_| limits.faces(nf))
        .map_err(|e| (e, Some(count_line)))?;
    let (_ne, _) = t.number::<usize>("the edge count after the face count")?;
    t.skip_line();

    let mut positions = Vec::with_capacity(nv.min(1 << 24));
    let mut vertex_lines = Vec::with_capacity(nv.min(1 << 24));
    for i in 0..nv {
        let mut c = [0.0; 3];
        let mut line = 0;
        for (k, slot) in c.iter_mut().enumerate() {
            let what = format!(
                "coordinate {} of vertex {i} ({nv} vertices announced)",
                ["x", "y", "z"][k]
            );
            let (x, l) = t.number::<f64>(&what)?;
            *slot = x;
            line = l;
        }
        t.skip_line();
        positions.push(DVec3::from_array(c));
        vertex_lines.push(line);
    }
    let mut faces = Vec::with_capacity(nf.min(1 << 24));
    let mut face_lines = Vec::with_capacity(nf.min(1 << 24));
    for f in 0..nf {
        let (n, line) = t.number::<usize>(&format!(
            "the vertex count of face {f} ({nf} faces announced)"
        ))?;
        let mut face = Vec::with_capacity(n.min(64));
        for k in 0..n {
            let (v, l) =
                t.number::<i64>(&format!("vertex index {k} of face {f} ({n} announced)"))?;
            if l != line {
                return Err((
                    MeshError::parse(
                        format!("{n} vertex indices of face {f} on one line"),
                        "a line break",
                    ),
                    Some(l),
                ));
            }
            let v = u32::try_from(v).map_err(|_| {
                (
                    MeshError::IndexOutOfRange {
                        face: f,
                        vertex: v,
                        n_vertices: nv,
                    },
                    Some(line),
                )
            })?;
            face.push(v);
        }
        t.skip_line();
        faces.push(face);
        face_lines.push(line);
    }
    if let Some((tok, line)) = t.next_token() {
        warnings.push(format!(
            "ignored data after the {nf} announced faces (line {line}: {})",
            quote(tok)
        ));
    }
    Ok(Parsed {
        mesh: PolyMesh { positions, faces },
        vertex_lines,
        face_lines,
        warnings,
    })
}

fn peek_binary<'a>(t: &mut Tokens<'a>) -> Option<(&'a [u8], usize)> {
    let mut probe = *t;
    match probe.next_token() {
        Some((tok, line)) if tok.eq_ignore_ascii_case(b"BINARY") => Some((tok, line)),
        _ => None,
    }
}

pub(crate) fn write(w: &mut dyn Write, mesh: &PolyMesh) -> std::io::Result<()> {
    writeln!(w, "OFF\n{} {} 0", mesh.positions.len(), mesh.faces.len())?;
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
    Ok(())
}
