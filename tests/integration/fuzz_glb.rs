//! Fuzzing the GLB container: mutations of small valid `.glb` scenes' header (magic, version,
//! total length), chunk lengths and types, chunk order, dropped and repeated chunks,
//! truncation, the JSON chunk's tree (as in `fuzz_gltf`, URIs kept to `data:`) and the BIN
//! chunk's bytes, through `ommscope::scene::load::load_slice` with no base folder.
//!
//! Budget: 5 000 cases, about 5 s in the debug test build on 2 cores
//! (`OMMSCOPE_FUZZ_CASES` overrides), each within 2 s and 1 GiB (`fuzz_harness`).

use std::sync::Arc;

use super::fuzz_harness::{fuzz, mutate_glb_bytes, seed_glbs};
use super::fuzz_scene::{load_and_check, loads};

#[test]
fn mutated_glb_chunks_load_or_fail_cleanly() {
    fuzz(
        "glb",
        5000,
        &seed_glbs(),
        mutate_glb_bytes,
        Arc::new(load_and_check),
        loads,
    );
}
