//! The backends: the GPU (a wgpu device with its passes built once) or the
//! CPU, and the texel G-buffer on whichever of them the method reads it.
//!
//! Why here and not in the gbuffer stage: the G-buffer's GPU form is wgpu
//! textures, and the passes that fill and read them ([`crate::gpu`]) read the
//! CPU stage types; keeping the wgpu side of both stages in this one module
//! keeps the stages and the passes free of import cycles.

use crate::gpu::{AdapterPreference, GBuffer, GpuContext, GpuError, OcclusionPass, RasterPass};
use crate::map::{MapSize, MapSizeError};
use crate::stages::gbuffer::{TexelBuffer, UvTriangle};

use super::{EvalError, Occlusion};

/// Where the analytic sum is evaluated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// The GPU when a hardware adapter exists, else the CPU.
    #[default]
    Auto,
    /// wgpu; any adapter, lavapipe included.
    Gpu,
    /// The Rust reference on all cores (rayon).
    Cpu,
}

/// What a bake does when its GPU is lost or a pass fails mid-bake.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OnGpuFailure {
    /// Fail the bake with the GPU's error (its outputs are removed): what
    /// [`Backend::Gpu`] asks for.
    #[default]
    Fail,
    /// Warn, and bake the failed object and every later one on the CPU:
    /// what [`Backend::Auto`] gets.
    UseCpu,
}

/// The CPU evaluator that [`Evaluator::active`] hands out after a fallback.
static CPU: Evaluator = Evaluator::Cpu;

/// A backend made ready once: the wgpu device with its passes, or the CPU.
#[allow(
    clippy::large_enum_variant,
    reason = "one evaluator per run, never moved in a loop"
)]
pub enum Evaluator {
    /// wgpu device and passes.
    Gpu {
        /// Device, queue, adapter.
        ctx: GpuContext,
        /// G-buffer pass.
        raster: RasterPass,
        /// Occlusion pass.
        occlusion: OcclusionPass,
        /// What a bake does when the device fails mid-way.
        on_failure: OnGpuFailure,
    },
    /// The Rust reference on all cores.
    Cpu,
}

impl Evaluator {
    /// The backend `occlusion` runs on (Auto: a hardware GPU if present, else
    /// the CPU; the ray tracer always runs on the CPU).
    pub fn new(occlusion: &Occlusion) -> Result<Self, EvalError> {
        let gpu = |on_failure| -> Result<Evaluator, GpuError> {
            let ctx = GpuContext::new(AdapterPreference::HardwareFirst)?;
            let raster = RasterPass::new(&ctx.device);
            let occlusion = OcclusionPass::new(&ctx.device);
            Ok(Evaluator::Gpu {
                ctx,
                raster,
                occlusion,
                on_failure,
            })
        };
        match occlusion.backend() {
            Backend::Cpu => Ok(Evaluator::Cpu),
            Backend::Gpu => Ok(gpu(OnGpuFailure::Fail)?),
            Backend::Auto => match gpu(OnGpuFailure::UseCpu) {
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

    /// The evaluator to bake the next object on: this one, or the CPU once
    /// this GPU has failed and its policy is [`OnGpuFailure::UseCpu`].
    pub fn active(&self) -> &Evaluator {
        match self {
            Evaluator::Gpu {
                ctx,
                on_failure: OnGpuFailure::UseCpu,
                ..
            } if ctx.check().is_err() => &CPU,
            _ => self,
        }
    }

    /// Records `error` of a bake on this evaluator; `true` when the bake
    /// should go on on the CPU ([`OnGpuFailure::UseCpu`]).
    pub fn fall_back(&self, error: &GpuError) -> bool {
        match self {
            Evaluator::Gpu {
                ctx, on_failure, ..
            } => {
                ctx.mark_failed(error.to_string());
                *on_failure == OnGpuFailure::UseCpu
            }
            Evaluator::Cpu => false,
        }
    }

    /// `"gpu"` or `"cpu"`: what decides the maps (stamps hash it).
    pub fn kind(&self) -> &'static str {
        match self {
            Evaluator::Gpu { .. } => "gpu",
            Evaluator::Cpu => "cpu",
        }
    }

    /// Human-readable backend name.
    pub fn describe(&self) -> String {
        match self {
            Evaluator::Gpu { ctx, .. } => match (ctx.check(), self.active()) {
                (Err(e), Evaluator::Cpu) => format!(
                    "cpu ({} threads), after the gpu {} failed: {e}",
                    rayon::current_num_threads(),
                    ctx.describe()
                ),
                _ => format!("gpu: {}", ctx.describe()),
            },
            Evaluator::Cpu => format!("cpu ({} threads)", rayon::current_num_threads()),
        }
    }
}

/// The G-buffer stage's output: the texel G-buffer of one object's map, on
/// the CPU or in GPU textures (where the GPU analytic pass reads it).
#[derive(Debug)]
pub enum TexelGBuffer {
    /// Rasterised on the CPU.
    Cpu(TexelBuffer),
    /// Rasterised on the GPU (the commands are submitted).
    Gpu {
        /// The position and normal textures.
        textures: GBuffer,
        /// Their size.
        size: MapSize,
    },
}

impl TexelGBuffer {
    /// The map size.
    pub fn size(&self) -> MapSize {
        match self {
            // A CPU buffer is made square by `rasterize_map` or checked by `From`.
            TexelGBuffer::Cpu(t) => MapSize::new(t.width as u32).unwrap_or_default(),
            TexelGBuffer::Gpu { size, .. } => *size,
        }
    }

    /// The CPU texels, for the methods that read them there.
    pub fn cpu_texels(&self) -> Result<&TexelBuffer, EvalError> {
        match self {
            TexelGBuffer::Cpu(t) => Ok(t),
            TexelGBuffer::Gpu { .. } => Err(EvalError::GBufferOnGpu),
        }
    }
}

impl TryFrom<TexelBuffer> for TexelGBuffer {
    type Error = MapSizeError;

    /// A CPU G-buffer made elsewhere (tests feed both backends the same receivers);
    /// it must be square and of a valid map size.
    fn try_from(t: TexelBuffer) -> Result<Self, Self::Error> {
        if t.height != t.width {
            return Err(MapSizeError {
                edge: t.height as u32,
            });
        }
        MapSize::new(t.width as u32)?;
        Ok(TexelGBuffer::Cpu(t))
    }
}

/// Records and submits the GPU G-buffer pass of a square map.
pub fn encode_gpu(
    ctx: &GpuContext,
    raster: &RasterPass,
    size: MapSize,
    receivers: &[UvTriangle],
) -> TexelGBuffer {
    let mut encoder = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("bake::raster_encoder"),
        });
    let textures = raster.encode(&ctx.device, &mut encoder, size.get(), receivers);
    ctx.queue.submit([encoder.finish()]);
    TexelGBuffer::Gpu { textures, size }
}
