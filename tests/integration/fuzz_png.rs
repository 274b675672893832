//! Fuzzing the PNG texture inside a GLB: the alpha-masked leaf material's PNG (a buffer-view
//! image of a generated forest) with its IHDR width, height, bit depth, colour type,
//! compression, filter and interlace fields changed to edge values, chunk lengths off,
//! CRCs wrong or recomputed, chunks dropped, repeated or reordered, IDAT bytes edited and
//! the file truncated; the mutated PNG is appended to the BIN chunk and the image's buffer
//! view pointed at it, then the GLB is loaded by `ommscope::scene::load::load_slice`.
//!
//! Budget: 3 000 cases (about 3 s in the debug test build on 2 cores) (`OMMSCOPE_FUZZ_CASES` overrides), each within 2 s and 1 GiB
//! (`fuzz_harness`): a case decodes a PNG, so fewer than for the other scene formats.

use std::sync::Arc;

use serde_json::Value;

use super::fuzz_harness::{INTERESTING_U32, Rng, fuzz, glb_from_parts, glb_parts, mutate_bytes};
use super::fuzz_scene::{load_and_check, loads};

const SIGNATURE: &[u8; 8] = b"\x89PNG\r\n\x1a\n";

/// A PNG's chunks: type, data, stored CRC.
type Chunks = Vec<([u8; 4], Vec<u8>, u32)>;

fn split_png(png: &[u8]) -> Chunks {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 12 <= png.len() {
        let len = u32::from_be_bytes(png[at..at + 4].try_into().unwrap()) as usize;
        let kind: [u8; 4] = png[at + 4..at + 8].try_into().unwrap();
        let data = png[at + 8..at + 8 + len].to_vec();
        let crc = u32::from_be_bytes(png[at + 8 + len..at + 12 + len].try_into().unwrap());
        out.push((kind, data, crc));
        at += 12 + len;
    }
    out
}

fn crc(kind: &[u8; 4], data: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(kind);
    h.update(data);
    h.finalize()
}

/// The leaf PNG of a seed GLB: (JSON, BIN, the image's view index, the PNG).
fn leaf_png(glb: &[u8]) -> (Value, Vec<u8>, usize, Vec<u8>) {
    let (json, bin) = glb_parts(glb);
    let view = json["images"][0]["bufferView"].as_u64().unwrap() as usize;
    let offset = json["bufferViews"][view]["byteOffset"]
        .as_u64()
        .unwrap_or(0) as usize;
    let length = json["bufferViews"][view]["byteLength"].as_u64().unwrap() as usize;
    let png = bin[offset..offset + length].to_vec();
    assert_eq!(&png[..8], SIGNATURE, "the seed's image is a PNG");
    (json, bin, view, png)
}

/// One PNG-structure mutation.
fn mutate_chunks(rng: &mut Rng, chunks: &mut Chunks, fix_crc: &mut bool) {
    let ihdr = chunks.iter().position(|(k, _, _)| k == b"IHDR");
    match rng.below(10) {
        // IHDR width or height.
        0 | 1 if ihdr.is_some() => {
            let data = &mut chunks[ihdr.unwrap()].1;
            let field = 4 * rng.below(2);
            let value = match rng.below(3) {
                0 => *rng.pick(&INTERESTING_U32),
                1 => *rng.pick(&[16384, 65535, 65536, 100_000, 1 << 20]),
                _ => rng.below(600) as u32,
            };
            if data.len() >= field + 4 {
                data[field..field + 4].copy_from_slice(&value.to_be_bytes());
            }
        }
        // IHDR bit depth, colour type, compression, filter, interlace.
        2 | 3 if ihdr.is_some() => {
            let data = &mut chunks[ihdr.unwrap()].1;
            let field = 8 + rng.below(5);
            let value = match field {
                8 => *rng.pick(&[0, 1, 2, 4, 8, 16, 3, 32, 255]),
                9 => *rng.pick(&[0, 1, 2, 3, 4, 5, 6, 7, 255]),
                _ => *rng.pick(&[0, 1, 2, 255]),
            };
            if data.len() > field {
                data[field] = value;
            }
        }
        // A chunk's data grows or shrinks (its length follows).
        4 if !chunks.is_empty() => {
            let i = rng.below(chunks.len());
            mutate_bytes(rng, &mut chunks[i].1);
        }
        // Drop, repeat or move a chunk.
        5 if !chunks.is_empty() => {
            let i = rng.below(chunks.len());
            match rng.below(3) {
                0 => {
                    chunks.remove(i);
                }
                1 => {
                    let c = chunks[i].clone();
                    chunks.insert(rng.below(chunks.len() + 1), c);
                }
                _ => {
                    let j = rng.below(chunks.len());
                    chunks.swap(i, j);
                }
            }
        }
        // A palette or transparency chunk of any size.
        6 => {
            let kind = *rng.pick(&[*b"PLTE", *b"tRNS", *b"gAMA", *b"sBIT", *b"acTL"]);
            let data: Vec<u8> = (0..rng.below(800)).map(|_| rng.next_u64() as u8).collect();
            let at = rng.below(chunks.len() + 1).max(1.min(chunks.len()));
            chunks.insert(at, (kind, data, 0));
        }
        // A wrong CRC.
        7 => *fix_crc = false,
        // A chunk's type.
        8 if !chunks.is_empty() => {
            let i = rng.below(chunks.len());
            chunks[i].0 = *rng.pick(&[*b"IHDR", *b"IDAT", *b"IEND", *b"ihdr", *b"fdAT"]);
        }
        _ => {
            if let Some(i) = chunks.iter().position(|(k, _, _)| k == b"IDAT") {
                mutate_bytes(rng, &mut chunks[i].1);
            }
        }
    }
}

/// Serialises chunks; CRCs recomputed when `fix_crc`, else the stored (now stale) ones.
fn join_png(chunks: &Chunks, fix_crc: bool) -> Vec<u8> {
    let mut out = SIGNATURE.to_vec();
    for (kind, data, stored) in chunks {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        out.extend_from_slice(kind);
        out.extend_from_slice(data);
        let c = if fix_crc { crc(kind, data) } else { *stored };
        out.extend_from_slice(&c.to_be_bytes());
    }
    out
}

/// A mutated PNG put back into the GLB: appended to BIN, the image's view pointed at it.
fn mutate_png_in_glb(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let (mut json, mut bin, view, png) = leaf_png(seed);
    let mut chunks = split_png(&png);
    let mut fix_crc = true;
    for _ in 0..1 + rng.below(3) {
        mutate_chunks(rng, &mut chunks, &mut fix_crc);
    }
    let mut png = join_png(&chunks, fix_crc);
    match rng.below(8) {
        0 => png.truncate(rng.below(png.len() + 1)),
        1 => {
            // A raw length field somewhere: point past the end or make it huge.
            let mut at = 8;
            let stop = rng.below(chunks.len().max(1));
            for (_, data, _) in chunks.iter().take(stop) {
                at += 12 + data.len();
            }
            if at + 4 <= png.len() {
                let v = *rng.pick(&INTERESTING_U32);
                png[at..at + 4].copy_from_slice(&v.to_be_bytes());
            }
        }
        _ => {}
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let offset = bin.len();
    bin.extend_from_slice(&png);
    json["bufferViews"][view]["byteOffset"] = Value::from(offset);
    json["bufferViews"][view]["byteLength"] = Value::from(png.len());
    json["buffers"][0]["byteLength"] = Value::from(bin.len());
    glb_from_parts(&json, bin)
}

#[test]
fn mutated_png_headers_in_a_glb_load_or_fail_cleanly() {
    let seeds = vec![ommscope::scene::generate::forest_glb(3, 1)];
    fuzz(
        "png",
        3000,
        &seeds,
        mutate_png_in_glb,
        Arc::new(load_and_check),
        loads,
    );
}
