// runtime_types.wgsl - shared structs of the aobake-runtime compositor
// (thesis 3.1.1 / 3.1.3, spec 7). Concatenated in front of every runtime_*
// module (see shaders/src/lib.rs); keep in sync with runtime/src/gpu_types.rs.
// No bindings, no entry points.

// Per frame and per resolution level (the low-resolution AOV pass gets its own
// copy with a different `viewport`).
struct Frame {
    view_proj: mat4x4<f32>,
    // xyz: camera position, world units.
    camera_pos: vec4<f32>,
    // xyz: unit view direction (for the linear view depth stored in position.w).
    camera_forward: vec4<f32>,
    // Size of the target this pass renders: width, height, 1/width, 1/height.
    viewport: vec4<f32>,
    // Full-resolution size (same layout), for the composite and upsampling.
    full_size: vec4<f32>,
    // Low-resolution AOV target size (same layout).
    low_size: vec4<f32>,
    // xyz: unit direction towards the light.
    light_dir: vec4<f32>,
    // rgb: light radiance.
    light_color: vec4<f32>,
    // rgb: ambient radiance.
    ambient: vec4<f32>,
    // rgb: surface albedo of the preview; w unused.
    albedo: vec4<f32>,
    // rgb: background colour of the preview.
    background: vec4<f32>,
    // Occlusion parameters (delta, epsilons, offset) shared with the baker.
    params: AoParams,
    // delta, world units.
    max_distance: f32,
    // |e_i| is capped at extension_cap * delta (needle corners).
    extension_cap: f32,
    // 1 (full), 2 (half) or 4 (quarter): AOV resolution divisor.
    low_scale: u32,
    // bit 0: debug overdraw view.
    flags: u32,
}

// Per instance (dynamic-offset uniform, 256-byte stride).
struct Instance {
    model: mat4x4<f32>,
    // Inverse transpose of the model matrix (shading normals).
    normal_matrix: mat4x4<f32>,
    // x: 1 when the baked map is sampled, y: triangle count, z: stencil id, w: unused.
    info: vec4<u32>,
    // x: uniform scale of `model` (object -> world lengths).
    scale: vec4<f32>,
}

const RT_FLAG_OVERDRAW: u32 = 1u;
