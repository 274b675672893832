// The alpha test: the WGSL twin of `micromap::alpha::AlphaTexture::alpha_at` and
// `AlphaTest::passes` (and of `trace::cpu`'s `alpha_at`, `bitmask_passes`), the same f32
// operations in the same order. Texels come from the blob (scene.wgsl), the f32 alphas
// premultiplied by the material's factor. Texel coordinates must stay within +-2^31.

fn floor_to_int(x: f32) -> i32 {
    let i = i32(x);
    return select(i, i - 1, f32(i) > x);
}

// Wrap code: 0 repeat, 1 clamp to edge, 2 mirrored repeat (`Wrap::texel`).
fn wrap_texel(i: i32, n: u32, mode: u32) -> u32 {
    let ni = i32(n);
    if (i >= 0 && i < ni) {
        return u32(i);
    }
    if (mode == 1u) {
        return u32(clamp(i, 0, ni - 1));
    }
    if (mode == 2u) {
        let p = 2 * ni;
        let r = i % p;
        let m = select(r, r + p, r < 0);
        return u32(select(m, p - 1 - m, m >= ni));
    }
    let r = i % ni;
    return u32(select(r, r + ni, r < 0));
}

fn alpha_texel(m: Material, x: i32, y: i32) -> f32 {
    let i = wrap_texel(x, m.width, m.flags & 3u);
    let j = wrap_texel(y, m.height, (m.flags >> MATERIAL_WRAP_BITS) & 3u);
    return bitcast<f32>(blob_word(m.alpha_offset + j * m.width + i));
}

fn alpha_at(m: Material, uv: vec2<f32>) -> f32 {
    if ((m.flags & MATERIAL_ALPHA_TEXTURE) == 0u) {
        return m.constant_alpha;
    }
    let w = f32(m.width);
    let h = f32(m.height);
    if ((m.flags & MATERIAL_BILINEAR) == 0u) {
        return alpha_texel(m, floor_to_int(uv.x * w), floor_to_int(uv.y * h));
    }
    let x = uv.x * w - 0.5;
    let y = uv.y * h - 0.5;
    let i = floor_to_int(x);
    let j = floor_to_int(y);
    let fx = x - f32(i);
    let fy = y - f32(j);
    let a00 = alpha_texel(m, i, j);
    let a10 = alpha_texel(m, i + 1, j);
    let a01 = alpha_texel(m, i, j + 1);
    let a11 = alpha_texel(m, i + 1, j + 1);
    let top = a00 + (a10 - a00) * fx;
    let bottom = a01 + (a11 - a01) * fx;
    return top + (bottom - top) * fy;
}

fn alpha_passes(m: Material, uv: vec2<f32>) -> bool {
    return alpha_at(m, uv) >= m.cutoff;
}

// One bit per texel (alpha >= cutoff), nearest texel, the material's wrap.
fn bitmask_passes(m: Material, uv: vec2<f32>) -> bool {
    if ((m.flags & MATERIAL_BITMASK) == 0u) {
        return m.constant_alpha >= m.cutoff;
    }
    let i = wrap_texel(floor_to_int(uv.x * f32(m.width)), m.width, m.flags & 3u);
    let j = wrap_texel(floor_to_int(uv.y * f32(m.height)), m.height, (m.flags >> MATERIAL_WRAP_BITS) & 3u);
    let k = j * m.width + i;
    return ((blob_word(m.bitmask_offset + k / 32u) >> (k % 32u)) & 1u) == 1u;
}
