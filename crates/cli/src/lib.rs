//! The `cpmesh` command line as a library, so that end-to-end tests (the `tests/`
//! package) can use the same registry and commands as the binary.
//!
//! ```
//! let registry = cpmesh::registry();
//! assert!(registry.get("cp.optimize").is_some());
//! // The embedded default pipeline resolves against it.
//! let parsed = cpmesh_pipeline::Pipeline::parse(cpmesh::pipeline_cmd::DEFAULT_CONFIG, "default.toml").unwrap();
//! assert!(parsed.resolve(&registry).is_ok());
//! ```

mod bench;
mod optimize;
pub mod pipeline_cmd;
pub mod registry;
mod remesh;

pub use registry::registry;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "cpmesh",
    version,
    about = "Circle-packing meshes and the structures derived from them"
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
    /// Optimize a triangle mesh into a CP mesh (without INPUT: the built-in demo patch).
    Optimize(optimize::OptimizeArgs),
    /// Remesh a triangle mesh isotropically on the surface it describes (Φ), the start
    /// the CP solver needs for users' meshes.
    Remesh(remesh::RemeshArgs),
    /// Optimize every mesh of a folder as given and after --remesh: the README's table.
    RemeshTable(remesh::TableArgs),
    /// Print the Fig. 7-style benchmark table on generated inputs.
    Bench(bench::BenchArgs),
    /// One benchmark case in this process (used by `bench` to measure peak memory per case).
    #[command(hide = true)]
    BenchOne(bench::BenchOneArgs),
}

/// The whole program: parse `std::env::args`, run the subcommand, return the exit code
/// (0 ok, 1 run failure, 2 usage or config error).
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => Ok(pipeline_cmd::run(a)),
        Command::Check(a) => Ok(pipeline_cmd::check(a)),
        Command::Stages(a) => Ok(pipeline_cmd::stages(a)),
        Command::Optimize(a) => optimize::run(a),
        Command::Remesh(a) => remesh::run(a),
        Command::RemeshTable(a) => remesh::table(a),
        Command::Bench(a) => bench::run(a),
        Command::BenchOne(a) => bench::run_one(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
