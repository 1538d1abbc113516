//! Tile culling keeps the answer: `--cull tiles` and `--cull none` agree within
//! 1e-6 on every texel, on both backends, while evaluating far fewer pairs,
//! and no pair that either skips would have contributed.
//! Tiles that rays evaluate instead of the sum (dense tiles) are chosen
//! alike in both modes, and the whole stage's maps agree there too.

mod common;

use aobake::{
    AnalyticOptions, BakeConfig, CullMode, Evaluator, Falloff, MaxDistance, OccluderScope,
    Occlusion, OverlapMode, UnionRays,
};
use common::{map_size, shared};
use std::path::Path;

fn compare(
    name: &str,
    input: &Path,
    config: BakeConfig,
    evaluator: &Evaluator,
    min_saving: f64,
    (falloff, tol): (Falloff, f32),
    dense: u32,
) {
    let (mut culled_pairs, mut full_pairs, mut texels, mut occluded) = (0u64, 0u64, 0usize, 0usize);
    let mut ray_tiles = 0;
    let mut worst = 0.0f32;
    let with_cull = |cull| BakeConfig {
        occlusion: Occlusion::Analytic(AnalyticOptions {
            cull,
            falloff,
            overlap: OverlapMode::Union(UnionRays {
                dense,
                ..Default::default()
            }),
            ..Default::default()
        }),
        ..config.clone()
    };
    let (tiles_cfg, none_cfg) = (with_cull(CullMode::Tiles), with_cull(CullMode::None));
    let with_tiles = common::scene_inputs(input, &tiles_cfg);
    let with_none = common::scene_inputs(input, &none_cfg);
    for ((object, ti), (_, ni)) in with_tiles.iter().zip(&with_none) {
        let tiles = common::evaluate(evaluator, &tiles_cfg, ti);
        let none = common::evaluate(evaluator, &none_cfg, ni);
        culled_pairs += ti.plan.texel_pairs();
        // Both plans choose the same tiles for rays (on the culling grid).
        assert_eq!(ti.plan.ray_tiles, ni.plan.ray_tiles, "{name}/{object}");
        ray_tiles += ti.plan.ray_tiles.count();
        full_pairs += ni.plan.texel_pairs();
        assert_eq!(
            tiles.covered, none.covered,
            "{name}/{object}: coverage differs"
        );
        // Rays evaluate the ray tiles (their sums are not used): there the
        // whole stage's maps are compared instead.
        let w = tiles.size as usize;
        let summed = |k: usize| !ti.plan.ray_tiles.texel(k % w, k / w);
        if ti.plan.ray_tiles.count() > 0 {
            let (a, b) = (
                common::evaluate_map(evaluator, &tiles_cfg, ti),
                common::evaluate_map(evaluator, &none_cfg, ni),
            );
            assert_eq!(a.covered, b.covered, "{name}/{object}: coverage differs");
            for k in (0..a.texels.len()).filter(|&k| a.covered[k]) {
                if !summed(k) {
                    texels += 1;
                    occluded += (b.texels[k] < 0.99) as usize;
                }
                let d = (a.texels[k] - b.texels[k]).abs();
                worst = worst.max(d);
                assert!(
                    d <= tol,
                    "{name}/{object} {falloff:?}: map texel {k} differs by {d}"
                );
            }
        }
        for k in 0..tiles.covered.len() {
            if tiles.covered[k] && summed(k) {
                texels += 1;
                occluded += (none.accessibility[k] < 0.99) as usize;
                let d = (tiles.accessibility[k] - none.accessibility[k]).abs();
                worst = worst.max(d);
                assert!(
                    d <= tol,
                    "{name}/{object} {falloff:?}: texel {k} differs by {d}"
                );
            }
        }
    }
    let saving = full_pairs as f64 / culled_pairs.max(1) as f64;
    eprintln!("{name} {falloff:?}: {texels} texels ({occluded} occluded), {culled_pairs} of {full_pairs} pairs ({saving:.1}x fewer), {ray_tiles} ray tiles, largest difference {worst:e}");
    // A low dense limit with the hard cut sends tiles to rays.
    if falloff == Falloff::HardCut && dense <= 64 {
        assert!(ray_tiles > 0, "{name}: no tile was traced");
    }
    assert!(
        occluded > texels / 50,
        "{name}: too little occlusion to prove anything"
    );
    assert!(
        saving >= min_saving,
        "{name}: culling saved only {saving:.2}x"
    );
}

fn cases(evaluator: &Evaluator, falloff: (Falloff, f32)) {
    let room = BakeConfig {
        size: map_size(64),
        occluders: OccluderScope::Scene,
        ..Default::default()
    };
    compare(
        "sample-room scene 10%",
        &shared("sample-room/sample-room.glb"),
        room.clone(),
        evaluator,
        3.0,
        falloff,
        UnionRays::default().dense,
    );
    let bunny = BakeConfig {
        size: map_size(128),
        ..Default::default()
    };
    let bunny_glb = shared("stanford-bunny-lowres/stanford-bunny-lowres.glb");
    let dense = UnionRays::default().dense;
    compare(
        "bunny self 10%",
        &bunny_glb,
        bunny.clone(),
        evaluator,
        3.0,
        falloff,
        dense,
    );
    // Tiles whose texels meet more than 4 × 64 occluders are traced: the
    // same tiles, and the same map, whether culling or not.
    let traced = ("bunny self 10%, dense above 256", 1.0);
    compare(
        traced.0, &bunny_glb, bunny, evaluator, traced.1, falloff, 64,
    );
    // δ = ∞: only the plane test culls.
    let inf = BakeConfig {
        max_distance: MaxDistance::Infinite,
        ..room
    };
    compare(
        "sample-room scene inf",
        &shared("sample-room/sample-room.glb"),
        inf,
        evaluator,
        1.0,
        falloff,
        UnionRays::default().dense,
    );
}

#[test]
fn cpu_culling_is_exact() {
    cases(&Evaluator::Cpu, (Falloff::Linear, 1e-6));
    cases(&Evaluator::Cpu, (Falloff::HardCut, 1e-6));
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn gpu_culling_is_exact() {
    cases(common::test_gpu(), (Falloff::Linear, 1e-6));
    cases(common::test_gpu(), (Falloff::HardCut, 1e-6));
}

/// Stricter than the map comparison: every pair the tile plan skips has a
/// term of exactly 0.0 in the exhaustive bake (Sponza's object3_1 sits 6 m
/// from the origin, where the reference's own rounding of the offset plane
/// once let a pair skipped by the old per-texel prefilter contribute 6e-7).
#[test]
fn no_skipped_pair_contributes() {
    let audit = |name: &str, input: &Path, config: BakeConfig, only: Option<&str>| {
        let mut pairs = 0u64;
        for (object, inputs) in common::scene_inputs(input, &config) {
            if only.is_some_and(|o| o != object) {
                continue;
            }
            let gbuffer = common::texel_positions(config.size, &inputs.receivers);
            for falloff in [Falloff::Linear, Falloff::HardCut] {
                let skipped = aobake::stages::evaluate::analytic::skipped_contributions(
                    &gbuffer,
                    &inputs.occluders,
                    inputs.params,
                    &inputs.plan,
                    falloff,
                );
                assert!(
                    skipped.is_empty(),
                    "{name}/{object} {falloff:?}: {} skipped pairs contribute, first {:?}",
                    skipped.len(),
                    skipped[0]
                );
            }
            pairs += gbuffer.covered.iter().filter(|c| **c).count() as u64
                * inputs.occluders.len() as u64;
        }
        eprintln!("{name}: {pairs} pairs audited");
        assert!(pairs > 0, "{name}: nothing audited");
    };
    let room = BakeConfig {
        size: map_size(64),
        occluders: OccluderScope::Scene,
        ..Default::default()
    };
    let sample_room = shared("sample-room/sample-room.glb");
    audit("sample-room scene 10%", &sample_room, room.clone(), None);
    let inf = BakeConfig {
        max_distance: MaxDistance::Infinite,
        ..room
    };
    audit("sample-room scene inf", &sample_room, inf, None);
    let sponza = BakeConfig {
        size: map_size(256),
        ..Default::default()
    };
    audit(
        "sponza object3_1 self 10%",
        &shared("dabrovic-sponza/dabrovic-sponza.glb"),
        sponza,
        Some("object3_1"),
    );
}
