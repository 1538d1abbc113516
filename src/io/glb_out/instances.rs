//! The extra instances of a baked mesh (`--instances split`): each node that
//! instances the mesh after its first gets a mesh entry of its own, so that it
//! can carry its own accessibility map.
//!
//! Why a copy of the mesh and not of its data: glTF attaches materials to
//! primitives, and primitives to meshes, so a node can only see another map
//! through another mesh entry. The copy is the mesh as the bake left it (bake
//! UVs and all), its primitives referencing the very same accessors; only
//! each baked primitive's material is a clone whose `occlusionTexture` is the
//! instance's own embedded map, in the same bake UV set. With `--pack orm` the
//! clone keeps the metallicRoughness texture it was given (whose R channel
//! holds the first instance's occlusion, unused by it) and points its
//! `occlusionTexture` at the separate map of the instance. With `--vertex-ao`
//! the copy's primitives get their own `_AO` accessors; everything else,
//! including `KHR_materials_variants` mappings, stays as in the first instance.

use std::collections::{HashMap, HashSet};

use serde_json::{json, Value};

use super::{BakedMesh, Doc, GlbError, GlbSummary};

/// One extra instance of a [`BakedMesh`]: a node that uses the mesh, with the
/// map baked for it.
#[derive(Debug, Clone, PartialEq)]
pub struct BakedInstance {
    /// Index into the glTF `nodes` array (its `mesh` is the baked mesh).
    pub node: usize,
    /// The instance's name (e.g. `"Duck.1"`), given to its mesh entry; its
    /// image and texture are named `<name>.ao`.
    pub name: String,
    /// Encoded PNG of the instance's map (linear, R channel = occlusion), in
    /// the mesh's bake UVs.
    pub map_png: Vec<u8>,
    /// Per baked primitive of the mesh (same order as [`BakedMesh::primitives`]):
    /// the per-vertex accessibility of this instance, where `_AO` is written.
    pub vertex_ao: Vec<Option<Vec<f32>>>,
}

impl Doc<'_> {
    /// Gives every extra instance of `bm` its own mesh entry and map, after the
    /// mesh's own edits. `sets`: the bake UV set of each baked primitive.
    pub(super) fn apply_instances(
        &mut self,
        bm: &BakedMesh,
        sets: &HashMap<usize, u32>,
        sampler: &mut Option<usize>,
        summary: &mut GlbSummary,
    ) -> Result<(), GlbError> {
        let m = bm.mesh;
        let mut done = HashSet::new();
        for inst in &bm.instances {
            let n = inst.node;
            let at = format!("nodes[{n}]");
            if n >= self.count("nodes")? {
                return Err(self.bake(format!("{at} does not exist")));
            }
            if self.uint(self.obj("nodes", n)?, "mesh", &at)? != Some(m) {
                return Err(self.bake(format!("{at} does not use meshes[{m}]")));
            }
            if !done.insert(n) {
                // A node reached twice (it has two parents): it can show one map only.
                summary.warnings.push(format!(
                    "node {n} is used twice by the scene; it shows the map of its first use, not {:?}",
                    inst.name
                ));
                continue;
            }
            if !inst.map_png.starts_with(b"\x89PNG\r\n\x1a\n") {
                return Err(self.bake(format!("the map of instance {:?} is not a PNG", inst.name)));
            }
            if inst.vertex_ao.len() != bm.primitives.len() {
                return Err(self.bake(format!(
                    "instance {:?}: vertex AO for {} primitives, the mesh bakes {}",
                    inst.name,
                    inst.vertex_ao.len(),
                    bm.primitives.len()
                )));
            }
            let map_name = format!("{}.ao", inst.name);
            let view = self.add_view(&inst.map_png, None, None)?;
            let image = self.push(
                "images",
                json!({"bufferView": view, "mimeType": "image/png", "name": map_name}),
            );
            let s = self.ao_sampler(sampler);
            let texture = self.push(
                "textures",
                json!({"sampler": s, "source": image, "name": map_name}),
            );
            let copy = self.push("meshes", Value::Object(self.obj("meshes", m)?.clone()));
            self.obj_mut("meshes", copy)?
                .insert("name".into(), json!(inst.name));
            // One clone per material the bake assigned, shared by the primitives that share it.
            let mut clones: HashMap<(Option<usize>, u32), usize> = HashMap::new();
            for (bp, ao) in bm.primitives.iter().zip(&inst.vertex_ao) {
                let p = bp.primitive;
                let at = format!("meshes[{copy}].primitives[{p}]");
                let mat = self.uint(self.prim(copy, p)?, "material", &at)?;
                let set = sets.get(&p).copied().unwrap_or_default();
                let clone = match clones.get(&(mat, set)) {
                    Some(&c) => c,
                    None => {
                        let mut material = match mat {
                            Some(k) => self.obj("materials", k)?.clone(),
                            None => serde_json::Map::new(),
                        };
                        let base = material.get("name").and_then(Value::as_str);
                        let base = match (base, mat) {
                            (Some(b), _) => b.to_string(),
                            (None, Some(k)) => format!("material {k}"),
                            (None, None) => "default".into(),
                        };
                        material.insert("name".into(), json!(format!("{base} ({map_name})")));
                        material.insert(
                            "occlusionTexture".into(),
                            json!({"index": texture, "texCoord": set}),
                        );
                        let c = self.push("materials", Value::Object(material));
                        clones.insert((mat, set), c);
                        c
                    }
                };
                self.prim_mut(copy, p)?
                    .insert("material".into(), json!(clone));
                if let Some(ao) = ao {
                    self.add_vertex_ao(copy, p, ao)?;
                }
            }
            self.obj_mut("nodes", n)?.insert("mesh".into(), json!(copy));
        }
        Ok(())
    }
}
