//! Loading and baking off the UI thread: one job at a time loads a scene (when asked to),
//! then bakes it with [`micromaps_for_prepared`] (or takes the maps the file carries), counting finished triangles in an atomic the UI reads
//! every frame, and sends the results back over a channel. The window never waits on it.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::thread::JoinHandle;

use crate::scene::Scene;
use crate::scene::bake::{Bake, BakeSettings, PreparedScene, micromaps_for_prepared};
use crate::scene::load;

/// Where a job's scene comes from.
#[derive(Clone, Debug)]
pub enum SceneSource {
    /// Already loaded: bake it again (new settings), reusing its preparation (the alpha
    /// textures' square grids are not built again).
    Loaded(Arc<Scene>, Arc<PreparedScene>),
    /// The built-in scene, or a path to a `.gltf` / `.glb`, as the CLI names scenes
    /// ([`load::open`]).
    Named(String),
    /// A file path (a dialog's or a dropped file's).
    Path(PathBuf),
    /// The bytes of a dropped file whose path is unknown (the web), with its name.
    Bytes {
        /// The file's contents.
        bytes: Arc<[u8]>,
        /// Its name, for messages and [`Scene::name`].
        name: String,
    },
}

/// What a job reports.
#[derive(Debug)]
pub enum JobEvent {
    /// The scene was loaded (sent before the bake starts), with the preparation its bakes
    /// share (keep it for the next bake: [`SceneSource::Loaded`]).
    Loaded(Arc<Scene>, Arc<PreparedScene>),
    /// The bake finished.
    Baked(Arc<Bake>),
    /// Loading failed; the message says why (the job ends).
    Failed(String),
}

/// A running load-and-bake.
#[derive(Debug)]
pub struct BakeJob {
    /// Triangles (distinct bake inputs) finished so far.
    done: Arc<AtomicUsize>,
    /// Their total, known once the bake starts (0 before).
    total: Arc<AtomicUsize>,
    /// Whether the scene is still loading.
    loading: Arc<AtomicBool>,
    events: Receiver<JobEvent>,
    thread: Option<JoinHandle<()>>,
    /// What it works on, for the progress line.
    pub label: String,
}

impl BakeJob {
    /// Starts a job on its own thread. `repaint` is called when there is news (an event, or
    /// every few finished triangles), so the UI can wake up; it must be cheap.
    pub fn spawn(
        source: SceneSource,
        settings: BakeSettings,
        limits: load::LoadLimits,
        repaint: impl Fn() + Send + Sync + 'static,
    ) -> BakeJob {
        let done = Arc::new(AtomicUsize::new(0));
        let total = Arc::new(AtomicUsize::new(0));
        let loading = Arc::new(AtomicBool::new(true));
        let (send, events) = channel();
        let label = match &source {
            SceneSource::Loaded(scene, _) => scene.name.clone(),
            SceneSource::Named(name) => name.clone(),
            SceneSource::Path(path) => path.display().to_string(),
            SceneSource::Bytes { name, .. } => name.clone(),
        };
        let thread = {
            let (done, total, loading) = (done.clone(), total.clone(), loading.clone());
            std::thread::Builder::new()
                .name("ommscope-bake".to_owned())
                .spawn(move || {
                    let mut kept = None;
                    let scene = match source {
                        SceneSource::Loaded(scene, prepared) => {
                            kept = Some(prepared);
                            Ok(scene)
                        }
                        SceneSource::Named(name) => load::open_with(&name, &limits).map(Arc::new),
                        SceneSource::Path(path) => {
                            load::load_path_with(&path, &limits).map(Arc::new)
                        }
                        SceneSource::Bytes { bytes, name } => {
                            load::load_slice_with(&bytes, None, &name, &limits).map(Arc::new)
                        }
                    };
                    loading.store(false, Ordering::Relaxed);
                    let scene = match scene {
                        Ok(scene) => scene,
                        Err(e) => {
                            let _ = send.send(JobEvent::Failed(format!("{e:#}")));
                            repaint();
                            return;
                        }
                    };
                    let prepared = kept.unwrap_or_else(|| Arc::new(PreparedScene::new(&scene)));
                    let _ = send.send(JobEvent::Loaded(scene.clone(), prepared.clone()));
                    repaint();
                    let bake = micromaps_for_prepared(&scene, &prepared, &settings, &|n, t| {
                        done.store(n, Ordering::Relaxed);
                        total.store(t, Ordering::Relaxed);
                        if n % 16 == 0 || n == t {
                            repaint();
                        }
                    });
                    let bake = match bake {
                        Ok(bake) => bake,
                        Err(e) => {
                            let _ = send.send(JobEvent::Failed(format!("{e:#}")));
                            repaint();
                            return;
                        }
                    };
                    let _ = send.send(JobEvent::Baked(Arc::new(bake)));
                    repaint();
                })
        };
        let (thread, events) = match thread {
            Ok(thread) => (Some(thread), events),
            Err(e) => {
                // No thread: report it as the job's one event.
                let (send, events) = channel();
                let _ = send.send(JobEvent::Failed(format!(
                    "could not start the bake thread: {e}"
                )));
                (None, events)
            }
        };
        BakeJob {
            done,
            total,
            loading,
            events,
            thread,
            label,
        }
    }

    /// `(done, total)` triangles of the bake; total is 0 while loading.
    pub fn progress(&self) -> (usize, usize) {
        (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        )
    }

    /// Whether the scene is still being loaded.
    pub fn is_loading(&self) -> bool {
        self.loading.load(Ordering::Relaxed)
    }

    /// The events that arrived since the last call, and whether the job has ended (its thread
    /// is gone and every event was taken).
    pub fn poll(&mut self) -> (Vec<JobEvent>, bool) {
        let mut out = Vec::new();
        loop {
            match self.events.try_recv() {
                Ok(event) => out.push(event),
                Err(TryRecvError::Empty) => return (out, false),
                Err(TryRecvError::Disconnected) => {
                    if let Some(thread) = self.thread.take()
                        && thread.join().is_err()
                    {
                        out.push(JobEvent::Failed(
                            "the bake thread panicked (see the log)".to_owned(),
                        ));
                    }
                    return (out, true);
                }
            }
        }
    }

    /// Blocks until the job has ended and returns all its events (tests, `--screenshot`).
    pub fn wait(&mut self) -> Vec<JobEvent> {
        let mut out = Vec::new();
        while let Ok(event) = self.events.recv() {
            out.push(event);
        }
        if let Some(thread) = self.thread.take()
            && thread.join().is_err()
        {
            out.push(JobEvent::Failed(
                "the bake thread panicked (see the log)".to_owned(),
            ));
        }
        out
    }
}
