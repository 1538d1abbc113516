//! Terminal output of the binary: progress bars on a TTY (one for the batch,
//! one per job), log lines otherwise (CI logs), the end-of-bake summary with
//! per-stage timings, and the batch table.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use aobake::batch::{BatchItem, BatchProgress, FileOutcome, FileStatus};
use aobake::{BakeReport, Progress, Stage};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};

/// One job's stage progress: a bar on a terminal, or plain lines.
pub(crate) struct TerminalProgress {
    bar: Option<ProgressBar>,
    lines: bool,
    /// The file this job bakes (prefix of log lines), empty for a single bake.
    file: Mutex<String>,
    last_log: Mutex<(Instant, u64, u64)>,
}

impl TerminalProgress {
    fn new(bar: Option<ProgressBar>, lines: bool) -> Self {
        if let Some(b) = &bar {
            b.set_style(
                ProgressStyle::with_template("{spinner} {prefix:>28} {msg:<9} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}")
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            b.enable_steady_tick(Duration::from_millis(120));
        }
        TerminalProgress {
            bar,
            lines,
            file: Mutex::new(String::new()),
            last_log: Mutex::new((Instant::now(), 0, 0)),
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
                if stage == Stage::Evaluate {
                    let file = self.file.lock().map(|f| f.clone()).unwrap_or_default();
                    let sep = if file.is_empty() { "" } else { ": " };
                    eprintln!("{file}{sep}{} {object} ({total} steps)", stage.name());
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

/// Batch progress: an overall "files" bar and one stage bar per job on a
/// terminal; on anything else a line per file started and finished.
pub(crate) struct BatchBars {
    multi: Option<MultiProgress>,
    overall: Option<ProgressBar>,
    workers: Vec<TerminalProgress>,
    lines: bool,
    total: usize,
    done: AtomicUsize,
}

impl BatchBars {
    /// `tty`: draw bars; else plain lines if `lines`. `total` files over `jobs` jobs.
    pub(crate) fn new(tty: bool, lines: bool, jobs: usize, total: usize) -> Self {
        let multi = tty.then(MultiProgress::new);
        let overall = multi.as_ref().filter(|_| total > 1).map(|m| {
            let b = m.add(ProgressBar::new(total as u64));
            b.set_style(
                ProgressStyle::with_template("  {prefix:>28} {msg:<9} [{bar:30}] {pos}/{len} files {elapsed_precise} eta {eta}")
                    .expect("valid template")
                    .progress_chars("#> "),
            );
            b.set_prefix("batch");
            b
        });
        let workers = (0..jobs.max(1))
            .map(|_| {
                let bar = multi.as_ref().map(|m| m.add(ProgressBar::new(0)));
                TerminalProgress::new(bar, lines)
            })
            .collect();
        BatchBars {
            multi,
            overall,
            workers,
            lines,
            total,
            done: AtomicUsize::new(0),
        }
    }

    /// Clears the bars.
    pub(crate) fn finish(&self) {
        for w in &self.workers {
            if let Some(b) = &w.bar {
                b.finish_and_clear();
            }
        }
        if let Some(b) = &self.overall {
            b.finish_and_clear();
        }
        if let Some(m) = &self.multi {
            let _ = m.clear();
        }
    }
}

impl BatchProgress for BatchBars {
    fn file_started(&self, job: usize, item: &BatchItem) {
        if let Some(w) = self.workers.get(job) {
            if let Ok(mut f) = w.file.lock() {
                f.clone_from(&item.name);
            }
        }
        if self.multi.is_none() && self.lines && self.total > 1 {
            eprintln!("baking {}", item.name);
        }
    }

    fn file_finished(&self, _job: usize, o: &FileOutcome) {
        let n = self.done.fetch_add(1, Ordering::SeqCst) + 1;
        if let Some(b) = &self.overall {
            b.set_position(n as u64);
        }
        let line = match &o.status {
            FileStatus::Failed(e) => format!(
                "[{n}/{}] {}: failed: {}",
                self.total,
                o.item.name,
                super::bake_cmd::failure(e)
            ),
            s => format!(
                "[{n}/{}] {}: {} in {:.1}s",
                self.total,
                o.item.name,
                s.name(),
                o.time.as_secs_f64()
            ),
        };
        if self.total > 1 {
            match &self.multi {
                Some(m) => {
                    let _ = m.println(line);
                }
                None if self.lines => eprintln!("{line}"),
                None => {}
            }
        }
    }

    fn worker(&self, job: usize) -> &dyn Progress {
        &self.workers[job.min(self.workers.len() - 1)]
    }
}

/// Prints the batch summary: one row per file.
pub(crate) fn print_table(outcomes: &[FileOutcome], wall: Duration) {
    let w = outcomes
        .iter()
        .map(|o| o.item.name.len())
        .max()
        .unwrap_or(4)
        .clamp(4, 60);
    eprintln!(
        "{:<w$}  {:>7}  {:>9}  {:>5}  {:>8}  status",
        "file", "objects", "triangles", "size", "time"
    );
    for o in outcomes {
        let (objects, tris) = match &o.status {
            FileStatus::Baked(r) => (
                r.objects.len().to_string(),
                r.objects
                    .iter()
                    .map(|x| x.triangles)
                    .sum::<usize>()
                    .to_string(),
            ),
            _ => ("-".into(), "-".into()),
        };
        let size = o.config.as_ref().map_or("-".into(), |c| c.size.to_string());
        let status = match &o.status {
            FileStatus::Failed(e) => format!("failed: {}", super::bake_cmd::failure(e)),
            s => s.name().to_string(),
        };
        eprintln!(
            "{:<w$}  {objects:>7}  {tris:>9}  {size:>5}  {:>7.1}s  {status}",
            o.item.name,
            o.time.as_secs_f64()
        );
    }
    let count = |n: &str| outcomes.iter().filter(|o| o.status.name() == n).count();
    eprintln!(
        "{} files: {} baked, {} up to date, {} failed, {} cancelled, {:.1}s",
        outcomes.len(),
        count("baked"),
        count("up to date"),
        count("failed"),
        count("cancelled"),
        wall.as_secs_f64()
    );
}

/// Prints what was written and how long each stage took.
pub(crate) fn print_summary(report: &BakeReport, wall: Duration) {
    let delta = match report.max_distance {
        Some(d) => format!("{d:.4} world units"),
        None => "inf".into(),
    };
    eprintln!("backend: {}   max distance: {delta}", report.backend);
    eprintln!(
        "{:<28} {:>10} {:>9} {:>10} {:>11} {:>9} {:>8}",
        "object", "node", "triangles", "occluders", "texels", "coverage", "charts"
    );
    for o in &report.objects {
        // The node the map was baked for, and how many more show it.
        let node = match o.instance.nodes.as_slice() {
            [] => "-".to_string(),
            [n] => n.to_string(),
            [n, rest @ ..] => format!("{n} (+{})", rest.len()),
        };
        eprintln!(
            "{:<28} {node:>10} {:>9} {:>10} {:>11} {:>8.1}% {:>8}",
            o.name,
            o.triangles,
            o.occluders,
            o.texels_covered,
            100.0 * o.coverage,
            o.charts
        );
    }
    let pairs: u64 = report.objects.iter().map(|o| o.pairs).sum();
    let exhaustive: u64 = report.objects.iter().map(|o| o.pairs_exhaustive).sum();
    let occ = report
        .stage_times
        .iter()
        .find(|(s, _)| *s == Stage::Evaluate)
        .map(|(_, d)| d.as_secs_f64())
        .unwrap_or(0.0);
    let times: Vec<String> = report
        .stage_times
        .iter()
        .map(|(s, d)| format!("{} {:.2}s", s.name(), d.as_secs_f64()))
        .collect();
    eprintln!("stages: {}", times.join(", "));
    let useful: Option<u64> = report.objects.iter().map(|o| o.counts.useful).sum();
    let useful = useful.map_or(String::new(), |u| {
        format!(
            ", {u} useful ({:.1}%)",
            100.0 * u as f64 / pairs.max(1) as f64
        )
    });
    let evaluated: Option<u64> = report.objects.iter().map(|o| o.counts.evaluated).sum();
    let useful = match evaluated {
        Some(e) => format!(
            "{useful}, {e} reached the Lambert sum ({:.2}% of exhaustive)",
            100.0 * e as f64 / exhaustive.max(1) as f64
        ),
        None => useful,
    };
    eprintln!(
        "{pairs} texel-triangle pairs ({:.2}% of {exhaustive} exhaustive{useful}), {:.3e} pairs/s in occlusion, {:.2}s total",
        100.0 * pairs as f64 / exhaustive.max(1) as f64,
        pairs as f64 / occ.max(1e-9),
        wall.as_secs_f64()
    );
    let traced: Option<u64> = report.objects.iter().map(|o| o.counts.traced_texels).sum();
    if let Some(t) = traced {
        let covered: usize = report.objects.iter().map(|o| o.texels_covered).sum();
        let dense: u64 = report
            .objects
            .iter()
            .filter_map(|o| o.counts.dense_texels)
            .sum();
        let exact: u64 = report
            .objects
            .iter()
            .filter_map(|o| o.counts.exact_texels)
            .sum();
        eprintln!(
            "overlap: {:.1}% of {covered} covered texels solved analytically ({exact} by the exact union of overlapping occluders), {t} took slices or rays where that did not apply, {dense} in dense or sliced tiles were traced or sliced instead of summed",
            100.0 * (1.0 - (t + dense) as f64 / covered.max(1) as f64)
        );
    }
    let quads: u64 = report.objects.iter().map(|o| o.pairs_quads).sum();
    let seed: u64 = report.objects.iter().map(|o| o.pairs_seed_quads).sum();
    eprintln!(
        "tile quads cover {quads} texel-triangle pairs, {:.2}% of the {seed} of one fullscreen quad per occluder",
        100.0 * quads as f64 / seed.max(1) as f64
    );
    if let (Some(high), Some(cage)) = (&report.high, report.cage) {
        let missed: usize = report
            .objects
            .iter()
            .filter_map(|o| o.transfer_missed)
            .sum();
        let covered: usize = report.objects.iter().map(|o| o.texels_covered).sum();
        eprintln!(
            "high-to-low from {} (cage {cage:.4} world units): {missed} low texels found no high surface and were padded ({:.2}% of {})",
            high.display(),
            100.0 * missed as f64 / (covered + missed).max(1) as f64,
            covered + missed
        );
    }
    let bent: Vec<_> = report
        .objects
        .iter()
        .filter_map(|o| o.bent.as_ref())
        .collect();
    if let Some(first) = bent.first() {
        eprintln!(
            "bent normals ({} space): {} maps (<mesh>.bent.exr, .bent.png), {} covered texels fully closed (their normal written)",
            format!("{:?}", first.space).to_lowercase(),
            bent.len(),
            bent.iter().map(|b| b.closed).sum::<usize>()
        );
    }
    if let Some(g) = &report.glb {
        eprintln!(
            "wrote {} maps and {}",
            report.objects.len() * 2,
            g.display()
        );
    }
}
