//! CPU backend: the same occlusion sum as the GPU pass, from the Rust reference.
//!
//! Why it exists: asset pipelines often run on CI servers without a GPU, and the
//! tests need an independent evaluation to hold the WGSL to. It evaluates the
//! f32 mirror of `occlusion.wgsl` (`aobake_shaders::reference`) for every
//! (covered texel, occluder) pair, rayon-parallel over rows, summing in the
//! same order as the GPU's blend (occluder order) so the two agree closely.

use aobake_shaders::reference::aov_occlusion;
use aobake_shaders::AoParams;
use glam::Vec3;
use rayon::prelude::*;

use crate::cull::CullPlan;

/// Per-occluder data for a conservative early out, computed once instead of per
/// texel. It only skips a pair when the reference would certainly return 0.0:
/// behind the (offset) plane, or farther than δ (with a 1e-4·δ margin, far above
/// rounding) from the plane or outside an edge's side face, where g_P = 0, or
/// wholly below the receiver's tangent plane (`max_i s_i < eps_clip`, with a
/// rounding margin), where the clipped form factor is 0.
/// The reference is still what evaluates every pair it lets through, so sums
/// are unchanged bit for bit.
struct Prefilter {
    q0: Vec3,
    n: Vec3,
    corners: [Vec3; 3],
    edge_normals: [Vec3; 3],
    valid: bool,
}

impl Prefilter {
    fn new(t: &[Vec3; 3], params: &AoParams) -> Self {
        let e = (t[1] - t[0]).cross(t[2] - t[0]);
        let n = e.normalize_or_zero();
        let shift = params.offset * n;
        let corners = [t[0] - shift, t[1] - shift, t[2] - shift];
        let edge_normals = std::array::from_fn(|i| {
            n.cross(corners[(i + 1) % 3] - corners[i])
                .normalize_or_zero()
        });
        Prefilter {
            q0: corners[0],
            n,
            corners,
            edge_normals,
            valid: n != Vec3::ZERO && e.is_finite(),
        }
    }

    /// False when the pair certainly contributes nothing.
    #[inline]
    fn may_contribute(&self, x: Vec3, nr: Vec3, params: &AoParams, delta: f32, margin: f32) -> bool {
        if !self.valid {
            return true; // let the reference decide (it returns 0 for degenerate input)
        }
        let h = (x - self.q0).dot(self.n);
        // The reference needs h > eps_front; allow rounding slack below it.
        if h < params.eps_front - 1e-6 * (x - self.q0).length() - f32::MIN_POSITIVE {
            return false;
        }
        if delta.is_finite() {
            if h > delta + margin {
                return false;
            }
            for i in 0..3 {
                if (self.corners[i] - x).dot(self.edge_normals[i]) > delta + margin {
                    return false;
                }
            }
        }
        // Horizon: the reference computes s_i = (q_i - x)·n from its own q_i;
        // the slack covers the rounding of both (orders of magnitude above it).
        let mut s_max = f32::MIN;
        let mut scale = x.abs().max_element();
        for c in &self.corners {
            let a = *c - x;
            s_max = s_max.max(a.dot(nr));
            scale = scale.max(a.abs().max_element()).max(c.abs().max_element());
        }
        !(s_max < params.eps_clip - 1e-5 * scale)
    }
}
use crate::gpu::TexelSums;
use crate::texel_raster::TexelBuffer;

/// Per texel: Σ sat(g_P·AO_P) over the occluders the plan assigns to its tile
/// (ascending, as the exhaustive sum, summed per disjoint group), or −1 where
/// uncovered, and the largest group sum (as the GPU pass).
/// `progress(done_rows, total_rows)` is called as rows finish (from worker threads).
pub fn occlusion_sum(
    gbuffer: &TexelBuffer,
    occluders: &[[Vec3; 3]],
    params: AoParams,
    plan: &CullPlan,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> TexelSums {
    let per_tile = plan.per_tile();
    let pre: Vec<Prefilter> = occluders
        .iter()
        .map(|t| Prefilter::new(t, &params))
        .collect();
    let delta = if params.inv_max_distance > 0.0 {
        1.0 / params.inv_max_distance
    } else {
        f32::INFINITY
    };
    let margin = 1e-4 * delta;
    let tile = plan.tile as usize;
    let per_row = plan.tiles_per_row as usize;
    let w = gbuffer.width;
    let total = gbuffer.height as u64;
    let done = std::sync::atomic::AtomicU64::new(0);
    let useful = std::sync::atomic::AtomicU64::new(0);
    let evaluated = std::sync::atomic::AtomicU64::new(0);
    let mut sums = vec![-1.0f32; w * gbuffer.height];
    let mut maxes = vec![0.0f32; w * gbuffer.height];
    sums.par_chunks_mut(w)
        .zip(maxes.par_chunks_mut(w))
        .enumerate()
        .for_each(|(j, (row, row_max))| {
            if crate::cancel::requested() {
                return;
            }
            let (mut row_useful, mut row_evaluated) = (0u64, 0u64);
            for (i, (value, largest)) in row.iter_mut().zip(row_max.iter_mut()).enumerate() {
                let k = j * w + i;
                if !gbuffer.covered[k] {
                    continue;
                }
                let (x, n) = (gbuffer.position[k], gbuffer.normal[k]);
                let (mut sum, mut max) = (0.0f32, 0.0f32);
                for &(first, mask) in &per_tile[(j / tile) * per_row + i / tile] {
                    // The group's sum, then added whole: the GPU blends one
                    // fragment per (group, tile) in the same order.
                    let mut group = 0.0f32;
                    let mut bits = mask;
                    while bits != 0 {
                        let ti = (first + bits.trailing_zeros()) as usize;
                        bits &= bits - 1;
                        if !pre[ti].may_contribute(x, n, &params, delta, margin) {
                            continue;
                        }
                        row_evaluated += 1;
                        let t = &occluders[ti];
                        let ao = aov_occlusion(x, n, t[0], t[1], t[2], params);
                        group += ao;
                        row_useful += (ao > 0.0) as u64;
                    }
                    sum += group;
                    max = max.max(group);
                }
                *value = sum;
                *largest = max;
            }
            useful.fetch_add(row_useful, std::sync::atomic::Ordering::Relaxed);
            evaluated.fetch_add(row_evaluated, std::sync::atomic::Ordering::Relaxed);
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(d, total);
        });
    TexelSums {
        sum: sums,
        max: maxes,
        useful_pairs: Some(useful.into_inner()),
        evaluated_pairs: Some(evaluated.into_inner()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefilter_only_skips_pairs_that_contribute_nothing() {
        let mut seed = 0x5EEDu64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) as f32 / (1u64 << 31) as f32) * 2.0 - 1.0
        };
        let (mut skipped, mut kept_nonzero) = (0, 0);
        for k in 0..40_000 {
            let delta = if k % 3 == 0 {
                None
            } else {
                Some(0.2 + rnd().abs())
            };
            let params = AoParams::for_scene(3.0, delta);
            let t = [
                Vec3::new(rnd(), rnd(), rnd()),
                Vec3::new(rnd(), rnd(), rnd()),
                Vec3::new(rnd(), rnd(), rnd()),
            ];
            let x = Vec3::new(rnd(), rnd(), rnd()) * 1.5;
            let n = Vec3::new(rnd(), rnd(), rnd()).normalize_or(Vec3::Z);
            let d = delta.unwrap_or(f32::INFINITY);
            let ao = aov_occlusion(x, n, t[0], t[1], t[2], params);
            if Prefilter::new(&t, &params).may_contribute(x, n, &params, d, 1e-4 * d) {
                kept_nonzero += (ao > 0.0) as usize;
            } else {
                skipped += 1;
                assert_eq!(
                    ao, 0.0,
                    "skipped a contributing pair: x {x} t {t:?} δ {delta:?}"
                );
            }
        }
        // Both branches are exercised.
        assert!(
            skipped > 5_000 && kept_nonzero > 2_000,
            "skipped {skipped}, kept {kept_nonzero}"
        );
    }

    /// Occluders grazing the receiver's tangent plane (the highest vertex
    /// within ±2·eps_clip of eps_clip): the horizon rule skips only pairs the
    /// reference clips to 0, and it does skip some of them.
    #[test]
    fn horizon_prefilter_is_exact_at_the_clip_threshold() {
        let mut seed = 0xC11Fu64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) as f32 / (1u64 << 31) as f32) * 2.0 - 1.0
        };
        let params = AoParams::for_scene(3.0, None);
        let (mut skipped, mut kept_nonzero) = (0, 0);
        for _ in 0..40_000 {
            let x = Vec3::new(rnd(), rnd(), rnd()) * 20.0;
            let n = Vec3::new(rnd(), rnd(), rnd()).normalize_or(Vec3::Z);
            let (u, v) = (n.any_orthonormal_pair().0, n.any_orthonormal_pair().1);
            let top = params.eps_clip * (1.0 + 2.0 * rnd());
            // Vertices at heights ≤ top above the receiver's plane (before the
            // occluder's own offset, which the prefilter applies as the reference does).
            let t: [Vec3; 3] = std::array::from_fn(|k| {
                let h = if k == 0 { top } else { top - rnd().abs() * 0.5 };
                x + u * rnd() + v * rnd() + n * h
            });
            let ao = aov_occlusion(x, n, t[0], t[1], t[2], params);
            if Prefilter::new(&t, &params).may_contribute(x, n, &params, f32::INFINITY, 0.0) {
                kept_nonzero += (ao > 0.0) as usize;
            } else {
                skipped += 1;
                assert_eq!(ao, 0.0, "skipped a contributing pair: x {x} n {n} t {t:?}");
            }
        }
        assert!(
            skipped > 5_000 && kept_nonzero > 2_000,
            "skipped {skipped}, kept {kept_nonzero}"
        );
    }
}
