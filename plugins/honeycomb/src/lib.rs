//! Honeycomb panels of CP meshes (paper §3 "Filling hexagons", Fig. 11).
//!
//! The hex dual of a CP mesh has a node per face on the face's incircle axis; the nodes
//! around an interior CP vertex form a dual face (a hexagon at valence 6), which is not
//! planar. Each dual face gets one new vertex, the *apex*, and is split into quads
//! (apex, n_2j, n_2j+1, n_2j+2) around it: k/2 quads for an even valence k, and for an
//! odd k (k−1)/2 quads and one triangle (apex, n_k−1, n_0), which is planar anyway.
//! Boundary CP vertices have open dual faces and get no panels. Interior valences 3 to
//! `max_valence` (default 12) are handled; a larger valence is refused with an error
//! naming the vertex.
//!
//! **Optimization** (Gauss-Newton on `cpmesh_lsq`, each residual with its exact
//! Jacobian, see [`residuals`]): unknowns are the apexes (3 coordinates) and one slide
//! per node along its incircle axis, so every node stays *on* its axis: any point of the
//! axis keeps the hex-dual beams torsion-free (both end axes lie in the beam's plane on
//! a CP mesh), and apexes plus slides leave enough freedom (about 3 unknowns per dual
//! face for the 3 planarity conditions of a hexagon, plus one slide per node). Residuals,
//! all divided by the mean hex-dual edge length L (so dimensionless):
//!
//! * quad planarity, weight 1: det[p1 − a, p2 − a, p3 − a] / L³;
//! * apex fairness, weight w: (a − t) / L, t the centroid of the dual face's incircle
//!   centres raised by `apex_depth`·L along the vertex normal (mean of its faces' axes);
//! * node slide, weight w: s / L.
//!
//! The dual faces and beams are the mesh's hex dual ([`cpmesh_cp::CpMesh::derived`]).
//!
//! The fairness weight w starts at `fairness_weight` (1e-2) and is multiplied by
//! `fade` (1e-2) after every round until every quad's non-planarity (distance between
//! the diagonals / mean edge length) is at most `planarity_target` (1e-10), and fails
//! after `max_rounds` (8). The non-planarity a weight leaves behind is proportional to
//! it, so the fair terms pick the solution and the last rounds only make it exact; a
//! single jump to a vanishing weight does not work: with the fair terms gone the apexes
//! are nearly free and the Gauss-Newton steps too long to be accepted. All rounds share
//! one ordering and symbolic factorization ([`cpmesh_lsq::Continuation`]), the apexes
//! are eliminated first (no two share a residual), a round stops once an accepted step
//! gains less than 10 % of the cost ([`round_solver`]), and no step moves a slide or
//! an apex coordinate by more than 0.1 L (a longer one is shortened, not rejected).
//!
//! Reported: per quad the non-planarity, per node its distance from its axis (round-off
//! here, since nodes move along their axes) and its slide, per hex-dual beam the torsion
//! angle with the moved nodes ([`cpmesh_plugin_beams::torsion_angle_deg`]); the flat
//! panels ([`flat_panels`], flattened by [`cpmesh_fab::flatten_polygon`]) with their
//! flattening error.
//!
//! The stage `panels.honeycomb` ([`register`]): input `mesh` (CpMesh), outputs `panels`
//! (Parts) and `report` (Tables); files `honeycomb.obj` (one group per part id),
//! `honeycomb_panels.csv`, `honeycomb_nodes.csv`, `honeycomb_beams.csv`.
//!
//! ```
//! use cpmesh_cp::demo_cp_mesh;
//! use cpmesh_plugin_honeycomb::{HoneycombOptions, flat_panels, honeycomb};
//! use cpmesh_surface::demo::Connectivity;
//!
//! let mesh = demo_cp_mesh(3, Connectivity::Regular, 1).unwrap();
//! let h = honeycomb(&mesh, &HoneycombOptions::default()).unwrap();
//! assert!(h.max_nonplanarity() <= 1e-10);
//! assert!(h.max_axis_distance() < 1e-12);
//! let parts = flat_panels(&h, "Q").unwrap();
//! assert!(parts.parts[0].id.starts_with('Q'));
//! assert!(parts.parts.iter().all(|p| p.flatness_error < 1e-12));
//! ```

pub mod residuals;
mod stage;
mod structure;

pub use stage::HoneycombStage;
pub use structure::{
    DualFace, Honeycomb, HoneycombError, HoneycombOptions, HoneycombTimes, Panel, Round,
    flat_panels, honeycomb, round_solver,
};

/// Register this plugin's stage (`panels.honeycomb`).
pub fn register(r: &mut cpmesh_pipeline::Registry) {
    r.add(Box::new(HoneycombStage));
}
