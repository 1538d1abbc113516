//! Tests of [`super::resolve`]: the stacked squares of spec T14, a partial
//! overlap against many rays, a lone occluder solved with no ray, the contact
//! probe where the bracket closed, and two runs that agree bit for bit.

use super::*;
use crate::stages::evaluate::exact::MAX_REGIONS;
use crate::stages::evaluate::raytrace::{occlusion_fraction, Backfaces, RayOptions};
use aobake_shaders::{reference::aov_occlusion, AoParams};
use glam::{vec3, Vec3};

/// A row of `w` covered texels on the floor z = 0, facing +z, at x from
/// −`span` to `span`.
fn floor_row(w: usize, span: f32) -> TexelBuffer {
    let position = (0..w)
        .map(|i| vec3(span * (2.0 * (i as f32 + 0.5) / w as f32 - 1.0), 0.1, 0.0))
        .collect();
    TexelBuffer {
        width: w,
        height: 1,
        position,
        normal: vec![Vec3::Z; w],
        covered: vec![true; w],
    }
}

/// The square of half-side `a` centred at (`cx`, 0, `h`), facing the floor.
fn square(a: f32, cx: f32, h: f32) -> [[Vec3; 3]; 2] {
    let c = [
        vec3(cx - a, -a, h),
        vec3(cx - a, a, h),
        vec3(cx + a, a, h),
        vec3(cx + a, -a, h),
    ];
    [[c[0], c[1], c[2]], [c[0], c[2], c[3]]]
}

/// Per texel, the sum of the terms of `tris` at δ = ∞ (both falloffs agree there).
fn sums(g: &TexelBuffer, tris: &[[Vec3; 3]], params: AoParams) -> Vec<f32> {
    (0..g.width)
        .map(|k| {
            let (x, n) = (g.position[k], g.normal[k]);
            tris.iter()
                .map(|t| aov_occlusion(x, n, t[0], t[1], t[2], params))
                .sum()
        })
        .collect()
}

fn no_progress(_: u64, _: u64) {}

/// [`resolve`] with the default rays, one-sided, no dense tile, δ = ∞ and
/// an object size of 3.
fn resolve_default(
    g: &TexelBuffer,
    occluders: (&[[Vec3; 3]], usize),
    sums: (&[f32], &[f32]),
) -> Resolved {
    resolve(
        g,
        occluders,
        sums,
        UnionRays::default(),
        Backfaces::Ignore,
        &RayTiles::default(),
        Delta::INFINITE,
        3.0,
        &no_progress,
    )
}

/// T14: the lower square hides the upper one from every texel under it, so
/// the union is the lower square's term (0.5546 at the centre), not the sum
/// (0.7936).
#[test]
fn stacked_squares_t14() {
    let g = floor_row(16, 0.5);
    let (lower, upper) = (square(1.0, 0.0, 1.0), square(1.0, 0.0, 2.0));
    let all: Vec<[Vec3; 3]> = lower.iter().chain(&upper).copied().collect();
    let params = AoParams::for_scene(3.0, None);
    let (sum, truth) = (sums(&g, &all, params), sums(&g, &lower, params));
    let (mut worst64, mut worst1k) = (0.0f32, 0.0f32);
    for (rays, worst) in [(64, &mut worst64), (1024, &mut worst1k)] {
        let r = resolve(
            &g,
            (&all, usize::MAX),
            (&sum, &truth),
            UnionRays {
                exact: 0,
                rays,
                seed: 7,
                dense: 0,
                planes: 0,
                exact_first: false,
            },
            Backfaces::Ignore,
            &RayTiles::default(),
            Delta::INFINITE,
            3.0,
            &no_progress,
        );
        assert_eq!(r.traced, 16, "every texel's bracket is open");
        for k in 0..16 {
            assert!(sum[k] - truth[k] > 0.2, "the sum over-occludes at {k}");
            *worst = worst.max((r.occlusion[k] - truth[k]).abs());
        }
    }
    eprintln!("T14 union: worst error {worst64:.4} at 64 rays, {worst1k:.4} at 1024");
    assert!(worst64 < 0.012, "64 rays: {worst64}");
    assert!(worst1k < 0.005, "1024 rays: {worst1k}");
    // At the centre: the spec's T14 values (the sum 0.7936, the truth 0.5546
    // by Monte Carlo), the truth being the lower square's term.
    let mut centre = floor_row(1, 0.0);
    centre.position[0] = Vec3::ZERO;
    let (s, l) = (sums(&centre, &all, params), sums(&centre, &lower, params));
    let r = resolve(
        &centre,
        (&all, usize::MAX),
        (&s, &l),
        UnionRays {
            exact: 0,
            rays: 512,
            seed: 1,
            dense: 0,
            planes: 0,
            exact_first: false,
        },
        Backfaces::Ignore,
        &RayTiles::default(),
        Delta::INFINITE,
        3.0,
        &no_progress,
    );
    eprintln!(
        "T14 centre: sum {}, lower {}, union {}",
        s[0], l[0], r.occlusion[0]
    );
    assert!((s[0] - 0.7936).abs() < 0.001, "sum {}", s[0]);
    assert!((l[0] - 0.5546).abs() < 0.002, "lower {}", l[0]);
    assert!(
        (r.occlusion[0] - l[0]).abs() < 0.001,
        "union {}",
        r.occlusion[0]
    );
}

/// Two squares that overlap in part (the upper one shifted sideways): the
/// union against 16384 rays of the ray tracer on the same texels.
#[test]
fn partial_overlap_matches_rays() {
    partial_overlap_matches_rays_with(0, false);
    partial_overlap_matches_rays_with(MAX_REGIONS as u32, false);
    partial_overlap_matches_rays_with(MAX_REGIONS as u32, true);
}

/// [`partial_overlap_matches_rays`] with the union's rays (`exact` 0) or
/// the exact union, after the first look or before it (`exact_first`).
fn partial_overlap_matches_rays_with(exact: u32, exact_first: bool) {
    let g = floor_row(12, 1.0);
    let (lower, upper) = (square(0.6, -0.3, 0.8), square(0.7, 0.6, 1.4));
    let all: Vec<[Vec3; 3]> = lower.iter().chain(&upper).copied().collect();
    let params = AoParams::for_scene(3.0, None);
    let sum = sums(&g, &all, params);
    let largest: Vec<f32> = sums(&g, &lower, params)
        .iter()
        .zip(sums(&g, &upper, params))
        .map(|(a, b)| a.max(b))
        .collect();
    let r = resolve(
        &g,
        (&all, usize::MAX),
        (&sum, &largest),
        UnionRays {
            exact,
            rays: 256,
            seed: 3,
            dense: 0,
            planes: 0,
            exact_first,
        },
        Backfaces::Ignore,
        &RayTiles::default(),
        Delta::INFINITE,
        3.0,
        &no_progress,
    );
    let rays = RayOptions {
        rays: 16384,
        backfaces: Backfaces::Ignore,
        seed: 11,
    };
    let reference = occlusion_fraction(&g, &all, &rays, Delta::INFINITE, 3.0, &no_progress);
    let mut worst = 0.0f32;
    for k in 0..g.width {
        worst = worst.max((r.occlusion[k] - reference[k]).abs());
    }
    let gap = (0..g.width)
        .map(|k| sum[k] - reference[k])
        .fold(0.0, f32::max);
    eprintln!("partial overlap (exact {exact}, first {exact_first}): worst {worst:.4}, the sum's worst excess {gap:.4}");
    assert!(gap > 0.05, "the scene must overlap: {gap}");
    match (exact, exact_first) {
        (0, _) => assert_eq!((r.exact, r.traced), (0, 12)),
        // Every texel sees 4 triangles: no ray at all.
        (_, true) => assert_eq!((r.exact, r.traced), (12, 0)),
        // One texel's first look sees no overlap: it keeps its sum.
        (_, false) => assert_eq!((r.exact, r.traced), (11, 1)),
    }
    assert!(worst < 0.01, "union vs rays: {worst}");
}

/// A lone square: its sum is its group's, so no ray is cast and the result
/// is the sum itself, bit for bit.
#[test]
fn lone_occluder_takes_no_ray() {
    let g = floor_row(8, 0.5);
    let tris = square(1.0, 0.0, 1.0);
    let sum = sums(&g, &tris, AoParams::for_scene(3.0, None));
    let r = resolve_default(&g, (&tris, usize::MAX), (&sum, &sum));
    assert_eq!(r.traced, 0);
    assert_eq!(r.occlusion, sum);
}

/// A texel touching a triangle that faces it is occluded, as in the ray
/// tracer, even where the bracket closed and no other ray is cast.
#[test]
fn contact_applies_where_the_bracket_closed() {
    let g = floor_row(8, 0.5);
    let closed = vec![0.3; 8];
    // On the floor, facing it: occluded. Lifted off it by more than the
    // probe's reach: the sums stand.
    for (height, expected) in [(0.0, vec![1.0; 8]), (0.01, closed.clone())] {
        let r = resolve_default(
            &g,
            (&square(1.0, 0.0, height), usize::MAX),
            (&closed, &closed),
        );
        assert_eq!(r.traced, 0);
        assert_eq!(r.occlusion, expected, "square at {height}");
    }
}

/// The same inputs give the same map bit for bit; another seed another one;
/// uncovered texels stay −1.
#[test]
fn deterministic() {
    let mut g = floor_row(32, 0.9);
    g.covered[5] = false;
    let (lower, upper) = (square(1.0, 0.0, 1.0), square(1.0, 0.2, 1.5));
    let all: Vec<[Vec3; 3]> = lower.iter().chain(&upper).copied().collect();
    let params = AoParams::for_scene(3.0, None);
    let mut sum = sums(&g, &all, params);
    sum[5] = -1.0;
    let largest = sums(&g, &lower, params);
    let run = |seed| {
        resolve(
            &g,
            (&all, usize::MAX),
            (&sum, &largest),
            UnionRays {
                exact: 0,
                rays: 64,
                seed,
                dense: 0,
                planes: 0,
                exact_first: false,
            },
            Backfaces::Ignore,
            &RayTiles::default(),
            Delta::INFINITE,
            3.0,
            &no_progress,
        )
    };
    let (a, b, c) = (run(0), run(0), run(1));
    assert_eq!(
        a.occlusion.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        b.occlusion.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    assert_ne!(a.occlusion, c.occlusion);
    assert_eq!(a.occlusion[5], -1.0);
    assert_eq!(a.traced, 31);
}

/// The square of [`square`] flipped: facing up, away from the floor, so the
/// floor sees its back.
fn square_up(a: f32, cx: f32, h: f32) -> [[Vec3; 3]; 2] {
    square(a, cx, h).map(|[p0, p1, p2]| [p0, p2, p1])
}

/// A texel of a dense tile is traced, not summed: exactly the ray tracer's
/// estimate with [`UnionRays::dense`] rays, the same seed and the same
/// sides (a square seen from behind blocks with `--backfaces count` only),
/// whatever its sum says, while a texel outside the tile keeps its exact sum.
#[test]
fn dense_tiles_take_plain_rays() {
    for backfaces in [Backfaces::Ignore, Backfaces::Count] {
        dense_tiles_take_plain_rays_with(backfaces);
    }
}

fn dense_tiles_take_plain_rays_with(backfaces: Backfaces) {
    let g = {
        let mut g = floor_row(16, 1.5);
        g.width = 8;
        g.height = 2;
        g
    };
    let tris: Vec<[Vec3; 3]> = square(1.0, 0.0, 1.0)
        .into_iter()
        .chain(square(0.5, 0.8, 0.5))
        .chain(square_up(1.0, -1.2, 0.3))
        .collect();
    let sum = vec![0.25f32; 16];
    let largest = sum.clone();
    // 4-texel tiles, two per row: the first tile is traced.
    let ray_tiles = RayTiles {
        tile: 4,
        per_row: 2,
        traced: vec![true, false, false, false],
        sliced: Vec::new(),
    };
    let options = UnionRays {
        exact: 0,
        rays: 64,
        seed: 5,
        dense: 256,
        planes: 0,
        exact_first: false,
    };
    let r = resolve(
        &g,
        (&tris, usize::MAX),
        (&sum, &largest),
        options,
        backfaces,
        &ray_tiles,
        Delta::INFINITE,
        3.0,
        &no_progress,
    );
    let rays = RayOptions {
        rays: 256,
        seed: 5,
        backfaces,
    };
    let want = occlusion_fraction(&g, &tris, &rays, Delta::INFINITE, 3.0, &no_progress);
    let front = RayOptions {
        backfaces: Backfaces::Ignore,
        ..rays
    };
    let front = occlusion_fraction(&g, &tris, &front, Delta::INFINITE, 3.0, &no_progress);
    if backfaces == Backfaces::Count {
        assert!(
            (0..4).any(|k| want[k] > front[k] + 0.05),
            "the flipped square blocks the tile from behind"
        );
    }
    assert_eq!(r.dense, 8, "the tile holds both rows' first four texels");
    assert_eq!(r.traced, 0, "the other texels' brackets are closed");
    for k in 0..16 {
        let in_tile = k % 8 < 4;
        match in_tile {
            true => assert_eq!(r.occlusion[k], want[k], "texel {k}"),
            false => assert_eq!(r.occlusion[k], 0.25, "texel {k} keeps its sum"),
        }
    }
    assert!(
        want[..4].iter().any(|&o| o > 0.3),
        "the squares occlude the tile"
    );
}

/// With `--backfaces count` a square seen from behind blocks the union's
/// rays as it blocks the ray tracer's, even where no flipped copy of it is
/// in the sum (a closed part's faces, seen from inside another): under the
/// T14 squares a larger square seen from behind hides them both, and the
/// union is that square's occlusion, not the squares' 0.5546.
#[test]
fn back_faces_block_the_union_rays() {
    back_faces_block_the_union_with(0);
    back_faces_block_the_union_with(MAX_REGIONS as u32);
}

/// [`back_faces_block_the_union_rays`] with the union's rays (`exact` 0) or
/// the exact union, which takes each original from the side facing the texel.
fn back_faces_block_the_union_with(exact: u32) {
    let g = floor_row(8, 0.3);
    let (lower, upper) = (square(1.0, 0.0, 1.0), square(1.0, 0.0, 2.0));
    let front: Vec<[Vec3; 3]> = lower.iter().chain(&upper).copied().collect();
    let all: Vec<[Vec3; 3]> = front
        .iter()
        .copied()
        .chain(square_up(2.0, 0.0, 0.5))
        .collect();
    let params = AoParams::for_scene(3.0, None);
    // The sum and the largest group of the one-sided occluders, as the
    // analytic pass gives them when the flipped square has no copy.
    let (sum, largest) = (sums(&g, &front, params), sums(&g, &lower, params));
    let r = resolve(
        &g,
        (&all, all.len()),
        (&sum, &largest),
        UnionRays {
            exact,
            rays: 256,
            seed: 11,
            dense: 0,
            planes: 0,
            exact_first: false,
        },
        Backfaces::Count,
        &RayTiles::default(),
        Delta::INFINITE,
        3.0,
        &no_progress,
    );
    let rays = RayOptions {
        rays: 4096,
        seed: 3,
        backfaces: Backfaces::Count,
    };
    let want = occlusion_fraction(&g, &all, &rays, Delta::INFINITE, 3.0, &no_progress);
    for k in 0..8 {
        assert!(
            want[k] > largest[k] + 0.1,
            "the flipped square hides more at {k}"
        );
        let err = (r.occlusion[k] - want[k]).abs();
        assert!(err < 0.01, "texel {k}: {} vs {}", r.occlusion[k], want[k]);
    }
}

/// [`resolve`] two-sided, with the default rays, δ = ∞ and an object size of
/// 3 (ray offset 3e-4), of sums the analytic pass left at 0 with its bracket
/// closed.
fn resolve_closed_two_sided(g: &TexelBuffer, tris: &[[Vec3; 3]], backfaces: Backfaces) -> Resolved {
    let zero = vec![0.0; g.width];
    resolve(
        g,
        (tris, tris.len()),
        (&zero, &zero),
        UnionRays::default(),
        backfaces,
        &RayTiles::default(),
        Delta::INFINITE,
        3.0,
        &no_progress,
    )
}

/// A duplicate layer of the receiver's surface a hair above it (1e-5, under
/// the ray offset 3e-4, facing the same way: a z-fighting copy of the
/// surface, as on the lantern's chain): the rays start under it and every
/// one meets its back, so the ray tracer reads the texel covered, while the
/// analytic term, offset below the tangent plane, sees nothing and closes
/// the bracket at 0. The texel takes rays and reads covered too; with
/// `--backfaces ignore` the layer's back blocks nothing and the sum stands.
#[test]
fn a_layer_over_the_texel_within_the_offset_covers_it() {
    let g = floor_row(8, 0.5);
    let layer = square_up(1.0, 0.0, 1e-5);
    let r = resolve_closed_two_sided(&g, &layer, Backfaces::Count);
    let rays = RayOptions {
        rays: 256,
        seed: 0,
        backfaces: Backfaces::Count,
    };
    let want = occlusion_fraction(&g, &layer, &rays, Delta::INFINITE, 3.0, &no_progress);
    assert_eq!(want, vec![1.0; 8], "the ray tracer");
    assert_eq!(r.occlusion, vec![1.0; 8]);
    assert_eq!(r.traced, 8);
    let r = resolve_closed_two_sided(&g, &layer, Backfaces::Ignore);
    assert_eq!((r.occlusion, r.traced), (vec![0.0; 8], 0));
}

/// One-sided (`--backfaces ignore`), a flipped copy's front side blocks
/// where its original's back does not, so the union keeps the copies in its
/// scene even where it leaves them out two-sided (no first look): a square
/// facing away from the floor, with its copy, occludes a dense tile as the
/// ray tracer sees the copy alone; two-sided the original blocks the same.
#[test]
fn one_sided_the_copies_block() {
    let g = floor_row(4, 0.5);
    let original = square_up(1.0, 0.0, 1.0);
    let copy = square(1.0, 0.0, 1.0);
    let tris: Vec<[Vec3; 3]> = original.into_iter().chain(copy).collect();
    let sum = vec![0.25f32; 4];
    let ray_tiles = RayTiles {
        tile: 4,
        per_row: 1,
        traced: vec![true],
        sliced: Vec::new(),
    };
    let options = UnionRays {
        dense: 256,
        seed: 3,
        ..UnionRays::default()
    };
    assert!(options.planes > 0 && options.exact_first, "no first look");
    for backfaces in [Backfaces::Ignore, Backfaces::Count] {
        let r = resolve(
            &g,
            (&tris, 2),
            (&sum, &sum),
            options,
            backfaces,
            &ray_tiles,
            Delta::INFINITE,
            3.0,
            &no_progress,
        );
        let rays = RayOptions {
            rays: 256,
            seed: 3,
            backfaces: Backfaces::Ignore,
        };
        let want = occlusion_fraction(&g, &copy, &rays, Delta::INFINITE, 3.0, &no_progress);
        assert_eq!(r.dense, 4);
        assert_eq!(r.occlusion, want, "{backfaces:?}");
        assert!(want.iter().all(|&o| o > 0.3), "{want:?}");
    }
}
