//! `cpmesh run` as a process against the output folder: killed at every step of the
//! commit, interrupted by SIGINT/SIGTERM, refused folders (exit 2). Uses the
//! `test-hooks` pause points (`CPMESH_TEST_PAUSE_AT`), which this package's tests
//! switch on.

#![cfg(unix)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use cpmesh_pipeline::COMMIT_STEPS;

/// A run of a few milliseconds that writes two files; `resolution` changes them.
fn config(dir: &Path, name: &str, resolution: u32) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!(
            "[project]\nname = \"k\"\nunits = \"m\"\noutput = \"out\"\n\n[[stage]]\nrun = \"mesh.patch\"\n[stage.options]\nresolution = {resolution}\nwrite_obj = true\n"
        ),
    )
    .unwrap();
    p
}

/// A run that fails in its second stage (one iteration cannot reach the tolerance).
fn failing_config(dir: &Path) -> PathBuf {
    let p = dir.join("failing.toml");
    std::fs::write(
        &p,
        "[project]\nname = \"k\"\nunits = \"m\"\noutput = \"out\"\n\n[[stage]]\nrun = \"mesh.patch\"\n[stage.options]\nresolution = 3\nwrite_obj = true\nperturbation = 0.3\n\n[[stage]]\nrun = \"cp.optimize\"\n[stage.options]\nmax_iterations = 1\ncp_tolerance = 0.0\n",
    )
    .unwrap();
    p
}

fn cpmesh(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cpmesh"));
    c.current_dir(dir)
        .env_remove("CPMESH_TEST_PAUSE_AT")
        .env_remove("CPMESH_TEST_NO_EXCHANGE");
    c
}

fn run_ok(dir: &Path, cfg: &Path) {
    let out = cpmesh(dir).arg("run").arg(cfg).arg("-q").output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Every file below `dir` with a hash of its bytes, sorted by path; of the manifest
/// only what says which run made the folder (the config file and the file list with
/// their hashes), not its timings, which differ between identical runs.
fn snapshot(dir: &Path) -> Vec<(String, u64)> {
    use std::hash::{DefaultHasher, Hash, Hasher};
    fn walk(base: &Path, dir: &Path, out: &mut Vec<(String, u64)>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(base, &p, out);
                continue;
            }
            let rel = p.strip_prefix(base).unwrap().to_string_lossy().into_owned();
            let mut bytes = std::fs::read(&p).unwrap();
            if rel == "manifest.json" {
                let m: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                bytes =
                    format!("{} {} {}", m["status"], m["config"]["file"], m["files"]).into_bytes();
            }
            let mut h = DefaultHasher::new();
            bytes.hash(&mut h);
            out.push((rel, h.finish()));
        }
    }
    let mut v = Vec::new();
    if dir.is_dir() {
        walk(dir, dir, &mut v);
    }
    v.sort();
    v
}

/// The hidden entries cpmesh keeps beside `out` (none after a run has ended).
fn hidden(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".out."))
        .collect();
    v.sort();
    v
}

/// Read the child's stderr until a line contains `marker` (true) or it ends (false);
/// the rest of stderr is drained on a thread so the child never blocks on it.
fn wait_for(child: &mut Child, marker: &str) -> bool {
    let stderr = child.stderr.take().unwrap();
    let mut lines = BufReader::new(stderr).lines();
    let found = lines
        .by_ref()
        .map_while(Result::ok)
        .any(|l| l.contains(marker));
    std::thread::spawn(move || for _ in lines {});
    found
}

#[test]
fn a_kill_at_any_step_of_the_commit_leaves_one_whole_output() {
    for exchange in [true, false] {
        for step in COMMIT_STEPS {
            let tmp = tempfile::tempdir().unwrap();
            let dir = tmp.path();
            let (old_cfg, new_cfg) = (config(dir, "old.toml", 3), config(dir, "new.toml", 4));
            let out = dir.join("out");
            run_ok(dir, &new_cfg);
            let new = snapshot(&out);
            run_ok(dir, &old_cfg);
            let old = snapshot(&out);
            assert_ne!(old, new);

            let mut cmd = cpmesh(dir);
            cmd.arg("run")
                .arg(&new_cfg)
                .env("CPMESH_TEST_PAUSE_AT", step)
                .stderr(Stdio::piped());
            if !exchange {
                cmd.env("CPMESH_TEST_NO_EXCHANGE", "1");
            }
            let mut child = cmd.spawn().unwrap();
            let paused = wait_for(&mut child, &format!("cpmesh-test: paused at {step}"));
            // Moving the previous output aside is a step of the fallback only.
            assert_eq!(
                paused,
                !(exchange && *step == "moved-aside"),
                "exchange={exchange} step={step}"
            );
            if !paused {
                assert!(child.wait().unwrap().success());
                continue;
            }
            child.kill().unwrap(); // SIGKILL: no handler, no cleanup
            child.wait().unwrap();
            let what = format!("exchange={exchange}, killed at {step}");

            // One whole output is there: the old or the new, never a mix; after the
            // swap it is the new one. Between the two renames of the fallback it is
            // the old one, moved aside, which the next run puts back.
            let now = snapshot(&out);
            let aside = dir.join(".out.cpmesh-previous");
            if *step == "moved-aside" {
                assert!(now.is_empty(), "{what}");
                assert_eq!(snapshot(&aside), old, "{what}");
            } else if ["staged", "synced"].contains(step) {
                assert_eq!(now, old, "{what}");
            } else {
                assert_eq!(now, new, "{what}");
            }

            // The next run fails: the whole output survives it (the data loss:
            // the moved-aside output was deleted as a leftover, then the run failed).
            let failed = cpmesh(dir)
                .arg("run")
                .arg(failing_config(dir))
                .arg("-q")
                .output()
                .unwrap();
            assert_eq!(failed.status.code(), Some(1), "{what}");
            let expected = if ["staged", "synced", "moved-aside"].contains(step) {
                &old
            } else {
                &new
            };
            assert_eq!(&snapshot(&out), expected, "{what}");
            assert!(dir.join("out.failed/manifest.json").is_file(), "{what}");
            // And a success after that leaves nothing but the output.
            run_ok(dir, &new_cfg);
            assert_eq!(snapshot(&out), new, "{what}");
            assert!(hidden(dir).is_empty(), "{what}: {:?}", hidden(dir));
            assert!(!dir.join("out.failed").exists(), "{what}");
        }
    }
}

fn send(child: &Child, signal: &str) {
    let ok = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

#[test]
fn sigint_and_sigterm_stop_cleanly_and_keep_the_previous_output() {
    for (signal, code, name) in [("-INT", 130, "SIGINT"), ("-TERM", 143, "SIGTERM")] {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        run_ok(dir, &config(dir, "old.toml", 3));
        let before = snapshot(&dir.join("out"));
        // A run slow enough to be caught in a stage: a large patch into the solver.
        let slow = dir.join("slow.toml");
        std::fs::write(
            &slow,
            "[project]\nname = \"k\"\nunits = \"m\"\noutput = \"out\"\n\n[[stage]]\nrun = \"mesh.patch\"\n[stage.options]\nresolution = 60\nwrite_obj = true\n\n[[stage]]\nrun = \"cp.optimize\"\n",
        )
        .unwrap();
        let mut child = cpmesh(dir)
            .arg("run")
            .arg(&slow)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stderr = child.stderr.take().unwrap();
        let mut lines = BufReader::new(stderr).lines().map_while(Result::ok);
        // The first stage has written its file into the staging folder by then.
        assert!(lines.by_ref().any(|l| l.contains("cp.optimize (")));
        assert!(dir.join(".out.cpmesh-staging").is_dir());
        send(&child, signal);
        let rest: Vec<String> = lines.collect();
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(code), "{name}: {rest:?}");
        let said: Vec<&String> = rest.iter().filter(|l| l.contains("interrupted")).collect();
        assert_eq!(said.len(), 1, "{name}: one line: {rest:?}");
        assert!(
            said[0].contains(&format!("interrupted ({name})")),
            "{said:?}"
        );
        assert!(said[0].contains("is as it was before the run"), "{said:?}");
        assert_eq!(snapshot(&dir.join("out")), before, "{name}");
        assert!(hidden(dir).is_empty(), "{name}: {:?}", hidden(dir));
    }
}

#[test]
fn a_signal_while_the_commit_waits_to_swap_keeps_the_previous_output() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    run_ok(dir, &config(dir, "old.toml", 3));
    let before = snapshot(&dir.join("out"));
    let mut child = cpmesh(dir)
        .arg("run")
        .arg(config(dir, "new.toml", 4))
        .env("CPMESH_TEST_PAUSE_AT", "synced")
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    assert!(wait_for(&mut child, "cpmesh-test: paused at synced"));
    send(&child, "-TERM");
    assert_eq!(child.wait().unwrap().code(), Some(143));
    assert_eq!(snapshot(&dir.join("out")), before);
    assert!(hidden(dir).is_empty(), "{:?}", hidden(dir));
}

#[test]
fn refused_output_folders_exit_2_and_say_why() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let cfg = config(dir, "c.toml", 3);
    run_ok(dir, &cfg);
    std::fs::write(dir.join("out/notes.txt"), b"mine").unwrap();
    let run = |extra: &[&str]| {
        let o = cpmesh(dir)
            .arg("run")
            .arg(&cfg)
            .args(extra)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (code, err) = run(&["-q"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("`notes.txt`") && err.contains("--replace-foreign"),
        "{err}"
    );
    assert!(err.contains("is as it was before the run"), "{err}");
    assert_eq!(std::fs::read(dir.join("out/notes.txt")).unwrap(), b"mine");
    let (code, err) = run(&["-q", "--replace-foreign"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!dir.join("out/notes.txt").exists());

    std::os::unix::fs::symlink(dir.join("out"), dir.join("link")).unwrap();
    let (code, err) = run(&["-q", "--out", "link"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("is a symbolic link"), "{err}");
    let (code, err) = run(&["-q", "--out", ".."]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("give it a name"), "{err}");
}

#[test]
fn a_failed_run_prints_where_it_was_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let o = cpmesh(dir)
        .arg("run")
        .arg(failing_config(dir))
        .arg("-q")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let kept = std::path::absolute(dir.join("out.failed")).unwrap();
    assert!(
        err.contains(&format!("kept in `{}`", kept.display())),
        "{err}"
    );
    assert!(kept.join("patch.obj").is_file() && kept.join("run.log").is_file());
    assert!(!dir.join("out").exists(), "no output: nothing succeeded");
    assert!(hidden(dir).is_empty(), "{:?}", hidden(dir));
}

#[test]
fn check_finds_what_run_would_refuse_before_any_stage_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let long = "x".repeat(300);
    for (dir_value, says) in [
        ("\"manifest.json\"", "reserved for the run's own files"),
        ("\"a\\u0000b\"", "control character U+0000"),
        (&format!("\"{long}\"") as &str, "a name of 300 bytes"),
        ("\"a:b\"", "contains `:`"),
        ("\"aux\"", "device name"),
        ("\"../up\"", "no `..`"),
    ] {
        let cfg = dir.join("d.toml");
        std::fs::write(
            &cfg,
            format!("[project]\nname = \"k\"\nunits = \"m\"\noutput = \"out\"\n\n[[stage]]\nrun = \"mesh.patch\"\ndir = {dir_value}\n"),
        )
        .unwrap();
        for command in ["check", "run"] {
            let o = cpmesh(dir).arg(command).arg(&cfg).output().unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{command} {dir_value}: {err}");
            // file:line:col of the `dir` value.
            assert!(
                err.contains(&format!("{}:8:7: error: stage dir", cfg.display())),
                "{err}"
            );
            assert!(err.contains(says), "{command} {dir_value}: {err}");
            assert!(!dir.join("out").exists() && hidden(dir).is_empty());
        }
    }
    // The output folder as run finds it: a file cpmesh did not write.
    let cfg = config(dir, "c.toml", 3);
    run_ok(dir, &cfg);
    std::fs::write(dir.join("out/notes.txt"), b"mine").unwrap();
    let o = cpmesh(dir).arg("check").arg(&cfg).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("`notes.txt`"), "{err}");
    let o = cpmesh(dir)
        .arg("check")
        .arg(&cfg)
        .arg("--replace-foreign")
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(dir.join("out/notes.txt").exists(), "check changes nothing");
}
