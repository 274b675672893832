// Parity probe: runs uv2index_exact (index.wgsl) over a point list.
// points: 4 words per point (u bits, v bits, level, unused); indices: one word per point.

@group(0) @binding(0) var<storage, read> points: array<vec4<u32>>;
@group(0) @binding(1) var<storage, read_write> indices: array<u32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&points)) {
        return;
    }
    let p = points[i];
    indices[i] = uv2index_exact(bitcast<f32>(p.x), bitcast<f32>(p.y), p.z);
}
