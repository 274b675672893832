//! Why a map could not be encoded, or an encoded tree could not be loaded.

use crate::micromap::state::OpacityState;

/// Why a succinct micromap could not be built or loaded. Loading checks every count and
/// length before it trusts it, so a corrupt tree is one of these, never a panic or an
/// out-of-bounds read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SuccinctError {
    /// The state count is not `4^level`.
    #[error("a level-{level} micromap holds {expected} states, got {got}")]
    WrongStateCount {
        /// Its level.
        level: u32,
        /// `4^level`.
        expected: usize,
        /// How many were given.
        got: usize,
    },
    /// An unknown state in a 2-state map.
    #[error("micro-triangle {index} is {state}, which a 2-state micromap cannot hold")]
    StateNotInFormat {
        /// Where.
        index: usize,
        /// What.
        state: OpacityState,
    },
    /// A word count that does not match a bit length.
    #[error("a bit vector of {len} bits takes {expected} words, got {words}")]
    WordCount {
        /// Words given.
        words: usize,
        /// The bit length.
        len: usize,
        /// `ceil(len / 64)`.
        expected: usize,
    },
    /// The bits end before the tree does.
    #[error("{layout} tree is truncated: it ends after {got} bits, inside its {what}")]
    Truncated {
        /// The layout's name.
        layout: &'static str,
        /// What was being read: "node bits", "values", "directory", "header", ...
        what: &'static str,
        /// The bits present.
        got: u64,
    },
    /// Bits left over after the tree's last field.
    #[error("{layout} tree has {} trailing bits: it ends at bit {expected}, got {got} bits", got - expected)]
    TrailingBits {
        /// The layout's name.
        layout: &'static str,
        /// Where the tree ends.
        expected: u64,
        /// The bits present.
        got: u64,
    },
    /// An internal node where every node must be a leaf (a micro-triangle cannot be split).
    #[error(
        "{layout} tree: the node at bit {position} is internal but lies at the deepest level, {level}"
    )]
    InternalAtDeepestLevel {
        /// The layout's name.
        layout: &'static str,
        /// The node's bit.
        position: u64,
        /// The map's level.
        level: u32,
    },
    /// The level-order rank directory has the wrong number of entries.
    #[error("level-order rank directory has {got} entries, the node bits need {expected}")]
    DirectoryLength {
        /// Entries present.
        got: usize,
        /// Entries the node bits need.
        expected: usize,
    },
    /// A level-order rank directory entry that disagrees with the node bits.
    #[error(
        "level-order rank directory entry {block} holds {stored:#x}, the node bits give {expected:#x}"
    )]
    DirectoryMismatch {
        /// The 256-bit block.
        block: usize,
        /// The entry stored.
        stored: u64,
        /// The entry the node bits give.
        expected: u64,
    },
    /// A level-order header that claims more complete levels than the map has.
    #[error(
        "level-order header claims {full} complete top levels, more than the map's level {level}"
    )]
    TooManyFullLevels {
        /// The header's count.
        full: u32,
        /// The map's level.
        level: u32,
    },
    /// A dag claims more nodes than the tree of its level can have.
    #[error(
        "dag claims {count} nodes, more than the {max} internal nodes a level-{level} tree has"
    )]
    DagTooManyNodes {
        /// The count in the header.
        count: u64,
        /// `(4^level - 1) / 3`.
        max: u64,
        /// The level.
        level: u32,
    },
    /// A dag reference past the last node.
    #[error(
        "dag reference {value} (node {node}, child {child}) names no state and no node: only {limit} values are valid"
    )]
    DagRefOutOfRange {
        /// The node holding it (`u64::MAX` for a root).
        node: u64,
        /// Its child slot (or the root's map number).
        child: u32,
        /// The value.
        value: u64,
        /// `states + nodes`.
        limit: u64,
    },
    /// A dag node that refers to itself or to a later node (which could make a cycle).
    #[error("dag node {node} refers to node {target}, which is not before it")]
    DagForwardRef {
        /// The node.
        node: u64,
        /// The node it refers to.
        target: u64,
    },
    /// A dag node that no root reaches.
    #[error("dag node {node} is reachable from no root")]
    DagUnreachable {
        /// The node.
        node: u64,
    },
    /// A dag map whose tree is deeper than its level allows.
    #[error("dag map {map} is {height} levels deep, past its subdivision level {level}")]
    DagTooDeep {
        /// The map.
        map: usize,
        /// Its depth.
        height: u32,
        /// Its level.
        level: u32,
    },
    /// A scene dag loaded with the wrong number of levels.
    #[error("scene dag header says {maps} maps, but {levels} levels were given")]
    DagMapCount {
        /// Maps in the header.
        maps: u64,
        /// Levels given.
        levels: usize,
    },
    /// Unknown-collapse on a 2-state map.
    #[error(
        "unknown-collapse needs the 4-state format: a 2-state micromap cannot hold unknown states"
    )]
    UnknownNeedsFourState,
    /// Maps of one set in different formats.
    #[error("map {map} is {got:?} but the set is {expected:?}")]
    MixedFormats {
        /// The map.
        map: usize,
        /// Its format.
        got: crate::micromap::state::Format,
        /// The first map's.
        expected: crate::micromap::state::Format,
    },
    /// A child-rank header whose form field names no form.
    #[error("child-rank header holds form {form}: only 0 (tree), 1 (uniform) and 2 (raw) exist")]
    ChildRankForm {
        /// The field's value.
        form: u64,
    },
    /// A child-rank header whose top records lie at or below the deepest level.
    #[error(
        "child-rank header puts its top records at depth {top}, but a level-{level} map's records end at depth {level} - 1"
    )]
    ChildRankTopTooDeep {
        /// The header's `t`.
        top: u32,
        /// The map's level.
        level: u32,
    },
    /// A child-rank record with a field that no built tree holds.
    #[error("child-rank record {record} is malformed: {reason}")]
    ChildRankRecord {
        /// The record's serialized number (top records first).
        record: u64,
        /// What is wrong.
        reason: &'static str,
    },
    /// A child-rank record whose rank field disagrees with the records before it.
    #[error(
        "child-rank record {record} stores rank {stored}, the records before it have {expected} internal children"
    )]
    ChildRankRank {
        /// The record's serialized number.
        record: u64,
        /// The rank stored.
        stored: u64,
        /// The internal children before it.
        expected: u64,
    },
    /// A child-rank header whose deep-record count disagrees with the records' children.
    #[error(
        "child-rank header stores {stored} deep records, but the records have {needed} internal children"
    )]
    ChildRankCount {
        /// `n` in the header.
        stored: u64,
        /// The internal children counted (so far, when past `n`).
        needed: u64,
    },
    /// A scene dag with more distinct nodes than its `u32` references reach.
    #[error(
        "the scene dag holds more than {limit} distinct nodes, past what its 32-bit references \
         reach: bake fewer maps or a lower level"
    )]
    TooManyDagNodes {
        /// The most nodes it takes.
        limit: u64,
    },
    /// A dag node table (a checkpoint's) whose node refers to itself or to a later node.
    #[error("dag node {node} refers to {reference}, which is not a leaf state or an earlier node")]
    DagNodeOrder {
        /// The node's id.
        node: u64,
        /// The reference.
        reference: u64,
    },
    /// A dag node table (a checkpoint's) holding one node twice: a map through either would
    /// no longer be known by its root.
    #[error("dag node {node} repeats node {earlier}")]
    DagNodeRepeated {
        /// The later copy's id.
        node: u64,
        /// The first copy's id.
        earlier: u64,
    },
}
