//! A compute pipeline that runs the WGSL alpha test (`shaders/alpha.wgsl`) over
//! `(material, uv)` samples of an uploaded [`TraceScene`], for the parity tests against
//! `AlphaTest::passes` and `trace::cpu`.
//!
//! Setup: module → layouts (group 0 the scene's, group 1 samples + results) → pipeline →
//! per-call buffers and bind group. Cost per call: 16 bytes up and 8 bytes back per sample.

use super::GpuError;
use super::device::{GpuContext, read_buffer};
use super::scene_buffers::{SceneBuffers, storage_buffer, storage_entry};
use super::shaders::{PROBE_WORKGROUP, alpha_probe_module};
use crate::trace::TraceScene;

/// The compiled probe with its scene.
#[derive(Debug)]
pub struct AlphaProbe {
    ctx: GpuContext,
    scene: SceneBuffers,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

impl AlphaProbe {
    /// Uploads `scene` (built for a method that reads the alpha texels: `texture` or
    /// `raw4`) and compiles the probe.
    pub fn new(ctx: &GpuContext, scene: &TraceScene) -> Result<AlphaProbe, GpuError> {
        let scene_buffers = SceneBuffers::new(ctx, scene)?;
        let (layout, pipeline) = ctx.scoped("alpha probe pipeline", || {
            let module = ctx
                .device
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some("alpha probe module"),
                    source: wgpu::ShaderSource::Wgsl(alpha_probe_module().into()),
                });
            let layout = ctx
                .device
                .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some("alpha probe layout"),
                    entries: &[storage_entry(0, true), storage_entry(1, false)],
                });
            let pipeline_layout =
                ctx.device
                    .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                        label: Some("alpha probe pipeline layout"),
                        bind_group_layouts: &[Some(&scene_buffers.layout), Some(&layout)],
                        immediate_size: 0,
                    });
            let pipeline = ctx
                .device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some("alpha probe pipeline"),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some("main"),
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                    cache: None,
                });
            (layout, pipeline)
        })?;
        Ok(AlphaProbe {
            ctx: ctx.clone(),
            scene: scene_buffers,
            layout,
            pipeline,
        })
    }

    /// `(alpha, passes)` on the GPU for each `(material, uv)`.
    pub fn run(&self, samples: &[(u32, [f32; 2])]) -> Result<Vec<(f32, bool)>, GpuError> {
        let ctx = &self.ctx;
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
        ctx.scoped("alpha probe dispatch", || {
            let bind_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("alpha probe bind group"),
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
                    label: Some("alpha probe encoder"),
                });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("alpha probe pass"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &self.scene.bind_group, &[]);
                pass.set_bind_group(1, &bind_group, &[]);
                pass.dispatch_workgroups((samples.len() as u32).div_ceil(PROBE_WORKGROUP), 1, 1);
            }
            ctx.queue.submit([encoder.finish()]);
        })?;
        let bytes = read_buffer(ctx, &output, size.max(16) as u64, "probe results")?;
        let words: Vec<u32> = bytemuck::pod_collect_to_vec(&bytes[..size]);
        Ok(words
            .chunks(2)
            .map(|w| (f32::from_bits(w[0]), w[1] == 1))
            .collect())
    }
}
