//! CLI behaviour: help text, exit codes, messages naming the file, nothing
//! written on failure, and real-model bakes with every value in [0,1].

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn shared(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/assets")
        .join(rel)
}

fn aobake(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_aobake"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run aobake")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    match std::fs::read_dir(dir) {
        Ok(rd) => rd.map(|e| e.unwrap().path()).collect(),
        Err(_) => Vec::new(),
    }
}

#[test]
fn help_lists_every_option_with_default_and_range() {
    let o = aobake(&["bake", "--help"]);
    assert!(o.status.success());
    let help = String::from_utf8_lossy(&o.stdout);
    for opt in [
        "--output",
        "--size",
        "--texcoord",
        "--padding",
        "--texels-per-unit",
        "--fast-pack",
        "--max-distance",
        "--occluders",
        "--instances",
        "--backend",
        "--png-bits",
        "--no-padding",
        "--no-glb",
        "--jobs",
        "--force",
        "--shard",
        "--report",
        "--overlap",
        "--overlap-rays",
        "--falloff",
        "--high",
        "--cage-distance",
        "--match",
        "--bent-normals",
        "--bent-space",
        "--bent-rays",
    ] {
        assert!(help.contains(opt), "--help lacks {opt}:\n{help}");
    }
    for shown in [
        "[default: out]",
        "[default: 1024]",
        "16..=8192",
        "[default: 4]",
        "0..=64",
        "[default: 10%]",
        "[default: self]",
        "[default: auto]",
        "[default: 8]",
        "possible values: 8, 16",
        "1..=64",
        "[default: union]",
        "[default: hard]",
        "[default: 64]",
        "1..=65536",
        "[default: 512]",
        "[default: tangent]",
        "[default: whole]",
    ] {
        assert!(help.contains(shown), "--help lacks {shown:?}:\n{help}");
    }
}

/// `--overlap compensate` lightens a scene whose occluders hide one another
/// (cornell-box at δ = ∞), never darkens a texel, and is a setting the stamp
/// hashes (a re-bake with the other mode is not skipped).
#[test]
fn overlap_compensate_lightens_hidden_occluders() {
    let dir = tempfile::tempdir().unwrap();
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/cornell-box/cornell-box.glb");
    let bake = |mode: &str| {
        let o = aobake(&[
            "bake",
            input.to_str().unwrap(),
            "-o",
            dir.path().to_str().unwrap(),
            "--size",
            "48",
            "--occluders",
            "scene",
            "--max-distance",
            "inf",
            "--backend",
            "cpu",
            "--no-glb",
            "--overlap",
            mode,
        ]);
        assert!(o.status.success(), "{mode}: {}", stderr(&o));
        let mut maps: Vec<PathBuf> = files_in(dir.path())
            .into_iter()
            .filter(|p| p.to_string_lossy().ends_with(".ao.exr"))
            .collect();
        maps.sort();
        assert!(!maps.is_empty());
        maps.iter()
            .flat_map(|p| aobake::io::maps::read_exr(p).unwrap().0)
            .collect::<Vec<f32>>()
    };
    let none = bake("none");
    let comp = bake("compensate");
    assert_eq!(none.len(), comp.len());
    let lighter = none
        .iter()
        .zip(&comp)
        .filter(|(a, b)| **b > **a + 0.01)
        .count();
    let darker = none
        .iter()
        .zip(&comp)
        .filter(|(a, b)| **b < **a - 1e-5)
        .count();
    assert!(
        lighter > none.len() / 50,
        "only {lighter} of {} texels lighter",
        none.len()
    );
    assert_eq!(darker, 0, "compensation darkened {darker} texels");
}

#[test]
fn usage_errors_exit_2() {
    let o = aobake(&["bake", "x.glb", "--size", "9000"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = aobake(&["bake", "x.glb", "--max-distance", "-3"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = aobake(&["frobnicate"]);
    assert_eq!(o.status.code(), Some(2));
}

/// Runs a bake that must fail: exit 1, the message names the file and `problem`, nothing written.
fn assert_fails(input: &Path, problem: &str) {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("maps");
    let o = aobake(&[
        "bake",
        input.to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
        "--backend",
        "cpu",
        "--size",
        "64",
    ]);
    let err = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}: expected failure, got {:?}\n{err}",
        input.display(),
        o.status
    );
    let name = input.file_name().unwrap().to_str().unwrap();
    assert!(err.contains(name), "message does not name {name}:\n{err}");
    assert!(
        err.to_lowercase().contains(problem),
        "message does not say {problem:?}:\n{err}"
    );
    assert!(
        files_in(&dir).is_empty() && !dir.exists(),
        "failed bake wrote {:?}",
        files_in(&dir)
    );
}

/// Runs a bake that must succeed (with a warning mentioning `warning` if given).
fn assert_bakes(input: &Path, extra: &[&str], warning: Option<&str>) -> Vec<PathBuf> {
    let out = tempfile::tempdir().unwrap().keep();
    let mut args = vec![
        "bake",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ];
    if !extra.contains(&"--size") {
        args.extend(["--size", "64"]);
    }
    args.extend_from_slice(extra);
    let o = aobake(&args);
    let err = stderr(&o);
    assert!(o.status.success(), "{}: {err}", input.display());
    if let Some(w) = warning {
        assert!(err.contains(w), "expected warning {w:?}:\n{err}");
    }
    files_in(&out)
}

#[test]
fn broken_inputs_fail_with_a_clear_message_and_write_nothing() {
    let bad = shared("bad-input/assimp-gltf2");
    assert_fails(
        &bad.join("MissingBin/BoxTextured.gltf"),
        "cannot load buffers",
    );
    assert_fails(
        &bad.join("IndexOutOfRange/IndexOutOfRange.gltf"),
        "out of range",
    );
    assert_fails(
        &bad.join("IndexOutOfRange/AllIndicesOutOfRange.gltf"),
        "out of range",
    );
    assert_fails(&bad.join("IncorrectVertexArrays/Cube.gltf"), "gltf");
    assert_fails(&bad.join("RecursiveNodes/RecursiveNodes.gltf"), "gltf");
    assert_fails(&bad.join("TestNoRootNode/NoScene.gltf"), "gltf");
    assert_fails(&bad.join("TestNoRootNode/SceneWithoutNodes.gltf"), "gltf");
    assert_fails(
        &bad.join("SchemaFailures/sceneWrongType.gltf"),
        "malformed gltf",
    );
    for f in [
        "badArray",
        "badExtension",
        "badNumber",
        "badObject",
        "badString",
        "badUint",
    ] {
        assert_fails(&bad.join(format!("wrongTypes/{f}.gltf")), "malformed gltf");
    }
    // Only points and lines: nothing to bake.
    assert_fails(
        &bad.join("glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_01.gltf"),
        "nothing to bake",
    );
}

#[test]
fn truncated_glb_missing_bin_and_empty_scene_fail() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(shared("duck/Duck.glb")).unwrap();
    let truncated = dir.path().join("truncated.glb");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    assert_fails(&truncated, "malformed gltf");
    // A .gltf whose .bin is absent (copied without it).
    let src = shared(
        "bad-input/assimp-gltf2/glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_13.gltf",
    );
    let lonely = dir.path().join("lonely.gltf");
    std::fs::copy(&src, &lonely).unwrap();
    assert_fails(&lonely, "cannot load buffers");
    let empty = dir.path().join("empty.gltf");
    std::fs::write(
        &empty,
        r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[]}]}"#,
    )
    .unwrap();
    assert_fails(&empty, "nothing to bake");
    let missing = dir.path().join("does-not-exist.glb");
    assert_fails(&missing, "cannot read file");
}

#[test]
fn repairable_inputs_bake_with_a_warning() {
    let bad = shared("bad-input");
    assert_bakes(
        &bad.join("nan-inf-vertices/nan-inf-vertices.glb"),
        &[],
        Some("NaN/Inf"),
    );
    assert_bakes(
        &bad.join("sphere-with-hole/sphere-with-hole.glb"),
        &[],
        None,
    );
    assert_bakes(
        &bad.join("assimp-gltf2/BoxBadNormals-glTF-Binary/BoxBadNormals.glb"),
        &[],
        None,
    );
    assert_bakes(
        &bad.join("assimp-gltf2/issue_3269/texcoord_crash.gltf"),
        &[],
        None,
    );
    // Strips and fans are baked as triangle lists.
    let modes = bad.join("assimp-gltf2/glTF-Asset-Generator/Mesh_PrimitiveMode");
    for k in ["04", "05", "06", "11", "12", "13", "14", "15"] {
        assert_bakes(
            &modes.join(format!("Mesh_PrimitiveMode_{k}.gltf")),
            &[],
            None,
        );
    }
}

#[test]
fn overlapping_existing_uvs_are_refused_with_advice() {
    // Duck's TEXCOORD_0 is a texture atlas with shared/mirrored islands.
    let out = tempfile::tempdir().unwrap();
    let o = aobake(&[
        "bake",
        shared("duck/Duck.glb").to_str().unwrap(),
        "-o",
        out.path().to_str().unwrap(),
        "--backend",
        "cpu",
        "--size",
        "256",
        "--texcoord",
        "0",
    ]);
    let err = stderr(&o);
    if o.status.success() {
        // If the set turned out clean at this size it must have been used: then the test proves nothing.
        panic!("expected Duck TEXCOORD_0 to overlap at 256:\n{err}");
    }
    assert!(
        err.contains("overlaps") && err.contains("omit --texcoord"),
        "{err}"
    );
    let o = aobake(&[
        "bake",
        shared("duck/Duck.glb").to_str().unwrap(),
        "-o",
        out.path().to_str().unwrap(),
        "--backend",
        "cpu",
        "--size",
        "64",
        "--texcoord",
        "3",
    ]);
    assert!(stderr(&o).contains("no TEXCOORD_3"), "{}", stderr(&o));
}

fn check_maps(files: &[PathBuf], min_maps: usize) {
    let exrs: Vec<&PathBuf> = files
        .iter()
        .filter(|f| f.to_string_lossy().ends_with(".ao.exr"))
        .collect();
    assert!(exrs.len() >= min_maps, "{files:?}");
    let mut occluded = false;
    for f in &exrs {
        let (v, w, h) = aobake::io::maps::read_exr(f).unwrap();
        assert_eq!(v.len(), w * h);
        assert!(
            v.iter().all(|x| (0.0..=1.0).contains(x)),
            "{}: value outside [0,1]",
            f.display()
        );
        occluded |= v.iter().any(|&x| x < 0.9);
        let png = f.with_extension("png");
        assert!(files.contains(&png), "missing {}", png.display());
    }
    assert!(occluded, "no map shows any occlusion: {exrs:?}");
    assert!(files
        .iter()
        .any(|f| f.to_string_lossy().ends_with(".baked.glb")));
    for f in files {
        assert!(
            !f.file_name().unwrap().to_string_lossy().starts_with('.'),
            "temporary file left: {}",
            f.display()
        );
    }
}

#[test]
fn real_models_bake_with_values_in_unit_range() {
    let files = assert_bakes(
        &shared("stanford-bunny-lowres/stanford-bunny-lowres.glb"),
        &["--size", "128"],
        None,
    );
    check_maps(&files, 1);
    let files = assert_bakes(&shared("duck/Duck.glb"), &["--size", "128"], None);
    check_maps(&files, 1);
    let files = assert_bakes(
        &shared("sample-room/sample-room.glb"),
        &["--size", "128", "--occluders", "scene"],
        None,
    );
    check_maps(&files, 2);
}

#[test]
#[cfg_attr(skip_gpu_tests, ignore = "AOBAKE_SKIP_GPU_TESTS=1")]
fn gpu_backend_bakes_a_real_model() {
    let out = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_aobake"))
        .args([
            "bake",
            shared("cornell-box/cornell-box-original.glb")
                .to_str()
                .unwrap(),
            "-o",
            out.path().to_str().unwrap(),
            "--backend",
            "gpu",
            "--size",
            "128",
            "--occluders",
            "scene",
        ])
        .env(
            "WGPU_ADAPTER_NAME",
            std::env::var("WGPU_ADAPTER_NAME").unwrap_or_default(),
        )
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("backend: gpu"), "{}", stderr(&o));
    check_maps(&files_in(out.path()), 1);
}

#[cfg(unix)]
#[test]
fn ctrl_c_stops_the_bake_and_leaves_nothing() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("maps");
    // Long enough to be interrupted mid-way (seconds on the CPU backend).
    let child = Command::new(env!("CARGO_BIN_EXE_aobake"))
        .args([
            "bake",
            shared("duck/Duck.glb").to_str().unwrap(),
            "-o",
            dir.to_str().unwrap(),
            "--backend",
            "cpu",
            "--size",
            "1024",
            "--cull",
            "none",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the bake is under way (the output folder exists), then interrupt.
    let start = std::time::Instant::now();
    while !dir.exists() && start.elapsed() < std::time::Duration::from_secs(60) {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("cancelled"), "{err}");
    assert!(
        files_in(&dir).is_empty() && !dir.exists(),
        "interrupted bake left {:?}",
        files_in(&dir)
    );
}

/// Output into a pipe its reader has closed (`aobake compare a b | head -1`)
/// ends the process quietly, with no panic and no backtrace: it used to
/// panic with "failed printing to stdout: Broken pipe".
#[cfg(unix)]
#[test]
fn a_closed_stdout_ends_quietly() {
    use std::process::Stdio;
    let dir = tempfile::tempdir().unwrap();
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/cornell-box/cornell-box.glb");
    let out = dir.path().to_str().unwrap();
    let o = aobake(&[
        "bake",
        input.to_str().unwrap(),
        "-o",
        out,
        "--size",
        "32",
        "--method",
        "raytrace",
        "--rays",
        "4",
        "--no-glb",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut child = Command::new(env!("CARGO_BIN_EXE_aobake"))
        .args(["compare", out, out])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run aobake");
    // Close the read end before the comparison prints its first line.
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "{err}");
    assert!(!err.contains("Broken pipe"), "{err}");
}
