//! The command line as a process: `stages`, `check`, `run --json`.

use std::process::Command;

use cpmesh_e2e::{config_files, cpmesh_bin};

#[test]
fn stages_lists_every_registered_stage() {
    let out = Command::new(cpmesh_bin!()).arg("stages").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let registry = cpmesh::registry();
    assert!(registry.len() >= 4);
    for name in registry.names() {
        assert!(
            text.lines().any(|l| l.starts_with(&format!("{name}  "))),
            "`cpmesh stages` does not list {name}:\n{text}"
        );
    }
    // Options come with type and default, from the same specs the parser uses.
    assert!(text.contains("connectivity"), "{text}");
    assert!(text.contains("cp_tolerance"), "{text}");
}

#[test]
fn check_accepts_every_config_and_the_embedded_default() {
    let mut args: Vec<Option<String>> = config_files()
        .into_iter()
        .map(|p| Some(p.display().to_string()))
        .collect();
    args.push(None);
    for a in args {
        let mut cmd = Command::new(cpmesh_bin!());
        cmd.arg("check");
        if let Some(a) = &a {
            cmd.arg(a);
        }
        let out = cmd.output().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "check {a:?} failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(stdout.contains(": ok, "), "{stdout}");
    }
}

#[test]
fn run_json_prints_one_summary_object() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(cpmesh_bin!())
        .args(["run", "--json", "--quiet", "--out", "o"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // --quiet: nothing on stderr at all.
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["ok"], true);
    let ids: Vec<&str> = v["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["id"].as_str().unwrap())
        .collect();
    assert_eq!(&ids[..3], ["patch", "cp", "spheres"]);
    assert!(dir.path().join("o/manifest.json").is_file());
}

/// `crates/cli/STAGES.md` is generated from the same stage definitions the parser uses
/// (`cpmesh stages --markdown > crates/cli/STAGES.md`); this keeps it from drifting.
#[test]
fn stage_reference_is_up_to_date() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../crates/cli/STAGES.md");
    let committed = std::fs::read_to_string(&path).expect("crates/cli/STAGES.md exists");
    let generated = cpmesh::registry().describe_markdown();
    assert!(
        committed.trim_end() == generated.trim_end(),
        "crates/cli/STAGES.md is stale: run `cargo run --release -p cpmesh -- stages --markdown > crates/cli/STAGES.md`"
    );
}

/// `crates/cli/CONFIG.md` (the pipeline file format: keys, units, wiring, output
/// folder, ids) is `cpmesh config`, made from the definitions the parser uses.
#[test]
fn config_reference_is_up_to_date() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../crates/cli/CONFIG.md");
    let committed = std::fs::read_to_string(&path).expect("crates/cli/CONFIG.md exists");
    let generated = cpmesh::pipeline_cmd::config_reference();
    assert!(
        committed.trim_end() == generated.trim_end(),
        "crates/cli/CONFIG.md is stale: run `cargo run --release -p cpmesh -- config > crates/cli/CONFIG.md`"
    );
}

/// `cpmesh bench` runs each case `--repeat` times in its own process and prints the
/// median run with the range; the JSON lines carry the solver summary of that run.
#[test]
fn bench_prints_the_median_run_and_rejects_zero_repeats() {
    let out = Command::new(cpmesh_bin!())
        .args([
            "bench",
            "--sizes",
            "600",
            "--energies",
            "bp,cp",
            "--repeat",
            "3",
            "--json",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for energy in ["bp", "cp"] {
        let row = text
            .lines()
            .find(|l| l.starts_with(&format!("{energy} ")))
            .unwrap_or_else(|| panic!("no {energy} row:\n{text}"));
        // The range column is "lo–hi" with lo ≤ median ≤ hi.
        let cols: Vec<&str> = row.split_whitespace().collect();
        let median: f64 = cols[3].parse().unwrap();
        let (lo, hi) = cols[4].split_once('–').expect("range column");
        let (lo, hi): (f64, f64) = (lo.parse().unwrap(), hi.parse().unwrap());
        assert!(lo <= median && median <= hi, "{row}");
    }
    let json: Vec<serde_json::Value> = text
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(json.len(), 2);
    for j in &json {
        assert_eq!(j["converged"], serde_json::json!(true), "{j}");
        assert!(j["delta_bp"].as_f64().unwrap() <= 1e-12, "{j}");
    }

    let out = Command::new(cpmesh_bin!())
        .args(["bench", "--sizes", "600", "--repeat", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--repeat must be at least 1"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `cpmesh check` prints every stage's wiring: the default's plate sheets get only the
/// plates (the optional `more_parts` and reports stay empty, so no panel is cut twice).
#[test]
fn check_prints_the_resolved_wiring() {
    let out = Command::new(cpmesh_bin!()).arg("check").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let plate_sheets = text
        .split_once("plate_sheets (fab.sheets)")
        .unwrap_or_else(|| panic!("{text}"))
        .1;
    assert!(
        plate_sheets.contains("       parts <- beams.plates\n"),
        "{text}"
    );
    assert!(plate_sheets.contains("       more_parts <- -\n"), "{text}");
    // The key plan is printed once, in the panels' PDF (issue 28 item 7): the plate
    // sheets get it too, only to name where it is, and no other report.
    assert!(
        plate_sheets.contains("       reports <- key_plan.report\n"),
        "{text}"
    );
    assert!(plate_sheets.contains("       report_1 <- -\n"), "{text}");
    assert!(
        text.contains("       report_4 <- key_plan.report\n"),
        "{text}"
    );
    assert!(plate_sheets.contains("       report_2 <- -\n"), "{text}");
    assert!(
        text.contains("       report_3 <- node_types.report\n"),
        "{text}"
    );
    assert!(text.contains("       mesh <- patch.mesh\n"), "{text}");
}

/// Shipped configs name their output relative to the folder cpmesh runs in, never
/// beside themselves in the source tree.
#[test]
fn shipped_configs_write_into_the_current_folder() {
    for config in config_files() {
        let p = cpmesh::pipeline_cmd::resolve(Some(&config)).unwrap();
        let out = p.default_out_dir();
        let rel = std::path::Path::new(&p.project().output);
        assert!(
            rel.is_relative()
                && rel
                    .components()
                    .all(|c| matches!(c, std::path::Component::Normal(_))),
            "{}: output {rel:?}",
            config.display()
        );
        assert_eq!(
            out,
            std::path::Path::new(".").join(rel),
            "{}",
            config.display()
        );
    }
}

/// A foreign non-empty output folder: exit 2 (a refusal of the folder as named is bad
/// usage), the config line that chose it, the statement that the folder is as it was,
/// and the folder untouched.
#[test]
fn run_refuses_a_foreign_output_folder() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("job.toml");
    std::fs::write(
        &cfg,
        "[project]\noutput = \"thesis\"\nunits = \"mm\"\n\n[[stage]]\nrun = \"mesh.patch\"\n",
    )
    .unwrap();
    std::fs::create_dir(dir.path().join("thesis")).unwrap();
    std::fs::write(dir.path().join("thesis/chapter1.tex"), "x").unwrap();
    let out = Command::new(cpmesh_bin!())
        .args(["run", "job.toml"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("error: job.toml:2:10: output folder"), "{err}");
    assert!(err.contains("was not made by cpmesh"), "{err}");
    assert!(err.contains("is as it was before the run"), "{err}");
    let left: Vec<_> = std::fs::read_dir(dir.path().join("thesis"))
        .unwrap()
        .collect();
    assert_eq!(left.len(), 1);
}

/// After a run the console shows δ_bp, node types, sheets, material use (of the bought
/// sheets and of the area inside the margins) and the
/// warnings; `help --help` works like every other command's `--help`.
#[test]
fn run_prints_a_summary_and_help_has_help() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(cpmesh_bin!())
        .args(["run", "--out", "o"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let summary = err
        .split_once("summary:\n")
        .unwrap_or_else(|| panic!("{err}"))
        .1;
    for want in [
        "cp (cp.optimize): converged true, δ_bp ",
        "node types ",
        "sheets (fab.sheets): parts ",
        "bought sheet area used ",
        "usable area used ",
        " %",
    ] {
        assert!(summary.contains(want), "no `{want}` in\n{summary}");
    }
    assert!(
        summary.contains("no warnings") || summary.contains("warning: "),
        "{summary}"
    );

    for args in [
        &["help", "--help"][..],
        &["help"],
        &["help", "run"],
        &["run", "--help"],
    ] {
        let o = Command::new(cpmesh_bin!()).args(args).output().unwrap();
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(text.contains("Usage: cpmesh"), "{args:?}: {text}");
    }
    let o = Command::new(cpmesh_bin!())
        .args(["help", "runn"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    // Help describes the tool, not the machine some number was measured on.
    for cmd in [
        "run", "check", "stages", "config", "optimize", "bench", "help",
    ] {
        let o = Command::new(cpmesh_bin!())
            .args([cmd, "--help"])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&o.stdout).to_lowercase();
        assert!(o.status.success(), "{cmd}");
        for word in ["machine", "2-core", "measured", "this host"] {
            assert!(
                !text.contains(word),
                "`{cmd} --help` mentions `{word}`:\n{text}"
            );
        }
    }
}
