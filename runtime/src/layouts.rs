//! Bind group layouts shared by the passes (built once per [`crate::Runtime`]).
//!
//! Group convention (style guide): group 0 per pass and frame, group 1 per
//! instance (dynamic-offset uniform), group 2 per mesh (storage buffers),
//! group 3 per map. Entries are `aobake_shaders::gpu`'s (shared with the baker).

use aobake_shaders::gpu::{sampler_entry, storage_entry, texture_entry, uniform_entry};

/// The layouts.
#[derive(Debug)]
pub(crate) struct Layouts {
    /// G-buffer group 0: the frame uniform.
    pub frame: wgpu::BindGroupLayout,
    /// Group 1: one instance uniform, dynamic offset.
    pub instance: wgpu::BindGroupLayout,
    /// Group 2: positions, indices, uvs, normals.
    pub mesh: wgpu::BindGroupLayout,
    /// Group 3: map texture + sampler.
    pub map: wgpu::BindGroupLayout,
    /// Volume pass group 0: frame uniform, G-buffer position and normal.
    pub volume_frame: wgpu::BindGroupLayout,
    /// Composite group 0: frame uniform and seven G-buffer textures.
    pub composite: wgpu::BindGroupLayout,
}

const VERTEX_FRAGMENT: wgpu::ShaderStages = wgpu::ShaderStages::VERTEX_FRAGMENT;

fn uniform(binding: u32, dynamic: bool) -> wgpu::BindGroupLayoutEntry {
    uniform_entry(binding, VERTEX_FRAGMENT, dynamic)
}

fn storage(binding: u32) -> wgpu::BindGroupLayoutEntry {
    storage_entry(binding, VERTEX_FRAGMENT)
}

/// A fragment-stage 2D float texture.
pub(crate) fn texture(binding: u32, filterable: bool) -> wgpu::BindGroupLayoutEntry {
    let float = wgpu::TextureSampleType::Float { filterable };
    texture_entry(binding, wgpu::ShaderStages::FRAGMENT, float)
}

impl Layouts {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        let make = |label, entries: &[wgpu::BindGroupLayoutEntry]| {
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries,
            })
        };
        Layouts {
            frame: make("Runtime::layout_frame", &[uniform(0, false)]),
            instance: make("Runtime::layout_instance", &[uniform(0, true)]),
            mesh: make(
                "Runtime::layout_mesh",
                &[storage(0), storage(1), storage(2), storage(3)],
            ),
            map: make(
                "Runtime::layout_map",
                &[
                    texture(0, true),
                    sampler_entry(
                        1,
                        wgpu::ShaderStages::FRAGMENT,
                        wgpu::SamplerBindingType::Filtering,
                    ),
                ],
            ),
            volume_frame: make(
                "Runtime::layout_volume_frame",
                &[uniform(0, false), texture(1, false), texture(2, false)],
            ),
            composite: make(
                "Runtime::layout_composite",
                &[
                    uniform(0, false),
                    texture(1, false),
                    texture(2, false),
                    texture(3, false),
                    texture(4, false),
                    texture(5, false),
                    texture(6, false),
                    texture(7, false),
                ],
            ),
        }
    }
}
