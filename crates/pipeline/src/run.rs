//! Running a resolved pipeline: stages in order, files into the output folder, manifest.

use std::collections::HashMap;
use std::io::{self, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde::Serialize;
use serde::ser::SerializeMap;
use sha2::{Digest, Sha256};

use crate::context::ResolvedStage;
use crate::context::{
    Artifact, FileRecord, Recipient, StageContext, StageError, hex, write_atomic,
};
use crate::ids::StageId;
use crate::names::{DATA_DICTIONARY, FAILED_LOG, MANIFEST};
use crate::output::{OutputError, OutputFolder};
use crate::progress::{NoProgress, ProgressSink, StderrProgress};
use crate::resolve::ResolvedPipeline;
use crate::stage_report::{SUMMARY_METRICS, StageReport, warnings_of};

/// The manifest's `format` value; it starts with [`MANIFEST_FORMAT_PREFIX`], which
/// marks a folder as made by cpmesh (checked in the output folder tests).
const MANIFEST_FORMAT: &str = "cpmesh-manifest/1";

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
    /// Replace an earlier output folder even if it holds files its manifest does not
    /// list (`--replace-foreign`); without it such a folder is refused and the files
    /// named.
    pub replace_foreign: bool,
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
            .field("replace_foreign", &self.replace_foreign)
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
    /// The output folder cannot be used (foreign, busy, unwritable) or swapped in.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A stage failed; the output folder is as it was.
    #[error("stage {number}/{total} `{id}` ({name}) failed: {source}")]
    Stage {
        /// 1-based position in the pipeline.
        number: usize,
        total: usize,
        id: StageId,
        name: &'static str,
        #[source]
        source: StageError,
        /// Where the failed run's log, manifest (`status` `failed`) and the files of
        /// the stages that ran are kept (`<output>.failed`), if they could be.
        kept: Option<PathBuf>,
    },
    #[error("writing the manifest: {0}")]
    Manifest(#[source] StageError),
    #[error("writing a data dictionary (tables.md): {0}")]
    DataDictionary(#[source] StageError),
    /// `model.glb` or `report.html` could not be made from the stages' files.
    #[error("writing the 3D report and model: {0}")]
    Deliverables(#[source] StageError),
}

impl RunError {
    /// Bad usage (exit code 2): the output folder was refused as named.
    pub fn is_refusal(&self) -> bool {
        matches!(self, RunError::Output(e) if e.is_refusal())
    }

    /// The output folder holds what it held before the run.
    pub fn output_untouched(&self) -> bool {
        !matches!(self, RunError::Output(e) if !e.output_untouched())
    }

    /// Where a failed stage's run was kept (see [`RunError::Stage`]).
    pub fn kept(&self) -> Option<&Path> {
        match self {
            RunError::Stage { kept, .. } => kept.as_deref(),
            _ => None,
        }
    }
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct RunReport {
    pub out_dir: PathBuf,
    pub manifest: PathBuf,
    pub stages: Vec<StageReport>,
    /// Files the run wrote itself after the stages (`model.glb`, `report.html`).
    pub run_files: Vec<FileRecord>,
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

    /// The console summary after a run: for every stage the [`SUMMARY_METRICS`] it
    /// reports, then every warning of every stage (its `warnings` metric).
    pub fn summary_text(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::from("summary:\n");
        for s in &self.stages {
            let items: Vec<String> = SUMMARY_METRICS
                .iter()
                .filter_map(|m| {
                    let v = s.metrics.iter().find(|(k, _)| k == m.key)?;
                    Some(format!("{} {}", m.label, m.format.show(&v.1)))
                })
                .collect();
            if !items.is_empty() {
                let _ = writeln!(out, "  {} ({}): {}", s.id, s.name, items.join(", "));
            }
        }
        let warnings = self.warnings();
        if warnings.is_empty() {
            out.push_str("  no warnings\n");
        }
        for (id, w) in warnings {
            let _ = writeln!(out, "  warning: {id}: {w}");
        }
        let deliverables = self.deliverables();
        if !deliverables.is_empty() {
            out.push_str("files:\n");
        }
        for (r, list) in deliverables {
            let _ = writeln!(out, "  {}: {}", r.label(), list.join(", "));
        }
        out
    }

    /// The deliverables per recipient, in [`Recipient::ALL`] order and stage order
    /// within: a named file, or a named folder as `folder/ (n files)`; files of a
    /// kind with a fixed recipient ([`Recipient::by_extension`]) are added.
    pub fn deliverables(&self) -> Vec<(Recipient, Vec<String>)> {
        deliverables_of(&self.stages, &self.run_files)
    }

    /// Every warning of the run: (stage id, message), in stage order.
    pub fn warnings(&self) -> Vec<(&StageId, String)> {
        warnings_of(&self.stages)
    }

    /// Every metric of a stage by id and name (tests, scripts).
    pub fn metric(&self, stage_id: &str, name: &str) -> Option<&serde_json::Value> {
        let s = self.stages.iter().find(|s| s.id.0 == stage_id)?;
        s.metrics.iter().find(|(k, _)| k == name).map(|(_, v)| v)
    }
}

/// See [`RunReport::deliverables`]; `run_files` are those the run wrote after the
/// stages, sorted to their recipients by extension.
fn deliverables_of(
    stages: &[StageReport],
    run_files: &[FileRecord],
) -> Vec<(Recipient, Vec<String>)> {
    let all: Vec<&str> = stages
        .iter()
        .flat_map(|s| s.files.iter())
        .chain(run_files)
        .map(|f| f.path.as_str())
        .collect();
    Recipient::ALL
        .iter()
        .map(|&r| {
            let mut list: Vec<String> = Vec::new();
            let mut named: Vec<&str> = Vec::new();
            for s in stages {
                for (_, path) in s.deliveries.iter().filter(|(to, _)| *to == r) {
                    named.push(path);
                    let entry = if path.ends_with('/') {
                        let n = all.iter().filter(|f| f.starts_with(path.as_str())).count();
                        format!("{path} ({n} files)")
                    } else {
                        path.clone()
                    };
                    if all.iter().any(|f| f.starts_with(path.as_str())) && !list.contains(&entry) {
                        list.push(entry);
                    }
                }
            }
            for f in &all {
                let covered = named.iter().any(|n| f.starts_with(n));
                if !covered && Recipient::by_extension(f) == Some(r) {
                    list.push((*f).to_string());
                }
            }
            (r, list)
        })
        .filter(|(_, l)| !l.is_empty())
        .collect()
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
    /// `complete`, or `failed` for the manifest kept in `<output>.failed`.
    status: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    program: ProgramInfo<'a>,
    config: ConfigInfo<'a>,
    inputs: Vec<FileRecord>,
    stages: Vec<StageManifest<'a>>,
    files: Vec<&'a FileRecord>,
    /// Per recipient the files meant for them (see [`RunReport::deliverables`]).
    deliverables: Vec<Deliverables>,
    /// Everything that may differ between identical runs lives under `timing`/`seconds`.
    timing: Timing,
}

#[derive(Serialize)]
struct Deliverables {
    #[serde(rename = "for")]
    recipient: Recipient,
    files: Vec<String>,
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
        if let Some(r) = &self.revision {
            m.serialize_entry("revision", r)?;
        }
        if let Some(d) = self.issue_date() {
            m.serialize_entry("date", &d)?;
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
/// `manifest.json`.
///
/// The stages write into a staging folder beside the output folder, which replaces
/// the output folder only when every stage and the manifest succeeded (see
/// [`OutputError`] for the lock and the folders that are refused). On any failure
/// the output folder is left exactly as it was.
pub fn run(p: &ResolvedPipeline, opts: &RunOptions) -> Result<RunReport, RunError> {
    let t0 = Instant::now();
    let progress = progress_sink(opts);
    let threads = opts
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    // Inputs are hashed before anything is created, so an unreadable input leaves
    // nothing behind.
    let inputs = hash_inputs(p)?;
    let out_dir = opts.out_dir.clone().unwrap_or_else(|| p.default_out_dir());
    let origin = match &opts.out_dir {
        Some(_) => "--out".to_string(),
        None => p.output_origin(),
    };
    let folder = OutputFolder::open(&out_dir, &origin, opts.replace_foreign)?;
    let log = RunLog::new(progress);
    let reports = match run_stages(p, folder.staging(), &log, threads) {
        Ok(reports) => reports,
        Err(mut failed) => {
            let kept = keep_failed_run(p, opts, inputs, &failed, threads, t0, &log, folder);
            if let RunError::Stage { kept: k, .. } = &mut failed.error {
                *k = kept;
            }
            return Err(failed.error);
        }
    };
    let deliverables =
        crate::deliverables::write(p, &reports, folder.staging(), &opts.program_version)
            .map_err(RunError::Deliverables)?;
    let seconds = t0.elapsed().as_secs_f64();
    write_manifest(
        p,
        opts,
        inputs,
        &reports,
        &deliverables,
        None,
        threads,
        seconds,
        folder.staging(),
    )?;
    folder.commit()?;

    let report = RunReport {
        manifest: out_dir.join(MANIFEST),
        out_dir,
        stages: reports,
        run_files: deliverables,
        seconds,
    };
    if opts.json {
        let mut out = io::stdout().lock();
        let _ = writeln!(out, "{}", report.summary_json());
    }
    Ok(report)
}

/// What a run into `out_dir` (default: the config's output folder) would refuse about
/// the output folder, found without changing anything: `cpmesh check` finds what
/// `cpmesh run` would.
pub fn check_output(
    p: &ResolvedPipeline,
    out_dir: Option<&Path>,
    replace_foreign: bool,
) -> Result<(), RunError> {
    let (dir, origin) = match out_dir {
        Some(d) => (d.to_path_buf(), "--out".to_string()),
        None => (p.default_out_dir(), p.output_origin()),
    };
    Ok(crate::output::check_output_folder(
        &dir,
        &origin,
        replace_foreign,
    )?)
}

/// The progress display `opts` asks for.
fn progress_sink(opts: &RunOptions) -> Arc<dyn ProgressSink> {
    match (&opts.progress, opts.quiet) {
        (_, true) => Arc::new(NoProgress),
        (Some(p), false) => Arc::clone(p),
        (None, false) => Arc::new(StderrProgress::new()),
    }
}

/// Hash every input file named by an option, for the manifest.
fn hash_inputs(p: &ResolvedPipeline) -> Result<Vec<FileRecord>, RunError> {
    p.input_files
        .iter()
        .map(|f| {
            let (sha256, bytes) = hash_file(&f.path).map_err(|source| RunError::Input {
                name: f.name.clone(),
                source,
            })?;
            Ok(FileRecord {
                path: f.name.clone(),
                sha256,
                bytes,
            })
        })
        .collect()
}

/// For each artifact (stage index, output name), the last stage that reads it, so
/// that it is dropped as soon as no later stage needs it.
fn last_uses(p: &ResolvedPipeline) -> HashMap<(usize, &'static str), usize> {
    let mut last_use = HashMap::new();
    for s in &p.stages {
        for w in s.inputs.iter().filter_map(|(_, w)| w.as_ref()) {
            let e = last_use.entry((w.stage, w.output)).or_insert(s.index);
            *e = (*e).max(s.index);
        }
    }
    last_use
}

/// The stages that finished, the one that failed (with the files it wrote), and why.
struct StagesFailed {
    done: Vec<StageReport>,
    failed: StageReport,
    error: RunError,
}

/// Run the stages in order, writing into `dir`; stops at the first failure.
fn run_stages(
    p: &ResolvedPipeline,
    dir: &Path,
    progress: &dyn ProgressSink,
    threads: usize,
) -> Result<Vec<StageReport>, StagesFailed> {
    let last_use = last_uses(p);
    let total = p.stages.len();
    let mut artifacts: HashMap<(usize, &'static str), Artifact> = HashMap::new();
    let mut written: HashMap<String, StageId> = HashMap::new();
    let mut reports: Vec<StageReport> = Vec::new();
    // (index into `reports`, documented file, its entry), in writing order.
    let mut docs: Vec<(usize, String, String)> = Vec::new();
    for (pos, s) in p.stages.iter().enumerate() {
        progress.stage_start(pos, total, &s.id.0, s.name());
        let ts = Instant::now();
        let mut ctx = StageContext {
            stage: s,
            stages: &p.stages,
            project: &p.project,
            artifacts: &artifacts,
            out_dir: dir,
            earlier_files: &written,
            earlier_warnings: warnings_of(&reports)
                .into_iter()
                .map(|(id, w)| (id.clone(), w))
                .collect(),
            progress,
            threads,
            outputs: Vec::new(),
            metrics: Vec::new(),
            files: Vec::new(),
            docs: Vec::new(),
            deliveries: Vec::new(),
        };
        let result = run_one_stage(s, &mut ctx);
        let StageContext {
            outputs,
            metrics,
            files,
            docs: stage_docs,
            deliveries,
            ..
        } = ctx;
        let seconds = ts.elapsed().as_secs_f64();
        progress.stage_end(pos, total, &s.id.0, seconds, result.is_ok());
        if let Err(source) = result {
            return Err(StagesFailed {
                done: reports,
                failed: StageReport {
                    id: s.id.clone(),
                    name: s.name(),
                    metrics,
                    files,
                    deliveries,
                    seconds,
                },
                error: RunError::Stage {
                    number: pos + 1,
                    total,
                    id: s.id.clone(),
                    name: s.name(),
                    source,
                    kept: None,
                },
            });
        }
        for (name, art) in outputs {
            if last_use.contains_key(&(s.index, name)) {
                artifacts.insert((s.index, name), art);
            }
        }
        artifacts.retain(|k, _| last_use.get(k).is_some_and(|&last| last > s.index));
        written.extend(files.iter().map(|f| (f.path.clone(), s.id.clone())));
        docs.extend(
            stage_docs
                .into_iter()
                .map(|(path, doc)| (reports.len(), path, doc)),
        );
        reports.push(StageReport {
            id: s.id.clone(),
            name: s.name(),
            metrics,
            files,
            deliveries,
            seconds,
        });
    }
    if let Err(error) = write_data_dictionaries(dir, &docs, &mut reports) {
        // Every stage ran, but the folder's tables.md could not be written: the run
        // fails as the last stage's, which documented those tables.
        if let Some(failed) = reports.pop() {
            return Err(StagesFailed {
                done: reports,
                failed,
                error,
            });
        }
    }
    Ok(reports)
}

/// `tables.md` in every folder with a documented file: a heading, the CSV
/// conventions, then the entries in writing order. Each file is recorded as
/// written by the last stage that documented a table in its folder.
fn write_data_dictionaries(
    dir: &Path,
    docs: &[(usize, String, String)],
    reports: &mut [StageReport],
) -> Result<(), RunError> {
    let mut folders: Vec<(String, usize, String)> = Vec::new();
    for (stage, path, doc) in docs {
        let folder = path.rsplit_once('/').map_or("", |(d, _)| d).to_string();
        let entry = match folders.iter_mut().find(|(f, _, _)| *f == folder) {
            Some(e) => e,
            None => {
                folders.push((
                    folder.clone(),
                    *stage,
                    "# Tables in this folder\n\n\
                     Every `.csv` file here is plain RFC 4180 CSV in UTF-8: the header row on the \
                     first line, one record per line (CRLF), fields separated by commas and \
                     double-quoted where they hold a comma or a quote; an empty field is a value \
                     that does not apply. Numbers use a point as decimal separator; units are in \
                     the column names (`_mm`, `_m2`, `_deg`). This file is written by the same \
                     column definitions that write the header rows.\n\n"
                        .to_string(),
                ));
                folders.last_mut().expect("just pushed")
            }
        };
        entry.1 = *stage;
        entry.2.push_str(doc.trim_end());
        entry.2.push_str("\n\n");
    }
    for (folder, stage, text) in folders {
        let rel = if folder.is_empty() {
            DATA_DICTIONARY.to_string()
        } else {
            format!("{folder}/{DATA_DICTIONARY}")
        };
        let s = &mut reports[stage];
        let rec = write_atomic(dir, &rel, |w| {
            w.write_all(text.trim_end().as_bytes())?;
            w.write_all(b"\n")
        })
        .map_err(RunError::DataDictionary)?;
        s.files.push(rec);
    }
    Ok(())
}

/// One stage's `run`, a panic turned into an error, and its required outputs checked.
fn run_one_stage(s: &ResolvedStage, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
    match catch_unwind(AssertUnwindSafe(|| s.stage.run(ctx))) {
        Ok(r) => r?,
        Err(payload) => {
            return Err(StageError::msg(format!(
                "panicked: {}",
                panic_message(&*payload)
            )));
        }
    }
    for spec in s.stage.outputs() {
        if spec.required && !ctx.outputs.iter().any(|(n, _)| *n == spec.name) {
            return Err(StageError::Output {
                slot: spec.name.into(),
                message: "was not set by the stage".into(),
            });
        }
    }
    Ok(())
}

/// Write `manifest.json` into `dir`: the resolved config, inputs, every stage's
/// metrics and files.
fn write_manifest(
    p: &ResolvedPipeline,
    opts: &RunOptions,
    inputs: Vec<FileRecord>,
    reports: &[StageReport],
    extra_files: &[FileRecord],
    error: Option<String>,
    threads: usize,
    seconds: f64,
    dir: &Path,
) -> Result<(), RunError> {
    let inputs_wired: Vec<Vec<(String, serde_json::Value)>> =
        p.stages.iter().map(|s| s.wiring_json()).collect();
    let manifest = Manifest {
        format: MANIFEST_FORMAT,
        status: if error.is_some() {
            "failed"
        } else {
            "complete"
        },
        error,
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
        files: reports
            .iter()
            .flat_map(|r| r.files.iter())
            .chain(extra_files)
            .collect(),
        deliverables: deliverables_of(reports, extra_files)
            .into_iter()
            .map(|(recipient, files)| Deliverables { recipient, files })
            .collect(),
        timing: Timing { threads, seconds },
    };
    write_atomic(dir, MANIFEST, |w| {
        serde_json::to_writer_pretty(&mut *w, &manifest).map_err(io::Error::other)?;
        w.write_all(b"\n")
    })
    .map(|_| ())
    .map_err(RunError::Manifest)
}

/// Write the failed run's log and manifest into its staging folder and keep that as
/// `<output>.failed`; where it was kept, or `None` (then nothing is kept).
#[allow(clippy::too_many_arguments)]
fn keep_failed_run(
    p: &ResolvedPipeline,
    opts: &RunOptions,
    inputs: Vec<FileRecord>,
    failed: &StagesFailed,
    threads: usize,
    t0: Instant,
    log: &RunLog,
    folder: OutputFolder,
) -> Option<PathBuf> {
    let error = failed.error.to_string();
    log.line(format!("error: {error}"));
    let kept_at = folder.failed_path().to_path_buf();
    log.line(format!(
        "kept in `{}`: this log, {MANIFEST} (status failed) and the files of the stages that ran",
        kept_at.display()
    ));
    let text = log.text();
    let log_record = write_atomic(folder.staging(), FAILED_LOG, |w| {
        w.write_all(text.as_bytes())
    })
    .ok()?;
    let mut stages = failed.done.clone();
    stages.push(failed.failed.clone());
    write_manifest(
        p,
        opts,
        inputs,
        &stages,
        &[log_record],
        Some(error),
        threads,
        t0.elapsed().as_secs_f64(),
        folder.staging(),
    )
    .ok()?;
    folder.keep_failed()
}

/// Passes progress on and keeps a plain log of it for a failed run's `run.log`:
/// stage starts and ends, every warning, other progress at most every second.
struct RunLog {
    inner: Arc<dyn ProgressSink>,
    t0: Instant,
    lines: Mutex<(Vec<String>, Option<Instant>)>,
}

impl RunLog {
    fn new(inner: Arc<dyn ProgressSink>) -> Self {
        RunLog {
            inner,
            t0: Instant::now(),
            lines: Mutex::new((Vec::new(), None)),
        }
    }

    fn line(&self, text: String) {
        let at = self.t0.elapsed().as_secs_f64();
        if let Ok(mut l) = self.lines.lock() {
            l.0.push(format!("{at:9.3} s  {text}"));
        }
    }

    fn text(&self) -> String {
        let l = self.lines.lock().map(|l| l.0.clone()).unwrap_or_default();
        let mut t = l.join("\n");
        t.push('\n');
        t
    }
}

impl ProgressSink for RunLog {
    fn stage_start(&self, index: usize, total: usize, id: &str, name: &str) {
        self.line(format!("[{}/{total}] {name} ({id}) started", index + 1));
        self.inner.stage_start(index, total, id, name);
    }
    fn stage_progress(&self, index: usize, done: u64, total: u64, message: &str) {
        let now = Instant::now();
        let due = message.starts_with("warning:")
            || self.lines.lock().is_ok_and(|mut l| {
                let due =
                    l.1.is_none_or(|t| now.duration_since(t) >= Duration::from_secs(1));
                if due {
                    l.1 = Some(now);
                }
                due
            });
        if due {
            self.line(format!("[{}]   {done}/{total} {message}", index + 1));
        }
        self.inner.stage_progress(index, done, total, message);
    }
    fn stage_end(&self, index: usize, total: usize, id: &str, seconds: f64, ok: bool) {
        let what = if ok { "done" } else { "FAILED" };
        self.line(format!(
            "[{}/{total}] {id} {what} in {seconds:.3} s",
            index + 1
        ));
        self.inner.stage_end(index, total, id, seconds, ok);
    }
}
