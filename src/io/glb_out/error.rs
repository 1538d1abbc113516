//! Why the baked glTF could not be written, with the file concerned last.

use std::path::PathBuf;

/// Why the baked GLB could not be written. The messages end with the file concerned.
#[derive(Debug, thiserror::Error)]
pub enum GlbError {
    /// A file could not be read: the input, an external buffer or an external image.
    #[error("cannot read {what} ({}): {}", io_reason(.error), .path.display())]
    Read {
        /// What was being read (`"input"`, `"buffer 0"`, `"image 2"`).
        what: String,
        /// The file.
        path: PathBuf,
        /// The I/O error (its reason is part of the message).
        error: std::io::Error,
    },
    /// The input is not a well-formed glTF/GLB, or an index in it is out of range.
    #[error("invalid glTF input ({detail}): {}", .path.display())]
    Invalid {
        /// What is wrong, and where in the document.
        detail: String,
        /// The input file.
        path: PathBuf,
    },
    /// The bake data does not fit the input (mesh, primitive or vertex index out of range, ...).
    #[error("bake does not fit the input ({detail}): {}", .path.display())]
    Bake {
        /// What does not fit.
        detail: String,
        /// The input file.
        path: PathBuf,
    },
    /// The output could not be written (nothing is left behind).
    #[error("cannot write output ({}): {}", io_reason(.error), .path.display())]
    Write {
        /// The output file.
        path: PathBuf,
        /// The I/O error (its reason is part of the message).
        error: std::io::Error,
    },
}

/// An I/O error's reason in lowercase, without the OS error number.
pub(super) fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "file not found".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => {
            let s = e.to_string();
            let s = s.split(" (os error").next().unwrap_or_default();
            let mut c = s.chars();
            c.next()
                .map(|f| f.to_lowercase().chain(c).collect())
                .unwrap_or_default()
        }
    }
}
