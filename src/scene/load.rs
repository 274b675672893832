//! Reading `.gltf` / `.glb` files into a [`Scene`]. (Being written: see the loader helper.)

use std::path::Path;

use super::Scene;

/// Why a scene could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// Placeholder until the loader lands.
    #[error("{0}")]
    Other(String),
}

/// Loads a scene file, or the built-in scene for the word `builtin`.
pub fn open(spec: &str) -> Result<Scene, SceneError> {
    load_path(Path::new(spec))
}

/// Loads a `.gltf` or `.glb` file.
pub fn load_path(path: &Path) -> Result<Scene, SceneError> {
    Err(SceneError::Other(format!("cannot load {} yet", path.display())))
}
