//! `ommscope eval --scale --layouts`: every layout's bytes, the bake's time and its peak
//! memory over generated forests of many leaf cards, at several subdivision levels and thread
//! counts. Measured with the size-only bake ([`crate::scene::size_bake`]), which keeps no raw
//! map, so that forests whose raw maps would not fit in memory can be measured.
//!
//! Per (forest, level, threads): generate the forest, load it, bake it size-only in a rayon
//! pool of that many threads. The peak memory is the process's high-water mark over that
//! point alone (reset before it where Linux allows: `/proc/self/clear_refs`), generation and
//! loading included.
//!
//! Outputs: `layout_scale.json` (the report), `layout_scale.csv` (one row per point and
//! layout), `layout_scale_memory.png` (bytes against cards, a panel per level, a line per
//! layout) and `layout_scale_bake.png` (bake seconds and peak memory against cards, a line per
//! level and thread count).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::micromap::bake::{LevelChoice, Mode};
use crate::micromap::index::Level;
use crate::micromap::micromaps::Micromaps;
use crate::micromap::state::Format;
use crate::micromap::succinct::Layout;
use crate::micromap::succinct::SceneSize;
use crate::scene::bake::BakeSettings;
use crate::scene::load::load_slice;
use crate::scene::size_bake::{SizeBakeOptions, bake_sizes_with, peak_rss_bytes, reset_peak_rss};
use crate::scene::size_checkpoint::Checkpointing;

use super::layouts::{EvalLayout, lookup_points, measure};

use super::plots::{Corner, Panel, Series, draw};
use super::records::write_file;
use super::{EvalError, Progress};

/// What to measure.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct LayoutScaleOptions {
    /// Leaf cards per forest.
    pub cards: Vec<usize>,
    /// Level choices (fixed levels, or auto).
    pub levels: Vec<LevelChoice>,
    /// Distinct leaf sprites (`generate forest --variety`); `None`: the default forest.
    pub variety: Option<usize>,
    /// Forest seed.
    pub seed: u64,
    /// Thread counts, each a run of its own.
    pub threads: Vec<usize>,
    /// Micromap format.
    pub format: Format,
    /// A folder for each point's checkpoint (`DIR/CARDS-cards-level-L-T-threads`, one every
    /// five minutes: `scene::size_checkpoint`), so that a point of hours stopped part way
    /// goes on from its last checkpoint when the run is started again, and a finished point
    /// is read back instead of baked (its forest is still generated and loaded, to be checked
    /// against the checkpoint); `None`: none.
    pub checkpoint: Option<PathBuf>,
}

impl LayoutScaleOptions {
    /// 10^3 and 10^4 cards, levels 8 and 10 and auto, variety 256, 1 and 2 threads, 4-state.
    pub fn new() -> LayoutScaleOptions {
        LayoutScaleOptions {
            cards: vec![1_000, 10_000],
            levels: vec![
                LevelChoice::Fixed(Level::new(8).unwrap_or(Level::MAX)),
                LevelChoice::Fixed(Level::new(10).unwrap_or(Level::MAX)),
                LevelChoice::default(),
            ],
            variety: Some(256),
            seed: 1,
            threads: vec![1, 2],
            format: Format::FourState,
            checkpoint: None,
        }
    }
}

impl Default for LayoutScaleOptions {
    fn default() -> LayoutScaleOptions {
        LayoutScaleOptions::new()
    }
}

/// The name of a level choice in tables and CSV: `auto` or the level.
pub fn level_name(level: &LevelChoice) -> String {
    match level {
        LevelChoice::Fixed(l) => l.get().to_string(),
        LevelChoice::Auto { .. } => "auto".to_owned(),
    }
}

/// One (forest, level, threads) measurement.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct LayoutScalePoint {
    /// Leaf cards.
    pub cards: usize,
    /// `auto` or the fixed level.
    pub level: String,
    /// Threads of the bake.
    pub threads: usize,
    /// Triangles under MASK.
    pub masked_triangles: usize,
    /// Distinct bake inputs.
    pub distinct_inputs: usize,
    /// Distinct maps.
    pub unique_micromaps: usize,
    /// Masked triangles that hold a map.
    pub map_triangles: usize,
    /// Size-only bake wall time, seconds (preparation included; generation and loading not;
    /// summed over the runs of a point resumed from its checkpoint).
    pub bake_seconds: f64,
    /// Runs the bake took: 1, or more for a point resumed from its checkpoint (reports from
    /// before checkpoints lack it: 1).
    #[serde(default = "one_run")]
    pub bake_runs: u32,
    /// Generation and loading, seconds.
    pub load_seconds: f64,
    /// Peak resident memory over this point, bytes (`None` where it cannot be read); the
    /// highest of its runs' for a point resumed from its checkpoint.
    pub peak_rss_bytes: Option<u64>,
    /// Bytes per layout, with and without reuse.
    pub layouts: Vec<SceneSize>,
    /// CPU look-up time per layout (`raw` and the lossless layouts), nanoseconds per `(u, v)`
    /// query, exact index included, over [`LOOKUP_SAMPLE`] of the forest's distinct maps
    /// (reports from before the look-ups lack it: none).
    #[serde(default)]
    pub lookup_ns: Vec<(String, Option<f64>)>,
}

/// Distinct maps kept per point for the look-up timings (spread over the forest).
pub const LOOKUP_SAMPLE: usize = 256;

/// Queries per layout (time-boxed to [`LOOKUP_BUDGET`]).
const LOOKUP_QUERIES: usize = 1 << 18;

/// The most time one layout's look-ups take per point.
const LOOKUP_BUDGET: std::time::Duration = std::time::Duration::from_millis(300);

impl LayoutScalePoint {
    /// Bytes of `layout` with reuse.
    pub fn bytes(&self, layout: &str) -> Option<u64> {
        self.layouts
            .iter()
            .find(|l| l.layout == layout)
            .map(|l| l.bytes)
    }
}

fn one_run() -> u32 {
    1
}

/// A finished run.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct LayoutScaleReport {
    /// The machine, in words.
    pub machine: String,
    /// The options.
    pub options: LayoutScaleOptions,
    /// The points, in cards, level, threads order.
    pub points: Vec<LayoutScalePoint>,
    /// The points that failed (a bake refused, a checkpoint that could not be written, ...),
    /// each with its error; the others are measured all the same (reports from before this
    /// list lack it: none).
    #[serde(default)]
    pub failures: Vec<LayoutScaleFailure>,
    /// Wall time, seconds.
    pub seconds: f64,
    /// For a merged report (`eval --scale --layouts --merge`), the reports it was merged
    /// from, in order, as given: with them the merge can be made again and compared.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub merged_from: Vec<PathBuf>,
}

/// A point that could not be measured.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct LayoutScaleFailure {
    /// Leaf cards.
    pub cards: usize,
    /// `auto` or the fixed level.
    pub level: String,
    /// Threads of the bake.
    pub threads: usize,
    /// The error, as the command line would print it.
    pub error: String,
}

/// Runs the measurement. Errors: a card count past the generator's maximum or a thread count
/// out of range (before any point). A point that fails (its bake refused, its checkpoint
/// unwritable, ...) is listed in [`LayoutScaleReport::failures`] and the run goes on.
pub fn run_layout_scale(
    options: &LayoutScaleOptions,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<LayoutScaleReport, EvalError> {
    run_layout_scale_with(options, progress, &mut |_| Ok(()))
}

/// [`run_layout_scale`], handing `measured` the report so far after each point (its points
/// and failures up to that one, its time so far), so that a caller can write it out as it
/// goes: a run of hours that is stopped at its last point keeps the others. An error from
/// `measured` stops the run.
pub fn run_layout_scale_with(
    options: &LayoutScaleOptions,
    progress: &(dyn Fn(&Progress) + Sync),
    measured: &mut dyn FnMut(&LayoutScaleReport) -> Result<(), EvalError>,
) -> Result<LayoutScaleReport, EvalError> {
    super::scale::check_cards(&options.cards)?;
    if let Some(&t) = options.threads.iter().find(|&&t| t == 0 || t > 1024) {
        return Err(EvalError::Options(format!(
            "threads must be 1..=1024, not {t}"
        )));
    }
    let start = Instant::now();
    let total = options.cards.len() * options.levels.len() * options.threads.len();
    let mut points = Vec::new();
    let mut failures = Vec::new();
    for &cards in &options.cards {
        for level in &options.levels {
            for &threads in &options.threads {
                let done = points.len() + failures.len();
                progress(&Progress {
                    done,
                    total,
                    label: format!(
                        "{cards} cards, level {}, {threads} thread(s)",
                        level_name(level)
                    ),
                });
                match measure_point(options, cards, level, threads, &|label| {
                    progress(&Progress { done, total, label })
                }) {
                    Ok(point) => points.push(point),
                    Err(e) => failures.push(LayoutScaleFailure {
                        cards,
                        level: level_name(level),
                        threads,
                        error: e.to_string(),
                    }),
                }
                measured(&report(options, &points, &failures, start))?;
            }
        }
    }
    Ok(report(options, &points, &failures, start))
}

/// One point: the forest generated and loaded, baked size-only in a pool of `threads`, its
/// sample's look-ups timed. `step` gets the bake's progress.
fn measure_point(
    options: &LayoutScaleOptions,
    cards: usize,
    level: &LevelChoice,
    threads: usize,
    step: &(dyn Fn(String) + Sync),
) -> Result<LayoutScalePoint, EvalError> {
    let never = AtomicBool::new(false);
    reset_peak_rss();
    let loaded = Instant::now();
    // Generated again for each point, so that its peak memory includes it.
    let glb = super::scale::forest_bytes(cards, options.variety, options.seed)?;
    let scene = load_slice(&glb, None, &format!("forest-{cards}"))?;
    drop(glb);
    let load_seconds = loaded.elapsed().as_secs_f64();
    // The forests are our own and their size is the point: no work limit.
    let settings = BakeSettings {
        level: *level,
        format: options.format,
        mode: Mode::Exact,
        max_work: u64::MAX,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| EvalError::Options(format!("a pool of {threads}: {e}")))?;
    let label = format!(
        "{cards} cards, level {}, {threads} thread(s)",
        level_name(level)
    );
    let bake_options = SizeBakeOptions {
        sample: LOOKUP_SAMPLE,
        checkpoint: options.checkpoint.as_ref().map(|dir| {
            Checkpointing::every_five_minutes(dir.join(format!(
                "{cards}-cards-level-{}-{threads}-threads",
                level_name(level)
            )))
        }),
    };
    let inputs = |done: usize, of: usize| step(format!("{label}: {done} of {of} distinct inputs"));
    let sizes =
        pool.install(|| bake_sizes_with(&scene, &settings, &bake_options, &inputs, &never))?;
    drop(scene);
    let lookup_ns = lookup_times(&sizes.sample)?;
    Ok(LayoutScalePoint {
        cards,
        level: level_name(level),
        threads,
        masked_triangles: sizes.masked_triangles,
        distinct_inputs: sizes.distinct_inputs,
        unique_micromaps: sizes.unique_micromaps,
        map_triangles: sizes.map_triangles,
        bake_seconds: sizes.seconds,
        bake_runs: sizes.runs,
        load_seconds,
        peak_rss_bytes: peak_rss_bytes().max(sizes.peak_rss_bytes),
        layouts: sizes.layouts,
        lookup_ns,
    })
}

fn report(
    options: &LayoutScaleOptions,
    points: &[LayoutScalePoint],
    failures: &[LayoutScaleFailure],
    start: Instant,
) -> LayoutScaleReport {
    LayoutScaleReport {
        machine: crate::bench::machine_description(),
        options: options.clone(),
        points: points.to_vec(),
        failures: failures.to_vec(),
        seconds: start.elapsed().as_secs_f64(),
        merged_from: Vec::new(),
    }
}

/// Look-up time per layout over `sample` (raw first, then [`Layout::LOSSLESS`]), on this
/// thread, the same query points for each.
fn lookup_times(sample: &Micromaps) -> Result<Vec<(String, Option<f64>)>, EvalError> {
    let points = lookup_points(sample, LOOKUP_QUERIES, 7);
    std::iter::once(EvalLayout::Raw)
        .chain(Layout::LOSSLESS.into_iter().map(EvalLayout::Tree))
        .map(|layout| {
            let result = measure(sample, layout, &points, LOOKUP_BUDGET)?;
            Ok((layout.label(), result.lookup_ns))
        })
        .collect()
}

/// The first point of each (cards, level), in the report's order: the bytes and the look-ups
/// do not depend on the bake's threads, so one row stands for all of that forest and level's
/// runs (a merged report may hold one at some thread counts only).
fn forest_rows(report: &LayoutScaleReport) -> Vec<&LayoutScalePoint> {
    let mut rows: Vec<&LayoutScalePoint> = Vec::new();
    for p in &report.points {
        if !rows
            .iter()
            .any(|q| q.cards == p.cards && q.level == p.level)
        {
            rows.push(p);
        }
    }
    rows
}

/// The memory table: one row per (cards, level), each layout's bytes and its ratio to raw
/// with reuse, then raw's ratio to raw with reuse; then the bake time per thread count and the
/// peak memory.
pub fn table(report: &LayoutScaleReport) -> String {
    let layouts: Vec<String> = report
        .points
        .first()
        .map(|p| p.layouts.iter().map(|l| l.layout.clone()).collect())
        .unwrap_or_default();
    let mut out = String::from("| cards | level | unique maps |");
    for l in &layouts {
        out += &format!(" {l} |");
    }
    out += " raw (no reuse) | bake s by threads | peak MiB |\n|---:|---|---:|";
    out += &"---:|".repeat(layouts.len() + 3);
    out += "\n";
    for p in forest_rows(report) {
        let reuse = p.bytes("raw").unwrap_or(0);
        out += &format!("| {} | {} | {} |", p.cards, p.level, p.unique_micromaps);
        for l in &p.layouts {
            let ratio = if l.bytes > 0 {
                format!(" ({:.0}×)", reuse as f64 / l.bytes as f64)
            } else {
                String::new()
            };
            out += &format!(" {}{ratio} |", mib(l.bytes));
        }
        let raw_every = p.layouts.first().map_or(0, |l| l.bytes_without_reuse);
        let times: Vec<String> = report
            .points
            .iter()
            .filter(|q| q.cards == p.cards && q.level == p.level)
            .map(|q| format!("{} ({})", seconds(q.bake_seconds), q.threads))
            .collect();
        let peak = report
            .points
            .iter()
            .filter(|q| q.cards == p.cards && q.level == p.level)
            .filter_map(|q| q.peak_rss_bytes)
            .max()
            .map_or("—".to_owned(), |b| format!("{:.0}", b as f64 / MIB));
        out += &format!(" {} | {} | {peak} |\n", mib(raw_every), times.join(", "));
    }
    // Look-ups: ns per query, and × raw.
    let names: Vec<String> = report
        .points
        .iter()
        .find(|p| !p.lookup_ns.is_empty())
        .map(|p| p.lookup_ns.iter().map(|(n, _)| n.clone()).collect())
        .unwrap_or_default();
    if !names.is_empty() {
        out += "\nCPU look-up, ns per (u, v) query (× raw), one thread:\n\n| cards | level |";
        for n in &names {
            out += &format!(" {n} |");
        }
        out += "\n|---:|---|";
        out += &"---:|".repeat(names.len());
        out += "\n";
        for row in forest_rows(report) {
            // Any of the forest's runs that timed its look-ups (older reports did not).
            let p = report
                .points
                .iter()
                .find(|q| q.cards == row.cards && q.level == row.level && !q.lookup_ns.is_empty())
                .unwrap_or(row);
            let time = |name: &str| {
                p.lookup_ns
                    .iter()
                    .find(|(n, _)| n == name)
                    .and_then(|(_, t)| *t)
            };
            let raw = time("raw");
            out += &format!("| {} | {} |", p.cards, p.level);
            for name in &names {
                out += &match (time(name), raw) {
                    (Some(t), Some(r)) if r > 0.0 => format!(" {t:.0} ({:.1}×) |", t / r),
                    (Some(t), _) => format!(" {t:.0} |"),
                    _ => " — |".to_owned(),
                };
            }
            out += "\n";
        }
    }
    out
}

const MIB: f64 = (1u64 << 20) as f64;

/// Seconds with three significant digits.
fn seconds(s: f64) -> String {
    if s >= 100.0 {
        format!("{s:.0}")
    } else if s >= 10.0 {
        format!("{s:.1}")
    } else {
        format!("{s:.2}")
    }
}

/// Bytes as MiB with three significant digits (KiB below one MiB).
fn mib(bytes: u64) -> String {
    let m = bytes as f64 / MIB;
    if m >= 100.0 {
        format!("{m:.0} MiB")
    } else if m >= 1.0 {
        format!("{m:.2} MiB")
    } else {
        format!("{:.1} KiB", bytes as f64 / 1024.0)
    }
}

/// Writes `layout_scale.json`, `layout_scale.csv` and the two plots into `dir`; returns the
/// paths.
pub fn write_layout_scale_outputs(
    report: &LayoutScaleReport,
    dir: &Path,
) -> Result<Vec<PathBuf>, EvalError> {
    let json = serde_json::to_string_pretty(report)
        .map_err(|e| EvalError::Mismatch(format!("serialising the report: {e}")))?;
    let json_path = dir.join("layout_scale.json");
    write_file(&json_path, json.as_bytes())?;
    let mut csv = String::from(
        "cards,level,threads,masked_triangles,unique_micromaps,bake_seconds,peak_rss_bytes,layout,bytes,bytes_without_reuse\n",
    );
    for p in &report.points {
        for l in &p.layouts {
            csv += &format!(
                "{},{},{},{},{},{},{},{},{},{}\n",
                p.cards,
                p.level,
                p.threads,
                p.masked_triangles,
                p.unique_micromaps,
                p.bake_seconds,
                p.peak_rss_bytes.map_or_else(String::new, |b| b.to_string()),
                l.layout,
                l.bytes,
                l.bytes_without_reuse
            );
        }
    }
    let csv_path = dir.join("layout_scale.csv");
    write_file(&csv_path, csv.as_bytes())?;
    let mut written = vec![json_path, csv_path];
    for (file, panels) in plot_panels(report) {
        let path = dir.join(&file);
        let size = (700 * panels.len().max(1) as u32, 560);
        draw(&path, size, &panels)?;
        written.push(path);
    }
    Ok(written)
}

/// The panels of the two plots, grouped by file.
fn plot_panels(report: &LayoutScaleReport) -> Vec<(String, Vec<Panel>)> {
    let levels: Vec<String> = report.options.levels.iter().map(level_name).collect();
    let rows = forest_rows(report);
    let memory: Vec<Panel> = levels
        .iter()
        .map(|level| {
            let mut series: Vec<Series> = Vec::new();
            for p in rows.iter().filter(|p| &p.level == level) {
                for l in &p.layouts {
                    let point = (p.cards as f64, l.bytes as f64);
                    match series.iter_mut().find(|s| s.name == l.layout) {
                        Some(s) => s.points.push(point),
                        None => series.push(Series {
                            name: l.layout.clone(),
                            points: vec![point],
                        }),
                    }
                }
            }
            Panel {
                file: "layout_scale_memory.png".to_owned(),
                title: format!("bytes with reuse, level {level}"),
                x: "leaf cards".to_owned(),
                y: "bytes".to_owned(),
                x_log: true,
                y_log: true,
                legend: Corner::UpperLeft,
                series,
            }
        })
        .collect();
    let per_run = |y: &dyn Fn(&LayoutScalePoint) -> Option<f64>| -> Vec<Series> {
        let mut series: Vec<Series> = Vec::new();
        for p in &report.points {
            let Some(value) = y(p) else { continue };
            let name = format!("level {}, {} thread(s)", p.level, p.threads);
            match series.iter_mut().find(|s| s.name == name) {
                Some(s) => s.points.push((p.cards as f64, value)),
                None => series.push(Series {
                    name,
                    points: vec![(p.cards as f64, value)],
                }),
            }
        }
        series
    };
    let bake = vec![
        Panel {
            file: "layout_scale_bake.png".to_owned(),
            title: "size-only bake time".to_owned(),
            x: "leaf cards".to_owned(),
            y: "seconds".to_owned(),
            x_log: true,
            y_log: true,
            legend: Corner::UpperLeft,
            series: per_run(&|p| Some(p.bake_seconds)),
        },
        Panel {
            file: "layout_scale_bake.png".to_owned(),
            title: "peak memory (generation, load and bake)".to_owned(),
            x: "leaf cards".to_owned(),
            y: "bytes".to_owned(),
            x_log: true,
            y_log: true,
            legend: Corner::UpperLeft,
            series: per_run(&|p| p.peak_rss_bytes.map(|b| b as f64)),
        },
    ];
    vec![
        ("layout_scale_memory.png".to_owned(), memory),
        ("layout_scale_bake.png".to_owned(), bake),
    ]
}
