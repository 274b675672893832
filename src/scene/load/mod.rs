//! Reading `.gltf` / `.glb` files into a [`Scene`].
//!
//! The loader runs in stages, one module each, every stage a plain function of the previous
//! stages' output:
//!
//! 1. `document`: the container (GLB header and chunks, or plain JSON) → a validated
//!    `gltf::Document`, plus the GLB `BIN` chunk.
//! 2. `buffers`: every buffer's bytes (the `BIN` chunk, a base64 `data:` URI or a file beside
//!    the scene).
//! 3. `images`: the images that materials use as base-colour textures, decoded with the
//!    `image` crate into [`Texture`](super::Texture)s.
//! 4. `materials`: [`Material`](super::Material)s with their samplers, and the UV set and
//!    `KHR_texture_transform` each one reads.
//! 5. `nodes`: the node hierarchy of the default scene → world matrices.
//! 6. `meshes`: every primitive of every mesh instance → world-space triangles.
//! 7. `nodes::lights`: `KHR_lights_punctual` lights placed in world space.
//! 8. `micromaps`: the micromaps the file carries in `EXT_mesh_opacity_micromap`, checked
//!    field by field and turned into [`FileMicromaps`](super::FileMicromaps) over the masked
//!    triangles (skipped with [`LoadLimits::ignore_micromaps`], `--rebake`).
//!
//! ## Conventions
//!
//! - Units and axes are the file's (glTF: metres, +Y up, right-handed); nothing is rescaled.
//! - Texture space is glTF's: UV `(0, 0)` is the first texel of the image's first row; images
//!   are never flipped.
//! - Only images used as a base-colour texture are decoded (normal, occlusion, … maps are not
//!   needed for the alpha test, and a missing normal map is not an error).
//! - Triangle strips and fans become triangle lists with the glTF spec's vertex order; points
//!   and lines are skipped with a warning in [`Scene::warnings`].
//! - Zero-area triangles are kept as they are: a ray can never hit them, and the baker handles
//!   them. UVs of any finite size are kept; only NaN and infinities are refused.
//! - Skins and morph targets are ignored (the bind pose / base shape is loaded, with a warning).
//! - Positions must be finite and at most [`MAX_COORDINATE`] in magnitude, as stored and in
//!   world space.
//! - Nothing in here panics on bad input: every problem is a [`SceneError`] naming the file and
//!   the glTF object at fault.
//!
//! ## Bounds (hostile files)
//!
//! A load runs under [`LoadLimits`] ([`load_path`] and [`open`] use
//! [`LoadLimits::DEFAULT`]; [`load_path_with`], [`open_with`] and [`load_slice_with`] take
//! others):
//!
//! - Files (the scene, external buffers, images) are read only when they are regular files
//!   (never a device, a FIFO or a socket: see `files`), up to a size limit: the scene file
//!   [`LoadLimits::max_scene_bytes`], a buffer its `byteLength`, an image
//!   [`LoadLimits::max_image_bytes`].
//! - Buffer and image files must lie inside the scene's folder (compared canonicalised)
//!   unless [`LoadLimits::allow_outside_files`]; loaded from memory, only embedded data is
//!   read unless it is set.
//! - The triangles of every drawn mesh instance are counted from the accessors before any
//!   triangle is made, against [`LoadLimits::max_triangles`]; every allocation whose size comes
//!   from the file is a `try_reserve`, its failure a [`SceneError::OutOfMemory`].

mod accessor;
mod buffers;
mod document;
mod error;
mod files;
mod images;
mod limits;
mod materials;
mod meshes;
mod micromaps;
mod nodes;
mod source;

use std::path::Path;

pub(in crate::scene) use buffers::short_uri;
pub use error::SceneError;
pub use files::{FileError, read_regular_file};
pub use limits::LoadLimits;
pub use micromaps::EXTENSION;
pub(in crate::scene) use source::Source;

/// The largest magnitude a vertex coordinate may have, as stored and in world space: 10¹²
/// (metres: about seven times the Earth–Sun distance). The tracer's ray–triangle test
/// multiplies three lengths of the scene's size in f32 (`e₂ · (s × e₁)`, with `s` up to a few
/// scene radii from the default camera); at 10¹² that product stays below 10³⁸, under f32's
/// 3.4 × 10³⁸, with room to spare.
pub const MAX_COORDINATE: f32 = 1e12;

use super::Scene;

/// Loads a scene by its command-line name: the word `builtin` loads the built-in scene
/// (`assets/builtin.glb`, compiled into the binary); anything else is a path to a `.gltf` or
/// `.glb` file, loaded with [`load_path`].
pub fn open(spec: &str) -> Result<Scene, SceneError> {
    open_with(spec, &LoadLimits::DEFAULT)
}

/// [`open`] under `limits`.
pub fn open_with(spec: &str, limits: &LoadLimits) -> Result<Scene, SceneError> {
    if spec == "builtin" {
        load_slice_with(
            crate::scene::generate::builtin_glb_bytes(),
            None,
            "builtin",
            limits,
        )
    } else {
        load_path_with(Path::new(spec), limits)
    }
}

/// Loads a `.gltf` or `.glb` file (told apart by the GLB magic `glTF`, not by the extension)
/// under [`LoadLimits::DEFAULT`]. External buffers and images are resolved relative to the
/// file's folder. [`Scene::name`] is the file stem.
pub fn load_path(path: &Path) -> Result<Scene, SceneError> {
    load_path_with(path, &LoadLimits::DEFAULT)
}

/// [`load_path`] under `limits`.
pub fn load_path_with(path: &Path, limits: &LoadLimits) -> Result<Scene, SceneError> {
    let bytes =
        read_regular_file(path, limits.max_scene_bytes).map_err(|error| SceneError::Io {
            path: path.to_owned(),
            error,
        })?;
    let base_dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    let name = path
        .file_stem()
        .map(|stem| stem.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string());
    load(
        &bytes,
        Some(base_dir),
        &path.display().to_string(),
        name,
        limits,
    )
}

/// Loads a scene from the bytes of a `.gltf` or `.glb` file.
///
/// `base_dir` is the folder that relative URIs (external `.bin` and image files) are resolved
/// against; with `None`, every buffer and image must be embedded (GLB chunk or `data:` URI) and
/// an external reference is a [`SceneError::BadBuffer`] / [`SceneError::BadImage`]. `name`
/// becomes [`Scene::name`] and names the file in error messages.
pub fn load_slice(bytes: &[u8], base_dir: Option<&Path>, name: &str) -> Result<Scene, SceneError> {
    load_slice_with(bytes, base_dir, name, &LoadLimits::DEFAULT)
}

/// [`load_slice`] under `limits`.
pub fn load_slice_with(
    bytes: &[u8],
    base_dir: Option<&Path>,
    name: &str,
    limits: &LoadLimits,
) -> Result<Scene, SceneError> {
    load(bytes, base_dir, name, name.to_owned(), limits)
}

/// The pipeline: document → buffers → images → materials → nodes → (count) → meshes → lights.
fn load(
    bytes: &[u8],
    base_dir: Option<&Path>,
    file: &str,
    name: String,
    limits: &LoadLimits,
) -> Result<Scene, SceneError> {
    let (document, blob) = document::parse(bytes, file)?;
    let files = buffers::Files { base_dir, limits };
    let buffers = buffers::resolve(&document, blob, &files, file)?;
    let images = images::decode(&document, &buffers, &files, file)?;
    let mut materials = materials::read(&document, &images.slots);
    let instances = nodes::instances(&document, file)?;
    let total = meshes::count(&document, &instances, limits, file)?;
    let mut warnings = Vec::new();
    let (triangles, draws) = meshes::triangles(
        &document,
        &buffers,
        &instances,
        total,
        &mut materials,
        &mut warnings,
        file,
    )?;
    let lights = nodes::lights(&document, &instances, &mut warnings);
    let file_micromaps = if limits.ignore_micromaps {
        None
    } else {
        micromaps::read(
            &document,
            &buffers,
            &draws,
            &triangles,
            &materials.list,
            &mut warnings,
            file,
        )?
    };
    Ok(Scene {
        name,
        triangles,
        materials: materials.list,
        textures: images.textures,
        lights,
        warnings,
        draws,
        file_micromaps,
    })
}

/// How messages name a glTF object: `mesh 3 "Leaves"`, or `mesh 3` when it has no name.
fn label(kind: &str, index: usize, name: Option<&str>) -> String {
    match name {
        Some(name) => format!("{kind} {index} {name:?}"),
        None => format!("{kind} {index}"),
    }
}
