//! One test per kind of config mistake: the message, its `file:line:col`, exit code 2,
//! and nothing new in the output folder — through the real command line. Plus a run
//! failure (exit 1) that leaves no partial file and no manifest behind.

use std::path::Path;
use std::process::Command;

use cpmesh_e2e::{cpmesh_bin, read_tree};

/// Files already in the output folder; a failed run must leave exactly these.
const KEEP: &str = "out/keep.txt";

/// Write `bad.toml` (+ extra files), run `cpmesh run bad.toml` and `cpmesh check bad.toml`,
/// and check both fail with exit code 2 and `expected` (location and message) on stderr.
fn assert_config_error(src: &str, extra: &[(&str, &str)], expected: &str) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let src = format!("[project]\nunits = \"mm\"\noutput = \"out\"\n\n{src}");
    std::fs::write(d.join("bad.toml"), &src).unwrap();
    for (name, text) in extra {
        std::fs::write(d.join(name), text).unwrap();
    }
    std::fs::create_dir_all(d.join("out")).unwrap();
    std::fs::write(d.join(KEEP), "from an earlier run").unwrap();
    let before = read_tree(&d.join("out"));
    for cmd in ["run", "check"] {
        let out = Command::new(cpmesh_bin!())
            .args([cmd, "bad.toml"])
            .current_dir(d)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{cmd}: exit code; stderr:\n{stderr}\nconfig:\n{src}"
        );
        assert!(
            stderr.contains(expected),
            "{cmd}: stderr lacks {expected:?}:\n{stderr}"
        );
        assert_eq!(
            read_tree(&d.join("out")),
            before,
            "{cmd}: output folder changed"
        );
    }
}

// The config gets a 4-line [project] header, so the first stage line is line 5.

#[test]
fn syntax_error() {
    assert_config_error(
        "[[stage]]\nrun = \"mesh.patch\n",
        &[],
        "bad.toml:6:18: error: TOML syntax: invalid basic string",
    );
}

#[test]
fn unknown_stage() {
    assert_config_error(
        "[[stage]]\nrun = \"mesh.pach\"\n",
        &[],
        "bad.toml:6:7: error: unknown stage `mesh.pach`; did you mean `mesh.patch`?",
    );
}

#[test]
fn unknown_option() {
    assert_config_error(
        "[[stage]]\nrun = \"mesh.patch\"\n[stage.options]\nresolutoin = 4\n",
        &[],
        "bad.toml:8:1: error: unknown option `resolutoin` for stage `mesh.patch`; did you mean `resolution`?",
    );
}

#[test]
fn wrong_type() {
    assert_config_error(
        "[[stage]]\nrun = \"mesh.patch\"\n[stage.options]\nresolution = \"four\"\n",
        &[],
        "bad.toml:8:14: error: option `resolution` of stage `mesh.patch`: expected int, found string \"four\"",
    );
}

#[test]
fn wrong_type_in_cp_options() {
    assert_config_error(
        "[[stage]]\nrun = \"mesh.patch\"\n\n[[stage]]\nrun = \"cp.optimize\"\noptions = { energy = \"bq\" }\n",
        &[],
        "bad.toml:10:22: error: option `energy` of stage `cp.optimize`: expected one of",
    );
}

#[test]
fn missing_input_file() {
    assert_config_error(
        "[[stage]]\nrun = \"mesh.load\"\noptions = { path = \"nothere.obj\" }\n",
        &[],
        "bad.toml:7:20: error: input file `nothere.obj` for option `path` not found",
    );
}

#[test]
fn artifact_of_the_wrong_type() {
    assert_config_error(
        "[[stage]]\nrun = \"mesh.patch\"\nid = \"patch\"\n\n[[stage]]\nrun = \"spheres.export\"\ninputs = { cp = \"patch\" }\n",
        &[],
        "bad.toml:11:17: error: input `cp` of stage `spheres.export` expects cp_mesh, but stage `patch` (`mesh.patch`) produces no cp_mesh",
    );
}

#[test]
fn missing_upstream_artifact() {
    // cp.optimize with no mesh before it: nothing to wire by default.
    assert_config_error(
        "[[stage]]\nrun = \"cp.optimize\"\n",
        &[],
        "bad.toml:5:1: error: stage `cp.optimize` needs input `mesh` (mesh), but no earlier stage produces mesh",
    );
}

#[test]
fn input_wired_to_a_stage_that_does_not_exist() {
    assert_config_error(
        "[[stage]]\nrun = \"mesh.patch\"\nid = \"patch\"\n\n[[stage]]\nrun = \"cp.optimize\"\ninputs = { mesh = \"pach\" }\n",
        &[],
        "bad.toml:11:19: error: input `mesh` is wired to unknown stage id `pach`; did you mean `patch`?",
    );
}

#[test]
fn a_required_input_cannot_be_unset() {
    assert_config_error(
        "[[stage]]\nrun = \"mesh.patch\"\n\n[[stage]]\nrun = \"cp.optimize\"\ninputs = { mesh = \"\" }\n",
        &[],
        "bad.toml:10:19: error: input `mesh` of stage `cp.optimize` is required and cannot be unset",
    );
}

/// A stage that fails while running: exit code 1, the message names the stage and
/// the file, no manifest, no temporary or half-written file.
#[test]
fn run_failure_leaves_no_partial_files() {
    let dir = tempfile::tempdir().unwrap();
    let d: &Path = dir.path();
    std::fs::write(
        d.join("fail.toml"),
        "[project]\nunits = \"mm\"\noutput = \"out\"\n\n[[stage]]\nrun = \"mesh.load\"\noptions = { path = \"broken.obj\" }\n",
    )
    .unwrap();
    // Face 2 refers to vertex 9 of 3.
    std::fs::write(
        d.join("broken.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n",
    )
    .unwrap();
    let out = Command::new(cpmesh_bin!())
        .args(["run", "fail.toml"])
        .current_dir(d)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("stage 1/1 `load` (mesh.load) failed"),
        "{stderr}"
    );
    assert!(
        stderr.contains("broken.obj:5: face 2 refers to vertex 9 but there are 3 vertices"),
        "names the file, line and elements as the file counts them: {stderr}"
    );
    let left = read_tree(&d.join("out"));
    assert!(left.is_empty(), "left behind: {:?}", left.keys());
}

/// A weight of 0 for a panel generator is refused when the config is read.
#[test]
fn non_positive_panel_weight() {
    assert_config_error(
        "[[stage]]\nrun = \"mesh.patch\"\n\n[[stage]]\nrun = \"cp.optimize\"\n\n[[stage]]\nrun = \"panels.trihex\"\n[stage.options]\ncloseness_weight = 0.0\n",
        &[],
        "`closeness_weight` must be > 0",
    );
    assert_config_error(
        "[[stage]]\nrun = \"mesh.patch\"\n\n[[stage]]\nrun = \"cp.optimize\"\n\n[[stage]]\nrun = \"panels.honeycomb\"\n[stage.options]\nfairness_weight = -1.0\n",
        &[],
        "`fairness_weight` must be > 0",
    );
}

/// A CP mesh that is not converged (one Gauss-Newton iteration) is refused by the
/// panel generators unless `allow_inexact`: exit code 1, nothing written.
#[test]
fn panels_refuse_an_inexact_cp_mesh() {
    for stage in ["panels.honeycomb", "panels.trihex"] {
        let dir = tempfile::tempdir().unwrap();
        let d: &Path = dir.path();
        std::fs::write(
            d.join("inexact.toml"),
            format!(
                "[project]\nunits = \"mm\"\noutput = \"out\"\n\n[[stage]]\nrun = \"mesh.patch\"\noptions = {{ resolution = 3 }}\n\n[[stage]]\nrun = \"cp.optimize\"\noptions = {{ max_iterations = 1 }}\n\n[[stage]]\nrun = \"{stage}\"\n"
            ),
        )
        .unwrap();
        let out = Command::new(cpmesh_bin!())
            .args(["run", "inexact.toml"])
            .current_dir(d)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stage}: {stderr}");
        // Whichever stage notices first (the CP stage may refuse a non-converged
        // result itself), the reason is named.
        assert!(
            stderr.contains("not converged")
                || stderr.contains("delta_bp")
                || stderr.contains("no exact CP mesh"),
            "{stage}: {stderr}"
        );
        // The panel stage writes nothing and the run no manifest; files of the
        // stages before it are whole files (the pipeline writes every file whole).
        let left = if d.join("out").exists() {
            read_tree(&d.join("out"))
        } else {
            Default::default()
        };
        assert!(
            left.keys()
                .all(|k| !k.contains("honeycomb") && !k.contains("trihex") && k != "manifest.json"),
            "{stage}: left behind: {:?}",
            left.keys()
        );
    }
}
