//! The live render as a model the app owns ([`LiveRender`]): what is traced, the frame in
//! flight on the render thread ([`live_render`](super::live_render)), the newest image and
//! the timing log. [`LiveRender::tick`] runs every frame, whatever the tab, and asks the
//! worker for one frame at a time —
//!
//! - when the image is out of date (method, camera, size, bake or tracer changed) and the
//!   Render view is shown;
//! - every frame while **continuous** is on (the same method again: a steady frame-time graph);
//! - every frame while **A/B** is on, cycling through [`AbMode::methods`] × [`AbMode::traversals`]
//!   one frame each, so the methods (and the same method on both traversals) share the same
//!   camera, machine load and clocks; with [`AbMode::show_difference`], the first two series'
//!   images of one frame are compared ([`super::ab_diff`]).
//!
//! Each shaded frame's time and counters go to [`LiveRender::timings`], keyed by method and
//! traversal ([`Series`]). The debug overlay (each primary hit coloured by what the any-hit
//! code decided: `gpu::trace::View::OmmStates`) traces no shadow rays, so its frames are shown
//! but not timed, and A/B frames are always shaded.
//!
//! The model knows no widgets and no textures: the Render view ([`super::render_view`]) draws
//! it and uploads [`LiveRender::image`] when [`LiveRender::image_generation`] changes; the
//! Timings view ([`super::timings_view`]) reads its log and sets its A/B and continuous modes.
//! Neither view holds state of the other.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

use super::ab_diff::{self, AbDiff};
use super::camera_rig::CameraRig;
use super::live_render::{FrameDone, FrameRequest, RenderWorker};
use super::timings::{Sample, Series, TimeSource, TimingLog};
use crate::gpu::GpuContext;
use crate::gpu::ray_query::Traversal;
use crate::gpu::trace::View;
use crate::scene::Scene;
use crate::scene::bake::Bake;
use crate::trace::{Camera, Method, TraceScene};
use crate::trace::{EffectsChoice, TraceEffects};
use crate::tracer::Backend;

/// An A/B series' newest image and what it was traced from.
#[derive(Clone)]
struct AbImage {
    key: RenderKey,
    image: egui::ColorImage,
    flat: Arc<TraceScene>,
    camera: Camera,
}

/// What an image depends on; a new one is rendered when it changes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderKey {
    /// [`Bake::id`]: a counter, not an address.
    bake: u64,
    method: Method,
    traversal: Traversal,
    eye: [f32; 3],
    target: [f32; 3],
    size: [u32; 2],
    tracer: Backend,
    view: View,
    effects: TraceEffects,
}

/// A/B mode: methods × traversals traced in turn, one frame each.
#[derive(Clone, Debug, PartialEq)]
pub struct AbMode {
    /// On or off.
    pub enabled: bool,
    /// The methods cycled through, in order (those the bake cannot trace are skipped).
    pub methods: Vec<Method>,
    /// The traversals each method is traced on, in order (those that cannot run here are
    /// skipped): `[Bvh, Rq]` compares the same method on our BVH and the driver's.
    pub traversals: Vec<Traversal>,
    /// Frames started since A/B mode went on.
    pub turn: usize,
    /// Show the difference of the first two series' images instead of one image
    /// ([`super::ab_diff`]).
    pub show_difference: bool,
}

impl Default for AbMode {
    fn default() -> AbMode {
        AbMode {
            enabled: false,
            methods: vec![Method::Texture, Method::RAW4],
            traversals: vec![Traversal::Bvh],
            turn: 0,
            show_difference: false,
        }
    }
}

impl AbMode {
    /// The cycle: every method on every traversal, method-major, those that can run.
    pub fn cycle(&self, bake: &Bake, traversal_ok: impl Fn(Traversal) -> bool) -> Vec<Series> {
        self.methods
            .iter()
            .filter(|m| unavailable(**m, bake).is_none())
            .flat_map(|m| {
                self.traversals
                    .iter()
                    .filter(|t| traversal_ok(**t))
                    .map(|t| Series::new(*m, *t))
            })
            .collect()
    }

    /// The series of the next frame (and advances), `None` when none of them can run.
    fn next(&mut self, bake: &Bake, traversal_ok: impl Fn(Traversal) -> bool) -> Option<Series> {
        let runnable = self.cycle(bake, traversal_ok);
        let s = *runnable.get(self.turn % runnable.len().max(1))?;
        self.turn += 1;
        Some(s)
    }
}

/// The live render: what is traced (method, tracer, traversal, camera, size, A/B), the frame
/// in flight, the newest image and the timing log. Owned by the app; the Render and Timings
/// views read and change it through [`super::ViewerContext::render`].
pub struct LiveRender {
    /// The method traced (and shown).
    pub method: Method,
    /// The tracer asked for (the GPU one falls back to the CPU one when no adapter opens).
    pub tracer: Backend,
    /// The GPU tracer's traversal: our BVH or the driver's (ray queries).
    pub traversal: Traversal,
    /// The camera.
    pub camera: CameraRig,
    /// Image size, pixels.
    pub size: [u32; 2],
    /// Render every frame, not only when something changed.
    pub continuous: bool,
    /// A/B mode.
    pub ab: AbMode,
    /// The debug overlay: hits coloured by OMM state and any-hit fallbacks.
    pub overlay: bool,
    /// The effects simulated: what the scene calls for (`Auto`), or a set the user picked.
    pub effects: EffectsChoice,
    /// What the scene calls for, read once when it loads ([`LiveRender::scene_loaded`]).
    pub scene_effects: TraceEffects,
    /// The effect set the timing log's frames were traced with.
    timed_effects: Option<TraceEffects>,
    /// The frames' times and counters.
    pub timings: TimingLog,
    /// The method of the image shown: on the GPU, the method of the pipeline that ran.
    pub shown_method: Option<Method>,
    /// The tracer of the image shown.
    pub shown_tracer: Option<Backend>,
    /// The traversal of the renderer that drew the image shown.
    pub shown_traversal: Option<Traversal>,
    /// What the image shown shows (shaded, or the overlay).
    pub shown_view: Option<View>,
    /// The image shown's flattened scene (its method, its bake) and camera: what a click
    /// replays ([`super::render_view::pick`]).
    pub shown_frame: Option<(Arc<TraceScene>, Camera)>,
    /// In A/B mode, each series' newest image with what it was traced from.
    ab_images: HashMap<Series, AbImage>,
    /// The difference of the first two A/B series' images of the same frame, when there is one.
    pub ab_difference: Option<(Series, Series, AbDiff)>,
    /// Milliseconds the last frame shown took (GPU timestamps when there are, else wall).
    pub last_ms: Option<f64>,
    /// The adapter the GPU tracer runs on, once it has run.
    pub adapter: Option<String>,
    /// Whether that adapter gives GPU timestamps.
    pub timestamps: bool,
    /// Whether the render thread's device has ray queries: `None` until its first GPU answer
    /// (or, on the window's device, known from `shared_gpu`).
    pub ray_query: Option<bool>,
    /// Why the GPU tracer could not run, when it could not (the CPU one took over).
    pub gpu_error: Option<String>,
    /// Frames traced since the start.
    pub frames: u64,
    /// The app's device, lent by eframe (`None` in tests and without the wgpu renderer).
    pub shared_gpu: Option<GpuContext>,
    /// Trace on the window's device (`shared_gpu`) instead of a device of the tracer's own.
    /// Off by default: on a software adapter the window's drawing then shares the queue, so
    /// wall times include it, and lavapipe's pass timestamps on that device read near zero
    /// (0.04–2 ms against 600 ms of wall time, Mesa 22.3), so frame times are not comparable
    /// with `ommscope bench`.
    pub share_device: bool,
    worker: Option<RenderWorker>,
    pending: Option<(u64, RenderKey)>,
    serial: u64,
    shown: Option<RenderKey>,
    /// The newest image shown (the view uploads it when [`LiveRender::image_generation`]
    /// changes).
    pub image: Option<egui::ColorImage>,
    /// Counts changes of `image` and of `ab_difference`.
    pub image_generation: u64,
    error: Option<String>,
    started: Instant,
}

impl Default for LiveRender {
    fn default() -> LiveRender {
        LiveRender {
            method: Method::RAW4,
            tracer: Backend::Gpu,
            traversal: Traversal::Bvh,
            camera: CameraRig::default(),
            size: [320, 200],
            continuous: false,
            ab: AbMode::default(),
            overlay: false,
            effects: EffectsChoice::Auto,
            scene_effects: TraceEffects::ALPHA_TEST,
            timed_effects: None,
            timings: TimingLog::default(),
            shown_method: None,
            shown_tracer: None,
            shown_frame: None,
            ab_images: HashMap::new(),
            ab_difference: None,
            shown_traversal: None,
            shown_view: None,
            last_ms: None,
            adapter: None,
            timestamps: false,
            ray_query: None,
            gpu_error: None,
            frames: 0,
            shared_gpu: None,
            share_device: false,
            worker: None,
            pending: None,
            serial: 0,
            shown: None,
            image: None,
            image_generation: 0,
            error: None,
            started: Instant::now(),
        }
    }
}

impl std::fmt::Debug for LiveRender {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RenderView")
            .field("method", &self.method)
            .field("tracer", &self.tracer)
            .field("traversal", &self.traversal)
            .field("camera", &self.camera)
            .finish_non_exhaustive()
    }
}

/// Why `method` cannot trace this bake, if it cannot.
impl LiveRender {
    /// Takes in a newly loaded scene: reads the effects it calls for (O(triangles), once).
    pub fn scene_loaded(&mut self, scene: &crate::scene::Scene) {
        self.scene_effects = TraceEffects::of(scene);
    }

    /// The effects the frames simulate: [`LiveRender::effects`] against the scene's.
    pub fn effects_traced(&self) -> TraceEffects {
        match self.effects {
            EffectsChoice::Auto => self.scene_effects,
            EffectsChoice::Set(set) => set,
        }
    }
}

pub fn unavailable(method: Method, bake: &Bake) -> Option<String> {
    if let Err(e) = method.check() {
        return Some(e.to_string());
    }
    match (method.micromap_format(), bake.micromaps.format()) {
        (Some(want), Some(have)) if want != have => Some(format!(
            "reads {}-state micromaps; the bake is {}-state (bake again with that format)",
            want.bits_per_state() * 2,
            have.bits_per_state() * 2
        )),
        _ => None,
    }
}

impl LiveRender {
    /// What A/B series `series`' newest image was traced from (its flattened scene and
    /// camera), for a click on the difference image.
    pub fn ab_frame(&self, series: Series) -> Option<(Arc<TraceScene>, Camera)> {
        self.ab_images
            .get(&series)
            .map(|i| (i.flat.clone(), i.camera))
    }

    /// Whether a frame is being traced.
    pub fn busy(&self) -> bool {
        self.pending.is_some()
    }

    /// Whether the live render is producing frames (one in flight, or continuous / A/B
    /// mode): the status bar shows a frame rate only then.
    pub fn rendering(&self) -> bool {
        self.pending.is_some() || self.continuous || self.ab.enabled
    }

    /// The error shown under the controls (the last frame's, or the render thread's), if any.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Whether the device the frames go to has ray queries, as far as known: the window's
    /// device says so at once, the render thread's own after its first GPU answer.
    fn device_ray_query(&self) -> Option<bool> {
        match (&self.shared_gpu, self.share_device) {
            (Some(gpu), true) => Some(gpu.ray_query()),
            _ => self.ray_query,
        }
    }

    /// Why `traversal` cannot draw here, if it cannot: the CPU tracer walks our BVH only, and
    /// the driver's needs a device with `EXPERIMENTAL_RAY_QUERY`. While the device is not
    /// known yet (before the first GPU frame) ray queries count as possible; the render thread
    /// then answers with the error if they are not.
    pub fn traversal_unavailable(&self, traversal: Traversal) -> Option<String> {
        if traversal == Traversal::Bvh {
            return None;
        }
        if self.tracer == Backend::Cpu {
            return Some(
                "the CPU reference tracer walks our BVH only; pick the wgpu tracer for the \
                 driver's"
                    .to_owned(),
            );
        }
        match self.device_ray_query() {
            Some(false) => Some(format!(
                "the adapter {} has no EXPERIMENTAL_RAY_QUERY (VK_KHR_ray_query): lavapipe has \
                 it from Mesa 25 on (.ci/mesa25.sh), Debian 12's Mesa 22.3 does not",
                match (&self.adapter, &self.shared_gpu) {
                    (Some(a), _) => a.clone(),
                    (None, Some(gpu)) => gpu.adapter_description(),
                    (None, None) => "of the render thread".to_owned(),
                }
            )),
            _ => None,
        }
    }

    /// Runs every frame (before the views): takes the worker's answer and asks for the next
    /// frame if one is wanted (see the module docs). `visible`: the render view is shown.
    pub fn tick(
        &mut self,
        ctx: &egui::Context,
        scene: Option<&Arc<Scene>>,
        bake: Option<&Arc<Bake>>,
        visible: bool,
    ) {
        self.poll();
        let (Some(scene), Some(bake)) = (scene, bake) else {
            return;
        };
        if self.pending.is_some() {
            return;
        }
        let Some(camera) = self.camera.camera(scene) else {
            return;
        };
        // Frames of another effect set are not comparable: the log starts again.
        let effects = self.effects_traced();
        if self.timed_effects != Some(effects) {
            if self.timed_effects.is_some() {
                self.timings.clear();
            }
            self.timed_effects = Some(effects);
        }
        let animate = self.ab.enabled || self.continuous;
        let key_for = |series: Series, view: &LiveRender| RenderKey {
            bake: bake.id,
            method: series.method,
            traversal: series.traversal,
            eye: camera.eye.to_array(),
            target: camera.target.to_array(),
            size: view.size,
            tracer: view.tracer,
            view: if view.overlay && !view.ab.enabled {
                View::OmmStates
            } else {
                View::Shaded
            },
            effects: view.effects_traced(),
        };
        let series = if self.ab.enabled {
            let ok: Vec<Traversal> = [Traversal::Bvh, Traversal::Rq]
                .into_iter()
                .filter(|t| self.traversal_unavailable(*t).is_none())
                .collect();
            match self.ab.next(bake, |t| ok.contains(&t)) {
                Some(s) => s,
                None => return,
            }
        } else {
            if unavailable(self.method, bake).is_some()
                || self.traversal_unavailable(self.traversal).is_some()
            {
                return;
            }
            Series::new(self.method, self.traversal)
        };
        let key = key_for(series, self);
        let stale = visible && self.shown != Some(key);
        if !(animate || stale) {
            return;
        }
        self.send(ctx, key, scene, bake, camera);
    }

    fn send(
        &mut self,
        ctx: &egui::Context,
        key: RenderKey,
        scene: &Arc<Scene>,
        bake: &Arc<Bake>,
        camera: Camera,
    ) {
        if self.worker.is_none() {
            let wake = ctx.clone();
            let shared = self.shared_gpu.clone().filter(|_| self.share_device);
            match RenderWorker::spawn(shared, move || wake.request_repaint()) {
                Ok(w) => self.worker = Some(w),
                Err(e) => {
                    self.error = Some(e);
                    self.stop_animating();
                    return;
                }
            }
        }
        let Some(worker) = &self.worker else { return };
        self.serial += 1;
        let request = FrameRequest {
            serial: self.serial,
            scene: scene.clone(),
            bake: bake.clone(),
            method: key.method,
            camera,
            size: key.size,
            tracer: key.tracer,
            traversal: key.traversal,
            view: key.view,
            effects: key.effects,
        };
        match worker.request(request) {
            Ok(()) => self.pending = Some((self.serial, key)),
            Err(e) => {
                self.worker = None;
                self.error = Some(e);
                self.stop_animating();
            }
        }
    }

    /// Drops the render thread (it waits for the frame in flight): the next frame starts a
    /// new one, on the device [`LiveRender::share_device`] now names.
    pub fn restart_worker(&mut self) {
        self.worker = None;
        self.pending = None;
        self.shown = None;
        self.ray_query = None;
    }

    fn stop_animating(&mut self) {
        self.continuous = false;
        self.ab.enabled = false;
    }

    /// The difference of the first two A/B series (methods × traversals, in order) whose
    /// newest images are of the frame `key` describes (same bake, camera, size, tracer, view).
    fn update_difference(&mut self, key: RenderKey) {
        // Images of an older bake can never pair with this one: drop them (and the flattened
        // scenes they hold).
        self.ab_images.retain(|_, i| i.key.bake == key.bake);
        let same_frame = |k: &RenderKey| {
            RenderKey {
                method: key.method,
                traversal: key.traversal,
                ..*k
            } == key
        };
        let mut of_frame = self
            .ab
            .methods
            .iter()
            .flat_map(|m| self.ab.traversals.iter().map(move |t| Series::new(*m, *t)));
        let mut pair = of_frame
            .by_ref()
            .filter(|s| self.ab_images.get(s).is_some_and(|i| same_frame(&i.key)));
        let (Some(a), Some(b)) = (pair.next(), pair.next()) else {
            self.ab_difference = None;
            return;
        };
        let diff = ab_diff::difference(&self.ab_images[&a].image, &self.ab_images[&b].image);
        self.ab_difference = diff.map(|d| (a, b, d));
        self.image_generation += 1;
    }

    fn poll(&mut self) {
        let Some(worker) = &self.worker else { return };
        match worker.poll() {
            Ok(Some(done)) => self.take(done),
            Ok(None) => {}
            Err(e) => {
                self.worker = None;
                self.pending = None;
                self.error = Some(e);
                self.stop_animating();
            }
        }
    }

    fn take(&mut self, done: FrameDone) {
        let key = match self.pending {
            Some((serial, key)) if serial == done.serial => key,
            _ => return,
        };
        self.pending = None;
        if done.adapter.is_some() {
            self.adapter = done.adapter.clone();
            self.timestamps = done.timestamps;
            self.ray_query = Some(done.ray_query);
        }
        let series = Series::new(done.method, done.traversal);
        let sample = match done.result {
            Ok(sample) => sample,
            Err(e) => {
                self.shown = Some(key);
                if done.tracer == Backend::Gpu && done.adapter.is_none() {
                    // No device: the CPU reference tracer takes over.
                    self.gpu_error = Some(e);
                    self.tracer = Backend::Cpu;
                } else {
                    self.error = Some(format!(
                        "{} on {}: {e}",
                        series.label(),
                        done.tracer.label()
                    ));
                    // Ray queries asked for before the device was known: from now on the
                    // option is disabled and A/B skips it, so A/B and continuous go on.
                    let rq_missing = done.traversal == Traversal::Rq && !done.ray_query;
                    if !rq_missing {
                        self.stop_animating();
                    }
                }
                return;
            }
        };
        self.error = None;
        self.frames += 1;
        let timed = done.view == View::Shaded;
        let (ms, source) = match (done.tracer, sample.gpu_seconds) {
            (Backend::Gpu, Some(s)) => (s * 1e3, TimeSource::GpuTimestamps),
            (Backend::Gpu, None) => (sample.wall_seconds * 1e3, TimeSource::GpuWall),
            (Backend::Cpu, _) => (sample.wall_seconds * 1e3, TimeSource::CpuWall),
        };
        // The first frame of a new renderer includes no build time (it is timed apart), but a
        // cold pipeline's first dispatch is slower: it is still recorded, it is a real frame.
        if timed {
            self.timings.record(Sample {
                at: self.started.elapsed().as_secs_f64(),
                method: done.method,
                traversal: done.traversal,
                ms,
                source,
                wall_ms: sample.wall_seconds * 1e3,
                counters: sample.counters,
                pixels: key.size[0] * key.size[1],
            });
        }
        self.timings
            .set_memory(done.method, sample.memory, sample.geometry_bytes);
        // In A/B mode the image shown stays the selected method and traversal's (if they are
        // in the cycle).
        let selected = Series::new(self.method, self.traversal);
        let show = !self.ab.enabled
            || series == selected
            || !(self.ab.methods.contains(&self.method)
                && self.ab.traversals.contains(&self.traversal));
        if self.ab.enabled {
            self.ab_images.insert(
                series,
                AbImage {
                    key,
                    image: sample.image.clone(),
                    flat: sample.flat.clone(),
                    camera: sample.camera,
                },
            );
            self.update_difference(key);
        }
        if show {
            self.image = Some(sample.image);
            self.image_generation += 1;
            self.shown = Some(key);
            self.shown_method = Some(done.method);
            self.shown_tracer = Some(done.tracer);
            self.shown_traversal = Some(done.traversal);
            self.shown_view = Some(done.view);
            self.shown_frame = Some((sample.flat.clone(), sample.camera));
            self.last_ms = Some(ms);
        }
    }

    /// The status line under the controls.
    pub fn status(&self) -> String {
        let tracer = match self.shown_tracer.unwrap_or(self.tracer) {
            // `wgpu · rq`: the compute tracer and its traversal, as the Timings rows say.
            Backend::Gpu => format!(
                "wgpu · {} on {}",
                self.shown_traversal.unwrap_or(self.traversal).name(),
                self.adapter.as_deref().unwrap_or("the default adapter")
            ),
            Backend::Cpu => "CPU reference tracer".to_owned(),
        };
        let time = match (self.last_ms, self.shown_tracer) {
            (Some(ms), Some(Backend::Gpu)) if self.timestamps => {
                format!(", last frame {ms:.1} ms (GPU timestamps)")
            }
            (Some(ms), _) => format!(", last frame {ms:.1} ms (wall)"),
            (None, _) => String::new(),
        };
        format!(
            "tracer: {tracer}, {}x{} px{time}{}",
            self.size[0],
            self.size[1],
            if self.pending.is_some() {
                " (tracing...)"
            } else {
                ""
            }
        )
    }
}
