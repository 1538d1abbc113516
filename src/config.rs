//! Everything one bake needs, grouped by the stage that reads it.
//!
//! Why grouped: each stage's options struct is documented (units, defaults)
//! where the stage is; [`BakeConfig`] only says which stage gets which, so the
//! command line, `aobake.toml` and library callers all start from the same
//! `Default` and the same declared ranges.

use std::path::PathBuf;

use crate::distance::MaxDistance;
use crate::map::MapSize;
use crate::memory::MemoryLimit;
use crate::stages::bent::BentOptions;
use crate::stages::evaluate::Occlusion;
use crate::stages::pad::Padding;
use crate::stages::transfer::HighPoly;
use crate::stages::unwrap::UvSource;
use crate::stages::write::WriteOptions;

/// Which triangles occlude an object's texels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OccluderScope {
    /// Only the object's own triangles: what the runtime compositor expects.
    #[default]
    SelfOnly,
    /// Every triangle of every instance in the scene (fully static assets).
    Scene,
}

/// Whether the instances of a mesh (the nodes that use it) get one map each.
///
/// Why a choice: with [`OccluderScope::Scene`] each instance sits in its own
/// surroundings, so one map baked for the first instance is wrong for the
/// others; with [`OccluderScope::SelfOnly`] rigidly placed instances have the
/// same self-occlusion, and one map is right for all of them (and smaller).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum InstanceMaps {
    /// [`InstanceMaps::Split`] with scene occluders, [`InstanceMaps::Shared`]
    /// with self occluders (the default).
    #[default]
    Auto,
    /// One map per instance: instance 0 keeps the mesh's name, instance k ≥ 1
    /// is named `<mesh>.<k>`; one unwrap per mesh, shared by its instances.
    /// Honoured with self occluders too (maps differ only where instances are
    /// scaled differently).
    Split,
    /// One map per mesh, baked for its first instance and used by all of them.
    Shared,
}

impl InstanceMaps {
    /// Whether each instance gets its own map when occluders are `scope`.
    pub fn split(self, scope: OccluderScope) -> bool {
        match self {
            InstanceMaps::Auto => scope == OccluderScope::Scene,
            InstanceMaps::Split => true,
            InstanceMaps::Shared => false,
        }
    }
}

/// One bake: an input file, where its outputs go, and each stage's options.
/// Fields are public; start from `Default`.
#[derive(Clone, Debug, PartialEq)]
pub struct BakeConfig {
    /// The glTF/GLB to bake.
    pub input: PathBuf,
    /// Folder for the maps and the baked glTF (created if missing). Default `out`.
    pub output_dir: PathBuf,
    /// Map edge in texels. Default 1024.
    pub size: MapSize,
    /// Unwrap stage: bake UVs, unwrapped (default) or an existing set.
    pub uv: UvSource,
    /// Max distance δ. Default 10% of the scene diagonal.
    pub max_distance: MaxDistance,
    /// Occluders of each object. Default: the object itself.
    pub occluders: OccluderScope,
    /// One map per mesh instance or per mesh. Default: per instance with
    /// scene occluders, per mesh with self occluders.
    pub instances: InstanceMaps,
    /// Evaluate stage: the method and its options (the plan stage's culling
    /// is one of them). Default: analytic.
    pub occlusion: Occlusion,
    /// Pad stage. Default push-pull.
    pub padding: Padding,
    /// Transfer stage: the high-poly model of a high-to-low bake, whose
    /// surface the texels move onto and whose triangles occlude (then
    /// `occluders` is not read). Default `None`: the input bakes itself.
    pub high: Option<HighPoly>,
    /// Bent-normal stage (`<mesh>.bent.exr`/`.png`): `None` (the default)
    /// bakes none.
    pub bent: Option<BentOptions>,
    /// Write stage: file formats and the baked glTF.
    pub write: WriteOptions,
    /// The memory the bake may use; checked against its estimate before
    /// the large allocations. Default: a share of the memory available.
    pub memory: MemoryLimit,
}

impl Default for BakeConfig {
    fn default() -> Self {
        BakeConfig {
            input: PathBuf::new(),
            output_dir: PathBuf::from("out"),
            size: MapSize::default(),
            uv: UvSource::default(),
            max_distance: MaxDistance::default(),
            occluders: OccluderScope::default(),
            instances: InstanceMaps::default(),
            occlusion: Occlusion::default(),
            padding: Padding::default(),
            bent: None,
            high: None,
            write: WriteOptions::default(),
            memory: MemoryLimit::default(),
        }
    }
}
