//! All integration tests in one binary: one link of the wgpu/egui stack instead of one per file
//! (each linked test binary is hundreds of MB, and CI has two cores and limited disk).
//! Run one group with `cargo test --test integration <module>::`.

mod app_eval;
mod app_snapshots;
mod app_views;
mod bake_border;
mod bake_bounded;
// meshoptimizer as the peer baker: only with the default feature `peer-meshopt`.
#[cfg(feature = "peer-meshopt")]
mod bake_peer;
mod bake_scenes;
mod bake_triangle;
#[allow(dead_code)]
mod capped;
mod cli;
mod cli_bake;
mod cli_index;
mod cli_outputs;
mod container;
mod docs_links;
mod effects;
mod eval;
mod fuzz_glb;
mod fuzz_gltf;
mod fuzz_harness;
mod fuzz_index;
mod fuzz_omm;
mod fuzz_png;
mod fuzz_scene;
mod fuzz_tree;
mod gltf_micromaps;
#[allow(dead_code)]
mod gltf_validator;
mod gpu_parity;
mod gpu_ray_query;
mod gpu_shaders;
mod index_exhaustive;
mod index_hard_cases;
mod index_props;
mod layout_merge;
mod raw_layout;
mod scene_generate;
mod scene_hostile;
mod scene_load;
mod size_bake;
mod size_checkpoint;
mod succinct_baked;
mod succinct_child_rank;
mod succinct_cli;
mod succinct_corrupt;
mod succinct_layouts;
mod succinct_lossy;
mod succinct_scene;
mod succinct_sizes;
mod succinct_talk;
mod trace_cpu;
mod tracer;

/// Plain `System`, with a live-memory cap inside fuzz cases (`fuzz_harness`).
#[global_allocator]
static ALLOCATOR: fuzz_harness::CappedAlloc = fuzz_harness::CappedAlloc;
