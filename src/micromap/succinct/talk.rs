//! The talk's succinct tree, exactly as on the slides ("Tree Construction", "Look-up
//! Algorithm — 1/2").
//!
//! ## Layout
//!
//! A quadtree over the bird-curve hierarchy: the root is the whole triangle, the children of
//! node `i` at depth `d` are nodes `4i + 0..=3` at depth `d + 1`, and a node whose
//! micro-triangles all share one state is a leaf (so a uniform triangle is one leaf).
//!
//! ```text
//! bit 0                      tree_len                      tree_len + leaves·b
//! | node bits, preorder       | leaf values, preorder, b bits each |
//! | 1 = internal, 0 = leaf    | b = 1 (2-state) or 2 (4-state)     |
//! ```
//!
//! Bit order: [`super::bits`] (bit `k` in word `k / 64` at bit `k % 64`, LSB first; a
//! 2-bit value's low bit first). Example, level 1, states `0 1 2 3`: node bits `1 0000`,
//! values `00 10 01 11` (LSB first), 5 + 8 = 13 bits.
//!
//! Size: `nodes + leaves·b` bits, `nodes = 4·internal + 1`, `leaves = 3·internal + 1`.
//! Nothing else is stored: `tree_len` is found by parsing (the preorder stream is
//! self-delimiting), and level and format come from the triangle's descriptor. Worst case
//! (every quad mixed, the talk's "Degenerate Trees", `0 1 2 3` repeated): `(4^(L+1) - 1) / 3`
//! node bits on top of the raw `4^L · b`, 1.67x raw at 4-state.
//!
//! ## Look-up
//!
//! ```text
//! t = 0, d = 0
//! loop: if tree_bit(t): t += 1; c = step(); (t, d) = bitscan(tree_len, c, t, d)
//!       else: return opacity_value(tree_len, d)
//! bitscan: while t < tree_len && c > 0 { if tree_bit(t) c += 4 else d += 1; t += 1; c -= 1 }
//! ```
//!
//! `step()` is a [`DigitStepper`] ([`ExactStepper`] for `(u, v)`, interleaved with the walk).
//! Cost: O(nodes before the leaf in preorder) bit reads: the bitscan skips whole preceding
//! sibling subtrees bit by bit, so a look-up in a large tree reads thousands of bits
//! (measured on a 2-core Xeon, release, blobby 4-state maps: ~0.6 µs per `(u, v)` look-up at
//! level 6, ~2.2 µs at level 8, ~9 µs at level 10, against ~11 ns for the raw array; see
//! `benches/succinct.rs`). Build: O(4^L), ~45 µs at level 8.

use crate::micromap::index::{IndexError, Level, check_point, exact};
use crate::micromap::state::{Format, OpacityState};

use super::bits::BitVec;
use super::error::SuccinctError;
use super::preorder::{self, Shape};
use super::pyramid::{Pyramid, check_states};
use super::stepper::{DigitStepper, ExactStepper, IndexDigits};
use super::trace::{LeafRead, Read, Trace, TraceStep};
use super::tree::{Listing, OpacityTree, TreeStats, mask_index, state_at};

/// One triangle's micromap in the talk's layout (module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Talk {
    level: Level,
    format: Format,
    bits: BitVec,
    shape: Shape,
}

impl Talk {
    /// The layout's name.
    pub const NAME: &'static str = "talk";

    /// Builds the tree of `states` (one per micro-triangle, curve order). O(4^L).
    pub fn build(
        states: &[OpacityState],
        level: Level,
        format: Format,
    ) -> Result<Talk, SuccinctError> {
        check_states(states, level, format)?;
        Self::from_pyramid(&Pyramid::build(states, level), level, format)
    }

    /// [`build`](Self::build) from the map's [`Pyramid`] (made with the same level and
    /// format). O(nodes).
    pub fn from_pyramid(
        pyramid: &Pyramid,
        level: Level,
        format: Format,
    ) -> Result<Talk, SuccinctError> {
        let mut bits = BitVec::new();
        preorder::write(pyramid, level, format, false, &mut bits);
        Talk::from_bits(bits, level, format)
    }

    /// Loads a serialized tree, checking it: the node bits must close (every internal node's
    /// four subtrees present), no internal node at depth `level`, and exactly one value per
    /// leaf after them. O(bits).
    pub fn from_bits(bits: BitVec, level: Level, format: Format) -> Result<Talk, SuccinctError> {
        let shape = preorder::check(&bits, 0, level, false, Self::NAME)?;
        preorder::check_values(&bits, &shape, format, Self::NAME)?;
        Ok(Talk {
            level,
            format,
            bits,
            shape,
        })
    }

    /// `tree_len`: the number of node bits.
    pub fn tree_len(&self) -> usize {
        self.shape.end
    }

    /// The slides' `tree_bit(t)`: node bit `t`, false past `tree_len`.
    #[inline]
    pub fn tree_bit(&self, t: usize) -> bool {
        t < self.shape.end && self.bits.bit(t)
    }

    /// The slides' `opacity_value(tree_len, d)`: the `d`-th leaf's state (`d < leaves`).
    #[inline]
    pub fn opacity_value(&self, d: usize) -> OpacityState {
        let b = self.format.bits_per_state();
        state_at(&self.bits, self.shape.end + d * b as usize, b)
    }

    /// The slides' `bitscan`: skips `c` subtrees from node bit `t`, counting the leaves passed
    /// into `d`. O(bits skipped).
    #[inline]
    pub fn bitscan(&self, c: u32, mut t: usize, mut d: usize) -> (usize, usize) {
        let tree_len = self.shape.end;
        let mut c = c as usize;
        while t < tree_len && c > 0 {
            if self.bits.bit(t) {
                c += 4;
            } else {
                d += 1;
            }
            t += 1;
            c -= 1;
        }
        (t, d)
    }

    /// The slides' look-up with any digit source.
    #[inline]
    pub fn lookup_with(&self, step: &mut impl DigitStepper) -> OpacityState {
        let (mut t, mut d) = (0usize, 0usize);
        loop {
            if self.tree_bit(t) {
                t += 1;
                let c = step.next_digit();
                (t, d) = self.bitscan(c, t, d);
            } else {
                return self.opacity_value(d);
            }
        }
    }

    /// The look-up recorded step by step.
    pub fn trace_with(&self, index: u32, step: &mut impl DigitStepper) -> Trace {
        let b = self.format.bits_per_state();
        let tree_len = self.shape.end;
        let (mut t, mut d) = (0usize, 0usize);
        let mut steps = Vec::new();
        loop {
            if !self.tree_bit(t) {
                return Trace {
                    layout: Self::NAME,
                    index,
                    leaf: LeafRead {
                        depth: steps.len() as u32,
                        node_bit: Some(t as u64),
                        value_index: d as u64,
                        value_position: (tree_len + d * b as usize) as u64,
                        value_width: b,
                        state: self.opacity_value(d),
                    },
                    steps,
                };
            }
            let (t0, d0) = (t, d);
            t += 1;
            let digit = step.next_digit();
            let mut reads = Vec::new();
            let mut c = digit as usize;
            while t < tree_len && c > 0 {
                let internal = self.bits.bit(t);
                reads.push(Read {
                    position: t as u64,
                    width: 1,
                    value: internal as u64,
                });
                if internal {
                    c += 4;
                } else {
                    d += 1;
                }
                t += 1;
                c -= 1;
            }
            steps.push(TraceStep {
                depth: steps.len() as u32,
                t: t0 as u64,
                d: d0 as u64,
                digit,
                reads,
                t_after: t as u64,
                d_after: d as u64,
            });
        }
    }
}

impl OpacityTree for Talk {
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
        self.bits.len() as u64
    }

    fn lookup_index(&self, micro: u32) -> OpacityState {
        self.lookup_with(&mut IndexDigits::new(micro, self.level))
    }

    /// The talk's interleaved look-up: one [`ExactStepper`] step per internal node.
    fn lookup_unchecked(&self, u: f32, v: f32) -> OpacityState {
        self.lookup_with(&mut ExactStepper::new(u, v, self.level))
    }

    fn trace_index(&self, micro: u32) -> Trace {
        let micro = mask_index(micro, self.level);
        self.trace_with(micro, &mut IndexDigits::new(micro, self.level))
    }

    /// The interleaved look-up recorded: [`ExactStepper`] digits.
    fn trace(&self, u: f32, v: f32) -> Result<Trace, IndexError> {
        check_point(u, v)?;
        let index = exact::uv2index(u, v, self.level);
        Ok(self.trace_with(index, &mut ExactStepper::new(u, v, self.level)))
    }

    fn validate(&self) -> Result<TreeStats, SuccinctError> {
        let shape = preorder::check(&self.bits, 0, self.level, false, Self::NAME)?;
        preorder::check_values(&self.bits, &shape, self.format, Self::NAME)?;
        assert_eq!(
            shape, self.shape,
            "a built talk tree re-parses to its own shape"
        );
        Ok(TreeStats::new(
            Self::NAME,
            self.level,
            self.format,
            false,
            (shape.internal, shape.leaves, shape.depth),
            0,
            shape.end as u64,
            shape.leaves * self.format.bits_per_state() as u64,
            0,
        ))
    }

    fn to_bits(&self) -> BitVec {
        self.bits.clone()
    }

    /// `tree`: the node bits, preorder. `values`: the leaf states, preorder.
    fn listing(&self) -> Listing {
        Listing {
            tree: self.bits.prefix(self.shape.end),
            values: (0..self.shape.leaves as usize)
                .map(|d| self.opacity_value(d))
                .collect(),
        }
    }

    fn states(&self) -> Vec<OpacityState> {
        preorder::decode(&self.bits, 0, &self.shape, self.level, self.format, false)
    }
}
