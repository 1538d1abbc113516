// runtime_volume.wgsl - inter-object AOV pass of the aobake-runtime compositor
// (thesis 3.1.1 step 3, 3.1.3, 3.8; spec 4 and 7.3-7.5).
//
// Appended after common/occlusion.wgsl, runtime_types.wgsl,
// common/mesh_pull.wgsl (rt_world_corner) and common/prism.wgsl
// (rt_prism_corner, RT_PRISM_INDICES). Every occluder
// triangle's ambient occlusion volume (the UNCLAMPED mitered prism of spec 4
// over the offset triangle q_i = p_i - offset n_P, whose extent is exactly the
// region where g_P > 0; |e_i| is capped at extension_cap * delta so needle
// corners stay finite) is rasterised with its back faces (spec 7.4 option B:
// cull front faces, depth GreaterEqual, read-only depth-stencil). The fragment
// reads the receiver's world position and geometric normal from the G-buffer
// and outputs aov_occlusion(..) = sat(g_P AO_P), the very function the baker
// evaluates, additively blended into the AO accumulator.
//
// Two ways to get the prism (both give the same image):
// * vs_volume_precomputed: 6 object-space prism vertices per triangle built on
//   the CPU (runtime/src/volumes.rs with shaders/src/prism.rs, thesis 3.8), indexed with 24 indices;
// * vs_volume_pulled: draw(0..24, 0..triangles); the vertex shader rebuilds
//   the prism from the current (possibly deformed) triangle (spec 4.8 c).
//
// | group | binding | resource                              | entry points        |
// |-------|---------|---------------------------------------|---------------------|
// | 0     | 0       | uniform Frame                         | all                 |
// | 0     | 1       | texture_2d<f32> G-buffer position     | fs_*                |
// | 0     | 2       | texture_2d<f32> G-buffer normal       | fs_*                |
// | 1     | 0       | uniform Instance (dynamic offset)     | all                 |
// | 2     | 0       | storage array<vec4<f32>> positions    | vs_volume_pulled, fs_volume |
// | 2     | 1       | storage array<u32> indices            | vs_volume_pulled, fs_volume |
// Vertex buffer of vs_volume_precomputed: location 0 = vec3 object-space
// prism vertex, location 1 = u32 triangle index.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var gbuf_position: texture_2d<f32>;
@group(0) @binding(2) var gbuf_normal: texture_2d<f32>;
@group(1) @binding(0) var<uniform> inst: Instance;
@group(2) @binding(0) var<storage, read> mesh_positions: array<vec4<f32>>;
@group(2) @binding(1) var<storage, read> mesh_indices: array<u32>;

struct VolumeVertex {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) triangle: u32,
}

@vertex
fn vs_volume_precomputed(@location(0) position: vec3<f32>, @location(1) triangle: u32) -> VolumeVertex {
    var out: VolumeVertex;
    out.clip = frame.view_proj * (inst.model * vec4<f32>(position, 1.0));
    out.triangle = triangle;
    return out;
}

@vertex
fn vs_volume_pulled(@builtin(vertex_index) vi: u32, @builtin(instance_index) triangle: u32) -> VolumeVertex {
    let corner = RT_PRISM_INDICES[vi];
    let p0 = rt_world_corner(triangle, 0u);
    let p1 = rt_world_corner(triangle, 1u);
    let p2 = rt_world_corner(triangle, 2u);
    let v = rt_prism_corner(p0, p1, p2, frame.max_distance, frame.params.offset, frame.extension_cap, corner);
    var out: VolumeVertex;
    out.clip = frame.view_proj * vec4<f32>(v, 1.0);
    out.triangle = triangle;
    return out;
}

// Pipeline constant: sum the hard-cut term (common/hardcut.wgsl) instead of
// McGuire's g_P (RuntimeOptions::falloff); false by default.
override hard_cut: bool = false;

// Early depth and stencil tests are forced (naga's `early_depth_test`,
// SPIR-V EarlyFragmentTests): the stencil id test must reject fragments
// before the shader runs, which is where the culling gain comes from (spec
// 7.3). The shader writes no depth, so this changes no result.
@fragment
@early_depth_test(force)
fn fs_volume(v: VolumeVertex) -> @location(0) vec4<f32> {
    let texel = vec2<i32>(v.clip.xy);
    let x = textureLoad(gbuf_position, texel, 0);
    if x.w <= 0.0 {
        discard;
    }
    let n = normalize(textureLoad(gbuf_normal, texel, 0).xyz);
    let p0 = rt_world_corner(v.triangle, 0u);
    let p1 = rt_world_corner(v.triangle, 1u);
    let p2 = rt_world_corner(v.triangle, 2u);
    var ao: f32;
    if hard_cut {
        ao = aov_hardcut_occlusion(x.xyz, n, p0, p1, p2, frame.params);
    } else {
        ao = aov_occlusion(x.xyz, n, p0, p1, p2, frame.params);
    }
    return vec4<f32>(ao, 0.0, 0.0, 0.0);
}

// Debug overdraw: every volume fragment that passes depth and stencil adds 1.
@fragment
@early_depth_test(force)
fn fs_overdraw(v: VolumeVertex) -> @location(0) vec4<f32> {
    return vec4<f32>(1.0, 0.0, 0.0, 0.0);
}
