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
//! nearest filtering. Each square is classified as surely opaque, surely transparent or mixed
//! (per 8 × 8 tile, the first time a query needs it, under a min/max pyramid that decides
//! most of the texture by the range of its texels). A (micro-)triangle is opaque if every square it overlaps is surely
//! opaque, transparent if every one is surely transparent; where it overlaps a mixed square,
//! the patch's exact range over the overlap (the triangle clipped to the square: a bilinear
//! function's extremes lie on the boundary, so vertices and edge extremes suffice) decides.
//! The walk goes down the bird-curve hierarchy and stops at the first node proven uniform, so
//! the cost follows the length of the alpha boundary, not the number of micro-triangles.
//!
//! ## Coarse levels: the codes read directly
//!
//! Where a micro-triangle's grown box holds 64 to 2¹⁶ squares (a 1024² texture at levels 4
//! to 7) and every 8-bit code surely passes or surely fails (bilinear filtering, no code
//! within the margin of the cutoff), the bake builds no grid
//! ([`TriangleBaker::needs_grid`] says so): after four sample points, the walk takes each
//! node's band of 32 rows of squares at a time and decides it by whether some texel of the
//! block under the band's strip passes and some fails (the texture's pass bits, one bit a
//! texel, built by the first such bake and kept with the grid's cache), splits a band it
//! does not decide into bands of a quarter the rows, and walks those of 2 rows square by
//! square, 64 squares' classes at once, clipping the mixed ones (`coarse`). The verdicts
//! are those of the walk over every square, with no work bound (a micro-triangle reads at
//! most 2¹⁶ squares' pass bits).
//! There the grid's preparation, one pass over every texel plus its tiles and pyramid, cost
//! more than the whole classification.
//!
//! ## Cost: bounded by the output, not by the UV span
//!
//! A node whose bounding box, grown by the position margin, covers one square or two side by
//! side (at level 10 on sub-texel micro-triangles, 97 % of the leaves and over half of the inner
//! nodes) is decided from those squares' classes directly, and on a mixed square from the
//! patch's range over the node's triangle (clipped only where it crosses the square's edge):
//! the verdict the general path below gives, for a fraction of its work.
//! Any other micro-triangle's bounding box is classified by one rectangle query on the grid's
//! pyramid (its cost follows the box's perimeter in tiles, and it stops at the first proof of
//! mixed).
//! One whose grown box holds at most [`MICRO_TRIANGLE_WORK_BOUND`] (64) squares is walked
//! square by square, as described above. A larger one is first tried at 16 interior points
//! (a point where the alpha test surely fails and one where it surely passes prove it mixed),
//! then, past 1024 squares (or where no exact walk follows), with an inscribed axis-aligned
//! rectangle (mixed when the squares wholly inside it include a mixed one, or an opaque and a
//! transparent one). Up to 2¹⁴ squares (a few tile rows: the micro-triangles of a 1024²
//! texture at levels 4 to 6) it is then walked a band of tile rows at a time: one rectangle
//! query over the columns the band's strip of the micro-triangle overlaps decides the band's
//! rows at once, and only a band that query finds mixed is walked a row of squares at a time,
//! each row's run looked up tile by tile (so a micro-triangle whose box meets the alpha
//! boundary only outside it costs a query per band).
//! Larger ones are split into sub-triangles whose boxes are queried, only small non-uniform
//! parts are walked, and the first proof of mixed ends it. All of this is bounded
//! per micro-triangle by [`leaf_work_bound`] units (a square visited, a sub-triangle counted,
//! a band's or a row's look-up by its width):
//! [`MICRO_TRIANGLE_WORK_BOUND`] (64) at deep levels, more at coarse ones, where a triangle's
//! few micro-triangles share a budget of [`TRIANGLE_WORK_BUDGET`] (2²² units: at level 0 one
//! micro-triangle, a long sliver say, may visit 4 M squares, as the unbounded walk did). Past
//! the bound the micro-triangle is called unknown. That is conservative, and the **one place
//! where tightness is given up**: it can only happen to micro-triangles larger than the bound
//! in squares that neither count proves uniform nor the rectangle proves mixed (in practice:
//! huge UV spans under clamp-to-edge, or levels far coarser than the texels). On every shared
//! scene and the built-in one the bake equals the unbounded walk's at the automatic level.
//! Whole bakes are filled at once, in O(`4^level`), when
//!
//! - every micro-triangle **contains a whole texture period** (repeat or mirrored repeat on
//!   both axes; the test: a period-sized axis-aligned rectangle fits inside, with the position
//!   margin to spare; micro-triangles of one level are translates or point reflections of one
//!   shape, so one answers for all): it reaches every alpha value, so it is mixed unless the
//!   period is uniform;
//! - or **nothing can be decided**: every texel lies within the alpha margin of the cutoff
//!   (at UV magnitudes where the position margin, turned into an alpha margin for bilinear
//!   filtering, spans the whole alpha range).
//!
//! So a quad whose UVs span 10⁴ to 10⁷ repeats of a 16² texture bakes at level 12 (2 × 16 M
//! micro-triangles) in 0.04–0.06 s of `stats`, where it took 33 s and more before (release build,
//! two cores; `python3 docs/hostile/run.py`, table in `docs/robustness.md`). At 10³ repeats the
//! micro-triangles are about 4 texels across and each needs its own classification: a 5.6 s
//! bake on two threads (it was 17 s), within the work estimate of about 10⁹ units. A triangle
//! baked at level 9 or deeper walks its 64 depth-3 subtrees in parallel (the same verdicts).
//! Before a scene is baked, its cost is estimated ([`TriangleBaker::work_estimate`]) and checked
//! against a limit (`scene::bake::BakeSettings::max_work`).
//!
//! ## The lean of unknown micro-triangles
//!
//! Mixed micro-triangles become unknown-opaque or unknown-transparent by which side covers more
//! of 16 sample points (4-state: 4 of them; 2-state: that side), except in the two whole-bake
//! fills above, where the samples would say nothing about a micro-triangle that spans a whole
//! period (or on which no hit can be placed within the margins): there they lean as the
//! texture does, opaque when at least half of its texels pass the alpha test
//! (`alpha >= cutoff`), computed once per material.

mod coarse;
pub mod grid;
pub mod polygon;
mod triangle;

pub use triangle::{
    ALPHA_ERROR, GridCache, MICRO_TRIANGLE_WORK_BOUND, TRIANGLE_WORK_BUDGET, TriangleBaker,
    leaf_work_bound,
};

use crate::micromap::index::Level;

/// The most triangles one rayon task bakes, for every loop that bakes a scene's triangles in
/// parallel (`with_max_len`): one. A triangle's bake takes from microseconds to milliseconds
/// and neighbours (one mesh, one region of the texture) cost alike, so rayon's default split
/// into a few long runs per thread left a thread idle at the end: on GlassVaseFlowers' 1698
/// distinct triangles two threads gave 1.67× one at level 4 and 1.53–1.70× at level 6, and
/// 1.95–1.97× with one triangle a task, with meshoptimizer's 1.99× in the same runs (`bench
/// bake --peer meshopt --threads 1,2`, `docs/bake-peer.md`). A task costs rayon well under a
/// microsecond.
pub const TRIANGLES_PER_TASK: usize = 1;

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
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
