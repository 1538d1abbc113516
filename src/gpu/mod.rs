//! GPU backend: texture-space G-buffer and the seed's occlusion pass on wgpu.
//!
//! Each pass is a struct built once per device (pipelines, layouts) with an
//! `encode`/`run` per bake; the occlusion pass's per-bake state is an
//! [`OcclusionBake`] (encode into the caller's encoder, then read back).
//! Device setup, targets and readback are `aobake_shaders::gpu`'s, shared with
//! the runtime; device and queue are always passed explicitly.

mod context;
mod occlusion_bake;
mod occlusion_pass;
mod raster_pass;

/// Reads a float texture back, row 0 first, channels interleaved (the shared readback).
pub use aobake_shaders::gpu::read_texture_f32 as read_texture;
pub use context::{AdapterPreference, GpuContext, GpuError};
pub use occlusion_bake::{OcclusionBake, OcclusionBatch};
pub use occlusion_pass::{OcclusionInputs, OcclusionPass, TexelSums};
pub use raster_pass::{GBuffer, RasterPass};
