//! A ray-traced ambient-occlusion reference for the analytic (AOV) bake.
//!
//! Why: users ask "how close is the analytic result to a ray-traced bake?".
//! AOV sums per-triangle form factors, so it overcounts where occluders hide one
//! another (spec §8 T14) and its falloff differs from a hard distance cut-off.
//! This module answers the question on the *same* texel G-buffer
//! ([`TexelBuffer`]) the analytic method reads, so the two bakes compare texel
//! for texel.
//!
//! What: for each covered texel (position x, geometric normal n) it shoots
//! [`RayOptions::rays`] cosine-weighted rays over the hemisphere around n and
//! returns the fraction that hit an occluder triangle: a Monte-Carlo estimate of
//! AO(x) = (1/π) ∫ V(x,ω) (n·ω) dω with binary visibility V (spec §1). Hits
//! count within δ (the [`Delta`] passed in) of the ray origin, on either
//! triangle side or only on front sides ([`Backfaces`]). Traversal is any-hit
//! (a ray stops at its first hit) through a wide BVH built once per call by
//! `obvhs` and walked with its boxes decoded to f32 ([`super::wide`]), a
//! texel's rays 32 at a time ([`super::packets`]); triangles are tested
//! with Möller–Trumbore in f32.
//!
//! Bias: each ray starts at x + (1e-4 · object_size) · n, not at x. A ray that
//! starts exactly on the receiver's own triangle can re-hit that triangle at
//! t ≈ 0 through rounding ("shadow acne"), darkening flat surfaces at random.
//! The offset is relative to the receiver's size, like the AOV epsilons (§2.1),
//! so it behaves the same for a model in millimetres or in kilometres, and δ
//! is measured from the offset origin. Alone it would hide contact faces: the
//! floor under a resting cube is coplanar with the cube's bottom face, and the
//! offset origin of either lies past the other, so every ray escaped (Cycles
//! and the analytic method call that texel fully occluded). A probe from the
//! offset origin back along −n, up to 1.5 offsets (just past x), finds any
//! triangle there whose front faces the receiver; such a texel is fully
//! occluded.
//!
//! Seeding and error: the ray directions of texel k come from a Hammersley set
//! of `rays` points (i/N, radical-inverse₂(i)) with a random digital shift
//! (each coordinate's 32 fixed-point bits XORed with a random word; a
//! Cranley–Patterson rotation before 2026-12-24, [`super::sampling`] says
//! why). The shift is a hash (splitmix64) of
//! ([`RayOptions::seed`], k) alone, so the result does not depend on the thread
//! count or on the order in which rows run, and it is bit-identical between
//! runs. The points go to the unit disk by Shirley–Chiu's concentric map and
//! are lifted to the hemisphere (Malley's method: cosine-weighted), in a basis
//! around n built as in Duff et al. 2017. Each texel's estimate is unbiased and
//! independent of every other texel's (the shifts are independent). Its
//! standard error is at most about the binomial one of independent rays,
//! [`standard_error`] = sqrt(p(1−p)/rays) (≤ 0.031 at 256 rays), and in the
//! tests it comes out 4–5 times smaller thanks to the stratification (the
//! spread between texels is 0.2–0.25 of the binomial value at 256 rays on
//! squares, walls, creases and a sphere). Use the binomial value as a
//! conservative bound.

pub(crate) use super::sampling::directions;
use super::sampling::{coherent_points, directions_at, texel_frame};
#[cfg(test)]
use super::sampling::{concentric_disk, hammersley, orthonormal_basis};
pub(crate) use super::triangle::Sides;
use super::triangle::Tri;
use super::wide::Wide;
use crate::distance::Delta;
use crate::stages::gbuffer::TexelBuffer;
use glam::Vec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// Which triangle sides block rays.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backfaces {
    /// Hits on either side count (as Blender Cycles counts them). (default)
    #[default]
    Count,
    /// Only hits on a triangle's front side ((p1-p0)x(p2-p0) facing the ray
    /// origin) count: AOV's one-sided rule, for comparing the two methods on
    /// equal terms.
    Ignore,
}

/// Options of the ray-traced method (δ is the bake's, passed separately). Default: 256 rays,
/// [`Backfaces::Count`], seed 0.
#[derive(Clone, Debug, PartialEq)]
pub struct RayOptions {
    /// Cosine-weighted rays per texel. Default 256 (std error of a texel <=
    /// 0.5/sqrt(256) = 0.031, typically ~0.02 with independent rays, lower with
    /// the stratified set used here). 0 is treated as 1.
    pub rays: u32,
    /// Which sides block.
    pub backfaces: Backfaces,
    /// Seed of the deterministic per-texel sequences.
    pub seed: u64,
}

impl Default for RayOptions {
    fn default() -> Self {
        Self {
            rays: 256,
            backfaces: Backfaces::Count,
            seed: 0,
        }
    }
}

/// Per texel: the fraction of rays that hit an occluder (occlusion, in \[0,1\]),
/// or -1.0 where the texel is not covered.
///
/// `occluders` is every triangle that may block, the receiver's own included
/// (its own surface cannot block the hemisphere above it, but its concave parts
/// can). `object_size` = bounding-box diagonal of the receiver object, world
/// units: the ray origin is offset along the texel normal by
/// 1e-4 * `object_size`, so that a ray cannot re-hit the texel's own triangle
/// through rounding (self-intersection); relative, as the AOV epsilons, so it
/// scales with the model. Degenerate triangles (zero or near-zero area, or
/// non-finite corners) never hit. A covered texel whose position or normal is
/// not finite, or whose normal is zero, has no hemisphere to sample and gives
/// -1.0 too.
///
/// Parallel over rows with rayon; `progress(done_rows, total_rows)` is called
/// once per finished row, from the worker that finished it (so two calls may
/// arrive out of order; the last `done_rows` is `total_rows`).
///
/// # Panics
/// If `position`, `normal` or `covered` does not hold `width * height` entries.
pub fn occlusion_fraction(
    gbuffer: &TexelBuffer,
    occluders: &[[glam::Vec3; 3]],
    options: &RayOptions,
    delta: Delta,
    object_size: f32,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Vec<f32> {
    let (w, h) = (gbuffer.width, gbuffer.height);
    let n = w * h;
    assert_eq!(gbuffer.position.len(), n, "TexelBuffer.position length");
    assert_eq!(gbuffer.normal.len(), n, "TexelBuffer.normal length");
    assert_eq!(gbuffer.covered.len(), n, "TexelBuffer.covered length");
    let mut out = vec![-1.0f32; n];
    if n == 0 {
        return out;
    }
    let scene = Scene::new(occluders);
    let rays = options.rays.max(1);
    // A Delta is finite and > 0, or infinite.
    let t_max = delta.finite().unwrap_or(f32::INFINITY);
    let offset = ray_offset(object_size);
    let sides = match options.backfaces {
        Backfaces::Ignore => Sides::Front,
        Backfaces::Count => Sides::Both,
    };
    let total = h as u64;
    let done = AtomicU64::new(0);
    let points = coherent_points(rays);
    out.par_chunks_mut(w).enumerate().for_each(|(row, texels)| {
        if crate::cancel::requested() {
            return;
        }
        let mut dirs = Vec::with_capacity(rays as usize);
        for (col, o) in texels.iter_mut().enumerate() {
            let k = row * w + col;
            if !gbuffer.covered[k] {
                continue;
            }
            let (x, nrm) = (gbuffer.position[k], gbuffer.normal[k]);
            let nrm = nrm.normalize_or_zero();
            if !x.is_finite() || nrm == Vec3::ZERO {
                continue;
            }
            if scene.is_empty() || t_max == 0.0 {
                *o = 0.0;
                continue;
            }
            if scene.contact(x + offset * nrm, nrm, offset) {
                *o = 1.0;
                continue;
            }
            let origin = scene.ray_origin(x, nrm, offset, sides == Sides::Both);
            let frame = texel_frame(nrm, options.seed, k as u64);
            directions_at(frame, &points, &mut dirs);
            let hits = scene.count_where(origin, &dirs, t_max, sides, |_| true);
            *o = hits as f32 / rays as f32;
        }
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        progress(d, total);
    });
    out
}

/// The ray offset along the texel normal for a receiver of `object_size`
/// (world units): 1e-4 of it, 0 when the size is not a positive number.
pub(crate) fn ray_offset(object_size: f32) -> f32 {
    if object_size.is_finite() && object_size > 0.0 {
        1e-4 * object_size
    } else {
        0.0
    }
}

/// The standard error of one texel's estimate with `rays` independent rays at
/// occlusion `p`: sqrt(p(1-p)/rays). `p` is clamped to \[0,1\]; 0 rays give
/// infinity. The stratified rays of [`occlusion_fraction`] usually do better,
/// so this is a conservative bound for them.
pub fn standard_error(p: f32, rays: u32) -> f32 {
    let p = p.clamp(0.0, 1.0);
    (p * (1.0 - p) / rays as f32).sqrt()
}

/// The occluders and their BVH, built once per call.
pub struct Scene {
    /// `tris[slot]` is the triangle of BVH primitive slot `slot`.
    pub(super) tris: Vec<Tri>,
    bvh: Option<obvhs::cwbvh::CwBvh>,
    /// The same tree with its boxes decoded, for the any-hit and every-hit
    /// walks ([`super::wide`]); None where it would not fit its stack.
    pub(super) wide: Option<Wide>,
    /// The power of two the BVH's coordinates are the world's times
    /// ([`bvh_scale`]); rays, distances and boxes cross into it exactly.
    pub(super) to_bvh: f32,
}

/// BVH coordinates per world unit for triangles `tris`: the power of two
/// that brings their extent near 2^20. Why: obvhs' box test skips every box
/// that ends within 1e-4 BVH units of a ray's origin (`EPSILON` in its
/// `cwbvh/node.rs`), absolute, so in a scene of size 1 a face 1e-5 above a
/// texel, under the ray offset, was missed or found by chance of the tree's
/// shape. At 2^20 that is 1e-10 of the extent, under f32's resolution, and a
/// power of two scales every coordinate and distance exactly. (The kept
/// triangles are not degenerate, so their extent lies within about 1e-11 to
/// 1e9 and the scale within f32's normal range.)
fn bvh_scale(tris: &[Tri]) -> f32 {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for t in tris {
        for p in [t.p0, t.p0 + t.e1, t.p0 + t.e2] {
            (lo, hi) = (lo.min(p), hi.max(p));
        }
    }
    let extent = (hi - lo).max_element();
    if !(extent.is_finite() && extent > 0.0) {
        return 1.0;
    }
    (2.0f32).powi(20 - extent.log2().ceil() as i32)
}

impl Scene {
    /// Drops degenerate triangles and builds the BVH over the rest.
    pub fn new(occluders: &[[Vec3; 3]]) -> Self {
        Self::with_copies(occluders, occluders.len())
    }

    /// [`Scene::new`] where `occluders[copies_from..]` are flipped copies of
    /// back faces ([`super::sides`]): they block rays, but the contact probe
    /// passes them, since the copy of the receiver's own open surface lies
    /// where the probe looks and faces it.
    pub fn with_copies(occluders: &[[Vec3; 3]], copies_from: usize) -> Self {
        let kept: Vec<Tri> = occluders
            .iter()
            .enumerate()
            .map(|(k, &[p0, p1, p2])| Tri {
                p0,
                e1: p1 - p0,
                e2: p2 - p0,
                probed: k < copies_from,
                source: k as u32,
            })
            .filter(|t| !t.degenerate())
            .collect();
        if kept.is_empty() {
            return Self {
                tris: kept,
                bvh: None,
                wide: None,
                to_bvh: 1.0,
            };
        }
        let to_bvh = bvh_scale(&kept);
        // obvhs uses its own glam version: go through arrays.
        let prims: Vec<obvhs::triangle::Triangle> = kept
            .iter()
            .map(|t| obvhs::triangle::Triangle {
                v0: (to_bvh * t.p0).to_array().into(),
                v1: (to_bvh * (t.p0 + t.e1)).to_array().into(),
                v2: (to_bvh * (t.p0 + t.e2)).to_array().into(),
            })
            .collect();
        let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(
            &prims,
            obvhs::BvhBuildParams::medium_build(),
            &mut std::time::Duration::default(),
        );
        let tris = bvh
            .primitive_indices
            .iter()
            .map(|&i| kept[i as usize])
            .collect();
        Self {
            tris,
            wide: Wide::new(&bvh),
            bvh: Some(bvh),
            to_bvh,
        }
    }

    /// Offers `leaf` every BVH slot whose box the world ray o + t·d
    /// (0 < t <= t_max) meets, through the decoded tree where there is one
    /// ([`super::wide`]), else obvhs' own walk, until it returns true;
    /// returns whether it did (false for an empty scene).
    #[inline(always)]
    fn walk(&self, o: Vec3, d: Vec3, t_max: f32, mut leaf: impl FnMut(usize) -> bool) -> bool {
        let to = self.to_bvh;
        match (&self.wide, &self.bvh) {
            (Some(wide), _) => wide.walk(to * o, d, to * t_max, leaf),
            (None, Some(bvh)) => !bvh.ray_traverse_miss(self.bvh_ray(o, d, t_max), |_, slot| {
                // Any value below the ray's tmax stops traversal as a hit.
                if leaf(slot) {
                    0.0
                } else {
                    f32::INFINITY
                }
            }),
            (None, None) => false,
        }
    }

    /// The BVH's ray for the world ray o + t·d, 0 < t <= t_max.
    fn bvh_ray(&self, o: Vec3, d: Vec3, t_max: f32) -> obvhs::ray::Ray {
        let o = self.to_bvh * o;
        obvhs::ray::Ray::new(
            o.to_array().into(),
            d.to_array().into(),
            0.0,
            self.to_bvh * t_max,
        )
    }

    /// Whether no triangle can block.
    pub(crate) fn is_empty(&self) -> bool {
        self.bvh.is_none()
    }

    /// Whether the rays walk the decoded tree ([`super::wide`]) rather than
    /// obvhs' own walk.
    #[cfg(test)]
    pub(super) fn walks_decoded(&self) -> bool {
        self.wide.is_some()
    }

    /// Whether the texel at offset origin `origin` (normal `nrm`, offset
    /// `offset` from the surface) touches a triangle facing it. Such a
    /// triangle (a cube resting on a floor, seen from either face) covers the
    /// whole hemisphere, but the offset origin has passed it and no ray would
    /// meet it. A probe back along −n, up to 1.5 offsets, finds it; its front
    /// side faces the receiver, so the probe meets its back (det < 0).
    pub(crate) fn contact(&self, origin: Vec3, nrm: Vec3, offset: f32) -> bool {
        offset > 0.0 && self.any_hit_where(origin, -nrm, 1.5 * offset, Sides::Back, |t| t.probed)
    }

    /// The number of front sides (det > 0) the ray o + t·d (d unit) meets for
    /// 0 < t <= t_max, every one, not only the first, and whether the ray is
    /// blocked as the ray tracer sees it: by any original triangle (not a
    /// flipped copy) on either side when `two_sided` (`--backfaces count`),
    /// else by any front side met. One traversal for both.
    pub(super) fn front_hits_blocked(
        &self,
        o: Vec3,
        d: Vec3,
        t_max: f32,
        two_sided: bool,
    ) -> (u32, bool) {
        let d = d + Vec3::ZERO; // as in any_hit
        let tris = &self.tris;
        let (mut hits, mut blocked) = (0, false);
        let mut test = |slot: usize| {
            let t = &tris[slot];
            // A back side counts only for an original, two-sided: one test
            // for both sides there.
            let sides = match two_sided && t.probed {
                true => Sides::Both,
                false => Sides::Front,
            };
            match t.hit_t_side(o, d, t_max, sides) {
                Some((_, true)) => {
                    hits += 1;
                    blocked |= t.probed || !two_sided;
                }
                Some((_, false)) => blocked = true,
                None => {}
            }
        };
        self.walk(o, d, t_max, |slot| {
            test(slot);
            false // never stop: count them all
        });
        (hits, blocked)
    }

    /// Whether the ray o + t·d (d unit) is blocked within t_max as the ray
    /// tracer sees it: by an original triangle (not a flipped copy) on either
    /// side when `two_sided`, else by any front side.
    #[cfg(test)]
    pub(super) fn blocks(&self, o: Vec3, d: Vec3, t_max: f32, two_sided: bool) -> bool {
        match two_sided {
            true => self.any_hit_where(o, d, t_max, Sides::Both, |t| t.probed),
            false => self.any_hit(o, d, t_max, Sides::Front),
        }
    }

    /// Whether the ray o + t·d (d unit) hits any occluder for 0 < t <= t_max
    /// on a side `sides` accepts.
    pub(crate) fn any_hit(&self, o: Vec3, d: Vec3, t_max: f32, sides: Sides) -> bool {
        self.any_hit_where(o, d, t_max, sides, |_| true)
    }

    /// [`Scene::any_hit`] on the triangles `keep` accepts.
    #[inline(always)]
    pub(super) fn any_hit_where(
        &self,
        o: Vec3,
        d: Vec3,
        t_max: f32,
        sides: Sides,
        keep: impl Fn(&Tri) -> bool,
    ) -> bool {
        // −0.0 components become +0.0: obvhs' box test misses every box on a
        // ray with a negative-zero component (−n of an axis-aligned normal).
        let d = d + Vec3::ZERO;
        // The walk's tmax prunes boxes; the exact test is ours.
        let tris = &self.tris;
        self.walk(o, d, t_max, |slot| {
            keep(&tris[slot]) && tris[slot].hit(o, d, t_max, sides)
        })
    }
}

impl Scene {
    /// Calls `visit` with the index (into the occluders given to
    /// [`Scene::with_copies`]) of every original triangle, flipped copies
    /// aside, whose bounding box meets the box [`lo`, `hi`] and that `keep`
    /// accepts (given its corner p0 and edges p1 − p0, p2 − p0), in BVH
    /// order. Stops and returns false once more than `limit` were accepted,
    /// or as soon as `visit` returns false.
    pub(super) fn originals_in_box(
        &self,
        lo: Vec3,
        hi: Vec3,
        limit: usize,
        keep: impl Fn([Vec3; 3]) -> bool,
        mut visit: impl FnMut(u32) -> bool,
    ) -> bool {
        use glam_obvhs::UVec2; // named by obvhs::traverse!
        let Some(bvh) = &self.bvh else {
            return true;
        };
        let (lo, hi) = (self.to_bvh * lo, self.to_bvh * hi);
        let aabb = obvhs::aabb::Aabb::new(lo.to_array().into(), hi.to_array().into());
        let mut state = bvh.new_traversal(glam_obvhs::Vec3A::ONE);
        let mut node;
        let (mut within, mut kept) = (true, 0);
        'walk: {
            obvhs::traverse!(
                bvh,
                node,
                state,
                node.intersect_aabb(&aabb, state.oct_inv4),
                {
                    let t = &self.tris[state.primitive_id as usize];
                    if t.probed && keep([t.p0, t.e1, t.e2]) {
                        if kept == limit || !visit(t.source) {
                            within = false;
                            break 'walk;
                        }
                        kept += 1;
                    }
                }
            );
        }
        within
    }

    /// The nearest hit of the ray o + t·d (d unit) on either side for
    /// 0 < t <= t_max: its distance and the unit geometric normal
    /// ((p1-p0)×(p2-p0)) of the triangle hit.
    pub fn closest_hit(&self, o: Vec3, d: Vec3, t_max: f32) -> Option<(f32, Vec3)> {
        let (t, tri) = self.nearest_where(o, d, t_max, Sides::Both, |_| true)?;
        Some((t, tri.e1.cross(tri.e2).normalize_or_zero()))
    }

    /// The nearest hit, for 0 < t <= t_max, of the ray o + t·d (d unit) on
    /// the triangles `keep` accepts, on a side `sides` accepts.
    fn nearest_where(
        &self,
        o: Vec3,
        d: Vec3,
        t_max: f32,
        sides: Sides,
        keep: impl Fn(&Tri) -> bool,
    ) -> Option<(f32, &Tri)> {
        let bvh = self.bvh.as_ref()?;
        let d = d + Vec3::ZERO; // as in any_hit
        let ray = self.bvh_ray(o, d, t_max);
        let tris = &self.tris;
        let mut hit = obvhs::ray::RayHit::none();
        // ray_traverse shrinks the ray to each nearer hit, so the returned t
        // is the nearest; the exact test is ours, in world units.
        let (to, from) = (self.to_bvh, 1.0 / self.to_bvh);
        let found = bvh.ray_traverse(ray, &mut hit, |r, slot| match keep(&tris[slot]) {
            true => tris[slot]
                .hit_t(o, d, from * r.tmax, sides)
                .map_or(f32::INFINITY, |t| to * t),
            false => f32::INFINITY,
        });
        let best = found.then_some((from * hit.t, hit.primitive_id as usize));
        let (t, slot) = best?;
        Some((t, &tris[slot]))
    }

    /// Where the rays of a texel at `x` (unit normal `nrm`) start: `offset`
    /// along the normal, but never past a surface those rays would meet
    /// there (an original triangle, either side when `two_sided`, else its
    /// front). Why: a face nearer than the offset in front of the texel
    /// (a lantern's wall 0.002 above a texel, the offset 0.003) was passed
    /// by every ray, and the texel read open under a face that covers it.
    /// The origin is then half-way to that face. The probe starts 1/64 of
    /// the offset off the surface, so that it never meets the texel's own
    /// triangle.
    pub(crate) fn ray_origin(&self, x: Vec3, nrm: Vec3, offset: f32, two_sided: bool) -> Vec3 {
        self.ray_origin_below(x, nrm, offset, two_sided).0
    }

    /// [`Scene::ray_origin`], and whether it lies below a face nearer than
    /// the offset (a face the analytic terms may not see: a duplicate layer
    /// of the texel's own surface a hair above it covers it for the rays,
    /// while its offset puts it under the texel's tangent plane for AOV).
    pub(crate) fn ray_origin_below(
        &self,
        x: Vec3,
        nrm: Vec3,
        offset: f32,
        two_sided: bool,
    ) -> (Vec3, bool) {
        let start = offset / 64.0;
        let probe = x + start * nrm;
        let sides = match two_sided {
            true => Sides::Both,
            false => Sides::Front,
        };
        match self.nearest_where(probe, nrm, offset - start, sides, |t| t.probed) {
            Some((t, _)) => (probe + 0.5 * t * nrm, true),
            None => (x + offset * nrm, false),
        }
    }
}

#[cfg(test)]
#[path = "raytrace_tests.rs"]
mod tests;

#[cfg(test)]
#[path = "raytrace_probe_tests.rs"]
mod probe_tests;
