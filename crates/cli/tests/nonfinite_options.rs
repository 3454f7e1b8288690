//! Every number option of every registered stage refuses NaN and ±infinity at parse
//! time: `cpmesh check` exits 2 naming the option, for the config and (for the flags
//! generated from the same declarations) the command line alike. NaN compares false
//! with any bound, so a range check alone lets it through; this walks the registry so
//! that a stage added later is covered without touching the test.

use std::path::Path;
use std::process::{Command, Output};

use cpmesh_pipeline::{OptionType, Registry};

fn cpmesh(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cpmesh"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("cpmesh runs")
}

/// TOML spellings of the three non-finite floats (TOML has them as literals).
const NON_FINITE: [&str; 3] = ["nan", "inf", "-inf"];

fn number_options(registry: &Registry) -> Vec<(&'static str, &'static str, OptionType)> {
    let mut out = Vec::new();
    for stage in registry.names() {
        for spec in registry.get(stage).unwrap().options() {
            if matches!(
                spec.ty,
                OptionType::Float | OptionType::Length | OptionType::FloatArray
            ) {
                out.push((stage, spec.name, spec.ty));
            }
        }
    }
    out
}

#[test]
fn check_refuses_non_finite_values_of_every_float_option() {
    let registry = cpmesh::registry();
    let options = number_options(&registry);
    // Dozens of options across the plugins: a registry that lost its float options
    // would make this test vacuous.
    assert!(
        options.len() > 30,
        "only {} float options found",
        options.len()
    );
    let dir = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for (stage, option, ty) in &options {
        for value in NON_FINITE {
            let written = match ty {
                OptionType::FloatArray => format!("[1.0, {value}]"),
                _ => value.to_string(),
            };
            let config = format!(
                "[project]\nname = \"nonfinite\"\noutput = \"out\"\n\n[[stage]]\nrun = \"{stage}\"\n[stage.options]\n{option} = {written}\n"
            );
            std::fs::write(dir.path().join("c.toml"), &config).unwrap();
            let out = cpmesh(&["check", "c.toml"], dir.path());
            let stderr = String::from_utf8_lossy(&out.stderr);
            let named = format!("option `{option}` of stage `{stage}`");
            if out.status.code() != Some(2)
                || !stderr
                    .lines()
                    .any(|l| l.contains(&named) && l.contains("not a finite number"))
            {
                failures.push(format!(
                    "{stage}.{option} = {written}: exit {:?}\n{stderr}",
                    out.status.code()
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The flags `cpmesh optimize` generates from `cp.optimize`'s options take the same
/// check (clap's usage error: exit 2, naming the flag).
#[test]
fn optimize_flags_refuse_non_finite_numbers() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("m.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    for flag in ["--cp-tolerance", "--max-step-fraction", "--weight-prox"] {
        for value in NON_FINITE {
            let arg = format!("{flag}={value}");
            let out = cpmesh(&["optimize", "m.obj", "-o", "o.obj", &arg], dir.path());
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{arg}: {stderr}");
            assert!(
                stderr.contains(flag) && stderr.contains("not a finite number"),
                "{arg}: {stderr}"
            );
            assert!(!dir.path().join("o.obj").exists());
        }
    }
}

/// `cpmesh remesh`'s own number flags (not generated from a stage) refuse them too.
#[test]
fn remesh_flags_refuse_non_finite_numbers() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("m.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    for flag in ["--edge-length", "--feature-angle", "--corner-angle"] {
        for value in NON_FINITE {
            let arg = format!("{flag}={value}");
            let out = cpmesh(&["remesh", "m.obj", "-o", "o.obj", &arg], dir.path());
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{arg}: {stderr}");
            assert!(
                stderr.contains(flag) && stderr.contains("not a finite number"),
                "{arg}: {stderr}"
            );
        }
    }
}
