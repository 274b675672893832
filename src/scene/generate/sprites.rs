//! Leaf sprites of varied forests (see "Varied forests" in the module above): procedural
//! leaves, compound leaves and needle sprays, each drawn into its own cell of an atlas.
//!
//! A sprite is a union of *parts*, tapered stalks and blades, each with a signed distance in
//! texels (exact for stalks, first-order for blades), with round *holes* cut out of it
//! (`max(d, r - |p - c|)`); alpha is the built-in leaf's [`EDGE_TEXELS`]-wide linear ramp of
//! the distance, and a texel takes the colour of its nearest part. A sprite is designed in
//! texel-sized units around its stalk's foot, then scaled (by at most 1.4) and centred so that
//! every outline stays [`FIT_MARGIN`] texels inside the [`BORDER`] of its cell: the border
//! holds the sprite's transparent fill colour and nothing else.
//!
//! Drawing is O(cell texels) per sprite: the cell is cut into 16 × 16 bins of 16² texels, each
//! listing the parts and holes whose bounding boxes (widened by the ramp) reach it, so a texel
//! looks at a handful of parts however many a sprite has (a needle spray has up to about 100).

use std::f64::consts::PI;

use super::math::{self, Rng};
use super::textures::{EDGE_TEXELS, Rgba, coverage, mix, segment_distance, to_u8};
use super::{FOREST_SPRITE_CELL, ForestAtlases};

/// Fully transparent texels around each sprite inside its cell, on every side: two sprites'
/// outlines are at least `2 · (BORDER + FIT_MARGIN)` = 20 texels apart, so bilinear filtering
/// of the base level (and of the mip levels down to 8 × smaller) never mixes two sprites.
pub(crate) const BORDER: u32 = 8;

/// How far inside the border every outline stays (more than half the ramp, so even the
/// ramp's outer half is inside the cell's drawn area).
pub(crate) const FIT_MARGIN: f64 = 2.0;

/// The sprite families (see [`ForestAtlases::family`]).
pub(crate) const FAMILIES: [&str; 5] = ["leaf", "leafy twig", "pinnate", "palmate", "needles"];

/// The colour under the transparent texels of cells that hold no sprite.
const EMPTY_FILL: [f64; 3] = [0.26, 0.42, 0.14];

const BIN: u32 = 16;
const BINS: u32 = FOREST_SPRITE_CELL / BIN;

type P2 = [f64; 2];

fn add(a: P2, b: P2) -> P2 {
    [a[0] + b[0], a[1] + b[1]]
}

fn sub(a: P2, b: P2) -> P2 {
    [a[0] - b[0], a[1] - b[1]]
}

fn scale(a: P2, s: f64) -> P2 {
    [a[0] * s, a[1] * s]
}

fn dot(a: P2, b: P2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn length(a: P2) -> f64 {
    dot(a, a).sqrt()
}

/// `d` turned by `angle` radians, clockwise on the image (y down): [`UP`] turned by a positive
/// angle leans to the right.
fn turn(d: P2, angle: f64) -> P2 {
    let (s, c) = math::sin_cos(angle);
    [d[0] * c - d[1] * s, d[0] * s + d[1] * c]
}

/// Straight up the image.
const UP: P2 = [0.0, -1.0];

/// `x^(halves / 2)` for `x ≥ 0`, by products and one square root (no `powf`, whose last bit
/// may differ between C libraries).
fn half_pow(x: f64, halves: u32) -> f64 {
    let mut r = if halves % 2 == 1 { x.sqrt() } else { 1.0 };
    for _ in 0..halves / 2 {
        r *= x;
    }
    r
}

/// A stalk: the segment `a b`, radius `r0` at `a` tapering linearly to `r1` at `b`.
#[derive(Clone, Debug)]
struct Stalk {
    a: P2,
    b: P2,
    r0: f64,
    r1: f64,
}

impl Stalk {
    fn distance(&self, p: P2) -> f64 {
        let (d, t) = segment_distance(p, self.a, self.b);
        d - (self.r0 + (self.r1 - self.r0) * t)
    }
}

/// A blade: from `base` along the unit `dir` for `length`, its half width at `τ = along /
/// length` being `half_width · g(τ) / g(τ*) · m(τ)`, `g(τ) = τ^(a/2) (1 - τ)^(b/2)` (the
/// exponents in halves: `a = b = 1` an ellipse, `a = 2, b = 4` the built-in leaf's teardrop,
/// `b = 1` a round tip), `τ*` its peak, and `m(τ) ≤ 1` the outline's modulation: rounded lobes
/// `1 - lobe_depth · (1 - |sin(π · lobes · τ)|)` and triangular teeth.
#[derive(Clone, Debug)]
struct Blade {
    base: P2,
    dir: P2,
    length: f64,
    half_width: f64,
    a: u32,
    b: u32,
    lobes: f64,
    lobe_depth: f64,
    teeth: f64,
    tooth_depth: f64,
}

impl Blade {
    /// Half width at `tau` (texels; 0 outside `(0, 1)`).
    fn half(&self, tau: f64) -> f64 {
        if !(tau > 0.0 && tau < 1.0) {
            return 0.0;
        }
        let peak = f64::from(self.a) / f64::from(self.a + self.b);
        let g = half_pow(tau, self.a) * half_pow(1.0 - tau, self.b)
            / (half_pow(peak, self.a) * half_pow(1.0 - peak, self.b));
        let mut m = 1.0;
        if self.lobes > 0.0 {
            let (s, _) = math::sin_cos(PI * self.lobes * tau);
            m -= self.lobe_depth * (1.0 - s.abs());
        }
        if self.teeth > 0.0 {
            let x = self.teeth * tau;
            m -= self.tooth_depth * 2.0 * (x - x.floor() - 0.5).abs();
        }
        self.half_width * g * m
    }

    /// (signed distance, `τ`, `|across| / half_width`) at `p`: the distance to the outline
    /// across the blade divided by `√(1 + slope²)` (the slope measured over a texel), or the
    /// distance to the base or tip point beyond the ends.
    fn distance(&self, p: P2) -> (f64, f64, f64) {
        let rel = sub(p, self.base);
        let along = dot(rel, self.dir);
        let across = rel[1] * self.dir[0] - rel[0] * self.dir[1];
        let l = self.length;
        let d = if along <= 0.0 {
            length(rel)
        } else if along >= l {
            length([along - l, across])
        } else {
            let tau = along / l;
            let (t0, t1) = ((tau - 0.5 / l).max(0.0), (tau + 0.5 / l).min(1.0));
            let slope = ((self.half(t1) - self.half(t0)) / ((t1 - t0) * l)).clamp(-50.0, 50.0);
            (across.abs() - self.half(tau)) / (1.0 + slope * slope).sqrt()
        };
        (d, along / l, across.abs() / self.half_width)
    }
}

#[derive(Clone, Debug)]
enum Shape {
    Stalk(Stalk),
    Blade(Blade),
}

/// One part of a sprite: its shape, colour and bounding box (texels, before the ramp).
#[derive(Clone, Debug)]
struct Part {
    shape: Shape,
    colour: [f64; 3],
    lo: P2,
    hi: P2,
}

impl Part {
    fn new(shape: Shape, colour: [f64; 3]) -> Part {
        let (lo, hi) = match &shape {
            Shape::Stalk(s) => {
                let r = s.r0.max(s.r1);
                (
                    [s.a[0].min(s.b[0]) - r, s.a[1].min(s.b[1]) - r],
                    [s.a[0].max(s.b[0]) + r, s.a[1].max(s.b[1]) + r],
                )
            }
            Shape::Blade(b) => {
                // The rectangle from base to tip, half_width to either side.
                let tip = add(b.base, scale(b.dir, b.length));
                let w = [-b.dir[1] * b.half_width, b.dir[0] * b.half_width];
                let corners = [add(b.base, w), sub(b.base, w), add(tip, w), sub(tip, w)];
                let mut lo = corners[0];
                let mut hi = corners[0];
                for c in corners {
                    lo = [lo[0].min(c[0]), lo[1].min(c[1])];
                    hi = [hi[0].max(c[0]), hi[1].max(c[1])];
                }
                (lo, hi)
            }
        };
        Part {
            shape,
            colour,
            lo,
            hi,
        }
    }

    /// Signed distance and colour at `p`.
    fn sample(&self, p: P2) -> (f64, [f64; 3]) {
        match &self.shape {
            Shape::Stalk(s) => (s.distance(p), self.colour),
            Shape::Blade(b) => {
                let (d, tau, edge) = b.distance(p);
                let c = self.colour;
                let mut colour = mix(c, [0.8 * c[0], 0.85 * c[1], 0.7 * c[2]], edge.min(1.0));
                // A lighter midrib, fading towards the tip.
                let rib = coverage(edge * b.half_width - 0.8, 1.2) * (1.0 - tau).clamp(0.0, 1.0);
                colour = mix(colour, [0.68, 0.78, 0.42], 0.7 * rib);
                (d, colour)
            }
        }
    }

    /// The part scaled by `s` about the origin, then moved by `offset`.
    fn mapped(&self, s: f64, offset: P2) -> Part {
        let map = |p: P2| add(scale(p, s), offset);
        let shape = match &self.shape {
            Shape::Stalk(k) => Shape::Stalk(Stalk {
                a: map(k.a),
                b: map(k.b),
                r0: k.r0 * s,
                r1: k.r1 * s,
            }),
            Shape::Blade(b) => Shape::Blade(Blade {
                base: map(b.base),
                length: b.length * s,
                half_width: b.half_width * s,
                ..b.clone()
            }),
        };
        Part::new(shape, self.colour)
    }
}

/// A round hole (or a bite, where it straddles an outline).
#[derive(Clone, Copy, Debug)]
struct Hole {
    centre: P2,
    radius: f64,
}

/// How one sprite's blades look: the profile exponents, width and outline modulation.
#[derive(Clone, Copy, Debug)]
struct BladeStyle {
    a: u32,
    b: u32,
    /// Half width over length.
    width: f64,
    lobes: f64,
    lobe_depth: f64,
    teeth: f64,
    tooth_depth: f64,
}

/// The profiles `(a, b)` a sprite picks from (exponents in halves; see [`Blade`]).
const PROFILES: [(u32, u32); 8] = [
    (2, 4),
    (1, 1),
    (2, 2),
    (1, 2),
    (2, 1),
    (1, 3),
    (3, 2),
    (2, 3),
];

fn pick<T: Copy>(rng: &mut Rng, from: &[T]) -> T {
    from[(rng.next_u64() % from.len() as u64) as usize]
}

impl BladeStyle {
    /// A random style: half width `width` times the length, lobed with probability `lobed`,
    /// toothed with probability `toothed`.
    fn random(rng: &mut Rng, width: (f64, f64), lobed: f64, toothed: f64) -> BladeStyle {
        let (a, b) = pick(rng, &PROFILES);
        let width = rng.range(width.0, width.1);
        let (lobes, lobe_depth) = if rng.unit() < lobed {
            (
                f64::from(pick(rng, &[3u32, 4, 5, 6, 7])),
                rng.range(0.2, 0.55),
            )
        } else {
            (0.0, 0.0)
        };
        let (teeth, tooth_depth) = if rng.unit() < toothed {
            (rng.range(10.0, 28.0), rng.range(0.04, 0.1))
        } else {
            (0.0, 0.0)
        };
        BladeStyle {
            a,
            b,
            width,
            lobes,
            lobe_depth,
            teeth,
            tooth_depth,
        }
    }

    fn blade(&self, base: P2, dir: P2, length: f64) -> Blade {
        Blade {
            base,
            dir,
            length,
            half_width: self.width * length,
            a: self.a,
            b: self.b,
            lobes: self.lobes,
            lobe_depth: self.lobe_depth,
            teeth: self.teeth,
            tooth_depth: self.tooth_depth,
        }
    }
}

/// A leaf colour (sRGB `[0, 1]`): mostly greens, one in six autumnal.
fn leaf_colour(rng: &mut Rng) -> [f64; 3] {
    if rng.unit() < 1.0 / 6.0 {
        [
            rng.range(0.55, 0.8),
            rng.range(0.25, 0.5),
            rng.range(0.05, 0.15),
        ]
    } else {
        let shade = rng.range(0.8, 1.15);
        [
            0.30 * shade * rng.range(0.8, 1.2),
            0.52 * shade,
            0.16 * shade * rng.range(0.7, 1.3),
        ]
    }
}

fn stem_colour(rng: &mut Rng) -> [f64; 3] {
    let shade = rng.range(0.85, 1.15);
    if rng.unit() < 0.5 {
        [0.37 * shade, 0.28 * shade, 0.16 * shade]
    } else {
        [0.36 * shade, 0.50 * shade, 0.20 * shade]
    }
}

fn jitter(c: [f64; 3], rng: &mut Rng) -> [f64; 3] {
    let s = rng.range(0.9, 1.1);
    [c[0] * s, c[1] * s, c[2] * s]
}

/// A sprite being designed (texel-sized units, the stalk's foot at the origin, growing up -y).
#[derive(Debug, Default)]
struct Design {
    parts: Vec<Part>,
    holes: Vec<Hole>,
    /// Indices into `parts` of the blades, where holes may be cut.
    blades: Vec<usize>,
}

impl Design {
    fn stalk(&mut self, a: P2, b: P2, r0: f64, r1: f64, colour: [f64; 3]) {
        self.parts
            .push(Part::new(Shape::Stalk(Stalk { a, b, r0, r1 }), colour));
    }

    fn blade(&mut self, blade: Blade, colour: [f64; 3]) {
        self.blades.push(self.parts.len());
        self.parts.push(Part::new(Shape::Blade(blade), colour));
    }

    /// A leaflet: a short stalk from `at` along `dir`, then a blade of `style`.
    fn leaflet(
        &mut self,
        style: &BladeStyle,
        at: P2,
        dir: P2,
        length: f64,
        stalk: f64,
        colours: ([f64; 3], [f64; 3]),
    ) {
        let base = add(at, scale(dir, stalk));
        if stalk > 0.0 {
            self.stalk(at, base, 1.4, 1.1, colours.1);
        }
        self.blade(style.blade(base, dir, length), colours.0);
    }

    /// Up to `most` holes and bites in random blades: a bite straddles the outline, a hole
    /// lies inside; both at least 2.5 units across.
    fn holes(&mut self, rng: &mut Rng, most: u64) {
        if self.blades.is_empty() {
            return;
        }
        let count = rng.next_u64() % (most + 1);
        for _ in 0..count {
            let i = pick(rng, &self.blades);
            let Shape::Blade(b) = &self.parts[i].shape else {
                continue;
            };
            let tau = rng.range(0.2, 0.8);
            let half = b.half(tau);
            let side = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
            let (across, radius) = if rng.unit() < 0.5 {
                (half * rng.range(0.85, 1.05), half * rng.range(0.25, 0.5))
            } else {
                (half * rng.range(0.0, 0.5), half * rng.range(0.12, 0.3))
            };
            if radius < 2.5 {
                continue;
            }
            let perp = [-b.dir[1], b.dir[0]];
            let centre = add(
                add(b.base, scale(b.dir, tau * b.length)),
                scale(perp, side * across),
            );
            self.holes.push(Hole { centre, radius });
        }
    }
}

/// One sprite, fitted into a cell (cell-local texel coordinates).
#[derive(Debug)]
pub(crate) struct Sprite {
    parts: Vec<Part>,
    holes: Vec<Hole>,
    /// The colour under its transparent texels.
    fill: [f64; 3],
    /// Per bin (row-major, [`BINS`]²), the parts and holes reaching it.
    bins: Vec<(Vec<u16>, Vec<u16>)>,
}

/// A single leaf on a petiole: any profile, often lobed or toothed, often bitten.
fn single_leaf(d: &mut Design, rng: &mut Rng) {
    let (leaf, stem) = (leaf_colour(rng), stem_colour(rng));
    let petiole = rng.range(12.0, 40.0);
    d.stalk([0.0, 0.0], [0.0, -petiole], 2.4, 1.8, stem);
    let style = BladeStyle::random(rng, (0.14, 0.42), 0.35, 0.4);
    let dir = turn(UP, rng.range(-0.25, 0.25));
    let length = rng.range(150.0, 210.0);
    d.blade(style.blade([0.0, -petiole], dir, length), leaf);
    d.holes(rng, 3);
}

/// A twig of 3–9 simple leaves, alternate or opposite, shrinking towards the tip, often with
/// a terminal leaf (the built-in leaf texture is one of these).
fn leafy_twig(d: &mut Design, rng: &mut Rng) {
    let (leaf, stem) = (leaf_colour(rng), stem_colour(rng));
    let height = rng.range(170.0, 220.0);
    let top = [rng.range(-25.0, 25.0), -height];
    d.stalk([0.0, 0.0], top, 2.8, 1.4, stem);
    let axis = scale(top, 1.0 / length(top));
    let style = BladeStyle::random(rng, (0.14, 0.36), 0.15, 0.35);
    let first = rng.range(55.0, 90.0);
    let shrink = rng.range(0.5, 0.95);
    let angle = rng.range(0.5, 1.2);
    let opposite = rng.unit() < 0.3;
    let nodes = 3 + rng.next_u64() % 7;
    for i in 0..nodes {
        let t = 0.15 + 0.8 * (i as f64 + 0.5) / nodes as f64 + rng.range(-0.03, 0.03);
        let at = scale(top, t);
        let length = first * (1.0 - (1.0 - shrink) * t);
        let side = if i % 2 == 0 { 1.0 } else { -1.0 };
        let sides: &[f64] = if opposite { &[1.0, -1.0] } else { &[side] };
        for &s in sides {
            let dir = turn(axis, s * (angle + rng.range(-0.1, 0.1)));
            let c = jitter(leaf, rng);
            d.leaflet(&style, at, dir, length, rng.range(3.0, 8.0), (c, stem));
        }
    }
    if rng.unit() < 0.7 {
        let dir = turn(axis, rng.range(-0.15, 0.15));
        let c = jitter(leaf, rng);
        d.leaflet(&style, top, dir, first * shrink, 0.0, (c, stem));
    }
    d.holes(rng, 2);
}

/// A pinnate compound leaf: a rachis with 2–6 pairs of leaflets, opposite or alternate,
/// usually a terminal one.
fn pinnate(d: &mut Design, rng: &mut Rng) {
    let (leaf, stem) = (leaf_colour(rng), stem_colour(rng));
    let height = rng.range(170.0, 225.0);
    let top = [rng.range(-15.0, 15.0), -height];
    d.stalk([0.0, 0.0], top, 2.2, 1.0, stem);
    let axis = scale(top, 1.0 / length(top));
    let style = BladeStyle::random(rng, (0.18, 0.38), 0.05, 0.4);
    let pairs = 2 + rng.next_u64() % 5;
    let opposite = rng.unit() < 0.65;
    let leaflet = rng.range(45.0, 85.0);
    let taper = rng.range(0.6, 1.0);
    let angle = rng.range(0.7, 1.35);
    let first = rng.range(0.2, 0.35);
    let step = (0.92 - first) / (pairs as f64 - 1.0).max(1.0);
    for k in 0..pairs {
        let t = first + step * k as f64;
        let length = leaflet * (1.0 - (1.0 - taper) * k as f64 / pairs as f64);
        for s in [1.0, -1.0] {
            let t = if opposite { t } else { t + 0.25 * s * step };
            let dir = turn(axis, s * angle);
            let c = jitter(leaf, rng);
            d.leaflet(
                &style,
                scale(top, t),
                dir,
                length,
                rng.range(3.0, 6.0),
                (c, stem),
            );
        }
    }
    if rng.unit() < 0.75 {
        let c = jitter(leaf, rng);
        d.leaflet(
            &style,
            top,
            axis,
            leaflet * rng.range(0.9, 1.2),
            3.0,
            (c, stem),
        );
    }
    d.holes(rng, 2);
}

/// A palmate leaf: 3–9 blades fanning from the top of a petiole, the middle one longest;
/// wide overlapping blades make a maple, narrow ones a chestnut.
fn palmate(d: &mut Design, rng: &mut Rng) {
    let (leaf, stem) = (leaf_colour(rng), stem_colour(rng));
    let petiole = rng.range(25.0, 70.0);
    let top = [0.0, -petiole];
    d.stalk([0.0, 0.0], top, 2.6, 2.0, stem);
    let style = BladeStyle::random(rng, (0.12, 0.40), 0.25, 0.5);
    let blades = pick(rng, &[3u32, 5, 5, 7, 7, 9]);
    let half_spread = 0.5 * rng.range(1.6, 4.6);
    let middle = rng.range(110.0, 160.0);
    let decay = rng.range(0.55, 0.95);
    let centre = f64::from(blades - 1) / 2.0;
    for j in 0..blades {
        let off = f64::from(j) - centre;
        let dir = turn(UP, off / centre * half_spread);
        let mut length = middle;
        for _ in 0..(off.abs() as u32) {
            length *= decay;
        }
        let c = jitter(leaf, rng);
        d.blade(
            style.blade(add(top, scale(dir, rng.range(0.0, 4.0))), dir, length),
            c,
        );
    }
    d.holes(rng, 2);
}

/// A needle spray: a twig with needles along both sides (a bottle brush), or bundles of 2–5
/// needles (fascicles) at 5–10 points.
fn needles(d: &mut Design, rng: &mut Rng) {
    let needle = [
        rng.range(0.12, 0.2),
        rng.range(0.30, 0.42),
        rng.range(0.14, 0.24),
    ];
    let stem = stem_colour(rng);
    let height = rng.range(170.0, 225.0);
    let top = [rng.range(-20.0, 20.0), -height];
    d.stalk([0.0, 0.0], top, 3.0, 1.6, stem);
    let axis = scale(top, 1.0 / length(top));
    if rng.unit() < 0.55 {
        let spacing = rng.range(5.0, 10.0);
        let angle = rng.range(0.45, 1.1);
        let first = rng.range(30.0, 60.0);
        let radius = rng.range(1.4, 2.1);
        let mut along = rng.range(10.0, 20.0);
        while along < height {
            let t = along / height;
            for s in [1.0, -1.0] {
                let dir = turn(axis, s * (angle + rng.range(-0.1, 0.1)));
                let length = first * (1.0 - 0.4 * t) * rng.range(0.85, 1.15);
                let at = scale(top, t);
                let c = jitter(needle, rng);
                d.stalk(at, add(at, scale(dir, length)), radius, 0.5 * radius, c);
            }
            along += spacing;
        }
        for s in [-0.2, 0.0, 0.2] {
            let dir = turn(axis, s);
            d.stalk(
                top,
                add(top, scale(dir, 0.6 * first)),
                radius,
                0.5 * radius,
                needle,
            );
        }
    } else {
        let bundles = 5 + rng.next_u64() % 6;
        let radius = rng.range(1.4, 1.9);
        let angle = rng.range(0.5, 1.0);
        for i in 0..bundles {
            let t = 0.2 + 0.8 * (i as f64 + 1.0) / bundles as f64;
            let at = scale(top, t.min(1.0));
            let side = if i % 2 == 0 { 1.0 } else { -1.0 };
            let count = 2 + rng.next_u64() % 4;
            let spread = rng.range(0.25, 0.9);
            let length = rng.range(50.0, 90.0);
            for k in 0..count {
                let fan = spread * (k as f64 / (count - 1) as f64 - 0.5);
                let dir = turn(axis, side * angle + fan);
                let c = jitter(needle, rng);
                d.stalk(at, add(at, scale(dir, length)), radius, 0.5 * radius, c);
            }
        }
    }
}

impl Sprite {
    /// A sprite of family `family` (an index into [`FAMILIES`]), its shape drawn from `rng`.
    pub(crate) fn new(family: usize, rng: &mut Rng) -> Sprite {
        let mut design = Design::default();
        match family % FAMILIES.len() {
            0 => single_leaf(&mut design, rng),
            1 => leafy_twig(&mut design, rng),
            2 => pinnate(&mut design, rng),
            3 => palmate(&mut design, rng),
            _ => needles(&mut design, rng),
        }
        Sprite::fit(design)
    }

    /// Scales (at most 1.4 times) and centres `design` into the cell, inside its border.
    fn fit(design: Design) -> Sprite {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in &design.parts {
            lo = [lo[0].min(p.lo[0]), lo[1].min(p.lo[1])];
            hi = [hi[0].max(p.hi[0]), hi[1].max(p.hi[1])];
        }
        let cell = f64::from(FOREST_SPRITE_CELL);
        let room = cell - 2.0 * (f64::from(BORDER) + FIT_MARGIN);
        let s = (room / (hi[0] - lo[0]))
            .min(room / (hi[1] - lo[1]))
            .min(1.4);
        let offset = sub([0.5 * cell, 0.5 * cell], scale(add(lo, hi), 0.5 * s));
        let parts: Vec<Part> = design.parts.iter().map(|p| p.mapped(s, offset)).collect();
        let holes: Vec<Hole> = design
            .holes
            .iter()
            .map(|h| Hole {
                centre: add(scale(h.centre, s), offset),
                radius: h.radius * s,
            })
            .collect();
        // Under the transparent texels: the parts' mean colour, a little darker.
        let sum = parts.iter().fold([0.0; 3], |s, p| {
            [s[0] + p.colour[0], s[1] + p.colour[1], s[2] + p.colour[2]]
        });
        let fill = scale3(sum, 0.85 / parts.len() as f64);

        // The bins each part's and hole's box reaches, widened by the ramp.
        let mut bins = vec![(Vec::new(), Vec::new()); (BINS * BINS) as usize];
        let reach = EDGE_TEXELS;
        let bin_range = |lo: f64, hi: f64| {
            let b =
                |x: f64| ((x / f64::from(BIN)).floor().clamp(0.0, f64::from(BINS - 1))) as usize;
            b(lo - reach)..=b(hi + reach)
        };
        for (i, p) in parts.iter().enumerate() {
            for by in bin_range(p.lo[1], p.hi[1]) {
                for bx in bin_range(p.lo[0], p.hi[0]) {
                    bins[by * BINS as usize + bx].0.push(i as u16);
                }
            }
        }
        for (i, h) in holes.iter().enumerate() {
            for by in bin_range(h.centre[1] - h.radius, h.centre[1] + h.radius) {
                for bx in bin_range(h.centre[0] - h.radius, h.centre[0] + h.radius) {
                    bins[by * BINS as usize + bx].1.push(i as u16);
                }
            }
        }
        Sprite {
            parts,
            holes,
            fill,
            bins,
        }
    }

    /// Alpha `[0, 1]` and colour of the texel whose centre is `p` (cell-local).
    fn texel(&self, p: P2) -> (f64, [f64; 3]) {
        let bx = (p[0] / f64::from(BIN)) as usize;
        let by = (p[1] / f64::from(BIN)) as usize;
        let (parts, holes) = &self.bins[by * BINS as usize + bx];
        let reach = EDGE_TEXELS;
        let mut best = f64::INFINITY;
        let mut colour = self.fill;
        for &i in parts {
            let part = &self.parts[i as usize];
            if p[0] < part.lo[0] - reach
                || p[0] > part.hi[0] + reach
                || p[1] < part.lo[1] - reach
                || p[1] > part.hi[1] + reach
            {
                continue;
            }
            let (d, c) = part.sample(p);
            if d < best {
                best = d;
                colour = c;
            }
        }
        if best == f64::INFINITY {
            return (0.0, self.fill);
        }
        for &i in holes {
            let h = self.holes[i as usize];
            best = best.max(h.radius - length(sub(p, h.centre)));
        }
        let alpha = coverage(best, EDGE_TEXELS);
        (alpha, if alpha > 0.0 { colour } else { self.fill })
    }

    /// Draws the sprite into the cell of `atlas` whose top-left texel is `origin`: the whole
    /// cell, its border transparent.
    pub(crate) fn draw(&self, atlas: &mut Rgba, origin: [u32; 2]) {
        let n = FOREST_SPRITE_CELL;
        let width = atlas.width as usize;
        for y in 0..n {
            let row = (origin[1] + y) as usize * width + origin[0] as usize;
            for x in 0..n {
                let inside = (BORDER..n - BORDER).contains(&x) && (BORDER..n - BORDER).contains(&y);
                let (alpha, colour) = if inside {
                    self.texel([f64::from(x) + 0.5, f64::from(y) + 0.5])
                } else {
                    (0.0, self.fill)
                };
                atlas.texels[row + x as usize] = texel(colour, alpha);
            }
        }
    }
}

fn scale3(c: [f64; 3], s: f64) -> [f64; 3] {
    [c[0] * s, c[1] * s, c[2] * s]
}

fn texel(colour: [f64; 3], alpha: f64) -> [u8; 4] {
    [
        to_u8(colour[0]),
        to_u8(colour[1]),
        to_u8(colour[2]),
        to_u8(alpha),
    ]
}

/// The seeds of a forest's sprites: drawn in order from one generator of the forest's seed,
/// so every atlas can be drawn on its own (in parallel) with the same result.
pub(crate) fn sprite_seeds(variety: usize, seed: u64) -> Vec<u64> {
    let mut rng = Rng::new(seed ^ 0x5350_5249_5445_5321); // "SPRITES!"
    (0..variety).map(|_| rng.next_u64()).collect()
}

/// Atlas `atlas` of `layout` (sprite `s` drawn from `Rng::new(seeds[s])`), every cell that
/// holds no sprite transparent.
pub(crate) fn atlas(layout: &ForestAtlases, atlas: usize, seeds: &[u64]) -> Rgba {
    let n = super::FOREST_ATLAS_SIZE;
    let mut image = Rgba {
        width: n,
        height: n,
        texels: vec![texel(EMPTY_FILL, 0.0); (n * n) as usize],
    };
    for sprite in (atlas..layout.variety).step_by(layout.atlases) {
        let (_, origin) = layout.cell(sprite);
        Sprite::new(layout.family(sprite), &mut Rng::new(seeds[sprite])).draw(&mut image, origin);
    }
    image
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell_alphas(family: usize, seed: u64) -> Vec<u8> {
        let mut image = Rgba {
            width: FOREST_SPRITE_CELL,
            height: FOREST_SPRITE_CELL,
            texels: vec![[0; 4]; (FOREST_SPRITE_CELL * FOREST_SPRITE_CELL) as usize],
        };
        Sprite::new(family, &mut Rng::new(seed)).draw(&mut image, [0, 0]);
        image.texels.iter().map(|t| t[3]).collect()
    }

    #[test]
    fn every_family_has_soft_outlines_inside_a_clear_border() {
        let n = FOREST_SPRITE_CELL as usize;
        let b = BORDER as usize;
        for sprite in 0..40 {
            let alphas = cell_alphas(sprite, 1000 + sprite as u64);
            let family = FAMILIES[sprite % FAMILIES.len()];
            let zero = alphas.iter().filter(|&&a| a == 0).count();
            let full = alphas.iter().filter(|&&a| a == 255).count();
            let passing = alphas.iter().filter(|&&a| a >= 128).count();
            let partial = alphas.len() - zero - full;
            // Needles are thin: fewer texels fully opaque, but plenty past the cutoff.
            assert!(
                full > 200 && passing > 2000 && zero > 10_000 && partial > 500,
                "sprite {sprite} ({family}): {zero} transparent, {full} opaque, {passing} \
                 past 0.5, {partial} between"
            );
            // Nothing reaches into the border's ring, nor the fit margin's outer half.
            for y in 0..n {
                for x in 0..n {
                    if x < b + 1 || y < b + 1 || x >= n - b - 1 || y >= n - b - 1 {
                        assert_eq!(
                            alphas[y * n + x],
                            0,
                            "sprite {sprite} ({family}) ({x}, {y})"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn sprites_differ_and_repeat_with_their_seed() {
        let a = cell_alphas(2, 1);
        assert_eq!(a, cell_alphas(2, 1));
        assert_ne!(a, cell_alphas(2, 2));
        assert_ne!(a, cell_alphas(3, 1));
    }

    #[test]
    fn half_pow_is_the_power() {
        for x in [0.0, 0.25, 0.5, 0.9] {
            for h in 0..6 {
                let want = f64::powf(x, f64::from(h) / 2.0);
                assert!((half_pow(x, h) - want).abs() < 1e-15, "{x}^({h}/2)");
            }
        }
    }
}
