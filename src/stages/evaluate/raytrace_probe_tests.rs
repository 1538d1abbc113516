//! Tests of the ray tracer's probes and edge cases: contact faces, a face
//! nearer than the ray offset, negative-zero directions and the BVH's
//! scale. Split from `raytrace_tests.rs` (the closed-form cases), whose
//! helpers they share, to keep each file under 600 lines.

use super::tests::{check, opts, quad_facing, square, uniform_buffer, L};
use super::*;
use glam::vec3;

/// A unit cube resting on a floor: the floor under the cube and the cube's
/// bottom face are coplanar contact faces, fully occluded for either backface
/// rule (the offset origin passes the other face; the contact probe must find
/// it). A floor texel beside the cube stays partly open, and one under an
/// open sky stays open.
#[test]
fn contact_faces_are_fully_occluded() {
    let floor = quad_facing(
        [
            vec3(-L, -L, 0.0),
            vec3(L, -L, 0.0),
            vec3(L, L, 0.0),
            vec3(-L, L, 0.0),
        ],
        vec3(0.0, 0.0, 1.0),
    );
    let mut cube = Vec::new();
    let (lo, hi) = (vec3(-0.5, -0.5, 0.0), vec3(0.5, 0.5, 1.0));
    let centre = (lo + hi) * 0.5;
    for axis in 0..3 {
        for side in [lo, hi] {
            let corner = |a: f32, b: f32| {
                let mut p = Vec3::ZERO;
                p[axis] = side[axis];
                p[(axis + 1) % 3] = if a < 0.5 {
                    lo[(axis + 1) % 3]
                } else {
                    hi[(axis + 1) % 3]
                };
                p[(axis + 2) % 3] = if b < 0.5 {
                    lo[(axis + 2) % 3]
                } else {
                    hi[(axis + 2) % 3]
                };
                p
            };
            let c = [
                corner(0.0, 0.0),
                corner(1.0, 0.0),
                corner(1.0, 1.0),
                corner(0.0, 1.0),
            ];
            // Outward: the front side faces away from the centre.
            let eye = 2.0 * c[0] - centre + (side - centre) * 4.0;
            cube.extend(quad_facing(c, eye));
        }
    }
    let mut scene: Vec<[Vec3; 3]> = floor.to_vec();
    scene.extend(&cube);
    for backfaces in [Backfaces::Count, Backfaces::Ignore] {
        let o = RayOptions {
            backfaces,
            ..opts(64)
        };
        let run_at = |x: Vec3, n: Vec3, size: f32| {
            let buf = uniform_buffer(4, 4, x, n);
            occlusion_fraction(&buf, &scene, &o, Delta::INFINITE, size, &|_, _| {})
        };
        // The floor under the cube.
        let under = run_at(vec3(0.1, -0.2, 0.0), Vec3::Z, 10.0);
        assert!(
            under.iter().all(|&v| v == 1.0),
            "{backfaces:?} under: {under:?}"
        );
        // The cube's bottom face, looking down at the floor.
        let bottom = run_at(vec3(0.1, -0.2, 0.0), -Vec3::Z, 1.7);
        assert!(
            bottom.iter().all(|&v| v == 1.0),
            "{backfaces:?} bottom: {bottom:?}"
        );
        // Beside the cube: the cube blocks part of the sky, not all of it.
        let beside = run_at(vec3(0.7, 0.0, 0.0), Vec3::Z, 10.0);
        assert!(
            beside.iter().all(|&v| v > 0.05 && v < 0.6),
            "{backfaces:?} beside: {beside:?}"
        );
        // The cube's top: open sky.
        let top = run_at(vec3(0.0, 0.0, 1.0), Vec3::Z, 1.7);
        assert!(top.iter().all(|&v| v == 0.0), "{backfaces:?} top: {top:?}");
    }
}

/// A ray with a negative-zero direction component (straight down, −Z) meets
/// what the same ray with +0.0 meets: obvhs' traversal missed every box for it.
#[test]
fn negative_zero_directions_hit() {
    let below = Scene::new(&square(0.5, 0.0, vec3(0.0, 0.0, 5.0)));
    let o = vec3(0.1, -0.2, 2.0);
    assert!(below.any_hit(o, -Vec3::Z, 3.0, Sides::Both));
    assert!(below.any_hit(o, vec3(0.0, 0.0, -1.0), 3.0, Sides::Both));
    assert!(
        !below.any_hit(o, -Vec3::Z, 1.0, Sides::Both),
        "beyond t_max"
    );
}

/// A face nearer than the ray offset (1e-4 of the object's size) in front
/// of a texel covers it: the rays start half-way to it, not past it. The
/// lantern had texels 0.002 under a face, with the offset at 0.003, that
/// read open. Counted from its back with `--backfaces count`; from its
/// front with either rule; not from its back with `--backfaces ignore`.
/// At every scale: in a scene of size 1 or 0.01 the face lies within 1e-4
/// of the ray's origin, where obvhs' box test skips boxes unless the BVH is
/// scaled ([`super::bvh_scale`]; without it sizes 1 and 0.01 read 0).
#[test]
fn a_face_nearer_than_the_offset_covers_the_texel() {
    // Off the squares' shared diagonal, which a ray along the normal from
    // the origin would meet exactly on an edge.
    let buf = uniform_buffer(8, 8, vec3(0.1, 0.3, 0.0), Vec3::Z);
    for size in [100.0, 1.0, 0.01] {
        let h = 0.5e-4 * size; // half the offset
        let back = square(1.0, h, vec3(0.0, 0.0, 1.0));
        let front = square(1.0, h, Vec3::ZERO);
        let with = |backfaces| RayOptions {
            rays: 64,
            backfaces,
            ..Default::default()
        };
        let count = with(Backfaces::Count);
        let ignore = with(Backfaces::Ignore);
        let run = |occ: &[[Vec3; 3]], opts: &RayOptions| {
            occlusion_fraction(&buf, occ, opts, Delta::INFINITE, size, &|_, _| {})
        };
        // a/h ≥ 200 from the new origin: the square's form factor is 1 to
        // within 1e-4.
        let at = |what: &str| format!("{what}, size {size}");
        check(&at("back, count"), &run(&back, &count), 1.0, 64, 1e-4);
        check(&at("front, count"), &run(&front, &count), 1.0, 64, 1e-4);
        check(&at("front, ignore"), &run(&front, &ignore), 1.0, 64, 1e-4);
        check(&at("back, ignore"), &run(&back, &ignore), 0.0, 64, 0.0);
    }
}

/// The BVH's scale is a power of two for scenes of every size a triangle
/// can have and stay usable (half-sides 1e-8, 1 and 1e9; smaller or larger
/// ones are degenerate in f32 and dropped), and far from the origin; the
/// scaled BVH finds the square under a point above it and misses beside it.
#[test]
fn bvh_scale_is_exact_at_every_size() {
    for (a, shift) in [(1e-8f32, 0.0f32), (1.0, 0.0), (1e9, 0.0), (1.0, 1e6)] {
        let occ: Vec<[Vec3; 3]> = square(a, 0.0, Vec3::Z)
            .into_iter()
            .map(|t| t.map(|p| p + Vec3::X * shift))
            .collect();
        let tris: Vec<Tri> = occ
            .iter()
            .map(|&[p0, p1, p2]| Tri {
                p0,
                e1: p1 - p0,
                e2: p2 - p0,
                probed: true,
                source: 0,
            })
            .collect();
        assert!(tris.iter().all(|t| !t.degenerate()), "half-side {a}");
        let s = bvh_scale(&tris);
        assert!(s.is_finite() && s > 0.0, "half-side {a}: scale {s}");
        assert_eq!(s.log2().fract(), 0.0, "a power of two: {s}");
        let extent = 2.0 * a * s;
        assert!((5e5..=2.1e6).contains(&extent), "half-side {a}: {extent}");
        let scene = Scene::new(&occ);
        let above = Vec3::new(shift + 0.1 * a, 0.2 * a, 0.5 * a);
        assert!(
            scene.any_hit(above, -Vec3::Z, a, Sides::Both),
            "half-side {a}"
        );
        let beside = above + Vec3::X * (2.0 * a);
        assert!(
            !scene.any_hit(beside, -Vec3::Z, a, Sides::Both),
            "half-side {a}"
        );
    }
}
