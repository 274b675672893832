//! The structs the CPU reference tracer and the trace shaders (`shade.wgsl`, `bvh.wgsl`) share, byte for byte.
//!
//! Each is `#[repr(C)]` + [`bytemuck::Pod`], with its size asserted at compile time and its
//! WGSL declaration and decode written beside it. WGSL's `vec3<f32>` is 16-byte aligned
//! and 12 bytes big, so every `[f32; 3]` here sits at a multiple of 16 with a 4-byte scalar
//! after it. `tests/integration/gpu_shaders.rs` checks the offsets against naga's layouter.

use bytemuck::{Pod, Zeroable};

/// One BVH node, 32 bytes.
///
/// ```wgsl
/// struct Node { min: vec3<f32>, first: u32, max: vec3<f32>, count: u32 }
/// ```
///
/// - `min`, `max`: the node's bounds, world space, metres.
/// - `count == 0`: an inner node; its children are nodes `first` and `first + 1` (the left
///   child first: traversal visits the nearer child first and the left one on a tie).
/// - `count > 0`: a leaf over triangles `first .. first + count` of the reordered arrays
///   ([`GpuTriangle`], [`GpuShade`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuNode {
    /// Lower corner.
    pub min: [f32; 3],
    /// First child (inner) or first triangle (leaf).
    pub first: u32,
    /// Upper corner.
    pub max: [f32; 3],
    /// Triangles in the leaf; 0 for an inner node.
    pub count: u32,
}
const _: () = assert!(std::mem::size_of::<GpuNode>() == 32);

/// Bit of [`GpuTriangle::flags`]: the triangle's material is `MASK`, so a candidate hit on
/// it runs the method's any-hit code. Without it the hit is accepted as opaque.
pub const TRIANGLE_MASKED: u32 = 1;

/// Bit of [`GpuTriangle::flags`]: the triangle's material is `BLEND`. Where the frame's
/// effects hold `blend` ([`super::effects::TraceEffects`]), a hit on it covers the pixel by
/// its alpha, and what lies behind shows through; otherwise it is opaque.
pub const TRIANGLE_BLEND: u32 = 2;

/// Bit of [`GpuTriangle::flags`]: the triangle's material transmits
/// (`KHR_materials_transmission`). Where the effects hold `transmission`, light passes
/// through it, tinted; otherwise it is opaque.
pub const TRIANGLE_TRANSMIT: u32 = 4;

/// One triangle as the ray-triangle test reads it, 48 bytes.
///
/// ```wgsl
/// struct Triangle { p0: vec3<f32>, flags: u32, e1: vec3<f32>, scene_triangle: u32, e2: vec3<f32>, pad: u32 }
/// ```
///
/// - `p0`: corner 0; `e1 = p1 - p0`, `e2 = p2 - p0`, rounded to f32 once on the CPU (metres).
///   Barycentric `u` weighs corner 1 and `v` corner 2, as Vulkan's hit attributes do.
/// - `flags`: [`TRIANGLE_MASKED`], [`TRIANGLE_BLEND`], [`TRIANGLE_TRANSMIT`] (the
///   material's kinds; the pipeline's effects decide which of them are honoured).
/// - `scene_triangle`: the index into `Scene::triangles` (the arrays are in BVH leaf order).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuTriangle {
    /// Corner 0.
    pub p0: [f32; 3],
    /// [`TRIANGLE_MASKED`], [`TRIANGLE_BLEND`], [`TRIANGLE_TRANSMIT`] bits.
    pub flags: u32,
    /// Corner 1 minus corner 0.
    pub e1: [f32; 3],
    /// Index into `Scene::triangles`.
    pub scene_triangle: u32,
    /// Corner 2 minus corner 0.
    pub e2: [f32; 3],
    /// Zero.
    pub pad: u32,
}
const _: () = assert!(std::mem::size_of::<GpuTriangle>() == 48);

/// [`GpuShade::omm`] of a triangle without micromap (not `MASK`, or a method without maps).
pub const OMM_NONE: i32 = i32::MIN;

/// What shading and the any-hit code read of a triangle, 48 bytes.
///
/// ```wgsl
/// struct Shade { uv0: vec2<f32>, uv1: vec2<f32>, uv2: vec2<f32>, material: u32, omm: i32, normal: vec3<f32>, pad: u32 }
/// ```
///
/// - `uv0..uv2`: the corners' base-colour UVs; the hit's UV is
///   `w·uv0 + u·uv1 + v·uv2` with `w = 1 - u - v`, evaluated left to right in f32.
/// - `material`: index into the [`GpuMaterial`] array.
/// - `omm`: the Vulkan micromap index: `>= 0` a map (index into the map table), `-1..=-4` a
///   special index (`-1 - state`), [`OMM_NONE`] none.
/// - `normal`: the unit geometric normal `normalize(e1 × e2)`, computed on the CPU.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuShade {
    /// UV of corner 0.
    pub uv0: [f32; 2],
    /// UV of corner 1.
    pub uv1: [f32; 2],
    /// UV of corner 2.
    pub uv2: [f32; 2],
    /// Material index.
    pub material: u32,
    /// Micromap index or special index.
    pub omm: i32,
    /// Unit geometric normal.
    pub normal: [f32; 3],
    /// Zero.
    pub pad: u32,
}
const _: () = assert!(std::mem::size_of::<GpuShade>() == 48);

/// [`GpuMaterial::flags`]: wrap along u in bits 0–1, along v in bits 2–3 (0 repeat, 1 clamp
/// to edge, 2 mirrored repeat).
pub const MATERIAL_WRAP_BITS: u32 = 2;
/// [`GpuMaterial::flags`]: bilinear alpha filtering (else nearest).
pub const MATERIAL_BILINEAR: u32 = 1 << 4;
/// [`GpuMaterial::flags`]: the material has an alpha texture at `alpha_offset` (else its
/// alpha is `constant_alpha` everywhere).
pub const MATERIAL_ALPHA_TEXTURE: u32 = 1 << 5;
/// [`GpuMaterial::flags`]: the material has a colour texture at `color_offset`.
pub const MATERIAL_COLOR_TEXTURE: u32 = 1 << 6;
/// [`GpuMaterial::flags`]: the material is `MASK` (its triangles carry [`TRIANGLE_MASKED`]).
pub const MATERIAL_MASK: u32 = 1 << 7;
/// [`GpuMaterial::flags`]: a bitmask of the alpha test sits at `bitmask_offset`.
pub const MATERIAL_BITMASK: u32 = 1 << 8;

/// A material, 64 bytes.
///
/// ```wgsl
/// struct Material { base_color: vec4<f32>, cutoff: f32, constant_alpha: f32, alpha_offset: u32,
///                   bitmask_offset: u32, color_offset: u32, width: u32, height: u32, flags: u32,
///                   tint: vec3<f32>, transmission: f32 }
/// ```
///
/// - `base_color`: `baseColorFactor`, linear RGBA.
/// - `cutoff`: `alphaCutoff`; `constant_alpha`: the alpha without texture.
/// - `*_offset`: word offsets into the data blob (`array<u32>`): `width·height` f32 alphas
///   (premultiplied by the factor, `bitcast<f32>`), `width·height` RGBA8 texels
///   (`unpack4x8unorm`-order bytes, red lowest), `ceil(width·height / 32)` bitmask words
///   (texel `k` at bit `k % 32` of word `k / 32`, set when its alpha `>= cutoff`).
/// - `width`, `height`: the base-colour texture's size in texels (alpha, colour and bitmask
///   share it).
/// - `flags`: `MATERIAL_*` bits.
/// - `transmission`: the share of the light that passes through the surface:
///   `KHR_materials_transmission`'s factor (0 without it) times `1 - 0.04`, the part glass
///   does not reflect ([`super::flat::GLASS_REFLECTANCE`]).
/// - `tint`: `KHR_materials_volume`'s attenuation over one crossing,
///   `attenuationColor^(thickness / attenuationDistance)` per channel, computed in f64 on the
///   CPU (white without a volume: a thin wall). Both tracers multiply the passing light by
///   the surface's albedo and then by this.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    /// `baseColorFactor`.
    pub base_color: [f32; 4],
    /// `alphaCutoff`.
    pub cutoff: f32,
    /// Alpha without a texture.
    pub constant_alpha: f32,
    /// Word offset of the alpha texels.
    pub alpha_offset: u32,
    /// Word offset of the bitmask.
    pub bitmask_offset: u32,
    /// Word offset of the RGBA8 texels.
    pub color_offset: u32,
    /// Texture width, texels.
    pub width: u32,
    /// Texture height, texels.
    pub height: u32,
    /// `MATERIAL_*` bits.
    pub flags: u32,
    /// The volume's attenuation over one crossing.
    pub tint: [f32; 3],
    /// The transmission factor.
    pub transmission: f32,
}
const _: () = assert!(std::mem::size_of::<GpuMaterial>() == 64);

/// The per-frame uniform: camera rays, sun, blob offsets, 128 bytes.
///
/// ```wgsl
/// struct Frame { origin: vec3<f32>, width: u32, corner: vec3<f32>, height: u32,
///                du: vec3<f32>, srgb_to_linear: u32, dv: vec3<f32>, linear_to_srgb: u32,
///                to_sun: vec3<f32>, ray_offset: f32, sky: vec3<f32>, sun_strength: f32,
///                ground: vec3<f32>, ambient: f32, map_table: u32, overlay: u32, lights: u32, light_count: u32 }
/// ```
///
/// Pixel `(x, y)` (row 0 at the top) shoots from `origin` along the unnormalised
/// `corner + du·(x + 0.5) + dv·(y + 0.5)`. `to_sun` is the unit direction toward the light;
/// shadow rays start `ray_offset` metres off the surface along its normal. `sky` and
/// `ground` are the linear colours of misses above and below the horizon. `srgb_to_linear` and
/// `linear_to_srgb` are word offsets of the two colour look-up tables in the blob
/// (256 f32 and 4096 u32 entries); `map_table` the word offset of the micromap table
/// ([`GpuMapEntry`] for `raw2`/`raw4`, [`GpuTreeEntry`] for the tree methods). `overlay`:
/// [`OVERLAY_OFF`] shades the image; [`OVERLAY_STATES`] colours each primary hit by what the
/// any-hit code decided instead (see [`OVERLAY_STATES`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuFrame {
    /// Camera position.
    pub origin: [f32; 3],
    /// Image width, pixels.
    pub width: u32,
    /// Direction through the top-left image corner.
    pub corner: [f32; 3],
    /// Image height, pixels.
    pub height: u32,
    /// Step per pixel to the right.
    pub du: [f32; 3],
    /// Word offset of the sRGB → linear table.
    pub srgb_to_linear: u32,
    /// Step per pixel down.
    pub dv: [f32; 3],
    /// Word offset of the linear → sRGB table.
    pub linear_to_srgb: u32,
    /// Unit vector toward the sun.
    pub to_sun: [f32; 3],
    /// Shadow-ray offset, metres.
    pub ray_offset: f32,
    /// Linear sky colour.
    pub sky: [f32; 3],
    /// Sun's contribution at normal incidence.
    pub sun_strength: f32,
    /// Linear colour of misses below the horizon.
    pub ground: [f32; 3],
    /// Ambient term.
    pub ambient: f32,
    /// Word offset of the micromap table.
    pub map_table: u32,
    /// [`OVERLAY_OFF`] or [`OVERLAY_STATES`].
    pub overlay: u32,
    /// Word offset of the light table ([`GpuLight`] records) in the blob, where the
    /// effects hold `lights` (else 0, and the sun above lights the frame).
    pub lights: u32,
    /// Lights in the table.
    pub light_count: u32,
}
const _: () = assert!(std::mem::size_of::<GpuFrame>() == 128);

/// One entry of the micromap table, 8 bytes: where map `i` starts in the blob and its level.
///
/// ```wgsl
/// // two consecutive u32 words of the blob at map_table + 2·i
/// let word_offset = blob[map_table + 2u * i]; let level = blob[map_table + 2u * i + 1u];
/// ```
///
/// The map's states are packed as in `micromap::raw`: micro-triangle `k` at bits
/// `[k·b, k·b + b)` of the map, bit `j` at bit `j % 32` of word `word_offset + j / 32`, with
/// `b` the method's bits per state, or 2 where the level word has [`MAP_FOUR_STATE`] (a BLEND
/// coverage map in a 2-state method's table). The level is `level & MAP_LEVEL_MASK`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct GpuMapEntry {
    /// Word offset of the packed states.
    pub word_offset: u32,
    /// Subdivision level.
    pub level: u32,
}
const _: () = assert!(std::mem::size_of::<GpuMapEntry>() == 8);

/// [`GpuMapEntry::level`]: the bits that hold the level.
pub const MAP_LEVEL_MASK: u32 = 0xffff;
/// [`GpuMapEntry::level`]: the map holds 4-state states whatever the method's format (a BLEND
/// coverage map, `crate::scene::blend_bake`).
pub const MAP_FOUR_STATE: u32 = 1 << 16;

/// [`GpuFrame::overlay`]: shaded image (Lambert, sun shadow rays).
pub const OVERLAY_OFF: u32 = 0;
/// [`GpuFrame::overlay`]: the debug view of the any-hit decisions. No shading and no shadow
/// rays: each pixel gets the colour (linear RGB, then the sRGB table) of its primary ray's
/// closest accepted hit:
///
/// | hit | constant | colour |
/// | --- | --- | --- |
/// | none (sky or ground) | [`OVERLAY_MISS`] | dark grey |
/// | opaque geometry (`OPAQUE`/`BLEND`, or any triangle under `opaque`) | [`OVERLAY_GEOMETRY`] | grey |
/// | `MASK`, micromap state opaque | [`OVERLAY_KNOWN_OPAQUE`] | green |
/// | `MASK`, unknown state, texture fallback passed (`raw4`, `tree4*`) | [`OVERLAY_FALLBACK`] | yellow |
/// | `MASK`, texture or bitmask test passed (`texture`, `bitmask`) | [`OVERLAY_TESTED`] | white |
///
/// then, if the primary ray skipped candidates on its way, mixed half and half
/// (`0.5·c + 0.5·tint` per component) with [`OVERLAY_SKIPPED_TRANSPARENT`] (blue) when it
/// skipped a known transparent micro-triangle, and then with [`OVERLAY_SKIPPED_TESTED`] (red)
/// when a texture test (the fallback, or the `texture`/`bitmask` method) rejected one. The
/// counters then count primary rays only.
pub const OVERLAY_STATES: u32 = 1;
/// [`GpuFrame::overlay`]: each pixel holds `scene_triangle + 1` of its primary ray's closest
/// accepted hit (the method's any-hit decides, as in the shaded image), `0` on a miss; a raw
/// `u32`, not a colour. No shading and no shadow rays. Picking tests read it against
/// [`crate::trace::TraceScene::primary_hit`].
pub const OVERLAY_TRIANGLES: u32 = 2;
/// Overlay colour: the primary ray hit nothing.
pub const OVERLAY_MISS: [f32; 3] = [0.0625, 0.0625, 0.0625];
/// Overlay colour: opaque geometry (no alpha test ran).
pub const OVERLAY_GEOMETRY: [f32; 3] = [0.25, 0.25, 0.25];
/// Overlay colour: a known opaque micro-triangle.
pub const OVERLAY_KNOWN_OPAQUE: [f32; 3] = [0.0, 0.75, 0.0];
/// Overlay colour: an unknown micro-triangle whose texture fallback passed.
pub const OVERLAY_FALLBACK: [f32; 3] = [1.0, 0.75, 0.0];
/// Overlay colour: the texture (or bitmask) test passed, no micromap.
pub const OVERLAY_TESTED: [f32; 3] = [1.0, 1.0, 1.0];
/// Overlay tint: the ray skipped a known transparent micro-triangle.
pub const OVERLAY_SKIPPED_TRANSPARENT: [f32; 3] = [0.0, 0.25, 1.0];
/// Overlay tint: a texture test rejected a candidate of the ray.
pub const OVERLAY_SKIPPED_TESTED: [f32; 3] = [1.0, 0.0, 0.0];

/// Words per [`GpuTreeEntry`] in the map table.
pub const TREE_ENTRY_WORDS: u32 = 8;
/// [`GpuTreeEntry::flags`]: the complete top levels `k` of a level-order tree (bits 0–3).
pub const TREE_FULL_MASK: u32 = 0xf;
/// [`GpuTreeEntry::flags`]: the level-order tree fell back to the raw array (its states are
/// at `values`, `bits_per_state` bits each, no nodes).
pub const TREE_RAW: u32 = 1 << 4;
/// [`GpuTreeEntry::flags`]: the child-rank map is uniform; its one state is in bits
/// [`TREE_STATE_SHIFT`]`..+2` of `flags` (no sections).
pub const TREE_UNIFORM: u32 = 1 << 5;
/// [`GpuTreeEntry::flags`]: where a uniform child-rank map's state starts (2 bits).
pub const TREE_STATE_SHIFT: u32 = 8;

/// One entry of the succinct-tree map table (`tree*` methods), 32 bytes = 8 blob words at
/// `map_table + 8·i`, where `i` is the triangle's micromap index.
///
/// ```wgsl
/// struct TreeEntry { nodes: u32, values: u32, directory: u32, node_bits: u32,
///                    ones: u32, level: u32, bits_per_state: u32, flags: u32 }
/// ```
///
/// The tree of map `i` is stored in up to three sections, each starting on a blob word, with
/// the bits of [`crate::micromap::succinct`]'s serialized layouts (`to_bits`) cut at the
/// section borders and otherwise unchanged: bit `j` of a section is bit `j % 32` of its word
/// `j / 32` (the `u64` words of `BitVec` split low half first).
///
/// | field | `tree2`, `tree4`: talk ([`Talk`]) | `tree2-lo`, `tree4-lo`: level-order ([`LevelOrder`]) | `tree2-cr`, `tree4-cr`: child-rank ([`ChildRank`]) |
/// | --- | --- | --- | --- |
/// | `nodes` | word offset of the preorder node bits (`1` internal) | word offset of the stored node bits, depths `k..L`, level order | word offset of the `4^t` top records, one word each (0 for raw and uniform) |
/// | `values` | word offset of the leaf values, preorder | word offset of the leaf values, level order (raw fallback: all `4^L` states) | word offset of the records: the 4 uniform records, then the `n` deep ones, one word each (raw fallback: all `4^L` states; uniform: 0) |
/// | `directory` | 0 | word offset of the rank directory, one `u64` (2 words, low first) per 256 node bits, when `node_bits > 64`; else 0 | 0 |
/// | `node_bits` | `tree_len` | stored node bits `n` (0 for the raw fallback) | `t`, the top depth (0 for raw and uniform) |
/// | `ones` | internal nodes | internal stored nodes (`rank1(n)`) | `n`, the deep records |
/// | `level` | the map's level `L` | the same | the same |
/// | `bits_per_state` | `b`: 1 (2-state) or 2 (4-state) | the same | the same |
/// | `flags` | 0 | `k` in [`TREE_FULL_MASK`], [`TREE_RAW`] | 0, [`TREE_RAW`], or [`TREE_UNIFORM`] with the state at [`TREE_STATE_SHIFT`] |
///
/// A child-rank record word is the CPU record unchanged (LSB first: child flags `i0..i3` in
/// bits 0–3, leaf states `s0..s3` in bits 4–11, the rank `R` in bits 12–31); internal child
/// `c` of a record is word `values + 4 + R + popcount(i_0..i_{c-1})`.
///
/// Sizes: the talk's tree takes `ceil(tree_len / 32) + ceil(leaves·b / 32)` words, the
/// level-order one `ceil(n / 32) + ceil(leaves·b / 32) + 2·ceil(n / 256)` (directory only
/// when `n > 64`), or `ceil(4^L·b / 32)` for the raw fallback: the serialized bits plus at
/// most 31 bits of padding per section (the level-order header, flag and `k`, moves into
/// `flags`). The child-rank tree takes `4^t + 4 + n` words (its serialized records plus
/// the 4 uniform records; header in the entry), the raw fallback `ceil(4^L·b / 32)`, a
/// uniform map none. Look-up costs: the talk's O(node bits before the leaf) bit reads;
/// level-order at most `L - k` steps of two node words, one directory entry and two
/// `countOneBits`; child-rank one index, then at most `L - t` record loads (a uniform map:
/// none).
///
/// [`ChildRank`]: crate::micromap::succinct::ChildRank
/// [`Talk`]: crate::micromap::succinct::Talk
/// [`LevelOrder`]: crate::micromap::succinct::LevelOrder
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct GpuTreeEntry {
    /// Word offset of the node bits.
    pub nodes: u32,
    /// Word offset of the leaf values (or raw states).
    pub values: u32,
    /// Word offset of the rank directory, or 0.
    pub directory: u32,
    /// Node bits stored.
    pub node_bits: u32,
    /// Internal nodes among them.
    pub ones: u32,
    /// Subdivision level.
    pub level: u32,
    /// 1 or 2.
    pub bits_per_state: u32,
    /// [`TREE_FULL_MASK`], [`TREE_RAW`], [`TREE_UNIFORM`].
    pub flags: u32,
}
const _: () = assert!(std::mem::size_of::<GpuTreeEntry>() == 4 * TREE_ENTRY_WORDS as usize);

/// The counters of one frame, 32 bytes; the WGSL buffer is `array<atomic<u32>, 8>`.
///
/// - `rays`: rays traced (primary, continued through layers, and shadow).
/// - `any_hits`: candidate hits on `MASK` triangles for which the method's any-hit code ran
///   (0 for `opaque`, which treats them as opaque; for `raw2`/`raw4`, the micromap look-ups),
///   plus those on layered (`BLEND`, transmissive) triangles.
/// - `fallbacks`: any-hits whose micromap state was unknown, so the texture test ran.
/// - `texture_tests`: alpha-texture (or bitmask) look-ups in all, the layered any-hits'
///   included.
/// - `layers`: layered surfaces that primary rays composited (each one continues the ray).
/// - `layer_any_hits`: the any-hits on layered triangles among `any_hits`.
/// - `layer_known`: of those on `BLEND` triangles, the ones a coverage map decided (alpha
///   known to be 0 or 1: no texture read; [`crate::scene::blend_bake`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable, serde::Serialize)]
pub struct Counters {
    /// Rays traced.
    pub rays: u32,
    /// Any-hit invocations.
    pub any_hits: u32,
    /// Texture fallbacks after an unknown micromap state.
    pub fallbacks: u32,
    /// Texture or bitmask look-ups.
    pub texture_tests: u32,
    /// Layered surfaces composited by primary rays.
    pub layers: u32,
    /// Any-hits on layered triangles.
    pub layer_any_hits: u32,
    /// Blended any-hits decided by a coverage map.
    pub layer_known: u32,
    /// Zero.
    #[serde(skip)]
    pub pad: u32,
}
const _: () = assert!(std::mem::size_of::<Counters>() == 32);

/// [`GpuLight::kind`]: a directional light (`position` holds the unit vector toward it).
pub const LIGHT_DIRECTIONAL: u32 = 0;
/// [`GpuLight::kind`]: a point light.
pub const LIGHT_POINT: u32 = 1;
/// [`GpuLight::kind`]: a spot light.
pub const LIGHT_SPOT: u32 = 2;
/// Words per [`GpuLight`] in the blob.
pub const LIGHT_WORDS: u32 = 16;

/// One `KHR_lights_punctual` light as both tracers read it, 64 bytes = 16 blob words at
/// `frame.lights + 16·i` (read word by word, `bitcast<f32>` for the floats):
///
/// ```wgsl
/// // position: vec3 (words 0-2), kind (3), color: vec3 (4-6), range (7),
/// // direction: vec3 (8-10), spot_scale (11), spot_offset (12), 3 zero words
/// ```
///
/// - `position`: a point or spot light's world position; for a directional light the unit
///   vector toward it (minus the direction it shines).
/// - `color`: linear RGB × intensity × the exposure (`trace::lights`): what the light adds
///   at normal incidence at 1 m (any distance for a directional light).
/// - `range`: glTF's `range` (0: infinite); the influence fades as
///   `clamp(1 - (d / range)^4, 0, 1)` times the inverse square `1 / d²`.
/// - `direction`: the unit direction a spot light shines.
/// - `spot_scale`, `spot_offset`: glTF's cone terms, `1 / max(0.001, cos inner - cos outer)`
///   and `-cos outer · scale`, computed in f64; the cone factor is
///   `clamp(cos θ · scale + offset, 0, 1)²`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    /// Position, or the unit vector toward a directional light.
    pub position: [f32; 3],
    /// [`LIGHT_DIRECTIONAL`], [`LIGHT_POINT`] or [`LIGHT_SPOT`].
    pub kind: u32,
    /// Colour × intensity × exposure.
    pub color: [f32; 3],
    /// Range, 0 for infinite.
    pub range: f32,
    /// A spot light's direction.
    pub direction: [f32; 3],
    /// Cone scale.
    pub spot_scale: f32,
    /// Cone offset.
    pub spot_offset: f32,
    /// Zero.
    pub pad: [u32; 3],
}
const _: () = assert!(std::mem::size_of::<GpuLight>() == 4 * LIGHT_WORDS as usize);
