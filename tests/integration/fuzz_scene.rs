//! What the scene fuzzers (glTF JSON, GLB, PNG) check about a loaded scene: it is internally
//! consistent, so every later stage can index it without a bounds check of its own.

use ommscope::scene::Scene;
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
    let _ = scene.masked_triangles();
    let _ = scene.bounds();
    let _ = scene.sun();
    Ok(format!(
        "loaded, {} triangles",
        scene.triangles.len().min(10)
    ))
}
