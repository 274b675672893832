//! Baking one triangle: its micro-triangles' states from the alpha test, exactly (conservative
//! and tight, by the texel squares each micro-triangle overlaps) or by one sample at the
//! centroid.

use std::sync::OnceLock;

use glam::DVec2;

use super::grid::{SquareClass, SquareGrid};
use super::polygon::{Bilinear, Polygon};
use super::{Mode, Verdict};
use crate::micromap::alpha::{AlphaTest, Filter, floor_to_int_f64 as floor};
use crate::micromap::index::{Level, MicroTriangle};
use crate::micromap::state::{Format, OpacityState};

/// Relative position error allowed for a hit's texel coordinate: `2^-19` of its magnitude
/// (16 f32 ulps: barycentric interpolation of the UVs plus the scaling by the texture size).
const POSITION_ULPS: f64 = 1.0 / (1u64 << 19) as f64;

/// Absolute error allowed for the f32 bilinear blend of values in `[0, 1]`: `2^-20`.
const ALPHA_ERROR: f64 = 1.0 / (1u64 << 20) as f64;

/// The alpha test of one material, prepared for baking many triangles.
///
/// Classification is conservative against the f32 alpha test that a hit shader runs
/// ([`AlphaTest::passes`] at the f32-interpolated UV): a micro-triangle is opaque only if every
/// point within `position_margin` texels of it has an exact alpha `>= cutoff + alpha_margin`
/// (transparent: `<= cutoff - alpha_margin`), where the margins bound the f32 errors. It is
/// tight up to those margins: a micro-triangle is marked unknown only if the exact alpha
/// reaches within `alpha_margin` of the cutoff on it (or within `position_margin` texels of
/// it, for nearest filtering), which includes alpha exactly at the cutoff: such a
/// micro-triangle is unknown, so the GPU's f32 evaluation can never contradict the bake.
#[derive(Clone, Debug)]
pub struct TriangleBaker<'a> {
    test: AlphaTest<'a>,
    /// Built on the first exact bake (sampled bakes never need it).
    grid: OnceLock<Option<SquareGrid>>,
    cutoff: f64,
    /// Texel-space margin (texels) around every micro-triangle.
    pub position_margin: f64,
    /// Alpha margin around the cutoff.
    pub alpha_margin: f64,
}

/// Barycentric `(u, v)` of the 16 sample points used to pick the side of a mixed
/// micro-triangle: the centroids of its level-2 sub-triangles.
///
/// Ordered so that the first four are the centroids of its level-1 sub-triangles.
fn majority_samples() -> [[f64; 2]; 16] {
    let level = Level::new(2).unwrap_or(Level::MAX);
    // The middle child (digit 1) of a triangle shares its centroid, so level-2 indices
    // 1, 5, 9, 13 are the level-1 centroids: put them first.
    let order = [1u32, 5, 9, 13, 0, 2, 3, 4, 6, 7, 8, 10, 11, 12, 14, 15];
    let mut out = [[0.0; 2]; 16];
    for (o, &i) in out.iter_mut().zip(&order) {
        if let Ok(t) = MicroTriangle::from_index(i, level) {
            *o = t.centroid();
        }
    }
    out
}

impl<'a> TriangleBaker<'a> {
    /// Prepares `test` for triangles whose UV coordinates are at most `uv_magnitude` in
    /// absolute value (it sets the position margin). O(texture period) for the square grid.
    pub fn new(test: AlphaTest<'a>, uv_magnitude: f32) -> TriangleBaker<'a> {
        let cutoff = test.cutoff as f64;
        let (position_margin, alpha_margin) = match &test.texture {
            Some(t) => {
                let size = t.width.max(t.height) as f64;
                let position = POSITION_ULPS * (uv_magnitude.abs() as f64 * size).max(1.0);
                let alpha = match t.filter {
                    // Bilinear alpha is √2-Lipschitz per texel, so a √2·position shift moves
                    // it by at most 2·position.
                    Filter::Bilinear => ALPHA_ERROR + 2.0 * position,
                    Filter::Nearest => ALPHA_ERROR,
                };
                (position, alpha)
            }
            None => (0.0, 0.0),
        };
        TriangleBaker {
            test,
            grid: OnceLock::new(),
            cutoff,
            position_margin,
            alpha_margin,
        }
    }

    /// The square grid for exact classification, built once (O(texture period)).
    fn grid(&self) -> Option<&SquareGrid> {
        self.grid
            .get_or_init(|| {
                let t = self.test.texture.as_ref()?;
                Some(SquareGrid::new(t, self.cutoff, self.alpha_margin))
            })
            .as_ref()
    }

    /// Builds what exact classification needs now rather than on the first bake (so that
    /// timings can tell preparation from classification).
    pub fn prepare(&self) {
        let _ = self.grid();
    }

    /// The alpha test being baked.
    pub fn test(&self) -> &AlphaTest<'a> {
        &self.test
    }

    /// Texel-space position of UV `uv` (bilinear squares start at texel centres).
    fn texel_space(&self, uv: [f32; 2]) -> DVec2 {
        match &self.test.texture {
            Some(t) => {
                let shift = match t.filter {
                    Filter::Bilinear => 0.5,
                    Filter::Nearest => 0.0,
                };
                DVec2::new(
                    uv[0] as f64 * t.width as f64 - shift,
                    uv[1] as f64 * t.height as f64 - shift,
                )
            }
            None => DVec2::ZERO,
        }
    }

    /// The states of all `4^level` micro-triangles of the triangle with corner UVs `uvs`
    /// (corner 0 at barycentric `(0, 0)`, corner 1 at `(1, 0)`, corner 2 at `(0, 1)`), in
    /// bird-curve order.
    ///
    /// Exact mode walks the bird-curve hierarchy and fills whole subtrees that the square grid
    /// proves uniform, so its cost follows the alpha boundary's length, not `4^level`.
    /// Sampled mode tests each centroid: `4^level` alpha look-ups.
    pub fn bake(
        &self,
        uvs: [[f32; 2]; 3],
        level: Level,
        format: Format,
        mode: Mode,
    ) -> Vec<OpacityState> {
        let n = level.micro_triangle_count() as usize;
        if self.test.texture.is_none() {
            let state = if self.test.constant >= self.test.cutoff {
                OpacityState::Opaque
            } else {
                OpacityState::Transparent
            };
            return vec![state; n];
        }
        let mut out = vec![OpacityState::Transparent; n];
        match mode {
            Mode::Sampled => self.bake_sampled(uvs, level, &mut out),
            Mode::Exact => match self.grid() {
                Some(grid) => self.bake_exact(grid, uvs, level, format, &mut out),
                None => self.bake_sampled(uvs, level, &mut out),
            },
        }
        out
    }

    fn uv_at(uvs: &[[f32; 2]; 3], b: [f64; 2]) -> [f32; 2] {
        let (u, v) = (b[0] as f32, b[1] as f32);
        let w = 1.0 - u - v;
        [
            w * uvs[0][0] + u * uvs[1][0] + v * uvs[2][0],
            w * uvs[0][1] + u * uvs[1][1] + v * uvs[2][1],
        ]
    }

    fn bake_sampled(&self, uvs: [[f32; 2]; 3], level: Level, out: &mut [OpacityState]) {
        for (i, o) in out.iter_mut().enumerate() {
            let Ok(tri) = MicroTriangle::from_index(i as u32, level) else {
                continue;
            };
            *o = if self.test.passes(Self::uv_at(&uvs, tri.centroid())) {
                OpacityState::Opaque
            } else {
                OpacityState::Transparent
            };
        }
    }

    fn bake_exact(
        &self,
        grid: &SquareGrid,
        uvs: [[f32; 2]; 3],
        level: Level,
        format: Format,
        out: &mut [OpacityState],
    ) {
        let p = uvs.map(|uv| self.texel_space(uv));
        let samples = majority_samples();
        let l = level.get();
        // Depth-first over (depth, index at that depth).
        let mut stack: Vec<(u32, u32)> = vec![(0, 0)];
        while let Some((depth, index)) = stack.pop() {
            let Ok(node_level) = Level::new(depth) else {
                continue;
            };
            let Ok(tri) = MicroTriangle::from_index(index, node_level) else {
                continue;
            };
            let q = node_corners(&p, &tri);
            let leaf = depth == l;
            let verdict = self.classify(grid, &q, leaf);
            let span = 1usize << (2 * (l - depth));
            let start = index as usize * span;
            match verdict {
                Some(Verdict::Opaque) => out[start..start + span].fill(OpacityState::Opaque),
                Some(Verdict::Transparent) => {
                    out[start..start + span].fill(OpacityState::Transparent)
                }
                _ if leaf => out[start] = self.mixed_state(&uvs, &tri, &samples, format),
                _ => {
                    for c in (0..4).rev() {
                        stack.push((depth + 1, 4 * index + c));
                    }
                }
            }
        }
    }

    /// The state of a micro-triangle on which the alpha test changes (or nears the cutoff):
    /// in 2-state, the side that covers more of its 16 sample points (the centroids of its
    /// level-2 sub-triangles); in 4-state, unknown, leaning to the side that covers more of 4
    /// of them (the level-1 sub-triangles' centroids). The lean only matters where a renderer
    /// forces 2-state on a 4-state map, so 4-state spends a quarter of the samples: this halves
    /// the cost of a level-8 bake near alpha edges.
    fn mixed_state(
        &self,
        uvs: &[[f32; 2]; 3],
        tri: &MicroTriangle,
        samples: &[[f64; 2]; 16],
        format: Format,
    ) -> OpacityState {
        let n = tri.level.segments() as f64;
        let c = tri.corners.map(|k| [k[0] as f64 / n, k[1] as f64 / n]);
        let samples = match format {
            Format::TwoState => &samples[..],
            Format::FourState => &samples[..4],
        };
        let opaque = samples
            .iter()
            .filter(|s| {
                let (su, sv) = (s[0], s[1]);
                let sw = 1.0 - su - sv;
                let b = [
                    sw * c[0][0] + su * c[1][0] + sv * c[2][0],
                    sw * c[0][1] + su * c[1][1] + sv * c[2][1],
                ];
                self.test.passes(Self::uv_at(uvs, b))
            })
            .count();
        let leans_opaque = 2 * opaque >= samples.len();
        match (format, leans_opaque) {
            (Format::FourState, true) => OpacityState::UnknownOpaque,
            (Format::FourState, false) => OpacityState::UnknownTransparent,
            (Format::TwoState, true) => OpacityState::Opaque,
            (Format::TwoState, false) => OpacityState::Transparent,
        }
    }

    /// Decides a (micro-)triangle `q` in texel space: `Some(Opaque | Transparent)` when the
    /// alpha test surely gives that answer on all of it, `Some(Mixed)` when it surely does not,
    /// `None` when a large node should rather be split. `exact` forces a decision.
    fn classify(&self, grid: &SquareGrid, q: &[DVec2; 3], exact: bool) -> Option<Verdict> {
        let eps = self.position_margin;
        let (lo, hi) = bounds(q);
        let i0 = floor(lo.x - eps);
        let i1 = floor(hi.x + eps);
        let j0 = floor(lo.y - eps);
        let j1 = floor(hi.y + eps);
        let counts = grid.count((i0, i1), (j0, j1));
        if counts.mixed == 0 && counts.transparent == 0 {
            return Some(Verdict::Opaque);
        }
        if counts.mixed == 0 && counts.opaque == 0 {
            return Some(Verdict::Transparent);
        }
        let squares = (i1 - i0 + 1) as u64 * (j1 - j0 + 1) as u64;
        if !exact && squares > 16 {
            return None;
        }
        Some(self.classify_exactly(grid, q, (j0, j1)))
    }

    /// Walks the squares that the triangle (grown by the position margin) overlaps, row by row.
    fn classify_exactly(&self, grid: &SquareGrid, q: &[DVec2; 3], rows: (i64, i64)) -> Verdict {
        let eps = self.position_margin;
        let tri = Polygon::triangle(q);
        let (mut seen_opaque, mut seen_transparent) = (false, false);
        for j in rows.0..=rows.1 {
            let strip = tri
                .clip(1, j as f64 - eps, true)
                .clip(1, j as f64 + 1.0 + eps, false);
            let Some((x0, x1)) = strip.extent(0) else {
                continue;
            };
            for i in floor(x0 - eps)..=floor(x1 + eps) {
                match grid.class(i, j) {
                    SquareClass::Opaque => seen_opaque = true,
                    SquareClass::Transparent => seen_transparent = true,
                    SquareClass::Mixed => match self.mixed_square(&tri, i, j) {
                        Some(Verdict::Opaque) => seen_opaque = true,
                        Some(Verdict::Transparent) => seen_transparent = true,
                        Some(Verdict::Mixed) => return Verdict::Mixed,
                        None => {}
                    },
                }
                if seen_opaque && seen_transparent {
                    return Verdict::Mixed;
                }
            }
        }
        match (seen_opaque, seen_transparent) {
            (true, false) => Verdict::Opaque,
            (false, true) => Verdict::Transparent,
            _ => Verdict::Mixed,
        }
    }

    /// The verdict on the part of the triangle inside a mixed square; `None` when the triangle
    /// only comes within the margin of it (the neighbouring squares' margins cover that).
    fn mixed_square(&self, tri: &Polygon, i: i64, j: i64) -> Option<Verdict> {
        let Some(texture) = &self.test.texture else {
            return Some(Verdict::Mixed);
        };
        if texture.filter == Filter::Nearest {
            return Some(Verdict::Mixed);
        }
        let part = tri.clip_to_square(i as f64, j as f64);
        if part.is_empty() {
            return None;
        }
        let corners = [
            texture.texel(i, j) as f64,
            texture.texel(i + 1, j) as f64,
            texture.texel(i, j + 1) as f64,
            texture.texel(i + 1, j + 1) as f64,
        ];
        let (lo, hi) = Bilinear::new(i as f64, j as f64, corners).range(&part);
        Some(if lo >= self.cutoff + self.alpha_margin {
            Verdict::Opaque
        } else if hi <= self.cutoff - self.alpha_margin {
            Verdict::Transparent
        } else {
            Verdict::Mixed
        })
    }
}

/// Texel-space corners of micro-triangle `tri` of the triangle `p` (barycentric interpolation
/// in f64 of its exact dyadic corners).
fn node_corners(p: &[DVec2; 3], tri: &MicroTriangle) -> [DVec2; 3] {
    let n = tri.level.segments() as f64;
    tri.corners.map(|c| {
        let (u, v) = (c[0] as f64 / n, c[1] as f64 / n);
        p[0] + (p[1] - p[0]) * u + (p[2] - p[0]) * v
    })
}

fn bounds(q: &[DVec2; 3]) -> (DVec2, DVec2) {
    (q[0].min(q[1]).min(q[2]), q[0].max(q[1]).max(q[2]))
}
