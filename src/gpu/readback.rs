//! Texture readback for the baker: `aobake_shaders::gpu`'s (shared with the
//! runtime), as f32 and with the baker's [`GpuError`].

use super::context::GpuError;

impl From<aobake_shaders::gpu::ReadbackError> for GpuError {
    fn from(e: aobake_shaders::gpu::ReadbackError) -> Self {
        GpuError::Pass {
            pass: "readback",
            reason: e.reason,
        }
    }
}

/// Copies a float texture (R32Float: 4 bytes per texel, Rg32Float: 8, ...) back
/// to the CPU, row 0 first, channels interleaved.
pub fn read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    bytes_per_texel: u32,
) -> Result<Vec<f32>, GpuError> {
    Ok(aobake_shaders::gpu::read_texture_f32(
        device,
        queue,
        texture,
        bytes_per_texel,
    )?)
}
