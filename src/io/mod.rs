//! File formats: the baked glTF/GLB out ([`glb_out`]) and the EXR/PNG maps
//! ([`maps`]). glTF in is read by the load stage ([`crate::stages::load`]).
//!
//! Why apart from the stages: these are the byte-level writers and readers
//! that the write stage, `compare`, the preview and the stamps all share;
//! none of them knows what a bake is.

pub mod glb_out;
pub mod maps;
