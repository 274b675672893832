//! Ray tracing with every alpha-test method: the BVH, the flattened arrays the GPU reads,
//! and a CPU reference tracer with exactly the semantics of `gpu/shaders/bvh.wgsl` + `shade.wgsl`.
//!
//! | file | holds |
//! | --- | --- |
//! | [`bvh`] | binned-SAH BVH build, flattened into [`layout::GpuNode`]s |
//! | [`layout`] | the `#[repr(C)]` structs shared with WGSL, with their WGSL decode |
//! | [`method`] | the alpha-test methods and which of them run here |
//! | [`effects`] | [`TraceEffects`]: what a frame simulates (alpha test, blend, transmission, lights) |
//! | [`lights`] | the light table of the `lights` effect, and its model |
//! | [`camera`] | the pinhole camera, the default framing and the default sun |
//! | [`flat`] | [`TraceScene`]: a scene + method (+ micromaps) as the arrays both tracers read |
//! | [`trees`] | the bake's succinct trees packed into the blob for the `tree*` methods |
//! | [`cpu`] | the CPU reference tracer over those arrays |
//!
//! ## One semantics, two twins
//!
//! A frame is one primary ray per pixel (through the pixel centre) and, where it hits a
//! surface facing the sun, one shadow ray toward the sun. Where the frame's effects hold a
//! layered one (`blend`, `transmission`, [`effects`]), a primary ray that meets such a
//! surface composites it and is traced on behind it, and shadow rays carry what such
//! surfaces let through. Shading is Lambert with the
//! base-colour texture (nearest texel) and an ambient term; misses get the sky (or ground)
//! colour. Traversal visits the nearer child first (the left one on a tie) and keeps a hit
//! only if its `t` is strictly smaller than the best so far, so ties keep the first triangle
//! found. A candidate hit on a `MASK` triangle runs the method's any-hit code (see
//! [`method`]); a shadow ray ends at the first accepted hit. The hit's barycentrics are
//! clamped into the triangle (`u = clamp(u, 0, 1)`, `v = clamp(v, 0, 1 - u)`) before both
//! the micromap index and the UV.
//!
//! The CPU tracer ([`cpu`]) runs the same f32 operations in the same order as the WGSL
//! (no fused multiply-adds on either side: Mesa's lavapipe and llvmpipe do not contract
//! WGSL's separate `*` and `+`), so the images and counters agree bit for bit
//! (`tests/integration/gpu_parity.rs`).

pub mod bvh;
pub mod camera;
pub mod cpu;
pub mod effects;
pub mod flat;
pub mod layout;
pub mod lights;
pub mod method;
pub mod trees;

pub use camera::Camera;
pub use effects::{EffectsChoice, TraceEffects};
pub use flat::{TraceGeometry, TraceScene};
pub use method::{Method, MethodError};

/// Why a scene could not be prepared or traced.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TraceError {
    /// The scene has no triangles.
    #[error("the scene '{0}' has no triangles to trace")]
    EmptyScene(String),
    /// The method cannot run.
    #[error(transparent)]
    Method(#[from] MethodError),
    /// The method reads micromaps and none (or the wrong ones) were given.
    #[error("method '{method}' needs {needs}")]
    Micromaps {
        /// The method.
        method: Method,
        /// What was missing or wrong.
        needs: String,
    },
    /// A bad camera.
    #[error("bad camera {0}")]
    Camera(String),
    /// A zero-sized or too large image.
    #[error("bad image size {width}×{height}: {why}")]
    Size {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
        /// Why.
        why: &'static str,
    },
    /// The BVH is deeper than the traversal stack.
    #[error("the BVH is {0} levels deep, past the traversal stack of 64")]
    TooDeep(usize),
    /// A map's succinct tree could not be built.
    #[error("building a succinct tree failed: {0}")]
    Tree(String),
    /// An array does not fit the 32-bit indices the GPU uses.
    #[error("the scene's {0} do not fit 32-bit indices")]
    TooLarge(&'static str),
    /// A geometry flattened with a scene it was not built from.
    #[error("geometry mismatch: {0}")]
    Geometry(String),
}

/// Checks an image size: both sides in `1..=16384`.
pub fn check_size(width: u32, height: u32) -> Result<(), TraceError> {
    let why = if width == 0 || height == 0 {
        "both sides must be at least 1 pixel"
    } else if width > 16384 || height > 16384 {
        "sides are limited to 16384 pixels"
    } else {
        return Ok(());
    };
    Err(TraceError::Size { width, height, why })
}
