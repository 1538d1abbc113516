//! Texture readback for tests, tools and the example: `aobake_shaders::gpu`'s,
//! the one copy shared with the baker. Its error converts into
//! [`crate::RuntimeError::Readback`].

pub use aobake_shaders::gpu::{read_texture_bytes, read_texture_f32, ReadbackError};
