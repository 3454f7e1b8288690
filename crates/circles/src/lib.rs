//! cpmesh-circles: the circle geometry behind the circle-pattern stages
//! (`pattern.contacts`, `circles.gaps`, `ornaments.arcs`).
//!
//! * [`circle`]: circles in space ([`Circle3`]), concyclicity and planarity measures.
//! * [`pattern`]: the Fig. 5 pattern of contact points (triangles, circular quads,
//!   non-planar hexagons) of a CP mesh.
//! * [`gate`]: the exactness check every stage applies to its CP mesh input.
//! * [`fixtures`]: converged CP meshes of a bump and a saddle for tests and benchmarks.
//!
//! ```
//! use cpmesh_circles::{fixtures, pattern, circle};
//! use cpmesh_mesh::Topology;
//! let cp = fixtures::cp_mesh(fixtures::TestSurface::Bump, 4, 1).unwrap();
//! cpmesh_circles::gate::check_exact(&cp, false).unwrap();
//! let topo = Topology::new(cp.positions.len(), &cp.triangles).unwrap();
//! let p = pattern::contact_pattern(&cp, &topo, 0).unwrap();
//! // The edge quads of an exact CP mesh are circular (to round-off).
//! for f in p.faces.iter().filter(|f| f.kind == pattern::PatternFaceKind::EdgeQuad) {
//!     assert!(f.concyclicity < 1e-12 && f.nonplanarity < 1e-12);
//! }
//! # let _ = circle::Circle3::through;
//! ```

pub mod circle;
pub mod fixtures;
pub mod gate;
pub mod pattern;

pub use circle::Circle3;
pub mod arcs;
pub mod gaps;
pub mod small_lsq;
