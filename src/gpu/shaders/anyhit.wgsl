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

// EFFECTS picks the effects at pipeline creation (`trace::effects::TraceEffects`: bit 0
// alpha-test, 1 blend, 2 transmission); one bool per effect follows from it, so an effect's
// branches are constant-false where the set lacks it. The blend and transmission bits are
// the TRIANGLE_BLEND and TRIANGLE_TRANSMIT flags they honour (LAYERED_FLAGS).
override EFFECTS: u32 = 1u;
override ALPHA_TEST: bool = (EFFECTS & 1u) != 0u;
override BLEND: bool = (EFFECTS & 2u) != 0u;
override TRANSMISSION: bool = (EFFECTS & 4u) != 0u;
override LAYERED: bool = (EFFECTS & 6u) != 0u;
override LAYERED_FLAGS: u32 = EFFECTS & 6u;
override LIGHTS: bool = (EFFECTS & 8u) != 0u;
// Whether MASK candidates run the method's any-hit code.
override RUNS_ANY_HIT: bool = ALPHA_TEST && METHOD != METHOD_OPAQUE;

var<private> c_any_hits: u32;
var<private> c_fallbacks: u32;
var<private> c_texture_tests: u32;
var<private> c_layers: u32;
var<private> c_layer_any_hits: u32;
var<private> c_layer_known: u32;
// What a shadow ray still carries after the layered surfaces it crossed.
var<private> c_shadow: vec3<f32>;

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
    let words = blob_word(entry);
    let level_word = blob_word(entry + 1u);
    let level = min(level_word & MAP_LEVEL_MASK, MAX_LEVEL);
    let index = uv2index_exact(u, v, level);
    // 2 bits a state for 4-state methods and for 4-state entries (BLEND coverage maps).
    let b = select(2u, 1u, reads_two_state() && (level_word & MAP_FOUR_STATE) == 0u);
    let bit = index * b;
    return (blob_word(words + bit / 32u) >> (bit % 32u)) & ((1u << b) - 1u);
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

// Every path of an effect goes through one function that only that effect's guard calls,
// an `if` on the effect's override alone (`if (BLEND) { … }`; naga lowers `&&` to branches
// on a variable, which no constant decides): blend_alpha for blend, transmitted for
// transmission, layer_hit for either, any_hit for the alpha test
// (`tests/integration/effects.rs` finds each unreachable without its effect).

// The blended coverage: the alpha at uv, clamped to [0, 1].
fn blend_alpha(m: Material, uv: vec2<f32>) -> f32 {
    return fmin(fmax(alpha_at(m, uv), 0.0), 1.0);
}

// How much of a layered surface covers at uv: its alpha where it blends (a BLEND triangle
// under blend), else 1.
fn layer_alpha(m: Material, flags: u32, uv: vec2<f32>) -> f32 {
    if (BLEND) {
        if ((flags & TRIANGLE_BLEND) != 0u) {
            return blend_alpha(m, uv);
        }
    }
    return 1.0;
}

// The transmission factor (KHR_materials_transmission, times 1 - the glass reflectance).
fn transmitted(m: Material) -> f32 {
    return m.transmission;
}

fn layer_transmission(m: Material, flags: u32) -> f32 {
    if (TRANSMISSION) {
        if ((flags & TRIANGLE_TRANSMIT) != 0u) {
            return transmitted(m);
        }
    }
    return 0.0;
}

// The share of light that passes a layered surface of coverage a, per channel.
fn layer_pass(m: Material, flags: u32, a: f32, alb: vec3<f32>) -> vec3<f32> {
    let tau = layer_transmission(m, flags);
    let s = a * tau;
    let open = 1.0 - a;
    return vec3<f32>(
        open + s * (alb.x * m.tint.x),
        open + s * (alb.y * m.tint.y),
        open + s * (alb.z * m.tint.z),
    );
}

// The weight of a layered surface's own shading.
fn layer_weight(m: Material, flags: u32, a: f32) -> f32 {
    let tau = layer_transmission(m, flags);
    return a * (1.0 - tau);
}

// The any-hit of a candidate on layered triangle k: a primary ray keeps it where it covers
// at all; a shadow ray multiplies c_shadow by what it passes and goes on unless nothing does.
fn layer_hit(k: u32, u0: f32, v0: f32, shadow: bool) -> bool {
    let shade = shades[k];
    let m = materials[shade.material];
    let flags = triangles[k].flags;
    let b = clamp_barycentrics(u0, v0);
    c_any_hits += 1u;
    c_layer_any_hits += 1u;
    let uv = hit_uv(shade, b.x, b.y);
    // A blended triangle's coverage map (4-state methods) knows where alpha is 0 or 1.
    var known = false;
    var a = 1.0;
    if (BLEND) {
        if ((flags & TRIANGLE_BLEND) != 0u) {
            if (method_reads_micromap(METHOD) && shade.omm != OMM_NONE) {
                let state = omm_state(shade.omm, b.x, b.y);
                if (state < 2u) {
                    c_layer_known += 1u;
                    known = true;
                    a = f32(state);
                }
            }
            if (!known && (m.flags & MATERIAL_ALPHA_TEXTURE) != 0u) {
                c_texture_tests += 1u;
            }
        }
    }
    if (!known) {
        a = layer_alpha(m, flags, uv);
    }
    if (!shadow) {
        if (a <= 0.0) {
            c_skipped |= select(SKIP_TESTED, SKIP_TRANSPARENT, known);
            return false;
        }
        return true;
    }
    let p = layer_pass(m, flags, a, albedo(m, uv));
    c_shadow = vec3<f32>(c_shadow.x * p.x, c_shadow.y * p.y, c_shadow.z * p.z);
    return fmax(fmax(c_shadow.x, c_shadow.y), c_shadow.z) <= 0.0;
}

// Whether a candidate hit on triangle k stands: the method's any-hit on MASK triangles
// under alpha-test, then the layered any-hit where the effects simulate the layer.
fn candidate(k: u32, u: f32, v: f32, shadow: bool) -> bool {
    let flags = triangles[k].flags;
    var accept = true;
    if (RUNS_ANY_HIT) {
        if ((flags & TRIANGLE_MASKED) != 0u) {
            accept = any_hit(k, u, v);
        }
    }
    if (LAYERED) {
        if (accept && (flags & LAYERED_FLAGS) != 0u) {
            accept = layer_hit(k, u, v, shadow);
        }
    }
    return accept;
}
