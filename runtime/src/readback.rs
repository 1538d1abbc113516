//! Texture readback with 256-byte row padding, for tests, tools and the example.

use crate::RuntimeError;

/// Copies a texture with `bytes_per_texel` bytes per texel (R32Float: 4,
/// Rgba8Unorm: 4, Rgba32Float: 16) to the CPU, row 0 first. The texture needs
/// `COPY_SRC`.
pub fn read_texture_bytes(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    bytes_per_texel: u32,
) -> Result<Vec<u8>, RuntimeError> {
    let (w, h) = (texture.width(), texture.height());
    let unpadded = w * bytes_per_texel;
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let padded = unpadded.div_ceil(align) * align;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback::buffer"),
        size: padded as u64 * h as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("readback::encoder"),
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(h),
            },
        },
        texture.size(),
    );
    queue.submit([encoder.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    let fail = |reason: String| RuntimeError::Gpu {
        pass: "readback",
        reason,
    };
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| fail(e.to_string()))?;
    rx.recv()
        .map_err(|e| fail(e.to_string()))?
        .map_err(|e| fail(e.to_string()))?;
    let view = buffer
        .get_mapped_range(..)
        .map_err(|e| fail(e.to_string()))?;
    let mut out = Vec::with_capacity((unpadded * h) as usize);
    for row in view.chunks_exact(padded as usize) {
        out.extend_from_slice(&row[..unpadded as usize]);
    }
    drop(view);
    buffer.unmap();
    Ok(out)
}

/// [`read_texture_bytes`] of a float texture, as f32 (channels interleaved).
pub fn read_texture_f32(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    bytes_per_texel: u32,
) -> Result<Vec<f32>, RuntimeError> {
    let bytes = read_texture_bytes(device, queue, texture, bytes_per_texel)?;
    Ok(bytemuck::pod_collect_to_vec(&bytes))
}
