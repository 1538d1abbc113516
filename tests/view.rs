//! `aobake view`: a clear failure without a display, and a real window under
//! Xvfb (when installed; reported as ignored otherwise) that renders frames and exits.
#![cfg(feature = "viewer")]

use std::path::Path;
use std::process::{Command, Stdio};

fn baked_cornell(dir: &Path) -> std::path::PathBuf {
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/cornell-box/cornell-box.glb");
    let o = Command::new(env!("CARGO_BIN_EXE_aobake"))
        .args(["bake", input.to_str().unwrap(), "-o", dir.to_str().unwrap()])
        .args(["--backend", "cpu", "--size", "32", "-q"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    dir.join("cornell-box.baked.glb")
}

#[test]
fn without_a_display_the_viewer_fails_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let glb = baked_cornell(dir.path());
    let o = Command::new(env!("CARGO_BIN_EXE_aobake"))
        .args(["view", glb.to_str().unwrap(), "--frames", "1"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("no display") && err.contains("aobake preview"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
#[cfg_attr(not(xvfb), ignore = "Xvfb not installed")]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn under_xvfb_the_viewer_opens_renders_and_exits() {
    let dir = tempfile::tempdir().unwrap();
    let glb = baked_cornell(dir.path());
    // A display number unlikely to be taken; Xvfb writes it once it is ready.
    let (mut xvfb, display) = (0..20)
        .find_map(|k| {
            let d = format!(":{}", 90 + (std::process::id() % 400) + k);
            let mut child = Command::new("Xvfb")
                .args([d.as_str(), "-screen", "0", "800x600x24", "-nolisten", "tcp"])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .ok()?;
            std::thread::sleep(std::time::Duration::from_millis(700));
            match child.try_wait() {
                Ok(None) => Some((child, d)),
                _ => None, // display taken: try the next one
            }
        })
        .expect("start Xvfb");
    let o = Command::new(env!("CARGO_BIN_EXE_aobake"))
        .args([
            "view",
            glb.to_str().unwrap(),
            "--frames",
            "5",
            "--size",
            "320x240",
        ])
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let _ = xvfb.kill();
    let _ = xvfb.wait();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("closed after 5 frames"), "{err}");
}
