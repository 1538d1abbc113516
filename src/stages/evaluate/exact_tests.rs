//! Tests of the exact union: one region gives the hard-cut term, a split
//! quad gives the sum of its halves (shared edges cancel, a shared δ-circle
//! counts once), duplicates count once, T14 gives the lower square, and
//! random overlapping triangles match a dense direction count of the same
//! caps.

use super::*;
use aobake_shaders::hardcut::aov_hardcut_occlusion;
use aobake_shaders::AoParams;
use glam::{vec3, Vec3};

/// The hard cut's parameters with no offset (the regions' unmoved
/// triangles) at δ (`None`: ∞).
fn params(delta: Option<f32>) -> AoParams {
    AoParams {
        inv_max_distance: delta.map_or(0.0, |d| 1.0 / d),
        ..AoParams::exact()
    }
}

/// The union of `tris` seen from `x` (normal `n`).
fn union_of(x: Vec3, n: Vec3, tris: &[[Vec3; 3]], p: &AoParams) -> f64 {
    let regions: Vec<Region> = tris
        .iter()
        .filter_map(|t| Region::new(x, n, *t, p.inv_max_distance, false))
        .collect();
    union_form_factor(n, &regions)
}

fn hardcut(x: Vec3, n: Vec3, t: &[Vec3; 3], p: &AoParams) -> f64 {
    aov_hardcut_occlusion(x, n, t[0], t[1], t[2], *p) as f64
}

/// A small deterministic generator (xorshift), uniform in [lo, hi).
pub(in crate::stages::evaluate) struct Rng(pub(in crate::stages::evaluate) u64);
impl Rng {
    pub(in crate::stages::evaluate) fn next(&mut self, lo: f32, hi: f32) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 40) as f32 / (1u64 << 24) as f32)
    }
    pub(in crate::stages::evaluate) fn point(&mut self, lo: f32, hi: f32) -> Vec3 {
        vec3(self.next(lo, hi), self.next(lo, hi), self.next(lo, hi))
    }
}

/// A triangle facing the receiver at the origin (normal +z) from above.
pub(in crate::stages::evaluate) fn facing(mut t: [Vec3; 3]) -> [Vec3; 3] {
    let e = (t[1] - t[0]).cross(t[2] - t[0]);
    if e.dot(-t[0]) < 0.0 {
        t.swap(1, 2);
    }
    t
}

#[test]
fn one_region_is_the_hard_cut_term() {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    let (x, n) = (Vec3::ZERO, Vec3::Z);
    let mut checked = 0;
    for k in 0..400 {
        let delta = [Some(0.6), Some(1.5), None][k % 3];
        let p = params(delta);
        let t = facing([
            rng.point(-1.0, 1.0),
            rng.point(-1.0, 1.0),
            rng.point(-1.0, 1.0),
        ]);
        let f = hardcut(x, n, &t, &p);
        if f == 0.0 {
            // Empty, or no more than rounding where the early outs pass.
            let u = union_of(x, n, &[t], &p);
            assert!(u.abs() < 1e-6, "case {k}: union {u} where the term is 0");
            continue;
        }
        if f > 0.999 {
            continue;
        }
        checked += 1;
        let u = union_of(x, n, &[t], &p);
        assert!((u - f).abs() < 2e-5, "case {k}: union {u}, hard cut {f}");
    }
    assert!(checked > 100, "only {checked} cases contributed");
}

/// A unit square at height 0.5 above the receiver, split on its diagonal,
/// at δ = ∞ and at δ cutting through it: the union is the sum of its halves.
#[test]
fn a_split_quad_is_the_sum_of_its_halves() {
    let c = [
        vec3(-0.7, -0.4, 0.5),
        vec3(0.3, -0.4, 0.5),
        vec3(0.3, 0.6, 0.5),
        vec3(-0.7, 0.6, 0.5),
    ];
    let halves = [facing([c[0], c[1], c[2]]), facing([c[0], c[2], c[3]])];
    for delta in [None, Some(0.8), Some(0.55)] {
        let p = params(delta);
        for x in [Vec3::ZERO, vec3(0.4, 0.2, 0.0), vec3(-0.3, 0.1, 0.2)] {
            let sum: f64 = halves.iter().map(|t| hardcut(x, Vec3::Z, t, &p)).sum();
            let u = union_of(x, Vec3::Z, &halves, &p);
            assert!(sum > 0.02, "{sum}");
            assert!(
                (u - sum).abs() < 2e-5,
                "δ {delta:?}, x {x}: union {u}, sum {sum}"
            );
        }
    }
}

#[test]
fn a_duplicate_counts_once() {
    let t = facing([
        vec3(-1.0, -1.0, 0.6),
        vec3(1.0, -0.5, 0.4),
        vec3(0.0, 1.0, 0.8),
    ]);
    for delta in [None, Some(0.9)] {
        let p = params(delta);
        let one = hardcut(Vec3::ZERO, Vec3::Z, &t, &p);
        let u = union_of(Vec3::ZERO, Vec3::Z, &[t, t, t], &p);
        assert!((u - one).abs() < 2e-5, "δ {delta:?}: {u} vs {one}");
    }
}

/// T14's four triangles: squares of half-side 1 at heights 1 and 2 over the
/// origin, facing it.
pub(in crate::stages::evaluate) fn t14() -> [[Vec3; 3]; 4] {
    let square = |h: f32| {
        let c = [
            vec3(-1.0, -1.0, h),
            vec3(1.0, -1.0, h),
            vec3(1.0, 1.0, h),
            vec3(-1.0, 1.0, h),
        ];
        [facing([c[0], c[1], c[2]]), facing([c[0], c[2], c[3]])]
    };
    let (lower, upper) = (square(1.0), square(2.0));
    [lower[0], lower[1], upper[0], upper[1]]
}

/// T14: a square of half-side 1 at height 1 hides the one at height 2
/// (spec: 0.555 with the bake's offset, 0.794 summed).
#[test]
fn stacked_squares_give_the_lower_one() {
    let p = AoParams::exact();
    let all = t14();
    let u = union_of(Vec3::ZERO, Vec3::Z, &all, &p);
    // The square's form factor from its axis, (4/π)(1/√2)atan(1/√2) = 0.55409.
    let alone = (4.0 / std::f64::consts::PI) * 0.5f64.sqrt() * 0.5f64.sqrt().atan();
    assert!(
        (u - alone).abs() < 1e-5,
        "T14 union {u}, lower square {alone}"
    );
    let sum: f64 = all
        .iter()
        .map(|t| hardcut(Vec3::ZERO, Vec3::Z, t, &p))
        .sum();
    assert!((sum - 0.7936).abs() < 1e-3, "T14 sum {sum}");
}

/// `n` random triangles over the origin facing it, overlapping one another
/// as seen from it, some crossing its tangent plane.
pub(in crate::stages::evaluate) fn random_facing(rng: &mut Rng, n: usize) -> Vec<[Vec3; 3]> {
    (0..n)
        .map(|_| {
            let c = rng.point(-0.6, 0.6) + vec3(0.0, 0.0, 0.3);
            facing([
                c + rng.point(-0.5, 0.5),
                c + rng.point(-0.5, 0.5),
                c + rng.point(-0.5, 0.5),
            ])
        })
        .collect()
}

/// The exact union of `tris` seen from the origin, normal +z, cut at δ
/// (`None`: ∞), front faces: the closed form the slices' and the open
/// cap's tests measure against.
pub(in crate::stages::evaluate) fn exact_union(tris: &[[Vec3; 3]], delta: Option<f32>) -> f64 {
    let inv = delta.map_or(0.0, |d| 1.0 / d);
    let regions: Vec<Region> = tris
        .iter()
        .filter_map(|t| Region::new(Vec3::ZERO, Vec3::Z, *t, inv, false))
        .collect();
    union_form_factor(Vec3::Z, &regions)
}

/// Whether direction `d` lies in region `r` (every cap holds).
fn inside(r: &Region, d: DVec3) -> bool {
    r.caps().iter().all(|c| c.a.dot(d) >= c.b)
}

/// The share of `side`² stratified cosine-weighted directions about `n`
/// (Malley: a uniform point of the disk lifted to the hemisphere) that lie
/// in some region: a dense count of the union's form factor.
fn dense_count(regions: &[Region], n: Vec3, side: usize) -> f64 {
    let n = n.as_dvec3().normalize();
    let (t, b) = basis(n);
    let mut hit = 0u32;
    for i in 0..side {
        for j in 0..side {
            let (a, c) = (
                (i as f64 + 0.5) / side as f64,
                (j as f64 + 0.5) / side as f64,
            );
            let (r, phi) = (a.sqrt(), TAU * c);
            let d = (r * phi.cos()) * t + (r * phi.sin()) * b + (1.0 - a).sqrt() * n;
            hit += regions.iter().any(|g| inside(g, d)) as u32;
        }
    }
    hit as f64 / (side * side) as f64
}

/// Random overlapping triangles, some crossing the horizon, some cut by δ:
/// the union's form factor against a count over 160,000 stratified
/// cosine-weighted directions of the same caps.
#[test]
fn random_overlaps_match_a_dense_count() {
    let mut rng = Rng(0x2545f4914f6cdd1d);
    let (x, n) = (Vec3::ZERO, Vec3::Z);
    for case in 0..12 {
        let p = params([Some(0.7), None][case % 2]);
        let tris = random_facing(&mut rng, 2 + case % 6);
        let regions: Vec<Region> = tris
            .iter()
            .filter_map(|t| Region::new(x, n, *t, p.inv_max_distance, false))
            .collect();
        let u = union_form_factor(n, &regions);
        let count = dense_count(&regions, n, 400);
        assert!(
            (u - count).abs() < 2e-3,
            "case {case}: exact {u}, count {count}"
        );
    }
}

#[test]
fn arcs_intersect_and_subtract() {
    let mut spare = Arcs::default();
    let mut a = Arcs(vec![(0.0, 1.0), (2.0, 4.0)]);
    a.intersect(Span::Arc { lo: 0.5, hi: 3.0 }, &mut spare);
    assert_eq!(a, Arcs(vec![(0.5, 1.0), (2.0, 3.0)]));
    a.subtract(&Arcs(vec![(0.7, 0.8), (2.5, 5.0)]), &mut spare);
    assert_eq!(a, Arcs(vec![(0.5, 0.7), (0.8, 1.0), (2.0, 2.5)]));
    // An arc across 0: [3.5, 4] and [0, 0.5].
    let mut w = Arcs::default();
    w.set_full();
    w.intersect(Span::Arc { lo: 3.5, hi: 0.5 }, &mut spare);
    assert_eq!(w, Arcs(vec![(0.0, 0.5), (3.5, 4.0)]));
    w.intersect(Span::Empty, &mut spare);
    assert!(w.is_empty());
}

/// The pseudo-angle is monotone in the angle and [`angle_of`] inverts it.
#[test]
fn pseudo_angles_invert() {
    let mut last = -1.0;
    for k in 0..4000 {
        let t = TAU * k as f64 / 4000.0;
        let p = pseudo_angle(3.0 * t.cos(), 3.0 * t.sin());
        assert!(p > last && (0.0..4.0).contains(&p), "{t}: {p}");
        last = p;
        let (t2, c, s) = angle_of(p);
        assert!(
            (t2 - t).abs() < 1e-12 && (c - t.cos()).abs() < 1e-12 && (s - t.sin()).abs() < 1e-12,
            "{t}: {t2}"
        );
    }
}

/// A wavy grid patch of `k`×`k` quads (shared corners, so shared edges)
/// about `centre`, spanned by `u`, `v`.
fn patch(centre: Vec3, u: Vec3, v: Vec3, k: usize, rng: &mut Rng) -> Vec<[Vec3; 3]> {
    let w = u.cross(v).normalize();
    let heights: Vec<f32> = (0..(k + 1) * (k + 1))
        .map(|_| rng.next(-0.05, 0.05))
        .collect();
    let at = |i: usize, j: usize| {
        let (a, b) = (i as f32 / k as f32 - 0.5, j as f32 / k as f32 - 0.5);
        centre + a * u + b * v + heights[i * (k + 1) + j] * w
    };
    let mut tris = vec![];
    for i in 0..k {
        for j in 0..k {
            let (p, q, r, s) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            tris.push([p, q, r]);
            tris.push([p, r, s]);
        }
    }
    tris
}

/// Mesh patches (shared edges and corners, some seen from behind, some
/// crossing the horizon or cut by δ) over a receiver on a patch of its own:
/// the union against a dense count of the same regions.
#[test]
fn mesh_patches_match_a_dense_count() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    for case in 0..10 {
        let p = params([Some(0.6), None][case % 2]);
        let mut tris = patch(Vec3::ZERO, Vec3::X, Vec3::Y, 4, &mut rng);
        for _ in 0..2 + case % 3 {
            let c = rng.point(-0.4, 0.4) + vec3(0.0, 0.0, 0.35);
            let (u, v) = (rng.point(-0.8, 0.8), rng.point(-0.8, 0.8));
            tris.extend(patch(c, u, v, 3, &mut rng));
        }
        // The receiver: the centre of a triangle of its own patch.
        let x = (tris[9][0] + tris[9][1] + tris[9][2]) / 3.0;
        let n = (tris[9][1] - tris[9][0])
            .cross(tris[9][2] - tris[9][0])
            .normalize();
        let regions: Vec<Region> = tris
            .iter()
            .filter_map(|&t| Region::new(x + 1e-4 * n, n, t, p.inv_max_distance, true))
            .collect();
        let u = union_form_factor(n, &regions);
        let count = dense_count(&regions, n, 500);
        eprintln!(
            "case {case}: {} regions, exact {u:.5}, count {count:.5}",
            regions.len()
        );
        assert!(
            (u - count).abs() < 2e-3,
            "case {case}: exact {u}, count {count}"
        );
    }
}
