//! A spatial index over the live tiles' world-space boxes: the tiles whose
//! box an occluder's volume bounds may meet, without testing every tile.
//!
//! Why: the plan used to box-test every occluder against every live tile,
//! occluders × tiles tests (100k × 16k on dragon-100k at 1024², a fifth of
//! the bake). The index is obvhs' BVH2 over the tile boxes, traversed with the
//! volume's box. It returns a superset of the tiles that pass the plan's
//! `overlaps`: every node's box holds its children's (a union of min/max, no
//! rounding), and obvhs' node test `!(node.min > q.max || node.max < q.min)`
//! holds wherever `q.min <= b.max && b.min <= q.max` holds for a box `b`
//! inside the node. The caller still applies `overlaps` (and the other rules)
//! to each candidate, so the plan is the exhaustive loop's, pair for pair.
//! Boxes with a non-finite coordinate stay out of the BVH (its builder does
//! arithmetic on them) and are candidates for every query.

use obvhs::{aabb::Aabb as BvhAabb, bvh2::Bvh2, BvhBuildParams};

use crate::scene::Aabb;

/// The tile boxes of one plan, indexed.
pub(super) struct TileIndex {
    /// BVH over the finite boxes (None: no finite box).
    bvh: Option<Bvh2>,
    /// Per BVH primitive, the position of its box among the boxes given to [`TileIndex::new`].
    ids: Vec<u32>,
    /// Positions of the boxes with a non-finite coordinate, ascending.
    always: Vec<u32>,
}

/// obvhs uses its own glam version: go through arrays.
fn to_bvh(b: &Aabb) -> BvhAabb {
    BvhAabb::new(b.min.to_array().into(), b.max.to_array().into())
}

impl TileIndex {
    /// Indexes `boxes`; [`TileIndex::candidates`] answers with positions in it.
    pub(super) fn new<'a>(boxes: impl IntoIterator<Item = &'a Aabb>) -> TileIndex {
        let (mut ids, mut always, mut prims) = (Vec::new(), Vec::new(), Vec::new());
        for (k, b) in boxes.into_iter().enumerate() {
            if b.min.is_finite() && b.max.is_finite() {
                ids.push(k as u32);
                prims.push(to_bvh(b));
            } else {
                always.push(k as u32);
            }
        }
        let bvh = (!prims.is_empty()).then(|| {
            let mut bvh = obvhs::bvh2::builder::build_bvh2(
                &prims,
                BvhBuildParams::fast_build(),
                &mut Default::default(),
            );
            // The traversal stack is sized by max_depth, which the builder
            // leaves at its default: make it cover the tree that was built.
            bvh.max_depth = bvh.max_depth.max(bvh.depth(0) + 1);
            bvh
        });
        TileIndex { bvh, ids, always }
    }

    /// Sets `out` to the positions, ascending and without repeats, of a
    /// superset of the boxes `b` with `query.min <= b.max && b.min <= query.max`
    /// on every axis.
    pub(super) fn candidates(&self, query: &Aabb, out: &mut Vec<u32>) {
        out.clear();
        if let Some(bvh) = &self.bvh {
            bvh.aabb_traverse(to_bvh(query), |bvh, node| {
                let node = &bvh.nodes[node as usize];
                let first = node.first_index as usize;
                let prims = &bvh.primitive_indices[first..first + node.prim_count as usize];
                out.extend(prims.iter().map(|&p| self.ids[p as usize]));
                true
            });
        }
        out.extend_from_slice(&self.always);
        out.sort_unstable();
        out.dedup();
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
            let (mut out, mut found, mut tested) = (Vec::new(), 0, 0);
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
                index.candidates(&query, &mut out);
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

    /// Boxes with a NaN or an infinite coordinate are candidates for every query.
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
        let mut out = Vec::new();
        let far = Aabb {
            min: Vec3::splat(5.0),
            max: Vec3::splat(6.0),
        };
        index.candidates(&far, &mut out);
        assert_eq!(out, [0, 2]);
        index.candidates(&unit, &mut out);
        assert_eq!(out, [0, 1, 2]);
        TileIndex::new(&[nan]).candidates(&unit, &mut out);
        assert_eq!(out, [0]);
        TileIndex::new(&[]).candidates(&unit, &mut out);
        assert!(out.is_empty());
    }
}
