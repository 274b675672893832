//! Baking one triangle: its micro-triangles' states from the alpha test, exactly (conservative
//! and tight, by the texel squares each micro-triangle overlaps) or by one sample at the
//! centroid.

use std::sync::OnceLock;

use glam::DVec2;
use rayon::prelude::*;

use super::coarse::{CoarseCodes, CoarseTexture, PassBits, PointClasses, StripExtents};
use super::grid::{AlphaMargin, GridTooLarge, GridView, SquareClass, SquareGrid};
use super::polygon::{Bilinear, Polygon, point_inside_square};
use super::{Mode, Verdict};
use crate::micromap::alpha::{AlphaTest, AlphaTexture, Filter, floor_to_int_f64 as floor};
use crate::micromap::index::{Level, MicroTriangle};
use crate::micromap::state::{Format, OpacityState};

/// Relative position error allowed for a hit's texel coordinate: `2^-19` of its magnitude
/// (16 f32 ulps: barycentric interpolation of the UVs plus the scaling by the texture size).
const POSITION_ULPS: f64 = 1.0 / (1u64 << 19) as f64;

/// From this subdivision level on, one triangle's bake is split over threads (rayon), at
/// [`PARALLEL_SPLIT_DEPTH`]: 4^3 = 64 subtrees of at least 4^6 micro-triangles each.
const PARALLEL_MIN_LEVEL: u32 = 9;

/// The depth at which a deep bake is split into subtrees walked in parallel.
const PARALLEL_SPLIT_DEPTH: u32 = 3;

/// Absolute error allowed for the f32 bilinear blend of values in `[0, 1]`: `2^-20`.
pub const ALPHA_ERROR: f64 = 1.0 / (1u64 << 20) as f64;

/// The most work spent classifying one micro-triangle exactly, in units of one texel square
/// visited or one sub-triangle classified by its O(1) box counts (a band's query, or a row's
/// run looked up tile by tile, counts a unit or two and one per 8 of its squares' columns; two
/// more O(1) counts, the bounding box and an inscribed rectangle, come on top). A
/// micro-triangle that is not decided within it is called unknown: conservative, never wrong,
/// and the one place where the exact mode gives up tightness. It can only happen to a micro-triangle whose grown bounding box
/// holds more than this many squares (below that it is walked square by square, as always),
/// which is neither proven uniform by its box nor mixed by an inscribed rectangle, and whose
/// alpha boundary is long or only just avoided (a thin opaque sliver in a large transparent
/// region, say): a huge UV span under clamp-to-edge, or a level far below the texel scale.
pub const MICRO_TRIANGLE_WORK_BOUND: u32 = 64;

/// The work a whole triangle may spend on its micro-triangles before the per-micro-triangle
/// bound applies: a micro-triangle of a triangle baked at `level` may spend
/// `max(MICRO_TRIANGLE_WORK_BOUND, TRIANGLE_WORK_BUDGET / 4^level)` units
/// ([`leaf_work_bound`]). Coarse levels (few, possibly long and thin micro-triangles, such as a
/// sliver at level 0) so stay tight, as the unbounded walk was; deep levels keep the bound of
/// 64, and a triangle's exact classification costs at most
/// `max(64 · 4^level, TRIANGLE_WORK_BUDGET)` units.
pub const TRIANGLE_WORK_BUDGET: u32 = 1 << 22;

/// The work bound of one micro-triangle at `level` (see [`TRIANGLE_WORK_BUDGET`]).
pub fn leaf_work_bound(level: Level) -> u32 {
    (TRIANGLE_WORK_BUDGET >> (2 * level.get())).max(MICRO_TRIANGLE_WORK_BOUND)
}

/// Leaves whose grown bounding box holds at most this many squares are walked square by
/// square (the walk fits the work bound, and the result is the exact one).
const DIRECT_WALK_SQUARES: u64 = MICRO_TRIANGLE_WORK_BOUND as u64;

/// Leaves with at most this many squares in their grown bounding box that are then walked
/// exactly (square by square, or by bands) skip the inscribed rectangle: on the quad of
/// `bench bake --peer meshopt` that took 2–5 % of the instructions off levels 6 and 8
/// (`valgrind --tool=callgrind`), where above it (level 4) the rectangle still pays.
const INSCRIBED_SQUARES: u64 = 1024;

/// Leaves with at most this many squares in their grown bounding box (and past
/// [`DIRECT_WALK_SQUARES`]) are walked a band of tile rows at a time
/// ([`TriangleBaker::walk_bands`]) rather than split: up to about 16 bands.
const BAND_WALK_SQUARES: u64 = 1 << 14;

/// Inner nodes and sub-triangles with at most this many squares in their grown bounding box
/// are walked square by square; larger ones are split.
const SPLIT_SQUARES: u64 = 16;

/// Bakes whose micro-triangles' grown boxes hold at least this many squares (at most
/// [`COARSE_MAX_SQUARES`]) are classified from the texel codes directly, without the square
/// grid ([`TriangleBaker::bake_coarse`]): a 1024² texture at levels 4 to 7. On
/// `bench bake --peer meshopt`'s quad that takes 0.6 to 0.8 times the instructions of the
/// grid's preparation and walk together at levels 4 and 5; at level 6 (324 squares) the
/// instructions are even but the time is about 0.78 of theirs (the grid's preparation is one
/// pass over the texels with tables to fill); at level 7 (100 squares), with the coarse
/// reads of 2026-12-24's third session, 7.05 M / 36.31 M instructions (circle / blobs)
/// against the grid's 7.63 M / 40.37 M with its preparation, and less time; below 64
/// squares the grid's walk is cheaper (`valgrind --tool=callgrind` and
/// `examples/peer_quad`, `docs/bake-peer.md`).
const COARSE_SQUARES: u64 = 64;

/// The most squares in a micro-triangle's grown box for the codes to be read directly: the
/// walk of one micro-triangle reads every square of it, so the cost of one is bounded by
/// this (a 256 × 256 box), where the grid's walk has its work bound.
const COARSE_MAX_SQUARES: u64 = 1 << 16;

/// Rows of squares per band of the coarse walk ([`TriangleBaker::coarse_bands`]): one block
/// of `COARSE_BAND_ROWS + 1` texel rows read per band, a band it does not decide split into
/// bands of a quarter the rows, down to 2, whose rows are walked. With pass bits folded by
/// SSE2 four words a step, 64 takes the fewest instructions at levels 4 to 7 of the quad:
/// 0.83 / 1.64 / 2.66 / 4.89 M on the circle and 0.85 / 2.83 / 7.67 / 19.64 M on the blobs,
/// against 0.91 / 1.64 / 2.74 / 5.00 M and 0.87 / 2.86 / 7.78 / 19.88 M with 32, 1.11 M and
/// 0.94 M at level 4 with 16, 0.88 M and 0.87 M with 128 (a block's cost is mostly per
/// column of words it meets, which taller bands share). Before the SSE2 fold (and the pass
/// bits), 32 took the fewest (1.34 M at level 4 on the circle, 1.38 M with 64).
const COARSE_BAND_ROWS: i64 = 64;

/// The least width, in squares, of a micro-triangle's grown box from which the coarse walk
/// reads the texel centres inside it on its undecided bands at least twice as wide as tall
/// ([`CoarseCodes::inner_range`]) and splits an undecided band into bands of a quarter the
/// rows. On narrower ones (a 1024² texture from level 6) the centres seldom prove what the
/// bands do not, and an undecided band goes straight to bands of 2 rows. Level 4-7 blobs of
/// `bench bake --peer`: 1.24 / 4.74 / 11.77 / 30.11 M instructions so; with narrow ones
/// split by quarters too, 1.24 / 4.73 / 11.97 / 31.96 M; with centres read at every band
/// four times as wide as tall, whatever the width, 1.28 / 4.68 / 12.09 / 33.08 M.
const COARSE_CENTRES_WIDTH: i64 = 32;

/// The alpha test of one material, prepared for baking many triangles.
///
/// Classification is conservative against the f32 alpha test that a hit shader runs
/// ([`AlphaTest::passes`] at the f32-interpolated UV): a micro-triangle is opaque only if every
/// point within `position_margin` texels of it has an exact alpha `>= cutoff + m`
/// (transparent: `<= cutoff - m`), where `m` is the alpha margin of the texel square the point
/// lies on (`margin`: 2⁻²⁰ for the f32 blend, plus `2·position_margin` times the spread of the
/// square's corners, so a flat square has the blend's margin alone), and the margins bound the
/// f32 errors. It is tight up to those margins: a micro-triangle is marked unknown only if the
/// exact alpha reaches within its square's margin of the cutoff on it (or within `position_margin` texels of
/// it, for nearest filtering), which includes alpha exactly at the cutoff: such a
/// micro-triangle is unknown, so the GPU's f32 evaluation can never contradict the bake.
#[derive(Clone, Debug)]
pub struct TriangleBaker<'a> {
    test: AlphaTest<'a>,
    /// Built on the first exact bake (sampled bakes never need it), here or in a
    /// [`GridCache`] that outlives this baker.
    grid: GridSlot<'a>,
    cutoff: f64,
    /// Texel-space margin (texels) around every micro-triangle.
    pub position_margin: f64,
    /// The widest alpha margin around the cutoff (`margin` on a square whose corners span
    /// `[0, 1]`).
    pub alpha_margin: f64,
    /// The alpha margin, by the spread of the texel square read ([`AlphaMargin`]).
    pub margin: AlphaMargin,
    /// The texture read as codes, where coarse levels are classified from them without the
    /// square grid ([`CoarseTexture`]).
    coarse: Option<CoarseTexture<'a>>,
}

/// How a walk classifies its nodes: by the square grid (with the leaves' work bound), or from
/// the texel codes directly ([`TriangleBaker::classify_coarse`]).
#[derive(Clone, Copy)]
enum Classifier<'c> {
    Grid(&'c GridView<'c>, u32),
    Coarse(&'c CoarseCodes<'c>),
}

/// What a square grid build gives: `None` without a texture; an error when the grid could not
/// be allocated.
type GridState = Option<Result<SquareGrid, GridTooLarge>>;

/// The preparation of one material's alpha texture, built once and kept across bakers: its
/// square grid and, for coarse levels, its pass bits (a bit a texel), reused across triangles,
/// levels, formats and rebakes ([`TriangleBaker::with_grid_cache`]). Each is empty until the
/// first exact bake that needs it.
#[derive(Clone, Debug, Default)]
pub struct GridCache {
    grid: OnceLock<GridState>,
    /// The coarse levels' pass bits ([`PassBits`]), built by the first bake read from the
    /// codes.
    bits: OnceLock<PassBits>,
}

impl GridCache {
    /// An empty cache.
    pub fn new() -> GridCache {
        GridCache::default()
    }

    /// Whether the grid has been built (or its build attempted).
    pub fn is_built(&self) -> bool {
        self.grid.get().is_some()
    }
}

/// Where a baker's grid lives.
#[derive(Clone, Debug)]
enum GridSlot<'a> {
    /// In the baker (boxed: a cache's headers are some 300 bytes, a shared cache's slot one
    /// reference).
    Own(Box<GridCache>),
    /// In a cache that outlives it.
    Shared(&'a GridCache),
}

impl GridSlot<'_> {
    fn cache(&self) -> &GridCache {
        match self {
            GridSlot::Own(cache) => cache,
            GridSlot::Shared(cache) => cache,
        }
    }
}

/// Barycentric `(u, v)` of the 16 sample points used to pick the side of a mixed
/// micro-triangle: the centroids of its level-2 sub-triangles (coordinates in twelfths, as
/// [`MicroTriangle::centroid`] gives them: the sums of three corners on the level-2 lattice,
/// over 3 · 4), a constant (computing them per bake took 2 % of a level-4 bake of
/// GlassVaseFlowers, and a lazy static's check on every read 2.6 % of a level-4 bake of the
/// quad). The test `the_majority_samples_are_the_level_2_centroids` derives them again from
/// the bird curve.
///
/// Ordered so that the first four are the centroids of its level-1 sub-triangles: the middle
/// child (digit 1) of a triangle shares its centroid, so level-2 indices 1, 5, 9, 13 come
/// first, then 0, 2, 3, 4, 6, 7, 8, 10, 11, 12, 14, 15.
const MAJORITY_SAMPLES: [[f64; 2]; 16] = {
    const TWELFTHS: [[u32; 2]; 16] = [
        [2, 2],
        [4, 4],
        [8, 2],
        [2, 8],
        [1, 1],
        [4, 1],
        [1, 4],
        [2, 5],
        [5, 5],
        [5, 2],
        [7, 1],
        [10, 1],
        [7, 4],
        [4, 7],
        [1, 7],
        [1, 10],
    ];
    let mut out = [[0.0; 2]; 16];
    let mut k = 0;
    while k < 16 {
        out[k] = [TWELFTHS[k][0] as f64 / 12.0, TWELFTHS[k][1] as f64 / 12.0];
        k += 1;
    }
    out
};

impl<'a> TriangleBaker<'a> {
    /// Prepares `test` for triangles whose UV coordinates are at most `uv_magnitude` in
    /// absolute value (it sets the position margin). O(texture period) for the square grid.
    pub fn new(test: AlphaTest<'a>, uv_magnitude: f32) -> TriangleBaker<'a> {
        Self::with_slot(test, uv_magnitude, GridSlot::Own(Box::default()))
    }

    /// [`new`](Self::new), with the square grid kept in `cache`: built by the first exact bake
    /// of any baker over the cache, then shared. Every baker over one cache must be made with
    /// the same `test` and `uv_magnitude` (the grid depends on the texels, the cutoff and the
    /// margins); `scene::bake::PreparedScene` keeps one per material.
    pub fn with_grid_cache(
        test: AlphaTest<'a>,
        uv_magnitude: f32,
        cache: &'a GridCache,
    ) -> TriangleBaker<'a> {
        Self::with_slot(test, uv_magnitude, GridSlot::Shared(cache))
    }

    fn with_slot(test: AlphaTest<'a>, uv_magnitude: f32, grid: GridSlot<'a>) -> TriangleBaker<'a> {
        let cutoff = test.cutoff as f64;
        let (position_margin, margin) = match &test.texture {
            Some(t) => {
                let size = t.width.max(t.height) as f64;
                let position = POSITION_ULPS * (uv_magnitude.abs() as f64 * size).max(1.0);
                let per_spread = match t.filter {
                    // A bilinear patch whose corners spread `s` is `s`-Lipschitz per texel along
                    // each axis, so a shift of `position` on both axes moves it by at most
                    // `2·position·s`: nothing on a flat square.
                    Filter::Bilinear => 2.0 * position,
                    Filter::Nearest => 0.0,
                };
                (
                    position,
                    AlphaMargin {
                        error: ALPHA_ERROR,
                        per_spread,
                    },
                )
            }
            None => (0.0, AlphaMargin::from(0.0)),
        };
        let alpha_margin = margin.widest();
        let coarse = test
            .texture
            .as_ref()
            .and_then(|t| CoarseTexture::new(t, cutoff, margin));
        TriangleBaker {
            test,
            grid,
            cutoff,
            position_margin,
            alpha_margin,
            margin,
            coarse,
        }
    }

    /// The square grid for exact classification, built once (O(texture period)).
    fn grid(&self) -> Option<&SquareGrid> {
        self.grid_result()?.as_ref().ok()
    }

    /// The square grid over this baker's texture.
    fn grid_view(&self) -> Option<GridView<'_>> {
        Some(self.grid()?.view(self.test.texture.as_ref()?))
    }

    fn grid_result(&self) -> Option<&Result<SquareGrid, GridTooLarge>> {
        self.grid
            .cache()
            .grid
            .get_or_init(|| {
                let t = self.test.texture.as_ref()?;
                Some(SquareGrid::new(t, self.cutoff, self.margin))
            })
            .as_ref()
    }

    /// Builds what exact classification needs now rather than on the first bake (so that
    /// timings can tell preparation from classification). An error when the texture's square
    /// grid cannot be allocated: a caller that bakes anyway gets the conservative answer
    /// (every micro-triangle unknown in 4-state; centroid samples in 2-state, which has no
    /// unknown state).
    pub fn prepare(&self) -> Result<(), GridTooLarge> {
        match self.grid_result() {
            Some(Err(e)) => Err(*e),
            _ => Ok(()),
        }
    }

    /// Builds the texture's pass bits now rather than on the first coarse bake (so that timings
    /// can tell preparation from classification), where the texture has them: one pass over
    /// the texels ([`PassBits`]), kept in the baker's cache. Only bakes for which
    /// [`needs_pass_bits`](Self::needs_pass_bits) holds read them.
    pub fn prepare_pass_bits(&self) {
        if let Some(texture) = self.coarse {
            self.pass_bits(texture);
        }
    }

    /// The texture's pass bits, built on first use and kept in the cache.
    fn pass_bits(&self, texture: CoarseTexture) -> &PassBits {
        self.grid.cache().bits.get_or_init(|| texture.pass_bits())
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
            Mode::Exact => match self.coarse_texture(uvs, level) {
                Some(texture) => self.bake_coarse(texture, uvs, level, format, &mut out),
                None => self.bake_by_grid(uvs, level, format, &mut out),
            },
        }
        out
    }

    /// An exact bake by the square grid, built here on first need.
    fn bake_by_grid(
        &self,
        uvs: [[f32; 2]; 3],
        level: Level,
        format: Format,
        out: &mut [OpacityState],
    ) {
        match (self.grid_view(), format) {
            (Some(grid), _) => self.bake_exact(&grid, uvs, level, format, out),
            // No grid could be had (see `prepare`): nothing is proven, all unknown.
            (None, Format::FourState) => out.fill(OpacityState::UnknownTransparent),
            (None, Format::TwoState) => self.bake_sampled(uvs, level, out),
        }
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
        grid: &GridView,
        uvs: [[f32; 2]; 3],
        level: Level,
        format: Format,
        out: &mut [OpacityState],
    ) {
        let p = uvs.map(|uv| self.texel_space(uv));
        if grid.is_undecidable() {
            out.fill(mixed_leaning(grid.leans_opaque(), format));
            return;
        }
        if let Some(state) = self.whole_period_state(grid, &p, level, format) {
            out.fill(state);
            return;
        }
        let bound = leaf_work_bound(level);
        self.walk_all(Classifier::Grid(grid, bound), &p, &uvs, level, format, out);
    }

    /// The states of triangle `uvs`' micro-triangles at a coarse level, classified from the
    /// texel codes without the square grid ([`classify_coarse`](Self::classify_coarse)): the
    /// verdicts of the grid's walk over every square, without the grid. Only with the
    /// `texture` that [`coarse_texture`](Self::coarse_texture) gives for this triangle and
    /// level. The texture's pass bits are built by the first such bake over the baker's cache
    /// (one pass over the texels, [`PassBits`]) and kept there.
    fn bake_coarse(
        &self,
        texture: CoarseTexture,
        uvs: [[f32; 2]; 3],
        level: Level,
        format: Format,
        out: &mut [OpacityState],
    ) {
        let p = uvs.map(|uv| self.texel_space(uv));
        let codes = CoarseCodes::new(texture, self.pass_bits(texture));
        self.walk_all(Classifier::Coarse(&codes), &p, &uvs, level, format, out);
    }

    /// Walks the bird-curve hierarchy of triangle `p` (texel space) at `level` with
    /// `classify`, from the root or, at deep levels, from the subtrees below
    /// [`PARALLEL_SPLIT_DEPTH`] in parallel.
    fn walk_all(
        &self,
        classify: Classifier,
        p: &[DVec2; 3],
        uvs: &[[f32; 2]; 3],
        level: Level,
        format: Format,
        out: &mut [OpacityState],
    ) {
        let l = level.get();
        if l < PARALLEL_MIN_LEVEL {
            self.walk(classify, p, uvs, level, format, (0, 0), out);
            return;
        }
        // Deep bakes: the subtrees below depth PARALLEL_SPLIT_DEPTH are walked in parallel, each
        // over its own contiguous run of micro-triangles (bird-curve order keeps a subtree's
        // leaves together). The verdicts are the same as one walk from the root: a node's
        // classification never depends on its ancestors; only the roots above the split are not
        // tried as whole (64 extra box counts where a triangle is uniform).
        let span = 1usize << (2 * (l - PARALLEL_SPLIT_DEPTH));
        out.par_chunks_mut(span).enumerate().for_each(|(i, chunk)| {
            let root = (PARALLEL_SPLIT_DEPTH, i as u32);
            self.walk(classify, p, uvs, level, format, root, chunk);
        });
    }

    /// Classifies the subtree under `root = (depth, index)` depth-first into `out`, which holds
    /// exactly that subtree's micro-triangles at `level` (so `out[0]` is its first leaf).
    #[allow(clippy::too_many_arguments)]
    fn walk(
        &self,
        classify: Classifier,
        p: &[DVec2; 3],
        uvs: &[[f32; 2]; 3],
        level: Level,
        format: Format,
        root: (u32, u32),
        out: &mut [OpacityState],
    ) {
        let l = level.get();
        let offset = root.1 as usize * (1usize << (2 * (l - root.0)));
        let Some(root) = Level::new(root.0)
            .ok()
            .and_then(|depth| MicroTriangle::from_index(root.1, depth).ok())
        else {
            return;
        };
        // Depth-first, each node's children made from its corners, on a stack of fixed size:
        // it holds at most 3 waiting siblings a level below the root, and the last node's 4
        // children (a `Vec` took 3 % of a level-4 bake of the quad's blobs).
        let mut stack = [root; WALK_STACK];
        let mut waiting = 1;
        while waiting > 0 {
            waiting -= 1;
            let tri = stack[waiting];
            let (depth, index) = (tri.level.get(), tri.index);
            let q = node_corners(p, &tri);
            let leaf = depth == l;
            // On the coarse walk, which of the four sample points pass (the 4-state lean).
            let mut passing = 0u8;
            let verdict = match classify {
                Classifier::Grid(grid, bound) => self.classify(grid, &q, leaf, bound),
                Classifier::Coarse(codes) => self.classify_coarse(codes, &q, leaf, &mut passing),
            };
            let span = 1usize << (2 * (l - depth));
            let start = index as usize * span - offset;
            match verdict {
                Some(Verdict::Opaque) => out[start..start + span].fill(OpacityState::Opaque),
                Some(Verdict::Transparent) => {
                    out[start..start + span].fill(OpacityState::Transparent)
                }
                _ if leaf => out[start] = self.lean(classify, &q, passing, uvs, &tri, format),
                _ => {
                    if let Some([a, b, c, d]) = tri.children() {
                        stack[waiting..waiting + 4].copy_from_slice(&[d, c, b, a]);
                        waiting += 4;
                    }
                }
            }
        }
    }

    /// The state of a micro-triangle `q` (texel space) on which the alpha test changes (or
    /// nears the cutoff): in 2-state, the side that covers more of its 16 sample points (the
    /// centroids of its level-2 sub-triangles); in 4-state, unknown, leaning to the side that
    /// covers more of 4 of them (the level-1 sub-triangles' centroids). The lean only matters
    /// where a renderer forces 2-state on a 4-state map, so 4-state spends a quarter of the
    /// samples.
    ///
    /// Under bilinear filtering a sample passes where the exact (f64) bilinear alpha at its
    /// texel-space point reaches the cutoff ([`passing_samples`](Self::passing_samples)); on
    /// the coarse walk the first four are its `passing` bits, already read with its proofs
    /// ([`coarse_samples`](Self::coarse_samples)). Otherwise (nearest filtering, no texture)
    /// the alpha test runs at the sample's f32-interpolated UV
    /// ([`mixed_state`](Self::mixed_state)). The two readings differ only where a sample's
    /// alpha is within the f32 evaluation's error of the cutoff (what the bake's margins
    /// allow for). Reading at the UV took 12 % of a level-8 bake of the quad's blobs, and 17 %
    /// of a level-4 one, where the samples had already been read.
    fn lean(
        &self,
        classify: Classifier,
        q: &[DVec2; 3],
        passing: u8,
        uvs: &[[f32; 2]; 3],
        tri: &MicroTriangle,
        format: Format,
    ) -> OpacityState {
        let samples = match format {
            Format::TwoState => &MAJORITY_SAMPLES[..],
            Format::FourState => &MAJORITY_SAMPLES[..4],
        };
        let opaque = match (classify, &self.test.texture) {
            (Classifier::Coarse(_), Some(texture)) => match &samples[4..] {
                // 4-state: the four are all there is (the call for none took 1.6 %).
                [] => passing.count_ones() as usize,
                rest => passing.count_ones() as usize + self.passing_samples(texture, q, rest),
            },
            (Classifier::Grid(..), Some(texture)) if texture.filter == Filter::Bilinear => {
                self.passing_samples(texture, q, samples)
            }
            _ => return self.mixed_state(uvs, tri, format),
        };
        mixed_leaning(2 * opaque >= samples.len(), format)
    }

    /// [`lean`](Self::lean) at each sample's f32-interpolated UV, by the alpha test itself
    /// ([`AlphaTest::passes`]): for nearest filtering and for no texture.
    fn mixed_state(
        &self,
        uvs: &[[f32; 2]; 3],
        tri: &MicroTriangle,
        format: Format,
    ) -> OpacityState {
        let step = 1.0 / tri.level.segments() as f64;
        let c = tri
            .corners
            .map(|k| [k[0] as f64 * step, k[1] as f64 * step]);
        let samples = match format {
            Format::TwoState => &MAJORITY_SAMPLES[..],
            Format::FourState => &MAJORITY_SAMPLES[..4],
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
        mixed_leaning(2 * opaque >= samples.len(), format)
    }

    /// The state of every micro-triangle of triangle `p` (texel space) at `level` when each of
    /// them contains a whole texture period (and the period is not uniform): unknown, leaning
    /// as the period does. `None` otherwise.
    ///
    /// Micro-triangles of one level are translates or point reflections of one shape, so one
    /// of them answers for all. A triangle that contains a whole period (an axis-aligned
    /// period rectangle, with the position margin to spare) reaches every alpha value of the
    /// texture, so the exact walk would find it mixed: this finds the same in O(1).
    fn whole_period_state(
        &self,
        grid: &GridView,
        p: &[DVec2; 3],
        level: Level,
        format: Format,
    ) -> Option<OpacityState> {
        if grid.is_uniform() {
            return None;
        }
        let (px, py) = grid.period()?;
        let first = MicroTriangle::from_index(0, level).ok()?;
        let leaf = node_corners(p, &first);
        rectangle_inside(&leaf, px as f64, py as f64, self.position_margin)?;
        Some(mixed_leaning(grid.leans_opaque(), format))
    }

    /// An upper bound on the work of baking the triangle with corner UVs `uvs` at `level`, in
    /// the units of [`MICRO_TRIANGLE_WORK_BOUND`] (one square visited, one O(1) count, one
    /// state written):
    ///
    /// - sampled mode, micro-triangles that each contain a whole period, or a texture whose
    ///   alpha range lies within the margins (nothing can be decided): `4^level`;
    /// - otherwise `4^level × (8 + min(S, leaf_work_bound(level)))`, where `S` bounds the
    ///   squares in one micro-triangle's grown bounding box (the 8 pays for its counts and its
    ///   share of the inner nodes, a third of a node per leaf, each walking at most 16 squares).
    /// - where the bake reads the texel codes directly (coarse levels, [`COARSE_SQUARES`] or
    ///   more per micro-triangle): `4^level × (8 + S)`, without building the grid.
    ///
    /// O(1) (after the grid is built).
    pub fn work_estimate(&self, uvs: [[f32; 2]; 3], level: Level, mode: Mode) -> u64 {
        let n = level.micro_triangle_count() as u64;
        if self.test.texture.is_none() {
            return 1;
        }
        // A sampled bake never builds the grid (not even to estimate its work), nor one read
        // from the codes: that walk reads each micro-triangle's squares a few times.
        if mode == Mode::Exact && self.coarse_texture(uvs, level).is_some() {
            let p = uvs.map(|uv| self.texel_space(uv));
            let squares = MicroTriangle::from_index(0, level)
                .map(|first| {
                    let (columns, rows) = self.grown_box(&node_corners(&p, &first));
                    box_squares(columns, rows)
                })
                .unwrap_or(COARSE_MAX_SQUARES);
            return n.saturating_mul(8 + squares);
        }
        let grid = match mode {
            Mode::Exact => match self.grid_view() {
                Some(grid) => grid,
                None => return n,
            },
            Mode::Sampled => return n,
        };
        if grid.is_uniform() {
            return 1;
        }
        if grid.is_undecidable() {
            return n;
        }
        let p = uvs.map(|uv| self.texel_space(uv));
        if self
            .whole_period_state(&grid, &p, level, Format::FourState)
            .is_some()
        {
            return n;
        }
        let Ok(first) = MicroTriangle::from_index(0, level) else {
            return n;
        };
        let (lo, hi) = bounds(&node_corners(&p, &first));
        let side = |d: f64| (d + 2.0 * self.position_margin).floor().max(0.0) as u64 + 2;
        let squares = side(hi.x - lo.x).saturating_mul(side(hi.y - lo.y));
        n.saturating_mul(8 + squares.min(leaf_work_bound(level) as u64))
    }

    /// The squares of triangle `q`'s bounding box grown by the position margin:
    /// `(columns, rows)`, inclusive.
    #[inline(always)]
    fn grown_box(&self, q: &[DVec2; 3]) -> ((i64, i64), (i64, i64)) {
        let eps = self.position_margin;
        let (lo, hi) = bounds(q);
        (
            (floor(lo.x - eps), floor(hi.x + eps)),
            (floor(lo.y - eps), floor(hi.y + eps)),
        )
    }

    /// Decides a (micro-)triangle `q` in texel space: `Some(Opaque | Transparent)` when the
    /// alpha test surely gives that answer on all of it, `Some(Mixed)` when it surely does not
    /// (or, for a leaf, when its work bound ran out), `None` when a large node should rather be
    /// split. `leaf` forces a decision.
    #[inline]
    fn classify(&self, grid: &GridView, q: &[DVec2; 3], leaf: bool, bound: u32) -> Option<Verdict> {
        let (columns, rows) = self.grown_box(q);
        if is_small_box(columns, rows) && q.iter().all(|p| p.is_finite()) {
            return Some(self.classify_small(grid, q, (columns, rows)));
        }
        self.classify_general(grid, q, (columns, rows), leaf, bound)
    }

    /// [`classify`](Self::classify) of a triangle `q` whose grown box is one square or two
    /// side by side (at deep levels, most of the nodes a walk visits: on a level-10 forest
    /// 97 % of the leaves and over half of the inner nodes): the squares' classes, and on a
    /// mixed square the patch's range over the part of `q` inside it.
    ///
    /// The same verdict as the general path, which queries the box and then walks the squares
    /// that `q`'s rows overlap: in a box of one row, that row's run is `q`'s whole x-extent; in
    /// a box of one column, `q` reaches into both rows (its box does, grown by the margin, and
    /// each row's strip is grown by it too). So the walk visits every square of the box, in
    /// this order, and a box whose squares are all surely opaque (transparent) is what the box
    /// query decides. Without the box query, the strips and, where `q` lies inside a square,
    /// the clip.
    fn classify_small(
        &self,
        grid: &GridView,
        q: &[DVec2; 3],
        (columns, rows): ((i64, i64), (i64, i64)),
    ) -> Verdict {
        let (mut opaque, mut transparent) = (false, false);
        for j in rows.0..=rows.1 {
            for i in columns.0..=columns.1 {
                match grid.class(i, j) {
                    SquareClass::Opaque => opaque = true,
                    SquareClass::Transparent => transparent = true,
                    SquareClass::Mixed => match self.mixed_square(q, i, j) {
                        Some(Verdict::Opaque) => opaque = true,
                        Some(Verdict::Transparent) => transparent = true,
                        Some(Verdict::Mixed) => return Verdict::Mixed,
                        None => {}
                    },
                }
                if opaque && transparent {
                    return Verdict::Mixed;
                }
            }
        }
        verdict_of(opaque, transparent)
    }

    /// [`classify`](Self::classify) by the box query, then the walk over the squares.
    fn classify_general(
        &self,
        grid: &GridView,
        q: &[DVec2; 3],
        (columns, rows): ((i64, i64), (i64, i64)),
        leaf: bool,
        bound: u32,
    ) -> Option<Verdict> {
        if let v @ (Verdict::Opaque | Verdict::Transparent) = grid.verdict(columns, rows) {
            return Some(v);
        }
        let squares = box_squares(columns, rows);
        if !leaf {
            if squares > SPLIT_SQUARES {
                return None;
            }
            let mut evidence = Evidence::new(MICRO_TRIANGLE_WORK_BOUND);
            let mixed = self.walk_rows(grid, q, rows, &mut evidence);
            return Some(if mixed {
                Verdict::Mixed
            } else {
                evidence.verdict()
            });
        }
        Some(self.classify_leaf(grid, q, rows, squares, bound))
    }

    /// Decides a micro-triangle whose bounding box is not uniform, within its work bound:
    /// small ones (at most [`DIRECT_WALK_SQUARES`] in the grown box) square by square; larger
    /// ones first by 16 sample points, large ones also by an inscribed rectangle (mixed when
    /// the squares inside it are, O(1)), then those of a few tile rows by bands
    /// ([`walk_bands`](Self::walk_bands)) and the rest by splitting into sub-triangles whose
    /// boxes are counted in O(1), walking only small non-uniform parts and stopping at the
    /// first proof of mixed.
    fn classify_leaf(
        &self,
        grid: &GridView,
        q: &[DVec2; 3],
        rows: (i64, i64),
        squares: u64,
        bound: u32,
    ) -> Verdict {
        let mut evidence = Evidence::new(bound);
        // Sixteen interior points first: one where the alpha test surely fails and one where
        // it surely passes prove it mixed (the walk visits both squares), for the price of a
        // few look-ups; on a leaf walked square by square they cost more than they save (7 %
        // of the instructions at level 8 on the quad of `bench bake --peer meshopt`).
        if squares > DIRECT_WALK_SQUARES && self.samples_mixed(grid, q) {
            return Verdict::Mixed;
        }
        // The rectangle proof next, on large ones, or where neither exact walk below follows:
        // it only proves mixed what those walks would find mixed, and on the smaller ones
        // costs more than it saves them.
        let banded = squares <= BAND_WALK_SQUARES && band_walk_work(rows, squares) <= bound as u64;
        let inscribed = squares > INSCRIBED_SQUARES || (squares > DIRECT_WALK_SQUARES && !banded);
        if inscribed && self.inscribed_mixed(grid, q) {
            return Verdict::Mixed;
        }
        if squares <= DIRECT_WALK_SQUARES {
            // The corners first: one that fails and one that passes prove it mixed.
            let (o, t) = self.corner_evidence(|i, j| grid.class(i, j), q);
            if o && t {
                return Verdict::Mixed;
            }
            return if self.walk_rows(grid, q, rows, &mut evidence) {
                Verdict::Mixed
            } else {
                evidence.verdict()
            };
        }
        // Mid-sized ones (up to a few tile rows) a band of tile rows at a time, each band's
        // rows one by one only where its query is mixed, where that surely fits the bound
        // (larger ones split: their parts' boxes decide more at once).
        if banded {
            return if self.walk_bands(grid, q, rows, &mut evidence) {
                Verdict::Mixed
            } else {
                evidence.verdict()
            };
        }
        let mut stack = vec![*q];
        while let Some(s) = stack.pop() {
            evidence.work += 1;
            if evidence.work > evidence.bound {
                return Verdict::Mixed;
            }
            let (columns, rows) = self.grown_box(&s);
            match grid.verdict(columns, rows) {
                Verdict::Opaque => evidence.opaque = true,
                Verdict::Transparent => evidence.transparent = true,
                Verdict::Mixed if box_squares(columns, rows) <= SPLIT_SQUARES => {
                    if self.walk_rows(grid, &s, rows, &mut evidence) {
                        return Verdict::Mixed;
                    }
                }
                Verdict::Mixed => {
                    if self.inscribed_mixed(grid, &s) {
                        return Verdict::Mixed;
                    }
                    stack.extend(split(&s));
                }
            }
            if evidence.opaque && evidence.transparent {
                return Verdict::Mixed;
            }
        }
        evidence.verdict()
    }

    /// Whether 16 interior points of triangle `q` (the centroids of its level-2 sub-triangles)
    /// and its three corners ([`corner_evidence`](Self::corner_evidence)) prove it mixed, as
    /// the walk over every square it overlaps would: a point on a surely
    /// transparent square, or on a mixed square where the exact bilinear alpha is below
    /// `cutoff + margin`, shows that a square the walk visits is not opaque (its verdict is
    /// transparent or mixed); a point on a surely opaque square, or on a mixed one above
    /// `cutoff - margin`, that a square is not transparent; both together make the walk's
    /// verdict mixed. (A slack of 10⁻⁹ keeps f64 rounding of the point's alpha from deciding;
    /// under nearest filtering the walk calls any mixed square it meets mixed.)
    fn samples_mixed(&self, grid: &GridView, q: &[DVec2; 3]) -> bool {
        let (o, t) = self.sample_evidence(|i, j| grid.class(i, j), q, 16);
        if o && t {
            return true;
        }
        let (co, ct) = self.corner_evidence(|i, j| grid.class(i, j), q);
        (o || co) && (t || ct)
    }

    /// What the first `count` of the 16 points of [`samples_mixed`](Self::samples_mixed) show
    /// of the squares the walk over triangle `q` visits, with squares classed by `class`:
    /// `(not_opaque, not_transparent)`, stopping once both hold.
    fn sample_evidence(
        &self,
        class: impl Fn(i64, i64) -> SquareClass,
        q: &[DVec2; 3],
        count: usize,
    ) -> (bool, bool) {
        let Some(texture) = &self.test.texture else {
            return (false, false);
        };
        let (mut not_opaque, mut not_transparent) = (false, false);
        for &[u, v] in MAJORITY_SAMPLES.iter().take(count) {
            let p = q[0] + (q[1] - q[0]) * u + (q[2] - q[0]) * v;
            let (i, j) = (floor(p.x), floor(p.y));
            match class(i, j) {
                SquareClass::Opaque => not_transparent = true,
                SquareClass::Transparent => not_opaque = true,
                SquareClass::Mixed if texture.filter == Filter::Nearest => return (true, true),
                SquareClass::Mixed => {
                    let reading = self.mixed_sample(texture, p, (i, j));
                    not_opaque |= reading.not_opaque;
                    not_transparent |= reading.not_transparent;
                }
            }
            if not_opaque && not_transparent {
                break;
            }
        }
        (not_opaque, not_transparent)
    }

    /// [`sample_evidence`](Self::sample_evidence)'s first four points on the coarse walk,
    /// all four read: what they show (`not_opaque`, `not_transparent`) and, as bits `k`,
    /// which of them pass ([`SampleReading::passes`]), for the 4-state lean of a mixed
    /// micro-triangle without a second read. Where all four lie in squares inside the image
    /// (all but the micro-triangles at its border), their classes come at once
    /// ([`CoarseCodes::inside_classes`]). With the corners' likewise
    /// ([`coarse_corners`](Self::coarse_corners)), a level-4 bake of `bench bake --peer`'s
    /// quad took 0.77 / 0.74 M instructions (blobs / circle, preparation included) instead
    /// of 0.84 / 0.77 M.
    fn coarse_samples(&self, codes: &CoarseCodes, q: &[DVec2; 3]) -> (bool, bool, u8) {
        let Some(texture) = &self.test.texture else {
            return (false, false, 0);
        };
        let (e1, e2) = (q[1] - q[0], q[2] - q[0]);
        let points = [0, 1, 2, 3].map(|k| {
            let [u, v] = MAJORITY_SAMPLES[k];
            q[0] + e1 * u + e2 * v
        });
        if let Some(PointClasses {
            opaque,
            transparent,
        }) = codes.inside_classes(&points)
        {
            // All four in squares inside the image: their classes at once, the mixed ones
            // read as below.
            let (mut not_opaque, mut not_transparent, mut passes) =
                (transparent != 0, opaque != 0, opaque);
            let mut mixed = !(opaque | transparent) & 0b1111;
            while mixed != 0 {
                let k = mixed.trailing_zeros() as usize;
                mixed &= mixed - 1;
                let p = points[k];
                let reading = self.mixed_sample(texture, p, (floor(p.x), floor(p.y)));
                not_opaque |= reading.not_opaque;
                not_transparent |= reading.not_transparent;
                passes |= (reading.passes as u8) << k;
            }
            return (not_opaque, not_transparent, passes);
        }
        let (mut not_opaque, mut not_transparent, mut passes) = (false, false, 0u8);
        for (k, &p) in points.iter().enumerate() {
            // As `sample_evidence` reads a point, with the pass bit kept (a shared reading
            // through a struct took 1.5 % more instructions on the coarse walk).
            let (i, j) = (floor(p.x), floor(p.y));
            let pass = match codes.square_class(i, j) {
                SquareClass::Opaque => {
                    not_transparent = true;
                    true
                }
                SquareClass::Transparent => {
                    not_opaque = true;
                    false
                }
                SquareClass::Mixed => {
                    let reading = self.mixed_sample(texture, p, (i, j));
                    not_opaque |= reading.not_opaque;
                    not_transparent |= reading.not_transparent;
                    reading.passes
                }
            };
            passes |= (pass as u8) << k;
        }
        (not_opaque, not_transparent, passes)
    }

    /// [`corner_evidence`](Self::corner_evidence) on the coarse walk: where all three
    /// corners lie in squares inside the image (most micro-triangles), their classes at once
    /// ([`CoarseCodes::inside_classes`]); else one by one.
    fn coarse_corners(&self, codes: &CoarseCodes, q: &[DVec2; 3]) -> (bool, bool) {
        let Some(texture) = &self.test.texture else {
            return (false, false);
        };
        let Some(PointClasses {
            opaque,
            transparent,
        }) = codes.inside_classes(q)
        else {
            return self.corner_evidence(|i, j| codes.square_class(i, j), q);
        };
        // A mixed corner square shows its exact alpha (the coarse codes exist only under
        // bilinear filtering, see `CoarseTexture::new`).
        let (mut not_opaque, mut not_transparent) = (transparent != 0, opaque != 0);
        let mut mixed = !(opaque | transparent) & 0b111;
        while mixed != 0 {
            let k = mixed.trailing_zeros() as usize;
            mixed &= mixed - 1;
            let p = q[k];
            let (i, j) = (floor(p.x), floor(p.y));
            if p.x > i as f64 && p.y > j as f64 {
                let reading = self.mixed_sample(texture, p, (i, j));
                not_opaque |= reading.not_opaque;
                not_transparent |= reading.not_transparent;
            }
        }
        (not_opaque, not_transparent)
    }

    /// What micro-triangle `q`'s three corners show (`not_opaque`, `not_transparent`), as
    /// the walk would see it: a corner's square is among those the walk visits (the corner
    /// lies in `q` and in the square), so an opaque or transparent one shows its class. A
    /// mixed one shows the exact alpha at the corner (as [`mixed_sample`](Self::mixed_sample)
    /// reads a sample) only where the corner lies strictly inside it: then the part of `q`
    /// that the walk clips to that square holds the corner, and its patch's range holds the
    /// corner's alpha. On a square's edge the part can shrink to the corner alone, which the
    /// walk does not count.
    ///
    /// `class` is the coarse walk's ([`CoarseCodes::square_class`]) or the grid's; under
    /// nearest filtering a mixed square shows nothing. Most mixed micro-triangles whose
    /// samples all fall on one side have the other side near a corner: on the quad's blobs
    /// the coarse walk's levels 4 / 5 / 6 took 0.78 / 3.03 / 8.56 M instructions with them
    /// (1.22 / 4.54 / 11.61 M without), and on the grid's walk, where they also come before
    /// the square-by-square walk of a small micro-triangle, levels 8 / 9 / 10 took 46.5 /
    /// 102.0 / 291.3 M (69.6 / 133.8 / 334.7 M). On micro-triangles of up to 4 squares the
    /// look-ups cost about what they save (1.5 % more at level 11).
    #[inline(always)]
    fn corner_evidence(
        &self,
        class: impl Fn(i64, i64) -> SquareClass,
        q: &[DVec2; 3],
    ) -> (bool, bool) {
        let Some(texture) = &self.test.texture else {
            return (false, false);
        };
        let bilinear = texture.filter == Filter::Bilinear;
        let (mut not_opaque, mut not_transparent) = (false, false);
        for &p in q {
            let (i, j) = (floor(p.x), floor(p.y));
            match class(i, j) {
                SquareClass::Opaque => not_transparent = true,
                SquareClass::Transparent => not_opaque = true,
                SquareClass::Mixed if bilinear && p.x > i as f64 && p.y > j as f64 => {
                    let reading = self.mixed_sample(texture, p, (i, j));
                    not_opaque |= reading.not_opaque;
                    not_transparent |= reading.not_transparent;
                }
                SquareClass::Mixed => {}
            }
        }
        (not_opaque, not_transparent)
    }

    /// How many of `samples` (barycentric points of triangle `q`, texel space) pass the
    /// alpha test under bilinear filtering, as [`SampleReading::passes`] has it: the exact
    /// (f64) bilinear alpha at the point at least the cutoff. Four texel reads a point.
    fn passing_samples(
        &self,
        texture: &AlphaTexture,
        q: &[DVec2; 3],
        samples: &[[f64; 2]],
    ) -> usize {
        samples
            .iter()
            .filter(|&&[u, v]| {
                let p = q[0] + (q[1] - q[0]) * u + (q[2] - q[0]) * v;
                let (i, j) = (floor(p.x), floor(p.y));
                let c = texture.texel_block(i, j).map(f64::from);
                blend(c, p - DVec2::new(i as f64, j as f64)) >= self.cutoff
            })
            .count()
    }

    /// What a sample point `p` on mixed square `(i, j)` shows under bilinear filtering: the
    /// exact (f64) bilinear alpha there against the cutoff and its margins (a slack of 10⁻⁹
    /// keeps f64 rounding from deciding the evidence), and whether it passes.
    #[inline(always)]
    fn mixed_sample(&self, texture: &AlphaTexture, p: DVec2, (i, j): (i64, i64)) -> SampleReading {
        const SLACK: f64 = 1e-9;
        let (c, m) = self.square_corners(texture, i, j);
        let alpha = blend(c, p - DVec2::new(i as f64, j as f64));
        SampleReading {
            not_opaque: alpha < self.cutoff + m - SLACK,
            not_transparent: alpha > self.cutoff - m + SLACK,
            passes: alpha >= self.cutoff,
        }
    }

    /// Whether the squares that lie wholly inside triangle `q` (inside an inscribed
    /// axis-aligned rectangle of its bounding box's proportions) prove it mixed: one mixed
    /// square, or an opaque and a transparent one. O(1). The squares wholly inside are among
    /// those the walk visits, and a whole mixed square's patch reaches its corner values, so
    /// this never says mixed where the walk would not.
    fn inscribed_mixed(&self, grid: &GridView, q: &[DVec2; 3]) -> bool {
        let eps = self.position_margin;
        let (lo, hi) = bounds(q);
        let (bw, bh) = (hi.x - lo.x, hi.y - lo.y);
        let twice_area = (q[1] - q[0]).perp_dot(q[2] - q[0]).abs();
        let perimeter = (q[1] - q[0]).length() + (q[2] - q[1]).length() + (q[0] - q[2]).length();
        let scale = (twice_area - eps * perimeter) / (2.0 * bw * bh);
        if !(scale > 0.0 && scale.is_finite()) {
            return false;
        }
        let (w, h) = (scale * bw, scale * bh);
        let Some(corner) = rectangle_inside(q, w, h, eps) else {
            return false;
        };
        let columns = (-floor(-corner.x), floor(corner.x + w) - 1);
        let rows = (-floor(-corner.y), floor(corner.y + h) - 1);
        if columns.0 > columns.1 || rows.0 > rows.1 {
            return false;
        }
        grid.verdict(columns, rows) == Verdict::Mixed
    }

    /// Walks the squares that triangle `q` (grown by the position margin) overlaps in `rows`,
    /// row by row, adding to `evidence`; `true` as soon as it is proven mixed or the work bound
    /// runs out.
    fn walk_rows(
        &self,
        grid: &GridView,
        q: &[DVec2; 3],
        rows: (i64, i64),
        evidence: &mut Evidence,
    ) -> bool {
        let tri = Polygon::triangle(q);
        for (j, (i0, i1)) in self.square_runs(&tri, rows) {
            for i in i0..=i1 {
                if self.visit_square(grid, q, (i, j), evidence) {
                    return true;
                }
            }
        }
        false
    }

    /// Per row `j` of `rows`, the run of squares `i0..=i1` that triangle `tri` grown by the
    /// position margin overlaps (rows it misses are skipped): what both walks visit.
    fn square_runs<'t>(
        &self,
        tri: &'t Polygon,
        rows: (i64, i64),
    ) -> impl Iterator<Item = (i64, (i64, i64))> + 't {
        let eps = self.position_margin;
        (rows.0..=rows.1).filter_map(move |j| {
            let (x0, x1) = tri.strip_extent(j as f64 - eps, j as f64 + 1.0 + eps)?;
            Some((j, (floor(x0 - eps), floor(x1 + eps))))
        })
    }

    /// Adds square `(i, j)`, which triangle `q` (grown by the position margin) overlaps, to
    /// `evidence`, for one unit of work: `true` once it is proven mixed or the bound runs out.
    fn visit_square(
        &self,
        grid: &GridView,
        q: &[DVec2; 3],
        (i, j): (i64, i64),
        evidence: &mut Evidence,
    ) -> bool {
        evidence.work += 1;
        if evidence.work > evidence.bound {
            return true;
        }
        match grid.class(i, j) {
            SquareClass::Opaque => evidence.opaque = true,
            SquareClass::Transparent => evidence.transparent = true,
            SquareClass::Mixed => match self.mixed_square(q, i, j) {
                Some(Verdict::Opaque) => evidence.opaque = true,
                Some(Verdict::Transparent) => evidence.transparent = true,
                Some(Verdict::Mixed) => return true,
                None => {}
            },
        }
        evidence.opaque && evidence.transparent
    }

    /// [`walk_rows`](Self::walk_rows), a row at a time: each row's run of squares is looked up
    /// tile by tile ([`GridView::row_classes`]), and only a run that holds a mixed square is
    /// then walked square by square. The same squares and verdicts as `walk_rows`; the work is
    /// counted as [`run_walk_work`] bounds it (a unit per row, per tile crossed and per mixed
    /// square examined).
    fn walk_runs(
        &self,
        grid: &GridView,
        q: &[DVec2; 3],
        rows: (i64, i64),
        evidence: &mut Evidence,
    ) -> bool {
        let tri = Polygon::triangle(q);
        for (j, (i0, i1)) in self.square_runs(&tri, rows) {
            evidence.work += 2 + ((i1 - i0) as u32 >> 3);
            if evidence.work > evidence.bound {
                return true;
            }
            let [opaque, transparent, mixed] = grid.row_classes((i0, i1), j);
            evidence.opaque |= opaque;
            evidence.transparent |= transparent;
            if evidence.opaque && evidence.transparent {
                return true;
            }
            if mixed {
                for i in i0..=i1 {
                    if grid.class(i, j) == SquareClass::Mixed
                        && self.visit_square(grid, q, (i, j), evidence)
                    {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// [`walk_runs`](Self::walk_runs), a band of rows at a time: the rows of each of the
    /// grid's tile rows that `rows` meets ([`GridView::band_end`]) are first decided at once
    /// by one rectangle query over the columns the band's strip of triangle `q` (grown by the
    /// position margin) overlaps, a superset of every row's run; only a band that query finds
    /// mixed is walked row by row. So a micro-triangle whose bounding box meets the alpha
    /// boundary only outside it (at coarse levels, most of those the box does not decide)
    /// costs a query per band, not a split down to the boundary. The same squares and verdicts
    /// as `walk_runs`: every band the query decides has a row with a non-empty run (the rows'
    /// strips cover the band's), and that row's squares are all of the decided class. The
    /// work is counted as [`band_walk_work`] bounds it (a unit per band and per 8 columns of
    /// its query, then `walk_runs`' units).
    fn walk_bands(
        &self,
        grid: &GridView,
        q: &[DVec2; 3],
        rows: (i64, i64),
        evidence: &mut Evidence,
    ) -> bool {
        let eps = self.position_margin;
        let tri = Polygon::triangle(q);
        let mut j0 = rows.0;
        while j0 <= rows.1 {
            let j1 = grid.band_end(j0).min(rows.1);
            if let Some((x0, x1)) = tri.strip_extent(j0 as f64 - eps, j1 as f64 + 1.0 + eps) {
                let columns = (floor(x0 - eps), floor(x1 + eps) + 1);
                evidence.work += 1 + ((columns.1 - columns.0) as u32 >> 3);
                if evidence.work > evidence.bound {
                    return true;
                }
                match grid.verdict(columns, (j0, j1)) {
                    Verdict::Opaque => evidence.opaque = true,
                    Verdict::Transparent => evidence.transparent = true,
                    Verdict::Mixed => {
                        if self.walk_runs(grid, q, (j0, j1), evidence) {
                            return true;
                        }
                    }
                }
                if evidence.opaque && evidence.transparent {
                    return true;
                }
            }
            j0 = j1 + 1;
        }
        false
    }

    /// The texture's codes when triangle `uvs` at `level` is classified from them
    /// ([`bake_coarse`](Self::bake_coarse)) rather than by the square grid: the texture
    /// qualifies ([`CoarseCodes`]), the corners are finite, a micro-triangle's grown box holds
    /// [`COARSE_SQUARES`] to [`COARSE_MAX_SQUARES`] squares, and none contains a whole texture
    /// period (that case the grid's whole-bake fill decides). O(1).
    fn coarse_texture(&self, uvs: [[f32; 2]; 3], level: Level) -> Option<CoarseTexture<'a>> {
        let codes = self.coarse?;
        let p = uvs.map(|uv| self.texel_space(uv));
        if !p.iter().all(|c| c.is_finite()) {
            return None;
        }
        let first = MicroTriangle::from_index(0, level).ok()?;
        let leaf = node_corners(&p, &first);
        let (columns, rows) = self.grown_box(&leaf);
        if !(COARSE_SQUARES..=COARSE_MAX_SQUARES).contains(&box_squares(columns, rows)) {
            return None;
        }
        if let Some((px, py)) = codes.period()
            && rectangle_inside(&leaf, px, py, self.position_margin).is_some()
        {
            return None;
        }
        Some(codes)
    }

    /// Whether an exact bake of triangle `uvs` at `level` needs the square grid (which
    /// [`prepare`](Self::prepare) builds): not where it is classified from the texel codes
    /// directly. O(1).
    pub fn needs_grid(&self, uvs: [[f32; 2]; 3], level: Level) -> bool {
        self.test.texture.is_some() && self.coarse_texture(uvs, level).is_none()
    }

    /// Whether an exact bake of triangle `uvs` at `level` reads the texture's pass bits (which
    /// [`prepare_pass_bits`](Self::prepare_pass_bits) builds): where it is classified from the
    /// texel codes, without the grid. O(1).
    pub fn needs_pass_bits(&self, uvs: [[f32; 2]; 3], level: Level) -> bool {
        self.coarse_texture(uvs, level).is_some()
    }

    /// [`classify`](Self::classify) from the texel codes, without the square grid: the
    /// verdict of the walk over every square that `q` (grown by the position margin) overlaps,
    /// with no work bound.
    ///
    /// 1. Four sample points (the first of [`samples_mixed`](Self::samples_mixed)'s), each
    ///    square classed from its corners ([`coarse_samples`](Self::coarse_samples)): mixed
    ///    when they show a square that is not opaque and one that is not transparent. What
    ///    they show counts as seen by the walk (their squares are among those it visits).
    ///    Which of them pass goes to `passing`: a mixed micro-triangle's 4-state lean
    ///    ([`lean`](Self::lean)). In a micro-triangle (`leaf`) left open, its three corners
    ///    next ([`corner_evidence`](Self::corner_evidence)), their evidence counted the same way.
    /// 2. Bands of [`COARSE_BAND_ROWS`] rows of squares: the pass bits of the block of texels
    ///    under the band's strip of `q` ([`StripExtents`], a superset of the rows' runs), all
    ///    set or all clear, prove every square the walk visits in the band opaque or
    ///    transparent ([`CoarseCodes::block_range`]). A remainder of up to 4 rows joins the
    ///    band before it: the grown box of a micro-triangle 64 squares tall spans 65 rows (66
    ///    where its ends lie on square edges), and the last row or two was a second block read.
    /// 3. A band that neither proves splits a node (`None`). In a micro-triangle at least
    ///    [`COARSE_CENTRES_WIDTH`] squares across, a band at least twice as wide as it is tall
    ///    first reads texel centres inside `q` on its rows ([`CoarseCodes::inner_range`]: a
    ///    texel centre's alpha is its texel's, so a passing one proves `q` not transparent, a
    ///    failing one not opaque, which with the samples' evidence usually proves it mixed at
    ///    once); one still open is split into bands of a quarter the rows (of 2 rows in a
    ///    narrower micro-triangle), and those under 4 rows are walked row by row, 64 squares'
    ///    classes at once, the mixed ones clipped
    ///    ([`coarse_bands`](Self::coarse_bands)). The level-4 / 5 blobs of `bench bake
    ///    --peer` took 1.22 / 4.54 M instructions so; with each band's remainder read as a
    ///    band of its own, 1.24 / 4.74 M (`687e20c`). With the samples read again for the
    ///    lean and the centres of one rectangle per band four times as wide as tall, 1.51 M
    ///    at level 4 (`fc01385`); without the centres, 1.75 M (`4dfeb3a`).
    fn classify_coarse(
        &self,
        codes: &CoarseCodes,
        q: &[DVec2; 3],
        leaf: bool,
        passing: &mut u8,
    ) -> Option<Verdict> {
        let (mut not_opaque, mut not_transparent, passes) = self.coarse_samples(codes, q);
        *passing = passes;
        if leaf && !(not_opaque && not_transparent) {
            let (o, t) = self.coarse_corners(codes, q);
            (not_opaque, not_transparent) = (not_opaque | o, not_transparent | t);
        }
        if not_opaque && not_transparent {
            return Some(Verdict::Mixed);
        }
        let (columns, rows) = self.grown_box(q);
        let strips = StripExtents::new(q);
        // What the samples and corners showed is what the walk would see of their squares.
        let mut seen = (not_transparent, not_opaque);
        let centres = leaf && columns.1 - columns.0 >= COARSE_CENTRES_WIDTH;
        let node = (leaf, centres);
        match self.coarse_bands(codes, q, &strips, rows, COARSE_BAND_ROWS, node, &mut seen) {
            None => None,
            Some(true) => Some(Verdict::Mixed),
            Some(false) => Some(verdict_of(seen.0, seen.1)),
        }
    }

    /// Adds the squares that the walk over `q` visits in `rows` to `seen` (opaque,
    /// transparent), a band of `band` rows at a time (the last one taking a remainder of up
    /// to `band / 16` rows, and tried by its centres as a band of `band` rows would be): a
    /// band whose block of codes
    /// ([`CoarseCodes::block_range`] under its strip of `q`, by `strips`) is all passing or all
    /// failing adds that class; one that is neither is, in a micro-triangle (`leaf`), first
    /// tried by its texel centres where `centres` (the micro-triangle is wide), then split
    /// into bands of a quarter the rows (of 2 rows where it is narrow), and below 4 rows
    /// walked exactly ([`walk_coarse`](Self::walk_coarse)). `Some(true)` once proven mixed;
    /// `None` for a node at its first band that is neither (it is split instead).
    #[allow(clippy::too_many_arguments)]
    fn coarse_bands(
        &self,
        codes: &CoarseCodes,
        q: &[DVec2; 3],
        strips: &StripExtents,
        rows: (i64, i64),
        band: i64,
        (leaf, centres): (bool, bool),
        seen: &mut (bool, bool),
    ) -> Option<bool> {
        let eps = self.position_margin;
        let mut j0 = rows.0;
        while j0 <= rows.1 {
            // The last band takes a remainder of up to 4 rows (of a 64-row band) whole.
            let j1 = if rows.1 - (j0 + band - 1) <= band / 16 {
                rows.1
            } else {
                j0 + band - 1
            };
            if let Some((x0, x1)) = strips.extent(j0 as f64 - eps, j1 as f64 + 1.0 + eps) {
                let columns = (floor(x0 - eps), floor(x1 + eps) + 1);
                let (passes, fails) = codes.block_range((j0, j1 + 1), columns);
                if !fails {
                    seen.0 = true;
                } else if !passes {
                    seen.1 = true;
                } else if !leaf {
                    return None;
                } else if centres && columns.1 - columns.0 >= 2 * (j1 - j0 + 1).min(band) && {
                    let (passes, fails) = codes.inner_range(q, (j0, j1 + 1), 2.0 * strips.slack());
                    seen.0 |= passes;
                    seen.1 |= fails;
                    seen.0 && seen.1
                } {
                    return Some(true);
                } else if band >= 4 {
                    // Narrow micro-triangles straight to bands of 2 rows: their bands of 8
                    // seldom decide what those do not (see `COARSE_CENTRES_WIDTH`).
                    let sub = if centres { band / 4 } else { 2 };
                    let node = (leaf, centres);
                    if self.coarse_bands(codes, q, strips, (j0, j1), sub, node, seen)? {
                        return Some(true);
                    }
                } else if self.walk_coarse(codes, q, (j0, j1), (&mut seen.0, &mut seen.1)) {
                    return Some(true);
                }
                if seen.0 && seen.1 {
                    return Some(true);
                }
            }
            j0 = j1 + 1;
        }
        Some(false)
    }

    /// [`walk_rows`](Self::walk_rows) over `rows` without the grid and without a work bound,
    /// adding to `(opaque, transparent)`: each row's run of squares 64 at a time
    /// ([`CoarseCodes::square_row`]), the mixed squares among them clipped
    /// ([`mixed_square`](Self::mixed_square)); `true` once proven mixed.
    fn walk_coarse(
        &self,
        codes: &CoarseCodes,
        q: &[DVec2; 3],
        rows: (i64, i64),
        (opaque, transparent): (&mut bool, &mut bool),
    ) -> bool {
        let mut buffers = [Vec::new(), Vec::new()];
        let tri = Polygon::triangle(q);
        for (j, (i0, i1)) in self.square_runs(&tri, rows) {
            let mut a = i0;
            while a <= i1 {
                let b = i1.min(a + 63);
                let (o, t) = codes.square_row(j, (a, b), &mut buffers);
                *opaque |= o != 0;
                *transparent |= t != 0;
                if *opaque && *transparent {
                    return true;
                }
                let mut mixed = !(o | t) & (u64::MAX >> (63 - (b - a)));
                while mixed != 0 {
                    let k = mixed.trailing_zeros() as i64;
                    mixed &= mixed - 1;
                    match self.mixed_square(q, a + k, j) {
                        Some(Verdict::Opaque) => *opaque = true,
                        Some(Verdict::Transparent) => *transparent = true,
                        Some(Verdict::Mixed) => return true,
                        None => {}
                    }
                    if *opaque && *transparent {
                        return true;
                    }
                }
                a = b + 1;
            }
        }
        false
    }

    /// The four corner texels of square `(i, j)` (bilinear: texels `(i..=i+1, j..=j+1)`, in
    /// the order of [`Bilinear::new`]) and the alpha margin for their spread.
    fn square_corners(&self, texture: &AlphaTexture, i: i64, j: i64) -> ([f64; 4], f64) {
        let corners = texture.texel_block(i, j).map(f64::from);
        let spread = corners.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - corners.iter().copied().fold(f64::INFINITY, f64::min);
        (corners, self.margin.at(spread))
    }

    /// The verdict on the part of triangle `q` inside a mixed square; `None` when the triangle
    /// only comes within the margin of it (the neighbouring squares' margins cover that). The
    /// triangle is clipped only where it crosses the square's edges and two cheaper proofs
    /// leave the verdict open ([`straddle_verdict`](Self::straddle_verdict)); a clip that
    /// keeps every vertex would return it whole, in order.
    fn mixed_square(&self, q: &[DVec2; 3], i: i64, j: i64) -> Option<Verdict> {
        let Some(texture) = &self.test.texture else {
            return Some(Verdict::Mixed);
        };
        if texture.filter == Filter::Nearest {
            return Some(Verdict::Mixed);
        }
        let (x, y) = (i as f64, j as f64);
        let inside = q.map(|p| point_inside_square(p, x, y));
        if !inside.contains(&true) {
            // No vertex inside: the part may be empty, and only the clip tells.
            let part = Polygon::triangle(q).clip_to_square(x, y);
            if part.is_empty() {
                return None;
            }
            return Some(self.patch_verdict(&self.square_patch(texture, i, j), part.points()));
        }
        let patch = self.square_patch(texture, i, j);
        if !inside.contains(&false) {
            return Some(self.patch_verdict(&patch, q));
        }
        if let Some(verdict) = self.straddle_verdict(&patch, q, inside, (x, y)) {
            return Some(verdict);
        }
        let part = Polygon::triangle(q).clip_to_square(x, y);
        Some(self.patch_verdict(&patch, part.points()))
    }

    /// The verdict on the part of triangle `q` inside square `(x, y)`, which `q` crosses with
    /// its vertices `inside` (at least one) in the square, where two proofs cheaper than the
    /// clip give it (`None`: clip):
    ///
    /// - the vertices inside are vertices of the clipped part as they are (a clip copies the
    ///   vertices it keeps), so patch values among them on both sides of the cutoff's margins
    ///   are what the clip's range would find: mixed;
    /// - the part lies in the rectangle where `q`'s bounding box meets the square, and a
    ///   bilinear patch's extremes over an axis-aligned rectangle are at its corners, so a
    ///   range of those four values that is surely opaque (transparent) is the part's too.
    fn straddle_verdict(
        &self,
        (patch, m): &(Bilinear, f64),
        q: &[DVec2; 3],
        inside: [bool; 3],
        (x, y): (f64, f64),
    ) -> Option<Verdict> {
        let (mut not_opaque, mut not_transparent) = (false, false);
        for (&p, _) in q.iter().zip(inside).filter(|(_, k)| *k) {
            let f = patch.at(p);
            not_opaque |= f < self.cutoff + m;
            not_transparent |= f > self.cutoff - m;
        }
        if not_opaque && not_transparent {
            return Some(Verdict::Mixed);
        }
        let (lo, hi) = bounds(q);
        let (x0, x1) = (lo.x.max(x), hi.x.min(x + 1.0));
        let (y0, y1) = (lo.y.max(y), hi.y.min(y + 1.0));
        let corners = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)];
        let values = corners.map(|(cx, cy)| patch.at(DVec2::new(cx, cy)));
        if values.iter().all(|&f| f >= self.cutoff + m) {
            Some(Verdict::Opaque)
        } else if values.iter().all(|&f| f <= self.cutoff - m) {
            Some(Verdict::Transparent)
        } else {
            None
        }
    }

    /// Square `(i, j)`'s bilinear patch and the alpha margin for its corners' spread.
    fn square_patch(&self, texture: &AlphaTexture, i: i64, j: i64) -> (Bilinear, f64) {
        let (corners, m) = self.square_corners(texture, i, j);
        (Bilinear::new(i as f64, j as f64, corners), m)
    }

    /// The verdict of a square's patch (and margin) over the convex polygon `part` inside it.
    fn patch_verdict(&self, (patch, m): &(Bilinear, f64), part: &[DVec2]) -> Verdict {
        let (lo, hi) = patch.range_of(part);
        if lo >= self.cutoff + m {
            Verdict::Opaque
        } else if hi <= self.cutoff - m {
            Verdict::Transparent
        } else {
            Verdict::Mixed
        }
    }
}

/// The bilinear blend of a square's corner values `c` (in [`Bilinear::new`]'s order) at
/// offset `f` from its lower corner, in f64.
#[inline(always)]
fn blend(c: [f64; 4], f: DVec2) -> f64 {
    let top = c[0] + (c[1] - c[0]) * f.x;
    let bottom = c[2] + (c[3] - c[2]) * f.x;
    top + (bottom - top) * f.y
}

/// The most nodes [`TriangleBaker::walk`]'s depth-first stack holds: 3 waiting siblings at
/// each of up to 12 levels below the root, and the last node's 4 children.
const WALK_STACK: usize = 3 * 12 + 4;

/// Texel-space corners of micro-triangle `tri` of the triangle `p` (barycentric interpolation
/// in f64 of its exact dyadic corners).
fn node_corners(p: &[DVec2; 3], tri: &MicroTriangle) -> [DVec2; 3] {
    // A power of two: its reciprocal is exact, and a product by it the quotient.
    let inverse = 1.0 / tri.level.segments() as f64;
    let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
    tri.corners.map(|c| {
        // At most 2^12: exact through i32 (one conversion each, where u32 took two).
        let (u, v) = (c[0] as i32 as f64 * inverse, c[1] as i32 as f64 * inverse);
        p[0] + e1 * u + e2 * v
    })
}

fn bounds(q: &[DVec2; 3]) -> (DVec2, DVec2) {
    (q[0].min(q[1]).min(q[2]), q[0].max(q[1]).max(q[2]))
}

/// What a sample point on a mixed square shows ([`TriangleBaker::mixed_sample`]).
#[derive(Clone, Copy)]
struct SampleReading {
    /// A square the walk visits is not surely opaque.
    not_opaque: bool,
    /// A square the walk visits is not surely transparent.
    not_transparent: bool,
    /// The alpha test passes at the point, as the exact (f64) bilinear alpha at its
    /// texel-space point has it (the sampler's f32 value at the f32-interpolated UV differs
    /// from that by rounding alone, so the two disagree only that near the cutoff): what a
    /// mixed micro-triangle's lean counts.
    passes: bool,
}

/// What a walk has seen so far of one micro-triangle.
struct Evidence {
    opaque: bool,
    transparent: bool,
    /// Units of work spent (see [`MICRO_TRIANGLE_WORK_BOUND`]).
    work: u32,
    /// Units it may spend ([`leaf_work_bound`]).
    bound: u32,
}

impl Evidence {
    fn new(bound: u32) -> Evidence {
        Evidence {
            opaque: false,
            transparent: false,
            work: 0,
            bound,
        }
    }

    /// The verdict once everything has been seen.
    fn verdict(&self) -> Verdict {
        verdict_of(self.opaque, self.transparent)
    }
}

/// The verdict on squares of which some are surely opaque (`opaque`) and some surely
/// transparent (`transparent`): uniform only when just one of them holds.
fn verdict_of(opaque: bool, transparent: bool) -> Verdict {
    match (opaque, transparent) {
        (true, false) => Verdict::Opaque,
        (false, true) => Verdict::Transparent,
        _ => Verdict::Mixed,
    }
}

/// An upper bound on [`TriangleBaker::walk_runs`]'s work before it meets a mixed square, for
/// a triangle whose grown box has `rows` and `squares`: per row 2 units and one per 8 squares
/// of the box's width.
fn run_walk_work(rows: (i64, i64), squares: u64) -> u64 {
    let height = (rows.1 - rows.0 + 1) as u64;
    height * (2 + squares / height / 8)
}

/// An upper bound on [`TriangleBaker::walk_bands`]' work before it meets a mixed square, for
/// a triangle whose grown box has `rows` and `squares`: per band (at most one per 8 rows, and
/// one more for the first) a unit and one per 8 squares of the box's width, plus every row
/// walked as [`run_walk_work`] counts it.
fn band_walk_work(rows: (i64, i64), squares: u64) -> u64 {
    let height = (rows.1 - rows.0 + 1) as u64;
    let bands = height / 8 + 2;
    bands * (1 + squares / height / 8) + run_walk_work(rows, squares)
}

/// Whether a box of squares is one square or two side by side ([`TriangleBaker::classify_small`]).
fn is_small_box((i0, i1): (i64, i64), (j0, j1): (i64, i64)) -> bool {
    let extent = (i1.saturating_sub(i0), j1.saturating_sub(j0));
    matches!(extent, (0, 0) | (1, 0) | (0, 1))
}

fn box_squares((i0, i1): (i64, i64), (j0, j1): (i64, i64)) -> u64 {
    ((i1 - i0 + 1) as u64).saturating_mul((j1 - j0 + 1) as u64)
}

/// The four halves-scaled sub-triangles of `t` (corners and edge midpoints).
fn split(t: &[DVec2; 3]) -> [[DVec2; 3]; 4] {
    let m01 = (t[0] + t[1]) * 0.5;
    let m12 = (t[1] + t[2]) * 0.5;
    let m20 = (t[2] + t[0]) * 0.5;
    [
        [t[0], m01, m20],
        [m01, t[1], m12],
        [m20, m12, t[2]],
        [m01, m12, m20],
    ]
}

/// The state of a mixed micro-triangle: unknown, leaning opaque or transparent; in 2-state,
/// the side it leans to.
fn mixed_leaning(leans_opaque: bool, format: Format) -> OpacityState {
    match (format, leans_opaque) {
        (Format::FourState, true) => OpacityState::UnknownOpaque,
        (Format::FourState, false) => OpacityState::UnknownTransparent,
        (Format::TwoState, true) => OpacityState::Opaque,
        (Format::TwoState, false) => OpacityState::Transparent,
    }
}

/// The lower corner of an axis-aligned `w × h` rectangle that lies inside triangle `q` shrunk
/// by `margin` (every point of it at least `0.999 · margin` inside: the last thousandth
/// absorbs rounding where it only just fits), if one fits; `None` otherwise.
///
/// The rectangle `[x, x + w] × [y, y + h]` is inside when, for every edge with outward unit
/// normal `n` through corner `c`, `n·(x, y) + max(0, n.x)·w + max(0, n.y)·h <= n·c - margin`:
/// three half-planes with the triangle's own normals, so the corners that fit form a smaller
/// copy of the triangle (empty or inverted when nothing fits; summing the constraints shows it
/// is non-empty exactly when `w·height + h·width <= 2·area - margin·perimeter`, with the
/// bounding box's width and height). Its centroid is tried. O(1).
pub(crate) fn rectangle_inside(q: &[DVec2; 3], w: f64, h: f64, margin: f64) -> Option<DVec2> {
    let cross = (q[1] - q[0]).perp_dot(q[2] - q[0]);
    if !(cross.is_finite() && cross != 0.0 && w.is_finite() && h.is_finite()) {
        return None;
    }
    // Counter-clockwise, so that (e.y, -e.x) points out.
    let q = if cross > 0.0 { *q } else { [q[0], q[2], q[1]] };
    let line = |k: usize| {
        let e = q[(k + 1) % 3] - q[k];
        let n = DVec2::new(e.y, -e.x) / e.length();
        (
            n,
            n.dot(q[k]) - margin - n.x.max(0.0) * w - n.y.max(0.0) * h,
        )
    };
    let lines = [line(0), line(1), line(2)];
    let meet = |(a, da): (DVec2, f64), (b, db): (DVec2, f64)| {
        let det = a.perp_dot(b);
        DVec2::new(da * b.y - db * a.y, a.x * db - b.x * da) / det
    };
    let c = (meet(lines[0], lines[1]) + meet(lines[1], lines[2]) + meet(lines[2], lines[0])) / 3.0;
    let slack = 1e-3 * margin;
    (c.is_finite() && lines.iter().all(|&(n, d)| n.dot(c) <= d + slack)).then_some(c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::micromap::alpha::Texels;
    use rand::rngs::SmallRng;
    use rand::{RngExt, SeedableRng};

    /// An `n × n` 8-bit ramp across the cutoff (code 128 on the edge, `slope` codes a texel)
    /// whose edge waves about the middle column by `amplitude` texels over `period`: many
    /// mixed squares whose alpha lies just either side of the cutoff.
    fn wavy_edge(n: u32, amplitude: f32, period: f32, slope: f32) -> Vec<u8> {
        (0..n * n)
            .map(|i| {
                let (x, y) = ((i % n) as f32, (i / n) as f32);
                let edge = n as f32 / 2.0 + amplitude * (y / period).sin();
                (128.0 + (x - edge) * slope).clamp(0.0, 255.0) as u8
            })
            .collect()
    }

    /// The alpha test, cutoff 0.5, of an `n × n` texture of `texels` under `wraps` (s, t) and
    /// `filter`.
    fn square_test(
        n: u32,
        texels: Texels<'_>,
        (wrap_s, wrap_t): (crate::micromap::alpha::Wrap, crate::micromap::alpha::Wrap),
        filter: Filter,
    ) -> AlphaTest<'_> {
        AlphaTest {
            texture: Some(crate::micromap::alpha::AlphaTexture {
                width: n,
                height: n,
                texels,
                wrap_s,
                wrap_t,
                filter,
            }),
            constant: 1.0,
            cutoff: 0.5,
        }
    }

    /// The verdict of the walk over every square triangle `q` (grown by the margin) overlaps in
    /// `rows`, one by one, with no work bound: the oracle of the faster paths.
    fn exhaustive_walk(
        baker: &TriangleBaker,
        grid: &GridView,
        q: &[DVec2; 3],
        rows: (i64, i64),
    ) -> Verdict {
        let mut evidence = Evidence::new(u32::MAX);
        if baker.walk_rows(grid, q, rows, &mut evidence) {
            Verdict::Mixed
        } else {
            evidence.verdict()
        }
    }

    /// An `n × n` image with its axes swapped (an edge along y then lies along x).
    fn transposed(codes: &[u8], n: u32) -> Vec<u8> {
        (0..n * n)
            .map(|k| codes[((k % n) * n + k / n) as usize])
            .collect()
    }
    /// A coordinate in `range`; a third of the time on the nearest texel-square line instead,
    /// or a hair either side of it (where the margins and the clips decide).
    fn near_lines(rng: &mut SmallRng, range: std::ops::Range<f64>) -> f64 {
        const HAIRS: [f64; 5] = [0.0, 1e-12, -1e-12, 1e-4, -1e-4];
        let x: f64 = rng.random_range(range);
        if rng.random_range(0..3) == 0 {
            x.round() + HAIRS[rng.random_range(0..HAIRS.len())]
        } else {
            x
        }
    }

    /// A triangle whose corners lie within `size` (drawn from `sizes`, at least 1) of a centre
    /// drawn from `centres` on both axes, every coordinate by [`near_lines`].
    fn triangle_near_lines(
        rng: &mut SmallRng,
        centres: std::ops::Range<f64>,
        sizes: std::ops::Range<f64>,
    ) -> [DVec2; 3] {
        let mut coordinate = |range| near_lines(rng, range);
        let c = DVec2::new(coordinate(centres.clone()), coordinate(centres));
        let size = coordinate(sizes).max(1.0);
        [0, 1, 2].map(|_| {
            DVec2::new(
                coordinate(c.x - size..c.x + size),
                coordinate(c.y - size..c.y + size),
            )
        })
    }

    /// Signed distance of `p` inside triangle `q` (positive inside): the least over its edges.
    fn depth(q: &[DVec2; 3], p: DVec2) -> f64 {
        let ccw = (q[1] - q[0]).perp_dot(q[2] - q[0]) > 0.0;
        (0..3)
            .map(|k| {
                let e = q[(k + 1) % 3] - q[k];
                let d = e.perp_dot(p - q[k]) / e.length();
                if ccw { d } else { -d }
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// A mixed micro-triangle's lean, read at its samples' texel-space points (on the coarse
    /// walk from the four samples it already read), is the alpha test's at their UVs
    /// ([`TriangleBaker::mixed_state`]) wherever no sample's alpha is within 10⁻⁵ of the
    /// cutoff: 2- and 4-state, on the coarse walk and on the grid's, on a wavy ramp where
    /// many samples fall on mixed squares.
    #[test]
    fn the_lean_is_the_alpha_tests_at_the_samples() {
        let n = 256;
        let codes = wavy_edge(n, 40.0, 9.0, 6.0);
        let values: [f32; 256] = std::array::from_fn(|c| c as f32 / 255.0);
        let texels = Texels::Unorm8 {
            codes: &codes,
            values: &values,
        };
        let wraps = (
            crate::micromap::alpha::Wrap::ClampToEdge,
            crate::micromap::alpha::Wrap::ClampToEdge,
        );
        let test = square_test(n, texels, wraps, Filter::Bilinear);
        let baker = TriangleBaker::new(test, 1.0);
        baker.prepare().unwrap();
        let near_cutoff = |uvs: &[[f32; 2]; 3], tri: &MicroTriangle, format: Format| {
            let step = 1.0 / tri.level.segments() as f64;
            let c = tri
                .corners
                .map(|k| [k[0] as f64 * step, k[1] as f64 * step]);
            let count = if format == Format::TwoState { 16 } else { 4 };
            MAJORITY_SAMPLES[..count].iter().any(|&[su, sv]| {
                let sw = 1.0 - su - sv;
                let b = [
                    sw * c[0][0] + su * c[1][0] + sv * c[2][0],
                    sw * c[0][1] + su * c[1][1] + sv * c[2][1],
                ];
                (test.alpha_at(TriangleBaker::uv_at(uvs, b)) - 0.5).abs() < 1e-5
            })
        };
        let (mut compared, mut excused) = (0, 0);
        let mut paths = [false; 2];
        for uvs in [
            [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            [[1.0, 1.0], [0.0, 1.0], [1.0, 0.0]],
            [[0.1, 0.05], [0.93, 0.2], [0.3, 0.97]],
        ] {
            for l in 2..=7 {
                let level = Level::new(l).unwrap();
                paths[baker.needs_grid(uvs, level) as usize] = true;
                let four = baker.bake(uvs, level, Format::FourState, Mode::Exact);
                let two = baker.bake(uvs, level, Format::TwoState, Mode::Exact);
                for (index, state) in four.iter().enumerate() {
                    if state.is_known() {
                        continue;
                    }
                    let tri = MicroTriangle::from_index(index as u32, level).unwrap();
                    for (format, got) in
                        [(Format::FourState, *state), (Format::TwoState, two[index])]
                    {
                        compared += 1;
                        if got != baker.mixed_state(&uvs, &tri, format) {
                            assert!(
                                near_cutoff(&uvs, &tri, format),
                                "level {l}, micro-triangle {index} ({format:?}): {got:?}"
                            );
                            excused += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(paths, [true, true], "both walks ran");
        eprintln!("{compared} leans compared, {excused} differing with a sample at the cutoff");
        assert!(compared > 2000, "{compared} leans compared");
    }

    /// The 16 sample points are the centroids of the level-2 micro-triangles, decoded from
    /// their bird-curve indices, bit for bit: the four level-1 centroids (the middle children
    /// 1, 5, 9, 13) first, then every other index once, in order.
    #[test]
    fn the_majority_samples_are_the_level_2_centroids() {
        let level = Level::new(2).unwrap();
        let order = [1u32, 5, 9, 13, 0, 2, 3, 4, 6, 7, 8, 10, 11, 12, 14, 15];
        for (k, &i) in order.iter().enumerate() {
            let centroid = MicroTriangle::from_index(i, level).unwrap().centroid();
            assert_eq!(MAJORITY_SAMPLES[k], centroid, "sample {k} (index {i})");
        }
        let level1 = Level::new(1).unwrap();
        for (k, sample) in MAJORITY_SAMPLES[..4].iter().enumerate() {
            let centroid = MicroTriangle::from_index(k as u32, level1)
                .unwrap()
                .centroid();
            assert_eq!(*sample, centroid, "level-1 centroid {k}");
        }
    }

    /// The 16-point proof of mixed is sound: wherever it says mixed, the exhaustive walk over
    /// every square the triangle overlaps says mixed too. And it is not idle: on random
    /// triangles across a soft alpha edge it proves a good share of the mixed ones, under both
    /// filters, over 8-bit codes and over f32 values.
    #[test]
    fn the_sample_proof_of_mixed_agrees_with_the_exhaustive_walk() {
        use crate::micromap::alpha::{UNORM8_VALUES, Wrap};
        let n = 64u32;
        // A soft ramp across the cutoff (a few texels wide) and a wavy edge: many mixed squares
        // whose alpha lies just either side of the cutoff.
        let codes = wavy_edge(n, 6.0, 5.0, 9.0);
        let values: Vec<f32> = codes.iter().map(|&c| UNORM8_VALUES[c as usize]).collect();
        let mut rng = SmallRng::seed_from_u64(12);
        for filter in [Filter::Bilinear, Filter::Nearest] {
            for texels in [
                Texels::F32(&values),
                Texels::Unorm8 {
                    codes: &codes,
                    values: &UNORM8_VALUES,
                },
            ] {
                let test = square_test(n, texels, (Wrap::Repeat, Wrap::ClampToEdge), filter);
                let baker = TriangleBaker::new(test, 1.0);
                let grid = baker.grid_view().unwrap();
                let (mut proven, mut mixed) = (0, 0);
                for _ in 0..4000 {
                    let centre =
                        DVec2::new(rng.random_range(20.0..44.0), rng.random_range(0.0..64.0));
                    let size = rng.random_range(1.0..12.0);
                    let q = [0, 1, 2].map(|_| {
                        centre
                            + DVec2::new(
                                rng.random_range(-size..size),
                                rng.random_range(-size..size),
                            )
                    });
                    let (_, rows) = baker.grown_box(&q);
                    let walk = exhaustive_walk(&baker, &grid, &q, rows);
                    let says = baker.samples_mixed(&grid, &q);
                    assert!(
                        !says || walk == Verdict::Mixed,
                        "{filter:?} {q:?}: walk says {walk:?}"
                    );
                    mixed += (walk == Verdict::Mixed) as u32;
                    proven += says as u32;
                }
                assert!(
                    mixed > 1000 && proven * 3 > mixed,
                    "{filter:?}: {proven} of {mixed} mixed triangles proven by samples"
                );
            }
        }
    }

    /// Each side that a micro-triangle's corners show ([`TriangleBaker::corner_evidence`]) is
    /// one the exhaustive walk sees: where the corners show a passing point the walk does not
    /// call the triangle transparent, where they show a failing one not opaque. Corners on
    /// square edges and texel centres (with hairs either side), mixed squares among them, with
    /// the coarse walk's classes (8-bit codes, the edge upright and lying) and the grid's (f32
    /// texels; nearest filtering).
    #[test]
    fn the_corners_show_what_the_walk_sees() {
        use crate::micromap::alpha::{UNORM8_VALUES, Wrap};
        let n = 64u32;
        let upright = wavy_edge(n, 6.0, 5.0, 9.0);
        let lying = transposed(&upright, n);
        let values: Vec<f32> = upright.iter().map(|&c| UNORM8_VALUES[c as usize]).collect();
        let mut rng = SmallRng::seed_from_u64(29);
        // The coarse walk's classes (8-bit codes), and the grid's (f32 texels; nearest).
        let cases = [
            (
                Texels::Unorm8 {
                    codes: &upright,
                    values: &UNORM8_VALUES,
                },
                Filter::Bilinear,
            ),
            (
                Texels::Unorm8 {
                    codes: &lying,
                    values: &UNORM8_VALUES,
                },
                Filter::Bilinear,
            ),
            (Texels::F32(&values), Filter::Bilinear),
            (
                Texels::Unorm8 {
                    codes: &lying,
                    values: &UNORM8_VALUES,
                },
                Filter::Nearest,
            ),
        ];
        for (k, (texels, filter)) in cases.into_iter().enumerate() {
            let test = square_test(n, texels, (Wrap::Repeat, Wrap::ClampToEdge), filter);
            let baker = TriangleBaker::new(test, 1.0);
            let texture = baker.coarse.filter(|_| k < 2);
            assert_eq!(texture.is_some(), k < 2, "case {k}: the codes qualify");
            let bits = texture.map(|t| t.pass_bits());
            let coarse = texture
                .zip(bits.as_ref())
                .map(|(t, b)| CoarseCodes::new(t, b));
            let grid = baker.grid_view().unwrap();
            let class = |i, j| match &coarse {
                Some(codes) => codes.square_class(i, j),
                None => grid.class(i, j),
            };
            let (mut shown, mut beyond_samples, mut on_mixed) = (0, 0, 0);
            for _ in 0..6000 {
                let mut q = triangle_near_lines(&mut rng, 8.0..56.0, 1.0..24.0);
                // Some corners on half-integers (texel centres), as the quad's are, and some
                // on integers (square edges, where a mixed square shows nothing).
                for p in &mut q {
                    match rng.random_range(0..6) {
                        0 | 1 => p.x = p.x.floor() + 0.5,
                        2 => p.x = p.x.floor(),
                        _ => {}
                    }
                    match rng.random_range(0..6) {
                        0 | 1 => p.y = p.y.floor() + 0.5,
                        2 => p.y = p.y.floor(),
                        _ => {}
                    }
                }
                let (_, rows) = baker.grown_box(&q);
                let walk = exhaustive_walk(&baker, &grid, &q, rows);
                let (not_opaque, not_transparent) = baker.corner_evidence(class, &q);
                if let Some(codes) = &coarse {
                    // The coarse walk's three squares at once, as one by one.
                    let at_once = baker.coarse_corners(codes, &q);
                    assert_eq!(at_once, (not_opaque, not_transparent), "case {k}, {q:?}");
                }
                assert!(
                    !not_opaque || walk != Verdict::Opaque,
                    "case {k}, {q:?}: walk says {walk:?}"
                );
                assert!(
                    !not_transparent || walk != Verdict::Transparent,
                    "case {k}, {q:?}: walk says {walk:?}"
                );
                shown += (not_opaque || not_transparent) as u32;
                let (o, t) = baker.sample_evidence(class, &q, 4);
                beyond_samples += ((not_opaque && !o) || (not_transparent && !t)) as u32;
                on_mixed += q
                    .iter()
                    .filter(|p| class(floor(p.x), floor(p.y)) == SquareClass::Mixed)
                    .count() as u32;
            }
            assert!(
                // Nearest filtering's squares are texels, none of them mixed.
                shown > 4000 && beyond_samples > 300 && (on_mixed > 400 || k == 3),
                "case {k}: {shown} shown, {beyond_samples} beyond the samples, {on_mixed} \
                 corners on mixed squares"
            );
        }
    }

    /// The band walk gives the exhaustive walk's verdict (every square the grown triangle
    /// overlaps, visited one by one), with no work bound, under both filters, every wrap mode,
    /// from 8-bit codes (by code thresholds at UV magnitude 1, by code pairs at 3000) and from
    /// f32 values: on triangles of 2 to 40 texels across, over a wavy soft edge and across the
    /// texture's borders, corners on texel-square lines and a hair either side of them. And
    /// its band queries decide: each verdict comes up hundreds of times, and most triangles
    /// that the walk calls uniform are decided without walking a band's rows.
    #[test]
    fn the_band_walk_agrees_with_the_exhaustive_walk() {
        use crate::micromap::alpha::{UNORM8_VALUES, Wrap};
        let n = 96u32;
        let codes = wavy_edge(n, 9.0, 7.0, 12.0);
        let values: Vec<f32> = codes.iter().map(|&c| UNORM8_VALUES[c as usize]).collect();
        let mut rng = SmallRng::seed_from_u64(31);
        for filter in [Filter::Bilinear, Filter::Nearest] {
            for wrap in [Wrap::Repeat, Wrap::ClampToEdge, Wrap::MirroredRepeat] {
                for (texels, magnitude) in [
                    (Texels::F32(&values), 1.0),
                    (
                        Texels::Unorm8 {
                            codes: &codes,
                            values: &UNORM8_VALUES,
                        },
                        1.0,
                    ),
                    (
                        Texels::Unorm8 {
                            codes: &codes,
                            values: &UNORM8_VALUES,
                        },
                        3000.0,
                    ),
                ] {
                    let test = square_test(n, texels, (wrap, wrap), filter);
                    let baker = TriangleBaker::new(test, magnitude);
                    let grid = baker.grid_view().unwrap();
                    let (mut verdicts, mut uniform, mut walked) = ([0u32; 3], 0u32, 0u32);
                    for _ in 0..1500 {
                        let q = triangle_near_lines(&mut rng, -20.0..116.0, 1.0..20.0);
                        let (columns, rows) = baker.grown_box(&q);
                        let want = exhaustive_walk(&baker, &grid, &q, rows);
                        let mut bands = Evidence::new(u32::MAX);
                        let got = if baker.walk_bands(&grid, &q, rows, &mut bands) {
                            Verdict::Mixed
                        } else {
                            bands.verdict()
                        };
                        assert_eq!(got, want, "{filter:?} {wrap:?} x{magnitude}: {q:?}");
                        verdicts[got as usize] += 1;
                        if want != Verdict::Mixed {
                            uniform += 1;
                            // Units past one per band and per 8 of the box's columns:
                            // some band's rows were walked.
                            let height = (rows.1 - rows.0 + 1) as u32;
                            let width = (columns.1 - columns.0) as u32;
                            walked += (bands.work > (height / 8 + 2) * (1 + width / 8)) as u32;
                        }
                    }
                    assert!(
                        verdicts.iter().all(|&v| v > 100),
                        "{filter:?} {wrap:?} x{magnitude}: verdicts {verdicts:?}"
                    );
                    assert!(
                        walked * 2 < uniform,
                        "{filter:?} {wrap:?} x{magnitude}: {walked} of {uniform} uniform walked"
                    );
                }
            }
        }
    }

    /// The coarse walk from the texel codes (no square grid) gives the verdict of the walk over
    /// every square: on micro-triangles of 1 to 60 texels across a wavy alpha edge, inside the
    /// texture and over its border under every wrap (each axis its own), with corners on square
    /// lines and a hair either side; and, for an inner node, a uniform verdict only where the
    /// walk gives it. Then whole bakes through it equal the grid's, at levels where it is taken.
    #[test]
    fn the_coarse_walk_agrees_with_the_exhaustive_walk() {
        use crate::micromap::alpha::{UNORM8_VALUES, Wrap};
        let n = 96u32;
        let upright = wavy_edge(n, 9.0, 7.0, 12.0);
        // The same edge lying along x, so that it also crosses the bands' first and last
        // rows (where a band's block of codes must reach the texel row below the band).
        let lying = transposed(&upright, n);
        let mut rng = SmallRng::seed_from_u64(47);
        let wraps = [Wrap::Repeat, Wrap::ClampToEdge, Wrap::MirroredRepeat];
        let cases = [&upright, &lying].into_iter().flat_map(|codes| {
            wraps
                .iter()
                .flat_map(move |&s| wraps.map(|t| (codes, (s, t))))
        });
        for (codes, (wrap_s, wrap_t)) in cases {
            let texels = Texels::Unorm8 {
                codes,
                values: &UNORM8_VALUES,
            };
            let test = square_test(n, texels, (wrap_s, wrap_t), Filter::Bilinear);
            let baker = TriangleBaker::new(test, 1.0);
            let texture = baker.coarse.expect("8-bit codes at magnitude 1 qualify");
            let bits = texture.pass_bits();
            let codes = CoarseCodes::new(texture, &bits);
            let grid = baker.grid_view().unwrap();
            // Each square's class from its codes is the grid's, inside the texture and past
            // its edges (one period and a few squares more).
            let around = -(n as i64) - 3..2 * n as i64 + 3;
            for j in around.clone() {
                for i in around.clone() {
                    assert_eq!(
                        codes.square_class(i, j),
                        grid.class(i, j),
                        "{wrap_s:?} {wrap_t:?}: square ({i}, {j})"
                    );
                }
            }
            let mut verdicts = [0u32; 3];
            let mut inner_uniform = 0u32;
            for _ in 0..1500 {
                let q = triangle_near_lines(&mut rng, -30.0..126.0, 1.0..60.0);
                let (_, rows) = baker.grown_box(&q);
                let want = exhaustive_walk(&baker, &grid, &q, rows);
                let got = baker.classify_coarse(&codes, &q, true, &mut 0);
                assert_eq!(got, Some(want), "{wrap_s:?} {wrap_t:?}: {q:?}");
                verdicts[want as usize] += 1;
                match baker.classify_coarse(&codes, &q, false, &mut 0) {
                    Some(v @ (Verdict::Opaque | Verdict::Transparent)) => {
                        assert_eq!(v, want, "inner node, {wrap_s:?} {wrap_t:?}: {q:?}");
                        inner_uniform += 1;
                    }
                    Some(Verdict::Mixed) | None => {}
                }
            }
            assert!(
                verdicts.iter().all(|&v| v > 100),
                "{wrap_s:?} {wrap_t:?}: verdicts {verdicts:?}"
            );
            assert!(
                inner_uniform > 200,
                "{wrap_s:?} {wrap_t:?}: {inner_uniform}"
            );
            // Whole bakes: a triangle over the texture and past its border, at the levels
            // whose micro-triangles are large enough to be read from the codes.
            let uvs = [[-0.3f32, -0.2], [1.25, 0.1], [0.05, 1.3]];
            let mut coarse_levels = 0;
            for l in 0..=4 {
                let level = Level::new(l).unwrap();
                if baker.coarse_texture(uvs, level).is_none() {
                    continue;
                }
                coarse_levels += 1;
                assert!(!baker.needs_grid(uvs, level));
                for format in [Format::FourState, Format::TwoState] {
                    let ours = baker.bake(uvs, level, format, Mode::Exact);
                    let mut by_grid = vec![OpacityState::Transparent; ours.len()];
                    baker.bake_exact(&grid, uvs, level, format, &mut by_grid);
                    assert_eq!(
                        ours, by_grid,
                        "{wrap_s:?} {wrap_t:?}, level {l}, {format:?}"
                    );
                }
            }
            assert!(
                coarse_levels >= 1,
                "{wrap_s:?} {wrap_t:?}: {coarse_levels} levels"
            );
        }
    }

    /// The small-box path (a grown box of one square, or two side by side) gives the general
    /// path's verdict (box query, then the walk over the squares), for leaves and inner nodes,
    /// under both filters and at the texture's edges under every wrap: on sub-texel triangles
    /// across a soft alpha edge, with corners on the squares' edges and a hair either side of
    /// them, where the margins decide, and on a NaN corner. And it is taken: most of
    /// these triangles go through it.
    #[test]
    fn the_small_box_path_agrees_with_the_general_walk() {
        use crate::micromap::alpha::{AlphaTexture, UNORM8_VALUES, Wrap};
        let n = 16u32;
        let codes = wavy_edge(n, 3.0, 3.0, 16.0);
        let mut rng = SmallRng::seed_from_u64(15);
        for filter in [Filter::Bilinear, Filter::Nearest] {
            for wrap in [Wrap::Repeat, Wrap::ClampToEdge, Wrap::MirroredRepeat] {
                let test = AlphaTest {
                    texture: Some(AlphaTexture {
                        width: n,
                        height: n,
                        texels: Texels::Unorm8 {
                            codes: &codes,
                            values: &UNORM8_VALUES,
                        },
                        wrap_s: wrap,
                        wrap_t: wrap,
                        filter,
                    }),
                    constant: 1.0,
                    cutoff: 0.5,
                };
                // A large UV magnitude, so the position margin is wide enough to matter.
                let baker = TriangleBaker::new(test, 3000.0);
                let grid = baker.grid_view().unwrap();
                let (mut small, mut verdicts) = (0, [0u32; 3]);
                for k in 0..30_000 {
                    let mut coordinate = |range| near_lines(&mut rng, range);
                    let c = DVec2::new(coordinate(-2.0..18.0), coordinate(-2.0..18.0));
                    let size = rng.random_range(0.01..0.8);
                    let mut q = [0, 1, 2].map(|_| {
                        c + DVec2::new(rng.random_range(-size..size), rng.random_range(-size..size))
                    });
                    if k % 1000 == 0 {
                        q[k / 1000 % 3].x = f64::NAN;
                    }
                    let (columns, rows) = baker.grown_box(&q);
                    let is_small = is_small_box(columns, rows);
                    for leaf in [true, false] {
                        let bound = MICRO_TRIANGLE_WORK_BOUND;
                        let general =
                            baker.classify_general(&grid, &q, (columns, rows), leaf, bound);
                        let got = baker.classify(&grid, &q, leaf, bound);
                        assert_eq!(got, general, "{filter:?} {wrap:?} leaf {leaf}: {q:?}");
                    }
                    if is_small && q.iter().all(|p| p.is_finite()) {
                        small += 1;
                        let v = baker.classify(&grid, &q, true, MICRO_TRIANGLE_WORK_BOUND);
                        verdicts[v.map_or(2, |v| v as usize)] += 1;
                    }
                }
                assert!(small > 15_000, "{filter:?} {wrap:?}: {small} small boxes");
                assert!(
                    verdicts.iter().all(|&v| v > 300),
                    "{filter:?} {wrap:?}: verdicts {verdicts:?}"
                );
            }
        }
    }

    /// The straddle proofs give what the clip gives: on triangles across a square's edges
    /// (corners on the edges, and a hair either side of them, included), the verdict on a
    /// mixed square equals that of the patch's range over the clipped triangle, and the
    /// proofs decide a good share of them without the clip (each of mixed, opaque and
    /// transparent some hundreds of times).
    #[test]
    fn the_straddle_proofs_agree_with_the_clip() {
        use crate::micromap::alpha::{AlphaTexture, UNORM8_VALUES, Wrap};
        let n = 16u32;
        let codes = wavy_edge(n, 3.0, 3.0, 16.0);
        let texture = AlphaTexture {
            width: n,
            height: n,
            texels: Texels::Unorm8 {
                codes: &codes,
                values: &UNORM8_VALUES,
            },
            wrap_s: Wrap::ClampToEdge,
            wrap_t: Wrap::ClampToEdge,
            filter: Filter::Bilinear,
        };
        let test = AlphaTest {
            texture: Some(texture),
            constant: 1.0,
            cutoff: 0.5,
        };
        // A large UV magnitude: margins wide enough that values fall inside them.
        let baker = TriangleBaker::new(test, 3000.0);
        let grid = baker.grid_view().unwrap();
        // The clip, always: what `mixed_square` did before the proofs.
        let by_clip = |q: &[DVec2; 3], i: i64, j: i64| {
            let part = Polygon::triangle(q).clip_to_square(i as f64, j as f64);
            (!part.is_empty()).then(|| {
                let patch = baker.square_patch(&texture, i, j);
                baker.patch_verdict(&patch, part.points())
            })
        };
        let mut rng = SmallRng::seed_from_u64(21);
        let hairs = [0.0, 1e-12, -1e-12, 1e-6, -1e-6];
        let (mut straddling, mut proven) = (0, [0u32; 3]);
        for _ in 0..200_000 {
            let (i, j) = (rng.random_range(2..14i64), rng.random_range(0..16i64));
            if grid.class(i, j) != SquareClass::Mixed {
                continue;
            }
            let mut coordinate = |base: i64| {
                let x = base as f64 + rng.random_range(-0.4..1.4);
                if rng.random_range(0..3) == 0 {
                    x.round() + hairs[rng.random_range(0..hairs.len())]
                } else {
                    x
                }
            };
            let q = [0, 1, 2].map(|_| DVec2::new(coordinate(i), coordinate(j)));
            let (x, y) = (i as f64, j as f64);
            let inside = q.map(|p| point_inside_square(p, x, y));
            let expected = by_clip(&q, i, j);
            assert_eq!(
                baker.mixed_square(&q, i, j),
                expected,
                "{q:?} in ({i}, {j})"
            );
            if inside.contains(&true) && inside.contains(&false) {
                straddling += 1;
                let patch = baker.square_patch(&texture, i, j);
                if let Some(v) = baker.straddle_verdict(&patch, &q, inside, (x, y)) {
                    assert_eq!(Some(v), expected, "{q:?} in ({i}, {j})");
                    proven[v as usize] += 1;
                }
            }
        }
        assert!(straddling > 10_000, "{straddling} straddling triangles");
        assert!(
            proven.iter().all(|&p| p > 300),
            "proven {proven:?} of {straddling}"
        );
    }

    /// The coarse levels' pass bits live in the shared cache: the first coarse bake builds
    /// them there (or `prepare_pass_bits` before it), a second baker over the cache at another
    /// level reads the same ones (no second build), no square grid is built for either, and
    /// the states equal those of a baker with a cache of its own.
    #[test]
    fn the_pass_bits_are_built_once_per_cache() {
        use crate::micromap::alpha::Wrap;
        let n = 256;
        let codes = wavy_edge(n, 6.0, 9.0, 40.0);
        let texels = Texels::Unorm8 {
            codes: &codes,
            values: &crate::micromap::alpha::UNORM8_VALUES,
        };
        let test = square_test(
            n,
            texels,
            (Wrap::ClampToEdge, Wrap::ClampToEdge),
            Filter::Bilinear,
        );
        let uvs = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let (l2, l3) = (Level::new(2).unwrap(), Level::new(3).unwrap());
        let cache = GridCache::new();
        let first = TriangleBaker::with_grid_cache(test, 1.0, &cache);
        assert!(!first.needs_grid(uvs, l2) && !first.needs_grid(uvs, l3));
        assert!(cache.bits.get().is_none(), "nothing is built before a bake");
        assert!(
            first.needs_pass_bits(uvs, l3) && !first.needs_pass_bits(uvs, Level::new(6).unwrap())
        );
        let states = first.bake(uvs, l3, Format::FourState, Mode::Exact);
        let built: *const PassBits = cache.bits.get().expect("the first coarse bake builds them");
        let second = TriangleBaker::with_grid_cache(test, 1.0, &cache);
        let coarser = second.bake(uvs, l2, Format::TwoState, Mode::Exact);
        assert_eq!(cache.bits.get().map(|b| b as *const PassBits), Some(built));
        assert!(!cache.is_built(), "no square grid at coarse levels");
        let own = TriangleBaker::new(test, 1.0);
        assert_eq!(own.bake(uvs, l3, Format::FourState, Mode::Exact), states);
        assert_eq!(own.bake(uvs, l2, Format::TwoState, Mode::Exact), coarser);
        // `prepare_pass_bits` builds them ahead of any bake, in the cache.
        let early = GridCache::new();
        TriangleBaker::with_grid_cache(test, 1.0, &early).prepare_pass_bits();
        assert!(early.bits.get().is_some() && !early.is_built());
        // The wavy edge crosses the triangle: both sides and mixed ones are there to compare.
        assert!(
            states.contains(&OpacityState::Opaque) && states.contains(&OpacityState::Transparent)
        );
    }

    #[test]
    fn a_deep_bake_split_over_threads_equals_one_walk_from_the_root() {
        use crate::micromap::alpha::Wrap;
        // A soft disc of alpha over 32² texels, on a triangle spanning 1.5 repeats.
        let n = 32u32;
        let texels: Vec<f32> = (0..n * n)
            .map(|i| {
                let (x, y) = ((i % n) as f32 - 15.5, (i / n) as f32 - 15.5);
                (1.0 - (x * x + y * y).sqrt() / 16.0).clamp(0.0, 1.0)
            })
            .collect();
        for (filter, format) in [
            (Filter::Bilinear, Format::FourState),
            (Filter::Nearest, Format::TwoState),
        ] {
            let test = square_test(
                n,
                Texels::F32(&texels),
                (Wrap::Repeat, Wrap::MirroredRepeat),
                filter,
            );
            let uvs = [[0.1, -0.2], [1.6, 0.05], [0.3, 1.3]];
            let baker = TriangleBaker::new(test, 1.6);
            let level = Level::new(PARALLEL_MIN_LEVEL).unwrap();
            let split = baker.bake(uvs, level, format, Mode::Exact);
            let grid = baker.grid_view().unwrap();
            let p = uvs.map(|uv| baker.texel_space(uv));
            let mut whole = vec![OpacityState::Transparent; split.len()];
            let bound = leaf_work_bound(level);
            baker.walk(
                Classifier::Grid(&grid, bound),
                &p,
                &uvs,
                level,
                format,
                (0, 0),
                &mut whole,
            );
            assert_eq!(split, whole, "{filter:?} {format:?}");
            // Not a trivial map: both sides, and (4-state) unknown micro-triangles at the edge.
            assert!(whole.contains(&OpacityState::Opaque));
            assert!(whole.contains(&OpacityState::Transparent));
            assert!(format == Format::TwoState || whole.iter().any(|s| !s.is_known()));
        }
    }

    #[test]
    fn the_largest_square_in_a_right_isosceles_triangle_has_half_its_leg() {
        let l = 10.0;
        for q in [
            [DVec2::ZERO, DVec2::new(l, 0.0), DVec2::new(0.0, l)],
            [DVec2::ZERO, DVec2::new(0.0, l), DVec2::new(l, 0.0)],
            [DVec2::new(l, l), DVec2::new(0.0, l), DVec2::new(l, 0.0)],
        ] {
            assert!(rectangle_inside(&q, 4.99, 4.99, 0.0).is_some(), "{q:?}");
            assert!(rectangle_inside(&q, 5.01, 5.01, 0.0).is_none(), "{q:?}");
            // A margin of 0.1 costs 0.1·perimeter / (2·leg) of the side.
            let side = 5.0 - 0.1 * (2.0 + 2f64.sqrt()) * l / (2.0 * l);
            assert!(rectangle_inside(&q, side - 0.01, side - 0.01, 0.1).is_some());
            assert!(rectangle_inside(&q, side + 0.01, side + 0.01, 0.1).is_none());
        }
    }

    #[test]
    fn a_rectangle_fits_exactly_when_the_area_rule_says_so_and_then_lies_inside() {
        let mut rng = SmallRng::seed_from_u64(14);
        let (mut fits, mut not) = (0, 0);
        for _ in 0..20_000 {
            let mut p = || DVec2::new(rng.random_range(-50.0..50.0), rng.random_range(-50.0..50.0));
            let q = [p(), p(), p()];
            let (w, h) = (rng.random_range(0.0..30.0), rng.random_range(0.0..30.0));
            let margin = rng.random_range(0.0..2.0);
            let (lo, hi) = bounds(&q);
            let twice_area = (q[1] - q[0]).perp_dot(q[2] - q[0]).abs();
            let perimeter =
                (q[1] - q[0]).length() + (q[2] - q[1]).length() + (q[0] - q[2]).length();
            let slack = twice_area - margin * perimeter - (w * (hi.y - lo.y) + h * (hi.x - lo.x));
            match rectangle_inside(&q, w, h, margin) {
                Some(c) => {
                    fits += 1;
                    let tolerance = 1e-3 * margin * perimeter + 1e-6;
                    assert!(slack > -tolerance, "{q:?} {w} {h} {margin}: slack {slack}");
                    for corner in [
                        c,
                        c + DVec2::new(w, 0.0),
                        c + DVec2::new(0.0, h),
                        c + DVec2::new(w, h),
                    ] {
                        assert!(
                            depth(&q, corner) >= 0.999 * margin - 1e-6,
                            "{q:?} {w} {h} {margin}"
                        );
                    }
                }
                None => {
                    not += 1;
                    assert!(slack < 1e-6, "{q:?} {w} {h} {margin}: slack {slack}");
                }
            }
        }
        assert!(fits > 100 && not > 100, "{fits} {not}");
    }
}
