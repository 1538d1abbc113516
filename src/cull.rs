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

use crate::scene::Aabb;
use crate::texel_raster::UvTriangle;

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
    /// (occluder, tile) pairs, sorted by occluder then tile.
    pub pairs: Vec<[u32; 2]>,
    /// Covered texels per tile (CPU rasterisation), for pair statistics.
    pub covered_per_tile: Vec<u32>,
}

impl CullPlan {
    /// Texel-occluder pairs the plan evaluates (covered texels only).
    pub fn texel_pairs(&self) -> u64 {
        self.pairs
            .iter()
            .map(|p| self.covered_per_tile[p[1] as usize] as u64)
            .sum()
    }

    /// Occluders of each tile, ascending (the order the exhaustive sum uses).
    pub fn per_tile(&self) -> Vec<Vec<u32>> {
        let mut out = vec![Vec::new(); self.covered_per_tile.len()];
        for &[t, tile] in &self.pairs {
            out[tile as usize].push(t);
        }
        out
    }
}

/// Tile edge for a map: 16 texels, larger on big maps so at most 64×64 tiles exist.
pub fn tile_size(size: u32) -> u32 {
    (size / 64).max(16).min(size)
}

/// World bounds of the receiver surface inside each tile (None: no receiver),
/// with coverage counts. The UV clip rectangle is grown by one texel so that
/// texels a GPU rasteriser assigns slightly differently stay inside.
pub fn tile_bounds(
    size: u32,
    tile: u32,
    receivers: &[UvTriangle],
) -> (Vec<Option<Aabb>>, Vec<u32>) {
    let per_row = size.div_ceil(tile);
    let mut bounds: Vec<Option<Aabb>> = vec![None; (per_row * per_row) as usize];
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
        for ty in ty0..=ty1 {
            for tx in tx0..=tx1 {
                let rect_lo = DVec2::new(tx as f64, ty as f64) * tile_uv - texel;
                let rect_hi = DVec2::new(tx as f64 + 1.0, ty as f64 + 1.0) * tile_uv + texel;
                let poly = clip_to_rect(&uv, rect_lo, rect_hi);
                if poly.is_empty() {
                    continue;
                }
                let b = bounds[(ty * per_row + tx) as usize].get_or_insert(Aabb::EMPTY);
                for q in poly {
                    b.extend(to_world.apply(q));
                }
            }
        }
    }
    let mut covered = vec![0u32; bounds.len()];
    let (buf, _) =
        crate::texel_raster::rasterize(size as usize, size as usize, receivers.iter().copied());
    for (k, c) in buf.covered.iter().enumerate() {
        if *c {
            let (i, j) = ((k % size as usize) as u32, (k / size as usize) as u32);
            covered[((j / tile) * per_row + i / tile) as usize] += 1;
        }
    }
    (bounds, covered)
}

/// Bounds of the region where an occluder can contribute: its occlusion volume
/// (unclamped miter, spec §4.2/§4.4) after the m_k offset, or `None` for δ = ∞.
pub fn volume_bounds(t: &[Vec3; 3], params: &AoParams) -> Option<Aabb> {
    if params.inv_max_distance <= 0.0 {
        return None;
    }
    let delta = 1.0 / params.inv_max_distance;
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
    size: u32,
    receivers: &[UvTriangle],
    occluders: &[[Vec3; 3]],
    params: &AoParams,
    mode: CullMode,
) -> CullPlan {
    let tile = match mode {
        CullMode::Tiles => tile_size(size),
        CullMode::None => size,
    };
    let (bounds, covered_per_tile) = tile_bounds(size, tile, receivers);
    let per_row = size.div_ceil(tile);
    let live: Vec<(u32, Aabb)> = bounds
        .iter()
        .enumerate()
        .filter_map(|(k, b)| b.map(|b| (k as u32, b)))
        .collect();
    let pairs: Vec<[u32; 2]> = occluders
        .par_iter()
        .enumerate()
        .flat_map_iter(|(ti, t)| {
            let vol = match mode {
                CullMode::Tiles => volume_bounds(t, params),
                CullMode::None => None,
            };
            let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
            let p0 = t[0];
            live.iter()
                .filter(move |(_, b)| {
                    if mode == CullMode::None {
                        return true;
                    }
                    if let Some(v) = vol {
                        if !overlaps(&v, b) {
                            return false;
                        }
                    }
                    // Wholly behind the (offset) plane: the one-sided test rejects every texel.
                    let h_max = corners(b)
                        .map(|c| (c - p0).dot(n))
                        .into_iter()
                        .fold(f32::MIN, f32::max);
                    n != Vec3::ZERO && h_max + params.offset > params.eps_front * 0.5
                })
                .map(move |(k, _)| [ti as u32, *k])
        })
        .collect();
    CullPlan {
        tile,
        tiles_per_row: per_row,
        pairs,
        covered_per_tile,
    }
}

fn overlaps(a: &Aabb, b: &Aabb) -> bool {
    a.min.cmple(b.max).all() && b.min.cmple(a.max).all()
}

fn corners(b: &Aabb) -> [Vec3; 8] {
    std::array::from_fn(|k| {
        Vec3::new(
            if k & 1 == 0 { b.min.x } else { b.max.x },
            if k & 2 == 0 { b.min.y } else { b.max.y },
            if k & 4 == 0 { b.min.z } else { b.max.z },
        )
    })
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
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) as f32 / (1u64 << 31) as f32) * 2.0 - 1.0
        };
        for t in &tris {
            let b = volume_bounds(t, &params).unwrap();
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
