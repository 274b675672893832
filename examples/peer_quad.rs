//! Profiling aid: our exact bake of `bench bake --peer meshopt`'s quad cases, one thread,
//! repeated, split into its stages. `cargo run --release --example peer_quad -- LEVEL
//! [circle|blobs] [REPEATS]`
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
    let cases = quad_cases(&[level]);
    let case = cases.iter().find(|c| c.name.contains(which)).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut t = [0f64; 3];
    pool.install(|| {
        for _ in 0..repeats {
            let s = Instant::now();
            t[0] += s.elapsed().as_secs_f64();
            let s = Instant::now();
            let baker = TriangleBaker::new(case.texture.test(), case.uv_magnitude());
            baker.prepare().unwrap();
            t[1] += s.elapsed().as_secs_f64();
            let s = Instant::now();
            for &uvs in &case.triangles {
                std::hint::black_box(baker.bake(uvs, level, Format::FourState, Mode::Exact));
            }
            t[2] += s.elapsed().as_secs_f64();
        }
    });
    let ms = |x: f64| x * 1e3 / repeats as f64;
    println!(
        "texels {:.3} ms, grid {:.3} ms, classify {:.3} ms",
        ms(t[0]),
        ms(t[1]),
        ms(t[2])
    );
}
