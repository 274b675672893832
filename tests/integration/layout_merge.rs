//! `eval --scale --layouts --merge` (`eval::layout_merge`): the stored reports of several runs
//! make one report, table and plots; a later run's point replaces an earlier one's; reports
//! of other forests or another machine, a broken or future report, and an output over an input
//! are refused with the file named.

use std::path::{Path, PathBuf};

use ommscope::eval::EvalError;
use ommscope::eval::layout_merge::{check_not_an_input, merge_reports, read_report};
use ommscope::eval::layout_scale::{
    LayoutScaleFailure, LayoutScaleOptions, LayoutScaleReport, run_layout_scale, table,
    write_layout_scale_outputs,
};
use ommscope::micromap::bake::LevelChoice;
use ommscope::micromap::index::Level;
use ommscope::micromap::state::Format;

fn run(cards: &[usize], threads: &[usize]) -> LayoutScaleReport {
    let options = LayoutScaleOptions {
        cards: cards.to_vec(),
        levels: vec![LevelChoice::Fixed(Level::new(4).unwrap())],
        variety: Some(8),
        seed: 2,
        threads: threads.to_vec(),
        format: Format::FourState,
        checkpoint: None,
    };
    run_layout_scale(&options, &|_| {}).unwrap()
}

fn fresh_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "ommscope-layout-merge-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes `report` as `DIR/NAME/layout_scale.json`, as a run does.
fn store(dir: &Path, name: &str, report: &LayoutScaleReport) -> PathBuf {
    let sub = dir.join(name);
    std::fs::create_dir_all(&sub).unwrap();
    write_layout_scale_outputs(report, &sub).unwrap();
    sub.join("layout_scale.json")
}

fn key(r: &LayoutScaleReport) -> Vec<(usize, String, usize)> {
    r.points
        .iter()
        .map(|p| (p.cards, p.level.clone(), p.threads))
        .collect()
}

#[test]
fn reports_merge_into_one_table_with_the_later_point_kept() {
    let mut a = run(&[20], &[1, 2]);
    let mut b = run(&[40, 20], &[2]);
    // A point that failed in both runs is listed once, with the later run's error; one that
    // failed in a but was measured in b is not listed.
    let failed = |cards: usize, threads: usize, error: &str| LayoutScaleFailure {
        cards,
        level: "4".to_owned(),
        threads,
        error: error.to_owned(),
    };
    a.failures = vec![failed(99, 1, "first"), failed(40, 2, "then measured")];
    b.failures = vec![failed(99, 1, "second")];
    let dir = fresh_dir("merge");
    let (pa, pb) = (store(&dir, "a", &a), store(&dir, "b", &b));
    let merged = merge_reports(&[
        (pa.clone(), read_report(&pa).unwrap()),
        (pb.clone(), read_report(&pb).unwrap()),
    ])
    .unwrap();
    let m = &merged.report;
    assert_eq!(
        key(m),
        [
            (20, "4".into(), 1),
            (20, "4".into(), 2),
            (40, "4".into(), 2)
        ],
        "sorted by cards, level, threads"
    );
    assert_eq!(merged.replaced.len(), 1, "{:?}", merged.replaced);
    let r = &merged.replaced[0];
    assert_eq!((r.cards, r.threads), (20, 2));
    assert_eq!((&r.kept, &r.dropped), (&pb, &pa));
    // The kept point is b's, read back whole.
    let from_b = b.points.iter().find(|p| p.cards == 20).unwrap();
    assert_eq!(format!("{:?}", m.points[1]), format!("{from_b:?}"));
    assert_eq!(format!("{:?}", m.points[0]), format!("{:?}", a.points[0]));
    assert_eq!(m.options.cards, [20, 40]);
    assert_eq!(m.options.threads, [1, 2]);
    assert!(m.options.checkpoint.is_none());
    assert_eq!(m.failures.len(), 1, "{:?}", m.failures);
    assert_eq!(
        (m.failures[0].cards, m.failures[0].error.as_str()),
        (99, "second")
    );
    assert!((m.seconds - (a.seconds + b.seconds)).abs() < 1e-9);
    assert_eq!(m.merged_from, [pa.clone(), pb.clone()]);
    // One memory row and one look-up row per forest, 40 cards included though it has no
    // one-thread point; both thread counts' times on the 20-card row.
    let text = table(m);
    assert_eq!(text.matches("\n| 40 |").count(), 2, "{text}");
    assert_eq!(text.matches("\n| 20 |").count(), 2, "{text}");
    let row20 = text.lines().find(|l| l.starts_with("| 20 |")).unwrap();
    assert!(
        row20.contains(" (1), ") && row20.contains(" (2) |"),
        "{row20}"
    );
    // Written like a run's outputs, and read back as a report.
    let out = dir.join("merged");
    std::fs::create_dir_all(&out).unwrap();
    let written = write_layout_scale_outputs(m, &out).unwrap();
    assert_eq!(written.len(), 4);
    assert_eq!(
        key(&read_report(&out.join("layout_scale.json")).unwrap()),
        key(m)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn reports_of_other_forests_or_machines_and_broken_ones_are_refused_by_name() {
    let a = run(&[20], &[1]);
    let dir = fresh_dir("refuse");
    let pa = store(&dir, "a", &a);
    let refused = |b: LayoutScaleReport, what: &str| {
        let pb = dir.join(format!("{what}.json"));
        let err = merge_reports(&[(pa.clone(), a.clone()), (pb.clone(), b)]).unwrap_err();
        let text = err.to_string();
        assert!(
            matches!(err, EvalError::Report { ref path, .. } if path == &pb),
            "{text}"
        );
        assert!(text.contains(what), "{text}");
    };
    let mut other = a.clone();
    other.options.variety = Some(9);
    refused(other, "variety 9");
    let mut other = a.clone();
    other.options.seed = 3;
    refused(other, "seed 3");
    let mut other = a.clone();
    other.machine = "another machine".to_owned();
    refused(other, "another machine");
    let mut other = a.clone();
    other.points[0].layouts.pop();
    refused(other, "layouts are");
    // Two automatic levels of other rules.
    let mut with_auto = a.clone();
    with_auto.options.levels.push(LevelChoice::default());
    let mut other_auto = a.clone();
    other_auto.options.levels.push(LevelChoice::Auto {
        scale: 3.0,
        max: Level::MAX,
    });
    let err = merge_reports(&[(pa.clone(), with_auto), (dir.join("b.json"), other_auto)])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("b.json") && err.contains("automatic level"),
        "{err}"
    );
    assert!(merge_reports(&[]).is_err(), "nothing to merge");

    // A report from before checkpoints and failures (no `bake_runs`, no `failures`) is read,
    // as one run without failures.
    let mut old: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&pa).unwrap()).unwrap();
    old.as_object_mut().unwrap().remove("failures");
    for p in old["points"].as_array_mut().unwrap() {
        p.as_object_mut().unwrap().remove("bake_runs");
    }
    let po = dir.join("old.json");
    std::fs::write(&po, old.to_string()).unwrap();
    let read = read_report(&po).unwrap();
    assert_eq!(read.points[0].bake_runs, 1);
    assert!(read.failures.is_empty());

    // Broken: not JSON, not a report, a level past 12, no file.
    let broken = |name: &str, text: &str, says: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        let err = read_report(&p).unwrap_err().to_string();
        assert!(err.contains(name) && err.contains(says), "{err}");
    };
    broken(
        "cut.json",
        &old.to_string()[..100],
        "not an `eval --scale --layouts` report",
    );
    broken("other.json", "{\"frames\": 3}", "missing field");
    let mut future = old.clone();
    future["options"]["levels"] = serde_json::json!([{ "Fixed": 13 }]);
    broken("level13.json", &future.to_string(), "13");
    let err = read_report(&dir.join("none.json")).unwrap_err().to_string();
    assert!(
        err.contains("none.json") && err.contains("cannot read it"),
        "{err}"
    );

    // An output folder holding one of the inputs is refused before anything is written.
    let err = check_not_an_input(&dir.join("a"), std::slice::from_ref(&pa)).unwrap_err();
    assert!(err.to_string().contains("would write over it"), "{err}");
    check_not_an_input(&dir.join("elsewhere"), &[pa]).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The command: merges, prints what it replaced and the table, writes the outputs; refuses
/// to write over an input (leaving it as it was) and to mix merging with measuring.
#[test]
fn the_merge_command_writes_the_merged_report_and_keeps_its_inputs() {
    use crate::cli::ommscope;
    let dir = fresh_dir("cli");
    let (pa, pb) = (
        store(&dir, "a", &run(&[20], &[1, 2])),
        store(&dir, "b", &run(&[20], &[2])),
    );
    let out = dir.join("merged");
    let list = format!("{},{}", pa.display(), pb.display());
    let merge_into = |out: &Path| {
        ommscope(&[
            "eval",
            "--scale",
            "--layouts",
            "--merge",
            &list,
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let run = merge_into(&out);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        stdout.contains("20 cards, level 4, 2 thread(s): from"),
        "{stdout}"
    );
    assert!(stdout.contains("2 points of 2 reports"), "{stdout}");
    assert_eq!(
        read_report(&out.join("layout_scale.json"))
            .unwrap()
            .points
            .len(),
        2
    );

    let before = std::fs::read(&pa).unwrap();
    let run = merge_into(&dir.join("a"));
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("would write over it"));
    assert_eq!(
        std::fs::read(&pa).unwrap(),
        before,
        "the input is as it was"
    );

    let run = ommscope(&[
        "eval",
        "--scale",
        "--layouts",
        "--merge",
        &list,
        "--cards",
        "5",
    ]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("cannot be used with"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every merged report in `docs/scale` (one per machine) is the merge of the runs it lists:
/// merged again from them, the same report, so the memory tables and the curves in
/// `docs/scale.md` are what the stored runs say.
#[test]
fn the_documented_merges_are_the_merges_of_the_runs_they_list() {
    let mut merges = 0;
    let mut level10_at_1e6 = None;
    for entry in std::fs::read_dir("docs/scale").unwrap() {
        let stored = entry.unwrap().path().join("layout_scale.json");
        if !stored.is_file() {
            continue;
        }
        let merged = read_report(&stored).unwrap();
        if merged.merged_from.is_empty() {
            continue;
        }
        merges += 1;
        let reports: Vec<_> = merged
            .merged_from
            .iter()
            .map(|p| (p.clone(), read_report(p).unwrap()))
            .collect();
        let again = merge_reports(&reports).unwrap().report;
        assert_eq!(
            serde_json::to_value(&again).unwrap(),
            serde_json::to_value(&merged).unwrap(),
            "{}",
            stored.display()
        );
        if let Some(top) = merged
            .points
            .iter()
            .find(|p| p.cards == 1_000_000 && p.level == "10")
        {
            level10_at_1e6 =
                Some(top.bytes("raw").unwrap() as f64 / top.bytes("dag-scene").unwrap() as f64);
        }
    }
    assert!(merges >= 2, "{merges} merged reports in docs/scale");
    // The largest forest at level 10 is there, with its ratio against raw + reuse.
    let ratio = level10_at_1e6.expect("a merge with 10^6 cards at level 10");
    assert!(ratio >= 30.0, "dag-scene {ratio:.1}x raw + reuse");
}
