//! A compute pipeline that runs the WGSL `uv2index_exact` (`shaders/index.wgsl`) over a
//! point list, for the parity tests against `micromap::index::exact::uv2index`.
//!
//! Setup: module → layout (group 0: points read-only, indices read-write) → pipeline →
//! per-call buffers and bind group. Cost per call: one upload of 16 bytes per point, one
//! dispatch of `ceil(n / 64)` workgroups, one readback of 4 bytes per point.

use super::GpuError;
use super::device::{GpuContext, read_buffer};
use super::scene_buffers::{storage_buffer, storage_entry};
use super::shaders::{PROBE_WORKGROUP, index_probe_module};

/// The compiled probe.
#[derive(Debug)]
pub struct IndexProbe {
    ctx: GpuContext,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

impl IndexProbe {
    /// Compiles the probe.
    pub fn new(ctx: &GpuContext) -> Result<IndexProbe, GpuError> {
        let (layout, pipeline) = ctx.scoped("index probe pipeline", || {
            let module = ctx
                .device
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some("index probe module"),
                    source: wgpu::ShaderSource::Wgsl(index_probe_module().into()),
                });
            let layout = ctx
                .device
                .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some("index probe layout"),
                    entries: &[storage_entry(0, true), storage_entry(1, false)],
                });
            let pipeline_layout =
                ctx.device
                    .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                        label: Some("index probe pipeline layout"),
                        bind_group_layouts: &[Some(&layout)],
                        immediate_size: 0,
                    });
            let pipeline = ctx
                .device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some("index probe pipeline"),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some("main"),
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                    cache: None,
                });
            (layout, pipeline)
        })?;
        Ok(IndexProbe {
            ctx: ctx.clone(),
            layout,
            pipeline,
        })
    }

    /// The GPU's index of each `(u, v, level)`, levels in `0..=12`.
    pub fn run(&self, points: &[([f32; 2], u32)]) -> Result<Vec<u32>, GpuError> {
        let ctx = &self.ctx;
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
        ctx.scoped("index probe dispatch", || {
            let bind_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("index probe bind group"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: input.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: output.as_entire_binding(),
                    },
                ],
            });
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("index probe encoder"),
                });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("index probe pass"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &bind_group, &[]);
                pass.dispatch_workgroups((points.len() as u32).div_ceil(PROBE_WORKGROUP), 1, 1);
            }
            ctx.queue.submit([encoder.finish()]);
        })?;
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
