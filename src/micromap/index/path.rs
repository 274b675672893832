//! The per-level path of a micro-triangle: which child (`L`, `M`, `R`, `T`) it lies in at each
//! level, with the talk's `mflip` / `tflip` flags, computed by the talk's recursion (function 2)
//! in exact integer arithmetic.
//!
//! A point is given as integer barycentrics `(U, V, W)` over a common denominator `D`
//! (`U + V + W = D`); each step maps it into the child's frame with the same formulas as the
//! talk, which keep the denominator. For a micro-triangle's centroid, `D = 3·2^level` and all
//! numbers stay below `2^15`.

use super::{IndexError, Level, MicroTriangle};

/// The four children of a (micro-)triangle, named by region in the parent's own frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum Child {
    /// The corner child at the parent's `w` vertex.
    L,
    /// The inverted middle child.
    M,
    /// The corner child at the parent's `u` vertex.
    R,
    /// The corner child at the parent's `v` vertex.
    T,
}

impl Child {
    /// `'L'`, `'M'`, `'R'` or `'T'`.
    pub const fn letter(self) -> char {
        match self {
            Child::L => 'L',
            Child::M => 'M',
            Child::R => 'R',
            Child::T => 'T',
        }
    }
}

/// One level of a path.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct PathStep {
    /// The region taken, in the parent's frame.
    pub child: Child,
    /// The child's place along the curve, `0..=3`: the base-4 digit of the index at this level
    /// (`L, M, R, T = 0, 1, 2, 3`, or `2, 1, 0, 3` when `tflip`).
    pub digit: u32,
    /// `mflip` as the step is taken: the parent frame is inverted.
    pub mflip: bool,
    /// `tflip` as the step is taken: the parent's corner children run in mirrored order.
    pub tflip: bool,
}

/// The talk's function 2 on exact rational barycentrics `(u / d, v / d)`; returns the index
/// and the path. Ties follow the talk's rules, so lattice points get the Vulkan owner.
///
/// `d > 0` and `|u|, |v| <= d`; `d · 2^level` must fit comfortably in an `i64`.
pub fn path_of_rational(u: i64, v: i64, d: i64, level: Level) -> (u32, Vec<PathStep>) {
    let (mut u, mut v) = (u, v);
    let mut w = d - u - v;
    let (mut mflip, mut tflip) = (false, false);
    let mut index = 0u32;
    let mut steps = Vec::with_capacity(level.get() as usize);
    for _ in 0..level.get() {
        let (l, m, r, t) = if tflip { (2, 1, 0, 3) } else { (0, 1, 2, 3) };
        let tie = 2 * v == d && mflip;
        let (child, digit) = if 2 * w > d {
            (u, v, w) = (2 * u, 2 * v, w - u - v);
            (Child::L, l)
        } else if 2 * v >= d && !tie {
            (u, v, w) = (2 * u, v - u - w, 2 * w);
            (Child::T, t)
        } else if 2 * u >= d && !tie {
            (u, v, w) = (u - v - w, 2 * v, 2 * w);
            (Child::R, r)
        } else {
            (u, v, w) = (u + v - w, w + u - v, v + w - u);
            (Child::M, m)
        };
        steps.push(PathStep {
            child,
            digit,
            mflip,
            tflip,
        });
        match child {
            Child::T => tflip = !tflip,
            Child::M => mflip = !mflip,
            Child::L | Child::R => {}
        }
        index = 4 * index + digit;
    }
    (index, steps)
}

/// The path to a micro-triangle, found by walking its centroid down the recursion.
pub fn path_of_centroid(tri: &MicroTriangle) -> Vec<PathStep> {
    let su: u32 = tri.corners.iter().map(|c| c[0]).sum();
    let sv: u32 = tri.corners.iter().map(|c| c[1]).sum();
    let d = 3 * tri.level.segments() as i64;
    path_of_rational(su as i64, sv as i64, d, tri.level).1
}

/// The path (one step per level) to micro-triangle `index` of `level`.
pub fn path(index: u32, level: Level) -> Result<Vec<PathStep>, IndexError> {
    Ok(path_of_centroid(&MicroTriangle::from_index(index, level)?))
}
