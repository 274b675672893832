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
//! | [`bench`] | measurement harnesses behind `ommscope bench` (point sets, timings, error rates) | GPUs, windows |
//! | `cli` (binary only) | argument parsing and the commands | — |
//!
//! Every algorithm has a naive oracle beside it, and the tests hold the fast code to it.

pub mod bench;
pub mod micromap;
pub mod scene;
