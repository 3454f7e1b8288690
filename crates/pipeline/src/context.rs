//! The [`Stage`] trait, a stage as resolve placed it in a pipeline ([`ResolvedStage`]),
//! and what it sees while it runs ([`StageContext`]: options, inputs, outputs, metrics,
//! files, progress). One module, because each of the three names the others.

use std::any::Any;
use std::collections::HashMap;
use std::fmt;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Serialize;
use serde::de::DeserializeOwned;
use sha2::{Digest, Sha256};

use crate::ids::{OutputRef, StageId};
use crate::parse::ProjectConfig;
use crate::progress::ProgressSink;
use crate::spec::{ArtifactKind, OptionIssue, OptionSpec, SlotSpec};

/// Why a stage failed. The run names the stage; this says what went wrong in it.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    /// The options did not deserialize into the stage's options struct.
    #[error("options: {0}")]
    Options(String),
    #[error("input `{slot}`: {message}")]
    Input { slot: String, message: String },
    #[error("output `{slot}`: {message}")]
    Output { slot: String, message: String },
    #[error("file `{path}`: {message}")]
    File { path: String, message: String },
    #[error("writing `{path}`: {source}")]
    Write {
        path: String,
        #[source]
        source: io::Error,
    },
    #[error("{0}")]
    Message(String),
    /// Any error from the stage's own code (solver, exporter, ...).
    #[error(transparent)]
    Other(Box<dyn std::error::Error + Send + Sync>),
}

impl StageError {
    pub fn msg(message: impl Into<String>) -> Self {
        StageError::Message(message.into())
    }
    pub fn other(e: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        StageError::Other(e.into())
    }
}

/// A value passed between stages, with the kind resolve checked and the Rust type
/// that `input::<T>` checks.
#[derive(Clone)]
pub(crate) struct Artifact {
    pub kind: ArtifactKind,
    pub type_name: &'static str,
    pub value: Arc<dyn Any + Send + Sync>,
}

/// The metric holding a stage's warnings (a list of strings; see [`StageContext::warn`]).
pub const WARNINGS: &str = "warnings";

/// A file written by a stage, as recorded in the manifest.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct FileRecord {
    /// Relative to the output folder, `/`-separated.
    pub path: String,
    /// Hex SHA-256 of the content.
    pub sha256: String,
    pub bytes: u64,
}

/// Who a file of the run is for: the console summary and the manifest's
/// `deliverables` list the files by recipient (see [`StageContext::deliver`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Recipient {
    /// The CNC shop / workshop: cut sheets, cut lists, the bill of materials.
    Workshop,
    /// The architect or client: 3D models and reports to review.
    Architect,
    /// The structural engineer: node and beam tables, node type drawings.
    Engineer,
}

impl Recipient {
    /// Every recipient, in the order the summary lists them.
    pub const ALL: [Recipient; 3] = [
        Recipient::Workshop,
        Recipient::Architect,
        Recipient::Engineer,
    ];

    /// How the console summary names it.
    pub fn label(self) -> &'static str {
        match self {
            Recipient::Workshop => "for the CNC shop (cutting, ordering)",
            Recipient::Architect => "for the architect (3D review)",
            Recipient::Engineer => "for the structural engineer",
        }
    }

    /// The recipient of a file no stage named one for, by its kind: `.html` reports
    /// and `.glb` models are for the architect.
    pub fn by_extension(path: &str) -> Option<Recipient> {
        (path.ends_with(".html") || path.ends_with(".glb")).then_some(Recipient::Architect)
    }
}

/// The stage's view of the running pipeline. Everything a stage produces goes
/// through here so the engine can record it, hash it and clean it up on failure.
pub struct StageContext<'a> {
    pub(crate) stage: &'a ResolvedStage,
    /// Every stage of the run, in run order (for [`StageContext::earlier_stages_given`]).
    pub(crate) stages: &'a [ResolvedStage],
    pub(crate) project: &'a ProjectConfig,
    pub(crate) artifacts: &'a HashMap<(usize, &'static str), Artifact>,
    pub(crate) out_dir: &'a Path,
    /// Files written by earlier stages of this run (a name may be written once).
    pub(crate) earlier_files: &'a HashMap<String, StageId>,
    /// The warnings of the stages of this run that finished before this one (from
    /// their reports; kept as plain pairs so that this module does not depend on
    /// `stage_report`, which depends on it).
    pub(crate) earlier_warnings: Vec<(StageId, String)>,
    pub(crate) progress: &'a dyn ProgressSink,
    pub(crate) threads: usize,
    pub(crate) outputs: Vec<(&'static str, Artifact)>,
    pub(crate) metrics: Vec<(String, serde_json::Value)>,
    pub(crate) files: Vec<FileRecord>,
    /// Markdown entries for the data dictionaries (see [`StageContext::write_documented`]):
    /// (path of the documented file, entry).
    pub(crate) docs: Vec<(String, String)>,
    /// Files or folders (ending in `/`) handed to a recipient, output-folder paths.
    pub(crate) deliveries: Vec<(Recipient, String)>,
}

impl StageContext<'_> {
    /// This stage's id in the pipeline (`cp`).
    pub fn id(&self) -> &StageId {
        &self.stage.id
    }

    /// Project length units (`mm`, ...), for column names and file headers.
    pub fn units(&self) -> &str {
        &self.project.units
    }

    /// The model unit.
    pub fn unit(&self) -> cpmesh_units::Units {
        self.project.unit()
    }

    /// The unit DXF and PDF drawings are written in (`[project] export_units`,
    /// default mm); draw at `unit().factor_to(export_unit())` drawing units per model unit.
    pub fn export_unit(&self) -> cpmesh_units::Units {
        self.project.export_unit()
    }

    /// Where option `name` was written in the config (`file:line:col`), or where the
    /// stage is when the option took its default: for run-time errors about a value.
    pub fn option_location(&self, name: &str) -> String {
        self.stage
            .option_locations
            .iter()
            .find(|(n, _)| *n == name)
            .map_or_else(|| self.stage.location.clone(), |(_, l)| l.clone())
    }

    pub fn project_name(&self) -> &str {
        &self.project.name
    }

    /// The stage's `dir` (the folder its files go to inside the output folder), if set.
    pub fn dir(&self) -> Option<&str> {
        self.stage.dir.as_deref()
    }

    /// `[project] revision`, for title blocks.
    pub fn revision(&self) -> Option<&str> {
        self.project.revision.as_deref()
    }

    /// The drawings' issue date (see [`ProjectConfig::issue_date`]).
    pub fn issue_date(&self) -> Option<String> {
        self.project.issue_date()
    }

    /// Threads the run was asked to use (the caller sets up the thread pool).
    /// Results must not depend on it.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// The options, type-checked with defaults filled in, deserialized into the
    /// stage's own struct (use `#[serde(deny_unknown_fields)]` so the struct and the
    /// [`OptionSpec`](crate::OptionSpec) list cannot drift apart unnoticed). Path
    /// options arrive resolved against the config file's folder.
    pub fn options<T: DeserializeOwned>(&self) -> Result<T, StageError> {
        toml::Value::Table(self.stage.run_options.clone())
            .try_into()
            .map_err(|e: toml::de::Error| StageError::Options(e.message().to_string()))
    }

    /// One option's value (after defaults; `None` only for unset optional options).
    pub fn option(&self, name: &str) -> Option<&toml::Value> {
        self.stage.run_options.get(name)
    }

    /// The artifact wired to input `slot`, which must hold a `T`.
    pub fn input<T: Any + Send + Sync>(&self, slot: &str) -> Result<Arc<T>, StageError> {
        self.input_opt(slot)?.ok_or_else(|| StageError::Input {
            slot: slot.into(),
            message: "not connected (no earlier stage produced it)".into(),
        })
    }

    /// Every artifact wired to list slot `slot` ([`SlotSpec::many`](crate::SlotSpec)),
    /// in config order; each must hold a `T`. Empty when nothing is wired.
    pub fn inputs<T: Any + Send + Sync>(&self, slot: &str) -> Result<Vec<Arc<T>>, StageError> {
        let wires: Vec<&OutputRef> = self
            .stage
            .inputs
            .iter()
            .filter(|(s, _)| *s == slot)
            .filter_map(|(_, w)| w.as_ref())
            .collect();
        if !self.stage.inputs.iter().any(|(s, _)| *s == slot) {
            return Err(StageError::Input {
                slot: slot.into(),
                message: format!("`{}` declares no such input", self.stage.stage.name()),
            });
        }
        wires.into_iter().map(|w| self.artifact(slot, w)).collect()
    }

    fn artifact<T: Any + Send + Sync>(
        &self,
        slot: &str,
        wire: &OutputRef,
    ) -> Result<Arc<T>, StageError> {
        let err = |message: String| StageError::Input {
            slot: slot.into(),
            message,
        };
        let Some(art) = self.artifacts.get(&(wire.stage, wire.output)) else {
            return Err(err(format!("`{wire}` was not produced")));
        };
        Arc::clone(&art.value).downcast::<T>().map_err(|_| {
            err(format!(
                "`{wire}` ({}) holds a `{}`, not the requested `{}`",
                art.kind,
                art.type_name,
                std::any::type_name::<T>()
            ))
        })
    }

    /// For each artifact wired to input `slot` (in the order [`inputs`](Self::inputs)
    /// and [`input_opt`](Self::input_opt) give them), the earlier stages of this run
    /// that were given the same artifact as one of their inputs, in run order. For
    /// what is done once per job: the first cut-sheet PDF given the key plan prints
    /// it, a later one says where it is.
    pub fn earlier_stages_given(&self, slot: &str) -> Vec<Vec<&ResolvedStage>> {
        let earlier = &self.stages[..self.stage.index.min(self.stages.len())];
        self.stage
            .inputs
            .iter()
            .filter(|(s, _)| *s == slot)
            .filter_map(|(_, w)| w.as_ref())
            .map(|w| {
                earlier
                    .iter()
                    .filter(|e| {
                        e.inputs.iter().any(|(_, x)| {
                            x.as_ref()
                                .is_some_and(|x| x.stage == w.stage && x.output == w.output)
                        })
                    })
                    .collect()
            })
            .collect()
    }

    /// Like [`input`](Self::input) for optional slots: `Ok(None)` when not wired.
    pub fn input_opt<T: Any + Send + Sync>(
        &self,
        slot: &str,
    ) -> Result<Option<Arc<T>>, StageError> {
        let err = |message: String| StageError::Input {
            slot: slot.into(),
            message,
        };
        let Some((_, wire)) = self.stage.inputs.iter().find(|(s, _)| *s == slot) else {
            return Err(err(format!(
                "`{}` declares no such input",
                self.stage.stage.name()
            )));
        };
        let Some(wire) = wire else { return Ok(None) };
        self.artifact(slot, wire).map(Some)
    }

    /// Set output `slot` (declared in [`Stage::outputs`](crate::Stage::outputs)).
    pub fn output<T: Any + Send + Sync>(&mut self, slot: &str, value: T) -> Result<(), StageError> {
        self.output_arc(slot, Arc::new(value))
    }

    /// Set an output from a shared value (e.g. pass an input through unchanged).
    pub fn output_arc<T: Any + Send + Sync>(
        &mut self,
        slot: &str,
        value: Arc<T>,
    ) -> Result<(), StageError> {
        let Some(spec) = self.stage.stage.outputs().iter().find(|s| s.name == slot) else {
            return Err(StageError::Output {
                slot: slot.into(),
                message: format!("`{}` declares no such output", self.stage.stage.name()),
            });
        };
        let art = Artifact {
            kind: spec.kind,
            type_name: std::any::type_name::<T>(),
            value: value as Arc<dyn Any + Send + Sync>,
        };
        match self.outputs.iter_mut().find(|(s, _)| *s == spec.name) {
            Some(existing) => existing.1 = art,
            None => self.outputs.push((spec.name, art)),
        }
        Ok(())
    }

    /// Record a metric for the manifest (a number, string, array, or any
    /// serializable value). Setting a name again replaces the value in place.
    pub fn metric(&mut self, name: &str, value: impl Serialize) {
        let v = serde_json::to_value(value)
            .unwrap_or_else(|e| serde_json::Value::String(format!("<unserializable: {e}>")));
        match self.metrics.iter_mut().find(|(k, _)| k == name) {
            Some(m) => m.1 = v,
            None => self.metrics.push((name.to_string(), v)),
        }
    }

    /// Record a warning: appended to the stage's `warnings` metric (a list of
    /// strings), which the console summary after a run prints in full.
    pub fn warn(&mut self, message: impl Into<String>) {
        let w = serde_json::Value::String(message.into());
        match self.metrics.iter_mut().find(|(k, _)| k == WARNINGS) {
            Some((_, serde_json::Value::Array(list))) => list.push(w),
            Some(m) => m.1 = serde_json::Value::Array(vec![w]),
            None => self
                .metrics
                .push((WARNINGS.to_string(), serde_json::Value::Array(vec![w]))),
        }
    }

    /// The warnings of the stages that ran before this one: (stage id, message), in
    /// stage order (a stage that writes a summary for people, the cut-sheet PDF, lists
    /// them with its own).
    pub fn earlier_warnings(&self) -> Vec<(&StageId, String)> {
        self.earlier_warnings
            .iter()
            .map(|(id, w)| (id, w.clone()))
            .collect()
    }

    /// A line for the console that is not throttled like progress (what a stage found
    /// that the user should see before the run goes on, e.g. the input's size).
    pub fn note(&self, message: &str) {
        self.progress
            .stage_progress(self.stage.index, 0, 0, &format!("note: {message}"));
    }

    /// Report progress within the stage (shown on a terminal, throttled otherwise).
    pub fn progress(&self, done: u64, total: u64, message: &str) {
        self.progress
            .stage_progress(self.stage.index, done, total, message);
    }

    /// Write `rel` (a relative path, `/`-separated, inside the output folder, or
    /// inside the stage's `dir` when the config sets one) whole or not at all: `write` fills a temporary file that is renamed into place
    /// only when it returns `Ok`. The content is hashed for the manifest.
    pub fn write_file(
        &mut self,
        rel: &str,
        write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
    ) -> Result<(), StageError> {
        self.check_declared(rel)?;
        let rel = match &self.stage.dir {
            Some(d) => format!("{d}/{rel}"),
            None => rel.to_string(),
        };
        self.check_file_name(&rel)?;
        let rec = write_atomic(self.out_dir, &rel, write)?;
        self.files.push(rec);
        Ok(())
    }

    /// [`write_file`](Self::write_file) for a table, with `doc`, its Markdown entry
    /// (a `## <file name>` section), for the data dictionary of the folder it is in:
    /// after the last stage the run writes `tables.md` in every folder with a
    /// documented file, the entries in the order they were written.
    pub fn write_documented(
        &mut self,
        rel: &str,
        doc: String,
        write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
    ) -> Result<(), StageError> {
        self.write_file(rel, write)?;
        let path = self
            .files
            .last()
            .map(|f| f.path.clone())
            .unwrap_or_default();
        self.docs.push((path, doc));
        Ok(())
    }

    /// Name `rel` (a file this stage wrote, or a folder of them ending in `/`,
    /// relative to the stage's `dir` like [`write_file`](Self::write_file)) as a
    /// deliverable for `to`, listed so in the console summary and the manifest.
    pub fn deliver(&mut self, to: Recipient, rel: &str) {
        let rel = match &self.stage.dir {
            Some(d) => format!("{d}/{rel}"),
            None => rel.to_string(),
        };
        self.deliveries.push((to, rel));
    }

    /// [`write_file`](Self::write_file) for content already in memory.
    pub fn write_bytes(&mut self, rel: &str, bytes: &[u8]) -> Result<(), StageError> {
        self.write_file(rel, |w| w.write_all(bytes))
    }

    /// A stage that declares its files ([`Stage::files`]) writes only those.
    fn check_declared(&self, rel: &str) -> Result<(), StageError> {
        let declared = self.stage.stage.files(&self.stage.run_options);
        if declared.is_empty() || crate::names::declared_entry(&declared, rel).is_some() {
            return Ok(());
        }
        Err(StageError::File {
            path: rel.into(),
            message: format!(
                "is not among the files stage `{}` declares ({}); add it to its `Stage::files`",
                self.stage.name(),
                declared.join(", ")
            ),
        })
    }

    fn check_file_name(&self, rel: &str) -> Result<(), StageError> {
        let bad = |message: &str| StageError::File {
            path: rel.into(),
            message: message.into(),
        };
        crate::names::check_relative_path(rel).map_err(|why| bad(&why))?;
        if let Some(by) = self.earlier_files.get(rel) {
            return Err(bad(&format!(
                "was already written by stage `{by}`; set `dir = \"...\"` on one of the two stages"
            )));
        }
        if self.files.iter().any(|f| f.path == rel) {
            return Err(bad("was already written by this stage"));
        }
        Ok(())
    }
}

struct HashingWriter<W> {
    inner: W,
    hasher: Sha256,
    bytes: u64,
}

impl<W: Write> Write for HashingWriter<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// Create the folders of `rel` below `root` (`root` itself must exist: a staging
/// folder removed by an interrupted run is never created again by a late write);
/// returns the folder the file goes in.
fn create_folders_below(root: &Path, rel: &str) -> io::Result<PathBuf> {
    let mut dir = root.to_path_buf();
    let parts: Vec<&str> = rel.split('/').collect();
    for part in &parts[..parts.len().saturating_sub(1)] {
        dir.push(part);
        match std::fs::create_dir(&dir) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists && dir.is_dir() => {}
            Err(e) => return Err(e),
        }
    }
    Ok(dir)
}

pub(crate) fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        let _ = write!(s, "{b:02x}");
    }
    s
}

pub(crate) fn write_atomic(
    root: &Path,
    rel: &str,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<FileRecord, StageError> {
    let werr = |source: io::Error| StageError::Write {
        path: rel.into(),
        source,
    };
    let target = root.join(rel);
    let dir = create_folders_below(root, rel).map_err(werr)?;
    let file_name = target
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    // Created exclusively (never through a planted link) and removed on error or
    // panic when it drops; renamed over the target when complete.
    let tmp = tempfile::Builder::new()
        .prefix(&format!(".{file_name}."))
        .suffix(".tmp")
        .tempfile_in(&dir)
        .map_err(werr)?;
    let (file, tmp_path) = tmp.into_parts();
    let mut w = HashingWriter {
        inner: BufWriter::new(file),
        hasher: Sha256::new(),
        bytes: 0,
    };
    write(&mut w).map_err(werr)?;
    w.flush().map_err(werr)?;
    let HashingWriter {
        inner,
        hasher,
        bytes,
    } = w;
    let file = inner.into_inner().map_err(|e| werr(e.into_error()))?;
    drop(file);
    tmp_path.persist(&target).map_err(|e| werr(e.error))?;
    Ok(FileRecord {
        path: rel.to_string(),
        sha256: hex(&hasher.finalize()),
        bytes,
    })
}

/// A named unit of a pipeline. Implement this in a plugin crate and add it to the
/// registry from the plugin's `pub fn register(r: &mut Registry)`.
///
/// Everything except `run` is a static description: resolve validates configs
/// against it and `cpmesh stages` prints it, so docs and checks never disagree.
pub trait Stage: Send + Sync {
    /// Registered name, `group.verb` style: `"cp.optimize"`.
    fn name(&self) -> &'static str;
    /// One-line documentation.
    fn summary(&self) -> &'static str;
    /// The options, in the order they are documented and written to the manifest.
    fn options(&self) -> &'static [OptionSpec];
    fn inputs(&self) -> &'static [SlotSpec];
    fn outputs(&self) -> &'static [SlotSpec];
    /// What the stage writes inside its `dir` with these (resolved) options: the first
    /// part of every path it gives `ctx.write_file`, a file (`"cp_mesh.obj"`) or a
    /// folder (`"sheets/"`, trailing `/`). `cpmesh check` finds from them, before any
    /// stage runs, a `dir` or a file that clashes with another stage's; a write
    /// outside them fails the stage (so the list cannot go stale unnoticed). Empty:
    /// not declared, nothing checked.
    fn files(&self, options: &toml::Table) -> Vec<&'static str> {
        let _ = options;
        Vec::new()
    }
    /// Cross-option checks at resolve time (e.g. `min < max`), run after every option
    /// has been type-checked and defaults are filled in. Report every problem found.
    fn validate(&self, options: &toml::Table) -> Vec<OptionIssue> {
        let _ = options;
        Vec::new()
    }
    /// Do the work: read options and inputs from `ctx`, set every required output,
    /// write files through `ctx.write_file`.
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError>;
}

/// A stage with everything checked: options complete (defaults filled in), inputs wired.
#[derive(Clone)]
pub struct ResolvedStage {
    pub(crate) index: usize,
    pub(crate) id: StageId,
    pub(crate) stage: Arc<dyn Stage>,
    /// In the stage's option order, as written (paths as in the config): the manifest's view.
    pub(crate) options: Vec<(&'static str, toml::Value)>,
    /// What the stage sees: the same with paths resolved against the config folder.
    pub(crate) run_options: toml::Table,
    pub(crate) inputs: Vec<(&'static str, Option<OutputRef>)>,
    /// Subfolder (inside the output folder) the stage's files go to.
    pub(crate) dir: Option<String>,
    /// `file:line:col` of the stage (its `run = ...`) and of every option written in
    /// the config, for run-time errors about a value.
    pub(crate) location: String,
    pub(crate) option_locations: Vec<(&'static str, String)>,
}

impl fmt::Debug for ResolvedStage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ResolvedStage")
            .field("id", &self.id)
            .field("name", &self.stage.name())
            .field("options", &self.options)
            .field("inputs", &self.inputs)
            .finish()
    }
}

impl ResolvedStage {
    pub fn id(&self) -> &StageId {
        &self.id
    }
    /// The registered stage name (`cp.optimize`).
    pub fn name(&self) -> &'static str {
        self.stage.name()
    }
    pub fn index(&self) -> usize {
        self.index
    }
    /// Every option with defaults filled in, in the stage's declared order.
    pub fn options(&self) -> &[(&'static str, toml::Value)] {
        &self.options
    }
    /// Subfolder of the output folder for this stage's files (`dir = ...`).
    pub fn dir(&self) -> Option<&str> {
        self.dir.as_deref()
    }
    /// Each input slot and the output wired to it (`None`: optional and unwired); a
    /// list slot has one entry per output, in config order.
    pub fn inputs(&self) -> &[(&'static str, Option<OutputRef>)] {
        &self.inputs
    }

    /// The wiring as the manifest records it: slot → `"id.output"` (or null), a
    /// list slot → an array of them.
    pub fn wiring_json(&self) -> Vec<(String, serde_json::Value)> {
        let many = |slot: &str| self.stage.inputs().iter().any(|s| s.name == slot && s.many);
        let mut out: Vec<(String, serde_json::Value)> = Vec::new();
        for (slot, w) in &self.inputs {
            let v = w
                .as_ref()
                .map_or(serde_json::Value::Null, |w| w.to_string().into());
            if !many(slot) {
                out.push((slot.to_string(), v));
                continue;
            }
            let entry = match out.iter_mut().find(|(k, _)| k == slot) {
                Some(e) => e,
                None => {
                    out.push((slot.to_string(), serde_json::Value::Array(Vec::new())));
                    out.last_mut().expect("just pushed")
                }
            };
            if let (serde_json::Value::Array(a), false) = (&mut entry.1, v.is_null()) {
                a.push(v);
            }
        }
        out
    }
}
