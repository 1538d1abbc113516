//! The write stage: one object's padded map to `<name>.ao.exr`, `<name>.ao.png`
//! and `<name>.coverage.png`, and, once every object is done, the input glTF
//! with the bake UVs and maps as its `occlusionTexture`s.
//!
//! Why a stage of its own: what the outputs are (bit depth, whether a baked
//! glTF is written and what it carries) is decided here from [`WriteOptions`],
//! not by the pipeline, and the byte-level formats stay in [`crate::io`].

use std::path::{Path, PathBuf};

use crate::io::glb_out::{self, BakedBent, BakedMesh, BakedPrimitive, PrimitiveUv};
use crate::io::maps::{MapWriteError, PngDepth};
use crate::io::vector_maps;
use crate::map::AoMap;
use crate::scene::Object;
use crate::stages::bent::{BentMap, BentSpace};
use crate::stages::unwrap::ObjectUvs;

/// Options of the write stage. Default: 8-bit PNGs and a baked glTF with a
/// separate occlusion texture and no vertex AO.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WriteOptions {
    /// PNG bit depth. Default 8.
    pub png_depth: PngDepth,
    /// The baked glTF (`<stem>.baked.glb`, or `.gltf` + `.bin` for a `.gltf`
    /// input); `None` writes the maps only. Default: written.
    pub glb: Option<GlbOptions>,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            png_depth: PngDepth::default(),
            glb: Some(GlbOptions::default()),
        }
    }
}

/// What the baked glTF carries besides the bake UVs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GlbOptions {
    /// Where occlusion is stored. Default: its own image.
    pub storage: OcclusionStorage,
    /// Per-vertex accessibility too. Default: none.
    pub vertex_ao: VertexAo,
}

/// Where the baked glTF stores occlusion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OcclusionStorage {
    /// Its own image, referenced as `occlusionTexture` (the default).
    #[default]
    Separate,
    /// The R channel of each baked material's metallicRoughness texture (ORM),
    /// where its UVs allow; else a separate image, with a warning.
    Orm,
}

/// Whether the baked glTF stores per-vertex accessibility.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VertexAo {
    /// No (the default).
    #[default]
    Off,
    /// The map sampled bilinearly at each vertex's bake UV, as the FLOAT
    /// attribute `_AO`, for engines that want vertex AO.
    Attribute,
}

/// The files one object's maps were written to.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MapFiles {
    /// The float EXR.
    pub exr: PathBuf,
    /// The PNG.
    pub png: PathBuf,
    /// The coverage mask (which texels the bake computed).
    pub coverage: PathBuf,
}

impl MapFiles {
    /// The three files, in the order written.
    pub fn all(&self) -> [&Path; 3] {
        [&self.exr, &self.png, &self.coverage]
    }
}

/// Writes `map` as `<dir>/<name>.ao.exr`, `.ao.png` and `<name>.coverage.png`
/// (each atomically). `on_written` is called after each file, so that the
/// caller can remove them again if the bake fails later.
pub fn write_maps(
    dir: &Path,
    name: &str,
    map: &AoMap,
    options: &WriteOptions,
    on_written: &mut dyn FnMut(&Path),
) -> Result<MapFiles, MapWriteError> {
    let files = MapFiles {
        exr: dir.join(format!("{name}.ao.exr")),
        png: dir.join(format!("{name}.ao.png")),
        coverage: dir.join(format!("{name}.coverage.png")),
    };
    map.write_exr(&files.exr)?;
    on_written(&files.exr);
    map.write_png(&files.png, options.png_depth)?;
    on_written(&files.png);
    map.write_coverage_png(&files.coverage)?;
    on_written(&files.coverage);
    Ok(files)
}

/// The files of one object's bent normals.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BentFiles {
    /// The RGB float EXR (unit vectors as they are).
    pub exr: PathBuf,
    /// The RGB PNG (0.5 + 0.5·v, as normal maps are).
    pub png: PathBuf,
}

/// Writes `bent` as `<dir>/<name>.bent.exr` and `.bent.png` (each atomically).
pub fn write_bent(
    dir: &Path,
    name: &str,
    bent: &BentMap,
    on_written: &mut dyn FnMut(&Path),
) -> Result<BentFiles, MapWriteError> {
    let files = BentFiles {
        exr: dir.join(format!("{name}.bent.exr")),
        png: dir.join(format!("{name}.bent.png")),
    };
    let n = bent.size.edge();
    vector_maps::write_vector_exr(&files.exr, &bent.texels, n, n)?;
    on_written(&files.exr);
    vector_maps::write_vector_png(&files.png, &bent.texels, n, n)?;
    on_written(&files.png);
    Ok(files)
}

/// What the baked glTF needs of one object's bake, or `None` when no glTF is written.
pub fn baked_mesh(
    object: &Object,
    uvs: &ObjectUvs,
    map: &AoMap,
    bent: Option<(&BentMap, BentSpace)>,
    options: &WriteOptions,
) -> Result<Option<BakedMesh>, MapWriteError> {
    let Some(glb) = options.glb else {
        return Ok(None);
    };
    let orm = glb.storage == OcclusionStorage::Orm;
    let primitives = uvs
        .primitives
        .iter()
        .map(|p| {
            let uv = match (&p.xref, uvs.existing_set) {
                (None, Some(set)) => PrimitiveUv::Existing { set },
                _ => PrimitiveUv::Unwrapped {
                    xref: p.xref.clone().unwrap_or_default(),
                    uvs: p.uvs.clone(),
                    indices: p.triangles.iter().flatten().copied().collect(),
                },
            };
            let pack = orm.then(|| {
                let original = object.primitives.iter().find(|q| q.index == p.primitive);
                let sets = original.map_or(&[][..], |q| &q.texcoords[..]);
                glb_out::pack_data(&uv, &p.uvs, &p.triangles, sets)
            });
            BakedPrimitive {
                primitive: p.primitive,
                vertex_ao: (glb.vertex_ao == VertexAo::Attribute)
                    .then(|| p.uvs.iter().map(|&t| map.sample_bilinear(t)).collect()),
                uv,
                pack,
            }
        })
        .collect();
    Ok(Some(BakedMesh {
        mesh: object.mesh_index,
        map_png: map.encode_png(options.png_depth)?,
        map_name: format!("{}.ao", object.name),
        primitives,
        orm: orm.then(|| map.clone()),
        bent: match bent {
            Some((b, space)) => Some(BakedBent {
                png: vector_maps::encode_vector_png(&b.texels, b.size.edge(), b.size.edge())?,
                space: match space {
                    BentSpace::Tangent => "tangent",
                    BentSpace::Object => "object",
                },
            }),
            None => None,
        },
        instances: Vec::new(),
    }))
}

/// Where the baked glTF of `input` goes in `dir`: a `.gltf` gives a `.gltf`
/// (+ `.bin`), a `.glb` a `.glb`.
pub fn glb_path(input: &Path, dir: &Path) -> PathBuf {
    let stem = input
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scene");
    let gltf_in = input
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf"));
    dir.join(format!(
        "{stem}.baked.{}",
        if gltf_in { "gltf" } else { "glb" }
    ))
}
