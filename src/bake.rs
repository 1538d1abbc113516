//! The bake pipeline: load → UVs → texel G-buffer → occlusion → padding → write.
//!
//! Outputs are written per object as soon as that object is done (each file
//! atomically), and if anything fails later every file this run wrote is
//! removed again, so a failed bake leaves the output folder as it found it.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use aobake_shaders::AoParams;
use glam::Vec3;

use crate::cull::{self, CullMode, CullPlan};
pub use crate::evaluate::{raytrace_object, Evaluator, ObjectBake};
use crate::glb_out::{self, BakedMesh, BakedPrimitive, PrimitiveUv};
use crate::maps_out::{self, PngDepth};
use crate::overlap::OverlapMode;
use crate::padding::{self, PaddingOptions};
use crate::progress::{Progress, Stage};
use crate::raytrace::RayOptions;
use crate::scene::{self, Aabb, Scene};
use crate::texel_raster::UvTriangle;
use crate::uv::{self, ObjectUvs, UvSource};
use crate::BakeError;

/// Maximum obscurance distance δ of the falloff g_P.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MaxDistance {
    /// A fraction of the scene's bounding-box diagonal (`10%` = 0.1).
    SceneFraction(f32),
    /// World units.
    World(f32),
    /// δ = ∞: g_P omitted, one-sided test kept (spec §3.5).
    Infinite,
}

impl Default for MaxDistance {
    fn default() -> Self {
        MaxDistance::SceneFraction(0.1)
    }
}

impl std::str::FromStr for MaxDistance {
    type Err = String;

    /// Parses world units (`0.5`), a percentage of the scene diagonal (`10%`) or `inf`.
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        if t.eq_ignore_ascii_case("inf") || t.eq_ignore_ascii_case("infinite") {
            return Ok(MaxDistance::Infinite);
        }
        if let Some(p) = t.strip_suffix('%') {
            let v: f32 = p
                .trim()
                .parse()
                .map_err(|_| format!("not a percentage: {s:?}"))?;
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("percentage must be > 0, got {s:?}"));
            }
            return Ok(MaxDistance::SceneFraction(v / 100.0));
        }
        let v: f32 = t.parse().map_err(|_| {
            format!("expected world units (0.5), a percentage (10%) or inf, got {s:?}")
        })?;
        if !(v > 0.0 && v.is_finite()) {
            return Err(format!("distance must be > 0, got {s:?}"));
        }
        Ok(MaxDistance::World(v))
    }
}

/// Which triangles occlude an object's texels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OccluderScope {
    /// Only the object's own triangles: what the runtime compositor expects.
    #[default]
    SelfOnly,
    /// Every triangle of every instance in the scene (fully static assets).
    Scene,
}

/// Where the occlusion sum is evaluated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// The GPU when a hardware adapter exists, else the CPU (see README).
    #[default]
    Auto,
    /// wgpu; any adapter, lavapipe included.
    Gpu,
    /// The Rust reference on all cores (rayon).
    Cpu,
}

/// How occlusion is computed.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Method {
    /// Analytic Ambient Occlusion Volumes (the default).
    #[default]
    Aov,
    /// Cosine-weighted ray tracing with binary visibility (CPU), as a reference.
    Raytrace(RayOptions),
}

/// Everything one bake needs. Fields are public; start from `Default`.
#[derive(Clone, Debug)]
pub struct BakeConfig {
    /// The glTF/GLB to bake.
    pub input: PathBuf,
    /// Folder for the maps and the baked GLB (created if missing).
    pub output_dir: PathBuf,
    /// Map width and height in texels, 16..=8192. Default 1024.
    pub size: u32,
    /// Bake UVs: unwrap (default) or an existing set.
    pub uv: UvSource,
    /// Falloff distance δ. Default 10% of the scene diagonal.
    pub max_distance: MaxDistance,
    /// Occluders per object. Default: the object itself.
    pub occluders: OccluderScope,
    /// Evaluation backend. Default auto.
    pub backend: Backend,
    /// PNG bit depth. Default 8.
    pub png_depth: PngDepth,
    /// Padding stage options.
    pub padding: PaddingOptions,
    /// Write `<stem>.baked.glb`. Default true.
    pub write_glb: bool,
    /// Pair culling. Default tiles (exact: culled pairs contribute 0).
    pub cull: CullMode,
    /// AOV: how occluders that hide one another combine. Default `None`, the
    /// seed's sum; `Compensate` uses the bracket of `overlap`.
    pub overlap: OverlapMode,
    /// Analytic AOV (default) or the ray-traced reference.
    pub method: Method,
    /// Also store per-vertex accessibility (the map sampled at each vertex's
    /// bake UV) as the attribute `_AO` in the baked glTF. Default false.
    pub vertex_ao: bool,
    /// Write occlusion into the R channel of each baked material's
    /// metallicRoughness texture (ORM) instead of a separate image, where its
    /// UVs allow; else a separate image with a warning. Default false.
    pub pack_orm: bool,
}

impl Default for BakeConfig {
    fn default() -> Self {
        BakeConfig {
            input: PathBuf::new(),
            output_dir: PathBuf::from("out"),
            size: 1024,
            uv: UvSource::default(),
            max_distance: MaxDistance::default(),
            occluders: OccluderScope::default(),
            backend: Backend::default(),
            png_depth: PngDepth::default(),
            padding: PaddingOptions::default(),
            write_glb: true,
            cull: CullMode::default(),
            overlap: OverlapMode::default(),
            method: Method::default(),
            vertex_ao: false,
            pack_orm: false,
        }
    }
}

/// What was baked for one object.
#[derive(Clone, Debug)]
pub struct ObjectReport {
    /// Object (mesh) name, as used in file names.
    pub name: String,
    /// Valid triangles of the object.
    pub triangles: usize,
    /// Occluder triangles evaluated per texel.
    pub occluders: usize,
    /// Texels covered by the object's UVs.
    pub texels_covered: usize,
    /// (covered texel, triangle) pairs evaluated after culling.
    pub pairs: u64,
    /// (covered texel, triangle) pairs of the exhaustive method.
    pub pairs_exhaustive: u64,
    /// Texel-occluder pairs of the tile quads the GPU backend rasterises, every
    /// texel of a planned tile counted, covered or not.
    pub pairs_quads: u64,
    /// `size² × occluders`: the texels of the seed's one fullscreen quad per
    /// occluder (the "triangles × texels").
    pub pairs_seed_quads: u64,
    /// Evaluated pairs whose term was non-zero (CPU backend only).
    pub useful_pairs: Option<u64>,
    /// Planned pairs that got past the occlusion function's early outs (front
    /// test, falloff, tangent-plane clip) to the clipped Lambert sum, the
    /// expensive part (CPU backend only; with `--cull none`, every pair).
    pub evaluated_pairs: Option<u64>,
    /// UV charts (0 when an existing set was used).
    pub charts: u32,
    /// The EXR map written.
    pub exr: PathBuf,
    /// The PNG map written.
    pub png: PathBuf,
    /// Wall time per stage for this object (load and the GLB are counted in the bake's totals only).
    pub stage_times: Vec<(Stage, Duration)>,
}

/// What a bake did.
#[derive(Clone, Debug)]
pub struct BakeReport {
    /// Per object.
    pub objects: Vec<ObjectReport>,
    /// The baked GLB, if written.
    pub glb: Option<PathBuf>,
    /// Wall time per stage, summed over objects.
    pub stage_times: Vec<(Stage, Duration)>,
    /// "gpu: <adapter>" or "cpu (<threads> threads)".
    pub backend: String,
    /// δ used, world units (None = infinite).
    pub max_distance: Option<f32>,
    /// Repairs made while loading, one line each.
    pub warnings: Vec<String>,
    /// Every file this bake wrote, in the order written.
    pub files: Vec<PathBuf>,
}

/// Removes the files of a failed run (and the output folder, if the run created
/// it and it is empty again) unless disarmed by clearing both.
struct WrittenFiles(Vec<PathBuf>, Option<PathBuf>);

impl Drop for WrittenFiles {
    fn drop(&mut self) {
        for p in &self.0 {
            let _ = std::fs::remove_file(p);
        }
        if let Some(dir) = &self.1 {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

/// Resolves δ in world units (None = infinite).
pub fn resolve_max_distance(d: MaxDistance, scene_bounds: &Aabb) -> Option<f32> {
    match d {
        MaxDistance::SceneFraction(f) => Some(f * scene_bounds.diagonal()),
        MaxDistance::World(w) => Some(w),
        MaxDistance::Infinite => None,
    }
}

/// What the occlusion stage of one object reads.
#[derive(Clone, Debug)]
pub struct ObjectInputs {
    /// Bake UVs.
    pub uvs: ObjectUvs,
    /// Receiver triangles (UVs + world positions).
    pub receivers: Vec<UvTriangle>,
    /// Occluder triangles, world space.
    pub occluders: Vec<[Vec3; 3]>,
    /// Epsilons (relative to the object's size), offset and δ.
    pub params: AoParams,
    /// Which occluders each tile of the map evaluates.
    pub plan: CullPlan,
    /// The size that epsilons and ray offsets are relative to, world units.
    pub object_size: f32,
}

/// Every triangle of every instance of the scene, for `OccluderScope::Scene`.
pub fn scene_occluders(scene: &Scene) -> Vec<[Vec3; 3]> {
    scene
        .objects
        .iter()
        .flat_map(|o| o.all_instance_triangles())
        .collect()
}

/// Builds the UVs, receivers, occluders and parameters of `object`.
/// `scene_occluders` is only read for `OccluderScope::Scene`; `before_cull`
/// is called when the UVs are done and the cull plan starts.
pub fn object_inputs(
    scene: &Scene,
    object: &scene::Object,
    config: &BakeConfig,
    delta: Option<f32>,
    scene_occluders: &[[Vec3; 3]],
    before_cull: impl FnOnce(),
) -> Result<ObjectInputs, BakeError> {
    let uvs = uv::bake_uvs(object, &config.uv, config.size).map_err(|source| BakeError::Uv {
        path: scene.path.clone(),
        source,
    })?;
    let receivers: Vec<UvTriangle> = uvs.uv_triangles().collect();
    let own: Vec<[Vec3; 3]> = object.world_triangles().collect();
    // Epsilons follow the receiver object's size (spec §6.6), and its distance from
    // the origin: f32 positions far from it carry proportionally larger errors.
    let bounds = Aabb::of_triangles(&own);
    let far = bounds.min.abs().max(bounds.max.abs()).max_element();
    let extent = bounds.diagonal().max(0.05 * far).max(f32::MIN_POSITIVE);
    let occluders = match config.occluders {
        OccluderScope::SelfOnly => own,
        OccluderScope::Scene => scene_occluders.to_vec(),
    };
    let params = AoParams::for_scene(extent, delta);
    before_cull();
    // The ray tracer reads no plan: the one-tile plan of `--cull none` costs a
    // pass over the occluders instead of occluders × tiles.
    let cull = match config.method {
        Method::Aov => config.cull,
        Method::Raytrace(_) => CullMode::None,
    };
    let plan = cull::plan(config.size, &receivers, &occluders, &params, cull);
    Ok(ObjectInputs {
        uvs,
        receivers,
        occluders,
        params,
        plan,
        object_size: extent,
    })
}

/// Bakes `config.input` into `config.output_dir`.
pub fn bake(config: &BakeConfig, progress: &dyn Progress) -> Result<BakeReport, BakeError> {
    // The ray-traced reference runs on the CPU: no device needed.
    let backend = match config.method {
        Method::Aov => config.backend,
        Method::Raytrace(_) => Backend::Cpu,
    };
    let evaluator = Evaluator::new(backend)?;
    bake_with(config, &evaluator, progress)
}

/// [`bake`] with a backend the caller keeps (tests and batch runs reuse one device).
pub fn bake_with(
    config: &BakeConfig,
    evaluator: &Evaluator,
    progress: &dyn Progress,
) -> Result<BakeReport, BakeError> {
    if !(16..=8192).contains(&config.size) {
        return Err(BakeError::Config(format!(
            "--size must be within 16..=8192, got {}",
            config.size
        )));
    }
    let mut times: Vec<(Stage, Duration)> =
        Stage::ALL.iter().map(|&s| (s, Duration::ZERO)).collect();
    let mut clock = Clock {
        times: &mut times,
        current: None,
    };

    progress.stage("", Stage::Load, 0);
    clock.start(Stage::Load);
    let scene: Scene = scene::load(&config.input)?;
    let mut warnings = scene.warnings.lines();
    for w in &warnings {
        log::warn!("{w}: {}", config.input.display());
    }
    let delta = resolve_max_distance(config.max_distance, &scene.bounds);
    if let Some(d) = delta {
        if !(d.is_finite() && d > 0.0) {
            return Err(BakeError::Config(format!(
                "max distance must be a positive finite length, got {d}"
            )));
        }
    }
    let stem = config
        .input
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scene")
        .to_owned();
    // A .gltf gives a .gltf (+ .bin), a .glb a .glb.
    let gltf_in = config
        .input
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf"));
    let glb_path = config.output_dir.join(format!(
        "{stem}.baked.{}",
        if gltf_in { "gltf" } else { "glb" }
    ));
    if same_file(&glb_path, &config.input) {
        return Err(BakeError::Config(format!(
            "the output would overwrite the input: {}",
            config.input.display()
        )));
    }
    let created_dir = (!config.output_dir.exists()).then(|| config.output_dir.clone());
    std::fs::create_dir_all(&config.output_dir).map_err(|source| BakeError::Write {
        path: config.output_dir.clone(),
        source: source.into(),
    })?;
    let scene_occluders = match config.occluders {
        OccluderScope::Scene => scene_occluders(&scene),
        OccluderScope::SelfOnly => Vec::new(),
    };

    let mut written = WrittenFiles(Vec::new(), created_dir);
    let mut reports = Vec::new();
    let mut baked_meshes = Vec::new();
    for object in &scene.objects {
        if crate::cancel::requested() {
            return Err(BakeError::Cancelled);
        }
        clock.stop();
        let before: Vec<Duration> = clock.times.iter().map(|t| t.1).collect();
        progress.stage(&object.name, Stage::Unwrap, 0);
        clock.start(Stage::Unwrap);
        let inputs = object_inputs(&scene, object, config, delta, &scene_occluders, || {
            progress.stage(&object.name, Stage::Cull, 0);
            clock.start(Stage::Cull);
        })?;
        let (uvs, receivers, occluders, params) = (
            &inputs.uvs,
            &inputs.receivers,
            &inputs.occluders[..],
            inputs.params,
        );
        let plan = &inputs.plan;
        let mut on_stage = |stage: Stage, total: u64| {
            clock.start(stage);
            progress.stage(&object.name, stage, total);
        };
        let advance = |done: u64, _total: u64| progress.advance(done);
        let result = match &config.method {
            Method::Aov => evaluator.evaluate(
                config.size,
                receivers,
                occluders,
                params,
                plan,
                &mut on_stage,
                &advance,
            )?,
            Method::Raytrace(opts) => {
                raytrace_object(config.size, &inputs, opts, delta, &mut on_stage, &advance)
            }
        };

        if crate::cancel::requested() {
            return Err(BakeError::Cancelled);
        }
        progress.stage(&object.name, Stage::Padding, 0);
        clock.start(Stage::Padding);
        let mut map = match config.method {
            Method::Aov => crate::overlap::accessibility(config.overlap, &result.sum, &result.max),
            Method::Raytrace(_) => result.accessibility,
        };
        let texels_covered = result.covered.iter().filter(|&&c| c).count();
        if config.padding.enabled {
            padding::push_pull(
                &mut map,
                &result.covered,
                config.size as usize,
                config.size as usize,
            );
        }

        progress.stage(&object.name, Stage::Write, 0);
        clock.start(Stage::Write);
        let n = config.size as usize;
        let exr = config.output_dir.join(format!("{}.ao.exr", object.name));
        let png = config.output_dir.join(format!("{}.ao.png", object.name));
        maps_out::write_exr(&exr, &map, n, n)?;
        written.0.push(exr.clone());
        maps_out::write_png(&png, &map, n, n, config.png_depth)?;
        written.0.push(png.clone());
        // The coverage mask: which texels the bake computed (the rest is padding),
        // for `aobake compare --mask`.
        let coverage = config
            .output_dir
            .join(format!("{}.coverage.png", object.name));
        crate::compare::write_mask_png(&coverage, &result.covered, n, n)?;
        written.0.push(coverage);
        if config.write_glb {
            baked_meshes.push(baked_mesh(object, uvs, &map, config)?);
        }
        clock.stop();
        let stage_times = clock
            .times
            .iter()
            .zip(&before)
            .map(|(&(s, t), &b)| (s, t - b))
            .collect();
        reports.push(ObjectReport {
            stage_times,
            name: object.name.clone(),
            triangles: object.triangle_count(),
            occluders: occluders.len(),
            texels_covered,
            pairs: plan.texel_pairs(),
            useful_pairs: result.useful_pairs,
            evaluated_pairs: result.evaluated_pairs,
            pairs_exhaustive: texels_covered as u64 * occluders.len() as u64,
            pairs_quads: plan.quad_pairs(config.size),
            pairs_seed_quads: (config.size as u64).pow(2) * occluders.len() as u64,
            charts: uvs.charts,
            exr,
            png,
        });
    }
    if crate::cancel::requested() {
        return Err(BakeError::Cancelled);
    }
    let glb = if config.write_glb {
        progress.stage("", Stage::Write, 0);
        clock.start(Stage::Write);
        let summary = glb_out::write_baked_glb(&config.input, &baked_meshes, &glb_path)?;
        written.0.extend(summary.files);
        for w in &summary.warnings {
            log::warn!("{w}: {}", config.input.display());
        }
        warnings.extend(summary.warnings);
        Some(glb_path)
    } else {
        None
    };
    clock.stop();
    let files = std::mem::take(&mut written.0);
    written.1 = None;
    Ok(BakeReport {
        files,
        objects: reports,
        glb,
        stage_times: times,
        backend: match &config.method {
            Method::Aov => evaluator.describe(),
            Method::Raytrace(o) => format!(
                "{} raytrace, {} rays, seed {}",
                evaluator.describe(),
                o.rays,
                o.seed
            ),
        },
        max_distance: delta,
        warnings,
    })
}

/// What the baked glTF needs of one object's bake.
fn baked_mesh(
    object: &scene::Object,
    uvs: &ObjectUvs,
    map: &[f32],
    config: &BakeConfig,
) -> Result<BakedMesh, BakeError> {
    let n = config.size as usize;
    let primitives = uvs
        .primitives
        .iter()
        .map(|p| {
            let uv = match (&p.xref, uvs.existing_set) {
                (None, Some(set)) => PrimitiveUv::Existing { set },
                _ => PrimitiveUv::Unwrapped {
                    xref: p.xref.clone().unwrap_or_default(),
                    uvs: p.uvs.clone(),
                    indices: p.triangles.iter().flatten().copied().collect(),
                },
            };
            let pack = config.pack_orm.then(|| {
                let original = object.primitives.iter().find(|q| q.index == p.primitive);
                let sets = original.map_or(&[][..], |q| &q.texcoords[..]);
                glb_out::pack_data(&uv, &p.uvs, &p.triangles, sets)
            });
            BakedPrimitive {
                primitive: p.primitive,
                vertex_ao: config
                    .vertex_ao
                    .then(|| p.uvs.iter().map(|&t| sample_bilinear(map, n, t)).collect()),
                uv,
                pack,
            }
        })
        .collect();
    Ok(BakedMesh {
        mesh: object.mesh_index,
        map_png: maps_out::encode_png(map, n, n, config.png_depth)?,
        map_name: format!("{}.ao", object.name),
        primitives,
        orm: config.pack_orm.then(|| glb_out::FloatMap {
            texels: map.to_vec(),
            size: n,
        }),
    })
}

/// Bilinear sample of a `n × n` map at glTF uv (texel centres at (i + 0.5) / n), clamped at the edges.
pub fn sample_bilinear(map: &[f32], n: usize, uv: [f32; 2]) -> f32 {
    let f = |t: f32| (t * n as f32 - 0.5).clamp(0.0, (n - 1) as f32);
    let (x, y) = (f(uv[0]), f(uv[1]));
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(n - 1), (y0 + 1).min(n - 1));
    let (tx, ty) = (x - x0 as f32, y - y0 as f32);
    let at = |i: usize, j: usize| map[j * n + i];
    let top = at(x0, y0) * (1.0 - tx) + at(x1, y0) * tx;
    let bottom = at(x0, y1) * (1.0 - tx) + at(x1, y1) * tx;
    top * (1.0 - ty) + bottom * ty
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Accumulates wall time per stage.
struct Clock<'a> {
    times: &'a mut Vec<(Stage, Duration)>,
    current: Option<(Stage, Instant)>,
}

impl Clock<'_> {
    fn start(&mut self, stage: Stage) {
        self.stop();
        self.current = Some((stage, Instant::now()));
    }

    fn stop(&mut self) {
        if let Some((s, t)) = self.current.take() {
            if let Some(e) = self.times.iter_mut().find(|(k, _)| *k == s) {
                e.1 += t.elapsed();
            }
        }
    }
}
