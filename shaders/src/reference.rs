//! CPU reference of `wgsl/common/occlusion.wgsl`, mirrored line by line.
//!
//! Every function, struct and constant here has the same name, the same
//! constants and the same order of operations as its WGSL twin, and the code
//! is written "un-idiomatically" on purpose (small `dot`/`cross`/`clamp`
//! helpers, index loops, `select`) so that the two files can be read side by
//! side. Change them together.
//!
//! One body, two precisions: the `aov_reference!` macro generates
//! * the f32 version at this module's top level ([`aov_occlusion`],
//!   [`aov_form_factor`], [`aov_falloff`], [`AoParams`]), used by the baker's
//!   CPU backend; it must match the GPU;
//! * the f64 version in [`f64`](mod@f64) (`reference::f64::aov_occlusion`, ...), used
//!   for the closed-form checks of docs/aov-spec.md section 8.
//!
//! Math: McGuire 2010 (AOV), Carlsson 2010 (thesis), docs/aov-spec.md
//! sections 1, 2, 3, 5 and 6.5.

#![allow(
    clippy::needless_range_loop,
    clippy::neg_cmp_op_on_partial_ord,
    reason = "mirror WGSL: index loops, and `!(a > b)` is NaN-aware on purpose"
)]

/// Generates the reference for one float type `$f` with vector type `$V`.
macro_rules! aov_reference {
    ($f:ident, $V:ident) => {
        use glam::$V;

        /// 1 / (2 pi): the Lambert-sum normalisation (spec 2.3; not 1 / pi).
        pub const AOV_INV_TWO_PI: $f = 0.5 * core::$f::consts::FRAC_1_PI;

        /// Zero-length-edge guard (spec 2.4): a Lambert term is skipped when
        /// `|a_j x a_{j+1}|^2 <= eps^2 |a_j|^2 |a_{j+1}|^2` and `a_j . a_{j+1} > 0`,
        /// i.e. when the edge subtends `sin(theta) <= 1e-6` (theta near 0 only;
        /// theta near pi is kept, see the WGSL `aov_lambert`). This catches the
        /// nearly duplicate vertices that clipping at a vertex produces in f32
        /// (about 1e-7 relative noise); a skipped term is worth at most 1.6e-7.
        pub const AOV_EDGE_EPS: $f = 1e-6;

        /// Evaluation parameters of [`aov_occlusion`].
        ///
        /// Keep in sync with wgsl/common/occlusion.wgsl (`struct AoParams`:
        /// four floats, this order).
        #[repr(C)]
        #[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
        pub struct AoParams {
            /// `1 / delta`, world units^-1 (delta = maximum obscurance
            /// distance). `0.0` means delta = infinity: g_P is omitted, but
            /// the one-sided front test is kept (spec 3.5).
            pub inv_max_distance: $f,
            /// `eps_h`, world units: the contribution is 0 unless the receiver's
            /// height above the occluder plane `h > eps_front` (spec 2.1).
            pub eps_front: $f,
            /// `eps_clip`, world units: the contribution is 0 if every occluder
            /// vertex is less than `eps_clip` above the receiver's tangent
            /// plane, `max_i s_i < eps_clip` (spec 2.2 case 1).
            pub eps_clip: $f,
            /// World units: every occluder vertex is moved by
            /// `-offset * n_P` (along `m_3 = m_k`) before anything else
            /// (spec 6.5).
            pub offset: $f,
        }

        impl AoParams {
            /// Parameters for baking a scene whose occluders have bounding-box
            /// diagonal `size` (world units); `max_distance` is delta in world
            /// units (must be > 0), `None` = infinite (g_P omitted).
            ///
            /// Epsilons are relative to the object size, not absolute (spec 6.6,
            /// pitfall 5: UV-rasterised positions carry about 1e-7 * |x| error):
            /// `eps_front = 5e-6 * size`, `eps_clip = 5e-5 * size`,
            /// `offset = 2e-4 * size` (spec 6.5 suggests 1e-4..1e-3 * size;
            /// the low end, because the offset also opens slits of width
            /// `offset` at concave corners: 2e-4 keeps the light leaking into a
            /// closed room's corners below 0.003 at 128² maps, where 5e-4 gave 0.0055).
            /// The offset must exceed `eps_clip`: coplanar contact faces (a
            /// cube resting on a floor) then see each other at
            /// `s = offset > eps_clip` and are fully occluded, while a
            /// receiver's own triangle and its coplanar neighbours drop to
            /// `s = -offset` and are clipped away cleanly.
            pub fn for_scene(size: $f, max_distance: Option<$f>) -> Self {
                Self {
                    inv_max_distance: max_distance.map_or(0.0, |d| 1.0 / d),
                    eps_front: 5e-6 * size,
                    eps_clip: 5e-5 * size,
                    offset: 2e-4 * size,
                }
            }

            /// Parameters for closed-form tests at unit scale: infinite
            /// distance, no offset, `eps_clip = 0`, and a tiny
            /// `eps_front = 1e-9` world units (the front test stays one-sided).
            pub fn exact() -> Self {
                Self {
                    inv_max_distance: 0.0,
                    eps_front: 1e-9,
                    eps_clip: 0.0,
                    offset: 0.0,
                }
            }
        }

        // WGSL built-ins, so that the bodies below read like the shader.
        fn dot(a: $V, b: $V) -> $f {
            a.dot(b)
        }
        fn cross(a: $V, b: $V) -> $V {
            a.cross(b)
        }
        fn length(a: $V) -> $f {
            a.length()
        }
        fn normalize(a: $V) -> $V {
            a / a.length()
        }
        fn sqrt(a: $f) -> $f {
            a.sqrt()
        }
        fn atan2(y: $f, x: $f) -> $f {
            y.atan2(x)
        }
        fn clamp(a: $f, lo: $f, hi: $f) -> $f {
            a.max(lo).min(hi)
        }
        fn select(f: usize, t: usize, cond: bool) -> usize {
            if cond {
                t
            } else {
                f
            }
        }

        /// A triangle clipped against a plane: 3 or 4 vertices (0 when nothing
        /// is kept), in the cyclic order of the original triangle. Entries
        /// `>= count` are zero. (WGSL: `count` is `u32`.)
        #[derive(Clone, Copy, Debug, Default)]
        pub(crate) struct AovPolygon {
            pub(crate) v: [$V; 4],
            pub(crate) count: usize,
        }

        /// Sutherland-Hodgman clip of `(a0, a1, a2)` (relative to x) against
        /// `s = 0`, keeping `s >= 0`, cyclic order preserved (spec 2.2).
        pub(crate) fn aov_clip_polygon(
            a0: $V,
            a1: $V,
            a2: $V,
            s0: $f,
            s1: $f,
            s2: $f,
        ) -> AovPolygon {
            let a: [$V; 3] = [a0, a1, a2];
            let s: [$f; 3] = [s0, s1, s2];
            let mut poly = AovPolygon::default(); // WGSL: zero-initialised `var`
            poly.count = 0;
            for i in 0..3 {
                let j = select(i + 1, 0, i == 2);
                let u = a[i];
                let w = a[j];
                let su = s[i];
                let sw = s[j];
                if su >= 0.0 {
                    poly.v[poly.count] = u;
                    poly.count += 1;
                }
                if (su >= 0.0) != (sw >= 0.0) {
                    // Lerp form q = u + t (w - u), t = s_u / (s_u - s_w).
                    let t = su / (su - sw);
                    poly.v[poly.count] = u + t * (w - u);
                    poly.count += 1;
                }
            }
            poly
        }

        /// Lambert's formula (spec 2.3), signed, not clamped:
        /// `(1 / 2pi) sum_j atan2(|c|, a.b) (n . c) / |c|`, `c = a_{j+1} x a_j`.
        pub(crate) fn aov_lambert(poly: AovPolygon, n: $V) -> $f {
            let v = poly.v;
            let mut sum: $f = 0.0;
            for j in 0..poly.count {
                let a = v[j];
                let b = v[select(j + 1, 0, j + 1 == poly.count)];
                let c = cross(b, a);
                let c2 = dot(c, c);
                let ab = dot(a, b);
                // Zero-length-edge guard (spec 2.4): skip nearly coincident
                // directions (theta -> 0); keep nearly opposite ones (theta ->
                // pi: huge occluders with an edge passing close to x).
                if c2 > 0.0
                    && (ab < 0.0 || c2 > AOV_EDGE_EPS * AOV_EDGE_EPS * dot(a, a) * dot(b, b))
                {
                    let cl = sqrt(c2);
                    let theta = atan2(cl, ab);
                    sum += theta * dot(n, c) / cl;
                }
            }
            sum * AOV_INV_TWO_PI
        }

        /// Clipped Lambert form factor AO_P alone (spec 2.2-2.4) of triangle
        /// `(p0, p1, p2)` seen from `x` with unit normal `n`: 0 if
        /// `max_i s_i < eps_clip`, else clip against the tangent plane and sum.
        /// No front-side test and not clamped: a back-facing triangle gives a
        /// negative value (spec T8).
        pub fn aov_form_factor(x: $V, n: $V, p0: $V, p1: $V, p2: $V, eps_clip: $f) -> $f {
            let a0 = p0 - x;
            let a1 = p1 - x;
            let a2 = p2 - x;
            let s0 = dot(a0, n);
            let s1 = dot(a1, n);
            let s2 = dot(a2, n);
            // "max_i s_i < eps_clip"; a NaN height counts as below.
            if !(s0 >= eps_clip || s1 >= eps_clip || s2 >= eps_clip) {
                return 0.0;
            }
            let poly = aov_clip_polygon(a0, a1, a2, s0, s1, s2);
            aov_lambert(poly, n)
        }

        /// Falloff g_P (spec 3.1) with kappa = 1 and c_P = 1 on the unclipped
        /// triangle: `prod_i sat(1 - d_i / delta) * sat(1 - h / delta)`.
        /// Returns 1 when `inv_max_distance == 0` (delta = infinity) and 0 for a
        /// degenerate triangle.
        pub fn aov_falloff(x: $V, p0: $V, p1: $V, p2: $V, inv_max_distance: $f) -> $f {
            if inv_max_distance == 0.0 {
                return 1.0;
            }
            let e = cross(p1 - p0, p2 - p0);
            let area2 = length(e);
            if !(area2 > 0.0) {
                return 0.0;
            }
            let n_p = e / area2;
            let p: [$V; 3] = [p0, p1, p2];
            let mut g: $f = 1.0;
            for i in 0..3 {
                let j = select(i + 1, 0, i == 2);
                let m = normalize(cross(n_p, p[j] - p[i]));
                let d = dot(p[i] - x, m);
                g *= clamp(1.0 - d * inv_max_distance, 0.0, 1.0);
            }
            let h = dot(x - p0, n_p);
            g *= clamp(1.0 - h * inv_max_distance, 0.0, 1.0);
            g
        }

        /// `sat(g_P(x) * AO_P(x))` for receiver point `x` with unit normal `n`
        /// and occluder triangle `(p0, p1, p2)`, front side = direction of
        /// `(p1 - p0) x (p2 - p0)`. Order: offset along `-n_P`, degenerate
        /// triangle, front test `h > eps_front`, falloff (0 -> early out),
        /// clipped form factor, clamp to [0, 1].
        pub fn aov_occlusion(x: $V, n: $V, p0: $V, p1: $V, p2: $V, params: AoParams) -> $f {
            let e = cross(p1 - p0, p2 - p0);
            // 2 A_P; zero or NaN area means n_P is undefined (spec 2.4).
            let area2 = length(e);
            if !(area2 > 0.0) {
                return 0.0;
            }
            let n_p = e / area2;
            // Offset along m_3 = -n_P (spec 6.5); n_P itself is unchanged by it.
            let q0 = p0 - params.offset * n_p;
            let q1 = p1 - params.offset * n_p;
            let q2 = p2 - params.offset * n_p;
            // One-sided occluder (spec 2.1), kept even when g is omitted (3.5).
            let h = dot(x - q0, n_p);
            if !(h > params.eps_front) {
                return 0.0;
            }
            let g = aov_falloff(x, q0, q1, q2, params.inv_max_distance);
            if !(g > 0.0) {
                return 0.0;
            }
            let ff = aov_form_factor(x, n, q0, q1, q2, params.eps_clip);
            clamp(g * ff, 0.0, 1.0)
        }
    };
}

aov_reference!(f32, Vec3);

/// The same reference in f64 (`glam::DVec3`), generated from the same body as
/// the f32 one; used for closed-form checks.
pub mod f64 {
    aov_reference!(f64, DVec3);
}

#[cfg(test)]
#[path = "reference_closed_form.rs"]
mod closed_form;
