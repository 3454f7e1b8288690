//! Mesh generators for tests and demos: pure connectivity plus 2D parameters (the caller
//! maps `(u, v)` onto a surface), and three closed surfaces.
//!
//! Grid vertex `(i, j)`, `0 <= i <= nu`, `0 <= j <= nv`, has index `j * (nu + 1) + i` and
//! parameter `(i / nu, j / nv)`; triangles are counter-clockwise in the `(u, v)` plane.

use crate::TriMesh;
use glam::{DVec2, DVec3};
use std::collections::HashMap;

/// How the quads of a grid are split into triangles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GridPattern {
    /// Every quad split by the same diagonal, from `(i, j)` to `(i+1, j+1)`: a 6-regular
    /// lattice (every interior vertex has valence 6). The triangles are right isosceles in
    /// the unit square; for equilateral triangles map grid point `(i, j)` to
    /// `(i - j/2, j * sqrt(3)/2)` in cell units, i.e. shift each row by half a cell
    /// against the previous one and space rows `sqrt(3)/2` of a cell apart.
    Regular,
    /// The diagonal alternates like a checkerboard: interior vertices have valence 4 and 8
    /// alternately (Fig. 10 of the paper).
    AlternatingDiagonals,
}

/// A `nu x nv`-cell grid on `[0, 1]^2`: `(nu + 1) * (nv + 1)` vertices, `2 * nu * nv`
/// triangles, one boundary loop. Panics if `nu` or `nv` is 0.
pub fn grid(nu: usize, nv: usize, pattern: GridPattern) -> (Vec<DVec2>, Vec<[u32; 3]>) {
    assert!(
        nu > 0 && nv > 0,
        "grid needs at least one cell each way, got {nu} x {nv}"
    );
    let id = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    let mut params = Vec::with_capacity((nu + 1) * (nv + 1));
    for j in 0..=nv {
        for i in 0..=nu {
            params.push(DVec2::new(i as f64 / nu as f64, j as f64 / nv as f64));
        }
    }
    let mut tris = Vec::with_capacity(2 * nu * nv);
    for j in 0..nv {
        for i in 0..nu {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            let main_diagonal = match pattern {
                GridPattern::Regular => true,
                GridPattern::AlternatingDiagonals => (i + j) % 2 == 0,
            };
            if main_diagonal {
                tris.push([a, b, c]);
                tris.push([a, c, d]);
            } else {
                tris.push([a, b, d]);
                tris.push([b, c, d]);
            }
        }
    }
    (params, tris)
}

/// A `nu x nv`-cell quad grid on `[0, 1]^2`: the vertices of [`grid`] (same numbering
/// and parameters) and one counter-clockwise quad `(i, j), (i+1, j), (i+1, j+1), (i, j+1)`
/// per cell, `nu * nv` quads. Panics if `nu` or `nv` is 0.
pub fn quad_grid(nu: usize, nv: usize) -> (Vec<DVec2>, Vec<[u32; 4]>) {
    assert!(
        nu > 0 && nv > 0,
        "quad_grid needs at least one cell each way, got {nu} x {nv}"
    );
    let (params, _) = grid(nu, nv, GridPattern::Regular);
    let id = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    let mut quads = Vec::with_capacity(nu * nv);
    for j in 0..nv {
        for i in 0..nu {
            quads.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (params, quads)
}

// splitmix64: stable across platforms and versions, so a seed always gives the same mesh.
use cpmesh_rng::SplitMix64;

/// Smallest angle allowed in a triangle made by a flip (radians; 15 degrees). The flips
/// of right isosceles grid triangles produce triangles down to about 18.4 degrees (the
/// 1x2 parallelogram), so this admits them and forbids slivers.
const MIN_FLIP_ANGLE: f64 = 15.0 * std::f64::consts::PI / 180.0;

fn min_angle(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    let ang = |p: DVec2, q: DVec2, r: DVec2| (q - p).angle_to(r - p).abs();
    ang(a, b, c).min(ang(b, c, a)).min(ang(c, a, b))
}

fn cross(o: DVec2, a: DVec2, b: DVec2) -> f64 {
    (a - o).perp_dot(b - o)
}

/// A [`GridPattern::Regular`] grid with many random edge flips, so valences vary between
/// 4 and 8 while the triangulation stays valid in the parameter plane: a flip is made only
/// where the two triangles form a strictly convex quad (so no triangle is flipped or
/// degenerate), every new triangle keeps angles of at least 15 degrees, interior
/// valences stay in 4..=8 and boundary vertices keep at least 3 neighbours (2 at the two
/// corners that start with 2). Deterministic for a given seed. Panics if `nu` or `nv` is 0.
pub fn irregular_grid(nu: usize, nv: usize, seed: u64) -> (Vec<DVec2>, Vec<[u32; 3]>) {
    let (params, mut tris) = grid(nu, nv, GridPattern::Regular);
    let n = params.len();
    let on_boundary = |v: u32| {
        let (i, j) = (v as usize % (nu + 1), v as usize / (nu + 1));
        i == 0 || j == 0 || i == nu || j == nv
    };
    let mut valence = vec![0usize; n];
    // Directed half-edge -> (triangle, corner where it starts).
    let mut half: HashMap<(u32, u32), (usize, usize)> = HashMap::new();
    for (f, t) in tris.iter().enumerate() {
        for k in 0..3 {
            half.insert((t[k], t[(k + 1) % 3]), (f, k));
        }
    }
    // Each undirected edge once: interior edges from their lower end, boundary ones as is.
    for &(a, b) in half.keys() {
        if a < b || !half.contains_key(&(b, a)) {
            valence[a as usize] += 1;
            valence[b as usize] += 1;
        }
    }
    let mut rng = SplitMix64(seed ^ 0x05EE_D0FC_1AC1_E5A5);
    let attempts = 3 * tris.len();
    for _ in 0..attempts {
        let f = rng.below(tris.len());
        let k = rng.below(3);
        let t = tris[f];
        let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
        // Edge a->b is shared with the triangle (b, a, d).
        let Some(&(g, kg)) = half.get(&(b, a)) else {
            continue;
        };
        let d = tris[g][(kg + 2) % 3];
        let (pa, pb, pc, pd) = (
            params[a as usize],
            params[b as usize],
            params[c as usize],
            params[d as usize],
        );
        // Quad a, d, b, c (counter-clockwise) must be strictly convex for the new diagonal
        // c-d to lie inside it.
        let convex = cross(pa, pd, pb) > 0.0
            && cross(pd, pb, pc) > 0.0
            && cross(pb, pc, pa) > 0.0
            && cross(pc, pa, pd) > 0.0;
        if !convex {
            continue;
        }
        let (t1, t2) = ([c, a, d], [d, b, c]);
        if min_angle(pc, pa, pd) < MIN_FLIP_ANGLE || min_angle(pd, pb, pc) < MIN_FLIP_ANGLE {
            continue;
        }
        let min_val = |v: u32| if on_boundary(v) { 3 } else { 4 };
        if valence[a as usize] <= min_val(a)
            || valence[b as usize] <= min_val(b)
            || valence[c as usize] >= 8
            || valence[d as usize] >= 8
        {
            continue;
        }
        valence[a as usize] -= 1;
        valence[b as usize] -= 1;
        valence[c as usize] += 1;
        valence[d as usize] += 1;
        for tri in [t, tris[g]] {
            for k in 0..3 {
                half.remove(&(tri[k], tri[(k + 1) % 3]));
            }
        }
        tris[f] = t1;
        tris[g] = t2;
        for (tri, fi) in [(t1, f), (t2, g)] {
            for k in 0..3 {
                half.insert((tri[k], tri[(k + 1) % 3]), (fi, k));
            }
        }
    }
    (params, tris)
}

/// Unit icosphere: the icosahedron with each triangle split into 4 `subdivisions` times,
/// new vertices pushed onto the sphere. `10 * 4^s + 2` vertices, `20 * 4^s` triangles,
/// oriented with outward normals.
pub fn icosphere(subdivisions: u32) -> TriMesh {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let mut positions: Vec<DVec3> = [
        (-1.0, phi, 0.0),
        (1.0, phi, 0.0),
        (-1.0, -phi, 0.0),
        (1.0, -phi, 0.0),
        (0.0, -1.0, phi),
        (0.0, 1.0, phi),
        (0.0, -1.0, -phi),
        (0.0, 1.0, -phi),
        (phi, 0.0, -1.0),
        (phi, 0.0, 1.0),
        (-phi, 0.0, -1.0),
        (-phi, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut tris: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut midpoint = |a: u32, b: u32, positions: &mut Vec<DVec3>| -> u32 {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                let p = (positions[a as usize] + positions[b as usize]).normalize();
                positions.push(p);
                (positions.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(tris.len() * 4);
        for &[a, b, c] in &tris {
            let ab = midpoint(a, b, &mut positions);
            let bc = midpoint(b, c, &mut positions);
            let ca = midpoint(c, a, &mut positions);
            next.extend_from_slice(&[[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    TriMesh::new(positions, tris)
}

/// Torus with `nu` cells around the central axis (radius `big_r`) and `nv` around the
/// tube (radius `small_r`): `nu * nv` vertices, `2 * nu * nv` triangles, outward
/// normals, genus 1. Vertex `(i, j)` has index `j * nu + i` and position
/// `((R + r cos v) cos u, (R + r cos v) sin u, r sin v)` with `u = 2 pi i / nu`,
/// `v = 2 pi j / nv`. Panics unless `nu, nv >= 3` (fewer gives repeated edges).
pub fn torus_grid(nu: usize, nv: usize, big_r: f64, small_r: f64) -> TriMesh {
    assert!(
        nu >= 3 && nv >= 3,
        "torus_grid needs at least 3 x 3 cells, got {nu} x {nv}"
    );
    let tau = std::f64::consts::TAU;
    let mut positions = Vec::with_capacity(nu * nv);
    for j in 0..nv {
        let v = tau * j as f64 / nv as f64;
        for i in 0..nu {
            let u = tau * i as f64 / nu as f64;
            let ring = big_r + small_r * v.cos();
            positions.push(DVec3::new(
                ring * u.cos(),
                ring * u.sin(),
                small_r * v.sin(),
            ));
        }
    }
    let id = |i: usize, j: usize| ((j % nv) * nu + (i % nu)) as u32;
    let mut tris = Vec::with_capacity(2 * nu * nv);
    for j in 0..nv {
        for i in 0..nu {
            // d_u x d_v points outward, so counter-clockwise in (u, v) is outward.
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    TriMesh::new(positions, tris)
}

/// A closed can (radius 1, height 1, axis z) as CAD exports write one: `n` axial strips
/// of two slivers each around its side, and each flat end a zigzag strip between its rim
/// vertices, with no vertex inside the ends. `2n` vertices (ring at z = 0, then z = 1),
/// `4n − 4` triangles, outward normals. For testing remeshers on long slivers. Panics
/// unless `n >= 3`.
pub fn sliver_can(n: u32) -> TriMesh {
    assert!(n >= 3, "a can needs at least 3 strips");
    let ring = |z: f64| {
        (0..n).map(move |i| {
            let t = std::f64::consts::TAU * f64::from(i) / f64::from(n);
            DVec3::new(t.cos(), t.sin(), z)
        })
    };
    let positions: Vec<DVec3> = ring(0.0).chain(ring(1.0)).collect();
    let mut triangles = Vec::new();
    for i in 0..n {
        let j = (i + 1) % n;
        triangles.push([i, j, n + j]);
        triangles.push([i, n + j, n + i]);
    }
    for (offset, top) in [(0, false), (n, true)] {
        // Rim vertices a and b walked inwards from both sides of vertex 0; the zigzag's
        // triangles (a, a+1, b) and (a+1, b−1, b) run counterclockwise seen from +z.
        let (mut a, mut b) = (0u32, n - 1);
        while b > a + 1 {
            let mut zigzag = vec![[a, a + 1, b]];
            if b > a + 2 {
                zigzag.push([a + 1, b - 1, b]);
            }
            for t in zigzag {
                let t = t.map(|v| v + offset);
                triangles.push(if top { t } else { [t[0], t[2], t[1]] });
            }
            a += 1;
            b -= 1;
        }
    }
    TriMesh::new(positions, triangles)
}
