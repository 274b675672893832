//! One bake's maps in every evaluated layout: bytes, CPU look-up time, and for the lossy
//! layouts the collapsed maps themselves (which change states, so they get their own frames
//! and accuracy).

use std::hint::black_box;
use std::time::{Duration, Instant};

use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

use crate::micromap::index::exact;
use crate::micromap::micromaps::{Micromaps, OmmIndex};
use crate::micromap::raw::RawMicromap;
use crate::micromap::state::Format;
use crate::micromap::succinct::{
    Compact, Encoded, Layout, LossyBudget, LossyMode, OpacityTree, collapse,
};

use super::EvalError;

/// A layout of the sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EvalLayout {
    /// The Vulkan packed array (`RawMicromap`), what `raw2`/`raw4` read.
    Raw,
    /// A lossless succinct layout.
    Tree(Layout),
    /// A lossy collapse of each map within `budget · 4^level` micro-triangles changed, stored
    /// compact.
    Lossy {
        /// Unknown-collapse or majority.
        mode: LossyMode,
        /// The bound, a fraction of each map's micro-triangles.
        budget: f64,
    },
}

impl EvalLayout {
    /// The CSV name: `raw`, `talk`, `compact`, `level-order`, `dag`, `unknown:1%`, ...
    pub fn label(&self) -> String {
        match self {
            EvalLayout::Raw => "raw".to_owned(),
            EvalLayout::Tree(l) => l.to_string(),
            EvalLayout::Lossy { mode, budget } => format!("{}:{}%", mode.name(), budget * 100.0),
        }
    }

    /// Whether it changes states.
    pub fn is_lossy(&self) -> bool {
        matches!(self, EvalLayout::Lossy { .. })
    }

    /// Whether it can hold maps of `format` (unknown-collapse needs 4 states).
    pub fn fits(&self, format: Format) -> bool {
        !matches!(
            (self, format),
            (
                EvalLayout::Lossy {
                    mode: LossyMode::UnknownCollapse,
                    ..
                },
                Format::TwoState
            )
        )
    }
}

/// What one layout gave for one bake.
#[derive(Clone, Debug)]
pub struct LayoutResult {
    /// The layout.
    pub layout: EvalLayout,
    /// Bytes of the unique maps, each rounded up to a byte.
    pub micromap_bytes: u64,
    /// CPU look-up time per `(u, v)` query, exact index included, nanoseconds (`None` when
    /// every triangle is a special index).
    pub lookup_ns: Option<f64>,
    /// Lossy layouts: the collapsed maps (same entries) and the micro-triangles the collapse
    /// changed against the bake (the count the budget bounds), over all masked triangles.
    pub lossy: Option<(Micromaps, u64)>,
}

/// `n` look-up queries: a map used by some triangle (uniformly over the triangles that have
/// one) and a uniform point. Empty when no triangle has a map.
pub fn lookup_points(micromaps: &Micromaps, n: usize, seed: u64) -> Vec<(u32, f32, f32)> {
    let with_map: Vec<u32> = micromaps
        .entries
        .iter()
        .filter_map(|e| match e.index {
            OmmIndex::Map(m) => Some(m),
            OmmIndex::Special(_) => None,
        })
        .collect();
    if with_map.is_empty() {
        return Vec::new();
    }
    let mut rng = SmallRng::seed_from_u64(seed);
    crate::bench::points::uniform(n, seed)
        .into_iter()
        .map(|[u, v]| (with_map[rng.random_range(0..with_map.len())], u, v))
        .collect()
}

/// Mean time of `f` over `points`, in order, until all are done or `budget` has passed
/// (at least 64 queries), nanoseconds.
fn time_lookups(
    points: &[(u32, f32, f32)],
    budget: Duration,
    f: impl Fn(u32, f32, f32) -> u32,
) -> Option<f64> {
    if points.is_empty() {
        return None;
    }
    let start = Instant::now();
    let (mut n, mut acc) = (0usize, 0u32);
    for chunk in points.chunks(64) {
        for &(m, u, v) in chunk {
            acc = acc.wrapping_add(f(m, u, v));
        }
        n += chunk.len();
        if start.elapsed() >= budget {
            break;
        }
    }
    black_box(acc);
    Some(start.elapsed().as_secs_f64() * 1e9 / n as f64)
}

fn encode(micromaps: &Micromaps, layout: Layout) -> Result<Vec<Encoded>, EvalError> {
    Ok(micromaps
        .maps
        .par_iter()
        .map(|m| layout.build(&m.states(), m.level(), m.format()))
        .collect::<Result<_, _>>()?)
}

/// Measures `layout` over `micromaps` with the query set `points` (time-boxed to `budget`).
pub fn measure(
    micromaps: &Micromaps,
    layout: EvalLayout,
    points: &[(u32, f32, f32)],
    budget: Duration,
) -> Result<LayoutResult, EvalError> {
    match layout {
        EvalLayout::Raw => {
            let maps = &micromaps.maps;
            let lookup_ns = time_lookups(points, budget, |m, u, v| {
                let map = &maps[m as usize];
                map.get(exact::uv2index(u, v, map.level()))
                    .map_or(0, |s| s as u32)
            });
            Ok(LayoutResult {
                layout,
                micromap_bytes: micromaps.raw_bytes() as u64,
                lookup_ns,
                lossy: None,
            })
        }
        EvalLayout::Tree(l) => {
            let trees = encode(micromaps, l)?;
            let lookup_ns = time_lookups(points, budget, |m, u, v| {
                trees[m as usize].lookup_unchecked(u, v) as u32
            });
            Ok(LayoutResult {
                layout,
                micromap_bytes: trees.iter().map(|t| t.bits().div_ceil(8)).sum(),
                lookup_ns,
                lossy: None,
            })
        }
        EvalLayout::Lossy { mode, budget: frac } => {
            let collapsed: Vec<(RawMicromap, Compact, u64)> = micromaps
                .maps
                .par_iter()
                .map(|m| {
                    let bound = (frac * m.level().micro_triangle_count() as f64).floor() as u64;
                    let lossy = collapse(
                        &m.states(),
                        m.level(),
                        m.format(),
                        mode,
                        LossyBudget {
                            max_changed: Some(bound),
                            target_bits: None,
                        },
                    )?;
                    let tree = Compact::build(&lossy.states, m.level(), m.format())?;
                    let raw = RawMicromap::from_states(&lossy.states, m.level(), m.format())
                        .map_err(|e| EvalError::Mismatch(e.to_string()))?;
                    Ok((raw, tree, lossy.report.changed()))
                })
                .collect::<Result<_, EvalError>>()?;
            let lookup_ns = time_lookups(points, budget, |m, u, v| {
                collapsed[m as usize].1.lookup_unchecked(u, v) as u32
            });
            let changed = micromaps
                .entries
                .iter()
                .filter_map(|e| match e.index {
                    OmmIndex::Map(m) => Some(collapsed[m as usize].2),
                    OmmIndex::Special(_) => None,
                })
                .sum();
            let micromap_bytes = collapsed.iter().map(|c| c.1.bits().div_ceil(8)).sum();
            let maps = Micromaps {
                entries: micromaps.entries.clone(),
                maps: collapsed.into_iter().map(|c| c.0).collect(),
            };
            Ok(LayoutResult {
                layout,
                micromap_bytes,
                lookup_ns,
                lossy: Some((maps, changed)),
            })
        }
    }
}
