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
//! A back face of triangle (a, b, c) is the front face of (a, c, b), so a
//! triangle that needs its back counted gets that flipped copy, and every
//! method then counts both sides of it with no other change: the copy has its
//! own volume, plane and term, and it never faces a texel that its original
//! faces.
//!
//! Which triangles: a part (connected through vertices of equal positions)
//! is closed when every edge is crossed as often from a to b as from b to a.
//! Every triangle of an open part gets a copy. A closed part's back faces
//! can be a first hit only from inside the solid, so its triangles get
//! copies only where the bounds of some other receiver part meet its own (a
//! lantern's chain links pushed into each other, a part sunk into another):
//! the rest (the bunny, the dragons, Duck) bake as before, with no extra
//! pairs for the sum, the plan and the union's first look.
//!
//! One adjustment: AOV moves every occluder back along its own normal by the
//! receiver's offset (spec §6.6: a receiver's own faces drop behind it, a
//! face resting on it touches it). A copy's normal is the original's
//! reversed, so that move would lift the copy of the receiver's own open
//! surface in front of it and cover its whole hemisphere. Each copy is
//! therefore made 2 × offset behind its original (along the original's
//! normal): after AOV's move it lies where the moved original does, behind
//! the receiver and facing away from it. The rays see the copy that far
//! (2 × 2e-4 of the object's size) from the surface it doubles.

use glam::Vec3;
use std::collections::HashMap;

use crate::scene::Aabb;

/// The connected parts of a triangle set (through shared vertex positions).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Parts {
    /// Per triangle, its part.
    pub part: Vec<u32>,
    /// Per part, whether it is closed (every edge crossed as often each way).
    pub closed: Vec<bool>,
    /// Per part, the bounds of its triangles.
    pub bounds: Vec<Aabb>,
}

impl Parts {
    /// The parts of `triangles`.
    pub fn of(triangles: &[[Vec3; 3]]) -> Parts {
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
        let mut sets = UnionFind::new(ids.len());
        // Edge (low id, high id) → crossings low→high minus high→low.
        let mut balance: HashMap<(u32, u32), i32> = HashMap::with_capacity(triangles.len() * 2);
        for v in &verts {
            for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
                if a == b {
                    continue;
                }
                sets.join(a, b);
                let (edge, step) = if a < b { ((a, b), 1) } else { ((b, a), -1) };
                *balance.entry(edge).or_insert(0) += step;
            }
        }
        // Parts numbered in the order of their first triangle.
        let mut number: HashMap<u32, u32> = HashMap::new();
        let mut parts = Parts::default();
        for (t, v) in triangles.iter().zip(&verts) {
            let root = sets.root(v[0]);
            let next = number.len() as u32;
            let id = *number.entry(root).or_insert(next);
            if id as usize == parts.closed.len() {
                parts.closed.push(true);
                parts.bounds.push(Aabb::EMPTY);
            }
            t.iter().for_each(|&p| parts.bounds[id as usize].extend(p));
            parts.part.push(id);
        }
        for (&(a, _), &b) in &balance {
            if b != 0 {
                let root = sets.root(a);
                parts.closed[number[&root] as usize] = false;
            }
        }
        parts
    }

    /// Per triangle, whether its part is open.
    pub fn open_triangles(&self) -> Vec<bool> {
        self.part
            .iter()
            .map(|&p| !self.closed[p as usize])
            .collect()
    }

    /// Per triangle, whether it needs a flipped copy for receivers made of
    /// the parts `receivers`: those of open parts, and those of closed parts
    /// whose bounds meet the bounds of a receiver part other than themselves
    /// (equal bounds are taken as the same part), since a receiver may then
    /// lie inside the solid and see its inner, back faces.
    pub fn needs_copy(&self, receivers: &Parts) -> Vec<bool> {
        let meets = |a: &Aabb, b: &Aabb| a.min.cmple(b.max).all() && b.min.cmple(a.max).all();
        let copied: Vec<bool> = (0..self.closed.len())
            .map(|c| {
                let b = &self.bounds[c];
                !self.closed[c] || receivers.bounds.iter().any(|r| r != b && meets(r, b))
            })
            .collect();
        self.part.iter().map(|&p| copied[p as usize]).collect()
    }
}

/// `triangles`, then a flipped copy of each triangle that `copy` marks, in
/// the input order, each `2 × offset` behind its original (module docs;
/// `offset`: the AOV offset of the receiver, world units).
pub fn with_back_faces(
    mut triangles: Vec<[Vec3; 3]>,
    copy: &[bool],
    offset: f32,
) -> Vec<[Vec3; 3]> {
    let flipped: Vec<[Vec3; 3]> = triangles
        .iter()
        .zip(copy)
        .filter(|(_, &c)| c)
        .map(|(t, _)| {
            let back = -2.0 * offset * (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
            [t[0] + back, t[2] + back, t[1] + back]
        })
        .collect();
    triangles.extend(flipped);
    triangles
}

/// Per triangle, whether its connected part is open.
pub fn open_triangles(triangles: &[[Vec3; 3]]) -> Vec<bool> {
    Parts::of(triangles).open_triangles()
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
        let closed = cube(Vec3::ZERO, 0);
        let parts = Parts::of(&closed);
        assert_eq!(parts.closed, [true]);
        // Its own receiver part (equal bounds) does not ask for copies.
        let copy = parts.needs_copy(&parts);
        assert_eq!(with_back_faces(closed, &copy, 0.1).len(), 12);
    }

    #[test]
    fn an_open_box_gets_a_flipped_copy_of_every_face() {
        let open = cube(Vec3::ZERO, 1);
        let copy = Parts::of(&open).open_triangles();
        let both = with_back_faces(open.clone(), &copy, 0.01);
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

    /// A closed cube pushed into another gets copies (a receiver on one may
    /// lie inside the other); a cube apart from every other part does not.
    #[test]
    fn closed_parts_that_meet_another_part_are_copied() {
        let mut pair = cube(Vec3::ZERO, 0);
        pair.extend(cube(Vec3::splat(0.5), 0));
        pair.extend(cube(Vec3::splat(5.0), 0));
        let parts = Parts::of(&pair);
        assert_eq!(parts.closed, [true, true, true]);
        let copy = parts.needs_copy(&parts);
        assert_eq!(copy, [vec![true; 24], vec![false; 12]].concat());
        // Receivers of another object: only what meets them.
        let far = Parts::of(&cube(Vec3::splat(5.5), 0));
        assert_eq!(
            parts.needs_copy(&far),
            [vec![false; 24], vec![true; 12]].concat()
        );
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
