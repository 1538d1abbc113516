//! Wall time per stage of one bake, for its report.
//!
//! Why its own file: the pipeline's stages start and stop it around each
//! object; what it keeps (a sum per stage) is no concern of the stage order.

use std::time::{Duration, Instant};

use crate::progress::Stage;

/// Accumulates wall time per stage, in [`Stage::ALL`] order.
#[derive(Default)]
pub(super) struct Clock {
    pub(super) times: [Duration; Stage::ALL.len()],
    current: Option<(Stage, Instant)>,
}

impl Clock {
    pub(super) fn start(&mut self, stage: Stage) {
        self.stop();
        if let (Some(now), Some(peak)) = (crate::memory::resident(), crate::memory::peak_resident())
        {
            log::debug!("memory before {stage:?}: resident {now}, peak so far {peak}");
        }
        self.current = Some((stage, Instant::now()));
    }

    pub(super) fn stop(&mut self) {
        if let Some((s, t)) = self.current.take() {
            if let Some(k) = Stage::ALL.iter().position(|&x| x == s) {
                self.times[k] += t.elapsed();
            }
        }
    }

    /// Time per stage since the totals were `before`.
    pub(super) fn since(&self, before: &[Duration; Stage::ALL.len()]) -> Vec<(Stage, Duration)> {
        Stage::ALL
            .iter()
            .zip(self.times.iter().zip(before))
            .map(|(&s, (&t, &b))| (s, t - b))
            .collect()
    }
}
