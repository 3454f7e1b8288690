//! Grouping nodes into types with a guaranteed tolerance (paper Fig. 19).
//!
//! A type is a representative node; a node belongs to a type when its geometry is
//! within the tolerance of the representative's ([`NodeGeometry::best_shift`]: under
//! some cyclic shift every inclination and every angle around the axis differs by at
//! most the tolerance). Choosing the fewest representatives that reach every node is
//! a minimum dominating set of the *compatibility graph* (an edge joins two nodes
//! within the tolerance of each other; the relation is symmetric), i.e. set cover
//! with one set N\[r\] (r and its neighbours) per candidate representative r.
//!
//! [`standardize`] computes, per connected component of that graph:
//!
//! 1. greedy set cover (take the node reaching most nodes not yet reached, lowest
//!    index on ties; repeat), then drop representatives that became redundant;
//! 2. a lower bound: the larger of a 2-packing (nodes whose sets N\[i\] are pairwise
//!    disjoint: no representative reaches two of them, so each needs its own) and
//!    the fractional bound Σ_j 1 / max_{r ∈ N\[j\]} |N\[r\]| (a feasible solution of
//!    the dual of the set-cover LP);
//! 3. where greedy is above the bound and the component has at most
//!    [`EXACT_MAX_NODES`] nodes, an exact branch and bound (limited to
//!    [`EXACT_MAX_STEPS`] search steps per component and [`EXACT_MAX_TOTAL_STEPS`]
//!    in all; the best cover found is kept either way, and the result says whether
//!    it is proven optimal).
//!
//! First-fit (the previous method: nodes in index order join the first type whose
//! representative is within the tolerance) is computed too, and the result is the
//! smaller of the two, so it never has more types than either. Note: an independent
//! set of the compatibility graph is *not* a lower bound here (one representative can
//! reach two nodes that are not within the tolerance of each other); it is one for
//! groupings that need every pair of a type within the tolerance.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use serde::Serialize;

use crate::types::NodeGeometry;

/// Components above this size are not searched exactly (greedy and the bound only).
pub const EXACT_MAX_NODES: usize = 512;
/// Search steps of the exact branch and bound per component, and in all components of
/// one grouping together (so a wide tolerance on a large mesh stays fast).
pub const EXACT_MAX_STEPS: usize = 20_000;
pub const EXACT_MAX_TOTAL_STEPS: usize = 40_000;
/// The compatibility graph is not built beyond this many edges (all nodes alike at a
/// wide tolerance on a large mesh); first-fit alone is used then.
pub const MAX_EDGES: usize = 20_000_000;

/// How the types of a [`NodeTypes`] were chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Method {
    /// Greedy set cover, improved by the exact search where it ran.
    SetCover,
    /// First-fit had fewer types than set cover (or the graph was too large).
    FirstFit,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::SetCover => "set cover",
            Method::FirstFit => "first-fit",
        }
    }
}

/// Node types: a grouping of nodes with the numbers that say how good it is.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NodeTypes {
    /// Type index (0-based, most frequent type first) per node.
    pub type_of: Vec<u32>,
    /// Per type, the index of its representative node.
    pub representatives: Vec<usize>,
    /// Number of nodes per type.
    pub counts: Vec<usize>,
    /// Per node, the cyclic shift s that matches it to its representative: member k
    /// of the representative (in its counter-clockwise order) corresponds to member
    /// (k + s) mod m of the node.
    pub shift: Vec<usize>,
    /// Per node, its distance to the representative under that shift (degrees).
    pub deviation_deg: Vec<f64>,
    /// Largest of `deviation_deg` (≤ `tolerance_deg`).
    pub max_deviation_deg: f64,
    pub tolerance_deg: f64,
    /// Types that first-fit in node order gives.
    pub first_fit: usize,
    /// Types of greedy set cover (after dropping redundant representatives); `None`
    /// when the compatibility graph was too large to build.
    pub set_cover: Option<usize>,
    /// No grouping at this tolerance has fewer types than this.
    pub lower_bound: usize,
    /// The count is proven minimal (equal to the bound or found by a complete search).
    pub optimal: bool,
    pub method: Method,
}

impl NodeTypes {
    pub fn len(&self) -> usize {
        self.representatives.len()
    }
    pub fn is_empty(&self) -> bool {
        self.representatives.is_empty()
    }
}

fn clean_tolerance(t: f64) -> f64 {
    if t.is_finite() { t.max(0.0) } else { 0.0 }
}

/// Cell index of nodes by valence and the four shift-invariant keys; two nodes within
/// `tol` have every key within `tol`, so with cells at least `tol` wide they are in
/// the same or a neighbouring cell.
struct KeyIndex {
    width: f64,
    cells: HashMap<(usize, [i64; 4]), Vec<u32>>,
}

impl KeyIndex {
    fn new(tol: f64) -> Self {
        // The small margin keeps rounding in k / width from splitting a pair at a
        // cell border.
        Self {
            width: tol * (1.0 + 1e-9) + 1e-9,
            cells: HashMap::new(),
        }
    }
    fn cell(&self, g: &NodeGeometry) -> [i64; 4] {
        g.key().map(|k| (k / self.width).floor() as i64)
    }
    fn insert(&mut self, g: &NodeGeometry, id: u32) {
        let c = self.cell(g);
        self.cells.entry((g.valence(), c)).or_default().push(id);
    }
    /// Ids in the 3^4 cells around `g`'s, in ascending order.
    fn near(&self, g: &NodeGeometry, out: &mut Vec<u32>) {
        out.clear();
        let cell = self.cell(g);
        for n in 0..81 {
            let mut c = cell;
            let mut r = n;
            for x in &mut c {
                *x += r % 3 - 1;
                r /= 3;
            }
            if let Some(ids) = self.cells.get(&(g.valence(), c)) {
                out.extend_from_slice(ids);
            }
        }
        out.sort_unstable();
    }
}

/// First-fit: nodes in index order join the lowest-numbered type whose representative
/// is within `tolerance_deg`, or found a new type. Returns the representatives.
pub fn first_fit(nodes: &[NodeGeometry], tolerance_deg: f64) -> Vec<usize> {
    let tol = clean_tolerance(tolerance_deg);
    let mut index = KeyIndex::new(tol);
    let mut reps: Vec<usize> = Vec::new();
    let mut near = Vec::new();
    for (i, g) in nodes.iter().enumerate() {
        index.near(g, &mut near);
        let found = near.iter().any(|&t| {
            nodes[reps[t as usize]]
                .distance(g)
                .is_some_and(|d| d <= tol)
        });
        if !found {
            index.insert(g, reps.len() as u32);
            reps.push(i);
        }
    }
    reps
}

/// Closed neighbourhoods N\[i\] (i and every node within `tol`, ascending), or `None`
/// beyond [`MAX_EDGES`].
pub fn compatibility_graph(nodes: &[NodeGeometry], tolerance_deg: f64) -> Option<Vec<Vec<u32>>> {
    let tol = clean_tolerance(tolerance_deg);
    let mut index = KeyIndex::new(tol);
    for (i, g) in nodes.iter().enumerate() {
        index.insert(g, i as u32);
    }
    let mut adj: Vec<Vec<u32>> = (0..nodes.len()).map(|i| vec![i as u32]).collect();
    let mut near = Vec::new();
    let mut edges = 0usize;
    for (i, g) in nodes.iter().enumerate() {
        index.near(g, &mut near);
        for &j in near.iter().filter(|&&j| (j as usize) > i) {
            if g.distance(&nodes[j as usize]).is_some_and(|d| d <= tol) {
                adj[i].push(j);
                adj[j as usize].push(i as u32);
                edges += 1;
                if edges > MAX_EDGES {
                    return None;
                }
            }
        }
    }
    for a in &mut adj {
        a.sort_unstable();
    }
    Some(adj)
}

/// Connected components (each ascending), in order of their smallest node.
fn components(adj: &[Vec<u32>]) -> Vec<Vec<u32>> {
    let mut comp = vec![u32::MAX; adj.len()];
    let mut out = Vec::new();
    for s in 0..adj.len() {
        if comp[s] != u32::MAX {
            continue;
        }
        let c = out.len() as u32;
        let mut members = vec![s as u32];
        comp[s] = c;
        let mut k = 0;
        while k < members.len() {
            for &j in &adj[members[k] as usize] {
                if comp[j as usize] == u32::MAX {
                    comp[j as usize] = c;
                    members.push(j);
                }
            }
            k += 1;
        }
        members.sort_unstable();
        out.push(members);
    }
    out
}

/// Greedy set cover on the sets `sets[r]` over elements 0..n (the set covering most
/// uncovered elements, lowest index on ties), then redundant sets dropped
/// ([`drop_redundant`]). Returns the chosen set indices, sorted.
fn greedy_cover(sets: &[Vec<u32>], n: usize) -> Vec<usize> {
    let mut gain: Vec<usize> = sets.iter().map(Vec::len).collect();
    // Who can cover element j: the sets containing it (for N[·] that is N[j] itself,
    // but keep it general).
    let mut covering: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (r, s) in sets.iter().enumerate() {
        for &j in s {
            covering[j as usize].push(r as u32);
        }
    }
    let mut heap: BinaryHeap<(usize, Reverse<usize>)> = gain
        .iter()
        .enumerate()
        .map(|(r, &g)| (g, Reverse(r)))
        .collect();
    let mut covered = vec![false; n];
    let mut left = n;
    let mut chosen = Vec::new();
    while left > 0 {
        let Some((g, Reverse(r))) = heap.pop() else {
            break;
        };
        if g != gain[r] {
            heap.push((gain[r], Reverse(r)));
            continue;
        }
        if g == 0 {
            break;
        }
        chosen.push(r);
        for &j in &sets[r] {
            if !covered[j as usize] {
                covered[j as usize] = true;
                left -= 1;
                for &q in &covering[j as usize] {
                    gain[q as usize] -= 1;
                }
            }
        }
    }
    drop_redundant(sets, n, &mut chosen);
    chosen.sort_unstable();
    chosen
}

/// Removes chosen sets all of whose elements another chosen set also covers
/// (smallest set first, so the larger ones stay).
fn drop_redundant(sets: &[Vec<u32>], n: usize, chosen: &mut Vec<usize>) {
    let mut times = vec![0u32; n];
    for &r in chosen.iter() {
        for &j in &sets[r] {
            times[j as usize] += 1;
        }
    }
    let mut order = chosen.clone();
    order.sort_by_key(|&r| (sets[r].len(), Reverse(r)));
    for r in order {
        if sets[r].iter().all(|&j| times[j as usize] >= 2) {
            for &j in &sets[r] {
                times[j as usize] -= 1;
            }
            chosen.retain(|&x| x != r);
        }
    }
}

/// Lower bound on the sets needed to cover 0..n (see the module doc).
fn cover_lower_bound(sets: &[Vec<u32>], n: usize) -> usize {
    if n == 0 {
        return 0;
    }
    let mut covering: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (r, s) in sets.iter().enumerate() {
        for &j in s {
            covering[j as usize].push(r as u32);
        }
    }
    // 2-packing: elements whose covering sets are pairwise disjoint, greedily from
    // the elements with the fewest and smallest covering sets.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&j| {
        (
            covering[j].len(),
            covering[j]
                .iter()
                .map(|&r| sets[r as usize].len())
                .sum::<usize>(),
            j,
        )
    });
    let mut used = vec![false; sets.len()];
    let mut packing = 0usize;
    for j in order {
        if covering[j].iter().all(|&r| !used[r as usize]) {
            packing += 1;
            for &r in &covering[j] {
                used[r as usize] = true;
            }
        }
    }
    // Dual-feasible y_j = 1 / (largest set covering j): every set's y-sum is ≤ 1.
    let fractional: f64 = covering
        .iter()
        .map(|c| {
            let m = c.iter().map(|&r| sets[r as usize].len()).max().unwrap_or(1);
            1.0 / m as f64
        })
        .sum();
    // The y-sum is a sum of n terms each with relative error ≤ 1 ulp: shave 1e-9 so
    // rounding cannot push an integral sum over the next integer.
    let fractional = (fractional - 1e-9).ceil().max(1.0) as usize;
    packing.max(fractional)
}

/// Exact minimum set cover of 0..n by branch and bound, starting from the cover
/// `best` (kept if nothing better is found). Returns (cover, proven optimal).
fn exact_cover(
    sets: &[Vec<u32>],
    n: usize,
    best: Vec<usize>,
    lower: usize,
    budget: &mut usize,
) -> (Vec<usize>, bool) {
    let words = n.div_ceil(64);
    let bits: Vec<Vec<u64>> = sets
        .iter()
        .map(|s| {
            let mut b = vec![0u64; words];
            for &j in s {
                b[j as usize / 64] |= 1 << (j % 64);
            }
            b
        })
        .collect();
    let mut covering: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (r, s) in sets.iter().enumerate() {
        for &j in s {
            covering[j as usize].push(r as u32);
        }
    }
    let mut uncovered = vec![0u64; words];
    for j in 0..n {
        uncovered[j / 64] |= 1 << (j % 64);
    }
    struct Search<'a> {
        bits: &'a [Vec<u64>],
        covering: &'a [Vec<u32>],
        best: Vec<usize>,
        lower: usize,
        steps: usize,
        max_steps: usize,
        complete: bool,
    }
    fn gain(a: &[u64], b: &[u64]) -> u32 {
        a.iter().zip(b).map(|(x, y)| (x & y).count_ones()).sum()
    }
    impl Search<'_> {
        fn run(&mut self, uncovered: &mut Vec<u64>, chosen: &mut Vec<usize>) {
            if self.best.len() <= self.lower {
                return; // proven optimal already
            }
            self.steps += 1;
            if self.steps > self.max_steps {
                self.complete = false;
                return;
            }
            let left: u32 = uncovered.iter().map(|w| w.count_ones()).sum();
            if left == 0 {
                if chosen.len() < self.best.len() {
                    self.best = chosen.clone();
                }
                return;
            }
            // Bound: every further set covers at most `max_gain` new elements, and
            // the element with the fewest candidates needs one of them.
            let mut pick = usize::MAX;
            let mut pick_count = usize::MAX;
            let mut max_gain = 0u32;
            for (w, &word) in uncovered.iter().enumerate() {
                let mut word = word;
                while word != 0 {
                    let j = w * 64 + word.trailing_zeros() as usize;
                    word &= word - 1;
                    let c = self.covering[j].len();
                    if c < pick_count {
                        pick_count = c;
                        pick = j;
                    }
                }
            }
            let mut cands: Vec<(u32, usize)> = self.covering[pick]
                .iter()
                .map(|&r| (gain(&self.bits[r as usize], uncovered), r as usize))
                .collect();
            for b in self.bits {
                max_gain = max_gain.max(gain(b, uncovered));
            }
            let need = left.div_ceil(max_gain.max(1)) as usize;
            if chosen.len() + need >= self.best.len() {
                return;
            }
            cands.sort_by_key(|&(g, r)| (Reverse(g), r));
            for (_, r) in cands {
                let saved = uncovered.clone();
                for (u, b) in uncovered.iter_mut().zip(&self.bits[r]) {
                    *u &= !b;
                }
                chosen.push(r);
                self.run(uncovered, chosen);
                chosen.pop();
                *uncovered = saved;
                if !self.complete || self.best.len() <= self.lower {
                    return;
                }
            }
        }
    }
    let mut s = Search {
        bits: &bits,
        covering: &covering,
        best,
        lower,
        steps: 0,
        max_steps: EXACT_MAX_STEPS.min(*budget),
        complete: true,
    };
    s.run(&mut uncovered, &mut Vec::new());
    *budget = budget.saturating_sub(s.steps);
    let optimal = s.complete || s.best.len() <= lower;
    let mut best = s.best;
    best.sort_unstable();
    (best, optimal)
}

/// Representatives by set cover on `adj`, with the lower bound and whether optimal.
fn set_cover_representatives(adj: &[Vec<u32>]) -> (Vec<usize>, usize, usize, bool) {
    let mut reps = Vec::new();
    let mut greedy_total = 0usize;
    let mut lower = 0usize;
    let mut optimal = true;
    let mut budget = EXACT_MAX_TOTAL_STEPS;
    for comp in components(adj) {
        // Local numbering of the component.
        let local: HashMap<u32, u32> = comp
            .iter()
            .enumerate()
            .map(|(k, &g)| (g, k as u32))
            .collect();
        let sets: Vec<Vec<u32>> = comp
            .iter()
            .map(|&g| adj[g as usize].iter().map(|j| local[j]).collect())
            .collect();
        let n = comp.len();
        let greedy = greedy_cover(&sets, n);
        greedy_total += greedy.len();
        let lb = cover_lower_bound(&sets, n).min(greedy.len());
        let (cover, proven) = if greedy.len() <= lb {
            (greedy, true)
        } else if n <= EXACT_MAX_NODES {
            exact_cover(&sets, n, greedy, lb, &mut budget)
        } else {
            (greedy, false)
        };
        lower += if proven { cover.len() } else { lb };
        optimal &= proven;
        reps.extend(cover.into_iter().map(|k| comp[k] as usize));
    }
    reps.sort_unstable();
    (reps, greedy_total, lower, optimal)
}

/// Groups `nodes` into types within `tolerance_deg` (see the module doc): never more
/// types than first-fit or greedy set cover, with a lower bound on the minimum.
///
/// Every node is assigned to the nearest representative (ties: the lower type
/// index; a representative to its own type), so `deviation_deg[i] ≤ tolerance_deg`.
/// Types are numbered by decreasing count, then by representative index.
pub fn standardize(nodes: &[NodeGeometry], tolerance_deg: f64) -> NodeTypes {
    let tol = clean_tolerance(tolerance_deg);
    let ff = first_fit(nodes, tol);
    let (reps, set_cover, lower_bound, optimal, method) = match compatibility_graph(nodes, tol) {
        Some(adj) => {
            let (reps, greedy, lower, optimal) = set_cover_representatives(&adj);
            if ff.len() < reps.len() {
                (ff.clone(), Some(greedy), lower, false, Method::FirstFit)
            } else {
                (reps, Some(greedy), lower, optimal, Method::SetCover)
            }
        }
        // Without the graph the only bound is trivial: one type per valence present.
        None => {
            let mut valences: Vec<usize> = nodes.iter().map(NodeGeometry::valence).collect();
            valences.sort_unstable();
            valences.dedup();
            (ff.clone(), None, valences.len(), false, Method::FirstFit)
        }
    };
    assign(
        nodes,
        tol,
        reps,
        ff.len(),
        set_cover,
        lower_bound,
        optimal,
        method,
    )
}

/// [`standardize`] at every tolerance of `tolerances_deg` (in the given order), with
/// counts that never rise with the tolerance: a grouping valid at a smaller tolerance
/// is valid at a larger one, so each result is the better of its own grouping and the
/// best one at any smaller tolerance (regrouped at the larger tolerance).
pub fn standardize_sweep(nodes: &[NodeGeometry], tolerances_deg: &[f64]) -> Vec<NodeTypes> {
    let mut order: Vec<usize> = (0..tolerances_deg.len()).collect();
    order.sort_by(|&a, &b| tolerances_deg[a].total_cmp(&tolerances_deg[b]));
    let mut out: Vec<Option<NodeTypes>> = vec![None; tolerances_deg.len()];
    let mut best: Option<NodeTypes> = None;
    for k in order {
        let own = standardize(nodes, tolerances_deg[k]);
        let t = match &best {
            Some(b) if b.len() < own.len() => {
                let mut reps = b.representatives.clone();
                reps.sort_unstable();
                assign(
                    nodes,
                    own.tolerance_deg,
                    reps,
                    own.first_fit,
                    own.set_cover,
                    own.lower_bound,
                    false,
                    b.method,
                )
            }
            _ => own,
        };
        best = Some(t.clone());
        out[k] = Some(t);
    }
    out.into_iter()
        .map(|t| t.expect("every tolerance"))
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn assign(
    nodes: &[NodeGeometry],
    tol: f64,
    reps: Vec<usize>,
    first_fit: usize,
    set_cover: Option<usize>,
    lower_bound: usize,
    optimal: bool,
    method: Method,
) -> NodeTypes {
    let mut index = KeyIndex::new(tol);
    for (t, &r) in reps.iter().enumerate() {
        index.insert(&nodes[r], t as u32);
    }
    let mut rep_type: HashMap<usize, u32> = HashMap::new();
    for (t, &r) in reps.iter().enumerate() {
        rep_type.insert(r, t as u32);
    }
    let mut near = Vec::new();
    let mut pre: Vec<(u32, usize, f64)> = Vec::with_capacity(nodes.len());
    for (i, g) in nodes.iter().enumerate() {
        if let Some(&t) = rep_type.get(&i) {
            pre.push((t, 0, 0.0));
            continue;
        }
        index.near(g, &mut near);
        let best = near
            .iter()
            .filter_map(|&t| {
                let (s, d) = nodes[reps[t as usize]].best_shift(g)?;
                (d <= tol).then_some((t, s, d))
            })
            .min_by(|a, b| a.2.total_cmp(&b.2).then(a.0.cmp(&b.0)));
        // Every node is reached by construction (a cover); the expect documents it.
        pre.push(best.expect("every node is within the tolerance of a representative"));
    }
    let mut counts = vec![0usize; reps.len()];
    for p in &pre {
        counts[p.0 as usize] += 1;
    }
    let mut order: Vec<usize> = (0..reps.len()).collect();
    order.sort_by_key(|&t| (Reverse(counts[t]), reps[t]));
    let mut renumber = vec![0u32; reps.len()];
    for (new, &old) in order.iter().enumerate() {
        renumber[old] = new as u32;
    }
    let max_dev = pre.iter().map(|p| p.2).fold(0.0, f64::max);
    NodeTypes {
        type_of: pre.iter().map(|p| renumber[p.0 as usize]).collect(),
        representatives: order.iter().map(|&t| reps[t]).collect(),
        counts: order.iter().map(|&t| counts[t]).collect(),
        shift: pre.iter().map(|p| p.1).collect(),
        deviation_deg: pre.iter().map(|p| p.2).collect(),
        max_deviation_deg: max_dev,
        tolerance_deg: tol,
        first_fit,
        set_cover,
        lower_bound,
        optimal,
        method,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geo(gaps: &[f64], inc: &[f64]) -> NodeGeometry {
        NodeGeometry {
            gaps_deg: gaps.to_vec(),
            inclinations_deg: inc.to_vec(),
        }
    }

    fn random_nodes(n: usize, spread: f64, seed: u64) -> Vec<NodeGeometry> {
        let mut s = seed;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let mut gaps: Vec<f64> = (0..3).map(|_| 120.0 + spread * (rnd() - 0.5)).collect();
                let sum: f64 = gaps.iter().sum();
                gaps.iter_mut().for_each(|g| *g *= 360.0 / sum);
                let inc: Vec<f64> = (0..3).map(|_| 90.0 + spread * (rnd() - 0.5)).collect();
                geo(&gaps, &inc)
            })
            .collect()
    }

    /// Smallest dominating set by enumerating subsets in order of size.
    fn brute_force_minimum(adj: &[Vec<u32>]) -> usize {
        let n = adj.len();
        let masks: Vec<u32> = adj
            .iter()
            .map(|a| a.iter().fold(0u32, |m, &j| m | 1 << j))
            .collect();
        let full = (1u32 << n) - 1;
        (0..=full)
            .filter(|&s| {
                (0..n)
                    .filter(|&r| s >> r & 1 == 1)
                    .fold(0u32, |m, r| m | masks[r])
                    == full
            })
            .map(u32::count_ones)
            .min()
            .unwrap() as usize
    }

    #[test]
    fn exact_search_finds_the_minimum_and_bounds_hold() {
        // 14 nodes: 2^14 subsets are enumerated for the true minimum.
        let mut improved = 0;
        for seed in 0..60 {
            let nodes = random_nodes(14, 6.0, seed);
            for tol in [0.8, 1.5, 2.5] {
                let adj = compatibility_graph(&nodes, tol).unwrap();
                let minimum = brute_force_minimum(&adj);
                let t = standardize(&nodes, tol);
                assert!(t.optimal, "14 nodes are searched completely");
                assert_eq!(t.len(), minimum, "seed {seed}, tolerance {tol}");
                assert!(t.lower_bound <= minimum);
                assert!(t.len() <= t.first_fit && t.len() <= t.set_cover.unwrap());
                improved += usize::from(t.len() < t.first_fit);
                for (i, g) in nodes.iter().enumerate() {
                    let r = &nodes[t.representatives[t.type_of[i] as usize]];
                    assert!(r.distance(g).unwrap() <= tol);
                }
            }
        }
        // The search must actually beat first-fit on some of these instances.
        assert!(improved > 0);
    }

    #[test]
    fn greedy_cover_and_bound_on_a_path() {
        // A path 0-1-2-...-9 (a chain of nodes 1° apart at tolerance 1°): the
        // minimum dominating set has ceil(10 / 3) = 4 nodes; every closed
        // neighbourhood has ≤ 3 nodes, so the fractional bound is 10/3 → 4.
        let nodes: Vec<NodeGeometry> = (0..10)
            .map(|i| geo(&[120.0 + i as f64, 120.0, 120.0 - i as f64], &[90.0; 3]))
            .collect();
        let t = standardize(&nodes, 1.0);
        assert_eq!(t.lower_bound, 4);
        assert_eq!(t.len(), 4);
        assert!(t.optimal);
        // First-fit takes 0, 2, 4, 6, 8: five types.
        assert_eq!(t.first_fit, 5);
    }

    #[test]
    fn types_are_numbered_by_count_and_shifts_match() {
        let base = geo(&[100.0, 120.0, 140.0], &[80.0, 90.0, 100.0]);
        let rotated = geo(&[120.0, 140.0, 100.0], &[90.0, 100.0, 80.0]);
        let other = geo(&[180.0, 90.0, 90.0], &[90.0; 3]);
        let nodes = vec![other.clone(), base.clone(), rotated, base];
        let t = standardize(&nodes, 0.1);
        assert_eq!(t.len(), 2);
        assert_eq!(t.counts, vec![3, 1]);
        assert_eq!(t.type_of[0], 1);
        for i in 1..4 {
            let r = &nodes[t.representatives[0]];
            let s = t.shift[i];
            for k in 0..3 {
                assert_eq!(r.gaps_deg[k], nodes[i].gaps_deg[(k + s) % 3]);
            }
        }
    }
}
