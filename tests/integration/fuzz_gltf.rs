//! Fuzzing the glTF JSON loader: structure-aware mutations of small valid `.gltf` scenes
//! (buffers as base64 `data:` URIs) through `ommscope::scene::load::load_slice` with no base
//! folder. Mutations: deleted, duplicated and swapped keys and items, extreme numbers (0, -1,
//! 2^31, 2^32 + 1, 1e30, …), changed types, out-of-range indices, huge counts and byte
//! ranges, deep nesting, and now and then raw byte edits; every URI that is not `data:` is
//! replaced by an absent relative name, so nothing outside the input is ever read.
//!
//! Budget: 5 000 cases, about 7 s in the debug test build on 2 cores
//! (`OMMSCOPE_FUZZ_CASES` overrides), each within 2 s and 1 GiB (`fuzz_harness`).

use std::sync::Arc;

use serde_json::Value;

use super::fuzz_harness::{fuzz, glb_parts, mutate_gltf_json, seed_glbs};
use super::fuzz_scene::{load_and_check, loads};

/// The seed GLBs as `.gltf` JSON, the BIN chunk as a `data:` URI.
fn seeds() -> Vec<Vec<u8>> {
    seed_glbs()
        .iter()
        .map(|glb| {
            let (mut json, bin) = glb_parts(glb);
            json["buffers"][0]["uri"] = Value::from(format!(
                "data:application/octet-stream;base64,{}",
                base64::encode(&bin)
            ));
            serde_json::to_vec(&json).unwrap()
        })
        .collect()
}

#[test]
fn mutated_gltf_json_loads_or_fails_cleanly() {
    fuzz(
        "gltf",
        5000,
        &seeds(),
        mutate_gltf_json,
        Arc::new(load_and_check),
        loads,
    );
}
