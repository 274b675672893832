//! The Vulkan rule evaluated without rounding error: the index every variant should give.
//!
//! Everything the reference code computes before its sum is exact in f32: `u·2^L` is a power
//! of two scaling, and `fu - floor(fu)` only drops the integer bits. The sum `uf + vf` is not.
//! This variant decides `uf + vf >= 1` exactly instead: with `hi = max(uf, vf)` and
//! `lo = min(uf, vf)`, both in `[0, 1)`,
//!
//! - if `hi < 0.5` the sum is below 1;
//! - otherwise `1 - hi` is exact (Sterbenz: `hi` and 1 are within a factor of two), so
//!   `lo >= 1 - hi` is the exact comparison.
//!
//! Cost: the reference code plus one `max`, one `min`, one compare. The WGSL twin uses the
//! same three operations, which no reassociation can break.

use super::{Level, cell_to_index, quantize};

/// `true` iff `a + b >= 1` in exact arithmetic, for `a, b` in `[0, 1)`.
#[inline]
pub fn fractions_reach_one(a: f32, b: f32) -> bool {
    let hi = a.max(b);
    let lo = a.min(b);
    hi >= 0.5 && lo >= 1.0 - hi
}

/// The exact index. Never panics; NaN input gives an in-range but meaningless index.
#[inline]
pub fn uv2index(u: f32, v: f32, level: Level) -> u32 {
    let (iu, iv, iuv, uf, vf) = quantize(u, v, level);
    let inverted = fractions_reach_one(uf, vf) && iuv < level.segments() - 1;
    cell_to_index(iu, iv, inverted, level)
}

/// The grid cell and orientation the exact rule picks: `(iu, iv, inverted)`.
#[inline]
pub fn cell(u: f32, v: f32, level: Level) -> (u32, u32, bool) {
    let (iu, iv, iuv, uf, vf) = quantize(u, v, level);
    (
        iu,
        iv,
        fractions_reach_one(uf, vf) && iuv < level.segments() - 1,
    )
}
