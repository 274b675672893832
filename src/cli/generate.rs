//! `ommscope generate`: writes the project's own scenes (see `ommscope::scene::generate`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use ommscope::scene::generate::{self, MAX_FOREST_CARDS};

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
        /// The file to write.
        #[arg(long, value_name = "FILE", default_value = "assets/builtin.glb")]
        out: PathBuf,
    },
    /// A forest of leaf cards, one trunk per 20 cards, at constant density: DIR/forest.glb.
    Forest {
        /// Number of leaf cards (2 triangles each), 1 to 10000000.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=MAX_FOREST_CARDS as u64))]
        cards: u64,
        /// Seed of the layout: the same seed gives the same file.
        #[arg(long, value_name = "S", default_value_t = 1)]
        seed: u64,
        /// Directory to write forest.glb into (created if missing).
        #[arg(long, value_name = "DIR", default_value = ".")]
        out: PathBuf,
    },
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating directory {}", parent.display()))?;
    }
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Runs `ommscope generate`.
pub fn run(args: GenerateArgs) -> Result<ExitCode> {
    let start = Instant::now();
    match args.what {
        What::Builtin { out } => {
            let bytes = generate::builtin_glb();
            write(&out, &bytes)?;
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
        What::Forest { cards, seed, out } => {
            let cards = cards as usize;
            std::fs::create_dir_all(&out)
                .with_context(|| format!("creating directory {}", out.display()))?;
            let bytes = generate::forest_glb(cards, seed);
            let path = out.join("forest.glb");
            write(&path, &bytes)?;
            let counts = generate::forest_counts(cards);
            println!(
                "wrote {}: {} cards, {} trunks, {} triangles ({} MASK), {} bytes, seed {}, in {:.2} s",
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
