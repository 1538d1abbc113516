//! The frames bent normals are written in: per texel, the tangent frame an
//! engine rebuilds from the mesh (MikkTSpace), or the mesh's own frame.
//!
//! Why MikkTSpace: glTF says that a client computes missing tangents with it
//! from the positions, the normals and the texture coordinates of the map,
//! and Substance, Blender and Unreal bake in it, so a map made in any other
//! frame would bend the wrong way in the engine. Tangents are computed on the
//! bake mesh (the vertices of the bake UVs) with the `mikktspace` crate, from
//! each vertex's `NORMAL` (or the face normal, glTF's meaning of a mesh
//! without normals), with v flipped (MikkTSpace's v runs up, glTF's down), so
//! that +Y of the map points up the texture as glTF's normal maps do. A
//! primitive that carries `TANGENT`s (with `NORMAL`s) gets those instead, as
//! glTF says and engines do: they use a mesh's own tangents for every
//! tangent-space map.
//!
//! Per texel the frame is interpolated at the texel centre with the G-buffer's
//! barycentrics (T, N, the bitangent sign of the first corner), and the
//! vector is written as the (x, y, z) that the engine's decode
//! normalize(x·T + y·B + z·N), B = sign·(N × T), turns back into it.

use glam::{Mat3, Mat4, Vec3};

use crate::map::MapSize;
use crate::scene::Object;
use crate::stages::gbuffer::{self, UvTriangle};
use crate::stages::unwrap::ObjectUvs;

/// A texel's frame: the world vectors of its tangent, bitangent and normal axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Tangent (+x of the map, along +u).
    pub t: Vec3,
    /// Bitangent (+y, up the texture).
    pub b: Vec3,
    /// Interpolated vertex normal (+z).
    pub n: Vec3,
}

impl Frame {
    /// `world` in this frame: the (x, y, z) with normalize(x·t + y·b + z·n)
    /// = `world`, normalised; an orthonormal frame from `n` stands in where
    /// the three are not independent.
    pub fn encode(&self, world: Vec3) -> Vec3 {
        let m = Mat3::from_cols(self.t, self.b, self.n);
        let det = m.determinant();
        let scale = self.t.length() * self.b.length() * self.n.length();
        if det.is_finite() && det.abs() > 1e-6 * scale.max(f32::MIN_POSITIVE) {
            let v = m.inverse() * world;
            if v.is_finite() && v != Vec3::ZERO {
                return v.normalize();
            }
        }
        let n = self.n.normalize_or(Vec3::Z);
        let (t, b) = n.any_orthonormal_pair();
        Vec3::new(world.dot(t), world.dot(b), world.dot(n)).normalize_or(Vec3::Z)
    }
}

/// Per texel of a `size` map, the tangent frame of the receiver
/// [`gbuffer::rasterize`] gives it (`None` where uncovered): from the file's
/// `TANGENT`s where a primitive has them, else MikkTSpace's.
pub fn tangent_frames(object: &Object, uvs: &ObjectUvs, size: MapSize) -> Vec<Option<Frame>> {
    let receivers: Vec<UvTriangle> = uvs.uv_triangles().collect();
    // Per bake triangle corner: tangent (xyz, sign) and normal.
    let mut corners: Vec<[([f32; 4], Vec3); 3]> = Vec::with_capacity(receivers.len());
    for p in &uvs.primitives {
        let original = object.primitives.iter().find(|q| q.index == p.primitive);
        let normals = original.and_then(|q| q.normals.as_ref());
        // The file's own tangents, where it has them (with normals, as glTF
        // requires): what an engine uses for every tangent-space map.
        let own = original.and_then(|q| Some((q.tangents.as_ref()?, q.normals.as_ref()?)));
        if let Some((tangents, normals)) = own {
            corners.extend(p.triangles.iter().map(|t| {
                t.map(|v| {
                    let o = p.xref.as_ref().map_or(v, |x| x[v as usize]) as usize;
                    let tangent = tangents.get(o).copied().unwrap_or(glam::Vec4::X);
                    let normal = normals.get(o).copied().unwrap_or(Vec3::ZERO);
                    let normal = if normal == Vec3::ZERO {
                        face_normal(t.map(|i| p.positions[i as usize]))
                    } else {
                        normal
                    };
                    (tangent.to_array(), normal)
                })
            }));
            continue;
        }
        let mut mesh = BakeMesh {
            uvs: &p.uvs,
            positions: &p.positions,
            triangles: &p.triangles,
            normal: |v: u32, face: usize| -> Vec3 {
                let o = p.xref.as_ref().map_or(v, |x| x[v as usize]) as usize;
                let n = normals
                    .and_then(|n| n.get(o))
                    .copied()
                    .unwrap_or(Vec3::ZERO);
                if n != Vec3::ZERO {
                    n
                } else {
                    face_normal(p.triangles[face].map(|i| p.positions[i as usize]))
                }
            },
            out: vec![[([1.0, 0.0, 0.0, 1.0], Vec3::Z); 3]; p.triangles.len()],
        };
        // false: a degenerate mesh; the defaults (and the fallback frame) stay.
        let _ = mikktspace::generate_tangents(&mut mesh);
        corners.extend(mesh.out);
    }
    gbuffer::texel_owners(size, &receivers)
        .into_iter()
        .map(|owner| {
            let (k, bary) = owner?;
            let c = &corners[k as usize];
            let lerp = |f: &dyn Fn(usize) -> Vec3| f(0) * bary[0] + f(1) * bary[1] + f(2) * bary[2];
            let t = lerp(&|i| Vec3::from_slice(&c[i].0[..3]));
            let n = lerp(&|i| c[i].1);
            let sign = if c[0].0[3] < 0.0 { -1.0 } else { 1.0 };
            Some(Frame {
                t,
                b: sign * n.cross(t),
                n,
            })
        })
        .collect()
}

/// The mesh's own frame for `instance` (its world matrix): normals go to
/// the world by the inverse transpose, so they come back by the transpose.
pub fn object_frame(instance: Mat4) -> Frame {
    let m = Mat3::from_mat4(instance).transpose();
    // encode(w) solves [t b n]·v = w: these columns make v = m·w.
    let inv = m.inverse();
    Frame {
        t: inv.x_axis,
        b: inv.y_axis,
        n: inv.z_axis,
    }
}

fn face_normal(p: [Vec3; 3]) -> Vec3 {
    (p[1] - p[0]).cross(p[2] - p[0]).normalize_or(Vec3::Z)
}

/// One primitive of the bake mesh, as MikkTSpace reads it.
struct BakeMesh<'a, N: Fn(u32, usize) -> Vec3> {
    uvs: &'a [[f32; 2]],
    positions: &'a [Vec3],
    triangles: &'a [[u32; 3]],
    normal: N,
    out: Vec<[([f32; 4], Vec3); 3]>,
}

impl<N: Fn(u32, usize) -> Vec3> mikktspace::Geometry for BakeMesh<'_, N> {
    fn num_faces(&self) -> usize {
        self.triangles.len()
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.positions[self.triangles[face][vert] as usize].to_array()
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        (self.normal)(self.triangles[face][vert], face).to_array()
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        let [u, v] = self.uvs[self.triangles[face][vert] as usize];
        [u, 1.0 - v]
    }
    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        let n = self.normal(face, vert);
        self.out[face][vert] = (tangent, Vec3::from(n));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_orthonormal_frame_encodes_by_dot_products() {
        let f = Frame {
            t: Vec3::X,
            b: Vec3::Y,
            n: Vec3::Z,
        };
        let w = Vec3::new(0.3, -0.2, 0.9).normalize();
        assert!((f.encode(w) - w).length() < 1e-6);
        // A skewed frame: decoding the encoded vector gives the vector back.
        let f = Frame {
            t: Vec3::new(1.0, 0.3, 0.0),
            b: Vec3::new(0.2, 1.0, 0.1),
            n: Vec3::new(0.0, 0.1, 0.9),
        };
        let v = f.encode(w);
        let back = (v.x * f.t + v.y * f.b + v.z * f.n).normalize();
        assert!((back - w).length() < 1e-5, "{back} vs {w}");
        assert!((v.length() - 1.0).abs() < 1e-6);
    }

    /// A quad in z = 0 with u along +x: MikkTSpace's tangent is +x, but the
    /// file's own (+y, handedness −1) wins where it has them.
    #[test]
    fn the_files_own_tangents_are_used_where_present() {
        use crate::scene::Primitive;
        use crate::stages::unwrap::{bake_uvs, UvSource};
        let quad = |tangents: Option<Vec<glam::Vec4>>| Object {
            name: "quad".into(),
            mesh_index: 0,
            instances: vec![Mat4::IDENTITY],
            nodes: vec![0],
            primitives: vec![Primitive {
                index: 0,
                positions: vec![
                    Vec3::new(0.0, 0.0, 0.0),
                    Vec3::new(1.0, 0.0, 0.0),
                    Vec3::new(1.0, 1.0, 0.0),
                    Vec3::new(0.0, 1.0, 0.0),
                ],
                normals: Some(vec![Vec3::Z; 4]),
                tangents,
                texcoords: vec![Some(vec![[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]])],
                triangles: vec![[0, 1, 2], [0, 2, 3]],
            }],
        };
        let size = MapSize::new(16).unwrap();
        let frame = |o: &Object| {
            let uvs = bake_uvs(o, &UvSource::Existing(0), size).unwrap();
            tangent_frames(o, &uvs, size)[8 * 16 + 8].unwrap()
        };
        let mikk = frame(&quad(None));
        assert!((mikk.t.normalize() - Vec3::X).length() < 1e-5, "{mikk:?}");
        assert!((mikk.b.normalize() - Vec3::Y).length() < 1e-5, "{mikk:?}");
        let own = frame(&quad(Some(vec![glam::Vec4::new(0.0, 1.0, 0.0, -1.0); 4])));
        assert!((own.t - Vec3::Y).length() < 1e-5, "{own:?}");
        // B = w · (N × T) = −(z × y) = +x.
        assert!((own.b - Vec3::X).length() < 1e-5, "{own:?}");
    }

    #[test]
    fn the_object_frame_undoes_the_instance() {
        let m = Mat4::from_scale_rotation_translation(
            Vec3::new(2.0, 1.0, 0.5),
            glam::Quat::from_rotation_y(0.7),
            Vec3::new(5.0, 0.0, 1.0),
        );
        let local_n = Vec3::new(0.2, 0.9, -0.3).normalize();
        let world_n = (Mat3::from_mat4(m).inverse().transpose() * local_n).normalize();
        let back = object_frame(m).encode(world_n);
        assert!((back - local_n).length() < 1e-5, "{back} vs {local_n}");
    }
}
