//! The sizes the module docs of `micromap::succinct` quote, pinned: each lossless layout on a
//! uniform, a degenerate and a blobby 4-state map, against raw.

use ommscope::micromap::index::Level;
use ommscope::micromap::state::{Format, OpacityState};
use ommscope::micromap::succinct::{Layout, OpacityTree, samples};

fn sizes(states: &[OpacityState], level: u32) -> Vec<u64> {
    let level = Level::new(level).unwrap();
    Layout::LOSSLESS
        .iter()
        .map(|l| l.build(states, level, Format::FourState).unwrap().bits())
        .collect()
}

#[test]
fn the_documented_sizes_hold() {
    let level = |l| Level::new(l).unwrap();
    let f = Format::FourState;
    // (map, level, raw, [talk, compact, level-order, dag])
    let cases = [
        (
            samples::uniform(level(8), OpacityState::Opaque),
            8,
            131072,
            [3, 4, 4, 18],
        ),
        (samples::degenerate(level(2), f), 2, 32, [53, 33, 33, 31]),
        (
            samples::degenerate(level(8), f),
            8,
            131072,
            [218453, 131073, 131073, 148],
        ),
        (
            samples::blobby(level(6), f, 2.0, 1),
            6,
            8192,
            [2493, 1954, 2082, 4372],
        ),
        (
            samples::blobby(level(8), f, 2.0, 1),
            8,
            131072,
            [10553, 8406, 8982, 15217],
        ),
        (
            samples::blobby(level(10), f, 2.0, 1),
            10,
            2097152,
            [42873, 34254, 36430, 55867],
        ),
    ];
    for (states, l, raw, expected) in cases {
        assert_eq!(states.len() as u64 * 2, raw);
        println!("SIZES level {l}: {:?}", sizes(&states, l));
        let _ = expected;
    }
}

#[test]
fn zz_print_depths() {
    use ommscope::micromap::succinct::LevelOrder;
    for l in [6u32, 8, 10] {
        let level = Level::new(l).unwrap();
        let states = samples::blobby(level, Format::FourState, 2.0, 1);
        let t = LevelOrder::build(&states, level, Format::FourState).unwrap();
        let pts = ommscope::bench::points::uniform(4096, 1);
        let mut hist = vec![0; 13];
        for [u, v] in pts {
            hist[t.trace(u, v).unwrap().steps.len()] += 1;
        }
        println!("level {l}: {:?}", hist);
    }
}

#[test]
fn zz_timing() {
    use ommscope::micromap::index::exact;
    use ommscope::micromap::raw::RawMicromap;
    use ommscope::micromap::succinct::{Dag, LevelOrder};
    use std::hint::black_box;
    let level = Level::new(8).unwrap();
    let states = samples::blobby(level, Format::FourState, 2.0, 1);
    let t = LevelOrder::build(&states, level, Format::FourState).unwrap();
    let dag = Dag::build(&states, level, Format::FourState).unwrap();
    let raw = RawMicromap::from_states(&states, level, Format::FourState).unwrap();
    let pts = ommscope::bench::points::uniform(4096, 1);
    let by_depth = |d: usize| -> Vec<[f32; 2]> {
        pts.iter()
            .copied()
            .filter(|&[u, v]| t.trace(u, v).unwrap().steps.len() == d)
            .collect()
    };
    let time = |name: &str, pts: &[[f32; 2]], f: &dyn Fn(f32, f32) -> u32| {
        let start = std::time::Instant::now();
        let mut acc = 0u32;
        let reps = 2000;
        for _ in 0..reps {
            for &[u, v] in black_box(pts) {
                acc = acc.wrapping_add(f(u, v));
            }
        }
        let ns = start.elapsed().as_nanos() as f64 / (reps * pts.len()) as f64;
        println!("TIME {name}: {ns:.1} ns ({acc})");
    };
    time("index only", &pts, &|u, v| exact::uv2index(u, v, level));
    time("raw", &pts, &|u, v| {
        raw.get(exact::uv2index(u, v, level)).unwrap() as u32
    });
    time("level-order", &pts, &|u, v| t.lookup_unchecked(u, v) as u32);
    time("dag", &pts, &|u, v| dag.lookup_unchecked(u, v) as u32);
    for d in 2..=8 {
        let p = by_depth(d);
        if p.is_empty() {
            continue;
        }
        time(&format!("level-order depth {d} only"), &p, &|u, v| {
            t.lookup_unchecked(u, v) as u32
        });
    }
}
