// Parity probe: runs the succinct-tree look-ups (tree.wgsl) over queries on an uploaded
// scene built for a tree method. queries: 4 words each (u bits, v bits, micromap index,
// kind: tree.wgsl's tree_state); states: one word each (the 2-bit state, or the talk's
// leaf position).

@group(1) @binding(0) var<storage, read> queries: array<vec4<u32>>;
@group(1) @binding(1) var<storage, read_write> states: array<u32>;
@group(1) @binding(2) var<uniform> table: vec4<u32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= arrayLength(&queries)) {
        return;
    }
    let q = queries[i];
    let at = table.x + TREE_ENTRY_WORDS * q.z;
    states[i] = tree_state(at, q.w, bitcast<f32>(q.x), bitcast<f32>(q.y));
}
