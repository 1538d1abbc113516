//! CPU reference of `wgsl/common/hardcut.wgsl`, mirrored line by line: the
//! exact per-occluder **hard-cut** occlusion term.
//!
//! Why a module of its own: [`aov_occlusion`](crate::reference::aov_occlusion)
//! is McGuire's AOV term, the clipped form factor times the linear falloff
//! g_P, and existing bakes must stay byte-identical, so the hard cut lives
//! beside it rather than inside it. "Max distance delta" in Blender, Substance
//! or Marmoset means a hard cut: a direction is blocked when its ray hits
//! within delta. For one triangle P that is the form factor of
//! `R = P ∩ B(x, delta) ∩ {above x's tangent plane}`, which
//! [`aov_hardcut_occlusion`] computes in closed form: straight boundary pieces
//! by Lambert's edge term (the one `aov_form_factor` uses), circular arcs by
//! `-(1/(2 pi delta^2)) [h rho n.(n_P x (u0 - u1)) + rho^2 D (n.n_P)]`.
//! The derivation (Stokes on `n.(a x da)/|a|^2`, the fan decomposition that
//! makes each edge's arcs independent and free of 2 pi ambiguities) is
//! written out at the top of the WGSL file.
//!
//! As in [`crate::reference`], one macro body gives the f32 version at this
//! module's top level (it must match the GPU) and the f64 version in [`f64`](mod@f64)
//! (for the quadrature and closed-form tests); the code reads like the
//! shader on purpose. With delta = infinity the result is bit for bit
//! `aov_occlusion`'s, except where x lies more than a quarter offset behind
//! P's own plane (then P's back side counts where P stands: the ray
//! tracer's contact rule, see [`aov_hardcut_occlusion`]).

#![allow(
    clippy::needless_range_loop,
    clippy::neg_cmp_op_on_partial_ord,
    clippy::too_many_arguments,
    reason = "mirror WGSL: index loops, NaN-aware `!(a > b)`, the shader's argument lists"
)]

/// Generates the hard-cut reference for one float type `$f` with vector
/// type `$V`, on top of the reference module `$r` of the same precision.
macro_rules! aov_hardcut {
    ($f:ident, $V:ident, $($r:ident)::+) => {
        use glam::$V;
        use $($r)::+::{
            aov_clip_polygon, aov_form_factor, aov_lambert, AoParams, AovPolygon,
            AOV_EDGE_EPS, AOV_INV_TWO_PI,
        };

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

        /// `a + t (b - a)`, returning `a` and `b` themselves at the ends.
        fn aov_hardcut_lerp(a: $V, b: $V, t: $f) -> $V {
            if t <= 0.0 {
                return a;
            }
            if t >= 1.0 {
                return b;
            }
            a + t * (b - a)
        }

        /// One straight Lambert term without the `1/2pi`:
        /// `theta n.(b x a)/|b x a|`, with `aov_lambert`'s guard.
        fn aov_hardcut_edge(a: $V, b: $V, n: $V) -> $f {
            let c = cross(b, a);
            let c2 = dot(c, c);
            let ab = dot(a, b);
            if c2 > 0.0 && (ab < 0.0 || c2 > AOV_EDGE_EPS * AOV_EDGE_EPS * dot(a, a) * dot(b, b))
            {
                let cl = sqrt(c2);
                let theta = atan2(cl, ab);
                return theta * dot(n, c) / cl;
            }
            0.0
        }

        /// Unit direction from the disk centre `c` to `a`; zero if `a == c`.
        fn aov_hardcut_dir(a: $V, c: $V) -> $V {
            let r = a - c;
            let l = length(r);
            if !(l > 0.0) {
                return $V::ZERO;
            }
            r / l
        }

        /// The line through edge `(a, b)` against the sphere `|p| = delta`
        /// (`delta2 = delta^2`): `qa = |b - a|^2`, `tc` the parameter of
        /// the line's point m closest to x (0 for a point edge), `chord2 =
        /// delta^2 - |m|^2`, so that the line meets the sphere at
        /// `t = tc -+ sqrt(chord2 / qa)` where `chord2 > 0`. Not the
        /// textbook discriminant `qb^2 - qa qc`: on long edges (a wall 4000
        /// long, delta 1) it cancels to noise in f32.
        struct AovChord {
            qa: $f,
            tc: $f,
            chord2: $f,
        }

        fn aov_hardcut_chord(a: $V, b: $V, delta2: $f) -> AovChord {
            let d = b - a;
            let qa = dot(d, d);
            let mut tc: $f = 0.0;
            if qa > 0.0 {
                tc = -dot(a, d) / qa;
            }
            let m = a + tc * d;
            AovChord {
                qa,
                tc,
                chord2: delta2 - dot(m, m),
            }
        }

        /// One arc term without the `1/2pi`: from the direction of `a0` to
        /// that of `a1` about `c = -h n_P`, signed angle in (-pi, pi):
        /// `-[h rho n.(n_P x (u0 - u1)) + rho^2 d (n.n_P)] / delta^2`.
        fn aov_hardcut_arc(a0: $V, a1: $V, n: $V, n_p: $V, h: $f, rho: $f, inv_d2: $f) -> $f {
            let c = -h * n_p;
            let u0 = aov_hardcut_dir(a0, c);
            let u1 = aov_hardcut_dir(a1, c);
            let d = atan2(dot(n_p, cross(u0, u1)), dot(u0, u1));
            let radial = h * rho * dot(n, cross(n_p, u0 - u1));
            let sector = rho * rho * d * dot(n, n_p);
            -(radial + sector) * inv_d2
        }

        /// Form factor of the tangent-clipped polygon `poly` (relative to x,
        /// in P's plane, counter-clockwise about `n_p`) intersected with the
        /// ball `|a| < delta`; signed, not clamped. `delta2 = delta^2`,
        /// `rho2 = delta^2 - h^2 > 0`.
        pub(crate) fn aov_hardcut_lambert(
            poly: AovPolygon,
            n: $V,
            n_p: $V,
            h: $f,
            delta2: $f,
            rho2: $f,
        ) -> $f {
            let v = poly.v;
            // Every vertex inside the ball: the plain Lambert sum.
            let mut all_in = true;
            for j in 0..poly.count {
                all_in = all_in && dot(v[j], v[j]) < delta2;
            }
            if all_in {
                return aov_lambert(poly, n);
            }
            if aov_hardcut_misses(poly, n_p, h, delta2) {
                return 0.0;
            }
            let rho = sqrt(rho2);
            let inv_d2 = 1.0 / delta2;
            let mut sum: $f = 0.0;
            // Whether some edge meets the ball (see the end).
            let mut met = false;
            for j in 0..poly.count {
                let a = v[j];
                let b = v[select(j + 1, 0, j + 1 == poly.count)];
                let a_in = dot(a, a) < delta2;
                let b_in = dot(b, b) < delta2;
                // |a + t (b - a)|^2 = delta^2: t = tc -+ sqrt(chord2 / qa).
                let line = aov_hardcut_chord(a, b, delta2);
                let qa = line.qa;
                let tc = line.tc;
                let chord2 = line.chord2;
                let mut half: $f = 0.0;
                if qa > 0.0 {
                    half = sqrt(chord2.max(0.0) / qa);
                }
                // Inside part t in [t_lo, t_hi]; wholly outside: t_lo = t_hi = 1.
                let mut t_lo: $f = 1.0;
                let mut t_hi: $f = 1.0;
                let mut inside = false;
                if a_in && b_in {
                    t_lo = 0.0;
                    t_hi = 1.0;
                    inside = true;
                } else if a_in {
                    t_lo = 0.0;
                    t_hi = clamp(tc + half, 0.0, 1.0);
                    inside = true;
                } else if b_in {
                    t_lo = clamp(tc - half, 0.0, 1.0);
                    t_hi = 1.0;
                    inside = true;
                } else if qa > 0.0 && chord2 > 0.0 && tc > 0.0 && tc < 1.0 {
                    // Both ends outside, the line's closest point on the edge
                    // and inside the ball: the edge passes through it.
                    t_lo = clamp(tc - half, 0.0, 1.0);
                    t_hi = clamp(tc + half, 0.0, 1.0);
                    inside = true;
                }
                let p_lo = aov_hardcut_lerp(a, b, t_lo);
                let p_hi = aov_hardcut_lerp(a, b, t_hi);
                if t_lo > 0.0 {
                    sum += aov_hardcut_arc(a, p_lo, n, n_p, h, rho, inv_d2);
                }
                if inside {
                    sum += aov_hardcut_edge(p_lo, p_hi, n);
                }
                met = met || inside;
                if t_hi < 1.0 {
                    sum += aov_hardcut_arc(p_hi, b, n, n_p, h, rho, inv_d2);
                }
            }
            // No edge meets the ball: the disk lies wholly inside the polygon
            // (the arcs wind once about its centre and sum to the whole cap)
            // or wholly outside, where they cancel to 0 only up to rounding
            // (1e-9 in f32 on the CPU, more on GPUs), which tile culling
            // would then drop: make that case exactly 0.
            if !met && !aov_hardcut_winds(poly, -h * n_p, n_p) {
                return 0.0;
            }
            sum * AOV_INV_TWO_PI
        }

        /// Whether the ball misses the polygon `poly` (in P's plane,
        /// relative to x, wound about `n_p`): no edge meets it (the main
        /// loop's test) and the disk's centre c = -h n_p lies on the outer
        /// side of some edge. Then the term is 0, found with no arc: most
        /// pairs a tile's culling keeps are such (the triangle lies farther
        /// than delta), and their arcs and winding cost most of the sum.
        fn aov_hardcut_misses(poly: AovPolygon, n_p: $V, h: $f, delta2: $f) -> bool {
            let v = poly.v;
            let c = -h * n_p;
            let mut outside = false;
            for j in 0..poly.count {
                let a = v[j];
                let b = v[select(j + 1, 0, j + 1 == poly.count)];
                let line = aov_hardcut_chord(a, b, delta2);
                let crosses =
                    line.qa > 0.0 && line.chord2 > 0.0 && line.tc > 0.0 && line.tc < 1.0;
                if dot(a, a) < delta2 || dot(b, b) < delta2 || crosses {
                    return false;
                }
                outside = outside || dot(n_p, cross(b - a, c - a)) < 0.0;
            }
            outside
        }

        /// Whether the polygon `poly` (in P's plane) winds about its point
        /// `c`: the signed angles between the directions from `c` to
        /// consecutive vertices sum to about ±2pi, not about 0.
        fn aov_hardcut_winds(poly: AovPolygon, c: $V, n_p: $V) -> bool {
            let v = poly.v;
            let mut turn: $f = 0.0;
            for j in 0..poly.count {
                let u0 = aov_hardcut_dir(v[j], c);
                let u1 = aov_hardcut_dir(v[select(j + 1, 0, j + 1 == poly.count)], c);
                turn += atan2(dot(n_p, cross(u0, u1)), dot(u0, u1));
            }
            turn.abs() > core::$f::consts::PI
        }

        /// Hard-cut occlusion of receiver point `x` (unit normal `n`) by
        /// triangle `(p0, p1, p2)` (front side = direction of
        /// `(p1 - p0) x (p2 - p0)`): the form factor of the part of P within
        /// delta of x and above x's tangent plane, clamped to [0, 1].
        ///
        /// Conventions as `aov_occlusion`: offset along `-n_P`, degenerate
        /// triangle gives 0, front test `h > eps_front`, `eps_clip` rejection
        /// and tangent-plane clip, NaN-safe. A receiver more than
        /// `offset / 4` behind P's own plane (the ray tracer's contact reach)
        /// gets the term of P flipped and not moved, its back side where it
        /// stands: the offset would bring P in front of it (on
        /// dragon-vcg-23k one texel 0.7e-4 of the object's size behind a
        /// face under its tangent plane read 0.92 against the reference's
        /// 0). Otherwise `inv_max_distance == 0` (delta =
        /// infinity) returns exactly `aov_occlusion`'s value; a negative or
        /// NaN `inv_max_distance`, or `h >= delta`, gives 0.
        pub fn aov_hardcut_occlusion(x: $V, n: $V, p0: $V, p1: $V, p2: $V, params: AoParams) -> $f {
            let e = cross(p1 - p0, p2 - p0);
            // 2 A_P; zero or NaN area means n_P is undefined (spec 2.4).
            let area2 = length(e);
            if !(area2 > 0.0) {
                return 0.0;
            }
            let mut n_p = e / area2;
            // Offset along m_3 = -n_P (spec 6.5), as aov_occlusion.
            let mut q0 = p0 - params.offset * n_p;
            let mut q1 = p1 - params.offset * n_p;
            let mut q2 = p2 - params.offset * n_p;
            // One-sided occluder (spec 2.1).
            let mut h = dot(x - q0, n_p);
            if !(h > params.eps_front) {
                return 0.0;
            }
            // Contact as the ray tracer sees it: the offset brings P in front of a
            // receiver up to `offset` behind P's own plane, but rays find a face
            // touching a texel only within a quarter offset behind it (their contact
            // probe). Within that reach P stays lifted (a face resting on x covers
            // it); farther behind, x sees P's back side where P stands, so the term
            // is that of P flipped, not moved: a wall x stands just behind still
            // covers its side of the hemisphere, a face under x's tangent plane
            // nothing.
            let h0 = dot(x - p0, n_p);
            if !(h0 > -0.25 * params.offset) {
                q0 = p0;
                q1 = p2;
                q2 = p1;
                n_p = -n_p;
                h = -h0;
            }
            if params.inv_max_distance == 0.0 {
                // delta = infinity: aov_occlusion's clamp(g * ff) with g = 1.
                let ff = aov_form_factor(x, n, q0, q1, q2, params.eps_clip);
                return clamp(ff, 0.0, 1.0);
            }
            if !(params.inv_max_distance > 0.0) {
                return 0.0;
            }
            let delta = 1.0 / params.inv_max_distance;
            // rho^2 = delta^2 - h^2, factored for accuracy when h ~ delta.
            let rho2 = (delta - h) * (delta + h);
            if !(rho2 > 0.0) {
                return 0.0;
            }
            // The ball misses P's bounding sphere (centre c, radius r): every
            // point of P lies farther than delta and the term is 0, found
            // without the clip and the arcs (most pairs a tile's culling keeps
            // are such). The margin of 1e-3 on the squared distances keeps it
            // to pairs whose term is 0 whatever the rounding.
            let c = (q0 + q1 + q2) * (1.0 / 3.0);
            let r = sqrt(
                dot(q0 - c, q0 - c)
                    .max(dot(q1 - c, q1 - c))
                    .max(dot(q2 - c, q2 - c)),
            );
            let xc = x - c;
            if dot(xc, xc) > 1.001 * (delta + r) * (delta + r) {
                return 0.0;
            }
            aov_hardcut_clipped(x, n, q0, q1, q2, n_p, h, delta, rho2, params.eps_clip)
        }

        /// The term's last part, after its early outs: `aov_form_factor`'s
        /// rejection and clip of the triangle `(q0, q1, q2)` (P lifted or flipped, unit
        /// normal `n_p`, x at height `h` over it), then the ball, clamped to
        /// [0, 1]. `rho2 = delta^2 - h^2 > 0`.
        pub(crate) fn aov_hardcut_clipped(
            x: $V,
            n: $V,
            q0: $V,
            q1: $V,
            q2: $V,
            n_p: $V,
            h: $f,
            delta: $f,
            rho2: $f,
            eps_clip: $f,
        ) -> $f {
            let a0 = q0 - x;
            let a1 = q1 - x;
            let a2 = q2 - x;
            let s0 = dot(a0, n);
            let s1 = dot(a1, n);
            let s2 = dot(a2, n);
            if !(s0 >= eps_clip || s1 >= eps_clip || s2 >= eps_clip) {
                return 0.0;
            }
            let poly = aov_clip_polygon(a0, a1, a2, s0, s1, s2);
            let ff = aov_hardcut_lambert(poly, n, n_p, h, delta * delta, rho2);
            if !(ff > 0.0) {
                return 0.0;
            }
            ff.min(1.0)
        }
    };
}

aov_hardcut!(f32, Vec3, crate::reference);

/// The same hard-cut reference in f64 (`glam::DVec3`), from the same body.
pub mod f64 {
    aov_hardcut!(f64, DVec3, crate::reference::f64);
}

#[cfg(test)]
#[path = "hardcut_tests.rs"]
mod tests;

#[cfg(test)]
#[path = "hardcut_edge_tests.rs"]
mod edge_tests;
