//! The ambient occlusion volume of one triangle (spec §4), the Rust mirror of
//! `wgsl/common/prism.wgsl` (`rt_prism_corner`, `RT_PRISM_INDICES`).
//!
//! Why in this crate: the runtime builds rigid meshes' volumes on the CPU
//! with this code and deforming ones in the vertex shader with the WGSL, and
//! both must cover exactly the region where the falloff g_P > 0 that
//! [`crate::reference`] evaluates; here the two sit next to each other and
//! are tested against the reference. The construction is the **unclamped**
//! mitered prism over the offset triangle `q_i = p_i − offset·n_P`: the baker
//! evaluates `aov_occlusion` for every texel without a volume test
//! (w_P = g_P), so the runtime must rasterise exactly the region where g_P > 0
//! (spec §3.2, §4.3, T13), or composite and live reference would disagree. Only
//! needle corners are guarded: |e_i| is capped at [`EXTENSION_CAP`]·δ (the cut
//! only matters for interior angles below 2·asin(1/64) ≈ 1.8°).

use glam::Vec3;

/// |e_i| is capped at this multiple of δ (needle-corner guard).
pub const EXTENSION_CAP: f32 = 64.0;

/// Outward counter-clockwise faces of the prism (spec §4.5): vertices 0..2 are
/// the bottom b_i, 3..5 the top t_i.
pub const PRISM_INDICES: [u32; 24] = [
    3, 4, 5, 0, 2, 1, 0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4, 2, 0, 3, 2, 3, 5,
];

/// The six prism vertices of triangle `p` for falloff distance `delta` and
/// offset `offset` (both in the triangle's units), or `None` for a degenerate
/// triangle (no volume, as `aov_occlusion` returns 0 for it).
pub fn prism_vertices(p: [Vec3; 3], delta: f32, offset: f32) -> Option<[Vec3; 6]> {
    let e = (p[1] - p[0]).cross(p[2] - p[0]);
    let area2 = e.length();
    if area2.is_nan() || area2 <= 0.0 || !area2.is_finite() {
        return None;
    }
    let n = e / area2;
    let q = p.map(|v| v - offset * n);
    let mut out = [Vec3::ZERO; 6];
    for i in 0..3 {
        let prev = (i + 2) % 3;
        let next = (i + 1) % 3;
        let m_prev = n.cross(q[i] - q[prev]).normalize();
        let m_i = n.cross(q[next] - q[i]).normalize();
        let mut ext = -delta * (m_prev + m_i) / (1.0 + m_prev.dot(m_i)).max(1e-12);
        let len = ext.length();
        if len > EXTENSION_CAP * delta {
            ext *= EXTENSION_CAP * delta / len;
        }
        out[i] = q[i] + ext;
        out[i + 3] = out[i] + delta * n;
    }
    Some(out)
}

/// Whether point `c` lies strictly inside the prism `v` (from [`prism_vertices`]):
/// between bottom and top and inside the three side planes (spec §4.6). Option B
/// raster state needs no special case for it; this is for tests and tools.
pub fn inside_prism(v: &[Vec3; 6], c: Vec3) -> bool {
    let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero();
    let delta = (v[3] - v[0]).length();
    let h = (c - v[0]).dot(n);
    if !(h > 0.0 && h < delta) {
        return false;
    }
    (0..3).all(|i| {
        let j = (i + 1) % 3;
        (c - v[i]).dot(n.cross(v[j] - v[i])) > 0.0
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::f64 as r;
    use glam::DVec3;

    /// Small deterministic generator (no rand dependency).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
    }

    fn g_positive(p: [Vec3; 3], x: Vec3, delta: f32, offset: f32) -> bool {
        // The falloff of the offset triangle, and the front test (h > 0).
        let d = |v: Vec3| DVec3::new(v.x as f64, v.y as f64, v.z as f64);
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
        let q = p.map(|v| d(v - offset * n));
        let h = (d(x) - q[0]).dot(d(n));
        h > 1e-9 && r::aov_falloff(d(x), q[0], q[1], q[2], 1.0 / delta as f64) > 1e-9
    }

    #[test]
    fn t13_extension_vectors() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let v = prism_vertices(p, 0.5, 0.0).unwrap();
        assert!(
            (v[0] - Vec3::new(-0.5, -0.5, 0.0)).length() < 1e-6,
            "{:?}",
            v[0]
        );
        // e1 = (1.2071, -0.5, 0) (spec T13), so b1 = p1 + e1.
        assert!(
            (v[1] - Vec3::new(1.0 + 1.2071068, -0.5, 0.0)).length() < 1e-5,
            "{:?}",
            v[1]
        );
        assert!(
            (v[2] - Vec3::new(-0.5, 1.0 + 1.2071068, 0.0)).length() < 1e-5,
            "{:?}",
            v[2]
        );
        assert!((v[3] - v[0] - 0.5 * Vec3::Z).length() < 1e-6);
    }

    #[test]
    fn faces_point_outward() {
        let p = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.1, 0.0),
            Vec3::new(0.4, 1.0, 0.3),
        ];
        let v = prism_vertices(p, 0.3, 0.01).unwrap();
        let centre = v.iter().copied().sum::<Vec3>() / 6.0;
        for f in PRISM_INDICES.chunks_exact(3) {
            let [a, b, c] = [0, 1, 2].map(|k| v[f[k] as usize]);
            let n = (b - a).cross(c - a);
            assert!(n.dot(a - centre) > 0.0, "face {f:?} points inward");
        }
    }

    #[test]
    fn prism_contains_the_region_where_g_is_positive() {
        let mut rng = Lcg(7);
        let (mut inside_g, mut outside_checked) = (0, 0);
        for case in 0..200 {
            let mut v = || {
                Vec3::new(
                    rng.range(-1.0, 1.0) as f32,
                    rng.range(-1.0, 1.0) as f32,
                    rng.range(-1.0, 1.0) as f32,
                )
            };
            let p = [v(), v(), v()];
            let delta = 0.05 + 0.5 * (case % 5) as f32 / 5.0;
            let offset = 1e-3;
            let Some(prism) = prism_vertices(p, delta, offset) else {
                continue;
            };
            let lo = prism.iter().fold(Vec3::splat(f32::MAX), |a, &b| a.min(b));
            let hi = prism.iter().fold(Vec3::splat(f32::MIN), |a, &b| a.max(b));
            for _ in 0..400 {
                let x = Vec3::new(
                    rng.range(lo.x as f64 - 0.2, hi.x as f64 + 0.2) as f32,
                    rng.range(lo.y as f64 - 0.2, hi.y as f64 + 0.2) as f32,
                    rng.range(lo.z as f64 - 0.2, hi.z as f64 + 0.2) as f32,
                );
                let g = g_positive(p, x, delta, offset);
                if g {
                    inside_g += 1;
                    // Skip points within rounding distance of the boundary.
                    let shrink = |s: f32| -> bool {
                        let c = prism.iter().copied().sum::<Vec3>() / 6.0;
                        inside_prism(&prism, c + (x - c) * s)
                    };
                    assert!(
                        inside_prism(&prism, x) || shrink(0.999),
                        "case {case}: g > 0 at {x:?} outside the prism {prism:?}"
                    );
                } else if inside_prism(&prism, x) && !g_positive(p, x, delta * 0.999, offset) {
                    // Inside the prism but g = 0 there: only allowed at the
                    // boundary (the unclamped prism IS the support).
                    outside_checked += 1;
                }
            }
        }
        assert!(inside_g > 1000, "only {inside_g} samples with g > 0");
        // A prism strictly larger than the support would show many such points.
        assert!(
            outside_checked < inside_g / 50,
            "{outside_checked} prism points with g = 0 (of {inside_g})"
        );
    }

    #[test]
    fn camera_inside_test() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let v = prism_vertices(p, 0.5, 0.0).unwrap();
        assert!(inside_prism(&v, Vec3::new(0.2, 0.2, 0.25)));
        assert!(
            inside_prism(&v, Vec3::new(-0.3, 0.2, 0.1)),
            "in the side extension"
        );
        assert!(
            !inside_prism(&v, Vec3::new(0.2, 0.2, -0.01)),
            "behind the triangle"
        );
        assert!(
            !inside_prism(&v, Vec3::new(0.2, 0.2, 0.51)),
            "above the top"
        );
        assert!(
            !inside_prism(&v, Vec3::new(-0.6, 0.2, 0.1)),
            "beyond the side"
        );
    }

    #[test]
    fn needle_corners_are_capped() {
        let p = [
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.5, 1e-4, 0.0),
        ];
        let v = prism_vertices(p, 0.1, 0.0).unwrap();
        for i in 0..3 {
            assert!((v[i] - p[i]).length() <= EXTENSION_CAP * 0.1 * 1.0001);
        }
        assert!(prism_vertices([Vec3::ZERO, Vec3::X, Vec3::X * 2.0], 0.1, 0.0).is_none());
    }

    #[test]
    fn indices_match_the_wgsl() {
        let src = crate::PRISM_COMMON;
        let line = src
            .lines()
            .find(|l| l.starts_with("const RT_PRISM_INDICES"))
            .expect("RT_PRISM_INDICES in prism.wgsl");
        let list = &line[line.find('(').unwrap() + 1..line.rfind(')').unwrap()];
        let wgsl: Vec<u32> = list
            .split(',')
            .map(|n| n.trim().trim_end_matches('u').parse().unwrap())
            .collect();
        assert_eq!(wgsl, PRISM_INDICES);
    }
}
