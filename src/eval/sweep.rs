//! The sweep behind [`run`]: bakes per (level, format, mode), layouts per bake, renders per
//! (state set, method), joined into points (the plan is in the module docs of `eval`).

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use crate::micromap::bake::Mode;
use crate::micromap::micromaps::Micromaps;
use crate::micromap::state::Format;
use crate::scene::Scene;
use crate::scene::bake::{BakeSettings, micromaps_for};
use std::sync::Arc;

use crate::trace::TraceEffects;
use crate::trace::{Camera, Method, TraceGeometry, TraceScene};
use crate::tracer::{Device, FramePlan, FrameStats, Tracer, Traversal};

use super::accuracy::{Accuracy, compare, pixel_error};
use super::layouts;
use super::records::{Point, Report, Unavailable};
use super::{EvalError, Options, Progress, format_states, level_label};

/// Counts steps, reports them and checks the stop signal.
struct Steps<'a> {
    done: AtomicUsize,
    total: usize,
    progress: &'a (dyn Fn(&Progress) + Sync),
    stop: &'a AtomicBool,
}

impl Steps<'_> {
    /// Reports a step done, then stops if asked to.
    fn step(&self, label: String) -> Result<(), EvalError> {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        (self.progress)(&Progress {
            done,
            total: self.total,
            label,
        });
        self.check()
    }

    /// `Err(Cancelled)` once the stop signal is set.
    fn check(&self) -> Result<(), EvalError> {
        if self.stop.load(Ordering::Relaxed) {
            Err(EvalError::Cancelled {
                done: self.done.load(Ordering::Relaxed),
                total: self.total,
            })
        } else {
            Ok(())
        }
    }
}

/// The frames and accuracy of one state set with one method.
struct Measured {
    frame: FrameStats,
    pixel_error: f64,
    method_bytes: u64,
}

/// The methods that run here and the ones that do not, with their reasons.
pub(super) fn methods() -> (Vec<Method>, Vec<Unavailable>) {
    let available: Vec<Method> = Method::available().collect();
    let unavailable = Method::ALL
        .into_iter()
        .filter_map(|m| {
            m.check().err().map(|e| Unavailable {
                method: m,
                reason: e.to_string(),
            })
        })
        .collect();
    (available, unavailable)
}

/// The device line and timing line of a report.
pub(super) fn device_lines(device: &Device) -> (String, String) {
    let timing = match (device.backend(), device.clock()) {
        (_, crate::tracer::Clock::GpuTimestamps) => "GPU timestamp queries around the trace pass",
        (crate::tracer::Backend::Gpu, _) => {
            "wall clock from submit to readback (no TIMESTAMP_QUERY)"
        }
        (crate::tracer::Backend::Cpu, _) => "wall clock of the CPU frame",
    };
    (device.description(), timing.to_owned())
}

/// `warmup + frames` frames of `flat` at `camera` through the one [`Tracer`], the first
/// image kept (the pixel error's input).
pub(super) fn frames_of(
    device: &Device,
    flat: TraceScene,
    camera: &Camera,
    size: (u32, u32),
    warmup: usize,
    frames: usize,
) -> Result<FrameStats, EvalError> {
    let mut tracer = Tracer::new(device, Arc::new(flat), Traversal::Bvh, size)?;
    Ok(tracer.measure(&FramePlan::fixed(*camera, warmup, frames))?)
}

/// Runs the sweep of `options` over `scene`; `progress` is called after each step (a bake,
/// a bake's layouts, a render), from the calling thread. Blocking; the report is `Send`, so
/// an app can run this on a worker thread.
///
/// Errors: bad options, no GPU adapter with the GPU tracer, a GPU or flattening failure.
pub fn run(
    scene: &Scene,
    options: &Options,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<Report, EvalError> {
    run_with_stop(scene, options, progress, &AtomicBool::new(false))
}

/// [`run`] that stops when `stop` is set: it is read before the sweep starts, after each
/// progress step and between the layouts of a bake, so the sweep ends within one bake,
/// look-up loop or render of the signal with [`EvalError::Cancelled`] (the steps done and
/// the total). Set it from another thread, or from `progress`.
pub fn run_with_stop(
    scene: &Scene,
    options: &Options,
    progress: &(dyn Fn(&Progress) + Sync),
    stop: &AtomicBool,
) -> Result<Report, EvalError> {
    options.check()?;
    let start = Instant::now();
    let builds_before = crate::trace::bvh::builds_on_this_thread();
    let tracer_device = Device::open(options.tracer)?;
    let (device, timing) = device_lines(&tracer_device);
    // The scene's BVH, once: every flattening below shares it.
    let geometry = TraceGeometry::new(scene)?;
    let (methods, unavailable) = methods();
    // The texture method first: its image is the pixel reference.
    let mut plain: Vec<Method> = methods
        .iter()
        .copied()
        .filter(|m| m.micromap_format().is_none())
        .collect();
    plain.sort_by_key(|&m| m != Method::Texture);
    if plain.first() != Some(&Method::Texture) {
        return Err(EvalError::Options(
            "the texture method (the pixel reference) is not available".to_owned(),
        ));
    }
    let of_format = |f: Format| -> Vec<Method> {
        methods
            .iter()
            .copied()
            .filter(|m| m.micromap_format() == Some(f))
            .collect()
    };

    // The plan, for the progress total.
    let truth_extra =
        !(options.formats.contains(&Format::FourState) && options.modes.contains(&Mode::Exact));
    let mut per_level = truth_extra as usize;
    for &f in &options.formats {
        let sets = 1 + options
            .eval_layouts(f)
            .iter()
            .filter(|l| l.is_lossy())
            .count();
        per_level += options.modes.len() * (2 + sets * of_format(f).len());
    }
    let steps = Steps {
        done: AtomicUsize::new(0),
        total: plain.len() + options.levels.len() * per_level,
        progress,
        stop,
    };
    steps.check()?;

    let masked = scene.masked_triangles().len() as u64;
    let mut points = Vec::new();
    let mut renders = 0usize;
    let mut bakes = 0usize;
    let mut camera: Option<Camera> = None;
    let mut reference: Vec<u32> = Vec::new();
    let mut alpha_texels = 0u64;
    for &method in &plain {
        let flat = TraceScene::with_geometry(geometry.clone(), scene, method, None)?;
        let cam = *camera.get_or_insert_with(|| flat.default_camera());
        let memory = flat.memory;
        let frame = frames_of(
            &tracer_device,
            flat,
            &cam,
            options.size,
            options.warmup,
            options.frames,
        )?;
        renders += 1;
        let pixels = frame.first_image.as_deref().unwrap_or(&[]);
        if method == Method::Texture {
            reference = pixels.to_vec();
            alpha_texels = memory.alpha_texels;
        }
        points.push(Point {
            level: None,
            format: None,
            mode: None,
            layout: None,
            method,
            memory_bytes: memory.total(),
            bake_ms: None,
            lookup_ns: None,
            anyhit_per_frame: Some(frame.counters.any_hits),
            frame_ms: Some(frame.summary.median_ms),
            pixel_error: Some(pixel_error(pixels, &reference)),
            microtri_error: None,
            fallbacks_per_frame: Some(frame.counters.fallbacks),
            blend_anyhit_per_frame: Some(frame.counters.layer_any_hits),
            blend_known_per_frame: Some(frame.counters.layer_known),
            microtri_made_unknown: None,
            microtri_forced: None,
            lossy_changed: None,
            micromap_bytes: None,
            method_bytes: memory.total(),
            mean_level: None,
        });
        steps.step(format!("{method} frames"))?;
    }
    let camera = camera.unwrap_or_else(|| Camera::framing(glam::Vec3::ZERO, glam::Vec3::ONE));

    let budget = Duration::from_secs_f64(options.lookup_budget_ms.max(0.0) / 1e3);
    for level in &options.levels {
        let ll = level_label(level);
        let bake = |format, mode| {
            let settings = BakeSettings {
                level: *level,
                format,
                mode,
                ..BakeSettings::default()
            };
            micromaps_for(scene, &settings, &|_, _| {})
        };
        let truth = bake(Format::FourState, Mode::Exact)?;
        bakes += 1;
        if truth_extra {
            steps.step(format!("level {ll}: exact 4-state truth"))?;
        }
        for &format in &options.formats {
            for &mode in &options.modes {
                let here = format!("level {ll}, {}-state {mode:?}", format_states(format));
                let own;
                let b = if (format, mode) == (Format::FourState, Mode::Exact) {
                    &truth
                } else {
                    own = bake(format, mode)?;
                    bakes += 1;
                    &own
                };
                steps.step(format!("{here}: bake"))?;
                let maps = &b.micromaps;
                let mean_level = (!maps.entries.is_empty()).then(|| {
                    maps.entries
                        .iter()
                        .map(|e| e.level.get() as f64)
                        .sum::<f64>()
                        / maps.entries.len() as f64
                });
                let queries = layouts::lookup_points(maps, options.lookups, options.seed);
                let results = options
                    .eval_layouts(format)
                    .into_iter()
                    .map(|l| {
                        steps.check()?;
                        layouts::measure(maps, l, &queries, budget)
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                steps.step(format!("{here}: layouts"))?;

                // State sets: the bake's own (every lossless layout), then each lossy one.
                type Timed = Vec<(Method, Measured)>;
                let mut sets: Vec<(&Micromaps, Accuracy, Timed)> = Vec::new();
                let set_maps = std::iter::once(maps).chain(
                    results
                        .iter()
                        .filter_map(|r| r.lossy.as_ref().map(|l| &l.0)),
                );
                for (k, set) in set_maps.enumerate() {
                    let acc = compare(&truth.micromaps, set)?;
                    let mut measured = Vec::new();
                    for method in of_format(format) {
                        // The blend maps are lossless and the bake's own in every set.
                        let flat = TraceScene::with_effects(
                            geometry.clone(),
                            scene,
                            method,
                            Some(set),
                            Some(&b.blend_micromaps),
                            TraceEffects::of(scene),
                        )?;
                        let method_bytes = flat.memory.total();
                        let frame = frames_of(
                            &tracer_device,
                            flat,
                            &camera,
                            options.size,
                            options.warmup,
                            options.frames,
                        )?;
                        renders += 1;
                        let pixel_error =
                            pixel_error(frame.first_image.as_deref().unwrap_or(&[]), &reference);
                        measured.push((
                            method,
                            Measured {
                                frame,
                                pixel_error,
                                method_bytes,
                            },
                        ));
                        steps.step(format!("{here}: {method} frames, state set {k}"))?;
                    }
                    sets.push((set, acc, measured));
                }

                let total_micro = sets[0].1.total.max(1) as f64;
                let mut lossy_index = 0;
                for r in &results {
                    let set = if r.layout.is_lossy() {
                        lossy_index += 1;
                        &sets[lossy_index]
                    } else {
                        &sets[0]
                    };
                    let acc = set.1;
                    for (method, m) in &set.2 {
                        let fallback = if method.reads_alpha_texels() {
                            alpha_texels
                        } else {
                            0
                        };
                        points.push(Point {
                            level: Some(ll.clone()),
                            format: Some(format_states(format)),
                            mode: Some(mode),
                            layout: Some(r.layout.label()),
                            method: *method,
                            memory_bytes: r.micromap_bytes + 4 * masked + fallback,
                            bake_ms: Some(b.seconds * 1e3),
                            lookup_ns: r.lookup_ns,
                            anyhit_per_frame: Some(m.frame.counters.any_hits),
                            frame_ms: Some(m.frame.summary.median_ms),
                            pixel_error: Some(m.pixel_error),
                            microtri_error: Some(acc.error_fraction()),
                            fallbacks_per_frame: Some(m.frame.counters.fallbacks),
                            blend_anyhit_per_frame: Some(m.frame.counters.layer_any_hits),
                            blend_known_per_frame: Some(m.frame.counters.layer_known),
                            microtri_made_unknown: Some(acc.made_unknown_fraction()),
                            microtri_forced: Some(acc.forced_fraction()),
                            lossy_changed: r.lossy.as_ref().map(|l| l.1 as f64 / total_micro),
                            micromap_bytes: Some(r.micromap_bytes),
                            method_bytes: m.method_bytes,
                            mean_level,
                        });
                    }
                }
            }
        }
    }
    Ok(Report {
        scene: scene.name.clone(),
        triangles: scene.triangles.len(),
        masked_triangles: masked as usize,
        device,
        timing,
        options: options.clone(),
        methods,
        unavailable,
        points,
        renders,
        bakes,
        bvh_builds: crate::trace::bvh::builds_on_this_thread() - builds_before,
        pipelines_compiled: tracer_device.pipelines_compiled(),
        seconds: start.elapsed().as_secs_f64(),
    })
}
