//! Fuzzing `ommscope index`'s standard-input lines (`cli::index`'s line parser is private to
//! the binary, so each case is one run of it with a batch of lines). Seeds are batches of
//! valid `U V` lines; mutations replace numbers by edge texts (`nan`, `inf`, `1e39`, `-0`,
//! `0x10`, `+.5`, subnormals, 10 000-digit numbers), drop or add fields, change the
//! whitespace (tabs, `\r`, Unicode spaces), blank or garble lines, and change the level.
//! The run must answer every line, in order, with exactly what the library gives: the index
//! from `ommscope::micromap::index::uv2index` for two numbers Rust parses as `f32`, `error: …`
//! otherwise. The input file is text: `LEVEL VARIANT`, then the lines.
//!
//! Budget: 200 cases (one process each, about 300 lines each), each within 2 s
//! (`fuzz_harness`).

use std::sync::Arc;

use ommscope::micromap::index::{Level, Variant, uv2index};

use super::fuzz_harness::{Rng, Verdict, fuzz, run_binary};

const EDGE_NUMBERS: [&str; 24] = [
    "nan",
    "NaN",
    "inf",
    "-inf",
    "infinity",
    "1e39",
    "-1e39",
    "3.4028235e38",
    "-0",
    "0x10",
    "+.5",
    ".5",
    "5.",
    "1e-46",
    "1.4e-45",
    "1_0",
    "0.5.5",
    "--1",
    "",
    "1e",
    "e1",
    "+",
    "-",
    "0.99999994",
];

fn point_text(rng: &mut Rng) -> String {
    let u = (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
    let v = (1.0 - u) * ((rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32);
    format!("{u} {v}")
}

fn seeds() -> Vec<Vec<u8>> {
    [
        (0, "exact"),
        (3, "discrete"),
        (7, "recursive"),
        (12, "exact"),
        (5, "discrete"),
    ]
    .iter()
    .map(|&(level, variant)| {
        let mut rng = Rng::new(level as u64);
        let mut text = format!("{level} {variant}\n");
        for line in ["0 0", "1 0", "0 1", "0.5 0.5", "0.25 0.25"] {
            text.push_str(line);
            text.push('\n');
        }
        for _ in 0..300 {
            text.push_str(&point_text(&mut rng));
            text.push('\n');
        }
        text.into_bytes()
    })
    .collect()
}

fn mutate_line(rng: &mut Rng, line: &str) -> String {
    let mut fields: Vec<String> = line.split(' ').map(str::to_owned).collect();
    match rng.below(9) {
        0 | 1 => {
            let i = rng.below(fields.len());
            fields[i] = rng.pick(&EDGE_NUMBERS).to_string();
        }
        2 => {
            fields.pop();
        }
        3 => fields.push(rng.pick(&EDGE_NUMBERS).to_string()),
        4 => {
            let sep = *rng.pick(&["\t", "  ", "\r", "\u{a0}", "\u{3000}", "\u{2028}", ","]);
            return fields.join(sep);
        }
        5 => return String::new(),
        6 => {
            let i = rng.below(fields.len());
            fields[i] = format!("0.{}1", "0".repeat(10_000));
        }
        7 => {
            let i = rng.below(fields.len());
            let junk = *rng.pick(&["é", "٣", "\u{0}", "#", "u=", "\u{feff}"]);
            fields[i].insert_str(0, junk);
        }
        _ => return format!("{line}\r"),
    }
    fields.join(" ")
}

fn mutate_batch(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let text = std::str::from_utf8(seed).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    if rng.chance(0.1) {
        let variant = lines[0].split(' ').nth(1).unwrap().to_owned();
        lines[0] = format!("{} {variant}", rng.below(14));
    }
    for _ in 0..10 + rng.below(100) {
        let i = 1 + rng.below(lines.len() - 1);
        lines[i] = mutate_line(rng, &lines[i]);
    }
    let mut out = lines.join("\n");
    out.push('\n');
    out.into_bytes()
}

/// What the library says a line's answer is.
fn expected(line: &str, variant: Variant, level: Level) -> Option<u32> {
    let fields: Vec<&str> = line.split_whitespace().collect();
    let [u, v] = fields[..] else { return None };
    uv2index(variant, u.parse().ok()?, v.parse().ok()?, level).ok()
}

fn check(input: &[u8]) -> Verdict {
    let text = std::str::from_utf8(input).map_err(|_| "not UTF-8 (a mutator bug)")?;
    let (head, body) = text.split_once('\n').ok_or("no header")?;
    let (level_text, variant_text) = head.split_once(' ').ok_or("a bad header")?;
    let run = run_binary(
        &["index", "--level", level_text, "--variant", variant_text],
        body.as_bytes(),
    );
    let Ok(level) = level_text.parse::<Level>() else {
        // clap refuses the level: exit 2 with its usage text.
        return match run.code {
            Some(2) if run.stderr.contains("error:") => Ok("exit 2 (clap)".into()),
            _ => Err(format!("level {level_text} not refused: {run:?}")),
        };
    };
    let variant: Variant = variant_text.parse().map_err(|e: String| e)?;
    run.ended_cleanly()?;
    let inputs: Vec<&str> = body.lines().collect();
    let answers: Vec<&str> = run.stdout.lines().collect();
    if run.code != Some(0) || answers.len() != inputs.len() {
        return Err(format!(
            "{} answers to {} lines, exit {:?}: {}",
            answers.len(),
            inputs.len(),
            run.code,
            run.stderr
        ));
    }
    for (n, (line, answer)) in inputs.iter().zip(&answers).enumerate() {
        let ok = match expected(line, variant, level) {
            Some(index) => *answer == index.to_string(),
            None => answer.starts_with("error: "),
        };
        if !ok {
            return Err(format!(
                "line {}: {line:?} answered {answer:?}, the library says {:?}",
                n + 1,
                expected(line, variant, level)
            ));
        }
    }
    Ok(format!("answered {} lines", inputs.len()))
}

#[test]
fn mutated_index_lines_are_answered_like_the_library() {
    fuzz("index", 200, &seeds(), mutate_batch, Arc::new(check), |b| {
        check(b).is_ok()
    });
}

/// Found while writing this fuzzer: `index` and `tree lookup` promise one answer (or
/// `error: REASON`) per line and to keep going, but a line that is not UTF-8 ends the whole
/// stream with `error: reading standard input: stream did not contain valid UTF-8` and exit
/// 1, and every later line goes unanswered. The bad line should get its own `error:` line.
#[test]
fn a_line_that_is_not_utf8_gets_an_error_line_and_the_stream_goes_on() {
    let lines = b"0 0\n\xff 1\n0.28 0.4\n";
    let run = run_binary(&["index", "--level", "2"], lines);
    let expected_last = uv2index(Variant::Exact, 0.28, 0.4, Level::new(2).unwrap())
        .unwrap()
        .to_string();
    let answers: Vec<&str> = run.stdout.lines().collect();
    assert_eq!(run.code, Some(0), "index: {run:?}");
    assert_eq!(answers.len(), 3, "index: {run:?}");
    assert!(answers[1].starts_with("error: "), "index: {run:?}");
    assert_eq!(answers[2], expected_last, "index: {run:?}");

    let dir = std::env::temp_dir().join(format!("ommscope-fuzz-utf8-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let states = dir.join("states.txt");
    std::fs::write(&states, "3\n").unwrap();
    let run = run_binary(
        &["tree", "lookup", "--level", "0", states.to_str().unwrap()],
        b"0.1 0.1\n\xff\n0.2 0.2\n",
    );
    let _ = std::fs::remove_dir_all(&dir);
    let answers: Vec<&str> = run.stdout.lines().collect();
    assert_eq!(run.code, Some(0), "tree lookup: {run:?}");
    assert_eq!(answers.len(), 3, "tree lookup: {run:?}");
    assert!(answers[1].starts_with("error: "), "tree lookup: {run:?}");
    assert_eq!(answers[2], "3", "tree lookup: {run:?}");
}
