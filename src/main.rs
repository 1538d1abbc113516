//! The `aobake` binary: parse, run, exit code (0 ok, 1 bake failed, 2 usage,
//! 130 interrupted). Everything else is in [`cli`] and the library.

mod cli;

use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches};

fn main() -> ExitCode {
    // A closed stdout (`aobake compare a b | head -1`) ends the process
    // quietly, as it does `cat` or `grep`, instead of a panic in `println!`:
    // Rust's runtime ignores SIGPIPE, so every write would fail with EPIPE.
    #[cfg(unix)]
    // SAFETY: restores the default disposition of one signal before any
    // thread starts; no handler runs Rust code.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // Mesa's implicit Vulkan layer `VK_LAYER_MESA_device_select` connects to a
    // display server to order devices and prints "XDG_RUNTIME_DIR is invalid" on
    // headless machines; adapters are chosen by `gpu::context` anyway. Set before
    // any thread starts.
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    let parsed = cli::args::Cli::command()
        .try_get_matches()
        .and_then(|m| cli::args::Cli::from_arg_matches(&m).map(|c| (c, m)));
    let (args, matches) = match parsed {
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
    cli::init_logger(&args);
    cli::on_ctrl_c();
    match cli::run(&args, &matches) {
        Ok(ending) => ending.exit_code(),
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
