//! The floor under an exact bake's preparation: one element-wise pass over a 1024² 8-bit
//! alpha texture that keeps, per 8-row band of texels (9 rows, as a tile row of squares reads
//! them), the lowest and highest code of every column, and nothing else (no tiles, no pyramid).
//! Built for baseline x86-64 (SSE2) and, where the CPU has it, compiled again for AVX2; the
//! least time of 2000 passes each. `cargo run --release --example texel_pass`
//!
//! Compare with `prepare` in `bench bake --peer meshopt` (`docs/bake-peer.md`).
use std::hint::black_box;
use std::time::Instant;

const SIDE: usize = 1024;

/// Per band, the column extremes of its 9 rows (the last band clamped).
#[inline(always)]
fn bands(codes: &[u8], lo: &mut [u8], hi: &mut [u8]) -> u32 {
    let mut checksum = 0u32;
    for band in 0..SIDE.div_ceil(8) {
        let first = (band * 8).saturating_sub(1);
        let last = (band * 8 + 8).min(SIDE - 1);
        lo.copy_from_slice(&codes[first * SIDE..][..SIDE]);
        hi.copy_from_slice(&codes[first * SIDE..][..SIDE]);
        for r in first + 1..=last {
            let row = &codes[r * SIDE..][..SIDE];
            for ((l, h), &c) in lo.iter_mut().zip(hi.iter_mut()).zip(row) {
                *l = (*l).min(c);
                *h = (*h).max(c);
            }
        }
        checksum = checksum.wrapping_add(lo[band] as u32 + hi[SIDE - 1 - band] as u32);
    }
    checksum
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn bands_avx2(codes: &[u8], lo: &mut [u8], hi: &mut [u8]) -> u32 {
    bands(codes, lo, hi)
}

fn least(mut pass: impl FnMut() -> u32) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..2000 {
        let start = Instant::now();
        black_box(pass());
        best = best.min(start.elapsed().as_secs_f64());
    }
    best * 1e6
}

fn main() {
    // The circle mask of `bench bake --peer meshopt`.
    let codes: Vec<u8> = (0..SIDE * SIDE)
        .map(|k| {
            let (x, y) = ((k % SIDE) as f64 + 0.5, (k / SIDE) as f64 + 0.5);
            if (x - 512.0).hypot(y - 512.0) < 384.0 {
                255
            } else {
                0
            }
        })
        .collect();
    let (mut lo, mut hi) = (vec![0u8; SIDE], vec![0u8; SIDE]);
    let sse2 = least(|| bands(&codes, &mut lo, &mut hi));
    println!("column extremes over 9-row bands of 1024² codes, SSE2: {sse2:.1} µs");
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        let avx2 = least(|| unsafe { bands_avx2(&codes, &mut lo, &mut hi) });
        println!("the same, compiled for AVX2: {avx2:.1} µs");
    }
}
