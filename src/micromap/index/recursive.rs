//! The talk's recursive `uv2index` ("Opacity Micromaps Lookup Function – 2"), in f32.
//!
//! ```text
//! def uv2index(u, v, level):
//!     w = (1.0 - (u + v))
//!     def rec(i, d, mflip, tflip, u, v, w):
//!         if d == level: return i
//!         L, M, R, T = (2, 1, 0, 3) if tflip else (0, 1, 2, 3)
//!         if w > 0.5:
//!             return rec(4*i + L, d+1, mflip, tflip, 2*u, 2*v, (w - u - v))
//!         elif v >= 0.5 and not (v == 0.5 and mflip):
//!             return rec(4*i + T, d+1, mflip, not tflip, 2*u, (v - u - w), 2*w)
//!         elif u >= 0.5 and not (v == 0.5 and mflip):
//!             return rec(4*i + R, d+1, mflip, tflip, (u - v - w), 2*v, 2*w)
//!         else:
//!             return rec(4*i + M, d+1, not mflip, tflip, (u+v-w), (w+u-v), (v+w-u))
//!     return rec(0, 0, False, False, u, v, w)
//! ```
//!
//! Each step maps the point into the chosen child's own barycentric frame. `tflip` mirrors
//! the order of the corner children inside a `T` child (the bird curve turns there); `mflip`
//! records that the frame is inverted (inside an odd number of `M` children), where a point
//! on the `v = 1/2` line belongs to the other side. In exact arithmetic this is the Vulkan
//! rule; in f32, `w = 1 - (u + v)` rounds, and the children's coordinates lose low bits at
//! every level, so points near micro-edges drift across them. Cost: `level` iterations.

use super::Level;

/// The talk's function 2, iterated instead of recursed. Never panics.
#[inline]
pub fn uv2index(u: f32, v: f32, level: Level) -> u32 {
    let (mut u, mut v) = (u, v);
    let mut w = 1.0 - (u + v);
    let (mut mflip, mut tflip) = (false, false);
    let mut index = 0u32;
    for _ in 0..level.get() {
        let (l, m, r, t) = if tflip { (2, 1, 0, 3) } else { (0, 1, 2, 3) };
        let tie = v == 0.5 && mflip;
        if w > 0.5 {
            index = 4 * index + l;
            (u, v, w) = (2.0 * u, 2.0 * v, w - u - v);
        } else if v >= 0.5 && !tie {
            index = 4 * index + t;
            tflip = !tflip;
            (u, v, w) = (2.0 * u, v - u - w, 2.0 * w);
        } else if u >= 0.5 && !tie {
            index = 4 * index + r;
            (u, v, w) = (u - v - w, 2.0 * v, 2.0 * w);
        } else {
            index = 4 * index + m;
            mflip = !mflip;
            (u, v, w) = (u + v - w, w + u - v, v + w - u);
        }
    }
    index
}
