//! A slow, independent oracle for the index: what `ommscope bench index` and the tests
//! measure every variant against.
//!
//! - The cell and orientation follow the Vulkan rule in **f64**. For f32 inputs this is exact:
//!   `u·N`, `floor` and the fractional parts are exact in f64, and the only inexact step, the
//!   sum `uf + vf`, can only round across 1 if the exact sum lies within 2^-54 of it, which
//!   needs `hi >= 1/2` and `lo > 2^-24`; then both are multiples of 2^-47 and their sum fits
//!   in f64's 53 bits, so it does not round at all.
//! - The index of that micro-triangle comes from the talk's recursion run in exact integer
//!   arithmetic on its centroid ([`super::path_of_rational`]), not from the bit tricks of
//!   the reference code.

use super::{Level, path_of_rational};

/// The grid cell and orientation `(iu, iv, inverted)` that own `(u, v)`; finite input.
pub fn cell(u: f32, v: f32, level: Level) -> (u32, u32, bool) {
    let n = level.segments() as f64;
    let u = (u as f64).clamp(0.0, 1.0);
    let v = (v as f64).clamp(0.0, 1.0);
    let (fu, fv) = (u * n, v * n);
    let (cu, cv) = (fu.floor(), fv.floor());
    let (uf, vf) = (fu - cu, fv - cv);
    let top = n - 1.0;
    let (mut iu, iv) = (cu.min(top), cv.min(top));
    let iuv = iu + iv;
    if iuv > top {
        iu -= iuv - top;
    }
    let inverted = uf + vf >= 1.0 && iuv < top;
    (iu as u32, iv as u32, inverted)
}

/// The index that owns `(u, v)` at `level`; finite input.
pub fn uv2index(u: f32, v: f32, level: Level) -> u32 {
    let (iu, iv, inverted) = cell(u, v, level);
    let d = 3 * level.segments() as i64;
    let off = if inverted { 2 } else { 1 };
    let (cu, cv) = (3 * iu as i64 + off, 3 * iv as i64 + off);
    path_of_rational(cu, cv, d, level).0
}
