//! The child-rank layout against its documented layout: sizes from an independent count of
//! the quadtree's internal nodes, the choice of the top depth, the forms (uniform, raw, tree)
//! and each load-time fault refused by name. (That it answers like the raw array on random
//! and baked maps, and survives truncation and bit flips, is checked with every layout in
//! `succinct_layouts`, `succinct_baked` and `succinct_corrupt`.)

use ommscope::micromap::index::Level;
use ommscope::micromap::state::{Format, OpacityState};
use ommscope::micromap::succinct::{BitVec, ChildRank, OpacityTree, SuccinctError, samples};

/// Internal (mixed) nodes per depth `0..L`, counted on the states directly.
fn internal_per_depth(states: &[OpacityState], level: Level) -> Vec<usize> {
    let l = level.get();
    (0..l)
        .map(|d| {
            let span = 1usize << (2 * (l - d));
            states
                .chunks(span)
                .filter(|c| c.iter().any(|&s| s != c[0]))
                .count()
        })
        .collect()
}

#[test]
fn sizes_follow_the_layout_on_blobby_maps() {
    let f = Format::FourState;
    for (l, frequency, seed) in [
        (4, 2.0, 1),
        (6, 2.0, 1),
        (8, 2.0, 1),
        (8, 6.0, 3),
        (10, 2.0, 1),
    ] {
        let level = Level::new(l).unwrap();
        let states = samples::blobby(level, f, frequency, seed);
        let internal = internal_per_depth(&states, level);
        let total: usize = internal.iter().sum();
        let tree = ChildRank::build(&states, level, f).unwrap();
        let size = |t: u32| {
            let deep: usize = internal[t as usize + 1..].iter().sum();
            2 + 4 + 2 * l as u64 + 32 * ((1u64 << (2 * t)) + deep as u64)
        };
        let raw = 2 + 2 * level.micro_triangle_count() as u64;
        let Some(t) = tree.top_depth() else {
            // Raw only when no top depth gives a tree smaller than raw.
            assert!(tree.is_raw(), "level {l}");
            assert!((0..l).all(|t| size(t) >= raw), "level {l}");
            assert_eq!(tree.bits(), raw);
            continue;
        };
        // The largest t below L with 4^t at most a quarter of the internal nodes, unless
        // that is not smaller than raw; then the smallest tree.
        let fast = (0..l)
            .rev()
            .find(|&t| 1usize << (2 * t) <= (total / 4).max(1))
            .unwrap();
        let expected_t = if size(fast) < raw {
            fast
        } else {
            (0..l).min_by_key(|&t| (size(t), t)).unwrap()
        };
        assert_eq!(t, expected_t, "level {l}");
        let deep: usize = internal[t as usize + 1..].iter().sum();
        assert_eq!(tree.deep_records(), Some(deep), "level {l}");
        assert_eq!(tree.bits(), size(t), "level {l}");
        assert!(tree.bits() < raw);
        let stats = tree.validate().unwrap();
        assert_eq!(stats.internal, total as u64, "level {l}");
        assert_eq!(stats.leaves, 3 * total as u64 + 1, "level {l}");
    }
}

#[test]
fn uniform_and_degenerate_maps_take_the_short_forms() {
    for format in [Format::TwoState, Format::FourState] {
        let b = format.bits_per_state() as u64;
        for l in [0, 1, 5, 8] {
            let level = Level::new(l).unwrap();
            let states = samples::uniform(level, OpacityState::Opaque);
            let tree = ChildRank::build(&states, level, format).unwrap();
            assert!(tree.is_uniform());
            assert_eq!(tree.bits(), 2 + b, "form and state");
            assert_eq!(tree.lookup(0.3, 0.3).unwrap(), OpacityState::Opaque);
            assert_eq!(
                tree.lookup_index(level.micro_triangle_count() - 1),
                OpacityState::Opaque
            );
            // Every sibling differs: records cost more than raw, so raw it is.
            let states = samples::degenerate(level, format);
            let tree = ChildRank::build(&states, level, format).unwrap();
            if l > 0 {
                assert!(tree.is_raw(), "level {l}");
                assert_eq!(tree.bits(), 2 + b * level.micro_triangle_count() as u64);
            }
            assert_eq!(tree.states(), states);
        }
    }
}

#[test]
fn the_record_of_a_small_map_is_as_documented() {
    // Level 3: depth-1 node 0 (micro-triangles 0..16) is unknown-opaque except its child 2
    // (8..12), which is `0 1 0 1`; the other three depth-1 nodes are opaque.
    let level = Level::new(3).unwrap();
    let mut states = vec![OpacityState::Opaque; 64];
    for s in &mut states[0..16] {
        *s = OpacityState::UnknownOpaque;
    }
    for (k, s) in states[8..12].iter_mut().enumerate() {
        *s = OpacityState::ALL[k % 2];
    }
    let tree = ChildRank::build(&states, level, Format::FourState).unwrap();
    // Internal: the root, depth-1 node 0, depth-2 node 2: 3 nodes, so t = 0 (4^0 > 3 / 4,
    // at least depth 0).
    assert_eq!(tree.top_depth(), Some(0));
    assert_eq!(tree.deep_records(), Some(2));
    let bits = tree.to_bits();
    assert_eq!(bits.len(), 2 + 4 + 6 + 3 * 32);
    assert_eq!(bits.get_bits(0, 2), Some(0), "form: tree");
    assert_eq!(bits.get_bits(2, 4), Some(0), "t");
    assert_eq!(bits.get_bits(6, 6), Some(2), "n");
    let record = |k: usize| bits.get_bits(12 + 32 * k, 32).unwrap();
    // Root: child 0 internal, children 1..3 opaque (1), rank 0.
    assert_eq!(record(0), 0b0001 | (1 << 6) | (1 << 8) | (1 << 10));
    // Depth-1 node 0: child 2 internal, the others unknown-opaque (3), rank 1.
    assert_eq!(
        record(1),
        0b0100 | (3 << 4) | (3 << 6) | (3 << 10) | (1 << 12)
    );
    // Depth-2 node 2: four leaves 0 1 0 1, rank 2 (no children, none before it past 2).
    assert_eq!(record(2), (1 << 6) | (1 << 10) | (2 << 12));
    assert_eq!(tree.states(), states);
    let loaded = ChildRank::from_bits(bits, level, Format::FourState).unwrap();
    assert_eq!(loaded, tree);
}

/// A tree's bits by hand: form 0, `t`, `n`, then the records.
fn tree_bits(level: Level, top: u64, n: u64, records: &[u32]) -> BitVec {
    let mut b = BitVec::new();
    b.push_bits(0, 2);
    b.push_bits(top, 4);
    b.push_bits(n, 2 * level.get());
    for &r in records {
        b.push_bits(r as u64, 32);
    }
    b
}

#[test]
fn each_fault_is_refused_by_name() {
    let two = Level::new(2).unwrap();
    let f = Format::FourState;
    // Level 2, t = 0: root with child 1 internal (rank 0), states 2 _ 3 0; record 1 = 0 1 2 3.
    let root = 0b0010 | (2 << 4) | (3 << 8);
    let child = (1 << 6) | (2 << 8) | (3 << 10) | (1 << 12);
    let good = tree_bits(two, 0, 1, &[root, child]);
    let tree = ChildRank::from_bits(good.clone(), two, f).unwrap();
    let digits: String = tree.states().iter().map(|s| s.digit()).collect();
    assert_eq!(digits, "2222012333330000");
    // (Built from these states it would be raw: two records cost more than 32 bits.)
    assert!(ChildRank::build(&tree.states(), two, f).unwrap().is_raw());

    let mut form = good.clone();
    form.flip(0);
    form.flip(1);
    assert_eq!(
        ChildRank::from_bits(form, two, f).unwrap_err(),
        SuccinctError::ChildRankForm { form: 3 }
    );
    let err = ChildRank::from_bits(tree_bits(two, 2, 1, &[root, child]), two, f).unwrap_err();
    assert_eq!(err, SuccinctError::ChildRankTopTooDeep { top: 2, level: 2 });
    // A wrong rank in the deep record.
    let err =
        ChildRank::from_bits(tree_bits(two, 0, 1, &[root, child + (1 << 12)]), two, f).unwrap_err();
    assert_eq!(
        err,
        SuccinctError::ChildRankRank {
            record: 1,
            stored: 2,
            expected: 1
        }
    );
    // An internal child with a state.
    let err =
        ChildRank::from_bits(tree_bits(two, 0, 1, &[root | (1 << 6), child]), two, f).unwrap_err();
    assert!(
        matches!(err, SuccinctError::ChildRankRecord { record: 0, .. }),
        "{err}"
    );
    // A 4-state value in a 2-state map.
    let err = ChildRank::from_bits(good.clone(), two, Format::TwoState).unwrap_err();
    assert!(
        matches!(err, SuccinctError::ChildRankRecord { record: 0, .. }),
        "{err}"
    );
    // An internal child at the deepest level.
    let err = ChildRank::from_bits(tree_bits(two, 0, 1, &[root, child | 1]), two, f).unwrap_err();
    assert_eq!(
        err,
        SuccinctError::InternalAtDeepestLevel {
            layout: "child-rank",
            position: 10 + 32,
            level: 2
        }
    );
    // n = 2 deep records, but the root has one internal child: the second is nobody's.
    let err =
        ChildRank::from_bits(tree_bits(two, 0, 2, &[root, child, child]), two, f).unwrap_err();
    assert_eq!(
        err,
        SuccinctError::ChildRankCount {
            stored: 2,
            needed: 1
        }
    );
    // Two internal children (0 and 1) but n = 1.
    let two_children = 0b0011 | (3 << 8);
    let err =
        ChildRank::from_bits(tree_bits(two, 0, 1, &[two_children, child]), two, f).unwrap_err();
    assert_eq!(
        err,
        SuccinctError::ChildRankCount {
            stored: 1,
            needed: 2
        }
    );
    // n larger than the bits: truncated, named.
    let err = ChildRank::from_bits(tree_bits(two, 0, 9, &[root, child]), two, f).unwrap_err();
    assert!(
        matches!(
            err,
            SuccinctError::Truncated {
                what: "records",
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("child-rank"), "{err}");
}

#[test]
fn a_trace_reads_one_record_per_step() {
    let level = Level::new(8).unwrap();
    let states = samples::blobby(level, Format::FourState, 2.0, 1);
    let tree = ChildRank::build(&states, level, Format::FourState).unwrap();
    let t = tree.top_depth().unwrap();
    let bits = tree.to_bits();
    for i in (0..level.micro_triangle_count()).step_by(97) {
        let trace = tree.trace_index(i);
        assert_eq!(trace.state(), states[i as usize]);
        assert_eq!(trace.steps[0].depth, t);
        for s in &trace.steps {
            assert_eq!(s.reads.len(), 1);
            let r = s.reads[0];
            assert_eq!(bits.get_bits(r.position as usize, 32), Some(r.value));
        }
        let leaf = &trace.leaf;
        assert_eq!(
            bits.get_bits(leaf.value_position as usize, 2),
            Some(leaf.state.bits() as u64)
        );
        assert_eq!(leaf.depth, t + trace.steps.len() as u32);
    }
}
