//! `BarycentricsToSpaceFillingCurveIndex` of the `VK_EXT_opacity_micromap` appendix, as
//! written, in f32.
//!
//! Clamp `u` and `v` to `[0, 1]`, quantize to the cell `(floor(u·N), floor(v·N))`, move cells
//! past the hypotenuse back into the last micro-triangle of their row, pick the inverted
//! micro-triangle when `uf + vf >= 1.0` (off the last diagonal), then interleave bits
//! ([`super::cell_to_index`]).
//!
//! The one rounding step is `uf + vf`: when the fractional parts sum to just below 1 the f32
//! sum can round up to `1.0` and the point lands in the inverted micro-triangle next to the
//! one that holds it (see `tests/integration/index_hard_cases.rs`). Cost: about 40 integer and float ops,
//! no branches but the clamps.

use super::{Level, cell_to_index, quantize};

/// The Vulkan reference code. Never panics; NaN is clamped like the C code's `clamp` would
/// leave it, and `as u32` saturates it to 0.
#[inline]
pub fn uv2index(u: f32, v: f32, level: Level) -> u32 {
    let (iu, iv, iuv, uf, vf) = quantize(u, v, level);
    let inverted = uf + vf >= 1.0 && iuv < level.segments() - 1;
    cell_to_index(iu, iv, inverted, level)
}
