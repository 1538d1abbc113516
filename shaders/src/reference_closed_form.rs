//! Closed-form cases T1-T12 and T14-T16 of docs/aov-spec.md section 8
//! (T13, volume geometry, is not part of this function). Conventions: x =
//! origin, n = +z, occluders wound to face x, delta = infinity unless
//! stated. f64 is held to 1e-6 relative of the closed form, or to half a
//! unit of the spec's last printed digit where the spec gives only a
//! number; f32 to 1e-4 absolute (plus that rounding).
//!
//! Why a file of its own: these are the known answers the reference is held
//! to, not the reference; `reference.rs` stays the line-by-line mirror of
//! the WGSL. (T13 is tested with the prism, in `prism.rs`.)

use super::f64 as r;
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

type Tri = [DVec3; 3];
type Quad = [DVec3; 4];

/// Receiver point x, unit normal n and delta (None = infinity).
#[derive(Clone, Copy)]
struct At(DVec3, DVec3, Option<f64>);
const O: At = At(DVec3::ZERO, DVec3::Z, None);

fn v(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z)
}
fn f(a: DVec3) -> Vec3 {
    a.as_vec3()
}
/// Quad split along q0-q2 (`diag = 0`) or q1-q3 (`diag = 1`).
fn split(q: Quad, diag: usize) -> Vec<Tri> {
    match diag {
        0 => vec![[q[0], q[1], q[2]], [q[0], q[2], q[3]]],
        _ => vec![[q[1], q[2], q[3]], [q[1], q[3], q[0]]],
    }
}
/// The quad, re-wound if needed so that `toward` is on its front side.
fn facing(q: Quad, toward: DVec3) -> Quad {
    let front = (q[1] - q[0]).cross(q[2] - q[0]).dot(toward - q[0]) > 0.0;
    [[q[3], q[2], q[1], q[0]], q][front as usize]
}
/// T1 square: half-side `a` at height `h`, facing -z.
fn square(a: f64, h: f64) -> Quad {
    [v(-a, -a, h), v(-a, a, h), v(a, a, h), v(a, -a, h)]
}
/// Wall in the plane X = d, y in [y0, y1], z in [z0, z1], facing -x.
fn wall(d: f64, y0: f64, y1: f64, z0: f64, z1: f64) -> Quad {
    [v(d, y0, z0), v(d, y0, z1), v(d, y1, z1), v(d, y1, z0)]
}
fn params(delta: Option<f64>) -> r::AoParams {
    let mut p = r::AoParams::exact();
    p.inv_max_distance = delta.map_or(0.0, |d| 1.0 / d);
    p
}
fn params32(p: r::AoParams) -> super::AoParams {
    bytemuck::cast(bytemuck::cast::<_, [f64; 4]>(p).map(|e| e as f32))
}
fn sum64(at: At, tris: &[Tri], p: r::AoParams) -> f64 {
    let one = |t: &Tri| r::aov_occlusion(at.0, at.1, t[0], t[1], t[2], p);
    tris.iter().map(one).sum()
}
fn sum32(at: At, tris: &[Tri], p: r::AoParams) -> f64 {
    let (x, n, p) = (f(at.0), f(at.1), params32(p));
    let one = |t: &Tri| super::aov_occlusion(x, n, f(t[0]), f(t[1]), f(t[2]), p);
    tris.iter().map(one).sum::<f32>() as f64
}
fn assert_near(what: &str, got: f64, want: f64, tol: f64) {
    let ok = (got - want).abs() <= tol;
    assert!(ok, "{what}: got {got:.9}, want {want:.9} (tol {tol:e})");
}
/// Sums `tris` in f64 (within `tol` of `want`) and f32 (within 1e-4 + tol).
fn check(name: &str, at: At, tris: &[Tri], want: f64, tol: f64) -> f64 {
    let (got, got32) = (sum64(at, tris, params(at.2)), sum32(at, tris, params(at.2)));
    let case = format!("{name} (first triangle {:?})", tris[0]);
    assert_near(&format!("{case} f64"), got, want, tol);
    assert_near(&format!("{case} f32"), got32, want, 1e-4 + tol);
    got
}
/// [`check`] against a closed-form value, 1e-6 relative.
fn close(name: &str, at: At, tris: &[Tri], want: f64) {
    check(name, at, tris, want, 1e-6 * want.abs());
}
/// Tolerance for a value printed in the spec with `digits` decimals.
fn printed(digits: i32) -> f64 {
    0.5 * 10f64.powi(-digits) + 1e-12
}
/// The spec's printed value must be the closed form, rounded.
fn table(name: &str, closed: f64, shown: f64, digits: i32) {
    let what = format!("{name} spec table");
    assert_near(&what, closed, shown, printed(digits));
}
/// T1 corner formula F_c(a, b, c).
fn fc(a: f64, b: f64, c: f64) -> f64 {
    let (a, b) = (a / c, b / c);
    let (ra, rb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
    (a / ra * (b / ra).atan() + b / rb * (a / rb).atan()) / (2.0 * PI)
}
/// T4 perpendicular wall (X = d, y in [0, w], z in [0, h]).
fn perp(w: f64, h: f64, d: f64) -> f64 {
    let l = d.hypot(h);
    ((w / d).atan() - d / l * (w / l).atan()) / (2.0 * PI)
}

#[test]
fn t1_parallel_square() {
    let rows = [(0.5, 0.239456), (1.0, 0.554126), (2.0, 0.831029)];
    for (a, shown) in rows.into_iter().chain([(5.0, 0.968340), (100.0, 0.999918)]) {
        let want = 4.0 * fc(a, a, 1.0);
        table("T1", want, shown, 6);
        for diag in 0..2 {
            close("T1", O, &split(square(a, 1.0), diag), want);
            // delta = infinity is scale-invariant: only a/h matters.
            let scaled = split(square(3.0 * a, 3.0), diag);
            close("T1 scaled", O, &scaled, want);
        }
    }
}

#[test]
fn t2_regular_ngon_fans() {
    let rows = [(3, 1.0, 1.0, 0.281456), (3, 2.0, 0.5, 0.852059)];
    for (nn, big_r, h, shown) in rows.into_iter().chain([(6, 1.0, 0.3, 0.901270)]) {
        let ang = PI / nn as f64;
        let (ap, side) = (big_r * ang.cos(), big_r * ang.sin());
        let l = ap.hypot(h);
        let want = nn as f64 / PI * (ap / l) * (side / l).atan();
        table("T2", want, shown, 6);
        let p = |k: usize| {
            let t = 2.0 * PI * (k % nn) as f64 / nn as f64;
            v(big_r * t.cos(), big_r * t.sin(), h)
        };
        let vertex_fan: Vec<Tri> = (1..nn - 1).map(|k| [p(0), p(k + 1), p(k)]).collect();
        let centre = v(0.0, 0.0, h);
        let centre_fan: Vec<Tri> = (0..nn).map(|k| [centre, p(k + 1), p(k)]).collect();
        close("T2 vertex fan", O, &vertex_fan, want);
        close("T2 centre fan", O, &centre_fan, want);
    }
}

#[test]
fn t3_triangles_over_a_corner() {
    let half = fc(1.0, 1.0, 1.0) / 2.0;
    table("T3", half, 0.069266, 6);
    let (c00, c01, c10, c11) = (v(0., 0., 1.), v(0., 1., 1.), v(1., 0., 1.), v(1., 1., 1.));
    close("T3 symmetric half", O, &[[c00, c01, c11]], half);
    let near = check("T3 near half", O, &[[c00, c01, c10]], 0.096225, printed(6));
    let far = sum64(O, &[[c01, c11, c10]], params(None));
    assert_near("T3 near + far = F_c", near + far, 2.0 * half, 1e-6 * half);
}

#[test]
fn t4_perpendicular_wall() {
    let rows = [((1.0, 1.0, 1.0), 0.055734), ((2.0, 1.0, 0.5), 0.135488)];
    let more = [((1.0, 3.0, 0.25), 0.206772), ((10.0, 1.0, 1.0), 0.073171)];
    for ((w, h, d), shown) in rows.into_iter().chain(more) {
        let want = perp(w, h, d);
        table("T4", want, shown, 6);
        for diag in 0..2 {
            close("T4", O, &split(wall(d, 0.0, w, 0.0, h), diag), want);
        }
    }
}

#[test]
fn t5_long_wall() {
    // The finite wall y in [-L, L] gives 2 perp(L, H, d), which differs from
    // the infinite wall by (1/pi)[k atan(D/L) - atan(d/L)], D = hypot(d, H),
    // k = d/D: = -d H^2 / (3 pi L^3) + O(L^-5), about 1e-16 for L = 1e5.
    // Only rounding is left, well inside 1e-6 relative.
    let rows = [((1.0, 1.0), 0.146447), ((1.0, 0.5), 0.276393)];
    let more = [((2.0, 1.0), 0.276393), ((1.0, 0.1), 0.450248)];
    for ((h, d), shown) in rows.into_iter().chain(more) {
        let want = 0.5 * (1.0 - d / f64::hypot(d, h));
        table("T5", want, shown, 6);
        for diag in 0..2 {
            close("T5", O, &split(wall(d, -1e5, 1e5, 0.0, h), diag), want);
        }
    }
}

#[test]
fn t6_infinite_plane_any_angle() {
    // Huge quads stand in for the infinite plane. The missing far part is
    // worth O(h / L) (spec [V]: < 1e-5 at L = 1e5): f64 uses L = 1e9 (error
    // about 1e-9, inside 1e-6 relative), f32 uses L = 1e5.
    let plane = |alpha: f64, big_l: f64| {
        let (c, ex) = (v(0.0, 1.0, 0.0), big_l * DVec3::X);
        let u = big_l * v(0.0, -alpha.cos(), alpha.sin());
        let q = [c - ex, c + ex, c + ex + u, c - ex + u];
        split(facing(q, DVec3::ZERO), 0)
    };
    let rows = [(30.0, 0.933013), (60.0, 0.75), (90.0, 0.5), (120.0, 0.25)];
    for (deg, shown) in rows.into_iter().chain([(150.0, 0.066987)]) {
        let alpha = f64::to_radians(deg);
        let want = (1.0 + alpha.cos()) / 2.0;
        table("T6", want, shown, 6);
        let got = sum64(O, &plane(alpha, 1e9), params(None));
        assert_near(&format!("T6 {deg} f64"), got, want, 1e-6 * want);
        let got32 = sum32(O, &plane(alpha, 1e5), params(None));
        assert_near(&format!("T6 {deg} f32"), got32, want, 1e-4);
    }
    // 0 degrees only exists as a limit: a parallel plane at height 1 (T1).
    check("T6 0 deg", O, &split(square(1e6, 1.0), 0), 1.0, 1e-6);
    // 180 degrees: the occluder is the tangent plane itself (x in P's plane).
    check("T6 180 deg", O, &split(square(1e5, 0.0), 0), 0.0, 0.0);
}

#[test]
fn t7_closed_box_sums_to_one() {
    let (lo, hi) = (v(-1.0, -1.5, -0.5), v(2.0, 1.0, 1.0));
    let inside = (lo + hi) / 2.0;
    let pick = |i: usize, k: usize| [lo[k], hi[k]][(i >> k) & 1];
    let corner = |i: usize| v(pick(i, 0), pick(i, 1), pick(i, 2));
    let faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4]];
    let faces = faces
        .into_iter()
        .chain([[2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]);
    let quads = faces.map(|q| facing(q.map(corner), inside));
    let tris: Vec<Tri> = quads.flat_map(|q| split(q, 0)).collect();
    assert_eq!(tris.len(), 12);
    let receivers = [(DVec3::ZERO, DVec3::Z), (inside, DVec3::Z)];
    let tilted = [(v(0.3, -0.7, 0.2), v(1.0, 2.0, 3.0))];
    let near_walls = [
        (v(-0.9, 0.5, 0.9), v(-1., 0.2, -0.5)),
        (v(1.9, 0.9, 0.95), v(1., 1., 1.)),
    ];
    for (x, n) in receivers.into_iter().chain(tilted).chain(near_walls) {
        check("T7", At(x, n.normalize(), None), &tris, 1.0, 1e-9);
    }
}

#[test]
fn t8_zeros_and_sign() {
    let below = [v(0.0, 0.0, -1.0), v(1.0, 0.0, -1.0), v(0.0, 1.0, -2.0)];
    check("T8 below", O, &[below], 0.0, 0.0);
    let ff = |t: &Tri| r::aov_form_factor(O.0, O.1, t[0], t[1], t[2], 0.0);
    assert_eq!(ff(&below), 0.0);
    let (a, b, c) = (v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0), v(-1.0, -1.0, 0.0));
    check("T8 in plane", O, &[[a, b, c], [a, c, b]], 0.0, 0.0);
    let want = -4.0 * fc(1.0, 1.0, 1.0);
    let mut q = square(1.0, 1.0);
    q.reverse();
    let (x, n) = (f(O.0), f(O.1));
    let ff32 = |t: &Tri| super::aov_form_factor(x, n, f(t[0]), f(t[1]), f(t[2]), 0.0);
    for diag in 0..2 {
        let tris = split(q, diag);
        check("T8 reversed square, one-sided", O, &tris, 0.0, 0.0);
        let got: f64 = tris.iter().map(ff).sum();
        assert_near("T8 reversed, no front test", got, want, 1e-6 * want.abs());
        let got32 = tris.iter().map(ff32).sum::<f32>() as f64;
        assert_near("T8 reversed, no front test, f32", got32, want, 1e-4);
    }
}

#[test]
fn t9_clipping_invariance() {
    for ((h, d), shown) in [((1.0, 1.0), 0.140287), ((2.0, 0.5), 0.367601)] {
        let want = perp(3.0, h, d) + perp(2.0, h, d);
        table("T9", want, shown, 6);
        for diag in 0..2 {
            let (from_0, from_minus_1) = (wall(d, -3.0, 2.0, 0.0, h), wall(d, -3.0, 2.0, -1.0, h));
            close("T9 z from 0", O, &split(from_0, diag), want);
            close("T9 z from -1", O, &split(from_minus_1, diag), want);
        }
    }
}

#[test]
fn t10_three_clip_cases() {
    let two_above = [v(1.0, -1.0, 1.0), v(1.0, 1.0, 1.0), v(1.0, 0.0, -1.0)];
    check("T10 two above", O, &[two_above], 0.098031, printed(6));
    let one_above = [v(1.0, -1.0, -1.0), v(1.0, 0.0, 1.0), v(1.0, 1.0, -1.0)];
    check("T10 one above", O, &[one_above], 0.032438, printed(6));
    let all_above = [v(0.5, -1.0, 0.2), v(0.2, 0.3, 1.5), v(1.5, 1.0, 0.4)];
    check("T10 all above", O, &[all_above], 0.220831, printed(6));
}

#[test]
fn t11_tilted_receiver_normal() {
    let rows = [(0.0, 0.554126, 6), (30.0, 0.47989, 5), (60.0, 0.28937, 5)];
    for (deg, shown, digits) in rows.into_iter().chain([(89.0, 0.11635, 5)]) {
        let t = f64::to_radians(deg);
        let at = At(O.0, v(t.sin(), 0.0, t.cos()), None);
        for diag in 0..2 {
            let tris = split(square(1.0, 1.0), diag);
            check("T11", at, &tris, shown, printed(digits));
        }
    }
}

#[test]
fn t12_falloff() {
    let rows = [((0.25, 1.0), 0.713568), ((0.5, 1.0), 0.415514)];
    for ((h, delta), shown) in rows.into_iter().chain([((0.5, 2.0), 0.623271)]) {
        let want = 4.0 * fc(1.0, 1.0, h) * (1.0 - h / delta);
        table("T12", want, shown, 6);
        let at = At(O.0, O.1, Some(delta));
        for diag in 0..2 {
            close("T12", at, &split(square(1.0, h), diag), want);
        }
    }
}

#[test]
fn falloff_shape() {
    let (p0, p1, p2) = (v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)); // faces +z
    let g = |x: DVec3| r::aov_falloff(x, p0, p1, p2, 2.0); // delta = 0.5
    let infinite = r::aov_falloff(v(5.0, 5.0, 5.0), p0, p1, p2, 0.0);
    assert_eq!(infinite, 1.0, "delta = inf");
    assert_near("above P: 1 - h / delta", g(v(0.2, 0.2, 0.1)), 0.8, 1e-12);
    assert_near("beside edge 0", g(v(0.5, -0.1, 0.0)), 0.8, 1e-12);
    let corner = g(v(-0.1, -0.2, 0.25));
    assert_near("mitered corner", corner, 0.8 * 0.6 * 0.5, 1e-12);
    assert_eq!(g(v(0.5, -0.5, 0.0)), 0.0, "on a side face");
    assert_eq!(g(v(0.2, 0.2, 0.5)), 0.0, "on the top face");
    assert_eq!(r::aov_falloff(p2, p0, p1, 2.0 * p1, 2.0), 0.0, "degenerate");
}

#[test]
fn t14_overocclusion_sum() {
    let want = 4.0 * fc(1.0, 1.0, 1.0) + 4.0 * fc(1.0, 1.0, 2.0);
    table("T14", want, 0.793583, 6);
    let tris = [split(square(1.0, 1.0), 0), split(square(1.0, 2.0), 1)].concat();
    close("T14", O, &tris, want);
}

#[test]
fn t15_tessellation_dependence() {
    // Wall X = 0.5, y in [-5, 5], z in [0, 2], receiver (0, 3, 0), n = +z.
    let q = wall(0.5, -5.0, 5.0, 0.0, 2.0);
    let want = perp(8.0, 2.0, 0.5) + perp(2.0, 2.0, 0.5);
    table("T15", want, 0.3704, 4);
    let x = v(0.0, 3.0, 0.0);
    // Diagonal (0.5,-5,0)-(0.5,5,2) gives 0.1705, (0.5,-5,2)-(0.5,5,0) 0.1348.
    for (diag, shown) in [(0, 0.1705), (1, 0.1348)] {
        let at = At(x, O.1, Some(1.0));
        check("T15 delta = 1", at, &split(q, diag), shown, printed(4));
        close("T15 delta = inf", At(x, O.1, None), &split(q, diag), want);
    }
}

#[test]
fn t16_small_angle_atan2() {
    // Wedge from a horizon edge subtending theta up to the zenith: only the
    // horizon edge contributes (meridians have n . u = 0): AO = theta / 2pi.
    let theta = 1e-4_f64;
    let (a, top) = (v(1.0, 0.0, 0.0), v(0.0, 0.0, 1e3));
    let b = v(theta.cos(), theta.sin(), 0.0);
    let want = theta / (2.0 * PI);
    let got = r::aov_occlusion(O.0, O.1, a, top, b, r::AoParams::exact());
    assert_near("T16 f64", got, want, 1e-6 * want);
    let p32 = super::AoParams::exact();
    let got32 = super::aov_occlusion(f(O.0), f(O.1), f(a), f(top), f(b), p32) as f64;
    assert_near("T16 f32", got32, want, 1e-4 * want);
    // What acos would give in f32: the edge is lost entirely.
    let cos32 = f(a).dot(f(b)) / (f(a).length() * f(b).length());
    assert_eq!(cos32.acos(), 0.0);
}

#[test]
fn degenerate_triangles_give_zero() {
    let (p, x, n) = (super::AoParams::exact(), Vec3::ZERO, Vec3::Z);
    let (a, b) = (Vec3::new(0.0, 0.0, 1.0), Vec3::new(1.0, 0.0, 1.0));
    let occ = |p2: Vec3| super::aov_occlusion(x, n, a, b, p2, p);
    assert_eq!(occ(2.0 * b - a), 0.0, "collinear");
    assert_eq!(occ(b), 0.0, "repeated vertex");
    assert_eq!(occ(Vec3::NAN), 0.0, "NaN vertex");
}

#[test]
fn for_scene_offset_handles_contact_and_own_faces() {
    // A 2-unit cube resting on a 10 x 10 floor at z = 0.
    let size = v(10.0, 10.0, 2.0).length();
    let p = r::AoParams::for_scene(size, None);
    assert!(p.offset > p.eps_clip && p.eps_clip > p.eps_front && p.inv_max_distance == 0.0);
    let at = At(v(0.2, -0.3, 0.0), O.1, None);
    let cube_bottom = split(square(1.0, 0.0), 0);
    // Coplanar contact: s = offset > eps_clip, the floor under the cube is fully occluded.
    assert!(sum64(at, &cube_bottom, p) > 0.999, "contact face");
    let without = sum64(at, &cube_bottom, r::AoParams::exact());
    assert_eq!(without, 0.0, "no offset: h = 0 is rejected");
    // The receiver's own (coplanar) floor triangles drop to s = -offset and are clipped.
    let floor = split(facing(square(5.0, 0.0), O.1), 0);
    assert_eq!(sum64(at, &floor, p), 0.0, "own faces");
    let p32 = super::AoParams::for_scene(size as f32, Some(4.0));
    let bytes = bytemuck::bytes_of(&p32).len();
    assert_eq!((p32.inv_max_distance, bytes), (0.25, 16));
}
