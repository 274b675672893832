//! [`SceneError`]: every way a scene file can be refused.

use std::path::PathBuf;

use super::files::FileError;

/// Why a scene could not be loaded.
///
/// One variant per kind of problem. Every message names the file (`file`: the path as given to
/// [`load_path`](super::load_path), or the name given to [`load_slice`](super::load_slice)) and
/// the glTF object at fault, written as `mesh 3 "Leaves"` (index, then name when the file has
/// one). Indices are the file's own (0-based JSON array positions).
///
/// Every variant is a leaf: the underlying reason (an OS error, the JSON parser's message) is
/// part of the message, and `source()` is `None`, so a chain printer (`anyhow`'s `{:#}`) shows
/// each cause once.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The scene file itself could not be read: missing, no permission, not a regular file
    /// (a directory, a device, a FIFO), or larger than
    /// [`LoadLimits::max_scene_bytes`](super::LoadLimits::max_scene_bytes).
    #[error("cannot read {}: {error}", path.display())]
    Io {
        /// The path that was opened.
        path: PathBuf,
        /// Why.
        error: FileError,
    },

    /// The file is something ommscope knows that is not a glTF scene (a micromap container,
    /// an image), recognised by its magic bytes.
    #[error("{file} is {what}, not a glTF scene: {hint}")]
    NotAScene {
        /// The file.
        file: String,
        /// What it is (`an ommscope micromap container (.omm)`).
        what: String,
        /// What to give instead.
        hint: String,
    },

    /// The file starts like a `.glb` (magic `glTF`) but its header or chunks are broken
    /// (truncated, wrong version, no JSON chunk).
    #[error("{file}: not a valid .glb file: {reason}")]
    Glb {
        /// The file.
        file: String,
        /// What is wrong, with byte offsets.
        reason: String,
    },

    /// The JSON (of a `.gltf`, or the JSON chunk of a `.glb`) does not parse as glTF: not JSON
    /// at all, cut off, or a property of the wrong type.
    #[error("{file}: not glTF JSON: {error}")]
    Json {
        /// The file.
        file: String,
        /// The parser's message, with line and column.
        error: serde_json::Error,
    },

    /// The JSON parses but breaks glTF 2.0 rules that the `gltf` crate checks (a reference to an
    /// object that does not exist, a missing required property, an invalid enum value).
    #[error("{file}: invalid glTF: {}", problems.join("; "))]
    Invalid {
        /// The file.
        file: String,
        /// One entry per problem: the JSON path and what is wrong there.
        problems: Vec<String>,
    },

    /// The file lists an extension in `extensionsRequired` that the loader cannot honour
    /// (Draco or meshopt compression, WebP or KTX2 images, …).
    #[error("{file}: requires the glTF extension {extension}, which ommscope does not support")]
    UnsupportedExtension {
        /// The file.
        file: String,
        /// The extension's name.
        extension: String,
    },

    /// A mesh primitive refers to an accessor that does not exist.
    #[error("{file}: {user} refers to accessor {accessor}, but the file has {count} accessors")]
    AccessorIndex {
        /// The file.
        file: String,
        /// Who refers to it (`attribute POSITION of primitive 0 of mesh 1 "Leaves"`).
        user: String,
        /// The accessor index given.
        accessor: usize,
        /// How many accessors there are.
        count: usize,
    },

    /// A texture refers to an image that does not exist.
    #[error("{file}: texture {texture} refers to image {image}, but the file has {count} images")]
    ImageIndex {
        /// The file.
        file: String,
        /// The texture's index.
        texture: usize,
        /// The image index given.
        image: usize,
        /// How many images there are.
        count: usize,
    },

    /// An external buffer file (`.bin`) could not be read: missing, no permission, or not a
    /// regular file (a device, a FIFO, a socket, a directory).
    #[error("{file}: buffer {buffer} ({uri}): cannot read {}: {error}", path.display())]
    MissingBuffer {
        /// The file.
        file: String,
        /// The buffer's index.
        buffer: usize,
        /// The buffer's URI as written.
        uri: String,
        /// The path it resolved to.
        path: PathBuf,
        /// Why.
        error: FileError,
    },

    /// A buffer or image URI names a file outside the scene's folder (an absolute path, a
    /// `file:` URI, `..`, or a symlink pointing out), and
    /// [`LoadLimits::allow_outside_files`](super::LoadLimits::allow_outside_files) is off.
    #[error(
        "{file}: {what} resolves to {}, outside the scene's folder {}; files outside it are \
         read only with --allow-outside-files (LoadLimits::allow_outside_files)",
        path.display(),
        folder.display()
    )]
    OutsideFolder {
        /// The file.
        file: String,
        /// Who names it, and the URI as written: `image 1 (Leaf), uri "/dev/zero"`.
        what: String,
        /// The canonical path it resolved to.
        path: PathBuf,
        /// The scene's folder, canonical (or `(none: loaded from memory)`).
        folder: PathBuf,
    },

    /// A buffer's source is unusable: bad base64 in a data URI, an unsupported URI scheme, an
    /// external file when loading from memory, no BIN chunk for a buffer without a URI.
    #[error("{file}: buffer {buffer}: {reason}")]
    BadBuffer {
        /// The file.
        file: String,
        /// The buffer's index.
        buffer: usize,
        /// What is wrong.
        reason: String,
    },

    /// A buffer holds fewer bytes than its `byteLength` says (a truncated `.bin` or BIN chunk).
    #[error("{file}: buffer {buffer} holds {actual} bytes, but its byteLength is {expected}")]
    BufferTooShort {
        /// The file.
        file: String,
        /// The buffer's index.
        buffer: usize,
        /// `byteLength`.
        expected: usize,
        /// Bytes actually there.
        actual: usize,
    },

    /// An accessor cannot be read as its user needs: its elements run past the end of its
    /// buffer view or buffer, its stride is smaller than an element, or its type does not fit
    /// (VEC2 positions, float indices, …).
    #[error("{file}: accessor {accessor} ({user}): {reason}")]
    BadAccessor {
        /// The file.
        file: String,
        /// The accessor's index.
        accessor: usize,
        /// Who reads it (`POSITION of primitive 0 of mesh 1 "Leaves"`).
        user: String,
        /// What is wrong, with byte counts.
        reason: String,
    },

    /// The micromaps the file carries (`EXT_mesh_opacity_micromap`) do not fit the scene or
    /// the extension's rules: a field out of range, a bufferView too short, a level above 12,
    /// an unknown format, an index past the micromap's triangles, a wrong triangle count.
    /// `--rebake` skips them.
    #[error(
        "{file}: EXT_mesh_opacity_micromap: {field}: {reason} (--rebake ignores the file's micromaps)"
    )]
    BadMicromap {
        /// The file.
        file: String,
        /// The field at fault, as a path (`micromaps[0].usageCounts`,
        /// `meshes[2].primitives[0].extensions.EXT_mesh_opacity_micromap.micromapIndices`).
        field: String,
        /// What is wrong, with the numbers.
        reason: String,
    },

    /// An image file that a material needs could not be read: missing, no permission, not a
    /// regular file, or larger than
    /// [`LoadLimits::max_image_bytes`](super::LoadLimits::max_image_bytes).
    #[error("{file}: image {image} ({name}): cannot read {}: {error}", path.display())]
    MissingImage {
        /// The file.
        file: String,
        /// The image's index.
        image: usize,
        /// The image's name or URI.
        name: String,
        /// The path it resolved to.
        path: PathBuf,
        /// Why.
        error: FileError,
    },

    /// An image that a material needs is there but cannot be decoded (corrupt data, a format
    /// other than PNG or JPEG, bad base64, a buffer view out of range).
    #[error("{file}: image {image} ({name}) cannot be decoded: {reason}")]
    BadImage {
        /// The file.
        file: String,
        /// The image's index.
        image: usize,
        /// The image's name or URI.
        name: String,
        /// What is wrong.
        reason: String,
    },

    /// A primitive with a textured `MASK` material lacks the UV set the texture reads, so its
    /// alpha test cannot be evaluated.
    #[error(
        "{file}: primitive {primitive} of {mesh} uses MASK material {material}, which reads \
         TEXCOORD_{set}, but has none"
    )]
    MissingTexCoord {
        /// The file.
        file: String,
        /// The mesh (`mesh 1 "Leaves"`).
        mesh: String,
        /// The primitive's index in the mesh.
        primitive: usize,
        /// The material (`0 "Flowers"`: index, then name when it has one).
        material: String,
        /// The `TEXCOORD_n` set it reads.
        set: u32,
    },

    /// A vertex position or texture coordinate is NaN or infinite (as stored, or after the node
    /// transform or `KHR_texture_transform` overflowed).
    #[error(
        "{file}: vertex {vertex} of primitive {primitive} of {mesh} has a non-finite \
         {attribute}: {value}"
    )]
    NonFinite {
        /// The file.
        file: String,
        /// The mesh (`mesh 1 "Leaves"`).
        mesh: String,
        /// The primitive's index in the mesh.
        primitive: usize,
        /// The vertex index (into the primitive's attribute accessors).
        vertex: usize,
        /// Which value (`POSITION`, `TEXCOORD_0`, `world-space POSITION (node 4)`).
        attribute: String,
        /// The value, as printed by `{:?}`.
        value: String,
    },

    /// An index of an indexed primitive names a vertex past the end of its attributes.
    #[error(
        "{file}: index {position} of primitive {primitive} of {mesh} is {index}, but the \
         primitive has {vertex_count} vertices"
    )]
    VertexIndex {
        /// The file.
        file: String,
        /// The mesh (`mesh 1 "Leaves"`).
        mesh: String,
        /// The primitive's index in the mesh.
        primitive: usize,
        /// The position in the index list.
        position: usize,
        /// The index found there.
        index: u32,
        /// The number of vertices (the POSITION accessor's count).
        vertex_count: usize,
    },

    /// The node hierarchy is not a forest of trees (a cycle, or a node with two parents), or a
    /// node's transform is not finite.
    #[error("{file}: {node}: {reason}")]
    BadNode {
        /// The file.
        file: String,
        /// The node (`node 4 "Stem"`).
        node: String,
        /// What is wrong.
        reason: String,
    },

    /// A vertex position (as stored, or in world space) is finite but larger in magnitude than
    /// [`MAX_COORDINATE`](super::MAX_COORDINATE), past which the tracer's f32 arithmetic
    /// (cubic in the coordinates in the ray–triangle test) overflows.
    #[error(
        "{file}: vertex {vertex} of primitive {primitive} of {mesh} (accessor {accessor}) has \
         the {attribute} {value:?}, past the supported magnitude of {:e} per coordinate",
        super::MAX_COORDINATE
    )]
    PositionOutOfRange {
        /// The file.
        file: String,
        /// The mesh (`mesh 1 "Leaves"`).
        mesh: String,
        /// The primitive's index in the mesh.
        primitive: usize,
        /// The POSITION accessor's index.
        accessor: usize,
        /// The vertex index (a `u32`, as glTF indices are).
        vertex: u32,
        /// Which value (`POSITION`, `world-space POSITION (node 4)`).
        attribute: String,
        /// The position.
        value: [f32; 3],
    },

    /// The scene has more triangles once every mesh instance is expanded than
    /// [`LoadLimits::max_triangles`](super::LoadLimits::max_triangles) allows. Counted from
    /// the accessors before anything is allocated.
    #[error(
        "{file}: the scene draws {total} triangles after instancing ({} bytes as world-space \
         triangles), past the limit of {limit}; {node} draws {mesh} ({per_mesh} \
         triangles) as mesh instance {instance}, which passes it. Raise the limit with \
         --max-triangles (LoadLimits::max_triangles)",
        *total as u128 * super::LoadLimits::TRIANGLE_BYTES as u128
    )]
    TooManyTriangles {
        /// The file.
        file: String,
        /// The node whose instance passes the limit (`node 9 "Tree"`).
        node: String,
        /// Its mesh (`mesh 0 "Leaves"`).
        mesh: String,
        /// The mesh's triangles.
        per_mesh: u64,
        /// The instance's position among the drawn mesh instances (0-based).
        instance: usize,
        /// Every drawn instance's triangles, summed (saturating); times
        /// [`LoadLimits::TRIANGLE_BYTES`](super::LoadLimits::TRIANGLE_BYTES) in bytes.
        total: u64,
        /// The limit.
        limit: u64,
    },

    /// Memory for something the file asks for could not be had (the allocation failed; the
    /// process was not aborted).
    #[error("{file}: cannot allocate {bytes} bytes for {what}")]
    OutOfMemory {
        /// The file.
        file: String,
        /// What the memory was for.
        what: String,
        /// How many bytes were asked for.
        bytes: u128,
    },
}
