//! [`BakeArgs::to_config`]: the raw `aobake bake` arguments resolved into the
//! library's [`BakeConfig`], one stage's options struct at a time.
//!
//! Why apart from [`super::args`]: that file declares the flags (clap), this
//! one says what each means to the library, so neither grows with the other.

use std::path::PathBuf;

use aobake::io::maps::PngDepth;
use aobake::stages::bent::{BentOptions, BentSpace};
use aobake::stages::transfer::model::HighMatch;
use aobake::stages::transfer::HighPoly;
use aobake::{
    AnalyticOptions, Backend, Backfaces, BakeConfig, CullMode, Falloff, GlbOptions, InstanceMaps,
    MapSize, OccluderScope, Occlusion, OcclusionStorage, OverlapMode, Padding, RayOptions,
    UnionRays, UnwrapOptions, UvSource, VertexAo, WriteOptions,
};

use super::args::*;

impl BakeArgs {
    /// `--backfaces` as given, else the method's default `default`.
    fn backfaces_or(&self, default: Backfaces) -> Backfaces {
        match self.backfaces {
            Some(BackfacesArg::Count) => Backfaces::Count,
            Some(BackfacesArg::Ignore) => Backfaces::Ignore,
            None => default,
        }
    }

    /// Resolves the arguments into the library's configuration (input and
    /// output folder are set per file by the batch).
    pub(crate) fn to_config(&self) -> BakeConfig {
        let occlusion = match self.method {
            MethodArg::Aov => Occlusion::Analytic(AnalyticOptions {
                falloff: match self.falloff {
                    FalloffArg::Linear => Falloff::Linear,
                    FalloffArg::Hard => Falloff::HardCut,
                },
                overlap: match self.overlap {
                    OverlapArg::Compensate => OverlapMode::compensate(),
                    OverlapArg::None => OverlapMode::None,
                    OverlapArg::Union => OverlapMode::Union(UnionRays {
                        exact: self.exact_regions,
                        exact_first: self.first_look == FirstLookArg::Exact,
                        rays: self.overlap_rays,
                        seed: self.seed,
                        dense: self.dense_rays,
                        planes: self.overlap_planes,
                    }),
                },
                backend: match self.backend {
                    BackendArg::Auto => Backend::Auto,
                    BackendArg::Gpu => Backend::Gpu,
                    BackendArg::Cpu => Backend::Cpu,
                },
                cull: match self.cull {
                    CullArg::Tiles => CullMode::Tiles,
                    CullArg::None => CullMode::None,
                },
                // McGuire's g_P is defined one-sided (the seed's method).
                backfaces: self.backfaces_or(match self.falloff {
                    FalloffArg::Linear => Backfaces::Ignore,
                    FalloffArg::Hard => Backfaces::Count,
                }),
            }),
            MethodArg::Raytrace => Occlusion::Raytrace(RayOptions {
                rays: self.rays,
                backfaces: self.backfaces_or(Backfaces::Count),
                seed: self.seed,
            }),
        };
        BakeConfig {
            input: PathBuf::new(),
            output_dir: self.output.clone(),
            // clap checked the range.
            size: MapSize::new(self.size).unwrap_or_default(),
            uv: match self.texcoord {
                Some(set) => UvSource::Existing(set),
                None => UvSource::Unwrap(UnwrapOptions {
                    padding_texels: self
                        .padding
                        .unwrap_or(UnwrapOptions::default().padding_texels),
                    adaptive_padding: self.padding.is_none(),
                    texels_per_unit: self.texels_per_unit,
                    fast_packing: self.fast_pack,
                }),
            },
            max_distance: self.max_distance,
            occluders: match self.occluders {
                OccludersArg::SelfOnly => OccluderScope::SelfOnly,
                OccludersArg::Scene => OccluderScope::Scene,
            },
            instances: match self.instances {
                None => InstanceMaps::Auto,
                Some(InstancesArg::Split) => InstanceMaps::Split,
                Some(InstancesArg::Shared) => InstanceMaps::Shared,
            },
            occlusion,
            high: self.high.as_ref().map(|path| HighPoly {
                path: path.clone(),
                cage: self.cage_distance.unwrap_or_default(),
                matching: match self.match_meshes {
                    MatchArg::Whole => HighMatch::Whole,
                    MatchArg::Names => HighMatch::Names,
                },
            }),
            bent: self.bent_normals.then_some(BentOptions {
                space: match self.bent_space {
                    BentSpaceArg::Tangent => BentSpace::Tangent,
                    BentSpaceArg::Object => BentSpace::Object,
                },
                rays: self.bent_rays,
                seed: self.seed,
            }),
            memory: self.max_memory,
            padding: if self.no_padding {
                Padding::Off
            } else {
                Padding::PushPull
            },
            write: WriteOptions {
                png_depth: if self.png_bits == 16 {
                    PngDepth::Sixteen
                } else {
                    PngDepth::Eight
                },
                glb: (!self.no_glb).then_some(GlbOptions {
                    storage: match self.pack {
                        PackArg::Separate => OcclusionStorage::Separate,
                        PackArg::Orm => OcclusionStorage::Orm,
                    },
                    vertex_ao: if self.vertex_ao {
                        VertexAo::Attribute
                    } else {
                        VertexAo::Off
                    },
                }),
            },
        }
    }
}
