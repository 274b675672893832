//! The render's timing log: one [`Sample`] per traced frame, kept for the last
//! [`TimingLog::window_seconds`], and per-series summaries ([`MethodStats`]) for the Timings
//! view. A series is a method on a traversal ([`Series`]: `raw4 · bvh`, `raw4 · rq`), so the
//! same method through our BVH and through the driver's (ray queries) are told apart; the CPU
//! reference tracer walks our BVH's twin, so its frames are `bvh` ones.
//!
//! A sample's time is the trace pass's GPU time from timestamp queries when the adapter has
//! them, else the frame's wall time (GPU: submit to idle with the readback; CPU: the whole
//! trace); [`Sample::source`] says which, and the view labels it. Cost: O(samples in the
//! window) per summary, a few thousand at most ([`MAX_SAMPLES`]).

use std::collections::VecDeque;

use crate::gpu::ray_query::Traversal;
use crate::trace::Method;
use crate::trace::flat::MethodMemory;
use crate::trace::layout::Counters;
use crate::tracer::Summary;

/// Samples kept at most, whatever the window.
pub const MAX_SAMPLES: usize = 4096;

/// What the log keys samples by: a method on a traversal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Series {
    /// The method traced.
    pub method: Method,
    /// Who walked the acceleration structure.
    pub traversal: Traversal,
}

impl Series {
    /// `method` on `traversal`.
    pub const fn new(method: Method, traversal: Traversal) -> Series {
        Series { method, traversal }
    }

    /// Every series, in the table's order: [`Method::ALL`], our BVH before the driver's.
    pub fn all() -> impl Iterator<Item = Series> {
        Method::ALL.into_iter().flat_map(|m| {
            [Traversal::Bvh, Traversal::Rq]
                .into_iter()
                .map(move |t| Series::new(m, t))
        })
    }

    /// How the table and the plot's legend name it: `raw4 · rq`.
    pub fn label(self) -> String {
        format!("{} · {}", self.method.name(), self.traversal.name())
    }
}

/// A method alone is its frames on our BVH.
impl From<Method> for Series {
    fn from(method: Method) -> Series {
        Series::new(method, Traversal::Bvh)
    }
}

/// Where a sample's time comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TimeSource {
    /// The trace pass, between two GPU timestamps.
    GpuTimestamps,
    /// Submit to idle on the GPU, including the image readback.
    GpuWall,
    /// The CPU reference tracer's whole frame.
    CpuWall,
}

impl TimeSource {
    /// How the view names it.
    pub const fn describe(self) -> &'static str {
        match self {
            TimeSource::GpuTimestamps => "GPU timestamp queries around the trace pass",
            TimeSource::GpuWall => {
                "wall time, submit to idle with the readback (the adapter has no TIMESTAMP_QUERY)"
            }
            TimeSource::CpuWall => "wall time of the CPU reference tracer",
        }
    }
}

/// One traced frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Seconds since the log started.
    pub at: f64,
    /// The method traced (the pipeline's).
    pub method: Method,
    /// Who walked the acceleration structure (the renderer's that ran; `Bvh` on the CPU).
    pub traversal: Traversal,
    /// The frame's time, milliseconds (see [`Sample::source`]).
    pub ms: f64,
    /// Where `ms` comes from.
    pub source: TimeSource,
    /// The frame's wall time, milliseconds.
    pub wall_ms: f64,
    /// The frame's counters.
    pub counters: Counters,
    /// Pixels traced.
    pub pixels: u32,
}

/// A series' figures (one method on one traversal) over the samples in the window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MethodStats {
    /// The method.
    pub method: Method,
    /// The traversal.
    pub traversal: Traversal,
    /// Frames in the window.
    pub frames: usize,
    /// Median frame time, ms (nearest rank, [`Summary`]).
    pub median_ms: f64,
    /// 95th-percentile frame time, ms.
    pub p95_ms: f64,
    /// Frames beyond [`crate::tracer::OUTLIER_FACTOR`] × the median (the plot marks them).
    pub outliers: usize,
    /// Mean frame time, ms.
    pub mean_ms: f64,
    /// Fastest frame, ms.
    pub min_ms: f64,
    /// Median wall time of the frames, ms (with the readback; equal to `median_ms` when
    /// the source is a wall time).
    pub median_wall_ms: f64,
    /// Where the times come from (of the newest sample).
    pub source: TimeSource,
    /// Mean rays per frame.
    pub rays: f64,
    /// Mean any-hit invocations per frame.
    pub any_hits: f64,
    /// Mean texture fallbacks per frame.
    pub fallbacks: f64,
    /// Mean texture (or bitmask) look-ups per frame.
    pub texture_tests: f64,
    /// What the method reads beyond the geometry, bytes (as last reported; the same on both
    /// traversals).
    pub memory: Option<MethodMemory>,
    /// The geometry, bytes.
    pub geometry_bytes: Option<u64>,
}

/// The log.
#[derive(Clone, Debug)]
pub struct TimingLog {
    /// Samples, oldest first.
    pub samples: VecDeque<Sample>,
    /// Seconds of samples kept (older ones are dropped when a sample arrives).
    pub window_seconds: f64,
    /// Per method, what it reads and the geometry, bytes.
    memory: Vec<(Method, MethodMemory, u64)>,
}

impl Default for TimingLog {
    fn default() -> TimingLog {
        TimingLog {
            samples: VecDeque::new(),
            window_seconds: 10.0,
            memory: Vec::new(),
        }
    }
}

impl TimingLog {
    /// Adds a sample and drops those older than the window (or past [`MAX_SAMPLES`]).
    pub fn record(&mut self, sample: Sample) {
        self.samples.push_back(sample);
        while self.samples.len() > MAX_SAMPLES
            || self
                .samples
                .front()
                .is_some_and(|s| sample.at - s.at > self.window_seconds)
        {
            self.samples.pop_front();
        }
    }

    /// Notes what `method` reads (bytes beyond the geometry) and the geometry's bytes.
    pub fn set_memory(&mut self, method: Method, memory: MethodMemory, geometry_bytes: u64) {
        match self.memory.iter_mut().find(|m| m.0 == method) {
            Some(slot) => *slot = (method, memory, geometry_bytes),
            None => self.memory.push((method, memory, geometry_bytes)),
        }
    }

    /// Forgets every sample (the memory figures stay).
    pub fn clear(&mut self) {
        self.samples.clear();
    }

    /// The time of the newest sample (the plots' "now"), seconds since the log started.
    pub fn newest(&self) -> Option<f64> {
        self.samples.back().map(|s| s.at)
    }

    /// The series with samples, in [`Series::all`] order.
    pub fn series(&self) -> Vec<Series> {
        Series::all()
            .filter(|k| self.samples.iter().any(|s| s.series() == *k))
            .collect()
    }

    /// A series' summary (a bare [`Method`] is its `bvh` series), `None` without samples.
    pub fn stats(&self, series: impl Into<Series>) -> Option<MethodStats> {
        let series = series.into();
        let method = series.method;
        let of: Vec<&Sample> = self
            .samples
            .iter()
            .filter(|s| s.series() == series)
            .collect();
        let newest = of.last()?;
        let n = of.len() as f64;
        let times: Vec<f64> = of.iter().map(|s| s.ms).collect();
        let walls: Vec<f64> = of.iter().map(|s| s.wall_ms).collect();
        let time = Summary::of(&times)?;
        let wall = Summary::of(&walls)?;
        let mean = |f: &dyn Fn(&Sample) -> f64| of.iter().map(|s| f(s)).sum::<f64>() / n;
        let memory = self.memory.iter().find(|m| m.0 == method);
        Some(MethodStats {
            method,
            traversal: series.traversal,
            frames: of.len(),
            median_ms: time.median_ms,
            p95_ms: time.p95_ms,
            outliers: time.outliers,
            median_wall_ms: wall.median_ms,
            mean_ms: time.mean_ms,
            min_ms: time.min_ms,
            source: newest.source,
            rays: mean(&|s| s.counters.rays as f64),
            any_hits: mean(&|s| s.counters.any_hits as f64),
            fallbacks: mean(&|s| s.counters.fallbacks as f64),
            texture_tests: mean(&|s| s.counters.texture_tests as f64),
            memory: memory.map(|m| m.1),
            geometry_bytes: memory.map(|m| m.2),
        })
    }

    /// Every series' summary, in [`Series::all`] order.
    pub fn all_stats(&self) -> Vec<MethodStats> {
        self.series()
            .into_iter()
            .filter_map(|m| self.stats(m))
            .collect()
    }
}

impl Sample {
    /// The series the sample belongs to.
    pub fn series(&self) -> Series {
        Series::new(self.method, self.traversal)
    }
}

impl MethodStats {
    /// The series summarised.
    pub fn series(&self) -> Series {
        Series::new(self.method, self.traversal)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(at: f64, method: Method, ms: f64, any_hits: u32) -> Sample {
        Sample {
            at,
            method,
            traversal: Traversal::Bvh,
            ms,
            source: TimeSource::CpuWall,
            wall_ms: ms,
            counters: Counters {
                rays: 100,
                any_hits,
                fallbacks: 0,
                texture_tests: 0,
                ..Counters::default()
            },
            pixels: 100,
        }
    }

    #[test]
    fn stats_are_per_method_medians_and_means() {
        let mut log = TimingLog::default();
        for (k, ms) in [3.0, 1.0, 2.0, 10.0].into_iter().enumerate() {
            log.record(sample(k as f64 * 0.1, Method::Texture, ms, 2 * k as u32));
        }
        log.record(sample(0.5, Method::RAW4, 7.0, 1));
        let t = log.stats(Method::Texture).unwrap();
        assert_eq!(t.frames, 4);
        // Nearest rank (tracer::Summary, the crate's one quantile code): sorted 1, 2, 3, 10,
        // rank round(3 · 0.5) = 2 is 3 ms, and p95 rank round(2.85) = 3 is 10 ms.
        assert_eq!(t.median_ms, 3.0);
        assert_eq!(t.p95_ms, 10.0);
        // 10 ms is beyond 3 × the 3 ms median.
        assert_eq!(t.outliers, 1);
        assert_eq!(t.mean_ms, 4.0);
        assert_eq!(t.min_ms, 1.0);
        assert_eq!(t.any_hits, 3.0);
        assert_eq!(
            log.series(),
            vec![Method::Texture.into(), Method::RAW4.into()]
        );
        assert!(log.stats(Method::Opaque).is_none());
    }

    #[test]
    fn the_same_method_on_two_traversals_is_two_series() {
        let mut log = TimingLog::default();
        for k in 0..4 {
            let mut s = sample(k as f64 * 0.1, Method::RAW4, 1.0 + k as f64, 0);
            if k % 2 == 1 {
                s.traversal = Traversal::Rq;
            }
            log.record(s);
        }
        let rq = Series::new(Method::RAW4, Traversal::Rq);
        assert_eq!(log.series(), vec![Method::RAW4.into(), rq]);
        // bvh: 1 and 3 ms; rq: 2 and 4 ms (nearest rank: round(0.5) = 1, the slower one).
        let b = log.stats(Method::RAW4).unwrap();
        let r = log.stats(rq).unwrap();
        assert_eq!(
            (b.frames, b.median_ms, b.traversal),
            (2, 3.0, Traversal::Bvh)
        );
        assert_eq!(
            (r.frames, r.median_ms, r.traversal),
            (2, 4.0, Traversal::Rq)
        );
        assert_eq!(r.series().label(), "raw4 · rq");
        assert_eq!(log.all_stats().len(), 2);
    }

    #[test]
    fn old_samples_leave_the_window() {
        let mut log = TimingLog {
            window_seconds: 1.0,
            ..TimingLog::default()
        };
        // Times exact in binary: the newest is 3.625 s, so 2.625..=3.625 s remain.
        for k in 0..30 {
            log.record(sample(k as f64 * 0.125, Method::Opaque, 1.0, 0));
        }
        assert_eq!(log.samples.len(), 9);
        assert_eq!(log.samples.front().map(|s| s.at), Some(2.625));
    }
}
