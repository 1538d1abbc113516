//! Loading: glTF/GLB in, world-space triangle objects out.
//!
//! Why this module is strict: every later stage (unwrap, rasterisation, the
//! occlusion sum) assumes finite positions and in-range indices, and the `gltf`
//! crate's readers panic on accessors that run past their buffers. So the loader
//! checks every accessor it reads against its buffer first, rejects what cannot
//! be repaired with an error naming the file, and repairs what can be (drops
//! degenerate and NaN/Inf triangles, converts strips and fans, skips lines and
//! points) with one counted warning each. No wgpu types here.
//!
//! An *object* is a glTF mesh: instances of one mesh share one self-occlusion
//! map, baked in the world frame of the mesh's first instance.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use gltf::mesh::Mode;

/// Errors of the load stage.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read at all.
    #[error("cannot read file ({reason}): {}", .path.display())]
    Read {
        /// The input file.
        path: PathBuf,
        /// The I/O error.
        reason: std::io::Error,
    },
    /// The glTF JSON or GLB container is malformed or fails validation.
    #[error("malformed gltf ({reason}): {path}")]
    Malformed {
        /// The input file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A buffer (a .bin file or data URI) could not be loaded.
    #[error("cannot load buffers ({reason}): {path}")]
    Buffers {
        /// The input file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The content is structurally invalid (bad indices, node loops, ...).
    #[error("invalid gltf content ({reason}): {path}")]
    Invalid {
        /// The input file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Nothing to bake: no scene, no mesh instances, or no valid triangles.
    #[error("nothing to bake ({reason}): {path}")]
    Empty {
        /// The input file.
        path: PathBuf,
        /// What is missing.
        reason: String,
    },
}

/// One triangle primitive of a mesh, as loaded.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// Index of the primitive within its glTF mesh.
    pub index: usize,
    /// Vertex positions in the world frame of the mesh's first instance, one per
    /// vertex of the primitive's own attribute arrays (so indices stay valid in
    /// the input file).
    pub positions: Vec<Vec3>,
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
    /// Meshes used by several nodes (they share the first instance's map).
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

/// Loads `path` (.gltf or .glb) and returns its default scene's triangle objects.
pub fn load(path: &Path) -> Result<Scene, LoadError> {
    let bytes = std::fs::read(path).map_err(|reason| LoadError::Read {
        path: path.to_owned(),
        reason,
    })?;
    let malformed = |reason: String| LoadError::Malformed {
        path: path.to_owned(),
        reason,
    };
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| malformed(e.to_string()))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers =
        gltf::import_buffers(&gltf.document, Some(base), gltf.blob.clone()).map_err(|e| {
            LoadError::Buffers {
                path: path.to_owned(),
                reason: describe_import_error(&e),
            }
        })?;
    let doc = &gltf.document;
    let invalid = |reason: String| LoadError::Invalid {
        path: path.to_owned(),
        reason,
    };
    check_accessors(doc, &buffers).map_err(invalid)?;

    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or_else(|| LoadError::Empty {
            path: path.to_owned(),
            reason: "the file has no scene".into(),
        })?;

    // Walk the node tree, refusing cycles (the validator's NODE_LOOP).
    let mut instances: Vec<Vec<Mat4>> = vec![Vec::new(); doc.meshes().len()];
    let mut stack: Vec<(gltf::Node, Mat4, usize)> =
        scene.nodes().map(|n| (n, Mat4::IDENTITY, 0usize)).collect();
    let max_depth = doc.nodes().len();
    let mut visits = 0usize;
    while let Some((node, parent, depth)) = stack.pop() {
        visits += 1;
        if depth > max_depth || visits > doc.nodes().len() * 64 + 64 {
            return Err(invalid(format!(
                "node hierarchy has a cycle through node {}",
                node.index()
            )));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            instances[mesh.index()].push(world);
        }
        for child in node.children() {
            stack.push((child, world, depth + 1));
        }
    }

    let mut warnings = LoadWarnings::default();
    let mut objects = Vec::new();
    let mut names = HashSet::new();
    let mut bounds = Aabb::EMPTY;
    for mesh in doc.meshes() {
        let inst = std::mem::take(&mut instances[mesh.index()]);
        let Some(first) = inst.first().copied() else {
            continue;
        };
        if !first.is_finite() {
            return Err(invalid(format!(
                "node transform of mesh {} is not finite",
                mesh.index()
            )));
        }
        warnings.shared_mesh_instances += inst.len() - 1;
        let mut prims = Vec::new();
        for prim in mesh.primitives() {
            if let Some(p) = load_primitive(&prim, &buffers, first, &mut warnings).map_err(|r| {
                invalid(format!(
                    "mesh {} primitive {}: {r}",
                    mesh.index(),
                    prim.index()
                ))
            })? {
                prims.push(p);
            }
        }
        if prims.iter().all(|p| p.triangles.is_empty()) {
            continue;
        }
        let name = unique_name(&mut names, mesh.name(), mesh.index());
        let object = Object {
            name,
            mesh_index: mesh.index(),
            instances: inst,
            primitives: prims,
        };
        for t in object.all_instance_triangles() {
            for p in t {
                bounds.extend(p);
            }
        }
        objects.push(object);
    }
    if objects.is_empty() {
        return Err(LoadError::Empty {
            path: path.to_owned(),
            reason: "the scene has no mesh with valid triangles".into(),
        });
    }
    Ok(Scene {
        path: path.to_owned(),
        objects,
        bounds,
        warnings,
    })
}

fn describe_import_error(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Io(io) => format!("a referenced file cannot be read: {io}"),
        other => other.to_string(),
    }
}

/// A file-safe name, unique within the scene.
fn unique_name(used: &mut HashSet<String>, name: Option<&str>, index: usize) -> String {
    let base: String = match name {
        Some(n) if !n.trim().is_empty() => n
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || "-_.".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect(),
        _ => format!("mesh{index}"),
    };
    let mut candidate = base.clone();
    let mut k = 1;
    while !used.insert(candidate.to_lowercase()) {
        candidate = format!("{base}_{k}");
        k += 1;
    }
    candidate
}

/// Checks that every buffer view lies inside its buffer and every accessor
/// (dense part and sparse indices/values) inside its views, so the `gltf`
/// readers (which index slices directly) cannot panic.
fn check_accessors(doc: &gltf::Document, buffers: &[gltf::buffer::Data]) -> Result<(), String> {
    for view in doc.views() {
        let buf_len = buffers[view.buffer().index()].len();
        let view_end = view.offset() + view.length();
        if view_end > buf_len {
            return Err(format!(
                "buffer view {} ends at byte {view_end} but buffer {} has {buf_len} bytes",
                view.index(),
                view.buffer().index()
            ));
        }
    }
    // `count` elements of `elem` bytes, `stride` apart, from `offset` in `view`.
    let fits = |what: String,
                view: gltf::buffer::View,
                offset: usize,
                count: usize,
                elem: usize,
                stride: usize| {
        if count == 0 {
            return Ok(());
        }
        let end = offset + stride * (count - 1) + elem;
        if end > view.length() {
            return Err(format!(
                "{what} needs {end} bytes but buffer view {} has {}",
                view.index(),
                view.length()
            ));
        }
        Ok(())
    };
    for acc in doc.accessors() {
        let elem = acc.size();
        if let Some(view) = acc.view() {
            let stride = view.stride().unwrap_or(elem);
            fits(
                format!("accessor {}", acc.index()),
                view,
                acc.offset(),
                acc.count(),
                elem,
                stride,
            )?;
        }
        if let Some(sparse) = acc.sparse() {
            let (idx, val) = (sparse.indices(), sparse.values());
            let idx_size = match idx.index_type() {
                gltf::accessor::sparse::IndexType::U8 => 1,
                gltf::accessor::sparse::IndexType::U16 => 2,
                gltf::accessor::sparse::IndexType::U32 => 4,
            };
            let n = sparse.count();
            fits(
                format!("sparse indices of accessor {}", acc.index()),
                idx.view(),
                idx.offset(),
                n,
                idx_size,
                idx_size,
            )?;
            fits(
                format!("sparse values of accessor {}", acc.index()),
                val.view(),
                val.offset(),
                n,
                elem,
                elem,
            )?;
        }
    }
    Ok(())
}

fn load_primitive(
    prim: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    world: Mat4,
    warnings: &mut LoadWarnings,
) -> Result<Option<Primitive>, String> {
    let mode = prim.mode();
    if matches!(
        mode,
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
    ) {
        warnings.skipped_line_point_primitives += 1;
        return Ok(None);
    }
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<Vec3> = match reader.read_positions() {
        Some(it) => it.map(|p| world.transform_point3(Vec3::from(p))).collect(),
        None => return Err("it has no POSITION attribute".into()),
    };
    let n = positions.len();
    let indices: Vec<u32> = match reader.read_indices() {
        Some(it) => it.into_u32().collect(),
        None => (0..n as u32).collect(),
    };
    if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
        return Err(format!("index {bad} is out of range for {n} vertices"));
    }
    let raw = assemble_triangles(&indices, mode);
    let mut texcoords = Vec::new();
    for set in 0..8u32 {
        if prim.get(&gltf::Semantic::TexCoords(set)).is_some() {
            let uv: Vec<[f32; 2]> = reader
                .read_tex_coords(set)
                .map(|t| t.into_f32().collect())
                .unwrap_or_default();
            if uv.len() != n {
                return Err(format!(
                    "TEXCOORD_{set} has {} entries for {n} vertices",
                    uv.len()
                ));
            }
            texcoords.resize(set as usize + 1, None);
            texcoords[set as usize] = Some(uv);
        }
    }
    let triangles = filter_triangles(&positions, raw, warnings);
    Ok(Some(Primitive {
        index: prim.index(),
        positions,
        texcoords,
        triangles,
    }))
}

/// Turns an index stream of any triangle mode into a triangle list.
pub fn assemble_triangles(indices: &[u32], mode: Mode) -> Vec<[u32; 3]> {
    match mode {
        Mode::Triangles => indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect(),
        Mode::TriangleStrip => (2..indices.len())
            .map(|i| {
                // Every other triangle flips to keep the winding consistent.
                if i % 2 == 0 {
                    [indices[i - 2], indices[i - 1], indices[i]]
                } else {
                    [indices[i - 1], indices[i - 2], indices[i]]
                }
            })
            .collect(),
        Mode::TriangleFan => (2..indices.len())
            .map(|i| [indices[0], indices[i - 1], indices[i]])
            .collect(),
        _ => Vec::new(),
    }
}

/// Drops triangles with non-finite positions or (relatively) zero area.
fn filter_triangles(
    positions: &[Vec3],
    raw: Vec<[u32; 3]>,
    warnings: &mut LoadWarnings,
) -> Vec<[u32; 3]> {
    raw.into_iter()
        .filter(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            if !(a.is_finite() && b.is_finite() && c.is_finite()) {
                warnings.non_finite_triangles += 1;
                return false;
            }
            let cross = (b - a).cross(c - a).length();
            let scale = (b - a)
                .length_squared()
                .max((c - a).length_squared())
                .max((c - b).length_squared());
            // Area relative to the longest edge squared: slivers thinner than
            // ~1e-7 of their length have no usable normal in f32.
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || !(cross > 1e-7 * scale) {
                warnings.degenerate_triangles += 1;
                return false;
            }
            true
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_become_lists() {
        let idx = [0, 1, 2, 3, 4];
        assert_eq!(
            assemble_triangles(&idx, Mode::TriangleStrip),
            vec![[0, 1, 2], [2, 1, 3], [2, 3, 4]]
        );
        assert_eq!(
            assemble_triangles(&idx, Mode::TriangleFan),
            vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]
        );
        assert_eq!(
            assemble_triangles(&idx[..4], Mode::Triangles),
            vec![[0, 1, 2]]
        );
    }

    #[test]
    fn degenerate_and_nan_triangles_are_dropped_and_counted() {
        let p = vec![
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::new(f32::NAN, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
        ];
        let mut w = LoadWarnings::default();
        let kept = filter_triangles(&p, vec![[0, 1, 2], [0, 1, 3], [0, 1, 4], [0, 0, 2]], &mut w);
        assert_eq!(kept, vec![[0, 1, 2]]);
        assert_eq!(w.non_finite_triangles, 1);
        assert_eq!(w.degenerate_triangles, 2);
    }

    #[test]
    fn short_sparse_values_are_an_error_not_a_panic() {
        // One sparse VEC3 value needs 12 bytes; its view has 4.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sparse.gltf");
        std::fs::write(&path, r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"buffers":[{"byteLength":44,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAAAAAAAAAAAAA="}],"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":4},{"buffer":0,"byteOffset":40,"byteLength":4}],"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0],"sparse":{"count":1,"indices":{"bufferView":1,"componentType":5123},"values":{"bufferView":2}}}]}"#).unwrap();
        let err = load(&path).unwrap_err().to_string();
        assert!(
            err.contains("sparse values of accessor 0 needs 12 bytes"),
            "{err}"
        );
    }

    #[test]
    fn names_are_unique_and_file_safe() {
        let mut used = HashSet::new();
        assert_eq!(unique_name(&mut used, Some("a/b c"), 0), "a_b_c");
        assert_eq!(unique_name(&mut used, Some("a/b c"), 1), "a_b_c_1");
        assert_eq!(unique_name(&mut used, None, 7), "mesh7");
    }
}
