//! The texel-square grid of an alpha texture: every unit square of texel space classified as
//! surely opaque, surely transparent or mixed, and a min/max pyramid over the squares so that
//! any axis-aligned rectangle of squares (wrapped as the sampler wraps) is classified by
//! visiting only the nodes along its border.
//!
//! For **bilinear** filtering the squares lie between texel centres (texel space shifted by
//! -0.5): square `(i, j)` has the four texels `(i..=i+1, j..=j+1)` as corners, and the
//! filtered alpha on it is the bilinear patch of those four values, so it lies between their
//! minimum and maximum. For **nearest** filtering a square is one texel.
//!
//! A square is *surely opaque* when its lowest corner is `>= cutoff + margin`, *surely
//! transparent* when its highest is `<= cutoff - margin`, *mixed* otherwise, where the margin
//! grows with the spread of the square's corners ([`AlphaMargin`]): a flat square, say 127/255
//! everywhere against a cutoff of 0.5, is decided however large the texture.
//!
//! ## Layout
//!
//! - **Tiles** of 8 × 8 squares. Each keeps the lowest and highest of the texels its squares'
//!   corners read, reduced to a [`RangeClass`]: opaque or transparent when that range proves
//!   every square so (a square's corners lie in the tile's range, and the margin only grows
//!   with the spread), *mixed* when the range proves that the tile holds a square that is not
//!   opaque and one that is not transparent (its lowest texel is below `cutoff + error`, its
//!   highest above `cutoff - error`: then it holds a mixed square, or an opaque and a
//!   transparent one), and *open* otherwise.
//! - **Square classes**, two `u64` masks per tile (opaque, transparent; bit `8·row + column`),
//!   computed the first time a query needs them, and only for tiles whose range is mixed or
//!   open: along the alpha boundary, not over the whole texture.
//! - **The pyramid**: nodes of 4 × 4 tiles, then of 4 × 4 of those, up to one node, each with
//!   its children's range and its class. A rectangle query ([`GridView::verdict`]) starts at
//!   the level whose nodes are about the rectangle's size, takes a node whose range decides it
//!   (opaque or transparent anywhere; mixed where the node lies wholly inside), descends into
//!   the rest, and stops at the first proof of mixed.
//!
//! ## Cost
//!
//! Building: one pass over the texels of the period's corner rows and columns (each texel row
//! read about `9/8` times, element-wise minimum and maximum), O(texels); nothing else until a
//! query asks. Memory: about 25 bytes per tile (3 bits per square, a fortieth of the prefix
//! tables it replaces), plus the corner texels of each grid column and row.
//!
//! The grid also knows its **period** (both axes repeat or mirror-repeat: `gw × gh` squares;
//! none under clamp-to-edge on either axis), whether that period is uniform, and the period's
//! **lean**: whether at least half of the image's texels pass the alpha test. A triangle that
//! contains a whole period (see `TriangleBaker`) reaches every alpha value of the texture, so
//! it is mixed unless the period is uniform, and that lean is the one fair guess for it. Both
//! are computed on first use.
//!
//! The grid keeps no texels: queries that may need square classes go through a [`GridView`],
//! the grid paired with the texture it was built from.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};

use rayon::prelude::*;

use super::Verdict;
use crate::micromap::alpha::{AlphaTexture, Filter, Texels, Wrap};

/// The alpha margin around the cutoff: `error` for the f32 blend, plus `per_spread` times the
/// spread (highest minus lowest corner) of the texel square the alpha is read on, for the f32
/// error of the texel coordinate: a bilinear patch whose corners spread `s` moves by at most
/// `s · (|dx| + |dy|)` when its point moves by `(dx, dy)`, so a flat square (all corners
/// equal) needs no position term at all. An `f64` is a margin that does not grow
/// (`per_spread` 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlphaMargin {
    /// The margin of a flat square.
    pub error: f64,
    /// What each unit of corner spread adds.
    pub per_spread: f64,
}

impl AlphaMargin {
    /// The margin of a square whose corners spread `spread`.
    #[inline]
    pub fn at(self, spread: f64) -> f64 {
        self.error + self.per_spread * spread
    }

    /// The widest margin (corners spread over all of `[0, 1]`).
    pub fn widest(self) -> f64 {
        self.at(1.0)
    }
}

impl From<f64> for AlphaMargin {
    fn from(margin: f64) -> AlphaMargin {
        AlphaMargin {
            error: margin,
            per_spread: 0.0,
        }
    }
}

/// Class of a square.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum SquareClass {
    /// The alpha test fails everywhere on it, with margin.
    Transparent = 0,
    /// The alpha test passes everywhere on it, with margin.
    Opaque = 1,
    /// Neither: the patch crosses (or nears) the cutoff.
    Mixed = 2,
}

/// How integer square coordinates along one axis map to grid columns.
#[derive(Clone, Copy, Debug)]
enum Axis {
    /// The pattern repeats every `period` squares.
    Periodic { period: i64 },
    /// Squares below `lo` equal square `lo`, above `lo + n - 1` equal the last one.
    Clamped { lo: i64, n: i64 },
}

impl Axis {
    fn new(wrap: Wrap, texels: u32, filter: Filter) -> Axis {
        let n = texels as i64;
        match (wrap.period(texels), filter) {
            (Some(p), _) => Axis::Periodic { period: p as i64 },
            (None, Filter::Bilinear) => Axis::Clamped { lo: -1, n: n + 1 },
            (None, Filter::Nearest) => Axis::Clamped { lo: 0, n },
        }
    }

    fn len(self) -> usize {
        match self {
            Axis::Periodic { period } => period as usize,
            Axis::Clamped { n, .. } => n as usize,
        }
    }

    /// The texel-space coordinate of grid column `g` (any representative).
    fn coordinate(self, g: usize) -> i64 {
        match self {
            Axis::Periodic { .. } => g as i64,
            Axis::Clamped { lo, .. } => lo + g as i64,
        }
    }

    #[inline]
    fn column(self, i: i64) -> usize {
        match self {
            Axis::Periodic { period } if (0..period).contains(&i) => i as usize,
            Axis::Periodic { period } => modulo(i, period) as usize,
            Axis::Clamped { lo, n } => (i.clamp(lo, lo + n - 1) - lo) as usize,
        }
    }

    /// Splits squares `i0..=i1` into at most three runs of grid columns `(g0, g1, times)`.
    #[inline]
    fn runs(self, i0: i64, i1: i64) -> ([(usize, usize, u64); 3], usize) {
        let mut out = [(0, 0, 0); 3];
        let mut k = 0;
        let mut push = |g0: usize, g1: usize, times: u64| {
            if times > 0 {
                out[k] = (g0, g1, times);
                k += 1;
            }
        };
        match self {
            Axis::Periodic { period } if i0 >= 0 && i1 < period => {
                push(i0 as usize, i1 as usize, 1);
            }
            Axis::Periodic { period } => {
                let len = i1 - i0 + 1;
                let rem = modulo(len, period);
                let full = if period & (period - 1) == 0 {
                    len >> period.trailing_zeros()
                } else {
                    len / period
                };
                push(0, period as usize - 1, full as u64);
                if rem > 0 {
                    let a = modulo(i0, period);
                    if a + rem <= period {
                        push(a as usize, (a + rem - 1) as usize, 1);
                    } else {
                        push(a as usize, period as usize - 1, 1);
                        push(0, (a + rem - period - 1) as usize, 1);
                    }
                }
            }
            Axis::Clamped { lo, n } => {
                let hi = lo + n - 1;
                if i0 < lo {
                    push(0, 0, (i1.min(lo - 1) - i0 + 1) as u64);
                }
                let (m0, m1) = (i0.max(lo), i1.min(hi));
                if m0 <= m1 {
                    push((m0 - lo) as usize, (m1 - lo) as usize, 1);
                }
                if i1 > hi {
                    push(
                        n as usize - 1,
                        n as usize - 1,
                        (i1 - i0.max(hi + 1) + 1) as u64,
                    );
                }
            }
        }
        (out, k)
    }
}

/// `i mod period` in `0..period` (Euclidean), by a mask when the period is a power of two (the
/// usual case: counts run on every node of a bake, and a division costs tens of cycles).
#[inline]
fn modulo(i: i64, period: i64) -> i64 {
    if period & (period - 1) == 0 {
        i & (period - 1)
    } else {
        i.rem_euclid(period)
    }
}

/// `n` copies of `value`, or `None` when the memory cannot be had.
fn table<T: Clone>(value: T, n: usize) -> Option<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).ok()?;
    v.resize(n, value);
    Some(v)
}

/// Squares along each side of a tile (its square classes are two `u64` masks).
const TILE: usize = 8;

/// Children along each side of a pyramid node.
const FAN: usize = 4;

/// What the range of a tile's or node's texels says about its squares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum RangeClass {
    /// Every square is surely opaque.
    Opaque = 0,
    /// Every square is surely transparent.
    Transparent = 1,
    /// Some square is not opaque and some square is not transparent: any rectangle that holds
    /// the whole node is mixed.
    Mixed = 2,
    /// The range decides nothing: the squares must be looked at.
    Open = 3,
}

/// A square grid that cannot be made: its tables could not be allocated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "its square grid of {width} × {height} squares (one texture period; twice the texture on \
     each mirrored-repeat axis) needs {bytes} bytes, which could not be had"
)]
pub struct GridTooLarge {
    /// Squares along u.
    pub width: u64,
    /// Squares along v.
    pub height: u64,
    /// Bytes of its tile, pyramid and corner tables.
    pub bytes: u64,
}

/// One level of the pyramid: `nx × ny` nodes, row-major.
#[derive(Clone, Debug)]
struct PyramidLevel {
    nx: usize,
    ny: usize,
    /// Squares along a node's side.
    side: usize,
    class: Vec<RangeClass>,
}

/// The classified square grid of one alpha texture and cutoff.
#[derive(Clone, Debug)]
pub struct SquareGrid {
    axis_x: Axis,
    axis_y: Axis,
    gw: usize,
    gh: usize,
    /// Texels per image row, and in all.
    width: usize,
    texel_count: usize,
    /// The texel columns (rows) of each grid column's (row's) two corners, wrapped once here.
    x0: Vec<u32>,
    x1: Vec<u32>,
    y0: Vec<u32>,
    y1: Vec<u32>,
    cutoff: f64,
    margin: AlphaMargin,
    /// `levels[0]`: the tiles; each next level groups `FAN × FAN` nodes of the one below.
    levels: Vec<PyramidLevel>,
    /// Per tile, the index of its square masks in `squares`: `u32::MAX` for a tile its
    /// range decides.
    square_slot: Vec<u32>,
    /// The opaque and transparent square masks of each tile its range does not decide, on
    /// first need.
    squares: Vec<OnceLock<[u64; 2]>>,
    /// For 8-bit texels whose values follow their codes (then a square's lowest and highest
    /// corner values are those of its lowest and highest codes): the class of a square by that
    /// pair of codes, 2 bits per pair (0 while unknown, else the class + 1), filled in as
    /// squares are classified: 16 KiB that turn most squares' margin arithmetic into a look-up.
    pair_classes: Option<Arc<[AtomicU64]>>,
    /// For 8-bit texels whose values follow their codes and whose classes do not depend on
    /// a square's spread: a square's class by two thresholds on its corner codes (then
    /// `pair_classes` is not needed), and a tile's range class by its lowest and highest code.
    thresholds: Option<CodeThresholds>,
    /// Whether at least half of the image's texels pass the alpha test, on first need.
    leans_opaque: OnceLock<bool>,
    /// Whether every square is surely opaque, or every one surely transparent, on first need.
    uniform: OnceLock<bool>,
    /// Whether every texel lies strictly within the widest margin of the cutoff.
    undecidable: bool,
}

/// A square's class by thresholds on its corner codes, for 8-bit texels whose values follow
/// their codes and where no code's value lies in the part of the margin that grows with the
/// spread (`cutoff + error ..= cutoff + error + per_spread`, or its mirror below the cutoff):
/// then whether a corner passes or fails with margin does not depend on the other corners, a
/// square is opaque when every corner code is `>= opaque_from` and transparent when every one
/// is `< transparent_below`, and the tile's range, its lowest and highest code, says the same
/// of a tile: opaque, transparent or mixed, never open. Every 8-bit texture at UV magnitudes
/// below about 10³ qualifies (the margin's spread term is then below the half step between
/// codes around 0.5), so its square classes are a few compares per texel row, bit-parallel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct CodeThresholds {
    /// Codes `>= opaque_from` pass with margin whatever the square's spread (256: none do).
    pub(crate) opaque_from: u16,
    /// Codes `< transparent_below` fail with margin whatever the spread (0: none do).
    pub(crate) transparent_below: u16,
}

impl CodeThresholds {
    /// The thresholds of `values` (which follow their codes) against `cutoff ± margin`, when
    /// every code's class is the same at every spread its squares can have: checked at the
    /// least and the greatest (the margin grows with the spread, and the arithmetic is
    /// monotone), 256 codes × 4 class evaluations.
    pub(crate) fn new(
        values: &[f32; 256],
        cutoff: f64,
        margin: AlphaMargin,
    ) -> Option<CodeThresholds> {
        let class = |lo: f32, hi: f32| square_class_of(cutoff, margin, lo, hi);
        let (least, greatest) = (values[0], values[255]);
        let (mut opaque, mut transparent) = ([false; 256], [false; 256]);
        for (c, &v) in values.iter().enumerate() {
            let alone = class(v, v);
            opaque[c] = alone == SquareClass::Opaque;
            transparent[c] = alone == SquareClass::Transparent;
            if opaque[c] != (class(v, greatest) == SquareClass::Opaque)
                || transparent[c] != (class(least, v) == SquareClass::Transparent)
            {
                return None;
            }
        }
        let opaque_from = opaque.iter().position(|&o| o).unwrap_or(256);
        let transparent_below = transparent.iter().position(|&t| !t).unwrap_or(256);
        let thresholds_hold = opaque
            .iter()
            .enumerate()
            .all(|(c, &o)| o == (c >= opaque_from))
            && transparent
                .iter()
                .enumerate()
                .all(|(c, &t)| t == (c < transparent_below));
        thresholds_hold.then_some(CodeThresholds {
            opaque_from: opaque_from as u16,
            transparent_below: transparent_below as u16,
        })
    }

    /// The range class of a tile or node whose codes span `lo..=hi`: what
    /// [`SquareGrid::range_class`] says of their values.
    #[inline]
    fn range_class(self, lo: u8, hi: u8) -> RangeClass {
        if lo as u16 >= self.opaque_from {
            RangeClass::Opaque
        } else if (hi as u16) < self.transparent_below {
            RangeClass::Transparent
        } else {
            RangeClass::Mixed
        }
    }

    /// [`bits`](Self::bits) of nine codes, eight of them at once (SWAR: a per-byte
    /// `>=` on one `u64`, its high bits gathered by one multiplication).
    #[inline]
    fn bits_of_nine(self, codes: &[u8; 9]) -> (u16, u16) {
        const HIGH: u64 = 0x8080_8080_8080_8080;
        let [a, b, c, d, e, f, g, h, last] = *codes;
        let x = u64::from_le_bytes([a, b, c, d, e, f, g, h]);
        // High bit of byte k: whether byte k of `x` is `>= t` (none when `t` is 256).
        let at_least = |t: u16| -> u64 {
            if t > 255 {
                return 0;
            }
            let t = t as u64 * 0x0101_0101_0101_0101;
            let low_bits = (x | HIGH) - (t & !HIGH);
            ((x & !t) | (!(x ^ t) & low_bits)) & HIGH
        };
        // Bit k: the high bit of byte k (no two partial products meet in the top byte).
        let gather = |m: u64| ((m >> 7).wrapping_mul(0x0102_0408_1020_4080) >> 56) as u16;
        let passes =
            gather(at_least(self.opaque_from)) | ((last as u16 >= self.opaque_from) as u16) << 8;
        let fails = gather(!at_least(self.transparent_below) & HIGH)
            | (((last as u16) < self.transparent_below) as u16) << 8;
        (passes, fails)
    }

    /// Bits `k` of `(passes, fails)` for the nine codes `codes[start + k]` of each start in
    /// `starts` (a tile's corner rows, at its first corner column): on x86-64, where 16 codes
    /// can be read from every start, one SSE2 compare per threshold and row (`c >= t` is
    /// `max(c, t) == c`, SSE2 having no unsigned byte compare), gathered by `movemask`;
    /// elsewhere [`bits_of_nine`](Self::bits_of_nine).
    #[inline]
    fn bits_of_rows(self, codes: &[u8], starts: &[usize], out: &mut [(u16, u16)]) {
        const NINE: u16 = 0x1ff;
        #[cfg(target_arch = "x86_64")]
        if starts.iter().all(|&s| s + 16 <= codes.len()) {
            use std::arch::x86_64::{
                __m128i, _mm_cmpeq_epi8, _mm_loadu_si128, _mm_max_epu8, _mm_movemask_epi8,
                _mm_set1_epi8,
            };
            // A threshold of 0 passes every code and 256 none: compare against 1..=255 and
            // fix the bits up with these masks.
            let fix = |t: u16| match t {
                0 => (0, NINE),
                256.. => (0, 0),
                _ => (NINE, 0),
            };
            let ((pass_and, pass_or), (ge_and, ge_or)) =
                (fix(self.opaque_from), fix(self.transparent_below));
            let byte = |t: u16| t.clamp(1, 255) as u8 as i8;
            // SAFETY: SSE2 is enabled on every x86-64 target; each load reads the 16 bytes from
            // a start checked above to have 16 codes (unaligned loads allowed).
            unsafe {
                let (tp, tf) = (
                    _mm_set1_epi8(byte(self.opaque_from)),
                    _mm_set1_epi8(byte(self.transparent_below)),
                );
                for (o, &s) in out.iter_mut().zip(starts) {
                    let v = _mm_loadu_si128(codes.as_ptr().add(s) as *const __m128i);
                    let p = _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, tp), v)) as u16;
                    let g = _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, tf), v)) as u16;
                    *o = (p & pass_and | pass_or, !(g & ge_and | ge_or) & NINE);
                }
            }
            return;
        }
        for (o, &s) in out.iter_mut().zip(starts) {
            *o = match <&[u8; 9]>::try_from(&codes[s..s + 9]) {
                Ok(nine) => self.bits_of_nine(nine),
                Err(_) => self.bits(&codes[s..s + 9]),
            };
        }
    }

    /// Bits `k` of `(passes, fails)`: whether `codes[k]` passes (fails) with margin.
    #[inline]
    fn bits(self, codes: &[u8]) -> (u16, u16) {
        let (mut passes, mut fails) = (0u16, 0u16);
        for (k, &code) in codes.iter().enumerate() {
            passes |= ((code as u16 >= self.opaque_from) as u16) << k;
            fails |= (((code as u16) < self.transparent_below) as u16) << k;
        }
        (passes, fails)
    }
}

/// The class of a square whose corners span `lo..=hi` against `cutoff ± margin`.
#[inline]
pub(crate) fn square_class_of(cutoff: f64, margin: AlphaMargin, lo: f32, hi: f32) -> SquareClass {
    let (lo, hi) = (lo as f64, hi as f64);
    let m = margin.at(hi - lo);
    if lo >= cutoff + m {
        SquareClass::Opaque
    } else if hi <= cutoff - m {
        SquareClass::Transparent
    } else {
        SquareClass::Mixed
    }
}

/// The texel indices in `0..n` that the corners of grid columns `g0..g1` read, sorted, each
/// once.
fn corner_set(c0: &[u32], c1: &[u32], g0: usize, g1: usize) -> Vec<u32> {
    let mut set: Vec<u32> = c0[g0..g1].iter().chain(&c1[g0..g1]).copied().collect();
    set.sort_unstable();
    set.dedup();
    set
}

/// A tile row's running extremes (low, high), their extremes over 8 columns, and a scratch row.
type RowBuffers<T> = (Vec<T>, Vec<T>, Vec<T>, Vec<T>, Vec<T>);

/// Per tile (row-major), the lowest and highest texel its squares' corners read: per tile
/// row, the element-wise extremes of its corner rows, then per tile column the extremes over
/// its corner columns, read from running extremes over 8 columns where those are one
/// contiguous run of 8 to 16 (everywhere but at mirrored and clamped borders). Every pass is
/// element-wise over a texel row, out of place, so it vectorises; tile rows in parallel, each
/// written in place.
fn tile_ranges<T: Copy + PartialOrd + Send + Sync + Default>(
    texels: &[T],
    w: usize,
    tile_rows: &[Vec<u32>],
    tile_columns: &[Vec<u32>],
) -> Vec<(T, T)> {
    /// `out[x]` becomes the extreme of `d[x..x + 8]`, for every `x + 8 <= d.len()`: three
    /// passes of pairs at distances 1, 2 and 4, each from one buffer into the other.
    fn over_eight<T: Copy>(d: &[T], out: &mut Vec<T>, scratch: &mut Vec<T>, f: impl Fn(T, T) -> T) {
        let pairs = |from: &[T], to: &mut Vec<T>, step: usize| {
            to.clear();
            if from.len() > step {
                to.extend(from.iter().zip(&from[step..]).map(|(&a, &b)| f(a, b)));
            }
        };
        pairs(d, out, 1);
        pairs(out, scratch, 2);
        pairs(scratch, out, 4);
    }
    /// A tile column's corner columns: a contiguous run `a..=b` of 8 to 16 (read from the
    /// running extremes at `a` and `b - 7`), or any other set (read one by one).
    enum Columns<'c> {
        Run(usize, usize),
        Set(&'c [u32]),
    }
    let columns: Vec<Columns> = tile_columns
        .iter()
        .map(|cols| {
            let (a, b) = (cols[0] as usize, cols[cols.len() - 1] as usize);
            if b - a + 1 == cols.len() && (8..=16).contains(&cols.len()) {
                Columns::Run(a, b)
            } else {
                Columns::Set(cols)
            }
        })
        .collect();
    let tw = tile_columns.len();
    let mut ranges = vec![(T::default(), T::default()); tw * tile_rows.len()];
    ranges
        .par_chunks_mut(tw.max(1))
        .zip(tile_rows)
        .for_each_init(
            || (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new()),
            |(lo, hi, lo8, hi8, scratch): &mut RowBuffers<T>, (out, rows)| {
                let row = |r: u32| &texels[r as usize * w..][..w];
                lo.clear();
                lo.extend_from_slice(row(rows[0]));
                hi.clear();
                hi.extend_from_slice(row(rows[0]));
                // Four rows per pass (the last repeated to fill), so that each pass reads the
                // running extremes once for four rows.
                for group in rows[1..].chunks(4) {
                    let pick = |k: usize| row(group[k.min(group.len() - 1)]);
                    let (r0, r1, r2, r3) = (pick(0), pick(1), pick(2), pick(3));
                    let iter = lo.iter_mut().zip(hi.iter_mut());
                    for ((((l, h), &a), (&b, &c)), &d) in
                        iter.zip(r0).zip(r1.iter().zip(r2)).zip(r3)
                    {
                        *l = low(low(*l, low(a, b)), low(c, d));
                        *h = high(high(*h, high(a, b)), high(c, d));
                    }
                }
                over_eight(lo, lo8, scratch, low);
                over_eight(hi, hi8, scratch, high);
                for (o, cols) in out.iter_mut().zip(&columns) {
                    *o = match *cols {
                        Columns::Run(a, b) => (low(lo8[a], lo8[b - 7]), high(hi8[a], hi8[b - 7])),
                        Columns::Set(cols) => {
                            let first = (lo[cols[0] as usize], hi[cols[0] as usize]);
                            cols.iter().fold(first, |(l, h), &c| {
                                (low(l, lo[c as usize]), high(h, hi[c as usize]))
                            })
                        }
                    };
                }
            },
        );
    ranges
}

/// The pyramid over `tw × th` tiles of ranges `ranges` (row-major): each level's classes by
/// `class_of` on its nodes' ranges, each next level `FAN × FAN` nodes of the one below, up to
/// a single node; and that node's range (the whole period's). O(tiles).
fn pyramid<T: Copy + PartialOrd>(
    mut ranges: Vec<(T, T)>,
    tw: usize,
    th: usize,
    class_of: impl Fn((T, T)) -> RangeClass,
) -> (Vec<PyramidLevel>, (T, T)) {
    let (mut nx, mut ny, mut side) = (tw, th, TILE);
    let mut levels = Vec::new();
    loop {
        // Neighbouring nodes mostly share their range (flat regions): one class per run.
        let mut last: Option<((T, T), RangeClass)> = None;
        let class = ranges
            .iter()
            .map(|&range| match last {
                Some((r, c)) if r == range => c,
                _ => {
                    let c = class_of(range);
                    last = Some((range, c));
                    c
                }
            })
            .collect();
        levels.push(PyramidLevel {
            nx,
            ny,
            side,
            class,
        });
        if nx == 1 && ny == 1 {
            return (levels, ranges[0]);
        }
        let (px, py) = (nx.div_ceil(FAN), ny.div_ceil(FAN));
        let mut parent: Vec<(T, T)> = Vec::with_capacity(px * py);
        for y in (0..ny).step_by(FAN) {
            for x in (0..nx).step_by(FAN) {
                let mut range = ranges[y * nx + x];
                for row in ranges[y * nx..].chunks(nx).take(FAN.min(ny - y)) {
                    for &(l, h) in &row[x..(x + FAN).min(nx)] {
                        range = (low(range.0, l), high(range.1, h));
                    }
                }
                parent.push(range);
            }
        }
        (ranges, nx, ny, side) = (parent, px, py, side * FAN);
    }
}

/// The lower of two values (`b` when `b < a`): a plain compare, so that element-wise passes
/// vectorise (texel values are never NaN).
#[inline]
fn low<T: PartialOrd>(a: T, b: T) -> T {
    if b < a { b } else { a }
}

/// The higher of two values, the same way.
#[inline]
fn high<T: PartialOrd>(a: T, b: T) -> T {
    if b > a { b } else { a }
}

impl SquareGrid {
    /// Prepares the classification of every square of `texture`'s period against
    /// `cutoff ± margin` (each square's margin for the spread of its corners): the tiles'
    /// ranges and the pyramid. O(texels), tile rows in parallel; square classes come later,
    /// per tile, as queries need them.
    ///
    /// The memory is asked for first: an error when the tables cannot be allocated
    /// (`try_reserve`), never an abort.
    pub fn new(
        texture: &AlphaTexture<'_>,
        cutoff: f64,
        margin: impl Into<AlphaMargin>,
    ) -> Result<SquareGrid, GridTooLarge> {
        let margin = margin.into();
        let axis_x = Axis::new(texture.wrap_s, texture.width, texture.filter);
        let axis_y = Axis::new(texture.wrap_t, texture.height, texture.filter);
        let (gw, gh) = (axis_x.len(), axis_y.len());
        let (tw, th) = (gw.div_ceil(TILE), gh.div_ceil(TILE));
        let tiles = tw as u64 * th as u64;
        let too_large = GridTooLarge {
            width: gw as u64,
            height: gh as u64,
            bytes: tiles * (5 + std::mem::size_of::<OnceLock<[u64; 2]>>() as u64)
                + 8 * (gw + gh) as u64,
        };
        let w = texture.width as usize;
        // The texels each grid column's (row's) square corners read, wrapped once here.
        let corner_texels = |axis: Axis, wrap: Wrap, n: u32, len: usize| {
            let next = match texture.filter {
                Filter::Bilinear => 1,
                Filter::Nearest => 0,
            };
            let mut c0 = table(0u32, len)?;
            let mut c1 = table(0u32, len)?;
            for g in 0..len {
                let i = axis.coordinate(g);
                c0[g] = wrap.texel(i, n);
                c1[g] = wrap.texel(i + next, n);
            }
            Some((c0, c1))
        };
        let (x0, x1) = corner_texels(axis_x, texture.wrap_s, texture.width, gw).ok_or(too_large)?;
        let (y0, y1) =
            corner_texels(axis_y, texture.wrap_t, texture.height, gh).ok_or(too_large)?;
        let mut grid = SquareGrid {
            axis_x,
            axis_y,
            gw,
            gh,
            width: w,
            texel_count: texture.texels.len(),
            x0,
            x1,
            y0,
            y1,
            cutoff,
            margin,
            levels: Vec::new(),
            square_slot: Vec::new(),
            squares: Vec::new(),
            pair_classes: None,
            thresholds: None,
            leans_opaque: OnceLock::new(),
            uniform: OnceLock::new(),
            undecidable: false,
        };
        // 8-bit codes whose values follow them: a tile's range is that of its codes.
        let ordered_codes = match texture.texels {
            Texels::Unorm8 { codes, values } if values.windows(2).all(|p| p[0] <= p[1]) => {
                Some((codes, values))
            }
            _ => None,
        };
        if let Some((_, values)) = ordered_codes {
            grid.thresholds = CodeThresholds::new(values, cutoff, margin);
            if grid.thresholds.is_none() {
                grid.pair_classes = Some((0..256 * 256 / 32).map(|_| AtomicU64::new(0)).collect());
            }
        }
        // 1. Each tile's range, from the texel codes where the values follow them.
        let tile_columns: Vec<Vec<u32>> = (0..tw)
            .map(|tx| corner_set(&grid.x0, &grid.x1, tx * TILE, ((tx + 1) * TILE).min(gw)))
            .collect();
        let tile_rows: Vec<Vec<u32>> = (0..th)
            .map(|ty| corner_set(&grid.y0, &grid.y1, ty * TILE, ((ty + 1) * TILE).min(gh)))
            .collect();
        // 2. The pyramid, up to a single node: by code thresholds, or by values.
        let (lo, hi) = match (ordered_codes, grid.thresholds) {
            (Some((codes, values)), Some(thresholds)) => {
                let ranges = tile_ranges(codes, w, &tile_rows, &tile_columns);
                let (levels, (lo, hi)) =
                    pyramid(ranges, tw, th, |(lo, hi)| thresholds.range_class(lo, hi));
                grid.levels = levels;
                (values[lo as usize], values[hi as usize])
            }
            (Some((codes, values)), None) => {
                let ranges = tile_ranges(codes, w, &tile_rows, &tile_columns)
                    .into_iter()
                    .map(|(lo, hi)| (values[lo as usize], values[hi as usize]))
                    .collect();
                let (levels, range) = pyramid(ranges, tw, th, |(lo, hi)| grid.range_class(lo, hi));
                grid.levels = levels;
                range
            }
            (None, _) => {
                let ranges = match texture.texels {
                    Texels::F32(v) => tile_ranges(v, w, &tile_rows, &tile_columns),
                    other => {
                        let v: Vec<f32> = other.iter().collect();
                        tile_ranges(&v, w, &tile_rows, &tile_columns)
                    }
                };
                let (levels, range) = pyramid(ranges, tw, th, |(lo, hi)| grid.range_class(lo, hi));
                grid.levels = levels;
                range
            }
        };
        // 3. A slot for the square classes of each tile its range does not decide.
        let classes = &grid.levels[0].class;
        let mut slots = table(u32::MAX, classes.len()).ok_or(too_large)?;
        let mut open = 0u32;
        for (slot, class) in slots.iter_mut().zip(classes) {
            if matches!(class, RangeClass::Mixed | RangeClass::Open) {
                *slot = open;
                open += 1;
            }
        }
        grid.square_slot = slots;
        grid.squares
            .try_reserve_exact(open as usize)
            .map_err(|_| too_large)?;
        grid.squares.resize_with(open as usize, OnceLock::new);
        let widest = margin.widest();
        grid.undecidable = cutoff - widest < lo as f64 && (hi as f64) < cutoff + widest;
        Ok(grid)
    }

    /// What a node whose texels span `lo..=hi` says about its squares.
    fn range_class(&self, lo: f32, hi: f32) -> RangeClass {
        let (lo, hi) = (lo as f64, hi as f64);
        let m = self.margin.at(hi - lo);
        if lo >= self.cutoff + m {
            RangeClass::Opaque
        } else if hi <= self.cutoff - m {
            RangeClass::Transparent
        } else if lo < self.cutoff + self.margin.error && hi > self.cutoff - self.margin.error {
            RangeClass::Mixed
        } else {
            RangeClass::Open
        }
    }

    /// The class of the square at grid column `gx`, row `gy`, from its four corners.
    #[inline]
    fn square_class(&self, texel: impl Fn(usize) -> f32, gx: usize, gy: usize) -> SquareClass {
        let w = self.width;
        let top = self.y0[gy] as usize * w;
        let bottom = self.y1[gy] as usize * w;
        let (a, b) = (self.x0[gx] as usize, self.x1[gx] as usize);
        let (c0, c1, c2, c3) = (
            texel(top + a),
            texel(top + b),
            texel(bottom + a),
            texel(bottom + b),
        );
        self.range_square_class(c0.min(c1).min(c2.min(c3)), c0.max(c1).max(c2.max(c3)))
    }

    /// The class of a square whose corners span `lo..=hi`.
    #[inline]
    fn range_square_class(&self, lo: f32, hi: f32) -> SquareClass {
        square_class_of(self.cutoff, self.margin, lo, hi)
    }

    /// Tile `t`'s opaque and transparent square masks (bit `8·row + column`).
    fn tile_squares(&self, texels: Texels<'_>, t: usize) -> [u64; 2] {
        *self.squares[self.square_slot[t] as usize].get_or_init(|| {
            match (texels, &self.pair_classes) {
                (Texels::Unorm8 { codes, .. }, _) if self.thresholds.is_some() => {
                    self.classify_tile_by_thresholds(codes, t)
                }
                (Texels::Unorm8 { codes, values }, Some(pairs)) => {
                    self.classify_tile_by_codes(codes, values, pairs, t)
                }
                (Texels::F32(v), _) => self.classify_tile(|i| v[i], t),
                (Texels::Unorm8 { codes, values }, None) => {
                    self.classify_tile(|i| values[codes[i] as usize], t)
                }
            }
        })
    }

    /// [`classify_tile`](Self::classify_tile) for 8-bit texels whose values follow their
    /// codes: each square's class by the pair of its lowest and highest corner codes, computed
    /// once per pair.
    fn classify_tile_by_codes(
        &self,
        codes: &[u8],
        values: &[f32; 256],
        pairs: &[AtomicU64],
        t: usize,
    ) -> [u64; 2] {
        let w = self.width;
        let tw = self.levels[0].nx;
        let (gx0, gy0) = ((t % tw) * TILE, (t / tw) * TILE);
        let mut masks = [0u64; 2];
        for r in 0..TILE.min(self.gh - gy0) {
            let top = self.y0[gy0 + r] as usize * w;
            let bottom = self.y1[gy0 + r] as usize * w;
            for c in 0..TILE.min(self.gw - gx0) {
                let (a, b) = (self.x0[gx0 + c] as usize, self.x1[gx0 + c] as usize);
                let (c0, c1, c2, c3) = (
                    codes[top + a],
                    codes[top + b],
                    codes[bottom + a],
                    codes[bottom + b],
                );
                let (lo, hi) = (c0.min(c1).min(c2.min(c3)), c0.max(c1).max(c2.max(c3)));
                let pair = (lo as usize) << 8 | hi as usize;
                let (word, shift) = (pair / 32, 2 * (pair % 32));
                let mut known = (pairs[word].load(Ordering::Relaxed) >> shift) & 3;
                if known == 0 {
                    known = self.range_square_class(values[lo as usize], values[hi as usize])
                        as u64
                        + 1;
                    pairs[word].fetch_or(known << shift, Ordering::Relaxed);
                }
                let bit = 1u64 << (r * TILE + c);
                match known {
                    1 => masks[1] |= bit,
                    2 => masks[0] |= bit,
                    _ => {}
                }
            }
        }
        masks
    }

    /// [`classify_tile`](Self::classify_tile) by [`CodeThresholds`]: per texel row of the
    /// tile's corners, which corners pass and which fail, as bits; a square row's opaque
    /// squares are those whose four corners pass (an AND of four bit rows), its transparent
    /// ones those whose four fail. Where the tile's corner columns are one run (everywhere but
    /// at clamped and mirrored borders), nine codes of each corner row at once
    /// ([`CodeThresholds::bits_of_rows`]: one SSE2 compare per threshold and row), each row
    /// read once. With a SWAR compare per row, lazy classification was a third of the
    /// classification at level 4 on `bench bake --peer meshopt`'s blobs; this takes half the
    /// instructions (3.0 M → 1.5 M over three bakes, `valgrind --tool=callgrind`).
    fn classify_tile_by_thresholds(&self, codes: &[u8], t: usize) -> [u64; 2] {
        let Some(th) = self.thresholds else {
            return [0; 2];
        };
        let w = self.width;
        let tw = self.levels[0].nx;
        let (gx0, gy0) = ((t % tw) * TILE, (t / tw) * TILE);
        let (columns, rows) = (TILE.min(self.gw - gx0), TILE.min(self.gh - gy0));
        let (xa, xb) = (&self.x0[gx0..gx0 + columns], &self.x1[gx0..gx0 + columns]);
        let first = xa[0] as usize;
        let run = columns == TILE
            && (0..TILE).all(|c| xa[c] as usize == first + c && xb[c] as usize == first + c + 1);
        if run {
            // Nine corners per corner row, all rows at once: a square row's opaque squares
            // are the bits where both its corner rows pass at the square's left and right
            // corner (bits c and c + 1).
            let mut starts = [0usize; TILE + 1];
            for (start, &y) in starts.iter_mut().zip(&self.y0[gy0..gy0 + rows]) {
                *start = y as usize * w + first;
            }
            starts[rows] = self.y1[gy0 + rows - 1] as usize * w + first;
            let mut bits = [(0u16, 0u16); TILE + 1];
            th.bits_of_rows(codes, &starts[..=rows], &mut bits[..=rows]);
            let mut masks = [0u64; 2];
            let (ya, yb) = (&self.y0[gy0..gy0 + rows], &self.y1[gy0..gy0 + rows]);
            if rows == TILE
                && (0..TILE).all(|r| ya[r] + 1 == yb[r] && yb[r] == ya[0] + r as u32 + 1)
            {
                // Nine consecutive corner rows (everywhere but at clamped and mirrored
                // borders): square row r's are rows r and r + 1.
                for r in 0..TILE {
                    let (p, f) = (bits[r].0 & bits[r + 1].0, bits[r].1 & bits[r + 1].1);
                    masks[0] |= ((p & (p >> 1)) as u8 as u64) << (TILE * r);
                    masks[1] |= ((f & (f >> 1)) as u8 as u64) << (TILE * r);
                }
                return masks;
            }
            for r in 0..rows {
                // Square row r's corner rows are y0 and y1 of r: y1 of r is y0 of r + 1
                // except where the axis clamps or mirrors (then it is read again).
                let bottom = if r + 1 < rows && self.y1[gy0 + r] == self.y0[gy0 + r + 1] {
                    bits[r + 1]
                } else if r + 1 == rows {
                    bits[rows]
                } else {
                    let start = [self.y1[gy0 + r] as usize * w + first];
                    let mut b = [(0u16, 0u16)];
                    th.bits_of_rows(codes, &start, &mut b);
                    b[0]
                };
                let (p, f) = (bits[r].0 & bottom.0, bits[r].1 & bottom.1);
                masks[0] |= ((p & (p >> 1)) as u8 as u64) << (TILE * r);
                masks[1] |= ((f & (f >> 1)) as u8 as u64) << (TILE * r);
            }
            return masks;
        }
        // Per texel row: which squares' left corners pass, right corners pass, left fail,
        // right fail (bit c: square column c).
        let corner_bits = |y: u32| -> [u8; 4] {
            let row = &codes[y as usize * w..][..w];
            let mut bits = [0u8; 4];
            for c in 0..columns {
                let (a, b) = (row[xa[c] as usize], row[xb[c] as usize]);
                let (pa, fa) = th.bits(&[a]);
                let (pb, fb) = th.bits(&[b]);
                bits[0] |= (pa as u8) << c;
                bits[1] |= (pb as u8) << c;
                bits[2] |= (fa as u8) << c;
                bits[3] |= (fb as u8) << c;
            }
            bits
        };
        let mut masks = [0u64; 2];
        let mut last: Option<(u32, [u8; 4])> = None;
        for r in 0..rows {
            let (top_y, bottom_y) = (self.y0[gy0 + r], self.y1[gy0 + r]);
            let top = match last {
                Some((y, bits)) if y == top_y => bits,
                _ => corner_bits(top_y),
            };
            let bottom = if bottom_y == top_y {
                top
            } else {
                corner_bits(bottom_y)
            };
            last = Some((bottom_y, bottom));
            let opaque = top[0] & top[1] & bottom[0] & bottom[1];
            let transparent = top[2] & top[3] & bottom[2] & bottom[3];
            masks[0] |= (opaque as u64) << (TILE * r);
            masks[1] |= (transparent as u64) << (TILE * r);
        }
        masks
    }

    fn classify_tile(&self, texel: impl Fn(usize) -> f32 + Copy, t: usize) -> [u64; 2] {
        let tw = self.levels[0].nx;
        let (gx0, gy0) = ((t % tw) * TILE, (t / tw) * TILE);
        let mut masks = [0u64; 2];
        for r in 0..TILE.min(self.gh - gy0) {
            for c in 0..TILE.min(self.gw - gx0) {
                let bit = 1u64 << (r * TILE + c);
                match self.square_class(texel, gx0 + c, gy0 + r) {
                    SquareClass::Opaque => masks[0] |= bit,
                    SquareClass::Transparent => masks[1] |= bit,
                    SquareClass::Mixed => {}
                }
            }
        }
        masks
    }

    /// The grid over `texture`, which must be the texture it was built from.
    pub fn view<'g>(&'g self, texture: &AlphaTexture<'g>) -> GridView<'g> {
        debug_assert_eq!(texture.texels.len(), self.texel_count);
        GridView {
            grid: self,
            texels: texture.texels,
        }
    }

    /// The period in squares `(along x, along y)` when both axes repeat (or mirror-repeat);
    /// `None` under clamp-to-edge on either axis.
    pub fn period(&self) -> Option<(i64, i64)> {
        match (self.axis_x, self.axis_y) {
            (Axis::Periodic { period: px }, Axis::Periodic { period: py }) => Some((px, py)),
            _ => None,
        }
    }

    /// Whether the bake gives up at once: every texel lies strictly within the *widest* margin
    /// of the cutoff (the margin of a square whose corners spread over `[0, 1]`). This happens
    /// when UV magnitudes are so large that the position margin, turned into an alpha margin,
    /// covers the whole alpha range: every micro-triangle is then unknown, without a walk.
    /// (Flat squares could still be decided there, their margin being the blend's alone; the
    /// bake does not try, which bounds its cost on such inputs.)
    pub fn is_undecidable(&self) -> bool {
        self.undecidable
    }

    /// Tiles whose square classes have been computed so far (for tests and reports).
    pub fn tiles_classified(&self) -> usize {
        self.squares.iter().filter(|s| s.get().is_some()).count()
    }

    /// Tiles in all.
    pub fn tiles(&self) -> usize {
        self.square_slot.len()
    }
}

/// A [`SquareGrid`] with the texels it was built from: what square classes are computed from.
#[derive(Clone, Copy, Debug)]
pub struct GridView<'g> {
    grid: &'g SquareGrid,
    texels: Texels<'g>,
}

/// Classes seen so far by a rectangle query.
#[derive(Default)]
struct Seen {
    opaque: bool,
    transparent: bool,
}

impl<'g> GridView<'g> {
    /// The grid.
    pub fn grid(&self) -> &'g SquareGrid {
        self.grid
    }

    /// The class of square `(i, j)`, wrapped as the sampler wraps.
    #[inline]
    pub fn class(&self, i: i64, j: i64) -> SquareClass {
        let g = self.grid;
        let (gx, gy) = (g.axis_x.column(i), g.axis_y.column(j));
        let t = (gy / TILE) * g.levels[0].nx + gx / TILE;
        match g.levels[0].class[t] {
            RangeClass::Opaque => SquareClass::Opaque,
            RangeClass::Transparent => SquareClass::Transparent,
            _ => {
                let [o, tr] = g.tile_squares(self.texels, t);
                let bit = 1u64 << ((gy % TILE) * TILE + gx % TILE);
                if o & bit != 0 {
                    SquareClass::Opaque
                } else if tr & bit != 0 {
                    SquareClass::Transparent
                } else {
                    SquareClass::Mixed
                }
            }
        }
    }

    /// The last row of the grid's tile row that holds row `j` (wrapped as the sampler
    /// wraps; outside a clamped axis, `j` itself): a band of rows `j..=band_end(j)` is one row
    /// of tiles to a rectangle query.
    #[inline]
    pub fn band_end(&self, j: i64) -> i64 {
        let axis = self.grid.axis_y;
        match axis {
            Axis::Clamped { lo, n } if j < lo || j >= lo + n => j,
            _ => {
                let gy = axis.column(j);
                j + ((TILE - 1 - gy % TILE).min(self.grid.gh - 1 - gy)) as i64
            }
        }
    }

    /// Which classes occur among the squares `i0..=i1` of row `j` (wrapped as the sampler
    /// wraps): `[opaque, transparent, mixed]`. One look-up per tile the run crosses.
    pub fn row_classes(&self, (i0, i1): (i64, i64), j: i64) -> [bool; 3] {
        let g = self.grid;
        let tiles = &g.levels[0];
        let gy = g.axis_y.column(j);
        let (ty, shift) = (gy / TILE, 8 * (gy % TILE));
        let (runs, n) = g.axis_x.runs(i0, i1);
        let mut seen = [false; 3];
        for &(x0, x1, _) in &runs[..n] {
            for tx in x0 / TILE..=x1 / TILE {
                let t = ty * tiles.nx + tx;
                match tiles.class[t] {
                    RangeClass::Opaque => seen[0] = true,
                    RangeClass::Transparent => seen[1] = true,
                    _ => {
                        let ax = tx * TILE;
                        let (c0, c1) = (x0.max(ax) - ax, x1.min(ax + TILE - 1) - ax);
                        let columns = ((1u64 << (c1 + 1)) - (1u64 << c0)) << shift;
                        let [o, tr] = g.tile_squares(self.texels, t);
                        seen[0] |= o & columns != 0;
                        seen[1] |= tr & columns != 0;
                        seen[2] |= columns & !(o | tr) != 0;
                    }
                }
            }
        }
        seen
    }

    /// The verdict on the squares `i0..=i1 × j0..=j1`, wrapped as the sampler wraps:
    /// opaque (transparent) when every one is surely opaque (transparent), mixed otherwise.
    /// Visits the pyramid nodes along the rectangle's border, and stops at the first proof of
    /// mixed.
    pub fn verdict(&self, (i0, i1): (i64, i64), (j0, j1): (i64, i64)) -> Verdict {
        let g = self.grid;
        let (xr, nx) = g.axis_x.runs(i0, i1);
        let (yr, ny) = g.axis_y.runs(j0, j1);
        let mut seen = Seen::default();
        for &(x0, x1, _) in &xr[..nx] {
            for &(y0, y1, _) in &yr[..ny] {
                if self.rectangle_mixed((x0, x1), (y0, y1), &mut seen) {
                    return Verdict::Mixed;
                }
            }
        }
        match (seen.opaque, seen.transparent) {
            (true, false) => Verdict::Opaque,
            (false, true) => Verdict::Transparent,
            _ => Verdict::Mixed,
        }
    }

    /// Adds grid rectangle `x0..=x1 × y0..=y1` (inside the period) to `seen`; `true` once it
    /// is proven mixed. Two passes: the nodes' ranges (and square classes already computed)
    /// first, which decide most rectangles; then, only if tiles were left undecided, again
    /// with their square classes computed.
    fn rectangle_mixed(
        &self,
        (x0, x1): (usize, usize),
        (y0, y1): (usize, usize),
        seen: &mut Seen,
    ) -> bool {
        let levels = &self.grid.levels;
        // The lowest level whose nodes are at least a third of the rectangle's size: at most
        // 4 × 4 of them meet it (at the tiles, one loop; above, a descent).
        let extent = (x1 - x0).max(y1 - y0) + 1;
        let k = levels
            .iter()
            .position(|l| 3 * l.side >= extent)
            .unwrap_or(levels.len() - 1);
        if k == 0 {
            return self.tiles_mixed((x0, x1), (y0, y1), seen);
        }
        let side = levels[k].side;
        for compute in [false, true] {
            let mut open = false;
            for ny in y0 / side..=y1 / side {
                for nx in x0 / side..=x1 / side {
                    let rect = ((x0, x1), (y0, y1));
                    if self.node_mixed(k, nx, ny, rect, compute, seen, &mut open) {
                        return true;
                    }
                }
            }
            if !open {
                break;
            }
        }
        false
    }

    /// [`rectangle_mixed`](Self::rectangle_mixed) for a rectangle of at most 3 × 3 tiles: the
    /// tiles in one loop, square classes computed where a tile's range does not decide.
    fn tiles_mixed(
        &self,
        (x0, x1): (usize, usize),
        (y0, y1): (usize, usize),
        seen: &mut Seen,
    ) -> bool {
        let tiles = &self.grid.levels[0];
        for ty in y0 / TILE..=y1 / TILE {
            let ay = ty * TILE;
            let (r0, r1) = (y0.max(ay) - ay, y1.min(ay + TILE - 1) - ay);
            let rows = (u64::MAX >> (63 - (8 * r1 + 7))) & (u64::MAX << (8 * r0));
            let whole_rows = r0 == 0 && r1 == TILE - 1;
            for tx in x0 / TILE..=x1 / TILE {
                let t = ty * tiles.nx + tx;
                let ax = tx * TILE;
                let (c0, c1) = (x0.max(ax) - ax, x1.min(ax + TILE - 1) - ax);
                match tiles.class[t] {
                    RangeClass::Opaque => seen.opaque = true,
                    RangeClass::Transparent => seen.transparent = true,
                    RangeClass::Mixed if whole_rows && c0 == 0 && c1 == TILE - 1 => return true,
                    _ => {
                        let [o, tr] = self.grid.tile_squares(self.texels, t);
                        let mask =
                            (((1u64 << (c1 + 1)) - (1u64 << c0)) * 0x0101_0101_0101_0101) & rows;
                        if mask & !(o | tr) != 0 {
                            return true;
                        }
                        seen.opaque |= o & mask != 0;
                        seen.transparent |= tr & mask != 0;
                    }
                }
                if seen.opaque && seen.transparent {
                    return true;
                }
            }
        }
        false
    }

    /// Adds the part of node `(nx, ny)` of level `k` inside `rect` to `seen`; `true` once it
    /// is proven mixed. Tiles whose square classes are not yet computed are computed when
    /// `compute` is set, and otherwise skipped, setting `open`.
    #[allow(clippy::too_many_arguments)]
    fn node_mixed(
        &self,
        k: usize,
        nx: usize,
        ny: usize,
        ((x0, x1), (y0, y1)): ((usize, usize), (usize, usize)),
        compute: bool,
        seen: &mut Seen,
        open: &mut bool,
    ) -> bool {
        let level = &self.grid.levels[k];
        let side = level.side;
        let (ax, ay) = (nx * side, ny * side);
        let inside = x0 <= ax && ay >= y0 && ax + side - 1 <= x1 && ay + side - 1 <= y1;
        match level.class[ny * level.nx + nx] {
            RangeClass::Opaque => seen.opaque = true,
            RangeClass::Transparent => seen.transparent = true,
            RangeClass::Mixed if inside => return true,
            _ if k == 0 => {
                let t = ny * level.nx + nx;
                let slot = self.grid.square_slot[t] as usize;
                let [o, tr] = match (self.grid.squares[slot].get(), compute) {
                    (Some(&masks), _) => masks,
                    (None, true) => self.grid.tile_squares(self.texels, t),
                    (None, false) => {
                        *open = true;
                        return false;
                    }
                };
                let (c0, c1) = (x0.max(ax) - ax, x1.min(ax + side - 1) - ax);
                let (r0, r1) = (y0.max(ay) - ay, y1.min(ay + side - 1) - ay);
                let row = ((1u64 << (c1 + 1)) - (1u64 << c0)) * 0x0101_0101_0101_0101;
                let rows = (u64::MAX >> (63 - (8 * r1 + 7))) & (u64::MAX << (8 * r0));
                let mask = row & rows;
                if mask & !(o | tr) != 0 {
                    return true;
                }
                seen.opaque |= o & mask != 0;
                seen.transparent |= tr & mask != 0;
            }
            _ => {
                let child = side / FAN;
                let below = &self.grid.levels[k - 1];
                let cx = (x0.max(ax) / child)..=(x1.min(ax + side - 1) / child).min(below.nx - 1);
                let cy = (y0.max(ay) / child)..=(y1.min(ay + side - 1) / child).min(below.ny - 1);
                let rect = ((x0, x1), (y0, y1));
                for cy in cy {
                    for cx in cx.clone() {
                        if self.node_mixed(k - 1, cx, cy, rect, compute, seen, open) {
                            return true;
                        }
                    }
                }
            }
        }
        seen.opaque && seen.transparent
    }

    /// Whether every square is surely opaque, or every one surely transparent (then every
    /// rectangle's verdict says so, and nothing is ever mixed). A grid whose squares are all
    /// mixed (at huge UV magnitudes the margins make them so) is not uniform. Computed on
    /// first use.
    pub fn is_uniform(&self) -> bool {
        let g = self.grid;
        *g.uniform.get_or_init(|| {
            let mut seen = Seen::default();
            !self.rectangle_mixed((0, g.gw - 1), (0, g.gh - 1), &mut seen)
                && seen.opaque != seen.transparent
        })
    }

    /// The period's lean: whether at least half of the image's texels pass the alpha test.
    /// The state given to a micro-triangle that contains a whole period leans this way.
    /// Computed on first use, O(texels).
    pub fn leans_opaque(&self) -> bool {
        let g = self.grid;
        *g.leans_opaque.get_or_init(|| {
            let passing = self.texels.iter().filter(|&a| a as f64 >= g.cutoff).count();
            2 * passing >= self.texels.len()
        })
    }

    /// See [`SquareGrid::period`].
    pub fn period(&self) -> Option<(i64, i64)> {
        self.grid.period()
    }

    /// See [`SquareGrid::is_undecidable`].
    pub fn is_undecidable(&self) -> bool {
        self.grid.is_undecidable()
    }
}

#[cfg(test)]
mod tests {
    use rand::rngs::SmallRng;
    use rand::{RngExt, SeedableRng};

    use super::*;
    use crate::micromap::alpha::UNORM8_VALUES;

    /// The class of square `(i, j)` read straight from its four corners (wrapped as the
    /// sampler wraps), as the old per-square table held it.
    fn naive_class(
        t: &AlphaTexture,
        cutoff: f64,
        margin: AlphaMargin,
        i: i64,
        j: i64,
    ) -> SquareClass {
        let next = match t.filter {
            Filter::Bilinear => 1,
            Filter::Nearest => 0,
        };
        let c = [
            t.texel(i, j),
            t.texel(i + next, j),
            t.texel(i, j + next),
            t.texel(i + next, j + next),
        ];
        let lo = c.iter().copied().fold(f32::INFINITY, f32::min) as f64;
        let hi = c.iter().copied().fold(f32::NEG_INFINITY, f32::max) as f64;
        let m = margin.at(hi - lo);
        if lo >= cutoff + m {
            SquareClass::Opaque
        } else if hi <= cutoff - m {
            SquareClass::Transparent
        } else {
            SquareClass::Mixed
        }
    }

    /// The tiled grid against the naive oracle: every square's class, and the verdict on random
    /// rectangles (inside, across and far outside the period, so every wrap is crossed), over
    /// textures whose sides are not multiples of the tile, under every wrap mode and both
    /// filters, from f32 values and from 8-bit codes, with a margin that grows with the
    /// spread. And the square classes are computed lazily: a small query leaves most tiles
    /// untouched.
    #[test]
    fn the_tiled_grid_equals_the_naive_squares() {
        // A spread term wide enough to hold codes 127 and 128 (squares classed by their pair
        // of codes), and one too narrow to hold any (classed by code thresholds).
        for (margin, by_thresholds) in [
            (
                AlphaMargin {
                    error: 1e-6,
                    per_spread: 0.004,
                },
                false,
            ),
            (
                AlphaMargin {
                    error: 1e-6,
                    per_spread: 1e-4,
                },
                true,
            ),
        ] {
            tiled_grid_equals_naive_squares(margin, by_thresholds);
        }
    }

    fn tiled_grid_equals_naive_squares(margin: AlphaMargin, by_thresholds: bool) {
        let mut rng = SmallRng::seed_from_u64(21);
        // Blobs of 0 and 255 with a ramp through the cutoff and flat 127/128 near it; gentle
        // ramps away from the cutoff that start at 128 (and 127), where every square is decided
        // but a tile's range is not; and stripes of transparent texel rows, where one square row
        // of a tile is mixed and the rest opaque.
        type Code = fn(u32, u32, u32) -> u8;
        let textures: [(u32, u32, Code); 5] = [
            (37, 21, |k, w, _| {
                let (x, y) = ((k % w) as f32, (k / w) as f32);
                match (k / 7) % 5 {
                    0 => 127,
                    1 => 128,
                    _ if (x * 0.3).sin() + (y * 0.2).cos() > 0.4 => 255,
                    _ if x > y => (x * 7.0) as u8,
                    _ => 0,
                }
            }),
            (64, 64, |k, w, _| (128 + 16 * (k % w)).min(255) as u8),
            (40, 33, |k, w, _| {
                127u32.saturating_sub(16 * (k / w) + k % w) as u8
            }),
            (29, 70, |k, w, _| if (k / w) % 9 == 0 { 0 } else { 255 }),
            (5, 130, |k, _, _| if (k / 3) % 4 == 0 { 0 } else { 255 }),
        ];
        for (w, h, code) in textures {
            let codes: Vec<u8> = (0..w * h).map(|k| code(k, w, h)).collect();
            let values: Vec<f32> = codes.iter().map(|&c| UNORM8_VALUES[c as usize]).collect();
            for (wrap_s, wrap_t) in [
                (Wrap::Repeat, Wrap::MirroredRepeat),
                (Wrap::ClampToEdge, Wrap::Repeat),
                (Wrap::MirroredRepeat, Wrap::ClampToEdge),
            ] {
                for filter in [Filter::Bilinear, Filter::Nearest] {
                    for texels in [
                        Texels::F32(&values),
                        Texels::Unorm8 {
                            codes: &codes,
                            values: &UNORM8_VALUES,
                        },
                    ] {
                        let t = AlphaTexture {
                            width: w,
                            height: h,
                            texels,
                            wrap_s,
                            wrap_t,
                            filter,
                        };
                        let grid = SquareGrid::new(&t, 0.5, margin).unwrap();
                        let view = grid.view(&t);
                        let what = format!("{w}×{h} {wrap_s:?}/{wrap_t:?} {filter:?}");
                        assert_eq!(
                            grid.thresholds.is_some(),
                            by_thresholds && matches!(texels, Texels::Unorm8 { .. }),
                            "{what} {margin:?}"
                        );
                        // A small query first: it computes few tiles' classes.
                        view.verdict((3, 5), (2, 4));
                        assert!(grid.tiles_classified() <= 4, "{what}");
                        let (sw, sh) = (2 * w as i64 + 3, 2 * h as i64 + 3);
                        for j in -3..sh {
                            for i in -3..sw {
                                assert_eq!(
                                    view.class(i, j),
                                    naive_class(&t, 0.5, margin, i, j),
                                    "{what} square ({i}, {j})"
                                );
                            }
                        }
                        for _ in 0..1500 {
                            let far = if rng.random_bool(0.2) { 1000 } else { 0 };
                            let i0 = rng.random_range(-40..sw) + far;
                            let j0 = rng.random_range(-40..sh) - far;
                            let size = if rng.random_bool(0.5) { 10 } else { 70 };
                            let i1 = i0 + rng.random_range(0..size);
                            let j1 = j0 + rng.random_range(0..size);
                            let (mut opaque, mut transparent, mut mixed) = (false, false, false);
                            for j in j0..=j1 {
                                for i in i0..=i1 {
                                    match naive_class(&t, 0.5, margin, i, j) {
                                        SquareClass::Opaque => opaque = true,
                                        SquareClass::Transparent => transparent = true,
                                        SquareClass::Mixed => mixed = true,
                                    }
                                }
                            }
                            let want = match (opaque, transparent, mixed) {
                                (true, false, false) => Verdict::Opaque,
                                (false, true, false) => Verdict::Transparent,
                                _ => Verdict::Mixed,
                            };
                            assert_eq!(
                                view.verdict((i0, i1), (j0, j1)),
                                want,
                                "{what} rectangle ({i0}..={i1}, {j0}..={j1})"
                            );
                        }
                    }
                }
            }
        }
    }

    /// A texture that is opaque (or transparent) everywhere is uniform and decides every
    /// rectangle from the top of the pyramid, without computing any tile's square classes.
    #[test]
    fn code_thresholds_class_every_pair_of_codes_as_their_values_do() {
        // Against the naive class of every pair of codes (lowest, highest corner), for
        // cutoffs on, between and away from codes, and margins with and without a spread
        // term that reaches a code.
        let values = &UNORM8_VALUES;
        let mut held = 0;
        for cutoff in [0.5, 0.0, 1.0, 0.25, 100.0 / 255.0, 0.999] {
            for (error, per_spread) in [(1e-6, 0.0), (1e-6, 1e-4), (1e-6, 0.004), (0.01, 0.0)] {
                let margin = AlphaMargin { error, per_spread };
                let Some(th) = CodeThresholds::new(values, cutoff, margin) else {
                    // Refused: some pair must then depend on its spread.
                    let depends = (0..256).any(|lo| {
                        let alone = square_class_of(cutoff, margin, values[lo], values[lo]);
                        (lo..256).any(|hi| {
                            let pair = square_class_of(cutoff, margin, values[lo], values[hi]);
                            let top = square_class_of(cutoff, margin, values[hi], values[hi]);
                            (alone == SquareClass::Opaque) != (pair == SquareClass::Opaque)
                                || (top == SquareClass::Transparent)
                                    != (pair == SquareClass::Transparent)
                        })
                    });
                    assert!(depends, "cutoff {cutoff} {margin:?} refused for nothing");
                    continue;
                };
                held += 1;
                for lo in 0..256usize {
                    for hi in lo..256 {
                        let want = square_class_of(cutoff, margin, values[lo], values[hi]);
                        let (passes, fails) = th.bits(&[lo as u8, hi as u8]);
                        let got = match (passes, fails) {
                            (0b11, _) => SquareClass::Opaque,
                            (_, 0b11) => SquareClass::Transparent,
                            _ => SquareClass::Mixed,
                        };
                        assert_eq!(got, want, "cutoff {cutoff} {margin:?} codes {lo}..={hi}");
                        let range = match want {
                            SquareClass::Opaque => RangeClass::Opaque,
                            SquareClass::Transparent => RangeClass::Transparent,
                            SquareClass::Mixed => RangeClass::Mixed,
                        };
                        assert_eq!(th.range_class(lo as u8, hi as u8), range);
                    }
                }
            }
        }
        assert!(held >= 12, "thresholds held for only {held} of 24 cases");
    }

    #[test]
    fn nine_codes_at_once_are_nine_codes_one_by_one() {
        let mut rng = SmallRng::seed_from_u64(9);
        for opaque_from in [0u16, 1, 127, 128, 129, 200, 255, 256] {
            for transparent_below in [0u16, 1, 127, 128, 255, 256] {
                let th = CodeThresholds {
                    opaque_from,
                    transparent_below,
                };
                for _ in 0..500 {
                    let mut codes = [0u8; 9];
                    for c in &mut codes {
                        // Around the thresholds as often as anywhere.
                        *c = match rng.random_range(0..3) {
                            0 => rng.random(),
                            1 => opaque_from.saturating_sub(rng.random_range(0..2)).min(255) as u8,
                            _ => transparent_below
                                .saturating_sub(rng.random_range(0..2))
                                .min(255) as u8,
                        };
                    }
                    assert_eq!(th.bits_of_nine(&codes), th.bits(&codes), "{th:?} {codes:?}");
                    // And read from a row, with 16 codes to read (the SSE2 path) or only 9.
                    let first = rng.random_range(0..8);
                    let mut row: Vec<u8> = (0..first + 9 + rng.random_range(0..8))
                        .map(|_| rng.random())
                        .collect();
                    row[first..first + 9].copy_from_slice(&codes);
                    let mut bits = [(0, 0)];
                    th.bits_of_rows(&row, &[first], &mut bits);
                    assert_eq!(bits[0], th.bits(&codes), "{th:?} {row:?}");
                }
            }
        }
    }

    #[test]
    fn a_uniform_texture_needs_no_square_classes() {
        for code in [0u8, 255] {
            let codes = vec![code; 300 * 200];
            let t = AlphaTexture {
                width: 300,
                height: 200,
                texels: Texels::Unorm8 {
                    codes: &codes,
                    values: &UNORM8_VALUES,
                },
                wrap_s: Wrap::Repeat,
                wrap_t: Wrap::ClampToEdge,
                filter: Filter::Bilinear,
            };
            let grid = SquareGrid::new(&t, 0.5, 1e-6).unwrap();
            let view = grid.view(&t);
            assert!(view.is_uniform());
            let want = if code == 0 {
                Verdict::Transparent
            } else {
                Verdict::Opaque
            };
            assert_eq!(view.verdict((-500, 900), (-10, 400)), want);
            assert_eq!(grid.tiles_classified(), 0);
        }
    }
}
