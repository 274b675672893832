// The any-hit code of MASK triangles, shared by every traversal (bvh.wgsl's BVH walk and
// trace_rq.wgsl's ray queries): the twin of `trace::cpu`'s `omm_state` and `any_hit`.
//
// METHOD picks the any-hit code at pipeline creation (Method::code; the METHOD_* constants and
// the method_* functions are generated from `trace::Method`). The other branches are dead code
// for the driver to drop.
//
// Needs from the composing module: scene.wgsl (shades, materials, blob), index.wgsl,
// alpha.wgsl, and a uniform `frame` with a `map_table: u32` field (shade.wgsl's `Frame`,
// `trace::layout::GpuFrame`). It counts into the private counters below; the entry point
// adds them to its counter buffer.

override METHOD: u32 = 1u;

var<private> c_any_hits: u32;
var<private> c_fallbacks: u32;
var<private> c_texture_tests: u32;

fn clamp_barycentrics(u0: f32, v0: f32) -> vec2<f32> {
    let u = fmin(fmax(u0, 0.0), 1.0);
    let v = fmin(fmax(v0, 0.0), 1.0 - u);
    return vec2<f32>(u, v);
}

fn hit_uv(shade: Shade, u: f32, v: f32) -> vec2<f32> {
    let w = 1.0 - u - v;
    return vec2<f32>(
        w * shade.uv0.x + u * shade.uv1.x + v * shade.uv2.x,
        w * shade.uv0.y + u * shade.uv1.y + v * shade.uv2.y,
    );
}

// Whether the method reads a 2-state (1 bit per micro-triangle) micromap.
fn reads_two_state() -> bool {
    return method_reads_micromap(METHOD) && !method_four_state(METHOD);
}

// Whether the method reads a 4-state micromap (unknown states fall back to the texture).
fn reads_four_state() -> bool {
    return method_reads_micromap(METHOD) && method_four_state(METHOD);
}

// The 2-bit state of micromap index `omm` at clamped barycentrics (u, v): special indices
// directly, maps through the raw array (raw2, raw4, entries of 2 words) or the succinct
// tree (tree*, entries of TREE_ENTRY_WORDS words, tree.wgsl).
fn omm_state(omm: i32, u: f32, v: f32) -> u32 {
    if (omm == OMM_NONE) {
        return 3u;
    }
    if (omm < 0) {
        return u32(-1 - omm);
    }
    // One branch per tree layout (`trace::method::ENCODINGS`): a new layout adds its look-up
    // here (and in trace::cpu's omm_state).
    let tree = frame.map_table + TREE_ENTRY_WORDS * u32(omm);
    let encoding = method_encoding(METHOD);
    if (encoding == ENCODING_TREE) {
        return talk_state(tree, u, v);
    }
    if (encoding == ENCODING_TREE_LO) {
        return level_order_state(tree, u, v);
    }
    if (encoding == ENCODING_TREE_CR) {
        return child_rank_state(tree, u, v);
    }
    let entry = frame.map_table + 2u * u32(omm);
    let words = blob[entry];
    let level = min(blob[entry + 1u], MAX_LEVEL);
    let index = uv2index_exact(u, v, level);
    let b = select(2u, 1u, reads_two_state());
    let bit = index * b;
    return (blob[words + bit / 32u] >> (bit % 32u)) & ((1u << b) - 1u);
}

// What the primary ray skipped, for the overlay (`trace::layout::OVERLAY_STATES`): bit 0 a
// known transparent micro-triangle, bit 1 a hit the texture test rejected.
const SKIP_TRANSPARENT: u32 = 1u;
const SKIP_TESTED: u32 = 2u;
var<private> c_skipped: u32;

// Whether a candidate hit on MASK triangle `k` at barycentrics (u0, v0) stands.
fn any_hit(k: u32, u0: f32, v0: f32) -> bool {
    let shade = shades[k];
    let m = materials[shade.material];
    let b = clamp_barycentrics(u0, v0);
    c_any_hits += 1u;
    var passed = true;
    var skip = SKIP_TESTED;
    if (METHOD == METHOD_TEXTURE) {
        c_texture_tests += 1u;
        passed = alpha_passes(m, hit_uv(shade, b.x, b.y));
    } else if (METHOD == METHOD_BITMASK) {
        c_texture_tests += 1u;
        passed = bitmask_passes(m, hit_uv(shade, b.x, b.y));
    } else if (reads_two_state()) {
        passed = (omm_state(shade.omm, b.x, b.y) & 1u) == 1u;
        skip = SKIP_TRANSPARENT;
    } else if (reads_four_state()) {
        let state = omm_state(shade.omm, b.x, b.y);
        if (state < 2u) {
            passed = state == 1u;
            skip = SKIP_TRANSPARENT;
        } else {
            c_fallbacks += 1u;
            c_texture_tests += 1u;
            passed = alpha_passes(m, hit_uv(shade, b.x, b.y));
        }
    }
    if (!passed) {
        c_skipped |= skip;
    }
    return passed;
}
