//! The bent-normal map in the baked glTF: embedded as an image and texture,
//! and named from each baked material's `extras.aobake.bentNormalTexture`
//! (`{index, texCoord, space}`).
//!
//! Why extras: glTF has no bent-normal slot, and a vendor extension would
//! have to be listed in `extensionsUsed` for every reader to skip. Extras are
//! read by nothing unless asked (so the file renders as before everywhere),
//! while a pipeline that wants the map (an engine importer, `aobake preview
//! --view bent`) finds it by one key and gets it with the same UV set as the
//! occlusion texture. Extras that are not an object are left alone: the map
//! is then not linked from that material, and a warning says so.

use serde_json::{json, Value};

use super::{Doc, GlbError};

/// The key under a material's `extras` (and the one under it).
pub(super) const EXTRAS_KEY: &str = "aobake";
/// The key of the bent-normal texture info under [`EXTRAS_KEY`].
pub(super) const BENT_KEY: &str = "bentNormalTexture";

impl Doc<'_> {
    /// Links `material` to the bent-normal map `bent` of the map named
    /// `map_name` (`<mesh>.ao`; the texture made once, in `texture`) in UV
    /// set `set`; a warning when its extras cannot take it.
    pub(super) fn link_bent(
        &mut self,
        bent: Option<&BakedBent>,
        map_name: &str,
        material: usize,
        set: u32,
        texture: &mut Option<usize>,
        sampler: &mut Option<usize>,
    ) -> Result<Option<String>, GlbError> {
        let Some(bent) = bent else {
            return Ok(None);
        };
        let extras = self.obj("materials", material)?.get("extras");
        if extras.is_some_and(|e| !e.is_object()) {
            return Ok(Some(format!(
                "material {material} of {map_name:?} has extras that are not an object, so its bent-normal map is not linked from it"
            )));
        }
        let t = match *texture {
            Some(t) => t,
            None => {
                let view = self.add_view(&bent.png, None, None)?;
                let name = format!("{}.bent", map_name.trim_end_matches(".ao"));
                let image = self.push(
                    "images",
                    json!({"bufferView": view, "mimeType": "image/png", "name": name}),
                );
                let s = self.ao_sampler(sampler);
                let t = self.push(
                    "textures",
                    json!({"sampler": s, "source": image, "name": name}),
                );
                *texture = Some(t);
                t
            }
        };
        let mat = self.obj_mut("materials", material)?;
        let extras = mat
            .entry("extras")
            .or_insert_with(|| json!({}))
            .as_object_mut()
            .expect("checked above");
        let ours = extras.entry(EXTRAS_KEY).or_insert_with(|| json!({}));
        if !ours.is_object() {
            *ours = json!({});
        }
        ours.as_object_mut().expect("an object").insert(
            BENT_KEY.into(),
            json!({"index": t, "texCoord": set, "space": bent.space}),
        );
        Ok(None)
    }
}

/// The bent-normal map of a [`BakedMesh`](super::BakedMesh).
#[derive(Debug, Clone, PartialEq)]
pub struct BakedBent {
    /// The encoded RGB PNG (0.5 + 0.5·v).
    pub png: Vec<u8>,
    /// Its frame: `"tangent"` or `"object"`.
    pub space: &'static str,
}

/// Reads a material's bent-normal texture info: `(texture index, texCoord)`.
pub fn bent_texture(extras: Option<&Value>) -> Option<(usize, u32)> {
    let info = extras?.get(EXTRAS_KEY)?.get(BENT_KEY)?;
    let index = info.get("index")?.as_u64()? as usize;
    let set = info.get("texCoord").and_then(Value::as_u64).unwrap_or(0) as u32;
    Some((index, set))
}
