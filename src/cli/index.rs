//! `ommscope index`: one point for people, or a stream of `U V` lines for scripts.

use std::io::{self, BufWriter, Write};
use std::process::ExitCode;

use anyhow::{Context, Result};
use ommscope::micromap::index::{self, Level, MicroTriangle, Variant, uv2index};

#[derive(Debug, clap::Args)]
pub struct IndexArgs {
    /// Subdivision level, 0..=12.
    #[arg(long)]
    level: Level,
    /// Which computation: exact (default), discrete (the Vulkan reference code in f32) or
    /// recursive (the talk's function 2 in f32).
    #[arg(long, default_value = "exact")]
    variant: Variant,
    /// The point's u. With U and V, prints the point's index, micro-triangle and path; without,
    /// reads `U V` lines from standard input and prints one index (or `error: REASON`) per line.
    #[arg(allow_negative_numbers = true, requires = "v")]
    u: Option<String>,
    /// The point's v.
    #[arg(allow_negative_numbers = true)]
    v: Option<String>,
}

fn parse_coordinate(name: &str, text: &str) -> Result<f32, String> {
    text.parse::<f32>()
        .map_err(|_| format!("{name} '{text}' is not a number"))
}

/// One input line to an index, or the reason it has none.
fn index_line(line: &str, variant: Variant, level: Level) -> Result<u32, String> {
    let fields: Vec<&str> = line.split_whitespace().collect();
    let [u, v] = fields[..] else {
        return Err(format!(
            "expected two numbers `U V`, got {} field(s)",
            fields.len()
        ));
    };
    let u = parse_coordinate("u", u)?;
    let v = parse_coordinate("v", v)?;
    uv2index(variant, u, v, level).map_err(|e| e.to_string())
}

pub fn run(args: IndexArgs) -> Result<ExitCode> {
    match (&args.u, &args.v) {
        (Some(u), Some(v)) => one_point(u, v, args.variant, args.level),
        _ => stream(args.variant, args.level),
    }
}

fn stream(variant: Variant, level: Level) -> Result<ExitCode> {
    let mut out = BufWriter::new(io::stdout().lock());
    super::lines::for_each_line(io::stdin().lock(), |line| {
        let written = match line
            .and_then(|line| index_line(line, variant, level).map_err(|e| e.to_string()))
        {
            Ok(answer) => writeln!(out, "{answer}"),
            Err(reason) => writeln!(out, "error: {reason}"),
        };
        // A failed write: the reader went away (a closed pipe), so stop quietly.
        written.is_ok()
    })
    .context("reading standard input")?;
    let _ = out.flush();
    Ok(ExitCode::SUCCESS)
}

fn one_point(u: &str, v: &str, variant: Variant, level: Level) -> Result<ExitCode> {
    let parsed = parse_coordinate("u", u).and_then(|u| Ok((u, parse_coordinate("v", v)?)));
    let (u, v) = match parsed {
        Ok(p) => p,
        Err(reason) => {
            eprintln!("error: {reason}");
            return Ok(ExitCode::FAILURE);
        }
    };
    let i = match uv2index(variant, u, v, level) {
        Ok(i) => i,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::FAILURE);
        }
    };
    let mut out = String::new();
    // Build the text first and write it once, so a closed pipe (`| head`) is not a panic.
    macro_rules! outln {
        ($o:expr, $($t:tt)*) => {{ $o.push_str(&format!($($t)*)); $o.push('\n'); }};
    }
    let tri = MicroTriangle::from_index(i, level)?;
    let n = level.segments();
    let w = 1.0f64 - u as f64 - v as f64;
    outln!(out, "point           u = {u:?}  v = {v:?}  w = {w:?}");
    outln!(
        out,
        "level           {level} ({} micro-triangles)",
        level.micro_triangle_count()
    );
    outln!(out, "variant         {variant}");
    outln!(out, "index           {i}");
    let corners: Vec<String> = tri
        .corners
        .iter()
        .map(|c| format!("({}, {})/{n}", c[0], c[1]))
        .collect();
    outln!(
        out,
        "micro-triangle  {}, corners {}",
        if tri.upright { "upright" } else { "inverted" },
        corners.join(" ")
    );
    let path = index::path_of_centroid(&tri);
    let letters: String = path.iter().map(|s| s.child.letter()).collect();
    outln!(
        out,
        "path            {}",
        if letters.is_empty() {
            "(level 0: the whole triangle)".into()
        } else {
            letters
        }
    );
    for (depth, step) in path.iter().enumerate() {
        let flags = match (step.mflip, step.tflip) {
            (false, false) => "",
            (true, false) => "  (mflip)",
            (false, true) => "  (tflip)",
            (true, true) => "  (mflip, tflip)",
        };
        outln!(
            out,
            "  level {:>2}: {} digit {}{flags}",
            depth + 1,
            step.child.letter(),
            step.digit
        );
    }
    let _ = io::stdout().lock().write_all(out.as_bytes());
    Ok(ExitCode::SUCCESS)
}
