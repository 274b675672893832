//! Opacity states, the 2-state and 4-state formats, and the four special indices.
//!
//! | value | state | 2-state | any-hit shader |
//! | --- | --- | --- | --- |
//! | `0b00` | transparent | yes | skipped, the hit is ignored |
//! | `0b01` | opaque | yes | skipped, the hit is accepted |
//! | `0b10` | unknown-transparent | no | runs (falls back to the alpha test) |
//! | `0b11` | unknown-opaque | no | runs |
//!
//! The low bit of a 4-state value is its 2-state value (the side it leans to), which is what
//! forcing 2-state (`VK_GEOMETRY_INSTANCE_FORCE_OPACITY_MICROMAP_2_STATE_EXT`) reads.

use std::fmt;

/// The opacity of one micro-triangle.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, bytemuck::NoUninit,
)]
#[repr(u8)]
pub enum OpacityState {
    /// Every ray passes.
    Transparent = 0,
    /// Every ray stops.
    Opaque = 1,
    /// Mixed, mostly transparent: the alpha test decides.
    UnknownTransparent = 2,
    /// Mixed, mostly opaque: the alpha test decides.
    UnknownOpaque = 3,
}

impl OpacityState {
    /// All four, by value.
    pub const ALL: [OpacityState; 4] = [
        OpacityState::Transparent,
        OpacityState::Opaque,
        OpacityState::UnknownTransparent,
        OpacityState::UnknownOpaque,
    ];

    /// The state with this 2-bit value; `None` past 3.
    pub const fn from_bits(bits: u8) -> Option<OpacityState> {
        match bits {
            0 => Some(OpacityState::Transparent),
            1 => Some(OpacityState::Opaque),
            2 => Some(OpacityState::UnknownTransparent),
            3 => Some(OpacityState::UnknownOpaque),
            _ => None,
        }
    }

    /// The 2-bit value.
    pub const fn bits(self) -> u8 {
        self as u8
    }

    /// Opaque or transparent, with no fallback needed.
    pub const fn is_known(self) -> bool {
        (self as u8) < 2
    }

    /// The side it leans to: what it becomes in 2-state.
    pub const fn to_two_state(self) -> OpacityState {
        if (self as u8) & 1 == 1 {
            OpacityState::Opaque
        } else {
            OpacityState::Transparent
        }
    }

    /// The state's digit in the CLI's state strings, `'0'..='3'`.
    pub const fn digit(self) -> char {
        (b'0' + self as u8) as char
    }

    /// The state of a digit `'0'..='3'`.
    pub const fn from_digit(c: char) -> Option<OpacityState> {
        match c {
            '0'..='3' => OpacityState::from_bits(c as u8 - b'0'),
            _ => None,
        }
    }
}

impl fmt::Display for OpacityState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            OpacityState::Transparent => "transparent",
            OpacityState::Opaque => "opaque",
            OpacityState::UnknownTransparent => "unknown-transparent",
            OpacityState::UnknownOpaque => "unknown-opaque",
        })
    }
}

/// 2-state (1 bit per micro-triangle) or 4-state (2 bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Format {
    /// `VK_OPACITY_MICROMAP_FORMAT_2_STATE_EXT` (1).
    TwoState,
    /// `VK_OPACITY_MICROMAP_FORMAT_4_STATE_EXT` (2).
    FourState,
}

impl Format {
    /// Bits per micro-triangle: 1 or 2.
    pub const fn bits_per_state(self) -> u32 {
        match self {
            Format::TwoState => 1,
            Format::FourState => 2,
        }
    }

    /// The Vulkan enum value.
    pub const fn vulkan_value(self) -> u32 {
        match self {
            Format::TwoState => 1,
            Format::FourState => 2,
        }
    }

    /// Whether the format can store `state` (2-state holds only the known states).
    pub const fn holds(self, state: OpacityState) -> bool {
        match self {
            Format::TwoState => state.is_known(),
            Format::FourState => true,
        }
    }

    /// The format with `bits` per state; `None` unless 1 or 2.
    pub const fn from_bits_per_state(bits: u32) -> Option<Format> {
        match bits {
            1 => Some(Format::TwoState),
            2 => Some(Format::FourState),
            _ => None,
        }
    }
}

/// An index that stands for a whole triangle in one state, instead of a micromap
/// (`VK_OPACITY_MICROMAP_SPECIAL_INDEX_*_EXT`): `-1 - state`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub struct SpecialIndex(pub OpacityState);

impl SpecialIndex {
    /// The signed index value: -1 transparent, -2 opaque, -3 unknown-transparent,
    /// -4 unknown-opaque.
    pub const fn value(self) -> i32 {
        -1 - self.0 as i32
    }

    /// The special index with this value; `None` outside `-4..=-1`.
    pub const fn from_value(value: i32) -> Option<SpecialIndex> {
        if value >= -4 && value <= -1 {
            match OpacityState::from_bits((-1 - value) as u8) {
                Some(s) => Some(SpecialIndex(s)),
                None => None,
            }
        } else {
            None
        }
    }
}
