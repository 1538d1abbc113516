//! GPU plumbing shared by the baker (`aobake`) and the runtime
//! (`aobake-runtime`), behind the cargo feature `wgpu`.
//!
//! Why here: both crates already depend on this one, and the runtime must not
//! depend on the baker, so this is the one place where device setup, render
//! target creation, readback and bind-group-layout entries can be written once.
//! Every wgpu object is labelled; device and queue are always passed
//! explicitly; there is no global context. The pure-math part of the crate
//! stays wgpu-free when the feature is off.

mod buffer;
mod device;
mod layout;
mod pass;
mod readback;
mod target;

pub use buffer::buffer_init;
pub use device::{
    backends_from_env, headless_instance, request_device, request_device_async,
    request_headless_device, AdapterPreference, DeviceError, DeviceRequest, GpuDevice,
};
pub use layout::{
    bind_group, pipeline_layout, sampler_entry, storage_entry, texture_entry, unfilterable_float,
    uniform_entry,
};
pub use pass::{clear_or_load, color_attachment, replace_target, wgsl_module};
pub use readback::{
    read_buffer, read_texture_bytes, read_texture_f32, staging_buffer, ReadbackError,
    TextureReadback,
};
pub use target::{attachment_2d, texture_2d, READBACK_TARGET, SAMPLED_TARGET};
