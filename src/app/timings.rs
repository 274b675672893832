//! The render's timing log: one [`Sample`] per traced frame, kept for the last
//! [`TimingLog::window_seconds`], and per-method summaries ([`MethodStats`]) for the Timings
//! view.
//!
//! A sample's time is the trace pass's GPU time from timestamp queries when the adapter has
//! them, else the frame's wall time (GPU: submit to idle with the readback; CPU: the whole
//! trace); [`Sample::source`] says which, and the view labels it. Cost: O(samples in the
//! window) per summary, a few thousand at most ([`MAX_SAMPLES`]).

use std::collections::VecDeque;

use crate::trace::Method;
use crate::trace::flat::MethodMemory;
use crate::trace::layout::Counters;

/// Samples kept at most, whatever the window.
pub const MAX_SAMPLES: usize = 4096;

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

/// A method's figures over the samples in the window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MethodStats {
    /// The method.
    pub method: Method,
    /// Frames in the window.
    pub frames: usize,
    /// Median frame time, ms.
    pub median_ms: f64,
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
    /// What the method reads beyond the geometry, bytes (as last reported).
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

    /// The methods with samples, in [`Method::ALL`] order.
    pub fn methods(&self) -> Vec<Method> {
        Method::ALL
            .into_iter()
            .filter(|m| self.samples.iter().any(|s| s.method == *m))
            .collect()
    }

    /// `method`'s summary, `None` without samples.
    pub fn stats(&self, method: Method) -> Option<MethodStats> {
        let of: Vec<&Sample> = self.samples.iter().filter(|s| s.method == method).collect();
        let newest = of.last()?;
        let n = of.len() as f64;
        let mut times: Vec<f64> = of.iter().map(|s| s.ms).collect();
        times.sort_by(f64::total_cmp);
        let mut walls: Vec<f64> = of.iter().map(|s| s.wall_ms).collect();
        walls.sort_by(f64::total_cmp);
        let mean = |f: &dyn Fn(&Sample) -> f64| of.iter().map(|s| f(s)).sum::<f64>() / n;
        let memory = self.memory.iter().find(|m| m.0 == method);
        Some(MethodStats {
            method,
            frames: of.len(),
            median_ms: median(&times),
            median_wall_ms: median(&walls),
            mean_ms: mean(&|s| s.ms),
            min_ms: times[0],
            source: newest.source,
            rays: mean(&|s| s.counters.rays as f64),
            any_hits: mean(&|s| s.counters.any_hits as f64),
            fallbacks: mean(&|s| s.counters.fallbacks as f64),
            texture_tests: mean(&|s| s.counters.texture_tests as f64),
            memory: memory.map(|m| m.1),
            geometry_bytes: memory.map(|m| m.2),
        })
    }

    /// Every method's summary, in [`Method::ALL`] order.
    pub fn all_stats(&self) -> Vec<MethodStats> {
        self.methods()
            .into_iter()
            .filter_map(|m| self.stats(m))
            .collect()
    }
}

/// The median of sorted, non-empty `xs`.
fn median(xs: &[f64]) -> f64 {
    let mid = xs.len() / 2;
    if xs.len() % 2 == 1 {
        xs[mid]
    } else {
        0.5 * (xs[mid - 1] + xs[mid])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(at: f64, method: Method, ms: f64, any_hits: u32) -> Sample {
        Sample {
            at,
            method,
            ms,
            source: TimeSource::CpuWall,
            wall_ms: ms,
            counters: Counters {
                rays: 100,
                any_hits,
                fallbacks: 0,
                texture_tests: 0,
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
        log.record(sample(0.5, Method::Raw4, 7.0, 1));
        let t = log.stats(Method::Texture).unwrap();
        assert_eq!(t.frames, 4);
        assert_eq!(t.median_ms, 2.5);
        assert_eq!(t.mean_ms, 4.0);
        assert_eq!(t.min_ms, 1.0);
        assert_eq!(t.any_hits, 3.0);
        assert_eq!(log.methods(), vec![Method::Texture, Method::Raw4]);
        assert!(log.stats(Method::Opaque).is_none());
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
