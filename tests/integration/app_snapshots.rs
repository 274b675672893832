//! Snapshot images of the app's views, rendered by egui_kittest on a wgpu adapter (lavapipe on
//! a machine without a GPU). The PNGs are in `tests/snapshots/`; after a deliberate change,
//! rebuild them with `UPDATE_SNAPSHOTS=1 cargo test --test integration app_snapshots::`.
//!
//! Without any adapter the tests skip with a message, unless `OMMSCOPE_REQUIRE_GPU=1`, where
//! they fail.

use egui_kittest::Harness;
use ommscope::app::bake_job::SceneSource;
use ommscope::app::timings::{Sample, TimeSource};
use ommscope::app::{AppCommand, OmmApp, Tab};
use ommscope::micromap::bake::LevelChoice;
use ommscope::micromap::index::Level;
use ommscope::micromap::micromaps::OmmIndex;
use ommscope::trace::Method;
use ommscope::trace::flat::MethodMemory;
use ommscope::trace::layout::Counters;

/// Whether a wgpu adapter exists; without one, skip (or fail when the GPU is required).
fn gpu_or_skip(test: &str) -> bool {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let found = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::default(),
        force_fallback_adapter: false,
        compatible_surface: None,
        apply_limit_buckets: false,
    }));
    match found {
        Ok(_) => true,
        Err(e) => {
            if std::env::var("OMMSCOPE_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("{test}: no wgpu adapter ({e}) and OMMSCOPE_REQUIRE_GPU=1");
            }
            eprintln!(
                "SKIPPED {test}: no wgpu adapter ({e}); install mesa-vulkan-drivers libvulkan1 for the software one"
            );
            false
        }
    }
}

/// The built-in scene baked at level 3, on its first entry with a map, a point picked.
fn app(tab: Tab) -> OmmApp {
    let mut app = OmmApp::default();
    app.scene_panel.settings.level = LevelChoice::Fixed(Level::new(3).unwrap());
    app.frame_timer.hide_numbers = true;
    app.run_command(AppCommand::Open(SceneSource::Named("builtin".to_owned())));
    app.wait_for_job();
    let bake = app.bake.clone().unwrap();
    let entry = bake
        .micromaps
        .entries
        .iter()
        .position(|e| matches!(e.index, OmmIndex::Map(_)))
        .unwrap();
    app.selection
        .select_entry(entry, bake.micromaps.entries[entry].level);
    app.selection.point = Some([0.28, 0.4]);
    app.tab = tab;
    app
}

fn snapshot(name: &str, app: OmmApp, steps: usize) {
    if !gpu_or_skip(name) {
        return;
    }
    let mut harness = Harness::builder()
        .with_size([1280.0, 800.0])
        .wgpu()
        .build_ui_state(|ui, app: &mut OmmApp| app.ui(ui), app);
    harness.step();
    if harness.state().tab == Tab::Render {
        let start = std::time::Instant::now();
        while harness.state().render.shown_method.is_none() {
            harness.step();
            assert!(start.elapsed().as_secs() < 120, "the render never finished");
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
    }
    harness.run();
    for _ in 0..steps {
        harness.state_mut().tree.position += 1;
        harness.run();
    }
    // The bake and render times vary from run to run: hide their lines.
    let bake_time = egui_kittest::kittest::Queryable::query_all_by(&harness, |n| {
        n.value()
            .is_some_and(|v| v.starts_with("baked in") || v.starts_with("tracer:"))
    })
    // A fixed size from the line's corner: the text's own width changes with the numbers
    // (and, on the render's line, the adapter's name).
    .map(|node| {
        let size = match node.value() {
            Some(v) if v.starts_with("tracer:") => egui::vec2(960.0, 20.0),
            _ => egui::vec2(280.0, 36.0),
        };
        egui::Rect::from_min_size(node.rect().min, size)
    })
    .collect::<Vec<_>>();
    for rect in bake_time {
        harness.mask(rect);
    }
    harness.snapshot(name);
}

/// The Timings view over a made-up log (two methods, 40 frames each, fixed times and counts),
/// so the picture does not depend on the machine: the plot, the table, the A/B line.
fn timings_app() -> OmmApp {
    let mut app = app(Tab::Timings);
    let log = &mut app.render.timings;
    for k in 0..80u32 {
        let method = if k % 2 == 0 {
            Method::Texture
        } else {
            Method::RAW4
        };
        let base = if method == Method::Texture {
            30.0
        } else {
            22.0
        };
        log.record(Sample {
            at: k as f64 * 0.1,
            method,
            traversal: ommscope::gpu::ray_query::Traversal::Bvh,
            ms: base + (k % 7) as f64,
            source: TimeSource::GpuTimestamps,
            wall_ms: base + 5.0,
            counters: Counters {
                rays: 25_000,
                any_hits: 4_000,
                fallbacks: if method == Method::RAW4 { 900 } else { 0 },
                texture_tests: if method == Method::RAW4 { 900 } else { 4_000 },
                ..Counters::default()
            },
            pixels: 16_000,
        });
    }
    for (method, alpha) in [(Method::Texture, 344_064), (Method::RAW4, 344_064)] {
        let memory = MethodMemory {
            alpha_texels: alpha,
            micromaps: if method == Method::RAW4 { 548_864 } else { 0 },
            ..MethodMemory::default()
        };
        log.set_memory(method, memory, 120_000);
    }
    app.render.ab.methods = vec![Method::Texture, Method::RAW4];
    app
}

#[test]
fn snapshot_timings() {
    snapshot("app_timings", timings_app(), 0);
}

#[test]
fn snapshot_subdivision() {
    snapshot("app_subdivision", app(Tab::Subdivision), 0);
}

#[test]
fn snapshot_tree() {
    snapshot("app_tree", app(Tab::Tree), 2);
}

#[test]
fn snapshot_side_by_side() {
    snapshot("app_side_by_side", app(Tab::Both), 0);
}

#[test]
fn snapshot_render() {
    snapshot("app_render", app(Tab::Render), 0);
}
