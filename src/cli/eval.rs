//! `ommscope eval SCENE [--out DIR] [--quick]` and `ommscope eval --scale`: what accuracy
//! costs in time (`ommscope::eval`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use ommscope::eval::{self, Options, Progress, layout_scale, scale};
use ommscope::micromap::bake::LevelChoice;
use ommscope::micromap::index::Level;
use ommscope::tracer::Backend;

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// A .gltf / .glb file, or `builtin` (not needed with --scale).
    scene: Option<String>,
    /// Directory for eval.json, eval.csv and the PNG plots (created if missing; checked before
    /// the sweep; each file is replaced atomically).
    #[arg(long, default_value = "eval")]
    out: PathBuf,
    /// The reduced sweep: auto and levels 3, 5, 7, 9, one lossy budget, 200×150 frames.
    #[arg(long)]
    quick: bool,
    /// Instead of a sweep, measure bake time, memory and frame time against the number of
    /// leaf cards of generated forests (10^3, 10^4, 10^5): scale.json, scale.csv, scale_*.png.
    #[arg(long)]
    scale: bool,
    /// With --scale, add a forest of 10^6 cards (about 2.6 M triangles; several GB).
    #[arg(long, requires = "scale")]
    huge: bool,
    /// With --scale: instead of frames, every layout's bytes, the bake time and the peak
    /// memory over forests, levels and thread counts, by the size-only bake (no raw map kept):
    /// layout_scale.json, layout_scale.csv, layout_scale_*.png, and a table on stdout.
    #[arg(long, requires = "scale")]
    layouts: bool,
    /// With --scale: comma-separated card counts (default 1000,10000 with --layouts, else
    /// 1000,10000,100000).
    #[arg(long, requires = "scale")]
    cards: Option<String>,
    /// With --scale: distinct leaf sprites of the forests (`generate forest --variety`: every
    /// card its own maps), or 0 for the plain forest (one leaf for every card). Default: 256
    /// with --layouts, the plain forest without.
    #[arg(long, requires = "scale")]
    variety: Option<usize>,
    /// With --scale --layouts: comma-separated thread counts, each a run (default 1,2).
    #[arg(long, requires = "layouts")]
    threads: Option<String>,
    /// With --scale --layouts: keep each point's checkpoint in a folder of DIR (one every five
    /// minutes, appended), so that a run stopped part way goes on from where each point was
    /// when started again with the same options; finished points are read back, not baked.
    #[arg(long, requires = "layouts", value_name = "DIR")]
    checkpoint: Option<PathBuf>,
    /// With --scale --layouts: bake nothing; merge the `layout_scale.json` of earlier runs
    /// (comma-separated, or the flag given again) into one report, table and plots in --out.
    /// Their forests (variety, seed, format) and machine must agree; a point given twice is
    /// taken from the later file.
    #[arg(
        long,
        requires = "layouts",
        value_name = "JSON",
        value_delimiter = ',',
        conflicts_with_all = ["cards", "threads", "levels", "checkpoint", "variety"]
    )]
    merge: Vec<PathBuf>,
    /// Frame size, WIDTHxHEIGHT, each side 1..=16384 (default 320x240, --quick 200x150).
    #[arg(long, value_parser = super::render::size_arg)]
    size: Option<(u32, u32)>,
    /// Timed frames per render, 1..=100000.
    #[arg(long, value_parser = super::bench::count(1, super::bench::MAX_FRAMES))]
    frames: Option<usize>,
    /// Comma-separated level choices instead of the sweep's (`auto`, 0..=12), e.g. `auto,4,8`.
    #[arg(long)]
    levels: Option<String>,
    /// Comma-separated lossy budgets in percent of each map's micro-triangles, e.g. `1,5`.
    #[arg(long)]
    budgets: Option<String>,
    /// Trace with the CPU reference tracer instead of the GPU.
    #[arg(long)]
    cpu: bool,
    #[command(flatten)]
    load: super::load_options::LoadOptions,
}

/// A comma-separated list of counts for `flag`.
fn parse_counts(flag: &str, s: &str) -> Result<Vec<usize>> {
    s.split(',')
        .map(|t| {
            t.trim()
                .parse::<usize>()
                .map_err(|e| anyhow::anyhow!("{flag}: '{t}' is not a count: {e}"))
        })
        .collect()
}

/// `eval --scale --layouts --merge`.
fn merge_layout_scale(args: &EvalArgs) -> Result<ExitCode> {
    use ommscope::eval::layout_merge;
    prepare_out(&args.out)?;
    layout_merge::check_not_an_input(&args.out, &args.merge)?;
    let reports = args
        .merge
        .iter()
        .map(|p| Ok((p.clone(), layout_merge::read_report(p)?)))
        .collect::<Result<Vec<_>, eval::EvalError>>()?;
    let merged = layout_merge::merge_reports(&reports)?;
    for r in &merged.replaced {
        println!(
            "{} cards, level {}, {} thread(s): from {} (over {})",
            r.cards,
            r.level,
            r.threads,
            r.kept.display(),
            r.dropped.display()
        );
    }
    let written = layout_scale::write_layout_scale_outputs(&merged.report, &args.out)?;
    println!(
        "{} points of {} reports, on {}",
        merged.report.points.len(),
        reports.len(),
        merged.report.machine
    );
    print!("{}", layout_scale::table(&merged.report));
    for w in written {
        println!("wrote {}", w.display());
    }
    for f in &merged.report.failures {
        eprintln!(
            "failed in its run: {} cards, level {}, {} thread(s): {}",
            f.cards, f.level, f.threads, f.error
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `eval --scale --layouts`.
fn run_layout_scale(
    args: &EvalArgs,
    bar: &ProgressBar,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<ExitCode> {
    prepare_out(&args.out)?;
    let mut options = layout_scale::LayoutScaleOptions::new();
    if let Some(c) = &args.cards {
        options.cards = parse_counts("--cards", c)?;
    }
    if let Some(t) = &args.threads {
        options.threads = parse_counts("--threads", t)?;
    }
    if let Some(l) = &args.levels {
        options.levels = parse_levels(l)?;
    }
    if let Some(v) = args.variety {
        options.variety = (v > 0).then_some(v);
    }
    options.checkpoint = args.checkpoint.clone();
    // Written after every point (atomically), so that a long run stopped or failed late keeps
    // the points it measured.
    let report = layout_scale::run_layout_scale_with(&options, progress, &mut |so_far| {
        layout_scale::write_layout_scale_outputs(so_far, &args.out).map(|_| ())
    })?;
    bar.finish_and_clear();
    let written = layout_scale::write_layout_scale_outputs(&report, &args.out)?;
    println!(
        "layouts over {:?} cards (variety {}), levels {:?}, threads {:?}, on {}, in {:.1} s",
        report.options.cards,
        report
            .options
            .variety
            .map_or("none".to_owned(), |v| v.to_string()),
        report
            .options
            .levels
            .iter()
            .map(layout_scale::level_name)
            .collect::<Vec<_>>(),
        report.options.threads,
        report.machine,
        report.seconds
    );
    print!("{}", layout_scale::table(&report));
    for w in written {
        println!("wrote {}", w.display());
    }
    // Every point that could be measured is written; a failed one fails the command.
    for f in &report.failures {
        eprintln!(
            "error: {} cards, level {}, {} thread(s): {}",
            f.cards, f.level, f.threads, f.error
        );
    }
    Ok(if report.failures.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// Parses `--levels`.
fn parse_levels(s: &str) -> Result<Vec<LevelChoice>> {
    s.split(',')
        .map(|t| match t.trim() {
            "auto" => Ok(LevelChoice::default()),
            n => Ok(LevelChoice::Fixed(n.parse::<Level>().map_err(|e| {
                anyhow::anyhow!("--levels: '{n}' is not auto or a level 0..=12: {e}")
            })?)),
        })
        .collect()
}

/// Parses `--budgets` (percent) into fractions.
fn parse_budgets(s: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(|t| {
            let p: f64 = t
                .trim()
                .trim_end_matches('%')
                .parse()
                .with_context(|| format!("--budgets: '{t}' is not a percentage"))?;
            if !(0.0..=100.0).contains(&p) {
                bail!("--budgets: {p}% is not in 0..=100");
            }
            Ok(p / 100.0)
        })
        .collect()
}

/// Makes `dir` (and its parents), or says why it cannot be the output directory.
pub fn prepare_out(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!("--out {}: is a file, not a directory", dir.display());
    }
    std::fs::create_dir_all(dir)
        .with_context(|| format!("--out {}: cannot create the directory", dir.display()))?;
    // Fail now, not after the sweep, when the directory cannot be written (asked of the
    // file system, without creating a file).
    ommscope::output::check_folder(dir)
        .map_err(|why| anyhow::anyhow!("--out {}: {why}", dir.display()))
}

fn bar() -> ProgressBar {
    let bar = ProgressBar::new(1);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:32}] {pos}/{len} {wide_msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

pub fn run(args: EvalArgs) -> Result<ExitCode> {
    let tracer = if args.cpu { Backend::Cpu } else { Backend::Gpu };
    let size = args.size;
    let bar = bar();
    let progress = |p: &Progress| {
        bar.set_length(p.total as u64);
        bar.set_position(p.done as u64);
        bar.set_message(p.label.clone());
    };
    if args.scale && args.layouts {
        if args.scene.is_some() {
            bail!("--scale generates its own forests: give no SCENE");
        }
        if !args.merge.is_empty() {
            return merge_layout_scale(&args);
        }
        return run_layout_scale(&args, &bar, &progress);
    }
    if args.scale {
        if args.scene.is_some() {
            bail!("--scale generates its own forests: give no SCENE");
        }
        prepare_out(&args.out)?;
        let mut options = scale::ScaleOptions::new(args.huge);
        options.tracer = tracer;
        options.variety = args.variety.filter(|&v| v > 0);
        if let Some(c) = &args.cards {
            options.cards = parse_counts("--cards", c)?;
        }
        if let Some(s) = size {
            options.size = s;
        }
        if let Some(f) = args.frames {
            options.frames = f;
        }
        let report = scale::run_scale(&options, &progress)?;
        bar.finish_and_clear();
        let written = scale::write_scale_outputs(&report, &args.out)?;
        println!(
            "scaling over {:?} cards on {} in {:.1} s",
            report.options.cards, report.device, report.seconds
        );
        println!(
            "| cards | method | bake ms | bytes | frame ms | blob bytes (bindings) | any-hits/frame |"
        );
        println!("| ---: | --- | ---: | ---: | ---: | ---: | ---: |");
        for p in &report.points {
            println!(
                "| {} | {} | {} | {} | {:.2} | {} ({}) | {:.0} |",
                p.cards,
                p.method,
                p.bake_ms.map_or("—".to_owned(), |b| format!("{b:.1}")),
                p.memory_bytes,
                p.frame_ms,
                p.blob_bytes,
                p.blob_bindings,
                p.anyhit_per_frame
            );
        }
        for w in written {
            println!("wrote {}", w.display());
        }
        // Every point that could be measured is written; a failed one fails the command.
        for f in &report.failures {
            eprintln!("error: {} cards, {}: {}", f.cards, f.method, f.error);
        }
        return Ok(if report.failures.is_empty() {
            ExitCode::SUCCESS
        } else {
            ExitCode::FAILURE
        });
    }
    let Some(spec) = args.scene.as_deref() else {
        bail!("eval needs a SCENE (a .gltf/.glb file or `builtin`), or --scale");
    };
    // Before any work: the output folder (made if missing) can be written.
    prepare_out(&args.out)?;
    let scene = args.load.open(spec)?;
    let mut options = if args.quick {
        Options::quick()
    } else {
        Options::full()
    };
    options.tracer = tracer;
    if let Some(s) = size {
        options.size = s;
    }
    if let Some(f) = args.frames {
        options.frames = f;
    }
    if let Some(l) = &args.levels {
        options.levels = parse_levels(l)?;
    }
    if let Some(b) = &args.budgets {
        options.budgets = parse_budgets(b)?;
    }
    let report = eval::run(&scene, &options, &progress)?;
    bar.finish_and_clear();
    let written = eval::write_outputs(&report, &args.out)?;
    println!(
        "{}: {} points from {} bakes and {} renders on {} in {:.1} s",
        report.scene,
        report.points.len(),
        report.bakes,
        report.renders,
        report.device,
        report.seconds
    );
    for u in &report.unavailable {
        println!("not measured: {}", u.reason);
    }
    for w in written {
        println!("wrote {}", w.display());
    }
    Ok(ExitCode::SUCCESS)
}
