//! The texels' 8-bit codes read as pass bits, for coarse levels: what the square grid
//! answers, without building it.
//!
//! At coarse levels a micro-triangle covers dozens of texel squares and more (a 1024²
//! texture at levels 4 to 7: legs of 64, 32, 16 and 8 texels), the bake has few
//! micro-triangles, and the grid's preparation (one pass over every texel, its tiles, its
//! pyramid) costs more than the whole classification. But when every code surely passes or
//! surely fails the alpha test ([`CodeThresholds`] with no code near the cutoff), a square's
//! class is its four corner codes against one threshold, so a block of squares is decided by
//! whether some texel under it passes and some fails: one bit a texel ([`PassBits`]), folded
//! by `or` and `and` over only the texels the micro-triangle covers. [`CoarseCodes`] reads
//! those blocks, wrapped as the sampler wraps; `TriangleBaker::classify_coarse` walks a
//! micro-triangle a band of rows at a time with them.
//!
//! ## Cost
//!
//! At the baker's construction, the threshold (256 codes × 4 class evaluations,
//! [`CoarseTexture`]); at the first coarse bake, the pass bits (one pass over the texels,
//! 19–20 µs for a 1024² texture on this project's AMD EPYC), kept with the square grid for
//! every later bake. A block of `r` texel rows of `n` codes inside the image reads `r` words for
//! each column of 64-texel words it meets (see [`PassBits`]); rows outside it are wrapped one
//! by one, columns outside it read one code a row (at the texture's border, a column). A row of
//! `n ≤ 64` squares' exact classes costs two SSE2 compares per 16 corner codes. Every block
//! lies under the micro-triangle (or node) it is read for, so a bake reads each texel's bit
//! under its triangle about once per level of the walk that tries it.
//!
//! Before the pass bits, the blocks were the lowest and highest code of the codes themselves
//! (AVX2 minimum and maximum, nothing to build). At level 4 of `bench bake --peer`'s quad, on
//! the circle, the bake then missed L1 54 K times, against 21 K with the bits (16 K of them the
//! build's one pass). The bench command put it at 0.49–0.72× meshoptimizer's speed there
//! before and at 0.91–1.00× with the bits, build included; on the blobs, whose walk reads few
//! codes, at 0.88–0.94× before and 0.84–0.88× with them (`docs/bake-peer.md`).

use super::grid::{AlphaMargin, CodeThresholds, SquareClass};
use crate::micromap::alpha::{AlphaTexture, Filter, Texels, Wrap, floor_to_int_f64 as floor_f64};

/// An 8-bit alpha texture whose every code surely passes or surely fails the alpha test
/// (bilinear filtering, values that follow their codes, no code within the margin of the
/// cutoff, at every spread a square can have): what [`CoarseCodes`] reads, before its
/// [`PassBits`] are built.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CoarseTexture<'t> {
    codes: &'t [u8],
    width: usize,
    height: u32,
    wrap_s: Wrap,
    wrap_t: Wrap,
    /// Codes `>= pass_from` pass with margin; every other code fails with margin.
    pass_from: u16,
}

/// A [`CoarseTexture`] with its pass bits: what the coarse walk reads.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CoarseCodes<'t> {
    texture: CoarseTexture<'t>,
    bits: &'t PassBits,
}

/// One bit a texel, set where its code passes, for the blocks the coarse walk reads: the
/// texture's one per-texture preparation at coarse levels, built in one pass over the codes
/// and kept with the square grid ([`GridCache`](super::GridCache)), so that later triangles,
/// levels and rebakes read it again for nothing.
///
/// ## Layout
///
/// The texels of each row in words of 64 (bit `k` of word `c` is column `64·c + k`; the last
/// word's bits past the width are 0), stored by columns of words: word `(c, y)` at
/// `c · stride + y`, so that a block's rows within one column of words are consecutive words.
/// `stride` is the height plus [`COLUMN_PAD`] zero words: at a stride of a multiple of 4 KiB
/// (1024 rows) the build's stores to the columns of one row fell in one cache set, and the
/// build took 52 µs instead of 21 on a 1024² texture.
///
/// ## Cost
///
/// Build: one bit a texel (an eighth of the codes' bytes), so a 1024² texture takes 128 KiB
/// and one streaming pass (about 9 instructions a word with AVX2, a saturating add or
/// subtract per 32 codes and their sign masks, see `pass_words_avx2`; `pass_bits`' SSE2
/// elsewhere): 19–20 µs on this project's AMD EPYC (21–22 µs with a compare of two
/// instructions, about 13 a word), next to 17 µs for a plain minimum and maximum over the
/// same megabyte: the pass is bound by reading the megabyte more than by its instructions.
/// A block of `r` rows and `n` columns reads `r` words per column of words it meets (`⌈n/64⌉`
/// or one more), folded by SSE2 `or` and `and` four words a step: an eighth of the bytes of
/// the codes (see the module's cost).
#[derive(Clone, Debug)]
pub(crate) struct PassBits {
    words: Vec<u64>,
    /// Words from one column of words to the next.
    stride: usize,
    /// Columns of words.
    columns: usize,
    /// Whether the CPU has AVX2 (for [`fold_words_avx2`]), detected once at the build.
    avx2: bool,
}

/// The zero words after each column of words of [`PassBits`] (see its layout).
const COLUMN_PAD: usize = 8;

impl PassBits {
    /// The pass bits of `codes` (`height` rows of `width`): bit set where a code is
    /// `>= pass_from`.
    pub(crate) fn new(codes: &[u8], width: usize, height: usize, pass_from: u16) -> PassBits {
        assert_eq!(
            codes.len(),
            width * height,
            "a {width} × {height} texture's codes"
        );
        let columns = width.div_ceil(64);
        let stride = height + COLUMN_PAD;
        let mut words: Vec<u64> = Vec::with_capacity(columns * stride);
        let out = &mut words.spare_capacity_mut()[..columns * stride];
        // Whole words by AVX2 where the CPU has it (the compare wants a byte threshold).
        let vector_words = if has_avx2() && (1..=255).contains(&pass_from) {
            width / 64
        } else {
            0
        };
        #[cfg(target_arch = "x86_64")]
        if vector_words > 0 {
            // SAFETY: the CPU has AVX2; each of the `height` rows holds `64 · vector_words`
            // codes, and every word written, `(c, y)` for `c < vector_words`, lies in `out`.
            unsafe { pass_words_avx2(codes, width, height, vector_words, pass_from as u8, out) };
        }
        if vector_words < columns {
            for (y, row) in codes.chunks_exact(width.max(1)).enumerate().take(height) {
                for c in vector_words..columns {
                    let n = (width - 64 * c).min(64);
                    out[c * stride + y].write(pass_bits(&row[64 * c..][..n], pass_from) as u64);
                }
            }
        }
        for c in 0..columns {
            for pad in &mut out[c * stride + height..][..COLUMN_PAD] {
                pad.write(0);
            }
        }
        // SAFETY: every one of the `columns · stride` words was written above: each row's
        // word of each column, then each column's padding.
        unsafe { words.set_len(columns * stride) };
        PassBits {
            words,
            stride,
            columns,
            avx2: has_avx2(),
        }
    }

    /// `(some passes, some fails)` among the texels of rows `y0..y0 + rows`, columns
    /// `x0..x0 + n`, all inside the texture (`rows, n >= 1`; a panic outside it). Per column
    /// of words it meets, its `rows` words folded by `or` and `and`, then masked to the
    /// block's columns.
    #[inline]
    pub(crate) fn block(&self, y0: usize, rows: usize, x0: usize, n: usize) -> (bool, bool) {
        debug_assert!(rows >= 1 && n >= 1);
        let x1 = x0 + n - 1;
        let (c0, c1) = (x0 / 64, x1 / 64);
        assert!(c1 < self.columns && y0 + rows <= self.stride - COLUMN_PAD);
        let (mut passes, mut fails) = (false, false);
        for c in c0..=c1 {
            let lo = if c == c0 { x0 % 64 } else { 0 };
            let hi = if c == c1 { x1 % 64 } else { 63 };
            let mask = (u64::MAX >> (63 - hi)) & (u64::MAX << lo);
            let words = &self.words[c * self.stride + y0..][..rows];
            let (any, all) = if self.avx2 && rows >= 8 {
                // SAFETY: the CPU has AVX2 (detected at the build) and `words` holds 8 or more.
                unsafe { fold_words_avx2(words) }
            } else {
                fold_words(words)
            };
            passes |= any & mask != 0;
            fails |= all & mask != mask;
        }
        (passes, fails)
    }
}

/// The `or` and the `and` of `words`: by SSE2 on x86-64, four words a step (two lanes of
/// two), the last step ending at the slice's end and overlapping the one before it where the
/// length is not a multiple of 4 (`or` and `and` do not mind a word twice), so no word is
/// left to a loop of its own; else one by one. The compiler's own loop took 5 to 6
/// instructions a word, and a remainder loop after the steps about 10 a block's column.
#[inline]
fn fold_words(words: &[u64]) -> (u64, u64) {
    #[cfg(target_arch = "x86_64")]
    if words.len() >= 4 {
        use std::arch::x86_64::{
            __m128i, _mm_and_si128, _mm_cvtsi128_si64, _mm_loadu_si128, _mm_or_si128,
            _mm_set1_epi8, _mm_setzero_si128, _mm_unpackhi_epi64,
        };
        let n = words.len();
        // SAFETY: SSE2 is enabled on every x86-64 target; each step reads words `s..s + 4`
        // of the slice with `s + 4 <= n` (the steps at `4q` for `4q + 4 < n`, which reach
        // `n - 4`, then the last one at `n - 4`), unaligned loads allowed.
        return unsafe {
            let p = words.as_ptr();
            let (mut any, mut all) = ([_mm_setzero_si128(); 2], [_mm_set1_epi8(-1); 2]);
            let mut step = |s: usize| {
                for k in 0..2 {
                    let v = _mm_loadu_si128(p.add(s + 2 * k) as *const __m128i);
                    any[k] = _mm_or_si128(any[k], v);
                    all[k] = _mm_and_si128(all[k], v);
                }
            };
            for q in 0..(n - 1) / 4 {
                step(4 * q);
            }
            step(n - 4);
            let (any, all) = (_mm_or_si128(any[0], any[1]), _mm_and_si128(all[0], all[1]));
            let fold = |v: __m128i| {
                (
                    _mm_cvtsi128_si64(v) as u64,
                    _mm_cvtsi128_si64(_mm_unpackhi_epi64(v, v)) as u64,
                )
            };
            let ((a0, a1), (b0, b1)) = (fold(any), fold(all));
            (a0 | a1, b0 & b1)
        };
    }
    words
        .iter()
        .fold((0, u64::MAX), |(any, all), &w| (any | w, all & w))
}

/// [`fold_words`] by AVX2, for blocks of 8 or more rows: eight words a step (two lanes of
/// four), the last step ending at the slice's end and overlapping the one before, over raw
/// pointers (the SSE2 loop's range counter took as many instructions as its loads). About 9
/// instructions a step: a word and a bit where SSE2 took 2¼; out of line (the rest of the
/// crate is built without AVX2), so a call and the lanes' reduction a block's column. A
/// level-4 bake of `bench bake --peer`'s quad took 0.77 / 0.84 M instructions (circle / blobs,
/// preparation included) with it instead of 0.83 / 0.85 M.
///
/// # Safety
///
/// The CPU must have AVX2, and `words` must hold at least 8 words.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fold_words_avx2(words: &[u64]) -> (u64, u64) {
    use std::arch::x86_64::{
        __m256i, _mm_and_si128, _mm_cvtsi128_si64, _mm_or_si128, _mm_unpackhi_epi64,
        _mm256_and_si256, _mm256_castsi256_si128, _mm256_extracti128_si256, _mm256_loadu_si256,
        _mm256_or_si256, _mm256_set1_epi8, _mm256_setzero_si256,
    };
    let n = words.len();
    debug_assert!(n >= 8);
    // SAFETY: every step reads words `s..s + 8` with `s + 8 <= n`: those at `8q` below
    // `n - 8`, then the last at `n - 8`; unaligned loads allowed.
    unsafe {
        let p = words.as_ptr();
        let last = p.add(n - 8);
        let (mut any0, mut any1) = (_mm256_setzero_si256(), _mm256_setzero_si256());
        let (mut all0, mut all1) = (_mm256_set1_epi8(-1), _mm256_set1_epi8(-1));
        let mut step = |at: *const u64| {
            let a = _mm256_loadu_si256(at as *const __m256i);
            let b = _mm256_loadu_si256(at.add(4) as *const __m256i);
            any0 = _mm256_or_si256(any0, a);
            any1 = _mm256_or_si256(any1, b);
            all0 = _mm256_and_si256(all0, a);
            all1 = _mm256_and_si256(all1, b);
        };
        let mut s = p;
        while s < last {
            step(s);
            s = s.add(8);
        }
        step(last);
        let (any, all) = (_mm256_or_si256(any0, any1), _mm256_and_si256(all0, all1));
        let any = _mm_or_si128(
            _mm256_castsi256_si128(any),
            _mm256_extracti128_si256::<1>(any),
        );
        let all = _mm_and_si128(
            _mm256_castsi256_si128(all),
            _mm256_extracti128_si256::<1>(all),
        );
        let any = _mm_or_si128(any, _mm_unpackhi_epi64(any, any));
        let all = _mm_and_si128(all, _mm_unpackhi_epi64(all, all));
        (_mm_cvtsi128_si64(any) as u64, _mm_cvtsi128_si64(all) as u64)
    }
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn fold_words_avx2(words: &[u64]) -> (u64, u64) {
    fold_words(words)
}

impl PassBits {
    /// The pass bits of texels `x, x + 1` of rows `y` and `y + 1` (all inside the texture; a
    /// panic outside it) as one nibble: bit 0 for `(x, y)`, 1 for `(x + 1, y)`, 2 and 3 for
    /// row `y + 1`'s, so that the square is opaque where it is `0b1111` and transparent where
    /// it is 0. The two rows' words are neighbours in their column of words: two scalar reads,
    /// and two more where `x` ends its word.
    #[inline(always)]
    pub(crate) fn square_nibble(&self, y: usize, x: usize) -> u64 {
        let (c, k) = (x / 64, x % 64);
        let at = c * self.stride + y;
        let (top, bottom) = (self.words[at], self.words[at + 1]);
        if k < 63 {
            return (top >> k) & 3 | ((bottom >> k) & 3) << 2;
        }
        let next = at + self.stride;
        let (next_top, next_bottom) = (self.words[next], self.words[next + 1]);
        top >> 63 | (next_top & 1) << 1 | (bottom >> 63) << 2 | (next_bottom & 1) << 3
    }

    /// The pass bits of texels `x0..x0 + n` of row `y` (`n <= 65`, all inside the texture; a
    /// panic outside it), bit `k` for column `x0 + k`: the two words the run can meet, shifted
    /// into place. Two word reads, in one column of words or two.
    #[inline]
    pub(crate) fn run(&self, y: usize, x0: usize, n: usize) -> u128 {
        debug_assert!((1..=65).contains(&n) && y + COLUMN_PAD < self.stride);
        let (c, k) = (x0 / 64, x0 % 64);
        let low = self.words[c * self.stride + y] as u128;
        // A run of up to 65 bits from bit `k <= 63` ends by bit 127: the next word at most.
        let high = match self.words.get((c + 1) * self.stride + y) {
            Some(&w) if k + n > 64 => w as u128,
            _ => 0,
        };
        ((high << 64 | low) >> k) & (u128::MAX >> (128 - n))
    }
}

/// The pass bits of the first `words` 64-code words of each of the `height` rows of
/// `codes` (`width` a row; code `>= t`), word `(c, y)` written to `out[c · stride + y]` with
/// `stride = height + COLUMN_PAD`. A code passes where one saturating byte add or subtract
/// sets its sign bit (`t <= 128`: `code + (128 - t)`, else `code - (t - 128)`): one
/// instruction a 32 codes, their sign bits the mask, about 9 instructions a word in all.
///
/// # Safety
///
/// The CPU must have AVX2, `codes` must hold `width · height` codes with `64 · words <=
/// width`, and `out` at least `(words - 1) · stride + height` words.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn pass_words_avx2(
    codes: &[u8],
    width: usize,
    height: usize,
    words: usize,
    t: u8,
    out: &mut [std::mem::MaybeUninit<u64>],
) {
    use std::arch::x86_64::{
        __m256i, _mm256_adds_epu8, _mm256_loadu_si256, _mm256_movemask_epi8, _mm256_set1_epi8,
        _mm256_subs_epu8,
    };
    let stride = height + COLUMN_PAD;
    debug_assert!(codes.len() >= width * height && 64 * words <= width);
    debug_assert!(words == 0 || out.len() >= (words - 1) * stride + height);
    // One loop for either sign of the shift, the add or subtract chosen once.
    macro_rules! rows {
        ($shift:expr) => {
            for y in 0..height {
                let row = codes.as_ptr().add(y * width);
                let mut at = out.as_mut_ptr().add(y);
                for c in 0..words {
                    // SAFETY: both loads read inside row `y`'s first `64 · words` codes, and
                    // the word written lies in `out` (the caller's promises).
                    let a = _mm256_loadu_si256(row.add(64 * c) as *const __m256i);
                    let b = _mm256_loadu_si256(row.add(64 * c + 32) as *const __m256i);
                    let low = _mm256_movemask_epi8($shift(a)) as u32 as u64;
                    let high = _mm256_movemask_epi8($shift(b)) as u32 as u64;
                    (*at).write(low | high << 32);
                    at = at.add(stride);
                }
            }
        };
    }
    // SAFETY: every read and write stays inside `codes` and `out` (see `rows`).
    unsafe {
        if t <= 128 {
            let k = _mm256_set1_epi8((128 - t) as i8);
            rows!(|v| _mm256_adds_epu8(v, k));
        } else {
            let k = _mm256_set1_epi8((t - 128) as i8);
            rows!(|v| _mm256_subs_epu8(v, k));
        }
    }
}

/// The rows of texel centres that [`CoarseCodes::inner_range`] reads as one rectangle.
const INNER_GROUP_ROWS: i64 = 8;

impl<'t> CoarseTexture<'t> {
    /// `texture` read as codes against `cutoff ± margin`, when it qualifies (see the type);
    /// `None` otherwise (then only the square grid classifies it). 256 codes × 4 class
    /// evaluations.
    pub(crate) fn new(
        texture: &AlphaTexture<'t>,
        cutoff: f64,
        margin: AlphaMargin,
    ) -> Option<CoarseTexture<'t>> {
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
        (th.opaque_from == th.transparent_below).then_some(CoarseTexture {
            codes,
            width: texture.width as usize,
            height: texture.height,
            wrap_s: texture.wrap_s,
            wrap_t: texture.wrap_t,
            pass_from: th.opaque_from,
        })
    }

    /// The texture's period in squares `(along x, along y)` when both axes repeat (or
    /// mirror-repeat), as the square grid has it.
    pub(crate) fn period(&self) -> Option<(f64, f64)> {
        let px = self.wrap_s.period(self.width as u32)?;
        let py = self.wrap_t.period(self.height)?;
        Some((px as f64, py as f64))
    }

    /// Its [`PassBits`], built: one pass over the codes.
    pub(crate) fn pass_bits(&self) -> PassBits {
        PassBits::new(self.codes, self.width, self.height as usize, self.pass_from)
    }
}

impl<'t> CoarseCodes<'t> {
    /// `texture` read with `bits`, which must be its [`pass_bits`](CoarseTexture::pass_bits).
    pub(crate) fn new(texture: CoarseTexture<'t>, bits: &'t PassBits) -> CoarseCodes<'t> {
        CoarseCodes { texture, bits }
    }

    /// The codes of texel row `y`, columns `x0..=x1` (both wrapped as the sampler wraps): a
    /// slice of the image where the columns lie inside it, else gathered into `buffer`.
    #[inline]
    fn span<'b>(&'b self, y: i64, (x0, x1): (i64, i64), buffer: &'b mut Vec<u8>) -> &'b [u8] {
        let w = self.texture.width;
        let row = &self.texture.codes
            [self.texture.wrap_t.texel(y, self.texture.height) as usize * w..][..w];
        if x0 >= 0 && x1 < w as i64 && x0 <= x1 {
            return &row[x0 as usize..=x1 as usize];
        }
        // Outside the image one by one (at the texture's border, a column or two), the part
        // inside copied.
        buffer.clear();
        let wrapped = |x: i64| row[self.texture.wrap_s.texel(x, w as u32) as usize];
        let (a, b) = (x0.max(0), x1.min(w as i64 - 1));
        buffer.extend((x0..=x1.min(a - 1)).map(wrapped));
        if a <= b {
            buffer.extend_from_slice(&row[a as usize..=b as usize]);
        }
        buffer.extend((x0.max(b + 1).max(a)..=x1).map(wrapped));
        buffer
    }

    /// `(some passes, some fails)` among the codes of texel rows `y0..=y1`, columns
    /// `x0..=x1` (wrapped): the part inside the image as one [`PassBits::block`], rows
    /// outside it (at the texture's border, a row or two) one by one, columns outside it a
    /// code at a time.
    pub(crate) fn block_range(&self, (y0, y1): (i64, i64), (x0, x1): (i64, i64)) -> (bool, bool) {
        let t = &self.texture;
        let (w, h) = (t.width as i64, t.height as i64);
        if 0 <= x0 && x0 <= x1 && x1 < w && 0 <= y0 && y0 <= y1 && y1 < h {
            // Inside the image (most blocks): one block of bits.
            return self.bits.block(
                y0 as usize,
                (y1 - y0 + 1) as usize,
                x0 as usize,
                (x1 - x0 + 1) as usize,
            );
        }
        let row = |y: i64| t.wrap_t.texel(y, t.height) as usize;
        let (a, b) = (x0.max(0), x1.min(w - 1));
        let mut range = (false, false);
        let mut add = |(p, f): (bool, bool)| range = (range.0 | p, range.1 | f);
        if a <= b {
            let (i0, i1) = (y0.max(0), y1.min(h - 1));
            if i0 <= i1 {
                add(self.bits.block(
                    i0 as usize,
                    (i1 - i0 + 1) as usize,
                    a as usize,
                    (b - a + 1) as usize,
                ));
            }
            for y in (y0..=y1.min(i0 - 1)).chain((i1 + 1).max(y0)..=y1) {
                add(self.bits.block(row(y), 1, a as usize, (b - a + 1) as usize));
            }
        }
        if x0 < a || x1 > b {
            // The columns outside the image (at most two periods of them: more repeat them)
            // whose wrapped column is not among those inside (under clamp-to-edge, none).
            let most = 2 * w;
            let left = x0..x1.min(-1).min(x0 + most - 1) + 1;
            let right = (x1 - most + 1).max(x0).max(w)..x1 + 1;
            for x in left.chain(right) {
                let c = t.wrap_s.texel(x, w as u32) as i64;
                if a <= c && c <= b {
                    continue;
                }
                for y in y0..=y1 {
                    let passes = t.codes[row(y) * t.width + c as usize] as u16 >= t.pass_from;
                    add((passes, !passes));
                }
            }
        }
        range
    }

    /// The classes of the squares that hold `points` (texel space; `N <= 8`,
    /// [`PointClasses`]), when every point lies in a square inside the image
    /// (`[0, width - 1) × [0, height - 1)`); `None` otherwise (NaN included). There a
    /// point's floor is its truncation ([`truncate`]), and its square's four pass bits are
    /// one nibble ([`PassBits::square_nibble`]): about 47 instructions a point on the quad's
    /// blobs at level 4, the call included. Out of line and unrolled by `N`: inlined into
    /// the walk, its values lived on the stack and a point took about 65; over a slice,
    /// about 60. The squares themselves are not returned (the caller floors the few mixed
    /// ones' points again), so the class bits come back in a register: with the squares
    /// returned through memory and each square's two words read as one 16-byte pair, a
    /// point took about 58.
    #[inline(never)]
    pub(crate) fn inside_classes<const N: usize>(
        &self,
        points: &[glam::DVec2; N],
    ) -> Option<PointClasses> {
        let (w, h) = (
            self.texture.width as f64 - 1.0,
            self.texture.height as f64 - 1.0,
        );
        let inside = |p: &glam::DVec2| (p.x >= 0.0) & (p.y >= 0.0) & (p.x < w) & (p.y < h);
        if N > 8 || !points.iter().fold(true, |all, p| all & inside(p)) {
            return None;
        }
        let (mut opaque, mut transparent) = (0u8, 0u8);
        for (k, p) in points.iter().enumerate() {
            let corners = self
                .bits
                .square_nibble(truncate(p.y) as usize, truncate(p.x) as usize);
            opaque |= ((corners == 0b1111) as u8) << k;
            transparent |= ((corners == 0) as u8) << k;
        }
        Some(PointClasses {
            opaque,
            transparent,
        })
    }

    /// Square `(i, j)`'s class (the square grid's, for these codes): opaque where its four
    /// corner codes (texels `i..=i + 1` by `j..=j + 1`, wrapped) pass, transparent where all
    /// four fail, mixed otherwise. Inside the image, two runs of two pass bits
    /// ([`PassBits::run`]: an eighth of the codes' bytes, so the samples' and corners' squares
    /// come from a smaller block of memory); past its edges, the four codes wrapped, their
    /// least and greatest against the threshold.
    #[inline(always)]
    pub(crate) fn square_class(&self, i: i64, j: i64) -> SquareClass {
        let w = self.texture.width;
        if (i as u64) < (w - 1) as u64 && (j as u64) < (self.texture.height - 1) as u64 {
            // Inside the image: two bits of each of two rows of the pass bits.
            let (x, y) = (i as usize, j as usize);
            let corners = self.bits.square_nibble(y, x);
            return if corners == 0b1111 {
                SquareClass::Opaque
            } else if corners == 0 {
                SquareClass::Transparent
            } else {
                SquareClass::Mixed
            };
        }
        let [a, b, c, d] = {
            let (x1, y1) = (i.saturating_add(1), j.saturating_add(1));
            [(i, j), (x1, j), (i, y1), (x1, y1)].map(|(x, y)| {
                let x = self.texture.wrap_s.texel(x, w as u32) as usize;
                self.texture.codes
                    [self.texture.wrap_t.texel(y, self.texture.height) as usize * w + x]
            })
        };
        let (lo, hi) = (a.min(b).min(c.min(d)), a.max(b).max(c.max(d)));
        if lo as u16 >= self.texture.pass_from {
            SquareClass::Opaque
        } else if (hi as u16) < self.texture.pass_from {
            SquareClass::Transparent
        } else {
            SquareClass::Mixed
        }
    }

    /// `(some passes, some fails)` among the texel centres (integer points of texel space)
    /// inside triangle `q` shrunk by `hair`, on texel rows `rows` inside the image, `(false,
    /// false)` when there are none. The rows are taken [`INNER_GROUP_ROWS`] at a time, each
    /// group as the rectangle of centres between the triangle's left and right edges at both
    /// its end rows ([`EdgeLines`]; a triangle's left edge is convex in y and its right edge
    /// concave, so that range lies inside the triangle on every row between), one block of
    /// pass bits each ([`PassBits::block`]): the centres near the slanted edges are left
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
    ) -> (bool, bool) {
        let Some(runs) = EdgeLines::new(q, hair) else {
            return (false, false);
        };
        let (ya, yb) = runs.rows();
        let (ya, yb) = (
            ya.max(rows.0).max(0),
            yb.min(rows.1).min(self.texture.height as i64 - 1),
        );
        let wf = self.texture.width as f64;
        let mut range = (false, false);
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
                let (p, f) = self.bits.block(
                    y0 as usize,
                    (y1 - y0 + 1) as usize,
                    x0 as usize,
                    (u - x0) as usize,
                );
                range = (range.0 | p, range.1 | f);
            }
            y0 = y1 + 1;
        }
        range
    }

    /// The surely opaque and surely transparent squares among squares `a..=b` of row `j`
    /// (`b - a < 64`), as bits `i - a`: a square is opaque when its four corner codes pass,
    /// transparent when all four fail, mixed otherwise (the square grid's classes, read from
    /// texel rows `j` and `j + 1`, columns `a..=b + 1`: inside the image as two runs of pass
    /// bits, [`PassBits::run`], else from the codes wrapped).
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
        let t = &self.texture;
        let (pt, pb) = if a >= 0 && b + 1 < t.width as i64 && j >= 0 && j + 1 < t.height as i64 {
            // Inside the image: the two rows' runs of pass bits.
            let (x, y, m) = (a as usize, j as usize, n as usize + 1);
            (self.bits.run(y, x, m), self.bits.run(y + 1, x, m))
        } else {
            (
                pass_bits(self.span(j, (a, b + 1), top), t.pass_from),
                pass_bits(self.span(j + 1, (a, b + 1), bottom), t.pass_from),
            )
        };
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

/// The classes of the squares of up to 8 points ([`CoarseCodes::inside_classes`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct PointClasses {
    /// Bit `k`: point `k`'s square is opaque.
    pub(crate) opaque: u8,
    /// Bit `k`: point `k`'s square is transparent (neither bit: mixed).
    pub(crate) transparent: u8,
}

/// `x` truncated toward zero, for `x` in `[0, 2^31)` (where it is its floor): one
/// truncating conversion on x86-64 (`floor_to_int_f64` takes about 11 instructions: Rust's
/// saturating cast, then the correction below zero). Outside the i32 range, i32::MIN.
#[inline(always)]
fn truncate(x: f64) -> i64 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_cvttsd_si32, _mm_set_sd};
        // SAFETY: SSE2 is enabled on every x86-64 target.
        unsafe { _mm_cvttsd_si32(_mm_set_sd(x)) as i64 }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        x as i32 as i64
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::SmallRng;
    use rand::{RngExt, SeedableRng};

    /// The vector reads against the plain ones, on every length they branch on: the pass bits
    /// of 0 to 128 codes (16 at a time, an 8-byte pair for 8 to 15 left, one by one below).
    #[test]
    fn the_pass_bits_of_a_run_are_its_codes_against_the_threshold() {
        let mut rng = SmallRng::seed_from_u64(12);
        let codes: Vec<u8> = (0..4096).map(|_| rng.random()).collect();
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
    }

    /// [`PassBits`] against a naive oracle (every code of the block, and of a run of up to 65
    /// of its first row, against the threshold):
    /// textures whose widths are below, at and past multiples of 64 (the AVX2 build's whole
    /// words, `pass_bits`' last word), up to 1024 × 1024 (whose columns of words the padding
    /// keeps off a 4 KiB stride), at thresholds inside and past the ends of the codes (0 and
    /// 256 take `pass_bits` throughout); blocks of 1 to 70 rows and 1 to
    /// 200 columns anywhere inside, on word edges and across two and three columns of words.
    /// Codes are mostly passing with a few failing ones (and the other way round), so that a
    /// code read from the wrong row or column, or a mask one bit off, changes an answer.
    #[test]
    fn a_block_of_pass_bits_tells_what_its_codes_tell() {
        let mut rng = SmallRng::seed_from_u64(21);
        for (width, height) in [(1, 1), (63, 5), (64, 64), (65, 3), (200, 90), (1024, 1024)] {
            for (pass_from, rare) in [
                (128u16, 0.02),
                (128, 0.98),
                (1, 0.01),
                (255, 0.5),
                (0, 0.5),
                (256, 0.5),
            ] {
                let codes: Vec<u8> = (0..width * height)
                    .map(|_| match rng.random_bool(rare) {
                        true => rng.random_range(0..=127),
                        false => rng.random_range(128..=255),
                    })
                    .collect();
                let bits = PassBits::new(&codes, width, height, pass_from);
                // Every square of three rows (across every word edge): the two bits of each
                // of its two rows.
                for y in [0, height / 2, height.saturating_sub(2)] {
                    for x in 0..width.saturating_sub(1) {
                        if y + 1 >= height {
                            continue;
                        }
                        let pair = |y: usize| {
                            let c = &codes[y * width + x..][..2];
                            (c[0] as u16 >= pass_from) as u64
                                | ((c[1] as u16 >= pass_from) as u64) << 1
                        };
                        assert_eq!(
                            bits.square_nibble(y, x),
                            pair(y) | pair(y + 1) << 2,
                            "square ({x}, {y})"
                        );
                    }
                }
                for _ in 0..300 {
                    let x0 = rng.random_range(0..width);
                    let y0 = rng.random_range(0..height);
                    let n = match rng.random_range(0..3) {
                        0 => rng.random_range(1..=(width - x0).min(200)),
                        // To the next word edge or the image's, or just past a word edge.
                        1 => ((x0 / 64 + 1) * 64).min(width) - x0,
                        _ => ((x0 / 64 + 1) * 64 + 1).min(width) - x0,
                    };
                    let rows = rng.random_range(1..=(height - y0).min(70));
                    let (mut passes, mut fails) = (false, false);
                    for y in y0..y0 + rows {
                        for &c in &codes[y * width + x0..][..n] {
                            passes |= c as u16 >= pass_from;
                            fails |= (c as u16) < pass_from;
                        }
                    }
                    // A run of up to 65 bits from the block's first row.
                    let m = n.min(65);
                    let plain = codes[y0 * width + x0..][..m]
                        .iter()
                        .enumerate()
                        .fold(0u128, |b, (k, &c)| {
                            b | ((c as u16 >= pass_from) as u128) << k
                        });
                    assert_eq!(bits.run(y0, x0, m), plain, "row {y0}, columns {x0} + {m}");

                    assert_eq!(
                        bits.block(y0, rows, x0, n),
                        (passes, fails),
                        "{width} × {height}, threshold {pass_from}: rows {y0} + {rows}, \
                         columns {x0} + {n}"
                    );
                }
            }
        }
    }

    /// The AVX2 fold is the plain `or` and `and` of its words on every length from 8 to 80
    /// (every count of whole steps and every overlap of the last one): one word set (or
    /// clear) among clear (or set) ones, at each position, shows in `or` (and `and`).
    #[test]
    fn the_avx2_fold_is_the_or_and_the_and_of_its_words() {
        if !has_avx2() {
            eprintln!("skipped: this CPU has no AVX2");
            return;
        }
        let mut rng = SmallRng::seed_from_u64(5);
        let naive = |w: &[u64]| w.iter().fold((0, u64::MAX), |(o, a), &x| (o | x, a & x));
        for n in 8..=80 {
            for k in 0..n {
                let bit = 1u64 << rng.random_range(0..64);
                let mut lone = vec![0u64; n];
                lone[k] = bit;
                let mut hole = vec![u64::MAX; n];
                hole[k] = !bit;
                let random: Vec<u64> = (0..n).map(|_| rng.random()).collect();
                for words in [&lone, &hole, &random] {
                    // SAFETY: the CPU has AVX2 (checked above), and `n >= 8`.
                    let fold = unsafe { fold_words_avx2(words) };
                    assert_eq!(fold, naive(words), "{n} words, word {k} odd");
                    assert_eq!(fold_words(words), naive(words), "SSE2, {n} words");
                }
            }
        }
    }

    /// [`CoarseCodes::inside_classes`] gives every point's square's class as its four corner
    /// codes tell it (and as [`CoarseCodes::square_class`] has it) at the point's floor,
    /// where all points lie in
    /// squares inside the image, and `None` where one does not: on points at and next to
    /// word edges, on the image's first and last inner squares, just past them (0 minus an
    /// ulp, `w - 1`), at NaN, and random, on random textures.
    #[test]
    fn the_inside_classes_are_the_square_classes_at_the_floors() {
        let mut rng = SmallRng::seed_from_u64(9);
        for (width, height) in [(2usize, 2u32), (65, 3), (130, 70), (200, 129)] {
            let codes: Vec<u8> = (0..width * height as usize)
                .map(|_| if rng.random_bool(0.6) { 200 } else { 20 })
                .collect();
            let texture = CoarseTexture {
                codes: &codes,
                width,
                height,
                wrap_s: Wrap::Repeat,
                wrap_t: Wrap::MirroredRepeat,
                pass_from: 128,
            };
            let bits = texture.pass_bits();
            let coarse = CoarseCodes::new(texture, &bits);
            let (w, h) = (width as f64, height as f64);
            // Half the sets only from values inside (the first five), half from all.
            let edge = |rng: &mut SmallRng, size: f64, all: bool| -> f64 {
                let word = (rng.random_range(1..=(size as i64 - 1) / 64 + 1) * 64) as f64;
                let word = word.min(size - 1.0);
                match rng.random_range(0..if all { 9 } else { 5 }) {
                    0 => 0.0,
                    1 => (size - 1.0).next_down(),
                    2 => word.next_down(),
                    3 => (word - 1.0).max(0.0),
                    4 => rng.random_range(0.0..size - 1.0),
                    5 => -f64::MIN_POSITIVE,
                    6 => size - 1.0,
                    7 => f64::NAN,
                    _ => rng.random_range(-1.0..size),
                }
            };
            let (mut some, mut none) = (0, 0);
            for t in 0..3000 {
                let all = t % 2 == 1;
                let points: [glam::DVec2; 4] = std::array::from_fn(|_| {
                    glam::DVec2::new(edge(&mut rng, w, all), edge(&mut rng, h, all))
                });
                let inside = points
                    .iter()
                    .all(|p| (0.0..w - 1.0).contains(&p.x) && (0.0..h - 1.0).contains(&p.y));
                let Some(PointClasses {
                    opaque,
                    transparent,
                }) = coarse.inside_classes(&points)
                else {
                    assert!(
                        !inside,
                        "{points:?} lie in inner squares of {width} × {height}"
                    );
                    none += 1;
                    continue;
                };
                assert!(
                    inside,
                    "{points:?} reach past {width} × {height}'s inner squares"
                );
                some += 1;
                for (k, p) in points.iter().enumerate() {
                    let (i, j) = (floor_f64(p.x) as usize, floor_f64(p.y) as usize);
                    let class = match (opaque >> k & 1, transparent >> k & 1) {
                        (1, 0) => SquareClass::Opaque,
                        (0, 1) => SquareClass::Transparent,
                        (0, 0) => SquareClass::Mixed,
                        _ => panic!("point {p}: opaque and transparent"),
                    };
                    // The naive class: the square's four corner codes themselves.
                    let passing = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)]
                        .iter()
                        .filter(|&&(x, y)| codes[y * width + x] >= 128)
                        .count();
                    let naive = match passing {
                        4 => SquareClass::Opaque,
                        0 => SquareClass::Transparent,
                        _ => SquareClass::Mixed,
                    };
                    assert_eq!(class, naive, "point {p}");
                    assert_eq!(class, coarse.square_class(i as i64, j as i64), "point {p}");
                }
            }
            assert!(some > 100 && none > 100, "{some} inside, {none} not");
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
            let codes_of = |codes: &[u8]| -> (bool, bool) {
                let texture = CoarseTexture {
                    codes,
                    width: N as usize,
                    height: N as u32,
                    wrap_s: Wrap::ClampToEdge,
                    wrap_t: Wrap::ClampToEdge,
                    pass_from: 128,
                };
                let bits = texture.pass_bits();
                CoarseCodes::new(texture, &bits).inner_range(&q, rows, 2e-7)
            };
            for y in 0..N {
                for x in 0..N {
                    codes[(y * N + x) as usize] = 0;
                    let (_, fails) = codes_of(&codes);
                    codes[(y * N + x) as usize] = 255;
                    let read = fails;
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
