//! `--pack orm`: occlusion in the R channel of the material's
//! metallicRoughness texture (the ORM convention: R occlusion, G roughness,
//! B metallic), instead of a separate image.
//!
//! Why a transfer: the metallicRoughness texture is laid out in its own UV
//! set (often the artist's, with its own resolution and a
//! KHR_texture_transform), not in the bake UVs. Each of its texels is
//! rasterised through that set, the bake UV of the surface point is
//! interpolated, and the accessibility map is sampled there; gutters are
//! push-pull padded. The image is copied (other materials may share it), so
//! only the baked material changes. A material without a metallicRoughness
//! texture gets a new ORM image in the bake UVs with G = B = 1, which leaves
//! its roughness and metalness factors exactly as they were.
//!
//! Packing is refused, with a warning and the separate occlusion texture as
//! fallback, where one texel cannot hold one value: UVs outside [0, 1]
//! (repeating textures) or overlapping UVs (mirrored or shared texture space).

use glam::{Mat3, Vec2, Vec3};
use serde_json::{json, Value};

use super::{BakedMesh, Doc, GlbError, PrimitiveUv};
use crate::map::AoMap;
use crate::stages::gbuffer::{self, UvTriangle};
use crate::stages::pad;

/// Whether a material's occlusion went into its metallicRoughness texture.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Packing {
    /// It did.
    Packed,
    /// It could not; the material keeps a separate occlusion texture.
    Refused(PackRefusal),
}

/// Why a material's occlusion could not be packed into its metallicRoughness texture.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PackRefusal {
    /// The texture has no image.
    #[error("its metallicRoughness texture has no PNG/JPEG source")]
    NoImageSource,
    /// The image does not decode.
    #[error("its metallicRoughness image cannot be decoded ({reason})")]
    Undecodable {
        /// The decoder's message.
        reason: String,
    },
    /// The bake did not prepare the UV data (a bug).
    #[error("internal: no pack data")]
    NoPackData,
    /// A primitive lacks the texture's UV set.
    #[error("a primitive lacks TEXCOORD_{set}, which its metallicRoughness texture uses")]
    MissingSet {
        /// The texture's set.
        set: u32,
    },
    /// Repeating or clamped UVs: one texel cannot hold one value.
    #[error("its metallicRoughness UVs cross texture tiles or leave [0, 1] with clamping (one texel cannot hold one occlusion value)")]
    CrossesTiles,
    /// The mesh covers no texel of the texture.
    #[error("no metallicRoughness texel is covered by the mesh")]
    NotCovered,
    /// Shared or mirrored texture space.
    #[error("its metallicRoughness UVs overlap ({overlapping} of {covered} texels claimed twice)")]
    Overlap {
        /// Texels claimed twice.
        overlapping: usize,
        /// Texels covered.
        covered: usize,
    },
}

/// What [`Doc::pack_orm`] needs of one primitive: its bake vertices' UVs
/// (bake set and every original set) and triangles.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PackData {
    /// Bake UV per bake vertex.
    pub bake_uvs: Vec<[f32; 2]>,
    /// Triangles over bake vertices.
    pub triangles: Vec<[u32; 3]>,
    /// `texcoords[set][v]`: the original TEXCOORD_set of bake vertex v, if the primitive has that set.
    pub texcoords: Vec<Option<Vec<[f32; 2]>>>,
}

/// Texels written by two triangles, as a share of the covered ones, above which packing is refused.
const MAX_OVERLAP: f64 = 0.005;

const REPEAT: u32 = 10497;
const MIRRORED_REPEAT: u32 = 33648;

/// Moves a triangle's texture coordinates into [0, 1]² the way the sampler's
/// wrap modes would (`[wrapS, wrapT]`), or `None` when the triangle spans more
/// than one tile or leaves [0, 1] under clamping.
fn into_unit_tile(uv: [Vec2; 3], wrap: [u32; 2]) -> Option<[Vec2; 3]> {
    const EPS: f32 = 1e-4;
    let mut out = uv;
    for axis in 0..2 {
        let vals = uv.map(|p| p[axis]);
        let lo = vals.iter().copied().fold(f32::MAX, f32::min);
        let hi = vals.iter().copied().fold(f32::MIN, f32::max);
        if !(lo.is_finite() && hi.is_finite()) {
            return None;
        }
        let k = (lo + EPS).floor();
        if hi > k + 1.0 + EPS {
            return None;
        }
        let map = |v: f32| -> Option<f32> {
            match wrap[axis] {
                _ if k == 0.0 => Some(v),
                REPEAT => Some(v - k),
                MIRRORED_REPEAT if (k as i64).rem_euclid(2) == 1 => Some(k + 1.0 - v),
                MIRRORED_REPEAT => Some(v - k),
                _ => None, // clamp to edge
            }
        };
        for (o, &v) in out.iter_mut().zip(&vals) {
            o[axis] = map(v)?.clamp(0.0, 1.0);
        }
    }
    Some(out)
}

/// KHR_texture_transform of a textureInfo as a matrix, and the texCoord it uses.
fn uv_transform(info: &Value) -> (Mat3, u32) {
    let mut set = info.get("texCoord").and_then(Value::as_u64).unwrap_or(0) as u32;
    let Some(t) = info
        .get("extensions")
        .and_then(|e| e.get("KHR_texture_transform"))
    else {
        return (Mat3::IDENTITY, set);
    };
    let pair = |k: &str, d: f32| {
        let a = t.get(k).and_then(Value::as_array);
        let v = |i: usize| a.and_then(|a| a.get(i)?.as_f64()).map_or(d, |x| x as f32);
        Vec2::new(v(0), v(1))
    };
    let (offset, scale) = (pair("offset", 0.0), pair("scale", 1.0));
    let r = t.get("rotation").and_then(Value::as_f64).unwrap_or(0.0) as f32;
    if let Some(s) = t.get("texCoord").and_then(Value::as_u64) {
        set = s as u32;
    }
    // translation * rotation * scale, exactly the extension's GLSL (whose
    // mat3 constructors are column-major, as glam's from_cols).
    let translation = Mat3::from_cols(Vec3::X, Vec3::Y, offset.extend(1.0));
    let rotation = Mat3::from_cols(
        Vec3::new(r.cos(), r.sin(), 0.0),
        Vec3::new(-r.sin(), r.cos(), 0.0),
        Vec3::Z,
    );
    let scale = Mat3::from_diagonal(scale.extend(1.0));
    (translation * rotation * scale, set)
}

impl Doc<'_> {
    /// Packs the occlusion of mesh `bm` into material `mat`, used by the
    /// primitives `prims` (indices into `bm.primitives`) with bake set `set`.
    /// Returns [`Packing::Refused`] when this material cannot be packed (the
    /// caller falls back to a separate occlusion texture).
    pub(super) fn pack_orm(
        &mut self,
        bm: &BakedMesh,
        prims: &[usize],
        mat: usize,
        set: u32,
        map: &AoMap,
        ao_sampler: &mut dyn FnMut(&mut Self) -> usize,
    ) -> Result<Packing, GlbError> {
        let pbr = self
            .obj("materials", mat)?
            .get("pbrMetallicRoughness")
            .cloned()
            .unwrap_or(json!({}));
        let Some(mr) = pbr.get("metallicRoughnessTexture").cloned() else {
            // No texture: a new ORM image in the bake UVs, G = B = 1.
            let n = map.size.edge();
            let mut rgba = Vec::with_capacity(n * n * 4);
            for &a in &map.texels {
                rgba.extend_from_slice(&[(a.clamp(0.0, 1.0) * 255.0).round() as u8, 255, 255, 255]);
            }
            let texture =
                self.add_png_texture(&rgba, n as u32, n as u32, &bm.map_name, None, ao_sampler)?;
            let info = json!({"index": texture, "texCoord": set});
            self.set_orm(mat, info)?;
            return Ok(Packing::Packed);
        };
        let tex = mr.get("index").and_then(Value::as_u64);
        let tex = tex.ok_or_else(|| {
            self.invalid(format!(
                "materials[{mat}].pbrMetallicRoughness.metallicRoughnessTexture has no index"
            ))
        })? as usize;
        let texture = self.obj("textures", tex)?.clone();
        let Some(source) = texture.get("source").and_then(Value::as_u64) else {
            return Ok(Packing::Refused(PackRefusal::NoImageSource));
        };
        let (bytes, _) = {
            let img = self.obj("images", source as usize)?;
            let bv = img.get("bufferView").and_then(Value::as_u64);
            let bv =
                bv.ok_or_else(|| self.invalid(format!("images[{source}] has no bufferView")))?;
            self.view(bv as usize, &format!("images[{source}]"))?
        };
        let decoded = match image::load_from_memory(bytes) {
            Ok(i) => i.to_rgba8(),
            Err(e) => {
                return Ok(Packing::Refused(PackRefusal::Undecodable {
                    reason: e.to_string(),
                }))
            }
        };
        let (w, h) = decoded.dimensions();
        let (xf, mr_set) = uv_transform(&mr);
        let sampler = texture
            .get("sampler")
            .and_then(Value::as_u64)
            .map(|s| s as usize);
        let wrap = match sampler {
            Some(si) => {
                let so = self.obj("samplers", si)?;
                let mode =
                    |k: &str| so.get(k).and_then(Value::as_u64).unwrap_or(REPEAT as u64) as u32;
                [mode("wrapS"), mode("wrapT")]
            }
            None => [REPEAT; 2],
        };
        let mut tris = Vec::new();
        for &k in prims {
            let bp = &bm.primitives[k];
            let Some(pd) = &bp.pack else {
                return Ok(Packing::Refused(PackRefusal::NoPackData));
            };
            let Some(Some(mr_uvs)) = pd.texcoords.get(mr_set as usize) else {
                return Ok(Packing::Refused(PackRefusal::MissingSet { set: mr_set }));
            };
            for t in &pd.triangles {
                let c = t.map(|i| i as usize);
                let uv = c.map(|i| xf.transform_point2(Vec2::from(mr_uvs[i])));
                let Some(uv) = into_unit_tile(uv, wrap) else {
                    return Ok(Packing::Refused(PackRefusal::CrossesTiles));
                };
                let b = c.map(|i| Vec2::from(pd.bake_uvs[i]).extend(0.0));
                tris.push(UvTriangle { uv, world: b });
            }
        }
        let (texels, stats) = gbuffer::rasterize(w as usize, h as usize, tris);
        if stats.covered == 0 {
            return Ok(Packing::Refused(PackRefusal::NotCovered));
        }
        if stats.overlapping as f64 > MAX_OVERLAP * stats.covered as f64 {
            return Ok(Packing::Refused(PackRefusal::Overlap {
                overlapping: stats.overlapping,
                covered: stats.covered,
            }));
        }
        let mut values: Vec<f32> = (0..texels.covered.len())
            .map(|k| match texels.covered[k] {
                true => map.sample_bilinear([texels.position[k].x, texels.position[k].y]),
                false => 1.0,
            })
            .collect();
        pad::push_pull(&mut values, &texels.covered, w as usize, h as usize);
        let mut rgba = decoded.into_raw();
        for (px, v) in rgba.chunks_exact_mut(4).zip(&values) {
            px[0] = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        }
        let sampler = texture
            .get("sampler")
            .and_then(Value::as_u64)
            .map(|s| s as usize);
        let name = format!("{} (orm)", bm.map_name);
        let new_tex = self.add_png_texture(&rgba, w, h, &name, sampler, ao_sampler)?;
        let mut info = mr.clone();
        info["index"] = json!(new_tex);
        self.set_orm(mat, info)?;
        Ok(Packing::Packed)
    }

    /// Points both the metallicRoughness and the occlusion texture of `mat` at `info`.
    fn set_orm(&mut self, mat: usize, info: Value) -> Result<(), GlbError> {
        let m = self.obj_mut("materials", mat)?;
        let pbr = m.entry("pbrMetallicRoughness").or_insert(json!({}));
        if let Some(p) = pbr.as_object_mut() {
            p.insert("metallicRoughnessTexture".into(), info.clone());
        }
        let mut occ = json!({"index": info["index"], "texCoord": info.get("texCoord").cloned().unwrap_or(json!(0))});
        if let Some(e) = info.get("extensions") {
            occ["extensions"] = e.clone();
        }
        m.insert("occlusionTexture".into(), occ);
        Ok(())
    }

    /// Embeds an RGBA8 image as PNG with a texture; `sampler` None uses the AO maps' clamp sampler.
    fn add_png_texture(
        &mut self,
        rgba: &[u8],
        w: u32,
        h: u32,
        name: &str,
        sampler: Option<usize>,
        ao_sampler: &mut dyn FnMut(&mut Self) -> usize,
    ) -> Result<usize, GlbError> {
        let mut png = Vec::new();
        let enc = image::codecs::png::PngEncoder::new(&mut png);
        image::ImageEncoder::write_image(enc, rgba, w, h, image::ExtendedColorType::Rgba8)
            .map_err(|e| self.bake(format!("cannot encode the ORM image: {e}")))?;
        let view = self.add_view(&png, None, None)?;
        let image = self.push(
            "images",
            json!({"bufferView": view, "mimeType": "image/png", "name": name}),
        );
        let s = match sampler {
            Some(s) => s,
            None => ao_sampler(self),
        };
        Ok(self.push(
            "textures",
            json!({"sampler": s, "source": image, "name": name}),
        ))
    }
}

/// Pack data of a primitive from its bake UVs and the original vertex arrays' sets.
pub fn pack_data(
    uv: &PrimitiveUv,
    bake_uvs: &[[f32; 2]],
    triangles: &[[u32; 3]],
    original_sets: &[Option<Vec<[f32; 2]>>],
) -> PackData {
    let texcoords = original_sets
        .iter()
        .map(|s| {
            s.as_ref().map(|orig| match uv {
                PrimitiveUv::Unwrapped { xref, .. } => {
                    xref.iter().map(|&i| orig[i as usize]).collect()
                }
                PrimitiveUv::Existing { .. } => orig.clone(),
            })
        })
        .collect();
    PackData {
        bake_uvs: bake_uvs.to_vec(),
        triangles: triangles.to_vec(),
        texcoords,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangles_move_into_the_unit_tile_as_the_sampler_wraps() {
        let t = [
            Vec2::new(0.2, 1.1),
            Vec2::new(0.4, 1.9),
            Vec2::new(0.3, 1.5),
        ];
        let r = into_unit_tile(t, [REPEAT, REPEAT]).unwrap();
        assert!(
            (r[0] - Vec2::new(0.2, 0.1)).length() < 1e-6
                && (r[1] - Vec2::new(0.4, 0.9)).length() < 1e-6
        );
        let m = into_unit_tile(t, [REPEAT, MIRRORED_REPEAT]).unwrap();
        assert!((m[0] - Vec2::new(0.2, 0.9)).length() < 1e-6, "{m:?}");
        assert!(
            into_unit_tile(t, [REPEAT, 33071]).is_none(),
            "clamped outside [0, 1]"
        );
        let across = [
            Vec2::new(0.9, 0.5),
            Vec2::new(1.2, 0.5),
            Vec2::new(1.0, 0.6),
        ];
        assert!(
            into_unit_tile(across, [REPEAT; 2]).is_none(),
            "spans two tiles"
        );
        let inside = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 1.0),
        ];
        assert_eq!(into_unit_tile(inside, [33071; 2]), Some(inside));
    }

    #[test]
    fn texture_transform_follows_the_extension() {
        let info = json!({"index": 0, "texCoord": 1, "extensions": {"KHR_texture_transform":
            {"offset": [0.5, 0.25], "scale": [2.0, 0.5], "rotation": std::f32::consts::FRAC_PI_2}}});
        let (m, set) = uv_transform(&info);
        assert_eq!(set, 1);
        // Scale, then rotate (the spec's matrix takes (1, 0) to (cos, sin)), then offset.
        let p = m.transform_point2(Vec2::new(1.0, 0.0)); // scaled (2, 0) -> rotated (0, 2)
        assert!((p - Vec2::new(0.5, 2.25)).length() < 1e-5, "{p}");
        let (id, s0) = uv_transform(&json!({"index": 3}));
        assert_eq!((id, s0), (Mat3::IDENTITY, 0));
    }
}
