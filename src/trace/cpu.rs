//! The CPU reference tracer: `shade.wgsl` (camera rays, shading, entry point) and
//! `bvh.wgsl` (the BVH walk) line for line, over the same [`TraceScene`] arrays, with the
//! same f32 operations in the same order.
//!
//! Each function here has a WGSL twin of the same name in `src/gpu/shaders/`; when one
//! changes, the other must too (`tests/integration/gpu_parity.rs` compares images and counters bit for
//! bit). Vector operations are written out per component, as the WGSL writes them, so no
//! library call can reorder a sum. Cost: about 1 µs per ray on one core for the built-in
//! scene; rows run in parallel (rayon).

use rayon::prelude::*;

use super::TraceScene;
use super::bvh::STACK_SIZE;
use super::effects::{
    COVERED, EFFECT_ALPHA_TEST, EFFECT_BLEND, EFFECT_LIGHTS, EFFECT_TRANSMISSION, LAYER_GAP,
    MAX_LAYERS,
};
use super::layout::*;
use super::method::{Encoding, Method, TreeLayout};
use crate::micromap::index::{Level, MAX_LEVEL, exact};
use crate::micromap::state::Format;
use crate::micromap::succinct::RankDirectory;
use crate::micromap::succinct::child_rank;

/// `t` of a missed box.
const MISS: f32 = 3.0e38;
/// Components of a ray direction below this are replaced by it (keeps `1 / d` finite).
const TINY_DIRECTION: f32 = 1e-20;
/// Determinants below this are a parallel ray.
const TINY_DETERMINANT: f32 = 1e-30;

type V3 = [f32; 3];

/// What the primary ray skipped (anyhit.wgsl's `c_skipped` bits).
const SKIP_TRANSPARENT: u32 = 1;
const SKIP_TESTED: u32 = 2;

/// `0.5·a + 0.5·b` per component (shade.wgsl's `mix_half`).
fn mix_half(a: V3, b: V3) -> V3 {
    [
        0.5 * a[0] + 0.5 * b[0],
        0.5 * a[1] + 0.5 * b[1],
        0.5 * a[2] + 0.5 * b[2],
    ]
}

/// The counters plus the overlay's skip bits and a shadow ray's transmittance
/// (anyhit.wgsl's private variables).
struct Tally {
    counters: Counters,
    skipped: u32,
    /// What a shadow ray still carries after the layered surfaces it crossed (`c_shadow`).
    shadow: V3,
}

impl Tally {
    fn new(counters: Counters) -> Tally {
        Tally {
            counters,
            skipped: 0,
            shadow: [1.0; 3],
        }
    }
}

#[inline]
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn dot(a: V3, b: V3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// WGSL `min` / `max` on non-NaN values.
#[inline]
fn fmin(a: f32, b: f32) -> f32 {
    if b < a { b } else { a }
}

#[inline]
fn fmax(a: f32, b: f32) -> f32 {
    if b > a { b } else { a }
}

/// A ray with its safe reciprocal direction.
#[derive(Clone, Copy, Debug)]
struct Ray {
    o: V3,
    d: V3,
    inv: V3,
}

fn safe_inverse(x: f32) -> f32 {
    let s = if x.abs() < TINY_DIRECTION {
        if x < 0.0 {
            -TINY_DIRECTION
        } else {
            TINY_DIRECTION
        }
    } else {
        x
    };
    1.0 / s
}

fn make_ray(o: V3, d: V3) -> Ray {
    Ray {
        o,
        d,
        inv: [safe_inverse(d[0]), safe_inverse(d[1]), safe_inverse(d[2])],
    }
}

/// The entry `t` of the ray into `node`'s box within `[0, tmax]`, or [`MISS`].
fn box_entry(node: &GpuNode, ray: &Ray, tmax: f32) -> f32 {
    let t0x = (node.min[0] - ray.o[0]) * ray.inv[0];
    let t1x = (node.max[0] - ray.o[0]) * ray.inv[0];
    let t0y = (node.min[1] - ray.o[1]) * ray.inv[1];
    let t1y = (node.max[1] - ray.o[1]) * ray.inv[1];
    let t0z = (node.min[2] - ray.o[2]) * ray.inv[2];
    let t1z = (node.max[2] - ray.o[2]) * ray.inv[2];
    let tn = fmax(
        fmax(fmin(t0x, t1x), fmin(t0y, t1y)),
        fmax(fmin(t0z, t1z), 0.0),
    );
    let tf = fmin(
        fmin(fmax(t0x, t1x), fmax(t0y, t1y)),
        fmin(fmax(t0z, t1z), tmax),
    );
    if tn <= tf { tn } else { MISS }
}

/// Möller–Trumbore without culling: `(t, u, v)` when the ray meets the triangle at
/// `tmin < t < tmax` with `u, v >= 0`, `u + v <= 1` (as evaluated in f32).
fn intersect(tri: &GpuTriangle, ray: &Ray, tmin: f32, tmax: f32) -> Option<(f32, f32, f32)> {
    let p = cross(ray.d, tri.e2);
    let det = dot(tri.e1, p);
    if det.abs() < TINY_DETERMINANT {
        return None;
    }
    let inv = 1.0 / det;
    let s = sub(ray.o, tri.p0);
    let u = dot(s, p) * inv;
    // Written as the WGSL twin writes it (a range `contains` would also differ on NaN).
    #[allow(clippy::manual_range_contains)]
    if u < 0.0 || u > 1.0 {
        return None;
    }
    let q = cross(s, tri.e1);
    let v = dot(ray.d, q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = dot(tri.e2, q) * inv;
    if t > tmin && t < tmax {
        Some((t, u, v))
    } else {
        None
    }
}

/// The hit's barycentrics clamped into the triangle: `u` to `[0, 1]`, then `v` to
/// `[0, 1 - u]`.
pub fn clamp_barycentrics(u: f32, v: f32) -> (f32, f32) {
    let u = fmin(fmax(u, 0.0), 1.0);
    let v = fmin(fmax(v, 0.0), 1.0 - u);
    (u, v)
}

/// The UV at barycentrics `(u, v)`: `w·uv0 + u·uv1 + v·uv2`, `w = 1 - u - v`, left to right
/// (the baker's `uv_at`).
pub fn hit_uv(shade: &GpuShade, u: f32, v: f32) -> [f32; 2] {
    let w = 1.0 - u - v;
    [
        w * shade.uv0[0] + u * shade.uv1[0] + v * shade.uv2[0],
        w * shade.uv0[1] + u * shade.uv1[1] + v * shade.uv2[1],
    ]
}

/// `floor(x)` as an integer: the twin of `micromap::alpha::floor_to_int` for `|x| < 2^31`.
#[inline]
fn floor_to_int(x: f32) -> i32 {
    let i = x as i32;
    if (i as f32) > x { i - 1 } else { i }
}

/// Texel coordinate `i` wrapped into `0..n` by wrap code `mode` (0 repeat, 1 clamp,
/// 2 mirrored repeat): `micromap::alpha::Wrap::texel` in i32.
fn wrap_texel(i: i32, n: u32, mode: u32) -> u32 {
    let ni = n as i32;
    if i >= 0 && i < ni {
        return i as u32;
    }
    match mode {
        1 => i.clamp(0, ni - 1) as u32,
        2 => {
            let p = 2 * ni;
            let r = i % p;
            let m = if r < 0 { r + p } else { r };
            (if m >= ni { p - 1 - m } else { m }) as u32
        }
        _ => {
            let r = i % ni;
            (if r < 0 { r + ni } else { r }) as u32
        }
    }
}

/// A primary ray's closest accepted hit ([`TraceScene::primary_hit`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrimaryHit {
    /// The scene triangle (`Scene::triangles` index).
    pub scene_triangle: u32,
    /// Barycentric `u` (weight of corner 1), clamped into the triangle.
    pub u: f32,
    /// Barycentric `v` (weight of corner 2), clamped.
    pub v: f32,
    /// Distance along the ray.
    pub t: f32,
}

impl TraceScene {
    fn word(&self, at: u32) -> u32 {
        self.blob.get(at as usize).copied().unwrap_or(0)
    }

    fn alpha_texel(&self, m: &GpuMaterial, x: i32, y: i32) -> f32 {
        let i = wrap_texel(x, m.width, m.flags & 3);
        let j = wrap_texel(y, m.height, (m.flags >> MATERIAL_WRAP_BITS) & 3);
        f32::from_bits(self.word(m.alpha_offset + j * m.width + i))
    }

    /// The alpha at `uv`: the twin of `AlphaTexture::alpha_at` (`AlphaTest::alpha_at`).
    pub fn alpha_at(&self, m: &GpuMaterial, uv: [f32; 2]) -> f32 {
        if m.flags & MATERIAL_ALPHA_TEXTURE == 0 {
            return m.constant_alpha;
        }
        let w = m.width as f32;
        let h = m.height as f32;
        if m.flags & MATERIAL_BILINEAR == 0 {
            return self.alpha_texel(m, floor_to_int(uv[0] * w), floor_to_int(uv[1] * h));
        }
        let x = uv[0] * w - 0.5;
        let y = uv[1] * h - 0.5;
        let i = floor_to_int(x);
        let j = floor_to_int(y);
        let fx = x - i as f32;
        let fy = y - j as f32;
        let a00 = self.alpha_texel(m, i, j);
        let a10 = self.alpha_texel(m, i + 1, j);
        let a01 = self.alpha_texel(m, i, j + 1);
        let a11 = self.alpha_texel(m, i + 1, j + 1);
        let top = a00 + (a10 - a00) * fx;
        let bottom = a01 + (a11 - a01) * fx;
        top + (bottom - top) * fy
    }

    /// The alpha test: `alpha_at(uv) >= cutoff` (`AlphaTest::passes`).
    pub fn alpha_passes(&self, m: &GpuMaterial, uv: [f32; 2]) -> bool {
        self.alpha_at(m, uv) >= m.cutoff
    }

    /// The bitmask test: the bit of the nearest texel (or the constant alpha's test).
    pub fn bitmask_passes(&self, m: &GpuMaterial, uv: [f32; 2]) -> bool {
        if m.flags & MATERIAL_BITMASK == 0 {
            return m.constant_alpha >= m.cutoff;
        }
        let i = wrap_texel(floor_to_int(uv[0] * m.width as f32), m.width, m.flags & 3);
        let j = wrap_texel(
            floor_to_int(uv[1] * m.height as f32),
            m.height,
            (m.flags >> MATERIAL_WRAP_BITS) & 3,
        );
        let k = j * m.width + i;
        (self.word(m.bitmask_offset + k / 32) >> (k % 32)) & 1 == 1
    }

    /// Whether the method reads a 2-state micromap (`reads_two_state` in anyhit.wgsl).
    fn reads_two_state(&self) -> bool {
        self.method.micromap_format() == Some(Format::TwoState)
    }

    /// Whether the method reads a 4-state micromap (`reads_four_state`).
    fn reads_four_state(&self) -> bool {
        self.method.micromap_format() == Some(Format::FourState)
    }

    /// The 2-bit state micromap index `omm` gives the clamped barycentrics `(u, v)`:
    /// special indices directly, maps through `exact::uv2index` into the raw array (`raw2`,
    /// `raw4`) or through the succinct tree ([`TraceScene::talk_state`],
    /// [`TraceScene::level_order_state`], [`TraceScene::child_rank_state`] for the `tree*`
    /// methods). [`OMM_NONE`] reads as
    /// unknown-opaque.
    pub fn omm_state(&self, omm: i32, u: f32, v: f32) -> u32 {
        if omm == OMM_NONE {
            return 3;
        }
        if omm < 0 {
            return (-1 - omm) as u32;
        }
        // One branch per tree layout: a new layout adds its look-up here (and in anyhit.wgsl).
        if let Some(Encoding::Tree(layout)) = self.method.encoding() {
            let at = self.map_table + TREE_ENTRY_WORDS * omm as u32;
            return match layout {
                TreeLayout::Talk => self.talk_state(at, u, v),
                TreeLayout::LevelOrder => self.level_order_state(at, u, v),
                TreeLayout::ChildRank => self.child_rank_state(at, u, v),
            };
        }
        let entry = self.map_table + 2 * omm as u32; // twin reads frame.map_table
        let words = self.word(entry);
        let level_word = self.word(entry + 1);
        let level_bits = (level_word & MAP_LEVEL_MASK).min(MAX_LEVEL);
        let level = Level::new(level_bits).unwrap_or(Level::MAX);
        let index = exact::uv2index(u, v, level);
        // 2 bits a state for 4-state methods and for 4-state entries (BLEND coverage maps).
        let b = if self.reads_two_state() && level_word & MAP_FOUR_STATE == 0 {
            1
        } else {
            2
        };
        let bit = index * b;
        (self.word(words + bit / 32) >> (bit % 32)) & ((1 << b) - 1)
    }

    /// The [`GpuTreeEntry`] at word `at` of the blob (`tree_entry`).
    pub fn tree_entry(&self, at: u32) -> GpuTreeEntry {
        let w: [u32; TREE_ENTRY_WORDS as usize] = std::array::from_fn(|i| self.word(at + i as u32));
        bytemuck::cast(w)
    }

    fn section_bit(&self, base: u32, j: u32) -> u32 {
        (self.word(base + j / 32) >> (j % 32)) & 1
    }

    /// Bits `j .. j + 32` of the section at `base` (tree.wgsl's `section_window`).
    fn section_window(&self, base: u32, j: u32) -> u32 {
        let (w, s) = (j / 32, j % 32);
        let lo = self.word(base + w) >> s;
        if s == 0 {
            return lo;
        }
        lo | (self.word(base + w + 1) << (32 - s))
    }

    fn section_value(&self, base: u32, d: u32, b: u32) -> u32 {
        let bit = d * b;
        (self.word(base + bit / 32) >> (bit % 32)) & ((1 << b) - 1)
    }

    /// The talk's look-up of the tree whose entry is at word `at` (tree.wgsl's `talk_state`):
    /// the interleaved exact digits, the bitscan over preceding siblings, the leaf's value.
    pub fn talk_state(&self, at: u32, u: f32, v: f32) -> u32 {
        let e = self.tree_entry(at);
        let (_, d) = self.talk_leaf(&e, u, v);
        self.section_value(e.values, d, e.bits_per_state)
    }

    /// The leaf the talk's walk ends in, `(node bit t, value index d)`: tree.wgsl's
    /// `talk_leaf`, the walk and its bitscan as one loop, the scan 32 node bits per step
    /// (`scan32`) where 32 are left.
    fn talk_leaf(&self, e: &GpuTreeEntry, u: f32, v: f32) -> (u32, u32) {
        let level = Level::new(e.level.min(MAX_LEVEL)).unwrap_or(Level::MAX);
        let (iu, iv, inverted) = exact::cell(u, v, level);
        let iw = (!(iu.wrapping_add(iv))).wrapping_sub(inverted as u32);
        let mut remaining = level.get();
        let mut parity = 0u32;
        let tree_len = e.node_bits;
        let (mut t, mut d, mut c) = (0u32, 0u32, 0u32);
        loop {
            if t >= tree_len {
                break;
            }
            if c > 0 && t + 32 <= tree_len {
                // scan32: the bit steps below over the next 32 bits while c > 0.
                let w = self.section_window(e.nodes, t);
                let (mut z, mut n) = (0, 0);
                for j in 0..32 {
                    if c > 0 {
                        let b = (w >> j) & 1;
                        c = c + 4 * b - 1;
                        z += 1 - b;
                        n += 1;
                    }
                }
                d += z;
                t += n;
                continue;
            }
            let bit = self.section_bit(e.nodes, t);
            t += 1;
            if c > 0 {
                if bit == 1 {
                    c += 4;
                } else {
                    d += 1;
                }
                c -= 1;
            } else if bit == 0 {
                t -= 1;
                break;
            } else if remaining > 0 {
                remaining -= 1;
                let k = remaining;
                let (bu, bv, bw) = ((iu >> k) & 1, (iv >> k) & 1, (iw >> k) & 1);
                let b0 = !(bu ^ bw) & 1;
                let tt = (bu ^ bv) & b0;
                parity ^= tt;
                let b1 = ((parity ^ bu) & !b0 & 1) | tt;
                c = b0 | (b1 << 1);
            }
        }
        (t, d)
    }

    /// `rank1(q)` over a level-order tree's node bits (tree.wgsl's `level_order_rank`).
    fn level_order_rank(&self, e: &GpuTreeEntry, q: u32) -> u32 {
        let w = q / 64;
        let lo = self.word(e.nodes + 2 * w);
        let r = q % 64;
        let below = if r < 32 {
            (lo & ((1u32 << r) - 1)).count_ones()
        } else {
            let hi = self.word(e.nodes + 2 * w + 1);
            lo.count_ones() + (hi & ((1u32 << (r - 32)) - 1)).count_ones()
        };
        if e.node_bits <= 64 {
            return below;
        }
        let block = q / RankDirectory::BLOCK_BITS as u32;
        let entry_lo = self.word(e.directory + 2 * block);
        let entry_hi = self.word(e.directory + 2 * block + 1);
        let before = (entry_lo >> 24) | (entry_hi << 8);
        let j = w % 4;
        let inside = if j > 0 {
            (entry_lo >> (8 * (j - 1))) & 255
        } else {
            0
        };
        before.wrapping_add(inside).wrapping_add(below)
    }

    /// The level-order look-up of the tree whose entry is at word `at` (tree.wgsl's
    /// `level_order_state`): at most `L - k` rank steps from depth `k`.
    pub fn level_order_state(&self, at: u32, u: f32, v: f32) -> u32 {
        let e = self.tree_entry(at);
        let level = e.level.min(MAX_LEVEL);
        let b = e.bits_per_state;
        let index = exact::uv2index(u, v, Level::new(level).unwrap_or(Level::MAX));
        if e.flags & TREE_RAW != 0 {
            return self.section_value(e.values, index, b);
        }
        let full = (e.flags & TREE_FULL_MASK).min(level);
        let base = 1u32 << (2 * full);
        let mut shift = 2 * (level - full);
        let mut q = index >> shift;
        let value = loop {
            if shift == 0 {
                break q.wrapping_sub(e.ones);
            }
            let r = self.level_order_rank(&e, q);
            if self.section_bit(e.nodes, q) == 0 {
                break q.wrapping_sub(r);
            }
            shift -= 2;
            q = base
                .wrapping_add(4u32.wrapping_mul(r))
                .wrapping_add((index >> shift) & 3);
        };
        self.section_value(e.values, value, b)
    }

    /// The child-rank look-up of the tree whose entry is at word `at` (tree.wgsl's
    /// `child_rank_state`, `ChildRank::lookup_index`): a uniform map answers from `flags`;
    /// else the exact index once, the raw fallback's state, or the top record of its depth-`t`
    /// prefix and then per depth 2 bits of the index: a leaf child's state, or the record
    /// `values + 4 + R + popcount(i_0..i_{c-1})`. At most `L - t` loads; 3 (unknown-opaque)
    /// if a malformed blob would step past the deepest level.
    pub fn child_rank_state(&self, at: u32, u: f32, v: f32) -> u32 {
        let e = self.tree_entry(at);
        if e.flags & TREE_UNIFORM != 0 {
            return (e.flags >> TREE_STATE_SHIFT) & 3;
        }
        let level = e.level.min(MAX_LEVEL);
        let index = exact::uv2index(u, v, Level::new(level).unwrap_or(Level::MAX));
        if e.flags & TREE_RAW != 0 {
            return self.section_value(e.values, index, e.bits_per_state);
        }
        let top = e.node_bits.min(level);
        let mut shift = 2 * (level - top);
        let mut rec = self.word(e.nodes.wrapping_add(index >> shift));
        while shift > 0 {
            shift -= 2;
            let c = (index >> shift) & 3;
            if (rec >> c) & 1 == 0 {
                return (rec >> (child_rank::LEAF_SHIFT + 2 * c)) & 3;
            }
            let before = rec & ((1 << c) - 1);
            let child = (child_rank::UNIFORM_RECORDS as u32)
                .wrapping_add(rec >> child_rank::RANK_SHIFT)
                .wrapping_add((child_rank::POPCOUNT3 >> (4 * before)) & 0xf);
            rec = self.word(e.values.wrapping_add(child));
        }
        3
    }

    /// The any-hit code of a candidate hit on `MASK` triangle `k`: whether the hit stands.
    fn any_hit(&self, k: usize, u: f32, v: f32, c: &mut Tally) -> bool {
        let shade = &self.shades[k];
        let Some(m) = self.materials.get(shade.material as usize) else {
            return true;
        };
        let (u, v) = clamp_barycentrics(u, v);
        c.counters.any_hits += 1;
        let mut skip = SKIP_TESTED;
        let pass = if self.method == Method::Texture {
            c.counters.texture_tests += 1;
            self.alpha_passes(m, hit_uv(shade, u, v))
        } else if self.method == Method::Bitmask {
            c.counters.texture_tests += 1;
            self.bitmask_passes(m, hit_uv(shade, u, v))
        } else if self.reads_two_state() {
            skip = SKIP_TRANSPARENT;
            self.omm_state(shade.omm, u, v) & 1 == 1
        } else if self.reads_four_state() {
            let state = self.omm_state(shade.omm, u, v);
            if state < 2 {
                skip = SKIP_TRANSPARENT;
                state == 1
            } else {
                c.counters.fallbacks += 1;
                c.counters.texture_tests += 1;
                self.alpha_passes(m, hit_uv(shade, u, v))
            }
        } else {
            true
        };
        if !pass {
            c.skipped |= skip;
        }
        pass
    }

    /// Whether a layered surface's coverage is its alpha: a `BLEND` triangle under `blend`.
    fn blends(&self, flags: u32) -> bool {
        self.effects.has(EFFECT_BLEND) && flags & TRIANGLE_BLEND != 0
    }

    /// How much of a layered surface (material `m`, triangle flags `flags`) covers at `uv`:
    /// its alpha, clamped to `[0, 1]`, where it [blends](Self::blends), else 1
    /// (anyhit.wgsl's `layer_alpha`).
    fn layer_alpha(&self, m: &GpuMaterial, flags: u32, uv: [f32; 2]) -> f32 {
        if self.blends(flags) {
            return fmin(fmax(self.alpha_at(m, uv), 0.0), 1.0);
        }
        1.0
    }

    /// The share of light that passes a layered surface of coverage `a` per channel:
    /// `(1 - a) + (a·τ)·(albedo·tint)`, `τ` the transmission under `transmission` (else 0)
    /// (`layer_pass`).
    fn layer_pass(&self, m: &GpuMaterial, flags: u32, a: f32, albedo: V3) -> V3 {
        let tau = self.layer_transmission(m, flags);
        let s = a * tau;
        let open = 1.0 - a;
        [
            open + s * (albedo[0] * m.tint[0]),
            open + s * (albedo[1] * m.tint[1]),
            open + s * (albedo[2] * m.tint[2]),
        ]
    }

    /// The weight of a layered surface's own shading: `a·(1 - τ)` (`layer_weight`).
    fn layer_weight(&self, m: &GpuMaterial, flags: u32, a: f32) -> f32 {
        a * (1.0 - self.layer_transmission(m, flags))
    }

    /// The transmission factor of a layered surface under `transmission`, else 0
    /// (`layer_transmission`).
    fn layer_transmission(&self, m: &GpuMaterial, flags: u32) -> f32 {
        if self.effects.has(EFFECT_TRANSMISSION) && flags & TRIANGLE_TRANSMIT != 0 {
            m.transmission
        } else {
            0.0
        }
    }

    /// The any-hit of a candidate on a layered triangle `k` (anyhit.wgsl's `layer_hit`): a
    /// primary ray keeps it where it covers at all (`a > 0`; an uncovered point is skipped
    /// like a transparent one); a shadow ray multiplies its transmittance by what the surface
    /// passes and goes on, unless nothing passes.
    fn layer_hit(
        &self,
        frame: &GpuFrame,
        k: usize,
        u: f32,
        v: f32,
        shadow: bool,
        c: &mut Tally,
    ) -> bool {
        let shade = &self.shades[k];
        let m = self
            .materials
            .get(shade.material as usize)
            .copied()
            .unwrap_or_default();
        let flags = self.geometry.triangles[k].flags;
        let (u, v) = clamp_barycentrics(u, v);
        c.counters.any_hits += 1;
        c.counters.layer_any_hits += 1;
        let uv = hit_uv(shade, u, v);
        // A blended triangle's coverage map, where the method reads 4-state maps, knows
        // where the alpha is exactly 0 or 1: no texture read there.
        let mut known = None;
        if self.blends(flags) {
            if self.method.micromap_format().is_some() && shade.omm != OMM_NONE {
                let state = self.omm_state(shade.omm, u, v);
                if state < 2 {
                    c.counters.layer_known += 1;
                    known = Some(state as f32);
                }
            }
            if known.is_none() && m.flags & MATERIAL_ALPHA_TEXTURE != 0 {
                c.counters.texture_tests += 1;
            }
        }
        let a = known.unwrap_or_else(|| self.layer_alpha(&m, flags, uv));
        if !shadow {
            if a <= 0.0 {
                c.skipped |= if known.is_some() {
                    SKIP_TRANSPARENT
                } else {
                    SKIP_TESTED
                };
                return false;
            }
            return true;
        }
        let p = self.layer_pass(&m, flags, a, self.albedo(frame, &m, uv));
        c.shadow = [c.shadow[0] * p[0], c.shadow[1] * p[1], c.shadow[2] * p[2]];
        fmax(fmax(c.shadow[0], c.shadow[1]), c.shadow[2]) <= 0.0
    }

    /// Whether a candidate hit on triangle `k` stands (anyhit.wgsl's `candidate`): the
    /// method's any-hit on `MASK` triangles under `alpha-test`, then the layered any-hit on
    /// triangles whose layers the effects simulate; every other hit stands.
    fn candidate(
        &self,
        frame: &GpuFrame,
        k: usize,
        u: f32,
        v: f32,
        shadow: bool,
        c: &mut Tally,
    ) -> bool {
        let flags = self.geometry.triangles[k].flags;
        let mut accept = true;
        if flags & TRIANGLE_MASKED != 0
            && self.method != Method::Opaque
            && self.effects.has(EFFECT_ALPHA_TEST)
        {
            accept = self.any_hit(k, u, v, c);
        }
        if accept && flags & self.effects.layered_flags() != 0 {
            accept = self.layer_hit(frame, k, u, v, shadow, c);
        }
        accept
    }

    /// Closest hit (or, for `shadow`, any accepted hit) within `(tmin, tmax)`:
    /// `(t, u, v, k)` with `k` the triangle's position.
    fn trace(
        &self,
        frame: &GpuFrame,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        shadow: bool,
        c: &mut Tally,
    ) -> Option<(f32, f32, f32, usize)> {
        c.counters.rays += 1;
        let mut best: Option<(f32, f32, f32, usize)> = None;
        let mut t_best = tmax;
        if box_entry(&self.geometry.nodes[0], ray, t_best) == MISS {
            return None;
        }
        let mut stack = [0u32; STACK_SIZE];
        let mut stack_t = [0f32; STACK_SIZE];
        let mut sp = 0usize;
        let mut node = 0usize;
        loop {
            let n = &self.geometry.nodes[node];
            if n.count > 0 {
                for k in n.first as usize..(n.first + n.count) as usize {
                    let tri = &self.geometry.triangles[k];
                    if let Some((t, u, v)) = intersect(tri, ray, tmin, t_best)
                        && self.candidate(frame, k, u, v, shadow, c)
                    {
                        t_best = t;
                        best = Some((t, u, v, k));
                        if shadow {
                            return best;
                        }
                    }
                }
            } else {
                let l = n.first as usize;
                let tl = box_entry(&self.geometry.nodes[l], ray, t_best);
                let tr = box_entry(&self.geometry.nodes[l + 1], ray, t_best);
                if tl != MISS && tr != MISS {
                    let (near, far, t_far) = if tr < tl {
                        (l + 1, l, tl)
                    } else {
                        (l, l + 1, tr)
                    };
                    if sp < STACK_SIZE {
                        stack[sp] = far as u32;
                        stack_t[sp] = t_far;
                        sp += 1;
                    }
                    node = near;
                    continue;
                } else if tl != MISS {
                    node = l;
                    continue;
                } else if tr != MISS {
                    node = l + 1;
                    continue;
                }
            }
            // Pop the next node still in front of the best hit.
            loop {
                if sp == 0 {
                    return best;
                }
                sp -= 1;
                if stack_t[sp] <= t_best {
                    node = stack[sp] as usize;
                    break;
                }
            }
        }
    }

    /// Linear colour of texel `uv` of material `m`'s colour texture (nearest), or white.
    fn albedo(&self, frame: &GpuFrame, m: &GpuMaterial, uv: [f32; 2]) -> V3 {
        if m.flags & MATERIAL_COLOR_TEXTURE == 0 {
            return [m.base_color[0], m.base_color[1], m.base_color[2]];
        }
        let i = wrap_texel(floor_to_int(uv[0] * m.width as f32), m.width, m.flags & 3);
        let j = wrap_texel(
            floor_to_int(uv[1] * m.height as f32),
            m.height,
            (m.flags >> MATERIAL_WRAP_BITS) & 3,
        );
        let texel = self.word(m.color_offset + j * m.width + i);
        let lut =
            |shift: u32| f32::from_bits(self.word(frame.srgb_to_linear + ((texel >> shift) & 255)));
        [
            m.base_color[0] * lut(0),
            m.base_color[1] * lut(8),
            m.base_color[2] * lut(16),
        ]
    }

    fn encode(&self, frame: &GpuFrame, c: f32) -> u32 {
        let x = fmin(fmax(c, 0.0), 1.0);
        self.word(frame.linear_to_srgb + (x * 4095.0 + 0.5) as u32)
    }

    /// The overlay colour of a primary ray's outcome (shade.wgsl's `overlay_color`,
    /// [`OVERLAY_STATES`]).
    fn overlay_color(&self, hit: Option<(f32, f32, f32, usize)>, skipped: u32) -> V3 {
        let mut c = OVERLAY_MISS;
        if let Some((_, u, v, k)) = hit {
            c = OVERLAY_GEOMETRY;
            let flags = self.geometry.triangles[k].flags;
            if flags & TRIANGLE_MASKED != 0
                && self.method != Method::Opaque
                && self.effects.has(EFFECT_ALPHA_TEST)
            {
                let (u, v) = clamp_barycentrics(u, v);
                if self.reads_two_state() || self.reads_four_state() {
                    let state = self.omm_state(self.shades[k].omm, u, v);
                    c = if self.reads_two_state() || state < 2 {
                        OVERLAY_KNOWN_OPAQUE
                    } else {
                        OVERLAY_FALLBACK
                    };
                } else {
                    c = OVERLAY_TESTED;
                }
            } else if self.blends(flags) {
                // A blended hit: what its coverage map knew, or that the texture was read.
                let shade = &self.shades[k];
                let (u, v) = clamp_barycentrics(u, v);
                let textured = self
                    .materials
                    .get(shade.material as usize)
                    .is_some_and(|m| m.flags & MATERIAL_ALPHA_TEXTURE != 0);
                if self.method.micromap_format().is_some() && shade.omm != OMM_NONE {
                    c = if self.omm_state(shade.omm, u, v) < 2 {
                        OVERLAY_KNOWN_OPAQUE
                    } else {
                        OVERLAY_FALLBACK
                    };
                } else if textured {
                    c = OVERLAY_TESTED;
                }
            }
        }
        if skipped & SKIP_TRANSPARENT != 0 {
            c = mix_half(c, OVERLAY_SKIPPED_TRANSPARENT);
        }
        if skipped & SKIP_TESTED != 0 {
            c = mix_half(c, OVERLAY_SKIPPED_TESTED);
        }
        c
    }

    /// The packed sRGB8 value of linear `rgb` through the frame's table, opaque alpha: the
    /// colours the tracers write (tests compare overlay images with the palette this way).
    pub fn encode_rgb(&self, frame: &GpuFrame, rgb: [f32; 3]) -> u32 {
        let r = self.encode(frame, rgb[0]);
        let g = self.encode(frame, rgb[1]);
        let b = self.encode(frame, rgb[2]);
        r | (g << 8) | (b << 16) | (255 << 24)
    }

    /// The packed RGBA8 colour (red in the low byte) of pixel `(x, y)`; `frame.overlay`
    /// picks the shaded image or the any-hit overlay ([`OVERLAY_STATES`]).
    pub fn pixel(&self, frame: &GpuFrame, x: u32, y: u32, counters: &mut Counters) -> u32 {
        let mut tally = Tally::new(*counters);
        let rgba = self.pixel_tally(frame, x, y, &mut tally);
        *counters = tally.counters;
        rgba
    }

    /// The direction of pixel `(x, y)`'s primary ray (through the pixel centre).
    fn primary_direction(frame: &GpuFrame, x: u32, y: u32) -> V3 {
        let fx = x as f32 + 0.5;
        let fy = y as f32 + 0.5;
        [
            frame.corner[0] + frame.du[0] * fx + frame.dv[0] * fy,
            frame.corner[1] + frame.du[1] * fx + frame.dv[1] * fy,
            frame.corner[2] + frame.du[2] * fx + frame.dv[2] * fy,
        ]
    }

    /// What pixel `(x, y)`'s primary ray hits, with this scene's method deciding every
    /// `MASK` candidate: the same traversal and any-hit as [`TraceScene::pixel`], so the
    /// triangle is the one the image shows there (the shaded image and the overlay trace the
    /// same primary ray). Barycentrics are clamped as the shading clamps them.
    pub fn primary_hit(&self, frame: &GpuFrame, x: u32, y: u32) -> Option<PrimaryHit> {
        let ray = make_ray(frame.origin, Self::primary_direction(frame, x, y));
        let mut tally = Tally::new(Counters::default());
        self.trace(frame, &ray, 0.0, MISS, false, &mut tally)
            .map(|(t, u, v, k)| {
                let (u, v) = clamp_barycentrics(u, v);
                PrimaryHit {
                    scene_triangle: self.geometry.triangles[k].scene_triangle,
                    u,
                    v,
                    t,
                }
            })
    }

    /// The lit colour of hit `(t, u, v, k)` of `ray` (direction `d`): albedo × (ambient +
    /// the sun where its shadow ray gets through, times what that ray still carries)
    /// (shade.wgsl's `shade_hit`). Also gives the material and the albedo.
    fn shade_hit(
        &self,
        frame: &GpuFrame,
        ray: &Ray,
        d: V3,
        (t, u, v, k): (f32, f32, f32, usize),
        c: &mut Tally,
    ) -> (V3, GpuMaterial, V3) {
        let shade = &self.shades[k];
        let m = self
            .materials
            .get(shade.material as usize)
            .copied()
            .unwrap_or_default();
        let (u, v) = clamp_barycentrics(u, v);
        let albedo = self.albedo(frame, &m, hit_uv(shade, u, v));
        let mut n = shade.normal;
        if dot(n, d) > 0.0 {
            n = [-n[0], -n[1], -n[2]];
        }
        let mut light = [frame.ambient; 3];
        if self.effects.has(EFFECT_LIGHTS) {
            light = self.punctual_lights(frame, ray, d, t, n, light, c);
            return (
                [
                    albedo[0] * light[0],
                    albedo[1] * light[1],
                    albedo[2] * light[2],
                ],
                m,
                albedo,
            );
        }
        let ndotl = dot(n, frame.to_sun);
        if ndotl > 0.0 {
            let p = [
                ray.o[0] + d[0] * t + n[0] * frame.ray_offset,
                ray.o[1] + d[1] * t + n[1] * frame.ray_offset,
                ray.o[2] + d[2] * t + n[2] * frame.ray_offset,
            ];
            let shadow = make_ray(p, frame.to_sun);
            c.shadow = [1.0; 3];
            if self.trace(frame, &shadow, 0.0, MISS, true, c).is_none() {
                let sun = frame.sun_strength * ndotl;
                light = [
                    light[0] + sun * c.shadow[0],
                    light[1] + sun * c.shadow[1],
                    light[2] + sun * c.shadow[2],
                ];
            }
        }
        (
            [
                albedo[0] * light[0],
                albedo[1] * light[1],
                albedo[2] * light[2],
            ],
            m,
            albedo,
        )
    }

    /// `light` plus what every light of the frame's table adds at the hit `t` along `ray`
    /// (direction `d`) with normal `n`, a shadow ray each (shade.wgsl's `punctual_lights`;
    /// the model is [`super::lights`]'s).
    #[allow(clippy::too_many_arguments)]
    fn punctual_lights(
        &self,
        frame: &GpuFrame,
        ray: &Ray,
        d: V3,
        t: f32,
        n: V3,
        mut light: V3,
        c: &mut Tally,
    ) -> V3 {
        let x = [
            ray.o[0] + d[0] * t,
            ray.o[1] + d[1] * t,
            ray.o[2] + d[2] * t,
        ];
        let p = [
            x[0] + n[0] * frame.ray_offset,
            x[1] + n[1] * frame.ray_offset,
            x[2] + n[2] * frame.ray_offset,
        ];
        let f = |w: u32| f32::from_bits(self.word(w));
        for i in 0..frame.light_count {
            let base = frame.lights + LIGHT_WORDS * i;
            let kind = self.word(base + 3);
            let lp = [f(base), f(base + 1), f(base + 2)];
            let color = [f(base + 4), f(base + 5), f(base + 6)];
            let range = f(base + 7);
            let dir = [f(base + 8), f(base + 9), f(base + 10)];
            let (scale, offset) = (f(base + 11), f(base + 12));
            let mut l = lp;
            let mut dist = MISS;
            let mut atten = 1.0f32;
            if kind != LIGHT_DIRECTIONAL {
                let v = sub(lp, x);
                let d2 = dot(v, v);
                if d2 > 0.0 {
                    dist = d2.sqrt();
                    l = [v[0] / dist, v[1] / dist, v[2] / dist];
                    atten = 1.0 / d2;
                    if range > 0.0 {
                        let q = dist / range;
                        let q2 = q * q;
                        atten *= fmin(fmax(1.0 - q2 * q2, 0.0), 1.0);
                    }
                    if kind == LIGHT_SPOT {
                        let cd = -dot(dir, l);
                        let s = fmin(fmax(cd * scale + offset, 0.0), 1.0);
                        atten *= s * s;
                    }
                } else {
                    atten = 0.0;
                }
            }
            let ndotl = dot(n, l);
            if ndotl > 0.0 && atten > 0.0 {
                let shadow = make_ray(p, l);
                c.shadow = [1.0; 3];
                if self.trace(frame, &shadow, 0.0, dist, true, c).is_none() {
                    let k = atten * ndotl;
                    light = [
                        light[0] + color[0] * k * c.shadow[0],
                        light[1] + color[1] * k * c.shadow[1],
                        light[2] + color[2] * k * c.shadow[2],
                    ];
                }
            }
        }
        light
    }

    /// The shaded colour of primary ray `d` (shade.wgsl's `radiance`): front to back, each
    /// layered surface adds its shading weighted by `a·(1 - τ)` times what still passes, and
    /// the ray goes on behind it (`tmin` = its `t` plus [`LAYER_GAP`] of it, the same origin)
    /// with what it passes; an
    /// opaque surface, the sky or the ground ends it, as does the [`MAX_LAYERS`]-th layer's
    /// successor (shaded as opaque) or a pass below [`COVERED`] on every channel.
    fn radiance(
        &self,
        frame: &GpuFrame,
        ray: &Ray,
        d: V3,
        first: Option<(f32, f32, f32, usize)>,
        c: &mut Tally,
    ) -> V3 {
        let mut color = [0.0f32; 3];
        let mut through = [1.0f32; 3];
        let mut hit = first;
        let mut layers = 0u32;
        loop {
            let Some(h) = hit else {
                let bg = if d[1] >= 0.0 { frame.sky } else { frame.ground };
                return [
                    color[0] + through[0] * bg[0],
                    color[1] + through[1] * bg[1],
                    color[2] + through[2] * bg[2],
                ];
            };
            let (surface, m, albedo) = self.shade_hit(frame, ray, d, h, c);
            let flags = self.geometry.triangles[h.3].flags;
            if flags & self.effects.layered_flags() == 0 || layers == MAX_LAYERS {
                return [
                    color[0] + through[0] * surface[0],
                    color[1] + through[1] * surface[1],
                    color[2] + through[2] * surface[2],
                ];
            }
            layers += 1;
            c.counters.layers += 1;
            let shade = &self.shades[h.3];
            let (u, v) = clamp_barycentrics(h.1, h.2);
            let a = self.layer_alpha(&m, flags, hit_uv(shade, u, v));
            let w = self.layer_weight(&m, flags, a);
            color = [
                color[0] + through[0] * (w * surface[0]),
                color[1] + through[1] * (w * surface[1]),
                color[2] + through[2] * (w * surface[2]),
            ];
            let p = self.layer_pass(&m, flags, a, albedo);
            through = [through[0] * p[0], through[1] * p[1], through[2] * p[2]];
            if fmax(fmax(through[0], through[1]), through[2]) < COVERED {
                return color;
            }
            hit = self.trace(frame, ray, h.0 + h.0 * LAYER_GAP, MISS, false, c);
        }
    }

    fn pixel_tally(&self, frame: &GpuFrame, x: u32, y: u32, c: &mut Tally) -> u32 {
        let d = Self::primary_direction(frame, x, y);
        let ray = make_ray(frame.origin, d);
        c.skipped = 0;
        let hit = self.trace(frame, &ray, 0.0, MISS, false, c);
        if frame.overlay == OVERLAY_TRIANGLES {
            return hit.map_or(0, |(_, _, _, k)| {
                self.geometry.triangles[k].scene_triangle + 1
            });
        }
        let color = if frame.overlay == OVERLAY_STATES {
            self.overlay_color(hit, c.skipped)
        } else {
            self.radiance(frame, &ray, d, hit, c)
        };
        let r = self.encode(frame, color[0]);
        let g = self.encode(frame, color[1]);
        let b = self.encode(frame, color[2]);
        r | (g << 8) | (b << 16) | (255 << 24)
    }

    /// Renders a whole frame on the CPU: `width · height` packed RGBA8 pixels, row 0 at the
    /// top, and the frame's counters.
    pub fn render_cpu(&self, frame: &GpuFrame) -> (Vec<u32>, Counters) {
        let rows: Vec<(Vec<u32>, Counters)> = (0..frame.height)
            .into_par_iter()
            .map(|y| {
                let mut c = Counters::default();
                let row = (0..frame.width)
                    .map(|x| self.pixel(frame, x, y, &mut c))
                    .collect();
                (row, c)
            })
            .collect();
        let mut total = Counters::default();
        let mut pixels = Vec::with_capacity((frame.width * frame.height) as usize);
        for (row, c) in rows {
            pixels.extend(row);
            total.rays += c.rays;
            total.any_hits += c.any_hits;
            total.fallbacks += c.fallbacks;
            total.texture_tests += c.texture_tests;
            total.layers += c.layers;
            total.layer_any_hits += c.layer_any_hits;
            total.layer_known += c.layer_known;
        }
        (pixels, total)
    }
}
