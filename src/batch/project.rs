//! `aobake.toml`: per-folder defaults and per-file overrides for batch bakes.
//!
//! Why: an asset library needs different settings for different assets (a
//! hero prop at 2048², a rock at 256², a kit piece baked in its own second UV
//! set), and those choices belong with the assets in version control, not in
//! a CI script. The nearest `aobake.toml` at or above a file (up to the folder
//! the batch was started on) applies:
//!
//! ```toml
//! [defaults]
//! size = 512
//! max-distance = "10%"      # world units (0.5), a percentage, or "inf"
//! occluders = "self"        # or "scene"
//! instances = "split"       # or "shared"; default: split with scene occluders
//!
//! [files."props/crate.glb"] # relative to this file's folder, '/'-separated
//! size = 256
//! texcoord = 1              # bake into the existing TEXCOORD_1
//! ```
//!
//! Precedence: options given on the command line, then the file's entry, then
//! `[defaults]`, then the built-in defaults.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::config::{BakeConfig, InstanceMaps, OccluderScope};
use crate::distance::{DistanceError, MaxDistance};
use crate::map::{MapSize, MapSizeError};
use crate::stages::unwrap::{UvSource, MAX_TEXCOORD_SET};

/// The name looked for.
pub const FILE_NAME: &str = "aobake.toml";

/// Settings one table of `aobake.toml` may give; unset fields inherit.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Overrides {
    /// Map edge in texels, within [`MapSize::MIN`]..=[`MapSize::MAX`].
    pub size: Option<u32>,
    /// δ: a number (world units) or a string ("0.5", "10%", "inf").
    pub max_distance: Option<DistanceValue>,
    /// "self" or "scene".
    pub occluders: Option<ScopeValue>,
    /// "split" or "shared" (maps per mesh instance, see [`InstanceMaps`]).
    pub instances: Option<InstancesValue>,
    /// Use the existing TEXCOORD_N instead of unwrapping, 0..=[`MAX_TEXCOORD_SET`].
    pub texcoord: Option<u32>,
}

/// A max distance as written in TOML.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum DistanceValue {
    /// World units.
    Number(f64),
    /// "0.5", "10%" or "inf".
    Text(String),
}

/// An occluder scope as written in TOML.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ScopeValue {
    /// The object itself.
    #[serde(rename = "self")]
    SelfOnly,
    /// The whole scene.
    Scene,
}

impl From<ScopeValue> for OccluderScope {
    fn from(v: ScopeValue) -> Self {
        match v {
            ScopeValue::SelfOnly => OccluderScope::SelfOnly,
            ScopeValue::Scene => OccluderScope::Scene,
        }
    }
}

/// Maps per mesh instance as written in TOML.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum InstancesValue {
    /// One map per instance.
    Split,
    /// One map per mesh.
    Shared,
}

impl From<InstancesValue> for InstanceMaps {
    fn from(v: InstancesValue) -> Self {
        match v {
            InstancesValue::Split => InstanceMaps::Split,
            InstancesValue::Shared => InstanceMaps::Shared,
        }
    }
}

/// A setting that `aobake.toml` can give.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Setting {
    /// `size`.
    Size,
    /// `max-distance`.
    MaxDistance,
    /// `occluders`.
    Occluders,
    /// `instances`.
    Instances,
    /// `texcoord`.
    Texcoord,
}

impl Overrides {
    /// The map size.
    pub fn size(&self) -> Option<Result<MapSize, MapSizeError>> {
        self.size.map(MapSize::new)
    }

    /// The max distance.
    pub fn max_distance(&self) -> Option<Result<MaxDistance, DistanceError>> {
        self.max_distance.as_ref().map(|d| match d {
            DistanceValue::Number(v) => match *v as f32 {
                w if w > 0.0 && w.is_finite() => Ok(MaxDistance::World(w)),
                _ => Err(DistanceError::NotPositive {
                    text: v.to_string(),
                }),
            },
            DistanceValue::Text(t) => t.parse(),
        })
    }

    fn check(&self) -> Result<(), String> {
        if let Some(Err(e)) = self.size() {
            return Err(format!(
                "size must be within {}..={}, got {}",
                MapSize::MIN,
                MapSize::MAX,
                e.edge
            ));
        }
        if let Some(t) = self.texcoord {
            if t > MAX_TEXCOORD_SET {
                return Err(format!(
                    "texcoord must be within 0..={MAX_TEXCOORD_SET}, got {t}"
                ));
            }
        }
        if let Some(Err(e)) = self.max_distance() {
            return Err(format!("max-distance: {e}"));
        }
        Ok(())
    }

    /// Sets in `config` every setting given here, except those `fixed` keeps
    /// (the command line's). Values were checked when the file was parsed.
    pub fn apply(&self, config: &mut BakeConfig, fixed: impl Fn(Setting) -> bool) {
        if let (Some(Ok(s)), false) = (self.size(), fixed(Setting::Size)) {
            config.size = s;
        }
        if let (Some(Ok(d)), false) = (self.max_distance(), fixed(Setting::MaxDistance)) {
            config.max_distance = d;
        }
        if let (Some(s), false) = (self.occluders, fixed(Setting::Occluders)) {
            config.occluders = s.into();
        }
        if let (Some(i), false) = (self.instances, fixed(Setting::Instances)) {
            config.instances = i.into();
        }
        if let (Some(t), false) = (self.texcoord, fixed(Setting::Texcoord)) {
            config.uv = UvSource::Existing(t);
        }
    }

    /// `self` with the unset fields taken from `base`.
    pub fn or(&self, base: &Overrides) -> Overrides {
        Overrides {
            size: self.size.or(base.size),
            max_distance: self.max_distance.clone().or(base.max_distance.clone()),
            occluders: self.occluders.or(base.occluders),
            instances: self.instances.or(base.instances),
            texcoord: self.texcoord.or(base.texcoord),
        }
    }
}

/// One parsed `aobake.toml`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ProjectFile {
    /// Settings for every file under this folder.
    #[serde(default)]
    pub defaults: Overrides,
    /// Per-file settings, keyed by path relative to this file's folder.
    #[serde(default)]
    pub files: BTreeMap<String, Overrides>,
}

/// Why an `aobake.toml` could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ProjectError {
    /// Unreadable.
    #[error("cannot read {FILE_NAME} ({reason}): {path}")]
    Read {
        /// What went wrong.
        reason: String,
        /// The file.
        path: PathBuf,
    },
    /// Not valid TOML, or a setting out of range.
    #[error("invalid {FILE_NAME} ({reason}): {path}")]
    Invalid {
        /// What is wrong, with the line when known.
        reason: String,
        /// The file.
        path: PathBuf,
    },
}

impl ProjectFile {
    /// Parses the text of an `aobake.toml` found at `path`.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ProjectError> {
        let invalid = |reason: String| ProjectError::Invalid {
            reason,
            path: path.to_path_buf(),
        };
        let f: ProjectFile =
            toml::from_str(text).map_err(|e| invalid(e.to_string().trim().replace('\n', " ")))?;
        f.defaults
            .check()
            .map_err(|e| invalid(format!("[defaults] {e}")))?;
        for (k, o) in &f.files {
            o.check()
                .map_err(|e| invalid(format!("[files.\"{k}\"] {e}")))?;
        }
        Ok(f)
    }
}

/// The settings `aobake.toml` gives `input`: the nearest one at or above the
/// file's folder, searching no higher than `root`. `None` when there is none.
pub fn overrides_for(input: &Path, root: &Path) -> Result<Option<Overrides>, ProjectError> {
    let input_abs = absolute(input);
    let root_abs = absolute(root);
    let mut dir = input_abs.parent().map(Path::to_path_buf);
    while let Some(d) = dir {
        let candidate = d.join(FILE_NAME);
        if candidate.is_file() {
            let text = std::fs::read_to_string(&candidate).map_err(|e| ProjectError::Read {
                reason: e.kind().to_string(),
                path: candidate.clone(),
            })?;
            let file = ProjectFile::parse(&text, &candidate)?;
            let rel = input_abs
                .strip_prefix(&d)
                .map(|r| {
                    r.components()
                        .map(|c| c.as_os_str().to_string_lossy())
                        .collect::<Vec<_>>()
                        .join("/")
                })
                .unwrap_or_default();
            let own = file.files.get(&rel).cloned().unwrap_or_default();
            return Ok(Some(own.or(&file.defaults)));
        }
        if d == root_abs || !d.starts_with(&root_abs) {
            break;
        }
        dir = d.parent().map(Path::to_path_buf);
    }
    Ok(None)
}

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_defaults_files_and_rejects_bad_values() {
        let p = Path::new("aobake.toml");
        let f = ProjectFile::parse(
            "[defaults]\nsize = 512\nmax-distance = \"10%\"\n\
             [files.\"props/a.glb\"]\nsize = 256\ntexcoord = 1\nmax-distance = 0.25\noccluders = \"scene\"\ninstances = \"shared\"\n",
            p,
        )
        .unwrap();
        assert_eq!(f.defaults.size, Some(512));
        let a = &f.files["props/a.glb"];
        assert_eq!(a.max_distance(), Some(Ok(MaxDistance::World(0.25))));
        assert_eq!(a.occluders, Some(ScopeValue::Scene));
        assert_eq!(a.instances, Some(InstancesValue::Shared));
        let merged = a.or(&f.defaults);
        assert_eq!((merged.size, merged.texcoord), (Some(256), Some(1)));
        for bad in [
            "[defaults]\nsize = 8\n",
            "[defaults]\ntexcoord = 9\n",
            "[defaults]\nmax-distance = \"-3\"\n",
            "[defaults]\nsiz = 512\n",
            "[defaults]\noccluders = \"all\"\n",
            "[defaults]\ninstances = \"each\"\n",
            "size = ",
        ] {
            let e = ProjectFile::parse(bad, p).unwrap_err().to_string();
            assert!(
                e.starts_with("invalid aobake.toml (") && e.ends_with(": aobake.toml"),
                "{e}"
            );
        }
    }

    #[test]
    fn nearest_file_up_to_the_root_applies() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("lib");
        std::fs::create_dir_all(root.join("props/small")).unwrap();
        std::fs::write(dir.path().join(FILE_NAME), "[defaults]\nsize = 2048\n").unwrap();
        std::fs::write(
            root.join(FILE_NAME),
            "[defaults]\nsize = 512\n[files.\"props/small/b.glb\"]\nsize = 64\n",
        )
        .unwrap();
        let get = |f: &str| {
            overrides_for(&root.join(f), &root)
                .unwrap()
                .and_then(|o| o.size)
        };
        assert_eq!(get("a.glb"), Some(512));
        assert_eq!(get("props/small/b.glb"), Some(64));
        assert_eq!(get("props/c.glb"), Some(512));
        // The file above the root is never read.
        std::fs::remove_file(root.join(FILE_NAME)).unwrap();
        assert_eq!(get("a.glb"), None);
    }
}
