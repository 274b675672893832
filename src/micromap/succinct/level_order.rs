//! "level-order": a LOUDS-like layout with a bounded look-up, O(depth) with O(1) rank per
//! level and no scan (the talk's "Future Work: need a different (succinct) tree").
//!
//! ## Layout
//!
//! The same quadtree as the talk's, its nodes numbered in **level order** (depth by depth,
//! curve order within a depth: `p = 0` is the root). Three things are not stored: the node
//! bits of the deepest level (always leaves, as in [`super::compact`]), and those of the `k`
//! **complete top levels** (depths `0..k` where every node is internal: their bits are all
//! ones, so a 4-bit header `k` replaces them, and the walk jumps straight to depth `k`). A
//! leading flag bit selects the raw array when the tree (directory included) would be no
//! smaller.
//!
//! ```text
//! bit 0 | 1..5 | 5 ..                          | ..                    | ..                         |
//! | 0   | k    | node bits of depths k..L-1,   | leaf values, level    | rank directory, 64 bits    |
//! |     |      | level order, 1 = internal     | order, b bits each    | per 256 node bits (n > 64) |
//! | 1   | raw: state i at bits 1 + i·b .. 1 + (i+1)·b                                            |
//! ```
//!
//! Bit order as in [`super::bits`] (LSB first; `k` LSB first); directory entries as in
//! [`super::bits::RankDirectory`].
//!
//! Number the stored nodes `q = 0..n` (node `j` of depth `k` is `q = j`) and let `rank1(q)`
//! count the internal stored nodes before `q`. Every internal node before `q` has its four
//! children before `q`'s, so the children of internal node `q` are `q' = 4^k + 4·rank1(q) +
//! 0..=3` (the LOUDS rule `1 + 4·rank1(p)` in global numbering `p = q + (4^k - 1) / 3`). A
//! stored leaf `q` holds value `q - rank1(q)`; a node `q >= n` (depth `L`, no bit) holds
//! value `q - ones`, `ones` = internal stored nodes.
//!
//! Size: `1 + min(raw, 4 + n + leaves·b + 64·ceil(n / 256))`, the directory term 0 when
//! `n <= 64`: never more than `raw + 1`. The directory costs 25 % of the node bits; skipping
//! the complete levels wins back `(4^k - 1) / 3 - 4` bits.
//!
//! ## Look-up
//!
//! ```text
//! q = index >> 2(L - k)
//! for depth in k..L: r = rank1(q); if bit(q) == 0 { return value(q - r) }; q = 4^k + 4r + digit(depth)
//! return value(q - ones)
//! ```
//!
//! At most `L - k` iterations of one word load, one directory load and one popcount: the
//! bounded look-up, no scan. Measured on a 2-core Xeon (blobby 4-state maps, release,
//! `benches/succinct.rs`): ~40 ns per `(u, v)` look-up at levels 6, 8 and 10 alike, against
//! ~11 ns for the raw array (both include the exact index): ~3.5x. At the default x86-64
//! target `count_ones` is a ~12-instruction SWAR sequence on the walk's critical path; with
//! `-C target-cpu=native` (hardware `popcnt`) it measured ~33 ns against ~17 ns, 1.95x. The
//! rest is the walk's data-dependent exit (about one mispredicted branch per look-up when
//! leaf depths vary). Build: O(4^L), ~30 µs at level 8.
//!
//! ## `tree encode` listing
//!
//! `tree` = the flag bit, `k` (4 bits) and the stored node bits in level order (`1` alone for
//! the raw fallback); `values` = the leaf states in level order (all states for the raw
//! fallback). The directory is not listed but `bits` counts it.

use crate::micromap::index::Level;
use crate::micromap::state::{Format, OpacityState};

use super::bits::{BitVec, RankDirectory};
use super::error::SuccinctError;
use super::pyramid::{Pyramid, check_states};
use super::stepper::digit;
use super::trace::{LeafRead, Read, Trace, TraceStep};
use super::tree::{Listing, OpacityTree, TreeStats, mask_index, raw_bits, state_at};

/// One triangle's micromap in the level-order layout (module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LevelOrder {
    level: Level,
    format: Format,
    form: Form,
}

#[derive(Clone, Debug, PartialEq, Eq)]
enum Form {
    /// The raw fallback: the states, without the flag.
    Raw(BitVec),
    Tree(Tree),
}

#[derive(Clone, Debug, PartialEq, Eq)]
struct Tree {
    /// Complete top levels `k`: every node of depths `0..k` is internal.
    full: u32,
    /// `4^k`: where the children numbering starts.
    base: usize,
    /// Node bits, level order, depths `k..L`.
    nodes: BitVec,
    dir: RankDirectory,
    /// Internal nodes.
    ones: usize,
    /// Leaf values, level order.
    values: BitVec,
    /// Leaves.
    leaves: u64,
    /// The deepest leaf.
    depth: u32,
}

impl Tree {
    fn bits(&self) -> u64 {
        FULL_BITS as u64 + (self.nodes.len() + self.values.len()) as u64 + self.dir.bits()
    }

    /// `(4^k - 1) / 3`: the implicit nodes, for global level-order numbers.
    fn implicit(&self) -> usize {
        (self.base - 1) / 3
    }
}

/// Width of the complete-levels header `k`.
const FULL_BITS: u32 = 4;

impl LevelOrder {
    /// The layout's name.
    pub const NAME: &'static str = "level-order";

    /// Builds the level-order tree of `states`, or the raw fallback when the tree (with its
    /// directory) is no smaller. O(4^L).
    pub fn build(
        states: &[OpacityState],
        level: Level,
        format: Format,
    ) -> Result<LevelOrder, SuccinctError> {
        check_states(states, level, format)?;
        Self::from_pyramid(&Pyramid::build(states, level), states, level, format)
    }

    /// [`build`](Self::build) from the map's [`Pyramid`] and its states (checked; the raw
    /// fallback reads them). O(nodes), or O(4^L) for the raw fallback.
    pub fn from_pyramid(
        pyramid: &Pyramid,
        states: &[OpacityState],
        level: Level,
        format: Format,
    ) -> Result<LevelOrder, SuccinctError> {
        let b = format.bits_per_state();
        let full = (0..level.get())
            .take_while(|&d| (0..1u32 << (2 * d)).all(|i| pyramid.node(d, i).is_none()))
            .count() as u32;
        let mut nodes = BitVec::new();
        let mut values = BitVec::new();
        let (mut leaves, mut depth) = (0u64, 0u32);
        pyramid.level_order(|d, _, node| {
            if d >= full && d < level.get() {
                nodes.push(node.is_none());
            }
            if let Some(s) = node {
                values.push_bits(s.bits() as u64, b);
                leaves += 1;
                depth = d;
            }
        });
        let tree = Tree {
            full,
            base: 1 << (2 * full),
            dir: RankDirectory::build(&nodes),
            ones: nodes.count_ones(),
            nodes,
            values,
            leaves,
            depth,
        };
        let form = if tree.bits() >= raw_bits(level, format) {
            let mut raw = BitVec::with_capacity(raw_bits(level, format) as usize);
            for s in states {
                raw.push_bits(s.bits() as u64, b);
            }
            Form::Raw(raw)
        } else {
            Form::Tree(tree)
        };
        Ok(LevelOrder {
            level,
            format,
            form,
        })
    }

    /// Loads a serialized tree, checking it: a flag bit, then either exactly `4^L · b` raw
    /// bits, or node bits for every level below `L` (level `d + 1` has four nodes per internal
    /// node of level `d`), one value per leaf, and a directory equal to the one the node bits
    /// give, with nothing after it. O(bits).
    pub fn from_bits(
        bits: BitVec,
        level: Level,
        format: Format,
    ) -> Result<LevelOrder, SuccinctError> {
        let truncated = |what| SuccinctError::Truncated {
            layout: Self::NAME,
            what,
            got: bits.len() as u64,
        };
        let exact_end = |expected: u64| {
            let got = bits.len() as u64;
            if got < expected {
                Err(truncated(if expected == 1 + raw_bits(level, format) {
                    "raw states"
                } else {
                    "directory"
                }))
            } else if got > expected {
                Err(SuccinctError::TrailingBits {
                    layout: Self::NAME,
                    expected,
                    got,
                })
            } else {
                Ok(())
            }
        };
        let b = format.bits_per_state();
        let raw_flag = bits.get(0).ok_or_else(|| truncated("flag bit"))?;
        if raw_flag {
            exact_end(1 + raw_bits(level, format))?;
            return Ok(LevelOrder {
                level,
                format,
                form: Form::Raw(bits.slice(1, bits.len())),
            });
        }
        let full = bits
            .get_bits(1, FULL_BITS)
            .ok_or_else(|| truncated("header"))? as u32;
        if full > level.get() {
            return Err(SuccinctError::TooManyFullLevels {
                full,
                level: level.get(),
            });
        }
        let start = 1 + FULL_BITS as usize;
        let (mut pos, mut count) = (start, 1usize << (2 * full));
        let (mut ones, mut leaves, mut depth) = (0usize, 0u64, 0u32);
        for d in full..level.get() {
            if count == 0 {
                break;
            }
            if pos + count > bits.len() {
                return Err(truncated("node bits"));
            }
            let internal = bits.count_ones_in(pos, pos + count);
            if internal < count {
                depth = d;
            }
            leaves += (count - internal) as u64;
            ones += internal;
            pos += count;
            count = 4 * internal;
        }
        if count > 0 {
            // The deepest level (or the root of a level-0 map): leaves without bits.
            leaves += count as u64;
            depth = level.get();
        }
        let values_end = pos + leaves as usize * b as usize;
        if values_end > bits.len() {
            return Err(truncated("values"));
        }
        let nodes = bits.slice(start, pos);
        let entries = RankDirectory::entry_count(nodes.len());
        exact_end(values_end as u64 + 64 * entries as u64)?;
        let dir = RankDirectory::from_entries(
            (0..entries)
                .map(|k| bits.bits_at(values_end + 64 * k, 64))
                .collect(),
        );
        dir.check(&nodes)?;
        Ok(LevelOrder {
            level,
            format,
            form: Form::Tree(Tree {
                full,
                base: 1 << (2 * full),
                values: bits.slice(pos, values_end),
                nodes,
                dir,
                ones,
                leaves,
                depth,
            }),
        })
    }

    /// Whether the raw array is stored instead of a tree.
    pub fn is_raw(&self) -> bool {
        matches!(self.form, Form::Raw(_))
    }

    /// The rank directory's size in bits (0 for the raw fallback or a tree of at most 64
    /// node bits).
    pub fn directory_bits(&self) -> u64 {
        match &self.form {
            Form::Raw(_) => 0,
            Form::Tree(t) => t.dir.bits(),
        }
    }
}

impl OpacityTree for LevelOrder {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn level(&self) -> Level {
        self.level
    }

    fn format(&self) -> Format {
        self.format
    }

    fn bits(&self) -> u64 {
        1 + match &self.form {
            Form::Raw(r) => r.len() as u64,
            Form::Tree(t) => t.bits(),
        }
    }

    #[inline]
    fn lookup_index(&self, micro: u32) -> OpacityState {
        let b = self.format.bits_per_state();
        let micro = mask_index(micro, self.level);
        let tree = match &self.form {
            Form::Raw(r) => return state_at(r, micro as usize * b as usize, b),
            Form::Tree(t) => t,
        };
        let l = self.level.get();
        let words = tree.nodes.words();
        // `shift` = 2·(L - depth): the digit at `depth` is `(micro >> (shift - 2)) & 3`.
        let mut shift = 2 * (l - tree.full);
        let mut q = (micro >> shift) as usize;
        let value = loop {
            if shift == 0 {
                break q - tree.ones;
            }
            let word = words[q / 64];
            let r = tree.dir.rank1_in_word(word, q);
            if (word >> (q % 64)) & 1 == 0 {
                break q - r;
            }
            shift -= 2;
            q = tree.base + 4 * r + ((micro >> shift) & 3) as usize;
        };
        state_at(&tree.values, value * b as usize, b)
    }

    fn trace_index(&self, micro: u32) -> Trace {
        let b = self.format.bits_per_state();
        let micro = mask_index(micro, self.level);
        let tree = match &self.form {
            Form::Raw(r) => {
                return Trace {
                    layout: Self::NAME,
                    index: micro,
                    steps: Vec::new(),
                    leaf: LeafRead {
                        depth: self.level.get(),
                        node_bit: None,
                        value_index: micro as u64,
                        value_position: 1 + micro as u64 * b as u64,
                        value_width: b,
                        state: state_at(r, micro as usize * b as usize, b),
                    },
                };
            }
            Form::Tree(t) => t,
        };
        let l = self.level.get();
        let nodes_start = 1 + FULL_BITS as u64;
        let values_start = nodes_start + tree.nodes.len() as u64;
        let dir_start = values_start + tree.values.len() as u64;
        let implicit = tree.implicit();
        let mut steps = Vec::new();
        // The complete top levels: internal by the header, nothing read.
        let mut j = 0usize;
        for depth in 0..tree.full {
            let p = (((1usize << (2 * depth)) - 1) / 3) + j;
            let c = digit(micro, depth, self.level);
            j = 4 * j + c as usize;
            steps.push(TraceStep {
                depth,
                t: p as u64,
                d: p as u64,
                digit: c,
                reads: Vec::new(),
                t_after: (1 + 4 * p + c as usize) as u64,
                d_after: p as u64,
            });
        }
        let mut q = j;
        let mut depth = tree.full;
        let (value, node_bit) = loop {
            if depth == l {
                break (q - tree.ones, None);
            }
            let r = tree.dir.rank1(&tree.nodes, q);
            if !tree.nodes.bit(q) {
                break (q - r, Some(nodes_start + q as u64));
            }
            let mut reads = vec![Read {
                position: nodes_start + q as u64,
                width: 1,
                value: 1,
            }];
            let block = q / RankDirectory::BLOCK_BITS;
            if let Some(&entry) = tree.dir.entries().get(block) {
                reads.push(Read {
                    position: dir_start + 64 * block as u64,
                    width: 64,
                    value: entry,
                });
            }
            let c = digit(micro, depth, self.level);
            let child = tree.base + 4 * r + c as usize;
            steps.push(TraceStep {
                depth,
                t: (implicit + q) as u64,
                d: (implicit + r) as u64,
                digit: c,
                reads,
                t_after: (implicit + child) as u64,
                d_after: (implicit + r) as u64,
            });
            q = child;
            depth += 1;
        };
        Trace {
            layout: Self::NAME,
            index: micro,
            steps,
            leaf: LeafRead {
                depth,
                node_bit,
                value_index: value as u64,
                value_position: values_start + (value * b as usize) as u64,
                value_width: b,
                state: state_at(&tree.values, value * b as usize, b),
            },
        }
    }

    fn validate(&self) -> Result<TreeStats, SuccinctError> {
        let reloaded = LevelOrder::from_bits(self.to_bits(), self.level, self.format)?;
        assert_eq!(
            &reloaded, self,
            "a built level-order tree reloads to itself"
        );
        let b = self.format.bits_per_state() as u64;
        Ok(match &self.form {
            Form::Raw(r) => TreeStats::new(
                Self::NAME,
                self.level,
                self.format,
                true,
                (
                    0,
                    self.level.micro_triangle_count() as u64,
                    self.level.get(),
                ),
                1,
                0,
                r.len() as u64,
                0,
            ),
            Form::Tree(t) => TreeStats::new(
                Self::NAME,
                self.level,
                self.format,
                false,
                (t.implicit() as u64 + t.ones as u64, t.leaves, t.depth),
                1 + FULL_BITS as u64,
                t.nodes.len() as u64,
                t.leaves * b,
                t.dir.bits(),
            ),
        })
    }

    fn to_bits(&self) -> BitVec {
        let mut out = BitVec::with_capacity(self.bits() as usize);
        match &self.form {
            Form::Raw(r) => {
                out.push(true);
                out.extend_from(r);
            }
            Form::Tree(t) => {
                out.push(false);
                out.push_bits(t.full as u64, FULL_BITS);
                out.extend_from(&t.nodes);
                out.extend_from(&t.values);
                for &e in t.dir.entries() {
                    out.push_bits(e, 64);
                }
            }
        }
        out
    }

    /// `tree`: the flag bit, `k` (4 bits, LSB first), then the stored node bits in level
    /// order. `values`: the leaf states in level order, or every state for the raw fallback.
    fn listing(&self) -> Listing {
        let b = self.format.bits_per_state();
        let mut tree = BitVec::new();
        let values = match &self.form {
            Form::Raw(r) => {
                tree.push(true);
                r
            }
            Form::Tree(t) => {
                tree.push(false);
                tree.push_bits(t.full as u64, FULL_BITS);
                tree.extend_from(&t.nodes);
                &t.values
            }
        };
        Listing {
            tree,
            values: (0..values.len() / b as usize)
                .map(|k| state_at(values, k * b as usize, b))
                .collect(),
        }
    }

    fn states(&self) -> Vec<OpacityState> {
        let b = self.format.bits_per_state() as usize;
        let count = self.level.micro_triangle_count() as usize;
        let tree = match &self.form {
            Form::Raw(r) => {
                return (0..count).map(|i| state_at(r, i * b, b as u32)).collect();
            }
            Form::Tree(t) => t,
        };
        let l = self.level.get();
        let mut out = vec![OpacityState::Transparent; count];
        // Curve indices of the current depth's nodes, in level order.
        let mut current: Vec<usize> = (0..tree.base).collect();
        let (mut p, mut value) = (0usize, 0usize);
        for d in tree.full..=l {
            let mut next = Vec::new();
            for &i in &current {
                let internal = d < l && tree.nodes.bit(p);
                p += 1;
                if internal {
                    next.extend((0..4).map(|c| 4 * i + c));
                } else {
                    let span = 1usize << (2 * (l - d));
                    let s = state_at(&tree.values, value * b, b as u32);
                    out[i * span..(i + 1) * span].fill(s);
                    value += 1;
                }
            }
            current = next;
        }
        out
    }
}
