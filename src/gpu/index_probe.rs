//! A compute pipeline that runs the WGSL `uv2index_exact` (`shaders/index.wgsl`) over a
//! point list, for the parity tests against `micromap::index::exact::uv2index`.
//!
//! Setup: module → layout (group 0: points read-only, indices read-write) → pipeline →
//! per-call buffers and bind group ([`super::probe::ProbePipeline`]). Cost per call: one
//! upload of 16 bytes per point, one dispatch of `ceil(n / 64)` workgroups, one readback of
//! 4 bytes per point.

use super::GpuError;
use super::device::{GpuContext, read_buffer};
use super::probe::ProbePipeline;
use super::scene_buffers::{storage_buffer, storage_entry};
use super::shaders::index_probe_module;

/// The compiled probe.
#[derive(Debug)]
pub struct IndexProbe {
    probe: ProbePipeline,
}

impl IndexProbe {
    /// Compiles the probe.
    pub fn new(ctx: &GpuContext) -> Result<IndexProbe, GpuError> {
        Ok(IndexProbe {
            probe: ProbePipeline::new(
                ctx,
                "index probe",
                index_probe_module(),
                &[storage_entry(0, true), storage_entry(1, false)],
                None,
            )?,
        })
    }

    /// The GPU's index of each `(u, v, level)`, levels in `0..=12`.
    pub fn run(&self, points: &[([f32; 2], u32)]) -> Result<Vec<u32>, GpuError> {
        let ctx = self.probe.ctx();
        let words: Vec<u32> = points
            .iter()
            .flat_map(|&([u, v], level)| [u.to_bits(), v.to_bits(), level.min(12), 0])
            .collect();
        let input = storage_buffer(
            ctx,
            "probe points",
            bytemuck::cast_slice(&words),
            wgpu::BufferUsages::empty(),
        )?;
        let output = storage_buffer(
            ctx,
            "probe indices",
            &vec![0u8; 4 * points.len()],
            wgpu::BufferUsages::COPY_SRC,
        )?;
        self.probe
            .dispatch(None, &[&input, &output], points.len())?;
        let bytes = read_buffer(
            ctx,
            &output,
            4 * points.len().max(4) as u64,
            "probe indices",
        )?;
        Ok(bytemuck::pod_collect_to_vec::<u8, u32>(
            &bytes[..4 * points.len()],
        ))
    }
}
