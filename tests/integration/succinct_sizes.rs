//! The sizes the module docs of `micromap::succinct` quote, pinned: each lossless layout on a
//! uniform, a degenerate and a blobby 4-state map, against raw (child-rank's sizes are derived
//! from its layout in `succinct_child_rank.rs`).

use ommscope::micromap::index::Level;
use ommscope::micromap::state::{Format, OpacityState};
use ommscope::micromap::succinct::{Layout, OpacityTree, samples};

fn sizes(states: &[OpacityState], level: u32) -> Vec<u64> {
    let level = Level::new(level).unwrap();
    [
        Layout::Talk,
        Layout::Compact,
        Layout::LevelOrder,
        Layout::Dag,
    ]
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
            [3, 4, 8, 18],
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
            [2493, 1954, 2081, 4372],
        ),
        (
            samples::blobby(level(8), f, 2.0, 1),
            8,
            131072,
            [10553, 8406, 8981, 15217],
        ),
        (
            samples::blobby(level(10), f, 2.0, 1),
            10,
            2097152,
            [42873, 34254, 36429, 55867],
        ),
    ];
    for (states, l, raw, expected) in cases {
        assert_eq!(states.len() as u64 * 2, raw);
        assert_eq!(sizes(&states, l), expected, "level {l}");
    }
}
