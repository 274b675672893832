//! What a measurement asks for ([`FramePlan`]) and what it gives ([`FrameStats`]), with the
//! crate's one quantile code ([`Summary`]).
//!
//! Quantiles are nearest-rank on the sorted series: `q(p) = sorted[round((n - 1) · p)]`, so
//! every reported figure is a frame that happened (no interpolation between frames). An
//! outlier is a frame beyond [`OUTLIER_FACTOR`] times the median.

use crate::gpu::trace::View;
use crate::trace::layout::Counters;
use crate::trace::{Camera, TraceScene};

/// A frame slower than this many medians is an outlier.
pub const OUTLIER_FACTOR: f64 = 3.0;

/// Where frame times come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Clock {
    /// The trace pass's GPU time, from timestamp queries around the pass.
    GpuTimestamps,
    /// Wall time: GPU, submit to the readback being done; CPU, the whole trace.
    Wall,
}

impl Clock {
    /// How tables and the app label it.
    pub const fn label(self) -> &'static str {
        match self {
            Clock::GpuTimestamps => "GPU timestamps",
            Clock::Wall => "wall clock",
        }
    }
}

/// The cameras of a measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CameraPath {
    /// Every frame at one camera.
    Fixed(Camera),
    /// A quarter orbit about the scene's centre at the default framing distance and height
    /// (`ommscope bench`'s path): frame `k` of `n` at angle `π/2 · k / n`.
    QuarterOrbit,
}

impl CameraPath {
    /// The camera of frame `k` of `n` over `scene`.
    pub fn camera(&self, scene: &TraceScene, k: usize, n: usize) -> Camera {
        match *self {
            CameraPath::Fixed(c) => c,
            CameraPath::QuarterOrbit => {
                let base = scene.default_camera();
                let offset = base.eye - base.target;
                let angle = std::f32::consts::FRAC_PI_2 * k as f32 / n.max(1) as f32;
                let (s, c) = angle.sin_cos();
                let eye = glam::Vec3::new(
                    offset.x * c - offset.z * s,
                    offset.y,
                    offset.x * s + offset.z * c,
                );
                Camera {
                    eye: base.target + eye,
                    ..base
                }
            }
        }
    }
}

/// What [`super::Tracer::measure`] runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FramePlan {
    /// Untimed frames first (they walk the start of the same path).
    pub warmup: usize,
    /// Timed frames, at least 1.
    pub frames: usize,
    /// Their cameras.
    pub path: CameraPath,
    /// What the frames show.
    pub view: View,
    /// Keep the first timed frame's pixels ([`FrameStats::first_image`]).
    pub keep_first_image: bool,
}

impl FramePlan {
    /// `frames` timed frames after `warmup` at one camera, the shaded view, the first image kept.
    pub fn fixed(camera: Camera, warmup: usize, frames: usize) -> FramePlan {
        FramePlan {
            warmup,
            frames,
            path: CameraPath::Fixed(camera),
            view: View::Shaded,
            keep_first_image: true,
        }
    }
}

/// A series' order statistics, ms.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Frames summarised.
    pub frames: usize,
    /// Fastest.
    pub min_ms: f64,
    /// Median (nearest rank).
    pub median_ms: f64,
    /// 95th percentile (nearest rank).
    pub p95_ms: f64,
    /// Slowest.
    pub max_ms: f64,
    /// Interquartile range, p75 − p25.
    pub iqr_ms: f64,
    /// Mean.
    pub mean_ms: f64,
    /// Frames beyond [`OUTLIER_FACTOR`] × the median.
    pub outliers: usize,
}

impl Summary {
    /// The summary of `series_ms` (any order); `None` when it is empty or holds a NaN.
    pub fn of(series_ms: &[f64]) -> Option<Summary> {
        if series_ms.is_empty() || series_ms.iter().any(|x| x.is_nan()) {
            return None;
        }
        let mut sorted = series_ms.to_vec();
        sorted.sort_by(f64::total_cmp);
        let q = |p: f64| sorted[((sorted.len() - 1) as f64 * p).round() as usize];
        let median = q(0.5);
        Some(Summary {
            frames: sorted.len(),
            min_ms: sorted[0],
            median_ms: median,
            p95_ms: q(0.95),
            max_ms: sorted[sorted.len() - 1],
            iqr_ms: q(0.75) - q(0.25),
            mean_ms: sorted.iter().sum::<f64>() / sorted.len() as f64,
            outliers: sorted
                .iter()
                .filter(|&&x| x > OUTLIER_FACTOR * median)
                .count(),
        })
    }

    /// Whether frame time `ms` is an outlier against this summary's median.
    pub fn is_outlier(&self, ms: f64) -> bool {
        ms > OUTLIER_FACTOR * self.median_ms
    }
}

/// Counters averaged over frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct MeanCounters {
    /// Rays per frame.
    pub rays: f64,
    /// Any-hit invocations per frame.
    pub any_hits: f64,
    /// Texture fallbacks after an unknown state, per frame.
    pub fallbacks: f64,
    /// Texture (or bitmask) look-ups per frame.
    pub texture_tests: f64,
    /// Layered surfaces composited by primary rays, per frame.
    pub layers: f64,
    /// Any-hits on layered surfaces per frame.
    pub layer_any_hits: f64,
    /// Of those on BLEND surfaces, the ones a coverage map decided, per frame.
    pub layer_known: f64,
}

impl MeanCounters {
    /// The mean of `counters` (zeros when empty).
    pub fn of(counters: &[Counters]) -> MeanCounters {
        let n = counters.len().max(1) as f64;
        let sum = |f: fn(&Counters) -> u32| counters.iter().map(|c| f(c) as f64).sum::<f64>() / n;
        MeanCounters {
            rays: sum(|c| c.rays),
            any_hits: sum(|c| c.any_hits),
            fallbacks: sum(|c| c.fallbacks),
            texture_tests: sum(|c| c.texture_tests),
            layers: sum(|c| c.layers),
            layer_any_hits: sum(|c| c.layer_any_hits),
            layer_known: sum(|c| c.layer_known),
        }
    }
}

/// What a measurement gave.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FrameStats {
    /// The clock the times come from.
    pub clock: Clock,
    /// Untimed frames before the series.
    pub warmup: usize,
    /// Order statistics of the series.
    #[serde(flatten)]
    pub summary: Summary,
    /// Every timed frame's time, ms, in frame order.
    pub series_ms: Vec<f64>,
    /// Counters, mean per timed frame.
    pub counters: MeanCounters,
    /// The first timed frame's pixels, when the plan kept them (not serialised).
    #[serde(skip)]
    pub first_image: Option<Vec<u32>>,
}

impl FrameStats {
    /// Summarises a measured series (`series_ms` non-empty).
    pub fn new(
        clock: Clock,
        warmup: usize,
        series_ms: Vec<f64>,
        counters: &[Counters],
        first_image: Option<Vec<u32>>,
    ) -> FrameStats {
        let summary = Summary::of(&series_ms).unwrap_or(Summary {
            frames: series_ms.len(),
            min_ms: f64::NAN,
            median_ms: f64::NAN,
            p95_ms: f64::NAN,
            max_ms: f64::NAN,
            iqr_ms: f64::NAN,
            mean_ms: f64::NAN,
            outliers: 0,
        });
        FrameStats {
            clock,
            warmup,
            summary,
            series_ms,
            counters: MeanCounters::of(counters),
            first_image,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The naive oracle: sort, index by nearest rank.
    fn nearest_rank(xs: &[f64], p: f64) -> f64 {
        let mut s = xs.to_vec();
        s.sort_by(|a, b| a.partial_cmp(b).unwrap());
        s[((s.len() - 1) as f64 * p).round() as usize]
    }

    #[test]
    fn summary_matches_nearest_rank_and_counts_outliers() {
        // Sorted: 1, 2, 2.5, 3, 3.2, 3.5, 8, 12, 40, 100.
        let series = [12.0, 1.0, 8.0, 2.0, 3.0, 100.0, 3.5, 2.5, 40.0, 3.2];
        let s = Summary::of(&series).unwrap();
        assert_eq!(s.frames, 10);
        assert_eq!(s.min_ms, 1.0);
        assert_eq!(s.max_ms, 100.0);
        assert_eq!(s.median_ms, nearest_rank(&series, 0.5));
        assert_eq!(s.p95_ms, nearest_rank(&series, 0.95));
        assert_eq!(
            s.iqr_ms,
            nearest_rank(&series, 0.75) - nearest_rank(&series, 0.25)
        );
        // Median 3.5 (rank round(4.5) = 5 of the sorted ten): 12, 40 and 100 are beyond
        // 3 × 3.5 = 10.5, and 8 is not.
        assert_eq!(s.median_ms, 3.5);
        assert_eq!(s.outliers, 3);
        assert!(s.is_outlier(12.0) && !s.is_outlier(10.0) && !s.is_outlier(8.0));
        assert!(Summary::of(&[]).is_none());
        assert!(Summary::of(&[1.0, f64::NAN]).is_none());
    }
}
