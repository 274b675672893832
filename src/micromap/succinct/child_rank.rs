//! "child-rank": a look-up built for speed. One 32-bit record per internal node holds which of
//! its four children are internal, the states of the ones that are leaves, and the rank of its
//! first internal child, so a step is one load and a few shifts: no bit-vector rank, no
//! popcount of a word, no separate value array. The top `t` levels are skipped by a complete
//! table of the depth-`t` nodes, so most points end in the first record read (the talk's "Future Work: need a different (succinct)
//! tree"; the record is the LOUDS child bits of [`super::level_order`] grouped by parent, with
//! the rank stored instead of counted).
//!
//! ## Layout
//!
//! ```text
//! bits 0..2  form: 0 tree, 1 uniform, 2 raw (3 is refused)
//! uniform:   bits 2..2+b     the one state (a uniform map, or level 0)
//! raw:       bits 2..        state i at bits 2 + i·b .. 2 + (i+1)·b
//! tree:      bits 2..6       t, the top depth, 0 <= t < L
//!            bits 6..6+2L    n, the deep records
//!            then 4^t top records (the depth-t nodes in curve order), then n deep records
//!            (the internal nodes of depths t+1..L-1 in level order), 32 bits each
//! ```
//!
//! A record, LSB first (bit order as in [`super::bits`]):
//!
//! ```text
//!  bit 31                 12 11   10 9     8 7     6 5     4 3  2  1  0
//!  +-----------------------+-------+-------+-------+-------+--+--+--+--+
//!  | rank R (20 bits)      | s3    | s2    | s1    | s0    |i3|i2|i1|i0|
//!  +-----------------------+-------+-------+-------+-------+--+--+--+--+
//! ```
//!
//! `i_c` = child `c` is internal; `s_c` = its state when a leaf (0 when internal; 2-state
//! maps use the same 2-bit fields, values 0 and 1); `R` = the internal children of the
//! records before this one (top records first): child `c`, when internal, is deep record
//! `R + popcount(i_0..i_{c-1})`. A depth-`t` node that is a leaf, or lies inside a shallower
//! leaf, gets the *uniform* record of its state (no internal child, all four `s` equal).
//! In memory the four uniform records sit before the deep ones, as records `0..4` (a leaf
//! child of state `s` leads to record `s`, whose children are all `s` again), so the record
//! index of a child is `4 + R + …`.
//!
//! Size: `2 + 4 + 2L + 32·(4^t + n)`; `2 + b` for a uniform map; `2 + raw` when the tree
//! would be no smaller than raw (never more than `raw + 2`). A record costs 32 bits where
//! level-order spends about 5 node bits plus the values of its leaf children, so the tree is
//! about 4 times the size of level-order: bought speed, not a smaller tree.
//!
//! `t` is the largest depth below `L` with `4^t` at most a quarter of the map's internal
//! nodes (so the top table adds at most a quarter to the records); if that tree is not
//! smaller than raw, the `t` that makes it smallest, else raw. [`ChildRank::build_with_top`]
//! takes `t` by hand. Measured on the blobby level-8 map of the benchmark (1055 internal
//! nodes): `t` = 0 / 2 / 4 / 5 cost 33782 / 33750 / 38326 / 58582 bits (level-order: 8981,
//! raw: 131072), and the look-up took 2.0 / 1.2 / 0.8 / 0.77 times a raw look-up timed in the
//! same program (a plain timing loop, not the divan benchmark): from `t` = 4 on, nearly every
//! point ends in its top record.
//!
//! ## Look-up
//!
//! ```text
//! i = exact::uv2index(u, v, L)            (the full index, once)
//! rec = top[i >> 2(L - t)]
//! for depth d = t..L:
//!     c = digit d of i                    (2 bits of i, no stepper)
//!     if !i_c: return s_c
//!     rec = records[4 + R + popcount(i_0..i_{c-1})]
//! ```
//!
//! The popcount of at most three bits is a shift of the constant `0x3221_2110`. Every step is
//! one load and about six ALU operations, at most `L - t` steps. (A branch-free variant that
//! always takes `L - t` steps through the uniform records measured 20–60 % slower: the extra
//! loads cost more than the mispredicted exits it saves.) A uniform map answers with no index
//! computed at all. Measured on a 2-core Xeon (blobby 4-state maps, release,
//! `benches/succinct.rs`): see the README table "Succinct trees, look-up and build time".
//! Build: O(4^L), one pass over the node pyramid.
//!
//! ## `tree encode` listing
//!
//! `tree` = the serialized bits up to the records (form, `t`, `n`; the form alone for uniform
//! and raw), `values` = the leaf states of the records in order (child 0..3 of each, internal
//! children skipped; the one state of a uniform map; every state of a raw fallback).

use crate::micromap::index::{Level, exact};
use crate::micromap::state::{Format, OpacityState};

use super::bits::BitVec;
use super::error::SuccinctError;
use super::pyramid::{Pyramid, check_states};
use super::trace::{LeafRead, Read, Trace, TraceStep};
use super::tree::{Listing, OpacityTree, TreeStats, mask_index, raw_bits, state_at};

/// One triangle's micromap in the child-rank layout (module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChildRank {
    level: Level,
    format: Format,
    form: Form,
}

#[derive(Clone, Debug, PartialEq, Eq)]
enum Form {
    /// Every micro-triangle holds this state.
    Uniform(OpacityState),
    /// The raw fallback: the states, without the form bits.
    Raw(BitVec),
    Tree(Tree),
}

#[derive(Clone, Debug, PartialEq, Eq)]
struct Tree {
    /// `t`: the depth of the top records.
    top: u32,
    /// The `4^t` top records.
    top_records: Vec<u32>,
    /// The four uniform records, then the `n` deep records.
    records: Vec<u32>,
}

impl Tree {
    /// `n`.
    fn deep(&self) -> usize {
        self.records.len() - UNIFORM_RECORDS
    }

    fn record_count(&self) -> usize {
        self.top_records.len() + self.deep()
    }
}

/// Width of the form field.
const FORM_BITS: u32 = 2;
const FORM_TREE: u64 = 0;
const FORM_UNIFORM: u64 = 1;
const FORM_RAW: u64 = 2;
/// Width of `t`.
const TOP_BITS: u32 = 4;
/// Width of a record.
const RECORD_BITS: u32 = 32;
/// Where the leaf states start in a record: child `c`'s 2-bit state at `LEAF_SHIFT + 2c`
/// (bits 0..4 are the children's internal flags). Emitted into WGSL as `CR_LEAF_SHIFT`.
pub const LEAF_SHIFT: u32 = 4;
/// Where the rank field starts in a record (`CR_RANK_SHIFT` in WGSL).
pub const RANK_SHIFT: u32 = 12;
/// Deep records the 20-bit rank field can address.
const MAX_DEEP: usize = 1 << (RECORD_BITS - RANK_SHIFT);
/// The uniform records `0..4` in memory (`CR_UNIFORM_RECORDS` in WGSL).
pub const UNIFORM_RECORDS: usize = 4;
/// Nibble `x` = popcount of `x`, for `x < 8` (`CR_POPCOUNT3` in WGSL).
pub const POPCOUNT3: u32 = 0x3221_2110;

/// The record whose four children are leaves of state `s`.
const fn uniform_record(s: u32) -> u32 {
    (s * 0x55) << LEAF_SHIFT
}

/// One step: the record (memory index) of child `c` of `rec`, or the state `0..4` of a leaf
/// child (which is also the index of its uniform record). Branch-free.
#[inline(always)]
fn step(rec: u32, c: u32) -> u32 {
    let internal = (rec >> c) & 1;
    let before = rec & ((1 << c) - 1);
    let child = UNIFORM_RECORDS as u32 + (rec >> RANK_SHIFT) + ((POPCOUNT3 >> (4 * before)) & 0xf);
    let leaf = (rec >> (LEAF_SHIFT + 2 * c)) & 3;
    let pick = internal.wrapping_neg();
    (child & pick) | (leaf & !pick)
}

#[inline(always)]
fn state_of(j: u32) -> OpacityState {
    match j & 3 {
        0 => OpacityState::Transparent,
        1 => OpacityState::Opaque,
        2 => OpacityState::UnknownTransparent,
        _ => OpacityState::UnknownOpaque,
    }
}

/// The raw packed states.
fn raw_form(states: &[OpacityState], level: Level, format: Format) -> BitVec {
    let b = format.bits_per_state();
    let mut bits = BitVec::with_capacity(raw_bits(level, format) as usize);
    for s in states {
        bits.push_bits(s.bits() as u64, b);
    }
    bits
}

/// Header bits of the tree form.
const fn tree_header_bits(level: Level) -> u64 {
    (FORM_BITS + TOP_BITS + 2 * level.get()) as u64
}

impl ChildRank {
    /// The layout's name.
    pub const NAME: &'static str = "child-rank";

    /// Builds the child-rank tree of `states`: uniform when every state is equal, raw when
    /// the tree is no smaller than raw (or needs more than 2^20 deep records). O(4^L).
    pub fn build(
        states: &[OpacityState],
        level: Level,
        format: Format,
    ) -> Result<ChildRank, SuccinctError> {
        check_states(states, level, format)?;
        Self::from_pyramid(&Pyramid::build(states, level), states, level, format)
    }

    /// [`build`](Self::build) from the map's [`Pyramid`] and its states (checked; the raw
    /// fallback reads them). O(nodes + 4^top), or O(4^L) for the raw fallback.
    pub fn from_pyramid(
        pyramid: &Pyramid,
        states: &[OpacityState],
        level: Level,
        format: Format,
    ) -> Result<ChildRank, SuccinctError> {
        let l = level.get();
        let make = |form| ChildRank {
            level,
            format,
            form,
        };
        if let Some(s) = pyramid.node(0, 0) {
            return Ok(make(Form::Uniform(s)));
        }
        // Internal nodes per depth.
        let internal: Vec<usize> = (0..l).map(|d| pyramid.internal_at(d)).collect();
        let total: usize = internal.iter().sum();
        // Records for top depth t: 4^t + the internal nodes below t.
        let records =
            |t: u32| (1usize << (2 * t)) + internal[t as usize + 1..].iter().sum::<usize>();
        let size = |t: u32| tree_header_bits(level) + RECORD_BITS as u64 * records(t) as u64;
        let raw = raw_bits(level, format) + FORM_BITS as u64;
        let fits = |t: u32| size(t) < raw && records(t) - (1 << (2 * t)) < MAX_DEEP;
        let fast = (0..l)
            .rev()
            .find(|&t| 1usize << (2 * t) <= (total / 4).max(1))
            .unwrap_or(0);
        let small = (0..l).min_by_key(|&t| (size(t), t)).unwrap_or(0);
        let top = if fits(fast) {
            fast
        } else if fits(small) {
            small
        } else {
            return Ok(make(Form::Raw(raw_form(states, level, format))));
        };
        Ok(Self::tree(pyramid, level, format, top))
    }

    /// Builds the tree form with the top records at depth `top` (`top < L`), whatever its
    /// size: the size/speed trade-off by hand (a larger `top` costs `3·4^top` records more and
    /// saves look-up steps). A uniform map is still stored as its state; a tree past 2^20
    /// deep records is still raw. O(4^L).
    pub fn build_with_top(
        states: &[OpacityState],
        level: Level,
        format: Format,
        top: u32,
    ) -> Result<ChildRank, SuccinctError> {
        check_states(states, level, format)?;
        let pyramid = Pyramid::build(states, level);
        if let Some(s) = pyramid.node(0, 0) {
            return Ok(ChildRank {
                level,
                format,
                form: Form::Uniform(s),
            });
        }
        if top >= level.get() {
            return Err(SuccinctError::ChildRankTopTooDeep {
                top,
                level: level.get(),
            });
        }
        let tree = Self::tree(&pyramid, level, format, top);
        if tree.deep_records().unwrap_or(0) >= MAX_DEEP {
            return Ok(ChildRank {
                level,
                format,
                form: Form::Raw(raw_form(states, level, format)),
            });
        }
        Ok(tree)
    }

    /// The tree form of a mixed map's pyramid, top records at depth `top < L`.
    fn tree(pyramid: &Pyramid, level: Level, format: Format, top: u32) -> ChildRank {
        let l = level.get();
        let record = |children: [Option<OpacityState>; 4]| -> u32 {
            let mut rec = 0u32;
            for (c, child) in (0u32..).zip(children) {
                match child {
                    None => rec |= 1 << c,
                    Some(s) => rec |= (s.bits() as u32) << (LEAF_SHIFT + 2 * c),
                }
            }
            rec
        };
        // Depth `top` whole: uniform records where a node is a leaf (or under one), the mixed
        // ones' records from their children.
        let mut top_records: Vec<u32> = pyramid
            .dense(top)
            .into_iter()
            .map(|node| node.map_or(0, |s| uniform_record(s.bits() as u32)))
            .collect();
        for (i, children) in pyramid.internal(top) {
            top_records[i as usize] = record(children);
        }
        let mut deep = Vec::new();
        for d in top + 1..l {
            deep.extend(pyramid.internal(d).map(|(_, children)| record(children)));
        }
        let mut rank = 0u32;
        for rec in top_records.iter_mut().chain(deep.iter_mut()) {
            *rec |= rank << RANK_SHIFT;
            rank += (*rec & 0xf).count_ones();
        }
        debug_assert_eq!(rank as usize, deep.len());
        let mut all = (0..UNIFORM_RECORDS as u32)
            .map(uniform_record)
            .collect::<Vec<_>>();
        all.extend(deep);
        ChildRank {
            level,
            format,
            form: Form::Tree(Tree {
                top,
                top_records,
                records: all,
            }),
        }
    }

    /// Loads serialized bits, checking them: the form; for a tree, `t < L`, exactly `4^t + n`
    /// records after the header and nothing after them, every rank equal to the internal
    /// children before its record, no state in an internal child's field (and none past 1 in
    /// a 2-state map), no internal child at the deepest level, and `n` equal to the internal
    /// children the records have. O(bits).
    pub fn from_bits(
        bits: BitVec,
        level: Level,
        format: Format,
    ) -> Result<ChildRank, SuccinctError> {
        let got = bits.len() as u64;
        let truncated = |what| SuccinctError::Truncated {
            layout: Self::NAME,
            what,
            got,
        };
        let exact_end = |expected: u64, what| {
            if got < expected {
                Err(truncated(what))
            } else if got > expected {
                Err(SuccinctError::TrailingBits {
                    layout: Self::NAME,
                    expected,
                    got,
                })
            } else {
                Ok(())
            }
        };
        let make = |form| ChildRank {
            level,
            format,
            form,
        };
        let b = format.bits_per_state();
        let l = level.get();
        let form = bits
            .get_bits(0, FORM_BITS)
            .ok_or_else(|| truncated("header"))?;
        match form {
            FORM_UNIFORM => {
                exact_end((FORM_BITS + b) as u64, "state")?;
                Ok(make(Form::Uniform(state_at(&bits, FORM_BITS as usize, b))))
            }
            FORM_RAW => {
                exact_end(FORM_BITS as u64 + raw_bits(level, format), "raw states")?;
                Ok(make(Form::Raw(bits.slice(FORM_BITS as usize, bits.len()))))
            }
            FORM_TREE => {
                let top = bits
                    .get_bits(FORM_BITS as usize, TOP_BITS)
                    .ok_or_else(|| truncated("header"))? as u32;
                if top >= l {
                    return Err(SuccinctError::ChildRankTopTooDeep { top, level: l });
                }
                let n = bits
                    .get_bits((FORM_BITS + TOP_BITS) as usize, 2 * l)
                    .ok_or_else(|| truncated("header"))?;
                let start = tree_header_bits(level);
                let tops = 1u64 << (2 * top);
                let top_end = start + RECORD_BITS as u64 * tops;
                let end = top_end + RECORD_BITS as u64 * n;
                exact_end(
                    end,
                    if got < top_end {
                        "top records"
                    } else {
                        "records"
                    },
                )?;
                let read =
                    |k: u64| bits.bits_at((start + RECORD_BITS as u64 * k) as usize, 32) as u32;
                let top_records: Vec<u32> = (0..tops).map(read).collect();
                let mut records: Vec<u32> =
                    (0..UNIFORM_RECORDS as u32).map(uniform_record).collect();
                records.extend((tops..tops + n).map(read));
                // Walk the records depth by depth: those of depth d + 1 are the internal
                // children of those of depth d, in order.
                let (mut rank, mut k, mut depth_end) = (0u64, 0u64, tops);
                let mut depth = top;
                while k < depth_end {
                    let rec = if k < tops {
                        top_records[k as usize]
                    } else {
                        records[UNIFORM_RECORDS + (k - tops) as usize]
                    };
                    let position = start + RECORD_BITS as u64 * k;
                    let mask = rec & 0xf;
                    if depth + 1 == l && mask != 0 {
                        return Err(SuccinctError::InternalAtDeepestLevel {
                            layout: Self::NAME,
                            position,
                            level: l,
                        });
                    }
                    for c in 0..4 {
                        let s = (rec >> (LEAF_SHIFT + 2 * c)) & 3;
                        if (mask >> c) & 1 == 1 && s != 0 {
                            return Err(SuccinctError::ChildRankRecord {
                                record: k,
                                reason: "an internal child has a state",
                            });
                        }
                        if s >= 1 << b {
                            return Err(SuccinctError::ChildRankRecord {
                                record: k,
                                reason: "a leaf state is not in the 2-state format",
                            });
                        }
                    }
                    let stored = (rec >> RANK_SHIFT) as u64;
                    if stored != rank {
                        return Err(SuccinctError::ChildRankRank {
                            record: k,
                            stored,
                            expected: rank,
                        });
                    }
                    rank += mask.count_ones() as u64;
                    if rank > n {
                        return Err(SuccinctError::ChildRankCount {
                            stored: n,
                            needed: rank,
                        });
                    }
                    k += 1;
                    if k == depth_end {
                        // The next depth: the internal children of this one.
                        depth_end = tops + rank;
                        depth += 1;
                    }
                }
                if rank != n {
                    return Err(SuccinctError::ChildRankCount {
                        stored: n,
                        needed: rank,
                    });
                }
                Ok(make(Form::Tree(Tree {
                    top,
                    top_records,
                    records,
                })))
            }
            _ => Err(SuccinctError::ChildRankForm { form }),
        }
    }

    /// Whether the raw array is stored instead of a tree.
    pub fn is_raw(&self) -> bool {
        matches!(self.form, Form::Raw(_))
    }

    /// Whether the map is stored as its one state.
    pub fn is_uniform(&self) -> bool {
        matches!(self.form, Form::Uniform(_))
    }

    /// `t`, the depth of the top records (`None` unless a tree is stored).
    pub fn top_depth(&self) -> Option<u32> {
        match &self.form {
            Form::Tree(t) => Some(t.top),
            _ => None,
        }
    }

    /// `n`, the deep records (`None` unless a tree is stored).
    pub fn deep_records(&self) -> Option<usize> {
        match &self.form {
            Form::Tree(t) => Some(t.deep()),
            _ => None,
        }
    }

    /// The one state of a uniform map (`None` unless the uniform form is stored).
    pub fn uniform_state(&self) -> Option<OpacityState> {
        match &self.form {
            Form::Uniform(s) => Some(*s),
            _ => None,
        }
    }

    /// The raw fallback's packed states, `b` bits each in index order (`None` unless raw).
    pub fn raw_states(&self) -> Option<&BitVec> {
        match &self.form {
            Form::Raw(r) => Some(r),
            _ => None,
        }
    }

    /// The `4^t` top records, the depth-`t` nodes in curve order (`None` unless a tree).
    pub fn top_records(&self) -> Option<&[u32]> {
        match &self.form {
            Form::Tree(t) => Some(&t.top_records),
            _ => None,
        }
    }

    /// The records as the look-up indexes them: the four uniform records (`0..4`), then the
    /// `n` deep records in level order (`None` unless a tree). A record's internal child `c`
    /// is record `4 + R + popcount(i_0..i_{c-1})` of this slice.
    pub fn records(&self) -> Option<&[u32]> {
        match &self.form {
            Form::Tree(t) => Some(&t.records),
            _ => None,
        }
    }

    /// The record with serialized number `k` (top records first); `k < 4^t + n` is the
    /// caller's contract.
    fn record(tree: &Tree, k: usize) -> u32 {
        if k < tree.top_records.len() {
            tree.top_records[k]
        } else {
            tree.records[UNIFORM_RECORDS + k - tree.top_records.len()]
        }
    }
}

impl OpacityTree for ChildRank {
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
        match &self.form {
            Form::Uniform(_) => (FORM_BITS + self.format.bits_per_state()) as u64,
            Form::Raw(r) => FORM_BITS as u64 + r.len() as u64,
            Form::Tree(t) => {
                tree_header_bits(self.level) + RECORD_BITS as u64 * t.record_count() as u64
            }
        }
    }

    #[inline]
    fn lookup_index(&self, micro: u32) -> OpacityState {
        let micro = mask_index(micro, self.level);
        let tree = match &self.form {
            Form::Uniform(s) => return *s,
            Form::Raw(r) => {
                let b = self.format.bits_per_state();
                return state_at(r, micro as usize * b as usize, b);
            }
            Form::Tree(t) => t,
        };
        // `shift` = 2·(L - depth): the digit at `depth` is `(micro >> (shift - 2)) & 3`.
        let mut shift = 2 * (self.level.get() - tree.top);
        let mut rec = tree.top_records[(micro >> shift) as usize];
        loop {
            shift -= 2;
            let c = (micro >> shift) & 3;
            if (rec >> c) & 1 == 0 {
                return state_of(rec >> (LEAF_SHIFT + 2 * c));
            }
            rec = tree.records[step(rec, c) as usize];
        }
    }

    /// A uniform map answers without computing the index.
    #[inline]
    fn lookup_unchecked(&self, u: f32, v: f32) -> OpacityState {
        match &self.form {
            Form::Uniform(s) => *s,
            _ => self.lookup_index(exact::uv2index(u, v, self.level)),
        }
    }

    /// The records read, one step each, down to the first leaf child, as the look-up walks.
    /// `t` = the record's serialized number (top records first), `d` = its rank field; the
    /// read is the whole record.
    fn trace_index(&self, micro: u32) -> Trace {
        let b = self.format.bits_per_state();
        let micro = mask_index(micro, self.level);
        let leaf = |depth, node_bit, value_index, value_position, value_width, state| LeafRead {
            depth,
            node_bit,
            value_index,
            value_position,
            value_width,
            state,
        };
        let trace = |steps, leaf| Trace {
            layout: Self::NAME,
            index: micro,
            steps,
            leaf,
        };
        let tree = match &self.form {
            Form::Uniform(s) => return trace(Vec::new(), leaf(0, None, 0, 2, b, *s)),
            Form::Raw(r) => {
                return trace(
                    Vec::new(),
                    leaf(
                        self.level.get(),
                        None,
                        micro as u64,
                        FORM_BITS as u64 + micro as u64 * b as u64,
                        b,
                        state_at(r, micro as usize * b as usize, b),
                    ),
                );
            }
            Form::Tree(t) => t,
        };
        let l = self.level.get();
        let start = tree_header_bits(self.level);
        let tops = tree.top_records.len();
        let mut steps = Vec::new();
        let mut depth = tree.top;
        let mut k = (micro >> (2 * (l - depth))) as usize;
        loop {
            let rec = Self::record(tree, k);
            let position = start + RECORD_BITS as u64 * k as u64;
            let c = (micro >> (2 * (l - 1 - depth))) & 3;
            let rank = (rec >> RANK_SHIFT) as u64;
            let j = step(rec, c);
            let internal = (rec >> c) & 1 == 1;
            // The child's serialized number (only meaningful when it is internal).
            let next = (tops + j as usize).wrapping_sub(UNIFORM_RECORDS);
            steps.push(TraceStep {
                depth,
                t: k as u64,
                d: rank,
                digit: c,
                reads: vec![Read {
                    position,
                    width: RECORD_BITS,
                    value: rec as u64,
                }],
                t_after: if internal { next as u64 } else { u64::MAX },
                d_after: rank,
            });
            depth += 1;
            if !internal {
                return trace(
                    steps,
                    leaf(
                        depth,
                        Some(position + c as u64),
                        k as u64,
                        position + 4 + 2 * c as u64,
                        2,
                        state_of(j),
                    ),
                );
            }
            k = next;
        }
    }

    fn validate(&self) -> Result<TreeStats, SuccinctError> {
        let reloaded = ChildRank::from_bits(self.to_bits(), self.level, self.format)?;
        assert_eq!(&reloaded, self, "a built child-rank tree reloads to itself");
        let header = match &self.form {
            Form::Tree(_) => tree_header_bits(self.level),
            _ => FORM_BITS as u64,
        };
        let (nodes, values) = match &self.form {
            Form::Uniform(_) => (0, self.format.bits_per_state() as u64),
            Form::Raw(r) => (0, r.len() as u64),
            // Per record: 4 child flags and 20 rank bits, 4 inline states of 2 bits.
            Form::Tree(t) => (24 * t.record_count() as u64, 8 * t.record_count() as u64),
        };
        // The tree's shape, from the decoded map.
        let pyramid = Pyramid::build(&self.states(), self.level);
        let (mut internal, mut leaves, mut depth) = (0u64, 0u64, 0u32);
        pyramid.level_order(|d, _, node| match node {
            None => internal += 1,
            Some(_) => {
                leaves += 1;
                depth = d;
            }
        });
        Ok(TreeStats::new(
            Self::NAME,
            self.level,
            self.format,
            self.is_raw(),
            (internal, leaves, depth),
            header,
            nodes,
            values,
            0,
        ))
    }

    fn to_bits(&self) -> BitVec {
        let b = self.format.bits_per_state();
        let mut out = BitVec::with_capacity(self.bits() as usize);
        match &self.form {
            Form::Uniform(s) => {
                out.push_bits(FORM_UNIFORM, FORM_BITS);
                out.push_bits(s.bits() as u64, b);
            }
            Form::Raw(r) => {
                out.push_bits(FORM_RAW, FORM_BITS);
                out.extend_from(r);
            }
            Form::Tree(t) => {
                out.push_bits(FORM_TREE, FORM_BITS);
                out.push_bits(t.top as u64, TOP_BITS);
                out.push_bits(t.deep() as u64, 2 * self.level.get());
                for &rec in t.top_records.iter().chain(&t.records[UNIFORM_RECORDS..]) {
                    out.push_bits(rec as u64, RECORD_BITS);
                }
            }
        }
        out
    }

    /// `tree`: the form bits (and for a tree `t` and `n`). `values`: the records' leaf
    /// states in order, the one state of a uniform map, or every state of a raw fallback.
    fn listing(&self) -> Listing {
        let bits = self.to_bits();
        match &self.form {
            Form::Uniform(s) => Listing {
                tree: bits.prefix(FORM_BITS as usize),
                values: vec![*s],
            },
            Form::Raw(_) => Listing {
                tree: bits.prefix(FORM_BITS as usize),
                values: self.states(),
            },
            Form::Tree(t) => {
                let mut values = Vec::new();
                for &rec in t.top_records.iter().chain(&t.records[UNIFORM_RECORDS..]) {
                    for c in 0..4 {
                        if (rec >> c) & 1 == 0 {
                            values.push(state_of(rec >> (4 + 2 * c)));
                        }
                    }
                }
                Listing {
                    tree: bits.prefix(tree_header_bits(self.level) as usize),
                    values,
                }
            }
        }
    }

    fn states(&self) -> Vec<OpacityState> {
        let count = self.level.micro_triangle_count() as usize;
        let tree = match &self.form {
            Form::Uniform(s) => return vec![*s; count],
            Form::Raw(r) => {
                let b = self.format.bits_per_state();
                return (0..count).map(|i| state_at(r, i * b as usize, b)).collect();
            }
            Form::Tree(t) => t,
        };
        let l = self.level.get();
        let mut out = vec![OpacityState::Transparent; count];
        // (record, curve index) of the current depth's records.
        let mut current: Vec<(u32, usize)> = tree
            .top_records
            .iter()
            .enumerate()
            .map(|(i, &rec)| (rec, i))
            .collect();
        for d in tree.top..l {
            let span = 1usize << (2 * (l - d - 1));
            let mut next = Vec::new();
            for &(rec, i) in &current {
                for c in 0..4u32 {
                    let child = 4 * i + c as usize;
                    let j = step(rec, c);
                    if (rec >> c) & 1 == 1 {
                        next.push((tree.records[j as usize], child));
                    } else {
                        out[child * span..(child + 1) * span].fill(state_of(j));
                    }
                }
            }
            current = next;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_counts_the_internal_children_before_the_digit() {
        // Children 0 and 2 internal, 1 a leaf of state 3, 3 a leaf of state 1, rank 7.
        let rec = 0b0101 | (3 << 6) | (1 << 10) | (7 << RANK_SHIFT);
        assert_eq!(step(rec, 0), 4 + 7);
        assert_eq!(step(rec, 1), 3);
        assert_eq!(step(rec, 2), 4 + 7 + 1);
        assert_eq!(step(rec, 3), 1);
        for x in 0..8u32 {
            assert_eq!((POPCOUNT3 >> (4 * x)) & 0xf, x.count_ones());
        }
        for s in 0..4 {
            assert!((0..4).all(|c| step(uniform_record(s), c) == s));
        }
    }
}
