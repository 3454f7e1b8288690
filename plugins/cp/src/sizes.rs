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

    #[test]
    fn growth_is_reported_past_the_bound_only() {
        let len = |x: f64| format!("{x} m");
        let before = [0.7, 0.8, 1.0, 1.2, 1.4];
        assert!(growth_warning(&before, &[0.7, 0.8, 1.0, 1.25, 1.7], 0, &len).is_none());
        let w = growth_warning(&before, &[0.7, 0.8, 1.0, 1.6, 3.2], 36, &len).unwrap();
        assert!(w.contains("3.2 m") && w.contains("36 edges"), "{w}");
    }
}
