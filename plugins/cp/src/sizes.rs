//! Panel sizes before and after the solve: the CP solver moves vertices until the
//! incircles of neighbouring faces touch, and on a graded or curved Φ that can grow
//! some panels well past what the remesh was asked for (a terrain remeshed at 1 m had
//! edges of 3.2 m after the solve). The stage reports both distributions, so the size
//! the fabricator gets is on the console before any sheet is nested.

use glam::DVec3;

/// Min, 5th percentile, median, 95th percentile, max.
pub type Distribution = [f64; 5];

/// The five numbers of `values` (sorted in place): nearest-rank percentiles.
pub fn distribution(values: &mut [f64]) -> Distribution {
    if values.is_empty() {
        return [0.0; 5];
    }
    values.sort_by(f64::total_cmp);
    let at =
        |q: f64| values[((q * (values.len() - 1) as f64).round() as usize).min(values.len() - 1)];
    [
        values[0],
        at(0.05),
        at(0.5),
        at(0.95),
        values[values.len() - 1],
    ]
}

/// Every edge length of the mesh, each edge once (an interior edge is shared by two
/// faces; it is counted from the face where it runs from the smaller vertex number).
pub fn edge_lengths(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<f64> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if seen.insert((a.min(b), a.max(b))) {
                out.push((positions[a as usize] - positions[b as usize]).length());
            }
        }
    }
    out
}

/// The incircle diameter of every face: 2·area / semi-perimeter (in a CP mesh the
/// incircles are the packing's circles).
pub fn incircle_diameters(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<f64> {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let area = 0.5 * (b - a).cross(c - a).length();
            let s = 0.5 * ((b - a).length() + (c - b).length() + (a - c).length());
            if s > 0.0 { 2.0 * area / s } else { 0.0 }
        })
        .collect()
}

/// The longest edge may grow this much over the start's before the stage warns: the
/// remesher's own spread (longest over median) is about 1.4, and a panel that grows
/// by half again no longer fits the sheet the job was planned for.
pub const GROWTH_WARNING: f64 = 1.25;

/// A warning when the solve grew the panels: the longest edge or the 95th percentile
/// more than [`GROWTH_WARNING`] times the start's. `len` writes a model length.
pub fn growth_warning(
    before: &Distribution,
    after: &Distribution,
    edges_over: usize,
    len: &dyn Fn(f64) -> String,
) -> Option<String> {
    let grew_max = after[4] > GROWTH_WARNING * before[4];
    let grew_p95 = after[3] > GROWTH_WARNING * before[3];
    (grew_max || grew_p95).then(|| {
        format!(
            "the solve grew the panels: longest edge {} (the start's {}), 95th percentile {} (the start's {}), {edges_over} edges over {} × the start's longest; the parts may not fit the stock: a smaller edge_length in mesh.remesh, or a larger stock format",
            len(after[4]),
            len(before[4]),
            len(after[3]),
            len(before[3]),
            GROWTH_WARNING
        )
    })
}

/// The size control's bound: an edge of the solved mesh may be this much longer than
/// the remesh's local edge length around it before the remesh is regraded there (the
/// remesher's own spread, longest over median, is about 1.4, and a fabricator plans
/// for panels up to half again the size asked).
pub const SIZE_BOUND: f64 = 1.4;

/// Where an edge is past [`SIZE_BOUND`], the target is scaled so that it would come
/// out at this much of the local edge length (below the bound, so that the next solve
/// has room to grow it a little again).
pub const SIZE_ALLOWANCE: f64 = 1.2;

/// How fast the regraded target may change over Φ (length per length): from 1 m down to
/// 0.5 m over a metre, two rings of faces, which the remesher grades without slivers.
pub const REGRADE_RATE: f64 = 0.5;

/// The smallest factor one round scales the target by: a corner triangle grown fivefold
/// is not cut into 25 at once (the next round goes on if it must).
pub const SMALLEST_SCALE: f64 = 0.3;

/// The neighbours of every vertex (each once).
fn neighbours(n: usize, triangles: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let mut out = vec![Vec::new(); n];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3]);
            if !out[a].contains(&b) {
                out[a].push(b);
                out[b as usize].push(t[k]);
            }
        }
    }
    out
}

/// Per vertex: the mean length of its edges, averaged twice with its neighbours' (the
/// local edge length of a remesh, without the spread of single edges).
pub fn local_edge_lengths(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<f64> {
    let nb = neighbours(positions.len(), triangles);
    let mut l: Vec<f64> = nb
        .iter()
        .enumerate()
        .map(|(v, ns)| {
            if ns.is_empty() {
                return 0.0;
            }
            ns.iter()
                .map(|&u| (positions[v] - positions[u as usize]).length())
                .sum::<f64>()
                / ns.len() as f64
        })
        .collect();
    for _ in 0..2 {
        l = (0..l.len())
            .map(|v| {
                if nb[v].is_empty() {
                    return l[v];
                }
                let m = nb[v].iter().map(|&u| l[u as usize]).sum::<f64>() / nb[v].len() as f64;
                0.5 * (l[v] + m)
            })
            .collect();
    }
    l
}

/// The edge lengths asked for over Φ: the first remesh's local edge lengths, at any
/// point by interpolation on its nearest face (later starts are other meshes).
pub struct AskedSizes {
    surface: cpmesh_surface::MeshSurface,
    triangles: Vec<[u32; 3]>,
    values: Vec<f64>,
}

impl AskedSizes {
    /// `None` when the mesh makes no surface (no faces, a non-finite position).
    pub fn new(positions: &[DVec3], triangles: &[[u32; 3]]) -> Option<AskedSizes> {
        Some(AskedSizes {
            surface: cpmesh_surface::MeshSurface::new(positions, triangles).ok()?,
            triangles: triangles.to_vec(),
            values: local_edge_lengths(positions, triangles),
        })
    }

    pub fn at(&self, p: DVec3) -> f64 {
        let (f, w) = self.surface.locate(p);
        let t = self.triangles[f as usize];
        (0..3).map(|i| w[i] * self.values[t[i] as usize]).sum()
    }
}

/// The next start's target edge length at each vertex of this one (`start`, solved to
/// `solved`, same faces): its local edge length, scaled by allowed/obtained where a
/// solved edge at the vertex is longer than [`SIZE_BOUND`] × the length asked
/// there (to [`SIZE_ALLOWANCE`] × it) (the scale taken over the vertex's neighbours too, so the whole grown face is
/// refined, and at least [`SMALLEST_SCALE`]), then limited to grow by at most
/// [`REGRADE_RATE`] per unit distance from any vertex. `None` when no edge is past
/// the bound: nothing to regrade.
pub fn regraded_lengths(
    start: &[DVec3],
    solved: &[DVec3],
    triangles: &[[u32; 3]],
    asked: &AskedSizes,
) -> Option<Vec<f64>> {
    let n = start.len();
    let nb = neighbours(n, triangles);
    let scale: Vec<f64> = (0..n)
        .map(|v| {
            let longest = nb[v]
                .iter()
                .map(|&u| (solved[v] - solved[u as usize]).length())
                .fold(0.0, f64::max);
            let local = asked.at(start[v]);
            if longest > SIZE_BOUND * local {
                (SIZE_ALLOWANCE * local / longest).max(SMALLEST_SCALE)
            } else {
                1.0
            }
        })
        .collect();
    if scale.iter().all(|&s| s == 1.0) {
        return None;
    }
    let current = local_edge_lengths(start, triangles);
    let mut target: Vec<f64> = (0..n)
        .map(|v| {
            let s = nb[v]
                .iter()
                .map(|&u| scale[u as usize])
                .fold(scale[v], f64::min);
            current[v] * s
        })
        .collect();
    // Grading: relax target[v] ≤ target[u] + rate·|uv| over the edges until it holds
    // (each pass only lowers values, so it ends; a pass per ring of the largest jump).
    for _ in 0..n.max(1) {
        let mut changed = false;
        for v in 0..n {
            for &u in &nb[v] {
                let cap =
                    target[u as usize] + REGRADE_RATE * (start[v] - start[u as usize]).length();
                if target[v] > cap {
                    target[v] = cap;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    Some(target)
}

/// `min 0.71, p5 0.83, median 1.02, p95 1.19, max 1.43 m`.
pub fn describe(d: &Distribution, unit: &str) -> String {
    let n = |x: f64| cpmesh_pipeline::units::significant(x, 3);
    format!(
        "min {}, p5 {}, median {}, p95 {}, max {} {unit}",
        n(d[0]),
        n(d[1]),
        n(d[2]),
        n(d[3]),
        n(d[4])
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distribution_uses_nearest_ranks() {
        let mut v: Vec<f64> = (0..=100).map(f64::from).rev().collect();
        assert_eq!(distribution(&mut v), [0.0, 5.0, 50.0, 95.0, 100.0]);
        assert_eq!(distribution(&mut []), [0.0; 5]);
        assert_eq!(distribution(&mut [2.0]), [2.0; 5]);
    }

    /// Two right triangles with legs 3 and 4 sharing their hypotenuse: five edges
    /// (3, 4, 5, 3, 4), and incircle diameter 2·(3 + 4 − 5)/2 = 2 each.
    #[test]
    fn edges_once_and_incircles_of_a_quad() {
        let p = [
            DVec3::ZERO,
            DVec3::new(3.0, 0.0, 0.0),
            DVec3::new(3.0, 4.0, 0.0),
            DVec3::new(0.0, 4.0, 0.0),
        ];
        let t = [[0, 1, 2], [0, 2, 3]];
        let mut e = edge_lengths(&p, &t);
        e.sort_by(f64::total_cmp);
        assert_eq!(e, vec![3.0, 3.0, 4.0, 4.0, 5.0]);
        for d in incircle_diameters(&p, &t) {
            assert!((d - 2.0).abs() < 1e-12, "{d}");
        }
    }

    /// A strip of unit squares (two triangles each) whose last vertex the "solve" moved
    /// out by 2: the edges there are past 1.5 × the asked length, so the next target is
    /// smaller there (by the ratio allowed/obtained, at least 0.3) and rises again by at
    /// most half a length per length; with nothing grown there is nothing to regrade.
    #[test]
    fn regrading_shrinks_the_target_where_the_solve_grew_edges() {
        let n = 10;
        let mut p = Vec::new();
        for i in 0..=n {
            p.push(DVec3::new(i as f64, 0.0, 0.0));
            p.push(DVec3::new(i as f64, 1.0, 0.0));
        }
        let mut t = Vec::new();
        for i in 0..n as u32 {
            let (a, b, c, d) = (2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1);
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
        let asked = AskedSizes::new(&p, &t).unwrap();
        assert!(regraded_lengths(&p, &p, &t, &asked).is_none());
        let mut solved = p.clone();
        let last = solved.len() - 1;
        solved[last] += DVec3::new(2.0, 2.0, 0.0);
        let target = regraded_lengths(&p, &solved, &t, &asked).unwrap();
        let current = local_edge_lengths(&p, &t);
        assert!(target[last] < 0.6 * current[last], "{target:?}");
        assert!(target[last] >= SMALLEST_SCALE * current[last] * 0.999);
        // Far from the grown corner the target is the start's own.
        assert!((target[0] - current[0]).abs() < 1e-12);
        for f in &t {
            for k in 0..3 {
                let (a, b) = (f[k] as usize, f[(k + 1) % 3] as usize);
                let d = (p[a] - p[b]).length();
                assert!(target[a] <= target[b] + REGRADE_RATE * d + 1e-12);
            }
        }
    }

    #[test]
    fn growth_is_reported_past_the_bound_only() {
        let len = |x: f64| format!("{x} m");
        let before = [0.7, 0.8, 1.0, 1.2, 1.4];
        assert!(growth_warning(&before, &[0.7, 0.8, 1.0, 1.25, 1.7], 0, &len).is_none());
        let w = growth_warning(&before, &[0.7, 0.8, 1.0, 1.6, 3.2], 36, &len).unwrap();
        assert!(w.contains("3.2 m") && w.contains("36 edges"), "{w}");
    }
}
