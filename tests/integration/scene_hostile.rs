//! Hostile scenes (issue 14, items 2, 3 and 7): instancing bombs, devices, FIFOs and files
//! outside the scene's folder, and the messages. Each case is checked through the library and,
//! where the issue found it through the binary, through `ommscope` under the capped runner
//! (3 GiB address space, a deadline, no stdin).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use ommscope::scene::Scene;
use ommscope::scene::load::{
    FileError, LoadLimits, MAX_COORDINATE, SceneError, load_path, load_path_with, load_slice,
    load_slice_with,
};
use serde_json::{Value, json};

use super::capped::run_capped;
use super::scene_load::{Doc, one_mesh};

/// The deadline of a capped run: generous for a debug build on a loaded machine; every case
/// here ends in well under a second when it works.
const DEADLINE: Duration = Duration::from_secs(30);

// Documents are built with scene_load's `Doc` and `one_mesh`.

/// A one-quad document whose MASK material is textured by an image with this `uri`.
fn textured_by_uri(uri: &str) -> Vec<u8> {
    let mut doc = Doc::default();
    let mut prim = doc.quad();
    prim["material"] = json!(0);
    let mut rest = one_mesh(json!([prim]));
    rest["materials"] = json!([{ "name": "Leaf", "alphaMode": "MASK",
        "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } } }]);
    rest["textures"] = json!([{ "source": 0 }]);
    rest["images"] = json!([{ "uri": uri, "name": "LeafAlpha" }]);
    doc.gltf(&rest)
}

/// A 2×2 RGBA PNG.
fn png() -> Vec<u8> {
    let image = image::RgbaImage::from_raw(2, 2, vec![255; 16]).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    image.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// A fresh folder under the system's temporary folder, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!(
            "ommscope-scene-hostile-{}-{tag}-{n}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    fn write(&self, name: &str, bytes: &[u8]) -> PathBuf {
        let path = self.path(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    /// A FIFO named `name` in the folder.
    fn fifo(&self, name: &str) -> PathBuf {
        use std::os::unix::ffi::OsStrExt;
        let path = self.path(name);
        let c = std::ffi::CString::new(path.as_os_str().as_bytes()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn text(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn allow_outside() -> LoadLimits {
    LoadLimits {
        allow_outside_files: true,
        ..LoadLimits::DEFAULT
    }
}

// ---------------------------------------------------------------------------------------------
// Item 2: scene size after instancing
// ---------------------------------------------------------------------------------------------

/// The bomb: one mesh `Bomb` of 65 536 triangles (a quad's 4 vertices, indexed
/// 196 608 times), drawn by `nodes` nodes. About 0.9 MB as `.gltf` for 10⁴ nodes.
fn instancing_bomb(nodes: usize) -> Vec<u8> {
    let mut doc = Doc::default();
    let p = doc.floats(&[0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0.], "VEC3");
    let indices: Vec<u32> = (0..65_536).flat_map(|_| [0, 1, 2]).collect();
    let i = doc.indices(&indices, 5123);
    let rest = json!({
        "meshes": [{ "name": "Bomb", "primitives": [{ "attributes": { "POSITION": p }, "indices": i }] }],
        "nodes": (0..nodes).map(|n| json!({ "mesh": 0, "translation": [n as f32, 0, 0] })).collect::<Vec<_>>(),
        "scenes": [{ "nodes": (0..nodes).collect::<Vec<_>>() }],
    });
    doc.gltf(&rest)
}

#[test]
fn instancing_bomb_is_refused_before_allocating() {
    let bytes = instancing_bomb(10_000);
    let err = load_slice(&bytes, None, "bomb").unwrap_err();
    match &err {
        SceneError::TooManyTriangles {
            node,
            mesh,
            per_mesh,
            instance,
            total,
            limit,
            ..
        } => {
            // 2^24 / 65 536 = 256 instances fit; instance 256 (node 256) passes.
            assert_eq!(node, "node 256");
            assert_eq!(mesh, "mesh 0 \"Bomb\"");
            assert_eq!(*per_mesh, 65_536);
            assert_eq!(*instance, 256);
            assert_eq!(*total, 655_360_000);
            assert_eq!(*limit, LoadLimits::DEFAULT.max_triangles);
        }
        other => panic!("{other}"),
    }
    let message = err.to_string();
    let bytes = (655_360_000 * LoadLimits::TRIANGLE_BYTES).to_string();
    for needle in [
        "node 256",
        "mesh 0 \"Bomb\"",
        "655360000",
        &bytes,
        "--max-triangles",
    ] {
        assert!(message.contains(needle), "{needle:?} missing: {message}");
    }
}

#[test]
fn the_triangle_limit_counts_every_instance_and_can_be_raised() {
    let mut doc = Doc::default();
    let prim = doc.quad();
    let rest = json!({
        "meshes": [{ "name": "Thing", "primitives": [prim] }],
        "nodes": (0..10).map(|_| json!({ "mesh": 0 })).collect::<Vec<_>>(),
        "scenes": [{ "nodes": (0..10).collect::<Vec<_>>() }],
    });
    let bytes = doc.gltf(&rest);
    let limits = |max_triangles| LoadLimits {
        max_triangles,
        ..LoadLimits::DEFAULT
    };
    // Ten instances of two triangles: 20. A limit of 19 is passed by the tenth (node 9).
    let err = load_slice_with(&bytes, None, "ten", &limits(19)).unwrap_err();
    assert!(
        matches!(
            &err,
            SceneError::TooManyTriangles { node, instance: 9, total: 20, limit: 19, .. }
                if node == "node 9"
        ),
        "{err}"
    );
    let scene = load_slice_with(&bytes, None, "ten", &limits(20)).unwrap();
    assert_eq!(scene.triangles.len(), 20);
}

#[test]
fn stats_on_the_instancing_bomb_is_a_clear_error_under_the_cap() {
    let dir = TempDir::new("bomb");
    let path = dir.write("bomb.gltf", &instancing_bomb(10_000));
    let run = run_capped(&["stats", text(&path)], DEADLINE);
    run.assert_error(&[
        "node 256",
        "mesh 0 \"Bomb\"",
        "655360000",
        "--max-triangles",
    ]);
    assert!(!run.stderr.contains("memory allocation"), "{}", run.stderr);
    // The flag sets the limit: two instances (131 072 triangles) load at exactly that limit
    // and fail one below it, at the second instance.
    let small = dir.write("small.gltf", &instancing_bomb(2));
    run_capped(
        &["stats", text(&small), "--max-triangles", "131072"],
        DEADLINE,
    )
    .assert_success();
    run_capped(
        &["stats", text(&small), "--max-triangles", "131071"],
        DEADLINE,
    )
    .assert_error(&["node 1", "131072 triangles", "past the limit of 131071"]);
}

// ---------------------------------------------------------------------------------------------
// Item 3: bounded reads
// ---------------------------------------------------------------------------------------------

#[test]
fn a_device_image_is_refused_by_its_kind() {
    let dir = TempDir::new("dev-zero");
    let path = dir.write("zero.gltf", &textured_by_uri("file:///dev/zero"));
    // Outside the folder first.
    let err = load_path(&path).unwrap_err();
    assert!(matches!(err, SceneError::OutsideFolder { .. }), "{err}");
    // Allowed outside: refused as a device, not read.
    let err = load_path_with(&path, &allow_outside()).unwrap_err();
    match &err {
        SceneError::MissingImage {
            image: 0,
            error: FileError::NotRegular(kind),
            ..
        } => assert_eq!(*kind, "a character device"),
        other => panic!("{other}"),
    }
    // The same through an absolute path, and through a symlink inside the folder.
    let absolute = dir.write("abs.gltf", &textured_by_uri("/dev/zero"));
    assert!(matches!(
        load_path_with(&absolute, &allow_outside()),
        Err(SceneError::MissingImage {
            error: FileError::NotRegular("a character device"),
            ..
        })
    ));
    std::os::unix::fs::symlink("/dev/zero", dir.path("link.png")).unwrap();
    let linked = dir.write("link.gltf", &textured_by_uri("link.png"));
    assert!(matches!(
        load_path(&linked),
        Err(SceneError::OutsideFolder { .. })
    ));
    assert!(matches!(
        load_path_with(&linked, &allow_outside()),
        Err(SceneError::MissingImage {
            error: FileError::NotRegular("a character device"),
            ..
        })
    ));
}

#[test]
fn stats_with_a_dev_zero_image_is_a_clear_error_under_the_cap() {
    let dir = TempDir::new("dev-zero-cli");
    let path = dir.write("zero.gltf", &textured_by_uri("file:///dev/zero"));
    run_capped(&["stats", text(&path)], DEADLINE).assert_error(&[
        "/dev/zero",
        "outside the scene's folder",
        "--allow-outside-files",
    ]);
    run_capped(&["stats", text(&path), "--allow-outside-files"], DEADLINE).assert_error(&[
        "image 0 (LeafAlpha)",
        "/dev/zero",
        "a character device",
    ]);
}

#[test]
fn a_fifo_image_is_refused_without_blocking() {
    let dir = TempDir::new("fifo");
    dir.fifo("leaf.png");
    let path = dir.write("fifo.gltf", &textured_by_uri("leaf.png"));
    let err = load_path(&path).unwrap_err();
    assert!(
        matches!(
            err,
            SceneError::MissingImage {
                error: FileError::NotRegular("a FIFO (named pipe)"),
                ..
            }
        ),
        "{err}"
    );
    run_capped(&["stats", text(&path)], DEADLINE).assert_error(&[
        "image 0 (LeafAlpha)",
        "leaf.png",
        "a FIFO (named pipe)",
    ]);
}

#[test]
fn a_fifo_buffer_and_a_fifo_scene_are_refused_without_blocking() {
    let dir = TempDir::new("fifo-buffer");
    dir.fifo("data.bin");
    let mut doc = Doc::default();
    let prim = doc.quad();
    let mut json: Value = serde_json::from_slice(&doc.gltf(&one_mesh(json!([prim])))).unwrap();
    json["buffers"][0]["uri"] = json!("data.bin");
    let path = dir.write("b.gltf", &serde_json::to_vec(&json).unwrap());
    let err = load_path(&path).unwrap_err();
    assert!(
        matches!(
            err,
            SceneError::MissingBuffer {
                error: FileError::NotRegular("a FIFO (named pipe)"),
                ..
            }
        ),
        "{err}"
    );
    let scene = dir.fifo("scene.gltf");
    assert!(matches!(
        load_path(&scene),
        Err(SceneError::Io {
            error: FileError::NotRegular("a FIFO (named pipe)"),
            ..
        })
    ));
    run_capped(&["stats", text(&scene)], DEADLINE).assert_error(&["scene.gltf", "a FIFO"]);
    run_capped(&["stats", "/dev/zero"], DEADLINE)
        .assert_error(&["/dev/zero", "a character device"]);
}

#[test]
fn an_image_past_the_size_limit_is_refused_unread() {
    let dir = TempDir::new("big-image");
    // A sparse file one byte past the default limit: refused by its size, never read.
    let big = std::fs::File::create(dir.path("big.png")).unwrap();
    big.set_len(LoadLimits::DEFAULT.max_image_bytes + 1)
        .unwrap();
    let path = dir.write("big.gltf", &textured_by_uri("big.png"));
    let err = load_path(&path).unwrap_err();
    assert!(
        matches!(
            err,
            SceneError::MissingImage {
                error: FileError::TooLarge { size: Some(size), limit },
                ..
            } if size == limit + 1 && limit == LoadLimits::DEFAULT.max_image_bytes
        ),
        "{err}"
    );
    // A real PNG under a smaller limit.
    let png = png();
    dir.write("leaf.png", &png);
    let small = dir.write("small.gltf", &textured_by_uri("leaf.png"));
    let limits = |max_image_bytes| LoadLimits {
        max_image_bytes,
        ..LoadLimits::DEFAULT
    };
    assert!(load_path_with(&small, &limits(png.len() as u64)).is_ok());
    assert!(matches!(
        load_path_with(&small, &limits(png.len() as u64 - 1)),
        Err(SceneError::MissingImage {
            error: FileError::TooLarge { .. },
            ..
        })
    ));
}

#[test]
fn files_outside_the_scene_folder_need_the_flag() {
    let outside = TempDir::new("outside");
    let leaf = outside.write("leaf.png", &png());
    let dir = TempDir::new("inside");
    let sub = dir.path("sub");
    std::fs::create_dir_all(&sub).unwrap();
    let escape = format!(
        "../../{}/leaf.png",
        outside.0.file_name().unwrap().to_str().unwrap()
    );
    std::os::unix::fs::symlink(&leaf, dir.path("sub/linked.png")).unwrap();
    for uri in [
        text(&leaf).to_owned(),
        format!("file://{}", text(&leaf)),
        escape,
        "linked.png".to_owned(),
    ] {
        let path = dir.write("sub/scene.gltf", &textured_by_uri(&uri));
        let err = load_path(&path).unwrap_err();
        match &err {
            SceneError::OutsideFolder { what, path, .. } => {
                assert_eq!(what, &format!("image 0 (LeafAlpha), uri {uri:?}"));
                assert_eq!(path, &leaf.canonicalize().unwrap(), "{uri}");
            }
            other => panic!("{uri}: {other}"),
        }
        assert!(err.to_string().contains("--allow-outside-files"), "{err}");
        let scene =
            load_path_with(&path, &allow_outside()).unwrap_or_else(|e| panic!("{uri}: {e}"));
        assert_eq!(scene.textures.len(), 1, "{uri}");
    }
    // Inside the folder, a `..` that stays inside is fine.
    std::fs::write(dir.path("leaf.png"), png()).unwrap();
    let path = dir.write("sub/up.gltf", &textured_by_uri("../leaf.png"));
    // The scene's folder is `sub`; `../leaf.png` leaves it.
    assert!(matches!(
        load_path(&path),
        Err(SceneError::OutsideFolder { .. })
    ));
    let path = dir.write("sub/stay.gltf", &textured_by_uri("./x/../linked.png"));
    std::fs::create_dir_all(dir.path("sub/x")).unwrap();
    std::fs::remove_file(dir.path("sub/linked.png")).unwrap();
    std::fs::write(dir.path("sub/linked.png"), png()).unwrap();
    assert!(load_path(&path).is_ok());
    // From memory there is no folder: only embedded data, unless allowed.
    let bytes = textured_by_uri(&format!("file://{}", text(&leaf)));
    assert!(matches!(
        load_slice(&bytes, None, "memory"),
        Err(SceneError::OutsideFolder { .. })
    ));
    assert!(load_slice_with(&bytes, None, "memory", &allow_outside()).is_ok());
}

#[test]
fn stats_refuses_an_absolute_path_outside_the_folder() {
    let outside = TempDir::new("outside-cli");
    let leaf = outside.write("leaf.png", &png());
    let dir = TempDir::new("inside-cli");
    let path = dir.write("scene.gltf", &textured_by_uri(text(&leaf)));
    run_capped(&["stats", text(&path)], DEADLINE).assert_error(&[
        "image 0 (LeafAlpha)",
        "outside the scene's folder",
        "--allow-outside-files",
    ]);
    run_capped(&["stats", text(&path), "--allow-outside-files"], DEADLINE).assert_success();
}

#[test]
fn tree_lookup_refuses_devices_fifos_and_huge_files() {
    let args = |file: &str| ["tree", "lookup", "--level", "1", file].map(str::to_owned);
    let run = |file: &str| {
        let a = args(file);
        run_capped(&a.iter().map(String::as_str).collect::<Vec<_>>(), DEADLINE)
    };
    run("/dev/zero").assert_error(&["/dev/zero", "a character device", "not a regular file"]);
    let dir = TempDir::new("tree");
    let fifo = dir.fifo("states");
    run(text(&fifo)).assert_error(&["states", "a FIFO (named pipe)"]);
    let big = std::fs::File::create(dir.path("big")).unwrap();
    big.set_len((64 << 20) + 1).unwrap();
    run(text(&dir.path("big"))).assert_error(&["big", "more than the limit of 67108864 bytes"]);
    // A good file still works.
    let good = dir.write("good", b"0123\n");
    run(text(&good)).assert_success();
}

// ---------------------------------------------------------------------------------------------
// Item 7: messages
// ---------------------------------------------------------------------------------------------

#[test]
fn the_path_and_the_cause_are_printed_once() {
    let missing = "/nonexistent/ommscope/hostile.gltf";
    let run = run_capped(&["stats", missing], DEADLINE);
    run.assert_error(&[missing, "No such file or directory"]);
    assert_eq!(run.stderr.matches(missing).count(), 1, "{}", run.stderr);
    assert_eq!(
        run.stderr.matches("No such file or directory").count(),
        1,
        "{}",
        run.stderr
    );
    // A missing buffer: the scene, the buffer's path and the cause once each.
    let dir = TempDir::new("messages");
    let mut doc = Doc::default();
    let prim = doc.quad();
    let mut json: Value = serde_json::from_slice(&doc.gltf(&one_mesh(json!([prim])))).unwrap();
    json["buffers"][0]["uri"] = json!("gone.bin");
    let path = dir.write("NoBin.gltf", &serde_json::to_vec(&json).unwrap());
    let run = run_capped(&["stats", text(&path)], DEADLINE);
    run.assert_error(&["NoBin.gltf", "gone.bin", "No such file or directory"]);
    assert_eq!(
        run.stderr.matches("NoBin.gltf").count(),
        1,
        "{}",
        run.stderr
    );
    assert_eq!(
        run.stderr.matches("No such file or directory").count(),
        1,
        "{}",
        run.stderr
    );
    // Library errors are leaves: their message carries the cause, and no source repeats it.
    let err = load_path(Path::new(missing)).unwrap_err();
    assert!(std::error::Error::source(&err).is_none());
    assert!(
        err.to_string().contains("No such file or directory"),
        "{err}"
    );
    // Bad JSON: the parser's message once.
    let run = run_capped(
        &["stats", text(&dir.write("bad.gltf", b"{ nope"))],
        DEADLINE,
    );
    run.assert_error(&["bad.gltf", "not glTF JSON", "key must be a string"]);
    assert_eq!(
        run.stderr.matches("key must be a string").count(),
        1,
        "{}",
        run.stderr
    );
}

#[test]
fn the_storage_limit_message_is_grammatical() {
    let err = ommscope::gpu::GpuError::TooLarge {
        what: "image".to_owned(),
        bytes: 10,
        limit: 5,
    };
    assert_eq!(
        err.to_string(),
        "the image buffer takes 10 bytes, past the device's storage binding limit of 5 bytes"
    );
}

#[test]
fn an_omm_container_given_as_a_scene_is_named() {
    let dir = TempDir::new("omm");
    let bytes = ommscope::micromap::container::encode(&Default::default());
    let path = dir.write("X.omm", &bytes);
    let err = load_path(&path).unwrap_err();
    assert!(matches!(err, SceneError::NotAScene { .. }), "{err}");
    let run = run_capped(&["stats", text(&path)], DEADLINE);
    run.assert_error(&[
        "X.omm is an ommscope micromap container",
        "not a glTF scene",
    ]);
    assert!(!run.stderr.contains("not glTF JSON"), "{}", run.stderr);
    // A PNG given as a scene is named too.
    let png_path = dir.write("leaf.png", &png());
    assert!(
        load_path(&png_path)
            .unwrap_err()
            .to_string()
            .contains("is a PNG image, not a glTF scene")
    );
}

/// A document whose nodes 0 → 1 → 2 → 0 form a cycle (each → a child), the first drawing a
/// quad; `scenes` as given (or none).
fn cycle(scenes: Option<Value>) -> Vec<u8> {
    let mut doc = Doc::default();
    let prim = doc.quad();
    let mut rest = json!({
        "meshes": [{ "primitives": [prim] }],
        "nodes": [
            { "mesh": 0, "children": [1], "name": "A" },
            { "children": [2] },
            { "children": [0], "name": "C" },
            { "mesh": 0 },
        ],
    });
    if let Some(scenes) = scenes {
        rest["scenes"] = scenes;
    }
    doc.gltf(&rest)
}

#[test]
fn a_node_cycle_is_an_error_naming_its_nodes() {
    let cases = [
        ("no scenes", None),
        ("a scene reaching it", Some(json!([{ "nodes": [0] }]))),
        ("a scene not reaching it", Some(json!([{ "nodes": [3] }]))),
    ];
    for (case, scenes) in cases {
        let err = load_slice(&cycle(scenes), None, "cycle").unwrap_err();
        match &err {
            SceneError::BadNode { node, reason, .. } => {
                assert_eq!(node, "node 0 \"A\"", "{case}");
                assert!(
                    reason.contains("node 0 \"A\" → node 1 → node 2 \"C\" → node 0 \"A\""),
                    "{case}: {reason}"
                );
            }
            other => panic!("{case}: {other}"),
        }
    }
    // Two parents.
    let mut doc = Doc::default();
    let prim = doc.quad();
    let rest = json!({
        "meshes": [{ "primitives": [prim] }],
        "nodes": [{ "children": [2] }, { "children": [2] }, { "mesh": 0 }],
    });
    let err = load_slice(&doc.gltf(&rest), None, "two").unwrap_err();
    assert!(
        err.to_string()
            .contains("node 2: it is a child of both node 0 and node 1"),
        "{err}"
    );
    // Through the binary: no 0-triangle success.
    let dir = TempDir::new("cycle");
    let path = dir.write("cycle.gltf", &cycle(None));
    run_capped(&["stats", text(&path)], DEADLINE).assert_error(&[
        "cycle.gltf",
        "node 0 \"A\" → node 1 → node 2 \"C\" → node 0 \"A\"",
    ]);
}

#[test]
fn huge_positions_are_refused_at_load_naming_the_accessor() {
    let mut doc = Doc::default();
    let prim = doc.quad_at(&[0., 0., 0., 1e30, 0., 0., 1., 1., 0., 0., 1., 0.]);
    let bytes = doc.gltf(&one_mesh(json!([prim])));
    let err = load_slice(&bytes, None, "far").unwrap_err();
    match &err {
        SceneError::PositionOutOfRange {
            mesh,
            primitive: 0,
            accessor: 0,
            vertex: 1,
            attribute,
            value,
            ..
        } => {
            assert_eq!(mesh, "mesh 0 \"Thing\"");
            assert_eq!(attribute, "POSITION");
            assert_eq!(*value, [1e30, 0.0, 0.0]);
            assert!(err.to_string().contains("1e12"), "{err}");
        }
        other => panic!("{other}"),
    }
    // At the bound it loads; a node transform that carries it past is refused with the node.
    let mut doc = Doc::default();
    let b = MAX_COORDINATE;
    let prim = doc.quad_at(&[0., 0., 0., b, 0., 0., b, b, 0., 0., b, 0.]);
    let mut rest = one_mesh(json!([prim]));
    assert!(load_slice(&doc.gltf(&rest), None, "edge").is_ok());
    rest["nodes"][0]["translation"] = json!([b, 0, 0]);
    let err = load_slice(&doc.gltf(&rest), None, "moved").unwrap_err();
    assert!(
        matches!(&err, SceneError::PositionOutOfRange { attribute, .. }
            if attribute == "world-space POSITION (node 0)"),
        "{err}"
    );
    // Through the binary: the error names the accessor, and not a camera.
    let dir = TempDir::new("far");
    let path = dir.write("far.gltf", &bytes);
    let run = run_capped(&["stats", text(&path)], DEADLINE);
    run.assert_error(&["far.gltf", "mesh 0 \"Thing\"", "accessor 0", "1e30"]);
    assert!(!run.stderr.contains("camera"), "{}", run.stderr);
    let run = run_capped(
        &[
            "render",
            text(&path),
            "--cpu",
            "--size",
            "8x8",
            "--out",
            text(&dir.path("o.png")),
        ],
        DEADLINE,
    );
    run.assert_error(&["accessor 0", "1e30"]);
    assert!(!run.stderr.contains("camera"), "{}", run.stderr);
}

/// The scene a test loads when all is well, to show the helpers build valid documents.
#[test]
fn the_test_documents_load() {
    let mut doc = Doc::default();
    let prim = doc.quad();
    let scene: Scene = load_slice(&doc.gltf(&one_mesh(json!([prim]))), None, "ok").unwrap();
    assert_eq!(scene.triangles.len(), 2);
}

/// A mirrored-repeat 6000² alpha texture: loading it takes well under 1 GiB. Its square grid
/// has 12 000² squares (two periods per axis). As prefix tables (9 bytes a square) that was
/// 1.3 GB, which could not be had under a 1.5 GiB address-space cap, and the bake ended in
/// the grid error. The tiled grid needs about 25 bytes per 64 squares (56 MB), so the same bake
/// now succeeds under the same cap.
#[test]
fn a_mirrored_6000_squared_texture_bakes_exactly_under_a_1_5_gib_cap() {
    let dir = TempDir::new("grid-too-large");
    let side = 6000u32;
    let texels: Vec<u8> = (0..side * side)
        .flat_map(|i| {
            let (x, y) = (i % side, i / side);
            [200, if (x / 64 + y / 64) % 2 == 0 { 255 } else { 0 }]
        })
        .collect();
    let image = image::GrayAlphaImage::from_raw(side, side, texels).unwrap();
    image.save(dir.path("big.png")).unwrap();
    let mut doc: Value = serde_json::from_slice(&textured_by_uri("big.png")).unwrap();
    doc["samplers"] = json!([{ "wrapS": 33648, "wrapT": 33648 }]);
    doc["textures"] = json!([{ "source": 0, "sampler": 0 }]);
    let path = dir.write("big.gltf", &serde_json::to_vec(&doc).unwrap());
    let cap = 3u64 << 29; // 1.5 GiB
    let run = super::capped::run_capped_with(
        &["stats", text(&path), "--level", "2"],
        DEADLINE,
        None,
        move || {
            let lim = libc::rlimit {
                rlim_cur: cap as libc::rlim_t,
                rlim_max: cap as libc::rlim_t,
            };
            // SAFETY: plain setrlimit in the child before exec.
            if unsafe { libc::setrlimit(libc::RLIMIT_AS, &lim) } != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        },
    );
    run.assert_success();
    assert!(
        !run.stderr.contains("cannot be prepared for an exact bake"),
        "{}",
        run.stderr
    );
}

/// An image's width × height is checked on its header before it is decoded: past
/// `max_image_texels` the load is an error that names the image, its size and the flag; at the
/// limit it loads.
#[test]
fn an_image_past_the_texel_limit_is_refused_on_its_header() {
    let dir = TempDir::new("texel-limit");
    dir.write("leaf.png", &png()); // 2 × 2 = 4 texels
    let path = dir.write("leaf.gltf", &textured_by_uri("leaf.png"));
    let limits = |max_image_texels| LoadLimits {
        max_image_texels,
        ..LoadLimits::DEFAULT
    };
    let err = load_path_with(&path, &limits(3)).unwrap_err().to_string();
    for needle in [
        "LeafAlpha",
        "2×2 = 4 texels",
        "limit of 3",
        "--max-image-texels",
    ] {
        assert!(err.contains(needle), "{needle:?} not in {err}");
    }
    assert!(load_path_with(&path, &limits(4)).is_ok());
}
