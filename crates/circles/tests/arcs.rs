//! Arc splines on converged CP meshes of a bump and a saddle meet the bars, and
//! miss them on an inexact mesh (so the measures can fail).

use cpmesh_circles::arcs::{gap_splines, mean_edge_length, spline_quality};
use cpmesh_circles::fixtures::{TestSurface, cp_mesh};
use cpmesh_cp::CpGeometry;
use cpmesh_mesh::Topology;
use glam::DVec3;

#[test]
fn arc_splines_close_with_common_tangents_on_exact_cp_meshes() {
    for surface in [TestSurface::Bump, TestSurface::Saddle] {
        let cp = cp_mesh(surface, 8, 6).unwrap();
        let topo = Topology::new(cp.positions.len(), &cp.triangles).unwrap();
        let splines = gap_splines(&cp, &topo);
        let interior = (0..topo.n_vertices())
            .filter(|&v| !topo.is_boundary_vertex(v))
            .count();
        assert_eq!(splines.len(), interior);
        assert!(
            splines
                .iter()
                .all(|s| s.arcs.len() == topo.valence(s.vertex as usize))
        );
        let q = spline_quality(&cp, &splines, mean_edge_length(&cp, &topo));
        eprintln!("{surface:?}: {q:?}");
        // The bars: tangent angle at a junction ≤ 1e-9°, end-point gap ≤ 1e-12 of
        // the mean edge, every arc tangent to the incircle it meets (same bar).
        assert!(q.junction_angle_deg <= 1e-9, "{surface:?} {q:?}");
        assert!(q.junction_gap_rel <= 1e-12, "{surface:?} {q:?}");
        assert!(q.incircle_tangent_angle_deg <= 1e-9, "{surface:?} {q:?}");
        assert!(q.incircle_distance_rel <= 1e-12, "{surface:?} {q:?}");
        // Every arc stays inside its vertex's sphere (the gap lies inside S_a).
        for s in &splines {
            let a = cp.positions[s.vertex as usize];
            let r = cp.radii[s.vertex as usize];
            for arc in &s.arcs {
                for i in 0..=8 {
                    assert!((arc.at(i as f64 / 8.0) - a).length() <= r * (1.0 + 1e-12));
                }
            }
        }
    }
}

#[test]
fn an_inexact_mesh_shows_in_the_measures() {
    let mut cp = cp_mesh(TestSurface::Bump, 6, 1).unwrap();
    let topo = Topology::new(cp.positions.len(), &cp.triangles).unwrap();
    // Move one interior vertex by 1 % of an edge: its incircles no longer touch.
    let v = (0..topo.n_vertices())
        .find(|&v| !topo.is_boundary_vertex(v) && v > 20)
        .unwrap();
    let h = mean_edge_length(&cp, &topo);
    cp.positions[v] += DVec3::new(0.01 * h, 0.0, 0.0);
    cp.geometry = CpGeometry::new(&cp.positions, &cp.triangles);
    let q = spline_quality(&cp, &gap_splines(&cp, &topo), h);
    assert!(
        q.junction_gap_rel > 1e-5 && q.junction_angle_deg > 1e-3,
        "{q:?}"
    );
}

#[test]
fn panel_pieces_are_flat_arcs_tangent_to_the_incircle_that_meet_across_edges() {
    use cpmesh_circles::arcs::{PanelFrame, panel_pieces, panel_seam_gap};
    for surface in [TestSurface::Bump, TestSurface::Saddle] {
        let cp = cp_mesh(surface, 6, 2).unwrap();
        let topo = Topology::new(cp.positions.len(), &cp.triangles).unwrap();
        let h = mean_edge_length(&cp, &topo);
        let pieces: Vec<_> = (0..cp.triangles.len())
            .map(|f| panel_pieces(&cp, &topo, f))
            .collect();
        let mut n = 0;
        for (f, ps) in pieces.iter().enumerate() {
            let t = cp.triangles[f];
            let interior = t
                .iter()
                .filter(|&&v| !topo.is_boundary_vertex(v as usize))
                .count();
            assert_eq!(ps.len(), 2 * interior, "face {f}");
            let frame = PanelFrame::new(t.map(|i| cp.positions[i as usize]));
            let inc = cp.geometry.incircles[f];
            let c = frame.flat(inc.centre);
            for p in ps.arcs() {
                n += 1;
                // One end on the incircle, with the arc's tangent there orthogonal to the
                // incircle's radius (common tangent): |centre distance| = ρ ± R.
                let d = ((p.centre[0] - c.x).powi(2) + (p.centre[1] - c.y).powi(2)).sqrt();
                let touch = (d - (inc.radius + p.radius))
                    .abs()
                    .min((d - (inc.radius - p.radius).abs()).abs());
                assert!(touch <= 1e-12 * h, "{surface:?} face {f}: {touch:e}");
                // The piece lies on the panel: its middle point is inside the triangle.
                let sweep = (p.end - p.start).rem_euclid(std::f64::consts::TAU);
                let m = p.start + 0.5 * sweep;
                let x = DVec3::new(
                    p.centre[0] + p.radius * m.cos(),
                    p.centre[1] + p.radius * m.sin(),
                    0.0,
                );
                let q = t.map(|i| frame.flat(cp.positions[i as usize]));
                for k in 0..3 {
                    let (a, b) = (q[k], q[(k + 1) % 3]);
                    let s = (b - a).x * (x - a).y - (b - a).y * (x - a).x;
                    assert!(s >= 0.0, "{surface:?} face {f}: piece outside its panel");
                }
            }
        }
        assert!(n > 100);
        let seam = panel_seam_gap(&cp, &topo, &pieces, h);
        eprintln!("{surface:?}: {n} pieces, seam gap {seam:.2e}");
        assert!(seam <= 1e-12, "{surface:?}: seam gap {seam:e}");
    }
}
