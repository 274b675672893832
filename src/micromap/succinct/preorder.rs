//! The preorder node-bit stream that the talk and compact layouts share: writing it, checking
//! it (the loader), decoding it back to states, and skipping subtrees in it (the bitscan).
//!
//! A stream is the node bits in preorder (1 internal, 0 leaf), then the leaf values in
//! preorder. With `implicit_deepest` (compact) the nodes of the deepest level have no bit:
//! they are leaves by definition.

use crate::micromap::index::Level;
use crate::micromap::state::{Format, OpacityState};

use super::bits::BitVec;
use super::error::SuccinctError;
use super::pyramid::Pyramid;
use super::tree::state_at;

/// What the checker found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Shape {
    /// The position after the last node bit: where the values start.
    pub end: usize,
    /// Internal nodes.
    pub internal: u64,
    /// Leaves (implicit ones included).
    pub leaves: u64,
    /// The deepest leaf.
    pub depth: u32,
}

/// Appends the node bits and then the values of the tree of `pyramid`. O(nodes).
pub(crate) fn write(
    pyramid: &Pyramid,
    level: Level,
    format: Format,
    implicit_deepest: bool,
    out: &mut BitVec,
) {
    let mut values = Vec::new();
    pyramid.preorder(|d, _, node| {
        if !(implicit_deepest && d == level.get()) {
            out.push(node.is_none());
        }
        if let Some(s) = node {
            values.push(s);
        }
    });
    for s in values {
        out.push_bits(s.bits() as u64, format.bits_per_state());
    }
}

/// Checks the node bits starting at `start` and finds where they end. Errors: the bits run
/// out ([`SuccinctError::Truncated`]), or an internal node at the deepest level
/// ([`SuccinctError::InternalAtDeepestLevel`], only without `implicit_deepest`, where the
/// deepest level has no bits). O(nodes), no allocation.
pub(crate) fn check(
    bits: &BitVec,
    start: usize,
    level: Level,
    implicit_deepest: bool,
    layout: &'static str,
) -> Result<Shape, SuccinctError> {
    let l = level.get() as usize;
    let mut shape = Shape {
        end: start,
        internal: 0,
        leaves: 0,
        depth: 0,
    };
    if implicit_deepest && l == 0 {
        shape.leaves = 1;
        return Ok(shape);
    }
    // pending[k]: subtrees at depth k still to read.
    let mut pending = [0u32; 14];
    pending[0] = 1;
    let mut k = 0usize;
    let mut pos = start;
    loop {
        while pending[k] == 0 {
            if k == 0 {
                shape.end = pos;
                return Ok(shape);
            }
            k -= 1;
        }
        if pos >= bits.len() {
            return Err(SuccinctError::Truncated {
                layout,
                what: "node bits",
                got: bits.len() as u64,
            });
        }
        let internal = bits.bit(pos);
        pos += 1;
        pending[k] -= 1;
        if !internal {
            shape.leaves += 1;
            shape.depth = shape.depth.max(k as u32);
            continue;
        }
        if k == l {
            return Err(SuccinctError::InternalAtDeepestLevel {
                layout,
                position: pos as u64 - 1,
                level: l as u32,
            });
        }
        shape.internal += 1;
        if implicit_deepest && k + 1 == l {
            shape.leaves += 4;
            shape.depth = l as u32;
        } else {
            k += 1;
            pending[k] = 4;
        }
    }
}

/// Checks that exactly `leaves` values follow the node bits: truncated or trailing bits are
/// errors.
pub(crate) fn check_values(
    bits: &BitVec,
    shape: &Shape,
    format: Format,
    layout: &'static str,
) -> Result<(), SuccinctError> {
    let expected = shape.end as u64 + shape.leaves * format.bits_per_state() as u64;
    let got = bits.len() as u64;
    if got < expected {
        return Err(SuccinctError::Truncated {
            layout,
            what: "values",
            got,
        });
    }
    if got > expected {
        return Err(SuccinctError::TrailingBits {
            layout,
            expected,
            got,
        });
    }
    Ok(())
}

/// Every micro-triangle's state, from a checked stream. O(4^L).
pub(crate) fn decode(
    bits: &BitVec,
    start: usize,
    shape: &Shape,
    level: Level,
    format: Format,
    implicit_deepest: bool,
) -> Vec<OpacityState> {
    let l = level.get();
    let b = format.bits_per_state();
    let mut out = Vec::with_capacity(level.micro_triangle_count() as usize);
    let mut value = shape.end;
    let mut pos = start;
    // A stack of depths of the subtrees still to read, deepest on top.
    let mut stack = vec![0u32];
    while let Some(d) = stack.pop() {
        let internal = if implicit_deepest && d == l {
            false
        } else {
            pos += 1;
            bits.bit(pos - 1)
        };
        if internal {
            stack.extend([d + 1; 4]);
        } else {
            let s = state_at(bits, value, b);
            value += b as usize;
            let span = 1usize << (2 * (l - d));
            out.extend(std::iter::repeat_n(s, span));
        }
    }
    out
}

/// Skips `count` subtrees rooted at `depth` starting at node bit `t` with `d` leaves counted,
/// with implicit deepest-level leaves (compact): returns the new `(t, d)`. The counter per
/// depth replaces the talk's single counter because a compact node's depth decides whether
/// it has a bit. Every node bit read is passed to `read`. O(nodes skipped).
#[inline]
pub(crate) fn skip_implicit(
    bits: &BitVec,
    level: Level,
    mut t: usize,
    mut d: usize,
    count: u32,
    depth: u32,
    mut read: impl FnMut(usize, bool),
) -> (usize, usize) {
    let l = level.get() as usize;
    let base = depth as usize;
    if count == 0 {
        return (t, d);
    }
    if base == l {
        return (t, d + count as usize);
    }
    let mut pending = [0u32; 14];
    pending[base] = count;
    let mut k = base;
    loop {
        if pending[k] == 0 {
            if k == base {
                return (t, d);
            }
            k -= 1;
            continue;
        }
        pending[k] -= 1;
        let internal = bits.bit(t);
        read(t, internal);
        t += 1;
        if !internal {
            d += 1;
        } else if k + 1 == l {
            d += 4;
        } else {
            k += 1;
            pending[k] = 4;
        }
    }
}
