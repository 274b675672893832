//! The render worker: one background thread that owns the tracers and renders one frame per
//! request, so the UI thread never waits for the GPU (or the CPU reference tracer).
//!
//! ```text
//! UI thread                         worker thread ("ommscope-render")
//! FrameRequest ── channel ──────▶  tracer for (bake id, method, effects, backend, traversal, size)? build it
//!                                   tracer::Tracer::frame(camera, view, read_image = true)
//! FrameDone   ◀── channel ───────   pixels + counters + GPU/wall time; wakes the UI
//! ```
//!
//! Every frame goes through [`crate::tracer::Tracer`], the same type `bench` and `eval`
//! measure with. The GPU tracer runs on the app's own device when eframe lends one
//! ([`crate::gpu::GpuContext::from_shared`]), else on a device the worker opens. The pixels
//! come back to the CPU (`4 · w · h` bytes: 256 KB at the default 320 × 200) and go to an
//! egui texture; at these sizes that copy is far below the trace itself.
//!
//! Caches, all dropped when the bake changes ([`Bake::id`], a counter, never an address): the
//! scene's [`TraceGeometry`] (BVH, triangles; kept across bakes of the same scene, so
//! switching method or rebaking builds no BVH), one [`TraceScene`] per method, one
//! [`Tracer`] per (method, backend, traversal, size). A new tracer costs an upload and, the
//! first time the device sees a method, one shader compile (0.2–1.5 s on lavapipe), reported
//! as [`FrameSample::setup_seconds`]; A/B mode keeps every tracer it cycles through.
//!
//! The driver's traversal needs a device with `EXPERIMENTAL_RAY_QUERY`
//! ([`GpuContext::ray_query`]); asked for elsewhere, the frame is an error that says so, and
//! every GPU answer carries [`FrameDone::ray_query`] so the UI can disable the option. The CPU
//! reference tracer walks our BVH's twin only: it answers [`Traversal::Bvh`] whatever was asked.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::time::Instant;

use egui::ColorImage;

use crate::gpu::GpuContext;
use crate::gpu::trace::View;
use crate::scene::Scene;
use crate::scene::bake::Bake;
use crate::trace::flat::MethodMemory;
use crate::trace::layout::Counters;
use crate::trace::{Camera, Method, TraceEffects, TraceError, TraceGeometry, TraceScene};
use crate::tracer::{Backend, Device, Tracer, Traversal};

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
    pub tracer: Backend,
    /// The GPU tracer's traversal (the CPU tracer has only `Bvh`).
    pub traversal: Traversal,
    /// The shaded image or the any-hit overlay (both tracers draw both).
    pub view: View,
    /// The effects simulated.
    pub effects: TraceEffects,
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
    /// The flattened scene the frame was traced from, with the camera: a click on the image
    /// replays its pixel's ray on the CPU twin with this same method ([`TraceScene::primary_hit`]).
    pub flat: Arc<TraceScene>,
    /// The frame's camera.
    pub camera: Camera,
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
    pub tracer: Backend,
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
                    gpu: shared.map(|ctx| Device::gpu(ctx).map_err(|e| e.to_string())),
                    cpu: Device::cpu(),
                    geometry: None,
                    bake_id: None,
                    flats: HashMap::new(),
                    tracers: HashMap::new(),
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

struct WorkerState {
    /// The GPU device: the app's, or one opened on first use (or why none could be).
    gpu: Option<Result<Device, String>>,
    /// The CPU reference tracer.
    cpu: Device,
    /// The scene's BVH and triangles, built once per scene (the `Arc<Scene>` is held, so
    /// `ptr_eq` cannot be fooled by a reused address).
    geometry: Option<(Arc<Scene>, Arc<TraceGeometry>)>,
    /// The bake the caches below belong to ([`Bake::id`]).
    bake_id: Option<u64>,
    /// Per method and effect set, the flattened scene of the current bake (shared by both
    /// tracers).
    flats: HashMap<(Method, TraceEffects), Arc<TraceScene>>,
    /// Per (method, effects, tracer, traversal, size), a tracer over the current bake.
    tracers: HashMap<(Method, TraceEffects, Backend, Traversal, [u32; 2]), Tracer>,
}

impl WorkerState {
    fn render(&mut self, request: &FrameRequest) -> FrameDone {
        if self.bake_id != Some(request.bake.id) {
            self.tracers.clear();
            self.flats.clear();
            self.bake_id = Some(request.bake.id);
        }
        // The CPU reference tracer walks our BVH only.
        let traversal = match request.tracer {
            Backend::Gpu => request.traversal,
            Backend::Cpu => Traversal::Bvh,
        };
        let mut done = FrameDone {
            serial: request.serial,
            method: request.method,
            tracer: request.tracer,
            traversal,
            view: request.view,
            adapter: None,
            timestamps: false,
            ray_query: false,
            result: Err(String::new()),
        };
        let device = match request.tracer {
            Backend::Cpu => self.cpu.clone(),
            Backend::Gpu => match self
                .gpu
                .get_or_insert_with(|| Device::open(Backend::Gpu).map_err(|e| e.to_string()))
            {
                Ok(d) => d.clone(),
                Err(e) => {
                    done.result = Err(e.clone());
                    return done;
                }
            },
        };
        if let Some(ctx) = device.context() {
            done.adapter = Some(ctx.adapter_description());
            done.timestamps = ctx.timestamps;
            done.ray_query = ctx.ray_query();
        }
        done.result = self.frame(request, &device, traversal);
        done
    }

    fn frame(
        &mut self,
        request: &FrameRequest,
        device: &Device,
        traversal: Traversal,
    ) -> Result<FrameSample, String> {
        let effects = request.effects;
        let key = (
            request.method,
            effects,
            request.tracer,
            traversal,
            request.size,
        );
        let mut setup_seconds = None;
        if !self.tracers.contains_key(&key) {
            let start = Instant::now();
            let flat = self.flat(request, effects).map_err(|e| e.to_string())?;
            let size = (request.size[0], request.size[1]);
            let tracer = Tracer::new(device, flat, traversal, size).map_err(|e| e.to_string())?;
            setup_seconds = Some(start.elapsed().as_secs_f64());
            self.tracers.insert(key, tracer);
        }
        let tracer = self.tracers.get_mut(&key).expect("inserted above");
        let r = tracer
            .frame(&request.camera, request.view, true)
            .map_err(|e| e.to_string())?;
        let flat = tracer.scene();
        Ok(FrameSample {
            image: to_image(request.size, r.pixels.as_deref().unwrap_or(&[])),
            counters: r.counters,
            gpu_seconds: r.gpu_seconds,
            wall_seconds: r.wall_seconds,
            setup_seconds,
            memory: flat.memory,
            geometry_bytes: flat.geometry_bytes(),
            flat: tracer.shared_scene(),
            camera: request.camera,
        })
    }

    /// The request's method flattened with `effects` over the current bake, over the scene's
    /// one geometry.
    fn flat(
        &mut self,
        request: &FrameRequest,
        effects: TraceEffects,
    ) -> Result<Arc<TraceScene>, TraceError> {
        if let Some(flat) = self.flats.get(&(request.method, effects)) {
            return Ok(flat.clone());
        }
        let geometry = match &self.geometry {
            Some((scene, g)) if Arc::ptr_eq(scene, &request.scene) => g.clone(),
            _ => {
                let g = TraceGeometry::new(&request.scene)?;
                self.geometry = Some((request.scene.clone(), g.clone()));
                g
            }
        };
        let flat = Arc::new(TraceScene::with_effects(
            geometry,
            &request.scene,
            request.method,
            Some(&request.bake.micromaps),
            Some(&request.bake.blend_micromaps),
            effects,
        )?);
        self.flats.insert((request.method, effects), flat.clone());
        Ok(flat)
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
