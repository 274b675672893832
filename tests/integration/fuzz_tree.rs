//! Fuzzing the succinct trees, both what the library loads and what `ommscope tree` reads.
//!
//! - `tree_bits`: each lossless layout's serialised bits (`Layout::load`, the library load
//!   function of every layout), from real trees of sample maps, mutated: bits flipped, runs
//!   inserted, deleted or repeated, truncated, extended, and loaded at another level, format
//!   or layout. A tree that loads must validate, give one state per micro-triangle that its
//!   look-ups agree with, trace every index, and reload from its own bits as the same tree.
//!   The input file is text: `LAYOUT LEVEL FORMAT` then a line of `0`/`1` bits.
//!   Budget: 10 000 cases (under a second in the debug test build).
//! - `tree_states`: the states file of `ommscope tree lookup` and the stdin line of
//!   `ommscope tree encode` (`cli::tree`'s parser is private to the binary, so each case is one
//!   run of it): digits changed to other characters (invalid digits, Unicode digits and
//!   whitespace, invalid UTF-8), runs deleted or repeated (a wrong state count), lines split,
//!   and the level, format and layout (lossy budgets included) changed. A run must exit 0,
//!   or 1 with an `error:` line; a lookup that succeeds answers every stdin line.
//!   The input file is text: `lookup|encode LAYOUT LEVEL FORMAT` then the states file bytes.
//!   Budget: 300 cases (one process each).
//!
//! Each case within 2 s and (in-process) 1 GiB (`fuzz_harness`).

use std::sync::Arc;

use ommscope::micromap::index::Level;
use ommscope::micromap::state::{Format, OpacityState};
use ommscope::micromap::succinct::{BitVec, Layout, OpacityTree, samples};

use super::fuzz_harness::{Rng, Verdict, fuzz, kind_of, mutate_bytes, run_binary};

fn format_name(f: Format) -> &'static str {
    match f {
        Format::TwoState => "2",
        Format::FourState => "4",
    }
}

fn parse_format(s: &str) -> Format {
    if s == "2" {
        Format::TwoState
    } else {
        Format::FourState
    }
}

fn sample_maps() -> Vec<(Level, Format, Vec<OpacityState>)> {
    let mut out = Vec::new();
    for level in [1, 3, 4] {
        let level = Level::new(level).unwrap();
        for format in [Format::TwoState, Format::FourState] {
            out.push((level, format, samples::blobby(level, format, 2.0, 7)));
        }
    }
    let l2 = Level::new(2).unwrap();
    out.push((
        l2,
        Format::FourState,
        samples::degenerate(l2, Format::FourState),
    ));
    out.push((
        l2,
        Format::FourState,
        samples::uniform(l2, OpacityState::Opaque),
    ));
    out
}

fn bits_text(bits: &BitVec) -> String {
    (0..bits.len())
        .map(|i| if bits.get(i) == Some(true) { '1' } else { '0' })
        .collect()
}

fn bit_seeds() -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for (level, format, states) in sample_maps() {
        for layout in Layout::LOSSLESS {
            let tree = layout.build(&states, level, format).unwrap();
            let text = format!(
                "{layout} {} {}\n{}",
                level.get(),
                format_name(format),
                bits_text(&tree.to_bits())
            );
            out.push(text.into_bytes());
        }
    }
    out
}

fn split_bits_case(input: &[u8]) -> Option<(Layout, Level, Format, BitVec)> {
    let text = std::str::from_utf8(input).ok()?;
    let (head, bits) = text.split_once('\n')?;
    let mut words = head.split(' ');
    let layout: Layout = words.next()?.parse().ok()?;
    let level = Level::new(words.next()?.parse().ok()?).ok()?;
    let format = parse_format(words.next()?);
    Some((layout, level, format, BitVec::parse(bits.trim_end())?))
}

fn mutate_bits_case(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let text = std::str::from_utf8(seed).unwrap();
    let (head, bits) = text.split_once('\n').unwrap();
    let mut words: Vec<String> = head.split(' ').map(str::to_owned).collect();
    let mut bits: Vec<u8> = bits.bytes().collect();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(bits.len() + 1);
        match rng.below(10) {
            0..=2 if !bits.is_empty() => {
                for _ in 0..1 + rng.below(4) {
                    let i = rng.below(bits.len());
                    bits[i] ^= 1; // '0' <-> '1'
                }
            }
            3 => {
                let n = 1 + rng.below(70);
                let run: Vec<u8> = (0..n).map(|_| b'0' + rng.below(2) as u8).collect();
                bits.splice(at..at, run);
            }
            4 if at < bits.len() => {
                let n = 1 + rng.below((bits.len() - at).min(70));
                bits.drain(at..at + n);
            }
            5 if at < bits.len() => {
                let n = 1 + rng.below((bits.len() - at).min(200));
                let piece = bits[at..at + n].to_vec();
                let to = rng.below(bits.len() + 1);
                bits.splice(to..to, piece);
            }
            6 => bits.truncate(at),
            7 => words[1] = rng.below(7).to_string(),
            8 => words[2] = if words[2] == "2" { "4" } else { "2" }.to_owned(),
            _ => words[0] = rng.pick(&Layout::LOSSLESS).to_string(),
        }
    }
    let mut out = words.join(" ").into_bytes();
    out.push(b'\n');
    out.extend_from_slice(&bits);
    out
}

/// Loads; a tree that loads must hold together.
fn check_bits(input: &[u8]) -> Verdict {
    let (layout, level, format, bits) =
        split_bits_case(input).ok_or("the case file does not parse (a mutator bug)")?;
    let tree = match layout.load(bits, level, format) {
        Ok(tree) => tree,
        Err(e) => return Ok(kind_of(&e.to_string())),
    };
    tree.validate()
        .map_err(|e| format!("{layout} loaded a tree that does not validate: {e}"))?;
    let states = tree.states();
    if states.len() != level.micro_triangle_count() as usize {
        return Err(format!("{} states at level {level}", states.len()));
    }
    for (i, s) in states.iter().enumerate() {
        if tree.lookup_index(i as u32) != *s {
            return Err(format!("lookup_index({i}) disagrees with states()"));
        }
        if tree.trace_index(i as u32).state() != *s {
            return Err(format!("trace_index({i}) disagrees with states()"));
        }
    }
    for (u, v) in [(0.1, 0.2), (0.5, 0.5), (0.0, 1.0), (1.0, 0.0), (0.3, 0.3)] {
        let _ = tree.lookup(u, v);
        let _ = tree.trace(u, v);
    }
    let _ = tree.listing();
    let again = layout
        .load(tree.to_bits(), level, format)
        .map_err(|e| format!("{layout}: a loaded tree's own bits do not load: {e}"))?;
    if again != tree {
        return Err(format!("{layout}: a loaded tree changes when reloaded"));
    }
    Ok(format!("loaded {layout}"))
}

#[test]
fn mutated_tree_bits_load_or_fail_cleanly() {
    fuzz(
        "tree_bits",
        10000,
        &bit_seeds(),
        mutate_bits_case,
        Arc::new(check_bits),
        |b| check_bits(b).is_ok() && split_bits_case(b).is_some(),
    );
}

// ---------------------------------------------------------------------------------------------
// `ommscope tree` on mutated states.

/// The stdin of every lookup run: good points, a bad one, a blank line.
const LOOKUPS: &str = "0.1 0.2\n0.5 0.5\nnan 0\n\n1 0\n";

fn state_seeds() -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for (level, format, states) in sample_maps().into_iter().take(6) {
        let line: String = states.iter().map(|s| s.digit()).collect();
        for (verb, layout) in [
            ("lookup", "talk"),
            ("encode", "dag"),
            ("lookup", "child-rank"),
        ] {
            out.push(
                format!(
                    "{verb} {layout} {} {}\n{line}\n",
                    level.get(),
                    format_name(format)
                )
                .into_bytes(),
            );
        }
    }
    out
}

fn mutate_states_case(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let split = seed.iter().position(|&b| b == b'\n').unwrap();
    let head = std::str::from_utf8(&seed[..split]).unwrap();
    let mut words: Vec<String> = head.split(' ').map(str::to_owned).collect();
    let mut body = seed[split + 1..].to_vec();
    for _ in 0..1 + rng.below(3) {
        let at = rng.below(body.len() + 1);
        match rng.below(9) {
            0 => {
                let c = *rng.pick(&[
                    "4", "x", "-", " ", "\t", "\r", "\n", "٣", "\u{a0}", "\u{3000}",
                ]);
                body.splice(at..at, c.bytes());
            }
            1 if at < body.len() => body[at] = *rng.pick(&[b'9', b'\xff', b'\x80', 0, b'2']),
            2 if at < body.len() => {
                let n = 1 + rng.below((body.len() - at).min(40));
                body.drain(at..at + n);
            }
            3 => {
                // A whole level's worth more (another level's count).
                let piece = body.clone();
                let times = *rng.pick(&[1, 3, 15]);
                for _ in 0..times {
                    body.extend_from_slice(&piece);
                }
            }
            4 => {
                words[2] = rng
                    .pick(&["0", "1", "5", "12", "13", "99", "-1", "x"])
                    .to_string()
            }
            5 => words[3] = rng.pick(&["2", "4", "3", "0"]).to_string(),
            6 => {
                words[1] = rng
                    .pick(&[
                        "talk",
                        "compact",
                        "level-order",
                        "dag",
                        "child-rank",
                        "unknown:0",
                        "unknown:3",
                        "majority:18446744073709551615",
                        "majority:1",
                        "unknown:-1",
                        "lossy",
                    ])
                    .to_string()
            }
            7 => {
                words[0] = if words[0] == "lookup" {
                    "encode"
                } else {
                    "lookup"
                }
                .to_owned()
            }
            _ => mutate_bytes(rng, &mut body),
        }
    }
    let mut out = words.join(" ").into_bytes();
    out.push(b'\n');
    out.extend_from_slice(&body);
    out
}

/// Runs one states case; `Err` for a broken property.
fn run_states(input: &[u8]) -> Result<super::fuzz_harness::Run, String> {
    let split = input.iter().position(|&b| b == b'\n').ok_or("no header")?;
    let head = std::str::from_utf8(&input[..split]).map_err(|_| "header not UTF-8")?;
    let body = &input[split + 1..];
    let words: Vec<&str> = head.split(' ').collect();
    let [verb, layout, level, format] = words[..] else {
        return Err("a bad header (a mutator bug)".into());
    };
    let map_args = ["--level", level, "--format", format, "--layout", layout];
    let run = if verb == "lookup" {
        let dir = std::env::temp_dir().join(format!("ommscope-fuzz-tree-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        let file = dir.join("states.txt");
        std::fs::write(&file, body).map_err(|e| e.to_string())?;
        let file = file.to_str().unwrap().to_owned();
        let mut args = vec!["tree", "lookup"];
        args.extend_from_slice(&map_args);
        args.push(&file);
        let run = run_binary(&args, LOOKUPS.as_bytes());
        if run.code == Some(0) {
            let answers = run.stdout.lines().count();
            if answers != LOOKUPS.lines().count() {
                return Err(format!(
                    "{answers} answers to {} lines: {run:?}",
                    LOOKUPS.lines().count()
                ));
            }
        }
        run
    } else {
        let mut args = vec!["tree", "encode"];
        args.extend_from_slice(&map_args);
        run_binary(&args, body)
    };
    Ok(run)
}

fn check_states(input: &[u8]) -> Verdict {
    let run = run_states(input)?;
    // clap refuses bad arguments with exit 2 and its own usage text.
    if run.code == Some(2) && run.stderr.contains("error:") && !run.stderr.contains("panicked") {
        return Ok("exit 2 (clap)".into());
    }
    run.ended_cleanly()
}

#[test]
fn mutated_tree_states_files_are_answered_or_refused() {
    fuzz(
        "tree_states",
        300,
        &state_seeds(),
        mutate_states_case,
        Arc::new(check_states),
        |b| run_states(b).is_ok_and(|run| run.code == Some(0)),
    );
}
