//! How a pipeline names its stages and their outputs.

use std::fmt;

/// A stage's id within one pipeline (`cp`, `patch`, ...): what wiring refers to.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct StageId(pub String);

impl fmt::Display for StageId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// The output `output` of the stage at position `stage` in the pipeline.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct OutputRef {
    pub stage: usize,
    pub stage_id: StageId,
    pub output: &'static str,
}

impl fmt::Display for OutputRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.stage_id, self.output)
    }
}
