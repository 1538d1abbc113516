//! Precomputed ambient occlusion volumes of whole meshes (thesis §3.8
//! "pre-calculated volumes"): the vertex and index buffers of the
//! `vs_volume_precomputed` draw.
//!
//! Why on the CPU: rigid meshes never change their volumes, so they are built
//! once per mesh in object space and drawn with an index buffer (the thesis
//! measured large gains from this). The prism of one triangle is
//! `aobake_shaders::prism`'s (re-exported here), the Rust mirror of the WGSL
//! that the vertex-pulling path runs, so both paths rasterise the same volume.

use glam::Vec3;

pub use aobake_shaders::prism::{inside_prism, prism_vertices, EXTENSION_CAP, PRISM_INDICES};

/// Object-space prism vertices of a mesh for the precomputed draw: six per
/// triangle as (position, triangle index), degenerate triangles collapsed to
/// one point (rasterise nothing).
pub fn mesh_volumes(
    positions: &[[f32; 3]],
    indices: &[u32],
    delta: f32,
    offset: f32,
) -> Vec<VolumeVertex> {
    let mut out = Vec::with_capacity(indices.len() * 2);
    for (t, tri) in indices.chunks_exact(3).enumerate() {
        let p = [0, 1, 2].map(|k| Vec3::from(positions[tri[k] as usize]));
        let v = prism_vertices(p, delta, offset).unwrap_or([p[0]; 6]);
        out.extend(v.iter().map(|v| VolumeVertex {
            position: v.to_array(),
            triangle: t as u32,
        }));
    }
    out
}

/// One precomputed prism vertex (keep in sync with `vs_volume_precomputed`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct VolumeVertex {
    /// Object-space position.
    pub position: [f32; 3],
    /// Triangle index within the mesh.
    pub triangle: u32,
}

/// Index buffer for `triangles` precomputed prisms (24 indices each).
pub fn volume_indices(triangles: usize) -> Vec<u32> {
    (0..triangles as u32)
        .flat_map(|t| PRISM_INDICES.map(|i| 6 * t + i))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_buffer_offsets_per_triangle() {
        let i = volume_indices(2);
        assert_eq!(i.len(), 48);
        assert_eq!(&i[24..27], &[9, 10, 11]);
    }
}
