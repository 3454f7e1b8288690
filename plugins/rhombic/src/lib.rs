//! The `cp.almost_rhombic` stage (paper §3 "Almost-rhombic quad meshes and sphere
//! packings", Fig. 17): a quad mesh optimized so that every quad v0v1v2v3 has equal
//! sums of opposite edge lengths, l01 + l23 = l12 + l30 (paper eq. 2), on a reference
//! surface Φ, with touching spheres S_i (centre v_i, radius r_i, r_i + r_j = l_ij on
//! every edge) at its vertices.
//!
//! Geometry (the facts the stage relies on, each measured in its metrics):
//!
//! * Touching spheres on a quad's four edges exist exactly when the quad condition
//!   holds: r0 + r1 = l01, r1 + r2 = l12, r2 + r3 = l23, r3 + r0 = l30 has a solution
//!   iff l01 − l12 + l23 − l30 = 0, and then as a one-parameter family
//!   (r0 + t, r1 − t, r2 + t, r3 − t). Fixing one sphere fixes all of a connected mesh
//!   whose vertices split into two classes (every quad mesh of a disk); the beauty term
//!   uses that freedom, and the freedom of the mesh on Φ, to keep neighbouring radii
//!   close.
//! * The contact point of S_i and S_j is w_ij = v_i + r_i (v_j − v_i)/l_ij. The four
//!   contact points of a quad lie on one circle, for every member of the family: four
//!   spheres touching in a cycle touch in concyclic points (invert in w01: S0 and S1
//!   become parallel planes, S2 and S3 spheres touching one plane each and each other,
//!   and their three contact points lie on a line; back, that line is a circle through
//!   w01). Measured: `contact_concyclicity`.
//! * The hybrid tri-quad mesh of Fig. 17 ([`derived::HybridMesh`]): the contact points
//!   as vertices, one circular quad per mesh quad, and per mesh vertex the polygon of
//!   the contact points on its edges split into triangles, so every face is planar.
//!
//! The solve ([`solve::optimize`]) and why the quad condition needs no residual of its
//! own, and why the beauty term is faded to zero, are described in [`solve`].
//!
//! ```
//! use cpmesh_plugin_rhombic::solve::{optimize, RhombicOptions, EXACT_BAR};
//! use cpmesh_surface::analytic::{Domain, Height, HeightField};
//! use glam::DVec3;
//! use std::sync::Arc;
//! // A 4 × 4 quad grid on a saddle over a square, slightly off the surface.
//! let phi = HeightField::new(Height::Saddle { curvature: 0.05 }, Domain::Rectangle { half_x: 4.0, half_y: 4.0 });
//! let (uv, quads) = cpmesh_mesh::generate::quad_grid(4, 4);
//! let positions: Vec<DVec3> = uv.iter().map(|p| {
//!     let (x, y) = (8.0 * p.x - 4.0, 8.0 * p.y - 4.0);
//!     DVec3::new(x + 0.1 * y.sin(), y, phi.height(x, y))
//! }).collect();
//! let r = optimize(&positions, &quads, Arc::new(phi), &RhombicOptions::default(), "grid", None).unwrap();
//! let q = &r.summary.quality;
//! assert!(r.summary.exact, "{:?}", r.summary.failures);
//! assert!(q.quad_condition <= EXACT_BAR && q.sphere_touching <= EXACT_BAR);
//! assert!(q.contact_concyclicity <= EXACT_BAR);
//! ```

pub mod derived;
pub mod quad;
pub mod residuals;
pub mod solve;
mod stage;

pub use stage::AlmostRhombic;

/// Registers `cp.almost_rhombic`.
pub fn register(r: &mut cpmesh_pipeline::Registry) {
    r.add(Box::new(AlmostRhombic));
}
