//! `AOBAKE_SKIP_GPU_TESTS=1` becomes `cfg(skip_gpu_tests)`, so GPU tests that
//! cannot run show up as ignored, never as passed (vello's `build.rs`).
fn main() {
    println!("cargo::rustc-check-cfg=cfg(skip_gpu_tests)");
    println!("cargo::rerun-if-env-changed=AOBAKE_SKIP_GPU_TESTS");
    if std::env::var("AOBAKE_SKIP_GPU_TESTS").is_ok_and(|v| v == "1") {
        println!("cargo::rustc-cfg=skip_gpu_tests");
    }
}
