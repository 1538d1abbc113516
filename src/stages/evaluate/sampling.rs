//! The ray sets of every ray the baker traces: per texel, a shifted
//! Hammersley set mapped to cosine-weighted directions about the normal.
//!
//! Why a module of its own: the ray tracer, the union's rays, dense tiles and
//! the bent normals all draw from this one set, so that their estimates of
//! one texel are stratified the same way and reproducible from (seed, texel)
//! alone, on any thread count. Hammersley points are stratified in both
//! axes; the per-texel random digital shift (each coordinate's 32 bits
//! XORed with a hash of the texel) decorrelates neighbouring texels;
//! Shirley–Chiu's concentric map keeps the strata compact on the
//! disk, and Malley's method lifts the disk to the cosine-weighted
//! hemisphere.
//!
//! Why a digital shift, not Cranley–Patterson's (a shift modulo 1, used
//! before 2026-12-24): both make every point uniform on the square, so
//! both keep each texel's estimate unbiased, and XOR by a constant maps
//! each dyadic box onto a dyadic box of the same size, so a (0, m, 2)-net
//! (Hammersley with 2^m points) stays one. But a shift modulo 1 cuts the
//! boxes it wraps: the rays are walked [`super::wide::PACKET`] at a time
//! in Morton order, each packet an aligned dyadic box, and a shift modulo
//! 1 split 7 of every 16 such boxes of 512 rays in two or four pieces at
//! opposite edges of the square, which the concentric map sends to
//! opposite sides of the hemisphere. The XOR keeps every box whole:
//! dragon-100k's occlusion stage at 512² took 3–8% less (interleaved
//! runs), its RMSE against 4096 rays 0.0034 (0.0035 before).

use glam::Vec3;

/// The `rays` cosine-weighted unit directions of texel `k` around unit
/// `nrm`: the texel's shifted Hammersley set (module docs), from
/// (`seed`, `k`) alone.
pub(crate) fn directions(nrm: Vec3, seed: u64, k: u64, rays: u32) -> impl Iterator<Item = Vec3> {
    let frame = texel_frame(nrm, seed, k);
    (0..rays).map(move |i| direction(frame, i, rays))
}

/// The indices 0..`rays` of the set's points in an order where consecutive
/// points lie near each other on the square (Morton order of the unshifted
/// Hammersley points), so that consecutive directions are near each other
/// too. Why: rays walked together ([`super::raytrace::Scene::blocked_count`])
/// share more of their walk the nearer their directions; a count of blocked
/// rays does not depend on the order. The texel's digital shift maps each
/// aligned dyadic box of the square onto another (module docs), so a
/// packet of consecutive points stays together.
pub(crate) fn coherent_order(rays: u32) -> Vec<u32> {
    // The bits of v spread to the even bits of a u64.
    let spread = |v: u32| {
        let mut v = v as u64;
        v = (v | (v << 16)) & 0x0000_FFFF_0000_FFFF;
        v = (v | (v << 8)) & 0x00FF_00FF_00FF_00FF;
        v = (v | (v << 4)) & 0x0F0F_0F0F_0F0F_0F0F;
        v = (v | (v << 2)) & 0x3333_3333_3333_3333;
        (v | (v << 1)) & 0x5555_5555_5555_5555
    };
    let morton = |i: u32| {
        let x = ((((i as u64) << 32) / rays.max(1) as u64) as u32) >> 16;
        let y = i.reverse_bits() >> 16;
        spread(x) | (spread(y) << 1)
    };
    let mut order: Vec<u32> = (0..rays).collect();
    order.sort_by_key(|&i| (morton(i), i));
    order
}

/// The set's points, unshifted (32-bit fixed point), in [`coherent_order`]:
/// what [`direction_at`] takes. Why: a point's x, i/n, costs a 64-bit
/// division, the same for every texel; computed once per set, not per ray.
pub(crate) fn coherent_points(rays: u32) -> Vec<(u32, u32)> {
    coherent_order(rays)
        .into_iter()
        .map(|i| point(i, rays))
        .collect()
}

/// Point `i` of the `n`-point Hammersley set, unshifted, in 32-bit fixed
/// point: (i/n, the radical inverse of i).
#[inline]
fn point(i: u32, n: u32) -> (u32, u32) {
    ((((i as u64) << 32) / n as u64) as u32, i.reverse_bits())
}

/// The frame of texel `k`'s ray set about unit `nrm` (seed `seed`): its
/// basis (tangent, bitangent, normal) and its shift, for [`direction`].
pub(crate) type Frame = ((Vec3, Vec3, Vec3), (u32, u32));

/// [`Frame`] of texel `k` about unit `nrm`.
pub(crate) fn texel_frame(nrm: Vec3, seed: u64, k: u64) -> Frame {
    let (tangent, bitangent) = orthonormal_basis(nrm);
    ((tangent, bitangent, nrm), texel_shift(seed, k))
}

/// Direction `i` of the `rays` of a texel's set (its [`Frame`]): the
/// [`directions`] iterator's i-th item, float for float.
#[inline]
pub(crate) fn direction(frame: Frame, i: u32, rays: u32) -> Vec3 {
    let (x, y) = point(i, rays);
    direction_at(frame, x, y)
}

/// The direction of the set's unshifted point (x, y) ([`coherent_points`])
/// in a texel's [`Frame`]: [`direction`]'s, float for float, and
/// [`directions_at`]'s.
#[inline]
pub(crate) fn direction_at(frame: Frame, x: u32, y: u32) -> Vec3 {
    let ((tangent, bitangent, nrm), _) = frame;
    let (dx, dy, dz) = lift(frame.1, x, y);
    dx * tangent + dy * bitangent + dz * nrm
}

/// [`direction_at`] of every point of `points`, in their order, into `out`
/// (cleared first), float for float. Why a batch: the points go through the
/// map eight at a time in arrays, which the compiler turns into vector
/// instructions (the map has no call and no branch); one by one through
/// libm's `sin_cos`, the directions were a seventh of merged Sponza's bake
/// at 1024² (perf), and 35 ns a direction against 5 here (20,000 texels ×
/// 512 rays, this machine).
pub(crate) fn directions_at(frame: Frame, points: &[(u32, u32)], out: &mut Vec<Vec3>) {
    let ((tangent, bitangent, nrm), shift) = frame;
    out.clear();
    out.reserve(points.len());
    for chunk in points.chunks(8) {
        let (mut xs, mut ys) = ([0u32; 8], [0u32; 8]);
        for (i, &(x, y)) in chunk.iter().enumerate() {
            (xs[i], ys[i]) = (x, y);
        }
        let (mut dx, mut dy, mut dz) = ([0f32; 8], [0f32; 8], [0f32; 8]);
        for i in 0..8 {
            (dx[i], dy[i], dz[i]) = lift(shift, xs[i], ys[i]);
        }
        for i in 0..chunk.len() {
            out.push(dx[i] * tangent + dy[i] * bitangent + dz[i] * nrm);
        }
    }
}

/// [`directions_at`] mapped into the band n·d ≤ √`band` of the hemisphere
/// (`band` ∈ (0, 1], its cosine-weighted share: [`super::cap`]): a point of
/// the disk at radius ρ goes to radius √(1 − b + b·ρ²) on the same
/// azimuth, which maps the disk's area onto the annulus
/// √(1 − b) ≤ ρ ≤ 1 in proportion, so each direction stays uniform
/// there under the texel's shift and the set's strata stay compact (and
/// its packets coherent). n·d becomes √b times its old value. `band` 1
/// gives [`directions_at`]'s directions, float for float.
pub(crate) fn directions_in_band(
    frame: Frame,
    points: &[(u32, u32)],
    band: f32,
    out: &mut Vec<Vec3>,
) {
    if band >= 1.0 {
        return directions_at(frame, points, out);
    }
    let ((tangent, bitangent, nrm), shift) = frame;
    let (rim, lift_z) = (1.0 - band, band.sqrt());
    out.clear();
    out.reserve(points.len());
    for chunk in points.chunks(8) {
        let (mut dx, mut dy, mut dz) = ([0f32; 8], [0f32; 8], [0f32; 8]);
        for (i, &(x, y)) in chunk.iter().enumerate() {
            (dx[i], dy[i], dz[i]) = lift(shift, x, y);
        }
        for i in 0..8 {
            let r2 = dx[i] * dx[i] + dy[i] * dy[i];
            let radius = (rim + band * r2).sqrt();
            // At the disk's centre the azimuth is any: the tangent's.
            (dx[i], dy[i]) = match r2 > 0.0 {
                true => {
                    let scale = radius / r2.sqrt();
                    (dx[i] * scale, dy[i] * scale)
                }
                false => (radius, 0.0),
            };
            dz[i] *= lift_z;
        }
        for i in 0..chunk.len() {
            out.push(dx[i] * tangent + dy[i] * bitangent + dz[i] * nrm);
        }
    }
}

/// The point (x, y) digitally shifted by `shift` (XOR), mapped to the disk
/// ([`concentric_disk`]) and lifted to the hemisphere: its coordinates in
/// the frame's (tangent, bitangent, normal). Unit within a few 1e-7 (not
/// normalised again: a ray's direction need not be unit for its hits).
#[inline(always)]
fn lift(shift: (u32, u32), x: u32, y: u32) -> (f32, f32, f32) {
    let (x, y) = shifted(shift, x, y);
    let (u, v) = (to_unit(x), to_unit(y));
    let (dx, dy) = concentric_disk(u, v);
    (dx, dy, (1.0 - dx * dx - dy * dy).max(0.0).sqrt())
}

/// The set's point (x, y) with the texel's digital shift (module docs).
#[inline(always)]
fn shifted((sx, sy): (u32, u32), x: u32, y: u32) -> (u32, u32) {
    (x ^ sx, y ^ sy)
}

/// splitmix64 (Steele et al. 2014): a fast, well-mixing 64-bit hash.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The digital shift of texel `k`: two 32-bit fixed-point fractions in
/// [0,1), XORed into the set's points, from (seed, k) alone.
fn texel_shift(seed: u64, k: u64) -> (u32, u32) {
    let h = splitmix64(splitmix64(seed) ^ k);
    ((h >> 32) as u32, h as u32)
}

/// Point `i` of the `n`-point Hammersley set digitally shifted by
/// (sx, sy) (32-bit fixed point, XOR), as floats in [0,1).
#[cfg(test)]
pub(super) fn hammersley(i: u32, n: u32, sx: u32, sy: u32) -> (f32, f32) {
    let (x, y) = point(i, n);
    let (x, y) = shifted((sx, sy), x, y);
    (to_unit(x), to_unit(y))
}

/// A 32-bit fixed-point fraction as a float in [0,1) (top 24 bits, exact).
#[inline]
pub(super) fn to_unit(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Shirley–Chiu concentric map of the unit square onto the unit disk: keeps
/// the square's strata compact, so stratification survives the mapping.
/// The angle within the sector is π/4 · q with |q| ≤ 1; its sine and cosine
/// come from [`sin_cos_octant`] (the sector's other half swaps them). No
/// branch: both halves select, so that [`directions_at`] vectorises.
#[inline(always)]
pub(super) fn concentric_disk(u: f32, v: f32) -> (f32, f32) {
    let a = 2.0 * u - 1.0;
    let b = 2.0 * v - 1.0;
    // r = 0 only at the centre (a = b = 0), where q = 0 gives (0, 0).
    let first = a * a > b * b;
    let (r, num) = if first { (a, b) } else { (b, a) };
    let q = num / if r == 0.0 { 1.0 } else { r };
    let (s, c) = sin_cos_octant(std::f32::consts::FRAC_PI_4 * q);
    // φ = π/2 − x in the second half: its cosine is x's sine.
    match first {
        true => (r * c, r * s),
        false => (r * s, r * c),
    }
}

/// sin x and cos x for |x| ≤ π/4, by their Taylor series to x⁹ and x¹⁰
/// (the first terms left out are below 2e-9 there, far under f32's
/// half-ulp at 1): within 1.2e-7 of the true values (tested), without
/// libm's range reduction or call.
#[inline(always)]
pub(super) fn sin_cos_octant(x: f32) -> (f32, f32) {
    let x2 = x * x;
    let s = x
        * (1.0
            + x2 * (-1.0 / 6.0
                + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0)))));
    let c = 1.0
        + x2 * (-0.5
            + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0 - x2 / 3_628_800.0))));
    (s, c)
}

/// Two unit vectors completing unit `n` to a right-handed orthonormal basis,
/// without a singularity (Duff et al. 2017, "Building an Orthonormal Basis,
/// Revisited", JCGT 6(1)).
pub(super) fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The octant's sine and cosine are within 1.2e-7 of the true ones
    /// over the whole of |x| ≤ π/4 (fails with the x⁹ term dropped), and
    /// the disk's points stay in the unit disk along its rim.
    #[test]
    fn octant_sin_cos_is_accurate() {
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let x = std::f32::consts::FRAC_PI_4 * (i as f32 / 100_000.0 - 1.0);
            let (s, c) = sin_cos_octant(x);
            let (ws, wc) = (x as f64).sin_cos();
            worst = worst.max((s as f64 - ws).abs()).max((c as f64 - wc).abs());
        }
        assert!(worst < 1.2e-7, "worst error {worst:e}");
        let edge = 1.0 - f32::EPSILON;
        for i in 0..=1000 {
            let t = i as f32 / 1000.0;
            for (u, v) in [(t, 0.0), (t, edge), (0.0, t), (edge, t)] {
                let (x, y) = concentric_disk(u, v);
                assert!(x * x + y * y <= 1.0 + 3e-7, "({u}, {v}) -> ({x}, {y})");
            }
        }
        assert_eq!(concentric_disk(0.5, 0.5), (0.0, 0.0));
    }

    /// The batch gives [`direction_at`]'s directions bit for bit, for sets
    /// whose length is not a multiple of eight too, and they are unit
    /// within 1e-6.
    #[test]
    fn the_batch_is_direction_at() {
        let mut out = Vec::new();
        for (rays, k) in [(512, 3u64), (37, 11), (1, 5), (256, 1 << 40)] {
            let points = coherent_points(rays);
            let frame = texel_frame(Vec3::new(0.3, -0.5, 0.8).normalize(), 9, k);
            directions_at(frame, &points, &mut out);
            assert_eq!(out.len(), points.len());
            for (d, &(x, y)) in out.iter().zip(&points) {
                assert_eq!(d.to_array(), direction_at(frame, x, y).to_array());
                assert!((d.length() - 1.0).abs() < 1e-6, "{d}");
            }
        }
    }

    /// The shifted set of 512 points is still a (0, 9, 2)-net (one point in
    /// each dyadic box of area 1/512, of every shape), and each packet of
    /// 32 consecutive points in coherent order stays in one aligned box of
    /// side 1/4 (a shift modulo 1 splits 7 of the 16 packets), for many
    /// texels' shifts.
    #[test]
    fn the_shift_keeps_the_net_and_the_packets() {
        let points = coherent_points(512);
        for k in 0..200u64 {
            let shift = texel_shift(3, k);
            let shifted: Vec<(u32, u32)> =
                points.iter().map(|&(x, y)| shifted(shift, x, y)).collect();
            for bx in 0..=9 {
                let mut seen = vec![false; 512];
                for &(x, y) in &shifted {
                    // bx bits of x and 9 − bx of y.
                    let (x, y) = (x as u64, y as u64);
                    let cell = ((x >> (32 - bx)) << (9 - bx) | y >> (23 + bx)) as usize;
                    assert!(!seen[cell], "texel {k}: two points in one {bx}-bit box");
                    seen[cell] = true;
                }
            }
            for packet in shifted.chunks(32) {
                let (x0, y0) = (packet[0].0 >> 30, packet[0].1 >> 30);
                assert!(
                    packet.iter().all(|&(x, y)| x >> 30 == x0 && y >> 30 == y0),
                    "texel {k}: a packet split"
                );
            }
        }
    }
}
