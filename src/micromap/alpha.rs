//! The alpha test: one function, the same arithmetic on the CPU (here) and on the GPU (its
//! WGSL twin), which the baker's classification must never contradict.
//!
//! Texture conventions as a GPU samples (glTF): UV `(0, 0)` is the first texel of the image's
//! first row; texel `(i, j)` covers `[i, i+1) × [j, j+1)` in texel space `(u·W, v·H)` and its
//! centre is at `((i + 0.5) / W, (j + 0.5) / H)` in UV.
//!
//! - **Nearest**: the texel `(floor(u·W), floor(v·H))`, wrapped.
//! - **Bilinear**: with `x = u·W - 0.5`, `y = v·H - 0.5`, `i = floor(x)`, `fx = x - i` (same
//!   for `y`), the four texels `(i, j) .. (i+1, j+1)`, wrapped, blended with explicit f32
//!   weights: `top = a00 + (a10 - a00)·fx`, `bottom = a01 + (a11 - a01)·fx`,
//!   `alpha = top + (bottom - top)·fy`. Not the sampler's fixed-point filtering.
//!
//! A point passes the test (is opaque) when `alpha >= cutoff` (glTF's rule).
//!
//! Texel values are the image's alpha channel normalised to `[0, 1]` and already multiplied by
//! the material's `baseColorFactor` alpha (once, in f32, when the scene is loaded), so both
//! twins read the same numbers.

/// `floor(x)` as an integer, without a libm call (`f32::floor` is one on x86-64 without
/// SSE 4.1). Saturates far outside the `i64` range; NaN gives 0.
#[inline]
pub fn floor_to_int(x: f32) -> i64 {
    let i = x as i64;
    // `saturating_sub`: below -2^63, `i` is already i64::MIN and rounds above `x`.
    if (i as f32) > x {
        i.saturating_sub(1)
    } else {
        i
    }
}

/// `floor(x)` for f64, the same way.
#[inline]
pub fn floor_to_int_f64(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) > x {
        i.saturating_sub(1)
    } else {
        i
    }
}

/// How texel coordinates outside the image wrap (glTF sampler `wrapS` / `wrapT`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum Wrap {
    /// `REPEAT` (10497), glTF's default.
    Repeat,
    /// `CLAMP_TO_EDGE` (33071).
    ClampToEdge,
    /// `MIRRORED_REPEAT` (33648).
    MirroredRepeat,
}

impl Wrap {
    /// The texel index in `0..n` that texel coordinate `i` reads.
    #[inline]
    pub fn texel(self, i: i64, n: u32) -> u32 {
        let n = n as i64;
        if (0..n).contains(&i) {
            return i as u32;
        }
        let t = match self {
            // Power-of-two widths (most textures): a mask is the Euclidean remainder, without
            // a division (this is on the bake's hot path: four texels per alpha sample).
            Wrap::Repeat if n & (n - 1) == 0 => i & (n - 1),
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::ClampToEdge => i.clamp(0, n - 1),
            Wrap::MirroredRepeat => {
                let m = i.rem_euclid(2 * n);
                if m >= n { 2 * n - 1 - m } else { m }
            }
        };
        t as u32
    }

    /// Period of the texel pattern along an axis of `n` texels; `None` for clamping.
    pub fn period(self, n: u32) -> Option<u32> {
        match self {
            Wrap::Repeat => Some(n),
            Wrap::MirroredRepeat => Some(2 * n),
            Wrap::ClampToEdge => None,
        }
    }
}

/// Texture filtering for the alpha test (from the glTF sampler's `magFilter`: `NEAREST` gives
/// [`Filter::Nearest`], anything else [`Filter::Bilinear`]; mip levels are never used, as a
/// hit shader samples level 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum Filter {
    /// One texel, no blending.
    Nearest,
    /// Four texels, blended.
    Bilinear,
}

/// The texel values of an alpha texture, borrowed.
#[derive(Clone, Copy, Debug)]
pub enum Texels<'a> {
    /// One `f32` value per texel.
    F32(&'a [f32]),
    /// One 8-bit code per texel, whose value is `values[code]`: an 8-bit image's alpha (times
    /// the material's factor) in a quarter of the memory, and what the baker's square grid
    /// reads fastest. The values are the `f32` ones bit for bit, so both twins still read the
    /// same numbers. The grid relies on `values` not decreasing (any factor `>= 0` keeps it
    /// so) and checks it.
    Unorm8 {
        /// The codes, row-major.
        codes: &'a [u8],
        /// The value of each code.
        values: &'a [f32; 256],
    },
}

impl<'a> Texels<'a> {
    /// The number of texels.
    pub fn len(&self) -> usize {
        match self {
            Texels::F32(v) => v.len(),
            Texels::Unorm8 { codes, .. } => codes.len(),
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The value of texel `i` (row-major). Panics past the end, as a slice does.
    #[inline]
    pub fn get(&self, i: usize) -> f32 {
        match self {
            Texels::F32(v) => v[i],
            Texels::Unorm8 { codes, values } => values[codes[i] as usize],
        }
    }

    /// The values of texels `i, i + 1, i + row, i + row + 1` (a 2 × 2 block of a row-major
    /// image `row` texels wide): one match for four reads. Panics past the end.
    #[inline]
    pub fn get_block(&self, i: usize, row: usize) -> [f32; 4] {
        let at = [i, i + 1, i + row, i + row + 1];
        match self {
            Texels::F32(v) => at.map(|k| v[k]),
            Texels::Unorm8 { codes, values } => at.map(|k| values[codes[k] as usize]),
        }
    }

    /// Every value, in order.
    pub fn iter(&self) -> impl Iterator<Item = f32> + 'a {
        let texels = *self;
        (0..texels.len()).map(move |i| texels.get(i))
    }
}

/// The value of each 8-bit code, `code / 255` in f32: what an 8-bit image's alpha reads as.
pub static UNORM8_VALUES: [f32; 256] = {
    let mut values = [0f32; 256];
    let mut c = 0;
    while c < 256 {
        values[c] = c as f32 / 255.0;
        c += 1;
    }
    values
};

/// Owned texel values: what a [`Texels`] borrows.
#[derive(Clone, Debug, PartialEq)]
pub enum TexelStore {
    /// One `f32` value per texel.
    F32(Vec<f32>),
    /// One 8-bit code per texel and the value of each code (see [`Texels::Unorm8`]).
    Unorm8 {
        /// The codes, row-major.
        codes: Vec<u8>,
        /// The value of each code.
        values: Box<[f32; 256]>,
    },
}

impl TexelStore {
    /// 8-bit codes whose value is `factor · code / 255` (in f32, in that order of operations:
    /// `factor * (code as f32 / 255.0)`, as an 8-bit image's alpha times a material factor).
    pub fn unorm8(codes: Vec<u8>, factor: f32) -> TexelStore {
        let mut values = Box::new([0f32; 256]);
        for (c, v) in values.iter_mut().enumerate() {
            *v = factor * (c as f32 / 255.0);
        }
        TexelStore::Unorm8 { codes, values }
    }

    /// The values, borrowed.
    pub fn view(&self) -> Texels<'_> {
        match self {
            TexelStore::F32(v) => Texels::F32(v),
            TexelStore::Unorm8 { codes, values } => Texels::Unorm8 { codes, values },
        }
    }

    /// The number of texels.
    pub fn len(&self) -> usize {
        self.view().len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Bytes held for the texels.
    pub fn bytes(&self) -> usize {
        match self {
            TexelStore::F32(v) => 4 * v.len(),
            TexelStore::Unorm8 { codes, .. } => codes.len() + 4 * 256,
        }
    }
}

/// An alpha texture as the alpha test sees it: borrowed texel values with its sampler.
#[derive(Clone, Copy, Debug)]
pub struct AlphaTexture<'a> {
    /// Width in texels (> 0).
    pub width: u32,
    /// Height in texels (> 0).
    pub height: u32,
    /// `width · height` alpha values in `[0, 1]` (factor applied), row-major, row 0 first.
    pub texels: Texels<'a>,
    /// Wrap along u.
    pub wrap_s: Wrap,
    /// Wrap along v.
    pub wrap_t: Wrap,
    /// Filter.
    pub filter: Filter,
}

impl AlphaTexture<'_> {
    /// The value of texel `(x, y)` after wrapping.
    #[inline]
    pub fn texel(&self, x: i64, y: i64) -> f32 {
        let i = self.wrap_s.texel(x, self.width);
        let j = self.wrap_t.texel(y, self.height);
        self.texels
            .get((j as usize) * self.width as usize + i as usize)
    }

    /// The values of texels `(x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1)` after wrapping (a
    /// bilinear footprint): [`texel`](Self::texel) four times, with one index for all four
    /// where the block lies inside the image (no wrap to apply).
    #[inline]
    pub fn texel_block(&self, x: i64, y: i64) -> [f32; 4] {
        let (w, h) = (self.width as i64, self.height as i64);
        if x >= 0 && y >= 0 && x < w - 1 && y < h - 1 {
            return self
                .texels
                .get_block((y * w + x) as usize, self.width as usize);
        }
        // Saturating at i64::MAX (a coordinate past 2^63 texels), where both columns are one.
        let (x1, y1) = (x.saturating_add(1), y.saturating_add(1));
        [
            self.texel(x, y),
            self.texel(x1, y),
            self.texel(x, y1),
            self.texel(x1, y1),
        ]
    }

    /// Where bilinear filtering reads at `uv` (f32, as [`alpha_at`](Self::alpha_at) does):
    /// the texel block from `(i, j)` ([`texel_block`](Self::texel_block)) and the fractions
    /// `(fx, fy)` between its columns and rows.
    #[inline]
    pub fn bilinear_square(&self, uv: [f32; 2]) -> ((i64, i64), (f32, f32)) {
        let x = uv[0] * self.width as f32 - 0.5;
        let y = uv[1] * self.height as f32 - 0.5;
        let (i, j) = (floor_to_int(x), floor_to_int(y));
        ((i, j), (x - i as f32, y - j as f32))
    }

    /// The filtered alpha at `uv`. Never panics; non-finite `uv` reads some texel.
    #[inline]
    pub fn alpha_at(&self, uv: [f32; 2]) -> f32 {
        let (w, h) = (self.width as f32, self.height as f32);
        match self.filter {
            Filter::Nearest => self.texel(floor_to_int(uv[0] * w), floor_to_int(uv[1] * h)),
            Filter::Bilinear => {
                let ((i, j), (fx, fy)) = self.bilinear_square(uv);
                let [a00, a10, a01, a11] = self.texel_block(i, j);
                let top = a00 + (a10 - a00) * fx;
                let bottom = a01 + (a11 - a01) * fx;
                top + (bottom - top) * fy
            }
        }
    }
}

/// The alpha test of one material: a texture (or none: the factor alone) and a cutoff.
#[derive(Clone, Copy, Debug)]
pub struct AlphaTest<'a> {
    /// The alpha texture; `None` when the material has no base-colour texture.
    pub texture: Option<AlphaTexture<'a>>,
    /// The alpha everywhere when there is no texture (the `baseColorFactor` alpha).
    pub constant: f32,
    /// `alphaCutoff` (glTF default 0.5).
    pub cutoff: f32,
}

impl AlphaTest<'_> {
    /// The alpha at `uv`.
    #[inline]
    pub fn alpha_at(&self, uv: [f32; 2]) -> f32 {
        match &self.texture {
            Some(t) => t.alpha_at(uv),
            None => self.constant,
        }
    }

    /// Whether a hit at `uv` is opaque: `alpha >= cutoff`.
    #[inline]
    pub fn passes(&self, uv: [f32; 2]) -> bool {
        self.alpha_at(uv) >= self.cutoff
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `floor_to_int_f64` is `f64::floor` on every kind of value the walk's coordinates take:
    /// integers and their neighbours, halves, negative zero, magnitudes about 2^52 (where an
    /// f64 stops holding fractions) and past the `i64` range's edge, and random values over
    /// many magnitudes.
    #[test]
    fn the_f64_floor_is_the_floor() {
        let edge = 4_503_599_627_370_496.0f64;
        let mut values = vec![0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 2.5, -2.5, 1e-300, -1e-300];
        for x in [
            1.0,
            1023.0,
            1024.0,
            1e9,
            edge / 2.0,
            edge,
            2.0 * edge,
            1e18,
            9.2e18,
        ] {
            for y in [x, -x] {
                values.extend([y, y.next_up(), y.next_down()]);
            }
        }
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..10_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let mantissa = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            values.push(mantissa * 2f64.powi((state % 64) as i32));
        }
        for x in values {
            assert_eq!(floor_to_int_f64(x), x.floor() as i64, "floor of {x:e}");
        }
    }

    /// `floor` saturates at both ends of the `i64` range (never overflows), and an alpha
    /// look-up at UVs far past it, under every wrap and filter, returns instead of panicking
    /// (nearest filtering: one of the texels; the 2 × 2 block: texels of the image).
    #[test]
    fn huge_coordinates_saturate_and_read_a_texel() {
        assert_eq!(floor_to_int(-0.5), -1);
        assert_eq!(floor_to_int(-1e30), i64::MIN);
        assert_eq!(floor_to_int(1e30), i64::MAX);
        assert_eq!(floor_to_int_f64(-1e300), i64::MIN);
        assert_eq!(floor_to_int_f64(1e300), i64::MAX);
        assert_eq!(floor_to_int(f32::NAN), 0);
        let values = [0.0, 0.25, 0.5, 1.0];
        for wrap in [Wrap::Repeat, Wrap::ClampToEdge, Wrap::MirroredRepeat] {
            for filter in [Filter::Bilinear, Filter::Nearest] {
                let texture = AlphaTexture {
                    width: 2,
                    height: 2,
                    texels: Texels::F32(&values),
                    wrap_s: wrap,
                    wrap_t: wrap,
                    filter,
                };
                for u in [-f32::MAX, -1e30, 1e30, f32::MAX] {
                    for v in [-1e30, 0.3, f32::MAX] {
                        // Past 2^24 texels f32 has no fraction left, so the bilinear weights
                        // are garbage (as the GPU's are); what matters is that it returns.
                        let a = texture.alpha_at([u, v]);
                        if filter == Filter::Nearest {
                            assert!(values.contains(&a), "{wrap:?} ({u}, {v}): {a}");
                        }
                        let block = texture.texel_block(floor_to_int(u), floor_to_int(v));
                        assert!(block.iter().all(|t| values.contains(t)));
                    }
                }
            }
        }
    }
}
