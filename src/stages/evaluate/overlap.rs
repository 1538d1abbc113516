//! Overlap compensation: a correction for AOV's double counting of occluders
//! that hide one another (spec §5.2), which keeps the bake analytic.
//!
//! Why this form: AOV sums every occluder's term independently, so two stacked
//! squares give 0.794 where the truth is 0.555 (spec T14), yet a closed box
//! seen from inside sums to exactly its truth, 1. No function of the sum alone
//! can fix the first without breaking the second or a single big occluder
//! (spec §5.3 warns against 1 − e^(−A) for that reason). Instead each texel
//! gets a bracket of the true occlusion from the same terms:
//!
//! * **upper** U = min(1, Σ terms): the union of the occluders' projections
//!   is never larger than the sum of their measures;
//! * **lower** L = the largest sum over one *disjoint group*: a set of
//!   triangles no two of which can hide each other from any point that both
//!   face. Then the group's sum is the exact measure of the union of its
//!   triangles, and the union of all occluders covers at least that much.
//!
//! When two triangles A and B cannot overlap, for any x in front of both
//! (AOV's one-sided rule gives a term only there): if each lies in the closed
//! front half-space of the other's plane, the segment from x to a point of B
//! stays in front of A's plane, so it never passes through A, and vice versa
//! (the faces of a room seen from inside); if each lies behind the other's
//! plane, where the segment from x to b ∈ B crosses A's plane it is still
//! strictly in front of B's plane, where A has no points (the front faces of a
//! convex solid). Coplanar triangles are both, and cannot hide one another
//! unless they overlap within their plane: a face modelled twice (the Cornell
//! box's boxes each have one) is seen through the same directions twice, so
//! such a pair starts a new group. What is left, one in front of the other's
//! plane and the other behind or straddling, can overlap: the stacked
//! squares of T14.
//!
//! Inside the bracket the rest of the sum, U − L, is what the largest group
//! leaves unexplained. The compensated occlusion assumes that rest falls on
//! the part of the hemisphere the group leaves open with probability 1 − k·L:
//! O = L + (U − L)·max(0, 1 − k·L), k = 1 being independence, k = 0 the seed's
//! sum. k is fitted against ray-traced references on models that are not in
//! the quality report (`examples/overlap_data.rs`, README "Accuracy"). A
//! single planar occluder, a closed room or a convex solid of one group has
//! L = U and stays exact whatever k is; T14 gets L = 0.555, its truth, and
//! keeps (1 − k·0.555) of its error.
//!
//! Groups are runs of consecutive occluders (mesh index order keeps them
//! spatially close), each compatible with every other of its run, at most
//! [`MAX_GROUP`] long so that a group fits one bit mask in the cull plan.
//! No wgpu types here.

use glam::Vec3;

/// Longest coplanar group (bits of the plan's per-pair triangle mask).
pub const MAX_GROUP: usize = 32;

/// k of the compensated occlusion L + (U − L)·(1 − k·L), fitted by least
/// squares (per-model mean of the squared error) against ray-traced references
/// at δ = ∞ on six models outside the quality report (README "Accuracy").
pub const COMPENSATE_HIDING: f32 = 0.95;

/// How overlapping occluders are combined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OverlapMode {
    /// The seed's AOV: accessibility 1 − min(1, Σ terms).
    None,
    /// Inside the bracket [largest disjoint group L, min(1, Σ)]: the rest of
    /// the sum counts with weight 1 − k·L ([`COMPENSATE_HIDING`] by default).
    Compensate {
        /// k ≥ 0: how much of the rest the group's coverage hides (1 = independent).
        hiding: f32,
    },
    /// The union of the occluders' projections: exact where the analytic
    /// bracket [L, min(1, Σ)] is closed, stratified rays for the double count
    /// elsewhere ([`super::union`]).
    Union(super::union::UnionRays),
}

impl OverlapMode {
    /// Compensation with the fitted k.
    pub const fn compensate() -> Self {
        OverlapMode::Compensate {
            hiding: COMPENSATE_HIDING,
        }
    }

    /// The occlusion 0..=1 of a texel from its unclamped sum and largest group sum.
    #[inline]
    pub fn occlusion(self, sum: f32, largest: f32) -> f32 {
        let upper = sum.clamp(0.0, 1.0);
        match self {
            // The union's rays run after the sum (`union::resolve`).
            OverlapMode::None | OverlapMode::Union(_) => upper,
            OverlapMode::Compensate { hiding } => {
                let lower = largest.clamp(0.0, upper);
                lower + (upper - lower) * (1.0 - hiding * lower).max(0.0)
            }
        }
    }
}

/// Accessibility per texel, 1 − occlusion, from the unclamped sums (−1 where
/// uncovered: then 1) and largest group sums of an AOV evaluation.
pub fn accessibility(mode: OverlapMode, sum: &[f32], largest: &[f32]) -> Vec<f32> {
    sum.iter()
        .zip(largest)
        .map(|(&s, &l)| 1.0 - mode.occlusion(s, l))
        .collect()
}

/// A triangle's plane: unit normal (zero when degenerate), offset n·p, and an
/// on-plane tolerance.
#[derive(Clone, Copy)]
struct Plane {
    n: Vec3,
    d: f32,
    tol: f32,
}

impl Plane {
    fn of(t: &[Vec3; 3], slack: f32) -> Self {
        let e = (t[1] - t[0]).cross(t[2] - t[0]);
        let n = if e.is_finite() {
            e.normalize_or_zero()
        } else {
            Vec3::ZERO
        };
        let size = (t[1] - t[0]).length().max((t[2] - t[0]).length());
        let far = t.iter().map(|p| p.abs().max_element()).fold(0.0, f32::max);
        Plane {
            n,
            d: n.dot(t[0]),
            tol: slack + 1e-5 * (size + far),
        }
    }

    /// (every vertex on or in front, every vertex on or behind) of `t`.
    fn sides(&self, t: &[Vec3; 3], tol: f32) -> (bool, bool) {
        let h = t.map(|p| self.n.dot(p) - self.d);
        (h.iter().all(|&v| v >= -tol), h.iter().all(|&v| v <= tol))
    }
}

/// Whether triangles a and b can never hide one another (module docs).
fn disjoint(pa: &Plane, a: &[Vec3; 3], pb: &Plane, b: &[Vec3; 3]) -> bool {
    if pa.n == Vec3::ZERO || pb.n == Vec3::ZERO {
        return true; // a degenerate triangle contributes nothing
    }
    let tol = pa.tol.max(pb.tol);
    let (b_front, b_behind) = pa.sides(b, tol);
    let (a_front, a_behind) = pb.sides(a, tol);
    if b_front && b_behind && a_front && a_behind {
        // Coplanar. Facing opposite ways, no point is in front of both.
        return pa.n.dot(pb.n) < 0.0 || !overlap_in_plane(pa.n, a, b, tol);
    }
    (b_front && a_front) || (b_behind && a_behind)
}

/// Whether coplanar triangles a and b (plane normal `n`) share interior
/// points: no edge direction of either separates their projections by more
/// than −`tol` (separating axes), so triangles that only touch along an edge
/// or at a vertex, as neighbours in a mesh do, are apart.
fn overlap_in_plane(n: Vec3, a: &[Vec3; 3], b: &[Vec3; 3], tol: f32) -> bool {
    let (u, v) = n.any_orthonormal_pair();
    let flat = |t: &[Vec3; 3]| t.map(|p| glam::Vec2::new(p.dot(u), p.dot(v)));
    let (a2, b2) = (flat(a), flat(b));
    let span = |t: &[glam::Vec2; 3], axis: glam::Vec2| {
        let d = t.map(|p| p.dot(axis));
        (d[0].min(d[1]).min(d[2]), d[0].max(d[1]).max(d[2]))
    };
    for t in [&a2, &b2] {
        for i in 0..3 {
            let e = t[(i + 1) % 3] - t[i];
            let axis = glam::Vec2::new(-e.y, e.x).normalize_or_zero();
            if axis == glam::Vec2::ZERO {
                continue;
            }
            let ((a0, a1), (b0, b1)) = (span(&a2, axis), span(&b2, axis));
            if a1 <= b0 + tol || b1 <= a0 + tol {
                return false;
            }
        }
    }
    true
}

/// Start index of every disjoint group of `occluders`, ascending, plus
/// `occluders.len()` as the last entry (so group g is `starts[g]..starts[g + 1]`).
/// `slack` (world units) widens the on-plane tolerance, for the occluders'
/// m_k offset along their normals.
pub fn disjoint_groups(occluders: &[[Vec3; 3]], slack: f32) -> Vec<u32> {
    let planes: Vec<Plane> = occluders.iter().map(|t| Plane::of(t, slack)).collect();
    let mut starts = Vec::new();
    let mut start = 0usize;
    for k in 0..occluders.len() {
        let joins = k > start
            && k - start < MAX_GROUP
            && (start..k).all(|j| disjoint(&planes[j], &occluders[j], &planes[k], &occluders[k]));
        if !joins {
            starts.push(k as u32);
            start = k;
        }
    }
    starts.push(occluders.len() as u32);
    starts
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad(z: f32, a: f32) -> [[Vec3; 3]; 2] {
        let p = |x, y| Vec3::new(x, y, z);
        [
            [p(-a, -a), p(a, -a), p(a, a)],
            [p(-a, -a), p(a, a), p(-a, a)],
        ]
    }

    #[test]
    fn stacked_squares_split_and_rooms_join() {
        // T14: the lower square can hide the upper one.
        let mut tris: Vec<[Vec3; 3]> = Vec::new();
        tris.extend(quad(1.0, 1.0));
        tris.extend(quad(2.0, 1.0));
        assert_eq!(disjoint_groups(&tris, 0.0), vec![0, 2, 4]);
        assert_eq!(disjoint_groups(&[], 0.0), vec![0]);
        // Floor and ceiling of a room face each other: one group.
        let mut room: Vec<[Vec3; 3]> = quad(0.0, 1.0).to_vec(); // facing +z
        room.extend(quad(2.0, 1.0).map(|t| [t[0], t[2], t[1]])); // facing -z
        assert_eq!(disjoint_groups(&room, 0.0), vec![0, 4]);
        // Two faces of a convex solid (each behind the other's plane): one group.
        let top = quad(1.0, 1.0); // z = 1 facing +z
        let side = [[
            Vec3::new(1.0, -1.0, -1.0),
            Vec3::new(1.0, 1.0, -1.0),
            Vec3::new(1.0, 1.0, 1.0),
        ]]; // x = 1 facing +x
        let mut solid = top.to_vec();
        solid.extend(side);
        assert_eq!(disjoint_groups(&solid, 0.0), vec![0, 3]);
        // A tilted triangle that straddles the plane of the first starts a group.
        tris.truncate(2);
        tris.push([Vec3::new(0.0, 0.0, 0.5), Vec3::X, Vec3::new(0.0, 1.0, 1.5)]);
        assert_eq!(disjoint_groups(&tris, 0.0), vec![0, 2, 3]);
    }

    /// A face modelled twice hides itself; coplanar neighbours (a quad's two
    /// triangles, triangles touching at a vertex) and a partly overlapping
    /// coplanar triangle are told apart.
    #[test]
    fn coplanar_duplicates_split_and_neighbours_join() {
        let q = quad(1.0, 1.0);
        assert_eq!(disjoint_groups(&q, 0.0), vec![0, 2]);
        let twice: Vec<[Vec3; 3]> = q.iter().chain(&q).copied().collect();
        assert_eq!(disjoint_groups(&twice, 0.0), vec![0, 2, 4]);
        // Shifted by half a side within the plane: overlaps the first.
        let shifted = q[0].map(|p| p + Vec3::new(0.5, 0.0, 0.0));
        assert_eq!(disjoint_groups(&[q[0], shifted], 0.0), vec![0, 1, 2]);
        // Shifted past it: apart; and the same triangle facing the other way.
        let apart = q[0].map(|p| p + Vec3::new(2.0, 0.0, 0.0));
        assert_eq!(disjoint_groups(&[q[0], apart], 0.0), vec![0, 2]);
        let flipped = [q[0][0], q[0][2], q[0][1]];
        assert_eq!(disjoint_groups(&[q[0], flipped], 0.0), vec![0, 2]);
    }

    #[test]
    fn groups_are_capped_and_degenerates_join() {
        let mut tris: Vec<[Vec3; 3]> = Vec::new();
        for k in 0..40 {
            let x = k as f32;
            tris.push([
                Vec3::new(x, 0.0, 0.0),
                Vec3::new(x + 1.0, 0.0, 0.0),
                Vec3::new(x, 1.0, 0.0),
            ]);
        }
        tris.insert(3, [Vec3::ONE; 3]);
        assert_eq!(disjoint_groups(&tris, 0.0), vec![0, 32, 41]);
    }

    #[test]
    fn compensation_stays_inside_the_bracket() {
        let c = OverlapMode::Compensate { hiding: 1.0 };
        // A single plane: lower = upper, exact whatever k is.
        assert_eq!(c.occlusion(0.4, 0.4), 0.4);
        // T14 (spec §5.2): 0.7936 summed, the lower square 0.5546 alone.
        let v = c.occlusion(0.7936, 0.5546);
        assert!((v - (0.5546 + 0.239 * (1.0 - 0.5546))).abs() < 1e-6, "{v}");
        // k = 0 is the seed's sum; a large k never goes below the lower bound.
        assert_eq!(
            OverlapMode::Compensate { hiding: 0.0 }.occlusion(0.7, 0.5),
            0.7
        );
        assert_eq!(
            OverlapMode::Compensate { hiding: 9.0 }.occlusion(0.7, 0.5),
            0.5
        );
        assert_eq!(OverlapMode::None.occlusion(0.7936, 0.5546), 0.7936);
        // Sums above 1 are bounded by 1, and the lower bound by the upper.
        assert_eq!(c.occlusion(3.0, 2.0), 1.0);
        assert_eq!(OverlapMode::None.occlusion(-1.0, 0.0), 0.0);
    }
}
