//! The fuzz tests' shared parts: a seeded RNG, the mutators (bytes, JSON trees, GLB chunks),
//! the per-case runner (time limit, allocation cap, no panic) and the regression files.
//!
//! ## How a format is fuzzed
//!
//! [`fuzz`] first replays every file in `tests/fuzz_regressions/<format>/` (inputs that once
//! failed), then checks that each seed (a valid input) is accepted, then runs `cases` mutated
//! inputs: case `i` starts from seed `i % seeds`, and applies 1 to 4 mutations drawn from a
//! [`Rng`] seeded by the format's name and `i`, so every case can be rebuilt alone and a run is
//! the same on every machine. The case count is the format's default, or
//! `OMMSCOPE_FUZZ_CASES` when set (e.g. `OMMSCOPE_FUZZ_CASES=100000` to fuzz for longer
//! locally; `0` replays the regressions and seeds only). `OMMSCOPE_FUZZ_SAVE=case17` saves
//! case 17's input to the regression folder (to study a slow or odd case).
//!
//! ## What a case must do
//!
//! A case ends in an answer or an error; it fails when it
//!
//! - panics (caught with `catch_unwind`),
//! - takes more than [`CASE_LIMIT`] (measured per case; a case still running after
//!   [`CASE_WATCHDOG`] stops the whole test at once),
//! - breaks a property the format's check states (a round trip, an answer that disagrees with
//!   the library), returned as `Err`,
//! - or asks for more than [`ALLOCATION_CAP`] of live memory: [`CappedAlloc`], the test
//!   binary's global allocator, returns null for a request past the cap inside a case, so a
//!   `try_reserve` path gets an error (fine) and an infallible allocation aborts the test
//!   binary with `memory allocation of N bytes failed` (a found bug, loudly). Before the abort
//!   the allocator writes a line naming the in-flight input file
//!   (`$CARGO_TARGET_TMPDIR/fuzz-inflight-<format>.bin`, written before every case).
//!
//! Every failing input is saved as `tests/fuzz_regressions/<format>/<case>-<hash>.bin`, and the
//! test fails listing them; committed, they are replayed first by every later run.
//!
//! Cases run one at a time on one worker thread per format (8 MiB stack, like a main thread);
//! the allocation cap applies to that thread only, so other tests in the binary are
//! unaffected (their cost: one thread-local read per allocation). Allocations on other
//! threads (the bake's rayon workers, a child process) are not counted; a run of the binary
//! gets a 3 GiB address-space cap instead ([`run_binary`]).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::Value;

/// The most a case may take.
pub const CASE_LIMIT: Duration = Duration::from_secs(2);
/// A case still running after this stops the test (a hang).
pub const CASE_WATCHDOG: Duration = Duration::from_secs(30);
/// The most live memory a case may hold: 1 GiB.
pub const ALLOCATION_CAP: usize = 1 << 30;

// ---------------------------------------------------------------------------------------------
// The allocator.

thread_local! {
    /// Whether this thread is inside a fuzz case.
    static CAPPED: Cell<bool> = const { Cell::new(false) };
    /// Bytes allocated minus bytes freed on this thread since the case began.
    static LIVE: Cell<isize> = const { Cell::new(0) };
    /// The largest request refused in this case (0: none).
    static REFUSED: Cell<usize> = const { Cell::new(0) };
    /// The format being fuzzed, for the refusal message.
    static FORMAT: Cell<&'static str> = const { Cell::new("") };
    /// No refusal message (the harness's own test).
    static QUIET: Cell<bool> = const { Cell::new(false) };
}

/// The integration tests' global allocator: [`System`], plus a live-byte cap inside fuzz cases
/// (module docs). Outside a case, one thread-local read per call.
pub struct CappedAlloc;

impl CappedAlloc {
    /// Whether a request of `size` more bytes may go ahead; counts it if so.
    #[inline]
    fn admit(size: usize) -> bool {
        if !CAPPED.try_with(Cell::get).unwrap_or(false) {
            return true;
        }
        let live = LIVE.get();
        if live.saturating_add(size as isize) > ALLOCATION_CAP as isize {
            refuse(size);
            return false;
        }
        LIVE.set(live + size as isize);
        true
    }

    #[inline]
    fn release(size: usize) {
        if CAPPED.try_with(Cell::get).unwrap_or(false) {
            LIVE.set(LIVE.get() - size as isize);
        }
    }
}

/// Records a refusal and says so on stderr without allocating.
#[cold]
fn refuse(size: usize) {
    REFUSED.set(REFUSED.get().max(size));
    if QUIET.get() {
        return;
    }
    let mut digits = [0u8; 20];
    let mut n = size;
    let mut at = digits.len();
    loop {
        at -= 1;
        digits[at] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    let parts: [&[u8]; 5] = [
        b"fuzz: refused an allocation of ",
        &digits[at..],
        b" bytes past the case's cap; if the test binary aborts now, the input is in \
          $CARGO_TARGET_TMPDIR/fuzz-inflight-",
        FORMAT.get().as_bytes(),
        b".bin\n",
    ];
    for part in parts {
        // SAFETY: writing a valid buffer to stderr.
        unsafe {
            libc::write(2, part.as_ptr().cast(), part.len());
        }
    }
}

// SAFETY: every call is forwarded to `System` unchanged, or refused with null (allowed).
unsafe impl GlobalAlloc for CappedAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !Self::admit(layout.size()) {
            return std::ptr::null_mut();
        }
        // SAFETY: forwarded.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if !Self::admit(layout.size()) {
            return std::ptr::null_mut();
        }
        // SAFETY: forwarded.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        Self::release(layout.size());
        // SAFETY: forwarded.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let old = layout.size();
        if new_size > old && !Self::admit(new_size - old) {
            return std::ptr::null_mut();
        }
        // SAFETY: forwarded.
        let out = unsafe { System.realloc(ptr, layout, new_size) };
        if out.is_null() {
            if new_size > old {
                Self::release(new_size - old);
            }
        } else if new_size < old {
            Self::release(old - new_size);
        }
        out
    }
}

// ---------------------------------------------------------------------------------------------
// The RNG.

/// SplitMix64: tiny, seeded, the same sequence everywhere (independent of any crate's version).
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 > 1.0 - p
    }

    /// One element of `xs`.
    pub fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

/// 64-bit FNV-1a, for seeds and file names.
pub fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

// ---------------------------------------------------------------------------------------------
// Mutators.

/// Integers that break size arithmetic.
pub const INTERESTING_U32: [u32; 14] = [
    0,
    1,
    2,
    3,
    4,
    7,
    255,
    0x7fff,
    0xffff,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_fffe,
    0xffff_ffff,
    0x0100_0000,
];

/// One byte-level mutation of `data`: bit flips, interesting bytes and words, insertions,
/// deletions, duplicated ranges, truncation.
pub fn mutate_bytes(rng: &mut Rng, data: &mut Vec<u8>) {
    if data.is_empty() {
        data.extend((0..1 + rng.below(16)).map(|_| rng.next_u64() as u8));
        return;
    }
    let at = rng.below(data.len());
    match rng.below(9) {
        0 => data[at] ^= 1 << rng.below(8),
        1 => data[at] = *rng.pick(&[0, 1, 0x7f, 0x80, 0xff, b'{', b'"', b'0']),
        2 => {
            let word = rng.pick(&INTERESTING_U32).to_le_bytes();
            let end = (at + 4).min(data.len());
            data[at..end].copy_from_slice(&word[..end - at]);
        }
        3 => {
            let n = 1 + rng.below(16);
            let bytes: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
            data.splice(at..at, bytes);
        }
        4 => {
            let n = 1 + rng.below(64.min(data.len() - at));
            data.drain(at..at + n);
        }
        5 => {
            let n = 1 + rng.below(256.min(data.len() - at));
            let piece = data[at..at + n].to_vec();
            let to = rng.below(data.len() + 1);
            data.splice(to..to, piece);
        }
        6 => data.truncate(at),
        7 => {
            for _ in 0..1 + rng.below(8) {
                let i = rng.below(data.len());
                data[i] = rng.next_u64() as u8;
            }
        }
        _ => {
            let a = rng.below(data.len());
            data.swap(at, a);
        }
    }
}

/// Numbers that break glTF readers: zeros, negatives, 2^31, 2^32 + 1, huge and fractional.
pub fn extreme_number(rng: &mut Rng) -> Value {
    match rng.below(16) {
        0 => Value::from(0),
        1 => Value::from(-1),
        2 => Value::from(1u64 << 31),
        3 => Value::from((1u64 << 31) - 1),
        4 => Value::from(1u64 << 32),
        5 => Value::from((1u64 << 32) + 1),
        6 => Value::from(u64::MAX),
        7 => Value::from(i64::MIN),
        8 => Value::from(1e30),
        9 => Value::from(-1e30),
        10 => Value::from(1e308),
        11 => Value::from(0.5),
        12 => Value::from(-0.0),
        13 => Value::from(1u64 << 53),
        14 => Value::from(rng.below(40)),
        _ => Value::from(1e-40),
    }
}

/// Keys whose values are indices into a glTF array.
const INDEX_KEYS: [&str; 16] = [
    "buffer",
    "bufferView",
    "accessor",
    "index",
    "source",
    "sampler",
    "mesh",
    "material",
    "scene",
    "indices",
    "POSITION",
    "TEXCOORD_0",
    "TEXCOORD_1",
    "texCoord",
    "camera",
    "light",
];

/// A path to one node of a JSON tree: keys and array positions.
#[derive(Clone, Debug)]
enum Step {
    Key(String),
    Index(usize),
}

fn paths(value: &Value, prefix: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    out.push(prefix.clone());
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                prefix.push(Step::Key(k.clone()));
                paths(v, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                prefix.push(Step::Index(i));
                paths(v, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

/// The node at `path`, if the tree still has it (earlier edits may have moved it).
fn at_path<'a>(value: &'a mut Value, path: &[Step]) -> Option<&'a mut Value> {
    let mut v = value;
    for step in path {
        v = match step {
            Step::Key(k) => v.get_mut(k.as_str())?,
            Step::Index(i) => v.get_mut(*i)?,
        };
    }
    Some(v)
}

/// A value of a random type.
fn random_value(rng: &mut Rng) -> Value {
    match rng.below(8) {
        0 => Value::Null,
        1 => Value::Bool(rng.chance(0.5)),
        2 => extreme_number(rng),
        3 => Value::from(*rng.pick(&[
            "",
            "NaN",
            "Infinity",
            "-1",
            "VEC3",
            "SCALAR",
            "MASK",
            "BLEND",
            "image/png",
        ])),
        4 => Value::Array(vec![]),
        5 => Value::Object(Default::default()),
        6 => Value::Array((0..1 + rng.below(5)).map(|_| extreme_number(rng)).collect()),
        _ => Value::from(rng.below(8)),
    }
}

/// One structure-aware mutation of a glTF JSON tree: delete, duplicate or swap keys and array
/// items, extreme numbers, changed types, out-of-range indices, huge counts and byte ranges,
/// deep nesting.
pub fn mutate_json(rng: &mut Rng, root: &mut Value) {
    let mut all = Vec::new();
    paths(root, &mut Vec::new(), &mut all);
    let path = rng.pick(&all).clone();
    let other = rng.pick(&all).clone();
    let key = match path.last() {
        Some(Step::Key(k)) => Some(k.clone()),
        _ => None,
    };
    let Some(node) = at_path(root, &path).map(|v| v.clone()) else {
        return;
    };
    // Weights: the loader-deep edits (indices, numbers, counts) twice as often as the rest.
    match rng.below(14) {
        // Delete this node from its parent.
        0 if !path.is_empty() => {
            match (at_path(root, &path[..path.len() - 1]), path.last().unwrap()) {
                (Some(Value::Object(map)), Step::Key(k)) => {
                    map.remove(k);
                }
                (Some(Value::Array(items)), Step::Index(i)) if *i < items.len() => {
                    items.remove(*i);
                }
                _ => {}
            }
        }
        // Duplicate: push copies into an array, or copy it over another node.
        1 => match at_path(root, &other) {
            Some(Value::Array(items)) => {
                for _ in 0..1 + rng.below(3) {
                    items.push(node.clone());
                }
            }
            Some(target) => *target = node,
            None => {}
        },
        // Swap two nodes' values (when neither holds the other).
        2 => {
            let nested = |a: &[Step], b: &[Step]| {
                a.len() <= b.len()
                    && a.iter().zip(b).all(|(x, y)| match (x, y) {
                        (Step::Key(x), Step::Key(y)) => x == y,
                        (Step::Index(x), Step::Index(y)) => x == y,
                        _ => false,
                    })
            };
            if !nested(&path, &other) && !nested(&other, &path) {
                let b = at_path(root, &other).map(|v| v.clone());
                if let Some(b) = b {
                    *at_path(root, &path).unwrap() = b;
                    *at_path(root, &other).unwrap() = node;
                }
            }
        }
        // Index keys get a neighbour or a far index.
        3..=5 if key.as_deref().is_some_and(|k| INDEX_KEYS.contains(&k)) => {
            let v = at_path(root, &path).unwrap();
            *v = match rng.below(3) {
                0 => Value::from(rng.below(12)),
                1 => Value::from(v.as_u64().unwrap_or(0).saturating_add(1)),
                _ => extreme_number(rng),
            };
        }
        // Numbers become extremes.
        3..=7 => {
            let v = at_path(root, &path).unwrap();
            if v.is_number() || rng.chance(0.3) {
                *v = extreme_number(rng);
            } else if let Value::Array(items) = v
                && !items.is_empty()
            {
                let i = rng.below(items.len());
                items[i] = extreme_number(rng);
            }
        }
        // Counts and byte ranges become huge or off by one.
        8..=10 => {
            let targets: Vec<&Vec<Step>> = all
                .iter()
                .filter(|p| {
                    matches!(p.last(), Some(Step::Key(k)) if matches!(k.as_str(),
                        "count" | "byteLength" | "byteOffset" | "byteStride"
                        | "componentType" | "mode" | "type" | "min" | "max"))
                })
                .collect();
            if !targets.is_empty() {
                let p = (*rng.pick(&targets)).clone();
                let bump = rng.below(4);
                let extreme = extreme_number(rng);
                if let Some(v) = at_path(root, &p) {
                    *v = match (v.as_u64(), bump) {
                        (Some(n), 0) => Value::from(n.saturating_add(1)),
                        (Some(n), 1) => Value::from(n.saturating_sub(1)),
                        _ => extreme,
                    };
                }
            }
        }
        // A different type.
        11 => *at_path(root, &path).unwrap() = random_value(rng),
        // Deep nesting.
        12 => {
            let mut inner = node;
            for _ in 0..rng.below(300) {
                inner = if rng.chance(0.5) {
                    Value::Array(vec![inner])
                } else {
                    let mut m = serde_json::Map::new();
                    m.insert("a".into(), inner);
                    Value::Object(m)
                };
            }
            *at_path(root, &path).unwrap() = inner;
        }
        // A new key with a random value.
        _ => {
            let k = *rng.pick(&[
                "children",
                "nodes",
                "scene",
                "extensionsRequired",
                "byteStride",
                "sparse",
                "matrix",
                "scale",
                "KHR_texture_transform",
                "extras",
                "uri",
            ]);
            let value = random_value(rng);
            if let Some(Value::Object(map)) = at_path(root, &path) {
                map.insert(k.into(), value);
            }
        }
    }
}

/// Draws a random node again 2, 50 or 1 000 times from the default scene (at most 640 000
/// triangles from the built-in scene's leaf cards: instancing that stays within the limits).
fn instance_nodes(rng: &mut Rng, root: &mut Value) {
    let Some(nodes) = root.get_mut("nodes").and_then(Value::as_array_mut) else {
        return;
    };
    if nodes.is_empty() {
        return;
    }
    let node = rng.pick(nodes).clone();
    let first = nodes.len();
    let copies = *rng.pick(&[2, 50, 1000]);
    nodes.extend(std::iter::repeat_n(node, copies));
    if let Some(list) = root
        .pointer_mut("/scenes/0/nodes")
        .and_then(Value::as_array_mut)
    {
        list.extend((first..first + copies).map(Value::from));
    }
}

/// Makes a node its own child, or a child of one of its children (a cycle).
fn cycle_nodes(rng: &mut Rng, root: &mut Value) {
    let Some(nodes) = root.get_mut("nodes").and_then(Value::as_array_mut) else {
        return;
    };
    if nodes.is_empty() {
        return;
    }
    let a = rng.below(nodes.len());
    let b = match nodes[a].get("children").and_then(Value::as_array) {
        Some(children) if !children.is_empty() && rng.chance(0.7) => {
            rng.pick(children).as_u64().unwrap_or(0) as usize
        }
        _ => a,
    };
    if let Some(node) = nodes.get_mut(b)
        && let Some(map) = node.as_object_mut()
    {
        let children = map
            .entry("children")
            .or_insert_with(|| Value::Array(vec![]));
        if let Some(list) = children.as_array_mut() {
            list.push(Value::from(a));
        }
    }
}

/// Keeps every URI harmless: `data:` URIs stay, anything else (a path, `file:`, another
/// scheme) becomes a relative name that does not exist, so a mutated scene can never read a
/// device or a file outside the (absent) base folder.
pub fn defuse_uris(value: &mut Value) {
    match value {
        Value::Object(map) => {
            for (k, v) in map.iter_mut() {
                if k == "uri"
                    && let Value::String(s) = v
                    && !s.starts_with("data:")
                {
                    *s = format!("absent-{}", fnv(s.as_bytes()));
                }
                defuse_uris(v);
            }
        }
        Value::Array(items) => items.iter_mut().for_each(defuse_uris),
        _ => {}
    }
}

/// A mutated copy of glTF JSON text: mostly tree mutations, sometimes raw byte mutations.
pub fn mutate_gltf_json(rng: &mut Rng, json: &[u8]) -> Vec<u8> {
    let mut root: Value = match serde_json::from_slice(json) {
        Ok(v) => v,
        Err(_) => {
            let mut out = json.to_vec();
            mutate_bytes(rng, &mut out);
            return out;
        }
    };
    for _ in 0..1 + rng.below(3) {
        match rng.below(12) {
            0 => instance_nodes(rng, &mut root),
            1 => cycle_nodes(rng, &mut root),
            _ => mutate_json(rng, &mut root),
        }
    }
    defuse_uris(&mut root);
    let mut out = serde_json::to_vec(&root).expect("a JSON value serialises");
    if rng.chance(0.08) {
        mutate_bytes(rng, &mut out);
        // Raw mutations must not make a URI: refuse the change when one appears outside
        // `data:` (the tree was defused; a byte change could only turn `data:` into a path).
        if let Ok(mut v) = serde_json::from_slice::<Value>(&out) {
            defuse_uris(&mut v);
            out = serde_json::to_vec(&v).expect("a JSON value serialises");
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// GLB.

/// A GLB's parts: header fields and chunks as found (no validation).
#[derive(Clone, Debug)]
pub struct Glb {
    /// Bytes 0..4.
    pub magic: [u8; 4],
    /// Bytes 4..8.
    pub version: u32,
    /// Chunks: type and data.
    pub chunks: Vec<([u8; 4], Vec<u8>)>,
}

/// The GLB JSON chunk type.
pub const JSON_CHUNK: [u8; 4] = *b"JSON";
/// The GLB BIN chunk type.
pub const BIN_CHUNK: [u8; 4] = *b"BIN\0";

impl Glb {
    /// Splits a well-formed GLB.
    pub fn parse(bytes: &[u8]) -> Glb {
        let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().unwrap());
        let mut chunks = Vec::new();
        let mut at = 12;
        while at + 8 <= bytes.len() {
            let len = u32_at(at) as usize;
            let kind: [u8; 4] = bytes[at + 4..at + 8].try_into().unwrap();
            chunks.push((kind, bytes[at + 8..at + 8 + len].to_vec()));
            at += 8 + len;
        }
        Glb {
            magic: bytes[0..4].try_into().unwrap(),
            version: u32_at(4),
            chunks,
        }
    }

    /// The JSON chunk as a tree.
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.chunks[0].1).expect("the seed's JSON chunk parses")
    }

    /// The file, with consistent lengths and chunks padded to 4 bytes (JSON with spaces, BIN
    /// with zeros).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut body = Vec::new();
        for (kind, data) in &self.chunks {
            let mut data = data.clone();
            let pad = if *kind == JSON_CHUNK { b' ' } else { 0 };
            while !data.len().is_multiple_of(4) {
                data.push(pad);
            }
            body.extend_from_slice(&(data.len() as u32).to_le_bytes());
            body.extend_from_slice(kind);
            body.extend_from_slice(&data);
        }
        let mut out = Vec::with_capacity(12 + body.len());
        out.extend_from_slice(&self.magic);
        out.extend_from_slice(&self.version.to_le_bytes());
        out.extend_from_slice(&((12 + body.len()) as u32).to_le_bytes());
        out.extend_from_slice(&body);
        out
    }
}

/// One structure-aware mutation of a GLB file's container: header fields, chunk lengths and
/// types, chunk order, truncation, the JSON chunk's tree, the BIN chunk's bytes.
pub fn mutate_glb(rng: &mut Rng, glb: &mut Glb, raw: &mut Option<Vec<u8>>) {
    // Mutations of the serialised file's fields (lengths) are applied to `raw`, made from the
    // parts on first use; later part mutations are then lost, so they come first.
    if let Some(bytes) = raw {
        mutate_glb_fields(rng, bytes);
        return;
    }
    match rng.below(16) {
        0 => glb.magic = *rng.pick(&[*b"glTF", *b"GLTF", *b"glTf", [0; 4], *b"OMMS"]),
        1 => glb.version = *rng.pick(&INTERESTING_U32),
        2 if !glb.chunks.is_empty() => {
            let i = rng.below(glb.chunks.len());
            glb.chunks[i].0 = *rng.pick(&[JSON_CHUNK, BIN_CHUNK, *b"BIN ", *b"json", [0; 4]]);
        }
        3 if glb.chunks.len() > 1 => {
            let (a, b) = (rng.below(glb.chunks.len()), rng.below(glb.chunks.len()));
            glb.chunks.swap(a, b);
        }
        4 if !glb.chunks.is_empty() => {
            let i = rng.below(glb.chunks.len());
            if rng.chance(0.5) {
                glb.chunks.remove(i);
            } else {
                let c = glb.chunks[i].clone();
                glb.chunks.push(c);
            }
        }
        5..=10 if !glb.chunks.is_empty() && glb.chunks[0].0 == JSON_CHUNK => {
            let json = glb.chunks[0].1.clone();
            glb.chunks[0].1 = mutate_gltf_json(rng, &json);
        }
        11..=13 => {
            if let Some((_, bin)) = glb.chunks.iter_mut().find(|(k, _)| *k == BIN_CHUNK) {
                for _ in 0..1 + rng.below(3) {
                    mutate_bytes(rng, bin);
                }
            }
        }
        _ => {
            let mut bytes = glb.to_bytes();
            mutate_glb_fields(rng, &mut bytes);
            *raw = Some(bytes);
        }
    }
}

/// Mutations of a serialised GLB's length fields and size.
fn mutate_glb_fields(rng: &mut Rng, bytes: &mut Vec<u8>) {
    // Offsets of the total length and of each chunk's length field.
    let mut fields = vec![8usize];
    let mut at = 12;
    while at + 8 <= bytes.len() {
        fields.push(at);
        let len = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
        at = match at.checked_add(8 + len) {
            Some(next) => next,
            None => break,
        };
    }
    match rng.below(4) {
        0 | 1 => {
            let f = *rng.pick(&fields);
            if f + 4 <= bytes.len() {
                let old = u32::from_le_bytes(bytes[f..f + 4].try_into().unwrap());
                let new = match rng.below(3) {
                    0 => old.wrapping_add(1 + rng.below(8) as u32),
                    1 => old.wrapping_sub(1 + rng.below(8) as u32),
                    _ => *rng.pick(&INTERESTING_U32),
                };
                bytes[f..f + 4].copy_from_slice(&new.to_le_bytes());
            }
        }
        2 => {
            let n = rng.below(bytes.len() + 1);
            bytes.truncate(n);
        }
        _ => mutate_bytes(rng, bytes),
    }
}

/// A mutated copy of a GLB: 1 or 2 container mutations.
pub fn mutate_glb_bytes(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let mut glb = Glb::parse(seed);
    let mut raw = None;
    for _ in 0..1 + rng.below(2) {
        mutate_glb(rng, &mut glb, &mut raw);
    }
    raw.unwrap_or_else(|| glb.to_bytes())
}

/// Splits a GLB into (JSON tree, BIN bytes).
pub fn glb_parts(glb: &[u8]) -> (Value, Vec<u8>) {
    let parsed = Glb::parse(glb);
    let bin = parsed
        .chunks
        .iter()
        .find(|(k, _)| *k == BIN_CHUNK)
        .map(|(_, d)| d.clone())
        .unwrap_or_default();
    (parsed.json(), bin)
}

/// A GLB from a JSON tree and BIN bytes.
pub fn glb_from_parts(json: &Value, bin: Vec<u8>) -> Vec<u8> {
    Glb {
        magic: *b"glTF",
        version: 2,
        chunks: vec![
            (JSON_CHUNK, serde_json::to_vec(json).unwrap()),
            (BIN_CHUNK, bin),
        ],
    }
    .to_bytes()
}

/// Small valid scenes to mutate: generated forests of 3 and 0 leaf cards (ground, trunks,
/// an alpha-masked leaf material with a PNG texture in a buffer view, a sun light), the
/// 3-card forest with more of glTF in use ([`dressed_forest`]), and the built-in scene
/// (three PNG textures, samplers that repeat and mirror, a node hierarchy).
pub fn seed_glbs() -> Vec<Vec<u8>> {
    vec![
        ommscope::scene::generate::forest_glb(3, 1),
        ommscope::scene::generate::forest_glb(0, 2),
        dressed_forest(),
        ommscope::scene::generate::builtin_glb_bytes().to_vec(),
    ]
}

/// The 3-card forest with a `KHR_texture_transform` and a mirrored-repeat sampler on the leaf
/// texture, a group node with a matrix over the trunks and cards, a camera, the cards drawn
/// again as a triangle strip and a fan, and a sparse substitution in the cards' UVs.
pub fn dressed_forest() -> Vec<u8> {
    let (mut json, mut bin) = glb_parts(&ommscope::scene::generate::forest_glb(3, 1));
    let uvs = json["meshes"][2]["primitives"][0]["attributes"]["TEXCOORD_0"]
        .as_u64()
        .unwrap() as usize;
    let views = json["bufferViews"].as_array().unwrap().len();
    let start = bin.len();
    bin.extend_from_slice(&1u32.to_le_bytes());
    bin.extend_from_slice(&0.5f32.to_le_bytes());
    bin.extend_from_slice(&0.25f32.to_le_bytes());
    for (offset, length) in [(start, 4), (start + 4, 8)] {
        json["bufferViews"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"buffer": 0, "byteOffset": offset, "byteLength": length}));
    }
    json["buffers"][0]["byteLength"] = bin.len().into();
    json["accessors"][uvs]["sparse"] = serde_json::json!({
        "count": 1,
        "indices": {"bufferView": views, "componentType": 5125},
        "values": {"bufferView": views + 1},
    });
    json["extensionsUsed"]
        .as_array_mut()
        .unwrap()
        .push("KHR_texture_transform".into());
    json["samplers"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({"wrapS": 33648, "wrapT": 10497}));
    json["textures"][0]["sampler"] = 1.into();
    json["materials"][2]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] = serde_json::json!(
        {"KHR_texture_transform": {"offset": [0.25, 0.0], "rotation": 0.5, "scale": [2.0, 3.0]}}
    );
    let nodes = json["nodes"].as_array_mut().unwrap();
    nodes.push(serde_json::json!({
        "name": "group",
        "matrix": [1.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 3.0, 1.0],
        "children": [1, 2],
    }));
    nodes.push(serde_json::json!({"name": "eye", "camera": 0, "translation": [0.0, 2.0, 9.0]}));
    json["scenes"][0]["nodes"] = serde_json::json!([0, 4, 3, 5]);
    json["cameras"] = serde_json::json!([
        {"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1, "zfar": 100.0}}
    ]);
    let cards = json["meshes"][2]["primitives"][0].clone();
    for mode in [5, 6] {
        let mut p = cards.clone();
        p["mode"] = mode.into();
        json["meshes"][2]["primitives"]
            .as_array_mut()
            .unwrap()
            .push(p);
    }
    glb_from_parts(&json, bin)
}

// ---------------------------------------------------------------------------------------------
// The runner.

/// What a format's check said about one case: `Ok(kind)` names how it ended (`loaded`, or
/// the error's kind from [`kind_of`]), tallied in the summary; `Err` is a broken property.
pub type Verdict = Result<String, String>;

/// An error message as a kind: numbers replaced by `N`, quoted text by `…`, at most 70
/// characters, so the summary groups like errors.
pub fn kind_of(message: &str) -> String {
    let mut out = String::new();
    let mut quoted = false;
    for c in message.chars() {
        if c == '"' || c == '\'' {
            quoted = !quoted;
            if quoted {
                out.push('…');
            }
            continue;
        }
        if quoted {
            continue;
        }
        if c.is_ascii_digit() {
            if !out.ends_with('N') {
                out.push('N');
            }
        } else {
            out.push(c);
        }
        if out.chars().count() >= 70 {
            break;
        }
    }
    out
}

/// A format's check: runs one input to its answer or error, `Err` when a property is broken.
pub type Check = Arc<dyn Fn(&[u8]) -> Verdict + Send + Sync>;

/// The case count: `OMMSCOPE_FUZZ_CASES` if set, else `default`.
pub fn case_count(default: usize) -> usize {
    std::env::var("OMMSCOPE_FUZZ_CASES")
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(default)
}

/// `tests/fuzz_regressions/<format>/`.
pub fn regression_dir(format: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz_regressions")
        .join(format)
}

/// The regression inputs of `format`, sorted by name.
fn regressions(format: &str) -> Vec<(String, Vec<u8>)> {
    let Ok(dir) = std::fs::read_dir(regression_dir(format)) else {
        return Vec::new();
    };
    let mut out: Vec<(String, Vec<u8>)> = dir
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "bin"))
        .map(|e| {
            let bytes = std::fs::read(e.path()).expect("reading a regression input");
            (e.file_name().to_string_lossy().into_owned(), bytes)
        })
        .collect();
    out.sort();
    out
}

/// How one case ended.
#[derive(Debug)]
enum Outcome {
    Passed { refused: usize, kind: String },
    Broken(String),
    Panicked(String),
}

/// One format's worker: runs cases one at a time under the cap, on an 8 MiB stack.
struct Worker {
    send: mpsc::Sender<Vec<u8>>,
    recv: mpsc::Receiver<(Outcome, Duration)>,
}

impl Worker {
    fn new(format: &'static str, check: Check) -> Worker {
        let (send, cases) = mpsc::channel::<Vec<u8>>();
        let (results, recv) = mpsc::channel();
        std::thread::Builder::new()
            .name(format!("fuzz-{format}"))
            .stack_size(8 << 20)
            .spawn(move || {
                FORMAT.set(format);
                QUIET.set(format == "selftest");
                for input in cases {
                    let start = Instant::now();
                    LIVE.set(0);
                    REFUSED.set(0);
                    CAPPED.set(true);
                    let verdict = std::panic::catch_unwind(AssertUnwindSafe(|| check(&input)));
                    CAPPED.set(false);
                    let elapsed = start.elapsed();
                    let outcome = match verdict {
                        Ok(Ok(kind)) => Outcome::Passed {
                            refused: REFUSED.get(),
                            kind,
                        },
                        Ok(Err(why)) => Outcome::Broken(why),
                        Err(payload) => Outcome::Panicked(
                            payload
                                .downcast_ref::<String>()
                                .cloned()
                                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                                .unwrap_or_else(|| "a non-string panic".into()),
                        ),
                    };
                    drop(input);
                    if results.send((outcome, elapsed)).is_err() {
                        break;
                    }
                }
            })
            .expect("spawning a fuzz worker");
        Worker { send, recv }
    }

    fn run(&self, format: &str, input: &[u8], label: &str) -> (Outcome, Duration) {
        let inflight =
            Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("fuzz-inflight-{format}.bin"));
        let _ = std::fs::write(&inflight, input);
        self.send
            .send(input.to_vec())
            .expect("the fuzz worker is gone");
        match self.recv.recv_timeout(CASE_WATCHDOG) {
            Ok(result) => {
                let _ = std::fs::remove_file(&inflight);
                result
            }
            Err(_) => {
                let saved = save(format, label, input);
                panic!(
                    "fuzz {format}: {label} still running after {CASE_WATCHDOG:?} (a hang); \
                     input saved to {}",
                    saved.display()
                );
            }
        }
    }
}

/// Saves a failing input; returns its path.
fn save(format: &str, label: &str, input: &[u8]) -> PathBuf {
    let dir = regression_dir(format);
    std::fs::create_dir_all(&dir).expect("creating the regression folder");
    let path = dir.join(format!("{label}-{:016x}.bin", fnv(input)));
    std::fs::write(&path, input).expect("saving a failing input");
    path
}

/// Fuzzes one format (module docs): regressions, then the seeds unmutated (each must pass its
/// check and `accept` must say it was accepted, so mutations start from valid inputs), then
/// `default_cases` mutated cases. Panics listing every failure, each input saved.
pub fn fuzz(
    format: &'static str,
    default_cases: usize,
    seeds: &[Vec<u8>],
    mutate: impl Fn(&mut Rng, &[u8]) -> Vec<u8>,
    check: Check,
    accept: impl Fn(&[u8]) -> bool,
) {
    let start = Instant::now();
    let worker = Worker::new(format, check);
    let mut failures = Vec::new();
    let mut slowest = (Duration::ZERO, String::new());
    let mut refusals = 0usize;
    let mut kinds = std::collections::BTreeMap::<String, usize>::new();
    let mut judge = |label: String, input: &[u8], saved_already: bool| {
        if std::env::var("OMMSCOPE_FUZZ_SAVE").is_ok_and(|l| l == label) {
            eprintln!(
                "fuzz {format}: {label} saved to {}",
                save(format, &label, input).display()
            );
        }
        let (outcome, elapsed) = worker.run(format, input, &label);
        if elapsed > slowest.0 {
            slowest = (elapsed, label.clone());
        }
        let problem = match outcome {
            Outcome::Passed { refused, kind } => {
                refusals += (refused > 0) as usize;
                *kinds.entry(kind).or_default() += 1;
                (elapsed > CASE_LIMIT).then(|| format!("took {elapsed:?} (limit {CASE_LIMIT:?})"))
            }
            Outcome::Broken(why) => Some(why),
            Outcome::Panicked(msg) => Some(format!("panicked: {msg}")),
        };
        if let Some(problem) = problem {
            let place = if saved_already {
                format!("regression {label}")
            } else {
                save(format, &label, input).display().to_string()
            };
            failures.push(format!("{label}: {problem} [{place}]"));
        }
    };
    let replays = regressions(format);
    for (name, input) in &replays {
        judge(name.clone(), input, true);
    }
    for (i, seed) in seeds.iter().enumerate() {
        assert!(accept(seed), "fuzz {format}: seed {i} is not accepted");
        judge(format!("seed{i}"), seed, false);
    }
    let cases = case_count(default_cases);
    let base = fnv(format.as_bytes());
    for case in 0..cases {
        let mut rng = Rng::new(base ^ (case as u64).wrapping_mul(0x2545_f491_4f6c_dd1d));
        let seed = &seeds[case % seeds.len()];
        let input = mutate(&mut rng, seed);
        judge(format!("case{case}"), &input, false);
    }
    eprintln!(
        "fuzz {format}: {} regressions, {} seeds, {cases} cases in {:.1?} (slowest {} \
         {:.1?}, {refusals} with an allocation refused), {} failed",
        replays.len(),
        seeds.len(),
        start.elapsed(),
        slowest.1,
        slowest.0,
        failures.len()
    );
    let mut kinds: Vec<(usize, String)> = kinds.into_iter().map(|(k, n)| (n, k)).collect();
    kinds.sort_by(|a, b| b.cmp(a));
    for (n, kind) in kinds.iter().take(12) {
        eprintln!("  {n:>6}  {kind}");
    }
    eprintln!("  ({} kinds of ending in all)", kinds.len());
    assert!(
        failures.is_empty(),
        "fuzz {format}: {} failing input(s):\n{}",
        failures.len(),
        failures.join("\n")
    );
}

// ---------------------------------------------------------------------------------------------
// The binary, for parsers private to it.

/// How a run of the `ommscope` binary ended.
#[derive(Debug)]
pub struct Run {
    /// Exit code; `None` when killed by a signal (an abort, or the deadline).
    pub code: Option<i32>,
    /// Whether the deadline killed it.
    pub timed_out: bool,
    /// Standard output, lossily decoded.
    pub stdout: String,
    /// Standard error, lossily decoded.
    pub stderr: String,
}

impl Run {
    /// `Ok` for exit 0, or exit 1 with an `error:` line; never a panic, signal or timeout.
    pub fn ended_cleanly(&self) -> Verdict {
        if self.timed_out {
            return Err(format!("timed out: {self:?}"));
        }
        if self.stderr.contains("panicked") {
            return Err(format!("panicked: {}", self.stderr));
        }
        match self.code {
            Some(0) => Ok("exit 0".into()),
            Some(1) if self.stderr.contains("error:") => {
                Ok(format!("exit 1: {}", kind_of(self.stderr.trim())))
            }
            _ => Err(format!("ended badly: {self:?}")),
        }
    }
}

/// Runs `ommscope args…` with `stdin` as its standard input, under the 3 GiB address-space
/// cap of [`super::capped`] (RLIMIT_AS: an unchecked allocation fails instead of swapping),
/// killed after [`CASE_LIMIT`].
pub fn run_binary(args: &[&str], stdin: &[u8]) -> Run {
    let run = super::capped::run_capped_stdin(args, stdin, CASE_LIMIT);
    Run {
        code: run.code,
        timed_out: run.timed_out,
        stdout: run.stdout,
        stderr: run.stderr,
    }
}

/// The runner itself: a reservation past the cap fails inside a case (and is recorded), a
/// panic is caught and reported with its message, and an ordinary case passes untouched.
#[test]
fn the_runner_caps_allocations_and_catches_panics() {
    let check: Check = Arc::new(|input: &[u8]| match input {
        b"reserve" => {
            let mut v = Vec::<u8>::new();
            match v.try_reserve(ALLOCATION_CAP + 1) {
                Ok(()) => Err("a reservation past the cap was granted".into()),
                Err(_) => Ok("refused".into()),
            }
        }
        b"panic" => panic!("on purpose"),
        _ => Ok(vec![7u8; 1 << 20].len().to_string()),
    });
    let worker = Worker::new("selftest", check);
    match worker.run("selftest", b"reserve", "reserve") {
        (Outcome::Passed { refused, kind }, _) => {
            assert_eq!(kind, "refused");
            assert_eq!(refused, ALLOCATION_CAP + 1);
        }
        other => panic!("{other:?}"),
    }
    match worker.run("selftest", b"panic", "panic") {
        (Outcome::Panicked(msg), _) => assert_eq!(msg, "on purpose"),
        other => panic!("{other:?}"),
    }
    match worker.run("selftest", b"small", "small") {
        (Outcome::Passed { refused, kind }, elapsed) => {
            assert_eq!((refused, kind.as_str()), (0, "1048576"));
            assert!(elapsed < CASE_LIMIT);
        }
        other => panic!("{other:?}"),
    }
    // Outside a case the cap does not apply: the same megabyte is fine and nothing counts.
    assert!(!CAPPED.with(Cell::get));
}
