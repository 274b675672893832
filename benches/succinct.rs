//! `cargo bench --bench succinct`: look-up time per layout against the raw array (ns per
//! `(u, v)` query on 4096 uniform points, blobby 4-state maps at levels 6, 8 and 10), and
//! build time per layout. Every look-up includes the exact bird-curve index (or its
//! interleaved stepper), as a hit shader would; the raw array runs the same loop over the same
//! points with the same `exact::uv2index`, so the ratios compare like with like.

use divan::{Bencher, black_box};
use ommscope::bench::points;
use ommscope::micromap::index::{Level, exact};
use ommscope::micromap::raw::RawMicromap;
use ommscope::micromap::state::{Format, OpacityState};
use ommscope::micromap::succinct::{
    ChildRank, Compact, Dag, LevelOrder, OpacityTree, Talk, samples,
};

const POINTS: usize = 1 << 12;

fn main() {
    divan::main();
}

fn map(level: u32) -> (Level, Vec<OpacityState>) {
    let level = Level::new(level).expect("benchmark levels are valid");
    (level, samples::blobby(level, Format::FourState, 2.0, 1))
}

/// Sums `lookup(u, v)` over the points: the one loop every look-up benchmark runs.
fn points_loop(bencher: Bencher, lookup: impl Fn(f32, f32) -> u32 + Sync) {
    let pts = points::uniform(POINTS, 1);
    bencher
        .counter(divan::counter::ItemsCount::new(POINTS))
        .bench(|| {
            let mut acc = 0u32;
            for &[u, v] in black_box(&pts) {
                acc = acc.wrapping_add(lookup(u, v));
            }
            acc
        });
}

fn lookups(bencher: Bencher, tree: &(impl OpacityTree + Sync)) {
    points_loop(bencher, |u, v| tree.lookup_unchecked(u, v) as u32);
}

mod lookup {
    use super::*;

    #[divan::bench(args = [6, 8, 10])]
    fn raw(bencher: Bencher, level: u32) {
        let (level, states) = map(level);
        let raw = RawMicromap::from_states(&states, level, Format::FourState).expect("valid map");
        points_loop(bencher, |u, v| {
            raw.get(exact::uv2index(u, v, level))
                .map_or(0, |s| s as u32)
        });
    }

    #[divan::bench(args = [6, 8, 10])]
    fn talk(bencher: Bencher, level: u32) {
        let (level, states) = map(level);
        lookups(
            bencher,
            &Talk::build(&states, level, Format::FourState).expect("valid map"),
        );
    }

    #[divan::bench(args = [6, 8, 10])]
    fn compact(bencher: Bencher, level: u32) {
        let (level, states) = map(level);
        lookups(
            bencher,
            &Compact::build(&states, level, Format::FourState).expect("valid map"),
        );
    }

    #[divan::bench(args = [6, 8, 10])]
    fn level_order(bencher: Bencher, level: u32) {
        let (level, states) = map(level);
        lookups(
            bencher,
            &LevelOrder::build(&states, level, Format::FourState).expect("valid map"),
        );
    }

    #[divan::bench(args = [6, 8, 10])]
    fn dag(bencher: Bencher, level: u32) {
        let (level, states) = map(level);
        lookups(
            bencher,
            &Dag::build(&states, level, Format::FourState).expect("valid map"),
        );
    }

    #[divan::bench(args = [6, 8, 10])]
    fn child_rank(bencher: Bencher, level: u32) {
        let (level, states) = map(level);
        lookups(
            bencher,
            &ChildRank::build(&states, level, Format::FourState).expect("valid map"),
        );
    }
}

mod build {
    use super::*;

    #[divan::bench(args = [6, 8, 10])]
    fn raw(bencher: Bencher, level: u32) {
        let (level, states) = map(level);
        bencher.bench(|| RawMicromap::from_states(black_box(&states), level, Format::FourState));
    }

    #[divan::bench(args = [6, 8, 10])]
    fn talk(bencher: Bencher, level: u32) {
        let (level, states) = map(level);
        bencher.bench(|| Talk::build(black_box(&states), level, Format::FourState));
    }

    #[divan::bench(args = [6, 8, 10])]
    fn compact(bencher: Bencher, level: u32) {
        let (level, states) = map(level);
        bencher.bench(|| Compact::build(black_box(&states), level, Format::FourState));
    }

    #[divan::bench(args = [6, 8, 10])]
    fn level_order(bencher: Bencher, level: u32) {
        let (level, states) = map(level);
        bencher.bench(|| LevelOrder::build(black_box(&states), level, Format::FourState));
    }

    #[divan::bench(args = [6, 8, 10])]
    fn dag(bencher: Bencher, level: u32) {
        let (level, states) = map(level);
        bencher.bench(|| Dag::build(black_box(&states), level, Format::FourState));
    }

    #[divan::bench(args = [6, 8, 10])]
    fn child_rank(bencher: Bencher, level: u32) {
        let (level, states) = map(level);
        bencher.bench(|| ChildRank::build(black_box(&states), level, Format::FourState));
    }
}
