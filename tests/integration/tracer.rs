//! `ommscope::tracer`: the one frame loop. The geometry is built once per scene whatever the
//! methods and bakes; a measurement gives the frames its plan asks for, summarised by the one
//! quantile code; a click replays the pixel with the drawn method, so the picked triangle is
//! the one the image shows (checked against the GPU's triangle-id image); `bench SCENE` rows
//! carry the tracer and the quantiles.

use std::sync::Arc;

use ommscope::gpu::{GpuContext, View};
use ommscope::micromap::bake::LevelChoice;
use ommscope::micromap::index::Level;
use ommscope::micromap::state::Format;
use ommscope::scene::bake::{BakeSettings, micromaps_for};
use ommscope::scene::{Scene, load};
use ommscope::trace::bvh::builds_on_this_thread;
use ommscope::trace::{Method, TraceGeometry, TraceScene};
use ommscope::tracer::{Device, FramePlan, Summary, Tracer, Traversal};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

use super::cli::{json_of, ommscope};

fn gpu_or_skip() -> Option<Device> {
    match GpuContext::new() {
        Ok(ctx) => Some(Device::gpu(ctx).expect("the scene layout")),
        Err(e) => {
            if std::env::var("OMMSCOPE_REQUIRE_GPU").as_deref() == Ok("1") {
                panic!("OMMSCOPE_REQUIRE_GPU=1 but no GPU: {e}");
            }
            eprintln!("SKIPPED: no GPU adapter ({e}); set OMMSCOPE_REQUIRE_GPU=1 to fail instead");
            None
        }
    }
}

fn bake(scene: &Scene, format: Format, level: u32) -> ommscope::micromap::micromaps::Micromaps {
    let settings = BakeSettings {
        level: LevelChoice::Fixed(Level::new(level).unwrap()),
        format,
        ..BakeSettings::default()
    };
    micromaps_for(scene, &settings, &|_, _| {})
        .unwrap()
        .micromaps
}

/// The format a method reads, baked at `level`, or nothing.
fn maps_for(
    scene: &Scene,
    method: Method,
    level: u32,
) -> Option<ommscope::micromap::micromaps::Micromaps> {
    method.micromap_format().map(|f| bake(scene, f, level))
}

#[test]
fn every_method_and_bake_shares_one_bvh() {
    let scene = load::open("builtin").unwrap();
    let before = builds_on_this_thread();
    let geometry = TraceGeometry::new(&scene).unwrap();
    assert_eq!(builds_on_this_thread() - before, 1);
    for level in [2, 4] {
        for method in Method::available() {
            let maps = maps_for(&scene, method, level);
            let flat =
                TraceScene::with_geometry(geometry.clone(), &scene, method, maps.as_ref()).unwrap();
            assert!(Arc::ptr_eq(&flat.geometry, &geometry));
            // The same arrays as a flattening of its own.
            let own = TraceScene::new(&scene, method, maps.as_ref()).unwrap();
            assert_eq!(flat.shades, own.shades, "{method}");
            assert_eq!(flat.blob, own.blob, "{method}");
            assert_eq!(flat.geometry.nodes, own.geometry.nodes);
        }
    }
    let methods = Method::available().count() as u64;
    // One shared build, plus one per `TraceScene::new` above (which the counter does see).
    assert_eq!(builds_on_this_thread() - before, 1 + 2 * methods);
    // A geometry of another scene is refused, not misused.
    let other = load::open(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/scenes/GlassVaseFlowers/GlassVaseFlowers.gltf"
    ))
    .unwrap();
    assert!(TraceScene::with_geometry(geometry, &other, Method::Texture, None).is_err());
}

#[test]
fn measure_gives_the_planned_frames_and_their_summary() {
    let scene = load::open("builtin").unwrap();
    let flat = Arc::new(TraceScene::new(&scene, Method::Texture, None).unwrap());
    let camera = flat.default_camera();
    let mut devices = vec![Device::cpu()];
    devices.extend(gpu_or_skip());
    let mut images = Vec::new();
    for device in &devices {
        let mut tracer = Tracer::new(device, flat.clone(), Traversal::Bvh, (40, 30)).unwrap();
        let plan = FramePlan::fixed(camera, 2, 5);
        let stats = tracer.measure(&plan).unwrap();
        assert_eq!(stats.series_ms.len(), 5);
        assert_eq!(stats.warmup, 2);
        assert_eq!(Some(stats.summary), Summary::of(&stats.series_ms));
        assert_eq!(stats.clock, device.clock());
        let s = stats.summary;
        assert!(s.min_ms <= s.median_ms && s.median_ms <= s.p95_ms && s.p95_ms <= s.max_ms);
        // One camera: every frame has the same counters, so their mean is one frame's.
        let one = tracer.frame(&camera, View::Shaded, false).unwrap().counters;
        assert_eq!(stats.counters.rays, one.rays as f64);
        assert_eq!(stats.counters.any_hits, one.any_hits as f64);
        let image = stats.first_image.expect("the plan keeps the first image");
        assert_eq!(image.len(), 40 * 30);
        images.push(image);
    }
    // Through the one tracer type, the GPU's image is the CPU twin's.
    if let [cpu, gpu] = &images[..] {
        assert_eq!(cpu, gpu);
    }
    // The CPU tracer has our BVH only.
    assert!(Tracer::new(&Device::cpu(), flat, Traversal::Rq, (8, 8)).is_err());
}

/// For random pixels over several scenes and methods, the triangle a click picks (the pixel's
/// ray replayed on the CPU twin with the drawn method) is the one in the GPU's triangle-id
/// image of that method; and the methods' images differ, so a pick that ignored the method
/// would fail here.
#[test]
fn the_picked_triangle_is_the_one_in_the_image() {
    let Some(gpu) = gpu_or_skip() else { return };
    let shared = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/scenes");
    let scenes = [
        "builtin".to_owned(),
        format!("{shared}/GlassVaseFlowers/GlassVaseFlowers.gltf"),
        format!("{shared}/GlassBrokenWindow/GlassBrokenWindow.gltf"),
    ];
    let (w, h) = (96, 64);
    let mut rng = SmallRng::seed_from_u64(7);
    let mut checked = 0;
    for spec in &scenes {
        let scene = load::open(spec).unwrap();
        let geometry = TraceGeometry::new(&scene).unwrap();
        let mut id_images = Vec::new();
        for method in [
            Method::Opaque,
            Method::Texture,
            Method::RAW2,
            Method::RAW4,
            Method::TREE2_LO,
        ] {
            let maps = maps_for(&scene, method, 3);
            let flat = Arc::new(
                TraceScene::with_geometry(geometry.clone(), &scene, method, maps.as_ref()).unwrap(),
            );
            let camera = flat.default_camera();
            let mut tracer = Tracer::new(&gpu, flat, Traversal::Bvh, (w, h)).unwrap();
            let ids = tracer
                .frame(&camera, View::TriangleIds, true)
                .unwrap()
                .pixels
                .unwrap();
            for _ in 0..300 {
                let (x, y) = (rng.random_range(0..w), rng.random_range(0..h));
                let picked = tracer.pick(&camera, x, y).unwrap();
                let shown = ids[(y * w + x) as usize];
                assert_eq!(
                    picked.map_or(0, |p| p.triangle + 1),
                    shown,
                    "{spec}, {method}, pixel ({x}, {y})"
                );
                checked += 1;
            }
            id_images.push((method, ids));
        }
        let opaque = &id_images[0].1;
        let texture = &id_images[1].1;
        if scene.masked_triangles().is_empty() {
            continue;
        }
        assert_ne!(
            opaque, texture,
            "{spec}: the alpha test changes what is hit"
        );
    }
    assert_eq!(checked, 3 * 5 * 300);
}

/// `bench SCENE --json`: one row per method and tracer, each with the tracer, the quantiles
/// and the outlier count; `cpu` rows carry their ratio to the `gpu` row.
#[test]
fn bench_rows_carry_the_tracer_and_quantiles() {
    let gpu = gpu_or_skip().is_some();
    let tracers = if gpu { "gpu,cpu" } else { "cpu" };
    let doc = json_of(&ommscope(&[
        "bench",
        "builtin",
        "--methods",
        "opaque,raw2",
        "--tracer",
        tracers,
        "--frames",
        "4",
        "--warmup",
        "1",
        "--size",
        "48x32",
        "--json",
    ]));
    let rows = doc["rows"].as_array().unwrap();
    let expect: Vec<&str> = tracers.split(',').collect();
    assert_eq!(rows.len(), 2 * expect.len());
    for row in rows {
        let tracer = row["tracer"].as_str().unwrap();
        assert!(expect.contains(&tracer), "{row}");
        let f = |k: &str| row[k].as_f64().unwrap_or_else(|| panic!("{k} in {row}"));
        let (min, median, p95, max) = (f("min_ms"), f("median_ms"), f("p95_ms"), f("max_ms"));
        assert!(min <= median && median <= p95 && p95 <= max, "{row}");
        assert!(row["outliers"].as_u64().unwrap() <= 4);
        assert_eq!(row["series_ms"].as_array().unwrap().len(), 4);
        let ratio = &row["ratio_to_gpu"];
        if tracer == "cpu" && gpu {
            assert!(ratio.as_f64().unwrap() > 0.0);
        } else {
            assert!(ratio.is_null(), "{row}");
        }
    }
    let bad = ommscope(&["bench", "builtin", "--tracer", "tpu"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("unknown tracer 'tpu'"));
}
