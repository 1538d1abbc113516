//! The one source of truth for the Ambient Occlusion Volumes occlusion function.
//!
//! Why a crate of its own: the baker (`aobake`) and the runtime compositor
//! (`aobake-runtime`) must evaluate exactly the same AO_P term, or baked
//! self-occlusion and live inter-object occlusion will not match. The WGSL lives
//! in `wgsl/common/occlusion.wgsl`; every pipeline's module is composed from it
//! with `concat!(include_str!(..))` (no preprocessor), and [`reference`](mod@reference) mirrors it
//! line by line in Rust so that tests can hold the two together. Without the
//! feature `wgpu` this crate has no wgpu dependency (the vello_shaders split);
//! with it, [`gpu`] holds the GPU plumbing both crates share.

#[cfg(feature = "wgpu")]
pub mod gpu;
pub mod hardcut;
pub mod prepared;
pub mod prepared_hardcut;
pub mod prism;
pub mod reference;

pub use reference::AoParams;

/// Which per-occluder term an analytic bake sums. Default: [`Falloff::Linear`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Falloff {
    /// McGuire's falloff g_P times the clipped form factor (`aov_occlusion`):
    /// the seed's method, softer than a cut at δ.
    #[default]
    Linear,
    /// Binary visibility cut at δ (`aov_hardcut_occlusion`): what Blender,
    /// Substance and the ray tracer mean by a max distance.
    HardCut,
}

/// The shared occlusion function: structs and pure functions, no bindings.
pub const OCCLUSION_COMMON: &str = include_str!("../wgsl/common/occlusion.wgsl");

/// The hard-cut occlusion term `aov_hardcut_occlusion` (binary visibility
/// within delta, no falloff), composed after [`OCCLUSION_COMMON`], which it
/// uses; [`hardcut`] is its Rust mirror.
pub const HARDCUT_COMMON: &str = concat!(
    include_str!("../wgsl/common/occlusion.wgsl"),
    include_str!("../wgsl/common/hardcut.wgsl")
);

/// Texture-space G-buffer raster pass of the baker (world position, normal, coverage).
pub const BAKE_RASTER: &str = include_str!("../wgsl/bake_raster.wgsl");

/// Baker occlusion pass: one instanced fullscreen triangle per occluder triangle.
pub const BAKE_OCCLUSION: &str = concat!(
    include_str!("../wgsl/common/occlusion.wgsl"),
    include_str!("../wgsl/common/hardcut.wgsl"),
    include_str!("../wgsl/bake_occlusion.wgsl")
);

/// Compute entries `cs_eval` (`aov_occlusion`) and `cs_eval_hardcut`
/// (`aov_hardcut_occlusion`) that evaluate seeded (receiver, triangle) cases
/// for GPU-vs-CPU tests.
pub const TEST_OCCLUSION: &str = concat!(
    include_str!("../wgsl/common/occlusion.wgsl"),
    include_str!("../wgsl/common/hardcut.wgsl"),
    include_str!("../wgsl/test_occlusion.wgsl")
);

/// Offscreen preview of a baked glTF (`aobake preview`): AO, lit, UV and chart views.
pub const PREVIEW: &str = include_str!("../wgsl/preview.wgsl");
/// Structs shared by the runtime compositor's modules (`Frame`, `Instance`).
pub const RUNTIME_TYPES: &str = include_str!("../wgsl/runtime_types.wgsl");

/// Vertex pulling of the runtime passes (`rt_world_corner`); reads the
/// `inst`, `mesh_positions` and `mesh_indices` bindings its module declares.
pub const RUNTIME_MESH_PULL: &str = include_str!("../wgsl/common/mesh_pull.wgsl");

/// The occlusion volume of one triangle (`rt_prism_corner`, `RT_PRISM_INDICES`);
/// [`prism`] is its Rust mirror.
pub const PRISM_COMMON: &str = include_str!("../wgsl/common/prism.wgsl");

/// Runtime G-buffer pass: position, normals, baked self-occlusion, stencil ids.
pub const RUNTIME_GBUFFER: &str = concat!(
    include_str!("../wgsl/common/occlusion.wgsl"),
    include_str!("../wgsl/runtime_types.wgsl"),
    include_str!("../wgsl/common/mesh_pull.wgsl"),
    include_str!("../wgsl/runtime_gbuffer.wgsl")
);

/// Runtime inter-object AOV pass: per-triangle volumes (precomputed or vertex-pulled).
pub const RUNTIME_VOLUME: &str = concat!(
    include_str!("../wgsl/common/occlusion.wgsl"),
    include_str!("../wgsl/runtime_types.wgsl"),
    include_str!("../wgsl/common/mesh_pull.wgsl"),
    include_str!("../wgsl/common/prism.wgsl"),
    include_str!("../wgsl/common/hardcut.wgsl"),
    include_str!("../wgsl/runtime_volume.wgsl")
);

/// Runtime composite: bilateral upsampling, accessibility and the lit preview.
pub const RUNTIME_COMPOSITE: &str = concat!(
    include_str!("../wgsl/common/occlusion.wgsl"),
    include_str!("../wgsl/runtime_types.wgsl"),
    include_str!("../wgsl/runtime_composite.wgsl")
);

/// Every composed shader module, by name, for validation tests and tooling.
pub const MODULES: &[(&str, &str)] = &[
    ("occlusion_common", OCCLUSION_COMMON),
    ("hardcut_common", HARDCUT_COMMON),
    ("prism_common", PRISM_COMMON),
    ("bake_raster", BAKE_RASTER),
    ("bake_occlusion", BAKE_OCCLUSION),
    ("test_occlusion", TEST_OCCLUSION),
    ("preview", PREVIEW),
    ("runtime_gbuffer", RUNTIME_GBUFFER),
    ("runtime_volume", RUNTIME_VOLUME),
    ("runtime_composite", RUNTIME_COMPOSITE),
];
