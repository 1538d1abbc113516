// test_occlusion.wgsl - compute entries `cs_eval` and `cs_eval_hardcut` that
// evaluate seeded (receiver, triangle) cases with `aov_occlusion` and
// `aov_hardcut_occlusion`, so tests can compare the GPU against the CPU
// references (shaders/src/reference.rs, shaders/src/hardcut.rs).
//
// Appended after common/occlusion.wgsl and common/hardcut.wgsl (TEST_OCCLUSION
// in shaders/src/lib.rs); uses `AoParams`, `aov_occlusion` and
// `aov_hardcut_occlusion` from there.
//
// Bindings (group 0):
// | binding | resource                              | contents                                   |
// |---------|---------------------------------------|--------------------------------------------|
// | 0       | storage, read       array<EvalCase>   | one case per invocation (96 bytes each)    |
// | 1       | storage, read_write array<f32>        | results[i] = aov_occlusion(case i)         |
// |         |                                       | (cs_eval_hardcut: aov_hardcut_occlusion)   |
//
// Dispatch: ceil(case count / 64) workgroups in x; invocations past
// arrayLength(&cases) do nothing. `results` must hold at least as many f32.

// One evaluation case. Only .xyz of each vec4 is used, except `params`:
// params = (inv_max_distance, eps_front, eps_clip, offset), see AoParams.
// x: receiver point; n: unit receiver normal; p0, p1, p2: occluder triangle.
struct EvalCase {
    x: vec4<f32>,
    n: vec4<f32>,
    p0: vec4<f32>,
    p1: vec4<f32>,
    p2: vec4<f32>,
    params: vec4<f32>,
}

@group(0) @binding(0) var<storage, read> cases: array<EvalCase>;
@group(0) @binding(1) var<storage, read_write> results: array<f32>;

@compute @workgroup_size(64)
fn cs_eval(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= arrayLength(&cases) {
        return;
    }
    let c = cases[i];
    let params = AoParams(c.params.x, c.params.y, c.params.z, c.params.w);
    results[i] = aov_occlusion(c.x.xyz, c.n.xyz, c.p0.xyz, c.p1.xyz, c.p2.xyz, params);
}

// The same cases through the hard-cut term.
@compute @workgroup_size(64)
fn cs_eval_hardcut(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= arrayLength(&cases) {
        return;
    }
    let c = cases[i];
    let params = AoParams(c.params.x, c.params.y, c.params.z, c.params.w);
    results[i] = aov_hardcut_occlusion(c.x.xyz, c.n.xyz, c.p0.xyz, c.p1.xyz, c.p2.xyz, params);
}
