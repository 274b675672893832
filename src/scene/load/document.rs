//! Stage 1: the container and the JSON document.
//!
//! A `.glb` is split into its chunks here (not by `gltf::Glb`, whose header arithmetic can
//! overflow on a truncated file); the JSON is parsed with `gltf::json`, checked for references
//! that the `gltf` crate's own validation would index without checking (a POSITION accessor
//! that does not exist), then validated.

use gltf::json;
use gltf::json::validation::{Error as ValidationError, Validate};

use super::{SceneError, label};

/// `extensionsRequired` entries that the loader honours or may safely ignore: the ones it
/// implements (UV transform, lights, quantized attributes) and material extensions that only
/// change shading, never the base-colour alpha that the alpha test reads.
const SUPPORTED_REQUIRED_EXTENSIONS: &[&str] = &[
    "KHR_texture_transform",
    "KHR_lights_punctual",
    "KHR_mesh_quantization",
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_materials_volume",
    "KHR_materials_ior",
    "KHR_materials_specular",
    "KHR_materials_clearcoat",
    "KHR_materials_sheen",
    "KHR_materials_iridescence",
    "KHR_materials_anisotropy",
    "KHR_materials_dispersion",
    "KHR_materials_unlit",
];

/// GLB chunk type `JSON`.
const CHUNK_JSON: u32 = 0x4E4F_534A;
/// GLB chunk type `BIN\0`.
const CHUNK_BIN: u32 = 0x004E_4942;

/// Parses a `.gltf` or `.glb` file's bytes into a validated document and the GLB `BIN` chunk
/// (`None` for a `.gltf`, or a `.glb` without one).
pub(super) fn parse<'a>(
    bytes: &'a [u8],
    file: &str,
) -> Result<(gltf::Document, Option<&'a [u8]>), SceneError> {
    let (json_bytes, blob) = json_and_blob(bytes, file)?;
    let root: json::Root =
        json::deserialize::from_slice(json_bytes).map_err(|error| SceneError::Json {
            file: file.to_owned(),
            error,
        })?;
    check_extensions(&root, file)?;
    check_references(&root, file)?;
    validate(&root, file)?;
    Ok((gltf::Document::from_json_without_validation(root), blob))
}

/// The JSON text (a `.gltf`'s bytes, or a `.glb`'s JSON chunk, without a byte-order mark or
/// trailing NUL padding) and the GLB `BIN` chunk, with no parsing: what [`parse`] parses, and
/// what the glTF writer copies.
pub(in crate::scene) fn json_and_blob<'a>(
    bytes: &'a [u8],
    file: &str,
) -> Result<(&'a [u8], Option<&'a [u8]>), SceneError> {
    not_a_scene(bytes, file)?;
    let (json_bytes, blob) = if bytes.starts_with(b"glTF") {
        split_glb(bytes, file)?
    } else {
        (bytes, None)
    };
    // The spec forbids a byte-order mark but lets readers skip one; some exporters pad the GLB
    // JSON chunk with NULs instead of spaces.
    let json_bytes = json_bytes
        .strip_prefix(b"\xEF\xBB\xBF")
        .unwrap_or(json_bytes);
    let json_bytes = match json_bytes.iter().rposition(|&b| b != 0) {
        Some(last) => &json_bytes[..=last],
        None => &[],
    };
    Ok((json_bytes, blob))
}

/// Recognises, by their magic bytes, files that ommscope knows and that are not scenes: its own
/// micromap container (`OMMSCOPE`), and PNG and JPEG images.
fn not_a_scene(bytes: &[u8], file: &str) -> Result<(), SceneError> {
    let (what, hint) = if bytes.starts_with(crate::micromap::container::MAGIC) {
        (
            "an ommscope micromap container (.omm, magic OMMSCOPE)",
            "give the .gltf or .glb scene it was baked from",
        )
    } else if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        ("a PNG image", "give the .gltf or .glb scene that uses it")
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        ("a JPEG image", "give the .gltf or .glb scene that uses it")
    } else {
        return Ok(());
    };
    Err(SceneError::NotAScene {
        file: file.to_owned(),
        what: what.to_owned(),
        hint: hint.to_owned(),
    })
}

/// Splits a GLB file (12-byte header `glTF`, version 2, length; then chunks of
/// `length, type, data`) into its JSON chunk and optional `BIN` chunk. Chunks of unknown type
/// are skipped, as the spec asks.
fn split_glb<'a>(bytes: &'a [u8], file: &str) -> Result<(&'a [u8], Option<&'a [u8]>), SceneError> {
    let fail = |reason: String| SceneError::Glb {
        file: file.to_owned(),
        reason,
    };
    let word = |at: usize| -> Option<u32> {
        let b = bytes.get(at..at.checked_add(4)?)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(fail(format!(
            "the file is {} bytes long, shorter than the 12-byte GLB header",
            bytes.len()
        )));
    };
    if version != 2 {
        return Err(fail(format!(
            "GLB version {version}; only version 2 is supported"
        )));
    }
    let length = length as usize;
    if length > bytes.len() {
        return Err(fail(format!(
            "the header says the file is {length} bytes long, but it has {} (truncated?)",
            bytes.len()
        )));
    }
    let mut json = None;
    let mut bin = None;
    let mut at = 12usize;
    while at < length {
        let (Some(chunk_length), Some(chunk_type)) = (word(at), word(at + 4)) else {
            return Err(fail(format!("the chunk header at byte {at} is cut off")));
        };
        let start = at + 8;
        let end = start
            .checked_add(chunk_length as usize)
            .filter(|&end| end <= length)
            .ok_or_else(|| {
                fail(format!(
                    "the chunk at byte {at} claims {chunk_length} bytes, but only {} remain",
                    length.saturating_sub(start)
                ))
            })?;
        let data = &bytes[start..end];
        match chunk_type {
            CHUNK_JSON if json.is_none() && at == 12 => json = Some(data),
            _ if json.is_none() => {
                return Err(fail("the first chunk is not the JSON chunk".to_owned()));
            }
            CHUNK_BIN if bin.is_none() => bin = Some(data),
            _ => {}
        }
        at = end;
    }
    match json {
        Some(json) => Ok((json, bin)),
        None => Err(fail("there is no JSON chunk".to_owned())),
    }
}

/// Refuses files that require an extension the loader cannot honour.
fn check_extensions(root: &json::Root, file: &str) -> Result<(), SceneError> {
    match root
        .extensions_required
        .iter()
        .find(|ext| !SUPPORTED_REQUIRED_EXTENSIONS.contains(&ext.as_str()))
    {
        Some(extension) => Err(SceneError::UnsupportedExtension {
            file: file.to_owned(),
            extension: extension.clone(),
        }),
        None => Ok(()),
    }
}

/// Checks the references that get their own error variant (and one that the `gltf` crate's
/// validation would otherwise index out of range: a primitive's POSITION accessor).
fn check_references(root: &json::Root, file: &str) -> Result<(), SceneError> {
    let accessors = root.accessors.len();
    for (m, mesh) in root.meshes.iter().enumerate() {
        let mesh_label = label("mesh", m, mesh.name.as_deref());
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let attributes = primitive.attributes.iter().map(|(semantic, index)| {
                let semantic = match semantic {
                    json::validation::Checked::Valid(semantic) => semantic.to_string(),
                    json::validation::Checked::Invalid => "(invalid)".to_owned(),
                };
                (format!("attribute {semantic}"), index.value())
            });
            let indices = primitive
                .indices
                .map(|index| ("the indices".to_owned(), index.value()));
            for (what, accessor) in attributes.chain(indices) {
                if accessor >= accessors {
                    return Err(SceneError::AccessorIndex {
                        file: file.to_owned(),
                        user: format!("{what} of primitive {p} of {mesh_label}"),
                        accessor,
                        count: accessors,
                    });
                }
            }
        }
    }
    for (t, texture) in root.textures.iter().enumerate() {
        let image = texture.source.value();
        if image >= root.images.len() {
            return Err(SceneError::ImageIndex {
                file: file.to_owned(),
                texture: t,
                image,
                count: root.images.len(),
            });
        }
    }
    Ok(())
}

/// Runs the `gltf` crate's validation. Two kinds of report are dropped: unsupported
/// `extensionsRequired` (already decided by [`check_extensions`]) and missing or malformed
/// POSITION `min`/`max` (required by the spec, but unused here and often wrong in the wild).
fn validate(root: &json::Root, file: &str) -> Result<(), SceneError> {
    let mut problems = Vec::new();
    root.validate(root, json::Path::new, &mut |path, error| {
        let path = path();
        let bounds = path.as_str().ends_with(".min") || path.as_str().ends_with(".max");
        let ignored = error == ValidationError::Unsupported
            || (bounds && path.as_str().contains("[\"POSITION\"]"));
        if !ignored {
            problems.push(format!("{path}: {error}"));
        }
    });
    if problems.is_empty() {
        Ok(())
    } else {
        Err(SceneError::Invalid {
            file: file.to_owned(),
            problems,
        })
    }
}
