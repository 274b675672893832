//! [`Tracer`]: the one way frames are traced and timed. The app's live render, `ommscope
//! bench SCENE` and the eval sweep all go through it.
//!
//! ```text
//! Device (CPU, or a GPU context + one compiled pipeline per method, shared)
//!   └─ Tracer::new(device, Arc<TraceScene>, traversal, size)   scene buffers, frame buffers
//!        ├─ frame(camera, view, read_image) -> FrameResult     one frame: pixels, counters, time
//!        ├─ measure(plan) -> FrameStats                        warm-up + timed frames on a path
//!        └─ pick(camera, view, x, y) -> Option<Pick>           what that pixel's ray hit
//! ```
//!
//! Three traversals sit behind it: our BVH on the GPU (`gpu::trace`), the driver's BVH
//! through ray queries (`gpu::ray_query`), and the CPU reference tracer (`trace::cpu`), which
//! walks our BVH's twin and gives the GPU's images and counters bit for bit.
//!
//! What a tracer holds and what it costs:
//!
//! | piece | built | cost |
//! | --- | --- | --- |
//! | [`TraceGeometry`](crate::trace::TraceGeometry) (BVH, triangles) | once per scene, by the caller | O(n log n) |
//! | [`TraceScene`] (method payload) | once per method and bake, by the caller | texels + maps + 48 B per triangle |
//! | GPU pipeline | once per method and effect set per [`Device`] | one shader compile (0.2–1.5 s on lavapipe) |
//! | scene and frame buffers | per [`Tracer`] | one upload of the arrays |
//!
//! Timing: a frame's time is the trace pass's GPU time from timestamp queries where the
//! adapter has them ([`Clock::GpuTimestamps`]), else the wall time from submit to the readback
//! being done, or the CPU tracer's wall time ([`Clock::Wall`]). [`FrameStats`] summarises a
//! series with [`Summary`], the one quantile code of the crate.

mod stats;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;

pub use crate::gpu::ray_query::Traversal;
pub use stats::{CameraPath, Clock, FramePlan, FrameStats, MeanCounters, OUTLIER_FACTOR, Summary};

use crate::gpu::ray_query::{AnyRenderer, RqRenderer};
use crate::gpu::scene_buffers::scene_layout;
use crate::gpu::trace::{Renderer, TracePipeline, View};
use crate::gpu::{FrameResult, GpuContext, GpuError};
use crate::trace::{Camera, TraceError, TraceScene};

/// Why a frame could not be traced.
#[derive(Debug, thiserror::Error)]
pub enum TracerError {
    /// The GPU side failed (no adapter, a device error, a shader that does not compile).
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// The scene, camera or size is bad.
    #[error(transparent)]
    Trace(#[from] TraceError),
    /// Asked for something this tracer cannot do.
    #[error("{0}")]
    Unsupported(String),
}

/// Which tracer: the GPU compute tracer or the CPU reference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The wgpu compute tracer (our BVH, or the driver's through ray queries).
    #[default]
    Gpu,
    /// The CPU reference tracer (all cores; our BVH only).
    Cpu,
}

impl Backend {
    /// Its name in the UI.
    pub const fn label(self) -> &'static str {
        match self {
            Backend::Gpu => "wgpu",
            Backend::Cpu => "CPU reference",
        }
    }

    /// Its name on the command line and in JSON: `gpu`, `cpu`.
    pub const fn name(self) -> &'static str {
        match self {
            Backend::Gpu => "gpu",
            Backend::Cpu => "cpu",
        }
    }
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> Result<Backend, String> {
        match s {
            "gpu" => Ok(Backend::Gpu),
            "cpu" => Ok(Backend::Cpu),
            other => Err(format!("unknown tracer '{other}': gpu or cpu")),
        }
    }
}

/// Where frames are traced. Cloning shares the GPU context and its pipelines.
#[derive(Clone, Debug)]
pub struct Device {
    gpu: Option<Arc<GpuDevice>>,
}

/// What a trace pipeline is compiled for: the method, the effects, the blob bindings it reads.
type PipelineKey = (crate::trace::Method, crate::trace::TraceEffects, u32);

/// A GPU context with the scene layout and one compiled trace pipeline per method.
#[derive(Debug)]
struct GpuDevice {
    ctx: GpuContext,
    scene_layout: wgpu::BindGroupLayout,
    pipelines: Mutex<HashMap<PipelineKey, Arc<TracePipeline>>>,
    compiles: std::sync::atomic::AtomicUsize,
}

impl Device {
    /// The CPU reference tracer.
    pub fn cpu() -> Device {
        Device { gpu: None }
    }

    /// A GPU device on `ctx` (the app's, or [`GpuContext::new`]).
    pub fn gpu(ctx: GpuContext) -> Result<Device, TracerError> {
        let scene_layout = scene_layout(&ctx)?;
        Ok(Device {
            gpu: Some(Arc::new(GpuDevice {
                ctx,
                scene_layout,
                pipelines: Mutex::new(HashMap::new()),
                compiles: std::sync::atomic::AtomicUsize::new(0),
            })),
        })
    }

    /// Opens `backend`: for the GPU, the default adapter ([`GpuContext::new`]).
    pub fn open(backend: Backend) -> Result<Device, TracerError> {
        match backend {
            Backend::Cpu => Ok(Device::cpu()),
            Backend::Gpu => Device::gpu(GpuContext::new()?),
        }
    }

    /// Which backend.
    pub fn backend(&self) -> Backend {
        if self.gpu.is_some() {
            Backend::Gpu
        } else {
            Backend::Cpu
        }
    }

    /// The GPU context, if this is a GPU device.
    pub fn context(&self) -> Option<&GpuContext> {
        self.gpu.as_ref().map(|g| &g.ctx)
    }

    /// The clock frames are timed with.
    pub fn clock(&self) -> Clock {
        match &self.gpu {
            Some(g) if g.ctx.timestamps => Clock::GpuTimestamps,
            _ => Clock::Wall,
        }
    }

    /// `"NAME (BACKEND, …)"` of the adapter, or `"CPU reference tracer (N threads)"`.
    pub fn description(&self) -> String {
        match &self.gpu {
            Some(g) => g.ctx.adapter_description(),
            None => format!(
                "CPU reference tracer ({} threads)",
                rayon::current_num_threads()
            ),
        }
    }

    /// Trace pipelines compiled on this device so far (one per method, effect set and blob
    /// split at most).
    pub fn pipelines_compiled(&self) -> usize {
        self.gpu
            .as_ref()
            .map_or(0, |g| g.compiles.load(std::sync::atomic::Ordering::Relaxed))
    }

    /// The pipeline of a method and effect set (reading the blob from `blob_parts` bindings),
    /// compiled on first use.
    fn pipeline(
        g: &GpuDevice,
        method: crate::trace::Method,
        effects: crate::trace::TraceEffects,
        blob_parts: u32,
    ) -> Result<Arc<TracePipeline>, TracerError> {
        let mut cache = g
            .pipelines
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let key = (method, effects, blob_parts);
        if let Some(p) = cache.get(&key) {
            return Ok(p.clone());
        }
        let p = Arc::new(TracePipeline::new(
            &g.ctx,
            &g.scene_layout,
            method,
            effects,
            blob_parts,
        )?);
        g.compiles
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        cache.insert(key, p.clone());
        Ok(p)
    }
}

/// What a click at one pixel hit, replayed by the CPU twin with the tracer's method (so it is
/// the triangle the image shows there).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pick {
    /// The scene triangle (index into `Scene::triangles`).
    pub triangle: u32,
    /// Barycentrics of the hit, clamped into the triangle as the shaders clamp them.
    pub barycentrics: (f32, f32),
    /// Distance along the primary ray.
    pub t: f32,
}

/// One method's flattened scene on one device at one size: the one frame loop of the crate.
#[derive(Debug)]
pub struct Tracer {
    device: Device,
    scene: Arc<TraceScene>,
    traversal: Traversal,
    size: (u32, u32),
    gpu: Option<AnyRenderer>,
    /// Seconds [`Tracer::new`] took (uploads, and a compile the first time a method runs).
    pub setup_seconds: f64,
}

impl Tracer {
    /// A tracer for `scene` on `device` with `traversal`, `size` pixels. The CPU tracer has
    /// our BVH only: `Traversal::Rq` there is [`TracerError::Unsupported`]. On the GPU, the
    /// method's pipeline is compiled the first time the device sees the method.
    pub fn new(
        device: &Device,
        scene: Arc<TraceScene>,
        traversal: Traversal,
        size: (u32, u32),
    ) -> Result<Tracer, TracerError> {
        let start = Instant::now();
        crate::trace::check_size(size.0, size.1)?;
        let gpu = match (&device.gpu, traversal) {
            (None, Traversal::Bvh) => None,
            (None, Traversal::Rq) => {
                return Err(TracerError::Unsupported(
                    "the CPU reference tracer walks our BVH only (traversal bvh), not the \
                     driver's"
                        .to_owned(),
                ));
            }
            (Some(g), Traversal::Bvh) => {
                let parts = g.ctx.blob_parts(scene.blob.len());
                let pipeline = Device::pipeline(g, scene.method, scene.effects, parts)?;
                Some(AnyRenderer::Bvh(Renderer::with_pipeline(
                    &g.ctx,
                    &scene,
                    &g.scene_layout,
                    pipeline,
                    size.0,
                    size.1,
                )?))
            }
            (Some(g), Traversal::Rq) => Some(AnyRenderer::Rq(RqRenderer::new(
                &g.ctx, &scene, size.0, size.1,
            )?)),
        };
        Ok(Tracer {
            device: device.clone(),
            scene,
            traversal,
            size,
            gpu,
            setup_seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// The flattened scene traced.
    pub fn scene(&self) -> &TraceScene {
        &self.scene
    }

    /// The flattened scene, shared.
    pub fn shared_scene(&self) -> Arc<TraceScene> {
        self.scene.clone()
    }

    /// The device.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The traversal.
    pub fn traversal(&self) -> Traversal {
        self.traversal
    }

    /// The GPU renderer (`None` on the CPU), for what only it knows (the driver's BVH sizes).
    pub fn renderer(&self) -> Option<&AnyRenderer> {
        self.gpu.as_ref()
    }

    /// The image size.
    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    /// The clock of [`FrameResult`]'s time ([`Tracer::frame_ms`]).
    pub fn clock(&self) -> Clock {
        self.device.clock()
    }

    /// Traces one frame: pixels (when `read_image`; the CPU tracer always has them),
    /// counters and times.
    pub fn frame(
        &mut self,
        camera: &Camera,
        view: View,
        read_image: bool,
    ) -> Result<FrameResult, TracerError> {
        let frame = view.apply(&self.scene.frame(camera, self.size.0, self.size.1)?);
        match &mut self.gpu {
            Some(renderer) => {
                renderer.set_view(view);
                Ok(renderer.render(&frame, read_image)?)
            }
            None => {
                let start = Instant::now();
                let (pixels, counters) = self.scene.render_cpu(&frame);
                Ok(FrameResult {
                    pixels: Some(pixels),
                    counters,
                    gpu_seconds: None,
                    wall_seconds: start.elapsed().as_secs_f64(),
                })
            }
        }
    }

    /// A frame's time in ms on this tracer's clock.
    pub fn frame_ms(result: &FrameResult) -> f64 {
        result.gpu_seconds.unwrap_or(result.wall_seconds) * 1e3
    }

    /// Runs `plan`: `plan.warmup` untimed frames, then `plan.frames` timed ones, each at
    /// its camera on `plan.path`; the first timed frame's pixels are kept when asked.
    pub fn measure(&mut self, plan: &FramePlan) -> Result<FrameStats, TracerError> {
        let frames = plan.frames.max(1);
        let mut series = Vec::with_capacity(frames);
        let mut counters = Vec::with_capacity(frames);
        let mut first_image = None;
        for k in 0..plan.warmup + frames {
            let timed = k >= plan.warmup;
            let camera = plan
                .path
                .camera(&self.scene, k.saturating_sub(plan.warmup), frames);
            let keep = timed && plan.keep_first_image && first_image.is_none();
            let r = self.frame(&camera, plan.view, keep)?;
            if timed {
                series.push(Tracer::frame_ms(&r));
                counters.push(r.counters);
                if keep {
                    first_image = r.pixels;
                }
            }
        }
        Ok(FrameStats::new(
            self.clock(),
            plan.warmup,
            series,
            &counters,
            first_image,
        ))
    }

    /// What the primary ray through pixel `(x, y)` hits with this tracer's method, replayed
    /// on the CPU twin (bit-identical to the GPU's traversal and any-hit). `None` for a miss
    /// or a pixel outside the image.
    pub fn pick(&self, camera: &Camera, x: u32, y: u32) -> Result<Option<Pick>, TracerError> {
        if x >= self.size.0 || y >= self.size.1 {
            return Ok(None);
        }
        let frame = self.scene.frame(camera, self.size.0, self.size.1)?;
        Ok(self.scene.primary_hit(&frame, x, y).map(|h| Pick {
            triangle: h.scene_triangle,
            barycentrics: (h.u, h.v),
            t: h.t,
        }))
    }
}
