//! Tiles of the map and what each one holds: the world-space bounds and
//! normal cones of the receiver surface rasterised into it, which the
//! culling rules test occluders against.

use glam::{DVec2, Vec2, Vec3};

use crate::scene::Aabb;
use crate::stages::gbuffer::{TexelBuffer, UvTriangle};

/// Tile edge for a map: 8 texels up to 1024², then size/128 (16 at 2048², at most
/// 128×128 tiles). Smaller tiles cull more pairs (Sponza 1024²: 11.2% of the
/// exhaustive pairs at 16, 9.1% at 8; dragon-100k 2048²: 16.1% at 32, 5.5% at 16)
/// for a longer pair list.
pub fn tile_size(size: u32) -> u32 {
    (size / 128).max(8).min(size)
}

/// Per normal bin (±x, ±y, ±z, or 6 = degenerate) of a tile: the bounds and normals of its receivers.
type NormalBins = [Option<(Aabb, Vec<Vec3>)>; BINS];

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
    let mut bins: Vec<NormalBins> = vec![Default::default(); bounds.len()];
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

/// [`tile_bounds`] of a G-buffer's covered texels themselves (a high-to-low
/// bake's, whose texels lie on the high surface, off the low triangles):
/// the bounds hold exactly the points evaluated, so culling stays exact.
pub fn texel_bounds(size: u32, tile: u32, texels: &TexelBuffer) -> TileBounds {
    let per_row = size.div_ceil(tile);
    let tiles = (per_row * per_row) as usize;
    let mut bounds: Vec<Option<Aabb>> = vec![None; tiles];
    let mut normals: Vec<Vec<Vec3>> = vec![Vec::new(); tiles];
    let mut bins: Vec<NormalBins> = vec![Default::default(); tiles];
    let mut covered = vec![0u32; tiles];
    let n = size as usize;
    for (k, _) in texels.covered.iter().enumerate().filter(|(_, &c)| c) {
        let (i, j) = ((k % n) as u32, (k / n) as u32);
        let t = ((j / tile) * per_row + i / tile) as usize;
        let (p, normal) = (texels.position[k], texels.normal[k]);
        covered[t] += 1;
        bounds[t].get_or_insert(Aabb::EMPTY).extend(p);
        let part = bins[t][normal_bin(normal)].get_or_insert_with(|| (Aabb::EMPTY, Vec::new()));
        part.0.extend(p);
        if !part.1.contains(&normal) {
            part.1.push(normal);
        }
        if !normals[t].contains(&normal) {
            normals[t].push(normal);
        }
    }
    TileBounds {
        bounds,
        cones: normals.iter().map(|ns| cone_of(ns)).collect(),
        parts: bins
            .into_iter()
            .map(|b| {
                b.into_iter()
                    .flatten()
                    .filter_map(|(b, ns)| Some((b, cone_of(&ns)?)))
                    .collect()
            })
            .collect(),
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

/// Normal bins of [`normal_bin`] (and the plan index's trees of parts).
pub(super) const BINS: usize = 7;

/// 0..6: the dominant axis and sign of a unit normal; 6 for the zero vector.
pub(super) fn normal_bin(n: Vec3) -> usize {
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
