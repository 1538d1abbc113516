//! The `aobake` binary: parse, run, exit code (0 ok, 1 bake failed, 2 usage).

mod bake_cmd;
mod cli;
mod report;

use std::process::ExitCode;

use anyhow::Context;
use clap::{CommandFactory, FromArgMatches};

use cli::{Cli, Command};

fn main() -> ExitCode {
    // Mesa's implicit Vulkan layer `VK_LAYER_MESA_device_select` connects to a
    // display server to order devices and prints "XDG_RUNTIME_DIR is invalid" on
    // headless machines; adapters are chosen by `gpu::context` anyway. Set before
    // any thread starts.
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    let parsed = Cli::command()
        .try_get_matches()
        .and_then(|m| Cli::from_arg_matches(&m).map(|c| (c, m)));
    let (cli, matches) = match parsed {
        Ok(c) => c,
        Err(e) => {
            let usage = e.use_stderr();
            let _ = e.print();
            return if usage {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    init_logger(&cli);
    // First Ctrl-C: stop cleanly, removing this run's outputs. Second: leave now.
    let _ = ctrlc::set_handler(|| {
        if aobake::cancel::requested() {
            std::process::exit(130);
        }
        eprintln!(
            "\ninterrupted: stopping, removing this run's outputs (Ctrl-C again to quit at once)"
        );
        aobake::cancel::request();
    });
    match run(&cli, &matches) {
        Ok(bake_cmd::Ending::Ok) => ExitCode::SUCCESS,
        Ok(bake_cmd::Ending::Failed) => ExitCode::from(1),
        Ok(bake_cmd::Ending::Cancelled) => ExitCode::from(130),
        Err(e) => {
            eprintln!("error: {e:#}");
            if aobake::cancel::requested() {
                ExitCode::from(130)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

fn init_logger(cli: &Cli) {
    let level = if cli.quiet {
        "error"
    } else {
        match cli.verbose {
            0 => "warn",
            1 => "info",
            _ => "debug",
        }
    };
    // wgpu and naga are chatty at info level: keep them at warn unless asked.
    let filter = format!("{level},wgpu_core=warn,wgpu_hal=warn,naga=warn");
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(filter))
        .format_timestamp(None)
        .format_target(false)
        .init();
}

fn run(cli: &Cli, matches: &clap::ArgMatches) -> anyhow::Result<bake_cmd::Ending> {
    match &cli.command {
        Command::Bake(args) => bake_cmd::run(args, matches.subcommand_matches("bake"), cli.quiet),
        Command::Compare(args) => compare(args).map(|()| bake_cmd::Ending::Ok),
        Command::Preview(args) => preview(args, cli.quiet).map(|()| bake_cmd::Ending::Ok),
        Command::View(args) => view(args, cli.quiet).map(|()| bake_cmd::Ending::Ok),
    }
}

fn preview_view(v: cli::ViewArg) -> aobake::preview::PreviewView {
    use aobake::preview::PreviewView;
    match v {
        cli::ViewArg::Ao => PreviewView::Ao,
        cli::ViewArg::Lit => PreviewView::Lit,
        cli::ViewArg::Uv => PreviewView::Uv,
        cli::ViewArg::Charts => PreviewView::Charts,
    }
}

fn view(args: &cli::ViewArgs, quiet: bool) -> anyhow::Result<()> {
    let options = aobake::preview::window::ViewOptions {
        size: args.size,
        view: preview_view(args.view),
        frames: args.frames,
        max_distance: args.max_distance,
        live: args.live,
    };
    let frames = aobake::preview::window::run(&args.input, options).context("viewer failed")?;
    if !quiet {
        eprintln!("viewer closed after {frames} frames");
    }
    Ok(())
}

fn preview(args: &cli::PreviewArgs, quiet: bool) -> anyhow::Result<()> {
    use aobake::preview::PreviewOptions;
    let options = PreviewOptions {
        size: args.size,
        view: preview_view(args.view),
        turntable: args.turntable,
    };
    let ctx = aobake::gpu::GpuContext::new(aobake::gpu::AdapterPreference::HardwareFirst)
        .context("preview needs a gpu adapter (lavapipe works)")?;
    let (w, h) = aobake::preview::preview_to_png(&ctx, &args.input, &args.output, &options)
        .context("preview failed")?;
    if !quiet {
        eprintln!(
            "wrote {} ({w}x{h}) on {}",
            args.output.display(),
            ctx.describe()
        );
    }
    Ok(())
}

fn compare(args: &cli::CompareArgs) -> anyhow::Result<()> {
    use aobake::compare;
    // Two bake folders: every <name>.ao.exr present in both, masked by A's coverage.
    if args.a.is_dir() && args.b.is_dir() {
        return compare_folders(args);
    }
    let (a, aw, ah) = compare::read_map(&args.a)?;
    let (b, bw, bh) = compare::read_map(&args.b)?;
    compare::check_same_size(&args.a, (aw, ah), &args.b, (bw, bh))?;
    let mask = match &args.mask {
        Some(m) => {
            let (mask, mw, mh) = compare::read_mask(m)?;
            compare::check_same_size(&args.a, (aw, ah), m, (mw, mh))?;
            Some(mask)
        }
        None => None,
    };
    let stats = compare::compare(&a, &b, mask.as_deref())?;
    if let Some(d) = &args.diff {
        compare::write_diff_png(d, &a, &b, mask.as_deref(), aw, ah, stats.diff_scale())?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&stats)?);
    } else {
        println!("{stats}");
    }
    Ok(())
}

fn compare_folders(args: &cli::CompareArgs) -> anyhow::Result<()> {
    use aobake::compare;
    let mut names: Vec<String> = std::fs::read_dir(&args.a)
        .with_context(|| format!("cannot list {}", args.a.display()))?
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".ao.exr") && args.b.join(n).is_file())
        .collect();
    names.sort();
    anyhow::ensure!(
        !names.is_empty(),
        "no <name>.ao.exr map is in both folders: {}, {}",
        args.a.display(),
        args.b.display()
    );
    let (mut all_a, mut all_b, mut all_mask) = (Vec::new(), Vec::new(), Vec::new());
    let mut per_map = serde_json::Map::new();
    for n in &names {
        let (pa, pb) = (args.a.join(n), args.b.join(n));
        let (a, aw, ah) = compare::read_map(&pa)?;
        let (b, bw, bh) = compare::read_map(&pb)?;
        compare::check_same_size(&pa, (aw, ah), &pb, (bw, bh))?;
        let mask_path = args.a.join(n.replace(".ao.exr", ".coverage.png"));
        let mask = if mask_path.is_file() {
            let (m, mw, mh) = compare::read_mask(&mask_path)?;
            compare::check_same_size(&pa, (aw, ah), &mask_path, (mw, mh))?;
            m
        } else {
            vec![true; a.len()]
        };
        if let Ok(s) = compare::compare(&a, &b, Some(&mask)) {
            if !args.json {
                println!(
                    "{n}: rmse {:.5}  mean signed {:+.5}  p99 {:.5}  max {:.5}  ({} texels)",
                    s.rmse, s.mean_signed, s.p99_abs, s.max_abs, s.texels
                );
            }
            per_map.insert(n.clone(), serde_json::to_value(&s)?);
        }
        all_a.extend(a);
        all_b.extend(b);
        all_mask.extend(mask);
    }
    let total = compare::compare(&all_a, &all_b, Some(&all_mask))?;
    if args.json {
        let v = serde_json::json!({ "total": total, "maps": per_map });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("all {} maps:\n{total}", names.len());
    }
    Ok(())
}
