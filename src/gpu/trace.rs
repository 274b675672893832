//! The trace pipeline (`shaders/trace.wgsl`) and a renderer that runs it frame by frame.
//!
//! Setup, in order: module → frame layout (group 1) → pipeline layout (scene group 0 +
//! group 1) → pipeline with the method's `METHOD` override constant → per-frame buffers
//! and bind group. One pipeline per method: the method's any-hit code is chosen when the
//! pipeline is created, and the other methods' branches are constant-false.
//!
//! Group 1:
//!
//! | binding | resource | size |
//! | ---: | --- | --- |
//! | 0 | `frame` uniform ([`GpuFrame`]) | 128 B |
//! | 1 | `image`, packed RGBA8, read-write | `4 · width · height` B |
//! | 2 | `counters`, `array<atomic<u32>, 4>` ([`Counters`]) | 16 B |

use std::time::Instant;

use super::GpuError;
use super::device::{GpuContext, map_read};
use super::scene_buffers::{SceneBuffers, storage_buffer, storage_entry};
use super::shaders::{TRACE_WORKGROUP, trace_module};
use crate::trace::layout::{Counters, GpuFrame, OVERLAY_OFF, OVERLAY_STATES};
use crate::trace::{Method, TraceScene, check_size};

/// Binding of the frame uniform in group 1.
pub const BINDING_FRAME: u32 = 0;
/// Binding of the image.
pub const BINDING_IMAGE: u32 = 1;
/// Binding of the counters.
pub const BINDING_COUNTERS: u32 = 2;

/// The compiled trace pipeline of one method.
#[derive(Debug)]
pub struct TracePipeline {
    /// The method compiled in.
    pub method: Method,
    /// Layout of group 1.
    pub frame_layout: wgpu::BindGroupLayout,
    /// The pipeline.
    pub pipeline: wgpu::ComputePipeline,
}

impl TracePipeline {
    /// Compiles `trace.wgsl` for `method` against the scene layout (group 0).
    /// Cost: one shader compile, ~0.2 s on lavapipe.
    pub fn new(
        ctx: &GpuContext,
        scene_layout: &wgpu::BindGroupLayout,
        method: Method,
    ) -> Result<TracePipeline, GpuError> {
        method.check().map_err(crate::trace::TraceError::from)?;
        ctx.scoped("trace pipeline", || {
            let trace_module = ctx
                .device
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some("trace module"),
                    source: wgpu::ShaderSource::Wgsl(trace_module().into()),
                });
            let uniform = wgpu::BindGroupLayoutEntry {
                binding: BINDING_FRAME,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            };
            let frame_layout =
                ctx.device
                    .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some("frame layout"),
                        entries: &[
                            uniform,
                            storage_entry(BINDING_IMAGE, false),
                            storage_entry(BINDING_COUNTERS, false),
                        ],
                    });
            let trace_layout = ctx
                .device
                .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("trace layout"),
                    bind_group_layouts: &[Some(scene_layout), Some(&frame_layout)],
                    immediate_size: 0,
                });
            let label = format!("trace pipeline ({method})");
            let pipeline = ctx
                .device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(&label),
                    layout: Some(&trace_layout),
                    module: &trace_module,
                    entry_point: Some("main"),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &[("METHOD", method.code() as f64)],
                        zero_initialize_workgroup_memory: false,
                    },
                    cache: None,
                });
            TracePipeline {
                method,
                frame_layout,
                pipeline,
            }
        })
    }
}

/// What one frame gave.
#[derive(Clone, Debug)]
pub struct FrameResult {
    /// `width · height` packed RGBA8 pixels (red lowest), row 0 at the top, when asked for.
    pub pixels: Option<Vec<u32>>,
    /// The frame's counters.
    pub counters: Counters,
    /// GPU time of the trace pass from timestamp queries, seconds (`None` without
    /// `TIMESTAMP_QUERY`).
    pub gpu_seconds: Option<f64>,
    /// Wall time from submit to the GPU being idle, seconds (includes the readback).
    pub wall_seconds: f64,
}

/// What a frame shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize)]
pub enum View {
    /// The shaded image (Lambert, sun shadows).
    #[default]
    Shaded,
    /// The any-hit debug overlay: each primary hit coloured by the micromap state the
    /// method found (opaque, unknown with fallback, the texture test) or as opaque geometry,
    /// tinted where the ray skipped transparent or rejected candidates
    /// ([`OVERLAY_STATES`] has the palette). No shadow rays.
    OmmStates,
}

impl View {
    /// The [`GpuFrame::overlay`] value.
    pub const fn overlay(self) -> u32 {
        match self {
            View::Shaded => OVERLAY_OFF,
            View::OmmStates => OVERLAY_STATES,
        }
    }

    /// `frame` showing this view (the CPU tracer reads the same field).
    pub fn apply(self, frame: &GpuFrame) -> GpuFrame {
        GpuFrame {
            overlay: self.overlay(),
            ..*frame
        }
    }
}

/// A scene on the GPU, one method's pipeline and the buffers of a fixed-size frame.
#[derive(Debug)]
pub struct Renderer {
    view: View,
    ctx: GpuContext,
    /// The scene's buffers (group 0).
    pub scene: SceneBuffers,
    /// The pipeline.
    pub pipeline: TracePipeline,
    width: u32,
    height: u32,
    frame_buffer: wgpu::Buffer,
    image: wgpu::Buffer,
    counters: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
    image_staging: wgpu::Buffer,
    small_staging: wgpu::Buffer,
    timestamps: Option<(wgpu::QuerySet, wgpu::Buffer)>,
}

/// Bytes of the small readback: counters (16) then two u64 timestamps (16).
const SMALL_READBACK: u64 = 32;

impl Renderer {
    /// Uploads `scene`, compiles its method's pipeline and makes `width × height` frame
    /// buffers.
    pub fn new(
        ctx: &GpuContext,
        scene: &TraceScene,
        width: u32,
        height: u32,
    ) -> Result<Renderer, GpuError> {
        check_size(width, height)?;
        let scene_buffers = SceneBuffers::new(ctx, scene)?;
        let pipeline = TracePipeline::new(ctx, &scene_buffers.layout, scene.method)?;
        let image_bytes = 4 * width as u64 * height as u64;
        let limit = ctx.max_storage_binding();
        if image_bytes > limit {
            return Err(GpuError::TooLarge {
                what: "image".to_owned(),
                bytes: image_bytes,
                limit,
            });
        }
        let image = ctx.scoped("image", || {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("image"),
                size: image_bytes,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            })
        })?;
        let counters = storage_buffer(
            ctx,
            "counters",
            &[0u8; 16],
            wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        )?;
        let (frame_buffer, frame_group, image_staging, small_staging, timestamps) =
            ctx.scoped("frame buffers", || {
                let frame_buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("frame uniform"),
                    size: std::mem::size_of::<GpuFrame>() as u64,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                let frame_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("frame bind group"),
                    layout: &pipeline.frame_layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: BINDING_FRAME,
                            resource: frame_buffer.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: BINDING_IMAGE,
                            resource: image.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: BINDING_COUNTERS,
                            resource: counters.as_entire_binding(),
                        },
                    ],
                });
                let image_staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("image staging"),
                    size: image_bytes,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                });
                let small_staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("counters and timestamps staging"),
                    size: SMALL_READBACK,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                });
                let timestamps = ctx.timestamps.then(|| {
                    let query_set = ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                        label: Some("trace pass timestamps"),
                        ty: wgpu::QueryType::Timestamp,
                        count: 2,
                    });
                    let resolve = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                        label: Some("timestamp resolve"),
                        size: 16,
                        usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                        mapped_at_creation: false,
                    });
                    (query_set, resolve)
                });
                (
                    frame_buffer,
                    frame_group,
                    image_staging,
                    small_staging,
                    timestamps,
                )
            })?;
        Ok(Renderer {
            view: View::Shaded,
            ctx: ctx.clone(),
            scene: scene_buffers,
            pipeline,
            width,
            height,
            frame_buffer,
            image,
            counters,
            frame_group,
            image_staging,
            small_staging,
            timestamps,
        })
    }

    /// Picks what the next frames show: the shaded image (the default) or the any-hit debug
    /// overlay. Costs nothing: it is a field of the frame uniform, the pipeline stays.
    pub fn set_view(&mut self, view: View) {
        self.view = view;
    }

    /// What the frames show.
    pub fn view(&self) -> View {
        self.view
    }

    /// Renders one frame (its size must be the renderer's) and reads back the counters,
    /// the pass's GPU time and, when `read_image`, the pixels. Blocks until done. The
    /// renderer's [`View`] replaces `frame.overlay`.
    pub fn render(&self, frame: &GpuFrame, read_image: bool) -> Result<FrameResult, GpuError> {
        let frame = &self.view.apply(frame);
        if (frame.width, frame.height) != (self.width, self.height) {
            return Err(GpuError::Validation {
                what: "render".to_owned(),
                message: format!(
                    "frame is {}×{}, the renderer's buffers {}×{}",
                    frame.width, frame.height, self.width, self.height
                ),
            });
        }
        let ctx = &self.ctx;
        let start = Instant::now();
        ctx.scoped("trace frame", || {
            ctx.queue
                .write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(frame));
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("trace encoder"),
                });
            encoder.clear_buffer(&self.counters, 0, None);
            {
                let timestamp_writes = self.timestamps.as_ref().map(|(query_set, _)| {
                    wgpu::ComputePassTimestampWrites {
                        query_set,
                        beginning_of_pass_write_index: Some(0),
                        end_of_pass_write_index: Some(1),
                    }
                });
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("trace pass"),
                    timestamp_writes,
                });
                pass.set_pipeline(&self.pipeline.pipeline);
                pass.set_bind_group(0, &self.scene.bind_group, &[]);
                pass.set_bind_group(1, &self.frame_group, &[]);
                pass.dispatch_workgroups(
                    self.width.div_ceil(TRACE_WORKGROUP),
                    self.height.div_ceil(TRACE_WORKGROUP),
                    1,
                );
            }
            encoder.copy_buffer_to_buffer(&self.counters, 0, &self.small_staging, 0, 16);
            if let Some((query_set, resolve)) = &self.timestamps {
                encoder.resolve_query_set(query_set, 0..2, resolve, 0);
                encoder.copy_buffer_to_buffer(resolve, 0, &self.small_staging, 16, 16);
            }
            if read_image {
                encoder.copy_buffer_to_buffer(
                    &self.image,
                    0,
                    &self.image_staging,
                    0,
                    self.image_staging.size(),
                );
            }
            ctx.queue.submit([encoder.finish()]);
        })?;
        let small = map_read(ctx, &self.small_staging, "counters")?;
        let pixels = if read_image {
            let bytes = map_read(ctx, &self.image_staging, "image")?;
            Some(bytemuck::pod_collect_to_vec::<u8, u32>(&bytes))
        } else {
            None
        };
        let wall_seconds = start.elapsed().as_secs_f64();
        let counters: Counters = bytemuck::pod_read_unaligned(&small[..16]);
        let gpu_seconds = self.timestamps.as_ref().map(|_| {
            let t0: u64 = bytemuck::pod_read_unaligned(&small[16..24]);
            let t1: u64 = bytemuck::pod_read_unaligned(&small[24..32]);
            t1.saturating_sub(t0) as f64 * ctx.queue.get_timestamp_period() as f64 * 1e-9
        });
        Ok(FrameResult {
            pixels,
            counters,
            gpu_seconds,
            wall_seconds,
        })
    }
}
