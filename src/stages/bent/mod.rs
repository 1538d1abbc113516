//! The bent-normal stage (`--bent-normals`): per texel, the cosine-weighted
//! mean unoccluded direction, in the tangent frame an engine rebuilds
//! (default) or the mesh's own frame, padded like the occlusion map.
//!
//! Why a stage beside evaluate rather than a method: a bent normal is a second
//! output of the same visibility (the hard cut at δ, the sides that block),
//! not another way of computing accessibility, so every method gets it, and
//! an object without `--bent-normals` pays nothing. Rays give it for every
//! method ([`rays`]); [`frames`] says why tangent space is MikkTSpace.

pub mod frames;
pub mod rays;

use glam::Vec3;

use crate::distance::Delta;
use crate::map::{AoMap, MapSize};
use crate::scene::Object;
use crate::stages::evaluate::raytrace::Backfaces;
use crate::stages::gbuffer::TexelBuffer;
use crate::stages::pad::{self, Padding};
use crate::stages::unwrap::ObjectUvs;
use rays::Bent;

/// The frame bent normals are written in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BentSpace {
    /// The MikkTSpace tangent frame of the bake UVs (the default; what
    /// Substance writes and engines read).
    #[default]
    Tangent,
    /// The mesh's own (object) frame: its node's transform undone.
    Object,
}

/// Options of the bent-normal stage. Default: tangent space, 512 rays, seed 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BentOptions {
    /// The frame of the written vectors. Default tangent.
    pub space: BentSpace,
    /// Cosine-weighted rays per texel (≥ 1; 0 is treated as 1). Default 512:
    /// on a floor beside a wall (`tests/bent_normals.rs`, 35 texels) the worst
    /// texel is 0.62° from quadrature with it, 1.60° with 256, 0.42° with 1024.
    pub rays: u32,
    /// Seed of the per-texel ray sets. Default 0.
    pub seed: u64,
}

impl Default for BentOptions {
    fn default() -> Self {
        BentOptions {
            space: BentSpace::Tangent,
            rays: 512,
            seed: 0,
        }
    }
}

/// A map of unit vectors (row-major, row 0 = v near 0).
#[derive(Clone, Debug, PartialEq)]
pub struct BentMap {
    /// Its size.
    pub size: MapSize,
    /// One unit vector per texel (the gutter padded, then renormalised).
    pub texels: Vec<Vec3>,
    /// Which texels were computed.
    pub covered: Vec<bool>,
    /// Covered texels where every direction was blocked (the normal stands in).
    pub closed: usize,
}

/// What the stage reads of one object.
#[derive(Clone, Copy)]
pub struct BentInputs<'a> {
    /// The object (its normals and instances).
    pub object: &'a Object,
    /// Its bake UVs.
    pub uvs: &'a ObjectUvs,
    /// Its CPU G-buffer.
    pub gbuffer: &'a TexelBuffer,
    /// Occluders, world space.
    pub occluders: &'a [[Vec3; 3]],
    /// Which sides block (the method's rule).
    pub backfaces: Backfaces,
    /// δ, world units.
    pub delta: Delta,
    /// The ray offset's scale, world units.
    pub object_size: f32,
    /// The instance the map is for (the mesh frame of [`BentSpace::Object`]).
    pub instance: glam::Mat4,
}

/// Bakes one object's bent normals.
pub fn bake(
    inputs: &BentInputs<'_>,
    options: &BentOptions,
    padding: Padding,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> BentMap {
    let size = MapSize::new(inputs.gbuffer.width as u32).expect("a G-buffer has a valid size");
    let vis = rays::Visibility {
        rays: options.rays,
        seed: options.seed,
        backfaces: inputs.backfaces,
        delta: inputs.delta,
        object_size: inputs.object_size,
    };
    let world = rays::world_bent_normals(inputs.gbuffer, inputs.occluders, vis, progress);
    let closed = world
        .iter()
        .filter(|b| matches!(b, Bent::Closed(_)))
        .count();
    let frames: Vec<Option<frames::Frame>> = match options.space {
        BentSpace::Tangent => frames::tangent_frames(inputs.object, inputs.uvs, size),
        BentSpace::Object => vec![Some(frames::object_frame(inputs.instance)); world.len()],
    };
    let encoded: Vec<Option<Vec3>> = world
        .iter()
        .zip(&frames)
        .map(|(b, f)| Some(f.as_ref()?.encode(b.vector()?)))
        .collect();
    pad_vectors(size, encoded, padding, closed)
}

/// Pads each component as the occlusion map is padded (push-pull), then
/// renormalises; the gutter of an unpadded map, and a map with no texel,
/// hold +z (the unbent normal).
fn pad_vectors(size: MapSize, v: Vec<Option<Vec3>>, padding: Padding, closed: usize) -> BentMap {
    let covered: Vec<bool> = v.iter().map(Option::is_some).collect();
    let any = covered.iter().any(|&c| c);
    let channel = |axis: usize| {
        let mut map = AoMap {
            size,
            texels: v.iter().map(|x| x.map_or(0.0, |x| x[axis])).collect(),
            covered: covered.clone(),
        };
        if any {
            pad::pad(&mut map, padding);
        }
        map.texels
    };
    let (x, y, z) = (channel(0), channel(1), channel(2));
    let texels = (0..v.len())
        .map(|i| Vec3::new(x[i], y[i], z[i]).normalize_or(Vec3::Z))
        .collect();
    BentMap {
        size,
        texels,
        covered,
        closed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn padding_keeps_covered_vectors_and_fills_the_gutter_with_unit_ones() {
        let size = MapSize::new(16).unwrap();
        let mut v = vec![None; 256];
        v[5] = Some(Vec3::new(0.6, 0.0, 0.8));
        v[6] = Some(Vec3::new(0.0, 0.6, 0.8));
        let map = pad_vectors(size, v, Padding::PushPull, 0);
        assert_eq!(map.texels[5], Vec3::new(0.6, 0.0, 0.8));
        assert_eq!(map.covered.iter().filter(|&&c| c).count(), 2);
        for t in &map.texels {
            assert!((t.length() - 1.0).abs() < 1e-5, "{t}");
            assert!(t.z > 0.7, "{t}");
        }
        let off = pad_vectors(size, vec![None; 256], Padding::PushPull, 0);
        assert!(off.texels.iter().all(|&t| t == Vec3::Z));
        let mut one = vec![None; 256];
        one[0] = Some(Vec3::X);
        let unpadded = pad_vectors(size, one, Padding::Off, 0);
        assert_eq!(unpadded.texels[0], Vec3::X);
        assert_eq!(unpadded.texels[1], Vec3::Z);
    }
}
