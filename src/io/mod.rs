//! File formats: glTF in below the load stage ([`gltf_in`]), the baked
//! glTF/GLB out ([`glb_out`]) and the EXR/PNG maps ([`maps`]).
//!
//! Why apart from the stages: these are the byte-level writers and readers
//! that the load and write stages, `compare`, the preview and the stamps share;
//! none of them knows what a bake is.

pub(crate) mod accessor;
pub mod exr_read;
pub mod glb_out;
pub mod gltf_in;
pub mod maps;
pub mod vector_maps;
