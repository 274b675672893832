//! [`TraceEffects`]: which effects a traced frame simulates, compiled into its pipeline.
//!
//! The set is derived from the scene's [`Effects`] (`auto`, what the scene calls for) or
//! given as a list (`--effects alpha-test,blend`). It reaches the WGSL as the `EFFECTS`
//! override constant (bits below), from which `anyhit.wgsl` derives one `bool` override per
//! effect: every branch of an effect the set lacks is constant-false once the pipeline is
//! created, so its code is dead for the driver to drop (`tests/integration/effects.rs` walks
//! the module with the constants applied and finds no path into it). The CPU twin reads
//! the same bits.
//!
//! | effect | bit | what it simulates | without it |
//! | --- | --- | --- | --- |
//! | `alpha-test` | 1 | `MASK`: the method's any-hit code on every candidate | `MASK` triangles are opaque |
//! | `blend` | 2 | `BLEND`: primary rays composite the surface by its alpha, front to back, and go on behind it; shadow rays pass `1 − α` | `BLEND` triangles are opaque |
//! | `transmission` | 4 | `KHR_materials_transmission` (+ `KHR_materials_volume`): the transmitted share passes, tinted by albedo × the volume's attenuation | transmissive triangles are opaque |
//! | `lights` | 8 | every `KHR_lights_punctual` light (directional, point, spot: intensity, colour, range, cones), a shadow ray each ([`super::lights`]) | one white sun: the first directional light, or the default sun |
//!
//! `blend` and `transmission` are the *layered* effects: a primary ray that meets such a
//! surface shades it, weighs it, and is traced on from the same origin beyond it, up to
//! [`MAX_LAYERS`] surfaces, until what still passes is below [`COVERED`].

use crate::scene::Scene;
use crate::scene::effects::Effects;

/// Layered surfaces a primary ray composites at most (then the rest of the pixel is black).
pub const MAX_LAYERS: u32 = 8;

/// A continued primary ray starts this share of `t` beyond the surface it composited
/// (`tmin = t + t·2^-20`): Möller–Trumbore can hit both triangles of a shared edge at `t`s an
/// ulp apart, which would composite one wall twice; a driver's watertight test hits one.
/// About a micrometre at a metre, far below any wall's thickness.
pub const LAYER_GAP: f32 = 1.0 / (1u32 << 20) as f32;

/// A primary ray stops when every channel of what still passes is below this: the pixel is
/// covered (1/1024, under a quarter of the last 8-bit step).
pub const COVERED: f32 = 1.0 / 1024.0;

/// `EFFECTS` bit: the alpha test of `MASK` materials.
pub const EFFECT_ALPHA_TEST: u32 = 1;
/// `EFFECTS` bit: `BLEND` compositing.
pub const EFFECT_BLEND: u32 = 2;
/// `EFFECTS` bit: transmission.
pub const EFFECT_TRANSMISSION: u32 = 4;
/// `EFFECTS` bit: the scene's punctual lights, a shadow ray each.
pub const EFFECT_LIGHTS: u32 = 8;

/// The effects, with their names on the command line and in JSON.
pub const EFFECT_NAMES: [(&str, u32); 4] = [
    ("alpha-test", EFFECT_ALPHA_TEST),
    ("blend", EFFECT_BLEND),
    ("transmission", EFFECT_TRANSMISSION),
    ("lights", EFFECT_LIGHTS),
];

/// A set of effects (`EFFECT_*` bits).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TraceEffects(u32);

impl TraceEffects {
    /// No effect: every triangle opaque.
    pub const NONE: TraceEffects = TraceEffects(0);
    /// The alpha test alone: what the tracer did before the layered effects.
    pub const ALPHA_TEST: TraceEffects = TraceEffects(EFFECT_ALPHA_TEST);
    /// Every effect.
    pub const ALL: TraceEffects =
        TraceEffects(EFFECT_ALPHA_TEST | EFFECT_BLEND | EFFECT_TRANSMISSION | EFFECT_LIGHTS);

    /// The set of `bits` (unknown bits dropped).
    pub const fn from_bits(bits: u32) -> TraceEffects {
        TraceEffects(bits & TraceEffects::ALL.0)
    }

    /// What `scene` calls for: the effects of the materials its triangles use, and `lights`
    /// where it has point or spot lights or more than one directional light. A single
    /// directional light is the sun path's sun: white, at the exposure's strength (its colour
    /// shows with `lights` asked for).
    pub fn of(scene: &Scene) -> TraceEffects {
        TraceEffects::calls_for(&Effects::of(scene))
    }

    /// The set `effects` calls for.
    pub fn calls_for(effects: &Effects) -> TraceEffects {
        let mut bits = 0;
        if !effects.alpha_test.is_empty() {
            bits |= EFFECT_ALPHA_TEST;
        }
        if !effects.blend.is_empty() {
            bits |= EFFECT_BLEND;
        }
        if !effects.transmission.is_empty() {
            bits |= EFFECT_TRANSMISSION;
        }
        let l = effects.lights;
        if l.point + l.spot > 0 || l.directional > 1 {
            bits |= EFFECT_LIGHTS;
        }
        TraceEffects(bits)
    }

    /// The `EFFECTS` override value.
    pub const fn bits(self) -> u32 {
        self.0
    }

    /// Whether the set holds `bit`.
    pub const fn has(self, bit: u32) -> bool {
        self.0 & bit != 0
    }

    /// The set with `bit` on or off.
    pub const fn with(self, bit: u32, on: bool) -> TraceEffects {
        TraceEffects::from_bits(if on { self.0 | bit } else { self.0 & !bit })
    }

    /// Whether a layered effect is on (primary rays may go on through surfaces).
    pub const fn layered(self) -> bool {
        self.has(EFFECT_BLEND | EFFECT_TRANSMISSION)
    }

    /// The triangle flags ([`super::layout::TRIANGLE_BLEND`], ...) whose surfaces are layered
    /// under this set.
    pub const fn layered_flags(self) -> u32 {
        let mut f = 0;
        if self.has(EFFECT_BLEND) {
            f |= super::layout::TRIANGLE_BLEND;
        }
        if self.has(EFFECT_TRANSMISSION) {
            f |= super::layout::TRIANGLE_TRANSMIT;
        }
        f
    }

    /// The names of the effects held, in [`EFFECT_NAMES`] order.
    pub fn names(self) -> Vec<&'static str> {
        EFFECT_NAMES
            .iter()
            .filter(|(_, b)| self.has(*b))
            .map(|(n, _)| *n)
            .collect()
    }

    /// Parses `auto` (what `scene` calls for), `none`, or a comma list of
    /// `alpha-test,blend,transmission,lights`.
    pub fn parse(s: &str, scene: &Scene) -> Result<TraceEffects, String> {
        match EffectsChoice::parse(s)? {
            EffectsChoice::Auto => Ok(TraceEffects::of(scene)),
            EffectsChoice::Set(set) => Ok(set),
        }
    }
}

impl std::fmt::Display for TraceEffects {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names = self.names();
        if names.is_empty() {
            f.write_str("none")
        } else {
            f.write_str(&names.join(","))
        }
    }
}

impl serde::Serialize for TraceEffects {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.names())
    }
}

/// `--effects`: `auto` or a set, before a scene is known.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EffectsChoice {
    /// What the scene calls for.
    #[default]
    Auto,
    /// These effects.
    Set(TraceEffects),
}

impl EffectsChoice {
    /// Parses `auto`, `none` or a comma list of effect names.
    pub fn parse(s: &str) -> Result<EffectsChoice, String> {
        let s = s.trim();
        if s == "auto" {
            return Ok(EffectsChoice::Auto);
        }
        if s == "none" {
            return Ok(EffectsChoice::Set(TraceEffects::NONE));
        }
        let mut bits = 0;
        for name in s.split(',').map(str::trim) {
            match EFFECT_NAMES.iter().find(|(n, _)| *n == name) {
                Some((_, b)) => bits |= b,
                None => {
                    return Err(format!(
                        "unknown effect '{name}': auto, none, or a comma list of {}",
                        EFFECT_NAMES.map(|(n, _)| n).join(", ")
                    ));
                }
            }
        }
        Ok(EffectsChoice::Set(TraceEffects(bits)))
    }

    /// The set for `scene`.
    pub fn resolve(self, scene: &Scene) -> TraceEffects {
        match self {
            EffectsChoice::Auto => TraceEffects::of(scene),
            EffectsChoice::Set(set) => set,
        }
    }
}

impl std::str::FromStr for EffectsChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<EffectsChoice, String> {
        EffectsChoice::parse(s)
    }
}

impl std::fmt::Display for EffectsChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EffectsChoice::Auto => f.write_str("auto"),
            EffectsChoice::Set(set) => set.fmt(f),
        }
    }
}
