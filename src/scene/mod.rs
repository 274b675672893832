//! Scenes: what a glTF file holds that matters for alpha-tested ray tracing, flattened into
//! world-space triangles.
//!
//! - [`load`] reads `.gltf` / `.glb` files (the `gltf` crate for the document and buffers, the
//!   `image` crate for textures), applies node transforms, expands instances and applies
//!   `KHR_texture_transform` to the base-colour UVs.
//! - [`generate`] writes the project's own scenes: the built-in default scene
//!   (`assets/builtin.glb`, opened by the app with no arguments and named `builtin` wherever a
//!   command takes a SCENE) and Ecosys-like forests of N leaf cards.
//!
//! ## What each alpha mode gets
//!
//! - `OPAQUE`: no alpha test at all, no micromap; the renderer runs no any-hit code for it.
//! - `MASK`: an alpha test `alpha >= alphaCutoff` (default 0.5) with
//!   `alpha = baseColorFactor.a × texture alpha`; these triangles get the alpha-test micromaps.
//! - `BLEND`: composited front to back by that alpha under the tracer's `blend` effect
//!   (`trace::effects`), traced as opaque without it. Its micromap is not an alpha test (that
//!   would invent a cutoff the asset never asked for) but a coverage map: transparent where the
//!   alpha is exactly 0, opaque where exactly 1, unknown between ([`blend_bake`]).

pub mod bake;
pub mod blend_bake;
pub mod effects;
pub mod generate;
pub mod load;
pub mod size_bake;
pub mod size_checkpoint;
pub mod stats;
pub mod write;

use glam::{Vec2, Vec3};

use crate::micromap::alpha::{AlphaTest, AlphaTexture, Filter, TexelStore, Wrap};

/// A scene ready for baking and tracing.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// A short name (the file stem, or `builtin`).
    pub name: String,
    /// World-space triangles, every instance of every mesh expanded.
    pub triangles: Vec<Triangle>,
    /// Materials, indexed by [`Triangle::material`]. Index order follows the file, with one
    /// default material appended when a primitive has none.
    pub materials: Vec<Material>,
    /// Decoded textures, indexed by [`TextureBinding::texture`].
    pub textures: Vec<Texture>,
    /// Punctual lights (`KHR_lights_punctual`), world space.
    pub lights: Vec<Light>,
    /// Things that were handled rather than refused (skipped point/line primitives, …), to be
    /// shown to the user.
    pub warnings: Vec<String>,
    /// Where the triangles came from: one draw per primitive of each drawn mesh instance, in
    /// triangle order (empty for scenes not loaded from glTF).
    pub draws: Vec<Draw>,
    /// The micromaps the file carries (`EXT_mesh_opacity_micromap`), for the masked triangles;
    /// `None` when it carries none, or when the load was asked to ignore them (`--rebake`).
    pub file_micromaps: Option<FileMicromaps>,
}

/// One primitive of one mesh instance: a run of [`Scene::triangles`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Draw {
    /// The node that draws the mesh.
    pub node: u32,
    /// The mesh's index in the file.
    pub mesh: u32,
    /// The primitive's index in its mesh.
    pub primitive: u32,
    /// The first of its triangles in [`Scene::triangles`].
    pub first: u32,
    /// How many triangles; triangle `first + t` is the primitive's triangle `t` in glTF's
    /// order (`3t, 3t + 1, 3t + 2` of a list).
    pub count: u32,
    /// Whether the primitive draws a triangle list (`mode` 4), the only mode that
    /// `EXT_mesh_opacity_micromap` can annotate.
    pub triangle_list: bool,
    /// Whether the node's world matrix mirrors (negative determinant): the loader then swaps
    /// corners 1 and 2 of each triangle, so the triangle's barycentric `(u, v)` is the file's
    /// `(v, u)`, and a micromap in the file's order is read through
    /// [`mirror`](crate::micromap::raw::RawMicromap::mirrored).
    pub mirrored: bool,
}

/// Micromaps read from the file rather than baked: [`Micromaps`](crate::micromap::micromaps::Micromaps) over the scene's masked
/// triangles (entries in triangle order), with what the file said of them.
#[derive(Clone, Debug, PartialEq)]
pub struct FileMicromaps {
    /// The maps, one entry per masked triangle. A special-index entry has level 0 (the
    /// extension gives a special index no level).
    pub micromaps: crate::micromap::micromaps::Micromaps,
    /// The subdivision levels of the file's micromap triangles that are used.
    pub levels: Vec<u32>,
    /// The formats of the file's micromap triangles (1: 2-state, 2: 4-state), as stored.
    pub formats: Vec<u32>,
    /// How many micromap triangle records the file holds.
    pub records: usize,
}

/// One world-space triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    /// Corner positions, world space (node transforms applied).
    pub positions: [Vec3; 3],
    /// Base-colour texture coordinates of the corners, `KHR_texture_transform` applied (the
    /// UV set the base-colour texture names; zeros when the material has no texture).
    pub uvs: [Vec2; 3],
    /// Index into [`Scene::materials`].
    pub material: u32,
}

/// glTF `alphaMode`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum AlphaMode {
    /// No alpha test.
    Opaque,
    /// Alpha test against the cutoff.
    Mask {
        /// `alphaCutoff`.
        cutoff: f32,
    },
    /// Alpha blending (composited under the `blend` effect, see the module docs).
    Blend,
}

/// The part of a glTF material that ray tracing with an alpha test needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// The material's name, or `material N`.
    pub name: String,
    /// Its alpha mode.
    pub alpha_mode: AlphaMode,
    /// `pbrMetallicRoughness.baseColorFactor` (linear RGBA).
    pub base_color_factor: [f32; 4],
    /// `pbrMetallicRoughness.baseColorTexture`.
    pub base_color_texture: Option<TextureBinding>,
    /// `doubleSided`.
    pub double_sided: bool,
    /// `KHR_materials_transmission`'s `transmissionFactor` (0 without the extension).
    pub transmission: f32,
    /// Whether `KHR_materials_transmission` gives a `transmissionTexture`.
    pub transmission_texture: bool,
    /// `KHR_materials_volume`, where given.
    pub volume: Option<Volume>,
    /// `emissiveFactor` times `KHR_materials_emissive_strength` (linear RGB; black: none).
    pub emissive: [f32; 3],
}

impl Material {
    /// Whether light passes through it (`KHR_materials_transmission` with a factor above 0 or
    /// a texture).
    pub fn transmits(&self) -> bool {
        self.transmission > 0.0 || self.transmission_texture
    }
}

/// `KHR_materials_volume`: the medium behind a transmissive surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Volume {
    /// `thicknessFactor` (mesh units; 0: thin-walled).
    pub thickness: f32,
    /// `attenuationDistance` (infinite when not given: no attenuation).
    pub attenuation_distance: f32,
    /// `attenuationColor` (linear RGB): the colour white light becomes after
    /// `attenuation_distance`.
    pub attenuation_color: [f32; 3],
}

/// A texture as a material uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureBinding {
    /// Index into [`Scene::textures`].
    pub texture: usize,
    /// Wrap modes and filter.
    pub sampler: Sampler,
    /// Which `TEXCOORD_n` the material reads (the UVs in [`Triangle::uvs`] are that set).
    pub tex_coord: u32,
}

/// A glTF sampler, reduced to what the alpha test uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Sampler {
    /// `wrapS`.
    pub wrap_s: Wrap,
    /// `wrapT`.
    pub wrap_t: Wrap,
    /// From `magFilter` (see [`Filter`]).
    pub filter: Filter,
}

impl Default for Sampler {
    /// glTF's defaults: repeat, and the implementation's choice of filter, which is bilinear.
    fn default() -> Sampler {
        Sampler {
            wrap_s: Wrap::Repeat,
            wrap_t: Wrap::Repeat,
            filter: Filter::Bilinear,
        }
    }
}

/// A decoded image.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// The image's name or URI, for messages.
    pub name: String,
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `width · height` RGBA8 texels (sRGB colour as stored), row 0 first; images without
    /// alpha get 255, grey-scale images are expanded to RGB.
    pub rgba8: Vec<[u8; 4]>,
    /// `width · height` alpha values normalised to `[0, 1]` at the image's own precision
    /// (8 or 16 bit); 1.0 for images without an alpha channel.
    pub alpha: Vec<f32>,
    /// Whether the image had an alpha channel.
    pub has_alpha: bool,
}

impl Texture {
    /// The alpha times `factor`: as 8-bit codes when every alpha value is its RGBA8 byte over
    /// 255 exactly (8-bit images, and images without alpha), as `f32` values otherwise. Both
    /// give `factor * alpha` bit for bit. O(texels).
    pub fn alpha_texels(&self, factor: f32) -> TexelStore {
        let eight_bit = self.alpha.len() == self.rgba8.len()
            && self
                .alpha
                .iter()
                .zip(&self.rgba8)
                .all(|(&a, p)| a.to_bits() == (p[3] as f32 / 255.0).to_bits());
        if eight_bit && factor >= 0.0 {
            TexelStore::unorm8(self.rgba8.iter().map(|p| p[3]).collect(), factor)
        } else {
            TexelStore::F32(self.alpha.iter().map(|&a| factor * a).collect())
        }
    }
}

/// A punctual light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// What kind, with its world-space placement.
    pub kind: LightKind,
    /// Linear RGB colour.
    pub color: Vec3,
    /// glTF intensity (lux for directional lights, candela otherwise).
    pub intensity: f32,
    /// `range`: where a point or spot light's influence ends (`None`: infinite).
    pub range: Option<f32>,
}

/// Where a light is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// A sun: light travels along `direction` (unit, world space).
    Directional {
        /// Direction the light travels.
        direction: Vec3,
    },
    /// A point light.
    Point {
        /// World position.
        position: Vec3,
    },
    /// A spot light.
    Spot {
        /// World position.
        position: Vec3,
        /// Direction the light travels.
        direction: Vec3,
        /// `innerConeAngle`, radians: full intensity inside it.
        inner_cone_angle: f32,
        /// `outerConeAngle`, radians: no light outside it.
        outer_cone_angle: f32,
    },
}

/// The premultiplied alpha texels of one material: `baseColorFactor.a × texture alpha`,
/// computed once in f32 so that the CPU and GPU alpha tests read identical values. An 8-bit
/// alpha is kept as its codes with the 256 values they stand for (a quarter of the memory,
/// and the baker's fastest input); any other as `f32` values.
#[derive(Clone, Debug, PartialEq)]
pub struct AlphaSource {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// The texel values.
    pub texels: TexelStore,
    /// The sampler.
    pub sampler: Sampler,
}

impl Scene {
    /// The first directional light, if the scene has one.
    pub fn sun(&self) -> Option<Vec3> {
        self.lights.iter().find_map(|l| match l.kind {
            LightKind::Directional { direction } => Some(direction),
            _ => None,
        })
    }

    /// Indices of the triangles whose material is `MASK`, in order: the triangles that get
    /// micromaps.
    pub fn masked_triangles(&self) -> Vec<u32> {
        (0..self.triangles.len() as u32)
            .filter(|&t| {
                let m = self.triangles[t as usize].material as usize;
                matches!(self.materials[m].alpha_mode, AlphaMode::Mask { .. })
            })
            .collect()
    }

    /// World-space bounds `(min, max)` of all triangles; `None` for an empty scene.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.triangles.iter().flat_map(|t| t.positions);
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
    }

    /// The premultiplied alpha texels of material `m`, or `None` when it has no base-colour
    /// texture (then its alpha is the factor alone).
    pub fn alpha_source(&self, m: usize) -> Option<AlphaSource> {
        let material = &self.materials[m];
        let binding = material.base_color_texture?;
        let texture = &self.textures[binding.texture];
        let factor = material.base_color_factor[3];
        Some(AlphaSource {
            width: texture.width,
            height: texture.height,
            texels: texture.alpha_texels(factor),
            sampler: binding.sampler,
        })
    }
}

impl AlphaSource {
    /// The alpha test this source gives with `cutoff`.
    pub fn test(&self, cutoff: f32) -> AlphaTest<'_> {
        AlphaTest {
            texture: Some(AlphaTexture {
                width: self.width,
                height: self.height,
                texels: self.texels.view(),
                wrap_s: self.sampler.wrap_s,
                wrap_t: self.sampler.wrap_t,
                filter: self.sampler.filter,
            }),
            constant: 1.0,
            cutoff,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texture(alpha: Vec<f32>, bytes: Vec<u8>) -> Texture {
        Texture {
            name: "t".into(),
            width: alpha.len() as u32,
            height: 1,
            rgba8: bytes.iter().map(|&b| [9, 9, 9, b]).collect(),
            alpha,
            has_alpha: true,
        }
    }

    /// An 8-bit alpha is kept as its codes, and reads as `factor * alpha` bit for bit, as the
    /// f32 path would; an alpha that is not its byte over 255 (a 16-bit image) stays f32.
    #[test]
    fn eight_bit_alpha_is_kept_as_codes_with_the_same_values() {
        let bytes: Vec<u8> = (0..=255).collect();
        let alpha: Vec<f32> = bytes.iter().map(|&b| b as f32 / 255.0).collect();
        let t = texture(alpha.clone(), bytes);
        for factor in [1.0f32, 0.7, 0.0, 0.333] {
            let store = t.alpha_texels(factor);
            assert!(
                matches!(store, TexelStore::Unorm8 { .. }),
                "factor {factor}"
            );
            assert_eq!(store.bytes(), 256 + 4 * 256);
            let view = store.view();
            for (k, (v, &a)) in view.iter().zip(&alpha).enumerate() {
                assert_eq!(
                    v.to_bits(),
                    (factor * a).to_bits(),
                    "texel {k}, factor {factor}"
                );
                assert_eq!(view.get(k).to_bits(), v.to_bits());
            }
        }
        // A 16-bit value between two codes, and a negative factor: f32 values.
        let t = texture(vec![0.5, 1.0], vec![128, 255]);
        assert!(matches!(t.alpha_texels(1.0), TexelStore::F32(_)));
        let t = texture(vec![128.0 / 255.0], vec![128]);
        assert!(matches!(t.alpha_texels(-1.0), TexelStore::F32(_)));
    }
}
