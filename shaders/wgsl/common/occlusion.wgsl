// occlusion.wgsl - the ONE WGSL source of the Ambient Occlusion Volumes (AOV)
// per-triangle occlusion term sat(g_P(x) * AO_P(x)).
//
// Purpose: for a receiver point x with unit normal n and one occluding triangle
// P = (p0, p1, p2), return the cosine-weighted projected solid angle of P clipped
// to x's tangent plane (Lambert's point-to-polygon form factor, AO_P), times the
// AOV falloff weight g_P, clamped to [0, 1]. Occluders are one-sided: the front
// side is the direction of (p1 - p0) x (p2 - p0).
//
// Sources:
//   * M. McGuire, "Ambient Occlusion Volumes", HPG 2010 (tech report CSTR200901).
//   * J. Carlsson, "Realistic Ambient Occlusion in Real-Time", MSc thesis,
//     Chalmers 2010 (sections 2.3, 3.1.2, 3.2).
//   * docs/aov-spec.md: section 1 (notation), 2.1 (front test), 2.2 (clipping),
//     2.3 (Lambert sum), 2.4 (degenerate cases), 3.1 and 3.5 (falloff g_P and
//     the delta = infinity variant), 6.5 (offset along m_3 = -n_P), 8 (tests).
//
// Pure structs, constants and functions only: no bindings and no entry points.
// This file is concatenated in front of other modules (see shaders/src/lib.rs),
// so every top-level name carries an `aov_` / `Aov` / `AOV_` prefix.
//
// shaders/src/reference.rs mirrors this file line by line (same names, same
// constants, same order of operations) in f32 and f64. Change both together.

// 1 / (2 pi): the Lambert-sum normalisation (spec 2.3; NOT 1 / pi).
const AOV_INV_TWO_PI: f32 = 0.15915494309189535;

// Zero-length-edge guard (spec 2.4): a Lambert term is skipped when
// |a_j x a_{j+1}|^2 <= eps^2 |a_j|^2 |a_{j+1}|^2 and a_j . a_{j+1} > 0, i.e.
// when the edge subtends theta with sin(theta) <= 1e-6 (see aov_lambert).
// An f32 cross product of nearly equal vectors carries about 1e-7 relative
// noise (e.g. the duplicate vertex u + 1 * (w - u) ~= w produced by clipping
// exactly at a vertex), so 1e-6 catches those duplicates, while a skipped term
// can only be worth theta / (2 pi) <= 1.6e-7.
// Note: dot(a, a) * dot(b, b) overflows f32 when |a| exceeds about 4e9 world
// units; keep occluders within about 1e9 units of the receiver.
const AOV_EDGE_EPS: f32 = 1e-6;

// Evaluation parameters. Keep in sync with `AoParams` in shaders/src/reference.rs
// (16 bytes, four f32, this order).
struct AoParams {
    // 1 / delta, world units^-1. 0.0 means delta = infinity: g_P is omitted,
    // but the one-sided front test is KEPT (spec 3.5).
    inv_max_distance: f32,
    // eps_h, world units: the contribution is 0 unless h > eps_front (spec 2.1).
    eps_front: f32,
    // eps_clip, world units: the contribution is 0 if max_i s_i < eps_clip
    // (spec 2.2 case 1).
    eps_clip: f32,
    // World units: every occluder vertex is moved by -offset * n_P (along
    // m_3 = m_k) before anything else (spec 6.5).
    offset: f32,
}

// A triangle clipped against a plane: 3 or 4 vertices (0 when nothing is kept),
// in the cyclic order of the original triangle. Entries >= count are zero.
struct AovPolygon {
    v: array<vec3<f32>, 4>,
    count: u32,
}

// Sutherland-Hodgman clip of the triangle (a0, a1, a2) (vertices relative to x)
// against the plane s = 0, keeping the side s >= 0 (spec 2.2). s_i = a_i . n are
// passed in. The cyclic order (hence the orientation) is preserved. A triangle
// and one plane give at most 4 output vertices.
fn aov_clip_polygon(a0: vec3<f32>, a1: vec3<f32>, a2: vec3<f32>, s0: f32, s1: f32, s2: f32) -> AovPolygon {
    var a = array<vec3<f32>, 3>(a0, a1, a2);
    var s = array<f32, 3>(s0, s1, s2);
    var poly: AovPolygon;
    poly.count = 0u;
    for (var i = 0u; i < 3u; i++) {
        let j = select(i + 1u, 0u, i == 2u);
        let u = a[i];
        let w = a[j];
        let su = s[i];
        let sw = s[j];
        if su >= 0.0 {
            poly.v[poly.count] = u;
            poly.count += 1u;
        }
        if (su >= 0.0) != (sw >= 0.0) {
            // Lerp form q = u + t (w - u), t = s_u / (s_u - s_w) in [0, 1]
            // (NOT the thesis's misprinted form, spec 2.2).
            let t = su / (su - sw);
            poly.v[poly.count] = u + t * (w - u);
            poly.count += 1u;
        }
    }
    return poly;
}

// Lambert's formula (spec 2.3) for a polygon with vertices relative to x:
// AO = (1 / 2pi) sum_j theta_j (n . u_j),
// theta_j = atan2(|a_j x a_{j+1}|, a_j . a_{j+1}) (no acos: spec 2.4 / T16),
// u_j = (a_{j+1} x a_j) / |a_{j+1} x a_j|. Signed, not clamped.
fn aov_lambert(poly: AovPolygon, n: vec3<f32>) -> f32 {
    var v = poly.v;
    var sum = 0.0;
    for (var j = 0u; j < poly.count; j++) {
        let a = v[j];
        let b = v[select(j + 1u, 0u, j + 1u == poly.count)];
        let c = cross(b, a);
        let c2 = dot(c, c);
        let ab = dot(a, b);
        // Zero-length-edge guard (spec 2.4): skip nearly coincident directions
        // (theta -> 0, the term's limit is 0). Nearly OPPOSITE directions
        // (theta -> pi, ab < 0) are kept: a huge occluder whose edge passes
        // close to x (T5/T6 long walls, sin(theta) ~ 2 h / L) gives such terms,
        // worth up to 1/2 each. c2 == 0 is always skipped (x on the edge line,
        // i.e. in P's plane, which the front test rejects).
        if c2 > 0.0 && (ab < 0.0 || c2 > AOV_EDGE_EPS * AOV_EDGE_EPS * dot(a, a) * dot(b, b)) {
            let cl = sqrt(c2);
            let theta = atan2(cl, ab);
            sum += theta * dot(n, c) / cl;
        }
    }
    return sum * AOV_INV_TWO_PI;
}

// Clipped Lambert form factor AO_P alone (spec 2.2-2.4): reject if
// max_i s_i < eps_clip, clip against the tangent plane, signed Lambert sum.
// NO front-side test and NOT clamped: a back-facing triangle gives a negative
// value (spec T8).
fn aov_form_factor(x: vec3<f32>, n: vec3<f32>, p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>, eps_clip: f32) -> f32 {
    let a0 = p0 - x;
    let a1 = p1 - x;
    let a2 = p2 - x;
    let s0 = dot(a0, n);
    let s1 = dot(a1, n);
    let s2 = dot(a2, n);
    // "max_i s_i < eps_clip", written with comparisons so that a NaN height
    // counts as "below" on the CPU and the GPU alike.
    if !(s0 >= eps_clip || s1 >= eps_clip || s2 >= eps_clip) {
        return 0.0;
    }
    let poly = aov_clip_polygon(a0, a1, a2, s0, s1, s2);
    return aov_lambert(poly, n);
}

// Falloff g_P (spec 3.1) with kappa = 1 and c_P = 1, on the unclipped triangle:
// g = prod_{i=0..2} sat(1 - d_i / delta) * sat(1 - h / delta),
// d_i = (p_i - x) . m_i, m_i = normalize(n_P x (p_{i+1} - p_i)) (inward edge
// normal), h = (x - p0) . n_P. Returns 1.0 when inv_max_distance == 0
// (delta = infinity, spec 3.5) and 0.0 for a degenerate triangle.
fn aov_falloff(x: vec3<f32>, p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>, inv_max_distance: f32) -> f32 {
    if inv_max_distance == 0.0 {
        return 1.0;
    }
    let e = cross(p1 - p0, p2 - p0);
    let area2 = length(e);
    if !(area2 > 0.0) {
        return 0.0;
    }
    let n_p = e / area2;
    var p = array<vec3<f32>, 3>(p0, p1, p2);
    var g = 1.0;
    for (var i = 0u; i < 3u; i++) {
        let j = select(i + 1u, 0u, i == 2u);
        let m = normalize(cross(n_p, p[j] - p[i]));
        let d = dot(p[i] - x, m);
        g *= clamp(1.0 - d * inv_max_distance, 0.0, 1.0);
    }
    let h = dot(x - p0, n_p);
    g *= clamp(1.0 - h * inv_max_distance, 0.0, 1.0);
    return g;
}

// sat(g_P(x) * AO_P(x)) for receiver point x with unit normal n and occluder
// triangle (p0, p1, p2), front side = direction of (p1 - p0) x (p2 - p0).
// Order ([C], spec 2): offset along -n_P -> degenerate triangle -> front test
// h > eps_front -> falloff g (0 -> early out) -> clipped form factor -> clamp.
fn aov_occlusion(x: vec3<f32>, n: vec3<f32>, p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>, params: AoParams) -> f32 {
    let e = cross(p1 - p0, p2 - p0);
    // 2 A_P; zero or NaN area means n_P is undefined (spec 2.4).
    let area2 = length(e);
    if !(area2 > 0.0) {
        return 0.0;
    }
    let n_p = e / area2;
    // Offset along m_3 = -n_P (spec 6.5); n_P itself is unchanged by it.
    let q0 = p0 - params.offset * n_p;
    let q1 = p1 - params.offset * n_p;
    let q2 = p2 - params.offset * n_p;
    // One-sided occluder (spec 2.1), kept even when g is omitted (spec 3.5).
    let h = dot(x - q0, n_p);
    if !(h > params.eps_front) {
        return 0.0;
    }
    let g = aov_falloff(x, q0, q1, q2, params.inv_max_distance);
    if !(g > 0.0) {
        return 0.0;
    }
    let ff = aov_form_factor(x, n, q0, q1, q2, params.eps_clip);
    return clamp(g * ff, 0.0, 1.0);
}
