//! What the scene fuzzers (glTF JSON, GLB, PNG, JPEG) check about a loaded scene: it is
//! internally consistent, so every later stage can index it without a bounds check of its own,
//! and, when that is cheap, it bakes (level 2) to one entry per masked triangle that survives
//! the `.omm` container.

use ommscope::micromap::bake::{LevelChoice, Mode};
use ommscope::micromap::container;
use ommscope::micromap::index::Level;
use ommscope::micromap::state::Format;
use ommscope::scene::Scene;
use ommscope::scene::bake::{BakeSettings, bake_scene};
use ommscope::scene::load::load_slice;

use super::fuzz_harness::{Verdict, kind_of};

/// Loads `bytes` with no base folder (so only embedded data is read) and checks the scene when
/// it loads: an error is an answer too.
pub fn load_and_check(bytes: &[u8]) -> Verdict {
    match load_slice(bytes, None, "fuzz") {
        Ok(scene) => consistent(&scene),
        Err(e) => {
            // The message is built (every Display path runs) and must say something.
            let text = format!("{e}");
            if text.is_empty() {
                return Err("an empty error message".into());
            }
            Ok(kind_of(&text))
        }
    }
}

/// Whether `bytes` load (for the seeds).
pub fn loads(bytes: &[u8]) -> bool {
    load_slice(bytes, None, "fuzz").is_ok()
}

/// The bake run on loaded scenes: level 2, exact, 4-state.
fn small_bake() -> BakeSettings {
    BakeSettings {
        level: LevelChoice::Fixed(Level::new(2).unwrap()),
        format: Format::FourState,
        mode: Mode::Exact,
        // Small: a mutated scene past it must be refused by the estimate, not baked slowly.
        max_work: 1 << 26,
    }
}

/// Whether a bake stays cheap to prepare: at most 64 masked triangles and textures of at most
/// 2^20 texels. Any UV span is baked: the bake's cost is bounded by its output (and refused past
/// `max_work` by its estimate), which the fuzz cases check through the per-case time limit.
fn bake_is_cheap(scene: &Scene, masked: &[u32]) -> bool {
    masked.len() <= 64
        && scene
            .textures
            .iter()
            .all(|t| t.width as u64 * t.height as u64 <= 1 << 20)
}

/// Every triangle names a material, every material's texture exists, every texture holds
/// `width · height` texels, UVs are finite; the scene's own queries run.
fn consistent(scene: &Scene) -> Verdict {
    for (i, t) in scene.triangles.iter().enumerate() {
        if t.material as usize >= scene.materials.len() {
            return Err(format!(
                "triangle {i} names material {} of {}",
                t.material,
                scene.materials.len()
            ));
        }
        if t.uvs.iter().any(|uv| !uv.is_finite()) {
            return Err(format!("triangle {i} has non-finite UVs {:?}", t.uvs));
        }
    }
    for (m, mat) in scene.materials.iter().enumerate() {
        if let Some(binding) = &mat.base_color_texture
            && binding.texture >= scene.textures.len()
        {
            return Err(format!(
                "material {m} names texture {} of {}",
                binding.texture,
                scene.textures.len()
            ));
        }
        let _ = scene.alpha_source(m);
    }
    for (i, tex) in scene.textures.iter().enumerate() {
        let texels = tex.width as usize * tex.height as usize;
        if tex.rgba8.len() != texels || tex.alpha.len() != texels {
            return Err(format!(
                "texture {i} is {}x{} but holds {} colours and {} alphas",
                tex.width,
                tex.height,
                tex.rgba8.len(),
                tex.alpha.len()
            ));
        }
    }
    let masked = scene.masked_triangles();
    let _ = scene.bounds();
    let _ = scene.sun();
    let baked = bake_is_cheap(scene, &masked);
    if baked {
        let bake = match bake_scene(scene, &small_bake(), &|_, _| {}) {
            Ok(bake) => bake,
            // The estimate refused it (the one bake error): a clean error, named.
            Err(e) => return Ok(format!("loaded, bake refused: {e}")),
        };
        if bake.micromaps.entries.len() != masked.len() {
            return Err(format!(
                "{} masked triangles baked into {} entries",
                masked.len(),
                bake.micromaps.entries.len()
            ));
        }
        let bytes = container::encode(&bake.micromaps);
        if container::decode(&bytes).as_ref() != Ok(&bake.micromaps) {
            return Err("a bake does not survive its container".into());
        }
    }
    Ok(format!(
        "loaded, {} triangles{}",
        scene.triangles.len(),
        if baked { ", baked" } else { "" }
    ))
}
