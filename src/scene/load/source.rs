//! A scene file as the glTF writer copies it: its JSON untouched, every buffer's bytes, and
//! its images' bytes, all read under the same [`LoadLimits`] and folder rules as a load.

use std::path::{Path, PathBuf};

use super::buffers::{self, Files, UriError};
use super::files::{Excess, read_regular_file};
use super::{LoadLimits, SceneError, document};

/// The source scene of a rewrite.
pub(in crate::scene) struct Source {
    /// The file's name for messages (its path, or `builtin`).
    pub file: String,
    /// The document's JSON, as written.
    pub json: serde_json::Value,
    /// Every buffer's bytes (`byteLength` of them), indexed like the document's buffers.
    pub buffers: Vec<Vec<u8>>,
    /// The folder relative URIs resolve against (`None` for `builtin`).
    base_dir: Option<PathBuf>,
    /// The limits the load ran under.
    limits: LoadLimits,
}

impl Source {
    /// Reads `spec` (`builtin` or a path) as [`open_with`](super::open_with) would, without
    /// making a scene of it.
    pub fn open(spec: &str, limits: &LoadLimits) -> Result<Source, SceneError> {
        let (bytes, base_dir, file) = if spec == "builtin" {
            let bytes = crate::scene::generate::builtin_glb_bytes().to_vec();
            (bytes, None, "builtin".to_owned())
        } else {
            let path = Path::new(spec);
            let bytes = read_regular_file(path, limits.max_scene_bytes).map_err(|error| {
                SceneError::Io {
                    path: path.to_owned(),
                    error,
                }
            })?;
            let dir = match path.parent() {
                Some(dir) if !dir.as_os_str().is_empty() => dir.to_owned(),
                _ => PathBuf::from("."),
            };
            (bytes, Some(dir), path.display().to_string())
        };
        let (document, blob) = document::parse(&bytes, &file)?;
        let files = Files {
            base_dir: base_dir.as_deref(),
            limits,
        };
        let resolved = buffers::resolve(&document, blob, &files, &file)?;
        let buffers = document
            .buffers()
            .zip(&resolved)
            .map(|(b, bytes)| bytes[..b.length()].to_vec())
            .collect();
        let (json_bytes, _) = document::json_and_blob(&bytes, &file)?;
        let json = serde_json::from_slice(json_bytes).map_err(|error| SceneError::Json {
            file: file.clone(),
            error,
        })?;
        Ok(Source {
            file,
            json,
            buffers,
            base_dir,
            limits: *limits,
        })
    }

    /// The bytes behind an image's URI (a `data:` URI, or a file under the load's folder
    /// rules, at most [`LoadLimits::max_image_bytes`]), or why not.
    pub fn image_bytes(&self, uri: &str) -> Result<Vec<u8>, String> {
        let files = Files {
            base_dir: self.base_dir.as_deref(),
            limits: &self.limits,
        };
        buffers::read_uri(uri, &files, self.limits.max_image_bytes, Excess::Refuse).map_err(|e| {
            match e {
                UriError::Io { path, error } => format!("cannot read {}: {error}", path.display()),
                UriError::Outside { path, .. } => format!(
                    "{} lies outside the scene's folder (--allow-outside-files)",
                    path.display()
                ),
                UriError::Bad(reason) => reason,
            }
        })
    }
}
