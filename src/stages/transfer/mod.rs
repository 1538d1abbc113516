//! The transfer stage of a high-to-low bake (`--high`): each texel of the
//! low-poly model's G-buffer moves to the high-poly surface it stands for, so
//! the later stages evaluate the high model's occlusion in the low model's UVs.
//!
//! Why a stage between gbuffer and plan: the receiver is then a point and a
//! normal of the high surface, and the occluders the high model's triangles,
//! so the plan and every method run unchanged on the moved G-buffer (the plan
//! bounds its tiles by these texels, [`crate::stages::plan::plan_for`]).
//!
//! How a texel finds its surface, as cage bakers (xNormal, Substance,
//! Marmoset) do: along the low-poly's interpolated vertex normal d, a ray
//! starts on the cage, p + c·d, and runs inward to p − c·d; its first hit is
//! the outermost high surface within c of the low surface, both ways, and the
//! texel takes that point and the hit triangle's geometric normal (oriented
//! to d's side, so a high mesh wound the other way still faces out). Normals
//! come from the low mesh's `NORMAL` attribute, else from its faces averaged
//! over vertices at one position (Substance's "average normals"), so a hard
//! edge does not open a gap in the cage. A texel whose ray meets nothing is
//! left uncovered: the pad stage fills it from its neighbours, and the bake
//! reports how many there were.

pub mod model;

use std::collections::HashMap;

use glam::Vec3;
use rayon::prelude::*;

use crate::distance::DistanceError;
use crate::map::MapSize;
use crate::scene::Object;
use crate::stages::evaluate::raytrace::Scene as RayScene;
use crate::stages::gbuffer::{self, TexelBuffer, UvTriangle};
use crate::stages::unwrap::ObjectUvs;

/// How far the cage reaches from the low surface, both ways.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CageDistance {
    /// World units.
    World(f32),
    /// A fraction of the low-poly scene's bounding-box diagonal.
    SceneFraction(f32),
}

impl Default for CageDistance {
    /// 1% of the low model's bounding-box diagonal, both ways: Substance
    /// Painter's default (frontal and rear distance 0.01, relative to the
    /// bounding box), which the low/high pairs artists make are shaped for.
    fn default() -> Self {
        CageDistance::SceneFraction(0.01)
    }
}

impl CageDistance {
    /// Parses world units (`0.05`) or a percentage of the diagonal (`2%`).
    pub fn parse(s: &str) -> Result<CageDistance, DistanceError> {
        let t = s.trim();
        let bad = || DistanceError::Syntax { text: s.to_owned() };
        let (v, percent) = match t.strip_suffix('%') {
            Some(p) => (p.trim().parse::<f32>().map_err(|_| bad())?, true),
            None => (t.parse::<f32>().map_err(|_| bad())?, false),
        };
        if !(v > 0.0 && v.is_finite()) {
            return Err(DistanceError::NotPositive { text: s.to_owned() });
        }
        Ok(if percent {
            CageDistance::SceneFraction(v / 100.0)
        } else {
            CageDistance::World(v)
        })
    }

    /// The distance in world units for a scene of bounding-box diagonal `diagonal`.
    pub fn resolve(self, diagonal: f32) -> f32 {
        match self {
            CageDistance::World(d) => d,
            CageDistance::SceneFraction(f) => f * diagonal,
        }
    }
}

impl std::fmt::Display for CageDistance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CageDistance::World(d) => write!(f, "{d}"),
            CageDistance::SceneFraction(x) => write!(f, "{}%", x * 100.0),
        }
    }
}

/// The high-poly model of a high-to-low bake. Default path empty, the
/// default cage.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HighPoly {
    /// The high-poly glTF/GLB; its default scene, every mesh, is the surface
    /// and the occluders.
    pub path: std::path::PathBuf,
    /// The cage distance, both ways. Default 1% of the low model's diagonal.
    pub cage: CageDistance,
    /// Which high meshes each low mesh's texels look for. Default: the whole model.
    pub matching: model::HighMatch,
}

/// A moved G-buffer and how many texels found no high surface.
#[derive(Clone, Debug)]
pub struct Transferred {
    /// The high surface per texel (uncovered where the ray met nothing).
    pub texels: TexelBuffer,
    /// Covered low texels whose ray met no high surface.
    pub missed: usize,
}

/// Moves each covered texel of `low` (the low-poly G-buffer, whose texel
/// `k` lies on the low surface with interpolated normal `normals[k]`) to the
/// outermost point of `high` within `cage` world units along its normal.
pub fn transfer(
    low: &TexelBuffer,
    normals: &[Option<Vec3>],
    high: &RayScene,
    cage: f32,
) -> Transferred {
    let n = low.position.len();
    let moved: Vec<Option<(Vec3, Vec3)>> = (0..n)
        .into_par_iter()
        .map(|k| {
            if !low.covered[k] {
                return None;
            }
            let p = low.position[k];
            let d = normals[k]
                .filter(|d| d.is_finite() && *d != Vec3::ZERO)
                .unwrap_or(low.normal[k])
                .normalize_or_zero();
            if d == Vec3::ZERO || !p.is_finite() {
                return None;
            }
            let start = p + cage * d;
            let (t, normal) = high.closest_hit(start, -d, 2.0 * cage)?;
            let normal = if normal.dot(d) < 0.0 { -normal } else { normal };
            Some((start - t * d, normal))
        })
        .collect();
    let missed = (0..n)
        .filter(|&k| low.covered[k] && moved[k].is_none())
        .count();
    let texels = TexelBuffer {
        width: low.width,
        height: low.height,
        position: moved
            .iter()
            .map(|m| m.map_or(Vec3::ZERO, |m| m.0))
            .collect(),
        normal: moved
            .iter()
            .map(|m| m.map_or(Vec3::ZERO, |m| m.1))
            .collect(),
        covered: moved.iter().map(Option::is_some).collect(),
    };
    Transferred { texels, missed }
}

/// Per texel of a `size` map, the low mesh's interpolated vertex normal
/// (the file's `NORMAL`, else face normals averaged over the vertices at one
/// position), `None` where no receiver covers it.
pub fn texel_normals(object: &Object, uvs: &ObjectUvs, size: MapSize) -> Vec<Option<Vec3>> {
    let receivers: Vec<UvTriangle> = uvs.uv_triangles().collect();
    // Smoothed normals by position, for primitives without NORMAL.
    let mut by_position: HashMap<[u32; 3], Vec3> = HashMap::new();
    let key = |p: Vec3| p.to_array().map(f32::to_bits);
    for t in &receivers {
        let f = (t.world[1] - t.world[0]).cross(t.world[2] - t.world[0]);
        for p in t.world {
            *by_position.entry(key(p)).or_insert(Vec3::ZERO) += f;
        }
    }
    let mut corners: Vec<[Vec3; 3]> = Vec::with_capacity(receivers.len());
    for p in &uvs.primitives {
        let original = object.primitives.iter().find(|q| q.index == p.primitive);
        let normals = original.and_then(|q| q.normals.as_ref());
        for t in &p.triangles {
            corners.push(t.map(|v| {
                let o = p.xref.as_ref().map_or(v, |x| x[v as usize]) as usize;
                match normals.and_then(|n| n.get(o)) {
                    Some(&n) if n != Vec3::ZERO => n,
                    _ => by_position[&key(p.positions[v as usize])].normalize_or_zero(),
                }
            }));
        }
    }
    gbuffer::texel_owners(size, &receivers)
        .into_iter()
        .map(|owner| {
            let (k, b) = owner?;
            let c = corners[k as usize];
            Some((c[0] * b[0] + c[1] * b[1] + c[2] * b[2]).normalize_or_zero())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_texel(p: Vec3, n: Vec3) -> TexelBuffer {
        TexelBuffer {
            width: 1,
            height: 1,
            position: vec![p],
            normal: vec![n],
            covered: vec![true],
        }
    }

    #[test]
    fn a_texel_moves_to_the_outermost_surface_within_the_cage() {
        // Two high planes above the low one (z = 0): at z = 0.03 and z = 0.08.
        let plane = |z: f32| {
            [[
                Vec3::new(-1.0, -1.0, z),
                Vec3::new(1.0, -1.0, z),
                Vec3::new(0.0, 1.0, z),
            ]]
        };
        let mut tris = plane(0.03).to_vec();
        tris.extend(plane(0.08));
        let high = RayScene::new(&tris);
        let low = one_texel(Vec3::ZERO, Vec3::Z);
        // Cage 0.05: only the nearer plane is inside; it is the outermost there.
        let t = transfer(&low, &[Some(Vec3::Z)], &high, 0.05);
        assert_eq!(t.missed, 0);
        assert!(
            (t.texels.position[0].z - 0.03).abs() < 1e-6,
            "{:?}",
            t.texels.position[0]
        );
        assert_eq!(t.texels.normal[0], Vec3::Z);
        // Cage 0.1: the outer plane wins.
        let t = transfer(&low, &[Some(Vec3::Z)], &high, 0.1);
        assert!((t.texels.position[0].z - 0.08).abs() < 1e-6);
        // Below the low surface (rear distance) too, with the normal turned to face out.
        let below = RayScene::new(&[[
            Vec3::new(-1.0, -1.0, -0.02),
            Vec3::new(0.0, 1.0, -0.02),
            Vec3::new(1.0, -1.0, -0.02),
        ]]);
        let t = transfer(&low, &[Some(Vec3::Z)], &below, 0.05);
        assert!((t.texels.position[0].z + 0.02).abs() < 1e-6);
        assert_eq!(t.texels.normal[0], Vec3::Z);
        // Out of reach: missed and uncovered.
        let t = transfer(&low, &[Some(Vec3::Z)], &below, 0.01);
        assert_eq!((t.missed, t.texels.covered[0]), (1, false));
    }

    #[test]
    fn cage_distances_parse_and_resolve() {
        assert_eq!(
            CageDistance::parse("0.25").unwrap(),
            CageDistance::World(0.25)
        );
        assert!((CageDistance::parse("2%").unwrap().resolve(10.0) - 0.2).abs() < 1e-6);
        assert!(CageDistance::parse("inf").is_err());
        assert!(CageDistance::parse("-1").is_err());
        assert!(CageDistance::parse("0%").is_err());
        assert!((CageDistance::default().resolve(3.0) - 0.03).abs() < 1e-7);
    }
}
