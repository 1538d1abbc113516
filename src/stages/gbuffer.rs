//! The G-buffer stage: world position, face normal and coverage per texel,
//! rasterised in texture space on the CPU ([`rasterize`]) or on the GPU
//! ([`crate::gpu::RasterPass`]), as the method asks
//! ([`crate::stages::evaluate::Occlusion::gbuffer`]).
//!
//! Two users of the CPU rasteriser: the CPU backend builds its texel G-buffer (world position,
//! geometric normal, coverage) with it, and the existing-UV check uses its
//! overlap count to refuse UV sets where two triangles claim one texel (a
//! texel can only hold one surface's occlusion, thesis §3.1.2).
//!
//! Texel (i, j) has its centre at uv ((i+0.5)/W, (j+0.5)/H), v = 0 the top row.
//! Edge functions are evaluated in a canonical vertex order, so the two
//! triangles sharing an edge compute exactly opposite values and a texel centre
//! on the edge is claimed by exactly one of them (a top-left style tie rule).

use glam::{DVec2, Vec2, Vec3};

use crate::map::MapSize;

/// A texel-space G-buffer: what the occlusion stage reads per texel.
#[derive(Clone, Debug, PartialEq)]
pub struct TexelBuffer {
    /// Width in texels.
    pub width: usize,
    /// Height in texels.
    pub height: usize,
    /// World position of each covered texel (row-major, row 0 = v near 0).
    pub position: Vec<Vec3>,
    /// Unit geometric (face) normal of each covered texel.
    pub normal: Vec<Vec3>,
    /// Whether a triangle covers the texel centre.
    pub covered: Vec<bool>,
}

/// Counts from one rasterisation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RasterStats {
    /// Texels covered by at least one triangle.
    pub covered: usize,
    /// Texels claimed by more than one triangle (overlapping UVs).
    pub overlapping: usize,
}

/// One triangle to rasterise: its UVs and its world positions.
#[derive(Clone, Copy, Debug)]
pub struct UvTriangle {
    /// Texture coordinates of the three corners.
    pub uv: [Vec2; 3],
    /// World positions of the three corners.
    pub world: [Vec3; 3],
}

/// Rasterises `tris` at `width × height`; the last triangle to claim a texel wins.
pub fn rasterize(
    width: usize,
    height: usize,
    tris: impl IntoIterator<Item = UvTriangle>,
) -> (TexelBuffer, RasterStats) {
    let n = width * height;
    let mut buf = TexelBuffer {
        width,
        height,
        position: vec![Vec3::ZERO; n],
        normal: vec![Vec3::ZERO; n],
        covered: vec![false; n],
    };
    let mut claims = vec![0u8; n];
    for t in tris {
        let normal = (t.world[1] - t.world[0])
            .cross(t.world[2] - t.world[0])
            .normalize_or_zero();
        if normal == Vec3::ZERO {
            continue;
        }
        for_each_texel(width, height, t.uv, |idx, bary| {
            claims[idx] = claims[idx].saturating_add(1);
            buf.covered[idx] = true;
            buf.normal[idx] = normal;
            buf.position[idx] = t.world[0] * bary[0] as f32
                + t.world[1] * bary[1] as f32
                + t.world[2] * bary[2] as f32;
        });
    }
    let stats = RasterStats {
        covered: claims.iter().filter(|&&c| c > 0).count(),
        overlapping: claims.iter().filter(|&&c| c > 1).count(),
    };
    (buf, stats)
}

/// The CPU G-buffer of a square map.
pub fn rasterize_map(size: MapSize, receivers: &[UvTriangle]) -> TexelBuffer {
    rasterize(size.edge(), size.edge(), receivers.iter().copied()).0
}

/// Per texel, the receiver that [`rasterize`] gives it (the index into
/// `receivers`, the last to claim it, degenerate ones skipped as there) and
/// the texel centre's barycentrics in it: what per-vertex attributes are
/// interpolated with (the bent-normal frames).
pub fn texel_owners(size: MapSize, receivers: &[UvTriangle]) -> Vec<Option<(u32, [f32; 3])>> {
    let n = size.edge();
    let mut owners = vec![None; n * n];
    for (k, t) in receivers.iter().enumerate() {
        let normal = (t.world[1] - t.world[0]).cross(t.world[2] - t.world[0]);
        if normal.normalize_or_zero() == Vec3::ZERO {
            continue;
        }
        for_each_texel(n, n, t.uv, |idx, bary| {
            owners[idx] = Some((k as u32, bary.map(|b| b as f32)));
        });
    }
    owners
}

/// Counts covered and overlapping texels without building a G-buffer.
pub fn coverage_stats(
    width: usize,
    height: usize,
    tris: impl IntoIterator<Item = [Vec2; 3]>,
) -> RasterStats {
    let mut claims = vec![0u8; width * height];
    for uv in tris {
        for_each_texel(width, height, uv, |idx, _| {
            claims[idx] = claims[idx].saturating_add(1)
        });
    }
    RasterStats {
        covered: claims.iter().filter(|&&c| c > 0).count(),
        overlapping: claims.iter().filter(|&&c| c > 1).count(),
    }
}

/// How far from square a bake triangle's texels are: its world area and
/// the ratio of the two singular values of its map from uv (in texels of
/// a `size`² map) to its own plane (1: square; 1.5: half again as long one
/// way). None for a triangle degenerate in the world or in uv. Why: the
/// unwrap repacks charts as islands that uvunwrap scales uniformly, so
/// anything that squeezes an island first reaches the map as stretched
/// texels, which coverage does not show (`examples/texel_stretch`).
pub fn texel_stretch(t: &UvTriangle, size: u32) -> Option<(f64, f64)> {
    use glam::DMat2;
    let [e1, e2] = [1, 2].map(|k| (t.world[k] - t.world[0]).as_dvec3());
    let n = e1.cross(e2);
    let x = e1.try_normalize()?;
    let y = n.try_normalize()?.cross(x);
    let plane = DMat2::from_cols(
        DVec2::new(e1.dot(x), e1.dot(y)),
        DVec2::new(e2.dot(x), e2.dot(y)),
    );
    let [d1, d2] = [1, 2].map(|k| (t.uv[k] - t.uv[0]).as_dvec2() * size as f64);
    let texels = DMat2::from_cols(d1, d2);
    if !(texels.determinant().abs() > 1e-12) {
        return None;
    }
    let j = plane * texels.inverse();
    let m = j.transpose() * j;
    let (half, det) = (0.5 * (m.x_axis.x + m.y_axis.y), m.determinant());
    let root = (half * half - det).max(0.0).sqrt();
    Some((
        0.5 * n.length(),
        ((half + root) / (half - root).max(1e-30)).sqrt(),
    ))
}

/// Edge function of edge (a, b) at p, antisymmetric bit for bit: E(a,b,p) == -E(b,a,p).
fn edge(a: DVec2, b: DVec2, p: DVec2) -> f64 {
    let swap = (a.x, a.y) > (b.x, b.y);
    let (a, b) = if swap { (b, a) } else { (a, b) };
    let e = (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
    if swap {
        -e
    } else {
        e
    }
}

/// Whether a texel centre exactly on edge (a→b) of a positively oriented triangle belongs to it.
/// The opposite triangle sees the edge as (b→a), so exactly one of the two owns it.
fn owns_tie(a: DVec2, b: DVec2) -> bool {
    let d = b - a;
    d.y > 0.0 || (d.y == 0.0 && d.x < 0.0)
}

/// Calls `f(texel_index, barycentrics)` for every texel centre inside the triangle.
fn for_each_texel(width: usize, height: usize, uv: [Vec2; 3], mut f: impl FnMut(usize, [f64; 3])) {
    // Work in texel units, f64: centres at (i + 0.5, j + 0.5).
    let scale = DVec2::new(width as f64, height as f64);
    let mut p = uv.map(|q| q.as_dvec2() * scale);
    if !p.iter().all(|q| q.is_finite()) {
        return;
    }
    let mut area = edge(p[0], p[1], p[2]);
    let mut order = [0usize, 1, 2];
    if area < 0.0 {
        p.swap(1, 2);
        order.swap(1, 2);
        area = -area;
    }
    if area <= 0.0 {
        return;
    }
    let lo = p[0].min(p[1]).min(p[2]);
    let hi = p[0].max(p[1]).max(p[2]);
    let i0 = (lo.x - 0.5).ceil().max(0.0) as usize;
    let j0 = (lo.y - 0.5).ceil().max(0.0) as usize;
    let i1 = ((hi.x - 0.5).floor() as i64).min(width as i64 - 1);
    let j1 = ((hi.y - 0.5).floor() as i64).min(height as i64 - 1);
    if i1 < 0 || j1 < 0 {
        return;
    }
    let ties = [
        owns_tie(p[1], p[2]),
        owns_tie(p[2], p[0]),
        owns_tie(p[0], p[1]),
    ];
    for j in j0..=j1 as usize {
        for i in i0..=i1 as usize {
            let c = DVec2::new(i as f64 + 0.5, j as f64 + 0.5);
            let w = [
                edge(p[1], p[2], c),
                edge(p[2], p[0], c),
                edge(p[0], p[1], c),
            ];
            let inside = (0..3).all(|k| w[k] > 0.0 || (w[k] == 0.0 && ties[k]));
            if inside {
                let mut bary = [0.0; 3];
                for k in 0..3 {
                    bary[order[k]] = w[k] / area;
                }
                f(j * width + i, bary);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad(u0: f32, v0: f32, u1: f32, v1: f32) -> [[Vec2; 3]; 2] {
        let a = Vec2::new(u0, v0);
        let b = Vec2::new(u1, v0);
        let c = Vec2::new(u1, v1);
        let d = Vec2::new(u0, v1);
        [[a, b, c], [a, c, d]]
    }

    #[test]
    fn shared_edges_are_claimed_once() {
        // Full-image quad split on the diagonal through texel centres.
        let tris = quad(0.0, 0.0, 1.0, 1.0);
        let s = coverage_stats(8, 8, tris);
        assert_eq!(s.covered, 64);
        assert_eq!(s.overlapping, 0);
        // Mixed winding (one triangle mirrored) also claims each diagonal texel once.
        let [t0, t1] = quad(0.0, 0.0, 1.0, 1.0);
        let s = coverage_stats(8, 8, [t0, [t1[0], t1[2], t1[1]]]);
        assert_eq!((s.covered, s.overlapping), (64, 0));
    }

    #[test]
    fn overlaps_are_counted() {
        let [a, _] = quad(0.0, 0.0, 1.0, 1.0);
        let s = coverage_stats(16, 16, [a, a]);
        assert!(s.overlapping > 0 && s.overlapping == s.covered);
    }

    #[test]
    fn texel_centres_follow_the_convention() {
        // A triangle covering only the top-left texel centre (0.5/W, 0.5/H).
        let t = UvTriangle {
            uv: [
                Vec2::new(0.0, 0.0),
                Vec2::new(0.3, 0.0),
                Vec2::new(0.0, 0.3),
            ],
            world: [Vec3::ZERO, Vec3::X, Vec3::Y],
        };
        let (buf, s) = rasterize(4, 4, [t]);
        assert_eq!(s.covered, 1);
        assert!(buf.covered[0]);
        // Barycentric interpolation: uv (0.125, 0.125) maps to world (0.125/0.3, 0.125/0.3, 0).
        let w = 0.125 / 0.3;
        assert!((buf.position[0] - Vec3::new(w, w, 0.0)).length() < 1e-6);
        assert!((buf.normal[0] - Vec3::Z).length() < 1e-6);
    }
}
