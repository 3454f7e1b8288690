//! Running a resolved pipeline: stages in order, files into the output folder, manifest.

use std::collections::HashMap;
use std::io::{self, IsTerminal, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde::Serialize;
use serde::ser::SerializeMap;
use sha2::{Digest, Sha256};

use crate::context::{Artifact, FileRecord, StageContext, StageError, hex, write_atomic};
use crate::resolve::{ResolvedPipeline, StageId};

/// The manifest's file name inside the output folder.
pub const MANIFEST: &str = "manifest.json";

/// Receives progress events; the CLI can plug in a progress bar here.
pub trait ProgressSink: Send + Sync {
    /// Stage `index` (0-based) of `total` starts.
    fn stage_start(&self, index: usize, total: usize, id: &str, name: &str) {
        let _ = (index, total, id, name);
    }
    /// Progress inside a stage (`done` of `total` units of work).
    fn stage_progress(&self, index: usize, done: u64, total: u64, message: &str) {
        let _ = (index, done, total, message);
    }
    /// Stage `index` ended, successfully or not.
    fn stage_end(&self, index: usize, total: usize, id: &str, seconds: f64, ok: bool) {
        let _ = (index, total, id, seconds, ok);
    }
}

/// Progress events that go nowhere (`quiet`).
#[derive(Debug, Default)]
pub struct NoProgress;
impl ProgressSink for NoProgress {}

/// Plain progress lines on stderr: `[2/7] cp.optimize (cp) ...`. Progress inside a
/// stage is printed at most every `interval`, so logs stay short.
#[derive(Debug)]
pub struct StderrProgress {
    interval: Duration,
    state: Mutex<(usize, usize, Option<Instant>)>,
}

impl StderrProgress {
    pub fn new() -> Self {
        // A terminal gets frequent updates, a log file a line every few seconds.
        let secs = if io::stderr().is_terminal() { 0.5 } else { 5.0 };
        StderrProgress {
            interval: Duration::from_secs_f64(secs),
            state: Mutex::new((0, 0, None)),
        }
    }
}

impl Default for StderrProgress {
    fn default() -> Self {
        Self::new()
    }
}

impl ProgressSink for StderrProgress {
    fn stage_start(&self, index: usize, total: usize, id: &str, name: &str) {
        if let Ok(mut s) = self.state.lock() {
            *s = (index, total, Some(Instant::now()));
        }
        eprintln!("[{}/{total}] {name} ({id}) ...", index + 1);
    }
    fn stage_progress(&self, index: usize, done: u64, total: u64, message: &str) {
        let Ok(mut s) = self.state.lock() else { return };
        let now = Instant::now();
        if s.2.is_some_and(|t| now.duration_since(t) < self.interval) {
            return;
        }
        s.2 = Some(now);
        eprintln!("[{}/{}]   {done}/{total} {message}", index + 1, s.1);
    }
    fn stage_end(&self, index: usize, total: usize, id: &str, seconds: f64, ok: bool) {
        let what = if ok { "done" } else { "FAILED" };
        eprintln!("[{}/{total}] {id} {what} in {seconds:.3} s", index + 1);
    }
}

/// How to run (from the CLI flags).
#[derive(Clone, Default)]
pub struct RunOptions {
    /// Write here instead of the config's output folder.
    pub out_dir: Option<PathBuf>,
    /// No progress output.
    pub quiet: bool,
    /// Print one JSON summary object on stdout at the end.
    pub json: bool,
    /// Thread count the caller configured (recorded under `timing`, given to stages).
    pub threads: Option<usize>,
    /// Program version for the manifest (`env!("CARGO_PKG_VERSION")` of the CLI).
    pub program_version: String,
    /// Custom progress display; default: [`StderrProgress`] unless `quiet`.
    pub progress: Option<Arc<dyn ProgressSink>>,
}

impl std::fmt::Debug for RunOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions")
            .field("out_dir", &self.out_dir)
            .field("quiet", &self.quiet)
            .field("json", &self.json)
            .field("threads", &self.threads)
            .field("program_version", &self.program_version)
            .field("progress", &self.progress.is_some())
            .finish()
    }
}

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("input file `{name}`: {source}")]
    Input {
        name: String,
        #[source]
        source: io::Error,
    },
    #[error("output folder `{}`: {source}", path.display())]
    OutDir {
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    /// A stage failed; its files were removed.
    #[error("stage {number}/{total} `{id}` ({name}) failed: {source}")]
    Stage {
        /// 1-based position in the pipeline.
        number: usize,
        total: usize,
        id: StageId,
        name: &'static str,
        #[source]
        source: StageError,
    },
    #[error("writing the manifest: {0}")]
    Manifest(#[source] StageError),
}

/// What one stage did.
#[derive(Clone, Debug)]
pub struct StageReport {
    pub id: StageId,
    pub name: &'static str,
    pub metrics: Vec<(String, serde_json::Value)>,
    pub files: Vec<FileRecord>,
    pub seconds: f64,
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct RunReport {
    pub out_dir: PathBuf,
    pub manifest: PathBuf,
    pub stages: Vec<StageReport>,
    pub seconds: f64,
}

impl RunReport {
    /// The `--json` summary: output folder, per stage metrics and files, timing.
    pub fn summary_json(&self) -> serde_json::Value {
        let stages: Vec<serde_json::Value> = self
            .stages
            .iter()
            .map(|s| {
                serde_json::json!({
                    "id": s.id.0,
                    "run": s.name,
                    "metrics": Ordered(&s.metrics),
                    "files": s.files,
                    "seconds": s.seconds,
                })
            })
            .collect();
        serde_json::json!({
            "ok": true,
            "out_dir": self.out_dir.display().to_string(),
            "manifest": self.manifest.display().to_string(),
            "stages": stages,
            "seconds": self.seconds,
        })
    }

    /// Every metric of a stage by id and name (tests, scripts).
    pub fn metric(&self, stage_id: &str, name: &str) -> Option<&serde_json::Value> {
        let s = self.stages.iter().find(|s| s.id.0 == stage_id)?;
        s.metrics.iter().find(|(k, _)| k == name).map(|(_, v)| v)
    }
}

/// Serializes pairs as a JSON object in their order (independent of serde_json's
/// `preserve_order` feature, which another crate may switch on).
struct Ordered<'a, V>(&'a [(String, V)]);

impl<V: Serialize> Serialize for Ordered<'_, V> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

#[derive(Serialize)]
struct Manifest<'a> {
    format: &'static str,
    program: ProgramInfo<'a>,
    config: ConfigInfo<'a>,
    inputs: Vec<FileRecord>,
    stages: Vec<StageManifest<'a>>,
    files: Vec<&'a FileRecord>,
    /// Everything that may differ between identical runs lives under `timing`/`seconds`.
    timing: Timing,
}

#[derive(Serialize)]
struct ProgramInfo<'a> {
    name: &'static str,
    version: &'a str,
}

#[derive(Serialize)]
struct ConfigInfo<'a> {
    file: String,
    sha256: String,
    project: &'a crate::parse::ProjectConfig,
    stages: Vec<ConfigStage<'a>>,
}

#[derive(Serialize)]
struct ConfigStage<'a> {
    id: &'a str,
    run: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    dir: Option<&'a str>,
    inputs: Ordered<'a, serde_json::Value>,
    options: OrderedStatic<'a>,
}

struct OrderedStatic<'a>(&'a [(&'static str, toml::Value)]);

impl Serialize for OrderedStatic<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

#[derive(Serialize)]
struct StageManifest<'a> {
    id: &'a str,
    run: &'static str,
    metrics: Ordered<'a, serde_json::Value>,
    files: &'a [FileRecord],
    seconds: f64,
}

#[derive(Serialize)]
struct Timing {
    threads: usize,
    seconds: f64,
}

impl serde::Serialize for crate::parse::ProjectConfig {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("name", &self.name)?;
        m.serialize_entry("units", &self.units)?;
        m.serialize_entry("output", &self.output)?;
        if let Some(d) = &self.description {
            m.serialize_entry("description", d)?;
        }
        m.end()
    }
}

fn hash_file(path: &Path) -> io::Result<(String, u64)> {
    let mut f = std::fs::File::open(path)?;
    let mut h = Sha256::new();
    let n = io::copy(&mut f, &mut h)?;
    Ok((hex(&h.finalize()), n))
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".into()
    }
}

impl ResolvedPipeline {
    /// Run every stage in order. See [`run`].
    pub fn run(&self, opts: &RunOptions) -> Result<RunReport, RunError> {
        run(self, opts)
    }
}

/// Run a resolved pipeline into its output folder (or `opts.out_dir`) and write
/// `manifest.json`. On a stage failure the run stops, that stage's files are
/// removed, and no manifest is written (a manifest from an earlier run is removed
/// at the start, so a folder never holds a manifest that does not describe it).
pub fn run(p: &ResolvedPipeline, opts: &RunOptions) -> Result<RunReport, RunError> {
    let t0 = Instant::now();
    let progress: Arc<dyn ProgressSink> = match (&opts.progress, opts.quiet) {
        (_, true) => Arc::new(NoProgress),
        (Some(p), false) => Arc::clone(p),
        (None, false) => Arc::new(StderrProgress::new()),
    };
    let threads = opts
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));

    // Inputs are hashed before the output folder exists, so an unreadable input
    // leaves nothing behind.
    let mut inputs = Vec::new();
    for f in &p.input_files {
        let (sha256, bytes) = hash_file(&f.path).map_err(|source| RunError::Input {
            name: f.name.clone(),
            source,
        })?;
        inputs.push(FileRecord {
            path: f.name.clone(),
            sha256,
            bytes,
        });
    }

    let out_dir = opts.out_dir.clone().unwrap_or_else(|| p.default_out_dir());
    let out_err = |source| RunError::OutDir {
        path: out_dir.clone(),
        source,
    };
    std::fs::create_dir_all(&out_dir).map_err(out_err)?;
    match std::fs::remove_file(out_dir.join(MANIFEST)) {
        Err(e) if e.kind() != io::ErrorKind::NotFound => return Err(out_err(e)),
        _ => {}
    }

    // Keep each artifact only until its last consumer has run.
    let mut last_use: HashMap<(usize, &'static str), usize> = HashMap::new();
    for s in &p.stages {
        for (_, w) in &s.inputs {
            if let Some(w) = w {
                let e = last_use.entry((w.stage, w.output)).or_insert(s.index);
                *e = (*e).max(s.index);
            }
        }
    }

    let total = p.stages.len();
    let mut artifacts: HashMap<(usize, &'static str), Artifact> = HashMap::new();
    let mut written: HashMap<String, StageId> = HashMap::new();
    let mut reports: Vec<StageReport> = Vec::new();
    for (pos, s) in p.stages.iter().enumerate() {
        progress.stage_start(pos, total, &s.id.0, s.name());
        let ts = Instant::now();
        let mut ctx = StageContext {
            stage: s,
            project: &p.project,
            artifacts: &artifacts,
            out_dir: &out_dir,
            earlier_files: &written,
            progress: &*progress,
            threads,
            outputs: Vec::new(),
            metrics: Vec::new(),
            files: Vec::new(),
        };
        let result = match catch_unwind(AssertUnwindSafe(|| s.stage.run(&mut ctx))) {
            Ok(r) => r,
            Err(payload) => Err(StageError::msg(format!(
                "panicked: {}",
                panic_message(&*payload)
            ))),
        };
        let result = result.and_then(|()| {
            for spec in s.stage.outputs() {
                if spec.required && !ctx.outputs.iter().any(|(n, _)| *n == spec.name) {
                    return Err(StageError::Output {
                        slot: spec.name.into(),
                        message: "was not set by the stage".into(),
                    });
                }
            }
            Ok(())
        });
        let StageContext {
            outputs,
            metrics,
            files,
            ..
        } = ctx;
        let seconds = ts.elapsed().as_secs_f64();
        progress.stage_end(pos, total, &s.id.0, seconds, result.is_ok());
        if let Err(source) = result {
            for f in &files {
                let _ = std::fs::remove_file(out_dir.join(&f.path));
            }
            return Err(RunError::Stage {
                number: pos + 1,
                total,
                id: s.id.clone(),
                name: s.name(),
                source,
            });
        }
        for (name, art) in outputs {
            if last_use.contains_key(&(s.index, name)) {
                artifacts.insert((s.index, name), art);
            }
        }
        artifacts.retain(|k, _| last_use.get(k).is_some_and(|&last| last > s.index));
        written.extend(files.iter().map(|f| (f.path.clone(), s.id.clone())));
        reports.push(StageReport {
            id: s.id.clone(),
            name: s.name(),
            metrics,
            files,
            seconds,
        });
    }
    drop(artifacts);

    let inputs_wired: Vec<Vec<(String, serde_json::Value)>> =
        p.stages.iter().map(|s| s.wiring_json()).collect();
    let seconds = t0.elapsed().as_secs_f64();
    let manifest = Manifest {
        format: "cpmesh-manifest/1",
        program: ProgramInfo {
            name: "cpmesh",
            version: &opts.program_version,
        },
        config: ConfigInfo {
            // Only the file name: the folder differs between machines and runs.
            file: Path::new(&p.file)
                .file_name()
                .map_or_else(|| p.file.clone(), |n| n.to_string_lossy().into_owned()),
            sha256: hex(&Sha256::digest(p.source.as_bytes())),
            project: &p.project,
            stages: p
                .stages
                .iter()
                .zip(&inputs_wired)
                .map(|(s, w)| ConfigStage {
                    id: &s.id.0,
                    run: s.name(),
                    dir: s.dir.as_deref(),
                    inputs: Ordered(w),
                    options: OrderedStatic(&s.options),
                })
                .collect(),
        },
        inputs,
        stages: reports
            .iter()
            .map(|r| StageManifest {
                id: &r.id.0,
                run: r.name,
                metrics: Ordered(&r.metrics),
                files: &r.files,
                seconds: r.seconds,
            })
            .collect(),
        files: reports.iter().flat_map(|r| r.files.iter()).collect(),
        timing: Timing { threads, seconds },
    };
    let manifest_path = out_dir.join(MANIFEST);
    write_atomic(&manifest_path, MANIFEST, |w| {
        serde_json::to_writer_pretty(&mut *w, &manifest).map_err(io::Error::other)?;
        w.write_all(b"\n")
    })
    .map_err(RunError::Manifest)?;

    let report = RunReport {
        out_dir,
        manifest: manifest_path,
        stages: reports,
        seconds,
    };
    if opts.json {
        let mut out = io::stdout().lock();
        let _ = writeln!(out, "{}", report.summary_json());
    }
    Ok(report)
}
