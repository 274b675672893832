//! The sweep's records: one [`Point`] per (level, format, mode, layout, method), the
//! [`Report`] around them, and their CSV / JSON files.

use std::fmt::Write as _;
use std::path::Path;

use crate::micromap::bake::Mode;
use crate::trace::Method;

use super::{EvalError, Options};

/// The CSV's columns, in order (the first twelve are the issue's).
pub const CSV_COLUMNS: [&str; 21] = [
    "level",
    "format",
    "mode",
    "layout",
    "method",
    "memory_bytes",
    "bake_ms",
    "lookup_ns",
    "anyhit_per_frame",
    "frame_ms",
    "pixel_error",
    "microtri_error",
    "fallbacks_per_frame",
    "microtri_made_unknown",
    "microtri_forced",
    "lossy_changed",
    "micromap_bytes",
    "method_bytes",
    "mean_level",
    "blend_anyhit_per_frame",
    "blend_known_per_frame",
];

/// One point of the sweep. Fields that do not apply are `None` (empty in the CSV, `null` in
/// the JSON): the `opaque`/`texture`/`bitmask` rows have no level, format, mode, layout,
/// bake or micro-triangle error.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Point {
    /// `auto` or `2`..`12`.
    pub level: Option<String>,
    /// 2 or 4.
    pub format: Option<u32>,
    /// Exact or sampled.
    pub mode: Option<Mode>,
    /// `raw`, `talk`, `compact`, `level-order`, `dag`, `unknown:P%`, `majority:P%`.
    pub layout: Option<String>,
    /// The alpha-test method the frame columns were measured with.
    pub method: Method,
    /// Bytes the method needs beyond the geometry with maps stored in `layout` (module docs).
    pub memory_bytes: u64,
    /// Bake wall time, milliseconds.
    pub bake_ms: Option<f64>,
    /// CPU look-up time per query in `layout`, nanoseconds.
    pub lookup_ns: Option<f64>,
    /// Any-hit invocations per frame.
    pub anyhit_per_frame: Option<f64>,
    /// Median frame time, milliseconds.
    pub frame_ms: Option<f64>,
    /// Fraction of pixels that differ from the `texture` image.
    pub pixel_error: Option<f64>,
    /// Fraction of micro-triangles whose known state contradicts the exact bake.
    pub microtri_error: Option<f64>,
    /// Texture fallbacks per frame.
    pub fallbacks_per_frame: Option<f64>,
    /// Fraction of micro-triangles known in the exact bake and unknown here.
    pub microtri_made_unknown: Option<f64>,
    /// Fraction unknown in the exact bake and known here.
    pub microtri_forced: Option<f64>,
    /// Lossy layouts: fraction of micro-triangles the collapse changed against its own bake
    /// (made unknown or wrong: what the budget bounds).
    pub lossy_changed: Option<f64>,
    /// Bytes of the unique maps in `layout`.
    pub micromap_bytes: Option<u64>,
    /// Bytes the GPU method reads beyond the geometry (`TraceScene::memory`).
    pub method_bytes: u64,
    /// Mean subdivision level over the masked triangles (tells what `auto` chose).
    pub mean_level: Option<f64>,
    /// Any-hits per frame on BLEND (and transmissive) surfaces, within `anyhit_per_frame`.
    pub blend_anyhit_per_frame: Option<f64>,
    /// Of those, the ones a coverage map decided (no texture read): the any-hits blend maps
    /// save.
    pub blend_known_per_frame: Option<f64>,
}

/// A method that was not measured, and why.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Unavailable {
    /// The method.
    pub method: Method,
    /// Why (from `Method::check`).
    pub reason: String,
}

/// A finished sweep.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    /// The scene's name.
    pub scene: String,
    /// Triangles, and those under `MASK`.
    pub triangles: usize,
    /// Masked triangles.
    pub masked_triangles: usize,
    /// The tracer and adapter the frames ran on.
    pub device: String,
    /// How frames were timed.
    pub timing: String,
    /// The options.
    pub options: Options,
    /// Methods measured.
    pub methods: Vec<Method>,
    /// Methods named but not available here.
    pub unavailable: Vec<Unavailable>,
    /// The points.
    pub points: Vec<Point>,
    /// Renders done (each one (state set, method) once).
    pub renders: usize,
    /// Bakes done.
    pub bakes: usize,
    /// BVHs built by the sweep (one per scene: every flattening shares the scene's
    /// `TraceGeometry`).
    pub bvh_builds: u64,
    /// Trace pipelines compiled (at most one per method: the `tracer::Device` keeps them).
    pub pipelines_compiled: usize,
    /// Wall time of the sweep, seconds.
    pub seconds: f64,
}

fn cell<T: ToString>(x: &Option<T>) -> String {
    x.as_ref().map_or_else(String::new, T::to_string)
}

fn num(x: Option<f64>) -> String {
    x.map_or_else(String::new, |x| format!("{x}"))
}

/// The CSV text: a header of [`CSV_COLUMNS`], then one row per point.
pub fn csv(report: &Report) -> String {
    let mut out = CSV_COLUMNS.join(",");
    out.push('\n');
    for p in &report.points {
        let mode = p.mode.map(|m| match m {
            Mode::Exact => "exact",
            Mode::Sampled => "sampled",
        });
        let cells = [
            cell(&p.level),
            cell(&p.format),
            cell(&mode),
            cell(&p.layout),
            p.method.to_string(),
            p.memory_bytes.to_string(),
            num(p.bake_ms),
            num(p.lookup_ns),
            num(p.anyhit_per_frame),
            num(p.frame_ms),
            num(p.pixel_error),
            num(p.microtri_error),
            num(p.fallbacks_per_frame),
            num(p.microtri_made_unknown),
            num(p.microtri_forced),
            num(p.lossy_changed),
            cell(&p.micromap_bytes),
            p.method_bytes.to_string(),
            num(p.mean_level),
            num(p.blend_anyhit_per_frame),
            num(p.blend_known_per_frame),
        ];
        let _ = writeln!(out, "{}", cells.join(","));
    }
    out
}

/// Writes one output file atomically (`crate::output`): a failure leaves the previous file.
pub(super) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), EvalError> {
    Ok(crate::output::write_bytes_atomic(path, bytes)?)
}

/// Writes `eval.json`, `eval.csv` and the plots ([`super::plots::sweep_plots`]) into `dir`
/// (which must exist); returns the paths written. Each file is replaced atomically
/// (`crate::output`): a failure leaves that file, and those not yet written, as they were.
pub fn write_outputs(report: &Report, dir: &Path) -> Result<Vec<std::path::PathBuf>, EvalError> {
    let json = serde_json::to_string_pretty(report)
        .map_err(|e| EvalError::Mismatch(format!("serialising the report: {e}")))?;
    let json_path = dir.join("eval.json");
    write_file(&json_path, json.as_bytes())?;
    let csv_path = dir.join("eval.csv");
    write_file(&csv_path, csv(report).as_bytes())?;
    let mut written = vec![json_path, csv_path];
    written.extend(super::plots::sweep_plots(report, dir)?);
    Ok(written)
}
