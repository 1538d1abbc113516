//! Test configuration flags, so that tests which cannot run show up as
//! ignored, never as passed (vello's `build.rs`):
//! - `AOBAKE_SKIP_GPU_TESTS=1` becomes `cfg(skip_gpu_tests)`;
//! - `cfg(gltf_validator)` is set when the Khronos glTF-Validator is installed
//!   in `scripts/gltf-validator` (`npm ci --prefix scripts/gltf-validator`,
//!   which `.ci/run` does) and `node` runs;
//! - `cfg(xvfb)` is set when `Xvfb` is on the PATH (the viewer's window test).
fn main() {
    println!("cargo::rustc-check-cfg=cfg(skip_gpu_tests)");
    println!("cargo::rustc-check-cfg=cfg(gltf_validator)");
    println!("cargo::rustc-check-cfg=cfg(xvfb)");
    println!("cargo::rerun-if-env-changed=PATH");
    let on_path = |exe: &str| {
        std::env::var_os("PATH")
            .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(exe).is_file()))
    };
    if on_path("Xvfb") {
        println!("cargo::rustc-cfg=xvfb");
    }
    println!("cargo::rerun-if-env-changed=AOBAKE_SKIP_GPU_TESTS");
    if std::env::var("AOBAKE_SKIP_GPU_TESTS").is_ok_and(|v| v == "1") {
        println!("cargo::rustc-cfg=skip_gpu_tests");
    }
    let validator = "scripts/gltf-validator/node_modules/gltf-validator/package.json";
    println!("cargo::rerun-if-changed={validator}");
    println!("cargo::rerun-if-changed=scripts/gltf-validator/node_modules");
    let node = std::process::Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if node && std::path::Path::new(validator).is_file() {
        println!("cargo::rustc-cfg=gltf_validator");
    }
}
