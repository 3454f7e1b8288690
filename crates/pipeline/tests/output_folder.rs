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
    // Nothing was staged beside it either, and the lock file is gone with the run.
    let beside: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(beside.is_empty(), "{beside:?}");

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
        .create(true)
        .truncate(false)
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

fn beside(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    v.sort();
    v
}

#[test]
fn files_cpmesh_did_not_write_are_never_deleted_without_being_asked() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let r = resolve("[[stage]]\nrun = \"test.source\"\n", "c.toml");
    r.run(&into(&out)).unwrap();
    // The user adds a note inside the output folder (and a folder of their own).
    std::fs::write(out.join("notes.txt"), b"call the fabricator").unwrap();
    std::fs::create_dir(out.join("photos")).unwrap();
    std::fs::write(out.join("photos/site.jpg"), b"jpg").unwrap();
    let before = snapshot(&out);
    let err = r.run(&into(&out)).unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(&err, RunError::Output(OutputError::ForeignFiles { files, .. })
            if files == &["notes.txt".to_string(), "photos/site.jpg".to_string()]),
        "{msg}"
    );
    assert!(err.is_refusal(), "bad usage: exit code 2");
    assert!(
        msg.contains("`notes.txt`") && msg.contains("--replace-foreign"),
        "{msg}"
    );
    assert_eq!(snapshot(&out), before);
    assert!(beside(tmp.path()).is_empty());
    // Asked to: replaced as a whole.
    r.run(&RunOptions {
        replace_foreign: true,
        ..into(&out)
    })
    .unwrap();
    assert_eq!(names(&out), ["manifest.json", "source.txt"]);
}

#[test]
fn a_manifest_that_only_begins_like_cpmesh_s_does_not_make_a_folder_ours() {
    let tmp = tempfile::tempdir().unwrap();
    let thesis = tmp.path().join("thesis");
    std::fs::create_dir(&thesis).unwrap();
    std::fs::write(thesis.join("thesis.tex"), b"\\documentclass{book}").unwrap();
    // The case: the head of the file was all that was checked.
    std::fs::write(
        thesis.join("manifest.json"),
        b"{\"format\": \"cpmesh-manifest/1\", \"note\": \"copied by hand\"}",
    )
    .unwrap();
    let r = resolve("[[stage]]\nrun = \"test.source\"\n", "c.toml");
    let err = r.run(&into(&thesis)).unwrap_err();
    assert!(
        matches!(err, RunError::Output(OutputError::Foreign { .. })),
        "{err}"
    );
    assert_eq!(names(&thesis), ["manifest.json", "thesis.tex"]);
}

#[test]
fn a_user_folder_named_like_the_previous_output_is_left_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let mine = tmp.path().join(".o.cpmesh-previous");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("budget.xlsx"), b"mine").unwrap();
    let r = resolve("[[stage]]\nrun = \"test.source\"\n", "c.toml");
    r.run(&into(&out)).unwrap();
    r.run(&into(&out)).unwrap();
    assert_eq!(names(&out), ["manifest.json", "source.txt"]);
    assert_eq!(std::fs::read(mine.join("budget.xlsx")).unwrap(), b"mine");
}

#[test]
fn a_previous_output_moved_aside_by_a_killed_commit_is_restored() {
    // What a kill between the two renames of the fallback commit leaves: no output
    // folder, the previous output beside it, a half-written staging folder.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let first = resolve("[[stage]]\nrun = \"test.source\"\n", "a.toml");
    first.run(&into(&out)).unwrap();
    let before = snapshot(&out);
    let previous = tmp.path().join(".o.cpmesh-previous");
    std::fs::rename(&out, &previous).unwrap();
    let staging = tmp.path().join(".o.cpmesh-staging");
    std::fs::create_dir(&staging).unwrap();
    std::fs::write(staging.join(".cpmesh-staging"), b"").unwrap();
    std::fs::write(staging.join("half.txt"), b"half").unwrap();
    // The next run fails: the previous output is back, not deleted as a leftover.
    let failing = resolve(
        "[[stage]]\nrun = \"test.fail\"\noptions = { panic = false }\n",
        "f.toml",
    );
    let err = failing.run(&into(&out)).unwrap_err();
    assert!(err.output_untouched());
    assert_eq!(snapshot(&out), before);
    assert!(!previous.exists() && !staging.exists());
}

#[cfg(unix)]
#[test]
fn planted_links_are_refused_and_never_followed() {
    use std::os::unix::fs::symlink;
    let tmp = tempfile::tempdir().unwrap();
    let r = resolve("[[stage]]\nrun = \"test.source\"\n", "c.toml");

    // A dangling link at the lock's name: no file is created at its target.
    let out = tmp.path().join("a");
    let target = tmp.path().join("created-through-the-link");
    symlink(&target, tmp.path().join(".a.cpmesh-lock")).unwrap();
    let err = r.run(&into(&out)).unwrap_err();
    assert!(
        matches!(err, RunError::Output(OutputError::PlantedLink { .. })),
        "{err}"
    );
    assert!(err.to_string().contains("is a symbolic link"), "{err}");
    assert!(!target.exists() && !out.exists());

    // A link at the staging folder's name: refused, its target untouched.
    let out = tmp.path().join("b");
    let elsewhere = tmp.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    std::fs::write(elsewhere.join("keep.txt"), b"keep").unwrap();
    symlink(&elsewhere, tmp.path().join(".b.cpmesh-staging")).unwrap();
    let err = r.run(&into(&out)).unwrap_err();
    assert!(
        matches!(err, RunError::Output(OutputError::PlantedLink { .. })),
        "{err}"
    );
    assert_eq!(names(&elsewhere), ["keep.txt"]);

    // A symlinked output folder: said to be a link, with the real folder to name.
    let real = tmp.path().join("real");
    r.run(&into(&real)).unwrap();
    let link = tmp.path().join("link");
    symlink(&real, &link).unwrap();
    let err = r.run(&into(&link)).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("is a symbolic link") && msg.contains(&format!("--out {}", real.display())),
        "{msg}"
    );
    assert!(!msg.contains("is a file"), "{msg}");
    assert!(err.is_refusal());

    // A link loop on the way: named, not "File exists (os error 17)".
    let looped = tmp.path().join("loop");
    symlink(&looped, &looped).unwrap();
    let err = r.run(&into(&looped.join("out"))).unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(err, RunError::Output(OutputError::BrokenLink { .. })),
        "{msg}"
    );
    assert!(msg.contains("points to itself"), "{msg}");
    assert!(!msg.contains("os error"), "{msg}");
}

#[test]
fn an_output_folder_without_a_name_is_refused_with_an_example() {
    let tmp = tempfile::tempdir().unwrap();
    let r = resolve("[[stage]]\nrun = \"test.source\"\n", "c.toml");
    let err = r.run(&into(&tmp.path().join(".."))).unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(err, RunError::Output(OutputError::NoName { .. })),
        "{msg}"
    );
    assert!(
        msg.starts_with("--out: ") && msg.contains("give it a name"),
        "{msg}"
    );
    assert!(err.is_refusal());
}

#[test]
fn a_failure_replaces_the_kept_failure_and_leaves_the_output() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let ok = resolve("[[stage]]\nrun = \"test.source\"\n", "ok.toml");
    ok.run(&into(&out)).unwrap();
    let before = snapshot(&out);
    let failing = |count: u32| {
        resolve(
            &format!(
                "[[stage]]\nrun = \"test.source\"\noptions = {{ count = {count} }}\n[[stage]]\nrun = \"test.fail\"\noptions = {{ panic = false }}\n"
            ),
            "f.toml",
        )
    };
    failing(4).run(&into(&out)).unwrap_err();
    let kept = tmp.path().join("o.failed");
    let lines = |p: &Path| {
        std::fs::read_to_string(p.join("source.txt"))
            .unwrap()
            .lines()
            .count()
    };
    assert_eq!(lines(&kept), 1 + 4);
    failing(7).run(&into(&out)).unwrap_err();
    assert_eq!(
        lines(&kept),
        1 + 7,
        "the next failure replaces the kept one"
    );
    assert_eq!(snapshot(&out), before);
    // A user's own folder at that name is never replaced: the failure is not kept.
    std::fs::remove_dir_all(&kept).unwrap();
    std::fs::create_dir(&kept).unwrap();
    std::fs::write(kept.join("mine.txt"), b"mine").unwrap();
    let err = failing(2).run(&into(&out)).unwrap_err();
    assert_eq!(err.kept(), None);
    assert_eq!(names(&kept), ["mine.txt"]);
    assert!(beside(tmp.path()).is_empty(), "{:?}", beside(tmp.path()));
    ok.run(&into(&out)).unwrap();
    assert_eq!(names(&kept), ["mine.txt"]);
}
