//! The named hard cases of uv2index, each with the answer the Vulkan rule gives in exact
//! arithmetic, worked out by hand (the cell `(iu, iv)` and whether the point is in its upright
//! or inverted micro-triangle), and with the f32 variants that are known to get it wrong.
//!
//! The rates at which the f32 variants go wrong on large samples are measured by
//! `ommscope bench index` (see the README); `error_rates_on_large_samples` below keeps the
//! exact variant at zero on the same sets.

use ommscope::bench::points;
use ommscope::micromap::index::{
    self, IndexError, Level, MicroTriangle, TOLERANCE, Variant, cell_to_index, reference,
};

struct Case {
    name: &'static str,
    u: f32,
    v: f32,
    level: u32,
    /// `(iu, iv, inverted)` by the rule: larger-u, larger-v, larger-(u+v) side owns an edge.
    owner: (u32, u32, bool),
    /// Variants known to return another micro-triangle here.
    wrong: &'static [Variant],
}

const P: fn(i32) -> f32 = |e| 2f32.powi(e);

fn cases() -> Vec<Case> {
    use Variant::{Discrete, Recursive};
    let nudge = points::nudge;
    vec![
        Case {
            name: "micro-vertex (1/4, 1/4) at level 2: upright micro-triangle it starts",
            u: 0.25,
            v: 0.25,
            level: 2,
            owner: (1, 1, false),
            wrong: &[],
        },
        Case {
            name: "vertical micro-edge u = 1/2 at level 1: the R side",
            u: 0.5,
            v: 0.1,
            level: 1,
            owner: (1, 0, false),
            wrong: &[],
        },
        Case {
            name: "horizontal micro-edge v = 1/2 at level 1: the T side",
            u: 0.1,
            v: 0.5,
            level: 1,
            owner: (0, 1, false),
            wrong: &[],
        },
        Case {
            name: "diagonal micro-edge u + v = 1/2 at level 1: the inverted M",
            u: 0.25,
            v: 0.25,
            level: 1,
            owner: (0, 0, true),
            wrong: &[],
        },
        Case {
            name: "v = 1/4 inside M at level 2, where mflip reverses the v tie",
            u: 0.375,
            v: 0.25,
            level: 2,
            owner: (1, 1, false),
            wrong: &[],
        },
        Case {
            name: "macro corner w (0, 0) at level 12",
            u: 0.0,
            v: 0.0,
            level: 12,
            owner: (0, 0, false),
            wrong: &[],
        },
        Case {
            name: "macro corner u (1, 0) at level 12",
            u: 1.0,
            v: 0.0,
            level: 12,
            owner: (4095, 0, false),
            wrong: &[],
        },
        Case {
            name: "macro corner v (0, 1) at level 12",
            u: 0.0,
            v: 1.0,
            level: 12,
            owner: (0, 4095, false),
            wrong: &[],
        },
        Case {
            name: "macro edge v = 0 at level 5, u = 17/32",
            u: 17.0 / 32.0,
            v: 0.0,
            level: 5,
            owner: (17, 0, false),
            wrong: &[],
        },
        Case {
            name: "hypotenuse micro-vertex (1/2, 1/2) at level 3: last upright of row 4",
            u: 0.5,
            v: 0.5,
            level: 3,
            owner: (3, 4, false),
            wrong: &[],
        },
        Case {
            name: "u + v exceeds 1 by 3 ulps at level 4: clamped into row 4",
            u: 0.75,
            v: nudge(0.25, 3),
            level: 4,
            owner: (11, 4, false),
            wrong: &[],
        },
        Case {
            name: "u = -0.0 at level 3",
            u: -0.0,
            v: 0.3,
            level: 3,
            owner: (0, 2, false),
            wrong: &[],
        },
        Case {
            name: "v = -0.0 on the diagonal u = 1/2 at level 1",
            u: 0.5,
            v: -0.0,
            level: 1,
            owner: (1, 0, false),
            wrong: &[],
        },
        Case {
            name: "u subnormal (2^-149) on v = 1/4 at level 2",
            u: f32::from_bits(1),
            v: 0.25,
            level: 2,
            owner: (0, 1, false),
            wrong: &[],
        },
        Case {
            name: "u just below 1 at level 12",
            u: 1.0 - P(-24),
            v: 0.0,
            level: 12,
            owner: (4095, 0, false),
            wrong: &[],
        },
        Case {
            name: "v just below 1 with u subnormal at level 12",
            u: f32::from_bits(3),
            v: 1.0 - P(-24),
            level: 12,
            owner: (0, 4095, false),
            wrong: &[],
        },
        Case {
            name: "u = v = 1/2 - 2^-25 at level 1: inside the inverted M, by its corner",
            u: 0.5 - P(-25),
            v: 0.5 - P(-25),
            level: 1,
            owner: (0, 0, true),
            wrong: &[],
        },
        // The Vulkan code's one rounding step: fractional parts 1/2 and 1/2 - 2^-25 sum to
        // 1 - 2^-25, which rounds (to even) to 1.0 in f32, so it flips to the inverted M.
        // The talk's recursion rounds u + v = 1/2 - 2^-26 up to 1/2 and loses w > 1/2 as well.
        Case {
            name: "fractions 1/2 + (1/2 - 2^-25) round to 1.0 at level 1",
            u: 0.25,
            v: 0.25 - P(-26),
            level: 1,
            owner: (0, 0, false),
            wrong: &[Discrete, Recursive],
        },
        Case {
            name: "the same sum next to the w corner at level 12",
            u: P(-13),
            v: P(-13) - P(-37),
            level: 12,
            owner: (0, 0, false),
            wrong: &[Discrete, Recursive],
        },
        // The recursion's own rounding: w = 1 - (u + v) = 1/2 + 2^-25 rounds to 1/2, so the
        // point leaves L; the Vulkan code's fractions (1 - 2^-24 and 2^-148) stay below 1.
        Case {
            name: "w = 1/2 + 2^-25 rounds to 1/2 in the recursion at level 1",
            u: 0.5 - P(-25),
            v: f32::from_bits(2),
            level: 1,
            owner: (0, 0, false),
            wrong: &[Recursive],
        },
        // Found by `ommscope bench index` on its edge-heavy set (owner checked by hand):
        // one ulp right of the micro-vertex (11/16, 2/16), a hair below its row.
        Case {
            name: "one ulp right of micro-vertex (11/16, 2/16) at level 4",
            u: f32::from_bits(1060110338),
            v: f32::from_bits(1040187391),
            level: 4,
            owner: (11, 1, true),
            wrong: &[Recursive],
        },
        // Exactly on the vertical micro-edge u = 5/256: the recursion's rounding moves it left.
        Case {
            name: "on the vertical micro-edge u = 5/256 at level 8",
            u: 5.0 / 256.0,
            v: f32::from_bits(1052998301),
            level: 8,
            owner: (5, 97, false),
            wrong: &[Recursive],
        },
    ]
}

#[test]
fn every_hard_case_has_its_expected_owner() {
    for case in cases() {
        let level = Level::new(case.level).unwrap();
        let (iu, iv, inverted) = case.owner;
        let want = cell_to_index(iu, iv, inverted, level);
        // The hand-worked owner agrees with the slow oracle, and its micro-triangle holds the
        // point (after clamping into the triangle).
        assert_eq!(
            reference::cell(case.u, case.v, level),
            case.owner,
            "{}: oracle",
            case.name
        );
        let tri = MicroTriangle::from_index(want, level).unwrap();
        let (cu, cv) = (case.u.clamp(0.0, 1.0), case.v.clamp(0.0, 1.0));
        if (cu as f64 + cv as f64) <= 1.0 {
            assert!(
                tri.contains(cu, cv),
                "{}: owner does not hold it",
                case.name
            );
        }
        for variant in Variant::ALL {
            let got = index::uv2index(variant, case.u, case.v, level).unwrap();
            if case.wrong.contains(&variant) {
                assert_ne!(
                    got, want,
                    "{}: {variant} was expected to fail here",
                    case.name
                );
            } else {
                assert_eq!(got, want, "{}: {variant}", case.name);
            }
        }
    }
}

#[test]
fn every_level_indexes_the_corners_and_the_centre() {
    for level in Level::all() {
        let n = level.segments();
        let exact = |u, v| index::uv2index(Variant::Exact, u, v, level).unwrap();
        assert_eq!(exact(0.0, 0.0), cell_to_index(0, 0, false, level));
        assert_eq!(exact(1.0, 0.0), cell_to_index(n - 1, 0, false, level));
        assert_eq!(exact(0.0, 1.0), cell_to_index(0, n - 1, false, level));
        let c = exact(1.0 / 3.0, 1.0 / 3.0);
        assert!(
            MicroTriangle::from_index(c, level)
                .unwrap()
                .contains(1.0 / 3.0, 1.0 / 3.0)
        );
    }
}

#[test]
fn nan_and_infinities_are_errors_not_indices() {
    let level = Level::new(6).unwrap();
    for variant in Variant::ALL {
        assert_eq!(
            index::uv2index(variant, f32::NAN, 0.2, level),
            Err(IndexError::NotANumber("u"))
        );
        assert_eq!(
            index::uv2index(variant, 0.2, f32::NAN, level),
            Err(IndexError::NotANumber("v"))
        );
        assert_eq!(
            index::uv2index(variant, f32::INFINITY, 0.0, level),
            Err(IndexError::Infinite("u"))
        );
        assert_eq!(
            index::uv2index(variant, 0.0, f32::NEG_INFINITY, level),
            Err(IndexError::Infinite("v"))
        );
    }
}

#[test]
fn the_tolerance_separates_clamping_from_errors() {
    let level = Level::new(8).unwrap();
    let inside = TOLERANCE * 0.5;
    let beyond = TOLERANCE * 2.0;
    // Within the tolerance: clamped onto the border.
    assert_eq!(
        index::uv2index(Variant::Exact, -inside, 0.3, level).unwrap(),
        index::uv2index(Variant::Exact, 0.0, 0.3, level).unwrap()
    );
    assert_eq!(
        index::uv2index(Variant::Exact, 0.3, -inside, level).unwrap(),
        index::uv2index(Variant::Exact, 0.3, 0.0, level).unwrap()
    );
    let past_hypotenuse = index::uv2index(Variant::Exact, 0.5 + inside, 0.5, level).unwrap();
    assert!(
        MicroTriangle::from_index(past_hypotenuse, level)
            .unwrap()
            .upright
    );
    // Beyond it: an error that names the distance.
    for (u, v) in [
        (-beyond, 0.3),
        (0.3, -beyond),
        (0.5 + beyond, 0.5),
        (2.0, -1.0),
    ] {
        match index::uv2index(Variant::Exact, u, v, level) {
            Err(IndexError::Outside { distance, .. }) => assert!(distance > TOLERANCE as f64),
            other => panic!("({u}, {v}) gave {other:?}"),
        }
    }
    let message = index::uv2index(Variant::Exact, 0.9, 0.9, level)
        .unwrap_err()
        .to_string();
    assert!(message.contains("outside the triangle"), "{message}");
}

#[test]
fn levels_past_12_are_refused() {
    assert_eq!(Level::new(13), Err(IndexError::LevelTooHigh(13)));
    assert!("12".parse::<Level>().is_ok());
    assert!(
        "13".parse::<Level>()
            .unwrap_err()
            .to_string()
            .contains("maximum of 12")
    );
    assert!(matches!(
        "x".parse::<Level>(),
        Err(IndexError::LevelNotANumber(_))
    ));
    assert!(matches!(
        "-1".parse::<Level>(),
        Err(IndexError::LevelNotANumber(_))
    ));
}

#[test]
fn error_rates_on_large_samples() {
    // The same sets as `ommscope bench index`, smaller. The exact variant is never wrong; the
    // f32 variants are wrong on a measurable share of edge-heavy points (reported, and held
    // loosely so a change in their failure rate shows up).
    for l in [4, 12] {
        let level = Level::new(l).unwrap();
        for (set, pts) in [
            ("uniform", points::uniform(100_000, 7)),
            ("edge", points::edge_heavy(100_000, level, 7)),
        ] {
            let mut wrong = [0usize; 3];
            for &[u, v] in &pts {
                let truth = reference::uv2index(u, v, level);
                for (k, variant) in Variant::ALL.into_iter().enumerate() {
                    wrong[k] += (variant.index_unchecked(u, v, level) != truth) as usize;
                }
            }
            eprintln!(
                "level {l} {set}: recursive {} discrete {} exact {} wrong of {}",
                wrong[0],
                wrong[1],
                wrong[2],
                pts.len()
            );
            assert_eq!(
                wrong[2], 0,
                "exact variant wrong on {set} points at level {l}"
            );
            if set == "edge" {
                assert!(
                    wrong[0] > 0,
                    "the talk's f32 recursion should fail on edge points"
                );
                assert!(
                    wrong[1] > 0,
                    "the Vulkan f32 code should fail on edge points"
                );
            }
        }
    }
}
