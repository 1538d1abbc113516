//! A face modelled twice (each of the Cornell box's boxes has one side
//! twice): the union must see it once. The overlap module's disjoint groups
//! used to join coplanar copies, so the analytic bracket closed on twice the
//! face's term and no ray was cast (src/stages/evaluate/overlap.rs).

mod common;

use aobake::stages::evaluate::overlap::OverlapMode;
use aobake::{
    AnalyticOptions, BakeConfig, Evaluator, Falloff, MaxDistance, OccluderScope, Occlusion,
};
use common::{interior_texels, map_size, quad, test_gpu, texel_positions, write_glb, MeshSpec};
use glam::Vec3;

/// A face modelled twice (each of the Cornell box's boxes has one) is seen
/// once: the default bake of a floor under a doubled square is that square's
/// own term, within the union's ray noise (the sum alone would count it twice).
fn doubled_face_case(evaluator: &Evaluator) {
    let (mut fp, mut fi) = (Vec::new(), Vec::new());
    let c = |x, y, z| Vec3::new(x, y, z);
    quad(
        &mut fp,
        &mut fi,
        c(-0.5, -0.5, 0.0),
        c(0.5, -0.5, 0.0),
        c(0.5, 0.5, 0.0),
        c(-0.5, 0.5, 0.0),
    );
    let (mut sp, mut si) = (Vec::new(), Vec::new());
    quad(
        &mut sp,
        &mut si,
        c(-1.0, -1.0, 1.0),
        c(-1.0, 1.0, 1.0),
        c(1.0, 1.0, 1.0),
        c(1.0, -1.0, 1.0),
    );
    let once: Vec<[Vec3; 3]> = si
        .chunks(3)
        .map(|t| std::array::from_fn(|k| Vec3::from(sp[t[k] as usize])))
        .collect();
    let twice = [si.clone(), si].concat();
    let meshes = [
        MeshSpec {
            name: "floor",
            positions: fp,
            indices: fi,
        },
        MeshSpec {
            name: "square",
            positions: sp,
            indices: twice,
        },
    ];
    let config = BakeConfig {
        size: map_size(64),
        max_distance: MaxDistance::Infinite,
        occluders: OccluderScope::Scene,
        occlusion: Occlusion::Analytic(AnalyticOptions {
            falloff: Falloff::HardCut,
            overlap: OverlapMode::Union(Default::default()),
            ..Default::default()
        }),
        ..Default::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.glb");
    write_glb(&path, &meshes);
    let (_, floor) = common::scene_inputs(&path, &config)
        .into_iter()
        .find(|(name, _)| name == "floor")
        .unwrap();
    let sums = common::evaluate(evaluator, &config, &floor);
    let gbuf = texel_positions(config.size, &floor.receivers);
    let union = common::evaluate_map(evaluator, &config, &floor);
    let params = aobake_shaders::AoParams::for_scene(3.0, None);
    let texels = interior_texels(&sums, &gbuf);
    assert!(
        texels.len() > 500,
        "too few interior texels: {}",
        texels.len()
    );
    let (mut worst, mut sq) = (0.0f32, 0.0f64);
    for &k in &texels {
        let (x, n) = (gbuf.position[k], gbuf.normal[k]);
        let term: f32 = once
            .iter()
            .map(|t| aobake_shaders::reference::aov_occlusion(x, n, t[0], t[1], t[2], params))
            .sum();
        assert!(term > 0.3, "the square covers the floor from above: {term}");
        let e = union.texels[k] - (1.0 - term);
        worst = worst.max(e.abs());
        sq += (e as f64).powi(2);
    }
    let rmse = (sq / texels.len() as f64).sqrt();
    eprintln!("doubled face: worst {worst:.4}, rmse {rmse:.4}");
    assert!(
        worst < 0.015 && rmse < 0.004,
        "doubled face: worst {worst}, rmse {rmse}"
    );
}

#[test]
fn cpu_doubled_face() {
    doubled_face_case(&Evaluator::Cpu);
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn gpu_doubled_face() {
    doubled_face_case(test_gpu());
}
