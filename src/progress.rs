//! Progress reporting from the library to whoever draws it.
//!
//! The library never draws: it reports stages and counts through this trait
//! (xatlas' `ProgressFunc` idea), and the binary turns them into progress bars
//! on a terminal or plain log lines in CI logs.

/// A stage of the bake of one object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Stage {
    /// Reading and validating the glTF.
    Load,
    /// Computing or checking the bake UVs.
    Unwrap,
    /// Planning which occluders each map tile evaluates (`--cull`).
    Cull,
    /// Rasterising the texel G-buffer.
    Raster,
    /// Evaluating the occlusion sum (the long one).
    Occlusion,
    /// Push-pull padding.
    Padding,
    /// Writing EXR/PNG maps and the baked GLB.
    Write,
}

impl Stage {
    /// Lowercase name for logs and reports.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Load => "load",
            Stage::Unwrap => "unwrap",
            Stage::Cull => "cull",
            Stage::Raster => "raster",
            Stage::Occlusion => "occlusion",
            Stage::Padding => "padding",
            Stage::Write => "write",
        }
    }

    /// Every stage in pipeline order.
    pub const ALL: [Stage; 7] = [
        Stage::Load,
        Stage::Unwrap,
        Stage::Cull,
        Stage::Raster,
        Stage::Occlusion,
        Stage::Padding,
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
