//! The app's own frame time: the wall time between the starts of consecutive frames and the
//! CPU time the app's `ui` took, averaged over the last [`WINDOW`] frames, for the status bar.
//!
//! egui repaints only on input or when asked, so the interval is the frame time only while
//! something animates (a bake in progress, a drag); the `ui` time is what one frame costs.

use std::collections::VecDeque;
use std::time::Instant;

/// Frames averaged.
pub const WINDOW: usize = 60;

/// Rolling frame timings.
#[derive(Debug, Default)]
pub struct FrameTimer {
    begin: Option<Instant>,
    /// Seconds between frame starts, newest last.
    intervals: VecDeque<f32>,
    /// Seconds spent in the app's `ui`, newest last.
    ui_times: VecDeque<f32>,
    /// Frames counted since the start.
    pub frames: u64,
    /// Show a fixed text instead of the numbers (snapshot tests, whose images must not change
    /// from run to run).
    pub hide_numbers: bool,
}

impl FrameTimer {
    /// Marks the start of a frame.
    pub fn begin_frame(&mut self) {
        let now = Instant::now();
        if let Some(prev) = self.begin {
            push(&mut self.intervals, (now - prev).as_secs_f32());
        }
        self.begin = Some(now);
        self.frames += 1;
    }

    /// Marks the end of the app's `ui` for this frame.
    pub fn end_frame(&mut self) {
        if let Some(begin) = self.begin {
            push(&mut self.ui_times, begin.elapsed().as_secs_f32());
        }
    }

    /// Mean interval between frame starts over the window, seconds.
    pub fn mean_interval(&self) -> Option<f32> {
        mean(&self.intervals)
    }

    /// Mean `ui` time over the window, seconds.
    pub fn mean_ui_time(&self) -> Option<f32> {
        mean(&self.ui_times)
    }

    /// The status bar's text. The interval between frames (and its fps) only while
    /// `rendering` (the live render is producing frames): in egui's reactive mode an idle
    /// window repaints only on input, and a rate over those repaints is noise.
    pub fn status(&self, rendering: bool) -> String {
        if self.hide_numbers || rendering {
            return self.text();
        }
        match self.mean_ui_time() {
            Some(s) => format!("frame: ui {:.2} ms (idle: repaints on input)", s * 1e3),
            None => "frame: idle".to_owned(),
        }
    }

    /// The full text: the `ui` time and the interval between frames with its fps.
    pub fn text(&self) -> String {
        if self.hide_numbers {
            return "frame time: (hidden)".to_owned();
        }
        let interval = match self.mean_interval() {
            Some(s) if s > 0.0 => format!("{:.1} ms between frames ({:.0} fps)", s * 1e3, 1.0 / s),
            _ => "-".to_owned(),
        };
        let ui = match self.mean_ui_time() {
            Some(s) => format!("{:.2} ms", s * 1e3),
            None => "-".to_owned(),
        };
        format!("frame: ui {ui}, {interval}")
    }

    /// Draws the status bar's frame-time label ([`FrameTimer::status`]).
    pub fn ui(&self, ui: &mut egui::Ui, rendering: bool) {
        ui.label(self.status(rendering)).on_hover_text(format!(
            "mean of the last {WINDOW} frames: CPU time of the app's ui function, and the wall \
             time between frame starts (egui repaints on input, so that is the frame time only \
             while something animates)"
        ));
    }
}

fn push(q: &mut VecDeque<f32>, x: f32) {
    if q.len() == WINDOW {
        q.pop_front();
    }
    q.push_back(x);
}

fn mean(q: &VecDeque<f32>) -> Option<f32> {
    (!q.is_empty()).then(|| q.iter().sum::<f32>() / q.len() as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame rate only while the live render renders: an idle window repaints on input, and
    /// a rate over those repaints is noise.
    #[test]
    fn the_frame_rate_shows_only_while_rendering() {
        let mut t = FrameTimer::default();
        for _ in 0..3 {
            t.begin_frame();
            t.end_frame();
        }
        assert!(t.status(true).contains("fps"), "{}", t.status(true));
        let idle = t.status(false);
        assert!(!idle.contains("fps") && idle.contains("idle"), "{idle}");
        t.hide_numbers = true;
        assert_eq!(t.status(false), "frame time: (hidden)");
    }
}
