//! Tests of the union's shortcut where a texel's regions are apart: the
//! sum of their closed-form terms at the ray origin is their union.

use super::*;
use glam::vec3;

/// Where a texel's regions are apart, [`Occluders::summed`] (the terms at
/// the ray origin, P unmoved) is their exact union: walls in separate
/// sectors around a floor point, some dipping under it, some beyond δ, some
/// facing away, one-sided and two-sided, at δ = 2 and ∞. Two walls in one
/// sector, one behind the other, are not apart.
#[test]
fn apart_regions_sum_to_their_union() {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut rnd = |lo: f32, hi: f32| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((state >> 40) as f32 / (1u64 << 24) as f32)
    };
    let wall = |a0: f32, a1: f32, r: f32, (z0, z1): (f32, f32), away: bool| {
        let at = |a: f32, z: f32| vec3(r * a.cos(), r * a.sin(), z);
        let (p, q, s, t) = (at(a0, z0), at(a1, z0), at(a1, z1), at(a0, z1));
        // Facing the origin (its front towards the axis), or away.
        match away {
            false => [[p, s, q], [p, t, s]],
            true => [[p, q, s], [p, s, t]],
        }
    };
    let (n, x) = (Vec3::Z, Vec3::ZERO);
    let (mut checked, mut flipped) = (0, 0);
    for case in 0..80 {
        let two_sided = case % 2 == 0;
        let t_max = [2.0, f32::INFINITY][(case / 2) % 2];
        let k = 2 + case % 5;
        let sector = std::f32::consts::TAU / k as f32;
        let mut tris = Vec::new();
        for j in 0..k {
            let a0 = sector * j as f32 + rnd(0.0, 0.2) * sector;
            let away = two_sided && rnd(0.0, 1.0) < 0.4;
            flipped += away as u32;
            let z = (rnd(-0.3, 0.1), rnd(0.2, 2.0));
            tris.extend(wall(a0, a0 + 0.7 * sector, rnd(0.05, 2.6), z, away));
        }
        let scene = Scene::with_copies(&tris, tris.len());
        let set = Occluders::new(&scene, &tris, t_max, two_sided, 6.0);
        let mut scratch = Scratch::default();
        assert!(set.gather(x, n, MAX_REGIONS, &mut scratch), "case {case}");
        if !apart(&scratch.regions) {
            continue;
        }
        let union = union_form_factor(n, &scratch.regions) as f32;
        let summed = set.summed(x, n, &scratch.tris);
        assert!(
            (summed - union).abs() <= 2e-5,
            "case {case}: summed {summed}, union {union}"
        );
        checked += (union > 0.01) as u32;
    }
    assert!(
        checked > 30 && flipped > 10,
        "checked {checked}, flipped {flipped}"
    );
    // One wall behind another in the same sector: they overlap.
    let mut tris = wall(0.0, 1.0, 1.0, (0.0, 1.0), false).to_vec();
    tris.extend(wall(0.2, 0.8, 1.5, (0.2, 1.5), false));
    let scene = Scene::with_copies(&tris, tris.len());
    let set = Occluders::new(&scene, &tris, f32::INFINITY, false, 6.0);
    let mut scratch = Scratch::default();
    assert!(set.gather(x, n, MAX_REGIONS, &mut scratch));
    assert_eq!(scratch.regions.len(), 4);
    assert!(
        !apart(&scratch.regions),
        "walls one behind the other are apart"
    );
}
