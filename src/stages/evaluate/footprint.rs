//! A convex polygon that holds a triangle's region ([`super::exact`]), for
//! proving that two regions do not overlap without computing their union.
//!
//! Why: most pairs of triangles a texel sees overlap in projection only
//! where the farther one lies beyond δ (a fold of the same mesh behind its
//! near side), so a test on whole triangles leaves them paired, and the
//! union then either traces rays or cuts arcs for them. A region is the
//! part of its triangle within the δ-ball and above the tangent plane; the
//! triangle clipped by the tangent plane and by the octagon that
//! circumscribes the δ-disk in its plane is a convex planar polygon that
//! holds that part. Its projection from x is a convex spherical polygon
//! inside an open hemisphere (x is not in its plane), the geodesic hull of
//! its corners' directions, so it lies outside a great circle's half
//! {ω : g·ω ≥ 0} exactly when every corner does (g·ω is linear). Two
//! regions are apart where an edge of one footprint leaves every corner
//! of the other outside: a proof, never a guess; a pair it cannot separate
//! is only compared.
//!
//! The octagon (apothem ρ, the disk's radius) holds at most 5.5% more than
//! the disk; a triangle inside the ball is not clipped by it.

use glam::DVec3;

/// Most corners: a triangle clipped by one plane and eight.
const MAX_CORNERS: usize = 12;

/// How far (a cosine) inside an edge's plane a corner may lie and still
/// count as outside it: a shared corner's direction lies on the plane of
/// its neighbour's edge up to rounding.
const SEPARATION: f64 = 1e-12;

/// The corner directions (unit, from x) of a convex polygon holding a
/// region, and per edge the inward normal of its plane through x.
#[derive(Clone, Copy, Debug)]
pub(super) struct Footprint {
    corners: [DVec3; MAX_CORNERS],
    normals: [DVec3; MAX_CORNERS],
    len: usize,
}

impl Footprint {
    /// The footprint of triangle `a` (corners relative to x; unit normal
    /// `n_p` toward x, which lies at height `h` > 0 in front of it) for receiver normal `n` and δ-ball radius
    /// squared `delta2` (infinite: no ball). `None` where nothing is left.
    pub(super) fn new(a: [DVec3; 3], n: DVec3, n_p: DVec3, h: f64, delta2: f64) -> Option<Self> {
        let mut poly = Poly::from(a);
        // Above the tangent plane.
        poly.clip(|p| p.dot(n));
        if delta2.is_finite() && poly.points().iter().any(|p| p.length_squared() >= delta2) {
            // The octagon about the disk's centre, the foot of x on the
            // plane: −h n_P.
            let c = -h * n_p;
            let rho = (delta2 - h * h).max(0.0).sqrt();
            let (u, v) = n_p.any_orthonormal_pair();
            let s = std::f64::consts::FRAC_1_SQRT_2;
            for (du, dv) in [
                (1.0, 0.0),
                (s, s),
                (0.0, 1.0),
                (-s, s),
                (-1.0, 0.0),
                (-s, -s),
                (0.0, -1.0),
                (s, -s),
            ] {
                let axis = du * u + dv * v;
                poly.clip(|p| rho - (p - c).dot(axis));
            }
        }
        let points = poly.points();
        if points.len() < 3 {
            return None;
        }
        let mut f = Footprint {
            corners: [DVec3::ZERO; MAX_CORNERS],
            normals: [DVec3::ZERO; MAX_CORNERS],
            len: points.len(),
        };
        let mut centre = DVec3::ZERO;
        for (k, p) in points.iter().enumerate() {
            f.corners[k] = p.normalize_or_zero();
            centre += f.corners[k];
        }
        for k in 0..f.len {
            let g = f.corners[k].cross(f.corners[(k + 1) % f.len]);
            f.normals[k] = if g.dot(centre) < 0.0 { -g } else { g };
        }
        Some(f)
    }

    /// Whether an edge of this footprint leaves every corner of `other`
    /// outside, so that the two regions share no direction.
    pub(super) fn separates(&self, other: &Footprint) -> bool {
        self.normals[..self.len].iter().any(|g| {
            other.corners[..other.len]
                .iter()
                .all(|c| g.dot(*c) <= SEPARATION * g.length())
        })
    }
}

/// A convex polygon being clipped (Sutherland–Hodgman), at most
/// [`MAX_CORNERS`] points.
struct Poly {
    points: [DVec3; MAX_CORNERS],
    len: usize,
}

impl From<[DVec3; 3]> for Poly {
    fn from(a: [DVec3; 3]) -> Self {
        let mut points = [DVec3::ZERO; MAX_CORNERS];
        points[..3].copy_from_slice(&a);
        Poly { points, len: 3 }
    }
}

impl Poly {
    fn points(&self) -> &[DVec3] {
        &self.points[..self.len]
    }

    /// Keeps the part where `side(p) ≥ 0`.
    fn clip(&mut self, side: impl Fn(DVec3) -> f64) {
        let (src, n) = (self.points, self.len);
        let mut len = 0;
        for k in 0..n {
            let (p, q) = (src[k], src[(k + 1) % n]);
            let (sp, sq) = (side(p), side(q));
            if sp >= 0.0 && len < MAX_CORNERS {
                self.points[len] = p;
                len += 1;
            }
            if (sp >= 0.0) != (sq >= 0.0) && len < MAX_CORNERS {
                self.points[len] = p + (q - p) * (sp / (sp - sq));
                len += 1;
            }
        }
        self.len = len;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The footprint, for a receiver at the origin facing +z, of a
    /// triangle in the plane z = `z` facing it.
    fn at(t: [[f64; 2]; 3], z: f64, delta: f64) -> Footprint {
        let a = t.map(|[x, y]| DVec3::new(x, y, z));
        Footprint::new(a, DVec3::Z, -DVec3::Z, z, delta * delta).unwrap()
    }

    fn apart(a: &Footprint, b: &Footprint) -> bool {
        a.separates(b) || b.separates(a)
    }

    #[test]
    fn triangles_side_by_side_are_apart_and_one_twice_is_not() {
        let inf = f64::INFINITY;
        let a = at([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]], 1.0, inf);
        let b = at([[2.0, 0.0], [2.0, 1.0], [3.0, 0.0]], 1.0, inf);
        assert!(apart(&a, &b));
        // Neighbours sharing an edge.
        let c = at([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], 1.0, inf);
        assert!(apart(&a, &c));
        assert!(!apart(&a, &a));
        // Behind it in projection, at any distance.
        let far = at([[0.0, 0.0], [0.0, 2.0], [2.0, 0.0]], 2.0, inf);
        assert!(!apart(&a, &far));
    }

    #[test]
    fn the_ball_separates_what_lies_beyond_it() {
        // A near triangle about 45° from the zenith, and a wide plane at
        // height 1.4 behind it. At δ = 1.6 the plane's reach is a disk of
        // radius 0.775 about the zenith (29°; its octagon 31°).
        let near = [[0.4, -0.1], [0.4, 0.1], [0.6, 0.0]];
        let wide = [[-10.0, -10.0], [-10.0, 30.0], [30.0, -10.0]];
        let (a, b) = (at(near, 0.5, 1.6), at(wide, 1.4, 1.6));
        assert!(apart(&a, &b));
        // Without the ball the plane covers the near triangle's directions.
        let inf = f64::INFINITY;
        assert!(!apart(&at(near, 0.5, inf), &at(wide, 1.4, inf)));
        // At δ = 2.5 its reach (radius 2.07, 56°) covers them again.
        assert!(!apart(&at(near, 0.5, 2.5), &at(wide, 1.4, 2.5)));
    }
}
