//! `ommscope --screenshot FILE.png`: once the job is done and the views have drawn its result
//! for a few frames, ask eframe for the window's pixels (`ViewportCommand::Screenshot` through
//! [`egui::Context::request_screenshot`]), save them as PNG and close the window.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Frames drawn after the job ended before the picture is taken: layout settles in two, and
/// the rest fill the frame timer's window with steady frames so the status bar shows them.
pub const SETTLE_FRAMES: u32 = 40;

/// Give up after this long without a finished bake.
pub const TIMEOUT: Duration = Duration::from_secs(300);

/// What became of the screenshot, shared with the callback that saves it.
#[derive(Clone, Debug, Default)]
pub struct Outcome(Arc<Mutex<Option<Result<(), String>>>>);

impl Outcome {
    fn set(&self, result: Result<(), String>) {
        if let Ok(mut slot) = self.0.lock() {
            *slot = Some(result);
        }
    }

    fn is_done(&self) -> bool {
        self.0.lock().map(|s| s.is_some()).unwrap_or(true)
    }

    /// The result once the window has closed: an error if nothing was saved.
    pub fn result(&self) -> anyhow::Result<()> {
        match self.0.lock().ok().and_then(|s| s.clone()) {
            Some(Ok(())) => Ok(()),
            Some(Err(e)) => Err(anyhow::anyhow!(e)),
            None => Err(anyhow::anyhow!(
                "the window closed before the screenshot was taken"
            )),
        }
    }
}

/// A pending screenshot.
#[derive(Debug)]
pub struct Screenshot {
    /// Where the PNG goes.
    pub path: PathBuf,
    /// Shared with whoever waits for it (the `run` function).
    pub outcome: Outcome,
    idle_frames: u32,
    requested: bool,
    started: Instant,
}

impl Screenshot {
    /// A screenshot to save at `path`.
    pub fn new(path: PathBuf) -> Screenshot {
        Screenshot {
            path,
            outcome: Outcome::default(),
            idle_frames: 0,
            requested: false,
            started: Instant::now(),
        }
    }

    /// Whether the picture has been asked for.
    pub fn requested(&self) -> bool {
        self.requested
    }

    /// Called at the end of every frame; `idle` when no job runs.
    pub fn frame(&mut self, ctx: &egui::Context, idle: bool, errors: &[String]) {
        if self.outcome.is_done() {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        ctx.request_repaint();
        if self.started.elapsed() > TIMEOUT {
            self.outcome.set(Err(format!(
                "no finished bake after {} s",
                TIMEOUT.as_secs()
            )));
            return;
        }
        if !idle {
            self.idle_frames = 0;
            return;
        }
        self.idle_frames += 1;
        if self.idle_frames < SETTLE_FRAMES || self.requested {
            return;
        }
        self.requested = true;
        for e in errors {
            eprintln!("error shown in the window: {e}");
        }
        let path = self.path.clone();
        let outcome = self.outcome.clone();
        let wake = ctx.clone();
        ctx.request_screenshot(move |image| {
            outcome.set(save_png(&path, &image));
            wake.request_repaint();
        });
    }
}

/// Saves an egui image as an 8-bit RGBA PNG (or RGB JPEG, by the extension), atomically
/// (`crate::output`): a failure leaves a previous file at `path` as it was.
pub fn save_png(path: &std::path::Path, image: &egui::ColorImage) -> Result<(), String> {
    let [w, h] = image.size;
    let bytes: Vec<u8> = image
        .pixels
        .iter()
        .flat_map(|c| c.to_srgba_unmultiplied())
        .collect();
    let rgba = image::RgbaImage::from_raw(w as u32, h as u32, bytes).ok_or_else(|| {
        format!(
            "cannot save {}: the image has the wrong size",
            path.display()
        )
    })?;
    crate::output::write_image(path, &image::DynamicImage::ImageRgba8(rgba))
        .map_err(|e| e.to_string())
}
