//! Frames of one flattened scene with one method: a median frame time, the counters per frame
//! and the image of the first frame, on the GPU ([`Renderer`]) or on the CPU reference tracer
//! (bit-identical images and counters, `tests/integration/gpu_parity.rs`).

use std::time::Instant;

use crate::gpu::{GpuContext, Renderer};
use crate::trace::{Camera, TraceScene};

use super::EvalError;

/// Where frames are traced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Tracer {
    /// The wgpu compute tracer on the default adapter (lavapipe here); frame time from
    /// timestamp queries when the adapter has them, else wall time with the readback.
    Gpu,
    /// The CPU reference tracer (all cores); frame time is its wall time.
    Cpu,
}

/// What the frames of one (scene, method, micromaps) gave.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FrameStats {
    /// Median frame time over the timed frames, milliseconds.
    pub frame_ms: f64,
    /// Any-hit invocations per frame (the same every frame: one camera).
    pub anyhit_per_frame: f64,
    /// Texture fallbacks after an unknown state, per frame.
    pub fallbacks_per_frame: f64,
    /// Rays per frame.
    pub rays_per_frame: f64,
    /// Bytes the method reads beyond the geometry (`TraceScene::memory`).
    pub method_bytes: u64,
    /// The first frame's pixels (not serialised).
    #[serde(skip)]
    pub pixels: Vec<u32>,
}

/// Renders `warmup + frames` frames of `flat` at `camera`, `width × height`; the first one is
/// read back for its pixels. `frames` is at least 1.
pub fn measure(
    gpu: Option<&GpuContext>,
    flat: &TraceScene,
    camera: &Camera,
    (width, height): (u32, u32),
    warmup: usize,
    frames: usize,
) -> Result<FrameStats, EvalError> {
    let frame = flat.frame(camera, width, height)?;
    let frames = frames.max(1);
    let mut times = Vec::with_capacity(frames);
    let mut pixels = Vec::new();
    let mut counters = None;
    match gpu {
        Some(ctx) => {
            let renderer = Renderer::new(ctx, flat, width, height)?;
            for k in 0..warmup + frames {
                let r = renderer.render(&frame, k == 0)?;
                if let Some(p) = r.pixels {
                    pixels = p;
                }
                if k >= warmup {
                    times.push(r.gpu_seconds.unwrap_or(r.wall_seconds) * 1e3);
                    counters.get_or_insert(r.counters);
                }
            }
        }
        None => {
            for k in 0..warmup + frames {
                let start = Instant::now();
                let (p, c) = flat.render_cpu(&frame);
                let ms = start.elapsed().as_secs_f64() * 1e3;
                if k == 0 {
                    pixels = p;
                }
                if k >= warmup {
                    times.push(ms);
                    counters.get_or_insert(c);
                }
            }
        }
    }
    times.sort_by(f64::total_cmp);
    let c = counters.unwrap_or_default();
    Ok(FrameStats {
        frame_ms: times[times.len() / 2],
        anyhit_per_frame: c.any_hits as f64,
        fallbacks_per_frame: c.fallbacks as f64,
        rays_per_frame: c.rays as f64,
        method_bytes: flat.memory.total(),
        pixels,
    })
}

/// Fraction of pixels of `image` that differ from `reference` (both packed RGBA8, same size).
pub fn pixel_error(image: &[u32], reference: &[u32]) -> f64 {
    if reference.is_empty() || image.len() != reference.len() {
        return 1.0;
    }
    let differ = image.iter().zip(reference).filter(|(a, b)| a != b).count();
    differ as f64 / reference.len() as f64
}
