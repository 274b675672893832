//! `cargo bench --bench index`: the uv2index variants per look-up, at levels 4, 8 and 12, on
//! uniform and edge-heavy points (the same seeded sets as `ommscope bench index`).

use divan::{Bencher, black_box};
use ommscope::bench::points;
use ommscope::micromap::index::{Level, Variant};

const POINTS: usize = 1 << 14;

fn main() {
    divan::main();
}

fn lookups(bencher: Bencher, variant: Variant, level: u32, edge: bool) {
    let level = Level::new(level).expect("benchmark levels are valid");
    let pts = if edge {
        points::edge_heavy(POINTS, level, 1)
    } else {
        points::uniform(POINTS, 1)
    };
    bencher
        .counter(divan::counter::ItemsCount::new(POINTS))
        .bench(|| {
            let mut acc = 0u32;
            for &[u, v] in black_box(&pts) {
                acc = acc.wrapping_add(variant.index_unchecked(u, v, black_box(level)));
            }
            acc
        });
}

#[divan::bench(args = [4, 8, 12])]
fn recursive_uniform(b: Bencher, level: u32) {
    lookups(b, Variant::Recursive, level, false);
}
#[divan::bench(args = [4, 8, 12])]
fn discrete_uniform(b: Bencher, level: u32) {
    lookups(b, Variant::Discrete, level, false);
}
#[divan::bench(args = [4, 8, 12])]
fn exact_uniform(b: Bencher, level: u32) {
    lookups(b, Variant::Exact, level, false);
}
#[divan::bench(args = [4, 8, 12])]
fn recursive_edge(b: Bencher, level: u32) {
    lookups(b, Variant::Recursive, level, true);
}
#[divan::bench(args = [4, 8, 12])]
fn discrete_edge(b: Bencher, level: u32) {
    lookups(b, Variant::Discrete, level, true);
}
#[divan::bench(args = [4, 8, 12])]
fn exact_edge(b: Bencher, level: u32) {
    lookups(b, Variant::Exact, level, true);
}
