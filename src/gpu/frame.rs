//! The per-frame machinery both traversals share: group 1 (frame parameters, image, counters),
//! the timestamp queries and the readback. [`super::Renderer`] and
//! [`super::ray_query::RqRenderer`] each own one [`FrameTargets`] plus their pipeline and
//! scene bind groups; shade.wgsl declares group 1 for both.
//!
//! Group 1:
//!
//! | binding | resource | size |
//! | ---: | --- | --- |
//! | 0 ([`BINDING_FRAME`]) | `frame`, read-only storage ([`GpuFrame`]; not a uniform buffer: lavapipe recompiles the shader for each new uniform value, docs/bimodal-frames.md) | 128 B |
//! | 1 ([`BINDING_IMAGE`]) | `image`, packed RGBA8 (red lowest), row 0 at the top, read-write | `4 · width · height` B |
//! | 2 ([`BINDING_COUNTERS`]) | `counters`, `array<atomic<u32>, 8>` ([`Counters`]) | 32 B |
//!
//! Besides group 1: an image staging buffer (`4 · width · height` B), a 32-byte staging
//! buffer for the counters (bytes 0..32) and the two u64 pass timestamps (32..48), and, with
//! `TIMESTAMP_QUERY`, a two-entry query set and its 16-byte resolve buffer.
//!
//! Cost per frame ([`FrameTargets::run`]): one 128-byte write of the frame parameters, one clear of the
//! counters, one compute pass of `ceil(width / 8) · ceil(height / 8)` workgroups, a 32-byte
//! readback and, when asked, the image's.

use std::time::Instant;

use super::GpuError;
use super::device::{GpuContext, map_read};
use super::scene_buffers::{storage_buffer, storage_entry};
use super::shaders::TRACE_WORKGROUP;
use crate::trace::layout::{Counters, GpuFrame};

/// Binding of the frame parameters in group 1.
pub const BINDING_FRAME: u32 = 0;
/// Binding of the image.
pub const BINDING_IMAGE: u32 = 1;
/// Binding of the counters.
pub const BINDING_COUNTERS: u32 = 2;
/// The bind group of the frame targets.
pub const GROUP_FRAME: u32 = 1;

/// Bytes of the counters ([`Counters`]).
const COUNTER_BYTES: u64 = std::mem::size_of::<Counters>() as u64;

/// Bytes of the small readback: the counters, then two u64 timestamps (16).
const SMALL_READBACK: u64 = COUNTER_BYTES + 16;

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

/// Group 1's layout (see the module docs). Call inside an error scope.
pub fn frame_layout(ctx: &GpuContext, label: &str) -> wgpu::BindGroupLayout {
    ctx.device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(label),
            entries: &[
                storage_entry(BINDING_FRAME, true),
                storage_entry(BINDING_IMAGE, false),
                storage_entry(BINDING_COUNTERS, false),
            ],
        })
}

/// The buffers of a fixed-size frame: group 1, staging buffers and timestamp queries.
#[derive(Debug)]
pub struct FrameTargets {
    ctx: GpuContext,
    /// What the labels and error scopes of this frame's objects start with
    /// (`"trace"`, `"ray-query"`).
    name: &'static str,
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

impl FrameTargets {
    /// Makes `width × height` frame buffers and group 1 for `layout` ([`frame_layout`]).
    /// `name` starts the labels (`"{name} pass timestamps"`, `"{name} frame"`…). An image
    /// past the device's storage binding limit is [`GpuError::TooLarge`]; the caller checks
    /// the size itself ([`crate::trace::check_size`]).
    pub fn new(
        ctx: &GpuContext,
        layout: &wgpu::BindGroupLayout,
        width: u32,
        height: u32,
        name: &'static str,
    ) -> Result<FrameTargets, GpuError> {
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
            &[0u8; COUNTER_BYTES as usize],
            wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        )?;
        let (frame_buffer, frame_group, image_staging, small_staging, timestamps) =
            ctx.scoped("frame buffers", || {
                let frame_buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("frame parameters"),
                    size: std::mem::size_of::<GpuFrame>() as u64,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                let frame_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("frame bind group"),
                    layout,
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
                    let label = format!("{name} pass timestamps");
                    let query_set = ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                        label: Some(&label),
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
        Ok(FrameTargets {
            ctx: ctx.clone(),
            name,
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

    /// The frame size, `(width, height)`.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Runs one frame (its size must be the targets'): writes `frame`, clears the counters,
    /// dispatches `pipeline` over the image with `groups` (`(index, group)`, group 1 is set
    /// here) and reads back the counters, the pass's GPU time and, when `read_image`, the
    /// pixels. Blocks until done.
    pub fn run(
        &self,
        frame: &GpuFrame,
        read_image: bool,
        pipeline: &wgpu::ComputePipeline,
        groups: &[(u32, &wgpu::BindGroup)],
    ) -> Result<FrameResult, GpuError> {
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
        let name = self.name;
        let start = Instant::now();
        ctx.scoped(&format!("{name} frame"), || {
            ctx.queue
                .write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(frame));
            let encoder_label = format!("{name} encoder");
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some(&encoder_label),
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
                let pass_label = format!("{name} pass");
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(&pass_label),
                    timestamp_writes,
                });
                pass.set_pipeline(pipeline);
                pass.set_bind_group(GROUP_FRAME, &self.frame_group, &[]);
                for &(index, group) in groups {
                    pass.set_bind_group(index, group, &[]);
                }
                pass.dispatch_workgroups(
                    self.width.div_ceil(TRACE_WORKGROUP),
                    self.height.div_ceil(TRACE_WORKGROUP),
                    1,
                );
            }
            encoder.copy_buffer_to_buffer(&self.counters, 0, &self.small_staging, 0, COUNTER_BYTES);
            if let Some((query_set, resolve)) = &self.timestamps {
                encoder.resolve_query_set(query_set, 0..2, resolve, 0);
                encoder.copy_buffer_to_buffer(resolve, 0, &self.small_staging, COUNTER_BYTES, 16);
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
        let c = COUNTER_BYTES as usize;
        let counters: Counters = bytemuck::pod_read_unaligned(&small[..c]);
        let gpu_seconds = self.timestamps.as_ref().map(|_| {
            let t0: u64 = bytemuck::pod_read_unaligned(&small[c..c + 8]);
            let t1: u64 = bytemuck::pod_read_unaligned(&small[c + 8..c + 16]);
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
