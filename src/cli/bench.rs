//! `ommscope bench TARGET`: measured tables, printed as Markdown or JSON.

use std::process::ExitCode;

use anyhow::Result;
use ommscope::bench::{bake, index, machine_description};
use ommscope::gpu::ray_query::Traversal;
use ommscope::scene::load;

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// What to measure: `index` (the uv2index variants), `bake` (bake throughput), or a
    /// SCENE (a .gltf/.glb file or `builtin`: frame times of the alpha-test methods).
    target: String,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Points per set, 1..=2^28 (268435456; about 20 bytes each).
    #[arg(long, default_value_t = 1 << 20, value_parser = clap::value_parser!(u64).range(1..=MAX_POINTS))]
    points: u64,
    /// Timed passes per measurement (the median is reported), 1..=1000 (`bench bake` runs at
    /// most 3 and reports the best; with `--peer`, at least that many, and more while a case
    /// has taken under half a second).
    #[arg(long, default_value_t = 7, value_parser = count(1, 1000))]
    repetitions: usize,
    /// Seed of the point sets.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Frame benchmark: `all` or a comma-separated list of methods.
    #[arg(long, default_value = "all")]
    methods: String,
    /// Frame benchmark: timed frames per method (the camera walks a fixed path), 1..=100000.
    #[arg(long, default_value_t = 30, value_parser = count(1, MAX_FRAMES))]
    frames: usize,
    /// Frame benchmark: untimed frames before them, 0..=100000.
    #[arg(long, default_value_t = 3, value_parser = count(0, MAX_FRAMES))]
    warmup: usize,
    /// Frame benchmark: image size, WIDTHxHEIGHT, each side 1..=16384.
    #[arg(long, default_value = "640x360", value_parser = super::render::size_arg)]
    size: (u32, u32),
    /// Frame benchmark: fixed bake level for the micromap methods (default automatic).
    #[arg(long)]
    level: Option<ommscope::micromap::index::Level>,
    /// Frame benchmark: `bvh` (our BVH, default), `rq` (the driver's, through ray queries) or
    /// `both` (each method with each, and the rq/bvh ratio).
    #[arg(long, default_value = "bvh")]
    traversal: String,
    /// `bench bake`: bake the same triangles with a peer baker too and compare times and
    /// states: `meshopt` (meshoptimizer's opacity-map rasterizer; in builds with the default
    /// feature `peer-meshopt`). With --json, one array of rows.
    #[arg(long)]
    peer: Option<String>,
    /// `bench bake --peer`: also every distinct masked triangle of SCENE (a .gltf/.glb file
    /// or `builtin`) that meshoptimizer's rules cover (cutoff 0.5, bilinear, UVs inside
    /// [0, 1]); what is left out is listed on stderr.
    #[arg(long)]
    scene: Option<String>,
    /// `bench bake --peer`: subdivision levels, comma-separated, each 0..=12 (default
    /// 4,6,8,10,12).
    #[arg(long, value_delimiter = ',')]
    levels: Vec<ommscope::micromap::index::Level>,
    /// `bench bake --peer`: threads of both bakers, 1..=1024, comma-separated (default 1);
    /// with several (`--threads 1,2`), each case is measured with each, alternating, and the
    /// rows say what the threads give against one.
    #[arg(long, value_delimiter = ',', value_parser = count(1, 1024))]
    threads: Vec<usize>,
    /// Frame benchmark: the tracers, comma-separated: `gpu` (the wgpu compute tracer,
    /// default), `cpu` (the CPU reference, bit-identical images), or `gpu,cpu` (both in one
    /// run, with the cpu/gpu ratio).
    #[arg(long, value_delimiter = ',', default_value = "gpu")]
    tracer: Vec<ommscope::tracer::Backend>,
    /// Frame benchmark: the effects simulated, `auto` (what the scene calls for, default),
    /// `none`, or a comma list of alpha-test, blend, transmission; several sets separated by
    /// `;` measure each (`--effects 'alpha-test;auto'`: what blending and transmission cost).
    #[arg(long, default_value = "auto")]
    effects: String,
}

/// The most points per set: 2^28. Memory is about 20 bytes a point (two sets of `[f32; 2]`
/// and the reference indices), 5 GiB at this bound.
const MAX_POINTS: u64 = 1 << 28;

/// The most timed (or warm-up) frames per method.
pub const MAX_FRAMES: u64 = 100_000;

/// A clap value parser for a count in `min..=max`.
pub fn count(min: u64, max: u64) -> clap::builder::RangedU64ValueParser<usize> {
    clap::builder::RangedU64ValueParser::<usize>::new().range(min..=max)
}

pub fn run(args: BenchArgs) -> Result<ExitCode> {
    match (&args.peer, args.target.as_str()) {
        (Some(_), "bake") => return peer::run(&args),
        (Some(_), target) => {
            anyhow::bail!("--peer compares bakers: it goes with `bench bake`, not `bench {target}`")
        }
        (None, _)
            if args.scene.is_some() || !args.levels.is_empty() || !args.threads.is_empty() =>
        {
            anyhow::bail!("--scene, --levels and --threads belong to `bench bake --peer meshopt`")
        }
        (None, _) => {}
    }
    match args.target.as_str() {
        "index" => {
            let config = index::Config {
                points: args.points as usize,
                repetitions: args.repetitions,
                seed: args.seed,
                ..index::Config::default()
            };
            let rows = index::run(&config, |label| eprintln!("measuring {label}"));
            if args.json {
                let doc = serde_json::json!({
                    "benchmark": "index",
                    "config": config,
                    "machine": machine_description(),
                    "rows": rows,
                });
                println!("{}", serde_json::to_string_pretty(&doc)?);
            } else {
                println!("machine: {}", machine_description());
                print!("{}", index::table(&rows));
            }
            Ok(ExitCode::SUCCESS)
        }
        "bake" => {
            let builtin = load::open("builtin")?;
            let lamp = concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../shared/scenes/StainedGlassLamp/StainedGlassLamp.gltf"
            );
            let flowers = concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../shared/scenes/GlassVaseFlowers/GlassVaseFlowers.gltf"
            );
            let largest = load::open(lamp).ok();
            let flowers = load::open(flowers).ok();
            // The quad's alpha: the foliage texture of GlassVaseFlowers, thresholded (procedural
            // blobs when the shared scenes are absent).
            let quad_texture = flowers
                .as_ref()
                .and_then(|s| s.textures.iter().find(|t| t.has_alpha));
            let cases = bake::default_cases(builtin, largest, quad_texture);
            let rows = bake::run(&cases, args.repetitions.clamp(1, 3), |label| {
                eprintln!("measuring {label}")
            });
            if args.json {
                let doc = serde_json::json!({ "benchmark": "bake", "machine": machine_description(), "rows": rows });
                println!("{}", serde_json::to_string_pretty(&doc)?);
            } else {
                println!("machine: {}", machine_description());
                print!("{}", bake::table(&rows));
            }
            Ok(ExitCode::SUCCESS)
        }
        scene => super::render::run_bench(super::render::FrameBench {
            scene: scene.to_owned(),
            methods: args.methods,
            frames: args.frames,
            warmup: args.warmup,
            size: args.size,
            level: args.level,
            json: args.json,
            effects: args
                .effects
                .split(';')
                .map(ommscope::trace::EffectsChoice::parse)
                .collect::<Result<_, _>>()
                .map_err(anyhow::Error::msg)?,
            traversals: match args.traversal.as_str() {
                "both" => vec![Traversal::Bvh, Traversal::Rq],
                one => vec![one.parse::<Traversal>()?],
            },
            backends: {
                // Each tracer once, in the order given.
                let mut b = Vec::new();
                for t in &args.tracer {
                    if !b.contains(t) {
                        b.push(*t);
                    }
                }
                b
            },
        }),
    }
}

/// `bench bake --peer NAME`.
#[cfg(feature = "peer-meshopt")]
mod peer {
    use std::process::ExitCode;

    use anyhow::{Context, Result};
    use ommscope::bench::{bake_peer, machine_description};
    use ommscope::micromap::index::Level;
    use ommscope::scene::load;

    use super::BenchArgs;

    pub fn run(args: &BenchArgs) -> Result<ExitCode> {
        match args.peer.as_deref() {
            Some("meshopt") => {}
            other => anyhow::bail!(
                "unknown peer baker '{}': the one peer is meshopt",
                other.unwrap_or_default()
            ),
        }
        let mut levels: Vec<Level> = Vec::new();
        let given = if args.levels.is_empty() {
            bake_peer::DEFAULT_LEVELS
                .iter()
                .map(|&l| Level::new(l))
                .collect::<Result<Vec<_>, _>>()?
        } else {
            args.levels.clone()
        };
        for l in given {
            if !levels.contains(&l) {
                levels.push(l);
            }
        }
        let mut cases = bake_peer::quad_cases(&levels);
        if let Some(spec) = &args.scene {
            let scene = load::open(spec).with_context(|| format!("loading scene '{spec}'"))?;
            let (scene_cases, left_out) = bake_peer::scene_cases(&scene, &levels);
            if scene_cases.is_empty() {
                eprintln!("scene '{spec}': no masked triangle is covered by meshoptimizer's rules");
            }
            for l in &left_out {
                eprintln!(
                    "left out: {} ({} triangles): {}",
                    l.what, l.triangles, l.reason
                );
            }
            cases.extend(scene_cases);
        }
        let threads = if args.threads.is_empty() {
            vec![1]
        } else {
            args.threads.clone()
        };
        let rows = bake_peer::run(&cases, &threads, args.repetitions.clamp(1, 3), |label| {
            eprintln!("measuring {label}")
        })?;
        if args.json {
            eprintln!("machine: {}", machine_description());
            println!("{}", serde_json::to_string_pretty(&rows)?);
        } else {
            println!("machine: {}", machine_description());
            print!("{}", bake_peer::table(&rows));
        }
        Ok(ExitCode::SUCCESS)
    }
}

/// `bench bake --peer`, in a build without meshoptimizer.
#[cfg(not(feature = "peer-meshopt"))]
mod peer {
    use std::process::ExitCode;

    use anyhow::Result;

    use super::BenchArgs;

    pub fn run(_: &BenchArgs) -> Result<ExitCode> {
        anyhow::bail!(
            "this build has no peer baker: meshoptimizer comes with the cargo feature \
             `peer-meshopt` (on by default; it needs a C++ toolchain)"
        )
    }
}
