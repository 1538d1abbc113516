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
//! An *object* is a glTF mesh, its primitives in the world frame of the mesh's
//! first instance, with every instance's transform and node (so that
//! `--instances split` can bake and assign one map per instance).

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use glam::Mat4;

use crate::io::gltf_in::{check_accessors, describe_import_error, load_primitive, unique_name};
use crate::scene::{Aabb, LoadWarnings, Object, Scene};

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
    /// The file requires a glTF extension the loader does not decode.
    #[error("unsupported gltf extension ({reason}): {path}")]
    Extension {
        /// The input file.
        path: PathBuf,
        /// Which extension, and what to do.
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

/// Loads `path` (.gltf or .glb) and returns its default scene's triangle objects.
pub fn load(path: &Path) -> Result<Scene, LoadError> {
    let bytes = std::fs::read(path).map_err(|reason| LoadError::Read {
        path: path.to_owned(),
        reason,
    })?;
    load_slice(path, &bytes)
}

/// [`load`] of a file's bytes already in memory: `path` names the file in
/// errors and its folder is where relative buffer URIs are looked up. The
/// fuzz targets (`fuzz/`) call this.
pub fn load_slice(path: &Path, bytes: &[u8]) -> Result<Scene, LoadError> {
    let malformed = |reason: String| LoadError::Malformed {
        path: path.to_owned(),
        reason,
    };
    // The `gltf` crate subtracts the header's size from its declared length
    // unchecked (an overflow panic in debug builds; found by the fuzzers).
    if bytes.starts_with(b"glTF") && bytes.len() >= 12 {
        let declared = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
        if declared < 12 {
            return Err(malformed(format!(
                "the GLB header declares a length of {declared} bytes, less than the header's own 12"
            )));
        }
    }
    let mut gltf =
        gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| malformed(e.to_string()))?;
    let mut json = gltf.document.into_json();
    check_required_extensions(&mut json.extensions_required).map_err(|reason| {
        LoadError::Extension {
            path: path.to_owned(),
            reason,
        }
    })?;
    check_primitive_accessors(&json).map_err(malformed)?;
    gltf.document = gltf::Document::from_json(json).map_err(|e| malformed(e.to_string()))?;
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
    let mut instances: Vec<Vec<(Mat4, usize)>> = vec![Vec::new(); doc.meshes().len()];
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
            instances[mesh.index()].push((world, node.index()));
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
        let (inst, nodes): (Vec<Mat4>, Vec<usize>) = std::mem::take(&mut instances[mesh.index()])
            .into_iter()
            .unzip();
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
            nodes,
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

/// Refuses a primitive whose attribute names an accessor the file does not
/// have. The `gltf` crate's validation indexes the accessors with POSITION's
/// index before it checks indices, and panics on such a file (found by the
/// `texcoord` fuzz target; `fuzz/regressions/`).
fn check_primitive_accessors(json: &gltf::json::Root) -> Result<(), String> {
    let n = json.accessors.len();
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for (semantic, index) in &prim.attributes {
                if index.value() >= n {
                    let name = match semantic {
                        gltf::json::validation::Checked::Valid(s) => s.to_string(),
                        gltf::json::validation::Checked::Invalid => "an attribute".into(),
                    };
                    return Err(format!(
                        "mesh {m} primitive {p}: {name} names accessor {} but the file has {n}",
                        index.value()
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Required extensions the loader decodes itself (the accessor reader takes
/// every component type): taken off the list, so that the `gltf` crate's
/// validation, which knows only its own, passes the rest.
const DECODED_EXTENSIONS: &[&str] = &["KHR_mesh_quantization"];

/// Refuses a required extension that neither the loader nor the `gltf` crate
/// decodes, naming it; drops the ones the loader decodes.
fn check_required_extensions(required: &mut Vec<String>) -> Result<(), String> {
    required.retain(|e| !DECODED_EXTENSIONS.contains(&e.as_str()));
    for ext in required.iter() {
        let hint = match ext.as_str() {
            "EXT_meshopt_compression" | "KHR_meshopt_compression" => {
                " (meshopt-compressed buffers, as gltfpack writes them): export the mesh without compression, or decompress it first"
            }
            "KHR_draco_mesh_compression" => {
                " (Draco-compressed geometry): export the mesh without Draco compression, or decompress it first"
            }
            _ if gltf::json::extensions::ENABLED_EXTENSIONS.contains(&ext.as_str()) => continue,
            _ => "",
        };
        return Err(format!(
            "the file requires {ext}{hint}, which aobake does not decode"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
