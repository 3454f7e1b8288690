//! `cpmesh check` finds, before any stage runs, the names `run` would fail on after
//! stages ran: a stage's `dir` where another stage writes a file, the same file from
//! two stages, and the names the run writes itself after the last stage.

use std::path::Path;
use std::process::{Command, Output};

fn cpmesh(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cpmesh"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("cpmesh runs")
}

const HEAD: &str = "[project]\nname = \"names\"\nunits = \"mm\"\n\n[[stage]]\nrun = \"mesh.patch\"\n\n[[stage]]\nrun = \"cp.optimize\"\n";

/// `check` and `run` both exit 2 with every fragment on stderr, and `run` creates no
/// output folder (nothing ran).
fn assert_refused(tail: &str, fragments: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("job.toml"), format!("{HEAD}{tail}")).unwrap();
    for cmd in ["check", "run"] {
        let out = cpmesh(&[cmd, "job.toml", "--out", "out"], dir.path());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{cmd} {tail}: {stderr}");
        for f in fragments {
            assert!(
                stderr.contains(f),
                "{cmd} {tail}: stderr lacks {f:?}:\n{stderr}"
            );
        }
    }
    assert!(
        !dir.path().join("out").exists(),
        "{tail}: run created its folder"
    );
}

#[test]
fn a_dir_on_another_stages_file_is_refused_at_check() {
    assert_refused(
        "\n[[stage]]\nrun = \"report.angles\"\ndir = \"cp_mesh.obj\"\n",
        &[
            "job.toml:13:7",
            "`cp_mesh.obj` would be a file of stage `optimize` and a folder of stage `angles`",
        ],
    );
    // Deeper: a folder below the file.
    assert_refused(
        "\n[[stage]]\nrun = \"report.angles\"\ndir = \"cp_mesh.obj/reports\"\n",
        &["`cp_mesh.obj` would be a file of stage `optimize`"],
    );
}

#[test]
fn the_same_file_from_two_stages_is_refused_at_check() {
    assert_refused(
        "\n[[stage]]\nrun = \"report.angles\"\n\n[[stage]]\nrun = \"report.angles\"\n",
        &[
            "`angles.csv` would be written by stage `angles` and by stage `angles_2`",
            "set `dir",
        ],
    );
}

#[test]
fn names_the_run_writes_after_its_stages_are_reserved() {
    for (dir, says) in [
        ("report.html", "reserved for the run's own files"),
        ("model.glb", "reserved for the run's own files"),
        ("reports/tables.md", "data dictionary"),
        ("manifest.json", "reserved"),
    ] {
        assert_refused(
            &format!("\n[[stage]]\nrun = \"report.angles\"\ndir = \"{dir}\"\n"),
            &[says],
        );
    }
}

#[test]
fn separate_dirs_pass_check() {
    let dir = tempfile::tempdir().unwrap();
    let tail = "\n[[stage]]\nrun = \"report.angles\"\ndir = \"a\"\n\n[[stage]]\nrun = \"report.angles\"\ndir = \"b\"\n";
    std::fs::write(dir.path().join("job.toml"), format!("{HEAD}{tail}")).unwrap();
    let out = cpmesh(&["check", "job.toml"], dir.path());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
