//! A bake that keeps only sizes: every layout's bytes of a scene's micromaps, counted map by
//! map as the maps are baked, with none of them kept. What `ommscope stats --sizes-only` and
//! `eval --scale`'s memory table measure at production scale (10⁵–10⁶ leaf cards, level 10),
//! where the raw maps alone would not fit in memory (2 · 10⁶ distinct level-10 maps are
//! 512 GiB in 4-state).
//!
//! ## Pipeline
//!
//! The distinct bake inputs (material, level, UVs: `scene::bake::distinct_jobs`) are baked a
//! batch at a time, in parallel within a batch. Each baked map is then, in input order:
//!
//! 1. a **special index** when uniform (no bytes in any layout);
//! 2. else its nodes are interned in the scene-wide dag ([`SceneDagCounter`]), and it is looked
//!    up among the distinct maps seen so far by its level and **dag root**: the nodes are
//!    hash-consed, so equal roots of one level are equal maps, and reuse is found exactly, as
//!    [`MicromapsBuilder`] finds it on the raw
//!    bytes (a repeat's nodes are all there already: interning it stores nothing);
//! 3. a new map has its bytes counted in every lossless layout ([`Layout::LOSSLESS`], each map
//!    rounded up to whole bytes as `stats` does); a repeat adds its bytes to the totals
//!    without reuse only.
//!
//! The numbers equal those of a full bake's `stats` ([`crate::micromap::succinct::scene_sizes`])
//! for the same scene and settings (tested).
//!
//! ## Stopping and going on
//!
//! With a checkpoint folder ([`SizeBakeOptions::checkpoint`], `--checkpoint DIR`), the counts
//! so far are written there every few minutes, when cancelled and at the end
//! ([`super::size_checkpoint`]); a bake given a folder that holds a checkpoint of the same
//! scene and settings goes on after its last counted input. The counts are the same as one
//! uninterrupted run's (tested), at any thread count: inputs are counted in order whatever
//! the batches.
//!
//! ## Memory
//!
//! One batch of baked states (`batch · 4^L` bytes: 64 MiB for 64 level-10 maps), 8 bytes and
//! a control byte per distinct map (its level and root, the reuse look-up's key), and the scene
//! dag's node table (16 bytes a node and 6–11 bytes of hash table: the dag-scene layout's own
//! size, about 5×): bounded by what the bake outputs, not by the raw size. [`peak_rss_bytes`]
//! reports the process's high-water mark.
//!
//! ## Cost
//!
//! Per distinct input: the bake, the map's tree ([`Pyramid`], O(4^L) byte compares) and from
//! it the five encodings and the scene dag's local nodes (O(nodes) each), in parallel within a
//! batch; then, on one thread, the reuse look-up and the interning of the map's mixed nodes,
//! O(those nodes), while the next batch is baked on the other threads (and on this one once it
//! is done counting).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use rustc_hash::FxHashSet;

use super::Scene;
use super::bake::{
    BakeError, BakeSettings, PreparedScene, check_work, distinct_jobs, prepared_bakers,
};
use super::size_checkpoint::{
    BakeIdentity, CheckpointError, CheckpointWriter, Checkpointing, Restored, Saved,
};
use super::stats::StateCounts;
use crate::micromap::bake::TRIANGLES_PER_TASK;
use crate::micromap::index::Level;
use crate::micromap::micromaps::{Micromaps, MicromapsBuilder};
use crate::micromap::raw::RawMicromap;
use crate::micromap::state::{Format, OpacityState};
use crate::micromap::succinct::{
    Layout, LocalNodes, OpacityTree, Pyramid, SceneDag, SceneDagCounter, SceneSize, SuccinctError,
};

/// Distinct inputs baked per batch, per thread: enough to keep every thread busy, few enough
/// that a batch of level-10 maps stays within tens of MiB.
pub const BATCH_PER_THREAD: usize = 16;

/// What a size-only bake counted (the JSON object of `stats --sizes-only --json`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct SizeBake {
    /// Scene name.
    pub scene: String,
    /// The bake's settings.
    pub settings: BakeSettings,
    /// Triangles under MASK materials.
    pub masked_triangles: usize,
    /// Distinct bake inputs (material, level, UVs) classified.
    pub distinct_inputs: usize,
    /// Masked triangles stored as special indices, by state.
    pub special_triangles: StateCounts,
    /// Masked triangles that hold a map (not a special index).
    pub map_triangles: usize,
    /// Distinct maps.
    pub unique_micromaps: usize,
    /// Masked triangles that hold a map, per subdivision level.
    pub levels: BTreeMap<u32, usize>,
    /// Micro-triangles classified (`4^level` per distinct input).
    pub micro_triangles: u64,
    /// Bytes per layout (`raw`, the lossless layouts, `dag-scene`), with and without reuse.
    pub layouts: Vec<SceneSize>,
    /// Distinct nodes of the scene-wide dag.
    pub dag_scene_nodes: usize,
    /// Wall time, seconds: preparation, then baking and counting; summed over the runs of a
    /// bake resumed from a checkpoint.
    pub seconds: f64,
    /// Of which the preparation (premultiplied texels, square grids), seconds.
    pub prepare_seconds: f64,
    /// Threads of the rayon pool it ran in.
    pub threads: usize,
    /// The process's peak resident memory after the bake, bytes (Linux; `None` elsewhere);
    /// the highest of its runs' for a bake resumed from a checkpoint.
    pub peak_rss_bytes: Option<u64>,
    /// Runs it took: 1, or more for a bake resumed from a checkpoint.
    pub runs: u32,
    /// The inputs a checkpoint had counted when this run resumed it (`None`: not resumed).
    pub resumed_from: Option<usize>,
    /// Up to the `sample` distinct maps asked for, spread evenly over the inputs (one entry
    /// each), for timing look-ups at scale; not in the JSON.
    #[serde(skip)]
    pub sample: Micromaps,
}

impl SizeBake {
    /// A table for people: the counts, then each layout's bytes and its ratio to raw with
    /// reuse and to raw without.
    pub fn table(&self) -> String {
        let s = &self.special_triangles;
        let mut out = String::new();
        out += &format!("scene               {}\n", self.scene);
        out += &format!(
            "masked triangles    {} ({} distinct inputs), {} hold a map, {} special \
             ({} opaque, {} transparent, {} unknown)\n",
            self.masked_triangles,
            self.distinct_inputs,
            self.map_triangles,
            s.total(),
            s.opaque,
            s.transparent,
            s.unknown_opaque + s.unknown_transparent
        );
        out += &format!("unique micromaps    {}\n", self.unique_micromaps);
        let levels: Vec<String> = self
            .levels
            .iter()
            .map(|(l, n)| format!("L{l}: {n}"))
            .collect();
        out += &format!("levels              {}\n", levels.join(", "));
        out += &format!(
            "bake                {:.2} s ({:.2} s preparing), {} thread(s), {} micro-triangles\n",
            self.seconds, self.prepare_seconds, self.threads, self.micro_triangles
        );
        if let Some(done) = self.resumed_from {
            out += &format!(
                "resumed             from a checkpoint at {done} of {} inputs; {} runs in all\n",
                self.distinct_inputs, self.runs
            );
        }
        if let Some(rss) = self.peak_rss_bytes {
            out += &format!(
                "peak memory         {:.1} MiB\n",
                rss as f64 / (1u64 << 20) as f64
            );
        }
        let raw = self.layout("raw");
        let (raw_reuse, raw_every) = raw.map_or((0, 0), |r| (r.bytes, r.bytes_without_reuse));
        out += "\n| layout | bytes | raw + reuse / bytes | raw / bytes | bytes without reuse |\n";
        out += "|---|---:|---:|---:|---:|\n";
        for row in &self.layouts {
            let ratio = |x: u64| {
                if row.bytes == 0 {
                    "-".to_owned()
                } else {
                    format!("{:.1}", x as f64 / row.bytes as f64)
                }
            };
            out += &format!(
                "| {} | {} | {} | {} | {} |\n",
                row.layout,
                row.bytes,
                ratio(raw_reuse),
                ratio(raw_every),
                row.bytes_without_reuse
            );
        }
        out
    }

    /// The row of `layout` (`raw`, `talk`, ..., `dag-scene`).
    pub fn layout(&self, layout: &str) -> Option<&SceneSize> {
        self.layouts.iter().find(|s| s.layout == layout)
    }
}

/// Why a size-only bake stopped.
#[derive(Debug, thiserror::Error)]
pub enum SizeBakeError {
    /// The bake itself was refused.
    #[error(transparent)]
    Bake(#[from] BakeError),
    /// A map could not be encoded (a bug: the baker's maps are always valid).
    #[error("encoding a baked map: {0}")]
    Encode(#[from] SuccinctError),
    /// A sampled map could not be packed (a bug, as above).
    #[error("packing a baked map: {0}")]
    Raw(#[from] crate::micromap::raw::RawError),
    /// The checkpoint could not be written, or the one given is damaged or another bake's.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// `cancel` was set.
    #[error("cancelled after {done} of {total} distinct inputs")]
    Cancelled {
        /// Inputs baked when it stopped.
        done: usize,
        /// Inputs in all.
        total: usize,
    },
}

/// One baked input, as the sequential pass takes it.
enum Baked {
    Special(OpacityState),
    Map {
        level: Level,
        /// Bytes in raw and in each of [`Layout::LOSSLESS`].
        bytes: [u64; 6],
        /// The map's nodes for the scene dag.
        nodes: LocalNodes,
        /// The states, only when the sample may want them.
        states: Option<Vec<OpacityState>>,
    },
}

/// What the one-thread part of the size-only bake keeps while it counts the batches.
struct Tally {
    format: Format,
    /// Bytes per layout (raw, then [`Layout::LOSSLESS`]) over the distinct maps.
    unique: [u64; 6],
    /// The same over every triangle that holds a map.
    every: [u64; 6],
    special: StateCounts,
    levels: BTreeMap<u32, usize>,
    map_triangles: usize,
    /// The distinct maps by level and scene-dag root (an exact identity: the module docs).
    seen: FxHashSet<(u32, u32)>,
    /// The same in the order first seen, when checkpointing (what `maps.bin` holds).
    order: Option<Vec<[u32; 2]>>,
    dag: SceneDagCounter,
    sampled: MicromapsBuilder,
    /// Maps to keep, and every how many inputs.
    sample: usize,
    stride: usize,
    next_sample: usize,
    /// The inputs whose maps were kept, in order.
    sampled_inputs: Vec<usize>,
}

impl Tally {
    /// Counts one baked batch whose first input is `first` (inputs in order): a special
    /// index, a repeat, or a new map (its bytes, its nodes interned in the scene dag, and
    /// kept when the sample wants it).
    fn count(
        &mut self,
        first: usize,
        baked: Vec<Baked>,
        uses: &[u64],
        jobs: &[(u32, Level)],
    ) -> Result<(), SizeBakeError> {
        for (k, baked) in baked.into_iter().enumerate() {
            let job = first + k;
            let n = uses[job];
            match baked {
                Baked::Special(state) => self.special.add(state, n),
                Baked::Map {
                    level,
                    bytes,
                    nodes,
                    states,
                } => {
                    self.map_triangles += n as usize;
                    *self.levels.entry(level.get()).or_default() += n as usize;
                    let root = self.dag.intern_local(&nodes)?;
                    // Equal maps have equal bytes: a repeat's are its first's.
                    if self.seen.insert((level.get(), root)) {
                        self.dag.count_map();
                        if let Some(order) = &mut self.order {
                            order.push([level.get(), root]);
                        }
                        if let Some(states) = states
                            .as_ref()
                            .filter(|_| job >= self.next_sample && self.sampled.len() < self.sample)
                        {
                            self.keep_sample(jobs, job, states)?;
                        }
                        for (u, b) in self.unique.iter_mut().zip(bytes) {
                            *u += b;
                        }
                    }
                    for (e, b) in self.every.iter_mut().zip(bytes) {
                        *e += b * n;
                    }
                }
            }
        }
        Ok(())
    }

    /// Keeps the map of input `job` in the sample.
    fn keep_sample(
        &mut self,
        jobs: &[(u32, Level)],
        job: usize,
        states: &[OpacityState],
    ) -> Result<(), SizeBakeError> {
        let (triangle, level) = jobs[job];
        let raw = RawMicromap::from_states(states, level, self.format)?;
        let index = self.sampled.intern(&raw);
        self.sampled.push(triangle, level, index);
        self.next_sample = job + self.stride;
        self.sampled_inputs.push(job);
        Ok(())
    }

    /// Takes the counts of a checkpoint (module docs of [`super::size_checkpoint`]); the
    /// sampled maps are baked again by the caller.
    fn restore(&mut self, restored: Restored) -> Result<(), SizeBakeError> {
        let Restored {
            saved,
            nodes,
            maps,
            nodes_path,
        } = restored;
        self.unique = saved.unique;
        self.every = saved.every;
        self.special = saved.special;
        self.levels = saved.levels;
        self.map_triangles = saved.map_triangles;
        self.seen = maps.iter().map(|&[level, root]| (level, root)).collect();
        self.dag = SceneDagCounter::from_node_table(self.format, nodes, maps.len() as u64)
            .map_err(|e| CheckpointError::Damaged {
                path: nodes_path,
                why: e.to_string(),
            })?;
        self.order = Some(maps);
        Ok(())
    }
}

/// The checkpoint of a running bake: its writer, and what the runs before this one took.
struct Checkpoint {
    writer: CheckpointWriter,
    identity: BakeIdentity,
    seconds_before: f64,
    peak_before: Option<u64>,
    runs: u32,
    start: Instant,
}

impl Checkpoint {
    /// The bake's seconds over its runs so far.
    fn seconds(&self) -> f64 {
        self.seconds_before + self.start.elapsed().as_secs_f64()
    }

    /// Writes the counts after the first `done` inputs, `seconds` into the bake.
    fn save(&mut self, tally: &Tally, done: usize, seconds: f64) -> Result<(), SizeBakeError> {
        let saved = Saved {
            kind: Saved::KIND.to_owned(),
            identity: self.identity.clone(),
            done,
            unique: tally.unique,
            every: tally.every,
            special: tally.special,
            levels: tally.levels.clone(),
            map_triangles: tally.map_triangles,
            next_sample: tally.next_sample,
            sampled_inputs: tally.sampled_inputs.clone(),
            seconds,
            peak_rss_bytes: self.peak_before.max(peak_rss_bytes()),
            runs: self.runs,
            nodes: 0,
            nodes_crc: 0,
            maps: 0,
            maps_crc: 0,
            state_crc: 0,
        };
        let order = tally.order.as_deref().unwrap_or_default();
        Ok(self.writer.write(saved, tally.dag.node_table(), order)?)
    }
}

/// What a checkpoint of this bake must match: the scene's name, the settings that decide the
/// states and the sample, and a CRC-32 of the inputs (each one's material, level and UV
/// bits, and how many masked triangles share it: the counts weigh by it), the materials'
/// alpha and the textures' alpha. O(inputs + texels).
fn identity(
    scene: &Scene,
    settings: &BakeSettings,
    sample: usize,
    jobs: &[(u32, Level)],
    uses: &[u64],
) -> BakeIdentity {
    let mut hasher = crc32fast::Hasher::new();
    let mut record = Vec::with_capacity(32);
    for &(t, level) in jobs {
        let tri = &scene.triangles[t as usize];
        record.clear();
        record.extend(tri.material.to_le_bytes());
        record.push(level.get() as u8);
        for p in tri.uvs {
            record.extend(p.x.to_bits().to_le_bytes());
            record.extend(p.y.to_bits().to_le_bytes());
        }
        hasher.update(&record);
    }
    for &n in uses {
        hasher.update(&n.to_le_bytes());
    }
    for m in &scene.materials {
        hasher.update(&material_alpha_record(m));
    }
    for texture in &scene.textures {
        hasher.update(&texture.width.to_le_bytes());
        hasher.update(&texture.height.to_le_bytes());
        // Each texel's bits, little-endian on the machines this runs on (the checkpoint's
        // files are little-endian too).
        hasher.update(bytemuck::cast_slice(&texture.alpha));
    }
    BakeIdentity {
        scene: scene.name.clone(),
        settings: format!(
            "level {:?}, {:?}, {:?}",
            settings.level, settings.format, settings.mode
        ),
        inputs: jobs.len(),
        sample,
        fingerprint: hasher.finalize(),
    }
}

/// What of a material the alpha test reads, in a fixed binary form (little-endian; a tag byte
/// per enum, so it does not depend on how a Rust version prints them): the alpha mode and
/// cutoff, the base colour's alpha factor, and the texture's index, wrap modes, filter and UV
/// set.
fn material_alpha_record(m: &crate::scene::Material) -> Vec<u8> {
    use crate::micromap::alpha::{Filter, Wrap};
    use crate::scene::AlphaMode;
    let mut r = Vec::with_capacity(32);
    match m.alpha_mode {
        AlphaMode::Opaque => r.push(0),
        AlphaMode::Mask { cutoff } => {
            r.push(1);
            r.extend(cutoff.to_bits().to_le_bytes());
        }
        AlphaMode::Blend => r.push(2),
    }
    r.extend(m.base_color_factor[3].to_bits().to_le_bytes());
    let wrap = |w: Wrap| match w {
        Wrap::Repeat => 0u8,
        Wrap::ClampToEdge => 1,
        Wrap::MirroredRepeat => 2,
    };
    match &m.base_color_texture {
        None => r.push(0),
        Some(b) => {
            r.push(1);
            r.extend((b.texture as u64).to_le_bytes());
            r.push(wrap(b.sampler.wrap_s));
            r.push(wrap(b.sampler.wrap_t));
            r.push(match b.sampler.filter {
                Filter::Nearest => 0,
                Filter::Bilinear => 1,
            });
            r.extend(b.tex_coord.to_le_bytes());
        }
    }
    r
}

/// How a size-only bake runs, beyond the bake's settings.
#[derive(Clone, Debug, Default)]
pub struct SizeBakeOptions {
    /// Distinct maps to keep in [`SizeBake::sample`] ([`bake_sizes_sampled`]).
    pub sample: usize,
    /// Where to keep checkpoints, and how often (module docs); `None`: none.
    pub checkpoint: Option<Checkpointing>,
}

/// Bakes every masked triangle of `scene` and counts its micromaps' bytes in every layout,
/// keeping no map (module docs). `progress(done, total)` is called after each batch, over
/// distinct inputs; `cancel` is checked between batches.
pub fn bake_sizes(
    scene: &Scene,
    settings: &BakeSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> Result<SizeBake, SizeBakeError> {
    bake_sizes_sampled(scene, settings, 0, progress, cancel)
}

/// [`bake_sizes`], keeping up to `sample` of the distinct maps (the first new map at or after
/// every `inputs / sample`-th input) in [`SizeBake::sample`]: at most `sample · 4^L / 4`
/// bytes more.
pub fn bake_sizes_sampled(
    scene: &Scene,
    settings: &BakeSettings,
    sample: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> Result<SizeBake, SizeBakeError> {
    let options = SizeBakeOptions {
        sample,
        checkpoint: None,
    };
    bake_sizes_with(scene, settings, &options, progress, cancel)
}

/// [`bake_sizes_sampled`] with the options of [`SizeBakeOptions`]: with a checkpoint folder,
/// it goes on from the checkpoint there, if any, and writes one every
/// [`Checkpointing::every`], when cancelled, and at the end (module docs). Errors beside the
/// bake's: a checkpoint that cannot be written, or one that is damaged or another bake's
/// ([`CheckpointError`]).
pub fn bake_sizes_with(
    scene: &Scene,
    settings: &BakeSettings,
    options: &SizeBakeOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> Result<SizeBake, SizeBakeError> {
    let sample = options.sample;
    let start = Instant::now();
    let prepared = PreparedScene::new(scene);
    let bakers = prepared_bakers(scene, &prepared, settings)?;
    let prepare_seconds = start.elapsed().as_secs_f64();
    let masked = scene.masked_triangles();
    let (jobs, job_of_triangle) = distinct_jobs(scene, &masked, settings, |m| {
        bakers[m as usize]
            .as_ref()
            .map(|b| b.test().texture.map(|t| (t.width, t.height)))
    });
    check_work(scene, settings, &bakers, &jobs)?;
    // How many triangles use each input: a repeat's bytes count once per use without reuse.
    let mut uses = vec![0u64; jobs.len()];
    for &job in job_of_triangle.iter().flatten() {
        uses[job] += 1;
    }

    let lossless = Layout::LOSSLESS;
    let threads = rayon::current_num_threads();
    let batch = (threads * BATCH_PER_THREAD).max(1);
    let mut tally = Tally {
        format: settings.format,
        unique: [0; 6],
        every: [0; 6],
        special: StateCounts::default(),
        levels: BTreeMap::new(),
        map_triangles: 0,
        seen: FxHashSet::default(),
        order: options.checkpoint.as_ref().map(|_| Vec::new()),
        dag: SceneDagCounter::new(settings.format),
        sampled: MicromapsBuilder::new(),
        sample,
        stride: jobs.len().div_ceil(sample.max(1)).max(1),
        next_sample: 0,
        sampled_inputs: Vec::new(),
    };
    let bake_states = |(t, level): (u32, Level)| -> Vec<OpacityState> {
        let tri = &scene.triangles[t as usize];
        let uvs = tri.uvs.map(|p| [p.x, p.y]);
        match bakers[tri.material as usize].as_ref() {
            Some(baker) => baker.bake(uvs, level, settings.format, settings.mode),
            None => vec![OpacityState::Transparent; level.micro_triangle_count() as usize],
        }
    };

    // A checkpoint to go on from, and to write.
    let mut checkpoint = None;
    let mut resumed_from = None;
    let mut finished_before = None;
    if let Some(checkpointing) = &options.checkpoint {
        let identity = identity(scene, settings, sample, &jobs, &uses);
        let (writer, restored) = CheckpointWriter::open(checkpointing, &identity)?;
        let mut before = (0.0, None, 0);
        if let Some(restored) = restored {
            let saved = &restored.saved;
            before = (saved.seconds, saved.peak_rss_bytes, saved.runs);
            resumed_from = Some(saved.done);
            if saved.done == jobs.len() {
                finished_before = Some((saved.seconds, saved.runs));
            }
            let (sampled_inputs, next_sample) = (saved.sampled_inputs.clone(), saved.next_sample);
            tally.restore(restored)?;
            // The sample's maps are not in the checkpoint: baked again (at most `sample`).
            let states: Vec<Vec<OpacityState>> = sampled_inputs
                .par_iter()
                .with_max_len(TRIANGLES_PER_TASK)
                .map(|&job| bake_states(jobs[job]))
                .collect();
            for (&job, states) in sampled_inputs.iter().zip(&states) {
                tally.keep_sample(&jobs, job, states)?;
            }
            tally.next_sample = next_sample;
        }
        checkpoint = Some(Checkpoint {
            writer,
            identity,
            seconds_before: before.0,
            peak_before: before.1,
            runs: before.2 + 1,
            start,
        });
    }
    let first_input = resumed_from.unwrap_or(0);

    let bake_batch = |chunk: &[(u32, Level)]| -> Result<Vec<Baked>, SuccinctError> {
        chunk
            .par_iter()
            .with_max_len(TRIANGLES_PER_TASK)
            .map(|&(t, level)| -> Result<Baked, SuccinctError> {
                let states = bake_states((t, level));
                if let Some(&first) = states.first()
                    && states.iter().all(|&s| s == first)
                {
                    return Ok(Baked::Special(first));
                }
                let mut bytes = [0u64; 6];
                bytes[0] = RawMicromap::byte_len(level, settings.format) as u64;
                // One tree for every layout and the scene dag.
                let pyramid = Pyramid::from_states(&states, level, settings.format)?;
                for (k, layout) in lossless.iter().enumerate() {
                    let encoded = layout.build_from(&pyramid, &states, level, settings.format)?;
                    bytes[k + 1] = encoded.bits().div_ceil(8);
                }
                let nodes = SceneDagCounter::local_nodes_of(settings.format, &pyramid, level);
                Ok(Baked::Map {
                    level,
                    bytes,
                    nodes,
                    states: (sample > 0).then_some(states),
                })
            })
            .collect()
    };
    // Batch `b + 1` is baked while batch `b` is counted (rayon::join: the counting thread
    // joins the bake when it is done), so the one-thread part costs no wall time while it is
    // shorter than a batch's bake. Batches are counted in order: the result is the same as
    // counting each as it comes.
    // With a checkpoint, one is written after counting a batch once it is due (on this
    // thread, while the next batch bakes), when cancelled and at the end.
    let mut pending: Option<(usize, Vec<Baked>)> = None;
    for (b, chunk) in jobs[first_input..].chunks(batch).enumerate() {
        let first = first_input + b * batch;
        if cancel.load(Ordering::Relaxed) {
            if let Some((previous, baked)) = pending.take() {
                tally.count(previous, baked, &uses, &jobs)?;
            }
            if let Some(checkpoint) = &mut checkpoint {
                checkpoint.save(&tally, first, checkpoint.seconds())?;
            }
            return Err(SizeBakeError::Cancelled {
                done: first,
                total: jobs.len(),
            });
        }
        let previous = pending.take();
        let (baked, counted) = rayon::join(
            || bake_batch(chunk),
            || {
                previous.map(|(previous, baked)| -> Result<(), SizeBakeError> {
                    let done = previous + baked.len();
                    tally.count(previous, baked, &uses, &jobs)?;
                    match &mut checkpoint {
                        Some(checkpoint) if checkpoint.writer.due() => {
                            checkpoint.save(&tally, done, checkpoint.seconds())
                        }
                        _ => Ok(()),
                    }
                })
            },
        );
        if let Some(counted) = counted {
            counted?;
            progress(first, jobs.len());
        }
        pending = Some((first, baked?));
    }
    if let Some((first, baked)) = pending {
        tally.count(first, baked, &uses, &jobs)?;
    }
    progress(jobs.len(), jobs.len());
    let (mut seconds, mut peak, mut runs) = (start.elapsed().as_secs_f64(), peak_rss_bytes(), 1);
    if let Some(checkpoint) = &mut checkpoint {
        if let Some((before, before_runs)) = finished_before {
            // A finished checkpoint given again: its own runs' time, no new run.
            (seconds, runs) = (before, before_runs);
        } else {
            (seconds, runs) = (checkpoint.seconds(), checkpoint.runs);
            checkpoint.save(&tally, jobs.len(), seconds)?;
        }
        peak = peak.max(checkpoint.peak_before);
    }
    let Tally {
        unique,
        every,
        special,
        levels,
        map_triangles,
        seen,
        dag,
        sampled,
        ..
    } = tally;

    let mut layouts: Vec<SceneSize> = std::iter::once("raw".to_owned())
        .chain(lossless.iter().map(|l| l.to_string()))
        .enumerate()
        .map(|(k, layout)| SceneSize {
            layout,
            bytes: unique[k],
            bytes_without_reuse: every[k],
        })
        .collect();
    layouts.push(SceneSize {
        layout: SceneDag::NAME.to_owned(),
        bytes: dag.bits(dag.maps()).div_ceil(8),
        bytes_without_reuse: dag.bits(map_triangles as u64).div_ceil(8),
    });
    Ok(SizeBake {
        scene: scene.name.clone(),
        settings: *settings,
        masked_triangles: masked.len(),
        distinct_inputs: jobs.len(),
        special_triangles: special,
        map_triangles,
        unique_micromaps: seen.len(),
        levels,
        micro_triangles: jobs
            .iter()
            .map(|(_, l)| l.micro_triangle_count() as u64)
            .sum(),
        layouts,
        dag_scene_nodes: dag.nodes(),
        seconds,
        prepare_seconds,
        threads,
        peak_rss_bytes: peak,
        runs,
        resumed_from,
        sample: sampled.finish(),
    })
}

/// Resets the process's peak resident set size to its current one (Linux ≥ 4.0: writing `5`
/// to `/proc/self/clear_refs`), so that [`peak_rss_bytes`] measures from here; does nothing
/// where that cannot be done.
pub fn reset_peak_rss() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// The process's peak resident set size so far, bytes: `VmHWM` of `/proc/self/status`
/// (Linux); `None` where that cannot be read.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line
        .trim_start_matches("VmHWM:")
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kib * 1024)
}
