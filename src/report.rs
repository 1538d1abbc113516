//! Terminal output of the binary: progress bars on a TTY, log lines otherwise,
//! and the end-of-bake summary with per-stage timings.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use aobake::{BakeReport, Progress, Stage};
use indicatif::{ProgressBar, ProgressStyle};

/// Draws one bar per stage on a terminal, or logs each stage when not a terminal.
pub(crate) struct TerminalProgress {
    bar: Option<ProgressBar>,
    lines: bool,
    last_log: Mutex<(Instant, u64, u64)>,
}

impl TerminalProgress {
    /// `tty`: draw bars, else plain lines for CI logs if `lines`.
    pub(crate) fn new(tty: bool, lines: bool) -> Self {
        let bar = tty.then(|| {
            let b = ProgressBar::new(0);
            b.set_style(
                ProgressStyle::with_template("{spinner} {prefix:>24} {msg:<9} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}")
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            b.enable_steady_tick(Duration::from_millis(120));
            b
        });
        TerminalProgress {
            bar,
            lines,
            last_log: Mutex::new((Instant::now(), 0, 0)),
        }
    }

    /// Clears the bar.
    pub(crate) fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Progress for TerminalProgress {
    fn stage(&self, object: &str, stage: Stage, total: u64) {
        match &self.bar {
            Some(b) => {
                b.set_prefix(object.to_owned());
                b.set_message(stage.name());
                b.set_length(total);
                b.set_position(0);
            }
            None if !self.lines => {}
            None => {
                if stage == Stage::Occlusion {
                    eprintln!("{} {object} ({total} steps)", stage.name());
                }
                if let Ok(mut l) = self.last_log.lock() {
                    *l = (Instant::now(), 0, total);
                }
            }
        }
    }

    fn advance(&self, done: u64) {
        match &self.bar {
            Some(b) => b.set_position(done),
            None if !self.lines => {}
            None => {
                // A line every 10 s at most on long stages.
                if let Ok(mut l) = self.last_log.lock() {
                    if l.0.elapsed() > Duration::from_secs(10) && done > l.1 {
                        eprintln!("  {done}/{}", l.2);
                        *l = (Instant::now(), done, l.2);
                    }
                }
            }
        }
    }
}

/// Prints what was written and how long each stage took.
pub(crate) fn print_summary(report: &BakeReport, wall: Duration) {
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    let delta = match report.max_distance {
        Some(d) => format!("{d:.4} world units"),
        None => "inf".into(),
    };
    eprintln!("backend: {}   max distance: {delta}", report.backend);
    eprintln!(
        "{:<28} {:>9} {:>10} {:>11} {:>8}",
        "object", "triangles", "occluders", "texels", "charts"
    );
    for o in &report.objects {
        eprintln!(
            "{:<28} {:>9} {:>10} {:>11} {:>8}",
            o.name, o.triangles, o.occluders, o.texels_covered, o.charts
        );
    }
    let pairs: u64 = report.objects.iter().map(|o| o.pairs).sum();
    let exhaustive: u64 = report.objects.iter().map(|o| o.pairs_exhaustive).sum();
    let occ = report
        .stage_times
        .iter()
        .find(|(s, _)| *s == Stage::Occlusion)
        .map(|(_, d)| d.as_secs_f64())
        .unwrap_or(0.0);
    let times: Vec<String> = report
        .stage_times
        .iter()
        .map(|(s, d)| format!("{} {:.2}s", s.name(), d.as_secs_f64()))
        .collect();
    eprintln!("stages: {}", times.join(", "));
    eprintln!(
        "{pairs} texel-triangle pairs ({:.2}% of {exhaustive} exhaustive), {:.3e} pairs/s in occlusion, {:.2}s total",
        100.0 * pairs as f64 / exhaustive.max(1) as f64,
        pairs as f64 / occ.max(1e-9),
        wall.as_secs_f64()
    );
    if let Some(g) = &report.glb {
        eprintln!(
            "wrote {} maps and {}",
            report.objects.len() * 2,
            g.display()
        );
    }
}
