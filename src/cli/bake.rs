//! `ommscope bake` and `ommscope stats`: bake a scene's masked triangles into micromaps.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use ommscope::micromap::bake::{LevelChoice, Mode};
use ommscope::micromap::container;
use ommscope::micromap::index::Level;
use ommscope::micromap::state::Format;
use ommscope::output;
use ommscope::scene::Scene;
use ommscope::scene::bake::{Bake, BakeSettings, DEFAULT_MAX_WORK, micromaps_for};
use ommscope::scene::size_bake;
use ommscope::scene::stats::Stats;
use ommscope::scene::write::{self, GltfKind};

/// How to bake (shared by `bake` and `stats`).
#[derive(Debug, clap::Args)]
pub struct BakeOptions {
    /// A fixed subdivision level for every triangle, 0..=12.
    #[arg(long, conflicts_with = "auto")]
    level: Option<Level>,
    /// Choose each triangle's level from its area in texels (the default).
    #[arg(long)]
    auto: bool,
    /// With --auto: target micro-triangle size, `scale × scale` texels of area.
    #[arg(long, default_value_t = 2.0)]
    scale: f32,
    /// With --auto: the deepest level allowed.
    #[arg(long, default_value = "12")]
    max_level: Level,
    /// 2 or 4 states per micro-triangle.
    #[arg(long, default_value = "4", value_parser = parse_format)]
    format: Format,
    /// exact (conservative and tight) or sampled (one test at each centroid).
    #[arg(long, default_value = "exact")]
    mode: Mode,
    #[command(flatten)]
    load: super::load_options::LoadOptions,
    /// Refuse a bake whose estimated work is past this many units (one unit: one texel square
    /// visited; an upper bound, worked out before the bake starts; `stats --json` prints a
    /// bake's estimate as `estimated_work`). 1..=2^64-1; the default is 2^36.
    #[arg(long, default_value_t = DEFAULT_MAX_WORK,
          value_parser = clap::value_parser!(u64).range(1..))]
    max_bake_work: u64,
}

fn parse_format(s: &str) -> Result<Format, String> {
    match s {
        "2" => Ok(Format::TwoState),
        "4" => Ok(Format::FourState),
        _ => Err(format!("'{s}' is not a format: expected 2 or 4 (states)")),
    }
}

impl BakeOptions {
    fn settings(&self) -> BakeSettings {
        BakeSettings {
            level: match self.level {
                Some(l) => LevelChoice::Fixed(l),
                None => LevelChoice::Auto {
                    scale: self.scale,
                    max: self.max_level,
                },
            },
            format: self.format,
            mode: self.mode,
            max_work: self.max_bake_work,
        }
    }
}

#[derive(Debug, clap::Args)]
pub struct BakeArgs {
    /// A .gltf or .glb file, or `builtin`.
    scene: String,
    #[command(flatten)]
    options: BakeOptions,
    /// Where to write: FILE.omm (the micromap container), or FILE.glb / FILE.gltf (the scene
    /// itself, copied with its micromaps in EXT_mesh_opacity_micromap; self-contained).
    /// Checked before the bake; written atomically (a failure leaves an old file as it was).
    #[arg(long, value_name = "FILE.omm|FILE.glb|FILE.gltf", value_parser = bake_out)]
    out: PathBuf,
    /// Allow --out FILE.glb/.gltf to be the input scene itself (it is replaced atomically).
    #[arg(long)]
    overwrite_input: bool,
}

#[derive(Debug, clap::Args)]
pub struct StatsArgs {
    /// A .gltf or .glb file, or `builtin`.
    scene: String,
    #[command(flatten)]
    options: BakeOptions,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Count every layout's bytes map by map as the bake goes and keep no map: for scenes
    /// whose raw maps do not fit in memory (a million leaf cards at level 10). Prints the
    /// counts, each layout's bytes and the peak memory, not the full stats.
    #[arg(long)]
    sizes_only: bool,
    /// With --sizes-only: keep a checkpoint of the counts in DIR (made if missing; one every
    /// five minutes, when the bake ends, appended), and go on from the one there if it is of
    /// the same scene and settings: a bake of hours stopped part way loses at most minutes.
    #[arg(long, requires = "sizes_only", value_name = "DIR")]
    checkpoint: Option<PathBuf>,
}

/// `bake --out` as a clap value parser: the container or glTF.
fn bake_out(s: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(s);
    output::check_extension(&path, &["omm", "glb", "gltf"]).map_err(|e| e.to_string())?;
    Ok(path)
}

/// `stats --sizes-only [--checkpoint DIR]`: [`size_bake::bake_sizes_with`] with a progress
/// bar.
fn run_sizes_only(args: &StatsArgs) -> Result<ExitCode> {
    let scene = args.options.load.open(&args.scene)?;
    if scene.file_micromaps.is_some() {
        anyhow::bail!(
            "--sizes-only bakes the scene: it carries micromaps (EXT_mesh_opacity_micromap); \
             load with --rebake to bake it anyway"
        );
    }
    let bar = ProgressBar::new(0).with_style(
        ProgressStyle::with_template("baking {bar:40} {pos}/{len} distinct inputs, {eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let never = std::sync::atomic::AtomicBool::new(false);
    let options = size_bake::SizeBakeOptions {
        sample: 0,
        checkpoint: args
            .checkpoint
            .as_ref()
            .map(ommscope::scene::size_checkpoint::Checkpointing::every_five_minutes),
    };
    let sizes = size_bake::bake_sizes_with(
        &scene,
        &args.options.settings(),
        &options,
        &|done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        },
        &never,
    );
    bar.finish_and_clear();
    let sizes = sizes.with_context(|| format!("baking scene '{}'", args.scene))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&sizes)?);
    } else {
        print!("{}", sizes.table());
    }
    Ok(ExitCode::SUCCESS)
}

/// Loads and bakes with a progress bar on standard error.
fn load_and_bake(spec: &str, options: &BakeOptions) -> Result<(Scene, Bake)> {
    let scene = options.load.open(spec)?;
    let total = scene.masked_triangles().len() as u64;
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template("baking {bar:40} {pos}/{len} triangles, {eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    if scene.file_micromaps.is_some() {
        eprintln!(
            "the scene carries micromaps (EXT_mesh_opacity_micromap): using them (--rebake bakes)"
        );
    }
    let bake = micromaps_for(&scene, &options.settings(), &|done, _| {
        if done % 64 == 0 {
            bar.set_position(done as u64);
        }
    });
    bar.finish_and_clear();
    let bake = bake.with_context(|| format!("baking scene '{spec}'"))?;
    Ok((scene, bake))
}

pub fn run_bake(args: BakeArgs) -> Result<ExitCode> {
    let gltf = GltfKind::of_path(&args.out);
    // Before any work: the output can be written and is not the scene (unless glTF with
    // --overwrite-input).
    output::check_target(&args.out)?;
    output::refuse_overwriting_input(&args.scene, &args.out, gltf.is_some(), args.overwrite_input)?;
    let (scene, bake) = load_and_bake(&args.scene, &args.options)?;
    let stats = Stats::new(&scene, &bake);
    let (bytes, what) = match gltf {
        None => (
            container::encode(&bake.micromaps),
            String::from("micromap container"),
        ),
        Some(kind) => {
            let limits = args.options.load.limits();
            let written =
                write::with_micromaps(&args.scene, &limits, &scene, &bake.micromaps, kind)
                    .with_context(|| format!("writing {}", args.out.display()))?;
            for w in &written.warnings {
                eprintln!("warning: {w}");
            }
            let what = format!(
                "glTF with EXT_mesh_opacity_micromap: {} micromap triangles on {} primitives",
                written.records, written.primitives
            );
            (written.bytes, what)
        }
    };
    output::write_bytes_atomic(&args.out, &bytes)?;
    eprintln!(
        "wrote {} ({} bytes, {what}): {} masked triangles, {} unique micromaps, {} special, {:.3} s",
        args.out.display(),
        bytes.len(),
        stats.masked_triangles,
        stats.unique_micromaps,
        stats.special_triangles.total(),
        stats.bake_seconds
    );
    Ok(ExitCode::SUCCESS)
}

pub fn run_stats(args: StatsArgs) -> Result<ExitCode> {
    if args.sizes_only {
        return run_sizes_only(&args);
    }
    let (scene, bake) = load_and_bake(&args.scene, &args.options)?;
    let stats = Stats::new(&scene, &bake);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&stats)?);
    } else {
        print!("{}", stats.table());
    }
    Ok(ExitCode::SUCCESS)
}
