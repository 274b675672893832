//! Fuzzing `.omm` containers (`ommscope::micromap::container::decode`): real bakes of a small
//! generated forest, mutated in their header counts (entries, maps, data bytes), map records
//! (level, format, reserved, byte length, offset), entry records (triangle, index, level,
//! reserved), map data and size, with the CRC recomputed in most cases (a stale CRC alone
//! would stop every mutation at the checksum). A container that decodes must survive a round
//! trip and answer state queries for each entry.
//!
//! Budget: 20 000 cases, about 2 s in the debug test build on 2 cores
//! (`OMMSCOPE_FUZZ_CASES` overrides), each within 2 s and 1 GiB (`fuzz_harness`).

use std::sync::Arc;

use ommscope::micromap::bake::{LevelChoice, Mode};
use ommscope::micromap::container;
use ommscope::micromap::index::Level;
use ommscope::micromap::state::Format;
use ommscope::scene::bake::{BakeSettings, bake_scene};
use ommscope::scene::load::load_slice;

use super::fuzz_harness::{INTERESTING_U32, Rng, Verdict, fuzz, kind_of, mutate_bytes};

const HEADER: usize = 32;
const MAP_RECORD: usize = 16;
const ENTRY_RECORD: usize = 12;

/// Bakes of a 3-card forest: level 3 4-state, and automatic levels up to 4 2-state.
fn seeds() -> Vec<Vec<u8>> {
    let scene = load_slice(&ommscope::scene::generate::forest_glb(3, 1), None, "forest").unwrap();
    let settings = [
        BakeSettings {
            level: LevelChoice::Fixed(Level::new(3).unwrap()),
            format: Format::FourState,
            mode: Mode::Exact,
            ..BakeSettings::default()
        },
        BakeSettings {
            level: LevelChoice::Auto {
                scale: 4.0,
                max: Level::new(4).unwrap(),
            },
            format: Format::TwoState,
            mode: Mode::Sampled,
            ..BakeSettings::default()
        },
    ];
    settings
        .iter()
        .map(|s| container::encode(&bake_scene(&scene, s, &|_, _| {}).unwrap().micromaps))
        .collect()
}

/// The `u32` at `at`, 0 past the end (the counts may already be mutated).
fn u32_at(b: &[u8], at: usize) -> u32 {
    b.get(at..at + 4)
        .map_or(0, |w| u32::from_le_bytes(w.try_into().unwrap()))
}

/// Writes `value`'s low `width` bytes at `at`, if they fit.
fn put(b: &mut [u8], at: usize, width: usize, value: u64) {
    if at + width <= b.len() {
        b[at..at + width].copy_from_slice(&value.to_le_bytes()[..width]);
    }
}

fn edge(rng: &mut Rng, old: u64) -> u64 {
    match rng.below(4) {
        0 => old.wrapping_add(1),
        1 => old.wrapping_sub(1),
        2 => *rng.pick(&[u64::MAX, 1 << 32, (1 << 32) + 1, 1 << 40, i64::MAX as u64]),
        _ => *rng.pick(&INTERESTING_U32) as u64,
    }
}

/// One field-aware mutation.
fn mutate_fields(rng: &mut Rng, b: &mut Vec<u8>) {
    // Records that lie in the file (a mutated count may promise more).
    let maps = (u32_at(b, 20) as usize).min(b.len().saturating_sub(HEADER) / MAP_RECORD);
    let entries = (u32_at(b, 16) as usize)
        .min(b.len().saturating_sub(HEADER + MAP_RECORD * maps) / ENTRY_RECORD);
    let entry_at = |e: usize| HEADER + MAP_RECORD * maps + ENTRY_RECORD * e;
    match rng.below(8) {
        0 => {
            // Header: version, flags, counts, data length.
            let (at, width) = *rng.pick(&[(8, 4), (12, 4), (16, 4), (20, 4), (24, 8)]);
            let old = if width == 4 { u32_at(b, at) as u64 } else { 0 };
            let v = edge(rng, old);
            put(b, at, width, v);
        }
        1 | 2 if maps > 0 => {
            let at = HEADER + MAP_RECORD * rng.below(maps);
            let (field, width) = *rng.pick(&[(0, 1), (1, 1), (2, 2), (4, 4), (8, 8)]);
            let v = match field {
                0 => *rng.pick(&[0, 1, 5, 12, 13, 31, 255]),
                1 => *rng.pick(&[0, 1, 2, 3, 255]),
                _ => edge(rng, u32_at(b, at + field.min(4)) as u64),
            };
            put(b, at + field, width, v);
        }
        3 | 4 if entries > 0 => {
            let at = entry_at(rng.below(entries));
            let (field, width) = *rng.pick(&[(0, 4), (4, 4), (8, 1), (9, 3)]);
            let v = match field {
                4 => *rng.pick(&[
                    0u64,
                    1,
                    maps as u64,
                    maps as u64 + 1,
                    u32::MAX as u64,
                    (-4i32) as u32 as u64,
                    (-5i32) as u32 as u64,
                    i32::MIN as u32 as u64,
                ]),
                8 => *rng.pick(&[0, 1, 2, 3, 4, 12, 13, 255]),
                _ => edge(rng, 0),
            };
            put(b, at + field, width, v);
        }
        5 => {
            // Map data bytes (after the records).
            let start = entry_at(entries).min(b.len());
            if start + 4 < b.len() {
                let i = start + rng.below(b.len() - 4 - start);
                b[i] = rng.next_u64() as u8;
            }
        }
        6 => {
            let n = rng.below(b.len() + 1);
            b.truncate(n);
        }
        _ => mutate_bytes(rng, b),
    }
}

fn mutate_container(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let mut b = seed.to_vec();
    b.truncate(b.len() - 4);
    for _ in 0..1 + rng.below(3) {
        if b.len() >= HEADER {
            mutate_fields(rng, &mut b);
        } else {
            mutate_bytes(rng, &mut b);
        }
    }
    let crc = if rng.chance(0.9) {
        crc32fast::hash(&b)
    } else {
        rng.next_u64() as u32
    };
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

/// Decodes; a container that decodes round-trips and answers for each entry.
fn check(bytes: &[u8]) -> Verdict {
    let maps = match container::decode(bytes) {
        Ok(maps) => maps,
        Err(e) => return Ok(kind_of(&e.to_string())),
    };
    let again = container::decode(&container::encode(&maps))
        .map_err(|e| format!("a decoded container's encoding does not decode: {e}"))?;
    if again != maps {
        return Err("a decoded container changes in a round trip".into());
    }
    for entry in &maps.entries {
        let micros = entry.level.micro_triangle_count();
        for micro in [0, micros / 2, micros - 1] {
            if maps.state(entry, micro).is_none() {
                return Err(format!(
                    "entry {entry:?} has no state for micro-triangle {micro}"
                ));
            }
        }
    }
    Ok("decoded".into())
}

#[test]
fn mutated_omm_containers_decode_or_fail_cleanly() {
    fuzz(
        "omm",
        20000,
        &seeds(),
        mutate_container,
        Arc::new(check),
        |b| container::decode(b).is_ok(),
    );
}
