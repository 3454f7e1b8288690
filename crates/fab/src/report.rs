//! Report items that stages hand to the cut-sheet stage, which puts them on PDF pages.

use cpmesh_export::RecordedSheet;

/// A table for a report page (also written as CSV by the stage that makes it).
#[derive(Debug, Clone, PartialEq)]
pub struct ReportTable {
    pub title: String,
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

/// A figure drawn once through a `RecordingSink`, placed on a PDF page and written as SVG.
#[derive(Debug, Clone)]
pub struct ReportFigure {
    pub title: String,
    pub drawing: RecordedSheet,
}

/// Everything one stage contributes to the report.
#[derive(Debug, Clone, Default)]
pub struct Report {
    pub tables: Vec<ReportTable>,
    pub figures: Vec<ReportFigure>,
    /// Summary lines ("max torsion angle: 3.1e-13°").
    pub lines: Vec<String>,
}
