//! Measurement harnesses behind `ommscope bench`: each builds its inputs from a seed, times the
//! code under test in one run (so results are ratios on the same machine state) and measures
//! its accuracy against an oracle.

pub mod bake;
// Needs meshoptimizer (the default feature `peer-meshopt`).
#[cfg(feature = "peer-meshopt")]
pub mod bake_peer;
pub mod index;
pub mod points;
