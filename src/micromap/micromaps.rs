//! A baked scene's micromaps: one entry per masked triangle (a special index or a reference to
//! a map), and the unique maps, each stored once however many triangles use it (as the NVIDIA
//! OMM SDK and production bakers deduplicate).

use std::collections::HashMap;

use super::index::Level;
use super::raw::RawMicromap;
use super::state::{Format, OpacityState, SpecialIndex};

/// What a triangle's micromap index holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub enum OmmIndex {
    /// The whole triangle is in one state.
    Special(SpecialIndex),
    /// Index into [`Micromaps::maps`].
    Map(u32),
}

impl OmmIndex {
    /// The signed value Vulkan stores: `>= 0` a map, `-1..=-4` a special index.
    pub fn value(self) -> i32 {
        match self {
            OmmIndex::Special(s) => s.value(),
            OmmIndex::Map(m) => m as i32,
        }
    }
}

/// One masked triangle's micromap.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Entry {
    /// The scene triangle it belongs to.
    pub triangle: u32,
    /// The subdivision level chosen for it (kept for special indices too).
    pub level: Level,
    /// Its map or special index.
    pub index: OmmIndex,
}

/// The micromaps of a scene: entries in triangle order, unique maps in first-use order.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Micromaps {
    /// One per masked triangle.
    pub entries: Vec<Entry>,
    /// The unique maps.
    pub maps: Vec<RawMicromap>,
}

/// Builds [`Micromaps`], turning uniform triangles into special indices and storing identical
/// maps (same level, format and states) once. Hashing is over the packed bytes.
#[derive(Debug, Default)]
pub struct MicromapsBuilder {
    out: Micromaps,
    ids: HashMap<RawMicromap, u32>,
}

impl MicromapsBuilder {
    /// An empty builder.
    pub fn new() -> MicromapsBuilder {
        MicromapsBuilder::default()
    }

    /// Adds triangle `triangle`'s states (one per micro-triangle of `level`, curve order).
    /// The map is copied only when it is new.
    pub fn add(&mut self, triangle: u32, level: Level, map: &RawMicromap) {
        let index = self.intern(map);
        self.push(triangle, level, index);
    }

    /// The index `map` gets: a special index when it is uniform, else the id of the stored
    /// copy (stored now if it is new). Adds no entry.
    pub fn intern(&mut self, map: &RawMicromap) -> OmmIndex {
        match uniform_state(map) {
            Some(state) => OmmIndex::Special(SpecialIndex(state)),
            None => match self.ids.get(map) {
                Some(&id) => OmmIndex::Map(id),
                None => {
                    let id = self.out.maps.len() as u32;
                    self.ids.insert(map.clone(), id);
                    self.out.maps.push(map.clone());
                    OmmIndex::Map(id)
                }
            },
        }
    }

    /// Adds an entry for `triangle` with an index that [`intern`](Self::intern) gave.
    pub fn push(&mut self, triangle: u32, level: Level, index: OmmIndex) {
        self.out.entries.push(Entry {
            triangle,
            level,
            index,
        });
    }

    /// Entries added so far.
    pub fn len(&self) -> usize {
        self.out.entries.len()
    }

    /// Whether no entry has been added.
    pub fn is_empty(&self) -> bool {
        self.out.entries.is_empty()
    }

    /// The finished set.
    pub fn finish(self) -> Micromaps {
        self.out
    }
}

/// The one state of a map whose micro-triangles all agree.
fn uniform_state(map: &RawMicromap) -> Option<OpacityState> {
    let first = map.get(0)?;
    let count = map.level().micro_triangle_count();
    // Compare whole bytes where the pattern allows, then the tail state by state.
    let bits = map.format().bits_per_state();
    let per_byte = 8 / bits;
    let pattern = (0..per_byte).fold(0u8, |acc, k| acc | (first.bits() << (k * bits)));
    let full_bytes = (count / per_byte) as usize;
    if map.as_bytes()[..full_bytes].iter().any(|&b| b != pattern) {
        return None;
    }
    (full_bytes as u32 * per_byte..count)
        .all(|i| map.get(i) == Some(first))
        .then_some(first)
}

impl Micromaps {
    /// The format of the maps (all maps of one bake share it); `None` when there are none.
    pub fn format(&self) -> Option<Format> {
        self.maps.first().map(|m| m.format())
    }

    /// Bytes of the unique maps in the Vulkan packed layout.
    pub fn raw_bytes(&self) -> usize {
        self.maps.iter().map(|m| m.as_bytes().len()).sum()
    }

    /// Bytes the maps would take without reuse (one map per non-special triangle).
    pub fn raw_bytes_without_reuse(&self) -> usize {
        self.entries
            .iter()
            .filter_map(|e| match e.index {
                OmmIndex::Map(m) => Some(self.maps[m as usize].as_bytes().len()),
                OmmIndex::Special(_) => None,
            })
            .sum()
    }

    /// The state a triangle's entry gives micro-triangle `micro` (for a special index, its state).
    pub fn state(&self, entry: &Entry, micro: u32) -> Option<OpacityState> {
        match entry.index {
            OmmIndex::Special(s) => Some(s.0),
            OmmIndex::Map(m) => self.maps.get(m as usize)?.get(micro),
        }
    }
}
