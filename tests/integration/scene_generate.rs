//! The generated scenes: the committed built-in asset is current, and every generated file is
//! valid glTF with the documented contents.

use std::path::PathBuf;
use std::process::Command;

use gltf::material::AlphaMode;
use ommscope::micromap::bake::{LevelChoice, Mode};
use ommscope::micromap::index::Level;
use ommscope::micromap::micromaps::OmmIndex;
use ommscope::micromap::state::Format;
use ommscope::scene::bake::{BakeSettings, bake_scene};
use ommscope::scene::generate::{
    BUILTIN_LEAF_CARDS, BUILTIN_MASKED_TRIANGLES, BUILTIN_TRIANGLES, FOREST_ATLAS_SIZE,
    FOREST_CELLS_PER_ATLAS, FOREST_SPRITE_BORDER, FOREST_SPRITE_CELL, ForestAtlases, builtin_glb,
    builtin_glb_bytes, forest_counts, forest_glb, varied_forest_glb,
};
use ommscope::scene::{AlphaMode as SceneAlpha, Scene, load};

/// What a test wants to know about a parsed file.
#[derive(Debug, Default)]
struct Summary {
    triangles: usize,
    masked: usize,
    opaque: usize,
    mask_materials: usize,
    opaque_materials: usize,
    directional_lights: usize,
    /// The light direction (the light node's -Z) of the first directional light.
    sun: Option<[f32; 3]>,
    /// (alpha 0, alpha 255, in between) texel counts of each MASK material's texture.
    mask_alpha: Vec<(String, usize, usize, usize)>,
}

fn rotate(q: [f32; 4], v: [f32; 3]) -> [f32; 3] {
    let [x, y, z, w] = q;
    let u = [x, y, z];
    let cross = |a: [f32; 3], b: [f32; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let t = cross(u, v).map(|c| 2.0 * c);
    let ut = cross(u, t);
    [0, 1, 2].map(|k| v[k] + w * t[k] + ut[k])
}

/// Checks the GLB container by hand: header, two chunks, padding, aligned views.
fn check_container(bytes: &[u8]) {
    let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    assert_eq!(&bytes[0..4], b"glTF");
    assert_eq!(word(4), 2, "GLB version");
    assert_eq!(word(8), bytes.len(), "GLB length field");
    let json_len = word(12);
    assert_eq!(&bytes[16..20], b"JSON");
    assert_eq!(json_len % 4, 0, "JSON chunk padded to 4 bytes");
    let json = &bytes[20..20 + json_len];
    let text = std::str::from_utf8(json).expect("JSON chunk is UTF-8");
    assert_eq!(
        text.trim_end_matches(' '),
        text.trim_end(),
        "JSON padded with spaces"
    );
    let doc: serde_json::Value = serde_json::from_str(text).expect("JSON chunk parses");
    let bin_at = 20 + json_len;
    let bin_len = word(bin_at);
    assert_eq!(&bytes[bin_at + 4..bin_at + 8], b"BIN\0");
    assert_eq!(bin_len % 4, 0, "BIN chunk padded to 4 bytes");
    assert_eq!(
        bin_at + 8 + bin_len,
        bytes.len(),
        "nothing after the BIN chunk"
    );
    assert_eq!(
        doc["buffers"][0]["byteLength"].as_u64(),
        Some(bin_len as u64)
    );
    assert_eq!(doc["asset"]["version"], "2.0");
    assert_eq!(doc["asset"]["generator"], "ommscope");
    for (i, view) in doc["bufferViews"].as_array().unwrap().iter().enumerate() {
        let offset = view["byteOffset"].as_u64().unwrap_or(0);
        assert_eq!(offset % 4, 0, "bufferView {i} starts on a 4-byte boundary");
    }
    assert!(
        doc["extensionsUsed"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e == "KHR_lights_punctual")
    );
}

/// Parses `bytes` with the `gltf` crate (document, then the full importer, which decodes the
/// images) and summarises the default scene, instances expanded.
fn summarise(bytes: &[u8]) -> Summary {
    check_container(bytes);
    let gltf = gltf::Gltf::from_slice(bytes).expect("gltf::Gltf::from_slice accepts the file");
    assert!(gltf.blob.is_some());
    let (doc, buffers, images) = gltf::import_slice(bytes).expect("gltf::import_slice accepts it");
    let mut s = Summary::default();

    for material in doc.materials() {
        match material.alpha_mode() {
            AlphaMode::Opaque => s.opaque_materials += 1,
            AlphaMode::Mask => {
                s.mask_materials += 1;
                assert_eq!(material.alpha_cutoff(), Some(0.5));
                assert!(material.double_sided(), "MASK materials are double-sided");
                let pbr = material.pbr_metallic_roughness();
                assert_eq!(pbr.base_color_factor()[3], 1.0);
                let info = pbr
                    .base_color_texture()
                    .expect("MASK materials are textured");
                let image = &images[info.texture().source().index()];
                assert_eq!(image.format, gltf::image::Format::R8G8B8A8);
                let alphas = image.pixels.chunks(4).map(|t| t[3]);
                let zero = alphas.clone().filter(|&a| a == 0).count();
                let full = alphas.clone().filter(|&a| a == 255).count();
                let total = (image.width * image.height) as usize;
                s.mask_alpha.push((
                    material.name().unwrap_or("?").to_owned(),
                    zero,
                    full,
                    total - zero - full,
                ));
            }
            AlphaMode::Blend => panic!("no BLEND materials expected"),
        }
    }

    fn walk(node: gltf::Node, buffers: &[gltf::buffer::Data], s: &mut Summary) {
        if let Some(light) = node.light()
            && let gltf::khr_lights_punctual::Kind::Directional = light.kind()
        {
            s.directional_lights += 1;
            let (_, rotation, _) = node.transform().decomposed();
            s.sun.get_or_insert(rotate(rotation, [0.0, 0.0, -1.0]));
        }
        if let Some(mesh) = node.mesh() {
            assert!(mesh.name().is_some(), "meshes are named");
            for primitive in mesh.primitives() {
                assert_eq!(primitive.mode(), gltf::mesh::Mode::Triangles);
                let indices = primitive.indices().expect("indexed").count();
                assert_eq!(indices % 3, 0);
                let triangles = indices / 3;
                s.triangles += triangles;
                match primitive.material().alpha_mode() {
                    AlphaMode::Mask => s.masked += triangles,
                    _ => s.opaque += triangles,
                }
                // The declared bounds are the data's bounds.
                let accessor = primitive.get(&gltf::Semantic::Positions).unwrap();
                let bounds = primitive.bounding_box();
                let reader = primitive.reader(|b| Some(&buffers[b.index()]));
                let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
                assert_eq!(positions.len(), accessor.count());
                for k in 0..3 {
                    let lo = positions.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min);
                    let hi = positions
                        .iter()
                        .map(|p| p[k])
                        .fold(f32::NEG_INFINITY, f32::max);
                    assert_eq!((lo, hi), (bounds.min[k], bounds.max[k]), "POSITION min/max");
                }
                let count = positions.len() as u32;
                let max_index = reader.read_indices().unwrap().into_u32().max().unwrap();
                assert!(max_index < count);
            }
        }
        assert!(node.name().is_some(), "nodes are named");
        for child in node.children() {
            walk(child, buffers, s);
        }
    }
    let scene = doc.default_scene().expect("a default scene");
    for node in scene.nodes() {
        walk(node, &buffers, &mut s);
    }
    s
}

const REGENERATE: &str = "assets/builtin.glb is stale or missing: regenerate it with \
     `cargo run -- generate builtin --out assets/builtin.glb` and commit it";

#[test]
fn committed_builtin_asset_is_current() {
    let fresh = builtin_glb();
    let committed = builtin_glb_bytes();
    assert!(
        committed == fresh.as_slice(),
        "{REGENERATE} (committed {} bytes, generated {} bytes)",
        committed.len(),
        fresh.len()
    );
    let on_disk = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/builtin.glb"))
        .expect("assets/builtin.glb exists");
    assert!(on_disk == fresh, "{REGENERATE}");
}

#[test]
fn builtin_is_deterministic() {
    assert!(builtin_glb() == builtin_glb());
}

#[test]
fn builtin_is_valid_gltf_with_the_documented_contents() {
    let bytes = builtin_glb();
    assert!(bytes.len() < 2 * 1024 * 1024, "{} bytes", bytes.len());
    assert!(bytes.len() < 600 * 1024, "{} bytes", bytes.len());
    let s = summarise(&bytes);
    assert_eq!(s.triangles, BUILTIN_TRIANGLES);
    assert_eq!(s.masked, BUILTIN_MASKED_TRIANGLES);
    assert_eq!(s.opaque, BUILTIN_TRIANGLES - BUILTIN_MASKED_TRIANGLES);
    assert_eq!(BUILTIN_LEAF_CARDS, 320);
    assert_eq!(s.mask_materials, 3);
    assert_eq!(s.opaque_materials, 3);
    assert_eq!(s.directional_lights, 1);
    let sun = s.sun.unwrap();
    assert!(
        sun[1] < -0.5 && sun[1] > -0.95,
        "the sun shines down at an angle: {sun:?}"
    );
    // The leaf and fence textures have soft edges; the grate's alpha is binary.
    let by_name = |n: &str| s.mask_alpha.iter().find(|m| m.0 == n).unwrap().clone();
    for name in ["leaf", "chain link"] {
        let (_, zero, full, partial) = by_name(name);
        assert!(
            zero > 0 && full > 0 && partial > 0,
            "{name}: {zero} {full} {partial}"
        );
    }
    let (_, zero, full, partial) = by_name("grate");
    assert!(zero > 0 && full > 0 && partial == 0);

    // Samplers: the leaf clamps, the fence repeats, the grate is NEAREST and mirrored.
    let doc = gltf::Gltf::from_slice(&bytes).unwrap();
    let sampler = |material: &str| {
        let m = doc
            .materials()
            .find(|m| m.name() == Some(material))
            .unwrap();
        let texture = m
            .pbr_metallic_roughness()
            .base_color_texture()
            .unwrap()
            .texture();
        let s = texture.sampler();
        (s.mag_filter(), s.wrap_s(), s.wrap_t())
    };
    use gltf::texture::{MagFilter, WrappingMode};
    assert_eq!(
        sampler("leaf"),
        (
            Some(MagFilter::Linear),
            WrappingMode::ClampToEdge,
            WrappingMode::ClampToEdge
        )
    );
    assert_eq!(
        sampler("chain link"),
        (
            Some(MagFilter::Linear),
            WrappingMode::Repeat,
            WrappingMode::Repeat
        )
    );
    assert_eq!(
        sampler("grate"),
        (
            Some(MagFilter::Nearest),
            WrappingMode::MirroredRepeat,
            WrappingMode::Repeat
        )
    );
    let names: Vec<&str> = doc.nodes().filter_map(|n| n.name()).collect();
    for name in [
        "ground",
        "trunk 3",
        "leaf cards",
        "fence",
        "fence panel",
        "grate",
        "sun",
    ] {
        assert!(names.contains(&name), "node {name} in {names:?}");
    }
}

#[test]
fn forest_is_valid_gltf_with_two_triangles_per_card() {
    let bytes = forest_glb(1000, 7);
    let s = summarise(&bytes);
    let counts = forest_counts(1000);
    assert_eq!(counts.trunks, 50);
    assert_eq!(s.masked, 2000);
    assert_eq!(s.masked, counts.masked_triangles);
    assert_eq!(s.triangles, counts.triangles);
    assert_eq!(s.opaque, 12 * counts.trunks + 2);
    assert_eq!(s.mask_materials, 1);
    assert_eq!(s.opaque_materials, 2);
    assert_eq!(s.directional_lights, 1);
    let (_, zero, full, partial) = s.mask_alpha[0].clone();
    assert!(zero > 0 && full > 0 && partial > 0);
}

#[test]
fn forest_is_deterministic_per_seed_and_differs_between_seeds() {
    let a = forest_glb(1000, 7);
    assert!(a == forest_glb(1000, 7), "same seed, same bytes");
    let b = forest_glb(1000, 8);
    assert!(a != b, "another seed gives another forest");
}

/// FNV-1a, 64 bits: enough to notice any change to a file's bytes.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The forest without `--variety` is the forest of before varied forests existed, byte for
/// byte: (cards, seed, length, FNV-1a) of files written by commit 60f9f13.
#[test]
fn forest_without_variety_keeps_its_bytes() {
    for (cards, seed, len, hash) in [
        (50, 1, 37_480, 0xa45c_0ce6_744a_7fbb),
        (1000, 7, 200_964, 0xc66c_c1fc_68b2_6e1c),
        (20_000, 3, 3_716_584, 0x98b1_3809_ab75_4397),
    ] {
        let bytes = forest_glb(cards, seed);
        assert_eq!(
            (bytes.len(), fnv1a(&bytes)),
            (len, hash),
            "forest of {cards} cards, seed {seed}"
        );
    }
}

#[test]
fn forest_sizes_and_u32_indices() {
    // Few cards: one trunk; the remainder of cards is spread over the trees.
    for cards in [0, 1, 19, 20, 21, 57] {
        let s = summarise(&forest_glb(cards, 3));
        assert_eq!(s.masked, 2 * cards, "{cards} cards");
        assert_eq!(s.triangles, forest_counts(cards).triangles, "{cards} cards");
    }
    // Past 65535 vertices the leaf indices are u32.
    let cards = 16_384;
    let bytes = forest_glb(cards, 1);
    let doc = gltf::Gltf::from_slice(&bytes).unwrap();
    let leaves = doc
        .meshes()
        .find(|m| m.name() == Some("leaf cards"))
        .unwrap();
    let indices = leaves.primitives().next().unwrap().indices().unwrap();
    assert_eq!(indices.data_type(), gltf::accessor::DataType::U32);
    assert_eq!(indices.count(), 6 * cards);
}

#[test]
fn varied_forest_is_deterministic_per_seed_and_differs_between_seeds() {
    let a = varied_forest_glb(120, 16, 7).unwrap();
    assert!(
        a == varied_forest_glb(120, 16, 7).unwrap(),
        "same arguments, same bytes"
    );
    assert!(
        a != varied_forest_glb(120, 16, 8).unwrap(),
        "another seed, another file"
    );
    assert!(
        a != varied_forest_glb(120, 17, 7).unwrap(),
        "another variety, another file"
    );
}

/// A texture's alpha over a `FOREST_SPRITE_CELL`² cell at `origin`, row by row.
fn cell_alpha(scene: &Scene, texture: usize, origin: [u32; 2]) -> Vec<u8> {
    let t = &scene.textures[texture];
    let n = FOREST_SPRITE_CELL;
    (0..n * n)
        .map(|i| {
            let (x, y) = (origin[0] + i % n, origin[1] + i / n);
            t.rgba8[(y * t.width + x) as usize][3]
        })
        .collect()
}

#[test]
fn varied_forest_loads_with_its_atlases_sprites_and_cards_inside_their_cells() {
    let (cards, variety) = (200, 16);
    let bytes = varied_forest_glb(cards, variety, 3).unwrap();
    let layout = ForestAtlases::new(variety).unwrap();
    assert_eq!(layout.atlases, 2);

    // The gltf crate: valid, counts as stated, the extras.
    let s = summarise(&bytes);
    assert_eq!(s.masked, 2 * cards);
    assert_eq!(s.triangles, forest_counts(cards).triangles);
    assert_eq!(s.mask_materials, layout.atlases);
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let extras = &doc["extras"];
    assert_eq!(extras["variety"], variety);
    assert_eq!(extras["atlases"], layout.atlases);
    assert_eq!(extras["atlasSize"], FOREST_ATLAS_SIZE);
    assert_eq!(extras["cards"], cards);

    // The project's loader: one MASK material per atlas, each on its own 2048² texture,
    // clamped and bilinear.
    let scene = load::load_slice(&bytes, None, "forest").unwrap();
    let atlas_textures: Vec<usize> = scene
        .materials
        .iter()
        .filter(|m| matches!(m.alpha_mode, SceneAlpha::Mask { cutoff } if cutoff == 0.5))
        .map(|m| {
            assert!(m.double_sided);
            let binding = m.base_color_texture.as_ref().unwrap();
            assert_eq!(
                binding.sampler.wrap_s,
                ommscope::micromap::alpha::Wrap::ClampToEdge
            );
            assert_eq!(
                binding.sampler.wrap_t,
                ommscope::micromap::alpha::Wrap::ClampToEdge
            );
            assert_eq!(
                binding.sampler.filter,
                ommscope::micromap::alpha::Filter::Bilinear
            );
            binding.texture
        })
        .collect();
    assert_eq!(atlas_textures.len(), layout.atlases);
    for &t in &atlas_textures {
        let texture = &scene.textures[t];
        assert!(
            texture.width >= 2048 && texture.height >= 2048,
            "{}",
            texture.name
        );
    }
    let mut distinct = atlas_textures.clone();
    distinct.dedup();
    assert_eq!(distinct.len(), layout.atlases, "one texture per atlas");

    // V distinct sprites, each with opaque, transparent and partial texels and a clear
    // border; the cells that hold none are empty.
    let n = FOREST_SPRITE_CELL as usize;
    let b = FOREST_SPRITE_BORDER as usize;
    let mut sprites = std::collections::HashSet::new();
    for sprite in 0..variety {
        let (atlas, origin) = layout.cell(sprite);
        let alpha = cell_alpha(&scene, atlas_textures[atlas], origin);
        let full = alpha.iter().filter(|&&a| a == 255).count();
        let passing = alpha.iter().filter(|&&a| a >= 128).count();
        let zero = alpha.iter().filter(|&&a| a == 0).count();
        // Needle sprays are thin: few texels fully opaque, many past the cutoff.
        assert!(
            full > 200 && passing > 2000 && zero > 10_000 && full + zero < n * n,
            "sprite {sprite}: {full} opaque, {passing} past 0.5, {zero} transparent"
        );
        for (i, &a) in alpha.iter().enumerate() {
            let (x, y) = (i % n, i / n);
            if x < b || y < b || x >= n - b || y >= n - b {
                assert_eq!(a, 0, "sprite {sprite}: border texel ({x}, {y})");
            }
        }
        sprites.insert(alpha);
    }
    assert_eq!(sprites.len(), variety, "the sprites are distinct");
    for (atlas, &texture) in atlas_textures.iter().enumerate() {
        let per_row = (FOREST_ATLAS_SIZE / FOREST_SPRITE_CELL) as usize;
        for cell in layout.sprites_in(atlas)..FOREST_CELLS_PER_ATLAS {
            let origin =
                [(cell % per_row) as u32, (cell / per_row) as u32].map(|c| c * FOREST_SPRITE_CELL);
            let alpha = cell_alpha(&scene, texture, origin);
            assert!(
                alpha.iter().all(|&a| a == 0),
                "atlas {atlas} cell {cell} is empty"
            );
        }
    }

    // Every card's UVs lie inside one sprite's cell, a texel clear of its edges, on its own
    // material's atlas; the cards take all 8 dihedral turns and many sprites.
    let size = f64::from(FOREST_ATLAS_SIZE);
    let cell = f64::from(FOREST_SPRITE_CELL);
    let mut turns = std::collections::HashSet::new();
    let mut used = std::collections::HashSet::new();
    for pair in scene.triangles.chunks(2).filter(|p| {
        matches!(
            scene.materials[p[0].material as usize].alpha_mode,
            SceneAlpha::Mask { .. }
        )
    }) {
        let atlas = atlas_textures
            .iter()
            .position(|&t| {
                scene.materials[pair[0].material as usize]
                    .base_color_texture
                    .as_ref()
                    .unwrap()
                    .texture
                    == t
            })
            .unwrap();
        let texels: Vec<[f64; 2]> = pair
            .iter()
            .flat_map(|t| t.uvs)
            .map(|uv| [f64::from(uv.x) * size, f64::from(uv.y) * size])
            .collect();
        let lo = [0, 1].map(|k| texels.iter().map(|t| t[k]).fold(f64::INFINITY, f64::min));
        let hi = [0, 1].map(|k| {
            texels
                .iter()
                .map(|t| t[k])
                .fold(f64::NEG_INFINITY, f64::max)
        });
        let origin = lo.map(|x| (x / cell).floor() * cell);
        for k in 0..2 {
            assert!(
                lo[k] >= origin[k] + 0.999 && hi[k] <= origin[k] + cell - 0.999,
                "card UVs {lo:?}..{hi:?} leave their cell"
            );
        }
        let c = (origin[1] / cell) as usize * 8 + (origin[0] / cell) as usize;
        assert!(
            c < layout.sprites_in(atlas),
            "card on empty cell {c} of atlas {atlas}"
        );
        used.insert((atlas, c));
        // Triangle 0 1 2 of a card is bottom left, bottom right, top right: the directions
        // of its bottom and right edges in UV space name the turn.
        let t = pair[0].uvs;
        let dir = |a: glam::Vec2, b: glam::Vec2| {
            let d = b - a;
            if d.x.abs() > d.y.abs() {
                (d.x > 0.0) as u8
            } else {
                2 + (d.y > 0.0) as u8
            }
        };
        turns.insert((dir(t[0], t[1]), dir(t[1], t[2])));
    }
    assert_eq!(turns.len(), 8, "all 8 dihedral turns: {turns:?}");
    assert!(used.len() >= 14, "cards on {} of 16 sprites", used.len());
}

/// Distinct micromaps, non-uniform triangles and all masked triangles of `bytes` baked at
/// level 4, 4-state, exact.
fn distinct_maps(bytes: &[u8]) -> (usize, usize, usize) {
    let scene = load::load_slice(bytes, None, "forest").unwrap();
    let bake = bake_scene(
        &scene,
        &BakeSettings {
            level: LevelChoice::Fixed(Level::new(4).unwrap()),
            format: Format::FourState,
            mode: Mode::Exact,
            ..BakeSettings::default()
        },
        &|_, _| {},
    )
    .unwrap();
    let maps = bake.micromaps.maps.len();
    let non_uniform = bake
        .micromaps
        .entries
        .iter()
        .filter(|e| matches!(e.index, OmmIndex::Map(_)))
        .count();
    (maps, non_uniform, bake.micromaps.entries.len())
}

#[test]
fn varied_forest_maps_differ_where_the_default_forest_repeats_a_few() {
    let cards = 150;
    let (maps, non_uniform, masked) = distinct_maps(&varied_forest_glb(cards, 16, 1).unwrap());
    eprintln!("varied: {maps} distinct maps, {non_uniform} non-uniform of {masked} triangles");
    assert_eq!(masked, 2 * cards);
    assert!(
        non_uniform > masked / 2,
        "{non_uniform} of {masked} non-uniform"
    );
    assert!(
        maps * 10 > non_uniform * 9,
        "{maps} distinct maps for {non_uniform} non-uniform triangles"
    );
    let (maps, non_uniform, masked) = distinct_maps(&forest_glb(cards, 1));
    eprintln!("default: {maps} distinct maps, {non_uniform} non-uniform of {masked} triangles");
    assert_eq!(masked, 2 * cards);
    assert!(non_uniform > masked / 2);
    assert!(
        maps <= 4,
        "the default forest's cards share 4 bake inputs, not {maps} maps"
    );
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ommscope-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn cli_writes_a_loadable_forest() {
    let dir = temp_dir("forest");
    let out = Command::new(env!("CARGO_BIN_EXE_ommscope"))
        .args([
            "generate", "forest", "--cards", "50", "--seed", "1", "--out",
        ])
        .arg(dir.join("nested"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let path = dir.join("nested").join("forest.glb");
    assert!(
        stdout.contains("forest.glb") && stdout.contains("50 cards"),
        "{stdout}"
    );
    let bytes = std::fs::read(&path).unwrap();
    assert!(
        stdout.contains(&format!("{} bytes", bytes.len())),
        "{stdout}"
    );
    assert!(bytes == forest_glb(50, 1));
    let s = summarise(&bytes);
    assert_eq!(s.masked, 100);
    super::gltf_validator::assert_valid(&[&path]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cli_writes_a_varied_forest() {
    let dir = temp_dir("varied-forest");
    let out = Command::new(env!("CARGO_BIN_EXE_ommscope"))
        .args([
            "generate",
            "forest",
            "--cards",
            "40",
            "--variety",
            "3",
            "--seed",
            "2",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("40 cards") && stdout.contains("3 leaf sprites in 2 atlases of 2048²"),
        "{stdout}"
    );
    let path = dir.join("forest.glb");
    assert!(std::fs::read(&path).unwrap() == varied_forest_glb(40, 3, 2).unwrap());
    super::gltf_validator::assert_valid(&[&path]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cli_refuses_a_variety_out_of_range_naming_it() {
    for bad in ["0", "4097", "-1", "many"] {
        let out = Command::new(env!("CARGO_BIN_EXE_ommscope"))
            .args(["generate", "forest", "--cards", "10"])
            .arg(format!("--variety={bad}"))
            .output()
            .unwrap();
        assert!(!out.status.success(), "--variety {bad} should fail");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("--variety"), "--variety {bad}: {stderr}");
    }
}

#[test]
fn cli_writes_the_builtin_scene() {
    let dir = temp_dir("builtin");
    let path = dir.join("b.glb");
    let out = Command::new(env!("CARGO_BIN_EXE_ommscope"))
        .args(["generate", "builtin", "--out"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(std::fs::read(&path).unwrap() == builtin_glb());
    super::gltf_validator::assert_valid(&[&path]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cli_rejects_bad_arguments() {
    for args in [
        &["generate", "forest", "--cards", "abc"][..],
        &["generate", "forest", "--cards", "0"],
        &["generate", "forest", "--cards", "-5"],
        &["generate", "forest", "--cards", "10", "--seed", "x"],
        &["generate", "forest"],
        &["generate", "meadow"],
        &["generate"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_ommscope"))
            .args(args)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?} should fail");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.is_empty(), "{args:?} explains itself");
    }
}
