//! The plan stage: which occluders each map tile evaluates. Conservative
//! culling of (texel, occluder) pairs, the texture-space analogue of
//! McGuire's volumes; [`tiles`] bounds the receivers of each tile and
//! [`rules`] decides when an occluder cannot reach them.
//!
//! Why: the seed's method evaluates every occluder for every texel, but with a
//! finite δ a triangle can only occlude points inside its ambient occlusion
//! volume (spec §4: P's plane region grown by δ, extruded by δ along n_P), and
//! never points behind its plane. The map is cut into square tiles; each tile
//! gets the world-space bounds of the receiver surface it holds, each triangle
//! the bounds of its (unclamped, mitered) volume, and a triangle is evaluated
//! only over the tiles whose bounds meet its volume and are not wholly behind
//! its plane. A culled pair contributes exactly 0.0 in the exhaustive method,
//! and tiles keep occluders in ascending order, so culled and exhaustive bakes
//! sum the same terms in the same order. No wgpu types here.
//!
//! An occluder's candidate tiles come from BVHs over the live tiles' parts
//! ([`index`], one per normal bin, whose nodes the rules can reject whole)
//! rather than from every tile: the rules are applied to every tile that
//! could pass them, in the same order, so the plan is unchanged.

use aobake_shaders::AoParams;
use glam::Vec3;
use rayon::prelude::*;

mod choice;
mod index;
mod rules;
mod tiles;

pub use choice::{RayTiles, PAIRS_PER_PLANE, PAIRS_PER_RAY};

pub use rules::{below_horizon, edge_normals, outside_falloff, volume_bounds};
pub use tiles::{texel_bounds, tile_bounds, tile_size, NormalCone, TileBounds};

use crate::distance::Delta;
use crate::map::MapSize;
use crate::scene::Aabb;
use crate::stages::gbuffer::{TexelBuffer, UvTriangle};
use index::{Scratch, TileIndex};
use rules::Reach;

/// Whether to cull (texel, occluder) pairs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CullMode {
    /// Tile culling against occlusion volumes and planes (the default).
    #[default]
    Tiles,
    /// Every occluder over every texel: the seed's exhaustive method.
    None,
}

/// Options of the plan stage. Default: tile culling, the sum over every tile.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PlanOptions {
    /// Pair culling. Default: [`CullMode::Tiles`].
    pub cull: CullMode,
    /// Occluders per texel (of one tile, after the culling rules) above
    /// which rays evaluate the tile instead of the sum ([`choice`]); None:
    /// the sum everywhere (the default here; the default bake's method sets
    /// it, `Occlusion::plan_options`).
    pub rays_above: Option<u32>,
    /// Occluders per texel (after culling) above which slices evaluate the
    /// tile instead of the sum, where rays do not ([`choice`]; below
    /// `rays_above`); None: no slice tiles.
    pub slices_above: Option<u32>,
}

/// Tiles of a `size × size` map and the occluders each one evaluates.
#[derive(Clone, Debug, PartialEq)]
pub struct CullPlan {
    /// Tile edge in texels.
    pub tile: u32,
    /// Tiles per row (and per column).
    pub tiles_per_row: u32,
    /// (group's first occluder, tile, mask) triples, sorted by group then tile:
    /// bit b of the mask means occluder first + b is evaluated over the tile.
    /// Groups are the disjoint runs of [`crate::stages::evaluate::overlap::disjoint_groups`].
    pub pairs: Vec<[u32; 3]>,
    /// Start of every disjoint group, plus the occluder count at the end.
    pub groups: Vec<u32>,
    /// Covered texels per tile (CPU rasterisation), for pair statistics.
    pub covered_per_tile: Vec<u32>,
    /// `CullMode::None`: every pair goes through the reference function as
    /// written (the CPU backend does not use its prepared fast path), so the
    /// bake is the seed's method.
    pub exhaustive: bool,
    /// Tiles that rays evaluate instead of the sum (they hold no pairs when
    /// culling by tiles; with `CullMode::None` their sums are computed and
    /// not used). Empty without [`PlanOptions::rays_above`].
    pub ray_tiles: RayTiles,
}

impl CullPlan {
    /// Texel-occluder pairs the plan evaluates (covered texels only).
    pub fn texel_pairs(&self) -> u64 {
        self.pairs
            .iter()
            .map(|p| self.covered_per_tile[p[1] as usize] as u64 * p[2].count_ones() as u64)
            .sum()
    }

    /// Texel-occluder pairs the GPU rasterises for the plan on a `size × size`
    /// map: every texel of each tile quad (covered or not) times the occluders
    /// its mask holds. The seed's fullscreen quads give `size² × occluders`.
    pub fn quad_pairs(&self, size: u32) -> u64 {
        let edge = |t: u32| (size.min((t + 1) * self.tile) - (t * self.tile).min(size)) as u64;
        self.pairs
            .iter()
            .map(|p| {
                let (tx, ty) = (p[1] % self.tiles_per_row, p[1] / self.tiles_per_row);
                edge(tx) * edge(ty) * p[2].count_ones() as u64
            })
            .sum()
    }

    /// (group's first occluder, mask) of each tile, ascending (the order the
    /// exhaustive sum uses).
    pub fn per_tile(&self) -> Vec<Vec<(u32, u32)>> {
        let mut out = vec![Vec::new(); self.covered_per_tile.len()];
        for &[first, tile, mask] in &self.pairs {
            out[tile as usize].push((first, mask));
        }
        out
    }
}

/// What a tile's receivers are bounded from.
#[derive(Clone, Copy, Debug)]
pub enum Receivers<'a> {
    /// The receiver triangles rasterised into the map (every bake but a
    /// high-to-low one).
    Triangles(&'a [UvTriangle]),
    /// The texels themselves (a high-to-low bake's moved G-buffer).
    Texels(&'a TexelBuffer),
    /// Receivers whose tiles' bounds on a `size × size` map's tile grid
    /// ([`tile_size`]) were made already ([`Receivers::map_tiles`]): a bake's
    /// method choice, estimate and plan share them. Why: on dense meshes at
    /// 1024² each making took 0.1–0.2 s, three times per bake.
    Known {
        /// The receivers they were made from (for any other grid).
        of: &'a Receivers<'a>,
        /// The map's size, texels.
        size: u32,
        /// Their bounds on its tile grid.
        bounds: &'a TileBounds,
    },
}

impl Receivers<'_> {
    /// The bounds of every `tile × tile` tile of a `size × size` map.
    fn tile_bounds(&self, size: u32, tile: u32) -> std::borrow::Cow<'_, TileBounds> {
        use std::borrow::Cow;
        match self {
            Receivers::Triangles(t) => Cow::Owned(tile_bounds(size, tile, t)),
            Receivers::Texels(t) => Cow::Owned(texel_bounds(size, tile, t)),
            Receivers::Known {
                size: s, bounds, ..
            } if *s == size && tile == tile_size(size) => Cow::Borrowed(*bounds),
            Receivers::Known { of, .. } => of.tile_bounds(size, tile),
        }
    }

    /// The bounds of the tiles of a `size` map on its tile grid
    /// ([`tile_size`]), for [`Receivers::Known`].
    pub fn map_tiles(&self, size: MapSize) -> TileBounds {
        let size = size.get();
        self.tile_bounds(size, tile_size(size)).into_owned()
    }
}

/// Plans which occluders each tile evaluates.
pub fn plan(
    size: MapSize,
    receivers: &[UvTriangle],
    occluders: &[[Vec3; 3]],
    params: &AoParams,
    delta: Delta,
    mode: CullMode,
) -> CullPlan {
    let receivers = Receivers::Triangles(receivers);
    let options = PlanOptions {
        cull: mode,
        rays_above: None,
        slices_above: None,
    };
    plan_for(size, receivers, occluders, params, delta, options)
}

/// [`plan`] with the tiles bounded by `receivers` as given.
pub fn plan_for(
    size: MapSize,
    receivers: Receivers<'_>,
    occluders: &[[Vec3; 3]],
    params: &AoParams,
    delta: Delta,
    options: PlanOptions,
) -> CullPlan {
    let rays = choose_rays(size, receivers, occluders, params, delta, options);
    plan_chosen(
        size,
        receivers,
        occluders,
        params,
        delta,
        options.cull,
        rays,
    )
}

/// [`plan_for`] with the method choice already made (by [`choose_rays`] for
/// the same inputs): the bake makes it once for the estimate and the plan.
pub fn plan_chosen(
    size: MapSize,
    receivers: Receivers<'_>,
    occluders: &[[Vec3; 3]],
    params: &AoParams,
    delta: Delta,
    cull: CullMode,
    ray_tiles: RayTiles,
) -> CullPlan {
    let sampled = plan_every(
        size, receivers, occluders, params, delta, cull, &ray_tiles, 1,
    );
    CullPlan {
        ray_tiles,
        ..sampled
    }
}

/// The tiles rays evaluate instead of the sum ([`choice`]; none without
/// [`PlanOptions::rays_above`]), on the grid of [`tile_size`] whatever the
/// cull mode, so that `--cull none` chooses the same tiles.
pub fn choose_rays(
    size: MapSize,
    receivers: Receivers<'_>,
    occluders: &[[Vec3; 3]],
    params: &AoParams,
    delta: Delta,
    options: PlanOptions,
) -> RayTiles {
    let Some(limit) = options.rays_above else {
        return RayTiles::default();
    };
    let size = size.get();
    let tile = tile_size(size);
    let bounds = receivers.tile_bounds(size, tile);
    let grid = (tile, size.div_ceil(tile));
    choice::choose(
        &bounds,
        grid,
        occluders,
        params,
        delta,
        (options.slices_above, limit),
    )
}

/// Groups the plan-size estimate plans, at most (sampled evenly along the
/// occluder order, which follows the mesh, so the sample spreads over it).
/// 512: at 4,096 the estimate planned every group of meshes up to 131k
/// triangles, the plan's own work done twice (dragon-100k at 1024²: 1.5 s
/// of the estimate, 1.5 s of the plan itself).
const SAMPLED_GROUPS: usize = 512;

/// The number of (group, tile, mask) triples [`plan`] would make, estimated
/// from every k-th disjoint group (k chosen so that about
/// [`SAMPLED_GROUPS`] are planned), with the method choice `ray_tiles`
/// already made: the memory estimate asks this before the plan allocates.
/// Exact when there are no more groups than that.
pub fn estimate_triples(
    size: MapSize,
    receivers: Receivers<'_>,
    occluders: &[[Vec3; 3]],
    params: &AoParams,
    delta: Delta,
    cull: CullMode,
    ray_tiles: &RayTiles,
) -> u64 {
    let groups = occluders.len().div_ceil(32).max(1);
    let every = groups.div_ceil(SAMPLED_GROUPS).max(1);
    let sample = plan_every(
        size, receivers, occluders, params, delta, cull, ray_tiles, every,
    );
    let all = sample.groups.len().saturating_sub(1);
    let planned = all.div_ceil(every).max(1);
    (sample.pairs.len() as f64 * all as f64 / planned as f64).round() as u64
}

/// [`plan`] of every `every`-th disjoint group only (1: all of them), the
/// tiles of `ray_tiles` left out (its `ray_tiles` field is left empty).
#[allow(clippy::too_many_arguments)]
fn plan_every(
    size: MapSize,
    receivers: Receivers<'_>,
    occluders: &[[Vec3; 3]],
    params: &AoParams,
    delta: Delta,
    mode: CullMode,
    ray_tiles: &RayTiles,
    every: usize,
) -> CullPlan {
    let size = size.get();
    let tile = match mode {
        CullMode::Tiles => tile_size(size),
        CullMode::None => size,
    };
    let tb = receivers.tile_bounds(size, tile);
    let per_row = size.div_ceil(tile);
    let summed = |k: usize| mode == CullMode::None || !ray_tiles.skips(k);
    let live: Vec<(u32, Aabb, &[(Aabb, NormalCone)])> = tb
        .bounds
        .iter()
        .zip(&tb.parts)
        .enumerate()
        .filter(|(k, _)| summed(*k))
        .filter_map(|(k, (b, p))| Some((k as u32, (*b)?, &p[..])))
        .collect();
    // δ = ∞ or no culling: every live tile is a candidate, as without the index.
    // One index of the live tiles' parts per normal bin (index::TileIndex::of_parts).
    let bins: Option<Vec<TileIndex>> =
        (mode == CullMode::Tiles && delta.finite().is_some()).then(|| {
            let tiles: Vec<(&Aabb, &[(Aabb, NormalCone)])> =
                live.iter().map(|(_, b, parts)| (b, *parts)).collect();
            (0..tiles::BINS)
                .into_par_iter()
                .map(|bin| TileIndex::of_parts(&tiles, bin))
                .collect()
        });
    // One occluder's tiles, ascending, appended to `out` with its bit in the group.
    let tiles_of = |ti: usize, bit: u32, scratch: &mut Scratch, out: &mut Vec<(u32, u32)>| {
        let reach = match mode {
            CullMode::Tiles => Some(Reach::new(&occluders[ti], params, delta)),
            CullMode::None => None,
        };
        let keep = |(_, b, parts): &&(u32, Aabb, &[(Aabb, NormalCone)])| {
            reach.as_ref().is_none_or(|r| r.may_reach(b, parts))
        };
        let tile = |(k, _, _): &(u32, Aabb, &[(Aabb, NormalCone)])| (*k, bit);
        match (reach.as_ref().filter(|r| r.volume.is_some()), &bins) {
            // Only the tiles of the nodes the rules may not reject whole,
            // ascending.
            (Some(reach), Some(bins)) => {
                for index in bins {
                    index.candidates(|node| reach.may_reach_within(node), scratch);
                }
                let tiles = scratch.drain().map(|i| &live[i as usize]);
                out.extend(tiles.filter(keep).map(tile));
            }
            _ => out.extend(live.iter().filter(keep).map(tile)),
        }
    };
    let groups = crate::stages::evaluate::overlap::disjoint_groups(occluders, 2.0 * params.offset);
    // Group by group, so that no (occluder, tile) list of the whole scene is
    // ever held: the plan's memory is its triples.
    let pairs: Vec<[u32; 3]> = groups
        .par_windows(2)
        .enumerate()
        .filter(|(k, _)| k % every == 0)
        .map(|(_, g)| g)
        .map_init(
            || (Scratch::default(), Vec::new()),
            |(scratch, tiles), g| {
                tiles.clear();
                for ti in g[0]..g[1] {
                    tiles_of(ti as usize, 1u32 << (ti - g[0]), scratch, tiles);
                }
                group_triples(g[0], tiles)
            },
        )
        .flatten_iter()
        .collect();
    CullPlan {
        tile,
        tiles_per_row: per_row,
        pairs,
        groups,
        covered_per_tile: tb.covered.clone(),
        exhaustive: mode == CullMode::None,
        ray_tiles: RayTiles::default(),
    }
}

/// Merges one group's (tile, occluder bit) pairs into (group's first
/// occluder, tile, mask) triples sorted by tile.
fn group_triples(first: u32, tiles: &mut [(u32, u32)]) -> Vec<[u32; 3]> {
    tiles.sort_unstable_by_key(|t| t.0);
    let mut out: Vec<[u32; 3]> = Vec::new();
    for &(tile, bit) in tiles.iter() {
        match out.last_mut() {
            Some(last) if last[1] == tile => last[2] |= bit,
            _ => out.push([first, tile, bit]),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Quad pairs count every texel of each tile, edge tiles clipped to the map.
    #[test]
    fn quad_pairs_count_tile_texels_times_mask_bits() {
        let plan = |tile, tiles_per_row, pairs| CullPlan {
            tile,
            tiles_per_row,
            pairs,
            groups: vec![0, 3],
            covered_per_tile: vec![1; (tiles_per_row * tiles_per_row) as usize],
            exhaustive: false,
            ray_tiles: RayTiles::default(),
        };
        // 20² map, 8-texel tiles: 3 per row, the last row and column 4 wide.
        let p = plan(8, 3, vec![[0, 0, 0b11], [0, 2, 0b1], [0, 8, 0b111]]);
        assert_eq!(p.quad_pairs(20), 64 * 2 + 4 * 8 + 4 * 4 * 3);
        assert_eq!(p.texel_pairs(), 2 + 1 + 3);
        // One tile over the map with every occluder: the seed's quads.
        assert_eq!(plan(20, 1, vec![[0, 0, 0b111]]).quad_pairs(20), 400 * 3);
    }
}

#[cfg(test)]
mod identity_tests;
