//! aobake: an analytic ambient-occlusion baker for glTF.
//!
//! The occlusion of every texel is the Ambient Occlusion Volumes sum
//! (McGuire 2010; Carlsson 2010 §3.1.2): for each occluder triangle, the exact
//! cosine-weighted solid angle it covers above the texel's tangent plane,
//! weighted by a linear falloff g_P. No rays, no noise, no sample counts.
//!
//! Pipeline (one module each): [`scene`] loads glTF, [`uv`] unwraps or checks
//! bake UVs, [`gpu`] (wgpu) or [`cpu_backend`] (rayon) rasterise the texel
//! G-buffer and evaluate the sum, [`padding`] fills gutters by push-pull,
//! [`maps_out`] and [`glb_out`] write the results. [`bake::bake`] runs them all.
//!
//! ```no_run
//! let config = aobake::BakeConfig {
//!     input: "model.glb".into(),
//!     output_dir: "out".into(),
//!     backend: aobake::Backend::Cpu,
//!     ..Default::default()
//! };
//! let report = aobake::bake(&config, &aobake::NoProgress)?;
//! println!("{} maps", report.objects.len());
//! # Ok::<(), aobake::BakeError>(())
//! ```

pub mod bake;
pub mod batch;
pub mod cancel;
pub mod compare;
pub mod cpu_backend;
pub mod cull;
pub mod evaluate;
pub mod glb_out;
pub mod gpu;
pub mod maps_out;
pub mod overlap;
pub mod padding;
pub mod preview;
pub mod progress;
pub mod project;
pub mod raytrace;
pub mod scene;
pub mod stamp;
#[cfg(test)]
pub(crate) mod test_rng;
pub mod texel_raster;
pub mod uv;

pub use bake::{
    bake, bake_with, Backend, BakeConfig, BakeReport, Evaluator, MaxDistance, Method, ObjectReport,
    OccluderScope,
};
pub use cull::CullMode;
pub use overlap::OverlapMode;
pub use progress::{NoProgress, Progress, Stage};

/// Why a bake failed. Messages are lowercase with the path last.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// The input could not be loaded.
    #[error(transparent)]
    Load(#[from] scene::LoadError),
    /// Bake UVs could not be made or used.
    #[error("{source}: {path}")]
    Uv {
        /// The input file.
        path: std::path::PathBuf,
        /// What went wrong.
        source: uv::UvError,
    },
    /// The GPU backend failed.
    #[error(transparent)]
    Gpu(#[from] gpu::GpuError),
    /// A map could not be written.
    #[error(transparent)]
    Map(#[from] maps_out::MapWriteError),
    /// The baked GLB could not be written.
    #[error(transparent)]
    Glb(#[from] glb_out::GlbError),
    /// The coverage mask could not be written.
    #[error(transparent)]
    Mask(#[from] compare::CompareError),
    /// An output folder or file could not be created.
    #[error("cannot write output ({source}): {path}")]
    Write {
        /// The path.
        path: std::path::PathBuf,
        /// The error.
        source: Box<std::io::Error>,
    },
    /// An invalid setting.
    #[error("{0}")]
    Config(String),
    /// The preview failed.
    #[error(transparent)]
    Preview(#[from] preview::PreviewError),
    /// The bake was interrupted (Ctrl-C); what it had written was removed.
    #[error("bake cancelled, no output kept")]
    Cancelled,
}
