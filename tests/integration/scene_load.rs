//! The glTF/glb loader (`ommscope::scene::load`): the shared third-party scenes against their
//! known counts, and small documents built here (base64 data-URI buffers, images encoded with
//! the `image` crate, files in a temporary folder) for every documented handling and every
//! error variant. Nothing here needs a GPU.

use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::{Vec2, Vec3};
use image::{ImageBuffer, ImageFormat, Luma, LumaA, Pixel, PixelWithColorType, Rgb, Rgba};
use ommscope::micromap::alpha::{Filter, Wrap};
use ommscope::scene::load::{SceneError, load_path, load_slice, open};
use ommscope::scene::{AlphaMode, LightKind, Sampler, Scene};
use serde_json::{Value, json};

// ---------------------------------------------------------------------------------------------
// Building test documents
// ---------------------------------------------------------------------------------------------

/// A glTF document under construction: one binary buffer with its views and accessors. The
/// rest of the JSON (meshes, nodes, materials, …) is passed to [`Doc::json`].
#[derive(Default)]
pub(super) struct Doc {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Doc {
    /// Appends bytes as a new buffer view (4-byte aligned); returns its index.
    pub(super) fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views.push(json!({
            "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()
        }));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    /// A float accessor (`ty` = "VEC2", "VEC3") over `data`; returns its index.
    pub(super) fn floats(&mut self, data: &[f32], ty: &str) -> usize {
        let n = match ty {
            "VEC2" => 2,
            "VEC3" => 3,
            _ => 1,
        };
        let bytes: Vec<u8> = data.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes);
        let mut accessor = json!({
            "bufferView": view, "componentType": 5126, "count": data.len() / n, "type": ty
        });
        // POSITION accessors must give their bounds (the validator checks); finite ones only,
        // so that documents with bad values stay what their tests make of them.
        if n == 3 && !data.is_empty() && data.iter().all(|f| f.is_finite()) {
            let bound = |pick: fn(f32, f32) -> f32| {
                (0..3)
                    .map(|c| data.chunks(3).map(|p| p[c]).reduce(pick).unwrap_or(0.0))
                    .collect::<Vec<f32>>()
            };
            accessor["min"] = json!(bound(f32::min));
            accessor["max"] = json!(bound(f32::max));
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    /// An index accessor of component type 5121 (u8), 5123 (u16) or 5125 (u32).
    pub(super) fn indices(&mut self, data: &[u32], component: u32) -> usize {
        let bytes: Vec<u8> = match component {
            5121 => data.iter().map(|&i| i as u8).collect(),
            5123 => data
                .iter()
                .flat_map(|&i| (i as u16).to_le_bytes())
                .collect(),
            _ => data.iter().flat_map(|&i| i.to_le_bytes()).collect(),
        };
        let view = self.view(&bytes);
        self.accessors.push(json!({
            "bufferView": view, "componentType": component, "count": data.len(), "type": "SCALAR"
        }));
        self.accessors.len() - 1
    }

    /// The whole document: `rest`'s properties plus asset, buffer, views and accessors. With
    /// `glb`, the buffer has no URI (it is the BIN chunk); else it is a base64 data URI.
    pub(super) fn json(&self, rest: &Value, glb: bool) -> Value {
        let mut buffer = json!({ "byteLength": self.bin.len() });
        if !glb {
            buffer["uri"] = json!(format!(
                "data:application/octet-stream;base64,{}",
                base64::encode(&self.bin)
            ));
        }
        let mut doc = json!({
            "asset": { "version": "2.0" },
            "buffers": [buffer],
            "bufferViews": self.views,
            "accessors": self.accessors,
        });
        if let (Some(doc), Some(rest)) = (doc.as_object_mut(), rest.as_object()) {
            for (k, v) in rest {
                doc.insert(k.clone(), v.clone());
            }
        }
        doc
    }

    /// A `.gltf` file's bytes.
    pub(super) fn gltf(&self, rest: &Value) -> Vec<u8> {
        serde_json::to_vec_pretty(&self.json(rest, false)).unwrap()
    }

    /// A `.glb` file's bytes.
    pub(super) fn glb(&self, rest: &Value) -> Vec<u8> {
        glb_from_parts(
            &serde_json::to_vec(&self.json(rest, true)).unwrap(),
            b' ',
            &self.bin,
        )
    }

    /// A unit quad in z = 0 (two triangles, CCW seen from +Z) with UVs equal to its x, y:
    /// the primitive's JSON (no material).
    pub(super) fn quad(&mut self) -> Value {
        self.quad_at(&[0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0.])
    }

    /// A quad with these four corner positions (UVs and indices as [`Doc::quad`]'s).
    pub(super) fn quad_at(&mut self, positions: &[f32; 12]) -> Value {
        let p = self.floats(positions, "VEC3");
        let uv = self.floats(&[0., 0., 1., 0., 1., 1., 0., 1.], "VEC2");
        let i = self.indices(&[0, 1, 2, 0, 2, 3], 5123);
        json!({ "attributes": { "POSITION": p, "TEXCOORD_0": uv }, "indices": i })
    }
}

/// The usual rest of a document: one mesh with `primitives`, drawn by one node.
pub(super) fn one_mesh(primitives: Value) -> Value {
    json!({
        "meshes": [{ "name": "Thing", "primitives": primitives }],
        "nodes": [{ "mesh": 0 }],
        "scenes": [{ "nodes": [0] }],
        "scene": 0,
    })
}

/// Adds properties to a JSON object.
pub(super) fn with(mut base: Value, extra: Value) -> Value {
    if let (Some(base), Some(extra)) = (base.as_object_mut(), extra.as_object()) {
        for (k, v) in extra {
            base.insert(k.clone(), v.clone());
        }
    }
    base
}

/// Loads bytes from memory under the name `test`.
fn load(bytes: &[u8]) -> Result<Scene, SceneError> {
    load_slice(bytes, None, "test")
}

/// Encodes an image buffer as PNG.
pub(super) fn png<P>(width: u32, height: u32, data: Vec<P::Subpixel>) -> Vec<u8>
where
    P: Pixel + PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    let image: ImageBuffer<P, Vec<P::Subpixel>> =
        ImageBuffer::from_raw(width, height, data).unwrap();
    let mut out = Cursor::new(Vec::new());
    image.write_to(&mut out, ImageFormat::Png).unwrap();
    out.into_inner()
}

/// A 2×2 RGBA8 PNG whose first row is opaque and second row transparent.
fn rgba_png() -> Vec<u8> {
    png::<Rgba<u8>>(
        2,
        2,
        vec![255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 0, 9, 9, 9, 0],
    )
}

/// Material, texture and image JSON for one textured material with `alpha_mode`; the image is
/// embedded in a buffer view of `doc`.
pub(super) fn textured(doc: &mut Doc, image: &[u8], alpha_mode: &str) -> Value {
    let view = doc.view(image);
    json!({
        "materials": [{
            "name": "Leaf", "alphaMode": alpha_mode,
            "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } }
        }],
        "textures": [{ "source": 0 }],
        "images": [{ "bufferView": view, "mimeType": "image/png", "name": "leaf.png" }],
    })
}

/// Loads a document whose only material is textured with `image` (MASK) and returns its
/// texture.
fn texture_of(image: &[u8]) -> ommscope::scene::Texture {
    let mut doc = Doc::default();
    let mut prim = doc.quad();
    prim["material"] = json!(0);
    let rest = with(one_mesh(json!([prim])), textured(&mut doc, image, "MASK"));
    let scene = load(&doc.gltf(&rest)).unwrap();
    assert_eq!(scene.textures.len(), 1);
    scene.textures.into_iter().next().unwrap()
}

/// A fresh folder under the system's temporary folder, removed when dropped.
pub(super) struct TempDir(pub(super) PathBuf);

impl TempDir {
    pub(super) fn new(tag: &str) -> TempDir {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!(
            "ommscope-scene-load-{}-{tag}-{n}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    pub(super) fn write(&self, name: &str, bytes: &[u8]) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn approx(a: Vec2, b: Vec2) -> bool {
    (a - b).abs().max_element() < 1e-5
}

// ---------------------------------------------------------------------------------------------
// The shared scenes
// ---------------------------------------------------------------------------------------------

/// Loads one of the shared scenes (read in place; never copied or written).
fn shared(relative: &str) -> Scene {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/scenes")).join(relative);
    load_path(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// The MASK materials of a scene as `(name, cutoff)`.
fn masks(scene: &Scene) -> Vec<(String, f32)> {
    scene
        .materials
        .iter()
        .filter_map(|m| match m.alpha_mode {
            AlphaMode::Mask { cutoff } => Some((m.name.clone(), cutoff)),
            _ => None,
        })
        .collect()
}

/// Checks what every loaded scene must satisfy.
fn sane(scene: &Scene) {
    for t in &scene.triangles {
        assert!((t.material as usize) < scene.materials.len());
        assert!(t.positions.iter().all(|p| p.is_finite()));
        assert!(t.uvs.iter().all(|uv| uv.is_finite()));
    }
    for m in &scene.materials {
        if let Some(b) = m.base_color_texture {
            let t = &scene.textures[b.texture];
            assert_eq!(t.alpha.len(), (t.width * t.height) as usize);
            assert_eq!(t.rgba8.len(), t.alpha.len());
        }
    }
}

#[test]
fn alpha_blend_mode_test_matches_the_table() {
    let scene = shared("AlphaBlendModeTest/AlphaBlendModeTest.gltf");
    sane(&scene);
    assert_eq!(scene.name, "AlphaBlendModeTest");
    assert_eq!(scene.triangles.len(), 61);
    assert_eq!(scene.masked_triangles().len(), 6);
    let masks = masks(&scene);
    assert_eq!(
        masks,
        vec![
            ("MatCutoff25".to_owned(), 0.25),
            ("MatCutoff75".to_owned(), 0.75),
            ("MatCutoffDefault".to_owned(), 0.5),
        ]
    );
    let count = |mode: AlphaMode| {
        scene
            .materials
            .iter()
            .filter(|m| m.alpha_mode == mode)
            .count()
    };
    assert_eq!(count(AlphaMode::Blend), 1);
    assert_eq!(count(AlphaMode::Opaque), 2);
    // The three MASK materials share one 1024² RGBA texture.
    let textures: Vec<usize> = scene
        .materials
        .iter()
        .filter(|m| matches!(m.alpha_mode, AlphaMode::Mask { .. }))
        .map(|m| m.base_color_texture.unwrap().texture)
        .collect();
    assert!(textures.iter().all(|&t| t == textures[0]));
    let t = &scene.textures[textures[0]];
    assert_eq!((t.width, t.height, t.has_alpha), (1024, 1024, true));
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
}

#[test]
fn glass_vase_flowers_matches_the_table() {
    let scene = shared("GlassVaseFlowers/GlassVaseFlowers.gltf");
    sane(&scene);
    assert_eq!(scene.triangles.len(), 14_036);
    assert_eq!(scene.masked_triangles().len(), 7_636);
    assert_eq!(masks(&scene), vec![("Flowers".to_owned(), 0.5)]);
    let flowers = scene
        .materials
        .iter()
        .find(|m| m.name == "Flowers")
        .unwrap();
    let t = &scene.textures[flowers.base_color_texture.unwrap().texture];
    assert_eq!((t.width, t.height, t.has_alpha), (1024, 1024, true));
    let zero = t.alpha.iter().filter(|&&a| a == 0.0).count() as f64 / t.alpha.len() as f64;
    assert!((0.60..0.62).contains(&zero), "{zero}");
}

#[test]
fn glass_broken_window_matches_the_table() {
    let scene = shared("GlassBrokenWindow/GlassBrokenWindow.gltf");
    sane(&scene);
    assert_eq!(scene.triangles.len(), 987);
    assert_eq!(scene.masked_triangles().len(), 2);
    assert_eq!(masks(&scene), vec![("WindowGlass".to_owned(), 0.5)]);
}

#[test]
fn stained_glass_lamp_matches_the_table() {
    let scene = shared("StainedGlassLamp/StainedGlassLamp.gltf");
    sane(&scene);
    assert_eq!(scene.triangles.len(), 35_132);
    assert_eq!(scene.masked_triangles().len(), 4_992);
    assert_eq!(
        masks(&scene),
        vec![("grill".to_owned(), 0.5), ("stainedglass".to_owned(), 0.5)]
    );
    let size = |name: &str| {
        let m = scene.materials.iter().find(|m| m.name == name).unwrap();
        let t = &scene.textures[m.base_color_texture.unwrap().texture];
        (t.width, t.height, t.has_alpha)
    };
    assert_eq!(size("grill"), (1024, 1024, true));
    assert_eq!(size("stainedglass"), (2048, 1024, true));
    // The grill is the hard case: ~60% of its texels are partially transparent.
    let grill = scene.materials.iter().find(|m| m.name == "grill").unwrap();
    let t = &scene.textures[grill.base_color_texture.unwrap().texture];
    let partial = t.alpha.iter().filter(|&&a| a > 0.0 && a < 1.0).count() as f64;
    let partial = partial / t.alpha.len() as f64;
    assert!((0.58..0.61).contains(&partial), "{partial}");
}

// ---------------------------------------------------------------------------------------------
// Containers: .gltf, .glb, files
// ---------------------------------------------------------------------------------------------

#[test]
fn gltf_and_glb_give_the_same_scene() {
    let mut doc = Doc::default();
    let mut prim = doc.quad();
    prim["material"] = json!(0);
    let rest = with(
        one_mesh(json!([prim])),
        textured(&mut doc, &rgba_png(), "MASK"),
    );
    let a = load(&doc.gltf(&rest)).unwrap();
    let b = load(&doc.glb(&rest)).unwrap();
    assert_eq!(a.triangles, b.triangles);
    assert_eq!(a.materials, b.materials);
    assert_eq!(a.textures, b.textures);
    assert_eq!(a.triangles.len(), 2);
    assert_eq!(a.masked_triangles(), vec![0, 1]);
    assert_eq!(
        a.triangles[0].positions,
        [Vec3::ZERO, Vec3::new(1., 0., 0.), Vec3::new(1., 1., 0.)]
    );
    assert_eq!(
        a.triangles[0].uvs,
        [Vec2::ZERO, Vec2::new(1., 0.), Vec2::new(1., 1.)]
    );
    assert_eq!(a.textures[0].name, "leaf.png");
    // JSON chunk padded with NULs instead of spaces (seen in the wild) still loads.
    let mut json = serde_json::to_vec(&doc.json(&rest, true)).unwrap();
    json.extend_from_slice(&[0; 4]);
    let nul_padded = glb_from_parts(&json, 0, &doc.bin);
    assert_eq!(load(&nul_padded).unwrap().triangles, a.triangles);
}

#[test]
fn external_files_are_read_beside_the_gltf() {
    let dir = TempDir::new("external");
    let mut doc = Doc::default();
    let mut prim = doc.quad();
    prim["material"] = json!(0);
    dir.write("mesh data.bin", &doc.bin);
    dir.write("leaf texture.png", &rgba_png());
    let mut json = doc.json(
        &with(
            one_mesh(json!([prim])),
            json!({
                "materials": [{ "alphaMode": "MASK",
                    "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } } }],
                "textures": [{ "source": 0 }],
                "images": [{ "uri": "leaf%20texture.png" }],
            }),
        ),
        false,
    );
    json["buffers"][0]["uri"] = json!("mesh%20data.bin");
    let path = dir.write("Scene.gltf", &serde_json::to_vec(&json).unwrap());
    let scene = load_path(&path).unwrap();
    assert_eq!(scene.name, "Scene");
    assert_eq!(scene.triangles.len(), 2);
    assert_eq!(scene.textures[0].name, "leaf%20texture.png");
    assert_eq!(scene.materials[0].name, "material 0");
    // The same document from memory has nowhere to find its files.
    let bytes = serde_json::to_vec(&json).unwrap();
    assert!(matches!(
        load(&bytes),
        Err(SceneError::BadBuffer { buffer: 0, .. })
    ));
    // A .glb on disk.
    let glb = dir.write("Packed.glb", &doc.glb(&one_mesh(json!([doc_quad_only()]))));
    assert_eq!(load_path(&glb).unwrap().name, "Packed");
}

/// A primitive for a document whose first accessors are a quad's (see [`Doc::quad`]).
fn doc_quad_only() -> Value {
    json!({ "attributes": { "POSITION": 0, "TEXCOORD_0": 1 }, "indices": 2 })
}

#[test]
fn builtin_opens() {
    if ommscope::scene::generate::builtin_glb_bytes().is_empty() {
        // The generator's asset is still a placeholder: all that can be checked is that the
        // word `builtin` reaches it (and that empty bytes are an error, not a panic).
        eprintln!("skipped: assets/builtin.glb is empty");
        assert!(matches!(open("builtin"), Err(SceneError::Json { .. })));
        return;
    }
    let scene = open("builtin").unwrap();
    assert_eq!(scene.name, "builtin");
    assert!(!scene.triangles.is_empty());
    sane(&scene);
}

// ---------------------------------------------------------------------------------------------
// Bad input: one test per error variant
// ---------------------------------------------------------------------------------------------

#[test]
fn missing_file_is_io() {
    let err = load_path(Path::new("/nonexistent/ommscope/nothing.gltf")).unwrap_err();
    assert!(matches!(err, SceneError::Io { .. }), "{err}");
    assert!(err.to_string().contains("nothing.gltf"), "{err}");
    assert!(matches!(
        open("/nonexistent/x.glb"),
        Err(SceneError::Io { .. })
    ));
}

#[test]
fn not_json_is_json_error() {
    for bytes in [
        &b"hello"[..],
        b"",
        b"{\"asset\": ",
        b"[1, 2]",
        b"\x00\x01\x02",
    ] {
        let err = load(bytes).unwrap_err();
        assert!(matches!(err, SceneError::Json { .. }), "{err}");
        assert!(err.to_string().starts_with("test: "), "{err}");
    }
}

#[test]
fn bad_glb_headers_are_glb_errors() {
    let mut doc = Doc::default();
    let prim = doc.quad();
    let glb = doc.glb(&one_mesh(json!([prim])));
    assert!(load(&glb).is_ok());
    let mut version = glb.clone();
    version[4] = 1;
    let mut long = glb.clone();
    long[8..12].copy_from_slice(&(glb.len() as u32 + 100).to_le_bytes());
    let mut chunk = glb.clone();
    chunk[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    let mut not_json = glb.clone();
    not_json[16..20].copy_from_slice(b"BIN\0");
    for bad in [
        &b"glTF"[..],
        &glb[..11],
        &glb[..glb.len() - 1],
        &version,
        &long,
        &chunk,
        &not_json,
    ] {
        let err = load(bad).unwrap_err();
        assert!(matches!(err, SceneError::Glb { .. }), "{err}");
    }
}

#[test]
fn invalid_references_are_invalid() {
    let mut doc = Doc::default();
    let mut prim = doc.quad();
    prim["material"] = json!(5);
    let err = load(&doc.gltf(&one_mesh(json!([prim])))).unwrap_err();
    assert!(matches!(err, SceneError::Invalid { .. }), "{err}");
    assert!(err.to_string().contains("material"), "{err}");
}

#[test]
fn unsupported_required_extension() {
    let mut doc = Doc::default();
    let prim = doc.quad();
    let rest = with(
        one_mesh(json!([prim])),
        json!({ "extensionsRequired": ["KHR_draco_mesh_compression"],
                "extensionsUsed": ["KHR_draco_mesh_compression"] }),
    );
    let err = load(&doc.gltf(&rest)).unwrap_err();
    assert!(
        matches!(&err, SceneError::UnsupportedExtension { extension, .. } if extension == "KHR_draco_mesh_compression"),
        "{err}"
    );
    // A required extension the loader implements is fine.
    let rest = with(
        one_mesh(json!([doc_quad_only()])),
        json!({ "extensionsRequired": ["KHR_texture_transform"],
                "extensionsUsed": ["KHR_texture_transform"] }),
    );
    assert!(load(&doc.gltf(&rest)).is_ok());
}

#[test]
fn accessor_index_out_of_range() {
    let mut doc = Doc::default();
    let mut prim = doc.quad();
    prim["attributes"]["POSITION"] = json!(99);
    let err = load(&doc.gltf(&one_mesh(json!([prim.clone()])))).unwrap_err();
    assert!(
        matches!(
            err,
            SceneError::AccessorIndex {
                accessor: 99,
                count: 3,
                ..
            }
        ),
        "{err}"
    );
    assert!(
        err.to_string()
            .contains("POSITION of primitive 0 of mesh 0 \"Thing\""),
        "{err}"
    );
    prim["attributes"]["POSITION"] = json!(0);
    prim["indices"] = json!(7);
    let err = load(&doc.gltf(&one_mesh(json!([prim])))).unwrap_err();
    assert!(
        matches!(err, SceneError::AccessorIndex { accessor: 7, .. }),
        "{err}"
    );
}

#[test]
fn image_index_out_of_range() {
    let mut doc = Doc::default();
    let mut prim = doc.quad();
    prim["material"] = json!(0);
    let mut rest = with(
        one_mesh(json!([prim])),
        textured(&mut doc, &rgba_png(), "MASK"),
    );
    rest["textures"][0]["source"] = json!(3);
    let err = load(&doc.gltf(&rest)).unwrap_err();
    assert!(
        matches!(
            err,
            SceneError::ImageIndex {
                texture: 0,
                image: 3,
                count: 1,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn missing_bin_is_missing_buffer() {
    let dir = TempDir::new("missing-bin");
    let mut doc = Doc::default();
    let prim = doc.quad();
    let mut json = doc.json(&one_mesh(json!([prim])), false);
    json["buffers"][0]["uri"] = json!("gone.bin");
    let path = dir.write("NoBin.gltf", &serde_json::to_vec(&json).unwrap());
    let err = load_path(&path).unwrap_err();
    assert!(
        matches!(err, SceneError::MissingBuffer { buffer: 0, .. }),
        "{err}"
    );
    let message = err.to_string();
    assert!(
        message.contains("gone.bin") && message.contains("NoBin.gltf"),
        "{message}"
    );
}

#[test]
fn bad_buffer_sources() {
    let mut doc = Doc::default();
    let prim = doc.quad();
    let rest = one_mesh(json!([prim]));
    let mut json = doc.json(&rest, false);
    json["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,@@@not base64@@@");
    let err = load(&serde_json::to_vec(&json).unwrap()).unwrap_err();
    assert!(
        matches!(err, SceneError::BadBuffer { buffer: 0, .. }),
        "{err}"
    );
    json["buffers"][0]["uri"] = json!("https://example.com/x.bin");
    let err = load(&serde_json::to_vec(&json).unwrap()).unwrap_err();
    assert!(matches!(err, SceneError::BadBuffer { .. }), "{err}");
    // A buffer with no URI in a .gltf: there is no BIN chunk to take.
    let json = doc.json(&rest, true);
    let err = load(&serde_json::to_vec(&json).unwrap()).unwrap_err();
    assert!(matches!(err, SceneError::BadBuffer { .. }), "{err}");
}

#[test]
fn short_buffer_is_buffer_too_short() {
    let mut doc = Doc::default();
    let prim = doc.quad();
    let mut json = doc.json(&one_mesh(json!([prim])), false);
    json["buffers"][0]["byteLength"] = json!(doc.bin.len() + 40);
    let err = load(&serde_json::to_vec(&json).unwrap()).unwrap_err();
    assert!(
        matches!(err, SceneError::BufferTooShort { buffer: 0, .. }),
        "{err}"
    );
    // A truncated BIN chunk: the GLB claims its JSON's byteLength, the chunk is shorter.
    let mut glb_json = doc.json(&one_mesh(json!([doc_quad_only()])), true);
    glb_json["buffers"][0]["byteLength"] = json!(doc.bin.len() + 40);
    let glb = glb_from_parts(&serde_json::to_vec(&glb_json).unwrap(), b' ', &doc.bin);
    let err = load(&glb).unwrap_err();
    assert!(matches!(err, SceneError::BufferTooShort { .. }), "{err}");
}

/// Packs JSON bytes (padded with `pad` to 4 bytes) and a BIN chunk into a GLB; no checks.
fn glb_from_parts(json: &[u8], pad: u8, bin: &[u8]) -> Vec<u8> {
    let mut json = json.to_vec();
    while !json.len().is_multiple_of(4) {
        json.push(pad);
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

#[test]
fn accessor_past_its_buffer_is_bad_accessor() {
    let mut doc = Doc::default();
    let prim = doc.quad();
    // POSITION claims more vertices than its view holds.
    let mut json = doc.json(&one_mesh(json!([prim.clone()])), false);
    json["accessors"][0]["count"] = json!(5);
    let err = load(&serde_json::to_vec(&json).unwrap()).unwrap_err();
    assert!(
        matches!(err, SceneError::BadAccessor { accessor: 0, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("POSITION of primitive 0"), "{err}");
    // A view that runs past its buffer.
    let mut json = doc.json(&one_mesh(json!([prim.clone()])), false);
    json["bufferViews"][0]["byteLength"] = json!(10_000);
    let err = load(&serde_json::to_vec(&json).unwrap()).unwrap_err();
    assert!(
        matches!(err, SceneError::BadAccessor { accessor: 0, .. }),
        "{err}"
    );
    assert!(
        err.to_string().contains("runs past the end of buffer 0"),
        "{err}"
    );
    // A huge count must not overflow or allocate.
    let mut json = doc.json(&one_mesh(json!([prim.clone()])), false);
    json["accessors"][2]["count"] = json!(u32::MAX);
    let err = load(&serde_json::to_vec(&json).unwrap()).unwrap_err();
    assert!(
        matches!(err, SceneError::BadAccessor { accessor: 2, .. }),
        "{err}"
    );
    // The wrong type: VEC2 positions, float indices.
    let mut json = doc.json(&one_mesh(json!([prim.clone()])), false);
    json["accessors"][0]["type"] = json!("VEC2");
    let err = load(&serde_json::to_vec(&json).unwrap()).unwrap_err();
    assert!(
        matches!(err, SceneError::BadAccessor { accessor: 0, .. }),
        "{err}"
    );
    let mut json = doc.json(&one_mesh(json!([prim.clone()])), false);
    json["accessors"][2]["componentType"] = json!(5126);
    let err = load(&serde_json::to_vec(&json).unwrap()).unwrap_err();
    assert!(
        matches!(err, SceneError::BadAccessor { accessor: 2, .. }),
        "{err}"
    );
    // A stride smaller than one element.
    let mut json = doc.json(&one_mesh(json!([prim])), false);
    json["bufferViews"][0]["byteStride"] = json!(4);
    let err = load(&serde_json::to_vec(&json).unwrap()).unwrap_err();
    assert!(
        matches!(err, SceneError::BadAccessor { accessor: 0, .. }),
        "{err}"
    );
}

#[test]
fn missing_texture_file_is_missing_image() {
    let dir = TempDir::new("missing-image");
    let mut doc = Doc::default();
    let mut prim = doc.quad();
    prim["material"] = json!(0);
    let rest = with(
        one_mesh(json!([prim])),
        json!({
            "materials": [{ "name": "Leaf", "alphaMode": "MASK",
                "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } } }],
            "textures": [{ "source": 1 }],
            "images": [{ "uri": "normal.png" }, { "uri": "leaf.png", "name": "LeafAlpha" }],
        }),
    );
    let path = dir.write("Tree.gltf", &doc.gltf(&rest));
    let err = load_path(&path).unwrap_err();
    assert!(
        matches!(err, SceneError::MissingImage { image: 1, .. }),
        "{err}"
    );
    let message = err.to_string();
    assert!(
        message.contains("image 1")
            && message.contains("LeafAlpha")
            && message.contains("leaf.png")
            && message.contains("Tree.gltf"),
        "{message}"
    );
    // Unused images (here image 0, a missing normal map) are never read.
    dir.write("leaf.png", &rgba_png());
    assert!(load_path(&path).is_ok());
}

#[test]
fn corrupt_texture_is_bad_image() {
    let mut bytes = rgba_png();
    let mid = bytes.len() / 2;
    bytes.truncate(mid);
    let mut doc = Doc::default();
    let mut prim = doc.quad();
    prim["material"] = json!(0);
    let rest = with(one_mesh(json!([prim])), textured(&mut doc, &bytes, "MASK"));
    let err = load(&doc.gltf(&rest)).unwrap_err();
    assert!(
        matches!(err, SceneError::BadImage { image: 0, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("leaf.png"), "{err}");
    // Not an image at all, and a data URI with bad base64.
    for uri in [
        format!(
            "data:image/png;base64,{}",
            base64::encode(b"definitely not a png")
        ),
        "data:image/png;base64,!!!".to_owned(),
    ] {
        let mut doc = Doc::default();
        let mut prim = doc.quad();
        prim["material"] = json!(0);
        let mut rest = with(one_mesh(json!([prim])), textured(&mut doc, &[], "MASK"));
        rest["images"][0] = json!({ "uri": uri });
        let err = load(&doc.gltf(&rest)).unwrap_err();
        assert!(
            matches!(err, SceneError::BadImage { image: 0, .. }),
            "{err}"
        );
    }
}

#[test]
fn mask_without_texcoords_is_missing_texcoord() {
    let mut doc = Doc::default();
    let p = doc.floats(&[0., 0., 0., 1., 0., 0., 0., 1., 0.], "VEC3");
    let prim = json!({ "attributes": { "POSITION": p }, "material": 0 });
    let rest = with(
        json!({
            "meshes": [{ "name": "Leaves", "primitives": [prim] }],
            "nodes": [{ "mesh": 0 }], "scenes": [{ "nodes": [0] }],
        }),
        textured(&mut doc, &rgba_png(), "MASK"),
    );
    let err = load(&doc.gltf(&rest)).unwrap_err();
    assert!(
        matches!(
            err,
            SceneError::MissingTexCoord {
                primitive: 0,
                set: 0,
                ..
            }
        ),
        "{err}"
    );
    assert_eq!(
        err.to_string(),
        "test: primitive 0 of mesh 0 \"Leaves\" uses MASK material 0 \"Leaf\", which reads \
         TEXCOORD_0, but has none"
    );
    // OPAQUE and BLEND materials only warn, and get zero UVs.
    let mut rest = rest;
    rest["materials"][0]["alphaMode"] = json!("BLEND");
    let scene = load(&doc.gltf(&rest)).unwrap();
    assert_eq!(scene.triangles[0].uvs, [Vec2::ZERO; 3]);
    assert_eq!(scene.warnings.len(), 1);
    assert!(
        scene.warnings[0].contains("TEXCOORD_0"),
        "{:?}",
        scene.warnings
    );
}

#[test]
fn texcoord_override_names_the_missing_set() {
    let mut doc = Doc::default();
    let mut prim = doc.quad();
    prim["material"] = json!(0);
    let mut rest = with(
        one_mesh(json!([prim])),
        textured(&mut doc, &rgba_png(), "MASK"),
    );
    rest["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
        json!({ "KHR_texture_transform": { "texCoord": 1 } });
    let err = load(&doc.gltf(&rest)).unwrap_err();
    assert!(
        matches!(err, SceneError::MissingTexCoord { set: 1, .. }),
        "{err}"
    );
}

#[test]
fn non_finite_positions_and_uvs_are_refused() {
    for (attribute, vertex, value) in [
        ("POSITION", 2usize, f32::NAN),
        ("POSITION", 1, f32::INFINITY),
        ("TEXCOORD_0", 3, f32::NEG_INFINITY),
        ("TEXCOORD_0", 0, f32::NAN),
    ] {
        let mut doc = Doc::default();
        let mut positions = vec![0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0.];
        let mut uvs = vec![0., 0., 1., 0., 1., 1., 0., 1.];
        if attribute == "POSITION" {
            positions[vertex * 3 + 1] = value;
        } else {
            uvs[vertex * 2] = value;
        }
        let p = doc.floats(&positions, "VEC3");
        let uv = doc.floats(&uvs, "VEC2");
        let prim = json!({ "attributes": { "POSITION": p, "TEXCOORD_0": uv }, "material": 0 });
        let rest = with(
            one_mesh(json!([prim])),
            textured(&mut doc, &rgba_png(), "MASK"),
        );
        let err = load(&doc.gltf(&rest)).unwrap_err();
        match &err {
            SceneError::NonFinite {
                mesh,
                primitive: 0,
                vertex: v,
                attribute: a,
                ..
            } => {
                assert_eq!(
                    (*v, a.as_str(), mesh.as_str()),
                    (vertex, attribute, "mesh 0 \"Thing\"")
                );
            }
            other => panic!("{other}"),
        }
    }
}

#[test]
fn huge_uvs_and_zero_area_triangles_are_kept() {
    let mut doc = Doc::default();
    let big = (1u32 << 21) as f32;
    let p = doc.floats(&[0., 0., 0., 1., 0., 0., 2., 0., 0.], "VEC3");
    let uv = doc.floats(&[big, -big, 0., 0., 1e30, 1.], "VEC2");
    let prim = json!({ "attributes": { "POSITION": p, "TEXCOORD_0": uv }, "material": 0 });
    let rest = with(
        one_mesh(json!([prim])),
        textured(&mut doc, &rgba_png(), "MASK"),
    );
    let scene = load(&doc.gltf(&rest)).unwrap();
    assert_eq!(scene.triangles.len(), 1);
    assert_eq!(scene.triangles[0].uvs[0], Vec2::new(big, -big));
    assert_eq!(scene.triangles[0].uvs[2], Vec2::new(1e30, 1.));
}

#[test]
fn vertex_index_out_of_range() {
    let mut doc = Doc::default();
    let p = doc.floats(&[0., 0., 0., 1., 0., 0., 0., 1., 0.], "VEC3");
    let i = doc.indices(&[0, 1, 2, 2, 1, 3], 5125);
    let prim = json!({ "attributes": { "POSITION": p }, "indices": i });
    let err = load(&doc.gltf(&one_mesh(json!([prim])))).unwrap_err();
    assert!(
        matches!(
            err,
            SceneError::VertexIndex {
                position: 5,
                index: 3,
                vertex_count: 3,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn node_cycles_are_bad_nodes() {
    let mut doc = Doc::default();
    let prim = doc.quad();
    let rest = json!({
        "meshes": [{ "primitives": [prim] }],
        "nodes": [{ "mesh": 0, "children": [1] }, { "name": "Loop", "children": [0] }],
        "scenes": [{ "nodes": [0] }],
    });
    let err = load(&doc.gltf(&rest)).unwrap_err();
    assert!(matches!(err, SceneError::BadNode { .. }), "{err}");
    // A node that is its own child.
    let rest = json!({
        "meshes": [{ "primitives": [doc_quad_only()] }],
        "nodes": [{ "mesh": 0, "children": [0] }],
        "scenes": [{ "nodes": [0] }],
    });
    assert!(matches!(
        load(&doc.gltf(&rest)),
        Err(SceneError::BadNode { .. })
    ));
    // A zero quaternion cannot be normalised.
    let rest = json!({
        "meshes": [{ "primitives": [doc_quad_only()] }],
        "nodes": [{ "mesh": 0, "rotation": [0, 0, 0, 0] }],
        "scenes": [{ "nodes": [0] }],
    });
    assert!(matches!(
        load(&doc.gltf(&rest)),
        Err(SceneError::BadNode { .. })
    ));
}

// ---------------------------------------------------------------------------------------------
// Textures: every colour type
// ---------------------------------------------------------------------------------------------

#[test]
fn grey_png_has_no_alpha() {
    let t = texture_of(&png::<Luma<u8>>(2, 1, vec![10, 200]));
    assert!(!t.has_alpha);
    assert_eq!(t.alpha, vec![1.0, 1.0]);
    assert_eq!(t.rgba8, vec![[10, 10, 10, 255], [200, 200, 200, 255]]);
    let t = texture_of(&png::<Luma<u16>>(2, 1, vec![0, 65535]));
    assert!(!t.has_alpha);
    assert_eq!(t.alpha, vec![1.0, 1.0]);
    assert_eq!(t.rgba8, vec![[0, 0, 0, 255], [255, 255, 255, 255]]);
}

#[test]
fn grey_alpha_png_reads_its_alpha() {
    let t = texture_of(&png::<LumaA<u8>>(2, 1, vec![50, 0, 60, 128]));
    assert!(t.has_alpha);
    assert_eq!(t.alpha, vec![0.0, 128.0 / 255.0]);
    assert_eq!(t.rgba8[1], [60, 60, 60, 128]);
    let t = texture_of(&png::<LumaA<u16>>(3, 1, vec![0, 1, 0, 32769, 0, 65534]));
    assert!(t.has_alpha);
    assert_eq!(
        t.alpha,
        vec![1.0 / 65535.0, 32769.0 / 65535.0, 65534.0 / 65535.0]
    );
}

#[test]
fn sixteen_bit_rgba_keeps_sixteen_bit_alpha() {
    let t = texture_of(&png::<Rgba<u16>>(
        2,
        1,
        vec![65535, 0, 0, 1, 0, 65535, 0, 65535],
    ));
    assert!(t.has_alpha);
    // 1/65535 is below any 8-bit step: the precision survives.
    assert_eq!(t.alpha, vec![1.0 / 65535.0, 1.0]);
    assert!(t.alpha[0] > 0.0 && t.alpha[0] < 1.0 / 255.0);
    assert_eq!(t.rgba8, vec![[255, 0, 0, 0], [0, 255, 0, 255]]);
}

#[test]
fn rgb_png_and_jpeg_have_no_alpha() {
    let t = texture_of(&png::<Rgb<u8>>(1, 2, vec![1, 2, 3, 4, 5, 6]));
    assert!(!t.has_alpha);
    assert_eq!(t.alpha, vec![1.0; 2]);
    assert_eq!(t.rgba8, vec![[1, 2, 3, 255], [4, 5, 6, 255]]);
    let t = texture_of(&png::<Rgb<u16>>(1, 1, vec![65535, 0, 65535]));
    assert!(!t.has_alpha);
    assert_eq!(t.rgba8, vec![[255, 0, 255, 255]]);
    let image: ImageBuffer<Rgb<u8>, Vec<u8>> = ImageBuffer::from_pixel(8, 8, Rgb([200, 100, 50]));
    let mut jpeg = Cursor::new(Vec::new());
    image.write_to(&mut jpeg, ImageFormat::Jpeg).unwrap();
    let t = texture_of(&jpeg.into_inner());
    assert!(!t.has_alpha);
    assert_eq!((t.width, t.height), (8, 8));
    assert!(t.alpha.iter().all(|&a| a == 1.0));
}

#[test]
fn row_zero_is_the_first_row() {
    let t = texture_of(&rgba_png());
    assert_eq!(t.alpha, vec![1.0, 1.0, 0.0, 0.0]);
    assert_eq!(t.rgba8[0], [255, 0, 0, 255]);
    assert_eq!(t.rgba8[2], [0, 0, 255, 0]);
}

// ---------------------------------------------------------------------------------------------
// Geometry: modes, index types, node transforms
// ---------------------------------------------------------------------------------------------

/// Five vertices on a zig-zag, for strips and fans.
fn five(doc: &mut Doc) -> usize {
    doc.floats(
        &[0., 0., 0., 1., 0., 0., 0., 1., 0., 1., 1., 0., 0., 2., 0.],
        "VEC3",
    )
}

/// A scene's triangles as the x, y of their corners, for comparing vertex order.
fn corners(scene: &Scene) -> Vec<[[f32; 2]; 3]> {
    scene
        .triangles
        .iter()
        .map(|t| t.positions.map(|p| [p.x, p.y]))
        .collect()
}

#[test]
fn strips_and_fans_become_lists() {
    let mut doc = Doc::default();
    let p = five(&mut doc);
    let strip = load(&doc.gltf(&one_mesh(json!([
        { "attributes": { "POSITION": p }, "mode": 5 }
    ]))))
    .unwrap();
    // glTF §3.7.2.1: {v_i, v_(i+1+i%2), v_(i+2-i%2)}.
    assert_eq!(
        corners(&strip),
        vec![
            [[0., 0.], [1., 0.], [0., 1.]],
            [[1., 0.], [1., 1.], [0., 1.]],
            [[0., 1.], [1., 1.], [0., 2.]],
        ]
    );
    let fan = load(&doc.gltf(&one_mesh(json!([
        { "attributes": { "POSITION": p }, "mode": 6 }
    ]))))
    .unwrap();
    // {v_(i+1), v_(i+2), v_0}.
    assert_eq!(
        corners(&fan),
        vec![
            [[1., 0.], [0., 1.], [0., 0.]],
            [[0., 1.], [1., 1.], [0., 0.]],
            [[1., 1.], [0., 2.], [0., 0.]],
        ]
    );
    // An indexed strip reads its vertices through the indices.
    let i = doc.indices(&[4, 3, 2, 1], 5121);
    let indexed = load(&doc.gltf(&one_mesh(json!([
        { "attributes": { "POSITION": p }, "indices": i, "mode": 5 }
    ]))))
    .unwrap();
    assert_eq!(
        corners(&indexed),
        vec![
            [[0., 2.], [1., 1.], [0., 1.]],
            [[1., 1.], [1., 0.], [0., 1.]]
        ]
    );
    // Every triangle of the strip keeps the first one's facing (+Z).
    for t in &strip.triangles {
        let n = (t.positions[1] - t.positions[0]).cross(t.positions[2] - t.positions[0]);
        assert!(n.z > 0.0, "{t:?}");
    }
}

#[test]
fn points_and_lines_are_skipped_with_a_warning() {
    let mut doc = Doc::default();
    let p = five(&mut doc);
    let rest = json!({
        "meshes": [{ "name": "Wires", "primitives": [
            { "attributes": { "POSITION": p }, "mode": 0 },
            { "attributes": { "POSITION": p }, "mode": 1 },
            { "attributes": { "POSITION": p }, "mode": 3 },
            { "attributes": { "POSITION": p }, "mode": 4 },
        ] }],
        "nodes": [{ "mesh": 0 }], "scenes": [{ "nodes": [0] }],
    });
    let scene = load(&doc.gltf(&rest)).unwrap();
    assert_eq!(scene.triangles.len(), 1);
    assert_eq!(scene.warnings.len(), 4, "{:?}", scene.warnings);
    assert!(scene.warnings[0].contains("primitive 0 of mesh 0 \"Wires\""));
    assert!(scene.warnings[1].contains("primitive 1 of mesh 0 \"Wires\""));
    assert!(scene.warnings[2].contains("primitive 2"));
    // Five vertices as a list: the last two are dropped, with a warning.
    assert!(scene.warnings[3].contains("not a multiple of 3"));
}

#[test]
fn every_index_type_reads_the_same() {
    let mut results = Vec::new();
    for component in [5121, 5123, 5125] {
        let mut doc = Doc::default();
        let p = five(&mut doc);
        let i = doc.indices(&[0, 1, 2, 2, 1, 3, 4, 3, 2], component);
        let scene = load(&doc.gltf(&one_mesh(json!([
            { "attributes": { "POSITION": p }, "indices": i }
        ]))))
        .unwrap();
        results.push(corners(&scene));
    }
    assert_eq!(results[0].len(), 3);
    assert_eq!(results[0], results[1]);
    assert_eq!(results[0], results[2]);
}

#[test]
fn normalized_and_sparse_accessors() {
    let mut doc = Doc::default();
    let p = doc.floats(&[0., 0., 0., 1., 0., 0., 0., 1., 0.], "VEC3");
    // TEXCOORD_0 as normalized u16, then replaced in part by a sparse accessor.
    let raw: Vec<u8> = [0u16, 0, 65535, 0, 0, 32768]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let uv_view = doc.view(&raw);
    let idx_view = doc.view(&[2u8]);
    let val_view = doc.view(&[0xFF, 0xFF, 0xFF, 0xFF]);
    doc.accessors.push(json!({
        "bufferView": uv_view, "componentType": 5123, "normalized": true, "count": 3, "type": "VEC2",
        "sparse": { "count": 1,
            "indices": { "bufferView": idx_view, "componentType": 5121 },
            "values": { "bufferView": val_view } }
    }));
    let uv = doc.accessors.len() - 1;
    let prim = json!({ "attributes": { "POSITION": p, "TEXCOORD_0": uv }, "material": 0 });
    let rest = with(
        one_mesh(json!([prim])),
        textured(&mut doc, &rgba_png(), "MASK"),
    );
    let scene = load(&doc.gltf(&rest)).unwrap();
    assert_eq!(
        scene.triangles[0].uvs,
        [Vec2::ZERO, Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0)]
    );
}

#[test]
fn node_transforms_place_every_instance() {
    let mut doc = Doc::default();
    let p = doc.floats(&[0., 0., 0., 1., 0., 0., 0., 1., 0.], "VEC3");
    let rest = json!({
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": p } }] }],
        "nodes": [
            { "mesh": 0, "translation": [10, 0, 0] },
            { "mesh": 0, "translation": [0, 5, 0], "scale": [2, 2, 2] },
            { "translation": [0, 0, 1], "children": [3] },
            { "mesh": 0, "matrix": [3,0,0,0, 0,3,0,0, 0,0,3,0, 1,1,1,1] },
            { "mesh": 0, "translation": [100, 0, 0] }
        ],
        "scenes": [{ "nodes": [4] }, { "nodes": [0, 1, 2] }],
        "scene": 1,
    });
    let scene = load(&doc.gltf(&rest)).unwrap();
    let v = Vec3::new;
    assert_eq!(
        scene
            .triangles
            .iter()
            .map(|t| t.positions)
            .collect::<Vec<_>>(),
        vec![
            [v(10., 0., 0.), v(11., 0., 0.), v(10., 1., 0.)],
            [v(0., 5., 0.), v(2., 5., 0.), v(0., 7., 0.)],
            // Parent translation, then the child's matrix (scale 3, translate 1).
            [v(1., 1., 2.), v(4., 1., 2.), v(1., 4., 2.)],
        ]
    );
    // Without a default scene, scene 0 is drawn.
    let mut rest = rest;
    rest.as_object_mut().unwrap().remove("scene");
    let scene = load(&doc.gltf(&rest)).unwrap();
    assert_eq!(scene.triangles.len(), 1);
    assert_eq!(scene.triangles[0].positions[0], v(100., 0., 0.));
    // Without any scene, every root node is drawn: 0, 1, 2 (with 3) and 4.
    rest.as_object_mut().unwrap().remove("scenes");
    assert_eq!(load(&doc.gltf(&rest)).unwrap().triangles.len(), 4);
}

#[test]
fn mirroring_transforms_keep_the_winding() {
    let mut doc = Doc::default();
    let p = doc.floats(&[0., 0., 0., 1., 0., 0., 0., 1., 0.], "VEC3");
    let uv = doc.floats(&[0., 0., 1., 0., 0., 1.], "VEC2");
    let rest = with(
        json!({
            "meshes": [{ "primitives": [{ "attributes": { "POSITION": p, "TEXCOORD_0": uv },
                                          "material": 0 }] }],
            "nodes": [{ "mesh": 0, "scale": [-1, 1, 1] }, { "mesh": 0 }],
            "scenes": [{ "nodes": [0, 1] }],
        }),
        textured(&mut doc, &rgba_png(), "MASK"),
    );
    let scene = load(&doc.gltf(&rest)).unwrap();
    let normal = |t: &ommscope::scene::Triangle| {
        (t.positions[1] - t.positions[0]).cross(t.positions[2] - t.positions[0])
    };
    let mirrored = &scene.triangles[0];
    assert_eq!(
        mirrored.positions,
        [Vec3::ZERO, Vec3::new(0., 1., 0.), Vec3::new(-1., 0., 0.)]
    );
    // The UVs travel with their corners.
    assert_eq!(
        mirrored.uvs,
        [Vec2::ZERO, Vec2::new(0., 1.), Vec2::new(1., 0.)]
    );
    // Both copies face +Z: the mirror did not turn the triangle inside out.
    assert!(normal(mirrored).z > 0.0 && normal(&scene.triangles[1]).z > 0.0);
}

// ---------------------------------------------------------------------------------------------
// Materials, UV transforms, samplers, lights
// ---------------------------------------------------------------------------------------------

#[test]
fn materials_read_their_properties() {
    let mut doc = Doc::default();
    let prim = doc.quad();
    let mut with_mat = prim.clone();
    with_mat["material"] = json!(0);
    let rest = json!({
        "meshes": [{ "primitives": [with_mat, prim.clone(), prim] }],
        "nodes": [{ "mesh": 0 }], "scenes": [{ "nodes": [0] }],
        "materials": [{ "alphaMode": "MASK", "doubleSided": true,
            "pbrMetallicRoughness": { "baseColorFactor": [0.5, 0.25, 1.0, 0.75] } }],
    });
    let scene = load(&doc.gltf(&rest)).unwrap();
    assert_eq!(
        scene.materials.len(),
        2,
        "one default material, appended once"
    );
    let m = &scene.materials[0];
    assert_eq!(m.name, "material 0");
    assert_eq!(m.alpha_mode, AlphaMode::Mask { cutoff: 0.5 });
    assert_eq!(m.base_color_factor, [0.5, 0.25, 1.0, 0.75]);
    assert!(m.double_sided && m.base_color_texture.is_none());
    let d = &scene.materials[1];
    assert_eq!(d.alpha_mode, AlphaMode::Opaque);
    assert_eq!(d.base_color_factor, [1.0; 4]);
    assert!(!d.double_sided);
    let used: Vec<u32> = scene.triangles.iter().map(|t| t.material).collect();
    assert_eq!(used, vec![0, 0, 1, 1, 1, 1]);
    // Untextured: UVs are zero.
    assert_eq!(scene.triangles[0].uvs, [Vec2::ZERO; 3]);
}

#[test]
fn texture_transform_is_applied_to_the_uvs() {
    let uvs_with = |transform: Value| -> Vec<Vec2> {
        let mut doc = Doc::default();
        let mut prim = doc.quad();
        prim["material"] = json!(0);
        let mut rest = with(
            one_mesh(json!([prim])),
            textured(&mut doc, &rgba_png(), "MASK"),
        );
        rest["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
            json!({ "KHR_texture_transform": transform });
        let scene = load(&doc.gltf(&rest)).unwrap();
        // Triangle 0 is corners (0,0) (1,0) (1,1); triangle 1 adds (0,1).
        let [a, b, c] = scene.triangles[0].uvs;
        vec![a, b, c, scene.triangles[1].uvs[2]]
    };
    let v = Vec2::new;
    // Offset and scale: uv' = offset + scale·uv.
    let got = uvs_with(json!({ "offset": [0.5, 0.25], "scale": [2, 3] }));
    let want = [v(0.5, 0.25), v(2.5, 0.25), v(2.5, 3.25), v(0.5, 3.25)];
    assert!(got.iter().zip(want).all(|(&g, w)| approx(g, w)), "{got:?}");
    // Rotation 0.3 rad alone: (u, v) → (cos·u + sin·v, −sin·u + cos·v).
    let (s, c) = (0.3f32.sin(), 0.3f32.cos());
    let got = uvs_with(json!({ "rotation": 0.3 }));
    let want = [v(0., 0.), v(c, -s), v(c + s, c - s), v(s, c)];
    assert!(got.iter().zip(want).all(|(&g, w)| approx(g, w)), "{got:?}");
    // All three, hand-computed: scale (2, 3), rotate π/2, offset (0.5, 0.25):
    // (u, v) → (3v + 0.5, −2u + 0.25).
    let got = uvs_with(json!({
        "offset": [0.5, 0.25], "rotation": std::f32::consts::FRAC_PI_2, "scale": [2, 3]
    }));
    let want = [v(0.5, 0.25), v(0.5, -1.75), v(3.5, -1.75), v(3.5, 0.25)];
    assert!(got.iter().zip(want).all(|(&g, w)| approx(g, w)), "{got:?}");
    // The extension spec's example: offset (0, 1), rotation π/2, scale 0.5 selects the
    // lower-left quadrant [0, 0.5] × [0.5, 1].
    let got = uvs_with(json!({
        "offset": [0, 1], "rotation": std::f32::consts::FRAC_PI_2, "scale": [0.5, 0.5]
    }));
    let want = [v(0., 1.), v(0., 0.5), v(0.5, 0.5), v(0.5, 1.)];
    assert!(got.iter().zip(want).all(|(&g, w)| approx(g, w)), "{got:?}");
}

#[test]
fn texture_transform_tex_coord_override_picks_the_set() {
    let mut doc = Doc::default();
    let p = doc.floats(&[0., 0., 0., 1., 0., 0., 0., 1., 0.], "VEC3");
    let uv0 = doc.floats(&[0., 0., 0., 0., 0., 0.], "VEC2");
    let uv1 = doc.floats(&[0.1, 0.2, 0.3, 0.4, 0.5, 0.6], "VEC2");
    let prim = json!({ "attributes": { "POSITION": p, "TEXCOORD_0": uv0, "TEXCOORD_1": uv1 },
                       "material": 0 });
    let mut rest = with(
        one_mesh(json!([prim])),
        textured(&mut doc, &rgba_png(), "MASK"),
    );
    rest["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
        json!({ "KHR_texture_transform": { "texCoord": 1, "offset": [1, 0] } });
    let scene = load(&doc.gltf(&rest)).unwrap();
    assert_eq!(scene.materials[0].base_color_texture.unwrap().tex_coord, 1);
    let uvs = scene.triangles[0].uvs;
    assert!(approx(uvs[0], Vec2::new(1.1, 0.2)) && approx(uvs[2], Vec2::new(1.5, 0.6)));
    // Without the extension, texCoord 1 on the textureInfo.
    rest["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] =
        json!({ "index": 0, "texCoord": 1 });
    let scene = load(&doc.gltf(&rest)).unwrap();
    assert!(approx(scene.triangles[0].uvs[1], Vec2::new(0.3, 0.4)));
}

#[test]
fn samplers_map_to_wrap_and_filter() {
    let mut doc = Doc::default();
    let mut prim = doc.quad();
    prim["material"] = json!(0);
    let base = with(
        one_mesh(json!([prim])),
        textured(&mut doc, &rgba_png(), "MASK"),
    );
    let sampler_of = |sampler: Option<Value>| -> Sampler {
        let mut rest = base.clone();
        if let Some(s) = sampler {
            rest["samplers"] = json!([s]);
            rest["textures"][0]["sampler"] = json!(0);
        }
        let scene = load(&doc.gltf(&rest)).unwrap();
        scene.materials[0].base_color_texture.unwrap().sampler
    };
    assert_eq!(
        sampler_of(None),
        Sampler {
            wrap_s: Wrap::Repeat,
            wrap_t: Wrap::Repeat,
            filter: Filter::Bilinear
        }
    );
    assert_eq!(
        sampler_of(Some(json!({ "magFilter": 9728, "minFilter": 9729,
                                "wrapS": 33648, "wrapT": 33071 }))),
        Sampler {
            wrap_s: Wrap::MirroredRepeat,
            wrap_t: Wrap::ClampToEdge,
            filter: Filter::Nearest
        }
    );
    assert_eq!(
        sampler_of(Some(json!({ "magFilter": 9729, "minFilter": 9728,
                                "wrapS": 33071, "wrapT": 10497 }))),
        Sampler {
            wrap_s: Wrap::ClampToEdge,
            wrap_t: Wrap::Repeat,
            filter: Filter::Bilinear
        }
    );
    assert_eq!(sampler_of(Some(json!({}))), Sampler::default());
}

#[test]
fn lights_are_placed_in_world_space() {
    let mut doc = Doc::default();
    let prim = doc.quad();
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let rest = json!({
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": { "KHR_lights_punctual": { "lights": [
            { "type": "directional", "color": [1, 0.9, 0.8], "intensity": 3 },
            { "type": "point", "intensity": 20, "range": 7.5 },
            { "type": "spot", "spot": { "innerConeAngle": 0.25, "outerConeAngle": 0.5 } },
        ] } },
        "meshes": [{ "primitives": [prim] }],
        "nodes": [
            // Rotated −90° about X: its −Z axis points down (−Y).
            { "rotation": [-h, 0, 0, h], "translation": [5, 5, 5],
              "extensions": { "KHR_lights_punctual": { "light": 0 } } },
            { "translation": [10, 0, 0], "children": [2] },
            { "translation": [1, 2, 3], "extensions": { "KHR_lights_punctual": { "light": 1 } } },
            { "translation": [0, 1, 0], "scale": [4, 4, 4],
              "extensions": { "KHR_lights_punctual": { "light": 2 } } },
            { "mesh": 0 },
        ],
        "scenes": [{ "nodes": [0, 1, 3, 4] }],
    });
    let scene = load(&doc.gltf(&rest)).unwrap();
    assert_eq!(scene.lights.len(), 3);
    let LightKind::Directional { direction } = scene.lights[0].kind else {
        panic!("{:?}", scene.lights[0]);
    };
    assert!((direction - Vec3::NEG_Y).length() < 1e-6, "{direction}");
    assert_eq!(scene.sun(), Some(direction));
    assert_eq!(scene.lights[0].color, Vec3::new(1.0, 0.9, 0.8));
    assert_eq!(scene.lights[0].intensity, 3.0);
    assert_eq!(
        scene.lights[1].kind,
        LightKind::Point {
            position: Vec3::new(11., 2., 3.)
        }
    );
    assert_eq!(scene.lights[1].intensity, 20.0);
    assert_eq!(scene.lights[1].color, Vec3::ONE);
    assert_eq!(
        scene.lights[2].kind,
        LightKind::Spot {
            position: Vec3::new(0., 1., 0.),
            direction: Vec3::NEG_Z,
            inner_cone_angle: 0.25,
            outer_cone_angle: 0.5,
        }
    );
    assert_eq!(scene.lights[0].range, None);
    assert_eq!(scene.lights[1].range, Some(7.5));
}

// ---------------------------------------------------------------------------------------------
// Nothing panics
// ---------------------------------------------------------------------------------------------

/// A small deterministic generator (xorshift64*).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Loads `bytes`, failing the test (with the case's label) if the loader panics.
fn must_not_panic(bytes: &[u8], case: &str) {
    let result = catch_unwind(AssertUnwindSafe(|| load(bytes).map(|_| ())));
    assert!(result.is_ok(), "the loader panicked on {case}");
}

/// A document that exercises most of the loader: texture with transform and sampler, two
/// instances, a light, and a strip.
fn rich_document(doc: &mut Doc) -> Value {
    let mut prim = doc.quad();
    prim["material"] = json!(0);
    let strip = json!({ "attributes": { "POSITION": 0 }, "mode": 5 });
    let mut rest = with(
        json!({
            "extensionsUsed": ["KHR_lights_punctual", "KHR_texture_transform"],
            "extensions": { "KHR_lights_punctual": { "lights": [{ "type": "point" }] } },
            "meshes": [{ "primitives": [prim, strip] }],
            "nodes": [
                { "mesh": 0, "children": [1], "rotation": [0, 0.6, 0, 0.8] },
                { "mesh": 0, "scale": [1, -2, 1],
                  "extensions": { "KHR_lights_punctual": { "light": 0 } } },
            ],
            "scenes": [{ "nodes": [0] }],
            "samplers": [{ "magFilter": 9728, "wrapS": 33648 }],
        }),
        textured(doc, &rgba_png(), "MASK"),
    );
    rest["textures"][0]["sampler"] = json!(0);
    rest["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
        json!({ "KHR_texture_transform": { "offset": [0.5, 0], "rotation": 1.0 } });
    rest
}

#[test]
fn truncated_glb_never_panics() {
    let mut doc = Doc::default();
    let rest = rich_document(&mut doc);
    let glb = doc.glb(&rest);
    assert!(load(&glb).is_ok());
    for len in (0..glb.len())
        .step_by(3)
        .chain([1, 4, 11, 12, 13, 19, 20, 21, glb.len() - 1])
    {
        must_not_panic(&glb[..len], &format!("the first {len} bytes of the .glb"));
        assert!(load(&glb[..len]).is_err(), "{len} bytes should not load");
    }
    // Random byte flips anywhere in the .glb (header, JSON, BIN, PNG).
    let mut rng = Rng(0x0005_EED0_F0DD);
    for case in 0..300 {
        let mut bytes = glb.clone();
        for _ in 0..1 + rng.below(4) {
            let at = rng.below(bytes.len());
            bytes[at] ^= 1 << rng.below(8);
        }
        must_not_panic(&bytes, &format!("glb flip case {case}"));
    }
}

#[test]
fn corrupted_gltf_json_never_panics() {
    let mut doc = Doc::default();
    let rest = rich_document(&mut doc);
    // Compact JSON (no base64 in the way of the structure): buffers as a data URI still.
    let text = serde_json::to_vec(&doc.json(&rest, false)).unwrap();
    assert!(load(&text).is_ok());
    let mut rng = Rng(0xC0FF_EE12_3456);
    // Bytes that keep JSON parseable more often than random bytes do.
    let interesting = b"0123456789-.eE,:[]{}\" ";
    for case in 0..1500 {
        let mut bytes = text.clone();
        for _ in 0..1 + rng.below(3) {
            let at = rng.below(bytes.len());
            bytes[at] = match rng.below(3) {
                0 => bytes[at] ^ (1 << rng.below(8)),
                1 => interesting[rng.below(interesting.len())],
                _ => b'0' + rng.below(10) as u8,
            };
        }
        must_not_panic(&bytes, &format!("json flip case {case}"));
    }
    // Numbers replaced by extreme values, one at a time.
    let source = String::from_utf8(text).unwrap();
    let numbers: Vec<usize> = source
        .char_indices()
        .filter(|&(i, c)| {
            c.is_ascii_digit()
                && !source[..i]
                    .ends_with(|p: char| p.is_ascii_alphanumeric() || p == '+' || p == '/')
        })
        .map(|(i, _)| i)
        .collect();
    for (case, &at) in numbers.iter().enumerate() {
        for replacement in ["4294967295", "-1", "1e39", "99999999999", "0"] {
            let mut s = source.clone();
            let end = at
                + s[at..]
                    .find(|c: char| !c.is_ascii_digit() && c != '.')
                    .unwrap_or(0);
            s.replace_range(at..end, replacement);
            must_not_panic(s.as_bytes(), &format!("number case {case} = {replacement}"));
        }
    }
}

// Effects

/// `scene::Effects` from a document that has them all: a MASK, a BLEND and a transmissive
/// material with a volume, an emissive double-sided one, one material no triangle uses (a BLEND:
/// it must not count), and a point and a spot light.
#[test]
fn effects_list_what_the_scene_calls_for_and_count_only_used_materials() {
    use ommscope::scene::effects::Effects;
    let mut doc = Doc::default();
    let mut prims = Vec::new();
    for m in 0..4 {
        let mut p = doc.quad();
        p["material"] = json!(m);
        prims.push(p);
    }
    let rest = json!({
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_transmission",
                           "KHR_materials_volume", "KHR_materials_emissive_strength"],
        "extensions": { "KHR_lights_punctual": { "lights": [
            { "type": "point", "intensity": 20, "range": 7.5 },
            { "type": "spot", "spot": { "innerConeAngle": 0.25, "outerConeAngle": 0.5 } },
        ] } },
        "materials": [
            { "name": "leaf", "alphaMode": "MASK" },
            { "name": "glass", "alphaMode": "BLEND",
              "pbrMetallicRoughness": { "baseColorFactor": [1, 1, 1, 0.5] } },
            { "name": "pane", "extensions": {
                "KHR_materials_transmission": { "transmissionFactor": 0.9 },
                "KHR_materials_volume": { "thicknessFactor": 0.02, "attenuationDistance": 0.5,
                                          "attenuationColor": [0.9, 0.5, 0.2] } } },
            { "name": "lamp", "doubleSided": true, "emissiveFactor": [1, 0.5, 0],
              "extensions": { "KHR_materials_emissive_strength": { "emissiveStrength": 4 } } },
            { "name": "unused", "alphaMode": "BLEND" },
        ],
        "meshes": [{ "primitives": prims }],
        "nodes": [
            { "mesh": 0 },
            { "extensions": { "KHR_lights_punctual": { "light": 0 } } },
            { "extensions": { "KHR_lights_punctual": { "light": 1 } } },
        ],
        "scenes": [{ "nodes": [0, 1, 2] }],
    });
    let scene = load(&doc.gltf(&rest)).unwrap();
    let pane = &scene.materials[2];
    assert!(pane.transmits());
    assert_eq!(pane.transmission, 0.9);
    let volume = pane.volume.expect("the pane's volume");
    assert_eq!(
        (
            volume.thickness,
            volume.attenuation_distance,
            volume.attenuation_color
        ),
        (0.02, 0.5, [0.9, 0.5, 0.2])
    );
    assert_eq!(scene.materials[3].emissive, [4.0, 2.0, 0.0]);
    assert!(!scene.materials[0].transmits() && scene.materials[0].volume.is_none());
    let effects = Effects::of(&scene);
    assert_eq!(effects.alpha_test, [0]);
    assert_eq!(
        effects.blend,
        [1],
        "the unused BLEND material does not count"
    );
    assert_eq!(effects.transmission, [2]);
    assert_eq!(effects.volume, [2]);
    assert_eq!(effects.emissive, [3]);
    assert_eq!(effects.double_sided, [3]);
    let c = effects.counts();
    assert_eq!(
        (c.lights, c.light_kinds.point, c.light_kinds.spot),
        (2, 1, 1)
    );
    assert_eq!((c.default_sun, c.shadows), (0, 1));
    let lines = effects.lines(&scene).join("\n");
    for needle in [
        "blend (BLEND): 1 (glass)",
        "transmission: 1 (pane)",
        "1 point, 1 spot",
    ] {
        assert!(lines.contains(needle), "{needle} in\n{lines}");
    }
    // Without lights: the default sun, said so.
    let mut doc = Doc::default();
    let quad = doc.quad();
    let plain = load(&doc.gltf(&one_mesh(json!([quad])))).unwrap();
    let e = Effects::of(&plain).counts();
    assert_eq!(
        (e.lights, e.default_sun, e.blend, e.transmission),
        (0, 1, 0, 0)
    );
}
