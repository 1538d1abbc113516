// preview.wgsl - renders a baked glTF with its accessibility map applied
// (aobake preview): flat grey AO, a lit composite, or the bake UV layout.
//
// Vertices arrive in world space (node transforms applied on the CPU). The
// occlusion texture holds accessibility in R (1 = open), sampled through the
// primitive's bake UV set, linear. The target is sRGB, so values are written
// linear and encoded by the hardware.

struct View {
    view_proj: mat4x4<f32>,
    // xyz: unit direction TOWARDS the light; w unused.
    light_dir: vec4<f32>,
    // 0 = ao, 1 = lit, 2 = uv, 3 = charts, 4 = lit without the map, 5 = bent normals.
    mode: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

struct Material {
    base_color: vec4<f32>,
    // 1.0 when the primitive has an occlusion map, else 0.0 (shown as open).
    has_ao: f32,
    // occlusionTexture.strength.
    strength: f32,
    // 1.0 when the material links a bent-normal map (extras.aobake), else 0.0.
    has_bent: f32,
    _pad0: f32,
}

@group(0) @binding(0) var<uniform> view: View;
@group(1) @binding(0) var<uniform> material: Material;
@group(1) @binding(1) var ao_map: texture_2d<f32>;
@group(1) @binding(2) var ao_sampler: sampler;
// RGB = 0.5 + 0.5 * bent normal, in the bake UV set (same as the occlusion map).
@group(1) @binding(3) var bent_map: texture_2d<f32>;

struct VsIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) uv: vec2<f32>,
}

@vertex
fn vs_preview(v: VsIn) -> VsOut {
    var o: VsOut;
    o.clip = view.view_proj * vec4<f32>(v.position, 1.0);
    o.normal = v.normal;
    o.uv = v.uv;
    return o;
}

fn preview_hash(c: vec2<i32>) -> vec3<f32> {
    let h = vec3<u32>(vec3<i32>(c.x * 73856093, c.y * 19349663, (c.x + c.y) * 83492791));
    let k = (h.x ^ h.y ^ h.z) * 2654435761u;
    return vec3<f32>(f32(k & 255u), f32((k >> 8u) & 255u), f32((k >> 16u) & 255u)) / 255.0;
}

@fragment
fn fs_preview(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var n = normalize(in.normal);
    if !front {
        n = -n;
    }
    let sampled = textureSample(ao_map, ao_sampler, in.uv).r;
    let bent = textureSample(bent_map, ao_sampler, in.uv).rgb;
    let has_ao = select(material.has_ao, 0.0, view.mode == 4u);
    let ao = mix(1.0, mix(1.0, sampled, material.strength), has_ao);
    switch view.mode {
        case 0u: {
            return vec4<f32>(vec3<f32>(ao), 1.0);
        }
        case 1u, 4u: {
            let diffuse = max(dot(n, view.light_dir.xyz), 0.0);
            let albedo = material.base_color.rgb;
            return vec4<f32>(albedo * (0.45 * ao + 0.75 * diffuse * mix(0.6, 1.0, ao)), 1.0);
        }
        case 5u: {
            // The map's colours as stored (flat +z where there is none).
            return vec4<f32>(mix(vec3<f32>(0.5, 0.5, 1.0), bent, material.has_bent), 1.0);
        }
        case 2u: {
            let f = fract(in.uv);
            let check = select(0.75, 1.0, (i32(floor(in.uv.x * 16.0)) + i32(floor(in.uv.y * 16.0))) % 2 == 0);
            return vec4<f32>(vec3<f32>(f.x, f.y, 0.25) * check, 1.0);
        }
        default: {
            // Charts: a 32 x 32 grid of random colours in bake UV space; chart
            // seams show as colour jumps, texel density as cell size.
            let cell = vec2<i32>(floor(in.uv * 32.0));
            return vec4<f32>(preview_hash(cell) * (0.55 + 0.45 * ao), 1.0);
        }
    }
}
