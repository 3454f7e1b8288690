//! The conformal modulus of an annulus (a tube, a vault between two edges): the one number
//! a connectivity fixes for its CP meshes and Φ fixes for itself. With both loops on ∂Φ
//! an exact CP mesh on Φ exists only where the two agree; the mismatch says how far the
//! mesh must leave ∂Φ (or Φ) instead.
//!
//! The modulus is measured as 1/E, E the Dirichlet energy of the harmonic function that
//! is 0 on one loop and 1 on the other: for a straight tube of height h and circumference
//! c, u = z/h and E = c/h, so the modulus is h/c. On a mesh E is the cotangent form of
//! the piecewise-linear u (exact for linear u). Φ's modulus is taken on the start, whose
//! vertices lie on Φ; the connectivity's with every face equilateral (the metric an
//! isotropic CP mesh is near, all cotangents 1/√3).

use cpmesh_mesh::Topology;
use glam::DVec3;
use serde::Serialize;

/// The moduli (height over circumference) of an annulus and their mismatch.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ModulusReport {
    /// Φ's, measured on the start (cotangent weights of its geometry).
    pub phi: f64,
    /// The connectivity's (every face equilateral).
    pub connectivity: f64,
    /// The result's (cotangent weights of its geometry).
    pub result: f64,
    /// connectivity / phi − 1: above 0 the connectivity is too long for Φ (too many rings
    /// for its segments), below 0 too short.
    pub mismatch: f64,
    /// result / phi − 1: how far the exact mesh's own modulus is from Φ's (with both
    /// loops on ∂Φ it cannot differ much; a loop that left ∂Φ shows here).
    pub result_mismatch: f64,
}

/// The modulus 1/E of a mesh with exactly two boundary loops (`None` otherwise, or when
/// the harmonic function does not converge), see the module doc. One definition with the
/// remesher's annulus lattice, which fits its connectivity to this number.
pub use cpmesh_remesh::annulus::annulus_modulus;

/// The moduli of start (as Φ's), connectivity and result, for a mesh with two boundary
/// loops; `None` otherwise.
pub(crate) fn report(
    start: &[DVec3],
    result: &[DVec3],
    topology: &Topology,
) -> Option<ModulusReport> {
    let phi = annulus_modulus(Some(start), topology)?;
    let connectivity = annulus_modulus(None, topology)?;
    let result = annulus_modulus(Some(result), topology).unwrap_or(f64::NAN);
    Some(ModulusReport {
        phi,
        connectivity,
        result,
        mismatch: connectivity / phi - 1.0,
        result_mismatch: result / phi - 1.0,
    })
}

/// The conformal modulus of a quad (a disk with four marked boundary vertices, the
/// corners, in the order of their boundary loop): 1/E for the harmonic function that is
/// 0 on the side from `corners[0]` to `corners[1]`, 1 on the side from `corners[2]` to
/// `corners[3]`, and free (Neumann) on the two others. A rectangle a × b with the first
/// side of length b has a/b. `None` unless the corners are on one boundary loop in that
/// order, or when the solve does not converge.
pub fn quad_modulus(
    positions: Option<&[DVec3]>,
    topology: &Topology,
    corners: [u32; 4],
) -> Option<f64> {
    let lp = topology
        .boundary_loops()
        .iter()
        .find(|l| l.contains(&corners[0]))?;
    let at = |c: u32| lp.iter().position(|&v| v == c);
    let start = at(corners[0])?;
    // Positions of the corners along the loop, counted from corners[0].
    let offsets: Vec<usize> = corners
        .iter()
        .map(|&c| at(c).map(|k| (k + lp.len() - start) % lp.len()))
        .collect::<Option<_>>()?;
    if !offsets.windows(2).all(|w| w[0] < w[1]) {
        return None;
    }
    let mut u = vec![f64::NAN; topology.n_vertices()];
    for (k, &v) in lp.iter().cycle().skip(start).take(lp.len()).enumerate() {
        if k <= offsets[1] {
            u[v as usize] = 0.0;
        } else if (offsets[2]..=offsets[3]).contains(&k) {
            u[v as usize] = 1.0;
        }
    }
    let w = cpmesh_remesh::annulus::dirichlet_weights(positions, topology);
    let (_, energy) = cpmesh_remesh::annulus::dirichlet_minimizer(topology, &w, &u, None)?;
    (energy > 0.0 && energy.is_finite()).then(|| 1.0 / energy)
}

/// The quad moduli of start (as Φ's), connectivity and result for a disk with four
/// pinned corners (in loop order); `None` otherwise.
pub(crate) fn quad_report(
    start: &[DVec3],
    result: &[DVec3],
    topology: &Topology,
    corners: [u32; 4],
) -> Option<ModulusReport> {
    let phi = quad_modulus(Some(start), topology, corners)?;
    let connectivity = quad_modulus(None, topology, corners)?;
    let result = quad_modulus(Some(result), topology, corners).unwrap_or(f64::NAN);
    Some(ModulusReport {
        phi,
        connectivity,
        result,
        mismatch: connectivity / phi - 1.0,
        result_mismatch: result / phi - 1.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpmesh_surface::building::open_tube;

    /// A straight tube's modulus is its height over its circumference: the mesh's
    /// circumference is 2n sin(π/n) r (0.07 % short at 48 segments), and the cotangent
    /// form is exact for the linear u = z/h up to the faces' tilt (rings a half segment
    /// apart make faces lean in by the sagitta, 1 − cos(π/48) ≈ 2e-3 of r; measured
    /// 2.0e-4 relative), hence the bound of 1e-3.
    #[test]
    fn a_tube_has_height_over_circumference() {
        let (p, t) = open_tube(1.0, 3.0, 48, 28);
        let topo = Topology::new(p.len(), &t).unwrap();
        let m = annulus_modulus(Some(&p), &topo).unwrap();
        let c = 2.0 * 48.0 * (std::f64::consts::PI / 48.0).sin();
        assert!((m - 3.0 / c).abs() < 1e-3 * m, "{m} vs {}", 3.0 / c);
        // The same tube stretched to twice its height: same connectivity, twice the
        // modulus on the geometry; the connectivity's own modulus does not change.
        let tall: Vec<DVec3> = p.iter().map(|q| DVec3::new(q.x, q.y, 2.0 * q.z)).collect();
        let m2 = annulus_modulus(Some(&tall), &topo).unwrap();
        assert!((m2 / m - 2.0).abs() < 2e-3, "{m2} vs {m}");
        let mc = annulus_modulus(None, &topo).unwrap();
        // With unit equilateral faces the tube is 48 round and 28 rows of √3/2 high.
        let expected = 28.0 * 3f64.sqrt() / 2.0 / 48.0;
        assert!(
            (mc - expected).abs() < 1e-3 * expected,
            "{mc} vs {expected}"
        );
    }

    #[test]
    fn a_disk_has_no_annulus_modulus() {
        let (p, t) = cpmesh_surface::building::hypar_roof(1.0, 1.0, 0.1, 3, 3);
        let topo = Topology::new(p.len(), &t).unwrap();
        assert_eq!(annulus_modulus(Some(&p), &topo), None);
    }

    /// A grid of squares over a × b split by diagonals: the quad modulus with the first
    /// side along b is a/b (the cotangent form is exact for the linear u = x/a); the
    /// same grid stretched by 2 along x doubles it, the connectivity's stays.
    #[test]
    fn a_rectangle_has_its_aspect_ratio_as_quad_modulus() {
        let (p, t) = cpmesh_surface::building::hypar_roof(10.0, 6.0, 0.0, 20, 12);
        let topo = Topology::new(p.len(), &t).unwrap();
        // Corners of the grid, in the loop's order whichever way it runs.
        let corner_ids = [0u32, 20, 12 * 21 + 20, 12 * 21];
        let lp = &topo.boundary_loops()[0];
        let mut corners: Vec<u32> = lp
            .iter()
            .copied()
            .filter(|v| corner_ids.contains(v))
            .collect();
        let first = corners.iter().position(|&c| c == 0).unwrap();
        corners.rotate_left(first);
        let c: [u32; 4] = corners.try_into().unwrap();
        let m = quad_modulus(Some(&p), &topo, c).unwrap();
        // Side 0 → next corner is one edge of the rectangle: either the 20 m or the 12 m one.
        let expected = if c[1] == 20 { 12.0 / 20.0 } else { 20.0 / 12.0 };
        assert!((m - expected).abs() < 1e-9 * expected, "{m} vs {expected}");
        let wide: Vec<DVec3> = p.iter().map(|q| DVec3::new(2.0 * q.x, q.y, q.z)).collect();
        let m2 = quad_modulus(Some(&wide), &topo, c).unwrap();
        let ratio = if c[1] == 20 { 0.5 } else { 2.0 };
        assert!((m2 / m - ratio).abs() < 1e-9, "{m2} vs {m}");
        assert!(quad_modulus(None, &topo, c).is_some());
        // Out of loop order: no modulus.
        assert_eq!(
            quad_modulus(Some(&p), &topo, [c[0], c[2], c[1], c[3]]),
            None
        );
    }
}
