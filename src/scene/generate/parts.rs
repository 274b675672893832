//! Pieces both generated scenes share: materials, samplers, the leaf texture, the sun.

use serde_json::{Value, json};

use super::glb::{Glb, num, nums};
use super::math;
use super::textures;

pub(crate) const NEAREST: u32 = 9728;
pub(crate) const LINEAR: u32 = 9729;
pub(crate) const NEAREST_MIPMAP_NEAREST: u32 = 9984;
pub(crate) const LINEAR_MIPMAP_LINEAR: u32 = 9987;
pub(crate) const REPEAT: u32 = 10497;
pub(crate) const CLAMP_TO_EDGE: u32 = 33071;
pub(crate) const MIRRORED_REPEAT: u32 = 33648;

/// The alpha cutoff of every `MASK` material (glTF's default, written out).
pub(crate) const CUTOFF: f32 = 0.5;

/// An opaque, untextured material.
pub(crate) fn opaque(name: &str, colour: [f32; 3], metallic: f32, roughness: f32) -> Value {
    json!({
        "name": name,
        "pbrMetallicRoughness": {
            "baseColorFactor": nums(&[colour[0], colour[1], colour[2], 1.0]),
            "metallicFactor": num(metallic),
            "roughnessFactor": num(roughness),
        },
    })
}

/// A double-sided `MASK` material (cutoff [`CUTOFF`]) reading its alpha from `texture`.
pub(crate) fn masked(name: &str, texture: usize, metallic: f32, roughness: f32) -> Value {
    json!({
        "name": name,
        "alphaMode": "MASK",
        "alphaCutoff": num(CUTOFF),
        "doubleSided": true,
        "pbrMetallicRoughness": {
            "baseColorTexture": { "index": texture },
            "metallicFactor": num(metallic),
            "roughnessFactor": num(roughness),
        },
    })
}

/// A sampler.
pub(crate) fn sampler(name: &str, mag: u32, min: u32, wrap_s: u32, wrap_t: u32) -> Value {
    json!({ "name": name, "magFilter": mag, "minFilter": min, "wrapS": wrap_s, "wrapT": wrap_t })
}

/// An image stored in the binary chunk as a PNG.
pub(crate) fn png_image(glb: &mut Glb, name: &str, image: &textures::Rgba) -> Value {
    png_bytes_image(glb, name, &image.png())
}

/// A PNG file stored in the binary chunk as an image.
pub(crate) fn png_bytes_image(glb: &mut Glb, name: &str, png: &[u8]) -> Value {
    let view = glb.image(png);
    json!({ "name": name, "bufferView": view, "mimeType": "image/png" })
}

/// The sun's light travels along the node's -Z: turned 50° below the horizon (about +X),
/// then 35° about +Y.
pub(crate) fn sun_rotation() -> [f64; 4] {
    let deg = std::f64::consts::PI / 180.0;
    let pitch = math::quat_axis_angle([1.0, 0.0, 0.0], -50.0 * deg);
    let yaw = math::quat_axis_angle([0.0, 1.0, 0.0], 35.0 * deg);
    math::quat_mul(yaw, pitch)
}

/// The `KHR_lights_punctual` document extension with the one light, the sun.
pub(crate) fn lights_extension() -> Value {
    json!({
        "KHR_lights_punctual": {
            "lights": [{
                "name": "sun",
                "type": "directional",
                "color": nums(&[1.0, 0.96, 0.88]),
                "intensity": num(3.0),
            }],
        },
    })
}

/// The node carrying the sun.
pub(crate) fn sun_node() -> Value {
    let q = sun_rotation();
    json!({
        "name": "sun",
        "rotation": nums(&[q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32]),
        "extensions": { "KHR_lights_punctual": { "light": 0 } },
    })
}

/// A quaternion about +Y, as JSON.
pub(crate) fn yaw_rotation(angle: f64) -> Value {
    let q = math::quat_axis_angle([0.0, 1.0, 0.0], angle);
    nums(&[q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32])
}

/// A mesh with one triangle-list primitive.
pub(crate) fn mesh(name: &str, attributes: Value, indices: usize, material: usize) -> Value {
    json!({
        "name": name,
        "primitives": [{ "attributes": attributes, "indices": indices, "material": material }],
    })
}

/// The document's `asset`.
pub(crate) fn asset() -> Value {
    json!({ "version": "2.0", "generator": "ommscope" })
}
