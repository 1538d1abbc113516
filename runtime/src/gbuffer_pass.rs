//! G-buffer pass (thesis §3.1.1 steps 1–2, spec §7.2–7.3) and the stencil
//! re-fill of later groups of 255 objects.
//!
//! Targets (32 bytes per sample, the WebGPU default limit): world position +
//! linear view depth (Rgba32Float; w > 0 marks covered pixels), geometric face
//! normal (Rgba16Float; the baker's receiver normal), shading normal
//! (Rgb10a2Unorm, n·½ + ½; preview lighting only) and the AO accumulator that
//! starts at A_self = 1 − baked accessibility. Depth24PlusStencil8 holds the
//! object ids (Replace). World positions are stored rather than reconstructed
//! from depth so the AO sees the same receivers at every distance.
//!
//! No `push_debug_group` here (the style guide asks for one per pass): with
//! it, lavapipe 22.3 crashed inside `vkCmdBeginDebugUtilsLabelEXT` on the
//! second frame after a resolution change; the passes keep their labels.

use aobake_shaders::gpu::{
    attachment_2d, clear_or_load, color_attachment, pipeline_layout, replace_target, texture_2d,
    wgsl_module, SAMPLED_TARGET,
};
use aobake_shaders::RUNTIME_GBUFFER;

use crate::layouts::Layouts;

/// Depth-stencil format of every level.
pub(crate) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24PlusStencil8;
const POSITION_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
const NORMAL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
const SHADING_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgb10a2Unorm;

/// The textures of one resolution level.
#[derive(Debug)]
pub(crate) struct GBufferLevel {
    pub width: u32,
    pub height: u32,
    pub position: wgpu::TextureView,
    pub normal: wgpu::TextureView,
    /// Full-resolution level only (the low level aliases `normal`).
    pub shading: wgpu::TextureView,
    pub accum: wgpu::TextureView,
    pub depth: wgpu::TextureView,
    /// Kept for tests and tools ([`crate::Runtime::gbuffer_position`]).
    pub position_texture: wgpu::Texture,
    pub normal_texture: wgpu::Texture,
}

impl GBufferLevel {
    pub(crate) fn new(
        device: &wgpu::Device,
        width: u32,
        height: u32,
        accum_format: wgpu::TextureFormat,
        full: bool,
    ) -> Self {
        let make =
            |label, format| texture_2d(device, label, (width, height), format, SAMPLED_TARGET);
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let position_texture = make("GBufferLevel::position", POSITION_FORMAT);
        let normal_texture = make("GBufferLevel::normal", NORMAL_FORMAT);
        let shading = if full {
            view(&make("GBufferLevel::shading", SHADING_FORMAT))
        } else {
            view(&normal_texture)
        };
        let depth = attachment_2d(
            device,
            "GBufferLevel::depth_stencil",
            (width, height),
            DEPTH_FORMAT,
        );
        GBufferLevel {
            width,
            height,
            position: view(&position_texture),
            normal: view(&normal_texture),
            shading,
            accum: view(&make("GBufferLevel::accum", accum_format)),
            depth: view(&depth),
            position_texture,
            normal_texture,
        }
    }
}

/// One G-buffer draw: bind groups, stencil reference, triangle count.
pub(crate) struct GBufferDraw<'a> {
    pub instance_offset: u32,
    pub mesh: &'a wgpu::BindGroup,
    pub map: &'a wgpu::BindGroup,
    pub stencil: u32,
    pub triangles: u32,
}

/// The G-buffer pipelines (full level, low level, stencil re-fill).
#[derive(Debug)]
pub(crate) struct GBufferPass {
    full: wgpu::RenderPipeline,
    low: wgpu::RenderPipeline,
    refill: wgpu::RenderPipeline,
}

fn replace_stencil() -> wgpu::StencilState {
    let face = wgpu::StencilFaceState {
        compare: wgpu::CompareFunction::Always,
        fail_op: wgpu::StencilOperation::Keep,
        depth_fail_op: wgpu::StencilOperation::Keep,
        pass_op: wgpu::StencilOperation::Replace,
    };
    wgpu::StencilState {
        front: face,
        back: face,
        read_mask: 0xff,
        write_mask: 0xff,
    }
}

impl GBufferPass {
    pub(crate) fn new(
        device: &wgpu::Device,
        layouts: &Layouts,
        accum_format: wgpu::TextureFormat,
    ) -> Self {
        let module = wgsl_module(device, "GBufferPass::module", RUNTIME_GBUFFER);
        let layout = pipeline_layout(
            device,
            "GBufferPass::layout",
            &[
                &layouts.frame,
                &layouts.instance,
                &layouts.mesh,
                &layouts.map,
            ],
        );
        let make = |label, fs: Option<(&str, &[Option<wgpu::ColorTargetState>])>, refill: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_gbuffer"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState {
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(!refill),
                    depth_compare: Some(if refill {
                        wgpu::CompareFunction::Equal
                    } else {
                        wgpu::CompareFunction::Less
                    }),
                    stencil: replace_stencil(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: fs.map(|(entry, targets)| wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let full_targets = [
            replace_target(POSITION_FORMAT),
            replace_target(NORMAL_FORMAT),
            replace_target(SHADING_FORMAT),
            replace_target(accum_format),
        ];
        let low_targets = [
            replace_target(POSITION_FORMAT),
            replace_target(NORMAL_FORMAT),
        ];
        GBufferPass {
            full: make(
                "GBufferPass::full",
                Some(("fs_gbuffer", &full_targets)),
                false,
            ),
            low: make(
                "GBufferPass::low",
                Some(("fs_gbuffer_low", &low_targets)),
                false,
            ),
            refill: make("GBufferPass::refill", None, true),
        }
    }

    fn draw_all(pass: &mut wgpu::RenderPass, instance: &wgpu::BindGroup, draws: &[GBufferDraw]) {
        for d in draws {
            pass.set_bind_group(1, instance, &[d.instance_offset]);
            pass.set_bind_group(2, d.mesh, &[]);
            pass.set_bind_group(3, d.map, &[]);
            pass.set_stencil_reference(d.stencil);
            pass.draw(0..3 * d.triangles, 0..1);
        }
    }

    #[allow(clippy::too_many_arguments)]
    /// Clears and fills one level (full: all four targets; low: position and normal).
    pub(crate) fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        level: &GBufferLevel,
        full: bool,
        frame: &wgpu::BindGroup,
        instance: &wgpu::BindGroup,
        draws: &[GBufferDraw],
        timestamps: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let clear = |view| color_attachment(view, clear_or_load(true));
        let full_views = [
            clear(&level.position),
            clear(&level.normal),
            clear(&level.shading),
            clear(&level.accum),
        ];
        let attachments = if full {
            &full_views[..]
        } else {
            &full_views[..2]
        };
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("GBufferPass::pass"),
                color_attachments: attachments,
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &level.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0),
                        store: wgpu::StoreOp::Store,
                    }),
                }),
                timestamp_writes: timestamps,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(if full { &self.full } else { &self.low });
            pass.set_bind_group(0, frame, &[]);
            Self::draw_all(&mut pass, instance, draws);
        }
    }

    /// Clears the stencil and writes the ids of one group (spec §7.3): depth
    /// compare Equal against the stored depth (`@invariant` positions give the
    /// very same depth), no colour writes. `draws` must be every instance in
    /// REVERSE G-buffer order, with id 0 for instances outside the group: the
    /// G-buffer's compare Less keeps the first of several equal-depth surfaces
    /// and Equal keeps the last, so the reversed order gives each pixel the
    /// owner it had in the G-buffer. (Re-drawing only the group with
    /// LessEqual hands contact pixels whose 24-bit depths tie to the wrong
    /// object; a test caught it.)
    pub(crate) fn encode_refill(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        level: &GBufferLevel,
        frame: &wgpu::BindGroup,
        instance: &wgpu::BindGroup,
        draws: &[GBufferDraw],
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("GBufferPass::refill"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &level.depth,
                depth_ops: None,
                stencil_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0),
                    store: wgpu::StoreOp::Store,
                }),
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.refill);
        pass.set_bind_group(0, frame, &[]);
        Self::draw_all(&mut pass, instance, draws);
    }
}
