//! Why a bake failed, typed end to end.
//!
//! Why this shape: each stage has its own error type and the pipeline wraps
//! it without rewording, so every cause is printed exactly once (a variant
//! either shows its cause in its message or hands it on as `source()`, never
//! both). Messages are lowercase, name values rather than command-line flags
//! (the binary adds the flag), and end with the file concerned.

use std::path::PathBuf;

use crate::distance::DistanceError;
use crate::io::glb_out::GlbError;
use crate::io::maps::MapWriteError;
use crate::memory::{Budget, Bytes};
use crate::stages::evaluate::EvalError;
use crate::stages::load::LoadError;
use crate::stages::unwrap::UvError;

/// Why a bake failed.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// The input could not be loaded.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// The max distance does not resolve to a usable length for this scene.
    #[error("{reason}: {}", .path.display())]
    Distance {
        /// The input file.
        path: PathBuf,
        /// What is wrong with it.
        reason: DistanceError,
    },
    /// Bake UVs could not be made or used.
    #[error("{reason}: {}", .path.display())]
    Uv {
        /// The input file.
        path: PathBuf,
        /// What went wrong.
        reason: UvError,
    },
    /// The evaluate stage failed.
    #[error(transparent)]
    Evaluate(#[from] EvalError),
    /// A map could not be written.
    #[error(transparent)]
    Map(#[from] MapWriteError),
    /// The baked glTF could not be written.
    #[error(transparent)]
    Glb(#[from] GlbError),
    /// The output folder could not be created.
    #[error("cannot create the output folder ({reason}): {}", .path.display())]
    OutputDir {
        /// The folder.
        path: PathBuf,
        /// The I/O error.
        reason: std::io::Error,
    },
    /// The baked glTF would replace the input file.
    #[error("the output would overwrite the input: {}", .path.display())]
    OverwritesInput {
        /// The input file.
        path: PathBuf,
    },
    /// The bake's estimated peak exceeds the memory budget.
    #[error("this bake needs about {estimate} of memory at its peak ({parts}), more than the budget of {budget}; {advice}: {}", .path.display())]
    Memory {
        /// The input file.
        path: PathBuf,
        /// The estimated peak.
        estimate: Bytes,
        /// Its largest parts.
        parts: String,
        /// The budget.
        budget: Budget,
        /// What to lower.
        advice: &'static str,
    },
    /// The bake was interrupted (Ctrl-C); what it had written was removed.
    #[error("bake cancelled, no output kept")]
    Cancelled,
}
