//! Connectivity of generated meshes, checked against counts known in closed form and
//! against the geometry (one-ring order).

use cpmesh_mesh::Topology;
use cpmesh_mesh::generate::{
    GridPattern, grid, icosphere, irregular_grid, quad_grid, sliver_can, torus_grid,
};
use glam::{DVec2, DVec3};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Sum of angles between consecutive ring neighbours is a sum of a handful of atan2
/// values, each good to an ulp or so: 1e-12 leaves ample room yet catches any misordered
/// or missing neighbour (which changes the sum by a sizeable fraction of pi).
const ANGLE_TOL: f64 = 1e-12;

fn flat(uv: &[DVec2]) -> Vec<DVec3> {
    uv.iter().map(|p| p.extend(0.0)).collect()
}

/// Checks the documented invariants of edges, face_edges and vertex_faces.
fn check_invariants(topo: &Topology, tris: &[[u32; 3]]) {
    let has_half = |f: u32, a: u32, b: u32| {
        let t = tris[f as usize];
        (0..3).any(|k| t[k] == a && t[(k + 1) % 3] == b)
    };
    let third = |f: u32, a: u32, b: u32| {
        *tris[f as usize]
            .iter()
            .find(|&&x| x != a && x != b)
            .unwrap()
    };
    let mut uses = vec![0; topo.edges().len()];
    for f in 0..topo.n_faces() {
        let t = tris[f];
        for (i, e) in topo.face_edges(f).into_iter().enumerate() {
            let ev = topo.edges()[e as usize].v;
            let mut want = [t[(i + 1) % 3], t[(i + 2) % 3]];
            let mut got = ev;
            want.sort();
            got.sort();
            assert_eq!(got, want, "face {f} edge {i}");
            uses[e as usize] += 1;
        }
    }
    for (e, edge) in topo.edges().iter().enumerate() {
        let [a, b] = edge.v;
        let f0 = edge.faces[0].unwrap();
        assert!(has_half(f0, a, b), "edge {e}");
        assert_eq!(edge.opposite[0], Some(third(f0, a, b)));
        match edge.faces[1] {
            Some(f1) => {
                assert!(a < b, "interior edges run from the lower id");
                assert!(has_half(f1, b, a), "edge {e}");
                assert_eq!(edge.opposite[1], Some(third(f1, a, b)));
                assert_eq!(uses[e], 2);
                assert!(!topo.is_boundary_edge(e));
            }
            None => {
                assert_eq!(edge.opposite[1], None);
                assert_eq!(uses[e], 1);
                assert!(topo.is_boundary_edge(e));
                assert!(topo.is_boundary_vertex(a as usize) && topo.is_boundary_vertex(b as usize));
            }
        }
    }
    for v in 0..topo.n_vertices() {
        let ring = topo.one_ring(v);
        let faces = topo.vertex_faces(v);
        assert_eq!(ring.len(), topo.valence(v));
        let closed = !topo.is_boundary_vertex(v);
        assert_eq!(
            faces.len(),
            if closed || ring.is_empty() {
                ring.len()
            } else {
                ring.len() - 1
            }
        );
        for (k, &f) in faces.iter().enumerate() {
            let (x, y) = (ring[k], ring[(k + 1) % ring.len()]);
            // (v, x, y) is the face's own counter-clockwise order.
            assert!(
                has_half(f, v as u32, x) && has_half(f, x, y) && has_half(f, y, v as u32),
                "vertex {v} face {f}"
            );
        }
    }
    for (e, edge) in topo.edges().iter().enumerate() {
        let [a, b] = edge.v;
        assert_eq!(topo.find_edge(a, b), Some(e as u32));
        assert_eq!(topo.find_edge(b, a), Some(e as u32));
    }
    let (off, adj) = topo.vertex_adjacency();
    assert_eq!(off.len(), topo.n_vertices() + 1);
    assert_eq!(adj.len(), 2 * topo.edges().len());
    for v in 0..topo.n_vertices() {
        for &w in &adj[off[v]..off[v + 1]] {
            assert!(adj[off[w as usize]..off[w as usize + 1]].contains(&(v as u32)));
        }
    }
}

/// Signed angles between consecutive ring neighbours projected onto the plane normal to
/// `normal`; all must be positive (counter-clockwise), and the total is returned (a full
/// turn, 2 pi, for an interior vertex whose projected star is embedded).
fn ring_angle_sum(positions: &[DVec3], topo: &Topology, v: usize, normal: DVec3) -> f64 {
    let ring = topo.one_ring(v);
    let p = positions[v];
    let n_pairs = if topo.is_boundary_vertex(v) {
        ring.len() - 1
    } else {
        ring.len()
    };
    let mut sum = 0.0;
    for k in 0..n_pairs {
        let a = positions[ring[k] as usize] - p;
        let b = positions[ring[(k + 1) % ring.len()] as usize] - p;
        let (a, b) = (a - normal * normal.dot(a), b - normal * normal.dot(b));
        let ang = normal.dot(a.cross(b)).atan2(a.dot(b));
        assert!(
            ang > 0.0,
            "vertex {v}: ring step {k} turns clockwise ({ang})"
        );
        sum += ang;
    }
    sum
}

#[test]
fn regular_grid_counts_boundary_and_valences() {
    let (nu, nv) = (4, 3);
    let (uv, tris) = grid(nu, nv, GridPattern::Regular);
    let topo = Topology::new(uv.len(), &tris).unwrap();
    assert_eq!(topo.n_vertices(), 20);
    assert_eq!(topo.n_faces(), 24);
    // 4*4 horizontal + 5*3 vertical + 12 diagonals.
    assert_eq!(topo.edges().len(), 43);
    assert_eq!((0..43).filter(|&e| topo.is_boundary_edge(e)).count(), 14);
    assert_eq!(topo.euler_characteristic(), 1);
    assert_eq!(topo.genus(), Some(0));
    assert_eq!(topo.components(), vec![(0..20).collect::<Vec<u32>>()]);
    assert_eq!(
        topo.boundary_loops(),
        &[vec![0, 1, 2, 3, 4, 9, 14, 19, 18, 17, 16, 15, 10, 5]]
    );
    let id = |i: usize, j: usize| j * (nu + 1) + i;
    for j in 0..=nv {
        for i in 0..=nu {
            let v = id(i, j);
            let expected = match (i, j) {
                (0, 0) => 3,
                (i, 0) if i == nu => 2,
                (0, j) if j == nv => 2,
                (i, j) if i == nu && j == nv => 3,
                (i, j) if i == 0 || j == 0 || i == nu || j == nv => 4,
                _ => 6,
            };
            assert_eq!(topo.valence(v), expected, "vertex ({i}, {j})");
        }
    }
    check_invariants(&topo, &tris);
}

#[test]
fn one_ring_order_matches_geometry_on_planar_grids() {
    let grids = [
        grid(5, 4, GridPattern::Regular),
        grid(5, 4, GridPattern::AlternatingDiagonals),
        irregular_grid(9, 7, 3),
    ];
    for (uv, tris) in grids {
        let topo = Topology::new(uv.len(), &tris).unwrap();
        check_invariants(&topo, &tris);
        let pos = flat(&uv);
        for v in 0..uv.len() {
            let sum = ring_angle_sum(&pos, &topo, v, DVec3::Z);
            let p = uv[v];
            let corner = (p.x == 0.0 || p.x == 1.0) && (p.y == 0.0 || p.y == 1.0);
            let expected = if !topo.is_boundary_vertex(v) {
                TAU
            } else if corner {
                FRAC_PI_2
            } else {
                PI
            };
            assert!(
                (sum - expected).abs() < ANGLE_TOL,
                "vertex {v}: {sum} vs {expected}"
            );
        }
        // Boundary rings start at the next loop vertex and end at the previous one.
        for lp in topo.boundary_loops() {
            for k in 0..lp.len() {
                let ring = topo.one_ring(lp[k] as usize);
                assert_eq!(ring[0], lp[(k + 1) % lp.len()]);
                assert_eq!(*ring.last().unwrap(), lp[(k + lp.len() - 1) % lp.len()]);
            }
        }
    }
}

#[test]
fn alternating_diagonals_give_valence_4_and_8() {
    let (nu, nv) = (6, 5);
    let (uv, tris) = grid(nu, nv, GridPattern::AlternatingDiagonals);
    let topo = Topology::new(uv.len(), &tris).unwrap();
    for j in 1..nv {
        for i in 1..nu {
            let want = if (i + j) % 2 == 0 { 8 } else { 4 };
            assert_eq!(topo.valence(j * (nu + 1) + i), want, "({i}, {j})");
        }
    }
    assert_eq!(topo.euler_characteristic(), 1);
}

/// The quad grid has the triangle grid's vertices, and each of its quads is the union
/// of the two triangles the alternating-diagonal grid makes of that cell, with the same
/// (counter-clockwise) orientation.
#[test]
fn quad_grid_is_the_triangle_grid_without_diagonals() {
    let (nu, nv) = (4, 3);
    let (uv, quads) = quad_grid(nu, nv);
    let (uv3, tris) = grid(nu, nv, GridPattern::AlternatingDiagonals);
    assert_eq!(uv, uv3);
    assert_eq!(quads.len(), nu * nv);
    for (c, q) in quads.iter().enumerate() {
        let pair = [tris[2 * c], tris[2 * c + 1]];
        for t in pair {
            // Every triangle corner is a quad corner, in the quad's cyclic order.
            let pos: Vec<usize> = t
                .iter()
                .map(|v| q.iter().position(|w| w == v).unwrap())
                .collect();
            let steps: usize = (0..3).map(|k| (pos[(k + 1) % 3] + 4 - pos[k]) % 4).sum();
            assert_eq!(steps, 4, "cell {c}: {t:?} not ordered like {q:?}");
        }
        let area = |a: DVec2, b: DVec2, c: DVec2| (b - a).perp_dot(c - a);
        let [a, b, c, d] = q.map(|v| uv[v as usize]);
        assert!(area(a, b, c) > 0.0 && area(a, c, d) > 0.0);
    }
}

#[test]
fn icosphere_is_a_closed_genus_0_surface() {
    for s in 0..4 {
        let m = icosphere(s);
        let topo = m.topology().unwrap();
        let v = 10 * 4usize.pow(s) + 2;
        assert_eq!(topo.n_vertices(), v);
        assert_eq!(topo.n_faces(), 20 * 4usize.pow(s));
        assert_eq!(topo.euler_characteristic(), 2);
        assert_eq!(topo.genus(), Some(0));
        assert!(topo.boundary_loops().is_empty());
        assert_eq!((0..v).filter(|&i| topo.valence(i) == 5).count(), 12);
        assert!((0..v).all(|i| matches!(topo.valence(i), 5 | 6)));
        for p in &m.positions {
            // Normalised points: 1 ulp-level deviations only.
            assert!((p.length() - 1.0).abs() < 1e-15);
        }
        for f in 0..m.n_faces() {
            let [a, b, c] = m.triangle(f);
            assert!(
                m.face_normal_scaled(f).dot(a + b + c) > 0.0,
                "face {f} points inward"
            );
        }
        check_invariants(&topo, &m.triangles);
        for i in 0..v {
            let sum = ring_angle_sum(&m.positions, &topo, i, m.positions[i]);
            assert!((sum - TAU).abs() < ANGLE_TOL, "vertex {i}: {sum}");
        }
    }
}

#[test]
fn torus_has_genus_1() {
    let m = torus_grid(12, 8, 3.0, 1.0);
    let topo = m.topology().unwrap();
    assert_eq!(topo.n_vertices(), 96);
    assert_eq!(topo.euler_characteristic(), 0);
    assert_eq!(topo.genus(), Some(1));
    assert!(topo.boundary_loops().is_empty());
    assert!((0..96).all(|v| topo.valence(v) == 6));
    check_invariants(&topo, &m.triangles);
    for v in 0..96 {
        // Outward normal: from the tube's centre circle to the point.
        let p = m.positions[v];
        let centre = DVec3::new(p.x, p.y, 0.0).normalize() * 3.0;
        let n = (p - centre).normalize();
        let sum = ring_angle_sum(&m.positions, &topo, v, n);
        assert!((sum - TAU).abs() < ANGLE_TOL, "vertex {v}: {sum}");
    }
}

#[test]
fn sliver_can_is_a_closed_outward_sphere_of_slivers() {
    let m = sliver_can(48);
    let topo = m.topology().unwrap();
    assert_eq!(m.triangles.len(), 4 * 48 - 4);
    assert_eq!(topo.euler_characteristic(), 2);
    assert!(topo.boundary_loops().is_empty());
    check_invariants(&topo, &m.triangles);
    // Outward: the divergence theorem gives the enclosed volume, a little under π·1²·1
    // for the inscribed 48-gon (48/2 · sin(2π/48) = 3.1326).
    let volume: f64 = m
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| m.positions[v as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    let polygon = 24.0 * (TAU / 48.0).sin();
    assert!((volume - polygon).abs() < 1e-12, "{volume} vs {polygon}");
    // Slivers: the ends' zigzag has faces far below 15°.
    let thinnest = m
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| m.positions[v as usize]);
            [
                (b - a).angle_between(c - a),
                (c - b).angle_between(a - b),
                (a - c).angle_between(b - c),
            ]
            .into_iter()
            .fold(f64::INFINITY, f64::min)
        })
        .fold(f64::INFINITY, f64::min);
    assert!(thinnest.to_degrees() < 5.0, "{}", thinnest.to_degrees());
}

#[test]
fn open_cylinder_has_two_boundary_loops_and_genus_0() {
    // Periodic in u (8 cells), 3 rows: take a torus-style index map without wrapping v.
    let (nu, nv) = (8usize, 3usize);
    let id = |i: usize, j: usize| (j * nu + i % nu) as u32;
    let mut tris = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let topo = Topology::new(nu * (nv + 1), &tris).unwrap();
    assert_eq!(topo.euler_characteristic(), 0);
    assert_eq!(topo.genus(), Some(0));
    let loops = topo.boundary_loops();
    assert_eq!(loops.len(), 2);
    // Bottom runs with increasing u, top against it (faces on the left of both).
    assert_eq!(loops[0], (0..8).collect::<Vec<u32>>());
    assert_eq!(loops[1], vec![24, 31, 30, 29, 28, 27, 26, 25]);
    check_invariants(&topo, &tris);
}

#[test]
fn components_and_isolated_vertices() {
    let (uv, tris) = grid(2, 2, GridPattern::Regular);
    let n = uv.len() as u32;
    let mut all = tris.clone();
    all.extend(tris.iter().map(|t| t.map(|v| v + n)));
    // One extra vertex used by no triangle.
    let topo = Topology::new(2 * n as usize + 1, &all).unwrap();
    let comps = topo.components();
    assert_eq!(comps.len(), 3);
    assert_eq!(comps[0], (0..n).collect::<Vec<_>>());
    assert_eq!(comps[1], (n..2 * n).collect::<Vec<_>>());
    assert_eq!(comps[2], vec![2 * n]);
    assert_eq!(topo.valence(2 * n as usize), 0);
    assert_eq!(topo.find_edge(0, n), None);
    assert_eq!(topo.find_edge(2 * n, 0), None);
    assert!(topo.one_ring(2 * n as usize).is_empty());
    assert_eq!(topo.euler_characteristic(), 3);
    assert_eq!(topo.genus(), None);
    assert_eq!(topo.boundary_loops().len(), 2);
}

#[test]
fn topology_rejects_bad_connectivity() {
    let e = Topology::new(3, &[[0, 1, 3]]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "face 0 refers to vertex 3 but there are 3 vertices"
    );
    let e = Topology::new(4, &[[0, 1, 2], [0, 1, 3]]).unwrap_err();
    assert!(
        e.to_string()
            .contains("faces 0 and 1 both traverse edge 0 -> 1"),
        "{e}"
    );
    let e = Topology::new(5, &[[0, 1, 2], [1, 0, 3], [0, 1, 4]]).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("non-manifold edge (0, 1): shared by 3 faces (0, 1, 2)"),
        "{e}"
    );
    let e = Topology::new(5, &[[0, 1, 2], [0, 3, 4]]).unwrap_err();
    assert!(e.to_string().starts_with("non-manifold vertex 0"), "{e}");
    let e = Topology::new(3, &[[0, 1, 1]]).unwrap_err();
    assert!(
        e.to_string().contains("uses vertex 1 more than once"),
        "{e}"
    );
    // Two fans closing into cycles at one vertex (two cones sharing the apex) are caught
    // too, not only open fans.
    let cone = |apex: u32, base: [u32; 3]| {
        (0..3)
            .map(move |k| [apex, base[k], base[(k + 1) % 3]])
            .collect::<Vec<_>>()
    };
    let mut two_cones = cone(0, [1, 2, 3]);
    two_cones.push([3, 2, 1]);
    two_cones.extend(cone(0, [4, 5, 6]));
    two_cones.push([6, 5, 4]);
    let e = Topology::new(7, &two_cones).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("non-manifold vertex 0: its 6 faces form 2 separate fans"),
        "{e}"
    );
}

#[test]
fn irregular_grid_is_valid_varied_and_deterministic() {
    let (nu, nv) = (12, 10);
    let (uv, tris) = irregular_grid(nu, nv, 42);
    let topo = Topology::new(uv.len(), &tris).unwrap();
    assert_eq!(topo.euler_characteristic(), 1);
    assert_eq!(topo.boundary_loops()[0].len(), 2 * (nu + nv));
    let mut histogram = [0usize; 16];
    for v in 0..uv.len() {
        if !topo.is_boundary_vertex(v) {
            let val = topo.valence(v);
            assert!((4..=8).contains(&val), "vertex {v} has valence {val}");
            histogram[val] += 1;
        }
    }
    let interior = (nu - 1) * (nv - 1);
    // "Irregular" must mean it: a good share of the interior is off valence 6, with
    // at least four distinct valences present.
    assert!(histogram[6] * 10 < interior * 7, "{histogram:?}");
    assert!(
        histogram.iter().filter(|&&c| c > 0).count() >= 4,
        "{histogram:?}"
    );
    // Every triangle counter-clockwise, none thin, and together they tile the unit square
    // exactly once (areas add to 1 only if nothing overlaps, given all are positive).
    let mut area = 0.0;
    for t in &tris {
        let [a, b, c] = t.map(|v| uv[v as usize]);
        let twice = (b - a).perp_dot(c - a);
        assert!(twice > 0.0);
        area += 0.5 * twice;
        let ang = |p: DVec2, q: DVec2, r: DVec2| (q - p).angle_to(r - p).abs();
        let min = ang(a, b, c).min(ang(b, c, a)).min(ang(c, a, b));
        assert!(min >= 15f64.to_radians() - 1e-12);
    }
    // Sum of ~240 exact dyadic areas: rounding is far below 1e-12.
    assert!((area - 1.0).abs() < 1e-12, "{area}");
    assert_eq!(irregular_grid(nu, nv, 42), (uv.clone(), tris.clone()));
    assert_ne!(irregular_grid(nu, nv, 43).1, tris);
}
