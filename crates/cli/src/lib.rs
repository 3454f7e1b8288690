//! The `cpmesh` command line as a library, so that end-to-end tests (the `tests/`
//! package) can use the same registry and commands as the binary, and a crate outside
//! this workspace can build a `cpmesh` with stages of its own ([`main_with`];
//! docs/guide/plugins.md walks through examples/plugin-example).
//!
//! ```
//! let registry = cpmesh::registry();
//! assert!(registry.get("cp.optimize").is_some());
//! // The embedded default pipeline resolves against it.
//! let parsed = cpmesh_pipeline::Pipeline::parse(cpmesh::pipeline_cmd::DEFAULT_CONFIG, "default.toml").unwrap();
//! assert!(parsed.resolve(&registry).is_ok());
//! ```

mod bench;
pub mod fuzz_entry;
mod huge_pages;
mod optimize;
mod option_flags;
pub mod pipeline_cmd;
pub mod registry;
mod remesh;
#[cfg(unix)]
mod signals;

pub use cpmesh_pipeline::Registry;
pub use huge_pages::HugePageHint;
pub use optimize::INEXACT_EXIT_CODE;
pub use registry::registry;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "cpmesh",
    version,
    about = "Circle-packing meshes and the structures derived from them",
    // Our own `help` subcommand, so that `cpmesh help --help` works like every other.
    disable_help_subcommand = true
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a pipeline (without CONFIG: the embedded default pipeline, configs/default.toml).
    Run(pipeline_cmd::RunArgs),
    /// Resolve a pipeline without running it: every mistake with file:line:col.
    Check(pipeline_cmd::CheckArgs),
    /// List every registered stage with its inputs, outputs, options, types and defaults.
    Stages(pipeline_cmd::StagesArgs),
    /// Describe the pipeline file format: [project] keys, units, wiring, output folder, ids.
    Config,
    /// Optimize a triangle mesh into a CP mesh (without INPUT: the built-in demo patch).
    Optimize(optimize::OptimizeArgs),
    /// Remesh a triangle mesh isotropically on the surface it describes (Φ), the start
    /// the CP solver needs for users' meshes.
    Remesh(remesh::RemeshArgs),
    /// Optimize every mesh of a folder as given and after --remesh (docs/notes/remeshing.md).
    RemeshTable(remesh::TableArgs),
    /// Print the Fig. 7-style benchmark table on generated inputs.
    Bench(bench::BenchArgs),
    /// Print the help of cpmesh or of one of its commands (`cpmesh help run`).
    Help(HelpArgs),
    /// One benchmark case in this process (used by `bench` to measure peak memory per case).
    #[command(hide = true)]
    BenchOne(bench::BenchOneArgs),
}

#[derive(clap::Args)]
struct HelpArgs {
    /// The command to describe; without it, cpmesh itself.
    command: Option<String>,
}

/// `cpmesh help [COMMAND]`: the same text as `--help`.
fn help(a: HelpArgs) -> ExitCode {
    use clap::CommandFactory;
    let mut cmd = Cli::command();
    // Sets each subcommand's usage name to `cpmesh <command>`.
    cmd.build();
    let target = match &a.command {
        None => &mut cmd,
        Some(name) => match cmd.find_subcommand_mut(name) {
            Some(c) => c,
            None => {
                let names: Vec<String> = Cli::command()
                    .get_subcommands()
                    .filter(|c| !c.is_hide_set())
                    .map(|c| c.get_name().to_string())
                    .collect();
                eprintln!(
                    "error: unknown command `{name}`; commands: {}",
                    names.join(", ")
                );
                return ExitCode::from(2);
            }
        },
    };
    match target.print_long_help() {
        Ok(()) => ExitCode::SUCCESS,
        Err(_) => ExitCode::from(1),
    }
}

/// The whole program: parse `std::env::args`, run the subcommand, return the exit code
/// (0 ok, 1 run failure, 2 usage, config or input error, [`INEXACT_EXIT_CODE`] `optimize`
/// wrote its best mesh but it is not an exact CP mesh, or `remesh` wrote a degenerate
/// remesh, 130 / 143 stopped by SIGINT (Ctrl-C) / SIGTERM).
pub fn main() -> ExitCode {
    main_with(|_| {})
}

/// [`main`] with more stages: `add_stages` registers them after the built-in ones
/// ([`registry`]), and `run`, `check` and `stages` see them like any other. A program
/// of one's own is then one line:
///
/// ```no_run
/// fn main() -> std::process::ExitCode {
///     cpmesh::main_with(|registry| {
///         // my_plugin::register(registry), as every plugin under plugins/ does
///         let _ = registry;
///     })
/// }
/// ```
///
/// # Panics
/// If a stage added is invalid or reuses a registered name (see
/// [`Registry::add`]): a programming error in the plugin, found on the first run.
pub fn main_with(add_stages: impl FnOnce(&mut Registry)) -> ExitCode {
    // First: the signal mask must be set before any thread starts.
    #[cfg(unix)]
    signals::install();
    let cli = Cli::parse();
    let mut registry = registry();
    add_stages(&mut registry);
    let result = match cli.command {
        Command::Run(a) => Ok(pipeline_cmd::run(a, &registry)),
        Command::Check(a) => Ok(pipeline_cmd::check(a, &registry)),
        Command::Stages(a) => Ok(pipeline_cmd::stages(a, &registry)),
        Command::Config => Ok(pipeline_cmd::config()),
        Command::Optimize(a) => optimize::run(a),
        Command::Remesh(a) => remesh::run(a),
        Command::RemeshTable(a) => remesh::table(a),
        Command::Bench(a) => bench::run(a),
        Command::BenchOne(a) => bench::run_one(a),
        Command::Help(a) => Ok(help(a)),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
