//! `ommscope eval`: what accuracy costs in time. One sweep over subdivision level, format,
//! bake mode, layout and method that records, per point, memory, bake time, look-up time,
//! any-hit invocations and fallbacks per frame, frame time and accuracy; and a scaling run
//! over generated forests ([`scale`]).
//!
//! ## Each quantity is measured once, then joined
//!
//! A point is `(level, format, mode, layout, method)`, but no quantity depends on all five:
//!
//! | quantity | depends on | measured |
//! | --- | --- | --- |
//! | `bake_ms` | level, format, mode | once per bake |
//! | `memory_bytes` | bake, layout (+ the method's fallback texels) | once per (bake, layout) |
//! | `lookup_ns` | bake, layout | once per (bake, layout): a time-boxed loop over fixed random points on baked triangles |
//! | `microtri_error`, made unknown, forced | bake, states (lossless layouts share the bake's) | once per (bake, state set) |
//! | `frame_ms`, any-hits, fallbacks, `pixel_error` | states, method (not the layout that stores them: a method reads its own encoding) | once per (bake, state set, micromap method) |
//! | the same, `opaque` / `texture` / `bitmask` | method only | once per method: these rows have no level, format, mode or layout |
//!
//! So a bake at one level with 4-state maps is rendered once per micromap method for its
//! lossless state set and once per lossy budget, never per lossless layout. Rows then join:
//! `memory_bytes` of a micromap point = the layout's bytes of the unique maps (each rounded to
//! a byte) + 4 bytes per masked triangle for its index + the `MASK` materials' f32 alpha
//! texels when the method falls back to them (`raw4`, `tree4`); `method_bytes` is what the
//! GPU method itself reads (`TraceScene::memory`).
//!
//! Truth is the exact 4-state bake at the same level choice (`accuracy`); pixel error is
//! the fraction of pixels that differ from the `texture` method's image at the same camera
//! (the default framing). The exact 4-state points are exact by construction: the sweep's
//! tests check that their pixel and micro-triangle errors are zero.
//!
//! Cost: one BVH build for the scene ([`crate::trace::TraceGeometry`], shared by every
//! flattening; [`Report::bvh_builds`] counts it), one pipeline compile per method (~0.2–1.5 s
//! on lavapipe; [`crate::tracer::Device`] keeps them), then renders = plain methods + levels ×
//! Σ over (format, mode) of state sets × the format's micromap methods, each an upload plus
//! `warmup + frames` frames ([`crate::tracer::Tracer::measure`]). With `raw`, `tree` and `tree-lo` per format: the full sweep
//! (12 level choices, 2 budgets) makes 48 bakes and 3 + 12 · 48 = 579 renders; `--quick`
//! (5 level choices, 1 budget, 200×150) 20 bakes and 153 renders, under 3 minutes for the
//! built-in scene on the 2-core machine's lavapipe.
//!
//! ## Stopping
//!
//! [`run_with_stop`] takes an `&AtomicBool`; the sweep reads it (one relaxed load) before it
//! starts, after each progress step and between the layouts of a bake, and returns
//! [`EvalError::Cancelled`] with the steps done. What it does not interrupt is one unit of
//! work: a bake (`scene::bake::bake_scene` has no stop hook; level 12 of a large scene is the
//! longest), one (bake, layout) look-up loop (time-boxed by `lookup_budget_ms`), one render's
//! `warmup + frames` frames. [`run`] is `run_with_stop` with a flag nobody sets.

mod accuracy;
pub mod layout_merge;
pub mod layout_scale;
mod layouts;
pub mod plots;
mod records;
pub mod scale;
mod sweep;

pub use accuracy::{Accuracy, compare, pixel_error};
pub use layouts::EvalLayout;
pub use records::{CSV_COLUMNS, Point, Report, Unavailable, csv, write_outputs};
pub use sweep::{run, run_with_stop};

use crate::micromap::bake::{LevelChoice, Mode};
use crate::micromap::index::Level;
use crate::micromap::state::Format;
use crate::micromap::succinct::{Layout, LossyMode};

/// Why an evaluation failed.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The GPU (no adapter, or a wgpu error).
    #[error(transparent)]
    Gpu(#[from] crate::gpu::GpuError),
    /// Tracing frames.
    #[error(transparent)]
    Tracer(#[from] crate::tracer::TracerError),
    /// Flattening or framing the scene.
    #[error(transparent)]
    Trace(#[from] crate::trace::TraceError),
    /// Encoding a map.
    #[error(transparent)]
    Succinct(#[from] crate::micromap::succinct::SuccinctError),
    /// Loading a generated scene.
    #[error(transparent)]
    Scene(#[from] crate::scene::load::SceneError),
    /// A bake refused by its work estimate.
    #[error(transparent)]
    Bake(#[from] crate::scene::bake::BakeError),
    /// A size-only bake stopped (`crate::scene::size_bake`).
    #[error(transparent)]
    SizeBake(#[from] crate::scene::size_bake::SizeBakeError),
    /// Two bakes that should line up do not (a bug, reported instead of a panic).
    #[error("bakes do not line up: {0}")]
    Mismatch(String),
    /// Bad options.
    #[error("bad evaluation options: {0}")]
    Options(String),
    /// A stored report that cannot be read, or merged with the others (`layout_merge`).
    #[error("report {}: {why}", path.display())]
    Report {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong.
        why: String,
    },
    /// Writing the outputs (each file atomically: `crate::output`).
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// Drawing a plot.
    #[error("plot {0}")]
    Plot(String),
    /// The stop signal of [`run_with_stop`] was set; the sweep ended at its next step.
    #[error("cancelled after {done} of {total} steps")]
    Cancelled {
        /// Steps done (reported to the progress callback) before it stopped.
        done: usize,
        /// Steps of the whole sweep.
        total: usize,
    },
}

/// One step of the sweep done, for a progress bar.
#[derive(Clone, Debug)]
pub struct Progress {
    /// Steps done.
    pub done: usize,
    /// Steps in all (fixed before the first step).
    pub total: usize,
    /// What was just done.
    pub label: String,
}

/// What to sweep. [`Options::full`] and [`Options::quick`] are the command's two sweeps.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Options {
    /// Level choices (`Auto` is the baker's default, 2×2 texels per micro-triangle).
    pub levels: Vec<LevelChoice>,
    /// Formats.
    pub formats: Vec<Format>,
    /// Bake modes.
    pub modes: Vec<Mode>,
    /// Lossless succinct layouts (raw is always measured).
    pub layouts: Vec<Layout>,
    /// Lossy budgets, each a fraction of a map's micro-triangles that its collapse may change;
    /// each budget gives an `unknown:` (4-state only) and a `majority:` layout.
    pub budgets: Vec<f64>,
    /// Image size of the frames.
    pub size: (u32, u32),
    /// Timed frames per render (the median is reported).
    pub frames: usize,
    /// Untimed frames first.
    pub warmup: usize,
    /// Look-up queries per (bake, layout), at most.
    pub lookups: usize,
    /// Time box of one (bake, layout) look-up loop, milliseconds.
    pub lookup_budget_ms: f64,
    /// Seed of the look-up points.
    pub seed: u64,
    /// GPU or CPU reference tracer.
    pub tracer: crate::tracer::Backend,
}

impl Options {
    /// Level choices: `auto` and `2..=12`.
    pub fn all_levels() -> Vec<LevelChoice> {
        std::iter::once(LevelChoice::default())
            .chain((2..=12).filter_map(|l| Level::new(l).ok().map(LevelChoice::Fixed)))
            .collect()
    }

    /// The whole sweep: auto and levels 2..=12, both formats and modes, every layout, budgets
    /// 1 % and 5 %, 320×240, 5 timed frames.
    pub fn full() -> Options {
        Options {
            levels: Options::all_levels(),
            formats: vec![Format::TwoState, Format::FourState],
            modes: vec![Mode::Exact, Mode::Sampled],
            layouts: Layout::LOSSLESS.to_vec(),
            budgets: vec![0.01, 0.05],
            size: (320, 240),
            frames: 5,
            warmup: 1,
            lookups: 1 << 16,
            lookup_budget_ms: 30.0,
            seed: 1,
            tracer: crate::tracer::Backend::Gpu,
        }
    }

    /// The reduced sweep of `--quick`: auto and levels 3, 5, 7, 9, one budget (5 %), 200×150,
    /// 3 timed frames.
    pub fn quick() -> Options {
        Options {
            levels: std::iter::once(LevelChoice::default())
                .chain(
                    [3, 5, 7, 9]
                        .into_iter()
                        .filter_map(|l| Level::new(l).ok().map(LevelChoice::Fixed)),
                )
                .collect(),
            budgets: vec![0.05],
            size: (200, 150),
            frames: 3,
            lookups: 1 << 14,
            lookup_budget_ms: 10.0,
            ..Options::full()
        }
    }

    /// The layouts of a bake in `format`: raw, the lossless ones, then per budget
    /// unknown-collapse (4-state only) and majority.
    pub fn eval_layouts(&self, format: Format) -> Vec<EvalLayout> {
        let mut out = vec![EvalLayout::Raw];
        out.extend(self.layouts.iter().map(|&l| EvalLayout::Tree(l)));
        for &budget in &self.budgets {
            for mode in [LossyMode::UnknownCollapse, LossyMode::Majority] {
                let l = EvalLayout::Lossy { mode, budget };
                if l.fits(format) {
                    out.push(l);
                }
            }
        }
        out
    }

    /// Checks the options: at least one of each axis, budgets in `[0, 1]`, a valid size.
    pub fn check(&self) -> Result<(), EvalError> {
        if self.levels.is_empty() || self.formats.is_empty() || self.modes.is_empty() {
            return Err(EvalError::Options(
                "at least one level, format and mode".to_owned(),
            ));
        }
        if let Some(b) = self.budgets.iter().find(|b| !(0.0..=1.0).contains(*b)) {
            return Err(EvalError::Options(format!(
                "lossy budget {b} is not a fraction in [0, 1]"
            )));
        }
        if self.frames == 0 {
            return Err(EvalError::Options("at least one timed frame".to_owned()));
        }
        crate::trace::check_size(self.size.0, self.size.1)?;
        Ok(())
    }
}

/// The CSV name of a level choice: `auto` or the level.
pub fn level_label(level: &LevelChoice) -> String {
    match level {
        LevelChoice::Fixed(l) => l.get().to_string(),
        LevelChoice::Auto { .. } => "auto".to_owned(),
    }
}

/// `2` or `4`.
pub fn format_states(format: Format) -> u32 {
    format.bits_per_state() * 2
}
