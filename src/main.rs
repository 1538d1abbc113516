//! The `aobake` binary: parse, run, exit code (0 ok, 1 bake failed, 2 usage).

mod cli;
mod report;

use std::io::IsTerminal;
use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;

use cli::{Cli, Command};

fn main() -> ExitCode {
    // Mesa's implicit Vulkan layer `VK_LAYER_MESA_device_select` connects to a
    // display server to order devices and prints "XDG_RUNTIME_DIR is invalid" on
    // headless machines; adapters are chosen by `gpu::context` anyway. Set before
    // any thread starts.
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    let cli = match Cli::try_parse() {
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
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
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

fn run(cli: &Cli) -> anyhow::Result<()> {
    match &cli.command {
        Command::Bake(args) => {
            let config = args.to_config();
            let progress = report::TerminalProgress::new(
                std::io::stderr().is_terminal() && !cli.quiet,
                !cli.quiet,
            );
            let started = std::time::Instant::now();
            let result = aobake::bake(&config, &progress);
            progress.finish();
            let report = result.context("bake failed")?;
            if !cli.quiet {
                report::print_summary(&report, started.elapsed());
            }
            Ok(())
        }
        Command::Compare(args) => compare(args),
    }
}

fn compare(args: &cli::CompareArgs) -> anyhow::Result<()> {
    use aobake::compare;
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
