//! The `.omm` binary container that `ommscope bake` writes and the app and later commands load.
//!
//! All integers little-endian. Version 1:
//!
//! | offset | size | field |
//! | ---: | ---: | --- |
//! | 0 | 8 | magic `OMMSCOPE` |
//! | 8 | 4 | version (1) |
//! | 12 | 4 | flags (0) |
//! | 16 | 4 | `E`, entry count (masked triangles) |
//! | 20 | 4 | `M`, unique map count |
//! | 24 | 8 | `D`, data bytes |
//! | 32 | 16·M | map records: level `u8`, format `u8` (1 = 2-state, 2 = 4-state), reserved `u16` = 0, byte length `u32`, data offset `u64` |
//! | 32 + 16·M | 12·E | entries: scene triangle `u32`, index `i32` (`>= 0` a map, `-1..=-4` a special index: transparent, opaque, unknown-transparent, unknown-opaque), level `u8`, reserved 3 bytes = 0 |
//! | 32 + 16·M + 12·E | D | the maps' packed Vulkan arrays ([`super::raw`]) |
//! | end − 4 | 4 | CRC-32 (IEEE) of every byte before it |
//!
//! [`decode`] checks every field before it trusts it (sizes against the file length, levels,
//! formats, map lengths, offsets, indices, the checksum), so a corrupt or truncated file is an
//! error that names what is wrong, never an out-of-bounds read.

use super::index::Level;
use super::micromaps::{Entry, Micromaps, OmmIndex};
use super::raw::RawMicromap;
use super::state::{Format, SpecialIndex};

/// The first 8 bytes of every container.
pub const MAGIC: &[u8; 8] = b"OMMSCOPE";
/// The version this code writes and reads.
pub const VERSION: u32 = 1;
const HEADER: usize = 32;
const MAP_RECORD: usize = 16;
const ENTRY_RECORD: usize = 12;

/// Why a container could not be read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ContainerError {
    /// Too short to hold what its header promises.
    #[error("truncated micromap container: {needed} bytes needed, {got} present")]
    Truncated {
        /// Bytes the header implies.
        needed: u64,
        /// Bytes present.
        got: u64,
    },
    /// Longer than its header says.
    #[error("micromap container has {extra} unexpected trailing bytes")]
    TrailingBytes {
        /// Bytes past the end.
        extra: u64,
    },
    /// Not an ommscope container.
    #[error("not an ommscope micromap container (bad magic)")]
    BadMagic,
    /// A version this code does not read.
    #[error("micromap container version {0} is not supported (this build reads version 1)")]
    UnsupportedVersion(u32),
    /// The checksum does not match.
    #[error(
        "micromap container is corrupt: CRC-32 {stored:#010x} stored, {computed:#010x} computed"
    )]
    BadChecksum {
        /// The stored CRC.
        stored: u32,
        /// The CRC of the bytes.
        computed: u32,
    },
    /// A map record is invalid.
    #[error("map {map}: {reason}")]
    BadMap {
        /// Which map.
        map: u32,
        /// What is wrong.
        reason: String,
    },
    /// An entry is invalid.
    #[error("entry {entry}: {reason}")]
    BadEntry {
        /// Which entry.
        entry: u32,
        /// What is wrong.
        reason: String,
    },
}

/// Serialises `micromaps`. O(total bytes).
pub fn encode(micromaps: &Micromaps) -> Vec<u8> {
    let data_len: usize = micromaps.raw_bytes();
    let mut out = Vec::with_capacity(
        HEADER
            + MAP_RECORD * micromaps.maps.len()
            + ENTRY_RECORD * micromaps.entries.len()
            + data_len
            + 4,
    );
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&(micromaps.entries.len() as u32).to_le_bytes());
    out.extend_from_slice(&(micromaps.maps.len() as u32).to_le_bytes());
    out.extend_from_slice(&(data_len as u64).to_le_bytes());
    let mut offset = 0u64;
    for map in &micromaps.maps {
        out.push(map.level().get() as u8);
        out.push(map.format().vulkan_value() as u8);
        out.extend_from_slice(&0u16.to_le_bytes());
        out.extend_from_slice(&(map.as_bytes().len() as u32).to_le_bytes());
        out.extend_from_slice(&offset.to_le_bytes());
        offset += map.as_bytes().len() as u64;
    }
    for e in &micromaps.entries {
        out.extend_from_slice(&e.triangle.to_le_bytes());
        out.extend_from_slice(&e.index.value().to_le_bytes());
        out.push(e.level.get() as u8);
        out.extend_from_slice(&[0, 0, 0]);
    }
    for map in &micromaps.maps {
        out.extend_from_slice(map.as_bytes());
    }
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    let mut x = [0u8; 8];
    x.copy_from_slice(&b[at..at + 8]);
    u64::from_le_bytes(x)
}

/// Reads a container, validating everything (see the module docs).
pub fn decode(bytes: &[u8]) -> Result<Micromaps, ContainerError> {
    let got = bytes.len() as u64;
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        return Err(if bytes.len() < 8 && MAGIC.starts_with(bytes) {
            ContainerError::Truncated {
                needed: HEADER as u64 + 4,
                got,
            }
        } else {
            ContainerError::BadMagic
        });
    }
    if bytes.len() < HEADER + 4 {
        return Err(ContainerError::Truncated {
            needed: HEADER as u64 + 4,
            got,
        });
    }
    let version = u32_at(bytes, 8);
    if version != VERSION {
        return Err(ContainerError::UnsupportedVersion(version));
    }
    let entries = u32_at(bytes, 16) as u64;
    let maps = u32_at(bytes, 20) as u64;
    let data_len = u64_at(bytes, 24);
    let needed = (HEADER as u64)
        .saturating_add(maps.saturating_mul(MAP_RECORD as u64))
        .saturating_add(entries.saturating_mul(ENTRY_RECORD as u64))
        .saturating_add(data_len)
        .saturating_add(4);
    if got < needed {
        return Err(ContainerError::Truncated { needed, got });
    }
    if got > needed {
        return Err(ContainerError::TrailingBytes {
            extra: got - needed,
        });
    }
    let body = bytes.len() - 4;
    let stored = u32_at(bytes, body);
    let computed = crc32fast::hash(&bytes[..body]);
    if stored != computed {
        return Err(ContainerError::BadChecksum { stored, computed });
    }
    let data_start = HEADER + MAP_RECORD * maps as usize + ENTRY_RECORD * entries as usize;
    let data = &bytes[data_start..body];
    let mut out = Micromaps::default();
    for m in 0..maps as usize {
        let at = HEADER + MAP_RECORD * m;
        let bad = |reason: String| ContainerError::BadMap {
            map: m as u32,
            reason,
        };
        let level = Level::new(bytes[at] as u32).map_err(|e| bad(e.to_string()))?;
        let format = Format::from_bits_per_state(bytes[at + 1] as u32).ok_or_else(|| {
            bad(format!(
                "format {} is neither 1 (2-state) nor 2 (4-state)",
                bytes[at + 1]
            ))
        })?;
        let len = u32_at(bytes, at + 4) as u64;
        let offset = u64_at(bytes, at + 8);
        let expected = RawMicromap::byte_len(level, format) as u64;
        if len != expected {
            return Err(bad(format!(
                "holds {len} bytes, a level-{level} map of this format takes {expected}"
            )));
        }
        let end = offset
            .checked_add(len)
            .filter(|&e| e <= data_len)
            .ok_or_else(|| {
                bad(format!(
                    "bytes {offset}..{} lie past the {data_len} data bytes",
                    offset.saturating_add(len)
                ))
            })?;
        let raw =
            RawMicromap::from_bytes(data[offset as usize..end as usize].to_vec(), level, format)
                .map_err(|e| bad(e.to_string()))?;
        out.maps.push(raw);
    }
    for e in 0..entries as usize {
        let at = HEADER + MAP_RECORD * maps as usize + ENTRY_RECORD * e;
        let bad = |reason: String| ContainerError::BadEntry {
            entry: e as u32,
            reason,
        };
        let triangle = u32_at(bytes, at);
        let value = u32_at(bytes, at + 4) as i32;
        let level = Level::new(bytes[at + 8] as u32).map_err(|err| bad(err.to_string()))?;
        let index = if value >= 0 {
            let map = out
                .maps
                .get(value as usize)
                .ok_or_else(|| bad(format!("refers to map {value}, but there are {maps}")))?;
            if map.level() != level {
                return Err(bad(format!(
                    "says level {level}, its map is level {}",
                    map.level()
                )));
            }
            OmmIndex::Map(value as u32)
        } else {
            OmmIndex::Special(SpecialIndex::from_value(value).ok_or_else(|| {
                bad(format!(
                    "index {value} is neither a map nor a special index (-1..=-4)"
                ))
            })?)
        };
        out.entries.push(Entry {
            triangle,
            level,
            index,
        });
    }
    Ok(out)
}
