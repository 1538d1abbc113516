//! Evaluation backends: the GPU passes or the CPU reference, and the ray-traced
//! reference, turning one object's prepared inputs into texel sums.
//!
//! Split from the pipeline (`bake`) so that tests and tools can evaluate prepared
//! [`ObjectInputs`] directly on either backend.

use aobake_shaders::AoParams;
use glam::Vec3;

use crate::bake::{Backend, ObjectInputs};
use crate::cull::CullPlan;
use crate::gpu::{
    AdapterPreference, GBuffer, GpuContext, OcclusionInputs, OcclusionPass, RasterPass, TexelSums,
};
use crate::progress::Stage;
use crate::raytrace::{self, RayOptions};
use crate::texel_raster::{self, TexelBuffer, UvTriangle};
use crate::BakeError;

/// The evaluated texel data of one object before padding.
#[derive(Debug)]
pub struct ObjectBake {
    /// Accessibility per texel (1 − sat(sum)); meaningless where uncovered.
    pub accessibility: Vec<f32>,
    /// Unclamped occlusion sum per texel (−1 where uncovered).
    pub sum: Vec<f32>,
    /// Largest single occluder term per texel.
    pub max: Vec<f32>,
    /// Coverage per texel.
    pub covered: Vec<bool>,
    /// (texel, occluder) pairs whose term was non-zero, where the backend counts them (CPU).
    pub useful_pairs: Option<u64>,
    /// Pairs that reached the clipped Lambert sum (CPU backend only; every pair with `--cull none`).
    pub evaluated_pairs: Option<u64>,
    /// Map size.
    pub size: u32,
}

/// A backend ready to evaluate objects (the GPU context and passes are built once).
pub enum Evaluator {
    /// wgpu device and passes.
    Gpu {
        /// Device, queue, adapter.
        ctx: GpuContext,
        /// G-buffer pass.
        raster: RasterPass,
        /// Occlusion pass.
        occlusion: OcclusionPass,
    },
    /// The Rust reference.
    Cpu,
}

impl Evaluator {
    /// Resolves `backend` (Auto: a hardware GPU if present, else the CPU).
    pub fn new(backend: Backend) -> Result<Self, BakeError> {
        let gpu = |pref| -> Result<Evaluator, BakeError> {
            let ctx = GpuContext::new(pref)?;
            let raster = RasterPass::new(&ctx.device);
            let occlusion = OcclusionPass::new(&ctx.device);
            Ok(Evaluator::Gpu {
                ctx,
                raster,
                occlusion,
            })
        };
        match backend {
            Backend::Cpu => Ok(Evaluator::Cpu),
            Backend::Gpu => gpu(AdapterPreference::HardwareFirst),
            Backend::Auto => match gpu(AdapterPreference::HardwareFirst) {
                Ok(Evaluator::Gpu { ctx, .. })
                    if ctx.adapter_info.device_type == wgpu::DeviceType::Cpu =>
                {
                    log::info!(
                        "only a software gpu adapter ({}) is present: using the cpu backend",
                        ctx.adapter_info.name
                    );
                    Ok(Evaluator::Cpu)
                }
                Ok(e) => Ok(e),
                Err(e) => {
                    log::info!("no usable gpu ({e}): using the cpu backend");
                    Ok(Evaluator::Cpu)
                }
            },
        }
    }

    /// Human-readable backend name.
    pub fn describe(&self) -> String {
        match self {
            Evaluator::Gpu { ctx, .. } => format!("gpu: {}", ctx.describe()),
            Evaluator::Cpu => format!("cpu ({} threads)", rayon::current_num_threads()),
        }
    }

    /// Evaluates the occlusion of `receivers` by `occluders` into a `size × size` map.
    pub fn evaluate(
        &self,
        size: u32,
        receivers: &[UvTriangle],
        occluders: &[[Vec3; 3]],
        params: AoParams,
        plan: &CullPlan,
        on_stage: &mut dyn FnMut(Stage, u64),
        progress: &(dyn Fn(u64, u64) + Sync),
    ) -> Result<ObjectBake, BakeError> {
        let sums = match self {
            Evaluator::Gpu {
                ctx,
                raster,
                occlusion,
            } => {
                on_stage(Stage::Raster, 0);
                let mut encoder =
                    ctx.device
                        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                            label: Some("bake::raster_encoder"),
                        });
                let gbuffer = raster.encode(&ctx.device, &mut encoder, size, receivers);
                ctx.queue.submit([encoder.finish()]);
                on_stage(Stage::Occlusion, occluders.len() as u64);
                let inputs = OcclusionInputs {
                    gbuffer: &gbuffer,
                    occluders,
                    params,
                    plan,
                };
                occlusion.run(&ctx.device, &ctx.queue, &inputs, &mut |d, t| progress(d, t))?
            }
            Evaluator::Cpu => {
                on_stage(Stage::Raster, 0);
                let (gbuffer, _) = texel_raster::rasterize(
                    size as usize,
                    size as usize,
                    receivers.iter().copied(),
                );
                on_stage(Stage::Occlusion, size as u64);
                crate::cpu_backend::occlusion_sum(&gbuffer, occluders, params, plan, progress)
            }
        };
        Ok(ObjectBake::from_sums(sums, size))
    }

    /// [`Evaluator::evaluate`] of prepared inputs, without progress reporting.
    pub fn evaluate_inputs(
        &self,
        size: u32,
        inputs: &ObjectInputs,
    ) -> Result<ObjectBake, BakeError> {
        self.evaluate(
            size,
            &inputs.receivers,
            &inputs.occluders,
            inputs.params,
            &inputs.plan,
            &mut |_, _| {},
            &|_, _| {},
        )
    }

    /// Evaluates the occlusion over a given CPU texel G-buffer (both backends
    /// then see identical receivers: the GPU-vs-CPU test of the occlusion pass).
    pub fn evaluate_texels(
        &self,
        texels: &TexelBuffer,
        occluders: &[[Vec3; 3]],
        params: AoParams,
        plan: &CullPlan,
    ) -> Result<ObjectBake, BakeError> {
        let sums = match self {
            Evaluator::Gpu { ctx, occlusion, .. } => {
                let gbuffer = GBuffer::from_texels(&ctx.device, &ctx.queue, texels);
                let inputs = OcclusionInputs {
                    gbuffer: &gbuffer,
                    occluders,
                    params,
                    plan,
                };
                occlusion.run(&ctx.device, &ctx.queue, &inputs, &mut |_, _| {})?
            }
            Evaluator::Cpu => {
                crate::cpu_backend::occlusion_sum(texels, occluders, params, plan, &|_, _| {})
            }
        };
        Ok(ObjectBake::from_sums(sums, texels.width as u32))
    }
}

impl ObjectBake {
    /// Accessibility 1 − sat(sum) and coverage (sum ≥ 0) from the occlusion sums.
    fn from_sums(sums: TexelSums, size: u32) -> Self {
        ObjectBake {
            accessibility: sums.sum.iter().map(|&s| 1.0 - s.clamp(0.0, 1.0)).collect(),
            covered: sums.sum.iter().map(|&s| s >= 0.0).collect(),
            sum: sums.sum,
            max: sums.max,
            useful_pairs: sums.useful_pairs,
            evaluated_pairs: sums.evaluated_pairs,
            size,
        }
    }
}

/// The ray-traced reference for one object, on the CPU texel G-buffer; hits count
/// within δ (`None`: any distance). The "sum" and "max" are both the hit fraction.
pub fn raytrace_object(
    size: u32,
    inputs: &ObjectInputs,
    options: &RayOptions,
    delta: Option<f32>,
    on_stage: &mut dyn FnMut(Stage, u64),
    progress: &(dyn Fn(u64, u64) + Sync),
) -> ObjectBake {
    on_stage(Stage::Raster, 0);
    let (texels, _) = texel_raster::rasterize(
        size as usize,
        size as usize,
        inputs.receivers.iter().copied(),
    );
    on_stage(Stage::Occlusion, size as u64);
    let options = RayOptions {
        max_distance: delta,
        ..options.clone()
    };
    let fraction = raytrace::occlusion_fraction(
        &texels,
        &inputs.occluders,
        &options,
        inputs.object_size,
        progress,
    );
    ObjectBake::from_sums(
        TexelSums {
            max: fraction.iter().map(|&f| f.max(0.0)).collect(),
            sum: fraction,
            useful_pairs: None,
            evaluated_pairs: None,
        },
        size,
    )
}
