//! The driver's BVH (`gpu::ray_query`) against ours (`gpu::trace`): the same images and ray
//! counts, opaque geometry without any-hit code, and a clear error where the adapter has no
//! ray query.
//!
//! The GPU tests need a device with `EXPERIMENTAL_RAY_QUERY` (Mesa 25's lavapipe, see
//! `.ci/mesa25.sh`). Without one they print why and pass, unless
//! `OMMSCOPE_REQUIRE_RAY_QUERY=1`, where they fail.

use ommscope::gpu::ray_query::{AnyRenderer, Barycentrics, BlasInput, RqRenderer, Traversal};
use ommscope::gpu::{GpuContext, GpuError};
use ommscope::micromap::bake::LevelChoice;
use ommscope::micromap::micromaps::Micromaps;
use ommscope::micromap::state::Format;
use ommscope::scene::bake::{BakeSettings, bake_scene};
use ommscope::scene::{AlphaMode, Scene, load};
use ommscope::trace::layout::{Counters, TRIANGLE_MASKED};
use ommscope::trace::{Camera, Method, TraceScene};

fn require_ray_query() -> bool {
    std::env::var("OMMSCOPE_REQUIRE_RAY_QUERY").as_deref() == Ok("1")
}

/// A device with ray queries, or `None` (with a message) when there is none and
/// `OMMSCOPE_REQUIRE_RAY_QUERY=1` is not set.
fn ray_query_or_skip() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) if ctx.ray_query() => {
            eprintln!("adapter with ray query: {}", ctx.adapter_description());
            Some(ctx)
        }
        Ok(ctx) => {
            let why = format!(
                "the adapter {} has no EXPERIMENTAL_RAY_QUERY",
                ctx.adapter_description()
            );
            if require_ray_query() {
                panic!("OMMSCOPE_REQUIRE_RAY_QUERY=1 but {why}");
            }
            eprintln!(
                "SKIPPED: {why}; run .ci/mesa25.sh (Mesa 25 lavapipe) or set OMMSCOPE_REQUIRE_RAY_QUERY=1 to fail instead"
            );
            None
        }
        Err(e) => {
            if require_ray_query() || std::env::var("OMMSCOPE_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("a GPU with ray query is required but there is no adapter: {e}");
            }
            eprintln!("SKIPPED: no GPU adapter ({e})");
            None
        }
    }
}

fn builtin() -> Scene {
    load::open("builtin").expect("the built-in scene loads")
}

fn shared(name: &str) -> String {
    format!(
        "{}/../shared/scenes/{name}/{name}.gltf",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn bake(scene: &Scene, format: Format) -> Micromaps {
    let settings = BakeSettings {
        level: LevelChoice::default(),
        format,
        ..BakeSettings::default()
    };
    bake_scene(scene, &settings, &|_, _| {}).unwrap().micromaps
}

/// The image and counters of one frame with `traversal` from `camera` (default framing
/// when `None`).
fn frame(
    ctx: &GpuContext,
    flat: &TraceScene,
    traversal: Traversal,
    camera: Option<Camera>,
    (w, h): (u32, u32),
) -> Result<(Vec<u32>, Counters), GpuError> {
    let renderer = AnyRenderer::new(ctx, flat, w, h, traversal)?;
    assert_eq!(renderer.traversal(), traversal);
    let camera = camera.unwrap_or_else(|| flat.default_camera());
    let f = flat.frame(&camera, w, h)?;
    let r = renderer.render(&f, true)?;
    Ok((r.pixels.unwrap_or_default(), r.counters))
}

/// Cameras on a quarter orbit about the scene's centre (as `bench` walks), plus one close-up.
fn cameras(flat: &TraceScene) -> Vec<Camera> {
    let base = flat.default_camera();
    let offset = base.eye - base.target;
    let mut out: Vec<Camera> = (0..3)
        .map(|k| {
            let (s, c) = (std::f32::consts::FRAC_PI_2 * k as f32 / 3.0).sin_cos();
            Camera {
                eye: base.target
                    + glam::Vec3::new(
                        offset.x * c - offset.z * s,
                        offset.y,
                        offset.x * s + offset.z * c,
                    ),
                ..base
            }
        })
        .collect();
    out.push(Camera {
        eye: base.target + offset * 0.35,
        ..base
    });
    out
}

/// One ray-query frame whose any-hit and shading get `barycentrics`.
fn rq_frame(
    ctx: &GpuContext,
    flat: &TraceScene,
    barycentrics: Barycentrics,
    camera: Camera,
    (w, h): (u32, u32),
) -> (Vec<u32>, Counters) {
    let renderer =
        RqRenderer::with_barycentrics(ctx, flat, w, h, barycentrics).expect("rq renderer");
    let f = flat.frame(&camera, w, h).expect("frame");
    let r = renderer.render(&f, true).expect("rq renders");
    (r.pixels.unwrap_or_default(), r.counters)
}

/// Pixels that may differ per 10⁶ because the driver's barycentrics differ from
/// Möller–Trumbore's by a few ulps (measured: 2 of 76 800 on the built-in scene, 1 of
/// 19 200 on AlphaBlendModeTest, on Mesa 25.0.7 lavapipe; README "The driver's BVH").
const DRIVER_ARITHMETIC_PPM: usize = 200;

fn differ(a: &[u32], b: &[u32]) -> usize {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).filter(|(x, y)| x != y).count()
}

/// The first few differing pixels of two `width`-wide images, as `(x, y) bvh → rq`
/// (packed RGBA8, red lowest), for the test log.
fn differences(a: &[u32], b: &[u32], width: u32) -> String {
    a.iter()
        .zip(b)
        .enumerate()
        .filter(|(_, (x, y))| x != y)
        .take(8)
        .map(|(i, (x, y))| {
            format!(
                "({}, {}) {:06x} → {:06x}",
                i as u32 % width,
                i as u32 / width,
                x & 0xffffff,
                y & 0xffffff
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Where the BLAS input comes from: every triangle once, opaque geometry without a single
/// MASK triangle, the MASK geometry with nothing else, corners rebuilt from `p0 + e`.
#[test]
fn blas_input_splits_opaque_and_mask_geometry() {
    let flat = TraceScene::new(&builtin(), Method::Texture, None).expect("flattens");
    let input = BlasInput::new(&flat);
    let n = flat.geometry.triangles.len();
    let masked = flat
        .geometry
        .triangles
        .iter()
        .filter(|t| t.flags & TRIANGLE_MASKED != 0)
        .count();
    assert!(
        masked > 0 && masked < n,
        "the built-in scene has both kinds"
    );
    assert_eq!(
        (input.opaque as usize, input.masked as usize),
        (n - masked, masked)
    );
    assert_eq!(input.corners.len(), 3 * n);
    assert_eq!(input.map.len(), 2 + n);
    let (g0, g1) = (input.map[0] as usize, input.map[1] as usize);
    assert_eq!((g0, g1), (2, 2 + n - masked));
    let mut seen = vec![false; n];
    for (slot, &k) in input.map[2..].iter().enumerate() {
        let k = k as usize;
        assert!(!seen[k], "triangle {k} twice");
        seen[k] = true;
        let t = &flat.geometry.triangles[k];
        let in_mask_geometry = slot >= n - masked;
        assert_eq!(
            t.flags & TRIANGLE_MASKED != 0,
            in_mask_geometry,
            "slot {slot}"
        );
        let c = &input.corners[3 * slot..3 * slot + 3];
        assert_eq!(c[0], t.p0);
        for (corner, e) in [(c[1], t.e1), (c[2], t.e2)] {
            for a in 0..3 {
                assert_eq!(corner[a].to_bits(), (t.p0[a] + e[a]).to_bits());
            }
        }
    }
    assert!(seen.iter().all(|&s| s));
    // Geometries in BLAS order: opaque first, then MASK.
    assert_eq!(
        input.geometries(),
        vec![(0, input.opaque, true), (input.opaque, input.masked, false)]
    );

    // A scene of MASK triangles only has one geometry, index 0, whose map both words name.
    let mut all_mask = builtin();
    let mask_material = all_mask
        .materials
        .iter()
        .position(|m| matches!(m.alpha_mode, AlphaMode::Mask { .. }))
        .expect("a MASK material");
    for t in &mut all_mask.triangles {
        t.material = mask_material as u32;
    }
    let flat = TraceScene::new(&all_mask, Method::Texture, None).expect("flattens");
    let input = BlasInput::new(&flat);
    assert_eq!(input.opaque, 0);
    assert_eq!(input.map[0], input.map[1]);
    assert_eq!(input.geometries(), vec![(0, input.masked, false)]);
}

/// Where the device has no ray query (Debian 12's lavapipe), the ray-query renderer is an
/// error that names the feature, not a panic or a silent fallback to our BVH.
#[test]
fn without_ray_query_the_renderer_is_a_clear_error() {
    let Ok(ctx) = GpuContext::new() else {
        eprintln!("SKIPPED: no GPU adapter");
        return;
    };
    if ctx.ray_query() {
        eprintln!("SKIPPED: this adapter has ray query");
        return;
    }
    let flat = TraceScene::new(&builtin(), Method::Texture, None).expect("flattens");
    let err = RqRenderer::new(&ctx, &flat, 8, 8).expect_err("no ray query");
    assert!(err.to_string().contains("EXPERIMENTAL_RAY_QUERY"), "{err}");
    let err = AnyRenderer::new(&ctx, &flat, 8, 8, Traversal::Rq).expect_err("no ray query");
    assert!(err.to_string().contains("EXPERIMENTAL_RAY_QUERY"), "{err}");
}

/// The ray-query render against our BVH's on the built-in scene from several cameras, for
/// `texture`, `raw4` and `opaque`: the same number of rays always; the same pixels exactly
/// once any-hit and shading get Möller–Trumbore's barycentrics ([`Barycentrics::Retested`]);
/// with the driver's, at most [`DRIVER_ARITHMETIC_PPM`] differ, and none for `opaque`
/// (no alpha test, and no colour texel of its surfaces sits on an ulp boundary here).
#[test]
fn ray_query_renders_what_our_bvh_renders() {
    let Some(ctx) = ray_query_or_skip() else {
        return;
    };
    let scene = builtin();
    let bake4 = bake(&scene, Format::FourState);
    let size = (160, 120);
    for (method, maps) in [
        (Method::Texture, None),
        (Method::RAW4, Some(&bake4)),
        (Method::Opaque, None),
    ] {
        let flat = TraceScene::new(&scene, method, maps).expect("flattens");
        let (mut pixels, mut driver_differ) = (0, 0);
        for (c, camera) in cameras(&flat).into_iter().enumerate() {
            let (bvh, bc) = frame(&ctx, &flat, Traversal::Bvh, Some(camera), size).expect("bvh");
            let (rq, rc) = frame(&ctx, &flat, Traversal::Rq, Some(camera), size).expect("rq");
            let (retested, tc) = rq_frame(&ctx, &flat, Barycentrics::Retested, camera, size);
            let d = differ(&bvh, &rq);
            eprintln!(
                "{method} camera {c}: {d} of {} pixels differ ({}); bvh {bc:?}, rq {rc:?}",
                bvh.len(),
                differences(&bvh, &rq, size.0)
            );
            assert_eq!(differ(&bvh, &retested), 0, "{method} camera {c}, retested");
            assert_eq!(bc.rays, rc.rays, "{method} camera {c}");
            assert_eq!(bc.rays, tc.rays, "{method} camera {c}, retested");
            pixels += bvh.len();
            driver_differ += d;
        }
        eprintln!(
            "{method}: {driver_differ} of {pixels} pixels differ with the driver's barycentrics"
        );
        assert!(
            driver_differ * 1_000_000 <= DRIVER_ARITHMETIC_PPM * pixels,
            "{method}: {driver_differ} of {pixels}"
        );
        if method == Method::Opaque {
            assert_eq!(driver_differ, 0);
        }
    }
}

/// Opaque geometry never runs alpha-test code: with every material opaque, `texture` runs
/// no any-hit at all through ray queries and renders what `opaque` renders; with MASK
/// materials it runs some, and `opaque` (RAY_FLAG_FORCE_OPAQUE) none.
#[test]
fn opaque_geometry_runs_no_any_hit() {
    let Some(ctx) = ray_query_or_skip() else {
        return;
    };
    let size = (96, 72);
    let scene = builtin();
    let flat = TraceScene::new(&scene, Method::Texture, None).expect("flattens");
    let (_, with_mask) = frame(&ctx, &flat, Traversal::Rq, None, size).expect("rq");
    assert!(with_mask.any_hits > 0, "{with_mask:?}");
    let flat = TraceScene::new(&scene, Method::Opaque, None).expect("flattens");
    let (opaque_image, forced) = frame(&ctx, &flat, Traversal::Rq, None, size).expect("rq");
    assert_eq!(
        (forced.any_hits, forced.texture_tests),
        (0, 0),
        "{forced:?}"
    );

    let mut all_opaque = scene.clone();
    for m in &mut all_opaque.materials {
        m.alpha_mode = AlphaMode::Opaque;
    }
    let flat = TraceScene::new(&all_opaque, Method::Texture, None).expect("flattens");
    let (image, c) = frame(&ctx, &flat, Traversal::Rq, None, size).expect("rq");
    assert_eq!((c.any_hits, c.texture_tests), (0, 0), "{c:?}");
    assert_eq!(c.rays, forced.rays);
    assert_eq!(differ(&image, &opaque_image), 0);
}

/// The shared glTF scenes, `texture`: the same rays, the same pixels with retested
/// barycentrics, at most [`DRIVER_ARITHMETIC_PPM`] differing with the driver's. Scenes whose
/// glass is composited (layered effects) keep the bound with retested barycentrics too, and
/// their rays within 0.1 %: a continued ray meets the walls the edge tests let it meet.
#[test]
fn ray_query_on_the_shared_scenes() {
    let Some(ctx) = ray_query_or_skip() else {
        return;
    };
    let size = (160, 120);
    for name in ["GlassVaseFlowers", "StainedGlassLamp", "AlphaBlendModeTest"] {
        let Ok(scene) = load::open(&shared(name)) else {
            eprintln!("SKIPPED {name}: not found beside the crate");
            continue;
        };
        let flat = TraceScene::new(&scene, Method::Texture, None).expect("flattens");
        let camera = flat.default_camera();
        let (bvh, bc) = frame(&ctx, &flat, Traversal::Bvh, None, size).expect("bvh");
        let (rq, rc) = frame(&ctx, &flat, Traversal::Rq, None, size).expect("rq");
        let (retested, _) = rq_frame(&ctx, &flat, Barycentrics::Retested, camera, size);
        let d = differ(&bvh, &rq);
        eprintln!(
            "{name}: {d} of {} pixels differ ({}); bvh {bc:?}, rq {rc:?}",
            bvh.len(),
            differences(&bvh, &rq, size.0)
        );
        let r = differ(&bvh, &retested);
        if flat.effects.layered() {
            // A layered ray goes on behind each surface: where Möller–Trumbore and the driver's
            // watertight test disagree on an edge of the glass (one hits a wall, the other its
            // neighbour, or both), the walls composited differ too, whatever the barycentrics.
            assert!(
                r * 1_000_000 <= DRIVER_ARITHMETIC_PPM * bvh.len(),
                "{name}, retested: {r}"
            );
            let rays = bc.rays.abs_diff(rc.rays) as usize;
            assert!(rays * 1000 <= bc.rays as usize, "{name}: {bc:?} {rc:?}");
        } else {
            assert_eq!(r, 0, "{name}, retested");
            assert_eq!(bc.rays, rc.rays, "{name}");
        }
        assert!(
            d * 1_000_000 <= DRIVER_ARITHMETIC_PPM * bvh.len(),
            "{name}: {d}"
        );
    }
}

/// `--traversal` takes `bvh`, `rq` or `both`; anything else is a usage error naming them,
/// before any GPU work.
#[test]
fn a_bad_traversal_is_a_clear_cli_error() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ommscope"))
        .args(["bench", "builtin", "--traversal", "bhv", "--frames", "1"])
        .output()
        .expect("runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown traversal 'bhv'"), "{err}");
    assert!(err.contains("bvh") && err.contains("rq"), "{err}");
}
