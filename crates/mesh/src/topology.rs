//! Connectivity of a triangle mesh, kept apart from its geometry.
//!
//! Built once from the face list by sorting half-edges (no hash maps: sorting 3F keys is
//! cache-friendly and deterministic, so edge ids do not depend on hashing).

use crate::MeshError;

/// An undirected edge with the faces on either side.
///
/// `faces[0]` is the face containing the oriented half-edge `v[0] -> v[1]` and
/// `opposite[0]` its third vertex; `faces[1]`/`opposite[1]` are the other side (`None` on a
/// boundary edge, where `faces[0]` is the only face). Interior edges have `v[0] < v[1]`;
/// boundary edges are oriented like their face, so `v[0] -> v[1]` runs along the boundary
/// with the face on the left.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Edge {
    pub v: [u32; 2],
    pub faces: [Option<u32>; 2],
    pub opposite: [Option<u32>; 2],
}

/// Where an element error points, so file readers can turn it into a line number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Loc {
    Vertex(usize),
    Face(usize),
}

/// Faces as a flat corner list, with offsets for polygons (`None`: all triangles).
#[derive(Clone, Copy)]
pub(crate) struct Faces<'a> {
    pub corners: &'a [u32],
    pub offsets: Option<&'a [usize]>,
}

impl Faces<'_> {
    fn n_faces(&self) -> usize {
        match self.offsets {
            Some(o) => o.len() - 1,
            None => self.corners.len() / 3,
        }
    }
    fn range(&self, f: usize) -> std::ops::Range<usize> {
        match self.offsets {
            Some(o) => o[f]..o[f + 1],
            None => 3 * f..3 * f + 3,
        }
    }
}

/// The connectivity shared by [`Topology`] and polygon validation.
pub(crate) struct Core {
    pub edges: Vec<Edge>,
    /// Edge id of the half-edge leaving corner `c` (towards the next corner of its face).
    pub corner_edge: Vec<u32>,
    pub ring_off: Vec<usize>,
    pub ring_v: Vec<u32>,
    /// Faces around each vertex, in ring order; indexed with `ring_off` but a boundary
    /// vertex has one face fewer than neighbours, so use `face_off`.
    pub ring_f: Vec<u32>,
    pub face_off: Vec<usize>,
    pub boundary: Vec<bool>,
}

/// Checks indices, repeated vertices, edge manifoldness, orientation and vertex
/// manifoldness, and builds edges and cyclically ordered one-rings.
pub(crate) fn build_core(n_vertices: usize, faces: Faces<'_>) -> Result<Core, (MeshError, Loc)> {
    let nf = faces.n_faces();
    if n_vertices > u32::MAX as usize {
        return Err((
            MeshError::TooManyVertices { n: n_vertices },
            Loc::Vertex(u32::MAX as usize),
        ));
    }
    for f in 0..nf {
        let r = faces.range(f);
        let face = &faces.corners[r];
        if face.len() < 3 {
            return Err((
                MeshError::TooFewVertices {
                    face: f,
                    n: face.len(),
                },
                Loc::Face(f),
            ));
        }
        for (k, &v) in face.iter().enumerate() {
            if v as usize >= n_vertices {
                return Err((
                    MeshError::IndexOutOfRange {
                        face: f,
                        vertex: v as i64,
                        n_vertices,
                    },
                    Loc::Face(f),
                ));
            }
            if face[..k].contains(&v) {
                return Err((
                    MeshError::RepeatedVertex { face: f, vertex: v },
                    Loc::Face(f),
                ));
            }
        }
    }

    let corners = faces.corners;
    let nc = corners.len();
    // Per-corner face, next and previous corner, computed once (polygons would otherwise
    // need a binary search over the offsets for every lookup).
    let mut corner_face = vec![0u32; nc];
    let mut next_c = vec![0u32; nc];
    let mut prev_c = vec![0u32; nc];
    for f in 0..nf {
        let r = faces.range(f);
        for c in r.clone() {
            corner_face[c] = f as u32;
            next_c[c] = if c + 1 < r.end { c + 1 } else { r.start } as u32;
            prev_c[c] = if c > r.start { c - 1 } else { r.end - 1 } as u32;
        }
    }
    let next = |c: usize| next_c[c] as usize;
    let face_of = |c: usize| corner_face[c] as usize;

    // Half-edge c: corners[c] -> corners[next(c)], keyed by its undirected vertex pair
    // (lo, hi). Bucketed by lo with a counting sort, then each small bucket sorted by
    // (hi, c): linear time overall, and edge ids come out in (lo, hi) order.
    let mut bucket_off = vec![0usize; n_vertices + 1];
    for c in 0..nc {
        let (a, b) = (corners[c], corners[next(c)]);
        bucket_off[a.min(b) as usize + 1] += 1;
    }
    for v in 0..n_vertices {
        bucket_off[v + 1] += bucket_off[v];
    }
    let mut fill = bucket_off.clone();
    let mut keys: Vec<(u32, u32)> = vec![(0, 0); nc]; // (hi, c), grouped by lo
    let mut key_lo: Vec<u32> = vec![0; nc];
    for c in 0..nc {
        let (a, b) = (corners[c], corners[next(c)]);
        let lo = a.min(b) as usize;
        keys[fill[lo]] = (a.max(b), c as u32);
        fill[lo] += 1;
    }
    for v in 0..n_vertices {
        let bucket = &mut keys[bucket_off[v]..bucket_off[v + 1]];
        bucket.sort_unstable();
        key_lo[bucket_off[v]..bucket_off[v + 1]].fill(v as u32);
    }
    drop(fill);

    let mut edges = Vec::with_capacity(nc / 2 + 1);
    let mut corner_edge = vec![0u32; nc];
    let mut i = 0;
    while i < keys.len() {
        let mut j = i + 1;
        while j < keys.len() && keys[j].0 == keys[i].0 && key_lo[j] == key_lo[i] {
            j += 1;
        }
        let group = &keys[i..j];
        let eid = edges.len() as u32;
        let c0 = group[0].1 as usize;
        match group.len() {
            1 => {
                let f0 = face_of(c0) as u32;
                edges.push(Edge {
                    v: [corners[c0], corners[next(c0)]],
                    faces: [Some(f0), None],
                    opposite: [None, None],
                });
            }
            2 => {
                let c1 = group[1].1 as usize;
                let (f0, f1) = (face_of(c0) as u32, face_of(c1) as u32);
                if corners[c0] == corners[c1] {
                    let v = [corners[c0], corners[next(c0)]];
                    return Err((
                        MeshError::InconsistentOrientation { v, faces: [f0, f1] },
                        Loc::Face(f0.max(f1) as usize),
                    ));
                }
                // Interior edges run from the lower vertex id; faces[0] holds that half-edge.
                let (ca, fa, fb) = if corners[c0] < corners[c1] {
                    (c0, f0, f1)
                } else {
                    (c1, f1, f0)
                };
                edges.push(Edge {
                    v: [corners[ca], corners[next(ca)]],
                    faces: [Some(fa), Some(fb)],
                    opposite: [None, None],
                });
            }
            _ => {
                let mut fs: Vec<u32> = group
                    .iter()
                    .map(|&(_, c)| face_of(c as usize) as u32)
                    .collect();
                fs.sort_unstable();
                let (lo, hi) = (key_lo[i], keys[i].0);
                return Err((
                    MeshError::NonManifoldEdge {
                        v: [lo, hi],
                        faces: fs.clone(),
                    },
                    Loc::Face(fs[2] as usize),
                ));
            }
        }
        for &(_, c) in group {
            corner_edge[c as usize] = eid;
        }
        i = j;
    }

    // Corners around each vertex (counting sort keeps them in face order).
    let mut vc_off = vec![0usize; n_vertices + 1];
    for &v in corners {
        vc_off[v as usize + 1] += 1;
    }
    for v in 0..n_vertices {
        vc_off[v + 1] += vc_off[v];
    }
    let mut fill = vc_off.clone();
    let mut vc = vec![0u32; nc];
    for (c, &v) in corners.iter().enumerate() {
        vc[fill[v as usize]] = c as u32;
        fill[v as usize] += 1;
    }

    let mut ring_off = Vec::with_capacity(n_vertices + 1);
    let mut face_off = Vec::with_capacity(n_vertices + 1);
    let mut ring_v = Vec::with_capacity(nc + n_vertices);
    let mut ring_f = Vec::with_capacity(nc);
    let mut boundary = vec![false; n_vertices];
    ring_off.push(0);
    face_off.push(0);
    // Per corner at v: rotating counter-clockwise, the face (v, x, ..., y) sweeps from
    // neighbour x = next to neighbour y = prev; the next face around v starts at y.
    // x values are unique at v (a repeated x would be two half-edges v->x, which the edge
    // pass rejected), so "the pair starting at y" is well defined: `succ`.
    const NONE: u32 = u32::MAX;
    let mut pairs: Vec<(u32, u32, u32)> = Vec::new(); // (x, y, face)
    let mut succ: Vec<u32> = Vec::new();
    let mut has_pred: Vec<bool> = Vec::new();
    let mut visited: Vec<bool> = Vec::new();
    let mut by_x: Vec<(u32, u32)> = Vec::new();
    for v in 0..n_vertices {
        pairs.clear();
        for &c in &vc[vc_off[v]..vc_off[v + 1]] {
            let c = c as usize;
            pairs.push((
                corners[next(c)],
                corners[prev_c[c] as usize],
                face_of(c) as u32,
            ));
        }
        let k = pairs.len();
        if k > 0 {
            succ.clear();
            if k <= 32 {
                // Typical valences: a quadratic scan beats sorting.
                succ.extend(pairs.iter().map(|p| {
                    pairs
                        .iter()
                        .position(|q| q.0 == p.1)
                        .map_or(NONE, |j| j as u32)
                }));
            } else {
                by_x.clear();
                by_x.extend(pairs.iter().enumerate().map(|(i, p)| (p.0, i as u32)));
                by_x.sort_unstable();
                succ.extend(pairs.iter().map(|p| {
                    by_x.binary_search_by_key(&p.1, |e| e.0)
                        .map_or(NONE, |j| by_x[j].1)
                }));
            }
            has_pred.clear();
            has_pred.resize(k, false);
            for &s in &succ {
                if s != NONE {
                    has_pred[s as usize] = true;
                }
            }
            visited.clear();
            visited.resize(k, false);
            // Walks one fan; returns whether it is open (ends at a boundary edge).
            let walk = |start: usize,
                        record: bool,
                        visited: &mut [bool],
                        ring_v: &mut Vec<u32>,
                        ring_f: &mut Vec<u32>| {
                let mut cur = start;
                loop {
                    visited[cur] = true;
                    if record {
                        ring_v.push(pairs[cur].0);
                        ring_f.push(pairs[cur].2);
                    }
                    let s = succ[cur];
                    if s == NONE {
                        if record {
                            ring_v.push(pairs[cur].1);
                        }
                        return true;
                    }
                    if s as usize == start {
                        return false;
                    }
                    cur = s as usize;
                }
            };
            let start = has_pred.iter().position(|&h| !h).unwrap_or(0);
            boundary[v] = walk(start, true, &mut visited, &mut ring_v, &mut ring_f);
            let mut fans = 1;
            let mut scan = 0;
            while scan < k {
                if visited[scan] {
                    scan += 1;
                    continue;
                }
                // Open fans first from their start so each counts once; cycles from anywhere.
                let s = (scan..k)
                    .find(|&i| !visited[i] && !has_pred[i])
                    .unwrap_or(scan);
                walk(s, false, &mut visited, &mut ring_v, &mut ring_f);
                fans += 1;
            }
            if fans > 1 {
                return Err((
                    MeshError::NonManifoldVertex {
                        vertex: v as u32,
                        n_faces: k,
                        fans,
                    },
                    Loc::Vertex(v),
                ));
            }
        }
        ring_off.push(ring_v.len());
        face_off.push(ring_f.len());
    }

    Ok(Core {
        edges,
        corner_edge,
        ring_off,
        ring_v,
        ring_f,
        face_off,
        boundary,
    })
}

/// Half-edge style connectivity of a consistently oriented, manifold triangle mesh
/// (possibly with boundary, possibly with several components or isolated vertices).
#[derive(Debug, Clone)]
pub struct Topology {
    n_vertices: usize,
    triangles: Vec<[u32; 3]>,
    edges: Vec<Edge>,
    face_edges: Vec<[u32; 3]>,
    ring_off: Vec<usize>,
    ring_v: Vec<u32>,
    face_off: Vec<usize>,
    ring_f: Vec<u32>,
    boundary: Vec<bool>,
    loops: Vec<Vec<u32>>,
}

impl Topology {
    /// Builds the connectivity, rejecting out-of-range indices, triangles with a repeated
    /// vertex, edges with more than two faces, inconsistently oriented neighbours and
    /// vertices whose faces form more than one fan. Vertices used by no triangle are
    /// allowed (valence 0, their own component).
    pub fn new(n_vertices: usize, triangles: &[[u32; 3]]) -> Result<Topology, MeshError> {
        let core = build_core(
            n_vertices,
            Faces {
                corners: triangles.as_flattened(),
                offsets: None,
            },
        )
        .map_err(|(e, _)| e)?;
        let Core {
            mut edges,
            corner_edge,
            ring_off,
            ring_v,
            ring_f,
            face_off,
            boundary,
        } = core;
        let mut face_edges = vec![[0u32; 3]; triangles.len()];
        for (f, t) in triangles.iter().enumerate() {
            for k in 0..3 {
                // The half-edge leaving corner k is opposite corner k+2.
                let e = corner_edge[3 * f + k];
                face_edges[f][(k + 2) % 3] = e;
                let edge = &mut edges[e as usize];
                let side = if edge.v[0] == t[k] { 0 } else { 1 };
                edge.opposite[side] = Some(t[(k + 2) % 3]);
            }
        }
        let mut next_b = vec![u32::MAX; n_vertices];
        for e in &edges {
            if e.faces[1].is_none() {
                next_b[e.v[0] as usize] = e.v[1];
            }
        }
        let mut loops = Vec::new();
        let mut seen = vec![false; n_vertices];
        for v in 0..n_vertices {
            if next_b[v] == u32::MAX || seen[v] {
                continue;
            }
            let mut lp = Vec::new();
            let mut cur = v;
            while !seen[cur] {
                seen[cur] = true;
                lp.push(cur as u32);
                cur = next_b[cur] as usize;
            }
            loops.push(lp);
        }
        Ok(Topology {
            n_vertices,
            triangles: triangles.to_vec(),
            edges,
            face_edges,
            ring_off,
            ring_v,
            face_off,
            ring_f,
            boundary,
            loops,
        })
    }

    pub fn n_vertices(&self) -> usize {
        self.n_vertices
    }

    pub fn n_faces(&self) -> usize {
        self.triangles.len()
    }

    pub fn n_edges(&self) -> usize {
        self.edges.len()
    }

    /// The triangles this topology was built from.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// Edge ids of face `f`: `[i]` is the edge opposite vertex `i` of the triangle, i.e.
    /// between its vertices `i+1` and `i+2` (mod 3).
    pub fn face_edges(&self, f: usize) -> [u32; 3] {
        self.face_edges[f]
    }

    /// True if `v` lies on a boundary edge.
    pub fn is_boundary_vertex(&self, v: usize) -> bool {
        self.boundary[v]
    }

    pub fn is_boundary_edge(&self, e: usize) -> bool {
        self.edges[e].faces[1].is_none()
    }

    /// Boundary loops, each as vertices in order with the faces on the left (the direction
    /// of the faces' own half-edges), each starting at its lowest vertex id; loops are
    /// sorted by that id.
    pub fn boundary_loops(&self) -> &[Vec<u32>] {
        &self.loops
    }

    /// The outer boundary loop: the longest at `positions` (the one the CP solver keeps
    /// on ∂Φ by default), as an index into [`Topology::boundary_loops`].
    pub fn outer_boundary_loop(&self, positions: &[glam::DVec3]) -> Option<usize> {
        (0..self.loops.len()).max_by(|&a, &b| {
            loop_length(positions, &self.loops[a])
                .total_cmp(&loop_length(positions, &self.loops[b]))
        })
    }

    /// Number of neighbours of `v` (edges at `v`).
    pub fn valence(&self, v: usize) -> usize {
        self.ring_off[v + 1] - self.ring_off[v]
    }

    /// Neighbours of `v` in counter-clockwise order with respect to the face orientation.
    /// For a boundary vertex the ring starts at the boundary neighbour that follows `v`
    /// along its boundary loop and ends at the one before it; an interior ring starts at
    /// a neighbour in the lowest-numbered face at `v`.
    pub fn one_ring(&self, v: usize) -> Vec<u32> {
        self.ring(v).to_vec()
    }

    /// Id of the edge between `a` and `b`, if there is one (a scan of `a`'s one-ring).
    pub fn find_edge(&self, a: u32, b: u32) -> Option<u32> {
        let ring = self.ring(a as usize);
        let k = ring.iter().position(|&w| w == b)?;
        let faces = &self.ring_f[self.face_off[a as usize]..self.face_off[a as usize + 1]];
        // Face k lies between ring[k] and ring[k+1], so it contains edge a-ring[k]; the
        // last neighbour of a boundary vertex only borders face k-1.
        let f = if k < faces.len() {
            faces[k]
        } else {
            faces[k - 1]
        };
        let t = self.triangles[f as usize];
        // The edge opposite the corner that is neither a nor b.
        let i = t.iter().position(|&x| x != a && x != b)?;
        Some(self.face_edges[f as usize][i])
    }

    /// Borrowing form of [`Topology::one_ring`].
    pub fn ring(&self, v: usize) -> &[u32] {
        &self.ring_v[self.ring_off[v]..self.ring_off[v + 1]]
    }

    /// Faces around `v` in the same order: face `k` lies between ring neighbours `k` and
    /// `k+1` (cyclically for interior vertices, so a boundary vertex has one face fewer
    /// than neighbours).
    pub fn vertex_faces(&self, v: usize) -> Vec<u32> {
        self.ring_f[self.face_off[v]..self.face_off[v + 1]].to_vec()
    }

    /// Vertex graph as CSR: offsets (length `n_vertices + 1`) and neighbours, each row in
    /// one-ring order (the format METIS and friends take).
    pub fn vertex_adjacency(&self) -> (Vec<usize>, Vec<u32>) {
        (self.ring_off.clone(), self.ring_v.clone())
    }

    /// Vertex sets of the connected components, each sorted ascending, components ordered
    /// by their lowest vertex id. An isolated vertex is a component of its own.
    pub fn components(&self) -> Vec<Vec<u32>> {
        let n = self.n_vertices;
        let mut comp = vec![u32::MAX; n];
        let mut out = Vec::new();
        let mut stack = Vec::new();
        for s in 0..n {
            if comp[s] != u32::MAX {
                continue;
            }
            let id = out.len() as u32;
            let mut members = vec![s as u32];
            comp[s] = id;
            stack.push(s);
            while let Some(v) = stack.pop() {
                for &w in self.ring(v) {
                    if comp[w as usize] == u32::MAX {
                        comp[w as usize] = id;
                        members.push(w);
                        stack.push(w as usize);
                    }
                }
            }
            members.sort_unstable();
            out.push(members);
        }
        out
    }

    /// V - E + F (isolated vertices count as vertices).
    pub fn euler_characteristic(&self) -> i64 {
        self.n_vertices as i64 - self.edges.len() as i64 + self.triangles.len() as i64
    }

    /// Genus of a single connected component, `(2 - chi - #boundary loops) / 2`;
    /// `None` if the mesh is empty or has more than one component. Orientability is
    /// guaranteed by [`Topology::new`].
    pub fn genus(&self) -> Option<i64> {
        if self.n_vertices == 0 || self.components().len() != 1 {
            return None;
        }
        let twice = 2 - self.euler_characteristic() - self.loops.len() as i64;
        (twice >= 0 && twice % 2 == 0).then_some(twice / 2)
    }
}

/// Length of the closed polygon through `positions` at the vertices of `lp`, in order.
pub fn loop_length(positions: &[glam::DVec3], lp: &[u32]) -> f64 {
    (0..lp.len())
        .map(|k| (positions[lp[k] as usize] - positions[lp[(k + 1) % lp.len()] as usize]).length())
        .sum()
}
