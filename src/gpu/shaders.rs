//! The WGSL sources, embedded with `include_str!`, and how they are put together.
//!
//! | file | holds | used by |
//! | --- | --- | --- |
//! | `scene.wgsl` | the scene structs and bind group 0 (`trace::layout`) | trace, alpha probe |
//! | `index.wgsl` | `uv2index_exact`, the twin of `micromap::index::exact` | trace, index probe |
//! | `alpha.wgsl` | `alpha_at`, `alpha_passes`, `bitmask_passes` | trace, alpha probe |
//! | `trace.wgsl` | the ray tracer's entry point (twin of `trace::cpu`) | [`super::trace`] |
//! | `index_probe.wgsl` | uv2index over a point list | [`super::index_probe`] |
//! | `alpha_probe.wgsl` | the alpha test over samples | [`super::alpha_probe`] |
//!
//! Every module starts with [`constants`]: the flag bits and sizes the Rust side defines,
//! written as WGSL `const`s, so they are defined once.

use crate::trace::bvh::STACK_SIZE;
use crate::trace::layout::*;

/// `scene.wgsl`.
pub const SCENE: &str = include_str!("shaders/scene.wgsl");
/// `index.wgsl`.
pub const INDEX: &str = include_str!("shaders/index.wgsl");
/// `alpha.wgsl`.
pub const ALPHA: &str = include_str!("shaders/alpha.wgsl");
/// `trace.wgsl`.
pub const TRACE: &str = include_str!("shaders/trace.wgsl");
/// `index_probe.wgsl`.
pub const INDEX_PROBE: &str = include_str!("shaders/index_probe.wgsl");
/// `alpha_probe.wgsl`.
pub const ALPHA_PROBE: &str = include_str!("shaders/alpha_probe.wgsl");

/// Every file with its name, for the tests.
pub const FILES: [(&str, &str); 6] = [
    ("scene.wgsl", SCENE),
    ("index.wgsl", INDEX),
    ("alpha.wgsl", ALPHA),
    ("trace.wgsl", TRACE),
    ("index_probe.wgsl", INDEX_PROBE),
    ("alpha_probe.wgsl", ALPHA_PROBE),
];

/// Workgroup size of the trace pass along x and y (`@workgroup_size(8, 8)`).
pub const TRACE_WORKGROUP: u32 = 8;
/// Workgroup size of the probes (`@workgroup_size(64)`).
pub const PROBE_WORKGROUP: u32 = 64;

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
         const STACK_SIZE: u32 = {STACK_SIZE}u;\n",
        OMM_NONE + 1
    )
}

fn compose(parts: &[&str]) -> String {
    let mut s = constants();
    for p in parts {
        s.push('\n');
        s.push_str(p);
    }
    s
}

/// The trace pipeline's module.
pub fn trace_module() -> String {
    compose(&[SCENE, INDEX, ALPHA, TRACE])
}

/// The index probe's module.
pub fn index_probe_module() -> String {
    compose(&[INDEX, INDEX_PROBE])
}

/// The alpha probe's module.
pub fn alpha_probe_module() -> String {
    compose(&[SCENE, ALPHA, ALPHA_PROBE])
}

/// Every composed module with its name: each file is in at least one.
pub fn modules() -> [(&'static str, String); 3] {
    [
        ("trace", trace_module()),
        ("index_probe", index_probe_module()),
        ("alpha_probe", alpha_probe_module()),
    ]
}
