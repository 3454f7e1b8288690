//! The OBJ files the stages write, read back with their groups and polylines.
//!
//! The stages' OBJ files name each part by a group (`g P001`) and draw panels and
//! plates as faces (`f`), node axes, incircles and ornaments as polylines (`l`). The
//! mesh crate's OBJ reader keeps only the surface (`v`, `f`), so this reader keeps the
//! rest: groups become parts, faces are split into triangles (fans, the stages' faces
//! are convex), polylines into segments.

use crate::ReportError;

/// One group of an OBJ file: a part, named by its id.
#[derive(Clone, Debug, Default)]
pub struct ObjGroup {
    pub name: String,
    /// Vertex indices (0-based, into [`ObjFile::positions`]), three per triangle.
    pub triangles: Vec<u32>,
    /// Vertex indices, two per segment.
    pub segments: Vec<u32>,
}

/// An OBJ file: its vertices and its groups in file order.
#[derive(Clone, Debug, Default)]
pub struct ObjFile {
    pub positions: Vec<[f64; 3]>,
    /// Geometry before the first `g`/`o` line is the group with an empty name.
    pub groups: Vec<ObjGroup>,
}

/// Read an OBJ file's text; `file` names it in errors.
pub fn parse(file: &str, text: &str) -> Result<ObjFile, ReportError> {
    let mut obj = ObjFile::default();
    let mut current: Option<usize> = None;
    for (ln, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("");
        let mut toks = line.split_ascii_whitespace();
        let Some(key) = toks.next() else { continue };
        let err = |message: String| ReportError::Obj {
            file: file.to_string(),
            line: ln + 1,
            message,
        };
        match key {
            "v" => {
                let mut p = [0.0; 3];
                for (k, c) in p.iter_mut().enumerate() {
                    let t = toks.next().ok_or_else(|| {
                        err(format!("expected 3 coordinates after `v`, found {k}"))
                    })?;
                    *c = t
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| err(format!("expected a finite number, found `{t}`")))?;
                }
                obj.positions.push(p);
            }
            "g" | "o" => {
                let name = toks.collect::<Vec<_>>().join(" ");
                obj.groups.push(ObjGroup {
                    name,
                    ..ObjGroup::default()
                });
                current = Some(obj.groups.len() - 1);
            }
            "f" | "l" => {
                let count = obj.positions.len();
                let idx: Vec<u32> = toks
                    .map(|t| vertex_index(t, count).ok_or_else(|| {
                        err(format!(
                            "expected a vertex index between 1 and {count} (or a relative one), found `{t}`"
                        ))
                    }))
                    .collect::<Result<_, _>>()?;
                let need = if key == "f" { 3 } else { 2 };
                if idx.len() < need {
                    return Err(err(format!(
                        "`{key}` needs at least {need} vertices, found {}",
                        idx.len()
                    )));
                }
                let g = match current {
                    Some(g) => g,
                    None => {
                        obj.groups.push(ObjGroup::default());
                        let g = obj.groups.len() - 1;
                        current = Some(g);
                        g
                    }
                };
                let group = &mut obj.groups[g];
                if key == "f" {
                    for k in 1..idx.len() - 1 {
                        group.triangles.extend([idx[0], idx[k], idx[k + 1]]);
                    }
                } else {
                    for w in idx.windows(2) {
                        group.segments.extend([w[0], w[1]]);
                    }
                }
            }
            _ => {}
        }
    }
    Ok(obj)
}

/// `7`, `7/1`, `7//3` or `-1` (relative) as a 0-based index below `count`.
fn vertex_index(tok: &str, count: usize) -> Option<u32> {
    let i: i64 = tok.split('/').next()?.parse().ok()?;
    let zero_based = if i > 0 { i - 1 } else { count as i64 + i };
    (0..count as i64)
        .contains(&zero_based)
        .then(|| u32::try_from(zero_based).ok())
        .flatten()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_faces_and_polylines_are_kept() {
        let text =
            "# two parts\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\ng A1\nf 1 2 3 4\ng N1\nl 1 3 -1\n";
        let obj = parse("t.obj", text).unwrap();
        assert_eq!(obj.positions.len(), 4);
        assert_eq!(obj.groups.len(), 2);
        assert_eq!(obj.groups[0].name, "A1");
        // A quad is two triangles of a fan from its first corner.
        assert_eq!(obj.groups[0].triangles, vec![0, 1, 2, 0, 2, 3]);
        assert_eq!(obj.groups[1].name, "N1");
        // A polyline of three vertices is two segments; -1 is the latest vertex.
        assert_eq!(obj.groups[1].segments, vec![0, 2, 2, 3]);
    }

    #[test]
    fn ungrouped_geometry_is_one_unnamed_group() {
        let obj = parse("m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1 2//2 3\n").unwrap();
        assert_eq!(obj.groups.len(), 1);
        assert_eq!(obj.groups[0].name, "");
        assert_eq!(obj.groups[0].triangles, vec![0, 1, 2]);
    }

    #[test]
    fn bad_lines_name_file_line_and_what_was_expected() {
        let e = parse("bad.obj", "v 0 0 0\nv 1 0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bad.obj:2") && e.contains("3 coordinates"),
            "{e}"
        );
        let e = parse("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bad.obj:4") && e.contains("between 1 and 3") && e.contains("`9`"),
            "{e}"
        );
        let e = parse("bad.obj", "v 0 0 nan\n").unwrap_err().to_string();
        assert!(e.contains("finite number"), "{e}");
    }
}
