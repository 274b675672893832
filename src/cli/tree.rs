//! `ommscope tree`: the succinct trees of one map, for scripts (a contract other tools call).
//!
//! - `tree encode --level L [--format 2|4] [--layout NAME]` reads one line of state digits
//!   from stdin (`0` transparent, `1` opaque, `2` unknown-transparent, `3` unknown-opaque;
//!   exactly `4^L` of them in index order; whitespace between digits is ignored; `--format 2`
//!   takes only `0`/`1`) and prints three lines: `tree BITS` (0/1 characters), `values
//!   DIGITS`, `bits N`. For the talk's layout (the default) `tree` is the node bits in
//!   preorder, `values` the leaf states in preorder, and `N` = node bits + values at 1 or 2
//!   bits each, no header. For the other layouts, see each layout's "`tree encode` listing"
//!   docs in `ommscope::micromap::succinct`; a lossy layout prints its compact listing and a
//!   `note:` line about what it changed on stderr.
//! - `tree lookup --level L [--format 2|4] [--layout NAME] [--trace] STATES_FILE` reads the
//!   states (same one-line format) from the file, then `U V` lines from stdin, and prints one
//!   state digit per line found through the tree, or `error: REASON` for a bad line, and
//!   keeps going (exit 0). With `--trace`, each answer is preceded by its `step ...` lines
//!   and a `leaf ...` line (`ommscope::micromap::succinct::Trace`'s display). STATES_FILE must
//!   be a regular file (not a device, FIFO or socket) of at most [`STATES_FILE_LIMIT`] bytes.
//!
//! A wrong state count or a bad digit is an error on stderr and a non-zero exit.

use std::io::{self, BufRead, BufWriter, Read, Write};

/// The most bytes `tree encode` reads for its states line: 4^12 digits and slack for spaces.
const STATES_LINE_LIMIT: u64 = 64 << 20;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use ommscope::micromap::index::Level;
use ommscope::micromap::state::{Format, OpacityState};
use ommscope::micromap::succinct::{Layout, OpacityTree};

/// The arguments of `ommscope tree`.
#[derive(Debug, clap::Args)]
pub struct TreeArgs {
    #[command(subcommand)]
    command: TreeCommand,
}

#[derive(Debug, clap::Subcommand)]
enum TreeCommand {
    /// Reads one line of state digits from stdin and prints the tree's bits, values and size.
    Encode(EncodeArgs),
    /// Builds the tree of STATES_FILE, then answers `U V` lines from stdin through it.
    Lookup(LookupArgs),
}

/// What both subcommands take.
#[derive(Debug, clap::Args)]
struct MapArgs {
    /// Subdivision level, 0..=12.
    #[arg(long)]
    level: Level,
    /// 2 (states 0/1) or 4 (states 0..=3).
    #[arg(long, default_value = "4", value_parser = parse_format)]
    format: Format,
    /// talk, compact, level-order, dag, child-rank, unknown:N or majority:N (N = the most
    /// micro-triangles the lossy collapse may make unknown / wrong).
    #[arg(long, default_value = "talk")]
    layout: Layout,
}

#[derive(Debug, clap::Args)]
struct EncodeArgs {
    #[command(flatten)]
    map: MapArgs,
}

#[derive(Debug, clap::Args)]
struct LookupArgs {
    #[command(flatten)]
    map: MapArgs,
    /// Also print each step of every look-up.
    #[arg(long)]
    trace: bool,
    /// A regular file holding one line of state digits (at most 64 MiB: a level-12 map's
    /// 16 777 216 digits with room for whitespace).
    states_file: PathBuf,
}

/// The most bytes `tree lookup` reads from its states file: 64 MiB, four bytes for each of a
/// level-12 map's 4¹² digits (whitespace between digits is allowed).
pub const STATES_FILE_LIMIT: u64 = 64 << 20;

fn parse_format(s: &str) -> Result<Format, String> {
    match s {
        "2" => Ok(Format::TwoState),
        "4" => Ok(Format::FourState),
        _ => Err(format!("format '{s}' is neither 2 nor 4")),
    }
}

/// Parses a line of state digits for `level` and `format`.
fn parse_states(line: &str, level: Level, format: Format) -> Result<Vec<OpacityState>> {
    let mut states = Vec::with_capacity(line.len());
    for (column, c) in line.chars().enumerate() {
        if c.is_whitespace() {
            continue;
        }
        match OpacityState::from_digit(c) {
            Some(s) if format.holds(s) => states.push(s),
            _ => {
                let allowed = match format {
                    Format::TwoState => "0 or 1 (2-state)",
                    Format::FourState => "0, 1, 2 or 3",
                };
                bail!(
                    "bad state '{c}' at character {}: a state is {allowed}",
                    column + 1
                );
            }
        }
    }
    let expected = level.micro_triangle_count() as usize;
    if states.len() != expected {
        bail!(
            "a level-{level} map has {expected} states, got {}",
            states.len()
        );
    }
    Ok(states)
}

/// Runs `ommscope tree`.
pub fn run(args: TreeArgs) -> Result<ExitCode> {
    match args.command {
        TreeCommand::Encode(a) => encode(a),
        TreeCommand::Lookup(a) => lookup(a),
    }
}

fn encode(args: EncodeArgs) -> Result<ExitCode> {
    let MapArgs {
        level,
        format,
        layout,
    } = args.map;
    let mut line = String::new();
    // One line of at most 4^12 digits (and its end): bounded, so an endless input ends here.
    io::stdin()
        .lock()
        .take(STATES_LINE_LIMIT)
        .read_line(&mut line)
        .context("reading the states from standard input")?;
    if line.len() as u64 >= STATES_LINE_LIMIT {
        anyhow::bail!("the states line on standard input is longer than {STATES_LINE_LIMIT} bytes");
    }
    let states = parse_states(&line, level, format)?;
    let tree = layout.build(&states, level, format)?;
    let listing = tree.listing();
    let values: String = listing.values.iter().map(|s| s.digit()).collect();
    let mut out = io::stdout().lock();
    writeln!(out, "tree {}", listing.tree)?;
    writeln!(out, "values {values}")?;
    writeln!(out, "bits {}", tree.bits())?;
    if let Some(r) = tree.lossy_report() {
        eprintln!(
            "note: {} collapses; {} micro-triangles made unknown, {} made wrong, {} relabelled; {} bits saved of {}",
            r.collapses,
            r.made_unknown,
            r.made_wrong,
            r.relabelled,
            r.saved_bits(),
            r.original_bits
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// One `U V` line to a state (and its trace), or the reason it has none.
fn lookup_line(line: &str, tree: &impl OpacityTree, trace: bool) -> Result<String, String> {
    let fields: Vec<&str> = line.split_whitespace().collect();
    let [u, v] = fields[..] else {
        return Err(format!(
            "expected two numbers `U V`, got {} field(s)",
            fields.len()
        ));
    };
    let u: f32 = u.parse().map_err(|_| format!("u '{u}' is not a number"))?;
    let v: f32 = v.parse().map_err(|_| format!("v '{v}' is not a number"))?;
    if trace {
        let t = tree.trace(u, v).map_err(|e| e.to_string())?;
        Ok(format!("{t}\n{}", t.state().digit()))
    } else {
        let s = tree.lookup(u, v).map_err(|e| e.to_string())?;
        Ok(s.digit().to_string())
    }
}

fn lookup(args: LookupArgs) -> Result<ExitCode> {
    let MapArgs {
        level,
        format,
        layout,
    } = args.map;
    let bytes = ommscope::scene::load::read_regular_file(&args.states_file, STATES_FILE_LIMIT)
        .with_context(|| format!("reading {}", args.states_file.display()))?;
    let text = String::from_utf8(bytes)
        .with_context(|| format!("reading {}: not UTF-8 text", args.states_file.display()))?;
    let first = text.lines().next().unwrap_or("");
    let states = parse_states(first, level, format)
        .with_context(|| format!("in {}", args.states_file.display()))?;
    let tree = layout.build(&states, level, format)?;
    let mut out = BufWriter::new(io::stdout().lock());
    super::lines::for_each_line(io::stdin().lock(), |line| {
        let written = match line
            .and_then(|line| lookup_line(line, &tree, args.trace).map_err(|e| e.to_string()))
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
