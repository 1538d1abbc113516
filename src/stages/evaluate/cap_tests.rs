//! Tests of the open cap: a triangle's steepest point against dense
//! sampling, no ray of the cap is ever blocked, the band's directions keep
//! the cosine weight within the band, and the band's rays measure the
//! exact union without bias over the texels' shifts.

use super::super::exact::tests::{exact_union as exact, facing, Rng};
use super::super::sampling::{
    coherent_points, directions_at, directions_in_band, orthonormal_basis, texel_frame,
};
use super::*;
use glam::vec3;

/// Low occluders around the origin (a ring of walls 1.5–4 away, up to a
/// height of 1.2, some dipping under the tangent plane), facing it: the
/// cap above them is open.
fn low_ring(rng: &mut Rng, n: usize) -> Vec<[Vec3; 3]> {
    (0..n)
        .map(|_| {
            let phi = rng.next(0.0, std::f32::consts::TAU);
            let r = rng.next(1.5, 4.0);
            let c = vec3(r * phi.cos(), r * phi.sin(), rng.next(-0.2, 0.6));
            facing([
                c + rng.point(-0.6, 0.6),
                c + rng.point(-0.6, 0.6),
                c + rng.point(-0.6, 0.6),
            ])
        })
        .collect()
}

/// [`steepest`] is the highest elevation over a dense barycentric grid of
/// the triangle (never below it, and within the grid's spacing above), and
/// 1 where the normal's ray meets the triangle.
#[test]
fn steepest_is_the_triangles_highest_point() {
    let mut rng = Rng(0x853c49e6748fea9b);
    let side = 300;
    let mut through = 0;
    for case in 0..200 {
        let n = rng.point(-1.0, 1.0).normalize_or(Vec3::Z);
        // A third of them about the normal's ray.
        let c = match case % 3 == 1 {
            true => n * rng.next(0.5, 3.0) + rng.point(-0.2, 0.2),
            false => rng.point(-2.0, 2.0),
        };
        let spread = [0.3, 1.0, 3.0][case % 3];
        let v = [0, 1, 2].map(|_| c + rng.point(-spread, spread));
        if (v[1] - v[0]).cross(v[2] - v[0]).length() < 1e-3 {
            continue;
        }
        // The origin must not lie on the triangle: keep it away from it.
        let nrm = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
        if nrm.dot(v[0]).abs() < 0.05 {
            continue;
        }
        let mut best = f32::MIN;
        for i in 0..=side {
            for j in 0..=side - i {
                let (a, b) = (i as f32 / side as f32, j as f32 / side as f32);
                let p = v[0] + a * (v[1] - v[0]) + b * (v[2] - v[0]);
                best = best.max(n.dot(p) / p.length());
            }
        }
        let got = steepest(v, n);
        assert!(
            got >= best - 1e-5,
            "case {case}: {got} below the grid's {best}"
        );
        assert!(
            got <= best + 2e-3,
            "case {case}: {got} far above the grid's {best}"
        );
        through += (got == 1.0) as u32;
    }
    assert!(
        through > 5,
        "only {through} triangles met by the normal's ray"
    );
}

/// No direction of the open cap is blocked: over random low scenes, at a
/// finite δ and at ∞, 20,000 directions with n·d above √band each miss
/// every occluder; and the cap opens at all (bands under half).
#[test]
fn no_ray_of_the_cap_is_blocked() {
    let mut rng = Rng(0xda3e39cb94b95bdb);
    let (mut small, mut checked) = (0, 0);
    for case in 0..40 {
        let tris = low_ring(&mut rng, 3 + case % 12);
        let scene = Scene::new(&tris);
        let t_max = [2.5, f32::INFINITY][case % 2];
        let band = scene.band(Vec3::ZERO, Vec3::Z, t_max, 1.0);
        assert!((0.0..=1.0).contains(&band), "case {case}: band {band}");
        small += (band < 0.5) as u32;
        let z = band.sqrt();
        let (t, b) = orthonormal_basis(Vec3::Z);
        for _ in 0..500 {
            // A direction just above the band's edge, or anywhere above.
            let cos = z + (1.0 - z) * rng.next(0.0, 1.0).powi(3);
            let phi = rng.next(0.0, std::f32::consts::TAU);
            let sin = (1.0 - cos * cos).max(0.0).sqrt();
            let d = (sin * (phi.cos() * t + phi.sin() * b) + cos * Vec3::Z).normalize();
            if d.z <= z {
                continue;
            }
            assert!(
                !scene.blocks(Vec3::ZERO, d, t_max, true),
                "case {case}: {d} blocked above the band's edge {z}"
            );
            checked += 1;
        }
    }
    assert!(small > 10, "only {small} bands under half");
    assert!(checked > 15_000, "{checked} directions");
}

/// At δ = ∞ the band holds every triangle's steepest point: the walk's
/// band is at least the largest [`steepest`]² over the scene (brute force),
/// on rings of low walls with small tiles above them, level and tilted,
/// off the normal's axis (what the cheap per-triangle bounds must not drop).
#[test]
fn the_band_holds_every_triangles_steepest_point() {
    let mut rng = Rng(0x94d049bb133111eb);
    let mut tight = 0;
    for case in 0..60 {
        let mut tris = low_ring(&mut rng, 2 + case % 5);
        for _ in 0..1 + case % 4 {
            let c = vec3(rng.next(-3.0, 3.0), rng.next(-3.0, 3.0), rng.next(0.5, 2.5));
            let tilt = rng.next(-0.3, 0.3);
            let (a, b) = (vec3(0.3, 0.0, tilt), vec3(0.0, 0.3, -tilt));
            // Both windings: the plane bound must hold for either.
            match rng.next(0.0, 1.0) < 0.5 {
                true => tris.push([c, c + a, c + b]),
                false => tris.push([c, c + b, c + a]),
            }
        }
        let scene = Scene::new(&tris);
        let band = scene.band(Vec3::ZERO, Vec3::Z, f32::INFINITY, 1.0);
        let want = tris
            .iter()
            .map(|&t| steepest(t, Vec3::Z).max(0.0))
            .fold(0.0f32, f32::max);
        assert!(
            band >= want * want,
            "case {case}: band {band} below the steepest point's {}",
            want * want
        );
        tight += (band < 0.99 && band <= want * want + 1e-3) as u32;
    }
    assert!(tight > 20, "only {tight} bands at the steepest point");
}

/// The walk stops where the band would take the whole set: band 1.
#[test]
fn a_band_past_stop_is_the_whole_hemisphere() {
    let mut rng = Rng(0x2545f4914f6cdd1d);
    let tris = low_ring(&mut rng, 8);
    let scene = Scene::new(&tris);
    let full = scene.band(Vec3::ZERO, Vec3::Z, f32::INFINITY, 1.0);
    assert!(full > 0.05 && full < 0.9, "band {full}");
    assert_eq!(
        scene.band(Vec3::ZERO, Vec3::Z, f32::INFINITY, full * 0.5),
        1.0
    );
    assert_eq!(
        scene.band(Vec3::ZERO, Vec3::Z, f32::INFINITY, full * 1.5),
        full
    );
    // Nothing above the plane: no band at all.
    let under = [[
        vec3(-1.0, -1.0, -0.5),
        vec3(1.0, -1.0, -0.5),
        vec3(0.0, 1.0, -0.5),
    ]];
    assert_eq!(Scene::new(&under).band(Vec3::ZERO, Vec3::Z, 10.0, 1.0), 0.0);
}

/// The set is halved while the band fits in 1/√2 of the share, never
/// below `least`.
#[test]
fn band_rays_round_the_share_to_a_power_of_two() {
    assert_eq!(band_rays(512, 1.0, 32), 512);
    assert_eq!(band_rays(512, 0.72, 32), 512);
    assert_eq!(band_rays(512, 0.70, 32), 256);
    assert_eq!(band_rays(512, 0.36, 32), 256);
    assert_eq!(band_rays(512, 0.35, 32), 128);
    assert_eq!(band_rays(512, 0.1, 32), 64);
    assert_eq!(band_rays(512, 0.0, 32), 32);
    assert_eq!(band_rays(48, 0.1, 32), 48);
}

/// The band's directions are unit, lie in the band, keep the cosine
/// weight there (the share of (n·d)² below x·b is x), and band 1 gives
/// the plain set's directions bit for bit.
#[test]
fn band_directions_keep_the_cosine_weight() {
    let points = coherent_points(512);
    for (k, band) in [(3u64, 0.05f32), (11, 0.3), (5, 0.72), (9, 1.0)] {
        let frame = texel_frame(vec3(0.3, -0.5, 0.8).normalize(), 7, k);
        let nrm = frame.0 .2;
        let mut dirs = Vec::new();
        directions_in_band(frame, &points, band, &mut dirs);
        for d in &dirs {
            assert!((d.length() - 1.0).abs() < 1e-5, "{d} not unit");
            assert!(
                d.dot(nrm) <= band.sqrt() + 1e-6 && d.dot(nrm) >= 0.0,
                "{d} out of the band"
            );
        }
        for x in [0.25f32, 0.5, 0.75] {
            let share = dirs
                .iter()
                .filter(|d| d.dot(nrm).powi(2) < x * band)
                .count() as f32
                / dirs.len() as f32;
            assert!(
                (share - x).abs() < 0.02,
                "band {band}: share {share} below {x}"
            );
        }
        if band == 1.0 {
            let mut plain = Vec::new();
            directions_at(frame, &points, &mut plain);
            assert_eq!(dirs, plain);
        }
    }
}

/// The band's estimate b · blocked / N over 256 texels' shifts averages to
/// the closed-form union (within 1e-3), at δ = 2.5 and at ∞, with the band
/// from the walk and with a looser one; and it is noisier where it should
/// be: a single texel is not the mean (the shifts do something).
#[test]
fn band_rays_measure_the_exact_union() {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    let mut opened = 0;
    for case in 0..6 {
        let tris = low_ring(&mut rng, 6 + case);
        let scene = Scene::new(&tris);
        let delta = [Some(2.5), None][case % 2];
        let t_max = delta.unwrap_or(f32::INFINITY);
        let want = exact(&tris, delta);
        let band = scene.band(Vec3::ZERO, Vec3::Z, t_max, 1.0);
        opened += (band < 0.7) as u32;
        for band in [band, (band + 1.0) * 0.5] {
            let rays = band_rays(512, band, 32);
            let points = coherent_points(rays);
            let mut dirs = Vec::new();
            let each: Vec<f64> = (0..256)
                .map(|k| {
                    directions_in_band(texel_frame(Vec3::Z, 3, k), &points, band, &mut dirs);
                    let blocked = scene.blocked_count(Vec3::ZERO, &dirs, t_max, false);
                    band as f64 * blocked as f64 / rays as f64
                })
                .collect();
            let mean = each.iter().sum::<f64>() / each.len() as f64;
            assert!(
                (mean - want).abs() < 1e-3,
                "case {case}, band {band}: mean {mean}, exact {want}"
            );
            let spread = each.iter().map(|e| (e - want).abs()).fold(0.0, f64::max);
            assert!(spread > 1e-4, "case {case}: every texel within {spread}");
        }
    }
    assert!(opened >= 3, "only {opened} scenes with a cap");
}

/// A witness never moves the band past rounding: from every slot of the
/// scene as the starting triangle, and along a row of texels carrying it
/// from one to the next, the band is the walk's own (within 1e-6), at a
/// finite δ and at ∞; a tall triangle beyond δ (which would raise it) is
/// refused; and the witness left behind is a slot whose steepest point is
/// the band's edge.
#[test]
fn a_witness_keeps_the_band() {
    let mut rng = Rng(0x6a09e667f3bcc909);
    let (mut refused, mut carried) = (0, 0);
    for case in 0..24 {
        let mut tris = low_ring(&mut rng, 4 + case % 9);
        // A tall wall beyond δ = 2.5 (5–6 away), facing the origin.
        let phi = rng.next(0.0, std::f32::consts::TAU);
        let (d, side) = (
            vec3(phi.cos(), phi.sin(), 0.0),
            vec3(-phi.sin(), phi.cos(), 0.0),
        );
        let c = d * rng.next(5.0, 6.0);
        tris.push(facing([
            c - side + Vec3::Z * 0.5,
            c + side,
            c + Vec3::Z * 4.0,
        ]));
        let scene = Scene::new(&tris);
        let t_max = [2.5, f32::INFINITY][case % 2];
        for stop in [1.0, 0.5] {
            let want = scene.band(Vec3::ZERO, Vec3::Z, t_max, stop);
            for slot in 0..scene.tris.len() {
                let mut witness = Some(slot);
                let got = scene.band_from(Vec3::ZERO, Vec3::Z, t_max, stop, &mut witness);
                assert!(
                    (got - want).abs() <= 1e-6,
                    "case {case}, stop {stop}: witness {slot} gives {got}, the walk {want}"
                );
                let tall = scene.tris[slot].p0.length() > 4.5;
                refused += (tall && t_max.is_finite()) as u32;
                // Where the band is below stop and above 0, the witness
                // left is the slot that set its edge.
                if want > 0.0 && want < stop {
                    let t = &scene.tris[witness.expect("a witness")];
                    let z = steepest([t.p0, t.p0 + t.e1, t.p0 + t.e2], Vec3::Z);
                    let edge = (z + MARGIN).min(1.0);
                    assert!(
                        (edge * edge - want).abs() <= 1e-6,
                        "case {case}: witness {z} is not the band's edge {want}"
                    );
                }
            }
        }
        // A row of texels, each starting from the last one's witness.
        let mut witness = None;
        for k in 0..12 {
            let o = vec3(-0.6 + 0.1 * k as f32, 0.05 * case as f32 - 0.5, 0.0);
            let want = scene.band(o, Vec3::Z, t_max, 1.0);
            let got = scene.band_from(o, Vec3::Z, t_max, 1.0, &mut witness);
            assert!(
                (got - want).abs() <= 1e-6,
                "case {case}, texel {k}: carried witness gives {got}, the walk {want}"
            );
            carried += witness.is_some() as u32;
        }
    }
    assert!(refused > 10, "only {refused} tall witnesses beyond δ tried");
    assert!(carried > 100, "only {carried} texels carried a witness");
}
