//! Argument parsing and the commands. Each command is a function over the library; the
//! command-line contracts are listed in the README and in `DESIGN.md`.

mod bake;
mod bench;
mod eval;
mod generate;
mod index;
mod lines;
mod load_options;
mod render;
mod tree;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// A workbench for opacity micromaps. With no command, opens the app (on SCENE, or on the
/// built-in scene).
#[derive(Debug, Parser)]
#[command(name = "ommscope", version, about, long_about = None, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// The scene the app opens: `builtin` (the default) or a `.gltf` / `.glb` file.
    scene: Option<String>,
    /// Open the window, let the views draw the finished bake, save the window as this PNG (or
    /// .jpg / .jpeg; checked before the window opens, written atomically) and exit.
    #[arg(long, value_name = "FILE.png", value_parser = render::image_out)]
    screenshot: Option<std::path::PathBuf>,
    /// The app's tab at start: subdivision, tree, both, render or timings.
    #[arg(long, value_name = "TAB", value_parser = ommscope::app::Tab::parse)]
    view: Option<ommscope::app::Tab>,
    /// Start the app's render in A/B mode over these methods (comma-separated), one frame
    /// each; with `--screenshot`, the frame times are printed at the end.
    #[arg(long, value_name = "METHODS", value_delimiter = ',')]
    ab: Vec<ommscope::trace::Method>,
    /// The bounds the app loads scenes under (as for every command that loads a scene).
    #[command(flatten)]
    load: load_options::LoadOptions,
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
    /// Sweeps level, format, bake mode, layout and method: what accuracy costs in time
    /// (eval.json, eval.csv, PNG plots); `--scale` measures growth over generated forests.
    Eval(eval::EvalArgs),
    /// Writes the project's own scenes (the built-in scene, forests of leaf cards).
    Generate(generate::GenerateArgs),
    /// Renders one frame of a scene with an alpha-test method (GPU, or the CPU reference) to a
    /// PNG or JPEG.
    Render(render::RenderArgs),
    /// The succinct trees of one map: encode its states, or look points up through a tree.
    Tree(tree::TreeArgs),
}

/// `--screenshot FILE` can be written: checked before the window opens.
fn screenshot_target(path: Option<&std::path::Path>) -> anyhow::Result<()> {
    if let Some(path) = path {
        ommscope::output::check_target(path)?;
    }
    Ok(())
}

/// Parses the arguments and runs the command; errors are printed once, here.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Index(args)) => index::run(args),
        Some(Command::Bake(args)) => bake::run_bake(args),
        Some(Command::Stats(args)) => bake::run_stats(args),
        Some(Command::Bench(args)) => bench::run(args),
        Some(Command::Eval(args)) => eval::run(args),
        Some(Command::Generate(args)) => generate::run(args),
        Some(Command::Render(args)) => render::run(args),
        Some(Command::Tree(args)) => tree::run(args),
        None => screenshot_target(cli.screenshot.as_deref()).and_then(|()| {
            ommscope::app::run(ommscope::app::StartOptions {
                scene: cli.scene,
                screenshot: cli.screenshot,
                view: cli.view,
                ab: cli.ab,
                limits: cli.load.limits(),
            })
            .map(|()| ExitCode::SUCCESS)
        }),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
