//! A spatial index over the live tiles' world-space boxes: the tiles an
//! occluder may reach, without testing every tile.
//!
//! Why: the plan used to box-test every occluder against every live tile,
//! occluders × tiles tests (100k × 15k on dragon-100k at 1024², a fifth of
//! the bake). The index is a BVH over the tile boxes, built by obvhs (PLOC,
//! then reinsertion) and flattened into this crate's [`Aabb`]s: obvhs' own
//! traversal asserts a depth bound that its builder does not always keep
//! (a 105-deep tree on sample-room against a bound of 102). A traversal
//! visits the nodes for which the caller's `may_hold(node box)` is true and
//! returns every tile of the leaves it reaches: a superset of the tiles the
//! test passes whenever the test is monotone under containment (a box inside
//! a rejected node box is rejected too; each node's box is the min/max union
//! of its children's, which holds them exactly). The plan passes its
//! box-overlap test with the occluder's volume bounds, which is, and still
//! applies every rule to every candidate, so the plan is the exhaustive
//! loop's, pair for pair. Boxes with a non-finite coordinate, or one beyond
//! ±[`BOUND`], stay out of the tree (the builder does arithmetic on them)
//! and are candidates for every query. Candidates come back ascending, from
//! a bit set.

use obvhs::{aabb::Aabb as BvhAabb, BvhBuildParams};

use crate::scene::Aabb;

/// The largest coordinate magnitude of a box in the tree.
pub(super) const BOUND: f32 = 1e30;

/// One node of the flattened tree.
#[derive(Clone, Copy, Debug)]
struct Node {
    /// Holds every box below the node.
    bounds: Aabb,
    /// Inner node (`count == 0`): index of the left child, the right one
    /// follows. Leaf: first entry of [`TileIndex::leaf_boxes`].
    first: u32,
    /// Boxes in the leaf (0: inner node).
    count: u32,
}

/// The tile boxes of one plan, indexed.
pub(super) struct TileIndex {
    /// The tree, root first (empty: no box in the tree).
    nodes: Vec<Node>,
    /// Positions, among the boxes given to [`TileIndex::new`], of the leaves' boxes.
    leaf_boxes: Vec<u32>,
    /// Positions of the boxes kept out of the tree, ascending.
    always: Vec<u32>,
    /// How many boxes were given.
    len: usize,
}

/// A query's scratch: the traversal stack and the candidates as bits.
#[derive(Default)]
pub(super) struct Scratch {
    stack: Vec<u32>,
    bits: Vec<u64>,
}

impl Scratch {
    /// The candidates of the last query, ascending, clearing them as it goes
    /// (consume it to the end before the next query).
    pub(super) fn drain(&mut self) -> impl Iterator<Item = u32> + '_ {
        self.bits.iter_mut().enumerate().flat_map(|(w, word)| {
            let mut bits = std::mem::take(word);
            std::iter::from_fn(move || {
                (bits != 0).then(|| {
                    let b = bits.trailing_zeros();
                    bits &= bits - 1;
                    w as u32 * 64 + b
                })
            })
        })
    }

    fn set(&mut self, k: u32) {
        self.bits[k as usize / 64] |= 1 << (k % 64);
    }
}

/// obvhs uses its own glam version: go through arrays.
fn to_bvh(b: &Aabb) -> BvhAabb {
    BvhAabb::new(b.min.to_array().into(), b.max.to_array().into())
}

fn from_bvh(b: &BvhAabb) -> Aabb {
    Aabb {
        min: b.min.to_array().into(),
        max: b.max.to_array().into(),
    }
}

impl TileIndex {
    /// Indexes `boxes`; queries answer with positions in it.
    pub(super) fn new<'a>(boxes: impl IntoIterator<Item = &'a Aabb>) -> TileIndex {
        let (mut ids, mut always, mut prims) = (Vec::new(), Vec::new(), Vec::new());
        let mut len = 0;
        for (k, b) in boxes.into_iter().enumerate() {
            len += 1;
            let inside = |v: glam::Vec3| v.is_finite() && v.abs().max_element() <= BOUND;
            if inside(b.min) && inside(b.max) {
                ids.push(k as u32);
                prims.push(to_bvh(b));
            } else {
                always.push(k as u32);
            }
        }
        let (mut nodes, mut leaf_boxes) = (Vec::new(), Vec::new());
        if !prims.is_empty() {
            let bvh = obvhs::bvh2::builder::build_bvh2(
                &prims,
                BvhBuildParams::fast_build(),
                &mut Default::default(),
            );
            // Depth first from the root, children kept side by side.
            let mut todo = vec![(0usize, 0usize)];
            nodes.push(Node {
                bounds: Aabb::EMPTY,
                first: 0,
                count: 0,
            });
            while let Some((from, to)) = todo.pop() {
                let node = &bvh.nodes[from];
                let bounds = from_bvh(node.aabb());
                if node.is_leaf() {
                    let first = node.first_index as usize;
                    let prims = &bvh.primitive_indices[first..first + node.prim_count as usize];
                    nodes[to] = Node {
                        bounds,
                        first: leaf_boxes.len() as u32,
                        count: prims.len() as u32,
                    };
                    leaf_boxes.extend(prims.iter().map(|&p| ids[p as usize]));
                } else {
                    let left = nodes.len();
                    nodes[to] = Node {
                        bounds,
                        first: left as u32,
                        count: 0,
                    };
                    nodes.extend([nodes[to]; 2]);
                    todo.push((node.first_index as usize, left));
                    todo.push((node.first_index as usize + 1, left + 1));
                }
            }
        }
        TileIndex {
            nodes,
            leaf_boxes,
            always,
            len,
        }
    }

    /// Leaves in `scratch` (see [`Scratch::drain`]) every box of the leaves
    /// reached through nodes whose box passes `may_hold`, and the boxes kept
    /// out of the tree. If `may_hold(b)` implies `may_hold(c)` for every box
    /// `c` that holds `b`, every box `b` with `may_hold(b)` is among them.
    pub(super) fn candidates(&self, may_hold: impl Fn(&Aabb) -> bool, scratch: &mut Scratch) {
        scratch.bits.resize(self.len.div_ceil(64), 0);
        for &k in &self.always {
            scratch.set(k);
        }
        if self.nodes.is_empty() || !may_hold(&self.nodes[0].bounds) {
            return;
        }
        scratch.stack.clear();
        scratch.stack.push(0);
        while let Some(i) = scratch.stack.pop() {
            let node = self.nodes[i as usize];
            if node.count > 0 {
                let (first, count) = (node.first as usize, node.count as usize);
                for k in first..first + count {
                    let b = self.leaf_boxes[k];
                    scratch.set(b);
                }
                continue;
            }
            for child in [node.first, node.first + 1] {
                if may_hold(&self.nodes[child as usize].bounds) {
                    scratch.stack.push(child);
                }
            }
        }
    }

    /// Calls `f(k)` for each box `k` kept out of the tree, then for every box
    /// of the leaves reached through nodes whose box passes `may_hold` (the
    /// same boxes as [`TileIndex::candidates`], each once, in no set order),
    /// until `f` returns false.
    pub(super) fn visit(
        &self,
        may_hold: impl Fn(&Aabb) -> bool,
        stack: &mut Vec<u32>,
        mut f: impl FnMut(u32) -> bool,
    ) {
        if !self.always.iter().all(|&k| f(k)) {
            return;
        }
        if self.nodes.is_empty() || !may_hold(&self.nodes[0].bounds) {
            return;
        }
        stack.clear();
        stack.push(0);
        while let Some(i) = stack.pop() {
            let node = self.nodes[i as usize];
            if node.count > 0 {
                let (first, count) = (node.first as usize, node.count as usize);
                if !self.leaf_boxes[first..first + count].iter().all(|&b| f(b)) {
                    return;
                }
                continue;
            }
            for child in [node.first, node.first + 1] {
                if may_hold(&self.nodes[child as usize].bounds) {
                    stack.push(child);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn overlaps(a: &Aabb, b: &Aabb) -> bool {
        a.min.cmple(b.max).all() && b.min.cmple(a.max).all()
    }

    fn random_box(rnd: &mut impl FnMut() -> f32, scale: f32, size: f32) -> Aabb {
        let c = Vec3::new(rnd(), rnd(), rnd()) * scale;
        // Some boxes flat on an axis (a floor, a wall), some points.
        let h = Vec3::new(rnd().abs(), rnd().abs(), rnd().abs()) * size;
        let h = Vec3::select(
            Vec3::new(rnd(), rnd(), rnd()).cmplt(Vec3::splat(-0.6)),
            Vec3::ZERO,
            h,
        );
        Aabb {
            min: c - h,
            max: c + h,
        }
    }

    /// Every box that overlaps the query is among the candidates, which are
    /// ascending and unique, and the index prunes most of the others.
    #[test]
    fn candidates_hold_every_overlapping_box() {
        let mut rnd = crate::test_rng::signed(0x7113u64);
        for (n, size) in [(0, 0.1), (1, 0.1), (7, 0.3), (300, 0.05), (5000, 0.02)] {
            let boxes: Vec<Aabb> = (0..n).map(|_| random_box(&mut rnd, 1.0, size)).collect();
            let index = TileIndex::new(&boxes);
            let (mut scratch, mut found, mut tested) = (Scratch::default(), 0, 0);
            for k in 0..2000 {
                let query = if k % 10 == 0 {
                    // Queries that share a face or a corner with a box exactly.
                    let b = boxes.get(k % n.max(1)).copied().unwrap_or(Aabb::EMPTY);
                    Aabb {
                        min: b.max,
                        max: b.max + 0.1,
                    }
                } else {
                    random_box(&mut rnd, 1.2, 0.2)
                };
                index.candidates(|b| overlaps(&query, b), &mut scratch);
                let out: Vec<u32> = scratch.drain().collect();
                assert!(
                    out.windows(2).all(|w| w[0] < w[1]),
                    "not ascending: {out:?}"
                );
                let want: Vec<u32> = (0..n as u32)
                    .filter(|&i| overlaps(&query, &boxes[i as usize]))
                    .collect();
                assert!(
                    want.iter().all(|i| out.binary_search(i).is_ok()),
                    "missed a box"
                );
                found += want.len();
                tested += out.len();
            }
            if n >= 300 {
                assert!(
                    found > 0 && tested < 4 * found + 2000 * 16,
                    "{tested} for {found}"
                );
            }
        }
    }

    /// `visit` sees the candidates' boxes, each once, and stops when asked.
    #[test]
    fn visit_sees_the_candidates_and_stops() {
        let mut rnd = crate::test_rng::signed(0x51u64);
        let mut boxes: Vec<Aabb> = (0..800).map(|_| random_box(&mut rnd, 1.0, 0.05)).collect();
        boxes[3].min.x = f32::NAN;
        let index = TileIndex::new(&boxes);
        let (mut scratch, mut stack) = (Scratch::default(), Vec::new());
        for _ in 0..200 {
            let query = random_box(&mut rnd, 1.2, 0.2);
            index.candidates(|b| overlaps(&query, b), &mut scratch);
            let want: Vec<u32> = scratch.drain().collect();
            let mut seen = Vec::new();
            index.visit(
                |b| overlaps(&query, b),
                &mut stack,
                |k| {
                    seen.push(k);
                    true
                },
            );
            assert_eq!(seen[0], 3, "the box out of the tree comes first");
            seen.sort_unstable();
            assert_eq!(seen, want);
            let mut calls = 0;
            index.visit(
                |b| overlaps(&query, b),
                &mut stack,
                |_| {
                    calls += 1;
                    calls < 2
                },
            );
            assert_eq!(calls, want.len().min(2));
        }
    }

    /// Boxes with a NaN, an infinite or a huge coordinate are candidates for every query.
    #[test]
    fn non_finite_boxes_are_always_candidates() {
        let unit = Aabb {
            min: Vec3::ZERO,
            max: Vec3::ONE,
        };
        let nan = Aabb {
            min: Vec3::new(f32::NAN, 0.0, 0.0),
            max: Vec3::ONE,
        };
        let inf = Aabb {
            min: Vec3::splat(f32::NEG_INFINITY),
            max: Vec3::ONE,
        };
        let index = TileIndex::new(&[nan, unit, inf]);
        let mut scratch = Scratch::default();
        let mut query = |index: &TileIndex, q: &Aabb| {
            index.candidates(|b| overlaps(q, b), &mut scratch);
            scratch.drain().collect::<Vec<u32>>()
        };
        let far = Aabb {
            min: Vec3::splat(5.0),
            max: Vec3::splat(6.0),
        };
        assert_eq!(query(&index, &far), [0, 2]);
        assert_eq!(query(&index, &unit), [0, 1, 2]);
        assert_eq!(query(&TileIndex::new(&[nan]), &unit), [0]);
        assert!(query(&TileIndex::new(&[]), &unit).is_empty());
        let huge = Aabb {
            min: Vec3::splat(-2.0 * BOUND),
            max: Vec3::ZERO,
        };
        assert_eq!(query(&TileIndex::new(&[unit, huge]), &far), [1]);
    }
}
