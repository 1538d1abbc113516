//! `aobake bake`: list the inputs, pick this shard, resolve each file's
//! settings (command line over `aobake.toml` over defaults), run the batch,
//! print the summary and write the JSON report.

use std::io::IsTerminal;
use std::time::Instant;

use anyhow::Context;
use clap::parser::ValueSource;
use clap::ArgMatches;
use serde_json::{json, Value};

use aobake::batch::project::{self, ProjectError, Setting};
use aobake::batch::{self, BatchItem, BatchOptions, FileError, FileOutcome, FileStatus};
use aobake::stages::evaluate::EvalError;
use aobake::stages::unwrap::{UvError, UvSource};
use aobake::{BakeConfig, BakeError, Evaluator};

use super::args::BakeArgs;
use super::{chain, report, Ending};

pub(crate) fn run(
    args: &BakeArgs,
    matches: Option<&ArgMatches>,
    quiet: bool,
) -> anyhow::Result<Ending> {
    let started = Instant::now();
    let mut items = batch::discover(&args.input, &args.output)?;
    let listed = items.len();
    if let Some(shard) = args.shard {
        items.retain(|i| shard.contains(&i.name));
        if !quiet {
            eprintln!(
                "shard {}/{}: {} of {listed} files",
                shard.index,
                shard.count,
                items.len()
            );
        }
    }
    if let (Some(high), n) = (&args.high, items.len()) {
        if n != 1 {
            anyhow::bail!(
                "--high pairs one low-poly file with one high-poly file, and {n} input files were given: {}",
                high.display()
            );
        }
    }
    let base = args.to_config();
    let evaluator = Evaluator::new(&base.occlusion)
        .context("no backend to bake with (--backend cpu needs no gpu)")?;
    // Settings given on the command line win over aobake.toml.
    let on_command_line = |setting: Setting| {
        let id = match setting {
            Setting::Size => "size",
            Setting::MaxDistance => "max_distance",
            Setting::Occluders => "occluders",
            Setting::Instances => "instances",
            Setting::Texcoord => "texcoord",
        };
        matches.is_some_and(|m| m.value_source(id) == Some(ValueSource::CommandLine))
    };
    let configure = |item: &BatchItem| -> Result<BakeConfig, ProjectError> {
        let mut c = base.clone();
        c.input = item.input.clone();
        c.output_dir = item.output_dir.clone();
        if let Some(o) = project::overrides_for(&item.input, &item.root)? {
            o.apply(&mut c, on_command_line);
        }
        Ok(c)
    };
    let single = items.len() == 1 && listed == 1;
    let tty = std::io::stderr().is_terminal() && !quiet;
    let jobs = args.jobs as usize;
    let progress = report::BatchBars::new(tty, !quiet, jobs.min(items.len().max(1)), items.len());
    let options = BatchOptions {
        jobs,
        force: args.force,
    };
    let outcomes = batch::run(&items, &configure, &evaluator, options, &progress);
    progress.finish();

    if !quiet {
        if single {
            match &outcomes[0].status {
                FileStatus::Baked(r) => report::print_summary(r, outcomes[0].time),
                FileStatus::UpToDate => eprintln!(
                    "{}: outputs up to date (use --force to bake again): {}",
                    outcomes[0].item.name,
                    outcomes[0].item.output_dir.display()
                ),
                _ => {}
            }
        } else {
            report::print_table(&outcomes, started.elapsed());
        }
    }
    if let Some(path) = &args.report {
        let v = report_json(&outcomes, &evaluator, args, started.elapsed().as_secs_f64());
        let mut text = serde_json::to_string_pretty(&v)?;
        text.push('\n');
        if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(d)
                .with_context(|| format!("cannot create the report's folder: {}", d.display()))?;
        }
        aobake::io::maps::write_atomic(path, |w| w.write_all(text.as_bytes()))
            .with_context(|| format!("cannot write the report: {}", path.display()))?;
    }
    let failed: Vec<&FileOutcome> = outcomes
        .iter()
        .filter(|o| matches!(o.status, FileStatus::Failed(_)))
        .collect();
    for o in &failed {
        if let FileStatus::Failed(e) = &o.status {
            eprintln!("error: {}", failure(e));
        }
    }
    if aobake::cancel::requested()
        || outcomes
            .iter()
            .any(|o| matches!(o.status, FileStatus::Cancelled))
    {
        let kept = outcomes
            .iter()
            .filter(|o| matches!(o.status, FileStatus::Baked(_)))
            .count();
        eprintln!("error: bake cancelled, no output of an unfinished file kept ({kept} files finished before)");
        return Ok(Ending::Cancelled);
    }
    if failed.is_empty() {
        Ok(Ending::Ok)
    } else {
        if !single {
            eprintln!("error: {} of {} files failed", failed.len(), outcomes.len());
        }
        Ok(Ending::Failed)
    }
}

/// A failed file's error with its causes, and the flag to change where the
/// library's message names a value the command line gave.
pub(super) fn failure(e: &FileError) -> String {
    let hint = match e {
        FileError::Bake(BakeError::Distance { .. }) => Some("check --max-distance"),
        FileError::Bake(BakeError::Evaluate(EvalError::Gpu(_))) => {
            Some("--backend cpu bakes without a gpu")
        }
        FileError::Bake(BakeError::Uv { reason, .. }) => match reason {
            UvError::TooManyPages { .. } => Some("lower --texels-per-unit or raise --size"),
            UvError::Unwrap { .. } => None,
            _ => Some("omit --texcoord to unwrap new bake uvs"),
        },
        _ => None,
    };
    match hint {
        Some(h) => format!("{} ({h})", chain(e)),
        None => chain(e),
    }
}

fn secs(d: std::time::Duration) -> f64 {
    (d.as_secs_f64() * 1e6).round() / 1e6
}

fn settings_json(c: &BakeConfig) -> Value {
    json!({
        "size": c.size.get(),
        "max_distance": c.max_distance.to_string(),
        "occluders": format!("{:?}", c.occluders),
        "instances": if c.instances.split(c.occluders) { "split" } else { "shared" },
        "uv": match &c.uv {
            UvSource::Existing(s) => format!("TEXCOORD_{s}"),
            UvSource::Unwrap(o) => format!("unwrap {o:?}"),
        },
        "occlusion": format!("{:?}", c.occlusion),
        "padding": format!("{:?}", c.padding),
        "bent_normals": c.bent.map(|b| format!("{b:?}")),
        "high": c.high.as_ref().map(|h| json!({"path": h.path, "cage_distance": h.cage.to_string()})),
        "write": format!("{:?}", c.write),
    })
}

fn report_json(outcomes: &[FileOutcome], ev: &Evaluator, args: &BakeArgs, wall: f64) -> Value {
    let files: Vec<Value> = outcomes
        .iter()
        .map(|o| {
            let mut f = json!({
                "file": o.item.name,
                "input": o.item.input,
                "output_dir": o.item.output_dir,
                "status": o.status.name(),
                "time_s": secs(o.time),
                "settings": o.config.as_ref().map(settings_json),
            });
            match &o.status {
                FileStatus::Failed(e) => f["error"] = json!(failure(e)),
                FileStatus::Baked(r) => {
                    f["backend"] = json!(r.backend);
                    f["max_distance_world"] = json!(r.max_distance);
                    f["warnings"] = json!(r.warnings);
                    f["glb"] = json!(r.glb);
                    f["files"] = json!(r.files);
                    f["stage_times_s"] = stage_times(&r.stage_times);
                    f["memory"] = memory_json(r);
                    f["objects"] = r
                        .objects
                        .iter()
                        .map(|ob| {
                            json!({
                                "name": ob.name,
                                "instance": {
                                    "mesh": ob.instance.mesh,
                                    "index": ob.instance.index,
                                    "nodes": ob.instance.nodes,
                                },
                                "triangles": ob.triangles,
                                "occluders": ob.occluders,
                                "texels_covered": ob.texels_covered,
                                "coverage": ob.coverage,
                                "charts": ob.charts,
                                "pairs": ob.pairs,
                                "pairs_exhaustive": ob.pairs_exhaustive,
                                "pairs_quads": ob.pairs_quads,
                                "pairs_seed_quads": ob.pairs_seed_quads,
                                "useful_pairs": ob.counts.useful,
                                "evaluated_pairs": ob.counts.evaluated,
                                "texels_traced": ob.counts.traced_texels,
                                "texels_exact": ob.counts.exact_texels,
                                "texels_dense": ob.counts.dense_texels,
                                "analytic_share": ob.counts.traced_texels.map(|t| {
                                    let dense = ob.counts.dense_texels.unwrap_or(0);
                                    1.0 - (t + dense) as f64 / ob.texels_covered.max(1) as f64
                                }),
                                "exr": ob.maps.exr,
                                "png": ob.maps.png,
                                "coverage_png": ob.maps.coverage,
                                "high_to_low": ob.transfer_missed.map(|missed| json!({
                                    "high": r.high,
                                    "cage_world": r.cage,
                                    "texels_missed": missed,
                                })),
                                "bent_normals": ob.bent.as_ref().map(|b| json!({
                                    "exr": b.files.exr,
                                    "png": b.files.png,
                                    "space": format!("{:?}", b.space).to_lowercase(),
                                    "texels_closed": b.closed,
                                })),
                                "stage_times_s": stage_times(&ob.stage_times),
                                "memory_estimate_bytes": ob.memory_estimate.map(|b| b.0),
                            })
                        })
                        .collect();
                }
                _ => {}
            }
            f
        })
        .collect();
    let count = |name: &str| outcomes.iter().filter(|o| o.status.name() == name).count();
    json!({
        "tool": concat!("aobake ", env!("CARGO_PKG_VERSION")),
        "evaluator": ev.describe(),
        "output": args.output,
        "shard": args.shard.map(|s| format!("{}/{}", s.index, s.count)),
        "jobs": args.jobs,
        "wall_s": (wall * 1e3).round() / 1e3,
        "summary": {
            "files": outcomes.len(),
            "baked": count("baked"),
            "up_to_date": count("up to date"),
            "failed": count("failed"),
            "cancelled": count("cancelled"),
        },
        "files": files,
    })
}

/// The memory check of one file: the budget, the largest estimated peak of
/// its objects, and the process's measured peak (with `--jobs` above 1 the
/// process bakes several files at once, so the peak is theirs together).
fn memory_json(r: &aobake::BakeReport) -> Value {
    let estimate = r.objects.iter().filter_map(|o| o.memory_estimate).max();
    let peak = r.peak_resident;
    json!({
        "budget_bytes": r.memory_budget.map(|b| b.limit.0),
        "budget_explicit": r.memory_budget.map(|b| b.explicit),
        "estimate_bytes": estimate.map(|b| b.0),
        "peak_resident_bytes": peak.map(|b| b.0),
        "estimate_over_peak": estimate.zip(peak).map(|(e, p)| e.0 as f64 / p.0.max(1) as f64),
    })
}

fn stage_times(t: &[(aobake::Stage, std::time::Duration)]) -> Value {
    let mut m = serde_json::Map::new();
    for (s, d) in t {
        m.insert(s.name().into(), json!(secs(*d)));
    }
    Value::Object(m)
}
