//! Every lossless layout against the raw array (the naive oracle): for levels 0..=8 on
//! uniform, noisy and blobby maps in both formats, the look-up by index returns the raw state
//! of every micro-triangle, the look-up by `(u, v)` returns `raw[exact::uv2index(u, v)]`,
//! every trace ends in the look-up's state, `validate()` counts what it should, and the
//! serialized bits load back to the same tree. Also: the interleaved digit steppers against
//! the full-index digits.

use ommscope::bench::points;
use ommscope::micromap::index::{Level, MicroTriangle, exact, recursive};
use ommscope::micromap::raw::RawMicromap;
use ommscope::micromap::state::{Format, OpacityState};
use ommscope::micromap::succinct::stepper::digit;
use ommscope::micromap::succinct::{
    BitVec, DigitStepper, Encoded, ExactStepper, Layout, OpacityTree, RecursiveStepper, samples,
};
use proptest::prelude::*;

/// A map to test: its level, format and states.
#[derive(Clone, Debug)]
struct Map {
    level: Level,
    format: Format,
    states: Vec<OpacityState>,
}

fn format() -> impl Strategy<Value = Format> {
    prop_oneof![Just(Format::TwoState), Just(Format::FourState)]
}

/// Uniform, noisy (a uniform or blobby base with 0.5 % to 100 % noise) and blobby maps.
fn map() -> impl Strategy<Value = Map> {
    (0u32..=8, format(), 0u32..3, any::<u64>(), 0u32..4, 1u32..=6).prop_map(
        |(level, format, kind, seed, noise, frequency)| {
            let level = Level::new(level).unwrap();
            let state = match format {
                Format::TwoState => OpacityState::ALL[(seed % 2) as usize],
                Format::FourState => OpacityState::ALL[(seed % 4) as usize],
            };
            let blobby = samples::blobby(level, format, frequency as f64, seed);
            let states = match kind {
                0 => samples::uniform(level, state),
                1 => {
                    let noise = [0.005, 0.05, 0.3, 1.0][noise as usize];
                    let base = if seed % 2 == 0 {
                        samples::uniform(level, state)
                    } else {
                        blobby
                    };
                    samples::noisy(&base, format, noise, seed)
                }
                _ => blobby,
            };
            Map {
                level,
                format,
                states,
            }
        },
    )
}

/// Checks one encoded map against the raw array.
fn check_against_raw(tree: &Encoded, map: &Map, seed: u64) {
    let raw = RawMicromap::from_states(&map.states, map.level, map.format).unwrap();
    let name = tree.name();
    let count = map.level.micro_triangle_count();
    assert_eq!(tree.states(), map.states, "{name}: decode");
    // The talk's and compact's bitscans read O(tree) bits per look-up: on big noisy trees a
    // sweep of every micro-triangle would take minutes in a debug build, so those sample.
    let scans = matches!(tree, Encoded::Talk(_) | Encoded::Compact(_));
    let micro: Vec<u32> = if scans && tree.bits() * count as u64 > 400_000_000 {
        (0..count).step_by((count / 4096).max(1) as usize).collect()
    } else {
        (0..count).collect()
    };
    for &i in &micro {
        assert_eq!(
            Some(tree.lookup_index(i)),
            raw.get(i),
            "{name}: micro-triangle {i}"
        );
    }
    for [u, v] in points::uniform(256, seed) {
        let expected = raw.get(exact::uv2index(u, v, map.level));
        assert_eq!(tree.lookup(u, v).ok(), expected, "{name}: ({u}, {v})");
        let trace = tree.trace(u, v).unwrap();
        assert_eq!(Some(trace.state()), expected, "{name}: trace of ({u}, {v})");
    }
    for [u, v] in points::edge_heavy(64, map.level, seed) {
        let expected = raw.get(exact::uv2index(u, v, map.level));
        assert_eq!(
            tree.lookup(u, v).ok(),
            expected,
            "{name}: edge point ({u}, {v})"
        );
    }
    for &i in micro.iter().step_by(17) {
        assert_eq!(
            tree.trace_index(i).state(),
            tree.lookup_index(i),
            "{name}: trace {i}"
        );
    }
    let stats = tree.validate().unwrap();
    assert_eq!(stats.bits, tree.bits(), "{name}: stats add up");
    assert!(stats.depth <= map.level.get());
    let bits = tree.to_bits();
    assert_eq!(bits.len() as u64, tree.bits(), "{name}: serialized length");
    let layout: Layout = name.parse().unwrap();
    let loaded = layout.load(bits, map.level, map.format).unwrap();
    assert_eq!(&loaded, tree, "{name}: reload");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn every_layout_answers_like_the_raw_array(map in map(), seed in any::<u64>()) {
        for layout in Layout::LOSSLESS {
            let tree = layout.build(&map.states, map.level, map.format).unwrap();
            check_against_raw(&tree, &map, seed);
        }
    }
}

#[test]
fn the_deepest_levels_agree_on_blobby_maps() {
    // Level 10 is past the proptest range; a few thousand points and indices each.
    let level = Level::new(10).unwrap();
    let states = samples::blobby(level, Format::FourState, 3.0, 7);
    let raw = RawMicromap::from_states(&states, level, Format::FourState).unwrap();
    for layout in Layout::LOSSLESS {
        let tree = layout.build(&states, level, Format::FourState).unwrap();
        for [u, v] in points::uniform(2000, 3) {
            assert_eq!(
                tree.lookup(u, v).ok(),
                raw.get(exact::uv2index(u, v, level)),
                "{layout}"
            );
        }
        assert_eq!(tree.states(), states, "{layout}");
    }
}

#[test]
fn the_exact_stepper_gives_the_digits_of_the_exact_index() {
    for level in Level::all().take(7) {
        for i in 0..level.micro_triangle_count() {
            let tri = MicroTriangle::from_index(i, level).unwrap();
            let [u, v] = tri.centroid();
            let (u, v) = (u as f32, v as f32);
            let index = exact::uv2index(u, v, level);
            let mut s = ExactStepper::new(u, v, level);
            for d in 0..level.get() {
                assert_eq!(
                    s.next_digit(),
                    digit(index, d, level),
                    "level {level} index {i} depth {d}"
                );
            }
            assert_eq!(s.next_digit(), 0, "past the level");
        }
    }
    for level in Level::all() {
        let pts = points::uniform(2000, level.get() as u64)
            .into_iter()
            .chain(points::edge_heavy(2000, level, 9));
        for [u, v] in pts {
            let index = exact::uv2index(u, v, level);
            let mut s = ExactStepper::new(u, v, level);
            let digits: Vec<u32> = (0..level.get()).map(|_| s.next_digit()).collect();
            let expected: Vec<u32> = (0..level.get()).map(|d| digit(index, d, level)).collect();
            assert_eq!(digits, expected, "level {level} ({u}, {v})");
        }
    }
}

#[test]
fn the_recursive_stepper_gives_the_digits_of_the_talks_function() {
    for level in Level::all() {
        for [u, v] in points::uniform(1000, 5)
            .into_iter()
            .chain(points::edge_heavy(500, level, 5))
        {
            let index = recursive::uv2index(u, v, level);
            let mut s = RecursiveStepper::new(u, v, level);
            for d in 0..level.get() {
                assert_eq!(s.next_digit(), digit(index, d, level));
            }
        }
    }
}

#[test]
fn garbage_in_padding_bits_changes_no_answer() {
    let level = Level::new(5).unwrap();
    let states = samples::blobby(level, Format::FourState, 2.0, 11);
    for layout in Layout::LOSSLESS {
        let tree = layout.build(&states, level, Format::FourState).unwrap();
        let bits = tree.to_bits();
        let mut words = bits.words().to_vec();
        if bits.len() % 64 != 0
            && let Some(last) = words.last_mut()
        {
            *last |= !0u64 << (bits.len() % 64);
        }
        let dirty = BitVec::from_words(words, bits.len()).unwrap();
        let loaded = layout.load(dirty, level, Format::FourState).unwrap();
        assert_eq!(loaded.states(), states, "{layout}");
    }
}

#[test]
fn index_bits_above_the_level_are_ignored_and_get_is_checked() {
    let level = Level::new(3).unwrap();
    let states = samples::blobby(level, Format::FourState, 4.0, 2);
    for layout in Layout::LOSSLESS {
        let tree = layout.build(&states, level, Format::FourState).unwrap();
        for i in 0..64 {
            assert_eq!(tree.lookup_index(i + (5 << 6)), states[i as usize]);
            assert_eq!(tree.get(i), Some(states[i as usize]));
        }
        assert_eq!(tree.get(64), None);
        assert!(tree.lookup(f32::NAN, 0.0).is_err());
        assert!(tree.lookup(0.9, 0.9).is_err());
    }
}
