//! Issue 14's outputs and arguments, through the binary (under the 3 GiB cap of `capped`):
//! a failed write never destroys the previous file (a full disk is simulated with
//! RLIMIT_FSIZE and SIGXFSZ ignored, so a write past the limit fails with EFBIG), an output
//! format the command cannot write is refused before any work, a command never writes over its
//! input scene, and count and size arguments are refused outside the ranges `--help` states.

use std::path::{Path, PathBuf};
use std::time::Duration;

use super::capped::{Capped, run_capped, run_capped_in, run_capped_with};

/// Generous: every case here takes well under a second in a debug build.
const DEADLINE: Duration = Duration::from_secs(60);

/// "Before any work" for a refused argument: measured in tens of milliseconds; asserted loosely.
const UP_FRONT: Duration = Duration::from_secs(5);

fn folder(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ommscope-cli-outputs-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn builtin_glb() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/builtin.glb")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The file names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Runs `ommscope args…` in `dir` under the cap and a file-size limit of `max_bytes` (a full
/// disk past that many bytes of any one file), SIGXFSZ ignored so the write fails with EFBIG
/// instead of killing the process.
fn run_with_full_disk(args: &[&str], dir: &Path, max_bytes: u64) -> Capped {
    run_capped_with(args, DEADLINE, Some(dir), move || {
        let lim = libc::rlimit {
            rlim_cur: max_bytes as libc::rlim_t,
            rlim_max: max_bytes as libc::rlim_t,
        };
        // SAFETY: setrlimit and signal are async-signal-safe; SIG_IGN is a valid handler.
        unsafe {
            if libc::setrlimit(libc::RLIMIT_FSIZE, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
        }
        Ok(())
    })
}

/// Asserts a full-disk run failed cleanly, naming `file` and the cause, with every file of
/// `before` (name, bytes) byte-identical and no other file (no temporary) left in `dir`.
#[track_caller]
fn assert_full_disk_kept(run: &Capped, dir: &Path, file: &str, before: &[(String, Vec<u8>)]) {
    run.assert_error(&[file, "File too large"]);
    assert_eq!(
        run.stderr.matches("File too large").count(),
        1,
        "the cause is printed once: {}",
        run.stderr
    );
    for (name, bytes) in before {
        let now = std::fs::read(dir.join(name)).unwrap();
        assert!(
            &now == bytes,
            "{name} changed after a failed write: {} bytes, was {}",
            now.len(),
            bytes.len()
        );
    }
    let expected: Vec<String> = before.iter().map(|(n, _)| n.clone()).collect();
    let mut expected = expected;
    expected.sort();
    assert_eq!(names(dir), expected, "files left in the folder");
}

fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    names(dir)
        .into_iter()
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).unwrap();
            (n, bytes)
        })
        .collect()
}

#[test]
fn render_jpg_over_an_existing_file_writes_a_whole_jpeg() {
    let d = folder("render-jpg");
    let out = d.join("x.jpg");
    std::fs::write(&out, b"an earlier picture").unwrap();
    let run = run_capped(
        &[
            "render",
            "builtin",
            "--cpu",
            "--size",
            "32x24",
            "--out",
            s(&out),
        ],
        DEADLINE,
    );
    run.assert_success();
    let bytes = std::fs::read(&out).unwrap();
    assert!(!bytes.is_empty(), "x.jpg truncated");
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
        .expect("x.jpg is a JPEG");
    assert_eq!((img.width(), img.height()), (32, 24));
    assert_eq!(names(&d), ["x.jpg"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_output_format_the_command_cannot_write_is_refused_before_any_work() {
    let d = folder("extensions");
    let existing = d.join("old.bmp");
    std::fs::write(&existing, b"an old bitmap").unwrap();
    let scene = s(&builtin_glb()).to_owned();
    let cases: [(Vec<String>, &str, &str); 5] = [
        (
            vec![
                "render".into(),
                scene.clone(),
                "--cpu".into(),
                "--out".into(),
            ],
            "old.bmp",
            ".png, .jpg or .jpeg",
        ),
        (
            vec![
                "render".into(),
                scene.clone(),
                "--cpu".into(),
                "--out".into(),
            ],
            "new.tiff",
            ".png, .jpg or .jpeg",
        ),
        (
            vec![
                "bake".into(),
                scene.clone(),
                "--level".into(),
                "12".into(),
                "--out".into(),
            ],
            "new.png",
            ".omm, .glb or .gltf",
        ),
        (
            vec!["generate".into(), "builtin".into(), "--out".into()],
            "new.gltf",
            ".glb",
        ),
        (
            vec!["--screenshot".into()],
            "new.bmp",
            ".png, .jpg or .jpeg",
        ),
    ];
    for (args, file, accepted) in cases {
        let path = d.join(file);
        let mut args: Vec<&str> = args.iter().map(String::as_str).collect();
        args.push(s(&path));
        let run = run_capped(&args, DEADLINE);
        assert!(!run.timed_out, "{args:?}");
        assert_eq!(run.code, Some(2), "{args:?}: {run:#?}");
        let ext = Path::new(file).extension().unwrap().to_str().unwrap();
        for needle in [&format!(".{ext}") as &str, accepted] {
            assert!(
                run.stderr.contains(needle),
                "{args:?}: lacks {needle:?}: {}",
                run.stderr
            );
        }
        assert!(run.elapsed < UP_FRONT, "{args:?} took {:?}", run.elapsed);
    }
    assert_eq!(std::fs::read(&existing).unwrap(), b"an old bitmap");
    assert_eq!(names(&d), ["old.bmp"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_output_that_cannot_be_written_is_refused_before_the_bake() {
    let d = folder("targets");
    std::fs::create_dir(d.join("a-folder.omm")).unwrap();
    for (out, needle) in [
        (d.join("a-folder.omm"), "is a folder"),
        (d.join("missing").join("x.omm"), "does not exist"),
    ] {
        // Level 12 on every masked triangle would take seconds: the refusal comes first.
        let run = run_capped(
            &["bake", "builtin", "--level", "12", "--out", s(&out)],
            DEADLINE,
        );
        run.assert_error(&[needle, s(&out)]);
        assert!(run.elapsed < UP_FRONT, "took {:?}", run.elapsed);
    }
    assert_eq!(names(&d), ["a-folder.omm"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_full_disk_during_bake_keeps_the_previous_container() {
    let d = folder("full-bake");
    run_capped_in(
        &["bake", "builtin", "--level", "2", "--out", "maps.omm"],
        DEADLINE,
        Some(&d),
    )
    .assert_success();
    let before = snapshot(&d);
    // A level-4 container is larger than the level-2 one and than the 4 KiB limit.
    assert!(before[0].1.len() > 1000, "{}", before[0].1.len());
    let run = run_with_full_disk(
        &["bake", "builtin", "--level", "4", "--out", "maps.omm"],
        &d,
        4096,
    );
    assert_full_disk_kept(&run, &d, "maps.omm", &before);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_full_disk_during_render_keeps_the_previous_image() {
    let d = folder("full-render");
    for name in ["frame.png", "frame.jpg"] {
        run_capped_in(
            &[
                "render", "builtin", "--cpu", "--size", "16x12", "--out", name,
            ],
            DEADLINE,
            Some(&d),
        )
        .assert_success();
    }
    let before = snapshot(&d);
    for name in ["frame.png", "frame.jpg"] {
        let run = run_with_full_disk(
            &[
                "render", "builtin", "--cpu", "--size", "200x150", "--out", name,
            ],
            &d,
            512,
        );
        assert_full_disk_kept(&run, &d, name, &before);
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_full_disk_during_generate_keeps_the_previous_scene() {
    let d = folder("full-generate");
    run_capped(
        &[
            "generate",
            "forest",
            "--cards",
            "10",
            "--seed",
            "1",
            "--out",
            s(&d),
        ],
        DEADLINE,
    )
    .assert_success();
    std::fs::write(d.join("builtin.glb"), b"an earlier built-in scene").unwrap();
    let before = snapshot(&d);
    let run = run_with_full_disk(
        &[
            "generate", "forest", "--cards", "2000", "--seed", "2", "--out", ".",
        ],
        &d,
        16 << 10,
    );
    assert_full_disk_kept(&run, &d, "forest.glb", &before);
    let run = run_with_full_disk(
        &["generate", "builtin", "--out", "builtin.glb"],
        &d,
        16 << 10,
    );
    assert_full_disk_kept(&run, &d, "builtin.glb", &before);
    let _ = std::fs::remove_dir_all(&d);
}

/// The cheapest sweep through the binary: one level, one budget, 16×12 frames, the CPU tracer.
const TINY_EVAL: [&str; 12] = [
    "eval",
    "builtin",
    "--cpu",
    "--levels",
    "2",
    "--budgets",
    "1",
    "--size",
    "16x12",
    "--frames",
    "1",
    "--out",
];

#[test]
fn a_full_disk_during_eval_keeps_the_previous_outputs() {
    let d = folder("full-eval");
    let out = d.join("eval");
    let mut args = TINY_EVAL.to_vec();
    args.push(s(&out));
    run_capped(&args, DEADLINE).assert_success();
    let before = snapshot(&out);
    for name in ["eval.json", "eval.csv", "memory_vs_level.png"] {
        assert!(before.iter().any(|(n, _)| n == name), "{name} not written");
    }
    // eval.json (tens of KB) is written first and fails; the limit at 4 KiB also stops the
    // CSV and the plots had the JSON been smaller. Change the old outputs so that a rewrite
    // of the same sweep could not pass as "untouched".
    for (name, _) in &before {
        std::fs::write(out.join(name), format!("the previous {name}")).unwrap();
    }
    let before = snapshot(&out);
    let run = run_with_full_disk(&args, &d, 4096);
    assert_full_disk_kept(&run, &out, "eval.json", &before);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn eval_checks_its_folder_without_leaving_a_file_there() {
    let d = folder("eval-folder");
    let out = d.join("eval");
    let mut args = TINY_EVAL.to_vec();
    args.push(s(&out));
    run_capped(&args, DEADLINE).assert_success();
    let mut expected = vec![
        "error_vs_frame_time.png",
        "error_vs_memory.png",
        "eval.csv",
        "eval.json",
        "memory_vs_level.png",
    ];
    expected.sort();
    assert_eq!(
        names(&out),
        expected,
        "only the outputs, no probe or temporary"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bake_never_writes_over_its_input_scene() {
    let d = folder("input");
    let scene = std::fs::read(builtin_glb()).unwrap();
    std::fs::write(d.join("X.glb"), &scene).unwrap();
    // The loader tells glTF by its bytes, not its name: a scene called .omm loads.
    std::fs::write(d.join("scene.omm"), &scene).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink("scene.omm", d.join("link.omm")).unwrap();

    // A glTF output may replace its input only with --overwrite-input, checked before the
    // bake.
    let run = run_capped_in(&["bake", "X.glb", "--out", "X.glb"], DEADLINE, Some(&d));
    run.assert_error(&["is the input scene", "--overwrite-input"]);
    assert!(run.elapsed < UP_FRONT, "took {:?}", run.elapsed);

    // The same file under another spelling, or through a link: refused, and no flag allows
    // it, since a container is not glTF.
    let mut cases = vec![
        ["./scene.omm", "scene.omm"],
        ["scene.omm", "./././scene.omm"],
    ];
    #[cfg(unix)]
    cases.push(["scene.omm", "link.omm"]);
    for [input, output] in cases {
        let run = run_capped_in(&["bake", input, "--out", output], DEADLINE, Some(&d));
        run.assert_error(&["is the input scene", "not glTF"]);
        assert!(run.elapsed < UP_FRONT, "took {:?}", run.elapsed);
    }
    assert_eq!(std::fs::read(d.join("X.glb")).unwrap(), scene);
    assert_eq!(std::fs::read(d.join("scene.omm")).unwrap(), scene);

    // A different file is fine.
    run_capped_in(
        &["bake", "scene.omm", "--level", "2", "--out", "maps.omm"],
        DEADLINE,
        Some(&d),
    )
    .assert_success();
    // And the scene itself when asked: replaced, now with its micromaps.
    run_capped_in(
        &[
            "bake",
            "X.glb",
            "--level",
            "2",
            "--out",
            "X.glb",
            "--overwrite-input",
        ],
        DEADLINE,
        Some(&d),
    )
    .assert_success();
    let rewritten = ommscope::scene::load::load_path(&d.join("X.glb")).unwrap();
    assert!(rewritten.file_micromaps.is_some());
    super::gltf_validator::assert_valid(&[&d.join("X.glb")]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn counts_and_sizes_outside_their_ranges_are_refused_naming_the_range() {
    let d = folder("ranges");
    let png = d.join("x.png");
    let cases: [(Vec<&str>, &str); 11] = [
        (
            vec!["bench", "index", "--points", "1000000000000"],
            "1..=268435456",
        ),
        (vec!["bench", "index", "--points", "0"], "1..=268435456"),
        (vec!["bench", "index", "--repetitions", "0"], "1..=1000"),
        (vec!["bench", "builtin", "--frames", "0"], "1..=100000"),
        (
            vec!["bench", "builtin", "--warmup", "1000000"],
            "0..=100000",
        ),
        (
            vec!["bench", "builtin", "--size", "0x10"],
            "at least 1 pixel",
        ),
        (
            vec!["eval", "builtin", "--cpu", "--frames", "0"],
            "1..=100000",
        ),
        (
            vec!["eval", "builtin", "--cpu", "--size", "20000x10"],
            "16384",
        ),
        (
            vec![
                "render",
                "builtin",
                "--cpu",
                "--size",
                "10x",
                "--out",
                s(&png),
            ],
            "height",
        ),
        (vec!["generate", "forest", "--cards", "0"], "1..=10000000"),
        (
            vec!["generate", "forest", "--cards", "10", "--variety", "0"],
            "1..=4096",
        ),
    ];
    for (args, range) in cases {
        let run = run_capped(&args, DEADLINE);
        assert!(!run.timed_out, "{args:?}");
        assert_eq!(run.code, Some(2), "{args:?}: {run:#?}");
        assert!(!run.stderr.contains("panicked"), "{args:?}: {}", run.stderr);
        assert!(
            run.stderr.contains(range),
            "{args:?}: lacks {range:?}: {}",
            run.stderr
        );
        assert!(run.elapsed < UP_FRONT, "{args:?} took {:?}", run.elapsed);
    }
    assert_eq!(names(&d), Vec::<String>::new());
    // The bounds themselves are accepted (a tiny run at the lower ones).
    run_capped(
        &[
            "bench",
            "index",
            "--points",
            "1",
            "--repetitions",
            "1",
            "--json",
        ],
        DEADLINE,
    )
    .assert_success();
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn help_states_the_ranges() {
    for (args, needles) in [
        (
            &["bench", "--help"][..],
            &[
                "1..=2^28",
                "1..=1000",
                "1..=100000",
                "0..=100000",
                "1..=16384",
            ][..],
        ),
        (&["eval", "--help"], &["1..=100000", "1..=16384"]),
        (
            &["render", "--help"],
            &["1..=16384", "--camera=-0.5", ".jpg"],
        ),
        (&["bake", "--help"], &["FILE.omm", "0..=12"]),
        (
            &["generate", "forest", "--help"],
            &["1 to 10000000", "1 to 4096"],
        ),
    ] {
        let run = run_capped(args, DEADLINE);
        run.assert_success();
        for n in needles {
            assert!(
                run.stdout.contains(n),
                "{args:?} lacks {n:?}:\n{}",
                run.stdout
            );
        }
    }
}

#[test]
fn a_negative_first_camera_value_is_taken() {
    let d = folder("camera");
    for camera in [
        vec!["--camera", "-0.5,1,2,0,0,0"],
        vec!["--camera=-0.5,1,2,0,0,0,40"],
    ] {
        let out = d.join("c.png");
        let mut args = vec![
            "render",
            "builtin",
            "--cpu",
            "--size",
            "16x12",
            "--out",
            s(&out),
        ];
        args.extend(camera.iter().copied());
        run_capped(&args, DEADLINE).assert_success();
        assert!(std::fs::metadata(&out).unwrap().len() > 0);
    }
    // A bad camera is still an argument error that names it.
    let run = run_capped(
        &[
            "render",
            "builtin",
            "--cpu",
            "--camera",
            "-0.5,1",
            "--out",
            s(&d.join("c.png")),
        ],
        DEADLINE,
    );
    assert_eq!(run.code, Some(2), "{run:#?}");
    assert!(run.stderr.contains("6 or 7 numbers"), "{}", run.stderr);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_image_past_the_storage_limit_is_refused_in_one_grammatical_line() {
    if let Err(e) = ommscope::gpu::GpuContext::new() {
        if std::env::var("OMMSCOPE_REQUIRE_GPU").as_deref() == Ok("1") {
            panic!("OMMSCOPE_REQUIRE_GPU=1 but no GPU: {e}");
        }
        eprintln!("SKIPPED: no GPU adapter ({e}); set OMMSCOPE_REQUIRE_GPU=1 to fail instead");
        return;
    }
    let d = folder("storage-limit");
    let out = d.join("big.png");
    // 16384² RGBA8 is 1 GiB: past every adapter's 128 MiB..1 GiB default binding limit, or at it.
    let run = run_capped(
        &[
            "render",
            "builtin",
            "--size",
            "16384x16384",
            "--out",
            s(&out),
        ],
        DEADLINE,
    );
    if run.code == Some(0) {
        eprintln!("SKIPPED: this adapter binds a 1 GiB image");
    } else {
        run.assert_error(&[
            "the image buffer takes 1073741824 bytes, past the device's storage binding limit of",
        ]);
        assert!(run.stderr.trim_end().ends_with(" bytes"), "{}", run.stderr);
        assert!(!out.exists());
    }
    let _ = std::fs::remove_dir_all(&d);
}
