//! The GPU backend (lavapipe in CI) and the CPU backend bake the same maps.
//!
//! Both evaluate the same function (WGSL vs its Rust mirror) on G-buffers that
//! each rasterises itself, so texels covered by one and not the other (on chart
//! edges) are excluded, and positions differ by interpolation rounding only.

mod common;

use aobake::{
    AnalyticOptions, BakeConfig, Evaluator, Falloff, MaxDistance, OccluderScope, Occlusion,
    OverlapMode,
};
use common::{map_size, shared};
use std::path::Path;

/// `config` with the sum evaluated in every tile: no tile sliced instead
/// (slices run on the CPU whatever the backend), so that the two backends'
/// sums, which these tests compare, cover the map.
fn summed(config: &BakeConfig) -> BakeConfig {
    let mut config = config.clone();
    if let Occlusion::Analytic(AnalyticOptions {
        overlap: OverlapMode::Union(rays),
        ..
    }) = &mut config.occlusion
    {
        rays.planes = 0;
    }
    config
}

/// Same receivers for both: the CPU G-buffer is uploaded for the GPU pass.
fn occlusion_both(input: &Path, config: &BakeConfig) -> Vec<(f32, f32)> {
    let config = &summed(config);
    let mut pairs = Vec::new();
    for (_, inputs) in common::scene_inputs(input, config) {
        let texels = common::texel_positions(config.size, &inputs.receivers);
        let run =
            |e: &Evaluator| common::evaluate_texels(e, &texels, &inputs, common::falloff(config));
        let (g, c) = (run(common::test_gpu()), run(&Evaluator::Cpu));
        assert_eq!(g.covered, c.covered);
        for k in 0..g.covered.len() {
            if c.covered[k] {
                pairs.push((g.accessibility[k], c.accessibility[k]));
                // The largest single term (the overlap lower bound) agrees too.
                assert!(
                    (g.max[k] - c.max[k]).abs() <= 1e-4,
                    "max term differs at {k}: {} vs {}",
                    g.max[k],
                    c.max[k]
                );
                assert!(c.max[k] <= c.sum[k] + 1e-6);
            }
        }
    }
    pairs
}

/// Each backend rasterises its own G-buffer (the full pipeline).
fn bake_both(input: &Path, config: &BakeConfig) -> Vec<(f32, f32)> {
    let config = &summed(config);
    let mut pairs = Vec::new();
    for (_, inputs) in common::scene_inputs(input, config) {
        let g = common::evaluate(common::test_gpu(), config, &inputs);
        let c = common::evaluate(&Evaluator::Cpu, config, &inputs);
        for k in 0..g.covered.len() {
            if g.covered[k] && c.covered[k] {
                pairs.push((g.accessibility[k], c.accessibility[k]));
            }
        }
    }
    pairs
}

fn check(name: &str, pairs: &[(f32, f32)], p99_limit: f32, max_limit: f32) {
    let mut diffs: Vec<f32> = pairs.iter().map(|(g, c)| (g - c).abs()).collect();
    diffs.sort_by(f32::total_cmp);
    let p99 = diffs[(diffs.len() * 99) / 100];
    let p999 = diffs[(diffs.len() * 999) / 1000];
    let max = *diffs.last().unwrap();
    let occluded = pairs.iter().filter(|(_, c)| *c < 0.95).count();
    eprintln!(
        "{name}: {} texels ({occluded} occluded), p99 {p99:e}, p99.9 {p999:e}, max {max:e}",
        pairs.len()
    );
    assert!(
        occluded > pairs.len() / 20,
        "{name}: too little occlusion to compare"
    );
    assert!(p99 <= p99_limit, "{name}: p99 difference {p99}");
    assert!(max <= max_limit, "{name}: max difference {max}");
}

/// The occlusion pass alone, on identical receivers: the function must agree to 1e-4 everywhere.
#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn occlusion_pass_matches_cpu_on_identical_texels() {
    let config = BakeConfig {
        size: map_size(96),
        ..Default::default()
    };
    let pairs = occlusion_both(
        &shared("stanford-bunny-lowres/stanford-bunny-lowres.glb"),
        &config,
    );
    check("bunny, shared g-buffer", &pairs, 1e-4, 1e-4);
    // The hard-cut term, at a finite distance where the cut matters.
    let hard = BakeConfig {
        max_distance: MaxDistance::SceneFraction(0.1),
        occlusion: Occlusion::Analytic(AnalyticOptions {
            falloff: Falloff::HardCut,
            ..Default::default()
        }),
        ..config.clone()
    };
    let pairs = occlusion_both(
        &shared("stanford-bunny-lowres/stanford-bunny-lowres.glb"),
        &hard,
    );
    check("bunny hard cut, shared g-buffer", &pairs, 1e-4, 1e-4);
    let config = BakeConfig {
        size: map_size(64),
        occluders: OccluderScope::Scene,
        ..Default::default()
    };
    check(
        "sample-room, shared g-buffer",
        &occlusion_both(&shared("sample-room/sample-room.glb"), &config),
        1e-4,
        1e-4,
    );
}

/// The full pipeline: the GPU rasteriser's fixed-point edge rule may give a texel
/// centre within ~1/256 texel of an edge to the neighbouring triangle (another
/// normal), so a small fraction of texels on dense meshes differ more.
#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn bunny_self_occlusion_agrees() {
    let config = BakeConfig {
        size: map_size(128),
        ..Default::default()
    };
    check(
        "bunny",
        &bake_both(
            &shared("stanford-bunny-lowres/stanford-bunny-lowres.glb"),
            &config,
        ),
        1e-4,
        0.1,
    );
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn cornell_box_scene_occlusion_agrees() {
    let config = BakeConfig {
        size: map_size(64),
        occluders: OccluderScope::Scene,
        max_distance: MaxDistance::Infinite,
        ..Default::default()
    };
    check(
        "cornell box",
        &bake_both(&shared("cornell-box/cornell-box-original.glb"), &config),
        1e-4,
        1e-4,
    );
}

/// Occluders split over several storage bindings (forced with a tiny chunk
/// limit) give the same sums, bit for bit, as one binding: the pairs keep
/// their order, so the blend adds the same terms in the same order.
#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn chunked_occluders_give_identical_sums() {
    let Evaluator::Gpu { ctx, .. } = common::test_gpu() else {
        unreachable!("test_gpu is a GPU evaluator")
    };
    let whole = aobake::gpu::OcclusionPass::new(&ctx.device);
    let chunked = aobake::gpu::OcclusionPass::new(&ctx.device).with_chunk_limit(37);
    let config = summed(&BakeConfig {
        size: map_size(64),
        occluders: OccluderScope::Scene,
        ..Default::default()
    });
    let mut objects = 0;
    for (_, inputs) in common::scene_inputs(&shared("sample-room/sample-room.glb"), &config) {
        assert!(inputs.occluders.len() > 37 * 3, "several chunks");
        let texels = common::texel_positions(config.size, &inputs.receivers);
        let gbuffer = aobake::gpu::GBuffer::from_texels(&ctx.device, &ctx.queue, &texels);
        let run = |pass: &aobake::gpu::OcclusionPass| {
            let i = aobake::gpu::OcclusionInputs {
                gbuffer: &gbuffer,
                occluders: &inputs.occluders,
                params: inputs.params,
                plan: &inputs.plan,
                falloff: Default::default(),
            };
            pass.run(ctx, &i, &mut |_, _| {}).unwrap()
        };
        let (a, b) = (run(&whole), run(&chunked));
        assert_eq!(a.sum, b.sum);
        assert_eq!(a.max, b.max);
        assert!(a.sum.iter().any(|&s| s > 0.0));
        objects += 1;
        if objects == 3 {
            break;
        }
    }
    assert_eq!(objects, 3);
}
