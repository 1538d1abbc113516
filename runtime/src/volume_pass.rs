//! Inter-object AOV pass (thesis §3.1.1 step 3, §3.1.3, §3.8; spec §7.3–7.5).
//!
//! Raster state (spec §7.4 option B): back faces only (cull front), depth
//! compare GreaterEqual against the G-buffer depth, depth and stencil
//! attachment read-only, additive blend into the AO accumulator. A pixel is
//! shaded iff the scene surface is in front of the volume's back face, which
//! also covers a camera inside the volume and volumes crossing the near plane
//! without special code. Far plane: the runtime's cameras use an infinite far
//! plane, and `unclipped_depth` is enabled when the device has
//! `DEPTH_CLIP_CONTROL` (depth is then clamped, not clipped, so back faces
//! beyond a finite far plane still pass GreaterEqual).
//!
//! Stencil: compare NotEqual against the volume's own object id (write mask 0)
//! skips pixels whose occlusion by this object is baked; dynamic objects and
//! the live reference use compare Always.

use aobake_shaders::gpu::{clear_or_load, color_attachment, pipeline_layout, wgsl_module};
use aobake_shaders::{Falloff, RUNTIME_VOLUME};

use crate::gbuffer_pass::{GBufferLevel, DEPTH_FORMAT};
use crate::layouts::Layouts;
use crate::volumes::VolumeVertex;

/// How one instance's volumes are drawn.
pub(crate) enum VolumeGeometry<'a> {
    /// Object-space prisms and the shared index pattern.
    Precomputed {
        vertices: &'a wgpu::Buffer,
        indices: &'a wgpu::Buffer,
    },
    /// Rebuilt in the vertex shader.
    Pulled,
}

/// One instance's volume draw.
pub(crate) struct VolumeDraw<'a> {
    pub instance_offset: u32,
    pub mesh: &'a wgpu::BindGroup,
    pub geometry: VolumeGeometry<'a>,
    /// `Some(id)`: compare NotEqual against id; `None`: compare Always.
    pub cull_id: Option<u32>,
    pub triangles: u32,
}

/// The volume pipelines: {precomputed, pulled} × {NotEqual, Always}, for AO
/// or for the overdraw count.
#[derive(Debug)]
pub(crate) struct VolumePass {
    /// Indexed by [`VolumePass::index`].
    pipelines: Vec<wgpu::RenderPipeline>,
    /// Whether `unclipped_depth` is on.
    pub unclipped_depth: bool,
}

impl VolumePass {
    pub(crate) fn new(
        device: &wgpu::Device,
        layouts: &Layouts,
        accum_format: wgpu::TextureFormat,
        falloff: Falloff,
    ) -> Self {
        let early_tests = device
            .features()
            .contains(wgpu::Features::SHADER_EARLY_DEPTH_TEST);
        let source: std::borrow::Cow<str> = if early_tests {
            RUNTIME_VOLUME.into()
        } else {
            RUNTIME_VOLUME
                .replace("@early_depth_test(force)", "")
                .into()
        };
        let module = wgsl_module(device, "VolumePass::module", source);
        let layout = pipeline_layout(
            device,
            "VolumePass::layout",
            &[&layouts.volume_frame, &layouts.instance, &layouts.mesh],
        );
        let unclipped_depth = device
            .features()
            .contains(wgpu::Features::DEPTH_CLIP_CONTROL);
        let add = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        let targets = [Some(wgpu::ColorTargetState {
            format: accum_format,
            blend: Some(wgpu::BlendState {
                color: add,
                alpha: add,
            }),
            write_mask: wgpu::ColorWrites::ALL,
        })];
        let vertex_layout = [Some(wgpu::VertexBufferLayout {
            array_stride: size_of::<VolumeVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Uint32],
        })];
        let hard_cut = if falloff == Falloff::HardCut {
            1.0
        } else {
            0.0
        };
        let constants = [("hard_cut", hard_cut)];
        let mut pipelines = Vec::new();
        for overdraw in [false, true] {
            for pulled in [false, true] {
                for culled in [false, true] {
                    let face = wgpu::StencilFaceState {
                        compare: if culled {
                            wgpu::CompareFunction::NotEqual
                        } else {
                            wgpu::CompareFunction::Always
                        },
                        fail_op: wgpu::StencilOperation::Keep,
                        depth_fail_op: wgpu::StencilOperation::Keep,
                        pass_op: wgpu::StencilOperation::Keep,
                    };
                    pipelines.push(device.create_render_pipeline(
                        &wgpu::RenderPipelineDescriptor {
                            label: Some("VolumePass::pipeline"),
                            layout: Some(&layout),
                            vertex: wgpu::VertexState {
                                module: &module,
                                entry_point: Some(if pulled {
                                    "vs_volume_pulled"
                                } else {
                                    "vs_volume_precomputed"
                                }),
                                compilation_options: Default::default(),
                                buffers: if pulled { &[] } else { &vertex_layout },
                            },
                            primitive: wgpu::PrimitiveState {
                                cull_mode: Some(wgpu::Face::Front),
                                front_face: wgpu::FrontFace::Ccw,
                                unclipped_depth,
                                ..Default::default()
                            },
                            depth_stencil: Some(wgpu::DepthStencilState {
                                format: DEPTH_FORMAT,
                                depth_write_enabled: Some(false),
                                depth_compare: Some(wgpu::CompareFunction::GreaterEqual),
                                stencil: wgpu::StencilState {
                                    front: face,
                                    back: face,
                                    read_mask: 0xff,
                                    write_mask: 0,
                                },
                                bias: Default::default(),
                            }),
                            multisample: Default::default(),
                            fragment: Some(wgpu::FragmentState {
                                module: &module,
                                entry_point: Some(if overdraw {
                                    "fs_overdraw"
                                } else {
                                    "fs_volume"
                                }),
                                compilation_options: wgpu::PipelineCompilationOptions {
                                    constants: &constants,
                                    ..Default::default()
                                },
                                targets: &targets,
                            }),
                            multiview_mask: None,
                            cache: None,
                        },
                    ));
                }
            }
        }
        VolumePass {
            pipelines,
            unclipped_depth,
        }
    }

    fn index(overdraw: bool, pulled: bool, culled: bool) -> usize {
        (overdraw as usize) * 4 + (pulled as usize) * 2 + culled as usize
    }

    /// One render pass over `level` drawing `draws`; `clear` clears the
    /// accumulator first (low-resolution level), else it is loaded.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        level: &GBufferLevel,
        clear: bool,
        overdraw: bool,
        frame: &wgpu::BindGroup,
        instance: &wgpu::BindGroup,
        draws: &[VolumeDraw],
        statistics: Option<(Option<&wgpu::QuerySet>, &wgpu::QuerySet, u32)>,
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("VolumePass::pass"),
            color_attachments: &[color_attachment(&level.accum, clear_or_load(clear))],
            // Read-only depth and stencil (spec §7.3).
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &level.depth,
                depth_ops: None,
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: statistics.map(|s| s.1),
            multiview_mask: None,
        });
        if let Some((pipeline_stats, _, index)) = statistics {
            if let Some(set) = pipeline_stats {
                pass.begin_pipeline_statistics_query(set, index);
            }
            pass.begin_occlusion_query(index);
        }
        pass.set_bind_group(0, frame, &[]);
        for d in draws {
            let pulled = matches!(d.geometry, VolumeGeometry::Pulled);
            pass.set_pipeline(&self.pipelines[Self::index(overdraw, pulled, d.cull_id.is_some())]);
            pass.set_stencil_reference(d.cull_id.unwrap_or(0));
            pass.set_bind_group(1, instance, &[d.instance_offset]);
            pass.set_bind_group(2, d.mesh, &[]);
            match d.geometry {
                VolumeGeometry::Precomputed { vertices, indices } => {
                    pass.set_vertex_buffer(0, vertices.slice(..));
                    pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..24 * d.triangles, 0, 0..1);
                }
                VolumeGeometry::Pulled => pass.draw(0..24, 0..d.triangles),
            }
        }
        if let Some((pipeline_stats, _, _)) = statistics {
            if pipeline_stats.is_some() {
                pass.end_pipeline_statistics_query();
            }
            pass.end_occlusion_query();
        }
    }
}
