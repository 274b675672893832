//! The effects a frame simulates (`trace::effects`): what each scene calls for, pipelines
//! that hold no code for an effect they lack, the known-answer scene on the CPU and the GPU,
//! and the CPU twin equal to the GPU on the shared scenes' glass.

use std::collections::HashSet;

use ommscope::gpu::{GpuContext, Renderer, View};
use ommscope::micromap::bake::LevelChoice;
use ommscope::scene::bake::{BakeSettings, bake_scene};
use ommscope::scene::generate::known_answer as ka;
use ommscope::scene::{Scene, load};
use ommscope::trace::effects::{
    EFFECT_ALPHA_TEST, EFFECT_BLEND, EFFECT_LIGHTS, EFFECT_TRANSMISSION,
};
use ommscope::trace::layout::GpuFrame;
use ommscope::trace::{Camera, EffectsChoice, Method, TraceEffects, TraceGeometry, TraceScene};

fn adapter_or_skip() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            if std::env::var("OMMSCOPE_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("OMMSCOPE_REQUIRE_GPU=1 but no GPU: {e}");
            }
            eprintln!("SKIPPED: no GPU adapter ({e}); set OMMSCOPE_REQUIRE_GPU=1 to fail instead");
            None
        }
    }
}

fn shared(name: &str) -> Scene {
    let path = format!(
        "{}/../shared/scenes/{name}/{name}.gltf",
        env!("CARGO_MANIFEST_DIR")
    );
    load::open(&path).expect("shared scene loads")
}

fn flatten(scene: &Scene, method: Method, effects: TraceEffects) -> TraceScene {
    let bake = method.micromap_format().map(|format| {
        let settings = BakeSettings {
            level: LevelChoice::default(),
            format,
            ..BakeSettings::default()
        };
        bake_scene(scene, &settings, &|_, _| {}).unwrap()
    });
    let geometry = TraceGeometry::new(scene).expect("geometry");
    TraceScene::with_effects(
        geometry,
        scene,
        method,
        bake.as_ref().map(|b| &b.micromaps),
        bake.as_ref().map(|b| &b.blend_micromaps),
        effects,
    )
    .expect("flattens")
}

#[test]
fn each_scene_calls_for_its_effects_and_the_list_parses() {
    let builtin = load::open("builtin").unwrap();
    assert_eq!(TraceEffects::of(&builtin), TraceEffects::ALPHA_TEST);
    let vase = shared("GlassVaseFlowers");
    assert_eq!(
        TraceEffects::of(&vase),
        TraceEffects::ALL.with(EFFECT_LIGHTS, false)
    );
    let lamp = shared("StainedGlassLamp");
    assert!(TraceEffects::of(&lamp).has(EFFECT_BLEND));
    assert!(!TraceEffects::of(&lamp).has(EFFECT_TRANSMISSION));
    let window = shared("GlassBrokenWindow");
    assert!(TraceEffects::of(&window).has(EFFECT_TRANSMISSION));
    assert!(TraceEffects::of(&window).has(EFFECT_ALPHA_TEST));
    assert_eq!(
        TraceEffects::of(&ka::scene()).bits(),
        EFFECT_BLEND | EFFECT_TRANSMISSION
    );

    let set = |s: &str| match EffectsChoice::parse(s).unwrap() {
        EffectsChoice::Set(set) => set,
        EffectsChoice::Auto => panic!("{s} is not a set"),
    };
    assert_eq!(EffectsChoice::parse("auto").unwrap(), EffectsChoice::Auto);
    assert_eq!(set("none"), TraceEffects::NONE);
    assert_eq!(set("alpha-test"), TraceEffects::ALPHA_TEST);
    assert_eq!(
        set(" blend , alpha-test ").bits(),
        EFFECT_BLEND | EFFECT_ALPHA_TEST
    );
    assert_eq!(
        set("alpha-test,blend,transmission,lights"),
        TraceEffects::ALL
    );
    assert_eq!(
        TraceEffects::ALL.to_string(),
        "alpha-test,blend,transmission,lights"
    );
    assert_eq!(set("lights").bits(), EFFECT_LIGHTS);
    let err = EffectsChoice::parse("alpha-test,glow").unwrap_err();
    assert!(err.contains("unknown effect 'glow'"), "{err}");
    // One sun needs no light loop; a spot light does.
    assert!(!TraceEffects::of(&builtin).has(EFFECT_LIGHTS));
    assert_eq!(TraceEffects::of(&ka::spot_scene()).bits(), EFFECT_LIGHTS);
}

// ---------------------------------------------------------------------------------------
// No code for an effect the set lacks.

/// Evaluates a boolean expression of `f` whose value the constants fix, or `None`.
fn constant_bool(
    module: &naga::Module,
    f: &naga::Function,
    e: naga::Handle<naga::Expression>,
) -> Option<bool> {
    use naga::{BinaryOperator as B, Expression as E, Literal, UnaryOperator as U};
    let global = |h: naga::Handle<naga::Expression>| match module.global_expressions[h] {
        E::Literal(Literal::Bool(b)) => Some(b),
        _ => None,
    };
    match f.expressions[e] {
        E::Literal(Literal::Bool(b)) => Some(b),
        E::Constant(c) => global(module.constants[c].init),
        E::Unary {
            op: U::LogicalNot,
            expr,
        } => constant_bool(module, f, expr).map(|b| !b),
        // `a && b` is false as soon as one side is (`||`: true); else known when both are.
        E::Binary {
            op: op @ (B::LogicalAnd | B::LogicalOr),
            left,
            right,
        } => {
            let decides = op == B::LogicalOr;
            match (
                constant_bool(module, f, left),
                constant_bool(module, f, right),
            ) {
                (Some(x), _) | (_, Some(x)) if x == decides => Some(decides),
                (Some(_), Some(_)) => Some(!decides),
                _ => None,
            }
        }
        _ => None,
    }
}

/// Adds the functions `block` can call to `reached`, following only the taken side of an
/// `if` whose condition the constants fix and stopping after a statement that surely leaves
/// the block. Whether the block surely leaves (returns, breaks, continues).
fn walk(
    module: &naga::Module,
    f: &naga::Function,
    block: &naga::Block,
    reached: &mut HashSet<String>,
) -> bool {
    use naga::Statement as S;
    for statement in block.iter() {
        let leaves = match statement {
            S::Block(b) => walk(module, f, b, reached),
            S::If {
                condition,
                accept,
                reject,
            } => match constant_bool(module, f, *condition) {
                Some(true) => walk(module, f, accept, reached),
                Some(false) => walk(module, f, reject, reached),
                None => {
                    let a = walk(module, f, accept, reached);
                    let r = walk(module, f, reject, reached);
                    a && r
                }
            },
            S::Switch { cases, .. } => {
                for case in cases {
                    walk(module, f, &case.body, reached);
                }
                false
            }
            S::Loop {
                body, continuing, ..
            } => {
                walk(module, f, body, reached);
                walk(module, f, continuing, reached);
                false
            }
            S::Call { function, .. } => {
                let callee = &module.functions[*function];
                let name = callee.name.clone().unwrap_or_default();
                if reached.insert(name) {
                    walk(module, callee, &callee.body, reached);
                }
                false
            }
            S::Return { .. } | S::Break | S::Continue | S::Kill => true,
            _ => false,
        };
        if leaves {
            return true;
        }
    }
    false
}

/// The functions the trace pipeline's entry point can reach with `METHOD` and `EFFECTS` set
/// as `TracePipeline::new` sets them (naga's own override processing, then the walk).
fn reachable(method: Method, effects: TraceEffects) -> HashSet<String> {
    let module = naga::front::wgsl::parse_str(&ommscope::gpu::shaders::trace_module()).unwrap();
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .unwrap();
    let constants = naga::back::PipelineConstants::from_iter([
        ("METHOD".to_owned(), method.code() as f64),
        ("EFFECTS".to_owned(), effects.bits() as f64),
    ]);
    let (module, _) = naga::back::pipeline_constants::process_overrides(
        &module,
        &info,
        Some((naga::ShaderStage::Compute, "main")),
        &constants,
    )
    .unwrap();
    let entry = module
        .entry_points
        .iter()
        .find(|e| e.name == "main")
        .unwrap();
    let mut reached = HashSet::new();
    walk(&module, &entry.function, &entry.function.body, &mut reached);
    reached
}

/// Each effect's code (the method's any-hit for alpha-test, `blend_alpha` for blend,
/// `transmitted` for transmission, `layer_hit` for either layered one, `punctual_lights` for
/// lights) is reachable from the
/// pipeline's entry point exactly when its effect is compiled in: what is built for builtin
/// holds no blend or transmission path, what is built for GlassVaseFlowers holds both.
#[test]
fn a_pipeline_holds_no_code_for_an_effect_it_lacks() {
    let builtin = TraceEffects::of(&load::open("builtin").unwrap());
    let vase = TraceEffects::of(&shared("GlassVaseFlowers"));
    let sets = [
        TraceEffects::NONE,
        builtin,
        TraceEffects::from_bits(EFFECT_BLEND),
        TraceEffects::from_bits(EFFECT_TRANSMISSION),
        TraceEffects::from_bits(EFFECT_LIGHTS),
        vase,
        TraceEffects::ALL,
    ];
    // The function that only each effect's paths call.
    let marks = [
        (EFFECT_ALPHA_TEST, "any_hit"),
        (EFFECT_BLEND, "blend_alpha"),
        (EFFECT_TRANSMISSION, "transmitted"),
        (EFFECT_BLEND | EFFECT_TRANSMISSION, "layer_hit"),
        (EFFECT_LIGHTS, "punctual_lights"),
    ];
    for method in [Method::Texture, Method::RAW4] {
        for set in sets {
            let reached = reachable(method, set);
            assert!(
                reached.contains("radiance"),
                "{method} {set}: the walk reaches shading"
            );
            for (bits, name) in marks {
                assert_eq!(
                    reached.contains(name),
                    set.has(bits),
                    "{method} with effects {set}: {name} reachable?"
                );
            }
        }
    }
    assert_eq!(builtin, TraceEffects::ALPHA_TEST);
    assert!(!reachable(Method::Opaque, builtin).contains("any_hit"));
}

// ---------------------------------------------------------------------------------------
// The known-answer scene.

/// The 8-bit sRGB encoding of linear `c` (the transfer function, rounded).
fn srgb8(c: f32) -> i32 {
    let c = (c as f64).clamp(0.0, 1.0);
    let s = if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as i32
}

/// The pixel whose ray passes closest to world point `(x, y, z)` for the known-answer camera
/// (looking down −z from `ka::EYE`).
fn pixel_of(frame: &GpuFrame, x: f32, y: f32, z: f32) -> (u32, u32) {
    let (w, h) = (frame.width as f64, frame.height as f64);
    let half_h = ((ka::VFOV_DEGREES as f64).to_radians() * 0.5).tan();
    let half_w = half_h * w / h;
    let d = ka::EYE.z as f64 - z as f64;
    let u = x as f64 / d / half_w;
    let v = y as f64 / d / half_h;
    (
        ((u + 1.0) / 2.0 * w - 0.5).round() as u32,
        ((1.0 - v) / 2.0 * h - 0.5).round() as u32,
    )
}

/// The known answers, linear RGB, from the model by hand: every surface is lit at normal
/// incidence, so a surface of albedo `c` whose sun ray passes `s` shows `c·(A + S·s)`.
/// A probe: its name, a world point, the expected linear RGB there.
type Probe = (&'static str, (f32, f32, f32), [f32; 3]);

fn known_answers(frame: &GpuFrame) -> Vec<Probe> {
    let (ambient, sun) = (frame.ambient, frame.sun_strength);
    let lit = |c: [f32; 3], pass: [f32; 3]| -> [f32; 3] {
        std::array::from_fn(|i| c[i] * (ambient + sun * pass[i]))
    };
    let a = ka::BLEND_ALPHA;
    let blended = |back: [f32; 3]| -> [f32; 3] {
        let front = lit(ka::BLEND_COLOR, [1.0; 3]);
        let behind = lit(back, [1.0 - a; 3]);
        std::array::from_fn(|i| a * front[i] + (1.0 - a) * behind[i])
    };
    // Transmission 1 less the 4% glass reflectance; one crossing of the volume multiplies by
    // its attenuation colour (thickness = attenuation distance).
    let t = 0.96f32;
    let through = |back: [f32; 3], tint: [f32; 3]| -> [f32; 3] {
        let pass: [f32; 3] = std::array::from_fn(|i| t * ka::PANE_COLOR[i] * tint[i]);
        let front = lit(ka::PANE_COLOR, [1.0; 3]);
        let behind = lit(back, pass);
        std::array::from_fn(|i| (1.0 - t) * front[i] + pass[i] * behind[i])
    };
    vec![
        ("red, uncovered", (-1.5, 0.0, 0.0), lit(ka::RED, [1.0; 3])),
        (
            "green, uncovered",
            (1.5, 0.0, 0.0),
            lit(ka::GREEN, [1.0; 3]),
        ),
        ("blend over red", (-1.5, 1.0, 1.0), blended(ka::RED)),
        ("blend over green", (1.5, 1.0, 1.0), blended(ka::GREEN)),
        (
            "thin pane over red",
            (-1.5, -1.0, 1.0),
            through(ka::RED, [1.0; 3]),
        ),
        (
            "volume pane over green",
            (1.5, -1.0, 1.0),
            through(ka::GREEN, ka::VOLUME_COLOR),
        ),
    ]
}

/// Within 2 of 255 per channel (the tracers encode through a 4096-entry table).
const TOLERANCE: i32 = 2;

fn check_known_answers(who: &str, frame: &GpuFrame, pixels: &[u32]) {
    for (name, (x, y, z), linear) in known_answers(frame) {
        let (px, py) = pixel_of(frame, x, y, z);
        let got = pixels[(py * frame.width + px) as usize].to_le_bytes();
        for c in 0..3 {
            let want = srgb8(linear[c]);
            assert!(
                (got[c] as i32 - want).abs() <= TOLERANCE,
                "{who}, {name} at pixel ({px}, {py}), channel {c}: got {}, want {want} \
                 (linear {:?})",
                got[c],
                linear
            );
        }
    }
}

fn known_answer_frame(flat: &TraceScene) -> GpuFrame {
    let camera = Camera {
        eye: ka::EYE,
        target: glam::Vec3::ZERO,
        up: glam::Vec3::Y,
        vfov_degrees: ka::VFOV_DEGREES,
    };
    flat.frame(&camera, 96, 72).unwrap()
}

/// A 50 % alpha plane over two coloured quads, a thin transmissive pane and one with a
/// volume give the colours the model gives by hand, within 2/255, on the CPU and on the GPU
/// (and the GPU's image is the CPU's, bit for bit). Without the layered effects the plane
/// and the panes are opaque.
#[test]
fn the_known_answer_scene_shows_the_expected_colours() {
    let scene = ka::scene();
    let flat = flatten(&scene, Method::Texture, TraceEffects::of(&scene));
    let frame = known_answer_frame(&flat);
    let (cpu, counters) = flat.render_cpu(&frame);
    check_known_answers("cpu", &frame, &cpu);
    assert!(
        counters.layers > 0 && counters.layer_any_hits > 0,
        "{counters:?}"
    );

    // Traced as opaque, the blend plane shows its own colour, fully lit.
    let opaque = flatten(&scene, Method::Texture, TraceEffects::ALPHA_TEST);
    let frame_opaque = known_answer_frame(&opaque);
    let (pixels, counters) = opaque.render_cpu(&frame_opaque);
    assert_eq!((counters.layers, counters.layer_any_hits), (0, 0));
    let (px, py) = pixel_of(&frame_opaque, -1.5, 1.0, 1.0);
    let got = pixels[(py * frame_opaque.width + px) as usize].to_le_bytes();
    let plane: [f32; 3] = std::array::from_fn(|i| {
        ka::BLEND_COLOR[i] * (frame_opaque.ambient + frame_opaque.sun_strength)
    });
    for c in 0..3 {
        assert!(
            (got[c] as i32 - srgb8(plane[c])).abs() <= TOLERANCE,
            "opaque plane {c}"
        );
    }

    let Some(ctx) = adapter_or_skip() else { return };
    let renderer = Renderer::new(&ctx, &flat, frame.width, frame.height).unwrap();
    let result = renderer.render(&frame, true).unwrap();
    let gpu = result.pixels.unwrap();
    check_known_answers("gpu", &frame, &gpu);
    assert_eq!(gpu, cpu, "the GPU image is the CPU's");
    assert_eq!(result.counters, flat.render_cpu(&frame).1);
}

/// On the shared scenes' glass (BLEND, transmission, both with MASK), the GPU's layered
/// frames equal the CPU twin's bit for bit, counters included, with the texture method and
/// 4- and 2-state micromap methods (raw and a tree, blend maps included), and differ from the
/// frames traced with the alpha test alone.
#[test]
fn layered_frames_equal_the_cpu_twin_on_the_shared_scenes() {
    let ctx = adapter_or_skip();
    for name in [
        "GlassVaseFlowers",
        "StainedGlassLamp",
        "GlassBrokenWindow",
        "AlphaBlendModeTest",
    ] {
        let scene = shared(name);
        let effects = TraceEffects::of(&scene);
        assert!(effects.layered(), "{name} calls for a layered effect");
        for method in [
            Method::Texture,
            Method::RAW4,
            Method::RAW2,
            Method::TREE2_CR,
        ] {
            let flat = flatten(&scene, method, effects);
            let (w, h) = (64, 48);
            let frame = flat.frame(&flat.default_camera(), w, h).unwrap();
            let (cpu, counters) = flat.render_cpu(&frame);
            assert!(counters.layers > 0, "{name} {method}: layers composited");
            let plain = flatten(&scene, method, TraceEffects::ALPHA_TEST);
            let (flat_image, _) =
                plain.render_cpu(&plain.frame(&plain.default_camera(), w, h).unwrap());
            assert_ne!(
                cpu, flat_image,
                "{name} {method}: the glass changes the image"
            );
            let Some(ctx) = &ctx else { continue };
            let mut renderer = Renderer::new(ctx, &flat, w, h).unwrap();
            renderer.set_view(View::Shaded);
            let result = renderer.render(&frame, true).unwrap();
            let gpu = result.pixels.unwrap();
            let differ = cpu.iter().zip(&gpu).filter(|(a, b)| a != b).count();
            assert_eq!(differ, 0, "{name} {method}: {differ} pixels differ");
            assert_eq!(result.counters, counters, "{name} {method}");
        }
    }
}

/// The 4-state micromap of a MASK material under a layered set still skips its transparent
/// micro-triangles: raw4 runs fewer texture look-ups than texture on GlassBrokenWindow's
/// masked glass, and composites the same layers.
#[test]
fn micromaps_still_save_texture_tests_under_layers() {
    let scene = shared("GlassBrokenWindow");
    let effects = TraceEffects::of(&scene);
    let tex = flatten(&scene, Method::Texture, effects);
    let raw = flatten(&scene, Method::RAW4, effects);
    let frame = tex.frame(&tex.default_camera(), 64, 48).unwrap();
    let (_, t) = tex.render_cpu(&frame);
    let (_, r) = raw.render_cpu(&frame);
    assert!(r.texture_tests < t.texture_tests, "{r:?} vs {t:?}");
    assert_eq!(r.layers, t.layers, "the same surfaces composited");
}

/// `render --effects alpha-test` traces GlassVaseFlowers' glass as opaque, the default
/// `--effects auto` shows what lies behind it: the two images differ, and the run says which
/// effects it simulated. A bad list is an error that names the effect.
#[test]
fn render_takes_the_effects_and_they_change_the_image() {
    let dir = std::env::temp_dir().join(format!("ommscope-effects-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = format!(
        "{}/../shared/scenes/GlassVaseFlowers/GlassVaseFlowers.gltf",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut images = Vec::new();
    for effects in ["alpha-test", "auto"] {
        let out = dir.join(format!("{effects}.png"));
        let run = super::cli::ommscope(&[
            "render",
            &scene,
            "--cpu",
            "--size",
            "64x48",
            "--effects",
            effects,
            "--out",
            out.to_str().unwrap(),
        ]);
        let stdout = String::from_utf8_lossy(&run.stdout);
        assert!(
            run.status.success(),
            "{effects}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let want = match effects {
            "auto" => "effects alpha-test,blend,transmission (auto)",
            _ => "effects alpha-test (alpha-test)",
        };
        assert!(stdout.contains(want), "{stdout}");
        images.push(image::open(&out).unwrap().to_rgba8().into_raw());
    }
    assert_ne!(images[0], images[1]);
    let bad = super::cli::ommscope(&[
        "render",
        "builtin",
        "--cpu",
        "--effects",
        "blend,fog",
        "--out",
        dir.join("x.png").to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("unknown effect 'fog'"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

// ---------------------------------------------------------------------------------------
// Coverage maps of BLEND materials.

/// Every micro-triangle a blend map calls transparent has alpha exactly 0 at every point
/// sampled in it, every opaque one exactly 1 (the f32 alpha the tracers evaluate, at random
/// barycentrics and at its corners), and the maps know a part of AlphaBlendModeTest's plane.
#[test]
fn blend_maps_know_alpha_0_and_1_exactly() {
    use ommscope::micromap::index::MicroTriangle;
    use ommscope::micromap::micromaps::OmmIndex;
    use ommscope::micromap::state::OpacityState;
    use rand::{RngExt, SeedableRng};
    let mut rng = rand::rngs::SmallRng::seed_from_u64(5);
    for name in ["AlphaBlendModeTest", "StainedGlassLamp"] {
        let scene = shared(name);
        let settings = BakeSettings::default();
        let maps = ommscope::scene::blend_bake::bake_blend(&scene, &settings).unwrap();
        assert_eq!(
            maps.entries.len(),
            ommscope::scene::blend_bake::blended_triangles(&scene).len()
        );
        let (mut known, mut checked) = (0usize, 0usize);
        for e in &maps.entries {
            let tri = &scene.triangles[e.triangle as usize];
            let source = scene.alpha_source(tri.material as usize);
            let alpha = |b: [f32; 2]| -> f32 {
                let w = 1.0 - b[0] - b[1];
                let uv = [
                    w * tri.uvs[0].x + b[0] * tri.uvs[1].x + b[1] * tri.uvs[2].x,
                    w * tri.uvs[0].y + b[0] * tri.uvs[1].y + b[1] * tri.uvs[2].y,
                ];
                match &source {
                    Some(s) => s.test(0.5).alpha_at(uv),
                    None => scene.materials[tri.material as usize].base_color_factor[3],
                }
            };
            let states: Vec<OpacityState> = match e.index {
                OmmIndex::Special(s) => vec![s.0],
                OmmIndex::Map(m) => maps.maps[m as usize].states(),
            };
            let level = match e.index {
                OmmIndex::Special(_) => ommscope::micromap::index::Level::new(0).unwrap(),
                OmmIndex::Map(m) => maps.maps[m as usize].level(),
            };
            for (i, &state) in states.iter().enumerate() {
                let want = match state {
                    OpacityState::Transparent => 0.0,
                    OpacityState::Opaque => 1.0,
                    _ => continue,
                };
                known += 1;
                let micro = MicroTriangle::from_index(i as u32, level).unwrap();
                let n = level.segments() as f32;
                let c = micro.corners.map(|k| [k[0] as f32 / n, k[1] as f32 / n]);
                for _ in 0..8 {
                    let (mut s, mut t): (f32, f32) = (rng.random(), rng.random());
                    if s + t > 1.0 {
                        (s, t) = (1.0 - s, 1.0 - t);
                    }
                    let r = 1.0 - s - t;
                    let b = [
                        r * c[0][0] + s * c[1][0] + t * c[2][0],
                        r * c[0][1] + s * c[1][1] + t * c[2][1],
                    ];
                    assert_eq!(alpha(b), want, "{name} triangle {} micro {i}", e.triangle);
                    checked += 1;
                }
                for corner in c {
                    assert_eq!(alpha(corner), want, "{name} triangle {} corner", e.triangle);
                }
            }
        }
        eprintln!("{name}: {known} known micro-triangles, {checked} points");
        if name == "AlphaBlendModeTest" {
            assert!(known > 0, "{name}: the plane's alpha is 0 or 1 somewhere");
        }
    }
}

/// With any micromap method, a blended hit on a known micro-triangle reads no texture: on
/// AlphaBlendModeTest every micromap method (2- and 4-state, raw and every tree; the blend maps
/// are 4-state in each) draws the image it draws without blend maps pixel for pixel, with the
/// same layers, fewer texture look-ups and some blended any-hits decided by the map; the
/// 4-state methods' image is the texture method's.
#[test]
fn blend_maps_cut_texture_reads_and_keep_the_image() {
    let scene = shared("AlphaBlendModeTest");
    let effects = TraceEffects::of(&scene);
    let texture = flatten(&scene, Method::Texture, effects);
    let frame = texture.frame(&texture.default_camera(), 96, 72).unwrap();
    let (reference, t) = texture.render_cpu(&frame);
    assert_eq!(t.layer_known, 0);
    let methods: Vec<Method> = Method::available()
        .filter(|m| m.micromap_format().is_some())
        .collect();
    assert_eq!(methods.len(), 8, "{methods:?}");
    let differ = |a: &[u32], b: &[u32]| a.iter().zip(b).filter(|(x, y)| x != y).count();
    for method in methods {
        let format = method.micromap_format().unwrap();
        let settings = BakeSettings {
            format,
            ..BakeSettings::default()
        };
        let bake = bake_scene(&scene, &settings, &|_, _| {}).unwrap();
        let geometry = TraceGeometry::new(&scene).unwrap();
        let with = |blend| {
            TraceScene::with_effects(
                geometry.clone(),
                &scene,
                method,
                Some(&bake.micromaps),
                blend,
                effects,
            )
            .unwrap()
        };
        let (maps, none) = (with(Some(&bake.blend_micromaps)), with(None));
        assert!(maps.memory.blend_maps > 0, "{method} packs the blend maps");
        assert_eq!(none.memory.blend_maps, 0);
        let (got, c) = maps.render_cpu(&frame);
        let (want, w) = none.render_cpu(&frame);
        assert_eq!(
            differ(&got, &want),
            0,
            "{method}: the image without blend maps"
        );
        assert_eq!(c.layers, w.layers, "{method}");
        assert!(
            c.layer_known > 0 && w.layer_known == 0,
            "{method}: {c:?} {w:?}"
        );
        assert!(
            c.texture_tests < w.texture_tests,
            "{method}: {c:?} vs {w:?}"
        );
        if format == ommscope::micromap::state::Format::FourState {
            assert_eq!(
                differ(&got, &reference),
                0,
                "{method}: the texture method's image"
            );
        }
    }
}

/// A spot light [`ka::SPOT_HEIGHT`] above a white floor, shining down with a 10° / 20° cone:
/// under it the floor gets ambient + 0.85 · cone · cos / d² (the spot is the brightest light,
/// so the exposure makes it 0.85 at 1 m), full inside the inner cone, the glTF smooth falloff
/// between, ambient alone outside the outer cone; on the CPU and the GPU, within 2/255.
#[test]
fn the_spot_light_lights_its_cone_as_the_model_says() {
    let scene = ka::spot_scene();
    let flat = flatten(&scene, Method::Texture, TraceEffects::of(&scene));
    assert_eq!(flat.light_count, 1);
    let frame = known_answer_frame(&flat);
    let (cpu, _) = flat.render_cpu(&frame);
    let h = ka::SPOT_HEIGHT as f64;
    let (cos_in, cos_out) = (
        (ka::SPOT_INNER_DEGREES as f64).to_radians().cos(),
        (ka::SPOT_OUTER_DEGREES as f64).to_radians().cos(),
    );
    let expect = |r: f64| -> [f32; 3] {
        let d2 = h * h + r * r;
        let cos = h / d2.sqrt();
        let cone = ((cos - cos_out) / (cos_in - cos_out))
            .clamp(0.0, 1.0)
            .powi(2);
        let light = frame.ambient as f64 + 0.85 * cone * cos / d2;
        ka::FLOOR.map(|c| (c as f64 * light) as f32)
    };
    let probes = [
        ("centre", 0.0),
        ("inside the inner cone", h * 5f64.to_radians().tan()),
        ("in the falloff", h * 15f64.to_radians().tan()),
        ("outside the outer cone", h * 30f64.to_radians().tan()),
    ];
    let check = |who: &str, pixels: &[u32]| {
        for (name, r) in probes {
            let (px, py) = pixel_of(&frame, r as f32, 0.0, 0.0);
            let got = pixels[(py * frame.width + px) as usize].to_le_bytes();
            let want = expect(r);
            for c in 0..3 {
                assert!(
                    (got[c] as i32 - srgb8(want[c])).abs() <= TOLERANCE,
                    "{who}, {name} (r = {r:.3}): channel {c} got {}, want {} ({want:?})",
                    got[c],
                    srgb8(want[c])
                );
            }
        }
    };
    check("cpu", &cpu);
    // The falloff lies between the full cone's value and the ambient alone.
    let falloff = expect(h * 15f64.to_radians().tan())[0];
    assert!(falloff < expect(0.0)[0] && falloff > expect(h)[0]);
    let Some(ctx) = adapter_or_skip() else { return };
    let renderer = Renderer::new(&ctx, &flat, frame.width, frame.height).unwrap();
    let gpu = renderer.render(&frame, true).unwrap().pixels.unwrap();
    check("gpu", &gpu);
    assert_eq!(gpu, cpu, "the GPU image is the CPU's");
}

/// The OMM overlay colours a blended hit by what decided it: under a micromap method, green
/// where its coverage map knew the plane is fully there, yellow where the texture had to be
/// read; under `texture`, white (the texture was read). The GPU's overlay is the CPU's.
#[test]
fn the_overlay_shows_what_decided_a_blended_hit() {
    use ommscope::scene::AlphaMode;
    use ommscope::trace::layout::{
        OVERLAY_FALLBACK, OVERLAY_KNOWN_OPAQUE, OVERLAY_SKIPPED_TESTED,
        OVERLAY_SKIPPED_TRANSPARENT, OVERLAY_TESTED,
    };
    let scene = shared("AlphaBlendModeTest");
    let effects = TraceEffects::of(&scene);
    let mix =
        |a: [f32; 3], b: [f32; 3]| -> [f32; 3] { std::array::from_fn(|i| 0.5 * a[i] + 0.5 * b[i]) };
    // Each palette colour with the tints the overlay may add.
    let tinted = |c: [f32; 3]| {
        let blue = mix(c, OVERLAY_SKIPPED_TRANSPARENT);
        [
            c,
            blue,
            mix(c, OVERLAY_SKIPPED_TESTED),
            mix(blue, OVERLAY_SKIPPED_TESTED),
        ]
    };
    let ctx = adapter_or_skip();
    for method in [Method::Texture, Method::RAW4] {
        let flat = flatten(&scene, method, effects);
        let frame = View::OmmStates.apply(&flat.frame(&flat.default_camera(), 96, 72).unwrap());
        let (pixels, _) = flat.render_cpu(&frame);
        let colours = |c: [f32; 3]| tinted(c).map(|rgb| flat.encode_rgb(&frame, rgb));
        let (mut known, mut fallback, mut tested, mut blended) = (0, 0, 0, 0);
        for y in 0..frame.height {
            for x in 0..frame.width {
                let Some(hit) = flat.primary_hit(&frame, x, y) else {
                    continue;
                };
                let m = scene.triangles[hit.scene_triangle as usize].material as usize;
                if scene.materials[m].alpha_mode != AlphaMode::Blend {
                    continue;
                }
                blended += 1;
                let p = pixels[(y * frame.width + x) as usize];
                known += colours(OVERLAY_KNOWN_OPAQUE).contains(&p) as usize;
                fallback += colours(OVERLAY_FALLBACK).contains(&p) as usize;
                tested += colours(OVERLAY_TESTED).contains(&p) as usize;
            }
        }
        eprintln!(
            "{method}: {blended} blended hits: {known} known, {fallback} fallback, {tested} tested"
        );
        assert!(blended > 0);
        match method {
            Method::Texture => assert_eq!((known, fallback, tested), (0, 0, blended)),
            _ => {
                assert!(known > 0 && fallback > 0, "{method}");
                assert_eq!((known + fallback, tested), (blended, 0), "{method}");
            }
        }
        let Some(ctx) = &ctx else { continue };
        let mut renderer = Renderer::new(ctx, &flat, frame.width, frame.height).unwrap();
        renderer.set_view(View::OmmStates);
        let gpu = renderer.render(&frame, true).unwrap().pixels.unwrap();
        assert!(gpu == pixels, "{method}: the GPU's overlay is the CPU's");
    }
}
