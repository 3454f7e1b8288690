//! Repairs of input defects that a remesher would remove anyway, so that such a mesh can
//! be read for remeshing instead of being refused.

use crate::PolyMesh;
use crate::validate::degenerate_face;
use std::collections::HashMap;

/// Whether triangle `t` has zero area (the test [`crate::validate`] refuses it by).
fn degenerate(mesh: &PolyMesh, t: [u32; 3]) -> bool {
    degenerate_face(&mesh.positions, &t).is_some()
}

/// Flips the longest edge of every zero-area triangle whose three vertices are distinct
/// and collinear (scans and CAD exports have a few: a vertex lies on the edge between the
/// other two). The quad it forms with its neighbour across that edge, both split by the
/// other diagonal, gives two faces of non-zero area with the same union, so the surface
/// is unchanged. A degenerate face is left as it is (for [`crate::validate`] to report)
/// when its longest edge is on the boundary, its neighbour is not a triangle, the other
/// diagonal is an edge already, or a new face would be degenerate too. Faces with an
/// index out of range or a repeated vertex are left alone too. Returns the indices of the
/// faces that were flipped (each with its neighbour).
pub fn flip_degenerate_triangles(mesh: &mut PolyMesh) -> Vec<usize> {
    let n = mesh.positions.len();
    let valid = |f: &[u32]| {
        f.len() == 3
            && f.iter().all(|&v| (v as usize) < n)
            && f[0] != f[1]
            && f[1] != f[2]
            && f[0] != f[2]
            && f.iter().all(|&v| mesh.positions[v as usize].is_finite())
    };
    let candidates: Vec<usize> = (0..mesh.faces.len())
        .filter(|&fi| {
            let f = &mesh.faces[fi];
            valid(f) && degenerate(mesh, [f[0], f[1], f[2]])
        })
        .collect();
    if candidates.is_empty() {
        return Vec::new();
    }
    // Directed edge → the face holding it, over the triangles only.
    let mut face_of: HashMap<(u32, u32), usize> = HashMap::new();
    for (fi, f) in mesh.faces.iter().enumerate() {
        if valid(f) {
            for k in 0..3 {
                face_of.insert((f[k], f[(k + 1) % 3]), fi);
            }
        }
    }
    let mut flipped = Vec::new();
    for fi in candidates {
        let f = &mesh.faces[fi];
        let t = [f[0], f[1], f[2]];
        if !degenerate(mesh, t) {
            continue; // Already mended by an earlier flip of its neighbour.
        }
        // The longest edge a → b, opposite c.
        let k = (0..3)
            .max_by(|&i, &j| {
                let len = |k: usize| {
                    mesh.positions[t[k] as usize].distance(mesh.positions[t[(k + 1) % 3] as usize])
                };
                len(i).total_cmp(&len(j))
            })
            .expect("three edges");
        let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
        let Some(&gj) = face_of.get(&(b, a)) else {
            continue;
        };
        let g = &mesh.faces[gj];
        let Some(d) = g.iter().copied().find(|&v| v != a && v != b) else {
            continue;
        };
        if d == c || face_of.contains_key(&(c, d)) || face_of.contains_key(&(d, c)) {
            continue;
        }
        // The quad a → d → b → c, split by c–d.
        let (f_new, g_new) = ([a, d, c], [d, b, c]);
        if degenerate(mesh, f_new) || degenerate(mesh, g_new) {
            continue;
        }
        for (x, y) in [(a, b), (b, c), (c, a), (b, a), (a, d), (d, b)] {
            face_of.remove(&(x, y));
        }
        for (face, tri) in [(fi, f_new), (gj, g_new)] {
            for k in 0..3 {
                face_of.insert((tri[k], tri[(k + 1) % 3]), face);
            }
            mesh.faces[face] = tri.to_vec();
        }
        flipped.push(fi);
    }
    flipped
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::vector_area;
    use glam::DVec3;

    #[test]
    fn a_cap_is_flipped_and_the_surface_kept() {
        // A unit square split at its diagonal, with the midpoint of the diagonal as a
        // vertex of a zero-area face (0, m, 2) beside the two halves.
        //   3 ---- 2
        //   |    / |
        //   |  m   |
        //   | /    |
        //   0 ---- 1
        let positions = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.5, 0.5, 0.0),
        ];
        let faces = vec![vec![0, 1, 4], vec![1, 2, 4], vec![0, 4, 2], vec![0, 2, 3]];
        let mut mesh = PolyMesh { positions, faces };
        assert!(crate::validate(&mesh).is_err());
        let area =
            |m: &PolyMesh| -> f64 { m.faces.iter().map(|f| vector_area(&m.positions, f).z).sum() };
        let before = area(&mesh);
        assert_eq!(flip_degenerate_triangles(&mut mesh), vec![2]);
        crate::validate(&mesh).expect("no degenerate face is left, the mesh stays manifold");
        assert!((area(&mesh) - before).abs() < 1e-15);
        assert!((before - 1.0).abs() < 1e-15);
        // Every face keeps the orientation of the square (normal +z).
        assert!(
            mesh.faces
                .iter()
                .all(|f| vector_area(&mesh.positions, f).z > 0.0)
        );
    }

    #[test]
    fn a_degenerate_face_on_the_boundary_is_left_for_validation() {
        // The zero-area face's longest edge (0, 1) is a boundary edge: nothing to flip.
        let positions = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.5, 0.0, 0.0),
            DVec3::new(0.5, 1.0, 0.0),
        ];
        let faces = vec![vec![0, 2, 1], vec![0, 3, 2], vec![2, 3, 1]];
        let mut mesh = PolyMesh { positions, faces };
        assert!(flip_degenerate_triangles(&mut mesh).is_empty());
        assert!(crate::validate(&mesh).is_err());
    }
}
