//! Arithmetic that gives the same bits on every machine: `f64` vectors with `+ - × ÷` and
//! `sqrt` only (all correctly rounded by IEEE 754, and Rust never fuses them), a sine and
//! cosine of our own (the platform's `sin` may differ in the last bit between C libraries), and
//! a fixed pseudo-random generator (SplitMix64; `rand`'s `SmallRng` is documented as
//! non-portable, so it cannot promise the same scene on every platform and release).

use std::f64::consts::{FRAC_2_PI, FRAC_PI_2};

/// A point or direction, metres.
pub(crate) type V3 = [f64; 3];

pub(crate) fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

pub(crate) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

pub(crate) fn length(a: V3) -> f64 {
    dot(a, a).sqrt()
}

/// `a` scaled to unit length; `fallback` when `a` is (nearly) zero.
pub(crate) fn normalize_or(a: V3, fallback: V3) -> V3 {
    let l = length(a);
    if l > 1e-12 {
        scale(a, 1.0 / l)
    } else {
        fallback
    }
}

/// Rounds to `f32`, the precision the file stores.
pub(crate) fn f32s(a: V3) -> [f32; 3] {
    [a[0] as f32, a[1] as f32, a[2] as f32]
}

/// `(sin x, cos x)` for `|x|` up to a few thousand radians, accurate to about 1e-15, from a
/// quadrant reduction and Taylor polynomials on `[-π/4, π/4]`: the same bits everywhere.
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    let q = (x * FRAC_2_PI).round();
    let r = x - q * FRAC_PI_2;
    let r2 = r * r;
    // sin r = r (1 - r²/3! (1 - r²/(4·5) (1 - …))), to r^17; cos likewise to r^18.
    let mut s = 1.0;
    let mut c = 1.0;
    for k in (1..=8).rev() {
        let k = k as f64;
        s = 1.0 - r2 / ((2.0 * k) * (2.0 * k + 1.0)) * s;
        c = 1.0 - r2 / ((2.0 * k - 1.0) * (2.0 * k)) * c;
    }
    let s = r * s;
    match (q as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// The unit quaternion `[x, y, z, w]` of a rotation by `angle` radians about the unit `axis`.
pub(crate) fn quat_axis_angle(axis: V3, angle: f64) -> [f64; 4] {
    let (s, c) = sin_cos(0.5 * angle);
    [axis[0] * s, axis[1] * s, axis[2] * s, c]
}

/// Hamilton product `a · b` (apply `b`, then `a`).
pub(crate) fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

/// `v` rotated by the unit quaternion `q`.
#[cfg(test)]
pub(crate) fn quat_rotate(q: [f64; 4], v: V3) -> V3 {
    let u = [q[0], q[1], q[2]];
    let t = scale(cross(u, v), 2.0);
    add(add(v, scale(t, q[3])), cross(u, t))
}

/// SplitMix64 (Steele, Lea and Flood 2014): tiny, fast, and fixed forever, so a seed names
/// the same scene on every machine.
#[derive(Clone, Debug)]
pub(crate) struct Rng(u64);

impl Rng {
    pub(crate) fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`, 53 bits.
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_matches_std() {
        for i in -2000..=2000 {
            let x = i as f64 * 0.01;
            let (s, c) = sin_cos(x);
            assert!((s - x.sin()).abs() < 1e-14, "sin {x}");
            assert!((c - x.cos()).abs() < 1e-14, "cos {x}");
        }
    }

    #[test]
    fn quaternions_rotate() {
        let q = quat_axis_angle([0.0, 1.0, 0.0], FRAC_PI_2);
        let v = quat_rotate(q, [1.0, 0.0, 0.0]);
        assert!(length(sub(v, [0.0, 0.0, -1.0])) < 1e-14);
        let r = quat_mul(q, quat_axis_angle([1.0, 0.0, 0.0], FRAC_PI_2));
        let v = quat_rotate(r, [0.0, 1.0, 0.0]);
        // X turns +Y to +Z, then Y turns +Z to +X.
        assert!(length(sub(v, [1.0, 0.0, 0.0])) < 1e-14);
    }

    #[test]
    fn rng_is_splitmix64() {
        // First output of SplitMix64 seeded with 0 (reference value).
        assert_eq!(Rng::new(0).next_u64(), 0xE220_A839_7B1D_CDAF);
    }
}
