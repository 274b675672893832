//! Checkpoints of a size-only bake ([`super::size_bake`]): what `stats --sizes-only
//! --checkpoint DIR` and `eval --scale --layouts --checkpoint DIR` keep on disk, so that a bake
//! of hours that is killed, cancelled or loses its machine goes on from its last checkpoint
//! instead of from the start. Resumed, it counts exactly what one uninterrupted run counts
//! (tested), whatever the thread counts of its runs.
//!
//! ## What DIR holds
//!
//! | file | what | written |
//! |---|---|---|
//! | `nodes.bin` | the scene dag's node table ([`SceneDagCounter::node_table`]): 16 bytes a node, four little-endian `u32` references, in id order | appended: each checkpoint writes the nodes interned since the last |
//! | `maps.bin` | the distinct maps' identities (level, dag root) in the order first seen: 8 bytes each, two little-endian `u32` | appended, likewise |
//! | `state.json` | everything else ([`Saved`]): the inputs counted, the byte totals, the counts of records in the two files and each file's CRC-32 over them, and a CRC-32 of itself | replaced atomically, last |
//!
//! `state.json` is the checkpoint: a file holding more records than it counts (a checkpoint
//! killed before its `state.json` was replaced) is cut back to them when the bake resumes,
//! and one holding fewer, or whose CRC differs, is refused with the file named. A checkpoint
//! made for another scene or other settings (its inputs' fingerprint differs) is refused
//! too. A finished bake's checkpoint stays: giving its folder again returns the counts
//! without baking the inputs again (the scene is still prepared and fingerprinted, and the
//! sampled maps are baked again; remove the folder to bake afresh).
//!
//! ## Cost
//!
//! A checkpoint writes 16 bytes per node interned since the previous one and 8 per new map,
//! then `state.json` (a few hundred bytes plus the sampled inputs' numbers), with `fsync`:
//! over a whole bake, the dag-scene table once (about 5 × the dag-scene layout's bytes). It
//! runs on the counting thread while the next batch bakes. Resuming reads both files back
//! (CRC checked) and makes the node table's hash table again: O(nodes), tens of seconds at
//! 10⁸ nodes.

use std::collections::BTreeMap;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::stats::StateCounts;

/// Where a size-only bake keeps its checkpoint, and how often it writes one.
#[derive(Clone, Debug)]
pub struct Checkpointing {
    /// The checkpoint's folder (made if missing).
    pub dir: PathBuf,
    /// The least time between two checkpoints (one is always written at the end, and when
    /// the bake is cancelled); zero: after every batch.
    pub every: Duration,
}

impl Checkpointing {
    /// A checkpoint in `dir` every five minutes.
    pub fn every_five_minutes(dir: impl Into<PathBuf>) -> Checkpointing {
        Checkpointing {
            dir: dir.into(),
            every: Duration::from_secs(300),
        }
    }
}

/// Why a checkpoint could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// The file system refused.
    #[error("checkpoint file {path}: {step}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done.
        step: &'static str,
        /// Why it failed.
        cause: io::Error,
    },
    /// `state.json` could not be replaced (the atomic write's error: the previous one is left
    /// as it was).
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    /// A checkpoint whose files do not agree with its `state.json`, or a `state.json` that is
    /// not one.
    #[error("checkpoint {path} is damaged: {why} (remove the folder to bake afresh)")]
    Damaged {
        /// The file at fault.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// A checkpoint of another bake.
    #[error(
        "checkpoint {dir} was made for {theirs}, not for this bake ({ours}): give another \
         folder, or remove it to bake afresh"
    )]
    Mismatch {
        /// The folder.
        dir: PathBuf,
        /// The bake it was made for.
        theirs: String,
        /// This bake.
        ours: String,
    },
}

/// What a bake is, as far as a checkpoint must match it: its scene's name, its settings and
/// a CRC-32 of its distinct inputs (every input's material, level and UV bits, every
/// material's alpha and every texture's alpha).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct BakeIdentity {
    /// Scene name.
    pub scene: String,
    /// The settings that decide the states (level choice, format, mode), in words.
    pub settings: String,
    /// Distinct inputs.
    pub inputs: usize,
    /// Distinct maps the bake keeps as its sample (`SizeBakeOptions::sample`).
    pub sample: usize,
    /// The fingerprint of the inputs.
    pub fingerprint: u32,
}

impl BakeIdentity {
    fn describe(&self) -> String {
        format!(
            "scene '{}', {}, {} distinct inputs, {} sampled maps, fingerprint {:08x}",
            self.scene, self.settings, self.inputs, self.sample, self.fingerprint
        )
    }
}

/// The counts of a size-only bake after its first `done` inputs: `state.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Saved {
    /// Always [`Saved::KIND`].
    pub kind: String,
    /// The bake it belongs to.
    pub identity: BakeIdentity,
    /// Distinct inputs counted, in input order.
    pub done: usize,
    /// Bytes per layout (raw, then the lossless layouts) over the distinct maps.
    pub unique: [u64; 6],
    /// The same over every triangle that holds a map.
    pub every: [u64; 6],
    /// Special-index triangles by state.
    pub special: StateCounts,
    /// Map triangles per level.
    pub levels: BTreeMap<u32, usize>,
    /// Masked triangles that hold a map.
    pub map_triangles: usize,
    /// The next input at or after which a new map is sampled.
    pub next_sample: usize,
    /// The inputs whose maps were sampled, in order (baked again on resuming).
    pub sampled_inputs: Vec<usize>,
    /// Bake seconds over every run so far.
    pub seconds: f64,
    /// The highest peak resident memory of the runs so far, bytes.
    pub peak_rss_bytes: Option<u64>,
    /// Runs so far (1 after the first).
    pub runs: u32,
    /// Records of `nodes.bin` this checkpoint counts, and their CRC-32.
    pub nodes: u64,
    /// CRC-32 of `nodes.bin`'s first `nodes` records.
    pub nodes_crc: u32,
    /// Records of `maps.bin`, likewise.
    pub maps: u64,
    /// CRC-32 of `maps.bin`'s first `maps` records.
    pub maps_crc: u32,
    /// CRC-32 of this file's JSON with this field 0: a `state.json` changed after it was
    /// written (a digit flipped, `done` lowered, which would count inputs twice) is refused.
    #[serde(default)]
    pub state_crc: u32,
}

impl Saved {
    /// What `state.json`'s `kind` says (2: with `state_crc`).
    pub const KIND: &'static str = "ommscope size-bake checkpoint 2";

    /// The CRC-32 `state_crc` holds: over the compact JSON of `self` with `state_crc` 0.
    pub fn computed_crc(&self) -> u32 {
        let mut zeroed = self.clone();
        zeroed.state_crc = 0;
        crc32fast::hash(&serde_json::to_vec(&zeroed).unwrap_or_default())
    }
}

/// A checkpoint read back: its counts, the node table and the maps' identities.
pub struct Restored {
    /// `state.json`.
    pub saved: Saved,
    /// `nodes.bin`'s records.
    pub nodes: Vec<[u32; 4]>,
    /// `maps.bin`'s records: `[level, root]`.
    pub maps: Vec<[u32; 2]>,
    /// Where `nodes` came from, to name it when the table itself is refused.
    pub nodes_path: PathBuf,
}

/// Writes a bake's checkpoints, each appending to the files what the previous did not hold.
pub struct CheckpointWriter {
    dir: PathBuf,
    every: Duration,
    last: Instant,
    nodes: Appended,
    maps: Appended,
}

/// One append-only file: the records written and their CRC-32.
struct Appended {
    path: PathBuf,
    records: u64,
    crc: u32,
    record_bytes: u64,
}

const STATE: &str = "state.json";
const NODES: &str = "nodes.bin";
const MAPS: &str = "maps.bin";

fn io_error(path: &Path, step: &'static str) -> impl FnOnce(io::Error) -> CheckpointError {
    let path = path.to_owned();
    move |cause| CheckpointError::Io { path, step, cause }
}

impl CheckpointWriter {
    /// Opens the checkpoint of `checkpointing` for the bake `identity`: `None` beside a
    /// writer when there is none yet (the folder is made), else what it holds, checked
    /// (module docs).
    pub fn open(
        checkpointing: &Checkpointing,
        identity: &BakeIdentity,
    ) -> Result<(CheckpointWriter, Option<Restored>), CheckpointError> {
        let dir = &checkpointing.dir;
        fs::create_dir_all(dir).map_err(io_error(dir, "making the folder"))?;
        let file = |name: &str, record_bytes: u64| Appended {
            path: dir.join(name),
            records: 0,
            crc: 0,
            record_bytes,
        };
        let mut writer = CheckpointWriter {
            dir: dir.clone(),
            every: checkpointing.every,
            last: Instant::now(),
            nodes: file(NODES, 16),
            maps: file(MAPS, 8),
        };
        let state = dir.join(STATE);
        let text = match fs::read_to_string(&state) {
            Ok(text) => text,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok((writer, None)),
            Err(e) => return Err(io_error(&state, "reading")(e)),
        };
        let damaged = |why: String| CheckpointError::Damaged {
            path: state.clone(),
            why,
        };
        let saved: Saved = serde_json::from_str(&text)
            .map_err(|e| damaged(format!("it is not a size-bake checkpoint's state ({e})")))?;
        if saved.kind != Saved::KIND {
            return Err(damaged(format!(
                "its kind is '{}', not '{}'",
                saved.kind,
                Saved::KIND
            )));
        }
        if saved.computed_crc() != saved.state_crc {
            return Err(damaged(format!(
                "its CRC-32 is {:08x}, not the {:08x} it was written with: it was changed",
                saved.computed_crc(),
                saved.state_crc
            )));
        }
        if saved.identity != *identity {
            return Err(CheckpointError::Mismatch {
                dir: dir.clone(),
                theirs: saved.identity.describe(),
                ours: identity.describe(),
            });
        }
        if saved.done > identity.inputs {
            return Err(damaged(format!(
                "it counts {} inputs done of {}",
                saved.done, identity.inputs
            )));
        }
        if let Some(&input) = saved.sampled_inputs.iter().find(|&&i| i >= saved.done) {
            return Err(damaged(format!(
                "it lists input {input} as sampled, past the {} inputs done",
                saved.done
            )));
        }
        // At most the bake's sample, each input once, in order: resuming bakes them again.
        if saved.sampled_inputs.len() > identity.sample
            || saved.sampled_inputs.windows(2).any(|w| w[0] >= w[1])
        {
            return Err(damaged(format!(
                "its {} sampled inputs are not at most {} inputs in increasing order",
                saved.sampled_inputs.len(),
                identity.sample
            )));
        }
        let nodes: Vec<[u32; 4]> = writer.nodes.read(saved.nodes, saved.nodes_crc)?;
        let maps: Vec<[u32; 2]> = writer.maps.read(saved.maps, saved.maps_crc)?;
        // Each map a level 0..=12 and a root among the leaf states and the nodes read.
        let (states, n) = (4u64, nodes.len() as u64);
        if let Some((k, &[level, root])) = maps
            .iter()
            .enumerate()
            .find(|(_, [level, root])| *level > 12 || *root as u64 >= states + n)
        {
            return Err(CheckpointError::Damaged {
                path: writer.maps.path.clone(),
                why: format!(
                    "map {k} is at level {level} with root {root}, past level 12 or the {n} \
                     nodes of {NODES}"
                ),
            });
        }
        let nodes_path = writer.nodes.path.clone();
        Ok((
            writer,
            Some(Restored {
                saved,
                nodes,
                maps,
                nodes_path,
            }),
        ))
    }

    /// Whether the next checkpoint is due.
    pub fn due(&self) -> bool {
        self.last.elapsed() >= self.every
    }

    /// Writes a checkpoint: `saved`'s counts (its file fields are filled here), the nodes of
    /// `nodes` and the maps of `maps` past those already written. On an error the previous
    /// checkpoint stands (its `state.json` is replaced last), and the next call writes again
    /// from where it did.
    pub fn write(
        &mut self,
        mut saved: Saved,
        nodes: &[[u32; 4]],
        maps: &[[u32; 2]],
    ) -> Result<(), CheckpointError> {
        let (nodes_records, nodes_crc) = self.nodes.append(nodes)?;
        let (maps_records, maps_crc) = self.maps.append(maps)?;
        saved.kind = Saved::KIND.to_owned();
        saved.nodes = nodes_records;
        saved.nodes_crc = nodes_crc;
        saved.maps = maps_records;
        saved.maps_crc = maps_crc;
        saved.state_crc = saved.computed_crc();
        let json = serde_json::to_vec_pretty(&saved).map_err(|e| CheckpointError::Io {
            path: self.dir.join(STATE),
            step: "encoding",
            cause: io::Error::other(e),
        })?;
        let state = self.dir.join(STATE);
        crate::output::write_bytes_atomic(&state, &json)?;
        self.nodes.records = nodes_records;
        self.nodes.crc = nodes_crc;
        self.maps.records = maps_records;
        self.maps.crc = maps_crc;
        self.last = Instant::now();
        Ok(())
    }
}

impl Appended {
    /// Reads the first `records` records, checking that there are that many and that their
    /// CRC is `crc`; leaves the file's own state at them.
    fn read<const N: usize>(
        &mut self,
        records: u64,
        crc: u32,
    ) -> Result<Vec<[u32; N]>, CheckpointError> {
        debug_assert_eq!(self.record_bytes, 4 * N as u64);
        let path = self.path.clone();
        let file = match File::open(&path) {
            Ok(file) => file,
            Err(e) if e.kind() == io::ErrorKind::NotFound && records == 0 => return Ok(Vec::new()),
            Err(e) => return Err(io_error(&path, "opening")(e)),
        };
        let len = file
            .metadata()
            .map_err(io_error(&path, "reading its size"))?
            .len();
        let damaged = |why: String| CheckpointError::Damaged {
            path: path.clone(),
            why,
        };
        if len / self.record_bytes < records {
            return Err(damaged(format!(
                "it holds {} records of {} bytes, state.json counts {records}: it was cut short",
                len / self.record_bytes,
                self.record_bytes
            )));
        }
        let mut out: Vec<[u32; N]> = vec![[0; N]; records as usize];
        let mut hasher = crc32fast::Hasher::new();
        let mut reader = BufReader::with_capacity(1 << 20, file);
        for chunk in out.chunks_mut(1 << 16) {
            let bytes: &mut [u8] = bytemuck::cast_slice_mut(chunk);
            reader
                .read_exact(bytes)
                .map_err(io_error(&path, "reading"))?;
            hasher.update(bytes);
            for word in chunk.as_flattened_mut() {
                *word = u32::from_le(*word);
            }
        }
        let found = hasher.finalize();
        if found != crc {
            return Err(damaged(format!(
                "its first {records} records have CRC-32 {found:08x}, state.json says {crc:08x}: \
                 it was changed after the checkpoint"
            )));
        }
        self.records = records;
        self.crc = crc;
        Ok(out)
    }

    /// Cuts the file back to the records written (dropping what a killed checkpoint
    /// appended), appends the records of `table` past them and syncs; the new record count
    /// and CRC. `table` is the whole table, whose first records are on file.
    fn append<const N: usize>(&self, table: &[[u32; N]]) -> Result<(u64, u32), CheckpointError> {
        debug_assert_eq!(self.record_bytes, 4 * N as u64);
        let records = self.records;
        // The table holds at least what is on file (it was read back from it, or grew since):
        // anything else is a bug that would make state.json count records not written.
        let new = table
            .get(records as usize..)
            .ok_or_else(|| CheckpointError::Damaged {
                path: self.path.clone(),
                why: format!(
                    "the table to append has {} records, fewer than the {records} on file",
                    table.len()
                ),
            })?;
        let path = &self.path;
        let mut file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(path)
            .map_err(io_error(path, "opening"))?;
        file.set_len(records * self.record_bytes)
            .map_err(io_error(path, "cutting back to the checkpoint"))?;
        file.seek(SeekFrom::End(0))
            .map_err(io_error(path, "seeking"))?;
        let mut hasher =
            crc32fast::Hasher::new_with_initial_len(self.crc, records * self.record_bytes);
        let mut out = BufWriter::with_capacity(1 << 20, &mut file);
        let mut buffer: Vec<u32> = Vec::with_capacity(N << 16);
        for chunk in new.chunks(1 << 16) {
            buffer.clear();
            buffer.extend(chunk.as_flattened().iter().map(|w| w.to_le()));
            let bytes: &[u8] = bytemuck::cast_slice(&buffer);
            hasher.update(bytes);
            out.write_all(bytes).map_err(io_error(path, "appending"))?;
        }
        out.flush().map_err(io_error(path, "appending"))?;
        drop(out);
        file.sync_data().map_err(io_error(path, "syncing"))?;
        Ok((records + new.len() as u64, hasher.finalize()))
    }
}
