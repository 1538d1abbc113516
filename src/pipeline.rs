//! The pipeline: runs the stages over one input file.
//!
//! ```text
//! load ─▶ unwrap ─▶ gbuffer ─▶ plan ─▶ evaluate ─▶ pad ─▶ write
//! Scene   ObjectUvs TexelGBuffer CullPlan  AoMap     AoMap   files
//! ```
//!
//! Load and the baked glTF are once per file; unwrap to write once per object
//! (per mesh instance with `--instances split`, unwrap then once per mesh:
//! [`instances`]).
//! This is the only module that knows the order of the stages; it asks the
//! method ([`Occlusion`]) for every method-dependent choice rather than
//! deciding any itself. Outputs are written per object as soon as that object
//! is done (each file atomically), and if anything fails later every file this
//! run wrote is removed again, so a failed bake leaves the output folder as it
//! found it.

use std::path::{Path, PathBuf};
use std::time::Duration;

use aobake_shaders::AoParams;
use glam::Vec3;

use crate::config::{BakeConfig, OccluderScope};
use crate::distance::Delta;
use crate::error::BakeError;
use crate::estimate::{MemoryEstimate, ObjectCounts};
use crate::map::AoMap;
use crate::memory::{self, Budget, Bytes};
use crate::progress::{Progress, Stage};
use crate::scene::{Aabb, Object, Scene};
use crate::stages::evaluate::{EvalError, EvalInputs, Evaluated, Evaluator, PairCounts};
use crate::stages::gbuffer::UvTriangle;
use crate::stages::load;
use crate::stages::plan::{self, CullPlan};
use crate::stages::unwrap::{self, ObjectUvs};
use crate::stages::{pad, write};
use crate::written::WrittenFiles;

mod clock;
mod instances;
use clock::Clock;
pub use instances::InstanceRef;

/// The share of a map's texels below which a bake warns that the map is
/// mostly gutter (UVs from a dense unwrap, or an existing set that uses a
/// small part of the texture).
pub const LOW_COVERAGE: f64 = 0.3;

/// What was baked for one object.
#[derive(Clone, Debug)]
pub struct ObjectReport {
    /// Object (mesh, or mesh instance) name, as used in file names.
    pub name: String,
    /// The mesh and the instance (node) the map was baked for, and the nodes that show it.
    pub instance: InstanceRef,
    /// Valid triangles of the object.
    pub triangles: usize,
    /// Occluder triangles evaluated per texel.
    pub occluders: usize,
    /// Texels covered by the object's UVs.
    pub texels_covered: usize,
    /// `texels_covered` as a share of the map's texels.
    pub coverage: f64,
    /// (covered texel, triangle) pairs evaluated after culling.
    pub pairs: u64,
    /// (covered texel, triangle) pairs of the exhaustive method.
    pub pairs_exhaustive: u64,
    /// Texel-occluder pairs of the tile quads the GPU backend rasterises, every
    /// texel of a planned tile counted, covered or not.
    pub pairs_quads: u64,
    /// `size² × occluders`: the texels of the seed's one fullscreen quad per
    /// occluder (the issue's "triangles × texels").
    pub pairs_seed_quads: u64,
    /// Pairs the evaluation spent time on (CPU analytic backend only).
    pub counts: PairCounts,
    /// UV charts (0 when an existing set was used).
    pub charts: u32,
    /// The maps written.
    pub maps: write::MapFiles,
    /// Wall time per stage for this object (load and the glTF are counted in the bake's totals only).
    pub stage_times: Vec<(Stage, Duration)>,
    /// The estimated peak resident memory of the bake while this object
    /// was baked (None: no memory check).
    pub memory_estimate: Option<Bytes>,
}

/// What a bake did.
#[derive(Clone, Debug)]
pub struct BakeReport {
    /// Per object.
    pub objects: Vec<ObjectReport>,
    /// The baked glTF, if written.
    pub glb: Option<PathBuf>,
    /// Wall time per stage, summed over objects.
    pub stage_times: Vec<(Stage, Duration)>,
    /// The method and its backend, e.g. "gpu: <adapter>" or "cpu (<threads> threads)".
    pub backend: String,
    /// δ used, world units (None = infinite).
    pub max_distance: Option<f32>,
    /// Repairs made while loading, one line each.
    pub warnings: Vec<String>,
    /// Every file this bake wrote, in the order written.
    pub files: Vec<PathBuf>,
    /// The memory budget the estimates were checked against.
    pub memory_budget: Option<Budget>,
    /// The process's peak resident memory when the bake ended (Linux).
    pub peak_resident: Option<Bytes>,
}

/// One object's inputs to the gbuffer, plan and evaluate stages.
#[derive(Clone, Debug)]
pub struct ObjectInputs {
    /// Bake UVs.
    pub uvs: ObjectUvs,
    /// Receiver triangles (UVs + world positions).
    pub receivers: Vec<UvTriangle>,
    /// Occluder triangles, world space.
    pub occluders: Vec<[Vec3; 3]>,
    /// Epsilons (relative to the object's size), offset and 1/δ.
    pub params: AoParams,
    /// δ, world units.
    pub delta: Delta,
    /// The size that epsilons and ray offsets are relative to, world units.
    pub object_size: f32,
}

impl ObjectInputs {
    /// What the evaluate stage reads, with `plan`.
    pub fn eval_inputs<'a>(&'a self, plan: &'a CullPlan) -> EvalInputs<'a> {
        EvalInputs {
            occluders: &self.occluders,
            params: self.params,
            plan,
            delta: self.delta,
            object_size: self.object_size,
        }
    }

    /// The number of plan triples [`ObjectInputs::plan`] will make, sampled.
    pub fn estimate_triples(&self, config: &BakeConfig) -> u64 {
        plan::estimate_triples(
            config.size,
            &self.receivers,
            &self.occluders,
            &self.params,
            self.delta,
            config.occlusion.cull(),
        )
    }

    /// The plan stage for these inputs, culling as `config`'s method asks.
    pub fn plan(&self, config: &BakeConfig) -> CullPlan {
        plan::plan(
            config.size,
            &self.receivers,
            &self.occluders,
            &self.params,
            self.delta,
            config.occlusion.cull(),
        )
    }
}

/// One loaded scene made ready for its objects' stages: δ resolved once to
/// world units, the scene's occluders gathered once.
pub struct SceneBake<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// The settings.
    pub config: &'a BakeConfig,
    /// The backend.
    pub evaluator: &'a Evaluator,
    /// δ, world units.
    pub delta: Delta,
    /// Every triangle of every instance (only for [`OccluderScope::Scene`]).
    scene_occluders: Vec<[Vec3; 3]>,
    /// The memory the bake may use (None: no check).
    pub budget: Option<Budget>,
}

impl<'a> SceneBake<'a> {
    /// Resolves δ against the scene's bounds and gathers its occluders.
    pub fn new(
        scene: &'a Scene,
        config: &'a BakeConfig,
        evaluator: &'a Evaluator,
    ) -> Result<Self, BakeError> {
        let delta = config
            .max_distance
            .resolve(scene.bounds.diagonal())
            .map_err(|reason| BakeError::Distance {
                path: scene.path.clone(),
                reason,
            })?;
        let scene_occluders = match config.occluders {
            OccluderScope::Scene => scene
                .objects
                .iter()
                .flat_map(|o| o.all_instance_triangles())
                .collect(),
            OccluderScope::SelfOnly => Vec::new(),
        };
        Ok(SceneBake {
            scene,
            config,
            evaluator,
            delta,
            scene_occluders,
            budget: config.memory.budget(),
        })
    }

    /// What `object`'s stages will allocate (`triples`: the plan's size, 0
    /// when not yet known).
    pub fn counts(&self, object: &Object, triples: u64) -> ObjectCounts {
        let triangles = object.triangle_count() as u64;
        ObjectCounts {
            triangles,
            unwrap: !matches!(self.config.uv, crate::stages::unwrap::UvSource::Existing(_)),
            occluders: match self.config.occluders {
                OccluderScope::Scene => self.scene_occluders.len() as u64,
                OccluderScope::SelfOnly => triangles,
            },
            texels: self.config.size.texels() as u64,
            triples,
            cpu_sum: matches!(self.evaluator, Evaluator::Cpu),
            rays: self.config.occlusion.traces_rays(),
            plan_built: false,
        }
    }

    /// The estimated peak of baking an object with `counts` on top of
    /// `resident` bytes, refused when it exceeds the budget.
    pub fn check_memory(
        &self,
        resident: Bytes,
        counts: &ObjectCounts,
        measured_after_gbuffer: bool,
    ) -> Result<MemoryEstimate, BakeError> {
        let estimate = MemoryEstimate::object(resident, counts, measured_after_gbuffer);
        log::debug!(
            "memory estimate: {} ({})",
            estimate.total,
            estimate.describe()
        );
        match self.budget {
            Some(budget) if estimate.total > budget.limit => Err(BakeError::Memory {
                path: self.scene.path.clone(),
                estimate: estimate.total,
                parts: estimate.describe(),
                budget,
                advice: estimate.advice(),
            }),
            _ => Ok(estimate),
        }
    }

    /// The unwrap stage for `object`, and the occluders and parameters the
    /// later stages read.
    pub fn inputs(&self, object: &Object) -> Result<ObjectInputs, BakeError> {
        let uvs =
            unwrap::bake_uvs(object, &self.config.uv, self.config.size).map_err(|reason| {
                BakeError::Uv {
                    path: self.scene.path.clone(),
                    reason,
                }
            })?;
        Ok(self.inputs_with(object, uvs))
    }

    /// The occluders and parameters of `object` baked in `uvs`: its own
    /// unwrap, or that of its mesh's first instance placed as this one.
    pub fn inputs_with(&self, object: &Object, uvs: ObjectUvs) -> ObjectInputs {
        let config = self.config;
        let receivers: Vec<UvTriangle> = uvs.uv_triangles().collect();
        let own: Vec<[Vec3; 3]> = object.world_triangles().collect();
        // Epsilons follow the receiver object's size (spec §6.6), and its distance from
        // the origin: f32 positions far from it carry proportionally larger errors.
        let bounds = Aabb::of_triangles(&own);
        let far = bounds.min.abs().max(bounds.max.abs()).max_element();
        let extent = bounds.diagonal().max(0.05 * far).max(f32::MIN_POSITIVE);
        let occluders = match config.occluders {
            OccluderScope::SelfOnly => own,
            OccluderScope::Scene => self.scene_occluders.clone(),
        };
        ObjectInputs {
            uvs,
            receivers,
            occluders,
            params: AoParams::for_scene(extent, self.delta.finite()),
            delta: self.delta,
            object_size: extent,
        }
    }

    /// Runs unwrap → gbuffer → plan → evaluate → pad for `object`.
    /// `on_stage(stage, total)` is called as each stage starts (the evaluate
    /// stage again once its step count is known), `advance(done)` as its
    /// steps finish (from worker threads).
    pub fn bake_object(
        &self,
        object: &Object,
        on_stage: &mut dyn FnMut(Stage, u64),
        advance: &(dyn Fn(u64) + Sync),
    ) -> Result<BakedObject, BakeError> {
        self.bake_instance(object, None, on_stage, advance)
    }

    /// [`SceneBake::bake_object`] in the bake UVs `uvs` where given (an
    /// instance in its mesh's one unwrap), else in its own.
    pub fn bake_instance(
        &self,
        object: &Object,
        uvs: Option<ObjectUvs>,
        on_stage: &mut dyn FnMut(Stage, u64),
        advance: &(dyn Fn(u64) + Sync),
    ) -> Result<BakedObject, BakeError> {
        // The CPU once a GPU that may fall back has failed.
        let (config, evaluator) = (self.config, self.evaluator.active());
        on_stage(Stage::Unwrap, 0);
        let inputs = match uvs {
            Some(uvs) => self.inputs_with(object, uvs),
            None => self.inputs(object)?,
        };
        on_stage(Stage::GBuffer, 0);
        let gbuffer = config
            .occlusion
            .gbuffer(evaluator, config.size, &inputs.receivers);
        on_stage(Stage::Plan, 0);
        // The plan's size, sampled, before the plan and the sum allocate.
        let memory = match self.budget {
            Some(_) => {
                let triples = inputs.estimate_triples(config);
                log::debug!("plan estimate: {triples} triples");
                let counts = self.counts(object, triples);
                // Where the OS does not say what is held, all of it is estimated.
                memory::release_free_heap();
                Some(match memory::resident() {
                    Some(resident) => self.check_memory(resident, &counts, true)?,
                    None => self.check_memory(Bytes(0), &counts, false)?,
                })
            }
            None => None,
        };
        let plan = inputs.plan(config);
        // Once more with the plan held (measured): the estimate the report
        // gives, made before the sum and the rays, the stages it models.
        let memory = match (memory, memory::resident()) {
            (Some(_), Some(_)) => {
                memory::release_free_heap();
                let resident = memory::resident().unwrap_or(Bytes(0));
                let counts = ObjectCounts {
                    plan_built: true,
                    ..self.counts(object, plan.pairs.len() as u64)
                };
                Some(self.check_memory(resident, &counts, true)?)
            }
            (m, _) => m,
        };
        log::debug!(
            "plan: {} triples, {} groups (estimate {:?})",
            plan.pairs.len(),
            plan.groups.len().saturating_sub(1),
            memory.as_ref().map(|m| m.total)
        );
        on_stage(Stage::Evaluate, 0);
        let evaluated = config.occlusion.evaluate(
            evaluator,
            &gbuffer,
            &inputs.eval_inputs(&plan),
            &mut |total| on_stage(Stage::Evaluate, total),
            &|done, _| advance(done),
        );
        drop(gbuffer);
        let mut fallback = None;
        let Evaluated { mut map, counts } = match evaluated {
            Err(EvalError::Gpu(e)) if self.evaluator.fall_back(&e) => {
                let warning = format!(
                    "the gpu failed while baking mesh {:?} ({e}); it and every later mesh are baked on the cpu",
                    object.name
                );
                log::warn!("{warning}: {}", self.scene.path.display());
                fallback = Some(warning);
                let cpu = self.evaluator.active();
                let gbuffer = config
                    .occlusion
                    .gbuffer(cpu, config.size, &inputs.receivers);
                on_stage(Stage::Evaluate, 0);
                config.occlusion.evaluate(
                    cpu,
                    &gbuffer,
                    &inputs.eval_inputs(&plan),
                    &mut |total| on_stage(Stage::Evaluate, total),
                    &|done, _| advance(done),
                )?
            }
            other => other?,
        };
        cancelled()?;
        on_stage(Stage::Pad, 0);
        let texels_covered = map.covered_count();
        pad::pad(&mut map, config.padding);
        Ok(BakedObject {
            inputs,
            plan,
            map,
            texels_covered,
            counts,
            memory,
            fallback,
        })
    }
}

/// One object through the stages from unwrap to pad.
#[derive(Clone, Debug)]
pub struct BakedObject {
    /// Its unwrap-stage output and the later stages' inputs.
    pub inputs: ObjectInputs,
    /// Its plan.
    pub plan: CullPlan,
    /// Its padded map.
    pub map: AoMap,
    /// Texels the evaluate stage computed (before padding).
    pub texels_covered: usize,
    /// Pairs the evaluation spent time on, where the backend counts them.
    pub counts: PairCounts,
    /// Its memory estimate, where the bake checks one.
    pub memory: Option<MemoryEstimate>,
    /// The warning, when the GPU failed and this object was baked on the CPU.
    pub fallback: Option<String>,
}

/// Bakes `config.input` into `config.output_dir` on the backend its method asks for.
pub fn bake(config: &BakeConfig, progress: &dyn Progress) -> Result<BakeReport, BakeError> {
    let evaluator = Evaluator::new(&config.occlusion)?;
    bake_with(config, &evaluator, progress)
}

/// [`bake`] with a backend the caller keeps (tests and batch runs reuse one device).
pub fn bake_with(
    config: &BakeConfig,
    evaluator: &Evaluator,
    progress: &dyn Progress,
) -> Result<BakeReport, BakeError> {
    let mut clock = Clock::default();
    progress.stage("", Stage::Load, 0);
    clock.start(Stage::Load);
    let scene: Scene = load::load(&config.input)?;
    let mut warnings = instances::load_warnings(&scene, config);
    for w in &warnings {
        log::warn!("{w}: {}", config.input.display());
    }
    let prepared = SceneBake::new(&scene, config, evaluator)?;
    // Before anything is written: each object's peak without its plan (a
    // lower bound), so that a map or scene too big is refused in seconds.
    if prepared.budget.is_some() {
        let resident = memory::resident().unwrap_or(Bytes(0));
        for object in &scene.objects {
            prepared.check_memory(resident, &prepared.counts(object, 0), false)?;
        }
    }
    let glb_path = write::glb_path(&config.input, &config.output_dir);
    if same_file(&glb_path, &config.input) {
        return Err(BakeError::OverwritesInput {
            path: config.input.clone(),
        });
    }
    let mut written = WrittenFiles::create(&config.output_dir)?;

    let mut reports = Vec::new();
    let mut baked_meshes = Vec::new();
    let mut first_uvs = None; // the unwrap of the mesh's first instance, for the others
    for unit in instances::units(&scene, config) {
        let object = unit.object();
        let object = &*object;
        cancelled()?;
        clock.stop();
        let before = clock.times;
        let stage = |clock: &mut Clock, stage: Stage, total: u64| {
            clock.start(stage);
            progress.stage(&object.name, stage, total);
        };
        let baked = prepared.bake_instance(
            object,
            unit.uvs(first_uvs.as_ref()),
            &mut |s, total| stage(&mut clock, s, total),
            &|done| progress.advance(done),
        )?;
        let BakedObject {
            inputs,
            plan,
            map,
            texels_covered,
            counts,
            memory,
            fallback,
        } = baked;
        warnings.extend(fallback);
        let coverage = texels_covered as f64 / config.size.texels() as f64;
        // Instances share their mesh's UVs, hence its coverage: one warning.
        if coverage < LOW_COVERAGE && unit.is_first() {
            let w = format!(
                "mesh {:?} covers {:.1}% of its {} map's texels (below {:.0}%): most of the map is gutter",
                object.name,
                (1000.0 * coverage).floor() / 10.0,
                config.size,
                100.0 * LOW_COVERAGE
            );
            log::warn!("{w}: {}", config.input.display());
            warnings.push(w);
        }
        stage(&mut clock, Stage::Write, 0);
        let maps = write::write_maps(
            &config.output_dir,
            &object.name,
            &map,
            &config.write,
            &mut |p| written.push(p),
        )?;
        instances::add_baked(&mut baked_meshes, &unit, object, &inputs.uvs, &map, config)?;
        if unit.lends_uvs() {
            first_uvs = Some(inputs.uvs.clone());
        }
        clock.stop();
        let occluders = inputs.occluders.len() as u64;
        reports.push(ObjectReport {
            stage_times: clock.since(&before),
            name: object.name.clone(),
            instance: unit.instance(),
            triangles: object.triangle_count(),
            occluders: inputs.occluders.len(),
            texels_covered,
            coverage,
            pairs: plan.texel_pairs(),
            counts,
            pairs_exhaustive: texels_covered as u64 * occluders,
            pairs_quads: plan.quad_pairs(config.size.get()),
            pairs_seed_quads: config.size.texels() as u64 * occluders,
            charts: inputs.uvs.charts,
            maps,
            memory_estimate: memory.map(|m| m.total),
        });
    }
    cancelled()?;
    let glb = match config.write.glb {
        Some(_) => {
            progress.stage("", Stage::Write, 0);
            clock.start(Stage::Write);
            let summary =
                crate::io::glb_out::write_baked_glb(&config.input, &baked_meshes, &glb_path)?;
            written.files.extend(summary.files);
            for w in &summary.warnings {
                log::warn!("{w}: {}", config.input.display());
            }
            warnings.extend(summary.warnings);
            Some(glb_path)
        }
        None => None,
    };
    clock.stop();
    Ok(BakeReport {
        stage_times: clock.since(&[Duration::ZERO; Stage::ALL.len()]),
        files: written.keep(),
        objects: reports,
        glb,
        backend: config.occlusion.describe(evaluator),
        max_distance: prepared.delta.finite(),
        warnings,
        memory_budget: prepared.budget,
        peak_resident: memory::peak_resident(),
    })
}

fn cancelled() -> Result<(), BakeError> {
    if crate::cancel::requested() {
        Err(BakeError::Cancelled)
    } else {
        Ok(())
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}
