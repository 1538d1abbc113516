//! The bodies of the fuzz targets in `fuzz/`, one function per target.
//!
//! Why in the library: the targets (built by cargo-fuzz on nightly) and the
//! corpus replay in `tests/fuzz_corpus.rs` (stable, in CI) must run the same
//! code, so each target is a one-line call of a function here. Each takes
//! arbitrary bytes and must return without panicking; errors are the
//! expected outcome for most inputs and are dropped.

use std::path::Path;

use crate::map::MapSize;
use crate::stages::{gbuffer, load, unwrap};

/// Where fuzzed bytes claim to live: a folder that does not exist, so that
/// relative buffer URIs fail the same way on every machine.
const FUZZ_PATH: &str = "/nonexistent-aobake-fuzz/input.glb";

/// The scene loader on GLB or glTF bytes.
pub fn load_gltf(data: &[u8]) {
    let _ = load::load_slice(Path::new(FUZZ_PATH), data);
}

/// `--texcoord N`: byte 0 picks the set (0..=3), the rest is the file. Each
/// loaded object's UVs are checked and rasterised into a small map.
pub fn texcoord(data: &[u8]) {
    let Some((&set, file)) = data.split_first() else {
        return;
    };
    let Ok(scene) = load::load_slice(Path::new(FUZZ_PATH), file) else {
        return;
    };
    let size = MapSize::new(MapSize::MIN).expect("the smallest map size is valid");
    for object in &scene.objects {
        let source = unwrap::UvSource::Existing(u32::from(set % 4));
        if let Ok(uvs) = unwrap::bake_uvs(object, &source, size) {
            let receivers: Vec<_> = uvs.uv_triangles().collect();
            let _ = gbuffer::rasterize_map(size, &receivers);
        }
    }
}

/// `aobake.toml` text (invalid UTF-8 is replaced, as a reader would see it).
pub fn project_toml(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let _ = crate::batch::project::ProjectFile::parse(&text, Path::new("aobake.toml"));
}

/// The EXR map reader of `aobake compare`.
pub fn exr(data: &[u8]) {
    let _ = crate::io::maps::decode_exr(data, Path::new("fuzz.exr"));
}
