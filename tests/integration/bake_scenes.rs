//! Baking real scenes: the conservativeness of every known state against the f32 alpha test
//! on random points of every masked triangle (the built-in scene and the shared third-party
//! scenes, several levels), and sampled mode's measured error against exact.

use ommscope::micromap::bake::{LevelChoice, Mode};
use ommscope::micromap::index::{self, Level, Variant};
use ommscope::micromap::state::{Format, OpacityState};
use ommscope::scene::bake::{Bake, BakeSettings, bake_scene};
use ommscope::scene::stats::Stats;
use ommscope::scene::{AlphaMode, Scene, load};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

fn shared(name: &str) -> String {
    format!(
        "{}/../shared/scenes/{name}/{name}.gltf",
        env!("CARGO_MANIFEST_DIR")
    )
}

const SHARED: [&str; 4] = [
    "AlphaBlendModeTest",
    "GlassVaseFlowers",
    "GlassBrokenWindow",
    "StainedGlassLamp",
];

fn bake(scene: &Scene, level: LevelChoice, format: Format, mode: Mode) -> Bake {
    bake_scene(
        scene,
        &BakeSettings {
            level,
            format,
            mode,
            ..BakeSettings::default()
        },
        &|_, _| {},
    )
    .unwrap()
}

/// Checks `points` random points on every masked triangle; returns (points checked, points
/// that landed on unknown micro-triangles).
fn check_conservative(scene: &Scene, bake: &Bake, points: usize, seed: u64) -> (usize, usize) {
    let mut rng = SmallRng::seed_from_u64(seed);
    let (mut checked, mut unknown) = (0, 0);
    let sources: Vec<_> = (0..scene.materials.len())
        .map(|m| scene.alpha_source(m))
        .collect();
    for entry in &bake.micromaps.entries {
        let tri = &scene.triangles[entry.triangle as usize];
        let m = tri.material as usize;
        let AlphaMode::Mask { cutoff } = scene.materials[m].alpha_mode else {
            panic!("entry for a triangle that is not MASK");
        };
        let test = match &sources[m] {
            Some(s) => s.test(cutoff),
            None => continue,
        };
        for _ in 0..points {
            let (mut u, mut v) = (rng.random::<f32>(), rng.random::<f32>());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let micro = index::uv2index(Variant::Exact, u, v, entry.level).unwrap();
            let w = 1.0 - u - v;
            let uv = [
                w * tri.uvs[0].x + u * tri.uvs[1].x + v * tri.uvs[2].x,
                w * tri.uvs[0].y + u * tri.uvs[1].y + v * tri.uvs[2].y,
            ];
            let passes = test.passes(uv);
            match bake.micromaps.state(entry, micro).unwrap() {
                OpacityState::Opaque => assert!(
                    passes,
                    "{}: triangle {} micro {micro} opaque but alpha {} < {cutoff} at ({u}, {v})",
                    scene.name,
                    entry.triangle,
                    test.alpha_at(uv)
                ),
                OpacityState::Transparent => assert!(
                    !passes,
                    "{}: triangle {} micro {micro} transparent but alpha {} >= {cutoff} at ({u}, {v})",
                    scene.name,
                    entry.triangle,
                    test.alpha_at(uv)
                ),
                _ => unknown += 1,
            }
            checked += 1;
        }
    }
    (checked, unknown)
}

#[test]
fn shared_scenes_bake_conservatively_at_several_levels() {
    for name in SHARED {
        let scene = load::open(&shared(name)).unwrap();
        for level in [
            LevelChoice::Fixed(Level::new(2).unwrap()),
            LevelChoice::Fixed(Level::new(6).unwrap()),
            LevelChoice::Auto {
                scale: 2.0,
                max: Level::new(9).unwrap(),
            },
        ] {
            let bake = bake(&scene, level, Format::FourState, Mode::Exact);
            assert_eq!(bake.micromaps.entries.len(), scene.masked_triangles().len());
            let per_triangle = if scene.masked_triangles().len() > 1000 {
                8
            } else {
                2000
            };
            let (checked, unknown) = check_conservative(&scene, &bake, per_triangle, 5);
            eprintln!(
                "{name} {level:?}: {checked} points, {:.2}% on unknown micro-triangles",
                100.0 * unknown as f64 / checked as f64
            );
            assert!(checked > 0);
        }
    }
}

#[test]
fn builtin_scene_bakes_conservatively() {
    let scene = load::open("builtin").expect("the built-in scene loads");
    assert!(!scene.masked_triangles().is_empty());
    for level in [
        LevelChoice::Fixed(Level::new(5).unwrap()),
        LevelChoice::default(),
    ] {
        let bake = bake(&scene, level, Format::FourState, Mode::Exact);
        let (checked, unknown) = check_conservative(&scene, &bake, 200, 9);
        eprintln!(
            "builtin {level:?}: {checked} points, {:.2}% unknown",
            100.0 * unknown as f64 / checked as f64
        );
    }
}

#[test]
fn sampled_mode_is_wrong_on_a_measured_fraction_and_exact_on_none() {
    let scene = load::open(&shared("GlassBrokenWindow")).unwrap();
    let level = LevelChoice::Fixed(Level::new(7).unwrap());
    let exact = bake(&scene, level, Format::FourState, Mode::Exact);
    let sampled = bake(&scene, level, Format::FourState, Mode::Sampled);
    let (mut wrong, mut total) = (0u64, 0u64);
    for (e, s) in exact
        .micromaps
        .entries
        .iter()
        .zip(&sampled.micromaps.entries)
    {
        for micro in 0..e.level.micro_triangle_count() {
            let (xe, xs) = (
                exact.micromaps.state(e, micro).unwrap(),
                sampled.micromaps.state(s, micro).unwrap(),
            );
            // Sampled claims a known state everywhere; it is wrong wherever the exact bake
            // proves the alpha test changes on the micro-triangle, or disagrees.
            wrong += (!xe.is_known() || xe != xs) as u64;
            total += 1;
        }
    }
    let fraction = wrong as f64 / total as f64;
    eprintln!(
        "GlassBrokenWindow level 7: sampled wrong on {wrong} of {total} micro-triangles ({fraction:.4})"
    );
    assert!(fraction > 0.001 && fraction < 0.2);
    // Exact is wrong on none: checked point by point.
    check_conservative(&scene, &exact, 20_000, 3);
}

#[test]
fn two_state_takes_a_side_and_stats_count_every_triangle() {
    let scene = load::open(&shared("AlphaBlendModeTest")).unwrap();
    let bake = bake(
        &scene,
        LevelChoice::Fixed(Level::new(6).unwrap()),
        Format::TwoState,
        Mode::Exact,
    );
    for e in &bake.micromaps.entries {
        for micro in 0..e.level.micro_triangle_count() {
            assert!(bake.micromaps.state(e, micro).unwrap().is_known());
        }
    }
    let stats = Stats::new(&scene, &bake);
    assert_eq!(stats.masked_triangles, 6);
    assert_eq!(
        stats.micro_triangles.unknown_opaque + stats.micro_triangles.unknown_transparent,
        0
    );
    let non_special = stats.masked_triangles as u64 - stats.special_triangles.total();
    assert_eq!(stats.micro_triangles.total(), non_special * 4096);
    assert_eq!(stats.levels.get(&6), Some(&6));
}

#[test]
fn a_kept_preparation_is_reused_across_levels_formats_and_modes() {
    use ommscope::scene::bake::{PreparedScene, bake_prepared};
    let scene = ommscope::scene::load::open("builtin").unwrap();
    let prepared = PreparedScene::new(&scene);
    assert_eq!(
        prepared.grids_built(),
        0,
        "grids are built by the first exact bake"
    );
    let settings = |level: u32, format, mode| BakeSettings {
        level: LevelChoice::Fixed(Level::new(level).unwrap()),
        format,
        mode,
        ..BakeSettings::default()
    };
    // A sampled bake needs no grid.
    let sampled = settings(3, Format::FourState, Mode::Sampled);
    let b = bake_prepared(&scene, &prepared, &sampled, &|_, _| {}).unwrap();
    assert_eq!(prepared.grids_built(), 0);
    assert_eq!(
        b.micromaps,
        bake_scene(&scene, &sampled, &|_, _| {}).unwrap().micromaps
    );
    let mut built = None;
    for s in [
        settings(2, Format::FourState, Mode::Exact),
        settings(5, Format::FourState, Mode::Exact),
        settings(4, Format::TwoState, Mode::Exact),
    ] {
        let kept = bake_prepared(&scene, &prepared, &s, &|_, _| {}).unwrap();
        let fresh = bake_scene(&scene, &s, &|_, _| {}).unwrap();
        assert_eq!(kept.micromaps, fresh.micromaps, "{s:?}");
        let now = prepared.grids_built();
        assert!(now >= 1);
        // Built once, by the first exact bake, never again.
        assert_eq!(*built.get_or_insert(now), now);
    }
}
