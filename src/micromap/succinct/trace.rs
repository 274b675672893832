//! A look-up as data: each step the walk takes, each bit or field it reads, and where it finds
//! the value. The app's tree view and the CLI's `tree lookup --trace` show it; the tests check
//! that it ends where the look-up does.
//!
//! Every position is a bit offset into the layout's serialized bits (`to_bits()`), so a view
//! can highlight exactly the bits a look-up touched.

use std::fmt;

use crate::micromap::state::OpacityState;

/// One field a step read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Read {
    /// Bit offset in the serialized tree.
    pub position: u64,
    /// Width in bits: 1 for a node bit, 64 for a rank-directory entry, the reference width
    /// for a dag reference.
    pub width: u32,
    /// What it held (for a node bit: 1 internal, 0 leaf).
    pub value: u64,
}

/// One internal node the walk passed through.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct TraceStep {
    /// The internal node's depth (0 = root).
    pub depth: u32,
    /// Talk / compact: `t`, the position of the internal node's bit. Level-order: the node's
    /// level-order number `p`. Dag: the node's id.
    pub t: u64,
    /// Talk / compact: `d`, the leaves counted so far (before the bitscan). Level-order:
    /// `rank1(p)`, the internal nodes before it. Dag: 0.
    pub d: u64,
    /// The child digit taken, `0..=3`.
    pub digit: u32,
    /// What the step read: the bitscan's node bits in order (talk / compact; empty for the
    /// first child, or for an implicit deepest level), the node bit and directory entry
    /// (level-order), the child reference (dag).
    pub reads: Vec<Read>,
    /// `t` after the step: the child's bit position (talk / compact; its would-be position if
    /// the child is implicit), its level-order number, or its node id (dag; `u64::MAX` if
    /// the reference is an inline leaf).
    pub t_after: u64,
    /// `d` after the step (talk / compact: leaves counted; level-order and dag: as `d`).
    pub d_after: u64,
}

/// Where the walk ended.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct LeafRead {
    /// The leaf's depth.
    pub depth: u32,
    /// The position of the leaf's node bit, `None` if the leaf has none (the deepest level of
    /// compact and level-order, the raw fallback, a dag's inline leaf).
    pub node_bit: Option<u64>,
    /// Which value it is: the `d` of the talk (leaves before it in the layout's order), the
    /// micro-triangle index for a raw fallback.
    pub value_index: u64,
    /// Bit offset of the value in the serialized tree.
    pub value_position: u64,
    /// Bits the value takes (1 or 2; the reference width for a dag).
    pub value_width: u32,
    /// The state found.
    pub state: OpacityState,
}

/// A whole look-up.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Trace {
    /// The layout's name.
    pub layout: &'static str,
    /// The micro-triangle index whose digits were followed.
    pub index: u32,
    /// The internal nodes passed, root first.
    pub steps: Vec<TraceStep>,
    /// The leaf and its value.
    pub leaf: LeafRead,
}

impl Trace {
    /// The state found.
    pub fn state(&self) -> OpacityState {
        self.leaf.state
    }

    /// The number of bits and fields read in all, the leaf's node bit and value included.
    pub fn reads(&self) -> usize {
        self.steps.iter().map(|s| s.reads.len() + 1).sum::<usize>()
            + 1
            + self.leaf.node_bit.is_some() as usize
    }
}

/// One line per step, then the leaf, as `tree lookup --trace` prints them.
impl fmt::Display for Trace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for s in &self.steps {
            write!(
                f,
                "step depth={} t={} d={} digit={} ->",
                s.depth, s.t, s.d, s.digit
            )?;
            for r in &s.reads {
                if r.width == 1 {
                    write!(f, " {}:{}", r.position, r.value)?;
                } else {
                    write!(f, " {}:{}/{}b", r.position, r.value, r.width)?;
                }
            }
            if s.t_after == u64::MAX {
                writeln!(f, " t=- d={}", s.d_after)?;
            } else {
                writeln!(f, " t={} d={}", s.t_after, s.d_after)?;
            }
        }
        let node = match self.leaf.node_bit {
            Some(p) => p.to_string(),
            None => "-".to_owned(),
        };
        write!(
            f,
            "leaf depth={} node_bit={} d={} value_bit={} state={}",
            self.leaf.depth,
            node,
            self.leaf.value_index,
            self.leaf.value_position,
            self.leaf.state.digit()
        )
    }
}
