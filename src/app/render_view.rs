//! The render view: the scene traced live by the wgpu compute tracer (or the CPU reference
//! tracer, bit-identical) on a background thread ([`live_render`](super::live_render)), with a
//! method switch (every method; those that cannot run are disabled with the reason), a
//! traversal switch (our BVH, or the driver's through ray queries: disabled with the reason
//! where the device has no `EXPERIMENTAL_RAY_QUERY` or the CPU tracer draws), the bake's
//! level and format, an orbit or fly camera ([`camera_rig`](super::camera_rig)), and clicking a
//! pixel selects the triangle and barycentric point hit.
//!
//! The view also drives the frames the Timings view plots: [`RenderView::tick`] runs every
//! frame, whatever the tab, and asks the worker for one frame at a time —
//!
//! - when the image is out of date (method, camera, size, bake or tracer changed) and the view
//!   is shown;
//! - every frame while **continuous** is on (the same method again: a steady frame-time graph);
//! - every frame while **A/B** is on, cycling through [`AbMode::methods`] × [`AbMode::traversals`]
//!   one frame each, so the methods (and the same method on both traversals) share the same
//!   camera, machine load and clocks.
//!
//! Each shaded frame's time and counters go to [`RenderView::timings`], keyed by method and
//! traversal ([`Series`]). The debug overlay
//! (each primary hit coloured by what the any-hit code decided: `gpu::trace::View::OmmStates`)
//! traces no shadow rays, so its frames are shown but not timed, and A/B frames are always
//! shaded.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

use egui::{Sense, TextureOptions, vec2};

use super::ab_diff::{self, AbDiff};
use super::camera_rig::{CameraMode, CameraRig};
use super::live_render::{FrameDone, FrameRequest, RenderWorker};
use super::selection::Item;
use super::timings::{Sample, Series, TimeSource, TimingLog};
use super::{AppCommand, ViewerContext};
use crate::gpu::GpuContext;
use crate::gpu::ray_query::Traversal;
use crate::gpu::trace::View;
use crate::micromap::bake::LevelChoice;
use crate::micromap::index::Level;
use crate::micromap::state::Format;
use crate::scene::Scene;
use crate::scene::bake::Bake;
use crate::trace::layout::{
    OVERLAY_FALLBACK, OVERLAY_GEOMETRY, OVERLAY_KNOWN_OPAQUE, OVERLAY_MISS, OVERLAY_SKIPPED_TESTED,
    OVERLAY_SKIPPED_TRANSPARENT, OVERLAY_TESTED,
};
use crate::trace::{Camera, Method, TraceScene};
use crate::tracer::Backend;

/// Image sizes offered.
pub const SIZES: [[u32; 2]; 4] = [[160, 100], [320, 200], [640, 400], [1280, 800]];

/// The overlay's legend: what each colour of `trace::layout::OVERLAY_STATES` means.
pub const OVERLAY_LEGEND: [(&str, [f32; 3]); 7] = [
    ("miss", OVERLAY_MISS),
    ("opaque geometry", OVERLAY_GEOMETRY),
    ("micromap: opaque", OVERLAY_KNOWN_OPAQUE),
    ("unknown: texture fallback", OVERLAY_FALLBACK),
    ("texture/bitmask test", OVERLAY_TESTED),
    ("+ skipped transparent", OVERLAY_SKIPPED_TRANSPARENT),
    ("+ rejected by a test", OVERLAY_SKIPPED_TESTED),
];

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

/// How the switch names a traversal.
pub const fn traversal_label(t: Traversal) -> &'static str {
    match t {
        Traversal::Bvh => "our BVH",
        Traversal::Rq => "driver BVH (ray query)",
    }
}

/// The view's state: method, tracer, camera, the image and the frame in flight.
pub struct RenderView {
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
    /// replays ([`pick`]).
    pub shown_frame: Option<(Arc<TraceScene>, Camera)>,
    /// In A/B mode, each series' newest image with what it was traced from.
    ab_images: HashMap<Series, AbImage>,
    /// The difference of the first two A/B series' images of the same frame, when there is one.
    pub ab_difference: Option<(Series, Series, AbDiff)>,
    diff_texture: Option<egui::TextureHandle>,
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
    /// Where the image was drawn last frame, screen points (tests click into it).
    pub image_rect: Option<egui::Rect>,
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
    texture: Option<egui::TextureHandle>,
    error: Option<String>,
    started: Instant,
}

impl Default for RenderView {
    fn default() -> RenderView {
        RenderView {
            method: Method::RAW4,
            tracer: Backend::Gpu,
            traversal: Traversal::Bvh,
            camera: CameraRig::default(),
            size: [320, 200],
            continuous: false,
            ab: AbMode::default(),
            overlay: false,
            timings: TimingLog::default(),
            shown_method: None,
            shown_tracer: None,
            shown_frame: None,
            ab_images: HashMap::new(),
            ab_difference: None,
            diff_texture: None,
            shown_traversal: None,
            shown_view: None,
            last_ms: None,
            adapter: None,
            timestamps: false,
            ray_query: None,
            gpu_error: None,
            frames: 0,
            image_rect: None,
            shared_gpu: None,
            share_device: false,
            worker: None,
            pending: None,
            serial: 0,
            shown: None,
            texture: None,
            error: None,
            started: Instant::now(),
        }
    }
}

impl std::fmt::Debug for RenderView {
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

impl RenderView {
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
        self.poll(ctx);
        let (Some(scene), Some(bake)) = (scene, bake) else {
            return;
        };
        if self.pending.is_some() {
            return;
        }
        let Some(camera) = self.camera.camera(scene) else {
            return;
        };
        let animate = self.ab.enabled || self.continuous;
        let key_for = |series: Series, view: &RenderView| RenderKey {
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

    fn stop_animating(&mut self) {
        self.continuous = false;
        self.ab.enabled = false;
    }

    /// The difference of the first two A/B series (methods × traversals, in order) whose
    /// newest images are of the frame `key` describes (same bake, camera, size, tracer, view).
    fn update_difference(&mut self, ctx: &egui::Context, key: RenderKey) {
        let same_frame = |k: &RenderKey| RenderKey {
            method: key.method,
            traversal: key.traversal,
            ..*k
        } == key;
        let mut of_frame = self.ab.methods.iter().flat_map(|m| {
            self.ab
                .traversals
                .iter()
                .map(move |t| Series::new(*m, *t))
        });
        let mut pair = of_frame
            .by_ref()
            .filter(|s| self.ab_images.get(s).is_some_and(|i| same_frame(&i.key)));
        let (Some(a), Some(b)) = (pair.next(), pair.next()) else {
            self.ab_difference = None;
            return;
        };
        let diff = ab_diff::difference(&self.ab_images[&a].image, &self.ab_images[&b].image);
        self.ab_difference = diff.map(|d| {
            match &mut self.diff_texture {
                Some(t) => t.set(d.image.clone(), TextureOptions::NEAREST),
                None => {
                    self.diff_texture =
                        Some(ctx.load_texture("A/B difference", d.image.clone(), TextureOptions::NEAREST))
                }
            }
            (a, b, d)
        });
    }

    fn poll(&mut self, ctx: &egui::Context) {
        let Some(worker) = &self.worker else { return };
        match worker.poll() {
            Ok(Some(done)) => self.take(ctx, done),
            Ok(None) => {}
            Err(e) => {
                self.worker = None;
                self.pending = None;
                self.error = Some(e);
                self.stop_animating();
            }
        }
    }

    fn take(&mut self, ctx: &egui::Context, done: FrameDone) {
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
                    self.error = Some(format!("{} on {}: {e}", series.label(), done.tracer.label()));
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
            self.update_difference(ctx, key);
        }
        if show {
            match &mut self.texture {
                Some(t) => t.set(sample.image, TextureOptions::NEAREST),
                None => {
                    self.texture =
                        Some(ctx.load_texture("render", sample.image, TextureOptions::NEAREST))
                }
            }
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
    fn status(&self) -> String {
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

    /// Draws the view.
    pub fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut ViewerContext<'_>) {
        let (Some(scene), Some(bake)) = (ctx.scene, ctx.bake) else {
            ui.label("No bake yet: the render appears when the scene is baked.");
            return;
        };
        self.method_row(ui, bake);
        self.controls_row(ui, scene);
        bake_row(ui, bake, ctx.job.is_some(), ctx.commands);
        if let Some(why) = unavailable(self.method, bake) {
            ui.colored_label(ui.visuals().warn_fg_color, why);
            return;
        }
        if let Some(why) = self.traversal_unavailable(self.traversal) {
            ui.colored_label(
                ui.visuals().warn_fg_color,
                format!("{}: {why}", traversal_label(self.traversal)),
            );
        }
        if self.camera.camera(scene).is_none() {
            ui.label("The scene is empty.");
            return;
        }
        ui.label(self.status());
        if let Some(e) = &self.gpu_error {
            ui.colored_label(
                ui.visuals().warn_fg_color,
                format!("no GPU tracer ({e}); the CPU reference tracer draws instead"),
            );
        }
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        let difference = self
            .ab_difference
            .as_ref()
            .filter(|_| self.ab.enabled && self.ab.show_difference);
        if let Some((a, b, d)) = difference {
            ui.label(format!("{} against {}: {}", b.label(), a.label(), d.label()))
                .on_hover_text("magenta: pixels that differ; elsewhere A's image, dimmed. Click one to select its triangle and point (as A hit it)");
        }
        let (texture, click_frame) = match (difference, &self.diff_texture) {
            (Some((a, _, _)), Some(t)) => (
                Some(t),
                self.ab_images.get(a).map(|i| (i.flat.clone(), i.camera)),
            ),
            _ => (self.texture.as_ref(), self.shown_frame.clone()),
        };
        let Some(texture) = texture else {
            // A spinner only while a frame is on its way (one that failed says why above).
            if self.pending.is_some() {
                ui.spinner();
            }
            return;
        };
        let avail = ui.available_size() - vec2(0.0, 24.0);
        let aspect = self.size[0] as f32 / self.size[1] as f32;
        let w = avail.x.min(avail.y * aspect).max(64.0);
        let image =
            egui::Image::new((texture.id(), vec2(w, w / aspect))).sense(Sense::click_and_drag());
        let response = ui.add(image);
        self.image_rect = Some(response.rect);
        if response.dragged() {
            let d = response.drag_delta();
            self.camera.drag(d.x, d.y);
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta().y);
            if scroll != 0.0 {
                self.camera.scroll(scroll);
            }
            let moved = ui.input(|i| self.camera.keys(i, i.stable_dt, scene));
            if moved {
                ui.ctx().request_repaint();
            }
        }
        let size = self.size;
        let to_pixel = |p: egui::Pos2| {
            let r = response.rect;
            let x = ((p.x - r.left()) / r.width() * size[0] as f32) as u32;
            let y = ((p.y - r.top()) / r.height() * size[1] as f32) as u32;
            (x.min(size[0] - 1), y.min(size[1] - 1))
        };
        if let Some(p) = response.hover_pos() {
            let (x, y) = to_pixel(p);
            ctx.selection.hover(Item::Pixel { x, y });
        }
        if response.clicked()
            && let Some(p) = response.interact_pointer_pos()
        {
            let (x, y) = to_pixel(p);
            if let Some((flat, shown_camera)) = &click_frame
                && let Some((tri, u, v)) = pick(flat, shown_camera, size, x, y)
                && let Some(e) = bake
                    .micromaps
                    .entries
                    .iter()
                    .position(|e| e.triangle == tri)
            {
                ctx.selection
                    .select_entry(e, bake.micromaps.entries[e].level);
                ctx.selection.point = Some([u, v]);
            }
        }
        if self.overlay && !self.ab.enabled {
            overlay_legend(ui);
        }
        ui.small(match self.camera.mode {
            CameraMode::Orbit => {
                "drag: orbit, scroll: distance, click: select the masked triangle and point hit"
            }
            CameraMode::Fly => {
                "drag: look, W/A/S/D/Q/E: move, scroll: speed, click: select the masked triangle and point hit"
            }
        });
    }

    fn method_row(&mut self, ui: &mut egui::Ui, bake: &Bake) {
        ui.horizontal_wrapped(|ui| {
            ui.label("method");
            for m in Method::ALL {
                let why = unavailable(m, bake);
                let r = ui.add_enabled(
                    why.is_none(),
                    egui::Button::selectable(self.method == m, m.name()),
                );
                let r = match &why {
                    Some(why) => r.on_disabled_hover_text(why.as_str()),
                    None => r,
                };
                if r.clicked() {
                    self.method = m;
                }
            }
        });
        ui.horizontal_wrapped(|ui| {
            ui.label("traversal");
            for t in [Traversal::Bvh, Traversal::Rq] {
                let why = self.traversal_unavailable(t);
                let r = ui.add_enabled(
                    why.is_none(),
                    egui::Button::selectable(self.traversal == t, traversal_label(t)),
                );
                let r = match &why {
                    Some(why) => r.on_disabled_hover_text(why.as_str()),
                    None => r.on_hover_text(match t {
                        Traversal::Bvh => "our binned-SAH BVH, walked in bvh.wgsl",
                        Traversal::Rq => {
                            "the driver's BLAS/TLAS through ray queries; any_hit decides each \
                             MASK candidate"
                        }
                    }),
                };
                if r.clicked() {
                    self.traversal = t;
                }
            }
        });
    }

    fn controls_row(&mut self, ui: &mut egui::Ui, scene: &Scene) {
        ui.horizontal_wrapped(|ui| {
            ui.label("tracer");
            for t in [Backend::Gpu, Backend::Cpu] {
                ui.selectable_value(&mut self.tracer, t, t.label());
            }
            let r = ui
                .add_enabled(
                    self.shared_gpu.is_some(),
                    egui::Checkbox::new(&mut self.share_device, "window's device"),
                )
                .on_hover_text(
                    "trace on the device that draws the window (no second device; on a \
                     software adapter its frame times include the window's drawing)",
                )
                .on_disabled_hover_text("the window does not lend its wgpu device here");
            if r.changed() {
                // A new worker on the other device (dropping the old one waits for its frame).
                self.worker = None;
                self.pending = None;
                self.shown = None;
                self.ray_query = None;
            }
            ui.separator();
            ui.label("camera");
            let mut mode = self.camera.mode;
            ui.selectable_value(&mut mode, CameraMode::Orbit, "orbit");
            ui.selectable_value(&mut mode, CameraMode::Fly, "fly");
            if mode != self.camera.mode {
                self.camera.set_mode(mode, scene);
            }
            if ui.small_button("reset").clicked() {
                self.camera = CameraRig::default();
            }
            ui.separator();
            egui::ComboBox::from_label("size")
                .selected_text(format!("{}x{}", self.size[0], self.size[1]))
                .show_ui(ui, |ui| {
                    for s in SIZES {
                        ui.selectable_value(&mut self.size, s, format!("{}x{}", s[0], s[1]));
                    }
                });
            ui.checkbox(&mut self.continuous, "continuous")
                .on_hover_text("trace every frame, for a steady frame-time graph");
            ui.checkbox(&mut self.ab.enabled, "A/B")
                .on_hover_text("alternate the Timings view's A/B methods, one frame each");
            ui.add_enabled(
                self.ab.enabled,
                egui::Checkbox::new(&mut self.ab.show_difference, "A/B difference"),
            )
            .on_hover_text(
                "show where the first two A/B methods' images differ (magenta), with the count",
            );
            ui.checkbox(&mut self.overlay, "OMM overlay").on_hover_text(
                "colour each primary hit by what the any-hit code decided (no shading, no \
                 shadow rays; A/B frames stay shaded)",
            );
        });
    }
}

/// The overlay's colours, in a row.
fn overlay_legend(ui: &mut egui::Ui) {
    ui.horizontal_wrapped(|ui| {
        for (name, [r, g, b]) in OVERLAY_LEGEND {
            // The palette is linear; the tracers encode it to sRGB, as egui's `Rgba` does.
            let color = egui::Color32::from(egui::Rgba::from_rgb(r, g, b));
            let (rect, _) = ui.allocate_exact_size(vec2(12.0, 12.0), Sense::hover());
            ui.painter().rect_filled(rect, 2.0, color);
            ui.small(name);
        }
    });
}

/// The bake's format and level, changed here by baking again (the scene panel's settings
/// follow).
fn bake_row(ui: &mut egui::Ui, bake: &Bake, busy: bool, commands: &mut Vec<AppCommand>) {
    let current = bake.settings;
    ui.horizontal_wrapped(|ui| {
        ui.label("bake");
        for (format, name) in [
            (Format::TwoState, "bake 2-state"),
            (Format::FourState, "bake 4-state"),
        ] {
            let r = ui.add_enabled(
                !busy,
                egui::Button::selectable(current.format == format, name),
            );
            if r.clicked() && current.format != format {
                commands.push(AppCommand::BakeWith(crate::scene::bake::BakeSettings {
                    format,
                    ..current
                }));
            }
        }
        let level_text = |l: &LevelChoice| match l {
            LevelChoice::Auto { .. } => "auto".to_owned(),
            LevelChoice::Fixed(l) => l.get().to_string(),
        };
        let mut chosen = current.level;
        ui.add_enabled_ui(!busy, |ui| {
            egui::ComboBox::from_label("level")
                .selected_text(level_text(&current.level))
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut chosen, LevelChoice::default(), "auto");
                    for l in 0..=Level::MAX.get() {
                        if let Ok(level) = Level::new(l) {
                            ui.selectable_value(
                                &mut chosen,
                                LevelChoice::Fixed(level),
                                l.to_string(),
                            );
                        }
                    }
                });
        });
        if chosen != current.level {
            commands.push(AppCommand::BakeWith(crate::scene::bake::BakeSettings {
                level: chosen,
                ..current
            }));
        }
        if busy {
            ui.spinner();
        }
    });
}

/// The triangle and barycentric point that pixel `(x, y)` of a `size` image of `flat` at `cam`
/// shows: its primary ray replayed on the CPU twin with `flat`'s own method (the GPU's
/// traversal and any-hit bit for bit, [`TraceScene::primary_hit`]), so a click never selects
/// a triangle the image does not show. `None` for a miss.
pub fn pick(
    flat: &TraceScene,
    cam: &Camera,
    size: [u32; 2],
    x: u32,
    y: u32,
) -> Option<(u32, f32, f32)> {
    let frame = flat.frame(cam, size[0], size[1]).ok()?;
    flat.primary_hit(&frame, x, y)
        .map(|h| (h.scene_triangle, h.u, h.v))
}
