//! The one-shot compute pipeline the parity probes ([`super::index_probe`],
//! [`super::alpha_probe`], [`super::tree_probe`]) share: one module, one bind group of
//! their own buffers (after the scene's group 0 where they read a scene), one dispatch of
//! `ceil(n / 64)` workgroups ([`PROBE_WORKGROUP`]) per call, no timestamps.
//!
//! | group | with a scene | without |
//! | ---: | --- | --- |
//! | 0 | the scene ([`super::scene_buffers`]) | the probe's buffers |
//! | 1 | the probe's buffers | — |
//!
//! The probe's buffers are bound at 0, 1, 2… in the order given. Every object is labelled
//! `"{name} module"`, `"{name} pass"`…; the error scopes are `"{name} pipeline"` and
//! `"{name} dispatch"`.

use super::GpuError;
use super::device::GpuContext;
use super::shaders::PROBE_WORKGROUP;

/// A compiled probe pipeline and the layout of its own group.
#[derive(Debug)]
pub struct ProbePipeline {
    ctx: GpuContext,
    name: &'static str,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

impl ProbePipeline {
    /// Compiles `source` (entry point `main`) with its own group of `entries`, after
    /// `scene_layout` as group 0 when given. Cost: one shader compile.
    pub fn new(
        ctx: &GpuContext,
        name: &'static str,
        source: String,
        entries: &[wgpu::BindGroupLayoutEntry],
        scene_layout: Option<&wgpu::BindGroupLayout>,
    ) -> Result<ProbePipeline, GpuError> {
        let (layout, pipeline) = ctx.scoped(&format!("{name} pipeline"), || {
            let module_label = format!("{name} module");
            let module = ctx
                .device
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some(&module_label),
                    source: wgpu::ShaderSource::Wgsl(source.into()),
                });
            let layout_label = format!("{name} layout");
            let layout = ctx
                .device
                .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some(&layout_label),
                    entries,
                });
            let pipeline_layout_label = format!("{name} pipeline layout");
            let groups: Vec<Option<&wgpu::BindGroupLayout>> = scene_layout
                .into_iter()
                .chain([&layout])
                .map(Some)
                .collect();
            let pipeline_layout =
                ctx.device
                    .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                        label: Some(&pipeline_layout_label),
                        bind_group_layouts: &groups,
                        immediate_size: 0,
                    });
            let pipeline_label = format!("{name} pipeline");
            // The probes read any scene split over every binding (correct for every blob;
            // they are not timed).
            let blob_constants = [
                ("BLOB_PART_SHIFT", ctx.blob_part_shift as f64),
                ("BLOB_PARTS", super::device::BLOB_PARTS as f64),
            ];
            let pipeline = ctx
                .device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(&pipeline_label),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some("main"),
                    // A module that reads a scene reads its blob (`scene.wgsl`).
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: match scene_layout {
                            Some(_) => &blob_constants,
                            None => &[],
                        },
                        ..Default::default()
                    },
                    cache: None,
                });
            (layout, pipeline)
        })?;
        Ok(ProbePipeline {
            ctx: ctx.clone(),
            name,
            layout,
            pipeline,
        })
    }

    /// The device.
    pub fn ctx(&self) -> &GpuContext {
        &self.ctx
    }

    /// One dispatch over `items` invocations with `buffers` bound at 0, 1, 2… of the probe's
    /// group (and `scene` as group 0 when the pipeline was made with a scene layout).
    /// Submits and returns; a readback of an output buffer waits for it.
    pub fn dispatch(
        &self,
        scene: Option<&wgpu::BindGroup>,
        buffers: &[&wgpu::Buffer],
        items: usize,
    ) -> Result<(), GpuError> {
        let ctx = &self.ctx;
        let name = self.name;
        ctx.scoped(&format!("{name} dispatch"), || {
            let entries: Vec<wgpu::BindGroupEntry<'_>> = buffers
                .iter()
                .enumerate()
                .map(|(i, b)| wgpu::BindGroupEntry {
                    binding: i as u32,
                    resource: b.as_entire_binding(),
                })
                .collect();
            let group_label = format!("{name} bind group");
            let bind_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(&group_label),
                layout: &self.layout,
                entries: &entries,
            });
            let encoder_label = format!("{name} encoder");
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some(&encoder_label),
                });
            {
                let pass_label = format!("{name} pass");
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(&pass_label),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.pipeline);
                let mut group = 0;
                if let Some(scene) = scene {
                    pass.set_bind_group(group, scene, &[]);
                    group += 1;
                }
                pass.set_bind_group(group, &bind_group, &[]);
                pass.dispatch_workgroups((items as u32).div_ceil(PROBE_WORKGROUP), 1, 1);
            }
            ctx.queue.submit([encoder.finish()]);
        })
    }
}
