//! The render worker: one background thread that owns the tracers and renders one frame per
//! request, so the UI thread never waits for the GPU (or the CPU reference tracer).
//!
//! ```text
//! UI thread                         worker thread ("ommscope-render")
//! FrameRequest ── channel ──────▶  renderer for (bake, method, traversal, size)? build it
//!                                   render: wgpu AnyRenderer::render(frame, read_image = true)
//!                                           (our BVH or the driver's, ray queries)
//!                                           or TraceScene::render_cpu
//! FrameDone   ◀── channel ───────   pixels + counters + GPU/wall time; wakes the UI
//! ```
//!
//! The GPU tracer runs on the app's own device when eframe lends one
//! ([`crate::gpu::GpuContext::from_shared`]), else on a device the worker opens
//! ([`GpuContext::new`]). The pixels come back to the CPU (`4 · w · h` bytes: 256 KB at the
//! default 320 × 200) and go to an egui texture; at these sizes that copy is far below the
//! trace itself (tens of ms on lavapipe).
//!
//! Caches: one [`AnyRenderer`] (GPU: scene buffers, the method's pipeline, frame buffers, and
//! for [`Traversal::Rq`] the BLAS/TLAS) per `(method, traversal, size)`, or one [`TraceScene`]
//! (CPU) per method, for the current bake, dropped when the bake changes. Building one costs
//! the BVH build plus, on the GPU, one shader compile (~0.2 s on lavapipe) and for ray queries
//! the acceleration-structure build (~2 ms for the built-in scene on Mesa 25 lavapipe),
//! reported as [`FrameSample::setup_seconds`]; A/B mode keeps every renderer it cycles
//! through, so alternating costs no rebuilds.
//!
//! The driver's traversal needs a device with `EXPERIMENTAL_RAY_QUERY`
//! ([`GpuContext::ray_query`]); asked for elsewhere, the frame is an error that says so
//! ([`crate::gpu::ray_query::require_ray_query`]), and every GPU answer carries
//! [`FrameDone::ray_query`] so the UI can disable the option. The CPU reference tracer walks
//! our BVH's twin only: it answers [`Traversal::Bvh`] whatever was asked.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::time::Instant;

use egui::ColorImage;

use crate::gpu::GpuContext;
use crate::gpu::ray_query::{AnyRenderer, Traversal};
use crate::gpu::trace::View;
use crate::scene::Scene;
use crate::scene::bake::Bake;
use crate::trace::flat::MethodMemory;
use crate::trace::layout::Counters;
use crate::trace::{Camera, Method, TraceScene};

/// Which tracer renders.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Tracer {
    /// The wgpu compute tracer (`gpu::trace::Renderer`).
    #[default]
    Gpu,
    /// The CPU reference tracer (`trace::cpu`), bit-identical to the GPU one.
    Cpu,
}

impl Tracer {
    /// The tracer's name in the UI.
    pub const fn name(self) -> &'static str {
        match self {
            Tracer::Gpu => "wgpu",
            Tracer::Cpu => "CPU reference",
        }
    }
}

/// One frame to render.
#[derive(Clone)]
pub struct FrameRequest {
    /// Counts requests; the answer carries it back.
    pub serial: u64,
    /// The scene.
    pub scene: Arc<Scene>,
    /// Its bake (the micromaps the methods read).
    pub bake: Arc<Bake>,
    /// The method traced.
    pub method: Method,
    /// The camera.
    pub camera: Camera,
    /// Image size, pixels, both in `1..=16384`.
    pub size: [u32; 2],
    /// The tracer asked for.
    pub tracer: Tracer,
    /// The GPU tracer's traversal (the CPU tracer has only `Bvh`).
    pub traversal: Traversal,
    /// The shaded image or the any-hit overlay (both tracers draw both).
    pub view: View,
}

/// What one frame gave.
#[derive(Clone, Debug)]
pub struct FrameSample {
    /// The image, `size` pixels.
    pub image: ColorImage,
    /// The frame's counters (rays, any-hits, fallbacks, texture tests).
    pub counters: Counters,
    /// GPU time of the trace pass from timestamp queries, seconds (GPU tracer on an adapter
    /// with `TIMESTAMP_QUERY` only).
    pub gpu_seconds: Option<f64>,
    /// Wall time of the frame, seconds: GPU, submit to idle including the readback; CPU, the
    /// whole trace.
    pub wall_seconds: f64,
    /// Seconds spent building the renderer for this frame, when one was built.
    pub setup_seconds: Option<f64>,
    /// What the method reads beyond the geometry.
    pub memory: MethodMemory,
    /// Bytes of the geometry (BVH nodes, triangles, shading data, materials).
    pub geometry_bytes: u64,
}

/// The worker's answer to one request.
#[derive(Debug)]
pub struct FrameDone {
    /// The request's serial.
    pub serial: u64,
    /// The method the frame was traced with: on the GPU, the method compiled into the
    /// pipeline that ran (`TracePipeline::method`); on the CPU, the flattened scene's.
    pub method: Method,
    /// The tracer that ran (the GPU one may have been asked for and be missing).
    pub tracer: Tracer,
    /// The traversal: on the GPU, that of the renderer that ran (or, on an error, the one
    /// asked for); `Bvh` on the CPU.
    pub traversal: Traversal,
    /// What the image shows.
    pub view: View,
    /// The adapter (GPU) or `None` (CPU).
    pub adapter: Option<String>,
    /// Whether the adapter gave GPU timestamps.
    pub timestamps: bool,
    /// Whether the device has ray queries (the driver's traversal can run); `false` on the CPU.
    pub ray_query: bool,
    /// The frame, or why there is none.
    pub result: Result<FrameSample, String>,
}

/// The UI side of the worker: send requests, poll answers. Dropping it ends the thread and
/// waits for it (at most the frame in flight), so no GPU work outlives the app: a driver torn
/// down at process exit under a running frame can corrupt memory (seen with lavapipe).
pub struct RenderWorker {
    send: Option<Sender<FrameRequest>>,
    recv: Receiver<FrameDone>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Drop for RenderWorker {
    fn drop(&mut self) {
        // Closing the channel ends the thread's loop after the frame in flight.
        self.send = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

impl std::fmt::Debug for RenderWorker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("RenderWorker")
    }
}

impl RenderWorker {
    /// Starts the thread. `shared` is the app's device when eframe lends one; `wake` is called
    /// after every answer (the UI's `request_repaint`).
    pub fn spawn(
        shared: Option<GpuContext>,
        wake: impl Fn() + Send + 'static,
    ) -> Result<RenderWorker, String> {
        let (send, requests) = channel::<FrameRequest>();
        let (answers, recv) = channel::<FrameDone>();
        let thread = std::thread::Builder::new()
            .name("ommscope-render".to_owned())
            .spawn(move || {
                let mut state = WorkerState {
                    gpu: shared.map(Ok),
                    bake: None,
                    renderers: HashMap::new(),
                    cpu_scenes: HashMap::new(),
                };
                for request in requests {
                    let done = state.render(&request);
                    if answers.send(done).is_err() {
                        return;
                    }
                    wake();
                }
            })
            .map_err(|e| format!("could not start the render thread: {e}"))?;
        Ok(RenderWorker {
            send: Some(send),
            recv,
            thread: Some(thread),
        })
    }

    /// Queues a frame. Errors when the thread has ended.
    pub fn request(&self, request: FrameRequest) -> Result<(), String> {
        self.send
            .as_ref()
            .ok_or_else(|| "the render thread has ended".to_owned())?
            .send(request)
            .map_err(|_| "the render thread has ended".to_owned())
    }

    /// The next answer, if one is ready; `Err` when the thread has ended.
    pub fn poll(&self) -> Result<Option<FrameDone>, String> {
        match self.recv.try_recv() {
            Ok(done) => Ok(Some(done)),
            Err(TryRecvError::Empty) => Ok(None),
            Err(TryRecvError::Disconnected) => {
                Err("the render thread ended without an answer".to_owned())
            }
        }
    }
}

/// A GPU renderer (either traversal) with the flattened scene it was built from (for the frame uniform and the
/// memory figures).
struct GpuEntry {
    flat: TraceScene,
    renderer: AnyRenderer,
}

struct WorkerState {
    /// The device: the app's, or one opened on first use (or why none could be).
    gpu: Option<Result<GpuContext, String>>,
    /// The bake the caches belong to (held, so its address cannot be reused).
    bake: Option<Arc<Bake>>,
    renderers: HashMap<(Method, Traversal, [u32; 2]), GpuEntry>,
    cpu_scenes: HashMap<Method, TraceScene>,
}

impl WorkerState {
    fn render(&mut self, request: &FrameRequest) -> FrameDone {
        if !self
            .bake
            .as_ref()
            .is_some_and(|b| Arc::ptr_eq(b, &request.bake))
        {
            self.renderers.clear();
            self.cpu_scenes.clear();
            self.bake = Some(request.bake.clone());
        }
        match request.tracer {
            Tracer::Gpu => self.render_gpu(request),
            Tracer::Cpu => self.render_cpu(request),
        }
    }

    fn render_gpu(&mut self, request: &FrameRequest) -> FrameDone {
        let ctx = match self
            .gpu
            .get_or_insert_with(|| GpuContext::new().map_err(|e| e.to_string()))
        {
            Ok(ctx) => ctx.clone(),
            Err(e) => {
                return FrameDone {
                    serial: request.serial,
                    method: request.method,
                    tracer: Tracer::Gpu,
                    traversal: request.traversal,
                    view: request.view,
                    adapter: None,
                    timestamps: false,
                    ray_query: false,
                    result: Err(e.clone()),
                };
            }
        };
        let key = (request.method, request.traversal, request.size);
        let mut setup_seconds = None;
        let built = match self.renderers.entry(key) {
            std::collections::hash_map::Entry::Occupied(e) => Ok(e.into_mut()),
            std::collections::hash_map::Entry::Vacant(slot) => {
                let start = Instant::now();
                let made = TraceScene::new(
                    &request.scene,
                    request.method,
                    Some(&request.bake.micromaps),
                )
                .map_err(|e| e.to_string())
                .and_then(|flat| {
                    AnyRenderer::new(
                        &ctx,
                        &flat,
                        request.size[0],
                        request.size[1],
                        request.traversal,
                    )
                    .map(|renderer| GpuEntry { flat, renderer })
                    .map_err(|e| e.to_string())
                });
                setup_seconds = Some(start.elapsed().as_secs_f64());
                made.map(|entry| slot.insert(entry))
            }
        };
        let (method, traversal, result) = match built {
            Ok(entry) => {
                let method = match &entry.renderer {
                    AnyRenderer::Bvh(r) => r.pipeline.method,
                    AnyRenderer::Rq(r) => r.pipeline.method,
                };
                let traversal = entry.renderer.traversal();
                entry.renderer.set_view(request.view);
                let result = entry
                    .flat
                    .frame(&request.camera, request.size[0], request.size[1])
                    .map_err(|e| e.to_string())
                    .and_then(|frame| {
                        entry
                            .renderer
                            .render(&frame, true)
                            .map_err(|e| e.to_string())
                    })
                    .map(|r| FrameSample {
                        image: to_image(request.size, r.pixels.as_deref().unwrap_or(&[])),
                        counters: r.counters,
                        gpu_seconds: r.gpu_seconds,
                        wall_seconds: r.wall_seconds,
                        setup_seconds,
                        memory: entry.flat.memory,
                        geometry_bytes: entry.flat.geometry_bytes(),
                    });
                (method, traversal, result)
            }
            Err(e) => (request.method, request.traversal, Err(e)),
        };
        FrameDone {
            serial: request.serial,
            method,
            tracer: Tracer::Gpu,
            traversal,
            view: request.view,
            adapter: Some(ctx.adapter_description()),
            timestamps: ctx.timestamps,
            ray_query: ctx.ray_query(),
            result,
        }
    }

    fn render_cpu(&mut self, request: &FrameRequest) -> FrameDone {
        let mut setup_seconds = None;
        let flat = match self.cpu_scenes.entry(request.method) {
            std::collections::hash_map::Entry::Occupied(e) => Ok(e.into_mut()),
            std::collections::hash_map::Entry::Vacant(slot) => {
                let start = Instant::now();
                let made = TraceScene::new(
                    &request.scene,
                    request.method,
                    Some(&request.bake.micromaps),
                );
                setup_seconds = Some(start.elapsed().as_secs_f64());
                made.map(|flat| slot.insert(flat))
                    .map_err(|e| e.to_string())
            }
        };
        let (method, result) = match flat {
            Ok(flat) => {
                let start = Instant::now();
                let result = flat
                    .frame(&request.camera, request.size[0], request.size[1])
                    .map_err(|e| e.to_string())
                    .map(|frame| {
                        let (pixels, counters) = flat.render_cpu(&request.view.apply(&frame));
                        FrameSample {
                            image: to_image(request.size, &pixels),
                            counters,
                            gpu_seconds: None,
                            wall_seconds: start.elapsed().as_secs_f64(),
                            setup_seconds,
                            memory: flat.memory,
                            geometry_bytes: flat.geometry_bytes(),
                        }
                    });
                (flat.method, result)
            }
            Err(e) => (request.method, Err(e)),
        };
        FrameDone {
            serial: request.serial,
            method,
            tracer: Tracer::Cpu,
            traversal: Traversal::Bvh,
            view: request.view,
            adapter: None,
            timestamps: false,
            ray_query: false,
            result,
        }
    }
}

/// Packed RGBA8 pixels (red lowest, row 0 at the top) as an egui image; a short buffer (which
/// the renderers never return) gives black for the missing pixels rather than a panic.
fn to_image(size: [u32; 2], pixels: &[u32]) -> ColorImage {
    let n = size[0] as usize * size[1] as usize;
    let mut rgba: Vec<u8> = pixels
        .iter()
        .take(n)
        .flat_map(|p| p.to_le_bytes())
        .collect();
    rgba.resize(4 * n, 0);
    ColorImage::from_rgba_unmultiplied([size[0] as usize, size[1] as usize], &rgba)
}
