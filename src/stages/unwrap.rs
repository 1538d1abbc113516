//! Bake UVs: unwrap with `uvunwrap`, or check and use an existing TEXCOORD set.
//!
//! A texel can hold only one surface point's occlusion, so the bake needs UVs
//! inside [0,1] where no two triangles share a texel at bake resolution. An
//! existing set is accepted only after rasterising it at that resolution and
//! finding no overlap; otherwise the user is told to unwrap instead.

use glam::{Vec2, Vec3};

use crate::map::MapSize;
use crate::scene::Object;
use crate::stages::gbuffer::{coverage_stats, UvTriangle};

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
    /// The set leaves [0,1].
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

/// Packs `atlas`'s charts again with `options` (its islands kept as they
/// are, through uvunwrap's `existing_uvs`): `to_compact[m][v]` is the input
/// vertex of `inputs[m]` that vertex `v` of the atlas's mesh `m` copies.
fn repack(
    atlas: &uvunwrap::Atlas,
    to_compact: &[Vec<u32>],
    inputs: &[uvunwrap::MeshInput<'_>],
    options: &uvunwrap::Options,
) -> Result<uvunwrap::Atlas, uvunwrap::Error> {
    let data: Vec<(Vec<[f32; 3]>, Vec<[f32; 2]>)> = atlas
        .meshes
        .iter()
        .zip(to_compact)
        .zip(inputs)
        .map(|((m, map), input)| {
            (
                map.iter().map(|&v| input.positions[v as usize]).collect(),
                m.vertices.iter().map(|v| v.uv).collect(),
            )
        })
        .collect();
    let meshes: Vec<uvunwrap::MeshInput<'_>> = data
        .iter()
        .zip(&atlas.meshes)
        .map(|((positions, uvs), m)| uvunwrap::MeshInput {
            existing_uvs: Some(uvs),
            ..uvunwrap::MeshInput::new(positions, &m.indices)
        })
        .collect();
    uvunwrap::generate(&meshes, options)
}

/// Per output mesh of `next` (a repack of a layout whose vertices copy
/// `prev`'s compact vertices), the compact vertex each of its vertices copies.
fn chain(next: &uvunwrap::Atlas, prev: &[Vec<u32>]) -> Vec<Vec<u32>> {
    next.meshes
        .iter()
        .zip(prev)
        .map(|(m, prev)| m.vertices.iter().map(|v| prev[v.xref as usize]).collect())
        .collect()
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
    let mut atlas = uvunwrap::generate(&inputs, &options).map_err(|e| fail(e.to_string()))?;
    // Auto density spills onto several pages only when the padding alone does not
    // fit (many charts on a small map): halve the padding until one page holds all.
    while atlas.page_count > 1 && opts.texels_per_unit.is_none() && options.padding > 0 {
        options.padding /= 2;
        log::warn!(
            "mesh {:?}: charts do not fit one {size}x{size} map, padding lowered to {} texels",
            object.name,
            options.padding
        );
        atlas = uvunwrap::generate(&inputs, &options).map_err(|e| fail(e.to_string()))?;
    }
    // Too much of the map in padding rings: repack the same charts tighter.
    let coverage = |a: &uvunwrap::Atlas| {
        a.utilization as f64 * a.width as f64 * a.height as f64 / (size as f64 * size as f64)
    };
    // Per output mesh, the compact vertex each vertex of the current layout copies.
    let mut to_compact: Vec<Vec<u32>> = atlas
        .meshes
        .iter()
        .map(|m| m.vertices.iter().map(|v| v.xref).collect())
        .collect();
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
            let next =
                repack(&atlas, &to_compact, &inputs, &tighter).map_err(|e| fail(e.to_string()))?;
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
    if shape_last && atlas.page_count == 1 && atlas.chart_count <= UnwrapOptions::SHAPE_MAX_CHARTS {
        let shape = uvunwrap::Options {
            packing: uvunwrap::Packing::Shape,
            ..options
        };
        let next = repack(&atlas, &to_compact, &inputs, &shape).map_err(|e| fail(e.to_string()))?;
        // Kept only when it is at least as dense and on one page (it starts
        // its density search from a row layout's, so it nearly always is).
        if next.page_count == 1 && coverage(&next) >= coverage(&atlas) {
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
mod tests {
    use super::*;
    use crate::scene::Primitive;

    /// `n × n` separate unit quads (every one its own chart), a gap apart.
    fn scattered_quads(n: u32) -> Object {
        let (mut positions, mut triangles) = (Vec::new(), Vec::new());
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (2.0 * i as f32, 2.0 * j as f32);
                let base = positions.len() as u32;
                positions.extend([
                    Vec3::new(x, y, 0.0),
                    Vec3::new(x + 1.0, y, 0.0),
                    Vec3::new(x + 1.0, y + 1.0, 0.0),
                    Vec3::new(x, y + 1.0, 0.0),
                ]);
                triangles.extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
            }
        }
        Object {
            name: "quads".into(),
            mesh_index: 0,
            instances: vec![glam::Mat4::IDENTITY],
            nodes: vec![0],
            primitives: vec![Primitive {
                index: 0,
                positions,
                normals: None,
                tangents: None,
                texcoords: Vec::new(),
                triangles,
            }],
        }
    }

    fn coverage(object: &Object, opts: UnwrapOptions, size: u32) -> (f64, ObjectUvs) {
        let size = MapSize::new(size).unwrap();
        let uvs = bake_uvs(object, &UvSource::Unwrap(opts), size).unwrap();
        let n = size.edge();
        let stats = coverage_stats(n, n, uvs.uv_triangles().map(|t| t.uv));
        assert_eq!(stats.overlapping, 0, "charts overlap");
        (stats.covered as f64 / (n * n) as f64, uvs)
    }

    /// Many small charts on a small map: 4-texel rings leave little room, so
    /// adaptive padding repacks the same charts tighter and covers far more
    /// of the map; an explicit padding is kept as given.
    #[test]
    fn adaptive_padding_repacks_many_small_charts() {
        let object = scattered_quads(16);
        let fixed = UnwrapOptions {
            adaptive_padding: false,
            ..Default::default()
        };
        let (at_4, _) = coverage(&object, fixed.clone(), 256);
        let (adaptive, uvs) = coverage(&object, UnwrapOptions::default(), 256);
        assert!(at_4 < UnwrapOptions::TARGET_COVERAGE, "{at_4}");
        eprintln!("16² quads at 256²: 4 texels {at_4:.3}, adaptive {adaptive:.3}");
        assert!(
            adaptive >= UnwrapOptions::TARGET_COVERAGE && adaptive > 1.5 * at_4,
            "4 texels: {at_4:.3}, adaptive: {adaptive:.3}"
        );
        // The same charts, and every bake vertex still copies a vertex of its quad.
        assert_eq!(uvs.charts, 16 * 16);
        let p = &uvs.primitives[0];
        let xref = p.xref.as_ref().unwrap();
        for t in &p.triangles {
            let quads: Vec<u32> = t.iter().map(|&v| xref[v as usize] / 4).collect();
            assert!(quads.iter().all(|&q| q == quads[0]), "{quads:?}");
            for &v in t {
                assert_eq!(
                    p.positions[v as usize],
                    object.primitives[0].positions[xref[v as usize] as usize]
                );
            }
        }
        // A map the charts cover well is left at 4 texels.
        let (big_fixed, _) = coverage(&scattered_quads(3), fixed, 256);
        let (big_adaptive, _) = coverage(&scattered_quads(3), UnwrapOptions::default(), 256);
        assert!(big_fixed >= UnwrapOptions::TARGET_COVERAGE, "{big_fixed}");
        assert_eq!(big_fixed, big_adaptive);
    }

    /// Adaptive padding picks its padding on row layouts, then shape-packs
    /// the charts once at that padding: never sparser than the rows alone;
    /// above SHAPE_MAX_CHARTS charts the row layout itself is kept.
    #[test]
    fn adaptive_padding_shape_packs_once_up_to_its_chart_limit() {
        let rows = UnwrapOptions {
            fast_packing: true,
            ..Default::default()
        };
        let object = scattered_quads(16);
        let (rows_cov, _) = coverage(&object, rows.clone(), 256);
        let (shape_cov, _) = coverage(&object, UnwrapOptions::default(), 256);
        assert!(
            shape_cov >= rows_cov,
            "rows {rows_cov:.3}, shape {shape_cov:.3}"
        );
        let many = scattered_quads(65);
        let (_, rows_uvs) = coverage(&many, rows, 512);
        let (_, default_uvs) = coverage(&many, UnwrapOptions::default(), 512);
        assert!(default_uvs.charts > UnwrapOptions::SHAPE_MAX_CHARTS);
        assert_eq!(rows_uvs, default_uvs);
    }
}
