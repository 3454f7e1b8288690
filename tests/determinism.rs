//! The same config gives byte-identical outputs, run after run and whatever the thread
//! count (manifest compared without its `seconds`/`timing` entries).

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use cpmesh_e2e::{cpmesh_bin, read_tree, strip_timing};

/// `cpmesh run --threads N` (embedded default) in `dir`; the files of `out/default`.
fn run_default(dir: &Path, threads: usize) -> BTreeMap<String, Vec<u8>> {
    let out = Command::new(cpmesh_bin!())
        .args(["run", "--quiet", "--threads", &threads.to_string()])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut files = read_tree(&dir.join("out/default"));
    let manifest = files.get_mut("manifest.json").expect("a manifest");
    let mut v: serde_json::Value = serde_json::from_slice(manifest).unwrap();
    assert_eq!(v["timing"]["threads"], threads, "the pool size is recorded");
    strip_timing(&mut v);
    *manifest = serde_json::to_vec_pretty(&v).unwrap();
    files
}

#[test]
fn default_pipeline_is_byte_identical_across_runs_and_thread_counts() {
    let dirs: Vec<_> = (0..3).map(|_| tempfile::tempdir().unwrap()).collect();
    let a = run_default(dirs[0].path(), 2);
    let b = run_default(dirs[1].path(), 2);
    let c = run_default(dirs[2].path(), 1);
    assert!(a.len() >= 6, "{:?}", a.keys());
    for (other, what) in [(&b, "second run"), (&c, "1 thread")] {
        assert_eq!(
            a.keys().collect::<Vec<_>>(),
            other.keys().collect::<Vec<_>>(),
            "{what}: different files"
        );
        for (name, bytes) in &a {
            assert!(bytes == &other[name], "{what}: {name} differs");
        }
    }
}
