//! Micromaps for `BLEND` materials: where the alpha is exactly 0 a hit needs no any-hit at
//! all, where it is exactly 1 the surface covers fully, and only in between does the any-hit
//! read the texture.
//!
//! A blended triangle's map is 4-state, from two exact bakes of its alpha
//! ([`TriangleBaker`], the same conservative, tight rules and margins as `MASK`):
//!
//! - against the cutoff [`ALPHA_ERROR`] (`2^-20`): a micro-triangle is *transparent* there
//!   only if every texel square it (or a point within the position margin) overlaps has its
//!   highest corner `<= 2^-20 - 2^-20 - spread·…`, that is all four corners 0: the f32
//!   bilinear alpha is then exactly 0 at every hit the tracer can place on it;
//! - against the cutoff `1 - 2^-20`: *opaque* only if every corner is exactly 1, so the alpha
//!   is exactly 1 there.
//!
//! The map says transparent (state 0) where the first bake does, opaque (1) where the second
//! does, unknown-opaque (3) elsewhere. A blended hit on a known micro-triangle then takes
//! alpha 0 or 1 without a texture read, which is what the texture gives, so the image is the
//! texture method's pixel for pixel. The maps are 4-state in every method's table (2-state
//! methods included: `trace::flat` marks them). Materials without a texture get a special index (their
//! alpha is one constant). Cost: two bakes of each distinct blended triangle; the textures'
//! square grids are built for the two cutoffs (O(texels) each).

use rayon::prelude::*;

use super::bake::{BakeError, BakeSettings, check_work_by, distinct_jobs};
use super::{AlphaMode, Scene};
use crate::micromap::alpha::AlphaTest;
use crate::micromap::bake::{ALPHA_ERROR, Mode, TRIANGLES_PER_TASK, TriangleBaker};
use crate::micromap::micromaps::{Micromaps, MicromapsBuilder};
use crate::micromap::raw::RawMicromap;
use crate::micromap::state::{Format, OpacityState};

/// The triangles whose material is `BLEND`, in triangle order.
pub fn blended_triangles(scene: &Scene) -> Vec<u32> {
    (0..scene.triangles.len() as u32)
        .filter(|&t| {
            let m = scene.triangles[t as usize].material as usize;
            scene
                .materials
                .get(m)
                .is_some_and(|m| m.alpha_mode == AlphaMode::Blend)
        })
        .collect()
}

/// The 4-state coverage maps of every `BLEND` triangle of `scene` (see the module docs), at
/// the level `settings.level` gives each; `settings.format` and `settings.mode` are not used
/// (the maps are always 4-state and exact). Empty when the scene blends nothing.
///
/// # Errors
///
/// [`BakeError::GridTooLarge`] when a texture's square grid cannot be allocated, and
/// [`BakeError::TooMuchWork`] past `settings.max_work`, as for `MASK`.
pub fn bake_blend(scene: &Scene, settings: &BakeSettings) -> Result<Micromaps, BakeError> {
    let blended = blended_triangles(scene);
    if blended.is_empty() {
        return Ok(Micromaps::default());
    }
    // Per material, its alpha and the largest UV magnitude of its triangles.
    let mut uv_magnitude = vec![0f32; scene.materials.len()];
    for &t in &blended {
        let tri = &scene.triangles[t as usize];
        for uv in tri.uvs {
            let m = &mut uv_magnitude[tri.material as usize];
            *m = m.max(uv.x.abs()).max(uv.y.abs());
        }
    }
    let sources: Vec<_> = (0..scene.materials.len())
        .map(|m| match scene.materials[m].alpha_mode {
            AlphaMode::Blend => Some(scene.alpha_source(m)),
            _ => None,
        })
        .collect();
    let transparent_cutoff = ALPHA_ERROR as f32;
    let opaque_cutoff = (1.0 - ALPHA_ERROR) as f32;
    // Per BLEND material, the two bakers (the 0 side and the 1 side).
    let bakers: Vec<Option<[TriangleBaker<'_>; 2]>> = sources
        .iter()
        .enumerate()
        .map(|(m, source)| {
            let source = source.as_ref()?;
            let test = |cutoff: f32| match source {
                Some(s) => s.test(cutoff),
                None => AlphaTest {
                    texture: None,
                    constant: scene.materials[m].base_color_factor[3],
                    cutoff,
                },
            };
            Some(
                [transparent_cutoff, opaque_cutoff]
                    .map(|c| TriangleBaker::new(test(c), uv_magnitude[m])),
            )
        })
        .collect();
    for (m, pair) in bakers.iter().enumerate() {
        for baker in pair.iter().flatten() {
            if let Err(grid) = baker.prepare() {
                return Err(BakeError::GridTooLarge {
                    material: scene.materials[m].name.clone(),
                    grid,
                });
            }
        }
    }
    // Distinct inputs (material, level, UVs), as for MASK.
    let (jobs, job_of_triangle) = distinct_jobs(scene, &blended, settings, |m| {
        bakers[m as usize]
            .as_ref()
            .map(|[zero, _]| zero.test().texture.map(|t| (t.width, t.height)))
    });
    check_work_by(scene, settings, &jobs, |&(t, level)| {
        let tri = &scene.triangles[t as usize];
        let uvs = tri.uvs.map(|p| [p.x, p.y]);
        bakers[tri.material as usize].as_ref().map_or(0, |pair| {
            pair.iter()
                .map(|b| b.work_estimate(uvs, level, Mode::Exact))
                .fold(0, u64::saturating_add)
        })
    })?;
    let baked: Vec<RawMicromap> = jobs
        .par_iter()
        .with_max_len(TRIANGLES_PER_TASK)
        .map(|&(t, level)| {
            let tri = &scene.triangles[t as usize];
            let uvs = tri.uvs.map(|p| [p.x, p.y]);
            let states = match bakers[tri.material as usize].as_ref() {
                Some([zero, one]) => {
                    let z = zero.bake(uvs, level, Format::FourState, Mode::Exact);
                    let o = one.bake(uvs, level, Format::FourState, Mode::Exact);
                    z.iter()
                        .zip(&o)
                        .map(|(&z, &o)| coverage_state(z, o))
                        .collect()
                }
                None => Vec::new(),
            };
            RawMicromap::from_states(&states, level, Format::FourState)
                .unwrap_or_else(|_| RawMicromap::zeroed(level, Format::FourState))
        })
        .collect();
    let mut builder = MicromapsBuilder::new();
    for (&t, job) in blended.iter().zip(job_of_triangle) {
        if let Some(job) = job {
            builder.add(t, jobs[job].1, &baked[job]);
        }
    }
    Ok(builder.finish())
}

/// The coverage state of a micro-triangle from its states against the cutoffs just above 0
/// (`zero`) and just below 1 (`one`).
fn coverage_state(zero: OpacityState, one: OpacityState) -> OpacityState {
    match (zero, one) {
        (OpacityState::Transparent, _) => OpacityState::Transparent,
        (_, OpacityState::Opaque) => OpacityState::Opaque,
        _ => OpacityState::UnknownOpaque,
    }
}
