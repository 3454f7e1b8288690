//! A stage that hands on a fixed value: feeds a test pipeline, or an application that
//! has already computed an artifact, without writing a plugin.

use crate::{OptionSpec, SlotSpec, Stage, StageContext, StageError};
use std::any::Any;
use std::sync::Arc;

/// Outputs `value` on its single output slot. The slot list is `'static` (a `const`),
/// like every stage's.
pub struct Source<T: Any + Send + Sync> {
    name: &'static str,
    outputs: &'static [SlotSpec],
    value: Arc<T>,
}

impl<T: Any + Send + Sync> Source<T> {
    /// `outputs` must hold exactly one slot, of the kind `value` is.
    pub fn new(name: &'static str, outputs: &'static [SlotSpec], value: Arc<T>) -> Self {
        assert_eq!(outputs.len(), 1, "a Source has exactly one output slot");
        Self {
            name,
            outputs,
            value,
        }
    }
}

impl<T: Any + Send + Sync> Stage for Source<T> {
    fn name(&self) -> &'static str {
        self.name
    }
    fn summary(&self) -> &'static str {
        "A fixed value"
    }
    fn options(&self) -> &'static [OptionSpec] {
        &[]
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        self.outputs
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        ctx.output_arc(self.outputs[0].name, Arc::clone(&self.value))
    }
}
