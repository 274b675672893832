//! Fuzzing the PNG (and JPEG) texture inside a GLB: the alpha-masked leaf material's PNG (a buffer-view
//! image of a generated forest) with its IHDR width, height, bit depth, colour type,
//! compression, filter and interlace fields changed to edge values, chunk lengths off,
//! CRCs wrong or recomputed, chunks dropped, repeated or reordered, IDAT bytes edited and
//! the file truncated; the mutated PNG is appended to the BIN chunk and the image's buffer
//! view pointed at it, then the GLB is loaded by `ommscope::scene::load::load_slice`.
//!
//! The same for JPEG (`mutated_jpeg_headers…`): the leaf texture re-encoded as colour and
//! greyscale JPEG, its frame header (precision, size, components, sampling factors, table
//! numbers) and frame type, segments, restart interval and scan bytes mutated.
//!
//! Budget: 3 000 cases each (`OMMSCOPE_FUZZ_CASES` overrides; PNG about 3 s, JPEG about
//! 7 s in the debug test build on 2 cores), each within 2 s and 1 GiB (`fuzz_harness`). JPEG
//! frames are kept to at most 2^22 texels (see `mutate_jpeg_in_glb`).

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
    let found = leaf_image(glb);
    assert_eq!(&found.3[..8], SIGNATURE, "the seed's image is a PNG");
    found
}

/// The leaf image of a seed GLB: (JSON, BIN, the image's view index, the image's bytes).
fn leaf_image(glb: &[u8]) -> (Value, Vec<u8>, usize, Vec<u8>) {
    let (json, bin) = glb_parts(glb);
    let view = json["images"][0]["bufferView"].as_u64().unwrap() as usize;
    let offset = json["bufferViews"][view]["byteOffset"]
        .as_u64()
        .unwrap_or(0) as usize;
    let length = json["bufferViews"][view]["byteLength"].as_u64().unwrap() as usize;
    let bytes = bin[offset..offset + length].to_vec();
    (json, bin, view, bytes)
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

/// `image` put into the seed GLB in place of the leaf PNG: appended to BIN, the image's view
/// pointed at it, its `mimeType` set.
fn replace_leaf_image(seed: &[u8], image: &[u8], mime: &str) -> Vec<u8> {
    let (mut json, mut bin, view, _) = leaf_image(seed);
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let offset = bin.len();
    bin.extend_from_slice(image);
    json["bufferViews"][view]["byteOffset"] = Value::from(offset);
    json["bufferViews"][view]["byteLength"] = Value::from(image.len());
    json["buffers"][0]["byteLength"] = Value::from(bin.len());
    json["images"][0]["mimeType"] = Value::from(mime);
    glb_from_parts(&json, bin)
}

/// A mutated PNG put back into the GLB.
fn mutate_png_in_glb(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let (_, _, _, png) = leaf_png(seed);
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
    replace_leaf_image(seed, &png, "image/png")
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

// ---------------------------------------------------------------------------------------------
// JPEG: the loader decodes JPEG textures too.

/// A JPEG's segments before the scan (marker, payload), and the rest from the SOS marker on.
fn split_jpeg(jpeg: &[u8]) -> (Vec<(u8, Vec<u8>)>, Vec<u8>) {
    let mut segments = Vec::new();
    let mut at = 2; // after SOI
    while at + 4 <= jpeg.len() && jpeg[at] == 0xff && jpeg[at + 1] != 0xda {
        let len = u16::from_be_bytes([jpeg[at + 2], jpeg[at + 3]]) as usize;
        segments.push((jpeg[at + 1], jpeg[at + 4..at + 2 + len].to_vec()));
        at += 2 + len;
    }
    (segments, jpeg[at..].to_vec())
}

fn join_jpeg(segments: &[(u8, Vec<u8>)], rest: &[u8]) -> Vec<u8> {
    let mut out = vec![0xff, 0xd8];
    for (marker, payload) in segments {
        out.extend_from_slice(&[0xff, *marker]);
        out.extend_from_slice(&((payload.len() + 2).min(0xffff) as u16).to_be_bytes());
        out.extend_from_slice(payload);
    }
    out.extend_from_slice(rest);
    out
}

/// The leaf texture as JPEG (colour and greyscale) in the forest.
fn jpeg_seeds() -> Vec<Vec<u8>> {
    let forest = ommscope::scene::generate::forest_glb(3, 1);
    let (_, _, _, png) = leaf_png(&forest);
    let leaf = image::load_from_memory(&png).unwrap();
    [
        leaf.to_rgb8().into(),
        image::DynamicImage::from(leaf.to_luma8()),
    ]
    .iter()
    .map(|img: &image::DynamicImage| {
        let mut jpeg = Vec::new();
        img.write_with_encoder(image::codecs::jpeg::JpegEncoder::new_with_quality(
            &mut jpeg, 80,
        ))
        .unwrap();
        replace_leaf_image(&forest, &jpeg, "image/jpeg")
    })
    .collect()
}

/// One JPEG-structure mutation: frame header fields (precision, size, components, sampling
/// factors, table numbers), the frame type, segment payloads and lengths, a restart interval,
/// the scan's bytes, truncation.
fn mutate_jpeg(rng: &mut Rng, segments: &mut Vec<(u8, Vec<u8>)>, rest: &mut Vec<u8>) {
    let sof = segments
        .iter()
        .position(|(m, _)| matches!(m, 0xc0..=0xc3 | 0xc5..=0xc7 | 0xc9..=0xcb | 0xcd..=0xcf));
    match rng.below(9) {
        0 | 1 if sof.is_some() => {
            let frame = &mut segments[sof.unwrap()].1;
            let field = rng.below(6);
            let u16s = [0u16, 1, 2, 7, 8, 255, 256, 4096, 16384, 65500, 65535];
            match field {
                0 if !frame.is_empty() => frame[0] = *rng.pick(&[0, 1, 8, 12, 16, 255]),
                1 | 2 if frame.len() >= 5 => {
                    let at = 1 + 2 * (field - 1);
                    let v = *rng.pick(&u16s);
                    frame[at..at + 2].copy_from_slice(&v.to_be_bytes());
                }
                3 if frame.len() > 5 => frame[5] = *rng.pick(&[0, 1, 2, 3, 4, 5, 255]),
                _ if frame.len() > 6 => {
                    let i = 6 + rng.below(frame.len() - 6);
                    frame[i] = *rng.pick(&[0, 0x11, 0x22, 0x44, 0x41, 0x14, 0xff, 3, 4]);
                }
                _ => {}
            }
        }
        2 if sof.is_some() => {
            segments[sof.unwrap()].0 = *rng.pick(&[0xc0, 0xc1, 0xc2, 0xc3, 0xc5, 0xc9, 0xcf]);
        }
        3 | 4 if !segments.is_empty() => {
            let i = rng.below(segments.len());
            mutate_bytes(rng, &mut segments[i].1);
        }
        5 => {
            let interval = *rng.pick(&[0u16, 1, 7, 65535]);
            segments.push((0xdd, interval.to_be_bytes().to_vec()));
        }
        6 if !segments.is_empty() => {
            let i = rng.below(segments.len());
            if rng.chance(0.5) {
                segments.remove(i);
            } else {
                let s = segments[i].clone();
                segments.insert(rng.below(segments.len() + 1), s);
            }
        }
        7 => {
            let n = rng.below(rest.len() + 1);
            rest.truncate(n);
        }
        _ => {
            for _ in 0..1 + rng.below(4) {
                mutate_bytes(rng, rest);
            }
        }
    }
}

fn mutate_jpeg_in_glb(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let (_, _, _, jpeg) = leaf_image(seed);
    let (mut segments, mut rest) = split_jpeg(&jpeg);
    for _ in 0..1 + rng.below(3) {
        mutate_jpeg(rng, &mut segments, &mut rest);
    }
    // At most 2^22 texels: a JPEG decodes to whatever size its frame claims, and past that
    // the missing texel limit costs seconds and gigabytes (the 13 000² test below covers it,
    // as a separate process).
    for (marker, frame) in &mut segments {
        if matches!(marker, 0xc0..=0xcf) && frame.len() >= 5 {
            let side = |i: usize| u16::from_be_bytes([frame[i], frame[i + 1]]) as u64;
            if side(1) * side(3) > 1 << 22 {
                frame[1..3].copy_from_slice(&16u16.to_be_bytes());
            }
        }
    }
    replace_leaf_image(seed, &join_jpeg(&segments, &rest), "image/jpeg")
}

#[test]
fn mutated_jpeg_headers_in_a_glb_load_or_fail_cleanly() {
    fuzz(
        "jpeg",
        3000,
        &jpeg_seeds(),
        mutate_jpeg_in_glb,
        Arc::new(load_and_check),
        loads,
    );
}

/// Found by hand while sizing the JPEG fuzzer: a few-KB JPEG whose frame header claims
/// 13 000 × 13 000 texels (under the `image` crate's 512 MiB decode limit as RGB) decodes to
/// a grey image; then the texture conversion (RGBA8 plus an `f32` alpha per texel) and the
/// baker's per-texel square grid (`micromap::bake::grid`, 676 MB more) need over 3 GB:
/// `ommscope stats`
/// aborts with `memory allocation of 676208016 bytes failed` after ~12 s (debug build).
/// Run as a process under the 3 GiB address-space cap, since in-process the fuzz cap would
/// abort the whole test binary. It must end within the deadline without a signal: an answer,
/// or (the likely fix, a texel limit) a clear error that names the image.
#[test]
fn a_tiny_jpeg_claiming_13000_squared_texels_ends_cleanly_under_the_cap() {
    let glb = jpeg_seeds().remove(0);
    let (_, _, _, jpeg) = leaf_image(&glb);
    let (mut segments, rest) = split_jpeg(&jpeg);
    let frame = segments.iter_mut().find(|(m, _)| *m == 0xc0).unwrap();
    frame.1[1..3].copy_from_slice(&13000u16.to_be_bytes());
    frame.1[3..5].copy_from_slice(&13000u16.to_be_bytes());
    let hostile = replace_leaf_image(&glb, &join_jpeg(&segments, &rest), "image/jpeg");
    let dir = std::env::temp_dir().join(format!("ommscope-fuzz-jpeg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("huge-frame.glb");
    std::fs::write(&path, &hostile).unwrap();
    let run = super::capped::run_capped(
        &["stats", path.to_str().unwrap(), "--level", "1"],
        std::time::Duration::from_secs(20),
    );
    let _ = std::fs::remove_dir_all(&dir);
    if run.code != Some(0) {
        run.assert_error(&["leaf"]);
    }
    assert!(!run.timed_out, "{run:#?}");
}
