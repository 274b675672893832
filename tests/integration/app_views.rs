//! The app's behaviour, headless (egui_kittest without a renderer: no display): clicks in the
//! subdivision view, stepping the tree view, errors shown in the window, the live render's
//! method and traversal switches, A/B mode and the Timings view.
//!
//! The render view traces on the wgpu tracer when an adapter opens (lavapipe here) and falls
//! back to the CPU reference tracer otherwise; with `OMMSCOPE_REQUIRE_GPU=1` (CI) the render
//! tests fail instead of falling back.
//!
//! The `rq_` tests are about the traversal switch: without ray query (Debian's Mesa 22.3) the
//! driver's traversal is disabled with the reason; with it (Mesa 25 lavapipe, `.ci/mesa25.sh`,
//! which sets `OMMSCOPE_REQUIRE_RAY_QUERY=1`) the render thread draws through it.

use std::sync::Arc;

use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use ommscope::app::bake_job::SceneSource;
use ommscope::app::render_view::traversal_label;
use ommscope::app::timings::Series;
use ommscope::app::timings_view::bytes;
use ommscope::app::{AppCommand, OmmApp, Tab};
use ommscope::gpu::GpuContext;
use ommscope::gpu::ray_query::Traversal;
use ommscope::micromap::bake::LevelChoice;
use ommscope::micromap::index::{Level, Variant, uv2index};
use ommscope::micromap::micromaps::OmmIndex;
use ommscope::micromap::succinct::{OpacityTree, Talk};
use ommscope::trace::layout::Counters;
use ommscope::trace::{Method, TraceScene};
use ommscope::tracer::Backend;

/// The app on the built-in scene, baked at a fixed level (quick), bake finished.
fn baked_app(level: u32) -> OmmApp {
    let mut app = OmmApp::default();
    app.scene_panel.settings.level = LevelChoice::Fixed(Level::new(level).unwrap());
    app.frame_timer.hide_numbers = true;
    app.run_command(AppCommand::Open(SceneSource::Named("builtin".to_owned())));
    app.wait_for_job();
    assert!(app.errors.is_empty(), "{:?}", app.errors);
    assert!(app.bake.is_some());
    app
}

fn harness(app: OmmApp) -> Harness<'static, OmmApp> {
    Harness::builder()
        .with_size([1280.0, 800.0])
        .build_ui_state(|ui, app: &mut OmmApp| app.ui(ui), app)
}

fn click(harness: &mut Harness<'_, OmmApp>, pos: egui::Pos2) {
    harness.event(egui::Event::PointerMoved(pos));
    harness.step();
    for pressed in [true, false] {
        harness.event(egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::default(),
        });
        harness.step();
    }
    harness.run();
}

/// Clicks the centre of pixel `(x, y)` of a `[w, h]` render drawn in `rect`; the app after.
fn click_pixel<'h>(
    harness: &'h mut Harness<'_, OmmApp>,
    rect: egui::Rect,
    [w, h]: [u32; 2],
    (x, y): (u32, u32),
) -> &'h OmmApp {
    let at = egui::pos2(
        rect.left() + (x as f32 + 0.5) / w as f32 * rect.width(),
        rect.top() + (y as f32 + 0.5) / h as f32 * rect.height(),
    );
    click(harness, at);
    harness.state()
}

fn has_text(harness: &Harness<'_, OmmApp>, text: &str) -> bool {
    harness.query_all_by_value(text).next().is_some()
        || harness.query_all_by_label(text).next().is_some()
        || harness
            .root()
            .children_recursive()
            .any(|n| n.accesskit_node().value().as_deref() == Some(text))
}

#[test]
fn clicking_a_point_shows_the_exact_index() {
    let mut harness = harness(baked_app(2));
    harness.run();
    let canvas = harness
        .state()
        .subdivision
        .canvas
        .expect("the canvas was drawn");
    // The talk's example point: (0.28, 0.4) is micro-triangle 5 at level 2 (M, M).
    click(&mut harness, canvas.to_screen([0.28, 0.4]));
    let state = harness.state();
    let [u, v] = state.selection.point.expect("a point is selected");
    assert!(
        (u - 0.28).abs() < 0.01 && (v - 0.4).abs() < 0.01,
        "({u}, {v})"
    );
    let level = state.selection.level;
    assert_eq!(
        level.get(),
        2,
        "the shown level follows the fixed bake level"
    );
    let expected = uv2index(Variant::Exact, u, v, level).unwrap();
    assert_eq!(expected, 5);
    let text = format!("index at level 2: {expected}");
    assert!(has_text(&harness, &text), "no label '{text}'");
    assert!(has_text(&harness, "path: MM"), "no path label");

    // Another point, somewhere else: the label follows.
    click(&mut harness, canvas.to_screen([0.8, 0.1]));
    let [u, v] = harness.state().selection.point.unwrap();
    let expected = uv2index(Variant::Exact, u, v, Level::new(2).unwrap()).unwrap();
    assert_eq!(expected, 10);
    assert!(has_text(&harness, &format!("index at level 2: {expected}")));
}

#[test]
fn typed_coordinates_select_the_point() {
    let mut app = baked_app(3);
    app.selection.point = Some([0.1, 0.7]);
    let mut harness = harness(app);
    harness.run();
    let expected = uv2index(Variant::Exact, 0.1, 0.7, Level::new(3).unwrap()).unwrap();
    assert!(has_text(&harness, &format!("index at level 3: {expected}")));
}

#[test]
fn stepping_the_tree_reaches_the_lookup() {
    let mut app = baked_app(4);
    app.tab = Tab::Tree;
    let bake = app.bake.clone().unwrap();
    // Select the first entry with a map, and a point on it.
    let entry = bake
        .micromaps
        .entries
        .iter()
        .position(|e| matches!(e.index, OmmIndex::Map(_)))
        .expect("the built-in scene has a non-uniform map");
    let level = bake.micromaps.entries[entry].level;
    app.selection.select_entry(entry, level);
    let point = [0.3, 0.45];
    app.selection.point = Some(point);
    let mut harness = harness(app);
    harness.run();

    let OmmIndex::Map(m) = bake.micromaps.entries[entry].index else {
        unreachable!()
    };
    let map = &bake.micromaps.maps[m as usize];
    let talk = Talk::build(&map.states(), map.level(), map.format()).unwrap();
    let expected = talk.lookup(point[0], point[1]).unwrap();
    let index = uv2index(Variant::Exact, point[0], point[1], map.level()).unwrap();
    assert_eq!(
        Some(expected),
        map.get(index),
        "the tree agrees with the raw map"
    );
    let trace = talk.trace(point[0], point[1]).unwrap();

    // Step forward one step at a time until the button is disabled.
    let mut steps = 0;
    while !has_text(&harness, &format!("result: {expected}")) {
        harness.get_by_label("forward >").click();
        harness.run();
        steps += 1;
        assert!(steps <= trace.steps.len() + 1, "stepping does not end");
        if steps <= trace.steps.len() {
            let s = &trace.steps[steps - 1];
            let text = format!(
                "step {steps}: depth {}, t = {}, d = {}, child digit {}",
                s.depth, s.t, s.d, s.digit
            );
            assert!(has_text(&harness, &text), "no '{text}'");
        }
    }
    assert_eq!(steps, trace.steps.len() + 1);
    assert_eq!(harness.state().tree.position, steps);

    // Back one step, then run to the end.
    harness.get_by_label("< back").click();
    harness.run();
    assert!(!has_text(&harness, &format!("result: {expected}")));
    harness.get_by_label("run to end >>").click();
    harness.run();
    assert!(has_text(&harness, &format!("result: {expected}")));
}

#[test]
fn a_bad_file_shows_an_error_in_the_window() {
    let dir = std::env::temp_dir().join(format!("ommscope-app-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("broken.gltf");
    std::fs::write(&bad, b"{ this is not json").unwrap();
    let mut app = baked_app(2);
    app.run_command(AppCommand::Open(SceneSource::Path(bad.clone())));
    app.wait_for_job();
    let mut harness = harness(app);
    harness.run();
    let shown = harness
        .root()
        .children_recursive()
        .filter_map(|n| n.accesskit_node().value())
        .any(|t| t.starts_with("error: ") && t.contains("broken.gltf"));
    assert!(shown, "no error label naming the file");
    // The old scene stays.
    assert!(harness.state().bake.is_some());

    // A missing file too, and dismissing it.
    harness
        .state_mut()
        .run_command(AppCommand::Open(SceneSource::Path(dir.join("missing.glb"))));
    harness.state_mut().wait_for_job();
    harness.run();
    assert_eq!(harness.state().errors.len(), 2);
    harness.get_all_by_label("dismiss").next().unwrap().click();
    harness.run();
    assert_eq!(harness.state().errors.len(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_bake_runs_in_the_background() {
    // Frames keep coming while a bake runs; its result shows up when it ends.
    let mut app = OmmApp::default();
    app.scene_panel.settings.level = LevelChoice::Fixed(Level::new(6).unwrap());
    app.run_command(AppCommand::Open(SceneSource::Named("builtin".to_owned())));
    let mut harness = harness(app);
    let start = std::time::Instant::now();
    while harness.state().bake.is_none() {
        harness.step();
        assert!(start.elapsed().as_secs() < 120, "the bake never finished");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    assert!(harness.state().frame_timer.frames > 1);
    assert!(harness.state().selection.entry.is_some());
}

/// Steps the harness until `done` holds (the render worker answers on its own thread).
fn step_until(harness: &mut Harness<'_, OmmApp>, what: &str, done: impl Fn(&OmmApp) -> bool) {
    let start = std::time::Instant::now();
    while !done(harness.state()) {
        harness.step();
        assert!(start.elapsed().as_secs() < 180, "{what}: timed out");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// After a frame: the GPU tracer ran, or (no adapter, and CI did not require one) the CPU one
/// took over with the reason shown.
fn check_tracer(app: &OmmApp) -> Backend {
    let require = std::env::var("OMMSCOPE_REQUIRE_GPU").as_deref() == Ok("1");
    match &app.render.gpu_error {
        Some(e) if require => panic!("OMMSCOPE_REQUIRE_GPU=1 but the GPU tracer failed: {e}"),
        Some(e) => {
            eprintln!("no GPU tracer ({e}): the CPU reference tracer rendered instead");
            assert_eq!(app.render.shown_tracer, Some(Backend::Cpu));
            Backend::Cpu
        }
        None => {
            assert_eq!(app.render.shown_tracer, Some(Backend::Gpu));
            Backend::Gpu
        }
    }
}

#[test]
fn switching_the_method_changes_the_renderer() {
    let mut app = baked_app(3);
    app.tab = Tab::Render;
    app.render.size = [160, 100];
    let mut harness = harness(app);
    harness.run_steps(2);
    assert_eq!(harness.state().render.method, Method::RAW4);
    step_until(&mut harness, "the first frame", |a| {
        a.render.shown_method == Some(Method::RAW4)
    });
    let tracer = check_tracer(harness.state());

    harness.get_by_label("texture").click();
    harness.run_steps(2);
    assert_eq!(harness.state().render.method, Method::Texture);
    // `shown_method` is the method compiled into the pipeline that traced the image shown.
    step_until(&mut harness, "the texture frame", |a| {
        a.render.shown_method == Some(Method::Texture)
    });
    assert_eq!(harness.state().render.shown_tracer, Some(tracer));

    // raw2 needs a 2-state bake; the hardware methods (and anything else the build cannot
    // trace) are disabled: clicking them picks nothing.
    let mut disabled = vec!["raw2".to_owned()];
    disabled.extend(
        Method::ALL
            .into_iter()
            .filter(|m| m.check().is_err())
            .map(|m| m.name()),
    );
    assert!(disabled.iter().any(|n| n == "fast-trace"));
    for name in disabled {
        harness.get_by_label(&name).click();
        harness.run_steps(2);
        assert_eq!(harness.state().render.method, Method::Texture, "{name}");
    }

    // The CPU reference tracer, asked for, draws the same method.
    harness.get_by_label("CPU reference").click();
    harness.run_steps(2);
    harness.get_by_label("bitmask").click();
    step_until(&mut harness, "the CPU bitmask frame", |a| {
        a.render.shown_method == Some(Method::Bitmask)
    });
    assert_eq!(harness.state().render.shown_tracer, Some(Backend::Cpu));
}

/// The counters the CPU reference tracer gives for `method` at the render view's camera and
/// size, and the bytes the method reads.
fn reference(app: &OmmApp, method: Method) -> (Counters, u64) {
    let scene = app.scene.as_ref().unwrap();
    let bake = app.bake.as_ref().unwrap();
    let flat = TraceScene::new(scene, method, Some(&bake.micromaps)).unwrap();
    let camera = app.render.camera.camera(scene).unwrap();
    let [w, h] = app.render.size;
    let frame = flat.frame(&camera, w, h).unwrap();
    (flat.render_cpu(&frame).1, flat.memory.total())
}

/// A/B over texture and raw4 on the built-in scene until both have `frames` samples.
fn ab_app(frames: usize) -> Harness<'static, OmmApp> {
    let mut app = baked_app(3);
    app.tab = Tab::Timings;
    app.render.size = [160, 100];
    app.render.ab.methods = vec![Method::Texture, Method::RAW4];
    app.render.ab.enabled = true;
    let mut harness = harness(app);
    step_until(&mut harness, "A/B frames", |a| {
        let log = &a.render.timings;
        [Method::Texture, Method::RAW4]
            .iter()
            .all(|m| log.stats(*m).is_some_and(|s| s.frames >= frames))
    });
    harness.state_mut().render.ab.enabled = false;
    // Let the frame in flight land.
    step_until(&mut harness, "the last A/B frame", |a| !a.render.busy());
    harness.run();
    harness
}

#[test]
fn ab_mode_alternates_methods_and_records_both() {
    let harness = ab_app(3);
    let app = harness.state();
    check_tracer(app);
    let samples: Vec<_> = app.render.timings.samples.iter().copied().collect();
    assert!(samples.len() >= 6);
    // Frame by frame: never the same method twice in a row.
    for pair in samples.windows(2) {
        assert_ne!(pair[0].method, pair[1].method, "{samples:?}");
    }
    // Every frame of a method saw the same camera, so the same counts: the reference's.
    for method in [Method::Texture, Method::RAW4] {
        let (want, _) = reference(app, method);
        for s in samples.iter().filter(|s| s.method == method) {
            assert_eq!(s.counters, want, "{method}");
            assert!(s.ms > 0.0 && s.ms.is_finite(), "{method}: {} ms", s.ms);
        }
    }
    // raw4 skips the texture on known micro-triangles: fewer texture tests than texture.
    let (t, r) = (
        reference(app, Method::Texture).0,
        reference(app, Method::RAW4).0,
    );
    assert!(r.texture_tests < t.texture_tests, "{r:?} vs {t:?}");
}

#[test]
fn the_timings_view_shows_per_method_rows_with_counts() {
    let harness = ab_app(2);
    // A label's text shows up twice in a row: on the label and on its text run.
    let values: Vec<String> = harness
        .root()
        .children_recursive()
        .filter_map(|n| n.accesskit_node().value())
        .collect();
    for method in [Method::Texture, Method::RAW4] {
        let (counters, memory) = reference(harness.state(), method);
        let want: Vec<String> = [
            counters.rays,
            counters.any_hits,
            counters.fallbacks,
            counters.texture_tests,
        ]
        .iter()
        .map(|c| c.to_string())
        .chain([bytes(memory)])
        .flat_map(|v| [v.clone(), v])
        .collect();
        // method · traversal, frames, median, p95, outliers, fastest, wall median, then the
        // counts and bytes.
        let label = Series::from(method).label();
        let row = values
            .windows(24)
            .find(|w| w[0] == label && w[1] == label && w[14..24] == want[..]);
        assert!(
            row.is_some(),
            "no row '{method}' with counts {want:?} in {values:?}"
        );
    }
    assert!(
        values.iter().any(|v| v.starts_with("frame times: ")),
        "the time source is not named"
    );
}

#[test]
fn the_overlay_checkbox_draws_the_any_hit_overlay_untimed() {
    use ommscope::gpu::trace::View;
    let mut app = baked_app(3);
    app.tab = Tab::Render;
    app.render.size = [160, 100];
    let mut harness = harness(app);
    step_until(&mut harness, "the shaded frame", |a| {
        a.render.shown_view == Some(View::Shaded)
    });
    let timed = harness.state().render.timings.samples.len();
    assert!(timed >= 1, "the shaded frame was timed");
    harness.get_by_label("OMM overlay").click();
    step_until(&mut harness, "the overlay frame", |a| {
        a.render.shown_view == Some(View::OmmStates)
    });
    check_tracer(harness.state());
    // No shadow rays in the overlay: its frames are not comparable, so not timed.
    assert_eq!(harness.state().render.timings.samples.len(), timed);
    assert!(has_text(&harness, "unknown: texture fallback"), "no legend");
}

#[test]
fn clicking_a_pixel_selects_the_triangle_and_point_hit() {
    use ommscope::app::render_view::pick;
    let mut app = baked_app(3);
    app.tab = Tab::Render;
    app.render.size = [160, 100];
    let mut harness = harness(app);
    step_until(&mut harness, "the first frame", |a| {
        a.render.shown_method.is_some()
    });
    harness.run();
    let app = harness.state();
    let rect = app.render_view.image_rect.expect("the image was drawn");
    let bake = app.bake.clone().unwrap();
    // What the image shown was traced from: a click replays its pixel with the same method.
    let (flat, camera) = app.render.shown_frame.clone().expect("a frame is shown");
    assert_eq!(Some(flat.method), app.render.shown_method);
    // A pixel whose hit (with the drawn method) is a masked triangle other than the selected one.
    let selected = app.selection.entry;
    let [w, h] = app.render.size;
    let (x, y, tri, u, v) = (0..h)
        .step_by(3)
        .flat_map(|y| (0..w).step_by(3).map(move |x| (x, y)))
        .find_map(|(x, y)| {
            let (tri, u, v) = pick(&flat, &camera, [w, h], x, y)?;
            let e = bake
                .micromaps
                .entries
                .iter()
                .position(|e| e.triangle == tri)?;
            (Some(e) != selected).then_some((x, y, tri, u, v))
        })
        .expect("some pixel shows a masked triangle");
    let app = click_pixel(&mut harness, rect, [w, h], (x, y));
    let entry = app.selection.entry.expect("an entry is selected");
    assert_eq!(bake.micromaps.entries[entry].triangle, tri);
    let [su, sv] = app.selection.point.expect("a point is selected");
    assert!(
        (su - u).abs() < 1e-6 && (sv - v).abs() < 1e-6,
        "({su}, {sv}) vs ({u}, {v})"
    );
}

fn require_ray_query() -> bool {
    std::env::var("OMMSCOPE_REQUIRE_RAY_QUERY").as_deref() == Ok("1")
}

/// Whether the device the render thread opens ([`GpuContext::new`]) has ray queries; `None`
/// when no adapter opens.
fn device_ray_query() -> Option<bool> {
    GpuContext::new().ok().map(|c| c.ray_query())
}

fn is_disabled(harness: &Harness<'_, OmmApp>, label: &str) -> bool {
    harness.get_by_label(label).accesskit_node().is_disabled()
}

#[test]
fn rq_option_is_disabled_without_ray_query() {
    if device_ray_query() == Some(true) {
        eprintln!(
            "SKIPPED: the adapter has ray query (rq_traversal_draws_through_the_driver tests it)"
        );
        return;
    }
    let rq = traversal_label(Traversal::Rq);
    let mut app = baked_app(3);
    app.tab = Tab::Render;
    app.render.size = [160, 100];
    // Chosen programmatically before the device is known: the render thread answers with an
    // error that names the missing feature, the app goes on.
    app.render.traversal = Traversal::Rq;
    let mut harness = harness(app);
    step_until(&mut harness, "the ray-query answer", |a| {
        a.render.ray_query.is_some() || a.render.gpu_error.is_some()
    });
    harness.run();
    let app = harness.state();
    let shown: Vec<String> = harness
        .root()
        .children_recursive()
        .filter_map(|n| n.accesskit_node().value())
        .collect();
    match &app.render.gpu_error {
        Some(e) => {
            // No adapter at all: the CPU tracer took over, and it walks our BVH only.
            assert!(
                !std::env::var("OMMSCOPE_REQUIRE_GPU").is_ok_and(|v| v == "1"),
                "OMMSCOPE_REQUIRE_GPU=1 but the GPU tracer failed: {e}"
            );
            assert_eq!(app.render.tracer, Backend::Cpu);
            let why = app.render.traversal_unavailable(Traversal::Rq).unwrap();
            assert!(why.contains("CPU reference tracer"), "{why}");
        }
        None => {
            assert_eq!(app.render.ray_query, Some(false));
            let error = app.render.error().expect("the rq frame failed");
            assert!(
                error.starts_with("raw4 · rq on wgpu: ")
                    && error.contains("EXPERIMENTAL_RAY_QUERY"),
                "{error}"
            );
            assert!(
                shown.iter().any(|t| t == error),
                "the error is not shown: {shown:?}"
            );
            let why = app.render.traversal_unavailable(Traversal::Rq).unwrap();
            assert!(why.contains("EXPERIMENTAL_RAY_QUERY"), "{why}");
            let warn = format!("{rq}: {why}");
            assert!(shown.contains(&warn), "no '{warn}' in {shown:?}");
            assert!(
                app.render.timings.samples.is_empty(),
                "an rq frame was timed"
            );
        }
    }
    // The option is disabled: clicking it picks nothing; our BVH draws again.
    assert!(is_disabled(&harness, rq), "'{rq}' is enabled");
    assert!(!is_disabled(&harness, traversal_label(Traversal::Bvh)));
    harness
        .get_by_label(traversal_label(Traversal::Bvh))
        .click();
    harness.run_steps(2);
    assert_eq!(harness.state().render.traversal, Traversal::Bvh);
    step_until(&mut harness, "the BVH frame", |a| {
        a.render.shown_traversal == Some(Traversal::Bvh) && !a.render.timings.samples.is_empty()
    });
    assert!(harness.state().render.error().is_none());
    harness.get_by_label(rq).click();
    harness.run_steps(2);
    assert_eq!(harness.state().render.traversal, Traversal::Bvh);
    // A/B cannot pick it either.
    harness.state_mut().tab = Tab::Timings;
    harness.run();
    assert!(is_disabled(&harness, &format!("A/B {rq}")));
}

#[test]
fn rq_traversal_draws_through_the_driver() {
    match device_ray_query() {
        Some(true) => {}
        other => {
            let why = match other {
                Some(_) => "the adapter has no EXPERIMENTAL_RAY_QUERY",
                None => "no GPU adapter",
            };
            if require_ray_query() {
                panic!("OMMSCOPE_REQUIRE_RAY_QUERY=1 but {why}");
            }
            eprintln!("SKIPPED: {why}; run .ci/mesa25.sh (Mesa 25 lavapipe)");
            return;
        }
    }
    let rq = traversal_label(Traversal::Rq);
    let mut app = baked_app(3);
    app.tab = Tab::Render;
    app.render.size = [160, 100];
    let mut harness = harness(app);
    step_until(&mut harness, "the BVH frame", |a| {
        a.render.shown_traversal == Some(Traversal::Bvh)
    });
    harness.run();
    assert_eq!(harness.state().render.ray_query, Some(true));
    assert!(!is_disabled(&harness, rq), "'{rq}' is disabled");
    harness.get_by_label(rq).click();
    harness.run_steps(2);
    assert_eq!(harness.state().render.traversal, Traversal::Rq);
    step_until(&mut harness, "the rq frame", |a| {
        a.render.shown_traversal == Some(Traversal::Rq)
    });
    let app = harness.state();
    assert!(app.render.error().is_none(), "{:?}", app.render.error());
    assert_eq!(app.render.shown_tracer, Some(Backend::Gpu));
    let rq_raw4 = Series::new(Method::RAW4, Traversal::Rq);
    let s = app.render.timings.stats(rq_raw4).expect("an rq sample");
    eprintln!(
        "{} on {:?}: {} frame(s), median {:.2} ms",
        s.series().label(),
        app.render.adapter,
        s.frames,
        s.median_ms
    );
    // The driver's traversal traces the same rays as the CPU reference.
    assert_eq!(s.rays, reference(app, Method::RAW4).0.rays as f64);

    // A/B: raw4 on both traversals, in turn.
    {
        let render = &mut harness.state_mut().render;
        render.timings.clear();
        render.ab.methods = vec![Method::RAW4];
        render.ab.traversals = vec![Traversal::Bvh, Traversal::Rq];
        render.ab.enabled = true;
    }
    harness.state_mut().tab = Tab::Timings;
    step_until(&mut harness, "A/B frames on both traversals", |a| {
        let log = &a.render.timings;
        [Method::RAW4.into(), rq_raw4]
            .iter()
            .all(|k: &Series| log.stats(*k).is_some_and(|s| s.frames >= 2))
    });
    harness.state_mut().render.ab.enabled = false;
    step_until(&mut harness, "the last A/B frame", |a| !a.render.busy());
    harness.run();
    let samples: Vec<_> = harness
        .state()
        .render
        .timings
        .samples
        .iter()
        .copied()
        .collect();
    for pair in samples.windows(2) {
        assert_ne!(pair[0].traversal, pair[1].traversal, "{samples:?}");
    }
    let values: Vec<String> = harness
        .root()
        .children_recursive()
        .filter_map(|n| n.accesskit_node().value())
        .collect();
    for label in ["raw4 · bvh", "raw4 · rq"] {
        assert!(
            values.iter().any(|v| v == label),
            "no row '{label}' in {values:?}"
        );
    }
    let ratio = values
        .iter()
        .find(|v| v.starts_with("A/B, median against raw4 · bvh (= 1): raw4 · rq "))
        .unwrap_or_else(|| panic!("no A/B ratio line in {values:?}"));
    eprintln!("{ratio}");
}

/// The window's device (eframe opens it with `app_bridge::device_descriptor`) has ray
/// queries where the adapter offers them, and the render view traces through the driver's
/// BVH on it.
#[test]
fn rq_on_the_windows_device() {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::from_env().unwrap_or_default(),
        force_fallback_adapter: false,
        compatible_surface: None,
        apply_limit_buckets: false,
    }));
    let offered = adapter.as_ref().is_ok_and(|a| {
        a.features()
            .contains(wgpu::Features::EXPERIMENTAL_RAY_QUERY)
    });
    if !offered {
        if require_ray_query() {
            panic!("OMMSCOPE_REQUIRE_RAY_QUERY=1 but the adapter offers no ray query");
        }
        eprintln!("SKIPPED: no adapter with EXPERIMENTAL_RAY_QUERY; run .ci/mesa25.sh");
        return;
    }
    let adapter = adapter.unwrap();
    let descriptor =
        ommscope::gpu::app_bridge::device_descriptor(&adapter, wgpu::DeviceDescriptor::default());
    assert!(
        descriptor
            .required_features
            .contains(wgpu::Features::EXPERIMENTAL_RAY_QUERY)
    );
    let (device, queue) =
        pollster::block_on(adapter.request_device(&descriptor)).expect("the device opens");
    let shared = GpuContext::from_shared(&adapter, device, queue);
    assert!(shared.ray_query());

    let mut app = baked_app(3);
    app.tab = Tab::Render;
    app.render.size = [160, 100];
    app.render.shared_gpu = Some(shared);
    app.render.share_device = true;
    app.render.traversal = Traversal::Rq;
    let mut harness = harness(app);
    step_until(&mut harness, "the rq frame on the window's device", |a| {
        a.render.shown_traversal == Some(Traversal::Rq) || a.render.error().is_some()
    });
    let render = &harness.state().render;
    assert_eq!(render.error(), None);
    assert_eq!(render.ray_query, Some(true));
    assert!(
        render
            .timings
            .stats(Series::new(Method::RAW4, Traversal::Rq))
            .is_some()
    );
}

#[test]
fn the_app_loads_scenes_under_the_limits_it_was_started_with() {
    // `ommscope --max-triangles 100`: the built-in scene's 790 triangles are refused, the error
    // shown names the limit's flag, and nothing is loaded.
    let mut app = OmmApp::default();
    app.limits = ommscope::scene::load::LoadLimits {
        max_triangles: 100,
        ..Default::default()
    };
    app.run_command(AppCommand::Open(SceneSource::Named("builtin".to_owned())));
    app.wait_for_job();
    assert!(app.scene.is_none());
    assert_eq!(app.errors.len(), 1, "{:?}", app.errors);
    assert!(
        app.errors[0].contains("790 triangles") && app.errors[0].contains("--max-triangles"),
        "{:?}",
        app.errors
    );
    // The defaults let it through.
    app.limits = Default::default();
    app.run_command(AppCommand::Open(SceneSource::Named("builtin".to_owned())));
    app.wait_for_job();
    assert!(app.scene.is_some());
}

#[test]
fn changing_level_or_format_does_not_prepare_the_textures_again() {
    // The first bake builds each masked material's square grid; rebakes at another level and
    // format reuse them (the same preparation, no grid built again), and give what a fresh
    // bake gives.
    let mut app = baked_app(3);
    let prepared = app.prepared.clone().expect("kept after the load");
    let built = prepared.grids_built();
    assert!(built >= 1, "the builtin's masked textures got grids");
    let mut settings = app.scene_panel.settings;
    settings.level = LevelChoice::Fixed(Level::new(5).unwrap());
    settings.format = ommscope::micromap::state::Format::TwoState;
    app.run_command(AppCommand::BakeWith(settings));
    app.wait_for_job();
    let again = app.prepared.clone().unwrap();
    assert!(Arc::ptr_eq(&prepared, &again), "the same preparation");
    assert_eq!(again.grids_built(), built, "no grid built again");
    let bake = app.bake.clone().unwrap();
    let scene = app.scene.clone().unwrap();
    let fresh = ommscope::scene::bake::bake_scene(&scene, &settings, &|_, _| {}).unwrap();
    assert_eq!(bake.micromaps, fresh.micromaps);
}

/// A/B images: with the difference on, the Render view shows where two methods' images of the
/// same frame differ, with the count; the count is the CPU reference's; clicking a differing
/// pixel selects the triangle A hit there.
#[test]
fn ab_difference_counts_the_pixels_that_differ_and_clicks_select() {
    use ommscope::app::render_view::pick;
    let mut app = baked_app(3);
    app.tab = Tab::Render;
    app.render.size = [120, 80];
    app.render.ab.methods = vec![Method::Texture, Method::Opaque];
    app.render.ab.enabled = true;
    app.render.ab.show_difference = true;
    let mut harness = harness(app);
    step_until(&mut harness, "both A/B images of one frame", |a| {
        a.render.ab_difference.is_some()
    });
    harness.state_mut().render.continuous = false;
    harness.state_mut().render.ab.enabled = false;
    step_until(&mut harness, "the last A/B frame", |a| !a.render.busy());
    harness.state_mut().render.ab.enabled = true;
    harness.run();
    let app = harness.state();
    let (a, b, diff) = app.render.ab_difference.clone().unwrap();
    assert_eq!(
        (a, b),
        (Series::from(Method::Texture), Series::from(Method::Opaque))
    );
    let (scene, bake) = (app.scene.clone().unwrap(), app.bake.clone().unwrap());
    let camera = app.render.camera.camera(&scene).unwrap();
    let [w, h] = app.render.size;
    let image = |m: Method| {
        let flat = TraceScene::new(&scene, m, Some(&bake.micromaps)).unwrap();
        let frame = flat.frame(&camera, w, h).unwrap();
        (flat.render_cpu(&frame).0, flat)
    };
    let ((ta, texture), (tb, _)) = (image(Method::Texture), image(Method::Opaque));
    let differing: Vec<usize> = (0..ta.len()).filter(|&k| ta[k] != tb[k]).collect();
    assert!(!differing.is_empty(), "the alpha test changes the image");
    assert_eq!((diff.differing, diff.total), (differing.len(), ta.len()));
    let shown = format!("{} against {}: {}", b.label(), a.label(), diff.label());
    assert!(has_text(&harness, &shown), "the count is shown: {shown}");
    // Click a differing pixel whose texture hit is a masked triangle with a map.
    let rect = app.render_view.image_rect.expect("the image was drawn");
    let (x, y, tri) = differing
        .iter()
        .map(|&k| (k as u32 % w, k as u32 / w))
        .find_map(|(x, y)| {
            let (tri, _, _) = pick(&texture, &camera, [w, h], x, y)?;
            bake.micromaps
                .entries
                .iter()
                .any(|e| e.triangle == tri)
                .then_some((x, y, tri))
        })
        .expect("a differing pixel shows a masked triangle under texture");
    let app = click_pixel(&mut harness, rect, [w, h], (x, y));
    let entry = app.selection.entry.expect("an entry is selected");
    assert_eq!(bake.micromaps.entries[entry].triangle, tri);
}

/// The effects switches reach the tracer: unticking "scene's effects" and then "alpha-test"
/// traces the built-in scene with no effect at all (a pipeline without the alpha test, so no
/// any-hit runs), and ticking it back restores what the scene calls for.
#[test]
fn the_effects_switches_pick_what_the_tracer_simulates() {
    use ommscope::trace::TraceEffects;
    let mut app = baked_app(3);
    app.tab = Tab::Render;
    app.render.size = [160, 100];
    let mut harness = harness(app);
    let shown_effects = |a: &OmmApp| a.render.shown_frame.as_ref().map(|(flat, _)| flat.effects);
    step_until(&mut harness, "the first frame", |a| {
        shown_effects(a) == Some(TraceEffects::ALPHA_TEST)
    });
    let any_hits = |a: &OmmApp| a.render.timings.samples.back().map(|s| s.counters.any_hits);
    assert!(
        any_hits(harness.state()).unwrap() > 0,
        "the alpha test runs"
    );
    harness.get_by_label("scene's effects").click();
    harness.run();
    harness.get_by_label("alpha-test").click();
    step_until(&mut harness, "the frame without effects", |a| {
        shown_effects(a) == Some(TraceEffects::NONE)
    });
    assert_eq!(
        any_hits(harness.state()),
        Some(0),
        "no any-hit without the alpha test"
    );
    harness.get_by_label("scene's effects").click();
    step_until(&mut harness, "the scene's effects again", |a| {
        shown_effects(a) == Some(TraceEffects::ALPHA_TEST)
    });
}
