//! Writing a scene back out as glTF with its micromaps in `EXT_mesh_opacity_micromap` (the
//! draft of KhronosGroup/glTF pull request #2623; `docs/gltf-micromaps.md` maps every field).
//!
//! The source document is copied, not exported again from the flattened [`Scene`]: every
//! node, material, extension and extra stays as it was. What changes:
//!
//! 1. **One buffer.** Every source buffer is copied into one (each at a 16-byte aligned
//!    offset) and every bufferView moved onto it; images referenced by URI are copied in as
//!    bufferViews with their `mimeType` (and, when they had none, their URI as `name`). The output is self-contained wherever it is written:
//!    a `.glb` holds the buffer as its `BIN` chunk, a `.gltf` as one base64 `data:` URI.
//!    An image that cannot be read keeps its URI, with a warning.
//! 2. **The micromaps.** One root micromap holds every distinct map once: `data` (the packed
//!    Vulkan arrays) and `triangles` (8-byte records `u32 dataOffset, u16 subdivisionLevel,
//!    u16 format`), with the usage histograms. Each masked triangle-list primitive gets
//!    `micromap: 0` and a `micromapIndices` accessor of the smallest unsigned type that holds
//!    its indices, special indices as their two's-complement bit patterns.
//! 3. **The extension** is listed in `extensionsUsed` and never in `extensionsRequired`, so
//!    that viewers without it still open the file. Micromaps the source carried are replaced.
//!
//! A primitive is written from its first instance that does not mirror (else its first
//! instance, its maps mirrored back into the file's corner order); every instance of a
//! primitive has the same UVs and so the same maps. Cost: O(file size + map bytes).

use std::collections::{BTreeMap, HashMap};

use serde_json::{Value, json};

use super::load::{EXTENSION, LoadLimits, SceneError, Source, short_uri};
use super::{AlphaMode, Draw, Scene};
use crate::micromap::micromaps::{Micromaps, OmmIndex};
use crate::micromap::raw::RawMicromap;
use crate::micromap::state::{OpacityState, SpecialIndex};

/// Which container to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GltfKind {
    /// Binary glTF: JSON and `BIN` chunks.
    Glb,
    /// JSON glTF, its buffer embedded as a base64 `data:` URI.
    Gltf,
}

impl GltfKind {
    /// The kind an output path's extension names (`.glb` or `.gltf`, any case).
    pub fn of_path(path: &std::path::Path) -> Option<GltfKind> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "glb" => Some(GltfKind::Glb),
            "gltf" => Some(GltfKind::Gltf),
            _ => None,
        }
    }
}

/// Why a scene could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The source scene could not be read again.
    #[error(transparent)]
    Source(#[from] SceneError),
    /// The source document's root is not a JSON object.
    #[error("{file}: the glTF root is not a JSON object")]
    NotAnObject {
        /// The source file.
        file: String,
    },
    /// The output passes a 32-bit limit of the format.
    #[error("the written scene's {what} would be {bytes} bytes, past glTF's 32-bit limit")]
    TooLarge {
        /// What is too large (`BIN chunk`, `micromap data`).
        what: &'static str,
        /// Its size.
        bytes: u64,
    },
}

/// A written scene.
#[derive(Debug)]
pub struct Written {
    /// The file's bytes.
    pub bytes: Vec<u8>,
    /// Micromap triangle records written (distinct maps).
    pub records: usize,
    /// Primitives that got the extension.
    pub primitives: usize,
    /// What was written otherwise than asked (an image kept by URI, a strip left without
    /// micromap).
    pub warnings: Vec<String>,
}

/// Writes `spec` (the scene `scene` was loaded from, under `limits`) with `micromaps` (a bake
/// of `scene`) as `kind`.
pub fn with_micromaps(
    spec: &str,
    limits: &LoadLimits,
    scene: &Scene,
    micromaps: &Micromaps,
    kind: GltfKind,
) -> Result<Written, WriteError> {
    let source = Source::open(spec, limits)?;
    let mut root = source.json.clone();
    if !root.is_object() {
        return Err(WriteError::NotAnObject { file: source.file });
    }
    let mut warnings = Vec::new();
    let mut bin = Bin::default();

    // 1. One buffer: the source buffers, then the images.
    let bases: Vec<u64> = source.buffers.iter().map(|b| bin.append(b, 16)).collect();
    for view in array_mut(&mut root, "bufferViews") {
        remap_buffer(view, &bases);
        if let Some(exts) = view.get_mut("extensions").and_then(Value::as_object_mut) {
            // EXT_meshopt_compression and its kin name a buffer of their own.
            for ext in exts.values_mut() {
                remap_buffer(ext, &bases);
            }
        }
    }
    embed_images(&mut root, &source, &mut bin, &mut warnings);

    // 2. The micromaps.
    remove_extension(&mut root);
    let annotated = add_micromaps(&mut root, scene, micromaps, &mut bin, &mut warnings)?;

    // 3. The buffer itself.
    bin.pad(4);
    let obj = root.as_object_mut().expect("checked above");
    if bin.bytes.is_empty() {
        obj.remove("buffers");
    } else {
        let mut buffer = json!({ "byteLength": bin.bytes.len() });
        if kind == GltfKind::Gltf {
            buffer["uri"] = Value::String(format!(
                "data:application/octet-stream;base64,{}",
                base64::encode(&bin.bytes)
            ));
        }
        obj.insert("buffers".to_owned(), json!([buffer]));
    }
    let bytes = match kind {
        GltfKind::Gltf => serde_json::to_vec_pretty(&root).expect("a JSON value serialises"),
        GltfKind::Glb => glb_bytes(&root, &bin.bytes)?,
    };
    Ok(Written {
        bytes,
        records: annotated.records,
        primitives: annotated.primitives,
        warnings,
    })
}

/// The output buffer being assembled.
#[derive(Default)]
struct Bin {
    bytes: Vec<u8>,
}

impl Bin {
    /// Zero bytes up to a multiple of `align`.
    fn pad(&mut self, align: usize) {
        let len = self.bytes.len().next_multiple_of(align);
        self.bytes.resize(len, 0);
    }

    /// Appends `data` at the next multiple of `align`; returns its offset.
    fn append(&mut self, data: &[u8], align: usize) -> u64 {
        self.pad(align);
        let at = self.bytes.len() as u64;
        self.bytes.extend_from_slice(data);
        at
    }

    /// Appends `data` as a new bufferView of `root`; returns the view's index.
    fn view(&mut self, root: &mut Value, data: &[u8]) -> usize {
        let at = self.append(data, 4);
        let views = array_mut(root, "bufferViews");
        views.push(json!({ "buffer": 0, "byteOffset": at, "byteLength": data.len() }));
        views.len() - 1
    }
}

/// `root[key]` as an array, made empty if missing.
fn array_mut<'v>(root: &'v mut Value, key: &str) -> &'v mut Vec<Value> {
    let obj = root.as_object_mut().expect("the root is an object");
    let slot = obj
        .entry(key.to_owned())
        .or_insert_with(|| Value::Array(Vec::new()));
    if !slot.is_array() {
        *slot = Value::Array(Vec::new());
    }
    slot.as_array_mut().expect("just made an array")
}

/// Moves an object's `buffer` (and `byteOffset`) from source buffer `b` onto the one buffer.
fn remap_buffer(obj: &mut Value, bases: &[u64]) {
    let Some(b) = obj.get("buffer").and_then(Value::as_u64) else {
        return;
    };
    let base = bases.get(b as usize).copied().unwrap_or(0);
    let offset = obj.get("byteOffset").and_then(Value::as_u64).unwrap_or(0);
    obj["buffer"] = json!(0);
    obj["byteOffset"] = json!(offset + base);
}

/// Copies every image that a URI names into a bufferView (data URIs too: one buffer holds
/// everything). An image that cannot be read, or whose type is unknown, keeps its URI.
fn embed_images(root: &mut Value, source: &Source, bin: &mut Bin, warnings: &mut Vec<String>) {
    let count = root
        .get("images")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    for i in 0..count {
        let image = &root["images"][i];
        let Some(uri) = image.get("uri").and_then(Value::as_str).map(str::to_owned) else {
            continue;
        };
        let bytes = match source.image_bytes(&uri) {
            Ok(bytes) => bytes,
            Err(why) => {
                warnings.push(format!("image {i} keeps its URI: {why}"));
                continue;
            }
        };
        let mime = image
            .get("mimeType")
            .and_then(Value::as_str)
            .map(str::to_owned)
            .or_else(|| sniff_mime(&bytes).map(str::to_owned));
        let Some(mime) = mime else {
            warnings.push(format!(
                "image {i} keeps its URI: its type is neither given nor PNG, JPEG, WebP or KTX2"
            ));
            continue;
        };
        let view = bin.view(root, &bytes);
        let image = &mut root["images"][i];
        if let Some(obj) = image.as_object_mut() {
            obj.remove("uri");
            // The name it was known by stays (the loader names a nameless image by its URI).
            if !obj.contains_key("name") {
                obj.insert("name".to_owned(), json!(short_uri(&uri)));
            }
            obj.insert("bufferView".to_owned(), json!(view));
            obj.insert("mimeType".to_owned(), json!(mime));
        }
    }
}

/// An image's MIME type from its magic bytes.
fn sniff_mime(bytes: &[u8]) -> Option<&'static str> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some("image/png")
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        Some("image/jpeg")
    } else if bytes.len() >= 12 && &bytes[..4] == b"RIFF" && &bytes[8..12] == b"WEBP" {
        Some("image/webp")
    } else if bytes.starts_with(b"\xABKTX 20\xBB\r\n\x1a\n") {
        Some("image/ktx2")
    } else {
        None
    }
}

/// Removes the extension wherever the source had it (root, primitives, `extensionsUsed`,
/// `extensionsRequired`), so that what is written is the bake's alone.
fn remove_extension(root: &mut Value) {
    let strip = |obj: &mut Value| {
        if let Some(exts) = obj.get_mut("extensions").and_then(Value::as_object_mut) {
            exts.remove(EXTENSION);
            if exts.is_empty()
                && let Some(o) = obj.as_object_mut()
            {
                o.remove("extensions");
            }
        }
    };
    strip(root);
    for mesh in array_mut(root, "meshes").iter_mut() {
        if let Some(primitives) = mesh.get_mut("primitives").and_then(Value::as_array_mut) {
            primitives.iter_mut().for_each(strip);
        }
    }
    for key in ["extensionsUsed", "extensionsRequired"] {
        let list = array_mut(root, key);
        list.retain(|e| e.as_str() != Some(EXTENSION));
        if list.is_empty() {
            root.as_object_mut().expect("an object").remove(key);
        }
    }
    if array_mut(root, "meshes").is_empty() {
        root.as_object_mut().expect("an object").remove("meshes");
    }
}

/// What [`add_micromaps`] wrote.
struct Annotated {
    records: usize,
    primitives: usize,
}

/// Adds the root micromap and each masked primitive's extension object.
fn add_micromaps(
    root: &mut Value,
    scene: &Scene,
    micromaps: &Micromaps,
    bin: &mut Bin,
    warnings: &mut Vec<String>,
) -> Result<Annotated, WriteError> {
    let mut entry_of = vec![u32::MAX; scene.triangles.len()];
    for (k, e) in micromaps.entries.iter().enumerate() {
        if let Some(slot) = entry_of.get_mut(e.triangle as usize) {
            *slot = k as u32;
        }
    }
    let masked = |d: &Draw| {
        let t = &scene.triangles[d.first as usize];
        matches!(
            scene.materials[t.material as usize].alpha_mode,
            AlphaMode::Mask { .. }
        )
    };
    // Per primitive, the instance it is written from.
    let mut chosen: BTreeMap<(u32, u32), &Draw> = BTreeMap::new();
    for d in scene.draws.iter().filter(|d| d.count > 0 && masked(d)) {
        if !d.triangle_list {
            warnings.push(format!(
                "primitive {} of mesh {} is not a triangle list; EXT_mesh_opacity_micromap \
                 annotates only mode 4 (TRIANGLES), so it is written without micromaps",
                d.primitive, d.mesh
            ));
            continue;
        }
        let slot = chosen.entry((d.mesh, d.primitive)).or_insert(d);
        if slot.mirrored && !d.mirrored {
            *slot = d;
        }
    }
    if chosen.is_empty() {
        return Ok(Annotated {
            records: 0,
            primitives: 0,
        });
    }

    // Records: each distinct (map, mirrored) once.
    let mut data: Vec<u8> = Vec::new();
    let mut records: Vec<u8> = Vec::new();
    let mut usage: BTreeMap<(u32, u32), u64> = BTreeMap::new();
    let mut record_of: HashMap<(u32, bool), u32> = HashMap::new();
    let mut add_record = |map: &RawMicromap, data: &mut Vec<u8>, records: &mut Vec<u8>| {
        let offset = u32::try_from(data.len()).map_err(|_| WriteError::TooLarge {
            what: "micromap data",
            bytes: data.len() as u64,
        })?;
        data.extend_from_slice(map.as_bytes());
        records.extend_from_slice(&offset.to_le_bytes());
        records.extend_from_slice(&(map.level().get() as u16).to_le_bytes());
        records.extend_from_slice(&(map.format().vulkan_value() as u16).to_le_bytes());
        *usage
            .entry((map.level().get(), map.format().vulkan_value()))
            .or_insert(0) += 1;
        Ok::<u32, WriteError>((records.len() / 8 - 1) as u32)
    };
    let mut per_primitive: Vec<((u32, u32), Vec<i64>)> = Vec::new();
    for (&key, d) in &chosen {
        let mut values = Vec::with_capacity(d.count as usize);
        for t in d.first..d.first + d.count {
            let value = match entry_of[t as usize] {
                u32::MAX => SpecialIndex(OpacityState::UnknownOpaque).value() as i64,
                k => match micromaps.entries[k as usize].index {
                    OmmIndex::Special(s) => s.value() as i64,
                    OmmIndex::Map(m) => match record_of.get(&(m, d.mirrored)) {
                        Some(&r) => r as i64,
                        None => {
                            let map = &micromaps.maps[m as usize];
                            let r = if d.mirrored {
                                add_record(&map.mirrored(), &mut data, &mut records)?
                            } else {
                                add_record(map, &mut data, &mut records)?
                            };
                            record_of.insert((m, d.mirrored), r);
                            r as i64
                        }
                    },
                },
            };
            values.push(value);
        }
        per_primitive.push((key, values));
    }
    if records.is_empty() {
        // Every triangle is a special index, but a micromap needs one record: a level-0 one
        // that no triangle uses.
        let format = micromaps
            .format()
            .unwrap_or(crate::micromap::state::Format::FourState);
        let level0 = RawMicromap::zeroed(crate::micromap::index::Level::MIN, format);
        add_record(&level0, &mut data, &mut records)?;
    }
    let record_count = records.len() / 8;

    let data_view = bin.view(root, &data);
    let records_view = bin.view(root, &records);
    let (mut counts, mut levels, mut formats) = (Vec::new(), Vec::new(), Vec::new());
    for ((level, format), n) in usage {
        counts.push(n);
        levels.push(level);
        formats.push(format);
    }
    let micromap = json!({
        "data": data_view,
        "triangles": records_view,
        "usageCounts": counts,
        "usageLevels": levels,
        "usageFormats": formats,
    });

    // The smallest unsigned type whose four top bit patterns stay free for special indices.
    let (component, size) = match record_count {
        n if n <= 252 => (5121, 1usize),
        n if n <= 65532 => (5123, 2),
        _ => (5125, 4),
    };
    let primitives = per_primitive.len();
    for ((mesh, primitive), values) in per_primitive {
        let modulus = 1i128 << (8 * size);
        let mut bytes = Vec::with_capacity(values.len() * size);
        for v in &values {
            let stored = (*v as i128).rem_euclid(modulus) as u64;
            bytes.extend_from_slice(&stored.to_le_bytes()[..size]);
        }
        let view = bin.view(root, &bytes);
        let accessors = array_mut(root, "accessors");
        accessors.push(json!({
            "bufferView": view,
            "componentType": component,
            "count": values.len(),
            "type": "SCALAR",
        }));
        let accessor = accessors.len() - 1;
        // Looked up without indexing: a source that changed since it was loaded must not
        // panic here (serde_json's `IndexMut` does past an array's end).
        let Some(p) = root
            .get_mut("meshes")
            .and_then(|m| m.get_mut(mesh as usize))
            .and_then(|m| m.get_mut("primitives"))
            .and_then(|p| p.get_mut(primitive as usize))
            .filter(|p| p.is_object())
        else {
            warnings.push(format!(
                "primitive {primitive} of mesh {mesh} is not in the source file any more;                  written without its micromaps"
            ));
            continue;
        };
        if !p.get("extensions").is_some_and(Value::is_object) {
            p["extensions"] = json!({});
        }
        p["extensions"][EXTENSION] = json!({ "micromap": 0, "micromapIndices": accessor });
    }

    let obj = root.as_object_mut().expect("an object");
    let exts = obj
        .entry("extensions".to_owned())
        .or_insert_with(|| json!({}));
    if !exts.is_object() {
        *exts = json!({});
    }
    exts[EXTENSION] = json!({ "micromaps": [micromap] });
    array_mut(root, "extensionsUsed").push(json!(EXTENSION));
    Ok(Annotated {
        records: record_count,
        primitives,
    })
}

/// A GLB file: the 12-byte header, the JSON chunk (padded with spaces), the `BIN` chunk
/// (padded with zeros; none when empty). The generated scenes are written through it too.
pub(crate) fn glb_bytes(root: &Value, bin: &[u8]) -> Result<Vec<u8>, WriteError> {
    let mut json = serde_json::to_vec(root).expect("a JSON value serialises");
    json.resize(json.len().next_multiple_of(4), b' ');
    let bin_len = bin.len().next_multiple_of(4);
    let total = 12
        + 8
        + json.len() as u64
        + if bin.is_empty() {
            0
        } else {
            8 + bin_len as u64
        };
    let total = u32::try_from(total).map_err(|_| WriteError::TooLarge {
        what: "GLB file",
        bytes: total,
    })?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin_len as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(bin);
        out.resize(out.len() + (bin_len - bin.len()), 0);
    }
    Ok(out)
}
