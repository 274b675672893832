//! `ommscope::eval`: the sweep's invariants on a tiny sweep of the built-in scene (levels 2
//! and 3, 48×32 frames, the CPU reference tracer, whose images and counters are the GPU's bit
//! for bit), one GPU run of the same kind, the CSV's shape, and the command's bad input.
//! Timings are outputs here, never asserted.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use super::cli::ommscope;
use ommscope::eval::plots;
use ommscope::eval::{self, CSV_COLUMNS, EvalError, Options, Point, Progress, Report};
use ommscope::gpu::GpuContext;
use ommscope::micromap::bake::{LevelChoice, Mode};
use ommscope::micromap::index::Level;
use ommscope::micromap::state::Format;
use ommscope::micromap::succinct::Layout;
use ommscope::scene::load;
use ommscope::trace::Method;
use ommscope::tracer::Backend;

/// A tiny sweep: levels 2 and 3, 48×32 frames, the CPU tracer (also used by `app_eval`).
pub(crate) fn tiny() -> Options {
    Options {
        levels: vec![
            LevelChoice::Fixed(Level::new(2).unwrap()),
            LevelChoice::Fixed(Level::new(3).unwrap()),
        ],
        budgets: vec![0.05],
        size: (48, 32),
        frames: 1,
        warmup: 0,
        lookups: 256,
        lookup_budget_ms: 1.0,
        tracer: Backend::Cpu,
        ..Options::full()
    }
}

/// The tiny sweep, run once for all the tests here, with the progress reports it made.
fn sweep() -> &'static (Report, usize) {
    static REPORT: OnceLock<(Report, usize)> = OnceLock::new();
    REPORT.get_or_init(|| {
        let scene = load::open("builtin").expect("the built-in scene loads");
        let steps = AtomicUsize::new(0);
        let report = eval::run(&scene, &tiny(), &|_| {
            steps.fetch_add(1, Ordering::Relaxed);
        })
        .expect("the tiny sweep runs");
        (report, steps.into_inner())
    })
}

fn report() -> &'static Report {
    &sweep().0
}

fn micromap_points(r: &Report) -> impl Iterator<Item = &Point> {
    r.points.iter().filter(|p| p.layout.is_some())
}

fn budget_of(layout: &str) -> Option<f64> {
    let (_, pct) = layout.split_once(':')?;
    Some(pct.trim_end_matches('%').parse::<f64>().ok()? / 100.0)
}

/// Every flattening of the sweep shares the scene's one BVH (the sweep runs on the thread
/// that first asks for it, where the build counter is read).
#[test]
fn the_sweep_builds_one_bvh_for_all_its_renders() {
    let r = report();
    assert_eq!(r.bvh_builds, 1, "{} renders", r.renders);
    assert!(
        r.renders > 10,
        "the sweep renders many times: {}",
        r.renders
    );
}

#[test]
fn exact_four_state_points_have_zero_error() {
    let r = report();
    let exact4: Vec<&Point> = micromap_points(r)
        .filter(|p| p.format == Some(4) && p.mode == Some(Mode::Exact))
        .filter(|p| !p.layout.as_deref().unwrap().starts_with("majority"))
        .collect();
    // 2 levels × (raw, the lossless layouts, unknown:5%) × the 4-state micromap methods.
    let methods4 = Method::available()
        .filter(|m| m.micromap_format() == Some(Format::FourState))
        .count();
    assert_eq!(exact4.len(), 2 * (2 + Layout::LOSSLESS.len()) * methods4);
    for p in exact4 {
        assert_eq!(p.pixel_error, Some(0.0), "{p:?}");
        assert_eq!(p.microtri_error, Some(0.0), "{p:?}");
        assert_eq!(p.microtri_forced, Some(0.0), "{p:?}");
    }
    // And the truth against itself made nothing unknown.
    for p in micromap_points(r).filter(|p| {
        p.format == Some(4)
            && p.mode == Some(Mode::Exact)
            && budget_of(p.layout.as_deref().unwrap()).is_none()
    }) {
        assert_eq!(p.microtri_made_unknown, Some(0.0), "{p:?}");
    }
}

#[test]
fn texture_is_the_pixel_reference_and_two_state_can_be_wrong() {
    let r = report();
    let texture = r
        .points
        .iter()
        .find(|p| p.method == Method::Texture)
        .unwrap();
    assert_eq!(texture.pixel_error, Some(0.0));
    // Opaque ignores every alpha test: on the built-in scene's leaves and fence it must differ.
    let opaque = r
        .points
        .iter()
        .find(|p| p.method == Method::Opaque)
        .unwrap();
    assert!(opaque.pixel_error.unwrap() > 0.0);
    // 2-state maps at level 2 guess on mixed micro-triangles: forced ones exist.
    assert!(micromap_points(r).any(|p| p.format == Some(2) && p.microtri_forced.unwrap() > 0.0));
}

#[test]
fn raw_memory_grows_with_level() {
    let r = report();
    for format in [2, 4] {
        for mode in [Mode::Exact, Mode::Sampled] {
            let bytes = |level: &str| {
                micromap_points(r)
                    .find(|p| {
                        p.level.as_deref() == Some(level)
                            && p.format == Some(format)
                            && p.mode == Some(mode)
                            && p.layout.as_deref() == Some("raw")
                    })
                    .and_then(|p| p.micromap_bytes)
                    .expect("a raw point at each level")
            };
            assert!(bytes("3") > bytes("2"), "{format}-state {mode:?}");
        }
    }
}

#[test]
fn lossy_budgets_never_exceed_their_bound() {
    let r = report();
    let mut seen = 0;
    for p in micromap_points(r) {
        let layout = p.layout.as_deref().unwrap();
        let Some(budget) = budget_of(layout) else {
            assert_eq!(p.lossy_changed, None);
            continue;
        };
        seen += 1;
        let changed = p.lossy_changed.expect("lossy points say what they changed");
        assert!(changed <= budget, "{layout}: changed {changed}");
        if p.format == Some(4) && p.mode == Some(Mode::Exact) {
            // Against the exact bake the collapse's count is the error count.
            if layout.starts_with("unknown") {
                assert_eq!(p.microtri_error, Some(0.0));
                assert!(p.microtri_made_unknown.unwrap() <= budget);
            } else {
                assert!(p.microtri_error.unwrap() <= budget);
            }
        }
    }
    assert!(seen > 0, "the sweep has lossy points");
}

#[test]
fn csv_has_the_named_columns_and_one_row_per_point() {
    let r = report();
    let text = eval::csv(r);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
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
    ] {
        assert!(header.contains(&col), "column {col}");
    }
    assert_eq!(header, CSV_COLUMNS);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), r.points.len());
    let at = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for (row, p) in rows.iter().zip(&r.points) {
        assert_eq!(row.len(), header.len());
        assert_eq!(row[at("method")], p.method.to_string());
        assert_eq!(row[at("level")], p.level.as_deref().unwrap_or(""));
        let err: f64 = row[at("pixel_error")].parse().unwrap();
        assert!((0.0..=1.0).contains(&err), "errors are fractions");
    }
}

#[test]
fn every_named_method_is_measured_or_listed_with_a_reason() {
    let r = report();
    for m in Method::ALL {
        let measured = r.points.iter().any(|p| p.method == m);
        let listed = r
            .unavailable
            .iter()
            .any(|u| u.method == m && !u.reason.is_empty());
        assert!(
            measured != listed,
            "{m}: measured {measured}, listed {listed}"
        );
    }
}

#[test]
fn outputs_are_written() {
    let dir = std::env::temp_dir().join(format!("ommscope-eval-out-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let written = eval::write_outputs(report(), &dir).expect("outputs");
    for name in [
        "eval.json",
        "eval.csv",
        "error_vs_memory.png",
        "error_vs_frame_time.png",
        "memory_vs_level.png",
    ] {
        let path = dir.join(name);
        assert!(written.contains(&path), "{name}");
        let bytes = std::fs::read(&path).unwrap();
        if name.ends_with(".png") {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name}");
        }
    }
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("eval.json")).unwrap()).unwrap();
    assert_eq!(
        json["points"].as_array().unwrap().len(),
        report().points.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_options_are_errors() {
    let scene = load::open("builtin").unwrap();
    let mut o = tiny();
    o.budgets = vec![1.5];
    let e = eval::run(&scene, &o, &|_| {}).unwrap_err();
    assert!(e.to_string().contains("1.5"), "{e}");
    let mut o = tiny();
    o.size = (0, 10);
    assert!(eval::run(&scene, &o, &|_| {}).is_err());
}

/// The device, or `None` (with a message) when there is none and CI did not ask for one.
fn gpu_or_skip() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            if std::env::var("OMMSCOPE_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("OMMSCOPE_REQUIRE_GPU=1 but no GPU: {e}");
            }
            eprintln!("SKIPPED: no GPU adapter ({e}); set OMMSCOPE_REQUIRE_GPU=1 to fail instead");
            None
        }
    }
}

#[test]
fn gpu_sweep_matches_the_cpu_counters() {
    let Some(ctx) = gpu_or_skip() else { return };
    drop(ctx);
    let scene = load::open("builtin").unwrap();
    // Two levels: every micromap method renders twice, on the pipeline compiled once.
    let options = Options {
        levels: vec![
            LevelChoice::Fixed(Level::new(2).unwrap()),
            LevelChoice::Fixed(Level::new(3).unwrap()),
        ],
        formats: vec![Format::FourState],
        modes: vec![Mode::Exact],
        layouts: vec![],
        budgets: vec![],
        ..tiny()
    };
    let gpu = eval::run(
        &scene,
        &Options {
            tracer: Backend::Gpu,
            ..options.clone()
        },
        &|_| {},
    )
    .expect("the GPU sweep runs");
    let cpu = eval::run(&scene, &options, &|_| {}).expect("the CPU sweep runs");
    // One pipeline per method, whatever the renders: the device keeps them.
    let methods: std::collections::HashSet<_> = gpu.points.iter().map(|p| p.method).collect();
    assert_eq!(gpu.pipelines_compiled, methods.len());
    assert!(gpu.renders > methods.len(), "{} renders", gpu.renders);
    assert_eq!(cpu.pipelines_compiled, 0);
    assert_eq!((gpu.bvh_builds, cpu.bvh_builds), (1, 1));
    assert_eq!(gpu.points.len(), cpu.points.len());
    for (g, c) in gpu.points.iter().zip(&cpu.points) {
        assert_eq!((g.method, &g.layout), (c.method, &c.layout));
        assert_eq!(g.anyhit_per_frame, c.anyhit_per_frame, "{}", g.method);
        assert_eq!(g.pixel_error, c.pixel_error, "{}", g.method);
        if g.layout.is_some() {
            assert_eq!(g.pixel_error, Some(0.0), "{}", g.method);
        }
    }
}

#[test]
fn a_missing_scene_is_a_clear_error() {
    let out = ommscope(&["eval", "/nonexistent/scene.glb", "--cpu"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot read /nonexistent/scene.glb"), "{err}");
    assert_eq!(err.matches("/nonexistent/scene.glb").count(), 1, "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_bad_out_is_a_clear_error() {
    let file = std::env::temp_dir().join(format!("ommscope-eval-file-{}", std::process::id()));
    std::fs::write(&file, b"not a directory").unwrap();
    let out = ommscope(&["eval", "builtin", "--cpu", "--out", file.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("is a file, not a directory"), "{err}");
    let out = ommscope(&["eval", "--cpu"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs a SCENE"));
    let _ = std::fs::remove_file(file);
}

#[test]
fn a_sweep_cancelled_after_its_first_step_stops_there() {
    let scene = load::open("builtin").unwrap();
    let stop = AtomicBool::new(false);
    let reports = AtomicUsize::new(0);
    let out = eval::run_with_stop(
        &scene,
        &tiny(),
        &|_: &Progress| {
            reports.fetch_add(1, Ordering::Relaxed);
            stop.store(true, Ordering::Relaxed);
        },
        &stop,
    );
    let full_steps = sweep().1;
    match out {
        Err(EvalError::Cancelled { done, total }) => {
            assert_eq!(done, 1, "it stopped at the first step");
            assert_eq!(reports.into_inner(), 1, "no step after the stop");
            assert_eq!(total, full_steps, "the total is the full sweep's steps");
            assert!(total >= 10 * done, "{done} of {total}: not far fewer");
        }
        Ok(r) => panic!(
            "the cancelled sweep ran to the end: {} points",
            r.points.len()
        ),
        Err(e) => panic!("not Cancelled: {e}"),
    }
    // A stop set before the start does no step at all.
    let stop = AtomicBool::new(true);
    let reports = AtomicUsize::new(0);
    let out = eval::run_with_stop(
        &scene,
        &tiny(),
        &|_: &Progress| {
            reports.fetch_add(1, Ordering::Relaxed);
        },
        &stop,
    );
    assert!(
        matches!(out, Err(EvalError::Cancelled { done: 0, .. })),
        "{out:?}"
    );
    assert_eq!(reports.into_inner(), 0);
    let e = EvalError::Cancelled { done: 3, total: 9 }.to_string();
    assert!(e.contains("cancelled after 3 of 9"), "{e}");
}

#[test]
fn the_pngs_are_the_panels_of_sweep_series() {
    let r = report();
    let panels = plots::sweep_series(r);
    // The PNG files, in order, are the panels' files grouped.
    let dir = std::env::temp_dir().join(format!("ommscope-eval-series-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let written = plots::sweep_plots(r, &dir).expect("plots");
    let mut files: Vec<String> = panels.iter().map(|p| p.file.clone()).collect();
    files.dedup();
    let names: Vec<String> = written
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, files);
    let _ = std::fs::remove_dir_all(&dir);
    // And the series follow the points: the 4-state exact raw line has one point per level.
    let raw4 = panels[0]
        .series
        .iter()
        .find(|s| s.name == "4-state exact raw")
        .expect("a 4-state exact raw line");
    assert_eq!(raw4.points.len(), r.options.levels.len());
}

/// `eval --scale` keeps going past a method whose point fails: on a device whose blob bindings
/// are shrunk so that eight of them hold the smaller blobs of a 20-card forest but not the
/// larger (the 4-state methods carry the texture too), exactly the methods whose blob passes
/// the eight bindings are failures, each naming its blob's size, every other method is
/// measured, and the JSON written holds both.
#[test]
fn a_scale_run_records_a_failed_method_and_measures_the_rest() {
    use ommscope::eval::scale::{ScaleOptions, run_scale_on, write_scale_outputs};
    use ommscope::gpu::device::BLOB_PARTS;
    use ommscope::tracer::Device;
    let Some(ctx) = gpu_or_skip() else { return };
    let options = ScaleOptions {
        cards: vec![20],
        size: (32, 24),
        frames: 1,
        warmup: 0,
        ..ScaleOptions::new(false)
    };
    // Each method's blob, from the CPU tracer (which binds nothing).
    let sizes = run_scale_on(&Device::cpu(), &options, &|_| {}).expect("the CPU run");
    assert!(sizes.failures.is_empty(), "{:?}", sizes.failures);
    let blob = |m: Method| {
        sizes
            .points
            .iter()
            .find(|p| p.method == m)
            .unwrap()
            .blob_bytes
    };
    let least = sizes.points.iter().map(|p| p.blob_bytes).min().unwrap();
    let shift = (2..30)
        .find(|&s| (4 * (BLOB_PARTS as u64)) << s >= least)
        .unwrap();
    let room = (4 * (BLOB_PARTS as u64)) << shift;
    let too_large: Vec<Method> = sizes
        .points
        .iter()
        .filter(|p| p.blob_bytes > room)
        .map(|p| p.method)
        .collect();
    assert!(!too_large.is_empty(), "every blob fits {room} bytes");

    let device = Device::gpu(ctx.with_blob_part_shift(shift)).unwrap();
    let report = run_scale_on(&device, &options, &|_| {}).expect("the run goes on");
    let failed: Vec<Method> = report.failures.iter().map(|f| f.method).collect();
    assert_eq!(
        failed, too_large,
        "failures within {room} bytes of bindings"
    );
    for f in &report.failures {
        let bytes = blob(f.method).to_string();
        assert!(
            f.error.contains("blob") && f.error.contains(&bytes),
            "{}: {}",
            f.method,
            f.error
        );
    }
    let measured: Vec<Method> = report.points.iter().map(|p| p.method).collect();
    let rest: Vec<Method> = sizes
        .points
        .iter()
        .map(|p| p.method)
        .filter(|m| !too_large.contains(m))
        .collect();
    assert_eq!(measured, rest);
    assert!(report.points.iter().all(|p| p.frame_ms > 0.0));

    let dir = std::env::temp_dir().join(format!("ommscope-scale-failures-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    write_scale_outputs(&report, &dir).expect("writes");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("scale.json")).unwrap()).unwrap();
    assert_eq!(json["failures"].as_array().unwrap().len(), too_large.len());
    assert_eq!(json["points"].as_array().unwrap().len(), rest.len());
    let _ = std::fs::remove_dir_all(&dir);
}
