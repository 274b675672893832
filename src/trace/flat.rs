//! [`TraceScene`]: a scene, a method and (for the micromap methods) a bake, flattened into
//! the arrays that the CPU reference tracer and the trace shaders (`bvh.wgsl`, `shade.wgsl`) both read.
//!
//! | array | element | bytes each | indexed by |
//! | --- | --- | ---: | --- |
//! | `nodes` | [`GpuNode`] | 32 | node |
//! | `triangles` | [`GpuTriangle`] | 48 | position in BVH leaf order |
//! | `shades` | [`GpuShade`] | 48 | the same position |
//! | `materials` | [`GpuMaterial`] | 48 | material |
//! | `blob` | `u32` | 4 | word offsets held by the others |
//!
//! The blob holds, in order: the two colour tables (256 f32 sRGB → linear values, 4096
//! linear → sRGB bytes), per texture the RGBA8 texels, per `MASK` material what the method
//! reads (the premultiplied f32 alphas for `texture` and `raw4`, the bitmask for `bitmask`),
//! then for `raw2`/`raw4` the map table ([`GpuMapEntry`] per map) and the packed maps, each
//! starting on a word; for the `tree*` methods the table of [`GpuTreeEntry`]s and each map's
//! succinct tree in sections ([`super::trees`]).

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use glam::Vec3;

use super::bvh::{Bvh, BvhStats, STACK_SIZE};
use super::camera::{Camera, DEFAULT_SUN_DIRECTION};
use super::effects::{EFFECT_BLEND, EFFECT_LIGHTS, TraceEffects};
use super::layout::*;
use super::method::Method;
use super::{TraceError, check_size};
use crate::micromap::alpha::{Filter, Wrap};
use crate::micromap::micromaps::{Micromaps, OmmIndex};
use crate::micromap::raw::RawMicromap;
use crate::micromap::state::Format;
use crate::scene::{AlphaMode, Scene};

/// Bytes of what a method reads beyond the geometry, per kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct MethodMemory {
    /// The f32 alpha texels of the `MASK` materials (`texture`, and `raw4`'s fallback).
    pub alpha_texels: u64,
    /// The 1-bit-per-texel masks (`bitmask`).
    pub bitmask: u64,
    /// The packed micromaps plus their table (`raw2`, `raw4`: 8 bytes per map), or the
    /// packed succinct trees plus theirs (`tree*`: 32 bytes per map, [`GpuTreeEntry`]).
    pub micromaps: u64,
    /// The per-triangle micromap indices (4 bytes per `MASK` triangle for the micromap
    /// methods, and per `BLEND` triangle where blend maps are packed).
    pub micromap_indices: u64,
    /// Of `micromaps`, the packed states of the `BLEND` coverage maps.
    #[serde(default)]
    pub blend_maps: u64,
}

impl MethodMemory {
    /// All of it.
    pub fn total(&self) -> u64 {
        self.alpha_texels + self.bitmask + self.micromaps + self.micromap_indices
    }
}

/// What belongs to the scene and not to a method: the BVH, the triangles in its leaf order,
/// their shading data, the bounds and the sun. Built once per scene
/// ([`TraceGeometry::new`]) and shared (`Arc`) by every method's [`TraceScene`], so
/// switching method or rebaking never builds the BVH again.
#[derive(Clone, Debug)]
pub struct TraceGeometry {
    /// Distinguishes geometries for caches (a counter, never reused in a process).
    pub id: u64,
    /// BVH nodes, root first.
    pub nodes: Vec<GpuNode>,
    /// Triangles in BVH leaf order (`TRIANGLE_MASKED` set on `MASK` materials).
    pub triangles: Vec<GpuTriangle>,
    /// Shading data, same order, with `omm` = [`OMM_NONE`] (each method sets its own).
    pub shades: Vec<GpuShade>,
    /// World bounds of the scene.
    pub bounds: (Vec3, Vec3),
    /// Unit vector toward the sun.
    pub to_sun: Vec3,
    /// The BVH's statistics.
    pub bvh: BvhStats,
}

/// The flattened scene for one method: the shared [`TraceGeometry`] plus what the method
/// reads (materials with their offsets, the blob, each triangle's micromap index). Immutable
/// once built.
#[derive(Clone, Debug)]
pub struct TraceScene {
    /// The method the arrays were built for.
    pub method: Method,
    /// The effects simulated (what the scene calls for, unless chosen otherwise).
    pub effects: TraceEffects,
    /// The scene's BVH and triangles, shared between methods.
    pub geometry: Arc<TraceGeometry>,
    /// Shading data in BVH leaf order: the geometry's, with this method's micromap indices.
    pub shades: Vec<GpuShade>,
    /// Materials.
    pub materials: Vec<GpuMaterial>,
    /// Texels, tables and maps.
    pub blob: Vec<u32>,
    /// Word offset of the map table in the blob (0 when there are no maps).
    pub map_table: u32,
    /// Word offset of the sRGB → linear table.
    pub srgb_to_linear: u32,
    /// Word offset of the linear → sRGB table.
    pub linear_to_srgb: u32,
    /// Word offset of the light table (`lights` effect), 0 without.
    pub light_table: u32,
    /// Lights in it.
    pub light_count: u32,
    /// What the method reads.
    pub memory: MethodMemory,
}

/// Wrap mode → its 2-bit code in [`GpuMaterial::flags`].
fn wrap_code(w: Wrap) -> u32 {
    match w {
        Wrap::Repeat => 0,
        Wrap::ClampToEdge => 1,
        Wrap::MirroredRepeat => 2,
    }
}

/// The sRGB transfer function, decode.
fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The sRGB transfer function, encode.
fn linear_to_srgb(c: f64) -> f64 {
    if c <= 0.0031308 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// The share of light a transmissive surface reflects rather than lets through: the
/// Fresnel reflectance of glass at normal incidence (IOR 1.5, glTF's default,
/// `((1.5 - 1) / (1.5 + 1))² = 0.04`), shaded as the surface's own colour, so that clear glass
/// stays faintly visible. [`GpuMaterial::transmission`] holds the factor times `1 - 0.04`.
pub const GLASS_REFLECTANCE: f64 = 0.04;

/// A volume's attenuation over one crossing of its thickness (Beer–Lambert):
/// `attenuationColor^(thickness / attenuationDistance)` per channel, in f64; white without a
/// volume, a zero thickness (thin-walled) or an infinite distance.
fn volume_tint(volume: Option<crate::scene::Volume>) -> [f32; 3] {
    let Some(v) = volume else {
        return [1.0; 3];
    };
    let (d, x) = (v.attenuation_distance as f64, v.thickness as f64);
    if !(d.is_finite() && d > 0.0 && x.is_finite() && x > 0.0) {
        return [1.0; 3];
    }
    v.attenuation_color
        .map(|c| (c as f64).clamp(0.0, 1.0).powf(x / d) as f32)
}

fn offset(blob: &[u32]) -> Result<u32, TraceError> {
    u32::try_from(blob.len()).map_err(|_| TraceError::TooLarge("texels and maps"))
}

impl TraceGeometry {
    /// The BVH and triangles of `scene`. Cost: the BVH build (O(n log n), binned SAH) and
    /// 176 bytes per triangle; [`super::bvh::builds_on_this_thread`] counts the builds.
    pub fn new(scene: &Scene) -> Result<Arc<TraceGeometry>, TraceError> {
        static NEXT_ID: AtomicU64 = AtomicU64::new(1);
        let bounds = scene
            .bounds()
            .ok_or_else(|| TraceError::EmptyScene(scene.name.clone()))?;
        if u32::try_from(scene.triangles.len()).is_err() {
            return Err(TraceError::TooLarge("triangles"));
        }
        // Each material's kinds as triangle flags (the pipeline's effects pick which count).
        let material_flags: Vec<u32> = scene
            .materials
            .iter()
            .map(|m| {
                let kind = match m.alpha_mode {
                    AlphaMode::Mask { .. } => TRIANGLE_MASKED,
                    AlphaMode::Blend => TRIANGLE_BLEND,
                    AlphaMode::Opaque => 0,
                };
                kind | if m.transmits() { TRIANGLE_TRANSMIT } else { 0 }
            })
            .collect();
        let corners: Vec<[Vec3; 3]> = scene.triangles.iter().map(|t| t.positions).collect();
        let bvh = Bvh::build(&corners);
        let stats = bvh
            .validate(&corners)
            .map_err(|_| TraceError::TooDeep(bvh.depth))?;
        if bvh.depth >= STACK_SIZE {
            return Err(TraceError::TooDeep(bvh.depth));
        }
        let mut triangles = Vec::with_capacity(bvh.order.len());
        let mut shades = Vec::with_capacity(bvh.order.len());
        for &t in &bvh.order {
            let tri = &scene.triangles[t as usize];
            let [p0, p1, p2] = tri.positions;
            let (e1, e2) = (p1 - p0, p2 - p0);
            let flags = material_flags
                .get(tri.material as usize)
                .copied()
                .unwrap_or(0);
            triangles.push(GpuTriangle {
                p0: p0.to_array(),
                flags,
                e1: e1.to_array(),
                scene_triangle: t,
                e2: e2.to_array(),
                pad: 0,
            });
            let n = e1.as_dvec3().cross(e2.as_dvec3());
            let normal = if n.length() > 0.0 {
                n.normalize().as_vec3()
            } else {
                Vec3::Y
            };
            shades.push(GpuShade {
                uv0: tri.uvs[0].to_array(),
                uv1: tri.uvs[1].to_array(),
                uv2: tri.uvs[2].to_array(),
                material: tri.material,
                omm: OMM_NONE,
                normal: normal.to_array(),
                pad: 0,
            });
        }
        let to_sun = -scene
            .sun()
            .filter(|d| d.is_finite() && d.length() > 0.0)
            .unwrap_or(DEFAULT_SUN_DIRECTION)
            .normalize();
        Ok(Arc::new(TraceGeometry {
            id: NEXT_ID.fetch_add(1, Ordering::Relaxed),
            nodes: bvh.nodes,
            triangles,
            shades,
            bounds,
            to_sun,
            bvh: stats,
        }))
    }

    /// Bytes of the geometry (nodes, triangles, shading data).
    pub fn bytes(&self) -> u64 {
        (32 * self.nodes.len() + 48 * (self.triangles.len() + self.shades.len())) as u64
    }
}

impl TraceScene {
    /// Flattens `scene` for `method`. `micromaps` must be a bake of this scene in the
    /// method's format when the method reads micromaps (`raw2`, `raw4`), and is ignored
    /// otherwise.
    ///
    /// Cost: the BVH build ([`TraceGeometry::new`]) plus [`TraceScene::with_geometry`]. To
    /// flatten several methods or bakes of one scene, build the geometry once and call that.
    pub fn new(
        scene: &Scene,
        method: Method,
        micromaps: Option<&Micromaps>,
    ) -> Result<TraceScene, TraceError> {
        method.check()?;
        TraceScene::with_geometry(TraceGeometry::new(scene)?, scene, method, micromaps)
    }

    /// Flattens what `method` reads of `scene` over `geometry` (which must be
    /// [`TraceGeometry::new`] of this scene). Cost: a copy of the texels the method reads, of
    /// its maps and of the shading data (48 bytes a triangle); no BVH build.
    pub fn with_geometry(
        geometry: Arc<TraceGeometry>,
        scene: &Scene,
        method: Method,
        micromaps: Option<&Micromaps>,
    ) -> Result<TraceScene, TraceError> {
        let effects = TraceEffects::of(scene);
        TraceScene::with_effects(geometry, scene, method, micromaps, None, effects)
    }

    /// [`TraceScene::with_geometry`] simulating `effects` rather than what the scene calls
    /// for. A layered effect uploads what it reads: the alpha texels of the `BLEND`
    /// materials for `blend`. `blend_maps`, the bake's coverage maps of the `BLEND` triangles
    /// ([`crate::scene::blend_bake`]), are packed after the `MASK` maps when the method reads
    /// micromaps and the effects blend (4-state maps in every method's table: a tree entry
    /// carries its bits per state, a raw entry of a 2-state table is marked
    /// [`MAP_FOUR_STATE`]): a blended hit on a known micro-triangle then reads no texture.
    pub fn with_effects(
        geometry: Arc<TraceGeometry>,
        scene: &Scene,
        method: Method,
        micromaps: Option<&Micromaps>,
        blend_maps: Option<&Micromaps>,
        effects: TraceEffects,
    ) -> Result<TraceScene, TraceError> {
        method.check()?;
        if geometry.triangles.len() != scene.triangles.len() {
            return Err(TraceError::Geometry(format!(
                "the geometry has {} triangles, the scene '{}' {}",
                geometry.triangles.len(),
                scene.name,
                scene.triangles.len()
            )));
        }
        let mut memory = MethodMemory::default();

        let mut blob: Vec<u32> = Vec::new();
        let srgb_to_linear_at = offset(&blob)?;
        blob.extend((0..256).map(|i| (srgb_to_linear(i as f64 / 255.0) as f32).to_bits()));
        let linear_to_srgb_at = offset(&blob)?;
        blob.extend((0..4096).map(|i| (linear_to_srgb(i as f64 / 4095.0) * 255.0).round() as u32));

        // Colour texels, once per texture.
        let mut color_offsets: HashMap<usize, u32> = HashMap::new();
        let mut materials = Vec::with_capacity(scene.materials.len());
        for (m, material) in scene.materials.iter().enumerate() {
            let mut g = GpuMaterial {
                base_color: material.base_color_factor,
                cutoff: 0.5,
                constant_alpha: material.base_color_factor[3],
                ..GpuMaterial::default()
            };
            let masked = if let AlphaMode::Mask { cutoff } = material.alpha_mode {
                g.cutoff = cutoff;
                g.flags |= MATERIAL_MASK;
                true
            } else {
                false
            };
            let blended = material.alpha_mode == AlphaMode::Blend && effects.has(EFFECT_BLEND);
            g.transmission =
                (material.transmission.clamp(0.0, 1.0) as f64 * (1.0 - GLASS_REFLECTANCE)) as f32;
            g.tint = volume_tint(material.volume);
            if let Some(binding) = material.base_color_texture {
                let texture = &scene.textures[binding.texture];
                g.width = texture.width;
                g.height = texture.height;
                g.flags |= wrap_code(binding.sampler.wrap_s)
                    | (wrap_code(binding.sampler.wrap_t) << MATERIAL_WRAP_BITS);
                if binding.sampler.filter == Filter::Bilinear {
                    g.flags |= MATERIAL_BILINEAR;
                }
                g.flags |= MATERIAL_COLOR_TEXTURE;
                g.color_offset = match color_offsets.get(&binding.texture) {
                    Some(&at) => at,
                    None => {
                        let at = offset(&blob)?;
                        blob.extend(texture.rgba8.iter().map(|&p| u32::from_le_bytes(p)));
                        color_offsets.insert(binding.texture, at);
                        at
                    }
                };
                if let (true, Some(source)) = (masked || blended, scene.alpha_source(m)) {
                    g.flags |= MATERIAL_ALPHA_TEXTURE;
                    if blended || method.reads_alpha_texels() {
                        g.alpha_offset = offset(&blob)?;
                        blob.extend(source.texels.view().iter().map(f32::to_bits));
                        memory.alpha_texels += 4 * source.texels.len() as u64;
                    }
                    if masked && method.reads_bitmask() {
                        g.flags |= MATERIAL_BITMASK;
                        g.bitmask_offset = offset(&blob)?;
                        let mut words = vec![0u32; source.texels.len().div_ceil(32)];
                        for (k, a) in source.texels.view().iter().enumerate() {
                            if a >= g.cutoff {
                                words[k / 32] |= 1 << (k % 32);
                            }
                        }
                        memory.bitmask += 4 * words.len() as u64;
                        blob.extend(words);
                    }
                }
            }
            materials.push(g);
        }

        // Micromaps: the table, then the maps (the MASK ones, then the BLEND ones).
        let mut omm_of_triangle = vec![OMM_NONE; scene.triangles.len()];
        let mut map_table = 0;
        if let Some(format) = method.micromap_format() {
            let needs = |needs: String| TraceError::Micromaps { method, needs };
            let maps = micromaps.ok_or_else(|| needs(format!("a {format:?} bake of the scene")))?;
            if let Some(got) = maps.format().filter(|&f| f != format) {
                return Err(needs(format!("{format:?} micromaps, got {got:?}")));
            }
            let empty = Micromaps::default();
            let blend = match blend_maps {
                Some(b) if effects.has(EFFECT_BLEND) => b,
                _ => &empty,
            };
            if let Some(got) = blend.format().filter(|&f| f != Format::FourState) {
                return Err(needs(format!("4-state blend maps, got {got:?}")));
            }
            let all: Vec<&RawMicromap> = maps.maps.iter().chain(&blend.maps).collect();
            map_table = offset(&blob)?;
            let table_at = blob.len();
            if let Some(layout) = method.tree_layout() {
                let stride = TREE_ENTRY_WORDS as usize;
                blob.resize(table_at + stride * all.len(), 0);
                for (i, map) in all.iter().enumerate() {
                    let entry = super::trees::pack_tree(map, layout, &mut blob)?;
                    let at = table_at + stride * i;
                    blob[at..at + stride].copy_from_slice(bytemuck::cast_slice(&[entry]));
                }
            } else {
                blob.resize(table_at + 2 * all.len(), 0);
                for (i, map) in all.iter().enumerate() {
                    let at = offset(&blob)?;
                    blob[table_at + 2 * i] = at;
                    // A 4-state map (a blend map) in a 2-state table says so.
                    let four = map.format() == Format::FourState && format == Format::TwoState;
                    blob[table_at + 2 * i + 1] =
                        map.level().get() | if four { MAP_FOUR_STATE } else { 0 };
                    let bytes = map.as_bytes();
                    blob.extend(bytes.chunks(4).map(|c| {
                        let mut w = [0u8; 4];
                        w[..c.len()].copy_from_slice(c);
                        u32::from_le_bytes(w)
                    }));
                }
            }
            memory.micromaps = 4 * (blob.len() - table_at) as u64;
            // The blend maps' indices follow the MASK maps'.
            let blend_entries = blend.entries.iter().map(|e| (e, maps.maps.len(), blend));
            for (entry, first, maps) in maps
                .entries
                .iter()
                .map(|e| (e, 0, maps))
                .chain(blend_entries)
            {
                let slot = omm_of_triangle
                    .get_mut(entry.triangle as usize)
                    .ok_or_else(|| {
                        needs(format!(
                            "micromaps of this scene (entry for triangle {} past its {} triangles)",
                            entry.triangle,
                            scene.triangles.len()
                        ))
                    })?;
                *slot = match entry.index {
                    OmmIndex::Map(m) if (m as usize) < maps.maps.len() => {
                        (first + m as usize) as i32
                    }
                    OmmIndex::Map(m) => {
                        return Err(needs(format!("map {m}, which the bake lacks")));
                    }
                    OmmIndex::Special(s) => s.value(),
                };
            }
            memory.micromap_indices = 4 * (maps.entries.len() + blend.entries.len()) as u64;
            memory.blend_maps = blend.maps.iter().map(|m| m.as_bytes().len() as u64).sum();
        }

        // The light table, for the lights effect.
        let (mut light_table, mut light_count) = (0, 0);
        if effects.has(EFFECT_LIGHTS) {
            let lights = super::lights::light_table(scene);
            light_table = offset(&blob)?;
            light_count = lights.len() as u32;
            blob.extend_from_slice(bytemuck::cast_slice(&lights));
        }

        let shades = geometry
            .shades
            .iter()
            .zip(&geometry.triangles)
            .map(|(shade, tri)| GpuShade {
                omm: if tri.flags & (TRIANGLE_MASKED | TRIANGLE_BLEND) != 0 {
                    omm_of_triangle[tri.scene_triangle as usize]
                } else {
                    OMM_NONE
                },
                ..*shade
            })
            .collect();
        Ok(TraceScene {
            method,
            effects,
            geometry,
            shades,
            materials,
            blob,
            map_table,
            srgb_to_linear: srgb_to_linear_at,
            linear_to_srgb: linear_to_srgb_at,
            light_table,
            light_count,
            memory,
        })
    }

    /// The camera that frames the scene (see [`Camera::framing`]).
    pub fn default_camera(&self) -> Camera {
        Camera::framing(self.geometry.bounds.0, self.geometry.bounds.1)
    }

    /// The frame uniform for `camera` at `width × height` pixels.
    pub fn frame(&self, camera: &Camera, width: u32, height: u32) -> Result<GpuFrame, TraceError> {
        check_size(width, height)?;
        camera.check()?;
        let [origin, corner, du, dv] = camera.basis(width, height);
        let (lo, hi) = self.geometry.bounds;
        let diagonal = (hi - lo).length();
        Ok(GpuFrame {
            origin,
            width,
            corner,
            height,
            du,
            srgb_to_linear: self.srgb_to_linear,
            dv,
            linear_to_srgb: self.linear_to_srgb,
            to_sun: self.geometry.to_sun.to_array(),
            ray_offset: (diagonal * 1e-4).max(1e-5),
            sky: [0.45, 0.62, 0.9],
            sun_strength: super::lights::BRIGHTEST as f32,
            ground: [0.18, 0.16, 0.14],
            ambient: 0.22,
            map_table: self.map_table,
            overlay: OVERLAY_OFF,
            lights: self.light_table,
            light_count: self.light_count,
        })
    }

    /// Bytes of the geometry (nodes, triangles, shading data, materials).
    pub fn geometry_bytes(&self) -> u64 {
        self.geometry.bytes() + 48 * self.materials.len() as u64
    }
}
