//! Composite pass (thesis §3.1.1 step 2, §3.3; spec §7.2, §7.6): accessibility
//! 1 − sat(A_self + A_inter) with A_inter joint-bilateral upsampled when the
//! AOV ran at reduced resolution, and the lit preview.

use aobake_shaders::gpu::{
    bind_group, color_attachment, pipeline_layout, replace_target, wgsl_module,
};
use aobake_shaders::RUNTIME_COMPOSITE;

use crate::gbuffer_pass::GBufferLevel;
use crate::layouts::Layouts;

/// Format of the caller's accessibility target.
pub const AO_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;

/// The composite pipeline.
#[derive(Debug)]
pub(crate) struct CompositePass {
    pipeline: wgpu::RenderPipeline,
}

impl CompositePass {
    pub(crate) fn new(
        device: &wgpu::Device,
        layouts: &Layouts,
        color_format: wgpu::TextureFormat,
    ) -> Self {
        let module = wgsl_module(device, "CompositePass::module", RUNTIME_COMPOSITE);
        let layout = pipeline_layout(device, "CompositePass::layout", &[&layouts.composite]);
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("CompositePass::pipeline"),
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
                entry_point: Some("fs_composite"),
                compilation_options: Default::default(),
                targets: &[replace_target(AO_FORMAT), replace_target(color_format)],
            }),
            multiview_mask: None,
            cache: None,
        });
        CompositePass { pipeline }
    }

    /// The bind group over the full level and the low level (or the full
    /// level again when the AOV ran at full resolution).
    pub(crate) fn bind_group(
        device: &wgpu::Device,
        layouts: &Layouts,
        frame: &wgpu::Buffer,
        full: &GBufferLevel,
        low: &GBufferLevel,
    ) -> wgpu::BindGroup {
        let views = [
            &full.position,
            &full.normal,
            &full.shading,
            &full.accum,
            &low.position,
            &low.normal,
            &low.accum,
        ];
        let mut resources = vec![frame.as_entire_binding()];
        resources.extend(views.map(wgpu::BindingResource::TextureView));
        bind_group(
            device,
            "CompositePass::bind_group",
            &layouts.composite,
            &resources,
        )
    }

    pub(crate) fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        bind_group: &wgpu::BindGroup,
        ao: &wgpu::TextureView,
        color: &wgpu::TextureView,
        timestamps: Option<wgpu::RenderPassTimestampWrites>,
    ) {
        let attachment = |view| color_attachment(view, wgpu::LoadOp::Clear(wgpu::Color::BLACK));
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("CompositePass::pass"),
            color_attachments: &[attachment(ao), attachment(color)],
            depth_stencil_attachment: None,
            timestamp_writes: timestamps,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}
