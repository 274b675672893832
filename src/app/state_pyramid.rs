//! One triangle's states at every depth of the bird hierarchy, so a view can draw a node of any
//! depth in one colour and stop there when it is uniform (or too small to see): node `i` of
//! depth `d` covers micro-triangles `i·4^(L-d) .. (i+1)·4^(L-d)` of the baked level `L`.
//!
//! Size: `(4^(L+1) - 1) / 3` bytes (22 MB at level 12); built in O(4^L).

use crate::micromap::index::Level;
use crate::micromap::micromaps::{Entry, Micromaps, OmmIndex};
use crate::micromap::state::OpacityState;

/// A node's colour: one state, or several.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeState {
    /// Every micro-triangle under the node has this state.
    Uniform(OpacityState),
    /// The node holds more than one state.
    Mixed,
}

/// The state of every node of one triangle's hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub enum StatePyramid {
    /// A special index: the whole triangle in one state, at its entry's level.
    Uniform {
        /// The baked level.
        level: Level,
        /// The state.
        state: OpacityState,
    },
    /// A map: `depths[d][i]` is node `i` of depth `d` (state bits, or [`MIXED_CODE`]).
    Map {
        /// The baked level.
        level: Level,
        /// One vector per depth `0..=level`, `4^d` codes each.
        depths: Vec<Vec<u8>>,
    },
}

/// The code of a mixed node in [`StatePyramid::Map`].
pub const MIXED_CODE: u8 = 4;

impl StatePyramid {
    /// The pyramid of `entry`; `None` when its map is missing from `micromaps`.
    pub fn build(micromaps: &Micromaps, entry: &Entry) -> Option<StatePyramid> {
        match entry.index {
            OmmIndex::Special(s) => Some(StatePyramid::Uniform {
                level: entry.level,
                state: s.0,
            }),
            OmmIndex::Map(m) => {
                let map = micromaps.maps.get(m as usize)?;
                let level = map.level();
                let mut depths = vec![map.states().iter().map(|s| s.bits()).collect::<Vec<u8>>()];
                for _ in 0..level.get() {
                    let finer = depths.last()?;
                    let coarser = finer
                        .chunks_exact(4)
                        .map(|c| {
                            if c.iter().all(|&x| x == c[0]) {
                                c[0]
                            } else {
                                MIXED_CODE
                            }
                        })
                        .collect();
                    depths.push(coarser);
                }
                depths.reverse();
                Some(StatePyramid::Map { level, depths })
            }
        }
    }

    /// The baked level.
    pub fn level(&self) -> Level {
        match self {
            StatePyramid::Uniform { level, .. } | StatePyramid::Map { level, .. } => *level,
        }
    }

    /// Node `index` of `depth` (any depth 0..=12: below the baked level a node lies inside one
    /// baked micro-triangle). An index out of range reads as mixed.
    pub fn node(&self, depth: u32, index: u32) -> NodeState {
        match self {
            StatePyramid::Uniform { state, .. } => NodeState::Uniform(*state),
            StatePyramid::Map { level, depths } => {
                let (d, i) = if depth > level.get() {
                    (level.get(), index >> (2 * (depth - level.get())))
                } else {
                    (depth, index)
                };
                let code = depths
                    .get(d as usize)
                    .and_then(|v| v.get(i as usize))
                    .copied()
                    .unwrap_or(MIXED_CODE);
                match OpacityState::from_bits(code) {
                    Some(s) => NodeState::Uniform(s),
                    None => NodeState::Mixed,
                }
            }
        }
    }
}
