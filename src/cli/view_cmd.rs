//! `aobake preview` (offscreen PNG) and `aobake view` (a window): the flags
//! into the preview module's options.

use anyhow::Context;

#[cfg(feature = "viewer")]
use super::args::ViewArgs;
use super::args::{PreviewArgs, ViewArg};

fn preview_view(v: ViewArg) -> aobake::preview::PreviewView {
    use aobake::preview::PreviewView;
    match v {
        ViewArg::Ao => PreviewView::Ao,
        ViewArg::Lit => PreviewView::Lit,
        ViewArg::Uv => PreviewView::Uv,
        ViewArg::Charts => PreviewView::Charts,
        ViewArg::Bent => PreviewView::Bent,
    }
}

#[cfg(feature = "viewer")]
pub(super) fn view(args: &ViewArgs, quiet: bool) -> anyhow::Result<()> {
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

pub(super) fn preview(args: &PreviewArgs, quiet: bool) -> anyhow::Result<()> {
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
