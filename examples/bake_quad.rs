//! Profiling aid: bakes the binary quad of `ommscope bench bake` at one level on one thread.
//! `cargo run --release --example bake_quad -- 8 exact`
use ommscope::bench::bake::binary_quad;
use ommscope::micromap::bake::{LevelChoice, Mode};
use ommscope::micromap::index::Level;
use ommscope::micromap::state::Format;
use ommscope::scene::bake::{BakeSettings, bake_scene};
use ommscope::scene::load;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let level: u32 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(8);
    let mode: Mode = args
        .get(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(Mode::Exact);
    let flowers = load::open(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/scenes/GlassVaseFlowers/GlassVaseFlowers.gltf"
    ))
    .ok();
    let tex = flowers
        .as_ref()
        .and_then(|s| s.textures.iter().find(|t| t.has_alpha));
    let scene = binary_quad(1024, tex);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a pool");
    let settings = BakeSettings {
        level: LevelChoice::Fixed(Level::new(level).expect("level")),
        format: Format::FourState,
        mode,
        max_work: u64::MAX,
    };
    let mut best = f64::MAX;
    let mut n = 0;
    for _ in 0..5 {
        let t = std::time::Instant::now();
        let bake = pool
            .install(|| bake_scene(&scene, &settings, &|_, _| {}))
            .expect("no work limit");
        let _total = t.elapsed().as_secs_f64();
        best = best.min(bake.classify_seconds);
        eprintln!(
            "prepare {:.4} s, classify {:.4} s, total {:.4} s",
            bake.prepare_seconds, bake.classify_seconds, _total
        );
        n = bake.micro_triangles;
    }
    println!(
        "level {level} {mode:?}: {:.1} M micro-triangles/s on one thread, classification only ({n} in {best:.4} s)",
        n as f64 / best / 1e6
    );
}
