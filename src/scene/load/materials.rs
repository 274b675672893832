//! Stage 4: materials, their samplers, and the UVs each one reads.

use glam::Vec2;

use crate::micromap::alpha::{Filter, Wrap};
use crate::scene::{AlphaMode, Material, Sampler, TextureBinding, Volume};

/// glTF's default `alphaCutoff`.
const DEFAULT_CUTOFF: f32 = 0.5;

/// The scene's materials, with what the mesh stage needs to fill
/// [`Triangle::uvs`](crate::scene::Triangle::uvs).
pub(super) struct Materials {
    /// The materials, in file order; a default material may be appended (see
    /// [`Materials::index_for`]).
    pub list: Vec<Material>,
    /// `uvs[m]`: the UV set material `m` reads and the transform applied to it.
    pub uvs: Vec<UvSource>,
    /// Where the default material went, once some primitive needed it.
    default: Option<u32>,
}

/// The texture coordinates a material reads.
#[derive(Clone, Copy, Debug)]
pub(super) struct UvSource {
    /// `TEXCOORD_n` of the base-colour texture (after the `KHR_texture_transform` override);
    /// `None` for a material without one.
    pub set: Option<u32>,
    /// Its `KHR_texture_transform` (the identity without one).
    pub transform: UvTransform,
}

/// `KHR_texture_transform`: `uv' = T · R · S · uv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct UvTransform {
    /// `offset` (T), in UV units.
    pub offset: Vec2,
    /// `rotation` in radians.
    pub rotation: f32,
    /// `scale` (S).
    pub scale: Vec2,
}

impl UvTransform {
    /// No transform.
    pub const IDENTITY: UvTransform = UvTransform {
        offset: Vec2::ZERO,
        rotation: 0.0,
        scale: Vec2::ONE,
    };

    /// Applies the transform: scale, then rotate with the matrix whose rows are
    /// `[cos r, sin r]` and `[-sin r, cos r]`, then offset. This is the extension's matrix
    /// read as the spec's example means it (`offset [0, 1]`, `rotation π/2`, `scale 0.5`
    /// selects the lower-left quadrant) and as CesiumJS / three.js apply it:
    /// `u' = cos·su + sin·sv + ou`, `v' = −sin·su + cos·sv + ov`.
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        let s = uv * self.scale;
        if self.rotation == 0.0 {
            return s + self.offset;
        }
        let (sin, cos) = self.rotation.sin_cos();
        Vec2::new(cos * s.x + sin * s.y, -sin * s.x + cos * s.y) + self.offset
    }
}

impl Materials {
    /// The scene material index for a primitive's glTF material (`None`: the primitive has
    /// none, and gets the default material: OPAQUE, factor 1, single-sided, appended once).
    pub fn index_for(&mut self, material: Option<usize>) -> u32 {
        if let Some(m) = material {
            return m as u32;
        }
        if let Some(default) = self.default {
            return default;
        }
        self.list.push(Material {
            name: "default".to_owned(),
            alpha_mode: AlphaMode::Opaque,
            base_color_factor: [1.0; 4],
            base_color_texture: None,
            double_sided: false,
            transmission: 0.0,
            transmission_texture: false,
            volume: None,
            emissive: [0.0; 3],
        });
        self.uvs.push(UvSource {
            set: None,
            transform: UvTransform::IDENTITY,
        });
        let default = (self.list.len() - 1) as u32;
        self.default = Some(default);
        default
    }
}

/// Reads every material of the document. `slots[k]` is the glTF image index of scene texture
/// `k` (from the image stage); every base-colour image is among them.
pub(super) fn read(document: &gltf::Document, slots: &[usize]) -> Materials {
    let mut list = Vec::new();
    let mut uvs = Vec::new();
    for (i, material) in document.materials().enumerate() {
        let pbr = material.pbr_metallic_roughness();
        let alpha_mode = match material.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Mask => AlphaMode::Mask {
                cutoff: material.alpha_cutoff().unwrap_or(DEFAULT_CUTOFF),
            },
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        };
        let mut uv = UvSource {
            set: None,
            transform: UvTransform::IDENTITY,
        };
        let base_color_texture = pbr.base_color_texture().and_then(|info| {
            let texture = info.texture();
            let slot = slots
                .iter()
                .position(|&image| image == texture.source().index())?;
            let transform = info.texture_transform();
            let tex_coord = transform
                .as_ref()
                .and_then(|t| t.tex_coord())
                .unwrap_or(info.tex_coord());
            uv = UvSource {
                set: Some(tex_coord),
                transform: transform.map_or(UvTransform::IDENTITY, |t| UvTransform {
                    offset: Vec2::from(t.offset()),
                    rotation: t.rotation(),
                    scale: Vec2::from(t.scale()),
                }),
            };
            Some(TextureBinding {
                texture: slot,
                sampler: sampler(&texture.sampler()),
                tex_coord,
            })
        });
        list.push(Material {
            name: material
                .name()
                .map_or_else(|| format!("material {i}"), str::to_owned),
            alpha_mode,
            base_color_factor: pbr.base_color_factor(),
            base_color_texture,
            double_sided: material.double_sided(),
            transmission: material
                .transmission()
                .map_or(0.0, |t| t.transmission_factor()),
            transmission_texture: material
                .transmission()
                .is_some_and(|t| t.transmission_texture().is_some()),
            volume: material.volume().map(|v| Volume {
                thickness: v.thickness_factor(),
                attenuation_distance: v.attenuation_distance(),
                attenuation_color: v.attenuation_color(),
            }),
            emissive: {
                let strength = material.emissive_strength().unwrap_or(1.0);
                material.emissive_factor().map(|c| c * strength)
            },
        });
        uvs.push(uv);
    }
    Materials {
        list,
        uvs,
        default: None,
    }
}

/// A glTF sampler reduced to wrap modes and the alpha test's filter: `magFilter` `NEAREST`
/// gives [`Filter::Nearest`], `LINEAR` or unset gives [`Filter::Bilinear`] (`minFilter` and
/// mipmaps are not used: hit shaders sample level 0).
fn sampler(sampler: &gltf::texture::Sampler) -> Sampler {
    let wrap = |mode| match mode {
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
    };
    Sampler {
        wrap_s: wrap(sampler.wrap_s()),
        wrap_t: wrap(sampler.wrap_t()),
        filter: match sampler.mag_filter() {
            Some(gltf::texture::MagFilter::Nearest) => Filter::Nearest,
            _ => Filter::Bilinear,
        },
    }
}
