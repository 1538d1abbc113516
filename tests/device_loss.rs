//! A GPU lost mid-bake (simulated with `wgpu::Device::destroy` between two
//! batches of the occlusion pass, as a driver reset after a watchdog
//! timeout would leave it): with `--backend gpu` the bake fails with the
//! device's error and removes what it wrote; under `--backend auto` it
//! warns and bakes the failed mesh and every later one on the CPU, with
//! the maps a CPU bake makes.

mod common;

use std::path::{Path, PathBuf};

use aobake::gpu::{AdapterPreference, GpuContext, OcclusionPass, RasterPass};
use aobake::stages::evaluate::{EvalError, OnGpuFailure};
use aobake::{BakeConfig, BakeError, Evaluator, MapSize, NoProgress};

/// A fresh lavapipe device whose occlusion pass destroys it after one
/// batch (small chunks make several batches).
fn doomed_gpu(on_failure: OnGpuFailure) -> Evaluator {
    let ctx = GpuContext::new(AdapterPreference::CpuFirst).expect("a vulkan adapter");
    let raster = RasterPass::new(&ctx.device);
    let occlusion = OcclusionPass::new(&ctx.device)
        .with_chunk_limit(8)
        .with_device_loss_after(1);
    Evaluator::Gpu {
        ctx,
        raster,
        occlusion,
        on_failure,
    }
}

fn config(out: &Path) -> BakeConfig {
    BakeConfig {
        input: Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/cornell-box/cornell-box.glb"),
        output_dir: out.to_path_buf(),
        size: MapSize::new(32).unwrap(),
        ..Default::default()
    }
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(rd) => rd.map(|e| e.unwrap().path()).collect(),
        Err(_) => Vec::new(),
    };
    v.sort();
    v
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn a_lost_gpu_fails_the_bake_and_removes_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let gpu = doomed_gpu(OnGpuFailure::Fail);
    let err = aobake::bake_with(&config(&out), &gpu, &NoProgress).unwrap_err();
    assert!(
        matches!(err, BakeError::Evaluate(EvalError::Gpu(_))),
        "{err:?}"
    );
    let text = err.to_string();
    eprintln!("the error: {text}");
    assert!(text.contains("lost") || text.contains("failed"), "{text}");
    assert!(files(&out).is_empty() && !out.exists(), "{:?}", files(&out));
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn under_auto_a_lost_gpu_falls_back_to_the_cpu_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let (out, cpu_out) = (dir.path().join("out"), dir.path().join("cpu"));
    let gpu = doomed_gpu(OnGpuFailure::UseCpu);
    let report = aobake::bake_with(&config(&out), &gpu, &NoProgress).unwrap();
    let warned: Vec<_> = report
        .warnings
        .iter()
        .filter(|w| w.contains("the gpu failed"))
        .collect();
    assert_eq!(warned.len(), 1, "{:?}", report.warnings);
    assert!(
        report.backend.contains("after the gpu"),
        "{}",
        report.backend
    );
    assert!(report.objects.len() > 1);
    // The fallback's maps are the CPU backend's, file for file.
    aobake::bake_with(&config(&cpu_out), &Evaluator::Cpu, &NoProgress).unwrap();
    let (a, b) = (files(&out), files(&cpu_out));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        if x.extension().is_some_and(|e| e == "exr") {
            assert_eq!(
                std::fs::read(x).unwrap(),
                std::fs::read(y).unwrap(),
                "{}",
                x.display()
            );
        }
    }
}
