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
