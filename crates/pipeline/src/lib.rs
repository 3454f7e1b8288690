//! Pipeline engine: TOML configs, stage registry, typed artifacts, manifest.
//!
//! A pipeline file names an ordered list of registered [`Stage`]s with their options:
//!
//! ```toml
//! [project]
//! name = "canopy"          # default: the file's stem
//! units = "m"              # model unit: mm | cm | m | in | ft | unitless (default mm)
//! export_units = "mm"      # unit of DXF and PDF drawings (default mm; converted on export)
//! output = "out/canopy"    # default out/<name>; `cpmesh run` takes it against the
//!                          # current folder (library: the config's folder by default,
//!                          # see ParsedPipeline::with_output_base)
//!
//! [[stage]]
//! run = "init.patch"       # registered stage name
//!
//! [[stage]]
//! run = "cp.optimize"
//! id = "cp"                # default: last segment of `run`, made unique (_2, _3, ...)
//! inputs = { mesh = "patch" }   # slot -> "id" or "id.output" ("" leaves it empty). A
//!                               # required slot not named takes the most recent earlier
//!                               # output of its kind; an optional one stays empty
//! dir = "cp"               # optional: subfolder for this stage's files
//! [stage.options]
//! energy = "bp"
//! ```
//!
//! Options of type `length` take a bare number in model units or a string with a
//! unit, `sheet_width = "3000 mm"`; resolve converts it to model units (an unknown
//! unit is an error at its place in the file).
//!
//! Reading happens in two phases, each reporting *every* problem with
//! `file:line:col`: [`Pipeline::parse`] (TOML syntax, the file's own keys) and
//! [`ParsedPipeline::resolve`] (stage names, option names/types/ranges, wiring by
//! [`ArtifactKind`], input files exist). [`run`] then executes the stages in order;
//! stages write files only through [`StageContext::write_file`] (temp file + rename,
//! hashed) into a staging folder beside the output folder, and the run ends with
//! `manifest.json` (resolved config, input hashes, program version, per-stage
//! metrics, files with SHA-256; everything run-dependent under `seconds`/`timing`
//! keys) and the staging folder replacing the output folder (see [`OutputError`]:
//! locked, foreign folders refused, a failed run changes nothing).
//! [`config_reference_markdown`] documents the file format from these definitions.
//!
//! A plugin implements [`Stage`] and exposes `pub fn register(r: &mut Registry)`. Its
//! options are one struct deriving [`StageOptions`] (module [`options`] has the
//! attributes): the option list resolve checks and `cpmesh stages` prints, and the
//! struct the stage deserializes, come from the same definition.
//!
//! ```
//! use cpmesh_pipeline::*;
//! use std::io::Write as _;
//!
//! #[derive(serde::Deserialize, StageOptions)]
//! #[serde(deny_unknown_fields)]
//! struct Opts {
//!     /// How many lines
//!     #[option(default = 3)]
//!     count: u32,
//! }
//!
//! /// Writes `count` lines; stands in for a real generator.
//! struct Lines;
//! impl Stage for Lines {
//!     fn name(&self) -> &'static str { "demo.lines" }
//!     fn summary(&self) -> &'static str { "Write numbered lines" }
//!     fn options(&self) -> &'static [OptionSpec] { Opts::SPECS }
//!     fn inputs(&self) -> &'static [SlotSpec] { &[] }
//!     fn outputs(&self) -> &'static [SlotSpec] {
//!         const S: &[SlotSpec] = &[SlotSpec::required("table", ArtifactKind::Tables, "line numbers")];
//!         S
//!     }
//!     fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
//!         let o: Opts = ctx.options()?;
//!         ctx.write_file("lines.txt", |w| {
//!             for i in 0..o.count { writeln!(w, "{i}")?; }
//!             Ok(())
//!         })?;
//!         ctx.metric("lines", o.count);
//!         ctx.output("table", (0..o.count).collect::<Vec<u32>>())
//!     }
//! }
//!
//! pub fn register(r: &mut Registry) { r.add(Box::new(Lines)); }
//!
//! let mut registry = Registry::new();
//! register(&mut registry);
//! assert!(registry.describe().contains("count  int >= 0  = 3  How many lines"));
//!
//! let dir = tempfile::tempdir().unwrap();
//! let src = "[project]\nname = \"demo\"\nunits = \"mm\"\n\n[[stage]]\nrun = \"demo.lines\"\noptions = { count = 2 }\n";
//! let config = dir.path().join("demo.toml");
//! std::fs::write(&config, src).unwrap();
//!
//! let parsed = Pipeline::parse_file(&config).expect("valid TOML");
//! let resolved = parsed.resolve(&registry).expect("valid pipeline");
//! let opts = RunOptions { quiet: true, program_version: "0.1.0".into(), ..Default::default() };
//! let report = run(&resolved, &opts).expect("stage ran");
//!
//! assert_eq!(std::fs::read_to_string(dir.path().join("out/demo/lines.txt")).unwrap(), "0\n1\n");
//! assert_eq!(report.metric("lines", "lines"), Some(&serde_json::json!(2)));
//! assert!(dir.path().join("out/demo/manifest.json").is_file());
//!
//! // A typo is caught before anything runs, with its place and a suggestion.
//! let bad = Pipeline::parse("[[stage]]\nrun = \"demo.lines\"\noptions = { cuont = 2 }\n", "bad.toml")
//!     .unwrap()
//!     .resolve(&registry)
//!     .unwrap_err();
//! assert!(bad.to_string().starts_with(
//!     "bad.toml:3:13: error: unknown option `cuont` for stage `demo.lines`; did you mean `count`?"));
//! ```

// The derives name `::cpmesh_pipeline`; this makes that path work inside this crate too.
extern crate self as cpmesh_pipeline;

mod context;
mod deliverables;
mod diag;
mod ids;
mod metrics;
mod names;
pub mod options;
mod output;
mod parse;
mod progress;
mod reference;
mod registry;
mod resolve;
mod run;
mod source;
mod spec;
mod stage_report;
mod value;

pub use context::{
    FileRecord, Recipient, ResolvedStage, Stage, StageContext, StageError, WARNINGS,
};
pub use cpmesh_pipeline_derive::{CsvRow, Metrics, OptionEnum, StageOptions, stage};
/// The unit list and length values (`cpmesh_units`), for stages.
pub use cpmesh_units as units;
pub use diag::{Diagnostic, Diagnostics};
pub use ids::{OutputRef, StageId};
pub use metrics::{CsvRow, MetricValue, Metrics, metric_value};
pub use names::{
    DATA_DICTIONARY, FAILED_LOG, MANIFEST, MAX_NAME_BYTES, RESERVED_NAMES, check_relative_path,
};
pub use options::{OptionEnum, StageOptions, check_stage_options, defaults_table, without_docs};
pub use output::{Abandoned, COMMIT_STEPS, OutputError, abandon_runs};
pub use parse::{KeyDoc, PROJECT_KEYS, ParsedPipeline, Pipeline, ProjectConfig, STAGE_KEYS, UNITS};
pub use progress::{NoProgress, ProgressSink, StderrProgress};
pub use reference::config_reference_markdown;
pub use registry::{Registry, RegistryError};
pub use resolve::{InputFile, ResolvedPipeline};
pub use run::{RunError, RunOptions, RunReport, check_output, run};
pub use source::Source;
pub use spec::{ArtifactKind, OptionDefault, OptionIssue, OptionSpec, OptionType, SlotSpec};
pub use stage_report::{SUMMARY_METRICS, StageReport, SummaryFormat, SummaryMetric};
pub use toml;
