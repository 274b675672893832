// Barycentric point -> micro-triangle index along the bird curve: the WGSL twin of
// `micromap::index::exact::uv2index` (quantize as the Vulkan reference code, decide the
// upright/inverted half exactly, then the bit interleave of `cell_to_index`). Pure functions.

fn spread_even_bits(x0: u32) -> u32 {
    var x = x0;
    x = (x | (x << 8u)) & 0x00ff00ffu;
    x = (x | (x << 4u)) & 0x0f0f0f0fu;
    x = (x | (x << 2u)) & 0x33333333u;
    x = (x | (x << 1u)) & 0x55555555u;
    return x;
}

fn prefix_xor(x0: u32) -> u32 {
    var x = x0;
    x ^= x >> 1u;
    x ^= x >> 2u;
    x ^= x >> 4u;
    x ^= x >> 8u;
    return x;
}

// The exact rule's micro-triangle as (iu, iv, iw): the grid cell and the third coordinate
// `iw = !(iu + iv)`, minus one for an inverted micro-triangle (`exact::cell`, as the
// interleaved stepper of tree.wgsl reads it). `level` in 0..=12.
fn exact_cell(u: f32, v: f32, level: u32) -> vec3<u32> {
    let n = 1u << level;
    let uc = clamp(u, 0.0, 1.0);
    let vc = clamp(v, 0.0, 1.0);
    let fu = uc * f32(n);
    let fv = vc * f32(n);
    var iu = u32(fu);
    var iv = u32(fv);
    let uf = fu - f32(iu);
    let vf = fv - f32(iv);
    iu = min(iu, n - 1u);
    iv = min(iv, n - 1u);
    let iuv = iu + iv;
    if (iuv >= n) {
        iu -= iuv - n + 1u;
    }
    // exact::fractions_reach_one: uf + vf >= 1 without rounding.
    let hi = max(uf, vf);
    let lo = min(uf, vf);
    let inverted = hi >= 0.5 && lo >= 1.0 - hi && iuv < n - 1u;
    var iw = ~(iu + iv);
    if (inverted) {
        iw = iw - 1u;
    }
    return vec3<u32>(iu, iv, iw);
}

// `level` in 0..=12; never out of range for finite input.
fn uv2index_exact(u: f32, v: f32, level: u32) -> u32 {
    let c = exact_cell(u, v, level);
    let mask = (1u << level) - 1u;
    let b0 = ~(c.x ^ c.z) & mask;
    let t = (c.x ^ c.y) & b0;
    let f = prefix_xor(t);
    let b1 = ((f ^ c.x) & ~b0) | t;
    return spread_even_bits(b0) | (spread_even_bits(b1) << 1u);
}
