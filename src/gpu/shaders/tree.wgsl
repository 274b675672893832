// The succinct-tree look-ups: the WGSL twins of `trace::cpu`'s `talk_state`,
// `level_order_state` and `child_rank_state`, which answer what
// `micromap::succinct::{Talk, LevelOrder, ChildRank}` answer.
// Entries and sections: `trace::layout::GpuTreeEntry` (8 blob words at `at`). Pure functions
// of the blob; composed after scene.wgsl and index.wgsl.

struct TreeEntry {
    nodes: u32,
    values: u32,
    directory: u32,
    node_bits: u32,
    ones: u32,
    level: u32,
    bits_per_state: u32,
    flags: u32,
}

fn tree_entry(at: u32) -> TreeEntry {
    return TreeEntry(
        blob_word(at), blob_word(at + 1u), blob_word(at + 2u), blob_word(at + 3u),
        blob_word(at + 4u), blob_word(at + 5u), blob_word(at + 6u), blob_word(at + 7u),
    );
}

// Bit `j` of the section at word `base`.
fn section_bit(base: u32, j: u32) -> u32 {
    return (blob_word(base + j / 32u) >> (j % 32u)) & 1u;
}

// Bits `j .. j + 32` of the section at `base` (the word after `j`'s must exist when `j % 32 > 0`).
fn section_window(base: u32, j: u32) -> u32 {
    let w = j / 32u;
    let s = j % 32u;
    let lo = blob_word(base + w) >> s;
    if (s == 0u) {
        return lo;
    }
    return lo | (blob_word(base + w + 1u) << (32u - s));
}

// The talk's bitscan over the 32 node bits `w` (bit 0 first) with `c0 > 0` subtrees to
// skip, the bit step unrolled (no loop, see talk_leaf's note on llvmpipe's cap): per bit while
// c > 0, a 1 (internal) adds 4 - 1 to c, a 0 (a leaf) subtracts 1. Returns (c, leaves passed,
// bits consumed). The CPU twin is a loop in `trace::cpu::talk_leaf`.
fn scan32(w: u32, c0: u32) -> vec3<u32> {
    var c = c0;
    var z = 0u;
    var n = 0u;
    if (c > 0u) { let b = (w >> 0u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 1u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 2u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 3u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 4u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 5u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 6u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 7u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 8u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 9u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 10u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 11u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 12u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 13u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 14u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 15u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 16u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 17u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 18u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 19u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 20u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 21u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 22u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 23u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 24u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 25u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 26u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 27u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 28u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 29u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 30u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    if (c > 0u) { let b = (w >> 31u) & 1u; c = c + 4u * b - 1u; z += 1u - b; n += 1u; }
    return vec3<u32>(c, z, n);
}

// The `b`-bit value `d` of the section at `base` (b = 1 or 2 never straddles a word).
fn section_value(base: u32, d: u32, b: u32) -> u32 {
    let bit = d * b;
    return (blob_word(base + bit / 32u) >> (bit % 32u)) & ((1u << b) - 1u);
}

// The talk's look-up ("Look-up Algorithm — 1/2"): walk from the root; at an internal node
// take the next digit `c` and bitscan over the `c` preceding siblings' subtrees, counting the
// leaves passed into `d`; at a leaf read its value. O(node bits before the leaf), scanned
// 32 bits per loop step by `scan32` (the bit step unrolled) where 32 bits
// are left, bit by bit after that (the same answer; `trace::cpu::talk_leaf` mirrors it). The walk and its bitscan run as one loop
// (`c > 0`: scanning), the digit from the point's grid cell one depth at a time (the talk's
// interleaved `step()`, `succinct::ExactStepper`).
// `talk_leaf` gives the leaf's node bit `t` and value index `d`.
const TALK_CHUNK: u32 = 4096u;

fn talk_leaf(e: TreeEntry, u: f32, v: f32) -> vec2<u32> {
    let level = min(e.level, MAX_LEVEL);
    let cell = exact_cell(u, v, level);
    var remaining = level;
    var parity = 0u;
    let tree_len = e.node_bits;
    var t = 0u;
    var d = 0u;
    var c = 0u;
    // Chunks of at most TALK_CHUNK steps, and 32 bits per scan step: llvmpipe/lavapipe ends
    // loops silently after 65535 iterations in all (gallivm's LP_MAX_TGSI_LOOP_ITERATIONS;
    // measured here as one budget for the nested loops of an invocation), and a bit-by-bit
    // walk of a level-10 tree needs more. Real GPUs have no such cap.
    var done = false;
    loop {
        if (done) {
            break;
        }
        for (var i = 0u; i < TALK_CHUNK; i++) {
            if (t >= tree_len) {
                done = true;
                break;
            }
            if (c > 0u && t + 32u <= tree_len) {
                // bitscan, 32 node bits per loop step: `scan32` (loop-free) runs
                // the bit steps below until c reaches 0.
                let r = scan32(section_window(e.nodes, t), c);
                c = r.x;
                d += r.y;
                t += r.z;
                continue;
            }
            let bit = section_bit(e.nodes, t);
            t += 1u;
            if (c > 0u) {
                // bitscan: skip one node of the preceding siblings' subtrees.
                if (bit == 1u) {
                    c += 4u;
                } else {
                    d += 1u;
                }
                c -= 1u;
            } else if (bit == 0u) {
                // A leaf: the walk ends on it.
                t -= 1u;
                done = true;
                break;
            } else if (remaining > 0u) {
                // An internal node: the next digit (0 past the level).
                remaining -= 1u;
                let k = remaining;
                let bu = (cell.x >> k) & 1u;
                let bv = (cell.y >> k) & 1u;
                let bw = (cell.z >> k) & 1u;
                let b0 = ~(bu ^ bw) & 1u;
                let tt = (bu ^ bv) & b0;
                parity ^= tt;
                let b1 = ((parity ^ bu) & ~b0 & 1u) | tt;
                c = b0 | (b1 << 1u);
            }
        }
    }
    return vec2<u32>(t, d);
}

fn talk_state(at: u32, u: f32, v: f32) -> u32 {
    let e = tree_entry(at);
    return section_value(e.values, talk_leaf(e, u, v).y, e.bits_per_state);
}

// rank1(q) over the level-order node bits: the directory entry of q's 256-bit block (when
// there is a directory) plus the ones below q in its 64-bit word (two 32-bit halves).
fn level_order_rank(e: TreeEntry, q: u32) -> u32 {
    let w = q / 64u;
    let lo = blob_word(e.nodes + 2u * w);
    let r = q % 64u;
    var below: u32;
    if (r < 32u) {
        below = countOneBits(lo & ((1u << r) - 1u));
    } else {
        let hi = blob_word(e.nodes + 2u * w + 1u);
        below = countOneBits(lo) + countOneBits(hi & ((1u << (r - 32u)) - 1u));
    }
    if (e.node_bits <= 64u) {
        return below;
    }
    let block = q / RANK_BLOCK_BITS;
    let entry_lo = blob_word(e.directory + 2u * block);
    let entry_hi = blob_word(e.directory + 2u * block + 1u);
    // (entry >> 24) + byte (w % 4 - 1) of the entry (none for the block's first word).
    let before = (entry_lo >> 24u) | (entry_hi << 8u);
    let j = w % 4u;
    var inside = 0u;
    if (j > 0u) {
        inside = (entry_lo >> (8u * (j - 1u))) & 255u;
    }
    return before + inside + below;
}

// The level-order look-up (`LevelOrder::lookup_index` of the exact index): start at depth k,
// then per depth one rank; a 0 bit is a leaf (value q - rank), else the child is
// 4^k + 4·rank + digit. At most L - k steps.
fn level_order_state(at: u32, u: f32, v: f32) -> u32 {
    let e = tree_entry(at);
    let level = min(e.level, MAX_LEVEL);
    let b = e.bits_per_state;
    let index = uv2index_exact(u, v, level);
    if ((e.flags & TREE_RAW) != 0u) {
        return section_value(e.values, index, b);
    }
    let full = min(e.flags & TREE_FULL_MASK, level);
    let base = 1u << (2u * full);
    var shift = 2u * (level - full);
    var q = index >> shift;
    var value = 0u;
    loop {
        if (shift == 0u) {
            value = q - e.ones;
            break;
        }
        let r = level_order_rank(e, q);
        if (section_bit(e.nodes, q) == 0u) {
            value = q - r;
            break;
        }
        shift -= 2u;
        q = base + 4u * r + ((index >> shift) & 3u);
    }
    return section_value(e.values, value, b);
}

// The child-rank look-up (`ChildRank::lookup_index` of the exact index): a uniform map
// answers from `flags`; else the full index once, the raw fallback's state, or the top
// record of the index's depth-t prefix (`nodes`), then per depth 2 bits of the index: a
// leaf child's state (bits 4 + 2c), or record 4 + R + popcount(i_0..i_{c-1}) of `values`
// (the popcount of at most three bits: a nibble of 0x32212110). At most L - t loads;
// 3 (unknown-opaque) if a malformed blob would step past the deepest level.
fn child_rank_state(at: u32, u: f32, v: f32) -> u32 {
    let e = tree_entry(at);
    if ((e.flags & TREE_UNIFORM) != 0u) {
        return (e.flags >> TREE_STATE_SHIFT) & 3u;
    }
    let level = min(e.level, MAX_LEVEL);
    let index = uv2index_exact(u, v, level);
    if ((e.flags & TREE_RAW) != 0u) {
        return section_value(e.values, index, e.bits_per_state);
    }
    let top = min(e.node_bits, level);
    var shift = 2u * (level - top);
    var rec = blob_word(e.nodes + (index >> shift));
    loop {
        if (shift == 0u) {
            break;
        }
        shift -= 2u;
        let c = (index >> shift) & 3u;
        if (((rec >> c) & 1u) == 0u) {
            return (rec >> (CR_LEAF_SHIFT + 2u * c)) & 3u;
        }
        let before = rec & ((1u << c) - 1u);
        rec = blob_word(e.values + CR_UNIFORM_RECORDS + (rec >> CR_RANK_SHIFT)
            + ((CR_POPCOUNT3 >> (4u * before)) & 15u));
    }
    return 3u;
}

// What the probe asks of the tree at `at`: `kind` 0 the talk's state, 1 the level-order
// state, 2 the talk's leaf node bit, 3 the talk's leaf value index, 4 the child-rank state.
fn tree_state(at: u32, kind: u32, u: f32, v: f32) -> u32 {
    if (kind == 4u) {
        return child_rank_state(at, u, v);
    }
    if (kind == 0u) {
        return talk_state(at, u, v);
    }
    if (kind == 2u) {
        return talk_leaf(tree_entry(at), u, v).x;
    }
    if (kind == 3u) {
        return talk_leaf(tree_entry(at), u, v).y;
    }
    return level_order_state(at, u, v);
}
