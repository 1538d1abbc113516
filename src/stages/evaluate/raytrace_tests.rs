//! Tests of [`super::occlusion_fraction`] against the closed forms of the AOV
//! spec §8, on small synthetic G-buffers: every texel of a buffer sits at the
//! same point, so each test gets many independent estimates of one value.

use super::*;
use glam::vec3;

/// Half-extent of the "infinite" walls and planes.
pub(super) const L: f32 = 1e4;

/// A `w × h` buffer whose texels are all covered and all at `x` with normal `n`.
pub(super) fn uniform_buffer(w: usize, h: usize, x: Vec3, n: Vec3) -> TexelBuffer {
    TexelBuffer {
        width: w,
        height: h,
        position: vec![x; w * h],
        normal: vec![n.normalize(); w * h],
        covered: vec![true; w * h],
    }
}

/// The quad `c` as two triangles, wound so that their front side faces `eye`.
pub(super) fn quad_facing(c: [Vec3; 4], eye: Vec3) -> [[Vec3; 3]; 2] {
    let front = (c[1] - c[0]).cross(c[2] - c[0]).dot(eye - c[0]) > 0.0;
    if front {
        [[c[0], c[1], c[2]], [c[0], c[2], c[3]]]
    } else {
        [[c[0], c[2], c[1]], [c[0], c[3], c[2]]]
    }
}

/// The T1 square: half-side `a`, centred on the z axis at height `h`, facing `eye`.
pub(super) fn square(a: f32, h: f32, eye: Vec3) -> Vec<[Vec3; 3]> {
    let c = [
        vec3(-a, -a, h),
        vec3(a, -a, h),
        vec3(a, a, h),
        vec3(-a, a, h),
    ];
    quad_facing(c, eye).to_vec()
}

/// Runs the default options but `rays`, at `object_size` 1.
pub(super) fn run(buf: &TexelBuffer, occ: &[[Vec3; 3]], opts: &RayOptions) -> Vec<f32> {
    occlusion_fraction(buf, occ, opts, Delta::INFINITE, 1.0, &|_, _| {})
}

pub(super) fn opts(rays: u32) -> RayOptions {
    RayOptions {
        rays,
        ..Default::default()
    }
}

/// Checks a uniform buffer's result against the expected occlusion `p`: the
/// mean within 3 standard errors of the mean (+ `model_err`, the error of the
/// finite stand-in geometry), every texel within 5 standard errors of one
/// texel. Prints the mean and the ratio of the observed spread between texels
/// to the binomial standard error (below 1 = the stratification helps).
/// Returns the mean.
pub(super) fn check(name: &str, got: &[f32], p: f64, rays: u32, model_err: f64) -> f64 {
    let k = got.len() as f64;
    let mean = got.iter().map(|&v| v as f64).sum::<f64>() / k;
    let var = got.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / (k - 1.0);
    let se1 = standard_error(p as f32, rays) as f64;
    let se_mean = (p * (1.0 - p) / (rays as f64 * k)).sqrt();
    let ratio = if se1 > 0.0 { var.sqrt() / se1 } else { 0.0 };
    eprintln!(
        "{name}: mean {mean:.6} expected {p:.6} diff {:+.6} (3 SE of mean {:.6}); spread/binomial SE {ratio:.2}",
        mean - p,
        3.0 * se_mean
    );
    assert!(
        (mean - p).abs() <= 3.0 * se_mean + model_err,
        "{name}: mean {mean} vs {p}"
    );
    for (i, &v) in got.iter().enumerate() {
        assert!(
            (v as f64 - p).abs() <= 5.0 * se1 + model_err,
            "{name}: texel {i} = {v} vs {p}"
        );
    }
    if p > 0.0 && p < 1.0 {
        assert!(
            var > 0.0,
            "{name}: all texels equal: the texel streams are not independent"
        );
        assert!(ratio < 1.2, "{name}: spread {ratio} x binomial SE");
    }
    mean
}

/// T1 through the sampler alone: the classic square, the numbers the later tests build on.
#[test]
fn t1_square_known_answers() {
    let buf = uniform_buffer(16, 16, Vec3::ZERO, Vec3::Z);
    for (a, want) in [(0.5, 0.239456), (1.0, 0.554126), (2.0, 0.831029)] {
        let got = run(&buf, &square(a, 1.0, Vec3::ZERO), &opts(256));
        check(&format!("T1 a/h={a}"), &got, want, 256, 0.0);
    }
}

/// T5: an infinitely long wall of height H at distance d.
#[test]
fn t5_long_wall() {
    let buf = uniform_buffer(16, 16, Vec3::ZERO, Vec3::Z);
    for (hgt, d) in [(1.0f32, 1.0f32), (1.0, 0.5)] {
        let wall = quad_facing(
            [
                vec3(d, -L, 0.0),
                vec3(d, L, 0.0),
                vec3(d, L, hgt),
                vec3(d, -L, hgt),
            ],
            Vec3::ZERO,
        );
        let (h, d64) = (hgt as f64, d as f64);
        let want = 0.5 * (1.0 - d64 / (d64 * d64 + h * h).sqrt());
        let got = run(&buf, &wall, &opts(256));
        check(&format!("T5 H={hgt} d={d}"), &got, want, 256, 1e-4);
    }
}

/// T6: a crease, an infinite plane through the line {x = 1, z = 0} at
/// dihedral angle alpha to the floor on the receiver's side.
#[test]
fn t6_crease() {
    let buf = uniform_buffer(16, 16, Vec3::ZERO, Vec3::Z);
    for (alpha_deg, want) in [(60.0f32, 0.75), (90.0, 0.5), (120.0, 0.25)] {
        let a = alpha_deg.to_radians();
        let p0 = vec3(1.0, 0.0, 0.0);
        let u = vec3(-a.cos(), 0.0, a.sin()) * L;
        let y = Vec3::Y * L;
        let plane = quad_facing([p0 - u - y, p0 - u + y, p0 + u + y, p0 + u - y], Vec3::ZERO);
        let got = run(&buf, &plane, &opts(256));
        check(&format!("T6 alpha={alpha_deg}"), &got, want, 256, 1e-4);
    }
}

/// T14: the lower square hides the upper one, so ray tracing gives the single square's F.
#[test]
fn t14_stacked_squares() {
    let buf = uniform_buffer(16, 16, Vec3::ZERO, Vec3::Z);
    let mut occ = square(1.0, 1.0, Vec3::ZERO);
    occ.extend(square(1.0, 2.0, Vec3::ZERO));
    let got = run(&buf, &occ, &opts(256));
    check("T14 stacked", &got, 0.554126, 256, 0.0);
}

/// T11: tilted receiver normals (the basis and the cosine weight away from +z),
/// and a receiver facing -z over a square below it (Duff's negative branch).
#[test]
fn t11_tilted_and_flipped_normals() {
    let sq = square(1.0, 1.0, Vec3::ZERO);
    for (t_deg, want) in [(30.0f32, 0.47989), (60.0, 0.28937)] {
        let t = t_deg.to_radians();
        let buf = uniform_buffer(16, 16, Vec3::ZERO, vec3(t.sin(), 0.0, t.cos()));
        let got = run(&buf, &sq, &opts(256));
        check(&format!("T11 t={t_deg}"), &got, want, 256, 1e-5);
    }
    let buf = uniform_buffer(16, 16, Vec3::ZERO, -Vec3::Z);
    let got = run(&buf, &square(1.0, -1.0, Vec3::ZERO), &opts(256));
    check("T1 mirrored (n = -z)", &got, 0.554126, 256, 0.0);
    let n = vec3(1.0, 2.0, -3.0).normalize();
    let buf = uniform_buffer(16, 16, Vec3::ZERO, n);
    // The same square, rotated to sit 1 above x along n.
    let (t, b) = orthonormal_basis(n);
    let occ: Vec<[Vec3; 3]> = sq
        .iter()
        .map(|tri| tri.map(|p| p.x * t + p.y * b + p.z * n))
        .collect();
    let got = run(&buf, &occ, &opts(256));
    check("T1 along n = (1,2,-3)/|.|", &got, 0.554126, 256, 0.0);
}

/// A sphere of radius 1 resting on the floor, 40 x 64 quads (4,992 triangles).
fn sphere_on_floor() -> Vec<[Vec3; 3]> {
    let (rings, segs) = (40, 64);
    let c = vec3(0.0, 0.0, 1.0);
    let pt = |i: usize, j: usize| {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        let ph = std::f32::consts::TAU * j as f32 / segs as f32;
        c + vec3(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
    };
    let mut tris = Vec::new();
    for i in 0..rings {
        for j in 0..segs {
            let q = [pt(i, j), pt(i + 1, j), pt(i + 1, j + 1), pt(i, j + 1)];
            // Count mode: winding does not matter. The pole quads lose one triangle to degeneracy.
            tris.extend(quad_facing(q, c + 2.0 * (q[0] + q[2] - 2.0 * c)));
        }
    }
    tris
}

/// A tessellated sphere through the BVH: floor points at lateral distance r
/// from its contact point see F = R²·H/(r² + H²)^{3/2} (sphere wholly above the
/// tangent plane), here with R = H = 1. The receiver's own floor is an occluder too.
#[test]
fn sphere_over_floor() {
    let mut occ = sphere_on_floor();
    occ.extend(quad_facing(
        [
            vec3(-5.0, -5.0, 0.0),
            vec3(5.0, -5.0, 0.0),
            vec3(5.0, 5.0, 0.0),
            vec3(-5.0, 5.0, 0.0),
        ],
        Vec3::Z,
    ));
    for r in [1.0f32, 2.0] {
        let buf = uniform_buffer(16, 16, vec3(r, 0.0, 0.0), Vec3::Z);
        let want = 1.0 / (r as f64 * r as f64 + 1.0).powf(1.5);
        // The inscribed tessellation is up to 1 - cos(pi/40) = 0.3 % smaller.
        let got = run(&buf, &occ, &opts(256));
        check(&format!("sphere r={r}"), &got, want, 256, 0.006 * want);
    }
}

/// T7: a point inside a closed box is fully occluded, for any normal and position;
/// with Ignore too when the box faces inward, and not at all when it faces outward.
#[test]
fn closed_box() {
    let corners = |i: u32| {
        vec3(
            if i & 1 == 0 { -1.0 } else { 1.0 },
            if i & 2 == 0 { -1.0 } else { 1.0 },
            if i & 4 == 0 { -1.0 } else { 1.0 },
        )
    };
    let faces = [
        [0, 1, 3, 2],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 3, 7, 5],
    ];
    let mut inward = Vec::new();
    for f in faces {
        inward.extend(quad_facing(f.map(corners), Vec3::ZERO));
    }
    assert_eq!(inward.len(), 12);
    let outward: Vec<[Vec3; 3]> = inward.iter().map(|t| [t[0], t[2], t[1]]).collect();
    let mut buf = uniform_buffer(8, 8, Vec3::ZERO, Vec3::Z);
    for k in 0..64 {
        let f = k as f32;
        buf.position[k] = vec3((f * 0.37).sin(), (f * 0.71).cos(), (f * 0.13).sin()) * 0.9;
        buf.normal[k] = vec3((f * 1.3).sin(), (f * 2.1).cos(), (f * 0.7).cos() - 0.3).normalize();
    }
    for (name, occ, backfaces, want) in [
        ("box Count, inward", &inward, Backfaces::Count, 1.0),
        ("box Count, outward", &outward, Backfaces::Count, 1.0),
        ("box Ignore, inward", &inward, Backfaces::Ignore, 1.0),
        ("box Ignore, outward", &outward, Backfaces::Ignore, 0.0),
    ] {
        let o = RayOptions {
            backfaces,
            ..opts(256)
        };
        let got = run(&buf, occ, &o);
        let mean = got.iter().sum::<f32>() / 64.0;
        eprintln!("{name}: mean {mean} (expected exactly {want})");
        assert!(got.iter().all(|&v| v == want), "{name}: {got:?}");
    }
}

/// Backfaces::Ignore: the T1 square wound away from the receiver.
#[test]
fn backfaces_ignore() {
    let buf = uniform_buffer(16, 16, Vec3::ZERO, Vec3::Z);
    let away = square(1.0, 1.0, vec3(0.0, 0.0, 5.0));
    let ignore = RayOptions {
        backfaces: Backfaces::Ignore,
        ..opts(256)
    };
    let got = run(&buf, &away, &ignore);
    eprintln!(
        "T8 square facing away, Ignore: max {}",
        got.iter().cloned().fold(0.0, f32::max)
    );
    assert!(got.iter().all(|&v| v == 0.0));
    check(
        "T8 square facing away, Count",
        &run(&buf, &away, &opts(256)),
        0.554126,
        256,
        0.0,
    );
    let toward = square(1.0, 1.0, Vec3::ZERO);
    check(
        "T1 square facing x, Ignore",
        &run(&buf, &toward, &ignore),
        0.554126,
        256,
        0.0,
    );
}

/// max_distance: no hit closer than 1 on the T1 square; 2 reaches all of it;
/// 1.2 reaches the disk of radius sqrt(1.2² - 1) under the receiver:
/// F = R²/(R² + h²) = 0.44/1.44 (T2's N → ∞).
#[test]
fn max_distance() {
    let buf = uniform_buffer(16, 16, Vec3::ZERO, Vec3::Z);
    let sq = square(1.0, 1.0, Vec3::ZERO);
    let within = |d: f32| {
        let delta = Delta::world(d).unwrap();
        occlusion_fraction(&buf, &sq, &opts(256), delta, 1.0, &|_, _| {})
    };
    let got = within(0.5);
    eprintln!(
        "max_distance 0.5: max {}",
        got.iter().cloned().fold(0.0, f32::max)
    );
    assert!(got.iter().all(|&v| v == 0.0));
    for d in [0.0, -1.0, f32::NAN] {
        assert!(Delta::world(d).is_err(), "{d}");
    }
    check("max_distance 2.0", &within(2.0), 0.554126, 256, 0.0);
    // The offset origin is 1e-4 above x; the disk radius moves by ~1e-4 with it.
    check("max_distance 1.2", &within(1.2), 0.44 / 1.44, 256, 2e-4);
}

/// The receiver's own surface never blocks it: texels on a two-triangle floor and
/// on a tilted plane (centres, a shared edge, a corner) with those planes as occluders.
#[test]
fn own_surface_is_not_an_occluder() {
    for (name, n) in [
        ("floor", Vec3::Z),
        ("tilted", vec3(0.3, -0.5, 0.8).normalize()),
    ] {
        let (t, b) = orthonormal_basis(n);
        let c = [(-3.0, -3.0), (3.0, -3.0), (3.0, 3.0), (-3.0, 3.0)].map(|(x, y)| x * t + y * b);
        let occ = quad_facing(c, n * 10.0);
        let mut buf = uniform_buffer(8, 8, Vec3::ZERO, n);
        for k in 0..64 {
            let s = k as f32 / 64.0 * 6.0 - 3.0;
            // On the shared diagonal c0-c2, off it, and the corner c0 itself.
            buf.position[k] = match k % 3 {
                0 => s * (t + b),
                1 => s * t + 0.3 * b,
                _ => c[0],
            };
        }
        let got = occlusion_fraction(&buf, &occ, &opts(256), Delta::INFINITE, 8.5, &|_, _| {});
        eprintln!(
            "own {name} surface: max {}",
            got.iter().cloned().fold(0.0, f32::max)
        );
        assert!(got.iter().all(|&v| v == 0.0), "{name}: {got:?}");
    }
}

/// Degenerate triangles (a point, a line, a needle) never hit; no occluder at all gives 0.
#[test]
fn degenerate_and_empty_occluders() {
    let buf = uniform_buffer(8, 8, Vec3::ZERO, Vec3::Z);
    let p = vec3(0.0, 0.0, 1.0);
    let degenerate = vec![
        [p, p, p],
        [
            vec3(-5.0, 0.0, 1.0),
            vec3(0.0, 0.0, 1.0),
            vec3(5.0, 0.0, 1.0),
        ],
        [
            vec3(-5.0, 0.0, 0.5),
            vec3(5.0, 0.0, 0.5),
            vec3(5.0, 1e-9, 0.5),
        ],
        [
            vec3(f32::NAN, 0.0, 1.0),
            vec3(5.0, 5.0, 1.0),
            vec3(-5.0, 5.0, 1.0),
        ],
    ];
    assert!(run(&buf, &degenerate, &opts(256)).iter().all(|&v| v == 0.0));
    assert!(run(&buf, &[], &opts(256)).iter().all(|&v| v == 0.0));
    // A degenerate triangle beside a real one changes nothing.
    let mut occ = square(1.0, 1.0, Vec3::ZERO);
    occ.extend(degenerate);
    let a = run(&buf, &occ, &opts(64));
    let b = run(&buf, &square(1.0, 1.0, Vec3::ZERO), &opts(64));
    assert_eq!(a, b);
    eprintln!("degenerate: all 0; with the square {:.4} both ways", a[0]);
}

/// A buffer with every texel at a different place, near a box on a floor.
fn varied_scene() -> (TexelBuffer, Vec<[Vec3; 3]>) {
    let (w, h) = (32, 24);
    let mut buf = uniform_buffer(w, h, Vec3::ZERO, Vec3::Z);
    for k in 0..w * h {
        let (i, j) = ((k % w) as f32, (k / w) as f32);
        buf.position[k] = vec3(i / w as f32 * 4.0 - 2.0, j / h as f32 * 4.0 - 2.0, 0.0);
        buf.covered[k] = (k * 7) % 11 != 0;
    }
    let mut occ = square(0.7, 0.6, Vec3::ZERO);
    occ.extend(square(3.0, 0.0, Vec3::Z));
    occ.extend(quad_facing(
        [
            vec3(0.7, -0.7, 0.0),
            vec3(0.7, 0.7, 0.0),
            vec3(0.7, 0.7, 0.6),
            vec3(0.7, -0.7, 0.6),
        ],
        Vec3::X * 5.0,
    ));
    (buf, occ)
}

/// Determinism: 1 and 2 threads give the same bits; another seed differs but
/// agrees statistically; uncovered texels give -1; progress counts every row.
#[test]
fn deterministic_and_uncovered() {
    let (buf, occ) = varied_scene();
    let o = opts(128);
    let in_pool = |threads: usize, o: &RayOptions| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| occlusion_fraction(&buf, &occ, o, Delta::INFINITE, 5.0, &|_, _| {}))
    };
    let one = in_pool(1, &o);
    let two = in_pool(2, &o);
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one), bits(&two));
    let other = in_pool(
        2,
        &RayOptions {
            seed: 7,
            ..o.clone()
        },
    );
    let changed = one.iter().zip(&other).filter(|(a, b)| a != b).count();
    let covered: Vec<usize> = (0..one.len()).filter(|&k| buf.covered[k]).collect();
    let mean = |v: &[f32]| covered.iter().map(|&k| v[k] as f64).sum::<f64>() / covered.len() as f64;
    let (m0, m7) = (mean(&one), mean(&other));
    // Bound on the difference of two means: sqrt(2) * 0.5 / sqrt(rays * texels), 4 sigma.
    let bound = 4.0 * 2f64.sqrt() * 0.5 / ((128 * covered.len()) as f64).sqrt();
    eprintln!(
        "determinism: 1 vs 2 threads identical; seed 7 changes {changed}/{} texels, mean {m0:.5} vs {m7:.5} (bound {bound:.5})",
        covered.len()
    );
    assert!(changed > covered.len() / 4);
    assert!((m0 - m7).abs() < bound);
    for (k, &v) in one.iter().enumerate() {
        if buf.covered[k] {
            assert!((0.0..=1.0).contains(&v), "{k}: {v}");
        } else {
            assert_eq!(v, -1.0);
        }
    }
    let rows = std::sync::Mutex::new(Vec::new());
    occlusion_fraction(&buf, &occ, &opts(4), Delta::INFINITE, 5.0, &|d, t| {
        rows.lock().unwrap().push((d, t))
    });
    let mut rows = rows.into_inner().unwrap();
    rows.sort();
    let want: Vec<(u64, u64)> = (1..=24).map(|d| (d, 24)).collect();
    assert_eq!(rows, want);
    // A covered texel without a usable normal or position is left at -1.
    let mut bad = uniform_buffer(3, 1, Vec3::ZERO, Vec3::Z);
    bad.normal[0] = Vec3::ZERO;
    bad.position[1] = Vec3::NAN;
    let got = run(&bad, &occ, &opts(8));
    assert_eq!(&got[..2], &[-1.0, -1.0]);
    assert!((0.0..=1.0).contains(&got[2]));
}

/// Edge cases of the API: empty buffers, 0 rays, the standard error.
#[test]
fn edge_cases_and_standard_error() {
    let empty = uniform_buffer(0, 5, Vec3::ZERO, Vec3::Z);
    assert!(run(&empty, &square(1.0, 1.0, Vec3::ZERO), &opts(8)).is_empty());
    let buf = uniform_buffer(4, 4, Vec3::ZERO, Vec3::Z);
    let got = run(&buf, &square(1.0, 1.0, Vec3::ZERO), &opts(0));
    assert!(got.iter().all(|&v| v == 0.0 || v == 1.0));
    assert_eq!(standard_error(0.5, 256), 0.03125);
    assert_eq!(standard_error(0.0, 256), 0.0);
    assert_eq!(standard_error(1.5, 256), 0.0);
    assert!((standard_error(0.2, 100) - 0.04).abs() < 1e-7);
    assert_eq!(RayOptions::default().rays, 256);
    assert_eq!(Backfaces::default(), Backfaces::Count);
    eprintln!("standard_error(0.5, 256) = {}", standard_error(0.5, 256));
}

/// The sampler's building blocks: the basis is orthonormal, the disk map stays in the disk.
#[test]
fn basis_and_disk() {
    for n in [
        Vec3::Z,
        -Vec3::Z,
        Vec3::X,
        vec3(0.0, 1e-8, -1.0).normalize(),
        vec3(1.0, 2.0, 3.0).normalize(),
    ] {
        let (t, b) = orthonormal_basis(n);
        for (u, v) in [(t, b), (t, n), (b, n)] {
            assert!(u.dot(v).abs() < 1e-6, "{n}");
        }
        assert!((t.length() - 1.0).abs() < 1e-6 && (b.length() - 1.0).abs() < 1e-6);
        assert!((t.cross(b) - n).length() < 1e-6, "right-handed for {n}");
    }
    for i in 0..1000u32 {
        let (u, v) = hammersley(i, 1000, 0xDEAD_BEEF, 0x1234_5678);
        assert!((0.0..1.0).contains(&u) && (0.0..1.0).contains(&v));
        let (x, y) = concentric_disk(u, v);
        assert!(x * x + y * y <= 1.0 + 1e-6);
    }
}
