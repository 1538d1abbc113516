//! The union of a texel's occluders, exact: the boundary of the union on the
//! sphere of directions, integrated in closed form. No ray, no noise.
//!
//! Why: the union's rays ([`super::union`]) cost 64 rays a texel to learn
//! that occluders overlap and 512 more to measure by how much; on props,
//! where a texel sees a few dozen triangles, that is most of a bake and all
//! of its noise. There the union itself has a closed form.
//!
//! The region of one occluder P, as the hard-cut term measures it
//! ([`aobake_shaders::hardcut::aov_hardcut_occlusion`]), is the set of unit
//! directions ω from x whose ray meets P within δ above x's tangent plane.
//! Every piece of its boundary lies on a circle of the sphere cut by a plane,
//! so the region is an intersection of caps {ω : a·ω ≥ b}: the horizon
//! (a = n, b = 0), three edge planes through x (b = 0), and the δ-cut
//! (a = −n_P, b = h/δ: the ray meets P's plane at distance h/(−n_P·ω)).
//!
//! The form factor of a region R is a contour integral over its boundary,
//! (1/π)∫_R n·ω dω = (1/2π)∮_∂R n·(ω × dω), counter-clockwise about R seen
//! from outside (the hemisphere gives 1). On the circle of a cap,
//! ω(t) = b a + r (cos t u + sin t v) (r² = 1 − b², u × v = a), the
//! integrand is b r (−sin t n·v − cos t n·u) + r² n·a, so a piece [t₀, t₁]
//! contributes
//!
//!   b r [(n·v)(cos t₁ − cos t₀) − (n·u)(sin t₁ − sin t₀)] + r² (n·a)(t₁ − t₀),
//!
//! Lambert's edge term where b = 0. The boundary of a union is the part of
//! each region's boundary that lies inside no other region, so the union's
//! form factor is the sum of those parts. On a circle, each cap of another
//! region holds on one arc (A cos t + B sin t ≥ C has a closed-form root
//! pair), so "inside region j" is an intersection of arcs, and each piece is
//! an interval set on [0, 2π).
//!
//! Ties: a boundary on a circle that is also another region's boundary.
//! The horizon is every region's, and two triangles of one plane can share
//! their δ-circle (or a whole triangle can be duplicated): on a cap equal
//! to one of its own, region j counts as covering region i's piece iff
//! j < i, so the shared piece is counted once. Adjacent triangles share an
//! edge with opposite caps: there neither covers the other's piece, both
//! pieces are kept, and they cancel. The comparison is bitwise, which holds
//! for shared corners (the caps come from the same corner values, and
//! cross products are exactly antisymmetric); near but not equal circles
//! are resolved by the geometry, in f64.
//!
//! Cost: every pair of regions whose bounding cones meet; [`MAX_REGIONS`]
//! bounds it, and texels that see more take rays ([`super::union`]).

use aobake_shaders::AoParams;
use glam::{DVec3, Vec3};
use std::f64::consts::TAU;

/// Most regions a texel solves exactly; past this the union's rays are the
/// cheaper way (every pair of nearby regions is compared).
pub const MAX_REGIONS: usize = 48;

/// The cap {ω : a·ω ≥ b} of the unit sphere, |a| = 1, 0 ≤ b < 1.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Cap {
    a: DVec3,
    b: f64,
}

/// One occluder's region: the directions that meet it within δ above the
/// tangent plane, an intersection of caps, with a cone that bounds it.
#[derive(Clone, Copy, Debug)]
pub struct Region {
    caps: [Cap; 5],
    len: usize,
    axis: DVec3,
    cos_r: f64,
    sin_r: f64,
}

impl Region {
    /// The region of triangle `p` seen from `x` (unit normal `n`), P lifted
    /// or flipped as the hard-cut term does it (`params`: offset, δ); `None`
    /// where it is degenerate or empty at δ. Call it only for triangles
    /// whose hard-cut term is positive: it does not repeat the term's
    /// front, clip and rejection tests.
    pub fn new(x: Vec3, n: Vec3, p: [Vec3; 3], params: &AoParams) -> Option<Region> {
        let (x, n) = (x.as_dvec3(), n.as_dvec3().normalize());
        let [p0, p1, p2] = p.map(|c| c.as_dvec3());
        let e = (p1 - p0).cross(p2 - p0);
        let area2 = e.length();
        if !(area2 > 0.0) {
            return None;
        }
        let offset = params.offset as f64;
        let mut n_p = e / area2;
        let mut q = [p0, p1, p2].map(|c| c - offset * n_p);
        let mut h = (x - q[0]).dot(n_p);
        let h0 = (x - p0).dot(n_p);
        if !(h0 > -0.25 * offset) {
            q = [p0, p2, p1];
            n_p = -n_p;
            h = -h0;
        }
        let a = q.map(|c| c - x);
        let mut caps = [Cap { a: n, b: 0.0 }; 5];
        let centroid = a[0] + a[1] + a[2];
        for j in 0..3 {
            let g = a[(j + 1) % 3].cross(a[j]);
            let l = g.length();
            if !(l > 0.0) {
                return None;
            }
            let g = g / l;
            caps[1 + j] = Cap {
                a: if g.dot(centroid) < 0.0 { -g } else { g },
                b: 0.0,
            };
        }
        let mut len = 4;
        let inv_delta = params.inv_max_distance as f64;
        if inv_delta > 0.0 {
            let b = h * inv_delta;
            if !(b < 1.0) {
                return None;
            }
            caps[4] = Cap { a: -n_p, b };
            len = 5;
        }
        // The cone about the corners' mean direction; all directions where
        // they have none (a triangle about x, seen edge-on).
        let dirs = a.map(|c| c.normalize());
        let mut axis = (dirs[0] + dirs[1] + dirs[2]).normalize_or_zero();
        let mut cos_r = dirs
            .iter()
            .map(|d| d.dot(axis))
            .fold(1.0f64, f64::min)
            .clamp(-1.0, 1.0);
        if axis == DVec3::ZERO || !cos_r.is_finite() {
            (axis, cos_r) = (n, -1.0);
        }
        Some(Region {
            caps,
            len,
            axis,
            cos_r,
            sin_r: (1.0 - cos_r * cos_r).max(0.0).sqrt(),
        })
    }

    fn caps(&self) -> &[Cap] {
        &self.caps[..self.len]
    }

    /// Whether the bounding cones of `self` and `other` can meet.
    fn near(&self, other: &Region) -> bool {
        // angle(axes) ≤ r₁ + r₂, unless r₁ + r₂ ≥ π (then always).
        let cos_sum = self.cos_r * other.cos_r - self.sin_r * other.sin_r;
        let sin_sum = self.sin_r * other.cos_r + self.cos_r * other.sin_r;
        sin_sum < 0.0 || self.axis.dot(other.axis) >= cos_sum - 1e-12
    }
}

/// The form factor of the union of `regions` at normal `n` (the receiver's,
/// as given to [`Region::new`]): exact up to rounding.
pub fn union_form_factor(n: Vec3, regions: &[Region]) -> f64 {
    let n = n.as_dvec3().normalize();
    let mut sum = 0.0;
    let mut cover = Arcs::default();
    for (i, ri) in regions.iter().enumerate() {
        for (c, cap) in ri.caps().iter().enumerate() {
            let circle = Circle::new(*cap);
            if circle.r == 0.0 {
                continue;
            }
            let mut piece = Arcs::full();
            for (d, other) in ri.caps().iter().enumerate() {
                if d != c {
                    piece.intersect(&circle.arc(other));
                }
            }
            for (j, rj) in regions.iter().enumerate() {
                if piece.is_empty() {
                    break;
                }
                if j == i || !ri.near(rj) {
                    continue;
                }
                cover.set_full();
                for other in rj.caps() {
                    let arc = if *other == *cap {
                        Arcs::full_if(j < i)
                    } else if other.a == -cap.a && other.b == -cap.b {
                        Arcs::default()
                    } else {
                        circle.arc(other)
                    };
                    cover.intersect(&arc);
                    if cover.is_empty() {
                        break;
                    }
                }
                piece.subtract(&cover);
            }
            sum += piece
                .0
                .iter()
                .map(|&(t0, t1)| circle.integral(n, t0, t1))
                .sum::<f64>();
        }
    }
    sum / TAU
}

/// A cap's boundary circle, ω(t) = b a + r (cos t u + sin t v), u × v = a.
struct Circle {
    cap: Cap,
    r: f64,
    u: DVec3,
    v: DVec3,
}

impl Circle {
    fn new(cap: Cap) -> Circle {
        let r = (1.0 - cap.b * cap.b).max(0.0).sqrt();
        let (u, v) = basis(cap.a);
        Circle { cap, r, u, v }
    }

    /// Where on this circle `other` holds: A cos t + B sin t ≥ C.
    fn arc(&self, other: &Cap) -> Arcs {
        let a = self.r * other.a.dot(self.u);
        let b = self.r * other.a.dot(self.v);
        let c = other.b - self.cap.b * other.a.dot(self.cap.a);
        let r = a.hypot(b);
        if c <= -r {
            return Arcs::full();
        }
        if c >= r {
            return Arcs::default();
        }
        let phi = b.atan2(a);
        let alpha = (c / r).clamp(-1.0, 1.0).acos();
        Arcs::wrapped(phi - alpha, 2.0 * alpha)
    }

    /// ∫ n·(ω × ω′) dt over [t0, t1] (module docs).
    fn integral(&self, n: DVec3, t0: f64, t1: f64) -> f64 {
        let (s0, c0) = t0.sin_cos();
        let (s1, c1) = t1.sin_cos();
        let Cap { a, b } = self.cap;
        b * self.r * (n.dot(self.v) * (c1 - c0) - n.dot(self.u) * (s1 - s0))
            + self.r * self.r * n.dot(a) * (t1 - t0)
    }
}

/// Two unit vectors completing unit `a` to a right-handed basis (u × v = a),
/// Duff et al. 2017.
fn basis(a: DVec3) -> (DVec3, DVec3) {
    let sign = 1.0f64.copysign(a.z);
    let k = -1.0 / (sign + a.z);
    let m = a.x * a.y * k;
    (
        DVec3::new(1.0 + sign * a.x * a.x * k, sign * m, -sign * a.x),
        DVec3::new(m, sign + a.y * a.y * k, -a.y),
    )
}

/// A set of parameter intervals of [0, 2π]: sorted, disjoint, non-empty.
#[derive(Clone, Debug, Default, PartialEq)]
struct Arcs(Vec<(f64, f64)>);

impl Arcs {
    fn full() -> Arcs {
        Arcs(vec![(0.0, TAU)])
    }

    fn full_if(full: bool) -> Arcs {
        if full {
            Arcs::full()
        } else {
            Arcs::default()
        }
    }

    fn set_full(&mut self) {
        self.0.clear();
        self.0.push((0.0, TAU));
    }

    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The arc from `start` of length `len` (0 < len < 2π), taken mod 2π.
    fn wrapped(start: f64, len: f64) -> Arcs {
        let lo = start.rem_euclid(TAU);
        let hi = lo + len;
        if hi <= TAU {
            Arcs(vec![(lo, hi)])
        } else {
            Arcs(vec![(0.0, hi - TAU), (lo, TAU)])
        }
    }

    fn intersect(&mut self, other: &Arcs) {
        if other.0.len() == 1 && other.0[0] == (0.0, TAU) {
            return;
        }
        let mut out = Vec::with_capacity(self.0.len() + other.0.len());
        let (mut i, mut j) = (0, 0);
        while i < self.0.len() && j < other.0.len() {
            let (a, b) = (self.0[i], other.0[j]);
            let (lo, hi) = (a.0.max(b.0), a.1.min(b.1));
            if lo < hi {
                out.push((lo, hi));
            }
            if a.1 < b.1 {
                i += 1;
            } else {
                j += 1;
            }
        }
        self.0 = out;
    }

    fn subtract(&mut self, other: &Arcs) {
        if other.is_empty() {
            return;
        }
        let mut out = Vec::with_capacity(self.0.len() + other.0.len());
        for &(mut lo, hi) in &self.0 {
            for &(clo, chi) in &other.0 {
                if chi <= lo || clo >= hi {
                    continue;
                }
                if clo > lo {
                    out.push((lo, clo));
                }
                lo = lo.max(chi);
                if lo >= hi {
                    break;
                }
            }
            if lo < hi {
                out.push((lo, hi));
            }
        }
        self.0 = out;
    }
}

#[cfg(test)]
#[path = "exact_tests.rs"]
mod tests;
