// The scene arrays, bind group 0: the WGSL side of `trace::layout` (see the Rust docs there
// for every field's meaning and units). Read-only in every pipeline.

struct Node { min: vec3<f32>, first: u32, max: vec3<f32>, count: u32 }

struct Triangle { p0: vec3<f32>, flags: u32, e1: vec3<f32>, scene_triangle: u32, e2: vec3<f32>, pad: u32 }

struct Shade { uv0: vec2<f32>, uv1: vec2<f32>, uv2: vec2<f32>, material: u32, omm: i32, normal: vec3<f32>, pad: u32 }

struct Material {
    base_color: vec4<f32>,
    cutoff: f32,
    constant_alpha: f32,
    alpha_offset: u32,
    bitmask_offset: u32,
    color_offset: u32,
    width: u32,
    height: u32,
    flags: u32,
    tint: vec3<f32>,
    transmission: f32,
}

@group(0) @binding(0) var<storage, read> nodes: array<Node>;
@group(0) @binding(1) var<storage, read> triangles: array<Triangle>;
@group(0) @binding(2) var<storage, read> shades: array<Shade>;
@group(0) @binding(3) var<storage, read> materials: array<Material>;
// The blob (`TraceScene::blob`), split over eight bindings of 2^BLOB_PART_SHIFT words each, so
// that a scene whose blob passes the device's storage binding limit still binds: the pipeline
// sets BLOB_PART_SHIFT from the device's limit (`GpuContext::blob_part_shift`), and parts a
// scene does not reach are bound to a few zero words.
@group(0) @binding(4) var<storage, read> blob0: array<u32>;
@group(0) @binding(5) var<storage, read> blob1: array<u32>;
@group(0) @binding(6) var<storage, read> blob2: array<u32>;
@group(0) @binding(7) var<storage, read> blob3: array<u32>;
@group(0) @binding(8) var<storage, read> blob4: array<u32>;
@group(0) @binding(9) var<storage, read> blob5: array<u32>;
@group(0) @binding(10) var<storage, read> blob6: array<u32>;
@group(0) @binding(11) var<storage, read> blob7: array<u32>;
override BLOB_PART_SHIFT: u32 = 29u;
// Whether this pipeline's scenes pass one binding: set per pipeline, so a scene whose blob
// fits reads `blob0` alone (the split's cases are constant-false and compiled out; on
// lavapipe, which runs every case of a divergent switch, they cost some frames twice the time).
override BLOB_SPLIT: bool = true;

// Word `i` of the blob: the twin of `blob[i]` on the CPU.
fn blob_word(i: u32) -> u32 {
    if (BLOB_SPLIT) {
        let k = i & ((1u << BLOB_PART_SHIFT) - 1u);
        switch i >> BLOB_PART_SHIFT {
            case 0u: { return blob0[k]; }
            case 1u: { return blob1[k]; }
            case 2u: { return blob2[k]; }
            case 3u: { return blob3[k]; }
            case 4u: { return blob4[k]; }
            case 5u: { return blob5[k]; }
            case 6u: { return blob6[k]; }
            default: { return blob7[k]; }
        }
    }
    return blob0[i];
}

// WGSL `min` / `max` with the CPU twin's exact tie rule (`b < a ? b : a`).
fn fmin(a: f32, b: f32) -> f32 { return select(a, b, b < a); }
fn fmax(a: f32, b: f32) -> f32 { return select(a, b, b > a); }
