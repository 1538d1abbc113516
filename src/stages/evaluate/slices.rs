//! Occlusion by slices: exact along each sampled great half-circle of the
//! hemisphere, stratified only across them.
//!
//! Why: a texel's occlusion with binary visibility and a hard cut at δ is
//! O = (1/π)∫ v(ω) cos θ dω. Rays sample both angles of ω, and their
//! noise is that of a 2D indicator. Written in the azimuth φ about the
//! normal and the signed angle α from it in the plane of azimuth φ (one
//! plane holds the half-circles of φ and φ + π),
//!
//!   O = (1/π)∫₀^π g(φ) dφ,  g(φ) = ∫_{−π/2}^{π/2} v(α, φ) cos α |sin α| dα,
//!
//! and g(φ) is exact from the triangles that plane cuts within δ: each cuts
//! it in a segment, the segment clipped to the δ-disk and to the tangent
//! half-plane is seen under one interval of α, v is 1 on the union of those
//! intervals, and with s = sin α the weight integrates to s|s|/2 (no trig).
//! g is continuous in φ wherever the surfaces are, so the K planes at
//! φₖ = π(k + ξ)/K (ξ the texel's own shift: unbiased) converge much faster
//! than rays.

use glam::{Vec2, Vec3, Vec4};

use super::choose::Tally;
use super::raytrace::Scene;
use super::sampling::{to_unit, Frame};
use super::wide::PLANE_PACKET;

impl Scene {
    /// The occlusion of the hemisphere of the texel frame `frame` seen from
    /// `o`, with hits within `t_max` blocking (any original triangle when
    /// `two_sided`, else front faces), by `planes` slices (module docs).
    /// `spans` is scratch.
    pub(super) fn sliced(
        &self,
        o: Vec3,
        frame: Frame,
        planes: u32,
        t_max: f32,
        two_sided: bool,
        spans: &mut Spans,
    ) -> f32 {
        self.sliced_tallied(o, frame, planes, t_max, two_sided, spans, &mut ())
    }

    /// [`Scene::sliced`], its work counted into `tally` ([`super::choose`]).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn sliced_tallied(
        &self,
        o: Vec3,
        frame: Frame,
        planes: u32,
        t_max: f32,
        two_sided: bool,
        spans: &mut Spans,
        tally: &mut impl Tally,
    ) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let ((tangent, bitangent, nrm), (sx, _)) = frame;
        let planes = planes.max(1) as usize;
        let xi = to_unit(sx);
        let to = self.to_bvh;
        spans.resize_with(PLANE_PACKET, Vec::new);
        let mut total = 0.0f32;
        for first in (0..planes).step_by(PLANE_PACKET) {
            let count = (planes - first).min(PLANE_PACKET);
            let mut axes = [(Vec3::ZERO, Vec3::ZERO); PLANE_PACKET];
            for (p, axis) in axes[..count].iter_mut().enumerate() {
                let phi = std::f32::consts::PI * ((first + p) as f32 + xi) / planes as f32;
                let (s, c) = phi.sin_cos();
                *axis = (c * tangent + s * bitangent, c * bitangent - s * tangent);
                spans[p].clear();
            }
            let normals: [Vec3; PLANE_PACKET] = std::array::from_fn(|p| axes[p].1);
            // The planes' normals by axis, four planes per lane group.
            let by_axis: [[Vec4; PLANE_PACKET / 4]; 3] = std::array::from_fn(|a| {
                std::array::from_fn(|g| {
                    Vec4::from_array(std::array::from_fn(|l| normals[4 * g + l][a]))
                })
            });
            let mut leaf = |slot: usize, mut mask: u16| {
                tally.slice_offer();
                let tri = &self.tris[slot];
                if two_sided && !tri.probed {
                    return;
                }
                let p0 = tri.p0 - o;
                if !two_sided && tri.e1.cross(tri.e2).dot(p0) >= 0.0 {
                    return;
                }
                let v = [p0, p0 + tri.e1, p0 + tri.e2];
                // Each plane's side of each corner, four planes at a time:
                // the planes the triangle crosses, without a branch each.
                let mut sides = [[Vec4::ZERO; PLANE_PACKET / 4]; 3];
                let mut crossed = 0u16;
                for g in 0..PLANE_PACKET / 4 {
                    if (mask >> (4 * g)) & 0xF == 0 {
                        continue;
                    }
                    for (c, p) in v.iter().enumerate() {
                        sides[c][g] =
                            by_axis[0][g] * p.x + by_axis[1][g] * p.y + by_axis[2][g] * p.z;
                    }
                    let lo = sides[0][g].min(sides[1][g]).min(sides[2][g]);
                    let hi = sides[0][g].max(sides[1][g]).max(sides[2][g]);
                    crossed |=
                        ((lo.cmplt(Vec4::ZERO) & hi.cmpge(Vec4::ZERO)).bitmask() as u16) << (4 * g);
                }
                mask &= crossed;
                tally.crossings(mask.count_ones());
                while mask != 0 {
                    let p = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    let (g, l) = (p / 4, p % 4);
                    // Spelled out: `[_; 3]::map` was not inlined here (a
                    // call per crossed plane, a tenth of suzanne's bake).
                    let side = [sides[0][g][l], sides[1][g][l], sides[2][g][l]];
                    span(v, side, (axes[p].0, nrm), t_max, &mut spans[p]);
                }
            };
            let all = ((1u32 << count) - 1) as u16;
            match &self.wide {
                Some(wide) => wide.walk_planes(to * o, (&normals[..count], nrm), to * t_max, leaf),
                // A tree too deep for the walk's stack: every triangle, each
                // for every plane (its own tests reject what is not cut).
                None => (0..self.tris.len()).for_each(|slot| leaf(slot, all)),
            }
            total += spans[..count]
                .iter_mut()
                .map(|s| union_weight(s))
                .sum::<f32>();
        }
        total / planes as f32
    }
}

/// Scratch of [`Scene::sliced`]: each plane's intervals.
pub(super) type Spans = Vec<Vec<(f32, f32)>>;

/// The interval of the pseudo-angle κ (see [`pseudo`]) under which the
/// triangle `v` (relative to the origin) is seen in the plane m·p = 0 with
/// in-plane axes `d` (α = 90°) and `n` (α = 0), cut to distance `t_max` and
/// to n·p ≥ 0, pushed onto `out` (nothing where it is not).
///
/// Why it pushes rather than returns: a returned pair met the cold path's
/// in memory, stored as two floats and read back as one pair, a load that
/// waits on both stores (15% of the slices' time on the lantern).
#[inline]
fn span(v: [Vec3; 3], side: [f32; 3], (d, n): (Vec3, Vec3), t_max: f32, out: &mut Vec<(f32, f32)>) {
    let below = [side[0] < 0.0, side[1] < 0.0, side[2] < 0.0];
    // The crossing point of edge (i, j), times a positive factor (the
    // edge's side difference), which κ does not see: no division.
    let end = |(si, vi): (f32, Vec3), (sj, vj): (f32, Vec3)| {
        let scale = si - sj;
        let p = (si * vj - sj * vi) * scale.signum();
        (Vec2::new(d.dot(p), n.dot(p)), scale.abs())
    };
    let [c0, c1, c2] = [(side[0], v[0]), (side[1], v[1]), (side[2], v[2])];
    // The two edges whose corners lie on opposite sides, in the order
    // (0, 1), (1, 2), (2, 0); picked by a match rather than found by a
    // loop into an array (whose run-time index kept it in memory: a
    // quarter of the slices' time on the lantern).
    let ((a, sa), (b, sb)) = match (below[0] != below[1], below[1] != below[2]) {
        (true, true) => (end(c0, c1), end(c1, c2)),
        (true, false) => (end(c0, c1), end(c2, c0)),
        (false, true) => (end(c1, c2), end(c2, c0)),
        (false, false) => return,
    };
    let r2 = t_max * t_max;
    let inside =
        |p: Vec2, scale: f32| !t_max.is_finite() || p.length_squared() <= r2 * scale * scale;
    if a.y >= 0.0 && b.y >= 0.0 && inside(a, sa) && inside(b, sb) {
        let (ka, kb) = (pseudo(a), pseudo(b));
        if ka != kb && ka.is_finite() && kb.is_finite() {
            out.push((ka.min(kb), ka.max(kb)));
        }
        return;
    }
    if let Some(span) = clipped(a / sa, b / sb, t_max) {
        out.push(span);
    }
}

/// [`span`] for a segment [`a`, `b`] (true coordinates) that crosses the
/// tangent line or the δ-circle: cut to both first.
#[cold]
fn clipped(mut a: Vec2, mut b: Vec2, t_max: f32) -> Option<(f32, f32)> {
    // Above the tangent plane.
    if a.y < 0.0 && b.y < 0.0 {
        return None;
    }
    if a.y < 0.0 || b.y < 0.0 {
        let t = a.y / (a.y - b.y);
        let z = Vec2::new(a.x + (b.x - a.x) * t, 0.0);
        if a.y < 0.0 {
            a = z;
        } else {
            b = z;
        }
    }
    // Within the δ-disk: |a + u(b − a)|² ≤ t_max² for u in [0, 1].
    if t_max.is_finite() {
        let e = b - a;
        let (qa, qb, qc) = (e.dot(e), a.dot(e), a.dot(a) - t_max * t_max);
        if qa <= 0.0 {
            return None;
        }
        let disc = qb * qb - qa * qc;
        if disc < 0.0 {
            return None;
        }
        let root = disc.sqrt();
        let (u0, u1) = (((-qb - root) / qa).max(0.0), ((-qb + root) / qa).min(1.0));
        if u0 >= u1 {
            return None;
        }
        (a, b) = (a + e * u0, a + e * u1);
    }
    ordered(pseudo(a), pseudo(b))
}

/// The interval between two pseudo-angles, None where it is empty.
#[inline]
fn ordered(ka: f32, kb: f32) -> Option<(f32, f32)> {
    (ka != kb && ka.is_finite() && kb.is_finite()).then(|| (ka.min(kb), ka.max(kb)))
}

/// The pseudo-angle κ = x/(|x| + z) of a point (x, z), z ≥ 0: increasing
/// in α = atan2(x, z) on [−90°, 90°], blind to a positive scale, and
/// tan α = κ/(1 − |κ|) (so sin²α = κ²/(κ² + (1 − |κ|)²), [`weight`]).
#[inline]
fn pseudo(p: Vec2) -> f32 {
    p.x / (p.x.abs() + p.y)
}

/// ∫₀^α cos a |sin a| da = sin α |sin α| / 2 at pseudo-angle κ.
#[inline]
fn weight(k: f32) -> f32 {
    let c = 1.0 - k.abs();
    0.5 * k * k.abs() / (k * k + c * c)
}

/// ∫ cos α |sin α| dα over the union of the intervals `spans` of the
/// pseudo-angle (sorted in place).
fn union_weight(spans: &mut [(f32, f32)]) -> f32 {
    let f = weight;
    spans.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let mut total = 0.0;
    let mut open: Option<(f32, f32)> = None;
    for &(lo, hi) in spans.iter() {
        open = match open {
            Some((a, b)) if lo <= b => Some((a, b.max(hi))),
            Some((a, b)) => {
                total += f(b) - f(a);
                Some((lo, hi))
            }
            None => Some((lo, hi)),
        };
    }
    if let Some((a, b)) = open {
        total += f(b) - f(a);
    }
    total
}

#[cfg(test)]
#[path = "slices_tests.rs"]
mod tests;
