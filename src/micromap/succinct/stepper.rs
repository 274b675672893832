//! The child digit at each depth: the talk's `step()` ("Look-up Algorithm — 1/2").
//!
//! A look-up walks the tree from the root and, at each internal node of depth `d`, needs the
//! digit of the point's index at depth `d`: the base-4 digit `(index >> 2(L-1-d)) & 3`
//! (`0..=3` = the child's place along the bird curve, [`crate::micromap::index`]). The talk
//! computes it *interleaved* with the walk, one recursion step per level, so a look-up that
//! stops at a shallow leaf never pays for the deeper levels. Three steppers give it:
//!
//! | stepper | digits of | setup | per step |
//! | --- | --- | --- | --- |
//! | [`ExactStepper`] | the exact index ([`exact::uv2index`]) | the exact grid cell, ~15 ops | ~10 bit ops |
//! | [`IndexDigits`] | a given index | none | a shift and a mask |
//! | [`RecursiveStepper`] | the talk's function 2 in f32 ([`recursive::uv2index`]) | `w = 1 - (u + v)` | ~12 flops |
//!
//! [`ExactStepper`] runs the bit-interleaving tail of the Vulkan reference code
//! ([`crate::micromap::index::cell_to_index`]) one bit pair at a time, from the top: with
//! `iw = !(iu + iv)` (minus one for an inverted micro-triangle) and `k = L - 1 - d`,
//!
//! ```text
//! b0 = !(iu_k ^ iw_k)            t = (iu_k ^ iv_k) & b0
//! f  = f ^ t  (prefix XOR from the top bit down)
//! b1 = ((f ^ iu_k) & !b0) | t    digit = b0 | b1 << 1
//! ```
//!
//! which is exactly the digit of [`exact::uv2index`] at that depth (tested for every
//! micro-triangle up to level 6 and on random points at every level).
//!
//! [`exact::uv2index`]: crate::micromap::index::exact::uv2index
//! [`recursive::uv2index`]: crate::micromap::index::recursive::uv2index

use crate::micromap::index::{Level, exact};

/// A source of child digits, one per depth from the root down.
pub trait DigitStepper {
    /// The digit at the next depth, `0..=3`. Past the map's level it returns 0.
    fn next_digit(&mut self) -> u32;
}

/// The digit of `index` at `depth` (`0` = the root's child): `(index >> 2(L-1-depth)) & 3`.
/// `depth < level` is the caller's contract (0 otherwise).
#[inline]
pub const fn digit(index: u32, depth: u32, level: Level) -> u32 {
    if depth >= level.get() {
        return 0;
    }
    (index >> (2 * (level.get() - 1 - depth))) & 3
}

/// The digits of a given micro-triangle index, top first.
#[derive(Clone, Copy, Debug)]
pub struct IndexDigits {
    index: u32,
    /// Digits not yet returned.
    remaining: u32,
}

impl IndexDigits {
    /// The digits of `index` at `level` (bits above `2·level` are ignored).
    #[inline]
    pub const fn new(index: u32, level: Level) -> IndexDigits {
        IndexDigits {
            index,
            remaining: level.get(),
        }
    }
}

impl DigitStepper for IndexDigits {
    #[inline]
    fn next_digit(&mut self) -> u32 {
        if self.remaining == 0 {
            return 0;
        }
        self.remaining -= 1;
        (self.index >> (2 * self.remaining)) & 3
    }
}

/// The exact index's digits, computed one depth at a time from the point's grid cell (see the
/// module docs). Never panics; NaN input gives in-range but meaningless digits (check the
/// point with [`crate::micromap::index::check_point`] first).
#[derive(Clone, Copy, Debug)]
pub struct ExactStepper {
    iu: u32,
    iv: u32,
    iw: u32,
    /// The prefix XOR of `t` over the bits already stepped.
    parity: u32,
    /// Digits not yet returned; also the bit position of the next one.
    remaining: u32,
}

impl ExactStepper {
    /// Quantises `(u, v)` at `level` (the exact rule, [`exact::cell`]); no digit yet.
    #[inline]
    pub fn new(u: f32, v: f32, level: Level) -> ExactStepper {
        let (iu, iv, inverted) = exact::cell(u, v, level);
        let iw = (!(iu + iv)).wrapping_sub(inverted as u32);
        ExactStepper {
            iu,
            iv,
            iw,
            parity: 0,
            remaining: level.get(),
        }
    }
}

impl DigitStepper for ExactStepper {
    #[inline]
    fn next_digit(&mut self) -> u32 {
        if self.remaining == 0 {
            return 0;
        }
        self.remaining -= 1;
        let k = self.remaining;
        let (u, v, w) = ((self.iu >> k) & 1, (self.iv >> k) & 1, (self.iw >> k) & 1);
        let b0 = !(u ^ w) & 1;
        let t = (u ^ v) & b0;
        self.parity ^= t;
        let b1 = ((self.parity ^ u) & !b0 & 1) | t;
        b0 | (b1 << 1)
    }
}

/// The talk's function 2 ("Opacity Micromaps Lookup Function – 2") as a stepper, in f32: the
/// digits of [`crate::micromap::index::recursive::uv2index`], including its rounding.
#[derive(Clone, Copy, Debug)]
pub struct RecursiveStepper {
    u: f32,
    v: f32,
    w: f32,
    mflip: bool,
    tflip: bool,
    remaining: u32,
}

impl RecursiveStepper {
    /// Starts at the root with `w = 1 - (u + v)`.
    pub fn new(u: f32, v: f32, level: Level) -> RecursiveStepper {
        RecursiveStepper {
            u,
            v,
            w: 1.0 - (u + v),
            mflip: false,
            tflip: false,
            remaining: level.get(),
        }
    }
}

impl DigitStepper for RecursiveStepper {
    fn next_digit(&mut self) -> u32 {
        if self.remaining == 0 {
            return 0;
        }
        self.remaining -= 1;
        let RecursiveStepper {
            u,
            v,
            w,
            mflip,
            tflip,
            ..
        } = *self;
        let (l, m, r, t) = if tflip { (2, 1, 0, 3) } else { (0, 1, 2, 3) };
        let tie = v == 0.5 && mflip;
        if w > 0.5 {
            (self.u, self.v, self.w) = (2.0 * u, 2.0 * v, w - u - v);
            l
        } else if v >= 0.5 && !tie {
            self.tflip = !tflip;
            (self.u, self.v, self.w) = (2.0 * u, v - u - w, 2.0 * w);
            t
        } else if u >= 0.5 && !tie {
            (self.u, self.v, self.w) = (u - v - w, 2.0 * v, 2.0 * w);
            r
        } else {
            self.mflip = !mflip;
            (self.u, self.v, self.w) = (u + v - w, w + u - v, v + w - u);
            m
        }
    }
}
