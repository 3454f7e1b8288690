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
