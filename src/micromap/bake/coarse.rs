//! The texels' 8-bit codes read straight, for coarse levels: what the square grid answers,
//! without building it.
//!
//! At coarse levels a micro-triangle covers dozens of texel squares and more (a 1024²
//! texture at levels 4 to 7: legs of 64, 32, 16 and 8 texels), the bake has few
//! micro-triangles, and the grid's preparation (one pass over every texel, its tiles, its pyramid) costs more than
//! the whole classification. But when every code surely passes or surely fails the alpha test
//! ([`CodeThresholds`] with no code near the cutoff), a square's class is its four corner codes
//! against one threshold, so a block of squares is decided by the lowest and highest code of
//! the texels under it: an element-wise minimum and maximum that vectorise, over only the
//! texels the micro-triangle covers. This type reads those blocks, wrapped as the sampler
//! wraps; `TriangleBaker::classify_coarse` walks a micro-triangle a band of rows at a time
//! with them.
//!
//! ## Cost
//!
//! Nothing to build: the threshold (256 codes × 4 class evaluations) at the baker's
//! construction. A block of `r` texel rows of `n` codes inside the image is read a column of
//! 32-code vectors at a time down its rows, four rows an iteration, about `4.4·r`
//! instructions per column of `⌈n/32⌉` with AVX2 (chosen at run time; below 32 codes, and
//! without AVX2, SSE2 takes 16 codes a vector, or two 8-code halves), and one reduction; rows
//! outside it are wrapped one by one, columns outside it read one code a row
//! (at the texture's border, a column). A row of `n ≤ 64` squares' exact classes costs two
//! SSE2 compares per 16 corners. Every block lies under the micro-triangle (or node) it is read
//! for, so a bake reads each texel under its triangle about once per level of the walk that
//! tries it.

use super::grid::{AlphaMargin, CodeThresholds, SquareClass};
use crate::micromap::alpha::{AlphaTexture, Filter, Texels, Wrap, floor_to_int_f64 as floor_f64};

/// An 8-bit alpha texture whose every code surely passes or surely fails the alpha test
/// (bilinear filtering, values that follow their codes, no code within the margin of the
/// cutoff, at every spread a square can have), read as codes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CoarseCodes<'t> {
    codes: &'t [u8],
    width: usize,
    height: u32,
    wrap_s: Wrap,
    wrap_t: Wrap,
    /// Codes `>= pass_from` pass with margin; every other code fails with margin.
    pass_from: u16,
    /// Whether the CPU has AVX2 (then blocks are read 32 codes at a time).
    avx2: bool,
}

/// The rows of texel centres that [`CoarseCodes::inner_range`] reads as one rectangle.
const INNER_GROUP_ROWS: i64 = 8;

impl<'t> CoarseCodes<'t> {
    /// `texture` read as codes against `cutoff ± margin`, when it qualifies (see the type);
    /// `None` otherwise (then only the square grid classifies it). 256 codes × 4 class
    /// evaluations.
    pub(crate) fn new(
        texture: &AlphaTexture<'t>,
        cutoff: f64,
        margin: AlphaMargin,
    ) -> Option<CoarseCodes<'t>> {
        let Texels::Unorm8 { codes, values } = texture.texels else {
            return None;
        };
        if texture.filter != Filter::Bilinear
            || !values.windows(2).all(|p| p[0] <= p[1])
            || codes.len() != texture.width as usize * texture.height as usize
        {
            return None;
        }
        let th = CodeThresholds::new(values, cutoff, margin)?;
        (th.opaque_from == th.transparent_below).then_some(CoarseCodes {
            codes,
            width: texture.width as usize,
            height: texture.height,
            wrap_s: texture.wrap_s,
            wrap_t: texture.wrap_t,
            pass_from: th.opaque_from,
            avx2: has_avx2(),
        })
    }

    /// The texture's period in squares `(along x, along y)` when both axes repeat (or
    /// mirror-repeat), as the square grid has it.
    pub(crate) fn period(&self) -> Option<(f64, f64)> {
        let px = self.wrap_s.period(self.width as u32)?;
        let py = self.wrap_t.period(self.height)?;
        Some((px as f64, py as f64))
    }

    /// The codes of texel row `y`, columns `x0..=x1` (both wrapped as the sampler wraps): a
    /// slice of the image where the columns lie inside it, else gathered into `buffer`.
    #[inline]
    fn span<'b>(&'b self, y: i64, (x0, x1): (i64, i64), buffer: &'b mut Vec<u8>) -> &'b [u8] {
        let w = self.width;
        let row = &self.codes[self.wrap_t.texel(y, self.height) as usize * w..][..w];
        if x0 >= 0 && x1 < w as i64 && x0 <= x1 {
            return &row[x0 as usize..=x1 as usize];
        }
        // Outside the image one by one (at the texture's border, a column or two), the part
        // inside copied.
        buffer.clear();
        let wrapped = |x: i64| row[self.wrap_s.texel(x, w as u32) as usize];
        let (a, b) = (x0.max(0), x1.min(w as i64 - 1));
        buffer.extend((x0..=x1.min(a - 1)).map(wrapped));
        if a <= b {
            buffer.extend_from_slice(&row[a as usize..=b as usize]);
        }
        buffer.extend((x0.max(b + 1).max(a)..=x1).map(wrapped));
        buffer
    }

    /// The lowest and highest code of texel rows `y0..=y1`, columns `x0..=x1` (wrapped):
    /// the rows inside the image as one strided run of `n`-code rows, folded into one minimum
    /// and one maximum and reduced once (about `5·⌈n/32⌉` instructions a row with AVX2); rows
    /// outside it (at the texture's border, a row or two) one by one.
    pub(crate) fn block_range(&self, (y0, y1): (i64, i64), (x0, x1): (i64, i64)) -> (u8, u8) {
        let (w, h) = (self.width as i64, self.height as i64);
        if 0 <= x0 && x0 <= x1 && x1 < w && 0 <= y0 && y0 <= y1 && y1 < h {
            // Inside the image (most blocks): one strided run.
            let first = y0 as usize * self.width + x0 as usize;
            return self.rows_range(first, (y1 - y0 + 1) as usize, (x1 - x0 + 1) as usize);
        }
        let row = |y: i64| self.wrap_t.texel(y, self.height) as usize * self.width;
        let (a, b) = (x0.max(0), x1.min(w - 1));
        let mut range = (255u8, 0u8);
        let mut add = |(lo, hi): (u8, u8)| range = (range.0.min(lo), range.1.max(hi));
        if a <= b {
            let n = (b - a + 1) as usize;
            let (i0, i1) = (y0.max(0), y1.min(h - 1));
            if i0 <= i1 {
                let first = i0 as usize * self.width + a as usize;
                add(self.rows_range(first, (i1 - i0 + 1) as usize, n));
            }
            for y in (y0..=y1.min(i0 - 1)).chain((i1 + 1).max(y0)..=y1) {
                add(self.rows_range(row(y) + a as usize, 1, n));
            }
        }
        if x0 < a || x1 > b {
            // The columns outside the image (at most two periods of them: more repeat them)
            // whose wrapped column is not among those inside (under clamp-to-edge, none).
            let most = 2 * w;
            let left = x0..x1.min(-1).min(x0 + most - 1) + 1;
            let right = (x1 - most + 1).max(x0).max(w)..x1 + 1;
            for x in left.chain(right) {
                let c = self.wrap_s.texel(x, w as u32) as i64;
                if a <= c && c <= b {
                    continue;
                }
                for y in y0..=y1 {
                    let code = self.codes[row(y) + c as usize];
                    add((code, code));
                }
            }
        }
        range
    }

    /// The lowest and highest of the `n` codes of each of `rows` rows from `first`, one image
    /// row apart: [`block_range_of`], or its AVX2 twin where the CPU has it (a panic on a row
    /// outside the codes, never a read past them).
    #[inline(always)]
    fn rows_range(&self, first: usize, rows: usize, n: usize) -> (u8, u8) {
        let w = self.width;
        let last = first + (rows - 1) * w;
        #[cfg(target_arch = "x86_64")]
        if n >= 8 && last.saturating_add(n) <= self.codes.len() {
            let codes = self.codes.as_ptr().wrapping_add(first);
            if self.avx2 && n >= 32 {
                // SAFETY: the CPU has AVX2 (detected at construction), and every row's `n`
                // codes lie inside the texels (the last row's checked just above).
                return unsafe { block_range_avx2(codes, w, rows, n) };
            }
            // SAFETY: as above (SSE2 is on every x86-64 CPU).
            return unsafe { block_range_sse2(codes, w, rows, n) };
        }
        block_range_of((0..rows).map(|k| &self.codes[first + k * w..][..n]), n)
    }

    /// Square `(i, j)`'s class (the square grid's, for these codes): opaque where its four
    /// corner codes (texels `i..=i + 1` by `j..=j + 1`, wrapped) pass, transparent where all
    /// four fail, mixed otherwise. Four byte reads (one bounds check inside the image), their
    /// least and greatest against the threshold.
    #[inline(always)]
    pub(crate) fn square_class(&self, i: i64, j: i64) -> SquareClass {
        let w = self.width;
        let [a, b, c, d] = if (i as u64) < (w - 1) as u64 && (j as u64) < (self.height - 1) as u64 {
            let block = &self.codes[j as usize * w + i as usize..][..w + 2];
            [block[0], block[1], block[w], block[w + 1]]
        } else {
            let (x1, y1) = (i.saturating_add(1), j.saturating_add(1));
            [(i, j), (x1, j), (i, y1), (x1, y1)].map(|(x, y)| {
                let x = self.wrap_s.texel(x, w as u32) as usize;
                self.codes[self.wrap_t.texel(y, self.height) as usize * w + x]
            })
        };
        let (lo, hi) = (a.min(b).min(c.min(d)), a.max(b).max(c.max(d)));
        if lo as u16 >= self.pass_from {
            SquareClass::Opaque
        } else if (hi as u16) < self.pass_from {
            SquareClass::Transparent
        } else {
            SquareClass::Mixed
        }
    }

    /// The lowest and highest code of texel centres (integer points of texel space) inside
    /// triangle `q` shrunk by `hair`, on texel rows `rows` inside the image, `(255, 0)` when
    /// there are none. The rows are taken [`INNER_GROUP_ROWS`] at a time, each group as the
    /// rectangle of centres between the triangle's left and right edges at both its end rows
    /// ([`EdgeLines`]; a triangle's left edge is convex in y and its right edge concave, so
    /// that range lies inside the triangle on every row between), one strided block read
    /// each ([`rows_range`](Self::rows_range)): the centres near the slanted edges are left
    /// out, as are those outside the image (a subset: what it proves holds on the full set).
    /// About a block read per 8 rows. Reading each row's own run instead took up to 3.6 % more
    /// instructions at levels 4 and 5 of `bench bake --peer`'s quad (the bounds and the
    /// rounding on every row) and 0.5 % fewer at 6 and 7.
    ///
    /// Out of line: inlined into the band walk, levels 4-7 took 2-7 % more instructions.
    #[inline(never)]
    pub(crate) fn inner_range(
        &self,
        q: &[glam::DVec2; 3],
        rows: (i64, i64),
        hair: f64,
    ) -> (u8, u8) {
        let Some(runs) = EdgeLines::new(q, hair) else {
            return (255, 0);
        };
        let (ya, yb) = runs.rows();
        let (ya, yb) = (
            ya.max(rows.0).max(0),
            yb.min(rows.1).min(self.height as i64 - 1),
        );
        let w = self.width;
        let wf = w as f64;
        let mut range = (255u8, 0u8);
        let mut y0 = ya;
        while y0 <= yb {
            let y1 = yb.min(y0 + INNER_GROUP_ROWS - 1);
            let (la, ra) = runs.bounds(y0 as f64);
            let (lb, rb) = runs.bounds(y1 as f64);
            let l = if la > lb { la } else { lb };
            let r = if ra < rb { ra } else { rb };
            // ceil(l) and floor(r) clamped to the image's columns: from values clamped to
            // [0, w] and [-1, w - 1], so truncation (after a shift by one) rounds them.
            let l = if l > 0.0 { l } else { 0.0 };
            let l = if l < wf { l } else { wf };
            let r = if r > -1.0 { r } else { -1.0 };
            let r = if r < wf - 1.0 { r } else { wf - 1.0 };
            // SAFETY: both are finite and within [0, w].
            let (t, u) = unsafe {
                (
                    l.to_int_unchecked::<i64>(),
                    (r + 1.0).to_int_unchecked::<i64>(),
                )
            };
            let x0 = t + ((t as f64) < l) as i64;
            if x0 < u {
                let first = y0 as usize * w + x0 as usize;
                let (lo, hi) = self.rows_range(first, (y1 - y0 + 1) as usize, (u - x0) as usize);
                range = (range.0.min(lo), range.1.max(hi));
            }
            y0 = y1 + 1;
        }
        range
    }

    /// The code threshold: codes `>=` it pass with margin, the others fail with margin.
    pub(crate) fn pass_from(&self) -> u16 {
        self.pass_from
    }

    /// The surely opaque and surely transparent squares among squares `a..=b` of row `j`
    /// (`b - a < 64`), as bits `i - a`: a square is opaque when its four corner codes pass,
    /// transparent when all four fail, mixed otherwise (the square grid's classes, read from
    /// texel rows `j` and `j + 1`, columns `a..=b + 1`).
    pub(crate) fn square_row(
        &self,
        j: i64,
        (a, b): (i64, i64),
        buffers: &mut [Vec<u8>; 2],
    ) -> (u64, u64) {
        debug_assert!(a <= b && b - a < 64);
        let [top, bottom] = buffers;
        let n = (b - a + 1) as u32;
        let corners = u128::MAX >> (127 - n);
        let pt = pass_bits(self.span(j, (a, b + 1), top), self.pass_from);
        let pb = pass_bits(self.span(j + 1, (a, b + 1), bottom), self.pass_from);
        let (p, f) = (pt & pb, !pt & !pb & corners);
        let squares = u64::MAX >> (64 - n);
        (
            (p & (p >> 1)) as u64 & squares,
            (f & (f >> 1)) as u64 & squares,
        )
    }
}

/// The x-extents of a triangle's horizontal strips, as closed forms of its three edges, each
/// widened by a hair: a superset of [`Polygon::strip_extent`](super::polygon::Polygon)'s,
/// whatever the rounding of either, for proofs that hold on any superset of the squares a
/// walk visits. About 30 flops a strip.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StripExtents {
    /// Per edge: its lower and upper y, the x at each, and dx/dy (0 on a horizontal edge).
    edges: [(f64, f64, f64, f64, f64); 3],
    /// The widening: far above the rounding of an x on the edge (`1e-9` relative).
    slack: f64,
}

impl StripExtents {
    pub(crate) fn new(q: &[glam::DVec2; 3]) -> StripExtents {
        let edge = |a: glam::DVec2, b: glam::DVec2| {
            let (lo, hi) = if a.y <= b.y { (a, b) } else { (b, a) };
            let slope = if hi.y > lo.y {
                (hi.x - lo.x) / (hi.y - lo.y)
            } else {
                0.0
            };
            (lo.y, hi.y, lo.x, hi.x, slope)
        };
        let size = q.iter().fold(1.0f64, |m, p| m.max(p.x.abs()));
        StripExtents {
            edges: [edge(q[0], q[1]), edge(q[1], q[2]), edge(q[2], q[0])],
            slack: 1e-9 * size,
        }
    }

    /// The widening of [`extent`](Self::extent)'s ends.
    pub(crate) fn slack(&self) -> f64 {
        self.slack
    }

    /// The lowest and highest x of the triangle within `ya <= y <= yb`, widened; `None` where
    /// the strip misses it.
    #[inline]
    pub(crate) fn extent(&self, ya: f64, yb: f64) -> Option<(f64, f64)> {
        // Plain compares rather than `f64::min` (whose NaN rules cost a few instructions
        // each, on every row of every node walked): the corners are finite.
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(y0, y1, x0, x1, slope) in &self.edges {
            let s = if ya > y0 { ya } else { y0 };
            let t = if yb < y1 { yb } else { y1 };
            if s > t {
                continue;
            }
            let (xs, xt) = if y1 > y0 {
                (x0 + (s - y0) * slope, x0 + (t - y0) * slope)
            } else {
                (x0, x1)
            };
            let (a, b) = if xs < xt { (xs, xt) } else { (xt, xs) };
            lo = if a < lo { a } else { lo };
            hi = if b > hi { b } else { hi };
        }
        (lo <= hi).then_some((lo - self.slack, hi + self.slack))
    }
}

/// A triangle's x range at each height: the triangle as the intersection of its edges'
/// half-planes, each edge bounding x from the left or from the right at every y (its line's
/// x there), so the range is the greatest left bound to the least right one, each pulled in
/// by a hair (far above the rounding of a line's x). Horizontal edges bound only y, which
/// [`rows`](Self::rows) applies. Four multiply-adds a height.
#[derive(Clone, Copy, Debug)]
pub(crate) struct EdgeLines {
    /// The lines bounding x from the left and from the right: `(x at y = 0, dx/dy)`, the
    /// second a copy of the first where one edge bounds that side.
    left: [(f64, f64); 2],
    right: [(f64, f64); 2],
    /// The triangle's y range, pulled in by the hair.
    ys: (f64, f64),
    hair: f64,
}

impl EdgeLines {
    /// `None` for a degenerate (or non-finite) triangle.
    pub(crate) fn new(q: &[glam::DVec2; 3], hair: f64) -> Option<EdgeLines> {
        let orient = (q[1] - q[0]).perp_dot(q[2] - q[0]);
        if !(orient != 0.0 && orient.is_finite()) {
            return None;
        }
        // A triangle has at most two edges on each side.
        let (mut left, mut right) = ([(0.0, 0.0); 2], [(0.0, 0.0); 2]);
        let (mut lefts, mut rights) = (0, 0);
        for (a, b) in [(q[0], q[1]), (q[1], q[2]), (q[2], q[0])] {
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            if dy == 0.0 {
                continue;
            }
            let k = dx / dy;
            let line = (a.x - k * a.y, k);
            // Inside: orient·(dx·(y - a.y) - dy·(x - a.x)) >= 0, so x <= the line's x where
            // orient·dy > 0, x >= it where orient·dy < 0.
            let (side, count) = if (orient > 0.0) == (dy > 0.0) {
                (&mut right, &mut rights)
            } else {
                (&mut left, &mut lefts)
            };
            side[*count] = line;
            side[1] = line;
            *count += 1;
        }
        if lefts == 0 || rights == 0 {
            return None;
        }
        let (lo, hi) = q
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.y), hi.max(p.y))
            });
        Some(EdgeLines {
            left,
            right,
            ys: (lo + hair, hi - hair),
            hair,
        })
    }

    /// The rows of integer points the triangle can hold: `ceil(lowest y)..=floor(highest y)`,
    /// pulled in by the hair.
    pub(crate) fn rows(&self) -> (i64, i64) {
        (-floor_f64(-self.ys.0), floor_f64(self.ys.1))
    }

    /// The triangle's x range at height `y`, pulled in by the hair (empty when `l > r`).
    #[inline]
    pub(crate) fn bounds(&self, y: f64) -> (f64, f64) {
        let at = |(c, k): (f64, f64)| c + k * y;
        let (l0, l1) = (at(self.left[0]), at(self.left[1]));
        let (r0, r1) = (at(self.right[0]), at(self.right[1]));
        let l = if l0 > l1 { l0 } else { l1 };
        let r = if r0 < r1 { r0 } else { r1 };
        (l + self.hair, r - self.hair)
    }
}

/// The lowest and highest of `codes` (`(255, 0)` when empty), one by one: rows of fewer
/// than 8 codes, and targets other than x86-64.
#[inline]
fn range_of(codes: &[u8]) -> (u8, u8) {
    codes
        .iter()
        .fold((255u8, 0u8), |(lo, hi), &c| (lo.min(c), hi.max(c)))
}

/// The lowest and highest of the 16 bytes of `lo` and of `hi`: four halving shifts each.
#[cfg(target_arch = "x86_64")]
#[inline]
fn reduce(mut lo: std::arch::x86_64::__m128i, mut hi: std::arch::x86_64::__m128i) -> (u8, u8) {
    use std::arch::x86_64::{_mm_cvtsi128_si32, _mm_max_epu8, _mm_min_epu8, _mm_srli_si128};
    // SAFETY: SSE2 is enabled on every x86-64 target; register operations only.
    unsafe {
        lo = _mm_min_epu8(lo, _mm_srli_si128::<8>(lo));
        hi = _mm_max_epu8(hi, _mm_srli_si128::<8>(hi));
        lo = _mm_min_epu8(lo, _mm_srli_si128::<4>(lo));
        hi = _mm_max_epu8(hi, _mm_srli_si128::<4>(hi));
        lo = _mm_min_epu8(lo, _mm_srli_si128::<2>(lo));
        hi = _mm_max_epu8(hi, _mm_srli_si128::<2>(hi));
        lo = _mm_min_epu8(lo, _mm_srli_si128::<1>(lo));
        hi = _mm_max_epu8(hi, _mm_srli_si128::<1>(hi));
        (_mm_cvtsi128_si32(lo) as u8, _mm_cvtsi128_si32(hi) as u8)
    }
}

/// Bit `k` set where `codes[k] >= pass_from`, for at most 128 codes: on x86-64, 16 at a time
/// by one SSE2 compare (`c >= t` as `max(c, t) == c`) and `movemask`; the rest one by one.
#[inline]
fn pass_bits(codes: &[u8], pass_from: u16) -> u128 {
    debug_assert!(codes.len() <= 128);
    let mut bits = 0u128;
    let mut k = 0;
    #[cfg(target_arch = "x86_64")]
    if (1..=255).contains(&pass_from) {
        use std::arch::x86_64::{
            __m128i, _mm_cmpeq_epi8, _mm_loadl_epi64, _mm_loadu_si128, _mm_max_epu8,
            _mm_movemask_epi8, _mm_set1_epi8, _mm_unpacklo_epi64,
        };
        // SAFETY: SSE2 is enabled on every x86-64 target; each load reads `codes[k..k + 16]`,
        // or 8 bytes from `k` or from `len - 8`, inside the slice (unaligned loads allowed).
        unsafe {
            let t = _mm_set1_epi8(pass_from as u8 as i8);
            let passing = |v: __m128i| _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, t), v));
            while k + 16 <= codes.len() {
                let v = _mm_loadu_si128(codes.as_ptr().add(k) as *const __m128i);
                bits |= (passing(v) as u16 as u128) << k;
                k += 16;
            }
            let rest = codes.len() - k;
            if rest >= 8 {
                // 8 to 15 left: the first 8 and the last 8 (overlapping), their bits placed.
                let p = codes.as_ptr().add(k);
                let v = _mm_unpacklo_epi64(
                    _mm_loadl_epi64(p as *const __m128i),
                    _mm_loadl_epi64(p.add(rest - 8) as *const __m128i),
                );
                let m = passing(v) as u32;
                bits |= ((m & 0xff) as u128 | (((m >> 8) & 0xff) as u128) << (rest - 8)) << k;
                k = codes.len();
            }
        }
    }
    for (i, &c) in codes.iter().enumerate().skip(k) {
        bits |= ((c as u16 >= pass_from) as u128) << i;
    }
    bits
}

/// Folds the `n >= 8` codes from `p` into the running byte-wise minimum and maximum
/// `(lo, hi)`: 16 codes a load, the last load overlapping the one before; below 16, the first
/// 8 and the last 8.
///
/// # Safety
///
/// The `n` bytes from `p` must be readable.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn fold_run(
    p: *const u8,
    n: usize,
    (lo, hi): (std::arch::x86_64::__m128i, std::arch::x86_64::__m128i),
) -> (std::arch::x86_64::__m128i, std::arch::x86_64::__m128i) {
    use std::arch::x86_64::{
        __m128i, _mm_loadl_epi64, _mm_loadu_si128, _mm_max_epu8, _mm_min_epu8, _mm_unpacklo_epi64,
    };
    debug_assert!(n >= 8);
    // SAFETY: every 16-byte load reads at an offset at most `n - 16`, every 8-byte one at
    // most `n - 8` (the caller's `n` bytes; SSE2 is on every x86-64 CPU).
    unsafe {
        let (mut lo, mut hi) = (lo, hi);
        if n < 16 {
            let half = |k: usize| _mm_loadl_epi64(p.add(k) as *const __m128i);
            let v = _mm_unpacklo_epi64(half(0), half(n - 8));
            return (_mm_min_epu8(lo, v), _mm_max_epu8(hi, v));
        }
        let load = |k: usize| _mm_loadu_si128(p.add(k) as *const __m128i);
        let mut k = 0;
        while k + 16 <= n {
            let v = load(k);
            (lo, hi) = (_mm_min_epu8(lo, v), _mm_max_epu8(hi, v));
            k += 16;
        }
        if k < n {
            let v = load(n - 16);
            (lo, hi) = (_mm_min_epu8(lo, v), _mm_max_epu8(hi, v));
        }
        (lo, hi)
    }
}

/// [`range_of`] over several rows of `n` codes each, their vectors folded together and
/// reduced once.
#[inline]
fn block_range_of<'r>(rows: impl Iterator<Item = &'r [u8]>, n: usize) -> (u8, u8) {
    #[cfg(target_arch = "x86_64")]
    if n >= 8 {
        use std::arch::x86_64::{_mm_set1_epi8, _mm_setzero_si128};
        // SAFETY: SSE2 is enabled on every x86-64 target; every row has `n` codes.
        unsafe {
            let (mut lo, mut hi) = (_mm_set1_epi8(-1), _mm_setzero_si128());
            for row in rows {
                debug_assert_eq!(row.len(), n);
                (lo, hi) = fold_run(row.as_ptr(), n, (lo, hi));
            }
            return reduce(lo, hi);
        }
    }
    rows.fold((255, 0), |(lo, hi), row| {
        let (l, m) = range_of(row);
        (lo.min(l), hi.max(m))
    })
}

/// [`block_range_of`] over `rows` rows of `n >= 8` codes from `codes`, `stride` bytes apart,
/// by raw 16-byte loads (8-byte ones below 16 codes), four rows an iteration: the rows of
/// fewer than 32 codes (micro-triangles 8 to 31 texels across: a 1024² texture at level 6)
/// without a bounds check or an iterator per row.
///
/// # Safety
///
/// Every row's `n` bytes (`codes + k·stride ..`, `k < rows`) must lie within the allocation
/// at `codes`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "sse2")]
unsafe fn block_range_sse2(codes: *const u8, stride: usize, rows: usize, n: usize) -> (u8, u8) {
    use std::arch::x86_64::{
        __m128i, _mm_loadl_epi64, _mm_loadu_si128, _mm_max_epu8, _mm_min_epu8, _mm_set1_epi8,
        _mm_setzero_si128, _mm_unpacklo_epi64,
    };
    debug_assert!(n >= 8);
    let (mut lo, mut hi) = (_mm_set1_epi8(-1), _mm_setzero_si128());
    // SAFETY (every load below): it reads 16 bytes at an offset at most `n - 16` (or 8 at most
    // `n - 8`) of one of the `rows` rows, inside the allocation (the caller's promise).
    let load = |p: *const u8, at: usize| -> __m128i {
        unsafe {
            if n < 16 {
                let (a, b) = (p.add(at), p.add(n - 8));
                _mm_unpacklo_epi64(
                    _mm_loadl_epi64(a as *const __m128i),
                    _mm_loadl_epi64(b as *const __m128i),
                )
            } else {
                _mm_loadu_si128(p.add(at) as *const __m128i)
            }
        }
    };
    // A column of 16-code vectors at a time down the rows (the last ending at `n`).
    let mut k = 0;
    loop {
        let at = if k + 16 <= n { k } else { n.saturating_sub(16) };
        let mut p = codes;
        for _ in 0..rows / 4 {
            let (a, b) = (load(p, at), load(p.wrapping_add(stride), at));
            let (c, d) = (
                load(p.wrapping_add(2 * stride), at),
                load(p.wrapping_add(3 * stride), at),
            );
            lo = _mm_min_epu8(lo, _mm_min_epu8(_mm_min_epu8(a, b), _mm_min_epu8(c, d)));
            hi = _mm_max_epu8(hi, _mm_max_epu8(_mm_max_epu8(a, b), _mm_max_epu8(c, d)));
            p = p.wrapping_add(4 * stride);
        }
        for _ in 0..rows % 4 {
            let v = load(p, at);
            (lo, hi) = (_mm_min_epu8(lo, v), _mm_max_epu8(hi, v));
            p = p.wrapping_add(stride);
        }
        if k + 16 >= n {
            break;
        }
        k += 16;
    }
    reduce(lo, hi)
}

/// Whether this CPU has AVX2 (detected once, cached by the standard library).
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`block_range_of`] 32 codes at a time, for CPUs with AVX2, over `rows` rows of `n >= 32`
/// codes from `codes`, `stride` bytes apart (plain data: closures do not inline across the
/// target-feature boundary).
///
/// # Safety
///
/// The CPU must have AVX2, and every row's `n` bytes (`codes + k·stride ..`, `k < rows`) must
/// lie within the allocation at `codes`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn block_range_avx2(codes: *const u8, stride: usize, rows: usize, n: usize) -> (u8, u8) {
    use std::arch::x86_64::{
        __m256i, _mm_max_epu8, _mm_min_epu8, _mm256_castsi256_si128, _mm256_extracti128_si256,
        _mm256_loadu_si256, _mm256_max_epu8, _mm256_min_epu8, _mm256_set1_epi8,
        _mm256_setzero_si256,
    };
    debug_assert!(n >= 32);
    let (mut lo, mut hi) = (_mm256_set1_epi8(-1), _mm256_setzero_si256());
    // A column of 32-code vectors at a time, down the rows (the last column ends at `n`,
    // overlapping the one before it).
    // Four rows an iteration (the loop's own instructions were half of its cost), then the
    // rest one by one.
    let mut k = 0;
    loop {
        let at = if k + 32 <= n { k } else { n - 32 };
        let mut p = codes.wrapping_add(at);
        // SAFETY (every load below): it reads 32 bytes at an offset at most `n - 32` of one
        // of the `rows` rows, inside the allocation (the caller's promise).
        let load = |p: *const u8| unsafe { _mm256_loadu_si256(p as *const __m256i) };
        for _ in 0..rows / 4 {
            let (a, b) = (load(p), load(p.wrapping_add(stride)));
            let (c, d) = (
                load(p.wrapping_add(2 * stride)),
                load(p.wrapping_add(3 * stride)),
            );
            let (ab_lo, cd_lo) = (_mm256_min_epu8(a, b), _mm256_min_epu8(c, d));
            let (ab_hi, cd_hi) = (_mm256_max_epu8(a, b), _mm256_max_epu8(c, d));
            lo = _mm256_min_epu8(lo, _mm256_min_epu8(ab_lo, cd_lo));
            hi = _mm256_max_epu8(hi, _mm256_max_epu8(ab_hi, cd_hi));
            p = p.wrapping_add(4 * stride);
        }
        for _ in 0..rows % 4 {
            let v = load(p);
            (lo, hi) = (_mm256_min_epu8(lo, v), _mm256_max_epu8(hi, v));
            p = p.wrapping_add(stride);
        }
        if k + 32 >= n {
            break;
        }
        k += 32;
    }
    let lo = _mm_min_epu8(
        _mm256_castsi256_si128(lo),
        _mm256_extracti128_si256::<1>(lo),
    );
    let hi = _mm_max_epu8(
        _mm256_castsi256_si128(hi),
        _mm256_extracti128_si256::<1>(hi),
    );
    reduce(lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::SmallRng;
    use rand::{RngExt, SeedableRng};

    /// The vector reads against the plain ones, on every length they branch on: the pass bits
    /// of 0 to 128 codes (16 at a time, an 8-byte pair for 8 to 15 left, one by one below),
    /// and the range of blocks of 1 to 9 rows of 8 to 80 codes (the SSE2 kernel, and AVX2
    /// from 32 where the CPU has it) at four strides and start offsets, so that no load is
    /// aligned by luck.
    #[test]
    fn the_vector_reads_agree_with_the_plain_ones() {
        let mut rng = SmallRng::seed_from_u64(12);
        let codes: Vec<u8> = (0..4096)
            // Mostly mid codes, now and then an extreme: a code read past a row, or one
            // skipped, changes a block's range.
            .map(|_| match rng.random_range(0..100) {
                0 => 0,
                1 => 255,
                _ => rng.random_range(64..=192),
            })
            .collect();
        for n in 0..=128usize {
            for start in [0, 1, 7, 301] {
                let run = &codes[start..start + n];
                for pass_from in [0u16, 1, 77, 128, 200, 255, 256] {
                    let plain = run.iter().enumerate().fold(0u128, |b, (i, &c)| {
                        b | ((c as u16 >= pass_from) as u128) << i
                    });
                    assert_eq!(pass_bits(run, pass_from), plain, "n {n}, start {start}");
                }
            }
        }
        for n in 8..=80usize {
            for rows in 1..=9usize {
                for (stride, start) in [(n, 0), (97, 3), (128, 5), (333, 1)] {
                    let row = |k: usize| &codes[start + k * stride..][..n];
                    let plain = (0..rows).fold((255u8, 0u8), |(lo, hi), k| {
                        let (l, h) = range_of(row(k));
                        (lo.min(l), hi.max(h))
                    });
                    // SAFETY: every row lies inside `codes` (4096 bytes; at most
                    // 5 + 8·333 + 80), and SSE2 is on every x86-64 CPU.
                    #[cfg(target_arch = "x86_64")]
                    {
                        let p = codes[start..].as_ptr();
                        let sse2 = unsafe { block_range_sse2(p, stride, rows, n) };
                        assert_eq!(sse2, plain, "SSE2: n {n}, rows {rows}, stride {stride}");
                        if n >= 32 && has_avx2() {
                            let avx2 = unsafe { block_range_avx2(p, stride, rows, n) };
                            assert_eq!(avx2, plain, "AVX2: n {n}, rows {rows}, stride {stride}");
                        }
                    }
                    let iterated = block_range_of((0..rows).map(row), n);
                    assert_eq!(iterated, plain, "n {n}, rows {rows}, stride {stride}");
                }
            }
        }
    }

    /// [`CoarseCodes::inner_range`] reads no texel centre outside the triangle, the rows asked
    /// for or the image, and every centre whose column stays at least 10⁻⁶ texels inside the
    /// triangle over the rows around it that one group can span (so both ends of its group
    /// hold it), against a naive oracle of signed distances to the edges: each centre of a
    /// 40 × 40 image is probed alone (code 0 there, 255 elsewhere) on random triangles that
    /// stick out of the image, triangles with corners on texel centres and half-texels (edges
    /// through centres, horizontal and vertical edges on a row or a column of them), both
    /// windings, and degenerate ones.
    #[test]
    fn the_inner_range_reads_the_texel_centres_inside_the_triangle() {
        const N: i64 = 40;
        let mut rng = SmallRng::seed_from_u64(7);
        let mut codes = vec![255u8; (N * N) as usize];
        let point = |rng: &mut SmallRng| -> glam::DVec2 {
            match rng.random_range(0..3) {
                0 => glam::DVec2::new(rng.random_range(-6.0..46.0), rng.random_range(-6.0..46.0)),
                1 => glam::DVec2::new(
                    rng.random_range(-6..46) as f64,
                    rng.random_range(-6..46) as f64,
                ),
                _ => glam::DVec2::new(
                    rng.random_range(-12..92) as f64 / 2.0,
                    rng.random_range(-12..92) as f64 / 2.0,
                ),
            }
        };
        let (mut deep, mut outside) = (0, 0);
        for t in 0..300 {
            let mut q = [point(&mut rng), point(&mut rng), point(&mut rng)];
            match t % 10 {
                // An axis-aligned right triangle (a micro-triangle of a quad), on centres.
                0 => {
                    let (a, d) = (q[0].round(), rng.random_range(1..30) as f64);
                    q = [
                        a,
                        a + glam::DVec2::new(d, 0.0),
                        a + glam::DVec2::new(0.0, d),
                    ];
                }
                // Degenerate: three points on a line.
                1 => q[2] = q[0] + (q[1] - q[0]) * 0.5,
                _ => {}
            }
            let rows = if t % 3 == 0 {
                (i64::MIN / 4, i64::MAX / 4)
            } else {
                let a = rng.random_range(-8..48);
                (a, a + rng.random_range(0..20))
            };
            let orient = (q[1] - q[0]).perp_dot(q[2] - q[0]).signum();
            // The least signed distance of `p` to the three edges (positive inside).
            let depth = |p: glam::DVec2| {
                (0..3)
                    .map(|k| {
                        let (a, b) = (q[k], q[(k + 1) % 3]);
                        orient * (b - a).perp_dot(p - a) / (b - a).length()
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            let codes_of = |codes: &[u8]| -> (u8, u8) {
                CoarseCodes {
                    codes,
                    width: N as usize,
                    height: N as u32,
                    wrap_s: Wrap::ClampToEdge,
                    wrap_t: Wrap::ClampToEdge,
                    pass_from: 128,
                    avx2: has_avx2(),
                }
                .inner_range(&q, rows, 2e-7)
            };
            for y in 0..N {
                for x in 0..N {
                    codes[(y * N + x) as usize] = 0;
                    let (lo, _) = codes_of(&codes);
                    codes[(y * N + x) as usize] = 255;
                    let read = lo == 0;
                    let d = depth(glam::DVec2::new(x as f64, y as f64));
                    let on_rows = rows.0 <= y && y <= rows.1;
                    let span = (y - INNER_GROUP_ROWS + 1).max(rows.0).max(0)
                        ..=(y + INNER_GROUP_ROWS - 1).min(rows.1).min(N - 1);
                    let column_inside = span
                        .clone()
                        .all(|v| depth(glam::DVec2::new(x as f64, v as f64)) >= 1e-6);
                    if orient != 0.0 && on_rows && column_inside {
                        assert!(read, "centre ({x}, {y}) inside {q:?} (depth {d}) not read");
                        deep += 1;
                    }
                    if !on_rows || orient == 0.0 || d < 0.0 {
                        assert!(
                            !read,
                            "centre ({x}, {y}) outside {q:?} or rows {rows:?} read"
                        );
                        outside += 1;
                    }
                }
            }
        }
        // The probes met both cases many times.
        assert!(
            deep > 3_000 && outside > 100_000,
            "{deep} inside, {outside} outside"
        );
    }
}
