//! The flags of every command that loads a scene: the bounds of
//! [`LoadLimits`](ommscope::scene::load::LoadLimits) that a user may need to raise.

use anyhow::{Context, Result};
use ommscope::scene::Scene;
use ommscope::scene::load::{self, LoadLimits};

/// How a scene is loaded (flattened into every command that takes a SCENE).
#[derive(Clone, Debug, clap::Args)]
pub struct LoadOptions {
    /// The most triangles the scene may have once every mesh instance is expanded (64 bytes
    /// each in memory); counted before anything is allocated. 1..=2^40.
    #[arg(
        long,
        value_name = "N",
        default_value_t = LoadLimits::DEFAULT.max_triangles,
        value_parser = clap::value_parser!(u64).range(1..=1 << 40),
    )]
    pub max_triangles: u64,
    /// The most texels (width × height) an image may have, read from its header before it is
    /// decoded (about 21 bytes each once loaded and baked). 1..=2^32.
    #[arg(
        long,
        value_name = "N",
        default_value_t = LoadLimits::DEFAULT.max_image_texels,
        value_parser = clap::value_parser!(u64).range(1..=1 << 32),
    )]
    pub max_image_texels: u64,
    /// Read buffer and image files outside the scene's folder too (absolute paths, `file:`
    /// URIs, `..`, symlinks pointing out).
    #[arg(long)]
    pub allow_outside_files: bool,
    /// Bake the scene even when the file carries micromaps (EXT_mesh_opacity_micromap): the
    /// file's maps are not read at all.
    #[arg(long)]
    pub rebake: bool,
}

impl LoadOptions {
    /// The library's limits with these flags applied.
    pub fn limits(&self) -> LoadLimits {
        LoadLimits {
            max_triangles: self.max_triangles,
            max_image_texels: self.max_image_texels,
            allow_outside_files: self.allow_outside_files,
            ignore_micromaps: self.rebake,
            ..LoadLimits::DEFAULT
        }
    }

    /// Loads `spec` (`builtin` or a path). The error names the file itself, so the context
    /// does not repeat it.
    pub fn open(&self, spec: &str) -> Result<Scene> {
        load::open_with(spec, &self.limits()).context("loading the scene")
    }
}
