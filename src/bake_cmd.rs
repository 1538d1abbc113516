//! `aobake bake`: list the inputs, pick this shard, resolve each file's
//! settings (command line over `aobake.toml` over defaults), run the batch,
//! print the summary and write the JSON report.

use std::io::IsTerminal;
use std::time::Instant;

use anyhow::Context;
use clap::parser::ValueSource;
use clap::ArgMatches;
use serde_json::{json, Value};

use aobake::batch::{self, BatchItem, BatchOptions, FileOutcome, FileStatus};
use aobake::uv::UvSource;
use aobake::{project, BakeConfig, Evaluator, Method};

use crate::cli::BakeArgs;
use crate::report;

/// What the bake command ended with.
pub(crate) enum Ending {
    /// Every file baked or up to date.
    Ok,
    /// At least one file failed (exit 1).
    Failed,
    /// Ctrl-C (exit 130).
    Cancelled,
}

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
    let base = args.to_config();
    let backend = match base.method {
        Method::Aov => base.backend,
        Method::Raytrace(_) => aobake::Backend::Cpu,
    };
    let evaluator = Evaluator::new(backend).context("no backend to bake with")?;
    let explicit =
        |id: &str| matches.is_some_and(|m| m.value_source(id) == Some(ValueSource::CommandLine));
    let configure = |item: &BatchItem| -> Result<BakeConfig, String> {
        let mut c = base.clone();
        c.input = item.input.clone();
        c.output_dir = item.output_dir.clone();
        let o = project::overrides_for(&item.input, &item.root).map_err(|e| e.to_string())?;
        if let Some(o) = o {
            if let (Some(s), false) = (o.size, explicit("size")) {
                c.size = s;
            }
            if let (Some(d), false) = (o.max_distance(), explicit("max_distance")) {
                c.max_distance = d?;
            }
            if let (Some(s), false) = (o.occluders, explicit("occluders")) {
                c.occluders = s.into();
            }
            if let (Some(t), false) = (o.texcoord, explicit("texcoord")) {
                c.uv = UvSource::Existing(t);
            }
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
        aobake::maps_out::write_atomic(path, |w| w.write_all(text.as_bytes()))
            .with_context(|| format!("cannot write the report: {}", path.display()))?;
    }
    let failed: Vec<&FileOutcome> = outcomes
        .iter()
        .filter(|o| matches!(o.status, FileStatus::Failed(_)))
        .collect();
    for o in &failed {
        if let FileStatus::Failed(e) = &o.status {
            eprintln!("error: {e}");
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

fn secs(d: std::time::Duration) -> f64 {
    (d.as_secs_f64() * 1e6).round() / 1e6
}

fn settings_json(c: &BakeConfig) -> Value {
    json!({
        "size": c.size,
        "max_distance": format!("{:?}", c.max_distance),
        "occluders": format!("{:?}", c.occluders),
        "uv": match &c.uv {
            UvSource::Existing(s) => format!("TEXCOORD_{s}"),
            UvSource::Unwrap(o) => format!("unwrap {o:?}"),
        },
        "method": format!("{:?}", c.method),
        "backend": format!("{:?}", c.backend),
        "cull": format!("{:?}", c.cull),
        "overlap": format!("{:?}", c.overlap),
        "padding": c.padding.enabled,
        "png": format!("{:?}", c.png_depth),
        "glb": c.write_glb,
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
                FileStatus::Failed(e) => f["error"] = json!(e),
                FileStatus::Baked(r) => {
                    f["backend"] = json!(r.backend);
                    f["max_distance_world"] = json!(r.max_distance);
                    f["warnings"] = json!(r.warnings);
                    f["glb"] = json!(r.glb);
                    f["files"] = json!(r.files);
                    f["stage_times_s"] = stage_times(&r.stage_times);
                    f["objects"] = r
                        .objects
                        .iter()
                        .map(|ob| {
                            json!({
                                "name": ob.name,
                                "triangles": ob.triangles,
                                "occluders": ob.occluders,
                                "texels_covered": ob.texels_covered,
                                "charts": ob.charts,
                                "pairs": ob.pairs,
                                "pairs_exhaustive": ob.pairs_exhaustive,
                                "pairs_quads": ob.pairs_quads,
                                "pairs_seed_quads": ob.pairs_seed_quads,
                                "useful_pairs": ob.useful_pairs,
                                "evaluated_pairs": ob.evaluated_pairs,
                                "exr": ob.exr,
                                "png": ob.png,
                                "stage_times_s": stage_times(&ob.stage_times),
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

fn stage_times(t: &[(aobake::Stage, std::time::Duration)]) -> Value {
    let mut m = serde_json::Map::new();
    for (s, d) in t {
        m.insert(s.name().into(), json!(secs(*d)));
    }
    Value::Object(m)
}
