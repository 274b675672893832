//! `ommscope generate`: writes the project's own scenes (see `ommscope::scene::generate`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use ommscope::output;
use ommscope::scene::generate::{self, FOREST_ATLAS_SIZE, MAX_FOREST_CARDS, MAX_FOREST_VARIETY};

/// Arguments of `ommscope generate`.
#[derive(Debug, clap::Args)]
pub struct GenerateArgs {
    #[command(subcommand)]
    what: What,
}

#[derive(Debug, clap::Subcommand)]
enum What {
    /// The built-in default scene: a clearing with five trees of leaf cards, a chain-link
    /// fence, a grate and a sun (about 85 KB).
    Builtin {
        /// The file to write: FILE.glb (its folder is created if missing; written atomically).
        #[arg(long, value_name = "FILE.glb", default_value = "assets/builtin.glb", value_parser = glb_out)]
        out: PathBuf,
    },
    /// A forest of leaf cards, one trunk per 20 cards, at constant density: DIR/forest.glb.
    /// Every card carries the one 256² leaf texture whole, unless --variety is given.
    Forest {
        /// Number of leaf cards (2 triangles each), 1 to 10000000.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=MAX_FOREST_CARDS as u64))]
        cards: u64,
        /// Distinct leaf sprites, 1 to 4096: procedural leaves, compound leaves and needle
        /// sprays in 2048² atlases of 64 (at least 2 atlases from 2 sprites, one MASK
        /// material each); each card shows a random part of one sprite, turned or mirrored,
        /// so the cards' micromaps differ.
        #[arg(long, value_name = "V", value_parser = clap::value_parser!(u64).range(1..=MAX_FOREST_VARIETY as u64))]
        variety: Option<u64>,
        /// Seed of the layout (and of the sprites, with --variety): the same seed gives the
        /// same file.
        #[arg(long, value_name = "S", default_value_t = 1)]
        seed: u64,
        /// Directory to write forest.glb into (created if missing; the file is written
        /// atomically).
        #[arg(long, value_name = "DIR", default_value = ".")]
        out: PathBuf,
    },
}

/// `generate builtin --out` as a clap value parser: the generator writes GLB only.
fn glb_out(s: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(s);
    output::check_extension(&path, &["glb"]).map_err(|e| e.to_string())?;
    Ok(path)
}

/// Makes `path`'s folder if missing and checks that `path` can be written, before the
/// scene is generated.
fn prepare(path: &Path) -> Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating directory {}", parent.display()))?;
    }
    Ok(output::check_target(path)?)
}

/// Runs `ommscope generate`.
pub fn run(args: GenerateArgs) -> Result<ExitCode> {
    let start = Instant::now();
    match args.what {
        What::Builtin { out } => {
            prepare(&out)?;
            let bytes = generate::builtin_glb();
            output::write_bytes_atomic(&out, &bytes)?;
            println!(
                "wrote {}: {} leaf cards, {} triangles ({} MASK), {} bytes, in {:.2} s",
                out.display(),
                generate::BUILTIN_LEAF_CARDS,
                generate::BUILTIN_TRIANGLES,
                generate::BUILTIN_MASKED_TRIANGLES,
                bytes.len(),
                start.elapsed().as_secs_f64()
            );
        }
        What::Forest {
            cards,
            variety,
            seed,
            out,
        } => {
            let cards = cards as usize;
            if out.is_file() {
                anyhow::bail!("--out {}: is a file, not a directory", out.display());
            }
            let path = out.join("forest.glb");
            prepare(&path)?;
            let (bytes, leaves) = match variety {
                None => (generate::forest_glb(cards, seed), String::new()),
                Some(variety) => {
                    let variety = variety as usize;
                    let layout = generate::ForestAtlases::new(variety)
                        .with_context(|| format!("--variety {variety}"))?;
                    let bytes = generate::varied_forest_glb(cards, variety, seed)
                        .with_context(|| format!("--cards {cards} --variety {variety}"))?;
                    let atlases = match layout.atlases {
                        1 => "1 atlas".to_owned(),
                        n => format!("{n} atlases"),
                    };
                    let leaves =
                        format!(", {variety} leaf sprites in {atlases} of {FOREST_ATLAS_SIZE}²");
                    (bytes, leaves)
                }
            };
            output::write_bytes_atomic(&path, &bytes)?;
            let counts = generate::forest_counts(cards);
            println!(
                "wrote {}: {} cards, {} trunks, {} triangles ({} MASK){leaves}, {} bytes, seed {}, in {:.2} s",
                path.display(),
                counts.cards,
                counts.trunks,
                counts.triangles,
                counts.masked_triangles,
                bytes.len(),
                seed,
                start.elapsed().as_secs_f64()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
