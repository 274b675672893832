//! Micromaps in glTF (`EXT_mesh_opacity_micromap`): written by `ommscope::scene::write`, read
//! by the loader. The round trip is bit-identical on every shared scene and the built-in one;
//! mirrored instances store their maps in the file's corner order; foreign files (2-state and
//! 4-state mixed, SHORT indices, a base triangle, no index accessor) read as the draft says;
//! every broken field is an error that names it; and the Khronos glTF-Validator reports no
//! error on any file written here.

use std::path::{Path, PathBuf};

use ommscope::micromap::bake::LevelChoice;
use ommscope::micromap::index::{Level, MicroTriangle, exact};
use ommscope::micromap::micromaps::{Micromaps, OmmIndex};
use ommscope::micromap::raw::RawMicromap;
use ommscope::micromap::state::{Format, OpacityState, SpecialIndex};
use ommscope::scene::Scene;
use ommscope::scene::bake::{BakeSettings, MicromapsSource, bake_scene, micromaps_for};
use ommscope::scene::load::{self, LoadLimits, SceneError};
use ommscope::scene::stats::Stats;
use ommscope::scene::write::{self, GltfKind};
use serde_json::{Value, json};

use super::cli::{json_of, ommscope};
use super::gltf_validator::assert_valid;
use super::scene_load::{Doc, TempDir, one_mesh, png, textured, with};

fn shared_path(name: &str) -> String {
    format!(
        "{}/../shared/scenes/{name}/{name}.gltf",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// Every scene the round trip covers: the built-in one and the four shared ones.
fn all_scenes() -> Vec<String> {
    let mut specs = vec!["builtin".to_owned()];
    for name in [
        "AlphaBlendModeTest",
        "GlassBrokenWindow",
        "GlassVaseFlowers",
        "StainedGlassLamp",
    ] {
        specs.push(shared_path(name));
    }
    specs
}

/// Writes `scene` (loaded from `spec`) with `bake` as `kind` into `dir`.
fn write_to(
    dir: &TempDir,
    name: &str,
    spec: &str,
    scene: &Scene,
    maps: &Micromaps,
    kind: GltfKind,
) -> PathBuf {
    let written = write::with_micromaps(spec, &LoadLimits::DEFAULT, scene, maps, kind)
        .unwrap_or_else(|e| panic!("{spec}: {e}"));
    dir.write(name, &written.bytes)
}

/// Asserts that `read` holds the same maps as `baked`: the same entries (triangle and index;
/// the level where the entry has a map, since a special index carries none in the file) and
/// the same unique maps, byte for byte, in the same order.
fn assert_same_maps(what: &str, baked: &Micromaps, read: &Micromaps) {
    assert_eq!(
        baked.entries.len(),
        read.entries.len(),
        "{what}: entry count"
    );
    for (b, r) in baked.entries.iter().zip(&read.entries) {
        assert_eq!(b.triangle, r.triangle, "{what}");
        assert_eq!(b.index, r.index, "{what}: triangle {}", b.triangle);
        if let OmmIndex::Map(_) = b.index {
            assert_eq!(b.level, r.level, "{what}: triangle {}", b.triangle);
        }
    }
    assert_eq!(baked.maps, read.maps, "{what}: the unique maps");
}

/// The JSON of a `.gltf`, or of a `.glb`'s JSON chunk.
fn document_json(bytes: &[u8]) -> Value {
    if bytes.starts_with(b"glTF") {
        split_glb(bytes).0
    } else {
        serde_json::from_slice(bytes).unwrap()
    }
}

/// Asserts that the written document is the source's with only what the writer documents
/// changed: the buffers (one), bufferViews and accessors appended (the source's kept, moved
/// onto the one buffer), images by URI now in bufferViews, the extension added.
fn assert_document_kept(spec: &str, written: &[u8]) {
    let source_bytes = if spec == "builtin" {
        ommscope::scene::generate::builtin_glb_bytes().to_vec()
    } else {
        std::fs::read(spec).unwrap()
    };
    let (source, written) = (document_json(&source_bytes), document_json(written));
    let ext = "EXT_mesh_opacity_micromap";
    for (key, value) in source.as_object().unwrap() {
        match key.as_str() {
            "buffers" => assert_eq!(written["buffers"].as_array().unwrap().len(), 1),
            "bufferViews" | "accessors" => {
                let (a, b) = (value.as_array().unwrap(), written[key].as_array().unwrap());
                assert!(b.len() >= a.len(), "{spec}: {key}");
                for (x, y) in a.iter().zip(b) {
                    for field in [
                        "byteLength",
                        "byteStride",
                        "target",
                        "count",
                        "type",
                        "componentType",
                        "min",
                        "max",
                        "normalized",
                        "sparse",
                        "name",
                    ] {
                        assert_eq!(x.get(field), y.get(field), "{spec}: {key} {field}");
                    }
                }
            }
            "images" => {
                for (x, y) in value
                    .as_array()
                    .unwrap()
                    .iter()
                    .zip(written[key].as_array().unwrap())
                {
                    let name = x.get("name").or_else(|| x.get("uri"));
                    assert_eq!(name, y.get("name"), "{spec}: image");
                    assert!(
                        y.get("uri").is_none() && y.get("bufferView").is_some(),
                        "{spec}"
                    );
                }
            }
            "meshes" => {
                let mut w = written[key].clone();
                for m in w.as_array_mut().unwrap() {
                    for p in m["primitives"].as_array_mut().unwrap() {
                        if let Some(exts) = p.get_mut("extensions").and_then(Value::as_object_mut) {
                            exts.remove(ext);
                            if exts.is_empty() {
                                p.as_object_mut().unwrap().remove("extensions");
                            }
                        }
                    }
                }
                assert_eq!(value, &w, "{spec}: meshes");
            }
            "extensionsUsed" => {
                let mut w = written[key].as_array().unwrap().clone();
                w.retain(|e| e != ext);
                assert_eq!(value.as_array().unwrap(), &w, "{spec}");
            }
            "extensions" => {
                let mut w = written[key].clone();
                w.as_object_mut().unwrap().remove(ext);
                assert_eq!(value, &w, "{spec}: root extensions");
            }
            _ => assert_eq!(value, &written[key], "{spec}: {key}"),
        }
    }
    assert!(
        written["extensionsUsed"]
            .as_array()
            .unwrap()
            .contains(&json!(ext))
    );
    assert!(
        written
            .get("extensionsRequired")
            .is_none_or(|r| !r.as_array().unwrap().contains(&json!(ext)))
    );
}

#[test]
fn round_trip_is_bit_identical_on_every_scene() {
    let dir = TempDir::new("gltf-micromaps-round-trip");
    let mut written = Vec::new();
    for (k, spec) in all_scenes().iter().enumerate() {
        let scene = load::open(spec).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            scene.file_micromaps.is_none(),
            "{spec} carries no micromaps"
        );
        let bake = bake_scene(&scene, &BakeSettings::default(), &|_, _| {}).unwrap();
        assert!(
            !bake.micromaps.entries.is_empty(),
            "{spec} has masked triangles"
        );
        for kind in [GltfKind::Glb, GltfKind::Gltf] {
            let ext = if kind == GltfKind::Glb { "glb" } else { "gltf" };
            let path = write_to(
                &dir,
                &format!("{k}.{ext}"),
                spec,
                &scene,
                &bake.micromaps,
                kind,
            );
            let read = load::load_path(&path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(read.triangles, scene.triangles, "{spec}: the triangles");
            assert_eq!(read.materials, scene.materials, "{spec}: the materials");
            assert_eq!(read.textures, scene.textures, "{spec}: the textures");
            assert_eq!(read.lights, scene.lights, "{spec}: the lights");
            if kind == GltfKind::Gltf {
                assert_document_kept(spec, &std::fs::read(&path).unwrap());
            }
            let file = read.file_micromaps.as_ref().expect("the maps are read");
            assert_same_maps(
                &format!("{spec} as .{ext}"),
                &bake.micromaps,
                &file.micromaps,
            );
            // Every command takes these maps instead of baking, and counts them the same.
            let from_file = micromaps_for(&read, &BakeSettings::default(), &|_, _| {}).unwrap();
            assert_eq!(from_file.source, MicromapsSource::File);
            assert_same_maps(spec, &bake.micromaps, &from_file.micromaps);
            let (a, b) = (Stats::new(&scene, &bake), Stats::new(&read, &from_file));
            assert_eq!(a.micro_triangles, b.micro_triangles, "{spec}");
            assert_eq!(a.special_triangles, b.special_triangles, "{spec}");
            assert_eq!(a.levels, b.levels, "{spec}");
            assert_eq!(a.raw_bytes, b.raw_bytes, "{spec}");
            assert_eq!(b.micromaps_source, "file");
            // --rebake: the same file, baked afresh.
            let limits = LoadLimits {
                ignore_micromaps: true,
                ..LoadLimits::DEFAULT
            };
            let rebaked = load::load_path_with(&path, &limits).unwrap();
            assert!(rebaked.file_micromaps.is_none());
            let again = micromaps_for(&rebaked, &BakeSettings::default(), &|_, _| {}).unwrap();
            assert_eq!(again.source, MicromapsSource::Bake);
            assert_same_maps(spec, &bake.micromaps, &again.micromaps);
            written.push(path);
        }
    }
    let paths: Vec<&Path> = written.iter().map(PathBuf::as_path).collect();
    assert_valid(&paths);
}

/// A naive oracle for [`RawMicromap::mirrored`]: at points strictly inside micro-triangles,
/// the mirrored map at `(v, u)` is the map at `(u, v)`.
#[test]
fn a_mirrored_map_is_the_map_with_u_and_v_swapped() {
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    for level in 0..=6 {
        let level = Level::new(level).unwrap();
        let states: Vec<OpacityState> = (0..level.micro_triangle_count())
            .map(|_| OpacityState::ALL[(next() % 4) as usize])
            .collect();
        let map = RawMicromap::from_states(&states, level, Format::FourState).unwrap();
        let mirrored = map.mirrored();
        assert_eq!(
            mirrored.mirrored(),
            map,
            "an involution at level {}",
            level.get()
        );
        for i in 0..level.micro_triangle_count() {
            // A point a third of the way from the centroid to each corner stays inside.
            let tri = MicroTriangle::from_index(i, level).unwrap();
            let [cu, cv] = tri.centroid();
            for k in 0..3 {
                let [pu, pv] = tri.corner_uv(k);
                let (u, v) = (
                    (cu + (pu as f64 - cu) / 3.0) as f32,
                    (cv + (pv as f64 - cv) / 3.0) as f32,
                );
                let here = exact::uv2index(u, v, level);
                let there = exact::uv2index(v, u, level);
                assert_eq!(here, i);
                assert_eq!(mirrored.get(there), map.get(here), "level {}", level.get());
            }
        }
    }
}

/// A 16×16 RGBA PNG whose alpha is a staircase that no reflection maps onto itself.
fn lopsided_png() -> Vec<u8> {
    let mut data = Vec::new();
    for y in 0..16u32 {
        for x in 0..16u32 {
            let alpha = if x * x > 3 * y + 10 { 255 } else { 0 };
            data.extend_from_slice(&[200, 120, 40, alpha]);
        }
    }
    png::<image::Rgba<u8>>(16, 16, data)
}

/// A document with one masked mesh drawn by `nodes` (each a node's JSON, `mesh` 0 added).
fn masked_doc(nodes: &[Value]) -> Vec<u8> {
    let mut doc = Doc::default();
    let mut prim = doc.quad();
    prim["material"] = json!(0);
    let mut rest = with(
        one_mesh(json!([prim])),
        textured(&mut doc, &lopsided_png(), "MASK"),
    );
    let nodes: Vec<Value> = nodes
        .iter()
        .map(|n| with(n.clone(), json!({ "mesh": 0 })))
        .collect();
    rest["scenes"] = json!([{ "nodes": (0..nodes.len()).collect::<Vec<_>>() }]);
    rest["nodes"] = json!(nodes);
    doc.glb(&rest)
}

/// The GLB's JSON and its BIN chunk.
fn split_glb(bytes: &[u8]) -> (Value, Vec<u8>) {
    let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    let json_len = word(12);
    let json: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let bin_at = 20 + json_len;
    let bin = bytes[bin_at + 8..bin_at + 8 + word(bin_at)].to_vec();
    (json, bin)
}

/// The maps a written GLB gives primitive 0 of mesh 0, per triangle, straight from its
/// records (no loader involved).
fn records_of_mesh0(bytes: &[u8]) -> Vec<Option<RawMicromap>> {
    let (json, bin) = split_glb(bytes);
    let view = |v: &Value| {
        let v = &json["bufferViews"][v.as_u64().unwrap() as usize];
        let at = v["byteOffset"].as_u64().unwrap_or(0) as usize;
        &bin[at..at + v["byteLength"].as_u64().unwrap() as usize]
    };
    let micromap = &json["extensions"]["EXT_mesh_opacity_micromap"]["micromaps"][0];
    let (data, records) = (view(&micromap["data"]), view(&micromap["triangles"]));
    let ext = &json["meshes"][0]["primitives"][0]["extensions"]["EXT_mesh_opacity_micromap"];
    let accessor = &json["accessors"][ext["micromapIndices"].as_u64().unwrap() as usize];
    assert_eq!(accessor["componentType"], 5121);
    view(&accessor["bufferView"])
        .iter()
        .map(|&index| {
            (index < 252).then(|| {
                let r = &records[8 * index as usize..8 * index as usize + 8];
                let offset = u32::from_le_bytes(r[..4].try_into().unwrap()) as usize;
                let level = Level::new(u16::from_le_bytes([r[4], r[5]]) as u32).unwrap();
                let format =
                    Format::from_bits_per_state(u16::from_le_bytes([r[6], r[7]]) as u32).unwrap();
                let len = RawMicromap::byte_len(level, format);
                RawMicromap::from_bytes(data[offset..offset + len].to_vec(), level, format).unwrap()
            })
        })
        .collect()
}

#[test]
fn mirrored_instances_store_their_maps_in_the_files_corner_order() {
    let settings = BakeSettings {
        level: LevelChoice::Fixed(Level::new(4).unwrap()),
        ..BakeSettings::default()
    };
    let dir = TempDir::new("gltf-micromaps-mirrored");
    let mirror = json!({ "scale": [-1.0, 1.0, 1.0], "translation": [3.0, 0.0, 0.0] });
    let plain = json!({ "translation": [-3.0, 0.0, 0.0] });
    // The oracle: the maps of the mesh drawn without mirroring, in the file's order.
    let upright_path = dir.write("upright.glb", &masked_doc(std::slice::from_ref(&plain)));
    let upright = load::load_path(&upright_path).unwrap();
    let upright_bake = bake_scene(&upright, &settings, &|_, _| {}).unwrap();
    let expected: Vec<Option<RawMicromap>> = upright_bake
        .micromaps
        .entries
        .iter()
        .map(|e| match e.index {
            OmmIndex::Map(m) => Some(upright_bake.micromaps.maps[m as usize].clone()),
            OmmIndex::Special(_) => None,
        })
        .collect();
    assert!(
        expected.iter().all(Option::is_some),
        "the staircase leaves no triangle uniform"
    );

    for (name, nodes) in [
        ("mirror-only", vec![mirror.clone()]),
        ("both", vec![mirror.clone(), plain.clone()]),
    ] {
        let source = dir.write(&format!("{name}.glb"), &masked_doc(&nodes));
        let scene = load::load_path(&source).unwrap();
        assert!(scene.draws[0].mirrored, "{name}");
        let bake = bake_scene(&scene, &settings, &|_, _| {}).unwrap();
        let spec = source.to_str().unwrap();
        let out = write_to(
            &dir,
            &format!("{name}-out.glb"),
            spec,
            &scene,
            &bake.micromaps,
            GltfKind::Glb,
        );
        let bytes = std::fs::read(&out).unwrap();
        assert_eq!(
            records_of_mesh0(&bytes),
            expected,
            "{name}: the file's maps are upright"
        );
        // Read back, each instance sees the maps its own bake made.
        let read = load::load_path(&out).unwrap();
        let file = read.file_micromaps.as_ref().unwrap();
        assert_same_maps(name, &bake.micromaps, &file.micromaps);
        assert_valid(&[&out]);
    }
}

/// One micromap triangle record's bytes.
fn record(offset: u32, level: u16, format: u16) -> Vec<u8> {
    let mut r = offset.to_le_bytes().to_vec();
    r.extend_from_slice(&level.to_le_bytes());
    r.extend_from_slice(&format.to_le_bytes());
    r
}

/// A hand-made file with a micromap of two records: record 0 is 2-state level 1 (states
/// 1, 0, 1, 1), record 1 is 4-state level 1 (states 2, 3, 0, 1). Mesh 0 (MASK) has three
/// primitives: a quad whose indices are SHORT `[-2, 0]` with base triangle 1, a quad with no
/// index accessor (triangle t uses record t), and a quad with no micromap. Mesh 1 (OPAQUE)
/// names the micromap too.
fn foreign_doc(records: &[u8], usage: Value, edit: impl Fn(&mut Value)) -> Vec<u8> {
    let mut doc = Doc::default();
    let data = doc.view(&[0b1101, 0b0100_1110]);
    let triangles = doc.view(records);
    let short: Vec<u8> = [-2i16, 0].iter().flat_map(|i| i.to_le_bytes()).collect();
    let short_view = doc.view(&short);
    let mut quads: Vec<Value> = (0..4).map(|_| doc.quad()).collect();
    let ext = "EXT_mesh_opacity_micromap";
    quads[0]["extensions"] = json!({ ext: {
        "micromap": 0, "micromapIndices": 99, "micromapBaseTriangle": 1 } });
    quads[1]["extensions"] = json!({ ext: { "micromap": 0 } });
    quads[3]["extensions"] = json!({ ext: { "micromap": 0 } });
    for q in &mut quads[..3] {
        q["material"] = json!(0);
    }
    quads[3]["material"] = json!(1);
    let mut rest = textured(&mut doc, &lopsided_png(), "MASK");
    rest["materials"]
        .as_array_mut()
        .unwrap()
        .push(json!({ "name": "Solid" }));
    rest["meshes"] = json!([
        { "primitives": [quads[0], quads[1], quads[2]] },
        { "primitives": [quads[3]] }
    ]);
    rest["nodes"] = json!([{ "mesh": 0 }, { "mesh": 1 }]);
    rest["scenes"] = json!([{ "nodes": [0, 1] }]);
    rest["scene"] = json!(0);
    rest["extensionsUsed"] = json!([ext]);
    rest["extensions"] = json!({ ext: { "micromaps": [{
        "data": data, "triangles": triangles,
        "usageCounts": usage["counts"], "usageLevels": usage["levels"],
        "usageFormats": usage["formats"] }] } });
    let mut json = doc.json(&rest, false);
    let accessors = json["accessors"].as_array_mut().unwrap();
    accessors.push(json!({
        "bufferView": short_view, "componentType": 5122, "count": 2, "type": "SCALAR" }));
    let short_accessor = accessors.len() - 1;
    json["meshes"][0]["primitives"][0]["extensions"][ext]["micromapIndices"] =
        json!(short_accessor);
    edit(&mut json);
    serde_json::to_vec_pretty(&json).unwrap()
}

fn good_records() -> Vec<u8> {
    [record(0, 1, 1), record(1, 1, 2)].concat()
}

fn good_usage() -> Value {
    json!({ "counts": [1, 1], "levels": [1, 1], "formats": [1, 2] })
}

fn states(map: &RawMicromap) -> Vec<u8> {
    map.states().into_iter().map(OpacityState::bits).collect()
}

#[test]
fn foreign_files_read_as_the_draft_says() {
    let dir = TempDir::new("gltf-micromaps-foreign");
    let path = dir.write(
        "foreign.gltf",
        &foreign_doc(&good_records(), good_usage(), |_| {}),
    );
    let scene = load::load_path(&path).unwrap_or_else(|e| panic!("{e}"));
    let file = scene.file_micromaps.as_ref().expect("the maps are read");
    assert_eq!(file.formats, vec![1, 2]);
    assert_eq!(file.records, 2);
    let mm = &file.micromaps;
    // 6 masked triangles (three quads of mesh 0); mesh 1 is OPAQUE.
    assert_eq!(mm.entries.len(), 6);
    let state_of = |k: usize| match mm.entries[k].index {
        OmmIndex::Special(s) => Err(s),
        OmmIndex::Map(m) => Ok(states(&mm.maps[m as usize])),
    };
    // Quad 0: SHORT -2 is opaque; index 0 + base 1 is record 1.
    assert_eq!(state_of(0), Err(SpecialIndex(OpacityState::Opaque)));
    assert_eq!(state_of(1), Ok(vec![2, 3, 0, 1]));
    // Quad 1, no indices: triangle t uses record t; record 0 is 2-state, widened.
    assert_eq!(state_of(2), Ok(vec![1, 0, 1, 1]));
    assert_eq!(state_of(3), Ok(vec![2, 3, 0, 1]));
    assert_eq!(mm.format(), Some(Format::FourState));
    // Quad 2 has no micromap: unknown-opaque, so the alpha test decides.
    for k in [4, 5] {
        assert_eq!(state_of(k), Err(SpecialIndex(OpacityState::UnknownOpaque)));
    }
    let warnings = scene.warnings.join("\n");
    assert!(warnings.contains("mixes 2-state and 4-state"), "{warnings}");
    assert!(
        warnings.contains("2 masked triangles have no micromap"),
        "{warnings}"
    );
    assert!(warnings.contains("its material is not MASK"), "{warnings}");
    // Asked for 2-state, the maps keep each state's lean.
    let settings = BakeSettings {
        format: Format::TwoState,
        ..BakeSettings::default()
    };
    let two = micromaps_for(&scene, &settings, &|_, _| {}).unwrap();
    let OmmIndex::Map(m) = two.micromaps.entries[1].index else {
        panic!("a map");
    };
    assert_eq!(states(&two.micromaps.maps[m as usize]), vec![0, 1, 0, 1]);
    assert_valid(&[&path]);
}

/// Loads a broken variant and returns its error's field and message.
fn broken(records: &[u8], usage: Value, edit: impl Fn(&mut Value)) -> (String, String) {
    let bytes = foreign_doc(records, usage, edit);
    let err = load::load_slice(&bytes, None, "broken").expect_err("a broken micromap");
    let message = err.to_string();
    // --rebake reads the same file without its maps.
    let limits = LoadLimits {
        ignore_micromaps: true,
        ..LoadLimits::DEFAULT
    };
    let scene = load::load_slice_with(&bytes, None, "broken", &limits).unwrap();
    assert!(scene.file_micromaps.is_none());
    match err {
        SceneError::BadMicromap { field, .. } => (field, message),
        other => panic!("not a BadMicromap: {other}"),
    }
}

#[test]
fn broken_micromaps_are_errors_that_name_the_field() {
    let root = "extensions.EXT_mesh_opacity_micromap.micromaps[0]";
    let prim = "meshes[0].primitives[0].extensions.EXT_mesh_opacity_micromap";
    let ext = "EXT_mesh_opacity_micromap";
    let records = good_records();
    let usage = good_usage;
    type Edit = Box<dyn Fn(&mut Value)>;
    type Case<'a> = (&'a str, Vec<u8>, Value, Edit, String, &'a str);
    let cases: Vec<Case> = vec![
        (
            "level above 12",
            [record(0, 13, 1), record(1, 1, 2)].concat(),
            usage(),
            Box::new(|_| {}),
            format!("{root}.triangles record 0"),
            "subdivisionLevel 13",
        ),
        (
            "unknown format",
            [record(0, 1, 3), record(1, 1, 2)].concat(),
            usage(),
            Box::new(|_| {}),
            format!("{root}.triangles record 0"),
            "format 3 is unknown",
        ),
        (
            "states past data",
            [record(0, 1, 1), record(1, 3, 2)].concat(),
            json!({ "counts": [1, 1], "levels": [1, 3], "formats": [1, 2] }),
            Box::new(|_| {}),
            format!("{root}.triangles record 1"),
            "run past the data",
        ),
        (
            "records not a multiple of 8",
            records[..12].to_vec(),
            usage(),
            Box::new(|_| {}),
            format!("{root}.triangles"),
            "not a multiple of the 8-byte",
        ),
        (
            "usage does not add up",
            records.clone(),
            json!({ "counts": [2], "levels": [1], "formats": [2] }),
            Box::new(|_| {}),
            format!("{root}.usageCounts"),
            "but the triangles bufferView has 1",
        ),
        (
            "usage lengths differ",
            records.clone(),
            json!({ "counts": [1, 1], "levels": [1], "formats": [1, 2] }),
            Box::new(|_| {}),
            format!("{root}.usageCounts"),
            "the same number",
        ),
        (
            "usage level above 12",
            records.clone(),
            json!({ "counts": [1, 1], "levels": [1, 14], "formats": [1, 2] }),
            Box::new(|_| {}),
            format!("{root}.usageLevels[1]"),
            "level 14",
        ),
        (
            "bufferView out of range",
            records.clone(),
            usage(),
            Box::new(move |j| j["extensions"][ext]["micromaps"][0]["data"] = json!(40)),
            format!("{root}.data"),
            "bufferView 40 does not exist",
        ),
        (
            "byteStride on triangles",
            records.clone(),
            usage(),
            Box::new(move |j| {
                let v = j["extensions"][ext]["micromaps"][0]["triangles"]
                    .as_u64()
                    .unwrap();
                j["bufferViews"][v as usize]["byteStride"] = json!(8);
            }),
            format!("{root}.triangles"),
            "byteStride 8",
        ),
        (
            "micromap out of range",
            records.clone(),
            usage(),
            Box::new(move |j| {
                j["meshes"][0]["primitives"][1]["extensions"][ext]["micromap"] = json!(3)
            }),
            "meshes[0].primitives[1].extensions.EXT_mesh_opacity_micromap.micromap".to_owned(),
            "micromap 3 does not exist",
        ),
        (
            "index past the records",
            records.clone(),
            usage(),
            Box::new(move |j| {
                j["meshes"][0]["primitives"][0]["extensions"][ext]["micromapBaseTriangle"] =
                    json!(2)
            }),
            format!("{prim}.micromapIndices"),
            "names micromap triangle 2",
        ),
        (
            "wrong index count",
            records.clone(),
            usage(),
            Box::new(move |j| {
                let a = j["meshes"][0]["primitives"][0]["extensions"][ext]["micromapIndices"]
                    .as_u64()
                    .unwrap();
                j["accessors"][a as usize]["count"] = json!(1);
            }),
            format!("{prim}.micromapIndices"),
            "holds 1 indices, but the primitive has 2",
        ),
        (
            "not a triangle list",
            records.clone(),
            usage(),
            Box::new(|j| j["meshes"][0]["primitives"][0]["mode"] = json!(5)),
            prim.to_owned(),
            "mode 4 (TRIANGLES)",
        ),
        (
            "no root micromaps",
            records.clone(),
            usage(),
            Box::new(|j| {
                j.as_object_mut().unwrap().remove("extensions");
            }),
            "extensions.EXT_mesh_opacity_micromap".to_owned(),
            "the root has no micromaps",
        ),
    ];
    for (what, records, usage, edit, field, needle) in cases {
        let (got, message) = broken(&records, usage, edit);
        assert_eq!(got, field, "{what}: {message}");
        assert!(message.contains(needle), "{what}: {message}");
        assert!(message.contains("--rebake"), "{what}: {message}");
    }
}

fn stats_json(args: &[&str]) -> Value {
    json_of(&ommscope(&[&["stats", "--json"], args].concat()))
}

#[test]
fn bake_writes_glb_that_stats_reads_from_file() {
    let dir = TempDir::new("gltf-micromaps-cli");
    let out = dir.0.join("builtin-omm.glb");
    let out_s = out.to_str().unwrap();
    let bake = ommscope(&["bake", "builtin", "--out", out_s]);
    assert!(
        bake.status.success(),
        "{}",
        String::from_utf8_lossy(&bake.stderr)
    );
    let source = stats_json(&["builtin"]);
    let from_file = stats_json(&[out_s]);
    assert_eq!(source["micromaps_source"], "bake");
    assert_eq!(from_file["micromaps_source"], "file");
    assert_eq!(from_file["micromaps_file"]["formats"], json!([2]));
    for key in [
        "triangles",
        "masked_triangles",
        "micro_triangles",
        "special_triangles",
        "unique_micromaps",
        "reused_triangles",
        "raw_bytes",
        "raw_bytes_without_reuse",
        "levels",
        "layouts",
    ] {
        assert_eq!(source[key], from_file[key], "{key}");
    }
    assert_eq!(stats_json(&[out_s, "--rebake"])["micromaps_source"], "bake");

    // The output may replace its input only when asked to.
    let again = ommscope(&["bake", out_s, "--out", out_s]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--overwrite-input"));
    let again = ommscope(&[
        "bake",
        out_s,
        "--out",
        out_s,
        "--overwrite-input",
        "--rebake",
    ]);
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    assert_eq!(stats_json(&[out_s])["raw_bytes"], source["raw_bytes"]);
    // .gltf too, and nothing else.
    let gltf = dir.0.join("builtin-omm.gltf");
    let bake = ommscope(&[
        "bake",
        "builtin",
        "--level",
        "3",
        "--format",
        "2",
        "--out",
        gltf.to_str().unwrap(),
    ]);
    assert!(
        bake.status.success(),
        "{}",
        String::from_utf8_lossy(&bake.stderr)
    );
    let two = stats_json(&[gltf.to_str().unwrap()]);
    assert_eq!(two["micromaps_file"]["formats"], json!([1]));
    assert_eq!(two["micromaps_file"]["levels"], json!([3]));
    let txt = ommscope(&[
        "bake",
        "builtin",
        "--out",
        dir.0.join("x.txt").to_str().unwrap(),
    ]);
    assert!(!txt.status.success());
    assert!(String::from_utf8_lossy(&txt.stderr).contains(".omm, .glb or .gltf"));
    assert_valid(&[&out, &gltf]);
}
