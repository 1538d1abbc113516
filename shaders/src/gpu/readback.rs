//! Texture and buffer readback, split into encode (record the copy into the
//! caller's encoder) and read (map, wait, copy out), so a pass can record its
//! readback next to its own commands and submit once.
//!
//! Texture rows are padded to 256 bytes (`COPY_BYTES_PER_ROW_ALIGNMENT`) on
//! the device and unpadded on the way out.

/// A readback that failed on the device (map, poll or a lost device).
#[derive(Debug, thiserror::Error)]
#[error("gpu readback failed: {reason}")]
pub struct ReadbackError {
    /// The wgpu message.
    pub reason: String,
}

impl ReadbackError {
    fn new(e: impl std::fmt::Display) -> Self {
        ReadbackError {
            reason: e.to_string(),
        }
    }
}

/// A staging buffer for one texture's texels.
#[derive(Debug)]
pub struct TextureReadback {
    buffer: wgpu::Buffer,
    size: wgpu::Extent3d,
    unpadded: u32,
    padded: u32,
}

impl TextureReadback {
    /// The staging buffer for `texture` (mip 0, one layer) with
    /// `bytes_per_texel` bytes per texel (R32Float: 4, Rg32Float: 8,
    /// Rgba8Unorm: 4, Rgba32Float: 16).
    pub fn new(device: &wgpu::Device, texture: &wgpu::Texture, bytes_per_texel: u32) -> Self {
        let size = wgpu::Extent3d {
            depth_or_array_layers: 1,
            ..texture.size()
        };
        let unpadded = size.width * bytes_per_texel;
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let padded = unpadded.div_ceil(align) * align;
        let buffer = staging_buffer(
            device,
            "readback::buffer",
            padded as u64 * size.height as u64,
        );
        TextureReadback {
            buffer,
            size,
            unpadded,
            padded,
        }
    }

    /// Records the copy of `texture` (which needs `COPY_SRC`) into the staging buffer.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, texture: &wgpu::Texture) {
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &self.buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded),
                    rows_per_image: Some(self.size.height),
                },
            },
            self.size,
        );
    }

    /// After the copy was submitted: waits for it and returns the texels, row 0 first.
    pub fn read(&self, device: &wgpu::Device) -> Result<Vec<u8>, ReadbackError> {
        let padded = read_buffer(device, &self.buffer)?;
        let unpadded = self.unpadded as usize;
        let mut out = Vec::with_capacity(unpadded * self.size.height as usize);
        for row in padded.chunks_exact(self.padded as usize) {
            out.extend_from_slice(&row[..unpadded]);
        }
        Ok(out)
    }
}

/// A `COPY_DST | MAP_READ` buffer of `size` bytes to copy results into for [`read_buffer`].
pub fn staging_buffer(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    })
}

/// Maps a `MAP_READ` buffer whose writes were submitted, waits, and copies it out.
pub fn read_buffer(device: &wgpu::Device, buffer: &wgpu::Buffer) -> Result<Vec<u8>, ReadbackError> {
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(ReadbackError::new)?;
    rx.recv()
        .map_err(ReadbackError::new)?
        .map_err(ReadbackError::new)?;
    let out = buffer
        .get_mapped_range(..)
        .map_err(ReadbackError::new)?
        .to_vec();
    buffer.unmap();
    Ok(out)
}

/// Copies `texture` back to the CPU in one submission, row 0 first (see
/// [`TextureReadback::new`] for `bytes_per_texel`).
pub fn read_texture_bytes(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    bytes_per_texel: u32,
) -> Result<Vec<u8>, ReadbackError> {
    let readback = TextureReadback::new(device, texture, bytes_per_texel);
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("readback::encoder"),
    });
    readback.encode(&mut encoder, texture);
    queue.submit([encoder.finish()]);
    readback.read(device)
}

/// [`read_texture_bytes`] of a float texture, as f32, channels interleaved.
pub fn read_texture_f32(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    bytes_per_texel: u32,
) -> Result<Vec<f32>, ReadbackError> {
    let bytes = read_texture_bytes(device, queue, texture, bytes_per_texel)?;
    Ok(bytemuck::pod_collect_to_vec(&bytes))
}
