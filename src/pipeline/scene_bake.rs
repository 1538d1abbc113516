//! One scene made ready for its objects ([`SceneBake`]: δ resolved, the
//! scene's occluders and a high-to-low bake's high model gathered once) and
//! one object through the stages from unwrap to the bent normals
//! ([`SceneBake::bake_instance`]).
//!
//! Why apart from [`super`]: that module strings files, objects and outputs
//! together (reports, warnings, what is written and removed again); this one
//! is the per-object order of the stages, which tests and tools call alone.

use aobake_shaders::AoParams;
use glam::Vec3;

use super::cancelled;
use crate::config::{BakeConfig, OccluderScope};
use crate::distance::Delta;
use crate::error::BakeError;
use crate::estimate::{MemoryEstimate, ObjectCounts};
use crate::map::AoMap;
use crate::memory::{self, Budget, Bytes};
use crate::progress::Stage;
use crate::scene::{Aabb, Object, Scene};
use crate::stages::evaluate::sides::Parts;
use crate::stages::evaluate::{
    EvalError, EvalInputs, Evaluated, Evaluator, PairCounts, TexelGBuffer,
};
use crate::stages::gbuffer::UvTriangle;
use crate::stages::load;
use crate::stages::pad;
use crate::stages::plan::{self, CullPlan, RayTiles};
use crate::stages::transfer::model::HighModel;
use crate::stages::transfer::{self, Transferred};
use crate::stages::unwrap::{self, ObjectUvs};

/// One object's inputs to the gbuffer, plan and evaluate stages.
#[derive(Clone, Debug)]
pub struct ObjectInputs {
    /// Bake UVs.
    pub uvs: ObjectUvs,
    /// Receiver triangles (UVs + world positions).
    pub receivers: Vec<UvTriangle>,
    /// Occluder triangles, world space, then the flipped copies of their
    /// open parts' back faces where the method counts back faces.
    pub occluders: Vec<[Vec3; 3]>,
    /// Where those copies start (`occluders.len()` without them).
    pub copies_from: usize,
    /// Epsilons (relative to the object's size), offset and 1/δ.
    pub params: AoParams,
    /// δ, world units.
    pub delta: Delta,
    /// The size that epsilons and ray offsets are relative to, world units.
    pub object_size: f32,
    /// A high-to-low bake's G-buffer, moved onto the high surface (set by
    /// [`SceneBake::transfer`]; None otherwise).
    pub high_texels: Option<Transferred>,
}

impl ObjectInputs {
    /// What the plan bounds its tiles by: the moved texels of a high-to-low
    /// bake, else the receiver triangles.
    pub fn plan_receivers(&self) -> plan::Receivers<'_> {
        match &self.high_texels {
            Some(t) => plan::Receivers::Texels(&t.texels),
            None => plan::Receivers::Triangles(&self.receivers),
        }
    }

    /// The CPU G-buffer of these receivers: the moved one of a high-to-low
    /// bake, else the receiver triangles rasterised.
    pub fn cpu_gbuffer(&self, size: crate::map::MapSize) -> crate::stages::gbuffer::TexelBuffer {
        match &self.high_texels {
            Some(t) => t.texels.clone(),
            None => crate::stages::gbuffer::rasterize_map(size, &self.receivers),
        }
    }

    /// What the evaluate stage reads, with `plan`.
    pub fn eval_inputs<'a>(&'a self, plan: &'a CullPlan) -> EvalInputs<'a> {
        EvalInputs {
            occluders: &self.occluders,
            copies_from: self.copies_from,
            params: self.params,
            plan,
            delta: self.delta,
            object_size: self.object_size,
        }
    }

    /// The tiles that rays evaluate instead of the sum, as `config`'s
    /// method chooses them (made once, for the estimate and the plan).
    pub fn ray_tiles(&self, config: &BakeConfig, receivers: plan::Receivers<'_>) -> RayTiles {
        plan::choose_rays(
            config.size,
            receivers,
            &self.occluders,
            &self.params,
            self.delta,
            config.occlusion.plan_options(),
        )
    }

    /// The number of plan triples [`ObjectInputs::plan`] will make with
    /// `ray_tiles`, sampled.
    pub fn estimate_triples(
        &self,
        config: &BakeConfig,
        receivers: plan::Receivers<'_>,
        ray_tiles: &RayTiles,
    ) -> u64 {
        plan::estimate_triples(
            config.size,
            receivers,
            &self.occluders,
            &self.params,
            self.delta,
            config.occlusion.plan_options().cull,
            ray_tiles,
        )
    }

    /// The plan stage for these inputs, culling and choosing as `config`'s
    /// method asks.
    pub fn plan(&self, config: &BakeConfig) -> CullPlan {
        let receivers = self.plan_receivers();
        self.plan_chosen(config, receivers, self.ray_tiles(config, receivers))
    }

    /// [`ObjectInputs::plan`] with the method choice `ray_tiles` made (by
    /// [`ObjectInputs::ray_tiles`]).
    pub fn plan_chosen(
        &self,
        config: &BakeConfig,
        receivers: plan::Receivers<'_>,
        ray_tiles: RayTiles,
    ) -> CullPlan {
        plan::plan_chosen(
            config.size,
            receivers,
            &self.occluders,
            &self.params,
            self.delta,
            config.occlusion.plan_options().cull,
            ray_tiles,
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
    /// Every triangle of every instance (only for [`OccluderScope::Scene`]),
    scene_occluders: Vec<[Vec3; 3]>,
    /// Their connected parts, where the method copies back faces
    /// ([`crate::stages::evaluate::sides`]).
    scene_parts: Option<Parts>,
    /// The memory the bake may use (None: no check).
    pub budget: Option<Budget>,
    /// The high-poly model of a high-to-low bake.
    high: Option<HighModel>,
}

impl<'a> SceneBake<'a> {
    /// A high-to-low bake's cage distance, world units (None without `--high`).
    pub fn cage(&self) -> Option<f32> {
        self.high.as_ref().map(|h| h.cage)
    }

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
        let high = match &config.high {
            Some(h) => Some(HighModel::new(
                &load::load(&h.path)?,
                h.matching,
                h.cage.resolve(scene.bounds.diagonal()),
            )),
            None => None,
        };
        let scene_occluders = match config.occluders {
            _ if high.is_some() => Vec::new(),
            OccluderScope::Scene => scene
                .objects
                .iter()
                .flat_map(|o| o.all_instance_triangles())
                .collect(),
            OccluderScope::SelfOnly => Vec::new(),
        };
        let scene_parts = config
            .occlusion
            .copies_back_faces()
            .then(|| Parts::of(&scene_occluders));
        Ok(SceneBake {
            scene,
            config,
            evaluator,
            delta,
            scene_occluders,
            scene_parts,
            budget: config.memory.budget(),
            high,
        })
    }

    /// What `object`'s stages will allocate (`triples`: the plan's size, 0
    /// when not yet known).
    pub fn counts(&self, object: &Object, triples: u64) -> ObjectCounts {
        let triangles = object.triangle_count() as u64;
        // Flipped copies of back faces at most double the occluders.
        let sides = 1 + self.config.occlusion.copies_back_faces() as u64;
        ObjectCounts {
            triangles,
            unwrap: !matches!(self.config.uv, crate::stages::unwrap::UvSource::Existing(_)),
            occluders: match self.config.occluders {
                _ if self.high.is_some() => {
                    self.high.as_ref().map_or(0, |h| h.triangles.len()) as u64 * sides
                }
                OccluderScope::Scene => self.scene_occluders.len() as u64 * sides,
                OccluderScope::SelfOnly => triangles * sides,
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
        let params = AoParams::for_scene(extent, self.delta.finite());
        // Back faces' copies sit behind their originals by this receiver's offset.
        let sided = |t, parts, receivers: &[[Vec3; 3]]| {
            config
                .occlusion
                .sided_occluders(t, parts, receivers, params.offset)
        };
        let (occluders, copies_from) = match (config.occluders, &self.high) {
            // A high-to-low bake's texels lie on the high surface.
            (_, Some(h)) => sided(h.triangles.clone(), None, &h.triangles),
            (OccluderScope::SelfOnly, None) => sided(own.clone(), None, &own),
            (OccluderScope::Scene, None) => sided(
                self.scene_occluders.clone(),
                self.scene_parts.as_ref(),
                &own,
            ),
        };
        ObjectInputs {
            uvs,
            receivers,
            occluders,
            copies_from,
            params,
            delta: self.delta,
            object_size: extent,
            high_texels: None,
        }
    }

    /// The transfer stage of a high-to-low bake: `inputs`' texels moved onto
    /// the high surface (nothing to do without `--high`). With name matching,
    /// a warning when `object` matches no high mesh (the whole model is used).
    pub fn transfer(&self, object: &Object, inputs: &mut ObjectInputs) -> Option<String> {
        let high = self.high.as_ref()?;
        let size = self.config.size;
        let low = crate::stages::gbuffer::rasterize_map(size, &inputs.receivers);
        let normals = transfer::texel_normals(object, &inputs.uvs, size);
        let (surface, matched) = high.surface_for(&object.name);
        inputs.high_texels = Some(transfer::transfer(&low, &normals, surface, high.cage));
        (high.by_names() && !matched).then(|| {
            format!(
                "mesh {:?} matches no high-poly mesh by name (<name>_low with <name>_high); its texels look for the whole high model",
                object.name
            )
        })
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
        let mut inputs = match uvs {
            Some(uvs) => self.inputs_with(object, uvs),
            None => self.inputs(object)?,
        };
        on_stage(Stage::GBuffer, 0);
        let unmatched = self.transfer(object, &mut inputs);
        if let Some(w) = &unmatched {
            log::warn!("{w}: {}", self.scene.path.display());
        }
        let gbuffer = match &inputs.high_texels {
            Some(_) => TexelGBuffer::Cpu(inputs.cpu_gbuffer(config.size)),
            None => config
                .occlusion
                .gbuffer(evaluator, config.size, &inputs.receivers),
        };
        on_stage(Stage::Plan, 0);
        // The tiles' bounds once, for the choice, the estimate and the plan.
        let of = inputs.plan_receivers();
        let bounds = of.map_tiles(config.size);
        let receivers = plan::Receivers::Known {
            of: &of,
            size: config.size.get(),
            bounds: &bounds,
        };
        let ray_tiles = inputs.ray_tiles(config, receivers);
        // The plan's size, sampled, before the plan and the sum allocate.
        let memory = match self.budget {
            Some(_) => {
                let triples = inputs.estimate_triples(config, receivers, &ray_tiles);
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
        let plan = inputs.plan_chosen(config, receivers, ray_tiles);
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
                let gbuffer = TexelGBuffer::Cpu(inputs.cpu_gbuffer(config.size));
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
        let bent = config.bent.map(|options| {
            on_stage(Stage::Bent, config.size.edge() as u64);
            self.bent_normals(object, &inputs, &options, &|done, _| advance(done))
        });
        cancelled()?;
        Ok(BakedObject {
            inputs,
            plan,
            map,
            texels_covered,
            counts,
            memory,
            fallback,
            unmatched,
            bent,
        })
    }
}

impl SceneBake<'_> {
    /// The bent-normal stage for `object`, on a CPU G-buffer of its receivers
    /// (the rays read one), with the method's visibility rule.
    pub fn bent_normals(
        &self,
        object: &Object,
        inputs: &ObjectInputs,
        options: &crate::stages::bent::BentOptions,
        progress: &(dyn Fn(u64, u64) + Sync),
    ) -> crate::stages::bent::BentMap {
        let gbuffer = inputs.cpu_gbuffer(self.config.size);
        let bent_inputs = crate::stages::bent::BentInputs {
            object,
            uvs: &inputs.uvs,
            gbuffer: &gbuffer,
            // The originals: bent rays test both sides themselves.
            occluders: &inputs.occluders[..inputs.copies_from],
            backfaces: self.config.occlusion.backfaces(),
            delta: self.delta,
            object_size: inputs.object_size,
            instance: object.instances[0],
        };
        crate::stages::bent::bake(&bent_inputs, options, self.config.padding, progress)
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
    /// The warning, when name matching found no high mesh for this object.
    pub unmatched: Option<String>,
    /// Its padded bent normals (`--bent-normals`).
    pub bent: Option<crate::stages::bent::BentMap>,
}
