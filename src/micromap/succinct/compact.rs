//! "compact": the talk's tree without the bits it need not store, and never larger than raw
//! (the talk's "Degenerate Trees" and "Future Work: need a different (succinct) tree").
//!
//! Two changes to [`super::talk`]:
//!
//! 1. A node at the deepest level `L` is a single micro-triangle, so it is always a leaf: its
//!    node bit is not stored. In a degenerate tree that is `4^L` of the `(4^(L+1) - 1) / 3`
//!    node bits.
//! 2. If the tree (node bits + values) would take at least the raw packed array's `4^L · b`
//!    bits, the raw array is stored instead. One leading flag bit tells which.
//!
//! ## Layout
//!
//! ```text
//! bit 0   1                                      1 + node bits + leaves·b
//! | 0     | node bits, preorder, depth < L only  | leaf values, preorder, b bits each |
//! | 1     | raw: state of micro-triangle i at bits 1 + i·b .. 1 + (i+1)·b              |
//! ```
//!
//! Bit order as in [`super::bits`] (LSB first). Size: `1 + min(tree, raw)` bits with
//! `tree = (nodes - leaves at depth L) + leaves·b`, so never more than `raw + 1`. Level 0 is
//! always raw (`1 + b` bits: the tree would be the same `b` bits).
//!
//! ## Look-up
//!
//! The talk's walk, with a bitscan that knows each node's depth (a counter per depth, not
//! one): skipping an internal node at depth `L - 1` adds 4 leaves without reading bits. Same
//! O(nodes before the leaf) cost as the talk's with fewer bits read (measured on a 2-core
//! Xeon, blobby 4-state maps, release: ~0.4 µs per `(u, v)` look-up at level 6, ~1.5 µs at
//! level 8, ~7 µs at level 10; the talk's 0.6 / 2.2 / 9 µs); the raw fallback is O(1).
//!
//! ## `tree encode` listing
//!
//! `tree` = the flag bit then the node bits (so `1` alone for the raw fallback); `values` =
//! the leaf states in preorder (all `4^L` states in curve order for the raw fallback).

use crate::micromap::index::Level;
use crate::micromap::state::{Format, OpacityState};

use super::bits::BitVec;
use super::error::SuccinctError;
use super::preorder::{self, Shape};
use super::pyramid::{Pyramid, check_states};
use super::stepper::{DigitStepper, ExactStepper, IndexDigits};
use super::trace::{LeafRead, Read, Trace, TraceStep};
use super::tree::{Listing, OpacityTree, TreeStats, mask_index, raw_bits, state_at};

/// One triangle's micromap in the compact layout (module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Compact {
    level: Level,
    format: Format,
    bits: BitVec,
    /// `None`: the raw fallback.
    shape: Option<Shape>,
}

impl Compact {
    /// The layout's name.
    pub const NAME: &'static str = "compact";

    /// Builds the tree of `states`, or the raw fallback when the tree is no smaller. O(4^L).
    pub fn build(
        states: &[OpacityState],
        level: Level,
        format: Format,
    ) -> Result<Compact, SuccinctError> {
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
    ) -> Result<Compact, SuccinctError> {
        let mut tree = BitVec::new();
        tree.push(false);
        preorder::write(pyramid, level, format, true, &mut tree);
        let bits = if tree.len() as u64 > raw_bits(level, format) {
            let mut raw = BitVec::with_capacity(1 + raw_bits(level, format) as usize);
            raw.push(true);
            for s in states {
                raw.push_bits(s.bits() as u64, format.bits_per_state());
            }
            raw
        } else {
            tree
        };
        Compact::from_bits(bits, level, format)
    }

    /// Loads a serialized tree, checking it: a flag bit, then either exactly `4^L · b` raw
    /// bits, or node bits that close and exactly one value per leaf. O(bits).
    pub fn from_bits(bits: BitVec, level: Level, format: Format) -> Result<Compact, SuccinctError> {
        let shape = Self::check(&bits, level, format)?;
        Ok(Compact {
            level,
            format,
            bits,
            shape,
        })
    }

    fn check(bits: &BitVec, level: Level, format: Format) -> Result<Option<Shape>, SuccinctError> {
        let Some(raw_flag) = bits.get(0) else {
            return Err(SuccinctError::Truncated {
                layout: Self::NAME,
                what: "flag bit",
                got: 0,
            });
        };
        if raw_flag {
            let expected = 1 + raw_bits(level, format);
            let got = bits.len() as u64;
            if got < expected {
                return Err(SuccinctError::Truncated {
                    layout: Self::NAME,
                    what: "raw states",
                    got,
                });
            }
            if got > expected {
                return Err(SuccinctError::TrailingBits {
                    layout: Self::NAME,
                    expected,
                    got,
                });
            }
            return Ok(None);
        }
        let shape = preorder::check(bits, 1, level, true, Self::NAME)?;
        preorder::check_values(bits, &shape, format, Self::NAME)?;
        Ok(Some(shape))
    }

    /// Whether the raw array is stored instead of a tree.
    pub fn is_raw(&self) -> bool {
        self.shape.is_none()
    }

    /// The look-up with any digit source.
    #[inline]
    pub fn lookup_with(
        &self,
        step: &mut impl DigitStepper,
        micro_if_raw: impl FnOnce() -> u32,
    ) -> OpacityState {
        let b = self.format.bits_per_state();
        let Some(shape) = &self.shape else {
            return state_at(&self.bits, 1 + micro_if_raw() as usize * b as usize, b);
        };
        let l = self.level.get();
        let (mut t, mut d) = (1usize, 0usize);
        let mut depth = 0;
        while depth < l && self.bits.bit(t) {
            let c = step.next_digit();
            depth += 1;
            (t, d) = preorder::skip_implicit(&self.bits, self.level, t + 1, d, c, depth, |_, _| {});
        }
        state_at(&self.bits, shape.end + d * b as usize, b)
    }
}

impl OpacityTree for Compact {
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
        let micro = mask_index(micro, self.level);
        self.lookup_with(&mut IndexDigits::new(micro, self.level), || micro)
    }

    /// The interleaved look-up ([`ExactStepper`]); the raw fallback takes the full index.
    fn lookup_unchecked(&self, u: f32, v: f32) -> OpacityState {
        let level = self.level;
        self.lookup_with(&mut ExactStepper::new(u, v, level), || {
            crate::micromap::index::exact::uv2index(u, v, level)
        })
    }

    fn trace_index(&self, micro: u32) -> Trace {
        let micro = mask_index(micro, self.level);
        let b = self.format.bits_per_state();
        let Some(shape) = &self.shape else {
            let value_position = 1 + micro as u64 * b as u64;
            return Trace {
                layout: Self::NAME,
                index: micro,
                steps: Vec::new(),
                leaf: LeafRead {
                    depth: self.level.get(),
                    node_bit: None,
                    value_index: micro as u64,
                    value_position,
                    value_width: b,
                    state: state_at(&self.bits, value_position as usize, b),
                },
            };
        };
        let l = self.level.get();
        let mut digits = IndexDigits::new(micro, self.level);
        let (mut t, mut d) = (1usize, 0usize);
        let mut steps = Vec::new();
        let mut depth = 0;
        while depth < l && self.bits.bit(t) {
            let digit = digits.next_digit();
            let mut reads = Vec::new();
            let (t1, d1) = preorder::skip_implicit(
                &self.bits,
                self.level,
                t + 1,
                d,
                digit,
                depth + 1,
                |p, internal| {
                    reads.push(Read {
                        position: p as u64,
                        width: 1,
                        value: internal as u64,
                    })
                },
            );
            steps.push(TraceStep {
                depth,
                t: t as u64,
                d: d as u64,
                digit,
                reads,
                t_after: t1 as u64,
                d_after: d1 as u64,
            });
            (t, d, depth) = (t1, d1, depth + 1);
        }
        Trace {
            layout: Self::NAME,
            index: micro,
            steps,
            leaf: LeafRead {
                depth,
                node_bit: (depth < l).then_some(t as u64),
                value_index: d as u64,
                value_position: (shape.end + d * b as usize) as u64,
                value_width: b,
                state: state_at(&self.bits, shape.end + d * b as usize, b),
            },
        }
    }

    fn validate(&self) -> Result<TreeStats, SuccinctError> {
        let shape = Self::check(&self.bits, self.level, self.format)?;
        assert_eq!(
            shape, self.shape,
            "a built compact tree re-parses to its own shape"
        );
        let b = self.format.bits_per_state() as u64;
        Ok(match shape {
            None => TreeStats::new(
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
                raw_bits(self.level, self.format),
                0,
            ),
            Some(s) => TreeStats::new(
                Self::NAME,
                self.level,
                self.format,
                false,
                (s.internal, s.leaves, s.depth),
                1,
                s.end as u64 - 1,
                s.leaves * b,
                0,
            ),
        })
    }

    fn to_bits(&self) -> BitVec {
        self.bits.clone()
    }

    /// `tree`: the flag bit, then the node bits (preorder, depth < L). `values`: the leaf
    /// states in preorder, or every state for the raw fallback.
    fn listing(&self) -> Listing {
        match &self.shape {
            None => Listing {
                tree: self.bits.prefix(1),
                values: self.states(),
            },
            Some(s) => {
                let b = self.format.bits_per_state();
                Listing {
                    tree: self.bits.prefix(s.end),
                    values: (0..s.leaves as usize)
                        .map(|d| state_at(&self.bits, s.end + d * b as usize, b))
                        .collect(),
                }
            }
        }
    }

    fn states(&self) -> Vec<OpacityState> {
        let b = self.format.bits_per_state();
        match &self.shape {
            None => (0..self.level.micro_triangle_count() as usize)
                .map(|i| state_at(&self.bits, 1 + i * b as usize, b))
                .collect(),
            Some(s) => preorder::decode(&self.bits, 1, s, self.level, self.format, true),
        }
    }
}
