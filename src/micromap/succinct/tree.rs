//! What every layout offers: [`OpacityTree`] (size, look-ups, trace, validation,
//! serialization), the [`TreeStats`] that `validate()` returns, and the [`Listing`] that
//! `ommscope tree encode` prints.

use crate::micromap::index::{IndexError, Level, check_point, exact};
use crate::micromap::state::{Format, OpacityState};

use super::bits::BitVec;
use super::error::SuccinctError;
use super::trace::Trace;

/// One triangle's micromap in a succinct layout.
///
/// Every layout answers the same questions as the raw array: for every micro-triangle,
/// `lookup_index(i) == raw[i]`, and `lookup(u, v) == raw[exact::uv2index(u, v)]` (tested for
/// levels 0..=8 on uniform, noisy and blobby maps).
pub trait OpacityTree {
    /// The layout's name (as the CLI spells it).
    fn name(&self) -> &'static str;

    /// The map's subdivision level.
    fn level(&self) -> Level;

    /// The map's format.
    fn format(&self) -> Format;

    /// The exact size in bits of [`OpacityTree::to_bits`]: everything a GPU would need
    /// besides the level and format (which the Vulkan triangle descriptor already holds).
    fn bits(&self) -> u64;

    /// The state of micro-triangle `micro` (bird-curve index). Bits of `micro` above
    /// `2·level` are ignored, so this never panics; see [`OpacityTree::get`] for the checked
    /// form.
    fn lookup_index(&self, micro: u32) -> OpacityState;

    /// The state of micro-triangle `micro`, `None` past `4^level - 1`.
    fn get(&self, micro: u32) -> Option<OpacityState> {
        (micro < self.level().micro_triangle_count()).then(|| self.lookup_index(micro))
    }

    /// The state at barycentric `(u, v)` by the exact bird-curve rule, without checking the
    /// point (never panics; NaN gives an in-range but meaningless answer). The default takes
    /// the full exact index; talk and compact override it with the interleaved stepper.
    fn lookup_unchecked(&self, u: f32, v: f32) -> OpacityState {
        self.lookup_index(exact::uv2index(u, v, self.level()))
    }

    /// The state at barycentric `(u, v)`: [`check_point`], then
    /// [`OpacityTree::lookup_unchecked`].
    fn lookup(&self, u: f32, v: f32) -> Result<OpacityState, IndexError> {
        check_point(u, v)?;
        Ok(self.lookup_unchecked(u, v))
    }

    /// The look-up of micro-triangle `micro` step by step (same masking as `lookup_index`).
    fn trace_index(&self, micro: u32) -> Trace;

    /// The look-up of `(u, v)` step by step; it ends in the state [`OpacityTree::lookup`]
    /// returns.
    fn trace(&self, u: f32, v: f32) -> Result<Trace, IndexError> {
        check_point(u, v)?;
        Ok(self.trace_index(exact::uv2index(u, v, self.level())))
    }

    /// Re-checks the structure from its bits (the checks loading runs) and counts it.
    fn validate(&self) -> Result<TreeStats, SuccinctError>;

    /// The serialized form: the bits whose length [`OpacityTree::bits`] counts, which the
    /// layout's `from_bits` loads back.
    fn to_bits(&self) -> BitVec;

    /// The `tree` and `values` lines of `ommscope tree encode`.
    fn listing(&self) -> Listing;

    /// Every micro-triangle's state in curve order. O(4^L) for every layout (a decode, not
    /// `4^L` look-ups).
    fn states(&self) -> Vec<OpacityState>;
}

/// What `validate()` counts. For a raw fallback, the "tree" is `4^L` leaves at depth `L`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TreeStats {
    /// The layout's name.
    pub layout: &'static str,
    /// The map's level.
    pub level: u32,
    /// Bits per state: 1 or 2.
    pub bits_per_state: u32,
    /// Whether the layout stored the raw array instead of a tree (compact, level-order).
    pub raw_fallback: bool,
    /// Internal nodes (dag: distinct internal nodes stored).
    pub internal: u64,
    /// Leaves (dag: leaf references stored inline).
    pub leaves: u64,
    /// The deepest leaf's depth (dag: the longest path).
    pub depth: u32,
    /// Header bits: the raw-fallback flag, the dag's node count.
    pub header_bits: u64,
    /// Node bits (dag: the root reference and the nodes' child references).
    pub node_bits: u64,
    /// Leaf value bits.
    pub value_bits: u64,
    /// Rank directory bits (level-order).
    pub directory_bits: u64,
    /// The total: `header + node + value + directory`, equal to `bits()`.
    pub bits: u64,
    /// The raw packed array's bits, `4^L · bits_per_state`.
    pub raw_bits: u64,
    /// `bits / 4^L`.
    pub bits_per_micro_triangle: f64,
}

impl TreeStats {
    /// Fills the totals from the parts.
    #[allow(clippy::too_many_arguments)] // one field each; a builder would only rename them
    pub(crate) fn new(
        layout: &'static str,
        level: Level,
        format: Format,
        raw_fallback: bool,
        (internal, leaves, depth): (u64, u64, u32),
        header_bits: u64,
        node_bits: u64,
        value_bits: u64,
        directory_bits: u64,
    ) -> TreeStats {
        let bits = header_bits + node_bits + value_bits + directory_bits;
        let count = level.micro_triangle_count() as u64;
        TreeStats {
            layout,
            level: level.get(),
            bits_per_state: format.bits_per_state(),
            raw_fallback,
            internal,
            leaves,
            depth,
            header_bits,
            node_bits,
            value_bits,
            directory_bits,
            bits,
            raw_bits: count * format.bits_per_state() as u64,
            bits_per_micro_triangle: bits as f64 / count as f64,
        }
    }

    /// Internal nodes plus leaves.
    pub fn nodes(&self) -> u64 {
        self.internal + self.leaves
    }
}

/// The two lines `ommscope tree encode` prints before `bits N`; what they hold for each layout
/// is in that layout's docs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Listing {
    /// The `tree` line: bits as 0/1 characters.
    pub tree: BitVec,
    /// The `values` line: states as digits.
    pub values: Vec<OpacityState>,
}

/// Bits of the raw packed array.
pub(crate) const fn raw_bits(level: Level, format: Format) -> u64 {
    level.micro_triangle_count() as u64 * format.bits_per_state() as u64
}

/// Reads a state of `width` (1 or 2) bits at `pos`; in bounds is the caller's contract.
#[inline]
pub(crate) fn state_at(bits: &BitVec, pos: usize, width: u32) -> OpacityState {
    match bits.bits_at(pos, width) {
        0 => OpacityState::Transparent,
        1 => OpacityState::Opaque,
        2 => OpacityState::UnknownTransparent,
        _ => OpacityState::UnknownOpaque,
    }
}

/// The micro-triangle index with the bits above `2·level` cleared.
#[inline]
pub(crate) const fn mask_index(micro: u32, level: Level) -> u32 {
    micro & (level.micro_triangle_count() - 1)
}
