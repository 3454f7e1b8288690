//! The fuzz corpora replayed as a normal test: every file under `fuzz/corpus/<target>/`
//! goes through the same entry point its cargo-fuzz target calls
//! (`cpmesh::fuzz_entry`), so CI (stable, no libFuzzer) checks that none of the seeds
//! and none of the inputs kept from fuzzing (crashes found and fixed are kept there as
//! `regression-*`) panics or hangs again.

use std::path::PathBuf;
use std::time::Instant;

fn corpus_dir(target: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target)
}

#[test]
fn every_corpus_file_runs_through_its_target() {
    for target in cpmesh::fuzz_entry::TARGETS {
        let dir = corpus_dir(target.name);
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        // A target without seeds would replay nothing and pass.
        assert!(!files.is_empty(), "{}: empty corpus", dir.display());
        for f in &files {
            let data = std::fs::read(f).unwrap();
            let t = Instant::now();
            // A panic names the file through the test's output.
            eprintln!("{}: {}", target.name, f.display());
            (target.run)(&data);
            let secs = t.elapsed().as_secs_f64();
            // A bounded entry point takes milliseconds on these inputs; a minute means
            // a loop no cap holds (the test profile is opt-level 1, hence the margin).
            assert!(secs < 60.0, "{}: {secs:.1} s", f.display());
        }
    }
}

/// Every target has its cargo-fuzz file, and every cargo-fuzz file is a target, so the
/// list here and `fuzz/` cannot drift apart.
#[test]
fn the_fuzz_folder_has_one_file_per_target() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/fuzz_targets");
    let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| {
            e.unwrap()
                .path()
                .file_stem()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = cpmesh::fuzz_entry::TARGETS
        .iter()
        .map(|t| t.name.to_string())
        .collect();
    listed.sort();
    assert_eq!(on_disk, listed);
    let toml = std::fs::read_to_string(dir.join("../Cargo.toml")).unwrap();
    for name in &listed {
        assert!(
            toml.contains(&format!("path = \"fuzz_targets/{name}.rs\"")),
            "fuzz/Cargo.toml lacks {name}"
        );
    }
}
