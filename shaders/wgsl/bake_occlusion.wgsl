// bake_occlusion.wgsl: the baker's occlusion pass, as in the seed (thesis §3.1.2 step 2, spec §6.3).
//
// Appended after common/occlusion.wgsl. For every (group, tile, mask) triple of
// the cull plan one instance of a quad over that tile is drawn (the seed's
// exhaustive method is the plan with one tile covering the whole map, i.e. a
// fullscreen quad per occluder); a group is a run of up to 32 coplanar
// occluders (src/overlap.rs) and the mask says which of them the tile
// evaluates. Its fragment shader reads the texel's world position and normal
// from the G-buffer and sums aov_occlusion(..) = sat(g_P * AO_P) over the
// masked occluders in order; the group sum is additively blended (One + One)
// into an R32Float accumulator cleared to 0 (needs FLOAT32_BLENDABLE; f32 so
// that thousands of small terms do not drift, spec §5.5). A second R32Float
// target keeps the largest group sum (blend op Max): coplanar triangles never
// hide each other, so the union of the occluders covers at least that much and
// [max, min(1, sum)] bounds the true occlusion (the overlap compensation). `fs_resolve` then packs (sum, max) into
// an Rg32Float target with sum = -1 on uncovered texels, for one readback.
// `fs_coverage` first marks the covered texels in a Stencil8 target; the
// occlusion pipeline tests stencil Equal 1, so uncovered texels of a tile quad
// cost no fragment invocation (its discard stays for drivers without early tests).
//
// Bindings:
// | group | binding | resource                                      | entry points |
// |-------|---------|-----------------------------------------------|--------------|
// | 0     | 0       | texture_2d<f32> G-buffer position (w = cover) | fs_coverage, fs_occlusion, fs_resolve |
// | 0     | 1       | texture_2d<f32> G-buffer normal               | fs_occlusion |
// | 0     | 2       | storage array<vec4<f32>>: 3 corners per tri   | fs_occlusion |
// | 0     | 3       | uniform AoParams                              | fs_occlusion |
// | 0     | 4       | uniform TileGrid                              | vs_tile      |
// | 1     | 0       | texture_2d<f32> accumulated occlusion sum     | fs_resolve   |
// | 1     | 1       | texture_2d<f32> largest single term           | fs_resolve   |
// Instance vertex buffer of vs_tile: location 0 = vec3<u32> (group's first occluder, tile, mask).

@group(0) @binding(0) var gbuf_position: texture_2d<f32>;
@group(0) @binding(1) var gbuf_normal: texture_2d<f32>;
@group(0) @binding(2) var<storage, read> occluders: array<vec4<f32>>;
@group(0) @binding(3) var<uniform> params: AoParams;
@group(0) @binding(4) var<uniform> grid: TileGrid;
@group(1) @binding(0) var accum: texture_2d<f32>;
@group(1) @binding(1) var accum_max: texture_2d<f32>;

struct OcclusionOut {
    @location(0) sum: vec4<f32>,
    @location(1) max: vec4<f32>,
}

// keep in sync with TileGrid in src/gpu/occlusion_pass.rs
struct TileGrid {
    tile: u32,          // tile edge, texels
    tiles_per_row: u32, // tiles per row and per column
    size: u32,          // map edge, texels
    pad: u32,
}

struct FullscreenOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) triangle: u32,
    @location(1) @interpolate(flat) mask: u32,
}

// One triangle covering the whole target: (-1,-1), (3,-1), (-1,3).
@vertex
fn vs_fullscreen(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> FullscreenOut {
    let xy = vec2<f32>(f32((vi << 1u) & 2u), f32(vi & 2u)) * 2.0 - 1.0;
    var out: FullscreenOut;
    out.clip = vec4<f32>(xy, 0.0, 1.0);
    out.triangle = ii;
    out.mask = 1u;
    return out;
}

// Two triangles over tile `pair.y`, carrying group `pair.x` and mask `pair.z` to the fragment stage.
@vertex
fn vs_tile(@builtin(vertex_index) vi: u32, @location(0) pair: vec3<u32>) -> FullscreenOut {
    let corner = array<vec2<u32>, 6>(vec2(0u, 0u), vec2(1u, 0u), vec2(1u, 1u), vec2(0u, 0u), vec2(1u, 1u), vec2(0u, 1u))[vi];
    let t = vec2<u32>(pair.y % grid.tiles_per_row, pair.y / grid.tiles_per_row);
    let texel = min((t + corner) * grid.tile, vec2<u32>(grid.size));
    let uv = vec2<f32>(texel) / f32(grid.size);
    var out: FullscreenOut;
    out.clip = vec4<f32>(2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y, 0.0, 1.0);
    out.triangle = pair.x;
    out.mask = pair.z;
    return out;
}

// Coverage prepass: keeps the covered texels (stencil Replace 1), so that the
// occlusion pipeline's stencil test (Equal 1) rejects the uncovered texels of a
// tile quad before its fragment shader runs.
@fragment
fn fs_coverage(f: FullscreenOut) {
    if (textureLoad(gbuf_position, vec2<i32>(f.clip.xy), 0).w == 0.0) {
        discard;
    }
}

// The group sum of one (group, tile) fragment: `aov_occlusion` (g_P), or
// with `hard_cut` the hard-cut term (common/hardcut.wgsl), over the masked
// occluders in order.
fn group_occlusion(f: FullscreenOut, hard_cut: bool) -> OcclusionOut {
    let texel = vec2<i32>(f.clip.xy);
    let p = textureLoad(gbuf_position, texel, 0);
    if (p.w == 0.0) {
        discard;
    }
    let n = textureLoad(gbuf_normal, texel, 0).xyz;
    var group = 0.0;
    var bits = f.mask;
    while (bits != 0u) {
        let base = 3u * (f.triangle + firstTrailingBit(bits));
        bits = bits & (bits - 1u);
        let p0 = occluders[base].xyz;
        let p1 = occluders[base + 1u].xyz;
        let p2 = occluders[base + 2u].xyz;
        if (hard_cut) {
            group += aov_hardcut_occlusion(p.xyz, n, p0, p1, p2, params);
        } else {
            group += aov_occlusion(p.xyz, n, p0, p1, p2, params);
        }
    }
    var out: OcclusionOut;
    out.sum = vec4<f32>(group, 0.0, 0.0, 0.0);
    out.max = out.sum;
    return out;
}

@fragment
fn fs_occlusion(f: FullscreenOut) -> OcclusionOut {
    return group_occlusion(f, false);
}

@fragment
fn fs_occlusion_hardcut(f: FullscreenOut) -> OcclusionOut {
    return group_occlusion(f, true);
}

@fragment
fn fs_resolve(f: FullscreenOut) -> @location(0) vec4<f32> {
    let texel = vec2<i32>(f.clip.xy);
    let covered = textureLoad(gbuf_position, texel, 0).w != 0.0;
    let sum = textureLoad(accum, texel, 0).x;
    let largest = textureLoad(accum_max, texel, 0).x;
    return vec4<f32>(select(-1.0, sum, covered), largest, 0.0, 0.0);
}
