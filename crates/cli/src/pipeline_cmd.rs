//! `cpmesh run`, `cpmesh check` and `cpmesh stages`: pipelines from TOML files.
//!
//! Exit codes: 0 success, 1 a stage (or reading an input, writing the output) failed,
//! 2 the config has mistakes (printed as `file:line:col: error: ...` on stderr), the
//! command line is wrong or the output folder is refused (foreign files, a link, busy).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::{Arc, Mutex};

use cpmesh_pipeline::{
    Diagnostics, ParsedPipeline, Pipeline, ProgressSink, Registry, ResolvedPipeline, RunOptions,
    StderrProgress,
};

use crate::registry::registry;

/// The embedded default pipeline (`configs/default.toml`), run by `cpmesh run`
/// without a config: an analytic patch → CP mesh → every generator, no input files.
pub const DEFAULT_CONFIG: &str = include_str!("../../../configs/default.toml");

/// The name the embedded default is reported under (diagnostics, manifest).
pub const DEFAULT_CONFIG_NAME: &str = "default.toml";

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Pipeline file; without it, the embedded default pipeline (output `out/default`
    /// in the current folder).
    pub config: Option<PathBuf>,
    /// Output folder (default: the config's `[project] output`, relative to the
    /// current folder). It is replaced as a whole when the run succeeds, and only
    /// if it is empty or a cpmesh output folder (see CONFIG.md).
    #[arg(short = 'o', long)]
    pub out: Option<PathBuf>,
    /// No progress output on stderr.
    #[arg(short, long)]
    pub quiet: bool,
    /// Print one JSON summary object on stdout (metrics, files, timing).
    #[arg(long)]
    pub json: bool,
    /// Worker threads (default: all cores). Outputs do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Replace the output folder even if it holds files that cpmesh did not write (not
    /// listed in its manifest.json); without it the run refuses and names them.
    #[arg(long)]
    pub replace_foreign: bool,
}

#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    /// Pipeline file; without it, the embedded default pipeline.
    pub config: Option<PathBuf>,
    /// The output folder `run --out` would use: checked as `run` would check it.
    #[arg(short = 'o', long)]
    pub out: Option<PathBuf>,
    /// As for `run`: files that cpmesh did not write in the output folder are no error.
    #[arg(long)]
    pub replace_foreign: bool,
}

#[derive(clap::Args, Debug)]
pub struct StagesArgs {
    /// Markdown instead of plain text (for the docs).
    #[arg(long)]
    pub markdown: bool,
}

/// Parse a pipeline file, or the embedded default (its input paths against `.`).
/// The output folder is relative to the current folder in both cases, so that a
/// config kept in a source tree never writes into it.
pub fn parse(config: Option<&Path>) -> Result<ParsedPipeline, Diagnostics> {
    let parsed = match config {
        Some(p) => Pipeline::parse_file(p)?,
        None => Pipeline::parse(DEFAULT_CONFIG, DEFAULT_CONFIG_NAME)?.with_base_dir("."),
    };
    Ok(parsed.with_output_base("."))
}

/// Parse and resolve against [`registry`]: every mistake, before anything runs.
pub fn resolve(config: Option<&Path>) -> Result<ResolvedPipeline, Diagnostics> {
    resolve_with(config, &registry())
}

/// [`resolve`] against `registry` (the built-in stages and a program's own, see
/// [`crate::main_with`]).
pub fn resolve_with(
    config: Option<&Path>,
    registry: &Registry,
) -> Result<ResolvedPipeline, Diagnostics> {
    parse(config)?.resolve(registry)
}

fn config_error(d: &Diagnostics, json: bool) -> ExitCode {
    // Display ends with the count ("2 errors").
    eprintln!("{d}; nothing was run");
    if json {
        let items: Vec<serde_json::Value> = d
            .items()
            .iter()
            .map(|x| {
                serde_json::json!({"file": x.file, "line": x.line, "column": x.column,
                "message": x.message, "help": x.help})
            })
            .collect();
        println!(
            "{}",
            serde_json::json!({"ok": false, "kind": "config", "errors": items})
        );
    }
    ExitCode::from(2)
}

/// The pipeline file format (`cpmesh config`, `crates/cli/CONFIG.md`): the
/// pipeline engine's reference and the id convention of every output file.
pub fn config_reference() -> String {
    use cpmesh_fab::id::{IdFormat, IdKind};
    let mut ids = String::from(
        "## Ids in output files\n\n\
         Every file a user sees (sheet labels, CSV tables, OBJ groups, DXF 3D models) names \
         an element by the same id: a prefix for its kind and a 1-based number, zero-padded \
         to the width of the largest number of that kind in the run (600 panels: \
         `P001` … `P600`). Sheet files are numbered the same way without a prefix \
         (`sheet_001.dxf` of 120). Messages about an input file count as that file does \
         (OBJ vertices from 1).\n\n\
         | prefix | kind | e.g. (of 600) |\n| --- | --- | --- |\n",
    );
    for k in IdKind::ALL {
        let f = IdFormat::new(k, 600);
        ids += &format!("| `{}` | {} | `{}` |\n", k.prefix(), k.describe(), f.id(41));
    }
    cpmesh_pipeline::config_reference_markdown(&ids)
}

/// `cpmesh config`.
pub fn config() -> ExitCode {
    print!("{}", config_reference());
    ExitCode::SUCCESS
}

/// `cpmesh stages`.
pub fn stages(a: StagesArgs, r: &Registry) -> ExitCode {
    if a.markdown {
        print!("{}", r.describe_markdown());
    } else {
        print!("{}", r.describe());
    }
    ExitCode::SUCCESS
}

/// `cpmesh check`.
pub fn check(a: CheckArgs, registry: &Registry) -> ExitCode {
    match resolve_with(a.config.as_deref(), registry) {
        Ok(p) => {
            print!("{}", describe_wiring(&p));
            // The output folder as `run` would find it (nothing is created or changed).
            match cpmesh_pipeline::check_output(&p, a.out.as_deref(), a.replace_foreign) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(if e.is_refusal() { 2 } else { 1 })
                }
            }
        }
        Err(d) => config_error(&d, false),
    }
}

/// What `cpmesh check` prints: the stages in order, each input slot with what it is
/// wired to (`-` for an optional slot left empty), and the output folder.
pub fn describe_wiring(p: &ResolvedPipeline) -> String {
    use std::fmt::Write as _;
    let mut out = format!(
        "{}: ok, {} stages; output {}\n",
        p.file(),
        p.stages().len(),
        p.default_out_dir().display()
    );
    for (i, s) in p.stages().iter().enumerate() {
        let _ = write!(out, "{:>3}. {} ({})", i + 1, s.id(), s.name());
        if let Some(d) = s.dir() {
            let _ = write!(out, "  dir {d}/");
        }
        out.push('\n');
        for (slot, w) in s.inputs() {
            let from = w
                .as_ref()
                .map_or_else(|| "-".to_string(), |w| w.to_string());
            let _ = writeln!(out, "       {slot} <- {from}");
        }
    }
    out
}

/// A progress bar per stage on a terminal (indicatif); plain lines otherwise.
struct BarProgress {
    bar: Mutex<Option<indicatif::ProgressBar>>,
}

impl ProgressSink for BarProgress {
    fn stage_start(&self, index: usize, total: usize, id: &str, name: &str) {
        let bar = indicatif::ProgressBar::new(0);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{prefix} {wide_bar} {pos}/{len} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar.set_prefix(format!("[{}/{total}] {name} ({id})", index + 1));
        if let Ok(mut b) = self.bar.lock() {
            *b = Some(bar);
        }
    }
    fn stage_progress(&self, _index: usize, done: u64, total: u64, message: &str) {
        if let Ok(b) = self.bar.lock()
            && let Some(b) = b.as_ref()
        {
            b.set_length(total);
            b.set_position(done);
            if message.starts_with("warning:") {
                // Above the bar, so it stays on screen when the bar is cleared.
                b.println(message);
            }
            b.set_message(message.to_string());
        }
    }
    fn stage_end(&self, index: usize, total: usize, id: &str, seconds: f64, ok: bool) {
        if let Ok(mut b) = self.bar.lock()
            && let Some(b) = b.take()
        {
            b.finish_and_clear();
        }
        let what = if ok { "done" } else { "FAILED" };
        eprintln!("[{}/{total}] {id} {what} in {seconds:.3} s", index + 1);
    }
}

/// `cpmesh run`.
pub fn run(a: RunArgs, registry: &Registry) -> ExitCode {
    let resolved = match resolve_with(a.config.as_deref(), registry) {
        Ok(p) => p,
        Err(d) => return config_error(&d, a.json),
    };
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    // The global pool can be built once per process; a second `run` in the same
    // process (tests) keeps the first pool, which the manifest then reports.
    let threads = match rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
    {
        Ok(()) => threads,
        Err(_) => rayon::current_num_threads(),
    };
    let progress: Option<Arc<dyn ProgressSink>> = if a.quiet {
        None
    } else if std::io::stderr().is_terminal() {
        Some(Arc::new(BarProgress {
            bar: Mutex::new(None),
        }))
    } else {
        Some(Arc::new(StderrProgress::new()))
    };
    let opts = RunOptions {
        out_dir: a.out.clone(),
        quiet: a.quiet,
        json: a.json,
        threads: Some(threads),
        program_version: env!("CARGO_PKG_VERSION").to_string(),
        progress,
        replace_foreign: a.replace_foreign,
    };
    match cpmesh_pipeline::run(&resolved, &opts) {
        Ok(report) => {
            if !a.quiet {
                eprint!("{}", report.summary_text());
                eprintln!(
                    "wrote {} files and {} in {:.2} s",
                    report.stages.iter().map(|s| s.files.len()).sum::<usize>()
                        + report.run_files.len(),
                    report.manifest.display(),
                    report.seconds
                );
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            let mut msg = format!("error: {e}");
            // The message already contains its direct cause; list the deeper ones.
            let mut src = std::error::Error::source(&e).and_then(|s| s.source());
            while let Some(s) = src {
                msg.push_str(&format!("\n  caused by: {s}"));
                src = s.source();
            }
            let out = a.out.clone().unwrap_or_else(|| resolved.default_out_dir());
            if e.output_untouched() {
                msg.push_str(&format!(
                    "\nthe output folder `{}` is as it was before the run",
                    out.display()
                ));
            }
            if let Some(kept) = e.kept() {
                msg.push_str(&format!(
                    "\nwhat the failed run did is kept in `{}`: {} (its log), {} (status failed, the error) and the files of the stages that ran",
                    kept.display(),
                    cpmesh_pipeline::FAILED_LOG,
                    cpmesh_pipeline::MANIFEST
                ));
            }
            eprintln!("{msg}");
            if a.json {
                println!(
                    "{}",
                    serde_json::json!({"ok": false, "kind": "run", "error": e.to_string(),
                        "kept": e.kept().map(|k| k.display().to_string())})
                );
            }
            // A refused output folder is bad usage, like a config mistake.
            ExitCode::from(if e.is_refusal() { 2 } else { 1 })
        }
    }
}
