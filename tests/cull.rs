//! Tile culling keeps the answer: `--cull tiles` and `--cull none` agree within
//! 1e-6 on every texel, on both backends, while evaluating far fewer pairs.

mod common;

use aobake::bake::{self, Evaluator, MaxDistance, OccluderScope};
use aobake::{BakeConfig, CullMode, Stage};
use std::path::Path;

fn shared(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/assets")
        .join(rel)
}

fn compare(name: &str, input: &Path, config: BakeConfig, evaluator: &Evaluator, min_saving: f64) {
    let scene = aobake::scene::load(input).unwrap();
    let delta = bake::resolve_max_distance(config.max_distance, &scene.bounds);
    let all = bake::scene_occluders(&scene);
    let (mut culled_pairs, mut full_pairs, mut texels, mut occluded) = (0u64, 0u64, 0usize, 0usize);
    for o in &scene.objects {
        let run = |mode| {
            let c = BakeConfig {
                cull: mode,
                ..config.clone()
            };
            let inputs = bake::object_inputs(&scene, o, &c, delta, &all).unwrap();
            let mut on_stage = |_: Stage, _: u64| {};
            let b = evaluator
                .evaluate(
                    c.size,
                    &inputs.receivers,
                    &inputs.occluders,
                    inputs.params,
                    &inputs.plan,
                    &mut on_stage,
                    &|_, _| {},
                )
                .unwrap();
            (b, inputs.plan.texel_pairs())
        };
        let ((tiles, tp), (none, np)) = (run(CullMode::Tiles), run(CullMode::None));
        culled_pairs += tp;
        full_pairs += np;
        assert_eq!(
            tiles.covered, none.covered,
            "{name}/{}: coverage differs",
            o.name
        );
        for k in 0..tiles.covered.len() {
            if tiles.covered[k] {
                texels += 1;
                occluded += (none.accessibility[k] < 0.99) as usize;
                let d = (tiles.accessibility[k] - none.accessibility[k]).abs();
                assert!(d <= 1e-6, "{name}/{}: texel {k} differs by {d}", o.name);
            }
        }
    }
    let saving = full_pairs as f64 / culled_pairs.max(1) as f64;
    eprintln!("{name}: {texels} texels ({occluded} occluded), {culled_pairs} of {full_pairs} pairs ({saving:.1}x fewer)");
    assert!(
        occluded > texels / 50,
        "{name}: too little occlusion to prove anything"
    );
    assert!(
        saving >= min_saving,
        "{name}: culling saved only {saving:.2}x"
    );
}

fn cases(evaluator: &Evaluator) {
    let room = BakeConfig {
        size: 64,
        occluders: OccluderScope::Scene,
        ..Default::default()
    };
    compare(
        "sample-room scene 10%",
        &shared("sample-room/sample-room.glb"),
        room.clone(),
        evaluator,
        3.0,
    );
    let bunny = BakeConfig {
        size: 128,
        ..Default::default()
    };
    compare(
        "bunny self 10%",
        &shared("stanford-bunny-lowres/stanford-bunny-lowres.glb"),
        bunny,
        evaluator,
        3.0,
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
    );
}

#[test]
fn cpu_culling_is_exact() {
    cases(&Evaluator::Cpu);
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn gpu_culling_is_exact() {
    cases(common::test_gpu());
}
