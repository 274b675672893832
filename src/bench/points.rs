//! Seeded barycentric point sets: uniform points and edge-heavy points (on and a few ulps off
//! the micro-edges and micro-vertices of a level, and the macro triangle's border).

use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

use crate::micromap::index::{Level, check_point};

/// `n` points uniform in the triangle (`u, v` multiples of 2^-24, reflected into `u + v <= 1`).
pub fn uniform(n: usize, seed: u64) -> Vec<[f32; 2]> {
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut points = Vec::with_capacity(n);
    while points.len() < n {
        let (mut u, mut v): (f32, f32) = (rng.random(), rng.random());
        if u + v > 1.0 {
            (u, v) = (1.0 - u, 1.0 - v);
        }
        if check_point(u, v).is_ok() && (u as f64 + v as f64) <= 1.0 {
            points.push([u, v]);
        }
    }
    points
}

/// Moves `x` by `steps` ulps (negative: down).
pub fn nudge(mut x: f32, steps: i32) -> f32 {
    for _ in 0..steps.unsigned_abs() {
        x = if steps > 0 {
            x.next_up()
        } else {
            x.next_down()
        };
    }
    x
}

/// `n` points on the micro-edges and micro-vertices of `level` (vertical, horizontal and
/// diagonal lines, the macro border included), each coordinate then moved by -4..=4 ulps.
/// Every point is inside the triangle up to the tolerance of `check_point`.
pub fn edge_heavy(n: usize, level: Level, seed: u64) -> Vec<[f32; 2]> {
    let mut rng = SmallRng::seed_from_u64(seed ^ 0xED6E_5EED);
    let nseg = level.segments();
    let inv = 1.0 / nseg as f32;
    let mut points = Vec::with_capacity(n);
    while points.len() < n {
        let k = rng.random_range(0..=nseg) as f32 * inv;
        let t: f32 = rng.random();
        let (u, v) = match rng.random_range(0..4u32) {
            0 => (k, t * (1.0 - k)),
            1 => (t * (1.0 - k), k),
            2 => {
                let u = t * k;
                (u, k - u)
            }
            _ => {
                let b = rng.random_range(0..=nseg - (k * nseg as f32) as u32) as f32 * inv;
                (k, b)
            }
        };
        let u = nudge(u, rng.random_range(-4..=4));
        let v = nudge(v, rng.random_range(-4..=4));
        if check_point(u, v).is_ok() {
            points.push([u, v]);
        }
    }
    points
}
