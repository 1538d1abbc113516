//! Joint bilateral 2×2 upsampling weights (thesis §3.3.2, spec §7.6).
//!
//! Why a CPU copy: the composite shader (`rt_upsample` in
//! `runtime_composite.wgsl`) is mirrored here so that its weights can be unit
//! tested; keep the two in sync. Each full-resolution pixel i blends its 2×2
//! low-resolution neighbours j with tent weight × G(|n_i − n_j|; θ_n) ×
//! G(|z_i − z_j|/z_i; θ_z), θ = 0.1, and falls back to the nearest-depth
//! neighbour when the weights sum below 1e-4 (an edge no neighbour matches).

use glam::Vec3;

/// Gaussian width of the normal guide (unit normals, |Δn| ∈ [0, 2]).
pub const THETA_NORMAL: f32 = 0.1;
/// Gaussian width of the relative depth guide |z_H − z_L| / z_H.
pub const THETA_DEPTH: f32 = 0.1;
/// Below this weight sum the nearest-depth sample is used.
pub const MIN_WEIGHT: f32 = 1e-4;

fn gauss(d: f32, theta: f32) -> f32 {
    (-d * d / (2.0 * theta * theta)).exp()
}

/// One low-resolution neighbour: view depth (≤ 0: background), normal, value.
#[derive(Clone, Copy, Debug)]
pub struct LowSample {
    /// Linear view depth, world units; ≤ 0 marks background.
    pub depth: f32,
    /// Unit geometric normal.
    pub normal: Vec3,
    /// Accumulated inter-object occlusion.
    pub value: f32,
}

/// The 2×2 neighbours (row-major: (0,0), (1,0), (0,1), (1,1)) and tent
/// fractions of full-resolution pixel `(x, y)` at resolution divisor `scale`,
/// clamped to a `low_w × low_h` target.
pub fn neighbours(
    x: u32,
    y: u32,
    scale: u32,
    low_w: u32,
    low_h: u32,
) -> ([(u32, u32); 4], [f32; 2]) {
    let s = scale as f32;
    let u = [(x as f32 + 0.5) / s - 0.5, (y as f32 + 0.5) / s - 0.5];
    let base = [u[0].floor() as i64, u[1].floor() as i64];
    let f = [u[0] - u[0].floor(), u[1] - u[1].floor()];
    let c = |v: i64, hi: u32| v.clamp(0, hi as i64 - 1) as u32;
    let at = |k: i64| (c(base[0] + (k & 1), low_w), c(base[1] + (k >> 1), low_h));
    ([at(0), at(1), at(2), at(3)], f)
}

/// The upsampled value at a full-resolution pixel with depth `z` and normal
/// `n`, from its 2×2 `low` neighbours in [`neighbours`] order.
pub fn upsample(z: f32, n: Vec3, low: &[LowSample; 4], frac: [f32; 2]) -> f32 {
    let (mut sum, mut weight) = (0.0f32, 0.0f32);
    let (mut nearest, mut nearest_dz) = (0.0f32, f32::MAX);
    for (k, s) in low.iter().enumerate() {
        let tx = if k & 1 == 1 { frac[0] } else { 1.0 - frac[0] };
        let ty = if k >> 1 == 1 { frac[1] } else { 1.0 - frac[1] };
        if s.depth <= 0.0 {
            continue;
        }
        let dz = (z - s.depth).abs() / z;
        let w = tx * ty * gauss((n - s.normal).length(), THETA_NORMAL) * gauss(dz, THETA_DEPTH);
        sum += w * s.value;
        weight += w;
        if dz < nearest_dz {
            nearest_dz = dz;
            nearest = s.value;
        }
    }
    if weight < MIN_WEIGHT {
        nearest
    } else {
        sum / weight
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(depth: f32, normal: Vec3, value: f32) -> LowSample {
        LowSample {
            depth,
            normal,
            value,
        }
    }

    #[test]
    fn half_resolution_neighbours_and_tent() {
        // Full pixel 0 at half res: centre 0.5 / 2 - 0.5 = -0.25 -> base -1, f 0.75.
        let (n, f) = neighbours(0, 0, 2, 8, 8);
        assert_eq!(n[0], (0, 0));
        assert_eq!(n[3], (0, 0), "clamped at the border");
        assert!((f[0] - 0.75).abs() < 1e-6);
        let (n, f) = neighbours(3, 5, 2, 8, 8);
        assert_eq!((n[0], n[3]), ((1, 2), (2, 3)));
        assert!((f[0] - 0.25).abs() < 1e-6 && (f[1] - 0.25).abs() < 1e-6);
        let (_, f) = neighbours(5, 5, 4, 8, 8);
        assert!((f[0] - 0.875).abs() < 1e-6);
    }

    #[test]
    fn flat_region_is_bilinear() {
        let low = [
            s(10.0, Vec3::Z, 0.0),
            s(10.0, Vec3::Z, 1.0),
            s(10.0, Vec3::Z, 0.0),
            s(10.0, Vec3::Z, 1.0),
        ];
        let v = upsample(10.0, Vec3::Z, &low, [0.25, 0.5]);
        assert!((v - 0.25).abs() < 1e-6, "{v}");
    }

    #[test]
    fn guides_reject_other_surfaces() {
        // Two neighbours on another surface (different normal and depth).
        let low = [
            s(10.0, Vec3::Z, 0.2),
            s(5.0, Vec3::X, 0.9),
            s(10.0, Vec3::Z, 0.2),
            s(5.0, Vec3::X, 0.9),
        ];
        let v = upsample(10.0, Vec3::Z, &low, [0.5, 0.5]);
        assert!((v - 0.2).abs() < 1e-4, "{v}");
        // Normal alone (same depth) also separates.
        let low2 = [low[0], s(10.0, Vec3::X, 0.9), low[2], s(10.0, Vec3::X, 0.9)];
        assert!((upsample(10.0, Vec3::Z, &low2, [0.5, 0.5]) - 0.2).abs() < 1e-4);
    }

    #[test]
    fn fallback_to_nearest_depth_and_background() {
        let low = [
            s(20.0, Vec3::X, 0.3),
            s(12.0, Vec3::X, 0.7),
            s(-1.0, Vec3::Z, 1.0),
            s(0.0, Vec3::Z, 1.0),
        ];
        // Every weight is ~0 (normal Z against X): nearest depth (12) wins.
        assert_eq!(upsample(10.0, Vec3::Z, &low, [0.5, 0.5]), 0.7);
        let bg = [s(0.0, Vec3::Z, 1.0); 4];
        assert_eq!(upsample(10.0, Vec3::Z, &bg, [0.5, 0.5]), 0.0);
    }
}
