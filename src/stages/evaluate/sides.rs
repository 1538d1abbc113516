//! Two-sided occluders for a one-sided evaluation: the back faces that can
//! be seen, added as flipped copies.
//!
//! Why: the analytic term, its plan and the union's rays see a triangle only
//! from its front (AOV's rule: a texel behind a triangle's plane gets no
//! term), while Blender, Substance and `--method raytrace --backfaces count`
//! block a direction at the first hit of either side. On a closed,
//! consistently wound solid the two agree: a ray leaving its surface outward
//! is outside the solid, so it enters through a front face before it can meet
//! a back face. On an open surface (a ground plane, a wall of one layer, an
//! engine's shell, a mesh with a hole) a back face can be the first hit, and
//! a one-sided bake is lighter there than every peer (engine 0.048, Sponza
//! 0.083 RMSE against Cycles at 512², where Cycles itself was 0.027 and
//! 0.018 against the two-sided reference).
//!
//! A back face of triangle (a, b, c) is the front face of (a, c, b), so each
//! triangle of a connected part that is not closed gets that flipped copy,
//! and every method then counts both sides of it with no other change: the
//! copy has its own volume, plane and term, and it never faces a texel that
//! its original faces. One adjustment: AOV moves every occluder back along
//! its own normal by the receiver's offset (spec §6.6: a receiver's own faces
//! drop behind it, a face resting on it touches it). A copy's normal is the
//! original's reversed, so that move would lift the copy of the receiver's
//! own open surface in front of it and cover its whole hemisphere. Each copy
//! is therefore made 2 × offset behind its original (along the original's
//! normal): after AOV's move it lies where the moved original does, behind
//! the receiver and facing away from it. The rays see the copy that far
//! (2e-4 × 2 of the object's size) from the surface it doubles. Closed parts get no copies (the sum, the plan and the
//! union's first look would pay for faces that are never a first hit).
//! A part is closed when, welding vertices of equal positions, every edge is
//! crossed as often from a to b as from b to a. Not seen: a receiver inside
//! another closed part (two solids pushed into each other), whose inner faces
//! are back faces and stay open.

use glam::Vec3;
use std::collections::HashMap;

/// `triangles`, then a flipped copy of each triangle whose connected part
/// (through shared vertex positions) is not closed, in the input order, each
/// copy `2 × offset` behind its original (module docs; `offset`: the AOV
/// offset of the receiver, world units). `open`: [`open_triangles`] of
/// `triangles` where already known.
pub fn with_back_faces(
    mut triangles: Vec<[Vec3; 3]>,
    open: Option<&[bool]>,
    offset: f32,
) -> Vec<[Vec3; 3]> {
    let found;
    let open = match open {
        Some(o) => o,
        None => {
            found = open_triangles(&triangles);
            &found
        }
    };
    let flipped: Vec<[Vec3; 3]> = triangles
        .iter()
        .zip(open)
        .filter(|(_, &o)| o)
        .map(|(t, _)| {
            let back = -2.0 * offset * (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
            [t[0] + back, t[2] + back, t[1] + back]
        })
        .collect();
    triangles.extend(flipped);
    triangles
}

/// Per triangle, whether its connected part is open (some edge not crossed
/// equally often each way).
pub fn open_triangles(triangles: &[[Vec3; 3]]) -> Vec<bool> {
    // -0.0 and 0.0 are one position.
    let key = |p: Vec3| (p + Vec3::ZERO).to_array().map(f32::to_bits);
    let mut ids: HashMap<[u32; 3], u32> = HashMap::with_capacity(triangles.len());
    let verts: Vec<[u32; 3]> = triangles
        .iter()
        .map(|t| {
            t.map(|p| {
                let next = ids.len() as u32;
                *ids.entry(key(p)).or_insert(next)
            })
        })
        .collect();
    let mut parts = UnionFind::new(ids.len());
    // Edge (low id, high id) → crossings low→high minus high→low.
    let mut balance: HashMap<(u32, u32), i32> = HashMap::with_capacity(triangles.len() * 2);
    for v in &verts {
        for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
            if a == b {
                continue;
            }
            parts.join(a, b);
            let (edge, step) = if a < b { ((a, b), 1) } else { ((b, a), -1) };
            *balance.entry(edge).or_insert(0) += step;
        }
    }
    let mut open_part = vec![false; ids.len()];
    for (&(a, _), &b) in &balance {
        if b != 0 {
            let root = parts.root(a);
            open_part[root as usize] = true;
        }
    }
    verts
        .iter()
        .map(|v| open_part[parts.root(v[0]) as usize])
        .collect()
}

/// Disjoint sets of vertex ids (path halving).
struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n as u32).collect(),
        }
    }

    fn root(&mut self, mut a: u32) -> u32 {
        while self.parent[a as usize] != a {
            let up = self.parent[self.parent[a as usize] as usize];
            self.parent[a as usize] = up;
            a = up;
        }
        a
    }

    fn join(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.root(a), self.root(b));
        if ra != rb {
            self.parent[ra.max(rb) as usize] = ra.min(rb);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube's 12 triangles, wound outward; `skip` faces (pairs of
    /// triangles) left out.
    fn cube(offset: Vec3, skip: usize) -> Vec<[Vec3; 3]> {
        let c = |x: f32, y: f32, z: f32| offset + Vec3::new(x, y, z);
        let faces = [
            [c(0., 0., 0.), c(0., 1., 0.), c(1., 1., 0.), c(1., 0., 0.)], // -z
            [c(0., 0., 1.), c(1., 0., 1.), c(1., 1., 1.), c(0., 1., 1.)], // +z
            [c(0., 0., 0.), c(1., 0., 0.), c(1., 0., 1.), c(0., 0., 1.)], // -y
            [c(0., 1., 0.), c(0., 1., 1.), c(1., 1., 1.), c(1., 1., 0.)], // +y
            [c(0., 0., 0.), c(0., 0., 1.), c(0., 1., 1.), c(0., 1., 0.)], // -x
            [c(1., 0., 0.), c(1., 1., 0.), c(1., 1., 1.), c(1., 0., 1.)], // +x
        ];
        faces[skip..]
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect()
    }

    fn normal(t: &[Vec3; 3]) -> Vec3 {
        (t[1] - t[0]).cross(t[2] - t[0]).normalize()
    }

    #[test]
    fn the_test_cube_is_wound_outward() {
        for t in cube(Vec3::ZERO, 0) {
            let centre = (t[0] + t[1] + t[2]) / 3.0 - Vec3::splat(0.5);
            assert!(normal(&t).dot(centre) > 0.0, "{t:?}");
        }
    }

    #[test]
    fn a_closed_solid_gets_no_copies() {
        assert_eq!(with_back_faces(cube(Vec3::ZERO, 0), None, 0.1).len(), 12);
    }

    #[test]
    fn an_open_box_gets_a_flipped_copy_of_every_face() {
        let open = cube(Vec3::ZERO, 1);
        let both = with_back_faces(open.clone(), None, 0.01);
        assert_eq!(both.len(), 20);
        assert_eq!(&both[..10], &open[..]);
        for (t, f) in open.iter().zip(&both[10..]) {
            let n = normal(t);
            assert!((n + normal(f)).length() < 1e-6, "{t:?} {f:?}");
            // 0.02 behind the original's plane, the same corners moved.
            assert!(((f[0] - t[0]) + 0.02 * n).length() < 1e-6, "{t:?} {f:?}");
            assert!(((f[1] - t[2]) + 0.02 * n).length() < 1e-6, "{t:?} {f:?}");
        }
    }

    /// Parts are judged apart: a closed cube beside a ground quad copies
    /// the quad alone; an inconsistently wound face opens its part.
    #[test]
    fn only_open_parts_are_copied() {
        let ground = [
            [
                Vec3::new(-5., -5., -1.),
                Vec3::new(5., -5., -1.),
                Vec3::new(5., 5., -1.),
            ],
            [
                Vec3::new(-5., -5., -1.),
                Vec3::new(5., 5., -1.),
                Vec3::new(-5., 5., -1.),
            ],
        ];
        let mut scene = cube(Vec3::ZERO, 0);
        scene.extend(ground);
        assert_eq!(
            open_triangles(&scene),
            [vec![false; 12], vec![true; 2]].concat()
        );
        let mut flipped = cube(Vec3::splat(3.0), 0);
        flipped[0].swap(1, 2);
        assert!(open_triangles(&flipped).iter().all(|&o| o));
    }

    /// Vertices split at a seam (equal positions, -0.0 against 0.0) weld.
    #[test]
    fn equal_positions_weld() {
        let mut seam = cube(Vec3::ZERO, 0);
        for t in &mut seam {
            for p in t.iter_mut() {
                if p.x == 0.0 {
                    p.x = -0.0;
                    break;
                }
            }
        }
        assert!(open_triangles(&seam).iter().all(|&o| !o));
    }
}
