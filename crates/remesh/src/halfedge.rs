//! A mutable triangle mesh with face-indexed half-edges: split, collapse and flip in
//! O(valence), as the remeshing passes need.
//!
//! Face `f` owns half-edges `3f`, `3f+1`, `3f+2`; half-edge `3f+k` runs from corner `k` to
//! corner `k+1` of `tri[f]`. `opp[h]` is the twin in the neighbouring face, [`NONE`] on
//! the boundary. `vhe[v]` is an outgoing half-edge of `v`; for a boundary vertex it is
//! the one on the boundary, so that rotating from it ([`HalfEdgeMesh::outgoing`]) visits
//! every face around `v` once. Deleted faces and vertices stay in the arrays (flagged)
//! until [`HalfEdgeMesh::compact`].

use glam::DVec3;

pub const NONE: u32 = u32::MAX;

#[inline]
pub fn next(h: u32) -> u32 {
    if h % 3 == 2 { h - 2 } else { h + 1 }
}

#[inline]
pub fn prev(h: u32) -> u32 {
    if h.is_multiple_of(3) { h + 2 } else { h - 1 }
}

#[derive(Debug, Clone)]
pub struct HalfEdgeMesh {
    pub pos: Vec<DVec3>,
    pub tri: Vec<[u32; 3]>,
    pub opp: Vec<u32>,
    pub vhe: Vec<u32>,
    pub face_dead: Vec<bool>,
    pub vert_dead: Vec<bool>,
    /// Per half-edge: the constrained curve (boundary or feature) the edge lies on, or NONE.
    pub curve: Vec<u32>,
    /// Per vertex: the curve the vertex slides on, or NONE (free vertex or corner).
    pub vcurve: Vec<u32>,
    /// Per vertex: fixed in place (a corner of a curve).
    pub corner: Vec<bool>,
    /// Per vertex: target edge length there.
    pub size: Vec<f64>,
}

impl HalfEdgeMesh {
    /// Builds the structure from a manifold, consistently oriented triangle list (the
    /// caller has checked it with `cpmesh_mesh::Topology`).
    pub fn new(pos: Vec<DVec3>, tri: Vec<[u32; 3]>) -> HalfEdgeMesh {
        let nh = tri.len() * 3;
        let mut keys: Vec<(u64, u32)> = Vec::with_capacity(nh);
        for (f, t) in tri.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let key = (u64::from(a.min(b)) << 32) | u64::from(a.max(b));
                keys.push((key, (3 * f + k) as u32));
            }
        }
        keys.sort_unstable();
        let mut opp = vec![NONE; nh];
        let mut i = 0;
        while i < keys.len() {
            if i + 1 < keys.len() && keys[i + 1].0 == keys[i].0 {
                let (h0, h1) = (keys[i].1, keys[i + 1].1);
                opp[h0 as usize] = h1;
                opp[h1 as usize] = h0;
                i += 2;
            } else {
                i += 1;
            }
        }
        let nv = pos.len();
        let mut m = HalfEdgeMesh {
            pos,
            tri,
            opp,
            vhe: vec![NONE; nv],
            face_dead: Vec::new(),
            vert_dead: vec![false; nv],
            curve: vec![NONE; nh],
            vcurve: vec![NONE; nv],
            corner: vec![false; nv],
            size: vec![0.0; nv],
        };
        m.face_dead = vec![false; m.tri.len()];
        for h in 0..nh as u32 {
            let v = m.from(h) as usize;
            if m.vhe[v] == NONE || m.opp[h as usize] == NONE {
                m.vhe[v] = h;
            }
        }
        for v in 0..nv {
            if m.vhe[v] == NONE {
                m.vert_dead[v] = true;
            }
        }
        m
    }

    #[inline]
    pub fn from(&self, h: u32) -> u32 {
        self.tri[(h / 3) as usize][(h % 3) as usize]
    }

    #[inline]
    pub fn to(&self, h: u32) -> u32 {
        self.tri[(h / 3) as usize][((h % 3 + 1) % 3) as usize]
    }

    #[inline]
    pub fn n_halfedges(&self) -> u32 {
        (self.tri.len() * 3) as u32
    }

    #[inline]
    pub fn is_boundary_vertex(&self, v: u32) -> bool {
        self.opp[self.vhe[v as usize] as usize] == NONE
    }

    /// Whether the edge of `h` is constrained (boundary or feature curve).
    #[inline]
    pub fn is_constrained(&self, h: u32) -> bool {
        self.opp[h as usize] == NONE || self.curve[h as usize] != NONE
    }

    /// Outgoing half-edges of `v` in rotation order, starting at `vhe[v]`.
    pub fn outgoing(&self, v: u32, out: &mut Vec<u32>) {
        out.clear();
        let start = self.vhe[v as usize];
        let mut h = start;
        loop {
            out.push(h);
            let p = self.opp[prev(h) as usize];
            if p == NONE || p == start || out.len() > 1000 {
                break;
            }
            h = p;
        }
    }

    /// Neither on a curve (boundary or crease) nor a corner: a vertex the passes may
    /// move or remove freely.
    pub fn is_free_vertex(&self, v: u32) -> bool {
        self.vcurve[v as usize] == NONE && !self.corner[v as usize] && !self.is_boundary_vertex(v)
    }

    pub fn valence(&self, v: u32) -> usize {
        let mut n = 0;
        let start = self.vhe[v as usize];
        let mut h = start;
        loop {
            n += 1;
            let p = self.opp[prev(h) as usize];
            if p == NONE {
                return n + 1;
            }
            if p == start || n > 1000 {
                return n;
            }
            h = p;
        }
    }

    /// Neighbour vertices of `v` (for a boundary vertex the last one is the boundary
    /// predecessor).
    pub fn neighbours(&self, v: u32, out: &mut Vec<u32>) {
        out.clear();
        let start = self.vhe[v as usize];
        let mut h = start;
        loop {
            out.push(self.to(h));
            let p = self.opp[prev(h) as usize];
            if p == NONE {
                out.push(self.from(prev(h)));
                return;
            }
            if p == start || out.len() > 1000 {
                return;
            }
            h = p;
        }
    }

    /// Re-establishes the invariant of `vhe[v]` from any valid outgoing seed.
    pub fn fix_vhe(&mut self, v: u32, seed: u32) {
        let mut h = seed;
        let mut steps = 0;
        loop {
            let o = self.opp[h as usize];
            if o == NONE {
                break;
            }
            let hh = next(o);
            if hh == seed || steps > 1000 {
                break;
            }
            h = hh;
            steps += 1;
        }
        self.vhe[v as usize] = h;
    }

    fn set_opp(&mut self, h: u32, o: u32) {
        self.opp[h as usize] = o;
        if o != NONE {
            self.opp[o as usize] = h;
        }
    }

    pub fn face_normal(&self, f: usize) -> DVec3 {
        let [a, b, c] = self.tri[f].map(|v| self.pos[v as usize]);
        (b - a).cross(c - a)
    }

    /// Splits the edge of `h` at `p`; returns the new vertex.
    pub fn split(&mut self, h: u32, p: DVec3, size: f64) -> u32 {
        let m = self.pos.len() as u32;
        self.pos.push(p);
        self.vhe.push(NONE);
        self.vert_dead.push(false);
        self.vcurve.push(NONE);
        self.corner.push(false);
        self.size.push(size);
        let o = self.opp[h as usize];
        let (a, b) = (self.from(h), self.to(h));
        let curve_h = self.curve[h as usize];
        // Face f = (a, b, c) → (a, m, c) + new F = (m, b, c).
        let f = (h / 3) as usize;
        let k = h % 3;
        let c = self.tri[f][((k + 2) % 3) as usize];
        let hn = next(h);
        let x_bc = self.opp[hn as usize];
        let curve_bc = self.curve[hn as usize];
        self.tri[f][((k + 1) % 3) as usize] = m;
        let ff = self.tri.len() as u32;
        self.tri.push([m, b, c]);
        self.face_dead.push(false);
        self.opp.extend([NONE; 3]);
        self.curve.extend([curve_h, curve_bc, NONE]);
        let (f0, f1, f2) = (3 * ff, 3 * ff + 1, 3 * ff + 2);
        self.curve[hn as usize] = NONE;
        self.set_opp(f1, x_bc);
        self.set_opp(f2, hn);
        if o != NONE {
            // Face g = (b, a, d) → (b, m, d) + new G = (m, a, d).
            let g = (o / 3) as usize;
            let j = o % 3;
            let d = self.tri[g][((j + 2) % 3) as usize];
            let on = next(o);
            let y_ad = self.opp[on as usize];
            let curve_o = self.curve[o as usize];
            let curve_ad = self.curve[on as usize];
            self.tri[g][((j + 1) % 3) as usize] = m;
            let gg = self.tri.len() as u32;
            self.tri.push([m, a, d]);
            self.face_dead.push(false);
            self.opp.extend([NONE; 3]);
            self.curve.extend([curve_o, curve_ad, NONE]);
            let (g0, g1, g2) = (3 * gg, 3 * gg + 1, 3 * gg + 2);
            self.curve[on as usize] = NONE;
            self.set_opp(g1, y_ad);
            self.set_opp(g2, on);
            self.set_opp(h, g0);
            self.set_opp(f0, o);
            self.fix_vhe(d, prev(o));
        } else {
            self.opp[h as usize] = NONE;
            self.opp[f0 as usize] = NONE;
        }
        self.fix_vhe(a, h);
        self.fix_vhe(b, f1);
        self.fix_vhe(m, f0);
        self.fix_vhe(c, prev(h));
        m
    }

    /// Whether the edge of `h` (a → b) can be collapsed so that `a` disappears into `b`
    /// combinatorially: the link condition, and no constrained edge in the two faces
    /// other than the collapsed one.
    pub fn collapse_ok(&self, h: u32, scratch: &mut (Vec<u32>, Vec<u32>)) -> bool {
        let o = self.opp[h as usize];
        // A crease edge in a face of an unconstrained edge may stay: the collapse merges
        // it with the face's other edge, which takes its curve (see
        // [`HalfEdgeMesh::collapse`]; the caller keeps the crease end in place, see
        // [`HalfEdgeMesh::collapse_keeps_creases`]). Boundary edges, two constrained edges in one face, or
        // a constrained collapsed edge with another constrained edge: refused.
        let free_edge = !self.is_constrained(h);
        for f in [h, o] {
            if f == NONE {
                continue;
            }
            let (en, ep) = (next(f), prev(f));
            let (cn, cp) = (self.is_constrained(en), self.is_constrained(ep));
            let boundary = self.opp[en as usize] == NONE || self.opp[ep as usize] == NONE;
            if boundary || (cn && cp) || ((cn || cp) && !free_edge) {
                return false;
            }
        }
        let (a, b) = (self.from(h), self.to(h));
        let c = self.to(next(h));
        let d = if o != NONE {
            Some(self.to(next(o)))
        } else {
            None
        };
        if Some(c) == d {
            return false;
        }
        self.neighbours(a, &mut scratch.0);
        self.neighbours(b, &mut scratch.1);
        let common = scratch.0.iter().filter(|x| scratch.1.contains(x)).count();
        if common != if d.is_some() { 2 } else { 1 } {
            return false;
        }
        // The third vertices must keep valence ≥ 3.
        if self.valence(c) <= 3 && !self.is_boundary_vertex(c) {
            return false;
        }
        if let Some(d) = d
            && self.valence(d) <= 3
            && !self.is_boundary_vertex(d)
        {
            return false;
        }
        // An interior edge between two boundary vertices would pinch the surface.
        if o != NONE && self.is_boundary_vertex(a) && self.is_boundary_vertex(b) {
            return false;
        }
        // A boundary loop of three edges would close up.
        if o == NONE {
            let mut n = 0;
            let mut v = b;
            while v != a && n < 4 {
                v = self.to(self.vhe[v as usize]);
                n += 1;
            }
            if n < 3 {
                return false;
            }
        }
        true
    }

    /// Whether collapsing the edge of `h` (a → b) with the survivor at the position of
    /// `a` (`keep_a`) or `b` keeps every crease edge of the two removed faces where it
    /// is: such an edge must end at the vertex whose position survives.
    pub fn collapse_keeps_creases(&self, h: u32, keep_a: bool) -> bool {
        let o = self.opp[h as usize];
        // Face h: next(h) = b → c, prev(h) = c → a. Face o: next(o) = a → d, prev(o) = d → b.
        let (at_a, at_b) = if keep_a { (true, false) } else { (false, true) };
        if (self.is_constrained(next(h)) && !at_b) || (self.is_constrained(prev(h)) && !at_a) {
            return false;
        }
        if o != NONE
            && ((self.is_constrained(next(o)) && !at_a) || (self.is_constrained(prev(o)) && !at_b))
        {
            return false;
        }
        true
    }

    /// Collapses the edge of `h` (a → b): `a` disappears, `b` stays where it is. The
    /// caller has checked [`HalfEdgeMesh::collapse_ok`].
    pub fn collapse(&mut self, h: u32, ring: &mut Vec<u32>) {
        let o = self.opp[h as usize];
        let (a, b) = (self.from(h), self.to(h));
        self.outgoing(a, ring);
        let (hn, hp) = (next(h), prev(h));
        let c = self.to(hn);
        let (x1, x2) = (self.opp[hn as usize], self.opp[hp as usize]);
        let mut d_seed = None;
        let mut y = None;
        if o != NONE {
            let (on, op) = (next(o), prev(o));
            let d = self.to(on);
            let (y1, y2) = (self.opp[on as usize], self.opp[op as usize]);
            y = Some((y1, y2));
            d_seed = Some((d, y1));
            self.face_dead[(o / 3) as usize] = true;
        }
        self.face_dead[(h / 3) as usize] = true;
        for &e in ring.iter() {
            let f = (e / 3) as usize;
            if !self.face_dead[f] {
                for v in self.tri[f].iter_mut() {
                    if *v == a {
                        *v = b;
                    }
                }
            }
        }
        // A crease edge of a removed face lives on in the merged pair.
        let merged_curve = |m: &Self, e1: u32, e2: u32| {
            if m.curve[e1 as usize] != NONE {
                m.curve[e1 as usize]
            } else {
                m.curve[e2 as usize]
            }
        };
        let ch = merged_curve(self, hn, hp);
        let co = if o != NONE {
            merged_curve(self, next(o), prev(o))
        } else {
            NONE
        };
        self.set_opp(x1, x2);
        for e in [x1, x2] {
            if e != NONE && ch != NONE {
                self.curve[e as usize] = ch;
            }
        }
        if let Some((y1, y2)) = y {
            self.set_opp(y1, y2);
            for e in [y1, y2] {
                if e != NONE && co != NONE {
                    self.curve[e as usize] = co;
                }
            }
        }
        self.vert_dead[a as usize] = true;
        self.fix_vhe(b, x2);
        self.fix_vhe(c, x1);
        if let Some((d, y1)) = d_seed {
            self.fix_vhe(d, y1);
        }
    }

    /// Whether the edge of `h` may be flipped combinatorially (`valence`: current
    /// valences, kept by the caller).
    pub fn flip_ok(&self, h: u32, valence: &[u32], scratch: &mut Vec<u32>) -> bool {
        let (a, b) = (self.from(h), self.to(h));
        self.flip_ok_with(
            h,
            valence[a as usize] as usize,
            valence[b as usize] as usize,
            scratch,
        )
    }

    /// [`HalfEdgeMesh::flip_ok`] counting the two valences now.
    pub fn flip_ok_now(&self, h: u32, scratch: &mut Vec<u32>) -> bool {
        if self.is_constrained(h) {
            return false;
        }
        let (a, b) = (self.from(h), self.to(h));
        self.flip_ok_with(h, self.valence(a), self.valence(b), scratch)
    }

    fn flip_ok_with(&self, h: u32, va: usize, vb: usize, scratch: &mut Vec<u32>) -> bool {
        if self.is_constrained(h) {
            return false;
        }
        let o = self.opp[h as usize];
        let c = self.to(next(h));
        let d = self.to(next(o));
        if c == d || va <= 3 || vb <= 3 {
            return false;
        }
        self.neighbours(c, scratch);
        !scratch.contains(&d)
    }

    /// Valence of every vertex (0 for deleted ones).
    pub fn valences(&self) -> Vec<u32> {
        let mut n = vec![0u32; self.pos.len()];
        for h in 0..self.n_halfedges() {
            if !self.face_dead[(h / 3) as usize] {
                n[self.from(h) as usize] += 1;
                if self.opp[h as usize] == NONE {
                    n[self.to(h) as usize] += 1;
                }
            }
        }
        n
    }

    /// Flips the edge of `h` (a → b in (a, b, c), twin in (b, a, d)) to c–d.
    pub fn flip(&mut self, h: u32) {
        let o = self.opp[h as usize];
        let (f, g) = (h / 3, o / 3);
        let (a, b) = (self.from(h), self.to(h));
        let (hn, hp) = (next(h), prev(h));
        let (on, op) = (next(o), prev(o));
        let c = self.to(hn);
        let d = self.to(on);
        let (x1, x2, y1, y2) = (
            self.opp[hn as usize],
            self.opp[hp as usize],
            self.opp[on as usize],
            self.opp[op as usize],
        );
        let (c1, c2, e1, e2) = (
            self.curve[hn as usize],
            self.curve[hp as usize],
            self.curve[on as usize],
            self.curve[op as usize],
        );
        // f = (c, a, d): c→a, a→d, d→c; g = (d, b, c): d→b, b→c, c→d.
        self.tri[f as usize] = [c, a, d];
        self.tri[g as usize] = [d, b, c];
        let (f0, f1, f2) = (3 * f, 3 * f + 1, 3 * f + 2);
        let (g0, g1, g2) = (3 * g, 3 * g + 1, 3 * g + 2);
        self.curve[f0 as usize] = c2;
        self.curve[f1 as usize] = e1;
        self.curve[f2 as usize] = NONE;
        self.curve[g0 as usize] = e2;
        self.curve[g1 as usize] = c1;
        self.curve[g2 as usize] = NONE;
        self.set_opp(f0, x2);
        self.set_opp(f1, y1);
        self.set_opp(g0, y2);
        self.set_opp(g1, x1);
        self.set_opp(f2, g2);
        self.fix_vhe(a, f1);
        self.fix_vhe(b, g1);
        self.fix_vhe(c, f0);
        self.fix_vhe(d, g0);
    }

    /// Drops deleted faces and vertices; returns the compacted structure (rebuilt, so
    /// every invariant holds afresh) with per-vertex and per-edge attributes carried.
    pub fn compact(&self) -> HalfEdgeMesh {
        let mut new_index = vec![NONE; self.pos.len()];
        let mut pos = Vec::new();
        for v in 0..self.pos.len() {
            if !self.vert_dead[v] {
                new_index[v] = pos.len() as u32;
                pos.push(self.pos[v]);
            }
        }
        let mut tri = Vec::new();
        let mut curves = Vec::new();
        for f in 0..self.tri.len() {
            if !self.face_dead[f] {
                tri.push(self.tri[f].map(|v| new_index[v as usize]));
                curves.extend_from_slice(&self.curve[3 * f..3 * f + 3]);
            }
        }
        let mut m = HalfEdgeMesh::new(pos, tri);
        m.curve = curves;
        for v in 0..self.pos.len() {
            let n = new_index[v];
            if n != NONE {
                m.vcurve[n as usize] = self.vcurve[v];
                m.corner[n as usize] = self.corner[v];
                m.size[n as usize] = self.size[v];
            }
        }
        m
    }

    /// Live faces as a triangle list (after [`HalfEdgeMesh::compact`]: all of them).
    pub fn live_triangles(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.tri.len()).filter(|&f| !self.face_dead[f])
    }
}

/// The three interior angles of a triangle, in radians.
pub fn angles(a: DVec3, b: DVec3, c: DVec3) -> [f64; 3] {
    let ang = |p: DVec3, q: DVec3, r: DVec3| {
        let (u, v) = (q - p, r - p);
        u.cross(v).length().atan2(u.dot(v))
    };
    [ang(a, b, c), ang(b, c, a), ang(c, a, b)]
}

/// Smallest interior angle of a triangle, in radians: the one opposite the shortest
/// edge (one `atan2` instead of three; this runs for every candidate operation).
pub fn min_angle(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (ab, bc, ca) = (b - a, c - b, a - c);
    let (lab, lbc, lca) = (
        ab.length_squared(),
        bc.length_squared(),
        ca.length_squared(),
    );
    // Angle at the vertex opposite the shortest edge, between its two edges.
    let (u, v) = if lbc <= lab && lbc <= lca {
        (ab, -ca)
    } else if lca <= lab {
        (bc, -ab)
    } else {
        (ca, -bc)
    };
    u.cross(v).length().atan2(u.dot(v))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(m: &HalfEdgeMesh) {
        for h in 0..m.n_halfedges() {
            if m.face_dead[(h / 3) as usize] {
                continue;
            }
            let o = m.opp[h as usize];
            if o != NONE {
                assert_eq!(m.opp[o as usize], h);
                assert_eq!(m.from(o), m.to(h));
                assert_eq!(m.to(o), m.from(h));
                assert!(!m.face_dead[(o / 3) as usize]);
            }
        }
        for v in 0..m.pos.len() as u32 {
            if m.vert_dead[v as usize] {
                continue;
            }
            let h = m.vhe[v as usize];
            assert_eq!(m.from(h), v, "vhe of {v}");
            assert!(!m.face_dead[(h / 3) as usize]);
        }
    }

    fn grid() -> HalfEdgeMesh {
        let (uv, tri) = cpmesh_mesh::generate::grid(
            4,
            4,
            cpmesh_mesh::generate::GridPattern::AlternatingDiagonals,
        );
        HalfEdgeMesh::new(uv.iter().map(|p| DVec3::new(p.x, p.y, 0.0)).collect(), tri)
    }

    #[test]
    fn split_flip_collapse_keep_the_structure_consistent() {
        let mut m = grid();
        check(&m);
        let n = m.n_halfedges();
        for h in (0..n).step_by(7) {
            let p = (m.pos[m.from(h) as usize] + m.pos[m.to(h) as usize]) / 2.0;
            m.split(h, p, 1.0);
            check(&m);
        }
        let mut s = Vec::new();
        for h in 0..m.n_halfedges() {
            let val = m.valences();
            if !m.face_dead[(h / 3) as usize] && m.flip_ok(h, &val, &mut s) && h % 5 == 0 {
                m.flip(h);
                check(&m);
            }
        }
        let mut sc = (Vec::new(), Vec::new());
        let mut ring = Vec::new();
        let mut collapsed = 0;
        for h in 0..m.n_halfedges() {
            if !m.face_dead[(h / 3) as usize] && m.collapse_ok(h, &mut sc) {
                m.collapse(h, &mut ring);
                collapsed += 1;
                check(&m);
            }
        }
        assert!(collapsed > 0);
        let c = m.compact();
        check(&c);
        let t: Vec<[u32; 3]> = c.tri.clone();
        let topo = cpmesh_mesh::Topology::new(c.pos.len(), &t).unwrap();
        assert_eq!(topo.euler_characteristic(), 1);
        assert_eq!(topo.boundary_loops().len(), 1);
    }
}
