//! The Timings view's accuracy sweep (`app::eval_view`), headless with egui_kittest: the
//! button runs `eval::run` on a worker thread while frames keep coming, the finished report
//! is held and plotted, a failing sweep shows its error in the window, and a scene change
//! drops what belonged to the old scene.
//!
//! The sweep here is tiny and on the CPU reference tracer (levels 2 and 3, 48×32 frames, one
//! frame per render), so it is deterministic and needs no adapter. Its duration is bounded
//! (the loop gives up after a few minutes), never asserted.

use std::time::{Duration, Instant};

use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use ommscope::app::bake_job::SceneSource;
use ommscope::app::eval_view::{EvalView, RUN_LABEL, SECTION_TITLE};
use ommscope::app::{AppCommand, OmmApp, Tab};
use ommscope::eval::plots::{self, Panel};
use ommscope::eval::{self, Options};
use ommscope::micromap::bake::{LevelChoice, Mode};
use ommscope::micromap::index::Level;
use ommscope::scene::load;

/// The eval tests' tiny sweep (levels 2 and 3, 48×32 frames, CPU tracer).
use crate::eval::tiny;

/// The app on the built-in scene (baked at level 2), showing the Timings tab.
fn timings_app() -> OmmApp {
    let mut app = OmmApp::default();
    app.scene_panel.settings.level = LevelChoice::Fixed(Level::new(2).unwrap());
    app.frame_timer.hide_numbers = true;
    app.run_command(AppCommand::Open(SceneSource::Named("builtin".to_owned())));
    app.wait_for_job();
    assert!(app.errors.is_empty(), "{:?}", app.errors);
    app.tab = Tab::Timings;
    app
}

fn harness(app: OmmApp) -> Harness<'static, OmmApp> {
    Harness::builder()
        .with_size([1280.0, 1600.0])
        .build_ui_state(|ui, app: &mut OmmApp| app.ui(ui), app)
}

fn has_text(harness: &Harness<'_, OmmApp>, text: &str) -> bool {
    harness.query_all_by_label(text).next().is_some()
        || harness
            .root()
            .children_recursive()
            .any(|n| n.accesskit_node().value().as_deref() == Some(text))
}

/// Opens the section, sets the options, clicks the button and steps frames until the sweep
/// has ended; returns how many frames ran while it was running.
fn run_sweep(harness: &mut Harness<'_, OmmApp>, options: Options) -> usize {
    let view = EvalView::shared(&harness.ctx);
    view.lock().unwrap().options = Some(options);
    harness.run();
    harness.get_by_label(SECTION_TITLE).click();
    harness.run();
    harness.get_by_label(RUN_LABEL).click();
    harness.step();
    let deadline = Instant::now() + Duration::from_secs(600);
    let mut frames_while_running = 0;
    loop {
        harness.step();
        if view.lock().unwrap().job.is_none() {
            break;
        }
        frames_while_running += 1;
        assert!(Instant::now() < deadline, "the sweep did not end");
        std::thread::sleep(Duration::from_millis(20));
    }
    // One more frame draws the outcome.
    harness.step();
    frames_while_running
}

#[test]
fn the_sweep_runs_in_the_background_and_is_plotted() {
    let mut harness = harness(timings_app());
    let frames = run_sweep(&mut harness, tiny());
    assert!(
        frames > 0,
        "the UI drew no frame while the sweep ran: it blocked"
    );
    let view = EvalView::shared(&harness.ctx);
    let view = view.lock().unwrap();
    assert_eq!(view.error, None);
    let report = view.report.as_ref().expect("the view holds the report");
    assert_eq!(report.scene, "builtin");
    assert!(report.device.contains("CPU"), "{}", report.device);
    // The exact 4-state bake, stored raw and traced with raw4, is exact by construction.
    let exact4 = report
        .points
        .iter()
        .filter(|p| {
            p.format == Some(4)
                && p.mode == Some(Mode::Exact)
                && p.layout.as_deref() == Some("raw")
                && p.level.is_some()
        })
        .collect::<Vec<_>>();
    assert!(!exact4.is_empty(), "no exact 4-state raw point");
    for p in &exact4 {
        assert_eq!(p.pixel_error, Some(0.0), "{p:?}");
    }

    // The four panels, each with series; the lines follow the report's points.
    assert_eq!(view.panels.len(), 4);
    for panel in &view.panels {
        assert!(!panel.series.is_empty(), "{} has no series", panel.title);
    }
    let raw4 = view.panels[0]
        .series
        .iter()
        .find(|s| s.name == "4-state exact raw")
        .expect("a 4-state exact raw line in pixel error vs memory");
    assert_eq!(raw4.points.len(), 2, "one point per fixed level");
    assert!(raw4.points.iter().all(|&(_, err)| err == 0.0));
    let texture = view.panels[0]
        .series
        .iter()
        .find(|s| s.name == "texture")
        .expect("the texture method as a point");
    assert_eq!(texture.points.len(), 1);
    // Memory against level: raw 4-state bytes grow from level 2 to 3.
    let bytes = view.panels[3]
        .series
        .iter()
        .find(|s| s.name == "4-state raw")
        .expect("a 4-state raw line in memory vs level");
    assert_eq!(
        bytes.points.iter().map(|p| p.0).collect::<Vec<_>>(),
        [2.0, 3.0]
    );
    assert!(bytes.points[1].1 > bytes.points[0].1);
    // One grouping: the view's panels are the PNGs' (`plots::sweep_series`), and the PNG
    // files written from the report are the panels' files.
    let pngs = plots::sweep_series(report);
    let shape = |ps: &[Panel]| -> Vec<(String, Vec<(String, usize)>)> {
        ps.iter()
            .map(|p| {
                let series = p.series.iter().map(|s| (s.name.clone(), s.points.len()));
                (p.title.clone(), series.collect())
            })
            .collect()
    };
    assert_eq!(shape(&view.panels), shape(&pngs));
    assert_eq!(view.panels, pngs);
    let dir = std::env::temp_dir().join(format!("ommscope-app-eval-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let written = plots::sweep_plots(report, &dir).expect("the PNGs are drawn");
    let mut files: Vec<String> = view.panels.iter().map(|p| p.file.clone()).collect();
    files.dedup();
    let names: Vec<String> = written
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, files, "one PNG per panel file");
    let _ = std::fs::remove_dir_all(&dir);
    let title = view.panels[3].title.clone();
    drop(view);
    assert!(has_text(&harness, &title), "no caption '{title}' drawn");
}

#[test]
fn a_failing_sweep_shows_its_error_and_a_new_scene_clears_it() {
    let bad = Options {
        frames: 0,
        ..tiny()
    };
    // The message the library gives for these options.
    let scene = load::open("builtin").unwrap();
    let expected = match eval::run(&scene, &bad, &|_| {}) {
        Ok(_) => panic!("eval::run accepted zero timed frames"),
        Err(e) => format!("sweep failed: {e}"),
    };
    let mut harness = harness(timings_app());
    run_sweep(&mut harness, bad);
    assert!(has_text(&harness, &expected), "no label '{expected}'");
    let view = EvalView::shared(&harness.ctx);
    assert!(view.lock().unwrap().report.is_none());

    // Opening a scene (the same file: a new load) drops the old scene's error.
    harness
        .state_mut()
        .run_command(AppCommand::Open(SceneSource::Named("builtin".to_owned())));
    harness.state_mut().wait_for_job();
    harness.step();
    harness.step();
    assert_eq!(view.lock().unwrap().error, None);
    assert!(
        !has_text(&harness, &expected),
        "the old error is still shown"
    );
}

/// A sweep that cannot end in the seconds the tests give it: every level choice (auto, then
/// 2..=12 ascending, so the first steps are cheap); a cancelled one stops at its next step.
fn long() -> Options {
    Options {
        levels: Options::all_levels(),
        ..tiny()
    }
}

/// Steps frames until the view has no job stopping; returns the frames it took.
fn wait_stopped(harness: &mut Harness<'_, OmmApp>) -> usize {
    let view = EvalView::shared(&harness.ctx);
    let deadline = Instant::now() + Duration::from_secs(300);
    let mut frames = 0;
    while !view.lock().unwrap().stopping.is_empty() {
        assert!(
            Instant::now() < deadline,
            "the cancelled worker did not end"
        );
        harness.step();
        frames += 1;
        std::thread::sleep(Duration::from_millis(20));
    }
    harness.step();
    frames
}

/// Asserts the note says the worker ended cancelled, after fewer steps than the sweep has.
fn assert_stopped_early(note: &str) {
    let (_, rest) = note
        .split_once("its worker ended: cancelled after ")
        .unwrap_or_else(|| panic!("the note does not say the worker was cancelled: {note}"));
    let mut nums = rest
        .split(|c: char| !c.is_ascii_digit())
        .filter(|w| !w.is_empty())
        .map(|w| w.parse::<usize>().unwrap());
    let (done, total) = (nums.next().unwrap(), nums.next().unwrap());
    assert!(done < total, "{note}");
}

#[test]
fn a_scene_change_cancels_the_running_sweep_and_its_worker_ends() {
    let mut harness = harness(timings_app());
    let view = EvalView::shared(&harness.ctx);
    view.lock().unwrap().options = Some(long());
    harness.run();
    harness.get_by_label(SECTION_TITLE).click();
    harness.run();
    harness.get_by_label(RUN_LABEL).click();
    harness.step();
    assert!(
        view.lock().unwrap().job.is_some(),
        "the click started a sweep"
    );
    // A new load while it runs.
    harness
        .state_mut()
        .run_command(AppCommand::Open(SceneSource::Named("builtin".to_owned())));
    harness.state_mut().wait_for_job();
    harness.step();
    {
        let v = view.lock().unwrap();
        assert!(v.job.is_none());
        assert!(v.report.is_none(), "the old scene's report was kept");
        let note = v.note.clone().expect("a note says why");
        assert!(note.contains("scene changed"), "{note}");
    }
    // The worker itself ends (cancelled at its next step), not just the listening.
    wait_stopped(&mut harness);
    let v = view.lock().unwrap();
    assert!(v.report.is_none(), "the cancelled sweep left a report");
    assert_stopped_early(v.note.as_deref().unwrap_or(""));
}

#[test]
fn cancel_stops_the_worker() {
    let mut harness = harness(timings_app());
    let view = EvalView::shared(&harness.ctx);
    view.lock().unwrap().options = Some(long());
    harness.run();
    harness.get_by_label(SECTION_TITLE).click();
    harness.run();
    harness.get_by_label(RUN_LABEL).click();
    harness.step();
    harness.get_by_label("Cancel").click();
    harness.step();
    assert!(view.lock().unwrap().job.is_none(), "Cancel dropped the job");
    wait_stopped(&mut harness);
    let note = view.lock().unwrap().note.clone().unwrap_or_default();
    assert!(note.contains("was cancelled"), "{note}");
    assert_stopped_early(&note);
}
