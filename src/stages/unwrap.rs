//! Bake UVs: unwrap with `uvunwrap`, or check and use an existing TEXCOORD set.
//!
//! A texel can hold only one surface point's occlusion, so the bake needs UVs
//! inside \[0,1\] where no two triangles share a texel at bake resolution. An
//! existing set is accepted only after rasterising it at that resolution and
//! finding no overlap; otherwise the user is told to unwrap instead.

use glam::{Vec2, Vec3};

use crate::map::MapSize;
use crate::scene::Object;
use crate::stages::gbuffer::{coverage_stats, UvTriangle};

#[path = "unwrap_search.rs"]
mod search;
use search::{chain, first_unwrap, repack, repack_auto, shape_search};

/// Options of the unwrap stage.
#[derive(Clone, Debug, PartialEq)]
pub struct UnwrapOptions {
    /// Empty texels around each chart (charts are at least twice this apart),
    /// in texels at the bake size, up to [`UnwrapOptions::MAX_PADDING`]. Default 4.
    pub padding_texels: u32,
    /// Fixed texel density in texels per world unit; `None` (default) picks the
    /// highest density at which every chart fits one map.
    pub texels_per_unit: Option<f32>,
    /// Use uvunwrap's faster row packer instead of shape packing (less dense).
    /// Default false.
    pub fast_packing: bool,
    /// Lower the padding (halving it, down to 1 texel) while the charts cover
    /// less than [`UnwrapOptions::TARGET_COVERAGE`] of the map, by repacking
    /// the same charts (no new unwrap). The padding is chosen on row layouts
    /// (uvunwrap's fast packer), and the charts are then shape-packed once
    /// at that padding (up to [`UnwrapOptions::SHAPE_MAX_CHARTS`] charts).
    /// Default true; an explicit `--padding` turns it off.
    pub adaptive_padding: bool,
}

impl UnwrapOptions {
    /// The widest chart padding, texels.
    pub const MAX_PADDING: u32 = 64;
    /// The share of the map's texels the charts should cover, below which
    /// adaptive padding repacks them with less padding: a scene of many small
    /// parts (merged Sponza: 12,100 charts) spends almost the whole map on
    /// padding rings at 4 texels (0.6% covered at 1024²; 66.6% at 1).
    pub const TARGET_COVERAGE: f64 = 0.5;
    /// The most charts adaptive padding shape-packs; above this it keeps the
    /// row layout it chose the padding on. The shape packer's time grows
    /// faster than the chart count (merged Sponza, 12,100 charts at 1024²:
    /// 17 s for 66.9% coverage, where the rows take 2.2 s for 59.0%), and a
    /// map of that many charts is past the target already.
    pub const SHAPE_MAX_CHARTS: u32 = 4096;
    /// The most charts whose shape pack tries each chart's four rotations;
    /// above this the charts keep the row layout's orientation. Each rotation
    /// is another placement search: at 1024² the merged engine's 2,679 charts
    /// packed in 2.9 s for 61.7% coverage without them, 10.0 s for 62.5%
    /// with them; dragon-100k's 1,845 in 1.2 s for 60.6%, 4.8 s for 63.1%.
    pub const SHAPE_ROTATE_MAX_CHARTS: u32 = 1024;
    /// Above this many charts the shape pack's density, and the row pack's
    /// where adaptive padding packs small charts again
    /// ([`search::row_search`], at most 32 triangles a chart on average),
    /// is searched here ([`shape_search`]), two fixed densities at a time,
    /// rather than by uvunwrap's own search (one density at a time, to
    /// within 0.25%).
    pub const SHAPE_SEARCH_MIN_CHARTS: u32 = 1024;
}

impl Default for UnwrapOptions {
    fn default() -> Self {
        UnwrapOptions {
            padding_texels: 4,
            texels_per_unit: None,
            fast_packing: false,
            adaptive_padding: true,
        }
    }
}

/// The highest TEXCOORD_n set an existing-UV bake may name (glTF loaders read 0..=7).
pub const MAX_TEXCOORD_SET: u32 = 7;

/// Where the bake UVs come from.
#[derive(Clone, Debug, PartialEq)]
pub enum UvSource {
    /// Generate lightmap UVs (the default).
    Unwrap(UnwrapOptions),
    /// Use the existing TEXCOORD_n set.
    Existing(u32),
}

impl Default for UvSource {
    fn default() -> Self {
        UvSource::Unwrap(UnwrapOptions::default())
    }
}

/// Errors of the UV stage.
#[derive(Debug, thiserror::Error)]
pub enum UvError {
    /// A primitive lacks the requested set.
    #[error("mesh {mesh:?} has no TEXCOORD_{set}")]
    MissingSet {
        /// Object name.
        mesh: String,
        /// The requested set.
        set: u32,
    },
    /// The set leaves \[0,1\].
    #[error("TEXCOORD_{set} of mesh {mesh:?} leaves [0,1] (found ({u}, {v}))")]
    OutOfRange {
        /// Object name.
        mesh: String,
        /// The set.
        set: u32,
        /// Offending u.
        u: f32,
        /// Offending v.
        v: f32,
    },
    /// Two triangles share texels.
    #[error("TEXCOORD_{set} of mesh {mesh:?} overlaps: {overlapping} of {covered} texels at {size}x{size} are claimed by more than one triangle")]
    Overlap {
        /// Object name.
        mesh: String,
        /// The set.
        set: u32,
        /// Texels claimed twice or more.
        overlapping: usize,
        /// Texels covered.
        covered: usize,
        /// Map size.
        size: u32,
    },
    /// At a fixed texel density the charts do not fit one map.
    #[error("the charts of mesh {mesh:?} need {pages} maps of {size}x{size}; use a lower texel density or a larger map")]
    TooManyPages {
        /// Object name.
        mesh: String,
        /// Maps the charts need.
        pages: u32,
        /// Map edge, texels.
        size: u32,
    },
    /// uvunwrap failed.
    #[error("cannot unwrap mesh {mesh:?}: {reason}")]
    Unwrap {
        /// Object name.
        mesh: String,
        /// uvunwrap's message.
        reason: String,
    },
}

/// Bake UVs of one primitive: the vertices the bake (and the baked GLB) uses.
#[derive(Clone, Debug, PartialEq)]
pub struct PrimitiveUvs {
    /// Index of the primitive within its glTF mesh.
    pub primitive: usize,
    /// For unwrapped primitives, the original vertex each bake vertex copies;
    /// `None` when an existing set is used (bake vertices = original vertices).
    pub xref: Option<Vec<u32>>,
    /// Bake UV per bake vertex (glTF convention, v = 0 top).
    pub uvs: Vec<[f32; 2]>,
    /// World position per bake vertex.
    pub positions: Vec<Vec3>,
    /// Triangles over bake vertices.
    pub triangles: Vec<[u32; 3]>,
}

/// The bake UV layout of one object.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectUvs {
    /// `Some(n)` when TEXCOORD_n was used as is.
    pub existing_set: Option<u32>,
    /// Per triangle primitive.
    pub primitives: Vec<PrimitiveUvs>,
    /// Number of charts (unwrap only; 0 for existing sets).
    pub charts: u32,
}

impl ObjectUvs {
    /// The same layout with every position moved by `transform` (another
    /// instance of the mesh: one unwrap serves all of them, and the baked
    /// glTF's instances share its vertex arrays).
    pub fn placed(&self, transform: glam::Mat4) -> ObjectUvs {
        ObjectUvs {
            primitives: self
                .primitives
                .iter()
                .map(|p| PrimitiveUvs {
                    positions: p
                        .positions
                        .iter()
                        .map(|&q| transform.transform_point3(q))
                        .collect(),
                    ..p.clone()
                })
                .collect(),
            ..self.clone()
        }
    }

    /// Every bake triangle with its UVs and world positions.
    pub fn uv_triangles(&self) -> impl Iterator<Item = UvTriangle> + '_ {
        self.primitives.iter().flat_map(|p| {
            p.triangles.iter().map(move |t| UvTriangle {
                uv: t.map(|i| Vec2::from(p.uvs[i as usize])),
                world: t.map(|i| p.positions[i as usize]),
            })
        })
    }
}

/// Computes the bake UVs of `object` for a `size × size` map.
pub fn bake_uvs(object: &Object, source: &UvSource, size: MapSize) -> Result<ObjectUvs, UvError> {
    let size = size.get();
    match source {
        UvSource::Existing(set) => existing(object, *set, size),
        UvSource::Unwrap(opts) => unwrap(object, opts, size),
    }
}

fn existing(object: &Object, set: u32, size: u32) -> Result<ObjectUvs, UvError> {
    let mut prims = Vec::new();
    for p in &object.primitives {
        let uvs = p
            .texcoords
            .get(set as usize)
            .and_then(|s| s.clone())
            .ok_or_else(|| UvError::MissingSet {
                mesh: object.name.clone(),
                set,
            })?;
        for t in &p.triangles {
            for &i in t {
                let [u, v] = uvs[i as usize];
                if !((0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v)) {
                    return Err(UvError::OutOfRange {
                        mesh: object.name.clone(),
                        set,
                        u,
                        v,
                    });
                }
            }
        }
        prims.push(PrimitiveUvs {
            primitive: p.index,
            xref: None,
            uvs,
            positions: p.positions.clone(),
            triangles: p.triangles.clone(),
        });
    }
    let layout = ObjectUvs {
        existing_set: Some(set),
        primitives: prims,
        charts: 0,
    };
    let stats = coverage_stats(
        size as usize,
        size as usize,
        layout.uv_triangles().map(|t| t.uv),
    );
    if stats.overlapping > 0 {
        return Err(UvError::Overlap {
            mesh: object.name.clone(),
            set,
            overlapping: stats.overlapping,
            covered: stats.covered,
            size,
        });
    }
    Ok(layout)
}

fn unwrap(object: &Object, opts: &UnwrapOptions, size: u32) -> Result<ObjectUvs, UvError> {
    // Only vertices that valid triangles use go to uvunwrap (dropped NaN/Inf or
    // degenerate triangles may leave unusable vertices behind); `used[k]` maps a
    // compact vertex back to the primitive's own vertex index.
    let compact: Vec<(Vec<u32>, Vec<[f32; 3]>, Vec<u32>)> = object
        .primitives
        .iter()
        .map(|p| {
            let mut remap = vec![u32::MAX; p.positions.len()];
            let mut used = Vec::new();
            let mut indices = Vec::with_capacity(p.triangles.len() * 3);
            for &v in p.triangles.iter().flatten() {
                if remap[v as usize] == u32::MAX {
                    remap[v as usize] = used.len() as u32;
                    used.push(v);
                }
                indices.push(remap[v as usize]);
            }
            let positions = used
                .iter()
                .map(|&v| p.positions[v as usize].to_array())
                .collect();
            (used, positions, indices)
        })
        .collect();
    let inputs: Vec<uvunwrap::MeshInput> = compact
        .iter()
        .filter(|(_, _, i)| !i.is_empty())
        .map(|(_, p, i)| uvunwrap::MeshInput::new(p, i))
        .collect();
    let mut options = uvunwrap::Options {
        padding: opts.padding_texels,
        ..Default::default()
    };
    options.density = match opts.texels_per_unit {
        None => uvunwrap::Density::Auto { page_size: size },
        Some(t) => uvunwrap::Density::Fixed {
            texels_per_unit: t,
            page_size: Some(size),
        },
    };
    // Adaptive padding chooses its padding on row layouts, which cost a
    // fraction of a shape pack (merged Sponza at 1024²: 2.2 s against 17 s),
    // and shape-packs the charts once, at the padding it chose.
    let adaptive = opts.adaptive_padding && opts.texels_per_unit.is_none();
    let shape_last = adaptive && !opts.fast_packing;
    if opts.fast_packing || adaptive {
        options.packing = uvunwrap::Packing::Fast;
    }
    let fail = |reason: String| UvError::Unwrap {
        mesh: object.name.clone(),
        reason,
    };
    // Per output mesh, the compact vertex each vertex of the current layout
    // copies; and the padding the layout has.
    let (mut atlas, mut to_compact, padding) =
        first_unwrap(&inputs, &options, size, adaptive).map_err(|e| fail(e.to_string()))?;
    options.padding = padding;
    // Auto density spills onto several pages only when the padding alone does not
    // fit (many charts on a small map): lower the padding until one page holds
    // all, repacking the same charts (no new segmentation or parameterization:
    // on dragon-100k at 256² a new unwrap cost 2.3 s, a repack 0.7 s). Halved
    // at a fixed padding; adaptive padding, which would halve on to 1 texel
    // anyway (a map the padding overflows is far below its target), goes
    // straight there.
    while atlas.page_count > 1 && opts.texels_per_unit.is_none() && options.padding > 0 {
        options.padding = match adaptive && options.padding > 2 {
            true => 1,
            false => options.padding / 2,
        };
        log::warn!(
            "mesh {:?}: charts do not fit one {size}x{size} map, padding lowered to {} texels",
            object.name,
            options.padding
        );
        atlas = repack_auto(&atlas, &to_compact, &inputs, &options, size)
            .map_err(|e| fail(e.to_string()))?;
        to_compact = chain(&atlas, &to_compact);
    }
    // Too much of the map in padding rings: repack the same charts tighter.
    let coverage = |a: &uvunwrap::Atlas| {
        a.utilization as f64 * a.width as f64 * a.height as f64 / (size as f64 * size as f64)
    };
    // Whether the charts are shape-packed already (by the search, straight
    // at the tighter padding).
    let mut shaped = false;
    let searched = |a: &uvunwrap::Atlas| {
        shape_last
            && a.chart_count > UnwrapOptions::SHAPE_SEARCH_MIN_CHARTS
            && a.chart_count <= UnwrapOptions::SHAPE_MAX_CHARTS
    };
    if adaptive {
        while atlas.page_count == 1
            && coverage(&atlas) < UnwrapOptions::TARGET_COVERAGE
            && options.padding > 1
        {
            let before = coverage(&atlas);
            // Far below the target (many small charts), straight to 1 texel:
            // each pack of the same charts costs about as much as the first.
            let padding = if before < UnwrapOptions::TARGET_COVERAGE / 2.0 {
                1
            } else {
                options.padding / 2
            };
            let tighter = uvunwrap::Options { padding, ..options };
            // Where the shape search comes last, search straight at the
            // tighter padding from this layout (its bracket holds the
            // tighter one's too): kept where it reaches the target, or
            // where the loop would stop there anyway (1 texel), without the
            // row pack in between (dragon-100k at 1024²: 0.95 s).
            if searched(&atlas) {
                let shape = uvunwrap::Options {
                    packing: uvunwrap::Packing::Shape,
                    allow_rotation: atlas.chart_count <= UnwrapOptions::SHAPE_ROTATE_MAX_CHARTS,
                    ..tighter
                };
                let next = shape_search(&atlas, &to_compact, &inputs, &shape, size, before)
                    .map_err(|e| fail(e.to_string()))?;
                if let Some(next) = next.filter(|n| {
                    coverage(n) > before
                        && (padding == 1 || coverage(n) >= UnwrapOptions::TARGET_COVERAGE)
                }) {
                    to_compact = chain(&next, &to_compact);
                    (options, atlas, shaped) = (tighter, next, true);
                    break;
                }
            }
            let next = repack_auto(&atlas, &to_compact, &inputs, &tighter, size)
                .map_err(|e| fail(e.to_string()))?;
            log::info!(
                "mesh {:?}: charts cover {:.1}% of the map with {}-texel padding, {:.1}% repacked with {}",
                object.name,
                100.0 * before,
                options.padding,
                100.0 * coverage(&next),
                tighter.padding
            );
            if next.page_count > 1 || coverage(&next) <= before {
                break;
            }
            to_compact = chain(&next, &to_compact);
            options = tighter;
            atlas = next;
        }
    }
    if shape_last
        && !shaped
        && atlas.page_count == 1
        && atlas.chart_count <= UnwrapOptions::SHAPE_MAX_CHARTS
    {
        let shape = uvunwrap::Options {
            packing: uvunwrap::Packing::Shape,
            allow_rotation: atlas.chart_count <= UnwrapOptions::SHAPE_ROTATE_MAX_CHARTS,
            ..options
        };
        let next = match searched(&atlas) {
            true => shape_search(&atlas, &to_compact, &inputs, &shape, size, coverage(&atlas))
                .map_err(|e| fail(e.to_string()))?,
            false => Some(
                repack(&atlas, &to_compact, &inputs, &shape).map_err(|e| fail(e.to_string()))?,
            ),
        };
        // Kept only when it is at least as dense and on one page (it starts
        // its density search from a row layout's, so it nearly always is).
        if let Some(next) = next.filter(|n| n.page_count == 1 && coverage(n) >= coverage(&atlas)) {
            to_compact = chain(&next, &to_compact);
            atlas = next;
        }
    }
    if atlas.page_count > 1 {
        return Err(UvError::TooManyPages {
            mesh: object.name.clone(),
            pages: atlas.page_count,
            size,
        });
    }
    // A single auto page is cropped to the rows it uses; its uvs are normalised
    // to (width, height). Rescale v so the layout sits, with square texels, in
    // the top rows of the size × size map.
    let v_scale = atlas.height as f32 / size as f32;
    let u_scale = atlas.width as f32 / size as f32;
    let mut out_meshes = atlas.meshes.into_iter().zip(to_compact);
    let mut prims = Vec::new();
    for (p, (used, _, _)) in object.primitives.iter().zip(&compact) {
        if p.triangles.is_empty() {
            continue;
        }
        let (m, compact_of) = out_meshes.next().expect("one output mesh per input mesh");
        let xref: Vec<u32> = compact_of.iter().map(|&v| used[v as usize]).collect();
        prims.push(PrimitiveUvs {
            primitive: p.index,
            uvs: m
                .vertices
                .iter()
                .map(|v| [v.uv[0] * u_scale, v.uv[1] * v_scale])
                .collect(),
            positions: xref.iter().map(|&x| p.positions[x as usize]).collect(),
            xref: Some(xref),
            triangles: m
                .indices
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect(),
        });
    }
    Ok(ObjectUvs {
        existing_set: None,
        primitives: prims,
        charts: atlas.chart_count,
    })
}

#[cfg(test)]
#[path = "unwrap_tests.rs"]
mod tests;
