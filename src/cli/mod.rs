//! Argument parsing and the commands. Each command is a function over the library; the
//! command-line contracts are listed in the README and in `DESIGN.md`.

mod bake;
mod bench;
mod generate;
mod index;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// A workbench for opacity micromaps.
#[derive(Debug, Parser)]
#[command(name = "ommscope", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Barycentric point → micro-triangle index along the bird curve.
    Index(index::IndexArgs),
    /// Bakes a scene's masked triangles into micromaps and writes them as a container file.
    Bake(bake::BakeArgs),
    /// Bakes a scene and prints its counts and sizes.
    Stats(bake::StatsArgs),
    /// Benchmarks that print a table (or JSON) measured in one run.
    Bench(bench::BenchArgs),
    /// Writes the project's own scenes (the built-in scene, forests of leaf cards).
    Generate(generate::GenerateArgs),
}

/// Parses the arguments and runs the command; errors are printed once, here.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Index(args)) => index::run(args),
        Some(Command::Bake(args)) => bake::run_bake(args),
        Some(Command::Stats(args)) => bake::run_stats(args),
        Some(Command::Bench(args)) => bench::run(args),
        Some(Command::Generate(args)) => generate::run(args),
        None => {
            use clap::CommandFactory;
            let mut cmd = Cli::command();
            let _ = cmd.print_help();
            eprintln!("\n(the desktop app is not part of this build yet; use a subcommand)");
            Ok(ExitCode::SUCCESS)
        }
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
