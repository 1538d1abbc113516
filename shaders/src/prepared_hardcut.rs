//! [`aov_hardcut_occlusion`](crate::hardcut::aov_hardcut_occlusion) with its
//! per-occluder half computed once: the CPU backend's fast path for the hard
//! cut, bit-identical to the reference.
//!
//! Why: the default bake evaluates the hard-cut term for every pair its cull
//! plan keeps, and in the reference each pair first recomputes what depends
//! on the occluder alone: n_P (a cross product, a square root and a
//! division), the offset vertices, and P's bounding sphere for the ball's
//! early zero (a square root more). [`PreparedHardcut::new`] computes those
//! once, with the reference's operations in the reference's order, for both
//! of the reference's cases (P lifted by the offset, and P flipped where it
//! stands for a receiver behind its plane); [`PreparedHardcut::occlusion`]
//! then runs the reference's per-receiver operations on them. Rust never
//! contracts `a * b + c` into a fused multiply-add, so the same operations
//! give the same bits; the tests compare the two bit for bit.
//!
//! This is CPU-only, as [`crate::prepared`]: the WGSL stays the single
//! source of the function, and [`crate::hardcut`] its line-by-line mirror.

#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    clippy::manual_clamp,
    reason = "as the reference: `!(a > b)` is NaN-aware on purpose, and `max(lo).min(hi)` is its clamp"
)]

use crate::hardcut::aov_hardcut_clipped;
use crate::reference::{aov_form_factor, AoParams};
use glam::Vec3;

/// The receiver-independent half of `aov_hardcut_occlusion` for one
/// occluder triangle.
#[derive(Clone, Copy, Debug)]
pub struct PreparedHardcut {
    /// False when the reference returns 0 for every receiver: `!(area2 > 0)`.
    valid: bool,
    /// n_P of the input triangle (`e / area2`).
    n_p: Vec3,
    /// The input vertices, for a receiver behind P's plane (P flipped).
    p: [Vec3; 3],
    /// Offset vertices `p_i - offset * n_P`.
    q: [Vec3; 3],
    /// Bounding sphere (centre, radius) of the offset triangle `q`.
    lifted: (Vec3, f32),
    /// Bounding sphere of the flipped triangle `(p0, p2, p1)`.
    flipped: (Vec3, f32),
}

/// The reference's bounding sphere of `(q0, q1, q2)`: the centroid and the
/// largest distance from it to a vertex, operation for operation.
fn sphere(q0: Vec3, q1: Vec3, q2: Vec3) -> (Vec3, f32) {
    let c = (q0 + q1 + q2) * (1.0 / 3.0);
    let r = (q0 - c)
        .dot(q0 - c)
        .max((q1 - c).dot(q1 - c))
        .max((q2 - c).dot(q2 - c))
        .sqrt();
    (c, r)
}

impl PreparedHardcut {
    /// Prepares triangle `(p0, p1, p2)` (front side = direction of
    /// `(p1 - p0) x (p2 - p0)`) for `params`.
    pub fn new(p0: Vec3, p1: Vec3, p2: Vec3, params: &AoParams) -> Self {
        let e = (p1 - p0).cross(p2 - p0);
        let area2 = e.length();
        let n_p = e / area2;
        let q = [
            p0 - params.offset * n_p,
            p1 - params.offset * n_p,
            p2 - params.offset * n_p,
        ];
        PreparedHardcut {
            valid: area2 > 0.0,
            n_p,
            p: [p0, p1, p2],
            q,
            lifted: sphere(q[0], q[1], q[2]),
            flipped: sphere(p0, p2, p1),
        }
    }

    /// Exactly `aov_hardcut_occlusion(x, n, p0, p1, p2, *params)` for the
    /// triangle this was prepared from, and the same `params`.
    #[inline]
    pub fn occlusion(&self, x: Vec3, n: Vec3, params: &AoParams) -> f32 {
        if !self.valid {
            return 0.0;
        }
        let mut n_p = self.n_p;
        let [mut q0, mut q1, mut q2] = self.q;
        let mut h = (x - q0).dot(n_p);
        if !(h > params.eps_front) {
            return 0.0;
        }
        let [p0, p1, p2] = self.p;
        let h0 = (x - p0).dot(n_p);
        let mut bound = self.lifted;
        if !(h0 > -0.25 * params.offset) {
            q0 = p0;
            q1 = p2;
            q2 = p1;
            n_p = -n_p;
            h = -h0;
            bound = self.flipped;
        }
        if params.inv_max_distance == 0.0 {
            let ff = aov_form_factor(x, n, q0, q1, q2, params.eps_clip);
            return ff.max(0.0).min(1.0);
        }
        if !(params.inv_max_distance > 0.0) {
            return 0.0;
        }
        let delta = 1.0 / params.inv_max_distance;
        let rho2 = (delta - h) * (delta + h);
        if !(rho2 > 0.0) {
            return 0.0;
        }
        let (c, r) = bound;
        let xc = x - c;
        if xc.dot(xc) > 1.001 * (delta + r) * (delta + r) {
            return 0.0;
        }
        aov_hardcut_clipped(x, n, q0, q1, q2, n_p, h, delta, rho2, params.eps_clip)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hardcut::aov_hardcut_occlusion;

    /// A small deterministic generator in [-1, 1) (splitmix64).
    fn signed(mut state: u64) -> impl FnMut() -> f32 {
        move || {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 40) as f32 / (1u64 << 23) as f32 - 1.0
        }
    }

    /// Random pairs, a third of them at δ = ∞, a third of the receivers
    /// within a few offsets of the occluder's plane (both of the reference's
    /// cases, lifted and flipped), some triangles degenerate: the prepared
    /// term equals the reference bit for bit, and every branch is taken.
    #[test]
    fn prepared_hardcut_is_the_reference_bit_for_bit() {
        let mut rnd = signed(0x4A2D_CA75);
        let (mut zero, mut nonzero, mut flipped) = (0, 0, 0);
        for k in 0..200_000 {
            let delta = if k % 3 == 0 {
                None
            } else {
                Some(0.05 + 2.0 * rnd().abs())
            };
            let params = AoParams::for_scene(3.0, delta);
            let mut t = [
                Vec3::new(rnd(), rnd(), rnd()),
                Vec3::new(rnd(), rnd(), rnd()),
                Vec3::new(rnd(), rnd(), rnd()),
            ];
            if k % 97 == 0 {
                t[2] = t[0] + 0.5 * (t[1] - t[0]);
            }
            let n_p = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
            let x = if k % 3 == 1 {
                let w = Vec3::new(rnd().abs(), rnd().abs(), rnd().abs());
                let on = (w.x * t[0] + w.y * t[1] + w.z * t[2]) / (w.x + w.y + w.z + 1e-6);
                let v = 0.3 * Vec3::new(rnd(), rnd(), rnd());
                on + n_p * (3.0 * params.offset * rnd()) + (v - n_p * v.dot(n_p))
            } else {
                Vec3::new(rnd(), rnd(), rnd()) * 1.5
            };
            let n = Vec3::new(rnd(), rnd(), rnd()).normalize_or(Vec3::Z);
            let want = aov_hardcut_occlusion(x, n, t[0], t[1], t[2], params);
            let got = PreparedHardcut::new(t[0], t[1], t[2], &params).occlusion(x, n, &params);
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "x {x} n {n} t {t:?} {params:?}: prepared {got}, reference {want}"
            );
            if want > 0.0 {
                nonzero += 1;
                flipped += ((x - t[0]).dot(n_p) <= -0.25 * params.offset) as usize;
            } else {
                zero += 1;
            }
        }
        assert!(
            zero > 20_000 && nonzero > 20_000 && flipped > 500,
            "zero {zero}, non-zero {nonzero}, flipped {flipped}"
        );
    }
}
