//! A compute pipeline that runs the WGSL succinct-tree look-ups (`shaders/tree.wgsl`:
//! `talk_state`, `level_order_state`) over `(map, u, v)` queries of an uploaded
//! [`TraceScene`] built for a tree method, for the parity tests against
//! `micromap::succinct` and `trace::cpu`.
//!
//! Setup: module → layouts (group 0 the scene's; group 1 queries, states, the map table's
//! offset as a uniform) → pipeline → per-call buffers and bind group. Cost per call: 16 bytes
//! up and 4 bytes back per query, one dispatch of `ceil(n / 64)` workgroups.

use super::GpuError;
use super::device::{GpuContext, read_buffer};
use super::scene_buffers::{SceneBuffers, storage_buffer, storage_entry};
use super::shaders::{PROBE_WORKGROUP, tree_probe_module};
use crate::micromap::succinct::Layout;
use crate::trace::{TraceError, TraceScene};

/// The compiled probe with its scene.
#[derive(Debug)]
pub struct TreeProbe {
    ctx: GpuContext,
    scene: SceneBuffers,
    layout_code: u32,
    map_table: u32,
    maps: u32,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

impl TreeProbe {
    /// Uploads `scene` (built for a `tree*` method; `maps` = the bake's map count) and
    /// compiles the probe.
    pub fn new(ctx: &GpuContext, scene: &TraceScene, maps: usize) -> Result<TreeProbe, GpuError> {
        let layout_code = match scene.method.tree_layout() {
            Some(Layout::Talk) => 0,
            Some(Layout::LevelOrder) => 1,
            _ => {
                return Err(GpuError::Trace(TraceError::Tree(format!(
                    "the tree probe needs a scene built for a tree method, not {}",
                    scene.method
                ))));
            }
        };
        let scene_buffers = SceneBuffers::new(ctx, scene)?;
        let (layout, pipeline) = ctx.scoped("tree probe pipeline", || {
            let module = ctx
                .device
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some("tree probe module"),
                    source: wgpu::ShaderSource::Wgsl(tree_probe_module().into()),
                });
            let uniform = wgpu::BindGroupLayoutEntry {
                binding: 2,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            };
            let layout = ctx
                .device
                .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some("tree probe layout"),
                    entries: &[storage_entry(0, true), storage_entry(1, false), uniform],
                });
            let pipeline_layout =
                ctx.device
                    .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                        label: Some("tree probe pipeline layout"),
                        bind_group_layouts: &[Some(&scene_buffers.layout), Some(&layout)],
                        immediate_size: 0,
                    });
            let pipeline = ctx
                .device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some("tree probe pipeline"),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some("main"),
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                    cache: None,
                });
            (layout, pipeline)
        })?;
        Ok(TreeProbe {
            ctx: ctx.clone(),
            scene: scene_buffers,
            layout_code,
            map_table: scene.map_table,
            maps: u32::try_from(maps).map_err(|_| TraceError::TooLarge("micromaps"))?,
            layout,
            pipeline,
        })
    }

    /// The GPU's 2-bit state of map `map` at each `(u, v)`. A map index past the bake's maps
    /// is an error.
    pub fn run(&self, queries: &[(u32, [f32; 2])]) -> Result<Vec<u32>, GpuError> {
        self.run_kind(queries, self.layout_code)
    }

    /// For a talk-layout scene: the leaf the WGSL walk ends in, `(node bit, value index)`
    /// per query (`Talk::trace`'s `leaf.node_bit` and `leaf.value_index`).
    pub fn talk_leaves(&self, queries: &[(u32, [f32; 2])]) -> Result<Vec<(u32, u32)>, GpuError> {
        if self.layout_code != 0 {
            return Err(GpuError::Validation {
                what: "tree probe".to_owned(),
                message: "talk leaves need a scene built for tree2 or tree4".to_owned(),
            });
        }
        let t = self.run_kind(queries, 2)?;
        let d = self.run_kind(queries, 3)?;
        Ok(t.into_iter().zip(d).collect())
    }

    fn run_kind(&self, queries: &[(u32, [f32; 2])], kind: u32) -> Result<Vec<u32>, GpuError> {
        let ctx = &self.ctx;
        if let Some(&(m, _)) = queries.iter().find(|(m, _)| *m >= self.maps) {
            return Err(GpuError::Validation {
                what: "tree probe".to_owned(),
                message: format!("map {m} past the scene's {} maps", self.maps),
            });
        }
        let words: Vec<u32> = queries
            .iter()
            .flat_map(|&(m, [u, v])| [u.to_bits(), v.to_bits(), m, kind])
            .collect();
        let input = storage_buffer(
            ctx,
            "tree probe queries",
            bytemuck::cast_slice(&words),
            wgpu::BufferUsages::empty(),
        )?;
        let size = 4 * queries.len();
        let output = storage_buffer(
            ctx,
            "tree probe states",
            &vec![0u8; size.max(16)],
            wgpu::BufferUsages::COPY_SRC,
        )?;
        let table = ctx.scoped("tree probe table", || {
            use wgpu::util::DeviceExt;
            ctx.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("tree probe table"),
                    contents: bytemuck::cast_slice(&[self.map_table, 0, 0, 0]),
                    usage: wgpu::BufferUsages::UNIFORM,
                })
        })?;
        ctx.scoped("tree probe dispatch", || {
            let bind_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("tree probe bind group"),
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
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: table.as_entire_binding(),
                    },
                ],
            });
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("tree probe encoder"),
                });
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("tree probe pass"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &self.scene.bind_group, &[]);
                pass.set_bind_group(1, &bind_group, &[]);
                pass.dispatch_workgroups((queries.len() as u32).div_ceil(PROBE_WORKGROUP), 1, 1);
            }
            ctx.queue.submit([encoder.finish()]);
        })?;
        let bytes = read_buffer(ctx, &output, size.max(16) as u64, "tree probe states")?;
        Ok(bytemuck::pod_collect_to_vec::<u8, u32>(&bytes[..size]))
    }
}
