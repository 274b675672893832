//! "dag": identical subtrees merged, within a triangle ([`Dag`]) and across all the maps of a
//! scene ([`SceneDag`]), with random access kept (hash-consing, as in "Common Subtree Merging
//! Compressed Opacity Micromaps"; the talk's "Future Work: need a different (succinct) tree").
//!
//! ## Nodes and references
//!
//! Every internal node of the talk's quadtree becomes a node with four child **references**;
//! two nodes with equal references are stored once. A reference is one integer of `w` bits:
//!
//! - `0 .. S` an inline leaf, the state itself (`S` = 2 states for 2-state, 4 for 4-state);
//! - `S .. S + n` node `ref - S`.
//!
//! `w = max(1, ceil(log2(S + n)))` for `n` stored nodes. A node may refer only to nodes
//! stored before it (children are interned first), so the graph is acyclic by construction
//! and loading checks it with one comparison per reference. A subtree is identified by its
//! references alone, not its depth: the same 4 children mean the same states below, whatever
//! depth the node is reached at, so nodes are shared across depths and (in a [`SceneDag`])
//! across maps of different levels.
//!
//! ## Layout ([`Dag`], one triangle)
//!
//! ```text
//! | n: 2L bits | root reference: w bits | node 0: child 0, 1, 2, 3 (w bits each) | node 1 ... |
//! ```
//!
//! `2L` bits hold any `n <= (4^L - 1) / 3`, the most internal nodes a level-`L` tree has (a
//! level-0 map: no header, its root reference is its state, `b` bits like raw). Bit order as in
//! [`super::bits`] (LSB first). Size: `2L + w·(1 + 4n)` bits.
//!
//! ## Layout ([`SceneDag`], all unique maps of a scene)
//!
//! ```text
//! | n: 32 bits | m: 32 bits | root of map 0 .. m-1: w bits each | node 0 .. n-1: 4·w bits each |
//! ```
//!
//! Size: `64 + w·(m + 4n)` bits. Without the scene's map reuse (one root per triangle entry
//! instead of per unique map) the node pool is the same, since identical maps intern to the
//! same root: only the roots grow, `64 + w·(entries + 4n)`.
//!
//! ## Look-up
//!
//! `r = root; for each depth: if r < S return state r; r = child(r - S, digit)`: at most `L`
//! reads of one `w`-bit field each (~2 word loads), no scan, no rank. Measured on a 2-core Xeon
//! (blobby 4-state maps, release, `benches/succinct.rs`): ~40 ns per `(u, v)` look-up at levels
//! 6 to 10, against ~11 ns for the raw array. Build: the map's [`super::Pyramid`] (O(4^L) byte
//! compares), then one hash look-up per mixed node.
//!
//! ## `tree encode` listing
//!
//! `tree` = every serialized bit (header, root, nodes); `values` = the inline leaf states in the
//! order their references appear (the root's first, then node 0's children, ...).

use crate::micromap::index::Level;
use crate::micromap::micromaps::{Micromaps, OmmIndex};
use crate::micromap::state::{Format, OpacityState};

use super::bits::BitVec;
use super::error::SuccinctError;
use super::pyramid::{Pyramid, check_states};
use super::stepper::digit;
use super::trace::{LeafRead, Read, Trace, TraceStep};
use super::tree::{Listing, OpacityTree, TreeStats, mask_index};

/// The number of leaf references: one per state the format holds.
const fn leaf_refs(format: Format) -> u64 {
    match format {
        Format::TwoState => 2,
        Format::FourState => 4,
    }
}

/// The reference width for `n` nodes: `max(1, ceil(log2(S + n)))`.
pub const fn ref_width(format: Format, n: u64) -> u32 {
    let values = leaf_refs(format) + n;
    64 - (values - 1).leading_zeros()
}

/// Hash-consing of nodes while maps are added.
///
/// Memory: each node's four references once, in `nodes` (16 bytes), and its id in a hash
/// table that finds it by those references (4 bytes and a control byte a slot, at most 7/8
/// full: 6–11 bytes a node). A map from the references to the id would store them twice
/// (21 bytes a slot: 24–48 bytes a node), which at a million level-10 maps is most of the
/// bake's memory.
struct Interner {
    states: u32,
    nodes: Vec<[u32; 4]>,
    /// Node ids, hashed by `nodes[id]`.
    ids: hashbrown::HashTable<u32>,
    /// The most nodes it takes: references `S + id` are `u32`.
    limit: usize,
}

/// The most nodes an [`Interner`] of `states` leaf references takes: every reference, `S + id`,
/// fits a `u32`.
const fn node_limit(states: u32) -> usize {
    (u32::MAX - states) as usize + 1
}

/// The hash of a node's references.
#[inline]
fn node_hash(node: &[u32; 4]) -> u64 {
    use std::hash::BuildHasher;
    rustc_hash::FxBuildHasher.hash_one(node)
}

impl Interner {
    fn new(format: Format) -> Interner {
        let states = leaf_refs(format) as u32;
        Interner {
            states,
            nodes: Vec::new(),
            ids: hashbrown::HashTable::new(),
            limit: node_limit(states),
        }
    }

    /// The interner that stored `nodes` (in id order), its hash table made again. Refused
    /// where a node refers to itself or to a later node (so not one an interner stored), or
    /// where there are more than it takes. O(nodes).
    fn from_nodes(format: Format, nodes: Vec<[u32; 4]>) -> Result<Interner, SuccinctError> {
        let states = leaf_refs(format) as u32;
        let limit = node_limit(states);
        if nodes.len() > limit {
            return Err(SuccinctError::TooManyDagNodes {
                limit: limit as u64,
            });
        }
        let mut ids = hashbrown::HashTable::with_capacity(nodes.len());
        for (id, node) in nodes.iter().enumerate() {
            if let Some(&r) = node
                .iter()
                .find(|&&r| r as u64 >= states as u64 + id as u64)
            {
                return Err(SuccinctError::DagNodeOrder {
                    node: id as u64,
                    reference: r as u64,
                });
            }
            let hash = node_hash(node);
            if let Some(&earlier) = ids.find(hash, |&i| nodes[i as usize] == *node) {
                return Err(SuccinctError::DagNodeRepeated {
                    node: id as u64,
                    earlier: earlier as u64,
                });
            }
            ids.insert_unique(hash, id as u32, |&i| node_hash(&nodes[i as usize]));
        }
        Ok(Interner {
            states,
            nodes,
            ids,
            limit,
        })
    }

    /// The id of node `key`, stored first if it is new; an error once a new node would be
    /// past [`node_limit`].
    #[inline]
    fn intern(&mut self, key: [u32; 4]) -> Result<u32, SuccinctError> {
        let nodes = &mut self.nodes;
        let entry = self.ids.entry(
            node_hash(&key),
            |&id| nodes[id as usize] == key,
            |&id| node_hash(&nodes[id as usize]),
        );
        match entry {
            hashbrown::hash_table::Entry::Occupied(e) => Ok(*e.get()),
            hashbrown::hash_table::Entry::Vacant(e) => {
                if nodes.len() >= self.limit {
                    return Err(SuccinctError::TooManyDagNodes {
                        limit: self.limit as u64,
                    });
                }
                let id = nodes.len() as u32;
                nodes.push(key);
                e.insert(id);
                Ok(id)
            }
        }
    }

    /// Adds a checked map bottom-up and returns its root reference. O(4^L) to find its tree,
    /// then one hash look-up per mixed node.
    fn add(&mut self, states: &[OpacityState], level: Level) -> Result<u32, SuccinctError> {
        let local = LocalNodes::new(&Pyramid::build(states, level), level, self.states);
        self.add_local(&local)
    }

    /// Adds a map's [`LocalNodes`] (made with this interner's leaf count): each node, children
    /// first, interned with its children's global references. The same references, in the
    /// same order, as [`add`](Self::add) of its states. O(nodes). An error once the table is
    /// full ([`node_limit`]); the nodes stored before it stay.
    fn add_local(&mut self, local: &LocalNodes) -> Result<u32, SuccinctError> {
        let s = self.states;
        let mut global: Vec<u32> = Vec::with_capacity(local.nodes.len());
        let map = |r: u32, global: &[u32]| if r < s { r } else { global[(r - s) as usize] };
        for node in &local.nodes {
            let id = self.intern(node.map(|r| map(r, &global)))?;
            global.push(s + id);
        }
        Ok(map(local.root, &global))
    }

    fn finish(self, format: Format) -> Pool {
        let width = ref_width(format, self.nodes.len() as u64);
        let mut refs = BitVec::with_capacity(self.nodes.len() * 4 * width as usize);
        for node in &self.nodes {
            for &r in node {
                refs.push_bits(r as u64, width);
            }
        }
        Pool {
            states: self.states as u64,
            width,
            count: self.nodes.len(),
            refs,
        }
    }
}

/// The stored nodes: `count` nodes of four `width`-bit references.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Pool {
    states: u64,
    width: u32,
    count: usize,
    refs: BitVec,
}

/// What checking a pool found.
struct PoolShape {
    /// Longest path below each node (1 = all children leaves).
    heights: Vec<u8>,
    /// Leaf references inside nodes.
    inline_leaves: u64,
}

impl Pool {
    #[inline]
    fn child(&self, node: usize, c: u32) -> u64 {
        let w = self.width as usize;
        self.refs.bits_at((4 * node + c as usize) * w, self.width)
    }

    fn height(&self, shape: &PoolShape, r: u64) -> u32 {
        if r < self.states {
            0
        } else {
            shape.heights[(r - self.states) as usize] as u32
        }
    }

    /// Checks every reference (in range, backward), reachability from `roots`, and each root's
    /// depth against its level. O(n).
    fn check(&self, roots: &[(u64, Level)]) -> Result<PoolShape, SuccinctError> {
        let limit = self.states + self.count as u64;
        let mut shape = PoolShape {
            heights: vec![0; self.count],
            inline_leaves: 0,
        };
        for (map, &(r, _)) in roots.iter().enumerate() {
            if r >= limit {
                return Err(SuccinctError::DagRefOutOfRange {
                    node: u64::MAX,
                    child: map as u32,
                    value: r,
                    limit,
                });
            }
        }
        for node in 0..self.count {
            let mut h = 0u8;
            for c in 0..4 {
                let r = self.child(node, c);
                if r >= limit {
                    return Err(SuccinctError::DagRefOutOfRange {
                        node: node as u64,
                        child: c,
                        value: r,
                        limit,
                    });
                }
                if r < self.states {
                    shape.inline_leaves += 1;
                    continue;
                }
                let target = (r - self.states) as usize;
                if target >= node {
                    return Err(SuccinctError::DagForwardRef {
                        node: node as u64,
                        target: target as u64,
                    });
                }
                h = h.max(shape.heights[target]);
            }
            // Saturates far past any level, which the depth check then refuses.
            shape.heights[node] = h.saturating_add(1);
        }
        let mut reached = vec![false; self.count];
        for &(r, _) in roots {
            if r >= self.states {
                reached[(r - self.states) as usize] = true;
            }
        }
        for node in (0..self.count).rev() {
            if !reached[node] {
                return Err(SuccinctError::DagUnreachable { node: node as u64 });
            }
            for c in 0..4 {
                let r = self.child(node, c);
                if r >= self.states {
                    reached[(r - self.states) as usize] = true;
                }
            }
        }
        for (map, &(r, level)) in roots.iter().enumerate() {
            let height = self.height(&shape, r);
            if height > level.get() {
                return Err(SuccinctError::DagTooDeep {
                    map,
                    height,
                    level: level.get(),
                });
            }
        }
        Ok(shape)
    }

    /// The state at `micro` below reference `r` (checked pool: at most `level` steps).
    #[inline]
    fn lookup(&self, mut r: u64, micro: u32, level: Level) -> OpacityState {
        let mut depth = 0;
        while r >= self.states {
            r = self.child((r - self.states) as usize, digit(micro, depth, level));
            depth += 1;
        }
        leaf_state(r)
    }

    /// Every state below reference `r`, expanded. O(4^L).
    fn decode(&self, r: u64, level: Level) -> Vec<OpacityState> {
        let l = level.get();
        let mut out = vec![OpacityState::Transparent; level.micro_triangle_count() as usize];
        let mut stack = vec![(r, 0u32, 0usize)];
        while let Some((r, d, start)) = stack.pop() {
            let span = 1usize << (2 * (l - d));
            if r < self.states {
                out[start..start + span].fill(leaf_state(r));
            } else {
                for c in 0..4 {
                    let child = self.child((r - self.states) as usize, c);
                    stack.push((child, d + 1, start + c as usize * span / 4));
                }
            }
        }
        out
    }
}

fn leaf_state(r: u64) -> OpacityState {
    match r {
        0 => OpacityState::Transparent,
        1 => OpacityState::Opaque,
        2 => OpacityState::UnknownTransparent,
        _ => OpacityState::UnknownOpaque,
    }
}

/// One triangle's micromap as a dag (module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Dag {
    level: Level,
    format: Format,
    pool: Pool,
    root: u64,
}

impl Dag {
    /// The layout's name.
    pub const NAME: &'static str = "dag";

    /// The node-count header's width: `2L` bits.
    pub const fn header_bits(level: Level) -> u32 {
        2 * level.get()
    }

    /// Builds the dag of `states` (one per micro-triangle, curve order). O(4^L).
    pub fn build(
        states: &[OpacityState],
        level: Level,
        format: Format,
    ) -> Result<Dag, SuccinctError> {
        check_states(states, level, format)?;
        Self::from_pyramid(&Pyramid::build(states, level), level, format)
    }

    /// [`build`](Self::build) from the map's [`Pyramid`] (made with the same level and
    /// format). O(nodes) hash look-ups.
    pub fn from_pyramid(
        pyramid: &Pyramid,
        level: Level,
        format: Format,
    ) -> Result<Dag, SuccinctError> {
        let mut interner = Interner::new(format);
        let local = LocalNodes::new(pyramid, level, interner.states);
        let root = interner.add_local(&local)? as u64;
        Ok(Dag {
            level,
            format,
            pool: interner.finish(format),
            root,
        })
    }

    /// Loads a serialized dag, checking it: the node count fits the level, the length is
    /// exactly `2L + w·(1 + 4n)`, every reference names a state or an earlier node, every node
    /// is reachable from the root and the root is at most `L` levels deep. O(bits).
    pub fn from_bits(bits: BitVec, level: Level, format: Format) -> Result<Dag, SuccinctError> {
        let hb = Self::header_bits(level);
        let got = bits.len() as u64;
        let n = bits.get_bits(0, hb).ok_or(SuccinctError::Truncated {
            layout: Self::NAME,
            what: "node count",
            got,
        })?;
        let max = (level.micro_triangle_count() as u64 - 1) / 3;
        if n > max {
            return Err(SuccinctError::DagTooManyNodes {
                count: n,
                max,
                level: level.get(),
            });
        }
        let w = ref_width(format, n);
        let expected = hb as u64 + w as u64 * (1 + 4 * n);
        if got < expected {
            return Err(SuccinctError::Truncated {
                layout: Self::NAME,
                what: if got < hb as u64 + w as u64 {
                    "root reference"
                } else {
                    "nodes"
                },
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
        let root = bits.bits_at(hb as usize, w);
        let pool = Pool {
            states: leaf_refs(format),
            width: w,
            count: n as usize,
            refs: bits.slice((hb + w) as usize, bits.len()),
        };
        pool.check(&[(root, level)])?;
        Ok(Dag {
            level,
            format,
            pool,
            root,
        })
    }

    /// Stored nodes.
    pub fn node_count(&self) -> usize {
        self.pool.count
    }

    /// The reference width `w`.
    pub fn ref_width(&self) -> u32 {
        self.pool.width
    }
}

impl OpacityTree for Dag {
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
        Self::header_bits(self.level) as u64 + self.pool.width as u64 + self.pool.refs.len() as u64
    }

    #[inline]
    fn lookup_index(&self, micro: u32) -> OpacityState {
        self.pool
            .lookup(self.root, mask_index(micro, self.level), self.level)
    }

    fn trace_index(&self, micro: u32) -> Trace {
        let micro = mask_index(micro, self.level);
        let w = self.pool.width;
        let hb = Self::header_bits(self.level) as u64;
        let nodes_start = hb + w as u64;
        let mut r = self.root;
        let mut value_position = hb;
        let mut steps = Vec::new();
        while r >= self.pool.states {
            let node = (r - self.pool.states) as usize;
            let depth = steps.len() as u32;
            let c = digit(micro, depth, self.level);
            let position = nodes_start + ((4 * node + c as usize) * w as usize) as u64;
            r = self.pool.child(node, c);
            steps.push(TraceStep {
                depth,
                t: node as u64,
                d: 0,
                digit: c,
                reads: vec![Read {
                    position,
                    width: w,
                    value: r,
                }],
                t_after: if r >= self.pool.states {
                    r - self.pool.states
                } else {
                    u64::MAX
                },
                d_after: 0,
            });
            value_position = position;
        }
        Trace {
            layout: Self::NAME,
            index: micro,
            leaf: LeafRead {
                depth: steps.len() as u32,
                node_bit: None,
                value_index: r,
                value_position,
                value_width: w,
                state: leaf_state(r),
            },
            steps,
        }
    }

    fn validate(&self) -> Result<TreeStats, SuccinctError> {
        let shape = self.pool.check(&[(self.root, self.level)])?;
        let root_leaf = (self.root < self.pool.states) as u64;
        let hb = Self::header_bits(self.level) as u64;
        Ok(TreeStats::new(
            Self::NAME,
            self.level,
            self.format,
            false,
            (
                self.pool.count as u64,
                shape.inline_leaves + root_leaf,
                self.pool.height(&shape, self.root),
            ),
            hb,
            self.bits() - hb,
            0,
            0,
        ))
    }

    fn to_bits(&self) -> BitVec {
        let mut out = BitVec::with_capacity(self.bits() as usize);
        out.push_bits(self.pool.count as u64, Self::header_bits(self.level));
        out.push_bits(self.root, self.pool.width);
        out.extend_from(&self.pool.refs);
        out
    }

    /// `tree`: every serialized bit. `values`: the inline leaf states, root reference first.
    fn listing(&self) -> Listing {
        let mut values = Vec::new();
        if self.root < self.pool.states {
            values.push(leaf_state(self.root));
        }
        for node in 0..self.pool.count {
            for c in 0..4 {
                let r = self.pool.child(node, c);
                if r < self.pool.states {
                    values.push(leaf_state(r));
                }
            }
        }
        Listing {
            tree: self.to_bits(),
            values,
        }
    }

    fn states(&self) -> Vec<OpacityState> {
        self.pool.decode(self.root, self.level)
    }
}

/// One map's mixed nodes bottom-up (depth `L - 1` first, curve order within a depth), each
/// child a leaf state (`< S`, the format's leaf count) or `S + i` for the map's own node `i`,
/// which comes earlier: what interning a map needs, made without the shared table, so that
/// many maps' can be made in parallel and interned after ([`SceneDagCounter::add_local`]).
/// O(nodes) to make from the map's [`Pyramid`].
pub struct LocalNodes {
    nodes: Vec<[u32; 4]>,
    root: u32,
}

impl LocalNodes {
    /// Depth `L - 1` up to the root: the `k`-th mixed node of a depth has its children at
    /// entries `4k .. 4k + 4` of the next depth's list ([`Pyramid`]), whose mixed ones were
    /// numbered just before.
    fn new(pyramid: &Pyramid, level: Level, leaf_count: u32) -> LocalNodes {
        let s = leaf_count;
        let mut nodes = Vec::new();
        // refs[k]: the reference of entry k of the depth below.
        let mut below: Vec<u32> = Vec::new();
        for d in (0..=level.get()).rev() {
            let mut here = Vec::new();
            let mut mixed = 0usize;
            for (_, node) in pyramid.depth(d) {
                here.push(match node {
                    Some(state) => state.bits() as u32,
                    None => {
                        let c = &below[4 * mixed..4 * mixed + 4];
                        mixed += 1;
                        nodes.push([c[0], c[1], c[2], c[3]]);
                        s + nodes.len() as u32 - 1
                    }
                });
            }
            below = here;
        }
        LocalNodes {
            nodes,
            root: below.first().copied().unwrap_or(0),
        }
    }
}

/// A [`SceneDag`]'s size counted as maps are added, without the dag itself: its node table
/// only (16 bytes a node, plus the hash map's), for bakes too large to keep their maps
/// (`scene::size_bake`). [`SceneDagCounter::bits`] equals [`SceneDag::bits`] of the same maps
/// added in the same order.
pub struct SceneDagCounter {
    format: Format,
    interner: Interner,
    maps: u64,
}

impl SceneDagCounter {
    /// An empty dag of `format` maps.
    pub fn new(format: Format) -> SceneDagCounter {
        SceneDagCounter {
            format,
            interner: Interner::new(format),
            maps: 0,
        }
    }

    /// Adds one unique map (its states, `4^level` of them in curve order). O(4^L), one hash
    /// look-up per mixed node.
    pub fn add(
        &mut self,
        states: &[OpacityState],
        level: Level,
        format: Format,
    ) -> Result<(), SuccinctError> {
        if format != self.format {
            return Err(SuccinctError::MixedFormats {
                map: self.maps as usize,
                got: format,
                expected: self.format,
            });
        }
        check_states(states, level, format)?;
        self.interner.add(states, level)?;
        self.maps += 1;
        Ok(())
    }

    /// A checked map's [`LocalNodes`] for [`add_local`](Self::add_local): the O(4^L) part of
    /// [`add`](Self::add), which needs no `&mut self` (make them in parallel).
    pub fn local_nodes(
        format: Format,
        states: &[OpacityState],
        level: Level,
    ) -> Result<LocalNodes, SuccinctError> {
        Ok(Self::local_nodes_of(
            format,
            &Pyramid::from_states(states, level, format)?,
            level,
        ))
    }

    /// [`local_nodes`](Self::local_nodes) from the map's [`Pyramid`]: O(nodes).
    pub fn local_nodes_of(format: Format, pyramid: &Pyramid, level: Level) -> LocalNodes {
        LocalNodes::new(pyramid, level, leaf_refs(format) as u32)
    }

    /// Adds one unique map from its [`LocalNodes`] (made by
    /// [`local_nodes`](Self::local_nodes) with this counter's format): the same as
    /// [`add`](Self::add) of its states. O(its mixed nodes).
    pub fn add_local(&mut self, local: &LocalNodes) -> Result<(), SuccinctError> {
        self.intern_local(local)?;
        self.count_map();
        Ok(())
    }

    /// Interns a map's nodes without counting it as a map, and returns its root reference.
    /// Nodes are hash-consed, so two maps of one level have the same root exactly when their
    /// states are the same: `(level, root)` is an exact identity of a map, for 4 bytes
    /// instead of an encoding. Interning a map a second time stores nothing. O(its mixed
    /// nodes). An error ([`SuccinctError::TooManyDagNodes`]) where the scene has more distinct
    /// nodes than `u32` references reach (about 4.3 · 10⁹, 64 GiB of nodes).
    pub fn intern_local(&mut self, local: &LocalNodes) -> Result<u32, SuccinctError> {
        self.interner.add_local(local)
    }

    /// The counter that interned `nodes` (the node table, in id order: what
    /// [`node_table`](Self::node_table) gave) and counted `maps` unique maps: how a bake
    /// stopped and resumed from a checkpoint goes on (`scene::size_checkpoint`). Refused where
    /// a node refers to itself or a later node ([`SuccinctError::DagNodeOrder`]), repeats an
    /// earlier one ([`SuccinctError::DagNodeRepeated`]), or the table is past the node limit
    /// ([`SuccinctError::TooManyDagNodes`]). O(nodes).
    pub fn from_node_table(
        format: Format,
        nodes: Vec<[u32; 4]>,
        maps: u64,
    ) -> Result<SceneDagCounter, SuccinctError> {
        Ok(SceneDagCounter {
            format,
            interner: Interner::from_nodes(format, nodes)?,
            maps,
        })
    }

    /// The node table in id order: each node's four references, `< S` a leaf state (`S` = 2
    /// or 4 by the format), else `S + id` of an earlier node. It only grows: a checkpoint
    /// writes the part past what it wrote before.
    pub fn node_table(&self) -> &[[u32; 4]] {
        &self.interner.nodes
    }

    /// Counts one more unique map, whose nodes [`intern_local`](Self::intern_local) stored.
    pub fn count_map(&mut self) {
        self.maps += 1;
    }

    /// Distinct nodes so far.
    pub fn nodes(&self) -> usize {
        self.interner.nodes.len()
    }

    /// Total bits with `roots` roots (the unique maps, or every entry that uses one):
    /// `64 + w·(roots + 4·nodes)`.
    pub fn bits(&self, roots: u64) -> u64 {
        let nodes = self.nodes() as u64;
        let width = ref_width(self.format, nodes) as u64;
        64 + width * (roots + 4 * nodes)
    }

    /// Unique maps added.
    pub fn maps(&self) -> u64 {
        self.maps
    }
}

/// All the unique maps of a scene in one dag (module docs): subtrees shared within and across
/// maps.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneDag {
    format: Format,
    levels: Vec<Level>,
    pool: Pool,
    roots: Vec<u64>,
}

/// What [`SceneDag::validate`] counts.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SceneDagStats {
    /// Unique maps.
    pub maps: usize,
    /// Stored nodes.
    pub nodes: usize,
    /// Internal nodes the maps' separate trees have in all (what merging saved nodes from).
    pub tree_nodes: u64,
    /// The reference width.
    pub ref_width: u32,
    /// Total bits, `64 + w·(maps + 4·nodes)`.
    pub bits: u64,
}

impl SceneDag {
    /// The layout's name.
    pub const NAME: &'static str = "dag-scene";

    /// Builds one dag of all `micromaps.maps`. O(total micro-triangles).
    pub fn build(micromaps: &Micromaps) -> Result<SceneDag, SuccinctError> {
        let format = micromaps.format().unwrap_or(Format::FourState);
        let mut interner = Interner::new(format);
        let mut roots = Vec::with_capacity(micromaps.maps.len());
        let mut levels = Vec::with_capacity(micromaps.maps.len());
        for (map, raw) in micromaps.maps.iter().enumerate() {
            if raw.format() != format {
                return Err(SuccinctError::MixedFormats {
                    map,
                    got: raw.format(),
                    expected: format,
                });
            }
            roots.push(interner.add(&raw.states(), raw.level())? as u64);
            levels.push(raw.level());
        }
        Ok(SceneDag {
            format,
            levels,
            pool: interner.finish(format),
            roots,
        })
    }

    /// Loads a serialized scene dag whose maps have `levels`, with the checks of
    /// [`Dag::from_bits`] for every root. O(bits).
    pub fn from_bits(
        bits: BitVec,
        levels: &[Level],
        format: Format,
    ) -> Result<SceneDag, SuccinctError> {
        let got = bits.len() as u64;
        let (Some(n), Some(m)) = (bits.get_bits(0, 32), bits.get_bits(32, 32)) else {
            return Err(SuccinctError::Truncated {
                layout: Self::NAME,
                what: "header",
                got,
            });
        };
        if m != levels.len() as u64 {
            return Err(SuccinctError::DagMapCount {
                maps: m,
                levels: levels.len(),
            });
        }
        let max: u64 = levels
            .iter()
            .map(|l| (l.micro_triangle_count() as u64 - 1) / 3)
            .sum();
        if n > max {
            let level = levels.iter().map(|l| l.get()).max().unwrap_or(0);
            return Err(SuccinctError::DagTooManyNodes {
                count: n,
                max,
                level,
            });
        }
        let w = ref_width(format, n);
        let expected = 64 + w as u64 * (m + 4 * n);
        if got < expected {
            return Err(SuccinctError::Truncated {
                layout: Self::NAME,
                what: "roots and nodes",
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
        let roots: Vec<u64> = (0..m as usize)
            .map(|k| bits.bits_at(64 + k * w as usize, w))
            .collect();
        let pool = Pool {
            states: leaf_refs(format),
            width: w,
            count: n as usize,
            refs: bits.slice(64 + m as usize * w as usize, bits.len()),
        };
        let pairs: Vec<(u64, Level)> = roots.iter().copied().zip(levels.iter().copied()).collect();
        pool.check(&pairs)?;
        Ok(SceneDag {
            format,
            levels: levels.to_vec(),
            pool,
            roots,
        })
    }

    /// The serialized form ([`SceneDag::bits`] long).
    pub fn to_bits(&self) -> BitVec {
        let mut out = BitVec::with_capacity(self.bits() as usize);
        out.push_bits(self.pool.count as u64, 32);
        out.push_bits(self.roots.len() as u64, 32);
        for &r in &self.roots {
            out.push_bits(r, self.pool.width);
        }
        out.extend_from(&self.pool.refs);
        out
    }

    /// Total bits: `64 + w·(maps + 4·nodes)`.
    pub fn bits(&self) -> u64 {
        64 + self.pool.width as u64 * self.roots.len() as u64 + self.pool.refs.len() as u64
    }

    /// Total bits with one root per triangle entry that uses a map, instead of one per unique
    /// map: `64 + w·(entries + 4·nodes)`.
    pub fn bits_without_reuse(&self, micromaps: &Micromaps) -> u64 {
        let entries = micromaps
            .entries
            .iter()
            .filter(|e| matches!(e.index, OmmIndex::Map(_)))
            .count() as u64;
        64 + self.pool.width as u64 * entries + self.pool.refs.len() as u64
    }

    /// The number of maps.
    pub fn map_count(&self) -> usize {
        self.roots.len()
    }

    /// The format.
    pub fn format(&self) -> Format {
        self.format
    }

    /// The state of micro-triangle `micro` of map `map`; `None` past either end.
    pub fn get(&self, map: usize, micro: u32) -> Option<OpacityState> {
        let level = *self.levels.get(map)?;
        (micro < level.micro_triangle_count())
            .then(|| self.pool.lookup(self.roots[map], micro, level))
    }

    /// Every state of map `map`; `None` past the last map.
    pub fn states(&self, map: usize) -> Option<Vec<OpacityState>> {
        Some(
            self.pool
                .decode(*self.roots.get(map)?, *self.levels.get(map)?),
        )
    }

    /// Re-checks the structure and counts it.
    pub fn validate(&self) -> Result<SceneDagStats, SuccinctError> {
        let pairs: Vec<(u64, Level)> = self
            .roots
            .iter()
            .copied()
            .zip(self.levels.iter().copied())
            .collect();
        self.pool.check(&pairs)?;
        let mut tree_nodes = 0u64;
        for &r in &self.roots {
            // Internal nodes of the map's own tree: the dag expanded.
            let mut stack = vec![r];
            while let Some(r) = stack.pop() {
                if r >= self.pool.states {
                    tree_nodes += 1;
                    stack.extend(
                        (0..4).map(|c| self.pool.child((r - self.pool.states) as usize, c)),
                    );
                }
            }
        }
        Ok(SceneDagStats {
            maps: self.roots.len(),
            nodes: self.pool.count,
            tree_nodes,
            ref_width: self.pool.width,
            bits: self.bits(),
        })
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use super::*;

    /// The node table only grows, and a counter made again from it (what a size-only bake's
    /// checkpoint keeps) interns every map to the root it had, stores nothing for them, and
    /// goes on numbering new nodes where it was. A table with a forward reference or a
    /// repeated node is refused, and so is a node past the table's limit, instead of a
    /// wrapped id.
    #[test]
    fn a_counter_made_again_from_its_node_table_goes_on_where_it_was() {
        use OpacityState::{Opaque as O, Transparent as T, UnknownOpaque as U};
        let level = Level::new(3).unwrap();
        let maps: Vec<Vec<OpacityState>> = (0..40u32)
            .map(|m| {
                (0..64u32)
                    .map(|i| [O, T, U][((i * (m + 3) / 7 + m) % 3) as usize])
                    .collect()
            })
            .collect();
        let local = |states: &[OpacityState]| {
            SceneDagCounter::local_nodes(Format::FourState, states, level).unwrap()
        };
        let mut whole = SceneDagCounter::new(Format::FourState);
        let roots: Vec<u32> = maps
            .iter()
            .map(|m| whole.intern_local(&local(m)).unwrap())
            .collect();
        let mut half = SceneDagCounter::new(Format::FourState);
        for m in &maps[..20] {
            half.intern_local(&local(m)).unwrap();
        }
        let table = half.node_table().to_vec();
        assert_eq!(table[..], whole.node_table()[..table.len()]);
        let mut again = SceneDagCounter::from_node_table(Format::FourState, table, 20).unwrap();
        for (m, &root) in maps[..20].iter().zip(&roots) {
            assert_eq!(again.intern_local(&local(m)).unwrap(), root);
        }
        assert_eq!(again.nodes(), half.nodes(), "a known map stored nodes");
        for (m, &root) in maps[20..].iter().zip(&roots[20..]) {
            assert_eq!(again.intern_local(&local(m)).unwrap(), root);
        }
        assert_eq!(again.node_table(), whole.node_table());
        assert_eq!(again.maps(), 20);

        let mut forward = whole.node_table().to_vec();
        forward[3][2] = 4 + 3;
        assert!(matches!(
            SceneDagCounter::from_node_table(Format::FourState, forward, 1),
            Err(SuccinctError::DagNodeOrder {
                node: 3,
                reference: 7
            })
        ));

        let mut twice = whole.node_table().to_vec();
        twice[5] = twice[2];
        assert!(matches!(
            SceneDagCounter::from_node_table(Format::FourState, twice, 1),
            Err(SuccinctError::DagNodeRepeated {
                node: 5,
                earlier: 2
            })
        ));

        let mut full = SceneDagCounter::new(Format::FourState);
        full.interner.limit = 5;
        let refused = maps
            .iter()
            .map(|m| full.intern_local(&local(m)))
            .find_map(Result::err);
        assert!(
            matches!(refused, Some(SuccinctError::TooManyDagNodes { limit: 5 })),
            "{refused:?}"
        );
        assert_eq!(full.nodes(), 5);
    }

    /// `(level, root)` is how the size-only bake finds repeated maps without keeping them:
    /// against the states themselves (the naive key), two maps of one level get the same root
    /// exactly when their states are equal, and interning a map again stores no node. A map
    /// and its copy one level deeper (every state four times) do share a root, which is why
    /// the level is part of the key.
    #[test]
    fn a_root_identifies_a_map_of_its_level_exactly() {
        use OpacityState::{Opaque as O, Transparent as T, UnknownOpaque as U};
        let quarters = [[O; 4], [T; 4], [O, T, O, T], [T, T, O, U], [U, O, O, O]];
        let level = Level::new(2).unwrap();
        let mut dag = SceneDagCounter::new(Format::FourState);
        let mut root_of: HashMap<Vec<OpacityState>, u32> = HashMap::new();
        let mut states_of: HashMap<u32, Vec<OpacityState>> = HashMap::new();
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..800 {
            let mut states = Vec::new();
            for _ in 0..4 {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                states.extend(quarters[(seed % quarters.len() as u64) as usize]);
            }
            let local = SceneDagCounter::local_nodes(Format::FourState, &states, level).unwrap();
            let nodes = dag.nodes();
            let root = dag.intern_local(&local).unwrap();
            match root_of.get(&states) {
                Some(&first) => {
                    assert_eq!(root, first, "a repeat of {states:?} got another root");
                    assert_eq!(dag.nodes(), nodes, "a repeat stored nodes");
                }
                None => {
                    if let Some(other) = states_of.get(&root) {
                        panic!("{states:?} and {other:?} share root {root}");
                    }
                    root_of.insert(states.clone(), root);
                    states_of.insert(root, states);
                }
            }
        }
        assert!(root_of.len() > 100, "only {} distinct maps", root_of.len());
        // Level 3, each state of a level-2 map four times: the same tree, the same root.
        let (states, &root) = root_of.iter().find(|(s, _)| s.contains(&U)).unwrap();
        let deeper: Vec<OpacityState> = states.iter().flat_map(|&s| [s; 4]).collect();
        let local =
            SceneDagCounter::local_nodes(Format::FourState, &deeper, Level::new(3).unwrap());
        assert_eq!(dag.intern_local(&local.unwrap()).unwrap(), root);
    }
}
