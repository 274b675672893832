//! Stage 8: the micromaps a file carries in `EXT_mesh_opacity_micromap` (the draft of
//! KhronosGroup/glTF pull request #2623; the fields and what they become are in
//! `docs/gltf-micromaps.md`).
//!
//! Every field is checked before it is trusted, and a mismatch is a
//! [`SceneError::BadMicromap`] naming the field: a bufferView out of range or with a
//! `byteStride`, a `triangles` view whose length is not a multiple of 8, a level above 12, a
//! format other than 1 and 2, a record whose states run past `data`, usage histograms that do
//! not add up, a primitive that is not a triangle list, a `micromapIndices` count other than
//! the primitive's triangle count, an index past the records.
//!
//! What the scene gets ([`FileMicromaps`]):
//! - one [`Entry`](crate::micromap::micromaps::Entry) per masked triangle, in triangle order;
//!   every instance of a primitive reads the same maps, mirrored where the instance's transform
//!   mirrors (see [`Draw::mirrored`]);
//! - maps deduplicated, uniform ones turned into special indices, exactly as a bake's
//!   ([`MicromapsBuilder`]), so a file that ommscope wrote reads back bit for bit;
//! - a masked primitive without the extension: every triangle unknown-opaque (the alpha test
//!   decides everywhere, as a renderer without a micromap does), with a warning;
//! - a micromap on a primitive whose material is not MASK: ignored with a warning (the tracer
//!   alpha-tests MASK materials only);
//! - a file that mixes 2-state and 4-state records: the 2-state ones widened to 4-state
//!   (lossless), with a warning, since a scene's maps share one format.
//!
//! Cost: O(triangles + record bytes), plus O(4^level) per distinct map that a mirrored
//! instance reads.

use std::collections::{BTreeSet, HashMap};

use super::accessor::Ctx;
use super::buffers::{Buffers, view_bytes};
use super::{SceneError, label};
use crate::micromap::index::Level;
use crate::micromap::micromaps::{MicromapsBuilder, OmmIndex};
use crate::micromap::raw::RawMicromap;
use crate::micromap::state::{Format, OpacityState, SpecialIndex};
use crate::scene::{AlphaMode, Draw, FileMicromaps, Material, Triangle};

/// The extension's name, as `extensionsUsed` and the `extensions` objects spell it.
pub const EXTENSION: &str = "EXT_mesh_opacity_micromap";

/// One micromap triangle record: where its states are, its level and format.
#[derive(Clone, Copy, Debug)]
struct Record {
    offset: usize,
    level: Level,
    format: Format,
}

/// One root micromap: its records and its `data` bytes.
struct Micromap<'b> {
    records: Vec<Record>,
    data: &'b [u8],
}

/// Reads the file's micromaps, if it has any (`None` when the root has no
/// `EXT_mesh_opacity_micromap` object and no primitive names one).
pub(super) fn read(
    document: &gltf::Document,
    buffers: &Buffers<'_>,
    draws: &[Draw],
    triangles: &[Triangle],
    materials: &[Material],
    warnings: &mut Vec<String>,
    file: &str,
) -> Result<Option<FileMicromaps>, SceneError> {
    let fail = |field: String, reason: String| SceneError::BadMicromap {
        file: file.to_owned(),
        field,
        reason,
    };
    let root = document.extension_value(EXTENSION);
    let any_primitive = document
        .meshes()
        .flat_map(|m| m.primitives().collect::<Vec<_>>())
        .any(|p| p.extension_value(EXTENSION).is_some());
    let Some(root) = root else {
        if any_primitive {
            return Err(fail(
                format!("extensions.{EXTENSION}"),
                "a primitive names a micromap, but the root has no micromaps".to_owned(),
            ));
        }
        return Ok(None);
    };
    let micromaps = read_root(document, buffers, root, &fail)?;

    // Which formats are used decides the scene's one format.
    let formats: BTreeSet<u32> = micromaps
        .iter()
        .flat_map(|m| m.records.iter().map(|r| r.format.vulkan_value()))
        .collect();
    let format = if formats.contains(&2) || formats.is_empty() {
        Format::FourState
    } else {
        Format::TwoState
    };
    if formats.len() > 1 {
        warnings.push(format!(
            "{EXTENSION}: the file mixes 2-state and 4-state micromaps; the 2-state ones are \
             read as 4-state"
        ));
    }

    let meshes: Vec<gltf::Mesh> = document.meshes().collect();
    let accessors: Vec<gltf::Accessor> = document.accessors().collect();
    let ctx = Ctx { buffers, file };
    let mut builder = MicromapsBuilder::new();
    // (micromap, record, mirrored) → the index it interned to.
    let mut interned: HashMap<(usize, usize, bool), (OmmIndex, Level)> = HashMap::new();
    let mut levels = BTreeSet::new();
    let mut without = 0usize;
    let mut ignored = BTreeSet::new();
    // Per primitive, its lookup values, read once however many instances draw it.
    type Lookup = Option<(usize, Vec<i64>)>;
    let mut lookups: HashMap<(u32, u32), Lookup> = HashMap::new();
    for draw in draws {
        let material = triangles
            .get(draw.first as usize)
            .and_then(|t| materials.get(t.material as usize));
        let masked = matches!(material.map(|m| m.alpha_mode), Some(AlphaMode::Mask { .. }));
        let key = (draw.mesh, draw.primitive);
        if let std::collections::hash_map::Entry::Vacant(e) = lookups.entry(key) {
            let primitive = meshes
                .get(draw.mesh as usize)
                .and_then(|m| m.primitives().nth(draw.primitive as usize));
            let value = match primitive {
                Some(p) => read_primitive(&p, draw, &micromaps, &accessors, &ctx, &fail)?,
                None => None,
            };
            e.insert(value);
        }
        let lookup = lookups.get(&key).and_then(Option::as_ref);
        if !masked {
            if lookup.is_some() {
                ignored.insert(key);
            }
            continue;
        }
        for t in 0..draw.count {
            let triangle = draw.first + t;
            let (index, level) = match lookup {
                None => {
                    without += 1;
                    let unknown = OmmIndex::Special(SpecialIndex(OpacityState::UnknownOpaque));
                    (unknown, Level::MIN)
                }
                Some((m, values)) => {
                    let value = values[t as usize];
                    match SpecialIndex::from_value(value as i32).filter(|_| value < 0) {
                        Some(special) => (OmmIndex::Special(special), Level::MIN),
                        None => {
                            // In range: checked by `read_primitive`.
                            let record = value as usize;
                            let slot = (*m, record, draw.mirrored);
                            match interned.get(&slot) {
                                Some(&hit) => hit,
                                None => {
                                    let r = micromaps[*m].records[record];
                                    let map = states(&micromaps[*m], r).converted(format);
                                    let map = if draw.mirrored { map.mirrored() } else { map };
                                    let hit = (builder.intern(&map), r.level);
                                    interned.insert(slot, hit);
                                    hit
                                }
                            }
                        }
                    }
                }
            };
            if let OmmIndex::Map(_) = index {
                levels.insert(level.get());
            }
            builder.push(triangle, level, index);
        }
    }
    if without > 0 {
        warnings.push(format!(
            "{EXTENSION}: {without} masked triangles have no micromap in the file; they are \
             unknown-opaque (the alpha test decides everywhere)"
        ));
    }
    for (mesh, primitive) in ignored {
        let name = meshes.get(mesh as usize).and_then(|m| m.name());
        warnings.push(format!(
            "{EXTENSION}: primitive {primitive} of {} has a micromap but its material is not \
             MASK; the micromap is ignored",
            label("mesh", mesh as usize, name)
        ));
    }
    Ok(Some(FileMicromaps {
        micromaps: builder.finish(),
        levels: levels.into_iter().collect(),
        formats: formats.into_iter().collect(),
        records: micromaps.iter().map(|m| m.records.len()).sum(),
    }))
}

/// A record's states as a map, unused bits of the last byte cleared (the extension says they
/// are to be ignored; cleared, equal maps compare equal).
fn states(micromap: &Micromap<'_>, r: Record) -> RawMicromap {
    let len = RawMicromap::byte_len(r.level, r.format);
    let mut bytes = micromap.data[r.offset..r.offset + len].to_vec();
    let used = r.level.micro_triangle_count() as usize * r.format.bits_per_state() as usize;
    if !used.is_multiple_of(8)
        && let Some(last) = bytes.last_mut()
    {
        *last &= (1u8 << (used % 8)) - 1;
    }
    // Cannot fail: the length is the format's.
    RawMicromap::from_bytes(bytes, r.level, r.format)
        .unwrap_or_else(|_| RawMicromap::zeroed(r.level, r.format))
}

/// A JSON value as a non-negative integer index, or why not.
fn index_of(value: Option<&serde_json::Value>) -> Result<usize, String> {
    match value {
        None => Err("is missing".to_owned()),
        Some(v) => v
            .as_u64()
            .and_then(|n| usize::try_from(n).ok())
            .ok_or_else(|| format!("is {v}, not a non-negative integer")),
    }
}

/// The root `micromaps` array, every record checked against its `data` view and the usage
/// histograms checked against the records.
fn read_root<'b>(
    document: &gltf::Document,
    buffers: &'b Buffers<'_>,
    root: &serde_json::Value,
    fail: &impl Fn(String, String) -> SceneError,
) -> Result<Vec<Micromap<'b>>, SceneError> {
    let at = format!("extensions.{EXTENSION}.micromaps");
    let Some(list) = root.get("micromaps").and_then(|m| m.as_array()) else {
        return Err(fail(at, "is missing or not an array".to_owned()));
    };
    let views: Vec<gltf::buffer::View> = document.views().collect();
    let mut out = Vec::with_capacity(list.len().min(1 << 16));
    for (k, m) in list.iter().enumerate() {
        let at = format!("{at}[{k}]");
        let view = |name: &str| -> Result<&'b [u8], SceneError> {
            let field = format!("{at}.{name}");
            let v = index_of(m.get(name)).map_err(|r| fail(field.clone(), r))?;
            let Some(view) = views.get(v) else {
                return Err(fail(
                    field,
                    format!(
                        "bufferView {v} does not exist ({} in the file)",
                        views.len()
                    ),
                ));
            };
            if let Some(stride) = view.stride() {
                return Err(fail(
                    field,
                    format!("bufferView {v} defines byteStride {stride}, which it must not"),
                ));
            }
            view_bytes(view, buffers).map_err(|r| fail(field, r))
        };
        let data = view("data")?;
        let records_bytes = view("triangles")?;
        if records_bytes.len() % 8 != 0 {
            return Err(fail(
                format!("{at}.triangles"),
                format!(
                    "its bufferView holds {} bytes, not a multiple of the 8-byte record",
                    records_bytes.len()
                ),
            ));
        }
        let mut records = Vec::with_capacity(records_bytes.len() / 8);
        let mut histogram: HashMap<(u32, u32), u64> = HashMap::new();
        for (r, b) in records_bytes.chunks_exact(8).enumerate() {
            let field = format!("{at}.triangles record {r}");
            let offset = u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize;
            let level = u16::from_le_bytes([b[4], b[5]]);
            let format = u16::from_le_bytes([b[6], b[7]]);
            let level = Level::new(level as u32).map_err(|_| {
                fail(
                    field.clone(),
                    format!("subdivisionLevel {level} is above 12"),
                )
            })?;
            let format = Format::from_bits_per_state(format as u32)
                .filter(|f| f.vulkan_value() == format as u32)
                .ok_or_else(|| {
                    fail(
                        field.clone(),
                        format!("format {format} is unknown (1: 2-state, 2: 4-state)"),
                    )
                })?;
            let len = RawMicromap::byte_len(level, format);
            if offset.checked_add(len).is_none_or(|end| end > data.len()) {
                return Err(fail(
                    field,
                    format!(
                        "its states (bytes {offset}..{}) run past the data bufferView ({} bytes)",
                        offset as u64 + len as u64,
                        data.len()
                    ),
                ));
            }
            *histogram
                .entry((level.get(), format.vulkan_value()))
                .or_insert(0) += 1;
            records.push(Record {
                offset,
                level,
                format,
            });
        }
        check_usage(m, &at, &histogram, fail)?;
        out.push(Micromap { records, data });
    }
    Ok(out)
}

/// `usageCounts`, `usageLevels` and `usageFormats`: equal lengths, counts ≥ 1, levels ≤ 12,
/// formats 1 or 2, and per (level, format) the counts add up to the records that have it.
fn check_usage(
    m: &serde_json::Value,
    at: &str,
    histogram: &HashMap<(u32, u32), u64>,
    fail: &impl Fn(String, String) -> SceneError,
) -> Result<(), SceneError> {
    let array = |name: &str| -> Result<Vec<u64>, SceneError> {
        let field = format!("{at}.{name}");
        let Some(list) = m.get(name).and_then(|v| v.as_array()) else {
            return Err(fail(field, "is missing or not an array".to_owned()));
        };
        if list.is_empty() {
            return Err(fail(field, "is empty (at least one entry)".to_owned()));
        }
        list.iter()
            .enumerate()
            .map(|(i, v)| {
                v.as_u64().ok_or_else(|| {
                    fail(
                        format!("{field}[{i}]"),
                        format!("{v} is not an integer ≥ 0"),
                    )
                })
            })
            .collect()
    };
    let (counts, levels, formats) = (
        array("usageCounts")?,
        array("usageLevels")?,
        array("usageFormats")?,
    );
    if counts.len() != levels.len() || counts.len() != formats.len() {
        return Err(fail(
            format!("{at}.usageCounts"),
            format!(
                "usageCounts, usageLevels and usageFormats have {}, {} and {} entries; they \
                 must have the same number",
                counts.len(),
                levels.len(),
                formats.len()
            ),
        ));
    }
    let mut sums: HashMap<(u32, u32), u64> = HashMap::new();
    for i in 0..counts.len() {
        if counts[i] == 0 {
            return Err(fail(
                format!("{at}.usageCounts[{i}]"),
                "is 0 (at least 1)".to_owned(),
            ));
        }
        if levels[i] > 12 {
            return Err(fail(
                format!("{at}.usageLevels[{i}]"),
                format!("level {} is above 12", levels[i]),
            ));
        }
        if !matches!(formats[i], 1 | 2) {
            return Err(fail(
                format!("{at}.usageFormats[{i}]"),
                format!("format {} is unknown (1: 2-state, 2: 4-state)", formats[i]),
            ));
        }
        *sums
            .entry((levels[i] as u32, formats[i] as u32))
            .or_insert(0) += counts[i];
    }
    let mut keys: BTreeSet<(u32, u32)> = sums.keys().copied().collect();
    keys.extend(histogram.keys().copied());
    for (level, format) in keys {
        let said = sums.get(&(level, format)).copied().unwrap_or(0);
        let has = histogram.get(&(level, format)).copied().unwrap_or(0);
        if said != has {
            return Err(fail(
                format!("{at}.usageCounts"),
                format!(
                    "the usage entries count {said} micromap triangles of level {level}, \
                     format {format}, but the triangles bufferView has {has}"
                ),
            ));
        }
    }
    Ok(())
}

/// One primitive's extension object: `(micromap, lookup value per triangle)` with every value
/// a special index or a record of that micromap (`micromapBaseTriangle` added); `None`
/// without the extension.
fn read_primitive(
    primitive: &gltf::Primitive,
    draw: &Draw,
    micromaps: &[Micromap<'_>],
    accessors: &[gltf::Accessor],
    ctx: &Ctx<'_>,
    fail: &impl Fn(String, String) -> SceneError,
) -> Result<Option<(usize, Vec<i64>)>, SceneError> {
    let Some(ext) = primitive.extension_value(EXTENSION) else {
        return Ok(None);
    };
    let at = format!(
        "meshes[{}].primitives[{}].extensions.{EXTENSION}",
        draw.mesh, draw.primitive
    );
    if !draw.triangle_list {
        return Err(fail(
            at,
            format!(
                "the primitive draws {:?}; a primitive with a micromap must have mode 4 \
                 (TRIANGLES)",
                primitive.mode()
            ),
        ));
    }
    let m = index_of(ext.get("micromap")).map_err(|r| fail(format!("{at}.micromap"), r))?;
    let Some(micromap) = micromaps.get(m) else {
        return Err(fail(
            format!("{at}.micromap"),
            format!(
                "micromap {m} does not exist ({} in the file)",
                micromaps.len()
            ),
        ));
    };
    let base = match ext.get("micromapBaseTriangle") {
        None => 0,
        Some(v) => index_of(Some(v)).map_err(|r| fail(format!("{at}.micromapBaseTriangle"), r))?,
    };
    let records = micromap.records.len();
    let count = draw.count as usize;
    let values: Vec<i64> = match ext.get("micromapIndices") {
        None => (0..count as i64).collect(),
        Some(v) => {
            let field = format!("{at}.micromapIndices");
            let a = index_of(Some(v)).map_err(|r| fail(field.clone(), r))?;
            let Some(accessor) = accessors.get(a).cloned() else {
                return Err(fail(field, format!("accessor {a} does not exist")));
            };
            if accessor.count() != count {
                return Err(fail(
                    field,
                    format!(
                        "accessor {a} holds {} indices, but the primitive has {count} triangles",
                        accessor.count()
                    ),
                ));
            }
            ctx.micromap_indices(&accessor, &format!("micromapIndices of {at}"))?
        }
    };
    let mut out = Vec::with_capacity(values.len());
    for (t, &value) in values.iter().enumerate() {
        if value < -4 {
            return Err(fail(
                format!("{at}.micromapIndices"),
                format!("triangle {t}'s index {value} is below -4"),
            ));
        }
        if value < 0 {
            out.push(value);
            continue;
        }
        let record = value as u64 + base as u64;
        if record >= records as u64 {
            return Err(fail(
                format!("{at}.micromapIndices"),
                format!(
                    "triangle {t} names micromap triangle {record} (index {value} + base {base}), \
                     but micromap {m} has {records}"
                ),
            ));
        }
        out.push(record as i64);
    }
    Ok(Some((m, out)))
}
