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
//! method ([`Occlusion`](crate::stages::evaluate::Occlusion)) for every method-dependent choice rather than
//! deciding any itself. Outputs are written per object as soon as that object
//! is done (each file atomically), and if anything fails later every file this
//! run wrote is removed again, so a failed bake leaves the output folder as it
//! found it.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::config::BakeConfig;
use crate::error::BakeError;
use crate::memory::{self, Budget, Bytes};
use crate::progress::{Progress, Stage};
use crate::scene::Scene;
use crate::stages::evaluate::{Evaluator, PairCounts};
use crate::stages::load;
use crate::stages::write;
use crate::written::WrittenFiles;

mod clock;
mod instances;
mod scene_bake;
use clock::Clock;
pub use instances::InstanceRef;
pub use scene_bake::{BakedObject, ObjectInputs, SceneBake};

/// The share of a map's texels below which a bake warns that the map is
/// mostly gutter (UVs from a dense unwrap, or an existing set that uses a
/// small part of the texture).
pub const LOW_COVERAGE: f64 = 0.3;

/// The share of a high-to-low bake's texels that may miss the high surface
/// before the bake warns (a few texels along open borders are normal).
pub const MISSED_HIGH: f64 = 0.01;

/// What was baked for one object.
#[derive(Clone, Debug)]
pub struct ObjectReport {
    /// Object (mesh, or mesh instance) name, as used in file names.
    pub name: String,
    /// The mesh and the instance (node) the map was baked for, and the nodes that show it.
    pub instance: InstanceRef,
    /// Valid triangles of the object.
    pub triangles: usize,
    /// Occluder triangles evaluated per texel (with the flipped copies of
    /// open parts where back faces count, `stages::evaluate::sides`).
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
    /// The bent-normal maps (`--bent-normals`).
    pub bent: Option<BentReport>,
    /// High-to-low: covered texels whose cage ray met no high surface (padded).
    pub transfer_missed: Option<usize>,
    /// Wall time per stage for this object (load and the glTF are counted in the bake's totals only).
    pub stage_times: Vec<(Stage, Duration)>,
    /// The estimated peak resident memory of the bake while this object
    /// was baked (None: no memory check).
    pub memory_estimate: Option<Bytes>,
}

/// What the bent-normal stage made of one object.
#[derive(Clone, Debug)]
pub struct BentReport {
    /// The EXR and the PNG.
    pub files: write::BentFiles,
    /// Their frame.
    pub space: crate::stages::bent::BentSpace,
    /// Covered texels where every direction was blocked.
    pub closed: usize,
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
    /// The method and its backend, e.g. `gpu: <adapter>` or `cpu (<threads> threads)`.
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
    /// High-to-low: the high-poly file.
    pub high: Option<PathBuf>,
    /// High-to-low: the cage distance, world units.
    pub cage: Option<f32>,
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
            unmatched,
            bent,
        } = baked;
        warnings.extend(fallback);
        warnings.extend(unmatched);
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
        if let Some(t) = inputs.high_texels.as_ref().filter(|t| t.missed > 0) {
            let share = t.missed as f64 / (texels_covered + t.missed) as f64;
            if share > MISSED_HIGH {
                let w = format!(
                    "{:.1}% of mesh {:?}'s texels found no high-poly surface within the cage ({} texels, padded from their neighbours): raise --cage-distance",
                    100.0 * share,
                    object.name,
                    t.missed
                );
                log::warn!("{w}: {}", config.input.display());
                warnings.push(w);
            }
        }
        stage(&mut clock, Stage::Write, 0);
        let maps = write::write_maps(
            &config.output_dir,
            &object.name,
            &map,
            &config.write,
            &mut |p| written.push(p),
        )?;
        let bent_files = match &bent {
            Some(b) => Some(write::write_bent(
                &config.output_dir,
                &object.name,
                b,
                &mut |p| written.push(p),
            )?),
            None => None,
        };
        let bent_space = config.bent.map(|o| o.space).unwrap_or_default();
        let bent_map = bent.as_ref().map(|b| (b, bent_space));
        instances::add_baked(
            &mut baked_meshes,
            &unit,
            object,
            &inputs.uvs,
            &map,
            bent_map,
            config,
        )?;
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
            bent: bent.map(|b| BentReport {
                files: bent_files.expect("written with the map"),
                space: bent_space,
                closed: b.closed,
            }),
            memory_estimate: memory.map(|m| m.total),
            transfer_missed: inputs.high_texels.as_ref().map(|t| t.missed),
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
        high: config.high.as_ref().map(|h| h.path.clone()),
        cage: prepared.cage(),
    })
}

pub(super) fn cancelled() -> Result<(), BakeError> {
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
