//! The app's behaviour, headless (egui_kittest without a renderer: no GPU, no display): clicks
//! in the subdivision view, stepping the tree view, errors shown in the window.

use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use ommscope::app::bake_job::SceneSource;
use ommscope::app::{AppCommand, OmmApp, Tab};
use ommscope::micromap::bake::LevelChoice;
use ommscope::micromap::index::{Level, Variant, uv2index};
use ommscope::micromap::micromaps::OmmIndex;
use ommscope::micromap::succinct::{OpacityTree, Talk};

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

#[test]
fn switching_the_method_changes_the_renderer() {
    use ommscope::trace::Method;
    let mut app = baked_app(3);
    app.tab = Tab::Render;
    let mut harness = harness(app);
    harness.run_steps(2);
    assert_eq!(harness.state().render.method, Method::Raw4);
    harness.get_by_label("texture").click();
    harness.run_steps(2);
    assert_eq!(harness.state().render.method, Method::Texture);
    let start = std::time::Instant::now();
    while harness.state().render.shown_method != Some(Method::Texture) {
        harness.step();
        assert!(start.elapsed().as_secs() < 120, "the render never finished");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    // raw2 needs a 2-state bake and the tree methods have no tracer: disabled, not picked.
    for name in ["raw2", "tree4"] {
        harness.get_by_label(name).click();
        harness.run_steps(2);
        assert_eq!(harness.state().render.method, Method::Texture, "{name}");
    }
}
