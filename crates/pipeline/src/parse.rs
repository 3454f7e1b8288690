//! Phase 1: TOML syntax and the pipeline file's own structure (no registry needed).

use std::path::{Path, PathBuf};

use toml::de::DeTable;

use crate::diag::{Diagnostic, Diagnostics, did_you_mean, list};
use crate::value::{SKey, STable, SValue, Span, Val, convert_table};

/// Units a project may declare. Lengths in every output are in these units.
pub const UNITS: &[&str] = cpmesh_units::NAMES;

const TOP_KEYS: &[&str] = &["project", "stage"];

/// A key of the pipeline file's own tables, documented (CONFIG.md is made from these).
#[derive(Clone, Copy, Debug)]
pub struct KeyDoc {
    pub name: &'static str,
    /// Type and default, as shown in the docs.
    pub value: &'static str,
    pub doc: &'static str,
    /// A valid value in TOML, for the docs' example and the test that every key parses.
    pub example: &'static str,
}

/// The keys of `[project]`; any other key is an error.
pub const PROJECT_KEYS: &[KeyDoc] = &[
    KeyDoc {
        name: "name",
        value: "string, default: the config file's stem",
        doc: "Project name: PDF titles, the default output folder `out/<name>`.",
        example: "\"canopy\"",
    },
    KeyDoc {
        name: "units",
        value: "one of the units below, required in a `[project]` table",
        doc: "Model unit: every length of the geometry, every bare length in stage options and every length column is in this unit. A `[project]` table without it is an error (a 20 m roof read as 20 mm would run to the end); a config with no `[project]` table at all (a quick demo) is in `mm`.",
        example: "\"m\"",
    },
    KeyDoc {
        name: "export_units",
        value: "one of the units below, default `mm`",
        doc: "Unit of DXF and PDF drawings: lengths are converted on export and `$INSUNITS` declares it (a `unitless` model is drawn unitless).",
        example: "\"mm\"",
    },
    KeyDoc {
        name: "output",
        value: "path, default `out/<name>`",
        doc: "Output folder. `cpmesh run` takes a relative path against the current folder (not the config's folder), so a config kept in a source tree never writes into it; `--out DIR` overrides it.",
        example: "\"out/canopy\"",
    },
    KeyDoc {
        name: "description",
        value: "string, optional",
        doc: "Free text, copied into the manifest.",
        example: "\"Roof canopy, panels on 3000 x 1500 sheets\"",
    },
    KeyDoc {
        name: "revision",
        value: "string, optional",
        doc: "Drawing revision (`\"A\"`, `\"P2\"`) in the PDF title blocks and on the cover; not set: shown as `-`.",
        example: "\"A\"",
    },
    KeyDoc {
        name: "date",
        value: "date `YYYY-MM-DD`, optional",
        doc: "Issue date in the PDF title blocks and on the cover. Not set: the date of `SOURCE_DATE_EPOCH` (seconds since 1970, UTC) when that environment variable is set, else the drawings say `not dated`; never the clock, so equal configs give equal files.",
        example: "\"2026-03-01\"",
    },
];

/// The keys of a `[[stage]]` table; any other key is an error.
pub const STAGE_KEYS: &[KeyDoc] = &[
    KeyDoc {
        name: "run",
        value: "string, required",
        doc: "The registered stage to run (`cpmesh stages` lists them).",
        example: "\"cp.optimize\"",
    },
    KeyDoc {
        name: "id",
        value: "letters, digits, `_`, `-`; default: the last segment of `run`, made unique (`_2`, `_3`, ...)",
        doc: "The stage's name in this pipeline: what `inputs` of later stages refer to.",
        example: "\"cp\"",
    },
    KeyDoc {
        name: "inputs",
        value: "table slot = \"id\" or \"id.output\" or \"\"",
        doc: "Wiring of the stage's input slots (rules below).",
        example: "{ mesh = \"patch\" }",
    },
    KeyDoc {
        name: "options",
        value: "table, usually written as [stage.options]",
        doc: "The stage's own options (`cpmesh stages` lists each stage's options, types and defaults); paths are relative to the config file's folder.",
        example: "{ energy = \"bp\" }",
    },
    KeyDoc {
        name: "dir",
        value: "relative path, optional",
        doc: "Subfolder of the output folder for this stage's files (needed when two stages write files of the same name).",
        example: "\"cp\"",
    },
];

fn names(keys: &[KeyDoc]) -> impl Iterator<Item = &'static str> + '_ {
    keys.iter().map(|k| k.name)
}

/// `name` if `keys` documents it, else `""` (which no handler matches).
fn documented<'a>(keys: &[KeyDoc], name: &'a str) -> &'a str {
    if keys.iter().any(|k| k.name == name) {
        name
    } else {
        ""
    }
}

/// Entry point for reading pipeline files.
#[derive(Debug)]
pub struct Pipeline;

/// A string from the file together with where it was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Located<T> {
    pub value: T,
    pub span: Span,
}

/// The `[project]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectConfig {
    /// Defaults to the config file's stem.
    pub name: String,
    /// The model unit, one of [`UNITS`]; defaults to `mm`.
    pub units: String,
    /// The unit DXF and PDF drawings are written in (lengths converted on export,
    /// `$INSUNITS` declares it), one of [`UNITS`]; defaults to `mm` (what laser,
    /// waterjet and CNC software expect). A `unitless` model is drawn unitless.
    pub export_units: String,
    /// Output folder as written; defaults to `out/<name>`. A relative path is taken
    /// against the current folder by `cpmesh run` (see
    /// [`ParsedPipeline::with_output_base`]), against the config's folder otherwise.
    pub output: String,
    pub description: Option<String>,
    /// Drawing revision, as written.
    pub revision: Option<String>,
    /// Issue date `YYYY-MM-DD`, as written (checked by parse).
    pub date: Option<String>,
}

impl ProjectConfig {
    /// The issue date of the drawings: `date`, else the UTC date of
    /// `SOURCE_DATE_EPOCH` when set (the reproducible-builds convention), else `None`.
    pub fn issue_date(&self) -> Option<String> {
        self.date.clone().or_else(|| {
            let secs: i64 = std::env::var("SOURCE_DATE_EPOCH")
                .ok()?
                .trim()
                .parse()
                .ok()?;
            Some(civil_date(secs.div_euclid(86_400)))
        })
    }
    /// The model unit (parse accepted only known names).
    pub fn unit(&self) -> cpmesh_units::Units {
        cpmesh_units::Units::from_name(&self.units).unwrap_or_default()
    }
    /// The drawing unit: [`ProjectConfig::export_units`], unitless for a unitless model.
    pub fn export_unit(&self) -> cpmesh_units::Units {
        match self.unit() {
            cpmesh_units::Units::Unitless => cpmesh_units::Units::Unitless,
            _ => cpmesh_units::Units::from_name(&self.export_units).unwrap_or_default(),
        }
    }
}

#[derive(Clone, Debug)]
pub(crate) struct ParsedStage {
    /// The whole `[[stage]]` table, for problems that are about the stage as a whole.
    pub span: Span,
    pub run: Located<String>,
    pub id: Option<Located<String>>,
    /// `slot = "id"` or `slot = "id.output"`, in source order; a list
    /// (`slot = ["a", "b"]`) gives one entry per element.
    pub inputs: Vec<(SKey, Located<String>)>,
    pub options: STable,
    /// Subfolder of the output folder for this stage's files.
    pub dir: Option<String>,
    /// Where `dir = ...` is, for problems with it found later (a clash with another
    /// stage's files).
    pub dir_span: Option<Span>,
}

/// A syntactically valid pipeline file; call [`ParsedPipeline::resolve`] next.
#[derive(Clone, Debug)]
pub struct ParsedPipeline {
    pub(crate) file: String,
    pub(crate) source: String,
    pub(crate) base_dir: PathBuf,
    /// Folder a relative `[project] output` is resolved against (`None`: `base_dir`).
    pub(crate) out_base: Option<PathBuf>,
    /// Where `[project] output` was written, if it was.
    pub(crate) output_span: Option<Span>,
    pub(crate) project: ProjectConfig,
    pub(crate) stages: Vec<ParsedStage>,
    /// Structural problems found while parsing; reported by `resolve` together with
    /// its own, so one check shows every mistake in the file.
    pub(crate) pending: Diagnostics,
}

impl ParsedPipeline {
    /// The file name used in diagnostics.
    pub fn file(&self) -> &str {
        &self.file
    }
    pub fn source(&self) -> &str {
        &self.source
    }
    /// Folder that relative paths (inputs, output folder) are resolved against.
    pub fn base_dir(&self) -> &Path {
        &self.base_dir
    }
    pub fn project(&self) -> &ProjectConfig {
        &self.project
    }
    pub fn stage_count(&self) -> usize {
        self.stages.len()
    }
    /// Resolve relative paths against `dir` instead of the file's folder (for a
    /// compiled-in config that should behave as if it lived in the working directory).
    pub fn with_base_dir(mut self, dir: impl Into<PathBuf>) -> Self {
        self.base_dir = dir.into();
        self
    }
    /// Resolve a relative `[project] output` against `dir` instead of the config's
    /// folder. `cpmesh run` passes the current folder, so that a config in a source
    /// tree never writes into it.
    pub fn with_output_base(mut self, dir: impl Into<PathBuf>) -> Self {
        self.out_base = Some(dir.into());
        self
    }
}

impl Pipeline {
    /// Read and parse a pipeline file; relative paths are resolved against its folder.
    pub fn parse_file(path: impl AsRef<Path>) -> Result<ParsedPipeline, Diagnostics> {
        let path = path.as_ref();
        let name = path.display().to_string();
        match std::fs::read_to_string(path) {
            Ok(src) => Self::parse(&src, &name),
            Err(e) => {
                let mut d = Diagnostics::new();
                d.push(Diagnostic::global(
                    &name,
                    format!("cannot read pipeline file: {e}"),
                ));
                d.into_err()
            }
        }
    }

    /// Parse pipeline text. `file_name` is used in diagnostics, and its folder (or `.`)
    /// is the base for relative paths.
    ///
    /// Fails on TOML syntax errors (all of them, with locations). Mistakes in the
    /// file's structure (unknown keys in `[project]` or `[[stage]]`, wrong types of
    /// `run`/`id`/`inputs`) are collected too but reported by
    /// [`resolve`](ParsedPipeline::resolve), merged in source order with its own
    /// findings, so that a single `cpmesh check` lists every problem.
    pub fn parse(source: &str, file_name: &str) -> Result<ParsedPipeline, Diagnostics> {
        let mut diags = Diagnostics::new();
        let at = |span: Span, msg: String| Diagnostic::at(file_name, source, span, msg);

        let (doc, syntax) = DeTable::parse_recoverable(source);
        if !syntax.is_empty() {
            for e in syntax {
                let span = e.span().unwrap_or(0..0);
                diags.push(at(span, format!("TOML syntax: {}", e.message().trim_end())));
            }
            return diags.into_err();
        }
        let mut conv = Vec::new();
        let top = convert_table(doc.get_ref(), &mut conv);
        for e in conv {
            diags.push(at(e.span, e.message));
        }

        let path = Path::new(file_name);
        let base_dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "pipeline".into());

        for (k, _) in &top.entries {
            if !TOP_KEYS.contains(&k.name.as_str()) {
                diags.push(
                    at(
                        k.span.clone(),
                        format!(
                            "unknown top-level key `{}`{}",
                            k.name,
                            did_you_mean(&k.name, TOP_KEYS.iter().copied())
                        ),
                    )
                    .with_help(format!("expected {}", list(TOP_KEYS.iter().copied()))),
                );
            }
        }

        let (project, output_span) = parse_project(top.get("project"), &stem, &mut diags, &at);

        let mut stages = Vec::new();
        match top.get("stage") {
            None => diags.push(Diagnostic::global(
                file_name,
                "the pipeline has no stages; add one with [[stage]] and run = \"<stage name>\"",
            )),
            Some(SValue {
                val: Val::Array(items),
                ..
            }) => {
                for item in items {
                    match &item.val {
                        Val::Table(t) => {
                            if let Some(s) = parse_stage(item.span.clone(), t, &mut diags, &at) {
                                stages.push(s);
                            }
                        }
                        other => diags.push(at(
                            item.span.clone(),
                            format!(
                                "expected a table for each stage, found {}",
                                other.type_name()
                            ),
                        )),
                    }
                }
            }
            Some(v) => diags.push(
                at(
                    v.span.clone(),
                    format!(
                        "`stage` must be an array of tables, found {}",
                        v.val.type_name()
                    ),
                )
                .with_help("write each stage as a [[stage]] table"),
            ),
        }

        Ok(ParsedPipeline {
            file: file_name.to_string(),
            source: source.to_string(),
            base_dir,
            out_base: None,
            output_span,
            project,
            stages,
            pending: diags,
        })
    }
}

fn expect_str<'a>(
    v: &'a SValue,
    what: &str,
    diags: &mut Diagnostics,
    at: &impl Fn(Span, String) -> Diagnostic,
) -> Option<&'a str> {
    match &v.val {
        Val::Str(s) => Some(s),
        other => {
            diags.push(at(
                v.span.clone(),
                format!("{what}: expected a string, found {}", other.type_name()),
            ));
            None
        }
    }
}

/// `YYYY-MM-DD` with a month 1..12 and a day that month has.
fn is_iso_date(s: &str) -> bool {
    let b = s.as_bytes();
    if b.len() != 10 || b[4] != b'-' || b[7] != b'-' {
        return false;
    }
    let num = |r: std::ops::Range<usize>| s.get(r)?.parse::<u32>().ok();
    let (Some(y), Some(m), Some(d)) = (num(0..4), num(5..7), num(8..10)) else {
        return false;
    };
    let leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    let days = match m {
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        4 | 6 | 9 | 11 => 30,
        2 if leap => 29,
        2 => 28,
        _ => return false,
    };
    (1..=days).contains(&d)
}

/// `YYYY-MM-DD` of day `days` since 1970-01-01 (proleptic Gregorian; H. Hinnant's
/// civil_from_days).
fn civil_date(days: i64) -> String {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

#[cfg(test)]
mod date_tests {
    use super::*;

    #[test]
    fn iso_dates_are_checked_by_calendar() {
        assert!(is_iso_date("2026-03-01") && is_iso_date("2024-02-29"));
        for bad in [
            "2026-3-01",
            "2026-13-01",
            "2025-02-29",
            "2026-04-31",
            "01.03.2026",
            "2026-03-01x",
        ] {
            assert!(!is_iso_date(bad), "{bad}");
        }
    }

    #[test]
    fn civil_date_of_known_days() {
        assert_eq!(civil_date(0), "1970-01-01");
        // 2000-03-01 (after a century leap day) and 2026-12-25.
        assert_eq!(civil_date(11_017), "2000-03-01");
        assert_eq!(civil_date(20_812), "2026-12-25");
        assert_eq!(civil_date(-1), "1969-12-31");
    }
}

fn parse_project(
    v: Option<&SValue>,
    stem: &str,
    diags: &mut Diagnostics,
    at: &impl Fn(Span, String) -> Diagnostic,
) -> (ProjectConfig, Option<Span>) {
    let mut p = ProjectConfig {
        name: stem.to_string(),
        units: "mm".into(),
        export_units: "mm".into(),
        output: String::new(),
        description: None,
        revision: None,
        date: None,
    };
    let mut output = None;
    let mut output_span = None;
    match v {
        None => {}
        Some(SValue {
            val: Val::Table(t), ..
        }) => {
            // A misspelt `unit` is reported as an unknown key with its did-you-mean.
            let names_units = |k: &str| k == "units" || !did_you_mean(k, ["units"]).is_empty();
            if !t.entries.iter().any(|(k, _)| names_units(&k.name)) {
                diags.push(
                    at(
                        v.map_or(0..0, |v| v.span.clone()),
                        "[project] has no `units`: every bare length in the config and every length in the output is in this unit, so it must be said".into(),
                    )
                    .with_help(format!(
                        "add `units = \"m\"` (or one of {}) to [project]",
                        list(UNITS.iter().copied())
                    )),
                );
            }
            for (k, v) in &t.entries {
                // Only documented keys reach their handler (CONFIG.md lists every key).
                match documented(PROJECT_KEYS, &k.name) {
                    "name" => {
                        if let Some(s) = expect_str(v, "project.name", diags, at) {
                            let ok =
                                !s.is_empty() && s != "." && s != ".." && !s.contains(['/', '\\']);
                            if ok {
                                p.name = s.to_string();
                            } else {
                                diags.push(at(
                                    v.span.clone(),
                                    format!(
                                        "project.name `{s}` must be a non-empty name without path separators"
                                    ),
                                ));
                            }
                        }
                    }
                    key @ ("units" | "export_units") => {
                        let what = format!("project.{key}");
                        if let Some(s) = expect_str(v, &what, diags, at) {
                            if UNITS.contains(&s) {
                                if key == "units" {
                                    p.units = s.to_string();
                                } else {
                                    p.export_units = s.to_string();
                                }
                            } else {
                                diags.push(
                                    at(
                                        v.span.clone(),
                                        format!(
                                            "unknown {key} `{s}`{}",
                                            did_you_mean(s, UNITS.iter().copied())
                                        ),
                                    )
                                    .with_help(format!(
                                        "expected one of {}",
                                        list(UNITS.iter().copied())
                                    )),
                                );
                            }
                        }
                    }
                    "output" => {
                        if let Some(s) = expect_str(v, "project.output", diags, at) {
                            if s.is_empty() {
                                diags.push(at(
                                    v.span.clone(),
                                    "project.output must not be empty".into(),
                                ));
                            } else {
                                output = Some(s.to_string());
                                output_span = Some(v.span.clone());
                            }
                        }
                    }
                    "description" => {
                        if let Some(s) = expect_str(v, "project.description", diags, at) {
                            p.description = Some(s.to_string());
                        }
                    }
                    "revision" => {
                        if let Some(s) = expect_str(v, "project.revision", diags, at) {
                            p.revision = Some(s.to_string());
                        }
                    }
                    "date" => {
                        if let Some(s) = expect_str(v, "project.date", diags, at) {
                            if is_iso_date(s) {
                                p.date = Some(s.to_string());
                            } else {
                                diags.push(
                                    at(v.span.clone(), format!("project.date `{s}` is not a date"))
                                        .with_help("write it as YYYY-MM-DD, e.g. \"2026-03-01\""),
                                );
                            }
                        }
                    }
                    _ => diags.push(
                        at(
                            k.span.clone(),
                            format!(
                                "unknown key `{}` in [project]{}",
                                k.name,
                                did_you_mean(&k.name, names(PROJECT_KEYS))
                            ),
                        )
                        .with_help(format!("expected {}", list(names(PROJECT_KEYS)))),
                    ),
                }
            }
        }
        Some(v) => diags.push(at(
            v.span.clone(),
            format!("[project] must be a table, found {}", v.val.type_name()),
        )),
    }
    p.output = output.unwrap_or_else(|| format!("out/{}", p.name));
    (p, output_span)
}

fn parse_stage(
    span: Span,
    t: &STable,
    diags: &mut Diagnostics,
    at: &impl Fn(Span, String) -> Diagnostic,
) -> Option<ParsedStage> {
    let mut run = None;
    let mut id = None;
    let mut inputs = Vec::new();
    let mut options = STable::default();
    let mut dir = None;
    let mut dir_span = None;
    for (k, v) in &t.entries {
        match documented(STAGE_KEYS, &k.name) {
            "dir" => {
                if let Some(s) = expect_str(v, "stage `dir`", diags, at) {
                    let trimmed = s.trim_end_matches('/');
                    match crate::names::check_relative_path(trimmed) {
                        Ok(()) => {
                            dir = Some(trimmed.to_string());
                            dir_span = Some(v.span.clone());
                        }
                        Err(why) => diags.push(at(
                            v.span.clone(),
                            format!("stage dir `{}` {why}", s.escape_debug()),
                        )),
                    }
                }
            }
            "run" => {
                if let Some(s) = expect_str(v, "stage `run`", diags, at) {
                    run = Some(Located {
                        value: s.to_string(),
                        span: v.span.clone(),
                    });
                }
            }
            "id" => {
                if let Some(s) = expect_str(v, "stage `id`", diags, at) {
                    let ok = !s.is_empty()
                        && s.chars()
                            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
                    if ok {
                        id = Some(Located {
                            value: s.to_string(),
                            span: v.span.clone(),
                        });
                    } else {
                        diags.push(at(
                            v.span.clone(),
                            format!("stage id `{s}` must be non-empty letters, digits, `_` or `-`"),
                        ));
                    }
                }
            }
            "inputs" => match &v.val {
                Val::Table(it) => {
                    for (slot, target) in &it.entries {
                        // A list slot takes several outputs: `parts = ["a", "b.plates"]`,
                        // one entry each (resolve refuses several for a single slot).
                        let targets = match &target.val {
                            Val::Array(items) => items.iter().collect(),
                            _ => vec![target],
                        };
                        for t in targets {
                            if let Some(s) =
                                expect_str(t, &format!("input `{}`", slot.name), diags, at)
                            {
                                inputs.push((
                                    slot.clone(),
                                    Located {
                                        value: s.to_string(),
                                        span: t.span.clone(),
                                    },
                                ));
                            }
                        }
                    }
                }
                other => diags.push(
                    at(
                        v.span.clone(),
                        format!(
                            "stage `inputs` must be a table, found {}",
                            other.type_name()
                        ),
                    )
                    .with_help("write inputs = { mesh = \"<stage id>\" }"),
                ),
            },
            "options" => match &v.val {
                Val::Table(ot) => options = ot.clone(),
                other => diags.push(
                    at(
                        v.span.clone(),
                        format!(
                            "stage `options` must be a table, found {}",
                            other.type_name()
                        ),
                    )
                    .with_help("write the options under [stage.options]"),
                ),
            },
            _ => diags.push(
                at(
                    k.span.clone(),
                    format!(
                        "unknown key `{}` in [[stage]]{}",
                        k.name,
                        did_you_mean(&k.name, names(STAGE_KEYS))
                    ),
                )
                .with_help(format!(
                    "expected {}; a stage's own options go under [stage.options]",
                    list(names(STAGE_KEYS))
                )),
            ),
        }
    }
    match run {
        Some(run) => Some(ParsedStage {
            span,
            run,
            id,
            inputs,
            options,
            dir,
            dir_span,
        }),
        None => {
            if t.get("run").is_none() {
                diags.push(
                    at(
                        span,
                        "stage has no `run` key naming the stage to run".into(),
                    )
                    .with_help("add run = \"<stage name>\"; `cpmesh stages` lists them"),
                );
            }
            None
        }
    }
}
