//! Replays the fuzz corpus (`fuzz/corpus/<target>/`, the regressions in
//! `fuzz/regressions/<target>/` and the shared bad inputs) through the fuzz
//! targets' bodies in [`aobake::fuzzing`], on stable, so that CI runs every
//! input the fuzzers were seeded with or once crashed on. The valid seeds
//! must also still be read as valid, so a reader that starts refusing
//! everything fails here.

use std::path::{Path, PathBuf};

use aobake::io::maps::decode_exr;
use aobake::stages::load::load_slice;

fn files(target: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz");
    let mut out = Vec::new();
    for dir in ["corpus", "regressions"] {
        let Ok(rd) = std::fs::read_dir(root.join(dir).join(target)) else {
            continue;
        };
        out.extend(rd.map(|e| e.unwrap().path()));
    }
    out.sort();
    out
}

fn replay(target: &str, body: fn(&[u8])) -> usize {
    let all = files(target);
    for f in &all {
        eprintln!("{target}: {}", f.display());
        body(&std::fs::read(f).unwrap());
    }
    all.len()
}

#[test]
fn load_gltf_corpus() {
    assert!(replay("load_gltf", aobake::fuzzing::load_gltf) >= 8);
    for f in files("load_gltf") {
        if f.parent().unwrap().ends_with("corpus/load_gltf") {
            let bytes = std::fs::read(&f).unwrap();
            let scene =
                load_slice(&f, &bytes).unwrap_or_else(|e| panic!("seed {}: {e}", f.display()));
            assert!(!scene.objects.is_empty());
        }
    }
    // The shared bad inputs, where this checkout has them.
    let bad = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/bad-input");
    if bad.exists() {
        for e in walkdir::WalkDir::new(&bad) {
            let p = e.unwrap().into_path();
            if p.extension().is_some_and(|x| x == "gltf" || x == "glb") {
                let bytes = std::fs::read(&p).unwrap();
                aobake::fuzzing::load_gltf(&bytes);
                aobake::fuzzing::texcoord(&[&[0u8][..], &bytes].concat());
            }
        }
    }
}

#[test]
fn texcoord_corpus() {
    assert!(replay("texcoord", aobake::fuzzing::texcoord) >= 8);
}

#[test]
fn project_toml_corpus() {
    assert!(replay("project_toml", aobake::fuzzing::project_toml) >= 3);
    for f in files("project_toml") {
        if f.parent().unwrap().ends_with("corpus/project_toml") {
            let text = std::fs::read_to_string(&f).unwrap();
            aobake::batch::project::ProjectFile::parse(&text, &f)
                .unwrap_or_else(|e| panic!("seed {}: {e}", f.display()));
        }
    }
}

#[test]
fn exr_corpus() {
    assert!(replay("exr", aobake::fuzzing::exr) >= 3);
    for f in files("exr") {
        if f.parent().unwrap().ends_with("corpus/exr") {
            let bytes = std::fs::read(&f).unwrap();
            let (v, w, h) =
                decode_exr(&bytes, &f).unwrap_or_else(|e| panic!("seed {}: {e}", f.display()));
            assert_eq!(v.len(), w * h);
        }
    }
}

#[test]
fn an_exr_header_that_declares_a_huge_layer_is_refused_before_decoding() {
    // The f32 4×4 seed with its data window widened to 2^20 × 2^20 texels.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/exr/f32-4x4.exr");
    let mut bytes = std::fs::read(&path).unwrap();
    let at = bytes
        .windows(10)
        .position(|w| w == b"dataWindow")
        .expect("a dataWindow attribute");
    // name\0 type\0 size(4) then xMin yMin xMax yMax.
    let values = at + "dataWindow\0box2i\0".len() + 4;
    bytes[values + 8..values + 12].copy_from_slice(&((1i32 << 20) - 1).to_le_bytes());
    bytes[values + 12..values + 16].copy_from_slice(&((1i32 << 20) - 1).to_le_bytes());
    let err = decode_exr(&bytes, &path).unwrap_err().to_string();
    assert!(err.contains("1048576x1048576"), "{err}");
}
