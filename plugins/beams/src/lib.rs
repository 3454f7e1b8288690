//! Torsion-free hex-dual beam structures of CP meshes (paper §3, Fig. 3, 10, 18) and
//! node standardization (Fig. 19).
//!
//! On a CP mesh the incircles of two faces f, g sharing an edge touch at the same
//! contact point t_e, so both incircle axes lie in the plane through t_e orthogonal to
//! the edge. Taking the incircle centre c_f as the node point and the incircle axis n_f
//! as the node axis, every beam c_f → c_g lies in one plane with both of its node axes:
//! the beam has no torsion, and a plate of height h between the two axes is an exactly
//! planar quad that can be cut flat. This works for any valence; valence-4/8 meshes give
//! quad-octagon structures (Fig. 10).
//!
//! * [`hex_dual`] builds the [`Beams`]: a [`Node`] per face, a [`Beam`] per interior
//!   edge with its plate, torsion angle, end cuts and plate non-planarity, plus the
//!   vertex nodes of the triangle mesh (beams along its edges).
//! * [`standardize`] groups nodes into types within a tolerance ([`NodeGeometry`]:
//!   angles between members around the axis and member inclinations to the axis).
//!   The guarantee: a node is of a type when some cyclic shift brings every one of
//!   its angles within the tolerance of the type's representative node. The grouping
//!   is set cover with an exact branch and bound on small components, never more
//!   types than first-fit or greedy set cover, with a lower bound beside the count
//!   (see [`grouping`]).
//! * [`flat_plates`] flattens the plates exactly into [`cpmesh_fab::FlatPart`]s.
//! * [`register`] adds the `beams.hexdual` stage: input `mesh` (CpMesh), outputs
//!   `beams` (Beams: [`Beams`]), `plates` (Parts: [`cpmesh_fab::PartSet`]) and `report`
//!   (Tables: [`cpmesh_fab::Report`], with every node type); files `nodes.csv`,
//!   `vertex_nodes.csv` (each node's type), `node_catalogue.csv`,
//!   `vertex_node_catalogue.csv` (one row per type: count, representative, its
//!   geometry), `beams.csv` (plate normal, ends after set-back, height, thickness),
//!   `hexdual.obj` (plates and node axes) and `hexdual_3d.dxf` (plates, beam lines,
//!   node and vertex node axes). Every CSV file starts with `#` comment lines that
//!   document its columns.
//!
//! Definitions used in the files and metrics:
//!
//! * torsion of a beam, d = c_g − c_f: the angle between the planes with normals
//!   d × n_f and d × n_g (`torsion_deg`, metric `max_torsion_angle_deg`);
//! * plate non-planarity: the distance between the plate's diagonals divided by its
//!   mean edge length (`plate_nonplanarity`, metric `max_plate_nonplanarity`);
//! * end-cut angle at an end (`end_cut_a_deg`, `end_cut_b_deg`): the angle in the plate
//!   between the beam direction pointing into the beam and the node axis, acos(d̂·n_a)
//!   and acos(−d̂·n_b); 90° is a square cut, the mitre angle is 90° minus it.
//!
//! ```
//! use cpmesh_cp::{optimize, CpMesh, CpOptions};
//! use cpmesh_plugin_beams::{hex_dual, flat_plates, HexDualOptions};
//! use cpmesh_surface::demo::{demo_surface, disk_patch, Connectivity};
//! use std::sync::Arc;
//!
//! let surface = demo_surface();
//! let (positions, triangles) = disk_patch(&surface, 3, Connectivity::Regular, 0.02, 1);
//! let result = optimize(&positions, &triangles, Arc::new(surface), &CpOptions::default(), None).unwrap();
//! let mesh = CpMesh::from_result(&result, &triangles);
//!
//! let beams = hex_dual(&mesh, &HexDualOptions::default()).unwrap();
//! assert_eq!(beams.nodes.len(), triangles.len());
//! assert!(beams.max_torsion_deg() < 1e-6);
//! assert!(beams.max_plate_nonplanarity() < 1e-9);
//! let plates = flat_plates(&beams);
//! // Ids follow cpmesh_fab::id: B, 1-based, padded to the beam count.
//! assert_eq!(plates.parts[0].id, beams.beam_ids().id(0));
//! ```

pub mod drawings;
pub mod grouping;
mod stage;
mod structure;
mod types;

pub use grouping::{Method, NodeTypes, first_fit, standardize, standardize_sweep};
pub use stage::{
    HexDualStage, NodeKind, axis_segment, beams_table, catalogue_table, dxf_3d, nodes_table,
    type_guarantee, types_summary, unit_suffix, write_beams_csv, write_catalogue_csv,
    write_nodes_csv, write_obj,
};
pub use structure::{
    Beam, Beams, BeamsError, HexDualOptions, Node, flat_plates, hex_dual, quad_nonplanarity,
    torsion_angle_deg,
};
pub use types::NodeGeometry;

/// Register this plugin's stages (`beams.hexdual`).
pub fn register(r: &mut cpmesh_pipeline::Registry) {
    r.add(Box::new(HexDualStage));
}
