//! The `cpmesh` command line.

mod bench;
mod optimize;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "cpmesh", version, about = "Circle-packing meshes and the structures derived from them")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Optimize a triangle mesh into a CP mesh (without INPUT: the built-in demo patch).
    Optimize(optimize::OptimizeArgs),
    /// Print the Fig. 7-style benchmark table on generated inputs.
    Bench(bench::BenchArgs),
    /// One benchmark case in this process (used by `bench` to measure peak memory per case).
    #[command(hide = true)]
    BenchOne(bench::BenchOneArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Optimize(a) => optimize::run(a),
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
