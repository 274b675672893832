//! `ommscope bench index`: time per look-up and error rate of every [`Variant`] at levels 4, 8
//! and 12, on uniform and edge-heavy points. Errors are counted against
//! [`reference::uv2index`], the slow exact oracle.

use std::hint::black_box;
use std::time::Instant;

use crate::micromap::index::{Level, Variant, reference};

use super::points;

/// One measured point of the table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    /// Subdivision level.
    pub level: u32,
    /// `"uniform"` or `"edge"`.
    pub set: &'static str,
    /// The variant measured.
    pub variant: Variant,
    /// Median over the repetitions of the time per look-up, ns.
    pub ns_per_lookup: f64,
    /// This variant's time over the fastest variant's, same level and set.
    pub ratio_to_fastest: f64,
    /// Look-ups whose index differs from the oracle's.
    pub errors: usize,
    /// Points in the set.
    pub points: usize,
    /// `errors / points`.
    pub error_rate: f64,
}

/// What to run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Config {
    /// Levels to measure.
    pub levels: Vec<u32>,
    /// Points per set.
    pub points: usize,
    /// Timed passes over each set; the median is reported.
    pub repetitions: usize,
    /// Seed of the point sets.
    pub seed: u64,
}

impl Default for Config {
    fn default() -> Config {
        Config {
            levels: vec![4, 8, 12],
            points: 1 << 20,
            repetitions: 7,
            seed: 1,
        }
    }
}

fn time_variant(variant: Variant, pts: &[[f32; 2]], level: Level, reps: usize) -> f64 {
    let mut samples = Vec::with_capacity(reps);
    for _ in 0..reps.max(1) {
        let start = Instant::now();
        let mut acc = 0u32;
        let level = black_box(level);
        for &[u, v] in black_box(pts) {
            acc = acc.wrapping_add(variant.index_unchecked(u, v, level));
        }
        black_box(acc);
        samples.push(start.elapsed().as_secs_f64() * 1e9 / pts.len() as f64);
    }
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// Runs the benchmark. `progress` is called once per (level, set) with a label.
pub fn run(config: &Config, mut progress: impl FnMut(&str)) -> Vec<Row> {
    let mut rows = Vec::new();
    for &l in &config.levels {
        let Ok(level) = Level::new(l) else { continue };
        let sets = [
            ("uniform", points::uniform(config.points, config.seed)),
            (
                "edge",
                points::edge_heavy(config.points, level, config.seed),
            ),
        ];
        for (set, pts) in &sets {
            progress(&format!("level {l}, {set} points"));
            let truth: Vec<u32> = pts
                .iter()
                .map(|&[u, v]| reference::uv2index(u, v, level))
                .collect();
            let first = rows.len();
            for variant in Variant::ALL {
                let errors = pts
                    .iter()
                    .zip(&truth)
                    .filter(|&(&[u, v], &t)| variant.index_unchecked(u, v, level) != t)
                    .count();
                let ns = time_variant(variant, pts, level, config.repetitions);
                rows.push(Row {
                    level: l,
                    set,
                    variant,
                    ns_per_lookup: ns,
                    ratio_to_fastest: 0.0,
                    errors,
                    points: pts.len(),
                    error_rate: errors as f64 / pts.len() as f64,
                });
            }
            let fastest = rows[first..]
                .iter()
                .map(|r| r.ns_per_lookup)
                .fold(f64::INFINITY, f64::min);
            for r in &mut rows[first..] {
                r.ratio_to_fastest = r.ns_per_lookup / fastest;
            }
        }
    }
    rows
}

/// The rows as a Markdown table.
pub fn table(rows: &[Row]) -> String {
    let mut out = String::from(
        "| level | points | variant | ns/lookup | × fastest | wrong | error rate |\n\
         |---:|---|---|---:|---:|---:|---:|\n",
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {} | {} | {:.2} | {:.2} | {} / {} | {:.2e} |\n",
            r.level,
            r.set,
            r.variant,
            r.ns_per_lookup,
            r.ratio_to_fastest,
            r.errors,
            r.points,
            r.error_rate
        ));
    }
    out
}
