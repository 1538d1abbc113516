//! `--backfaces count` (the default) for the analytic method: the open parts
//! of the occluders block from either side, as in Blender and the ray tracer
//! (src/stages/evaluate/sides.rs), on both backends, and the one-sided rule
//! stays one flag away.

mod common;

use aobake::{
    AnalyticOptions, Backfaces, BakeConfig, Evaluator, Falloff, MaxDistance, OccluderScope,
    Occlusion, RayOptions,
};
use common::{interior_texels, map_size, quad, test_gpu, texel_positions, write_glb, MeshSpec};
use glam::Vec3;

/// A floor from x = 0.1 to 1.5 (|y| ≤ 1) beside a 10-tall, 4000-long wall in
/// the plane x = 0 whose front faces away from the floor (−x): a single
/// layer, so the floor sees its back.
fn floor_and_turned_wall() -> [MeshSpec; 2] {
    let (mut fp, mut fi) = (Vec::new(), Vec::new());
    quad(
        &mut fp,
        &mut fi,
        Vec3::new(0.1, -1.0, 0.0),
        Vec3::new(1.5, -1.0, 0.0),
        Vec3::new(1.5, 1.0, 0.0),
        Vec3::new(0.1, 1.0, 0.0),
    );
    let (mut wp, mut wi) = (Vec::new(), Vec::new());
    let (l, h) = (2000.0, 10.0);
    quad(
        &mut wp,
        &mut wi,
        Vec3::new(0.0, l, 0.0),
        Vec3::new(0.0, -l, 0.0),
        Vec3::new(0.0, -l, h),
        Vec3::new(0.0, l, h),
    );
    [
        MeshSpec {
            name: "floor",
            positions: fp,
            indices: fi,
        },
        MeshSpec {
            name: "wall",
            positions: wp,
            indices: wi,
        },
    ]
}

fn config(occlusion: Occlusion) -> BakeConfig {
    BakeConfig {
        size: map_size(128),
        max_distance: MaxDistance::World(1.0),
        occluders: OccluderScope::Scene,
        occlusion,
        ..Default::default()
    }
}

fn analytic(backfaces: Backfaces) -> Occlusion {
    Occlusion::Analytic(AnalyticOptions {
        falloff: Falloff::HardCut,
        backfaces,
        ..Default::default()
    })
}

/// The floor's interior texels: (world position, accessibility) of the
/// whole evaluate stage under `config`.
fn floor(evaluator: &Evaluator, config: &BakeConfig) -> Vec<(Vec3, f32)> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.glb");
    write_glb(&path, &floor_and_turned_wall());
    let (_, prepared) = common::scene_inputs(&path, config)
        .into_iter()
        .find(|(name, _)| name == "floor")
        .unwrap();
    let positions = texel_positions(config.size, &prepared.receivers);
    let bake = common::evaluate(evaluator, config, &prepared);
    let map = common::evaluate_map(evaluator, config, &prepared);
    interior_texels(&bake, &positions)
        .into_iter()
        .map(|k| (positions.position[k], map.texels[k]))
        .collect()
}

/// The hard cut at δ = 1 beside a wall seen from its back: the closed form
/// of the front-facing wall (known_answers.rs), F = (1/π)[atan(ρ/d) − dρ/δ²],
/// ρ = √(δ² − d²); with `--backfaces ignore` the floor is open.
fn turned_wall_case(evaluator: &Evaluator) {
    let expected = |x: Vec3| {
        let d = x.x;
        if d >= 1.0 {
            return 1.0;
        }
        let rho = (1.0 - d * d).sqrt();
        1.0 - ((rho / d).atan() - d * rho) / std::f32::consts::PI
    };
    let both = floor(evaluator, &config(analytic(Backfaces::Count)));
    assert!(both.len() > 1000, "too few interior texels: {}", both.len());
    let worst = both
        .iter()
        .map(|&(x, a)| (a - expected(x)).abs())
        .fold(0.0f32, f32::max);
    eprintln!("turned wall, back faces count: max error {worst}");
    assert!(worst < 0.002, "turned wall: max error {worst}");
    let front = floor(evaluator, &config(analytic(Backfaces::Ignore)));
    let darkest = front.iter().map(|&(_, a)| a).fold(1.0f32, f32::min);
    assert_eq!(darkest, 1.0, "one-sided: the wall's back does not occlude");
}

#[test]
fn cpu_turned_wall_counts_its_back() {
    turned_wall_case(&Evaluator::Cpu);
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn gpu_turned_wall_counts_its_back() {
    turned_wall_case(test_gpu());
}

/// The default bake and the ray tracer (both sides) agree on the turned
/// wall to the rays' noise, and the one-sided pair agrees too.
#[test]
fn the_default_bake_and_the_ray_tracer_count_the_same_sides() {
    let rays = |backfaces| {
        Occlusion::Raytrace(RayOptions {
            rays: 1024,
            backfaces,
            seed: 7,
        })
    };
    for backfaces in [Backfaces::Count, Backfaces::Ignore] {
        let aov = floor(&Evaluator::Cpu, &config(analytic(backfaces)));
        let rt = floor(&Evaluator::Cpu, &config(rays(backfaces)));
        assert_eq!(aov.len(), rt.len());
        let mse = aov
            .iter()
            .zip(&rt)
            .map(|(a, r)| ((a.1 - r.1) as f64).powi(2))
            .sum::<f64>()
            / aov.len() as f64;
        let dark = aov.iter().filter(|a| a.1 < 0.9).count();
        eprintln!(
            "{backfaces:?}: RMSE {:.5}, {dark} texels below 0.9",
            mse.sqrt()
        );
        assert!(mse.sqrt() < 0.005, "{backfaces:?}: RMSE {}", mse.sqrt());
        match backfaces {
            Backfaces::Count => assert!(dark > aov.len() / 4, "{dark} dark texels"),
            Backfaces::Ignore => assert_eq!(dark, 0),
        }
    }
}
