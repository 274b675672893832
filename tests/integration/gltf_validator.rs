//! The Khronos glTF-Validator on the .glb/.gltf files the tests write, through
//! `tools/gltf-validator/validate.mjs` (the npm package is pinned by that folder's
//! package-lock.json). Needs `node` and `npm ci --prefix tools/gltf-validator`; without them the
//! checks are skipped with a note, unless `OMMSCOPE_REQUIRE_VALIDATOR=1` (CI), where they fail.

use std::path::{Path, PathBuf};
use std::process::Command;

/// One file's validation: the validator's totals, and its errors and warnings, each a JSON object
/// `{code, message, pointer, severity}` (severity 0 = error, 1 = warning; infos and hints, such
/// as UNSUPPORTED_EXTENSION for EXT_mesh_opacity_micromap, are only counted).
#[derive(Debug, serde::Deserialize)]
#[allow(dead_code)] // not every test reads every field
pub struct Report {
    pub file: String,
    pub errors: u64,
    pub warnings: u64,
    pub infos: u64,
    pub messages: Vec<serde_json::Value>,
}

/// The validator's script when it can run; `None` (after a skip note) when node or the
/// package is missing, or a panic then if `OMMSCOPE_REQUIRE_VALIDATOR=1`.
fn script() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/gltf-validator");
    let missing = if !dir.join("node_modules/gltf-validator").is_dir() {
        "tools/gltf-validator/node_modules/gltf-validator is not installed"
    } else if Command::new("node").arg("--version").output().is_err() {
        "`node` is not on PATH"
    } else {
        return Some(dir.join("validate.mjs"));
    };
    let install = "install node and npm, then run `npm ci --prefix tools/gltf-validator`";
    if std::env::var("OMMSCOPE_REQUIRE_VALIDATOR").as_deref() == Ok("1") {
        panic!("OMMSCOPE_REQUIRE_VALIDATOR=1 but {missing}: {install}");
    }
    eprintln!(
        "SKIPPED glTF validation: {missing} ({install}; set OMMSCOPE_REQUIRE_VALIDATOR=1 to fail)"
    );
    None
}

/// Validates the files, one report each in the same order; `None` when the validator is not
/// installed (see the module's note). Panics if the validator cannot read a file or refuses it
/// outright (neither glTF JSON nor GLB).
pub fn validate(paths: &[&Path]) -> Option<Vec<Report>> {
    let script = script()?;
    if paths.is_empty() {
        return Some(Vec::new());
    }
    let out = Command::new("node")
        .arg(&script)
        .args(paths)
        .output()
        .expect("failed to run node");
    // 0: no errors, 1: some file has errors, 2: usage error or unreadable/unrecognised file.
    assert!(
        matches!(out.status.code(), Some(0 | 1)),
        "glTF-Validator failed ({}) on {paths:?}:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let reports: Vec<Report> = stdout
        .lines()
        .map(|line| {
            serde_json::from_str::<Report>(line)
                .unwrap_or_else(|e| panic!("unexpected glTF-Validator output {line:?}: {e}"))
        })
        .collect();
    assert_eq!(
        reports.len(),
        paths.len(),
        "one report per file expected:\n{stdout}"
    );
    Some(reports)
}

/// Panics, listing every error, if the validator finds an error in any of the files (warnings
/// and infos pass). Returns quietly when the validator is not installed.
pub fn assert_valid(paths: &[&Path]) {
    let Some(reports) = validate(paths) else {
        return;
    };
    let failures: Vec<String> = reports
        .iter()
        .filter(|r| r.errors > 0)
        .map(|r| {
            let errors: String = r
                .messages
                .iter()
                .filter(|m| m["severity"].as_u64() == Some(0))
                .map(|m| {
                    let field = |k: &str| m[k].as_str().unwrap_or("").to_owned();
                    format!(
                        "\n  {} at {:?}: {}",
                        field("code"),
                        field("pointer"),
                        field("message")
                    )
                })
                .collect();
            format!("{}: {} error(s){errors}", r.file, r.errors)
        })
        .collect();
    assert!(
        failures.is_empty(),
        "glTF-Validator found errors:\n{}",
        failures.join("\n")
    );
}
