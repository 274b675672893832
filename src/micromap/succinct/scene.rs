//! A scene's micromap bytes in every layout, for `ommscope stats`.
//!
//! Each map is encoded on its own and rounded up to whole bytes (a Vulkan triangle's data
//! offset is in bytes), then summed: **with reuse** over the unique maps (each stored once, as
//! [`Micromaps`] deduplicates them), **without reuse** over every triangle entry that uses a
//! map (special indices take no data in any layout). The `dag-scene` row is one
//! [`SceneDag`] for all maps: with reuse one root per unique map, without one per entry (its
//! node pool is the same either way). Level and format per map are the triangle descriptor's,
//! not counted.

use rayon::prelude::*;

use crate::micromap::micromaps::{Micromaps, OmmIndex};

use super::dag::SceneDag;
use super::error::SuccinctError;
use super::layout::Layout;
use super::tree::OpacityTree;

/// One row: a layout's total bytes over a scene.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SceneSize {
    /// `raw`, a layout name, or `dag-scene`.
    pub layout: String,
    /// Bytes for the unique maps.
    pub bytes: u64,
    /// Bytes with one map per triangle entry.
    pub bytes_without_reuse: u64,
}

/// Bytes of `micromaps` in `raw`, the four lossless layouts and `dag-scene`, in that order.
/// O(total micro-triangles), in parallel over maps (~1.2 s for 10^4 blobby level-6 maps on a
/// 2-core Xeon, release).
pub fn scene_sizes(micromaps: &Micromaps) -> Result<Vec<SceneSize>, SuccinctError> {
    let mut rows = vec![SceneSize {
        layout: "raw".to_owned(),
        bytes: micromaps.raw_bytes() as u64,
        bytes_without_reuse: micromaps.raw_bytes_without_reuse() as u64,
    }];
    for layout in Layout::LOSSLESS {
        rows.push(scene_size(micromaps, layout)?);
    }
    let dag = SceneDag::build(micromaps)?;
    rows.push(SceneSize {
        layout: SceneDag::NAME.to_owned(),
        bytes: dag.bits().div_ceil(8),
        bytes_without_reuse: dag.bits_without_reuse(micromaps).div_ceil(8),
    });
    Ok(rows)
}

/// Bytes of `micromaps` in one layout (each map on its own, rounded up to bytes).
pub fn scene_size(micromaps: &Micromaps, layout: Layout) -> Result<SceneSize, SuccinctError> {
    let per_map: Vec<u64> = micromaps
        .maps
        .par_iter()
        .map(|m| {
            Ok(layout
                .build(&m.states(), m.level(), m.format())?
                .bits()
                .div_ceil(8))
        })
        .collect::<Result<_, SuccinctError>>()?;
    let without: u64 = micromaps
        .entries
        .iter()
        .filter_map(|e| match e.index {
            OmmIndex::Map(m) => per_map.get(m as usize).copied(),
            OmmIndex::Special(_) => None,
        })
        .sum();
    Ok(SceneSize {
        layout: layout.to_string(),
        bytes: per_map.iter().sum(),
        bytes_without_reuse: without,
    })
}
