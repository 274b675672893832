//! The quadtree every layout encodes, before it is laid out: for each node of the bird-curve
//! hierarchy, its one state if all its micro-triangles share it, else "mixed" ("Tree
//! Construction").
//!
//! Node `i` at depth `d` covers micro-triangles `i·4^(L-d) .. (i+1)·4^(L-d)`; its children are
//! nodes `4i + 0..=3` at depth `d + 1` ([`crate::micromap::index`]). Built bottom-up in
//! O(4^L) time, `4^L · 4/3` bytes.

use crate::micromap::index::Level;
use crate::micromap::state::{Format, OpacityState};

use super::error::SuccinctError;

/// The byte for a node whose micro-triangles differ.
const MIXED: u8 = 0xff;

/// Checks that `states` is a level-`level` map that `format` can hold.
pub(crate) fn check_states(
    states: &[OpacityState],
    level: Level,
    format: Format,
) -> Result<(), SuccinctError> {
    let expected = level.micro_triangle_count() as usize;
    if states.len() != expected {
        return Err(SuccinctError::WrongStateCount {
            level: level.get(),
            expected,
            got: states.len(),
        });
    }
    if let Some(index) = states.iter().position(|&s| !format.holds(s)) {
        return Err(SuccinctError::StateNotInFormat {
            index,
            state: states[index],
        });
    }
    Ok(())
}

/// The uniform-or-mixed flag of every node, by depth.
pub(crate) struct Pyramid {
    /// `depths[d][i]`: node `i` of depth `d`, a state's bits or [`MIXED`].
    depths: Vec<Vec<u8>>,
}

impl Pyramid {
    /// Builds it from a checked map. O(4^L).
    pub(crate) fn build(states: &[OpacityState], level: Level) -> Pyramid {
        let l = level.get() as usize;
        let mut depths = vec![Vec::new(); l + 1];
        depths[l] = states.iter().map(|s| s.bits()).collect();
        for d in (0..l).rev() {
            let below = &depths[d + 1];
            let here: Vec<u8> = below
                .chunks_exact(4)
                .map(|c| {
                    if c[0] != MIXED && c.iter().all(|&x| x == c[0]) {
                        c[0]
                    } else {
                        MIXED
                    }
                })
                .collect();
            depths[d] = here;
        }
        Pyramid { depths }
    }

    /// Node `i` of depth `d`: `Some(state)` if uniform (a leaf), `None` if mixed.
    #[inline]
    pub(crate) fn node(&self, d: u32, i: u32) -> Option<OpacityState> {
        OpacityState::from_bits(self.depths[d as usize][i as usize])
    }

    /// Visits the tree's nodes in preorder: `visit(depth, index, leaf state or None)`.
    pub(crate) fn preorder(&self, mut visit: impl FnMut(u32, u32, Option<OpacityState>)) {
        let mut stack = vec![(0u32, 0u32)];
        while let Some((d, i)) = stack.pop() {
            let node = self.node(d, i);
            visit(d, i, node);
            if node.is_none() {
                for c in (0..4).rev() {
                    stack.push((d + 1, 4 * i + c));
                }
            }
        }
    }

    /// Visits the tree's nodes in level order (depth by depth, curve order within a depth).
    pub(crate) fn level_order(&self, mut visit: impl FnMut(u32, u32, Option<OpacityState>)) {
        let mut current = vec![0u32];
        let mut d = 0u32;
        while !current.is_empty() {
            let mut next = Vec::new();
            for &i in &current {
                let node = self.node(d, i);
                visit(d, i, node);
                if node.is_none() {
                    next.extend((0..4).map(|c| 4 * i + c));
                }
            }
            current = next;
            d += 1;
        }
    }
}
