//! The size-only bake (`stats --sizes-only`): the same counts and bytes per layout as a full
//! bake's stats, with no map kept; cancellation; the peak memory it reports.

use std::sync::atomic::AtomicBool;

use ommscope::micromap::bake::{LevelChoice, Mode};
use ommscope::micromap::index::Level;
use ommscope::micromap::state::Format;
use ommscope::scene::bake::{BakeSettings, bake_scene};
use ommscope::scene::generate::{forest_glb, varied_forest_glb};
use ommscope::scene::size_bake::{SizeBakeError, bake_sizes};
use ommscope::scene::stats::Stats;
use ommscope::scene::{Scene, load};

fn shared(name: &str) -> String {
    format!(
        "{}/../shared/scenes/{name}/{name}.gltf",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn settings(level: LevelChoice, format: Format) -> BakeSettings {
    BakeSettings {
        level,
        format,
        mode: Mode::Exact,
        ..BakeSettings::default()
    }
}

/// The size-only bake of `scene` equals the full bake's stats: counts, levels and every
/// layout's bytes with and without reuse (the zstd yardstick aside, which needs the maps).
fn agrees_with_the_full_bake(scene: &Scene, settings: &BakeSettings) {
    let what = format!("{} {:?}", scene.name, settings.level);
    let full = Stats::new(scene, &bake_scene(scene, settings, &|_, _| {}).unwrap());
    let never = AtomicBool::new(false);
    let sizes = bake_sizes(scene, settings, &|_, _| {}, &never).unwrap();
    assert_eq!(sizes.masked_triangles, full.masked_triangles, "{what}");
    assert_eq!(sizes.unique_micromaps, full.unique_micromaps, "{what}");
    assert_eq!(sizes.special_triangles, full.special_triangles, "{what}");
    assert_eq!(sizes.levels, full.levels, "{what}");
    let full_layouts: Vec<_> = full
        .layouts
        .iter()
        .filter(|l| l.layout != "zstd-raw")
        .cloned()
        .collect();
    assert_eq!(sizes.layouts, full_layouts, "{what}");
    assert!(sizes.unique_micromaps > 0, "{what}: nothing was measured");
}

#[test]
fn a_size_only_bake_counts_what_the_full_bake_stores() {
    let builtin = load::open("builtin").unwrap();
    let auto = LevelChoice::default();
    agrees_with_the_full_bake(&builtin, &settings(auto, Format::FourState));
    let level = |l| LevelChoice::Fixed(Level::new(l).unwrap());
    agrees_with_the_full_bake(&builtin, &settings(level(5), Format::TwoState));
    let forest = load::load_slice(&forest_glb(300, 7), None, "forest").unwrap();
    agrees_with_the_full_bake(&forest, &settings(level(6), Format::FourState));
    // A varied forest: every card its own sub-rectangle of one of 8 sprites in 2 atlases.
    let varied = load::load_slice(&varied_forest_glb(40, 8, 3).unwrap(), None, "varied").unwrap();
    agrees_with_the_full_bake(&varied, &settings(level(6), Format::FourState));
    let vase = load::open(&shared("GlassVaseFlowers")).unwrap();
    agrees_with_the_full_bake(&vase, &settings(level(4), Format::FourState));
}

#[test]
fn a_size_only_bake_stops_when_cancelled_and_reports_its_memory() {
    let builtin = load::open("builtin").unwrap();
    let s = settings(LevelChoice::default(), Format::FourState);
    let cancelled = AtomicBool::new(true);
    match bake_sizes(&builtin, &s, &|_, _| {}, &cancelled) {
        Err(SizeBakeError::Cancelled { done: 0, total }) => assert!(total > 0),
        other => panic!("expected a cancelled bake, got {other:?}"),
    }
    let never = AtomicBool::new(false);
    let sizes = bake_sizes(&builtin, &s, &|_, _| {}, &never).unwrap();
    if cfg!(target_os = "linux") {
        // At least the scene's texels and this test binary were resident.
        let rss = sizes.peak_rss_bytes.expect("VmHWM is read on Linux");
        assert!(rss > 1 << 20, "peak RSS {rss} bytes");
    }
}

#[test]
fn the_layout_scale_run_measures_each_point_and_writes_its_outputs() {
    use ommscope::eval::layout_scale::{
        LayoutScaleOptions, run_layout_scale_with, table, write_layout_scale_outputs,
    };
    let options = LayoutScaleOptions {
        cards: vec![20],
        levels: vec![
            LevelChoice::Fixed(Level::new(4).unwrap()),
            LevelChoice::default(),
        ],
        variety: Some(8),
        seed: 2,
        threads: vec![1, 2],
        format: Format::FourState,
        checkpoint: None,
    };
    // The report so far after each point (what the command writes as it goes).
    let mut so_far: Vec<Vec<String>> = Vec::new();
    let report = run_layout_scale_with(&options, &|_| {}, &mut |r| {
        so_far.push(r.points.iter().map(|p| format!("{p:?}")).collect());
        Ok(())
    })
    .unwrap();
    assert_eq!(
        report.points.len(),
        4,
        "one point per level and thread count"
    );
    let all: Vec<String> = report.points.iter().map(|p| format!("{p:?}")).collect();
    assert_eq!(so_far.len(), 4, "one report per point");
    for (k, points) in so_far.iter().enumerate() {
        assert_eq!(points[..], all[..=k], "the report after point {k}");
    }
    for pair in report.points.chunks(2) {
        // The thread count changes the time, never the bytes.
        assert_eq!(
            pair[0].layouts, pair[1].layouts,
            "{} vs {}",
            pair[0].threads, pair[1].threads
        );
        assert_eq!((pair[0].threads, pair[1].threads), (1, 2));
    }
    let fixed = &report.points[0];
    assert_eq!(fixed.level, "4");
    assert_eq!(fixed.masked_triangles, 40);
    let level = Level::new(4).unwrap();
    let raw = ommscope::micromap::raw::RawMicromap::byte_len(level, Format::FourState) as u64;
    assert_eq!(
        fixed.bytes("raw"),
        Some(fixed.unique_micromaps as u64 * raw)
    );
    assert!(
        fixed.unique_micromaps > 30,
        "{} maps: the forest is not varied",
        fixed.unique_micromaps
    );
    assert_eq!(
        fixed.lookup_ns.len(),
        6,
        "raw and the five lossless layouts"
    );
    assert!(
        fixed
            .lookup_ns
            .iter()
            .all(|(_, t)| t.is_some_and(|t| t > 0.0))
    );
    let text = table(&report);
    assert_eq!(
        text.matches("\n| 20 |").count(),
        4,
        "two memory rows, two look-up rows:\n{text}"
    );
    let dir = std::env::temp_dir().join(format!("ommscope-layout-scale-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let written = write_layout_scale_outputs(&report, &dir).unwrap();
    assert_eq!(written.len(), 4);
    for path in &written {
        assert!(
            std::fs::metadata(path).unwrap().len() > 0,
            "{}",
            path.display()
        );
    }
    let csv = std::fs::read_to_string(dir.join("layout_scale.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4 * 7, "a row per point and layout");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A point that fails (here: its checkpoint folder cannot be made, a file is in the way) is
/// listed with its error, and the other points are measured; started again with the same
/// checkpoint folder, a finished point is read back from its checkpoint, not baked again.
#[test]
fn the_layout_scale_run_records_a_failed_point_and_measures_the_rest() {
    use ommscope::eval::layout_scale::{LayoutScaleOptions, run_layout_scale};
    let dir = std::env::temp_dir().join(format!(
        "ommscope-layout-scale-failure-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("20-cards-level-4-1-threads"), b"in the way").unwrap();
    let options = LayoutScaleOptions {
        cards: vec![20],
        levels: vec![LevelChoice::Fixed(Level::new(4).unwrap())],
        variety: Some(8),
        seed: 2,
        threads: vec![1, 2],
        format: Format::FourState,
        checkpoint: Some(dir.clone()),
    };
    let report = run_layout_scale(&options, &|_| {}).unwrap();
    assert_eq!(report.failures.len(), 1, "{:?}", report.failures);
    let failure = &report.failures[0];
    assert_eq!((failure.cards, failure.threads), (20, 1));
    assert!(
        failure.error.contains("20-cards-level-4-1-threads"),
        "{}",
        failure.error
    );
    assert_eq!(report.points.len(), 1);
    let measured = &report.points[0];
    assert_eq!(measured.threads, 2);
    assert!(measured.unique_micromaps > 30);

    std::fs::remove_file(dir.join("20-cards-level-4-1-threads")).unwrap();
    let again = run_layout_scale(&options, &|_| {}).unwrap();
    assert!(again.failures.is_empty(), "{:?}", again.failures);
    assert_eq!(again.points.len(), 2);
    assert_eq!(again.points[0].layouts, measured.layouts);
    let read_back = &again.points[1];
    assert_eq!(read_back.layouts, measured.layouts);
    assert_eq!(
        read_back.bake_seconds, measured.bake_seconds,
        "read back from its checkpoint, not baked again"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_layout_scale_run_refuses_bad_counts() {
    use ommscope::eval::layout_scale::{LayoutScaleOptions, run_layout_scale};
    let mut options = LayoutScaleOptions::new();
    options.cards = vec![0];
    let err = run_layout_scale(&options, &|_| {}).unwrap_err().to_string();
    assert!(err.contains("cards, not 0"), "{err}");
    options.cards = vec![10];
    options.threads = vec![0];
    let err = run_layout_scale(&options, &|_| {}).unwrap_err().to_string();
    assert!(err.contains("threads must be 1..=1024, not 0"), "{err}");
}
