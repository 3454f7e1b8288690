//! Report items that stages hand to the cut-sheet stage, which puts them on PDF pages.

use cpmesh_export::RecordedSheet;
use cpmesh_pipeline::{CsvRow, Metrics, StageContext, StageError};

/// A table for a report page (also written as CSV by the stage that makes it).
#[derive(Debug, Clone, PartialEq)]
pub struct ReportTable {
    pub title: String,
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl ReportTable {
    /// The two-column `quantity | value` summary table of a stage: one row per
    /// labelled field of its metrics struct (see [`Metrics`]).
    pub fn quantities(title: impl Into<String>, metrics: &impl Metrics) -> Self {
        ReportTable {
            title: title.into(),
            header: vec!["quantity".into(), "value".into()],
            rows: metrics.quantities(),
        }
    }
}

/// A figure drawn once through a `RecordingSink`, placed on a PDF page and written as SVG.
#[derive(Debug, Clone)]
pub struct ReportFigure {
    pub title: String,
    pub drawing: RecordedSheet,
    /// Where the cut-sheet PDF puts it.
    pub role: FigureRole,
}

/// What a figure is for, which decides its place in the cut-sheet PDF.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureRole {
    /// Finds the parts on the building (the key plan): printed once per job, after
    /// the summary and before the sheets, in the first cut-sheet PDF given it.
    KeyPlan,
    /// A chart of the results (a histogram, a trade-off plot): printed after the
    /// sheets, with the reference tables.
    Chart,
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
/// what it holds.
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

/// The one definition of a CSV table: its file name, title, notes and columns.
/// The same value writes the file's header row ([`CsvTable::writer`]) and its entry
/// in the folder's data dictionary `tables.md` ([`CsvTable::markdown`]), so the two
/// cannot drift apart. The file itself is plain RFC 4180 CSV: the header on the
/// first line, no comment lines, records ended by CRLF, fields quoted where needed
/// (through the `csv` crate).
#[derive(Debug, Clone, PartialEq)]
pub struct CsvTable {
    /// File name, e.g. `panels.csv`.
    pub file: String,
    /// One line: what a row is.
    pub title: String,
    /// Paragraphs: conventions, formulas, tolerances.
    pub notes: Vec<String>,
    pub columns: Vec<CsvColumn>,
}

/// Rows of one [`CsvTable`] going into a file; every record must have as many
/// fields as the table has columns (the `csv` crate checks it).
pub struct TableWriter<W: std::io::Write> {
    csv: csv::Writer<W>,
}

impl<W: std::io::Write> std::fmt::Debug for TableWriter<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("TableWriter")
    }
}

impl<W: std::io::Write> TableWriter<W> {
    /// One record; cells are written as given (numbers already formatted).
    pub fn row<I, T>(&mut self, cells: I) -> std::io::Result<()>
    where
        I: IntoIterator<Item = T>,
        T: AsRef<[u8]>,
    {
        self.csv.write_record(cells).map_err(std::io::Error::from)
    }

    /// Flush the last records into the underlying writer.
    pub fn finish(mut self) -> std::io::Result<()> {
        self.csv.flush()
    }
}

impl CsvTable {
    pub fn new(file: impl Into<String>, title: impl Into<String>) -> Self {
        Self {
            file: file.into(),
            title: title.into(),
            notes: Vec::new(),
            columns: Vec::new(),
        }
    }

    /// Add a paragraph of notes.
    pub fn note(mut self, text: impl Into<String>) -> Self {
        self.notes.push(text.into());
        self
    }

    /// Add a column.
    pub fn col(mut self, name: impl Into<String>, doc: impl Into<String>) -> Self {
        self.columns.push(CsvColumn::new(name, doc));
        self
    }

    /// Add columns.
    pub fn cols(mut self, cols: impl IntoIterator<Item = CsvColumn>) -> Self {
        self.columns.extend(cols);
        self
    }

    /// Add the columns of row type `R` (see [`CsvRow`]), `{units}` in their names
    /// and docs replaced by `units`.
    pub fn columns_of<R: CsvRow>(self, units: &str) -> Self {
        self.cols(
            R::columns(units)
                .into_iter()
                .map(|(name, doc)| CsvColumn::new(name, doc)),
        )
    }

    /// Write the table (header and `rows`) as the stage's file `self.file`, with its
    /// entry in the folder's data dictionary.
    pub fn write<R: CsvRow>(
        &self,
        ctx: &mut StageContext<'_>,
        rows: impl IntoIterator<Item = R>,
    ) -> Result<(), StageError> {
        ctx.write_documented(&self.file, self.markdown(), |w| {
            let mut out = self.writer(w)?;
            for r in rows {
                out.row(r.cells())?;
            }
            out.finish()
        })
    }

    /// The column names, in order: the header row.
    pub fn header(&self) -> Vec<&str> {
        self.columns.iter().map(|c| c.name.as_str()).collect()
    }

    /// A writer into `w` that has written the header row.
    pub fn writer<W: std::io::Write>(&self, w: W) -> std::io::Result<TableWriter<W>> {
        let mut csv = csv::WriterBuilder::new()
            .terminator(csv::Terminator::CRLF)
            .from_writer(w);
        csv.write_record(self.header())
            .map_err(std::io::Error::from)?;
        Ok(TableWriter { csv })
    }

    /// The whole file for `rows` (for tables built in memory).
    pub fn to_csv<R, T>(&self, rows: impl IntoIterator<Item = R>) -> std::io::Result<Vec<u8>>
    where
        R: IntoIterator<Item = T>,
        T: AsRef<[u8]>,
    {
        let mut buf = Vec::new();
        let mut w = self.writer(&mut buf)?;
        for r in rows {
            w.row(r)?;
        }
        w.finish()?;
        Ok(buf)
    }

    /// This table's section of `tables.md`: `## file`, the title, the notes, and
    /// a `| column | meaning |` table in header order (the names in backticks).
    pub fn markdown(&self) -> String {
        let cell = |s: &str| s.replace('|', "\\|").replace('\n', " ");
        let mut s = format!("## {}\n\n{}\n\n", self.file, cell(&self.title));
        for n in &self.notes {
            s.push_str(n.trim());
            s.push_str("\n\n");
        }
        s.push_str("| column | meaning |\n| --- | --- |\n");
        for c in &self.columns {
            s.push_str(&format!("| `{}` | {} |\n", c.name, cell(&c.doc)));
        }
        s
    }
}

/// The column names documented for each file in a `tables.md` (as written by
/// [`CsvTable::markdown`]), in file order: for readers and tests.
pub fn documented_headers(tables_md: &str) -> Vec<(String, Vec<String>)> {
    let mut out: Vec<(String, Vec<String>)> = Vec::new();
    for line in tables_md.lines() {
        if let Some(file) = line.strip_prefix("## ") {
            out.push((file.trim().to_string(), Vec::new()));
        } else if let (Some(rest), Some(last)) = (line.strip_prefix("| `"), out.last_mut())
            && let Some((name, _)) = rest.split_once("` |")
        {
            last.1.push(name.to_string());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> CsvTable {
        CsvTable::new("t.csv", "one row per thing")
            .note("lengths in m")
            .col("id", "the id")
            .col("note", "free text | with a bar")
    }

    #[test]
    fn csv_starts_with_the_header_and_quotes_where_rfc_4180_needs_it() {
        let t = table();
        let bytes = t
            .to_csv([vec!["A1", "plain"], vec!["A2", "has, comma and \"quote\""]])
            .unwrap();
        assert_eq!(
            String::from_utf8(bytes).unwrap(),
            "id,note\r\nA1,plain\r\nA2,\"has, comma and \"\"quote\"\"\"\r\n"
        );
    }

    #[test]
    fn a_row_of_the_wrong_width_is_an_error() {
        let t = table();
        assert!(t.to_csv([vec!["A1"]]).is_err());
    }

    #[test]
    fn the_markdown_documents_the_header_it_writes() {
        let t = table();
        let md = format!("# Tables\n\n{}", t.markdown());
        assert!(md.contains("free text \\| with a bar"), "{md}");
        assert_eq!(
            documented_headers(&md),
            vec![(
                "t.csv".to_string(),
                vec!["id".to_string(), "note".to_string()]
            )]
        );
    }
}
