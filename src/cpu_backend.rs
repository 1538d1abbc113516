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
/// texel: the per-texel half of culling (the tile plan is the per-tile half;
/// `--cull none` skips both). It only skips a pair when the reference would
/// certainly return 0.0: behind the (offset) plane, farther than δ from the
/// plane or outside an edge's side face, where g_P = 0, or wholly below the
/// receiver's tangent plane (`max_i s_i < eps_clip`), where the clipped form
/// factor is 0; each with a margin of 1e-5 of the largest coordinate involved
/// (plus 1e-4·δ for the distance rules), far above the rounding of either side.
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
    fn may_contribute(
        &self,
        x: Vec3,
        nr: Vec3,
        params: &AoParams,
        delta: f32,
        margin: f32,
    ) -> bool {
        if !self.valid {
            return true; // let the reference decide (it returns 0 for degenerate input)
        }
        // Slack for rounding: the reference computes its own q_i and n_P, whose
        // errors scale with the coordinates (a unit of the last place of the
        // largest), not with the distances between them (Sponza 1024²: a pair
        // 1.7e-7 below eps_front at |x| = 6.6 contributed 6e-7).
        let mut scale = x.abs().max_element();
        for c in &self.corners {
            scale = scale
                .max(c.abs().max_element())
                .max((*c - x).abs().max_element());
        }
        let slack = 1e-5 * scale + f32::MIN_POSITIVE;
        let h = (x - self.q0).dot(self.n);
        // The reference needs h > eps_front.
        if h < params.eps_front - slack {
            return false;
        }
        if delta.is_finite() {
            if h > delta + margin + slack {
                return false;
            }
            for i in 0..3 {
                if (self.corners[i] - x).dot(self.edge_normals[i]) > delta + margin + slack {
                    return false;
                }
            }
        }
        // Horizon: every offset vertex below the receiver's tangent plane.
        let s_max = self
            .corners
            .iter()
            .map(|c| (*c - x).dot(nr))
            .fold(f32::MIN, f32::max);
        !(s_max < params.eps_clip - slack)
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
    let exhaustive = plan.exhaustive;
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
                        if !exhaustive && !pre[ti].may_contribute(x, n, &params, delta, margin) {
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

/// A pair the culled bake skips although its term is not exactly 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkippedPair {
    /// Texel index (row-major).
    pub texel: usize,
    /// Occluder index.
    pub occluder: usize,
    /// The term the exhaustive bake adds for it.
    pub value: f32,
    /// Whether the tile plan dropped it (else the per-texel prefilter did).
    pub by_plan: bool,
}

/// Audit of culling on a real input: evaluates every (covered texel,
/// occluder) pair and lists those the plan or the prefilter skips whose
/// term is not 0.0 (none, if culling is exact). Costs an exhaustive bake.
pub fn skipped_contributions(
    gbuffer: &TexelBuffer,
    occluders: &[[Vec3; 3]],
    params: AoParams,
    plan: &CullPlan,
) -> Vec<SkippedPair> {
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
    let (tile, per_row, w) = (
        plan.tile as usize,
        plan.tiles_per_row as usize,
        gbuffer.width,
    );
    (0..gbuffer.covered.len())
        .into_par_iter()
        .filter(|&k| gbuffer.covered[k])
        .flat_map_iter(|k| {
            let (i, j) = (k % w, k / w);
            let (x, n) = (gbuffer.position[k], gbuffer.normal[k]);
            let mut planned = vec![false; occluders.len()];
            for &(first, mask) in &per_tile[(j / tile) * per_row + i / tile] {
                let mut bits = mask;
                while bits != 0 {
                    planned[(first + bits.trailing_zeros()) as usize] = true;
                    bits &= bits - 1;
                }
            }
            let pre = &pre;
            let params = &params;
            occluders.iter().enumerate().filter_map(move |(ti, t)| {
                let value = aov_occlusion(x, n, t[0], t[1], t[2], *params);
                let by_plan = !planned[ti];
                let skipped = by_plan || !pre[ti].may_contribute(x, n, params, delta, 1e-4 * delta);
                (skipped && value != 0.0).then_some(SkippedPair {
                    texel: k,
                    occluder: ti,
                    value,
                    by_plan,
                })
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One pair through the prefilter and the reference: a skipped pair must
    /// give exactly 0. Counts (skipped, kept with a non-zero term).
    fn check_pair(
        t: &[Vec3; 3],
        x: Vec3,
        n: Vec3,
        params: &AoParams,
        delta: f32,
        counts: &mut (usize, usize),
    ) {
        let ao = aov_occlusion(x, n, t[0], t[1], t[2], *params);
        if Prefilter::new(t, params).may_contribute(x, n, params, delta, 1e-4 * delta) {
            counts.1 += (ao > 0.0) as usize;
        } else {
            counts.0 += 1;
            assert_eq!(
                ao, 0.0,
                "skipped a contributing pair: x {x} n {n} t {t:?} δ {delta}"
            );
        }
    }

    #[test]
    fn prefilter_only_skips_pairs_that_contribute_nothing() {
        let mut rnd = crate::test_rng::signed(0x5EEDu64);
        let mut counts = (0, 0);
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
            check_pair(&t, x, n, &params, d, &mut counts);
        }
        // Both branches are exercised.
        assert!(
            counts.0 > 5_000 && counts.1 > 2_000,
            "skipped, kept: {counts:?}"
        );
    }

    /// Occluders grazing the receiver's tangent plane (the highest vertex
    /// within ±2·eps_clip of eps_clip): the horizon rule skips only pairs the
    /// reference clips to 0, and it does skip some of them.
    #[test]
    fn horizon_prefilter_is_exact_at_the_clip_threshold() {
        let mut rnd = crate::test_rng::signed(0xC11Fu64);
        let params = AoParams::for_scene(3.0, None);
        let mut counts = (0, 0);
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
            check_pair(&t, x, n, &params, f32::INFINITY, &mut counts);
        }
        assert!(
            counts.0 > 5_000 && counts.1 > 2_000,
            "skipped, kept: {counts:?}"
        );
    }

    /// Receivers a hair above or below eps_front in front of small occluders
    /// far from the origin, where the rounding of the reference's own offset
    /// plane is larger than the distances involved: the front rule must allow
    /// for it.
    #[test]
    fn front_prefilter_is_exact_far_from_the_origin() {
        let mut rnd = crate::test_rng::signed(0xFA2u64);
        let params = AoParams::for_scene(1.0, Some(0.5));
        let mut counts = (0, 0);
        for k in 0..400_000 {
            let c = Vec3::new(rnd(), rnd(), rnd()) * 40.0;
            let t: [Vec3; 3] = std::array::from_fn(|_| c + Vec3::new(rnd(), rnd(), rnd()) * 0.1);
            let np = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
            if np == Vec3::ZERO {
                continue;
            }
            let centroid = (t[0] + t[1] + t[2]) / 3.0;
            let q = centroid - params.offset * np;
            // Height above the offset plane: mostly eps_front ± about one unit
            // in the last place of c; one in four well below it (skipped).
            let scale = c.abs().max_element();
            let h = if k % 4 == 0 {
                params.eps_front - (2.0 + rnd()) * 1e-5 * scale
            } else {
                params.eps_front + rnd() * 3e-7 * scale
            };
            let x = q + np * h;
            let n = (np + Vec3::new(rnd(), rnd(), rnd()) * 0.5).normalize_or(np);
            check_pair(&t, x, n, &params, 0.5, &mut counts);
        }
        assert!(
            counts.0 > 1_000 && counts.1 > 1_000,
            "skipped, kept: {counts:?}"
        );
    }
}
