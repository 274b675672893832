//! Procedural alpha textures, drawn texel by texel with the same arithmetic on every machine.
//!
//! All follow glTF's convention (see [`crate::micromap::alpha`]): row 0 is the top of the
//! image and UV `(0, 0)`; texel `(x, y)` is sampled at its centre `(x + 0.5, y + 0.5)`. Colour
//! is sRGB with straight (not premultiplied) alpha; fully transparent texels carry a colour
//! close to their neighbours' so that bilinear filtering of colour shows no dark fringe.

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

use super::math;

/// An RGBA8 image, row 0 first.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Rgba {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[u8; 4]>,
}

impl Rgba {
    /// The image as a PNG file (best compression, adaptive filters: deterministic, as both the
    /// `png` crate's filters and `miniz_oxide`'s deflate are).
    pub(crate) fn png(&self) -> Vec<u8> {
        self.png_with(CompressionType::Best)
    }

    /// The image as a PNG file with adaptive filters and `compression`: deterministic for each
    /// setting (the `png` crate's filters, `fdeflate` for `Fast`, `miniz_oxide` otherwise).
    pub(crate) fn png_with(&self, compression: CompressionType) -> Vec<u8> {
        let mut out = Vec::new();
        PngEncoder::new_with_quality(&mut out, compression, FilterType::Adaptive)
            .write_image(
                self.texels.as_flattened(),
                self.width,
                self.height,
                image::ExtendedColorType::Rgba8,
            )
            .expect("encoding a PNG into memory cannot fail");
        out
    }
}

/// Width, in texels, of the anti-aliased edge of the leaf and wire shapes: alpha falls
/// linearly from 1 to 0 across this band, centred on the shape's outline.
pub(crate) const EDGE_TEXELS: f64 = 2.5;

/// Coverage `[0, 1]` of a texel whose centre lies at signed distance `d` (texels, negative
/// inside) from an outline, with a linear ramp `ramp` texels wide.
pub(crate) fn coverage(d: f64, ramp: f64) -> f64 {
    (0.5 - d / ramp).clamp(0.0, 1.0)
}

pub(crate) fn to_u8(x: f64) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0 + 0.5) as u8
}

pub(crate) fn mix(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// Distance from `p` to the segment `a b` (2D), and the parameter `[0, 1]` of the nearest
/// point.
pub(crate) fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, f64) {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let t = ((ap[0] * ab[0] + ap[1] * ab[1]) / (ab[0] * ab[0] + ab[1] * ab[1])).clamp(0.0, 1.0);
    let q = [ap[0] - ab[0] * t, ap[1] - ab[1] * t];
    ((q[0] * q[0] + q[1] * q[1]).sqrt(), t)
}

/// One leaf of the leaf texture: a teardrop with a midrib, attached to the twig.
struct Leaf {
    /// Where its stalk leaves the twig (texels).
    attach: [f64; 2],
    /// Angle from straight up (-y), radians, positive to the right.
    angle: f64,
    /// Blade length and half width (texels).
    length: f64,
    half_width: f64,
    /// sRGB colour, `[0, 1]`.
    colour: [f64; 3],
}

impl Leaf {
    /// Signed distance (approximate, exact on the outline) to the blade and the colour there.
    fn sample(&self, p: [f64; 2]) -> (f64, [f64; 3]) {
        let (s, c) = math::sin_cos(self.angle);
        let dir = [s, -c];
        let perp = [c, s];
        let stalk = 6.0;
        let base = [
            self.attach[0] + dir[0] * stalk,
            self.attach[1] + dir[1] * stalk,
        ];
        let rel = [p[0] - base[0], p[1] - base[1]];
        let along = rel[0] * dir[0] + rel[1] * dir[1];
        let across = rel[0] * perp[0] + rel[1] * perp[1];
        let (l, w) = (self.length, self.half_width);
        // Half width 6.75·W·τ(1-τ)²: a point at the stalk, widest (W) a third of the way up,
        // tapering to a fine tip.
        let d = if along <= 0.0 {
            (rel[0] * rel[0] + rel[1] * rel[1]).sqrt()
        } else if along >= l {
            let e = [along - l, across];
            (e[0] * e[0] + e[1] * e[1]).sqrt()
        } else {
            let tau = along / l;
            let half = 6.75 * w * tau * (1.0 - tau) * (1.0 - tau);
            let slope = 6.75 * w / l * (1.0 - tau) * (1.0 - 3.0 * tau);
            (across.abs() - half) / (1.0 + slope * slope).sqrt()
        };
        let edge = (across.abs() / w).min(1.0);
        let mut colour = mix(
            self.colour,
            [
                0.8 * self.colour[0],
                0.85 * self.colour[1],
                0.7 * self.colour[2],
            ],
            edge,
        );
        // Side veins running out and up from the midrib.
        let vein = (along - 0.9 * across.abs()) / 13.0;
        let vein = (vein - vein.round()).abs() * 13.0;
        if along > 8.0 && edge < 0.8 && vein < 0.9 {
            colour = mix(colour, [0.62, 0.74, 0.38], 0.35);
        }
        // The midrib.
        let rib = coverage(across.abs() - 1.0, 1.2) * (1.0 - along / l).max(0.0);
        colour = mix(colour, [0.68, 0.78, 0.42], 0.8 * rib);
        // The stalk from the twig.
        let (ds, _) = segment_distance(p, self.attach, base);
        let stalk_d = ds - 1.4;
        if stalk_d < d && along < 0.0 {
            return (stalk_d, TWIG);
        }
        (d, colour)
    }
}

const TWIG: [f64; 3] = [0.37, 0.28, 0.16];

/// The leaf texture's size (square, texels).
pub(crate) const LEAF_SIZE: u32 = 256;

/// The leaf texture: a twig entering at the bottom centre with eight teardrop leaves (seven
/// alternating along it, one at the tip), each with a lighter midrib and side veins. Alpha is
/// 255 inside, 0 outside, with an [`EDGE_TEXELS`]-wide linear falloff at every outline; a
/// border of at least 4 texels is fully transparent, so `CLAMP_TO_EDGE` stays transparent
/// outside the card.
pub(crate) fn leaf() -> Rgba {
    let deg = std::f64::consts::PI / 180.0;
    // (attach height, side, angle from up in degrees, length, half width, green shade)
    let spec: [(f64, f64, f64, f64, f64, f64); 7] = [
        (226.0, -1.0, 58.0, 68.0, 17.0, 0.95),
        (202.0, 1.0, 52.0, 76.0, 19.0, 1.05),
        (174.0, -1.0, 48.0, 82.0, 21.0, 1.0),
        (146.0, 1.0, 44.0, 84.0, 22.0, 0.9),
        (118.0, -1.0, 40.0, 80.0, 21.0, 1.08),
        (92.0, 1.0, 36.0, 72.0, 19.0, 0.97),
        (68.0, -1.0, 30.0, 60.0, 16.0, 1.02),
    ];
    let twig_top = [126.0, 44.0];
    let twig_bottom = [128.0, 246.0];
    let twig_x = |y: f64| {
        twig_bottom[0]
            + (twig_top[0] - twig_bottom[0]) * (twig_bottom[1] - y) / (twig_bottom[1] - twig_top[1])
    };
    let mut leaves: Vec<Leaf> = spec
        .iter()
        .map(|&(y, side, angle, length, half_width, shade)| Leaf {
            attach: [twig_x(y), y],
            angle: side * angle * deg,
            length,
            half_width,
            colour: [0.30 * shade, 0.52 * shade, 0.16 * shade],
        })
        .collect();
    leaves.push(Leaf {
        attach: twig_top,
        angle: -4.0 * deg,
        length: 30.0,
        half_width: 11.0,
        colour: [0.36, 0.58, 0.20],
    });

    let fill = [0.26, 0.42, 0.14];
    let n = LEAF_SIZE;
    let mut texels = Vec::with_capacity((n * n) as usize);
    for y in 0..n {
        for x in 0..n {
            let p = [x as f64 + 0.5, y as f64 + 0.5];
            let (dt, t) = segment_distance(p, twig_bottom, twig_top);
            let mut best_d = dt - (2.6 - 1.2 * t);
            let mut best_colour = TWIG;
            for leaf in &leaves {
                let (d, colour) = leaf.sample(p);
                if d < best_d {
                    best_d = d;
                    best_colour = colour;
                }
            }
            let alpha = coverage(best_d, EDGE_TEXELS);
            let colour = if alpha > 0.0 { best_colour } else { fill };
            texels.push([
                to_u8(colour[0]),
                to_u8(colour[1]),
                to_u8(colour[2]),
                to_u8(alpha),
            ]);
        }
    }
    Rgba {
        width: n,
        height: n,
        texels,
    }
}

/// The chain-link texture's size (square, texels).
pub(crate) const CHAIN_LINK_SIZE: u32 = 128;

/// Chain-link wire mesh, seamless under `REPEAT`: two families of diagonal wires (along
/// `x + y` and `x - y`) every 64 texels, so one tile holds 2 × 2 diamonds; wires 4.4 texels
/// thick with a 1.5-texel anti-aliased edge; galvanised grey, shaded as round wire.
pub(crate) fn chain_link() -> Rgba {
    let n = CHAIN_LINK_SIZE;
    let period = 64.0;
    let half = 2.2;
    let ramp = 1.5;
    let steel = [0.62, 0.64, 0.66];
    let mut texels = Vec::with_capacity((n * n) as usize);
    for y in 0..n {
        for x in 0..n {
            let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
            let wire = |k: f64| {
                let m = k / period;
                (m - m.round()).abs() * period / std::f64::consts::SQRT_2
            };
            let d = wire(px + py).min(wire(px - py));
            let alpha = coverage(d - half, ramp);
            let r = (d / half).min(1.0);
            let round = 1.0 - r * r;
            let shade = 0.55 + 0.45 * round;
            texels.push([
                to_u8(steel[0] * shade),
                to_u8(steel[1] * shade),
                to_u8(steel[2] * shade),
                to_u8(alpha),
            ]);
        }
    }
    Rgba {
        width: n,
        height: n,
        texels,
    }
}

/// The grate texture's size (square, texels).
pub(crate) const GRATE_SIZE: u32 = 64;

/// A steel grate with slanted slots, 4 × 4 slots per tile, each a parallelogram 5 texels wide
/// and 10 tall leaning right (so mirroring shows). Alpha is strictly 0 or 255: meant for
/// `NEAREST` filtering.
pub(crate) fn grate() -> Rgba {
    let n = GRATE_SIZE;
    let mut texels = Vec::with_capacity((n * n) as usize);
    for y in 0..n {
        for x in 0..n {
            let (lx, ly) = ((x % 16) as i32, (y % 16) as i32);
            let shift = (ly - 3) / 2;
            let slot = (3..13).contains(&ly) && (2 + shift..7 + shift).contains(&lx);
            // A little deterministic grain on the steel.
            let h = (x.wrapping_mul(73_856_093) ^ y.wrapping_mul(19_349_663)) % 17;
            let g = 96 + h as u8;
            texels.push(if slot {
                [40, 42, 44, 0]
            } else {
                [g, g + 4, g + 10, 255]
            });
        }
    }
    Rgba {
        width: n,
        height: n,
        texels,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn alphas(img: &Rgba) -> (usize, usize, usize) {
        let zero = img.texels.iter().filter(|t| t[3] == 0).count();
        let full = img.texels.iter().filter(|t| t[3] == 255).count();
        (zero, full, img.texels.len() - zero - full)
    }

    #[test]
    fn leaf_has_opaque_transparent_and_partial_texels_and_a_clear_border() {
        let img = leaf();
        let (zero, full, partial) = alphas(&img);
        assert!(
            zero > 10_000 && full > 10_000 && partial > 1_000,
            "{zero} {full} {partial}"
        );
        let n = img.width as usize;
        for y in 0..n {
            for x in 0..n {
                if x < 4 || y < 4 || x >= n - 4 || y >= n - 4 {
                    assert_eq!(img.texels[y * n + x][3], 0, "border texel ({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn chain_link_tiles_seamlessly() {
        let img = chain_link();
        let (zero, full, partial) = alphas(&img);
        assert!(zero > 0 && full > 0 && partial > 0);
        let n = img.width as usize;
        // The wire pattern is symmetric about the tile's edges, as a period-64 lattice is.
        for y in 0..n {
            for x in 0..n {
                let a = img.texels[y * n + x];
                let b = img.texels[y * n + (n - 1 - x)];
                assert_eq!(a, b, "({x}, {y})");
            }
        }
    }

    #[test]
    fn grate_alpha_is_binary() {
        let (zero, full, partial) = alphas(&grate());
        assert!(zero > 0 && full > 0);
        assert_eq!(partial, 0);
    }
}
