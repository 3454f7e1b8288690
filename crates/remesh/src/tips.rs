//! Tips of Φ: cone-like points (a horn, a spike, the end of a thin arm) that the
//! remeshed mesh must keep a vertex on.
//!
//! A tip narrower than the target edge length holds no vertex of its own after the
//! split / collapse / relax passes: the faces around it are chords across it, and the
//! part of Φ beyond them is lost (a triceratops scan remeshed at its own face count lost
//! its horn ends, 4.5 % of the bounding-box diagonal from Φ's tip vertices to the
//! output). By Gauss–Bonnet the curvature a tip gathers is the angle defect
//! 2π − Σ θ of the vertices on it: a cone of half-angle α carries 2π(1 − sin α). A
//! vertex is a tip when the vertices within one target edge length of it carry at least
//! [`TIP_DEFECT`] together and its own defect is the largest among them; it is kept
//! like a corner (never collapsed or moved).

use crate::halfedge::{HalfEdgeMesh, angles};
use std::f64::consts::PI;

/// Total angle defect (radians) that makes a tip: a cone of half-angle 30° and sharper.
/// A scan's blunt ears and noses, and a smooth closed surface at the resolution it is
/// remeshed at, gather far less within one edge length (a sphere of V vertices carries
/// 4π/V per vertex).
pub const TIP_DEFECT: f64 = PI;

/// Vertices visited at most around one candidate (a fine Φ remeshed coarsely).
const MAX_REGION: usize = 4096;

/// Marks the tips of `m` (the input mesh, its curves already built) as corners within
/// `radius` (the target edge length); returns how many.
pub fn mark(m: &mut HalfEdgeMesh, radius: f64) -> usize {
    let nv = m.pos.len();
    let mut angle_sum = vec![0.0; nv];
    for f in m.live_triangles() {
        let [a, b, c] = m.tri[f];
        let th = angles(m.pos[a as usize], m.pos[b as usize], m.pos[c as usize]);
        for (v, t) in [a, b, c].into_iter().zip(th) {
            angle_sum[v as usize] += t;
        }
    }
    // Only free vertices can be tips (corners and curve vertices are kept already).
    let defect: Vec<f64> = (0..nv)
        .map(|v| {
            if !m.vert_dead[v] && m.is_free_vertex(v as u32) {
                2.0 * PI - angle_sum[v]
            } else {
                0.0
            }
        })
        .collect();
    let mut tips = Vec::new();
    let (mut region, mut ring, mut seen) = (Vec::new(), Vec::new(), vec![false; nv]);
    for v in 0..nv {
        if defect[v] <= 0.0 {
            continue;
        }
        // The largest own defect represents the tip (ties: the lower index); the search
        // stops at the first vertex that beats v, which for most vertices is near.
        let beats = |u: usize| defect[u] > defect[v] || (defect[u] == defect[v] && u < v);
        region.clear();
        region.push(v as u32);
        seen[v] = true;
        let mut largest = true;
        let mut i = 0;
        'grow: while i < region.len() && region.len() < MAX_REGION {
            m.neighbours(region[i], &mut ring);
            for &u in &ring {
                let near = (m.pos[u as usize] - m.pos[v]).length() <= radius;
                if near && !seen[u as usize] {
                    seen[u as usize] = true;
                    region.push(u);
                    if beats(u as usize) {
                        largest = false;
                        break 'grow;
                    }
                }
            }
            i += 1;
        }
        let total: f64 = region.iter().map(|&u| defect[u as usize]).sum();
        for &u in &region {
            seen[u as usize] = false;
        }
        if largest && total >= TIP_DEFECT {
            tips.push(v);
        }
    }
    for &v in &tips {
        m.corner[v] = true;
    }
    tips.len()
}
