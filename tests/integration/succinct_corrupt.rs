//! Corrupt trees are refused when loaded, with an error that names the problem, never a panic
//! or an out-of-bounds read: every truncation, trailing garbage, every single bit flip (which
//! either fails to load or loads as a tree that validates and answers every look-up), random
//! bits, and hand-made trees with each specific fault.

use ommscope::micromap::index::Level;
use ommscope::micromap::state::{Format, OpacityState};
use ommscope::micromap::succinct::dag::ref_width;
use ommscope::micromap::succinct::{
    BitVec, Dag, Layout, LevelOrder, OpacityTree, SceneDag, SuccinctError, Talk, samples,
};
use proptest::prelude::*;

fn examples() -> Vec<(Level, Format, Vec<OpacityState>)> {
    let mut out = Vec::new();
    for level in 0..=4 {
        let level = Level::new(level).unwrap();
        for format in [Format::TwoState, Format::FourState] {
            out.push((
                level,
                format,
                samples::blobby(level, format, 3.0, level.get() as u64),
            ));
            out.push((level, format, samples::degenerate(level, format)));
            out.push((level, format, samples::uniform(level, OpacityState::Opaque)));
            let base = samples::uniform(level, OpacityState::Transparent);
            out.push((level, format, samples::noisy(&base, format, 0.1, 3)));
        }
    }
    out
}

/// Loads `bits` and, if that works, uses every part of the tree.
fn load_and_use(
    layout: Layout,
    bits: BitVec,
    level: Level,
    format: Format,
) -> Result<(), SuccinctError> {
    let tree = layout.load(bits, level, format)?;
    let stats = tree.validate().expect("a loaded tree validates");
    assert_eq!(stats.bits, tree.bits());
    let states = tree.states();
    assert_eq!(states.len(), level.micro_triangle_count() as usize);
    for i in 0..level.micro_triangle_count() {
        assert_eq!(tree.lookup_index(i), states[i as usize]);
        let _ = tree.trace_index(i);
    }
    let _ = tree.listing();
    Ok(())
}

#[test]
fn every_truncation_and_any_trailing_bits_are_refused() {
    for (level, format, states) in examples() {
        for layout in Layout::LOSSLESS {
            let tree = layout.build(&states, level, format).unwrap();
            let bits = tree.to_bits();
            for len in 0..bits.len() {
                let err = load_and_use(layout, bits.prefix(len), level, format)
                    .expect_err("a truncated tree is refused");
                assert!(
                    matches!(err, SuccinctError::Truncated { .. }),
                    "{layout} level {level} cut at {len}: {err}"
                );
            }
            for extra in [1, 2, 63, 64, 65] {
                let mut long = bits.clone();
                for k in 0..extra {
                    long.push(k % 3 == 0);
                }
                let err = load_and_use(layout, long, level, format)
                    .expect_err("trailing bits are refused");
                assert!(
                    matches!(err, SuccinctError::TrailingBits { .. }),
                    "{layout} level {level} +{extra}: {err}"
                );
            }
        }
    }
}

#[test]
fn every_single_bit_flip_is_refused_or_loads_a_sound_tree() {
    for (level, format, states) in examples() {
        for layout in Layout::LOSSLESS {
            let bits = layout.build(&states, level, format).unwrap().to_bits();
            for k in 0..bits.len() {
                let mut flipped = bits.clone();
                flipped.flip(k);
                // Either outcome is fine; a panic fails the test.
                let _ = load_and_use(layout, flipped, level, format);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn random_bits_never_panic(
        words in proptest::collection::vec(any::<u64>(), 0..6),
        cut in 0usize..64,
        level in 0u32..=5,
        four in any::<bool>(),
        layout in 0usize..Layout::LOSSLESS.len(),
    ) {
        let len = (words.len() * 64).saturating_sub(cut);
        let words = words[..len.div_ceil(64)].to_vec();
        let bits = BitVec::from_words(words, len).unwrap();
        let format = if four { Format::FourState } else { Format::TwoState };
        let level = Level::new(level).unwrap();
        let _ = load_and_use(Layout::LOSSLESS[layout], bits, level, format);
    }
}

fn bits(text: &str) -> BitVec {
    BitVec::parse(&text.replace(' ', "")).unwrap()
}

#[test]
fn an_internal_node_at_the_deepest_level_is_refused() {
    let one = Level::new(1).unwrap();
    // Root internal, its first child internal too: a level-1 micro-triangle cannot split.
    let err = Talk::from_bits(bits("1 1 0000 000"), one, Format::TwoState).unwrap_err();
    assert_eq!(
        err,
        SuccinctError::InternalAtDeepestLevel {
            layout: "talk",
            position: 1,
            level: 1
        }
    );
    assert!(err.to_string().contains("deepest level"), "{err}");
    let zero = Level::new(0).unwrap();
    let err = Talk::from_bits(bits("1 0000 0000"), zero, Format::TwoState).unwrap_err();
    assert!(matches!(
        err,
        SuccinctError::InternalAtDeepestLevel { position: 0, .. }
    ));
}

#[test]
fn wrong_counts_and_missing_values_are_refused() {
    let one = Level::new(1).unwrap();
    // Four leaves but three values.
    let err = Talk::from_bits(bits("10000 00 01 10"), one, Format::FourState).unwrap_err();
    assert!(
        matches!(err, SuccinctError::Truncated { what: "values", .. }),
        "{err}"
    );
    // The root promises children that never come.
    let err = Talk::from_bits(bits("100"), one, Format::FourState).unwrap_err();
    assert!(
        matches!(
            err,
            SuccinctError::Truncated {
                what: "node bits",
                ..
            }
        ),
        "{err}"
    );
    let err = Talk::from_bits(BitVec::new(), one, Format::FourState).unwrap_err();
    assert!(err.to_string().contains("truncated"), "{err}");
}

#[test]
fn a_wrong_rank_directory_entry_is_refused() {
    let level = Level::new(5).unwrap();
    let states = samples::blobby(level, Format::FourState, 3.0, 1);
    let tree = LevelOrder::build(&states, level, Format::FourState).unwrap();
    assert!(tree.directory_bits() > 0, "the example needs a directory");
    let mut bits = tree.to_bits();
    let last = bits.len() - 40; // inside the last entry's count of ones before its block
    bits.flip(last);
    let err = LevelOrder::from_bits(bits, level, Format::FourState).unwrap_err();
    assert!(
        matches!(err, SuccinctError::DirectoryMismatch { .. }),
        "{err}"
    );
}

/// A dag's bits by hand: header `n` in 2L bits, root, then the nodes' references.
fn dag_bits(level: Level, format: Format, root: u64, nodes: &[[u64; 4]]) -> BitVec {
    let n = nodes.len() as u64;
    let w = ref_width(format, n);
    let mut b = BitVec::new();
    b.push_bits(n, 2 * level.get());
    b.push_bits(root, w);
    for node in nodes {
        for &r in node {
            b.push_bits(r, w);
        }
    }
    b
}

#[test]
fn dag_faults_are_each_refused_by_name() {
    let two = Level::new(2).unwrap();
    let f = Format::FourState;
    // The level-2 map `0123 1111 2222 3333`: node 0 = [0 1 2 3], root = node 1 = [n0 1 2 3].
    let good = dag_bits(two, f, 5, &[[0, 1, 2, 3], [4, 1, 2, 3]]);
    let dag = Dag::from_bits(good.clone(), two, f).unwrap();
    assert_eq!(
        dag.states().iter().map(|s| s.digit()).collect::<String>(),
        "0123111122223333"
    );
    assert_eq!(dag, Dag::build(&dag.states(), two, f).unwrap());

    let err =
        Dag::from_bits(dag_bits(two, f, 5, &[[0, 1, 2, 3], [5, 1, 2, 3]]), two, f).unwrap_err();
    assert_eq!(err, SuccinctError::DagForwardRef { node: 1, target: 1 });
    let err =
        Dag::from_bits(dag_bits(two, f, 5, &[[0, 1, 2, 3], [4, 1, 2, 7]]), two, f).unwrap_err();
    assert!(
        matches!(
            err,
            SuccinctError::DagRefOutOfRange {
                node: 1,
                child: 3,
                value: 7,
                ..
            }
        ),
        "{err}"
    );
    let err =
        Dag::from_bits(dag_bits(two, f, 7, &[[0, 1, 2, 3], [4, 1, 2, 3]]), two, f).unwrap_err();
    assert!(
        matches!(err, SuccinctError::DagRefOutOfRange { node: u64::MAX, .. }),
        "{err}"
    );
    let err =
        Dag::from_bits(dag_bits(two, f, 4, &[[0, 1, 2, 3], [4, 1, 2, 3]]), two, f).unwrap_err();
    assert_eq!(err, SuccinctError::DagUnreachable { node: 1 });
    let chain = [[0, 1, 2, 3], [4, 0, 0, 0], [5, 0, 0, 0]];
    let err = Dag::from_bits(dag_bits(two, f, 6, &chain), two, f).unwrap_err();
    assert_eq!(
        err,
        SuccinctError::DagTooDeep {
            map: 0,
            height: 3,
            level: 2
        }
    );
    let one = Level::new(1).unwrap();
    let err =
        Dag::from_bits(dag_bits(one, f, 5, &[[0, 1, 2, 3], [4, 0, 0, 0]]), one, f).unwrap_err();
    assert!(
        matches!(
            err,
            SuccinctError::DagTooManyNodes {
                count: 2,
                max: 1,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn scene_dag_bits_are_checked_like_a_dag() {
    let levels = [Level::new(3).unwrap(), Level::new(2).unwrap()];
    let mut builder = ommscope::micromap::micromaps::MicromapsBuilder::new();
    for (k, &level) in levels.iter().enumerate() {
        let states = samples::degenerate(level, Format::FourState);
        let raw =
            ommscope::micromap::raw::RawMicromap::from_states(&states, level, Format::FourState)
                .unwrap();
        builder.add(k as u32, level, &raw);
    }
    let maps = builder.finish();
    let dag = SceneDag::build(&maps).unwrap();
    let bits = dag.to_bits();
    assert_eq!(
        SceneDag::from_bits(bits.clone(), &levels, Format::FourState).unwrap(),
        dag
    );
    for len in 0..bits.len() {
        assert!(SceneDag::from_bits(bits.prefix(len), &levels, Format::FourState).is_err());
    }
    for k in 0..bits.len() {
        let mut flipped = bits.clone();
        flipped.flip(k);
        if let Ok(d) = SceneDag::from_bits(flipped, &levels, Format::FourState) {
            d.validate().unwrap();
            for m in 0..2 {
                let _ = d.states(m);
            }
        }
    }
    let err = SceneDag::from_bits(bits, &levels[..1], Format::FourState).unwrap_err();
    assert!(
        matches!(err, SuccinctError::DagMapCount { maps: 2, levels: 1 }),
        "{err}"
    );
}
