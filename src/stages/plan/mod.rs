//! Conservative culling of (texel, occluder) pairs: the texture-space analogue
//! of McGuire's volumes.
//!
//! Why: the seed's method evaluates every occluder for every texel, but with a
//! finite δ a triangle can only occlude points inside its ambient occlusion
//! volume (spec §4: P's plane region grown by δ, extruded by δ along n_P), and
//! never points behind its plane. The map is cut into square tiles; each tile
//! gets the world-space bounds of the receiver surface it holds, each triangle
//! the bounds of its (unclamped, mitered) volume, and a triangle is evaluated
//! only over the tiles whose bounds meet its volume and are not wholly behind
//! its plane. A culled pair contributes exactly 0.0 in the exhaustive method,
//! and tiles keep occluders in ascending order, so culled and exhaustive bakes
//! sum the same terms in the same order. No wgpu types here.

use aobake_shaders::AoParams;
use glam::{DVec2, Vec2, Vec3};
use rayon::prelude::*;

use crate::distance::Delta;
use crate::map::MapSize;
use crate::stages::load::Aabb;
use crate::stages::gbuffer::UvTriangle;

/// Whether to cull (texel, occluder) pairs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CullMode {
    /// Tile culling against occlusion volumes and planes (the default).
    #[default]
    Tiles,
    /// Every occluder over every texel: the seed's exhaustive method.
    None,
}

/// Tiles of a `size × size` map and the occluders each one evaluates.
#[derive(Clone, Debug, PartialEq)]
pub struct CullPlan {
    /// Tile edge in texels.
    pub tile: u32,
    /// Tiles per row (and per column).
    pub tiles_per_row: u32,
    /// (group's first occluder, tile, mask) triples, sorted by group then tile:
    /// bit b of the mask means occluder first + b is evaluated over the tile.
    /// Groups are the disjoint runs of [`crate::stages::evaluate::overlap::disjoint_groups`].
    pub pairs: Vec<[u32; 3]>,
    /// Start of every disjoint group, plus the occluder count at the end.
    pub groups: Vec<u32>,
    /// Covered texels per tile (CPU rasterisation), for pair statistics.
    pub covered_per_tile: Vec<u32>,
    /// `CullMode::None`: every pair goes through the reference function as
    /// written (the CPU backend does not use its prepared fast path), so the
    /// bake is the seed's method.
    pub exhaustive: bool,
}

impl CullPlan {
    /// Texel-occluder pairs the plan evaluates (covered texels only).
    pub fn texel_pairs(&self) -> u64 {
        self.pairs
            .iter()
            .map(|p| self.covered_per_tile[p[1] as usize] as u64 * p[2].count_ones() as u64)
            .sum()
    }

    /// Texel-occluder pairs the GPU rasterises for the plan on a `size × size`
    /// map: every texel of each tile quad (covered or not) times the occluders
    /// its mask holds. The seed's fullscreen quads give `size² × occluders`.
    pub fn quad_pairs(&self, size: u32) -> u64 {
        let edge = |t: u32| (size.min((t + 1) * self.tile) - (t * self.tile).min(size)) as u64;
        self.pairs
            .iter()
            .map(|p| {
                let (tx, ty) = (p[1] % self.tiles_per_row, p[1] / self.tiles_per_row);
                edge(tx) * edge(ty) * p[2].count_ones() as u64
            })
            .sum()
    }

    /// (group's first occluder, mask) of each tile, ascending (the order the
    /// exhaustive sum uses).
    pub fn per_tile(&self) -> Vec<Vec<(u32, u32)>> {
        let mut out = vec![Vec::new(); self.covered_per_tile.len()];
        for &[first, tile, mask] in &self.pairs {
            out[tile as usize].push((first, mask));
        }
        out
    }
}

/// Tile edge for a map: 8 texels up to 1024², then size/128 (16 at 2048², at most
/// 128×128 tiles). Smaller tiles cull more pairs (Sponza 1024²: 11.2% of the
/// exhaustive pairs at 16, 9.1% at 8; dragon-100k 2048²: 16.1% at 32, 5.5% at 16)
/// for a longer pair list.
pub fn tile_size(size: u32) -> u32 {
    (size / 128).max(8).min(size)
}

/// The receiver normals of a tile: every texel normal n satisfies |n − axis| ≤ spread.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalCone {
    /// Unit axis (the normalised sum of the normals).
    pub axis: Vec3,
    /// Largest distance |n − axis| of a receiver normal, 0..=2.
    pub spread: f32,
}

/// What a tile's receivers occupy: world bounds and normal cone, overall and
/// per part (receivers grouped by the dominant axis of their normal, so that
/// a tile holding a floor and a wall is tested as two tight pieces).
#[derive(Clone, Debug, Default)]
pub struct TileBounds {
    /// World bounds per tile (None: no receiver).
    pub bounds: Vec<Option<Aabb>>,
    /// Normal cone per tile (None: no receiver).
    pub cones: Vec<Option<NormalCone>>,
    /// Per tile, up to six (bounds, cone) parts that together hold all its receivers.
    pub parts: Vec<Vec<(Aabb, NormalCone)>>,
    /// Covered texels per tile.
    pub covered: Vec<u32>,
}

/// World bounds and normal cones of the receiver surface inside each tile,
/// with coverage counts. The UV clip rectangle is grown by one texel so that
/// texels a GPU rasteriser assigns slightly differently stay inside.
pub fn tile_bounds(size: u32, tile: u32, receivers: &[UvTriangle]) -> TileBounds {
    let per_row = size.div_ceil(tile);
    let mut bounds: Vec<Option<Aabb>> = vec![None; (per_row * per_row) as usize];
    let mut normals: Vec<Vec<Vec3>> = vec![Vec::new(); bounds.len()];
    // Per tile and normal bin (±x, ±y, ±z, or 6 = degenerate): bounds and normals.
    let mut bins: Vec<[Option<(Aabb, Vec<Vec3>)>; 7]> = vec![Default::default(); bounds.len()];
    let texel = 1.0 / size as f64;
    for t in receivers {
        let uv = t.uv.map(|q| q.as_dvec2());
        let lo = uv[0].min(uv[1]).min(uv[2]);
        let hi = uv[0].max(uv[1]).max(uv[2]);
        let tile_uv = tile as f64 * texel;
        let tx0 = ((lo.x - texel) / tile_uv).floor().max(0.0) as u32;
        let ty0 = ((lo.y - texel) / tile_uv).floor().max(0.0) as u32;
        let tx1 = (((hi.x + texel) / tile_uv).floor() as u32).min(per_row - 1);
        let ty1 = (((hi.y + texel) / tile_uv).floor() as u32).min(per_row - 1);
        let Some(to_world) = Affine::new(t) else {
            continue;
        };
        // The receiver normal the bake uses: the face normal (spec §6.2).
        let normal = (t.world[1] - t.world[0])
            .cross(t.world[2] - t.world[0])
            .normalize_or_zero();
        for ty in ty0..=ty1 {
            for tx in tx0..=tx1 {
                let rect_lo = DVec2::new(tx as f64, ty as f64) * tile_uv - texel;
                let rect_hi = DVec2::new(tx as f64 + 1.0, ty as f64 + 1.0) * tile_uv + texel;
                let poly = clip_to_rect(&uv, rect_lo, rect_hi);
                if poly.is_empty() {
                    continue;
                }
                let k = (ty * per_row + tx) as usize;
                let b = bounds[k].get_or_insert(Aabb::EMPTY);
                let bin = normal_bin(normal);
                let part = bins[k][bin].get_or_insert_with(|| (Aabb::EMPTY, Vec::new()));
                for q in poly {
                    let w = to_world.apply(q);
                    b.extend(w);
                    part.0.extend(w);
                }
                if normals[k].last() != Some(&normal) {
                    normals[k].push(normal);
                }
                if part.1.last() != Some(&normal) {
                    part.1.push(normal);
                }
            }
        }
    }
    let mut covered = vec![0u32; bounds.len()];
    let (buf, _) =
        crate::stages::gbuffer::rasterize(size as usize, size as usize, receivers.iter().copied());
    for (k, c) in buf.covered.iter().enumerate() {
        if *c {
            let (i, j) = ((k % size as usize) as u32, (k / size as usize) as u32);
            covered[((j / tile) * per_row + i / tile) as usize] += 1;
        }
    }
    let cones = normals.iter().map(|ns| cone_of(ns)).collect();
    let parts = bins
        .into_iter()
        .map(|tile_bins| {
            tile_bins
                .into_iter()
                .flatten()
                .filter_map(|(b, ns)| Some((b, cone_of(&ns)?)))
                .collect()
        })
        .collect();
    TileBounds {
        bounds,
        cones,
        parts,
        covered,
    }
}

/// The smallest-axis-sum cone of unit normals (None for none; spread 2 when degenerate).
fn cone_of(ns: &[Vec3]) -> Option<NormalCone> {
    if ns.is_empty() {
        return None;
    }
    let axis = ns.iter().copied().sum::<Vec3>().normalize_or_zero();
    let spread = if axis == Vec3::ZERO || ns.contains(&Vec3::ZERO) {
        2.0
    } else {
        ns.iter().map(|n| (*n - axis).length()).fold(0.0, f32::max)
    };
    Some(NormalCone { axis, spread })
}

/// 0..6: the dominant axis and sign of a unit normal; 6 for the zero vector.
fn normal_bin(n: Vec3) -> usize {
    if n == Vec3::ZERO {
        return 6;
    }
    let a = n.abs();
    let axis = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    axis * 2 + (n[axis] < 0.0) as usize
}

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
fn max_height(b: &Aabb, p0: Vec3, n: Vec3) -> f32 {
    ((b.min - p0) * n).max((b.max - p0) * n).element_sum()
}

/// Whether the (offset) occluder `q` lies wholly below the tangent plane of
/// every receiver texel of a tile (bounds `b`, normals `cone`), so that
/// `aov_form_factor` rejects it (max_i s_i < eps_clip) for each of them.
/// Bound: for x in `b` and |n − a| ≤ d, (q − x)·n ≤ q·a − min_x x·a + d·max_x |q − x|.
pub fn below_horizon(q: &[Vec3; 3], b: &Aabb, cone: &NormalCone, eps_clip: f32) -> bool {
    let a = cone.axis;
    let min_xa = (a * b.min).min(a * b.max).element_sum();
    q.iter().all(|&p| {
        let far = farthest_corner(p, b);
        let bound = p.dot(a) - min_xa + cone.spread * far;
        // Margin for the f32 rounding of s_i on the GPU and of the bounds here.
        let margin =
            1e-5 * (far + p.abs().max_element() + b.max.abs().max(b.min.abs()).max_element());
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

/// Plans which occluders each tile evaluates.
pub fn plan(
    size: MapSize,
    receivers: &[UvTriangle],
    occluders: &[[Vec3; 3]],
    params: &AoParams,
    delta: Delta,
    mode: CullMode,
) -> CullPlan {
    let size = size.get();
    let tile = match mode {
        CullMode::Tiles => tile_size(size),
        CullMode::None => size,
    };
    let tb = tile_bounds(size, tile, receivers);
    let covered_per_tile = tb.covered;
    let per_row = size.div_ceil(tile);
    let live: Vec<(u32, Aabb, &[(Aabb, NormalCone)])> = tb
        .bounds
        .iter()
        .zip(&tb.parts)
        .enumerate()
        .filter_map(|(k, (b, p))| Some((k as u32, (*b)?, &p[..])))
        .collect();
    let pairs: Vec<[u32; 2]> = occluders
        .par_iter()
        .enumerate()
        .flat_map_iter(|(ti, t)| {
            let vol = match mode {
                CullMode::Tiles => volume_bounds(t, params, delta),
                CullMode::None => None,
            };
            let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
            let p0 = t[0];
            let q = t.map(|p| p - params.offset * n);
            let m = edge_normals(&q, n);
            let delta = delta.finite();
            live.iter()
                .filter(move |(_, b, parts)| {
                    if mode == CullMode::None {
                        return true;
                    }
                    if let Some(v) = vol {
                        if !overlaps(&v, b) {
                            return false;
                        }
                    }
                    // Wholly behind the (offset) plane: the one-sided test rejects every texel.
                    let in_front =
                        |b: &Aabb| max_height(b, p0, n) + params.offset > params.eps_front * 0.5;
                    // Some part of the tile's receivers must be above the
                    // occluder's horizon test and inside its falloff region.
                    n != Vec3::ZERO
                        && in_front(b)
                        && parts.iter().any(|(pb, cone)| {
                            in_front(pb)
                                && !below_horizon(&q, pb, cone, params.eps_clip)
                                && !delta.is_some_and(|d| outside_falloff(&q, n, &m, pb, d))
                        })
                })
                .map(move |(k, _, _)| [ti as u32, *k])
        })
        .collect();
    let groups = crate::stages::evaluate::overlap::disjoint_groups(occluders, 2.0 * params.offset);
    CullPlan {
        tile,
        tiles_per_row: per_row,
        pairs: group_pairs(&pairs, &groups),
        groups,
        covered_per_tile,
        exhaustive: mode == CullMode::None,
    }
}

/// Merges (occluder, tile) pairs, sorted by occluder then tile, into (group's
/// first occluder, tile, mask) triples sorted by group then tile.
fn group_pairs(pairs: &[[u32; 2]], groups: &[u32]) -> Vec<[u32; 3]> {
    groups
        .par_windows(2)
        .flat_map_iter(|g| {
            let lo = pairs.partition_point(|p| p[0] < g[0]);
            let hi = pairs.partition_point(|p| p[0] < g[1]);
            let mut tiles: Vec<(u32, u32)> = pairs[lo..hi]
                .iter()
                .map(|p| (p[1], 1u32 << (p[0] - g[0])))
                .collect();
            tiles.sort_unstable_by_key(|t| t.0);
            let mut out: Vec<[u32; 3]> = Vec::new();
            for (tile, bit) in tiles {
                match out.last_mut() {
                    Some(last) if last[1] == tile => last[2] |= bit,
                    _ => out.push([g[0], tile, bit]),
                }
            }
            out
        })
        .collect()
}

fn overlaps(a: &Aabb, b: &Aabb) -> bool {
    a.min.cmple(b.max).all() && b.min.cmple(a.max).all()
}

/// The affine map from a receiver's UV plane to world space.
struct Affine {
    origin: DVec2,
    inv: [[f64; 2]; 2],
    world: [Vec3; 3],
}

impl Affine {
    fn new(t: &UvTriangle) -> Option<Self> {
        let uv = t.uv.map(|q: Vec2| q.as_dvec2());
        let (e1, e2) = (uv[1] - uv[0], uv[2] - uv[0]);
        let det = e1.x * e2.y - e1.y * e2.x;
        if det.abs() < 1e-300 || !det.is_finite() {
            return None;
        }
        Some(Affine {
            origin: uv[0],
            inv: [[e2.y / det, -e2.x / det], [-e1.y / det, e1.x / det]],
            world: t.world,
        })
    }

    fn apply(&self, q: DVec2) -> Vec3 {
        let d = q - self.origin;
        let b1 = (self.inv[0][0] * d.x + self.inv[0][1] * d.y) as f32;
        let b2 = (self.inv[1][0] * d.x + self.inv[1][1] * d.y) as f32;
        self.world[0] + (self.world[1] - self.world[0]) * b1 + (self.world[2] - self.world[0]) * b2
    }
}

/// Sutherland–Hodgman clip of a triangle to an axis-aligned rectangle.
fn clip_to_rect(tri: &[DVec2; 3], lo: DVec2, hi: DVec2) -> Vec<DVec2> {
    let mut poly: Vec<DVec2> = tri.to_vec();
    let planes: [(usize, f64, bool); 4] = [
        (0, lo.x, true),
        (0, hi.x, false),
        (1, lo.y, true),
        (1, hi.y, false),
    ];
    for (axis, value, keep_above) in planes {
        let inside = |p: DVec2| {
            let c = if axis == 0 { p.x } else { p.y };
            if keep_above {
                c >= value
            } else {
                c <= value
            }
        };
        let mut out = Vec::with_capacity(poly.len() + 2);
        for k in 0..poly.len() {
            let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
            let (ia, ib) = (inside(a), inside(b));
            if ia {
                out.push(a);
            }
            if ia != ib {
                let (ca, cb) = if axis == 0 { (a.x, b.x) } else { (a.y, b.y) };
                let s = (value - ca) / (cb - ca);
                out.push(a + (b - a) * s);
            }
        }
        poly = out;
        if poly.is_empty() {
            break;
        }
    }
    poly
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

    /// Quad pairs count every texel of each tile, edge tiles clipped to the map.
    #[test]
    fn quad_pairs_count_tile_texels_times_mask_bits() {
        let plan = |tile, tiles_per_row, pairs| CullPlan {
            tile,
            tiles_per_row,
            pairs,
            groups: vec![0, 3],
            covered_per_tile: vec![1; (tiles_per_row * tiles_per_row) as usize],
            exhaustive: false,
        };
        // 20² map, 8-texel tiles: 3 per row, the last row and column 4 wide.
        let p = plan(8, 3, vec![[0, 0, 0b11], [0, 2, 0b1], [0, 8, 0b111]]);
        assert_eq!(p.quad_pairs(20), 64 * 2 + 4 * 8 + 4 * 4 * 3);
        assert_eq!(p.texel_pairs(), 2 + 1 + 3);
        // One tile over the map with every occluder: the seed's quads.
        assert_eq!(plan(20, 1, vec![[0, 0, 0b111]]).quad_pairs(20), 400 * 3);
    }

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

    #[test]
    fn clip_keeps_the_part_inside() {
        let tri = [
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(0.0, 2.0),
        ];
        let poly = clip_to_rect(&tri, DVec2::new(0.5, 0.5), DVec2::new(3.0, 3.0));
        // The region x ≥ 0.5, y ≥ 0.5 under the hypotenuse: a triangle.
        assert_eq!(poly.len(), 3);
        assert!(poly
            .iter()
            .all(|p| p.x >= 0.5 - 1e-12 && p.y >= 0.5 - 1e-12 && p.x + p.y <= 2.0 + 1e-12));
        assert!(clip_to_rect(&tri, DVec2::new(5.0, 5.0), DVec2::new(6.0, 6.0)).is_empty());
    }
}
