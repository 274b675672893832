//! Checkpoints of the size-only bake (`stats --sizes-only --checkpoint DIR`,
//! `scene::size_checkpoint`): a bake stopped and resumed counts what one uninterrupted run
//! counts, whatever the thread counts; what a killed checkpoint appended is dropped; a
//! damaged or foreign checkpoint is refused with its file named, and left as it was.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use ommscope::micromap::bake::{LevelChoice, Mode};
use ommscope::micromap::index::Level;
use ommscope::micromap::state::Format;
use ommscope::scene::bake::BakeSettings;
use ommscope::scene::generate::varied_forest_glb;
use ommscope::scene::size_bake::{SizeBake, SizeBakeError, SizeBakeOptions, bake_sizes_with};
use ommscope::scene::size_checkpoint::{Checkpointing, Saved};
use ommscope::scene::{Scene, load};

/// A change to a checkpoint's state and its files' bytes (nodes, maps).
type Edit = dyn Fn(&mut Saved, &mut Vec<u8>, &mut Vec<u8>);

/// Distinct maps sampled, as `eval --scale --layouts` does for its look-up timings.
const SAMPLE: usize = 8;

fn forest() -> Scene {
    load::load_slice(&varied_forest_glb(60, 8, 5).unwrap(), None, "varied").unwrap()
}

fn settings(level: u32) -> BakeSettings {
    BakeSettings {
        level: LevelChoice::Fixed(Level::new(level).unwrap()),
        format: Format::FourState,
        mode: Mode::Exact,
        ..BakeSettings::default()
    }
}

/// A checkpoint in `dir` after every batch.
fn every_batch(dir: &Path) -> SizeBakeOptions {
    SizeBakeOptions {
        sample: SAMPLE,
        checkpoint: Some(Checkpointing {
            dir: dir.to_owned(),
            every: Duration::ZERO,
        }),
    }
}

/// The size-only bake in a pool of `threads`, cancelled once `stop_after` inputs are counted.
fn bake(
    scene: &Scene,
    settings: &BakeSettings,
    options: &SizeBakeOptions,
    threads: usize,
    stop_after: Option<usize>,
) -> Result<SizeBake, SizeBakeError> {
    let cancel = AtomicBool::new(false);
    let progress = |done: usize, _total: usize| {
        if stop_after.is_some_and(|stop| done >= stop) {
            cancel.store(true, Ordering::Relaxed);
        }
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| bake_sizes_with(scene, settings, options, &progress, &cancel))
}

fn assert_same_counts(got: &SizeBake, want: &SizeBake, what: &str) {
    assert_eq!(got.layouts, want.layouts, "{what}: layout bytes");
    assert_eq!(got.unique_micromaps, want.unique_micromaps, "{what}");
    assert_eq!(got.special_triangles, want.special_triangles, "{what}");
    assert_eq!(got.map_triangles, want.map_triangles, "{what}");
    assert_eq!(got.levels, want.levels, "{what}");
    assert_eq!(got.dag_scene_nodes, want.dag_scene_nodes, "{what}");
    assert_eq!(got.sample, want.sample, "{what}: the sampled maps");
}

/// A fresh folder for the test `tag`'s checkpoint.
fn fresh_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "ommscope-size-checkpoint-{tag}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Appends `junk` bytes to `file`, as a checkpoint killed before its state.json would.
fn append_junk(file: &Path, junk: usize) {
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new().append(true).open(file).unwrap();
    f.write_all(&vec![0xA5; junk]).unwrap();
}

#[test]
fn a_bake_stopped_and_resumed_counts_what_one_run_counts() {
    let scene = forest();
    let settings = settings(6);
    let plain = SizeBakeOptions {
        sample: SAMPLE,
        checkpoint: None,
    };
    let whole = bake(&scene, &settings, &plain, 1, None).unwrap();
    assert!(
        whole.unique_micromaps > 60,
        "{} maps",
        whole.unique_micromaps
    );
    assert_eq!(whole.sample.maps.len(), SAMPLE);

    let dir = fresh_dir("resume");
    let options = every_batch(&dir);
    // Stopped after the first batch of two threads (32 inputs), then after 60 inputs.
    let done = match bake(&scene, &settings, &options, 2, Some(1)) {
        Err(SizeBakeError::Cancelled { done, total }) => {
            assert!(done > 0 && done < total, "stopped at {done} of {total}");
            done
        }
        other => panic!("expected a cancelled bake, got {other:?}"),
    };
    let state: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("state.json")).unwrap()).unwrap();
    assert_eq!(state["done"], done);
    let second = match bake(&scene, &settings, &options, 1, Some(done + 1)) {
        Err(SizeBakeError::Cancelled { done: second, .. }) => second,
        other => panic!("expected a cancelled bake, got {other:?}"),
    };
    assert!(
        second > done,
        "the second run went on from {done} to {second}"
    );
    // What a checkpoint killed between its appends and its state.json leaves.
    append_junk(&dir.join("nodes.bin"), 40);
    append_junk(&dir.join("maps.bin"), 12);

    // Resumed on another thread count (other batches), to the end.
    let resumed = bake(&scene, &settings, &options, 2, None).unwrap();
    assert_same_counts(&resumed, &whole, "resumed");
    assert_eq!(resumed.resumed_from, Some(second));
    assert_eq!(resumed.runs, 3);

    // The finished checkpoint: the counts again, no new run.
    let again = bake(&scene, &settings, &options, 1, None).unwrap();
    assert_same_counts(&again, &whole, "finished");
    assert_eq!(again.resumed_from, Some(whole.distinct_inputs));
    assert_eq!(again.runs, 3);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_damaged_or_foreign_checkpoint_is_refused_with_its_file_named() {
    let scene = forest();
    let settings = settings(5);
    let dir = fresh_dir("damaged");
    let options = every_batch(&dir);
    assert!(matches!(
        bake(&scene, &settings, &options, 2, Some(40)),
        Err(SizeBakeError::Cancelled { .. })
    ));
    let files = ["state.json", "nodes.bin", "maps.bin"];
    let intact: Vec<Vec<u8>> = files
        .iter()
        .map(|f| std::fs::read(dir.join(f)).unwrap())
        .collect();
    let restore = || {
        for (f, bytes) in files.iter().zip(&intact) {
            std::fs::write(dir.join(f), bytes).unwrap();
        }
    };
    let refusal = |what: &str| match bake(&scene, &settings, &options, 1, None) {
        Err(e @ SizeBakeError::Checkpoint(_)) => e.to_string(),
        other => panic!("{what}: expected a refused checkpoint, got {other:?}"),
    };

    // Cut short by one record.
    let nodes = &intact[1];
    std::fs::write(dir.join("nodes.bin"), &nodes[..nodes.len() - 16]).unwrap();
    let e = refusal("short nodes");
    assert!(e.contains("nodes.bin") && e.contains("cut short"), "{e}");
    restore();

    // One byte changed.
    let mut maps = intact[2].clone();
    maps[3] ^= 1;
    std::fs::write(dir.join("maps.bin"), &maps).unwrap();
    let e = refusal("changed maps");
    assert!(e.contains("maps.bin") && e.contains("CRC-32"), "{e}");
    restore();

    // state.json changed by hand: fewer inputs done (they would be counted twice).
    let mut state: serde_json::Value = serde_json::from_slice(&intact[0]).unwrap();
    state["done"] = serde_json::json!(state["done"].as_u64().unwrap() - 8);
    std::fs::write(dir.join("state.json"), state.to_string()).unwrap();
    let e = refusal("lowered done");
    assert!(
        e.contains("state.json") && e.contains("it was changed"),
        "{e}"
    );
    restore();

    // Damage that a state.json with matching CRCs would let through. `edit` changes the
    // files' records and the state, then makes every CRC match again.
    let edit = |change: &Edit| {
        let mut saved: Saved = serde_json::from_slice(&intact[0]).unwrap();
        let (mut nodes, mut maps) = (intact[1].clone(), intact[2].clone());
        change(&mut saved, &mut nodes, &mut maps);
        saved.nodes_crc = crc32fast::hash(&nodes[..saved.nodes as usize * 16]);
        saved.maps_crc = crc32fast::hash(&maps[..saved.maps as usize * 8]);
        saved.state_crc = saved.computed_crc();
        std::fs::write(dir.join("state.json"), serde_json::to_vec(&saved).unwrap()).unwrap();
        std::fs::write(dir.join("nodes.bin"), nodes).unwrap();
        std::fs::write(dir.join("maps.bin"), maps).unwrap();
    };
    // A sampled input past the inputs done (baking it again would index past the inputs).
    edit(&|s, _, _| s.sampled_inputs = vec![0, 1_000_000]);
    let e = refusal("sampled input");
    assert!(
        e.contains("state.json") && e.contains("input 1000000"),
        "{e}"
    );
    restore();
    // Sampled inputs out of order, or more than the sample.
    edit(&|s, _, _| s.sampled_inputs = vec![3, 2]);
    let e = refusal("sampled order");
    assert!(e.contains("increasing order"), "{e}");
    restore();
    edit(&|s, _, _| s.sampled_inputs = (0..=SAMPLE).collect());
    let e = refusal("sampled count");
    assert!(e.contains("increasing order"), "{e}");
    restore();
    // A node twice in the table: maps through either would not be known by their root.
    edit(&|_, nodes, _| {
        let second: Vec<u8> = nodes[32..48].to_vec();
        nodes[80..96].copy_from_slice(&second);
    });
    let e = refusal("repeated node");
    assert!(
        e.contains("nodes.bin") && e.contains("repeats node 2"),
        "{e}"
    );
    restore();
    // A map whose root is past the table.
    edit(&|_, _, maps| maps[4..8].copy_from_slice(&u32::MAX.to_le_bytes()));
    let e = refusal("map root");
    assert!(e.contains("maps.bin") && e.contains("map 0"), "{e}");
    restore();

    std::fs::write(dir.join("state.json"), b"{\"done\": 3").unwrap();
    let e = refusal("broken state");
    assert!(
        e.contains("state.json") && e.contains("not a size-bake checkpoint"),
        "{e}"
    );
    restore();

    // Another level, and another scene, with the intact checkpoint.
    let other =
        |scene: &Scene, settings: &BakeSettings| match bake(scene, settings, &options, 1, None) {
            Err(e @ SizeBakeError::Checkpoint(_)) => e.to_string(),
            other => panic!("expected a foreign checkpoint, got {other:?}"),
        };
    let e = other(&scene, &self::settings(6));
    assert!(
        e.contains("was made for") && e.contains("Fixed(Level(5))"),
        "{e}"
    );
    let smaller = load::load_slice(&varied_forest_glb(30, 8, 5).unwrap(), None, "varied").unwrap();
    let e = other(&smaller, &settings);
    assert!(e.contains("was made for"), "{e}");
    // The same triangles and textures under another cutoff, or another wrap mode: other maps.
    let masked = scene
        .materials
        .iter()
        .position(|m| matches!(m.alpha_mode, ommscope::scene::AlphaMode::Mask { .. }))
        .unwrap();
    let mut cutoff = scene.clone();
    cutoff.materials[masked].alpha_mode = ommscope::scene::AlphaMode::Mask { cutoff: 0.25 };
    assert!(other(&cutoff, &settings).contains("was made for"));
    let mut wrap = scene.clone();
    let binding = wrap.materials[masked].base_color_texture.as_mut().unwrap();
    binding.sampler.wrap_s = match binding.sampler.wrap_s {
        ommscope::micromap::alpha::Wrap::MirroredRepeat => ommscope::micromap::alpha::Wrap::Repeat,
        _ => ommscope::micromap::alpha::Wrap::MirroredRepeat,
    };
    assert!(other(&wrap, &settings).contains("was made for"));

    // Nothing was lost: every refusal left the checkpoint as it was, and it resumes.
    for (f, bytes) in files.iter().zip(&intact) {
        assert_eq!(&std::fs::read(dir.join(f)).unwrap(), bytes, "{f}");
    }
    let resumed = bake(&scene, &settings, &options, 1, None).unwrap();
    let plain = SizeBakeOptions {
        sample: SAMPLE,
        checkpoint: None,
    };
    assert_same_counts(
        &resumed,
        &bake(&scene, &settings, &plain, 2, None).unwrap(),
        "resumed",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `stats --sizes-only --checkpoint DIR`: the second run reads the finished checkpoint back
/// (the same JSON counts, `resumed_from` every input); the flag needs `--sizes-only`.
#[test]
fn the_stats_command_keeps_and_reads_back_its_checkpoint() {
    use crate::cli::{json_of, ommscope};
    let dir = fresh_dir("cli");
    let dir_arg = dir.to_str().unwrap();
    let args = [
        "stats",
        "builtin",
        "--sizes-only",
        "--json",
        "--checkpoint",
        dir_arg,
    ];
    let first = json_of(&ommscope(&args));
    assert_eq!(first["runs"], 1);
    assert!(first["resumed_from"].is_null(), "{first}");
    assert!(dir.join("state.json").is_file());
    let second = json_of(&ommscope(&args));
    assert_eq!(second["resumed_from"], first["distinct_inputs"]);
    assert_eq!(second["layouts"], first["layouts"]);
    assert_eq!(second["unique_micromaps"], first["unique_micromaps"]);
    assert_eq!(
        second["seconds"], first["seconds"],
        "the bake's own time, not the read's"
    );
    let refused = ommscope(&["stats", "builtin", "--checkpoint", dir_arg]);
    assert!(!refused.status.success());
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("--sizes-only"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}
