//! The indexes' node tests reject a node only where the tile rules reject
//! everything below it: random nodes of tiles (each of parts with their
//! own normal cones) and random occluders, many of them under the
//! receivers, so that the horizon rejects whole nodes often.

use super::*;
use crate::stages::plan::index::{cover, NodeBounds};

/// Random (tile box, parts) around `centre`, the parts' normals about
/// `axis`: up to three small parts, the tile box holding them.
fn tile(
    rnd: &mut impl FnMut() -> f32,
    centre: Vec3,
    axis: Vec3,
) -> (Aabb, Vec<(Aabb, NormalCone)>) {
    let mut b = Aabb::EMPTY;
    let parts: Vec<(Aabb, NormalCone)> = (0..1 + (rnd().abs() * 3.0) as usize)
        .map(|_| {
            let c = centre + 0.2 * Vec3::new(rnd(), rnd(), rnd());
            let h = 0.05 * Vec3::new(rnd(), rnd(), rnd()).abs();
            let part = Aabb {
                min: c - h,
                max: c + h,
            };
            b.extend(part.min);
            b.extend(part.max);
            let a = (axis + 0.3 * Vec3::new(rnd(), rnd(), rnd())).normalize_or(axis);
            let cone = NormalCone {
                axis: a,
                spread: 0.2 * rnd().abs(),
            };
            (part, cone)
        })
        .collect();
    (b, parts)
}

/// A random triangle about `c`.
fn triangle(rnd: &mut impl FnMut() -> f32, c: Vec3) -> [Vec3; 3] {
    std::array::from_fn(|_| c + 0.3 * Vec3::new(rnd(), rnd(), rnd()))
}

#[test]
fn a_cover_holds_every_cone_and_every_normal_in_them() {
    let mut rnd = crate::test_rng::signed(0xC0E5);
    for case in 0..2000 {
        let axis = Vec3::new(rnd(), rnd(), rnd()).normalize_or(Vec3::Z);
        let cones: Vec<NormalCone> = (0..1 + case % 5)
            .map(|_| NormalCone {
                axis: (axis + (case % 3) as f32 * Vec3::new(rnd(), rnd(), rnd()))
                    .normalize_or(axis),
                spread: 0.5 * rnd().abs(),
            })
            .collect();
        // A cover of covers too (the index's inner nodes).
        let half = cones.len().div_ceil(2);
        let inner = [
            cover(cones[..half].iter().copied()),
            cover(cones[half..].iter().copied()),
        ];
        let outer = cover(inner.into_iter().flatten()).expect("cones");
        let direct = cover(cones.iter().copied()).expect("cones");
        for c in &cones {
            for _ in 0..20 {
                let n = (c.axis + c.spread * Vec3::new(rnd(), rnd(), rnd())).normalize();
                if (n - c.axis).length() > c.spread {
                    continue;
                }
                for k in [&outer, &direct] {
                    assert!(
                        (n - k.axis).length() <= k.spread,
                        "case {case}: {n} outside {k:?}"
                    );
                }
            }
        }
    }
    assert!(cover(std::iter::empty()).is_none());
}

#[test]
fn a_node_is_rejected_only_where_every_tile_below_is() {
    let params = AoParams::for_scene(2.0, Some(0.5));
    let delta = Delta::world(0.5).unwrap();
    let mut rnd = crate::test_rng::signed(0x0DE5);
    let (mut by_horizon, mut by_corners, mut cases) = (0, 0, 0);
    for case in 0..3000 {
        let centre = Vec3::new(rnd(), rnd(), rnd());
        let axis = Vec3::new(rnd(), rnd(), rnd()).normalize_or(Vec3::Y);
        let tiles: Vec<(Aabb, Vec<(Aabb, NormalCone)>)> = (0..1 + case % 6)
            .map(|_| {
                let c = centre + 0.3 * Vec3::new(rnd(), rnd(), rnd());
                tile(&mut rnd, c, axis)
            })
            .collect();
        let mut node = (Aabb::EMPTY, Aabb::EMPTY);
        for (b, parts) in &tiles {
            node.1.extend(b.min);
            node.1.extend(b.max);
            for (p, _) in parts {
                node.0.extend(p.min);
                node.0.extend(p.max);
            }
        }
        let cone = cover(tiles.iter().flat_map(|(_, p)| p.iter().map(|(_, c)| *c)));
        let bounds = NodeBounds {
            boxes: &node.0,
            extra: &node.1,
            cone: cone.as_ref(),
        };
        // Occluders about the node, most of them below its receivers.
        let below = centre - axis * (0.2 + rnd().abs());
        let group: Vec<Reach> = (0..1 + case % 4)
            .map(|k| {
                let jitter = Vec3::new(rnd(), rnd(), rnd());
                let c = match k % 3 {
                    0 => centre + jitter,
                    _ => below + 0.2 * jitter,
                };
                Reach::new(&triangle(&mut rnd, c), &params, delta)
            })
            .collect();
        for reach in &group {
            cases += 1;
            if !reach.may_reach_within(&bounds) {
                for (b, parts) in &tiles {
                    assert!(
                        !reach.may_reach(b, parts),
                        "case {case}: a tile below is reached"
                    );
                }
                let boxes_pass = reach.volume.is_none_or(|v| overlaps(&v, &node.1));
                by_horizon += boxes_pass as usize;
            }
        }
        // The choice's test: a node of these occluders against each tile.
        let mut corners = Aabb::EMPTY;
        for reach in &group {
            let c = reach.corners();
            corners.extend(c.min);
            corners.extend(c.max);
        }
        for (b, parts) in &tiles {
            if all_below_horizon(&corners, parts, params.eps_clip) {
                by_corners += 1;
                for reach in &group {
                    assert!(
                        !reach.may_reach(b, parts),
                        "case {case}: an occluder reaches"
                    );
                }
            }
        }
    }
    assert!(
        by_horizon > cases / 20 && by_corners > 200,
        "{by_horizon} nodes rejected past their boxes of {cases}, {by_corners} by corners"
    );
}
