//! The highest occluder point seen from a point: the walk behind
//! [`crate::stages::evaluate::cap`]'s open cap.
//!
//! Why: a dense tile's rays spend most of their time proving directions
//! open (80% of them on stanford-dragon-100k at δ = 10%). Where no
//! occluder point within δ lies above elevation z (cosine from the
//! texel's normal), every direction steeper than that is open, and only
//! the band below needs rays. This walk finds that z, or says it is at
//! least `stop`, with a box bound that prunes most of the tree: a box
//! wholly under the tangent plane, out of reach, or seen lower than the
//! best point found so far holds nothing higher.

use glam::{Vec3, Vec4};

use super::{Stack, Wide, WIDTH};

impl Wide {
    /// The largest `leaf(slot)` over the primitive slots of the leaves that
    /// may hold a point p with n·(p − o) > 0 within distance `r` of `o`
    /// (BVH coordinates; `n` unit; `r` infinite: any), at least 0; or
    /// `None` as soon as it reaches `stop`. `leaf(slot, z)` gives an upper
    /// bound of n·(p − o)/|p − o| over its triangle, or any value up to the
    /// best so far, z, where it proves the triangle no higher. A leaf is
    /// skipped only where its box proves that no point of it within `r`
    /// lies higher than the best value so far (a decoded box contains its
    /// child's true box), so the result is the largest value over every
    /// triangle that matters.
    ///
    /// `start` is a known lower bound of that largest value: `leaf(slot, 0)`
    /// of a slot the walk would offer (a witness, such as the slot that set
    /// the previous texel's value), or 0. Starting from it prunes from the
    /// first node what the walk would prune once it had found that slot, so
    /// the result is the same value up to rounding (a leaf value may pass
    /// its box's bound by an ulp, and then which of two slots sets the
    /// result can depend on the order). Returns, with the value (None where it
    /// reaches `stop`), the slot whose leaf value set it (None where that
    /// was `start`, or nothing rose above 0).
    pub(in crate::stages::evaluate) fn highest(
        &self,
        o: Vec3,
        n: Vec3,
        r: f32,
        (stop, start): (f32, f32),
        mut leaf: impl FnMut(usize, f32) -> f32,
    ) -> (Option<f32>, Option<usize>) {
        let mut z = start.max(0.0);
        let mut best = None;
        if z >= stop {
            return (None, None);
        }
        if self.nodes.is_empty() {
            return (Some(z), None);
        }
        let r2 = Vec4::splat(r * r);
        // Each pending node with its box's highest rise and squared
        // distance, so that a node pushed before z rose can be dropped.
        let mut stack = Stack::new((0u32, f32::INFINITY, 0.0f32));
        while let Some((index, rise, gap2)) = stack.pop() {
            if rise * rise <= z * z * gap2 {
                continue;
            }
            let node = &self.nodes[index as usize];
            // Per child: the highest n·(p − o) over its box, the squared
            // distance from o to it, whether it may hold a point higher than
            // the best so far within r, and its order key.
            let mut keys = [0f32; WIDTH];
            let (mut rises, mut gaps) = ([0f32; WIDTH], [0f32; WIDTH]);
            let mut meets = 0u32;
            let zz = Vec4::splat(z * z);
            for half in 0..2 {
                let box4 = node.half_from(half, o, n);
                let (hi_n, dist2) = (box4.rise, box4.gap2);
                let diag2 = (0..3).fold(Vec4::ZERO, |d, axis| {
                    let side = box4.hi[axis] - box4.lo[axis];
                    d + side * side
                });
                // Above the best so far: n·p > z·|p| for some p of the box,
                // which needs hi_n > z · dist (both sides ≥ 0).
                let rise2 = hi_n * hi_n;
                let above = hi_n.cmpgt(Vec4::ZERO) & rise2.cmpgt(zz * dist2);
                meets |= (above & dist2.cmple(r2)).bitmask() << (4 * half);
                // About the bound's square, hi_n² / dist², the box's size
                // added so that the boxes about the origin (mostly its own
                // surface) do not all come first: a high point found early
                // prunes the rest, and `stop` comes sooner. Only the order.
                let key = rise2 / (dist2 + diag2 * 0.25);
                keys[4 * half..4 * half + 4].copy_from_slice(&key.to_array());
                rises[4 * half..4 * half + 4].copy_from_slice(&hi_n.to_array());
                gaps[4 * half..4 * half + 4].copy_from_slice(&dist2.to_array());
            }
            meets &= node.used as u32;
            let mut order = [0usize; WIDTH];
            let mut count = 0;
            let mut m = meets;
            while m != 0 {
                let c = m.trailing_zeros() as usize;
                m &= m - 1;
                let mut at = count;
                while at > 0 && keys[order[at - 1]] > keys[c] {
                    order[at] = order[at - 1];
                    at -= 1;
                }
                order[at] = c;
                count += 1;
            }
            // Leaves in order, steepest first; internal children pushed so
            // that the steepest pops first.
            for &ch in order[..count].iter().rev() {
                let (first, k) = (node.child[ch], node.count[ch]);
                if k != 0 {
                    for slot in first..first + k as u32 {
                        let value = leaf(slot as usize, z);
                        if value > z {
                            (z, best) = (value, Some(slot as usize));
                            if z >= stop {
                                return (None, best);
                            }
                        }
                    }
                }
            }
            for &ch in &order[..count] {
                if node.count[ch] == 0 {
                    stack.push((node.child[ch], rises[ch], gaps[ch]));
                }
            }
        }
        (Some(z), best)
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{random_tree, unit};
    use super::*;
    use crate::test_rng::signed;

    /// The walk's value is at least the largest leaf value over every slot
    /// whose triangle has a corner above the plane within `r` (brute force
    /// over all slots with the same per-slot value), below `stop`; or None,
    /// where some slot reaches `stop`.
    #[test]
    fn the_walk_finds_the_highest_slot_that_matters() {
        let mut rng = signed(29);
        let (wide, slots) = random_tree(&mut rng, 3000);
        // The per-slot value: the highest corner's elevation, which a
        // triangle within r, above the plane, always reaches or passes.
        let corners = |s: usize| {
            let t = slots[s];
            [t.v0, t.v1, t.v2].map(|p| Vec3::from_array(p.to_array()))
        };
        let (mut found, mut stopped) = (0, 0);
        for case in 0..400 {
            let o = unit(&mut rng) * 300.0;
            let n = Vec3::new(rng(), rng(), rng()).normalize_or(Vec3::Z);
            let r = [30.0, 80.0, f32::INFINITY][case % 3];
            let stop = [0.5, 0.9, 2.0][case % 3];
            let value = |s: usize| {
                corners(s)
                    .iter()
                    .map(|&p| n.dot(p - o) / (p - o).length())
                    .fold(f32::MIN, f32::max)
            };
            // Brute force: slots with a corner within r and above the plane
            // (corners stand in for the triangle: the walk may offer more,
            // never fewer, and offering more cannot lower the maximum).
            let want = (0..slots.len())
                .filter(|&s| {
                    corners(s)
                        .iter()
                        .any(|&p| (p - o).length() <= r && n.dot(p - o) > 0.0)
                })
                .map(value)
                .fold(0.0f32, f32::max);
            let got = wide.highest(o, n, r, (stop, 0.0), |s, _| value(s)).0;
            match got {
                None => {
                    // Stopped at a slot it was offered (a leaf's slots come
                    // together, so not always one within r).
                    let any = (0..slots.len()).map(value).fold(f32::MIN, f32::max);
                    assert!(
                        any >= stop,
                        "case {case}: stopped, but no slot reaches {stop}"
                    );
                    stopped += 1;
                }
                Some(z) => {
                    assert!(z >= want, "case {case}: {z} below the brute force's {want}");
                    assert!(z < stop, "case {case}: {z} past stop {stop}");
                    found += 1;
                }
            }
        }
        assert!(
            found > 100 && stopped > 50,
            "found {found}, stopped {stopped}"
        );
    }
}
