// Parity probe: runs alpha_at / alpha_passes (alpha.wgsl) over (material, uv) samples.
// samples: 4 words each (u bits, v bits, material, unused);
// results: 2 words each (the alpha's f32 bits, 1 when the test passes).

@group(1) @binding(0) var<storage, read> samples: array<vec4<u32>>;
@group(1) @binding(1) var<storage, read_write> results: array<u32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&samples)) {
        return;
    }
    let s = samples[i];
    let m = materials[s.z];
    let uv = vec2<f32>(bitcast<f32>(s.x), bitcast<f32>(s.y));
    results[2u * i] = bitcast<u32>(alpha_at(m, uv));
    results[2u * i + 1u] = select(0u, 1u, alpha_passes(m, uv));
}
