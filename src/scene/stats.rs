//! What a scene holds and what its bake made of it: the numbers behind `ommscope stats`.

use std::collections::BTreeMap;

use super::bake::Bake;
use super::{AlphaMode, Scene};
use crate::micromap::micromaps::{Micromaps, OmmIndex};
use crate::micromap::state::OpacityState;

/// Counts by opacity state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct StateCounts {
    /// Opaque.
    pub opaque: u64,
    /// Transparent.
    pub transparent: u64,
    /// Unknown, leaning opaque.
    pub unknown_opaque: u64,
    /// Unknown, leaning transparent.
    pub unknown_transparent: u64,
}

impl StateCounts {
    /// Counts `n` micro-triangles (or triangles) in `state`.
    pub fn add(&mut self, state: OpacityState, n: u64) {
        match state {
            OpacityState::Opaque => self.opaque += n,
            OpacityState::Transparent => self.transparent += n,
            OpacityState::UnknownOpaque => self.unknown_opaque += n,
            OpacityState::UnknownTransparent => self.unknown_transparent += n,
        }
    }

    /// All four together.
    pub fn total(&self) -> u64 {
        self.opaque + self.transparent + self.unknown_opaque + self.unknown_transparent
    }
}

/// One material's part of the scene.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MaterialStats {
    /// Its name.
    pub name: String,
    /// `OPAQUE`, `MASK` or `BLEND`.
    pub alpha_mode: &'static str,
    /// The cutoff, for MASK.
    pub cutoff: Option<f32>,
    /// Triangles using it.
    pub triangles: usize,
    /// Its base-colour texture's size, if any.
    pub texture: Option<[u32; 2]>,
}

/// What the file's micromaps said of themselves.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FileMicromapStats {
    /// Subdivision levels of the micromap triangles in use.
    pub levels: Vec<u32>,
    /// Formats of the records, as stored (1: 2-state, 2: 4-state).
    pub formats: Vec<u32>,
    /// Micromap triangle records in the file.
    pub records: usize,
}

/// The scene's counts and the bake's sizes (the JSON object of `ommscope stats --json`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Stats {
    /// Scene name.
    pub scene: String,
    /// All triangles, instances expanded.
    pub triangles: usize,
    /// Triangles under MASK materials (the ones baked).
    pub masked_triangles: usize,
    /// Micro-triangle states over every masked triangle that is not a special index (a reused
    /// micromap counts once per triangle that uses it).
    pub micro_triangles: StateCounts,
    /// Masked triangles stored as special indices, by state.
    pub special_triangles: StateCounts,
    /// Distinct micromaps stored.
    pub unique_micromaps: usize,
    /// Masked triangles that reuse a micromap another triangle stored first.
    pub reused_triangles: usize,
    /// Bytes of the unique micromaps in the Vulkan packed layout.
    pub raw_bytes: usize,
    /// Bytes without reuse (one map per non-special triangle).
    pub raw_bytes_without_reuse: usize,
    /// Wall time of the bake, seconds (preparation + classification + deduplication).
    pub bake_seconds: f64,
    /// Of which the per-material preparation (premultiplied texels, square grids), seconds.
    pub prepare_seconds: f64,
    /// Of which the classification of the distinct inputs, seconds.
    pub classify_seconds: f64,
    /// Distinct bake inputs (material, level, UVs) that were classified; triangles with
    /// identical inputs share the work.
    pub distinct_inputs: usize,
    /// Micro-triangles classified per second of classification.
    pub micro_triangles_per_second: f64,
    /// The bake's estimated work (an upper bound, checked against the settings' `max_work`).
    pub estimated_work: u64,
    /// Masked triangles that hold a micromap (not a special index), per subdivision level.
    pub levels: BTreeMap<u32, usize>,
    /// `"bake"` when the micromaps were baked, `"file"` when they were read from the scene
    /// file's `EXT_mesh_opacity_micromap`.
    pub micromaps_source: &'static str,
    /// For micromaps from the file: the levels and formats (1: 2-state, 2: 4-state) of its
    /// micromap triangles, and how many records it holds.
    pub micromaps_file: Option<FileMicromapStats>,
    /// The bake's settings.
    pub settings: super::bake::BakeSettings,
    /// Bytes per succinct-tree layout (and raw), with and without map reuse.
    pub layouts: Vec<crate::micromap::succinct::SceneSize>,
    /// Per material.
    pub materials: Vec<MaterialStats>,
    /// What the scene calls for beyond opaque shading (counts of the materials triangles use,
    /// and of its lights): [`super::effects::Effects`].
    pub effects: super::effects::EffectCounts,
    /// The coverage maps of the BLEND triangles.
    pub blend: BlendMapStats,
    /// Load warnings.
    pub warnings: Vec<String>,
    /// The process's peak resident memory when the stats were made, bytes (Linux; `None`
    /// elsewhere): load, bake and the layouts' encodings included.
    pub peak_rss_bytes: Option<u64>,
}

/// The raw arrays compressed with zstd (ruzstd's `Fastest`, about zstd level 1), as a
/// yardstick for the trees: the unique maps concatenated, and every entry's map concatenated
/// (where zstd finds the repeats itself). Not randomly accessible, unlike every tree layout.
fn zstd_yardstick(
    mm: &crate::micromap::micromaps::Micromaps,
) -> crate::micromap::succinct::SceneSize {
    use crate::micromap::micromaps::OmmIndex;
    use ruzstd::encoding::{CompressionLevel, compress_to_vec};
    let unique: Vec<u8> = mm
        .maps
        .iter()
        .flat_map(|m| m.as_bytes().iter().copied())
        .collect();
    let every: Vec<u8> = mm
        .entries
        .iter()
        .filter_map(|e| match e.index {
            OmmIndex::Map(m) => mm.maps.get(m as usize),
            OmmIndex::Special(_) => None,
        })
        .flat_map(|m| m.as_bytes().iter().copied())
        .collect();
    let size = |bytes: &[u8]| {
        if bytes.is_empty() {
            0
        } else {
            compress_to_vec(bytes, CompressionLevel::Fastest).len() as u64
        }
    };
    crate::micromap::succinct::SceneSize {
        layout: "zstd-raw".to_owned(),
        bytes: size(&unique),
        bytes_without_reuse: size(&every),
    }
}

/// The `BLEND` triangles' coverage maps ([`super::blend_bake`]): where a blended hit needs
/// no texture read (alpha exactly 0: state transparent; exactly 1: opaque).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct BlendMapStats {
    /// Triangles under BLEND materials.
    pub triangles: usize,
    /// Micro-triangle states over the blended triangles that hold a map.
    pub micro_triangles: StateCounts,
    /// Blended triangles stored as special indices, by state.
    pub special_triangles: StateCounts,
    /// Distinct maps.
    pub unique_micromaps: usize,
    /// Bytes of the unique maps (4-state, Vulkan packed layout).
    pub raw_bytes: usize,
    /// Share of the mapped micro-triangles whose alpha is known (0 or 1): a blended any-hit
    /// there reads no texture.
    pub known_share: f64,
    /// Wall time of their bake (within `bake_seconds`), seconds.
    pub bake_seconds: f64,
}

/// Per-entry state counts of `mm`: the micro-triangles of the entries with a map (a reused
/// map counts once per entry), the entries that are special indices, the entries with a map
/// per level, and the entries that reuse a map stored first.
fn count_states(mm: &Micromaps) -> (StateCounts, StateCounts, BTreeMap<u32, usize>, usize) {
    let mut per_map = vec![StateCounts::default(); mm.maps.len()];
    for (counts, map) in per_map.iter_mut().zip(&mm.maps) {
        for i in 0..map.level().micro_triangle_count() {
            if let Some(s) = map.get(i) {
                counts.add(s, 1);
            }
        }
    }
    let mut micro = StateCounts::default();
    let mut special = StateCounts::default();
    let mut levels = BTreeMap::new();
    let mut seen = vec![false; mm.maps.len()];
    let mut reused = 0;
    for e in &mm.entries {
        match e.index {
            OmmIndex::Special(s) => special.add(s.0, 1),
            OmmIndex::Map(m) => {
                *levels.entry(e.level.get()).or_insert(0) += 1;
                let c = per_map[m as usize];
                micro.opaque += c.opaque;
                micro.transparent += c.transparent;
                micro.unknown_opaque += c.unknown_opaque;
                micro.unknown_transparent += c.unknown_transparent;
                if std::mem::replace(&mut seen[m as usize], true) {
                    reused += 1;
                }
            }
        }
    }
    (micro, special, levels, reused)
}

impl Stats {
    /// Counts everything. O(triangles + unique map sizes).
    pub fn new(scene: &Scene, bake: &Bake) -> Stats {
        let mm = &bake.micromaps;
        let (micro, special, levels, reused) = count_states(mm);
        let blend = {
            let b = &bake.blend_micromaps;
            let (micro, special, _, _) = count_states(b);
            let known = micro.opaque + micro.transparent;
            let all = known + micro.unknown_opaque + micro.unknown_transparent;
            BlendMapStats {
                triangles: b.entries.len(),
                micro_triangles: micro,
                special_triangles: special,
                unique_micromaps: b.maps.len(),
                raw_bytes: b.raw_bytes(),
                known_share: if all > 0 {
                    known as f64 / all as f64
                } else {
                    0.0
                },
                bake_seconds: bake.blend_seconds,
            }
        };
        let mut per_material = vec![0usize; scene.materials.len()];
        for t in &scene.triangles {
            per_material[t.material as usize] += 1;
        }
        let materials = scene
            .materials
            .iter()
            .zip(per_material)
            .map(|(m, triangles)| MaterialStats {
                name: m.name.clone(),
                alpha_mode: match m.alpha_mode {
                    AlphaMode::Opaque => "OPAQUE",
                    AlphaMode::Mask { .. } => "MASK",
                    AlphaMode::Blend => "BLEND",
                },
                cutoff: match m.alpha_mode {
                    AlphaMode::Mask { cutoff } => Some(cutoff),
                    _ => None,
                },
                triangles,
                texture: m.base_color_texture.map(|b| {
                    let t = &scene.textures[b.texture];
                    [t.width, t.height]
                }),
            })
            .collect();
        Stats {
            scene: scene.name.clone(),
            triangles: scene.triangles.len(),
            masked_triangles: mm.entries.len(),
            micro_triangles: micro,
            special_triangles: special,
            unique_micromaps: mm.maps.len(),
            reused_triangles: reused,
            raw_bytes: mm.raw_bytes(),
            raw_bytes_without_reuse: mm.raw_bytes_without_reuse(),
            bake_seconds: bake.seconds,
            prepare_seconds: bake.prepare_seconds,
            classify_seconds: bake.classify_seconds,
            distinct_inputs: bake.distinct_inputs,
            micro_triangles_per_second: bake.micro_triangles as f64
                / bake.classify_seconds.max(1e-9),
            estimated_work: bake.estimated_work,
            levels,
            micromaps_source: bake.source.name(),
            micromaps_file: match (bake.source, &scene.file_micromaps) {
                (super::bake::MicromapsSource::File, Some(f)) => Some(FileMicromapStats {
                    levels: f.levels.clone(),
                    formats: f.formats.clone(),
                    records: f.records,
                }),
                _ => None,
            },
            settings: bake.settings,
            // Encoding can only fail on a map of the wrong length, which a bake never makes.
            layouts: {
                let mut rows = crate::micromap::succinct::scene_sizes(mm).unwrap_or_default();
                rows.push(zstd_yardstick(mm));
                rows
            },
            materials,
            effects: super::effects::Effects::of(scene).counts(),
            blend,
            warnings: scene.warnings.clone(),
            peak_rss_bytes: super::size_bake::peak_rss_bytes(),
        }
    }

    /// A table for people.
    pub fn table(&self) -> String {
        let m = &self.micro_triangles;
        let s = &self.special_triangles;
        let pct = |x: u64| 100.0 * x as f64 / m.total().max(1) as f64;
        let mut out = String::new();
        out += &format!("scene               {}\n", self.scene);
        out += &format!(
            "triangles           {} ({} under MASK)\n",
            self.triangles, self.masked_triangles
        );
        out += &format!(
            "micro-triangles     {} opaque {:.1}%, transparent {:.1}%, unknown-opaque {:.1}%, unknown-transparent {:.1}%\n",
            m.total(),
            pct(m.opaque),
            pct(m.transparent),
            pct(m.unknown_opaque),
            pct(m.unknown_transparent)
        );
        out += &format!(
            "special triangles   {} opaque, {} transparent, {} unknown-opaque, {} unknown-transparent\n",
            s.opaque, s.transparent, s.unknown_opaque, s.unknown_transparent
        );
        out += &format!(
            "micromaps           {} unique, {} triangles reuse one\n",
            self.unique_micromaps, self.reused_triangles
        );
        out += &format!(
            "raw bytes           {} ({} without reuse)\n",
            self.raw_bytes, self.raw_bytes_without_reuse
        );
        let e = &self.effects;
        out += &format!(
            "effects             alpha test {}, blend {}, transmission {} (volume {}), emissive {}, \
             lights {}{}, shadows {}\n",
            e.alpha_test,
            e.blend,
            e.transmission,
            e.volume,
            e.emissive,
            e.lights,
            if e.default_sun == 1 {
                " (the default sun)"
            } else {
                ""
            },
            if e.shadows == 1 { "yes" } else { "none" }
        );
        let b = &self.blend;
        if b.triangles > 0 {
            out += &format!(
                "blend maps          {} blended triangles: {} with a map ({} maps, {} bytes; alpha \
                 known, 0 or 1, on {:.1}% of their micro-triangles: {} transparent, {} opaque, {} \
                 partly covered), special indices {} transparent, {} opaque, {} partly covered; \
                 {:.2} s\n",
                b.triangles,
                b.triangles as u64
                    - (b.special_triangles.opaque
                        + b.special_triangles.transparent
                        + b.special_triangles.unknown_opaque
                        + b.special_triangles.unknown_transparent),
                b.unique_micromaps,
                b.raw_bytes,
                100.0 * b.known_share,
                b.micro_triangles.transparent,
                b.micro_triangles.opaque,
                b.micro_triangles.unknown_opaque + b.micro_triangles.unknown_transparent,
                b.special_triangles.transparent,
                b.special_triangles.opaque,
                b.special_triangles.unknown_opaque + b.special_triangles.unknown_transparent,
                b.bake_seconds
            );
        }
        let levels: Vec<String> = self
            .levels
            .iter()
            .map(|(l, n)| format!("{l}: {n}"))
            .collect();
        out += &format!("levels              {}\n", levels.join(", "));
        match &self.micromaps_file {
            Some(f) => {
                out += &format!(
                    "micromaps from      the file ({} records; levels {:?}, formats {:?})\n",
                    f.records, f.levels, f.formats
                )
            }
            None => out += "micromaps from      the bake\n",
        }
        out += &format!(
            "bake                {:.3} s ({:.3} s preparing materials, {:.3} s classifying {} distinct inputs: {:.1} M micro-triangles/s)\n",
            self.bake_seconds,
            self.prepare_seconds,
            self.classify_seconds,
            self.distinct_inputs,
            self.micro_triangles_per_second / 1e6
        );
        for l in &self.layouts {
            out += &format!(
                "layout              {:<14} {:>10} bytes ({:>5.1}% of raw), {:>10} without reuse\n",
                l.layout,
                l.bytes,
                100.0 * l.bytes as f64 / self.raw_bytes.max(1) as f64,
                l.bytes_without_reuse
            );
        }
        for mat in &self.materials {
            out += &format!(
                "material            {:<24} {:<6} {:>7} triangles{}{}\n",
                mat.name,
                mat.alpha_mode,
                mat.triangles,
                mat.cutoff
                    .map_or(String::new(), |c| format!(", cutoff {c}")),
                mat.texture
                    .map_or(String::new(), |[w, h]| format!(", texture {w}×{h}"))
            );
        }
        for w in &self.warnings {
            out += &format!("warning             {w}\n");
        }
        out
    }
}
