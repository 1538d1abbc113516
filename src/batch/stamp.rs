//! Incremental bakes: a stamp beside the outputs records a hash of the input
//! bytes (the glTF and every external buffer and image it references), the
//! settings and the tool version, and the files the bake wrote.
//!
//! Why: a library of hundreds of assets is re-baked on every CI run, and only
//! the changed ones should cost time. The stamp is written last and atomically,
//! so a stamp only exists for a finished bake; an unchanged input is skipped
//! only if every output it lists still exists. Byte content, not modification
//! times, decides (a fresh CI checkout touches every file).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::BakeConfig;
use crate::io::maps;
use crate::stages::evaluate::Evaluator;

/// Why the stamp could not be computed or written.
#[derive(Debug, thiserror::Error)]
pub enum StampError {
    /// An input file could not be read.
    #[error("cannot read ({reason}): {path}")]
    Read {
        /// What went wrong.
        reason: String,
        /// The file.
        path: PathBuf,
    },
    /// The stamp could not be written.
    #[error("cannot write the stamp ({reason}): {path}")]
    Write {
        /// What went wrong.
        reason: String,
        /// The stamp file.
        path: PathBuf,
    },
}

/// The stamp file's content.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
struct Stamp {
    /// "aobake <version>".
    tool: String,
    /// blake3 of tool version, settings and input bytes, hex.
    key: String,
    /// The settings, as hashed.
    settings: String,
    /// The outputs, file names relative to the stamp's folder.
    outputs: Vec<String>,
}

/// Where the stamp of `config`'s bake lives: `<output_dir>/<stem>.aobake.json`.
pub fn path(config: &BakeConfig) -> PathBuf {
    let stem = config
        .input
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scene");
    config.output_dir.join(format!("{stem}.aobake.json"))
}

/// The settings that change the outputs, as one line: the configuration
/// without its paths, plus the kind of backend that evaluates it (the GPU and
/// CPU sums differ in the last bits).
pub fn settings(config: &BakeConfig, evaluator: &Evaluator) -> String {
    format!("{} evaluator={}", settings_line(config), evaluator.kind())
}

/// The hash of everything a bake of `config` reads.
pub fn key(config: &BakeConfig, evaluator: &Evaluator) -> Result<String, StampError> {
    let mut h = blake3::Hasher::new();
    h.update(concat!("aobake ", env!("CARGO_PKG_VERSION"), "\n").as_bytes());
    h.update(settings(config, evaluator).as_bytes());
    hash_file(&mut h, &config.input)?;
    // A high-to-low bake reads the high-poly model too.
    if let Some(high) = &config.high {
        hash_file(&mut h, &high.path)?;
    }
    Ok(h.finalize().to_hex().to_string())
}

/// Hashes the bytes of glTF `path` and of the buffers and images it names.
fn hash_file(h: &mut blake3::Hasher, path: &Path) -> Result<(), StampError> {
    let read = |p: &Path| {
        std::fs::read(p).map_err(|e| StampError::Read {
            reason: e.kind().to_string(),
            path: p.to_path_buf(),
        })
    };
    let bytes = read(path)?;
    h.update(&(bytes.len() as u64).to_le_bytes());
    h.update(&bytes);
    // A .gltf's buffers and images are inputs too.
    for uri in external_uris(&bytes) {
        let p = path
            .parent()
            .unwrap_or(Path::new("."))
            .join(percent_decode(&uri));
        h.update(uri.as_bytes());
        match std::fs::read(&p) {
            Ok(b) => {
                h.update(&(b.len() as u64).to_le_bytes());
                h.update(&b);
            }
            // Missing: the bake itself reports it; hash the absence.
            Err(_) => {
                h.update(b"<missing>");
            }
        }
    }
    Ok(())
}

/// Whether the outputs of `config` are those of a finished bake with `key`.
pub fn is_fresh(config: &BakeConfig, key: &str) -> bool {
    let Ok(text) = std::fs::read_to_string(path(config)) else {
        return false;
    };
    let Ok(stamp) = serde_json::from_str::<Stamp>(&text) else {
        return false;
    };
    stamp.key == key
        && !stamp.outputs.is_empty()
        && stamp
            .outputs
            .iter()
            .all(|f| config.output_dir.join(f).is_file())
}

/// Writes the stamp for a finished bake that wrote `files`; returns its path.
pub fn write(config: &BakeConfig, key: &str, files: &[PathBuf]) -> Result<PathBuf, StampError> {
    let p = path(config);
    let stamp = Stamp {
        tool: concat!("aobake ", env!("CARGO_PKG_VERSION")).into(),
        key: key.into(),
        settings: settings_line(config),
        outputs: files
            .iter()
            .filter_map(|f| f.strip_prefix(&config.output_dir).ok())
            .map(|f| f.to_string_lossy().replace('\\', "/"))
            .collect(),
    };
    let mut text = serde_json::to_string_pretty(&stamp).expect("a stamp serialises");
    text.push('\n');
    maps::write_atomic(&p, |w| w.write_all(text.as_bytes())).map_err(|e| StampError::Write {
        reason: e.to_string(),
        path: p.clone(),
    })?;
    Ok(p)
}

fn settings_line(config: &BakeConfig) -> String {
    let mut c = config.clone();
    c.input = PathBuf::new();
    c.output_dir = PathBuf::new();
    // `auto` and `cpu` that resolve to the same evaluator bake the same maps;
    // the evaluator kind is hashed instead (see `settings`).
    c.occlusion.set_backend(Default::default());
    format!("{c:?}")
}

/// External (non-data) `uri`s of buffers and images in a .gltf JSON; none for a GLB.
fn external_uris(bytes: &[u8]) -> Vec<String> {
    if bytes.starts_with(b"glTF") {
        return Vec::new();
    }
    let Ok(v) = serde_json::from_slice::<serde_json::Value>(bytes) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for key in ["buffers", "images"] {
        for o in v.get(key).and_then(|a| a.as_array()).into_iter().flatten() {
            if let Some(u) = o.get("uri").and_then(|u| u.as_str()) {
                if !u.starts_with("data:") {
                    out.push(u.to_owned());
                }
            }
        }
    }
    out
}

fn percent_decode(s: &str) -> String {
    let hex = |c: u8| (c as char).to_digit(16).map(|d| d as u8);
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push(h * 16 + l);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::BakeConfig;

    #[test]
    fn key_follows_bytes_settings_and_external_files() {
        let dir = tempfile::tempdir().unwrap();
        let gltf = dir.path().join("m.gltf");
        std::fs::write(dir.path().join("m%20b.bin"), b"0123").unwrap();
        std::fs::write(
            &gltf,
            br#"{"asset":{"version":"2.0"},"buffers":[{"uri":"m%20b.bin","byteLength":4}]}"#,
        )
        .unwrap();
        let config = BakeConfig {
            input: gltf.clone(),
            output_dir: dir.path().join("out"),
            ..Default::default()
        };
        let e = Evaluator::Cpu;
        let k0 = key(&config, &e).unwrap();
        assert_eq!(k0, key(&config, &e).unwrap(), "deterministic");
        // The output folder is not a setting.
        let moved = BakeConfig {
            output_dir: dir.path().join("elsewhere"),
            ..config.clone()
        };
        assert_eq!(k0, key(&moved, &e).unwrap());
        let bigger = BakeConfig {
            size: crate::MapSize::new(512).unwrap(),
            ..config.clone()
        };
        assert_ne!(k0, key(&bigger, &e).unwrap(), "settings are hashed");
        std::fs::write(dir.path().join("m%20b.bin"), b"0124").unwrap();
        assert_eq!(
            k0,
            key(&config, &e).unwrap(),
            "the literal name is not the file"
        );
        std::fs::write(dir.path().join("m b.bin"), b"0124").unwrap();
        let k1 = key(&config, &e).unwrap();
        std::fs::write(dir.path().join("m b.bin"), b"0125").unwrap();
        assert_ne!(k1, key(&config, &e).unwrap(), "external buffers are hashed");
    }

    #[test]
    fn fresh_only_with_same_key_and_all_outputs() {
        let dir = tempfile::tempdir().unwrap();
        let config = BakeConfig {
            input: dir.path().join("a.glb"),
            output_dir: dir.path().to_path_buf(),
            ..Default::default()
        };
        let out = dir.path().join("A.ao.exr");
        std::fs::write(&out, b"x").unwrap();
        assert!(!is_fresh(&config, "k"), "no stamp yet");
        let p = write(&config, "k", std::slice::from_ref(&out)).unwrap();
        assert_eq!(p, dir.path().join("a.aobake.json"));
        assert!(is_fresh(&config, "k"));
        assert!(!is_fresh(&config, "other"));
        std::fs::remove_file(&out).unwrap();
        assert!(!is_fresh(&config, "k"), "an output is gone");
    }
}
