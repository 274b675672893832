//! Every lossless layout answers every micro-triangle of real baked maps exactly as the raw
//! array does: the built-in scene and two shared scenes, at several levels, 2- and 4-state,
//! looked up by index and by random (u, v) points.

use ommscope::micromap::bake::{LevelChoice, Mode};
use ommscope::micromap::index::{Level, Variant, uv2index};
use ommscope::micromap::state::Format;
use ommscope::micromap::succinct::{Layout, OpacityTree};
use ommscope::scene::bake::{BakeSettings, bake_scene};
use ommscope::scene::load;
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

fn shared(name: &str) -> String {
    format!(
        "{}/../shared/scenes/{name}/{name}.gltf",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn lossless_layouts_equal_raw_on_baked_scenes() {
    let mut rng = SmallRng::seed_from_u64(21);
    let scenes = [
        "builtin".to_string(),
        shared("GlassVaseFlowers"),
        shared("StainedGlassLamp"),
    ];
    let mut maps_checked = 0;
    for spec in &scenes {
        let scene = load::open(spec).unwrap();
        for (level, format) in [
            (
                LevelChoice::Fixed(Level::new(3).unwrap()),
                Format::FourState,
            ),
            (LevelChoice::Fixed(Level::new(6).unwrap()), Format::TwoState),
            (
                LevelChoice::Auto {
                    scale: 2.0,
                    max: Level::new(8).unwrap(),
                },
                Format::FourState,
            ),
        ] {
            let bake = bake_scene(
                &scene,
                &BakeSettings {
                    level,
                    format,
                    mode: Mode::Exact,
                    ..BakeSettings::default()
                },
                &|_, _| {},
            )
            .unwrap();
            // At most 16 maps per bake keeps the test quick in debug builds.
            for map in bake.micromaps.maps.iter().take(16) {
                let states = map.states();
                for layout in Layout::LOSSLESS {
                    let tree = layout.build(&states, map.level(), map.format()).unwrap();
                    for (i, &s) in states.iter().enumerate() {
                        assert_eq!(
                            tree.lookup_index(i as u32),
                            s,
                            "{spec} {layout} level {} micro {i}",
                            map.level()
                        );
                    }
                    for _ in 0..64 {
                        let (mut u, mut v) = (rng.random::<f32>(), rng.random::<f32>());
                        if u + v > 1.0 {
                            (u, v) = (1.0 - u, 1.0 - v);
                        }
                        let i = uv2index(Variant::Exact, u, v, map.level()).unwrap();
                        assert_eq!(
                            tree.lookup(u, v).unwrap(),
                            states[i as usize],
                            "{spec} {layout} at ({u}, {v})"
                        );
                    }
                    tree.validate().unwrap();
                }
                maps_checked += 1;
            }
        }
    }
    assert!(maps_checked > 30, "only {maps_checked} maps checked");
}
