//! The seed's occlusion pass (thesis §3.1.2 step 2, spec §6.3): one instanced
//! fullscreen triangle per occluder, additively blended into R32Float.
//!
//! Work is submitted in batches of instances so that no single submission
//! runs for long (desktop drivers reset a GPU that is busy for seconds), which
//! also gives the progress bar its steps. Occluders are uploaded in chunks no
//! larger than the device's storage-binding limit.

use aobake_shaders::{AoParams, BAKE_OCCLUSION};
use glam::Vec3;
use wgpu::util::DeviceExt;

use super::context::{finish_scope, GpuError};
use super::raster_pass::GBuffer;
use super::readback::read_r32_texture;

/// Fragment invocations per submission (instances × texels).
const FRAGMENTS_PER_SUBMIT: u64 = 1 << 27;

/// What one occlusion bake reads.
#[derive(Debug)]
pub struct OcclusionInputs<'a> {
    /// The receivers' texel G-buffer.
    pub gbuffer: &'a GBuffer,
    /// Occluder triangles, world space, front side = (p1-p0)×(p2-p0).
    pub occluders: &'a [[Vec3; 3]],
    /// Epsilons, offset and falloff distance.
    pub params: AoParams,
}

/// Pipelines and layouts of the occlusion and resolve passes, built once per device.
#[derive(Debug)]
pub struct OcclusionPass {
    occlusion: wgpu::RenderPipeline,
    resolve: wgpu::RenderPipeline,
    group0: wgpu::BindGroupLayout,
    group1: wgpu::BindGroupLayout,
}

const ACCUM_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;

impl OcclusionPass {
    /// Builds the pipelines (the device must have `FLOAT32_BLENDABLE`).
    pub fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("OcclusionPass::module"),
            source: wgpu::ShaderSource::Wgsl(BAKE_OCCLUSION.into()),
        });
        let tex = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: false },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        };
        let group0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("OcclusionPass::group0"),
            entries: &[
                tex(0),
                tex(1),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let group1 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("OcclusionPass::group1"),
            entries: &[tex(0)],
        });
        let make = |label, layouts: &[Option<&wgpu::BindGroupLayout>], fs: &str, blend| {
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: layouts,
                immediate_size: 0,
            });
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_fullscreen"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: Default::default(),
                depth_stencil: None,
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: ACCUM_FORMAT,
                        blend,
                        write_mask: wgpu::ColorWrites::RED,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let add = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        let occlusion = make(
            "OcclusionPass::occlusion",
            &[Some(&group0)],
            "fs_occlusion",
            Some(wgpu::BlendState {
                color: add,
                alpha: add,
            }),
        );
        let resolve = make(
            "OcclusionPass::resolve",
            &[Some(&group0), Some(&group1)],
            "fs_resolve",
            None,
        );
        OcclusionPass {
            occlusion,
            resolve,
            group0,
            group1,
        }
    }

    /// Runs the bake and reads back, per texel, the unclamped occlusion sum
    /// Σ sat(g_P·AO_P) (≥ 0) or −1 where no receiver covers the texel.
    /// `progress(done, total)` is called after every submitted batch of occluders.
    pub fn run(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        inputs: &OcclusionInputs,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<Vec<f32>, GpuError> {
        let (w, h) = (
            inputs.gbuffer.position.width(),
            inputs.gbuffer.position.height(),
        );
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let accum = make_target(device, "OcclusionPass::accum", w, h);
        let resolved = make_target(device, "OcclusionPass::resolved", w, h);
        let pos_view = inputs.gbuffer.position.create_view(&Default::default());
        let nrm_view = inputs.gbuffer.normal.create_view(&Default::default());
        let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("OcclusionPass::params"),
            contents: bytemuck::bytes_of(&inputs.params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let limit = device.limits().max_storage_buffer_binding_size as u64;
        let per_chunk = (limit / 48).clamp(1, u32::MAX as u64) as usize;
        let accum_view = accum.create_view(&Default::default());
        let total = inputs.occluders.len() as u64;
        let per_submit = (FRAGMENTS_PER_SUBMIT / (w as u64 * h as u64)).max(1);
        let mut done = 0u64;
        let mut first = true;
        // An empty occluder list still clears the accumulator.
        let chunks: Vec<&[[Vec3; 3]]> = if inputs.occluders.is_empty() {
            vec![&[]]
        } else {
            inputs.occluders.chunks(per_chunk).collect()
        };
        for chunk in chunks {
            let mut data: Vec<[f32; 4]> = Vec::with_capacity(chunk.len().max(1) * 3);
            for t in chunk {
                for p in t {
                    data.push([p.x, p.y, p.z, 0.0]);
                }
            }
            if data.is_empty() {
                data.push([0.0; 4]);
            }
            let tri_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("OcclusionPass::occluders"),
                contents: bytemuck::cast_slice(&data),
                usage: wgpu::BufferUsages::STORAGE,
            });
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("OcclusionPass::bind0"),
                layout: &self.group0,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&pos_view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&nrm_view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: tri_buf.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: params.as_entire_binding(),
                    },
                ],
            });
            let n = chunk.len() as u32;
            let mut start = 0u32;
            loop {
                let end = (start as u64 + per_submit).min(n as u64) as u32;
                let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("OcclusionPass::encoder"),
                });
                encoder.push_debug_group("OcclusionPass");
                {
                    let mut pass = begin(&mut encoder, &accum_view, first, "OcclusionPass::pass");
                    if end > start {
                        pass.set_pipeline(&self.occlusion);
                        pass.set_bind_group(0, &bind, &[]);
                        pass.draw(0..3, start..end);
                    }
                }
                encoder.pop_debug_group();
                first = false;
                queue.submit([encoder.finish()]);
                device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .map_err(|e| GpuError::Pass {
                        pass: "occlusion",
                        reason: e.to_string(),
                    })?;
                done += (end - start) as u64;
                progress(done, total);
                start = end;
                if start >= n {
                    break;
                }
            }
        }
        // Resolve: −1 marks uncovered texels.
        let bind0 = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("OcclusionPass::resolve_bind0"),
            layout: &self.group0,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&pos_view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&nrm_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: device
                        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                            label: Some("OcclusionPass::resolve_dummy"),
                            contents: &[0u8; 16],
                            usage: wgpu::BufferUsages::STORAGE,
                        })
                        .as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: params.as_entire_binding(),
                },
            ],
        });
        let bind1 = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("OcclusionPass::resolve_bind1"),
            layout: &self.group1,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&accum_view),
            }],
        });
        let resolved_view = resolved.create_view(&Default::default());
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("OcclusionPass::resolve_encoder"),
        });
        {
            let mut pass = begin(&mut encoder, &resolved_view, true, "OcclusionPass::resolve");
            pass.set_pipeline(&self.resolve);
            pass.set_bind_group(0, &bind0, &[]);
            pass.set_bind_group(1, &bind1, &[]);
            pass.draw(0..3, 0..1);
        }
        queue.submit([encoder.finish()]);
        finish_scope(device, oom, "occlusion (out of memory)")?;
        finish_scope(device, scope, "occlusion")?;
        read_r32_texture(device, queue, &resolved)
    }
}

fn make_target(device: &wgpu::Device, label: &'static str, w: u32, h: u32) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: ACCUM_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

fn begin<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    view: &wgpu::TextureView,
    clear: bool,
    label: &'static str,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: if clear {
                    wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)
                } else {
                    wgpu::LoadOp::Load
                },
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}
