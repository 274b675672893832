//! Stage 3: the base-colour images, decoded into [`Texture`]s.

use std::io::Cursor;

use image::{DynamicImage, ImageFormat, ImageReader, Limits};

use super::SceneError;
use super::buffers::{Buffers, Files, UriError, read_uri, short_uri, view_bytes};
use super::files::Excess;
use crate::scene::Texture;

/// The decoded textures, and for each one the glTF image it came from.
pub(super) struct Images {
    /// Decoded textures, in order of first use by a material's base-colour texture.
    pub textures: Vec<Texture>,
    /// `slots[k]` is the glTF image index of `textures[k]`.
    pub slots: Vec<usize>,
}

/// Decodes every image that some material uses as its base-colour texture, once each.
pub(super) fn decode(
    document: &gltf::Document,
    buffers: &Buffers<'_>,
    files: &Files<'_>,
    file: &str,
) -> Result<Images, SceneError> {
    let mut slots = Vec::new();
    for material in document.materials() {
        if let Some(info) = material.pbr_metallic_roughness().base_color_texture() {
            let image = info.texture().source().index();
            if !slots.contains(&image) {
                slots.push(image);
            }
        }
    }
    let textures = slots
        .iter()
        .map(|&image| decode_one(document, image, buffers, files, file))
        .collect::<Result<_, _>>()?;
    Ok(Images { textures, slots })
}

/// Reads and decodes glTF image `index`: a file is read only up to
/// [`LoadLimits::max_image_bytes`](super::LoadLimits::max_image_bytes), and the decoder may
/// allocate no more than that.
fn decode_one(
    document: &gltf::Document,
    index: usize,
    buffers: &Buffers<'_>,
    files: &Files<'_>,
    file: &str,
) -> Result<Texture, SceneError> {
    // The JSON is read directly: `gltf::Image::source` unwraps a missing mimeType.
    let json = document.as_json().images.get(index);
    let name = json
        .and_then(|i| i.name.clone().or_else(|| i.uri.as_deref().map(short_uri)))
        .unwrap_or_else(|| format!("image {index}"));
    let bad = |reason: String| SceneError::BadImage {
        file: file.to_owned(),
        image: index,
        name: name.clone(),
        reason,
    };
    let Some(json) = json else {
        return Err(bad("no such image".to_owned()));
    };
    let mime_type = json.mime_type.as_ref().map(|m| m.0.as_str());
    let owned;
    let bytes: &[u8] = if let Some(view) = json.buffer_view {
        let view = document
            .views()
            .nth(view.value())
            .ok_or_else(|| bad(format!("its buffer view {} does not exist", view.value())))?;
        view_bytes(&view, buffers).map_err(bad)?
    } else if let Some(uri) = json.uri.as_deref() {
        let limit = files.limits.max_image_bytes;
        owned = read_uri(uri, files, limit, Excess::Refuse).map_err(|e| match e {
            UriError::Io { path, error } => SceneError::MissingImage {
                file: file.to_owned(),
                image: index,
                name: name.clone(),
                path,
                error,
            },
            UriError::Outside { path, folder } => {
                // The URI is named in the message already; the image's own name, if any.
                let what = match &json.name {
                    Some(own) => format!("image {index} ({own})"),
                    None => format!("image {index}"),
                };
                UriError::outside(file, what, uri, path, folder)
            }
            UriError::Bad(reason) => bad(reason),
        })?;
        &owned
    } else {
        return Err(bad("it has neither a uri nor a bufferView".to_owned()));
    };
    let image = decode_bytes(bytes, mime_type, json.uri.as_deref(), files.limits).map_err(bad)?;
    if image.width() == 0 || image.height() == 0 {
        return Err(bad("it has no texels".to_owned()));
    }
    Ok(texture(name, &image))
}

/// Decodes PNG or JPEG bytes. The format is sniffed from the data first (files with a wrong
/// `mimeType` are common), then taken from `mimeType`, a data URI's media type or the URI's
/// extension. The header's width × height must be at most `limits.max_image_texels` (checked
/// before decoding), and the decoder may allocate at most `limits.max_image_bytes` bytes (the
/// decoded image counts).
fn decode_bytes(
    bytes: &[u8],
    mime_type: Option<&str>,
    uri: Option<&str>,
    limits: &super::LoadLimits,
) -> Result<DynamicImage, String> {
    let format = image_format(bytes, mime_type, uri)?;
    let reader = |format| {
        let mut reader = ImageReader::new(Cursor::new(bytes));
        reader.set_format(format);
        let mut decoder_limits = Limits::default();
        decoder_limits.max_alloc = Some(limits.max_image_bytes);
        reader.limits(decoder_limits);
        reader
    };
    let (width, height) = reader(format)
        .into_dimensions()
        .map_err(|e| e.to_string())?;
    let texels = width as u64 * height as u64;
    if texels > limits.max_image_texels {
        return Err(format!(
            "its header says {width}×{height} = {texels} texels, past the limit of {} \
             (--max-image-texels raises it)",
            limits.max_image_texels
        ));
    }
    reader(format).decode().map_err(|e| e.to_string())
}

/// The image format: sniffed from the data, else from `mimeType`, a data URI's media type or
/// the URI's extension.
fn image_format(
    bytes: &[u8],
    mime_type: Option<&str>,
    uri: Option<&str>,
) -> Result<ImageFormat, String> {
    if let Ok(format) = image::guess_format(bytes) {
        return Ok(format);
    }
    let data_uri_type = uri
        .and_then(|u| u.strip_prefix("data:"))
        .and_then(|rest| rest.split([';', ',']).next());
    let extension = uri.and_then(|u| u.rsplit_once('.')).map(|(_, ext)| ext);
    mime_type
        .or(data_uri_type)
        .and_then(ImageFormat::from_mime_type)
        .or_else(|| extension.and_then(ImageFormat::from_extension))
        .ok_or_else(|| "the data is neither PNG nor JPEG".to_owned())
}

/// Converts a decoded image to a [`Texture`]: RGBA8 colour (grey expanded, 16-bit scaled) and
/// alpha at the image's own precision (`a / 255` or `a / 65535`; 1.0 without an alpha
/// channel). Row 0 stays row 0.
fn texture(name: String, image: &DynamicImage) -> Texture {
    let rgba8: Vec<[u8; 4]> = image.to_rgba8().pixels().map(|p| p.0).collect();
    let alpha: Option<Vec<f32>> = match image {
        DynamicImage::ImageLumaA8(b) => Some(b.pixels().map(|p| p.0[1] as f32 / 255.0).collect()),
        DynamicImage::ImageRgba8(b) => Some(b.pixels().map(|p| p.0[3] as f32 / 255.0).collect()),
        DynamicImage::ImageLumaA16(b) => {
            Some(b.pixels().map(|p| p.0[1] as f32 / 65535.0).collect())
        }
        DynamicImage::ImageRgba16(b) => Some(b.pixels().map(|p| p.0[3] as f32 / 65535.0).collect()),
        other if other.color().has_alpha() => Some(
            other
                .to_rgba32f()
                .pixels()
                .map(|p| {
                    if p.0[3].is_nan() {
                        0.0
                    } else {
                        p.0[3].clamp(0.0, 1.0)
                    }
                })
                .collect(),
        ),
        _ => None,
    };
    let has_alpha = alpha.is_some();
    Texture {
        name,
        width: image.width(),
        height: image.height(),
        alpha: alpha.unwrap_or_else(|| vec![1.0; rgba8.len()]),
        rgba8,
        has_alpha,
    }
}
