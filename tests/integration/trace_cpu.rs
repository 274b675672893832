//! The BVH and the CPU reference tracer, without a GPU.

use glam::Vec3;
use ommscope::micromap::bake::LevelChoice;
use ommscope::micromap::index::Level;
use ommscope::micromap::state::Format;
use ommscope::scene::bake::{BakeSettings, bake_scene};
use ommscope::scene::load;
use ommscope::trace::bvh::{Bvh, STACK_SIZE};
use ommscope::trace::{Camera, Method, MethodError, TraceError, TraceScene};

fn builtin() -> ommscope::scene::Scene {
    load::open("builtin").expect("the built-in scene loads")
}

fn save(name: &str, width: u32, pixels: &[u32]) {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    let bytes: Vec<u8> = pixels.iter().flat_map(|p| p.to_le_bytes()).collect();
    let height = pixels.len() as u32 / width;
    let img = image::RgbaImage::from_raw(width, height, bytes).expect("size matches");
    img.save(dir.join(name)).expect("png written");
}

#[test]
fn bvh_of_the_builtin_scene_is_valid() {
    let scene = builtin();
    let corners: Vec<[Vec3; 3]> = scene.triangles.iter().map(|t| t.positions).collect();
    let bvh = Bvh::build(&corners);
    let stats = bvh.validate(&corners).expect("valid");
    assert!(stats.depth < STACK_SIZE);
    assert!(stats.mean_leaf <= 8.0);
    // Deterministic.
    assert_eq!(Bvh::build(&corners), bvh);
}

#[test]
fn bvh_of_degenerate_inputs() {
    // One triangle, coincident triangles (median splits), a long row (deep SAH).
    let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
    for corners in [
        vec![tri],
        vec![tri; 1000],
        (0..5000)
            .map(|i| tri.map(|p| p + Vec3::X * (i as f32).powi(2) * 1e-3))
            .collect::<Vec<_>>(),
        vec![[Vec3::ONE; 3]; 17],
    ] {
        let bvh = Bvh::build(&corners);
        let stats = bvh.validate(&corners).expect("valid");
        assert!(stats.depth < STACK_SIZE, "depth {}", stats.depth);
    }
}

#[test]
fn empty_scene_and_bad_sizes_are_errors() {
    let scene = ommscope::scene::Scene::default();
    assert!(matches!(
        TraceScene::new(&scene, Method::Texture, None),
        Err(TraceError::EmptyScene(_))
    ));
    let flat = TraceScene::new(&builtin(), Method::Opaque, None).expect("flattens");
    let camera = flat.default_camera();
    assert!(matches!(
        flat.frame(&camera, 0, 10),
        Err(TraceError::Size { .. })
    ));
    assert!(Camera::parse("1,2,3").is_err());
    assert!(
        Camera::parse("0,1,0,0,0,0").is_err(),
        "looking straight down +Y's axis"
    );
    assert!(Camera::parse("0,1,5,0,1,0,60").is_ok());
}

#[test]
fn methods_without_their_data_or_support_are_errors() {
    let scene = builtin();
    assert!(matches!(
        TraceScene::new(&scene, Method::RAW4, None),
        Err(TraceError::Micromaps { .. })
    ));
    for m in [Method::FAST_BUILD, Method::FAST_TRACE] {
        assert!(matches!(
            TraceScene::new(&scene, m, None),
            Err(TraceError::Method(MethodError::Unavailable { .. }))
        ));
    }
    assert!(matches!(
        "nope".parse::<Method>(),
        Err(MethodError::Unknown(_))
    ));
}

/// Renders the built-in scene with every method on the CPU: `texture` and `raw4` agree
/// exactly, the tree methods equal their raw twins, `opaque` differs.
#[test]
fn cpu_methods_on_the_builtin_scene() {
    let scene = builtin();
    let settings = |format| BakeSettings {
        level: LevelChoice::Fixed(Level::new(6).expect("level")),
        format,
        ..BakeSettings::default()
    };
    let bake4 = bake_scene(&scene, &settings(Format::FourState), &|_, _| {}).unwrap();
    let bake2 = bake_scene(&scene, &settings(Format::TwoState), &|_, _| {}).unwrap();
    let (w, h) = (160, 120);
    let mut images = Vec::new();
    for method in [
        Method::Opaque,
        Method::Texture,
        Method::Bitmask,
        Method::RAW2,
        Method::RAW4,
        Method::TREE2,
        Method::TREE4,
        Method::TREE2_LO,
        Method::TREE4_LO,
        Method::TREE2_CR,
        Method::TREE4_CR,
    ] {
        let maps = match method.micromap_format() {
            Some(Format::TwoState) => Some(&bake2.micromaps),
            Some(Format::FourState) => Some(&bake4.micromaps),
            None => None,
        };
        let flat = TraceScene::new(&scene, method, maps).expect("flattens");
        let frame = flat.frame(&flat.default_camera(), w, h).expect("frame");
        let (pixels, counters) = flat.render_cpu(&frame);
        eprintln!("{method}: {counters:?}");
        save(&format!("cpu_{method}.png"), w, &pixels);
        images.push((method, pixels, counters));
    }
    let get = |m: Method| images.iter().find(|i| i.0 == m).expect("rendered");
    let (texture, raw4, opaque) = (get(Method::Texture), get(Method::RAW4), get(Method::Opaque));
    assert_eq!(texture.1, raw4.1, "4-state + fallback is exact");
    // The succinct trees encode the same bake: the same pixels and counters as raw.
    for (tree, raw) in [
        (Method::TREE4, Method::RAW4),
        (Method::TREE4_LO, Method::RAW4),
        (Method::TREE4_CR, Method::RAW4),
        (Method::TREE2, Method::RAW2),
        (Method::TREE2_LO, Method::RAW2),
        (Method::TREE2_CR, Method::RAW2),
    ] {
        assert_eq!(get(tree).1, get(raw).1, "{tree} renders as {raw}");
        assert_eq!(get(tree).2, get(raw).2, "{tree} counts as {raw}");
    }
    assert!(raw4.2.fallbacks < raw4.2.any_hits);
    assert_eq!(opaque.2.any_hits, 0);
    let differ = |a: &[u32], b: &[u32]| a.iter().zip(b).filter(|(x, y)| x != y).count();
    assert!(differ(&texture.1, &opaque.1) > (w * h / 50) as usize);
}
