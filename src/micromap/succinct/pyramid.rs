//! The quadtree every layout encodes, before it is laid out: for each node of the bird-curve
//! hierarchy that the tree holds, its one state if all its micro-triangles share it, else
//! "mixed" ("Tree Construction").
//!
//! Node `i` at depth `d` covers micro-triangles `i·4^(L-d) .. (i+1)·4^(L-d)`; its children are
//! nodes `4i + 0..=3` at depth `d + 1` ([`crate::micromap::index`]).
//!
//! ## Layout
//!
//! Sparse, by depth: depth `d` lists the nodes the tree holds there (the root at depth 0; at
//! depth `d + 1`, the four children of each mixed node of depth `d`), in curve order, each with
//! its index and its value (a state's bits or [`MIXED`]). The lists are the tree in level
//! order, and the children of the `k`-th mixed node of depth `d` are entries `4k .. 4k + 4` of
//! depth `d + 1`. A node the tree does not hold lies under a uniform leaf and has its state.
//!
//! ## Cost
//!
//! Built top-down, one depth at a time: each child of a mixed node is tested for uniformity
//! by comparing its states with its first, 64 at a time, stopping at the first that differs.
//! A uniform child is read whole once and never again; a mixed one only up to its first
//! change, so a map costs `O(4^L)` byte compares in the common case and at most `(L + 1)·4^L`
//! (changes that come last in every node), against the `O(4^L)` hash-free but
//! allocation-heavy bottom-up reduction it replaces. Memory: 5 bytes per node held. Look-up
//! of one node: a binary search in its depth's list (`O(log nodes)`).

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

/// Whether every byte of `bytes` equals the first (true when empty): 64 at a time, stopping at
/// the first block that differs.
fn uniform(bytes: &[u8]) -> bool {
    let Some(&first) = bytes.first() else {
        return true;
    };
    let mut blocks = bytes.chunks_exact(64);
    for block in &mut blocks {
        // A fold the compiler vectorises: no branch inside the block.
        if block.iter().fold(0u8, |acc, &b| acc | (b ^ first)) != 0 {
            return false;
        }
    }
    blocks.remainder().iter().all(|&b| b == first)
}

/// One depth's nodes: indices (curve order) and values.
#[derive(Clone, Debug, Default)]
struct Depth {
    index: Vec<u32>,
    value: Vec<u8>,
}

/// The uniform-or-mixed flag of every node the tree holds, by depth (module docs).
#[derive(Clone, Debug)]
pub struct Pyramid {
    depths: Vec<Depth>,
}

impl Pyramid {
    /// Builds it from a map of `4^level` states in curve order (checked by the caller, or
    /// see [`Pyramid::from_states`]). Module docs for the cost.
    pub(crate) fn build(states: &[OpacityState], level: Level) -> Pyramid {
        let bytes: &[u8] = bytemuck::cast_slice(states);
        let l = level.get();
        let value_of = |d: u32, i: u32| -> u8 {
            let span = 1usize << (2 * (l - d));
            let range = &bytes[i as usize * span..(i as usize + 1) * span];
            if uniform(range) { range[0] } else { MIXED }
        };
        let mut depths = vec![Depth {
            index: vec![0],
            value: vec![value_of(0, 0)],
        }];
        for d in 0..l {
            let above = &depths[d as usize];
            let mut next = Depth::default();
            for (&i, &v) in above.index.iter().zip(&above.value) {
                if v == MIXED {
                    for c in 0..4 {
                        next.index.push(4 * i + c);
                        next.value.push(value_of(d + 1, 4 * i + c));
                    }
                }
            }
            if next.index.is_empty() {
                break;
            }
            depths.push(next);
        }
        Pyramid { depths }
    }

    /// Checks `states` against `level` and `format`, then builds the pyramid: the one tree
    /// that every lossless layout's `from_pyramid` encodes, built once for all of them.
    pub fn from_states(
        states: &[OpacityState],
        level: Level,
        format: Format,
    ) -> Result<Pyramid, SuccinctError> {
        check_states(states, level, format)?;
        Ok(Self::build(states, level))
    }

    /// Node `i` of depth `d`: `Some(state)` if uniform (a leaf, or under one), `None` if mixed.
    pub(crate) fn node(&self, d: u32, i: u32) -> Option<OpacityState> {
        let (mut d, mut i) = (d as usize, i);
        // Below the deepest depth held, everything lies under a leaf: start at the parent.
        while d >= self.depths.len() {
            d -= 1;
            i /= 4;
        }
        loop {
            let depth = &self.depths[d];
            if let Ok(k) = depth.index.binary_search(&i) {
                return OpacityState::from_bits(depth.value[k]);
            }
            // Not held: under a leaf of a shallower depth (the root is always held).
            d -= 1;
            i /= 4;
        }
    }

    /// The root's state when the whole map is uniform.
    pub fn uniform_state(&self) -> Option<OpacityState> {
        OpacityState::from_bits(self.depths[0].value[0])
    }

    /// The nodes held at depth `d`, in curve order: `(index, leaf state or None)`.
    pub(crate) fn depth(&self, d: u32) -> impl Iterator<Item = (u32, Option<OpacityState>)> + '_ {
        let depth = self.depths.get(d as usize);
        let (index, value) = depth.map_or((&[][..], &[][..]), |x| (&x.index[..], &x.value[..]));
        index
            .iter()
            .zip(value)
            .map(|(&i, &v)| (i, OpacityState::from_bits(v)))
    }

    /// The mixed (internal) nodes at depth `d`, in curve order: `(index, its four children's
    /// leaf states or None)`. O(nodes at `d` and `d + 1`), no search.
    pub(crate) fn internal(
        &self,
        d: u32,
    ) -> impl Iterator<Item = (u32, [Option<OpacityState>; 4])> + '_ {
        let here = self.depths.get(d as usize);
        let below = self.depths.get(d as usize + 1);
        let (index, value) = here.map_or((&[][..], &[][..]), |x| (&x.index[..], &x.value[..]));
        let children = below.map_or(&[][..], |x| &x.value[..]);
        index
            .iter()
            .zip(value)
            .filter(|&(_, &v)| v == MIXED)
            .zip(children.chunks_exact(4))
            .map(|((&i, _), c)| (i, [0, 1, 2, 3].map(|k| OpacityState::from_bits(c[k]))))
    }

    /// Every node of depth `d`, held or not, in curve order (`None` for mixed): O(4^d).
    pub(crate) fn dense(&self, d: u32) -> Vec<Option<OpacityState>> {
        let mut row = vec![self.depths[0].value[0]];
        for k in 1..=d as usize {
            let mut children = self.depths.get(k).map_or(&[][..], |x| &x.value[..]).iter();
            let mut next = Vec::with_capacity(4 * row.len());
            for &v in &row {
                if v == MIXED {
                    next.extend(children.by_ref().take(4));
                } else {
                    next.extend([v; 4]);
                }
            }
            row = next;
        }
        row.into_iter().map(OpacityState::from_bits).collect()
    }

    /// Mixed (internal) nodes at depth `d`.
    pub(crate) fn internal_at(&self, d: u32) -> usize {
        self.depths
            .get(d as usize)
            .map_or(0, |x| x.value.iter().filter(|&&v| v == MIXED).count())
    }

    /// Visits the tree's nodes in preorder: `visit(depth, index, leaf state or None)`. O(nodes):
    /// preorder meets each depth's nodes in curve order, so one cursor per depth walks its list.
    pub(crate) fn preorder(&self, mut visit: impl FnMut(u32, u32, Option<OpacityState>)) {
        let mut cursor = vec![0usize; self.depths.len()];
        // pending[d]: subtrees at depth d still to visit under the current path.
        let mut pending = vec![0u32; self.depths.len() + 1];
        pending[0] = 1;
        let mut d = 0usize;
        loop {
            while pending[d] == 0 {
                if d == 0 {
                    return;
                }
                d -= 1;
            }
            pending[d] -= 1;
            let k = cursor[d];
            cursor[d] += 1;
            let (i, v) = (self.depths[d].index[k], self.depths[d].value[k]);
            visit(d as u32, i, OpacityState::from_bits(v));
            if v == MIXED {
                d += 1;
                pending[d] = 4;
            }
        }
    }

    /// Visits the tree's nodes in level order (depth by depth, curve order within a depth).
    pub(crate) fn level_order(&self, mut visit: impl FnMut(u32, u32, Option<OpacityState>)) {
        for (d, depth) in self.depths.iter().enumerate() {
            for (&i, &v) in depth.index.iter().zip(&depth.value) {
                visit(d as u32, i, OpacityState::from_bits(v));
            }
        }
    }

    /// Nodes held (internal and leaves).
    pub fn node_count(&self) -> usize {
        self.depths.iter().map(|d| d.index.len()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::micromap::succinct::samples;

    /// The dense bottom-up pyramid this one replaced: every node of every depth.
    fn dense(states: &[OpacityState], level: Level) -> Vec<Vec<u8>> {
        let l = level.get() as usize;
        let mut depths = vec![Vec::new(); l + 1];
        depths[l] = states.iter().map(|s| s.bits()).collect();
        for d in (0..l).rev() {
            depths[d] = depths[d + 1]
                .chunks_exact(4)
                .map(|c| {
                    if c[0] != MIXED && c.iter().all(|&x| x == c[0]) {
                        c[0]
                    } else {
                        MIXED
                    }
                })
                .collect();
        }
        depths
    }

    fn maps() -> Vec<(Vec<OpacityState>, Level)> {
        let mut maps = Vec::new();
        for l in [0u32, 1, 2, 4, 6] {
            let level = Level::new(l).unwrap();
            let n = level.micro_triangle_count() as usize;
            maps.push((vec![OpacityState::Opaque; n], level));
            let blobby = samples::blobby(level, Format::FourState, 2.0, 3);
            maps.push((samples::noisy(&blobby, Format::FourState, 0.05, 7), level));
            maps.push((blobby, level));
            maps.push((samples::degenerate(level, Format::FourState), level));
            // A change only at the very end of the map: every node on the last path mixed.
            let mut last = vec![OpacityState::Transparent; n];
            last[n - 1] = OpacityState::UnknownOpaque;
            maps.push((last, level));
        }
        maps
    }

    #[test]
    fn every_node_reads_as_the_dense_bottom_up_pyramid_has_it() {
        for (states, level) in maps() {
            let pyramid = Pyramid::build(&states, level);
            let dense = dense(&states, level);
            for (d, row) in dense.iter().enumerate() {
                for (i, &v) in row.iter().enumerate() {
                    assert_eq!(
                        pyramid.node(d as u32, i as u32),
                        OpacityState::from_bits(v),
                        "level {level:?}, node {i} of depth {d}"
                    );
                }
            }
        }
    }

    #[test]
    fn preorder_and_level_order_visit_exactly_the_tree_of_the_dense_pyramid() {
        for (states, level) in maps() {
            let pyramid = Pyramid::build(&states, level);
            let dense = dense(&states, level);
            // The naive preorder: a stack over the dense pyramid.
            let mut expected = Vec::new();
            let mut stack = vec![(0u32, 0u32)];
            while let Some((d, i)) = stack.pop() {
                let v = dense[d as usize][i as usize];
                expected.push((d, i, OpacityState::from_bits(v)));
                if v == MIXED {
                    stack.extend((0..4).rev().map(|c| (d + 1, 4 * i + c)));
                }
            }
            let mut got = Vec::new();
            pyramid.preorder(|d, i, s| got.push((d, i, s)));
            assert_eq!(got, expected, "preorder, level {level:?}");
            let mut by_level = expected.clone();
            by_level.sort_by_key(|&(d, i, _)| (d, i));
            let mut got = Vec::new();
            pyramid.level_order(|d, i, s| got.push((d, i, s)));
            assert_eq!(got, by_level, "level order, level {level:?}");
            assert_eq!(pyramid.node_count(), expected.len());
        }
    }

    #[test]
    fn children_and_dense_rows_read_as_the_dense_pyramid_has_them() {
        for (states, level) in maps() {
            let pyramid = Pyramid::build(&states, level);
            let dense = dense(&states, level);
            for d in 0..=level.get() {
                let row = &dense[d as usize];
                let expected: Vec<_> = row.iter().map(|&v| OpacityState::from_bits(v)).collect();
                assert_eq!(pyramid.dense(d), expected, "dense depth {d}");
                let internal: Vec<_> = pyramid.internal(d).collect();
                let naive: Vec<_> = (0..row.len() as u32)
                    .filter(|&i| row[i as usize] == MIXED)
                    .map(|i| {
                        let below = &dense[d as usize + 1];
                        (
                            i,
                            [0, 1, 2, 3]
                                .map(|c| OpacityState::from_bits(below[(4 * i + c) as usize])),
                        )
                    })
                    .collect();
                assert_eq!(internal, naive, "children at depth {d}");
                assert_eq!(pyramid.internal_at(d), naive.len());
            }
        }
    }

    #[test]
    fn uniformity_is_decided_across_block_edges() {
        for n in [1usize, 63, 64, 65, 128, 200] {
            for at in 0..n {
                let mut bytes = vec![2u8; n];
                assert!(uniform(&bytes));
                bytes[at] = 3;
                assert_eq!(uniform(&bytes), n == 1, "length {n}, change at {at}");
            }
        }
    }
}
