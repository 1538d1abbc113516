//! The packet walk of the decoded tree: up to [`PACKET`] rays from one
//! origin walked together.
//!
//! Why: the rays of a texel share their origin and, in
//! [`crate::stages::evaluate::sampling`]'s coherent order, most of their
//! walk, so a node is fetched, offset by the origin and its children
//! ordered once for all the rays that meet it (see
//! [`super::super::packets`] for the numbers). Each ray keeps its own box
//! test, the same arithmetic as [`Slab::hits`] (bit for bit), eight boxes
//! at once where the CPU has AVX ([`avx`]), else four.

use glam::{Vec3, Vec4};

use super::{Node, Slab, Stack, Wide, WIDTH};

#[cfg(target_arch = "x86_64")]
mod avx;

/// A node's child boxes minus a ray origin, per axis and lane.
struct Relative {
    lo: [[Vec4; 2]; 3],
    hi: [[Vec4; 2]; 3],
    /// Bit i set where slot i holds a child (an empty slot's box is
    /// inverted, which the min/max of [`Slab::hits_relative`] would undo).
    used: u32,
}

impl Relative {
    #[inline(always)]
    fn new(node: &Node, o: &[Vec4; 3]) -> Self {
        let rel = |b: &[[Vec4; 2]; 3]| std::array::from_fn(|axis| b[axis].map(|v| v - o[axis]));
        Relative {
            lo: rel(&node.lo),
            hi: rel(&node.hi),
            used: node.used as u32,
        }
    }
}

impl Slab {
    /// [`Slab::hits`] for a ray from the origin `node`'s boxes were made
    /// relative to ([`Relative`]): the same products, the subtraction
    /// shared by every ray from that origin.
    #[inline(always)]
    fn hits_relative(&self, node: &Relative) -> u32 {
        let mut mask = 0;
        for half in 0..2 {
            let mut near = Vec4::ZERO;
            let mut far = self.t_far;
            for axis in 0..3 {
                let (lo, hi) = (node.lo[axis][half], node.hi[axis][half]);
                // lo ≤ hi in a child's slot, so the products keep or swap
                // their order with the sign of 1/d, as the select of
                // `hits` does, without a branch per ray.
                let (a, b) = (lo * self.inv[axis], hi * self.inv[axis]);
                near = near.max(a.min(b));
                far = far.min(a.max(b));
            }
            mask |= near.cmple(far).bitmask() << (4 * half);
        }
        mask & node.used
    }
}

/// Most rays in one packet of [`Wide::walk_packet`].
pub(in crate::stages::evaluate) const PACKET: usize = 32;

/// A set of a packet's rays, bit r for ray r.
pub(in crate::stages::evaluate) type Rays = u32;

/// [`Relative::new`], eight lanes at a time where `AVX`.
#[inline(always)]
fn relative<const AVX: bool>(node: &Node, o: &[Vec4; 3]) -> Relative {
    #[cfg(target_arch = "x86_64")]
    if AVX {
        // SAFETY: AVX is true only within avx::walk_packet, run only where
        // the CPU has AVX.
        return unsafe { avx::relative(node, o) };
    }
    Relative::new(node, o)
}

/// [`Slab::hits_relative`], eight lanes at a time where `AVX`.
#[inline(always)]
fn hits<const AVX: bool>(slab: &Slab, node: &Relative) -> u32 {
    #[cfg(target_arch = "x86_64")]
    if AVX {
        // SAFETY: as in `relative`.
        return unsafe { avx::hits(slab, node) };
    }
    slab.hits_relative(node)
}

/// Bit c set where byte c of `x` is not zero.
#[inline(always)]
fn nonzero_bytes(x: u64) -> u32 {
    const LOW7: u64 = 0x7F7F_7F7F_7F7F_7F7F;
    // Bit 7 of each byte: set where the byte is not zero.
    let high = (((x & LOW7) + LOW7) | x) & !LOW7;
    // Gather the eight bits 7, 15, ..., 63 into the top byte.
    ((high >> 7).wrapping_mul(0x0102_0408_1020_4080) >> 56) as u32
}

/// Asks for `node`'s cache lines ahead of its visit (x86-64; elsewhere
/// nothing). Why: a pushed child is visited soon, and the decoded tree
/// (240 bytes a node) outgrows the per-core cache on dense meshes.
#[inline(always)]
fn prefetch(node: &Node) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = (node as *const Node).cast::<i8>();
        for line in 0..4 {
            // SAFETY: prefetching is a hint: it reads nothing and cannot fault.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(64 * line)) };
        }
    }
}

/// The 8×8 bit matrix `x` (row r in byte r, column c in bit c of it)
/// transposed: bit r of byte c is bit c of byte r (Hacker's Delight 7–3).
#[inline(always)]
pub(super) fn transpose8(mut x: u64) -> u64 {
    let t = (x ^ (x >> 7)) & 0x00AA_00AA_00AA_00AA;
    x ^= t ^ (t << 7);
    let t = (x ^ (x >> 14)) & 0x0000_CCCC_0000_CCCC;
    x ^= t ^ (t << 14);
    let t = (x ^ (x >> 28)) & 0x0000_0000_F0F0_F0F0;
    x ^ t ^ (t << 28)
}

impl Wide {
    /// [`Wide::walk`] for up to [`PACKET`] rays o + t·d_r from one origin
    /// (BVH coordinates, 0 ≤ t ≤ t_max), walked together: a node is fetched
    /// and its children ordered once for every ray that meets it, each ray
    /// keeping its own box test. Calls `leaf(slot, rays)` for each primitive
    /// slot of the leaves they meet, with the mask (bit r: ray r) of the
    /// still open rays whose box test passed; `leaf` returns the rays of
    /// `rays` it closes, and a closed ray is offered nothing more. Returns
    /// the mask of closed rays. Why: the rays of one texel share their
    /// origin and most of their walk (on dragon-100k's dense tiles, eight
    /// rays in the sampling's coherent order visit 13.6 nodes together
    /// against 75 one by one, sixteen 17 against 150), so the walk's loop
    /// and loads are shared. A ray descends into a child exactly where its
    /// own box test passes, as in [`Wide::walk`], so it is offered every
    /// slot its own walk would offer, until it closes.
    #[inline(always)]
    pub(in crate::stages::evaluate) fn walk_packet(
        &self,
        o: Vec3,
        dirs: &[Vec3],
        t_max: f32,
        leaf: impl FnMut(usize, Rays) -> Rays,
    ) -> Rays {
        #[cfg(target_arch = "x86_64")]
        if self.avx {
            // SAFETY: `avx` is set only where the CPU has AVX (Wide::new).
            return unsafe { avx::walk_packet(self, o, dirs, t_max, leaf) };
        }
        self.walk_packet_with::<false>(o, dirs, t_max, leaf)
    }

    /// [`Wide::walk_packet`], the box tests eight lanes wide where `AVX`
    /// (instantiated only inside [`avx::walk_packet`]), else four.
    #[inline(always)]
    fn walk_packet_with<const AVX: bool>(
        &self,
        o: Vec3,
        dirs: &[Vec3],
        t_max: f32,
        mut leaf: impl FnMut(usize, Rays) -> Rays,
    ) -> Rays {
        let n = dirs.len().min(PACKET);
        if self.nodes.is_empty() || n == 0 {
            return 0;
        }
        let slabs: [Slab; PACKET] =
            std::array::from_fn(|r| Slab::new(o, dirs[r.min(n - 1)], t_max));
        let all = Rays::MAX >> (PACKET - n);
        let mut open = all;
        let octant = slabs[0].octant;
        let mut stack = Stack::new((0u32, all));
        while let Some((index, rays)) = stack.pop() {
            let rays = rays & open;
            if rays == 0 {
                continue;
            }
            let node = &self.nodes[index as usize];
            let relative = relative::<AVX>(node, &slabs[0].o);
            // Row r (byte r % 8 of rows[r / 8]): the children ray r meets.
            // Gathered in a register per eight rays, so that the rays' box
            // tests do not wait on one another through memory.
            let rows: [u64; PACKET / 8] = std::array::from_fn(|h| {
                let (mut m, mut row) = ((rays >> (8 * h)) & 0xFF, 0u64);
                while m != 0 {
                    let r = m.trailing_zeros();
                    m &= m - 1;
                    let hit = hits::<AVX>(&slabs[8 * h + r as usize], &relative) as u64;
                    row |= hit << (8 * r);
                }
                row
            });
            if rows == [0; PACKET / 8] {
                continue;
            }
            // Byte c of each: the rays of its eight that meet child c.
            let by_child = rows.map(transpose8);
            let met = nonzero_bytes(by_child.iter().fold(0, |a, &b| a | b));
            for k in 0..WIDTH {
                let ch = k ^ octant;
                if met >> ch & 1 == 0 {
                    continue;
                }
                let mut live = by_child.iter().enumerate().fold(0, |m, (h, &b)| {
                    m | ((b >> (8 * ch)) as u8 as Rays) << (8 * h)
                }) & open;
                if live == 0 {
                    continue;
                }
                let (first, count) = (node.child[ch], node.count[ch]);
                if count == 0 {
                    stack.push((first, live));
                    prefetch(&self.nodes[first as usize]);
                    continue;
                }
                for slot in first..first + count as u32 {
                    open &= !leaf(slot as usize, live);
                    live &= open;
                    if live == 0 {
                        break;
                    }
                }
                if open == 0 {
                    return all;
                }
            }
        }
        all & !open
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{random_tree, unit};
    use super::*;
    use crate::test_rng::signed;

    #[test]
    fn nonzero_bytes_marks_each_nonzero_byte() {
        let mut rng = signed(5);
        for k in 0..2000 {
            let mut bytes = [0u8; 8];
            for (i, b) in bytes.iter_mut().enumerate() {
                // Zero, one bit (the high one too), or anything.
                *b = match (k + i * 7) % 4 {
                    0 => 0,
                    1 => 1 << ((k + i) % 8),
                    _ => ((rng() * 0.5 + 0.5) * 255.0) as u8,
                };
            }
            let want = bytes
                .iter()
                .enumerate()
                .fold(0, |m, (i, &b)| m | ((b != 0) as u32) << i);
            assert_eq!(nonzero_bytes(u64::from_le_bytes(bytes)), want, "{bytes:?}");
        }
    }

    #[test]
    fn transpose8_swaps_rows_and_columns() {
        let mut rng = signed(3);
        for _ in 0..200 {
            let x = ((rng() as f64 + 1.0) * 2f64.powi(62)) as u64
                ^ ((rng() as f64 + 1.0) * 2f64.powi(30)) as u64;
            let t = transpose8(x);
            for r in 0..8 {
                for c in 0..8 {
                    assert_eq!(
                        (x >> (8 * r + c)) & 1,
                        (t >> (8 * c + r)) & 1,
                        "{x:#x} ({r}, {c})"
                    );
                }
            }
        }
    }

    /// The packet walk offers each ray exactly the slots its own walk could
    /// meet: every truly hit (slot, ray) pair once, none twice, and a ray
    /// once closed nothing more; packets of 1 to [`PACKET`] rays from one origin.
    #[test]
    fn the_packet_walk_offers_each_ray_what_it_meets() {
        let mut rng = signed(17);
        let (wide, slots) = random_tree(&mut rng, 3000);
        let mut checked = 0;
        for p in 0..300 {
            let o = unit(&mut rng) * 300.0;
            let n = 1 + p % PACKET;
            let dirs: Vec<Vec3> = (0..n)
                .map(|r| match (p + r) % 5 {
                    0 => Vec3::X,
                    1 => Vec3::new(0.0, -1.0, 0.0),
                    2 => Vec3::new(rng(), 0.0, rng()).normalize(),
                    _ => Vec3::new(rng(), rng(), rng()).normalize(),
                })
                .collect();
            let t_max = 50.0 + 300.0 * (rng() * 0.5 + 0.5);
            let mut offered = vec![[0u8; PACKET]; slots.len()];
            let closed = wide.walk_packet(o, &dirs, t_max, |s, rays| {
                assert!(
                    rays != 0 && rays.checked_shr(n as u32).unwrap_or(0) == 0,
                    "mask {rays:#b} for {n} rays"
                );
                for r in 0..n {
                    offered[s][r] += ((rays >> r) & 1) as u8;
                }
                0
            });
            assert_eq!(closed, 0);
            for (s, t) in slots.iter().enumerate() {
                for (r, d) in dirs.iter().enumerate() {
                    assert!(offered[s][r] <= 1, "slot {s} offered twice to ray {r}");
                    let ray =
                        obvhs::ray::Ray::new(o.to_array().into(), d.to_array().into(), 0.0, t_max);
                    if t.intersect(&ray) < t_max {
                        assert_eq!(
                            offered[s][r], 1,
                            "packet {p}: slot {s} not offered to ray {r}"
                        );
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 200, "only {checked} hits checked");
        // Closing: a ray closed at its first slot is offered nothing more.
        let dirs = [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X];
        let mut after = [0u32; 4];
        let mut seen: Rays = 0;
        let closed = wide.walk_packet(Vec3::splat(150.0), &dirs, 1e6, |_, rays| {
            for r in 0..4 {
                if rays >> r & 1 == 1 && seen >> r & 1 == 1 {
                    after[r] += 1;
                }
            }
            seen |= rays;
            rays & 0b0101
        });
        assert_eq!(after[0] + after[2], 0, "closed rays offered {after:?}");
        assert_eq!(closed & 0b1010, 0);
        assert_eq!(closed, seen & 0b0101);
    }

    /// The AVX box tests give the SSE ones' masks, bit for bit: every
    /// node's mask for random rays from random origins, on a tree whose
    /// nodes have empty slots too. (Where the CPU lacks AVX the packet walk
    /// never takes that path, and this test checks nothing; it says so.)
    #[test]
    fn the_avx_box_test_is_the_sse_one() {
        #[cfg(target_arch = "x86_64")]
        {
            if !std::arch::is_x86_feature_detected!("avx") {
                eprintln!("no AVX on this CPU: the AVX box test is not run");
                return;
            }
            let mut rng = signed(23);
            let (wide, _) = random_tree(&mut rng, 2000);
            let empty = wide.nodes.iter().filter(|n| n.used != 0xFF).count();
            assert!(empty > 0, "no node with an empty slot");
            let (mut met, mut tested) = (0u32, 0u32);
            for r in 0..3000 {
                let o = Vec4::from((unit(&mut rng) * 300.0, 0.0));
                let d = match r % 3 {
                    0 => Vec3::new(rng(), 0.0, rng()).normalize_or(Vec3::X),
                    _ => Vec3::new(rng(), rng(), rng()).normalize_or(Vec3::Y),
                };
                let slab = Slab::new(o.truncate(), d, 50.0 + 300.0 * rng().abs());
                for node in wide.nodes.iter().step_by(7) {
                    let sse = Relative::new(node, &slab.o);
                    // SAFETY: the CPU has AVX (checked above).
                    let (rel, mask) = unsafe {
                        let rel = avx::relative(node, &slab.o);
                        let mask = avx::hits(&slab, &rel);
                        (rel, mask)
                    };
                    assert_eq!(
                        rel.lo.map(|a| a.map(|v| v.to_array())),
                        sse.lo.map(|a| a.map(|v| v.to_array()))
                    );
                    assert_eq!(
                        rel.hi.map(|a| a.map(|v| v.to_array())),
                        sse.hi.map(|a| a.map(|v| v.to_array()))
                    );
                    assert_eq!(mask, slab.hits_relative(&sse), "ray {r}");
                    met += mask.count_ones();
                    tested += 1;
                }
            }
            assert!(met > tested / 10, "{met} boxes met in {tested} nodes");
        }
    }
}
