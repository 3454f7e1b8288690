//! The `mesh.remesh` stage: an isotropic remesh of the incoming mesh on the surface it
//! describes (see `cpmesh_remesh`), as the start the CP solver needs for a user's own
//! mesh. The reference surface Φ of the incoming `mesh` artifact travels on unchanged, so
//! `cp.optimize` after it keeps the new mesh on the original surface.
//!
//! Metrics state the remesher's promises as numbers: smallest angle, share of faces with
//! a smallest angle ≥ 30°, faces below 15°, share of valence 6, Euler characteristic
//! and boundary loops in and out, the incircle diameters reached against the range
//! asked for, and the largest distances output → Φ and Φ's vertices → output relative
//! to Φ's bounding-box diagonal.
//!
//! ```
//! use cpmesh_pipeline::{Pipeline, Registry, RunOptions, run};
//! let mut registry = Registry::new();
//! cpmesh_plugin_init::register(&mut registry);
//! cpmesh_plugin_remesh::register(&mut registry);
//! let dir = tempfile::tempdir().unwrap();
//! let config = dir.path().join("p.toml");
//! std::fs::write(&config, "[[stage]]\nrun = \"mesh.patch\"\noptions = { resolution = 6 }\n\
//!     [[stage]]\nrun = \"mesh.remesh\"\noptions = { faces = 300 }\n").unwrap();
//! let resolved = Pipeline::parse_file(&config).unwrap().resolve(&registry).unwrap();
//! let report = run(&resolved, &RunOptions { quiet: true, ..Default::default() }).unwrap();
//! let faces = report.metric("remesh", "faces").unwrap().as_u64().unwrap();
//! assert!((250..350).contains(&faces));
//! ```

use cpmesh_pipeline::{
    ArtifactKind, OptionIssue, OptionSpec, Registry, SlotSpec, Stage, StageContext, StageError,
    StageOptions, toml,
};
use cpmesh_plugin_init::MeshInput;
use cpmesh_remesh::{Grading, RemeshOptions, SizeSamples, Target, distances, remesh};
use serde::Deserialize;

/// Registers `mesh.remesh`.
pub fn register(r: &mut Registry) {
    r.add(Box::new(MeshRemesh));
}

/// `mesh.remesh`.
#[derive(Debug)]
pub struct MeshRemesh;

/// The options of `mesh.remesh`.
#[derive(Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
struct Options {
    /// Target face count (default: the input's face count, more when ∂Φ has corners or a closed Φ is coarse: edges at most 2.5 % of the diagonal, on a closed Φ at most four times the input's faces)
    #[option(min = 1.0)]
    faces: Option<usize>,
    /// Target edge length everywhere (a length: "1 m", "1000 mm", or a bare number in model units)
    #[option(ty = "length")]
    edge_length: Option<f64>,
    /// [smallest, largest] incircle diameter asked for (lengths: ["0.5 m", "0.7 m"], or bare numbers in model units): edge lengths √3·d, graded by `grading`
    #[option(ty = "length_array")]
    circle_diameters: Option<Vec<f64>>,
    /// How a circle-diameter range is graded: short edges where Φ bends, or at ∂Φ
    #[option(default = "curvature", values = ["curvature", "boundary"])]
    grading: String,
    /// Keep crease edges whose faces meet at more than this dihedral angle (degrees); absent: the remesher's default (RemeshOptions::default()), 0: no creases
    #[option(min = 0.0, max = 180.0)]
    feature_angle_deg: Option<f64>,
    /// A curve point turning by more than this (degrees) is a fixed corner
    #[option(default = 60.0, min = 0.0, max = 180.0)]
    corner_angle_deg: f64,
    /// Botsch–Kobbelt iterations (split, collapse, flip, relax)
    #[option(default = 10, min = 0.0)]
    iterations: usize,
    /// Extra Lloyd relaxation steps (default: 0 for genus 0, 10 for genus ≥ 1)
    #[option(min = 0.0)]
    lloyd_iterations: Option<usize>,
    /// Refuse a target whose output is estimated above this many faces, before any work (unset: 5000000)
    #[option(min = 1.0)]
    max_faces: Option<usize>,
    /// How the mesh is made: auto (on an annulus, a tube: a lattice fitted to Φ's conformal modulus, so that cp.optimize can keep both loops on ∂Φ; isotropic elsewhere), isotropic, or annulus (the lattice or an error)
    #[option(default = "auto", values = ["auto", "isotropic", "annulus"])]
    strategy: String,
}

const MESH_SLOT: &[SlotSpec] = &[SlotSpec::required(
    "mesh",
    ArtifactKind::Mesh,
    "the triangle mesh with its reference surface",
)];

impl Stage for MeshRemesh {
    fn name(&self) -> &'static str {
        "mesh.remesh"
    }
    fn summary(&self) -> &'static str {
        "Isotropic remesh on Φ (split/collapse/flip/Lloyd relaxation, boundary kept on ∂Φ): the start the CP solver needs for users' meshes"
    }
    fn options(&self) -> &'static [OptionSpec] {
        Options::SPECS
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        MESH_SLOT
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        MESH_SLOT
    }
    fn validate(&self, options: &toml::Table) -> Vec<OptionIssue> {
        let mut issues = OptionIssue::not_positive(options, &["edge_length"]);
        if let Some(d) = options.get("circle_diameters").and_then(|v| v.as_array()) {
            let d: Vec<f64> = d.iter().filter_map(|x| x.as_float()).collect();
            match d.as_slice() {
                [lo, hi] if *lo > 0.0 && lo <= hi => {}
                [_, _] => issues.push(OptionIssue::new(
                    "circle_diameters",
                    format!(
                        "circle_diameters must be [smallest, largest] with 0 < smallest ≤ largest, got {d:?}"
                    ),
                )),
                _ => issues.push(OptionIssue::new(
                    "circle_diameters",
                    format!(
                        "circle_diameters: expected [smallest, largest], got {} numbers",
                        d.len()
                    ),
                )),
            }
        }
        let set: Vec<&str> = ["faces", "edge_length", "circle_diameters"]
            .into_iter()
            .filter(|k| options.contains_key(*k))
            .collect();
        if set.len() > 1 {
            issues.push(OptionIssue::new(
                set[1],
                format!(
                    "`{}` and `{}` both set the size; give at most one of faces, edge_length and circle_diameters",
                    set[0], set[1]
                ),
            ));
        }
        issues
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: Options = ctx.options()?;
        let input: std::sync::Arc<MeshInput> = ctx.input("mesh")?;
        let diameters = match o.circle_diameters.as_deref() {
            None => None,
            Some(&[lo, hi]) => Some([lo, hi]),
            Some(other) => {
                return Err(StageError::msg(format!(
                    "circle_diameters: expected [smallest, largest], got {} numbers",
                    other.len()
                )));
            }
        };
        let target = Target::from_choices(o.faces, o.edge_length, diameters, &o.grading)
            .map_err(StageError::other)?;
        let options = RemeshOptions {
            target,
            iterations: o.iterations,
            lloyd_iterations: o.lloyd_iterations,
            // Absent: the library's default; 0: no creases.
            feature_angle_deg: match o.feature_angle_deg {
                None => RemeshOptions::default().feature_angle_deg,
                Some(0.0) => None,
                Some(a) => Some(a),
            },
            corner_angle_deg: o.corner_angle_deg,
            max_faces: o.max_faces.unwrap_or(cpmesh_remesh::DEFAULT_MAX_FACES),
            strategy: cpmesh_remesh::Strategy::from_name(&o.strategy).map_err(StageError::other)?,
            ..RemeshOptions::default()
        };
        let out = remesh(&input.mesh, &options).map_err(StageError::other)?;
        let regrade: cpmesh_plugin_init::Regrade = {
            let (phi, options) = (input.clone(), options.clone());
            // The remesher's edges come out a little shorter than its target (splits at
            // 4/3, collapses at 4/5: the median edge is about 0.95 of a uniform target);
            // lengths asked of a regrade are what should come out, so the target is
            // raised by what this remesh fell short (within [1, 1.5]).
            let target = out.report.target_edge_length;
            let shortfall =
                ((target[0] * target[1]).sqrt() / median_edge(&out.mesh)).clamp(1.0, 1.5);
            std::sync::Arc::new(move |positions, triangles, lengths| {
                let values: Vec<f64> = lengths.iter().map(|l| l * shortfall).collect();
                let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = values.iter().copied().fold(0.0, f64::max);
                let target = Target::Graded {
                    min: lo,
                    max: hi,
                    by: Grading::Sampled(SizeSamples {
                        positions: positions.to_vec(),
                        triangles: triangles.to_vec(),
                        values,
                    }),
                };
                remesh(
                    &phi.mesh,
                    &RemeshOptions {
                        target,
                        ..options.clone()
                    },
                )
                .map(|r| r.mesh)
                .map_err(|e| e.to_string())
            })
        };
        let d = distances(&out.mesh, &input.mesh).map_err(StageError::other)?;
        let r = &out.report;
        ctx.metric("vertices", r.output.vertices);
        ctx.metric("faces", r.output.faces);
        ctx.metric("input_faces", r.input.faces);
        ctx.metric(
            "euler_characteristic",
            [r.input.euler_characteristic, r.output.euler_characteristic],
        );
        ctx.metric(
            "boundary_loops",
            [r.input.boundary_loops, r.output.boundary_loops],
        );
        ctx.metric("min_angle_deg", r.quality.min_angle_deg);
        ctx.metric("share_min_angle_30", r.quality.share_min_angle_30);
        ctx.metric("faces_below_15", r.quality.faces_below_15);
        ctx.metric("folded_faces", r.quality.folded_faces);
        ctx.metric("share_valence_6", r.quality.share_valence_6);
        ctx.metric("target_circle_diameter", r.target_circle_diameter);
        ctx.metric(
            "incircle_diameter_min_p5_median_p95_max",
            r.quality.incircle_diameter,
        );
        ctx.metric("distance_to_phi_rel", d.mesh_to_phi);
        ctx.metric("phi_to_mesh_rel", d.phi_to_mesh);
        ctx.metric("boundary_drift_rel", d.boundary_drift);
        // Φ's modulus, the isotropic remesh's mismatch and the lattice's (annulus only).
        if let Some(a) = &r.annulus {
            ctx.metric("annulus", a);
        }
        ctx.output(
            "mesh",
            MeshInput {
                mesh: out.mesh,
                surface: input.surface.clone(),
                source: format!("{} (remeshed)", input.source),
                regrade: Some(regrade),
            },
        )
    }
}

/// The median edge length of `mesh` (each interior edge counted from both faces).
fn median_edge(mesh: &cpmesh_mesh::TriMesh) -> f64 {
    let mut l: Vec<f64> = mesh
        .triangles
        .iter()
        .flat_map(|t| {
            (0..3).map(move |k| {
                (mesh.positions[t[k] as usize] - mesh.positions[t[(k + 1) % 3] as usize]).length()
            })
        })
        .collect();
    if l.is_empty() {
        return f64::NAN;
    }
    let mid = l.len() / 2;
    *l.select_nth_unstable_by(mid, f64::total_cmp).1
}

#[cfg(test)]
mod tests {
    use super::*;

    // The option list as it was written by hand before the `StageOptions` derive.
    const HAND_WRITTEN: &[OptionSpec] = &[
        OptionSpec::int("faces", "Target face count (default: the input's face count, more when ∂Φ has corners or a closed Φ is coarse: edges at most 2.5 % of the diagonal, on a closed Φ at most four times the input's faces)")
            .optional()
            .min(1.0),
        // Lengths (with a unit, or bare in model units) since the building-scale work.
        OptionSpec::length("edge_length", "Target edge length everywhere (model units)")
            .optional(),
        OptionSpec::new(
            "circle_diameters",
            cpmesh_pipeline::OptionType::LengthArray,
            "[smallest, largest] incircle diameter asked for: edge lengths √3·d, graded by `grading`",
        )
        .optional(),
        OptionSpec::one_of(
            "grading",
            &["curvature", "boundary"],
            "How a circle-diameter range is graded: short edges where Φ bends, or at ∂Φ",
        )
        .default("\"curvature\""),
        OptionSpec::float(
            "feature_angle_deg",
            "Keep crease edges whose faces meet at more than this dihedral angle (degrees); absent: the remesher's default (RemeshOptions::default()), 0: no creases",
        )
        .optional()
        .min(0.0)
        .max(180.0),
        OptionSpec::float(
            "corner_angle_deg",
            "A curve point turning by more than this (degrees) is a fixed corner",
        )
        .default("60.0")
        .min(0.0)
        .max(180.0),
        OptionSpec::int("iterations", "Botsch–Kobbelt iterations (split, collapse, flip, relax)")
            .default("10")
            .min(0.0),
        OptionSpec::int(
            "lloyd_iterations",
            "Extra Lloyd relaxation steps (default: 0 for genus 0, 10 for genus ≥ 1)",
        )
        .optional()
        .min(0.0),
        // Added with the output-size cap.
        OptionSpec::int("max_faces", "").optional().min(1.0),
        // Added with the annulus lattice; the names are the library's.
        OptionSpec::one_of("strategy", &cpmesh_remesh::Strategy::NAMES, "").default("\"auto\""),
    ];

    /// On a tube the stage lays the annulus lattice and its metric `annulus` says so,
    /// with the isotropic remesh's mismatch (+5.7 % on this tube) and the lattice's
    /// (within 0.2 %, see cpmesh-remesh's tests); `strategy = "isotropic"` keeps the
    /// isotropic remesh and says why.
    #[test]
    fn a_tube_is_remeshed_as_a_lattice_and_the_metric_says_so() {
        use cpmesh_pipeline::{Pipeline, RunOptions, run};
        let dir = tempfile::tempdir().unwrap();
        // The tube of the boundaries tests: radius 1, height 3, 48 × 28.
        let (positions, triangles) = cpmesh_surface::building::open_tube(1.0, 3.0, 48, 28);
        cpmesh_mesh::write_mesh(
            &dir.path().join("tube.obj"),
            &cpmesh_mesh::PolyMesh::from(cpmesh_mesh::TriMesh::new(positions, triangles)),
        )
        .unwrap();
        let mut registry = Registry::new();
        cpmesh_plugin_init::register(&mut registry);
        register(&mut registry);
        for (strategy, lattice) in [("auto", true), ("isotropic", false)] {
            let config = dir.path().join("p.toml");
            std::fs::write(
                &config,
                format!(
                    "[[stage]]\nrun = \"mesh.load\"\noptions = {{ path = \"tube.obj\" }}\n\
                     [[stage]]\nrun = \"mesh.remesh\"\noptions = {{ strategy = \"{strategy}\" }}\n"
                ),
            )
            .unwrap();
            let resolved = Pipeline::parse_file(&config)
                .unwrap()
                .resolve(&registry)
                .unwrap();
            let report = run(
                &resolved,
                &RunOptions {
                    quiet: true,
                    ..Default::default()
                },
            )
            .unwrap();
            let a = report.metric("remesh", "annulus").unwrap();
            assert_eq!(a["lattice"], lattice, "{a}");
            assert!(a["isotropic_mismatch"].as_f64().unwrap() > 0.02, "{a}");
            if lattice {
                assert!(a["lattice_mismatch"].as_f64().unwrap().abs() < 2e-3, "{a}");
            } else {
                assert!(a["reason"].as_str().unwrap().contains("isotropic"), "{a}");
            }
        }
    }

    /// The derive reproduces the hand-written list (names, types, defaults, bounds), so
    /// configs and STAGES.md are unchanged; the defaults deserialize into `Options`.
    #[test]
    fn derived_options_equal_the_hand_written_ones() {
        assert_eq!(
            cpmesh_pipeline::without_docs(Options::SPECS),
            cpmesh_pipeline::without_docs(HAND_WRITTEN)
        );
        cpmesh_pipeline::check_stage_options::<Options>().unwrap();
        // The cap's doc states the library's default: one definition, checked here.
        let spec = Options::SPECS
            .iter()
            .find(|s| s.name == "max_faces")
            .unwrap();
        let unset = format!("unset: {}", cpmesh_remesh::DEFAULT_MAX_FACES);
        assert!(spec.doc.contains(&unset), "{}", spec.doc);
    }
}
