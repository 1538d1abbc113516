//! The scene: what the load stage produces and every later stage reads.
//! Objects (one per glTF mesh, with its instances), their primitives in world
//! space, the scene's bounds and the repairs made while loading.
//!
//! Why its own module: the load stage and the glTF reader below it
//! ([`crate::io::gltf_in`]) both build these values, and the plan and
//! evaluate stages read them, so they sit below all of them.

use std::path::PathBuf;

use glam::{Mat4, Vec3};

/// One triangle primitive of a mesh, as loaded.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// Index of the primitive within its glTF mesh.
    pub index: usize,
    /// Vertex positions in the world frame of the mesh's first instance, one per
    /// vertex of the primitive's own attribute arrays (so indices stay valid in
    /// the input file).
    pub positions: Vec<Vec3>,
    /// Unit vertex normals in the same world frame (the glTF `NORMAL`
    /// attribute), `None` where the primitive has none (glTF then means flat
    /// shading). Read only by the bent-normal frames.
    pub normals: Option<Vec<Vec3>>,
    /// Unit vertex tangents in the same world frame, w the bitangent's sign
    /// (the glTF `TANGENT` attribute, read only with `NORMAL`s), `None`
    /// where the primitive has none. Read only by the bent-normal frames.
    pub tangents: Option<Vec<glam::Vec4>>,
    /// Every TEXCOORD_n set present, by set number (`None` where absent).
    pub texcoords: Vec<Option<Vec<[f32; 2]>>>,
    /// Valid triangles (finite, non-degenerate), indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
}

/// A glTF mesh with its instances: the unit that gets one occlusion map.
#[derive(Clone, Debug)]
pub struct Object {
    /// Display and file name (mesh name, else `mesh<index>`), unique in the scene.
    pub name: String,
    /// Index of the mesh in the glTF `meshes` array.
    pub mesh_index: usize,
    /// World transform of every instance, the first one is the bake frame.
    pub instances: Vec<Mat4>,
    /// The glTF node of each instance, parallel to `instances` (the baked glTF
    /// points each node at its instance's map with `--instances split`).
    pub nodes: Vec<usize>,
    /// Triangle primitives (lines and points are not listed).
    pub primitives: Vec<Primitive>,
}

impl Object {
    /// Number of valid triangles over all primitives.
    pub fn triangle_count(&self) -> usize {
        self.primitives.iter().map(|p| p.triangles.len()).sum()
    }

    /// World-space triangles of the first instance, in primitive order.
    pub fn world_triangles(&self) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        self.primitives.iter().flat_map(|p| {
            p.triangles.iter().map(move |t| {
                [
                    p.positions[t[0] as usize],
                    p.positions[t[1] as usize],
                    p.positions[t[2] as usize],
                ]
            })
        })
    }

    /// Instance `k` as an object of its own, named `name`: its primitives'
    /// positions placed by that instance's transform (the one instance it has).
    pub fn instance(&self, k: usize, name: String) -> Object {
        let rel = self.instance_from_first(k);
        let normal_rel = glam::Mat3::from_mat4(rel).inverse().transpose();
        Object {
            name,
            mesh_index: self.mesh_index,
            instances: vec![self.instances[k]],
            nodes: self.nodes.get(k).copied().into_iter().collect(),
            primitives: self
                .primitives
                .iter()
                .map(|p| Primitive {
                    positions: p
                        .positions
                        .iter()
                        .map(|&q| rel.transform_point3(q))
                        .collect(),
                    normals: p.normals.as_ref().map(|ns| {
                        ns.iter()
                            .map(|&n| (normal_rel * n).normalize_or_zero())
                            .collect()
                    }),
                    tangents: p.tangents.as_ref().map(|ts| {
                        let linear = glam::Mat3::from_mat4(rel);
                        let flip = linear.determinant().signum();
                        ts.iter()
                            .map(|t| {
                                (linear * t.truncate())
                                    .normalize_or_zero()
                                    .extend(t.w * flip)
                            })
                            .collect()
                    }),
                    ..p.clone()
                })
                .collect(),
        }
    }

    /// The transform from the first instance's world frame (that of
    /// `primitives`) to instance `k`'s.
    pub fn instance_from_first(&self, k: usize) -> Mat4 {
        self.instances[k] * self.instances[0].inverse()
    }

    /// World-space triangles of every instance (for `--occluders scene`).
    pub fn all_instance_triangles(&self) -> Vec<[Vec3; 3]> {
        let first_inv = self.instances[0].inverse();
        let mut out = Vec::with_capacity(self.triangle_count() * self.instances.len());
        out.extend(self.world_triangles());
        for m in &self.instances[1..] {
            let rel = *m * first_inv;
            out.extend(
                self.world_triangles()
                    .map(|t| t.map(|p| rel.transform_point3(p))),
            );
        }
        out
    }
}

/// Axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Minimum corner.
    pub min: Vec3,
    /// Maximum corner.
    pub max: Vec3,
}

impl Aabb {
    /// An empty box (min = +inf, max = -inf).
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// Grows the box to contain `p`.
    pub fn extend(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// Length of the diagonal (0 for an empty box).
    pub fn diagonal(&self) -> f32 {
        if self.min.x > self.max.x {
            0.0
        } else {
            (self.max - self.min).length()
        }
    }

    /// The box of a set of triangles.
    pub fn of_triangles<'a>(tris: impl IntoIterator<Item = &'a [Vec3; 3]>) -> Aabb {
        let mut b = Aabb::EMPTY;
        for t in tris {
            for p in t {
                b.extend(*p);
            }
        }
        b
    }
}

/// Problems that were repaired while loading, counted once each.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LoadWarnings {
    /// Triangles dropped because a vertex was NaN or infinite.
    pub non_finite_triangles: usize,
    /// Triangles dropped because they have (near) zero area or repeat a vertex.
    pub degenerate_triangles: usize,
    /// Primitives skipped because they are points or lines.
    pub skipped_line_point_primitives: usize,
    /// Extra instances of meshes used by several nodes (with `--instances
    /// shared` and scene occluders they share the first instance's map; the
    /// pipeline reports them only then).
    pub shared_mesh_instances: usize,
}

impl LoadWarnings {
    /// One line per non-zero counter, for the log.
    pub fn lines(&self) -> Vec<String> {
        let mut v = Vec::new();
        if self.non_finite_triangles + self.degenerate_triangles > 0 {
            v.push(format!(
                "dropped {} triangles with NaN/Inf positions and {} degenerate triangles",
                self.non_finite_triangles, self.degenerate_triangles
            ));
        }
        if self.skipped_line_point_primitives > 0 {
            v.push(format!(
                "skipped {} point/line primitives (only triangles are baked)",
                self.skipped_line_point_primitives
            ));
        }
        if self.shared_mesh_instances > 0 {
            v.push(format!(
                "{} extra mesh instances share the map of their mesh's first instance",
                self.shared_mesh_instances
            ));
        }
        v
    }
}

/// A loaded scene: the objects to bake.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The input file.
    pub path: PathBuf,
    /// Objects with at least one valid triangle, in mesh order.
    pub objects: Vec<Object>,
    /// Bounds of every instance of every object, world space.
    pub bounds: Aabb,
    /// What was repaired.
    pub warnings: LoadWarnings,
}
