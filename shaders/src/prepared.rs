//! [`aov_occlusion`](crate::reference::aov_occlusion) with its per-occluder
//! half computed once: the CPU backend's fast path, bit-identical to the
//! reference.
//!
//! Why: a bake evaluates each occluder against up to millions of texels, and
//! in the reference a third of the work of a contributing pair depends only on
//! the occluder (n_P, the offset vertices q_i, the falloff's recomputed n_P
//! and its three edge normals m_i: five cross products, four square roots and
//! four divisions). [`PreparedOccluder::new`] computes those with the same
//! operations, in the same order, as the reference; [`PreparedOccluder::occlusion`]
//! then runs the reference's per-receiver operations on them. The early outs
//! (front test, each falloff factor, the tangent-plane clip) are the
//! reference's own comparisons on the reference's own values, merely taken in
//! the order cheapest first; since each of them makes the result exactly 0.0
//! and none has side effects, the order cannot change the answer. Rust never
//! contracts `a * b + c` into a fused multiply-add, so the same operations give
//! the same bits; the tests below compare the two bit for bit.
//!
//! This is CPU-only: the WGSL stays the single source of the function, and the
//! reference stays its line-by-line mirror.

#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    clippy::manual_clamp,
    clippy::needless_range_loop,
    reason = "as the reference: `!(a > b)` is NaN-aware on purpose, `max(lo).min(hi)` drops a NaN where `clamp` keeps it, and index loops read like the WGSL"
)]

use crate::reference::{aov_clip_polygon, aov_lambert, AoParams, AOV_EDGE_EPS, AOV_INV_TWO_PI};
use glam::Vec3;

/// The receiver-independent half of the reference's `aov_occlusion` for one
/// occluder triangle.
#[derive(Clone, Copy, Debug)]
pub struct PreparedOccluder {
    /// False when the reference returns 0 for every receiver: `!(area2 > 0)`
    /// on the input triangle.
    valid: bool,
    /// n_P of the input triangle (`e / area2`).
    n_p: Vec3,
    /// Offset vertices `p_i - offset * n_P`.
    q: [Vec3; 3],
    /// False when the falloff is 0 for every receiver (δ finite and the
    /// offset triangle degenerate in f32).
    falloff_valid: bool,
    /// n_P recomputed from the offset vertices, as `aov_falloff` does.
    falloff_n: Vec3,
    /// The falloff's inward edge normals `normalize(n_P' x (q_{i+1} - q_i))`.
    m: [Vec3; 3],
}

impl PreparedOccluder {
    /// Prepares triangle `(p0, p1, p2)` (front side = direction of
    /// `(p1 - p0) x (p2 - p0)`) for `params`.
    pub fn new(p0: Vec3, p1: Vec3, p2: Vec3, params: &AoParams) -> Self {
        // aov_occlusion: e, area2, n_P, q_i.
        let e = (p1 - p0).cross(p2 - p0);
        let area2 = e.length();
        let valid = area2 > 0.0;
        let n_p = e / area2;
        let q = [
            p0 - params.offset * n_p,
            p1 - params.offset * n_p,
            p2 - params.offset * n_p,
        ];
        // aov_falloff(x, q0, q1, q2, inv): its own e, area2, n_P and m_i.
        let e = (q[1] - q[0]).cross(q[2] - q[0]);
        let area2 = e.length();
        let falloff_valid = params.inv_max_distance == 0.0 || area2 > 0.0;
        let falloff_n = e / area2;
        let m = std::array::from_fn(|i| {
            let j = if i == 2 { 0 } else { i + 1 };
            let c = falloff_n.cross(q[j] - q[i]);
            c / c.length()
        });
        PreparedOccluder {
            valid,
            n_p,
            q,
            falloff_valid,
            falloff_n,
            m,
        }
    }

    /// Exactly `aov_occlusion(x, n, p0, p1, p2, *params)` for the triangle this
    /// was prepared from, and the same `params`.
    #[inline]
    pub fn occlusion(&self, x: Vec3, n: Vec3, params: &AoParams) -> f32 {
        self.occlusion_counted(x, n, params).0
    }

    /// [`Self::occlusion`], and whether the pair got past every early out to
    /// the clipped Lambert sum (the expensive part).
    #[inline]
    pub fn occlusion_counted(&self, x: Vec3, n: Vec3, params: &AoParams) -> (f32, bool) {
        if !self.valid {
            return (0.0, false);
        }
        let q = &self.q;
        // One-sided occluder (spec 2.1).
        let h = (x - q[0]).dot(self.n_p);
        if !(h > params.eps_front) {
            return (0.0, false);
        }
        // aov_form_factor's reject: every vertex below the tangent plane.
        let a0 = q[0] - x;
        let a1 = q[1] - x;
        let a2 = q[2] - x;
        let s0 = a0.dot(n);
        let s1 = a1.dot(n);
        let s2 = a2.dot(n);
        if !(s0 >= params.eps_clip || s1 >= params.eps_clip || s2 >= params.eps_clip) {
            return (0.0, false);
        }
        // aov_falloff, factor by factor; a factor is in [0, 1] (never NaN:
        // `max` drops a NaN), so once g is 0 it stays 0.
        let inv = params.inv_max_distance;
        let mut g: f32 = 1.0;
        if inv != 0.0 {
            if !self.falloff_valid {
                return (0.0, false);
            }
            for i in 0..3 {
                let d = (q[i] - x).dot(self.m[i]);
                g *= (1.0 - d * inv).max(0.0).min(1.0);
                if !(g > 0.0) {
                    return (0.0, false);
                }
            }
            let h = (x - q[0]).dot(self.falloff_n);
            g *= (1.0 - h * inv).max(0.0).min(1.0);
            if !(g > 0.0) {
                return (0.0, false);
            }
        }
        // Wholly above the tangent plane, the clip returns (a0, a1, a2)
        // unchanged: the same three-edge Lambert sum, without the polygon.
        let ff = if s0 >= 0.0 && s1 >= 0.0 && s2 >= 0.0 {
            let sum = lambert_edge(0.0, a0, a1, n);
            let sum = lambert_edge(sum, a1, a2, n);
            lambert_edge(sum, a2, a0, n) * AOV_INV_TWO_PI
        } else {
            aov_lambert(aov_clip_polygon(a0, a1, a2, s0, s1, s2), n)
        };
        ((g * ff).max(0.0).min(1.0), true)
    }
}

/// One edge (a, b) of the reference's `aov_lambert` loop, added to `sum`: the
/// same guard and the same operations in the same order.
#[inline(always)]
fn lambert_edge(sum: f32, a: Vec3, b: Vec3, n: Vec3) -> f32 {
    let c = b.cross(a);
    let c2 = c.dot(c);
    let ab = a.dot(b);
    if c2 > 0.0 && (ab < 0.0 || c2 > AOV_EDGE_EPS * AOV_EDGE_EPS * a.dot(a) * b.dot(b)) {
        let cl = c2.sqrt();
        let theta = cl.atan2(ab);
        sum + theta * n.dot(c) / cl
    } else {
        sum
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::aov_occlusion;

    /// xorshift64*, mapped to [-1, 1).
    fn rng(mut s: u64) -> impl FnMut() -> f32 {
        move || {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            let r = s.wrapping_mul(0x2545_F491_4F6C_DD1D);
            ((r >> 40) as f32 / (1u64 << 23) as f32) - 1.0
        }
    }

    fn check(x: Vec3, n: Vec3, t: [Vec3; 3], params: &AoParams, nonzero: &mut usize) {
        let want = aov_occlusion(x, n, t[0], t[1], t[2], *params);
        let got = PreparedOccluder::new(t[0], t[1], t[2], params).occlusion(x, n, params);
        assert_eq!(
            got.to_bits(),
            want.to_bits(),
            "x {x} n {n} t {t:?} {params:?}: prepared {got}, reference {want}"
        );
        *nonzero += (want > 0.0) as usize;
    }

    /// Random triangles and receivers at three scales, δ finite and infinite:
    /// every result equals the reference bit for bit, and many are non-zero.
    #[test]
    fn prepared_is_bit_identical_to_the_reference() {
        let mut r = rng(0xA0BA_CE01);
        let mut nonzero = 0;
        let cases = 300_000;
        for k in 0..cases {
            let scale = [0.01f32, 1.0, 300.0][k % 3];
            let delta = match k % 4 {
                0 => None,
                _ => Some(scale * (0.05 + 2.0 * r().abs())),
            };
            let params = AoParams::for_scene(3.0 * scale, delta);
            let c = Vec3::new(r(), r(), r()) * scale * 10.0;
            let t: [Vec3; 3] = std::array::from_fn(|_| c + Vec3::new(r(), r(), r()) * scale);
            let x = c + Vec3::new(r(), r(), r()) * scale * 1.5;
            let n = Vec3::new(r(), r(), r()).normalize_or(Vec3::Z);
            check(x, n, t, &params, &mut nonzero);
        }
        assert!(nonzero > cases / 10, "only {nonzero} non-zero terms");
    }

    /// Edge cases: degenerate and nearly degenerate triangles, receivers on
    /// the plane, at the falloff's edges and at the clip threshold, NaN and
    /// infinite inputs.
    #[test]
    fn prepared_matches_the_reference_on_edge_cases() {
        let mut r = rng(0xED6E);
        let mut nonzero = 0;
        let params = [
            AoParams::for_scene(3.0, Some(0.5)),
            AoParams::for_scene(3.0, None),
            AoParams::exact(),
            AoParams {
                inv_max_distance: 2.0,
                eps_front: 0.0,
                eps_clip: 0.0,
                offset: 0.0,
            },
        ];
        let tris = [
            [Vec3::ZERO, Vec3::X, Vec3::Y],
            [Vec3::ZERO, Vec3::X, Vec3::X * 2.0], // collinear
            [Vec3::ZERO, Vec3::ZERO, Vec3::Y],    // repeated vertex
            [Vec3::ZERO, Vec3::X, Vec3::new(0.5, 1e-20, 0.0)], // area underflows
            [Vec3::ZERO, Vec3::X * 1e-3, Vec3::Y * 1e-3], // tiny
            [Vec3::new(f32::NAN, 0.0, 0.0), Vec3::X, Vec3::Y],
            [Vec3::new(f32::INFINITY, 0.0, 0.0), Vec3::X, Vec3::Y],
        ];
        for p in &params {
            for t in &tris {
                for _ in 0..2_000 {
                    // Receivers near the plane z = 0 and near the falloff edges.
                    let x = Vec3::new(r() * 1.5, r() * 1.5, -r().abs() * 0.6)
                        * [1.0, 1e-4, 1e-6][(r().abs() * 3.0) as usize % 3];
                    let n = Vec3::new(r(), r(), r()).normalize_or(Vec3::NEG_Z);
                    // Both windings.
                    check(x, n, *t, p, &mut nonzero);
                    check(x, n, [t[0], t[2], t[1]], p, &mut nonzero);
                }
            }
            let x = Vec3::new(0.2, 0.2, f32::NAN);
            check(x, Vec3::NEG_Z, tris[0], p, &mut nonzero);
            check(
                Vec3::new(0.2, 0.2, -0.1),
                Vec3::splat(f32::NAN),
                tris[0],
                p,
                &mut nonzero,
            );
        }
        assert!(nonzero > 1_000, "only {nonzero} non-zero terms");
    }
}
