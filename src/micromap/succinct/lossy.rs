//! Lossy trees, the talk's "Future Work: lossy micromaps?": collapse mixed subtrees into one
//! leaf, under a budget, greedily by bits saved per micro-triangle affected.
//!
//! Two ways to collapse a mixed subtree ([`LossyMode`]):
//!
//! - **unknown-collapse**: into one *unknown* leaf, unknown-opaque if at least half of its
//!   micro-triangles lean opaque (state opaque or unknown-opaque), else unknown-transparent.
//!   The final image stays **exact**: an unknown micro-triangle falls back to the any-hit
//!   shader's alpha test. The cost is GPU work, not correctness: every micro-triangle that was
//!   known and is now unknown runs the any-hit shader. 4-state only.
//! - **majority**: into its majority *known* state (the more frequent of transparent and
//!   opaque; on a tie, the side more micro-triangles lean to). Smaller still, but **wrong** on
//!   every micro-triangle whose state differs (an unknown one forced known counts as wrong:
//!   the alpha test no longer decides it).
//!
//! ## Budget and greedy choice
//!
//! [`LossyBudget`]: at most `max_changed` micro-triangles made unknown (unknown-collapse) or
//! made wrong (majority), counted against the *original* map, and stop as soon as the
//! compact size is at most `target_bits`. Either may be absent. The bound is never exceeded
//! (a collapse that would pass it is skipped; the tests recount it naively).
//!
//! Candidates are the tree's internal nodes. A node's score is `saved / extra`: `saved` =
//! its subtree's current compact bits minus one leaf's bits, `extra` = micro-triangles its
//! collapse adds to the count (collapses with `extra <= 0` come first, by bits saved). After
//! a collapse the node's ancestors are re-scored (a max-heap with version stamps), and a parent
//! whose four children became equal leaves merges for free. O(n log n · L) for `n` internal
//! nodes; ~0.6 ms for a blobby level-8 map, both compact encodings included (2-core Xeon,
//! release).
//!
//! The result is a state array: encode it with any layout. [`LossyReport`] measures it in
//! the compact layout.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::micromap::index::Level;
use crate::micromap::state::{Format, OpacityState};

use super::compact::Compact;
use super::error::SuccinctError;
use super::pyramid::{Pyramid, check_states};
use super::tree::{OpacityTree, raw_bits};

/// How a mixed subtree is collapsed (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum LossyMode {
    /// Into an unknown leaf: exact image, more any-hit work. 4-state only.
    UnknownCollapse,
    /// Into its majority known state: wrong on the minority.
    Majority,
}

impl LossyMode {
    /// `"unknown"` or `"majority"`, as the CLI spells it.
    pub const fn name(self) -> &'static str {
        match self {
            LossyMode::UnknownCollapse => "unknown",
            LossyMode::Majority => "majority",
        }
    }
}

/// The limits of a lossy collapse.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct LossyBudget {
    /// At most this many micro-triangles made unknown (unknown-collapse) or wrong (majority);
    /// `None` = no limit.
    pub max_changed: Option<u64>,
    /// Stop once the compact size is at most this many bits; `None` = collapse while the
    /// bound allows.
    pub target_bits: Option<u64>,
}

/// What a lossy collapse did, recounted from the states.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct LossyReport {
    /// The mode.
    pub mode: LossyMode,
    /// The budget.
    pub budget: LossyBudget,
    /// Compact bits of the original map.
    pub original_bits: u64,
    /// Compact bits of the result.
    pub bits: u64,
    /// Collapses chosen (free merges not counted).
    pub collapses: u32,
    /// Micro-triangles known before and unknown after.
    pub made_unknown: u64,
    /// Micro-triangles known after with a different state than before.
    pub made_wrong: u64,
    /// Micro-triangles unknown before and after, with the other lean.
    pub relabelled: u64,
}

impl LossyReport {
    /// `original_bits - bits`.
    pub fn saved_bits(&self) -> u64 {
        self.original_bits.saturating_sub(self.bits)
    }

    /// The count the budget bounds: `made_unknown` or `made_wrong`.
    pub fn changed(&self) -> u64 {
        match self.mode {
            LossyMode::UnknownCollapse => self.made_unknown,
            LossyMode::Majority => self.made_wrong,
        }
    }
}

/// A lossy map: its states and the report.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Lossy {
    /// The collapsed map's states, curve order.
    pub states: Vec<OpacityState>,
    /// What changed.
    pub report: LossyReport,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Slot {
    Leaf(OpacityState),
    Node(u32),
}

const NO_PARENT: u32 = u32::MAX;

/// One internal node of the original tree.
struct Node {
    parent: u32,
    slot: u8,
    depth: u32,
    start: u32,
    counts: [u32; 4],
    children: [Slot; 4],
    /// Current compact bits of its subtree.
    cost: u64,
    /// Micro-triangles in its subtree now changed (the budget's count).
    affected: i64,
    alive: bool,
    version: u32,
}

/// A heap entry: larger = collapse first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Candidate {
    saved: u64,
    extra: i64,
    node: u32,
    version: u32,
}

impl Ord for Candidate {
    fn cmp(&self, other: &Candidate) -> Ordering {
        let free = |c: &Candidate| c.extra <= 0;
        let by_ratio = match (free(self), free(other)) {
            (true, false) => Ordering::Greater,
            (false, true) => Ordering::Less,
            (true, true) => Ordering::Equal,
            (false, false) => {
                // saved_a / extra_a vs saved_b / extra_b, exactly.
                (self.saved as u128 * other.extra as u128)
                    .cmp(&(other.saved as u128 * self.extra as u128))
            }
        };
        by_ratio
            .then(self.saved.cmp(&other.saved))
            .then(other.node.cmp(&self.node))
            .then(self.version.cmp(&other.version))
    }
}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Candidate) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

struct Collapser {
    mode: LossyMode,
    level: u32,
    b: u64,
    nodes: Vec<Node>,
    heap: BinaryHeap<Candidate>,
    tree_cost: u64,
    changed: i64,
    /// `(start, span, state)` of each chosen collapse, in order.
    applied: Vec<(u32, u32, OpacityState)>,
}

impl Collapser {
    fn leaf_cost(&self, depth: u32) -> u64 {
        (depth < self.level) as u64 + self.b
    }

    fn span(&self, depth: u32) -> u32 {
        1 << (2 * (self.level - depth))
    }

    fn new(states: &[OpacityState], level: Level, format: Format, mode: LossyMode) -> Collapser {
        let pyramid = Pyramid::build(states, level);
        let mut c = Collapser {
            mode,
            level: level.get(),
            b: format.bits_per_state() as u64,
            nodes: Vec::new(),
            heap: BinaryHeap::new(),
            tree_cost: 0,
            changed: 0,
            applied: Vec::new(),
        };
        // Preorder: a parent's id is below its children's.
        let mut stack = vec![(0u32, 0u32, NO_PARENT, 0u8)];
        while let Some((d, i, parent, slot)) = stack.pop() {
            if pyramid.node(d, i).is_some() {
                // Only a uniform root gets here: leaf children are slotted below.
                c.tree_cost = c.leaf_cost(0);
                continue;
            }
            let id = c.nodes.len() as u32;
            let mut children = [Slot::Leaf(OpacityState::Transparent); 4];
            for k in 0..4u32 {
                let child = 4 * i + k;
                match pyramid.node(d + 1, child) {
                    Some(s) => children[k as usize] = Slot::Leaf(s),
                    None => stack.push((d + 1, child, id, k as u8)),
                }
            }
            if parent != NO_PARENT {
                c.nodes[parent as usize].children[slot as usize] = Slot::Node(id);
            }
            c.nodes.push(Node {
                parent,
                slot,
                depth: d,
                start: i * c.span(d),
                counts: [0; 4],
                children,
                cost: 0,
                affected: 0,
                alive: true,
                version: 0,
            });
        }
        for id in (0..c.nodes.len()).rev() {
            let d = c.nodes[id].depth;
            let (mut counts, mut cost) = ([0u32; 4], 1u64);
            for slot in c.nodes[id].children {
                match slot {
                    Slot::Leaf(s) => {
                        counts[s as usize] += c.span(d + 1);
                        cost += c.leaf_cost(d + 1);
                    }
                    Slot::Node(k) => {
                        let k = &c.nodes[k as usize];
                        for (total, part) in counts.iter_mut().zip(k.counts) {
                            *total += part;
                        }
                        cost += k.cost;
                    }
                }
            }
            c.nodes[id].counts = counts;
            c.nodes[id].cost = cost;
        }
        if let Some(root) = c.nodes.first() {
            c.tree_cost = root.cost;
        }
        for id in 0..c.nodes.len() as u32 {
            c.push(id);
        }
        c
    }

    /// The state a collapse of `id` gives, and the budget's count for its subtree after it.
    fn target(&self, id: u32) -> (OpacityState, i64) {
        let [t, o, ut, uo] = self.nodes[id as usize].counts.map(|x| x as i64);
        match self.mode {
            LossyMode::UnknownCollapse => {
                let s = if o + uo >= t + ut {
                    OpacityState::UnknownOpaque
                } else {
                    OpacityState::UnknownTransparent
                };
                (s, t + o)
            }
            LossyMode::Majority => {
                let opaque = o > t || (o == t && o + uo >= t + ut);
                let total = t + o + ut + uo;
                if opaque {
                    (OpacityState::Opaque, total - o)
                } else {
                    (OpacityState::Transparent, total - t)
                }
            }
        }
    }

    fn push(&mut self, id: u32) {
        let node = &self.nodes[id as usize];
        let (_, after) = self.target(id);
        self.heap.push(Candidate {
            saved: node.cost - self.leaf_cost(node.depth),
            extra: after - node.affected,
            node: id,
            version: node.version,
        });
    }

    fn kill_subtree(&mut self, id: u32) {
        let mut stack = vec![id];
        while let Some(k) = stack.pop() {
            let node = &mut self.nodes[k as usize];
            node.alive = false;
            for slot in node.children {
                if let Slot::Node(c) = slot {
                    stack.push(c);
                }
            }
        }
    }

    /// Replaces `id`'s subtree by a leaf of state `s`, merging up while a parent's four
    /// children become equal leaves, then re-scores the ancestors.
    fn collapse(&mut self, id: u32, s: OpacityState, after: i64) {
        let node = &self.nodes[id as usize];
        self.applied.push((node.start, self.span(node.depth), s));
        self.changed += after - node.affected;
        let (mut id, mut after) = (id, after);
        loop {
            self.kill_subtree(id);
            let node = &self.nodes[id as usize];
            let dc = self.leaf_cost(node.depth) as i64 - node.cost as i64;
            let da = after - node.affected;
            self.tree_cost = (self.tree_cost as i64 + dc) as u64;
            let (parent, slot) = (node.parent, node.slot);
            if parent == NO_PARENT {
                return;
            }
            self.nodes[parent as usize].children[slot as usize] = Slot::Leaf(s);
            let mut a = parent;
            while a != NO_PARENT {
                let n = &mut self.nodes[a as usize];
                n.cost = (n.cost as i64 + dc) as u64;
                n.affected += da;
                a = n.parent;
            }
            let p = &self.nodes[parent as usize];
            if p.children.iter().all(|&c| c == Slot::Leaf(s)) {
                (id, after) = (parent, p.affected);
                continue;
            }
            let mut a = parent;
            while a != NO_PARENT {
                self.nodes[a as usize].version += 1;
                self.push(a);
                a = self.nodes[a as usize].parent;
            }
            return;
        }
    }
}

/// Collapses mixed subtrees of `states` (a level-`level` map in `format`) within `budget`.
/// Errors: a malformed map, or unknown-collapse on a 2-state map. O(4^L + n log n · L).
pub fn collapse(
    states: &[OpacityState],
    level: Level,
    format: Format,
    mode: LossyMode,
    budget: LossyBudget,
) -> Result<Lossy, SuccinctError> {
    check_states(states, level, format)?;
    if mode == LossyMode::UnknownCollapse && format == Format::TwoState {
        return Err(SuccinctError::UnknownNeedsFourState);
    }
    let raw = raw_bits(level, format);
    let mut c = Collapser::new(states, level, format, mode);
    let size = |c: &Collapser| 1 + c.tree_cost.min(raw);
    let mut collapses = 0u32;
    while let Some(cand) = c.heap.pop() {
        if budget.target_bits.is_some_and(|t| size(&c) <= t) {
            break;
        }
        let node = &c.nodes[cand.node as usize];
        if !node.alive || node.version != cand.version {
            continue;
        }
        let (s, after) = c.target(cand.node);
        let extra = after - node.affected;
        if budget
            .max_changed
            .is_some_and(|max| c.changed + extra > max as i64)
        {
            continue;
        }
        c.collapse(cand.node, s, after);
        collapses += 1;
    }
    let mut out = states.to_vec();
    for &(start, span, s) in &c.applied {
        out[start as usize..(start + span) as usize].fill(s);
    }
    let mut report = LossyReport {
        mode,
        budget,
        original_bits: Compact::build(states, level, format)?.bits(),
        bits: Compact::build(&out, level, format)?.bits(),
        collapses,
        made_unknown: 0,
        made_wrong: 0,
        relabelled: 0,
    };
    for (&before, &after) in states.iter().zip(&out) {
        if before == after {
            continue;
        }
        match (before.is_known(), after.is_known()) {
            (true, false) => report.made_unknown += 1,
            (_, true) => report.made_wrong += 1,
            (false, false) => report.relabelled += 1,
        }
    }
    debug_assert_eq!(
        report.changed() as i64,
        c.changed,
        "the tracked count is the recount"
    );
    debug_assert_eq!(
        report.bits,
        size(&c),
        "the tracked size is the compact size"
    );
    Ok(Lossy {
        states: out,
        report,
    })
}
