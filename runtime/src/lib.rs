//! aobake-runtime: composite baked self-occlusion with stencil-id-culled
//! inter-object Ambient Occlusion Volumes, on wgpu.
//!
//! Why: the baker (`aobake`) stores each object's **self**-occlusion in a
//! texture. What a bake cannot know is how objects occlude **each other** once
//! an engine places them. This crate adds that part at runtime, following
//! Carlsson's thesis (§3.1.1, §3.1.3, §3.3, §3.8) and `docs/aov-spec.md` §4, §7:
//!
//! 1. **G-buffer**: world position, geometric normal, shading normal, depth and
//!    stencil; each instance writes its object id into the stencil (Replace) and
//!    its baked occlusion A_self = 1 − map into a float AO accumulator.
//! 2. **Inter-object AOV**: every triangle's occlusion volume (the unclamped
//!    mitered prism whose extent is exactly where the falloff g_P > 0) is
//!    rasterised (back faces, depth GreaterEqual, spec §7.4 option B) with the
//!    stencil test NotEqual against the volume's own object id, so pixels whose
//!    occlusion by that object is already baked are skipped. Each fragment adds
//!    `aov_occlusion(..)`, the very WGSL function the baker uses
//!    (`aobake-shaders`). More than 255 baked objects are handled in groups of
//!    255 with a stencil re-fill per group; objects without a map get stencil 0
//!    and all of their occlusion live.
//! 3. **Composite**: accessibility = 1 − sat(A_self + A_inter) into the caller's
//!    AO target, and a lit preview (ambient × accessibility + one directional
//!    light). The AOV may run at ½ or ¼ resolution with 2×2 joint bilateral
//!    upsampling guided by normals and depth.
//!
//! Volumes are precomputed once per rigid mesh on the CPU, or rebuilt in the
//! vertex shader for deforming meshes ([`VolumeSource`]); the image is the same.
//! [`Mode::LiveReference`] renders full live AOV (no maps, no culling): the
//! reference the composite is tested against.
//!
//! # Integrating it
//!
//! ```no_run
//! use aobake_runtime::*;
//! use glam::{Mat4, Vec3};
//!
//! # fn frame(device: &wgpu::Device, queue: &wgpu::Queue, ao: &wgpu::TextureView,
//! #          color: &wgpu::TextureView, baked: &[f32]) -> Result<(), RuntimeError> {
//! // δ must be the bake's --max-distance.
//! let options = RuntimeOptions { max_distance: 0.5, ..Default::default() };
//! let mut runtime = Runtime::new(device, queue, &options)?;
//!
//! // A mesh with the bake UVs (the baker's extra TEXCOORD set) and its map.
//! let positions = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
//! let uvs = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
//! let mesh = runtime.add_mesh(device, &MeshData {
//!     positions: &positions, normals: &[], uvs: &uvs, indices: &[0, 1, 2],
//! })?;
//! let map = runtime.add_map(device, queue, &MapData {
//!     texels: baked, width: 1024, height: 1024, max_distance: Some(0.5),
//! })?;
//! runtime.add_instance(Instance { mesh, transform: Mat4::IDENTITY, map: Some(map) });
//! // A dynamic object: no map, all of its occlusion is live.
//! runtime.add_instance(Instance {
//!     mesh, transform: Mat4::from_translation(Vec3::Y), map: None,
//! });
//!
//! // Every frame:
//! let camera = Camera::look_at(Vec3::new(2.0, 2.0, 2.0), Vec3::ZERO, Vec3::Y, 1.0, 16.0 / 9.0, 0.05);
//! let mut encoder = device.create_command_encoder(&Default::default());
//! runtime.render(device, queue, &mut encoder, &camera,
//!     &Targets { ao, color, width: 1280, height: 720 })?;
//! queue.submit([encoder.finish()]);
//! # Ok(()) }
//! ```
//!
//! Request [`optional_features`] when creating the device: f32 accumulation,
//! unclipped volume depth and the statistics queries are used when present.

mod composite_pass;
mod gbuffer_pass;
mod gpu_types;
mod layouts;
pub mod maps;
pub mod object_id;
mod options;
mod passes;
pub mod readback;
mod renderer;
mod scene;
mod stats;
pub mod upsample;
mod volume_pass;
pub mod volumes;

pub use aobake_shaders::Falloff;
pub use composite_pass::AO_FORMAT;
pub use maps::MapData;
pub use object_id::ObjectId;
pub use options::{Camera, Lighting, Mode, Resolution, RuntimeOptions, Targets, VolumeSource};
pub use renderer::{
    optional_features, uniform_scale, Instance, InstanceHandle, MapHandle, MeshData, MeshHandle,
    Runtime,
};
pub use stats::FrameStats;

/// Why a runtime call failed. Messages are lowercase, with the path last.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// An invalid option or argument.
    #[error("{0}")]
    Config(String),
    /// Invalid mesh data.
    #[error("invalid mesh: {0}")]
    Mesh(String),
    /// A map whose texel count does not match its size.
    #[error("map of {width}x{height} texels given {len} values")]
    MapSize {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// Values given.
        len: usize,
    },
    /// A map file could not be read (feature `loaders`).
    #[error("cannot read map ({reason}): {path}")]
    Load {
        /// The file.
        path: std::path::PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// A texture or buffer readback failed ([`readback`]).
    #[error(transparent)]
    Readback(#[from] aobake_shaders::gpu::ReadbackError),
    /// A GPU operation failed.
    #[error("gpu {pass} failed: {reason}")]
    Gpu {
        /// What was running.
        pass: &'static str,
        /// The wgpu message.
        reason: String,
    },
}
