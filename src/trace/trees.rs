//! The succinct trees of a bake, packed into the blob for the `tree*` methods: one
//! [`GpuTreeEntry`] per map in the map table, then each tree's sections (layout and sizes in
//! [`GpuTreeEntry`]'s docs). The look-ups that read them are `gpu/shaders/tree.wgsl` and
//! their CPU twins in [`super::cpu`].
//!
//! Cost: one tree build per unique map (O(4^L), ~45 µs at level 8) and a copy of its bits.

use super::TraceError;
use super::layout::*;
use crate::micromap::raw::RawMicromap;
use crate::micromap::succinct::{BitVec, ChildRank, Layout, LevelOrder, OpacityTree, Talk};

/// `bits` as blob words: bit `j` at bit `j % 32` of word `j / 32`, `ceil(len / 32)` words.
pub fn bit_words(bits: &BitVec) -> Vec<u32> {
    let n = bits.len().div_ceil(32);
    bits.words()
        .iter()
        .flat_map(|&w| [w as u32, (w >> 32) as u32])
        .take(n)
        .collect()
}

fn offset(blob: &[u32]) -> Result<u32, TraceError> {
    u32::try_from(blob.len()).map_err(|_| TraceError::TooLarge("texels and maps"))
}

fn fits(x: usize) -> Result<u32, TraceError> {
    u32::try_from(x).map_err(|_| TraceError::TooLarge("tree bits"))
}

/// Builds `map`'s tree in `layout` (talk, level-order or child-rank), appends its sections to `blob` and
/// returns its entry. Other layouts are an error.
pub fn pack_tree(
    map: &RawMicromap,
    layout: Layout,
    blob: &mut Vec<u32>,
) -> Result<GpuTreeEntry, TraceError> {
    let states = map.states();
    let (level, format) = (map.level(), map.format());
    let b = format.bits_per_state();
    let bad = |e: crate::micromap::succinct::SuccinctError| TraceError::Tree(e.to_string());
    let mut entry = GpuTreeEntry {
        level: level.get(),
        bits_per_state: b,
        ..GpuTreeEntry::default()
    };
    match layout {
        Layout::Talk => {
            let tree = Talk::build(&states, level, format).map_err(bad)?;
            let bits = tree.to_bits();
            let tree_len = tree.tree_len();
            let nodes = bits.slice(0, tree_len);
            let values = bits.slice(tree_len, bits.len());
            entry.node_bits = fits(tree_len)?;
            entry.ones = fits(nodes.count_ones())?;
            entry.nodes = offset(blob)?;
            blob.extend(bit_words(&nodes));
            entry.values = offset(blob)?;
            blob.extend(bit_words(&values));
        }
        Layout::LevelOrder => {
            let tree = LevelOrder::build(&states, level, format).map_err(bad)?;
            let bits = tree.to_bits();
            if tree.is_raw() {
                entry.flags = TREE_RAW;
                entry.nodes = offset(blob)?;
                entry.values = entry.nodes;
                blob.extend(bit_words(&bits.slice(1, bits.len())));
                return Ok(entry);
            }
            // flag (1 bit), k (4 bits), node bits, values, directory (module docs of
            // `level_order`); `validate` gives the sections' lengths.
            let stats = tree.validate().map_err(bad)?;
            let full = bits.get_bits(1, 4).unwrap_or(0) as u32;
            let start = 5usize;
            let n = stats.node_bits as usize;
            let values_end = start + n + stats.value_bits as usize;
            let nodes = bits.slice(start, start + n);
            entry.flags = full & TREE_FULL_MASK;
            entry.node_bits = fits(n)?;
            entry.ones = fits(nodes.count_ones())?;
            entry.nodes = offset(blob)?;
            blob.extend(bit_words(&nodes));
            entry.values = offset(blob)?;
            blob.extend(bit_words(&bits.slice(start + n, values_end)));
            if stats.directory_bits > 0 {
                entry.directory = offset(blob)?;
                blob.extend(bit_words(&bits.slice(values_end, bits.len())));
            }
        }
        Layout::ChildRank => {
            // Header in the entry, records as words (`GpuTreeEntry`'s docs).
            let tree = ChildRank::build(&states, level, format).map_err(bad)?;
            if let Some(s) = tree.uniform_state() {
                entry.flags = TREE_UNIFORM | ((s.bits() as u32) << TREE_STATE_SHIFT);
            } else if let Some(raw) = tree.raw_states() {
                entry.flags = TREE_RAW;
                entry.values = offset(blob)?;
                blob.extend(bit_words(raw));
            } else {
                let (Some(t), Some(top), Some(records)) =
                    (tree.top_depth(), tree.top_records(), tree.records())
                else {
                    return Err(TraceError::Tree(
                        "child-rank tree without its records".to_owned(),
                    ));
                };
                entry.node_bits = t;
                entry.ones = fits(records.len() - 4)?;
                entry.nodes = offset(blob)?;
                blob.extend_from_slice(top);
                entry.values = offset(blob)?;
                blob.extend_from_slice(records);
            }
        }
        other => {
            return Err(TraceError::Tree(format!(
                "layout {other} has no GPU look-up (talk, level-order and child-rank do)"
            )));
        }
    }
    Ok(entry)
}
