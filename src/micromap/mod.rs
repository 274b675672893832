//! The opacity micromap format itself: no scenes, no GPU, no files, no windows.
//!
//! - [`index`]: barycentric point ⇄ micro-triangle along the bird space-filling curve
//!   (the talk's `uv2index`, the Vulkan reference code, and an exact variant).
//! - [`state`]: 2-state and 4-state opacity values and the four special indices.
//! - [`raw`]: the packed per-triangle array of the Vulkan format.
//! - [`alpha`]: the alpha test (texel conventions, wrap, filter) that the baker classifies.
//! - [`bake`]: alpha test → micro-triangle states (exact, conservative and tight; or sampled).
//! - [`micromaps`]: a scene's deduplicated micromaps; [`container`]: their binary file format.
//! - [`succinct`]: the talk's succinct tree and better layouts (compact, level-order, dag, lossy).

pub mod alpha;
pub mod bake;
pub mod container;
pub mod index;
pub mod micromaps;
pub mod raw;
pub mod state;
pub mod succinct;
