// runtime_composite.wgsl - composite pass of the aobake-runtime compositor
// (thesis 3.1.1 step 2, 3.3; spec 7.2 and 7.6).
//
// A = A_self + A_inter (A_inter joint-bilateral upsampled from the low-
// resolution AOV target when low_scale > 1: 2x2 neighbours, tent weights,
// Gaussian normal and relative-depth guides, theta = 0.1, nearest-depth
// fallback), accessibility = 1 - sat(A), and a lit preview
// albedo * (ambient * accessibility + light * max(n.l, 0)).
// Keep the upsampling in sync with runtime/src/upsample.rs.
//
// | group | binding | resource                                   |
// |-------|---------|--------------------------------------------|
// | 0     | 0       | uniform Frame                              |
// | 0     | 1       | texture_2d<f32> full-res position (w = z)  |
// | 0     | 2       | texture_2d<f32> full-res geometric normal  |
// | 0     | 3       | texture_2d<f32> full-res shading normal    |
// | 0     | 4       | texture_2d<f32> full-res AO accumulator    |
// | 0     | 5       | texture_2d<f32> low-res position           |
// | 0     | 6       | texture_2d<f32> low-res normal             |
// | 0     | 7       | texture_2d<f32> low-res AO accumulator     |

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var full_position: texture_2d<f32>;
@group(0) @binding(2) var full_normal: texture_2d<f32>;
@group(0) @binding(3) var full_shading: texture_2d<f32>;
@group(0) @binding(4) var full_accum: texture_2d<f32>;
@group(0) @binding(5) var low_position: texture_2d<f32>;
@group(0) @binding(6) var low_normal: texture_2d<f32>;
@group(0) @binding(7) var low_accum: texture_2d<f32>;

const RT_THETA_NORMAL: f32 = 0.1;
const RT_THETA_DEPTH: f32 = 0.1;
const RT_MIN_WEIGHT: f32 = 1e-4;

struct CompositeOut {
    @location(0) accessibility: vec4<f32>,
    @location(1) color: vec4<f32>,
}

@vertex
fn vs_fullscreen(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    let xy = vec2<f32>(f32((vi << 1u) & 2u), f32(vi & 2u)) * 2.0 - 1.0;
    return vec4<f32>(xy, 0.0, 1.0);
}

fn rt_gauss(d: f32, theta: f32) -> f32 {
    return exp(-d * d / (2.0 * theta * theta));
}

// Joint bilateral 2x2 upsampling of the low-resolution accumulator at
// full-resolution pixel `texel` with view depth z and normal n.
fn rt_upsample(texel: vec2<i32>, z: f32, n: vec3<f32>) -> f32 {
    let s = f32(frame.low_scale);
    let low_max = vec2<i32>(frame.low_size.xy) - 1;
    // Full-res pixel centre in low-res texel units, relative to texel centres.
    let u = (vec2<f32>(texel) + 0.5) / s - 0.5;
    let base = vec2<i32>(floor(u));
    let f = u - floor(u);
    var sum = 0.0;
    var weight = 0.0;
    var nearest = 0.0;
    var nearest_dz = 3.4e38;
    for (var k = 0; k < 4; k++) {
        let o = vec2<i32>(k & 1, k >> 1u);
        let j = clamp(base + o, vec2<i32>(0), low_max);
        let tent = select(1.0 - f.x, f.x, o.x == 1) * select(1.0 - f.y, f.y, o.y == 1);
        let lp = textureLoad(low_position, j, 0);
        if lp.w <= 0.0 {
            continue;
        }
        let ln = textureLoad(low_normal, j, 0).xyz;
        let c = textureLoad(low_accum, j, 0).x;
        let dz = abs(z - lp.w) / z;
        let w = tent * rt_gauss(length(n - ln), RT_THETA_NORMAL) * rt_gauss(dz, RT_THETA_DEPTH);
        sum += w * c;
        weight += w;
        if dz < nearest_dz {
            nearest_dz = dz;
            nearest = c;
        }
    }
    if weight < RT_MIN_WEIGHT {
        return nearest;
    }
    return sum / weight;
}

fn rt_heat(t: f32) -> vec3<f32> {
    let x = clamp(t, 0.0, 1.0);
    return clamp(vec3<f32>(3.0 * x, 3.0 * x - 1.0, 3.0 * x - 2.0), vec3<f32>(0.0), vec3<f32>(1.0));
}

@fragment
fn fs_composite(@builtin(position) frag: vec4<f32>) -> CompositeOut {
    let texel = vec2<i32>(frag.xy);
    let p = textureLoad(full_position, texel, 0);
    var out: CompositeOut;
    if p.w <= 0.0 {
        out.accessibility = vec4<f32>(1.0, 0.0, 0.0, 1.0);
        out.color = vec4<f32>(frame.background.rgb, 1.0);
        return out;
    }
    let n = normalize(textureLoad(full_normal, texel, 0).xyz);
    var a = textureLoad(full_accum, texel, 0).x;
    if frame.low_scale > 1u {
        a += rt_upsample(texel, p.w, n);
    }
    if (frame.flags & RT_FLAG_OVERDRAW) != 0u {
        // a counts the volume fragments of this pixel; 64 maps to white.
        out.accessibility = vec4<f32>(a, 0.0, 0.0, 1.0);
        out.color = vec4<f32>(rt_heat(a / 64.0), 1.0);
        return out;
    }
    let access = 1.0 - clamp(a, 0.0, 1.0);
    let sn = normalize(textureLoad(full_shading, texel, 0).xyz);
    let direct = frame.light_color.rgb * max(dot(sn, frame.light_dir.xyz), 0.0);
    out.accessibility = vec4<f32>(access, 0.0, 0.0, 1.0);
    out.color = vec4<f32>(frame.albedo.rgb * (frame.ambient.rgb * access + direct), 1.0);
    return out;
}
