//! Profiling aid: our exact bake of `bench bake --peer meshopt`'s quad cases (or, given a
//! scene, of its cases), one thread, repeated: the least time of each stage. `cargo run
//! --release --example peer_quad -- LEVEL [circle|blobs|CASE] [REPEATS] [SCENE]` (CASE: a part
//! of the case's name).
use std::time::Instant;

use ommscope::bench::bake_peer::quad_cases;
use ommscope::micromap::bake::{Mode, TriangleBaker};
use ommscope::micromap::index::Level;
use ommscope::micromap::state::Format;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let level = Level::new(args.get(1).and_then(|s| s.parse().ok()).unwrap_or(4)).unwrap();
    let which = args.get(2).map(String::as_str).unwrap_or("blobs");
    let repeats: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(200);
    let cases = match args.get(4) {
        Some(spec) => {
            let scene = ommscope::scene::load::open(spec).unwrap();
            ommscope::bench::bake_peer::scene_cases(&scene, &[level]).0
        }
        None => quad_cases(&[level]),
    };
    let case = cases.iter().find(|c| c.name.contains(which)).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    // The least of each stage over the repetitions (this machine is shared and noisy).
    let (mut prepare, mut classify) = (f64::INFINITY, f64::INFINITY);
    if std::env::var_os("PEER").is_some() {
        // meshoptimizer's bake of the same triangles instead (for its instruction count), on
        // the pool's thread as ours.
        let mut least = f64::INFINITY;
        pool.install(|| {
            for _ in 0..repeats {
                let s = Instant::now();
                for &uvs in &case.triangles {
                    std::hint::black_box(ommscope::bench::bake_peer::peer_rasterize(
                        &case.texture,
                        uvs,
                        level,
                    ));
                }
                least = least.min(s.elapsed().as_secs_f64());
            }
        });
        println!("peer {:.3} ms (least of {repeats})", least * 1e3);
        return;
    }
    pool.install(|| {
        for _ in 0..repeats {
            let s = Instant::now();
            let baker = TriangleBaker::new(case.texture.test(), case.uv_magnitude());
            if case
                .triangles
                .iter()
                .any(|&uvs| baker.needs_grid(uvs, level))
            {
                baker.prepare().unwrap();
            }
            if case
                .triangles
                .iter()
                .any(|&uvs| baker.needs_pass_bits(uvs, level))
            {
                baker.prepare_pass_bits();
            }
            prepare = prepare.min(s.elapsed().as_secs_f64());
            let s = Instant::now();
            for &uvs in &case.triangles {
                std::hint::black_box(baker.bake(uvs, level, Format::FourState, Mode::Exact));
            }
            classify = classify.min(s.elapsed().as_secs_f64());
        }
    });
    println!(
        "prepare {:.3} ms, classify {:.3} ms (least of {repeats})",
        prepare * 1e3,
        classify * 1e3
    );
}
