//! [`Layout`], the names of the layouts (as the CLI spells them), and [`Encoded`], one map in
//! any of them behind one type.

use std::fmt;
use std::str::FromStr;

use crate::micromap::index::{Level, check_point};
use crate::micromap::state::{Format, OpacityState};

use super::bits::BitVec;
use super::child_rank::ChildRank;
use super::compact::Compact;
use super::dag::Dag;
use super::error::SuccinctError;
use super::level_order::LevelOrder;
use super::lossy::{self, LossyBudget, LossyMode, LossyReport};
use super::pyramid::Pyramid;
use super::talk::Talk;
use super::trace::Trace;
use super::tree::{Listing, OpacityTree, TreeStats};

/// A succinct layout. CLI names: `talk`, `compact`, `level-order`, `dag`, `child-rank`, `unknown:N`,
/// `majority:N` (N = the most micro-triangles the lossy collapse may make unknown / wrong).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum Layout {
    /// The talk's preorder tree ([`Talk`]).
    Talk,
    /// No deepest-level node bits, raw fallback ([`Compact`]).
    Compact,
    /// Level order with a rank directory, bounded look-up ([`LevelOrder`]).
    LevelOrder,
    /// Merged identical subtrees ([`Dag`]).
    Dag,
    /// One 32-bit record per internal node, fixed-step look-up built for speed ([`ChildRank`]).
    ChildRank,
    /// Unknown-collapse within `max_changed` micro-triangles made unknown, then compact.
    Unknown {
        /// The bound.
        max_changed: u64,
    },
    /// Majority collapse within `max_changed` micro-triangles made wrong, then compact.
    Majority {
        /// The bound.
        max_changed: u64,
    },
}

impl Layout {
    /// The lossless layouts, in the order tables show them.
    pub const LOSSLESS: [Layout; 5] = [
        Layout::Talk,
        Layout::Compact,
        Layout::LevelOrder,
        Layout::Dag,
        Layout::ChildRank,
    ];

    /// Whether the layout changes states.
    pub const fn is_lossy(self) -> bool {
        matches!(self, Layout::Unknown { .. } | Layout::Majority { .. })
    }

    /// Encodes `states` (one per micro-triangle of `level`, curve order). O(4^L) (lossy:
    /// plus the greedy collapse, [`lossy::collapse`]).
    pub fn build(
        self,
        states: &[OpacityState],
        level: Level,
        format: Format,
    ) -> Result<Encoded, SuccinctError> {
        let lossy = |mode, max_changed| -> Result<Encoded, SuccinctError> {
            let budget = LossyBudget {
                max_changed: Some(max_changed),
                target_bits: None,
            };
            let result = lossy::collapse(states, level, format, mode, budget)?;
            Ok(Encoded::Lossy {
                tree: Compact::build(&result.states, level, format)?,
                report: result.report,
            })
        };
        Ok(match self {
            Layout::Talk => Encoded::Talk(Talk::build(states, level, format)?),
            Layout::Compact => Encoded::Compact(Compact::build(states, level, format)?),
            Layout::LevelOrder => Encoded::LevelOrder(LevelOrder::build(states, level, format)?),
            Layout::Dag => Encoded::Dag(Dag::build(states, level, format)?),
            Layout::ChildRank => Encoded::ChildRank(ChildRank::build(states, level, format)?),
            Layout::Unknown { max_changed } => lossy(LossyMode::UnknownCollapse, max_changed)?,
            Layout::Majority { max_changed } => lossy(LossyMode::Majority, max_changed)?,
        })
    }

    /// A lossless layout's encoding of the map whose (checked) `states` gave `pyramid`
    /// ([`Pyramid::from_states`]): one tree for every layout, O(nodes) each (the raw fallbacks
    /// O(4^L)). A lossy layout collapses `states` first, as [`build`](Self::build).
    pub fn build_from(
        self,
        pyramid: &Pyramid,
        states: &[OpacityState],
        level: Level,
        format: Format,
    ) -> Result<Encoded, SuccinctError> {
        Ok(match self {
            Layout::Talk => Encoded::Talk(Talk::from_pyramid(pyramid, level, format)?),
            Layout::Compact => {
                Encoded::Compact(Compact::from_pyramid(pyramid, states, level, format)?)
            }
            Layout::LevelOrder => {
                Encoded::LevelOrder(LevelOrder::from_pyramid(pyramid, states, level, format)?)
            }
            Layout::Dag => Encoded::Dag(Dag::from_pyramid(pyramid, level, format)?),
            Layout::ChildRank => {
                Encoded::ChildRank(ChildRank::from_pyramid(pyramid, states, level, format)?)
            }
            Layout::Unknown { .. } | Layout::Majority { .. } => {
                self.build(states, level, format)?
            }
        })
    }

    /// Loads serialized bits of this layout (a lossy layout's bits are compact bits; the
    /// loaded form is [`Encoded::Compact`], the report is not stored).
    pub fn load(
        self,
        bits: BitVec,
        level: Level,
        format: Format,
    ) -> Result<Encoded, SuccinctError> {
        Ok(match self {
            Layout::Talk => Encoded::Talk(Talk::from_bits(bits, level, format)?),
            Layout::LevelOrder => Encoded::LevelOrder(LevelOrder::from_bits(bits, level, format)?),
            Layout::Dag => Encoded::Dag(Dag::from_bits(bits, level, format)?),
            Layout::ChildRank => Encoded::ChildRank(ChildRank::from_bits(bits, level, format)?),
            Layout::Compact | Layout::Unknown { .. } | Layout::Majority { .. } => {
                Encoded::Compact(Compact::from_bits(bits, level, format)?)
            }
        })
    }
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Layout::Talk => f.write_str(Talk::NAME),
            Layout::Compact => f.write_str(Compact::NAME),
            Layout::LevelOrder => f.write_str(LevelOrder::NAME),
            Layout::Dag => f.write_str(Dag::NAME),
            Layout::ChildRank => f.write_str(ChildRank::NAME),
            Layout::Unknown { max_changed } => write!(f, "unknown:{max_changed}"),
            Layout::Majority { max_changed } => write!(f, "majority:{max_changed}"),
        }
    }
}

impl FromStr for Layout {
    type Err = String;
    fn from_str(s: &str) -> Result<Layout, String> {
        let expected =
            "expected talk, compact, level-order, dag, child-rank, unknown:N or majority:N";
        let budget = |n: &str| {
            n.parse::<u64>().map_err(|_| {
                format!("layout '{s}': the budget '{n}' is not a whole number of micro-triangles")
            })
        };
        match s.split_once(':') {
            None => match s {
                "talk" => Ok(Layout::Talk),
                "compact" => Ok(Layout::Compact),
                "level-order" => Ok(Layout::LevelOrder),
                "dag" => Ok(Layout::Dag),
                "child-rank" => Ok(Layout::ChildRank),
                "unknown" | "majority" => Err(format!("layout '{s}' needs a budget: '{s}:N'")),
                _ => Err(format!("unknown layout '{s}': {expected}")),
            },
            Some(("unknown", n)) => Ok(Layout::Unknown {
                max_changed: budget(n)?,
            }),
            Some(("majority", n)) => Ok(Layout::Majority {
                max_changed: budget(n)?,
            }),
            Some(_) => Err(format!("unknown layout '{s}': {expected}")),
        }
    }
}

/// One map in any layout.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Encoded {
    /// [`Layout::Talk`].
    Talk(Talk),
    /// [`Layout::Compact`].
    Compact(Compact),
    /// [`Layout::LevelOrder`].
    LevelOrder(LevelOrder),
    /// [`Layout::Dag`].
    Dag(Dag),
    /// [`Layout::ChildRank`].
    ChildRank(ChildRank),
    /// A lossy layout: the collapsed map in compact form, and what the collapse changed.
    Lossy {
        /// The collapsed map.
        tree: Compact,
        /// What changed.
        report: LossyReport,
    },
}

macro_rules! each {
    ($self:ident, $t:ident => $e:expr) => {
        match $self {
            Encoded::Talk($t) => $e,
            Encoded::Compact($t) => $e,
            Encoded::LevelOrder($t) => $e,
            Encoded::Dag($t) => $e,
            Encoded::ChildRank($t) => $e,
            Encoded::Lossy { tree: $t, .. } => $e,
        }
    };
}

impl Encoded {
    /// The lossy collapse's report, for a lossy layout.
    pub fn lossy_report(&self) -> Option<&LossyReport> {
        match self {
            Encoded::Lossy { report, .. } => Some(report),
            _ => None,
        }
    }
}

impl OpacityTree for Encoded {
    /// The layout's name; a lossy one's is its mode (`unknown`, `majority`).
    fn name(&self) -> &'static str {
        match self {
            Encoded::Lossy { report, .. } => report.mode.name(),
            _ => each!(self, t => t.name()),
        }
    }
    fn level(&self) -> Level {
        each!(self, t => t.level())
    }
    fn format(&self) -> Format {
        each!(self, t => t.format())
    }
    fn bits(&self) -> u64 {
        each!(self, t => t.bits())
    }
    fn lookup_index(&self, micro: u32) -> OpacityState {
        each!(self, t => t.lookup_index(micro))
    }
    fn lookup_unchecked(&self, u: f32, v: f32) -> OpacityState {
        each!(self, t => t.lookup_unchecked(u, v))
    }
    fn lookup(&self, u: f32, v: f32) -> Result<OpacityState, crate::micromap::index::IndexError> {
        check_point(u, v)?;
        Ok(self.lookup_unchecked(u, v))
    }
    fn trace_index(&self, micro: u32) -> Trace {
        each!(self, t => t.trace_index(micro))
    }
    fn trace(&self, u: f32, v: f32) -> Result<Trace, crate::micromap::index::IndexError> {
        each!(self, t => t.trace(u, v))
    }
    fn validate(&self) -> Result<TreeStats, SuccinctError> {
        each!(self, t => t.validate())
    }
    fn to_bits(&self) -> BitVec {
        each!(self, t => t.to_bits())
    }
    fn listing(&self) -> Listing {
        each!(self, t => t.listing())
    }
    fn states(&self) -> Vec<OpacityState> {
        each!(self, t => t.states())
    }
}
