//! The files one bake writes, removed again unless the bake succeeds.
//!
//! Why: a failed or cancelled bake (a broken input found late, a refused
//! memory estimate, a lost GPU, Ctrl-C) must leave the output folder as it
//! found it; each file is written atomically, and this list takes back the
//! ones already written (and the folder, if the bake created it).

use std::path::{Path, PathBuf};

use crate::error::BakeError;

/// The files of this run: removed again (and the output folder, if this run
/// created it and it is empty again) unless [`WrittenFiles::keep`] is called.
pub(crate) struct WrittenFiles {
    pub(crate) files: Vec<PathBuf>,
    created_dir: Option<PathBuf>,
}

impl WrittenFiles {
    /// Creates `dir` if missing.
    pub(crate) fn create(dir: &Path) -> Result<Self, BakeError> {
        let created_dir = (!dir.exists()).then(|| dir.to_path_buf());
        std::fs::create_dir_all(dir).map_err(|reason| BakeError::OutputDir {
            path: dir.to_path_buf(),
            reason,
        })?;
        Ok(WrittenFiles {
            files: Vec::new(),
            created_dir,
        })
    }

    pub(crate) fn push(&mut self, path: &Path) {
        self.files.push(path.to_path_buf());
    }

    /// The bake succeeded: keep everything, and say what it was.
    pub(crate) fn keep(mut self) -> Vec<PathBuf> {
        self.created_dir = None;
        std::mem::take(&mut self.files)
    }
}

impl Drop for WrittenFiles {
    fn drop(&mut self) {
        for p in &self.files {
            let _ = std::fs::remove_file(p);
        }
        if let Some(dir) = &self.created_dir {
            let _ = std::fs::remove_dir(dir);
        }
    }
}
