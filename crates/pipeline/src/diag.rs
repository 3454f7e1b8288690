//! Compiler-style diagnostics: `file:line:col: error: message`, the source line and a caret.

use std::fmt;

use crate::value::Span;

/// One problem found in a pipeline file, with its location.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// File name as given to the parser.
    pub file: String,
    /// 1-based line; 0 when the problem has no location (e.g. the file cannot be read).
    pub line: usize,
    /// 1-based column in characters; 0 when there is no location.
    pub column: usize,
    /// What is wrong and what was expected.
    pub message: String,
    /// Extra lines (`= help: ...`), e.g. the accepted values.
    pub help: Vec<String>,
    /// Byte range into the source, when known.
    pub span: Option<Span>,
    source_line: Option<String>,
    caret_len: usize,
}

impl Diagnostic {
    /// A diagnostic without a source location.
    pub fn global(file: &str, message: impl Into<String>) -> Self {
        Diagnostic {
            file: file.to_string(),
            line: 0,
            column: 0,
            message: message.into(),
            help: Vec::new(),
            span: None,
            source_line: None,
            caret_len: 0,
        }
    }

    pub(crate) fn at(file: &str, source: &str, span: Span, message: impl Into<String>) -> Self {
        let start = span.start.min(source.len());
        let line_start = source[..start].rfind('\n').map_or(0, |i| i + 1);
        let line_end = source[start..]
            .find('\n')
            .map_or(source.len(), |i| start + i);
        let line = source[..start].matches('\n').count() + 1;
        let column = source[line_start..start].chars().count() + 1;
        let text = source[line_start..line_end].trim_end_matches('\r');
        let end = span.end.clamp(start, line_end);
        let caret_len = source[start..end].chars().count().max(1);
        Diagnostic {
            file: file.to_string(),
            line,
            column,
            message: message.into(),
            help: Vec::new(),
            span: Some(span),
            source_line: Some(text.to_string()),
            caret_len,
        }
    }

    pub(crate) fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help.push(help.into());
        self
    }

    /// `file:line:col` (or just `file` without a location).
    pub fn location(&self) -> String {
        if self.line == 0 {
            self.file.clone()
        } else {
            format!("{}:{}:{}", self.file, self.line, self.column)
        }
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}: error: {}", self.location(), self.message)?;
        if let Some(text) = &self.source_line {
            let num = self.line.to_string();
            let pad = " ".repeat(num.len());
            writeln!(f, "{pad} |")?;
            writeln!(f, "{num} | {text}")?;
            // Tabs keep their width so the caret lines up under the same character.
            let lead: String = text
                .chars()
                .take(self.column - 1)
                .map(|c| if c == '\t' { '\t' } else { ' ' })
                .collect();
            writeln!(f, "{pad} | {lead}{}", "^".repeat(self.caret_len))?;
        }
        for h in &self.help {
            writeln!(f, "  = help: {h}")?;
        }
        Ok(())
    }
}

/// Every problem found in one phase (parse or resolve), in source order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Diagnostics {
    items: Vec<Diagnostic>,
}

impl Diagnostics {
    pub(crate) fn new() -> Self {
        Self::default()
    }

    pub(crate) fn push(&mut self, d: Diagnostic) {
        self.items.push(d);
    }

    /// The diagnostics, sorted by position.
    pub fn items(&self) -> &[Diagnostic] {
        &self.items
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// `Ok(ok)` when nothing was found, else every diagnostic in source order.
    pub(crate) fn finish<T>(self, ok: T) -> Result<T, Diagnostics> {
        if self.items.is_empty() {
            Ok(ok)
        } else {
            self.into_err()
        }
    }

    pub(crate) fn into_err<T>(mut self) -> Result<T, Diagnostics> {
        // Stable sort: diagnostics at the same place keep the order they were found in.
        self.items
            .sort_by_key(|d| d.span.as_ref().map_or(0, |s| s.start));
        Err(self)
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for d in &self.items {
            write!(f, "{d}")?;
        }
        let n = self.items.len();
        write!(f, "{n} error{}", if n == 1 { "" } else { "s" })
    }
}

impl std::error::Error for Diagnostics {}

impl IntoIterator for Diagnostics {
    type Item = Diagnostic;
    type IntoIter = std::vec::IntoIter<Diagnostic>;
    fn into_iter(self) -> Self::IntoIter {
        self.items.into_iter()
    }
}

/// Edit distance over characters counting an adjacent swap as one edit
/// (optimal string alignment): `scael` is one typo away from `scale`.
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let w = b.len() + 1;
    let mut d = vec![0usize; (a.len() + 1) * w];
    for i in 0..=a.len() {
        d[i * w] = i;
    }
    for j in 0..=b.len() {
        d[j] = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[(i - 1) * w + j] + 1)
                .min(d[i * w + j - 1] + 1)
                .min(d[(i - 1) * w + j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[(i - 2) * w + j - 2] + 1);
            }
            d[i * w + j] = v;
        }
    }
    d[a.len() * w + b.len()]
}

/// The closest candidate, if it is close enough to be a plausible typo.
pub(crate) fn suggest<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let lower = word.to_lowercase();
    // A third of the length allows one typo in short words and two or three in
    // long ones, without suggesting unrelated names.
    let limit = (word.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .map(|c| {
            let d = if c.to_lowercase() == lower {
                0
            } else {
                edit_distance(&lower, &c.to_lowercase())
            };
            (d, c)
        })
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// `; did you mean `x`?` or nothing.
pub(crate) fn did_you_mean<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> String {
    match suggest(word, candidates) {
        Some(s) => format!("; did you mean `{s}`?"),
        None => String::new(),
    }
}

/// Words people write for an option under another name (the trade's word, the other
/// spelling): an unknown option among them is answered with the option it most likely
/// means, when the stage has it. Edit distance alone cannot see that `kerf` is `spacing`.
const OPTION_SYNONYMS: &[(&[&str], &[&str])] = &[
    (
        &[
            "kerf",
            "clearance",
            "part_spacing",
            "part_gap",
            "distance",
            "cut_width",
        ],
        &["spacing", "gap"],
    ),
    (
        &["border", "padding", "edge_margin", "sheet_margin", "trim"],
        &["margin"],
    ),
    (
        &[
            "tolerance",
            "tol",
            "node_tolerance",
            "type_tolerance",
            "angle_tolerance",
        ],
        &[
            "node_type_tolerance_deg",
            "tolerance_deg",
            "cp_tolerance",
            "cost_tolerance",
        ],
    ),
    (
        &["units", "unit", "input_units", "mesh_units", "file_unit"],
        &["file_units"],
    ),
    (
        &[
            "edge",
            "edge_size",
            "panel_size",
            "target_edge_length",
            "mesh_size",
            "element_size",
        ],
        &["edge_length"],
    ),
    (
        &["diameter", "diameters", "circle_diameter", "circle_size"],
        &["circle_diameters"],
    ),
    (
        &[
            "sheet",
            "sheets",
            "sheet_size",
            "sheet_sizes",
            "stock_sizes",
        ],
        &["stock"],
    ),
    (&["width"], &["sheet_width"]),
    (&["height"], &["sheet_height"]),
    (
        &["material_thickness", "sheet_thickness", "depth"],
        &["thickness"],
    ),
    (&["rotate", "rotation", "rotations"], &["allow_rotation"]),
    (&["size", "fit_to", "scale_to", "target_size"], &["fit"]),
    (
        &["center", "centered", "centred", "center_mesh"],
        &["centre"],
    ),
    (
        &["ground", "base_to_ground", "floor", "z_to_zero"],
        &["base_to_zero"],
    ),
];

/// [`did_you_mean`] for an option name: a known synonym first, then the closest name.
pub(crate) fn did_you_mean_option<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str> + Clone,
) -> String {
    let w = word.to_ascii_lowercase();
    for (words, meant) in OPTION_SYNONYMS {
        if words.contains(&w.as_str())
            && let Some(m) = meant
                .iter()
                .find(|m| candidates.clone().into_iter().any(|c| c == **m))
        {
            return format!("; did you mean `{m}`?");
        }
    }
    did_you_mean(word, candidates)
}

/// `a`, `b`, `c` for help lines.
pub(crate) fn list<'a>(items: impl IntoIterator<Item = &'a str>) -> String {
    let v: Vec<String> = items.into_iter().map(|s| format!("`{s}`")).collect();
    if v.is_empty() {
        "(none)".into()
    } else {
        v.join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn option_synonyms_name_the_option_meant() {
        let sheets = ["stock", "margin", "spacing", "sheet_width"];
        assert_eq!(
            did_you_mean_option("kerf", sheets),
            "; did you mean `spacing`?"
        );
        assert_eq!(
            did_you_mean_option("Kerf", sheets),
            "; did you mean `spacing`?"
        );
        assert_eq!(
            did_you_mean_option("border", sheets),
            "; did you mean `margin`?"
        );
        // A synonym whose option the stage lacks falls back to the edit distance.
        let panels = ["gap", "id_prefix"];
        assert_eq!(did_you_mean_option("kerf", panels), "; did you mean `gap`?");
        assert_eq!(
            did_you_mean_option("center", ["centre", "fit"]),
            "; did you mean `centre`?"
        );
        assert_eq!(
            did_you_mean_option("margn", sheets),
            "; did you mean `margin`?"
        );
        assert_eq!(did_you_mean_option("tolerance", ["edge_length"]), "");
    }

    #[test]
    fn distances() {
        assert_eq!(edit_distance("scael", "scale"), 1);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(
            suggest("tolerence", ["tolerance", "height"]),
            Some("tolerance")
        );
        assert_eq!(suggest("xyz", ["tolerance", "height"]), None);
        assert_eq!(suggest("MM", ["mm", "cm"]), Some("mm"));
    }

    #[test]
    fn line_and_column_count_characters() {
        let src = "a = 1\nµ = \"x\"\n";
        let d = Diagnostic::at("f", src, 11..14, "m");
        assert_eq!((d.line, d.column), (2, 5));
        assert!(
            d.to_string().contains("2 | µ = \"x\"\n  |     ^^^\n"),
            "{d}"
        );
    }
}
