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
// The bindings this pipeline's scenes fill (`GpuContext::blob_parts`), set per pipeline: 1
// reads `blob0` alone, N reads word i from binding min(i >> BLOB_PART_SHIFT, N - 1) and tests
// no binding past N (on lavapipe, which runs every branch a SIMD row diverges on, each binding
// tested costs, so a scene pays for the bindings it fills and no more).
override BLOB_PARTS: u32 = 8u;

// Word `i` of the blob: the twin of `blob[i]` on the CPU.
fn blob_word(i: u32) -> u32 {
    if (BLOB_PARTS == 1u) {
        return blob0[i];
    }
    let part = i >> BLOB_PART_SHIFT;
    let k = i & ((1u << BLOB_PART_SHIFT) - 1u);
    // A chain cut at the parts the scene fills: its last binding takes every word past the
    // others without a test, and the tests past it fold away with the constant.
    if (part == 0u) { return blob0[k]; }
    if (BLOB_PARTS <= 2u || part == 1u) { return blob1[k]; }
    if (BLOB_PARTS <= 3u || part == 2u) { return blob2[k]; }
    if (BLOB_PARTS <= 4u || part == 3u) { return blob3[k]; }
    if (BLOB_PARTS <= 5u || part == 4u) { return blob4[k]; }
    if (BLOB_PARTS <= 6u || part == 5u) { return blob5[k]; }
    if (BLOB_PARTS <= 7u || part == 6u) { return blob6[k]; }
    return blob7[k];
}

// WGSL `min` / `max` with the CPU twin's exact tie rule (`b < a ? b : a`).
fn fmin(a: f32, b: f32) -> f32 { return select(a, b, b < a); }
fn fmax(a: f32, b: f32) -> f32 { return select(a, b, b > a); }
