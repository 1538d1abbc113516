//! Progress reporting from the library to whoever draws it.
//!
//! The library never draws: it reports stages and counts through this trait
//! (xatlas' `ProgressFunc` idea), and the binary turns them into progress bars
//! on a terminal or plain log lines in CI logs.

/// A stage of the bake of one object, named as its module in [`crate::stages`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    /// Reading and validating the glTF.
    Load,
    /// Computing or checking the bake UVs.
    Unwrap,
    /// Rasterising the texel G-buffer.
    GBuffer,
    /// Planning which occluders each map tile evaluates.
    Plan,
    /// Evaluating the occlusion (the long one).
    Evaluate,
    /// Push-pull padding.
    Pad,
    /// Bent normals (`--bent-normals` only).
    Bent,
    /// Writing EXR/PNG maps and the baked glTF.
    Write,
}

impl Stage {
    /// Lowercase name for logs and reports.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Load => "load",
            Stage::Unwrap => "unwrap",
            Stage::GBuffer => "gbuffer",
            Stage::Plan => "plan",
            Stage::Evaluate => "evaluate",
            Stage::Pad => "pad",
            Stage::Bent => "bent",
            Stage::Write => "write",
        }
    }

    /// Every stage in pipeline order.
    pub const ALL: [Stage; 8] = [
        Stage::Load,
        Stage::Unwrap,
        Stage::GBuffer,
        Stage::Plan,
        Stage::Evaluate,
        Stage::Pad,
        Stage::Bent,
        Stage::Write,
    ];
}

/// Receives progress from a bake. Methods may be called from worker threads.
pub trait Progress: Sync {
    /// A stage starts for `object` (empty for scene-wide stages) with `total` steps (0 = unknown).
    fn stage(&self, object: &str, stage: Stage, total: u64);
    /// `done` of the current stage's `total` steps are finished.
    fn advance(&self, done: u64);
}

/// Discards all progress.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn stage(&self, _: &str, _: Stage, _: u64) {}
    fn advance(&self, _: u64) {}
}
