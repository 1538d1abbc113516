//! The evaluate stage: one object's texel G-buffer and occluders in, its
//! accessibility map out, by the method [`Occlusion`] names.
//!
//! Why one type: the method owns every choice that depends on it (which
//! backend it runs on, whether it reads a cull plan, how its raw result turns
//! into accessibility, how it describes itself). The pipeline never asks which
//! method it runs, so a new method is a new variant here, not a new branch in
//! every stage. [`Evaluator`] is the other half: a backend made ready once (a
//! wgpu device with its passes built, or the CPU) and shared by every object
//! and every file of a batch.

pub mod analytic;
mod backend;
mod cap;
mod choose;
pub mod exact;
mod footprint;
mod moments;
pub mod overlap;
mod packets;
pub mod raytrace;
mod sampling;
pub mod sides;
pub(crate) mod slices;
mod triangle;
pub mod union;
mod wide;

pub use backend::{encode_gpu, Backend, Evaluator, OnGpuFailure, TexelGBuffer};

use aobake_shaders::{AoParams, Falloff};
use glam::Vec3;

use crate::distance::Delta;
use crate::gpu::{GpuError, OcclusionInputs, TexelSums};
use crate::map::{AoMap, MapSize};
use crate::stages::gbuffer::{self, UvTriangle};
use crate::stages::plan::{CullMode, CullPlan, PlanOptions, PAIRS_PER_PLANE, PAIRS_PER_RAY};
use overlap::OverlapMode;
use raytrace::RayOptions;

/// How occlusion is computed: the one quantity every method computes, by one
/// of two means. Default: [`Occlusion::Analytic`] with its defaults.
#[derive(Clone, Debug, PartialEq)]
pub enum Occlusion {
    /// The analytic Ambient Occlusion Volumes sum (McGuire 2010), noise-free.
    Analytic(AnalyticOptions),
    /// Cosine-weighted rays with binary visibility (CPU): the reference.
    Raytrace(RayOptions),
}

impl Default for Occlusion {
    fn default() -> Self {
        Occlusion::Analytic(AnalyticOptions::default())
    }
}

/// Options of the analytic method. Default: the hard cut at δ and the union
/// of the occluders (accessibility with binary visibility, what Blender and
/// the ray tracer compute), on [`Backend::Auto`], tile culling. The seed's
/// method is `falloff: Falloff::Linear, overlap: OverlapMode::None`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalyticOptions {
    /// The per-occluder term: the exact hard cut at δ (default) or McGuire's
    /// falloff g_P (the seed's).
    pub falloff: Falloff,
    /// How occluders that hide one another combine. Default: their union
    /// ([`OverlapMode::Union`] with [`union::UnionRays::default`]).
    pub overlap: OverlapMode,
    /// Where the sum is evaluated. Default: [`Backend::Auto`].
    pub backend: Backend,
    /// Pair culling. Default: tiles (exact: culled pairs contribute 0).
    pub cull: CullMode,
    /// Whether back sides block: [`Backfaces::Count`](raytrace::Backfaces::Count) (the default) gives
    /// the open parts of the occluders flipped copies ([`sides`]); the
    /// seed's method ignores them.
    pub backfaces: raytrace::Backfaces,
}

impl Default for AnalyticOptions {
    fn default() -> Self {
        AnalyticOptions {
            falloff: Falloff::HardCut,
            overlap: OverlapMode::Union(union::UnionRays::default()),
            backend: Backend::default(),
            cull: CullMode::default(),
            backfaces: raytrace::Backfaces::Count,
        }
    }
}

impl AnalyticOptions {
    /// The seed's method, bit for bit: McGuire's g_P, summed.
    pub fn seed() -> Self {
        AnalyticOptions {
            falloff: Falloff::Linear,
            overlap: OverlapMode::None,
            backfaces: raytrace::Backfaces::Ignore,
            ..Default::default()
        }
    }
}

/// What the evaluate stage reads for one object (besides its G-buffer).
#[derive(Clone, Copy, Debug)]
pub struct EvalInputs<'a> {
    /// Occluder triangles, world space.
    pub occluders: &'a [[Vec3; 3]],
    /// Where the flipped copies of back faces start in `occluders`
    /// ([`sides`]; its length when there are none).
    pub copies_from: usize,
    /// Epsilons, offset and 1/δ of the occlusion function.
    pub params: AoParams,
    /// Which occluders each map tile evaluates (read by the analytic method).
    pub plan: &'a CullPlan,
    /// δ in world units (read by the ray tracer).
    pub delta: Delta,
    /// The size epsilons and ray offsets are relative to, world units.
    pub object_size: f32,
}

/// One object's evaluated map (before padding) and what it cost.
#[derive(Clone, Debug)]
pub struct Evaluated {
    /// Accessibility and coverage; uncovered texels hold 1.
    pub map: AoMap,
    /// What the evaluation cost, where the backend counts it.
    pub counts: PairCounts,
}

/// (texel, occluder) pairs an evaluation spent time on, where the backend
/// counts them (the CPU analytic sum does; the GPU and the ray tracer do not).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PairCounts {
    /// Pairs whose term was non-zero.
    pub useful: Option<u64>,
    /// Pairs that got past the occlusion function's early outs (front test,
    /// falloff, tangent-plane clip) to the clipped Lambert sum, the expensive
    /// part (with exhaustive culling, every pair).
    pub evaluated: Option<u64>,
    /// Covered texels whose occluders may overlap and whose union the exact
    /// union did not solve, so that slices (or rays) measured it
    /// ([`OverlapMode::Union`]; the rest were solved analytically).
    pub traced_texels: Option<u64>,
    /// Covered texels whose occluders may overlap, solved by the exact
    /// union of their regions ([`exact`]) with no ray.
    pub exact_texels: Option<u64>,
    /// Covered texels of tiles whose occluders were too many for the sum,
    /// traced with rays or sliced instead ([`crate::stages::plan::RayTiles`]).
    pub dense_texels: Option<u64>,
}

/// Why the evaluate stage failed.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The GPU backend failed.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// The method reads a CPU G-buffer and was handed one on the GPU.
    #[error("this method reads the texel g-buffer on the cpu, and it was rasterised on the gpu")]
    GBufferOnGpu,
}

impl Occlusion {
    /// Where this method runs: the analytic sum where its options say, the
    /// ray tracer on the CPU.
    pub fn backend(&self) -> Backend {
        match self {
            Occlusion::Analytic(a) => a.backend,
            Occlusion::Raytrace(_) => Backend::Cpu,
        }
    }

    /// Sets where the analytic sum runs (the ray tracer always runs on the CPU).
    pub fn set_backend(&mut self, backend: Backend) {
        if let Occlusion::Analytic(a) = self {
            a.backend = backend;
        }
    }

    /// The plan stage's options: the method's pair culling, and for the
    /// union of the hard cut (where rays and the sum compute one quantity)
    /// the occluders per texel above which a tile is traced instead,
    /// [`union::UnionRays::dense`] × [`PAIRS_PER_RAY`]. The ray tracer reads
    /// no plan, so it gets the one-tile plan of [`CullMode::None`], a pass
    /// over the occluders instead of occluders × tiles.
    pub fn plan_options(&self) -> PlanOptions {
        match self {
            Occlusion::Analytic(a) => PlanOptions {
                cull: a.cull,
                rays_above: match (a.falloff, a.overlap) {
                    (Falloff::HardCut, OverlapMode::Union(u)) if u.dense > 0 => {
                        Some(u.dense.saturating_mul(PAIRS_PER_RAY))
                    }
                    _ => None,
                },
                slices_above: match (a.falloff, a.overlap) {
                    (Falloff::HardCut, OverlapMode::Union(u)) if u.planes > 0 => {
                        Some(u.planes.saturating_mul(PAIRS_PER_PLANE))
                    }
                    _ => None,
                },
            },
            Occlusion::Raytrace(_) => PlanOptions {
                cull: CullMode::None,
                rays_above: None,
                slices_above: None,
            },
        }
    }

    /// Whether this method traces rays after (or instead of) the sum: the
    /// ray tracer, or the union's rays for the double count.
    pub fn traces_rays(&self) -> bool {
        match self {
            Occlusion::Analytic(a) => matches!(a.overlap, OverlapMode::Union(_)),
            Occlusion::Raytrace(_) => true,
        }
    }

    /// Which triangle sides block (bent normals follow it).
    pub fn backfaces(&self) -> raytrace::Backfaces {
        match self {
            Occlusion::Analytic(a) => a.backfaces,
            Occlusion::Raytrace(o) => o.backfaces,
        }
    }

    /// Whether the occluders need flipped copies of the back faces that can
    /// be seen ([`sides`]): AOV, which sees front faces only, with
    /// back faces counted. The ray tracer tests both sides itself.
    pub fn copies_back_faces(&self) -> bool {
        matches!(self, Occlusion::Analytic(a) if a.backfaces == raytrace::Backfaces::Count)
    }

    /// `occluders` as this method evaluates them for the receiver triangles
    /// `receivers` of AOV offset `offset` (world units): with the
    /// flipped copies of [`Occlusion::copies_back_faces`] after them
    /// ([`sides::Parts::needs_copy`]), else as given; and where the copies
    /// start (the given length). `parts`: those of `occluders`, where
    /// already known.
    pub fn sided_occluders(
        &self,
        occluders: Vec<[Vec3; 3]>,
        parts: Option<&sides::Parts>,
        receivers: &[[Vec3; 3]],
        offset: f32,
    ) -> (Vec<[Vec3; 3]>, usize) {
        let n = occluders.len();
        if !self.copies_back_faces() {
            return (occluders, n);
        }
        let found;
        let parts = match parts {
            Some(p) => p,
            None => {
                found = sides::Parts::of(&occluders);
                &found
            }
        };
        let copy = parts.needs_copy(&sides::Parts::of(receivers));
        (sides::with_back_faces(occluders, &copy, offset), n)
    }

    /// The method and its backend, for summaries and reports.
    pub fn describe(&self, evaluator: &Evaluator) -> String {
        match self {
            Occlusion::Analytic(_) => evaluator.describe(),
            Occlusion::Raytrace(o) => format!(
                "{} raytrace, {} rays, seed {}",
                evaluator.describe(),
                o.rays,
                o.seed
            ),
        }
    }

    /// The texel G-buffer this method reads: on the GPU for the analytic sum
    /// on a GPU evaluator (unless the union's rays need it on the CPU), else
    /// rasterised on the CPU.
    pub fn gbuffer(
        &self,
        evaluator: &Evaluator,
        size: MapSize,
        receivers: &[UvTriangle],
    ) -> TexelGBuffer {
        match (self, evaluator) {
            // The union's rays read the G-buffer on the CPU.
            (Occlusion::Analytic(a), Evaluator::Gpu { ctx, raster, .. })
                if !matches!(a.overlap, OverlapMode::Union(_)) =>
            {
                encode_gpu(ctx, raster, size, receivers)
            }
            _ => TexelGBuffer::Cpu(gbuffer::rasterize_map(size, receivers)),
        }
    }

    /// Evaluates one object. `on_start(total)` is called when the long part
    /// starts with its step count; `progress(done, total)` as steps finish
    /// (from worker threads).
    pub fn evaluate(
        &self,
        evaluator: &Evaluator,
        gbuffer: &TexelGBuffer,
        inputs: &EvalInputs<'_>,
        on_start: &mut dyn FnMut(u64),
        progress: &(dyn Fn(u64, u64) + Sync),
    ) -> Result<Evaluated, EvalError> {
        match self {
            Occlusion::Analytic(a) => {
                let sums =
                    analytic_sums(evaluator, gbuffer, inputs, a.falloff, on_start, progress)?;
                let OverlapMode::Union(mut rays) = a.overlap else {
                    let texels = overlap::accessibility(a.overlap, &sums.sum, &sums.max);
                    return Ok(Evaluated::from_sums(texels, &sums, gbuffer.size()));
                };
                // The exact union joins hard-cut regions: with g_P's falloff
                // the sum is another quantity, and only the rays correct it.
                if a.falloff != Falloff::HardCut {
                    rays.exact = 0;
                    rays.planes = 0;
                }
                let texels = gbuffer.cpu_texels()?;
                // The rays' rows are a second long part.
                on_start(texels.height as u64);
                let resolved = union::resolve(
                    texels,
                    (inputs.occluders, inputs.copies_from),
                    (&sums.sum, &sums.max),
                    rays,
                    a.backfaces,
                    &inputs.plan.ray_tiles,
                    inputs.delta,
                    inputs.object_size,
                    progress,
                );
                let texels = resolved
                    .occlusion
                    .iter()
                    .map(|&o| 1.0 - o.clamp(0.0, 1.0))
                    .collect();
                let mut evaluated = Evaluated::from_sums(texels, &sums, gbuffer.size());
                evaluated.counts.traced_texels = Some(resolved.traced);
                evaluated.counts.exact_texels = Some(resolved.exact);
                evaluated.counts.dense_texels = Some(resolved.dense);
                Ok(evaluated)
            }
            Occlusion::Raytrace(options) => {
                let texels = gbuffer.cpu_texels()?;
                on_start(texels.height as u64);
                let fraction = raytrace::occlusion_fraction(
                    texels,
                    inputs.occluders,
                    options,
                    inputs.delta,
                    inputs.object_size,
                    progress,
                );
                let sums = TexelSums {
                    max: fraction.iter().map(|&f| f.max(0.0)).collect(),
                    sum: fraction,
                    useful_pairs: None,
                    evaluated_pairs: None,
                };
                let texels = sums.sum.iter().map(|&s| 1.0 - s.clamp(0.0, 1.0)).collect();
                Ok(Evaluated::from_sums(texels, &sums, gbuffer.size()))
            }
        }
    }
}

/// The analytic method's raw result, the unclamped sums and largest group
/// sums per texel, on `evaluator` (a CPU G-buffer is uploaded for a GPU
/// evaluator; the GPU-vs-CPU tests feed both the same receivers that way).
pub fn analytic_sums(
    evaluator: &Evaluator,
    gbuffer: &TexelGBuffer,
    inputs: &EvalInputs<'_>,
    falloff: Falloff,
    on_start: &mut dyn FnMut(u64),
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<TexelSums, EvalError> {
    match (evaluator, gbuffer) {
        (Evaluator::Gpu { ctx, occlusion, .. }, _) => {
            let uploaded;
            let gpu_gbuffer = match gbuffer {
                TexelGBuffer::Gpu { textures, .. } => textures,
                TexelGBuffer::Cpu(t) => {
                    uploaded = crate::gpu::GBuffer::from_texels(&ctx.device, &ctx.queue, t);
                    &uploaded
                }
            };
            on_start(inputs.occluders.len() as u64);
            let pass_inputs = OcclusionInputs {
                gbuffer: gpu_gbuffer,
                occluders: inputs.occluders,
                params: inputs.params,
                plan: inputs.plan,
                falloff,
            };
            let sums = occlusion.run(ctx, &pass_inputs, &mut |d, t| progress(d, t));
            // A lost device can leave a run that reported nothing wrong.
            ctx.check()?;
            Ok(sums?)
        }
        (Evaluator::Cpu, _) => {
            let texels = gbuffer.cpu_texels()?;
            on_start(texels.height as u64);
            Ok(analytic::occlusion_sum(
                texels,
                inputs.occluders,
                inputs.params,
                inputs.plan,
                falloff,
                progress,
            ))
        }
    }
}

impl Evaluated {
    /// Coverage is where the method computed a value (sum ≥ 0).
    fn from_sums(texels: Vec<f32>, sums: &TexelSums, size: MapSize) -> Self {
        Evaluated {
            map: AoMap {
                size,
                texels,
                covered: sums.sum.iter().map(|&s| s >= 0.0).collect(),
            },
            counts: PairCounts {
                useful: sums.useful_pairs,
                evaluated: sums.evaluated_pairs,
                traced_texels: None,
                exact_texels: None,
                dense_texels: None,
            },
        }
    }
}
