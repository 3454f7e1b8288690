//! Constrained curves of Φ: its boundary loops and, optionally, its crease (feature)
//! edges, split at corners into curves that vertices slide along.
//!
//! A corner is a curve vertex where the curve turns by more than the corner angle,
//! measured between the curve points about half a target edge length before and after
//! it (so the zigzag of a scanned boundary, whose single edges turn a lot, is not a
//! corner, while a rectangle's corner is), or where other than two constrained edges
//! meet. Corners stay where they are; every other curve vertex is projected onto its own
//! curve only, so that it cannot jump to a neighbouring loop or crease.

use crate::halfedge::{HalfEdgeMesh, NONE, next, prev};
use glam::DVec3;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::Polyline;

/// Edges whose faces meet at more than this dihedral angle (degrees) are folds of the
/// input, never creases.
const CREASE_MAX_ANGLE: f64 = 150.0;

/// The constrained curves of the input mesh.
pub struct Curves {
    pub polylines: Vec<Polyline>,
    /// Input vertices that are corners.
    pub corners: Vec<u32>,
}

impl std::fmt::Debug for Curves {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Curves({} curves, {} corners)",
            self.polylines.len(),
            self.corners.len()
        )
    }
}

impl Curves {
    /// Closest point of curve `c` to `p`.
    pub fn project(&self, c: u32, p: DVec3) -> DVec3 {
        self.polylines[c as usize]
            .project_local_point(p, false)
            .point
    }
}

/// Marks boundary and feature edges of `m` (the input mesh, just built) as constrained,
/// finds corners and curves, and sets `m.curve`, `m.vcurve` and `m.corner`.
pub fn build(
    m: &mut HalfEdgeMesh,
    feature_angle: Option<f64>,
    corner_angle: f64,
    scale: f64,
) -> Curves {
    let nh = m.n_halfedges();
    let nv = m.pos.len();
    // Constrained undirected edges as representative half-edges.
    let mut constrained: Vec<u32> = Vec::new();
    let mut features: Vec<u32> = Vec::new();
    // Dihedral angle per half-edge (NaN on the boundary).
    let dihedral: Vec<f64> = (0..nh)
        .map(|h| {
            let o = m.opp[h as usize];
            if o == NONE {
                return f64::NAN;
            }
            let n0 = m.face_normal((h / 3) as usize).normalize_or_zero();
            let n1 = m.face_normal((o / 3) as usize).normalize_or_zero();
            n0.dot(n1).clamp(-1.0, 1.0).acos()
        })
        .collect();
    // A crease candidate bends by more than the feature angle, but not as a fold: faces
    // folded onto each other (near 180°) are a defect of the input.
    let candidate = |h: u32, fa: f64| {
        let d = dihedral[h as usize];
        d > fa && d < CREASE_MAX_ANGLE.to_radians()
    };
    for h in 0..nh {
        let o = m.opp[h as usize];
        if o == NONE {
            constrained.push(h);
        } else if let Some(fa) = feature_angle
            && h < o
            && candidate(h, fa)
        {
            // A crease separates two sides that are smooth next to it: every other edge
            // of both faces is smooth (below half the feature angle), a candidate itself
            // (creases meeting at a corner) or on the boundary. A crumpled mesh bends
            // by all angles everywhere and has no creases.
            let sides_smooth = [h, o].iter().all(|&f| {
                [next(f), prev(f)].iter().all(|&e| {
                    let d = dihedral[e as usize];
                    d.is_nan() || d < 0.5 * fa || candidate(e, fa)
                })
            });
            if sides_smooth {
                features.push(h);
            }
        }
    }
    // Crease pieces shorter than four target edges (a kink, not a feature line) are
    // dropped: the remesher could not keep them without tiny edges. A piece with ends
    // and junctions needs two target edges per end or junction too: a scan's fold
    // crumples into a tangle of short crease edges, each end and junction of which
    // would be a corner, several within one edge length, pinning slivers between them
    // (a feature line has two ends, a box's edges 8 junctions on 12 target lengths).
    if !features.is_empty() {
        let mut parent: Vec<u32> = (0..nv as u32).collect();
        fn root(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                parent[x as usize] = parent[parent[x as usize] as usize];
                x = parent[x as usize];
            }
            x
        }
        let mut degree = vec![0u32; nv];
        for &h in &features {
            let (a, b) = (m.from(h), m.to(h));
            degree[a as usize] += 1;
            degree[b as usize] += 1;
            let (a, b) = (root(&mut parent, a), root(&mut parent, b));
            if a != b {
                parent[a as usize] = b;
            }
        }
        let mut length = vec![0.0f64; nv];
        let mut knots = vec![0usize; nv];
        for &h in &features {
            let r = root(&mut parent, m.from(h)) as usize;
            length[r] += (m.pos[m.from(h) as usize] - m.pos[m.to(h) as usize]).length();
        }
        for v in 0..nv {
            if degree[v] != 0 && degree[v] != 2 {
                knots[root(&mut parent, v as u32) as usize] += 1;
            }
        }
        for &h in &features {
            let r = root(&mut parent, m.from(h)) as usize;
            if length[r] >= scale * 4f64.max(2.0 * knots[r] as f64) {
                constrained.push(h);
            }
        }
    }
    // Adjacency of the constrained graph.
    let mut adj: Vec<Vec<(u32, u32)>> = vec![Vec::new(); nv];
    for &h in &constrained {
        let (a, b) = (m.from(h), m.to(h));
        adj[a as usize].push((b, h));
        adj[b as usize].push((a, h));
    }
    for l in adj.iter_mut() {
        l.sort_unstable();
    }
    let mut is_corner = vec![false; nv];
    for v in 0..nv {
        let d = adj[v].len();
        if d != 0 && d != 2 {
            is_corner[v] = true;
        }
    }
    // Turning angle at the scale of half a target edge.
    let walk = |start: u32, first: u32, is_corner: &[bool]| -> DVec3 {
        let p0 = m.pos[start as usize];
        let (mut prev, mut cur) = (start, first);
        let mut steps = 0;
        loop {
            let pc = m.pos[cur as usize];
            if (pc - p0).length() >= 0.5 * scale || is_corner[cur as usize] || steps > 64 {
                return pc;
            }
            let nb = &adj[cur as usize];
            if nb.len() != 2 {
                return pc;
            }
            let nxt = if nb[0].0 == prev { nb[1].0 } else { nb[0].0 };
            if nxt == start {
                return pc;
            }
            prev = cur;
            cur = nxt;
            steps += 1;
        }
    };
    let base_corner = is_corner.clone();
    let mut turn = vec![0.0f64; nv];
    for v in 0..nv {
        if adj[v].len() == 2 && !base_corner[v] {
            let p = m.pos[v];
            let qa = walk(v as u32, adj[v][0].0, &base_corner);
            let qb = walk(v as u32, adj[v][1].0, &base_corner);
            let (d0, d1) = ((p - qa).normalize_or_zero(), (qb - p).normalize_or_zero());
            turn[v] = d0.dot(d1).clamp(-1.0, 1.0).acos();
        }
    }
    // Corners: turns above the angle that are the largest within one edge length
    // (two corners closer than that would leave a tiny edge between them).
    for v in 0..nv {
        if adj[v].len() != 2 || base_corner[v] || turn[v] <= corner_angle {
            continue;
        }
        let mut is_max = true;
        for &(first, _) in &adj[v] {
            let (mut prev, mut cur) = (v as u32, first);
            for _ in 0..64 {
                if (m.pos[cur as usize] - m.pos[v]).length() >= scale || base_corner[cur as usize] {
                    break;
                }
                // Ties go to the smaller index, so exactly one vertex of a plateau wins.
                if turn[cur as usize] > turn[v]
                    || (turn[cur as usize] == turn[v] && (cur as usize) < v)
                {
                    is_max = false;
                    break;
                }
                let nb = &adj[cur as usize];
                if nb.len() != 2 {
                    break;
                }
                let nxt = if nb[0].0 == prev { nb[1].0 } else { nb[0].0 };
                prev = cur;
                cur = nxt;
                if cur == v as u32 {
                    break;
                }
            }
            if !is_max {
                break;
            }
        }
        if is_max {
            is_corner[v] = true;
        }
    }
    // Chains between corners (closed loops without a corner are one curve).
    let mut edge_curve = vec![NONE; nh as usize];
    let mut polylines = Vec::new();
    let mut vcurve = vec![NONE; nv];
    let trace =
        |start: u32, first: (u32, u32), edge_curve: &mut [u32], id: u32, vcurve: &mut [u32]| {
            let mut pts = vec![m.pos[start as usize]];
            let (mut prev, (mut cur, mut h)) = (start, first);
            loop {
                edge_curve[h as usize] = id;
                pts.push(m.pos[cur as usize]);
                if is_corner[cur as usize] || cur == start {
                    break;
                }
                vcurve[cur as usize] = id;
                let nb = &adj[cur as usize];
                let nxt = if nb[0].0 == prev { nb[1] } else { nb[0] };
                prev = cur;
                cur = nxt.0;
                h = nxt.1;
            }
            if !is_corner[start as usize] {
                vcurve[start as usize] = id;
            }
            Polyline::new(pts, None)
        };
    for v in 0..nv as u32 {
        if !is_corner[v as usize] {
            continue;
        }
        for &(w, h) in &adj[v as usize] {
            if edge_curve[h as usize] == NONE {
                let id = polylines.len() as u32;
                polylines.push(trace(v, (w, h), &mut edge_curve, id, &mut vcurve));
            }
        }
    }
    for v in 0..nv as u32 {
        if adj[v as usize].len() == 2 && vcurve[v as usize] == NONE && !is_corner[v as usize] {
            let id = polylines.len() as u32;
            let first = adj[v as usize][0];
            polylines.push(trace(v, first, &mut edge_curve, id, &mut vcurve));
        }
    }
    for h in 0..nh as usize {
        let o = m.opp[h];
        let c = if edge_curve[h] != NONE {
            edge_curve[h]
        } else if o != NONE {
            edge_curve[o as usize]
        } else {
            NONE
        };
        m.curve[h] = c;
    }
    m.vcurve = vcurve;
    m.corner = is_corner.clone();
    let corners = (0..nv as u32).filter(|&v| is_corner[v as usize]).collect();
    Curves { polylines, corners }
}
