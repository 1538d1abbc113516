//! aobake: an ambient-occlusion baker for glTF.
//!
//! A texel stores accessibility, linear: 1 = open, 0 = occluded (the glTF
//! `occlusionTexture`'s R channel). The default method is the Ambient
//! Occlusion Volumes sum (McGuire 2010; Carlsson 2010 §3.1.2): for each
//! occluder triangle, the exact cosine-weighted solid angle it covers above
//! the texel's tangent plane, weighted by a linear falloff g_P. No rays, no
//! noise, no sample counts. A ray-traced reference computes the same quantity
//! on the same texels.
//!
//! The bake is a pipeline of stages over typed values ([`stages`]), run by
//! [`pipeline`]:
//!
//! ```text
//! load → unwrap → gbuffer → plan → evaluate → pad → write
//! ```
//!
//! [`io`] holds the file formats, [`gpu`] the wgpu passes, [`batch`] batch
//! bakes (`aobake.toml`, stamps, shards) and [`compare`] map statistics.
//!
//! ```no_run
//! let config = aobake::BakeConfig {
//!     input: "model.glb".into(),
//!     output_dir: "out".into(),
//!     occlusion: aobake::Occlusion::Analytic(aobake::AnalyticOptions {
//!         backend: aobake::Backend::Cpu,
//!         ..Default::default()
//!     }),
//!     ..Default::default()
//! };
//! let report = aobake::bake(&config, &aobake::NoProgress)?;
//! println!("{} maps", report.objects.len());
//! # Ok::<(), aobake::BakeError>(())
//! ```

pub mod batch;
pub mod cancel;
pub mod compare;
pub mod config;
pub mod distance;
pub mod error;
pub mod estimate;
pub mod fuzzing;
pub mod gpu;
pub mod io;
pub mod map;
pub mod memory;
pub mod pipeline;
pub mod preview;
pub mod progress;
pub mod scene;
pub mod stages;
#[cfg(test)]
pub(crate) mod test_rng;
mod written;

pub use aobake_shaders::Falloff;
pub use config::{BakeConfig, InstanceMaps, OccluderScope};
pub use distance::{Delta, MaxDistance};
pub use error::BakeError;
pub use map::{AoMap, MapSize};
pub use pipeline::{bake, bake_with, BakeReport, ObjectReport};
pub use progress::{NoProgress, Progress, Stage};
pub use stages::evaluate::overlap::OverlapMode;
pub use stages::evaluate::raytrace::{Backfaces, RayOptions};
pub use stages::evaluate::union::UnionRays;
pub use stages::evaluate::{AnalyticOptions, Backend, Evaluator, Occlusion, PairCounts};
pub use stages::pad::Padding;
pub use stages::plan::CullMode;
pub use stages::unwrap::{UnwrapOptions, UvSource};
pub use stages::write::{GlbOptions, OcclusionStorage, VertexAo, WriteOptions};
