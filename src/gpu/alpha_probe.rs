//! A compute pipeline that runs the WGSL alpha test (`shaders/alpha.wgsl`) over
//! `(material, uv)` samples of an uploaded [`TraceScene`], for the parity tests against
//! `AlphaTest::passes` and `trace::cpu`.
//!
//! Setup: module → layouts (group 0 the scene's, group 1 samples + results) → pipeline →
//! per-call buffers and bind group ([`super::probe::ProbePipeline`]). Cost per call: 16
//! bytes up and 8 bytes back per sample.

use super::GpuError;
use super::device::{GpuContext, read_buffer};
use super::probe::ProbePipeline;
use super::scene_buffers::{SceneBuffers, storage_buffer, storage_entry};
use super::shaders::alpha_probe_module;
use crate::trace::TraceScene;

/// The compiled probe with its scene.
#[derive(Debug)]
pub struct AlphaProbe {
    scene: SceneBuffers,
    probe: ProbePipeline,
}

impl AlphaProbe {
    /// Uploads `scene` (built for a method that reads the alpha texels: `texture` or
    /// `raw4`) and compiles the probe.
    pub fn new(ctx: &GpuContext, scene: &TraceScene) -> Result<AlphaProbe, GpuError> {
        let scene_buffers = SceneBuffers::new(ctx, scene)?;
        let probe = ProbePipeline::new(
            ctx,
            "alpha probe",
            alpha_probe_module(),
            &[storage_entry(0, true), storage_entry(1, false)],
            Some(&scene_buffers.layout),
        )?;
        Ok(AlphaProbe {
            scene: scene_buffers,
            probe,
        })
    }

    /// `(alpha, passes)` on the GPU for each `(material, uv)`.
    pub fn run(&self, samples: &[(u32, [f32; 2])]) -> Result<Vec<(f32, bool)>, GpuError> {
        let ctx = self.probe.ctx();
        let words: Vec<u32> = samples
            .iter()
            .flat_map(|&(m, [u, v])| [u.to_bits(), v.to_bits(), m, 0])
            .collect();
        let input = storage_buffer(
            ctx,
            "probe samples",
            bytemuck::cast_slice(&words),
            wgpu::BufferUsages::empty(),
        )?;
        let size = 8 * samples.len();
        let output = storage_buffer(
            ctx,
            "probe results",
            &vec![0u8; size],
            wgpu::BufferUsages::COPY_SRC,
        )?;
        self.probe.dispatch(
            Some(&self.scene.bind_group),
            &[&input, &output],
            samples.len(),
        )?;
        let bytes = read_buffer(ctx, &output, size.max(16) as u64, "probe results")?;
        let words: Vec<u32> = bytemuck::pod_collect_to_vec(&bytes[..size]);
        Ok(words
            .chunks(2)
            .map(|w| (f32::from_bits(w[0]), w[1] == 1))
            .collect())
    }
}
