//! A small glTF 2.0 binary (`.glb`) writer: one buffer (the BIN chunk), one tightly packed
//! buffer view per accessor or image, every view starting on a 4-byte boundary.

use serde_json::{Map, Value, json};

use super::mesh::Mesh;

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;

/// A JSON number for an `f32`: its shortest decimal that reads back as the same `f32`
/// (`0.1`, not `0.10000000149011612`). Same text on every machine.
pub(crate) fn num(x: f32) -> Value {
    assert!(x.is_finite(), "non-finite number {x} in a glTF document");
    let x = if x == 0.0 { 0.0 } else { x }; // no "-0.0"
    Value::from(
        x.to_string()
            .parse::<f64>()
            .expect("a float's Display parses"),
    )
}

/// JSON numbers for a slice of `f32`s.
pub(crate) fn nums(xs: &[f32]) -> Value {
    Value::Array(xs.iter().map(|&x| num(x)).collect())
}

/// The buffer, buffer views and accessors of a document being written.
#[derive(Debug, Default)]
pub(crate) struct Glb {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

fn extend_f32(bin: &mut Vec<u8>, xs: &[f32]) {
    #[cfg(target_endian = "little")]
    bin.extend_from_slice(bytemuck::cast_slice(xs));
    #[cfg(not(target_endian = "little"))]
    for x in xs {
        bin.extend_from_slice(&x.to_le_bytes());
    }
}

fn extend_u32(bin: &mut Vec<u8>, xs: &[u32]) {
    #[cfg(target_endian = "little")]
    bin.extend_from_slice(bytemuck::cast_slice(xs));
    #[cfg(not(target_endian = "little"))]
    for x in xs {
        bin.extend_from_slice(&x.to_le_bytes());
    }
}

impl Glb {
    /// A writer whose binary chunk will hold about `capacity` bytes.
    pub(crate) fn with_capacity(capacity: usize) -> Glb {
        Glb {
            bin: Vec::with_capacity(capacity),
            ..Glb::default()
        }
    }

    /// Starts a buffer view at the next 4-byte boundary; `write` appends its bytes.
    fn view(&mut self, target: Option<u32>, write: impl FnOnce(&mut Vec<u8>)) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        write(&mut self.bin);
        let mut view = json!({
            "buffer": 0,
            "byteOffset": offset,
            "byteLength": self.bin.len() - offset,
        });
        if let Some(target) = target {
            view["target"] = json!(target);
        }
        self.views.push(view);
        self.views.len() - 1
    }

    fn accessor(&mut self, accessor: Value) -> usize {
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    /// A `VEC3` float vertex attribute; `bounds` adds `min` / `max` (required for
    /// `POSITION`).
    pub(crate) fn vec3(&mut self, data: &[[f32; 3]], bounds: bool) -> usize {
        assert!(!data.is_empty(), "glTF accessors hold at least one element");
        let view = self.view(Some(ARRAY_BUFFER), |bin| {
            extend_f32(bin, data.as_flattened())
        });
        let mut accessor = json!({
            "bufferView": view,
            "componentType": FLOAT,
            "count": data.len(),
            "type": "VEC3",
        });
        if bounds {
            let mut lo = data[0];
            let mut hi = data[0];
            for p in data {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            accessor["min"] = nums(&lo);
            accessor["max"] = nums(&hi);
        }
        self.accessor(accessor)
    }

    /// A `VEC2` float vertex attribute.
    pub(crate) fn vec2(&mut self, data: &[[f32; 2]]) -> usize {
        assert!(!data.is_empty(), "glTF accessors hold at least one element");
        let view = self.view(Some(ARRAY_BUFFER), |bin| {
            extend_f32(bin, data.as_flattened())
        });
        self.accessor(json!({
            "bufferView": view,
            "componentType": FLOAT,
            "count": data.len(),
            "type": "VEC2",
        }))
    }

    /// Triangle indices into `vertex_count` vertices: `u16` while every index fits below
    /// 65535 (glTF reserves the type's maximum as primitive restart), `u32` otherwise.
    pub(crate) fn indices(&mut self, indices: &[u32], vertex_count: usize) -> usize {
        assert!(
            !indices.is_empty(),
            "glTF accessors hold at least one element"
        );
        let (component, view) = if vertex_count <= u16::MAX as usize {
            let view = self.view(Some(ELEMENT_ARRAY_BUFFER), |bin| {
                bin.reserve(2 * indices.len());
                for &i in indices {
                    bin.extend_from_slice(&(i as u16).to_le_bytes());
                }
            });
            (UNSIGNED_SHORT, view)
        } else {
            assert!(vertex_count < u32::MAX as usize, "too many vertices");
            let view = self.view(Some(ELEMENT_ARRAY_BUFFER), |bin| extend_u32(bin, indices));
            (UNSIGNED_INT, view)
        };
        self.accessor(json!({
            "bufferView": view,
            "componentType": component,
            "count": indices.len(),
            "type": "SCALAR",
        }))
    }

    /// A buffer view holding an encoded image file; returns the view's index.
    pub(crate) fn image(&mut self, bytes: &[u8]) -> usize {
        self.view(None, |bin| bin.extend_from_slice(bytes))
    }

    /// The attribute accessors of `mesh` (its vectors are freed as they are copied): the
    /// `attributes` object and the index accessor of a primitive.
    pub(crate) fn mesh_accessors(&mut self, mesh: Mesh, uvs: bool) -> (Value, usize) {
        let Mesh {
            positions,
            normals,
            uvs: texcoords,
            indices,
        } = mesh;
        let vertex_count = positions.len();
        let position = self.vec3(&positions, true);
        drop(positions);
        let normal = self.vec3(&normals, false);
        drop(normals);
        let mut attributes = json!({ "POSITION": position, "NORMAL": normal });
        if uvs {
            attributes["TEXCOORD_0"] = json!(self.vec2(&texcoords));
        }
        drop(texcoords);
        let index = self.indices(&indices, vertex_count);
        (attributes, index)
    }

    /// The `.glb` file: `root` (everything but `buffers`, `bufferViews` and `accessors`,
    /// which are added here) as the JSON chunk, padded with spaces, then the BIN chunk padded
    /// with zeros.
    pub(crate) fn finish(mut self, mut root: Map<String, Value>) -> Vec<u8> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        if !self.bin.is_empty() {
            root.insert("buffers".into(), json!([{ "byteLength": self.bin.len() }]));
            root.insert("bufferViews".into(), Value::Array(self.views));
            root.insert("accessors".into(), Value::Array(self.accessors));
        }
        crate::scene::write::glb_bytes(&Value::Object(root), &self.bin)
            .expect("a generated .glb file is under 4 GiB")
    }
}
