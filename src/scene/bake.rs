//! Baking a whole scene: the micromap stages run over every masked triangle, in parallel
//! (rayon), with progress reported as triangles finish.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use super::{AlphaMode, AlphaSource, Scene};
use crate::micromap::alpha::AlphaTest;
use crate::micromap::bake::{LevelChoice, Mode, TriangleBaker};
use crate::micromap::index::Level;
use crate::micromap::micromaps::{Micromaps, MicromapsBuilder};
use crate::micromap::raw::RawMicromap;
use crate::micromap::state::Format;

/// What to bake.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct BakeSettings {
    /// Subdivision level per triangle.
    pub level: LevelChoice,
    /// 2-state or 4-state.
    pub format: Format,
    /// Exact or sampled classification.
    pub mode: Mode,
}

impl Default for BakeSettings {
    fn default() -> BakeSettings {
        BakeSettings {
            level: LevelChoice::default(),
            format: Format::FourState,
            mode: Mode::Exact,
        }
    }
}

/// A finished bake.
#[derive(Clone, Debug)]
pub struct Bake {
    /// The settings it was made with.
    pub settings: BakeSettings,
    /// The micromaps, one entry per masked triangle.
    pub micromaps: Micromaps,
    /// Wall time of the whole bake (preparation + classification, all cores), seconds.
    pub seconds: f64,
    /// Wall time of the per-material preparation (premultiplied texels, square grids), seconds.
    pub prepare_seconds: f64,
    /// Wall time of the per-triangle classification and packing, seconds.
    pub classify_seconds: f64,
    /// Micro-triangles classified (sum of `4^level` over masked triangles).
    pub micro_triangles: u64,
}

/// Per-material preparation: its alpha texels and the baker over them.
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

/// Bakes every masked triangle of `scene`. `progress(done, total)` is called from worker
/// threads as triangles finish (often; keep it cheap).
pub fn bake_scene(
    scene: &Scene,
    settings: &BakeSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Bake {
    let start = Instant::now();
    let masked = scene.masked_triangles();
    // Per material: premultiplied texels and the largest UV magnitude among its triangles
    // (it sets the position margin of the classification).
    let mut uv_magnitude = vec![0f32; scene.materials.len()];
    for &t in &masked {
        let tri = &scene.triangles[t as usize];
        let m = tri.material as usize;
        for uv in tri.uvs {
            uv_magnitude[m] = uv_magnitude[m].max(uv.x.abs()).max(uv.y.abs());
        }
    }
    let materials: Vec<Option<MaterialBake>> = scene
        .materials
        .iter()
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
    let bakers: Vec<Option<TriangleBaker<'_>>> = materials
        .par_iter()
        .map(|m| {
            m.as_ref()
                .map(|m| TriangleBaker::new(m.test(), m.uv_magnitude))
        })
        .collect();
    if settings.mode == Mode::Exact {
        bakers.iter().flatten().for_each(TriangleBaker::prepare);
    }
    let prepare_seconds = start.elapsed().as_secs_f64();
    let classify_start = Instant::now();

    let done = AtomicUsize::new(0);
    let total = masked.len();
    let baked: Vec<(u32, Level, RawMicromap)> = masked
        .par_iter()
        .filter_map(|&t| {
            let tri = &scene.triangles[t as usize];
            let baker = bakers[tri.material as usize].as_ref()?;
            let uvs = tri.uvs.map(|p| [p.x, p.y]);
            let (w, h) = baker
                .test()
                .texture
                .map_or((1, 1), |tex| (tex.width, tex.height));
            let level = match baker.test().texture {
                Some(_) => settings.level.level_for(uvs, w, h),
                // No texture: one state everywhere; level 0 is exact.
                None => Level::new(0).unwrap_or(Level::MAX),
            };
            let states = baker.bake(uvs, level, settings.format, settings.mode);
            let raw = RawMicromap::from_states(&states, level, settings.format).ok()?;
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(n, total);
            Some((t, level, raw))
        })
        .collect();
    let classify_seconds = classify_start.elapsed().as_secs_f64();
    let micro_triangles = baked
        .iter()
        .map(|(_, l, _)| l.micro_triangle_count() as u64)
        .sum();
    let mut builder = MicromapsBuilder::new();
    for (t, level, raw) in baked {
        builder.add(t, level, raw);
    }
    Bake {
        settings: *settings,
        micromaps: builder.finish(),
        seconds: start.elapsed().as_secs_f64(),
        prepare_seconds,
        classify_seconds,
        micro_triangles,
    }
}
