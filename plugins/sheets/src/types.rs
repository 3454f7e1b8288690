//! Part types: flat parts that are one shape up to a turn in the plane, so that one
//! cutting program and one bin serve them all ("panels by type" in the bill of
//! materials).
//!
//! Two parts are of one type when their outlines have the same number of corners and,
//! for some pairing of the corners in their cyclic order, the least-squares rotation
//! and translation of one onto the other puts every corner, drill mark, engraved
//! circle and line end and arc (centre and ends) within `tolerance` of the other's,
//! with radii within `tolerance` too. A mirror image is another type: the sheets are
//! cut and engraved from one face and never turned over (see `fab.sheets`'
//! `allow_rotation`, "never mirrored"), and a finished or coated face stays outside.
//!
//! Parts are assigned greedily in their order: each joins the first earlier type whose
//! first part it matches, else starts a type, so the tolerance bounds the distance to
//! that first part, not between any two members (two parts of a type differ by at most
//! twice the tolerance).

use std::collections::BTreeMap;

use cpmesh_fab::FlatPart;

/// The types of a list of parts.
#[derive(Debug, Clone, PartialEq)]
pub struct PartTypes {
    /// The type of every part (an index into `members`).
    pub type_of: Vec<usize>,
    /// The parts of every type, in part order; types by count, largest first, then
    /// by their first part.
    pub members: Vec<Vec<usize>>,
}

/// Groups `parts` into types within `tolerance` (model units, ≥ 0).
pub fn part_types(parts: &[&FlatPart], tolerance: f64) -> PartTypes {
    let tol = tolerance.max(0.0);
    // First parts of the types so far, by corner count and perimeter bucket: every
    // edge of a match is within 2·tol of its pair, so perimeters differ by at most
    // 2·n·tol and only buckets in that range can hold a match.
    let sorted_edges: Vec<Vec<f64>> = parts
        .iter()
        .map(|p| {
            let mut e = edge_lengths(&p.outline);
            e.sort_by(f64::total_cmp);
            e
        })
        .collect();
    let largest = sorted_edges
        .iter()
        .map(|e| e.iter().sum::<f64>())
        .fold(0.0, f64::max);
    // At tolerance 0 buckets still split: a width of 1e-12 of the largest perimeter
    // keeps every key well inside an i64.
    let bucket_width = tol.max(1e-12 * largest).max(f64::MIN_POSITIVE);
    let mut buckets: BTreeMap<(usize, i64), Vec<usize>> = BTreeMap::new();
    let mut firsts: Vec<usize> = Vec::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    let mut type_of = vec![0; parts.len()];
    for (i, p) in parts.iter().enumerate() {
        let n = p.outline.len();
        let perimeter: f64 = sorted_edges[i].iter().sum();
        let key = |v: f64| (v / bucket_width).floor() as i64;
        let reach = 2.0 * n as f64 * tol;
        let found = buckets
            .range((n, key(perimeter - reach))..=(n, key(perimeter + reach)))
            .flat_map(|(_, ts)| ts.iter().copied())
            .filter(|&t| {
                let f = firsts[t];
                sorted_edges[i]
                    .iter()
                    .zip(&sorted_edges[f])
                    .all(|(a, b)| (a - b).abs() <= 2.0 * tol)
            })
            .filter(|&t| congruent(p, parts[firsts[t]], tol))
            .min();
        let t = match found {
            Some(t) => t,
            None => {
                let t = firsts.len();
                firsts.push(i);
                members.push(Vec::new());
                buckets.entry((n, key(perimeter))).or_default().push(t);
                t
            }
        };
        members[t].push(i);
        type_of[i] = t;
    }
    // Largest types first; equal counts keep the order of their first part.
    let mut order: Vec<usize> = (0..members.len()).collect();
    order.sort_by_key(|&t| (std::cmp::Reverse(members[t].len()), members[t][0]));
    let mut rank = vec![0; members.len()];
    for (r, &t) in order.iter().enumerate() {
        rank[t] = r;
    }
    PartTypes {
        type_of: type_of.iter().map(|&t| rank[t]).collect(),
        members: order.into_iter().map(|t| members[t].clone()).collect(),
    }
}

fn edge_lengths(o: &[[f64; 2]]) -> Vec<f64> {
    (0..o.len())
        .map(|i| {
            let (a, b) = (o[i], o[(i + 1) % o.len()]);
            (b[0] - a[0]).hypot(b[1] - a[1])
        })
        .collect()
}

/// Whether `a` turned and moved onto `b` matches it within `tol` (see the module).
pub fn congruent(a: &FlatPart, b: &FlatPart, tol: f64) -> bool {
    let n = a.outline.len();
    if n == 0
        || n != b.outline.len()
        || a.drill_marks.len() != b.drill_marks.len()
        || a.engrave_circles.len() != b.engrave_circles.len()
        || a.engrave_lines.len() != b.engrave_lines.len()
        || a.arcs.len() != b.arcs.len()
    {
        return false;
    }
    (0..n).any(|shift| {
        let pairs: Vec<Pair> = (0..n)
            .map(|i| (a.outline[i], b.outline[(i + shift) % n]))
            .collect();
        let motion = Motion::least_squares(&pairs);
        let near = |p: [f64; 2], q: [f64; 2]| {
            let m = motion.apply(p);
            (m[0] - q[0]).hypot(m[1] - q[1]) <= tol
        };
        pairs.iter().all(|&(p, q)| near(p, q))
            && matched(&a.drill_marks, &b.drill_marks, |p, q| near(*p, *q))
            && matched(&a.engrave_circles, &b.engrave_circles, |p, q| {
                near(p.0, q.0) && (p.1 - q.1).abs() <= tol
            })
            && matched(&a.engrave_lines, &b.engrave_lines, |p, q| {
                (near(p[0], q[0]) && near(p[1], q[1])) || (near(p[0], q[1]) && near(p[1], q[0]))
            })
            && matched(&a.arcs, &b.arcs, |p, q| {
                let (pe, qe) = (p.end_points(), q.end_points());
                p.operation == q.operation
                    && p.is_circle() == q.is_circle()
                    && near(p.centre, q.centre)
                    && (p.radius - q.radius).abs() <= tol
                    && (p.is_circle() || (near(pe[0], qe[0]) && near(pe[1], qe[1])))
            })
    })
}

/// Every item of `a` pairs with a different item of `b` (greedily, in order).
fn matched<T>(a: &[T], b: &[T], same: impl Fn(&T, &T) -> bool) -> bool {
    let mut used = vec![false; b.len()];
    a.iter().all(
        |x| match (0..b.len()).find(|&j| !used[j] && same(x, &b[j])) {
            Some(j) => {
                used[j] = true;
                true
            }
            None => false,
        },
    )
}

/// A point of one part and the point of the other it is paired with.
type Pair = ([f64; 2], [f64; 2]);

/// A rotation about the origin followed by a translation.
struct Motion {
    cos: f64,
    sin: f64,
    shift: [f64; 2],
}

impl Motion {
    /// The rotation and translation that carry the first points of `pairs` onto the
    /// second ones with the least sum of squared distances (2D Procrustes, no
    /// reflection).
    fn least_squares(pairs: &[Pair]) -> Self {
        let k = pairs.len() as f64;
        let mean = |f: fn(&Pair) -> [f64; 2]| {
            let s = pairs
                .iter()
                .map(f)
                .fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
            [s[0] / k, s[1] / k]
        };
        let (ca, cb) = (mean(|p| p.0), mean(|p| p.1));
        let (mut dot, mut cross) = (0.0, 0.0);
        for (p, q) in pairs {
            let (u, v) = ([p[0] - ca[0], p[1] - ca[1]], [q[0] - cb[0], q[1] - cb[1]]);
            dot += u[0] * v[0] + u[1] * v[1];
            cross += u[0] * v[1] - u[1] * v[0];
        }
        let angle = cross.atan2(dot);
        let (sin, cos) = angle.sin_cos();
        let turned = [cos * ca[0] - sin * ca[1], sin * ca[0] + cos * ca[1]];
        Self {
            cos,
            sin,
            shift: [cb[0] - turned[0], cb[1] - turned[1]],
        }
    }

    fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.cos * p[0] - self.sin * p[1] + self.shift[0],
            self.sin * p[0] + self.cos * p[1] + self.shift[1],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn part(outline: Vec<[f64; 2]>, drill: Vec<[f64; 2]>) -> FlatPart {
        FlatPart {
            id: String::new(),
            kind: "panel".into(),
            outline,
            engrave_circles: Vec::new(),
            engrave_lines: Vec::new(),
            drill_marks: drill,
            flatness_error: 0.0,
            arcs: Vec::new(),
        }
    }

    fn moved(p: &FlatPart, angle: f64, shift: [f64; 2], start: usize) -> FlatPart {
        let m = Motion {
            cos: angle.cos(),
            sin: angle.sin(),
            shift,
        };
        let n = p.outline.len();
        part(
            (0..n)
                .map(|i| m.apply(p.outline[(i + start) % n]))
                .collect(),
            p.drill_marks.iter().map(|&d| m.apply(d)).collect(),
        )
    }

    /// A scalene triangle with a drill mark off its centre.
    fn triangle() -> FlatPart {
        part(vec![[0.0, 0.0], [1.0, 0.0], [0.3, 0.8]], vec![[0.4, 0.3]])
    }

    #[test]
    fn a_turned_and_moved_copy_is_the_same_type_from_any_first_corner() {
        let t = triangle();
        for start in 0..3 {
            let c = moved(&t, 2.1, [5.0, -3.0], start);
            assert!(congruent(&c, &t, 1e-9), "start {start}");
        }
    }

    #[test]
    fn a_mirror_image_is_another_type() {
        let t = triangle();
        // Reflected in the y axis, corners kept counter-clockwise.
        let m = part(
            vec![[0.0, 0.0], [-0.3, 0.8], [-1.0, 0.0]],
            vec![[-0.4, 0.3]],
        );
        assert!(!congruent(&m, &t, 1e-3));
    }

    #[test]
    fn the_tolerance_decides_and_the_drill_mark_counts() {
        // One corner 0.4 mm off (model units mm): a type at 0.5 mm, not at 0.1 mm.
        // The least-squares fit has a sum of squares at most the unmoved one's
        // (0.4²), so no corner is over 0.4 away; and the edge to that corner is
        // 0.375 longer, which no rigid motion absorbs, so some corner stays at least
        // 0.187 away.
        let off = part(
            vec![[0.0, 0.0], [1000.0, 0.0], [300.0, 800.4]],
            vec![[400.0, 300.0]],
        );
        let big = part(
            vec![[0.0, 0.0], [1000.0, 0.0], [300.0, 800.0]],
            vec![[400.0, 300.0]],
        );
        assert!(congruent(&off, &big, 0.5));
        assert!(!congruent(&off, &big, 0.1));
        // Same outline, drill mark 2 mm away: another type at 0.5 mm.
        let drilled = part(big.outline.clone(), vec![[402.0, 300.0]]);
        assert!(!congruent(&drilled, &big, 0.5));
    }

    #[test]
    fn types_count_every_part_once_largest_first() {
        let t = triangle();
        let other = part(vec![[0.0, 0.0], [2.0, 0.0], [1.0, 0.5]], vec![[1.0, 0.2]]);
        let parts = [
            other.clone(),
            moved(&t, 0.3, [1.0, 1.0], 1),
            t.clone(),
            moved(&other, 1.0, [0.0, 9.0], 2),
            moved(&t, -2.0, [4.0, 0.0], 2),
        ];
        let refs: Vec<&FlatPart> = parts.iter().collect();
        let types = part_types(&refs, 1e-6);
        assert_eq!(types.members, vec![vec![1, 2, 4], vec![0, 3]]);
        assert_eq!(types.type_of, vec![1, 0, 0, 1, 0]);
        // At tolerance 0 only exact copies share a type: the turned ones differ in
        // the last bits, so every part is its own type.
        let exact = [t.clone(), t.clone(), moved(&t, 0.3, [1.0, 1.0], 1)];
        let refs: Vec<&FlatPart> = exact.iter().collect();
        assert_eq!(part_types(&refs, 0.0).members, vec![vec![0, 1], vec![2]]);
    }
}
