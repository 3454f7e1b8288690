//! Pipeline engine: TOML configs, stage registry, typed artifacts, manifest.
//!
//! A pipeline file names an ordered list of registered [`Stage`]s with their options:
//!
//! ```toml
//! [project]
//! name = "canopy"          # default: the file's stem
//! units = "m"              # model unit: mm | cm | m | in | ft | unitless (default mm)
//! export_units = "mm"      # unit of DXF and PDF drawings (default mm; converted on export)
//! output = "out/canopy"    # default out/<name>, relative to this file's folder
//!
//! [[stage]]
//! run = "init.patch"       # registered stage name
//!
//! [[stage]]
//! run = "cp.optimize"
//! id = "cp"                # default: last segment of `run`, made unique (_2, _3, ...)
//! inputs = { mesh = "patch" }   # optional: slot -> "id" or "id.output"; by default a
//!                               # slot takes the most recent earlier output of its kind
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
//! hashed), and the run ends with `manifest.json` (resolved config, input hashes,
//! program version, per-stage metrics, files with SHA-256; everything
//! run-dependent under `seconds`/`timing` keys).
//!
//! A plugin implements [`Stage`] and exposes `pub fn register(r: &mut Registry)`:
//!
//! ```
//! use cpmesh_pipeline::*;
//! use std::io::Write as _;
//!
//! /// Writes `count` lines; stands in for a real generator.
//! struct Lines;
//! impl Stage for Lines {
//!     fn name(&self) -> &'static str { "demo.lines" }
//!     fn summary(&self) -> &'static str { "Write numbered lines" }
//!     fn options(&self) -> &'static [OptionSpec] {
//!         const O: &[OptionSpec] = &[OptionSpec::int("count", "How many lines").default("3").min(0.0)];
//!         O
//!     }
//!     fn inputs(&self) -> &'static [SlotSpec] { &[] }
//!     fn outputs(&self) -> &'static [SlotSpec] {
//!         const S: &[SlotSpec] = &[SlotSpec::required("table", ArtifactKind::Tables, "line numbers")];
//!         S
//!     }
//!     fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
//!         #[derive(serde::Deserialize)]
//!         #[serde(deny_unknown_fields)]
//!         struct Opts { count: u32 }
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
//! let src = "[project]\nname = \"demo\"\n\n[[stage]]\nrun = \"demo.lines\"\noptions = { count = 2 }\n";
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

mod context;
mod diag;
mod parse;
mod registry;
mod resolve;
mod run;
mod source;
mod spec;
mod value;

pub use context::{FileRecord, StageContext, StageError};
/// The unit list and length values (`cpmesh_units`), for stages.
pub use cpmesh_units as units;
pub use diag::{Diagnostic, Diagnostics};
pub use parse::{ParsedPipeline, Pipeline, ProjectConfig, UNITS};
pub use registry::{Registry, RegistryError};
pub use resolve::{InputFile, OutputRef, ResolvedPipeline, ResolvedStage, StageId};
pub use run::{
    MANIFEST, NoProgress, ProgressSink, RunError, RunOptions, RunReport, StageReport,
    StderrProgress, run,
};
pub use source::Source;
pub use spec::{ArtifactKind, OptionDefault, OptionIssue, OptionSpec, OptionType, SlotSpec, Stage};
pub use toml;
