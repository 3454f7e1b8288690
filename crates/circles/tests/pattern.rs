//! The Fig. 5 pattern on converged CP meshes of a bump (K > 0) and a saddle (K < 0).

use cpmesh_circles::fixtures::{TestSurface, cp_mesh};
use cpmesh_circles::pattern::{PatternFaceKind, contact_pattern, three_colouring};
use cpmesh_mesh::Topology;

#[test]
fn edge_quads_are_circular_on_exact_cp_meshes() {
    for surface in [TestSurface::Bump, TestSurface::Saddle] {
        let cp = cp_mesh(surface, 8, 3).unwrap();
        assert!(
            cp.quality.delta_bp <= 1e-12,
            "{surface:?}: {:?}",
            cp.quality
        );
        let topo = Topology::new(cp.positions.len(), &cp.triangles).unwrap();
        let colours = three_colouring(&topo).unwrap();
        for t in &cp.triangles {
            let mut c = t.map(|v| colours[v as usize]);
            c.sort();
            assert_eq!(c, [0, 1, 2]);
        }
        for hub in 0..3 {
            let p = contact_pattern(&cp, &topo, hub).unwrap();
            let quads: Vec<_> = p
                .faces
                .iter()
                .filter(|f| f.kind == PatternFaceKind::EdgeQuad)
                .collect();
            assert!(quads.len() > 50, "{surface:?}");
            // The bar: circular to 1e-12 on an exact CP mesh (δ_bp ≤ 1e-12 moves a
            // contact point by about δ_bp·l, so the quads are circular to that order).
            let concyc = quads.iter().map(|f| f.concyclicity).fold(0.0, f64::max);
            let planar = quads.iter().map(|f| f.nonplanarity).fold(0.0, f64::max);
            assert!(concyc <= 1e-12, "{surface:?} hub {hub}: {concyc:e}");
            assert!(planar <= 1e-12, "{surface:?} hub {hub}: {planar:e}");
            // The hexagons are genuinely not planar on a curved surface: the measure can fail.
            let hex = p
                .faces
                .iter()
                .filter(|f| f.kind == PatternFaceKind::Hub && f.points.len() == 6)
                .map(|f| f.nonplanarity)
                .fold(0.0, f64::max);
            assert!(hex > 1e-4, "{surface:?}: hexagons planar to {hex:e}?");
            // Interior triangles (valence-6 non-hubs) and one quad per non-hub edge.
            assert!(
                p.faces
                    .iter()
                    .filter(|f| f.kind == PatternFaceKind::Vertex)
                    .all(|f| f.points.len() == 3 || topo.is_boundary_vertex(f.around as usize))
            );
        }
    }
}

#[test]
fn the_pattern_tiles_the_interior() {
    // Every pattern edge between two interior points is used by exactly two faces.
    let cp = cp_mesh(TestSurface::Bump, 6, 1).unwrap();
    let topo = Topology::new(cp.positions.len(), &cp.triangles).unwrap();
    let p = contact_pattern(&cp, &topo, 0).unwrap();
    let mut uses = std::collections::HashMap::new();
    for f in &p.faces {
        let n = f.points.len();
        for k in 0..n {
            let (a, b) = (f.points[k], f.points[(k + 1) % n]);
            *uses.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            // Consistent orientation: each directed edge at most once.
            *uses.entry((u32::MAX - a, b)).or_insert(0) += 1;
        }
    }
    let interior_point = |i: u32| {
        let e = &topo.edges()[p.point_edge[i as usize] as usize];
        !topo.is_boundary_vertex(e.v[0] as usize) && !topo.is_boundary_vertex(e.v[1] as usize)
    };
    for (&(a, b), &n) in &uses {
        if a >= u32::MAX / 2 {
            assert_eq!(
                n, 1,
                "directed edge used twice: faces disagree in orientation"
            );
        } else if interior_point(a) && interior_point(b) {
            assert_eq!(n, 2, "pattern edge {a}-{b} used by {n} faces");
        }
    }
}

#[test]
fn odd_valence_has_no_pattern_and_says_where() {
    let cp = cpmesh_cp::demo_cp_mesh(6, cpmesh_surface::demo::Connectivity::Irregular, 5).unwrap();
    let topo = Topology::new(cp.positions.len(), &cp.triangles).unwrap();
    let e = contact_pattern(&cp, &topo, 0).unwrap_err().to_string();
    assert!(
        e.contains("interior vertex") && e.contains("valence"),
        "{e}"
    );
}
