//! Lossy collapses against a naive recount: the budget's bound is never exceeded, each mode
//! changes only what it may (unknown-collapse: changed micro-triangles become unknown, so the
//! image stays exact; majority: changed ones become known), the report tells the truth, and
//! sizes only shrink.

use ommscope::micromap::index::Level;
use ommscope::micromap::state::{Format, OpacityState};
use ommscope::micromap::succinct::{
    Compact, Layout, LossyBudget, LossyMode, OpacityTree, SuccinctError, collapse, samples,
};
use proptest::prelude::*;

/// `(made_unknown, made_wrong)` counted one micro-triangle at a time.
fn recount(before: &[OpacityState], after: &[OpacityState]) -> (u64, u64) {
    let mut unknown = 0;
    let mut wrong = 0;
    for (&b, &a) in before.iter().zip(after) {
        if b.is_known() && !a.is_known() {
            unknown += 1;
        }
        if a.is_known() && a != b {
            wrong += 1;
        }
    }
    (unknown, wrong)
}

fn map() -> impl Strategy<Value = (Level, Format, Vec<OpacityState>)> {
    (0u32..=7, any::<bool>(), any::<u64>(), 0u32..3).prop_map(|(level, four, seed, kind)| {
        let level = Level::new(level).unwrap();
        let format = if four {
            Format::FourState
        } else {
            Format::TwoState
        };
        let blobby = samples::blobby(level, format, 1.0 + (seed % 5) as f64, seed);
        let states = match kind {
            0 => blobby,
            1 => samples::noisy(&blobby, format, 0.05, seed),
            _ => samples::noisy(&blobby, format, 1.0, seed),
        };
        (level, format, states)
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn the_bound_is_never_exceeded_and_the_report_is_true(
        (level, format, states) in map(),
        fraction in 0.0f64..0.3,
        target in proptest::option::of(0u64..4000),
        majority in any::<bool>(),
    ) {
        let mode = if majority || format == Format::TwoState {
            LossyMode::Majority
        } else {
            LossyMode::UnknownCollapse
        };
        let max = (fraction * states.len() as f64) as u64;
        let budget = LossyBudget { max_changed: Some(max), target_bits: target };
        let lossy = collapse(&states, level, format, mode, budget).unwrap();
        let (unknown, wrong) = recount(&states, &lossy.states);
        let r = &lossy.report;
        prop_assert_eq!((r.made_unknown, r.made_wrong), (unknown, wrong));
        match mode {
            LossyMode::UnknownCollapse => {
                prop_assert!(unknown <= max, "{} made unknown, bound {}", unknown, max);
                prop_assert_eq!(wrong, 0, "unknown-collapse keeps the image exact");
                for (&b, &a) in states.iter().zip(&lossy.states) {
                    prop_assert!(a == b || !a.is_known());
                }
            }
            LossyMode::Majority => {
                prop_assert!(wrong <= max, "{} made wrong, bound {}", wrong, max);
                for (&b, &a) in states.iter().zip(&lossy.states) {
                    prop_assert!(a == b || a.is_known());
                }
            }
        }
        for &s in &lossy.states {
            prop_assert!(format.holds(s));
        }
        let original = Compact::build(&states, level, format).unwrap().bits();
        let now = Compact::build(&lossy.states, level, format).unwrap().bits();
        prop_assert_eq!(r.original_bits, original);
        prop_assert_eq!(r.bits, now);
        prop_assert!(now <= original);
    }

    #[test]
    fn a_reachable_target_is_met((level, format, states) in map(), target in 0u64..3000) {
        let budget = LossyBudget { max_changed: None, target_bits: Some(target) };
        let lossy = collapse(&states, level, format, LossyMode::Majority, budget).unwrap();
        // A single leaf is the smallest tree there is; below it the target cannot be met.
        let smallest = Compact::build(&samples::uniform(level, OpacityState::Opaque), level, format)
            .unwrap()
            .bits();
        prop_assert!(lossy.report.bits <= target.max(smallest), "{} > {}", lossy.report.bits, target);
    }
}

#[test]
fn without_a_bound_everything_collapses_to_one_leaf() {
    let level = Level::new(6).unwrap();
    let states = samples::blobby(level, Format::FourState, 3.0, 4);
    for mode in [LossyMode::UnknownCollapse, LossyMode::Majority] {
        let lossy = collapse(
            &states,
            level,
            Format::FourState,
            mode,
            LossyBudget::default(),
        )
        .unwrap();
        assert!(
            lossy.states.iter().all(|&s| s == lossy.states[0]),
            "{mode:?}"
        );
        assert_eq!(lossy.report.bits, 1 + 1 + 2);
    }
}

#[test]
fn a_zero_bound_changes_nothing_known() {
    let level = Level::new(6).unwrap();
    let states = samples::blobby(level, Format::FourState, 3.0, 5);
    let budget = LossyBudget {
        max_changed: Some(0),
        target_bits: None,
    };
    let lossy = collapse(
        &states,
        level,
        Format::FourState,
        LossyMode::Majority,
        budget,
    )
    .unwrap();
    assert_eq!(lossy.states, states);
    let lossy = collapse(
        &states,
        level,
        Format::FourState,
        LossyMode::UnknownCollapse,
        budget,
    )
    .unwrap();
    // Only all-unknown subtrees may merge (relabelled, still unknown).
    assert_eq!(lossy.report.made_unknown, 0);
    for (&b, &a) in states.iter().zip(&lossy.states) {
        assert!(a == b || (!a.is_known() && !b.is_known()));
    }
}

#[test]
fn bits_shrink_as_the_budget_grows() {
    let level = Level::new(7).unwrap();
    let states = samples::blobby(level, Format::FourState, 2.0, 6);
    for mode in [LossyMode::UnknownCollapse, LossyMode::Majority] {
        let mut previous = u64::MAX;
        for max in [0u64, 16, 64, 256, 1024, 4096] {
            let budget = LossyBudget {
                max_changed: Some(max),
                target_bits: None,
            };
            let r = collapse(&states, level, Format::FourState, mode, budget)
                .unwrap()
                .report;
            assert!(r.changed() <= max);
            // Greedy is not monotone in general; on this map it is, and it should stay so.
            assert!(
                r.bits <= previous,
                "{mode:?} max {max}: {} after {previous}",
                r.bits
            );
            previous = r.bits;
        }
    }
}

#[test]
fn unknown_collapse_needs_four_states_and_layouts_carry_the_report() {
    let level = Level::new(3).unwrap();
    let states = samples::blobby(level, Format::TwoState, 2.0, 1);
    let err = collapse(
        &states,
        level,
        Format::TwoState,
        LossyMode::UnknownCollapse,
        LossyBudget::default(),
    )
    .unwrap_err();
    assert_eq!(err, SuccinctError::UnknownNeedsFourState);
    let layout: Layout = "majority:5".parse().unwrap();
    let tree = layout.build(&states, level, Format::TwoState).unwrap();
    let report = tree.lossy_report().unwrap();
    assert!(report.made_wrong <= 5);
    assert_eq!(tree.bits(), report.bits);
    assert!(
        "unknown"
            .parse::<Layout>()
            .unwrap_err()
            .contains("needs a budget")
    );
    assert!("majority:x".parse::<Layout>().is_err());
    assert_eq!(
        "unknown:12".parse::<Layout>().unwrap().to_string(),
        "unknown:12"
    );
}
