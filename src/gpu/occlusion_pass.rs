//! The seed's occlusion pass (thesis §3.1.2 step 2, spec §6.3): one instanced
//! quad per (occluder, tile) pair of the cull plan, additively blended into
//! R32Float. With `CullMode::None` the plan has one tile, the whole map: one
//! fullscreen quad per occluder, exactly the seed's method.
//!
//! A coverage prepass writes stencil 1 on covered texels and the occlusion
//! pipeline tests stencil Equal 1, so the uncovered texels of a tile quad are
//! rejected before the fragment shader: the shader runs on covered texels only.
//!
//! This file holds what is built once per device (pipelines and layouts, the
//! rerun `Renderer` half) and [`OcclusionPass::run`], the convenience that
//! drives a whole bake; the per-bake state, its encoding and its readback
//! (the `DrawData` half) are in `occlusion_bake.rs`.

use aobake_shaders::gpu::{
    pipeline_layout, storage_entry, texture_entry, unfilterable_float, uniform_entry, wgsl_module,
};
use aobake_shaders::{AoParams, Falloff, BAKE_OCCLUSION};
use glam::Vec3;

use super::context::{finish_scope, GpuError};
use super::occlusion_bake::{ACCUM_FORMAT, COVERAGE_FORMAT, RESOLVED_FORMAT};
use super::raster_pass::GBuffer;
use crate::stages::plan::CullPlan;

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
    /// Which per-occluder term to sum.
    pub falloff: Falloff,
}

/// Pipelines and layouts of the occlusion and resolve passes, built once per device.
#[derive(Debug)]
pub struct OcclusionPass {
    pub(super) coverage: wgpu::RenderPipeline,
    pub(super) occlusion: wgpu::RenderPipeline,
    pub(super) occlusion_hardcut: wgpu::RenderPipeline,
    pub(super) resolve: wgpu::RenderPipeline,
    pub(super) group0: wgpu::BindGroupLayout,
    /// At most this many occluder triangles per storage binding (None: the device limit).
    pub(super) chunk_triangles: Option<usize>,
    pub(super) group1: wgpu::BindGroupLayout,
    /// Tests: destroy the device after this many batches of a run (a
    /// simulated device loss, as a driver reset would cause).
    pub(super) lose_device_after: Option<usize>,
}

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
        let module = wgsl_module(device, "OcclusionPass::module", BAKE_OCCLUSION);
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let tex = |binding| texture_entry(binding, fragment, unfilterable_float());
        let group0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("OcclusionPass::group0"),
            entries: &[
                tex(0),
                tex(1),
                storage_entry(2, fragment),
                uniform_entry(3, fragment, false),
                uniform_entry(4, wgpu::ShaderStages::VERTEX, false),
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
                    layouts: &[&wgpu::BindGroupLayout],
                    vs: &str,
                    buffers: &[Option<wgpu::VertexBufferLayout>],
                    fs: &str,
                    targets: &[Option<wgpu::ColorTargetState>],
                    depth_stencil: Option<wgpu::DepthStencilState>| {
            let layout = pipeline_layout(device, label, layouts);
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
        let occlusion_with = |label, fs| {
            make(
                label,
                &[&group0],
                "vs_tile",
                &pair_layout,
                fs,
                &[
                    target(ACCUM_FORMAT, Some(add)),
                    target(ACCUM_FORMAT, Some(largest)),
                ],
                Some(coverage_stencil(
                    wgpu::CompareFunction::Equal,
                    wgpu::StencilOperation::Keep,
                    false,
                )),
            )
        };
        let occlusion = occlusion_with("OcclusionPass::occlusion", "fs_occlusion");
        let occlusion_hardcut =
            occlusion_with("OcclusionPass::occlusion_hardcut", "fs_occlusion_hardcut");
        let coverage = make(
            "OcclusionPass::coverage",
            &[&group0],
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
            &[&group0, &group1],
            "vs_fullscreen",
            &[],
            "fs_resolve",
            &[target(RESOLVED_FORMAT, None)],
            None,
        );
        OcclusionPass {
            coverage,
            occlusion,
            occlusion_hardcut,
            resolve,
            group0,
            group1,
            chunk_triangles: None,
            lose_device_after: None,
        }
    }

    /// Destroys the device after `batches` batches of every run: tests use it
    /// to simulate a device lost mid-bake (`wgpu::Device::destroy` makes the
    /// device lost, as a driver reset does).
    pub fn with_device_loss_after(mut self, batches: usize) -> Self {
        self.lose_device_after = Some(batches);
        self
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
    ///
    /// The convenience over [`OcclusionPass::prepare`], [`OcclusionPass::encode_batch`],
    /// [`OcclusionPass::encode_resolve`] and [`super::OcclusionBake::read_back`]:
    /// one submission and wait per batch, so that no single submission runs
    /// for long (desktop drivers reset a GPU that is busy for seconds), which
    /// also gives the progress bar its steps; it stops early on Ctrl-C.
    pub fn run(
        &self,
        ctx: &super::GpuContext,
        inputs: &OcclusionInputs,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<TexelSums, GpuError> {
        let (device, queue) = (&ctx.device, &ctx.queue);
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let mut bake = self.prepare(device, inputs);
        let total = inputs.occluders.len() as u64;
        let mut longest = std::time::Duration::ZERO;
        for k in 0..bake.batches().len() {
            if self.lose_device_after == Some(k) {
                device.destroy();
            }
            // A lost device's buffers cannot be mapped (wgpu panics in
            // `create_buffer_init`): stop before the next batch makes any.
            ctx.check()?;
            let started = std::time::Instant::now();
            let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("OcclusionPass::encoder"),
            });
            let done = self.encode_batch(device, &mut encoder, &mut bake, k);
            queue.submit([encoder.finish()]);
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| GpuError::Pass {
                    pass: "occlusion",
                    reason: e.to_string(),
                })?;
            ctx.check()?;
            longest = longest.max(started.elapsed());
            progress(done, total);
            if crate::cancel::requested() {
                break;
            }
        }
        log::debug!(
            "occlusion pass: {} batches, longest submission {:.1} ms",
            bake.batches().len(),
            longest.as_secs_f64() * 1e3
        );
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("OcclusionPass::resolve_encoder"),
        });
        self.encode_resolve(device, &mut encoder, &mut bake);
        queue.submit([encoder.finish()]);
        finish_scope(device, oom, "occlusion (out of memory)")?;
        finish_scope(device, scope, "occlusion")?;
        bake.read_back(device)
    }
}
