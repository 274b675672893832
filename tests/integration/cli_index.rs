//! The `ommscope index` and `ommscope bench index` command-line contracts.

use super::cli::ommscope_with_stdin as ommscope;

#[test]
fn stream_mode_prints_one_line_per_input_line_and_keeps_going() {
    let input = "0.25 0.25\nnan 0.1\n0.1 inf\n0.9 0.9\nabc 0.1\n0.1\n\n0.3 -0.0\n-1e-7 0.5\n1 0\n";
    let out = ommscope(&["index", "--level", "1"], input);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), input.lines().count(), "{text}");
    assert_eq!(lines[0], "1", "(1/4, 1/4) lies on the M edge at level 1");
    assert_eq!(lines[1], "error: u is NaN");
    assert_eq!(lines[2], "error: v is infinite");
    assert!(
        lines[3].starts_with("error: point (u = 0.9, v = 0.9) lies"),
        "{}",
        lines[3]
    );
    assert_eq!(lines[4], "error: u 'abc' is not a number");
    assert!(
        lines[5].starts_with("error: expected two numbers"),
        "{}",
        lines[5]
    );
    assert!(
        lines[6].starts_with("error: expected two numbers"),
        "{}",
        lines[6]
    );
    assert_eq!(lines[7], "0");
    assert_eq!(
        lines[8], "3",
        "a hair left of u = 0 is clamped onto the T side"
    );
    assert_eq!(lines[9], "2");
}

#[test]
fn variant_flag_picks_the_computation() {
    // Fractions 1/2 and 1/2 - 2^-25 at level 1: the Vulkan f32 code rounds into M.
    let point = "0.25 0.24999998509883881\n";
    let exact = ommscope(&["index", "--level", "1"], point);
    let discrete = ommscope(&["index", "--level", "1", "--variant", "discrete"], point);
    let recursive = ommscope(&["index", "--level", "1", "--variant", "recursive"], point);
    assert_eq!(String::from_utf8_lossy(&exact.stdout), "0\n");
    assert_eq!(String::from_utf8_lossy(&discrete.stdout), "1\n");
    assert_eq!(String::from_utf8_lossy(&recursive.stdout), "1\n");
    let bad = ommscope(&["index", "--level", "1", "--variant", "fast"], point);
    assert!(!bad.status.success());
}

#[test]
fn a_wrong_level_is_a_usage_error() {
    for level in ["13", "abc", "-1", "1.5"] {
        let out = ommscope(&["index", "--level", level], "0.1 0.1\n");
        assert!(!out.status.success(), "level {level} accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("--level"), "level {level}: {err}");
    }
    let out = ommscope(&["index", "--level", "13"], "");
    assert!(String::from_utf8_lossy(&out.stderr).contains("maximum of 12"));
}

#[test]
fn one_point_mode_prints_index_corners_and_path() {
    let out = ommscope(&["index", "--level", "2", "0.28", "0.4"], "");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("index           5"), "{text}");
    assert!(
        text.contains("upright, corners (1, 1)/4 (2, 1)/4 (1, 2)/4"),
        "{text}"
    );
    assert!(text.contains("path            MM"), "{text}");
    assert!(text.contains("level  2: M digit 1  (mflip)"), "{text}");
    let neg = ommscope(&["index", "--level", "3", "-0.0", "0.3"], "");
    assert!(
        neg.status.success(),
        "{}",
        String::from_utf8_lossy(&neg.stderr)
    );
    let nan = ommscope(&["index", "--level", "3", "nan", "0.3"], "");
    assert!(!nan.status.success());
    assert!(String::from_utf8_lossy(&nan.stderr).contains("u is NaN"));
}

#[test]
fn bench_index_json_reports_every_variant_level_and_set() {
    let out = ommscope(
        &[
            "bench",
            "index",
            "--points",
            "3000",
            "--repetitions",
            "1",
            "--json",
        ],
        "",
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3 * 2 * 3);
    for row in rows {
        assert!(row["ns_per_lookup"].as_f64().unwrap() > 0.0);
        assert!(row["ratio_to_fastest"].as_f64().unwrap() >= 1.0);
        if row["variant"] == "exact" {
            assert_eq!(row["errors"], 0, "{row}");
        }
    }
    let table = ommscope(
        &["bench", "index", "--points", "500", "--repetitions", "1"],
        "",
    );
    let text = String::from_utf8(table.stdout).unwrap();
    assert!(text.contains("| level | points | variant |"), "{text}");
    let unknown = ommscope(&["bench", "nothing"], "");
    assert!(!unknown.status.success());
}
