//! The talk's tree on examples worked out by hand, its look-up trace step by step, and its
//! "Degenerate Trees" slide: `0 1 2 3` repeated costs more than raw in the talk's layout and at
//! most raw + 1 flag bit in compact.

use ommscope::micromap::index::{Level, exact};
use ommscope::micromap::state::{Format, OpacityState};
use ommscope::micromap::succinct::{
    BitVec, Compact, Layout, LevelOrder, OpacityTree, Read, Talk, TraceStep, samples,
};

fn states(digits: &str) -> Vec<OpacityState> {
    digits
        .chars()
        .filter(|c| !c.is_whitespace())
        .map(|c| OpacityState::from_digit(c).unwrap())
        .collect()
}

fn digits(states: &[OpacityState]) -> String {
    states.iter().map(|s| s.digit()).collect()
}

fn level(l: u32) -> Level {
    Level::new(l).unwrap()
}

#[test]
fn level_1_0123_is_a_root_and_four_leaves() {
    let t = Talk::build(&states("0123"), level(1), Format::FourState).unwrap();
    let listing = t.listing();
    assert_eq!(listing.tree.to_string(), "10000");
    assert_eq!(digits(&listing.values), "0123");
    assert_eq!(t.bits(), 13);
    // Values LSB first: 0 = 00, 1 = 10, 2 = 01, 3 = 11.
    assert_eq!(
        t.to_bits().to_string(),
        "10000 00 10 01 11".replace(' ', "")
    );
    let stats = t.validate().unwrap();
    assert_eq!((stats.internal, stats.leaves, stats.depth), (1, 4, 1));
    assert_eq!(stats.nodes(), 5);
}

#[test]
fn a_uniform_map_is_one_leaf() {
    for l in [0, 2, 8] {
        let t = Talk::build(
            &samples::uniform(level(l), OpacityState::UnknownOpaque),
            level(l),
            Format::FourState,
        )
        .unwrap();
        assert_eq!(t.listing().tree.to_string(), "0");
        assert_eq!(digits(&t.listing().values), "3");
        assert_eq!(t.bits(), 3);
        let two = Talk::build(
            &samples::uniform(level(l), OpacityState::Opaque),
            level(l),
            Format::TwoState,
        )
        .unwrap();
        assert_eq!(two.bits(), 2);
    }
}

#[test]
fn level_2_examples_in_every_layout() {
    // L uniform 0, M uniform 1, R uniform 2, T mixed 0 1 2 3.
    let map = states("0000 1111 2222 0123");
    let t = Talk::build(&map, level(2), Format::FourState).unwrap();
    assert_eq!(t.listing().tree.to_string(), "100010000");
    assert_eq!(digits(&t.listing().values), "0120123");
    assert_eq!(t.bits(), 9 + 14);
    let c = Compact::build(&map, level(2), Format::FourState).unwrap();
    assert_eq!(c.listing().tree.to_string(), "010001");
    assert_eq!(c.bits(), 1 + 5 + 14);
    // The first child mixed: preorder and level order differ.
    let map = states("0123 1111 2222 3333");
    let t = Talk::build(&map, level(2), Format::FourState).unwrap();
    assert_eq!(t.listing().tree.to_string(), "110000000");
    assert_eq!(digits(&t.listing().values), "0123123");
    let lo = LevelOrder::build(&map, level(2), Format::FourState).unwrap();
    // Flag 0, k = 1 complete top level (4 bits, LSB first), then depth 1's node bits.
    assert_eq!(
        lo.listing().tree.to_string(),
        "0 1000 1000".replace(' ', "")
    );
    assert_eq!(digits(&lo.listing().values), "1230123");
    assert_eq!(lo.bits(), 1 + 4 + 4 + 14);
    assert_eq!(lo.directory_bits(), 0, "5 node bits need no directory");
}

#[test]
fn the_trace_follows_the_slides() {
    // Level 2, "0123 1111 2222 3333": node bits 1 1 0000 0 0 0 (t = 0..9), values after.
    let map = states("0123 1111 2222 3333");
    let t = Talk::build(&map, level(2), Format::FourState).unwrap();
    // Micro-triangle 14: digits 3 (the root's T child), then 2.
    let trace = t.trace_index(14);
    assert_eq!(trace.steps.len(), 1);
    let step = &trace.steps[0];
    assert_eq!(
        *step,
        TraceStep {
            depth: 0,
            t: 0,
            d: 0,
            digit: 3,
            // The bitscan skips child 0 (internal: c += 4, then its four leaves), then
            // children 1 and 2 (leaves).
            reads: [(1, 1), (2, 0), (3, 0), (4, 0), (5, 0), (6, 0), (7, 0)]
                .map(|(position, value)| Read {
                    position,
                    width: 1,
                    value
                })
                .to_vec(),
            t_after: 8,
            d_after: 6,
        }
    );
    assert_eq!(trace.leaf.node_bit, Some(8));
    assert_eq!(trace.leaf.value_index, 6);
    assert_eq!(trace.leaf.value_position, 9 + 2 * 6);
    assert_eq!(trace.state(), OpacityState::UnknownOpaque);
    // Micro-triangle 2: digits 0 (internal child, no scan), then 2 (two leaves skipped).
    let trace = t.trace_index(2);
    assert_eq!(trace.steps.len(), 2);
    assert!(trace.steps[0].reads.is_empty());
    assert_eq!(
        (
            trace.steps[1].t,
            trace.steps[1].t_after,
            trace.steps[1].d_after
        ),
        (1, 4, 2)
    );
    assert_eq!(trace.state(), OpacityState::UnknownTransparent);
    let text = trace.to_string();
    assert!(
        text.starts_with("step depth=0 t=0 d=0 digit=0 -> t=1 d=0\n"),
        "{text}"
    );
    assert!(
        text.ends_with("leaf depth=2 node_bit=4 d=2 value_bit=13 state=2"),
        "{text}"
    );
}

#[test]
fn traces_by_point_use_the_interleaved_stepper_and_agree() {
    let l = level(7);
    let map = samples::blobby(l, Format::FourState, 3.0, 9);
    let t = Talk::build(&map, l, Format::FourState).unwrap();
    for [u, v] in ommscope::bench::points::uniform(500, 2) {
        let trace = t.trace(u, v).unwrap();
        assert_eq!(trace.index, exact::uv2index(u, v, l));
        assert_eq!(Ok(trace.state()), t.lookup(u, v));
        assert_eq!(trace.state(), map[trace.index as usize]);
        // Each step's digit is the index's digit at its depth.
        for s in &trace.steps {
            assert_eq!(s.digit, (trace.index >> (2 * (7 - 1 - s.depth))) & 3);
        }
    }
}

#[test]
fn the_degenerate_map_costs_more_than_raw_and_compact_caps_it() {
    // The slide's level-2 example: 0 1 2 3 repeated, five internal nodes added.
    let map = samples::degenerate(level(2), Format::FourState);
    assert_eq!(digits(&map), "0123012301230123");
    let t = Talk::build(&map, level(2), Format::FourState).unwrap();
    let stats = t.validate().unwrap();
    assert_eq!((stats.internal, stats.leaves), (5, 16));
    assert_eq!(t.bits(), 21 + 32);
    let raw = 32;
    assert!(t.bits() > raw);
    let c = Compact::build(&map, level(2), Format::FourState).unwrap();
    assert!(c.is_raw());
    assert_eq!(c.bits(), raw + 1);
    assert_eq!(c.listing().tree, BitVec::parse("1").unwrap());
    assert_eq!(c.states(), map);
    for l in 0..=8 {
        for format in [Format::TwoState, Format::FourState] {
            let map = samples::degenerate(level(l), format);
            let raw = level(l).micro_triangle_count() as u64 * format.bits_per_state() as u64;
            let t = Talk::build(&map, level(l), format).unwrap();
            assert!(t.bits() > raw, "talk at level {l}");
            for layout in [Layout::Compact, Layout::LevelOrder] {
                let tree = layout.build(&map, level(l), format).unwrap();
                assert!(tree.bits() <= raw + 1, "{layout} at level {l}");
            }
        }
    }
}

#[test]
fn compact_never_exceeds_raw_plus_one_bit() {
    for l in 0..=6 {
        for seed in 0..4 {
            let format = Format::FourState;
            let base = samples::blobby(level(l), format, 4.0, seed);
            let map = samples::noisy(&base, format, 0.25 * seed as f64, seed);
            let raw = level(l).micro_triangle_count() as u64 * 2;
            for layout in [Layout::Compact, Layout::LevelOrder] {
                assert!(layout.build(&map, level(l), format).unwrap().bits() <= raw + 1);
            }
        }
    }
}
