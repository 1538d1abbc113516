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
use crate::gpu::TexelSums;
use crate::texel_raster::TexelBuffer;

/// Per texel: Σ sat(g_P·AO_P) over the occluders the plan assigns to its tile
/// (ascending, as the exhaustive sum), or −1 where uncovered, and the largest
/// single term (as the GPU pass).
/// `progress(done_rows, total_rows)` is called as rows finish (from worker threads).
pub fn occlusion_sum(
    gbuffer: &TexelBuffer,
    occluders: &[[Vec3; 3]],
    params: AoParams,
    plan: &CullPlan,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> TexelSums {
    let per_tile = plan.per_tile();
    let tile = plan.tile as usize;
    let per_row = plan.tiles_per_row as usize;
    let w = gbuffer.width;
    let total = gbuffer.height as u64;
    let done = std::sync::atomic::AtomicU64::new(0);
    let mut sums = vec![-1.0f32; w * gbuffer.height];
    let mut maxes = vec![0.0f32; w * gbuffer.height];
    sums.par_chunks_mut(w)
        .zip(maxes.par_chunks_mut(w))
        .enumerate()
        .for_each(|(j, (row, row_max))| {
            if crate::cancel::requested() {
                return;
            }
            for (i, (value, largest)) in row.iter_mut().zip(row_max.iter_mut()).enumerate() {
                let k = j * w + i;
                if !gbuffer.covered[k] {
                    continue;
                }
                let (x, n) = (gbuffer.position[k], gbuffer.normal[k]);
                let (mut sum, mut max) = (0.0f32, 0.0f32);
                for &ti in &per_tile[(j / tile) * per_row + i / tile] {
                    let t = &occluders[ti as usize];
                    let ao = aov_occlusion(x, n, t[0], t[1], t[2], params);
                    sum += ao;
                    max = max.max(ao);
                }
                *value = sum;
                *largest = max;
            }
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(d, total);
        });
    TexelSums {
        sum: sums,
        max: maxes,
    }
}
