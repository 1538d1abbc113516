// runtime_gbuffer.wgsl - G-buffer pass of the aobake-runtime compositor
// (thesis 3.1.1 step 1-2, spec 7.2): world position + linear view depth,
// geometric face normal (what the baker uses as receiver normal), shading
// normal, and A_self = 1 - baked accessibility into the AO accumulator. Each
// instance writes its stencil id (Replace, set per draw on the host).
// Vertices are pulled from storage buffers (rt_world_corner, common/mesh_pull.wgsl,
// appended before this file): draw(0..3 * triangles).
//
// | group | binding | resource                              | entry points        |
// |-------|---------|---------------------------------------|---------------------|
// | 0     | 0       | uniform Frame                         | all                 |
// | 1     | 0       | uniform Instance (dynamic offset)     | all                 |
// | 2     | 0       | storage array<vec4<f32>> positions    | vs_gbuffer          |
// | 2     | 1       | storage array<u32> indices            | vs_gbuffer          |
// | 2     | 2       | storage array<vec2<f32>> bake uvs     | vs_gbuffer          |
// | 2     | 3       | storage array<vec4<f32>> normals      | vs_gbuffer          |
// | 3     | 0       | texture_2d<f32> baked accessibility   | fs_gbuffer          |
// | 3     | 1       | sampler (linear, mipmapped)           | fs_gbuffer          |

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> inst: Instance;
@group(2) @binding(0) var<storage, read> mesh_positions: array<vec4<f32>>;
@group(2) @binding(1) var<storage, read> mesh_indices: array<u32>;
@group(2) @binding(2) var<storage, read> mesh_uvs: array<vec2<f32>>;
@group(2) @binding(3) var<storage, read> mesh_normals: array<vec4<f32>>;
@group(3) @binding(0) var ao_map: texture_2d<f32>;
@group(3) @binding(1) var ao_sampler: sampler;

struct GBufferVertex {
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) @interpolate(flat) face_normal: vec3<f32>,
    @location(2) shading_normal: vec3<f32>,
    @location(3) uv: vec2<f32>,
}

struct GBufferOut {
    @location(0) position: vec4<f32>,
    @location(1) normal: vec4<f32>,
    @location(2) shading: vec4<f32>,
    @location(3) ao: vec4<f32>,
}

struct GBufferLowOut {
    @location(0) position: vec4<f32>,
    @location(1) normal: vec4<f32>,
}

@vertex
fn vs_gbuffer(@builtin(vertex_index) vi: u32) -> GBufferVertex {
    let t = vi / 3u;
    let k = vi % 3u;
    let p0 = rt_world_corner(t, 0u);
    let p1 = rt_world_corner(t, 1u);
    let p2 = rt_world_corner(t, 2u);
    let e = cross(p1 - p0, p2 - p0);
    let l = length(e);
    let n = select(vec3<f32>(0.0, 0.0, 1.0), e / l, l > 0.0);
    let world = select(select(p0, p1, k == 1u), p2, k == 2u);
    let i = mesh_indices[3u * t + k];
    let sn_obj = mesh_normals[i];
    // w = 0: the mesh came without normals, shade with the face normal.
    let sn_world = (inst.normal_matrix * vec4<f32>(sn_obj.xyz, 0.0)).xyz;
    var out: GBufferVertex;
    out.clip = frame.view_proj * vec4<f32>(world, 1.0);
    out.world = world;
    out.face_normal = n;
    out.shading_normal = select(n, sn_world, sn_obj.w > 0.0 && dot(sn_world, sn_world) > 0.0);
    out.uv = mesh_uvs[i];
    return out;
}

fn rt_position_out(v: GBufferVertex) -> vec4<f32> {
    return vec4<f32>(v.world, max(dot(v.world - frame.camera_pos.xyz, frame.camera_forward.xyz), 1e-30));
}

@fragment
fn fs_gbuffer(v: GBufferVertex) -> GBufferOut {
    // Sampled unconditionally (uniform control flow); instances without a map
    // (or in the live reference mode) have info.x == 0 and add nothing.
    let accessibility = textureSample(ao_map, ao_sampler, v.uv).x;
    var out: GBufferOut;
    out.position = rt_position_out(v);
    out.normal = vec4<f32>(v.face_normal, 1.0);
    out.shading = vec4<f32>(normalize(v.shading_normal), 0.0);
    out.ao = vec4<f32>(select(0.0, 1.0 - accessibility, inst.info.x != 0u), 0.0, 0.0, 0.0);
    return out;
}

@fragment
fn fs_gbuffer_low(v: GBufferVertex) -> GBufferLowOut {
    var out: GBufferLowOut;
    out.position = rt_position_out(v);
    out.normal = vec4<f32>(v.face_normal, 1.0);
    return out;
}
