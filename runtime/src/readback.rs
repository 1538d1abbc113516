//! Texture readback for tests, tools and the example: `aobake_shaders::gpu`'s
//! (the one copy, shared with the baker), with the runtime's [`RuntimeError`].

use crate::RuntimeError;

impl From<aobake_shaders::gpu::ReadbackError> for RuntimeError {
    fn from(e: aobake_shaders::gpu::ReadbackError) -> Self {
        RuntimeError::Gpu {
            pass: "readback",
            reason: e.reason,
        }
    }
}

/// Copies a texture with `bytes_per_texel` bytes per texel (R32Float: 4,
/// Rgba8Unorm: 4, Rgba32Float: 16) to the CPU, row 0 first. The texture needs
/// `COPY_SRC`.
pub fn read_texture_bytes(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    bytes_per_texel: u32,
) -> Result<Vec<u8>, RuntimeError> {
    Ok(aobake_shaders::gpu::read_texture_bytes(
        device,
        queue,
        texture,
        bytes_per_texel,
    )?)
}

/// [`read_texture_bytes`] of a float texture, as f32 (channels interleaved).
pub fn read_texture_f32(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    bytes_per_texel: u32,
) -> Result<Vec<f32>, RuntimeError> {
    Ok(aobake_shaders::gpu::read_texture_f32(
        device,
        queue,
        texture,
        bytes_per_texel,
    )?)
}
