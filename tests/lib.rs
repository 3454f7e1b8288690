//! Helpers for the end-to-end tests in this folder.
//!
//! The tests drive cpmesh two ways: in process, through [`cpmesh::pipeline_cmd`] and
//! [`cpmesh_pipeline::run`] with the binary's own [`cpmesh::registry`] (fast, and the
//! report is a value), and as a process, through this package's `cpmesh-e2e-cli`
//! binary, which is `cpmesh::main` (exit codes, stderr, `--threads`).
//!
//! ```
//! let configs = cpmesh_e2e::config_files();
//! assert!(configs.iter().any(|p| p.ends_with("default.toml")));
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use cpmesh_pipeline::{RunOptions, RunReport};

/// The workspace's `configs/` folder.
pub fn configs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs")
}

/// Every `*.toml` file directly in `configs/`, sorted: a new config is tested
/// without touching the tests.
pub fn config_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(configs_dir())
        .expect("configs/ exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

/// Resolve `config` (None: the embedded default) with the CLI's registry and run it
/// into `out`, quietly.
pub fn run_config(config: Option<&Path>, out: &Path) -> RunReport {
    let resolved = cpmesh::pipeline_cmd::resolve(config)
        .unwrap_or_else(|d| panic!("{config:?} does not resolve:\n{d}"));
    let opts = RunOptions {
        out_dir: Some(out.to_path_buf()),
        quiet: true,
        program_version: "e2e".into(),
        ..Default::default()
    };
    cpmesh_pipeline::run(&resolved, &opts).unwrap_or_else(|e| panic!("{config:?} failed: {e}"))
}

/// Every file under `dir` (relative `/` path → bytes).
pub fn read_tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(dir).expect("readable folder") {
            let p = e.expect("readable entry").path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).expect("under root");
                let rel = rel
                    .components()
                    .map(|c| c.as_os_str().to_string_lossy())
                    .collect::<Vec<_>>()
                    .join("/");
                out.insert(rel, std::fs::read(&p).expect("readable file"));
            }
        }
    }
    let mut out = BTreeMap::new();
    if dir.exists() {
        walk(dir, dir, &mut out);
    }
    out
}

/// A manifest with everything run-dependent removed: every `seconds` and `timing`
/// key at any depth (the manifest's own contract, see cpmesh-pipeline).
pub fn strip_timing(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.retain(|k, _| k != "seconds" && k != "timing");
            m.values_mut().for_each(strip_timing);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(strip_timing),
        _ => {}
    }
}

/// A stage's metrics from a parsed manifest, by stage id.
pub fn stage_metrics<'a>(manifest: &'a serde_json::Value, id: &str) -> &'a serde_json::Value {
    manifest["stages"]
        .as_array()
        .and_then(|s| s.iter().find(|s| s["id"] == id))
        .map(|s| &s["metrics"])
        .unwrap_or_else(|| panic!("no stage `{id}` in the manifest"))
}

/// The path of the `cpmesh` test binary; only valid inside this package's tests.
#[macro_export]
macro_rules! cpmesh_bin {
    () => {
        env!("CARGO_BIN_EXE_cpmesh-e2e-cli")
    };
}
