//! One triangle against every ray of a packet at once: Möller–Trumbore in
//! eight lanes (AVX) where the CPU has it.
//!
//! Why: a leaf's triangle meets the packet's open rays together (a dozen on
//! average in dense tiles), and one by one each ray's test is a dozen
//! dependent scalar products; eight lanes do eight rays' in the time of one.
//! The lanes do [`Tri::side_from`]'s operations in its order (glam's cross
//! and dot, no fused multiply-add), so each ray's answer is the same bit for
//! bit (tested); the scalar test's early outs only skip work whose result
//! the lanes mask away.

use glam::Vec3;

use super::{FromOrigin, Sides, Tri};
use crate::stages::evaluate::wide::{Rays, PACKET};

/// A packet's directions, one array per axis (lane r: ray r).
#[repr(C, align(32))]
pub(in crate::stages::evaluate) struct Lanes {
    x: [f32; PACKET],
    y: [f32; PACKET],
    z: [f32; PACKET],
    /// Whether [`Tri::hits_lanes`] may use AVX (the CPU has it).
    avx: bool,
}

impl Lanes {
    /// The packet's directions `d` by axis (lanes past the packet's rays
    /// hold any direction: the masks leave them out).
    pub(in crate::stages::evaluate) fn new(d: &[Vec3; PACKET], avx: bool) -> Self {
        Lanes {
            x: d.map(|v| v.x),
            y: d.map(|v| v.y),
            z: d.map(|v| v.z),
            avx,
        }
    }

    fn get(&self, r: usize) -> Vec3 {
        Vec3::new(self.x[r], self.y[r], self.z[r])
    }
}

impl Tri {
    /// For the rays `rays` of `lanes` from the origin `from` was made for:
    /// the rays [`Tri::side_from`] says hit (first) and, of those, the ones
    /// that met the front side (second).
    #[inline(always)]
    pub(in crate::stages::evaluate) fn hits_lanes(
        &self,
        from: &FromOrigin,
        lanes: &Lanes,
        rays: Rays,
        t_max: f32,
        sides: Sides,
    ) -> (Rays, Rays) {
        #[cfg(target_arch = "x86_64")]
        if lanes.avx {
            // SAFETY: `avx` is set only where the CPU has AVX.
            return unsafe { avx::hits(self, from, lanes, rays, t_max, sides) };
        }
        let (mut hit, mut front) = (0 as Rays, 0 as Rays);
        let mut m = rays;
        while m != 0 {
            let r = m.trailing_zeros();
            m &= m - 1;
            if let Some(f) = self.side_from(from, lanes.get(r as usize), t_max, sides) {
                hit |= 1 << r;
                front |= (f as Rays) << r;
            }
        }
        (hit, front)
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    use std::arch::x86_64::*;

    use super::super::{FromOrigin, Sides, Tri};
    use super::Lanes;
    use crate::stages::evaluate::wide::{Rays, PACKET};

    /// [`Tri::hits_lanes`] eight lanes at a time.
    ///
    /// # Safety
    /// The CPU must have AVX.
    #[target_feature(enable = "avx")]
    pub(super) unsafe fn hits(
        t: &Tri,
        from: &FromOrigin,
        lanes: &Lanes,
        rays: Rays,
        t_max: f32,
        sides: Sides,
    ) -> (Rays, Rays) {
        let s = |v: f32| _mm256_set1_ps(v);
        let (e1, e2) = (t.e1, t.e2);
        let (zero, one, tm) = (_mm256_setzero_ps(), s(1.0), s(t_max));
        let (mut hit, mut front) = (0 as Rays, 0 as Rays);
        for half in 0..PACKET / 8 {
            if (rays >> (8 * half)) & 0xFF == 0 {
                continue;
            }
            let at = |a: &[f32; PACKET]| _mm256_load_ps(a.as_ptr().add(8 * half));
            let (dx, dy, dz) = (at(&lanes.x), at(&lanes.y), at(&lanes.z));
            // p = d × e2, as glam's cross.
            let px = _mm256_sub_ps(_mm256_mul_ps(dy, s(e2.z)), _mm256_mul_ps(s(e2.y), dz));
            let py = _mm256_sub_ps(_mm256_mul_ps(dz, s(e2.x)), _mm256_mul_ps(s(e2.z), dx));
            let pz = _mm256_sub_ps(_mm256_mul_ps(dx, s(e2.y)), _mm256_mul_ps(s(e2.x), dy));
            // a·b as glam's dot: (ax·bx + ay·by) + az·bz.
            let dot = |ax, ay, az, bx, by, bz| {
                _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(ax, bx), _mm256_mul_ps(ay, by)),
                    _mm256_mul_ps(az, bz),
                )
            };
            let det = dot(s(e1.x), s(e1.y), s(e1.z), px, py, pz);
            let usable = match sides {
                Sides::Front => _mm256_cmp_ps::<_CMP_GT_OQ>(det, zero),
                Sides::Back => _mm256_cmp_ps::<_CMP_LT_OQ>(det, zero),
                Sides::Both => _mm256_cmp_ps::<_CMP_NEQ_OQ>(det, zero),
            };
            let inv = _mm256_div_ps(one, det);
            let (fs, fq) = (from.s, from.q);
            let u = _mm256_mul_ps(dot(s(fs.x), s(fs.y), s(fs.z), px, py, pz), inv);
            let v = _mm256_mul_ps(dot(dx, dy, dz, s(fq.x), s(fq.y), s(fq.z)), inv);
            let tt = _mm256_mul_ps(s(from.e2q), inv);
            let ok = [
                _mm256_cmp_ps::<_CMP_GE_OQ>(u, zero),
                _mm256_cmp_ps::<_CMP_LE_OQ>(u, one),
                _mm256_cmp_ps::<_CMP_GE_OQ>(v, zero),
                _mm256_cmp_ps::<_CMP_LE_OQ>(_mm256_add_ps(u, v), one),
                _mm256_cmp_ps::<_CMP_GT_OQ>(tt, zero),
                _mm256_cmp_ps::<_CMP_LE_OQ>(tt, tm),
            ]
            .into_iter()
            .fold(usable, |a, b| _mm256_and_ps(a, b));
            let m = _mm256_movemask_ps(ok) as u32;
            let f = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(det, zero)) as u32;
            hit |= (m as Rays) << (8 * half);
            front |= ((m & f) as Rays) << (8 * half);
        }
        (hit & rays, front & rays)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::signed;

    /// The lanes answer as [`Tri::side_from`] ray by ray, with and without
    /// AVX: random triangles and packets from random origins, rays grazing
    /// edges and lying in the triangle's plane, every side rule, partial
    /// masks, t_max at a hit's distance and an ulp short. (Without AVX on
    /// the CPU only the scalar path is compared; it says so.)
    #[test]
    fn the_lanes_answer_as_the_ray_by_ray_test() {
        let mut rng = signed(31);
        let mut v = || Vec3::new(rng(), rng(), rng());
        let avx = {
            #[cfg(target_arch = "x86_64")]
            {
                std::arch::is_x86_feature_detected!("avx")
            }
            #[cfg(not(target_arch = "x86_64"))]
            {
                false
            }
        };
        if !avx {
            eprintln!("no AVX on this CPU: only the scalar lanes are compared");
        }
        let (mut hits, mut fronts, mut backs) = (0, 0, 0);
        for k in 0..4000 {
            let t = super::super::random_tri(&mut v);
            let (p0, o) = (t.p0, v() * 2.0);
            let (p1, p2) = (p0 + t.e1, p0 + t.e2);
            let d: [Vec3; PACKET] = std::array::from_fn(|r| match (k + r) % 7 {
                // Toward a corner, an edge's midpoint, or along the plane.
                0 => (p0 - o).normalize_or(Vec3::X),
                1 => ((p1 + p2) * 0.5 - o).normalize_or(Vec3::Y),
                2 => t.e1.normalize_or(Vec3::Z),
                _ => ((p0 + p1 + p2) / 3.0 + v() * 0.6 - o).normalize_or(Vec3::X),
            });
            let from = t.origin_part(o);
            let rays = match k % 3 {
                0 => Rays::MAX,
                _ => (k as u32).wrapping_mul(2_654_435_761) as Rays | 1,
            };
            // Every fourth case: t_max at one ray's hit distance exactly,
            // or an ulp short of it.
            let at = d
                .iter()
                .find_map(|&d| t.hit_t(o, d, f32::INFINITY, Sides::Both));
            let t_max = match (k % 4, at) {
                (3, Some(at)) if k % 8 == 3 => at,
                (3, Some(at)) => at.next_down(),
                _ => [0.5, 3.0, f32::INFINITY][k % 3],
            };
            for sides in [Sides::Front, Sides::Back, Sides::Both] {
                let mut want = (0 as Rays, 0 as Rays);
                for r in 0..PACKET {
                    if rays >> r & 1 == 1 {
                        if let Some(f) = t.side_from(&from, d[r], t_max, sides) {
                            want.0 |= 1 << r;
                            want.1 |= (f as Rays) << r;
                        }
                    }
                }
                for use_avx in [false, avx] {
                    let got = t.hits_lanes(&from, &Lanes::new(&d, use_avx), rays, t_max, sides);
                    assert_eq!(got, want, "case {k} avx {use_avx}");
                }
                hits += want.0.count_ones();
                fronts += want.1.count_ones();
                backs += (want.0 & !want.1).count_ones();
            }
        }
        assert!(
            hits > 10_000 && fronts > 3000 && backs > 3000,
            "{hits} hits, {fronts} front, {backs} back"
        );
    }
}
