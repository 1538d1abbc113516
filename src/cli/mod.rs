//! The binary's own modules: flags ([`args`]), one module per command, and the
//! terminal output ([`report`]).
//!
//! Why apart from the library: only this layer knows flag names. It turns
//! flags into the library's typed options, and when the library reports a bad
//! value it adds the flag that gave it (the library's messages name values).

pub(crate) mod args;
mod bake_cmd;
mod compare_cmd;
mod report;
mod to_config;
mod view_cmd;

use std::process::ExitCode;

use args::{Cli, Command};

/// How a command ended, when it did not fail outright.
pub(crate) enum Ending {
    /// Every file baked or up to date.
    Ok,
    /// At least one file failed (exit 1).
    Failed,
    /// Ctrl-C (exit 130).
    Cancelled,
}

impl Ending {
    pub(crate) fn exit_code(&self) -> ExitCode {
        match self {
            Ending::Ok => ExitCode::SUCCESS,
            Ending::Failed => ExitCode::from(1),
            Ending::Cancelled => ExitCode::from(130),
        }
    }
}

/// Runs the parsed command.
pub(crate) fn run(cli: &Cli, matches: &clap::ArgMatches) -> anyhow::Result<Ending> {
    match &cli.command {
        Command::Bake(args) => bake_cmd::run(args, matches.subcommand_matches("bake"), cli.quiet),
        Command::Compare(args) => compare_cmd::run(args).map(|()| Ending::Ok),
        Command::Preview(args) => view_cmd::preview(args, cli.quiet).map(|()| Ending::Ok),
        #[cfg(feature = "viewer")]
        Command::View(args) => view_cmd::view(args, cli.quiet).map(|()| Ending::Ok),
    }
}

/// First Ctrl-C: stop cleanly, removing this run's outputs. Second: leave now.
pub(crate) fn on_ctrl_c() {
    let _ = ctrlc::set_handler(|| {
        if aobake::cancel::requested() {
            std::process::exit(130);
        }
        eprintln!(
            "\ninterrupted: stopping, removing this run's outputs (Ctrl-C again to quit at once)"
        );
        aobake::cancel::request();
    });
}

/// `-q` errors only, `-v` info, `-vv` debug; `RUST_LOG` overrides.
pub(crate) fn init_logger(cli: &Cli) {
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

/// An error and its causes, `a: b: c`, each printed once.
pub(crate) fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}
