//! The occluders' BVH with its child boxes in plain f32, for the rays' traversal.
//!
//! Why: obvhs builds a compressed wide BVH (CWBVH, Ylitie et al. 2017), whose
//! eight child boxes per node are stored as bytes on a per-node grid, a
//! layout made for a GPU's memory bandwidth. On the CPU each node visit
//! first turns 48 bytes back into floats (obvhs' own note calls that the
//! most expensive part of its box test), and its traversal calls our
//! triangle test through a closure. The rays of a dense
//! tile visit about 9 nodes and 5 triangles each (stanford-dragon-100k at
//! 256²), so the node visit is the cost of a ray. This module decodes each
//! node's child boxes once, at build, into two lanes of four `Vec4`s per
//! plane (SIMD where glam has it: SSE2, NEON, wasm's simd128), and walks the same tree with
//! a fixed stack, the leaf test inlined into the walk; [`packet`] walks up
//! to [`PACKET`] (32) rays from one origin together.
//!
//! Exactness: the tree, its leaves and the triangles they hold are obvhs'.
//! A decoded box is the quantized one, `q · 2^e + p`, which contains its
//! child's true box (the quantization rounds outward and f32 rounding is
//! monotone), widened by two ulps on each side. The slab test takes the far
//! distance times 1 + 2γ₃ (Ize 2013, "Robust BVH ray traversal"), starts at
//! t = 0, and replaces a direction component of magnitude below 1e−30 by
//! ±1e−30 rather than dividing by it, so a box a ray can meet within t_max is
//! never skipped; the hit itself is decided by the caller's exact triangle
//! test. Which boxes a ray visits, and in which order, can differ from
//! obvhs' walk (which clamps 1/d at 1/ε and skips boxes ending within 1e−4
//! of the origin), but every triangle the ray can hit is offered, and the
//! answers of any-hit and every-hit queries do not depend on the order.

use std::mem::MaybeUninit;

use glam::{Vec3, Vec4};

mod cap;
mod packet;
mod plane;
pub(super) use packet::{Rays, PACKET};
pub(super) use plane::PLANE_PACKET;

/// Children per node.
const WIDTH: usize = 8;

/// Most pending children the walk can hold: obvhs keeps its CWBVH under 32
/// levels ([`Wide::new`] checks), and a level leaves at most 7 siblings.
const STACK: usize = 256;

/// A walk's stack of pending nodes: [`STACK`] entries, none written before
/// it is pushed. Why: the walks ran with `[x; STACK]` arrays, and zeroing
/// 256 entries was a visible share of every packet walk (the merged
/// engine's dense tiles take 32 packets a texel, each a few dozen nodes).
pub(super) struct Stack<T: Copy> {
    items: [MaybeUninit<T>; STACK],
    top: usize,
}

impl<T: Copy> Stack<T> {
    /// A stack holding `first`.
    #[inline(always)]
    pub(super) fn new(first: T) -> Self {
        let mut items = [MaybeUninit::uninit(); STACK];
        items[0].write(first);
        Stack { items, top: 1 }
    }

    /// Pushes `item` (panics past [`STACK`] entries, which a tree that
    /// [`Wide::new`] decoded cannot reach).
    #[inline(always)]
    pub(super) fn push(&mut self, item: T) {
        self.items[self.top].write(item);
        self.top += 1;
    }

    /// The last item pushed and not yet popped.
    #[inline(always)]
    pub(super) fn pop(&mut self) -> Option<T> {
        self.top = self.top.checked_sub(1)?;
        // SAFETY: every entry below the old top was written by `new` or
        // `push`, and `top` only grows through `push`.
        Some(unsafe { self.items[self.top].assume_init() })
    }
}

/// One node: its children's boxes by axis, lanes 0–3 and 4–7, and what each
/// child is.
#[derive(Clone, Copy)]
#[repr(C, align(16))]
struct Node {
    lo: [[Vec4; 2]; 3],
    hi: [[Vec4; 2]; 3],
    /// Internal child: its node index. Leaf child: its first primitive slot.
    child: [u32; WIDTH],
    /// Primitives of a leaf child (1–3); 0 for an internal child; an empty
    /// slot has an empty box and is never met.
    count: [u8; WIDTH],
    /// Bit i set where slot i holds a child.
    used: u8,
}

/// Four of a node's child boxes (lanes `half`) relative to a point o, and
/// what the plane and cap walks test them by: per axis their low and high
/// sides, the highest n·(p − o) over each box and its squared distance
/// from o.
struct Half {
    lo: [Vec4; 3],
    hi: [Vec4; 3],
    rise: Vec4,
    gap2: Vec4,
}

impl Node {
    /// [`Half`] of lanes `half` seen from `o` along `n`.
    #[inline(always)]
    fn half_from(&self, half: usize, o: Vec3, n: Vec3) -> Half {
        let (mut rise, mut gap2) = (Vec4::ZERO, Vec4::ZERO);
        let lo: [Vec4; 3] = std::array::from_fn(|axis| self.lo[axis][half] - Vec4::splat(o[axis]));
        let hi: [Vec4; 3] = std::array::from_fn(|axis| self.hi[axis][half] - Vec4::splat(o[axis]));
        for axis in 0..3 {
            rise += Vec4::splat(n[axis]) * if n[axis] >= 0.0 { hi[axis] } else { lo[axis] };
            let gap = Vec4::ZERO.max(lo[axis]).max(-hi[axis]);
            gap2 += gap * gap;
        }
        Half { lo, hi, rise, gap2 }
    }
}

/// obvhs' CWBVH with its child boxes decoded (see the module docs).
pub(super) struct Wide {
    nodes: Vec<Node>,
    /// Whether the packet walk may use AVX (the CPU has it).
    avx: bool,
}

impl Wide {
    /// Whether the packet walk uses AVX (the CPU has it): the triangle
    /// lanes ([`super::triangle::Lanes`]) then may too.
    pub(super) fn avx(&self) -> bool {
        self.avx
    }
}

/// A ray prepared for the slab test, in the BVH's coordinates.
struct Slab {
    o: [Vec4; 3],
    inv: [Vec4; 3],
    neg: [bool; 3],
    /// obvhs' traversal order key: bit 2, 1, 0 set where d.x, d.y, d.z ≥ 0.
    octant: usize,
    t_far: Vec4,
}

impl Slab {
    fn new(o: Vec3, d: Vec3, t_max: f32) -> Self {
        let inv = |x: f32| {
            let x = if x.abs() < 1e-30 {
                1e-30f32.copysign(x)
            } else {
                x
            };
            1.0 / x
        };
        let inv = [inv(d.x), inv(d.y), inv(d.z)];
        // γ₃ = 3u / (1 − 3u), u = 2⁻²⁴: the far distance's rounding bound.
        let robust = 1.0 + 2.0 * (3.0 * f32::EPSILON / 2.0) / (1.0 - 3.0 * f32::EPSILON / 2.0);
        Slab {
            o: [Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z)],
            inv: inv.map(Vec4::splat),
            neg: inv.map(|i| i < 0.0),
            octant: (inv[0] >= 0.0) as usize * 4
                + (inv[1] >= 0.0) as usize * 2
                + (inv[2] >= 0.0) as usize,
            t_far: Vec4::splat(t_max * robust),
        }
    }

    /// Bit i set where the ray meets child i's box for 0 ≤ t ≤ t_max.
    #[inline(always)]
    fn hits(&self, node: &Node) -> u32 {
        let mut mask = 0;
        for half in 0..2 {
            let mut near = Vec4::ZERO;
            let mut far = self.t_far;
            for axis in 0..3 {
                let (lo, hi) = (node.lo[axis][half], node.hi[axis][half]);
                let (a, b) = if self.neg[axis] { (hi, lo) } else { (lo, hi) };
                near = near.max((a - self.o[axis]) * self.inv[axis]);
                far = far.min((b - self.o[axis]) * self.inv[axis]);
            }
            mask |= near.cmple(far).bitmask() << (4 * half);
        }
        mask
    }
}

impl Wide {
    /// The decoded copy of `bvh`, or None where its depth could overflow the
    /// walk's stack (obvhs' own traversal allows fewer levels).
    pub(super) fn new(bvh: &obvhs::cwbvh::CwBvh) -> Option<Self> {
        let widen_lo = |x: f32| x.next_down().next_down();
        let widen_hi = |x: f32| x.next_up().next_up();
        let mut nodes = Vec::with_capacity(bvh.nodes.len());
        for n in &bvh.nodes {
            let mut lo = [[f32::INFINITY; WIDTH]; 3];
            let mut hi = [[f32::NEG_INFINITY; WIDTH]; 3];
            let mut child = [u32::MAX; WIDTH];
            let mut count = [0u8; WIDTH];
            for ch in 0..WIDTH {
                if n.is_child_empty(ch) {
                    continue;
                }
                let b = n.child_aabb(ch);
                for axis in 0..3 {
                    lo[axis][ch] = widen_lo(b.min[axis]);
                    hi[axis][ch] = widen_hi(b.max[axis]);
                }
                if n.is_leaf(ch) {
                    let (start, k) = n.child_primitives(ch);
                    child[ch] = start;
                    count[ch] = k as u8;
                } else {
                    child[ch] = n.child_node_index(ch);
                }
            }
            let lanes = |a: [f32; WIDTH]| [Vec4::from_slice(&a[..4]), Vec4::from_slice(&a[4..])];
            nodes.push(Node {
                lo: lo.map(lanes),
                hi: hi.map(lanes),
                used: (0..WIDTH).fold(0, |m, ch| m | ((!n.is_child_empty(ch) as u8) << ch)),
                child,
                count,
            });
        }
        #[cfg(target_arch = "x86_64")]
        let avx = std::arch::is_x86_feature_detected!("avx");
        #[cfg(not(target_arch = "x86_64"))]
        let avx = false;
        let wide = Wide { nodes, avx };
        (wide.depth() * (WIDTH - 1) < STACK).then_some(wide)
    }

    /// Levels below the root (0 for none).
    fn depth(&self) -> usize {
        let mut deepest = 0;
        let mut pending = vec![(0u32, 0usize)];
        while let Some((i, level)) = pending.pop() {
            deepest = deepest.max(level);
            let n = &self.nodes[i as usize];
            for ch in 0..WIDTH {
                if n.count[ch] == 0 && n.child[ch] != u32::MAX {
                    pending.push((n.child[ch], level + 1));
                }
            }
        }
        deepest
    }

    /// Walks the boxes the ray o + t·d (BVH coordinates, 0 ≤ t ≤ t_max)
    /// meets and calls `leaf(slot)` for each primitive slot of their leaves,
    /// until it returns true; returns whether it did. Every slot whose box
    /// the ray meets is offered (see the module docs), in no set order.
    #[inline(always)]
    pub(super) fn walk(
        &self,
        o: Vec3,
        d: Vec3,
        t_max: f32,
        mut leaf: impl FnMut(usize) -> bool,
    ) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let slab = Slab::new(o, d, t_max);
        let mut stack = Stack::new(0u32); // the root
        while let Some(index) = stack.pop() {
            let node = &self.nodes[index as usize];
            let mask = slab.hits(node);
            if mask == 0 {
                continue;
            }
            // obvhs places children so that slot k ^ inv, k = 7, 6, …, 0, runs
            // near to far along a ray of octant inv: pushed far first, the
            // nearest is walked next.
            for k in 0..WIDTH {
                let ch = k ^ slab.octant;
                if mask & (1 << ch) == 0 {
                    continue;
                }
                let (first, k) = (node.child[ch], node.count[ch]);
                if k == 0 {
                    stack.push(first);
                    continue;
                }
                for slot in first..first + k as u32 {
                    if leaf(slot as usize) {
                        return true;
                    }
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::signed;

    /// A point with coordinates in [0, 1) from `rng` (values in [−1, 1)).
    pub(super) fn unit(rng: &mut impl FnMut() -> f32) -> Vec3 {
        Vec3::new(rng(), rng(), rng()) * 0.5 + 0.5
    }

    pub(super) fn random_tris(
        rng: &mut impl FnMut() -> f32,
        n: usize,
    ) -> Vec<obvhs::triangle::Triangle> {
        (0..n)
            .map(|_| {
                let c = unit(rng) * 300.0;
                let mut p = || glam_obvhs::Vec3A::from((c + unit(rng) * 40.0 - 20.0).to_array());
                obvhs::triangle::Triangle {
                    v0: p(),
                    v1: p(),
                    v2: p(),
                }
            })
            .collect()
    }

    /// The decoded tree over `n` random triangles, and the triangle of
    /// each primitive slot.
    pub(super) fn random_tree(
        rng: &mut impl FnMut() -> f32,
        n: usize,
    ) -> (Wide, Vec<obvhs::triangle::Triangle>) {
        let tris = random_tris(rng, n);
        let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(
            &tris,
            obvhs::BvhBuildParams::medium_build(),
            &mut std::time::Duration::default(),
        );
        let wide = Wide::new(&bvh).expect("a shallow tree");
        let slots = bvh
            .primitive_indices
            .iter()
            .map(|&i| tris[i as usize])
            .collect();
        (wide, slots)
    }

    /// Every slot whose triangle the ray truly meets within t_max (tested
    /// by brute force over all slots) is offered by the walk, and the walk
    /// offers each slot at most once, on random rays, axis-aligned ones and
    /// ones with a zero component among them.
    #[test]
    fn the_walk_offers_every_triangle_a_ray_meets() {
        let mut rng = signed(11);
        let (wide, slots) = random_tree(&mut rng, 3000);
        let mut checked = 0;
        for r in 0..2000 {
            let o = unit(&mut rng) * 300.0;
            let d = match r % 4 {
                0 => Vec3::X,
                1 => Vec3::new(0.0, -1.0, 0.0) + Vec3::ZERO,
                2 => Vec3::new(rng(), 0.0, rng()).normalize(),
                _ => Vec3::new(rng(), rng(), rng()).normalize(),
            };
            let t_max = 50.0 + 300.0 * (rng() * 0.5 + 0.5);
            let ray = obvhs::ray::Ray::new(o.to_array().into(), d.to_array().into(), 0.0, t_max);
            let mut offered = vec![0u8; slots.len()];
            wide.walk(o, d, t_max, |s| {
                offered[s] += 1;
                false
            });
            for (s, t) in slots.iter().enumerate() {
                assert!(offered[s] <= 1, "slot {s} offered twice");
                let hit = t.intersect(&ray);
                if hit < t_max {
                    assert_eq!(
                        offered[s], 1,
                        "ray {r}: slot {s} met at t = {hit} not offered"
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 500, "only {checked} hits checked");
        // Stopping: the walk returns true at the first slot `leaf` accepts.
        let o = Vec3::splat(150.0);
        let mut calls = 0;
        let stopped = wide.walk(o, Vec3::X, 1e6, |_| {
            calls += 1;
            true
        });
        assert!(
            stopped && calls == 1,
            "stopped {stopped} after {calls} calls"
        );
    }

    /// The ray tracer's scene walks the decoded tree: a scene of 20,000
    /// triangles fits its stack.
    #[test]
    fn the_scene_walks_the_decoded_tree() {
        let mut rng = signed(5);
        let tris: Vec<[Vec3; 3]> = random_tris(&mut rng, 20_000)
            .iter()
            .map(|t| [t.v0, t.v1, t.v2].map(|p| Vec3::from_array(p.to_array())))
            .collect();
        assert!(super::super::raytrace::Scene::new(&tris).walks_decoded());
    }
}
