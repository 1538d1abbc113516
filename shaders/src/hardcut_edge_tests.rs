//! Tests of the hard-cut term at its numerical edges: long thin triangles
//! in f32, triangles the δ-ball misses (exactly 0), and faces just behind
//! the receiver (the contact rule). Split from `hardcut_tests.rs` (the
//! closed forms and the quadrature), whose helpers they share, to keep
//! each file under 600 lines.

use super::f64 as hc;
use super::tests::*;
use crate::reference::f64 as r;
use glam::DVec3;

/// Long, thin triangles (a wall 4000 long and 10 high, δ = 1) in f32: the
/// edge-sphere intersection used to cancel to noise there (0.043 for a true
/// 0.016); the f32 term now stays within 5e-5 of the f64 one (1.9e-5 measured).
#[test]
fn long_edges_keep_f32_precision() {
    let (l, h) = (2000.0, 10.0);
    let c = [v(0.0, -l, 0.0), v(0.0, l, 0.0), v(0.0, l, h), v(0.0, -l, h)];
    let wall = [[c[0], c[1], c[2]], [c[0], c[2], c[3]]];
    let mut worst = 0.0f64;
    for k in 0..40 {
        let d = 0.05 + 0.025 * k as f64;
        let x = v(d, 0.37 * (k as f64 - 20.0) / 20.0, 0.0);
        let n = v(0.0, 0.0, 1.0);
        let (mut a32, mut a64) = (0.0, 0.0);
        for t in wall {
            let t = facing(t, x);
            a32 += hard32(x, n, t, Some(1.0));
            a64 += hard64(x, n, t, Some(1.0));
        }
        worst = worst.max((a32 - a64).abs());
    }
    eprintln!("long edges: worst f32 - f64 {worst:e}");
    assert!(worst < 5e-5, "long edges: f32 off by {worst}");
}

/// A triangle that the δ-ball misses (every point of it farther than δ from
/// x, though its plane is nearer than δ) gives exactly 0 in f32 and f64: the
/// arcs around it used to cancel only to rounding (3.6e-9 on sample-room's
/// teapot, more on a GPU), which tile culling then dropped. The distance is
/// measured in f64 to the offset triangle, with a margin of 1e-4 δ.
#[test]
fn triangles_the_ball_misses_give_exactly_zero() {
    let mut rng = Rng(0x5E_ED0F_BA11);
    let (mut missed, mut inside) = (0, 0);
    for _ in 0..20000 {
        let x = rng.vec(1.0);
        let n = rng.unit();
        let delta = rng.range(0.1, 3.0);
        let c = x + rng.vec(2.0 * delta);
        let s = rng.range(0.05, 4.0) * delta;
        let t = facing([c + rng.vec(s), c + rng.vec(s), c + rng.vec(s)], x);
        let e = (t[1] - t[0]).cross(t[2] - t[0]);
        if e.length() < 1e-6 {
            continue;
        }
        let p = r::AoParams::for_scene(4.0, Some(delta));
        let q = t.map(|v| v - p.offset * e.normalize());
        let dist = closest_distance(x, q);
        let got64 = hc::aov_hardcut_occlusion(x, n, t[0], t[1], t[2], p);
        let got32 =
            super::aov_hardcut_occlusion(f(x), f(n), f(t[0]), f(t[1]), f(t[2]), params32(p));
        if dist > delta * (1.0 + 1e-4) {
            missed += 1;
            assert_eq!(
                (got64, got32),
                (0.0, 0.0),
                "x {x} t {t:?} δ {delta}: distance {dist}"
            );
        } else if got64 > 0.0 {
            inside += 1;
        }
    }
    assert!(
        missed > 2000 && inside > 2000,
        "missed {missed}, inside {inside}"
    );
}

/// Distance from `x` to the triangle `t` (f64, by its closest point).
fn closest_distance(x: DVec3, t: [DVec3; 3]) -> f64 {
    let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
    let foot = x - n * n.dot(x - t[0]);
    let inside = (0..3).all(|i| (t[(i + 1) % 3] - t[i]).cross(foot - t[i]).dot(n) >= 0.0);
    if inside {
        return (x - foot).length();
    }
    (0..3)
        .map(|i| {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            let d = b - a;
            let s = ((x - a).dot(d) / d.dot(d)).clamp(0.0, 1.0);
            (x - (a + s * d)).length()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The contact rule: a face behind the receiver's point is lifted in front
/// of it by the offset. Within a quarter offset (a face the receiver rests
/// on, or barely behind) it stays lifted, as the ray tracer's contact probe
/// says; farther behind, its back side counts where it stands. A large face
/// under the receiver's tangent plane, facing away, then occludes nothing
/// (the seed's `aov_occlusion` still counts it lifted: 1), and a wall the
/// receiver stands just behind covers its side of the hemisphere (0.5, as
/// when lifted), so the map does not jump across the band.
#[test]
fn faces_behind_the_receiver_touch_it_within_a_quarter_offset() {
    let offset = 1e-3;
    let p = r::AoParams {
        inv_max_distance: 0.5,
        eps_front: 1e-6,
        eps_clip: 1e-5,
        offset,
    };
    let (x, n) = (DVec3::ZERO, DVec3::Z);
    // Two triangles of the rectangle with corners c(s, t), front side
    // (c10 - c00) x (c01 - c00).
    let quad = |c: &dyn Fn(f64, f64) -> DVec3| {
        let [a, b, cc, d] = [c(0.0, 0.0), c(1.0, 0.0), c(1.0, 1.0), c(0.0, 1.0)];
        [[a, b, cc], [a, cc, d]]
    };
    // Half-side 10 in the plane z = -depth, facing -z.
    let floor = |depth: f64| quad(&|s, t| DVec3::new(20.0 * t - 10.0, 20.0 * s - 10.0, -depth));
    // A wall in the plane y = -depth, facing -y (x behind it), from z = -1 to 2.
    let wall = |depth: f64| quad(&|s, t| DVec3::new(20.0 * s - 10.0, -depth, 3.0 * t - 1.0));
    let hard = |t: &[DVec3; 3]| hc::aov_hardcut_occlusion(x, n, t[0], t[1], t[2], p);
    let seed = |t: &[DVec3; 3]| {
        let inf = r::AoParams {
            inv_max_distance: 0.0,
            ..p
        };
        r::aov_occlusion(x, n, t[0], t[1], t[2], inf)
    };
    let sum = |q: [[DVec3; 3]; 2], f: &dyn Fn(&[DVec3; 3]) -> f64| -> f64 { q.iter().map(f).sum() };
    for depth in [0.0, 0.1 * offset, 0.2 * offset] {
        let got = sum(floor(depth), &hard);
        assert!(got > 0.99, "floor at depth {depth}: {got}");
    }
    for depth in [0.3 * offset, 0.5 * offset, 0.9 * offset] {
        assert_eq!(sum(floor(depth), &hard), 0.0, "floor at depth {depth}");
        let lifted = sum(floor(depth), &seed);
        assert!(lifted > 0.99, "the seed's rule lifts it: {lifted}");
    }
    // The wall: within 0.5 ± 0.01 at every depth of the band and either side.
    for depth in [0.1, 0.2, 0.3, 0.5, 0.9].map(|d| d * offset) {
        let got = sum(wall(depth), &hard);
        assert!((got - 0.5).abs() < 0.01, "wall at depth {depth}: {got}");
    }
}
