//! CPU backend: the same occlusion sum as the GPU pass, from the Rust reference.
//!
//! Why it exists: asset pipelines often run on CI servers without a GPU, and the
//! tests need an independent evaluation to hold the WGSL to. It evaluates the
//! f32 mirror of `occlusion.wgsl` (`aobake_shaders::reference`, or its
//! bit-identical prepared form `aobake_shaders::prepared`) for every planned
//! (covered texel, occluder) pair, rayon-parallel over rows, summing in the
//! same order as the GPU's blend (occluder order) so the two agree closely.

use aobake_shaders::hardcut::aov_hardcut_occlusion;
use aobake_shaders::prepared::PreparedOccluder;
use aobake_shaders::prepared_hardcut::PreparedHardcut;
use aobake_shaders::reference::aov_occlusion;
use aobake_shaders::AoParams;
use aobake_shaders::Falloff;
use glam::Vec3;
use rayon::prelude::*;

use crate::stages::plan::CullPlan;

use crate::gpu::TexelSums;
use crate::stages::gbuffer::TexelBuffer;

/// Per texel: Σ sat(g_P·AO_P) over the occluders the plan assigns to its tile
/// (ascending, as the exhaustive sum, summed per disjoint group), or −1 where
/// uncovered, and the largest group sum (as the GPU pass).
///
/// The culled path evaluates each pair with [`PreparedOccluder`] (the
/// reference with its per-occluder half hoisted, bit-identical); an exhaustive
/// plan (`--cull none`, the seed's method) calls the reference itself for
/// every pair. The hard cut always takes [`PreparedHardcut`] (bit-identical
/// to its reference too).
/// `progress(done_rows, total_rows)` is called as rows finish (from worker threads).
pub fn occlusion_sum(
    gbuffer: &TexelBuffer,
    occluders: &[[Vec3; 3]],
    params: AoParams,
    plan: &CullPlan,
    falloff: Falloff,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> TexelSums {
    let per_tile = plan.per_tile();
    let exhaustive = plan.exhaustive;
    let (prepared, prepared_hard) = match falloff {
        Falloff::HardCut => (Vec::new(), prepare_hardcut(occluders, &params)),
        Falloff::Linear => (prepare(occluders, &params), Vec::new()),
    };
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
                        let ao = if falloff == Falloff::HardCut {
                            row_evaluated += 1;
                            prepared_hard[ti].occlusion(x, n, &params)
                        } else if exhaustive {
                            row_evaluated += 1;
                            let t = &occluders[ti];
                            aov_occlusion(x, n, t[0], t[1], t[2], params)
                        } else {
                            let (ao, full) = prepared[ti].occlusion_counted(x, n, &params);
                            row_evaluated += full as u64;
                            ao
                        };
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

/// One [`PreparedOccluder`] per occluder, in parallel.
fn prepare(occluders: &[[Vec3; 3]], params: &AoParams) -> Vec<PreparedOccluder> {
    occluders
        .par_iter()
        .map(|t| PreparedOccluder::new(t[0], t[1], t[2], params))
        .collect()
}

/// One [`PreparedHardcut`] per occluder, in parallel.
fn prepare_hardcut(occluders: &[[Vec3; 3]], params: &AoParams) -> Vec<PreparedHardcut> {
    occluders
        .par_iter()
        .map(|t| PreparedHardcut::new(t[0], t[1], t[2], params))
        .collect()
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
}

/// Audit of the tile plan on a real input: evaluates every (covered texel,
/// occluder) pair with the reference term of `falloff` and lists those the plan does not assign
/// to the texel's tile whose term is not 0.0 (none, if culling is exact). The
/// per-pair early outs need no audit: they are the reference's own tests
/// ([`PreparedOccluder`] is bit-identical to it). Costs an exhaustive bake.
/// Texels of the plan's ray tiles are left out: rays evaluate them.
pub fn skipped_contributions(
    gbuffer: &TexelBuffer,
    occluders: &[[Vec3; 3]],
    params: AoParams,
    plan: &CullPlan,
    falloff: Falloff,
) -> Vec<SkippedPair> {
    let per_tile = plan.per_tile();
    let (tile, per_row, w) = (
        plan.tile as usize,
        plan.tiles_per_row as usize,
        gbuffer.width,
    );
    (0..gbuffer.covered.len())
        .into_par_iter()
        // Rays evaluate the plan's ray tiles: their sums are not used.
        .filter(|&k| gbuffer.covered[k] && !plan.ray_tiles.texel(k % w, k / w))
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
            occluders.iter().enumerate().filter_map(move |(ti, t)| {
                if planned[ti] {
                    return None;
                }
                let value = match falloff {
                    Falloff::HardCut => aov_hardcut_occlusion(x, n, t[0], t[1], t[2], params),
                    Falloff::Linear => aov_occlusion(x, n, t[0], t[1], t[2], params),
                };
                (value != 0.0).then_some(SkippedPair {
                    texel: k,
                    occluder: ti,
                    value,
                })
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One pair through the prepared fast path and the reference: the two
    /// must agree bit for bit. Counts (stopped by an early out, reached the
    /// Lambert sum with a non-zero term).
    fn check_pair(t: &[Vec3; 3], x: Vec3, n: Vec3, params: &AoParams, counts: &mut (usize, usize)) {
        let want = aov_occlusion(x, n, t[0], t[1], t[2], *params);
        let (got, full) =
            PreparedOccluder::new(t[0], t[1], t[2], params).occlusion_counted(x, n, params);
        assert_eq!(
            got.to_bits(),
            want.to_bits(),
            "x {x} n {n} t {t:?} {params:?}: prepared {got}, reference {want}"
        );
        if full {
            counts.1 += (want > 0.0) as usize;
        } else {
            counts.0 += 1;
        }
    }

    #[test]
    fn early_outs_only_skip_pairs_that_contribute_nothing() {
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
            check_pair(&t, x, n, &params, &mut counts);
        }
        // Both branches are exercised.
        assert!(
            counts.0 > 5_000 && counts.1 > 2_000,
            "skipped, kept: {counts:?}"
        );
    }

    /// Occluders grazing the receiver's tangent plane (the highest vertex
    /// within ±2·eps_clip of eps_clip): the horizon early out agrees with the
    /// reference, and it does stop some pairs.
    #[test]
    fn horizon_early_out_is_exact_at_the_clip_threshold() {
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
            check_pair(&t, x, n, &params, &mut counts);
        }
        assert!(
            counts.0 > 5_000 && counts.1 > 2_000,
            "skipped, kept: {counts:?}"
        );
    }

    /// Receivers a hair above or below eps_front in front of small occluders
    /// far from the origin, where the rounding of the offset plane is larger
    /// than the distances involved (the case that caught the old margin-based
    /// prefilter, which skipped a pair worth 6e-7 on Sponza): the front early
    /// out agrees with the reference bit for bit.
    #[test]
    fn front_early_out_is_exact_far_from_the_origin() {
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
            check_pair(&t, x, n, &params, &mut counts);
        }
        assert!(
            counts.0 > 1_000 && counts.1 > 1_000,
            "skipped, kept: {counts:?}"
        );
    }
}
