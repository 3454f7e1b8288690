//! Demo and test inputs: triangulated patches of analytic surfaces.
//!
//! The hexagonal disk is the paper's typical test case (Fig. 6): a topological disk on a
//! smooth surface with a smooth boundary, bounding-box diameter about 70.

use crate::analytic::{Domain, Height, HeightField};
use glam::{DVec2, DVec3};
use std::collections::HashMap;

/// The small deterministic generator (splitmix64) of the demo inputs, so they never
/// depend on a crate version's stream (the workspace's one definition, re-exported).
pub use cpmesh_rng::SplitMix64 as SplitMix;

/// Hexagonal-lattice disk with `rings` rings (1 + 3·rings·(rings+1) vertices, 6·rings²
/// faces, interior valence 6), blended from the hexagon to a circle of `radius` towards
/// the boundary so that the boundary ring lies exactly on the circle. CCW from +z.
pub fn hex_disk(rings: usize, radius: f64) -> (Vec<DVec2>, Vec<[u32; 3]>) {
    assert!(rings >= 1);
    let h = radius / rings as f64;
    let corner = |c: usize| {
        let a = std::f64::consts::FRAC_PI_3 * (c % 6) as f64;
        DVec2::new(a.cos(), a.sin())
    };
    let mut params = vec![DVec2::ZERO];
    let mut ring_start = vec![0usize];
    for k in 1..=rings {
        ring_start.push(params.len());
        let t = (k as f64 / rings as f64).powi(3);
        for j in 0..6 * k {
            let (c, s) = (j / k, j % k);
            let hex = (corner(c) * k as f64 + (corner(c + 1) - corner(c)) * s as f64) * h;
            let circle = hex.normalize() * (k as f64 * h);
            params.push(hex.lerp(circle, t));
        }
    }
    let ring = |k: usize, j: usize| -> u32 {
        if k == 0 {
            0
        } else {
            (ring_start[k] + j % (6 * k)) as u32
        }
    };
    let mut tris = Vec::with_capacity(6 * rings * rings);
    for k in 1..=rings {
        for c in 0..6 {
            for s in 0..k {
                let inner = |s: usize| ring(k - 1, c * (k - 1) + s);
                tris.push([ring(k, c * k + s), ring(k, c * k + s + 1), inner(s)]);
                if s + 1 < k {
                    tris.push([inner(s), ring(k, c * k + s + 1), inner(s + 1)]);
                }
            }
        }
    }
    (params, tris)
}

fn min_angle(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    let ang = |p: DVec2, q: DVec2, r: DVec2| (q - p).angle_to(r - p).abs();
    ang(a, b, c).min(ang(b, c, a)).min(ang(c, a, b))
}

fn ccw(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

/// Irregular connectivity: random edge flips where the quad is convex and both new
/// triangles keep a minimum angle above `min_angle_deg`, then a few rounds of Laplacian
/// smoothing of the interior. Deterministic for a seed.
pub fn random_flips(
    params: &mut [DVec2],
    tris: &mut [[u32; 3]],
    attempts: usize,
    min_angle_deg: f64,
    seed: u64,
) {
    let mut rng = SplitMix(seed);
    let min_ang = min_angle_deg.to_radians();
    let mut edge_face: HashMap<(u32, u32), usize> = HashMap::new();
    for (f, t) in tris.iter().enumerate() {
        for k in 0..3 {
            edge_face.insert((t[k], t[(k + 1) % 3]), f);
        }
    }
    for _ in 0..attempts {
        let f = (rng.next_u64() % tris.len() as u64) as usize;
        let k = (rng.next_u64() % 3) as usize;
        let t = tris[f];
        let (a, b) = (t[k], t[(k + 1) % 3]);
        let Some(&g) = edge_face.get(&(b, a)) else {
            continue;
        };
        let c = t[(k + 2) % 3];
        let tg = tris[g];
        let d = tg
            .iter()
            .copied()
            .find(|&v| v != a && v != b)
            .expect("triangle has a third vertex");
        if edge_face.contains_key(&(c, d)) || edge_face.contains_key(&(d, c)) {
            continue; // the flipped edge already exists: would make a non-manifold edge
        }
        let p = |v: u32| params[v as usize];
        // New triangles (c, a, d) and (d, b, c) must be CCW and well shaped.
        if ccw(p(c), p(a), p(d)) <= 0.0 || ccw(p(d), p(b), p(c)) <= 0.0 {
            continue;
        }
        let new_min = min_angle(p(c), p(a), p(d)).min(min_angle(p(d), p(b), p(c)));
        if new_min < min_ang {
            continue;
        }
        for tri in [t, tg] {
            for k in 0..3 {
                edge_face.remove(&(tri[k], tri[(k + 1) % 3]));
            }
        }
        tris[f] = [c, a, d];
        tris[g] = [d, b, c];
        for (idx, tri) in [(f, tris[f]), (g, tris[g])] {
            for k in 0..3 {
                edge_face.insert((tri[k], tri[(k + 1) % 3]), idx);
            }
        }
    }
}

/// Laplacian smoothing of interior vertices (boundary vertices stay), undone if a face
/// would turn clockwise. Neighbours are summed in face order, never in hash order, so
/// the result is the same bit for bit on every run (pipeline outputs must be).
pub fn smooth_interior(params: &mut [DVec2], tris: &[[u32; 3]], iterations: usize) {
    let n = params.len();
    let directed: std::collections::HashSet<(u32, u32)> = tris
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
        .collect();
    let mut boundary = vec![false; n];
    let mut nbrs: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if !directed.contains(&(b, a)) {
                boundary[a as usize] = true;
                boundary[b as usize] = true;
            }
            nbrs[a as usize].push(b);
        }
    }
    for _ in 0..iterations {
        let old = params.to_vec();
        for v in 0..n {
            if boundary[v] || nbrs[v].is_empty() {
                continue;
            }
            let mean =
                nbrs[v].iter().map(|&u| old[u as usize]).sum::<DVec2>() / nbrs[v].len() as f64;
            params[v] = old[v].lerp(mean, 0.5);
        }
        if tris.iter().any(|t| {
            ccw(
                params[t[0] as usize],
                params[t[1] as usize],
                params[t[2] as usize],
            ) <= 0.0
        }) {
            params.copy_from_slice(&old);
            return;
        }
    }
}

/// Displace every point by a random vector of length up to `amplitude` (deterministic).
pub fn perturb(points: &mut [DVec3], amplitude: f64, seed: u64) {
    let mut rng = SplitMix(seed);
    for p in points {
        *p += DVec3::new(rng.symmetric(), rng.symmetric(), rng.symmetric())
            * (amplitude / 3f64.sqrt());
    }
}

/// Mesh connectivity of the demo patches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Connectivity {
    /// Hexagonal lattice: every interior vertex has valence 6.
    Regular,
    /// Random flips of the lattice: valences 4 to 8.
    Irregular,
}

/// The demo surface: a bump over a disk of radius 24 (bounding-box diameter ≈ 70).
pub fn demo_surface() -> HeightField {
    HeightField::new(
        Height::Bump {
            amplitude: 9.0,
            width: 16.0,
        },
        Domain::Disk { radius: 24.0 },
    )
}

/// A triangulated patch of `surface` (disk domain) with `rings` rings, lifted onto the
/// surface and perturbed by `perturbation` times the mean edge length.
pub fn disk_patch(
    surface: &HeightField,
    rings: usize,
    connectivity: Connectivity,
    perturbation: f64,
    seed: u64,
) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let radius = match surface.domain {
        Domain::Disk { radius } => radius,
        Domain::Rectangle { half_x, half_y } => half_x.min(half_y),
    };
    let (mut params, mut tris) = hex_disk(rings, radius);
    if connectivity == Connectivity::Irregular {
        let attempts = 3 * tris.len();
        random_flips(&mut params, &mut tris, attempts, 25.0, seed ^ 0xF11F);
        smooth_interior(&mut params, &tris, 5);
    }
    let mut points: Vec<DVec3> = params.iter().map(|&u| surface.point(u)).collect();
    let h = radius / rings as f64;
    perturb(&mut points, perturbation * h, seed);
    (points, tris)
}

/// Number of hex-disk rings giving about `n_variables` unknowns with `per_vertex`
/// unknowns per vertex (3 for f_cp, 4 for f_bp).
pub fn rings_for_variables(n_variables: usize, per_vertex: usize) -> usize {
    let vertices = n_variables as f64 / per_vertex as f64;
    // 1 + 3k(k+1) = V  =>  k ≈ (−3 + sqrt(9 + 12(V − 1))) / 6
    (((-3.0 + (9.0 + 12.0 * (vertices - 1.0)).sqrt()) / 6.0).round() as usize).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_disk_counts_and_orientation() {
        for k in 1..6 {
            let (p, t) = hex_disk(k, 10.0);
            assert_eq!(p.len(), 1 + 3 * k * (k + 1));
            assert_eq!(t.len(), 6 * k * k);
            for tri in &t {
                assert!(ccw(p[tri[0] as usize], p[tri[1] as usize], p[tri[2] as usize]) > 0.0);
            }
        }
    }

    #[test]
    fn flips_keep_a_valid_triangulation() {
        let (mut p, mut t) = hex_disk(8, 10.0);
        let before = t.len();
        random_flips(&mut p, &mut t, 1000, 25.0, 7);
        smooth_interior(&mut p, &t, 5);
        assert_eq!(t.len(), before);
        let mut valence = vec![0usize; p.len()];
        for tri in &t {
            assert!(ccw(p[tri[0] as usize], p[tri[1] as usize], p[tri[2] as usize]) > 0.0);
            for &v in tri {
                valence[v as usize] += 1;
            }
        }
        // Irregular means some interior valences differ from 6 (faces per vertex).
        assert!(valence.iter().any(|&v| v == 5 || v == 7));
    }
}
