//! Tests of the hard-cut term against an independent 2D quadrature over the
//! occluder's area, against closed forms, and against `aov_occlusion` at
//! delta = infinity.
//!
//! Why a file of its own: `hardcut.rs` stays the line-by-line mirror of the
//! WGSL; the quadrature here shares no code with it.
//!
//! The quadrature integrates the point-to-area kernel
//! `cos(theta_x) cos(theta_p) / (pi |p - x|^2)` over
//! `{p in P : |p - x| < delta, (p - x).n >= 0}` in polar coordinates
//! `(r, phi)` about the foot c of x on P's plane. With `r = h tan(psi)` the
//! radial integrand becomes `(n.u sin^2 psi - n.n_P sin psi cos psi) / pi`,
//! smooth in psi; every constraint (three edges, the tangent plane, r <= rho)
//! is linear in r along a ray, so the radial limits are exact, and the
//! angular panels break at every direction where the active constraint can
//! change (vertices, line-line and line-circle intersections, directions
//! parallel to a line). Gauss-Legendre on each panel then converges to about
//! 1e-12.

use super::f64 as hc;
use crate::reference::f64 as r;
use glam::{DVec3, Vec3};
use std::f64::consts::PI;

/// xorshift64*: deterministic and dependency-free.
pub(super) struct Rng(pub(super) u64);
impl Rng {
    pub(super) fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub(super) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    pub(super) fn vec(&mut self, s: f64) -> DVec3 {
        DVec3::new(self.range(-s, s), self.range(-s, s), self.range(-s, s))
    }
    pub(super) fn unit(&mut self) -> DVec3 {
        loop {
            let v = self.vec(1.0);
            if v.length_squared() > 0.01 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }
}

pub(super) fn v(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z)
}
/// Exact parameters (no offset, `eps_clip = 0`) with delta (None = infinity).
pub(super) fn params(delta: Option<f64>) -> r::AoParams {
    let mut p = r::AoParams::exact();
    p.inv_max_distance = delta.map_or(0.0, |d| 1.0 / d);
    p
}
pub(super) fn params32(p: r::AoParams) -> crate::AoParams {
    bytemuck::cast(bytemuck::cast::<_, [f64; 4]>(p).map(|e| e as f32))
}
pub(super) fn f(a: DVec3) -> Vec3 {
    a.as_vec3()
}
pub(super) fn hard64(x: DVec3, n: DVec3, t: [DVec3; 3], delta: Option<f64>) -> f64 {
    hc::aov_hardcut_occlusion(x, n, t[0], t[1], t[2], params(delta))
}
pub(super) fn hard32(x: DVec3, n: DVec3, t: [DVec3; 3], delta: Option<f64>) -> f64 {
    let p = params32(params(delta));
    super::aov_hardcut_occlusion(f(x), f(n), f(t[0]), f(t[1]), f(t[2]), p) as f64
}

/// Gauss-Legendre nodes and weights on [-1, 1] (Newton on P_n).
pub(super) fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            loop {
                let (mut p0, mut p1) = (1.0, 0.0);
                for k in 0..n {
                    let p2 = p1;
                    p1 = p0;
                    p0 = ((2 * k + 1) as f64 * z * p1 - k as f64 * p2) / (k + 1) as f64;
                }
                let dp = n as f64 * (z * p0 - p1) / (z * z - 1.0);
                let dz = p0 / dp;
                z -= dz;
                if dz.abs() < 1e-15 {
                    return (z, 2.0 / ((1.0 - z * z) * dp * dp));
                }
            }
        })
        .collect()
}

/// The independent quadrature of the hard-cut term (front side only, exact
/// tangent plane, no offset). `delta = None` is infinity.
pub(super) fn quadrature(x: DVec3, n: DVec3, t: [DVec3; 3], delta: Option<f64>) -> f64 {
    let e = (t[1] - t[0]).cross(t[2] - t[0]);
    let n_p = e.normalize();
    let h = (x - t[0]).dot(n_p);
    let rho = match delta {
        Some(d) if d <= h => return 0.0,
        Some(d) => (d * d - h * h).sqrt(),
        None => f64::INFINITY,
    };
    if h <= 0.0 {
        return 0.0;
    }
    let c = x - h * n_p;
    let e1 = (t[1] - t[0]).normalize();
    let e2 = n_p.cross(e1);
    // Lines in P's plane as (point, in-plane direction, kept-side normal).
    let mut lines: Vec<(DVec3, DVec3, DVec3)> = (0..3)
        .map(|i| {
            let d = t[(i + 1) % 3] - t[i];
            (t[i], d, n_p.cross(d))
        })
        .collect();
    // The tangent plane meets P's plane in a line (unless parallel).
    let along = n.cross(n_p);
    if along.length() > 1e-12 {
        // A point of P's plane with (p - x).n = 0: c + s w, w in-plane.
        let w = n - n.dot(n_p) * n_p;
        let s = (x - c).dot(n) / w.dot(n);
        lines.push((c + s * w, along, w));
    }
    // Breakpoint directions.
    let mut phis = vec![-PI, PI];
    let mut add = |p: DVec3| {
        let r = p - c;
        if r.length() > 1e-14 {
            phis.push(r.dot(e2).atan2(r.dot(e1)));
        }
    };
    for &p in &t {
        add(p);
    }
    for (i, &(pi_, di, _)) in lines.iter().enumerate() {
        add(c + di);
        add(c - di);
        for &(pj, dj, _) in &lines[i + 1..] {
            // pi + a di = pj + b dj, solved in the plane.
            let den = di.cross(dj).dot(n_p);
            if den.abs() > 1e-14 {
                let a = (pj - pi_).cross(dj).dot(n_p) / den;
                add(pi_ + a * di);
            }
        }
        if rho.is_finite() {
            // |pi + a di - c| = rho.
            let (qa, qb, qc) = (
                di.dot(di),
                (pi_ - c).dot(di),
                (pi_ - c).length_squared() - rho * rho,
            );
            let disc = qb * qb - qa * qc;
            if disc >= 0.0 {
                add(pi_ + (-qb + disc.sqrt()) / qa * di);
                add(pi_ + (-qb - disc.sqrt()) / qa * di);
            }
        }
    }
    phis.sort_by(f64::total_cmp);
    let gl = gauss_legendre(16);
    // F(phi): the radial integral along direction phi.
    let radial = |phi: f64| {
        let u = phi.cos() * e1 + phi.sin() * e2;
        let (mut lo, mut hi) = (0.0f64, rho);
        for &(p, _, m) in &lines {
            // (c + r u - p).m >= 0: al + be r >= 0.
            let (al, be) = ((c - p).dot(m), u.dot(m));
            if be > 0.0 {
                lo = lo.max(-al / be);
            } else if be < 0.0 {
                hi = hi.min(-al / be);
            } else if al < 0.0 {
                hi = -1.0;
            }
        }
        if !(hi > lo) {
            return 0.0;
        }
        let (s0, s1) = ((lo / h).atan(), (hi / h).atan());
        let (nu, nn) = (n.dot(u), n.dot(n_p));
        let mut inner = 0.0;
        for &(zr, wr) in &gl {
            let psi = 0.5 * (s0 + s1) + 0.5 * (s1 - s0) * zr;
            let (s, co) = psi.sin_cos();
            inner += wr * (nu * s * s - nn * s * co);
        }
        inner * 0.5 * (s1 - s0) / PI
    };
    let panel = |a: f64, b: f64| -> f64 {
        gl.iter()
            .map(|&(z, w)| w * radial(0.5 * (a + b) + 0.5 * (b - a) * z))
            .sum::<f64>()
            * 0.5
            * (b - a)
    };
    // Adaptive bisection of each panel (the limits vary fast near
    // directions grazing an edge when h is small).
    fn adapt(panel: &dyn Fn(f64, f64) -> f64, a: f64, b: f64, whole: f64, depth: u32) -> f64 {
        let m = 0.5 * (a + b);
        let (l, r) = (panel(a, m), panel(m, b));
        if depth == 0 || (l + r - whole).abs() < 1e-13 {
            return l + r;
        }
        adapt(panel, a, m, l, depth - 1) + adapt(panel, m, b, r, depth - 1)
    }
    phis.windows(2)
        .filter(|w| w[1] - w[0] > 1e-15)
        .map(|w| adapt(&panel, w[0], w[1], panel(w[0], w[1]), 30))
        .sum()
}

/// A triangle wound so that `toward` is on its front side.
pub(super) fn facing(t: [DVec3; 3], toward: DVec3) -> [DVec3; 3] {
    let front = (t[1] - t[0]).cross(t[2] - t[0]).dot(toward - t[0]) > 0.0;
    if front {
        t
    } else {
        [t[0], t[2], t[1]]
    }
}

#[test]
fn quadrature_matches_lambert_at_infinity() {
    // Holds the quadrature itself to the (closed-form-tested) form factor.
    let mut rng = Rng(0x1234_5678_9ABC_DEF1);
    let mut worst: f64 = 0.0;
    for _ in 0..300 {
        let x = rng.vec(1.0);
        let n = rng.unit();
        let c = x + rng.vec(1.5);
        let t = facing([c + rng.vec(1.0), c + rng.vec(1.0), c + rng.vec(1.0)], x);
        let want = r::aov_form_factor(x, n, t[0], t[1], t[2], 0.0).clamp(0.0, 1.0);
        worst = worst.max((quadrature(x, n, t, None) - want).abs());
    }
    eprintln!("quadrature vs Lambert at delta = infinity: worst {worst:e}");
    assert!(worst < 1e-9, "quadrature off by {worst}");
}

/// Which configurations a random case covers (for the coverage asserts).
#[derive(Default, Debug)]
struct Coverage {
    partly: usize,
    wholly_inside: usize,
    disk_inside_triangle: usize,
    clip_crosses_disk: usize,
}

fn classify(x: DVec3, n: DVec3, t: [DVec3; 3], delta: f64, cov: &mut Coverage) {
    let n_p = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
    let h = (x - t[0]).dot(n_p);
    if h >= delta {
        return;
    }
    let (c, rho) = (x - h * n_p, (delta * delta - h * h).sqrt());
    let inside = t.iter().filter(|p| (**p - x).length() < delta).count();
    match inside {
        3 => cov.wholly_inside += 1,
        0 => {}
        _ => cov.partly += 1,
    }
    let edge_dist = |i: usize| {
        let d = t[(i + 1) % 3] - t[i];
        (c - t[i]).dot(n_p.cross(d).normalize())
    };
    if (0..3).all(|i| edge_dist(i) > rho) {
        cov.disk_inside_triangle += 1;
    }
    // The tangent line passes within the disk and some vertex is below it.
    let w = n - n.dot(n_p) * n_p;
    let below = t.iter().any(|p| (*p - x).dot(n) < 0.0);
    let above = t.iter().any(|p| (*p - x).dot(n) > 0.0);
    if w.length() > 1e-9 && below && above && ((c - x).dot(n)).abs() / w.length() < rho {
        cov.clip_crosses_disk += 1;
    }
}

#[test]
fn random_cases_match_quadrature() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut worst64, mut worst32, mut cov, mut nontrivial) =
        (0.0f64, 0.0f64, Coverage::default(), 0);
    for k in 0..2000 {
        let x = rng.vec(1.0);
        let n = rng.unit();
        let c = x + rng.vec(if k % 3 == 0 { 0.5 } else { 1.5 });
        let s = [0.2, 1.0, 3.0, 10.0][k % 4];
        let t = facing([c + rng.vec(s), c + rng.vec(s), c + rng.vec(s)], x);
        let delta = rng.range(0.1, 3.0);
        if (t[1] - t[0]).cross(t[2] - t[0]).length() < 1e-6 {
            continue;
        }
        classify(x, n, t, delta, &mut cov);
        let want = quadrature(x, n, t, Some(delta)).clamp(0.0, 1.0);
        let got = hard64(x, n, t, Some(delta));
        let got32 = hard32(x, n, t, Some(delta));
        nontrivial += (want > 1e-3) as usize;
        let (e64, e32) = ((got - want).abs(), (got32 - want).abs());
        assert!(
            e64 < 1e-8,
            "case {k}: f64 {got} vs quadrature {want} (x {x} n {n} t {t:?} delta {delta})"
        );
        assert!(
            e32 < 1e-4,
            "case {k}: f32 {got32} vs quadrature {want} (x {x} n {n} t {t:?} delta {delta})"
        );
        worst64 = worst64.max(e64);
        worst32 = worst32.max(e32);
    }
    eprintln!("2000 random cases, {nontrivial} non-trivial, {cov:?}: worst f64 {worst64:e}, f32 {worst32:e}");
    assert!(nontrivial > 500, "{nontrivial} non-trivial cases");
    assert!(cov.partly > 200 && cov.wholly_inside > 100, "{cov:?}");
    assert!(
        cov.disk_inside_triangle > 20 && cov.clip_crosses_disk > 200,
        "{cov:?}"
    );
}

#[test]
fn targeted_configurations_match_quadrature() {
    // x at the origin, n = +z unless stated; triangles facing x.
    let big = |h: f64| {
        facing(
            [v(-10.0, -10.0, h), v(10.0, -10.0, h), v(0.0, 12.0, h)],
            DVec3::ZERO,
        )
    };
    let tilted = |a: f64| DVec3::new(a.sin(), 0.0, a.cos());
    let cases: Vec<(&str, DVec3, [DVec3; 3], f64)> = vec![
        // The disk wholly inside the triangle, straight up and tilted.
        ("disk inside", DVec3::Z, big(0.5), 1.0),
        ("disk inside, n tilted 40 deg", tilted(0.7), big(0.5), 1.0),
        // The tangent plane cuts the disk (n tilted past the disk's rim).
        ("clip crosses disk", tilted(1.3), big(0.5), 1.0),
        (
            "clip crosses disk, near horizon",
            tilted(1.55),
            big(0.2),
            2.0,
        ),
        // A vertex of the triangle inside the disk, the rest outside.
        (
            "vertex inside",
            DVec3::Z,
            facing(
                [v(0.2, 0.1, 0.5), v(5.0, 0.3, 0.5), v(0.4, 5.0, 0.5)],
                DVec3::ZERO,
            ),
            1.0,
        ),
        // One edge crossing the disk, both its ends outside (a cap).
        (
            "cap",
            DVec3::Z,
            facing(
                [v(-5.0, 0.3, 0.5), v(5.0, 0.3, 0.5), v(0.0, 5.0, 0.5)],
                DVec3::ZERO,
            ),
            1.0,
        ),
        // The disk minus a cap (the centre inside): the major arc.
        (
            "major arc",
            DVec3::Z,
            facing(
                [v(-5.0, -0.3, 0.5), v(5.0, -0.3, 0.5), v(0.0, 5.0, 0.5)],
                DVec3::ZERO,
            ),
            1.0,
        ),
        // The foot of x outside the triangle, the disk overlapping it.
        (
            "foot outside",
            DVec3::Z,
            facing(
                [v(0.3, -2.0, 0.5), v(3.0, 0.0, 0.5), v(0.3, 2.0, 0.5)],
                DVec3::ZERO,
            ),
            1.0,
        ),
        // The triangle wholly inside the ball, and an almost-tangent disk.
        (
            "wholly inside",
            DVec3::Z,
            facing(
                [v(0.1, 0.0, 0.3), v(0.4, 0.2, 0.4), v(0.0, 0.3, 0.2)],
                DVec3::ZERO,
            ),
            1.0,
        ),
        ("h close to delta", DVec3::Z, big(0.999), 1.0),
    ];
    for (name, n, t, delta) in cases {
        let want = quadrature(DVec3::ZERO, n, t, Some(delta)).clamp(0.0, 1.0);
        let got = hard64(DVec3::ZERO, n, t, Some(delta));
        let got32 = hard32(DVec3::ZERO, n, t, Some(delta));
        eprintln!("{name}: quadrature {want:.9} f64 {got:.9} f32 {got32:.9}");
        assert!(want > 1e-4, "{name}: a trivial case ({want})");
        assert!((got - want).abs() < 1e-9, "{name}: f64 {got} vs {want}");
        assert!((got32 - want).abs() < 1e-5, "{name}: f32 {got32} vs {want}");
        // A disk of radius rho is not more than its own form factor.
        assert!(got <= quadrature(DVec3::ZERO, n, t, None) + 1e-12, "{name}");
    }
}

#[test]
fn disk_under_large_square_closed_form() {
    // A receiver under a large square at height h: the ball cuts the disk of
    // radius rho = sqrt(delta^2 - h^2), F = rho^2 / (rho^2 + h^2) = 1 - h^2/delta^2.
    for (h, delta) in [
        (1.0, 1.5),
        (0.5, 2.0),
        (0.1, 0.11),
        (2.0, 50.0),
        (1e-3, 1.0),
    ] {
        let a = 2.0 * delta;
        let sq = [v(-a, -a, h), v(-a, a, h), v(a, a, h), v(a, -a, h)];
        for split in [[[0, 1, 2], [0, 2, 3]], [[1, 2, 3], [1, 3, 0]]] {
            let tris = split.map(|i| [sq[i[0]], sq[i[1]], sq[i[2]]]);
            let want = 1.0 - h * h / (delta * delta);
            let got: f64 = tris
                .iter()
                .map(|t| hard64(DVec3::ZERO, DVec3::Z, *t, Some(delta)))
                .sum();
            let got32: f64 = tris
                .iter()
                .map(|t| hard32(DVec3::ZERO, DVec3::Z, *t, Some(delta)))
                .sum();
            assert!(
                (got - want).abs() < 1e-12,
                "h {h} delta {delta}: f64 {got} vs {want}"
            );
            assert!(
                (got32 - want).abs() < 1e-5,
                "h {h} delta {delta}: f32 {got32} vs {want}"
            );
        }
    }
}

#[test]
fn floor_beside_wall_finite_delta() {
    // Receiver on the floor (x = origin, n = +z) at distance d from the wall
    // X = d. A wall holding the half-disk of radius rho: polar coordinates
    // about the foot (d, 0, 0) give F = (2d/pi) int_0^rho s^2/(d^2+s^2)^2 ds
    // = (1/pi) [atan(rho/d) - d rho / delta^2]  (-> 1/2 as delta -> infinity).
    let wall = |d: f64, y: f64, z0: f64, z1: f64| {
        let q = [v(d, -y, z0), v(d, -y, z1), v(d, y, z1), v(d, y, z0)];
        [[q[0], q[1], q[2]], [q[0], q[2], q[3]]].map(|t| facing(t, DVec3::ZERO))
    };
    let sum = |tris: &[[DVec3; 3]; 2],
               delta: f64,
               g: fn(DVec3, DVec3, [DVec3; 3], Option<f64>) -> f64| {
        tris.iter()
            .map(|t| g(DVec3::ZERO, DVec3::Z, *t, Some(delta)))
            .sum::<f64>()
    };
    for (d, delta) in [(1.0, 2.0), (0.5, 1.0), (0.1, 3.0), (1.0, 1.01)] {
        let rho = f64::sqrt(delta * delta - d * d);
        let want = ((rho / d).atan() - d * rho / (delta * delta)) / PI;
        // A tall long wall, and one reaching below the floor (the tangent
        // plane then clips through the disk).
        for z0 in [0.0, -2.0 * delta] {
            let tris = wall(d, 3.0 * delta, z0, 3.0 * delta);
            let got = sum(&tris, delta, hard64);
            let got32 = sum(&tris, delta, hard32);
            let quad = sum(&tris, delta, quadrature);
            eprintln!("wall d {d} delta {delta} z0 {z0}: closed {want:.9} f64 {got:.9} f32 {got32:.9} quadrature {quad:.9}");
            assert!(
                (quad - want).abs() < 1e-9,
                "quadrature {quad} vs closed form {want}"
            );
            assert!((got - want).abs() < 1e-9, "f64 {got} vs {want}");
            assert!((got32 - want).abs() < 1e-5, "f32 {got32} vs {want}");
        }
        // A low wall (height below rho): quadrature only.
        let tris = wall(d, 3.0 * delta, 0.0, 0.5 * rho);
        let (got, got32, quad) = (
            sum(&tris, delta, hard64),
            sum(&tris, delta, hard32),
            sum(&tris, delta, quadrature),
        );
        assert!(
            (got - quad).abs() < 1e-9 && (got32 - quad).abs() < 1e-5,
            "low wall: {got} {got32} vs {quad}"
        );
        assert!(quad < want, "the low wall occludes less");
    }
}

#[test]
fn infinite_delta_is_aov_occlusion_bit_for_bit() {
    let mut rng = Rng(0x0DDB_A11C_AFE5_EED5);
    let mut nontrivial = 0;
    for k in 0..5000 {
        let x = rng.vec(1.0);
        let n = rng.unit();
        let c = x + rng.vec(2.0);
        let mut t = [c + rng.vec(1.0), c + rng.vec(1.0), c + rng.vec(1.0)];
        if k % 4 != 0 {
            t = facing(t, x);
        }
        let p64 = r::AoParams {
            inv_max_distance: 0.0,
            eps_front: 1e-5,
            eps_clip: 1e-4,
            offset: [0.0, 5e-4][k % 2],
        };
        // Farther than offset/4 behind P's plane the hard cut is 0 (the
        // contact rule, tested apart): not the same function there.
        let e = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
        if (x - t[0]).dot(e) <= -0.25 * p64.offset {
            continue;
        }
        let want = r::aov_occlusion(x, n, t[0], t[1], t[2], p64);
        let got = hc::aov_hardcut_occlusion(x, n, t[0], t[1], t[2], p64);
        assert_eq!(got.to_bits(), want.to_bits(), "f64 case {k}");
        let (x, n, t, p) = (f(x), f(n), t.map(f), params32(p64));
        let want = crate::reference::aov_occlusion(x, n, t[0], t[1], t[2], p);
        let got = super::aov_hardcut_occlusion(x, n, t[0], t[1], t[2], p);
        assert_eq!(got.to_bits(), want.to_bits(), "f32 case {k}");
        nontrivial += (want > 1e-3) as usize;
    }
    assert!(nontrivial > 1000, "{nontrivial}");
}

#[test]
fn large_delta_approaches_the_form_factor_and_grows_with_delta() {
    let mut rng = Rng(0x5EED_0000_0000_0001);
    for _ in 0..500 {
        let x = rng.vec(1.0);
        let n = rng.unit();
        let c = x + rng.vec(1.5);
        let t = facing([c + rng.vec(1.0), c + rng.vec(1.0), c + rng.vec(1.0)], x);
        let inf = hard64(x, n, t, None);
        let far = hard64(x, n, t, Some(1e6));
        assert!((far - inf).abs() < 1e-12, "delta 1e6: {far} vs {inf}");
        let far32 = hard32(x, n, t, Some(1e4));
        assert!(
            (far32 - inf).abs() < 1e-5,
            "f32 delta 1e4: {far32} vs {inf}"
        );
        // Monotone in delta (the region only grows).
        let mut last = 0.0;
        for delta in [0.05, 0.2, 0.5, 1.0, 2.0, 4.0, 8.0] {
            let a = hard64(x, n, t, Some(delta));
            assert!(
                a >= last - 1e-12 && a <= inf + 1e-12,
                "delta {delta}: {a} after {last} (inf {inf})"
            );
            last = a;
        }
    }
}

#[test]
fn degenerate_and_rejected_inputs_give_zero() {
    let (x, n) = (DVec3::ZERO, DVec3::Z);
    let t = facing([v(-1.0, -1.0, 0.5), v(1.0, -1.0, 0.5), v(0.0, 1.0, 0.5)], x);
    let p = |inv: f64| r::AoParams {
        inv_max_distance: inv,
        ..r::AoParams::exact()
    };
    let eval = |x: DVec3, n: DVec3, t: [DVec3; 3], p: r::AoParams| {
        let v64 = hc::aov_hardcut_occlusion(x, n, t[0], t[1], t[2], p);
        let v32 = super::aov_hardcut_occlusion(f(x), f(n), f(t[0]), f(t[1]), f(t[2]), params32(p));
        (v64, v32 as f64)
    };
    assert!(eval(x, n, t, p(1.0)).0 > 0.1);
    let nan = f64::NAN;
    let cases = [
        ("degenerate", x, n, [t[0], t[1], t[1]], p(1.0)),
        ("back-facing", x, n, [t[0], t[2], t[1]], p(1.0)),
        ("h = delta", x, n, t, p(2.0)),
        ("h > delta", x, n, t, p(4.0)),
        ("negative inv", x, n, t, p(-1.0)),
        ("NaN inv", x, n, t, p(nan)),
        ("NaN x", v(nan, 0.0, 0.0), n, t, p(1.0)),
        ("NaN n", x, v(nan, 0.0, 1.0), t, p(1.0)),
        ("NaN vertex", x, n, [t[0], v(0.0, nan, 0.5), t[2]], p(1.0)),
        ("below the tangent plane", x, -n, t, p(1.0)),
    ];
    for (name, x, n, t, p) in cases {
        assert_eq!(eval(x, n, t, p), (0.0, 0.0), "{name}");
    }
}
