//! Seeded example maps for tests, benchmarks and the CLI's demos: uniform, noisy, blobby
//! (spatially coherent, like a baked leaf card) and the talk's degenerate map.

use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

use crate::micromap::index::{Level, MicroTriangle};
use crate::micromap::state::{Format, OpacityState};

/// Every micro-triangle in `state`.
pub fn uniform(level: Level, state: OpacityState) -> Vec<OpacityState> {
    vec![state; level.micro_triangle_count() as usize]
}

/// The talk's "Degenerate Trees" map: states `0 1 2 3` repeated (4-state) or `0 1` repeated
/// (2-state), so every node's children differ and every node is internal.
pub fn degenerate(level: Level, format: Format) -> Vec<OpacityState> {
    let n = match format {
        Format::TwoState => 2,
        Format::FourState => 4,
    };
    (0..level.micro_triangle_count())
        .map(|i| OpacityState::ALL[(i % n) as usize])
        .collect()
}

/// A state the format holds, uniformly at random.
fn random_state(rng: &mut SmallRng, format: Format) -> OpacityState {
    match format {
        Format::TwoState => OpacityState::ALL[rng.random_range(0..2usize)],
        Format::FourState => OpacityState::ALL[rng.random_range(0..4usize)],
    }
}

/// `base` with each micro-triangle replaced by a random state with probability `noise`
/// (`0.0..=1.0`; `1.0` = fully random).
pub fn noisy(base: &[OpacityState], format: Format, noise: f64, seed: u64) -> Vec<OpacityState> {
    let mut rng = SmallRng::seed_from_u64(seed);
    base.iter()
        .map(|&s| {
            if rng.random::<f64>() < noise {
                random_state(&mut rng, format)
            } else {
                s
            }
        })
        .collect()
}

/// A spatially coherent map: a smooth alpha `a(u, v)` (three random plane waves) thresholded
/// at 0 the way a conservative bake classifies: opaque where `a > 0` at the three corners and
/// the centroid, transparent where `a < 0` at all four, unknown (leaning by the centroid)
/// between, which 2-state maps resolve to the lean. `frequency` (~1..=8) sets the blob count.
pub fn blobby(level: Level, format: Format, frequency: f64, seed: u64) -> Vec<OpacityState> {
    let mut rng = SmallRng::seed_from_u64(seed ^ 0xB10B_B1E5);
    let waves: Vec<[f64; 4]> = (0..3)
        .map(|_| {
            let angle = rng.random::<f64>() * std::f64::consts::TAU;
            let f = frequency * (0.5 + rng.random::<f64>());
            [
                f * angle.cos(),
                f * angle.sin(),
                rng.random::<f64>() * std::f64::consts::TAU,
                0.5 + rng.random::<f64>(),
            ]
        })
        .collect();
    let offset = rng.random::<f64>() - 0.5;
    let alpha = |u: f64, v: f64| {
        offset
            + waves
                .iter()
                .map(|[fu, fv, phase, amp]| {
                    amp * (std::f64::consts::TAU * (fu * u + fv * v) + phase).sin()
                })
                .sum::<f64>()
    };
    let n = level.segments() as f64;
    (0..level.micro_triangle_count())
        .map(|i| {
            let Ok(tri) = MicroTriangle::from_index(i, level) else {
                return OpacityState::Transparent;
            };
            let [cu, cv] = tri.centroid();
            let center = alpha(cu, cv);
            let corners = tri.corners.map(|[a, b]| alpha(a as f64 / n, b as f64 / n));
            let lean_opaque = center > 0.0;
            if format == Format::TwoState {
                return if lean_opaque {
                    OpacityState::Opaque
                } else {
                    OpacityState::Transparent
                };
            }
            if center > 0.0 && corners.iter().all(|&a| a > 0.0) {
                OpacityState::Opaque
            } else if center < 0.0 && corners.iter().all(|&a| a < 0.0) {
                OpacityState::Transparent
            } else if lean_opaque {
                OpacityState::UnknownOpaque
            } else {
                OpacityState::UnknownTransparent
            }
        })
        .collect()
}
