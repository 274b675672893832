//! # ommscope
//!
//! A workbench for *opacity micromaps* (OMMs), after the talk "Succinct Opacity Micromaps".
//!
//! The crate is layered so that each layer can be tested and benchmarked without the ones
//! above it:
//!
//! | module | holds | knows nothing of |
//! | --- | --- | --- |
//! | [`micromap`] | the format: bird-curve indexing, opacity states, the packed raw layout | files, GPUs, windows |
//! | [`scene`] | glTF/glb loading, materials, textures, lights, the project's generated scenes | GPUs, windows |
//! | [`trace`] | BVH, the flattened arrays the GPU reads, the CPU reference tracer with the GPU's semantics | GPUs, windows |
//! | [`gpu`] | wgpu device, buffers, the trace pipeline (one per alpha-test method), parity probes, timestamps | windows, egui |
//! | [`tracer`] | [`tracer::Tracer`]: the one frame loop and measurement over every traversal (GPU BVH, ray queries, CPU), with the crate's quantile code | windows |
//! | [`eval`] | the accuracy/time sweep behind `ommscope eval`: points, CSV/JSON, PNG plots | windows |
//! | [`bench`](mod@bench) | measurement harnesses behind `ommscope bench` (point sets, timings, error rates) | GPUs, windows |
//! | [`app`] | the desktop app: eframe views over one shared selection | — |
//! | [`output`] | atomic file writes (temporary file, fsync, rename) and the checks before them | what is written |
//! | `cli` (binary only) | argument parsing and the commands | — |
//!
//! Every algorithm has a naive oracle beside it, and the tests hold the fast code to it.

pub mod app;
pub mod bench;
pub mod eval;
pub mod gpu;
pub mod micromap;
pub mod output;
pub mod scene;
pub mod trace;
pub mod tracer;
