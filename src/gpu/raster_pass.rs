//! Texture-space G-buffer pass (spec §6.2): world position, face normal, coverage per texel.

use aobake_shaders::gpu::{
    clear_or_load, color_attachment, pipeline_layout, replace_target, texture_2d, wgsl_module,
};
use aobake_shaders::BAKE_RASTER;

use crate::stages::gbuffer::{TexelBuffer, UvTriangle};

/// Format of both G-buffer targets.
pub(super) const GBUFFER_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// The G-buffer of one bake: two Rgba32Float textures, w = 1 where covered.
#[derive(Debug)]
pub struct GBuffer {
    /// World position (xyz) and coverage (w).
    pub position: wgpu::Texture,
    /// Unit face normal (xyz) and coverage (w).
    pub normal: wgpu::Texture,
}

fn gbuffer_texture(
    device: &wgpu::Device,
    label: &'static str,
    size: u32,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    let usage = usage | wgpu::TextureUsages::TEXTURE_BINDING;
    texture_2d(device, label, (size, size), GBUFFER_FORMAT, usage)
}

impl GBuffer {
    /// Uploads a CPU-rasterised texel buffer (square), so both backends can be
    /// fed the very same receivers (GPU-vs-CPU tests of the occlusion pass alone).
    pub fn from_texels(device: &wgpu::Device, queue: &wgpu::Queue, texels: &TexelBuffer) -> Self {
        assert_eq!(texels.width, texels.height, "bake maps are square");
        let size = texels.width as u32;
        let upload = |label, data: Vec<[f32; 4]>| {
            let t = gbuffer_texture(device, label, size, wgpu::TextureUsages::COPY_DST);
            queue.write_texture(
                t.as_image_copy(),
                bytemuck::cast_slice(&data),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(size * 16),
                    rows_per_image: Some(size),
                },
                t.size(),
            );
            t
        };
        let w = |k: usize| if texels.covered[k] { 1.0 } else { 0.0 };
        let pos = (0..texels.covered.len())
            .map(|k| texels.position[k].extend(w(k)).to_array())
            .collect();
        let nrm = (0..texels.covered.len())
            .map(|k| texels.normal[k].extend(w(k)).to_array())
            .collect();
        GBuffer {
            position: upload("GBuffer::position_upload", pos),
            normal: upload("GBuffer::normal_upload", nrm),
        }
    }
}

/// Pipeline of the G-buffer pass, built once per device.
#[derive(Debug)]
pub struct RasterPass {
    pipeline: wgpu::RenderPipeline,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct RasterVertex {
    // keep in sync with RasterIn in bake_raster.wgsl
    uv: [f32; 2],
    world: [f32; 3],
    normal: [f32; 3],
}

impl RasterPass {
    /// Builds the pipeline.
    pub fn new(device: &wgpu::Device) -> Self {
        let module = wgsl_module(device, "RasterPass::module", BAKE_RASTER);
        let layout = pipeline_layout(device, "RasterPass::layout", &[]);
        let target = replace_target(GBUFFER_FORMAT);
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("RasterPass::pipeline"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_raster"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<RasterVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x3, 2 => Float32x3],
                })],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_raster"),
                compilation_options: Default::default(),
                targets: &[target.clone(), target],
            }),
            multiview_mask: None,
            cache: None,
        });
        RasterPass { pipeline }
    }

    /// Creates the G-buffer textures and records the pass that fills them.
    pub fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        size: u32,
        triangles: &[UvTriangle],
    ) -> GBuffer {
        let make =
            |label| gbuffer_texture(device, label, size, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let gbuffer = GBuffer {
            position: make("GBuffer::position"),
            normal: make("GBuffer::normal"),
        };
        let mut vertices = Vec::with_capacity(triangles.len() * 3);
        for t in triangles {
            let n = (t.world[1] - t.world[0])
                .cross(t.world[2] - t.world[0])
                .normalize_or_zero();
            if n == glam::Vec3::ZERO {
                continue;
            }
            for k in 0..3 {
                vertices.push(RasterVertex {
                    uv: t.uv[k].to_array(),
                    world: t.world[k].to_array(),
                    normal: n.to_array(),
                });
            }
        }
        let vbuf = aobake_shaders::gpu::buffer_init(
            device,
            &wgpu::util::BufferInitDescriptor {
                label: Some("RasterPass::vertices"),
                contents: bytemuck::cast_slice(&vertices),
                usage: wgpu::BufferUsages::VERTEX,
            },
        );
        let pos_view = gbuffer.position.create_view(&Default::default());
        let nrm_view = gbuffer.normal.create_view(&Default::default());
        let attachment = |view| color_attachment(view, clear_or_load(true));
        encoder.push_debug_group("RasterPass");
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("RasterPass::pass"),
                color_attachments: &[attachment(&pos_view), attachment(&nrm_view)],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if !vertices.is_empty() {
                pass.set_pipeline(&self.pipeline);
                pass.set_vertex_buffer(0, vbuf.slice(..));
                pass.draw(0..vertices.len() as u32, 0..1);
            }
        }
        encoder.pop_debug_group();
        gbuffer
    }
}
