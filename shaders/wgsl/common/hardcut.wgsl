// hardcut.wgsl - the exact per-occluder HARD-CUT occlusion term: the
// cosine-weighted solid angle of the part of one triangle P that lies within
// distance delta of the receiver (binary visibility, no falloff weight).
//
// Purpose: what Blender, Substance and Marmoset mean by "max distance delta":
// a direction is blocked when its ray hits P at a distance < delta. For one
// occluder triangle P,
//   A_P(x, n) = (1/pi) int_{n.w > 0, ray(x, w) hits P at t < delta} (n.w) dw,
// the form factor of R = P  /\  B(x, delta)  /\  {above x's tangent plane}.
// aov_occlusion (occlusion.wgsl) instead weights the whole clipped form factor
// with McGuire's linear falloff g_P; this function sits BESIDE it and changes
// nothing there. With delta = infinity (inv_max_distance == 0) the two agree
// bit for bit, both returning clamp(aov_form_factor(..), 0, 1), except where
// x lies more than offset/4 behind P's own plane: the offset brings P in
// front of x, and aov_occlusion counts P moved, but the hard cut follows the
// ray tracer's contact rule and counts P's back side where P stands (see
// aov_hardcut_occlusion).
//
// Sources: docs/aov-spec.md sections 2.1-2.4 (front test, clip, Lambert sum,
// degenerate cases) and 6.5 (offset); the arc term below is derived here.
//
// Appended after common/occlusion.wgsl (see shaders/src/lib.rs): it uses
// AoParams, AOV_INV_TWO_PI, AOV_EDGE_EPS, aov_clip_polygon, aov_lambert and
// aov_form_factor from there. Pure functions, no bindings, `aov_` prefix.
// shaders/src/hardcut.rs mirrors this file line by line. Change both together.
//
// Derivation. Put the receiver at the origin (a = p - x). Stokes/Lambert: the
// form factor of a planar region with boundary C, oriented counter-clockwise
// about n_P (the triangle's own winding; x is on the n_P side), is
//   F = -(1/2pi) oint_C n . (a x da) / |a|^2.
// * Straight piece a -> b: the integral is theta n.(a x b)/|a x b|, so the
//   piece gives (1/2pi) theta n.(b x a)/|b x a|: aov_lambert's edge term.
// * Arc: in P's plane the ball B(0, delta) cuts the disk with centre
//   c = -h n_P (the foot of x; h = height of x above the plane) and radius
//   rho = sqrt(delta^2 - h^2). With e1, e2 in the plane, e1 x e2 = n_P, and
//   u(t) = cos t e1 + sin t e2 (t increasing = counter-clockwise about n_P),
//   a(t) = c + rho u(t), |a|^2 = delta^2 on the arc, and
//     a x a' = rho (-sin t (c x e1) + cos t (c x e2)) + rho^2 (e1 x e2)
//            = rho h u(t) + rho^2 n_P         (c x e1 = -h e2, c x e2 = h e1).
//   Since int_{t0}^{t1} u dt = n_P x (u(t0) - u(t1)), an arc from r0 = rho u0
//   to r1 = rho u1 sweeping the signed angle D = t1 - t0 gives
//     -(1/(2pi delta^2)) [ h rho n.(n_P x (u0 - u1)) + rho^2 D (n.n_P) ].
//   Check: the full circle (D = 2pi) seen with n = -n_P gives rho^2/delta^2
//   = 1 - h^2/delta^2 = rho^2/(rho^2 + h^2), the disk's form factor.
// * Which arcs: write the clipped polygon Q (vertices v_j) as the signed sum
//   of its fan triangles (c, v_j, v_{j+1}); then Q /\ disk is the signed sum
//   of (fan triangle /\ disk). Their radial sides cancel between neighbours,
//   so each edge contributes on its own: the part of the edge inside the ball
//   by the straight term, each part outside the ball by the arc between the
//   directions (from c) of that part's ends, with the SIGNED angle
//   D = atan2(n_P.(u0 x u1), u0.u1) in (-pi, pi) (an outside part never
//   passes through c, so D is unambiguous; fans seen clockwise from c count
//   negatively, which is what makes c outside Q work). No arc pairing, no
//   2pi ambiguity: a disk wholly inside Q comes out as arcs summing to 2pi.
//   An edge meets the sphere |a| = delta at most twice, so each edge has at
//   most one inside part and two outside parts.

// a + t (b - a), returning a and b themselves (not a rounded lerp) at the ends,
// so that an edge wholly inside the ball gives aov_lambert's exact term.
fn aov_hardcut_lerp(a: vec3<f32>, b: vec3<f32>, t: f32) -> vec3<f32> {
    if t <= 0.0 {
        return a;
    }
    if t >= 1.0 {
        return b;
    }
    return a + t * (b - a);
}

// One straight Lambert term, unnormalised (no 1/2pi): theta n.(b x a)/|b x a|,
// with aov_lambert's zero-length-edge guard (the same expression as one
// iteration of its loop).
fn aov_hardcut_edge(a: vec3<f32>, b: vec3<f32>, n: vec3<f32>) -> f32 {
    let c = cross(b, a);
    let c2 = dot(c, c);
    let ab = dot(a, b);
    if c2 > 0.0 && (ab < 0.0 || c2 > AOV_EDGE_EPS * AOV_EDGE_EPS * dot(a, a) * dot(b, b)) {
        let cl = sqrt(c2);
        let theta = atan2(cl, ab);
        return theta * dot(n, c) / cl;
    }
    return 0.0;
}

// Unit direction from the disk centre c to point a (both relative to x);
// zero when a == c (then the arc has no length: rho ~ 0).
fn aov_hardcut_dir(a: vec3<f32>, c: vec3<f32>) -> vec3<f32> {
    let r = a - c;
    let l = length(r);
    if !(l > 0.0) {
        return vec3<f32>(0.0);
    }
    return r / l;
}

// The line through edge (a, b) against the sphere |p| = delta (delta2 =
// delta^2): qa = |b - a|^2, tc the parameter of the line's point m closest to
// x (0 for a point edge), chord2 = delta^2 - |m|^2, so that the line meets the
// sphere at t = tc -+ sqrt(chord2 / qa) where chord2 > 0. Not the textbook
// discriminant qb^2 - qa qc: on long edges (a wall 4000 long, delta 1) it
// cancels to noise in f32.
struct AovChord {
    qa: f32,
    tc: f32,
    chord2: f32,
}

fn aov_hardcut_chord(a: vec3<f32>, b: vec3<f32>, delta2: f32) -> AovChord {
    let d = b - a;
    let qa = dot(d, d);
    var tc = 0.0;
    if qa > 0.0 {
        tc = -dot(a, d) / qa;
    }
    let m = a + tc * d;
    return AovChord(qa, tc, delta2 - dot(m, m));
}

// One arc term, unnormalised (times 2pi, like aov_hardcut_edge): the circle of
// radius rho about c = -h n_P from the direction of a0 to that of a1 (the
// signed angle d in (-pi, pi), counter-clockwise about n_P positive):
// -[h rho n.(n_P x (u0 - u1)) + rho^2 d (n.n_P)] / delta^2.
// inv_d2 = 1 / delta^2.
fn aov_hardcut_arc(a0: vec3<f32>, a1: vec3<f32>, n: vec3<f32>, n_p: vec3<f32>, h: f32, rho: f32, inv_d2: f32) -> f32 {
    let c = -h * n_p;
    let u0 = aov_hardcut_dir(a0, c);
    let u1 = aov_hardcut_dir(a1, c);
    let d = atan2(dot(n_p, cross(u0, u1)), dot(u0, u1));
    let radial = h * rho * dot(n, cross(n_p, u0 - u1));
    let sector = rho * rho * d * dot(n, n_p);
    return -(radial + sector) * inv_d2;
}

// The (already tangent-clipped) polygon `poly` (vertices relative to x, in
// P's plane, counter-clockwise about n_P) intersected with the ball
// |a| < delta: form factor of the intersection, signed, not clamped.
// h = height of x above P's plane (> 0), delta2 = delta^2, rho2 = delta^2 - h^2 > 0.
fn aov_hardcut_lambert(poly: AovPolygon, n: vec3<f32>, n_p: vec3<f32>, h: f32, delta2: f32, rho2: f32) -> f32 {
    var v = poly.v;
    // Every vertex inside the ball: the ball is convex, so the whole polygon
    // is; the plain Lambert sum (bit for bit aov_form_factor's).
    var all_in = true;
    for (var j = 0u; j < poly.count; j++) {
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
    var sum = 0.0;
    // Whether some edge meets the ball (see the end).
    var met = false;
    for (var j = 0u; j < poly.count; j++) {
        let a = v[j];
        let b = v[select(j + 1u, 0u, j + 1u == poly.count)];
        let a_in = dot(a, a) < delta2;
        let b_in = dot(b, b) < delta2;
        // |a + t (b - a)|^2 = delta^2: t = tc -+ sqrt(chord2 / qa).
        let line = aov_hardcut_chord(a, b, delta2);
        let qa = line.qa;
        let tc = line.tc;
        let chord2 = line.chord2;
        var half = 0.0;
        if qa > 0.0 {
            half = sqrt(max(chord2, 0.0) / qa);
        }
        // The part of the edge inside the ball, t in [t_lo, t_hi]; an edge
        // wholly outside gets t_lo = t_hi = 1 (one outside part, [0, 1]).
        var t_lo = 1.0;
        var t_hi = 1.0;
        var inside = false;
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
            // Both ends outside, the closest point of the line (t = tc)
            // on the edge and inside the ball: the edge passes through it.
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
    // No edge meets the ball: the disk lies wholly inside the polygon (the
    // arcs wind once about its centre and sum to the whole cap) or wholly
    // outside, where they cancel to 0 only up to rounding, which tile culling
    // would then drop: make that case exactly 0.
    if !met && !aov_hardcut_winds(poly, -h * n_p, n_p) {
        return 0.0;
    }
    return sum * AOV_INV_TWO_PI;
}

// Whether the ball misses the polygon `poly` (in P's plane, relative to x,
// wound about n_p): no edge meets it (the main loop's test) and the disk's
// centre c = -h n_p lies outside, on the outer side of some edge. Then the
// term is 0, found with no arc: most pairs a tile's culling keeps are such
// (the triangle lies farther than delta), and their arcs and winding cost
// most of the sum.
fn aov_hardcut_misses(poly: AovPolygon, n_p: vec3<f32>, h: f32, delta2: f32) -> bool {
    var v = poly.v;
    let c = -h * n_p;
    var outside = false;
    for (var j = 0u; j < poly.count; j++) {
        let a = v[j];
        let b = v[select(j + 1u, 0u, j + 1u == poly.count)];
        let line = aov_hardcut_chord(a, b, delta2);
        let crosses = line.qa > 0.0 && line.chord2 > 0.0 && line.tc > 0.0 && line.tc < 1.0;
        if dot(a, a) < delta2 || dot(b, b) < delta2 || crosses {
            return false;
        }
        outside = outside || dot(n_p, cross(b - a, c - a)) < 0.0;
    }
    return outside;
}

// Whether the polygon `poly` (in P's plane) winds about its point `c`: the
// signed angles between the directions from `c` to consecutive vertices sum
// to about +-2pi, not about 0.
fn aov_hardcut_winds(poly: AovPolygon, c: vec3<f32>, n_p: vec3<f32>) -> bool {
    var v = poly.v;
    var turn = 0.0;
    for (var j = 0u; j < poly.count; j++) {
        let u0 = aov_hardcut_dir(v[j], c);
        let u1 = aov_hardcut_dir(v[select(j + 1u, 0u, j + 1u == poly.count)], c);
        turn += atan2(dot(n_p, cross(u0, u1)), dot(u0, u1));
    }
    return abs(turn) > 3.14159265;
}

// Hard-cut occlusion of receiver point x (unit normal n) by triangle
// (p0, p1, p2), front side = direction of (p1 - p0) x (p2 - p0): the form
// factor of the part of P within params' delta of x, above x's tangent plane,
// clamped to [0, 1]. Same conventions as aov_occlusion: offset along -n_P,
// degenerate triangle -> 0, front test h > eps_front, eps_clip rejection and
// tangent-plane clip (aov_form_factor's), NaN-safe. delta = infinity
// (inv_max_distance == 0) returns exactly aov_occlusion's value; a negative or
// NaN inv_max_distance, or h >= delta, gives 0.
fn aov_hardcut_occlusion(x: vec3<f32>, n: vec3<f32>, p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>, params: AoParams) -> f32 {
    let e = cross(p1 - p0, p2 - p0);
    // 2 A_P; zero or NaN area means n_P is undefined (spec 2.4).
    let area2 = length(e);
    if !(area2 > 0.0) {
        return 0.0;
    }
    var n_p = e / area2;
    // Offset along m_3 = -n_P (spec 6.5), as aov_occlusion.
    var q0 = p0 - params.offset * n_p;
    var q1 = p1 - params.offset * n_p;
    var q2 = p2 - params.offset * n_p;
    // One-sided occluder (spec 2.1).
    var h = dot(x - q0, n_p);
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
    // The ball misses P's bounding sphere (centre c, radius r): every point
    // of P lies farther than delta and the term is 0, found without the clip
    // and the arcs (most pairs a tile's culling keeps are such). The margin
    // of 1e-3 on the squared distances keeps it to pairs whose term is 0
    // whatever the rounding.
    let c = (q0 + q1 + q2) * (1.0 / 3.0);
    let r = sqrt(max(max(dot(q0 - c, q0 - c), dot(q1 - c, q1 - c)), dot(q2 - c, q2 - c)));
    let xc = x - c;
    if dot(xc, xc) > 1.001 * (delta + r) * (delta + r) {
        return 0.0;
    }
    return aov_hardcut_clipped(x, n, q0, q1, q2, n_p, h, delta, rho2, params.eps_clip);
}

// The term's last part, after its early outs: aov_form_factor's rejection and
// clip of the triangle (q0, q1, q2) (P lifted or flipped, unit normal n_p, x at
// height h over it), then the ball, clamped to [0, 1]. rho2 = delta^2 - h^2 > 0.
fn aov_hardcut_clipped(x: vec3<f32>, n: vec3<f32>, q0: vec3<f32>, q1: vec3<f32>, q2: vec3<f32>, n_p: vec3<f32>, h: f32, delta: f32, rho2: f32, eps_clip: f32) -> f32 {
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
    return min(ff, 1.0);
}
