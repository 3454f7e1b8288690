//! Panels of a CP mesh: each triangle flattened exactly, with its incircle and node axis.

use std::fmt::Write as _;

use cpmesh_cp::CpMesh;
use glam::DVec3;

use crate::{FabError, FlatPart, PartSet};

/// Flattens a 3D triangle into the plane by an isometry: `a` goes to the origin, `b`
/// onto the +x axis, `c` into the upper half plane. The 2D triangle is
/// counter-clockwise seen from the side the normal `(b − a) × (c − a)` points to.
///
/// `y` is taken from the cross product rather than from `|c − a|² − x²`, so no
/// cancellation: edge lengths agree to rounding (about 1e-16 relative).
pub fn flatten_triangle(a: DVec3, b: DVec3, c: DVec3) -> [[f64; 2]; 3] {
    let ab = b - a;
    let ac = c - a;
    let l = ab.length();
    let e1 = ab / l;
    let x = ac.dot(e1);
    let y = ab.cross(ac).length() / l;
    [[0.0, 0.0], [l, 0.0], [x, y]]
}

/// In-plane 2D coordinates of a point `p` of the triangle's plane, in the frame of
/// [`flatten_triangle`].
fn flatten_point(a: DVec3, b: DVec3, c: DVec3, p: DVec3) -> [f64; 2] {
    let e1 = (b - a).normalize();
    let n = (b - a).cross(c - a);
    let e2 = n.cross(e1).normalize();
    let d = p - a;
    [d.dot(e1), d.dot(e2)]
}

/// Options of [`panels_from_cp`].
#[derive(Debug, Clone, PartialEq)]
pub struct PanelOptions {
    /// Each outline is offset inward by this distance (model units), e.g. half a
    /// joint width. The engraved circle shrinks with it (same centre), so it keeps
    /// touching the cut edges. Must be smaller than every incircle radius.
    pub gap: f64,
    /// Prefix of the part ids (`P` gives `P001` … `P600` for 600 faces; see [`crate::id`]).
    pub id_prefix: String,
}

impl Default for PanelOptions {
    fn default() -> Self {
        Self {
            gap: 0.0,
            id_prefix: "P".into(),
        }
    }
}

/// The id of face `face` (0-based) of `faces`: the [`crate::id`] convention with
/// the given prefix (1-based, padded to the digits of `faces`).
pub fn panel_id(prefix: &str, face: usize, faces: usize) -> String {
    crate::id::IdFormat::with_prefix(prefix, faces).id(face)
}

/// Relative edge-length error of a flattened triangle against its 3D original.
pub fn flattening_error(tri3: [DVec3; 3], tri2: &[[f64; 2]]) -> f64 {
    (0..3)
        .map(|i| {
            let j = (i + 1) % 3;
            let l3 = (tri3[j] - tri3[i]).length();
            let d = [tri2[j][0] - tri2[i][0], tri2[j][1] - tri2[i][1]];
            let l2 = (d[0] * d[0] + d[1] * d[1]).sqrt();
            ((l2 - l3) / l3).abs()
        })
        .fold(0.0, f64::max)
}

/// One flat panel per CP triangle, in face order, ids `P001`, ...: the flattened
/// triangle (offset inward by `gap`), the flattened incircle engraved, and a drill
/// mark at the node axis point (the incircle centre).
pub fn panels_from_cp(cp: &CpMesh, options: &PanelOptions) -> Result<PartSet, FabError> {
    if !(options.gap.is_finite() && options.gap >= 0.0) {
        return Err(FabError::InvalidOption(format!(
            "panel gap must be a finite number >= 0, got {}",
            options.gap
        )));
    }
    if cp.geometry.incircles.len() != cp.triangles.len() {
        return Err(FabError::InvalidInput(format!(
            "CP mesh has {} triangles but {} incircles",
            cp.triangles.len(),
            cp.geometry.incircles.len()
        )));
    }
    let n = cp.triangles.len();
    let mut parts = Vec::with_capacity(n);
    for (f, (tri, inc)) in cp.triangles.iter().zip(&cp.geometry.incircles).enumerate() {
        let id = panel_id(&options.id_prefix, f, n);
        let corner = |k: usize| -> Result<DVec3, FabError> {
            cp.positions.get(tri[k] as usize).copied().ok_or_else(|| {
                FabError::InvalidInput(format!("face {f} uses missing vertex {}", tri[k]))
            })
        };
        let (a, b, c) = (corner(0)?, corner(1)?, corner(2)?);
        if (b - a).cross(c - a).length() <= 0.0 || !(a + b + c).is_finite() {
            return Err(FabError::InvalidInput(format!(
                "face {f} ({id}) is degenerate"
            )));
        }
        let flat = flatten_triangle(a, b, c);
        let centre = flatten_point(a, b, c, inc.centre);
        let mut outline = flat.to_vec();
        let mut radius = inc.radius;
        if options.gap > 0.0 {
            if options.gap >= inc.radius {
                return Err(FabError::InvalidOption(format!(
                    "panel gap {} is not smaller than the incircle radius {} of {id}",
                    options.gap, inc.radius
                )));
            }
            // Offsetting a triangle's edges inward by d is the homothety about its
            // incentre with ratio (r − d)/r.
            let k = (inc.radius - options.gap) / inc.radius;
            for p in &mut outline {
                *p = [
                    centre[0] + k * (p[0] - centre[0]),
                    centre[1] + k * (p[1] - centre[1]),
                ];
            }
            radius -= options.gap;
        }
        parts.push(FlatPart {
            id,
            kind: "panel".into(),
            outline,
            engrave_circles: vec![(centre, radius)],
            engrave_lines: Vec::new(),
            drill_marks: vec![centre],
            flatness_error: flattening_error([a, b, c], &flat),
            arcs: Vec::new(),
        });
    }
    Ok(PartSet { parts })
}

/// The 3D panels as OBJ text: the mesh vertices, then one group per part id with
/// its face, so a part can be found on the model by its label.
pub fn panels_obj(cp: &CpMesh, parts: &PartSet) -> Result<String, FabError> {
    if parts.parts.len() != cp.triangles.len() {
        return Err(FabError::InvalidInput(format!(
            "{} parts for {} triangles",
            parts.parts.len(),
            cp.triangles.len()
        )));
    }
    let mut s = String::new();
    let _ = writeln!(s, "# cpmesh panels: one group per part id");
    for p in &cp.positions {
        let _ = writeln!(s, "v {} {} {}", fmt17(p.x), fmt17(p.y), fmt17(p.z));
    }
    for (tri, part) in cp.triangles.iter().zip(&parts.parts) {
        let _ = writeln!(s, "g {}", part.id);
        let _ = writeln!(s, "f {} {} {}", tri[0] + 1, tri[1] + 1, tri[2] + 1);
    }
    Ok(s)
}

/// The 3D panels as DXF: each panel a 3DFACE on layer PANELS and its part id as a
/// TEXT on layer ID at the incircle centre, in the panel's plane (read from the side
/// its normal `(b − a) × (c − a)` points to), along its longest edge like the sheet
/// label, a quarter of the inradius high (so `P001` fits inside the incircle).
/// Coordinates in `model` units are drawn in `export` units.
pub fn panels_dxf3d(
    cp: &CpMesh,
    parts: &PartSet,
    model: cpmesh_export::Units,
    export: cpmesh_export::Units,
) -> Result<Vec<u8>, FabError> {
    if parts.parts.len() != cp.triangles.len() || cp.geometry.incircles.len() != cp.triangles.len()
    {
        return Err(FabError::InvalidInput(format!(
            "{} parts and {} incircles for {} triangles",
            parts.parts.len(),
            cp.geometry.incircles.len(),
            cp.triangles.len()
        )));
    }
    let a3 = |p: DVec3| [p.x, p.y, p.z];
    let mut d = cpmesh_export::Dxf3dWriter::converting(model, export);
    d.set_layer_colour("PANELS", 1);
    d.set_layer_colour("ID", 3);
    for ((tri, part), inc) in cp
        .triangles
        .iter()
        .zip(&parts.parts)
        .zip(&cp.geometry.incircles)
    {
        let c = tri.map(|i| cp.positions[i as usize]);
        d.face3d("PANELS", &c.map(a3));
        let longest = (0..3)
            .map(|k| c[(k + 1) % 3] - c[k])
            .fold(DVec3::ZERO, |b, e| {
                if e.length() > b.length() * (1.0 + 1e-12) {
                    e
                } else {
                    b
                }
            });
        let normal = (c[1] - c[0]).cross(c[2] - c[0]);
        d.text3d(
            "ID",
            a3(inc.centre),
            a3(normal),
            a3(longest),
            0.25 * inc.radius,
            &part.id,
        );
    }
    Ok(d.to_bytes()?)
}

/// Shortest text that reads back to the same f64 (Rust's `Display` is round-trip exact).
fn fmt17(v: f64) -> String {
    if v == 0.0 { "0".into() } else { format!("{v}") }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_zero_padded_and_grow_with_the_count() {
        assert_eq!(panel_id("P", 0, 600), "P001");
        assert_eq!(panel_id("P", 599, 600), "P600");
        assert_eq!(panel_id("P", 0, 123_456), "P000001");
    }
}
