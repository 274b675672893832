//! The desktop app (eframe, wgpu renderer): a scene panel on the left, the views as tabs in the
//! middle, a status bar with the app's own frame time.
//!
//! | file | holds |
//! | --- | --- |
//! | [`selection`] | [`Selection`] and [`Item`]: the one selection every view reads and writes |
//! | [`bake_job`] | loading and baking on a background thread, with progress |
//! | [`scene_panel`] | the left panel: scene, bake settings, Bake button, triangle choice |
//! | [`subdivision_view`] | the selected triangle's micro-triangles, bird curve, picked point |
//! | [`render_model`] | the live render as a model the app owns: what is traced, the frame in flight, the image, the timing log |
//! | [`render_view`] | the live render: method, level and format, orbit/fly camera, picking, A/B |
//! | [`ab_diff`] | the difference of two A/B methods' images: differing pixels marked, counted |
//! | [`live_render`] | the render thread: wgpu `Renderer`s (or the CPU tracer) per method, frames on request |
//! | [`camera_rig`] | the render's orbit and fly cameras |
//! | [`timings`] | the per-frame samples and per-method figures the Timings view shows |
//! | [`timings_view`] | frame-time plot per method, counts, memory, A/B controls |
//! | [`eval_view`] | the Timings view's accuracy sweep: `eval::run` on a worker thread, progress, its plots |
//! | [`tree_view`] | the talk's succinct tree of the triangle, its bits, the look-up step by step |
//! | [`state_pyramid`] | a triangle's states at every depth (what the subdivision view draws) |
//! | [`frame_timer`] | the app's own frame time |
//! | [`screenshot`] | `--screenshot FILE.png`: save the window once the bake is drawn, exit |
//! | [`palette`] | the colours of states and highlights, and the legend |
//!
//! Every view is a `Default` struct with `ui(&mut self, ui, ctx)`, where [`ViewerContext`] lends
//! it this frame's scene, bake and selection (Rerun's habit: the data is the app's, a view
//! holds only its camera and caches keyed by what they were built from). Views ask for
//! actions with [`AppCommand`]s, which the app runs after the frame's views.

pub mod ab_diff;
pub mod bake_job;
pub mod camera_rig;
pub mod eval_view;
pub mod frame_timer;
pub mod live_render;
pub mod palette;
pub mod render_model;
pub mod render_view;
pub mod scene_panel;
pub mod screenshot;
pub mod selection;
pub mod state_pyramid;
pub mod subdivision_view;
pub mod timings;
pub mod timings_view;
pub mod tree_view;

use std::path::PathBuf;
use std::sync::Arc;

pub use selection::{Item, Selection};

use bake_job::{BakeJob, JobEvent, SceneSource};
use frame_timer::FrameTimer;
use render_model::LiveRender;
use render_view::RenderView;
use scene_panel::ScenePanel;
use screenshot::Screenshot;
use subdivision_view::SubdivisionView;
use timings_view::TimingsView;
use tree_view::TreeView;

use crate::micromap::micromaps::OmmIndex;
use crate::scene::Scene;
use crate::scene::bake::{Bake, BakeSettings};

/// What a view lends from the app for one frame.
pub struct ViewerContext<'a> {
    /// The loaded scene.
    pub scene: Option<&'a Scene>,
    /// Its latest finished bake.
    pub bake: Option<&'a Arc<Bake>>,
    /// The running job, if any.
    pub job: Option<&'a BakeJob>,
    /// The shared selection.
    pub selection: &'a mut Selection,
    /// Actions for the app to run after the views.
    pub commands: &'a mut Vec<AppCommand>,
    /// The live render (the Render view draws it, the Timings view plots its log and sets its
    /// A/B and continuous modes).
    pub render: &'a mut LiveRender,
}

/// An action a view asks the app for.
#[derive(Clone, Debug)]
pub enum AppCommand {
    /// Load a scene and bake it with the panel's settings.
    Open(SceneSource),
    /// Bake the loaded scene again with the panel's settings.
    Bake,
    /// Bake the loaded scene again with these settings (which become the panel's).
    BakeWith(BakeSettings),
}

/// The central area's tabs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Tab {
    /// [`SubdivisionView`].
    #[default]
    Subdivision,
    /// [`TreeView`].
    Tree,
    /// Both, side by side.
    Both,
    /// [`RenderView`].
    Render,
    /// [`TimingsView`].
    Timings,
}

impl Tab {
    /// All tabs, in order.
    pub const ALL: [Tab; 5] = [
        Tab::Subdivision,
        Tab::Tree,
        Tab::Both,
        Tab::Render,
        Tab::Timings,
    ];

    /// The tab named `name` (`subdivision`, `tree`, `both`, `render`, `timings`), for
    /// `--view`.
    pub fn parse(name: &str) -> Result<Tab, String> {
        match name {
            "subdivision" => Ok(Tab::Subdivision),
            "tree" => Ok(Tab::Tree),
            "both" => Ok(Tab::Both),
            "render" => Ok(Tab::Render),
            "timings" => Ok(Tab::Timings),
            _ => Err(format!(
                "unknown view '{name}': expected subdivision, tree, both, render or timings"
            )),
        }
    }

    /// The tab's title.
    pub const fn title(self) -> &'static str {
        match self {
            Tab::Subdivision => "Subdivision",
            Tab::Tree => "Succinct tree",
            Tab::Both => "Side by side",
            Tab::Render => "Render",
            Tab::Timings => "Timings",
        }
    }
}

/// How the app starts.
#[derive(Clone, Debug, Default)]
pub struct StartOptions {
    /// The scene to open (`builtin` or a path); `None` opens the built-in scene.
    pub scene: Option<String>,
    /// Save the window to this PNG once the bake is drawn, then exit.
    pub screenshot: Option<PathBuf>,
    /// The tab shown first (the subdivision view by default).
    pub view: Option<Tab>,
    /// Start the render in A/B mode over these methods (none: A/B off).
    pub ab: Vec<crate::trace::Method>,
    /// The bounds every scene the app opens is loaded under (`--max-triangles`, …).
    pub limits: crate::scene::load::LoadLimits,
}

/// The whole app's state.
#[derive(Default)]
pub struct OmmApp {
    /// The loaded scene.
    pub scene: Option<Arc<Scene>>,
    /// What its bakes share (its alpha textures' square grids): kept across rebakes.
    pub prepared: Option<Arc<crate::scene::bake::PreparedScene>>,
    /// Its latest finished bake.
    pub bake: Option<Arc<Bake>>,
    /// The running load or bake.
    pub job: Option<BakeJob>,
    /// Errors to show (loading failures, bad dropped files), newest last.
    pub errors: Vec<String>,
    /// The shared selection.
    pub selection: Selection,
    /// The left panel.
    pub scene_panel: ScenePanel,
    /// The subdivision view.
    pub subdivision: SubdivisionView,
    /// The tree view.
    pub tree: TreeView,
    /// The live render: the model the Render and Timings views draw (lent to them through
    /// [`ViewerContext::render`]); it asks for the frames, whatever the tab.
    pub render: LiveRender,
    /// The Render view's own drawing state (textures, where the image is).
    pub render_view: RenderView,
    /// The Timings view.
    pub timings: TimingsView,
    /// The tab shown.
    pub tab: Tab,
    /// The app's frame time.
    pub frame_timer: FrameTimer,
    /// A pending `--screenshot`.
    pub screenshot: Option<Screenshot>,
    /// The bounds scenes are loaded under (the command line's, or the defaults).
    pub limits: crate::scene::load::LoadLimits,
    /// A context to wake the UI from the job's thread (set on the first frame).
    repaint: Option<egui::Context>,
}

impl OmmApp {
    /// An app that starts loading `options.scene` (the built-in scene by default).
    pub fn new(options: StartOptions) -> OmmApp {
        let mut app = OmmApp {
            screenshot: options.screenshot.map(Screenshot::new),
            tab: options.view.unwrap_or_default(),
            limits: options.limits,
            ..OmmApp::default()
        };
        if !options.ab.is_empty() {
            app.render.ab.methods = options.ab;
            app.render.ab.enabled = true;
        }
        let source = SceneSource::Named(options.scene.unwrap_or_else(|| "builtin".to_owned()));
        app.run_command(AppCommand::Open(source));
        app
    }

    /// An app with a context to wake it from background threads (eframe calls this).
    pub fn with_context(mut self, ctx: &egui::Context) -> OmmApp {
        self.repaint = Some(ctx.clone());
        self
    }

    /// Blocks until the running job (if any) has ended and takes its results (tests and
    /// `--screenshot`; the UI itself only polls).
    pub fn wait_for_job(&mut self) {
        if let Some(mut job) = self.job.take() {
            let events = job.wait();
            for event in events {
                self.apply(event);
            }
        }
    }

    /// Runs a command now: starts a load-and-bake job (the newest job wins; a running one is
    /// left to finish unseen).
    pub fn run_command(&mut self, command: AppCommand) {
        let source = match command {
            AppCommand::Open(source) => source,
            AppCommand::Bake => match (&self.scene, &self.prepared) {
                (Some(scene), Some(prepared)) => {
                    SceneSource::Loaded(scene.clone(), prepared.clone())
                }
                _ => return,
            },
            AppCommand::BakeWith(settings) => {
                self.scene_panel.settings = settings;
                match (&self.scene, &self.prepared) {
                    (Some(scene), Some(prepared)) => {
                        SceneSource::Loaded(scene.clone(), prepared.clone())
                    }
                    _ => return,
                }
            }
        };
        let repaint = self.repaint.clone();
        self.job = Some(BakeJob::spawn(
            source,
            self.scene_panel.settings,
            self.limits,
            move || {
                if let Some(ctx) = &repaint {
                    ctx.request_repaint();
                }
            },
        ));
    }

    fn apply(&mut self, event: JobEvent) {
        match event {
            JobEvent::Loaded(scene, prepared) => {
                self.scene_panel.scene_loaded(&scene);
                self.render.scene_loaded(&scene);
                self.scene = Some(scene);
                self.prepared = Some(prepared);
                self.bake = None;
                self.selection.entry = None;
                self.selection.point = None;
            }
            JobEvent::Baked(bake) => {
                // Keep the selected entry if it still exists, else pick the first with a map.
                let entries = &bake.micromaps.entries;
                let entry = match self.selection.entry {
                    Some(e) if e < entries.len() => Some(e),
                    _ => entries
                        .iter()
                        .position(|e| matches!(e.index, OmmIndex::Map(_)))
                        .or((!entries.is_empty()).then_some(0)),
                };
                if let Some(e) = entry {
                    self.selection.select_entry(e, entries[e].level);
                    if self.selection.point.is_none() {
                        self.selection.point = Some([0.28, 0.4]);
                    }
                } else {
                    self.selection.entry = None;
                }
                self.bake = Some(bake);
            }
            JobEvent::Failed(message) => self.errors.push(message),
        }
    }

    fn poll_job(&mut self) {
        if let Some(job) = &mut self.job {
            let (events, ended) = job.poll();
            if ended {
                self.job = None;
            }
            for event in events {
                self.apply(event);
            }
        }
    }

    /// Files dropped on the window: the first one is opened.
    fn take_dropped_files(&mut self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        if let Some(file) = dropped.first() {
            let path = file.path().to_owned();
            if path.as_os_str().is_empty() {
                match file.bytes() {
                    Ok(bytes) => self.run_command(AppCommand::Open(SceneSource::Bytes {
                        bytes: bytes.into(),
                        name: "dropped file".to_owned(),
                    })),
                    Err(e) => self
                        .errors
                        .push(format!("could not read the dropped file: {e}")),
                }
            } else {
                self.run_command(AppCommand::Open(SceneSource::Path(path)));
            }
        }
    }

    /// One frame of the whole app, in any `Ui` (eframe's root, or a test harness's).
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        if self.repaint.is_none() {
            self.repaint = Some(ctx.clone());
        }
        self.frame_timer.begin_frame();
        self.poll_job();
        self.take_dropped_files(&ctx);

        let mut commands = Vec::new();
        let OmmApp {
            scene,
            bake,
            job,
            errors,
            selection,
            scene_panel,
            subdivision,
            tree,
            render,
            render_view,
            timings,
            tab,
            frame_timer,
            screenshot,
            limits: _,
            prepared: _,
            repaint: _,
        } = self;
        render.tick(&ctx, scene.as_ref(), bake.as_ref(), *tab == Tab::Render);
        let rendering = render.rendering();
        let mut view_ctx = ViewerContext {
            scene: scene.as_deref(),
            bake: bake.as_ref(),
            job: job.as_ref(),
            selection,
            commands: &mut commands,
            render,
        };

        egui::Panel::bottom("status_bar").show(ui, |ui| {
            ui.horizontal(|ui| {
                frame_timer.ui(ui, rendering);
                ui.separator();
                match (view_ctx.scene, view_ctx.bake) {
                    (Some(s), Some(b)) => ui.label(format!(
                        "{}: {} masked triangles baked ({:?}, {:?})",
                        s.name,
                        b.micromaps.entries.len(),
                        b.settings.format,
                        b.settings.mode
                    )),
                    (Some(s), None) => ui.label(format!("{}: not baked", s.name)),
                    _ => ui.label("no scene"),
                };
                if view_ctx.job.is_some() {
                    ui.separator();
                    ui.spinner();
                }
            });
        });
        egui::Panel::left("scene_panel")
            .resizable(true)
            .default_size(290.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| scene_panel.ui(ui, &mut view_ctx));
            });
        egui::CentralPanel::default().show(ui, |ui| {
            let mut dismiss = None;
            for (k, e) in errors.iter().enumerate() {
                ui.horizontal(|ui| {
                    ui.colored_label(ui.visuals().error_fg_color, format!("error: {e}"));
                    if ui.small_button("dismiss").clicked() {
                        dismiss = Some(k);
                    }
                });
            }
            if let Some(k) = dismiss {
                errors.remove(k);
            }
            ui.horizontal(|ui| {
                for t in Tab::ALL {
                    ui.selectable_value(tab, t, t.title());
                }
            });
            ui.separator();
            match tab {
                Tab::Subdivision => subdivision.ui(ui, &mut view_ctx),
                Tab::Tree => tree.ui(ui, &mut view_ctx),
                Tab::Render => render_view.ui(ui, &mut view_ctx),
                Tab::Timings => timings.ui(ui, &mut view_ctx, frame_timer),
                Tab::Both => {
                    let half = ui.available_width() * 0.5;
                    egui::Panel::left("both_left")
                        .resizable(true)
                        .default_size(half)
                        .show(ui, |ui| subdivision.ui(ui, &mut view_ctx));
                    egui::CentralPanel::default().show(ui, |ui| tree.ui(ui, &mut view_ctx));
                }
            }
        });
        selection.end_frame();

        if let Some(shot) = screenshot {
            let idle = job.is_none();
            let before = shot.requested();
            shot.frame(&ctx, idle, errors);
            if shot.requested() && !before {
                // What the picture shows, in numbers (the README's frame-time line).
                eprintln!("app {}", frame_timer.text());
                for s in render.timings.all_stats() {
                    eprintln!(
                        "render {}: {} frames, median {:.2} ms, mean {:.2} ms, wall median {:.2} ms ({})",
                        s.series().label(),
                        s.frames,
                        s.median_ms,
                        s.mean_ms,
                        s.median_wall_ms,
                        s.source.describe()
                    );
                }
            }
        }
        for command in commands {
            self.run_command(command);
        }
        if self.job.is_some() {
            // Progress: wake up now and then even if the job's callbacks are throttled.
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
        }
        self.frame_timer.end_frame();
    }
}

/// The eframe side: the app's one window.
struct EframeApp(OmmApp);

impl eframe::App for EframeApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        if self.0.render.shared_gpu.is_none()
            && let Some(rs) = frame.wgpu_render_state()
        {
            // The live render traces on the device that draws the window.
            self.0.render.shared_gpu = Some(crate::gpu::GpuContext::from_shared(
                &rs.adapter,
                rs.device.clone(),
                rs.queue.clone(),
            ));
        }
        self.0.ui(ui);
    }
}

/// eframe's wgpu set-up with the device opened for the tracer too: egui's own descriptor plus
/// timestamps and the adapter's storage limits ([`crate::gpu::app_bridge::device_descriptor`]).
fn wgpu_options() -> eframe::egui_wgpu::WgpuConfiguration {
    let mut options = eframe::egui_wgpu::WgpuConfiguration::default();
    if let eframe::egui_wgpu::WgpuSetup::CreateNew(create) = &mut options.wgpu_setup {
        let base = create.device_descriptor.clone();
        create.device_descriptor = Arc::new(move |adapter| {
            crate::gpu::app_bridge::device_descriptor(adapter, base(adapter))
        });
    }
    options
}

/// Opens the window and runs until it is closed. With `--screenshot`, returns an error when the
/// image could not be taken or saved.
pub fn run(options: StartOptions) -> anyhow::Result<()> {
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("ommscope")
            .with_inner_size([1280.0, 800.0])
            .with_drag_and_drop(true),
        wgpu_options: wgpu_options(),
        ..eframe::NativeOptions::default()
    };
    let outcome = options
        .screenshot
        .as_ref()
        .map(|_| screenshot::Outcome::default());
    let outcome_for_app = outcome.clone();
    eframe::run_native(
        "ommscope",
        native,
        Box::new(move |cc| {
            let mut app = OmmApp::new(options).with_context(&cc.egui_ctx);
            if let (Some(shot), Some(outcome)) = (&mut app.screenshot, outcome_for_app) {
                shot.outcome = outcome;
            }
            Ok(Box::new(EframeApp(app)))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window failed: {e}"))?;
    match outcome {
        None => Ok(()),
        Some(outcome) => outcome.result(),
    }
}
