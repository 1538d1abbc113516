// bake_raster.wgsl: texture-space G-buffer of the baker (spec §6.2, thesis §3.1.2 step 1).
//
// Each receiver triangle is drawn at its bake UVs: clip = (2u - 1, 1 - 2v, 0, 1)
// (wgpu NDC has y up, texture v grows down), so texel (i, j) is shaded at uv
// ((i + 0.5) / W, (j + 0.5) / H). The fragment writes the interpolated world
// position and the triangle's geometric (face) normal; w = 1 marks coverage
// (both targets are cleared to 0). Vertices are not indexed: the face normal is
// a per-vertex attribute equal on all three corners (derivatives are
// meaningless in UV space).
//
// Bindings: none. Vertex buffer 0: uv (vec2), world position (vec3), face normal (vec3).
// Targets: 0 = Rgba32Float position + coverage, 1 = Rgba32Float normal + coverage.

struct RasterIn {
    @location(0) uv: vec2<f32>,
    @location(1) world: vec3<f32>,
    @location(2) normal: vec3<f32>,
}

struct RasterOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) @interpolate(flat) normal: vec3<f32>,
}

struct GBufferOut {
    @location(0) position: vec4<f32>,
    @location(1) normal: vec4<f32>,
}

@vertex
fn vs_raster(v: RasterIn) -> RasterOut {
    var out: RasterOut;
    out.clip = vec4<f32>(2.0 * v.uv.x - 1.0, 1.0 - 2.0 * v.uv.y, 0.0, 1.0);
    out.world = v.world;
    out.normal = v.normal;
    return out;
}

@fragment
fn fs_raster(f: RasterOut) -> GBufferOut {
    var out: GBufferOut;
    out.position = vec4<f32>(f.world, 1.0);
    out.normal = vec4<f32>(normalize(f.normal), 1.0);
    return out;
}
