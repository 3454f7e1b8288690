//! How much of Φ a mesh covers: the one-sided distance Φ → mesh, overall and per loop of
//! ∂Φ, and the verdict built on it. δ_bp and the drift from Φ say that the mesh is a CP
//! mesh near Φ; they do not see a strip of Φ the mesh no longer reaches (a tube's second
//! loop slid up the wall) or a corner it cuts off. Measured for the result and for the
//! start, so that what the start's resolution could not follow is told apart from what
//! the solve gave up.

use cpmesh_mesh::Topology;
use cpmesh_surface::{CoverageSamples, MeshSurface, ReferenceSurface};
use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

/// The one-sided distances of Φ's samples to a mesh (model units, and as a fraction of
/// the start's bounding-box diagonal).
#[derive(Debug, Clone, Serialize, Default, PartialEq)]
pub struct Coverage {
    /// Largest distance of a sample of Φ (face centres, points of ∂Φ) to the mesh.
    pub phi_to_mesh: f64,
    pub phi_to_mesh_fraction: f64,
    /// Per loop of ∂Φ: the largest distance of its points to the mesh (a strip along
    /// it left uncovered).
    pub loop_to_mesh: Vec<f64>,
    /// Per loop of ∂Φ: the largest distance of its points to the mesh's boundary (the
    /// loop is not where the mesh's edge is: pulled in, slid away, corners cut).
    pub loop_to_boundary: Vec<f64>,
    pub loop_to_boundary_fraction: Vec<f64>,
}

/// What the verdict measured: coverage of the result and the start, which loops of ∂Φ
/// the solve kept a mesh loop on, and knife-edge faces (the failures are obstructions of
/// the summary).
#[derive(Debug, Clone, Serialize, Default)]
pub struct CoverageReport {
    /// The diagonal the fractions are of (the start's bounding box, model units).
    pub diagonal: f64,
    /// Where the samples of Φ come from: Φ's own faces and boundary, or (an analytic Φ)
    /// the start's face centres and boundary points projected onto Φ and ∂Φ.
    pub sampled: String,
    /// `None` where the mesh could not be measured (no faces left to project onto).
    pub result: Option<Coverage>,
    pub start: Option<Coverage>,
    /// Per loop of ∂Φ: whether a loop of the mesh is kept on it (`boundary_loops`).
    pub loop_kept: Vec<bool>,
    /// Faces of the result with an angle below [`crate::SLIVER_ANGLE_DEG`] (panels with a
    /// knife edge), and of the start.
    pub knife_edge_faces: usize,
    pub start_knife_edge_faces: usize,
}

/// The samples of Φ: its own where it has faces, otherwise the start mesh's face
/// centres projected onto Φ and its boundary points (vertices, edge midpoints) onto ∂Φ,
/// per loop of the start. Returns them with a description of where they came from.
pub(crate) fn samples_of(
    surface: &dyn ReferenceSurface,
    start: &[DVec3],
    triangles: &[[u32; 3]],
    topology: &Topology,
) -> (CoverageSamples, &'static str) {
    if let Some(s) = surface.coverage_samples() {
        return (s, "Φ's face centres, boundary vertices and edge midpoints");
    }
    let interior = triangles
        .par_iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| start[v as usize]);
            surface.project((a + b + c) / 3.0).point
        })
        .collect();
    let boundary_loops = topology
        .boundary_loops()
        .iter()
        .filter_map(|l| {
            let mut points = Vec::with_capacity(2 * l.len());
            for (k, &v) in l.iter().enumerate() {
                let (p, q) = (start[v as usize], start[l[(k + 1) % l.len()] as usize]);
                points.push(surface.project_boundary(p)?.point);
                points.push(surface.project_boundary((p + q) / 2.0)?.point);
            }
            Some(points)
        })
        .collect();
    (
        CoverageSamples {
            interior,
            boundary_loops,
        },
        "the start's face centres and boundary points projected onto Φ and ∂Φ (Φ has no faces of its own)",
    )
}

/// The coverage of Φ (its `samples`) by the mesh (`positions`, `triangles`); `None` when
/// the mesh has no usable faces to project onto.
pub(crate) fn measure(
    samples: &CoverageSamples,
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    diagonal: f64,
) -> Option<Coverage> {
    if positions.iter().any(|p| !p.is_finite()) {
        return None;
    }
    let mesh = MeshSurface::new(positions, triangles).ok()?;
    let to_mesh = |p: DVec3| (mesh.project(p).point - p).length();
    let interior = samples
        .interior
        .par_iter()
        .map(|&p| to_mesh(p))
        .reduce(|| 0.0, f64::max);
    let (loop_to_mesh, loop_to_boundary): (Vec<f64>, Vec<f64>) = samples
        .boundary_loops
        .iter()
        .map(|l| {
            l.par_iter()
                .map(|&p| {
                    let b = mesh
                        .project_boundary(p)
                        .map_or(f64::INFINITY, |b| (b.point - p).length());
                    (to_mesh(p), b)
                })
                .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)))
        })
        .unzip();
    let phi_to_mesh = loop_to_mesh.iter().copied().fold(interior, f64::max);
    Some(Coverage {
        phi_to_mesh,
        phi_to_mesh_fraction: phi_to_mesh / diagonal,
        loop_to_boundary_fraction: loop_to_boundary.iter().map(|d| d / diagonal).collect(),
        loop_to_mesh,
        loop_to_boundary,
    })
}

/// Per loop of ∂Φ (`samples`), whether one of the mesh's `kept` loops (vertex lists of
/// the start `positions`) lies on it: the loop holding the sample nearest to the mesh
/// loop's first vertex.
pub(crate) fn kept_loops_of_phi(
    samples: &CoverageSamples,
    positions: &[DVec3],
    kept: &[&[u32]],
) -> Vec<bool> {
    let mut on = vec![false; samples.boundary_loops.len()];
    for l in kept {
        let Some(&v) = l.first() else { continue };
        let p = positions[v as usize];
        let nearest = samples
            .boundary_loops
            .iter()
            .enumerate()
            .flat_map(|(k, pts)| pts.iter().map(move |q| (k, (*q - p).length_squared())))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((k, _)) = nearest {
            on[k] = true;
        }
    }
    on
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpmesh_surface::building::open_tube;

    /// A tube whose upper third is cut away leaves a strip of Φ uncovered: Φ → mesh is the
    /// height of the strip (to the sampling's resolution), the lower loop stays covered.
    #[test]
    fn a_lost_strip_is_measured_as_its_width() {
        let (p, t) = open_tube(1.0, 3.0, 24, 12);
        let phi = MeshSurface::new(&p, &t).unwrap();
        let samples = phi.coverage_samples().unwrap();
        // The lower 8 of 12 rings: z ≤ 2.
        let kept: Vec<[u32; 3]> = t
            .iter()
            .copied()
            .filter(|f| f.iter().all(|&v| p[v as usize].z <= 2.0 + 1e-9))
            .collect();
        let c = measure(&samples, &p, &kept, 1.0).unwrap();
        // The upper loop at z = 3 is 1 from the cut edge at z = 2 (up to the chord of a
        // segment, 1 − cos(π/24) < 0.01).
        let top = samples
            .boundary_loops
            .iter()
            .position(|l| l[0].z > 2.5)
            .unwrap();
        assert!((c.loop_to_mesh[top] - 1.0).abs() < 1e-2, "{c:?}");
        assert!((c.phi_to_mesh - 1.0).abs() < 1e-2, "{c:?}");
        assert!(c.loop_to_mesh[1 - top] < 1e-12, "{c:?}");
        // The full tube covers its own samples exactly.
        let full = measure(&samples, &p, &t, 1.0).unwrap();
        assert!(full.phi_to_mesh < 1e-12, "{full:?}");
        assert!(full.loop_to_boundary.iter().all(|d| *d < 1e-12), "{full:?}");
    }
}
