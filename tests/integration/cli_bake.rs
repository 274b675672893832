//! The `ommscope bake` and `ommscope stats` command lines.

use super::cli::ommscope;
use std::process::Command;

fn shared(name: &str) -> String {
    format!(
        "{}/../shared/scenes/{name}/{name}.gltf",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ommscope-cli-bake-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn stats_json_has_the_contract_keys() {
    let out = ommscope(&[
        "stats",
        &shared("AlphaBlendModeTest"),
        "--json",
        "--level",
        "5",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "triangles",
        "masked_triangles",
        "micro_triangles",
        "special_triangles",
        "unique_micromaps",
        "raw_bytes",
        "bake_seconds",
        "levels",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}: {v}");
    }
    for key in [
        "opaque",
        "transparent",
        "unknown_opaque",
        "unknown_transparent",
    ] {
        assert!(v["micro_triangles"].get(key).is_some());
        assert!(v["special_triangles"].get(key).is_some());
    }
    assert_eq!(v["triangles"], 61);
    assert_eq!(v["masked_triangles"], 6);
    assert_eq!(v["levels"]["5"], 6);
    // 6 triangles at level 5, 4-state: 1024 micro-triangles × 2 bits = 256 bytes per unique map.
    assert_eq!(
        v["raw_bytes"].as_u64().unwrap(),
        256 * v["unique_micromaps"].as_u64().unwrap()
    );
    let table = ommscope(&[
        "stats",
        &shared("AlphaBlendModeTest"),
        "--level",
        "3",
        "--format",
        "2",
    ]);
    let text = String::from_utf8(table.stdout).unwrap();
    assert!(text.contains("61 (6 under MASK)"), "{text}");
}

#[test]
fn bake_writes_a_container_that_decodes() {
    let dir = temp_dir("write");
    let file = dir.join("window.omm");
    let out = ommscope(&[
        "bake",
        &shared("GlassBrokenWindow"),
        "--level",
        "6",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&file).unwrap();
    let mm = ommscope::micromap::container::decode(&bytes).unwrap();
    assert_eq!(mm.entries.len(), 2);
    assert!(mm.entries.iter().all(|e| e.level.get() == 6));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = temp_dir("bad");
    let out_file = dir.join("x.omm");
    let out = ommscope(&[
        "bake",
        "/nonexistent/scene.gltf",
        "--out",
        out_file.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/scene.gltf"), "{err}");
    for bad in [["--level", "13"], ["--format", "3"], ["--mode", "guess"]] {
        let out = ommscope(&["stats", &shared("GlassBrokenWindow"), bad[0], bad[1]]);
        assert!(!out.status.success(), "{bad:?} accepted");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(bad[0]),
            "{bad:?}"
        );
    }
    let out = ommscope(&[
        "stats",
        &shared("GlassBrokenWindow"),
        "--level",
        "3",
        "--auto",
    ]);
    assert!(!out.status.success(), "--level and --auto together");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_closed_pipe_ends_stats_quietly() {
    use std::process::Stdio;
    // The reader goes away before the first line: the process must end without a panic
    // (exit 101, "failed printing to stdout") — killed by SIGPIPE or exiting cleanly is fine.
    let mut child = Command::new(env!("CARGO_BIN_EXE_ommscope"))
        .args(["stats", &shared("AlphaBlendModeTest"), "--level", "3"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_ne!(out.status.code(), Some(101), "{stderr}");
}

/// `stats --json` reports what each scene calls for: GlassVaseFlowers has a BLEND vase and a
/// transmissive one (with a volume); StainedGlassLamp blends its beads and gems; the built-in
/// scene only alpha-tests.
#[test]
fn stats_json_reports_the_effects_each_scene_calls_for() {
    let effects = |scene: &str| {
        let out = ommscope(&["stats", scene, "--json", "--level", "1"]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        super::cli::json_of(&out)["effects"].clone()
    };
    let count = |e: &serde_json::Value, key: &str| {
        e[key].as_u64().unwrap_or_else(|| panic!("{key} in {e}"))
    };
    let vase = effects(&shared("GlassVaseFlowers"));
    assert!(
        count(&vase, "blend") >= 1 && count(&vase, "transmission") >= 1,
        "{vase}"
    );
    assert!(
        count(&vase, "volume") >= 1 && count(&vase, "alpha_test") >= 1,
        "{vase}"
    );
    let lamp = effects(&shared("StainedGlassLamp"));
    assert!(count(&lamp, "blend") >= 1, "{lamp}");
    let builtin = effects("builtin");
    assert_eq!(
        [
            count(&builtin, "blend"),
            count(&builtin, "transmission"),
            count(&builtin, "shadows"),
        ],
        [0, 0, 1],
        "{builtin}"
    );
    assert!(count(&builtin, "alpha_test") >= 1, "{builtin}");
    for key in ["alpha_test", "blend", "transmission", "lights", "shadows"] {
        assert!(
            builtin[key].is_u64(),
            "effects.{key} is an integer: {builtin}"
        );
    }
}
