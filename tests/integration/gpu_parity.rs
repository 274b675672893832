//! The WGSL twins against the Rust code, on whatever adapter wgpu finds (lavapipe in CI):
//! uv2index, the alpha test, whole images against the CPU reference tracer, and the
//! methods against each other.
//!
//! Without an adapter each test prints why and passes, unless `OMMSCOPE_REQUIRE_GPU=1`
//! (CI), where it fails.

use ommscope::bench::points::{edge_heavy, nudge, uniform};
use ommscope::gpu::GpuContext;
use ommscope::gpu::alpha_probe::AlphaProbe;
use ommscope::gpu::device::BLOB_PARTS;
use ommscope::gpu::index_probe::IndexProbe;
use ommscope::gpu::trace::TracePipeline;
use ommscope::gpu::tree_probe::TreeProbe;
use ommscope::gpu::{GpuError, Renderer, View};
use ommscope::micromap::bake::LevelChoice;
use ommscope::micromap::index::{Level, exact};
use ommscope::micromap::micromaps::{Micromaps, OmmIndex};
use ommscope::micromap::state::Format;
use ommscope::micromap::succinct::{ChildRank, Layout, LevelOrder, OpacityTree, Talk};
use ommscope::scene::bake::{BakeSettings, bake_scene};
use ommscope::scene::{AlphaMode, Scene, load};
use ommscope::trace::layout::{self, Counters};
use ommscope::trace::{Method, TraceScene};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};
use std::sync::Arc;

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
    bake_scene(scene, &settings, &|_, _| {}).unwrap().micromaps
}

fn shared(name: &str) -> String {
    format!(
        "{}/../shared/scenes/{name}/{name}.gltf",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// The hard-case points of `level`: micro-edges and vertices ulp-nudged and the macro border
/// (`edge_heavy`), every micro-vertex exactly (up to 64 segments a side), the corners and
/// points a few ulps past the hypotenuse.
fn hard_points(level: Level, n: usize, seed: u64) -> Vec<[f32; 2]> {
    let mut points = edge_heavy(n, level, seed);
    let segments = level.segments().min(64);
    for i in 0..=segments {
        for j in 0..=(segments - i) {
            let (u, v) = (i as f32 / segments as f32, j as f32 / segments as f32);
            points.push([u, v]);
            if i + j == segments {
                for k in 1..=4 {
                    points.push([nudge(u, k), v]);
                    points.push([u, nudge(v, k)]);
                }
            }
        }
    }
    for [u, v] in [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [-0.0, 0.5], [0.5, -0.0]] {
        points.push([u, v]);
        points.push([nudge(u, -3), nudge(v, 3)]);
    }
    points
}

/// The built-in scene flattened for every available method, the micromap methods over its
/// level-6 bakes (2- and 4-state).
fn builtin_per_method() -> Vec<TraceScene> {
    let scene = builtin();
    let bake2 = bake(&scene, Format::TwoState, Some(6));
    let bake4 = bake(&scene, Format::FourState, Some(6));
    Method::available()
        .map(|method| {
            let maps = match method.micromap_format() {
                Some(Format::TwoState) => Some(&bake2),
                Some(Format::FourState) => Some(&bake4),
                None => None,
            };
            TraceScene::new(&scene, method, maps).expect("flattens")
        })
        .collect()
}

fn gpu_frame(
    ctx: &GpuContext,
    flat: &TraceScene,
    width: u32,
    height: u32,
) -> Result<(Vec<u32>, Counters), GpuError> {
    gpu_frame_view(ctx, flat, width, height, View::Shaded)
}

fn gpu_frame_view(
    ctx: &GpuContext,
    flat: &TraceScene,
    width: u32,
    height: u32,
    view: View,
) -> Result<(Vec<u32>, Counters), GpuError> {
    let mut renderer = Renderer::new(ctx, flat, width, height)?;
    renderer.set_view(view);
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
    let (w, h) = (64, 48);
    for flat in builtin_per_method() {
        let method = flat.method;
        for view in [View::Shaded, View::OmmStates] {
            let frame = view.apply(&flat.frame(&flat.default_camera(), w, h).expect("frame"));
            let (cpu, cpu_counters) = flat.render_cpu(&frame);
            let (gpu, gpu_counters) = gpu_frame_view(&ctx, &flat, w, h, view).expect("renders");
            let differ = cpu.iter().zip(&gpu).filter(|(a, b)| a != b).count();
            eprintln!(
                "{method} {view:?}: {differ} of {} pixels differ; {gpu_counters:?}",
                w * h
            );
            assert_eq!(differ, 0, "{method} {view:?}");
            assert_eq!(cpu_counters, gpu_counters, "{method} {view:?}");
        }
    }
}

/// Every WGSL tree look-up (talk, level-order, child-rank; 2- and 4-state) on the hard-case points
/// and on random points of random baked triangles of the built-in scene and a shared scene
/// answers what `micromap::succinct`'s look-ups, the raw map and the CPU twin answer.
#[test]
fn wgsl_tree_lookups_equal_rust_and_raw() {
    let Some(ctx) = adapter_or_skip() else { return };
    let mut rng = SmallRng::seed_from_u64(17);
    let mut checked = [0usize; 6];
    for spec in ["builtin".to_string(), shared("GlassVaseFlowers")] {
        let scene = load::open(&spec).expect("scene loads");
        for format in [Format::TwoState, Format::FourState] {
            let maps = bake(&scene, format, None);
            assert!(!maps.maps.is_empty(), "{spec}: the bake has maps");
            // Hard cases on every map, at its level.
            let mut queries: Vec<(u32, [f32; 2])> = Vec::new();
            for (m, map) in maps.maps.iter().enumerate() {
                for p in hard_points(map.level(), 200, 3 + m as u64) {
                    queries.push((m as u32, p));
                }
            }
            // Random points of random baked triangles (those with a map).
            let with_map: Vec<u32> = maps
                .entries
                .iter()
                .filter_map(|e| match e.index {
                    OmmIndex::Map(m) => Some(m),
                    OmmIndex::Special(_) => None,
                })
                .collect();
            for _ in 0..20_000 {
                let m = with_map[rng.random_range(0..with_map.len())];
                let (mut u, mut v) = (rng.random::<f32>(), rng.random::<f32>());
                if u + v > 1.0 {
                    (u, v) = (1.0 - u, 1.0 - v);
                }
                queries.push((m, [u, v]));
            }
            let methods = match format {
                Format::TwoState => [Method::TREE2, Method::TREE2_LO, Method::TREE2_CR],
                Format::FourState => [Method::TREE4, Method::TREE4_LO, Method::TREE4_CR],
            };
            for method in methods {
                let flat = TraceScene::new(&scene, method, Some(&maps)).expect("flattens");
                let probe = TreeProbe::new(&ctx, &flat, maps.maps.len()).expect("probe compiles");
                let gpu = probe.run(&queries).expect("probe runs");
                let layout = method.tree_layout().expect("a tree method");
                let trees: Vec<Box<dyn OpacityTree>> = maps
                    .maps
                    .iter()
                    .map(|map| -> Box<dyn OpacityTree> {
                        let states = map.states();
                        match layout {
                            Layout::Talk => {
                                Box::new(Talk::build(&states, map.level(), format).unwrap())
                            }
                            Layout::ChildRank => {
                                Box::new(ChildRank::build(&states, map.level(), format).unwrap())
                            }
                            _ => Box::new(LevelOrder::build(&states, map.level(), format).unwrap()),
                        }
                    })
                    .collect();
                let mut wrong = 0;
                for (&(m, [u, v]), &g) in queries.iter().zip(&gpu) {
                    let map = &maps.maps[m as usize];
                    let raw = map
                        .get(exact::uv2index(u, v, map.level()))
                        .expect("index in range")
                        .bits() as u32;
                    let rust = trees[m as usize].lookup_unchecked(u, v).bits() as u32;
                    let twin = flat.omm_state(m as i32, u, v);
                    if g != raw || rust != raw || twin != raw {
                        if wrong < 10 {
                            eprintln!(
                                "{spec} {method} map {m} (level {}) at u={u:e} v={v:e}: raw {raw}, rust {rust}, cpu twin {twin}, wgsl {g}",
                                map.level()
                            );
                        }
                        wrong += 1;
                    }
                }
                eprintln!("{spec} {method}: {} queries, {wrong} differ", queries.len());
                if layout == Layout::Talk {
                    // The walk ends in the leaf the Rust trace ends in (a sample: traces
                    // record every bit they scan).
                    let sample: Vec<_> = queries.iter().step_by(7).copied().collect();
                    let leaves = probe.talk_leaves(&sample).expect("probe runs");
                    let mut off = 0;
                    for (&(m, [u, v]), &(t, d)) in sample.iter().zip(&leaves) {
                        let tree = &trees[m as usize];
                        let leaf = tree.trace_index(exact::uv2index(u, v, tree.level())).leaf;
                        if leaf.node_bit != Some(t as u64) || leaf.value_index != d as u64 {
                            if off < 10 {
                                eprintln!(
                                    "{spec} {method} map {m} at u={u:e} v={v:e}: rust leaf {:?}/{}, wgsl {t}/{d}",
                                    leaf.node_bit, leaf.value_index,
                                );
                            }
                            off += 1;
                        }
                    }
                    assert_eq!(off, 0, "{spec} {method}: talk leaves");
                }
                assert_eq!(wrong, 0, "{spec} {method}");
                checked[method.code() as usize - Method::TREE2.code() as usize] += queries.len();
            }
        }
    }
    assert!(checked.iter().all(|&n| n > 20_000), "{checked:?}");
}

/// The child-rank look-up's three stored forms (a uniform map, level 0 included; the raw
/// fallback of a noisy map; a tree) packed into the blob: the CPU twin and the WGSL
/// `child_rank_state` answer what `ChildRank` and the raw map answer on the hard-case points.
/// Bakes never store uniform maps (they become special indices), so the maps are swapped in.
#[test]
fn child_rank_forms_equal_rust_and_raw() {
    use ommscope::micromap::raw::RawMicromap;
    use ommscope::micromap::state::OpacityState;
    use ommscope::micromap::succinct::samples;
    let scene = builtin();
    let ctx = adapter_or_skip();
    for (format, method) in [
        (Format::TwoState, Method::TREE2_CR),
        (Format::FourState, Method::TREE4_CR),
    ] {
        let level = |l| Level::new(l).expect("level");
        let top = match format {
            Format::TwoState => OpacityState::Opaque,
            Format::FourState => OpacityState::UnknownOpaque,
        };
        let forms = [
            samples::uniform(level(4), top),
            samples::uniform(level(0), OpacityState::Opaque),
            samples::noisy(&samples::uniform(level(3), top), format, 1.0, 5),
            samples::blobby(level(8), format, 1.5, 9),
        ];
        let mut maps = bake(&scene, format, None);
        assert!(maps.maps.len() >= forms.len(), "the bake has enough maps");
        let mut trees = Vec::new();
        for (m, states) in forms.iter().enumerate() {
            let l = level(states.len().trailing_zeros() / 2);
            maps.maps[m] = RawMicromap::from_states(states, l, format).expect("packs");
            trees.push(ChildRank::build(states, l, format).expect("builds"));
        }
        assert!(
            trees[0].is_uniform() && trees[1].is_uniform(),
            "{method}: uniform"
        );
        assert!(
            trees[2].is_raw(),
            "{method}: the noisy map falls back to raw"
        );
        assert!(trees[3].top_depth().is_some(), "{method}: a tree");
        let flat = TraceScene::new(&scene, method, Some(&maps)).expect("flattens");
        let mut queries: Vec<(u32, [f32; 2])> = Vec::new();
        for (m, tree) in trees.iter().enumerate() {
            for p in hard_points(tree.level(), 300, 40 + m as u64) {
                queries.push((m as u32, p));
            }
        }
        let expected: Vec<u32> = queries
            .iter()
            .map(|&(m, [u, v])| {
                let map = &maps.maps[m as usize];
                let raw = map
                    .get(exact::uv2index(u, v, map.level()))
                    .expect("index in range")
                    .bits() as u32;
                let rust = trees[m as usize].lookup_unchecked(u, v).bits() as u32;
                assert_eq!(rust, raw, "{method} map {m} at u={u:e} v={v:e}: rust");
                let twin = flat.omm_state(m as i32, u, v);
                assert_eq!(twin, raw, "{method} map {m} at u={u:e} v={v:e}: cpu twin");
                raw
            })
            .collect();
        let Some(ctx) = &ctx else { continue };
        let probe = TreeProbe::new(ctx, &flat, maps.maps.len()).expect("probe compiles");
        let gpu = probe.run(&queries).expect("probe runs");
        let wrong = queries
            .iter()
            .zip(gpu.iter().zip(&expected))
            .filter(|(_, (g, e))| g != e)
            .inspect(|((m, [u, v]), (g, e))| {
                eprintln!("{method} map {m} at u={u:e} v={v:e}: raw {e}, wgsl {g}")
            })
            .count();
        eprintln!(
            "{method}: {} queries over 4 forms, {wrong} differ",
            queries.len()
        );
        assert_eq!(wrong, 0, "{method}");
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
    let (raw4, rc) = render(Method::RAW4, Some(&bake4));
    let (raw2, r2c) = render(Method::RAW2, Some(&bake2));
    let (opaque, _) = render(Method::Opaque, None);
    let differ = |a: &[u32], b: &[u32]| a.iter().zip(b).filter(|(x, y)| x != y).count();
    let n = (w * h) as f64;
    assert_eq!(differ(&texture, &raw4), 0, "raw4 is exact");
    // The trees are the same bake in another encoding: the same pixels and counters.
    for (method, reference, counters, maps) in [
        (Method::TREE4, &texture, rc, &bake4),
        (Method::TREE4_LO, &texture, rc, &bake4),
        (Method::TREE4_CR, &texture, rc, &bake4),
        (Method::TREE2, &raw2, r2c, &bake2),
        (Method::TREE2_LO, &raw2, r2c, &bake2),
        (Method::TREE2_CR, &raw2, r2c, &bake2),
    ] {
        let (image, c) = render(method, Some(maps));
        assert_eq!(differ(reference, &image), 0, "{method}");
        assert_eq!(c, counters, "{method}");
    }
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
    for m in [Method::FAST_BUILD, Method::FAST_TRACE] {
        let err =
            ommscope::gpu::trace::TracePipeline::new(&ctx, &buffers.layout, m, flat.effects, 1)
                .expect_err("unavailable");
        assert!(err.to_string().contains("VK_EXT_opacity_micromap"), "{err}");
    }
}

/// The overlay shows what the any-hit code decided: only palette colours, green and yellow
/// (known opaque, fallback) under `raw4`/`tree4`, white under `texture`, no green under
/// `opaque`, the blue tint where the micromap skipped transparent micro-triangles.
#[test]
fn the_overlay_colours_hits_by_their_state() {
    let Some(ctx) = adapter_or_skip() else { return };
    let scene = builtin();
    let bake4 = bake(&scene, Format::FourState, None);
    let (w, h) = (96, 72);
    for (method, maps) in [
        (Method::Opaque, None),
        (Method::Texture, None),
        (Method::TREE4, Some(&bake4)),
        (Method::TREE4_LO, Some(&bake4)),
        (Method::TREE4_CR, Some(&bake4)),
    ] {
        let flat = TraceScene::new(&scene, method, maps).expect("flattens");
        let frame = flat.frame(&flat.default_camera(), w, h).expect("frame");
        let (image, counters) =
            gpu_frame_view(&ctx, &flat, w, h, View::OmmStates).expect("renders");
        let (_, shaded) = gpu_frame(&ctx, &flat, w, h).expect("renders");
        assert_eq!(counters.rays, w * h, "{method}: primary rays only");
        assert!(
            counters.rays < shaded.rays,
            "{method}: the shaded frame has shadow rays"
        );
        let color = |c: [f32; 3]| flat.encode_rgb(&frame, c);
        let half = |a: [f32; 3], b: [f32; 3]| std::array::from_fn(|i| 0.5 * a[i] + 0.5 * b[i]);
        let mut palette = Vec::new();
        for base in [
            layout::OVERLAY_MISS,
            layout::OVERLAY_GEOMETRY,
            layout::OVERLAY_KNOWN_OPAQUE,
            layout::OVERLAY_FALLBACK,
            layout::OVERLAY_TESTED,
        ] {
            let blue = half(base, layout::OVERLAY_SKIPPED_TRANSPARENT);
            for c in [base, blue] {
                palette.push(color(c));
                palette.push(color(half(c, layout::OVERLAY_SKIPPED_TESTED)));
            }
        }
        let count = |c: [f32; 3]| image.iter().filter(|&&p| p == color(c)).count();
        assert!(
            image.iter().all(|p| palette.contains(p)),
            "{method}: only palette colours"
        );
        let (green, yellow, white) = (
            count(layout::OVERLAY_KNOWN_OPAQUE),
            count(layout::OVERLAY_FALLBACK),
            count(layout::OVERLAY_TESTED),
        );
        let blue = image
            .iter()
            .filter(|&&p| {
                [
                    layout::OVERLAY_MISS,
                    layout::OVERLAY_GEOMETRY,
                    layout::OVERLAY_KNOWN_OPAQUE,
                ]
                .iter()
                .any(|&b| p == color(half(b, layout::OVERLAY_SKIPPED_TRANSPARENT)))
            })
            .count();
        eprintln!("{method}: green {green}, yellow {yellow}, white {white}, blue-tinted {blue}");
        match method {
            Method::Opaque => assert_eq!(green + yellow + white + blue, 0, "{method}"),
            Method::Texture => assert!(white > 0 && green + yellow + blue == 0, "{method}"),
            _ => assert!(
                green > 0 && yellow > 0 && blue > 0 && white == 0,
                "{method}"
            ),
        }
    }
}

/// A blob split over the eight blob bindings (`gpu::scene_buffers`: what lets a scene past
/// the device's storage binding limit bind at all) renders every method's frames exactly as
/// the whole blob in one binding does, pixels and counters, in both views; and a blob past the
/// eight bindings is an error that says so.
#[test]
fn a_blob_split_over_the_blob_bindings_renders_the_same_frames() {
    let Some(ctx) = adapter_or_skip() else { return };
    let (w, h) = (64, 48);
    for flat in builtin_per_method() {
        let method = flat.method;
        let words = flat.blob.len() as u64;
        // The smallest part of which eight hold the blob: it then reaches five to eight.
        let parts = BLOB_PARTS as u64;
        let shift = (2..30).find(|&s| parts << s >= words).expect("a shift");
        let split = ctx.with_blob_part_shift(shift);
        assert!(split.blob_part_words() < words, "{method}: {words} words");
        for view in [View::Shaded, View::OmmStates] {
            let whole = gpu_frame_view(&ctx, &flat, w, h, view).expect("renders whole");
            let parts = gpu_frame_view(&split, &flat, w, h, view).expect("renders split");
            let differ = whole.0.iter().zip(&parts.0).filter(|(a, b)| a != b).count();
            assert_eq!(differ, 0, "{method} {view:?}: pixels differ");
            assert_eq!(whole.1, parts.1, "{method} {view:?}: counters differ");
        }
        let renderer = Renderer::new(&split, &flat, w, h).expect("uploads");
        assert_eq!(
            renderer.scene.blob_bindings,
            split.blob_bindings(flat.blob.len())
        );
        assert!(
            renderer.scene.blob_bindings > BLOB_PARTS / 2,
            "{method}: {}",
            renderer.scene.blob_bindings
        );
        // A pipeline that reads the blob whole, or from one binding fewer than the scene
        // fills, does not run it.
        let parts = renderer.scene.blob_bindings as u32;
        assert_eq!(split.blob_parts(flat.blob.len()), parts);
        for fewer in [1, parts - 1] {
            let pipeline = Arc::new(
                TracePipeline::new(&split, &renderer.scene.layout, method, flat.effects, fewer)
                    .expect("compiles"),
            );
            let layout = &renderer.scene.layout;
            match Renderer::with_pipeline(&split, &flat, layout, pipeline, w, h) {
                Err(GpuError::Validation { message, .. }) => {
                    assert!(message.contains("split"), "{message}")
                }
                other => panic!("{method}: a {fewer}-binding pipeline on {parts} gave {other:?}"),
            }
        }
        match Renderer::new(&ctx.with_blob_part_shift(shift - 1), &flat, w, h) {
            Err(GpuError::BlobTooLarge { bytes, parts, .. }) => {
                assert_eq!((bytes, parts), (4 * words, BLOB_PARTS))
            }
            other => panic!("{method}: a blob past its bindings gave {other:?}"),
        }
    }
}
