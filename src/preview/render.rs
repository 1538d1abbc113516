//! The preview's GPU pass: one pipeline (built once), one draw per primitive,
//! into an sRGB colour target with a depth buffer, read back as RGBA8.

use aobake_shaders::gpu::{
    attachment_2d, bind_group, color_attachment, pipeline_layout, read_texture_bytes,
    replace_target, sampler_entry, texture_entry, uniform_entry, wgsl_module, READBACK_TARGET,
};
use aobake_shaders::PREVIEW;
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

use super::{PreviewScene, PreviewVertex, PreviewView};
use crate::gpu::GpuError;

/// Colour format of offscreen previews (sRGB: values are written linear).
pub const COLOR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// Depth format of the preview.
pub const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ViewUniform {
    // keep in sync with View in preview.wgsl
    view_proj: [[f32; 4]; 4],
    light_dir: [f32; 4],
    mode: u32,
    _pad: [u32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct MaterialUniform {
    // keep in sync with Material in preview.wgsl
    base_color: [f32; 4],
    has_ao: f32,
    strength: f32,
    has_bent: f32,
    _pad: f32,
}

/// Pipeline and layouts of the preview, built once per device.
#[derive(Debug)]
pub struct PreviewPass {
    pipeline: wgpu::RenderPipeline,
    view_layout: wgpu::BindGroupLayout,
    material_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

/// A scene's buffers, maps and bind groups on the device, uploaded once.
#[derive(Debug)]
pub struct GpuScene {
    view_buf: wgpu::Buffer,
    view_bind: wgpu::BindGroup,
    draws: Vec<(wgpu::Buffer, wgpu::Buffer, wgpu::BindGroup, u32)>,
}

impl PreviewPass {
    /// Builds the pipeline for the offscreen format [`COLOR`].
    pub fn new(device: &wgpu::Device) -> Self {
        Self::with_format(device, COLOR)
    }

    /// Builds the pipeline for colour targets of `format` (a window's surface).
    pub fn with_format(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let module = wgsl_module(device, "PreviewPass::module", PREVIEW);
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let uniform = |binding, visibility| uniform_entry(binding, visibility, false);
        let view_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("PreviewPass::view_layout"),
            entries: &[uniform(0, wgpu::ShaderStages::VERTEX_FRAGMENT)],
        });
        let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("PreviewPass::material_layout"),
            entries: &[
                uniform(0, fragment),
                texture_entry(
                    1,
                    fragment,
                    wgpu::TextureSampleType::Float { filterable: true },
                ),
                sampler_entry(2, fragment, wgpu::SamplerBindingType::Filtering),
                texture_entry(
                    3,
                    fragment,
                    wgpu::TextureSampleType::Float { filterable: true },
                ),
            ],
        });
        let layout = pipeline_layout(
            device,
            "PreviewPass::layout",
            &[&view_layout, &material_layout],
        );
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("PreviewPass::pipeline"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_preview"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<PreviewVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2],
                })],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_preview"),
                compilation_options: Default::default(),
                targets: &[replace_target(format)],
            }),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("PreviewPass::sampler"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        PreviewPass {
            pipeline,
            view_layout,
            material_layout,
            sampler,
        }
    }

    /// Uploads `scene` (vertices, indices, maps, materials).
    pub fn upload(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &PreviewScene,
    ) -> GpuScene {
        let view_buf = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("PreviewPass::view"),
            size: std::mem::size_of::<ViewUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let view_bind = bind_group(
            device,
            "PreviewPass::view_bind",
            &self.view_layout,
            &[view_buf.as_entire_binding()],
        );
        let mut draws = Vec::new();
        for m in &scene.meshes {
            if m.indices.is_empty() {
                continue;
            }
            let vb = aobake_shaders::gpu::buffer_init(
                device,
                &wgpu::util::BufferInitDescriptor {
                    label: Some("PreviewPass::vertices"),
                    contents: bytemuck::cast_slice(&m.vertices),
                    usage: wgpu::BufferUsages::VERTEX,
                },
            );
            let ib = aobake_shaders::gpu::buffer_init(
                device,
                &wgpu::util::BufferInitDescriptor {
                    label: Some("PreviewPass::indices"),
                    contents: bytemuck::cast_slice(&m.indices),
                    usage: wgpu::BufferUsages::INDEX,
                },
            );
            let (tw, th, texels) = match &m.ao {
                Some(a) => (a.width, a.height, a.texels.clone()),
                None => (1, 1, vec![255]),
            };
            let tex = map_texture(
                device,
                queue,
                "PreviewPass::ao_map",
                (tw, th),
                wgpu::TextureFormat::R8Unorm,
                &texels,
            );
            let (bw, bh, bent_texels) = match &m.bent {
                Some(b) => (b.width, b.height, b.texels.clone()),
                None => (1, 1, vec![128, 128, 255, 255]),
            };
            let bent = map_texture(
                device,
                queue,
                "PreviewPass::bent_map",
                (bw, bh),
                wgpu::TextureFormat::Rgba8Unorm,
                &bent_texels,
            );
            let mat = MaterialUniform {
                base_color: m.base_color,
                has_ao: if m.ao.is_some() { 1.0 } else { 0.0 },
                strength: m.strength,
                has_bent: if m.bent.is_some() { 1.0 } else { 0.0 },
                _pad: 0.0,
            };
            let mat_buf = aobake_shaders::gpu::buffer_init(
                device,
                &wgpu::util::BufferInitDescriptor {
                    label: Some("PreviewPass::material"),
                    contents: bytemuck::bytes_of(&mat),
                    usage: wgpu::BufferUsages::UNIFORM,
                },
            );
            let tex_view = tex.create_view(&Default::default());
            let bent_view = bent.create_view(&Default::default());
            let bind = bind_group(
                device,
                "PreviewPass::material_bind",
                &self.material_layout,
                &[
                    mat_buf.as_entire_binding(),
                    wgpu::BindingResource::TextureView(&tex_view),
                    wgpu::BindingResource::Sampler(&self.sampler),
                    wgpu::BindingResource::TextureView(&bent_view),
                ],
            );
            draws.push((vb, ib, bind, m.indices.len() as u32));
        }
        GpuScene {
            view_buf,
            view_bind,
            draws,
        }
    }

    /// Records one frame of `scene` into `color` (cleared) with `depth` (cleared).
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        scene: &GpuScene,
        view_proj: Mat4,
        view: PreviewView,
        color: &wgpu::TextureView,
        depth: &wgpu::TextureView,
    ) {
        let light = Vec3::new(0.45, 1.0, 0.35).normalize();
        let view_u = ViewUniform {
            view_proj: view_proj.to_cols_array_2d(),
            light_dir: light.extend(0.0).to_array(),
            mode: view.mode(),
            _pad: [0; 3],
        };
        queue.write_buffer(&scene.view_buf, 0, bytemuck::bytes_of(&view_u));
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("PreviewPass::pass"),
            color_attachments: &[color_attachment(
                color,
                wgpu::LoadOp::Clear(wgpu::Color {
                    r: 0.03,
                    g: 0.03,
                    b: 0.035,
                    a: 1.0,
                }),
            )],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &scene.view_bind, &[]);
        for (vb, ib, bind, count) in &scene.draws {
            pass.set_bind_group(1, bind, &[]);
            pass.set_vertex_buffer(0, vb.slice(..));
            pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..*count, 0, 0..1);
        }
    }

    /// Renders one view of an uploaded scene offscreen and returns its RGBA8
    /// pixels (sRGB), row 0 at the top. The pass must use [`COLOR`].
    pub fn render(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &GpuScene,
        view_proj: Mat4,
        view: PreviewView,
        (w, h): (u32, u32),
    ) -> Result<Vec<u8>, GpuError> {
        let color = target(device, "PreviewPass::color", (w, h), COLOR, READBACK_TARGET);
        let depth = attachment_2d(device, "PreviewPass::depth", (w, h), DEPTH);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("PreviewPass::encoder"),
        });
        let (cv, dv) = (
            color.create_view(&Default::default()),
            depth.create_view(&Default::default()),
        );
        self.encode(queue, &mut encoder, scene, view_proj, view, &cv, &dv);
        queue.submit([encoder.finish()]);
        Ok(read_texture_bytes(device, queue, &color, 4)?)
    }
}

/// A sampled map of `size` texels in `format`, uploaded with `texels`.
fn map_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    label: &str,
    size: (u32, u32),
    format: wgpu::TextureFormat,
    texels: &[u8],
) -> wgpu::Texture {
    device.create_texture_with_data(
        queue,
        &wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: size.0,
                height: size.1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        texels,
    )
}

/// A 2D render target (the workspace's one helper, `aobake_shaders::gpu::texture_2d`).
pub use aobake_shaders::gpu::texture_2d as target;
