//! The seed's occlusion pass (thesis §3.1.2 step 2, spec §6.3): one instanced
//! quad per (occluder, tile) pair of the cull plan, additively blended into
//! R32Float. With `CullMode::None` the plan has one tile, the whole map: one
//! fullscreen quad per occluder, exactly the seed's method.
//!
//! A coverage prepass writes stencil 1 on covered texels and the occlusion
//! pipeline tests stencil Equal 1, so the uncovered texels of a tile quad are
//! rejected before the fragment shader: the shader runs on covered texels only.
//!
//! Work is submitted in batches of instances so that no single submission
//! runs for long (desktop drivers reset a GPU that is busy for seconds), which
//! also gives the progress bar its steps.

use aobake_shaders::{AoParams, BAKE_OCCLUSION};
use glam::Vec3;
use wgpu::util::DeviceExt;

use super::context::{finish_scope, GpuError};
use super::raster_pass::GBuffer;
use super::readback::read_texture;
use crate::stages::plan::CullPlan;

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
    /// Which occluders to draw over which tiles.
    pub plan: &'a CullPlan,
}

/// keep in sync with TileGrid in bake_occlusion.wgsl
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct TileGrid {
    tile: u32,
    tiles_per_row: u32,
    size: u32,
    pad: u32,
}

/// Pipelines and layouts of the occlusion and resolve passes, built once per device.
#[derive(Debug)]
pub struct OcclusionPass {
    coverage: wgpu::RenderPipeline,
    occlusion: wgpu::RenderPipeline,
    resolve: wgpu::RenderPipeline,
    group0: wgpu::BindGroupLayout,
    /// At most this many occluder triangles per storage binding (None: the device limit).
    chunk_triangles: Option<usize>,
    group1: wgpu::BindGroupLayout,
}

const ACCUM_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
const RESOLVED_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Float;
/// Coverage mask of the occlusion pass: 1 on covered texels.
const COVERAGE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Stencil8;

/// Stencil state: `compare` and `pass` on both faces, full masks for `write`.
fn coverage_stencil(
    compare: wgpu::CompareFunction,
    pass_op: wgpu::StencilOperation,
    write: bool,
) -> wgpu::DepthStencilState {
    let face = wgpu::StencilFaceState {
        compare,
        fail_op: wgpu::StencilOperation::Keep,
        depth_fail_op: wgpu::StencilOperation::Keep,
        pass_op,
    };
    wgpu::DepthStencilState {
        format: COVERAGE_FORMAT,
        depth_write_enabled: None,
        depth_compare: None,
        stencil: wgpu::StencilState {
            front: face,
            back: face,
            read_mask: 0xff,
            write_mask: if write { 0xff } else { 0 },
        },
        bias: Default::default(),
    }
}

/// Per-texel results of the occlusion pass.
#[derive(Clone, Debug, PartialEq)]
pub struct TexelSums {
    /// Unclamped Σ sat(g_P·AO_P), or −1 where no receiver covers the texel.
    pub sum: Vec<f32>,
    /// Largest single term (0 where uncovered): a lower bound of the occluders' union.
    pub max: Vec<f32>,
    /// Pairs whose term was non-zero (the CPU backend counts them; None on the GPU).
    pub useful_pairs: Option<u64>,
    /// Pairs that passed the CPU backend's per-texel early out and were
    /// evaluated in full (None on the GPU, which evaluates every planned pair).
    pub evaluated_pairs: Option<u64>,
}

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
                wgpu::BindGroupLayoutEntry {
                    binding: 4,
                    visibility: wgpu::ShaderStages::VERTEX,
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
            entries: &[tex(0), tex(1)],
        });
        let pair_layout = [Some(wgpu::VertexBufferLayout {
            array_stride: 12,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &wgpu::vertex_attr_array![0 => Uint32x3],
        })];
        let make = |label,
                    layouts: &[Option<&wgpu::BindGroupLayout>],
                    vs: &str,
                    buffers: &[Option<wgpu::VertexBufferLayout>],
                    fs: &str,
                    targets: &[Option<wgpu::ColorTargetState>],
                    depth_stencil: Option<wgpu::DepthStencilState>| {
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
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: Default::default(),
                depth_stencil,
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets,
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
        let largest = wgpu::BlendComponent {
            operation: wgpu::BlendOperation::Max,
            ..add
        };
        let target = |format, c: Option<wgpu::BlendComponent>| {
            Some(wgpu::ColorTargetState {
                format,
                blend: c.map(|c| wgpu::BlendState { color: c, alpha: c }),
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        let occlusion = make(
            "OcclusionPass::occlusion",
            &[Some(&group0)],
            "vs_tile",
            &pair_layout,
            "fs_occlusion",
            &[
                target(ACCUM_FORMAT, Some(add)),
                target(ACCUM_FORMAT, Some(largest)),
            ],
            Some(coverage_stencil(
                wgpu::CompareFunction::Equal,
                wgpu::StencilOperation::Keep,
                false,
            )),
        );
        let coverage = make(
            "OcclusionPass::coverage",
            &[Some(&group0)],
            "vs_fullscreen",
            &[],
            "fs_coverage",
            &[],
            Some(coverage_stencil(
                wgpu::CompareFunction::Always,
                wgpu::StencilOperation::Replace,
                true,
            )),
        );
        let resolve = make(
            "OcclusionPass::resolve",
            &[Some(&group0), Some(&group1)],
            "vs_fullscreen",
            &[],
            "fs_resolve",
            &[target(RESOLVED_FORMAT, None)],
            None,
        );
        OcclusionPass {
            coverage,
            occlusion,
            resolve,
            group0,
            group1,
            chunk_triangles: None,
        }
    }

    /// Limits each storage binding to `triangles` occluders (the device's own
    /// limit still applies): tests use it to exercise chunking on small scenes.
    pub fn with_chunk_limit(mut self, triangles: usize) -> Self {
        self.chunk_triangles = Some(triangles.max(1));
        self
    }

    /// Runs the bake and reads back, per texel, the unclamped occlusion sum
    /// Σ sat(g_P·AO_P) (≥ 0, or −1 where no receiver covers the texel) and the largest term.
    /// `progress(done, total)` is called after every submitted batch of occluders.
    pub fn run(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        inputs: &OcclusionInputs,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<TexelSums, GpuError> {
        let (w, h) = (
            inputs.gbuffer.position.width(),
            inputs.gbuffer.position.height(),
        );
        // Occluders go to the GPU in chunks that fit one storage binding (and
        // `chunk_triangles`, for tests) and end on group boundaries;
        // pairs are sorted by group, so each chunk's pairs are one contiguous
        // range, uploaded batch by batch.
        let limit = device.limits().max_storage_buffer_binding_size as u64;
        let chunk = ((limit / 48) as usize)
            .min(self.chunk_triangles.unwrap_or(usize::MAX))
            .max(1);
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let accum = make_target(device, "OcclusionPass::accum", w, h, ACCUM_FORMAT);
        let accum_max = make_target(device, "OcclusionPass::accum_max", w, h, ACCUM_FORMAT);
        let resolved = make_target(device, "OcclusionPass::resolved", w, h, RESOLVED_FORMAT);
        let stencil = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("OcclusionPass::coverage"),
            size: accum.size(),
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COVERAGE_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let stencil_view = stencil.create_view(&Default::default());
        let pos_view = inputs.gbuffer.position.create_view(&Default::default());
        let nrm_view = inputs.gbuffer.normal.create_view(&Default::default());
        let uniform = |label, bytes: &[u8]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::UNIFORM,
            })
        };
        let params = uniform("OcclusionPass::params", bytemuck::bytes_of(&inputs.params));
        let plan = inputs.plan;
        let grid = uniform(
            "OcclusionPass::grid",
            bytemuck::bytes_of(&TileGrid {
                tile: plan.tile,
                tiles_per_row: plan.tiles_per_row,
                size: w,
                pad: 0,
            }),
        );
        let bind0_for = |tris: &[[Vec3; 3]]| {
            let mut data: Vec<[f32; 4]> = Vec::with_capacity(tris.len() * 3 + 3);
            for t in tris {
                for p in t {
                    data.push([p.x, p.y, p.z, 0.0]);
                }
            }
            data.resize(data.len().max(3), [0.0; 4]);
            let tri_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("OcclusionPass::occluders"),
                contents: bytemuck::cast_slice(&data),
                usage: wgpu::BufferUsages::STORAGE,
            });
            device.create_bind_group(&wgpu::BindGroupDescriptor {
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
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: grid.as_entire_binding(),
                    },
                ],
            })
        };
        let accum_view = accum.create_view(&Default::default());
        let max_view = accum_max.create_view(&Default::default());
        // Batches: about FRAGMENTS_PER_SUBMIT fragments each; progress counts occluders done.
        let per_submit =
            (FRAGMENTS_PER_SUBMIT / (plan.tile as u64 * plan.tile as u64)).max(1) as usize;
        let total = inputs.occluders.len() as u64;
        let mut first = true;
        let mut bind0 = None;
        let bounds = chunk_bounds(&plan.groups, chunk);
        let chunks = bounds.len() - 1;
        'chunks: for c in 0..chunks {
            let (c0, c1) = (bounds[c] as usize, bounds[c + 1] as usize);
            let lo = plan.pairs.partition_point(|p| (p[0] as usize) < c0);
            let hi = plan.pairs.partition_point(|p| (p[0] as usize) < c1);
            if lo == hi && !(first && c + 1 == chunks) {
                continue;
            }
            let bind = bind0_for(&inputs.occluders[c0..c1]);
            let mut start = lo;
            loop {
                let end = (start + per_submit).min(hi);
                // This batch's pairs, with occluder indices relative to the chunk.
                let rebased: Vec<[u32; 3]> = plan.pairs[start..end]
                    .iter()
                    .map(|p| [p[0] - c0 as u32, p[1], p[2]])
                    .collect();
                let rebased = if rebased.is_empty() {
                    vec![[0, 0, 0]]
                } else {
                    rebased
                };
                let pair_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("OcclusionPass::pairs"),
                    contents: bytemuck::cast_slice(&rebased),
                    usage: wgpu::BufferUsages::VERTEX,
                });
                let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("OcclusionPass::encoder"),
                });
                encoder.push_debug_group("OcclusionPass");
                if first {
                    let mut pass = begin(
                        &mut encoder,
                        &[],
                        true,
                        Some(&stencil_view),
                        "OcclusionPass::coverage",
                    );
                    pass.set_pipeline(&self.coverage);
                    pass.set_bind_group(0, &bind, &[]);
                    pass.set_stencil_reference(1);
                    pass.draw(0..3, 0..1);
                }
                {
                    let mut pass = begin(
                        &mut encoder,
                        &[&accum_view, &max_view],
                        first,
                        Some(&stencil_view),
                        "OcclusionPass::pass",
                    );
                    if end > start {
                        pass.set_pipeline(&self.occlusion);
                        pass.set_stencil_reference(1);
                        pass.set_bind_group(0, &bind, &[]);
                        pass.set_vertex_buffer(0, pair_buf.slice(..));
                        pass.draw(0..6, 0..(end - start) as u32);
                    }
                }
                first = false;
                encoder.pop_debug_group();
                queue.submit([encoder.finish()]);
                device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .map_err(|e| GpuError::Pass {
                        pass: "occlusion",
                        reason: e.to_string(),
                    })?;
                let done = if end == plan.pairs.len() {
                    total
                } else {
                    plan.pairs[end][0] as u64
                };
                progress(done, total);
                start = end;
                if crate::cancel::requested() {
                    bind0 = Some(bind);
                    break 'chunks;
                }
                if start >= hi {
                    break;
                }
            }
            bind0 = Some(bind);
        }
        let bind0 = bind0.unwrap_or_else(|| bind0_for(&[]));
        // Resolve: −1 marks uncovered texels.
        let bind1 = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("OcclusionPass::resolve_bind1"),
            layout: &self.group1,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&accum_view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&max_view),
                },
            ],
        });
        let resolved_view = resolved.create_view(&Default::default());
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("OcclusionPass::resolve_encoder"),
        });
        {
            let mut pass = begin(
                &mut encoder,
                &[&resolved_view],
                true,
                None,
                "OcclusionPass::resolve",
            );
            pass.set_pipeline(&self.resolve);
            pass.set_bind_group(0, &bind0, &[]);
            pass.set_bind_group(1, &bind1, &[]);
            pass.draw(0..3, 0..1);
        }
        queue.submit([encoder.finish()]);
        finish_scope(device, oom, "occlusion (out of memory)")?;
        finish_scope(device, scope, "occlusion")?;
        let packed = read_texture(device, queue, &resolved, 8)?;
        Ok(TexelSums {
            sum: packed.iter().step_by(2).copied().collect(),
            max: packed.iter().skip(1).step_by(2).copied().collect(),
            useful_pairs: None,
            evaluated_pairs: None,
        })
    }
}

/// Occluder ranges of at most `chunk` triangles that start and end on group
/// boundaries (a group is never split; one longer than `chunk` is a chunk of
/// its own), as ascending boundaries from 0 to the occluder count; at least one
/// chunk even without occluders.
fn chunk_bounds(groups: &[u32], chunk: usize) -> Vec<u32> {
    let end = *groups.last().unwrap_or(&0);
    let mut out = vec![0u32];
    for g in groups.windows(2) {
        let start = *out.last().unwrap();
        if g[0] > start && (g[1] - start) as usize > chunk {
            out.push(g[0]);
        }
    }
    if end > *out.last().unwrap() || out.len() == 1 {
        out.push(end);
    }
    out
}

fn make_target(
    device: &wgpu::Device,
    label: &'static str,
    w: u32,
    h: u32,
    format: wgpu::TextureFormat,
) -> wgpu::Texture {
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
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

/// A render pass over `views` (cleared to 0 when `clear`, else loaded) and,
/// when given, the coverage stencil (cleared to 0 when there are no colour
/// views, the coverage prepass; else loaded and kept read-only).
fn begin<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    views: &[&wgpu::TextureView],
    clear: bool,
    stencil: Option<&wgpu::TextureView>,
    label: &'static str,
) -> wgpu::RenderPass<'e> {
    let attachments: Vec<Option<wgpu::RenderPassColorAttachment>> = views
        .iter()
        .map(|view| {
            Some(wgpu::RenderPassColorAttachment {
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
            })
        })
        .collect();
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &attachments,
        depth_stencil_attachment: stencil.map(|view| wgpu::RenderPassDepthStencilAttachment {
            view,
            depth_ops: None,
            stencil_ops: Some(wgpu::Operations {
                load: if views.is_empty() {
                    wgpu::LoadOp::Clear(0)
                } else {
                    wgpu::LoadOp::Load
                },
                store: wgpu::StoreOp::Store,
            }),
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

#[cfg(test)]
mod tests {
    use super::chunk_bounds;

    #[test]
    fn chunks_end_on_group_boundaries() {
        assert_eq!(chunk_bounds(&[0], 10), vec![0, 0]);
        assert_eq!(chunk_bounds(&[0, 2, 4, 5], 10), vec![0, 5]);
        assert_eq!(chunk_bounds(&[0, 2, 4, 5], 3), vec![0, 2, 5]);
        assert_eq!(chunk_bounds(&[0, 2, 4, 5], 4), vec![0, 4, 5]);
        // A group longer than the limit is a chunk of its own.
        assert_eq!(chunk_bounds(&[0, 1, 9, 10], 3), vec![0, 1, 9, 10]);
    }
}
