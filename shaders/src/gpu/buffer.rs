//! Buffers made with their contents: wgpu's `create_buffer_init`, minus its
//! panic.
//!
//! Why: `DeviceExt::create_buffer_init` maps the new buffer and `expect`s
//! the mapping, so on a device that was lost (a driver reset mid-bake) it
//! panics instead of reporting. Here a buffer that cannot be mapped is left
//! unfilled: it is invalid anyway, the error reaches the caller's error
//! scope (or the device's uncaptured-error handler), and the pass reports
//! the lost device instead of taking the process down.

/// A buffer of `desc.usage` holding `desc.contents` (padded to
/// `COPY_BUFFER_ALIGNMENT`, at least that long), as `create_buffer_init`
/// makes it.
pub fn buffer_init(device: &wgpu::Device, desc: &wgpu::util::BufferInitDescriptor) -> wgpu::Buffer {
    let align = wgpu::COPY_BUFFER_ALIGNMENT;
    let unpadded = desc.contents.len() as wgpu::BufferAddress;
    let size = unpadded.div_ceil(align).max(1) * align;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: desc.label,
        size,
        usage: desc.usage,
        mapped_at_creation: true,
    });
    if let Ok(mut view) = buffer.get_mapped_range_mut(..) {
        view.slice(..desc.contents.len())
            .copy_from_slice(desc.contents);
        drop(view);
        buffer.unmap();
    }
    buffer
}
