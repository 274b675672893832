//! The WGSL twins against the Rust code, on whatever adapter wgpu finds (lavapipe in CI):
//! uv2index, the alpha test, whole images against the CPU reference tracer, and the
//! methods against each other.
//!
//! Without an adapter each test prints why and passes, unless `OMMSCOPE_REQUIRE_GPU=1`
//! (CI), where it fails.

use ommscope::bench::points::{edge_heavy, nudge, uniform};
use ommscope::gpu::GpuContext;
use ommscope::gpu::alpha_probe::AlphaProbe;
use ommscope::gpu::index_probe::IndexProbe;
use ommscope::gpu::{GpuError, Renderer};
use ommscope::micromap::bake::LevelChoice;
use ommscope::micromap::index::{Level, exact};
use ommscope::micromap::micromaps::Micromaps;
use ommscope::micromap::state::Format;
use ommscope::scene::bake::{BakeSettings, bake_scene};
use ommscope::scene::{AlphaMode, Scene, load};
use ommscope::trace::layout::Counters;
use ommscope::trace::{Method, TraceScene};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

/// The device, or `None` (with a message) when there is none and CI did not ask for one.
fn adapter_or_skip() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => {
            eprintln!("adapter: {}", ctx.adapter_description());
            Some(ctx)
        }
        Err(e) => {
            if std::env::var("OMMSCOPE_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("OMMSCOPE_REQUIRE_GPU=1 but no GPU: {e}");
            }
            eprintln!("SKIPPED: no GPU adapter ({e}); set OMMSCOPE_REQUIRE_GPU=1 to fail instead");
            None
        }
    }
}

fn builtin() -> Scene {
    load::open("builtin").expect("the built-in scene loads")
}

fn bake(scene: &Scene, format: Format, level: Option<u32>) -> Micromaps {
    let level = match level {
        Some(l) => LevelChoice::Fixed(Level::new(l).expect("level")),
        None => LevelChoice::default(),
    };
    let settings = BakeSettings {
        level,
        format,
        ..BakeSettings::default()
    };
    bake_scene(scene, &settings, &|_, _| {}).micromaps
}

fn gpu_frame(
    ctx: &GpuContext,
    flat: &TraceScene,
    width: u32,
    height: u32,
) -> Result<(Vec<u32>, Counters), GpuError> {
    let renderer = Renderer::new(ctx, flat, width, height)?;
    let frame = flat.frame(&flat.default_camera(), width, height)?;
    let result = renderer.render(&frame, true)?;
    Ok((result.pixels.unwrap_or_default(), result.counters))
}

#[test]
fn wgsl_uv2index_equals_rust_on_hard_cases() {
    let Some(ctx) = adapter_or_skip() else { return };
    let probe = IndexProbe::new(&ctx).expect("probe compiles");
    let mut points: Vec<([f32; 2], u32)> = Vec::new();
    for l in 0..=12u32 {
        let level = Level::new(l).expect("level");
        // Micro-edges and vertices, ulp-nudged, the macro border, at this level and the ones
        // beside it.
        for p in edge_heavy(3000, level, 7 + l as u64) {
            for at in [l.saturating_sub(1), l, (l + 1).min(12)] {
                points.push((p, at));
            }
        }
        for p in uniform(300, 100 + l as u64) {
            points.push((p, l));
        }
        // Every micro-vertex exactly, and u + v past 1 by a few ulps on the hypotenuse.
        let n = level.segments().min(64);
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
                points.push(([u, v], l));
                if i + j == n {
                    for k in 1..=4 {
                        points.push(([nudge(u, k), v], l));
                        points.push(([u, nudge(v, k)], l));
                    }
                }
            }
        }
        for [u, v] in [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [-0.0, 0.5], [0.5, -0.0]] {
            points.push(([u, v], l));
            points.push(([nudge(u, -3), nudge(v, 3)], l));
        }
    }
    let gpu = probe.run(&points).expect("probe runs");
    let mut wrong = 0;
    for (&([u, v], l), &g) in points.iter().zip(&gpu) {
        let rust = exact::uv2index(u, v, Level::new(l).expect("level"));
        if rust != g {
            if wrong < 10 {
                eprintln!("u={u:e} v={v:e} level {l}: rust {rust}, wgsl {g}");
            }
            wrong += 1;
        }
    }
    eprintln!("{} points, {wrong} differ", points.len());
    assert_eq!(wrong, 0);
}

#[test]
fn wgsl_alpha_test_equals_rust_bit_for_bit() {
    let Some(ctx) = adapter_or_skip() else { return };
    let scene = builtin();
    let flat = TraceScene::new(&scene, Method::Texture, None).expect("flattens");
    let probe = AlphaProbe::new(&ctx, &flat).expect("probe compiles");
    let mut rng = SmallRng::seed_from_u64(5);
    let mut samples = Vec::new();
    for (m, material) in scene.materials.iter().enumerate() {
        if !matches!(material.alpha_mode, AlphaMode::Mask { .. }) {
            continue;
        }
        let Some(source) = scene.alpha_source(m) else {
            continue;
        };
        for _ in 0..20_000 {
            // Wide UVs exercise every wrap mode; half the samples sit near texel centres
            // and edges, where the bilinear weights are 0, 1/2 or 1.
            let uv: [f32; 2] = if rng.random::<bool>() {
                [rng.random_range(-2.5..3.5), rng.random_range(-2.5..3.5)]
            } else {
                let (w, h) = (source.width as f32, source.height as f32);
                let x = rng.random_range(-300..300) as f32 * 0.5;
                let y = rng.random_range(-300..300) as f32 * 0.5;
                [
                    nudge(x / w, rng.random_range(-2..=2)),
                    nudge(y / h, rng.random_range(-2..=2)),
                ]
            };
            samples.push((m as u32, uv));
        }
    }
    let gpu = probe.run(&samples).expect("probe runs");
    let mut wrong = 0;
    let mut passes = 0;
    for (&(m, uv), &(alpha, pass)) in samples.iter().zip(&gpu) {
        let material = &scene.materials[m as usize];
        let AlphaMode::Mask { cutoff } = material.alpha_mode else {
            unreachable!()
        };
        let source = scene.alpha_source(m as usize).expect("texture");
        let test = source.test(cutoff);
        let rust_alpha = test.alpha_at(uv);
        let twin = flat.alpha_at(&flat.materials[m as usize], uv);
        assert_eq!(
            rust_alpha.to_bits(),
            twin.to_bits(),
            "trace::cpu twin at {uv:?}"
        );
        if rust_alpha.to_bits() != alpha.to_bits() || test.passes(uv) != pass {
            if wrong < 10 {
                eprintln!("material {m} uv {uv:?}: rust {rust_alpha:e}, wgsl {alpha:e}");
            }
            wrong += 1;
        }
        passes += pass as usize;
    }
    eprintln!("{} samples, {passes} pass, {wrong} differ", samples.len());
    assert_eq!(wrong, 0);
    assert!(passes > samples.len() / 10 && passes < samples.len() * 9 / 10);
}

/// A small frame of every method: the GPU image and counters equal the CPU tracer's.
#[test]
fn gpu_frames_equal_the_cpu_reference() {
    let Some(ctx) = adapter_or_skip() else { return };
    let scene = builtin();
    let bake2 = bake(&scene, Format::TwoState, Some(6));
    let bake4 = bake(&scene, Format::FourState, Some(6));
    let (w, h) = (64, 48);
    for method in Method::available() {
        let maps = match method.micromap_format() {
            Some(Format::TwoState) => Some(&bake2),
            Some(Format::FourState) => Some(&bake4),
            None => None,
        };
        let flat = TraceScene::new(&scene, method, maps).expect("flattens");
        let frame = flat.frame(&flat.default_camera(), w, h).expect("frame");
        let (cpu, cpu_counters) = flat.render_cpu(&frame);
        let (gpu, gpu_counters) = gpu_frame(&ctx, &flat, w, h).expect("renders");
        let differ = cpu.iter().zip(&gpu).filter(|(a, b)| a != b).count();
        eprintln!(
            "{method}: {differ} of {} pixels differ; {gpu_counters:?}",
            w * h
        );
        assert_eq!(differ, 0, "{method}");
        assert_eq!(cpu_counters, gpu_counters, "{method}");
    }
}

/// On the GPU: `raw4` (4-state + texture fallback) renders exactly what `texture` renders,
/// `raw2` differs on a few pixels, `opaque` on many.
#[test]
fn methods_agree_and_differ_as_they_should() {
    let Some(ctx) = adapter_or_skip() else { return };
    let scene = builtin();
    let (w, h) = (160, 120);
    let render = |method: Method, maps: Option<&Micromaps>| {
        let flat = TraceScene::new(&scene, method, maps).expect("flattens");
        gpu_frame(&ctx, &flat, w, h).expect("renders")
    };
    let bake2 = bake(&scene, Format::TwoState, None);
    let bake4 = bake(&scene, Format::FourState, None);
    let (texture, tc) = render(Method::Texture, None);
    let (raw4, rc) = render(Method::Raw4, Some(&bake4));
    let (raw2, _) = render(Method::Raw2, Some(&bake2));
    let (opaque, _) = render(Method::Opaque, None);
    let differ = |a: &[u32], b: &[u32]| a.iter().zip(b).filter(|(x, y)| x != y).count();
    let n = (w * h) as f64;
    assert_eq!(differ(&texture, &raw4), 0, "raw4 is exact");
    assert!(rc.fallbacks < rc.any_hits, "{rc:?}");
    assert_eq!(rc.any_hits, tc.any_hits);
    let raw2_fraction = differ(&texture, &raw2) as f64 / n;
    let opaque_fraction = differ(&texture, &opaque) as f64 / n;
    eprintln!(
        "raw2 differs from texture on {:.3}% of pixels, opaque on {:.3}%; raw4 fell back on {} of {} any-hits",
        100.0 * raw2_fraction,
        100.0 * opaque_fraction,
        rc.fallbacks,
        rc.any_hits
    );
    assert!(
        raw2_fraction < 0.05,
        "raw2 is close to texture at the auto level"
    );
    assert!(opaque_fraction > 0.05, "opaque differs visibly");
}

#[test]
fn unavailable_methods_are_errors_not_fakes() {
    let Some(ctx) = adapter_or_skip() else { return };
    let flat = TraceScene::new(&builtin(), Method::Texture, None).expect("flattens");
    let buffers = ommscope::gpu::scene_buffers::SceneBuffers::new(&ctx, &flat).expect("uploads");
    for m in [Method::FastBuild, Method::FastTrace] {
        let err = ommscope::gpu::trace::TracePipeline::new(&ctx, &buffers.layout, m)
            .expect_err("unavailable");
        assert!(err.to_string().contains("VK_EXT_opacity_micromap"), "{err}");
    }
}
