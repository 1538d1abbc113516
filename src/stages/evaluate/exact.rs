//! The union of a texel's occluders, exact: the boundary of the union on the
//! sphere of directions, integrated in closed form. No ray, no noise.
//!
//! Why: where a texel's occluders overlap, the union's rays
//! ([`super::union`]) measure what the sum counts twice with 512 rays, and
//! those rays are most of the union's noise. Where the texel sees a few
//! dozen triangles, the union itself has a closed form.
//!
//! The region of one triangle P is the set of unit directions ω whose ray
//! from the texel's ray origin x meets P within δ above the tangent plane:
//! exactly what the union's rays sample, P unmoved, from its front or, with
//! `--backfaces count`, from the side that faces x. Every piece of its
//! boundary lies on a circle of the sphere cut by a plane, so the region is
//! an intersection of caps {ω : a·ω ≥ b}: the horizon (a = n, b = 0), three
//! edge planes through x (b = 0), and the δ-cut (a = −n_P, b = h/δ: the ray
//! meets P's plane at distance h/(−n_P·ω)).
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
//! an interval set on the circle. Arcs are cut and joined in a pseudo-angle
//! (the diamond angle, monotone in t, no trigonometry); only the pieces that
//! remain are turned into angles for the integral.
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
//! Pruning: a region is compared only with those whose bounding cones meet
//! its boundary piece's cone. A cone about a spherical triangle's corners
//! holds the triangle only while its radius is at most π/2; beyond that
//! (a triangle over the texel, its corners near the horizon) the bound is
//! the whole sphere, or such a triangle's cover would be missed. Pairs
//! whose cones meet are then tested on their footprints
//! ([`super::footprint`]: each triangle clipped by the tangent plane and by
//! an octagon about its δ-disk), and a pair an edge of one separates is
//! never compared: a mesh's neighbours, and a fold behind the near side
//! that lies beyond δ. On Suzanne at 256² the union's cost per texel fell
//! from about 250 µs to about 130 µs (docs/accuracy.md).
//!
//! Cost: about every pair of nearby regions, so the union's default
//! ([`super::union::UnionRays::exact`], [`MAX_REGIONS`]) bounds it, and
//! texels that see more take rays.

use glam::{DVec3, Vec3};

use super::footprint::Footprint;
use std::f64::consts::TAU;

/// Most regions a texel solves exactly by default
/// ([`super::union::UnionRays::exact`]); past this the union's rays are the
/// cheaper way (every pair of nearby regions is compared).
pub const MAX_REGIONS: usize = 48;

/// The cap {ω : a·ω ≥ b} of the unit sphere, |a| = 1, 0 ≤ b < 1.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Cap {
    a: DVec3,
    b: f64,
}

/// One triangle's region: the directions whose ray meets it within δ above
/// the tangent plane, an intersection of caps, with cones that bound it.
#[derive(Clone, Copy, Debug)]
pub struct Region {
    caps: [Cap; 5],
    len: usize,
    /// A cone about the whole region (the triangle's).
    cone: Cone,
    /// Per cap, a cone about the region's boundary on it: an edge's own
    /// cone for the edge caps, else the region's.
    edges: [Cone; 3],
    /// A convex polygon that holds the region, for proofs that two do not
    /// overlap.
    footprint: Footprint,
}

/// The directions within an angle of `axis` (cosine `cos`, sine `sin`).
#[derive(Clone, Copy, Debug)]
struct Cone {
    axis: DVec3,
    cos: f64,
    sin: f64,
}

impl Cone {
    /// The smallest cone about the mean of unit `dirs` that holds them and
    /// the spherical polygon they span: that holds where its radius is at
    /// most π/2 (the cap is then convex); all directions (about
    /// `fallback`) where it is not or they have no mean (a triangle seen
    /// from under its middle, its corners about the horizon).
    fn about(dirs: &[DVec3], fallback: DVec3) -> Cone {
        let axis = dirs.iter().copied().sum::<DVec3>().normalize_or_zero();
        let cos = dirs
            .iter()
            .map(|d| d.dot(axis))
            .fold(1.0f64, f64::min)
            .clamp(-1.0, 1.0);
        if axis == DVec3::ZERO || !(cos >= 0.0) {
            return Cone {
                axis: fallback,
                cos: -1.0,
                sin: 0.0,
            };
        }
        Cone {
            axis,
            cos,
            sin: (1.0 - cos * cos).max(0.0).sqrt(),
        }
    }

    /// Whether two cones can share a direction: the angle between their
    /// axes is at most the sum of their radii (always, past π).
    fn meets(&self, other: &Cone) -> bool {
        let cos_sum = self.cos * other.cos - self.sin * other.sin;
        let sin_sum = self.sin * other.cos + self.cos * other.sin;
        sin_sum < 0.0 || self.axis.dot(other.axis) >= cos_sum - 1e-12
    }
}

impl Region {
    /// The region of triangle `p` seen from the ray origin `x` (unit
    /// normal `n`), as the ray tracer sees it: the directions above the
    /// tangent plane whose ray from x meets P within δ (`inv_delta` = 1/δ,
    /// 0 for δ = ∞), P unmoved, from its front only or, when `two_sided`,
    /// from whichever side faces x. `None` where P is degenerate, faces away,
    /// lies in x's plane or wholly below the tangent plane, or beyond δ.
    pub fn new(x: Vec3, n: Vec3, p: [Vec3; 3], inv_delta: f32, two_sided: bool) -> Option<Region> {
        let (x, n) = (x.as_dvec3(), n.as_dvec3().normalize());
        let [p0, p1, p2] = p.map(|c| c.as_dvec3());
        let e = (p1 - p0).cross(p2 - p0);
        let area2 = e.length();
        if !(area2 > 0.0) {
            return None;
        }
        let mut n_p = e / area2;
        let mut q = [p0, p1, p2];
        let mut h = (x - p0).dot(n_p);
        if !(h > 0.0) {
            if !(two_sided && h < 0.0) {
                return None;
            }
            q = [p0, p2, p1];
            n_p = -n_p;
            h = -h;
        }
        let a = q.map(|c| c - x);
        if !a.iter().any(|c| c.dot(n) > 0.0) {
            return None;
        }
        let inv_delta = inv_delta as f64;
        if inv_delta > 0.0 && !(closest_distance2(a) * inv_delta * inv_delta < 1.0) {
            return None;
        }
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
        if inv_delta > 0.0 {
            let b = h * inv_delta;
            if !(b < 1.0) {
                return None;
            }
            caps[4] = Cap { a: -n_p, b };
            len = 5;
        }
        // Its part within δ above the tangent plane can be empty while
        // a corner lies above it and a point within δ (or too thin to
        // clip: a sliver of no measure).
        let footprint = Footprint::new(a, n, n_p, h, 1.0 / (inv_delta * inv_delta))?;
        // Cones about the corners' directions and each edge's; all
        // directions where they have no mean (seen edge-on through x).
        let dirs = a.map(|c| c.normalize());
        let edges = [0, 1, 2].map(|j| Cone::about(&[dirs[j], dirs[(j + 1) % 3]], n));
        Some(Region {
            caps,
            len,
            cone: Cone::about(&dirs, n),
            edges,
            footprint,
        })
    }

    /// A cone about the region's boundary on its cap `c`.
    fn boundary_cone(&self, c: usize) -> &Cone {
        match c {
            1..=3 => &self.edges[c - 1],
            _ => &self.cone,
        }
    }

    fn caps(&self) -> &[Cap] {
        &self.caps[..self.len]
    }

    /// Whether `self` and `other` can overlap: their bounding cones meet
    /// and no edge of either footprint separates them ([`Footprint`]: the
    /// part of a triangle within δ above the tangent plane, so that a
    /// mesh's neighbours and a fold behind the near side beyond δ are
    /// apart). Pairs that are apart are never compared.
    fn near(&self, other: &Region) -> bool {
        if !self.cone.meets(&other.cone) {
            return false;
        }
        !self.footprint.separates(&other.footprint) && !other.footprint.separates(&self.footprint)
    }
}

/// The squared distance from the origin to the triangle `a` (Ericson,
/// Real-Time Collision Detection §5.1.5, by Voronoi regions).
fn closest_distance2([a, b, c]: [DVec3; 3]) -> f64 {
    let (ab, ac) = (b - a, c - a);
    let (d1, d2) = (ab.dot(-a), ac.dot(-a));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a.length_squared();
    }
    let (d3, d4) = (ab.dot(-b), ac.dot(-b));
    if d3 >= 0.0 && d4 <= d3 {
        return b.length_squared();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (a + ab * (d1 / (d1 - d3))).length_squared();
    }
    let (d5, d6) = (ab.dot(-c), ac.dot(-c));
    if d6 >= 0.0 && d5 <= d6 {
        return c.length_squared();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (a + ac * (d2 / (d2 - d6))).length_squared();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))).length_squared();
    }
    let denom = 1.0 / (va + vb + vc);
    (a + ab * (vb * denom) + ac * (vc * denom)).length_squared()
}

/// Whether no two of `regions` can overlap (each pair's bounding cones
/// are apart, or an edge of one's footprint separates them: the test
/// [`union_form_factor`] trusts to leave a pair uncompared). Their union's
/// form factor is then the sum of theirs.
pub fn apart(regions: &[Region]) -> bool {
    regions
        .iter()
        .enumerate()
        .all(|(i, r)| regions[i + 1..].iter().all(|o| !r.near(o)))
}

/// The form factor of the union of `regions` at normal `n` (the receiver's,
/// as given to [`Region::new`]): exact up to rounding.
pub fn union_form_factor(n: Vec3, regions: &[Region]) -> f64 {
    let n = n.as_dvec3().normalize();
    let mut sum = 0.0;
    let (mut piece, mut cover, mut spare) = (Arcs::default(), Arcs::default(), Arcs::default());
    // Which regions' bounding cones meet, once per pair.
    let m = regions.len();
    let mut near = vec![false; m * m];
    for i in 0..m {
        for j in i + 1..m {
            let meet = regions[i].near(&regions[j]);
            near[i * m + j] = meet;
            near[j * m + i] = meet;
        }
    }
    let mut nearby = Vec::with_capacity(m);
    for (i, ri) in regions.iter().enumerate() {
        nearby.clear();
        nearby.extend((0..m).filter(|&j| near[i * m + j]));
        for (c, cap) in ri.caps().iter().enumerate() {
            let circle = Circle::new(*cap);
            if circle.r == 0.0 {
                continue;
            }
            piece.set_full();
            for (d, other) in ri.caps().iter().enumerate() {
                if d != c {
                    piece.intersect(circle.arc(other), &mut spare);
                }
            }
            let bound = ri.boundary_cone(c);
            for &j in &nearby {
                let rj = &regions[j];
                if piece.is_empty() {
                    break;
                }
                if !bound.meets(&rj.cone) || !circle.meets(rj) {
                    continue;
                }
                // Only the piece can be covered: start from it, so that a
                // region beside it empties the cover at its first cap.
                cover.0.clear();
                cover.0.extend_from_slice(&piece.0);
                // The horizon (cap 0) last: it rarely empties a piece.
                let caps = rj.caps();
                for other in caps[1..].iter().chain(&caps[..1]) {
                    let span = if *other == *cap {
                        if j < i {
                            Span::Full
                        } else {
                            Span::Empty
                        }
                    } else if other.a == -cap.a && other.b == -cap.b {
                        Span::Empty
                    } else {
                        circle.arc(other)
                    };
                    cover.intersect(span, &mut spare);
                    if cover.is_empty() {
                        break;
                    }
                }
                piece.subtract(&cover, &mut spare);
            }
            sum += piece
                .0
                .iter()
                .map(|&(p0, p1)| circle.integral(n, p0, p1))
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

/// Where one cap holds on a circle: all of it, none, or the arc from
/// `lo` counter-clockwise to `hi`, as pseudo-angles ([`pseudo_angle`]),
/// across 0 where `hi < lo`.
#[derive(Clone, Copy)]
enum Span {
    Full,
    Empty,
    Arc { lo: f64, hi: f64 },
}

/// Turns of the pseudo-angle ([`pseudo_angle`]): it runs over [0, 4).
const TURN: f64 = 4.0;

/// A monotone stand-in for the angle t ∈ [0, 2π) of the direction
/// (cos t, sin t) ∝ (c, s): the "diamond angle", in [0, 4), one per
/// quadrant, with no trigonometry and uniform precision. Arcs are cut and
/// joined in it; only the pieces that remain are turned into angles
/// ([`angle_of`]).
fn pseudo_angle(c: f64, s: f64) -> f64 {
    if s >= 0.0 {
        if c >= 0.0 {
            s / (c + s)
        } else {
            1.0 - c / (s - c)
        }
    } else if c < 0.0 {
        2.0 + s / (c + s)
    } else {
        3.0 + c / (c - s)
    }
}

/// The angle t ∈ [0, 2π] and (cos t, sin t) of pseudo-angle `p` ∈ [0, 4].
fn angle_of(p: f64) -> (f64, f64, f64) {
    if p >= TURN {
        return (TAU, 1.0, 0.0);
    }
    let q = p.floor().clamp(0.0, 3.0);
    let f = p - q;
    // Within the quadrant, the direction is ∝ (1 − f, f) rotated by q/4 turns.
    let (x, y) = (1.0 - f, f);
    let l = (x * x + y * y).sqrt();
    let (x, y) = (x / l, y / l);
    let (c, s) = match q as u8 {
        0 => (x, y),
        1 => (-y, x),
        2 => (-x, -y),
        _ => (y, -x),
    };
    let t = s.atan2(c);
    (if t < 0.0 { t + TAU } else { t }, c, s)
}

impl Circle {
    fn new(cap: Cap) -> Circle {
        let r = (1.0 - cap.b * cap.b).max(0.0).sqrt();
        let (u, v) = basis(cap.a);
        Circle { cap, r, u, v }
    }

    /// Where on this circle `other` holds: A cos t + B sin t ≥ C.
    fn arc(&self, other: &Cap) -> Span {
        let a = self.r * other.a.dot(self.u);
        let b = self.r * other.a.dot(self.v);
        let c = other.b - self.cap.b * other.a.dot(self.cap.a);
        let r2 = a * a + b * b;
        let r = r2.sqrt();
        if c <= -r {
            return Span::Full;
        }
        if c >= r {
            return Span::Empty;
        }
        // t = φ ∓ α with (cos φ, sin φ) = (a, b)/r, cos α = c/r: the
        // endpoints' directions, scaled by r², by the angle-sum rules.
        let w = (r2 - c * c).max(0.0).sqrt();
        Span::Arc {
            lo: pseudo_angle(a * c + b * w, b * c - a * w),
            hi: pseudo_angle(a * c - b * w, b * c + a * w),
        }
    }

    /// Whether this circle can meet region `g`'s bounding cone: the angle
    /// θ between the circle's axis and the cone's lies within the cone's
    /// radius of the circle's angular radius ρ, cos(θ − ρ) ≥ cos r.
    fn meets(&self, g: &Region) -> bool {
        if g.cone.cos <= -1.0 {
            return true;
        }
        let ct = self.cap.a.dot(g.cone.axis).clamp(-1.0, 1.0);
        let st = (1.0 - ct * ct).sqrt();
        ct * self.cap.b + st * self.r >= g.cone.cos - 1e-9
    }

    /// ∫ n·(ω × ω′) dt from pseudo-angle `p0` to `p1` (module docs).
    fn integral(&self, n: DVec3, p0: f64, p1: f64) -> f64 {
        let (t0, c0, s0) = angle_of(p0);
        let (t1, c1, s1) = angle_of(p1);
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

/// A set of pseudo-angle intervals of [0, 4]: sorted, disjoint, non-empty.
/// The operations write into a spare set and swap, so that a texel's
/// buffers are allocated once.
#[derive(Clone, Debug, Default, PartialEq)]
struct Arcs(Vec<(f64, f64)>);

impl Arcs {
    fn set_full(&mut self) {
        self.0.clear();
        self.0.push((0.0, TURN));
    }

    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Keeps the part of the set within `span`.
    fn intersect(&mut self, span: Span, spare: &mut Arcs) {
        let (lo, hi) = match span {
            Span::Full => return,
            Span::Empty => return self.0.clear(),
            Span::Arc { lo, hi } => (lo, hi),
        };
        spare.0.clear();
        // Across 0: [0, hi], then [lo, 4] (in order).
        let parts = match hi >= lo {
            true => [(lo, hi), (TURN, TURN)],
            false => [(0.0, hi), (lo, TURN)],
        };
        for (a, b) in parts {
            for &(x, y) in &self.0 {
                let (p, q) = (x.max(a), y.min(b));
                if p < q {
                    spare.0.push((p, q));
                }
            }
        }
        std::mem::swap(self, spare);
    }

    /// Removes `other` (sorted, disjoint) from the set.
    fn subtract(&mut self, other: &Arcs, spare: &mut Arcs) {
        if other.is_empty() {
            return;
        }
        spare.0.clear();
        for &(mut lo, hi) in &self.0 {
            for &(clo, chi) in &other.0 {
                if chi <= lo {
                    continue;
                }
                if clo >= hi {
                    break;
                }
                if clo > lo {
                    spare.0.push((lo, clo));
                }
                lo = lo.max(chi);
                if lo >= hi {
                    break;
                }
            }
            if lo < hi {
                spare.0.push((lo, hi));
            }
        }
        std::mem::swap(self, spare);
    }
}

#[cfg(test)]
#[path = "exact_tests.rs"]
pub(super) mod tests;
