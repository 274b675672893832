//! The baker: alpha test → micro-triangle states, one triangle at a time, as pure stages:
//!
//! 1. **choose a level** ([`LevelChoice`]: fixed, or automatic from the triangle's area in
//!    texels, like the NVIDIA OMM SDK's subdivision scale);
//! 2. **classify** its micro-triangles ([`TriangleBaker::bake`], exact or sampled);
//! 3. **deduplicate** across triangles (`micromap::micromaps`): uniform triangles become
//!    special indices, identical maps are stored once.
//!
//! ## Exact classification
//!
//! Texel space is cut into unit squares ([`grid`]): between texel centres for bilinear
//! filtering (where the filtered alpha is one bilinear patch per square), one per texel for
//! nearest filtering. Each square is classified once per material as surely opaque, surely
//! transparent or mixed. A (micro-)triangle is opaque if every square it overlaps is surely
//! opaque, transparent if every one is surely transparent; where it overlaps a mixed square,
//! the patch's exact range over the overlap (the triangle clipped to the square: a bilinear
//! function's extremes lie on the boundary, so vertices and edge extremes suffice) decides.
//! The walk goes down the bird-curve hierarchy and stops at the first node proven uniform, so
//! the cost follows the length of the alpha boundary, not the number of micro-triangles.
//!
//! Mixed micro-triangles become unknown-opaque or unknown-transparent by which side covers more
//! of 16 sample points (2-state: that side).

pub mod grid;
pub mod polygon;
mod triangle;

pub use triangle::TriangleBaker;

use crate::micromap::index::Level;

/// How a triangle's micro-triangles are classified.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Conservative and tight, from the texel squares each micro-triangle overlaps.
    Exact,
    /// One alpha test at each micro-triangle's centroid: fast, wrong near the alpha boundary.
    Sampled,
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Mode, String> {
        match s {
            "exact" => Ok(Mode::Exact),
            "sampled" => Ok(Mode::Sampled),
            _ => Err(format!(
                "unknown bake mode '{s}': expected exact or sampled"
            )),
        }
    }
}

/// A node's or micro-triangle's classification.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The alpha test passes everywhere on it.
    Opaque,
    /// The alpha test fails everywhere on it.
    Transparent,
    /// It does both (or comes within the margins of the cutoff).
    Mixed,
}

/// How each triangle's subdivision level is chosen.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum LevelChoice {
    /// The same level for every triangle.
    Fixed(Level),
    /// The smallest level whose micro-triangles cover at most `scale²` texels, capped at `max`.
    Auto {
        /// Target micro-triangle size: `scale × scale` texels of area.
        scale: f32,
        /// The deepest level allowed.
        max: Level,
    },
}

impl Default for LevelChoice {
    fn default() -> LevelChoice {
        LevelChoice::Auto {
            scale: 2.0,
            max: Level::MAX,
        }
    }
}

impl LevelChoice {
    /// The level for a triangle with corner UVs `uvs` over a `width × height` texture.
    pub fn level_for(&self, uvs: [[f32; 2]; 3], width: u32, height: u32) -> Level {
        match *self {
            LevelChoice::Fixed(l) => l,
            LevelChoice::Auto { scale, max } => {
                let area = uv_area_in_texels(uvs, width, height);
                let target = (scale as f64).powi(2).max(f64::MIN_POSITIVE);
                let mut level = 0;
                while level < max.get() && area / 4f64.powi(level as i32) > target {
                    level += 1;
                }
                Level::new(level).unwrap_or(max)
            }
        }
    }
}

/// Area of the UV triangle in texels.
pub fn uv_area_in_texels(uvs: [[f32; 2]; 3], width: u32, height: u32) -> f64 {
    let [a, b, c] = uvs.map(|p| [p[0] as f64 * width as f64, p[1] as f64 * height as f64]);
    let cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    let area = cross.abs() / 2.0;
    if area.is_finite() { area } else { 0.0 }
}
