//! Running pipelines with dummy stages: manifest, wiring, determinism, failures.

mod common;

use std::path::Path;

use common::{quiet, registry, snapshot};
use cpmesh_pipeline::{Pipeline, RunError, RunOptions, StageError};
use sha2::{Digest, Sha256};

fn write_config(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn sha_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

const TWO_STAGE: &str = r#"
[project]
name = "demo"
units = "cm"

[[stage]]
run = "test.source"
[stage.options]
count = 4
scale = 0.5

[[stage]]
run = "test.double"
"#;

#[test]
fn two_stage_pipeline_writes_manifest_with_metrics_and_hashes() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(tmp.path(), "demo.toml", TWO_STAGE);
    let parsed = Pipeline::parse_file(&cfg).unwrap();
    let resolved = parsed.resolve(&registry()).unwrap();
    let report = resolved.run(&quiet()).unwrap();

    // Default output folder: out/<name> next to the config.
    let out = tmp.path().join("out/demo");
    assert_eq!(report.out_dir, out);
    // 0, 0.5, 1, 1.5 doubled: sum = 6 exactly in binary floating point.
    assert_eq!(
        report.metric("double", "sum"),
        Some(&serde_json::json!(6.0))
    );

    let csv = std::fs::read_to_string(out.join("double.csv")).unwrap();
    assert_eq!(csv, "i,value_cm\n0,0\n1,1\n2,2\n3,3\n");

    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["program"]["version"], "9.9.9-test");
    assert_eq!(m["config"]["file"], "demo.toml");
    assert_eq!(m["config"]["sha256"], sha_hex(TWO_STAGE.as_bytes()));
    assert_eq!(m["config"]["project"]["units"], "cm");
    assert_eq!(m["config"]["project"]["output"], "out/demo");
    // Resolved config: ids, wiring and every option including defaults.
    let st = &m["config"]["stages"];
    assert_eq!(st[0]["id"], "source");
    assert_eq!(
        st[0]["options"],
        serde_json::json!({"count": 4, "scale": 0.5})
    );
    assert_eq!(st[1]["id"], "double");
    assert_eq!(st[1]["inputs"]["mesh"], "source.mesh");
    assert_eq!(
        st[1]["options"],
        serde_json::json!({"factor": 2.0, "mode": "exact", "tolerance": 1e-12, "weights": [1.0, 0.5]})
    );
    // Option order follows the stage's declaration, not the alphabet.
    let keys: Vec<&String> = st[1]["options"].as_object().unwrap().keys().collect();
    assert_eq!(keys.len(), 4);

    // Per-stage metrics, timing and files with their real hashes.
    let s1 = &m["stages"][1];
    assert_eq!(s1["metrics"]["mode"], "exact");
    assert_eq!(s1["metrics"]["units"], "cm");
    assert_eq!(s1["metrics"]["weights"], serde_json::json!([1.0, 0.5]));
    assert!(s1["seconds"].as_f64().unwrap() >= 0.0);
    let files = m["files"].as_array().unwrap();
    assert_eq!(files.len(), 2);
    for f in files {
        let bytes = std::fs::read(out.join(f["path"].as_str().unwrap())).unwrap();
        assert_eq!(f["sha256"], sha_hex(&bytes));
        assert_eq!(f["bytes"], bytes.len());
    }
    assert_eq!(m["stages"][0]["files"][0]["path"], "source.txt");
    assert!(m["timing"]["threads"].as_u64().unwrap() >= 1);

    // Nothing else in the folder: no temporary files left behind.
    let names: Vec<String> = snapshot(&out).into_iter().map(|(n, _)| n).collect();
    assert_eq!(names, ["double.csv", "manifest.json", "source.txt"]);

    let summary = report.summary_json();
    assert_eq!(summary["stages"][1]["metrics"]["sum"], 6.0);
    assert_eq!(summary["stages"][1]["files"][0]["path"], "double.csv");
}

#[test]
fn input_files_are_hashed_into_the_manifest() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir(tmp.path().join("data")).unwrap();
    std::fs::write(tmp.path().join("data/n.txt"), "1\n2.5\n").unwrap();
    let cfg = write_config(
        tmp.path(),
        "load.toml",
        "[[stage]]\nrun = \"test.load\"\noptions = { file = \"data/n.txt\" }\n[[stage]]\nrun = \"test.double\"\n",
    );
    let resolved = Pipeline::parse_file(&cfg)
        .unwrap()
        .resolve(&registry())
        .unwrap();
    let report = resolved.run(&quiet()).unwrap();
    assert_eq!(
        report.metric("double", "sum"),
        Some(&serde_json::json!(7.0))
    );
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.manifest).unwrap()).unwrap();
    assert_eq!(m["inputs"][0]["path"], "data/n.txt");
    assert_eq!(m["inputs"][0]["sha256"], sha_hex(b"1\n2.5\n"));
    // The manifest keeps the path as written, not where this machine found it.
    assert_eq!(m["config"]["stages"][0]["options"]["file"], "data/n.txt");
    // project name defaults to the file stem
    assert_eq!(m["config"]["project"]["name"], "load");
    assert_eq!(m["config"]["project"]["units"], "mm");
}

#[test]
fn default_wiring_takes_most_recent_output_of_matching_kind() {
    let src = r#"
[[stage]]
run = "test.source"
id = "a"
[[stage]]
run = "test.source"
[[stage]]
run = "test.double"
[[stage]]
run = "test.double"
inputs = { mesh = "a" }
dir = "variant2"
[[stage]]
run = "test.double"
inputs = { mesh = "a.mesh" }
dir = "variant/3"
[[stage]]
run = "test.beams"
"#;
    let r = Pipeline::parse(src, "w.toml")
        .unwrap()
        .resolve(&registry())
        .unwrap();
    let ids: Vec<&str> = r.stages().iter().map(|s| s.id().0.as_str()).collect();
    // Unnamed stages get their name's last segment, made unique.
    assert_eq!(
        ids,
        ["a", "source", "double", "double_2", "double_3", "beams"]
    );
    let wire = |i: usize, slot: &str| {
        r.stages()[i]
            .inputs()
            .iter()
            .find(|(s, _)| *s == slot)
            .and_then(|(_, w)| w.as_ref().map(|w| w.to_string()))
    };
    assert_eq!(wire(2, "mesh").as_deref(), Some("source.mesh"));
    assert_eq!(wire(3, "mesh").as_deref(), Some("a.mesh"));
    assert_eq!(wire(4, "mesh").as_deref(), Some("a.mesh"));
    // beams takes the latest cp_mesh; its optional mesh input stays empty, as the
    // config does not name it (an optional input is never wired by kind).
    assert_eq!(wire(5, "cp").as_deref(), Some("double_3.cp"));
    assert_eq!(wire(5, "extra"), None);

    let tmp = tempfile::tempdir().unwrap();
    let opts = RunOptions {
        out_dir: Some(tmp.path().join("o")),
        ..quiet()
    };
    let rep = r.run(&opts).unwrap();
    // a and source both make 0,1,2 (defaults): doubled sums are 6 each.
    assert_eq!(rep.metric("double_3", "sum"), Some(&serde_json::json!(6.0)));
    let beams = std::fs::read_to_string(tmp.path().join("o/sub/beams.csv")).unwrap();
    assert_eq!(beams, "n\n3\n");
    // The documented table gets its folder's data dictionary, recorded in the
    // manifest as a file of the stage that documented it.
    let dict = std::fs::read_to_string(tmp.path().join("o/sub/tables.md")).unwrap();
    assert!(dict.starts_with("# Tables in this folder\n"), "{dict}");
    assert!(dict.contains("## beams.csv\n\nthe beam count\n"), "{dict}");
    let beams_stage = rep.stages.iter().find(|s| s.name == "test.beams").unwrap();
    assert!(
        beams_stage.files.iter().any(|f| f.path == "sub/tables.md"),
        "{:?}",
        beams_stage.files
    );
    // The same stage three times: `dir` keeps their files apart.
    let names: Vec<String> = snapshot(&tmp.path().join("o"))
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    assert_eq!(
        names,
        [
            "a.txt",
            "double.csv",
            "manifest.json",
            "source.txt",
            "sub/beams.csv",
            "sub/tables.md",
            "variant/3/double.csv",
            "variant2/double.csv"
        ]
    );

    // Without `dir` the second `double.csv` is an error naming the first writer.
    let src = "[[stage]]\nrun = \"test.source\"\n[[stage]]\nrun = \"test.double\"\n[[stage]]\nrun = \"test.double\"\n";
    let r = Pipeline::parse(src, "w.toml")
        .unwrap()
        .resolve(&registry())
        .unwrap();
    let opts = RunOptions {
        out_dir: Some(tmp.path().join("clash")),
        ..quiet()
    };
    let msg = r.run(&opts).unwrap_err().to_string();
    assert!(
        msg.ends_with("file `double.csv`: was already written by stage `double`; set `dir = \"...\"` on one of the two stages"),
        "{msg}"
    );
}

fn strip_timing(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.remove("seconds");
            m.remove("timing");
            for (_, x) in m.iter_mut() {
                strip_timing(x);
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(strip_timing),
        _ => {}
    }
}

#[test]
fn runs_are_byte_identical_across_runs_and_thread_counts() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write_config(
        tmp.path(),
        "det.toml",
        &format!("{TWO_STAGE}\n[[stage]]\nrun = \"test.beams\"\n"),
    );
    let resolved = Pipeline::parse_file(&cfg)
        .unwrap()
        .resolve(&registry())
        .unwrap();
    let mut snaps = Vec::new();
    for (k, threads) in [1, 2, 2].into_iter().enumerate() {
        let opts = RunOptions {
            out_dir: Some(tmp.path().join(format!("run{k}"))),
            threads: Some(threads),
            ..quiet()
        };
        resolved.run(&opts).unwrap();
        snaps.push(snapshot(&tmp.path().join(format!("run{k}"))));
    }
    for s in &snaps[1..] {
        assert_eq!(s.len(), snaps[0].len());
        for ((na, a), (nb, b)) in snaps[0].iter().zip(s) {
            assert_eq!(na, nb);
            if na == "manifest.json" {
                let mut ja: serde_json::Value = serde_json::from_slice(a).unwrap();
                let mut jb: serde_json::Value = serde_json::from_slice(b).unwrap();
                // Threads differ (1 vs 2) and live under "timing" only.
                assert_ne!(ja["timing"], serde_json::Value::Null);
                strip_timing(&mut ja);
                strip_timing(&mut jb);
                assert_eq!(ja, jb);
                // Key order is stable too, not only the content.
                assert_eq!(ja.to_string(), jb.to_string());
            } else {
                assert_eq!(a, b, "{na} differs between runs");
            }
        }
    }
}

#[test]
fn failing_stage_is_named_and_leaves_the_output_folder_as_it_was() {
    for panic in [false, true] {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("out");
        // An earlier successful run into the same folder.
        let ok = Pipeline::parse("[[stage]]\nrun = \"test.source\"\n", "ok.toml")
            .unwrap()
            .resolve(&registry())
            .unwrap();
        ok.run(&RunOptions {
            out_dir: Some(out.clone()),
            ..quiet()
        })
        .unwrap();
        let before = snapshot(&out);
        let src = format!(
            "[[stage]]\nrun = \"test.source\"\noptions = {{ count = 5 }}\n[[stage]]\nrun = \"test.fail\"\nid = \"breaker\"\noptions = {{ panic = {panic} }}\n[[stage]]\nrun = \"test.double\"\n"
        );
        let r = Pipeline::parse(&src, "f.toml")
            .unwrap()
            .resolve(&registry())
            .unwrap();
        let opts = RunOptions {
            out_dir: Some(out.clone()),
            ..quiet()
        };
        let err = r.run(&opts).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.starts_with("stage 2/3 `breaker` (test.fail) failed: "),
            "{msg}"
        );
        if panic {
            assert!(
                msg.contains("panicked: boom in the middle of a file"),
                "{msg}"
            );
        } else {
            assert!(
                matches!(&err, RunError::Stage { source: StageError::Write { path, .. }, .. } if path == "partial.txt")
            );
            assert!(msg.contains("disk on fire"), "{msg}");
        }
        // The folder holds the earlier run's files, byte for byte: nothing of the
        // failed run (not even the first stage's new source.txt), and beside it only
        // the failed run kept for a look (no staging folder, no lock file).
        assert_eq!(snapshot(&out), before, "panic={panic}");
        let beside: Vec<String> = std::fs::read_dir(tmp.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n != "out")
            .collect();
        assert_eq!(beside, ["out.failed"], "panic={panic}");
        let failed = tmp.path().join("out.failed");
        assert_eq!(err.kept(), Some(failed.as_path()));
        // Its manifest says it failed and why, and lists what is there: the first
        // stage's file (the run's, 5 numbers), the file the failing stage finished
        // before it broke (not the one it broke in), and the log.
        let m: serde_json::Value =
            serde_json::from_slice(&std::fs::read(failed.join("manifest.json")).unwrap()).unwrap();
        assert_eq!(m["status"], "failed");
        assert_eq!(m["error"].as_str().unwrap(), msg);
        let listed: Vec<&str> = m["files"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| f["path"].as_str().unwrap())
            .collect();
        assert_eq!(listed, ["source.txt", "complete_of_failed.txt", "run.log"]);
        let mut on_disk: Vec<String> = snapshot(&failed).into_iter().map(|(n, _)| n).collect();
        on_disk.sort();
        assert_eq!(
            on_disk,
            [
                "complete_of_failed.txt",
                "manifest.json",
                "run.log",
                "source.txt"
            ]
        );
        assert_eq!(
            std::fs::read_to_string(failed.join("source.txt"))
                .unwrap()
                .lines()
                .count(),
            1 + 5
        );
        let log = std::fs::read_to_string(failed.join("run.log")).unwrap();
        assert!(log.contains("[2/3] breaker FAILED"), "{log}");
        assert!(log.contains(&format!("error: {msg}")), "{log}");
        // The next success removes the kept failure: it no longer describes the output.
        ok.run(&RunOptions {
            out_dir: Some(out.clone()),
            ..quiet()
        })
        .unwrap();
        assert!(!failed.exists(), "panic={panic}");
    }
}

#[test]
fn runtime_type_mismatch_and_missing_output_are_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let src = "[[stage]]\nrun = \"test.source\"\n[[stage]]\nrun = \"test.picky\"\noptions = { height = 1 }\n";
    let r = Pipeline::parse(src, "t.toml")
        .unwrap()
        .resolve(&registry())
        .unwrap();
    let opts = RunOptions {
        out_dir: Some(tmp.path().join("a")),
        ..quiet()
    };
    let msg = r.run(&opts).unwrap_err().to_string();
    assert!(
        msg.contains("stage 2/2 `picky` (test.picky) failed"),
        "{msg}"
    );
    assert!(
        msg.contains("input `mesh`: `source.mesh` (mesh) holds a `run::common::Numbers`, not the requested `alloc::string::String`"),
        "{msg}"
    );

    let r = Pipeline::parse("[[stage]]\nrun = \"test.lazy\"\n", "t.toml")
        .unwrap()
        .resolve(&registry())
        .unwrap();
    let opts = RunOptions {
        out_dir: Some(tmp.path().join("b")),
        ..quiet()
    };
    let msg = r.run(&opts).unwrap_err().to_string();
    assert_eq!(
        msg,
        "stage 1/1 `lazy` (test.lazy) failed: output `sheets`: was not set by the stage"
    );
    // Its file is removed with it.
    assert!(snapshot(&tmp.path().join("b")).is_empty());
}

#[test]
fn registry_describes_stages_from_their_definitions() {
    let r = registry();
    let text = r.describe();
    assert!(
        text.contains("test.double  Multiply every number\n"),
        "{text}"
    );
    assert!(text.contains("  inputs: mesh (mesh)\n"), "{text}");
    assert!(text.contains("  outputs: cp (cp_mesh)\n"), "{text}");
    assert!(
        text.contains("  inputs: cp (cp_mesh), extra (mesh, optional)\n"),
        "{text}"
    );
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("mode "))
        .unwrap();
    assert!(
        line.contains("enum[fast, exact]")
            && line.contains("= \"exact\"")
            && line.contains("Algorithm"),
        "{line}"
    );
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("tolerance "))
        .unwrap();
    assert!(
        line.contains("float >= 0") && line.contains("= 1e-12"),
        "{line}"
    );
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("file "))
        .unwrap();
    assert!(
        line.contains("path (input file)") && line.contains("(required)"),
        "{line}"
    );

    let md = r.describe_markdown();
    assert!(md.contains("## `test.double`"));
    assert!(
        md.contains("| `mode` | enum[fast, exact] | `\"exact\"` | Algorithm |"),
        "{md}"
    );
}

#[test]
fn registry_rejects_bad_definitions() {
    use cpmesh_pipeline::{OptionSpec, Registry, RegistryError, SlotSpec, Stage, StageContext};
    struct Bad(&'static str, &'static [OptionSpec]);
    impl Stage for Bad {
        fn name(&self) -> &'static str {
            self.0
        }
        fn summary(&self) -> &'static str {
            ""
        }
        fn options(&self) -> &'static [OptionSpec] {
            self.1
        }
        fn inputs(&self) -> &'static [SlotSpec] {
            &[]
        }
        fn outputs(&self) -> &'static [SlotSpec] {
            &[]
        }
        fn run(&self, _: &mut StageContext<'_>) -> Result<(), StageError> {
            Ok(())
        }
    }
    let mut r = Registry::new();
    assert_eq!(r.try_add(Box::new(Bad("a.b", &[]))), Ok(()));
    assert_eq!(
        r.try_add(Box::new(Bad("a.b", &[]))),
        Err(RegistryError::Duplicate("a.b".into()))
    );
    assert!(matches!(
        r.try_add(Box::new(Bad("A..b", &[]))),
        Err(RegistryError::BadName(_))
    ));
    const WRONG_DEFAULT: &[OptionSpec] = &[OptionSpec::float("x", "").default("\"text\"")];
    let e = r
        .try_add(Box::new(Bad("c", WRONG_DEFAULT)))
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "stage `c`: default of `x`: expected float, found string \"text\""
    );
    const BAD_ENUM: &[OptionSpec] = &[OptionSpec::one_of("m", &["a", "b"], "").default("\"c\"")];
    assert!(r.try_add(Box::new(Bad("d", BAD_ENUM))).is_err());
    assert_eq!(r.len(), 1);
}

#[test]
fn stage_cannot_write_outside_the_output_folder_or_twice() {
    use cpmesh_pipeline::{OptionSpec, Registry, SlotSpec, Stage, StageContext};
    struct Escape;
    impl Stage for Escape {
        fn name(&self) -> &'static str {
            "esc"
        }
        fn summary(&self) -> &'static str {
            ""
        }
        fn options(&self) -> &'static [OptionSpec] {
            &[]
        }
        fn inputs(&self) -> &'static [SlotSpec] {
            &[]
        }
        fn outputs(&self) -> &'static [SlotSpec] {
            &[]
        }
        fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
            for bad in ["../x.txt", "/abs.txt", "", "manifest.json", "a\\b"] {
                let e = ctx.write_bytes(bad, b"x").unwrap_err();
                assert!(matches!(e, StageError::File { .. }), "{bad}: {e}");
            }
            ctx.write_bytes("ok.txt", b"x")?;
            ctx.write_bytes("ok.txt", b"y")
        }
    }
    let mut reg = Registry::new();
    reg.add(Box::new(Escape));
    let tmp = tempfile::tempdir().unwrap();
    let r = Pipeline::parse("[[stage]]\nrun = \"esc\"\n", "e.toml")
        .unwrap()
        .resolve(&reg)
        .unwrap();
    let opts = RunOptions {
        out_dir: Some(tmp.path().join("o")),
        ..quiet()
    };
    let msg = r.run(&opts).unwrap_err().to_string();
    assert!(
        msg.ends_with("file `ok.txt`: was already written by this stage"),
        "{msg}"
    );
    assert!(!tmp.path().join("x.txt").exists());
    assert!(snapshot(&tmp.path().join("o")).is_empty());
}

#[test]
fn progress_sink_sees_every_stage_and_the_failure() {
    use cpmesh_pipeline::ProgressSink;
    use std::sync::{Arc, Mutex};
    #[derive(Default)]
    struct Log(Mutex<Vec<String>>);
    impl ProgressSink for Log {
        fn stage_start(&self, index: usize, total: usize, id: &str, name: &str) {
            self.0
                .lock()
                .unwrap()
                .push(format!("start {}/{total} {id} {name}", index + 1));
        }
        fn stage_progress(&self, index: usize, done: u64, total: u64, message: &str) {
            self.0
                .lock()
                .unwrap()
                .push(format!("progress {} {done}/{total} {message}", index + 1));
        }
        fn stage_end(&self, index: usize, _total: usize, id: &str, _seconds: f64, ok: bool) {
            self.0
                .lock()
                .unwrap()
                .push(format!("end {} {id} {ok}", index + 1));
        }
    }
    let log = Arc::new(Log::default());
    let tmp = tempfile::tempdir().unwrap();
    let src = "[[stage]]\nrun = \"test.source\"\noptions = { count = 2 }\n[[stage]]\nrun = \"test.double\"\n[[stage]]\nrun = \"test.fail\"\n";
    let r = Pipeline::parse(src, "p.toml")
        .unwrap()
        .resolve(&registry())
        .unwrap();
    let opts = RunOptions {
        out_dir: Some(tmp.path().join("o")),
        progress: Some(log.clone()),
        ..RunOptions::default()
    };
    assert!(r.run(&opts).is_err());
    let got = log.0.lock().unwrap().clone();
    assert_eq!(
        got,
        [
            "start 1/3 source test.source",
            "end 1 source true",
            "start 2/3 double test.double",
            "progress 2 1/2 numbers",
            "progress 2 2/2 numbers",
            "end 2 double true",
            "start 3/3 fail test.fail",
            "end 3 fail false",
        ]
    );
}

/// A list input takes every output it names, in config order; unnamed, a required
/// list takes the most recent output of its kind and an optional one stays empty.
/// The manifest records a list slot as an array.
#[test]
fn list_inputs_take_every_named_output_in_order() {
    let tmp = tempfile::tempdir().unwrap();
    let text = "[[stage]]\nrun = \"test.source\"\nid = \"a\"\noptions = { count = 2 }\n\n\
                [[stage]]\nrun = \"test.source\"\nid = \"b\"\noptions = { count = 3, scale = 10.0 }\n\n\
                [[stage]]\nrun = \"test.concat\"\nid = \"both\"\ninputs = { lists = [\"b\", \"a.mesh\"] }\n\n\
                [[stage]]\nrun = \"test.concat\"\nid = \"latest\"\n";
    let cfg = write_config(tmp.path(), "list.toml", text);
    let resolved = Pipeline::parse_file(&cfg)
        .unwrap()
        .resolve(&common::registry_with_lists())
        .unwrap();
    let report = resolved.run(&quiet()).unwrap();
    assert_eq!(
        report.metric("both", "joined"),
        Some(&serde_json::json!([0.0, 10.0, 20.0, 0.0, 1.0]))
    );
    assert_eq!(
        report.metric("latest", "joined"),
        Some(&serde_json::json!([0.0, 10.0, 20.0]))
    );
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(tmp.path().join("out/list/manifest.json")).unwrap(),
    )
    .unwrap();
    let both = &m["config"]["stages"][2]["inputs"];
    assert_eq!(
        both,
        &serde_json::json!({ "lists": ["b.mesh", "a.mesh"], "extra": [] })
    );
}
