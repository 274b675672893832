//! Running the `ommscope` binary from the tests: the one helper every CLI test uses.

use std::io::Write;
use std::process::{Command, Output, Stdio};

/// Runs `ommscope ARGS` with no standard input.
pub fn ommscope(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ommscope"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("the binary runs")
}

/// Runs `ommscope ARGS` with `stdin` as its standard input.
pub fn ommscope_with_stdin(args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ommscope"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    // A command that refuses its arguments exits before reading: ignore the broken pipe.
    let _ = child.stdin.take().unwrap().write_all(stdin.as_bytes());
    child.wait_with_output().unwrap()
}

/// The JSON a successful run printed; a failed run fails the test with its standard error.
pub fn json_of(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the output is JSON")
}
