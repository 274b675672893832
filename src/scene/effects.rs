//! What a scene calls for beyond opaque shading, read once from the loaded scene: which
//! materials alpha-test, blend, transmit, emit or are double-sided, which lights there are (or
//! the default sun where the scene has none), and whether a shadow ray is ever needed.
//!
//! Only materials that some triangle uses count: a material nothing draws calls for nothing.
//! A material transmits when `KHR_materials_transmission` gives it a factor above 0 or a
//! transmission texture; `KHR_materials_volume` adds a thickness and an attenuation. It emits
//! when its emissive factor (times `KHR_materials_emissive_strength`) is not black.
//!
//! What the tracer does with them: [`crate::trace::TraceEffects::of`] turns them into the set of
//! effects a frame simulates (alpha test, blend, transmission, lights), and each pipeline is
//! compiled with exactly that set (`trace::effects`). Emission is recorded but not simulated.
//!
//! Cost: O(triangles + materials + lights), once per scene.

use super::{AlphaMode, LightKind, Scene};

/// The effects of one scene. Material lists hold indices into [`Scene::materials`], ascending.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Effects {
    /// `MASK` materials: an alpha test.
    pub alpha_test: Vec<u32>,
    /// `BLEND` materials: compositing by alpha.
    pub blend: Vec<u32>,
    /// Transmissive materials (`KHR_materials_transmission`).
    pub transmission: Vec<u32>,
    /// Of the transmissive ones, those with a `KHR_materials_volume`.
    pub volume: Vec<u32>,
    /// Emissive materials.
    pub emissive: Vec<u32>,
    /// Double-sided materials.
    pub double_sided: Vec<u32>,
    /// `KHR_lights_punctual` lights by kind.
    pub lights: LightCounts,
    /// Whether the scene has no light and is lit by the default sun.
    pub default_sun: bool,
    /// Whether any shadow ray is needed: some light (or the default sun) and some triangle to
    /// cast a shadow. (Whether anything can actually shadow anything else is not worked out.)
    pub shadows: bool,
}

/// Punctual lights by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct LightCounts {
    /// Directional lights.
    pub directional: usize,
    /// Point lights.
    pub point: usize,
    /// Spot lights.
    pub spot: usize,
}

impl LightCounts {
    /// All of them.
    pub fn total(&self) -> usize {
        self.directional + self.point + self.spot
    }
}

/// The counts `stats --json` reports as `effects`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct EffectCounts {
    /// Materials that alpha-test.
    pub alpha_test: usize,
    /// Materials that blend.
    pub blend: usize,
    /// Materials that transmit.
    pub transmission: usize,
    /// Transmissive materials with a volume.
    pub volume: usize,
    /// Materials that emit.
    pub emissive: usize,
    /// Double-sided materials.
    pub double_sided: usize,
    /// Punctual lights (0 with the default sun).
    pub lights: usize,
    /// The lights by kind.
    pub light_kinds: LightCounts,
    /// 1 when the scene is lit by the default sun, else 0.
    pub default_sun: u8,
    /// 1 when a shadow ray is needed, else 0.
    pub shadows: u8,
}

impl Effects {
    /// Reads the effects of `scene`.
    pub fn of(scene: &Scene) -> Effects {
        let mut used = vec![false; scene.materials.len()];
        for t in &scene.triangles {
            if let Some(u) = used.get_mut(t.material as usize) {
                *u = true;
            }
        }
        let mut e = Effects::default();
        for (m, material) in scene.materials.iter().enumerate() {
            if !used[m] {
                continue;
            }
            let m = m as u32;
            match material.alpha_mode {
                AlphaMode::Mask { .. } => e.alpha_test.push(m),
                AlphaMode::Blend => e.blend.push(m),
                AlphaMode::Opaque => {}
            }
            if material.transmits() {
                e.transmission.push(m);
                if material.volume.is_some() {
                    e.volume.push(m);
                }
            }
            if material.emissive.iter().any(|&c| c > 0.0) {
                e.emissive.push(m);
            }
            if material.double_sided {
                e.double_sided.push(m);
            }
        }
        for light in &scene.lights {
            match light.kind {
                LightKind::Directional { .. } => e.lights.directional += 1,
                LightKind::Point { .. } => e.lights.point += 1,
                LightKind::Spot { .. } => e.lights.spot += 1,
            }
        }
        e.default_sun = scene.lights.is_empty();
        e.shadows = !scene.triangles.is_empty();
        e
    }

    /// The counts of [`Effects`], as `stats --json` reports them.
    pub fn counts(&self) -> EffectCounts {
        EffectCounts {
            alpha_test: self.alpha_test.len(),
            blend: self.blend.len(),
            transmission: self.transmission.len(),
            volume: self.volume.len(),
            emissive: self.emissive.len(),
            double_sided: self.double_sided.len(),
            lights: self.lights.total(),
            light_kinds: self.lights,
            default_sun: self.default_sun as u8,
            shadows: self.shadows as u8,
        }
    }

    /// One line per effect the scene calls for, naming its materials (for the scene panel and
    /// `stats`).
    pub fn lines(&self, scene: &Scene) -> Vec<String> {
        let names = |list: &[u32]| {
            let mut names: Vec<&str> = list
                .iter()
                .filter_map(|&m| scene.materials.get(m as usize))
                .map(|m| m.name.as_str())
                .take(4)
                .collect();
            if list.len() > 4 {
                names.push("…");
            }
            names.join(", ")
        };
        let mut out = Vec::new();
        for (what, list) in [
            ("alpha test (MASK)", &self.alpha_test),
            ("blend (BLEND)", &self.blend),
            ("transmission", &self.transmission),
            ("volume", &self.volume),
            ("emission", &self.emissive),
            ("double-sided", &self.double_sided),
        ] {
            if !list.is_empty() {
                out.push(format!("{what}: {} ({})", list.len(), names(list)));
            }
        }
        let l = self.lights;
        out.push(if self.default_sun {
            "lights: none in the scene, the default sun".to_owned()
        } else {
            format!(
                "lights: {} directional, {} point, {} spot",
                l.directional, l.point, l.spot
            )
        });
        out.push(format!(
            "shadow rays: {}",
            if self.shadows { "yes" } else { "none" }
        ));
        out
    }
}
