// common/mesh_pull.wgsl - vertex pulling of the runtime passes: world-space
// triangle corners straight from the mesh's storage buffers.
//
// Concatenated after runtime_types.wgsl into the runtime G-buffer and volume
// modules (see shaders/src/lib.rs), the one copy of rt_world_corner. It reads
// module-scope bindings that each of those modules declares itself:
// `inst: Instance` (group 1), `mesh_positions: array<vec4<f32>>` and
// `mesh_indices: array<u32>` (group 2, bindings 0 and 1). No entry points.

// Corner `k` of triangle `t`, object -> world by the instance's model matrix.
fn rt_world_corner(t: u32, k: u32) -> vec3<f32> {
    let i = mesh_indices[3u * t + k];
    return (inst.model * vec4<f32>(mesh_positions[i].xyz, 1.0)).xyz;
}
