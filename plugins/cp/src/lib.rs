//! The `cp.optimize` stage: [`cpmesh_cp::optimize`] in a pipeline.
//!
//! Its options are the fields of [`CpOptions`] with the same names, types and
//! defaults (a test checks that the declared defaults deserialize to
//! `CpOptions::default()`). One deviation: `prescribed_radii` is written as a table
//! `{ <vertex> = <radius>, ... }` because pipeline options have no array-of-pairs type.
//!
//! Input: a `mesh` ([`MeshInput`], the mesh and its reference surface). Outputs: `cp`
//! (a [`cpmesh_cp::CpMesh`]) and `surface` (the reference surface, a [`SurfaceRef`]),
//! plus the file `cp_mesh.obj` (optimized positions, input vertex order and faces).
//! Metrics: the solver's exactness numbers, iterations, `exact` (= `converged`), what is
//! degenerate, the obstructions left (each with a number and a remedy), the drift from Φ
//! and ∂Φ in model units, notes, and the time split under `timing`.
//!
//! A result that is not an exact CP mesh, or not a success (Φ lost, ∂Φ uncovered, a kept
//! loop off ∂Φ, knife-edge faces), stops the run with a message naming δ_bp and the
//! obstructions, so no derived stage builds beams or sheets on it; with the option
//! `allow_inexact = true` the run goes on, the metrics say `success = false` and the
//! console shows a warning line.
//!
//! ```
//! use cpmesh_pipeline::{Pipeline, Registry, RunOptions, run};
//! let mut registry = Registry::new();
//! cpmesh_plugin_init::register(&mut registry);
//! cpmesh_plugin_cp::register(&mut registry);
//! let dir = tempfile::tempdir().unwrap();
//! let config = dir.path().join("p.toml");
//! std::fs::write(&config, "[[stage]]\nrun = \"mesh.patch\"\noptions = { resolution = 4, perturbation = 0.05 }\n\n[[stage]]\nrun = \"cp.optimize\"\n").unwrap();
//! let resolved = Pipeline::parse_file(&config).unwrap().resolve(&registry).unwrap();
//! let report = run(&resolved, &RunOptions { quiet: true, ..Default::default() }).unwrap();
//! assert_eq!(report.metric("optimize", "converged"), Some(&serde_json::json!(true)));
//! assert!(dir.path().join("out/p/cp_mesh.obj").is_file());
//! ```

use std::io;

pub mod sizes;

use cpmesh_cp::{CpMesh, CpOptions, optimize};
use cpmesh_lsq::IterationRecord;
use cpmesh_mesh::{Encoding, MeshFormat, PolyMesh, TriMesh, write_mesh_to};
use cpmesh_pipeline::toml;
use cpmesh_pipeline::{
    ArtifactKind, OptionIssue, OptionSpec, Registry, SlotSpec, Stage, StageContext, StageError,
    StageOptions,
};
use cpmesh_plugin_init::{MeshInput, SURFACE_KIND, SurfaceRef};

/// Registers `cp.optimize`.
pub fn register(r: &mut Registry) {
    r.add(Box::new(CpOptimize));
}

/// `cp.optimize`: optimize the input mesh into a circle-packing mesh.
#[derive(Debug)]
pub struct CpOptimize;

/// Turns the `{ "<vertex>" = radius }` table into the solver's (vertex, radius) pairs,
/// sorted by vertex so the order in the file does not matter.
fn prescribed(table: &toml::Table) -> Result<Vec<(u32, f64)>, Vec<String>> {
    let mut out = Vec::new();
    let mut errors = Vec::new();
    for (k, v) in table {
        let Ok(vertex) = k.parse::<u32>() else {
            errors.push(format!(
                "key `{k}` is not a vertex index (a non-negative integer)"
            ));
            continue;
        };
        let r = match v {
            toml::Value::Float(x) => *x,
            toml::Value::Integer(i) => *i as f64,
            other => {
                errors.push(format!(
                    "vertex {vertex}: expected a radius (number), found {}",
                    other.type_str()
                ));
                continue;
            }
        };
        if !(r.is_finite() && r > 0.0) {
            errors.push(format!("vertex {vertex}: radius must be positive, got {r}"));
            continue;
        }
        out.push((vertex, r));
    }
    out.sort_by_key(|p| p.0);
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(errors)
    }
}

/// The solver options from the stage's (type-checked, defaulted) option table.
pub fn cp_options(options: &toml::Table) -> Result<CpOptions, String> {
    let mut t = options.clone();
    let radii = match t.remove("prescribed_radii") {
        Some(toml::Value::Table(tab)) => prescribed(&tab).map_err(|e| e.join("; "))?,
        Some(other) => {
            return Err(format!(
                "prescribed_radii: expected a table, found {}",
                other.type_str()
            ));
        }
        None => Vec::new(),
    };
    let mut o: CpOptions = toml::Value::Table(t)
        .try_into()
        .map_err(|e: toml::de::Error| e.message().to_string())?;
    o.prescribed_radii = radii;
    Ok(o)
}

impl Stage for CpOptimize {
    fn name(&self) -> &'static str {
        "cp.optimize"
    }
    fn summary(&self) -> &'static str {
        "Optimize the mesh into a circle-packing mesh on its reference surface (paper §2)"
    }
    fn options(&self) -> &'static [OptionSpec] {
        CpOptions::SPECS
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required(
            "mesh",
            ArtifactKind::Mesh,
            "triangle mesh with its reference surface",
        )];
        S
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[
            SlotSpec::required(
                "cp",
                ArtifactKind::CpMesh,
                "the CP mesh: positions, sphere radii, incircles, contact points, quality",
            ),
            SlotSpec::optional("surface", SURFACE_KIND, "the reference surface Φ"),
        ];
        S
    }
    fn files(&self, _options: &cpmesh_pipeline::toml::Table) -> Vec<&'static str> {
        vec!["cp_mesh.obj"]
    }
    fn validate(&self, options: &toml::Table) -> Vec<OptionIssue> {
        let mut issues = Vec::new();
        if let Some(toml::Value::Table(t)) = options.get("prescribed_radii") {
            if let Err(errors) = prescribed(t) {
                for e in errors {
                    issues.push(OptionIssue::new("prescribed_radii", e));
                }
            } else if !t.is_empty() && options.get("energy").and_then(|v| v.as_str()) == Some("cp")
            {
                issues.push(OptionIssue::new(
                    "prescribed_radii",
                    "prescribed radii need energy = \"bp\" (f_cp has no radius unknowns)",
                ));
            }
        }
        issues
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let table: toml::Table = ctx.options()?;
        let options = cp_options(&table).map_err(StageError::Options)?;
        let input = ctx.input::<MeshInput>("mesh")?;
        let budget = options.max_iterations as u64;
        let report = |r: &IterationRecord| {
            let msg = format!(
                "iteration {} cost {:.3e} max|r| {:.2e}",
                r.iteration, r.cost, r.max_residual
            );
            ctx.progress((r.iteration as u64 + 1).min(budget), budget, &msg);
        };
        let solve = |m: &TriMesh| {
            optimize(
                &m.positions,
                &m.triangles,
                input.surface.clone(),
                &options,
                Some(&report),
            )
            .map_err(StageError::other)
        };
        // The remesh as asked: what the sizes are measured against, every round.
        let asked_mesh = &input.mesh;
        let mut result = solve(asked_mesh)?;
        let (rounds, regraded) = size_rounds(ctx, &input, &options, &solve, &mut result)?;
        let mesh = regraded.as_ref().unwrap_or(asked_mesh);
        let s = &result.summary;
        let q = &s.quality;
        ctx.metric("n_vertices", s.n_vertices);
        ctx.metric("n_faces", s.n_faces);
        ctx.metric("n_variables", s.n_variables);
        ctx.metric("iterations", s.iterations);
        ctx.metric("converged", s.converged);
        ctx.metric("exact", s.converged);
        ctx.metric("success", s.success);
        ctx.metric("coverage", &s.coverage);
        ctx.metric("modulus", &s.modulus);
        ctx.metric("corner_modulus", &s.corner_modulus);
        ctx.metric("boundary_loop_kept", &s.boundary_loop_kept);
        ctx.metric("degenerate", &s.degenerate);
        ctx.metric("obstructions", &s.obstructions);
        ctx.metric("surface_drift", q.surface_drift);
        ctx.metric("boundary_drift", q.boundary_drift);
        ctx.metric("boundary_loop_drift", &s.boundary_loop_drift);
        ctx.metric("boundary_loops_kept", s.boundary_loops_kept);
        ctx.metric("shortest_edge_ratio", q.shortest_edge_ratio);
        ctx.metric("sliver_faces", q.sliver_faces);
        ctx.metric("result_round", &s.result_round);
        ctx.metric("initial_delta_bp", s.initial_delta_bp);
        ctx.metric("delta_bp", q.delta_bp);
        ctx.metric("delta_bp_floor", q.delta_bp_floor);
        ctx.metric("delta_prox", q.delta_prox);
        ctx.metric("delta_prox_boundary", q.delta_prox_boundary);
        ctx.metric("contact_mismatch", q.contact_mismatch);
        ctx.metric("sphere_orthogonality", q.sphere_orthogonality);
        ctx.metric("min_angle_deg", q.min_angle_deg);
        ctx.metric("factorizations", s.factorizations);
        ctx.metric("pinned_corners", s.pinned_corners);
        ctx.metric("sliding_corners", s.sliding_corners);
        ctx.metric("boundary_loops", s.boundary_loops);
        ctx.metric("notes", &s.notes);
        let t = &s.times;
        // Run-dependent: under `timing`, which the determinism checks leave out.
        ctx.metric(
            "timing",
            serde_json::json!({
                "evaluate_seconds": t.evaluate,
                "assemble_seconds": t.assemble,
                "symbolic_seconds": t.symbolic,
                "numeric_seconds": t.numeric,
                "solve_seconds": t.solve,
                "measure_seconds": s.measure_seconds,
                "solver_total_seconds": s.seconds,
            }),
        );
        let unit = ctx.unit().abbrev();
        let len = |x: f64| format!("{} {unit}", cpmesh_pipeline::units::significant(x, 4));
        ctx.metric("size_rounds", &rounds);
        let edges_before = sizes::distribution(&mut sizes::edge_lengths(
            &asked_mesh.positions,
            &asked_mesh.triangles,
        ));
        let mut after = sizes::edge_lengths(&result.positions, &mesh.triangles);
        let edges_over = after
            .iter()
            .filter(|&&e| e > sizes::GROWTH_WARNING * edges_before[4])
            .count();
        let edges_after = sizes::distribution(&mut after);
        let circles_before = sizes::distribution(&mut sizes::incircle_diameters(
            &asked_mesh.positions,
            &asked_mesh.triangles,
        ));
        let circles_after = sizes::distribution(&mut sizes::incircle_diameters(
            &result.positions,
            &mesh.triangles,
        ));
        ctx.metric("input_edge_length_min_p5_median_p95_max", edges_before);
        ctx.metric("edge_length_min_p5_median_p95_max", edges_after);
        ctx.metric(
            "input_circle_diameter_min_p5_median_p95_max",
            circles_before,
        );
        ctx.metric("circle_diameter_min_p5_median_p95_max", circles_after);
        ctx.note(&format!(
            "panel edges {} (the start: {}); circle diameters {} (the start: {})",
            sizes::describe(&edges_after, unit),
            sizes::describe(&edges_before, unit),
            sizes::describe(&circles_after, unit),
            sizes::describe(&circles_before, unit),
        ));
        if let Some(w) = sizes::growth_warning(&edges_before, &edges_after, edges_over, &len) {
            ctx.warn(w);
        }
        if !s.success {
            let remeshed = input.source.ends_with("(remeshed)");
            let why = inexact_message(s, &result.positions, &mesh.triangles, remeshed, &len);
            if !options.allow_inexact {
                return Err(StageError::msg(format!(
                    "{why}; the run stops here so that no derived stage builds on it (set allow_inexact = true in this stage's options to go on with the best mesh, flagged as inexact)"
                )));
            }
            for w in surface_kept_warnings(s, &len) {
                ctx.warn(w);
            }
            ctx.progress(
                budget,
                budget,
                &format!(
                    "warning: {}, going on (allow_inexact): {why}",
                    if s.converged {
                        "NOT A SUCCESS"
                    } else {
                        "INEXACT CP mesh"
                    }
                ),
            );
        }
        let cp = CpMesh::from_result(&result, &mesh.triangles);
        let poly = PolyMesh::from(TriMesh::new(cp.positions.clone(), cp.triangles.clone()));
        ctx.write_file("cp_mesh.obj", |w| {
            write_mesh_to(w, &poly, MeshFormat::Obj, Encoding::Ascii).map_err(io::Error::other)
        })?;
        ctx.output("cp", cp)?;
        ctx.output("surface", SurfaceRef(input.surface.clone()))
    }
}

/// The verdicts that say the result does not keep the surface it was given, each
/// measured against its option's threshold (`coverage_margin`, `boundary_coverage`,
/// `boundary_tolerance`, as fractions of the diagonal).
const SURFACE_VERDICTS: &[&str] = &["coverage", "boundary coverage", "boundary drift"];

/// Warnings for a result let through by allow_inexact although it gave up part of Φ
/// or ∂Φ beyond the thresholds: a run that goes on builds the parts and sheets on the
/// mesh, so the fabricator must hear it (the console, the manifest and the PDF
/// summary all list stage warnings). One per failed verdict, with its numbers.
fn surface_kept_warnings(s: &cpmesh_cp::CpSummary, len: &dyn Fn(f64) -> String) -> Vec<String> {
    s.obstructions
        .iter()
        .filter(|o| SURFACE_VERDICTS.contains(&o.kind.as_str()))
        .map(|o| {
            format!(
                "allow_inexact let through a mesh that does not keep the surface: {} of {} ({}): {}; the panels and sheets are cut from this mesh, so check its edges and corners on the key plan against the surface",
                o.kind,
                len(o.value * s.coverage.diagonal),
                if o.value.is_finite() {
                    format!("{:.2} % of the diagonal", 100.0 * o.value)
                } else {
                    "not measured".into()
                },
                o.detail
            )
        })
        .collect()
}

/// One round of size control, for the metrics and the notes.
#[derive(serde::Serialize)]
struct SizeRound {
    faces: usize,
    longest_edge: f64,
    p95_edge: f64,
    exact: bool,
    success: bool,
    kept: bool,
}

/// Is `a` a better result than `b` for the fabricator: the verdict first (exact, then a
/// success: a result that is not one stops the job, whatever its panels), then, as
/// exact and as much of a success, a shorter longest edge? Measured on the roof job
/// (tests/building/roof.toml, pinned corners): the first solve 1.44 m and not a success
/// (0.80 % of the diagonal off Φ), size round 2 a success at 1.54 m, which the shorter
/// edge alone passed over for a later round that was not one either.
fn better_sized(
    a: &cpmesh_cp::CpSummary,
    a_longest: f64,
    b: &cpmesh_cp::CpSummary,
    b_longest: f64,
) -> bool {
    let verdict = |s: &cpmesh_cp::CpSummary| (s.converged, s.success);
    match verdict(a).cmp(&verdict(b)) {
        std::cmp::Ordering::Greater => true,
        std::cmp::Ordering::Less => false,
        std::cmp::Ordering::Equal => a_longest < b_longest,
    }
}

/// The size control (`size_rounds`): while a solved edge is past
/// [`sizes::SIZE_BOUND`] × the length asked there, remesh with the target scaled
/// down there ([`sizes::regraded_lengths`]) and solve again; a round's result replaces
/// `result` only if it is [`better_sized`]. Returns the rounds run and the start of the
/// kept result when it is not the input mesh.
fn size_rounds(
    ctx: &StageContext<'_>,
    input: &MeshInput,
    options: &CpOptions,
    solve: &dyn Fn(&TriMesh) -> Result<cpmesh_cp::CpResult, StageError>,
    result: &mut cpmesh_cp::CpResult,
) -> Result<(Vec<SizeRound>, Option<TriMesh>), StageError> {
    let mut rounds = Vec::new();
    let mut kept: Option<TriMesh> = None;
    if options.size_rounds == 0 {
        return Ok((rounds, kept));
    }
    let asked_mesh = &input.mesh;
    let Some(asked) = sizes::AskedSizes::new(&asked_mesh.positions, &asked_mesh.triangles) else {
        return Ok((rounds, kept));
    };
    let unit = ctx.unit().abbrev();
    let longest = |r: &cpmesh_cp::CpResult, m: &TriMesh| {
        sizes::distribution(&mut sizes::edge_lengths(&r.positions, &m.triangles))
    };
    // The start and result the next round regrades from: the last round's, kept or
    // not (regrading the best one again would remesh it the same way).
    let mut start = asked_mesh.clone();
    let mut last: Option<cpmesh_cp::CpResult> = None;
    let mut best_longest = longest(result, asked_mesh)[4];
    for round in 1..=options.size_rounds {
        let solved = last.as_ref().unwrap_or(result);
        let Some(field) = sizes::regraded_lengths(
            &start.positions,
            &solved.positions,
            &start.triangles,
            &asked,
        ) else {
            break;
        };
        let Some(regrade) = &input.regrade else {
            ctx.note("size_rounds: the panels grew in the solve, but the input was not remeshed in this pipeline (mesh.remesh before cp.optimize makes the size control possible)");
            break;
        };
        let next = match regrade(&start.positions, &start.triangles, &field) {
            Ok(m) => m,
            Err(e) => {
                ctx.note(&format!(
                    "size round {round}: the regraded remesh failed ({e}); the best result so far is kept"
                ));
                break;
            }
        };
        let candidate = match solve(&next) {
            Ok(r) => r,
            Err(e) => {
                ctx.note(&format!(
                    "size round {round}: the solve failed ({e}); the best result so far is kept"
                ));
                break;
            }
        };
        let after = longest(&candidate, &next);
        let keep = better_sized(&candidate.summary, after[4], &result.summary, best_longest);
        let n = |x: f64| cpmesh_pipeline::units::significant(x, 3);
        let less_exact = (result.summary.converged && !candidate.summary.converged)
            || (result.summary.success && !candidate.summary.success);
        ctx.note(&format!(
            "size round {round}: remeshed with shorter edges where the solve grew the panels ({} faces, was {}), longest edge after the solve {} {unit} (the best so far {} {unit}), 95th percentile {} {unit}{}",
            next.triangles.len(),
            start.triangles.len(),
            n(after[4]),
            n(best_longest),
            n(after[3]),
            if keep && candidate.summary.success && !result.summary.success {
                "; kept: a success"
            } else if keep {
                "; kept"
            } else if less_exact {
                "; not kept: less exact or less of a success"
            } else {
                "; not kept: no shorter"
            }
        ));
        rounds.push(SizeRound {
            faces: next.triangles.len(),
            longest_edge: after[4],
            p95_edge: after[3],
            exact: candidate.summary.converged,
            success: candidate.summary.success,
            kept: keep,
        });
        if keep {
            *result = candidate;
            kept = Some(next.clone());
            best_longest = after[4];
            last = None;
        } else {
            last = Some(candidate);
        }
        start = next;
    }
    Ok((rounds, kept))
}

/// The face with the smallest angle: (face index, angle in degrees, centroid).
fn sharpest_face(
    positions: &[glam::DVec3],
    triangles: &[[u32; 3]],
) -> Option<(usize, f64, glam::DVec3)> {
    let angle =
        |a: glam::DVec3, b: glam::DVec3, c: glam::DVec3| (b - a).angle_between(c - a).to_degrees();
    triangles
        .iter()
        .enumerate()
        .map(|(f, t)| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            let m = angle(a, b, c).min(angle(b, c, a)).min(angle(c, a, b));
            (f, if m.is_nan() { 0.0 } else { m }, (a + b + c) / 3.0)
        })
        .min_by(|x, y| x.1.total_cmp(&y.1))
}

/// The solver's remedy, unless it says to remesh and the input is remeshed already:
/// then another size for the remesh that is there.
fn remedy_for_pipeline(remedy: &str, remeshed: bool) -> String {
    if remeshed && remedy.contains("remesh") {
        "the input is remeshed already (mesh.remesh in this pipeline): a different size there (edge_length a little larger or smaller, or faces) gives another start that may avoid it; the remesh's min_angle_deg metric shows its sharpest face".into()
    } else {
        remedy.into()
    }
}

/// One line for a result that is not an exact CP mesh: the real cause first (a
/// degenerate result: the sharpest face, its angle and where it is), then δ_bp, and the
/// obstructions with remedies that fit the pipeline (`remeshed`: the input comes from
/// mesh.remesh, so "add a remesh" is not advice).
fn inexact_message(
    s: &cpmesh_cp::CpSummary,
    positions: &[glam::DVec3],
    triangles: &[[u32; 3]],
    remeshed: bool,
    len: &dyn Fn(f64) -> String,
) -> String {
    let mut m = String::new();
    if !s.degenerate.is_empty() {
        m += &format!("degenerate result: {}", s.degenerate.join(", "));
        if let Some((f, angle, at)) = sharpest_face(positions, triangles) {
            m += &format!(
                " (sharpest: face {} of the mesh, counted from 1, angle {angle:.3}° at ({}, {}, {}))",
                f + 1,
                len(at.x),
                len(at.y),
                len(at.z)
            );
        }
        m += "; so ";
    }
    m += &format!(
        "{}: δ_bp = {:.3e} after {} iterations (smallest angle {:.2}°, boundary drift {:.3e} model units)",
        if s.converged {
            "an exact CP mesh, but not a success"
        } else {
            "no exact CP mesh"
        },
        s.quality.delta_bp,
        s.iterations,
        s.quality.min_angle_deg,
        s.quality.boundary_drift
    );
    for o in &s.obstructions {
        m += &format!(
            "; {}: {} → {}",
            o.kind,
            o.detail,
            remedy_for_pipeline(&o.remedy, remeshed)
        );
    }
    if s.obstructions.is_empty() && !s.degenerate.is_empty() && !remeshed {
        m += "; an isotropic remesh (the stage mesh.remesh before cp.optimize) removes slivers and gives the solver a start it can keep apart";
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The declared defaults, as resolve fills them in, must be exactly the solver's
    /// defaults: otherwise `cpmesh stages` would document values the stage does not use.
    #[test]
    fn declared_defaults_are_the_solver_defaults() {
        let mut t = toml::Table::new();
        for o in CpOptions::SPECS {
            let v = match o.default {
                cpmesh_pipeline::OptionDefault::Value(v) => v,
                // Unset by default (`max_factor_memory`): `None` in CpOptions::default().
                cpmesh_pipeline::OptionDefault::Optional => continue,
                cpmesh_pipeline::OptionDefault::Required => panic!("{} has no default", o.name),
            };
            let parsed: toml::Table = toml::from_str(&format!("x = {v}")).unwrap();
            t.insert(o.name.to_string(), parsed["x"].clone());
        }
        let o = cp_options(&t).unwrap();
        let a = serde_json::to_value(&o).unwrap();
        let b = serde_json::to_value(CpOptions::default()).unwrap();
        assert_eq!(a, b);
    }

    /// Every field of CpOptions has an option, and no option is unknown to CpOptions.
    #[test]
    fn options_cover_every_solver_field() {
        let fields = serde_json::to_value(CpOptions::default()).unwrap();
        let mut names: Vec<&str> = fields
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        let mut declared: Vec<&str> = CpOptions::SPECS.iter().map(|o| o.name).collect();
        names.sort();
        declared.sort();
        assert_eq!(names, declared);
    }

    /// The option's doc states the size control's bounds: one definition, checked here.
    #[test]
    fn size_rounds_doc_states_the_bounds() {
        let spec = CpOptions::SPECS
            .iter()
            .find(|s| s.name == "size_rounds")
            .unwrap();
        for bound in [sizes::SIZE_BOUND, sizes::SIZE_ALLOWANCE] {
            assert!(spec.doc.contains(&format!("{bound} ×")), "{}", spec.doc);
        }
    }

    /// With mesh.remesh in the pipeline, "remesh the input" is replaced by advice about
    /// the remesh that is there; other remedies pass unchanged.
    #[test]
    fn remedies_fit_the_pipeline() {
        let r = "remesh the input isotropically: `cpmesh optimize --remesh`, or the stage mesh.remesh before cp.optimize";
        assert_eq!(remedy_for_pipeline(r, false), r);
        let fitted = remedy_for_pipeline(r, true);
        assert!(
            fitted.contains("remeshed already") && !fitted.contains("before cp.optimize"),
            "{fitted}"
        );
        assert_eq!(
            remedy_for_pipeline("corners = \"slide\"", true),
            "corners = \"slide\""
        );
    }

    /// The sharpest face is found with its angle and centroid: a sliver of 0.573°
    /// (atan(0.01)) beside a right triangle.
    #[test]
    fn sharpest_face_is_named_with_angle_and_place() {
        let p = [
            glam::DVec3::ZERO,
            glam::DVec3::new(1.0, 0.0, 0.0),
            glam::DVec3::new(0.0, 1.0, 0.0),
            glam::DVec3::new(1.0, 0.01, 0.0),
        ];
        let (f, angle, at) = sharpest_face(&p, &[[0, 1, 2], [0, 1, 3]]).unwrap();
        assert_eq!(f, 1);
        assert!(
            (angle - 0.01f64.atan().to_degrees()).abs() < 1e-9,
            "{angle}"
        );
        assert!((at - glam::DVec3::new(2.0 / 3.0, 0.01 / 3.0, 0.0)).length() < 1e-12);
    }

    #[test]
    fn prescribed_radii_table_is_parsed_and_checked() {
        let t: toml::Table = toml::from_str("7 = 2.5\n3 = 1").unwrap();
        assert_eq!(prescribed(&t).unwrap(), vec![(3, 1.0), (7, 2.5)]);
        let bad: toml::Table = toml::from_str("x = 2.5\n4 = -1.0").unwrap();
        let e = prescribed(&bad).unwrap_err();
        assert_eq!(e.len(), 2, "{e:?}");
    }
}
