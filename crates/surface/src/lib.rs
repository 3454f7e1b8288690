//! cpmesh-surface: reference surfaces Φ given by closest-point projection.
//!
//! A [`ReferenceSurface`] answers two queries: the closest point on Φ with the unit
//! normal there ([`SurfaceProjection`]), and the closest point on the boundary ∂Φ with
//! the unit tangent there ([`BoundaryProjection`]). The CP solver only ever sees these
//! two projections (paper §2.1), so analytic surfaces ([`analytic`]) and triangle meshes
//! ([`MeshSurface`]) are interchangeable.
//!
//! ```
//! use cpmesh_surface::{analytic::{HeightField, Domain, Height}, ReferenceSurface};
//! use glam::DVec3;
//! let bump = HeightField::new(Height::Bump { amplitude: 5.0, width: 10.0 }, Domain::Disk { radius: 20.0 });
//! let p = bump.project(DVec3::new(1.0, 2.0, 30.0));
//! assert!((p.point.z - bump.height(1.0, 2.0)).abs() < 1e-9 || p.point.z > 0.0);
//! let b = bump.project_boundary(DVec3::new(30.0, 0.0, 0.0)).expect("disk domain has a boundary");
//! assert!((b.point.x - 20.0).abs() < 1e-9);
//! ```

pub mod analytic;
pub mod building;
pub mod demo;
pub mod mesh_surface;

pub use mesh_surface::MeshSurface;

use glam::DVec3;

/// Closest point on Φ and the unit normal of Φ there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceProjection {
    pub point: DVec3,
    pub normal: DVec3,
}

/// Closest point on ∂Φ and the unit tangent of ∂Φ there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryProjection {
    pub point: DVec3,
    pub tangent: DVec3,
}

/// A reference surface known through its closest-point projections.
pub trait ReferenceSurface: Send + Sync {
    /// Closest point on Φ to `p`, with the unit normal there.
    fn project(&self, p: DVec3) -> SurfaceProjection;
    /// Closest point on Φ to `p`, with the direction in which the distance to Φ grows
    /// there instead of the normal: what f_prox needs, so that n·(p − foot) is the
    /// distance. The two differ on a polyhedral Φ where the foot point lies on an edge
    /// or a vertex inside Φ (a ridge, the tip of a spike), where n·(p − foot) with the
    /// normal of one face can be far below the distance. Default: [`Self::project`],
    /// right for smooth surfaces.
    fn project_distance(&self, p: DVec3) -> SurfaceProjection {
        self.project(p)
    }
    /// Closest point on ∂Φ to `p`, with the unit tangent there; `None` if Φ is closed.
    fn project_boundary(&self, p: DVec3) -> Option<BoundaryProjection>;
    /// The chart of a vertex kept on ∂Φ near `p`: its point on ∂Φ and the direction it
    /// moves in to first order. Default: the closest point and its unit tangent. Where
    /// ∂Φ has a corner at that point, the motion has two one-sided derivatives (into
    /// either side), and a surface may return their mean instead (see
    /// [`MeshSurface`]), which is the best linear model of both.
    fn boundary_chart(&self, p: DVec3) -> Option<BoundaryProjection> {
        self.project_boundary(p)
    }
    /// The point of ∂Φ reached from `p` (a point of ∂Φ) by moving `u` along the chart
    /// direction `a` of [`Self::boundary_chart`]. Default: the closest point on ∂Φ to
    /// p + u·a, which is what a smooth boundary needs; a polygonal ∂Φ walks the arc
    /// length |u| along itself instead, past its corners (a closest point would stop a
    /// vertex at a convex corner, whatever the step says).
    fn slide_boundary(&self, p: DVec3, a: DVec3, u: f64) -> Option<DVec3> {
        self.project_boundary(p + a * u).map(|b| b.point)
    }
    /// The point reached from `from` (a point of Φ) by going straight ahead on Φ along
    /// the tangent vector `step` for its length, with the normal there: the exponential
    /// map of a polyhedral Φ, which unfolds each face it crosses into the plane of the
    /// last. Unlike the projection of `from + step` it does not shrink a step across a
    /// crease of Φ (by the cosine of the bend, down to nothing at 90°). `None` where Φ
    /// has no such walk; callers then project `from + step`.
    fn walk(&self, from: DVec3, step: DVec3) -> Option<SurfaceProjection> {
        let _ = (from, step);
        None
    }
    /// Points of ∂Φ where the tangent turns by more than `min_turn` radians (corners).
    fn boundary_corners(&self, min_turn: f64) -> Vec<DVec3> {
        let _ = min_turn;
        Vec::new()
    }
    /// Whether Φ is a polyhedron (flat faces meeting at edges): points projected or
    /// walked onto it bend at its edges, which a linear model of a step does not see.
    fn is_polyhedral(&self) -> bool {
        false
    }
    /// Φ moved by `by`, built anew from moved data, so that its own arithmetic (closest
    /// points, walks) happens at the magnitude of the new coordinates. `None` where a
    /// surface cannot be moved; callers then stay in its coordinates.
    fn translated(&self, by: DVec3) -> Option<std::sync::Arc<dyn ReferenceSurface>> {
        let _ = by;
        None
    }
    /// Points of Φ that sample it densely enough to see a strip or a corner of it that
    /// another mesh no longer covers: its face centres, and per loop of ∂Φ its vertices
    /// and edge midpoints. `None` where Φ has no faces to sample (analytic surfaces);
    /// callers then sample Φ where their own mesh lies.
    fn coverage_samples(&self) -> Option<CoverageSamples> {
        None
    }
    /// Short description for reports.
    fn describe(&self) -> String;
}

/// Sample points of Φ for measuring how far Φ is from another mesh (the one-sided
/// distance Φ → mesh), see [`ReferenceSurface::coverage_samples`].
#[derive(Debug, Clone, Default)]
pub struct CoverageSamples {
    /// Points inside Φ (face centres).
    pub interior: Vec<DVec3>,
    /// Per loop of ∂Φ, points on it (vertices and edge midpoints, in loop order).
    pub boundary_loops: Vec<Vec<DVec3>>,
}

/// Project many points in parallel (order preserved).
pub fn project_all(surface: &dyn ReferenceSurface, points: &[DVec3]) -> Vec<SurfaceProjection> {
    use rayon::prelude::*;
    points.par_iter().map(|&p| surface.project(p)).collect()
}

/// Distance from `p` to the line through `q` with unit direction `t`.
pub fn distance_to_line(p: DVec3, q: DVec3, t: DVec3) -> f64 {
    let d = p - q;
    (d - t * d.dot(t)).length()
}

#[derive(Debug, thiserror::Error)]
pub enum SurfaceError {
    #[error("reference mesh is empty")]
    Empty,
    #[error("reference mesh: {0}")]
    Build(String),
    #[error("non-finite coordinate at reference-mesh vertex {0}")]
    NonFinite(usize),
}
