//! A scene's maps in one dag and its bytes per layout, against per-map encodings.

use ommscope::micromap::index::Level;
use ommscope::micromap::micromaps::{Micromaps, MicromapsBuilder, OmmIndex};
use ommscope::micromap::raw::RawMicromap;
use ommscope::micromap::state::{Format, OpacityState};
use ommscope::micromap::succinct::{Layout, OpacityTree, SceneDag, samples, scene_sizes};

/// 30 triangles over 10 distinct maps of levels 3..=6 (some repeated, some uniform), one of
/// them a copy of a quarter of another (so subtrees repeat across maps).
fn scene() -> Micromaps {
    let mut b = MicromapsBuilder::new();
    let mut triangle = 0;
    for k in 0..10u64 {
        let level = Level::new(3 + (k % 4) as u32).unwrap();
        let states = if k == 9 {
            // The first quarter of map 1 (level 4) is a level-3 map: its subtree is shared.
            samples::blobby(Level::new(4).unwrap(), Format::FourState, 2.0, 1)[..64].to_vec()
        } else if k == 8 {
            samples::uniform(level, OpacityState::Opaque)
        } else {
            samples::blobby(level, Format::FourState, 2.0, k)
        };
        let level = if k == 9 {
            Level::new(3).unwrap()
        } else {
            level
        };
        let raw = RawMicromap::from_states(&states, level, Format::FourState).unwrap();
        for _ in 0..3 {
            b.add(triangle, level, &raw);
            triangle += 1;
        }
    }
    b.finish()
}

#[test]
fn the_scene_dag_answers_every_map_and_shares_across_maps() {
    let maps = scene();
    let dag = SceneDag::build(&maps).unwrap();
    assert_eq!(dag.map_count(), maps.maps.len());
    for (m, raw) in maps.maps.iter().enumerate() {
        let states = raw.states();
        assert_eq!(dag.states(m).unwrap(), states);
        for i in 0..raw.level().micro_triangle_count() {
            assert_eq!(dag.get(m, i), Some(states[i as usize]));
        }
        assert_eq!(dag.get(m, raw.level().micro_triangle_count()), None);
    }
    assert_eq!(dag.get(maps.maps.len(), 0), None);
    let stats = dag.validate().unwrap();
    let separate: usize = maps
        .maps
        .iter()
        .map(|m| {
            let d = ommscope::micromap::succinct::Dag::build(&m.states(), m.level(), m.format())
                .unwrap();
            d.node_count()
        })
        .sum();
    assert!(
        stats.nodes < separate,
        "map 9 is a subtree of map 1: {} vs {separate}",
        stats.nodes
    );
    assert!(stats.nodes as u64 <= stats.tree_nodes);
    assert_eq!(stats.bits, dag.bits());
    assert!(dag.bits_without_reuse(&maps) > dag.bits());
}

#[test]
fn scene_sizes_sum_the_maps_with_and_without_reuse() {
    let maps = scene();
    let rows = scene_sizes(&maps).unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r.layout.as_str()).collect();
    assert_eq!(
        names,
        [
            "raw",
            "talk",
            "compact",
            "level-order",
            "dag",
            "child-rank",
            "dag-scene"
        ]
    );
    assert_eq!(rows[0].bytes, maps.raw_bytes() as u64);
    let lossless = Layout::LOSSLESS.len();
    for (row, layout) in rows[1..=lossless].iter().zip(Layout::LOSSLESS) {
        let mut unique = 0;
        for m in &maps.maps {
            unique += layout
                .build(&m.states(), m.level(), m.format())
                .unwrap()
                .bits()
                .div_ceil(8);
        }
        assert_eq!(row.bytes, unique, "{layout}");
        // Every map here is used by exactly three triangles (the uniform one by none).
        let used = maps
            .entries
            .iter()
            .filter(|e| matches!(e.index, OmmIndex::Map(_)))
            .count();
        assert_eq!(used, 27);
        assert_eq!(row.bytes_without_reuse, 3 * row.bytes, "{layout}");
        assert!(
            row.bytes < rows[0].bytes,
            "{layout} beats raw on blobby maps"
        );
    }
    assert!(
        rows[lossless + 1].bytes <= rows[4].bytes,
        "one dag for the scene is no larger than one per map"
    );
}

#[test]
fn an_empty_scene_has_zero_bytes() {
    let rows = scene_sizes(&Micromaps::default()).unwrap();
    assert!(
        rows.iter()
            .take(1 + Layout::LOSSLESS.len())
            .all(|r| r.bytes == 0 && r.bytes_without_reuse == 0)
    );
    // The dag's 64-bit header remains.
    assert_eq!(
        rows.last().map(|r| (r.layout.as_str(), r.bytes)),
        Some(("dag-scene", 8))
    );
}
