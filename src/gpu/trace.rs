//! The trace pipeline (`shaders/bvh.wgsl` + `shaders/shade.wgsl`) and a renderer that runs
//! it frame by frame.
//!
//! Setup, in order: module → frame layout (group 1) → pipeline layout (scene group 0 +
//! group 1) → pipeline with the method's `METHOD` and the effects' `EFFECTS` override
//! constants → per-frame buffers and bind group ([`FrameTargets`]). One pipeline per method
//! and effect set: the method's any-hit code and the effects' paths are chosen when the
//! pipeline is created, and the other branches are constant-false.
//!
//! Group 1 (frame parameters, image, counters) and the per-frame readback are
//! [`super::frame`]'s, shared with the ray-query renderer.

use super::GpuError;
use super::device::GpuContext;
pub use super::frame::{BINDING_COUNTERS, BINDING_FRAME, BINDING_IMAGE, FrameResult};
use super::frame::{FrameTargets, frame_layout};
use std::sync::Arc;

use super::scene_buffers::{SceneBuffers, scene_layout};
use super::shaders::trace_module;
use crate::trace::layout::{GpuFrame, OVERLAY_OFF, OVERLAY_STATES, OVERLAY_TRIANGLES};
use crate::trace::{Method, TraceEffects, TraceScene, check_size};

/// The compiled trace pipeline of one method and effect set.
#[derive(Debug)]
pub struct TracePipeline {
    /// The method compiled in.
    pub method: Method,
    /// The effects compiled in (`EFFECTS`).
    pub effects: TraceEffects,
    /// The blob bindings it reads (`BLOB_PARTS`): 1 reads the blob whole, more read it split
    /// over that many ([`GpuContext::blob_parts`]); it runs scenes whose blob fills as many.
    pub blob_parts: u32,
    /// Layout of group 1.
    pub frame_layout: wgpu::BindGroupLayout,
    /// The pipeline.
    pub pipeline: wgpu::ComputePipeline,
}

impl TracePipeline {
    /// Compiles [`trace_module`] (bvh.wgsl + shade.wgsl) for `method` and `effects` against
    /// the scene layout (group 0), reading the blob from `blob_parts` bindings.
    /// Cost: one shader compile, ~0.2 s on lavapipe.
    pub fn new(
        ctx: &GpuContext,
        scene_layout: &wgpu::BindGroupLayout,
        method: Method,
        effects: TraceEffects,
        blob_parts: u32,
    ) -> Result<TracePipeline, GpuError> {
        method.check().map_err(crate::trace::TraceError::from)?;
        ctx.scoped("trace pipeline", || {
            let trace_module = ctx
                .device
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some("trace module"),
                    source: wgpu::ShaderSource::Wgsl(trace_module().into()),
                });
            let frame_layout = frame_layout(ctx, "frame layout");
            let trace_layout = ctx
                .device
                .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("trace layout"),
                    bind_group_layouts: &[Some(scene_layout), Some(&frame_layout)],
                    immediate_size: 0,
                });
            let label = format!("trace pipeline ({method}; {effects})");
            let pipeline = ctx
                .device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(&label),
                    layout: Some(&trace_layout),
                    module: &trace_module,
                    entry_point: Some("main"),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &[
                            ("METHOD", method.code() as f64),
                            ("EFFECTS", effects.bits() as f64),
                            ("BLOB_PART_SHIFT", ctx.blob_part_shift as f64),
                            ("BLOB_PARTS", blob_parts as f64),
                        ],
                        zero_initialize_workgroup_memory: false,
                    },
                    cache: None,
                });
            TracePipeline {
                method,
                effects,
                blob_parts,
                frame_layout,
                pipeline,
            }
        })
    }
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
    /// Per pixel, `scene_triangle + 1` of the primary ray's closest accepted hit, `0` on a
    /// miss: raw `u32`s, not colours ([`OVERLAY_TRIANGLES`]). What picking is tested against.
    TriangleIds,
}

impl View {
    /// The [`GpuFrame::overlay`] value.
    pub const fn overlay(self) -> u32 {
        match self {
            View::Shaded => OVERLAY_OFF,
            View::OmmStates => OVERLAY_STATES,
            View::TriangleIds => OVERLAY_TRIANGLES,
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
    /// The scene's buffers (group 0).
    pub scene: SceneBuffers,
    /// The pipeline (shared between renderers of the same method, see
    /// [`Renderer::with_pipeline`]).
    pub pipeline: Arc<TracePipeline>,
    targets: FrameTargets,
}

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
        let layout = scene_layout(ctx)?;
        let pipeline = Arc::new(TracePipeline::new(
            ctx,
            &layout,
            scene.method,
            scene.effects,
            ctx.blob_parts(scene.blob.len()),
        )?);
        Renderer::with_pipeline(ctx, scene, &layout, pipeline, width, height)
    }

    /// Uploads `scene` into a bind group of `layout` and makes `width × height` frame
    /// buffers for `pipeline`, which must be compiled against `layout` for the scene's method.
    /// Compiles nothing: this is how a sweep runs many bakes of one method on one pipeline.
    pub fn with_pipeline(
        ctx: &GpuContext,
        scene: &TraceScene,
        layout: &wgpu::BindGroupLayout,
        pipeline: Arc<TracePipeline>,
        width: u32,
        height: u32,
    ) -> Result<Renderer, GpuError> {
        check_size(width, height)?;
        if (pipeline.method, pipeline.effects) != (scene.method, scene.effects) {
            return Err(GpuError::Validation {
                what: "renderer".to_owned(),
                message: format!(
                    "the pipeline is compiled for {} with effects {}, the scene flattened for \
                     {} with {}",
                    pipeline.method, pipeline.effects, scene.method, scene.effects
                ),
            });
        }
        let parts = ctx.blob_parts(scene.blob.len());
        if pipeline.blob_parts != parts {
            return Err(GpuError::Validation {
                what: "renderer".to_owned(),
                message: format!(
                    "the pipeline reads the blob split over {} binding(s), the scene's {} \
                     words fill {parts}",
                    pipeline.blob_parts,
                    scene.blob.len(),
                ),
            });
        }
        let scene_buffers = SceneBuffers::with_layout(ctx, scene, layout)?;
        let targets = FrameTargets::new(ctx, &pipeline.frame_layout, width, height, "trace")?;
        Ok(Renderer {
            view: View::Shaded,
            scene: scene_buffers,
            pipeline,
            targets,
        })
    }

    /// Picks what the next frames show: the shaded image (the default) or the any-hit debug
    /// overlay. Costs nothing: it is a field of the frame parameters, the pipeline stays.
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
        self.targets.run(
            &self.view.apply(frame),
            read_image,
            &self.pipeline.pipeline,
            &[(0, &self.scene.bind_group)],
        )
    }
}
