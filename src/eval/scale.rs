//! `ommscope eval --scale`: how bake time, memory and frame time grow with the work, over
//! generated forests ([`crate::scene::generate::forest_glb`]) of 10^3 .. 10^5 leaf cards by
//! default (10^6 on request: ~2.6 M triangles, a few GB with every method's flattening).
//!
//! Per forest: one exact bake at the automatic level per micromap format (its time is the
//! `bake_ms` of the methods that read that format), then per available method one flattening
//! and `warmup + frames` frames at the default framing.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::micromap::bake::Mode;
use crate::micromap::state::Format;
use crate::scene::bake::{BakeSettings, bake_scene};
use crate::scene::generate::{MAX_FOREST_CARDS, forest_glb, varied_forest_glb};
use crate::scene::load::load_slice;
use crate::trace::{Method, TraceGeometry, TraceScene};
use crate::tracer::{Backend, Device};

use super::records::{Unavailable, write_file};
use super::sweep::{device_lines, frames_of, methods};
use super::{EvalError, Progress};

/// What to scale over.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ScaleOptions {
    /// Leaf cards per forest.
    pub cards: Vec<usize>,
    /// Forest seed.
    pub seed: u64,
    /// Distinct leaf sprites (`generate forest --variety`): every card its own maps; `None`,
    /// the plain forest (one leaf for every card, 4 distinct maps).
    pub variety: Option<usize>,
    /// Image size.
    pub size: (u32, u32),
    /// Timed frames (median reported).
    pub frames: usize,
    /// Untimed frames first.
    pub warmup: usize,
    /// GPU or CPU tracer.
    pub tracer: Backend,
}

impl ScaleOptions {
    /// 10^3, 10^4, 10^5 cards (and 10^6 with `huge`), 320×240, 3 timed frames, on the GPU.
    pub fn new(huge: bool) -> ScaleOptions {
        let mut cards = vec![1_000, 10_000, 100_000];
        if huge {
            cards.push(1_000_000);
        }
        ScaleOptions {
            cards,
            seed: 1,
            variety: None,
            size: (320, 240),
            frames: 3,
            warmup: 1,
            tracer: Backend::Gpu,
        }
    }
}

/// One (forest, method) point.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ScalePoint {
    /// Leaf cards.
    pub cards: usize,
    /// Triangles of the forest.
    pub triangles: usize,
    /// The method.
    pub method: Method,
    /// Bake time of the maps the method reads, milliseconds.
    pub bake_ms: Option<f64>,
    /// Bytes the method reads beyond the geometry.
    pub memory_bytes: u64,
    /// Geometry bytes (BVH nodes, triangles, shading, materials).
    pub geometry_bytes: u64,
    /// Median frame time, milliseconds.
    pub frame_ms: f64,
    /// Bytes of the blob the tracer binds (the method's bytes, the shading textures, tables).
    pub blob_bytes: u64,
    /// Storage bindings the blob took on the GPU (more than one when it passes the device's
    /// binding limit, and the pipeline then reads it split; 0 on the CPU tracer).
    pub blob_bindings: usize,
    /// Any-hit invocations per frame.
    pub anyhit_per_frame: f64,
    /// Texture fallbacks per frame.
    pub fallbacks_per_frame: f64,
}

/// A (forest, method) point that could not be measured, and why: the run goes on without it,
/// so one method past a device limit (a blob past the storage bindings, say) loses nothing
/// else.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ScaleFailure {
    /// Leaf cards.
    pub cards: usize,
    /// The method.
    pub method: Method,
    /// The error, as the command line would print it.
    pub error: String,
}

/// A finished scaling run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ScaleReport {
    /// Tracer and adapter.
    pub device: String,
    /// How frames were timed.
    pub timing: String,
    /// The options.
    pub options: ScaleOptions,
    /// Methods named but not available.
    pub unavailable: Vec<Unavailable>,
    /// The points.
    pub points: Vec<ScalePoint>,
    /// The points that failed, with their errors (not in `points`, the CSV or the plots).
    pub failures: Vec<ScaleFailure>,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// Refuses a card count that the forest generator does not take (0, or past
/// [`MAX_FOREST_CARDS`]).
pub(crate) fn check_cards(cards: &[usize]) -> Result<(), EvalError> {
    match cards.iter().find(|&&c| c == 0 || c > MAX_FOREST_CARDS) {
        Some(&c) => Err(EvalError::Options(format!(
            "a forest has 1..={MAX_FOREST_CARDS} cards, not {c}"
        ))),
        None => Ok(()),
    }
}

/// The `.glb` bytes of the forest of `cards` cards both scale modes measure: the varied forest
/// of `variety` sprites (`generate forest --variety`), or the default one without.
pub(crate) fn forest_bytes(
    cards: usize,
    variety: Option<usize>,
    seed: u64,
) -> Result<Vec<u8>, EvalError> {
    match variety {
        Some(v) => varied_forest_glb(cards, v, seed).map_err(|e| EvalError::Options(e.to_string())),
        None => Ok(forest_glb(cards, seed)),
    }
}

/// Runs the scaling measurement on `options.tracer`'s default device ([`run_scale_on`]).
pub fn run_scale(
    options: &ScaleOptions,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<ScaleReport, EvalError> {
    check_cards(&options.cards)?;
    crate::trace::check_size(options.size.0, options.size.1)?;
    run_scale_on(&Device::open(options.tracer)?, options, progress)
}

/// Runs the scaling measurement on `tracer_device` (`options.tracer` is not read). A method
/// whose point fails (its scene does not fit the device, its frames fail) is recorded in
/// [`ScaleReport::failures`] and the run goes on. Errors: a card count past the generator's
/// maximum, a forest that cannot be generated, loaded or baked.
pub fn run_scale_on(
    tracer_device: &Device,
    options: &ScaleOptions,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<ScaleReport, EvalError> {
    check_cards(&options.cards)?;
    crate::trace::check_size(options.size.0, options.size.1)?;
    let start = Instant::now();
    let (device, timing) = device_lines(tracer_device);
    let (available, unavailable) = methods();
    let total = options.cards.len() * (1 + available.len());
    let mut done = 0;
    let mut step = |label: String| {
        done += 1;
        progress(&Progress { done, total, label });
    };
    let (mut points, mut failures) = (Vec::new(), Vec::new());
    for &cards in &options.cards {
        let scene = load_slice(
            &forest_bytes(cards, options.variety, options.seed)?,
            None,
            &format!("forest-{cards}"),
        )?;
        let bakes: Vec<(Format, crate::scene::bake::Bake)> = [Format::TwoState, Format::FourState]
            .into_iter()
            .filter(|f| available.iter().any(|m| m.micromap_format() == Some(*f)))
            .map(|format| {
                let settings = BakeSettings {
                    format,
                    mode: Mode::Exact,
                    ..BakeSettings::default()
                };
                Ok((format, bake_scene(&scene, &settings, &|_, _| {})?))
            })
            .collect::<Result<_, EvalError>>()?;
        step(format!("{cards} cards: generate and bake"));
        let geometry = TraceGeometry::new(&scene)?;
        for &method in &available {
            let bake = method
                .micromap_format()
                .and_then(|f| bakes.iter().find(|b| b.0 == f).map(|b| &b.1));
            let point = || -> Result<ScalePoint, EvalError> {
                let flat = TraceScene::with_geometry(
                    geometry.clone(),
                    &scene,
                    method,
                    bake.map(|b| &b.micromaps),
                )?;
                let camera = flat.default_camera();
                let (memory_bytes, geometry_bytes) = (flat.memory.total(), flat.geometry_bytes());
                let blob_words = flat.blob.len();
                let blob_bindings = tracer_device
                    .context()
                    .map_or(0, |ctx| ctx.blob_bindings(blob_words));
                let f = frames_of(
                    tracer_device,
                    flat,
                    &camera,
                    options.size,
                    options.warmup,
                    options.frames,
                )?;
                Ok(ScalePoint {
                    cards,
                    triangles: scene.triangles.len(),
                    method,
                    bake_ms: bake.map(|b| b.seconds * 1e3),
                    memory_bytes,
                    geometry_bytes,
                    frame_ms: f.summary.median_ms,
                    blob_bytes: 4 * blob_words as u64,
                    blob_bindings,
                    anyhit_per_frame: f.counters.any_hits,
                    fallbacks_per_frame: f.counters.fallbacks,
                })
            };
            match point() {
                Ok(p) => {
                    points.push(p);
                    step(format!("{cards} cards: {method} frames"));
                }
                Err(e) => {
                    failures.push(ScaleFailure {
                        cards,
                        method,
                        error: e.to_string(),
                    });
                    step(format!("{cards} cards: {method} failed"));
                }
            }
        }
    }
    Ok(ScaleReport {
        device,
        timing,
        options: options.clone(),
        unavailable,
        points,
        failures,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// Writes `scale.json`, `scale.csv` and the scaling plots into `dir`; returns the paths.
pub fn write_scale_outputs(report: &ScaleReport, dir: &Path) -> Result<Vec<PathBuf>, EvalError> {
    let json = serde_json::to_string_pretty(report)
        .map_err(|e| EvalError::Mismatch(format!("serialising the report: {e}")))?;
    let json_path = dir.join("scale.json");
    write_file(&json_path, json.as_bytes())?;
    let mut csv = String::from(
        "cards,triangles,method,bake_ms,memory_bytes,geometry_bytes,frame_ms,blob_bytes,blob_bindings,anyhit_per_frame,fallbacks_per_frame\n",
    );
    for p in &report.points {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            p.cards,
            p.triangles,
            p.method,
            p.bake_ms.map_or_else(String::new, |x| x.to_string()),
            p.memory_bytes,
            p.geometry_bytes,
            p.frame_ms,
            p.blob_bytes,
            p.blob_bindings,
            p.anyhit_per_frame,
            p.fallbacks_per_frame
        ));
    }
    let csv_path = dir.join("scale.csv");
    write_file(&csv_path, csv.as_bytes())?;
    let mut written = vec![json_path, csv_path];
    written.extend(super::plots::scale_plots(report, dir)?);
    Ok(written)
}
