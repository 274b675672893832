//! Measurement harnesses behind `ommscope bench`: each builds its inputs from a seed, times the
//! code under test in one run (so results are ratios on the same machine state) and measures
//! its accuracy against an oracle.

pub mod bake;
// Needs meshoptimizer (the default feature `peer-meshopt`).
#[cfg(feature = "peer-meshopt")]
pub mod bake_peer;
pub mod index;
pub mod points;

/// CPU model and core count, for the tables' provenance (`bench`, `eval --scale --layouts`):
/// the first `model name` of `/proc/cpuinfo` (`unknown CPU` where there is none).
pub fn machine_description() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".to_owned());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{model}, {cores} cores")
}
