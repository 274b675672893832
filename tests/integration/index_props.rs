//! Property tests of the index against an exact-rational oracle (num-rational): the exact
//! variant picks the owner the Vulkan rule picks in exact arithmetic, its micro-triangle holds
//! the point, all variants agree away from micro-edges, and no input panics.

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};
use ommscope::micromap::index::{
    self, IndexError, Level, MicroTriangle, TOLERANCE, Variant, exact, reference,
};
use proptest::prelude::*;

fn rat(x: f32) -> BigRational {
    BigRational::from_float(x).expect("finite")
}

fn int(x: i64) -> BigRational {
    BigRational::from_integer(BigInt::from(x))
}

/// The Vulkan rule in exact rational arithmetic: `(iu, iv, inverted)`.
fn owner_rational(u: f32, v: f32, level: Level) -> (u32, u32, bool) {
    let n = level.segments() as i64;
    let clamp = |x: BigRational| x.max(BigRational::zero()).min(BigRational::one());
    let (u, v) = (clamp(rat(u)), clamp(rat(v)));
    let (fu, fv) = (&u * int(n), &v * int(n));
    let (cu, cv) = (fu.floor(), fv.floor());
    let (uf, vf) = (&fu - &cu, &fv - &cv);
    let mut iu = cu.to_integer().to_i64().unwrap().min(n - 1);
    let iv = cv.to_integer().to_i64().unwrap().min(n - 1);
    let iuv = iu + iv;
    if iuv >= n {
        iu -= iuv - n + 1;
    }
    let inverted = uf + vf >= BigRational::one() && iuv < n - 1;
    (iu as u32, iv as u32, inverted)
}

/// Closed containment in exact rationals.
fn holds_rational(tri: &MicroTriangle, u: f32, v: f32) -> bool {
    let n = int(tri.level.segments() as i64);
    let (su, sv) = (rat(u) * &n, rat(v) * &n);
    let [a, b] = tri.corners[0];
    let (a, b) = (int(a as i64), int(b as i64));
    if tri.upright {
        su >= a && sv >= b && &su + &sv <= &a + &b + int(1)
    } else {
        su <= a && sv <= b && &su + &sv >= &a + &b - int(1)
    }
}

/// Distance (in barycentric units) from the point to the nearest line of the level's grid.
fn distance_to_micro_edges(u: f32, v: f32, level: Level) -> f64 {
    let n = int(level.segments() as i64);
    let (fu, fv) = (rat(u) * &n, rat(v) * &n);
    let (uf, vf) = (&fu - fu.floor(), &fv - fv.floor());
    let one = BigRational::one();
    let candidates = [
        uf.clone(),
        &one - &uf,
        vf.clone(),
        &one - &vf,
        (&uf + &vf - &one).abs(),
    ];
    let d = candidates.into_iter().min().unwrap();
    d.to_f64().unwrap() / level.segments() as f64
}

fn level() -> impl Strategy<Value = Level> {
    (0u32..=12).prop_map(|l| Level::new(l).unwrap())
}

/// Floats in `[0, 1]` spread over every exponent (from their bit patterns).
fn unit_float() -> impl Strategy<Value = f32> {
    (0u32..=0x3f80_0000).prop_map(f32::from_bits)
}

/// A level and a point near its grid: on a lattice line or vertex, moved by a few ulps.
fn near_grid() -> impl Strategy<Value = (Level, f32, f32)> {
    (
        level(),
        0u32..=4096,
        0u32..=4096,
        0u32..4,
        0.0f32..1.0,
        -6i32..=6,
        -6i32..=6,
    )
        .prop_map(|(level, a, b, kind, t, du, dv)| {
            let n = level.segments();
            let (a, b) = (a % (n + 1), b % (n + 1));
            let k = a as f32 / n as f32;
            let (u, v) = match kind {
                0 => (k, t * (1.0 - k)),
                1 => (t * (1.0 - k), k),
                2 => (t * k, k - t * k),
                _ => (k, (b.min(n - a)) as f32 / n as f32),
            };
            let nudge = ommscope::bench::points::nudge;
            (level, nudge(u, du), nudge(v, dv))
        })
}

/// A level and a point inside the triangle up to the tolerance: spread over every exponent,
/// near the level's grid, or a little outside the legs.
fn case() -> impl Strategy<Value = (Level, f32, f32)> {
    prop_oneof![
        (level(), unit_float(), unit_float()),
        near_grid(),
        near_grid(),
        near_grid(),
        (level(), unit_float(), -1.0e-4f32..1.0e-4),
    ]
    .prop_filter("inside the tolerance", |&(_, u, v)| {
        index::check_point(u, v).is_ok()
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

    #[test]
    fn exact_variant_picks_the_exact_owner((level, u, v) in case()) {
        let want = owner_rational(u, v, level);
        prop_assert_eq!(exact::cell(u, v, level), want, "exact at ({:e}, {:e}) level {}", u, v, level);
        prop_assert_eq!(reference::cell(u, v, level), want, "f64 oracle at ({:e}, {:e})", u, v);
        let (iu, iv, inverted) = want;
        prop_assert_eq!(
            exact::uv2index(u, v, level),
            index::cell_to_index(iu, iv, inverted, level)
        );
    }

    #[test]
    fn exact_micro_triangle_holds_the_point((level, u, v) in case()) {
        let inside = u >= 0.0 && v >= 0.0 && rat(u) + rat(v) <= BigRational::one();
        prop_assume!(inside);
        let i = index::uv2index(Variant::Exact, u, v, level).unwrap();
        let tri = MicroTriangle::from_index(i, level).unwrap();
        prop_assert!(holds_rational(&tri, u, v), "({:e}, {:e}) not in {:?}", u, v, tri);
        prop_assert!(tri.contains(u, v), "MicroTriangle::contains disagrees at ({:e}, {:e})", u, v);
    }

    #[test]
    fn variants_agree_away_from_micro_edges(a in 0.0f32..1.0, b in 0.0f32..1.0, level in level()) {
        let (u, v) = if a + b > 1.0 { (1.0 - a, 1.0 - b) } else { (a, b) };
        prop_assume!(u >= 0.0 && v >= 0.0 && rat(u) + rat(v) <= BigRational::one());
        // Farther than the tolerance (2^-16) from every grid line, f32 rounding of the
        // other variants cannot cross an edge.
        prop_assume!(distance_to_micro_edges(u, v, level) > TOLERANCE as f64);
        let want = exact::uv2index(u, v, level);
        for variant in Variant::ALL {
            prop_assert_eq!(variant.index_unchecked(u, v, level), want, "{} at ({:e}, {:e})", variant, u, v);
        }
    }

    #[test]
    fn no_input_panics(ub in any::<u32>(), vb in any::<u32>(), level in level()) {
        let (u, v) = (f32::from_bits(ub), f32::from_bits(vb));
        let count = level.micro_triangle_count();
        for variant in Variant::ALL {
            prop_assert!(variant.index_unchecked(u, v, level) < count);
            match index::uv2index(variant, u, v, level) {
                Ok(i) => prop_assert!(i < count),
                Err(IndexError::NotANumber(_)) => prop_assert!(u.is_nan() || v.is_nan()),
                Err(IndexError::Infinite(_)) => prop_assert!(u.is_infinite() || v.is_infinite()),
                Err(IndexError::Outside { .. }) => prop_assert!(index::check_point(u, v).is_err()),
                Err(e) => prop_assert!(false, "unexpected error {}", e),
            }
        }
    }
}
