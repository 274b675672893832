//! [`LoadLimits`]: how much a scene file may make the loader read and allocate.

use crate::scene::Triangle;

/// The bounds a load runs under. Every one is checked before the bytes or memory it bounds
/// are asked for, and passing one is a [`SceneError`](super::SceneError) that names the
/// object, the numbers and (for the command line) the flag that raises it.
///
/// | limit | default | what it bounds |
/// |---|---|---|
/// | `max_triangles` | 2²⁴ = 16 777 216 | world-space triangles after instancing (64 bytes each: 1 GiB) |
/// | `max_image_bytes` | 256 MiB | an image file's size, and what its decoder may allocate |
/// | `max_image_texels` | 2²⁶ = 8192² | an image's width × height, read from its header before decoding |
/// | `max_scene_bytes` | 2 GiB | the `.gltf` / `.glb` file itself |
/// | `allow_outside_files` | `false` | whether buffers and images may lie outside the scene's folder |
///
/// An external buffer file is read up to its declared `byteLength` and no further (bytes past
/// it are never read), so it needs no limit of its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoadLimits {
    /// The most triangles the scene may have once every mesh instance is expanded
    /// (`--max-triangles`). Counted from the accessors' counts before any triangle is made.
    pub max_triangles: u64,
    /// The most bytes an image file may hold; also the decoder's allocation limit
    /// (`image::Limits::max_alloc`) for every image, embedded or not.
    pub max_image_bytes: u64,
    /// The most texels (width × height) an image may have (`--max-image-texels`), checked on its
    /// header before it is decoded. A small, well-compressed file can claim a huge image; each
    /// texel then costs about 21 bytes between the decoded image, the texture's colour and
    /// alpha, and the baker's square grid (four times that for a mirrored-repeat grid), so the
    /// default 8192² stays near 1.4 GiB.
    pub max_image_texels: u64,
    /// The most bytes the scene file may hold.
    pub max_scene_bytes: u64,
    /// Whether buffer and image URIs may name files outside the scene's folder (absolute paths,
    /// `file:` URIs, `..`, symlinks pointing out); `--allow-outside-files`. The folder and the
    /// file are compared canonicalised, so neither `..` nor a symlink can escape it.
    pub allow_outside_files: bool,
    /// Whether to skip the micromaps a file carries (`EXT_mesh_opacity_micromap`) without
    /// reading them, so that the scene is baked afresh (`--rebake`). Not a bound, but a
    /// choice of what the load reads.
    pub ignore_micromaps: bool,
}

impl LoadLimits {
    /// The defaults (see the table above).
    pub const DEFAULT: LoadLimits = LoadLimits {
        max_triangles: 1 << 24,
        max_image_bytes: 256 << 20,
        max_image_texels: 1 << 26,
        max_scene_bytes: 2 << 30,
        allow_outside_files: false,
        ignore_micromaps: false,
    };

    /// Bytes one world-space triangle takes in a [`Scene`](crate::scene::Scene).
    pub const TRIANGLE_BYTES: u64 = size_of::<Triangle>() as u64;
}

impl Default for LoadLimits {
    fn default() -> LoadLimits {
        LoadLimits::DEFAULT
    }
}
