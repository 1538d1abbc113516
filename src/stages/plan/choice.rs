//! The method choice per tile: a tile whose texels each see more occluders
//! than a set of rays costs is traced by rays instead of summed.
//!
//! Why: the analytic sum costs one term per (texel, occluder) pair, and the
//! pairs grow with triangle density: on dragon-100k (512², δ = 10% of the
//! diagonal) a covered texel evaluated 17,800 occluders, 204 s of a 250 s
//! bake, while 512 rays per texel (each a BVH walk, log N) took 3.9 s at
//! 256² against the sum's 47 s. Where the sum and the rays compute the same
//! quantity (the hard cut at δ with the union of the occluders: binary
//! visibility, front faces) the choice changes the time and the kind of
//! error (none where the sum is exact, stratified noise where rays are used),
//! not the answer. The limit is measured in pairs: one ray costs about
//! [`PAIRS_PER_RAY`] sum terms, so a tile is traced when its texels each meet
//! more than `rays × PAIRS_PER_RAY` occluders.
//!
//! The count is the plan's own: the occluders that pass the plan's culling
//! rules for the tile (the pairs the sum would evaluate), found through a BVH
//! over the occluders' volume boxes and stopped at the limit. With a large
//! limit it is taken over every k-th occluder only (k = limit /
//! [`SAMPLED_LIMIT`], at most [`MAX_STRIDE`]) and scaled by k: the choice is
//! a cost estimate, and testing every candidate took 5 s of a 34 s bake
//! (dragon-100k at 512², about 15,000 candidates per tile within δ). It is
//! deterministic, and made on the tile grid of [`super::tile_size`] whatever
//! the cull mode, so `--cull none` chooses the same tiles and gives the same
//! map.

use aobake_shaders::AoParams;
use glam::Vec3;
use rayon::prelude::*;

use super::index::TileIndex;
use super::rules::{all_below_horizon, overlaps, Reach};
use super::tiles::TileBounds;
use crate::distance::Delta;
use crate::scene::Aabb;

/// Sum terms one ray costs (CPU, 2 cores, dragon-100k at 512²: 0.14 µs per
/// evaluated pair against 0.6 µs per any-hit ray; 4.4, rounded down so that
/// the noise-free sum is kept a little longer).
pub const PAIRS_PER_RAY: u32 = 4;

/// Sum terms one slice costs, counted as the sum's whole path costs: the
/// terms, then where a texel's bracket is open the exact union or the
/// slices anyway. A tile is sliced when its texels each meet more than
/// `planes × PAIRS_PER_PLANE` occluders, and not more than the rays' limit.
/// Measured (CPU, 2 cores, 256², δ 10%, scene occluders, 16 slices; the
/// occlusion stage with 1 / 4 / 8 / 16 here): suzanne 0.50 / 0.48 / 0.45 /
/// 0.55 s, the lantern 2.51 / 2.23 / 2.63 / 3.02, the low-res bunny
/// 0.31 / 0.32 / 0.38 / 0.81, Duck 0.31 / 0.32 / 0.33 / 0.37, the
/// maps' RMSE against 4096 rays moving by at most 1.5e-4.
pub const PAIRS_PER_PLANE: u32 = 4;

/// Occluders counted, at least, before a tile's count reaches a large limit:
/// every k-th one is tested with k = limit / this (the count's relative
/// spread is then about 1/√64 ≈ 12% at the limit). 64, not 256 (6%): the
/// choice took 1.1–1.2 s of each dense single mesh's bake at 1024²
/// (dragon-100k, the merged engine and Sponza) with one count at stride 8
/// up to the rays' limit; a tile near the limit costs about the same
/// either way.
pub(super) const SAMPLED_LIMIT: u32 = 64;

/// Largest stride of the sampled count.
pub(super) const MAX_STRIDE: u32 = 32;

/// The slices' count's [`SAMPLED_LIMIT`], against the rays' limit: its
/// stride is that limit / this, 1 to [`FINE_MAX_STRIDE`] (8 at 2048).
const FINE_SAMPLED_LIMIT: u32 = 256;

/// Largest stride of the slices' count.
const FINE_MAX_STRIDE: u32 = 8;

/// The tiles whose texels rays evaluate instead of the sum.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RayTiles {
    /// Tile edge in texels (0: no tile is traced).
    pub tile: u32,
    /// Tiles per row.
    pub per_row: u32,
    /// Per tile, whether rays evaluate it.
    pub traced: Vec<bool>,
    /// Per tile, whether slices evaluate it instead of the sum
    /// ([`crate::stages::evaluate::union::UnionRays::planes`]): its texels
    /// meet more occluders than the slices cost, but not more than the
    /// rays do. Empty: none.
    pub sliced: Vec<bool>,
}

impl RayTiles {
    /// Whether rays or slices evaluate texel (x, y) instead of the sum.
    pub fn texel(&self, x: usize, y: usize) -> bool {
        self.index(x, y).is_some_and(|k| self.skips(k))
    }

    /// Whether slices evaluate texel (x, y) (then [`RayTiles::texel`] too).
    pub fn sliced(&self, x: usize, y: usize) -> bool {
        self.index(x, y)
            .is_some_and(|k| self.sliced.get(k).copied().unwrap_or(false))
    }

    /// Whether tile `k` is left out of the sum (traced or sliced).
    pub fn skips(&self, k: usize) -> bool {
        self.traced.get(k).copied().unwrap_or(false) || self.sliced.get(k).copied().unwrap_or(false)
    }

    /// The tile of texel (x, y), None where there is no choice.
    pub fn tile(&self, x: usize, y: usize) -> Option<usize> {
        self.index(x, y)
    }

    /// The tile of texel (x, y), None where there is no choice.
    fn index(&self, x: usize, y: usize) -> Option<usize> {
        (self.tile > 0)
            .then(|| (y / self.tile as usize) * self.per_row as usize + x / self.tile as usize)
    }

    /// How many tiles rays or slices evaluate.
    pub fn count(&self) -> usize {
        (0..self.traced.len().max(self.sliced.len()))
            .filter(|&k| self.skips(k))
            .count()
    }
}

/// Per tile of `bounds` (tile edge `tile`, `per_row` per row), whether more
/// than `limit` occluders pass the culling rules for it (traced), or else
/// more than `slices` (sliced; None: none is), each count taken over every
/// k-th occluder and scaled: a coarse count (k as the module says) decides
/// the rays, and a finer one ([`FINE_SAMPLED_LIMIT`]), over the tiles not
/// traced and stopped past `slices`, the slices.
pub(super) fn choose(
    bounds: &TileBounds,
    (tile, per_row): (u32, u32),
    occluders: &[[Vec3; 3]],
    params: &AoParams,
    delta: Delta,
    (slices, limit): (Option<u32>, u32),
) -> RayTiles {
    let coarse = (limit / SAMPLED_LIMIT).clamp(1, MAX_STRIDE);
    let counts = counted(bounds, occluders, params, delta, (limit, coarse), |_| true);
    let traced: Vec<bool> = counts.iter().map(|&c| c > limit).collect();
    // The slices' count at the finer stride the one count had before
    // (stride 1 cost merged Sponza's plan 5 s: its large triangles' volumes
    // meet many tiles that few of them reach).
    let fine = (limit / FINE_SAMPLED_LIMIT).clamp(1, FINE_MAX_STRIDE);
    let sliced = match slices {
        Some(s) if s < limit => {
            counted(bounds, occluders, params, delta, (s, fine), |k| !traced[k])
                .iter()
                .zip(&traced)
                .map(|(&c, &t)| !t && c > s)
                .collect()
        }
        _ => Vec::new(),
    };
    RayTiles {
        tile,
        per_row,
        traced,
        sliced,
    }
}

/// Per tile of `bounds` (0 where `wanted` says no), the occluders passing
/// the culling rules for it, counted over every `stride`-th one and scaled
/// by it, stopped once past `limit`.
fn counted(
    bounds: &TileBounds,
    occluders: &[[Vec3; 3]],
    params: &AoParams,
    delta: Delta,
    (limit, stride): (u32, u32),
    wanted: impl Fn(usize) -> bool + Sync,
) -> Vec<u32> {
    // δ = ∞ (or a needle corner): an unbounded box, kept out of the tree and
    // visited for every tile.
    let unbounded = Aabb {
        min: Vec3::NEG_INFINITY,
        max: Vec3::INFINITY,
    };
    // Each sampled occluder's culling data once, not once per tile.
    let reach: Vec<Reach> = occluders
        .par_iter()
        .step_by(stride as usize)
        .map(|t| Reach::new(t, params, delta))
        .collect();
    let volumes: Vec<Aabb> = reach
        .iter()
        .map(|r| r.volume.unwrap_or(unbounded))
        .collect();
    let corners: Vec<Aabb> = reach.iter().map(Reach::corners).collect();
    let index = TileIndex::with_extra(&volumes, &corners);
    bounds
        .bounds
        .par_iter()
        .zip(&bounds.parts)
        .enumerate()
        .map_init(Vec::new, |stack, (k, (b, parts))| {
            let Some(b) = b.as_ref().filter(|_| wanted(k)) else {
                return 0;
            };
            let mut count = 0u32;
            // A node is skipped where its volumes miss the tile or its
            // occluders lie below every part's horizon (rules::all_below_horizon).
            index.visit(
                |node| {
                    overlaps(node.boxes, b)
                        && !all_below_horizon(node.extra, parts, params.eps_clip)
                },
                stack,
                |k| {
                    let k = k as usize;
                    if overlaps(&volumes[k], b) && reach[k].may_reach(b, parts) {
                        count += stride;
                    }
                    count <= limit
                },
            );
            count
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::MapSize;
    use crate::stages::gbuffer::UvTriangle;
    use crate::stages::plan::{plan, tile_bounds, CullMode};
    use glam::Vec2;

    /// A floor over the whole map and `n` small triangles standing on it in
    /// its left half, facing +x.
    fn scene(n: usize) -> (Vec<UvTriangle>, Vec<[Vec3; 3]>) {
        let p = |x: f32, y: f32| Vec3::new(x, y, 0.0);
        let uv = |x: f32, y: f32| Vec2::new(x, 1.0 - y);
        let floor = [
            UvTriangle {
                uv: [uv(0.0, 0.0), uv(1.0, 0.0), uv(1.0, 1.0)],
                world: [p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)],
            },
            UvTriangle {
                uv: [uv(0.0, 0.0), uv(1.0, 1.0), uv(0.0, 1.0)],
                world: [p(0.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)],
            },
        ];
        let mut occ: Vec<[Vec3; 3]> = floor.iter().map(|t| t.world).collect();
        for k in 0..n {
            let (x, y) = (
                0.05 + 0.4 * (k % 20) as f32 / 20.0,
                (k / 20) as f32 / (n / 20 + 1) as f32,
            );
            // Upright, facing +x, just above the floor.
            occ.push([
                Vec3::new(x, y, 0.01),
                Vec3::new(x, y + 0.02, 0.01),
                Vec3::new(x, y + 0.01, 0.03),
            ]);
        }
        (floor.to_vec(), occ)
    }

    fn params() -> AoParams {
        AoParams::for_scene(1.0, Some(0.2))
    }

    fn delta() -> Delta {
        Delta::world(0.2).unwrap()
    }

    /// The plan's occluder count per tile of [`scene`]`(n)` on a 64² map (no
    /// choice), its tile bounds and (tile, tiles per row).
    fn planned(n: usize) -> (Vec<u32>, TileBounds, (u32, u32)) {
        let (receivers, occluders) = scene(n);
        let size = MapSize::new(64).unwrap();
        let full = plan(
            size,
            &receivers,
            &occluders,
            &params(),
            delta(),
            CullMode::Tiles,
        );
        let per_tile = full
            .per_tile()
            .iter()
            .map(|v| v.iter().map(|(_, m)| m.count_ones()).sum())
            .collect();
        let tile = super::super::tile_size(64);
        let tb = tile_bounds(64, tile, &receivers);
        (per_tile, tb, (tile, 64u32.div_ceil(tile)))
    }

    /// The count is the plan's own: a tile is traced exactly when the plan
    /// gives it more occluders than the limit (the plan of the same tiles with
    /// no choice), and tiles in front of the triangles are traced while those
    /// far from them are not.
    #[test]
    fn traced_tiles_are_those_the_plan_gives_more_than_the_limit() {
        let (occluders, params, delta) = (scene(600).1, params(), delta());
        let (per_tile, tb, (tile, per_row)) = planned(600);
        for limit in [0, 10, 100, 127, 10_000] {
            let rays = choose(
                &tb,
                (tile, per_row),
                &occluders,
                &params,
                delta,
                (None, limit),
            );
            let want: Vec<bool> = per_tile.iter().map(|&c| c > limit).collect();
            assert_eq!(rays.traced, want, "limit {limit}");
        }
        // With a slice limit below: the tiles between the two are sliced,
        // none is both, and the traced ones are as without it.
        for (slices, limit) in [(10, 100), (0, 127), (100, 100)] {
            let both = choose(
                &tb,
                (tile, per_row),
                &occluders,
                &params,
                delta,
                (Some(slices), limit),
            );
            let want: Vec<bool> = per_tile.iter().map(|&c| c > slices && c <= limit).collect();
            match slices < limit {
                true => assert_eq!(both.sliced, want, "slices {slices}, limit {limit}"),
                false => assert!(both.sliced.is_empty()),
            }
            let traced: Vec<bool> = per_tile.iter().map(|&c| c > limit).collect();
            assert_eq!(both.traced, traced);
            assert!(both.sliced.iter().any(|&s| s) || slices >= limit);
            for k in 0..per_tile.len() {
                assert_eq!(both.skips(k), per_tile[k] > slices.min(limit), "tile {k}");
            }
        }
        let rays = choose(&tb, (tile, per_row), &occluders, &params, delta, (None, 50));
        // In front of the triangles (they face +x) and within δ of many:
        // traced; farther than δ to their right: summed.
        assert!(rays.texel(19, 40), "in front of the triangles");
        assert!(!rays.texel(60, 40), "far from them");
        assert!(rays.count() > 0 && rays.count() < rays.traced.len());
        // δ = ∞: every occluder in front of a tile counts.
        let inf = choose(
            &tb,
            (tile, per_row),
            &occluders,
            &params,
            Delta::INFINITE,
            (None, 100),
        );
        assert!(inf.count() >= rays.count());
    }

    /// A large limit counts every k-th occluder: tiles the plan gives twice
    /// the limit are traced, those it gives half of it are not.
    #[test]
    fn a_sampled_count_keeps_the_clear_cases() {
        let (occluders, params, delta) = (scene(12_000).1, params(), delta());
        let (per_tile, tb, grid) = planned(12_000);
        let limit = 2048;
        assert_eq!(limit / SAMPLED_LIMIT, MAX_STRIDE, "the count is sampled");
        let rays = choose(&tb, grid, &occluders, &params, delta, (None, limit));
        let (mut over, mut under) = (0, 0);
        for (k, &count) in per_tile.iter().enumerate() {
            if count > 2 * limit {
                assert!(rays.traced[k], "tile {k}: {count} occluders");
                over += 1;
            } else if count < limit / 2 {
                assert!(!rays.traced[k], "tile {k}: {count} occluders");
                under += 1;
            }
        }
        assert!(over > 0 && under > 0, "{over} over, {under} under");
    }
}
