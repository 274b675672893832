//! `ommscope eval --scale --layouts --merge REPORT…`: one table and one set of plots from the
//! `layout_scale.json` of several runs.
//!
//! A memory table of forests from 10³ to 10⁶ cards is many runs (a point of hours is a run of
//! its own, some resumed over sessions from their checkpoints); merging their stored reports
//! makes the table and the curves over all of them something anyone can redraw, from the files
//! in `docs/scale/`, without baking again.
//!
//! Rules, each refused with the file named:
//!
//! - every report is of the **same forests and maps**: the same variety, seed and format (the
//!   bytes depend on them), the same automatic-level rule where two have one, and the same
//!   layouts in the same order (the table's columns);
//! - every report was measured on the **same machine** (its `machine` line): times from another
//!   machine do not belong in one table;
//! - a point (cards, level, threads) given by two reports is taken from the **later** one in
//!   the order given, and listed in [`Merged::replaced`] (a rerun replaces the run it repeats);
//! - a failure is kept only where no report measured that point (the later one where two
//!   failed there);
//! - the merged report's seconds are the sum of the reports' (a merged report merged again
//!   with one of its own inputs would count that run twice: merge the runs, not merges).
//!
//! Points come out in cards, level (fixed levels from the coarsest, then auto), threads order.
//! Cost: O(points²) over the reports' points (tens), after reading each file (under
//! [`MAX_REPORT_BYTES`]).

use std::path::{Path, PathBuf};

use super::EvalError;
use super::layout_scale::{LayoutScaleFailure, LayoutScalePoint, LayoutScaleReport};
use crate::micromap::bake::LevelChoice;

/// The largest report read (a report of a few points is tens of KiB).
pub const MAX_REPORT_BYTES: u64 = 64 << 20;

/// A merged report, and what the merge did. The report lists its inputs
/// ([`LayoutScaleReport::merged_from`]), so a stored merge can be checked against them.
#[derive(Clone, Debug)]
pub struct Merged {
    /// The merged report (its options list every cards, level and thread count of its points;
    /// its seconds are the sum of the reports').
    pub report: LayoutScaleReport,
    /// Each point taken from a later report over an earlier one: (cards, level, threads), the
    /// file it came from and the file it replaced.
    pub replaced: Vec<Replaced>,
}

/// A point given by two reports.
#[derive(Clone, Debug, PartialEq)]
pub struct Replaced {
    /// Leaf cards.
    pub cards: usize,
    /// `auto` or the fixed level.
    pub level: String,
    /// Threads of the bake.
    pub threads: usize,
    /// The report whose point is kept.
    pub kept: PathBuf,
    /// The report whose point is dropped.
    pub dropped: PathBuf,
}

/// Reads one stored report.
pub fn read_report(path: &Path) -> Result<LayoutScaleReport, EvalError> {
    let bad = |why: String| EvalError::Report {
        path: path.to_owned(),
        why,
    };
    let len = std::fs::metadata(path)
        .map_err(|e| bad(format!("cannot read it: {e}")))?
        .len();
    if len > MAX_REPORT_BYTES {
        return Err(bad(format!(
            "{len} bytes, more than a report's {MAX_REPORT_BYTES}"
        )));
    }
    let text = std::fs::read(path).map_err(|e| bad(format!("cannot read it: {e}")))?;
    serde_json::from_slice(&text)
        .map_err(|e| bad(format!("not an `eval --scale --layouts` report: {e}")))
}

/// Merges `reports` (each with the file it was read from) by the rules of the module docs.
pub fn merge_reports(reports: &[(PathBuf, LayoutScaleReport)]) -> Result<Merged, EvalError> {
    let Some((first_path, first)) = reports.first() else {
        return Err(EvalError::Options(
            "--merge needs at least one report".to_owned(),
        ));
    };
    let forest = |r: &LayoutScaleReport| {
        format!(
            "variety {}, seed {}, {:?}",
            r.options
                .variety
                .map_or("none".to_owned(), |v| v.to_string()),
            r.options.seed,
            r.options.format
        )
    };
    let auto = |r: &LayoutScaleReport| {
        r.options
            .levels
            .iter()
            .find(|l| matches!(l, LevelChoice::Auto { .. }))
            .copied()
    };
    let layouts = |r: &LayoutScaleReport| -> Option<Vec<String>> {
        r.points
            .first()
            .map(|p| p.layouts.iter().map(|l| l.layout.clone()).collect())
    };
    for (path, r) in &reports[1..] {
        if forest(r) != forest(first) {
            return Err(EvalError::Report {
                path: path.clone(),
                why: format!(
                    "its forests are {}, those of {} are {}: their bytes do not belong in one table",
                    forest(r),
                    first_path.display(),
                    forest(first)
                ),
            });
        }
        if let (Some(theirs), Some(ours)) = (auto(r), auto(first))
            && theirs != ours
        {
            return Err(EvalError::Report {
                path: path.clone(),
                why: format!(
                    "its automatic level is {theirs:?}, that of {} is {ours:?}",
                    first_path.display()
                ),
            });
        }
        if let (Some(theirs), Some(ours)) = (layouts(r), layouts(first))
            && theirs != ours
        {
            return Err(EvalError::Report {
                path: path.clone(),
                why: format!(
                    "its layouts are {theirs:?}, those of {} are {ours:?}: the table's columns \
                     would not line up",
                    first_path.display()
                ),
            });
        }
        if r.machine != first.machine {
            return Err(EvalError::Report {
                path: path.clone(),
                why: format!(
                    "measured on '{}', {} on '{}': times from another machine do not belong in \
                     one table",
                    r.machine,
                    first_path.display(),
                    first.machine
                ),
            });
        }
    }
    let mut points: Vec<(LayoutScalePoint, &PathBuf)> = Vec::new();
    let mut replaced = Vec::new();
    let mut levels = Vec::new();
    for (path, r) in reports {
        for level in &r.options.levels {
            if !levels.contains(level) {
                levels.push(*level);
            }
        }
        for p in &r.points {
            let same = |q: &LayoutScalePoint| {
                q.cards == p.cards && q.level == p.level && q.threads == p.threads
            };
            if let Some(k) = points.iter().position(|(q, _)| same(q)) {
                replaced.push(Replaced {
                    cards: p.cards,
                    level: p.level.clone(),
                    threads: p.threads,
                    kept: path.clone(),
                    dropped: points[k].1.clone(),
                });
                points[k] = (p.clone(), path);
            } else {
                points.push((p.clone(), path));
            }
        }
    }
    // Fixed levels from the coarsest, then the automatic choice.
    levels.sort_by_key(|l| match l {
        LevelChoice::Fixed(level) => (0, level.get()),
        LevelChoice::Auto { .. } => (1, 0),
    });
    let level_names: Vec<String> = levels.iter().map(super::layout_scale::level_name).collect();
    let level_rank = |name: &str| level_names.iter().position(|l| l == name);
    let mut points: Vec<LayoutScalePoint> = points.into_iter().map(|(p, _)| p).collect();
    points.sort_by_key(|p| (p.cards, level_rank(&p.level), p.threads));
    let mut failures: Vec<LayoutScaleFailure> = Vec::new();
    for (_, r) in reports {
        for f in &r.failures {
            let at = |cards: usize, level: &str, threads: usize| {
                (cards, level, threads) == (f.cards, f.level.as_str(), f.threads)
            };
            if points.iter().any(|p| at(p.cards, &p.level, p.threads)) {
                continue;
            }
            match failures
                .iter_mut()
                .find(|g| at(g.cards, &g.level, g.threads))
            {
                Some(earlier) => *earlier = f.clone(),
                None => failures.push(f.clone()),
            }
        }
    }
    let mut cards: Vec<usize> = points.iter().map(|p| p.cards).collect();
    cards.sort_unstable();
    cards.dedup();
    let mut threads: Vec<usize> = points.iter().map(|p| p.threads).collect();
    threads.sort_unstable();
    threads.dedup();
    let mut options = first.options.clone();
    options.cards = cards;
    options.levels = levels;
    options.threads = threads;
    options.checkpoint = None;
    Ok(Merged {
        report: LayoutScaleReport {
            machine: first.machine.clone(),
            options,
            points,
            failures,
            seconds: reports.iter().map(|(_, r)| r.seconds).sum(),
            merged_from: reports.iter().map(|(p, _)| p.clone()).collect(),
        },
        replaced,
    })
}

/// Refuses an output folder whose `layout_scale.json` is one of `inputs`: the merge would
/// replace a run's own record with the merge of it.
pub fn check_not_an_input(out: &Path, inputs: &[PathBuf]) -> Result<(), EvalError> {
    let target = out.join("layout_scale.json");
    let Ok(target) = target.canonicalize() else {
        return Ok(()); // Not there yet: not an input.
    };
    for input in inputs {
        if input.canonicalize().is_ok_and(|i| i == target) {
            return Err(EvalError::Report {
                path: input.clone(),
                why: format!(
                    "--out {} would write over it: give another folder",
                    out.display()
                ),
            });
        }
    }
    Ok(())
}
