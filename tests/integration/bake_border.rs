//! The exact bake at texture borders, under every wrap mode (clamp to edge, repeat, mirrored
//! repeat), against a brute-force oracle written here from the glTF sampling rules alone (no
//! code of the baker or of `micromap::alpha`).
//!
//! The textures are smooth 8-bit gradients whose column (or row, or corner) at the texture's
//! edge sits just below the cutoff, or just above it: the case where micro-triangles that touch
//! the border must still be called transparent (or opaque) when the whole region they cover,
//! wrapped as the sampler wraps, is on one side. UV rectangles cover the texture, cross its
//! borders on both axes and both signs, and meet its corners. Both formats.
//!
//! The oracle is exact because the gradients run along one axis: the bilinear alpha is then a
//! piecewise-linear function of that texel coordinate alone (linear between texel centres,
//! the texels wrapped as the sampler wraps), so its range over a micro-triangle is its range
//! over the micro-triangle's extent on that axis, reached at the extent's ends or at a texel
//! centre inside. With the baker's stated margins (`position_margin` texels around the
//! micro-triangle; around the cutoff, its `margin` for the steepest square of the gradient,
//! `error + per_spread · L` with `L` the largest step between neighbouring texels, at least the
//! margin of every square the micro-triangle reads):
//! - if the range is below `cutoff − margin`, the micro-triangle is transparent and a tight bake
//!   must say so (likewise opaque): this is where a 1/255 step matters, and where a margin that
//!   ignored the gradient (2⁻²⁰ + 2·position, about 0.0039 on a 1024² texture, wider than half an
//!   8-bit step) called the micro-triangles unknown;
//! - if it holds values on both sides of the cutoff, a conservative bake must call it unknown
//!   (in 2-state, whichever side it leans to).

use ommscope::micromap::alpha::{AlphaTest, AlphaTexture, Filter, Texels, Wrap};
use ommscope::micromap::bake::{Mode, TriangleBaker};
use ommscope::micromap::index::{Level, MicroTriangle};
use ommscope::micromap::state::{Format, OpacityState};

/// A texture as the oracle reads it: 8-bit alpha values over 255.
struct Texture {
    width: u32,
    height: u32,
    alpha: Vec<f32>,
}

/// The texel index that integer texel coordinate `i` reads under `wrap` (glTF, as OpenGL).
fn wrap_index(wrap: Wrap, i: i64, n: u32) -> usize {
    let n = n as i64;
    let k = match wrap {
        Wrap::ClampToEdge => i.clamp(0, n - 1),
        Wrap::Repeat => i.rem_euclid(n),
        Wrap::MirroredRepeat => {
            let m = i.rem_euclid(2 * n);
            if m < n { m } else { 2 * n - 1 - m }
        }
    };
    k as usize
}

/// The along-axis alpha at texel coordinate `x` (texel centres at integers after the −0.5
/// shift): linear between the two nearest texels of `line`, wrapped as `wrap` says.
fn line_alpha(line: &[f32], wrap: Wrap, x: f64) -> f64 {
    let n = line.len() as u32;
    let x0 = x.floor();
    let f = x - x0;
    let at = |i: i64| line[wrap_index(wrap, i, n)] as f64;
    at(x0 as i64) * (1.0 - f) + at(x0 as i64 + 1) * f
}

/// The exact range of the along-axis alpha over texel coordinates `[x0, x1]`.
fn line_range(line: &[f32], wrap: Wrap, x0: f64, x1: f64) -> (f64, f64) {
    let mut lo = line_alpha(line, wrap, x0).min(line_alpha(line, wrap, x1));
    let mut hi = line_alpha(line, wrap, x0).max(line_alpha(line, wrap, x1));
    let mut k = x0.floor() as i64 + 1;
    while (k as f64) < x1 {
        let a = line[wrap_index(wrap, k, line.len() as u32)] as f64;
        lo = lo.min(a);
        hi = hi.max(a);
        k += 1;
    }
    (lo, hi)
}

/// Gradient textures whose edge sits just off the cutoff (alpha `edge`/255 there), falling or
/// rising towards it, along x (`axis` 0) or y (1): `(name, texture, axis, the 8-bit line)`.
fn gradients(size: u32, edge: u8) -> Vec<(String, Texture, usize, Vec<f32>)> {
    let n = size as f32 - 1.0;
    let e = edge as f32;
    let rising: Vec<f32> = (0..size)
        .map(|i| (e * i as f32 / n).round() / 255.0)
        .collect();
    let falling: Vec<f32> = (0..size)
        .map(|i| (255.0 - (255.0 - e) * i as f32 / n).round() / 255.0)
        .collect();
    let mut out = Vec::new();
    for (name, line) in [
        ("rising to the far edge", rising),
        ("falling to the far edge", falling),
    ] {
        for axis in [0, 1] {
            let alpha = (0..size * size)
                .map(|k| line[if axis == 0 { k % size } else { k / size } as usize])
                .collect();
            let label = format!("{} {name}", ["x", "y"][axis]);
            out.push((
                label,
                Texture {
                    width: size,
                    height: size,
                    alpha,
                },
                axis,
                line.clone(),
            ));
        }
    }
    // The same lines reversed: the edge value at the near edge (x = 0 or y = 0).
    let reversed: Vec<_> = out
        .iter()
        .map(|(name, t, axis, line)| {
            let line: Vec<f32> = line.iter().rev().copied().collect();
            let alpha = (0..size * size)
                .map(|k| line[if *axis == 0 { k % size } else { k / size } as usize])
                .collect();
            let _ = t;
            (
                format!("{name}, reversed"),
                Texture {
                    width: size,
                    height: size,
                    alpha,
                },
                *axis,
                line,
            )
        })
        .collect();
    out.extend(reversed);
    out
}

/// `(u0, v0, u1, v1)` rectangles: the texture itself, across each border, around a corner.
const RECTS: [(f32, f32, f32, f32); 6] = [
    (0.0, 0.0, 1.0, 1.0),
    (0.5, 0.0, 1.5, 1.0),
    (-0.5, 0.0, 0.5, 1.0),
    (0.0, 0.5, 1.0, 1.5),
    (0.0, -0.5, 1.0, 0.5),
    (0.75, 0.75, 1.25, 1.25),
];

/// The two triangles of a UV rectangle, corners as a quad's.
fn rect_triangles((u0, v0, u1, v1): (f32, f32, f32, f32)) -> [[[f32; 2]; 3]; 2] {
    [
        [[u0, v0], [u1, v0], [u0, v1]],
        [[u1, v1], [u0, v1], [u1, v0]],
    ]
}

/// What the oracle knows of one micro-triangle.
#[derive(Debug)]
enum Truth {
    /// Every point is below the cutoff by more than the margin.
    Transparent,
    /// Every point is above it by more than the margin.
    Opaque,
    /// Values on both sides.
    Mixed,
    /// Within the margin of the cutoff.
    Near,
}

/// The exact class of micro-triangle `tri` of the triangle with UV corners `uvs`.
fn truth(
    line: &[f32],
    axis: usize,
    wrap: Wrap,
    uvs: &[[f32; 2]; 3],
    tri: &MicroTriangle,
    (cutoff, alpha_margin, position_margin): (f64, f64, f64),
) -> Truth {
    let n = line.len() as f64;
    let coordinate = |k: usize| {
        let [bu, bv] = tri.corner_uv(k);
        let (bu, bv) = (bu as f64, bv as f64);
        let w = 1.0 - bu - bv;
        let uv =
            (uvs[0][axis] as f64) * w + (uvs[1][axis] as f64) * bu + (uvs[2][axis] as f64) * bv;
        uv * n - 0.5
    };
    let xs = [coordinate(0), coordinate(1), coordinate(2)];
    let x0 = xs.iter().copied().fold(f64::INFINITY, f64::min) - position_margin;
    let x1 = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max) + position_margin;
    let (lo, hi) = line_range(line, wrap, x0, x1);
    if hi <= cutoff - alpha_margin {
        Truth::Transparent
    } else if lo >= cutoff + alpha_margin {
        Truth::Opaque
    } else if lo < cutoff && hi >= cutoff {
        Truth::Mixed
    } else {
        Truth::Near
    }
}

#[test]
fn micro_triangles_at_the_border_are_as_tight_as_the_oracle_allows() {
    let cutoff = 0.5f64;
    let mut checked = [0usize; 4];
    let mut failures = Vec::new();
    for size in [16u32, 17, 1024] {
        let edges: &[u8] = if size == 17 { &[126, 129] } else { &[127, 128] };
        let levels: &[u32] = if size == 1024 { &[4] } else { &[2, 4, 6] };
        for &edge in edges {
            for (name, texture, axis, line) in gradients(size, edge) {
                // Under repeat the seam (last texel to first) is a step too.
                let seam = (line[0] - line[line.len() - 1]).abs() as f64;
                let steepest = line
                    .windows(2)
                    .map(|p| (p[1] - p[0]).abs() as f64)
                    .fold(0.0, f64::max);
                for wrap in [Wrap::ClampToEdge, Wrap::Repeat, Wrap::MirroredRepeat] {
                    let steepest = if wrap == Wrap::Repeat {
                        steepest.max(seam)
                    } else {
                        steepest
                    };
                    let test = AlphaTest {
                        texture: Some(AlphaTexture {
                            width: texture.width,
                            height: texture.height,
                            texels: Texels::F32(&texture.alpha),
                            wrap_s: wrap,
                            wrap_t: wrap,
                            filter: Filter::Bilinear,
                        }),
                        constant: 1.0,
                        cutoff: cutoff as f32,
                    };
                    let baker = TriangleBaker::new(test, 1.5);
                    for rect in RECTS {
                        for uvs in rect_triangles(rect) {
                            for &level in levels {
                                let level = Level::new(level).unwrap();
                                for format in [Format::FourState, Format::TwoState] {
                                    let states = baker.bake(uvs, level, format, Mode::Exact);
                                    for (i, &state) in states.iter().enumerate() {
                                        let tri =
                                            MicroTriangle::from_index(i as u32, level).unwrap();
                                        let margins = (
                                            cutoff,
                                            baker.margin.at(steepest),
                                            baker.position_margin,
                                        );
                                        let truth = truth(&line, axis, wrap, &uvs, &tri, margins);
                                        let ok = match (&truth, format) {
                                            (Truth::Transparent, _) => {
                                                state == OpacityState::Transparent
                                            }
                                            (Truth::Opaque, _) => state == OpacityState::Opaque,
                                            (Truth::Mixed, Format::FourState) => !state.is_known(),
                                            _ => true,
                                        };
                                        let slot = match truth {
                                            Truth::Transparent => 0,
                                            Truth::Opaque => 1,
                                            Truth::Mixed => 2,
                                            Truth::Near => 3,
                                        };
                                        checked[slot] += 1;
                                        if !ok {
                                            failures.push(format!(
                                                "{size}² {name}, edge {edge}, {wrap:?}, rect {rect:?}, \
                                                 triangle {uvs:?}, level {}, {format:?}: \
                                                 micro-triangle {i} is {state} but the oracle says {truth:?}",
                                                level.get()
                                            ));
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    eprintln!(
        "checked {} transparent, {} opaque, {} mixed, {} too near to call",
        checked[0], checked[1], checked[2], checked[3]
    );
    assert!(
        checked[0] > 500 && checked[1] > 500 && checked[2] > 500,
        "{checked:?}"
    );
    assert!(
        failures.is_empty(),
        "{} micro-triangles off the oracle, first ones:\n{}",
        failures.len(),
        failures[..failures.len().min(20)].join("\n")
    );
}
