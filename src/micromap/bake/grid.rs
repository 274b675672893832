//! The texel-square grid of an alpha texture: every unit square of texel space classified as
//! surely opaque, surely transparent or mixed, with 2D prefix counts so that any axis-aligned
//! rectangle of squares (wrapped as the sampler wraps) is classified in O(1).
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
//! The grid also knows its **period** (both axes repeat or mirror-repeat: `gw × gh` squares;
//! none under clamp-to-edge on either axis), whether that period is uniform, and the period's
//! **lean**: whether at least half of the image's texels pass the alpha test. A triangle that
//! contains a whole period (see `TriangleBaker`) reaches every alpha value of the texture, so
//! it is mixed unless the period is uniform, and that lean is the one fair guess for it.
//!
//! Memory: two `u32` prefix tables of `(gw + 1)·(gh + 1)` entries, where `gw × gh` is the
//! texture's period (`W × H` for repeat, `2W × 2H` for mirrored repeat, `W + 1` for clamp
//! with bilinear filtering): 8 MiB for a 1024² repeating texture.

use rayon::prelude::*;

use crate::micromap::alpha::{AlphaTexture, Filter, Wrap};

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

/// Counts of squares by class in a rectangle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Surely opaque squares.
    pub opaque: u64,
    /// Surely transparent squares.
    pub transparent: u64,
    /// Mixed squares.
    pub mixed: u64,
}

/// `n` copies of `value`, or `None` when the memory cannot be had.
fn table<T: Clone>(value: T, n: usize) -> Option<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).ok()?;
    v.resize(n, value);
    Some(v)
}

/// A square grid that cannot be made: its `u32` prefix counts would overflow, or its tables
/// could not be allocated.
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
    /// Bytes of its class and prefix tables.
    pub bytes: u64,
}

/// The classified square grid of one alpha texture and cutoff.
#[derive(Clone, Debug)]
pub struct SquareGrid {
    axis_x: Axis,
    axis_y: Axis,
    gw: usize,
    classes: Vec<SquareClass>,
    /// Prefix counts of opaque squares, `(gw + 1) × (gh + 1)`.
    prefix_opaque: Vec<u32>,
    /// Prefix counts of transparent squares.
    prefix_transparent: Vec<u32>,
    /// Whether at least half of the image's texels pass the alpha test (`alpha >= cutoff`).
    leans_opaque: bool,
    /// Whether every square is surely opaque, or every one surely transparent.
    uniform: bool,
    /// Whether every texel lies strictly within the widest margin of the cutoff.
    undecidable: bool,
}

impl SquareGrid {
    /// Classifies every square of `texture`'s period against `cutoff ± margin` (each square's
    /// margin for the spread of its corners).
    /// O(texels + period area), rows in parallel.
    ///
    /// The memory is asked for first: an error when the grid has more squares than its `u32`
    /// prefix counts can hold, or when its tables cannot be allocated (`try_reserve`), never an
    /// abort.
    pub fn new(
        texture: &AlphaTexture<'_>,
        cutoff: f64,
        margin: impl Into<AlphaMargin>,
    ) -> Result<SquareGrid, GridTooLarge> {
        let margin = margin.into();
        let axis_x = Axis::new(texture.wrap_s, texture.width, texture.filter);
        let axis_y = Axis::new(texture.wrap_t, texture.height, texture.filter);
        let (gw, gh) = (axis_x.len(), axis_y.len());
        let squares = gw as u64 * gh as u64;
        let corners = (gw as u64 + 1) * (gh as u64 + 1);
        let too_large = GridTooLarge {
            width: gw as u64,
            height: gh as u64,
            bytes: squares + 2 * 4 * corners,
        };
        if corners > u32::MAX as u64 {
            return Err(too_large);
        }
        let w = texture.width as usize;
        // 1. The texels' range and how many pass the alpha test (the period's lean).
        let (lo, hi, passing) = texture
            .texels
            .par_chunks(w.max(1))
            .map(|row| {
                let (mut lo, mut hi, mut passing) = (f32::INFINITY, f32::NEG_INFINITY, 0usize);
                for &a in row {
                    lo = lo.min(a);
                    hi = hi.max(a);
                    passing += (a as f64 >= cutoff) as usize;
                }
                (lo, hi, passing)
            })
            .reduce(
                || (f32::INFINITY, f32::NEG_INFINITY, 0),
                |a, b| (a.0.min(b.0), a.1.max(b.1), a.2 + b.2),
            );
        // 2. Per grid column (row), the texels its square's corners read, wrapped once here.
        let corner_texels = |axis: Axis, wrap: Wrap, n: u32, len: usize| -> (Vec<u32>, Vec<u32>) {
            let next = match texture.filter {
                Filter::Bilinear => 1,
                Filter::Nearest => 0,
            };
            (0..len)
                .map(|g| {
                    let i = axis.coordinate(g);
                    (wrap.texel(i, n), wrap.texel(i + next, n))
                })
                .unzip()
        };
        let (x0, x1) = corner_texels(axis_x, texture.wrap_s, texture.width, gw);
        let (y0, y1) = corner_texels(axis_y, texture.wrap_t, texture.height, gh);
        let mut classes = table(SquareClass::Mixed, gw * gh).ok_or(too_large)?;
        let mut prefix_opaque = table(0u32, (gw + 1) * (gh + 1)).ok_or(too_large)?;
        let mut prefix_transparent = table(0u32, (gw + 1) * (gh + 1)).ok_or(too_large)?;
        // 3. Classes and each row's running counts (row gy into prefix row gy + 1), rows in
        //    parallel. A square's corners bound its bilinear patch; its margin grows with
        //    their spread (`AlphaMargin`).
        let texels = texture.texels;
        classes
            .par_chunks_mut(gw)
            .zip(prefix_opaque.par_chunks_mut(gw + 1).skip(1))
            .zip(prefix_transparent.par_chunks_mut(gw + 1).skip(1))
            .enumerate()
            .for_each(|(gy, ((row, po), pt))| {
                let top = &texels[y0[gy] as usize * w..][..w];
                let bottom = &texels[y1[gy] as usize * w..][..w];
                let (mut o, mut t) = (0u32, 0u32);
                for gx in 0..gw {
                    let (a, b) = (x0[gx] as usize, x1[gx] as usize);
                    let (c0, c1, c2, c3) = (top[a], top[b], bottom[a], bottom[b]);
                    let lo = c0.min(c1).min(c2.min(c3)) as f64;
                    let hi = c0.max(c1).max(c2.max(c3)) as f64;
                    let m = margin.at(hi - lo);
                    row[gx] = if lo >= cutoff + m {
                        o += 1;
                        SquareClass::Opaque
                    } else if hi <= cutoff - m {
                        t += 1;
                        SquareClass::Transparent
                    } else {
                        SquareClass::Mixed
                    };
                    po[gx + 1] = o;
                    pt[gx + 1] = t;
                }
            });
        // 4. Down the columns: each prefix row adds the one above it.
        let accumulate = |p: &mut [u32]| {
            for gy in 1..gh {
                let (above, here) = p.split_at_mut((gy + 1) * (gw + 1));
                let above = &above[gy * (gw + 1)..];
                for (x, a) in here[..gw + 1].iter_mut().zip(above) {
                    *x += a;
                }
            }
        };
        rayon::join(
            || accumulate(&mut prefix_opaque),
            || accumulate(&mut prefix_transparent),
        );
        let widest = margin.widest();
        let all = |class: SquareClass| classes.iter().all(|&c| c == class);
        Ok(SquareGrid {
            axis_x,
            axis_y,
            gw,
            uniform: all(SquareClass::Opaque) || all(SquareClass::Transparent),
            prefix_opaque,
            prefix_transparent,
            leans_opaque: 2 * passing >= texture.texels.len(),
            undecidable: cutoff - widest < lo as f64 && (hi as f64) < cutoff + widest,
            classes,
        })
    }

    /// The period in squares `(along x, along y)` when both axes repeat (or mirror-repeat);
    /// `None` under clamp-to-edge on either axis.
    pub fn period(&self) -> Option<(i64, i64)> {
        match (self.axis_x, self.axis_y) {
            (Axis::Periodic { period: px }, Axis::Periodic { period: py }) => Some((px, py)),
            _ => None,
        }
    }

    /// Whether every square is surely opaque, or every one surely transparent (then every
    /// rectangle's count says so, and nothing is ever mixed). A grid whose squares are all
    /// mixed (at huge UV magnitudes the margins make them so) is not uniform.
    pub fn is_uniform(&self) -> bool {
        self.uniform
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

    /// The period's lean: whether at least half of the image's texels pass the alpha test.
    /// The state given to a micro-triangle that contains a whole period leans this way.
    pub fn leans_opaque(&self) -> bool {
        self.leans_opaque
    }

    /// The class of square `(i, j)`.
    #[inline]
    pub fn class(&self, i: i64, j: i64) -> SquareClass {
        self.classes[self.axis_y.column(j) * self.gw + self.axis_x.column(i)]
    }

    #[inline]
    fn rect(p: &[u32], w1: usize, (x0, x1): (usize, usize), (y0, y1): (usize, usize)) -> u64 {
        let at = |x: usize, y: usize| p[y * w1 + x] as u64;
        at(x1 + 1, y1 + 1) + at(x0, y0) - at(x0, y1 + 1) - at(x1 + 1, y0)
    }

    /// Counts the squares `i0..=i1 × j0..=j1` by class, wrapping as the sampler does. O(1).
    pub fn count(&self, (i0, i1): (i64, i64), (j0, j1): (i64, i64)) -> Counts {
        let (xr, nx) = self.axis_x.runs(i0, i1);
        let (yr, ny) = self.axis_y.runs(j0, j1);
        let w1 = self.gw + 1;
        let mut c = Counts::default();
        for &(x0, x1, tx) in &xr[..nx] {
            for &(y0, y1, ty) in &yr[..ny] {
                let t = tx * ty;
                let area = ((x1 - x0 + 1) * (y1 - y0 + 1)) as u64;
                let o = Self::rect(&self.prefix_opaque, w1, (x0, x1), (y0, y1));
                let tr = Self::rect(&self.prefix_transparent, w1, (x0, x1), (y0, y1));
                c.opaque += t * o;
                c.transparent += t * tr;
                c.mixed += t * (area - o - tr);
            }
        }
        c
    }
}
