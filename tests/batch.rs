//! Batch bakes through the CLI: folders, per-file output folders, one bad file
//! not stopping the others, `aobake.toml` overrides, the JSON report,
//! incremental stamps, shards and byte-identical outputs.

mod common;

use common::{aobake, shared, stderr};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A small library: two good models in two folders, one broken file, an aobake.toml.
fn library(root: &Path) {
    std::fs::create_dir_all(root.join("props")).unwrap();
    std::fs::copy(
        shared("box-textured/BoxTextured.glb"),
        root.join("props/box.glb"),
    )
    .unwrap();
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/cornell-box/cornell-box.glb"),
        root.join("room.glb"),
    )
    .unwrap();
    std::fs::write(
        root.join("props/broken.glb"),
        b"glTF\x02\x00\x00\x00truncated",
    )
    .unwrap();
    std::fs::write(
        root.join("aobake.toml"),
        "[defaults]\nsize = 32\n[files.\"props/box.glb\"]\nsize = 48\n",
    )
    .unwrap();
}

/// Every file under `dir`, relative path → bytes.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    for e in walk(dir) {
        let rel = e.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
        out.insert(rel, std::fs::read(&e).unwrap());
    }
    out
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten() {
        let p = e.unwrap().path();
        if p.is_dir() {
            v.extend(walk(&p));
        } else {
            v.push(p);
        }
    }
    v
}

fn png_size(p: &Path) -> (u32, u32) {
    let img = image::open(p).unwrap_or_else(|e| panic!("{e}: {}", p.display()));
    (img.width(), img.height())
}

#[test]
fn a_folder_bakes_every_file_and_one_failure_does_not_stop_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let lib = dir.path().join("lib");
    library(&lib);
    let out = dir.path().join("out");
    let report = dir.path().join("report.json");
    let (l, o, r) = (
        lib.to_str().unwrap(),
        out.to_str().unwrap(),
        report.to_str().unwrap(),
    );
    let run = aobake(&[
        "bake",
        l,
        "-o",
        o,
        "--backend",
        "cpu",
        "--jobs",
        "2",
        "--report",
        r,
    ]);
    let err = stderr(&run);
    assert_eq!(run.status.code(), Some(1), "a file failed: {err}");
    // The failure names the file; the table lists every file.
    assert!(err.contains("props/broken.glb"), "{err}");
    assert!(
        err.contains("broken.glb") && err.contains("room.glb") && err.contains("props/box.glb")
    );
    // Per-file output folders; the broken one left nothing.
    assert!(out.join("room/room.baked.glb").is_file(), "{err}");
    assert!(out.join("props/box/box.baked.glb").is_file(), "{err}");
    assert!(
        !out.join("props/broken").exists(),
        "a failed file leaves nothing"
    );
    // aobake.toml: [defaults] 32 for the room, the per-file 48 for the box.
    assert_eq!(png_size(&out.join("room/floor_1.ao.png")), (32, 32));
    assert_eq!(png_size(&out.join("props/box/Mesh.ao.png")), (48, 48));

    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(v["summary"]["files"], 3);
    assert_eq!(v["summary"]["baked"], 2);
    assert_eq!(v["summary"]["failed"], 1);
    let files = v["files"].as_array().unwrap();
    let names: Vec<&str> = files.iter().map(|f| f["file"].as_str().unwrap()).collect();
    assert_eq!(names, ["props/box.glb", "props/broken.glb", "room.glb"]);
    assert!(files[1]["error"].as_str().unwrap().contains("broken.glb"));
    let room = &files[2];
    assert_eq!(room["settings"]["size"], 32);
    let objects = room["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 7, "cornell-box has 7 meshes");
    for ob in objects {
        assert!(ob["triangles"].as_u64().unwrap() > 0);
        assert!(ob["texels_covered"].as_u64().unwrap() > 0);
        assert!(ob["charts"].as_u64().unwrap() > 0);
        assert!(ob["stage_times_s"]["evaluate"].as_f64().unwrap() >= 0.0);
    }
    assert!(room["stage_times_s"]["load"].as_f64().is_some());
}

#[test]
fn unchanged_files_are_skipped_until_input_or_settings_change() {
    let dir = tempfile::tempdir().unwrap();
    let lib = dir.path().join("lib");
    library(&lib);
    std::fs::remove_file(lib.join("props/broken.glb")).unwrap();
    let out = dir.path().join("out");
    let (l, o) = (lib.to_str().unwrap(), out.to_str().unwrap());
    let report = dir.path().join("r.json");
    let r = report.to_str().unwrap();
    let statuses = |args: &[&str]| -> Vec<String> {
        let mut a = vec!["bake", l, "-o", o, "--backend", "cpu", "--report", r];
        a.extend_from_slice(args);
        let run = aobake(&a);
        assert!(run.status.success(), "{}", stderr(&run));
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        let files = v["files"].as_array().unwrap();
        files
            .iter()
            .map(|f| f["status"].as_str().unwrap().to_owned())
            .collect()
    };
    assert_eq!(statuses(&[]), ["baked", "baked"]);
    let before = tree(&out);
    assert_eq!(statuses(&[]), ["up to date", "up to date"]);
    assert_eq!(before, tree(&out), "a skipped file is not rewritten");
    assert_eq!(statuses(&["--force"]), ["baked", "baked"]);
    assert_eq!(
        before,
        tree(&out),
        "same input and settings: byte-identical outputs"
    );
    // A changed setting re-bakes; so does a changed input; so does a lost output.
    assert_eq!(statuses(&["--png-bits", "16"]), ["baked", "baked"]);
    assert_eq!(
        statuses(&["--png-bits", "16"]),
        ["up to date", "up to date"]
    );
    std::fs::copy(shared("duck/Duck.glb"), lib.join("room.glb")).unwrap();
    std::fs::remove_file(out.join("props/box/Mesh.ao.exr")).unwrap();
    let s = statuses(&["--png-bits", "16"]);
    assert_eq!(
        s,
        ["baked", "baked"],
        "lost output and changed input both re-bake"
    );
}

#[test]
fn shards_partition_the_batch() {
    let dir = tempfile::tempdir().unwrap();
    let lib = dir.path().join("lib");
    std::fs::create_dir_all(&lib).unwrap();
    let src = shared("box-textured/BoxTextured.glb");
    for i in 0..6 {
        std::fs::copy(&src, lib.join(format!("box{i}.glb"))).unwrap();
    }
    let l = lib.to_str().unwrap();
    let mut seen = Vec::new();
    for i in 1..=3 {
        let out = dir.path().join(format!("out{i}"));
        let report = dir.path().join(format!("r{i}.json"));
        let shard = format!("{i}/3");
        let run = aobake(&[
            "bake",
            l,
            "-o",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
            "--size",
            "16",
            "--shard",
            &shard,
            "--report",
            report.to_str().unwrap(),
        ]);
        assert!(run.status.success(), "{}", stderr(&run));
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        for f in v["files"].as_array().unwrap() {
            seen.push(f["file"].as_str().unwrap().to_owned());
        }
    }
    seen.sort();
    let all: Vec<String> = (0..6).map(|i| format!("box{i}.glb")).collect();
    assert_eq!(seen, all, "every file in exactly one shard");
    let bad = aobake(&["bake", l, "--shard", "4/3"]);
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
}

#[test]
fn a_bad_aobake_toml_fails_its_files_with_its_path() {
    let dir = tempfile::tempdir().unwrap();
    let lib = dir.path().join("lib");
    std::fs::create_dir_all(&lib).unwrap();
    std::fs::copy(shared("box-textured/BoxTextured.glb"), lib.join("a.glb")).unwrap();
    std::fs::write(lib.join("aobake.toml"), "[defaults]\nsize = 100000\n").unwrap();
    let out = dir.path().join("out");
    let run = aobake(&[
        "bake",
        lib.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ]);
    let err = stderr(&run);
    assert_eq!(run.status.code(), Some(1), "{err}");
    assert!(
        err.contains("invalid aobake.toml") && err.contains("size must be within"),
        "{err}"
    );
    assert!(
        err.contains(&lib.join("aobake.toml").display().to_string()),
        "{err}"
    );
    assert!(!out.join("a").exists());
}
