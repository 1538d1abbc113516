//! One occluder triangle as the ray tracer tests it (Möller–Trumbore in
//! f32, world units) and which of its sides a test accepts.
//!
//! Why apart: the BVH walks ([`super::raytrace::Scene`], [`super::wide`])
//! decide which triangles a ray may meet; this is the exact test that
//! decides whether it does, the same for every walk.

use glam::Vec3;

mod lanes;
pub(super) use lanes::Lanes;

/// One occluder, ready for Möller–Trumbore: a corner and the two edges from it.
#[derive(Clone, Copy, Debug)]
pub(super) struct Tri {
    pub(super) p0: Vec3,
    pub(super) e1: Vec3,
    pub(super) e2: Vec3,
    /// Whether the contact probe sees it (not a flipped copy).
    pub(super) probed: bool,
    /// Its index in the occluders the scene was built from.
    pub(super) source: u32,
}

impl Tri {
    /// Whether the triangle is degenerate: non-finite corners, or edges so
    /// nearly parallel (sin of the corner angle below 1e-6) that it has no
    /// usable plane.
    pub(super) fn degenerate(&self) -> bool {
        let c = self.e1.cross(self.e2).length_squared();
        let scale = self.e1.length_squared() * self.e2.length_squared();
        !(self.p0.is_finite() && c.is_finite() && scale.is_finite() && c > 1e-12 * scale)
    }

    /// Whether the ray o + t·d hits the triangle for 0 < t <= t_max on a
    /// side `sides` accepts (the front side is the one (p1-p0)×(p2-p0) faces).
    /// NaNs compare false, so they miss.
    #[inline(always)]
    pub(super) fn hit(&self, o: Vec3, d: Vec3, t_max: f32, sides: Sides) -> bool {
        self.hit_t(o, d, t_max, sides).is_some()
    }

    /// [`Tri::hit`] with the distance t of the hit.
    #[inline(always)]
    pub(super) fn hit_t(&self, o: Vec3, d: Vec3, t_max: f32, sides: Sides) -> Option<f32> {
        self.hit_t_side(o, d, t_max, sides).map(|(t, _)| t)
    }

    /// [`Tri::hit_t`] and whether the ray met the front side (one test
    /// for either side, where [`Sides::Both`] is asked): the shared-origin
    /// test ([`Tri::t_side_from`]) for this one ray.
    #[inline(always)]
    pub(super) fn hit_t_side(
        &self,
        o: Vec3,
        d: Vec3,
        t_max: f32,
        sides: Sides,
    ) -> Option<(f32, bool)> {
        self.t_side_from(&self.origin_part(o), d, t_max, sides)
    }
}

/// What the tests of one triangle against rays from one origin o share:
/// s = o − p0, q = s × e1 and e2·q ([`Tri::origin_part`]).
pub(super) struct FromOrigin {
    s: Vec3,
    q: Vec3,
    e2q: f32,
}

impl Tri {
    /// The shared part of [`Tri::side_from`]'s tests from origin `o`.
    #[inline(always)]
    pub(super) fn origin_part(&self, o: Vec3) -> FromOrigin {
        let s = o - self.p0;
        let q = s.cross(self.e1);
        FromOrigin {
            s,
            q,
            e2q: self.e2.dot(q),
        }
    }

    /// Whether the ray from the origin `from` was made for hits (as
    /// [`Tri::hit`] says) and whether it met the front side.
    #[inline(always)]
    pub(super) fn side_from(
        &self,
        from: &FromOrigin,
        d: Vec3,
        t_max: f32,
        sides: Sides,
    ) -> Option<bool> {
        self.t_side_from(from, d, t_max, sides)
            .map(|(_, front)| front)
    }

    /// Möller–Trumbore for the ray from the origin `from` was made for: its
    /// distance t where it hits for 0 < t <= t_max on a side `sides`
    /// accepts, and whether that is the front side. Every ray test of the
    /// scene ends here (or in [`Lanes`], its operations in eight lanes).
    #[inline(always)]
    pub(super) fn t_side_from(
        &self,
        from: &FromOrigin,
        d: Vec3,
        t_max: f32,
        sides: Sides,
    ) -> Option<(f32, bool)> {
        let p = d.cross(self.e2);
        // det = e1·(d×e2) = −d·(e1×e2): positive when the ray meets the front side.
        let det = self.e1.dot(p);
        let usable = match sides {
            Sides::Front => det > 0.0,
            Sides::Back => det < 0.0,
            Sides::Both => det != 0.0 && !det.is_nan(),
        };
        if !usable {
            return None;
        }
        let inv = 1.0 / det;
        let u = from.s.dot(p) * inv;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let v = d.dot(from.q) * inv;
        if !(v >= 0.0 && u + v <= 1.0) {
            return None;
        }
        let t = from.e2q * inv;
        (t > 0.0 && t <= t_max).then_some((t, det > 0.0))
    }
}

/// Which sides of a triangle a ray test accepts.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Sides {
    Front,
    Back,
    Both,
}

/// A triangle of three points from `v` (an original, source 0), for the
/// tests of the ray-triangle tests.
#[cfg(test)]
pub(super) fn random_tri(v: &mut impl FnMut() -> Vec3) -> Tri {
    let (p0, p1, p2) = (v(), v(), v());
    Tri {
        p0,
        e1: p1 - p0,
        e2: p2 - p0,
        probed: true,
        source: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::signed;

    /// The test's t is the hit's distance along the ray (the point lies in
    /// the triangle's plane), and t_max agrees with it: a ray hits at that
    /// distance and misses an ulp short of it, on random triangles, origins
    /// and directions, near misses across edges, rays in the triangle's
    /// plane, every side rule. (The packet walks' lanes are held to this
    /// test ray by ray in `lanes.rs`.)
    #[test]
    fn a_hit_is_met_at_its_distance_and_not_an_ulp_short() {
        let mut rng = signed(29);
        let mut v = || Vec3::new(rng(), rng(), rng());
        let (mut hits, mut cases) = (0, 0);
        for k in 0..20_000 {
            let t = random_tri(&mut v);
            let (p0, o) = (t.p0, v() * 2.0);
            // Toward a point of the triangle's plane near its edges, or anywhere.
            let aim = match k % 3 {
                0 => p0 + t.e1 * (v().x + 0.5) + t.e2 * (v().y * 0.01),
                1 => p0 + (t.e1 + t.e2) * 0.5 + v() * 1e-3,
                _ => v(),
            };
            let d = (aim - o).normalize_or(Vec3::X);
            for sides in [Sides::Front, Sides::Back, Sides::Both] {
                if let Some(at) = t.hit_t(o, d, f32::INFINITY, sides) {
                    // The hit lies in the triangle's plane.
                    let n = t.e1.cross(t.e2).normalize();
                    let off = n.dot(o + at * d - p0).abs();
                    assert!(off <= 1e-4 * (1.0 + at), "case {k}: {off} off the plane");
                    assert!(t.hit(o, d, at, sides), "case {k} at {at}");
                    assert!(!t.hit(o, d, at.next_down(), sides), "case {k}");
                    hits += 1;
                }
                cases += 1;
            }
        }
        assert!(hits > cases / 20, "{hits} hits of {cases}");
    }
}
