//! Exhaustive checks of the bird curve for levels 0..=8: index and inverse are a bijection,
//! every micro-triangle's centroid and corners map back to a micro-triangle that holds them,
//! and the talk's recursion (in exact integers) walks the same curve as the Vulkan bit tricks.

use std::collections::HashSet;

use ommscope::micromap::index::{
    Level, MicroTriangle, Variant, cell_to_index, exact, path_of_centroid, reference,
};

fn levels_up_to_8() -> impl Iterator<Item = Level> {
    Level::all().take(9)
}

#[test]
fn index_and_inverse_are_a_bijection() {
    for level in levels_up_to_8() {
        let n = level.segments();
        let mut seen = HashSet::new();
        for index in 0..level.micro_triangle_count() {
            let tri = MicroTriangle::from_index(index, level).unwrap();
            let (iu, iv) = tri.cell();
            assert!(
                iu + iv < n,
                "level {level} index {index}: cell ({iu}, {iv}) outside"
            );
            if !tri.upright {
                assert!(
                    iu + iv < n - 1,
                    "inverted micro-triangle on the last diagonal"
                );
            }
            assert_eq!(
                cell_to_index(iu, iv, !tri.upright, level),
                index,
                "level {level}: cell ({iu}, {iv}) upright={} does not map back",
                tri.upright
            );
            assert!(
                seen.insert((iu, iv, tri.upright)),
                "two indices share a cell"
            );
        }
        assert_eq!(seen.len() as u32, level.micro_triangle_count());
        assert!(MicroTriangle::from_index(level.micro_triangle_count(), level).is_err());
    }
}

#[test]
fn centroids_map_back_to_their_micro_triangle_in_every_variant() {
    for level in levels_up_to_8() {
        for index in 0..level.micro_triangle_count() {
            let tri = MicroTriangle::from_index(index, level).unwrap();
            let [cu, cv] = tri.centroid();
            let (u, v) = (cu as f32, cv as f32);
            for variant in Variant::ALL {
                assert_eq!(
                    variant.index_unchecked(u, v, level),
                    index,
                    "{variant} at level {level}: centroid ({u}, {v}) of {index}"
                );
            }
            assert!(tri.contains(u, v));
        }
    }
}

#[test]
fn corners_map_to_a_micro_triangle_that_holds_them() {
    for level in levels_up_to_8() {
        for index in 0..level.micro_triangle_count() {
            let tri = MicroTriangle::from_index(index, level).unwrap();
            for k in 0..3 {
                let [u, v] = tri.corner_uv(k);
                let owner = exact::uv2index(u, v, level);
                let owner_tri = MicroTriangle::from_index(owner, level).unwrap();
                assert!(
                    owner_tri.contains(u, v),
                    "level {level}: corner ({u}, {v}) of {index} went to {owner}"
                );
                assert_eq!(owner, reference::uv2index(u, v, level));
                // A micro-vertex belongs to the upright micro-triangle whose first corner it
                // is, except on the right and top border where none starts there.
                if owner_tri.upright && owner_tri.corners[0] == tri.corners[k] {
                    continue;
                }
                let [a, b] = tri.corners[k];
                assert!(
                    a + b == level.segments(),
                    "vertex ({a}, {b}) not owned by the triangle it starts"
                );
            }
        }
    }
}

#[test]
fn the_talks_recursion_walks_the_vulkan_curve() {
    for level in levels_up_to_8() {
        for index in 0..level.micro_triangle_count() {
            let tri = MicroTriangle::from_index(index, level).unwrap();
            let path = path_of_centroid(&tri);
            assert_eq!(path.len() as u32, level.get());
            let from_digits = path.iter().fold(0u32, |i, s| 4 * i + s.digit);
            assert_eq!(from_digits, index, "level {level}: path digits of {index}");
        }
    }
}

/// A micro-triangle's children from its corners, one by one and all four at once, are those
/// the index decoding gives, at every level up to 8 and on a sample of level 11's (whose
/// children are at 12); level 12 has none.
#[test]
fn children_from_corners_are_the_decoded_children() {
    let check = |parent: MicroTriangle| {
        let down = Level::new(parent.level.get() + 1).unwrap();
        let all = parent.children().expect("children above level 12");
        for c in 0..4 {
            let want = MicroTriangle::from_index(4 * parent.index + c, down).unwrap();
            assert_eq!(parent.child(c), Some(want), "child {c} of {parent:?}");
            assert_eq!(all[c as usize], want, "children()[{c}] of {parent:?}");
        }
        assert_eq!(parent.child(4), None);
    };
    for level in levels_up_to_8() {
        for index in 0..level.micro_triangle_count() {
            check(MicroTriangle::from_index(index, level).unwrap());
        }
    }
    let eleven = Level::new(11).unwrap();
    for index in (0..eleven.micro_triangle_count()).step_by(997) {
        check(MicroTriangle::from_index(index, eleven).unwrap());
    }
    let last = MicroTriangle::from_index(0, Level::MAX).unwrap();
    assert_eq!(last.child(0), None);
    assert_eq!(last.children(), None);
}

#[test]
fn level_12_samples_round_trip() {
    let level = Level::MAX;
    let count = level.micro_triangle_count();
    // A stride coprime to 4^12 visits indices spread over the whole curve.
    for k in 0..20_000u32 {
        let index = k.wrapping_mul(2_654_435_761) % count;
        let tri = MicroTriangle::from_index(index, level).unwrap();
        let (iu, iv) = tri.cell();
        assert_eq!(cell_to_index(iu, iv, !tri.upright, level), index);
        let [cu, cv] = tri.centroid();
        assert_eq!(exact::uv2index(cu as f32, cv as f32, level), index);
        let digits = path_of_centroid(&tri)
            .iter()
            .fold(0, |i, s| 4 * i + s.digit);
        assert_eq!(digits, index);
    }
}

/// Draws the level-`level` grid the way the module docs do: rows from the top, each cell
/// showing its inverted index above the diagonal and its upright index below.
fn ascii_grid(level: Level) -> Vec<String> {
    let n = level.segments();
    let mut index_of = std::collections::HashMap::new();
    for i in 0..level.micro_triangle_count() {
        let t = MicroTriangle::from_index(i, level).unwrap();
        index_of.insert((t.cell(), t.upright), i);
    }
    let mut lines = vec!["*".to_string()];
    for iv in (0..n).rev() {
        let cells = n - iv;
        let mut upper = String::from("|");
        let mut lower = String::from("|");
        for iu in 0..cells {
            let last = iu + 1 == cells;
            upper.push('\\');
            if !last {
                upper.push_str(&format!("{:>2}|", index_of[&((iu, iv), false)]));
            }
            lower.push_str(&format!("{:>2}\\", index_of[&((iu, iv), true)]));
            if !last {
                lower.push('|');
            }
        }
        lines.push(upper);
        lines.push(lower);
        lines.push(format!("*{}", "---*".repeat(cells as usize)));
    }
    lines
}

#[test]
fn the_level_2_picture_in_the_docs_matches_the_code() {
    let docs = include_str!("../../src/micromap/index/mod.rs");
    let doc_lines: Vec<&str> = docs
        .lines()
        .filter_map(|l| l.strip_prefix("//!"))
        .skip_while(|l| !l.contains("level 2 (cell rows"))
        .skip(2)
        .take_while(|l| !l.contains("```"))
        .collect();
    let column = docs
        .lines()
        .find_map(|l| {
            l.strip_prefix("//!")
                .and_then(|l| l.find("level 2 (cell rows"))
        })
        .expect("the docs hold the level-2 picture");
    let right: Vec<String> = doc_lines
        .iter()
        .map(|l| l.get(column..).unwrap_or("").trim_end().to_string())
        .map(|l| {
            l.trim_start_matches("v=1 ")
                .trim_start_matches("1/2 ")
                .to_string()
        })
        .map(|l| l.trim_start().to_string())
        .filter(|l| l.starts_with('*') || l.starts_with('|'))
        .collect();
    let drawn = ascii_grid(Level::new(2).unwrap());
    assert_eq!(
        right, drawn,
        "the picture in micromap/index/mod.rs is stale"
    );
}
