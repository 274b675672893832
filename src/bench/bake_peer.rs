//! `ommscope bench bake --peer meshopt`: our exact baker against meshoptimizer's opacity-map
//! rasterizer (`meshopt_opacityMapRasterize`, through the `meshopt` crate), on the same
//! triangles over the same 8-bit alpha, in one run: times and micro-triangle agreement.
//!
//! ## meshoptimizer's rules, and ours set to match
//!
//! meshoptimizer's sampler (`sampleTexture` in `opacitymap.cpp`) reads **UNORM8** alpha and
//! filters **bilinearly**, texel centres on the integer grid after a −0.5 shift (as ours,
//! `micromap::alpha`), and tests against a **fixed cutoff of 0.5**. A UV outside `[0, 1]` is
//! wrapped to `[0, 1)` by its fractional part (one inside is left alone), and the bilinear
//! footprint is clamped at the texture's last row and column instead of wrapping across. For UVs
//! inside `[0, 1]` that is clamp-to-edge bilinear filtering, at sample positions rounded to the
//! nearest 1/256 texel (16.8 fixed point; the blend is then exact in fixed point). Ours runs with
//! the same: [`Unorm8Alpha::test`] reads texel `b` as `b / 255` (f32), with
//! [`Wrap::ClampToEdge`] on both axes, [`Filter::Bilinear`] and cutoff 0.5. So a case is only
//! compared on triangles whose UVs lie inside `[0, 1]` ([`PeerError::UvOutside`]); outside it
//! meshoptimizer's "fractional part, then clamp" is neither our repeat nor our clamp.
//!
//! ## How each classifies a micro-triangle
//!
//! - **meshoptimizer** samples its 3 corners and its centroid, and `edgeres =
//!   min(7, ⌊0.75 · √(micro-triangle area in texels)⌋)` points evenly along each edge (none
//!   below an area of 16/9 texels). *Known opaque* when corners and centroid are `> 0.5` and
//!   every edge sample `>= 0.5`; *known transparent* when all are `< 0.5`; otherwise unknown,
//!   leaning by its coverage estimator (`0.12·Σcorners + 0.64·centre`, or with edge samples
//!   `0.22·centre + 0.23·Σ(edge fraction opaque) + 0.03·Σcorners`, opaque when `>= 0.5`). A
//!   sampling estimator: where the alpha crosses 0.5 only between its samples it says known.
//! - **ours** (`micromap::bake`, exact mode) is conservative and tight: known only where the
//!   filtered alpha is on one side of the cutoff on the whole micro-triangle (with f32 margins);
//!   unknown ones lean by 4 sample points (the centroids of their level-1 sub-triangles).
//!
//! Both write the Vulkan 4-state values (0 transparent, 1 opaque, 2 unknown-transparent,
//! 3 unknown-opaque) along the same bird curve (`tests/integration/bake_peer.rs` checks the
//! order); meshoptimizer packs them 2 bits each, least significant first ([`unpack_states`]).
//!
//! ## What is timed
//!
//! Per case and level, the best (least total) of a few repetitions (of more while the case has
//! taken under half a second a thread count: [`SHORT_CASE_SECONDS`]), each in a rayon pool of
//! each of the thread counts asked for, one after the other within each repetition (so the
//! rows of one case and level share the machine's state and a ratio between them is fair):
//!
//! - ours, **prepare**: `TriangleBaker::new` over the same bytes meshoptimizer reads (8-bit
//!   codes, `micromap::alpha::Texels::Unorm8`) and, where some triangle's bake needs the
//!   square grid (`TriangleBaker::needs_grid`: not at the coarse levels, which read the
//!   texture's pass bits), `prepare`: the grid's tile ranges and pyramid, one pass over the
//!   texels; at the coarse levels (`needs_pass_bits`), `prepare_pass_bits`: one bit a texel,
//!   one pass over the texels; square classes come later, inside classify, per tile as the
//!   walk needs them;
//!   **classify**: `TriangleBaker::bake` of every triangle (one byte per state, unpacked),
//!   triangles in parallel, and within a triangle at level 9 and deeper;
//! - the peer, **total**: `opacity_map_rasterize` of every triangle into its packed buffer.
//!   It is single-threaded; with more than one thread its per-triangle calls run through the
//!   same pool (so a two-triangle quad uses at most two).
//!
//! Costs: ours follows the length of the alpha boundary (plus the O(texels) preparation, one
//! pass over the bytes);
//! meshoptimizer's is `O(4^level · (1 + edgeres))` samples of 4 texels per triangle, whatever
//! the texture (about 23 ns per micro-triangle at levels 10–12 on one core of the development
//! machine, `docs/bake-peer.md`). Memory: one byte per micro-triangle for our states, a
//! quarter of a byte for the peer's.

use std::collections::HashSet;
use std::time::Instant;

use rayon::prelude::*;

use crate::micromap::alpha::{AlphaTest, AlphaTexture, Filter, Texels, UNORM8_VALUES, Wrap};
use crate::micromap::bake::{Mode, TRIANGLES_PER_TASK, TriangleBaker};
use crate::micromap::index::Level;
use crate::micromap::state::{Format, OpacityState};
use crate::scene::{AlphaMode, Scene};

/// The levels measured when none are given.
pub const DEFAULT_LEVELS: [u32; 5] = [4, 6, 8, 10, 12];

/// The largest texture side meshoptimizer takes (`meshopt_opacityMapRasterize` asserts
/// `1 <= width, height <= 16384`).
pub const MAX_TEXTURE_SIDE: u32 = 16384;

/// The cutoff meshoptimizer tests against; a material with another is left out.
pub const PEER_CUTOFF: f32 = 0.5;

/// A scene case is measured at a level only when its distinct triangles have at most this many
/// micro-triangles there in all (2²⁶, about 67 M: 64 MiB of our states, and some seconds of
/// meshoptimizer per repetition on one core); deeper levels are left out and listed.
pub const SCENE_MICRO_TRIANGLE_LIMIT: u64 = 1 << 26;

/// An alpha texture as meshoptimizer reads it: one UNORM8 value per texel, row-major, row 0
/// (UV `v = 0`) first, tightly packed.
#[derive(Clone, Debug, PartialEq)]
pub struct Unorm8Alpha {
    /// Width in texels, `1..=16384`.
    pub width: u32,
    /// Height in texels, `1..=16384`.
    pub height: u32,
    /// `width · height` bytes.
    pub alpha: Vec<u8>,
}

impl Unorm8Alpha {
    /// Checks the size against meshoptimizer's limits and the byte count.
    pub fn check(&self, case: &str) -> Result<(), PeerError> {
        let side = 1..=MAX_TEXTURE_SIDE;
        if !side.contains(&self.width) || !side.contains(&self.height) {
            return Err(PeerError::TextureSize {
                case: case.to_owned(),
                width: self.width,
                height: self.height,
            });
        }
        let want = self.width as u64 * self.height as u64;
        if self.alpha.len() as u64 != want {
            return Err(PeerError::TexelCount {
                case: case.to_owned(),
                texels: self.alpha.len(),
                width: self.width,
                height: self.height,
            });
        }
        Ok(())
    }

    /// Our alpha test with meshoptimizer's rules, over the same bytes (byte `b` reads as
    /// `b / 255` in f32, [`UNORM8_VALUES`], as meshoptimizer weighs it): clamp-to-edge
    /// bilinear, cutoff 0.5.
    pub fn test(&self) -> AlphaTest<'_> {
        AlphaTest {
            texture: Some(AlphaTexture {
                width: self.width,
                height: self.height,
                texels: Texels::Unorm8 {
                    codes: &self.alpha,
                    values: &UNORM8_VALUES,
                },
                wrap_s: Wrap::ClampToEdge,
                wrap_t: Wrap::ClampToEdge,
                filter: Filter::Bilinear,
            }),
            constant: 1.0,
            cutoff: PEER_CUTOFF,
        }
    }

    /// The texture as meshoptimizer takes it.
    pub fn peer_texture(&self) -> meshopt::AlphaTexture<'_> {
        meshopt::AlphaTexture {
            data: &self.alpha,
            stride: 1,
            pitch: self.width as usize,
            width: self.width,
            height: self.height,
        }
    }
}

/// One measured input: triangles over one texture, at some levels.
#[derive(Clone, Debug)]
pub struct PeerCase {
    /// Its name in the table.
    pub name: String,
    /// The alpha texture.
    pub texture: Unorm8Alpha,
    /// Corner UVs of each triangle (corner 0 at barycentric `(0, 0)`, 1 at `(1, 0)`, 2 at
    /// `(0, 1)`, for both bakers), every one inside `[0, 1]`.
    pub triangles: Vec<[[f32; 2]; 3]>,
    /// The levels to measure.
    pub levels: Vec<Level>,
}

impl PeerCase {
    /// Checks the texture and that every UV is finite and inside `[0, 1]`.
    pub fn check(&self) -> Result<(), PeerError> {
        self.texture.check(&self.name)?;
        for (t, uvs) in self.triangles.iter().enumerate() {
            if !uvs_inside_unit_square(uvs) {
                return Err(PeerError::UvOutside {
                    case: self.name.clone(),
                    triangle: t,
                    uvs: *uvs,
                });
            }
        }
        Ok(())
    }

    /// The largest UV magnitude (it sets our position margin).
    pub fn uv_magnitude(&self) -> f32 {
        self.triangles
            .iter()
            .flatten()
            .flatten()
            .fold(0f32, |m, &x| m.max(x.abs()))
    }
}

/// Whether every corner UV is finite and inside `[0, 1]` (then so is every point of the
/// triangle, and meshoptimizer's sampler is clamp-to-edge on it).
pub fn uvs_inside_unit_square(uvs: &[[f32; 2]; 3]) -> bool {
    uvs.iter().flatten().all(|x| (0.0..=1.0).contains(x))
}

/// Something a scene case leaves out, and why.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LeftOut {
    /// The material (or case and level) concerned.
    pub what: String,
    /// Masked triangles it concerns (all of them, or the distinct ones for a level).
    pub triangles: usize,
    /// Why.
    pub reason: String,
}

/// Why a peer comparison could not run.
#[derive(Debug, thiserror::Error)]
pub enum PeerError {
    /// The texture is empty or larger than meshoptimizer takes.
    #[error(
        "case '{case}': the alpha texture is {width}×{height} texels; meshoptimizer takes 1 to \
         16384 on each side"
    )]
    TextureSize {
        /// The case.
        case: String,
        /// Its width.
        width: u32,
        /// Its height.
        height: u32,
    },
    /// The byte count is not `width · height`.
    #[error("case '{case}': {texels} alpha bytes for a {width}×{height} texture")]
    TexelCount {
        /// The case.
        case: String,
        /// Bytes given.
        texels: usize,
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// A UV is not finite or lies outside `[0, 1]`, where meshoptimizer's sampler is not
    /// clamp-to-edge (it wraps by the fractional part).
    #[error(
        "case '{case}': triangle {triangle} has UVs {uvs:?}, not all inside [0, 1], where \
         meshoptimizer's sampler is not clamp-to-edge"
    )]
    UvOutside {
        /// The case.
        case: String,
        /// The triangle's index in the case.
        triangle: usize,
        /// Its UVs.
        uvs: [[f32; 2]; 3],
    },
    /// Our square grid could not be allocated.
    #[error("case '{case}': our baker cannot prepare the texture: {grid}")]
    Grid {
        /// The case.
        case: String,
        /// The grid asked for.
        grid: crate::micromap::bake::grid::GridTooLarge,
    },
    /// The thread pool could not be built.
    #[error("a pool of {threads} threads could not be started: {message}")]
    Pool {
        /// Threads asked for.
        threads: usize,
        /// The pool builder's error.
        message: String,
    },
}

pub use crate::scene::stats::StateCounts;

/// A micro-triangle's class for the agreement: known opaque, known transparent, or unknown
/// (either lean: the leans come from different estimators and are not compared).
pub fn class(s: OpacityState) -> Option<OpacityState> {
    s.is_known().then_some(s)
}

/// One measured case and level. Times are milliseconds of wall time.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PeerRow {
    /// The case.
    pub case: String,
    /// The subdivision level.
    pub level: u32,
    /// Threads in the pool.
    pub threads: usize,
    /// Ours: texels to f32, `TriangleBaker::new` and `prepare`.
    pub ours_prepare_ms: f64,
    /// Ours: every triangle's `bake`.
    pub ours_classify_ms: f64,
    /// Ours: prepare + classify (of the best repetition).
    pub ours_total_ms: f64,
    /// meshoptimizer: every triangle's `opacity_map_rasterize`.
    pub peer_total_ms: f64,
    /// `peer_total_ms / ours_total_ms`: above 1 where ours is faster.
    pub speedup: f64,
    /// Whether every micro-triangle has the same class (known opaque, known transparent,
    /// unknown) in both.
    pub known_states_agree: bool,
    /// Our states.
    pub ours_states: StateCounts,
    /// meshoptimizer's states.
    pub peer_states: StateCounts,
    /// Micro-triangles whose classes differ.
    pub disagreements: u64,
    /// Our total with one thread over our total with `threads` (the same case and level,
    /// measured in the same run): what the threads give. `None` where one thread was not
    /// among those measured.
    pub ours_vs_one_thread: Option<f64>,
    /// The same for meshoptimizer.
    pub peer_vs_one_thread: Option<f64>,
}

/// meshoptimizer's 4-state micromap of the triangle `uvs` over `texture` at `level`, packed
/// as it writes it: 2 bits per micro-triangle, least significant first, `max(1, 4^level / 4)`
/// bytes. UVs should lie inside `[0, 1]` ([`PeerCase::check`]); `texture` must have passed
/// [`Unorm8Alpha::check`] (the sizes meshoptimizer asserts on).
pub fn peer_rasterize(texture: &Unorm8Alpha, uvs: [[f32; 2]; 3], level: Level) -> Vec<u8> {
    let level = level.get() as u8;
    let states = meshopt::OpacityStates::Four;
    let mut out = vec![0u8; meshopt::opacity_map_entry_size(level, states)];
    meshopt::opacity_map_rasterize(&mut out, level, states, &uvs, &texture.peer_texture());
    out
}

/// The `4^level` states of a packed 4-state micromap (2 bits each, least significant first:
/// state `i` is bits `2·(i mod 4) ..` of byte `i / 4`). Missing bytes read as transparent.
pub fn unpack_states(packed: &[u8], level: Level) -> Vec<OpacityState> {
    (0..level.micro_triangle_count() as usize)
        .map(|i| {
            let byte = packed.get(i / 4).copied().unwrap_or(0);
            OpacityState::from_bits((byte >> (2 * (i % 4))) & 3)
                .unwrap_or(OpacityState::Transparent)
        })
        .collect()
}

/// Our 4-state states of `case`'s triangles at `level` with meshoptimizer's rules (exact mode,
/// on the rayon pool it is called in). Its margins are those of
/// `TriangleBaker::new(case.texture.test(), largest |UV|)`.
pub fn ours_bake(case: &PeerCase, level: Level) -> Result<Vec<Vec<OpacityState>>, PeerError> {
    Ok(ours_timed(case, level)?.states)
}

struct OursTimed {
    prepare: f64,
    classify: f64,
    states: Vec<Vec<OpacityState>>,
}

fn ours_timed(case: &PeerCase, level: Level) -> Result<OursTimed, PeerError> {
    let start = Instant::now();
    let baker = TriangleBaker::new(case.texture.test(), case.uv_magnitude());
    // The square grid only where some triangle's bake needs it (coarse levels read the pass
    // bits instead).
    if case
        .triangles
        .iter()
        .any(|&uvs| baker.needs_grid(uvs, level))
    {
        baker.prepare().map_err(|grid| PeerError::Grid {
            case: case.name.clone(),
            grid,
        })?;
    }
    // The pass bits where some triangle's bake reads them (coarse levels).
    if case
        .triangles
        .iter()
        .any(|&uvs| baker.needs_pass_bits(uvs, level))
    {
        baker.prepare_pass_bits();
    }
    let prepare = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let states: Vec<Vec<OpacityState>> = case
        .triangles
        .par_iter()
        .with_max_len(TRIANGLES_PER_TASK)
        .map(|&uvs| baker.bake(uvs, level, Format::FourState, Mode::Exact))
        .collect();
    let classify = start.elapsed().as_secs_f64();
    Ok(OursTimed {
        prepare,
        classify,
        states,
    })
}

/// A case and level is repeated (both bakers, alternately) at least `repetitions` times, and
/// then again while it has taken less than this: the shallow levels take tens of microseconds
/// a run, and the best of many is what stands out of a shared machine's noise.
pub const SHORT_CASE_SECONDS: f64 = 0.5;

/// The most repetitions of one case and level. Level 4 of the quad takes about 0.2 ms a
/// repetition (both bakers), so it stops here, after 0.4 s; level 5 at the half second. With
/// at most 200, one run's best of either baker at level 4 often missed its floor on this
/// project's shared machine by 20 % or more (the preparation read 24–33 µs where the best of
/// 3000 reads 19–21 µs, 2026-12-24), and the ratio of one run swung with it.
pub const MAX_REPETITIONS: usize = 2000;

/// Measures every case at its levels with each of `threads` (ours in a rayon pool of that
/// size, meshoptimizer's per-triangle calls through the same pool: at 1, one after another
/// on its one worker thread, where ours runs too), each
/// the best of at least `repetitions` (at least 1), the thread counts alternating within each
/// repetition, and of more while the case has taken under [`SHORT_CASE_SECONDS`] per thread
/// count (at most [`MAX_REPETITIONS`]). Rows come per case, level and thread count, in that
/// order; `progress` gets a label per case and level.
pub fn run(
    cases: &[PeerCase],
    threads: &[usize],
    repetitions: usize,
    mut progress: impl FnMut(&str),
) -> Result<Vec<PeerRow>, PeerError> {
    let mut counts: Vec<usize> = Vec::new();
    for &t in threads {
        if !counts.contains(&t.max(1)) {
            counts.push(t.max(1));
        }
    }
    if counts.is_empty() {
        counts.push(1);
    }
    let pools = counts
        .iter()
        .map(|&threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| PeerError::Pool {
                    threads,
                    message: e.to_string(),
                })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut rows = Vec::new();
    for case in cases {
        case.check()?;
        for &level in &case.levels {
            progress(&format!(
                "{}, level {level}, {counts:?} thread(s)",
                case.name
            ));
            // Per thread count, the best of ours and of the peer's (seconds, maps).
            type Best = (Option<OursTimed>, Option<(f64, Vec<Vec<u8>>)>);
            let mut best: Vec<Best> = counts.iter().map(|_| (None, None)).collect();
            let started = Instant::now();
            let budget = SHORT_CASE_SECONDS * counts.len() as f64;
            let mut done = 0;
            while done < repetitions.max(1)
                || (started.elapsed().as_secs_f64() < budget && done < MAX_REPETITIONS)
            {
                done += 1;
                for ((&threads, pool), (ours, peer)) in counts.iter().zip(&pools).zip(&mut best) {
                    let o = pool.install(|| ours_timed(case, level))?;
                    if ours
                        .as_ref()
                        .is_none_or(|b| o.prepare + o.classify < b.prepare + b.classify)
                    {
                        *ours = Some(o);
                    }
                    // In the same pool as ours, one thread included: on a shared machine the
                    // caller's thread and the pool's can sit on cores of different speeds for
                    // seconds, and one thread's bakes then differed by up to 1.8× between the
                    // two bakers in one run (level 4 of the quad, 2026-12-24).
                    let (maps, seconds) = pool.install(|| {
                        let start = Instant::now();
                        let maps: Vec<Vec<u8>> = if threads == 1 {
                            case.triangles
                                .iter()
                                .map(|&uvs| peer_rasterize(&case.texture, uvs, level))
                                .collect()
                        } else {
                            case.triangles
                                .par_iter()
                                .with_max_len(TRIANGLES_PER_TASK)
                                .map(|&uvs| peer_rasterize(&case.texture, uvs, level))
                                .collect()
                        };
                        (maps, start.elapsed().as_secs_f64())
                    });
                    if peer.as_ref().is_none_or(|b| seconds < b.0) {
                        *peer = Some((seconds, maps));
                    }
                }
            }
            let first = rows.len();
            for (&threads, (ours, peer)) in counts.iter().zip(best) {
                let (Some(ours), Some((peer_seconds, peer_maps))) = (ours, peer) else {
                    continue;
                };
                rows.push(row(case, level, threads, &ours, peer_seconds, &peer_maps));
            }
            // What the threads give, against one thread of this case and level.
            let one = rows[first..]
                .iter()
                .find(|r| r.threads == 1)
                .map(|r| (r.ours_total_ms, r.peer_total_ms));
            for r in &mut rows[first..] {
                r.ours_vs_one_thread = one.map(|(o, _)| o / r.ours_total_ms.max(1e-9));
                r.peer_vs_one_thread = one.map(|(_, p)| p / r.peer_total_ms.max(1e-9));
            }
        }
    }
    Ok(rows)
}

/// The row of one case, level and thread count: both bakers' best times, states and
/// agreement (the thread ratios are filled in by [`run`]).
fn row(
    case: &PeerCase,
    level: Level,
    threads: usize,
    ours: &OursTimed,
    peer_seconds: f64,
    peer_maps: &[Vec<u8>],
) -> PeerRow {
    let mut ours_states = StateCounts::default();
    let mut peer_states = StateCounts::default();
    let mut disagreements = 0u64;
    for (o, p) in ours.states.iter().zip(peer_maps) {
        for (&a, b) in o.iter().zip(unpack_states(p, level)) {
            ours_states.add(a, 1);
            peer_states.add(b, 1);
            disagreements += (class(a) != class(b)) as u64;
        }
    }
    let ours_total = ours.prepare + ours.classify;
    PeerRow {
        case: case.name.clone(),
        level: level.get(),
        threads,
        ours_prepare_ms: ours.prepare * 1e3,
        ours_classify_ms: ours.classify * 1e3,
        ours_total_ms: ours_total * 1e3,
        peer_total_ms: peer_seconds * 1e3,
        speedup: peer_seconds / ours_total.max(1e-12),
        known_states_agree: disagreements == 0,
        ours_states,
        peer_states,
        disagreements,
        ours_vs_one_thread: None,
        peer_vs_one_thread: None,
    }
}

/// A binary mask (0 or 255) of a centred disc of radius `0.375 · size` (texel centres inside
/// it are opaque).
pub fn circle_mask(size: u32) -> Unorm8Alpha {
    let c = size as f64 / 2.0;
    let r = 0.375 * size as f64;
    mask(size, |x, y| (x - c).hypot(y - c) < r)
}

/// The procedural blobs of [`super::bake::binary_quad`] (its texture when given none), as
/// bytes.
pub fn blob_mask(size: u32) -> Unorm8Alpha {
    let scene = super::bake::binary_quad(size, None);
    let alpha = scene
        .textures
        .first()
        .map(|t| t.rgba8.iter().map(|p| p[3]).collect())
        .unwrap_or_default();
    Unorm8Alpha {
        width: size,
        height: size,
        alpha,
    }
}

/// A `size²` binary mask, opaque where `inside(x, y)` holds at the texel centre
/// `(x + 0.5, y + 0.5)` (texels).
pub fn mask(size: u32, inside: impl Fn(f64, f64) -> bool) -> Unorm8Alpha {
    let alpha = (0..size * size)
        .map(|k| {
            let (x, y) = ((k % size) as f64 + 0.5, (k / size) as f64 + 0.5);
            if inside(x, y) { 255 } else { 0 }
        })
        .collect();
    Unorm8Alpha {
        width: size,
        height: size,
        alpha,
    }
}

/// The corner UVs of [`super::bake::binary_quad`]'s two triangles (the unit square).
pub fn quad_triangles() -> Vec<[[f32; 2]; 3]> {
    super::bake::binary_quad(1, None)
        .triangles
        .iter()
        .map(|t| t.uvs.map(|p| [p.x, p.y]))
        .collect()
}

/// The default cases: the two-triangle quad over a 1024² circle mask and over
/// [`super::bake::binary_quad`]'s 1024² blob mask, at `levels`.
pub fn quad_cases(levels: &[Level]) -> Vec<PeerCase> {
    [
        ("quad 1024² circle", circle_mask(1024)),
        ("quad 1024² blobs", blob_mask(1024)),
    ]
    .into_iter()
    .map(|(name, texture)| PeerCase {
        name: name.to_owned(),
        texture,
        triangles: quad_triangles(),
        levels: levels.to_vec(),
    })
    .collect()
}

/// The cases of `scene` that meshoptimizer's rules cover, one per material, with what was
/// left out and why. A material is covered when it is `MASK` with cutoff 0.5, has a
/// bilinearly filtered base-colour texture of at most 16384² texels; its alpha (the
/// `baseColorFactor` alpha times the texture's, as the scene's alpha test reads it) is rounded
/// to UNORM8 for both bakers (the image's own byte when the factor is 1), and both read it
/// clamp-to-edge whatever the material's wrap (for UVs inside `[0, 1]` a repeating sampler
/// differs from that only within half a texel of the border). Of its masked triangles, those
/// with every UV inside `[0, 1]` are taken, each distinct UV triple (bit for bit) once. A
/// level is measured only while the case's micro-triangles stay within
/// [`SCENE_MICRO_TRIANGLE_LIMIT`].
pub fn scene_cases(scene: &Scene, levels: &[Level]) -> (Vec<PeerCase>, Vec<LeftOut>) {
    let mut cases = Vec::new();
    let mut left_out = Vec::new();
    let masked = scene.masked_triangles();
    for (m, material) in scene.materials.iter().enumerate() {
        let of_material: Vec<u32> = masked
            .iter()
            .copied()
            .filter(|&t| scene.triangles[t as usize].material as usize == m)
            .collect();
        if of_material.is_empty() {
            continue;
        }
        let what = format!("{}: material '{}'", scene.name, material.name);
        let mut leave = |reason: String| {
            left_out.push(LeftOut {
                what: what.clone(),
                triangles: of_material.len(),
                reason,
            })
        };
        let AlphaMode::Mask { cutoff } = material.alpha_mode else {
            continue;
        };
        if cutoff != PEER_CUTOFF {
            leave(format!(
                "alpha cutoff {cutoff}: meshoptimizer's cutoff is fixed at 0.5"
            ));
            continue;
        }
        let (Some(binding), Some(source)) = (material.base_color_texture, scene.alpha_source(m))
        else {
            leave(
                "no base-colour texture: the alpha is the constant factor, nothing to sample"
                    .into(),
            );
            continue;
        };
        if binding.sampler.filter != Filter::Bilinear {
            leave("nearest filtering: meshoptimizer always filters bilinearly".into());
            continue;
        }
        let texture = Unorm8Alpha {
            width: source.width,
            height: source.height,
            alpha: source
                .texels
                .view()
                .iter()
                .map(|a| (a * 255.0).round().clamp(0.0, 255.0) as u8)
                .collect(),
        };
        if let Err(e) = texture.check(&what) {
            leave(e.to_string());
            continue;
        }
        let mut seen = HashSet::new();
        let mut triangles = Vec::new();
        let mut outside = 0usize;
        for &t in &of_material {
            let uvs = scene.triangles[t as usize].uvs.map(|p| [p.x, p.y]);
            if !uvs_inside_unit_square(&uvs) {
                outside += 1;
                continue;
            }
            if seen.insert(uvs.map(|p| p.map(f32::to_bits))) {
                triangles.push(uvs);
            }
        }
        if outside > 0 {
            left_out.push(LeftOut {
                what: what.clone(),
                triangles: outside,
                reason: "UVs not all inside [0, 1]: there meshoptimizer wraps each sample by \
                         its fractional part and clamps the bilinear footprint at the edge, \
                         which is neither our repeat nor our clamp"
                    .into(),
            });
        }
        if triangles.is_empty() {
            continue;
        }
        let n = triangles.len() as u64;
        let mut kept = Vec::new();
        for &level in levels {
            let micro = n.saturating_mul(level.micro_triangle_count() as u64);
            if micro <= SCENE_MICRO_TRIANGLE_LIMIT {
                kept.push(level);
            } else {
                left_out.push(LeftOut {
                    what: format!("{what}, level {level}"),
                    triangles: triangles.len(),
                    reason: format!(
                        "{micro} micro-triangles, past the limit of {SCENE_MICRO_TRIANGLE_LIMIT} \
                         per scene case"
                    ),
                });
            }
        }
        if kept.is_empty() {
            continue;
        }
        cases.push(PeerCase {
            name: format!(
                "{} '{}' ({} distinct)",
                scene.name,
                material.name,
                triangles.len()
            ),
            texture,
            triangles,
            levels: kept,
        });
    }
    (cases, left_out)
}

/// The rows as a Markdown table.
pub fn table(rows: &[PeerRow]) -> String {
    let counts = |c: &StateCounts| {
        format!(
            "{} / {} / {} / {}",
            c.opaque, c.transparent, c.unknown_opaque, c.unknown_transparent
        )
    };
    let mut out = String::from(
        "| case | level | threads | ours prepare ms | ours classify ms | ours total ms | peer total ms | speedup | ours vs 1 thread | peer vs 1 thread | known agree | disagreements | ours O / T / UO / UT | peer O / T / UO / UT |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|\n",
    );
    let ratio = |r: Option<f64>| r.map_or("-".to_string(), |r| format!("{r:.2}"));
    for r in rows {
        out += &format!(
            "| {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {} | {} | {} | {} |\n",
            r.case,
            r.level,
            r.threads,
            r.ours_prepare_ms,
            r.ours_classify_ms,
            r.ours_total_ms,
            r.peer_total_ms,
            r.speedup,
            ratio(r.ours_vs_one_thread),
            ratio(r.peer_vs_one_thread),
            if r.known_states_agree { "yes" } else { "no" },
            r.disagreements,
            counts(&r.ours_states),
            counts(&r.peer_states),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unpacking_reads_two_bits_per_state_least_significant_first() {
        let level = Level::new(1).unwrap();
        // 0b11_10_01_00: states 0, 1, 2, 3.
        assert_eq!(
            unpack_states(&[0b1110_0100], level),
            OpacityState::ALL.to_vec()
        );
        // Level 0: one state in the low bits of one byte.
        assert_eq!(
            unpack_states(&[0b10], Level::new(0).unwrap()),
            vec![OpacityState::UnknownTransparent]
        );
    }

    #[test]
    fn bad_cases_are_refused_with_their_problem_named() {
        let mut case = PeerCase {
            name: "c".into(),
            texture: circle_mask(8),
            triangles: vec![[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]],
            levels: vec![Level::new(2).unwrap()],
        };
        assert!(case.check().is_ok());
        case.triangles.push([[0.0, 0.0], [1.5, 0.0], [0.0, 1.0]]);
        let e = case.check().unwrap_err().to_string();
        assert!(e.contains("triangle 1") && e.contains("[0, 1]"), "{e}");
        case.triangles.pop();
        case.triangles
            .push([[f32::NAN, 0.0], [1.0, 0.0], [0.0, 1.0]]);
        assert!(matches!(case.check(), Err(PeerError::UvOutside { .. })));
        case.triangles.pop();
        case.texture.alpha.pop();
        assert!(matches!(case.check(), Err(PeerError::TexelCount { .. })));
        case.texture = Unorm8Alpha {
            width: 0,
            height: 4,
            alpha: vec![],
        };
        let e = case.check().unwrap_err().to_string();
        assert!(e.contains("0×4") && e.contains("16384"), "{e}");
        // `run` refuses it before meshoptimizer sees it.
        assert!(run(&[case], &[1], 1, |_| {}).is_err());
    }
}
