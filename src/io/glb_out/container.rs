//! The container formats of the baked output: one GLB (JSON + BIN chunks), or
//! a `.gltf` JSON with its `.bin` beside it. Both are written atomically
//! (temporary file, then rename), so a failed write leaves nothing behind.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use super::{align, uri_encode, Doc, GlbError, MAX_GLB};

impl Doc<'_> {
    /// Writes `output` (.gltf JSON) and `<output stem>.bin` beside it; images
    /// stay embedded as buffer views. The .bin is written first, so a .gltf on
    /// disk always has its buffer.
    pub(super) fn write_gltf(&mut self, output: &Path) -> Result<(u64, Vec<PathBuf>), GlbError> {
        let werr = |path: &Path, error| GlbError::Write {
            path: path.to_path_buf(),
            error,
        };
        align(&mut self.bin, 4);
        let mut files = Vec::new();
        let bin_path = output.with_extension("bin");
        if self.bin.is_empty() {
            self.root.shift_remove("buffers");
        } else {
            let name = bin_path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            self.root.insert(
                "buffers".into(),
                json!([{"byteLength": self.bin.len(), "uri": uri_encode(&name)}]),
            );
            crate::io::maps::write_atomic(&bin_path, |w| w.write_all(&self.bin))
                .map_err(|e| werr(&bin_path, e))?;
            files.push(bin_path.clone());
        }
        self.set_generator();
        let mut json = serde_json::to_vec_pretty(&self.root)
            .map_err(|e| self.invalid(format!("cannot encode JSON: {e}")))?;
        json.push(b'\n');
        if let Err(e) = crate::io::maps::write_atomic(output, |w| w.write_all(&json)) {
            if let Some(b) = files.first() {
                let _ = std::fs::remove_file(b);
            }
            return Err(werr(output, e));
        }
        files.push(output.to_path_buf());
        Ok(((json.len() + self.bin.len()) as u64, files))
    }

    pub(super) fn set_generator(&mut self) {
        if let Some(asset) = self.root.get_mut("asset").and_then(Value::as_object_mut) {
            asset
                .entry("generator")
                .or_insert(json!(concat!("aobake ", env!("CARGO_PKG_VERSION"))));
        }
    }

    pub(super) fn write(&mut self, output: &Path) -> Result<u64, GlbError> {
        align(&mut self.bin, 4);
        if self.bin.is_empty() {
            self.root.shift_remove("buffers");
        } else {
            self.root
                .insert("buffers".into(), json!([{"byteLength": self.bin.len()}]));
        }
        self.set_generator();
        let mut json = serde_json::to_vec(&self.root)
            .map_err(|e| self.invalid(format!("cannot encode JSON: {e}")))?;
        json.resize(json.len().next_multiple_of(4), b' ');
        let bin_chunk = if self.bin.is_empty() {
            0
        } else {
            8 + self.bin.len()
        };
        let total = 12 + 8 + json.len() + bin_chunk;
        if total > MAX_GLB {
            return Err(self.invalid("the output would exceed the 4 GiB GLB limit"));
        }
        let le = |n: usize| (n as u32).to_le_bytes();
        let mut head = [
            b"glTF".as_slice(),
            &le(2),
            &le(total),
            &le(json.len()),
            b"JSON",
            &json,
        ]
        .concat();
        if bin_chunk > 0 {
            head.extend([le(self.bin.len()).as_slice(), b"BIN\0"].concat());
        }
        let werr = |error| GlbError::Write {
            path: output.to_path_buf(),
            error,
        };
        let dir = output
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let mut tmp = tempfile::Builder::new()
            .prefix(".aobake-")
            .suffix(".glb.tmp")
            .tempfile_in(dir)
            .map_err(werr)?;
        tmp.write_all(&head)
            .and_then(|()| tmp.write_all(&self.bin))
            .map_err(werr)?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _; // a tempfile is 0600; the output is a normal file
            tmp.as_file()
                .set_permissions(std::fs::Permissions::from_mode(0o644))
                .map_err(werr)?;
        }
        tmp.as_file().sync_all().map_err(werr)?;
        tmp.persist(output).map_err(|e| werr(e.error))?;
        Ok(total as u64)
    }
}
