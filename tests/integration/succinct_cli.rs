//! The `ommscope tree encode` and `ommscope tree lookup` command-line contracts.

use std::process::Output;

use super::cli::ommscope_with_stdin as ommscope;
use ommscope::micromap::index::{Level, exact};
use ommscope::micromap::state::Format;
use ommscope::micromap::succinct::samples;

fn stdout(out: &Output) -> String {
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8(out.stderr.clone()).unwrap()
}

#[test]
fn encode_prints_the_talks_tree_values_and_bits() {
    let out = ommscope(&["tree", "encode", "--level", "1"], "0123\n");
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(stdout(&out), "tree 10000\nvalues 0123\nbits 13\n");
    let out = ommscope(&["tree", "encode", "--level", "2"], "0000000000000000\n");
    assert_eq!(stdout(&out), "tree 0\nvalues 0\nbits 3\n");
    let out = ommscope(
        &["tree", "encode", "--level", "2", "--format", "2"],
        "1111111111111111",
    );
    assert_eq!(stdout(&out), "tree 0\nvalues 1\nbits 2\n");
    let out = ommscope(
        &["tree", "encode", "--level", "2", "--format", "4"],
        "0000 1111 2222 0123\n",
    );
    assert_eq!(stdout(&out), "tree 100010000\nvalues 0120123\nbits 23\n");
    let out = ommscope(&["tree", "encode", "--level", "0"], "2\n");
    assert_eq!(stdout(&out), "tree 0\nvalues 2\nbits 3\n");
}

#[test]
fn encode_prints_each_layouts_listing() {
    let map = "0123111122223333\n";
    let cases = [
        ("talk", "tree 110000000\nvalues 0123123\nbits 23\n"),
        ("compact", "tree 011000\nvalues 0123123\nbits 20\n"),
        ("level-order", "tree 010001000\nvalues 1230123\nbits 23\n"),
        (
            "dag",
            "tree 0100101000100010110001100010110\nvalues 0123123\nbits 31\n",
        ),
        // Two internal nodes: no top depth makes 32-bit records smaller than raw, so it
        // falls back: form 2 (LSB first), every state, 2 + 32 bits.
        ("child-rank", "tree 01\nvalues 0123111122223333\nbits 34\n"),
        ("unknown:3", "tree 010000\nvalues 3123\nbits 14\n"),
        ("majority:2", "tree 011000\nvalues 0123123\nbits 20\n"),
    ];
    for (layout, expected) in cases {
        let out = ommscope(&["tree", "encode", "--level", "2", "--layout", layout], map);
        assert!(out.status.success(), "{layout}: {}", stderr(&out));
        assert_eq!(stdout(&out), expected, "{layout}");
    }
    // The degenerate map falls back to raw in compact: one flag bit, every state.
    let out = ommscope(
        &["tree", "encode", "--level", "2", "--layout", "compact"],
        "0123012301230123",
    );
    assert_eq!(stdout(&out), "tree 1\nvalues 0123012301230123\nbits 33\n");
    let out = ommscope(
        &["tree", "encode", "--level", "2", "--layout", "unknown:3"],
        map,
    );
    assert!(
        stderr(&out).starts_with("note: 1 collapses; 2 micro-triangles made unknown"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn encode_refuses_wrong_lengths_bad_digits_and_bad_arguments() {
    let cases: [(&[&str], &str, &str); 7] = [
        (
            &["--level", "1"],
            "012\n",
            "a level-1 map has 4 states, got 3",
        ),
        (&["--level", "1"], "01234\n", "bad state '4' at character 5"),
        (&["--level", "1"], "01x3\n", "bad state 'x' at character 3"),
        (
            &["--level", "1", "--format", "2"],
            "0120\n",
            "0 or 1 (2-state)",
        ),
        (&["--level", "13"], "0\n", "past the maximum of 12"),
        (
            &["--level", "1", "--format", "3"],
            "0000\n",
            "neither 2 nor 4",
        ),
        (
            &["--level", "1", "--layout", "nope"],
            "0000\n",
            "unknown layout 'nope'",
        ),
    ];
    for (args, input, message) in cases {
        let mut all = vec!["tree", "encode"];
        all.extend_from_slice(args);
        let out = ommscope(&all, input);
        assert!(!out.status.success(), "{args:?}");
        assert!(stdout(&out).is_empty(), "{args:?}");
        assert!(stderr(&out).contains(message), "{args:?}: {}", stderr(&out));
    }
    let out = ommscope(
        &[
            "tree",
            "encode",
            "--level",
            "2",
            "--format",
            "2",
            "--layout",
            "unknown:1",
        ],
        "0101010101010101",
    );
    assert!(!out.status.success());
    assert!(stderr(&out).contains("4-state"), "{}", stderr(&out));
}

fn states_file(name: &str, digits: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ommscope-succinct-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, format!("{digits}\n")).unwrap();
    path
}

#[test]
fn lookup_answers_each_line_and_keeps_going() {
    let path = states_file("level2.txt", "0123111122223333");
    let file = path.to_str().unwrap();
    let input = "0.1 0.1\n0.9 0.05\nnan 0.1\n0.9 0.9\n0.1\nabc 0.2\n0.05 0.9\n";
    for layout in ["talk", "compact", "level-order", "dag", "child-rank"] {
        let out = ommscope(
            &["tree", "lookup", "--level", "2", "--layout", layout, file],
            input,
        );
        assert!(out.status.success(), "{layout}: {}", stderr(&out));
        let text = stdout(&out);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 7, "{text}");
        // (0.1, 0.1) is micro-triangle 0, state 0; (0.9, 0.05) in R, state 2; (0.05, 0.9) in T.
        assert_eq!(lines[0], "0", "{layout}");
        assert_eq!(lines[1], "2", "{layout}");
        assert_eq!(lines[2], "error: u is NaN");
        assert!(
            lines[3].starts_with("error: point (u = 0.9, v = 0.9) lies"),
            "{}",
            lines[3]
        );
        assert!(
            lines[4].starts_with("error: expected two numbers"),
            "{}",
            lines[4]
        );
        assert_eq!(lines[5], "error: u 'abc' is not a number");
        assert_eq!(lines[6], "3", "{layout}");
    }
}

#[test]
fn lookup_agrees_with_the_exact_index_on_a_blobby_map() {
    let level = Level::new(6).unwrap();
    let states = samples::blobby(level, Format::FourState, 3.0, 2);
    let digits: String = states.iter().map(|s| s.digit()).collect();
    let path = states_file("blobby6.txt", &digits);
    let pts = ommscope::bench::points::uniform(300, 8);
    let input: String = pts.iter().map(|[u, v]| format!("{u} {v}\n")).collect();
    let expected: String = pts
        .iter()
        .map(|&[u, v]| {
            format!(
                "{}\n",
                states[exact::uv2index(u, v, level) as usize].digit()
            )
        })
        .collect();
    for layout in ["talk", "compact", "level-order", "dag", "child-rank"] {
        let out = ommscope(
            &[
                "tree",
                "lookup",
                "--level",
                "6",
                "--layout",
                layout,
                path.to_str().unwrap(),
            ],
            &input,
        );
        assert_eq!(stdout(&out), expected, "{layout}");
    }
}

#[test]
fn lookup_trace_prints_the_steps_before_each_answer() {
    let path = states_file("trace.txt", "0123111122223333");
    let out = ommscope(
        &[
            "tree",
            "lookup",
            "--level",
            "2",
            "--trace",
            path.to_str().unwrap(),
        ],
        "0.05 0.9\n",
    );
    assert!(out.status.success());
    let text = stdout(&out);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines,
        [
            "step depth=0 t=0 d=0 digit=3 -> 1:1 2:0 3:0 4:0 5:0 6:0 7:0 t=8 d=6",
            "leaf depth=1 node_bit=8 d=6 value_bit=21 state=3",
            "3",
        ],
        "{text}"
    );
}

#[test]
fn lookup_refuses_a_bad_states_file() {
    let path = states_file("short.txt", "012");
    let out = ommscope(
        &["tree", "lookup", "--level", "1", path.to_str().unwrap()],
        "0.1 0.1\n",
    );
    assert!(!out.status.success());
    assert!(stderr(&out).contains("4 states, got 3"), "{}", stderr(&out));
    let out = ommscope(
        &["tree", "lookup", "--level", "1", "/nonexistent/states.txt"],
        "",
    );
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("reading /nonexistent/states.txt"),
        "{}",
        stderr(&out)
    );
}
