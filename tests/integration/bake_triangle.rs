//! The per-triangle baker on synthetic textures: conservative on random points (against the
//! f32 alpha test a hit shader runs), tight where the unknown band can be worked out by hand,
//! and the sampled mode's errors measured against exact.

use ommscope::micromap::alpha::{AlphaTest, AlphaTexture, Filter, Texels, Wrap};
use ommscope::micromap::bake::{Mode, TriangleBaker};
use ommscope::micromap::index::{Level, MicroTriangle, Variant};
use ommscope::micromap::state::{Format, OpacityState};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

struct Synthetic {
    name: &'static str,
    width: u32,
    height: u32,
    texels: Vec<f32>,
}

fn synthetic_textures() -> Vec<Synthetic> {
    let mut rng = SmallRng::seed_from_u64(3);
    let disc = |w: u32, h: u32| {
        (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as f32 + 0.5, (k / w) as f32 + 0.5);
                let d = ((x - w as f32 / 2.0).powi(2) + (y - h as f32 / 2.0).powi(2)).sqrt();
                if d < w as f32 * 0.3 { 1.0 } else { 0.0 }
            })
            .collect()
    };
    vec![
        Synthetic {
            name: "disc",
            width: 32,
            height: 32,
            texels: disc(32, 32),
        },
        Synthetic {
            name: "noise",
            width: 16,
            height: 8,
            texels: (0..128)
                .map(|_| rng.random_range(0..=255u8) as f32 / 255.0)
                .collect(),
        },
        Synthetic {
            name: "checker",
            width: 8,
            height: 8,
            texels: (0..64).map(|k| ((k % 8 + k / 8) % 2) as f32).collect(),
        },
        Synthetic {
            name: "at cutoff",
            width: 4,
            height: 4,
            texels: (0..16)
                .map(|k| if k % 3 == 0 { 0.5 } else { 1.0 })
                .collect(),
        },
    ]
}

fn random_uv_triangle(rng: &mut SmallRng) -> [[f32; 2]; 3] {
    let mut p = || {
        [
            rng.random_range(-1.5f32..2.5),
            rng.random_range(-1.5f32..2.5),
        ]
    };
    [p(), p(), p()]
}

fn uv_at(uvs: &[[f32; 2]; 3], u: f32, v: f32) -> [f32; 2] {
    let w = 1.0 - u - v;
    [
        w * uvs[0][0] + u * uvs[1][0] + v * uvs[2][0],
        w * uvs[0][1] + u * uvs[1][1] + v * uvs[2][1],
    ]
}

#[test]
fn known_states_agree_with_the_alpha_test_everywhere() {
    let mut rng = SmallRng::seed_from_u64(11);
    let mut checked = 0usize;
    for tex in synthetic_textures() {
        for filter in [Filter::Bilinear, Filter::Nearest] {
            for wrap in [Wrap::Repeat, Wrap::ClampToEdge, Wrap::MirroredRepeat] {
                let test = AlphaTest {
                    texture: Some(AlphaTexture {
                        width: tex.width,
                        height: tex.height,
                        texels: Texels::F32(&tex.texels),
                        wrap_s: wrap,
                        wrap_t: wrap,
                        filter,
                    }),
                    constant: 1.0,
                    cutoff: 0.5,
                };
                let baker = TriangleBaker::new(test, 2.5);
                for trial in 0..6 {
                    let uvs = random_uv_triangle(&mut rng);
                    let level = Level::new(trial % 7).unwrap();
                    for format in [Format::FourState, Format::TwoState] {
                        let states = baker.bake(uvs, level, format, Mode::Exact);
                        assert_eq!(states.len(), level.micro_triangle_count() as usize);
                        if format == Format::TwoState {
                            continue; // 2-state is lossy by definition
                        }
                        for _ in 0..3000 {
                            let (mut u, mut v) = (rng.random::<f32>(), rng.random::<f32>());
                            if u + v > 1.0 {
                                (u, v) = (1.0 - u, 1.0 - v);
                            }
                            let i =
                                ommscope::micromap::index::uv2index(Variant::Exact, u, v, level)
                                    .unwrap();
                            let passes = test.passes(uv_at(&uvs, u, v));
                            match states[i as usize] {
                                OpacityState::Opaque => assert!(
                                    passes,
                                    "{} {filter:?} {wrap:?}: opaque micro-triangle {i} fails at ({u}, {v})",
                                    tex.name
                                ),
                                OpacityState::Transparent => assert!(
                                    !passes,
                                    "{} {filter:?} {wrap:?}: transparent micro-triangle {i} passes at ({u}, {v})",
                                    tex.name
                                ),
                                _ => {}
                            }
                            checked += 1;
                        }
                    }
                }
            }
        }
    }
    assert!(checked > 100_000);
}

/// A texture opaque left of texel column 16 and transparent right of it: with either filter
/// the alpha crosses 0.5 exactly on the line `u·W = 16`, so a micro-triangle must be unknown
/// exactly when its texel-space x range straddles 16 (up to the baker's margin).
#[test]
fn the_unknown_band_is_exactly_the_micro_triangles_on_the_alpha_edge() {
    let (w, h) = (32u32, 4u32);
    let texels: Vec<f32> = (0..w * h)
        .map(|k| if k % w < 16 { 1.0 } else { 0.0 })
        .collect();
    for filter in [Filter::Bilinear, Filter::Nearest] {
        let test = AlphaTest {
            texture: Some(AlphaTexture {
                width: w,
                height: h,
                texels: Texels::F32(&texels),
                wrap_s: Wrap::ClampToEdge,
                wrap_t: Wrap::Repeat,
                filter,
            }),
            constant: 1.0,
            cutoff: 0.5,
        };
        let baker = TriangleBaker::new(test, 1.0);
        let margin = baker.position_margin + 1e-9;
        // Generic corners, so that no micro-vertex lands exactly on the edge line.
        let uvs = [[0.1037, 0.0], [0.913, 0.21], [0.3071, 1.0]];
        let level = Level::new(6).unwrap();
        let states = baker.bake(uvs, level, Format::FourState, Mode::Exact);
        let (mut unknown, mut expected_unknown, mut touching) = (0, 0, 0);
        for (i, s) in states.iter().enumerate() {
            let tri = MicroTriangle::from_index(i as u32, level).unwrap();
            let xs: Vec<f64> = (0..3)
                .map(|k| {
                    let [u, v] = tri.corner_uv(k);
                    let p = uv_at(&uvs, u, v);
                    p[0] as f64 * w as f64
                })
                .collect();
            let (lo, hi) = (
                xs.iter().cloned().fold(f64::MAX, f64::min),
                xs.iter().cloned().fold(f64::MIN, f64::max),
            );
            let straddles = lo <= 16.0 + margin && hi >= 16.0 - margin;
            let clearly_straddles = lo < 16.0 - margin && hi > 16.0 + margin;
            let is_unknown = !s.is_known();
            unknown += is_unknown as usize;
            expected_unknown += clearly_straddles as usize;
            touching += straddles as usize;
            if clearly_straddles {
                assert!(
                    is_unknown,
                    "{filter:?}: micro-triangle {i} spans x {lo}..{hi} but is {s}"
                );
            }
            if is_unknown {
                assert!(
                    straddles,
                    "{filter:?}: micro-triangle {i} (x {lo}..{hi}) is unknown but never reaches the edge"
                );
            } else {
                let want = if hi <= 16.0 {
                    OpacityState::Opaque
                } else {
                    OpacityState::Transparent
                };
                assert_eq!(*s, want, "{filter:?}: micro-triangle {i}");
            }
        }
        let fraction = unknown as f64 / states.len() as f64;
        eprintln!(
            "{filter:?}: {unknown} of {} micro-triangles unknown ({fraction:.4}); {expected_unknown} straddle the edge by more than the margin",
            states.len()
        );
        // Between the micro-triangles that cross the edge by more than the margin and those
        // that come within the margin of it; with generic corners the two counts are equal.
        assert!(
            unknown >= expected_unknown && unknown <= touching,
            "{filter:?}: {unknown} unknown, {expected_unknown}..={touching} expected"
        );
        assert_eq!(
            expected_unknown, touching,
            "the corners were meant to be generic"
        );
    }
}

#[test]
fn sampled_mode_is_wrong_where_exact_is_not() {
    let tex = &synthetic_textures()[0];
    let test = AlphaTest {
        texture: Some(AlphaTexture {
            width: tex.width,
            height: tex.height,
            texels: Texels::F32(&tex.texels),
            wrap_s: Wrap::Repeat,
            wrap_t: Wrap::Repeat,
            filter: Filter::Bilinear,
        }),
        constant: 1.0,
        cutoff: 0.5,
    };
    let baker = TriangleBaker::new(test, 1.0);
    let uvs = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    for l in [3, 5, 7] {
        let level = Level::new(l).unwrap();
        let exact = baker.bake(uvs, level, Format::FourState, Mode::Exact);
        let sampled = baker.bake(uvs, level, Format::FourState, Mode::Sampled);
        assert!(
            sampled.iter().all(|s| s.is_known()),
            "sampled mode only claims known states"
        );
        // Sampled is wrong on a micro-triangle when it claims a side that the alpha test
        // contradicts somewhere on it: exact says the other side, or mixed.
        let wrong = exact
            .iter()
            .zip(&sampled)
            .filter(|(e, s)| !e.is_known() || e != s)
            .count();
        let contradicting = exact
            .iter()
            .zip(&sampled)
            .filter(|(e, s)| e.is_known() && e != s)
            .count();
        eprintln!(
            "level {l}: sampled wrong on {wrong} of {} micro-triangles ({:.3}); {contradicting} of them contradict a known exact state",
            exact.len(),
            wrong as f64 / exact.len() as f64
        );
        assert!(wrong > 0);
        assert_eq!(
            contradicting, 0,
            "the centroid is inside the micro-triangle, so it never contradicts a known state"
        );
    }
}

#[test]
fn no_texture_means_one_state_and_2_state_never_holds_unknowns() {
    let test = AlphaTest {
        texture: None,
        constant: 0.7,
        cutoff: 0.5,
    };
    let baker = TriangleBaker::new(test, 1.0);
    let states = baker.bake(
        [[0.0; 2]; 3],
        Level::new(3).unwrap(),
        Format::FourState,
        Mode::Exact,
    );
    assert!(states.iter().all(|&s| s == OpacityState::Opaque));
    let low = TriangleBaker::new(
        AlphaTest {
            texture: None,
            constant: 0.2,
            cutoff: 0.5,
        },
        1.0,
    );
    assert!(
        low.bake(
            [[0.0; 2]; 3],
            Level::new(1).unwrap(),
            Format::FourState,
            Mode::Exact
        )
        .iter()
        .all(|&s| s == OpacityState::Transparent)
    );
    let tex = &synthetic_textures()[1];
    let noisy = TriangleBaker::new(
        AlphaTest {
            texture: Some(AlphaTexture {
                width: tex.width,
                height: tex.height,
                texels: Texels::F32(&tex.texels),
                wrap_s: Wrap::Repeat,
                wrap_t: Wrap::Repeat,
                filter: Filter::Bilinear,
            }),
            constant: 1.0,
            cutoff: 0.5,
        },
        1.0,
    );
    let two = noisy.bake(
        [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
        Level::new(5).unwrap(),
        Format::TwoState,
        Mode::Exact,
    );
    assert!(two.iter().all(|s| s.is_known()));
}
