//! The output folder: re-runs replace it completely, foreign folders are refused,
//! concurrent runs into one folder do not mix.

mod common;

use std::path::Path;

use common::{quiet, registry, snapshot};
use cpmesh_pipeline::{OutputError, Pipeline, ResolvedPipeline, RunError, RunOptions};

fn resolve(src: &str, file: &str) -> ResolvedPipeline {
    Pipeline::parse(src, file)
        .unwrap()
        .resolve(&registry())
        .unwrap()
}

fn names(dir: &Path) -> Vec<String> {
    snapshot(dir).into_iter().map(|(n, _)| n).collect()
}

fn into(out: &Path) -> RunOptions {
    RunOptions {
        out_dir: Some(out.to_path_buf()),
        ..quiet()
    }
}

#[test]
fn a_rerun_replaces_the_previous_output_completely() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    // The first run writes into two subfolders, the second into one: no file of the
    // first may survive (the stale sheet_151 … sheet_200).
    let first = resolve(
        "[[stage]]\nrun = \"test.source\"\ndir = \"a\"\n[[stage]]\nrun = \"test.source\"\ndir = \"b\"\n",
        "first.toml",
    );
    first.run(&into(&out)).unwrap();
    assert_eq!(
        names(&out),
        ["a/source.txt", "b/source_2.txt", "manifest.json"]
    );
    let second = resolve(
        "[[stage]]\nrun = \"test.source\"\ndir = \"b\"\noptions = { count = 2 }\n",
        "second.toml",
    );
    second.run(&into(&out)).unwrap();
    assert_eq!(names(&out), ["b/source.txt", "manifest.json"]);
    assert_eq!(
        std::fs::read_to_string(out.join("b/source.txt")).unwrap(),
        "# numbers\n0\n1\n"
    );
}

#[test]
fn a_foreign_folder_is_refused_with_the_config_line_and_left_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("p.toml");
    std::fs::write(
        &cfg,
        "[project]\nname = \"p\"\nunits = \"mm\"\noutput = \"photos\"\n\n[[stage]]\nrun = \"test.source\"\n",
    )
    .unwrap();
    let photos = tmp.path().join("photos");
    std::fs::create_dir(&photos).unwrap();
    std::fs::write(photos.join("holiday.jpg"), b"not ours").unwrap();
    // A manifest.json that cpmesh did not write does not make the folder ours.
    std::fs::write(photos.join("manifest.json"), b"{\"format\": \"other\"}").unwrap();
    let r = Pipeline::parse_file(&cfg)
        .unwrap()
        .resolve(&registry())
        .unwrap();
    let err = r.run(&quiet()).unwrap_err();
    let msg = err.to_string();
    // file:line:col of the `output` value that chose the folder.
    let loc = format!("{}:4:10: ", cfg.display());
    assert!(msg.starts_with(&loc), "{msg}");
    assert!(
        msg.contains("not empty and was not made by cpmesh"),
        "{msg}"
    );
    assert!(matches!(err, RunError::Output(OutputError::Foreign { .. })));
    assert_eq!(names(&photos), ["holiday.jpg", "manifest.json"]);
    // Nothing was staged beside it either (only the lock).
    let beside: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert_eq!(beside, [".photos.cpmesh-lock"]);

    // With --out the message says so instead of a config line; a file is refused too.
    let file = tmp.path().join("file");
    std::fs::write(&file, b"x").unwrap();
    let msg = r.run(&into(&file)).unwrap_err().to_string();
    assert!(msg.starts_with("--out: output folder"), "{msg}");
    assert!(msg.contains("is a file"), "{msg}");
    // An empty folder is fine.
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    r.run(&into(&empty)).unwrap();
    assert_eq!(names(&empty), ["manifest.json", "source.txt"]);
}

#[test]
fn a_second_run_into_a_busy_folder_is_refused_and_does_not_mix() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let r = resolve("[[stage]]\nrun = \"test.source\"\n", "c.toml");
    r.run(&into(&out)).unwrap();
    let before = snapshot(&out);
    // Another run holds the folder's lock (an OS lock on the file beside it).
    let lock = std::fs::File::options()
        .write(true)
        .open(tmp.path().join(".o.cpmesh-lock"))
        .unwrap();
    lock.lock().unwrap();
    let other = resolve(
        "[[stage]]\nrun = \"test.source\"\noptions = { count = 9 }\n",
        "d.toml",
    );
    let err = other.run(&into(&out)).unwrap_err();
    assert!(
        matches!(err, RunError::Output(OutputError::Busy { .. })),
        "{err}"
    );
    assert!(
        err.to_string().contains("in use by another cpmesh run"),
        "{err}"
    );
    assert_eq!(snapshot(&out), before);
    // Released (the first run ended): the next run goes ahead.
    drop(lock);
    other.run(&into(&out)).unwrap();
    assert_ne!(snapshot(&out), before);
}

#[test]
fn concurrent_runs_each_leave_one_complete_output() {
    // Many runs at once into one folder: each either refused or complete, and the
    // folder ends up exactly one run's files with that run's manifest.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let runs: Vec<ResolvedPipeline> = (1..=6)
        .map(|k| {
            resolve(
                &format!("[[stage]]\nrun = \"test.source\"\noptions = {{ count = {k} }}\n"),
                &format!("r{k}.toml"),
            )
        })
        .collect();
    let results: Vec<Result<_, RunError>> = std::thread::scope(|s| {
        let handles: Vec<_> = runs
            .iter()
            .map(|r| s.spawn(|| r.run(&into(&out))))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let ok = results.iter().filter(|r| r.is_ok()).count();
    assert!(ok >= 1);
    for e in results.iter().filter_map(|r| r.as_ref().err()) {
        assert!(
            matches!(e, RunError::Output(OutputError::Busy { .. })),
            "{e}"
        );
    }
    assert_eq!(names(&out), ["manifest.json", "source.txt"]);
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    let recorded = m["files"][0]["sha256"].as_str().unwrap().to_string();
    let lines = std::fs::read_to_string(out.join("source.txt")).unwrap();
    use sha2::Digest;
    let actual: String = sha2::Sha256::digest(lines.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(recorded, actual, "the manifest describes the files on disk");
}
