//! The plane walk of the decoded tree: every leaf whose box meets one of up
//! to [`PLANE_PACKET`] planes through a point, within a distance of it and above
//! a second plane.
//!
//! Why: [`crate::stages::evaluate::slices`] integrates the occlusion of one
//! great half-circle of directions exactly, from the triangles that the
//! plane of that half-circle cuts within δ, and this is how it finds them.
//! A texel's planes share their point and its axis, so they are walked
//! together, as the rays of a packet are ([`super::packet`]): a node is
//! fetched, offset and tested for distance and side once for all of them.
//! The tests are conservative (a decoded box contains its child's true box),
//! so every triangle that meets a plane's region is offered for it.

use glam::{Vec3, Vec4};

use super::packet::transpose8;
use super::{Stack, Wide, WIDTH};

/// Most planes walked together.
pub(in crate::stages::evaluate) const PLANE_PACKET: usize = 16;

impl Wide {
    /// Calls `leaf(slot, planes)` for each primitive slot of every leaf whose
    /// box meets, within distance `r` of `o` (infinite: any) and on the side
    /// n·(p − o) ≥ 0, the plane m·(p − o) = 0 of each `m` in `normals` (at
    /// most [`PLANE_PACKET`]; bit i of `planes` set for `normals[i]`). BVH
    /// coordinates; the normals need not be unit.
    #[inline(always)]
    pub(in crate::stages::evaluate) fn walk_planes(
        &self,
        o: Vec3,
        (normals, n): (&[Vec3], Vec3),
        r: f32,
        mut leaf: impl FnMut(usize, u16),
    ) {
        let count = normals.len().min(PLANE_PACKET);
        if self.nodes.is_empty() || count == 0 {
            return;
        }
        let all = ((1u32 << count) - 1) as u16;
        let abs: [Vec3; PLANE_PACKET] = std::array::from_fn(|p| normals[p.min(count - 1)].abs());
        let r2 = Vec4::splat(r * r);
        let mut stack = Stack::new((0u32, all));
        while let Some((index, live)) = stack.pop() {
            let node = &self.nodes[index as usize];
            let mut centre = [[Vec4::ZERO; 3]; 2];
            let mut extent = [[Vec4::ZERO; 3]; 2];
            let mut shared = 0u32;
            for half in 0..2 {
                let box4 = node.half_from(half, o, n);
                for axis in 0..3 {
                    let (lo, hi) = (box4.lo[axis], box4.hi[axis]);
                    centre[half][axis] = (lo + hi) * 0.5;
                    extent[half][axis] = (hi - lo) * 0.5;
                }
                let meets = box4.rise.cmpge(Vec4::ZERO) & box4.gap2.cmple(r2);
                shared |= meets.bitmask() << (4 * half);
            }
            shared &= node.used as u32;
            if shared == 0 {
                continue;
            }
            // Byte p % 8 of rows[p / 8]: the children plane p meets.
            let rows: [u64; PLANE_PACKET / 8] = std::array::from_fn(|h| {
                let (mut m, mut row) = ((live as u32 >> (8 * h)) & 0xFF, 0u64);
                while m != 0 {
                    let p = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let (normal, abs) = (normals[8 * h + p], abs[8 * h + p]);
                    let mut hit = 0u32;
                    for half in 0..2 {
                        let [c, e] = [centre[half], extent[half]];
                        let along = c[0] * normal.x + c[1] * normal.y + c[2] * normal.z;
                        let reach = e[0] * abs.x + e[1] * abs.y + e[2] * abs.z;
                        hit |= along.abs().cmple(reach).bitmask() << (4 * half);
                    }
                    row |= ((hit & shared) as u64) << (8 * p);
                }
                row
            });
            let by_child = rows.map(transpose8);
            for ch in 0..WIDTH {
                let planes = by_child.iter().enumerate().fold(0u16, |m, (h, &b)| {
                    m | ((b >> (8 * ch)) as u8 as u16) << (8 * h)
                });
                if planes == 0 {
                    continue;
                }
                let (first, k) = (node.child[ch], node.count[ch]);
                if k == 0 {
                    stack.push((first, planes));
                } else {
                    (first..first + k as u32).for_each(|slot| leaf(slot as usize, planes));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{random_tree, unit};
    use super::*;
    use crate::test_rng::signed;

    /// Every triangle that crosses a plane at points within `r` of the
    /// origin and above the second plane (found by brute force over every
    /// slot) is offered for that plane, and each slot at most once, for
    /// packets of 1 to 16 planes through a common axis.
    #[test]
    fn the_walk_offers_every_triangle_a_plane_cuts() {
        let mut rng = signed(17);
        let (wide, slots) = random_tree(&mut rng, 3000);
        let (mut checked, mut offered_total) = (0, 0);
        for case in 0..300 {
            let o = unit(&mut rng) * 300.0;
            let n = Vec3::new(rng(), rng(), rng()).normalize_or(Vec3::Z);
            let (t, b) = crate::stages::evaluate::sampling::orthonormal_basis(n);
            let count = 1 + case % PLANE_PACKET;
            let normals: Vec<Vec3> = (0..count)
                .map(|p| {
                    let phi =
                        std::f32::consts::PI * (p as f32 + 0.5 * (rng() + 1.0)) / count as f32;
                    phi.cos() * b - phi.sin() * t
                })
                .collect();
            let r = [40.0, 120.0, f32::INFINITY][case % 3];
            let mut offered = vec![0u16; slots.len()];
            let mut calls = vec![0u8; slots.len()];
            wide.walk_planes(o, (&normals, n), r, |s, planes| {
                offered[s] |= planes;
                calls[s] += 1;
            });
            for (s, tri) in slots.iter().enumerate() {
                assert!(calls[s] <= 1, "slot {s} offered twice");
                let v = [tri.v0, tri.v1, tri.v2].map(|p| Vec3::from_array(p.to_array()) - o);
                for (p, m) in normals.iter().enumerate() {
                    let side = v.map(|q| m.dot(q));
                    let mut ends = Vec::new();
                    for (i, j) in [(0, 1), (1, 2), (2, 0)] {
                        if (side[i] < 0.0) != (side[j] < 0.0) {
                            ends.push(v[i] + (v[j] - v[i]) * (side[i] / (side[i] - side[j])));
                        }
                    }
                    let inside = ends.len() == 2
                        && ends
                            .iter()
                            .all(|q| q.length() < r * 0.999 && n.dot(*q) > 1e-3);
                    if inside {
                        assert!(offered[s] >> p & 1 == 1, "case {case}: slot {s} plane {p}");
                        checked += 1;
                    }
                }
                offered_total += offered[s].count_ones();
            }
        }
        assert!(checked > 1000, "only {checked} crossings checked");
        assert!(
            offered_total < 300 * 3000 * 4,
            "the walk offers nearly everything"
        );
    }
}
