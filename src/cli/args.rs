//! Command line: clap arguments (raw) and their resolution into a [`BakeConfig`].
//!
//! Parsing only checks syntax and ranges; `BakeArgs::to_config` (in
//! `to_config.rs`) turns the strings into typed settings (ripgrep's low/high
//! args split), so the library never sees a string it must interpret.

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};

use aobake::batch::Shard;
use aobake::distance::DistanceError;
use aobake::memory::MemoryLimit;
use aobake::stages::bent::BentOptions;
use aobake::stages::transfer::CageDistance;
use aobake::stages::unwrap::MAX_TEXCOORD_SET;

use aobake::{MapSize, MaxDistance, RayOptions, UnionRays, UnwrapOptions};

/// Analytic ambient-occlusion baker (Ambient Occlusion Volumes) for glTF.
#[derive(Debug, Parser)]
#[command(name = "aobake", version, about, long_about = None, propagate_version = true)]
pub(crate) struct Cli {
    /// The command to run.
    #[command(subcommand)]
    pub(crate) command: Command,
    /// More log output (-v info, -vv debug); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub(crate) verbose: u8,
    /// Only errors.
    #[arg(short, long, global = true)]
    pub(crate) quiet: bool,
}

/// `aobake bake --help`'s examples, one per line as written (clap reflows doc
/// comments into paragraphs, but not this).
const BAKE_EXAMPLES: &str = "\
Examples:
  aobake bake assets/cornell-box/cornell-box.glb -o out/ --occluders scene
  aobake bake assets/ -o baked/ --jobs 2 --report baked/report.json
  aobake bake assets/ -o baked/ --shard 2/4   (CI matrix job 2 of 4)";

/// Commands.
#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Bake ambient-occlusion maps for every mesh of glTF/GLB files.
    ///
    /// Writes <OUT>/<mesh>.ao.exr (float), <OUT>/<mesh>.ao.png and
    /// <OUT>/<mesh>.coverage.png (computed texels) per mesh, and
    /// <OUT>/<input-stem>.baked.glb (a .gltf input gives .baked.gltf + .baked.bin):
    /// the input with the bake UVs and the maps as occlusionTexture, everything
    /// else kept. A texel holds accessibility: 1 = open, 0 = occluded.
    ///
    /// Several inputs, or a folder (searched recursively for .gltf/.glb), make a
    /// batch: each file's outputs go to <OUT>/<relative folder>/<stem>/. An
    /// aobake.toml at or above a file gives per-folder defaults and per-file
    /// overrides of --size, --max-distance, --occluders, --instances and
    /// --texcoord (options given on the command line win). A stamp (<stem>.aobake.json) beside the
    /// outputs records a hash of the input bytes, settings and tool version;
    /// unchanged files are skipped unless --force. One failing file never
    /// stops the others; the exit code is 1 if any failed.
    #[command(after_help = BAKE_EXAMPLES)]
    Bake(BakeArgs),
    /// Compare two accessibility maps (EXR or PNG) over covered texels.
    ///
    /// Prints the RMSE, mean signed error (A - B), p99 and max absolute error,
    /// and optionally writes a false-colour difference image (blue: A darker,
    /// red: A brighter). Use the bake's <mesh>.coverage.png as the mask.
    ///
    /// Example: aobake compare out/aov/Duck.ao.exr out/rt/Duck.ao.exr --mask out/aov/Duck.coverage.png --diff diff.png
    Compare(CompareArgs),
    /// Render a baked glTF offscreen with its occlusion maps applied, to a PNG.
    ///
    /// Works without a display (on lavapipe too). --turntable N renders N views
    /// around the model as one contact sheet.
    ///
    /// Example: aobake preview out/Duck.baked.glb -o duck.png --view lit --turntable 4
    Preview(PreviewArgs),
    /// Open a baked glTF in an interactive window.
    ///
    /// Mouse: left drag orbits, right or middle drag pans, the wheel zooms.
    /// Keys: 1 AO, 2 lit, 3 lit without AO, 4 UV charts, 5 UV coordinates,
    /// L toggles the runtime compositor (baked maps + live inter-object AOV),
    /// R resets the camera, Esc or Q quits. Needs a display (X11 or Wayland).
    ///
    /// Example: aobake view out/Duck.baked.glb
    #[cfg(feature = "viewer")]
    View(ViewArgs),
}

/// Arguments of `aobake view`.
#[cfg(feature = "viewer")]
#[derive(Debug, clap::Args)]
pub(crate) struct ViewArgs {
    /// A baked .glb/.gltf.
    pub(crate) input: PathBuf,
    /// What to show first.
    #[arg(long, value_enum, default_value_t = ViewArg::Ao)]
    pub(crate) view: ViewArg,
    /// Initial window size in pixels, WIDTHxHEIGHT [each 16..=8192].
    #[arg(long, default_value = "1280x800", value_parser = parse_wxh)]
    pub(crate) size: (u32, u32),
    /// Close after this many frames (smoke tests) [default: stay open].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub(crate) frames: Option<u32>,
    /// Start with the runtime compositor (key L): baked maps plus live inter-object AOV.
    #[arg(long)]
    pub(crate) live: bool,
    /// Falloff distance δ of the live inter-object AOV in world units; use the bake's [default: 10% of the scene diagonal, the bake's default].
    #[arg(long, value_name = "WORLD", value_parser = parse_world_distance)]
    pub(crate) max_distance: Option<f32>,
}

/// World units only: the live AOV has no scene to take a percentage of.
#[cfg(feature = "viewer")]
fn parse_world_distance(s: &str) -> Result<f32, DistanceError> {
    match s.parse::<MaxDistance>() {
        Ok(MaxDistance::World(w)) => Ok(w),
        Err(e @ DistanceError::NotPositive { .. }) => Err(e),
        _ => Err(DistanceError::NotWorldUnits { text: s.to_owned() }),
    }
}

/// What `aobake preview` shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum ViewArg {
    /// Accessibility as grey (white = open).
    Ao,
    /// Base colour x (ambient x accessibility + one directional light).
    Lit,
    /// Bake UV coordinates as colour, with a checker.
    Uv,
    /// A grid of random colours in bake UV space: chart seams and texel density.
    Charts,
    /// The bent-normal map (--bent-normals) as its colours, 0.5 + 0.5·v.
    Bent,
}

/// Arguments of `aobake preview`.
#[derive(Debug, clap::Args)]
pub(crate) struct PreviewArgs {
    /// A baked .glb/.gltf (any glTF with an occlusionTexture works).
    pub(crate) input: PathBuf,
    /// Output PNG.
    #[arg(short, long, default_value = "preview.png")]
    pub(crate) output: PathBuf,
    /// What to show.
    #[arg(long, value_enum, default_value_t = ViewArg::Ao)]
    pub(crate) view: ViewArg,
    /// Views around the model, laid out as a contact sheet [range: 1..=64].
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub(crate) turntable: u32,
    /// Size of one view in pixels, WIDTHxHEIGHT [each 16..=8192].
    #[arg(long, default_value = "800x600", value_parser = parse_wxh)]
    pub(crate) size: (u32, u32),
}

fn parse_wxh(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT (e.g. 800x600), got {s:?}"))?;
    let (w, h): (u32, u32) = match (w.trim().parse(), h.trim().parse()) {
        (Ok(w), Ok(h)) => (w, h),
        _ => {
            return Err(format!(
                "expected WIDTHxHEIGHT with whole numbers, got {s:?}"
            ))
        }
    };
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        return Err(format!(
            "width and height must be within 16..=8192, got {s:?}"
        ));
    }
    Ok((w, h))
}

/// Arguments of `aobake compare`.
#[derive(Debug, clap::Args)]
pub(crate) struct CompareArgs {
    /// Map A (.exr or .png), or a bake output folder (then every <name>.ao.exr in both folders is compared, masked by A's <name>.coverage.png).
    pub(crate) a: PathBuf,
    /// Map B (.exr or .png) of the same size, or a second bake output folder.
    pub(crate) b: PathBuf,
    /// Coverage mask PNG (texels > 0.5 are compared) [default: every texel].
    #[arg(long)]
    pub(crate) mask: Option<PathBuf>,
    /// Write a false-colour difference image (PNG).
    #[arg(long)]
    pub(crate) diff: Option<PathBuf>,
    /// Print the statistics as JSON.
    #[arg(long)]
    pub(crate) json: bool,
}

/// Occluder scope on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum OccludersArg {
    /// Only the object's own triangles (what the runtime compositor expects).
    #[value(name = "self")]
    SelfOnly,
    /// Every triangle of the scene (fully static assets).
    Scene,
}

/// Maps per mesh instance on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum InstancesArg {
    /// One map per node that uses a mesh (`<mesh>.ao.*`, then `<mesh>.1.ao.*`, ...).
    Split,
    /// One map per mesh, baked for its first instance and shown by all of them.
    Shared,
}

/// Backend on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum BackendArg {
    /// GPU if a hardware adapter exists, else CPU.
    Auto,
    /// wgpu (any adapter, including the lavapipe software rasteriser).
    Gpu,
    /// Rust reference on all CPU cores.
    Cpu,
}

/// Arguments of `aobake bake`.
#[derive(Debug, clap::Args)]
pub(crate) struct BakeArgs {
    /// Input .gltf/.glb files or folders (searched recursively).
    #[arg(required = true, num_args = 1..)]
    pub(crate) input: Vec<PathBuf>,
    /// Output folder (created if missing).
    #[arg(short, long, default_value = "out")]
    pub(crate) output: PathBuf,
    #[arg(
        long,
        default_value_t = MapSize::DEFAULT.get(),
        value_parser = clap::value_parser!(u32).range(MapSize::MIN as i64..=MapSize::MAX as i64),
        help = format!("Map width and height in texels [range: {}..={}]", MapSize::MIN, MapSize::MAX),
    )]
    pub(crate) size: u32,
    #[arg(
        long,
        value_name = "N",
        value_parser = clap::value_parser!(u32).range(0..=MAX_TEXCOORD_SET as i64),
        help = format!("Use the existing TEXCOORD_N set as bake UVs (must lie in [0,1] and not overlap) instead of unwrapping [range: 0..={MAX_TEXCOORD_SET}]"),
    )]
    pub(crate) texcoord: Option<u32>,
    #[arg(
        long,
        value_parser = clap::value_parser!(u32).range(0..=UnwrapOptions::MAX_PADDING as i64),
        help = format!("Unwrap: empty texels around each chart (charts are twice this apart). Left out, it adapts: {}, lowered to 2 or 1 (the same charts repacked) while the charts cover less than {:.0}% of the map [range: 0..={}] [default: {}]", UnwrapOptions::default().padding_texels, 100.0 * UnwrapOptions::TARGET_COVERAGE, UnwrapOptions::MAX_PADDING, UnwrapOptions::default().padding_texels),
    )]
    pub(crate) padding: Option<u32>,
    /// Unwrap: fixed texel density in texels per world unit [default: the largest that fits one map].
    #[arg(long, value_name = "TEXELS")]
    pub(crate) texels_per_unit: Option<f32>,
    /// Unwrap: faster row packing (less dense atlas).
    #[arg(long)]
    pub(crate) fast_pack: bool,
    /// Falloff distance δ: world units (e.g. 0.5), a percentage of the scene's bounding-box diagonal (e.g. 10%), or inf (no falloff).
    #[arg(long, default_value = MaxDistance::DEFAULT_TEXT, value_parser = parse_max_distance)]
    pub(crate) max_distance: MaxDistance,
    /// Which triangles occlude each mesh.
    #[arg(long, value_enum, default_value_t = OccludersArg::SelfOnly)]
    pub(crate) occluders: OccludersArg,
    /// One map per mesh instance (split) or per mesh (shared). Default: split with --occluders scene (each instance sits in its own surroundings), shared with --occluders self (rigid instances occlude themselves alike; split then bakes them anyway).
    #[arg(long, value_enum, value_name = "MODE")]
    pub(crate) instances: Option<InstancesArg>,
    /// Where to evaluate the occlusion.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub(crate) backend: BackendArg,
    /// PNG bit depth [possible values: 8, 16].
    #[arg(long, default_value_t = 8, value_parser = parse_png_bits)]
    pub(crate) png_bits: u8,
    /// Skip push-pull padding (uncovered texels then stay at 1.0).
    #[arg(long)]
    pub(crate) no_padding: bool,
    /// Do not write <input-stem>.baked.glb (.gltf for a .gltf input).
    #[arg(long)]
    pub(crate) no_glb: bool,
    /// Also store per-vertex accessibility (the map sampled at each vertex) as the attribute _AO in the baked glTF, for engines that want vertex AO.
    #[arg(long)]
    pub(crate) vertex_ao: bool,
    /// Where the baked glTF stores occlusion: a separate occlusionTexture, or orm: the R channel of each material's metallicRoughness texture (a new ORM image when it has none).
    #[arg(long, value_enum, default_value_t = PackArg::Separate)]
    pub(crate) pack: PackArg,
    /// Pair culling: tiles (evaluate an occluder only over map tiles its occlusion volume reaches and that face it; exact) or none (the seed's exhaustive method).
    #[arg(long, value_enum, default_value_t = CullArg::Tiles)]
    pub(crate) cull: CullArg,
    /// AOV: how occluders that hide one another combine. union (default): the union of their projections, exact wherever no two can overlap as seen from the texel, elsewhere the sum less what --overlap-rays rays find it counts twice; none: the seed's sum, which counts hidden occluders again; compensate: between the exact occlusion of the largest group of triangles that cannot hide each other and that sum (docs/accuracy.md). The seed's method is --falloff linear --overlap none.
    #[arg(long, value_enum, default_value_t = OverlapArg::Union)]
    pub(crate) overlap: OverlapArg,
    /// AOV with --overlap union: where a texel's first rays find occluders overlapping, the most triangles whose union it computes exactly (in closed form, no ray, no noise); a texel that sees more takes 8 × --overlap-rays rays; 0: rays only [range: 0..=4096].
    #[arg(long, default_value_t = UnionRays::default().exact, value_parser = clap::value_parser!(u32).range(0..=4096))]
    pub(crate) exact_regions: u32,
    /// AOV with --overlap union: exact (default): a texel that sees at most --exact-regions triangles takes their exact union before any ray; rays: a first look of --overlap-rays rays decides and the exact union runs only where it finds an overlap (faster; misses overlaps of small measure, which keep the sum).
    #[arg(long, value_enum, default_value_t = FirstLookArg::Exact)]
    pub(crate) first_look: FirstLookArg,
    /// AOV with --overlap union: rays per texel where occluders may overlap, to measure what the sum counts twice (texels where none can overlap take none) [range: 1..=65536].
    #[arg(long, default_value_t = UnionRays::default().rays, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub(crate) overlap_rays: u32,
    /// AOV with --overlap union and the hard cut: rays per texel in map tiles whose texels each meet more than 4 × N occluders (after culling), traced instead of summed, where the rays cost less than the sum (dense meshes); a texel whose steep directions no occluder within the max distance reaches traces fewer (down to 32), in the band below them only; 0: the sum everywhere [range: 0..=65536].
    #[arg(long, default_value_t = UnionRays::default().dense, value_parser = clap::value_parser!(u32).range(0..=65536))]
    pub(crate) dense_rays: u32,
    /// AOV with --overlap union and the hard cut: slices per texel (planes through the normal, each integrated exactly, docs/accuracy.md) where the exact union does not apply, and in map tiles whose texels each meet more than 4 × N occluders (but not more than the --dense-rays limit), sliced instead of summed, or traced where two texels of their block of 4 × 4 tiles do 1.2× less work traced; 0: rays there (the first look and 8 × --overlap-rays), and no sliced tiles [range: 0..=1024].
    #[arg(long, default_value_t = UnionRays::default().planes, value_parser = clap::value_parser!(u32).range(0..=1024))]
    pub(crate) overlap_planes: u32,
    /// AOV: the per-occluder term. hard (default): the exact term for a hard cut at the max distance (binary visibility within δ, what Blender and the ray tracer compute); linear: McGuire's falloff g_P, the seed's method, lighter at any finite distance.
    #[arg(long, value_enum, default_value_t = FalloffArg::Hard)]
    pub(crate) falloff: FalloffArg,
    /// Occlusion method: analytic AOV, or a ray-traced reference on the same texels (for comparison with `aobake compare`).
    #[arg(long, value_enum, default_value_t = MethodArg::Aov)]
    pub(crate) method: MethodArg,
    /// Raytrace: rays per texel; the standard error of a texel is at most 0.5/sqrt(N) (0.031 at 256; stratified sampling keeps it near a quarter of that) [range: 1..=65536].
    #[arg(long, default_value_t = RayOptions::default().rays, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub(crate) rays: u32,
    /// Raytrace and --overlap union: seed of the deterministic per-texel sample sequences.
    #[arg(long, default_value_t = RayOptions::default().seed)]
    pub(crate) seed: u64,
    /// The memory the bake may use: a size (8G, 512M, 1.5GiB), auto (80% of the memory available when it starts, a container's limit included) or none. A bake whose estimated peak exceeds it is refused before its large allocations, with the estimate and what to lower; --report gives the estimate against the measured peak.
    #[arg(long, default_value = "auto", value_parser = parse_memory)]
    pub(crate) max_memory: MemoryLimit,
    /// Whether a triangle's back side blocks, as its front does. count (default; with --falloff linear: ignore, the seed's one-sided AOV): what Blender computes; for AOV the open parts of the occluders (those not closed, such as a ground plane or a mesh with a hole) get flipped copies; ignore: front sides only.
    #[arg(long, value_enum)]
    pub(crate) backfaces: Option<BackfacesArg>,
    /// Batch: files baked at the same time; each still uses every core for its occlusion stage [range: 1..=64].
    #[arg(short, long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub(crate) jobs: u32,
    /// Bake even files whose stamp says their outputs are up to date.
    #[arg(long)]
    pub(crate) force: bool,
    /// High-to-low: bake the occlusion of this high-poly glTF/GLB onto the input's (low-poly) UVs. Each texel takes the high surface found along the low mesh's normal within --cage-distance, both ways; the high model's triangles occlude (--occluders is not read). One input file only.
    #[arg(long, value_name = "HIGH")]
    pub(crate) high: Option<PathBuf>,
    /// High-to-low: how far the cage reaches from the low surface, both ways: world units (0.02) or a percentage of the low model's bounding-box diagonal (2%) [default: 1%, Substance Painter's default].
    #[arg(long, value_name = "D", value_parser = parse_cage, requires = "high")]
    pub(crate) cage_distance: Option<CageDistance>,
    /// High-to-low: which high meshes each low mesh's texels look for: whole (the whole high model) or names (the high meshes named <name>_high for a low mesh <name>_low, as Substance pairs them; every high mesh still occludes).
    #[arg(long = "match", value_enum, default_value_t = MatchArg::Whole, requires = "high")]
    pub(crate) match_meshes: MatchArg,
    /// Also bake bent normals (the cosine-weighted mean open direction, by rays with the method's visibility) to <mesh>.bent.exr (RGB float, unit vectors) and <mesh>.bent.png (0.5 + 0.5·v, as normal maps).
    #[arg(long)]
    pub(crate) bent_normals: bool,
    /// Bent normals: tangent (MikkTSpace on the bake UVs, glTF's convention, +Y up the texture) or object (the mesh's own frame).
    #[arg(long, value_enum, default_value_t = BentSpaceArg::Tangent)]
    pub(crate) bent_space: BentSpaceArg,
    /// Bent normals: cosine-weighted rays per texel [range: 1..=65536].
    #[arg(long, default_value_t = BentOptions::default().rays, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub(crate) bent_rays: u32,
    /// Batch: bake only part i of n (1-based, e.g. 2/8); a file's part depends on its name alone.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub(crate) shard: Option<Shard>,
    /// Write a JSON report: per file and object, triangles, texels, charts, settings, time per stage, warnings.
    #[arg(long, value_name = "FILE")]
    pub(crate) report: Option<PathBuf>,
}

fn parse_cage(s: &str) -> Result<CageDistance, String> {
    CageDistance::parse(s).map_err(|e| e.to_string())
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    s.parse()
}

/// High-to-low mesh matching on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum MatchArg {
    /// Every low mesh looks for the whole high model.
    Whole,
    /// <name>_low looks for <name>_high.
    Names,
}

/// Bent-normal frame on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum BentSpaceArg {
    /// MikkTSpace tangent frame of the bake UVs.
    Tangent,
    /// The mesh's own frame.
    Object,
}

/// Method on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum MethodArg {
    /// Analytic Ambient Occlusion Volumes.
    Aov,
    /// Ray-traced reference (CPU): binary visibility, cosine-weighted rays.
    Raytrace,
}

/// Backface rule on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum BackfacesArg {
    /// Hits on either side of a triangle block (as Blender counts them).
    Count,
    /// Only front-side hits block: AOV's one-sided rule, to compare the two methods on equal terms.
    Ignore,
}

/// Occlusion storage on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum PackArg {
    /// Its own image, referenced as occlusionTexture.
    Separate,
    /// Occlusion in R of the metallicRoughness texture (glTF's ORM convention).
    Orm,
}

/// Falloff on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum FalloffArg {
    /// McGuire's linear falloff g_P (the seed's AOV).
    Linear,
    /// A hard cut at the max distance, exact per occluder.
    Hard,
}

/// Overlap rule on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum OverlapArg {
    /// The seed's sum (min(1, Σ terms)).
    None,
    /// Compensated: inside the bracket [largest disjoint group, sum].
    Compensate,
    /// The union: exact where no two occluders can overlap, rays for the double count elsewhere.
    Union,
}

/// How the union decides where occluders overlap, on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum FirstLookArg {
    /// The exact union first where a texel sees few triangles.
    Exact,
    /// A first look by rays; the exact union only where they find an overlap.
    Rays,
}

/// Culling on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum CullArg {
    /// Tile culling against occlusion volumes and planes.
    Tiles,
    /// Every occluder over every texel.
    None,
}

fn parse_png_bits(s: &str) -> Result<u8, String> {
    match s {
        "8" => Ok(8),
        "16" => Ok(16),
        _ => Err(format!("expected 8 or 16, got {s:?}")),
    }
}

/// Parses `auto`, `none` or a size (`8G`).
pub(crate) fn parse_memory(s: &str) -> Result<MemoryLimit, aobake::memory::BytesError> {
    s.parse()
}

/// Parses `0.5`, `10%` or `inf`.
pub(crate) fn parse_max_distance(s: &str) -> Result<MaxDistance, DistanceError> {
    s.parse()
}

#[cfg(test)]
mod tests {
    use super::*;
    use aobake::BakeConfig;

    #[test]
    fn max_distance_forms() {
        assert_eq!(
            parse_max_distance(MaxDistance::DEFAULT_TEXT),
            Ok(MaxDistance::DEFAULT)
        );
        assert_eq!(parse_max_distance("0.5"), Ok(MaxDistance::World(0.5)));
        assert!(parse_max_distance("-1").is_err());
    }

    #[test]
    fn defaults_are_the_librarys() {
        use clap::Parser;
        let cli = Cli::try_parse_from(["aobake", "bake", "x.glb"]).unwrap();
        let Command::Bake(args) = cli.command else {
            panic!("not a bake")
        };
        let config = args.to_config();
        assert_eq!(
            config,
            BakeConfig {
                output_dir: config.output_dir.clone(),
                ..BakeConfig::default()
            }
        );
    }

    #[test]
    fn bake_help_keeps_example_lines() {
        use clap::CommandFactory;
        let mut cmd = Cli::command();
        let help = cmd
            .find_subcommand_mut("bake")
            .unwrap()
            .render_long_help()
            .to_string();
        for line in BAKE_EXAMPLES.lines() {
            assert!(help.contains(line), "{line:?} not verbatim in:\n{help}");
        }
    }

    #[test]
    fn clap_definition_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
