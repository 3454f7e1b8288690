//! Options of the CP solver; they double as the `[stage.options]` of `cp.optimize`
//! and the flags of `cpmesh optimize`: the [`StageOptions`] derive makes the option
//! list (names, types, defaults, bounds, one-line docs: each field's first doc
//! paragraph) from this struct, so the three cannot disagree.

use cpmesh_lsq::Ordering;
use cpmesh_pipeline::{OptionEnum, StageOptions};
use serde::{Deserialize, Serialize};

/// Which circle-packing functional to minimise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, OptionEnum)]
#[serde(rename_all = "snake_case")]
pub enum Energy {
    /// f_bp (eq. 5): positions and one radius per vertex, one residual per edge; sparser
    /// normal equations and prescribed radii.
    #[default]
    Bp,
    /// f_cp (eq. 4): vertex positions only, one residual per interior edge.
    Cp,
}

/// How boundary corners of ∂Φ are treated. Sliding, the boundary vertices pass the
/// corners and the edge between them cuts each corner off (a roof over 20 × 12 m: 1.6 %
/// of the diagonal, 38 cm). Pinned, a disk with k marked corners keeps k − 3 conformal
/// moduli (its Möbius maps fix three boundary points): a CP mesh whose boundary follows
/// ∂Φ through fixed corners generally exists only off Φ, so the solve keeps the boundary
/// on ∂Φ and lets the interior leave Φ as far as the moduli need.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, OptionEnum)]
#[serde(rename_all = "snake_case")]
pub enum CornerMode {
    /// Each corner of ∂Φ that the start has a vertex on (a remesh keeps one on every
    /// corner) is pinned, the others slide.
    #[default]
    Auto,
    /// The mesh boundary vertex nearest each corner is pinned to the corner.
    Pinned,
    /// Boundary vertices slide freely along ∂Φ, past corners.
    Slide,
}

/// Which boundary loops of the mesh are kept on ∂Φ. A planar domain with b boundaries
/// has 3b − 6 conformal moduli (b ≥ 3; one for a cylinder): a mesh whose every loop
/// follows ∂Φ exists only if its connectivity happens to match them. Leaving the inner
/// loops free on Φ (the paper's Great Court roof, Fig. 9c) lets the mesh choose them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, OptionEnum)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryLoops {
    /// Both loops of an annulus (a tube, a tower: one modulus, which a start made for it
    /// matches, see `cpmesh_remesh::annulus`); the outer one only with three or more.
    #[default]
    Auto,
    /// Only the outer loop (the longest) is kept on ∂Φ; the others move freely on Φ.
    Outer,
    /// Every loop is kept on ∂Φ.
    All,
}

impl BoundaryLoops {
    /// What the option means for a mesh of `topology`: `Auto` is `All` on an annulus
    /// (connected, genus 0, two loops) and `Outer` otherwise.
    pub fn resolve(self, topology: &cpmesh_mesh::Topology) -> BoundaryLoops {
        match self {
            BoundaryLoops::Auto if cpmesh_remesh::annulus::is_annulus(topology) => {
                BoundaryLoops::All
            }
            BoundaryLoops::Auto => BoundaryLoops::Outer,
            other => other,
        }
    }
}

/// Options of [`crate::optimize`]. Defaults follow the paper (λ1 = λ2 = λ3 = 1). The
/// `#[option]` defaults are the ones `Default` gives (a test in plugins/cp checks it).
#[derive(Debug, Clone, Serialize, Deserialize, StageOptions)]
#[serde(deny_unknown_fields, default)]
pub struct CpOptions {
    /// Functional: bp (radii as unknowns, eq. 5) or cp (eq. 4)
    #[option(default = "bp")]
    pub energy: Energy,
    /// λ1, weight of f_cp / f_bp
    #[option(default = 1.0, min = 0.0)]
    pub weight_cp: f64,
    /// λ2, weight of f_prox (closeness to Φ)
    #[option(default = 1.0, min = 0.0)]
    pub weight_prox: f64,
    /// λ3, weight of f_prox∂ (boundary on ∂Φ); lower it when the boundary cannot follow ∂Φ
    ///
    /// Lower it for cylinders and other meshes whose boundary cannot follow ∂Φ exactly.
    #[option(default = 1.0, min = 0.0)]
    pub weight_boundary: f64,
    /// Gauss-Newton iterations over all rounds
    #[option(default = 100, min = 1)]
    pub max_iterations: usize,
    /// Target δ_bp; below it the mesh counts as an exact CP mesh
    ///
    /// Where the mesh's double-precision floor of δ_bp is higher (very short edges far
    /// from the origin, see `delta_bp_roundoff`), the floor is the target and the
    /// summary says so.
    #[option(default = 1e-12, min = 0.0)]
    pub cp_tolerance: f64,
    /// Boundary corners of ∂Φ: pin those the start has a vertex on (auto), pin the nearest vertex to each (pinned), or let vertices slide past (slide: the edge cuts the corners)
    ///
    /// With pinned corners the boundary stays on ∂Φ through them and the interior
    /// leaves Φ a little where the corners' conformal moduli need it (the summary says
    /// how far); sliding, every disk is conformally reachable on Φ but its corners are
    /// cut off, which the coverage verdict fails.
    #[option(default = "auto")]
    pub corners: CornerMode,
    /// Boundary loops kept on ∂Φ: auto (both loops of an annulus, the outer one otherwise), the outer (longest) only, the inner ones free on Φ (paper Fig. 9c), or all
    ///
    /// A free loop slides along Φ and gives up the strip it leaves (a tube's second
    /// loop slid up a third of the wall): a choice, not the default, where the start's
    /// connectivity fits Φ's modulus (`cpmesh remesh`'s annulus lattice does).
    #[option(default = "auto")]
    pub boundary_loops: BoundaryLoops,
    /// Refuse an input farther from Φ than this fraction of its bounding-box diagonal (another object, other units)
    ///
    /// The largest distance of an input vertex to Φ is measured before solving: a mesh
    /// far from Φ would be projected onto it in one step and collapse.
    #[option(default = 0.05, min = 1e-12)]
    pub max_reference_distance: f64,
    /// Go on when the result is not an exact CP mesh or not a success (Φ lost, a boundary loop off ∂Φ, knife-edge faces; flagged); otherwise a pipeline stops and `cpmesh optimize` exits 3
    ///
    /// The solver itself ignores it: it tells the caller (the `cp.optimize` stage, the
    /// `cpmesh optimize` command) what to do with a result that is not exact.
    #[option(default = false)]
    pub allow_inexact: bool,
    /// Size control in a pipeline (cp.optimize after mesh.remesh): rounds of remeshing with shorter edges where the solve grew an edge past 1.4 × the remesh's local edge length (to 1.2 × it), then solving again; 0: off
    ///
    /// The solve keeps the connectivity but not the sizes: where the sliding boundary
    /// cuts a corner of ∂Φ the corner's triangles grow to twice the edge length asked
    /// (a terrain remeshed at 1 m had 2.6 m edges, too large for a 3 × 1.5 m sheet). A
    /// round scales the remesh's target down there by the ratio allowed/obtained
    /// (graded smoothly, half a length per length) and solves the new start. Each
    /// round regrades the previous round's result; the result kept is the most exact
    /// and most successful one (the verdict first), and among those the one with the
    /// shortest longest edge, and no round runs once no edge is past the bound. The solver itself
    /// ignores it (`cpmesh optimize` has no remesh to redo).
    #[option(default = 6, min = 0)]
    pub size_rounds: usize,
    /// How much more of Φ the result may leave uncovered than its start did (the one-sided distance Φ → mesh), as a fraction of the bounding-box diagonal; more is not a success
    ///
    /// The start's own coverage is what its resolution could follow (a scan's fine
    /// relief at coarse panels); beyond it, the solve gave Φ up (a tube's free loop slid
    /// up the wall). `cpmesh optimize` then exits 3 and a pipeline stops, as for an
    /// inexact δ_bp, unless allow_inexact.
    #[option(default = 0.0025, min = 0.0)]
    pub coverage_margin: f64,
    /// How far a point of ∂Φ may be from the result's edge (a loop kept on ∂Φ) or from the result (a free loop), as a fraction of the bounding-box diagonal; farther is not a success
    ///
    /// A strip or a corner of Φ left uncovered at its edge is a wrong drawing where the
    /// surface sits on walls and foundations (0.5 % of a 20 m roof's diagonal: 12 cm).
    #[option(default = 0.005, min = 0.0)]
    pub boundary_coverage: f64,
    /// How far a vertex of a boundary loop kept on ∂Φ may end from ∂Φ, as a fraction of the bounding-box diagonal; farther is not a success
    #[option(default = 0.001, min = 0.0)]
    pub boundary_tolerance: f64,
    /// A boundary point is a corner when its tangent turns by more than this (degrees)
    ///
    /// Default 60: the zigzag of a structured grid's boundary (turns of ~40°) is not a
    /// corner, a rectangle's corner (90°) is.
    #[option(default = 60.0, min = 0.0, max = 180.0)]
    pub corner_angle_deg: f64,
    /// Relax λ3 by continuation when the first solve stalls
    ///
    /// λ3 → λ3/100 → … → 0, so an exact CP mesh is reached with the boundary as close
    /// to ∂Φ as possible.
    #[option(default = true)]
    pub relax_boundary: bool,
    /// Relax λ2 to 0 by continuation when the first solves stall: on surfaces of genus ≥ 1, and on genus 0 (disks, spheres, several loops with the inner ones free; with pinned corners before the boundary relaxation, with sliding ones after it; the mesh then leaves Φ as far as an exact CP mesh needs)
    ///
    /// A closed surface of genus g ≥ 1 has conformal moduli (2 for a torus, 6g − 6
    /// above) which the connectivity fixes as well: an exact CP mesh exists near Φ only
    /// after a small change of shape. On genus 0 Φ itself can be the obstruction (a
    /// scan's folds and crumples leave no exact CP mesh on it near the start): there
    /// λ2 is first lowered to 1/100 under the fading fairness term, which keeps single
    /// vertices from lifting off Φ, then to 1/10 for one round that pulls the mesh back
    /// towards Φ, then to 0. Where ∂Φ has corners this comes after the boundary
    /// relaxation (vertices that must slide past corners are what that one finishes),
    /// and leaves the fairness restart 30 iterations. With pinned corners it comes
    /// before the boundary relaxation instead, and the boundary stays on ∂Φ: k pinned
    /// corners fix k − 3 conformal moduli, which the interior matches by leaving Φ.
    /// The summary gives the drift from Φ it took.
    #[option(default = true)]
    pub relax_proximity: bool,
    /// In the proximity relaxation of genus 0, how far from Φ the last round may take the mesh, as a fraction of the bounding-box diagonal; 0: as far as the CP term's shortest steps go
    ///
    /// With λ2 = 0 the damped Gauss-Newton steps of the CP term alone are the shortest
    /// ones, but on a scan they still leave Φ by 0.7–2 % of the diagonal at a few
    /// saddles and ears. A one-sided proximity term (weight λ2/10) pulls back only the
    /// vertices beyond this distance, so the round can still end exact with all of them
    /// inside. If no exact CP mesh lies within it, a last round without it finishes
    /// and the summary says so. With pinned corners the band is at most 0.8 ×
    /// coverage_margin, so that a mesh found inside it passes the coverage verdict.
    #[option(default = 0.004, min = 0.0)]
    pub relaxed_distance: f64,
    /// Solve the first round on Φ: tangent-plane steps projected back onto Φ and ∂Φ (smaller normal equations, proximity exact)
    ///
    /// Vertices move in their tangent planes and are projected back onto Φ (boundary
    /// vertices onto ∂Φ) after every step, so the proximity terms hold exactly and the
    /// normal equations are a third (f_bp: a quarter) smaller. Continuation rounds
    /// always use full coordinates.
    #[option(default = true)]
    pub on_surface: bool,
    /// Initial weight of the fading fairness term of the restart for stalled solves; 0 disables it
    ///
    /// The continuation restarts a stalled solve from the input mesh.
    #[option(default = 1.0, min = 0.0)]
    pub fairness_weight: f64,
    /// Largest vertex move per step, relative to its shortest edge (trust region, with the no-flip check)
    ///
    /// Steps are also shortened short of the first face reaching zero area, and a face
    /// may never turn 90° from its input orientation; those guards, not this bound, keep
    /// steps safe, since a Gauss-Newton step on a large structured start moves vertices
    /// by many edge lengths (a bound of ½ edge took 14 instead of 5 steps at 44k
    /// unknowns; at a million unknowns the boundary vertices slide ~30 edges, and a
    /// bound of 10 took 7 instead of 5 steps).
    #[option(default = 20.0, min = 1e-6)]
    pub max_step_fraction: f64,
    /// Vertex indices whose positions stay fixed
    #[option(default = [])]
    pub fixed_vertices: Vec<u32>,
    /// Prescribed sphere radii as { <vertex> = <radius> } (energy bp only)
    ///
    /// In Rust, (vertex, radius) pairs; the stage reads the table form (pipeline
    /// options have no array-of-pairs type).
    #[option(ty = "table", default_toml = "{}")]
    pub prescribed_radii: Vec<(u32, f64)>,
    /// Fill-reducing ordering of the sparse Cholesky factorization (auto: minimum degree below 30 000 unknowns, METIS nested dissection above)
    #[option(values = ["auto", "nested_dissection", "amd"], default = "auto")]
    pub ordering: Ordering,
    /// Refuse a solve whose Cholesky factor needs more bytes than this, known from the symbolic factorization before the factor is allocated (unset: the memory available when the solve starts)
    ///
    /// The factor is the solve's largest allocation: about 1 GB at a million unknowns
    /// with the nested-dissection ordering. A refusal names the bytes needed, so that
    /// a mesh too fine for the machine stops at once instead of swapping or meeting the
    /// out-of-memory killer.
    #[option(min = 1.0)]
    pub max_factor_memory: Option<u64>,
}

impl Default for CpOptions {
    fn default() -> Self {
        Self {
            energy: Energy::Bp,
            weight_cp: 1.0,
            weight_prox: 1.0,
            weight_boundary: 1.0,
            max_iterations: 100,
            cp_tolerance: 1e-12,
            corners: CornerMode::Auto,
            boundary_loops: BoundaryLoops::Auto,
            max_reference_distance: 0.05,
            allow_inexact: false,
            size_rounds: 6,
            coverage_margin: 0.0025,
            boundary_coverage: 0.005,
            boundary_tolerance: 0.001,
            corner_angle_deg: 60.0,
            relax_boundary: true,
            relax_proximity: true,
            relaxed_distance: 0.004,
            fairness_weight: 1.0,
            max_step_fraction: 20.0,
            fixed_vertices: Vec::new(),
            prescribed_radii: Vec::new(),
            on_surface: true,
            ordering: Ordering::Auto,
            max_factor_memory: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpmesh_mesh::Topology;
    use cpmesh_surface::building::{hypar_roof, open_tube};

    /// `auto` keeps both loops of an annulus and only the outer loop of a disk or of a
    /// domain with three loops (a tube with a hole in its wall); the explicit choices
    /// stay what they say.
    #[test]
    fn auto_boundary_loops_keep_both_loops_of_an_annulus_only() {
        let topology =
            |(p, t): (Vec<glam::DVec3>, Vec<[u32; 3]>)| Topology::new(p.len(), &t).unwrap();
        let tube = topology(open_tube(1.0, 3.0, 12, 6));
        assert_eq!(BoundaryLoops::Auto.resolve(&tube), BoundaryLoops::All);
        assert_eq!(BoundaryLoops::Outer.resolve(&tube), BoundaryLoops::Outer);
        let (p, mut t) = open_tube(1.0, 3.0, 12, 6);
        t.remove(3 * 24 + 5); // a face of the middle ring: a third loop
        let holed = topology((p, t));
        assert_eq!(holed.boundary_loops().len(), 3);
        assert_eq!(BoundaryLoops::Auto.resolve(&holed), BoundaryLoops::Outer);
        assert_eq!(BoundaryLoops::All.resolve(&holed), BoundaryLoops::All);
        let disk = topology(hypar_roof(1.0, 1.0, 0.1, 3, 3));
        assert_eq!(BoundaryLoops::Auto.resolve(&disk), BoundaryLoops::Outer);
        assert_eq!(CpOptions::default().boundary_loops, BoundaryLoops::Auto);
    }
}
