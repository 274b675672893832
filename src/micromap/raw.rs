//! The packed per-triangle micromap array of the Vulkan format.
//!
//! Layout: micro-triangle `i` (in bird-curve order) holds its state in bits
//! `[i·b, i·b + b)` of the array, `b = 1` (2-state) or `2` (4-state), little-endian: bit `k`
//! of the array is bit `k % 8` of byte `k / 8`. A level-`L` map takes `ceil(4^L · b / 8)`
//! bytes: level 12 is 4 MiB at 4-state (2 MiB at 2-state). Unused high bits of the last byte are ignored on read
//! and zero on write.

use super::index::Level;
use super::state::{Format, OpacityState};

/// Why a raw micromap could not be built.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RawError {
    /// The state count is not `4^level`.
    #[error("a level-{level} micromap holds {expected} states, got {got}")]
    WrongLength {
        /// Its level.
        level: u32,
        /// `4^level`.
        expected: usize,
        /// How many were given.
        got: usize,
    },
    /// The byte count is not `ceil(4^level · b / 8)`.
    #[error("a level-{level} {bits}-bit micromap takes {expected} bytes, got {got}")]
    WrongByteLength {
        /// Its level.
        level: u32,
        /// Bits per state.
        bits: u32,
        /// The right size.
        expected: usize,
        /// The size given.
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
}

/// One triangle's packed opacity micromap.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct RawMicromap {
    level: Level,
    format: Format,
    bytes: Vec<u8>,
}

impl RawMicromap {
    /// Bytes a level-`level` map takes in `format`.
    pub const fn byte_len(level: Level, format: Format) -> usize {
        let bits = level.micro_triangle_count() as usize * format.bits_per_state() as usize;
        bits.div_ceil(8)
    }

    /// Packs `states` (one per micro-triangle, in curve order). O(4^level).
    pub fn from_states(
        states: &[OpacityState],
        level: Level,
        format: Format,
    ) -> Result<RawMicromap, RawError> {
        let expected = level.micro_triangle_count() as usize;
        if states.len() != expected {
            return Err(RawError::WrongLength {
                level: level.get(),
                expected,
                got: states.len(),
            });
        }
        let b = format.bits_per_state() as usize;
        let mut bytes = vec![0u8; Self::byte_len(level, format)];
        for (i, &state) in states.iter().enumerate() {
            if !format.holds(state) {
                return Err(RawError::StateNotInFormat { index: i, state });
            }
            let bit = i * b;
            bytes[bit / 8] |= state.bits() << (bit % 8);
        }
        Ok(RawMicromap {
            level,
            format,
            bytes,
        })
    }

    /// An all-transparent map (every bit zero).
    pub fn zeroed(level: Level, format: Format) -> RawMicromap {
        RawMicromap {
            level,
            format,
            bytes: vec![0; Self::byte_len(level, format)],
        }
    }

    /// Takes an already packed array, checking only its length (every bit pattern is a valid
    /// state in both formats).
    pub fn from_bytes(
        bytes: Vec<u8>,
        level: Level,
        format: Format,
    ) -> Result<RawMicromap, RawError> {
        let expected = Self::byte_len(level, format);
        if bytes.len() != expected {
            return Err(RawError::WrongByteLength {
                level: level.get(),
                bits: format.bits_per_state(),
                expected,
                got: bytes.len(),
            });
        }
        Ok(RawMicromap {
            level,
            format,
            bytes,
        })
    }

    /// The state of micro-triangle `index`; `None` past `4^level - 1`. O(1).
    #[inline]
    pub fn get(&self, index: u32) -> Option<OpacityState> {
        if index >= self.level.micro_triangle_count() {
            return None;
        }
        let b = self.format.bits_per_state();
        let bit = (index * b) as usize;
        let mask = (1u8 << b) - 1;
        OpacityState::from_bits((self.bytes[bit / 8] >> (bit % 8)) & mask)
    }

    /// All states in curve order.
    pub fn states(&self) -> Vec<OpacityState> {
        (0..self.level.micro_triangle_count())
            .filter_map(|i| self.get(i))
            .collect()
    }

    /// The packed bytes.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes
    }

    /// Its level.
    pub fn level(&self) -> Level {
        self.level
    }

    /// Its format.
    pub fn format(&self) -> Format {
        self.format
    }

    /// The same map seen from the triangle with corners 1 and 2 swapped (barycentric
    /// `(u, v)` read as `(v, u)`): what a mirroring instance transform makes of it, since the
    /// loader swaps those corners to keep the winding. Its own inverse. O(4^level).
    ///
    /// Micro-triangle `i` goes to the index of its centroid with `u` and `v` exchanged; the
    /// centroid lies `1 / (3 · 2^level)` inside every micro-edge, far beyond f32 rounding.
    pub fn mirrored(&self) -> RawMicromap {
        let level = self.level;
        let b = self.format.bits_per_state() as usize;
        let mut bytes = vec![0u8; self.bytes.len()];
        for i in 0..level.micro_triangle_count() {
            let Ok(tri) = super::index::MicroTriangle::from_index(i, level) else {
                continue;
            };
            let [u, v] = tri.centroid();
            let j = super::index::exact::uv2index(v as f32, u as f32, level) as usize;
            let state = self.get(i).map_or(0, OpacityState::bits);
            let bit = j * b;
            bytes[bit / 8] |= state << (bit % 8);
        }
        RawMicromap {
            level,
            format: self.format,
            bytes,
        }
    }

    /// The same map in `format`: 2-state to 4-state keeps every state; 4-state to 2-state
    /// keeps each state's lean (its low bit, as forcing 2-state does).
    pub fn converted(&self, format: Format) -> RawMicromap {
        if format == self.format {
            return self.clone();
        }
        let states: Vec<OpacityState> = self
            .states()
            .into_iter()
            .map(|s| if format.holds(s) { s } else { s.to_two_state() })
            .collect();
        // Cannot fail: 4^level states, each one the format holds.
        RawMicromap::from_states(&states, self.level, format)
            .unwrap_or_else(|_| RawMicromap::zeroed(self.level, format))
    }
}
