//! The bake's stages, in the order the pipeline runs them:
//!
//! ```text
//! load → unwrap → gbuffer → [transfer] → plan → evaluate → pad → [bent] → write
//! Scene  ObjectUvs  TexelBuffer  TexelBuffer  CullPlan  AoMap   AoMap  BentMap   files
//! ```
//!
//! `transfer` runs in a high-to-low bake (`--high`) only, `bent` with
//! `--bent-normals` only.
//!
//! Why one module per stage: each takes typed values and its own options
//! struct (units and defaults documented there) and knows nothing of the
//! command line or of the stages after it, so a tool or a test can run any
//! stage on its own. [`crate::pipeline`] is the only place that strings them
//! together.

pub mod bent;
pub mod evaluate;
pub mod gbuffer;
pub mod load;
pub mod pad;
pub mod plan;
pub mod transfer;
pub mod unwrap;
pub mod write;
