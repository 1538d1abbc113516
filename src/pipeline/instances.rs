//! Which maps a bake makes of a mesh used by several nodes: one per mesh
//! (`--instances shared`), or one per instance (`--instances split`).
//!
//! Why the pipeline decides, not the loader: the scene stays what the file
//! holds (a mesh with its instances), and whether instances may share a map
//! depends on the bake's settings. With scene occluders each instance sits in
//! its own surroundings and a shared map is right for the first one only;
//! with self occluders rigidly placed instances occlude themselves alike.
//!
//! Split instances keep the mesh's one unwrap: instance k is baked in the
//! first instance's [`ObjectUvs`] moved by `instances[k] * instances[0]⁻¹`
//! (an unwrap of each moved copy could differ by float noise, and the baked
//! glTF's instances share their vertex arrays). Instance 0 keeps the mesh's
//! name, so a mesh with one instance writes the same files either way.

use std::borrow::Cow;
use std::collections::HashSet;

use crate::config::{BakeConfig, OccluderScope};
use crate::io::glb_out::{BakedInstance, BakedMesh};
use crate::io::gltf_in::unique_name;
use crate::io::maps::MapWriteError;
use crate::map::AoMap;
use crate::scene::{Object, Scene};
use crate::stages::bent::{BentMap, BentSpace};
use crate::stages::unwrap::ObjectUvs;
use crate::stages::write::{self, GlbOptions, OcclusionStorage, WriteOptions};

/// The mesh and instance a map was baked for, as reported.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InstanceRef {
    /// Index of the mesh in the glTF `meshes` array.
    pub mesh: usize,
    /// The instance the map was baked for (0: the mesh's first instance,
    /// whose frame the loader uses), in the loader's node order.
    pub index: usize,
    /// The glTF nodes that show this map: the instance's node, or with a
    /// shared map every node that uses the mesh.
    pub nodes: Vec<usize>,
}

/// One map to bake: a mesh, or one of its instances.
pub(super) struct Unit<'a> {
    mesh: &'a Object,
    index: usize,
    name: String,
    split: bool,
}

/// The maps of `scene` in bake order: every mesh, its instances after it
/// when `config` splits them. Extra instances are named `<mesh>.<k>`, made
/// unique among all names.
pub(super) fn units<'a>(scene: &'a Scene, config: &BakeConfig) -> Vec<Unit<'a>> {
    let split = config.instances.split(config.occluders);
    let mut names: HashSet<String> = scene
        .objects
        .iter()
        .map(|o| o.name.to_lowercase())
        .collect();
    let mut out = Vec::new();
    for mesh in &scene.objects {
        let count = if split { mesh.instances.len() } else { 1 };
        for index in 0..count.max(1) {
            let name = match index {
                0 => mesh.name.clone(),
                k => unique_name(&mut names, Some(&format!("{}.{k}", mesh.name)), k),
            };
            out.push(Unit {
                mesh,
                index,
                name,
                split,
            });
        }
    }
    out
}

impl<'a> Unit<'a> {
    /// The object to bake: the mesh, or the instance placed in its own frame.
    pub(super) fn object(&self) -> Cow<'a, Object> {
        match self.index {
            0 => Cow::Borrowed(self.mesh),
            k => Cow::Owned(self.mesh.instance(k, self.name.clone())),
        }
    }

    /// The bake UVs of an extra instance: `first` (the first instance's)
    /// moved to it. `None` for the first instance: it unwraps.
    pub(super) fn uvs(&self, first: Option<&ObjectUvs>) -> Option<ObjectUvs> {
        match self.index {
            0 => None,
            k => first.map(|u| u.placed(self.mesh.instance_from_first(k))),
        }
    }

    /// Whether this is the mesh's first (or only) map.
    pub(super) fn is_first(&self) -> bool {
        self.index == 0
    }

    /// Whether the later instances of this mesh are baked in this unit's UVs.
    pub(super) fn lends_uvs(&self) -> bool {
        self.split && self.index == 0 && self.mesh.instances.len() > 1
    }

    /// What the report says of this map.
    pub(super) fn instance(&self) -> InstanceRef {
        let nodes = match self.split {
            true => self
                .mesh
                .nodes
                .get(self.index)
                .copied()
                .into_iter()
                .collect(),
            false => self.mesh.nodes.clone(),
        };
        InstanceRef {
            mesh: self.mesh.mesh_index,
            index: self.index,
            nodes,
        }
    }
}

/// The load stage's warnings, less the one about shared maps unless maps are
/// shared where they are wrong (shared instances with scene occluders).
pub(super) fn load_warnings(scene: &Scene, config: &BakeConfig) -> Vec<String> {
    let mut w = scene.warnings.clone();
    if config.instances.split(config.occluders) || config.occluders == OccluderScope::SelfOnly {
        w.shared_mesh_instances = 0;
    }
    w.lines()
}

/// Adds what the baked glTF needs of `unit`'s map (`object` baked in `uvs`):
/// a mesh of its own for a first instance, else an instance of the mesh
/// before it (always with a separate occlusion texture: see
/// [`crate::io::glb_out`]'s instances).
pub(super) fn add_baked(
    meshes: &mut Vec<BakedMesh>,
    unit: &Unit<'_>,
    object: &Object,
    uvs: &ObjectUvs,
    map: &AoMap,
    bent: Option<(&BentMap, BentSpace)>,
    config: &BakeConfig,
) -> Result<(), MapWriteError> {
    if unit.index == 0 {
        meshes.extend(write::baked_mesh(object, uvs, map, bent, &config.write)?);
        return Ok(());
    }
    let separate = WriteOptions {
        glb: config.write.glb.map(|g| GlbOptions {
            storage: OcclusionStorage::Separate,
            ..g
        }),
        ..config.write
    };
    let (Some(baked), Some(&node), Some(first)) = (
        write::baked_mesh(object, uvs, map, bent, &separate)?,
        unit.mesh.nodes.get(unit.index),
        meshes.last_mut(),
    ) else {
        return Ok(());
    };
    if first.mesh == baked.mesh {
        first.instances.push(BakedInstance {
            node,
            name: unit.name.clone(),
            map_png: baked.map_png,
            vertex_ao: baked.primitives.into_iter().map(|p| p.vertex_ao).collect(),
            bent: baked.bent,
        });
    }
    Ok(())
}
