//! Triangle meshes of two common building shapes, made in code for tests and tables:
//! a tower or vault between two edges (an open tube, an annulus) and a roof over a
//! rectangle (a hyperbolic paraboloid, a disk with four corners).

use glam::DVec3;
use std::f64::consts::TAU;

/// An open circular tube of `radius` and `height` around the z axis (z from 0 to
/// `height`): `segments` vertices around, `rings` + 1 circles, each ring turned by half a
/// segment against the last so the faces are near-equilateral when the ring spacing is
/// about √3/2 of the segment length.
pub fn open_tube(
    radius: f64,
    height: f64,
    segments: usize,
    rings: usize,
) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    assert!(
        segments >= 3 && rings >= 1,
        "a tube needs 3 segments and 1 ring"
    );
    let mut positions = Vec::with_capacity(segments * (rings + 1));
    for k in 0..=rings {
        let z = height * k as f64 / rings as f64;
        let shift = if k % 2 == 0 { 0.0 } else { 0.5 };
        for s in 0..segments {
            let a = TAU * (s as f64 + shift) / segments as f64;
            positions.push(DVec3::new(radius * a.cos(), radius * a.sin(), z));
        }
    }
    let at = |k: usize, s: usize| (k * segments + s % segments) as u32;
    let mut triangles = Vec::with_capacity(2 * segments * rings);
    for k in 0..rings {
        for s in 0..segments {
            // Outward normals (counter-clockwise seen from outside).
            if k % 2 == 0 {
                triangles.push([at(k, s), at(k, s + 1), at(k + 1, s)]);
                triangles.push([at(k, s + 1), at(k + 1, s + 1), at(k + 1, s)]);
            } else {
                triangles.push([at(k, s), at(k + 1, s + 1), at(k + 1, s)]);
                triangles.push([at(k, s), at(k, s + 1), at(k + 1, s + 1)]);
            }
        }
    }
    (positions, triangles)
}

/// A hyperbolic paraboloid roof z = rise · (x/a)(y/b) over the rectangle [−a, a] × [−b, b]
/// (so `rise` is the height of two opposite corners above the centre, and the other two
/// are as far below), as an `nx` × `ny` grid of squares split along alternating diagonals.
pub fn hypar_roof(a: f64, b: f64, rise: f64, nx: usize, ny: usize) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    assert!(nx >= 1 && ny >= 1, "a roof needs one square");
    let mut positions = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            let x = -a + 2.0 * a * i as f64 / nx as f64;
            let y = -b + 2.0 * b * j as f64 / ny as f64;
            positions.push(DVec3::new(x, y, rise * (x / a) * (y / b)));
        }
    }
    let at = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut triangles = Vec::with_capacity(2 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let [p, q, r, s] = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
            if (i + j) % 2 == 0 {
                triangles.extend([[p, q, r], [p, r, s]]);
            } else {
                triangles.extend([[p, q, s], [q, r, s]]);
            }
        }
    }
    (positions, triangles)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{MeshSurface, ReferenceSurface};

    #[test]
    fn the_tube_is_an_annulus_on_its_cylinder() {
        let (p, t) = open_tube(1.0, 3.0, 24, 10);
        assert!(
            p.iter()
                .all(|q| (q.truncate().length() - 1.0).abs() < 1e-12)
        );
        let s = MeshSurface::new(&p, &t).unwrap();
        let samples = s.coverage_samples().unwrap();
        assert_eq!(samples.interior.len(), t.len());
        assert_eq!(samples.boundary_loops.len(), 2);
        for l in &samples.boundary_loops {
            // 24 vertices and 24 midpoints, all at z = 0 or all at z = 3.
            assert_eq!(l.len(), 48);
            assert!(l.iter().all(|q| (q.z - l[0].z).abs() < 1e-12));
        }
        // Outward normals: the normal at a point of the wall points away from the axis.
        let pr = s.project(DVec3::new(2.0, 0.1, 1.5));
        assert!(pr.normal.x > 0.9, "{:?}", pr.normal);
    }

    #[test]
    fn the_roof_is_a_disk_with_four_corners_on_its_hypar() {
        let (p, t) = hypar_roof(10.0, 6.0, 2.0, 20, 12);
        assert!(
            p.iter()
                .all(|q| (q.z - 2.0 * q.x * q.y / 60.0).abs() < 1e-12)
        );
        let s = MeshSurface::new(&p, &t).unwrap();
        assert_eq!(s.coverage_samples().unwrap().boundary_loops.len(), 1);
        assert_eq!(s.boundary_corners(60f64.to_radians()).len(), 4);
    }
}
