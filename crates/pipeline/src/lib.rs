//! Pipeline engine: TOML configs, stage registry, typed artifacts, manifest.

mod context;
mod diag;
mod parse;
mod registry;
mod resolve;
mod run;
mod spec;
mod value;

pub use context::{FileRecord, StageContext, StageError};
pub use diag::{Diagnostic, Diagnostics};
pub use parse::{ParsedPipeline, Pipeline, ProjectConfig, UNITS};
pub use registry::{Registry, RegistryError};
pub use resolve::{InputFile, OutputRef, ResolvedPipeline, ResolvedStage, StageId};
pub use run::{
    MANIFEST, NoProgress, ProgressSink, RunError, RunOptions, RunReport, StageReport,
    StderrProgress, run,
};
pub use spec::{ArtifactKind, OptionDefault, OptionIssue, OptionSpec, OptionType, SlotSpec, Stage};
pub use toml;
