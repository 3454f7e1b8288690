//! Mesh validation: the checks every mesh entering the pipeline must pass.

use crate::topology::{Faces, Loc, build_core};
use crate::{MeshError, PolyMesh};
use glam::DVec3;

/// A face whose area is at most this times its longest edge squared counts as degenerate.
///
/// Relative, so the test is independent of units and scale. `2 * area / longest` is the
/// face's smallest height, so this bound says "height below ~2e-14 of the size": that is
/// within a few hundred ulps (f64 epsilon is 2.2e-16) of rounding noise of the
/// coordinates themselves, where the face normal (and any circle packing quantity built on
/// it) is numerically undefined. Thin but genuine slivers (height 1e-10 of the size) pass.
pub const DEGENERATE_AREA_TOLERANCE: f64 = 1e-14;

/// A mesh with a face whose smallest angle is below this (degrees) is degenerate as a
/// CP mesh or as a start for one: the face's incircle is under 1 % of it, and its
/// spheres and beams are not buildable. The CP solver's result check and the remesher's
/// fallback both use it.
pub const DEGENERATE_ANGLE_DEG: f64 = 1.0;

/// Vector area (half the Newell normal) of a planar or non-planar polygon.
pub(crate) fn vector_area(positions: &[DVec3], face: &[u32]) -> DVec3 {
    // Newell's formula around the first vertex: exact for triangles and stable for
    // polygons because it works with differences, not absolute coordinates.
    let p0 = positions[face[0] as usize];
    let mut n = DVec3::ZERO;
    for k in 1..face.len() - 1 {
        let a = positions[face[k] as usize] - p0;
        let b = positions[face[k + 1] as usize] - p0;
        n += a.cross(b);
    }
    0.5 * n
}

/// The length of `v` without overflow in its squares: |v| = m·|v/m| with m its largest
/// component (a face at 1e78 has a normal of 1e156, whose squares overflow).
fn robust_length(v: DVec3) -> f64 {
    let m = v.abs().max_element();
    if m > 0.0 && m.is_finite() {
        m * (v / m).length()
    } else {
        v.length()
    }
}

/// The face's area and longest edge.
fn face_size(positions: &[DVec3], face: &[u32]) -> (f64, f64) {
    let area = robust_length(vector_area(positions, face));
    let longest = (0..face.len())
        .map(|k| {
            positions[face[k] as usize].distance(positions[face[(k + 1) % face.len()] as usize])
        })
        .fold(0.0, f64::max);
    (area, longest)
}

/// Whether the face's size is beyond f64: its area or longest edge squared overflowed
/// (to infinity, or to NaN from infinity minus infinity in the cross product), so the
/// degeneracy test would compare meaningless numbers (1e300 coordinates: inf <= inf).
fn overflows(area: f64, longest: f64) -> bool {
    !(area.is_finite() && (longest * longest).is_finite())
}

/// `Some((area, longest edge))` when the face's area is at most
/// [`DEGENERATE_AREA_TOLERANCE`] times its longest edge squared (never for a face whose
/// size overflows: that is [`MeshError::CoordinatesTooLarge`]).
pub(crate) fn degenerate_face(positions: &[DVec3], face: &[u32]) -> Option<(f64, f64)> {
    let (area, longest) = face_size(positions, face);
    (!overflows(area, longest) && area <= DEGENERATE_AREA_TOLERANCE * longest * longest)
        .then_some((area, longest))
}

/// Checks a polygon mesh and returns warnings for things that are not fatal.
///
/// Errors, in this order: vertex count beyond `u32`, non-finite coordinate, face with
/// fewer than 3 vertices, index out of range, repeated vertex within a face, degenerate
/// (zero-area) face, non-manifold edge, inconsistent orientation, non-manifold vertex.
/// Warnings: unreferenced vertices (which [`drop_unreferenced`] removes, and
/// [`crate::read_mesh`] removes automatically).
pub fn validate(mesh: &PolyMesh) -> Result<Vec<String>, MeshError> {
    validate_located(mesh).map_err(|(e, _)| e)
}

pub(crate) fn validate_located(mesh: &PolyMesh) -> Result<Vec<String>, (MeshError, Loc)> {
    let n = mesh.positions.len();
    if n > u32::MAX as usize {
        return Err((MeshError::TooManyVertices { n }, Loc::Vertex(0)));
    }
    for (v, p) in mesh.positions.iter().enumerate() {
        if !p.is_finite() {
            return Err((
                MeshError::NonFinite {
                    vertex: v,
                    x: p.x,
                    y: p.y,
                    z: p.z,
                },
                Loc::Vertex(v),
            ));
        }
    }
    let mut offsets = Vec::with_capacity(mesh.faces.len() + 1);
    let mut corners = Vec::new();
    offsets.push(0);
    for f in &mesh.faces {
        corners.extend_from_slice(f);
        offsets.push(corners.len());
    }
    // Index, size and repetition checks come from the connectivity pass; geometry needs
    // valid indices, so run the cheap per-face part of it first.
    for (fi, face) in mesh.faces.iter().enumerate() {
        if face.len() < 3 {
            return Err((
                MeshError::TooFewVertices {
                    face: fi,
                    n: face.len(),
                },
                Loc::Face(fi),
            ));
        }
        for (k, &v) in face.iter().enumerate() {
            if v as usize >= n {
                return Err((
                    MeshError::IndexOutOfRange {
                        face: fi,
                        vertex: v as i64,
                        n_vertices: n,
                    },
                    Loc::Face(fi),
                ));
            }
            if face[..k].contains(&v) {
                return Err((
                    MeshError::RepeatedVertex {
                        face: fi,
                        vertex: v,
                    },
                    Loc::Face(fi),
                ));
            }
        }
        let (area, longest) = face_size(&mesh.positions, face);
        if overflows(area, longest) {
            return Err((
                MeshError::CoordinatesTooLarge {
                    face: fi,
                    longest_edge: longest,
                },
                Loc::Face(fi),
            ));
        }
        if let Some((area, longest)) = degenerate_face(&mesh.positions, face) {
            return Err((
                MeshError::DegenerateFace {
                    face: fi,
                    area,
                    longest_edge: longest,
                },
                Loc::Face(fi),
            ));
        }
    }
    build_core(
        n,
        Faces {
            corners: &corners,
            offsets: Some(&offsets),
        },
    )
    .map_err(|(e, loc)| (duplicate_faces(mesh, &e).unwrap_or(e), loc))?;

    let mut warnings = Vec::new();
    let unref = unreferenced(mesh);
    if !unref.is_empty() {
        warnings.push(unreferenced_warning(&unref, false));
    }
    Ok(warnings)
}

/// The same two faces listed twice make the connectivity pass see an edge used twice
/// in one direction (or by three faces); name the duplicate instead, the fix is to
/// delete one of them, not to flip one.
fn duplicate_faces(mesh: &PolyMesh, e: &MeshError) -> Option<MeshError> {
    let faces: Vec<u32> = match e {
        MeshError::InconsistentOrientation { faces, .. } => faces.to_vec(),
        MeshError::NonManifoldEdge { faces, .. } => faces.clone(),
        _ => return None,
    };
    let sorted = |f: u32| {
        let mut v = mesh.faces.get(f as usize)?.clone();
        v.sort_unstable();
        Some(v)
    };
    for (i, &a) in faces.iter().enumerate() {
        for &b in &faces[i + 1..] {
            if let (Some(va), Some(vb)) = (sorted(a), sorted(b))
                && va == vb
            {
                let (a, b) = (a.min(b), a.max(b));
                return Some(MeshError::DuplicateFace {
                    faces: [a, b],
                    vertices: mesh.faces[a as usize].clone(),
                });
            }
        }
    }
    None
}

fn unreferenced(mesh: &PolyMesh) -> Vec<u32> {
    let mut used = vec![false; mesh.positions.len()];
    for f in &mesh.faces {
        for &v in f {
            if let Some(u) = used.get_mut(v as usize) {
                *u = true;
            }
        }
    }
    (0..mesh.positions.len() as u32)
        .filter(|&v| !used[v as usize])
        .collect()
}

pub(crate) fn unreferenced_warning(ids: &[u32], dropped: bool) -> String {
    format!(
        "{} unreferenced vertices (used by no face){}: {}",
        ids.len(),
        if dropped {
            " dropped"
        } else {
            ", to be dropped"
        },
        first_few(ids.iter().map(u32::to_string))
    )
}

/// The first 8 items joined by ", ", and ", ..." when there are more: how a warning
/// names the elements it is about.
pub(crate) fn first_few(items: impl Iterator<Item = String>) -> String {
    const SHOWN: usize = 8;
    let mut items = items.peekable();
    let mut shown: Vec<String> = Vec::with_capacity(SHOWN);
    while shown.len() < SHOWN
        && let Some(item) = items.next()
    {
        shown.push(item);
    }
    let more = if items.peek().is_some() { ", ..." } else { "" };
    format!("{}{more}", shown.join(", "))
}

/// Removes vertices used by no face, renumbering faces; returns the original indices of
/// the removed vertices (ascending).
pub fn drop_unreferenced(mesh: &mut PolyMesh) -> Vec<u32> {
    let dropped = unreferenced(mesh);
    if dropped.is_empty() {
        return dropped;
    }
    let mut new_id = vec![u32::MAX; mesh.positions.len()];
    let mut kept = Vec::with_capacity(mesh.positions.len() - dropped.len());
    let mut d = dropped.iter().peekable();
    for (v, p) in mesh.positions.iter().enumerate() {
        if d.peek() == Some(&&(v as u32)) {
            d.next();
        } else {
            new_id[v] = kept.len() as u32;
            kept.push(*p);
        }
    }
    mesh.positions = kept;
    for f in &mut mesh.faces {
        for v in f.iter_mut() {
            *v = new_id[*v as usize];
        }
    }
    dropped
}
