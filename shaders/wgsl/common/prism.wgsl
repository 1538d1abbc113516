// common/prism.wgsl - the ambient occlusion volume of one triangle (spec 4):
// the UNCLAMPED mitered prism over the offset triangle q_i = p_i - offset n_P,
// whose extent is exactly the region where g_P > 0; |e_i| is capped at
// cap * delta so needle corners stay finite. shaders/src/prism.rs is its Rust
// mirror (the runtime's precomputed volumes, thesis 3.8); change them together.
// Pure functions and constants, no bindings.

// Prism vertex `corner` (0..2 bottom b_i, 3..5 top t_i) of triangle
// (p0, p1, p2), spec 4.2-4.4 without the 2 delta clamp. Keep in sync with
// `prism_vertices` in shaders/src/prism.rs.
fn rt_prism_corner(p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>, delta: f32, offset: f32, cap: f32, corner: u32) -> vec3<f32> {
    let e = cross(p1 - p0, p2 - p0);
    let area2 = length(e);
    if !(area2 > 0.0) {
        return p0;
    }
    let n = e / area2;
    var p = array<vec3<f32>, 3>(p0 - offset * n, p1 - offset * n, p2 - offset * n);
    let i = corner % 3u;
    let prev = (i + 2u) % 3u;
    let next = (i + 1u) % 3u;
    // Inward edge normals of edge prev (p_prev -> p_i) and edge i (p_i -> p_next).
    let m_prev = normalize(cross(n, p[i] - p[prev]));
    let m_i = normalize(cross(n, p[next] - p[i]));
    var ext = -delta * (m_prev + m_i) / max(1.0 + dot(m_prev, m_i), 1e-12);
    let len = length(ext);
    if len > cap * delta {
        ext *= cap * delta / len;
    }
    var b = p[i] + ext;
    if corner >= 3u {
        b += delta * n;
    }
    return b;
}

// Outward CCW faces (spec 4.5): top, bottom, three sides.
const RT_PRISM_INDICES = array<u32, 24>(3u, 4u, 5u, 0u, 2u, 1u, 0u, 1u, 4u, 0u, 4u, 3u, 1u, 2u, 5u, 1u, 5u, 4u, 2u, 0u, 3u, 2u, 3u, 5u);
