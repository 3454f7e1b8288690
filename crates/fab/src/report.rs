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

/// One column of a CSV table: its name (with the unit in it, e.g. `length_mm`) and
/// what it holds. Writers define their columns once as a list of these, and
/// [`csv_header`] writes both the documentation and the header row from it.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvColumn {
    pub name: String,
    pub doc: String,
}

impl CsvColumn {
    pub fn new(name: impl Into<String>, doc: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            doc: doc.into(),
        }
    }
}

/// The head of a documented CSV file: comment lines starting with `# ` (the
/// `preamble`, then `name: doc` for every column), then the header row. Readers
/// skip the comments with e.g. pandas `comment="#"` or by dropping lines that start
/// with `#`.
pub fn csv_header(preamble: &[String], columns: &[CsvColumn]) -> String {
    let mut s = String::new();
    for p in preamble {
        for line in p.lines() {
            s.push_str("# ");
            s.push_str(line);
            s.push('\n');
        }
    }
    s.push_str("# columns:\n");
    for c in columns {
        s.push_str(&format!("#   {}: {}\n", c.name, c.doc));
    }
    let names: Vec<&str> = columns.iter().map(|c| c.name.as_str()).collect();
    s.push_str(&names.join(","));
    s.push('\n');
    s
}
