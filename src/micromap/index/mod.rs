//! Barycentric point ⇄ micro-triangle index along the **bird curve** of opacity micromaps.
//!
//! A triangle at subdivision level `L` (0..=12) is cut into `4^L` micro-triangles: every edge
//! into `N = 2^L` segments. Its barycentric plane (`u` right, `v` up, `w = 1 - u - v`) is a grid
//! of `N × N` half-open cells; cell `(iu, iv)` with `iu + iv <= N - 1` holds an **upright**
//! micro-triangle (its lower-left half) and, when `iu + iv < N - 1`, an **inverted** one (its
//! upper-right half). The bird curve orders them so that the four children of every
//! micro-triangle of level `d` are consecutive at level `d + 1` (children `4i + 0..=3`).
//!
//! ```text
//!  level 1                       level 2 (cell rows from v = 0 up)
//!
//!  v=1 *                         v=1 *
//!      |\                            |\
//!      | \                           |15\
//!      |T3\                          *---*
//!  1/2 *---*                         |\13|\
//!      |\M1|\                        |14\|12\
//!      |L0\|R2\                  1/2 *---*---*
//!      *---*---*                     |\ 4|\ 6|\
//!     w=1  1/2  u=1                  | 3\| 5\|11\
//!                                    *---*---*---*
//!                                    |\ 1|\ 7|\ 9|\
//!                                    | 0\| 2\| 8\|10\
//!                                    *---*---*---*---*
//!                                   w=1     1/2     u=1
//! ```
//!
//! `L`, `R` and `T` are the corner children at the `w`, `u` and `v` vertices and `M` is the
//! inverted middle one. In each square cell the number below the diagonal is its upright
//! micro-triangle, the one above it the inverted one. The level-2 curve runs through the
//! children of `L` (0..=3), then `M` (4..=7), `R` (8..=11) and `T` (12..=15), entering each
//! where the last one left off. `tests/integration/index_exhaustive.rs` draws the level-2 picture from
//! [`MicroTriangle::from_index`] and checks that it matches this one.
//!
//! ## Which micro-triangle owns a point on a micro-edge or vertex
//!
//! The Vulkan reference code decides, and every variant here follows it: a point on an edge
//! belongs to the micro-triangle on the side of **larger `u`** (vertical edges), **larger `v`**
//! (horizontal edges), **larger `u + v`** (diagonal edges); equivalently, a point belongs to
//! the micro-triangle that holds `p + (ε, ε²)` for a vanishing `ε`. A micro-vertex therefore
//! belongs to the upright micro-triangle whose lower-left corner it is. On the macro triangle's
//! own border the point stays in the triangle: points on (or past) the hypotenuse `u + v = 1`
//! belong to the upright micro-triangle of their row.
//!
//! ## The three variants ([`Variant`])
//!
//! | variant | what it is | cost | wrong where |
//! | --- | --- | --- | --- |
//! | [`recursive`] | the talk's "Lookup Function – 2", in f32, with its `mflip`/`tflip` ties | `L` iterations of ~12 flops | `w = 1 - (u + v)` and every child's coordinates round; near edges at deep levels |
//! | [`discrete`] | `BarycentricsToSpaceFillingCurveIndex` of `VK_EXT_opacity_micromap`, as written, in f32 | ~40 integer ops | `uf + vf >= 1.0` rounds up when the fractional parts sum to just below 1 |
//! | [`exact`] | the same rule evaluated without rounding error | the spec's + 3 ops | nowhere (tested against exact rationals) |
//!
//! `u * 2^L` and `fu - floor(fu)` are exact in f32; only the sum of the two fractional parts is
//! not, and [`exact`] replaces it by an exact comparison. [`reference`](mod@reference) is a slow, independent
//! oracle (the same rule in f64, which is exact for f32 inputs, and the curve by exact integer
//! recursion) that the tests and `ommscope bench index` measure the variants against.
//!
//! ## Input checking and the tolerance
//!
//! [`uv2index`] is the checked entry point: NaN and infinities are errors, and so is a point
//! farther than [`TOLERANCE`] (`2^-16 ≈ 1.5e-5`, about 128 ulps of 1.0 and 1/16 of a level-12
//! micro-edge) outside the triangle: `u < -TOLERANCE`, `v < -TOLERANCE` or
//! `u + v > 1 + TOLERANCE`. A point inside the tolerance is clamped the way the Vulkan code
//! clamps (to `[0, 1]`, then into the last micro-triangle of its row), which is the nearest
//! micro-triangle for any point within the tolerance. The unchecked functions of each variant
//! are what a hit shader runs; they never panic, whatever the input.

pub mod discrete;
pub mod exact;
mod micro_triangle;
mod path;
pub mod recursive;
pub mod reference;

pub use micro_triangle::MicroTriangle;
pub use path::{Child, PathStep, path, path_of_centroid, path_of_rational};

use std::fmt;
use std::str::FromStr;

/// The deepest subdivision level the Vulkan and DirectX formats allow.
pub const MAX_LEVEL: u32 = 12;

/// How far outside the triangle a point may lie and still be indexed (clamped): `2^-16`.
pub const TOLERANCE: f32 = 1.0 / 65536.0;

/// A subdivision level, `0..=12`: `4^level` micro-triangles, `2^level` segments per edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(transparent)]
pub struct Level(u8);

impl Level {
    /// Level 12, the deepest.
    pub const MAX: Level = Level(MAX_LEVEL as u8);
    /// Level 0: the triangle itself, one micro-triangle.
    pub const MIN: Level = Level(0);

    /// Checks `level <= 12`.
    pub fn new(level: u32) -> Result<Level, IndexError> {
        if level > MAX_LEVEL {
            return Err(IndexError::LevelTooHigh(level));
        }
        Ok(Level(level as u8))
    }

    /// The level as a number.
    pub const fn get(self) -> u32 {
        self.0 as u32
    }

    /// `N = 2^level`, the number of segments per edge.
    pub const fn segments(self) -> u32 {
        1 << self.0
    }

    /// `4^level`, the number of micro-triangles.
    pub const fn micro_triangle_count(self) -> u32 {
        1 << (2 * self.0)
    }

    /// Levels `0..=12`, in order.
    pub fn all() -> impl Iterator<Item = Level> {
        (0..=MAX_LEVEL as u8).map(Level)
    }
}

/// A level read back (a stored report's options): one past 12 is an error, not a level.
impl<'de> serde::Deserialize<'de> for Level {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Level, D::Error> {
        let n = <u32 as serde::Deserialize>::deserialize(d)?;
        Level::new(n).map_err(serde::de::Error::custom)
    }
}

impl fmt::Display for Level {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl FromStr for Level {
    type Err = IndexError;
    fn from_str(s: &str) -> Result<Level, IndexError> {
        let level: u32 = s
            .trim()
            .parse()
            .map_err(|_| IndexError::LevelNotANumber(s.to_owned()))?;
        Level::new(level)
    }
}

/// Why a point, level or index was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IndexError {
    /// The level is past [`MAX_LEVEL`].
    #[error("subdivision level {0} is past the maximum of 12")]
    LevelTooHigh(u32),
    /// The level is not a non-negative integer.
    #[error("subdivision level '{0}' is not a whole number in 0..=12")]
    LevelNotANumber(String),
    /// A coordinate is NaN.
    #[error("{0} is NaN")]
    NotANumber(&'static str),
    /// A coordinate is infinite.
    #[error("{0} is infinite")]
    Infinite(&'static str),
    /// The point is farther than [`TOLERANCE`] outside the triangle.
    #[error(
        "point (u = {u}, v = {v}) lies {distance:.3e} outside the triangle, beyond the tolerance of 2^-16"
    )]
    Outside {
        /// The first barycentric.
        u: f32,
        /// The second barycentric.
        v: f32,
        /// How far past the nearest violated constraint (`u >= 0`, `v >= 0` or `u + v <= 1`).
        distance: f64,
    },
    /// A micro-triangle index past `4^level - 1`.
    #[error("index {index} is past the {count} micro-triangles of level {level}")]
    IndexOutOfRange {
        /// The index asked for.
        index: u32,
        /// The level.
        level: u32,
        /// `4^level`.
        count: u32,
    },
}

/// Checks that `(u, v)` is finite and inside the triangle up to [`TOLERANCE`].
///
/// `u + v` is compared in f64, where the sum of two f32 values in the accepted range rounds
/// by at most 2^-53 relative, far below the tolerance.
pub fn check_point(u: f32, v: f32) -> Result<(), IndexError> {
    for (name, x) in [("u", u), ("v", v)] {
        if x.is_nan() {
            return Err(IndexError::NotANumber(name));
        }
        if x.is_infinite() {
            return Err(IndexError::Infinite(name));
        }
    }
    let tol = TOLERANCE as f64;
    let (uf, vf) = (u as f64, v as f64);
    let distance = (-uf).max(-vf).max(uf + vf - 1.0);
    if distance > tol {
        return Err(IndexError::Outside { u, v, distance });
    }
    Ok(())
}

/// One of the three ways to compute the index. See the module docs for how they differ.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// The talk's recursive function 2, in f32.
    Recursive,
    /// The Vulkan reference code, in f32.
    Discrete,
    /// The Vulkan rule without rounding error.
    Exact,
}

impl Variant {
    /// All variants, in the order tables show them.
    pub const ALL: [Variant; 3] = [Variant::Recursive, Variant::Discrete, Variant::Exact];

    /// The name used on the command line and in JSON.
    pub const fn name(self) -> &'static str {
        match self {
            Variant::Recursive => "recursive",
            Variant::Discrete => "discrete",
            Variant::Exact => "exact",
        }
    }

    /// The variant's unchecked function: never panics, but NaN or far-outside input gives a
    /// meaningless (in-range) index. Use [`uv2index`] for untrusted input.
    #[inline]
    pub fn index_unchecked(self, u: f32, v: f32, level: Level) -> u32 {
        match self {
            Variant::Recursive => recursive::uv2index(u, v, level),
            Variant::Discrete => discrete::uv2index(u, v, level),
            Variant::Exact => exact::uv2index(u, v, level),
        }
    }
}

impl fmt::Display for Variant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Variant {
    type Err = String;
    fn from_str(s: &str) -> Result<Variant, String> {
        Variant::ALL
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| format!("unknown variant '{s}': expected recursive, discrete or exact"))
    }
}

/// The checked look-up: validates the point ([`check_point`]), then indexes it with `variant`.
///
/// Returns a micro-triangle index in `0..4^level`.
///
/// ```
/// use ommscope::micromap::index::{IndexError, Level, Variant, uv2index};
///
/// let level = Level::new(2)?;
/// // The middle child of the middle child (path M, M): index 4·1 + 1.
/// assert_eq!(uv2index(Variant::Exact, 0.28, 0.4, level)?, 5);
/// // On the diagonal micro-edge u + v = 1/2 the inverted side owns the point.
/// assert_eq!(uv2index(Variant::Exact, 0.25, 0.25, Level::new(1)?)?, 1);
/// assert!(matches!(uv2index(Variant::Exact, f32::NAN, 0.0, level), Err(IndexError::NotANumber("u"))));
/// # Ok::<(), IndexError>(())
/// ```
pub fn uv2index(variant: Variant, u: f32, v: f32, level: Level) -> Result<u32, IndexError> {
    check_point(u, v)?;
    Ok(variant.index_unchecked(u, v, level))
}

/// Spreads the low 16 bits of `x` to the even bit positions (bit `k` to bit `2k`).
#[inline]
pub(crate) const fn spread_even_bits(mut x: u32) -> u32 {
    x = (x | (x << 8)) & 0x00ff_00ff;
    x = (x | (x << 4)) & 0x0f0f_0f0f;
    x = (x | (x << 2)) & 0x3333_3333;
    x = (x | (x << 1)) & 0x5555_5555;
    x
}

/// Gathers the even bits of `x` into the low 16 bits (the inverse of [`spread_even_bits`]).
#[inline]
pub(crate) const fn gather_even_bits(mut x: u32) -> u32 {
    x &= 0x5555_5555;
    x = (x | (x >> 1)) & 0x3333_3333;
    x = (x | (x >> 2)) & 0x0f0f_0f0f;
    x = (x | (x >> 4)) & 0x00ff_00ff;
    x = (x | (x >> 8)) & 0x0000_ffff;
    x
}

/// Prefix XOR from the top: bit `k` of the result is the XOR of bits `k..16` of `x`.
#[inline]
pub(crate) const fn prefix_xor(mut x: u32) -> u32 {
    x ^= x >> 1;
    x ^= x >> 2;
    x ^= x >> 4;
    x ^= x >> 8;
    x
}

/// The bird-curve index of the micro-triangle in grid cell `(iu, iv)` (upright, or inverted when
/// `inverted`), with `iu + iv <= N - 1` (and `< N - 1` when inverted): the bit-interleaving tail
/// of the Vulkan reference code.
#[inline]
pub const fn cell_to_index(iu: u32, iv: u32, inverted: bool, level: Level) -> u32 {
    let mask = level.segments() - 1;
    let mut iw = !(iu + iv);
    if inverted {
        iw = iw.wrapping_sub(1);
    }
    let b0 = !(iu ^ iw) & mask;
    let t = (iu ^ iv) & b0;
    let f = prefix_xor(t);
    let b1 = ((f ^ iu) & !b0) | t;
    spread_even_bits(b0) | (spread_even_bits(b1) << 1)
}

/// The grid cell of a point after the Vulkan clamping, with the fractional parts in the cell.
///
/// Returns `(iu, iv, iuv, uf, vf)` where `iuv` is the sum *before* the cell was moved back
/// into the triangle (the reference code tests it, not the moved cell). All of it is exact in
/// f32 for finite input.
#[inline]
pub(crate) fn quantize(u: f32, v: f32, level: Level) -> (u32, u32, u32, f32, f32) {
    let n = level.segments();
    let u = u.clamp(0.0, 1.0);
    let v = v.clamp(0.0, 1.0);
    let fu = u * n as f32;
    let fv = v * n as f32;
    let mut iu = fu as u32;
    let mut iv = fv as u32;
    let uf = fu - iu as f32;
    let vf = fv - iv as f32;
    iu = iu.min(n - 1);
    iv = iv.min(n - 1);
    let iuv = iu + iv;
    if iuv >= n {
        iu -= iuv - n + 1;
    }
    (iu, iv, iuv, uf, vf)
}
