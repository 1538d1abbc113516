//! Overlap resolved, not summed: the union of the occluders a texel sees,
//! exact wherever the analytic terms prove it, with stratified rays only for
//! the part the sum counts twice.
//!
//! Why: the analytic sum S = Σᵢ Fᵢ adds each occluder's cosine-weighted solid
//! angle, so an occluder hidden behind another counts again (spec T14: two
//! stacked squares sum to 0.794, the truth is 0.555). The occlusion users
//! compare against is the measure of the union, O = (1/π)∫ [k(ω) ≥ 1] cos θ dω,
//! where k(ω) is the number of occluders the direction ω meets within δ. The
//! sum is S = (1/π)∫ k(ω) cos θ dω, so
//!
//!   O = S − (1/π)∫ (k(ω) − 1)₊ cos θ dω = S − D,
//!
//! and only the double count D needs rays. D is zero wherever no two
//! occluders overlap as seen from the texel, and there its estimate is zero
//! too, with no noise: every ray meets at most one occluder. Where occluders
//! do overlap, the noise is that of D alone, over the overlapping part of the
//! hemisphere, not that of the whole occlusion.
//!
//! Which texels need rays: the analytic pass also gives L, the largest sum
//! over one disjoint group of triangles (no two of which can hide one another,
//! [`super::overlap`]). L is exact for its group, so L ≤ O ≤ min(1, S). Where
//! S − L ≤ [`EXACT_GAP`] (a lone occluder, a room seen from inside, a convex
//! solid of one group, or L ≥ 1) the bracket already pins O, and no ray is
//! cast: those texels are solved analytically. Elsewhere, where at most
//! [`UnionRays::exact`] triangles have a region (directions whose ray meets
//! them within δ), the union of those regions is computed in closed form
//! ([`super::exact`]) before any ray (with [`UnionRays::exact_first`], the
//! default); where no two of those regions can overlap
//! ([`super::exact::apart`]) it is their sum, the closed-form terms at the
//! ray origin (on sample-room 87% of such texels). Elsewhere, by default,
//! the texel takes [`UnionRays::planes`] slices ([`super::slices`]):
//! planes through its normal, each integrated
//! exactly in elevation, stratified only in azimuth, which measure O itself
//! (the ray tracer's blocking rule) with far less noise than rays of the
//! same cost (suzanne at 256²: RMSE 0.0013 against the rays' 0.0034 below,
//! in a third of the time). With `planes` 0 (the rays of earlier versions),
//! each texel traces
//! [`UnionRays::rays`] cosine-weighted rays from the ray tracer's shifted
//! Hammersley set (deterministic per texel, so two runs agree bit for bit)
//! and counts every front face k each meets within δ, and whether it is
//! blocked (v). If none meets two and each is blocked exactly when it meets
//! one, D is taken as 0 and the texel keeps S (64 rays miss overlaps of
//! small measure, a silhouette fold; the exact union first does not).
//! Otherwise, without `exact_first`, the exact union where the texel sees
//! few triangles, with no ray and no noise: the expectation of the rays
//! themselves. Where the texel sees more, a new set
//! [`REFINE`] times larger measures the union with S as a control variate:
//! mean(v) + c·(S − mean(k)), c = Cov/Var from the same rays. With c = 1
//! that is S less the mean double count, exact where nothing overlaps; where
//! layers cover the same directions again and again c falls toward 0, plain
//! ray tracing, whose indicator hardly varies there.
//!
//! The count k sees front faces only, AOV's one-sided rule, so that it
//! describes the sum's occluders (with `--backfaces count` those hold
//! flipped copies of the open parts, [`super::sides`]), and E\[k\] = S. The
//! indicator v is the ray tracer's own: with `--backfaces count` any
//! original triangle blocks, front or back, copies aside. The two differ
//! where a texel sees a back face that has no copy, inside a closed part
//! that another passes through (Suzanne's eyes in its head, parts of
//! DamagedHelmet: 10 and 117 texels that carried most of their error). The
//! estimate stays unbiased for any v, since E\[k\] = S; dense tiles block as v.
//!
//! The first look can miss a small overlap (a region of measure 0.03 escapes
//! 64 stratified rays now and then); such a texel keeps S, too dark by that
//! measure.
//!
//! Dense tiles: where the plan found a tile's texels each meeting more
//! occluders than [`UnionRays::dense`] rays cost ([`crate::stages::plan::RayTiles`]),
//! the sum was not computed there, and each covered texel of the tile traces
//! `dense` rays of the same set, any hit on a front face within δ blocking:
//! ray tracing of the same quantity, stratified, with no control variate,
//! but only in the band under the texel's open cap ([`super::cap`]: the
//! steep directions no occluder within δ reaches), with as many fewer rays
//! as the band is a smaller share (stanford-dragon-100k at 256²: 288 a
//! texel on average instead of 512).
//! Tiles whose texels each meet more occluders than the slices cost, but no
//! more than the rays do ([`crate::stages::plan::RayTiles::sliced`]), take
//! the slices in the same way: the sum there cost more than they do
//! (sample-room at 256²: the occlusion stage 8.1 → 3.4 s). But the count
//! only starts that choice: a block of 4 × 4 such tiles takes the rays
//! instead where two of its texels do 1.2× less work traced than sliced,
//! by counts of that work ([`super::choose`]; the lantern at 256², plan and
//! evaluate: 2.78–2.84 → 2.12–2.13 s).
//!
//! The rays start where the ray tracer's do (offset 1e-4 of the object's
//! size along the normal, or half-way to a face nearer than that:
//! [`Scene::ray_origin`]) and use its contact probe: a texel touching a
//! triangle that faces it is fully occluded, as in `--method raytrace`.
//! The probe (one short ray) runs on every covered texel, those the bracket
//! solved too, so that a texel touching a facing triangle is occluded
//! whether or not its bracket closed. So does the ray origin's (one more):
//! a texel under a face nearer than the offset (a duplicate layer of its
//! surface a hair above it, facing the same way) is covered for the rays
//! while the analytic terms, whose offset moves that face under the
//! tangent plane, see nothing; such a texel takes the dense tiles' plain
//! rays whatever its bracket says.

use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

use glam::Vec3;

use super::cap::{band_rays, set_sizes, HALVING};
use super::choose::Sampler;
use super::exact::{apart, union_form_factor, Region, MAX_REGIONS};
use super::moments::Moments;
use super::raytrace::{ray_offset, Backfaces, Scene};
use super::sampling::{coherent_points, directions_at, directions_in_band, texel_frame};
use super::wide::PACKET;
use crate::distance::Delta;
use crate::stages::gbuffer::TexelBuffer;
use crate::stages::plan::RayTiles;
use aobake_shaders::{hardcut::aov_hardcut_occlusion, AoParams};

/// Largest S − L (occlusion units) at which a texel is taken as solved by the
/// analytic bracket: its sum is then within this of the union.
pub const EXACT_GAP: f32 = 1e-4;

/// How many times [`UnionRays::rays`] a texel traces once its first rays
/// have found occluders that overlap.
pub const REFINE: u32 = 8;

/// How the union is resolved where occluders may overlap (the exact union
/// where a texel sees few triangles, else slices, or with `planes` 0 a
/// first look by rays and more rays), and the rays of dense tiles.
/// Default: the exact union up to [`MAX_REGIONS`] regions, else 16 slices,
/// 512 rays in dense tiles, seed 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnionRays {
    /// Most regions (triangles a ray of the texel can meet within δ) that
    /// the exact union of a texel whose first look found an overlap joins
    /// ([`super::exact`]); a texel that sees more takes the refined rays.
    /// 0: rays only. Default [`MAX_REGIONS`] (48): on suzanne at 256², 96
    /// took 14% longer for an RMSE 1e-5 lower.
    pub exact: u32,
    /// Cosine-weighted rays per texel whose bracket is open, a first look
    /// (≥ 1; 0 is treated as 1). Where one of them meets two occluders, the
    /// texel traces a new set of [`REFINE`] × `rays` rays, whose estimate of
    /// the double count D has a standard error of at most sqrt(D/(8·rays))
    /// for D ≤ 1 (stratification keeps it near a quarter of that).
    pub rays: u32,
    /// Whether a texel whose bracket is open and that sees at most `exact`
    /// triangles takes their exact union directly, with no first look.
    /// Default true. False: the first look's `rays` decide, and the exact
    /// union runs only where they find an overlap (faster, but 64 rays miss
    /// overlaps of small measure, the two faces of a silhouette edge, and
    /// such a texel keeps the sum: on the lantern at 256² RMSE 0.0040
    /// against 0.0038, docs/accuracy.md).
    pub exact_first: bool,
    /// Seed of the per-texel ray sets.
    pub seed: u64,
    /// Rays per texel of a tile traced instead of summed (over the whole
    /// hemisphere: a texel whose open cap leaves a band of a smaller share
    /// traces fewer, [`super::cap::band_rays`]), and the cost that chooses
    /// those tiles (0: the sum everywhere). Default 512, the refined set's
    /// count ([`REFINE`] × 64), whose stratified estimate on dragon-100k at
    /// 256² came within RMSE 0.0035 of 4096 rays.
    pub dense: u32,
    /// Slices ([`super::slices`]) per texel where the exact union does not
    /// apply (a texel whose bracket is open and that sees more than `exact`
    /// triangles), instead of the first look and the refined rays (with
    /// `exact_first` false, instead of the refined rays only, after the
    /// first look), and in the tiles the plan gives slices
    /// ([`RayTiles::sliced`]). 0: rays
    /// there, and no slice tiles. Default [`PLANES`] (16): on suzanne,
    /// Duck and the lantern at 256² their RMSE against 4096 rays was
    /// 0.0013 / 0.0012 / 0.0028 against the rays' 0.0034 / 0.0018 / 0.0038.
    pub planes: u32,
}

/// Default slices per texel ([`UnionRays::planes`]).
pub const PLANES: u32 = 16;

impl Default for UnionRays {
    fn default() -> Self {
        UnionRays {
            exact: MAX_REGIONS as u32,
            exact_first: true,
            rays: 64,
            seed: 0,
            dense: 512,
            planes: PLANES,
        }
    }
}

/// Per texel occlusion in [0, 1] (−1 where uncovered) and how many texels
/// took rays.
#[derive(Clone, Debug, PartialEq)]
pub struct Resolved {
    /// Occlusion per texel, the union of the occluders' projections.
    pub occlusion: Vec<f32>,
    /// Covered texels whose bracket was open and whose union the exact
    /// union solved ([`super::exact`]).
    pub exact: u64,
    /// Covered texels whose bracket was open that took rays: the first
    /// look (the texel kept its sum where it found no overlap) and, where
    /// the exact union did not apply, the refined set.
    pub traced: u64,
    /// Covered texels of dense tiles, traced instead of summed.
    pub dense: u64,
}

/// Resolves the union from the unclamped sums `sum` (−1: uncovered) and the
/// largest disjoint-group sums `largest`, given as `(sum, largest)`, of an analytic evaluation over
/// `occluders` (world space, the same triangles; those from `copies_from` on
/// are flipped copies, [`super::sides`]), on the G-buffer `gbuffer`.
/// δ is measured from the offset ray origin. `progress(done_rows,
/// total_rows)` as rows finish (from worker threads).
///
/// # Panics
/// If `sum`, `largest` or a G-buffer plane does not hold `width * height` entries.
#[allow(clippy::too_many_arguments)]
pub fn resolve(
    gbuffer: &TexelBuffer,
    (occluders, copies_from): (&[[glam::Vec3; 3]], usize),
    (sum, largest): (&[f32], &[f32]),
    options: UnionRays,
    backfaces: Backfaces,
    ray_tiles: &RayTiles,
    delta: Delta,
    object_size: f32,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Resolved {
    let (w, h) = (gbuffer.width, gbuffer.height);
    assert_eq!(sum.len(), w * h, "sum length");
    assert_eq!(largest.len(), w * h, "largest length");
    assert_eq!(gbuffer.position.len(), w * h, "TexelBuffer.position length");
    assert_eq!(gbuffer.normal.len(), w * h, "TexelBuffer.normal length");
    let dense = |k: usize| sum[k] >= 0.0 && ray_tiles.texel(k % w.max(1), k / w.max(1));
    let open = |k: usize| {
        dense(k) || (sum[k] >= 0.0 && largest[k] < 1.0 && sum[k] - largest[k] > EXACT_GAP)
    };
    let mut occlusion: Vec<f32> = sum
        .iter()
        .map(|&s| if s < 0.0 { -1.0 } else { s.min(1.0) })
        .collect();
    // Texels whose bracket closed take no rays, but the contact probe (one
    // short ray) still applies to every covered texel: the quantity is the
    // ray tracer's, for which a texel touching a facing triangle is occluded.
    if w == 0 || occluders.is_empty() {
        return Resolved {
            occlusion,
            exact: 0,
            traced: 0,
            dense: 0,
        };
    }
    let two_sided = backfaces == Backfaces::Count;
    // Two-sided, every ray and slice is blocked by originals alone (either
    // side); the flipped copies count only in the first look's front hits,
    // which match the sum's occluders. Where no texel takes a first look,
    // the scene leaves them out: on the merged two-cylinder engine (open
    // parts, so every triangle has a copy) they were half the tree.
    let first_look = options.planes == 0 || !options.exact_first;
    let scene = match two_sided && !first_look {
        true => Scene::with_copies(&occluders[..copies_from.min(occluders.len())], copies_from),
        false => Scene::with_copies(occluders, copies_from),
    };
    let rays = options.rays.max(1);
    let t_max = delta.finite().unwrap_or(f32::INFINITY);
    let offset = ray_offset(object_size);
    let (done, traced, dense_texels) = (AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0));
    let exact_texels = AtomicU64::new(0);
    // The dense tiles' sets: `dense` rays, then halved down to a packet
    // (cap.rs: a texel whose band is a small share traces fewer).
    let dense_sets: Vec<Vec<(u32, u32)>> = set_sizes(options.dense.max(1), PACKET as u32)
        .map(coherent_points)
        .collect();
    let (look_order, refined_order) = (
        coherent_points(rays),
        coherent_points(rays.saturating_mul(REFINE)),
    );
    let occluder_set = Occluders::new(&scene, occluders, t_max, two_sided, object_size);
    // The tiles the plan slices: slices, or rays where two sample texels of
    // their block do less work traced (choose.rs).
    let sampler = Sampler {
        scene: &scene,
        gbuffer,
        sum,
        ray: (offset, t_max, two_sided),
        seed: options.seed,
        planes: options.planes,
        rays: options.dense.max(1),
        sets: &dense_sets,
    };
    let sliced = sampler.tiles(ray_tiles, (w, h));
    let sliced = |k: usize| ray_tiles.tile(k % w, k / w).is_some_and(|t| sliced[t]);
    occlusion
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(row, texels)| {
            if crate::cancel::requested() {
                return;
            }
            let (mut row_traced, mut row_dense, mut row_exact) = (0, 0, 0);
            let mut scratch = Scratch::default();
            let (mut dirs, mut each) = (Vec::new(), Vec::new());
            let mut spans = Vec::new();
            // The open cap's witness: the triangle highest over the last
            // dense texel of this row (cap.rs).
            let mut witness = None;
            for (col, o) in texels.iter_mut().enumerate() {
                let k = row * w + col;
                if sum[k] < 0.0 {
                    continue;
                }
                let (x, nrm) = (gbuffer.position[k], gbuffer.normal[k].normalize_or_zero());
                if !x.is_finite() || nrm == glam::Vec3::ZERO || scene.is_empty() {
                    continue;
                }
                let in_dense = dense(k);
                if scene.contact(x + offset * nrm, nrm, offset) {
                    match (open(k), in_dense) {
                        (false, _) => {}
                        (true, true) => row_dense += 1,
                        (true, false) => row_traced += 1,
                    }
                    *o = 1.0;
                    continue;
                }
                // Under a face nearer than the offset the rays see what the
                // sum cannot (a duplicate layer of the surface a hair above
                // it): its bracket says nothing, and only rays measure it.
                let (origin, below) = scene.ray_origin_below(x, nrm, offset, two_sided);
                if !open(k) && !below {
                    continue;
                }
                // Dense tiles, and closed-bracket texels under a face:
                // stratified rays (in the band under the open cap, cap.rs),
                // or slices in sliced tiles.
                if in_dense || !open(k) {
                    match in_dense {
                        true => row_dense += 1,
                        false => row_traced += 1,
                    }
                    let n = options.dense.max(1);
                    let frame = texel_frame(nrm, options.seed, k as u64);
                    if in_dense && sliced(k) {
                        *o = scene.sliced(
                            origin,
                            frame,
                            options.planes,
                            t_max,
                            two_sided,
                            &mut spans,
                        );
                        continue;
                    }
                    // Only the band under the open cap needs rays (cap.rs).
                    let band = match dense_sets.len() > 1 {
                        true => scene.band_from(origin, nrm, t_max, HALVING, &mut witness),
                        false => 1.0,
                    };
                    if band <= 0.0 {
                        *o = 0.0;
                        continue;
                    }
                    let traced = band_rays(n, band, PACKET as u32);
                    let set = &dense_sets[(n / traced).trailing_zeros() as usize];
                    directions_in_band(frame, set, band, &mut dirs);
                    let blocked = scene.blocked_count(origin, &dirs, t_max, two_sided);
                    *o = band * blocked as f32 / traced as f32;
                    continue;
                }
                // The exact union first, where the texel sees few triangles.
                let limit = options.exact as usize;
                let solve = |scratch: &Scratch| {
                    let u = union_form_factor(nrm, &scratch.regions) as f32;
                    u.clamp(largest[k].clamp(0.0, 1.0), 1.0)
                };
                let gathered = limit > 0
                    && options.exact_first
                    && occluder_set.gather(origin, nrm, limit, &mut scratch);
                if gathered {
                    row_exact += 1;
                    // No two of them can overlap: their union is the sum of
                    // their form factors, the sum's closed-form terms at the
                    // ray origin (P unmoved), without the contour's arcs.
                    *o = match !below && apart(&scratch.regions) {
                        true => occluder_set
                            .summed(origin, nrm, &scratch.tris)
                            .clamp(largest[k].clamp(0.0, 1.0), 1.0),
                        false => solve(&scratch),
                    };
                    continue;
                }
                let frame = texel_frame(nrm, options.seed, k as u64);
                // The exact union did not apply: slices, where they are on
                // (after the first look where that decides).
                if options.planes > 0 && options.exact_first {
                    row_traced += 1;
                    *o = scene.sliced(origin, frame, options.planes, t_max, two_sided, &mut spans);
                    continue;
                }
                // Every ray of the set `points` (coherent_points of its
                // count) into `each`: its front hits and whether it is blocked.
                let mut trace = |points: &[(u32, u32)], each: &mut Vec<(u32, bool)>| {
                    directions_at(frame, points, &mut dirs);
                    scene.front_hits_blocked_each(origin, &dirs, t_max, two_sided, each);
                };
                // A first look: where no ray meets two occluders, and every
                // ray is blocked exactly when it meets one, the texel keeps
                // its sum.
                trace(&look_order, &mut each);
                if each.iter().all(|&(k, v)| k <= 1 && v == (k == 1)) {
                    row_traced += 1;
                    continue;
                }
                // They overlap: their exact union, where the texel sees few
                // (and the gather was not already tried).
                if limit > 0
                    && !options.exact_first
                    && occluder_set.gather(origin, nrm, limit, &mut scratch)
                {
                    row_exact += 1;
                    *o = solve(&scratch);
                    continue;
                }
                // Else a set REFINE times larger (the first is not reused:
                // one stratified set keeps its strata) measures the union
                // with the sum as control variate.
                row_traced += 1;
                if options.planes > 0 {
                    *o = scene.sliced(origin, frame, options.planes, t_max, two_sided, &mut spans);
                    continue;
                }
                let mut m = Moments::default();
                trace(&refined_order, &mut each);
                each.iter().for_each(|&(k, v)| m.add(k, v));
                *o = m.union(sum[k]).clamp(largest[k].clamp(0.0, 1.0), 1.0);
            }
            traced.fetch_add(row_traced, Ordering::Relaxed);
            exact_texels.fetch_add(row_exact, Ordering::Relaxed);
            dense_texels.fetch_add(row_dense, Ordering::Relaxed);
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(d, h as u64);
        });
    Resolved {
        occlusion,
        exact: exact_texels.into_inner(),
        traced: traced.into_inner(),
        dense: dense_texels.into_inner(),
    }
}

/// Most triangles near a texel (their boxes meeting the box about the
/// δ-ball) that the exact union looks at before leaving the texel to rays.
const MAX_CANDIDATES: usize = 384;

/// What the exact union reads: the scene's BVH, its triangles, δ (world
/// units, infinite for δ = ∞) and which sides block.
struct Occluders<'a> {
    scene: &'a Scene,
    occluders: &'a [[Vec3; 3]],
    t_max: f32,
    two_sided: bool,
    /// The hard-cut term's parameters at this δ, with no offset.
    params: AoParams,
}

/// One worker's buffers for [`Occluders::gather`].
#[derive(Default)]
struct Scratch {
    regions: Vec<Region>,
    /// The occluder each region is of.
    tris: Vec<u32>,
}

impl<'a> Occluders<'a> {
    /// Gathers into `scratch.regions` the regions seen from the ray origin
    /// `x` (unit normal `n`) of the original triangles near it, as the
    /// union's rays see them (flipped copies are the sum's device and add
    /// nothing): false where more than [`MAX_CANDIDATES`] triangles lie near
    /// or more than `limit` contribute.
    fn gather(&self, x: Vec3, n: Vec3, limit: usize, scratch: &mut Scratch) -> bool {
        let (regions, tris) = (&mut scratch.regions, &mut scratch.tris);
        regions.clear();
        tris.clear();
        let reach = Vec3::splat(self.t_max);
        let (t_max, two_sided) = (self.t_max, self.two_sided);
        // A cheap, conservative first cut of what `Region::new` rejects: a
        // triangle wholly below the tangent plane, facing away, or whose
        // plane lies farther than δ (margins of 1e-4 of the distances).
        let delta = t_max.is_finite().then_some(t_max);
        let slack = 1e-4 * (x.abs().max_element() + delta.unwrap_or(0.0));
        let keep = |[p0, e1, e2]: [Vec3; 3]| {
            let r = p0 - x;
            let above = n.dot(r).max(n.dot(r + e1)).max(n.dot(r + e2));
            let e = e1.cross(e2);
            // |e| times x's height over the plane (front side positive).
            let h = -e.dot(r);
            let within = |d: f32| h * h <= (1.0001 * d * d + slack * slack) * e.length_squared();
            above > -slack && (two_sided || h > -slack * e.length()) && delta.is_none_or(within)
        };
        let inv_delta = match self.t_max.is_finite() {
            true => 1.0 / self.t_max,
            false => 0.0,
        };
        // Each candidate's region as the walk finds it, so that a texel
        // that sees more than `limit` stops there: most texels that try
        // the exact union on a dense mesh do, and the walk to a full list
        // of candidates was most of their cost.
        self.scene
            .originals_in_box(x - reach, x + reach, MAX_CANDIDATES, keep, |c| {
                let t = self.occluders[c as usize];
                match Region::new(x, n, t, inv_delta, self.two_sided) {
                    Some(_) if regions.len() == limit => false,
                    Some(region) => {
                        regions.push(region);
                        tris.push(c);
                        true
                    }
                    None => true,
                }
            })
    }

    /// The occluders `occluders` (the originals of `scene`'s tree) for a
    /// texel's exact union at `t_max` (world units, infinite for δ = ∞),
    /// either side blocking when `two_sided`, in an object of bounding
    /// diagonal `object_size` (the hard-cut term's epsilons).
    fn new(
        scene: &'a Scene,
        occluders: &'a [[Vec3; 3]],
        t_max: f32,
        two_sided: bool,
        object_size: f32,
    ) -> Self {
        let delta = t_max.is_finite().then_some(t_max);
        Occluders {
            scene,
            occluders,
            t_max,
            two_sided,
            // The sum's term with P unmoved: a region's form factor.
            params: AoParams {
                offset: 0.0,
                ..AoParams::for_scene(object_size, delta)
            },
        }
    }

    /// The sum of the form factors of the occluders `tris` seen from `x`
    /// (unit normal `n`): the hard-cut term of each with P unmoved, from
    /// its front, or two-sided from whichever side faces x, as
    /// [`Region::new`] sees it. Where their regions are [`apart`] this is
    /// their union, to the closed form's rounding (tested against
    /// [`union_form_factor`]).
    fn summed(&self, x: Vec3, n: Vec3, tris: &[u32]) -> f32 {
        tris.iter()
            .map(|&c| {
                let [p0, p1, p2] = self.occluders[c as usize];
                let behind = (p1 - p0).cross(p2 - p0).dot(x - p0) < 0.0;
                match self.two_sided && behind {
                    true => aov_hardcut_occlusion(x, n, p0, p2, p1, self.params),
                    false => aov_hardcut_occlusion(x, n, p0, p1, p2, self.params),
                }
            })
            .sum()
    }
}

#[cfg(test)]
#[path = "union_tests.rs"]
mod tests;

#[cfg(test)]
#[path = "union_apart_tests.rs"]
mod apart_tests;
