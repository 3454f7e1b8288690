//! Tri-hex meshes of CP meshes (paper §3 "Tri-hex meshes", Fig. 12 and 16).
//!
//! **Layout.** The vertices are the incircle contact points, one per CP edge (on a CP
//! mesh both incircles of an edge touch it at the same point; the mesh's
//! [`cpmesh_cp::CpDerived::edge_contacts`] average the two). The faces are one polygon
//! per CP vertex — the contact points of its edges in ring order, a hexagon at valence
//! 6, at a boundary vertex the open fan closed by the chord between its two boundary
//! contact points — and one triangle per CP face (its three contact points, planar by
//! construction). A boundary vertex of valence 2 has two contact points and no polygon;
//! valences above `max_valence` (default 12, at most 32) are refused with an error
//! naming the vertex. Every tri-hex edge is a side of exactly one face triangle.
//!
//! **Optimization** (Gauss-Newton on `cpmesh_lsq`, residuals with exact Jacobians in
//! [`residuals`], all divided by the mean tri-hex edge length L). The unknowns are the
//! vertices and, per polygon with four or more vertices, its plane (three unknowns in
//! a chart about the starting plane, [`residuals::PlaneDistance`]):
//!
//! * (i) non-planarity, weight 1: per vertex of every such polygon, its distance to
//!   the polygon's plane / L;
//! * (ii) irregularity, weight w_r: per vertex of every interior such polygon,
//!   (|x_i − c| − ρ̄) / L, c the vertex centroid and ρ̄ the mean distance from it, both
//!   taken at the start of each round ([`residuals::SphereDistance`]): the
//!   circumscribed sphere is centred at the centre of mass, so (ii)'s second condition
//!   holds (up to a round's lag) and the residual measures the first;
//! * (iii) closeness, weight w_c: (x_e − t_e) / L, t_e the original contact point.
//!
//! No residual couples two vertices (a residual of a polygon's vertices alone, such
//! as distances between its diagonals or a sphere moving with them, couples each
//! vertex with about ten others): the vertices are eliminated first
//! ([`cpmesh_lsq::Ordering::EliminateFirst`]) and the Cholesky factor is that of three
//! unknowns per CP vertex on the CP mesh's graph, 6.1 instead of 50 Gflop per
//! factorization at 100 000 faces. The reported non-planarity is measured from the
//! vertices alone (distance between crossing diagonals / mean edge length), not from
//! the planes.
//!
//! Weights multiply squared residuals. The continuation starts at w_c =
//! `closeness_weight` (0.1) and w_r = `regularity_weight` (0.01) and multiplies both by
//! `fade` (0.01) after every round; the non-planarity a weight leaves behind is
//! proportional to it (about 0.01·w_c on the demo patches), so the first rounds decide
//! the shape and the last ones only make it exact. It ends at the first round whose
//! polygons all reach `planarity_target` (1e-11, relative non-planarity: largest
//! distance between crossing diagonals / mean edge length) and fails after `max_rounds`
//! (8). Each round is a row of the trade-off table (planarity against shift,
//! [`Round`]), plotted as an SVG. All rounds share one ordering and symbolic
//! factorization ([`cpmesh_lsq::Continuation`]); a round ends at its first accepted
//! Gauss-Newton step ([`round_solver`]).
//!
//! **Beams.** A beam along every tri-hex edge; a node at every vertex with the axis the
//! bisector of the unit normals of the (exactly planar) face triangles meeting there:
//! the symmetry axis of the joint between the two triangle panels, which at the original
//! contact points lies in the plane through t_e orthogonal to the CP edge, the plane that
//! holds both incircle axes. The torsion of every beam (angle between the planes spanned
//! by the beam and each end's axis, [`cpmesh_plugin_beams::torsion_angle_deg`]) is
//! reported; these beams are not torsion-free in general.
//!
//! The stage `panels.trihex` ([`register`]): input `mesh` (CpMesh), outputs `panels`
//! (Parts) and `report` (Tables with the trade-off table and figure); files
//! `trihex.obj` (one group per part id), `trihex_polygons.csv`, `trihex_nodes.csv`,
//! `trihex_beams.csv`, `trihex_tradeoff.csv`, `trihex_tradeoff.svg`.
//!
//! ```
//! use cpmesh_cp::demo_cp_mesh;
//! use cpmesh_plugin_trihex::{TriHexOptions, flat_panels, trihex};
//! use cpmesh_surface::demo::Connectivity;
//!
//! let mesh = demo_cp_mesh(6, Connectivity::Regular, 1).unwrap();
//! let opts = TriHexOptions::default();
//! let t = trihex(&mesh, &opts).unwrap();
//! assert!(t.max_hexagon_nonplanarity() <= 1e-10);
//! assert!(t.max_shift() < 0.1);
//! let parts = flat_panels(&t, &opts).unwrap();
//! assert_eq!(parts.parts.len(), t.polygons.len() + t.triangles.len());
//! ```

mod plot;
pub mod residuals;
mod stage;
mod structure;

pub use plot::tradeoff_figure;
pub use stage::{TriHexStage, tradeoff_table};
pub use structure::{
    Round, TriHex, TriHexBeam, TriHexError, TriHexOptions, TriHexTimes, VertexPolygon, flat_panels,
    round_solver, trihex,
};

/// Register this plugin's stage (`panels.trihex`).
pub fn register(r: &mut cpmesh_pipeline::Registry) {
    r.add(Box::new(TriHexStage));
}
