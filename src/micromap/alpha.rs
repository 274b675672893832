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
    if (i as f32) > x { i - 1 } else { i }
}

/// `floor(x)` for f64, the same way.
#[inline]
pub fn floor_to_int_f64(x: f64) -> i64 {
    let i = x as i64;
    if (i as f64) > x { i - 1 } else { i }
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

/// An alpha texture as the alpha test sees it: borrowed texel values with its sampler.
#[derive(Clone, Copy, Debug)]
pub struct AlphaTexture<'a> {
    /// Width in texels (> 0).
    pub width: u32,
    /// Height in texels (> 0).
    pub height: u32,
    /// `width · height` alpha values in `[0, 1]` (factor applied), row-major, row 0 first.
    pub texels: &'a [f32],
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
        self.texels[(j as usize) * self.width as usize + i as usize]
    }

    /// The filtered alpha at `uv`. Never panics; non-finite `uv` reads some texel.
    #[inline]
    pub fn alpha_at(&self, uv: [f32; 2]) -> f32 {
        let (w, h) = (self.width as f32, self.height as f32);
        match self.filter {
            Filter::Nearest => self.texel(floor_to_int(uv[0] * w), floor_to_int(uv[1] * h)),
            Filter::Bilinear => {
                let x = uv[0] * w - 0.5;
                let y = uv[1] * h - 0.5;
                let (i, j) = (floor_to_int(x), floor_to_int(y));
                let (fx, fy) = (x - i as f32, y - j as f32);
                let a00 = self.texel(i, j);
                let a10 = self.texel(i + 1, j);
                let a01 = self.texel(i, j + 1);
                let a11 = self.texel(i + 1, j + 1);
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
