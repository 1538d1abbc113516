//! The high-poly model of a high-to-low bake, made ready once per file: its
//! triangles (the occluders) and the surfaces the low meshes' texels move
//! onto, the whole model or, with [`HighMatch::Names`], the high meshes
//! whose names match each low mesh's.
//!
//! Why names: an asset's low and high models hold several parts that sit
//! close together (a handle against its door), and a cage ray from one part
//! can reach the other's high surface. Substance's convention pairs them by
//! name, `<part>_low` with `<part>_high` (suffixes, any case, also
//! `_lo`/`_hi`), so each part only finds its own detail; every high part
//! still occludes every low one, as it will in the game.

use glam::Vec3;

use crate::scene::Scene;
use crate::stages::evaluate::raytrace::Scene as RayScene;

/// Which high surface a low mesh's texels look for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum HighMatch {
    /// The whole high model, for every low mesh (the default).
    #[default]
    Whole,
    /// The high meshes whose name without `_high`/`_hi` equals the low
    /// mesh's without `_low`/`_lo`; a low mesh that matches none uses the
    /// whole model, with a warning.
    Names,
}

/// The high model, loaded and ready.
pub struct HighModel {
    /// Every triangle of every instance of every mesh: the occluders.
    pub triangles: Vec<[Vec3; 3]>,
    /// The BVH of all of them.
    whole: RayScene,
    /// With [`HighMatch::Names`]: per name (suffix removed, lower case), the
    /// BVH of the high meshes of that name.
    by_name: Vec<(String, RayScene)>,
    /// The cage distance, world units.
    pub cage: f32,
}

impl HighModel {
    /// Gathers `scene`'s triangles, and per name with `matching` names.
    pub fn new(scene: &Scene, matching: HighMatch, cage: f32) -> HighModel {
        let triangles: Vec<[Vec3; 3]> = scene
            .objects
            .iter()
            .flat_map(|o| o.all_instance_triangles())
            .collect();
        let mut groups: Vec<(String, Vec<[Vec3; 3]>)> = Vec::new();
        if matching == HighMatch::Names {
            for o in &scene.objects {
                let base = base_name(&o.name, &["_high", "_hi"]);
                match groups.iter_mut().find(|g| g.0 == base) {
                    Some(g) => g.1.extend(o.all_instance_triangles()),
                    None => groups.push((base, o.all_instance_triangles())),
                }
            }
        }
        HighModel {
            whole: RayScene::new(&triangles),
            by_name: groups
                .into_iter()
                .map(|(n, t)| (n, RayScene::new(&t)))
                .collect(),
            triangles,
            cage,
        }
    }

    /// The surface the texels of low mesh `name` move onto, and whether it
    /// is a named match (false: the whole model).
    pub fn surface_for(&self, name: &str) -> (&RayScene, bool) {
        let base = base_name(name, &["_low", "_lo"]);
        match self.by_name.iter().find(|g| g.0 == base) {
            Some((_, s)) => (s, true),
            None => (&self.whole, false),
        }
    }

    /// Whether meshes are matched by name.
    pub fn by_names(&self) -> bool {
        !self.by_name.is_empty()
    }
}

/// `name` in lower case without the first of `suffixes` it ends with (and
/// without a `.<k>` instance suffix, which aobake adds to split instances).
fn base_name(name: &str, suffixes: &[&str]) -> String {
    let lower = name.to_lowercase();
    let lower = match lower.rsplit_once('.') {
        Some((head, k)) if !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()) => {
            head.to_string()
        }
        _ => lower,
    };
    for s in suffixes {
        if let Some(head) = lower.strip_suffix(s) {
            if !head.is_empty() {
                return head.to_string();
            }
        }
    }
    lower
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Aabb, Object, Primitive};
    use crate::stages::gbuffer::TexelBuffer;

    /// A high model of two parts: `door_high`, the plane z = 0, and
    /// `handle_HI`, the plane z = 0.02 over the same area.
    fn two_parts() -> Scene {
        let part = |name: &str, z: f32, k: usize| Object {
            name: name.into(),
            mesh_index: k,
            instances: vec![glam::Mat4::IDENTITY],
            nodes: vec![k],
            primitives: vec![Primitive {
                index: 0,
                positions: vec![
                    Vec3::new(-1.0, -1.0, z),
                    Vec3::new(1.0, -1.0, z),
                    Vec3::new(0.0, 1.0, z),
                ],
                normals: None,
                tangents: None,
                texcoords: Vec::new(),
                triangles: vec![[0, 1, 2]],
            }],
        };
        Scene {
            path: "high.glb".into(),
            objects: vec![part("door_high", 0.0, 0), part("handle_HI", 0.02, 1)],
            bounds: Aabb::EMPTY,
            warnings: Default::default(),
        }
    }

    #[test]
    fn names_keep_a_part_from_finding_its_neighbours_surface() {
        let low = TexelBuffer {
            width: 1,
            height: 1,
            position: vec![Vec3::ZERO],
            normal: vec![Vec3::Z],
            covered: vec![true],
        };
        let z = |model: &HighModel, name: &str| {
            let (surface, matched) = model.surface_for(name);
            let t = super::super::transfer(&low, &[Some(Vec3::Z)], surface, model.cage);
            (t.texels.position[0].z, matched)
        };
        let whole = HighModel::new(&two_parts(), HighMatch::Whole, 0.05);
        assert!(!whole.by_names());
        // The whole model: the outermost surface, the handle's.
        assert_eq!(z(&whole, "door_low"), (0.02, false));
        let names = HighModel::new(&two_parts(), HighMatch::Names, 0.05);
        assert!(names.by_names());
        assert_eq!(z(&names, "Door_low"), (0.0, true));
        assert_eq!(z(&names, "handle_lo.1"), (0.02, true));
        // No high part of that name: the whole model, and the caller warns.
        assert_eq!(z(&names, "hinge_low"), (0.02, false));
        assert_eq!(names.triangles.len(), 2, "every part occludes");
    }

    #[test]
    fn names_pair_low_and_high_suffixes() {
        assert_eq!(base_name("Door_low", &["_low", "_lo"]), "door");
        assert_eq!(base_name("door_LO", &["_low", "_lo"]), "door");
        assert_eq!(base_name("Door_high", &["_high", "_hi"]), "door");
        assert_eq!(base_name("Door_high.2", &["_high", "_hi"]), "door");
        assert_eq!(base_name("handle", &["_low", "_lo"]), "handle");
        assert_eq!(base_name("_low", &["_low"]), "_low");
    }
}
