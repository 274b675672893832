//! The WGSL sources, embedded with `include_str!`, and how they are put together.
//!
//! | file | holds | used by |
//! | --- | --- | --- |
//! | `scene.wgsl` | the scene structs and bind group 0 (`trace::layout`) | trace, alpha probe |
//! | `index.wgsl` | `uv2index_exact`, the twin of `micromap::index::exact` | trace, index probe |
//! | `alpha.wgsl` | `alpha_at`, `alpha_passes`, `bitmask_passes` | trace, alpha probe |
//! | `tree.wgsl` | `talk_state`, `level_order_state`: the succinct-tree look-ups | trace, tree probe |
//! | `anyhit.wgsl` | `METHOD`, `omm_state`, `any_hit` and their counters (twin of `trace::cpu`) | trace (and any other traversal) |
//! | `bvh.wgsl` | `trace`: the walk of our BVH (twin of `trace::cpu`'s) | [`super::trace`] |
//! | `trace_rq.wgsl` | `trace` through ray queries instead | [`super::ray_query`] |
//! | `shade.wgsl` | frame uniform and group 1, camera rays, `intersect`, shading, the entry point (twin of `trace::cpu`); calls the traversal's `trace` | both traversals |
//! | `index_probe.wgsl` | uv2index over a point list | [`super::index_probe`] |
//! | `alpha_probe.wgsl` | the alpha test over samples | [`super::alpha_probe`] |
//! | `tree_probe.wgsl` | the tree look-ups over (entry, point) queries | [`super::tree_probe`] |
//!
//! A traced frame's module is [`ANY_HIT_PARTS`], one traversal file, then `shade.wgsl`
//! ([`trace_parts`]): `bvh.wgsl` for [`trace_module`], `trace_rq.wgsl` for
//! [`super::ray_query::trace_rq_module`]. Files are only ever concatenated, never cut.
//!
//! Every module starts with [`constants`]: the flag bits and sizes the Rust side defines,
//! written as WGSL `const`s, so they are defined once.

use crate::micromap::index::MAX_LEVEL;
use crate::micromap::state::Format;
use crate::micromap::succinct::{RankDirectory, child_rank};
use crate::trace::Method;
use crate::trace::bvh::STACK_SIZE;
use crate::trace::effects::{COVERED, EFFECT_BLEND, EFFECT_TRANSMISSION, LAYER_GAP, MAX_LAYERS};
use crate::trace::layout::*;
use crate::trace::method::ENCODINGS;

/// `scene.wgsl`.
pub const SCENE: &str = include_str!("shaders/scene.wgsl");
/// `index.wgsl`.
pub const INDEX: &str = include_str!("shaders/index.wgsl");
/// `alpha.wgsl`.
pub const ALPHA: &str = include_str!("shaders/alpha.wgsl");
/// `tree.wgsl`.
pub const TREE: &str = include_str!("shaders/tree.wgsl");
/// `tree_probe.wgsl`.
pub const TREE_PROBE: &str = include_str!("shaders/tree_probe.wgsl");
/// `anyhit.wgsl`.
pub const ANYHIT: &str = include_str!("shaders/anyhit.wgsl");
/// `bvh.wgsl`.
pub const BVH: &str = include_str!("shaders/bvh.wgsl");
/// `shade.wgsl`.
pub const SHADE: &str = include_str!("shaders/shade.wgsl");
/// `trace_rq.wgsl`.
pub const TRACE_RQ: &str = include_str!("shaders/trace_rq.wgsl");
/// `index_probe.wgsl`.
pub const INDEX_PROBE: &str = include_str!("shaders/index_probe.wgsl");
/// `alpha_probe.wgsl`.
pub const ALPHA_PROBE: &str = include_str!("shaders/alpha_probe.wgsl");

/// Every file with its name, for the tests.
pub const FILES: [(&str, &str); 11] = [
    ("scene.wgsl", SCENE),
    ("index.wgsl", INDEX),
    ("alpha.wgsl", ALPHA),
    ("tree.wgsl", TREE),
    ("anyhit.wgsl", ANYHIT),
    ("bvh.wgsl", BVH),
    ("shade.wgsl", SHADE),
    ("trace_rq.wgsl", TRACE_RQ),
    ("index_probe.wgsl", INDEX_PROBE),
    ("alpha_probe.wgsl", ALPHA_PROBE),
    ("tree_probe.wgsl", TREE_PROBE),
];

/// Workgroup size of the trace pass along x and y (`@workgroup_size(8, 8)`).
pub const TRACE_WORKGROUP: u32 = 8;
/// Workgroup size of the probes (`@workgroup_size(64)`).
pub const PROBE_WORKGROUP: u32 = 64;

// anyhit.wgsl's LAYERED_FLAGS is `EFFECTS & 6u`: the layered effects' bits are the triangle
// flags they honour.
const _: () = assert!(EFFECT_BLEND == TRIANGLE_BLEND && EFFECT_TRANSMISSION == TRIANGLE_TRANSMIT);
const _: () = assert!(EFFECT_BLEND | EFFECT_TRANSMISSION == 6);

/// The Rust constants the shaders use, as WGSL.
pub fn constants() -> String {
    format!(
        "const TRIANGLE_MASKED: u32 = {TRIANGLE_MASKED}u;\n\
         const OMM_NONE: i32 = {} - 1;\n\
         const MATERIAL_WRAP_BITS: u32 = {MATERIAL_WRAP_BITS}u;\n\
         const MATERIAL_BILINEAR: u32 = {MATERIAL_BILINEAR}u;\n\
         const MATERIAL_ALPHA_TEXTURE: u32 = {MATERIAL_ALPHA_TEXTURE}u;\n\
         const MATERIAL_COLOR_TEXTURE: u32 = {MATERIAL_COLOR_TEXTURE}u;\n\
         const MATERIAL_MASK: u32 = {MATERIAL_MASK}u;\n\
         const MATERIAL_BITMASK: u32 = {MATERIAL_BITMASK}u;\n\
         const STACK_SIZE: u32 = {STACK_SIZE}u;\n\
         const TREE_ENTRY_WORDS: u32 = {TREE_ENTRY_WORDS}u;\n\
         const TREE_FULL_MASK: u32 = {TREE_FULL_MASK}u;\n\
         const TREE_RAW: u32 = {TREE_RAW}u;\n\
         const TREE_UNIFORM: u32 = {TREE_UNIFORM}u;\n\
         const TREE_STATE_SHIFT: u32 = {TREE_STATE_SHIFT}u;\n\
         const OVERLAY_STATES: u32 = {OVERLAY_STATES}u;\n\
         const OVERLAY_TRIANGLES: u32 = {OVERLAY_TRIANGLES}u;\n\
         const MAX_LEVEL: u32 = {MAX_LEVEL}u;\n\
         const TRIANGLE_BLEND: u32 = {TRIANGLE_BLEND}u;\n\
         const TRIANGLE_TRANSMIT: u32 = {TRIANGLE_TRANSMIT}u;\n\
         const MAX_LAYERS: u32 = {MAX_LAYERS}u;\n\
         const LIGHT_WORDS: u32 = {LIGHT_WORDS}u;\n\
         const MAP_LEVEL_MASK: u32 = {MAP_LEVEL_MASK}u;\n\
         const MAP_FOUR_STATE: u32 = {MAP_FOUR_STATE}u;\n\
         const LIGHT_DIRECTIONAL: u32 = {LIGHT_DIRECTIONAL}u;\n\
         const LIGHT_SPOT: u32 = {LIGHT_SPOT}u;\n\
         const COVERED: f32 = {COVERED:?};\n\
         const LAYER_GAP: f32 = {LAYER_GAP:?};\n\
         const RANK_BLOCK_BITS: u32 = {}u;\n\
         const CR_LEAF_SHIFT: u32 = {}u;\n\
         const CR_RANK_SHIFT: u32 = {}u;\n\
         const CR_UNIFORM_RECORDS: u32 = {}u;\n\
         const CR_POPCOUNT3: u32 = {}u;\n{}{}",
        OMM_NONE + 1,
        RankDirectory::BLOCK_BITS,
        child_rank::LEAF_SHIFT,
        child_rank::RANK_SHIFT,
        child_rank::UNIFORM_RECORDS,
        child_rank::POPCOUNT3,
        method_constants(),
        overlay_constants()
    )
}

/// `const METHOD_<NAME>: u32 = <code>u;` for every method ([`Method::code`]),
/// `const ENCODING_<STEM>: u32` for every encoding ([`ENCODINGS`]), and the functions that
/// read a method code's format and encoding the way [`Method::code`] packs them (they take
/// the code, so every module can hold them, with or without a `METHOD` override).
fn method_constants() -> String {
    let wgsl_name = |s: &str| s.to_uppercase().replace('-', "_");
    let mut s: String = Method::ALL
        .iter()
        .map(|m| {
            format!(
                "const METHOD_{}: u32 = {}u;\n",
                wgsl_name(&m.name()),
                m.code()
            )
        })
        .collect();
    for e in ENCODINGS {
        s.push_str(&format!(
            "const ENCODING_{}: u32 = {}u;\n",
            wgsl_name(&e.stem()),
            e.index()
        ));
    }
    let first = Method::Micromap(Format::TwoState, ENCODINGS[0]).code();
    let count = 2 * ENCODINGS.len();
    s.push_str(&format!(
        "fn method_reads_micromap(m: u32) -> bool {{ return m >= {first}u && m < {}u; }}\n\
         fn method_four_state(m: u32) -> bool {{ return ((m - {first}u) & 1u) == 1u; }}\n\
         fn method_encoding(m: u32) -> u32 {{ return select({count}u, (m - {first}u) / 2u, method_reads_micromap(m)); }}\n",
        first as usize + count
    ));
    s
}

/// The overlay palette as `const OVERLAY_<NAME>: vec3<f32>`. Every component is a multiple
/// of 1/16, exact in f32, so the WGSL literal is the Rust value whatever the rounding.
fn overlay_constants() -> String {
    [
        ("MISS", OVERLAY_MISS),
        ("GEOMETRY", OVERLAY_GEOMETRY),
        ("KNOWN_OPAQUE", OVERLAY_KNOWN_OPAQUE),
        ("FALLBACK", OVERLAY_FALLBACK),
        ("TESTED", OVERLAY_TESTED),
        ("SKIPPED_TRANSPARENT", OVERLAY_SKIPPED_TRANSPARENT),
        ("SKIPPED_TESTED", OVERLAY_SKIPPED_TESTED),
    ]
    .iter()
    .map(|(name, [r, g, b])| {
        format!("const OVERLAY_{name}: vec3<f32> = vec3<f32>({r:?}, {g:?}, {b:?});\n")
    })
    .collect()
}

/// The modules' parts joined after [`constants`]: how every pipeline's module is made.
pub fn compose(parts: &[&str]) -> String {
    let mut s = constants();
    for p in parts {
        s.push('\n');
        s.push_str(p);
    }
    s
}

/// The any-hit code with all it needs but the traversal: scene.wgsl, index.wgsl,
/// alpha.wgsl, tree.wgsl and anyhit.wgsl. A traversal shader passes these and its own code
/// (which declares `frame`, see anyhit.wgsl's header) to [`compose`].
pub const ANY_HIT_PARTS: [&str; 5] = [SCENE, INDEX, ALPHA, TREE, ANYHIT];

/// The parts of a traced frame's module around its traversal file `traversal` (a file
/// defining `fn trace(ray: Ray, tmax: f32, shadow: bool) -> Hit`): [`ANY_HIT_PARTS`],
/// `traversal`, `shade.wgsl`.
pub fn trace_parts(traversal: &str) -> [&str; 7] {
    [SCENE, INDEX, ALPHA, TREE, ANYHIT, traversal, SHADE]
}

/// The trace pipeline's module: [`trace_parts`] of `bvh.wgsl`.
pub fn trace_module() -> String {
    compose(&trace_parts(BVH))
}

/// The index probe's module.
pub fn index_probe_module() -> String {
    compose(&[INDEX, INDEX_PROBE])
}

/// The alpha probe's module.
pub fn alpha_probe_module() -> String {
    compose(&[SCENE, ALPHA, ALPHA_PROBE])
}

/// The tree probe's module.
pub fn tree_probe_module() -> String {
    compose(&[SCENE, INDEX, TREE, TREE_PROBE])
}

/// Every composed module with its name: each file is in at least one.
pub fn modules() -> [(&'static str, String); 5] {
    [
        ("trace", trace_module()),
        ("trace_rq", super::ray_query::trace_rq_module()),
        ("index_probe", index_probe_module()),
        ("alpha_probe", alpha_probe_module()),
        ("tree_probe", tree_probe_module()),
    ]
}
