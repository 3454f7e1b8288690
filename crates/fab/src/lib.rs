//! cpmesh-fab: flat parts, labels and sheet nesting.
//!
//! Generators describe what is to be cut as [`FlatPart`]s (2D outlines with engraving
//! and drill marks, each with a unique id); this crate lays them out on sheets and
//! draws the sheets into a `cpmesh_export::DrawingSink`.

pub mod part;
pub use part::{FlatPart, PartSet};
pub mod report;
pub use report::{Report, ReportFigure, ReportTable};
