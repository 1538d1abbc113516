//! The plan with the tile index is the exhaustive loop's plan: same pairs,
//! same order, on real models (scene and self occluders, finite δ and δ = ∞,
//! a file with NaN and infinite vertices).
//!
//! Why: the index only narrows which tiles the rules are applied to; the maps
//! stay the same only if it never drops a tile the rules would keep, so the
//! loop it replaced is kept here, as written before the index, as the reference.

use std::path::Path;

use aobake_shaders::AoParams;
use glam::Vec3;
use rayon::prelude::*;

use super::rules::{max_height, overlaps};
use super::*;
use crate::distance::Delta;
use crate::map::MapSize;
use crate::pipeline::SceneBake;
use crate::scene::Aabb;
use crate::stages::gbuffer::UvTriangle;
use crate::{BakeConfig, Evaluator, MaxDistance, OccluderScope};

/// The plan stage before the tile index: every occluder against every live
/// tile (occluders × tiles box tests).
fn plan_exhaustive(
    size: MapSize,
    receivers: &[UvTriangle],
    occluders: &[[Vec3; 3]],
    params: &AoParams,
    delta: Delta,
    mode: CullMode,
) -> CullPlan {
    let size = size.get();
    let tile = match mode {
        CullMode::Tiles => tile_size(size),
        CullMode::None => size,
    };
    let tb = tile_bounds(size, tile, receivers);
    let covered_per_tile = tb.covered;
    let per_row = size.div_ceil(tile);
    let live: Vec<(u32, Aabb, &[(Aabb, NormalCone)])> = tb
        .bounds
        .iter()
        .zip(&tb.parts)
        .enumerate()
        .filter_map(|(k, (b, p))| Some((k as u32, (*b)?, &p[..])))
        .collect();
    let pairs: Vec<[u32; 2]> = occluders
        .par_iter()
        .enumerate()
        .flat_map_iter(|(ti, t)| {
            let vol = match mode {
                CullMode::Tiles => volume_bounds(t, params, delta),
                CullMode::None => None,
            };
            let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
            let p0 = t[0];
            let q = t.map(|p| p - params.offset * n);
            let m = edge_normals(&q, n);
            let delta = delta.finite();
            live.iter()
                .filter(move |(_, b, parts)| {
                    if mode == CullMode::None {
                        return true;
                    }
                    if let Some(v) = vol {
                        if !overlaps(&v, b) {
                            return false;
                        }
                    }
                    // Wholly behind the (offset) plane: the one-sided test rejects every texel.
                    let in_front =
                        |b: &Aabb| max_height(b, p0, n) + params.offset > params.eps_front * 0.5;
                    // Some part of the tile's receivers must be above the
                    // occluder's horizon test and inside its falloff region.
                    n != Vec3::ZERO
                        && in_front(b)
                        && parts.iter().any(|(pb, cone)| {
                            in_front(pb)
                                && !below_horizon(&q, pb, cone, params.eps_clip)
                                && !delta.is_some_and(|d| outside_falloff(&q, n, &m, pb, d))
                        })
                })
                .map(move |(k, _, _)| [ti as u32, *k])
        })
        .collect();
    let groups = crate::stages::evaluate::overlap::disjoint_groups(occluders, 2.0 * params.offset);
    CullPlan {
        tile,
        tiles_per_row: per_row,
        pairs: group_pairs(&pairs, &groups),
        groups,
        covered_per_tile,
        exhaustive: mode == CullMode::None,
        ray_tiles: Default::default(),
    }
}

/// [`plan`]'s signature.
type PlanFn = fn(MapSize, &[UvTriangle], &[[Vec3; 3]], &AoParams, Delta, CullMode) -> CullPlan;

/// Plans every object of `file` (or only `only`) both ways, in both modes,
/// and returns how many (occluder, tile) pairs the plans hold.
fn check(file: &str, config: BakeConfig, only: Option<&str>) -> usize {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/assets")
        .join(file);
    let scene = crate::stages::load::load(&path).unwrap();
    let bake = SceneBake::new(&scene, &config, &Evaluator::Cpu).unwrap();
    let mut pairs = 0;
    for object in &scene.objects {
        if only.is_some_and(|o| o != object.name) {
            continue;
        }
        let inputs = bake.inputs(object).unwrap();
        for mode in [CullMode::Tiles, CullMode::None] {
            let with = |f: PlanFn| {
                f(
                    config.size,
                    &inputs.receivers,
                    &inputs.occluders,
                    &inputs.params,
                    inputs.delta,
                    mode,
                )
            };
            let (new, old) = (with(plan), with(plan_exhaustive));
            assert!(
                new == old,
                "{file}/{} {mode:?}: {} pairs with the index, {} without",
                object.name,
                new.pairs.len(),
                old.pairs.len()
            );
            if mode == CullMode::Tiles {
                pairs += new
                    .pairs
                    .iter()
                    .map(|p| p[2].count_ones() as usize)
                    .sum::<usize>();
            }
        }
    }
    eprintln!("{file} {:?}: {pairs} pairs", config.max_distance);
    assert!(pairs > 0, "{file}: nothing planned");
    pairs
}

fn config(size: u32, occluders: OccluderScope, max_distance: MaxDistance) -> BakeConfig {
    BakeConfig {
        size: MapSize::new(size).unwrap(),
        occluders,
        max_distance,
        ..Default::default()
    }
}

#[test]
fn sample_room_scene_plans_are_the_exhaustive_plans() {
    let file = "sample-room/sample-room.glb";
    let finite = check(
        file,
        config(64, OccluderScope::Scene, MaxDistance::default()),
        None,
    );
    let inf = check(
        file,
        config(64, OccluderScope::Scene, MaxDistance::Infinite),
        None,
    );
    assert!(inf > finite, "δ = ∞ culls less: {inf} vs {finite}");
    check(
        file,
        config(256, OccluderScope::Scene, MaxDistance::default()),
        None,
    );
}

#[test]
fn sponza_object_plans_are_the_exhaustive_plans() {
    let file = "dabrovic-sponza/dabrovic-sponza.glb";
    let sponza = |d| config(256, OccluderScope::SelfOnly, d);
    check(file, sponza(MaxDistance::default()), Some("object3_1"));
    check(file, sponza(MaxDistance::Infinite), Some("object3_1"));
}

#[test]
fn object_plans_are_the_exhaustive_plans() {
    let bunny = "stanford-bunny-lowres/stanford-bunny-lowres.glb";
    check(
        bunny,
        config(128, OccluderScope::SelfOnly, MaxDistance::default()),
        None,
    );
    let nan = "bad-input/nan-inf-vertices/nan-inf-vertices.glb";
    check(
        nan,
        config(64, OccluderScope::SelfOnly, MaxDistance::default()),
        None,
    );
}

/// The plan's triples as the stage built them before it went group by
/// group: every (occluder, tile) pair first, sorted by occluder then tile,
/// then merged per group.
fn group_pairs(pairs: &[[u32; 2]], groups: &[u32]) -> Vec<[u32; 3]> {
    groups
        .windows(2)
        .flat_map(|g| {
            let lo = pairs.partition_point(|p| p[0] < g[0]);
            let hi = pairs.partition_point(|p| p[0] < g[1]);
            let mut tiles: Vec<(u32, u32)> = pairs[lo..hi]
                .iter()
                .map(|p| (p[1], 1u32 << (p[0] - g[0])))
                .collect();
            tiles.sort_unstable_by_key(|t| t.0);
            let mut out: Vec<[u32; 3]> = Vec::new();
            for (tile, bit) in tiles {
                match out.last_mut() {
                    Some(last) if last[1] == tile => last[2] |= bit,
                    _ => out.push([g[0], tile, bit]),
                }
            }
            out
        })
        .collect()
}
