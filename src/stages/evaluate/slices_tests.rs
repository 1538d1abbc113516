//! Tests of the slices: many slices converge to the exact union (random
//! overlapping triangles at a finite δ and at ∞, and T14), sixteen slices
//! are unbiased over the texels' shifts, back faces block only two-sided,
//! and one slice's weight is the hemisphere's where everything is covered.

use super::super::exact::tests::{exact_union as exact, facing, random_facing, t14, Rng};
use super::super::sampling::texel_frame;
use super::*;
use glam::vec3;

/// `planes` slices of texel `k`'s frame from the origin, normal +z.
fn sliced(scene: &Scene, planes: u32, delta: Option<f32>, two_sided: bool, k: u64) -> f64 {
    let frame = texel_frame(Vec3::Z, 7, k);
    let t_max = delta.unwrap_or(f32::INFINITY);
    scene.sliced(Vec3::ZERO, frame, planes, t_max, two_sided, &mut Vec::new()) as f64
}

/// Random overlapping triangles (some crossing the tangent plane, some
/// past δ): 2048 slices come within 1e-3 of the closed-form union.
#[test]
fn many_slices_give_the_exact_union() {
    let mut rng = Rng(0x2545f4914f6cdd1d);
    let mut checked = 0;
    for case in 0..16 {
        let delta = [Some(0.7), None][case % 2];
        let tris = random_facing(&mut rng, 2 + case % 6);
        let mut scene = Scene::new(&tris);
        let (want, got) = (
            exact(&tris, delta),
            sliced(&scene, 2048, delta, false, case as u64),
        );
        // Without the decoded tree (too deep for its stack), every triangle
        // is offered: the same answer.
        scene.wide = None;
        let plain = sliced(&scene, 2048, delta, false, case as u64);
        assert!(
            (plain - got).abs() < 1e-6,
            "case {case}: {plain} without the tree, {got}"
        );
        assert!(
            (want - got).abs() < 1e-3,
            "case {case}: exact {want}, slices {got}"
        );
        checked += (want > 0.05) as usize;
    }
    assert!(checked >= 10, "only {checked} cases see much");
}

/// T14: the square at height 1 hides the one at height 2 (0.55409, the
/// lower square's form factor from its axis; 0.794 summed).
#[test]
fn stacked_squares_give_the_lower_one() {
    let tris = t14();
    let alone = (4.0 / std::f64::consts::PI) * 0.5f64.sqrt() * 0.5f64.sqrt().atan();
    let got = sliced(&Scene::new(&tris), 1024, None, false, 3);
    assert!(
        (got - alone).abs() < 1e-4,
        "T14 slices {got}, lower square {alone}"
    );
}

/// Sixteen slices, averaged over 256 texels' shifts, come within 1e-3 of
/// the exact union (each texel's own estimate is off by more).
#[test]
fn sixteen_slices_are_unbiased_over_the_shifts() {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    let tris = random_facing(&mut rng, 6);
    let scene = Scene::new(&tris);
    let want = exact(&tris, Some(0.8));
    let each: Vec<f64> = (0..256)
        .map(|k| sliced(&scene, 16, Some(0.8), false, k))
        .collect();
    let mean = each.iter().sum::<f64>() / each.len() as f64;
    let spread = each.iter().map(|e| (e - want).abs()).fold(0.0, f64::max);
    assert!((mean - want).abs() < 1e-3, "mean {mean}, exact {want}");
    assert!(
        spread > 2e-3,
        "every texel within {spread}: the shifts do nothing"
    );
}

/// Back faces: triangles facing away block only two-sided; a closed box
/// around the texel blocks every direction (weight 1), and nothing past δ.
#[test]
fn sides_and_the_cut() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let away: Vec<[Vec3; 3]> = random_facing(&mut rng, 5)
        .into_iter()
        .map(|[a, b, c]| [a, c, b])
        .collect();
    let scene = Scene::new(&away);
    assert_eq!(sliced(&scene, 64, Some(0.7), false, 1), 0.0);
    let two = sliced(&scene, 2048, Some(0.7), true, 1);
    let front = exact(
        &away.iter().map(|&[a, b, c]| [a, c, b]).collect::<Vec<_>>(),
        Some(0.7),
    );
    assert!(
        (two - front).abs() < 1e-3,
        "two-sided {two}, flipped {front}"
    );
    // A box of half-size 1 around the texel (its floor just under it).
    let (lo, hi) = (vec3(-1.0, -1.0, -0.01), vec3(1.0, 1.0, 1.0));
    let corner = |i: usize| {
        vec3(
            [lo.x, hi.x][i & 1],
            [lo.y, hi.y][i >> 1 & 1],
            [lo.z, hi.z][i >> 2],
        )
    };
    let faces = [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    let boxed: Vec<[Vec3; 3]> = faces
        .iter()
        .flat_map(|f| [[f[0], f[1], f[2]], [f[0], f[2], f[3]]])
        .map(|t| facing(t.map(corner)))
        .collect();
    let scene = Scene::new(&boxed);
    let closed = sliced(&scene, 16, None, false, 2);
    assert!((closed - 1.0).abs() < 1e-5, "closed box {closed}");
    assert_eq!(sliced(&scene, 16, Some(0.9), false, 2), 0.0, "all past δ");
}
