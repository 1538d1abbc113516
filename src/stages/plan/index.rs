//! A spatial index over world-space boxes (the live tiles' parts, or the
//! occluders' volumes): the tiles an occluder may reach, or the occluders
//! that may reach a tile, without testing every one.
//!
//! Why: the plan used to box-test every occluder against every live tile,
//! occluders × tiles tests (100k × 15k on dragon-100k at 1024², a fifth of
//! the bake). The index is a BVH over the boxes, built by obvhs (PLOC,
//! then reinsertion) and flattened into this crate's [`Aabb`]s: obvhs' own
//! traversal asserts a depth bound that its builder does not always keep
//! (a 105-deep tree on sample-room against a bound of 102). A traversal
//! visits the nodes for which the caller's `may_hold` ([`NodeBounds`]) is
//! true and returns every id of the leaves it reaches: a superset of those
//! the caller's rules keep whenever `may_hold` rejects a node only where
//! the rules reject everything below it (a box test monotone under
//! containment does: each node's box is the min/max union of its
//! children's, which holds them exactly). The plan and the method choice
//! still apply every rule to every candidate, so the plan is the
//! exhaustive loop's, pair for pair.
//!
//! Why more than boxes: most of the pairs whose boxes meet are rejected
//! by the horizon rule (merged Sponza at 1024²: 30 million candidate
//! pairs in the plan, none kept, three quarters of them below the horizon
//! of every part of the tile). So the plan's index holds the tiles' parts,
//! one tree per normal bin, each node with a normal cone over its parts
//! and the box of their tiles ([`TileIndex::of_parts`]), and the choice's
//! index holds per node the box of its occluders' offset corners
//! ([`TileIndex::with_extra`]); the rules then reject whole nodes
//! ([`super::rules::Reach::may_reach_within`],
//! [`super::rules::all_below_horizon`]). There, at 1024², the plan stage
//! took 0.4 s instead of 2.1 (the same maps, `cmp`).
//!
//! Boxes with a non-finite coordinate, or one beyond ±[`BOUND`], stay out
//! of the tree (the builder does arithmetic on them) and are candidates
//! for every query. Candidates come back ascending, from a bit set.

use obvhs::{aabb::Aabb as BvhAabb, BvhBuildParams};

use super::tiles::{normal_bin, NormalCone};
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
    /// Per node, a second box ([`NodeBounds::extra`]; empty: none).
    extra: Vec<Aabb>,
    /// Per node of an index of parts (empty otherwise), a cone that holds
    /// the normal cone of every part below it.
    cones: Vec<Option<NormalCone>>,
}

/// What [`TileIndex::candidates`] tests a node by.
pub(super) struct NodeBounds<'a> {
    /// Holds every box below the node (the parts', in an index of parts).
    pub(super) boxes: &'a Aabb,
    /// A second box per node, the union of one given with each box below:
    /// in an index of parts ([`TileIndex::of_parts`]) the boxes of the
    /// parts' tiles, in one of occluders ([`TileIndex::with_extra`]) the
    /// boxes of their offset corners (`boxes` where there is none).
    pub(super) extra: &'a Aabb,
    /// Holds the normal cone of every part below (None: unknown).
    pub(super) cone: Option<&'a NormalCone>,
}

/// The smallest box holding each of `boxes` (empty ones add nothing).
fn union<'a>(boxes: impl IntoIterator<Item = &'a Aabb>) -> Aabb {
    boxes.into_iter().fold(Aabb::EMPTY, |u, b| Aabb {
        min: u.min.min(b.min),
        max: u.max.max(b.max),
    })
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
        let mut len = 0;
        let entries = boxes.into_iter().enumerate().map(|(k, b)| {
            len += 1;
            (b, k as u32)
        });
        let mut index = TileIndex::build(entries);
        index.len = len;
        index
    }

    /// Indexes the boxes of `entries`, each with the id a query answers
    /// with (ids below [`TileIndex::len`], which the caller sets; one id
    /// may come with several boxes).
    fn build<'a>(entries: impl IntoIterator<Item = (&'a Aabb, u32)>) -> TileIndex {
        let (mut ids, mut always, mut prims) = (Vec::new(), Vec::new(), Vec::new());
        for (b, k) in entries {
            let inside = |v: glam::Vec3| v.is_finite() && v.abs().max_element() <= BOUND;
            if inside(b.min) && inside(b.max) {
                ids.push(k);
                prims.push(to_bvh(b));
            } else {
                always.push(k);
            }
        }
        always.dedup();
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
            len: 0,
            extra: Vec::new(),
            cones: Vec::new(),
        }
    }

    /// An index over the parts of `tiles` (each a tile box and its parts:
    /// boxes inside it, with normal cones) whose normal cone's axis lies
    /// in normal bin `bin` ([`normal_bin`]; every part lies in one of the
    /// [`super::tiles::BINS`]), answering with tile positions in `tiles`.
    /// Per node it also holds the union of those parts' tiles'
    /// boxes and a cone holding their cones ([`cover`]), which
    /// [`TileIndex::candidates`] passes to its test. Why by part and by
    /// bin: a tile of a map of many small charts holds surface of several
    /// orientations, so a node of whole tiles has a cone too wide to be
    /// below any occluder's horizon, while a node of one bin's parts holds
    /// receivers facing about one way (merged Sponza at 1024²: 30 million
    /// (occluder, tile) candidates, none kept, three quarters of them
    /// below the horizon of every part).
    pub(super) fn of_parts(tiles: &[(&Aabb, &[(Aabb, NormalCone)])], bin: usize) -> TileIndex {
        let parts = tiles.iter().enumerate().flat_map(|(k, (_, parts))| {
            parts
                .iter()
                .filter(|(_, c)| normal_bin(c.axis) == bin)
                .map(move |(b, _)| (b, k as u32))
        });
        let mut index = TileIndex::build(parts);
        index.len = tiles.len();
        // The cones of a tile's parts of this bin.
        let cones_of = |k: u32| {
            tiles[k as usize]
                .1
                .iter()
                .filter(|(_, c)| normal_bin(c.axis) == bin)
                .map(|(_, c)| *c)
        };
        index.extra = index.below(
            |leaf| union(leaf.iter().map(|&k| tiles[k as usize].0)),
            |a, b| union([a, b]),
        );
        index.cones = index.below(
            |leaf| cover(leaf.iter().flat_map(|&k| cones_of(k))),
            |a, b| cover([*a, *b].into_iter().flatten()),
        );
        index
    }

    /// [`TileIndex::new`] of `boxes`, with per node the union of the
    /// `extra` boxes of the boxes below it ([`NodeBounds::extra`]).
    pub(super) fn with_extra(boxes: &[Aabb], extra: &[Aabb]) -> TileIndex {
        let mut index = TileIndex::new(boxes);
        index.extra = index.below(
            |leaf| union(leaf.iter().map(|&k| &extra[k as usize])),
            |a, b| union([a, b]),
        );
        index
    }

    /// Per node, `leaf(ids)` of a leaf's ids, or `join` of an inner node's
    /// two children's values. Children come after their parent, so from
    /// the last node back each node's children are done before it.
    fn below<T>(&self, leaf: impl Fn(&[u32]) -> T, join: impl Fn(&T, &T) -> T) -> Vec<T> {
        let mut out: Vec<Option<T>> = (0..self.nodes.len()).map(|_| None).collect();
        for (i, node) in self.nodes.iter().enumerate().rev() {
            let (first, count) = (node.first as usize, node.count as usize);
            out[i] = Some(match count {
                0 => match (&out[first], &out[first + 1]) {
                    (Some(a), Some(b)) => join(a, b),
                    _ => unreachable!("a node's children come after it"),
                },
                _ => leaf(&self.leaf_boxes[first..first + count]),
            });
        }
        out.into_iter().flatten().collect()
    }

    /// What a query tests node `i` by.
    fn bounds(&self, i: usize) -> NodeBounds<'_> {
        let boxes = &self.nodes[i].bounds;
        NodeBounds {
            boxes,
            extra: self.extra.get(i).unwrap_or(boxes),
            cone: self.cones.get(i).and_then(|c| c.as_ref()),
        }
    }

    /// Adds to `scratch` (see [`Scratch::drain`]; several queries may add
    /// before one drain) the id of every box of the leaves reached through
    /// nodes that pass `may_hold` ([`NodeBounds`]), and the ids of the
    /// boxes kept out of the tree. If `may_hold` of a node implies it of
    /// every node that holds it, every box `b` whose leaf would pass is
    /// among them; an index of parts may also reject a node by its tiles'
    /// boxes and its cone where every part below it would be rejected.
    pub(super) fn candidates(&self, may_hold: impl Fn(&NodeBounds) -> bool, scratch: &mut Scratch) {
        scratch.bits.resize(self.len.div_ceil(64), 0);
        for &k in &self.always {
            scratch.set(k);
        }
        let may_hold = |i: usize| may_hold(&self.bounds(i));
        if self.nodes.is_empty() || !may_hold(0) {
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
                if may_hold(child as usize) {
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
        may_hold: impl Fn(&NodeBounds) -> bool,
        stack: &mut Vec<u32>,
        mut f: impl FnMut(u32) -> bool,
    ) {
        if !self.always.iter().all(|&k| f(k)) {
            return;
        }
        if self.nodes.is_empty() || !may_hold(&self.bounds(0)) {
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
                if may_hold(&self.bounds(child as usize)) {
                    stack.push(child);
                }
            }
        }
    }
}

/// A cone holding each of `cones` (None: there are none): its axis the
/// normalised sum of theirs (the first one's where that sum is about zero),
/// its spread the largest |a − axis| + s over them, a little more (a
/// relative 1e-5 and 1e-6) so that rounding never leaves it short. Why it
/// holds them: a normal n within s of a satisfies |n − axis| ≤ s +
/// |a − axis| (the triangle inequality), so the cover of covers holds
/// every cone below it too.
pub(super) fn cover(cones: impl Iterator<Item = NormalCone> + Clone) -> Option<NormalCone> {
    let first = cones.clone().next()?;
    let axis = cones
        .clone()
        .map(|c| c.axis)
        .sum::<glam::Vec3>()
        .try_normalize()
        .filter(|a| a.is_finite())
        .unwrap_or(first.axis);
    let spread = cones
        .map(|c| (c.axis - axis).length() + c.spread)
        .fold(0.0f32, f32::max);
    Some(NormalCone {
        axis,
        spread: spread * (1.0 + 1e-5) + 1e-6,
    })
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
                index.candidates(|n| overlaps(&query, n.boxes), &mut scratch);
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
            index.candidates(|n| overlaps(&query, n.boxes), &mut scratch);
            let want: Vec<u32> = scratch.drain().collect();
            let mut seen = Vec::new();
            index.visit(
                |n| overlaps(&query, n.boxes),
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
                |n| overlaps(&query, n.boxes),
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
            index.candidates(|n| overlaps(q, n.boxes), &mut scratch);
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
