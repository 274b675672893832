//! The accuracy sweep in the Timings view (issue 7): a button runs [`eval::run`] on the open
//! scene on a worker thread, a progress bar follows it, and the finished [`Report`] is drawn
//! as the same plots `ommscope eval` writes as PNGs ([`crate::eval::plots`]), with egui_plot.
//!
//! ## Threads and state
//!
//! | what | where |
//! | --- | --- |
//! | the sweep | its own thread (`ommscope-eval`), on a clone of the open scene |
//! | progress | the latest [`Progress`] in a mutex the worker writes and the UI reads each frame |
//! | the result | one `Result<Report, String>` over an mpsc channel |
//! | cancellation | an `Arc<AtomicBool>` per job, set by **Cancel**, a scene change or a drop of the job, read by `eval::run_with_stop` after each step |
//! | the view's state | an [`EvalView`] in egui's memory ([`EvalView::shared`]), so the Timings view hooks it in with one call, [`show`] |
//!
//! The UI never waits: each frame takes what the channel has. **Cancel** (and a scene change,
//! which cancels) sets the job's stop flag, the one [`eval::run_with_stop`] reads after each
//! step, and moves the job to [`EvalView::stopping`]: its worker ends within one bake or
//! render with `EvalError::Cancelled`, and the view drops it then (the note says where it
//! stopped). Dropping an [`EvalJob`] sets its flag too, so closing the app stops its
//! worker. A report is kept only for the scene it was computed on; opening another scene
//! clears it.
//!
//! Cost: starting a sweep clones the scene on the UI thread (a memcpy of its triangles and
//! textures: nothing for the built-in scene's 83 KB, ~0.1 s for a 10⁶-card forest). The sweep
//! itself is `eval::run`'s (the quick one: ~3 minutes for the built-in scene on the 2-core
//! machine's lavapipe). Plot series are built once per report, not per frame.
//!
//! ## Plots
//!
//! | plot | x | y | one line per |
//! | --- | --- | --- | --- |
//! | pixel error vs memory | memory bytes (log10) | pixel error | format, mode, layout (raw, compact, lossy), over the fixed levels |
//! | micro-triangle error vs memory | memory bytes (log10) | micro-triangle error | the same |
//! | pixel error vs frame time | frame ms | pixel error | method, mode, layout (raw, lossy), over the fixed levels |
//! | memory vs level | level | micromap bytes (log10) | format and layout, exact bakes |
//!
//! The panels are [`crate::eval::plots::sweep_series`], the same [`Panel`]s that
//! `plots::sweep_plots` draws into the PNGs (one grouping, so the two cannot drift); the
//! `opaque`, `texture` and `bitmask` methods are single points (against level, flat lines).
//! Log axes are drawn as log10 of the value with the ticks labelled in the value; the
//! panel's legend corner is the PNG's and is not used here.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use egui_plot::{Legend, Line, Plot, PlotPoints, Points};

use super::ViewerContext;
pub use crate::eval::plots::Panel;
use crate::eval::plots::sweep_series;
use crate::eval::{self, Options, Progress, Report};
use crate::scene::Scene;
use crate::tracer::Backend;

/// The label of the button that starts a sweep.
pub const RUN_LABEL: &str = "Run accuracy sweep (quick)";
/// The title of the Timings view's collapsing section.
pub const SECTION_TITLE: &str = "Accuracy sweep";

/// Which scene a job or report belongs to: its address while the app holds it, with its name
/// and triangle count against an address reused by the next scene.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneKey {
    address: usize,
    name: String,
    triangles: usize,
}

impl SceneKey {
    /// The key of `scene`.
    pub fn of(scene: &Scene) -> SceneKey {
        SceneKey {
            address: std::ptr::from_ref(scene) as usize,
            name: scene.name.clone(),
            triangles: scene.triangles.len(),
        }
    }
}

/// A sweep running on its own thread.
#[derive(Debug)]
pub struct EvalJob {
    progress: Arc<Mutex<Option<Progress>>>,
    result: Receiver<Result<Report, String>>,
    thread: Option<JoinHandle<()>>,
    /// Set by [`EvalJob::cancel`] (and on drop): `eval::run_with_stop` ends at its next step
    /// and the worker stops waking the UI on progress.
    stop: Arc<AtomicBool>,
    /// The scene it runs on.
    pub scene: SceneKey,
    /// The tracer it runs with.
    pub tracer: Backend,
}

impl EvalJob {
    /// Starts `eval::run(scene, options)` on a thread; `repaint` is called on each progress
    /// step and at the end (it must be cheap).
    /// `key` names the scene the app holds (`scene` is the worker's copy of it).
    pub fn spawn(
        scene: Scene,
        key: SceneKey,
        options: Options,
        repaint: impl Fn() + Send + Sync + 'static,
    ) -> EvalJob {
        let progress = Arc::new(Mutex::new(None));
        let stop = Arc::new(AtomicBool::new(false));
        let (send, result) = channel();
        let tracer = options.tracer;
        let thread = {
            let (progress, stop) = (progress.clone(), stop.clone());
            std::thread::Builder::new()
                .name("ommscope-eval".to_owned())
                .spawn(move || {
                    let out = eval::run_with_stop(
                        &scene,
                        &options,
                        &|p: &Progress| {
                            if let Ok(mut slot) = progress.lock() {
                                *slot = Some(p.clone());
                            }
                            if !stop.load(Ordering::Relaxed) {
                                repaint();
                            }
                        },
                        &stop,
                    );
                    let _ = send.send(out.map_err(|e| e.to_string()));
                    // Also when cancelled: the view drops a stopping job on the next frame.
                    repaint();
                })
        };
        let (thread, result) = match thread {
            Ok(thread) => (Some(thread), result),
            Err(e) => {
                let (send, result) = channel();
                let _ = send.send(Err(format!("could not start the sweep thread: {e}")));
                (None, result)
            }
        };
        EvalJob {
            progress,
            result,
            thread,
            stop,
            scene: key,
            tracer,
        }
    }

    /// The latest step done, if any.
    pub fn progress(&self) -> Option<Progress> {
        self.progress.lock().ok().and_then(|p| p.clone())
    }

    /// The result once the sweep has ended (`None` while it runs). A thread that ended
    /// without one (a panic) gives an error.
    pub fn poll(&mut self) -> Option<Result<Report, String>> {
        match self.result.try_recv() {
            Ok(out) => {
                if let Some(thread) = self.thread.take() {
                    let _ = thread.join();
                }
                Some(out)
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                let panicked = self.thread.take().is_none_or(|t| t.join().is_err());
                Some(Err(if panicked {
                    "the sweep thread panicked (see the log)".to_owned()
                } else {
                    "the sweep thread ended without a result".to_owned()
                }))
            }
        }
    }

    /// Asks the worker to stop: `eval::run_with_stop` returns `Cancelled` at its next step
    /// (within one bake or render); [`EvalJob::poll`] then gives that error.
    pub fn cancel(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// Whether [`EvalJob::cancel`] (or a drop) has asked the worker to stop.
    pub fn is_cancelled(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

impl Drop for EvalJob {
    /// A dropped job's worker stops too (its result had nowhere to go).
    fn drop(&mut self) {
        self.cancel();
    }
}

/// The view's state (in egui memory: [`EvalView::shared`]).
#[derive(Debug, Default)]
pub struct EvalView {
    /// The options of the next sweep; `None`: [`Options::quick`] on the GPU tracer when the
    /// app has a GPU (the live render's adapter or eframe's device), else on the CPU one.
    pub options: Option<Options>,
    /// The running sweep.
    pub job: Option<EvalJob>,
    /// Cancelled sweeps whose workers have not ended yet; each is dropped once its worker
    /// has returned (`Cancelled`, or its result if it finished first).
    pub stopping: Vec<EvalJob>,
    /// The last finished sweep, for the scene in `report_scene`.
    pub report: Option<Arc<Report>>,
    /// Which scene `report` (or `error`) is of.
    pub report_scene: Option<SceneKey>,
    /// The plots of `report` ([`sweep_series`], the PNGs' panels).
    pub panels: Vec<Panel>,
    /// Why the last sweep failed.
    pub error: Option<String>,
    /// What happened to a job that was dropped (cancelled, or its scene closed).
    pub note: Option<String>,
}

impl EvalView {
    /// The view's state in `ctx`'s memory (created on first use): one per egui context.
    pub fn shared(ctx: &egui::Context) -> Arc<Mutex<EvalView>> {
        ctx.data_mut(|d| {
            d.get_temp_mut_or_default::<Arc<Mutex<EvalView>>>(egui::Id::unique(
                "ommscope_eval_view",
            ))
            .clone()
        })
    }

    /// The options a click would run with.
    pub fn options_for(&self, has_gpu: bool) -> Options {
        self.options.clone().unwrap_or_else(|| Options {
            tracer: if has_gpu { Backend::Gpu } else { Backend::Cpu },
            ..Options::quick()
        })
    }

    /// Cancels the running sweep, if any, with `why` as the note; its worker is watched in
    /// [`EvalView::stopping`] until it ends.
    pub fn cancel(&mut self, why: &str) {
        if let Some(job) = self.job.take() {
            job.cancel();
            self.note = Some(format!(
                "the sweep of {} was cancelled{why}",
                job.scene.name
            ));
            self.stopping.push(job);
        }
    }

    /// Starts a sweep of `scene` (cancelling a running one).
    pub fn start(&mut self, scene: &Scene, options: Options, repaint: egui::Context) {
        self.cancel("");
        self.error = None;
        self.note = None;
        self.job = Some(EvalJob::spawn(
            scene.clone(),
            SceneKey::of(scene),
            options,
            move || {
                repaint.request_repaint();
            },
        ));
    }

    /// Takes a finished sweep's result; drops a job, report or error of another scene.
    pub fn update(&mut self, scene: Option<&Scene>) {
        let key = scene.map(SceneKey::of);
        if let Some(job) = &self.job
            && Some(&job.scene) != key.as_ref()
        {
            self.cancel(": the scene changed");
        }
        // Cancelled workers that have ended: say how, unless a new sweep is running.
        let mut ended = Vec::new();
        self.stopping.retain_mut(|j| match j.poll() {
            None => true,
            Some(out) => {
                ended.push(match out {
                    Ok(_) => "its worker had finished; the report was dropped".to_owned(),
                    Err(e) => format!("its worker ended: {e}"),
                });
                false
            }
        });
        if self.job.is_none()
            && let Some(last) = ended.pop()
        {
            self.note = Some(match self.note.take() {
                Some(note) => format!("{note} ({last})"),
                None => last,
            });
        }
        if self.report_scene.is_some() && self.report_scene != key {
            self.report = None;
            self.panels.clear();
            self.error = None;
            self.report_scene = None;
        }
        let Some(job) = &mut self.job else { return };
        let Some(out) = job.poll() else { return };
        let scene = job.scene.clone();
        self.job = None;
        self.report_scene = Some(scene);
        match out {
            Ok(report) => {
                self.panels = sweep_series(&report);
                self.report = Some(Arc::new(report));
                self.error = None;
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// Draws the section's contents: button, progress, error, plots.
    pub fn ui(&mut self, ui: &mut egui::Ui, scene: Option<&Scene>, has_gpu: bool) {
        self.update(scene);
        let options = self.options_for(has_gpu);
        ui.horizontal_wrapped(|ui| {
            let run = ui
                .add_enabled(scene.is_some(), egui::Button::new(RUN_LABEL))
                .on_hover_text(format!(
                    "{} level choices, {}×{} frames, {:?} tracer, on a worker thread",
                    options.levels.len(),
                    options.size.0,
                    options.size.1,
                    options.tracer
                ))
                .on_disabled_hover_text("no scene is open");
            if run.clicked()
                && let Some(scene) = scene
            {
                self.start(scene, options.clone(), ui.ctx().clone());
            }
            if self.job.is_some() && ui.button("Cancel").clicked() {
                self.cancel("");
            }
        });
        if let Some(job) = &self.job {
            let text = match job.progress() {
                Some(p) => {
                    let fraction = p.done as f32 / p.total.max(1) as f32;
                    ui.add(
                        egui::ProgressBar::new(fraction)
                            .show_percentage()
                            .text(format!("{}/{}: {}", p.done, p.total, p.label)),
                    );
                    None
                }
                None => Some(format!(
                    "sweeping {} ({:?} tracer): starting",
                    job.scene.name, job.tracer
                )),
            };
            if let Some(text) = text {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(text);
                });
            }
            // Progress callbacks wake the UI; this is a backstop between them.
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(250));
        }
        if !self.stopping.is_empty() {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!(
                    "stopping {} cancelled sweep(s) at their next step",
                    self.stopping.len()
                ));
            });
            // The worker wakes the UI when it ends; this is a backstop.
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(250));
        }
        if let Some(note) = &self.note {
            ui.label(note.as_str());
        }
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, format!("sweep failed: {e}"));
        }
        if let Some(r) = &self.report {
            ui.label(format!(
                "{}: {} points, {} bakes, {} renders in {:.1} s on {}",
                r.scene,
                r.points.len(),
                r.bakes,
                r.renders,
                r.seconds,
                r.device
            ));
            if !r.unavailable.is_empty() {
                let names: Vec<String> =
                    r.unavailable.iter().map(|u| u.method.to_string()).collect();
                ui.label(format!("not measured here: {}", names.join(", ")));
            }
            let width = ((ui.available_width() - 16.0) / 2.0).max(200.0);
            egui::Grid::new("eval_plots").num_columns(2).show(ui, |ui| {
                for (k, panel) in self.panels.iter().enumerate() {
                    ui.vertical(|ui| {
                        ui.set_width(width);
                        draw_panel(ui, panel, width);
                    });
                    if k % 2 == 1 {
                        ui.end_row();
                    }
                }
            });
        }
    }
}

/// The Timings view's hook: a collapsing section at its bottom with the view in `ctx`'s
/// memory ([`EvalView::shared`]).
pub fn show(ui: &mut egui::Ui, ctx: &ViewerContext<'_>) {
    let has_gpu = ctx.render.shared_gpu.is_some() || ctx.render.adapter.is_some();
    let state = EvalView::shared(ui.ctx());
    egui::CollapsingHeader::new(SECTION_TITLE)
        .default_open(false)
        .show(ui, |ui| {
            let mut view = state.lock().unwrap_or_else(|e| e.into_inner());
            egui::ScrollArea::vertical()
                .id_salt("eval_view_scroll")
                .show(ui, |ui| view.ui(ui, ctx.scene, has_gpu));
        });
}

fn series_color(k: usize) -> egui::Color32 {
    egui::ecolor::Hsva::new((k as f32 * 0.618_034) % 1.0, 0.8, 0.75, 1.0).into()
}

fn tick(value: f64, log: bool) -> String {
    let v = if log { 10f64.powf(value) } else { value };
    let a = v.abs();
    if a == 0.0 {
        "0".to_owned()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    }
}

fn draw_panel(ui: &mut egui::Ui, panel: &Panel, width: f32) {
    ui.strong(panel.title.as_str());
    let (x_log, y_log) = (panel.x_log, panel.y_log);
    let map = |(x, y): (f64, f64)| -> Option<[f64; 2]> {
        let x = if x_log {
            (x > 0.0).then(|| x.log10())?
        } else {
            x
        };
        let y = if y_log {
            (y > 0.0).then(|| y.log10())?
        } else {
            y
        };
        (x.is_finite() && y.is_finite()).then_some([x, y])
    };
    Plot::new(("eval_plot", panel.title.as_str()))
        .legend(Legend::default().text_style(egui::TextStyle::Small))
        .width(width)
        .height(300.0)
        .x_axis_label(panel.x.as_str())
        .y_axis_label(panel.y.as_str())
        .x_axis_formatter(move |m, _| tick(m.value, x_log))
        .y_axis_formatter(move |m, _| tick(m.value, y_log))
        .allow_scroll(false)
        .show(ui, |plot| {
            for (k, s) in panel.series.iter().enumerate() {
                let pts: Vec<[f64; 2]> = s.points.iter().copied().filter_map(map).collect();
                if pts.is_empty() {
                    continue;
                }
                let color = series_color(k);
                if pts.len() > 1 {
                    plot.line(
                        Line::new(s.name.as_str(), PlotPoints::new(pts.clone()))
                            .color(color)
                            .width(2.0),
                    );
                }
                plot.points(
                    Points::new(s.name.as_str(), PlotPoints::new(pts))
                        .color(color)
                        .radius(3.0)
                        .filled(true),
                );
            }
        });
}
