//! Gap circles: exact on the flat hexagonal packing, small errors on curved CP meshes.

use cpmesh_circles::fixtures::{TestSurface, cp_mesh};
use cpmesh_circles::gaps::{GapMethod, gap_circles};
use cpmesh_cp::{CpGeometry, CpMesh, CpQuality};
use cpmesh_mesh::Topology;
use glam::DVec3;

/// A parallelogram of the planar equilateral lattice (edge 2): a CP mesh exactly.
fn flat_lattice(n: usize) -> CpMesh {
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            positions.push(DVec3::new(
                2.0 * i as f64 + j as f64,
                3f64.sqrt() * j as f64,
                0.0,
            ));
        }
    }
    let mut triangles = Vec::new();
    for j in 0..n {
        for i in 0..n {
            triangles.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
            triangles.push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let geometry = CpGeometry::new(&positions, &triangles);
    CpMesh {
        radii: geometry.vertex_radii.clone(),
        positions,
        triangles,
        geometry,
        quality: CpQuality::default(),
    }
}

#[test]
fn the_flat_hexagonal_packing_has_exact_gap_circles() {
    let cp = flat_lattice(6);
    let topo = Topology::new(cp.positions.len(), &cp.triangles).unwrap();
    for method in [
        GapMethod::Tangent,
        GapMethod::Contacts,
        GapMethod::SpherePlane,
    ] {
        let cs = gap_circles(&cp, &topo, method).unwrap();
        assert!(!cs.is_empty());
        for c in &cs {
            // By symmetry each gap has a circle about the vertex tangent to all six
            // incircles, and the six contact points lie on the circle of radius r_i
            // about it (round-off and the fit's stopping rule: 1e-9).
            assert!(
                c.error < 1e-9,
                "{method:?} vertex {}: {:e}",
                c.vertex,
                c.error
            );
            let v = cp.positions[c.vertex as usize];
            assert!((c.circle.centre - v).length() < 1e-9, "{method:?}");
            assert!(
                c.angle_deviation_deg.iter().all(|&a| a < 1e-6),
                "{method:?}"
            );
        }
    }
}

#[test]
fn gap_circles_on_curved_cp_meshes_are_close_and_contacts_fit_better_than_the_plane() {
    for surface in [TestSurface::Bump, TestSurface::Saddle] {
        let cp = cp_mesh(surface, 8, 4).unwrap();
        let topo = Topology::new(cp.positions.len(), &cp.triangles).unwrap();
        let tangent = gap_circles(&cp, &topo, GapMethod::Tangent).unwrap();
        let contacts = gap_circles(&cp, &topo, GapMethod::Contacts).unwrap();
        let plane = gap_circles(&cp, &topo, GapMethod::SpherePlane).unwrap();
        let interior = (0..topo.n_vertices())
            .filter(|&v| !topo.is_boundary_vertex(v))
            .count();
        assert_eq!(tangent.len(), interior);
        assert_eq!(contacts.len(), topo.n_vertices());
        let max =
            |cs: &[cpmesh_circles::gaps::GapCircle]| cs.iter().map(|c| c.error).fold(0.0, f64::max);
        // Approximate by nature (exact packings exist only on spheres and planes): a few
        // per cent of the radius (up to ~6 % next to the squeezed boundary faces of
        // these coarse patches), and not zero.
        for (name, cs) in [
            ("tangent", &tangent),
            ("contacts", &contacts),
            ("plane", &plane),
        ] {
            let m = max(cs);
            let mean = cs.iter().map(|c| c.error).sum::<f64>() / cs.len() as f64;
            let worst = cs
                .iter()
                .max_by(|a, b| a.error.total_cmp(&b.error))
                .unwrap();
            eprintln!(
                "{surface:?} {name}: max error {m:.3e} mean {mean:.3e} worst at {} boundary-near {}",
                worst.vertex,
                topo.ring(worst.vertex as usize)
                    .iter()
                    .any(|&w| topo.is_boundary_vertex(w as usize))
            );
            assert!(m > 1e-8 && m < 0.1, "{surface:?} {name}: {m:e}");
            if name == "tangent" {
                let a = cs.iter().map(|c| c.tangent_angle_deg).fold(0.0, f64::max);
                eprintln!("  tangent angle max {a:.3}°");
                // Incircles around a vertex lie in faces tilted by the dihedral angles
                // (≈ 10° on these coarse patches): no planar circle meets them all tangentially.
                assert!(a > 0.1 && a < 30.0, "{a}");
            }
        }
        // The least-squares fit through the contact points has a smaller sum of squared
        // distances than the sphere-plane circle it starts from, circle by circle.
        for (c, p) in contacts.iter().zip(&plane) {
            let ss = |k: &cpmesh_circles::Circle3| {
                topo.ring(c.vertex as usize)
                    .iter()
                    .map(|&w| {
                        let e = topo.find_edge(c.vertex, w).unwrap();
                        k.distance(cpmesh_circles::pattern::edge_contact(&cp, &topo, e))
                            .powi(2)
                    })
                    .sum::<f64>()
            };
            assert!(
                ss(&c.circle) <= ss(&p.circle) * (1.0 + 1e-12),
                "vertex {}",
                c.vertex
            );
        }
    }
}
