//! One occluder triangle as the ray tracer tests it (Möller–Trumbore in
//! f32, world units) and which of its sides a test accepts.
//!
//! Why apart: the BVH walks ([`super::raytrace::Scene`], [`super::wide`])
//! decide which triangles a ray may meet; this is the exact test that
//! decides whether it does, the same for every walk.

use glam::Vec3;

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
    /// for either side, where [`Sides::Both`] is asked).
    #[inline(always)]
    pub(super) fn hit_t_side(
        &self,
        o: Vec3,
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
        let s = o - self.p0;
        let u = s.dot(p) * inv;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let q = s.cross(self.e1);
        let v = d.dot(q) * inv;
        if !(v >= 0.0 && u + v <= 1.0) {
            return None;
        }
        let t = self.e2.dot(q) * inv;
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
