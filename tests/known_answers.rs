//! Bakes of generated scenes with closed-form answers (spec §8), on both backends.
//!
//! Receivers are checked on texels away from chart edges (3×3 neighbourhood
//! covered), comparing the baked accessibility with 1 − F at the texel's world
//! position.

mod common;

use aobake::stages::evaluate::overlap::{self, OverlapMode};
use aobake::{
    AnalyticOptions, BakeConfig, Evaluator, Falloff, MaxDistance, OccluderScope, Occlusion,
};
use common::{
    boxed, interior_texels, map_size, quad, test_gpu, texel_positions, write_glb, MeshSpec,
    ObjectBake,
};
use glam::Vec3;

struct Baked {
    name: String,
    bake: ObjectBake,
    positions: aobake::stages::gbuffer::TexelBuffer,
}

fn bake_scene(meshes: &[MeshSpec], config: BakeConfig, evaluator: &Evaluator) -> Vec<Baked> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.glb");
    write_glb(&path, meshes);
    common::scene_inputs(&path, &config)
        .into_iter()
        .map(|(name, inputs)| Baked {
            name,
            positions: texel_positions(config.size, &inputs.receivers),
            bake: common::evaluate(evaluator, &config, &inputs),
        })
        .collect()
}

fn scene_config(size: u32, max_distance: MaxDistance) -> BakeConfig {
    BakeConfig {
        size: map_size(size),
        max_distance,
        occluders: OccluderScope::Scene,
        ..Default::default()
    }
}

/// Both overlap rules: the seed's sum and the compensation, which must keep
/// every single-occluder answer (and the closed room) as exact as the sum.
const MODES: [OverlapMode; 2] = [OverlapMode::None, OverlapMode::compensate()];

/// Largest |baked − expected| over interior texels of `name` under `mode`, with the count.
fn max_error_with(
    baked: &[Baked],
    name: &str,
    mode: OverlapMode,
    expected: impl Fn(Vec3) -> f32,
) -> (f32, usize) {
    let b = baked.iter().find(|b| b.name == name).expect("object baked");
    let accessibility = overlap::accessibility(mode, &b.bake.sum, &b.bake.max);
    let texels = interior_texels(&b.bake, &b.positions);
    let mut worst = 0.0f32;
    for &k in &texels {
        let e = (accessibility[k] - expected(b.positions.position[k])).abs();
        worst = worst.max(e);
    }
    (worst, texels.len())
}

/// The larger error of the two overlap rules.
fn max_error(baked: &[Baked], name: &str, expected: impl Fn(Vec3) -> f32) -> (f32, usize) {
    MODES
        .iter()
        .map(|&m| max_error_with(baked, name, m, &expected))
        .fold((0.0, 0), |a, b| (a.0.max(b.0), b.1))
}

/// A floor from x = 0.1 to `floor_end` (|y| ≤ 1) beside a wall in the plane
/// x = 0, facing +x, `height` tall and 4000 long.
fn floor_and_wall(floor_end: f32, height: f32) -> [MeshSpec; 2] {
    let (mut fp, mut fi) = (Vec::new(), Vec::new());
    quad(
        &mut fp,
        &mut fi,
        Vec3::new(0.1, -1.0, 0.0),
        Vec3::new(floor_end, -1.0, 0.0),
        Vec3::new(floor_end, 1.0, 0.0),
        Vec3::new(0.1, 1.0, 0.0),
    );
    let (mut wp, mut wi) = (Vec::new(), Vec::new());
    let l = 2000.0;
    quad(
        &mut wp,
        &mut wi,
        Vec3::new(0.0, -l, 0.0),
        Vec3::new(0.0, l, 0.0),
        Vec3::new(0.0, l, height),
        Vec3::new(0.0, -l, height),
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

/// T5: floor beside a tall, very long wall at x = 0; F = ½(1 − d/√(d² + H²)).
fn wall_case(evaluator: &Evaluator) {
    let h = 1.0f32;
    let meshes = floor_and_wall(2.0, h);
    let baked = bake_scene(&meshes, scene_config(128, MaxDistance::Infinite), evaluator);
    let (err, n) = max_error(&baked, "floor", |x| {
        let d = x.x;
        1.0 - 0.5 * (1.0 - d / (d * d + h * h).sqrt())
    });
    assert!(n > 1000, "too few interior texels: {n}");
    eprintln!("T5 wall: max error {err} over {n} texels");
    assert!(err < 0.005, "T5 wall: max error {err} over {n} texels");
}

/// A hard cut at δ = 1 (world units): floor beside a wall taller than δ and
/// very long; the wall within δ of a floor texel at distance d is a half-disk
/// of radius ρ = √(δ² − d²), F = (1/π)[atan(ρ/d) − dρ/δ²] (0 beyond δ). The
/// seed's falloff g_P on the same scene is lighter, by more than 0.02.
fn hard_cut_wall_case(evaluator: &Evaluator) {
    let (h, delta) = (10.0f32, 1.0f32);
    let meshes = floor_and_wall(1.5, h);
    let expected = |x: Vec3| {
        let d = x.x;
        if d >= delta {
            return 1.0;
        }
        let rho = (delta * delta - d * d).sqrt();
        1.0 - ((rho / d).atan() - d * rho / (delta * delta)) / std::f32::consts::PI
    };
    let with = |falloff| BakeConfig {
        occlusion: Occlusion::Analytic(AnalyticOptions {
            falloff,
            ..Default::default()
        }),
        ..scene_config(128, MaxDistance::World(delta))
    };
    let hard = bake_scene(&meshes, with(Falloff::HardCut), evaluator);
    let (err, n) = max_error_with(&hard, "floor", OverlapMode::None, expected);
    assert!(n > 1000, "too few interior texels: {n}");
    eprintln!("hard-cut wall at δ = {delta}: max error {err} over {n} texels");
    assert!(
        err < 0.002,
        "hard-cut wall: max error {err} over {n} texels"
    );
    let linear = bake_scene(&meshes, with(Falloff::Linear), evaluator);
    let (gap, _) = max_error_with(&linear, "floor", OverlapMode::None, expected);
    eprintln!("the seed's g_P on the same wall: max difference {gap}");
    assert!(gap > 0.02, "g_P should be lighter than the hard cut: {gap}");
}

/// T6: floor in a crease with an infinite plane at dihedral angle α; F = cos²(α/2).
fn crease_case(evaluator: &Evaluator, alpha_deg: f32) {
    let a = alpha_deg.to_radians();
    let (mut fp, mut fi) = (Vec::new(), Vec::new());
    quad(
        &mut fp,
        &mut fi,
        Vec3::new(0.05, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.05, 1.0, 0.0),
    );
    // Plane through the y axis along (cos α, 0, sin α), front side into the wedge.
    let dir = Vec3::new(a.cos(), 0.0, a.sin());
    let (l, w) = (3000.0f32, 3000.0f32);
    let (mut op, mut oi) = (Vec::new(), Vec::new());
    let (p0, p1, p2, p3) = (
        Vec3::new(0.0, -w, 0.0),
        Vec3::new(0.0, w, 0.0),
        Vec3::new(0.0, w, 0.0) + dir * l,
        Vec3::new(0.0, -w, 0.0) + dir * l,
    );
    quad(&mut op, &mut oi, p0, p1, p2, p3);
    let n_front = (p1 - p0).cross(p3 - p0).normalize();
    assert!(
        (n_front - Vec3::new(a.sin(), 0.0, -a.cos())).length() < 1e-4,
        "crease occluder faces the wedge"
    );
    let meshes = [
        MeshSpec {
            name: "floor",
            positions: fp,
            indices: fi,
        },
        MeshSpec {
            name: "plane",
            positions: op,
            indices: oi,
        },
    ];
    let baked = bake_scene(&meshes, scene_config(96, MaxDistance::Infinite), evaluator);
    let expected = 1.0 - (a / 2.0).cos().powi(2);
    let (err, n) = max_error(&baked, "floor", |_| expected);
    assert!(n > 500, "too few interior texels: {n}");
    eprintln!("T6 crease {alpha_deg}°: max error {err} over {n} texels");
    assert!(err < 0.005, "T6 crease {alpha_deg}°: max error {err} over {n} texels (expected accessibility {expected})");
}

/// T7: every interior texel of a closed room (inward faces) with δ = ∞ is fully occluded.
fn closed_box_case(evaluator: &Evaluator) {
    let (p, i) = boxed(Vec3::new(-1.0, -1.5, 0.0), Vec3::new(2.0, 1.0, 1.2), true);
    let meshes = [MeshSpec {
        name: "room",
        positions: p,
        indices: i,
    }];
    let config = BakeConfig {
        size: map_size(128),
        max_distance: MaxDistance::Infinite,
        ..Default::default()
    };
    let baked = bake_scene(&meshes, config, evaluator);
    let (err, n) = max_error(&baked, "room", |_| 0.0);
    assert!(n > 1000, "too few interior texels: {n}");
    eprintln!("closed box: max accessibility {err} over {n} texels");
    assert!(
        err < 0.005,
        "closed box: max accessibility {err} over {n} texels"
    );
}

/// T14: two squares stacked over a floor, facing it (half-width 1 at heights 1
/// and 2): the lower one hides the upper, so the truth is the lower square's
/// form factor alone, which the seed's sum exceeds by the upper one's. The
/// compensation must move every texel toward the truth and never past it.
fn stacked_squares_case(evaluator: &Evaluator) {
    let (mut fp, mut fi) = (Vec::new(), Vec::new());
    quad(
        &mut fp,
        &mut fi,
        Vec3::new(-0.5, -0.5, 0.0),
        Vec3::new(0.5, -0.5, 0.0),
        Vec3::new(0.5, 0.5, 0.0),
        Vec3::new(-0.5, 0.5, 0.0),
    );
    let square = |z: f32| {
        let (mut p, mut i) = (Vec::new(), Vec::new());
        // Facing -z, toward the floor.
        quad(
            &mut p,
            &mut i,
            Vec3::new(-1.0, -1.0, z),
            Vec3::new(-1.0, 1.0, z),
            Vec3::new(1.0, 1.0, z),
            Vec3::new(1.0, -1.0, z),
        );
        (p, i)
    };
    let ((lp, li), (up, ui)) = (square(1.0), square(2.0));
    let lower_tris: Vec<[Vec3; 3]> = li
        .chunks(3)
        .map(|t| std::array::from_fn(|k| Vec3::from(lp[t[k] as usize])))
        .collect();
    let meshes = [
        MeshSpec {
            name: "floor",
            positions: fp,
            indices: fi,
        },
        MeshSpec {
            name: "lower",
            positions: lp,
            indices: li,
        },
        MeshSpec {
            name: "upper",
            positions: up,
            indices: ui,
        },
    ];
    let config = scene_config(64, MaxDistance::Infinite);
    let baked = bake_scene(&meshes, config.clone(), evaluator);
    let b = baked.iter().find(|b| b.name == "floor").unwrap();
    let params = aobake_shaders::AoParams::for_scene(
        (Vec3::new(1.0, 1.0, 2.0) - Vec3::new(-1.0, -1.0, 0.0)).length(),
        None,
    );
    let compensated = overlap::accessibility(OverlapMode::compensate(), &b.bake.sum, &b.bake.max);
    let texels = interior_texels(&b.bake, &b.positions);
    assert!(
        texels.len() > 500,
        "too few interior texels: {}",
        texels.len()
    );
    // The lower square's term alone.
    let truth_at = |k: usize| {
        let (x, n) = (b.positions.position[k], b.positions.normal[k]);
        1.0 - lower_tris
            .iter()
            .map(|t| aobake_shaders::reference::aov_occlusion(x, n, t[0], t[1], t[2], params))
            .sum::<f32>()
    };
    let (mut err_none, mut err_comp) = (0.0f64, 0.0f64);
    for &k in &texels {
        let truth = truth_at(k);
        let (none, comp) = (b.bake.accessibility[k], compensated[k]);
        // The seed over-occludes; the compensation stays between it and the truth.
        assert!(
            none < truth - 0.05,
            "sum should over-occlude: {none} vs {truth}"
        );
        assert!(
            comp > none + 0.05 && comp <= truth + 1e-5,
            "compensated {comp} outside ({none}, {truth}] at texel {k}"
        );
        err_none += (truth - none) as f64;
        err_comp += (truth - comp) as f64;
    }
    let n = texels.len() as f64;
    eprintln!(
        "T14 stacked squares: mean error none {:.4}, compensate {:.4} over {n} texels",
        err_none / n,
        err_comp / n
    );
    assert!(
        err_comp < 0.6 * err_none,
        "compensation must cut the T14 error"
    );
    // The union resolves the overlap: the truth within the noise of its rays.
    let config = BakeConfig {
        occlusion: union_occlusion(),
        ..config
    };
    let (_, floor) = common::scene_inputs(&scene_path(&meshes), &config)
        .into_iter()
        .find(|(name, _)| name == "floor")
        .unwrap();
    let union = common::evaluate_map(evaluator, &config, &floor);
    let (mut worst, mut mean, mut sq) = (0.0f32, 0.0f64, 0.0f64);
    for &k in &texels {
        let truth = truth_at(k);
        worst = worst.max((union.texels[k] - truth).abs());
        mean += (union.texels[k] - truth) as f64;
        sq += ((union.texels[k] - truth) as f64).powi(2);
    }
    let n = texels.len() as f64;
    let (mean, rmse) = (mean / n, (sq / n).sqrt());
    // The truth lies on the bracket's lower end here (the lower square's
    // own term), and the union is clamped into the bracket, so its noise
    // shows as a small darkening on average.
    eprintln!("T14 union: worst {worst:.4}, rmse {rmse:.4}, mean {mean:+.5}");
    assert!(
        worst < 0.015 && rmse < 0.004,
        "T14 union: worst {worst}, rmse {rmse}"
    );
}

/// The hard cut with the union, the quantity users compare against.
fn union_occlusion() -> aobake::Occlusion {
    aobake::Occlusion::Analytic(aobake::AnalyticOptions {
        falloff: aobake::Falloff::HardCut,
        overlap: OverlapMode::Union(Default::default()),
        ..Default::default()
    })
}

/// `meshes` written to a glb in a fresh temporary folder (kept for the test run).
fn scene_path(meshes: &[MeshSpec]) -> std::path::PathBuf {
    let dir = tempfile::tempdir().unwrap().keep();
    let path = dir.join("scene.glb");
    write_glb(&path, meshes);
    path
}

/// A cube resting on a ground plane: the ground under it and its bottom face are fully
/// occluded (coplanar contact: what the m_k offset is for), at the default δ.
fn cube_on_ground_case(evaluator: &Evaluator) {
    let (mut gp, mut gi) = (Vec::new(), Vec::new());
    quad(
        &mut gp,
        &mut gi,
        Vec3::new(-3.0, -3.0, 0.0),
        Vec3::new(3.0, -3.0, 0.0),
        Vec3::new(3.0, 3.0, 0.0),
        Vec3::new(-3.0, 3.0, 0.0),
    );
    let (cp, ci) = boxed(Vec3::new(-0.5, -0.5, 0.0), Vec3::new(0.5, 0.5, 1.0), false);
    let meshes = [
        MeshSpec {
            name: "ground",
            positions: gp,
            indices: gi,
        },
        MeshSpec {
            name: "cube",
            positions: cp,
            indices: ci,
        },
    ];
    let config = scene_config(256, MaxDistance::SceneFraction(0.1));
    let baked = bake_scene(&meshes, config.clone(), evaluator);
    let union_config = BakeConfig {
        occlusion: union_occlusion(),
        ..config
    };
    let union = common::scene_inputs(&scene_path(&meshes), &union_config);
    let inside = |x: Vec3| x.x.abs() < 0.4 && x.y.abs() < 0.4 && x.z.abs() < 1e-4;
    for name in ["ground", "cube"] {
        let b = baked.iter().find(|b| b.name == name).unwrap();
        let (_, u) = union.iter().find(|(n, _)| n == name).unwrap();
        let union_map = common::evaluate_map(evaluator, &union_config, u);
        let texels: Vec<usize> = interior_texels(&b.bake, &b.positions)
            .into_iter()
            .filter(|&k| {
                inside(b.positions.position[k])
                    && (name == "ground" || b.positions.normal[k].z < -0.9)
            })
            .collect();
        assert!(
            texels.len() > 30,
            "{name}: too few contact texels: {}",
            texels.len()
        );
        let worst = texels
            .iter()
            .map(|&k| b.bake.accessibility[k])
            .fold(0.0f32, f32::max);
        eprintln!(
            "{name}: max accessibility {worst} over {} contact texels",
            texels.len()
        );
        assert!(
            worst < 0.01,
            "{name}: contact texels not fully occluded, max accessibility {worst}"
        );
        let worst_union = texels
            .iter()
            .map(|&k| union_map.texels[k])
            .fold(0.0f32, f32::max);
        assert!(
            worst_union < 0.01,
            "{name}: union: contact texels not fully occluded, max accessibility {worst_union}"
        );
    }
}

#[test]
fn cpu_wall_t5() {
    wall_case(&Evaluator::Cpu);
}

#[test]
fn cpu_hard_cut_wall() {
    hard_cut_wall_case(&Evaluator::Cpu);
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn gpu_hard_cut_wall() {
    hard_cut_wall_case(test_gpu());
}

#[test]
fn cpu_crease_t6() {
    for a in [30.0, 60.0, 90.0, 120.0, 150.0] {
        crease_case(&Evaluator::Cpu, a);
    }
}

#[test]
fn cpu_closed_box_t7() {
    closed_box_case(&Evaluator::Cpu);
}

#[test]
fn cpu_stacked_squares_t14() {
    stacked_squares_case(&Evaluator::Cpu);
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn gpu_stacked_squares_t14() {
    stacked_squares_case(test_gpu());
}

#[test]
fn cpu_cube_on_ground() {
    cube_on_ground_case(&Evaluator::Cpu);
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn gpu_wall_t5() {
    wall_case(test_gpu());
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn gpu_crease_t6() {
    for a in [30.0, 60.0, 90.0, 120.0, 150.0] {
        crease_case(test_gpu(), a);
    }
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn gpu_closed_box_t7() {
    closed_box_case(test_gpu());
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn gpu_cube_on_ground() {
    cube_on_ground_case(test_gpu());
}
