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
    /// The instance's own bent-normal map (`--bent-normals`), linked from its
    /// materials' extras in place of the first instance's.
    pub bent: Option<super::BakedBent>,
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
            let mut bent_texture = None;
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
                        let warning = self.link_bent(
                            inst.bent.as_ref(),
                            &map_name,
                            c,
                            set,
                            &mut bent_texture,
                            sampler,
                        )?;
                        summary.warnings.extend(warning);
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

#[cfg(test)]
mod tests {
    use super::super::{write_baked_glb, BakedPrimitive, PrimitiveUv};
    use super::*;
    use std::path::Path;

    fn png(v: u8) -> Vec<u8> {
        let img = image::GrayImage::from_pixel(4, 4, image::Luma([v]));
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png).unwrap();
        out.into_inner()
    }

    /// Duck.glb's mesh 0 (one primitive, 2399 vertices, node 0) baked in
    /// TEXCOORD_0, with `instances`.
    fn duck(instances: Vec<BakedInstance>) -> BakedMesh {
        BakedMesh {
            mesh: 0,
            map_png: png(100),
            map_name: "duck.ao".into(),
            primitives: vec![BakedPrimitive {
                primitive: 0,
                uv: PrimitiveUv::Existing { set: 0 },
                vertex_ao: Some(vec![0.5; 2399]),
                pack: None,
            }],
            orm: None,
            instances,
            bent: Some(super::super::BakedBent {
                png: png(10),
                space: "tangent",
            }),
        }
    }

    fn input() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/duck/Duck.glb")
    }

    #[test]
    fn an_instance_gets_a_mesh_sharing_accessors_with_its_own_material_and_map() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("o.glb");
        let inst = BakedInstance {
            node: 0,
            name: "duck.1".into(),
            map_png: png(200),
            vertex_ao: vec![Some(vec![0.25; 2399])],
            bent: Some(super::super::BakedBent {
                png: png(20),
                space: "tangent",
            }),
        };
        write_baked_glb(&input(), &[duck(vec![inst])], &out).unwrap();
        let bytes = std::fs::read(&out).unwrap();
        let j: Value = serde_json::from_slice(super::super::parse_glb(&bytes).unwrap().0).unwrap();
        assert_eq!(j["meshes"].as_array().unwrap().len(), 2);
        assert_eq!(j["nodes"][0]["mesh"], 1);
        assert_eq!(j["meshes"][1]["name"], "duck.1");
        let (a, b) = (
            &j["meshes"][0]["primitives"][0],
            &j["meshes"][1]["primitives"][0],
        );
        assert_eq!(a["indices"], b["indices"]);
        for key in ["POSITION", "NORMAL", "TEXCOORD_0"] {
            assert_eq!(a["attributes"][key], b["attributes"][key], "{key}");
        }
        assert_ne!(
            a["attributes"]["_AO"], b["attributes"]["_AO"],
            "own vertex AO"
        );
        assert_ne!(a["material"], b["material"]);
        let occ = |p: &Value| {
            j["materials"][p["material"].as_u64().unwrap() as usize]["occlusionTexture"].clone()
        };
        let (oa, ob) = (occ(a), occ(b));
        assert_eq!(
            (oa["texCoord"].clone(), ob["texCoord"].clone()),
            (0.into(), 0.into())
        );
        let image = |o: &Value| {
            j["textures"][o["index"].as_u64().unwrap() as usize]["source"]
                .as_u64()
                .unwrap()
        };
        assert_ne!(image(&oa), image(&ob));
        assert_eq!(j["images"][image(&ob) as usize]["name"], "duck.1.ao");
        // The copy's material keeps everything else of the baked one.
        let mat = |p: &Value| j["materials"][p["material"].as_u64().unwrap() as usize].clone();
        assert_eq!(
            mat(a)["pbrMetallicRoughness"],
            mat(b)["pbrMetallicRoughness"]
        );
        // Each links its own bent-normal map.
        let bent = |p: &Value| {
            let info = &mat(p)["extras"]["aobake"]["bentNormalTexture"];
            image(info)
        };
        assert_ne!(bent(a), bent(b));
        assert_eq!(j["images"][bent(b) as usize]["name"], "duck.1.bent");
        gltf::import(&out).unwrap();
    }

    #[test]
    fn an_instance_on_a_node_without_the_mesh_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let inst = BakedInstance {
            node: 1, // the camera
            name: "duck.1".into(),
            map_png: png(200),
            vertex_ao: vec![None],
            bent: None,
        };
        let err = write_baked_glb(&input(), &[duck(vec![inst])], &dir.path().join("o.glb"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("nodes[1] does not use meshes[0]"), "{err}");
    }
}
