//! The open cap: the directions above a texel that no occluder can block,
//! known exactly, so that a dense tile's rays sample only the band below.
//!
//! Why: with binary visibility and a hard cut at δ, a direction d (unit,
//! n·d > 0) is blocked only by an occluder point p with |p − o| ≤ δ and
//! d = (p − o)/|p − o|, so n·d ≤ z, where z is the highest elevation
//! n·(p − o)/|p − o| of any occluder point within δ. Every direction of
//! the cap n·d > z is open. Under the cosine weight the band n·d ≤ z holds
//! the share b = z² of the hemisphere (a cosine-weighted direction has
//! n·d = √(1 − ρ²) for a point of the unit disk at radius ρ, uniform in
//! area), so the occlusion is O = b · P(blocked | band): rays drawn in
//! the band alone measure it with no error from the cap. A stratified
//! set's error in a region of share b falls with N/b (the same strata
//! per unit of share), so b·N rays in the band err about as much as N over
//! the hemisphere; [`band_rays`] rounds b·N to a power of two (the sets
//! stay nets, their packets coherent). The rays it leaves out are the
//! steep, open ones, which cost least (they leave the tree soonest), so
//! the time falls by less than the count.
//! Counted on stanford-dragon-100k's dense tiles at 256² (the steepest
//! blocked ray of 512 per texel), b averaged 0.5, and under 0.1 for 23% of
//! texels (open but for a rim near the horizon).
//!
//! z comes from a walk of the rays' tree ([`super::wide`]'s `highest`)
//! with an exact per-triangle bound ([`steepest`]); it stops as soon as z
//! passes the share at which the band would take every ray anyway, and
//! such a texel takes its plain set, bit for bit as before.
//!
//! Unbiased: b depends on the scene alone, not on the rays, and the band's
//! directions are the set's points mapped area-preservingly onto the
//! band's annulus of the disk, each uniform over it under the texel's
//! shift (see [`super::sampling::directions_in_band`]).

use glam::Vec3;

use super::raytrace::Scene;
use super::triangle::Tri;

/// Added to z before it bounds the band: the walk's and [`steepest`]'s
/// rounding (a few ulps of cosines of unit vectors) is far below it.
const MARGIN: f32 = 1e-5;

/// The highest elevation n·p/|p| of any point p of the triangle `v`
/// (corners relative to the origin, which it must not contain), an upper
/// bound within rounding; n unit. Why exact: the texel's own surface lies
/// in the boxes around it, near the tangent plane, and only its triangles'
/// true elevation (about 0) lets the cap open.
pub(super) fn steepest(v: [Vec3; 3], n: Vec3) -> f32 {
    let elevation = |p: Vec3| {
        let l = p.length();
        if l > 0.0 {
            n.dot(p) / l
        } else {
            1.0
        }
    };
    // The normal's ray through the triangle: elevation 1.
    let [a, b, c] = v;
    let (e1, e2) = (b - a, c - a);
    let q = n.cross(e2);
    let det = e1.dot(q);
    if det != 0.0 {
        let inv = 1.0 / det;
        let s = -a;
        let u = s.dot(q) * inv;
        let w = n.dot(s.cross(e1)) * inv;
        let t = e2.dot(s.cross(e1)) * inv;
        if u >= -1e-6 && w >= -1e-6 && u + w <= 1.0 + 1e-6 && t >= 0.0 {
            return 1.0;
        }
    }
    // Else on an edge: seen from the origin each edge is an arc of the
    // great circle through its ends, whose point nearest n is n's
    // projection on the circle's plane (where the arc holds it).
    let mut best = elevation(a).max(elevation(b)).max(elevation(c));
    for (p, r) in [(a, b), (b, c), (c, a)] {
        let m = p.cross(r);
        let mm = m.length_squared();
        if mm <= 0.0 {
            continue;
        }
        let proj = n - m * (n.dot(m) / mm);
        let pp = proj.length_squared();
        if pp <= 0.0 {
            continue;
        }
        if p.cross(proj).dot(m) >= 0.0 && proj.cross(r).dot(m) >= 0.0 {
            best = best.max(pp.sqrt());
        }
    }
    best.min(1.0)
}

impl Scene {
    /// The band share b ∈ [0, 1] of the hemisphere about unit `n` seen from
    /// `o` where occluders within `t_max` may block (module docs); 1 where
    /// it is at least `stop` (so the texel keeps its plain rays), and where
    /// the scene has no decoded tree to walk.
    #[cfg(test)]
    pub(super) fn band(&self, o: Vec3, n: Vec3, t_max: f32, stop: f32) -> f32 {
        self.band_from(o, n, t_max, stop, &mut None)
    }

    /// [`Scene::band`], the walk started from the triangle `witness` (a
    /// slot of the tree) where that triangle is within `t_max` of `o` and
    /// rises above the tangent plane, and `witness` then set to the slot
    /// whose steepest point set the band (kept where none did).
    ///
    /// Why: the texels of a row are walked one after another, and the
    /// triangle that is highest over one is nearly always high over the
    /// next. Its steepest point is a value the walk would reach anyway (it
    /// is offered every triangle within reach), so starting from it prunes
    /// at once what the walk would prune after finding it: the same band
    /// up to rounding (a triangle's steepest value can pass its box's bound
    /// by an ulp, so which of two such triangles sets it may depend on the
    /// order; the margin covers either), with less of the tree visited.
    pub(super) fn band_from(
        &self,
        o: Vec3,
        n: Vec3,
        t_max: f32,
        stop: f32,
        witness: &mut Option<usize>,
    ) -> f32 {
        let Some(wide) = &self.wide else {
            return 1.0;
        };
        let to = self.to_bvh;
        let corners = |slot: usize| {
            let t: &Tri = &self.tris[slot];
            let p0 = t.p0 - o;
            [p0, p0 + t.e1, p0 + t.e2]
        };
        // The distance from the origin to a triangle's box.
        let gap = |v: [Vec3; 3]| {
            let lo = v[0].min(v[1]).min(v[2]);
            let hi = v[0].max(v[1]).max(v[2]);
            Vec3::ZERO.max(lo).max(-hi).length()
        };
        let leaf = |slot: usize, z: f32| {
            let v = corners(slot);
            // No higher than its highest rise over its box's distance.
            let rise = [n.dot(v[0]), n.dot(v[1]), n.dot(v[2])];
            let top = rise[0].max(rise[1]).max(rise[2]);
            if top <= 0.0 {
                return 0.0;
            }
            if top <= z * gap(v) {
                return z;
            }
            steepest(v, n)
        };
        // The witness counts only where the walk would offer it: its box
        // within reach (the tree's box of its leaf holds it) and a corner
        // above the plane.
        let start = match *witness {
            Some(slot) if slot < self.tris.len() => {
                let reach = !t_max.is_finite() || gap(corners(slot)) < t_max * (1.0 - 1e-5);
                match reach {
                    true => leaf(slot, 0.0),
                    false => 0.0,
                }
            }
            _ => 0.0,
        };
        let z_stop = stop.sqrt();
        let (z, best) = wide.highest(to * o, n, to * t_max, (z_stop, start), leaf);
        if best.is_some() {
            *witness = best;
        }
        match z {
            None => 1.0,
            Some(z) if z <= 0.0 => 0.0,
            Some(z) => {
                let z = (z + MARGIN).min(1.0);
                match z * z >= stop {
                    true => 1.0,
                    false => z * z,
                }
            }
        }
    }
}

/// Where the set is halved: while the band's share is at most 1/√2 of the
/// set's (b·N rounded to the nearest power of two on a log scale), so that
/// across texels the band's error is about the whole set's (module docs).
/// Halving only below ½ traced 15% more rays on stanford-dragon-100k's
/// dense tiles at 256² (330 a texel against 288, of 512) for an RMSE
/// against 4096 rays 4% lower; run Q20 (README, Accuracy) has this rule's
/// table.
pub(super) const HALVING: f32 = std::f32::consts::FRAC_1_SQRT_2;

/// The set sizes a texel may trace: `rays`, then halved while even and not
/// below `least` (nor `rays`). The dense tiles make one set of each
/// ([`super::union`]), [`band_rays`] picks among them.
pub(super) fn set_sizes(rays: u32, least: u32) -> impl Iterator<Item = u32> {
    let least = least.min(rays);
    std::iter::successors(Some(rays), move |&n| {
        (n % 2 == 0 && n / 2 >= least).then_some(n / 2)
    })
}

/// How many of a dense tile's `rays` a texel whose band has share `band`
/// traces: the smallest of [`set_sizes`] reached by halving while the band
/// fits in [`HALVING`] of the share.
pub(super) fn band_rays(rays: u32, band: f32, least: u32) -> u32 {
    let mut chosen = rays;
    let mut share = 1.0f32;
    for n in set_sizes(rays, least).skip(1) {
        if band > share * HALVING {
            break;
        }
        (chosen, share) = (n, share * 0.5);
    }
    chosen
}

#[cfg(test)]
#[path = "cap_tests.rs"]
mod tests;
