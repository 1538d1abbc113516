//! World-space bent normals by rays: per covered texel, the normalised mean
//! of the unoccluded directions of a cosine-weighted ray set.
//!
//! Why rays: the bent normal is the direction of ∫ V(ω) ω (n·ω) dω over the
//! hemisphere, the cosine-weighted first moment of the open directions. With
//! cosine-weighted directions ωᵢ (pdf (n·ω)/π) the mean of V(ωᵢ) ωᵢ is an
//! unbiased estimate of it up to the factor π, which normalising drops; the
//! open hemisphere's part of that mean is known exactly ((2/3)·n), so only
//! the blocked directions are summed (a control variate: an open texel gets
//! n exactly, a half-open one only the noise of its blocked part). The
//! analytic method's per-occluder terms give the occluded solid angle, not
//! this moment, so every method takes its bent normals from here, with the
//! same visibility rule as its occlusion: the hard cut at δ and the sides
//! that block. The directions are the ray tracer's stratified, per-texel
//! shifted Hammersley sets ([`crate::stages::evaluate::raytrace`]), so the
//! result is bit-identical between runs and thread counts.

use glam::Vec3;
use rayon::prelude::*;

use crate::distance::Delta;
use crate::stages::evaluate::raytrace::{self, Backfaces, Scene, Sides};
use crate::stages::gbuffer::TexelBuffer;

/// One texel's bent normal, world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bent {
    /// Not covered (or no usable position and normal).
    Uncovered,
    /// The unit mean open direction.
    Open(Vec3),
    /// Every ray was blocked (or the texel touches a face): the normal stands in.
    Closed(Vec3),
}

impl Bent {
    /// The vector written: the bent normal, or the surface normal where
    /// every direction is blocked; `None` where not covered.
    pub fn vector(self) -> Option<Vec3> {
        match self {
            Bent::Uncovered => None,
            Bent::Open(v) | Bent::Closed(v) => Some(v),
        }
    }
}

/// What blocks a ray, and how many rays: the method's visibility rule.
#[derive(Clone, Copy, Debug)]
pub struct Visibility {
    /// Rays per texel (≥ 1; 0 is treated as 1).
    pub rays: u32,
    /// Seed of the per-texel ray sets.
    pub seed: u64,
    /// Which sides block.
    pub backfaces: Backfaces,
    /// The hard cut: hits farther than δ do not block.
    pub delta: Delta,
    /// The ray offset's scale (as in [`raytrace::occlusion_fraction`]), world units.
    pub object_size: f32,
}

/// Per texel of `gbuffer`, its bent normal over the hemisphere of its normal,
/// `occluders` blocking as `vis` says. `progress(rows_done, rows)` per row.
pub fn world_bent_normals(
    gbuffer: &TexelBuffer,
    occluders: &[[Vec3; 3]],
    vis: Visibility,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Vec<Bent> {
    let Visibility {
        rays,
        seed,
        backfaces,
        delta,
        object_size,
    } = vis;
    let (w, h) = (gbuffer.width, gbuffer.height);
    let mut out = vec![Bent::Uncovered; w * h];
    if w == 0 {
        return out;
    }
    let scene = Scene::new(occluders);
    let rays = rays.max(1);
    let t_max = delta.finite().unwrap_or(f32::INFINITY);
    let offset = raytrace::ray_offset(object_size);
    let sides = match backfaces {
        Backfaces::Ignore => Sides::Front,
        Backfaces::Count => Sides::Both,
    };
    let done = std::sync::atomic::AtomicU64::new(0);
    out.par_chunks_mut(w).enumerate().for_each(|(row, texels)| {
        if crate::cancel::requested() {
            return;
        }
        for (col, o) in texels.iter_mut().enumerate() {
            let k = row * w + col;
            if !gbuffer.covered[k] {
                continue;
            }
            let (x, nrm) = (gbuffer.position[k], gbuffer.normal[k].normalize_or_zero());
            if !x.is_finite() || nrm == Vec3::ZERO {
                continue;
            }
            if !scene.is_empty() && scene.contact(x + offset * nrm, nrm, offset) {
                *o = Bent::Closed(nrm);
                continue;
            }
            let origin = scene.ray_origin(x, nrm, offset, sides == Sides::Both);
            // The hemisphere's own moment is known: the mean of cosine-weighted
            // directions is (2/3)·n. Subtracting the blocked ones from it (a
            // control variate) leaves only the blocked part's sampling noise.
            let mut blocked = glam::DVec3::ZERO;
            let mut open = 0u32;
            for dir in raytrace::directions(nrm, seed, k as u64, rays) {
                if scene.any_hit(origin, dir, t_max, sides) {
                    blocked += dir.as_dvec3();
                } else {
                    open += 1;
                }
            }
            let moment = nrm.as_dvec3() * (2.0 / 3.0) - blocked / rays as f64;
            let mean = moment.normalize_or_zero().as_vec3();
            *o = if open == 0 || mean == Vec3::ZERO || mean.dot(nrm) <= 0.0 {
                Bent::Closed(nrm)
            } else {
                Bent::Open(mean)
            };
        }
        let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(d, h as u64);
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ V ω (n·ω) dω by midpoint quadrature in (θ, φ) over the upper
    /// hemisphere of n = +z, V from `blocked`, normalised.
    pub(crate) fn quadrature(blocked: impl Fn(Vec3) -> bool) -> glam::DVec3 {
        let (nt, np) = (600, 1200);
        let mut sum = glam::DVec3::ZERO;
        for i in 0..nt {
            let theta = (i as f64 + 0.5) / nt as f64 * std::f64::consts::FRAC_PI_2;
            for j in 0..np {
                let phi = (j as f64 + 0.5) / np as f64 * std::f64::consts::TAU;
                let w = glam::DVec3::new(
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                );
                if !blocked(w.as_vec3()) {
                    // dω = sin θ dθ dφ; cos weight n·ω = cos θ.
                    sum += w * theta.cos() * theta.sin();
                }
            }
        }
        sum.normalize()
    }

    fn vis(rays: u32, delta: Delta) -> Visibility {
        Visibility {
            rays,
            seed: 0,
            backfaces: Backfaces::Count,
            delta,
            object_size: 1.0,
        }
    }

    fn floor_texels(points: &[Vec3]) -> TexelBuffer {
        TexelBuffer {
            width: points.len(),
            height: 1,
            position: points.to_vec(),
            normal: vec![Vec3::Z; points.len()],
            covered: vec![true; points.len()],
        }
    }

    fn angle_deg(a: Vec3, b: glam::DVec3) -> f64 {
        a.as_dvec3()
            .normalize()
            .dot(b)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }

    /// A floor (z = 0) beside a long wall (the plane x = 1, 0 ≤ z ≤ 2,
    /// |y| ≤ 20, facing −x): at δ = ∞ and at δ = 1.5, the bent normals at
    /// several distances from the wall against quadrature, within 1.5°.
    #[test]
    fn floor_beside_a_long_wall_matches_quadrature() {
        let (a, b, c, d) = (
            Vec3::new(1.0, -20.0, 0.0),
            Vec3::new(1.0, 20.0, 0.0),
            Vec3::new(1.0, 20.0, 2.0),
            Vec3::new(1.0, -20.0, 2.0),
        );
        // Wound so that its front, (c−a)×(b−a), faces −x, toward the floor.
        let wall = vec![[a, c, b], [a, d, c]];
        let points: Vec<Vec3> = [0.0f32, 0.4, 0.7, 0.9]
            .iter()
            .map(|&x| Vec3::new(x, 0.0, 0.0))
            .collect();
        let texels = floor_texels(&points);
        for delta in [Delta::INFINITE, Delta::world(1.5).unwrap()] {
            let bent = world_bent_normals(
                &texels,
                &wall,
                vis(super::super::BentOptions::default().rays, delta),
                &|_, _| {},
            );
            for (p, b) in points.iter().zip(&bent) {
                let Bent::Open(v) = *b else {
                    panic!("texel at {p} is {b:?}");
                };
                assert!((v.length() - 1.0).abs() < 1e-5, "not unit: {v}");
                let t_max = delta.finite().map_or(f64::INFINITY, |d| d as f64);
                let exact = quadrature(|w| {
                    // The ray p + t w meets the plane x = 1 at t = (1 − px)/wx.
                    if w.x <= 0.0 {
                        return false;
                    }
                    let t = (1.0 - p.x as f64) / w.x as f64;
                    let hit = p.as_dvec3() + t * w.as_dvec3();
                    t <= t_max && hit.z <= 2.0 && hit.y.abs() <= 20.0
                });
                let err = angle_deg(v, exact);
                assert!(err < 1.5, "{delta:?} at {p}: {v} vs {exact}, {err:.3}°");
                // And it does lean away from the wall.
                assert!(v.x < -0.05, "{v}");
            }
        }
    }

    #[test]
    fn open_texels_get_the_normal_and_blocked_ones_are_closed() {
        let texels = floor_texels(&[Vec3::ZERO]);
        let open = world_bent_normals(&texels, &[], vis(256, Delta::INFINITE), &|_, _| {});
        let Bent::Open(v) = open[0] else { panic!() };
        assert!(v.angle_between(Vec3::Z).to_degrees() < 0.5, "{v}");
        // A lid just above the texel (both sides block) closes every direction.
        let lid = [
            Vec3::new(-100.0, -100.0, 0.1),
            Vec3::new(100.0, -100.0, 0.1),
            Vec3::new(0.0, 100.0, 0.1),
        ];
        let closed = world_bent_normals(&texels, &[lid], vis(64, Delta::INFINITE), &|_, _| {});
        assert_eq!(closed[0], Bent::Closed(Vec3::Z));
        // Uncovered stays uncovered.
        let mut none = floor_texels(&[Vec3::ZERO]);
        none.covered[0] = false;
        let b = world_bent_normals(&none, &[lid], vis(8, Delta::INFINITE), &|_, _| {});
        assert_eq!(b[0], Bent::Uncovered);
    }
}
