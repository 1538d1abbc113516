//! Writes the baked result: the input glTF/GLB as one GLB, with the bake UVs
//! added to each baked mesh and every material of that mesh given an
//! `occlusionTexture` that points at the mesh's embedded accessibility map.
//!
//! The document is edited as raw JSON (`serde_json::Value`, insertion order
//! kept) rather than through a typed model such as `gltf-json`: a typed model
//! only knows the fields and extensions it was compiled with, and writing it
//! back silently drops the rest (vendor extensions, `extras` it does not keep,
//! fields of newer spec revisions). A baker must hand the user's asset back
//! with nothing lost, so this module follows indices by hand (each one
//! bounds-checked, errors name the file), appends new objects and edits only
//! what the bake changes: `bufferView.buffer`/`byteOffset` (all buffers are
//! merged into the BIN chunk), external image `uri`s (embedded), the baked
//! primitives' `attributes`/`targets`/`indices`/`mode`/`material`, the
//! materials' `occlusionTexture`, and `buffers`; with one map per instance,
//! it appends a mesh entry per extra instance and sets that node's `mesh`
//! ([`instances`]).

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

mod access;
mod bent;
pub use bent::{bent_texture, BakedBent};
mod container;
mod error;
use access::*;
pub use error::GlbError;
mod instances;
pub use instances::BakedInstance;
mod orm;
mod vertices;
use orm::Packing;
pub use orm::{pack_data, PackData, PackRefusal};
use serde_json::{json, Map, Value};

/// Where a baked primitive's bake UVs come from.
#[derive(Debug, Clone, PartialEq)]
pub enum PrimitiveUv {
    /// The primitive keeps its geometry; its existing `TEXCOORD_<set>` is the bake UV set.
    Existing {
        /// The texture coordinate set the map was baked in.
        set: u32,
    },
    /// The primitive was unwrapped: seams split vertices, so its vertex arrays
    /// are rebuilt and it is rewritten as mode 4 (TRIANGLES).
    Unwrapped {
        /// `xref[v]`: the index, in the primitive's original vertex arrays, that new vertex `v` copies.
        xref: Vec<u32>,
        /// `uvs[v]`: the bake UV of new vertex `v` (glTF convention, v = 0 is the top row).
        uvs: Vec<[f32; 2]>,
        /// The new triangle list (3 per triangle) over the new vertices.
        indices: Vec<u32>,
    },
}

/// One baked primitive of a [`BakedMesh`].
#[derive(Debug, Clone, PartialEq)]
pub struct BakedPrimitive {
    /// Index into the mesh's `primitives` array.
    pub primitive: usize,
    /// Where its bake UVs come from.
    pub uv: PrimitiveUv,
    /// Per-vertex accessibility (one per vertex of the written primitive), stored as
    /// the custom attribute `_AO` (FLOAT SCALAR) when present.
    pub vertex_ao: Option<Vec<f32>>,
    /// The UV data `--pack orm` transfers through (None unless packing).
    pub pack: Option<PackData>,
}

/// The bake result of one glTF mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct BakedMesh {
    /// Index into the glTF `meshes` array.
    pub mesh: usize,
    /// Encoded PNG of the mesh's accessibility map (linear, R channel = occlusion).
    pub map_png: Vec<u8>,
    /// Name given to the embedded image (e.g. `"Duck.ao"`).
    pub map_name: String,
    /// The baked primitives only; other primitives (lines, points) are left as they are.
    pub primitives: Vec<BakedPrimitive>,
    /// `--pack orm`: the float map to transfer into each material's
    /// metallicRoughness texture (None: a separate occlusion texture).
    pub orm: Option<crate::map::AoMap>,
    /// `--bent-normals`: the map each baked material links from its extras.
    pub bent: Option<BakedBent>,
    /// The mesh's other instances that have maps of their own (`--instances
    /// split`); empty when its instances share this map.
    pub instances: Vec<BakedInstance>,
}

/// What [`write_baked_glb`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GlbSummary {
    /// Size of the written GLB.
    pub bytes: u64,
    /// `(mesh, texcoord set)` pairs the occlusion textures use, one per distinct pair.
    pub texcoord_sets: Vec<(usize, u32)>,
    /// Materials cloned because they were also used outside the baked primitives.
    pub split_materials: usize,
    /// The files written: the GLB, or the `.gltf` and its `.bin`.
    pub files: Vec<PathBuf>,
    /// Materials whose occlusion went into their metallicRoughness texture (`--pack orm`).
    pub packed_materials: usize,
    /// Why some materials could not be packed, one line each.
    pub warnings: Vec<String>,
}

type Obj = Map<String, Value>;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const MAX_GLB: usize = u32::MAX as usize;
const B64: base64::engine::GeneralPurpose = base64::engine::GeneralPurpose::new(
    &base64::alphabet::STANDARD,
    base64::engine::GeneralPurposeConfig::new()
        .with_decode_padding_mode(base64::engine::DecodePaddingMode::Indifferent),
);

/// Reads `input` (.gltf with external or data-URI buffers/images, or .glb), applies the bake and
/// writes one GLB atomically to `output` (a temporary file in its directory, then renamed: a
/// failure leaves no partial file).
pub fn write_baked_glb(
    input: &Path,
    meshes: &[BakedMesh],
    output: &Path,
) -> Result<GlbSummary, GlbError> {
    let mut doc = Doc::read(input)?;
    doc.embed_images()?;
    let summary = doc.apply_bake(meshes)?;
    let is_gltf = output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf"));
    let (bytes, files) = if is_gltf {
        doc.write_gltf(output)?
    } else {
        (doc.write(output)?, vec![output.to_path_buf()])
    };
    Ok(GlbSummary {
        bytes,
        files,
        ..summary
    })
}

/// The document being edited: its JSON root and all its buffers merged into one BIN.
struct Doc<'a> {
    root: Obj,
    bin: Vec<u8>,
    path: &'a Path,
    dir: PathBuf,
}

/// Who uses a material: a primitive `(mesh, primitive)`, or `None` for a variant mapping.
type Users = HashMap<usize, Vec<Option<(usize, usize)>>>;

impl<'a> Doc<'a> {
    fn invalid(&self, detail: impl Into<String>) -> GlbError {
        GlbError::Invalid {
            detail: detail.into(),
            path: self.path.to_path_buf(),
        }
    }
    fn bake(&self, detail: impl Into<String>) -> GlbError {
        GlbError::Bake {
            detail: detail.into(),
            path: self.path.to_path_buf(),
        }
    }

    fn read(path: &'a Path) -> Result<Self, GlbError> {
        let bytes = std::fs::read(path).map_err(|error| GlbError::Read {
            what: "input".into(),
            path: path.to_path_buf(),
            error,
        })?;
        let dir = path.parent().map_or_else(PathBuf::new, Path::to_path_buf);
        let mut doc = Doc {
            root: Obj::new(),
            bin: Vec::new(),
            path,
            dir,
        };
        let (json, mut glb_bin) = if bytes.starts_with(b"glTF") {
            parse_glb(&bytes).map_err(|d| doc.invalid(d))?
        } else if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("glb"))
        {
            return Err(doc.invalid("not a GLB file: no glTF magic"));
        } else {
            (bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&bytes), None)
        };
        doc.root = match serde_json::from_slice(json) {
            Ok(Value::Object(o)) => o,
            Ok(_) => return Err(doc.invalid("the JSON is not an object")),
            Err(e) => return Err(doc.invalid(format!("malformed JSON: {e}"))),
        };
        for key in [
            "buffers",
            "bufferViews",
            "accessors",
            "images",
            "samplers",
            "textures",
            "materials",
            "meshes",
        ] {
            doc.count(key)?; // every array this module reads or appends to must be an array
        }
        // Merge every buffer into the one BIN, each start 8-byte aligned.
        let mut bases = Vec::new();
        for i in 0..doc.count("buffers")? {
            let b = doc.obj("buffers", i)?;
            let len = doc.req(b, "byteLength", &format!("buffers[{i}]"))?;
            let data = match (b.get("uri"), glb_bin.take()) {
                (Some(Value::String(uri)), _) => doc.load_uri(uri, &format!("buffer {i}"))?,
                (None, Some(bin)) if i == 0 => bin,
                (Some(_), _) => {
                    return Err(doc.invalid(format!("buffers[{i}].uri is not a string")))
                }
                (None, _) => {
                    return Err(doc.invalid(format!(
                        "buffers[{i}] has no uri and is not the GLB BIN chunk"
                    )))
                }
            };
            if data.len() < len {
                return Err(doc.invalid(format!(
                    "buffer {i} holds {} bytes but its byteLength is {len}",
                    data.len()
                )));
            }
            align(&mut doc.bin, 8);
            bases.push((doc.bin.len(), len));
            doc.bin.extend_from_slice(&data[..len]);
        }
        for i in 0..doc.count("bufferViews")? {
            let (at, v) = (format!("bufferViews[{i}]"), doc.obj("bufferViews", i)?);
            let b = doc.req(v, "buffer", &at)?;
            let off = doc.uint(v, "byteOffset", &at)?.unwrap_or(0);
            let len = doc.req(v, "byteLength", &at)?;
            let &(base, blen) = bases
                .get(b)
                .ok_or_else(|| doc.invalid(format!("{at}: buffers[{b}] does not exist")))?;
            if off.checked_add(len).is_none_or(|end| end > blen) {
                return Err(doc.invalid(format!("{at} runs past the end of buffer {b}")));
            }
            let v = doc.obj_mut("bufferViews", i)?;
            v.insert("buffer".into(), json!(0));
            v.insert("byteOffset".into(), json!(base + off));
        }
        Ok(doc)
    }

    /// Reads a buffer or image `uri`: a data URI, or a path relative to the input's directory.
    fn load_uri(&self, uri: &str, what: &str) -> Result<Vec<u8>, GlbError> {
        if is_data_uri(uri) {
            return decode_data_uri(uri)
                .ok_or_else(|| self.invalid(format!("{what}: malformed data URI")));
        }
        let path = self.uri_path(uri, what)?;
        std::fs::read(&path).map_err(|error| GlbError::Read {
            what: what.into(),
            path,
            error,
        })
    }

    fn uri_path(&self, uri: &str, what: &str) -> Result<PathBuf, GlbError> {
        let scheme = uri.find(':').filter(|&i| i > 1).map(|i| &uri[..i]);
        if scheme.is_some_and(|s| {
            s.bytes()
                .all(|c| c.is_ascii_alphanumeric() || b"+-.".contains(&c))
        }) {
            return Err(self.invalid(format!(
                "{what}: unsupported URI {uri:?} (only relative paths and data URIs)"
            )));
        }
        let rel = percent_decode(uri.as_bytes()).and_then(|b| String::from_utf8(b).ok());
        Ok(self
            .dir
            .join(rel.ok_or_else(|| self.invalid(format!("{what}: malformed URI {uri:?}")))?))
    }

    /// Embeds images given by `uri` (files and data URIs: a GLB should hold no URI) as bufferViews.
    fn embed_images(&mut self) -> Result<(), GlbError> {
        for i in 0..self.count("images")? {
            let (img, what) = (self.obj("images", i)?, format!("image {i}"));
            let Some(uri) = img.get("uri") else { continue };
            let uri = uri
                .as_str()
                .ok_or_else(|| self.invalid(format!("images[{i}].uri is not a string")))?;
            let data = self.load_uri(uri, &what)?;
            let ext = if is_data_uri(uri) {
                uri[5..]
                    .split([';', ','])
                    .next()
                    .and_then(|m| m.strip_prefix("image/"))
                    .map(str::to_string)
            } else {
                self.uri_path(uri, &what)?
                    .extension()
                    .and_then(|e| e.to_str())
                    .map(str::to_string)
            };
            let mime = match ext.map(|e| e.to_ascii_lowercase()).as_deref() {
                Some("png") => "image/png",
                Some("jpg" | "jpeg") => "image/jpeg",
                Some("webp") => "image/webp",
                Some("ktx2") => "image/ktx2",
                _ => img
                    .get("mimeType")
                    .and_then(Value::as_str)
                    .or_else(|| sniff_mime(&data))
                    .unwrap_or_default(),
            }
            .to_string();
            if mime.is_empty() {
                return Err(self.invalid(format!("{what}: unknown image type")));
            }
            let view = self.add_view(&data, None, None)?;
            let img = self.obj_mut("images", i)?;
            img.shift_remove("uri");
            img.insert("bufferView".into(), json!(view));
            img.insert("mimeType".into(), json!(mime));
        }
        Ok(())
    }

    /// Who uses each material, before any change.
    fn material_users(&self) -> Result<Users, GlbError> {
        let mut users = Users::new();
        for m in 0..self.count("meshes")? {
            for p in 0..self.primitives(m)?.len() {
                let (at, prim) = (format!("meshes[{m}].primitives[{p}]"), self.prim(m, p)?);
                let mut refs = vec![(Some((m, p)), self.uint(prim, "material", &at)?)];
                let variants = prim
                    .get("extensions")
                    .and_then(|e| e.get("KHR_materials_variants"));
                let mappings = variants
                    .and_then(|e| e.get("mappings"))
                    .and_then(Value::as_array);
                for mapping in mappings.into_iter().flatten() {
                    refs.push((
                        None,
                        mapping
                            .get("material")
                            .and_then(Value::as_u64)
                            .map(|x| x as usize),
                    ));
                }
                for (user, mat) in refs.into_iter().filter_map(|(u, mat)| Some((u, mat?))) {
                    if mat >= self.count("materials")? {
                        return Err(self.invalid(format!("{at}: materials[{mat}] does not exist")));
                    }
                    users.entry(mat).or_default().push(user);
                }
            }
        }
        Ok(users)
    }

    fn apply_bake(&mut self, meshes: &[BakedMesh]) -> Result<GlbSummary, GlbError> {
        let mut summary = GlbSummary {
            bytes: 0,
            texcoord_sets: Vec::new(),
            split_materials: 0,
            files: Vec::new(),
            packed_materials: 0,
            warnings: Vec::new(),
        };
        let users = self.material_users()?;
        let (mut sampler, mut seen): (Option<usize>, _) = (None, HashSet::new());
        for bm in meshes {
            let m = bm.mesh;
            if m >= self.count("meshes")? {
                return Err(self.bake(format!("meshes[{m}] does not exist")));
            }
            if !seen.insert(m) {
                return Err(self.bake(format!("mesh {m} is listed twice")));
            }
            if !bm.map_png.starts_with(b"\x89PNG\r\n\x1a\n") {
                return Err(self.bake(format!("the map of mesh {m} is not a PNG")));
            }
            let prims = self.primitives(m)?;
            // Bake set of unwrapped primitives: the smallest TEXCOORD_k no primitive of the mesh uses.
            let used: HashSet<u32> = (prims
                .iter()
                .filter_map(|p| p.get("attributes")?.as_object()))
            .flat_map(|a| {
                a.keys()
                    .filter_map(|k| k.strip_prefix("TEXCOORD_")?.parse().ok())
            })
            .collect();
            let k = (0..).find(|k| !used.contains(k)).unwrap_or_default();
            let mut sets = HashMap::new(); // primitive -> set its occlusion texture uses
            for bp in &bm.primitives {
                let (p, at) = (
                    bp.primitive,
                    format!("meshes[{m}].primitives[{}]", bp.primitive),
                );
                let prim = prims.get(p).and_then(Value::as_object);
                let prim = prim.ok_or_else(|| self.bake(format!("{at} does not exist")))?;
                let mode = self.uint(prim, "mode", &at)?.unwrap_or(4);
                if !(4..=6).contains(&mode) {
                    return Err(self.bake(format!("{at} is not made of triangles (mode {mode})")));
                }
                let set = match &bp.uv {
                    PrimitiveUv::Existing { set } => {
                        let attrs = prim.get("attributes").and_then(Value::as_object);
                        if !attrs.is_some_and(|a| a.contains_key(&format!("TEXCOORD_{set}"))) {
                            return Err(self.bake(format!("{at} has no TEXCOORD_{set}")));
                        }
                        *set
                    }
                    PrimitiveUv::Unwrapped { .. } => k,
                };
                if sets.insert(p, set).is_some() {
                    return Err(self.bake(format!("{at} is listed twice")));
                }
                if !summary.texcoord_sets.contains(&(m, set)) {
                    summary.texcoord_sets.push((m, set));
                }
            }
            for bp in &bm.primitives {
                if let PrimitiveUv::Unwrapped { xref, uvs, indices } = &bp.uv {
                    self.unwrap_primitive(m, bp.primitive, xref, uvs, indices, k)?;
                }
                if let Some(ao) = &bp.vertex_ao {
                    self.add_vertex_ao(m, bp.primitive, ao)?;
                }
            }
            // The map: bufferView, image, (one shared) sampler, texture; made on
            // first use (a mesh whose materials are all packed as ORM needs none).
            let mut texture: Option<usize> = None;
            let mut ao_texture =
                |doc: &mut Self, sampler: &mut Option<usize>| -> Result<usize, GlbError> {
                    if let Some(t) = texture {
                        return Ok(t);
                    }
                    let view = doc.add_view(&bm.map_png, None, None)?;
                    let image = doc.push(
                        "images",
                        json!({"bufferView": view, "mimeType": "image/png", "name": bm.map_name}),
                    );
                    let s = doc.ao_sampler(sampler);
                    let t = doc.push(
                        "textures",
                        json!({"sampler": s, "source": image, "name": bm.map_name}),
                    );
                    texture = Some(t);
                    Ok(t)
                };
            // Materials: edited in place when only these primitives (with the same set) use one, else cloned.
            let mut assigned: HashMap<(Option<usize>, u32), usize> = HashMap::new();
            let mut groups: Vec<((Option<usize>, u32), Vec<usize>)> = Vec::new();
            for (k, bp) in bm.primitives.iter().enumerate() {
                let (p, set) = (bp.primitive, sets[&bp.primitive]);
                let orig = self.uint(
                    self.prim(m, p)?,
                    "material",
                    &format!("meshes[{m}].primitives[{p}]"),
                )?;
                let target = match (assigned.get(&(orig, set)), orig) {
                    (Some(&t), _) => t,
                    (None, None) => self.push(
                        "materials",
                        json!({"name": format!("default (baked {})", bm.map_name)}),
                    ),
                    (None, Some(mat)) => {
                        let mut all = users.get(&mat).into_iter().flatten();
                        if all.all(|u| {
                            u.is_some_and(|(um, up)| um == m && sets.get(&up) == Some(&set))
                        }) {
                            mat
                        } else {
                            let mut clone = self.obj("materials", mat)?.clone();
                            let name = clone.get("name").and_then(Value::as_str);
                            let name = name.map_or(format!("material {mat}"), str::to_string);
                            clone.insert(
                                "name".into(),
                                json!(format!("{name} (baked {})", bm.map_name)),
                            );
                            summary.split_materials += 1;
                            self.push("materials", Value::Object(clone))
                        }
                    }
                };
                match groups.iter_mut().find(|g| g.0 == (orig, set)) {
                    Some(g) => g.1.push(k),
                    None => groups.push(((orig, set), vec![k])),
                }
                assigned.insert((orig, set), target);
                self.prim_mut(m, p)?
                    .insert("material".into(), json!(target));
            }
            let mut bent_texture = None;
            for (key, prims) in &groups {
                let (target, set) = (assigned[key], key.1);
                let warning = self.link_bent(
                    bm.bent.as_ref(),
                    &bm.map_name,
                    target,
                    set,
                    &mut bent_texture,
                    &mut sampler,
                )?;
                summary.warnings.extend(warning);
                if let Some(map) = &bm.orm {
                    let mut sampler_for = |doc: &mut Self| doc.ao_sampler(&mut sampler);
                    match self.pack_orm(bm, prims, target, set, map, &mut sampler_for)? {
                        Packing::Packed => {
                            summary.packed_materials += 1;
                            continue;
                        }
                        Packing::Refused(why) => summary.warnings.push(format!(
                            "material {target} of mesh {:?} kept a separate occlusion texture: {why}",
                            bm.map_name
                        )),
                    }
                }
                let t = ao_texture(self, &mut sampler)?;
                let occlusion = json!({"index": t, "texCoord": set});
                self.obj_mut("materials", target)?
                    .insert("occlusionTexture".into(), occlusion);
            }
            self.apply_instances(bm, &sets, &mut sampler, &mut summary)?;
        }
        Ok(summary)
    }

    /// The one clamp-to-edge, trilinear sampler of the baked maps.
    fn ao_sampler(&mut self, sampler: &mut Option<usize>) -> usize {
        *sampler.get_or_insert_with(|| {
            self.push(
                "samplers",
                json!({"magFilter": 9729, "minFilter": 9987, "wrapS": 33071, "wrapT": 33071}),
            )
        })
    }

    /// Adds the `_AO` attribute (application-specific, hence the underscore).
    fn add_vertex_ao(&mut self, m: usize, p: usize, ao: &[f32]) -> Result<(), GlbError> {
        let at = format!("meshes[{m}].primitives[{p}]");
        let prim = self.prim(m, p)?;
        let pos = prim.get("attributes").and_then(|a| a.get("POSITION"));
        let pos = pos.and_then(Value::as_u64).map(|a| a as usize);
        let pos = pos.ok_or_else(|| self.bake(format!("{at} has no POSITION")))?;
        let count = self.uint(self.obj("accessors", pos)?, "count", &at)?;
        if count != Some(ao.len()) {
            return Err(self.bake(format!(
                "{at}: {} vertex AO values for {count:?} vertices",
                ao.len()
            )));
        }
        let bytes: Vec<u8> = ao.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.add_view(&bytes, Some(ARRAY_BUFFER), None)?;
        let (lo, hi) = ao
            .iter()
            .fold((f32::MAX, f32::MIN), |(l, h), &v| (l.min(v), h.max(v)));
        let acc = self.push(
            "accessors",
            json!({"bufferView": view, "componentType": 5126, "count": ao.len(), "type": "SCALAR",
                   "min": [lo], "max": [hi], "name": "aobake vertex accessibility"}),
        );
        let prim = self.prim_mut(m, p)?;
        if let Some(a) = prim.get_mut("attributes").and_then(Value::as_object_mut) {
            a.insert("_AO".into(), json!(acc));
        }
        Ok(())
    }
}

#[cfg(test)]
#[path = "glb_out_tests.rs"]
mod tests;

#[cfg(test)]
#[path = "glb_out_edge_tests.rs"]
mod edge_tests;
