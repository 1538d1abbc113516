//! The culling rules: when an occluder provably contributes 0.0 to every
//! texel of a tile (behind its plane, below the receivers' horizon, or outside
//! its falloff region). Each rule has margins for f32 rounding and a test that
//! throws random receivers at it.

use aobake_shaders::AoParams;
use glam::Vec3;

use super::index::NodeBounds;
use super::tiles::NormalCone;
use crate::distance::Delta;
use crate::scene::Aabb;

/// Whether every point of the box `b` lies where g_P = 0 for the (offset)
/// occluder `q` with unit normal `n`: at least δ above its plane, or at least δ
/// outside one of its edges (d_i = (q_i − x)·m_i ≥ δ, spec §3.1). Tighter than
/// comparing boxes for triangles that are not axis-aligned. `m` are the
/// occluder's [`edge_normals`], computed once per occluder.
pub fn outside_falloff(q: &[Vec3; 3], n: Vec3, m: &[Vec3; 3], b: &Aabb, delta: f32) -> bool {
    let margin = 1e-4 * delta + 1e-5 * b.max.abs().max(b.min.abs()).max_element();
    let min_dot = |a: Vec3| (a * b.min).min(a * b.max).element_sum();
    let max_dot = |a: Vec3| (a * b.min).max(a * b.max).element_sum();
    if min_dot(n) - q[0].dot(n) >= delta + margin {
        return true;
    }
    (0..3).any(|i| m[i] != Vec3::ZERO && q[i].dot(m[i]) - max_dot(m[i]) >= delta + margin)
}

/// The inward edge normals `normalize(n × (q_{i+1} − q_i))` (zero for a
/// zero-length edge) that [`outside_falloff`] tests against.
pub fn edge_normals(q: &[Vec3; 3], n: Vec3) -> [Vec3; 3] {
    std::array::from_fn(|i| n.cross(q[(i + 1) % 3] - q[i]).normalize_or_zero())
}

/// The largest distance from `p` to a corner of `b`: per axis the farther
/// face, which is the farthest corner (rounded addition and `sqrt` are
/// monotone, so this is bit for bit the maximum over the eight corners).
fn farthest_corner(p: Vec3, b: &Aabb) -> f32 {
    (p - b.min).abs().max((p - b.max).abs()).length()
}

/// The largest `(c − p0)·n` over the corners c of `b`, the same way: per axis
/// the larger product, summed in dot-product order.
pub(super) fn max_height(b: &Aabb, p0: Vec3, n: Vec3) -> f32 {
    ((b.min - p0) * n).max((b.max - p0) * n).element_sum()
}

/// Whether the (offset) occluder `q` lies wholly below the tangent plane of
/// every receiver texel of a tile (bounds `b`, normals `cone`), so that
/// `aov_form_factor` rejects it (max_i s_i < eps_clip) for each of them.
/// Bound: for x in `b` and |n − a| ≤ d, (q − x)·n ≤ q·a − min_x x·a + d·max_x |q − x|.
pub fn below_horizon(q: &[Vec3; 3], b: &Aabb, cone: &NormalCone, eps_clip: f32) -> bool {
    below_horizon_by(q, b, cone, eps_clip, 1e-5)
}

/// The relative margin of [`Reach::may_reach_within`]'s horizon test, four
/// times [`below_horizon`]'s: where it rejects a node, the tile test
/// rejects every part below it despite rounding (see there).
const NODE_MARGIN: f32 = 4e-5;

/// [`below_horizon`] with the relative margin `rel` (of the distances and
/// coordinates) in place of its 1e-5.
fn below_horizon_by(q: &[Vec3; 3], b: &Aabb, cone: &NormalCone, eps_clip: f32, rel: f32) -> bool {
    let a = cone.axis;
    let min_xa = (a * b.min).min(a * b.max).element_sum();
    q.iter().all(|&p| {
        let far = farthest_corner(p, b);
        let bound = p.dot(a) - min_xa + cone.spread * far;
        // Margin for the f32 rounding of s_i on the GPU and of the bounds here.
        let margin =
            rel * (far + p.abs().max_element() + b.max.abs().max(b.min.abs()).max_element());
        bound + margin < eps_clip * 0.5
    })
}

/// Bounds of the region where an occluder can contribute: its occlusion volume
/// (unclamped miter, spec §4.2/§4.4) after the m_k offset, or `None` for δ = ∞.
pub fn volume_bounds(t: &[Vec3; 3], params: &AoParams, delta: Delta) -> Option<Aabb> {
    let delta = delta.finite()?;
    let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
    let mut b = Aabb::EMPTY;
    if n == Vec3::ZERO {
        return Some(b);
    }
    let shift = -params.offset * n;
    let m: [Vec3; 3] = std::array::from_fn(|i| n.cross(t[(i + 1) % 3] - t[i]).normalize_or_zero());
    for i in 0..3 {
        let (ma, mb) = (m[(i + 2) % 3], m[i]);
        let denom = 1.0 + ma.dot(mb);
        // Extension to the mitered corner (|e| = δ / sin(φ/2)); a needle corner
        // has no useful bound, so the triangle is not culled by distance.
        if !(denom > 1e-6) {
            return None;
        }
        let base = t[i] + shift - delta * (ma + mb) / denom;
        b.extend(base);
        b.extend(base + delta * n);
    }
    // Margin for f32 rounding of the receivers' positions and the epsilons.
    let margin = 1e-5 * (b.max - b.min).max_element() + params.eps_front;
    b.min -= Vec3::splat(margin);
    b.max += Vec3::splat(margin);
    Some(b)
}

/// One occluder's culling data, made once and tested against many tiles:
/// its volume bounds, its (offset) plane and edges.
pub(super) struct Reach {
    /// [`volume_bounds`] (None: δ = ∞ or a needle corner).
    pub(super) volume: Option<Aabb>,
    n: Vec3,
    p0: Vec3,
    q: [Vec3; 3],
    m: [Vec3; 3],
    offset: f32,
    eps_front: f32,
    eps_clip: f32,
    delta: Option<f32>,
}

impl Reach {
    /// The culling data of occluder `t`.
    pub(super) fn new(t: &[Vec3; 3], params: &AoParams, delta: Delta) -> Reach {
        let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
        let q = t.map(|p| p - params.offset * n);
        Reach {
            volume: volume_bounds(t, params, delta),
            n,
            p0: t[0],
            m: edge_normals(&q, n),
            q,
            offset: params.offset,
            eps_front: params.eps_front,
            eps_clip: params.eps_clip,
            delta: delta.finite(),
        }
    }

    /// Whether the occluder may contribute to a texel of a tile whose
    /// receivers lie in `b`, in the pieces `parts`: its volume meets `b`,
    /// `b` is not wholly behind its (offset) plane, and some part is above
    /// its horizon test and inside its falloff region. False means every
    /// texel of the tile gets exactly 0 from it.
    pub(super) fn may_reach(&self, b: &Aabb, parts: &[(Aabb, NormalCone)]) -> bool {
        if let Some(v) = &self.volume {
            if !overlaps(v, b) {
                return false;
            }
        }
        self.n != Vec3::ZERO
            && self.in_front(b)
            && parts.iter().any(|(pb, cone)| {
                self.in_front(pb)
                    && !below_horizon(&self.q, pb, cone, self.eps_clip)
                    && !self
                        .delta
                        .is_some_and(|d| outside_falloff(&self.q, self.n, &self.m, pb, d))
            })
    }

    /// Whether some of `b` lies in front of the (offset) plane: wholly
    /// behind it, the one-sided test rejects every texel.
    fn in_front(&self, b: &Aabb) -> bool {
        max_height(b, self.p0, self.n) + self.offset > self.eps_front * 0.5
    }
}

/// Whether every occluder whose offset corners lie in the box `corners`
/// passes [`below_horizon`] for each of `parts` (a tile's), so that
/// [`Reach::may_reach`] is false for each of them and that tile: the same
/// bound with every corner's terms at their largest over the box (q·a at
/// most its maximum over `corners`, the farthest corner of a part at most
/// the farthest pair of corners of the two boxes), with [`NODE_MARGIN`]
/// against rounding, as in [`Reach::may_reach_within`]. Why: the method
/// choice counts a tile's occluders through an index of them, and skips a
/// node of it where this holds.
pub(super) fn all_below_horizon(
    corners: &Aabb,
    parts: &[(Aabb, NormalCone)],
    eps_clip: f32,
) -> bool {
    let magnitude = |b: &Aabb| b.max.abs().max(b.min.abs()).max_element();
    parts.iter().all(|(pb, cone)| {
        let a = cone.axis;
        let min_xa = (a * pb.min).min(a * pb.max).element_sum();
        let max_qa = (a * corners.min).max(a * corners.max).element_sum();
        let far = (corners.max - pb.min)
            .abs()
            .max((pb.max - corners.min).abs())
            .length();
        let margin = NODE_MARGIN * (far + magnitude(corners) + magnitude(pb));
        max_qa - min_xa + cone.spread * far + margin < eps_clip * 0.5
    })
}

impl Reach {
    /// The box of the occluder's offset corners (the triangle moved by the
    /// offset against its normal, as the rules test it).
    pub(super) fn corners(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        self.q.iter().for_each(|&p| b.extend(p));
        b
    }

    /// Whether the occluder may contribute to a texel of some part below a
    /// node of an index of parts ([`NodeBounds`]: the parts' boxes inside
    /// `boxes`, their tiles' boxes inside `extra`, their normal cones
    /// inside `cone`). False only where [`Reach::may_reach`] is false for
    /// each of those tiles by each of those parts, so that the plan may
    /// skip the node and stays the same, pair for pair. Its tests are
    /// may_reach's, on the node's boxes:
    /// - on `extra`, the volume misses it or it lies wholly behind the
    ///   plane; on `boxes`, it lies behind the plane or outside the falloff
    ///   region. Each test is monotone in the box (the per-axis products'
    ///   extremes of a box inside another lie between the outer one's, and
    ///   the margins grow with the box), so it holds for every box inside.
    /// - Below the horizon of `cone` over `boxes`, with [`NODE_MARGIN`]:
    ///   for a part (box p inside `boxes`, axis a, spread s) with s +
    ///   |a − axis| ≤ spread (what [`super::index::cover`] keeps), the
    ///   part's bound q·a − min_p x·a + s·far_p is at most q·axis −
    ///   min_boxes x·axis + spread·far_boxes as real numbers ((q − x)·a ≤
    ///   (q − x)·axis + |q − x|·|a − axis|), and the node's margin exceeds
    ///   the part's by 3e-5 of the same magnitudes, far more than the f32
    ///   rounding of either bound (a few 1e-7 of them).
    pub(super) fn may_reach_within(&self, node: &NodeBounds) -> bool {
        if let Some(v) = &self.volume {
            if !overlaps(v, node.extra) {
                return false;
            }
        }
        self.n != Vec3::ZERO
            && self.in_front(node.extra)
            && self.in_front(node.boxes)
            && !node.cone.is_some_and(|c| {
                below_horizon_by(&self.q, node.boxes, c, self.eps_clip, NODE_MARGIN)
            })
            && !self
                .delta
                .is_some_and(|d| outside_falloff(&self.q, self.n, &self.m, node.boxes, d))
    }
}

pub(super) fn overlaps(a: &Aabb, b: &Aabb) -> bool {
    a.min.cmple(b.max).all() && b.min.cmple(a.max).all()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corners(b: &Aabb) -> [Vec3; 8] {
        std::array::from_fn(|k| {
            Vec3::new(
                if k & 1 == 0 { b.min.x } else { b.max.x },
                if k & 2 == 0 { b.min.y } else { b.max.y },
                if k & 4 == 0 { b.min.z } else { b.max.z },
            )
        })
    }

    /// The per-axis shortcuts give bit for bit the maxima over the corners.
    #[test]
    fn per_axis_maxima_equal_the_corner_maxima() {
        let mut rnd = crate::test_rng::signed(0xB0C5u64);
        for _ in 0..100_000 {
            let s = 10f32.powf(rnd() * 3.0);
            let (u, v) = (
                Vec3::new(rnd(), rnd(), rnd()) * s,
                Vec3::new(rnd(), rnd(), rnd()) * s,
            );
            let b = Aabb {
                min: u.min(v),
                max: u.max(v),
            };
            let p = Vec3::new(rnd(), rnd(), rnd()) * s * 2.0;
            let n = Vec3::new(rnd(), rnd(), rnd()).normalize_or(Vec3::Z);
            let far = corners(&b)
                .iter()
                .map(|c| (p - *c).length())
                .fold(0.0, f32::max);
            assert_eq!(farthest_corner(p, &b).to_bits(), far.to_bits(), "{p} {b:?}");
            let h = corners(&b)
                .map(|c| (c - p).dot(n))
                .into_iter()
                .fold(f32::MIN, f32::max);
            assert_eq!(max_height(&b, p, n).to_bits(), h.to_bits(), "{p} {n} {b:?}");
        }
    }
    use aobake_shaders::reference::aov_occlusion;

    #[test]
    fn volume_bounds_contain_the_support_of_g() {
        // Random receivers around a sliver and a right triangle: wherever the
        // term is non-zero, the receiver lies inside the bounds.
        let params = AoParams::for_scene(2.0, Some(0.5));
        let tris = [
            [Vec3::ZERO, Vec3::X, Vec3::Y],
            [Vec3::ZERO, Vec3::X, Vec3::new(0.5, 0.05, 0.0)],
        ];
        let mut rnd = crate::test_rng::signed(12345u64);
        for t in &tris {
            let b = volume_bounds(t, &params, Delta::world(0.5).unwrap()).unwrap();
            let mut hits = 0;
            for _ in 0..40000 {
                let x = Vec3::new(rnd() * 3.0, rnd() * 3.0, 0.3 + 0.5 * rnd());
                let n = Vec3::new(rnd(), rnd(), rnd()).normalize_or(Vec3::Z);
                if aov_occlusion(x, n, t[0], t[1], t[2], params) > 0.0 {
                    hits += 1;
                    assert!(overlaps(&b, &Aabb { min: x, max: x }), "{x} outside {b:?}");
                }
            }
            assert!(hits > 100);
        }
    }

    #[test]
    fn below_horizon_never_culls_a_contributing_pair() {
        // Random tiles of receivers (a small patch with jittered normals) and
        // random occluders: whenever the test culls, every receiver gets 0.
        let params = AoParams::for_scene(2.0, None);
        let mut rnd = crate::test_rng::signed(987654321u64);
        let (mut culled, mut cases) = (0, 0);
        for _ in 0..4000 {
            let centre = Vec3::new(rnd(), rnd(), rnd());
            let axis = Vec3::new(rnd(), rnd(), rnd()).normalize_or(Vec3::Y);
            let jitter = 0.3 * rnd().abs();
            let xs: Vec<(Vec3, Vec3)> = (0..16)
                .map(|_| {
                    let x = centre + 0.05 * Vec3::new(rnd(), rnd(), rnd());
                    let n = (axis + jitter * Vec3::new(rnd(), rnd(), rnd())).normalize();
                    (x, n)
                })
                .collect();
            let mut b = Aabb::EMPTY;
            xs.iter().for_each(|(x, _)| b.extend(*x));
            let a = xs.iter().map(|(_, n)| *n).sum::<Vec3>().normalize();
            let spread = xs
                .iter()
                .map(|(_, n)| (*n - a).length())
                .fold(0.0, f32::max);
            let cone = NormalCone { axis: a, spread };
            let t: [Vec3; 3] = std::array::from_fn(|_| centre + Vec3::new(rnd(), rnd(), rnd()));
            let nt = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
            let q = t.map(|p| p - params.offset * nt);
            cases += 1;
            if below_horizon(&q, &b, &cone, params.eps_clip) {
                culled += 1;
                for (x, n) in &xs {
                    let v = aov_occlusion(*x, *n, t[0], t[1], t[2], params);
                    assert_eq!(v, 0.0, "culled pair contributes {v}");
                }
            }
        }
        assert!(culled > 50, "the test culls something: {culled} of {cases}");
    }

    #[test]
    fn outside_falloff_never_culls_a_contributing_pair() {
        let mut rnd = crate::test_rng::signed(4242u64);
        let (mut culled, mut hits) = (0, 0);
        for k in 0..3000 {
            let delta = 0.1 + 0.5 * rnd().abs();
            let params = AoParams::for_scene(2.0, Some(delta));
            let t: [Vec3; 3] = std::array::from_fn(|_| Vec3::new(rnd(), rnd(), rnd()));
            let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
            let q = t.map(|p| p - params.offset * n);
            let c = Vec3::new(rnd(), rnd(), rnd()) * 1.5;
            let half = 0.02 + 0.2 * rnd().abs() * (k % 2) as f32;
            let b = Aabb {
                min: c - half,
                max: c + half,
            };
            if outside_falloff(&q, n, &edge_normals(&q, n), &b, delta) {
                culled += 1;
                for _ in 0..64 {
                    let x = c + half * Vec3::new(rnd(), rnd(), rnd());
                    let nx = Vec3::new(rnd(), rnd(), rnd()).normalize_or(Vec3::Z);
                    let v = aov_occlusion(x, nx, t[0], t[1], t[2], params);
                    hits += (v > 0.0) as usize;
                    assert_eq!(v, 0.0, "culled box holds a contributing receiver");
                }
            }
        }
        assert!(culled > 300, "culled {culled}, {hits}");
    }
}

#[cfg(test)]
#[path = "node_tests.rs"]
mod node_tests;
