//! Baking a whole scene: the micromap stages run over every masked triangle, in parallel
//! (rayon), with progress reported as triangles finish.
//!
//! Before any classification, the bake's cost is estimated (the sum of
//! [`TriangleBaker::work_estimate`] over the distinct bake inputs, in units of one texel
//! square visited; an upper bound, real bakes run at a few 10⁸ units per second per core)
//! and checked against
//! [`BakeSettings::max_work`]: a bake past it is refused with [`BakeError::TooMuchWork`],
//! which names its costliest triangle and that triangle's UV span, instead of running for
//! minutes.

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use super::{AlphaMode, AlphaSource, Scene};
use crate::micromap::alpha::AlphaTest;
use crate::micromap::bake::{GridCache, LevelChoice, Mode, TRIANGLES_PER_TASK, TriangleBaker};
use crate::micromap::index::Level;
use crate::micromap::micromaps::{Micromaps, MicromapsBuilder};
use crate::micromap::raw::RawMicromap;
use crate::micromap::state::Format;

/// The default [`BakeSettings::max_work`]: 2³⁶ units (about 6.9·10¹⁰). Estimates are upper
/// bounds; real bakes run at a few 10⁸ units per second per core, so this refuses what
/// would take minutes (or, far more often, would not fit in memory: level 12 on thousands of
/// distinct triangles), and lets the shared scenes through at every level up to 10 and the
/// built-in scene at every level.
pub const DEFAULT_MAX_WORK: u64 = 1 << 36;

/// What to bake.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct BakeSettings {
    /// Subdivision level per triangle.
    pub level: LevelChoice,
    /// 2-state or 4-state.
    pub format: Format,
    /// Exact or sampled classification.
    pub mode: Mode,
    /// The most estimated work a bake may take (units of [`TriangleBaker::work_estimate`]);
    /// past it the bake is refused before it starts.
    pub max_work: u64,
}

impl Default for BakeSettings {
    fn default() -> BakeSettings {
        BakeSettings {
            level: LevelChoice::default(),
            format: Format::FourState,
            mode: Mode::Exact,
            max_work: DEFAULT_MAX_WORK,
        }
    }
}

/// Why a bake was refused.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// A material's alpha texture is too large to prepare for an exact bake.
    #[error(
        "the alpha texture of material '{material}' cannot be prepared for an exact bake: {grid} \
         (a smaller texture, --max-image-texels, or --mode sampled)"
    )]
    GridTooLarge {
        /// The material's name.
        material: String,
        /// The grid asked for.
        grid: crate::micromap::bake::grid::GridTooLarge,
    },
    /// The estimated work is past [`BakeSettings::max_work`].
    #[error(
        "the bake of {inputs} distinct triangles is estimated at {total} units of work, past \
         the limit of {limit} \
         (raise it with --max-bake-work); the costliest input is triangle {triangle} \
         (material '{material}'), whose UVs span {span_u} × {span_v} texture repeats, \
         at level {level}: {work} units"
    )]
    TooMuchWork {
        /// Distinct bake inputs (triangles with their own material, level and UVs).
        inputs: usize,
        /// Estimated work of the whole bake.
        total: u64,
        /// The limit it is past.
        limit: u64,
        /// Index into [`Scene::triangles`] of the costliest distinct input.
        triangle: u32,
        /// Its material's name.
        material: String,
        /// Its UV extent along u, in texture repeats.
        span_u: f32,
        /// Its UV extent along v, in texture repeats.
        span_v: f32,
        /// Its level.
        level: u32,
        /// Its estimated work.
        work: u64,
    },
}

/// A finished bake.
#[derive(Clone, Debug)]
pub struct Bake {
    /// Distinguishes bakes for caches: a process-wide counter ([`next_bake_id`]), never
    /// reused, so a cache keyed on it cannot mistake a new bake for an old one (an `Arc`'s
    /// address can be reused once the old bake is dropped).
    pub id: u64,
    /// The settings it was made with.
    pub settings: BakeSettings,
    /// The micromaps, one entry per masked triangle.
    pub micromaps: Micromaps,
    /// The 4-state coverage maps of the `BLEND` triangles, one entry per blended triangle
    /// (empty when the scene blends nothing; [`super::blend_bake`]).
    pub blend_micromaps: Micromaps,
    /// Wall time of the blend maps' bake (within `seconds`), seconds.
    pub blend_seconds: f64,
    /// Wall time of the whole bake (preparation + classification, all cores), seconds.
    pub seconds: f64,
    /// Wall time of the per-material preparation (premultiplied texels, square grids), seconds.
    pub prepare_seconds: f64,
    /// Wall time of the per-triangle classification and packing, seconds.
    pub classify_seconds: f64,
    /// Micro-triangles classified (sum of `4^level` over the distinct bake inputs: triangles
    /// with identical material, level and UVs are classified once).
    pub micro_triangles: u64,
    /// Distinct bake inputs classified.
    pub distinct_inputs: usize,
    /// The estimated work that was checked against [`BakeSettings::max_work`] (units of
    /// [`TriangleBaker::work_estimate`]).
    pub estimated_work: u64,
    /// Whether the micromaps were baked or read from the scene file.
    pub source: MicromapsSource,
}

/// A fresh [`Bake::id`].
pub fn next_bake_id() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// Where a [`Bake`]'s micromaps came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MicromapsSource {
    /// Baked from the scene's alpha textures ([`bake_scene`]).
    Bake,
    /// Read from the scene file's `EXT_mesh_opacity_micromap` ([`Scene::file_micromaps`]).
    File,
}

impl MicromapsSource {
    /// `"bake"` or `"file"`, as `stats --json` writes it.
    pub fn name(self) -> &'static str {
        match self {
            MicromapsSource::Bake => "bake",
            MicromapsSource::File => "file",
        }
    }
}

/// The scene's micromaps in `settings.format`: the file's own when it carries them
/// ([`Scene::file_micromaps`]; the level settings then do not apply, and a format other than
/// the file's is converted: 2-state widened losslessly, 4-state narrowed to each state's lean,
/// as forcing 2-state does), else a bake ([`bake_scene`]). Every command and the app get their
/// micromaps through here; load with
/// [`LoadLimits::ignore_micromaps`](super::load::LoadLimits::ignore_micromaps) (`--rebake`) to
/// bake a file that carries maps.
pub fn micromaps_for(
    scene: &Scene,
    settings: &BakeSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Bake, BakeError> {
    match &scene.file_micromaps {
        Some(file) => with_blend(scene, settings, from_file(file, settings)),
        None => bake_scene(scene, settings, progress),
    }
}

/// [`micromaps_for`] with a kept preparation ([`bake_prepared`]).
pub fn micromaps_for_prepared(
    scene: &Scene,
    prepared: &PreparedScene,
    settings: &BakeSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Bake, BakeError> {
    match &scene.file_micromaps {
        Some(file) => with_blend(scene, settings, from_file(file, settings)),
        None => bake_prepared(scene, prepared, settings, progress),
    }
}

/// `bake` with the scene's blend maps baked in ([`super::blend_bake::bake_blend`]).
fn with_blend(scene: &Scene, settings: &BakeSettings, mut bake: Bake) -> Result<Bake, BakeError> {
    let start = Instant::now();
    bake.blend_micromaps = super::blend_bake::bake_blend(scene, settings)?;
    bake.blend_seconds = start.elapsed().as_secs_f64();
    bake.seconds += bake.blend_seconds;
    Ok(bake)
}

/// A [`Bake`] of the file's maps in `settings.format`.
fn from_file(file: &super::FileMicromaps, settings: &BakeSettings) -> Bake {
    let start = Instant::now();
    let maps = &file.micromaps;
    let micromaps = if maps.format().is_none_or(|f| f == settings.format) {
        maps.clone()
    } else {
        // Converting can make maps uniform or equal: intern them again, in entry order.
        let mut builder = MicromapsBuilder::new();
        let mut converted = vec![None; maps.maps.len()];
        for e in &maps.entries {
            let index = match e.index {
                crate::micromap::micromaps::OmmIndex::Map(m) => *converted[m as usize]
                    .get_or_insert_with(|| {
                        builder.intern(&maps.maps[m as usize].converted(settings.format))
                    }),
                special => special,
            };
            builder.push(e.triangle, e.level, index);
        }
        builder.finish()
    };
    let level = match file.levels.as_slice() {
        [one] => Level::new(*one).map_or(settings.level, LevelChoice::Fixed),
        _ => settings.level,
    };
    Bake {
        id: next_bake_id(),
        settings: BakeSettings {
            level,
            mode: Mode::Exact,
            ..*settings
        },
        micromaps,
        seconds: start.elapsed().as_secs_f64(),
        prepare_seconds: 0.0,
        classify_seconds: 0.0,
        micro_triangles: 0,
        distinct_inputs: 0,
        estimated_work: 0,
        source: MicromapsSource::File,
        blend_micromaps: Micromaps::default(),
        blend_seconds: 0.0,
    }
}

/// Per-material preparation: its alpha texels and the baker over them.
#[derive(Debug)]
struct MaterialBake {
    source: Option<AlphaSource>,
    cutoff: f32,
    constant: f32,
    uv_magnitude: f32,
}

impl MaterialBake {
    fn test(&self) -> AlphaTest<'_> {
        match &self.source {
            Some(s) => s.test(self.cutoff),
            None => AlphaTest {
                texture: None,
                constant: self.constant,
                cutoff: self.cutoff,
            },
        }
    }
}

/// What a scene's bakes share: per MASK material its premultiplied alpha texels and the square
/// grid of its texture ([`GridCache`], built by the first exact bake that needs it). Made once
/// per scene and kept, it makes every later bake (another level, format or mode) skip the
/// preparation: the app keeps one beside its scene. Built from a scene, it must only bake that
/// scene. Cost: O(texels of the MASK materials) to make; each grid O(its texture's period).
#[derive(Debug)]
pub struct PreparedScene {
    materials: Vec<Option<MaterialBake>>,
    grids: Vec<GridCache>,
}

impl PreparedScene {
    /// The premultiplied texels of every MASK material of `scene`, and an empty grid cache for
    /// each.
    pub fn new(scene: &Scene) -> PreparedScene {
        // Per material, the largest UV magnitude among its masked triangles (it sets the
        // position margin of the classification).
        let mut uv_magnitude = vec![0f32; scene.materials.len()];
        for tri in &scene.triangles {
            let m = tri.material as usize;
            if !matches!(scene.materials[m].alpha_mode, AlphaMode::Mask { .. }) {
                continue;
            }
            for uv in tri.uvs {
                uv_magnitude[m] = uv_magnitude[m].max(uv.x.abs()).max(uv.y.abs());
            }
        }
        let materials = scene
            .materials
            .par_iter()
            .enumerate()
            .map(|(m, mat)| match mat.alpha_mode {
                AlphaMode::Mask { cutoff } => Some(MaterialBake {
                    source: scene.alpha_source(m),
                    cutoff,
                    constant: mat.base_color_factor[3],
                    uv_magnitude: uv_magnitude[m],
                }),
                _ => None,
            })
            .collect();
        let grids = scene.materials.iter().map(|_| GridCache::new()).collect();
        PreparedScene { materials, grids }
    }

    /// How many square grids have been built so far (at most one per MASK material, however
    /// many bakes ran).
    pub fn grids_built(&self) -> usize {
        self.grids.iter().filter(|g| g.is_built()).count()
    }
}

/// Bakes every masked triangle of `scene`. `progress(done, total)` is called from worker
/// threads as triangles finish (often; keep it cheap). Prepares the materials first
/// ([`PreparedScene`]); [`bake_prepared`] reuses a preparation instead.
///
/// # Errors
///
/// [`BakeError::TooMuchWork`] when the estimated work is past `settings.max_work` (checked
/// before any classification).
pub fn bake_scene(
    scene: &Scene,
    settings: &BakeSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Bake, BakeError> {
    let start = Instant::now();
    let prepared = PreparedScene::new(scene);
    bake_from(scene, &prepared, settings, progress, start)
}

/// [`bake_scene`] with the preparation `prepared` (made from `scene`), which keeps what this
/// bake prepares for the next one. `Bake::prepare_seconds` is then the time spent preparing in
/// this bake: none once every grid it needs is built.
pub fn bake_prepared(
    scene: &Scene,
    prepared: &PreparedScene,
    settings: &BakeSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Bake, BakeError> {
    bake_from(scene, prepared, settings, progress, Instant::now())
}

/// The bake, its preparation timed from `start`.
fn bake_from(
    scene: &Scene,
    prepared: &PreparedScene,
    settings: &BakeSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
    start: Instant,
) -> Result<Bake, BakeError> {
    let masked = scene.masked_triangles();
    let bakers = prepared_bakers(scene, prepared, settings)?;
    let prepare_seconds = start.elapsed().as_secs_f64();
    let classify_start = Instant::now();

    // Stage 1, choose levels, and find the triangles whose bake inputs are identical
    // (same material, level and UV corners, bit for bit): foliage cards that share a texture
    // region are baked once. Reuse of identical *outputs* is found again by the builder.
    let (jobs, job_of_triangle) = distinct_jobs(scene, &masked, settings, |m| {
        bakers[m as usize]
            .as_ref()
            .map(|b| b.test().texture.map(|t| (t.width, t.height)))
    });
    let estimated_work = check_work(scene, settings, &bakers, &jobs)?;

    // Stage 2, classify each distinct input, in parallel.
    let done = AtomicUsize::new(0);
    let total = jobs.len();
    let baked: Vec<RawMicromap> = jobs
        .par_iter()
        .with_max_len(TRIANGLES_PER_TASK)
        .map(|&(t, level)| {
            let tri = &scene.triangles[t as usize];
            let uvs = tri.uvs.map(|p| [p.x, p.y]);
            let states = match bakers[tri.material as usize].as_ref() {
                Some(baker) => baker.bake(uvs, level, settings.format, settings.mode),
                None => Vec::new(),
            };
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(n, total);
            // Cannot fail: the baker returns 4^level states that the format holds.
            RawMicromap::from_states(&states, level, settings.format)
                .unwrap_or_else(|_| RawMicromap::zeroed(level, settings.format))
        })
        .collect();
    let classify_seconds = classify_start.elapsed().as_secs_f64();
    let micro_triangles = jobs
        .iter()
        .map(|(_, l)| l.micro_triangle_count() as u64)
        .sum();

    // Stage 3, deduplicate outputs and make special indices, in triangle order.
    let mut builder = MicromapsBuilder::new();
    for (&t, job) in masked.iter().zip(job_of_triangle) {
        if let Some(job) = job {
            builder.add(t, jobs[job].1, &baked[job]);
        }
    }
    let bake = Bake {
        id: next_bake_id(),
        settings: *settings,
        micromaps: builder.finish(),
        seconds: start.elapsed().as_secs_f64(),
        prepare_seconds,
        classify_seconds,
        micro_triangles,
        distinct_inputs: jobs.len(),
        estimated_work,
        source: MicromapsSource::Bake,
        blend_micromaps: Micromaps::default(),
        blend_seconds: 0.0,
    };
    with_blend(scene, settings, bake)
}

/// One baker per material of `prepared` (`None` for those that are not MASK), each with its
/// square grid built now for an exact bake (in parallel, one per material).
pub(crate) fn prepared_bakers<'p>(
    scene: &Scene,
    prepared: &'p PreparedScene,
    settings: &BakeSettings,
) -> Result<Vec<Option<TriangleBaker<'p>>>, BakeError> {
    let bakers: Vec<Option<TriangleBaker<'_>>> = prepared
        .materials
        .iter()
        .zip(&prepared.grids)
        .map(|(m, grid)| {
            m.as_ref()
                .map(|m| TriangleBaker::with_grid_cache(m.test(), m.uv_magnitude, grid))
        })
        .collect();
    if settings.mode == Mode::Exact {
        // The grids not yet built, in parallel (one per material).
        let errors: Vec<Option<usize>> = bakers
            .par_iter()
            .enumerate()
            .map(
                |(m, baker)| match baker.as_ref().map(TriangleBaker::prepare) {
                    Some(Err(_)) => Some(m),
                    _ => None,
                },
            )
            .collect();
        if let Some(m) = errors.into_iter().flatten().next()
            && let Some(Err(grid)) = bakers[m].as_ref().map(TriangleBaker::prepare)
        {
            return Err(BakeError::GridTooLarge {
                material: scene.materials[m].name.clone(),
                grid,
            });
        }
    }
    Ok(bakers)
}

/// The distinct bake inputs among `triangles`, and each triangle's: triangles with the same
/// material, level and UV corners (bit for bit) share one job `(first triangle, level)`.
/// `texture_of(material)` is `None` for a material that is not baked (its triangles get no
/// job), `Some(None)` for one without a texture (level 0: one state everywhere is exact), and
/// `Some(Some((width, height)))` otherwise (the level from `settings.level`).
pub(crate) fn distinct_jobs(
    scene: &Scene,
    triangles: &[u32],
    settings: &BakeSettings,
    texture_of: impl Fn(u32) -> Option<Option<(u32, u32)>>,
) -> (Vec<(u32, Level)>, Vec<Option<usize>>) {
    let mut jobs: Vec<(u32, Level)> = Vec::new();
    let mut job_of_input: HashMap<(u32, u32, [[u32; 2]; 3]), usize> = HashMap::new();
    let mut job_of_triangle = Vec::with_capacity(triangles.len());
    for &t in triangles {
        let tri = &scene.triangles[t as usize];
        let Some(texture) = texture_of(tri.material) else {
            job_of_triangle.push(None);
            continue;
        };
        let uvs = tri.uvs.map(|p| [p.x, p.y]);
        let level = match texture {
            Some((w, h)) => settings.level.level_for(uvs, w, h),
            None => Level::new(0).unwrap_or(Level::MAX),
        };
        let key = (tri.material, level.get(), uvs.map(|p| p.map(f32::to_bits)));
        let job = *job_of_input.entry(key).or_insert_with(|| {
            jobs.push((t, level));
            jobs.len() - 1
        });
        job_of_triangle.push(Some(job));
    }
    (jobs, job_of_triangle)
}

/// Sums the work estimates of the distinct inputs `jobs` (triangle, level) and refuses the
/// bake when the sum is past the limit, naming the costliest one; returns the sum.
pub(crate) fn check_work(
    scene: &Scene,
    settings: &BakeSettings,
    bakers: &[Option<TriangleBaker<'_>>],
    jobs: &[(u32, Level)],
) -> Result<u64, BakeError> {
    let estimate = |&(t, level): &(u32, Level)| {
        let tri = &scene.triangles[t as usize];
        let uvs = tri.uvs.map(|p| [p.x, p.y]);
        match bakers[tri.material as usize].as_ref() {
            Some(baker) => baker.work_estimate(uvs, level, settings.mode),
            None => 0,
        }
    };
    check_work_by(scene, settings, jobs, estimate)
}

/// [`check_work`] with each job's estimate from `estimate`.
pub(crate) fn check_work_by(
    scene: &Scene,
    settings: &BakeSettings,
    jobs: &[(u32, Level)],
    estimate: impl Fn(&(u32, Level)) -> u64 + Sync + Send,
) -> Result<u64, BakeError> {
    let works: Vec<u64> = jobs.par_iter().map(&estimate).collect();
    let total = works.iter().fold(0u64, |a, &w| a.saturating_add(w));
    if total <= settings.max_work {
        return Ok(total);
    }
    let Some((k, &work)) = works.iter().enumerate().max_by_key(|&(_, w)| *w) else {
        return Ok(total);
    };
    let (t, level) = jobs[k];
    let tri = &scene.triangles[t as usize];
    let span = |f: fn(&glam::Vec2) -> f32| {
        let v = tri.uvs.map(|p| f(&p));
        v.iter().copied().fold(f32::NEG_INFINITY, f32::max)
            - v.iter().copied().fold(f32::INFINITY, f32::min)
    };
    Err(BakeError::TooMuchWork {
        inputs: jobs.len(),
        total,
        limit: settings.max_work,
        triangle: t,
        material: scene.materials[tri.material as usize].name.clone(),
        span_u: span(|p| p.x),
        span_v: span(|p| p.y),
        level: level.get(),
        work,
    })
}
